//! Tungsten's binary `.fiber` hair files (see `docs/tungsten-format.md` §4.11).
//!
//! A 40-byte header (magic `\x80\xBFFIBER`, version 1.0, content type 0, header length,
//! vertex and curve counts), then self-describing attributes until one of descriptor length
//! 0. quintet reads `num_vertices` (u16 per curve), `position` (3 × f32 per vertex) and
//! `width` (f32 per vertex, a radius); other attributes are skipped. Little endian.

use std::path::Path;

use anyhow::{bail, ensure, Context, Result};

use super::model::Curves;

const MAGIC: [u8; 8] = [0x80, 0xBF, 0x80, b'F', b'I', b'B', b'E', b'R'];

/// Loads a `.fiber` file.
pub fn load(path: &Path) -> Result<Curves> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut curves = parse(&bytes).with_context(|| format!("{} is not a readable .fiber file", path.display()))?;
    curves.source = path.to_path_buf();
    Ok(curves)
}

/// Scales each node's radius down along its curve as Tungsten's `curve_taper` does:
/// w ← w · (1 − (i − ½)/(n − 1)) for node i of n.
pub fn taper(curves: &mut Curves) {
    let mut start = 0usize;
    for &end in &curves.curve_ends {
        let end = end as usize;
        let n = end - start;
        if n > 1 {
            for (i, point) in curves.points[start..end].iter_mut().enumerate() {
                let factor = 1.0 - (i as f64 - 0.5) / (n as f64 - 1.0);
                point[3] = (point[3] as f64 * factor.max(0.0)) as f32;
            }
        }
        start = end;
    }
}

fn u64_at(bytes: &[u8], at: usize) -> Result<u64> {
    let chunk = span(bytes, at, 8).context("file ends inside a header")?;
    Ok(u64::from_le_bytes(chunk.try_into().expect("8 bytes")))
}

/// `len` bytes from `start`, if the file has them (no offset or length can overflow).
fn span(bytes: &[u8], start: usize, len: usize) -> Option<&[u8]> {
    bytes.get(start..start.checked_add(len)?)
}

/// A header count or length as a `usize` no larger than the file, which bounds every
/// allocation and loop by the bytes actually present.
fn bounded(value: u64, bytes: &[u8], what: &str) -> Result<usize> {
    usize::try_from(value)
        .ok()
        .filter(|&v| v <= bytes.len())
        .with_context(|| format!("the header's {what} is {value}, but the file has only {} bytes", bytes.len()))
}

pub fn parse(bytes: &[u8]) -> Result<Curves> {
    ensure!(bytes.len() >= 40 && bytes[..8] == MAGIC, "no FIBER magic number at the start");
    let major = u16::from_le_bytes([bytes[8], bytes[9]]);
    let content = u32::from_le_bytes(bytes[12..16].try_into().expect("4 bytes"));
    ensure!(major == 1 && content == 0, "version {major} / content type {content}: only version 1, type 0 is known");
    let header_length = bounded(u64_at(bytes, 16)?, bytes, "header length")?;
    let vertex_count = bounded(u64_at(bytes, 24)?, bytes, "vertex count")?;
    let curve_count = bounded(u64_at(bytes, 32)?, bytes, "curve count")?;

    let mut counts: Option<Vec<u16>> = None;
    let mut positions: Option<Vec<f32>> = None;
    let mut widths: Option<Vec<f32>> = None;
    let mut at = header_length;
    loop {
        let descriptor_length = bounded(u64_at(bytes, at)?, bytes, "attribute descriptor length")?;
        if descriptor_length == 0 {
            break;
        }
        ensure!(descriptor_length >= 20, "an attribute descriptor of {descriptor_length} bytes (at least 20 needed)");
        let data_length = bounded(u64_at(bytes, at + 8)?, bytes, "attribute data length")?;
        let fixed = span(bytes, at + 16, 4).context("file ends inside an attribute descriptor")?;
        let per_curve = fixed[0] & 1 == 1;
        let (value_type, per_element) = (fixed[2], fixed[3] as usize);
        let name_bytes = span(bytes, at + 20, descriptor_length - 20).context("file ends inside an attribute name")?;
        let name = String::from_utf8_lossy(name_bytes.split(|&b| b == 0).next().unwrap_or_default()).into_owned();
        let data_start = at + descriptor_length;
        let data = span(bytes, data_start, data_length).with_context(|| format!("attribute `{name}` is cut short"))?;
        match (name.as_str(), per_curve, value_type, per_element) {
            ("num_vertices", true, 3, 1) => {
                counts = Some(data.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect())
            }
            ("position", false, 8, 3) => positions = Some(floats(data)),
            ("width", false, 8, 1) => widths = Some(floats(data)),
            _ => {}
        }
        at = data_start + data_length;
    }

    let positions = positions.context("no `position` attribute")?;
    ensure!(positions.len() / 3 >= vertex_count, "{} positions for {vertex_count} vertices", positions.len() / 3);
    let counts = counts.context("no `num_vertices` attribute")?;
    ensure!(!counts.is_empty() || curve_count == 0, "no curve lengths");
    // Curves of no vertices are all Tungsten's repetition of a short attribute could add.
    ensure!(
        curve_count <= counts.len().max(vertex_count),
        "the header says {curve_count} curves, but there are only {vertex_count} vertices"
    );
    let mut curve_ends = Vec::with_capacity(curve_count);
    let mut end = 0usize;
    for i in 0..curve_count {
        // Tungsten repeats the last element of a short attribute.
        end += usize::from(*counts.get(i).or(counts.last()).unwrap_or(&0));
        if end > vertex_count {
            bail!("the curves' lengths add up to more than the file's {vertex_count} vertices");
        }
        curve_ends.push(u32::try_from(end).context("more than 2³² vertices")?);
    }
    let widths = widths.unwrap_or_else(|| vec![0.01]);
    let points = (0..vertex_count)
        .map(|i| {
            let width = *widths.get(i).or(widths.last()).unwrap_or(&0.01);
            [positions[3 * i], positions[3 * i + 1], positions[3 * i + 2], width]
        })
        .collect();
    Ok(Curves { source: Default::default(), points, curve_ends })
}

