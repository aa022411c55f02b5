//! `quintet export --format flo|kitti|pfm`: the samples' ground-truth flows in the files that
//! optical-flow tools read, one file per sample and frame pair (docs/dataset-format.md, "Flow
//! files").
//!
//! ```text
//! OUT/
//!   index.json                      what was exported: format, pairs, convention, every file
//!   <split>/<id>/flow_K_to_J.flo     (or .png for kitti, .pfm)
//! ```
//!
//! The flow of pair K:J is frame K's `flow_to_J` unchanged: pixels, x right, y down, forward
//! (the pixel centre p of frame K sees a point that frame J sees at p + flow) — the convention
//! of Middlebury's `.flo`, KITTI's flow PNGs and FlyingThings3D's `.pfm` alike.
//!
//! - `flo`: Middlebury's format: the tag `PIEH` (the float 202021.25), width and height as
//!   little-endian int32, then float32 (u, v) per pixel, rows from the top. OpenCV's
//!   `cv2.readOpticalFlow` reads it.
//! - `kitti`: a 16-bit RGB PNG as KITTI 2015's devkit: R = round(u · 64 + 2¹⁵), G the same of v,
//!   B = 1 where the flow is valid, else 0. Valid is `flow_to_J.V` = 1 (the point is inside
//!   frame J and not occluded there) and both values fit the 16 bits (−512 ≤ u, v < 512);
//!   invalid pixels still carry their flow, clamped to that range. Decoding: u = (R − 2¹⁵) / 64, within 1/128 px.
//! - `pfm`: a colour PFM (`PF`, scale −1: little-endian float32), channels (u, v, 0) as
//!   FlyingThings3D's, rows stored from the bottom as PFM has them.
//!
//! Deterministic (the same dataset and options give the same bytes); every frame is checked
//! against its sha256 on the way in. A rerun into the same folder writes every file again.

use std::path::Path;

use anyhow::{bail, ensure, Context, Result};
use quintet_contract::channels::quintuplet::flow_to;
use quintet_contract::exr_read::ExrChannels;
use serde_json::{json, Value};

use super::source::{self, Sample};
use crate::package::write_atomic;

/// `index.json`'s `format`.
pub const FORMAT: &str = "quintet-flow/1";
/// The export's index, at the top of the output folder.
pub const INDEX: &str = "index.json";
/// What the flows mean, as index.json states it.
pub const CONVENTION: &str = "frame K's flow_to_J: pixels, x right, y down, from frame K to frame J (the pixel centre \
                              p of frame K is seen at p + flow in frame J)";

/// The flow files `quintet export` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlowFormat {
    Flo,
    Kitti,
    Pfm,
}

impl FlowFormat {
    /// The files' extension.
    pub fn extension(self) -> &'static str {
        match self {
            FlowFormat::Flo => "flo",
            FlowFormat::Kitti => "png",
            FlowFormat::Pfm => "pfm",
        }
    }

    fn name(self) -> &'static str {
        match self {
            FlowFormat::Flo => "flo",
            FlowFormat::Kitti => "kitti",
            FlowFormat::Pfm => "pfm",
        }
    }
}

/// A frame pair K:J: frame K's flow to frame J.
pub type Pair = (usize, usize);

/// Reads `--pairs`: `K:J` items separated by commas, e.g. `2:0,2:4`.
pub fn parse_pairs(text: &str) -> Result<Vec<Pair>, String> {
    let mut pairs = Vec::new();
    for item in text.split(',').map(str::trim) {
        let (k, j) = item.split_once(':').ok_or_else(|| format!("{item:?} is not a pair K:J (e.g. 2:0)"))?;
        let frame = |s: &str| s.trim().parse::<usize>().map_err(|_| format!("{s:?} in {item:?} is not a frame index"));
        let pair = (frame(k)?, frame(j)?);
        if pair.0 == pair.1 {
            return Err(format!("{item:?}: a frame has no flow to itself"));
        }
        if pairs.contains(&pair) {
            return Err(format!("{item:?} is given twice"));
        }
        pairs.push(pair);
    }
    Ok(pairs)
}

