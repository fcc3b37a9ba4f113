//! Meshes: planar triangle meshes ([`TriMesh2d`]) with their boundary loops, and
//! tetrahedral meshes ([`TetMesh3d`]) with their boundary surface; validation, element
//! quality, and generation from outlines, procedural shapes and solids.

pub mod coarsen;
mod error;
mod generate;
pub mod geometry;
pub mod graded;
mod info;
mod limits;
mod picker;
pub mod placement;
mod procedural;
mod quality;
pub mod reference;
mod soup;
pub mod stuffing;
mod surface;
mod tet_error;
mod tet_mesh;
mod tet_quality;
mod tri_mesh;
pub mod winding;

pub use coarsen::COARSEN_DIHEDRAL_BOUNDS_DEG;
pub use error::MeshError;
pub use generate::{MeshOptions, Outline, Shape, mesh_outline, sample_closed_curve, sample_closed_curve_n};
pub use graded::{GRADED_DIHEDRAL_BOUNDS_DEG, GradedReport, Grading};
pub use info::{LoopInfo, MeshInfo, SolidInfo};
pub use limits::MAX_TETS;
pub use picker::BoundaryPicker;
pub use procedural::{Implicit, MIN_RADIUS_OVER_SIZE, SECTION_MIN_ANGLE_DEG, SolidShape};
pub use quality::{MeshQuality, TriangleQuality, triangle_quality};
pub use soup::{SurfaceDefects, TriangleSoup};
pub use stuffing::{ALPHA_LONG, ALPHA_SHORT, STUFFING_DIHEDRAL_BOUNDS_DEG};
pub use surface::{ClosedSurface, SurfaceMesher, Thickness, mesh_closed_surface};
pub use tet_error::TetMeshError;
pub use tet_mesh::{NO_NEIGHBOUR, TET_FACES, TetMesh3d, bounding_box as bounding_box_3d, orient3d};
pub use tet_quality::{TetElementQuality, TetQuality, dihedral_angles_deg, tet_quality};
pub use tri_mesh::{BoundaryLoop, BoundaryPosition, TriMesh2d};
