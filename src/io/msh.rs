//! Gmsh MSH files: read 4.1 (ASCII and binary) and 2.2 (ASCII) with 3-node triangles and
//! 4-node tetrahedra (point and line elements, and triangles next to tetrahedra, are
//! ignored; unreferenced nodes are dropped); write 4.1 ASCII.
//!
//! Every count a file states is checked against the data that follows before anything is
//! sized by it, so a corrupt header gives an [`IoError`], never an abort.

use std::collections::HashMap;
use std::fmt::Write;

use nalgebra::{Point2, Point3};

use super::IoError;
use crate::mesh::{TetMesh3d, TriMesh2d};

const FORMAT: &str = "MSH";

/// Gmsh element types that may accompany the mesh elements and are skipped: points, lines.
fn is_ignored(ty: u32) -> bool {
    matches!(ty, 15 | 1 | 8 | 26 | 27 | 28)
}

fn element_name(ty: u32) -> &'static str {
    match ty {
        2 => "3-node triangle",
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

/// Nodes per element of the Gmsh element types (needed to step over elements in binary
/// files), or None for types softgrasp does not know.
fn nodes_per_element(ty: u32) -> Option<usize> {
    Some(match ty {
        15 => 1,
        1 => 2,
        2 => 3,
        3 | 4 => 4,
        5 => 8,
        6 => 6,
        7 => 5,
        8 => 3,
        9 => 6,
        10 => 9,
        11 => 10,
        16 => 8,
        17 => 20,
        18 => 15,
        19 => 13,
        20 => 9,
        21 => 10,
        26 => 4,
        27 => 5,
        28 => 6,
        29 => 20,
        _ => return None,
    })
}

/// Unsupported element type.
fn unsupported(ty: u32) -> IoError {
    IoError::Unsupported {
        format: FORMAT,
        what: format!(
            "element type {ty} ({}); softgrasp reads 3-node triangles and 4-node tetrahedra",
            element_name(ty)
        ),
    }
}

/// The mesh elements of an MSH file, with node tags as written.
#[derive(Debug, Default)]
pub(crate) struct RawMsh {
    /// Node tags and coordinates, in file order.
    pub nodes: Vec<(u64, [f64; 3])>,
    pub triangles: Vec<[u64; 3]>,
    pub tets: Vec<[u64; 4]>,
}

impl RawMsh {
    /// Node index by tag; errors on a tag defined twice.
    fn index(&self) -> Result<HashMap<u64, usize>, IoError> {
        let mut index = HashMap::new();
        for (i, (tag, _)) in self.nodes.iter().enumerate() {
            if index.insert(*tag, i).is_some() {
                return Err(IoError::Parse {
                    format: FORMAT,
                    line: 0,
                    message: format!("node tag {tag} is defined twice"),
                });
            }
        }
        Ok(index)
    }

    fn resolve<const K: usize>(
        index: &HashMap<u64, usize>,
        elements: &[[u64; K]],
        what: &str,
    ) -> Result<Vec<[usize; K]>, IoError> {
        elements
            .iter()
            .map(|e| {
                let mut out = [0usize; K];
                for (k, tag) in e.iter().enumerate() {
                    out[k] = *index.get(tag).ok_or_else(|| IoError::Parse {
                        format: FORMAT,
                        line: 0,
                        message: format!("a {what} refers to node {tag}, which the file does not define"),
                    })?;
                }
                Ok(out)
            })
            .collect()
    }

    /// The planar triangle mesh (z = const) of a file without tetrahedra.
    pub fn into_planar(self) -> Result<TriMesh2d, IoError> {
        if !self.tets.is_empty() {
            return Err(unsupported(4));
        }
        if self.triangles.is_empty() {
            return Err(IoError::Nothing {
                format: FORMAT,
                what: "no 3-node triangles",
            });
        }
        let index = self.index()?;
        let triangles = Self::resolve(&index, &self.triangles, "triangle")?;
        let mut used = vec![false; self.nodes.len()];
        for t in &triangles {
            for &v in t {
                used[v] = true;
            }
        }
        let (mut z_min, mut z_max) = (f64::INFINITY, f64::NEG_INFINITY);
        for (i, (_, p)) in self.nodes.iter().enumerate() {
            if used[i] {
                z_min = z_min.min(p[2]);
                z_max = z_max.max(p[2]);
            }
        }
        let verts: Vec<Point2<f64>> = self.nodes.iter().map(|(_, p)| Point2::new(p[0], p[1])).collect();
        check_planar(FORMAT, &verts, z_min, z_max)?;
        Ok(TriMesh2d::from_raw(verts, triangles)?)
    }

    /// The tetrahedral mesh of a file with tetrahedra.
    pub fn into_tets(self) -> Result<TetMesh3d, IoError> {
        if self.tets.is_empty() {
            return Err(IoError::Nothing {
                format: FORMAT,
                what: "no 4-node tetrahedra",
            });
        }
        let index = self.index()?;
        let tets = Self::resolve(&index, &self.tets, "tetrahedron")?;
        let verts = self
            .nodes
            .iter()
            .map(|(_, p)| Point3::new(p[0], p[1], p[2]))
            .collect();
        Ok(TetMesh3d::from_raw(verts, tets)?)
    }

    /// The triangle surface (vertices by node order, triangles by index) of a file without
    /// tetrahedra.
    pub fn into_surface(self) -> Result<super::Surface, IoError> {
        let index = self.index()?;
        let triangles = Self::resolve(&index, &self.triangles, "triangle")?;
        let verts = self
            .nodes
            .iter()
            .map(|(_, p)| Point3::new(p[0], p[1], p[2]))
            .collect();
        Ok((verts, triangles))
    }
}

/// Parses a Gmsh MSH file (4.1 or 2.2, ASCII) holding a planar triangle mesh. Binary files
/// cannot be held in a `&str`: read them with [`read_msh`](super::read_msh) or
/// [`load_any`](super::load_any).
pub fn parse_msh(text: &str) -> Result<TriMesh2d, IoError> {
    let raw = read_raw(text.as_bytes(), false)?;
    raw.into_planar()
}

/// Parses a Gmsh MSH file (4.1 ASCII or binary, 2.2 ASCII) holding 4-node tetrahedra.
pub fn parse_tet_msh(data: &[u8]) -> Result<TetMesh3d, IoError> {
    read_raw(data, true)?.into_tets()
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

/// A cursor over the bytes of an MSH file: text lines for ASCII parts, raw bytes for the
/// binary ones.
struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Cursor<'a> {
    fn err(&self, message: String) -> IoError {
        IoError::Parse {
            format: FORMAT,
            line: self.line,
            message,
        }
    }

    /// The next non-blank line, trimmed.
    fn next_line(&mut self) -> Result<Option<&'a str>, IoError> {
        while self.pos < self.data.len() {
            let rest = &self.data[self.pos..];
            let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
            self.pos += (end + 1).min(rest.len());
            self.line += 1;
            let text =
                std::str::from_utf8(&rest[..end]).map_err(|_| self.err("the line is not text".into()))?;
            let t = text.trim();
            if !t.is_empty() {
                return Ok(Some(t));
            }
        }
        Ok(None)
    }

    fn expect_line(&mut self, what: &str) -> Result<&'a str, IoError> {
        self.next_line()?
            .ok_or_else(|| self.err(format!("unexpected end of file, expected {what}")))
    }

    fn numbers<T: std::str::FromStr>(&self, line: &str, what: &str) -> Result<Vec<T>, IoError> {
        line.split_whitespace()
            .map(|t| {
                t.parse::<T>()
                    .map_err(|_| self.err(format!("cannot read {what} from {t:?}")))
            })
            .collect()
    }

    fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], IoError> {
        if n > self.remaining() {
            return Err(self.err(format!("unexpected end of file in {what}")));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn end_section(&mut self, end: &str) -> Result<(), IoError> {
        loop {
            let l = self.expect_line(end)?;
            if l == end {
                return Ok(());
            }
        }
    }

    /// Skips raw bytes up to and including the line `end` (a binary section softgrasp does
    /// not read).
    fn skip_binary_section(&mut self, end: &str) -> Result<(), IoError> {
        let pat = end.as_bytes();
        let rest = &self.data[self.pos..];
        let at = rest
            .windows(pat.len())
            .enumerate()
            .find(|(i, w)| *w == pat && (*i == 0 || rest[i - 1] == b'\n'))
            .map(|(i, _)| i)
            .ok_or_else(|| self.err(format!("unexpected end of file, expected {end}")))?;
        self.line += rest[..at].iter().filter(|&&b| b == b'\n').count();
        self.pos += at;
        self.end_section(end)
    }
}

/// Binary number reader with the file's endianness and `size_t` width.
struct Binary {
    swap: bool,
    size_t: usize,
}

impl Binary {
    fn int(&self, b: &[u8]) -> i32 {
        let a = [b[0], b[1], b[2], b[3]];
        if self.swap {
            i32::from_be_bytes(a)
        } else {
            i32::from_le_bytes(a)
        }
    }

    fn size(&self, b: &[u8]) -> u64 {
        if self.size_t == 4 {
            let a = [b[0], b[1], b[2], b[3]];
            (if self.swap {
                u32::from_be_bytes(a)
            } else {
                u32::from_le_bytes(a)
            }) as u64
        } else {
            let mut a = [0u8; 8];
            a.copy_from_slice(&b[..8]);
            if self.swap {
                u64::from_be_bytes(a)
            } else {
                u64::from_le_bytes(a)
            }
        }
    }

    fn double(&self, b: &[u8]) -> f64 {
        let mut a = [0u8; 8];
        a.copy_from_slice(&b[..8]);
        if self.swap {
            f64::from_be_bytes(a)
        } else {
            f64::from_le_bytes(a)
        }
    }
}

/// Reads the nodes and the triangle and tetrahedron elements of an MSH file. With
/// `allow_binary` false a binary header is refused (for [`parse_msh`]'s text input).
pub(crate) fn read_raw(data: &[u8], allow_binary: bool) -> Result<RawMsh, IoError> {
    let mut c = Cursor {
        data,
        pos: 0,
        line: 0,
    };
    let mut version: Option<(f64, Option<Binary>)> = None;
    let mut raw = RawMsh::default();
    while let Some(line) = c.next_line()? {
        match line {
            "$MeshFormat" => {
                let l = c.expect_line("the format version")?;
                let parts: Vec<&str> = l.split_whitespace().collect();
                if parts.len() < 3 {
                    return Err(c.err(format!("malformed $MeshFormat line {l:?}")));
                }
                let v: f64 = parts[0]
                    .parse()
                    .map_err(|_| c.err(format!("bad version {:?}", parts[0])))?;
                if !(v == 4.1 || (2.0..2.3).contains(&v)) {
                    return Err(IoError::Unsupported {
                        format: FORMAT,
                        what: format!("MSH version {v} (4.1 and 2.2 are read)"),
                    });
                }
                let binary = match parts[1] {
                    "0" => None,
                    "1" if !allow_binary => {
                        return Err(IoError::Unsupported {
                            format: FORMAT,
                            what: "binary MSH given as text (read the file with read_msh or load_any)".into(),
                        });
                    }
                    "1" if v < 4.0 => {
                        return Err(IoError::Unsupported {
                            format: FORMAT,
                            what: "binary MSH 2.2 (save as ASCII, or as MSH 4.1)".into(),
                        });
                    }
                    "1" => {
                        let size_t: usize = parts[2]
                            .parse()
                            .map_err(|_| c.err(format!("bad data size {:?}", parts[2])))?;
                        if size_t != 4 && size_t != 8 {
                            return Err(c.err(format!("data size {size_t} (expected 4 or 8)")));
                        }
                        let one = c.take(4, "the endianness mark")?;
                        let swap = match (one, i32::from_le_bytes([one[0], one[1], one[2], one[3]])) {
                            (_, 1) => false,
                            (_, x) if x.swap_bytes() == 1 => true,
                            _ => return Err(c.err("bad endianness mark in a binary MSH".into())),
                        };
                        Some(Binary { swap, size_t })
                    }
                    other => return Err(c.err(format!("bad file type {other:?} (0 ASCII, 1 binary)"))),
                };
                version = Some((v, binary));
                c.end_section("$EndMeshFormat")?;
            }
            "$Nodes" => match &version {
                None => return Err(c.err("$Nodes before $MeshFormat".into())),
                Some((_, Some(b))) => read_nodes_41_binary(&mut c, b, &mut raw)?,
                Some((v, None)) if *v >= 4.0 => read_nodes_41(&mut c, &mut raw)?,
                Some(_) => read_nodes_22(&mut c, &mut raw)?,
            },
            "$Elements" => match &version {
                None => return Err(c.err("$Elements before $MeshFormat".into())),
                Some((_, Some(b))) => read_elements_41_binary(&mut c, b, &mut raw)?,
                Some((v, None)) if *v >= 4.0 => read_elements_41(&mut c, &mut raw)?,
                Some(_) => read_elements_22(&mut c, &mut raw)?,
            },
            s if s.starts_with('$') && !s.starts_with("$End") => {
                // Entities, PhysicalNames, Periodic, NodeData, ...: skip to the end marker.
                let end = format!("$End{}", &s[1..]);
                match &version {
                    Some((_, Some(_))) => c.skip_binary_section(&end)?,
                    _ => c.end_section(&end)?,
                }
            }
            other => return Err(c.err(format!("unexpected line {other:?} outside a section"))),
        }
    }
    if version.is_none() {
        return Err(c.err("no $MeshFormat section: not a Gmsh MSH file".into()));
    }
    Ok(raw)
}

fn read_nodes_41(c: &mut Cursor<'_>, raw: &mut RawMsh) -> Result<(), IoError> {
    let head = c.expect_line("the $Nodes header")?;
    let h: Vec<u64> = c.numbers(head, "the $Nodes header")?;
    if h.len() != 4 {
        return Err(c.err("the $Nodes header needs 4 numbers".into()));
    }
    for _ in 0..h[0] {
        let bl = c.expect_line("a node block header")?;
        let b: Vec<u64> = c.numbers(bl, "a node block header")?;
        if b.len() != 4 {
            return Err(c.err("a node block header needs 4 numbers".into()));
        }
        let count = b[3];
        // Tags first (any number per line), then one coordinate line per node.
        let mut tags = Vec::new();
        while (tags.len() as u64) < count {
            let l = c.expect_line("node tags")?;
            tags.extend(c.numbers::<u64>(l, "a node tag")?);
        }
        if tags.len() as u64 != count {
            return Err(c.err(format!("node block lists {} tags for {count} nodes", tags.len())));
        }
        for tag in tags {
            let l = c.expect_line("node coordinates")?;
            let x: Vec<f64> = c.numbers(l, "node coordinates")?;
            if x.len() < 3 {
                return Err(c.err(format!("node {tag} needs x y z coordinates")));
            }
            raw.nodes.push((tag, [x[0], x[1], x[2]]));
        }
    }
    c.end_section("$EndNodes")
}

fn read_nodes_41_binary(c: &mut Cursor<'_>, b: &Binary, raw: &mut RawMsh) -> Result<(), IoError> {
    let s = b.size_t;
    let head = c.take(4 * s, "the $Nodes header")?;
    let blocks = b.size(head);
    for _ in 0..blocks {
        let bh = c.take(12 + s, "a node block header")?;
        let dim = b.int(&bh[0..4]);
        let parametric = b.int(&bh[8..12]);
        let count = b.size(&bh[12..]);
        let extra = if parametric != 0 {
            dim.clamp(0, 3) as u64
        } else {
            0
        };
        let per_node = s as u64 + 8 * (3 + extra);
        if count
            .checked_mul(per_node)
            .is_none_or(|n| n > c.remaining() as u64)
        {
            return Err(c.err(format!(
                "node block of {count} nodes runs past the end of the file"
            )));
        }
        let count = count as usize;
        let tag_bytes = c.take(count * s, "node tags")?;
        let coord_bytes = c.take(count * 8 * (3 + extra as usize), "node coordinates")?;
        let stride = 8 * (3 + extra as usize);
        for k in 0..count {
            let tag = b.size(&tag_bytes[k * s..]);
            let x = &coord_bytes[k * stride..];
            raw.nodes
                .push((tag, [b.double(&x[0..]), b.double(&x[8..]), b.double(&x[16..])]));
        }
    }
    c.end_section("$EndNodes")
}

fn read_nodes_22(c: &mut Cursor<'_>, raw: &mut RawMsh) -> Result<(), IoError> {
    let head = c.expect_line("the node count")?;
    let n: u64 = head
        .parse()
        .map_err(|_| c.err(format!("bad node count {head:?}")))?;
    for _ in 0..n {
        let l = c.expect_line("a node")?;
        let parts: Vec<&str> = l.split_whitespace().collect();
        if parts.len() < 4 {
            return Err(c.err(format!("node line {l:?} needs tag x y z")));
        }
        let tag: u64 = parts[0]
            .parse()
            .map_err(|_| c.err(format!("bad node tag {:?}", parts[0])))?;
        let x: Vec<f64> = c.numbers(&parts[1..4].join(" "), "node coordinates")?;
        raw.nodes.push((tag, [x[0], x[1], x[2]]));
    }
    c.end_section("$EndNodes")
}

/// Stores one element of type `ty` with node tags `nodes`.
fn store(raw: &mut RawMsh, ty: u32, nodes: &[u64]) {
    match ty {
        2 => raw.triangles.push([nodes[0], nodes[1], nodes[2]]),
        4 => raw.tets.push([nodes[0], nodes[1], nodes[2], nodes[3]]),
        _ => {}
    }
}

fn read_elements_41(c: &mut Cursor<'_>, raw: &mut RawMsh) -> Result<(), IoError> {
    let head = c.expect_line("the $Elements header")?;
    let h: Vec<u64> = c.numbers(head, "the $Elements header")?;
    if h.len() != 4 {
        return Err(c.err("the $Elements header needs 4 numbers".into()));
    }
    for _ in 0..h[0] {
        let bl = c.expect_line("an element block header")?;
        let b: Vec<i64> = c.numbers(bl, "an element block header")?;
        if b.len() != 4 || b[2] < 0 || b[3] < 0 {
            return Err(c.err("an element block header needs 4 numbers".into()));
        }
        let (ty, count) = (b[2] as u32, b[3] as u64);
        if ty != 2 && ty != 4 && !is_ignored(ty) {
            return Err(unsupported(ty));
        }
        for _ in 0..count {
            let l = c.expect_line("an element")?;
            if ty == 2 || ty == 4 {
                let v: Vec<u64> = c.numbers(l, "an element")?;
                let k = if ty == 2 { 3 } else { 4 };
                if v.len() != k + 1 {
                    return Err(c.err(format!(
                        "a {} needs a tag and {k} nodes, got {l:?}",
                        element_name(ty)
                    )));
                }
                store(raw, ty, &v[1..]);
            }
        }
    }
    c.end_section("$EndElements")
}

fn read_elements_41_binary(c: &mut Cursor<'_>, b: &Binary, raw: &mut RawMsh) -> Result<(), IoError> {
    let s = b.size_t;
    let head = c.take(4 * s, "the $Elements header")?;
    let blocks = b.size(head);
    for _ in 0..blocks {
        let bh = c.take(12 + s, "an element block header")?;
        let ty = b.int(&bh[8..12]);
        let count = b.size(&bh[12..]);
        let ty = u32::try_from(ty).map_err(|_| c.err(format!("bad element type {ty}")))?;
        let k = nodes_per_element(ty).ok_or_else(|| unsupported(ty))?;
        if ty != 2 && ty != 4 && !is_ignored(ty) {
            return Err(unsupported(ty));
        }
        let per = (s * (1 + k)) as u64;
        if count.checked_mul(per).is_none_or(|n| n > c.remaining() as u64) {
            return Err(c.err(format!(
                "element block of {count} elements runs past the end of the file"
            )));
        }
        let bytes = c.take(count as usize * per as usize, "elements")?;
        if ty == 2 || ty == 4 {
            let mut nodes = [0u64; 4];
            for e in bytes.chunks_exact(per as usize) {
                for (j, n) in nodes.iter_mut().take(k).enumerate() {
                    *n = b.size(&e[s * (1 + j)..]);
                }
                store(raw, ty, &nodes[..k]);
            }
        }
    }
    c.end_section("$EndElements")
}

fn read_elements_22(c: &mut Cursor<'_>, raw: &mut RawMsh) -> Result<(), IoError> {
    let head = c.expect_line("the element count")?;
    let n: u64 = head
        .parse()
        .map_err(|_| c.err(format!("bad element count {head:?}")))?;
    for _ in 0..n {
        let l = c.expect_line("an element")?;
        let v: Vec<u64> = c.numbers(l, "an element")?;
        if v.len() < 3 {
            return Err(c.err(format!("malformed element line {l:?}")));
        }
        let ty = u32::try_from(v[1]).map_err(|_| c.err(format!("bad element type {}", v[1])))?;
        let ntags = usize::try_from(v[2]).unwrap_or(usize::MAX);
        if ty == 2 || ty == 4 {
            let k = if ty == 2 { 3 } else { 4 };
            if ntags.checked_add(3 + k) != Some(v.len()) {
                return Err(c.err(format!("a {} needs {k} nodes, got {l:?}", element_name(ty))));
            }
            store(raw, ty, &v[3 + ntags..]);
        } else if !is_ignored(ty) {
            return Err(unsupported(ty));
        }
    }
    c.end_section("$EndElements")
}

/// Writes a planar mesh as Gmsh MSH 4.1 ASCII: one surface entity, nodes tagged 1..n in
/// mesh order, triangles tagged 1..t.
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

/// Writes a tetrahedral mesh as Gmsh MSH 4.1 ASCII: one volume entity, nodes tagged 1..n in
/// mesh order (coordinates in shortest round-trip form, so reading gives the same numbers),
/// tetrahedra (type 4) tagged 1..t in mesh order with their positive vertex order.
pub fn write_tet_msh(mesh: &TetMesh3d) -> String {
    let (lo, hi) = mesh.bounding_box();
    let n = mesh.num_vertices();
    let t = mesh.num_tets();
    let mut s = String::with_capacity(72 * (n + t));
    s.push_str("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");
    s.push_str("$Entities\n0 0 0 1\n");
    let _ = writeln!(
        s,
        "1 {:e} {:e} {:e} {:e} {:e} {:e} 0 0",
        lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
    );
    s.push_str("$EndEntities\n");
    let _ = writeln!(s, "$Nodes\n1 {n} 1 {n}\n3 1 0 {n}");
    for i in 1..=n {
        let _ = writeln!(s, "{i}");
    }
    for p in mesh.vertices() {
        let _ = writeln!(s, "{:?} {:?} {:?}", p.x, p.y, p.z);
    }
    s.push_str("$EndNodes\n");
    let _ = writeln!(s, "$Elements\n1 {t} 1 {t}\n3 1 4 {t}");
    for (i, tet) in mesh.tets().iter().enumerate() {
        let _ = writeln!(
            s,
            "{} {} {} {} {}",
            i + 1,
            tet[0] + 1,
            tet[1] + 1,
            tet[2] + 1,
            tet[3] + 1
        );
    }
    s.push_str("$EndElements\n");
    s
}
