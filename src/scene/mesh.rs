//! Triangle meshes from Tungsten's binary `.wo3` files and Wavefront `.obj` files.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

/// A triangle mesh in object space.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    pub source: PathBuf,
    pub positions: Vec<[f32; 3]>,
    /// Per-vertex normals, when the file has them.
    pub normals: Option<Vec<[f32; 3]>>,
    /// Per-vertex texture coordinates, when the file has them (v as in the file).
    pub uvs: Option<Vec<[f32; 2]>>,
    pub triangles: Vec<[u32; 3]>,
    /// Per-triangle material index (`.wo3` only).
    pub materials: Option<Vec<i32>>,
}

impl Mesh {
    /// Loads a `.wo3` or `.obj` file, chosen by extension.
    pub fn load(path: &Path) -> Result<Mesh> {
        let bytes = std::fs::read(path).with_context(|| format!("cannot read mesh {}", path.display()))?;
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        let mesh = match ext.as_str() {
            "wo3" => parse_wo3(&bytes),
            "obj" => parse_obj(&String::from_utf8_lossy(&bytes)),
            _ => bail!("unsupported mesh format `.{ext}` (quintet reads .obj and .wo3)"),
        }
        .with_context(|| format!("cannot read mesh {}", path.display()))?;
        Ok(Mesh { source: path.to_path_buf(), ..mesh })
    }

    /// The sum of the triangles' areas after applying `transform` to every vertex.
    pub fn area(&self, transform: impl Fn([f32; 3]) -> glam::DVec3) -> f64 {
        let world: Vec<glam::DVec3> = self.positions.iter().map(|&p| transform(p)).collect();
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| world[i as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }
}

/// Reads Tungsten's `.wo3`: u64 vertex count; per vertex f32 position[3], normal[3], uv[2];
/// u64 triangle count; per triangle u32 v0, v1, v2 and i32 material index (little endian).
pub fn parse_wo3(bytes: &[u8]) -> Result<Mesh> {
    let mut reader = Reader { bytes, pos: 0 };
    let vertex_count = reader.count(32, "vertices")?;
    let mut positions = Vec::with_capacity(vertex_count);
    let mut normals = Vec::with_capacity(vertex_count);
    let mut uvs = Vec::with_capacity(vertex_count);
    for _ in 0..vertex_count {
        positions.push([reader.f32()?, reader.f32()?, reader.f32()?]);
        normals.push([reader.f32()?, reader.f32()?, reader.f32()?]);
        uvs.push([reader.f32()?, reader.f32()?]);
    }
    let triangle_count = reader.count(16, "triangles")?;
    let mut triangles = Vec::with_capacity(triangle_count);
    let mut materials = Vec::with_capacity(triangle_count);
    for i in 0..triangle_count {
        let tri = [reader.u32()?, reader.u32()?, reader.u32()?];
        if let Some(&bad) = tri.iter().find(|&&v| v as usize >= vertex_count) {
            bail!("triangle {i} refers to vertex {bad}, but there are only {vertex_count} vertices");
        }
        triangles.push(tri);
        materials.push(reader.u32()? as i32);
    }
    if reader.pos != bytes.len() {
        bail!("{} bytes left over after {triangle_count} triangles: not a .wo3 file?", bytes.len() - reader.pos);
    }
    Ok(Mesh {
        source: PathBuf::new(),
        positions,
        normals: Some(normals),
        uvs: Some(uvs),
        triangles,
        materials: Some(materials),
    })
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N]> {
        let chunk = self
            .bytes
            .get(self.pos..self.pos + N)
            .with_context(|| format!("file ends early, at byte {} of {}", self.pos, self.bytes.len()))?;
        self.pos += N;
        Ok(chunk.try_into().expect("length checked"))
    }

    fn f32(&mut self) -> Result<f32> {
        self.take().map(f32::from_le_bytes)
    }

    fn u32(&mut self) -> Result<u32> {
        self.take().map(u32::from_le_bytes)
    }

    /// A u64 element count, checked against the bytes that remain for `size`-byte elements.
    fn count(&mut self, size: usize, what: &str) -> Result<usize> {
        let n = u64::from_le_bytes(self.take()?);
        let remaining = (self.bytes.len() - self.pos) as u64;
        if n.checked_mul(size as u64).is_none_or(|b| b > remaining) {
            bail!("header says {n} {what}, but only {remaining} bytes follow");
        }
        Ok(n as usize)
    }
}

