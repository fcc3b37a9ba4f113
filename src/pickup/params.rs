//! What a pick-up is given ([`PickupParams`]) and why a pick-up cannot be run
//! ([`PickupError`], [`RestingFailure`]).

use nalgebra::{Point3, Vector3};

use super::closure::ClosureError;
use super::contact3d::{Contact3dError, Violation};
use super::report::Phase;
use crate::mesh::TetMeshError;
use crate::mesh::placement::PlacementError;

/// Why a pick-up could not be run (bad input). A pick-up that fails returns its whole report.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PickupError {
    /// A parameter is out of range.
    #[error("invalid {name} = {value}: {why}")]
    Invalid {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    /// A finger point is not on the object's surface.
    #[error(
        "finger point {index} ({x}, {y}, {z}) is {distance:.3e} m from the surface (nearest surface node {nearest}); place fingers on the surface (within {limit:.3e} m, half the local element size)"
    )]
    NotOnSurface {
        index: usize,
        x: f64,
        y: f64,
        z: f64,
        distance: f64,
        nearest: usize,
        limit: f64,
    },
    /// Both fingers snap to the same node.
    #[error("both fingers are on surface node {node}; place them apart")]
    CoincidentFingers { node: usize },
    /// The given surface triangle cannot carry the object.
    #[error("the object cannot rest on surface triangle {triangle}: {why}")]
    CannotRestOn { triangle: usize, why: RestingFailure },
    /// The object cannot be set down on a facet of its hull.
    #[error(transparent)]
    Placement(#[from] PlacementError),
    /// The given resting triangle does not exist.
    #[error("surface triangle {index} does not exist (the surface has {count})")]
    NoSuchTriangle { index: usize, count: usize },
    /// A fingertip sphere would cut through the table (its centre lower than its radius).
    #[error(
        "fingertip {index} would go through the table: its centre is {centre_z:.4e} m above it at squeeze depth {depth:.4e} m, less than the radius {radius:.4e} m (place the finger higher or use a smaller tip)"
    )]
    FingerThroughTable {
        index: usize,
        centre_z: f64,
        depth: f64,
        radius: f64,
    },
    /// A finger direction is zero or not finite.
    #[error("finger direction {index} must be a finite non-zero vector")]
    BadDirection { index: usize },
    #[error(transparent)]
    Mesh(#[from] TetMeshError),
    #[error(transparent)]
    Closure(#[from] ClosureError),
    #[error(transparent)]
    Contact(#[from] Contact3dError),
    /// A state failed its own conditions (only with `verify`): a bug, reported not hidden.
    #[error("state {state} ({phase:?}) failed verification: {violation}")]
    Verification {
        state: usize,
        phase: Phase,
        violation: Violation,
    },
    /// Cancelled through the progress handle.
    #[error("cancelled")]
    Cancelled,
}

/// Why an object cannot rest on a given surface triangle.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RestingFailure {
    /// A node would be below the table: the triangle is not a facet of the convex hull.
    #[error("it is not on the convex hull: node {node} would be {depth:.3e} m below the table")]
    NotOnHull { node: usize, depth: f64 },
    /// The centre of mass does not project inside the triangle.
    #[error(
        "the vertical projection of the centre of mass ({x:.4}, {y:.4}) lies outside it: the object would tip over"
    )]
    Tips { x: f64, y: f64 },
    /// The turned mesh is not valid (a degenerate triangle).
    #[error(transparent)]
    Mesh(#[from] TetMeshError),
}

