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
    check_ply_counts(data).map_err(err)?;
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

/// Checks the element counts of a PLY header against the data after it, before the parser
/// allocates and loops by them: each element takes at least one line (ASCII) or the bytes of
/// its scalar properties and list counts (binary), so a count the data cannot hold is an
/// error here instead of gigabytes of empty elements.
fn check_ply_counts(data: &[u8]) -> Result<(), String> {
    const END: &[u8] = b"end_header";
    let Some(at) = data.windows(END.len()).position(|w| w == END) else {
        return Err("no end_header line".into());
    };
    let header = String::from_utf8_lossy(&data[..at]);
    let body = data.len().saturating_sub(at + END.len());
    let mut ascii = true;
    // (name, count, least bytes per element)
    let mut elements: Vec<(String, u64, u64)> = Vec::new();
    let size = |t: &str| -> Option<u64> {
        Some(match t {
            "char" | "int8" | "uchar" | "uint8" => 1,
            "short" | "int16" | "ushort" | "uint16" => 2,
            "int" | "int32" | "uint" | "uint32" | "float" | "float32" => 4,
            "double" | "float64" => 8,
            _ => return None,
        })
    };
    for line in header.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["format", f, ..] => ascii = *f == "ascii",
            ["element", name, count] => {
                let count: u64 = count
                    .parse()
                    .map_err(|_| format!("element {name} has count {count:?}, not a number"))?;
                elements.push((name.to_string(), count, 0));
            }
            ["property", "list", count_type, item_type, _] => {
                let (c, _) = size(count_type)
                    .zip(size(item_type))
                    .ok_or_else(|| format!("unknown list property types in {line:?}"))?;
                if let Some(e) = elements.last_mut() {
                    e.2 += c;
                }
            }
            ["property", t, _] => {
                let b = size(t).ok_or_else(|| format!("unknown property type in {line:?}"))?;
                if let Some(e) = elements.last_mut() {
                    e.2 += b;
                }
            }
            _ => {}
        }
    }
    let mut need = 0u64;
    for (name, count, bytes) in &elements {
        let least = if ascii { 1 } else { (*bytes).max(1) };
        need = need.saturating_add(count.saturating_mul(least));
        if need > body as u64 {
            return Err(format!(
                "element {name} has {count} entries, more than the {body} bytes after the header can hold"
            ));
        }
    }
    Ok(())
}
