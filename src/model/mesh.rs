//! Triangle meshes for `<collision><geometry><mesh filename=…>`: STL (binary or ASCII) and
//! Wavefront OBJ (`v` and `f` lines; polygons are fanned into triangles), vertices in metres
//! after the URDF's `scale`. Identical vertices are not merged (parry needs only the triangles).

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

/// Vertices (m) and triangles of the mesh `filename` (relative to the folder of the URDF
/// `source`, or absolute; a `file://` prefix is accepted), each vertex scaled by `scale`. An
/// error message (for the caller to place) if the file is missing, of an unknown kind or
/// malformed.
pub(super) fn read(
    filename: &str,
    source: &str,
    scale: [f64; 3],
) -> Result<(Vec<Vector3<f64>>, Vec<[u32; 3]>), String> {
    if filename.starts_with("package://") {
        return Err(format!("mesh '{filename}': package:// paths need a ROS workspace; give a path relative to the URDF's folder"));
    }
    let rel = filename.strip_prefix("file://").unwrap_or(filename);
    let path: PathBuf = match Path::new(source).parent() {
        Some(dir) if Path::new(rel).is_relative() => dir.join(rel),
        _ => PathBuf::from(rel),
    };
    let bytes =
        std::fs::read(&path).map_err(|e| format!("mesh '{filename}' ({}): {e}", path.display()))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let (mut v, t) = match ext.as_deref() {
        Some("stl") => stl(&bytes),
        Some("obj") => obj(&String::from_utf8_lossy(&bytes)),
        _ => Err("flexarm reads .stl and .obj meshes; convert it to one of them".to_string()),
    }
    .map_err(|m| format!("mesh '{filename}' ({}): {m}", path.display()))?;
    if t.is_empty() {
        return Err(format!("mesh '{filename}': no triangles"));
    }
    for p in &mut v {
        *p = p.component_mul(&Vector3::from(scale));
    }
    Ok((v, t))
}

type Mesh = (Vec<Vector3<f64>>, Vec<[u32; 3]>);

fn stl(b: &[u8]) -> Result<Mesh, String> {
    // Binary: 80-byte header, u32 count, 50 bytes per triangle (normal, 3 vertices, u16).
    if b.len() >= 84 {
        let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as usize;
        if b.len() == 84 + 50 * n {
            let f = |o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]) as f64;
            let mut v = Vec::with_capacity(3 * n);
            let mut t = Vec::with_capacity(n);
            for k in 0..n {
                let o = 84 + 50 * k + 12;
                for j in 0..3 {
                    let q = o + 12 * j;
                    v.push(Vector3::new(f(q), f(q + 4), f(q + 8)));
                }
                let i = 3 * k as u32;
                t.push([i, i + 1, i + 2]);
            }
            return Ok((v, t));
        }
    }
    let text = std::str::from_utf8(b).map_err(|_| {
        "neither binary STL (size does not match its triangle count) nor ASCII STL".to_string()
    })?;
    let mut v = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        if w.next() == Some("vertex") {
            let c: Vec<f64> = w.filter_map(|x| x.parse().ok()).collect();
            if c.len() != 3 {
                return Err(format!("line {}: a vertex needs three numbers", ln + 1));
            }
            v.push(Vector3::new(c[0], c[1], c[2]));
        }
    }
    if v.len() % 3 != 0 {
        return Err(format!(
            "{} vertices: not a whole number of triangles",
            v.len()
        ));
    }
    let t = (0..v.len() as u32 / 3)
        .map(|k| [3 * k, 3 * k + 1, 3 * k + 2])
        .collect();
    Ok((v, t))
}

fn obj(text: &str) -> Result<Mesh, String> {
    let mut v = Vec::new();
    let mut t = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => {
                let c: Vec<f64> = w.take(3).filter_map(|x| x.parse().ok()).collect();
                if c.len() != 3 {
                    return Err(format!("line {}: a vertex needs three numbers", ln + 1));
                }
                v.push(Vector3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                // "i", "i/t", "i/t/n", "i//n"; 1-based, negative = from the end.
                let idx: Option<Vec<u32>> = w
                    .map(|x| {
                        let i: i64 = x.split('/').next()?.parse().ok()?;
                        let k = if i < 0 { v.len() as i64 + i } else { i - 1 };
                        (0..v.len() as i64).contains(&k).then_some(k as u32)
                    })
                    .collect();
                let idx = idx.filter(|i| i.len() >= 3).ok_or_else(|| {
                    format!("line {}: a face needs ≥ 3 valid vertex indices", ln + 1)
                })?;
                for k in 1..idx.len() - 1 {
                    t.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok((v, t))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube as OBJ (6 quads) reads as 12 triangles with volume 1 m³ (divergence
    /// theorem over outward faces: exact).
    #[test]
    fn obj_cube_has_unit_volume() {
        let cube = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
                    f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
        let (v, t) = obj(cube).unwrap();
        assert_eq!(t.len(), 12);
        let shape = crate::model::Shape::Mesh {
            file: "cube.obj".into(),
            vertices: v,
            triangles: t,
        };
        assert!((shape.volume() - 1.0).abs() < 1e-15);
    }
}
