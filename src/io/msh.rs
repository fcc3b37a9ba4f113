//! Gmsh MSH files: read 4.1 and 2.2 ASCII (3-node triangles; point and line elements and
//! unreferenced nodes are ignored), write 4.1 ASCII.

use std::collections::HashMap;
use std::fmt::Write;

use nalgebra::Point2;

use super::{IoError, Lines};
use crate::mesh::TriMesh2d;

const FORMAT: &str = "MSH";

/// Gmsh element types that may accompany triangles and are skipped: points, lines.
fn is_ignored(ty: u32) -> bool {
    matches!(ty, 15 | 1 | 8 | 26 | 27 | 28)
}

fn element_name(ty: u32) -> &'static str {
    match ty {
        3 => "4-node quadrangle",
        4 => "4-node tetrahedron",
        5 => "8-node hexahedron",
        6 => "6-node prism",
        7 => "5-node pyramid",
        9 => "6-node triangle",
        10 => "9-node quadrangle",
        11 => "10-node tetrahedron",
        16 => "8-node quadrangle",
        20..=25 => "higher-order triangle",
        _ => "element",
    }
}

/// Parses a Gmsh MSH file (4.1 or 2.2, ASCII) holding a planar triangle mesh.
pub fn parse_msh(text: &str) -> Result<TriMesh2d, IoError> {
    let mut lines = Lines::new(text, FORMAT);
    let mut version: Option<f64> = None;
    let mut nodes: HashMap<u64, [f64; 3]> = HashMap::new();
    let mut node_order: Vec<u64> = Vec::new();
    let mut tris: Vec<[u64; 3]> = Vec::new();
    while let Some(line) = lines.next_line() {
        match line {
            "$MeshFormat" => {
                let l = lines.expect_line("the format version")?;
                let parts: Vec<&str> = l.split_whitespace().collect();
                if parts.len() < 3 {
                    return Err(lines.err(format!("malformed $MeshFormat line {l:?}")));
                }
                let v: f64 = parts[0]
                    .parse()
                    .map_err(|_| lines.err(format!("bad version {:?}", parts[0])))?;
                if parts[1] != "0" {
                    return Err(IoError::Unsupported {
                        format: FORMAT,
                        what: "binary MSH (save as ASCII)".into(),
                    });
                }
                if !(v == 4.1 || (2.0..2.3).contains(&v)) {
                    return Err(IoError::Unsupported {
                        format: FORMAT,
                        what: format!("MSH version {v} (4.1 and 2.2 are read)"),
                    });
                }
                version = Some(v);
                end_section(&mut lines, "$EndMeshFormat")?;
            }
            "$Nodes" => {
                let v = version.ok_or_else(|| lines.err("$Nodes before $MeshFormat".into()))?;
                if v >= 4.0 {
                    read_nodes_41(&mut lines, &mut nodes, &mut node_order)?;
                } else {
                    read_nodes_22(&mut lines, &mut nodes, &mut node_order)?;
                }
            }
            "$Elements" => {
                let v = version.ok_or_else(|| lines.err("$Elements before $MeshFormat".into()))?;
                if v >= 4.0 {
                    read_elements_41(&mut lines, &mut tris)?;
                } else {
                    read_elements_22(&mut lines, &mut tris)?;
                }
            }
            s if s.starts_with('$') && !s.starts_with("$End") => {
                // Entities, PhysicalNames, Periodic, NodeData, ...: skip to the end marker.
                let end = format!("$End{}", &s[1..]);
                end_section(&mut lines, &end)?;
            }
            other => return Err(lines.err(format!("unexpected line {other:?} outside a section"))),
        }
    }
    if version.is_none() {
        return Err(lines.err("no $MeshFormat section: not a Gmsh MSH file".into()));
    }
    if tris.is_empty() {
        return Err(IoError::Nothing {
            format: FORMAT,
            what: "no 3-node triangles",
        });
    }
    // Vertices in node-tag order of appearance; unreferenced nodes are dropped by from_raw.
    let mut index: HashMap<u64, usize> = HashMap::with_capacity(nodes.len());
    let mut verts = Vec::with_capacity(nodes.len());
    let (mut z_min, mut z_max) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut used: std::collections::HashSet<u64> = std::collections::HashSet::new();
    for t in &tris {
        used.extend(t.iter().copied());
    }
    for tag in &node_order {
        let p = nodes[tag];
        if used.contains(tag) {
            z_min = z_min.min(p[2]);
            z_max = z_max.max(p[2]);
        }
        index.insert(*tag, verts.len());
        verts.push(Point2::new(p[0], p[1]));
    }
    check_planar(FORMAT, &verts, z_min, z_max)?;
    let mut triangles = Vec::with_capacity(tris.len());
    for t in &tris {
        let mut tri = [0usize; 3];
        for (k, tag) in t.iter().enumerate() {
            tri[k] = *index.get(tag).ok_or_else(|| IoError::Parse {
                format: FORMAT,
                line: 0,
                message: format!("a triangle refers to node {tag}, which the file does not define"),
            })?;
        }
        triangles.push(tri);
    }
    Ok(TriMesh2d::from_raw(verts, triangles)?)
}

