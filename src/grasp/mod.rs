//! Two-finger squeeze grasps with point contacts (thesis Chapter 4).
//!
//! A finger placement G(p_i, p_j) puts the still finger on boundary node i and the moving
//! finger on node j; the moving finger is displaced by d (a pure squeeze moves it toward the
//! still one, d = ρ (p_i − p_j)). With no slip, the deformation Δ and the contact force are
//! unique (Theorem 3). [`SqueezeSolver`] computes them with either of two engines, and
//! [`SqueezeSolver::grasp_test`] runs Algorithm 1, the ρ-squeeze test of Definition 1.

mod bem_check;
mod engine;
mod map;
mod rho_squeeze;

pub use bem_check::{BemCheck, compare_with_fem};
pub use engine::{
    EngineKind, EngineOptions, FieldPath, GeneralSqueeze, Squeeze, SqueezeSolver, snap_to_boundary,
};
pub use map::{GraspMap, IndependentSegments, TwoLevelMap, max_independent_segments};
pub use rho_squeeze::{ConeFailure, ContactRole, GraspTest, Stage, check_half_angle};

use crate::fem::FemError;
use crate::solve::SolveError;

/// Errors of the grasp layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GraspError {
    /// Both fingers were placed on the same node.
    #[error("both fingers are on boundary node {node}; place them on two different nodes")]
    CoincidentFingers { node: usize },
    /// A finger node is not on the boundary.
    #[error("node {node} is not on the boundary; fingers touch boundary nodes only")]
    NotOnBoundary { node: usize },
    /// A finger point is too far from the boundary to snap to it.
    #[error(
        "point ({x}, {y}) is {distance:.4e} m from the nearest boundary node {nearest}; place fingers on the boundary (at most {limit:.4e} m away)"
    )]
    FarFromBoundary {
        x: f64,
        y: f64,
        distance: f64,
        nearest: usize,
        limit: f64,
    },
    /// The relative squeeze depth is outside (0, 1).
    #[error("relative squeeze depth ρ = {0} must satisfy 0 < ρ < 1")]
    InvalidRho(f64),
    /// The friction coefficient is negative or not finite.
    #[error("friction coefficient μ = {0} must be finite and non-negative")]
    InvalidMu(f64),
    /// A displacement is not finite.
    #[error("finger displacement ({0}, {1}) is not finite")]
    NonFiniteDisplacement(f64, f64),
    /// A friction-cone half-angle outside [0, π/2) (or not a number) was given to the cone test.
    #[error("friction-cone half-angle {0} rad must be finite and in [0, π/2)")]
    InvalidHalfAngle(f64),
    /// A squeeze with a non-finite force or displacement (e.g. from `Squeeze::scaled(NaN)`).
    #[error("the squeeze is not finite (force {f}, finger displacement ({}, {})): no deformation or verdict", d[0], d[1])]
    NonFiniteSqueeze { f: f64, d: [f64; 2] },
    /// A cone angle of the ρ-squeeze test is not a number: the boundary tangent or the contact
    /// segment has no direction (zero length or not finite), so the test gives no verdict.
    #[error(
        "no verdict: the cone angle at the {contact:?} finger {stage:?} the squeeze is undefined \
         (boundary tangent ({}, {}), contact segment ({}, {}))",
        tangent[0], tangent[1], segment[0], segment[1]
    )]
    NoVerdict {
        contact: ContactRole,
        stage: Stage,
        tangent: [f64; 2],
        segment: [f64; 2],
    },
    /// A squeeze made by another solver (another engine or mesh) was given to this one.
    #[error("the squeeze was solved by another solver (engine or mesh) and cannot be evaluated here")]
    ForeignSqueeze,
    /// A dense matrix of the engine would exceed the memory budget.
    #[error(transparent)]
    Budget(#[from] crate::budget::BudgetError),
    /// A boundary loop index does not exist.
    #[error("boundary loop {index} does not exist (the mesh has {loops})")]
    NoSuchLoop { index: usize, loops: usize },
    /// The 4 × 4 system (4.21) is singular (should not happen for a valid mesh).
    #[error("the squeeze system for fingers at nodes {still} and {moving} is singular")]
    Singular { still: usize, moving: usize },
    /// The computation was cancelled through its [`crate::task::Progress`].
    #[error("cancelled")]
    Cancelled,
    /// The finite-element layer failed.
    #[error(transparent)]
    Fem(#[from] FemError),
    #[error(transparent)]
    Bem(#[from] crate::bem::BemError),
    /// A solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
}

/// Checks a relative squeeze depth.
pub fn check_rho(rho: f64) -> Result<f64, GraspError> {
    if rho.is_finite() && rho > 0.0 && rho < 1.0 {
        Ok(rho)
    } else {
        Err(GraspError::InvalidRho(rho))
    }
}

/// Checks a friction coefficient.
pub fn check_mu(mu: f64) -> Result<f64, GraspError> {
    if mu.is_finite() && mu >= 0.0 {
        Ok(mu)
    } else {
        Err(GraspError::InvalidMu(mu))
    }
}
