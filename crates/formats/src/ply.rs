//! Stanford PLY (ASCII and binary, through `ply-rs-bw`), optionally gzipped.
//!
//! Reads `vertex` (x, y, z; optional nx, ny, nz; optional u, v or s, t or texture_u,
//! texture_v) and `face` (`vertex_indices` or `vertex_index`, polygons fanned in order);
//! other elements are read past. Counts in the header are not trusted: nothing is
//! allocated ahead for them, and every face index is checked.

use crate::error::{FormatError, Location};
use crate::io;
use glam::{Vec2, Vec3};
use ply_rs_bw::parser::{ParseError, Parser, Reader};
use ply_rs_bw::ply::{DefaultElement, Property, PropertyAccess, PropertyAccessResult};
use std::path::Path;

/// A parsed PLY mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlyMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Per-vertex normals, when the file has them.
    pub normals: Vec<Vec3>,
    /// Per-vertex texture coordinates, when the file has them.
    pub uvs: Vec<Vec2>,
    /// Triangles in file order, polygons fanned.
    pub indices: Vec<[u32; 3]>,
}

#[derive(Default)]
struct Vertex {
    p: [f32; 3],
    n: [f32; 3],
    uv: [f32; 2],
    /// Bits 0–2: nx, ny, nz seen; bits 3–4: u, v seen.
    seen: u8,
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(x) => f64::from(x),
        Property::UChar(x) => f64::from(x),
        Property::Short(x) => f64::from(x),
        Property::UShort(x) => f64::from(x),
        Property::Int(x) => f64::from(x),
        Property::UInt(x) => f64::from(x),
        Property::Float(x) => f64::from(x),
        Property::Double(x) => x,
        _ => return None,
    })
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Self::default()
    }
    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        let Some(x) = scalar(&property) else { return PropertyAccessResult::Ignored };
        let x = x as f32;
        match name {
            "x" => self.p[0] = x,
            "y" => self.p[1] = x,
            "z" => self.p[2] = x,
            "nx" => (self.n[0], self.seen) = (x, self.seen | 1),
            "ny" => (self.n[1], self.seen) = (x, self.seen | 2),
            "nz" => (self.n[2], self.seen) = (x, self.seen | 4),
            "u" | "s" | "texture_u" | "texture_s" => (self.uv[0], self.seen) = (x, self.seen | 8),
            "v" | "t" | "texture_v" | "texture_t" => (self.uv[1], self.seen) = (x, self.seen | 16),
            _ => return PropertyAccessResult::Ignored,
        }
        PropertyAccessResult::Set
    }
}

#[derive(Default)]
struct Face {
    indices: Vec<i64>,
}