pub(crate) fn check_planar(
    format: &'static str,
    verts: &[Point2<f64>],
    z_min: f64,
    z_max: f64,
) -> Result<(), IoError> {
    let (lo, hi) = crate::mesh::geometry::bounding_box(verts);
    let diag = (hi - lo).norm();
    if z_max - z_min > 1e-9 * diag.max(f64::MIN_POSITIVE) {
        return Err(IoError::NotPlanar { format, z_min, z_max });
    }
    Ok(())
}

fn end_section(lines: &mut Lines<'_>, end: &str) -> Result<(), IoError> {
    loop {
        let l = lines.expect_line(end)?;
        if l == end {
            return Ok(());
        }
    }
}

fn read_nodes_41(
    lines: &mut Lines<'_>,
    nodes: &mut HashMap<u64, [f64; 3]>,
    order: &mut Vec<u64>,
) -> Result<(), IoError> {
    let head = lines.expect_line("the $Nodes header")?;
    let h: Vec<u64> = lines.numbers(head, "the $Nodes header")?;
    if h.len() != 4 {
        return Err(lines.err("the $Nodes header needs 4 numbers".into()));
    }
    let blocks = h[0];
    for _ in 0..blocks {
        let bl = lines.expect_line("a node block header")?;
        let b: Vec<i64> = lines.numbers(bl, "a node block header")?;
        if b.len() != 4 || b[3] < 0 {
            return Err(lines.err("a node block header needs 4 numbers".into()));
        }
        let count = b[3] as usize;
        let mut tags = Vec::with_capacity(count);
        while tags.len() < count {
            let l = lines.expect_line("node tags")?;
            for t in lines.numbers::<u64>(l, "a node tag")? {
                tags.push(t);
            }
        }
        for tag in tags {
            let l = lines.expect_line("node coordinates")?;
            let c: Vec<f64> = lines.numbers(l, "node coordinates")?;
            if c.len() < 3 {
                return Err(lines.err(format!("node {tag} needs x y z coordinates")));
            }
            if nodes.insert(tag, [c[0], c[1], c[2]]).is_some() {
                return Err(lines.err(format!("node tag {tag} is defined twice")));
            }
            order.push(tag);
        }
    }
    end_section(lines, "$EndNodes")
}

fn read_nodes_22(
    lines: &mut Lines<'_>,
    nodes: &mut HashMap<u64, [f64; 3]>,
    order: &mut Vec<u64>,
) -> Result<(), IoError> {
    let head = lines.expect_line("the node count")?;
    let n: usize = head
        .parse()
        .map_err(|_| lines.err(format!("bad node count {head:?}")))?;
    for _ in 0..n {
        let l = lines.expect_line("a node")?;
        let parts: Vec<&str> = l.split_whitespace().collect();
        if parts.len() < 4 {
            return Err(lines.err(format!("node line {l:?} needs tag x y z")));
        }
        let tag: u64 = parts[0]
            .parse()
            .map_err(|_| lines.err(format!("bad node tag {:?}", parts[0])))?;
        let c: Vec<f64> = lines.numbers(&parts[1..4].join(" "), "node coordinates")?;
        if nodes.insert(tag, [c[0], c[1], c[2]]).is_some() {
            return Err(lines.err(format!("node tag {tag} is defined twice")));
        }
        order.push(tag);
    }
    end_section(lines, "$EndNodes")
}