/// The largest |u| or |v| a KITTI PNG holds exactly: (65535 − 2¹⁵) / 64 is just under 512.
pub const KITTI_RANGE: f32 = 512.0;

/// Middlebury `.flo`: `PIEH`, width, height (int32 LE), then (u, v) float32 LE per pixel, rows
/// from the top.
pub fn encode_flo(width: usize, height: usize, xy: &[[f32; 2]]) -> Result<Vec<u8>> {
    ensure!(xy.len() == width * height, "{} flow vectors for {width}×{height}", xy.len());
    let mut out = Vec::with_capacity(12 + xy.len() * 8);
    out.extend_from_slice(b"PIEH");
    out.extend_from_slice(&i32::try_from(width)?.to_le_bytes());
    out.extend_from_slice(&i32::try_from(height)?.to_le_bytes());
    for [u, v] in xy {
        out.extend_from_slice(&u.to_le_bytes());
        out.extend_from_slice(&v.to_le_bytes());
    }
    Ok(out)
}

/// One KITTI channel value of a flow component: round(f · 64 + 2¹⁵) in [0, 65535], and whether
/// it had to be clamped.
fn kitti_value(f: f32) -> (u16, bool) {
    let scaled = (f64::from(f) * 64.0 + 32768.0).round();
    let clamped = scaled.clamp(0.0, 65535.0);
    (clamped as u16, clamped != scaled || !f.is_finite())
}

/// KITTI's flow PNG: 16-bit RGB, R and G the flow's u and v as `value · 64 + 2¹⁵`, B validity
/// (`visible` = 1 and the flow inside ±[`KITTI_RANGE`]).
pub fn encode_kitti(width: usize, height: usize, xy: &[[f32; 2]], visible: &[f32]) -> Result<Vec<u8>> {
    ensure!(xy.len() == width * height && visible.len() == xy.len(), "buffers of the wrong size for {width}×{height}");
    let mut data = Vec::with_capacity(xy.len() * 3);
    for ([u, v], &seen) in xy.iter().zip(visible) {
        let ((r, r_clamped), (g, g_clamped)) = (kitti_value(*u), kitti_value(*v));
        data.extend_from_slice(&[r, g, u16::from(seen > 0.5 && !r_clamped && !g_clamped)]);
    }
    let image: image::ImageBuffer<image::Rgb<u16>, Vec<u16>> =
        image::ImageBuffer::from_raw(u32::try_from(width)?, u32::try_from(height)?, data).context("image size")?;
    let mut png = std::io::Cursor::new(Vec::new());
    image.write_to(&mut png, image::ImageFormat::Png)?;
    Ok(png.into_inner())
}

/// A colour PFM of the flow: `PF\n<w> <h>\n-1\n`, then (u, v, 0) float32 LE per pixel, rows
/// from the bottom.
pub fn encode_pfm(width: usize, height: usize, xy: &[[f32; 2]]) -> Result<Vec<u8>> {
    ensure!(xy.len() == width * height, "{} flow vectors for {width}×{height}", xy.len());
    let mut out = format!("PF\n{width} {height}\n-1\n").into_bytes();
    out.reserve(xy.len() * 12);
    for row in xy.chunks_exact(width.max(1)).rev() {
        for [u, v] in row {
            for value in [*u, *v, 0.0] {
                out.extend_from_slice(&value.to_le_bytes());
            }
        }
    }
    Ok(out)
}

/// The file of pair K:J in a sample's folder.
pub fn file_name(pair: Pair, format: FlowFormat) -> String {
    format!("flow_{}_to_{}.{}", pair.0, pair.1, format.extension())
}

/// The pairs a frame file carries: frame K's `flow_to_J` for every J whose channels it has.
fn carried_pairs(k: usize, frame: &ExrChannels, frames: usize) -> Vec<Pair> {
    (0..frames).filter(|&j| j != k && flow_to(j).iter().all(|name| frame.has(name))).map(|j| (k, j)).collect()
}

