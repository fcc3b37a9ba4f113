//! Linear solves with the stiffness matrix, in any dimension: the rigid null space ((3.4) in
//! the plane, (6.33) in space), constrained sparse Cholesky solves with reusable symbolic
//! factorization, the pseudo-inverse K⁺ applied to self-equilibrated loads, and the dense
//! spectral decomposition (3.6) used as the reference.

mod compliance;
mod constrained;
mod dense;
mod factor;
mod ordering;
mod pseudo_inverse;
mod rigid;
mod spectral;
mod substructure;

pub use compliance::{
    ComplianceMethod, ComplianceOptions, DEFAULT_COLUMNS_BUDGET, DEFAULT_COMPLIANCE_BUDGET, NodeCompliance,
    compliance_block,
};
pub use constrained::{
    ConstrainedPlan, ConstrainedSolution, ConstrainedSolver, MIXED_MAX_ITERS, MIXED_REL_TOL, Ordering,
    Precision,
};
pub use ordering::{
    Bisection, bisection, element_adjacency, metis_nested_dissection, nested_dissection, node_adjacency,
    node_order_to_dofs,
};
pub use pseudo_inverse::{EQUILIBRIUM_TOL, SparsePseudoInverse, rigid_pins};
pub use rigid::{Resultant, RigidModes, RigidModes2d, RigidModes3d, rigid_mode_count};
pub use spectral::{SPECTRAL_MAX_DOFS, SpectralDecomposition};
pub use substructure::{
    SUBSTRUCTURE_MAX_INTERIOR_NODES_3D, SUBSTRUCTURE_MIN_INTERIOR_NODES, substructure_pays,
};

/// Errors of the solve layer.
/// Why a factorization could not be made, for a reason other than the numbers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FactorizationFault {
    /// faer refused a sparse operation (index overflow, out of memory).
    #[error("faer: {0:?}")]
    Faer(faer::sparse::FaerError),
    /// A matrix could not be assembled from its triplets.
    #[error("assembling a matrix from triplets: {0:?}")]
    Assembly(faer::sparse::CreationError),
    /// A solve asked for the global factorization of a compliance that has none.
    #[error("the global factorization is missing")]
    MissingGlobalFactor,
    /// The ordering did not eliminate the node set last (the Schur path needs it).
    #[error("the ordering did not eliminate the node set last")]
    SetNotLast,
    /// The substructuring bisection found no separator.
    #[error("the bisection has no separator")]
    NoSeparator,
    /// An element has nodes on both sides of the separator.
    #[error("element {element} joins both parts of the bisection: the separator does not separate")]
    ElementAcrossSeparator { element: usize },
    /// A substructure does not touch the separator.
    #[error("a part does not touch the separator")]
    PartOffSeparator,
    /// A substructure's set or separator DOFs are not in the global order.
    #[error("a part's set or Σ' DOFs are not in the global order")]
    PartOutOfOrder,
    /// A substructure's ordering did not eliminate its set and separator DOFs last.
    #[error("a part's ordering did not eliminate its set and Σ' DOFs last")]
    PartSetNotLast,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// Assembling a stiffness matrix failed.
    #[error(transparent)]
    Fem(#[from] crate::fem::FemError),
    /// A vector or matrix has the wrong size.
    #[error("dimension mismatch: expected {expected}, got {got}")]
    DimensionMismatch { expected: usize, got: usize },
    /// A constrained DOF index is out of range.
    #[error("DOF {dof} does not exist (the system has {dofs})")]
    InvalidDof { dof: usize, dofs: usize },
    /// Every DOF is fixed.
    #[error("every degree of freedom is fixed; nothing is left to solve for")]
    NothingFree,
    /// The matrix restricted to the free DOFs is not positive definite.
    #[error(
        "the stiffness restricted to the free DOFs is not positive definite (at DOF {dof}): the constraints leave a rigid motion free, or an element is degenerate"
    )]
    NotPositiveDefinite { dof: usize },
    /// The load has a resultant force or moment, so K Δ = F has no solution.
    #[error(
        "the load is not self-equilibrated: resultant force {force:?} N and moment {moment:?} N·m (relative size {relative:e})"
    )]
    NotEquilibrated {
        /// Total force (D components).
        force: Vec<f64>,
        /// Total moment about the vertex centroid (about z in 2D; (Mx, My, Mz) in 3D).
        moment: Vec<f64>,
        /// Size of the load's rigid-body component relative to the whole load.
        relative: f64,
    },
    /// A refactorization was given a matrix with another sparsity pattern.
    #[error("the new matrix has a different sparsity pattern from the factorised one")]
    PatternMismatch,
    /// An input that must be finite was not.
    #[error("{what} has a non-finite entry")]
    NonFinite { what: &'static str },
    /// The problem is too large for the dense method.
    #[error("{dofs} DOFs are too many for a dense decomposition (limit {limit})")]
    TooLarge { dofs: usize, limit: usize },
    /// A node index is out of range.
    #[error("node {node} does not exist (the mesh has {nodes})")]
    InvalidNode { node: usize, nodes: usize },
    /// A node set lists a node twice.
    #[error("node {node} appears twice in the node set")]
    DuplicateNode { node: usize },
    /// The dense compliance of a node set would need more memory than its budget.
    #[error(
        "the dense compliance of {dofs} DOFs needs {bytes} bytes, over the budget of {budget} bytes: choose fewer nodes or raise ComplianceOptions::budget_bytes"
    )]
    ComplianceTooLarge {
        /// DOFs of the node set (D per node).
        dofs: usize,
        /// Dense working memory the computation needs.
        bytes: usize,
        /// The budget it was refused against.
        budget: usize,
    },
    /// A factorization needs more memory than can be allocated.
    #[error("the factorization needs {bytes} bytes, more than can be allocated")]
    OutOfMemory { bytes: usize },
    /// The sparse factorization failed for a non-numerical reason.
    #[error("factorization failed: {0}")]
    Factorization(#[from] FactorizationFault),
    /// The dense eigen-decomposition failed to converge.
    #[error("eigen-decomposition failed: {0}")]
    Eigen(String),
}
