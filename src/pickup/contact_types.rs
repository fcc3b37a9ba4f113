//! The shared vocabulary of the 3D contact problem ([`super::contact3d`]): the rigid bodies and
//! where they are, a node–body pair and its status, a solved state, why a solve fails or a state
//! is wrong, where Newton starts, and the solver's work counters. A leaf: [`super::contact3d`],
//! `newton` and `lu_cache` all use it, it uses none of them.

use nalgebra::{Point3, Vector3};

use crate::solve::SolveError;

/// A rigid body the solid can touch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Body {
    /// The moving fingertip F1.
    Finger1,
    /// The other fingertip F2.
    Finger2,
    /// The table, the plane z = 0.
    Table,
}

impl Body {
    /// The fingertip's index (0 or 1), `None` for the table.
    pub fn finger(self) -> Option<usize> {
        match self {
            Body::Finger1 => Some(0),
            Body::Finger2 => Some(1),
            Body::Table => None,
        }
    }
}

/// How a node relates to a body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// No contact: no force.
    Free,
    /// In contact, fixed in the body's frame.
    Stick,
    /// In contact, sliding with its force on the cone edge.
    Slip,
}

/// Where the bodies are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bodies {
    /// Whether the table is present (the liftability test removes it).
    pub table: bool,
    /// Fingertip centres (m), `None` for a finger not (yet) in play.
    pub fingers: [Option<Point3<f64>>; 2],
    /// Fingertip radius R (m).
    pub radius: f64,
}

impl Bodies {
    /// Whether `body` is in play (a finger placed, the table not removed).
    pub(super) fn present(&self, body: Body) -> bool {
        match body.finger() {
            Some(i) => self.fingers[i].is_some(),
            None => self.table,
        }
    }

    /// Gap g_N (m, negative when penetrating), outward normal of the body at the node (the
    /// direction it pushes), and the node's position relative to the body's frame.
    pub fn gap(&self, body: Body, x: &Point3<f64>) -> (f64, Vector3<f64>, Vector3<f64>) {
        match body.finger().and_then(|i| self.fingers[i]) {
            Some(c) => {
                let d = x - c;
                let dist = d.norm();
                let n = if dist > 0.0 { d / dist } else { Vector3::z() };
                (dist - self.radius, n, d)
            }
            None => (x.z, Vector3::z(), x.coords),
        }
    }
}

/// One node–body contact pair in a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pair {
    pub node: usize,
    pub body: Body,
    pub status: Status,
    /// Force the body exerts on the node (N).
    pub force: Vector3<f64>,
    /// The node's position in the body's frame (relative to the fingertip centre, or absolute
    /// for the table) in this state.
    pub relative: Vector3<f64>,
    /// The gap in this state (m).
    pub gap: f64,
}

/// A solved contact configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSolution {
    pub bodies: Bodies,
    /// Weight scale γ (1: the object's own weight).
    pub gamma: f64,
    /// Pairs tracked in this state (active ones and free ones near a body).
    pub pairs: Vec<Pair>,
    /// Rigid-mode coefficients b.
    pub rigid: [f64; 6],
}

impl ContactSolution {
    /// The pairs in contact.
    pub fn active(&self) -> impl Iterator<Item = &Pair> {
        self.pairs.iter().filter(|p| p.status != Status::Free)
    }

    /// Total force a body exerts on the object (N).
    pub fn body_force(&self, body: Body) -> Vector3<f64> {
        self.pairs
            .iter()
            .filter(|p| p.body == body)
            .map(|p| p.force)
            .sum()
    }

    /// The status of (node, body), free when not tracked.
    pub fn status(&self, node: usize, body: Body) -> Status {
        self.pairs
            .iter()
            .find(|p| p.node == node && p.body == body)
            .map(|p| p.status)
            .unwrap_or(Status::Free)
    }
}

/// Why a contact solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Contact3dError {
    /// The contacts do not hold the object: the system is singular (it would fall or spin).
    #[error("the contacts do not hold the object in place (singular contact system with {pairs} pairs)")]
    NotHeld { pairs: usize },
    /// Newton's method did not converge.
    #[error(
        "the contact problem did not converge in {iterations} Newton iterations (residual {residual:e} N)"
    )]
    NoConvergence { iterations: usize, residual: f64 },
    /// A node index is not on the surface or out of range.
    #[error("node {0} is not a surface node of the mesh")]
    NotOnSurface(usize),
    #[error(transparent)]
    Solve(#[from] SolveError),
    #[error(transparent)]
    Fem(#[from] crate::fem::FemError),
}

/// A state that fails its own conditions (see
/// [`ContactSolid::verify`](super::contact3d::ContactSolid::verify)).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Violation {
    #[error(
        "contact forces and weight are not in equilibrium: residual force {force:e} N, moment {moment:e} N·m (relative {relative:e})"
    )]
    Equilibrium { force: f64, moment: f64, relative: f64 },
    #[error("node {node} penetrates {body:?} by {depth:e} m")]
    Penetration { node: usize, body: Body, depth: f64 },
    #[error("node {node} pulls on {body:?} (normal force {normal:e} N)")]
    Tensile { node: usize, body: Body, normal: f64 },
    #[error(
        "node {node}'s force on {body:?} is outside its friction cone (|f_T| = {tangential:e} > μ f_N = {limit:e})"
    )]
    OutsideCone {
        node: usize,
        body: Body,
        tangential: f64,
        limit: f64,
    },
    #[error("sticking node {node} moved by {slip:e} m in the frame of {body:?}")]
    StickMoved { node: usize, body: Body, slip: f64 },
    #[error(
        "sliding node {node} on {body:?}: force not on the cone edge or not opposite to the slip ({why})"
    )]
    SlipLaw { node: usize, body: Body, why: String },
    #[error("node {node} in contact with {body:?} has a gap of {gap:e} m")]
    Gap { node: usize, body: Body, gap: f64 },
}

/// Where Newton starts a contact solve.
#[derive(Debug, Clone, Copy)]
pub enum Start<'a> {
    /// From the previous state's forces and rigid coefficients.
    Previous,
    /// From a predicted state's forces and rigid coefficients (its statuses are tried, frozen,
    /// when the natural ones leave the object unheld).
    Guess(&'a ContactSolution),
    /// From a state's forces with its statuses frozen for the first Newton steps: from a
    /// sticking guess the first step solves the bonded problem exactly, and the branches are
    /// then freed and checked — the start for settling a base with many contacts.
    Frozen(&'a ContactSolution),
}

impl<'a> Start<'a> {
    /// The state Newton starts from, `None` for the previous one.
    pub(super) fn state(self) -> Option<&'a ContactSolution> {
        match self {
            Start::Previous => None,
            Start::Guess(g) | Start::Frozen(g) => Some(g),
        }
    }
}

/// Work counters (solves, factorizations, Newton iterations) for benchmarks.
pub static SOLVES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
pub static FACTORIZATIONS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
pub static ITERATIONS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
/// BiCGSTAB iterations of the Newton steps.
pub static KRYLOV: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
