//! Linear-elastic finite elements for planar objects in plane stress (thesis §3.1–3.2):
//! materials, the 3-node triangle, sparse assembly of K and lumped gravity loads.

mod assembly;
mod material;
mod tri3;

pub use assembly::{StiffnessAssembler, assemble_stiffness, gravity_loads, strain_energy_density};
pub use material::{Material, MaterialError};
pub use tri3::{tri3_stiffness, tri3_strain_matrix};

/// Errors of the finite-element layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FemError {
    /// The material failed validation.
    #[error(transparent)]
    Material(#[from] MaterialError),
    /// An input that must be finite was not.
    #[error("{what} has a non-finite component")]
    NonFinite { what: &'static str },
    /// The problem has more DOFs than the sparse index type can address.
    #[error("{dofs} degrees of freedom are more than this build can assemble")]
    TooLarge { dofs: usize },
}