/// Exports the flows of `pairs` (every flow each sample carries when `None`) of every sample.
pub fn export(
    dataset: &Path,
    out: &Path,
    format: FlowFormat,
    pairs: Option<&[Pair]>,
    progress: &mut dyn FnMut(&str),
) -> Result<String> {
    let samples = source::read_samples(dataset)?;
    if samples.is_empty() {
        bail!("{} lists no samples: nothing to export", dataset.join("manifest.jsonl").display());
    }
    check_out(out)?;
    let mut listed = Vec::new();
    let mut files = 0usize;
    for sample in &samples {
        let written = export_sample(sample, out, format, pairs)?;
        files += written.len();
        progress(&format!(
            "wrote       {} ({} files)",
            Path::new(&sample.split).join(&sample.id).display(),
            written.len()
        ));
        listed.push(json!({"id": sample.id, "split": sample.split, "files": written}));
    }
    let index = json!({
        "format": FORMAT,
        "contract": quintet_contract::QUINTUPLET_FORMAT,
        "flow_format": format.name(),
        "convention": CONVENTION,
        "pairs": pairs.map_or(json!("every flow each sample carries"), |p| json!(p.iter().map(|(k, j)| [k, j]).collect::<Vec<_>>())),
        "samples": listed,
    });
    write_atomic(&out.join(INDEX), &serde_json::to_vec_pretty(&index)?)?;
    Ok(format!("{} {} files of {} samples: {}\n", files, format.name(), samples.len(), out.join(INDEX).display()))
}

/// Refuses an `--out` that is neither new, empty nor an earlier flow export.
fn check_out(out: &Path) -> Result<()> {
    let index = out.join(INDEX);
    if index.is_file() {
        let earlier: Value = serde_json::from_slice(&std::fs::read(&index)?)
            .with_context(|| format!("{} is not valid JSON; remove it to export afresh", index.display()))?;
        if earlier["format"] != FORMAT {
            bail!("{} is a {} export, this writes {FORMAT}; choose another --out", index.display(), earlier["format"]);
        }
        return Ok(());
    }
    let occupied = std::fs::read_dir(out).map(|mut entries| entries.next().is_some()).unwrap_or(false);
    if occupied {
        bail!("{} is not empty and holds no {INDEX} of an earlier export; choose a new or empty --out", out.display());
    }
    Ok(())
}

