//! Linear-elastic finite elements (thesis §3.1–3.2 and §6.1), written once for both
//! dimensions: materials, the element kinds ([`Tri3`] in plane stress, [`Tet4`] in space) behind
//! the [`Element`] and [`FeMesh`] traits, sparse assembly of K, lumped gravity loads and
//! strain-energy densities.

mod assembly;
mod element;
mod material;
mod tet4;
mod tri3;

pub use assembly::{StiffnessAssembler, assemble_stiffness, gravity_loads, strain_energy_density};
pub(crate) use element::element_points;
pub use element::{Element, FeMesh, MAX_ELEMENT_NODES, MaterialOf, Tri3};
pub use material::{ElasticMaterial, Material, MaterialError, SolidMaterial};
pub use tet4::{Tet4, tet4_stiffness, tet4_strain_matrix};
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
