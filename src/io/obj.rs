//! Wavefront OBJ: a planar triangulated surface in z = const (a 2D mesh), or a closed
//! triangle surface in space (the boundary of a solid). Polygons are fanned into
//! triangles; normals, texture coordinates, groups and materials are ignored.

use nalgebra::{Point2, Point3};

use super::msh::check_planar;
use super::{IoError, Lines};
use crate::mesh::TriMesh2d;

const FORMAT: &str = "OBJ";

/// Vertex coordinates and triangles as an OBJ file lists them.
pub(crate) type RawObj = (Vec<[f64; 3]>, Vec<[usize; 3]>);

/// The vertices (x, y, z; z = 0 when absent) and fanned triangles of an OBJ file.
pub(crate) fn parse_obj_raw(text: &str) -> Result<RawObj, IoError> {
    let mut lines = Lines::new(text, FORMAT);
    let mut verts: Vec<[f64; 3]> = Vec::new();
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
                verts.push([c[0], c[1], c.get(2).copied().unwrap_or(0.0)]);
            }
            Some("f") => {
                let mut idx = Vec::new();
                for tok in parts {
                    let first = tok.split('/').next().unwrap_or("");
                    let i: i64 = first
                        .parse()
                        .map_err(|_| lines.err(format!("bad face index {tok:?}")))?;
                    let n = verts.len() as i64;
                    let k = if i > 0 { i - 1 } else { n.saturating_add(i) };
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
    Ok((verts, tris))
}

/// Whether the vertices the triangles use lie in one plane z = const (within 1e-9 of the
/// diagonal of all vertices in x and y), with the z range of those vertices.
pub(crate) fn planar_z(verts: &[[f64; 3]], tris: &[[usize; 3]]) -> (bool, f64, f64) {
    let mut used = vec![false; verts.len()];
    for t in tris {
        for &v in t {
            used[v] = true;
        }
    }
    let (mut z_min, mut z_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for (p, _) in verts.iter().zip(&used).filter(|(_, u)| **u) {
        z_min = z_min.min(p[2]);
        z_max = z_max.max(p[2]);
    }
    let xy: Vec<Point2<f64>> = verts.iter().map(|p| Point2::new(p[0], p[1])).collect();
    let planar = check_planar(FORMAT, &xy, z_min, z_max).is_ok();
    (planar, z_min, z_max)
}

/// Parses an OBJ file holding a planar triangle mesh.
pub fn parse_obj(text: &str) -> Result<TriMesh2d, IoError> {
    let (verts, tris) = parse_obj_raw(text)?;
    let (planar, z_min, z_max) = planar_z(&verts, &tris);
    if !planar {
        return Err(IoError::NotPlanar {
            format: FORMAT,
            z_min,
            z_max,
        });
    }
    let verts = verts.iter().map(|p| Point2::new(p[0], p[1])).collect();
    Ok(TriMesh2d::from_raw(verts, tris)?)
}

/// Parses an OBJ file holding a triangle surface in space (to be checked and meshed by
/// [`ClosedSurface`](crate::mesh::ClosedSurface)).
pub fn parse_obj_surface(text: &str) -> Result<super::Surface, IoError> {
    let (verts, tris) = parse_obj_raw(text)?;
    Ok((
        verts.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect(),
        tris,
    ))
}