/// Writes one sample's flow files; returns their index entries.
fn export_sample(sample: &Sample, out: &Path, format: FlowFormat, pairs: Option<&[Pair]>) -> Result<Vec<Value>> {
    let count = sample.frames.len();
    let dir = out.join(&sample.split).join(&sample.id);
    let mut written = Vec::new();
    let sources: Vec<usize> = match pairs {
        Some(pairs) => {
            for &(k, j) in pairs {
                ensure!(k < count && j < count, "pair {k}:{j}: sample {} has frames 0 to {}", sample.id, count - 1);
            }
            let mut ks: Vec<usize> = pairs.iter().map(|p| p.0).collect();
            ks.sort_unstable();
            ks.dedup();
            ks
        }
        None => (0..count).collect(),
    };
    for k in sources {
        let record = &sample.frames[k];
        sample.read(record)?; // checked against sample.json's sha256 first
        let frame = ExrChannels::read(&sample.dir.join(&record.name))?;
        let frame_pairs: Vec<Pair> = match pairs {
            Some(pairs) => pairs.iter().copied().filter(|p| p.0 == k).collect(),
            None => carried_pairs(k, &frame, count),
        };
        let (width, height) = (frame.width(), frame.height());
        for pair in frame_pairs {
            let [x, y, v] = flow_to(pair.1);
            let missing = || format!("{} has no {x}: the sample carries no flow {}:{}", record.name, pair.0, pair.1);
            let (fx, fy) = (frame.float(&x).with_context(missing)?, frame.float(&y).with_context(missing)?);
            let xy: Vec<[f32; 2]> = fx.iter().zip(fy).map(|(&u, &v)| [u, v]).collect();
            let encoded = match format {
                FlowFormat::Flo => encode_flo(width, height, &xy)?,
                FlowFormat::Pfm => encode_pfm(width, height, &xy)?,
                FlowFormat::Kitti => encode_kitti(width, height, &xy, frame.float(&v).with_context(missing)?)?,
            };
            let name = file_name(pair, format);
            write_atomic(&dir.join(&name), &encoded)?;
            let path = format!("{}/{}/{name}", sample.split, sample.id);
            written.push(json!({"from": pair.0, "to": pair.1, "path": path}));
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 3;
    const H: usize = 2;

    fn flow() -> Vec<[f32; 2]> {
        vec![[0.0, 0.0], [1.5, -2.25], [-0.015625, 100.0], [511.9, -511.9], [600.0, 0.0], [-3.0, 7.0]]
    }

    #[test]
    fn pairs_read_as_k_to_j() {
        assert_eq!(parse_pairs("2:0,2:4"), Ok(vec![(2, 0), (2, 4)]));
        assert_eq!(parse_pairs(" 0:4 "), Ok(vec![(0, 4)]));
        for bad in ["", "2", "2:2", "a:1", "1:0,1:0", "1-2"] {
            assert!(parse_pairs(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn flo_is_pieh_then_the_size_then_uv_rows_from_the_top() {
        let bytes = encode_flo(W, H, &flow()).unwrap();
        assert_eq!(&bytes[..4], b"PIEH");
        assert_eq!(f32::from_le_bytes(bytes[..4].try_into().unwrap()), 202021.25);
        assert_eq!(i32::from_le_bytes(bytes[4..8].try_into().unwrap()), 3);
        assert_eq!(i32::from_le_bytes(bytes[8..12].try_into().unwrap()), 2);
        assert_eq!(bytes.len(), 12 + W * H * 8);
        let floats: Vec<f32> = bytes[12..].chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
        assert_eq!(floats, flow().concat());
        assert!(encode_flo(2, 2, &flow()).is_err());
    }

    #[test]
    fn pfm_is_a_colour_pfm_with_rows_from_the_bottom() {
        let bytes = encode_pfm(W, H, &flow()).unwrap();
        let header = b"PF\n3 2\n-1\n";
        assert_eq!(&bytes[..header.len()], header);
        let floats: Vec<f32> =
            bytes[header.len()..].chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
        let f = flow();
        let expected: Vec<f32> = f[3..].iter().chain(&f[..3]).flat_map(|[u, v]| [*u, *v, 0.0]).collect();
        assert_eq!(floats, expected);
    }

    #[test]
    fn kitti_is_16_bit_rgb_with_validity() {
        let visible = [1.0, 1.0, 0.0, 1.0, 1.0, 1.0];
        let bytes = encode_kitti(W, H, &flow(), &visible).unwrap();
        let image = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png).unwrap();
        assert_eq!(image.color(), image::ColorType::Rgb16);
        let pixels = image.into_rgb16().into_raw();
        let decode = |c: u16| (f64::from(c) - 32768.0) / 64.0;
        for (i, ([u, v], &seen)) in flow().iter().zip(&visible).enumerate() {
            let [r, g, b] = [pixels[3 * i], pixels[3 * i + 1], pixels[3 * i + 2]];
            let in_range = u.abs() < KITTI_RANGE && v.abs() < KITTI_RANGE;
            assert_eq!(b, u16::from(seen > 0.5 && in_range), "pixel {i}");
            if in_range {
                assert!((decode(r) - f64::from(*u)).abs() <= 1.0 / 128.0, "pixel {i}: {r}");
                assert!((decode(g) - f64::from(*v)).abs() <= 1.0 / 128.0, "pixel {i}: {g}");
            }
        }
        assert_eq!(pixels[..3], [32768, 32768, 1]);
        assert_eq!(pixels[3 * 4], 65535, "600 px is clamped (and invalid)");
        assert_eq!(encode_kitti(W, H, &flow(), &visible).unwrap(), bytes, "deterministic");
    }
}
