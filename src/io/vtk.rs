//! Legacy VTK (ASCII unstructured grid) for ParaView, with optional point fields.

use std::fmt::Write;

use crate::mesh::TriMesh2d;

/// A per-vertex field written as VTK point data.
#[derive(Debug, Clone, Copy)]
pub enum VtkField<'a> {
    /// A scalar per vertex.
    Scalar { name: &'a str, values: &'a [f64] },
    /// A 2D vector per vertex, stored interleaved (x0, y0, x1, y1, …), e.g. a displacement Δ.
    Vector2 { name: &'a str, values: &'a [f64] },
}

/// Writes `mesh` (z = 0) with the given point fields.
///
/// # Panics
/// If a field's length does not match the number of vertices.
pub fn write_vtk(mesh: &TriMesh2d, fields: &[VtkField<'_>]) -> String {
    let n = mesh.num_vertices();
    let t = mesh.num_triangles();
    let mut s = String::with_capacity(48 * (n + t));
    s.push_str("# vtk DataFile Version 3.0\nsoftgrasp mesh\nASCII\nDATASET UNSTRUCTURED_GRID\n");
    let _ = writeln!(s, "POINTS {n} double");
    for p in mesh.vertices() {
        let _ = writeln!(s, "{:?} {:?} 0", p.x, p.y);
    }
    let _ = writeln!(s, "CELLS {t} {}", 4 * t);
    for tri in mesh.triangles() {
        let _ = writeln!(s, "3 {} {} {}", tri[0], tri[1], tri[2]);
    }
    let _ = writeln!(s, "CELL_TYPES {t}");
    for _ in 0..t {
        s.push_str("5\n");
    }
    if !fields.is_empty() {
        let _ = writeln!(s, "POINT_DATA {n}");
    }
    for f in fields {
        match *f {
            VtkField::Scalar { name, values } => {
                assert_eq!(values.len(), n, "scalar field {name} has the wrong length");
                let _ = writeln!(s, "SCALARS {name} double 1\nLOOKUP_TABLE default");
                for v in values {
                    let _ = writeln!(s, "{v:?}");
                }
            }
            VtkField::Vector2 { name, values } => {
                assert_eq!(values.len(), 2 * n, "vector field {name} has the wrong length");
                let _ = writeln!(s, "VECTORS {name} double");
                for k in 0..n {
                    let _ = writeln!(s, "{:?} {:?} 0", values[2 * k], values[2 * k + 1]);
                }
            }
        }
    }
    s
}
