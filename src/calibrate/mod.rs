//! Calibration against measurements: matching measured points with simulated ones
//! (Appendix A), Young's modulus and Poisson's ratio from pressed cuboids (Appendix B), and
//! fitting ν (and E, from a measured finger force) to a measured deformation (ours).
//!
//! - [`matching`]: the least-squares similarity p ≈ s R q + t between two matched point sets,
//!   in closed form in the plane ((A.3)–(A.10)) and by Umeyama's SVD method in space, with
//!   or without the scale; residuals and RMS.
//! - [`material_test`]: E = F h / (a b Δh) and the exponents p₁, p₂ of Appendix B over
//!   several samples, their spread and the isotropy check p₁ ≈ p₂; a virtual press test of a
//!   cuboid by our 3D FEM ([`press_cuboid`]) to see what the formulas give on a known material.
//! - [`align`]: measured points aligned to a model boundary by a similarity, matched by order
//!   or by closest points (iterative closest points with Appendix A, then Gauss–Newton on the
//!   point-to-curve distances).
//! - [`fit`]: ν that makes the model's deformed boundary under a displacement-specified
//!   squeeze match a measured outline best (after the Appendix A alignment), with its
//!   residual, a confidence interval from the curvature of the residual, the curve RMS(ν),
//!   and E from a measured finger force.
//!
//! For the workbench's "Compare with a measurement": [`compare_with_boundary`] aligns measured
//! points to any deformed boundary ([`BoundaryCurves`]) and returns the aligned points, their
//! residual vectors and the RMS; [`SqueezeFit::rms_curve`] gives RMS(ν) and
//! [`SqueezeFit::fit`] the fitted ν.

pub mod align;
pub mod fit;
pub mod matching;
pub mod material_test;

pub use align::{AlignOptions, BoundaryCurves, Comparison, Correspondence, compare_with_boundary};
pub use fit::{CurvePoint, FitOptions, PoissonFit, SqueezeFit, SqueezeState, student_t_quantile};
pub use matching::{AppendixACoefficients, PointMatch, Scaling, Similarity, match_planar, match_spatial};
pub use material_test::{
    CuboidSample, ISOTROPY_TOLERANCE, Isotropy, MaterialEstimate, Plates, PressOutcome, PressTest,
    SAMPLE_COLUMNS, SampleEstimate, Spread, estimate_material, parse_samples, press_cuboid, read_samples,
};

use crate::fem::FemError;
use crate::grasp::GraspError;
use crate::mesh::TetMeshError;
use crate::solve::SolveError;

/// Errors of the calibration layer, each with the offending data.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// The two point sets of a match have different sizes (rows are matched by order).
    #[error(
        "the point sets have {p} and {q} points; matched sets need the same number (row i of one matches row i of the other)"
    )]
    CountMismatch { p: usize, q: usize },
    /// Too few points to determine the transform.
    #[error("{n} point(s) given; at least {min} are needed")]
    TooFewPoints { n: usize, min: usize },
    /// A coordinate is NaN or infinite.
    #[error("point {index} of {set} has a non-finite coordinate")]
    NonFinite { set: &'static str, index: usize },
    /// All points of one set coincide: no scale or rotation can be determined.
    #[error("all points of {set} coincide (spread {spread:e}); the transform is undetermined")]
    Coincident { set: &'static str, spread: f64 },
    /// The points determine no unique rotation (in space: collinear points; in both: sets
    /// without any linear correlation).
    #[error("the rotation is undetermined: {why}")]
    RotationUndetermined { why: &'static str },
    /// The singular value decomposition did not converge.
    #[error("the SVD of the 3 × 3 cross-covariance did not converge")]
    Svd,
    /// No press-test samples were given.
    #[error("no press-test samples were given")]
    NoSamples,
    /// A press-test measurement is out of range.
    #[error("sample {sample}: {name} = {value} {why}")]
    Measurement {
        /// Index of the sample (from 0).
        sample: usize,
        /// Which quantity (`force`, `h`, `a`, `b`, `dh`, `da`, `db`).
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    /// The measured point set does not fit the matched-by-order mode.
    #[error(
        "{got} measured points for {expected} boundary nodes: matched by order, row i must be boundary node i (all loops in order)"
    )]
    MatchedCount { expected: usize, got: usize },
    /// An option is out of range.
    #[error("{name} = {value} {why}")]
    InvalidOption {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    /// A boundary has no segment to measure distances to.
    #[error("the boundary has no segments")]
    EmptyBoundary,
    /// The computation was cancelled through its [`crate::task::Progress`].
    #[error("cancelled")]
    Cancelled,
    /// The squeeze set-up was rejected.
    #[error(transparent)]
    Grasp(#[from] GraspError),
    /// The finite-element layer failed.
    #[error(transparent)]
    Fem(#[from] FemError),
    /// A solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// The virtual press test's cuboid could not be meshed.
    #[error(transparent)]
    Mesh(#[from] TetMeshError),
}
