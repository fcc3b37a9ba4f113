//! VTK XML UnstructuredGrid (`.vtu`, ASCII) for ParaView: 4-node tetrahedra (VTK cell type
//! 10) with optional point fields (e.g. the displacement, 3 components) and cell fields
//! (e.g. the strain-energy density).

use std::fmt::Write;

use crate::mesh::TetMesh3d;

/// A field written as VTU point data (one entry per vertex) or cell data (one per
/// tetrahedron).
#[derive(Debug, Clone, Copy)]
pub enum VtuField<'a> {
    /// A scalar per entry.
    Scalar { name: &'a str, values: &'a [f64] },
    /// A 3D vector per entry, interleaved (x0, y0, z0, x1, …), e.g. a displacement.
    Vector { name: &'a str, values: &'a [f64] },
}

impl VtuField<'_> {
    fn name(&self) -> &str {
        match self {
            VtuField::Scalar { name, .. } | VtuField::Vector { name, .. } => name,
        }
    }

    fn components(&self) -> usize {
        match self {
            VtuField::Scalar { .. } => 1,
            VtuField::Vector { .. } => 3,
        }
    }

    fn values(&self) -> &[f64] {
        match self {
            VtuField::Scalar { values, .. } | VtuField::Vector { values, .. } => values,
        }
    }
}

/// Characters that must not appear raw in an XML attribute.
fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// One `DataArray` with `components` values per tuple (VTK wants 1 for cell connectivity),
/// `per_line` values on each line of text.
fn write_array(
    s: &mut String,
    kind: &str,
    name: Option<&str>,
    components: usize,
    per_line: usize,
    values: impl Iterator<Item = String>,
) {
    let _ = write!(s, "        <DataArray type=\"{kind}\"");
    if let Some(n) = name {
        let _ = write!(s, " Name=\"{}\"", xml_escape(n));
    }
    if components > 1 {
        let _ = write!(s, " NumberOfComponents=\"{components}\"");
    }
    s.push_str(" format=\"ascii\">\n");
    let mut col = 0;
    for v in values {
        if col == 0 {
            s.push_str("          ");
        } else {
            s.push(' ');
        }
        s.push_str(&v);
        col += 1;
        if col == per_line {
            s.push('\n');
            col = 0;
        }
    }
    if col != 0 {
        s.push('\n');
    }
    s.push_str("        </DataArray>\n");
}

fn write_fields(s: &mut String, tag: &str, fields: &[VtuField<'_>], count: usize) {
    if fields.is_empty() {
        return;
    }
    let _ = writeln!(s, "      <{tag}>");
    for f in fields {
        assert_eq!(
            f.values().len(),
            f.components() * count,
            "VTU field {} has {} values for {count} entries of {} components",
            f.name(),
            f.values().len(),
            f.components()
        );
        write_array(
            s,
            "Float64",
            Some(f.name()),
            f.components(),
            3 * f.components(),
            f.values().iter().map(|v| format!("{v:?}")),
        );
    }
    let _ = writeln!(s, "      </{tag}>");
}

/// Writes `mesh` with point and cell fields as a VTK XML UnstructuredGrid. Coordinates and
/// values use the shortest round-trip form of each number.
///
/// # Panics
/// If a point field does not have 1 (scalar) or 3 (vector) values per vertex, or a cell field
/// per tetrahedron.
pub fn write_vtu(mesh: &TetMesh3d, point_fields: &[VtuField<'_>], cell_fields: &[VtuField<'_>]) -> String {
    let n = mesh.num_vertices();
    let t = mesh.num_tets();
    let mut s = String::with_capacity(80 * (n + t));
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n");
    s.push_str("  <UnstructuredGrid>\n");
    let _ = writeln!(s, "    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{t}\">");
    write_fields(&mut s, "PointData", point_fields, n);
    write_fields(&mut s, "CellData", cell_fields, t);
    s.push_str("      <Points>\n");
    write_array(
        &mut s,
        "Float64",
        Some("Points"),
        3,
        9,
        mesh.vertices()
            .iter()
            .flat_map(|p| [p.x, p.y, p.z])
            .map(|v| format!("{v:?}")),
    );
    s.push_str("      </Points>\n      <Cells>\n");
    write_array(
        &mut s,
        "Int64",
        Some("connectivity"),
        1,
        12,
        mesh.tets().iter().flatten().map(|v| v.to_string()),
    );
    write_array(
        &mut s,
        "Int64",
        Some("offsets"),
        1,
        12,
        (1..=t).map(|k| (4 * k).to_string()),
    );
    write_array(
        &mut s,
        "UInt8",
        Some("types"),
        1,
        24,
        (0..t).map(|_| "10".to_string()),
    );
    s.push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    s
}