fn floats(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn attribute(out: &mut Vec<u8>, name: &str, per_curve: bool, value_type: u8, per_element: u8, data: &[u8]) {
        out.extend_from_slice(&(20 + name.len() as u64 + 1).to_le_bytes());
        out.extend_from_slice(&(data.len() as u64).to_le_bytes());
        out.extend_from_slice(&(per_curve as u16).to_le_bytes());
        out.extend_from_slice(&[value_type, per_element]);
        out.extend_from_slice(name.as_bytes());
        out.push(0);
        out.extend_from_slice(data);
    }

    /// A `.fiber` file with the given curves of (x, y, z, width) nodes.
    pub(crate) fn fiber_file(curves: &[Vec<[f32; 4]>]) -> Vec<u8> {
        let vertex_count: usize = curves.iter().map(Vec::len).sum();
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&1u16.to_le_bytes());
        out.extend_from_slice(&0u16.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        out.extend_from_slice(&40u64.to_le_bytes());
        out.extend_from_slice(&(vertex_count as u64).to_le_bytes());
        out.extend_from_slice(&(curves.len() as u64).to_le_bytes());
        let counts: Vec<u8> = curves.iter().flat_map(|c| (c.len() as u16).to_le_bytes()).collect();
        attribute(&mut out, "num_vertices", true, 3, 1, &counts);
        attribute(&mut out, "color", false, 8, 3, &[0; 12]);
        let positions: Vec<u8> =
            curves.iter().flatten().flat_map(|p| p[..3].iter().flat_map(|v| v.to_le_bytes())).collect();
        attribute(&mut out, "position", false, 8, 3, &positions);
        let widths: Vec<u8> = curves.iter().flatten().flat_map(|p| p[3].to_le_bytes()).collect();
        attribute(&mut out, "width", false, 8, 1, &widths);
        out.extend_from_slice(&0u64.to_le_bytes());
        out
    }

    #[test]
    fn reads_curves_and_skips_unknown_attributes() {
        let a = vec![[0.0, 0.0, 0.0, 0.1], [0.0, 1.0, 0.0, 0.1], [0.0, 2.0, 0.0, 0.1]];
        let b = vec![[1.0, 0.0, 0.0, 0.2], [1.0, 1.0, 0.0, 0.2], [1.0, 2.0, 0.0, 0.2], [1.0, 3.0, 0.0, 0.2]];
        let curves = parse(&fiber_file(&[a, b])).unwrap();
        assert_eq!(curves.curve_ends, vec![3, 7]);
        assert_eq!(curves.points[4], [1.0, 1.0, 0.0, 0.2]);
    }

    #[test]
    fn rejects_other_files() {
        assert!(parse(b"not a fiber file at all, but long enough for a header").is_err());
        let mut cut = fiber_file(&[vec![[0.0; 4]; 3]]);
        cut.truncate(cut.len() - 20);
        assert!(parse(&cut).is_err());
    }

    /// Found by `tests/fuzz_readers.rs`: header counts and lengths near `u64::MAX` overflowed
    /// offset arithmetic (a panic), and a huge curve count of zero-length curves would have
    /// allocated and looped for every one.
    #[test]
    fn hostile_header_counts_are_errors() {
        let good = fiber_file(&[vec![[0.0; 4]; 2]]);
        let set = |at: usize, value: u64| {
            let mut bytes = good.clone();
            bytes[at..at + 8].copy_from_slice(&value.to_le_bytes());
            bytes
        };
        for (what, at) in [("header length", 16), ("vertex count", 24), ("curve count", 32)] {
            for value in [u64::MAX, u64::MAX / 3 + 1, 1 << 63, 1_000_000_000] {
                let err = parse(&set(at, value)).unwrap_err().to_string();
                assert!(err.contains(what) && err.contains(&value.to_string()), "{what} {value}: {err}");
            }
        }
        // The first attribute's descriptor and data lengths.
        for at in [40, 48] {
            for value in [u64::MAX, u64::MAX - 39, 1 << 63, 19, 1] {
                assert!(parse(&set(at, value)).is_err(), "{at}: {value}");
            }
        }
        // Many curves of no vertices, more than the file has vertices.
        let empty = fiber_file(&[vec![]]);
        let mut many = empty.clone();
        many[32..40].copy_from_slice(&((empty.len() - 1) as u64).to_le_bytes());
        assert!(parse(&many).unwrap_err().to_string().contains("curves, but there are only 0 vertices"));
    }

    #[test]
    fn taper_thins_towards_the_tip() {
        let mut curves = parse(&fiber_file(&[vec![[0.0, 0.0, 0.0, 1.0]; 3]])).unwrap();
        taper(&mut curves);
        let w: Vec<f32> = curves.points.iter().map(|p| p[3]).collect();
        assert_eq!(w, vec![1.25, 0.75, 0.25]);
    }
}
