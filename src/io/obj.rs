//! Wavefront OBJ: a planar triangulated surface in z = const. Polygons are fanned into
//! triangles; normals, texture coordinates, groups and materials are ignored.

use nalgebra::Point2;

use super::msh::check_planar;
use super::{IoError, Lines};
use crate::mesh::TriMesh2d;

const FORMAT: &str = "OBJ";

/// Parses an OBJ file holding a planar triangle mesh.
pub fn parse_obj(text: &str) -> Result<TriMesh2d, IoError> {
    let mut lines = Lines::new(text, FORMAT);
    let mut verts = Vec::new();
    let mut zs = Vec::new();
    let mut tris = Vec::new();
    while let Some(line) = lines.next_line() {
        let mut parts = line.split_whitespace();
        match parts.next() {
            Some("v") => {
                let c: Vec<f64> =
                    lines.numbers(&parts.collect::<Vec<_>>().join(" "), "vertex coordinates")?;
                if c.len() < 2 {
                    return Err(lines.err("a vertex needs at least x and y".into()));
                }
                verts.push(Point2::new(c[0], c[1]));
                zs.push(c.get(2).copied().unwrap_or(0.0));
            }
            Some("f") => {
                let mut idx = Vec::new();
                for tok in parts {
                    let first = tok.split('/').next().unwrap_or("");
                    let i: i64 = first
                        .parse()
                        .map_err(|_| lines.err(format!("bad face index {tok:?}")))?;
                    let n = verts.len() as i64;
                    let k = if i > 0 { i - 1 } else { n + i };
                    if i == 0 || k < 0 || k >= n {
                        return Err(
                            lines.err(format!("face index {i} refers to no vertex defined so far ({n})"))
                        );
                    }
                    idx.push(k as usize);
                }
                if idx.len() < 3 {
                    return Err(lines.err("a face needs at least 3 vertices".into()));
                }
                for k in 1..idx.len() - 1 {
                    tris.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            Some("vn" | "vt" | "vp" | "o" | "g" | "s" | "usemtl" | "mtllib" | "l" | "p") | None => {}
            Some(c) if c.starts_with('#') => {}
            Some(other) => return Err(lines.err(format!("unknown OBJ statement {other:?}"))),
        }
    }
    if tris.is_empty() {
        return Err(IoError::Nothing {
            format: FORMAT,
            what: "no faces",
        });
    }
    let mut used = vec![false; verts.len()];
    for t in &tris {
        for &v in t {
            used[v] = true;
        }
    }
    let (mut z_min, mut z_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for (z, _) in zs.iter().zip(&used).filter(|(_, u)| **u) {
        z_min = z_min.min(*z);
        z_max = z_max.max(*z);
    }
    check_planar(FORMAT, &verts, z_min, z_max)?;
    Ok(TriMesh2d::from_raw(verts, tris)?)
}