/// Parameters of a pick-up (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct PickupParams {
    /// Where the fingers first touch (in the mesh file's frame): snapped to surface nodes p_i,
    /// p_j of the resting object.
    pub at: [Point3<f64>; 2],
    /// Squeeze directions d̂1, d̂2 (default: from p_i toward p_j, and the opposite).
    pub dirs: Option<[Vector3<f64>; 2]>,
    /// F2 moves s per unit of F1 (default 1).
    pub s: f64,
    /// Fingertip radius R (m).
    pub radius: f64,
    /// Friction at the fingers μ_F and at the table μ_P.
    pub mu_finger: f64,
    pub mu_table: f64,
    /// Step of the squeeze depth and of the lift (m).
    pub step: f64,
    /// Squeeze limit: the pick-up fails if w(ρ) < m g at this depth (m).
    pub max_depth: f64,
    /// How far the fingers lift the object (m).
    pub lift: f64,
    /// Weight step h of the liftability test (N; default m g / 50).
    pub weight_step: Option<f64>,
    /// The liftability test fails when more than this fraction of the finger contacts slide.
    pub slide_fraction: f64,
    /// Squeeze until w(ρ) ≥ this factor × m g before lifting (1: the thesis's rule; more
    /// leaves a margin for the grip lost while the object stretches on the way up).
    pub lift_factor: f64,
    /// The surface triangle the object rests on (default: the lowest under its centre of mass).
    pub resting_triangle: Option<usize>,
    /// Check every state against its conditions (equilibrium, penetration, cones, stick, slip).
    pub verify: bool,
    /// Keep the displacement of every node in every recorded state (for animation).
    pub record_fields: bool,
}

impl PickupParams {
    /// Defaults around two finger points and a tip radius.
    pub fn new(at: [Point3<f64>; 2], radius: f64) -> Self {
        Self {
            at,
            dirs: None,
            s: 1.0,
            radius,
            mu_finger: 0.8,
            mu_table: 0.5,
            step: 2.5e-4,
            max_depth: 0.01,
            lift: 0.005,
            weight_step: None,
            slide_fraction: 0.5,
            lift_factor: 1.0,
            resting_triangle: None,
            verify: false,
            record_fields: false,
        }
    }

    /// Checks every parameter (an error names the first out of range).
    pub(super) fn validate(&self) -> Result<(), PickupError> {
        let positive = |name: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(PickupError::Invalid {
                    name,
                    value,
                    why: "must be positive and finite",
                })
            }
        };
        positive("radius", self.radius)?;
        positive("step", self.step)?;
        positive("max_depth", self.max_depth)?;
        for (name, mu) in [("mu_finger", self.mu_finger), ("mu_table", self.mu_table)] {
            if !(mu.is_finite() && mu >= 0.0) {
                return Err(PickupError::Invalid {
                    name,
                    value: mu,
                    why: "friction must be finite and non-negative",
                });
            }
        }
        if !(self.s.is_finite() && self.s >= 0.0) {
            return Err(PickupError::Invalid {
                name: "s",
                value: self.s,
                why: "must be finite and non-negative",
            });
        }
        if !(self.lift.is_finite() && self.lift >= 0.0) {
            return Err(PickupError::Invalid {
                name: "lift",
                value: self.lift,
                why: "must be finite and non-negative",
            });
        }
        if let Some(h) = self.weight_step {
            positive("weight_step", h)?;
        }
        if !(self.lift_factor.is_finite() && self.lift_factor >= 1.0) {
            return Err(PickupError::Invalid {
                name: "lift_factor",
                value: self.lift_factor,
                why: "must be at least 1",
            });
        }
        if !(self.slide_fraction.is_finite() && self.slide_fraction > 0.0 && self.slide_fraction <= 1.0) {
            return Err(PickupError::Invalid {
                name: "slide_fraction",
                value: self.slide_fraction,
                why: "must lie in (0, 1]",
            });
        }
        for (i, p) in self.at.iter().enumerate() {
            if !p.iter().all(|x| x.is_finite()) {
                return Err(PickupError::NotOnSurface {
                    index: i,
                    x: p.x,
                    y: p.y,
                    z: p.z,
                    distance: f64::NAN,
                    nearest: 0,
                    limit: 0.0,
                });
            }
        }
        if let Some(d) = &self.dirs {
            for (index, v) in d.iter().enumerate() {
                if !(v.iter().all(|x| x.is_finite()) && v.norm() > 0.0) {
                    return Err(PickupError::BadDirection { index });
                }
            }
        }
        Ok(())
    }
}
