//! TetGen `.node` / `.ele` pairs (ASCII): points, then 4-node tetrahedra referring to the
//! point numbers (0- or 1-based, as the `.node` file numbers them). Attributes and boundary
//! markers are ignored; `#` starts a comment.

use std::collections::HashMap;

use nalgebra::Point3;

use super::IoError;
use crate::mesh::TetMesh3d;

/// The non-empty lines of a file as number tokens, with line numbers.
fn rows(text: &str) -> impl Iterator<Item = (usize, Vec<&str>)> {
    text.lines().enumerate().filter_map(|(i, l)| {
        let t: Vec<&str> = l.split('#').next().unwrap_or("").split_whitespace().collect();
        (!t.is_empty()).then_some((i + 1, t))
    })
}

fn parse<T: std::str::FromStr>(
    format: &'static str,
    line: usize,
    tok: &str,
    what: &str,
) -> Result<T, IoError> {
    tok.parse().map_err(|_| IoError::Parse {
        format,
        line,
        message: format!("cannot read {what} from {tok:?}"),
    })
}

fn header(format: &'static str, text: &str, min: usize) -> Result<(usize, Vec<u64>), IoError> {
    let (line, toks) = rows(text).next().ok_or(IoError::Nothing {
        format,
        what: "no header line",
    })?;
    if toks.len() < min {
        return Err(IoError::Parse {
            format,
            line,
            message: format!("the header needs {min} numbers"),
        });
    }
    let h = toks
        .iter()
        .map(|t| parse(format, line, t, "the header"))
        .collect::<Result<Vec<u64>, _>>()?;
    Ok((line, h))
}

/// Parses a TetGen mesh from the texts of its `.node` and `.ele` files.
pub fn parse_tetgen(node: &str, ele: &str) -> Result<TetMesh3d, IoError> {
    const NODE: &str = "TetGen .node";
    const ELE: &str = "TetGen .ele";
    let (hline, h) = header(NODE, node, 2)?;
    let (count, dim) = (h[0], h[1]);
    if dim != 3 {
        return Err(IoError::Unsupported {
            format: NODE,
            what: format!("dimension {dim}"),
        });
    }
    let mut verts = Vec::new();
    let mut number: HashMap<i64, usize> = HashMap::new();
    for (line, t) in rows(node).skip(1) {
        if verts.len() as u64 == count {
            break;
        }
        if t.len() < 4 {
            return Err(IoError::Parse {
                format: NODE,
                line,
                message: "a point needs its number and x y z".into(),
            });
        }
        let id: i64 = parse(NODE, line, t[0], "a point number")?;
        let x: [f64; 3] = [
            parse(NODE, line, t[1], "x")?,
            parse(NODE, line, t[2], "y")?,
            parse(NODE, line, t[3], "z")?,
        ];
        if number.insert(id, verts.len()).is_some() {
            return Err(IoError::Parse {
                format: NODE,
                line,
                message: format!("point number {id} is used twice"),
            });
        }
        verts.push(Point3::new(x[0], x[1], x[2]));
    }
    if (verts.len() as u64) < count {
        return Err(IoError::Parse {
            format: NODE,
            line: hline,
            message: format!("{count} points announced, {} found", verts.len()),
        });
    }
    let (eline, h) = header(ELE, ele, 2)?;
    let (count, per) = (h[0], h[1]);
    if per != 4 {
        return Err(IoError::Unsupported {
            format: ELE,
            what: format!("{per}-node tetrahedra (softgrasp reads 4-node ones)"),
        });
    }
    let mut tets = Vec::new();
    for (line, t) in rows(ele).skip(1) {
        if tets.len() as u64 == count {
            break;
        }
        if t.len() < 5 {
            return Err(IoError::Parse {
                format: ELE,
                line,
                message: "a tetrahedron needs its number and 4 points".into(),
            });
        }
        let mut tet = [0usize; 4];
        for k in 0..4 {
            let id: i64 = parse(ELE, line, t[k + 1], "a point number")?;
            tet[k] = *number.get(&id).ok_or_else(|| IoError::Parse {
                format: ELE,
                line,
                message: format!("tetrahedron refers to point {id}, which the .node file does not define"),
            })?;
        }
        tets.push(tet);
    }
    if (tets.len() as u64) < count {
        return Err(IoError::Parse {
            format: ELE,
            line: eline,
            message: format!("{count} tetrahedra announced, {} found", tets.len()),
        });
    }
    Ok(TetMesh3d::from_raw(verts, tets)?)
}
