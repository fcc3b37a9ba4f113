//! Planar triangle meshes: the [`TriMesh2d`] type with its boundary loops, validation,
//! element quality, and generation from outlines and procedural shapes.

mod error;
mod generate;
pub mod geometry;
mod info;
mod picker;
mod quality;
pub mod reference;
mod tri_mesh;

pub use error::MeshError;
pub use generate::{MeshOptions, Outline, Shape, mesh_outline, sample_closed_curve};
pub use info::{LoopInfo, MeshInfo};
pub use picker::BoundaryPicker;
pub use quality::{MeshQuality, TriangleQuality, triangle_quality};
pub use tri_mesh::{BoundaryLoop, BoundaryPosition, TriMesh2d};
