//! The reference objects of the thesis, generated deterministically (the same meshes as the
//! files in `meshes/`).

use super::{MeshOptions, Shape, TriMesh2d};

/// The three-lobed solid of about 3,100 vertices, 156 on the boundary (the scale of the
/// thesis's Fig. 3.3): `meshes/lobed_tri3_3111.msh`.
pub const LOBED_SOLID: Shape = Shape::Lobed {
    radius: 0.05,
    amplitude: 0.18,
    lobes: 3,
};

/// Mesh options of [`LOBED_SOLID`] at its reference resolution.
pub const LOBED_SOLID_OPTIONS: MeshOptions = MeshOptions {
    size: 0.00217,
    boundary_size: Some(0.00217),
    min_angle_deg: 25.0,
};

/// The reference lobed solid mesh (3,111 vertices, 156 boundary vertices).
pub fn lobed_solid() -> TriMesh2d {
    LOBED_SOLID
        .mesh(&LOBED_SOLID_OPTIONS)
        .expect("the reference shape always meshes")
}

/// The lobed solid refined to about `vertices` vertices (element and boundary size scaled
/// together, so the boundary grows like √n).
pub fn lobed_solid_with_vertices(vertices: usize) -> TriMesh2d {
    let scale = (3111.0 / vertices.max(50) as f64).sqrt();
    let size = LOBED_SOLID_OPTIONS.size * scale;
    LOBED_SOLID
        .mesh(&MeshOptions {
            size,
            boundary_size: Some(size),
            min_angle_deg: 25.0,
        })
        .expect("the reference shape always meshes")
}