fn unsupported(ty: u32) -> IoError {
    IoError::Unsupported {
        format: FORMAT,
        what: format!("element type {ty} ({}); only 3-node triangles", element_name(ty)),
    }
}

fn read_elements_41(lines: &mut Lines<'_>, tris: &mut Vec<[u64; 3]>) -> Result<(), IoError> {
    let head = lines.expect_line("the $Elements header")?;
    let h: Vec<u64> = lines.numbers(head, "the $Elements header")?;
    if h.len() != 4 {
        return Err(lines.err("the $Elements header needs 4 numbers".into()));
    }
    for _ in 0..h[0] {
        let bl = lines.expect_line("an element block header")?;
        let b: Vec<i64> = lines.numbers(bl, "an element block header")?;
        if b.len() != 4 || b[2] < 0 || b[3] < 0 {
            return Err(lines.err("an element block header needs 4 numbers".into()));
        }
        let (ty, count) = (b[2] as u32, b[3] as usize);
        if ty != 2 && !is_ignored(ty) {
            return Err(unsupported(ty));
        }
        for _ in 0..count {
            let l = lines.expect_line("an element")?;
            if ty == 2 {
                let v: Vec<u64> = lines.numbers(l, "an element")?;
                if v.len() != 4 {
                    return Err(lines.err(format!("a triangle needs a tag and 3 nodes, got {l:?}")));
                }
                tris.push([v[1], v[2], v[3]]);
            }
        }
    }
    end_section(lines, "$EndElements")
}

fn read_elements_22(lines: &mut Lines<'_>, tris: &mut Vec<[u64; 3]>) -> Result<(), IoError> {
    let head = lines.expect_line("the element count")?;
    let n: usize = head
        .parse()
        .map_err(|_| lines.err(format!("bad element count {head:?}")))?;
    for _ in 0..n {
        let l = lines.expect_line("an element")?;
        let v: Vec<u64> = lines.numbers(l, "an element")?;
        if v.len() < 3 {
            return Err(lines.err(format!("malformed element line {l:?}")));
        }
        let ty = v[1] as u32;
        let ntags = v[2] as usize;
        if ty == 2 {
            if v.len() != 3 + ntags + 3 {
                return Err(lines.err(format!("a triangle needs 3 nodes, got {l:?}")));
            }
            tris.push([v[3 + ntags], v[4 + ntags], v[5 + ntags]]);
        } else if !is_ignored(ty) {
            return Err(unsupported(ty));
        }
    }
    end_section(lines, "$EndElements")
}

/// Writes a mesh as Gmsh MSH 4.1 ASCII: one surface entity, nodes tagged 1..n in mesh order,
/// triangles tagged 1..t.
pub fn write_msh(mesh: &TriMesh2d) -> String {
    let (lo, hi) = mesh.bounding_box();
    let n = mesh.num_vertices();
    let t = mesh.num_triangles();
    let mut s = String::with_capacity(64 * (n + t));
    s.push_str("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");
    s.push_str("$Entities\n0 0 1 0\n");
    let _ = writeln!(s, "1 {:e} {:e} 0 {:e} {:e} 0 0 0", lo.x, lo.y, hi.x, hi.y);
    s.push_str("$EndEntities\n");
    let _ = writeln!(s, "$Nodes\n1 {n} 1 {n}\n2 1 0 {n}");
    for i in 1..=n {
        let _ = writeln!(s, "{i}");
    }
    for p in mesh.vertices() {
        let _ = writeln!(s, "{:?} {:?} 0", p.x, p.y);
    }
    s.push_str("$EndNodes\n");
    let _ = writeln!(s, "$Elements\n1 {t} 1 {t}\n2 1 2 {t}");
    for (i, tri) in mesh.triangles().iter().enumerate() {
        let _ = writeln!(s, "{} {} {} {}", i + 1, tri[0] + 1, tri[1] + 1, tri[2] + 1);
    }
    s.push_str("$EndElements\n");
    s
}
