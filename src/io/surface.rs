//! Closed triangle surfaces in space: STL (ASCII and binary, through `stl_io`) and PLY
//! (ASCII and binary, through `ply-rs-bw`; a `vertex` element with x, y, z and a `face`
//! element with a `vertex_indices` or `vertex_index` list, polygons fanned).

use std::io::Cursor;

use nalgebra::Point3;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};

use super::IoError;

/// A triangle surface as read: vertex positions and vertex index triples.
pub type Surface = (Vec<Point3<f64>>, Vec<[usize; 3]>);

/// Reads an STL file (ASCII or binary). Corners with identical coordinates are merged.
pub fn read_stl_surface(data: &[u8]) -> Result<Surface, IoError> {
    let mesh = stl_io::read_stl(&mut Cursor::new(data)).map_err(|e| IoError::Parse {
        format: "STL",
        line: 0,
        message: e.to_string(),
    })?;
    if mesh.faces.is_empty() {
        return Err(IoError::Nothing {
            format: "STL",
            what: "no triangles",
        });
    }
    let verts = mesh
        .vertices
        .iter()
        .map(|v| Point3::new(v.0[0] as f64, v.0[1] as f64, v.0[2] as f64))
        .collect();
    let tris = mesh.faces.iter().map(|f| f.vertices).collect();
    Ok((verts, tris))
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v as f64,
        Property::UChar(v) => v as f64,
        Property::Short(v) => v as f64,
        Property::UShort(v) => v as f64,
        Property::Int(v) => v as f64,
        Property::UInt(v) => v as f64,
        Property::Float(v) => v as f64,
        Property::Double(v) => v,
        _ => return None,
    })
}

fn index_list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListInt(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUInt(v) => v.iter().map(|&x| x as i64).collect(),
        _ => return None,
    })
}

/// Reads a PLY file (ASCII or binary) holding a polygon surface.
pub fn read_ply_surface(data: &[u8]) -> Result<Surface, IoError> {
    const FORMAT: &str = "PLY";
    let err = |message: String| IoError::Parse {
        format: FORMAT,
        line: 0,
        message,
    };
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut Cursor::new(data))
        .map_err(|e| err(e.to_string()))?;
    let vertices = ply
        .payload
        .get("vertex")
        .ok_or_else(|| err("no vertex element".into()))?;
    let mut verts = Vec::with_capacity(vertices.len());
    for (i, v) in vertices.iter().enumerate() {
        let c = |k: &str| {
            v.get(k)
                .and_then(scalar)
                .ok_or_else(|| err(format!("vertex {i} has no numeric {k}")))
        };
        verts.push(Point3::new(c("x")?, c("y")?, c("z")?));
    }
    let faces = ply.payload.get("face").ok_or(IoError::Nothing {
        format: FORMAT,
        what: "no face element",
    })?;
    let mut tris = Vec::new();
    for (i, f) in faces.iter().enumerate() {
        let list = f
            .get("vertex_indices")
            .or_else(|| f.get("vertex_index"))
            .and_then(index_list)
            .ok_or_else(|| err(format!("face {i} has no vertex_indices list")))?;
        if list.len() < 3 {
            return Err(err(format!("face {i} has {} vertices", list.len())));
        }
        let mut idx = Vec::with_capacity(list.len());
        for &k in &list {
            if k < 0 || k as usize >= verts.len() {
                return Err(err(format!(
                    "face {i} refers to vertex {k}, but there are {}",
                    verts.len()
                )));
            }
            idx.push(k as usize);
        }
        for k in 1..idx.len() - 1 {
            tris.push([idx[0], idx[k], idx[k + 1]]);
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