impl PropertyAccess for Face {
    fn new() -> Self {
        Self::default()
    }
    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        if name != "vertex_indices" && name != "vertex_index" {
            return PropertyAccessResult::Ignored;
        }
        self.indices = match property {
            Property::ListChar(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUChar(v) => v.into_iter().map(i64::from).collect(),
            Property::ListShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListInt(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUInt(v) => v.into_iter().map(i64::from).collect(),
            _ => return PropertyAccessResult::UnsupportedType,
        };
        PropertyAccessResult::Set
    }
}

fn ply_error(path: &Path, e: &ParseError) -> FormatError {
    // The parser's message starts with its own "Line N: "; keep only the message.
    let text = e.to_string();
    let message =
        text.split_once(": ").filter(|(head, _)| head.starts_with("Line ")).map_or(text.as_str(), |(_, m)| m);
    let message = message.lines().next().unwrap_or(message).trim().to_owned();
    let message = if message.is_empty() { "malformed PLY file".to_owned() } else { message };
    match e.line() {
        Some(line) => FormatError::at(Location { file: path.to_path_buf(), line, column: 0 }, message),
        None => FormatError::invalid(path, message),
    }
}

/// Reads the PLY file at `path` (`.gz` is decompressed).
///
/// # Errors
/// A malformed or truncated file, a face index out of range, or no `vertex` element.
pub fn read_ply(path: &Path) -> Result<PlyMesh, FormatError> {
    parse_ply(path, io::open(path)?)
}

/// Reads a PLY file from `source`; `path` names it in messages.
///
/// # Errors
/// As [`read_ply`].
pub fn parse_ply(path: &Path, source: impl std::io::BufRead) -> Result<PlyMesh, FormatError> {
    let mut reader = Reader::new(source);
    let header = Parser::<DefaultElement>::new().read_header(&mut reader).map_err(|e| ply_error(path, &e))?;
    if !header.elements.contains_key("vertex") {
        return Err(FormatError::invalid(path, "the PLY header declares no \"vertex\" element"));
    }
    let mut out = PlyMesh::default();
    let mut faces: Vec<Face> = Vec::new();
    for (name, element) in &header.elements {
        match name.as_str() {
            "vertex" => {
                let has = |p: &str| element.properties.contains_key(p);
                if !(has("x") && has("y") && has("z")) {
                    return Err(FormatError::invalid(path, "the PLY vertex element lacks x, y or z"));
                }
                let vs = Parser::<Vertex>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(|e| ply_error(path, &e))?;
                let with_normals = vs.iter().all(|v| v.seen & 7 == 7);
                let with_uvs = vs.iter().all(|v| v.seen & 24 == 24);
                out.positions = vs.iter().map(|v| Vec3::from(v.p)).collect();
                if with_normals && !vs.is_empty() {
                    out.normals = vs.iter().map(|v| Vec3::from(v.n)).collect();
                }
                if with_uvs && !vs.is_empty() {
                    out.uvs = vs.iter().map(|v| Vec2::from(v.uv)).collect();
                }
            }
            "face" => {
                faces = Parser::<Face>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(|e| ply_error(path, &e))?;
            }
            _ => {
                Parser::<DefaultElement>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(|e| ply_error(path, &e))?;
            }
        }
    }
    let n = out.positions.len() as i64;
    for (f, face) in faces.iter().enumerate() {
        if face.indices.len() < 3 {
            return Err(FormatError::invalid(
                path,
                format!("face {f} has {} vertices (at least 3 needed)", face.indices.len()),
            ));
        }
        if let Some(&bad) = face.indices.iter().find(|&&i| i < 0 || i >= n) {
            return Err(FormatError::invalid(
                path,
                format!("face {f} uses vertex {bad}, but the file has {n} vertices"),
            ));
        }
        let c: Vec<u32> = face.indices.iter().map(|&i| i as u32).collect();
        for i in 1..c.len() - 1 {
            out.indices.push([c[0], c[i], c[i + 1]]);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn write_temp(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("whitted-ply-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::File::create(&p).unwrap().write_all(bytes).unwrap();
        p
    }

    const QUAD: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
        property float nx\nproperty float ny\nproperty float nz\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
        0 0 0 0 0 1\n1 0 0 0 0 1\n1 1 0 0 0 1\n0 1 0 0 0 1\n4 0 1 2 3\n";

    #[test]
    fn ascii_quad_with_normals() {
        let m = read_ply(&write_temp("quad.ply", QUAD.as_bytes())).unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.normals, vec![Vec3::Z; 4]);
        assert_eq!(m.indices, vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn binary_little_endian_with_gzip() {
        let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
        for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
            for c in v {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
        bytes.push(3);
        for i in [0u32, 1, 2] {
            bytes.extend_from_slice(&i.to_le_bytes());
        }
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        gz.write_all(&bytes).unwrap();
        let m = read_ply(&write_temp("tri.ply.gz", &gz.finish().unwrap())).unwrap();
        assert_eq!(m.positions[1], Vec3::X);
        assert_eq!(m.indices, vec![[0, 1, 2]]);
    }

    #[test]
    fn malformed_files_are_refused_with_a_reason() {
        let claims_more = QUAD.replace("element vertex 4", "element vertex 4000000000");
        let e = read_ply(&write_temp("more.ply", claims_more.as_bytes())).unwrap_err();
        assert!(e.to_string().contains("more.ply"), "{e}");
        let bad_index = QUAD.replace("4 0 1 2 3", "4 0 1 2 9");
        let e = read_ply(&write_temp("idx.ply", bad_index.as_bytes())).unwrap_err().to_string();
        assert!(e.contains("face 0 uses vertex 9, but the file has 4 vertices"), "{e}");
        let e = read_ply(&write_temp("nohdr.ply", b"hello\n")).unwrap_err().to_string();
        assert!(e.contains("nohdr.ply"), "{e}");
        let truncated = &QUAD[..QUAD.len() - 12];
        let e = read_ply(&write_temp("trunc.ply", truncated.as_bytes())).unwrap_err().to_string();
        assert!(e.contains("trunc.ply"), "{e}");
    }
}