/// Reads a Wavefront OBJ: `v`, `vt`, `vn` and `f` (polygons are fanned into triangles;
/// negative indices count from the end). Vertices are shared where position, uv and normal
/// indices all agree. Other statements (`o`, `g`, `usemtl`, `s`, …) are ignored, as Tungsten
/// does for a mesh primitive.
pub fn parse_obj(text: &str) -> Result<Mesh> {
    let mut file_positions = Vec::new();
    let mut file_uvs = Vec::new();
    let mut file_normals = Vec::new();
    let mut mesh = Mesh::default();
    let mut uvs = Vec::new();
    let mut normals = Vec::new();
    let mut vertex_of: HashMap<(usize, Option<usize>, Option<usize>), u32> = HashMap::new();
    let (mut any_uv, mut any_normal) = (false, false);

    for (line_index, line) in text.lines().enumerate() {
        let line_no = line_index + 1;
        let mut words = line.split_whitespace();
        let Some(keyword) = words.next() else { continue };
        let numbers = |words: std::str::SplitWhitespace, n: usize| -> Result<Vec<f32>> {
            let values: Vec<f32> = words
                .take(n)
                .map(|w| w.parse::<f32>().with_context(|| format!("line {line_no}: `{w}` is not a number")))
                .collect::<Result<_>>()?;
            if values.len() < n.min(2) {
                bail!("line {line_no}: `{keyword}` needs {n} numbers");
            }
            Ok(values)
        };
        match keyword {
            "v" => {
                let v = numbers(words, 3)?;
                file_positions.push([v[0], v[1], *v.get(2).unwrap_or(&0.0)]);
            }
            "vt" => {
                let v = numbers(words, 2)?;
                file_uvs.push([v[0], v[1]]);
            }
            "vn" => {
                let v = numbers(words, 3)?;
                file_normals.push([v[0], v[1], *v.get(2).unwrap_or(&0.0)]);
            }
            "f" => {
                let mut corners = Vec::new();
                for word in words {
                    let mut parts = word.split('/');
                    let resolve = |part: Option<&str>, len: usize, what: &str| -> Result<Option<usize>> {
                        match part {
                            None | Some("") => Ok(None),
                            Some(text) => {
                                let i: i64 = text
                                    .parse()
                                    .with_context(|| format!("line {line_no}: `{word}` is not a face corner"))?;
                                let index = if i < 0 { len as i64 + i } else { i - 1 };
                                if index < 0 || index as usize >= len {
                                    bail!("line {line_no}: {what} index {i} is out of range (there are {len})");
                                }
                                Ok(Some(index as usize))
                            }
                        }
                    };
                    let p = resolve(parts.next(), file_positions.len(), "vertex")?
                        .with_context(|| format!("line {line_no}: face corner `{word}` has no vertex"))?;
                    let t = resolve(parts.next(), file_uvs.len(), "texture coordinate")?;
                    let n = resolve(parts.next(), file_normals.len(), "normal")?;
                    any_uv |= t.is_some();
                    any_normal |= n.is_some();
                    let next = mesh.positions.len() as u32;
                    let index = *vertex_of.entry((p, t, n)).or_insert_with(|| {
                        mesh.positions.push(file_positions[p]);
                        uvs.push(t.map_or([0.0; 2], |t| file_uvs[t]));
                        normals.push(n.map_or([0.0; 3], |n| file_normals[n]));
                        next
                    });
                    corners.push(index);
                }
                if corners.len() < 3 {
                    bail!("line {line_no}: a face needs at least 3 corners");
                }
                for i in 1..corners.len() - 1 {
                    mesh.triangles.push([corners[0], corners[i], corners[i + 1]]);
                }
            }
            _ => {}
        }
    }
    mesh.uvs = any_uv.then_some(uvs);
    mesh.normals = any_normal.then_some(normals);
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_fans_polygons_and_shares_vertices() {
        let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 1\nf 1/1 2/1 3/2 4/2\nf -4/1 -2/2 -1/2\n";
        let mesh = parse_obj(obj).unwrap();
        assert_eq!(mesh.triangles.len(), 3);
        assert_eq!(mesh.positions.len(), 4, "the second face reuses three corners");
        assert!(mesh.uvs.is_some());
        assert!(mesh.normals.is_none());
    }

    #[test]
    fn obj_errors_name_the_line() {
        let err = parse_obj("v 0 0 0\nf 1 2 3\n").unwrap_err().to_string();
        assert!(err.contains("line 2") && err.contains("out of range"), "{err}");
        let err = parse_obj("v 0 x 0\n").unwrap_err().to_string();
        assert!(err.contains("line 1"), "{err}");
    }

    #[test]
    fn wo3_round_trip_and_truncation() {
        let mut bytes = Vec::new();
        bytes.extend_from_slice(&3u64.to_le_bytes());
        for i in 0..3 {
            for v in [i as f32, 0.0, 0.0, 0.0, 1.0, 0.0, 0.5, 0.25] {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
        bytes.extend_from_slice(&1u64.to_le_bytes());
        for v in [0u32, 1, 2, 7] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        let mesh = parse_wo3(&bytes).unwrap();
        assert_eq!(mesh.positions[2], [2.0, 0.0, 0.0]);
        assert_eq!(mesh.normals.as_ref().unwrap()[0], [0.0, 1.0, 0.0]);
        assert_eq!(mesh.uvs.as_ref().unwrap()[1], [0.5, 0.25]);
        assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
        assert_eq!(mesh.materials, Some(vec![7]));
        assert!(parse_wo3(&bytes[..bytes.len() - 1]).is_err());
        let mut huge = bytes.clone();
        huge[..8].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(parse_wo3(&huge).unwrap_err().to_string().contains("only"));
    }
}
