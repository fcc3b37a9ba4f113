//! Picking a soft solid off a table with two round fingertips (thesis Chapter 6, Algorithm 2).
//!
//! 1. Force closure of the two finger contacts with the centre of the resting triangle, as
//!    frictional point contacts on the rigid shape ([`closure`], a cone program).
//! 2. The resting configuration under gravity (§6.5): table contacts grow where nodes would
//!    go below the plane and slide where their force leaves the table's cone.
//! 3. and 4. The squeeze (§6.6): fingertip F1 translates along d̂1 and F2 along d̂2 by s per unit of
//!    F1; contacts appear, break, stick and slip (the four events of §5.2, each located in depth
//!    by bisection to [`EVENT_TOLERANCE`] of the step); after each state the liftable weight
//!    w(ρ) is updated with the table removed and the finger contacts clamped, in steps h,
//!    until a finger would slide or the sliding fraction passes a threshold.
//! 5. Once w(ρ) ≥ m g both fingers translate up: table contacts break; success when the
//!    object hangs free in the fingers, failure when all contacts of one finger slide (it
//!    slips out) or the squeeze limit comes first.
//!
//! Every state is computed by [`contact3d::ContactSolid`] from one factorization of K and the
//! compliance of the candidate contact nodes, and can be verified against its conditions.

pub mod closure;
pub mod contact3d;

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::fem::{ElasticMaterial, SolidMaterial};
use crate::mesh::placement::{PlacementError, TableTriangle, resting_facet, table_triangle};
use crate::mesh::{TetMesh3d, TetMeshError};
use crate::task::Progress;
pub use closure::{ClosureError, ForceClosure, PointContact, force_closure};
pub use contact3d::{
    Bodies, Body, Contact3dError, ContactSolid, ContactSolution, Pair, Start, Status, Violation,
};

/// Events are located within this fraction of the step (by bisection).
pub const EVENT_TOLERANCE: f64 = 1.0;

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

    fn validate(&self) -> Result<(), PickupError> {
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

/// The phase of the pick-up a state or event belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    Rest,
    Squeeze,
    Lift,
}

impl Phase {
    /// The phase's name: rest, squeeze or lift.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Rest => "rest",
            Phase::Squeeze => "squeeze",
            Phase::Lift => "lift",
        }
    }
}

/// The four events of §5.2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PickupEventKind {
    NewContact,
    Break,
    StickToSlip,
    SlipToStick,
}

/// One event: a node starts or stops touching a body, or starts or stops sliding on it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Event {
    /// Squeeze depth ρ at the event (m).
    pub depth: f64,
    /// Lift height at the event (m; 0 before the lift).
    pub lift: f64,
    pub node: usize,
    pub body: Body,
    pub kind: PickupEventKind,
    pub phase: Phase,
}

/// A recorded state: where the fingers were, the contacts and (optionally) the field.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedState {
    pub phase: Phase,
    /// Squeeze depth ρ (m).
    pub depth: f64,
    /// Lift height (m).
    pub lift: f64,
    pub contacts: ContactSolution,
    /// Displacement of every node (3n) when recorded.
    pub displacement: Option<Vec<f64>>,
}

/// The liftable weight at a squeeze depth.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Liftable {
    pub depth: f64,
    /// w(ρ) (N).
    pub w: f64,
}

/// The whole report of a pick-up.
#[derive(Debug, Clone)]
pub struct Pickup {
    pub success: bool,
    /// Why it failed (empty on success).
    pub reason: String,
    /// The phase the run ended in.
    pub phase: Phase,
    /// The run ended because a state could not be solved (the contact problem did not
    /// converge even on refined steps, or a state failed its verification): `reason` says which
    /// and where; `states` holds every state solved before it.
    pub unsolved: bool,
    pub force_closure: ForceClosure,
    /// m g (N).
    pub weight: f64,
    /// The object as it rests on the table (before deformation): the mesh set down on its
    /// table triangle in z = 0, and the transform from the frame it was given in.
    pub mesh: TetMesh3d,
    pub pose: Isometry3<f64>,
    /// The three nodes the object rests on first (the thesis's resting triangle: a surface
    /// triangle of the resting facet, or three support nodes around the centre of mass on a
    /// ring or on feet).
    pub table_triangle: TableTriangle,
    /// The finger nodes p_i, p_j.
    pub finger_nodes: [usize; 2],
    /// The finger points as given and where they snapped.
    pub fingers: [FingerSnap; 2],
    /// Finger squeeze directions (F2's scaled by s).
    pub directions: [Vector3<f64>; 2],
    /// Fingertip centres at ρ = 0.
    pub finger_start: [Point3<f64>; 2],
    pub radius: f64,
    /// Table contacts and largest displacement at rest.
    pub rest_table_contacts: usize,
    pub rest_max_displacement: f64,
    pub events: Vec<Event>,
    pub liftable_weight: Vec<Liftable>,
    /// Squeeze depth at which the lift started.
    pub lift_depth: Option<f64>,
    /// Height of the object's lowest point above the table at the end (m).
    pub lifted_height: f64,
    /// Every accepted state (rest first; none when the resting state could not be solved).
    pub states: Vec<RecordedState>,
}

impl Pickup {
    /// The last state (none when the resting state could not be solved).
    pub fn final_state(&self) -> Option<&RecordedState> {
        self.states.last()
    }
}

/// Area-weighted outward normals of the surface at every node, for vertices `x` (+z where a
/// node has no surface area).
pub fn surface_normals(mesh: &TetMesh3d, x: &[Point3<f64>]) -> Vec<Vector3<f64>> {
    let mut n = vec![Vector3::zeros(); x.len()];
    for t in mesh.surface_triangles() {
        let a = (x[t[1]] - x[t[0]]).cross(&(x[t[2]] - x[t[0]]));
        for &v in t {
            n[v] += a;
        }
    }
    n.iter()
        .map(|v| {
            if v.norm() > 0.0 {
                v.normalize()
            } else {
                Vector3::z()
            }
        })
        .collect()
}

/// Turns `mesh` so that surface triangle `tri` lies on z = 0 facing down, and checks that the
/// centre of mass is above it and the object above the table.
fn level_on(mesh: &TetMesh3d, tri: usize) -> Result<(TetMesh3d, Isometry3<f64>), RestingFailure> {
    let t = mesh.surface_triangles()[tri];
    let v = mesh.vertices();
    let n = (v[t[1]] - v[t[0]]).cross(&(v[t[2]] - v[t[0]])).normalize();
    let down = -Vector3::z();
    let rot = Rotation3::rotation_between(&n, &down)
        .unwrap_or_else(|| Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
    let turned: Vec<Point3<f64>> = v.iter().map(|p| rot * p).collect();
    let z0 = turned[t[0]].z;
    let iso = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, -z0),
        UnitQuaternion::from_rotation_matrix(&rot),
    );
    let placed: Vec<Point3<f64>> = v.iter().map(|p| iso * p).collect();
    let h = placed.iter().map(|p| p.z).fold(0.0, f64::max);
    if let Some(k) = (0..placed.len()).find(|&k| placed[k].z < -1e-9 * h.max(1e-300)) {
        return Err(RestingFailure::NotOnHull {
            node: k,
            depth: -placed[k].z,
        });
    }
    let posed = TetMesh3d::new(placed, mesh.tets().to_vec())?;
    let c = posed.centroid();
    let [a, b, cc] = t.map(|k| posed.vertices()[k]);
    let side = |p: Point3<f64>, q: Point3<f64>| (q.x - p.x) * (c.y - p.y) - (q.y - p.y) * (c.x - p.x);
    let area = ((b.x - a.x) * (cc.y - a.y) - (cc.x - a.x) * (b.y - a.y)).abs();
    let eps = 1e-9 * area;
    let (s1, s2, s3) = (side(a, b), side(b, cc), side(cc, a));
    let inside = (s1 >= -eps && s2 >= -eps && s3 >= -eps) || (s1 <= eps && s2 <= eps && s3 <= eps);
    if !inside {
        return Err(RestingFailure::Tips { x: c.x, y: c.y });
    }
    Ok((posed, iso))
}

/// A finger point snapped to the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FingerSnap {
    /// The surface node the fingertip first touches.
    pub node: usize,
    /// The given point in the resting frame (m).
    pub point: Point3<f64>,
    /// Its distance to the surface (m).
    pub surface_distance: f64,
    /// Its distance to the node (m).
    pub node_distance: f64,
}

/// The surface node nearest to `q`, the distance from `q` to the surface and the size of the
/// surface triangle nearest to it (its mean edge length).
fn snap_to_surface(mesh: &TetMesh3d, q: &Point3<f64>) -> (usize, f64, f64, f64) {
    use parry3d_f64::math::Vector as PVector;
    use parry3d_f64::query::PointQuery;
    let v = mesh.vertices();
    let pv = |p: &Point3<f64>| PVector::new(p.x, p.y, p.z);
    let at = pv(q);
    let mut nearest_tri = (f64::INFINITY, 0.0);
    for t in mesh.surface_triangles() {
        let [a, b, c] = t.map(|k| v[k]);
        let tri = parry3d_f64::shape::Triangle::new(pv(&a), pv(&b), pv(&c));
        let d = tri.distance_to_local_point(at, true);
        if d < nearest_tri.0 {
            let size = ((b - a).norm() + (c - b).norm() + (a - c).norm()) / 3.0;
            nearest_tri = (d, size);
        }
    }
    let (node, node_distance) = mesh
        .surface_nodes()
        .iter()
        .map(|&k| (k, (v[k] - q).norm()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((0, f64::INFINITY));
    (node, node_distance, nearest_tri.0, nearest_tri.1)
}

/// The failure reason when the contacts cannot hold the object in place.
fn not_held(pairs: usize, what: &str, at: f64) -> String {
    format!(
        "at {what} {at:.4e} m the {pairs} contacts no longer hold the object in place: it can turn freely (two point-like finger contacts give no resistance to turning about the line through them)"
    )
}

/// Pair statuses as a map for comparing states.
fn statuses(s: &ContactSolution) -> Vec<((usize, Body), Status)> {
    let mut v: Vec<((usize, Body), Status)> = s.pairs.iter().map(|p| ((p.node, p.body), p.status)).collect();
    v.sort_by_key(|a| a.0);
    v
}

/// The events between two states (by pair status).
fn changes(before: &ContactSolution, after: &ContactSolution) -> Vec<(usize, Body, PickupEventKind)> {
    let a = statuses(before);
    let b = statuses(after);
    let get = |v: &[((usize, Body), Status)], key: (usize, Body)| {
        v.binary_search_by_key(&key, |x| x.0)
            .map(|i| v[i].1)
            .unwrap_or(Status::Free)
    };
    let mut keys: Vec<(usize, Body)> = a.iter().chain(&b).map(|x| x.0).collect();
    keys.sort();
    keys.dedup();
    let mut out = Vec::new();
    for key in keys {
        let (s0, s1) = (get(&a, key), get(&b, key));
        let kind = match (s0, s1) {
            (Status::Free, Status::Stick | Status::Slip) => Some(PickupEventKind::NewContact),
            (Status::Stick | Status::Slip, Status::Free) => Some(PickupEventKind::Break),
            (Status::Stick, Status::Slip) => Some(PickupEventKind::StickToSlip),
            (Status::Slip, Status::Stick) => Some(PickupEventKind::SlipToStick),
            _ => None,
        };
        if let Some(k) = kind {
            out.push((key.0, key.1, k));
        }
    }
    out
}

/// One step of the march: the state it was solved from, the accepted state, its field, its
/// parameter and the events at it.
type Advance = (
    ContactSolution,
    ContactSolution,
    Vec<f64>,
    f64,
    Vec<(usize, Body, PickupEventKind)>,
);

/// The stepping machinery shared by the squeeze and the lift.
struct Driver<'a> {
    model: ContactSolid,
    params: &'a PickupParams,
    band: f64,
    gap_tol: f64,
    progress: Option<&'a Progress>,
    /// The last two accepted states of the march with their parameters (for the predictor).
    trail: Option<[(f64, ContactSolution); 2]>,
}

/// The state `a + w (b − a)`: forces matched by (node, body) (a pair missing on one side has
/// zero force there) and rigid coefficients blended; `a`'s bodies and statuses.
fn blend(a: &ContactSolution, b: &ContactSolution, w: f64) -> ContactSolution {
    let mut out = a.clone();
    out.pairs.clear();
    let from_b: std::collections::HashMap<(usize, Body), Vector3<f64>> =
        b.pairs.iter().map(|p| ((p.node, p.body), p.force)).collect();
    for p in &a.pairs {
        let fb = from_b.get(&(p.node, p.body)).copied().unwrap_or_default();
        out.pairs.push(Pair {
            force: p.force + (fb - p.force) * w,
            ..*p
        });
    }
    for p in &b.pairs {
        if !a.pairs.iter().any(|q| q.node == p.node && q.body == p.body) {
            out.pairs.push(Pair {
                force: p.force * w,
                ..*p
            });
        }
    }
    for (m, x) in out.rigid.iter_mut().enumerate() {
        *x += (b.rigid[m] - *x) * w;
    }
    out
}

impl Driver<'_> {
    /// The predicted state at `t1` from `prev` at `t0`: linear extrapolation through the state
    /// accepted before it when the march goes on from there (same weight scale), else none.
    fn predict(&self, prev: &ContactSolution, t0: f64, t1: f64) -> Option<ContactSolution> {
        let [(ta, a), (tb, b)] = self.trail.as_ref()?;
        if *tb != t0 || b != prev || a.gamma != b.gamma || tb == ta {
            return None;
        }
        Some(blend(a, b, (t1 - ta) / (tb - ta)))
    }

    /// Records the accepted step from `from` at `t0` to `to` at `t1`.
    fn accepted(&mut self, from: &ContactSolution, t0: f64, to: &ContactSolution, t1: f64) {
        self.trail = Some([(t0, from.clone()), (t1, to.clone())]);
    }

    /// Solves one step from `prev` to `bodies`, Newton started from `guess` (else `prev`),
    /// adding candidates for untracked penetrations.
    fn solve_from(
        &mut self,
        prev: &ContactSolution,
        bodies: Bodies,
        gamma: f64,
        guess: Option<&ContactSolution>,
    ) -> Result<(ContactSolution, Vec<f64>), PickupError> {
        self.solve_with(prev, bodies, gamma, guess.map_or(Start::Previous, Start::Guess))
    }

    /// [`solve_from`](Self::solve_from) with Newton started as `start` says.
    fn solve_with(
        &mut self,
        prev: &ContactSolution,
        bodies: Bodies,
        gamma: f64,
        start: Start<'_>,
    ) -> Result<(ContactSolution, Vec<f64>), PickupError> {
        let mut band = self.band;
        for _ in 0..6 {
            let s = self.model.solve_with(prev, bodies, gamma, band, start)?;
            let u = self.model.field(&s)?;
            let hits = self.model.untracked_penetrations(&s, &u, self.gap_tol);
            if hits.is_empty() {
                return Ok((s, u));
            }
            let new: Vec<usize> = hits
                .iter()
                .copied()
                .filter(|v| !self.model.candidates().contains(v))
                .collect();
            if new.is_empty() {
                band *= 2.0;
            } else {
                self.model.add_candidates(&new)?;
            }
        }
        let s = self.model.solve_with(prev, bodies, gamma, band, start)?;
        let u = self.model.field(&s)?;
        Ok((s, u))
    }

    fn check(
        &self,
        prev: &ContactSolution,
        s: &ContactSolution,
        u: &[f64],
        index: usize,
        phase: Phase,
    ) -> Result<(), PickupError> {
        if self.params.verify {
            self.model
                .verify(prev, s, u, 1e-8, self.gap_tol)
                .map_err(|violation| PickupError::Verification {
                    state: index,
                    phase,
                    violation,
                })?;
        }
        Ok(())
    }

    /// Advances from `prev` (at parameter `t0`) toward `t1` with bodies `at(t)`, stopping at
    /// the first event (located by bisection to [`EVENT_TOLERANCE`] of the step). Returns the
    /// state it was solved from (`prev`, or an event-free state on the way), the accepted
    /// state, its field, its parameter and the events at it.
    fn advance(
        &mut self,
        prev: &ContactSolution,
        t0: f64,
        t1: f64,
        at: &dyn Fn(f64) -> Bodies,
    ) -> Result<Advance, PickupError> {
        let (lo, step) = self.advance_located(prev, t0, t1, at)?;
        self.accepted(&step.0, lo, &step.1, step.3);
        Ok(step)
    }

    /// [`advance`](Self::advance), also returning the parameter of the state it was solved from.
    fn advance_located(
        &mut self,
        prev: &ContactSolution,
        t0: f64,
        t1: f64,
        at: &dyn Fn(f64) -> Bodies,
    ) -> Result<(f64, Advance), PickupError> {
        if self.progress.is_some_and(|p| p.is_cancelled()) {
            return Err(PickupError::Cancelled);
        }
        // A step that does not converge is halved (up to six times).
        let mut t1 = t1;
        let mut halvings = 0;
        let (s1, u1) = loop {
            let guess = self.predict(prev, t0, t1);
            match self.solve_from(prev, at(t1), prev.gamma, guess.as_ref()) {
                Ok(x) => break x,
                Err(PickupError::Contact(Contact3dError::NoConvergence { .. })) if halvings < 6 => {
                    halvings += 1;
                    t1 = t0 + 0.5 * (t1 - t0);
                }
                Err(e) => return Err(e),
            }
        };
        if changes(prev, &s1).is_empty() {
            return Ok((t0, (prev.clone(), s1, u1, t1, Vec::new())));
        }
        // (With a margin for rounding: a whole step t1 − t0 of `step` computed from parameters
        // like 0.0035 and 0.004 can exceed `step` by an ulp and would be bisected for nothing.)
        let tol = EVENT_TOLERANCE * self.params.step * (1.0 + 1e-9);
        let (mut lo, mut hi) = (t0, t1);
        let (mut base, mut hit, mut hit_u) = (prev.clone(), s1, u1);
        while hi - lo > tol {
            let mid = 0.5 * (lo + hi);
            // Locating an event is a refinement: a solve that does not converge ends it with
            // the event located as far as it got.
            let guess = blend(&base, &hit, (mid - lo) / (hi - lo));
            let (sm, um) = match self.solve_from(&base, at(mid), prev.gamma, Some(&guess)) {
                Ok(x) => x,
                Err(PickupError::Contact(Contact3dError::NoConvergence { .. })) => break,
                Err(e) => return Err(e),
            };
            if changes(&base, &sm).is_empty() {
                // No event yet: go on from the state at mid.
                lo = mid;
                base = sm;
                let (sh, uh) = match self.solve_from(&base, at(hi), prev.gamma, Some(&hit)) {
                    Ok(x) => x,
                    Err(PickupError::Contact(Contact3dError::NoConvergence { .. })) => {
                        // Accept the event-free state at mid; the march goes on from there.
                        let u_mid = self.model.field(&base)?;
                        return Ok((lo, (base.clone(), base, u_mid, mid, Vec::new())));
                    }
                    Err(e) => return Err(e),
                };
                if changes(&base, &sh).is_empty() {
                    // The event vanished on the finer path: accept hi without it.
                    return Ok((lo, (base, sh, uh, hi, Vec::new())));
                }
                hit = sh;
                hit_u = uh;
            } else {
                hi = mid;
                hit = sm;
                hit_u = um;
            }
        }
        let ev = changes(&base, &hit);
        Ok((lo, (base, hit, hit_u, hi, ev)))
    }
}

/// The finger force and sliding counts of the liftability test at weight scale γ.
fn lift_test(
    model: &ContactSolid,
    finger_pairs: &[Pair],
    f0: &[Vector3<f64>],
    f1: &[Vector3<f64>],
    gamma: f64,
    normals: &[Vector3<f64>],
    slide_fraction: f64,
) -> bool {
    let mut slid = [0usize; 2];
    let mut count = [0usize; 2];
    for (k, p) in finger_pairs.iter().enumerate() {
        let f = f0[k] + f1[k] * gamma;
        let n = normals[k];
        let f_n = f.dot(&n);
        let f_t = (f - n * f_n).norm();
        let i = p.body.finger().unwrap_or(0);
        count[i] += 1;
        if f_n <= 0.0 || f_t > model.mu(p.body) * f_n {
            slid[i] += 1;
        }
    }
    let total: usize = count.iter().sum();
    let sliding: usize = slid.iter().sum();
    let finger_slides = (0..2).any(|i| count[i] == 0 || slid[i] == count[i]);
    !(finger_slides || (sliding as f64) > slide_fraction * total as f64)
}

/// The liftable weight w at `state` (table removed, finger contacts clamped where they are):
/// the forces are linear in the weight, f = f0 + γ f1; w is raised from `w_prev` in steps `h`
/// until the test fails (§6.6). Returns w(ρ).
fn liftable_weight(
    model: &ContactSolid,
    state: &ContactSolution,
    u: &[f64],
    w_prev: f64,
    h: f64,
    slide_fraction: f64,
    w_cap: f64,
) -> f64 {
    let pairs: Vec<Pair> = state
        .active()
        .filter(|p| p.body != Body::Table)
        .copied()
        .collect();
    if pairs.is_empty() {
        return w_prev;
    }
    let Some((f0, f1)) = model.clamped_forces(&pairs, u) else {
        return w_prev;
    };
    let normals: Vec<Vector3<f64>> = pairs
        .iter()
        .map(|p| {
            let x =
                model.reference()[p.node] + Vector3::new(u[3 * p.node], u[3 * p.node + 1], u[3 * p.node + 2]);
            state.bodies.gap(p.body, &x).1
        })
        .collect();
    let mg = model.weight();
    let mut k = 1usize;
    let cap = (((w_cap - w_prev) / h).ceil().max(1.0) as usize) + 1;
    while k <= cap {
        let w = w_prev + k as f64 * h;
        if !lift_test(model, &pairs, &f0, &f1, w / mg, &normals, slide_fraction) {
            break;
        }
        k += 1;
    }
    w_prev + (k - 1) as f64 * h
}

/// Runs Algorithm 2 on `mesh` with `material` and `params` (finger points in `mesh`'s frame;
/// the object is first set down on its resting facet, [`resting_pose`]).
///
/// Bad input is an error. A run that fails — no force closure, a finger that slips, the
/// squeeze limit, or a state that cannot be solved even on refined steps
/// ([`Pickup::unsolved`]) — returns its whole report with the states so far.
pub fn pickup(
    mesh: &TetMesh3d,
    material: &SolidMaterial,
    params: &PickupParams,
    progress: Option<&Progress>,
) -> Result<Pickup, PickupError> {
    params.validate()?;
    material
        .validate()
        .map_err(crate::fem::FemError::from)
        .map_err(Contact3dError::from)?;
    let (table, posed, pose) = posed_on(mesh, params.resting_triangle)?;
    let fingers = snap_fingers(&posed, &pose, &params.at)?;
    let finger_nodes = fingers.map(|f| f.node);
    let v = posed.vertices();
    let (lo, hi) = posed.bounding_box();
    let diag = (hi - lo).norm();
    // The nodes on the table plane (the resting facet's support).
    let support: Vec<usize> = posed
        .surface_nodes()
        .iter()
        .copied()
        .filter(|&k| v[k].z <= crate::mesh::placement::RESTING_TOL * diag)
        .collect();
    // Candidates: the nodes near the table and near the finger points.
    let height = hi.z - lo.z;
    let reach = (0.6 * params.radius).max(4.0 * params.step).min(0.5 * diag);
    let candidates: Vec<usize> = posed
        .surface_nodes()
        .iter()
        .copied()
        .filter(|&k| v[k].z <= 0.05 * height || finger_nodes.iter().any(|&f| (v[k] - v[f]).norm() <= reach))
        .collect();
    let model = ContactSolid::new(&posed, material, params.mu_finger, params.mu_table, &candidates)?;
    let weight = model.weight();
    let mut driver = Driver {
        model,
        params,
        band: 0.05 * height,
        gap_tol: 1e-9 * diag,
        progress,
        trail: None,
    };
    // Step 2: the resting configuration.
    let rest_bodies = Bodies {
        table: true,
        fingers: [None, None],
        radius: params.radius,
    };
    let (rest, rest_failure) = match settle(&mut driver, &posed, &table, &support, rest_bodies) {
        Ok(r) => (Some(r), None),
        Err(PickupError::Cancelled) => return Err(PickupError::Cancelled),
        Err(e) => (None, Some(e)),
    };
    let mut events = Vec::new();
    let (rest_max_displacement, rest_table_contacts) = match &rest {
        Some((state, u)) => {
            events = rest_events(&driver.model, rest_bodies, state, &table.nodes);
            let max = u
                .chunks_exact(3)
                .map(|c| (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt())
                .fold(0.0, f64::max);
            (max, state.active().filter(|p| p.body == Body::Table).count())
        }
        None => (0.0, 0),
    };
    // Fingertips touching the resting object at p_i, p_j (the undeformed object when the
    // resting state could not be solved).
    let x_rest: Vec<Point3<f64>> = match &rest {
        Some((_, u)) => crate::gravity::moved_vertices(v, u, 1.0),
        None => v.to_vec(),
    };
    let normals = surface_normals(&posed, &x_rest);
    let [pi, pj] = finger_nodes;
    let finger_start = [
        x_rest[pi] + normals[pi] * params.radius,
        x_rest[pj] + normals[pj] * params.radius,
    ];
    let directions = match params.dirs {
        Some([d1, d2]) => [d1.normalize(), d2.normalize() * params.s],
        None => {
            let d = (x_rest[pj] - x_rest[pi]).normalize();
            [d, -d * params.s]
        }
    };
    for (index, (c, d)) in finger_start.iter().zip(&directions).enumerate() {
        for depth in [0.0, params.max_depth] {
            let centre_z = c.z + d.z * depth;
            if centre_z < params.radius * (1.0 - 1e-9) {
                return Err(PickupError::FingerThroughTable {
                    index: index + 1,
                    centre_z,
                    depth,
                    radius: params.radius,
                });
            }
        }
    }
    // Step 1: force closure on the rigid (resting) shape.
    let tri_centre = Point3::from(
        table
            .nodes
            .iter()
            .map(|&k| x_rest[k].coords)
            .sum::<Vector3<f64>>()
            / 3.0,
    );
    let com = posed.centroid();
    let fc = force_closure(
        &[
            PointContact {
                point: x_rest[pi],
                normal: -normals[pi],
                mu: params.mu_finger,
            },
            PointContact {
                point: x_rest[pj],
                normal: -normals[pj],
                mu: params.mu_finger,
            },
            PointContact {
                point: tri_centre,
                normal: Vector3::z(),
                mu: params.mu_table,
            },
        ],
        com,
        diag,
    )?;
    let mut report = Pickup {
        success: false,
        reason: String::new(),
        phase: Phase::Rest,
        unsolved: false,
        force_closure: fc.clone(),
        weight,
        mesh: posed.clone(),
        pose,
        table_triangle: table,
        finger_nodes,
        fingers,
        directions,
        finger_start,
        radius: params.radius,
        rest_table_contacts,
        rest_max_displacement,
        events,
        liftable_weight: vec![Liftable { depth: 0.0, w: 0.0 }],
        lift_depth: None,
        lifted_height: 0.0,
        states: Vec::new(),
    };
    let Some((rest, rest_u)) = rest else {
        let e = rest_failure.map(|e| e.to_string()).unwrap_or_default();
        report.reason = format!("the resting state could not be solved: {e}");
        report.unsolved = true;
        return Ok(report);
    };
    report.states.push(RecordedState {
        phase: Phase::Rest,
        depth: 0.0,
        lift: 0.0,
        contacts: rest.clone(),
        displacement: params.record_fields.then(|| rest_u.clone()),
    });
    if !fc.closure {
        report.reason = format!("no force closure: {}", fc.reason);
        return Ok(report);
    }
    let (radius, step) = (params.radius, params.step);
    let squeeze_at = move |rho: f64| Bodies {
        table: true,
        fingers: [
            Some(finger_start[0] + directions[0] * rho),
            Some(finger_start[1] + directions[1] * rho),
        ],
        radius,
    };
    if let Some(p) = progress {
        p.start(((params.max_depth + params.lift) / step).ceil() as usize + 1);
    }
    // Steps 3–4: squeeze until liftable.
    let mut state = rest;
    state.bodies = squeeze_at(0.0);
    report.phase = Phase::Squeeze;
    let Some((state, u, rho)) = squeeze(&mut driver, &mut report, state, rest_u, &squeeze_at)? else {
        report.lifted_height = 0.0;
        return Ok(report);
    };
    // Step 5: lift.
    report.lift_depth = Some(rho);
    report.phase = Phase::Lift;
    let lift_at = move |l: f64| {
        let mut b = squeeze_at(rho);
        for c in b.fingers.iter_mut().flatten() {
            c.z += l;
        }
        b
    };
    let (state, u) = lift(&mut driver, &mut report, state, u, rho, &lift_at)?;
    let lowest = v
        .iter()
        .enumerate()
        .map(|(k, p)| p.z + u[3 * k + 2])
        .fold(f64::INFINITY, f64::min);
    report.lifted_height = lowest.max(0.0);
    if report.reason.is_empty() {
        if state.active().any(|p| p.body == Body::Table) {
            report.reason = format!(
                "after lifting the fingers by {:.4e} m the object still touches the table",
                params.lift
            );
        } else {
            report.success = true;
        }
    }
    Ok(report)
}

/// Two opposite points of the surface of an object resting on z = 0 where two fingertips of
/// radius `radius` can take it: on a horizontal line through the centre of mass (at the
/// centre of mass's height, at least `radius` above the table and at most 90 % of the
/// height), the outermost surface points on either side. Of eight directions (every 22.5°)
/// the line whose two surfaces face each other best (outward normals within 25° of
/// opposite), the narrowest of those; else the best facing. `None` if no line meets the
/// surface.
pub fn opposite_points(mesh: &TetMesh3d, radius: f64) -> Option<[Point3<f64>; 2]> {
    use parry3d_f64::math::Vector as PVector;
    use parry3d_f64::query::{Ray, RayCast};
    let v = mesh.vertices();
    let pv: Vec<PVector> = v.iter().map(|p| PVector::new(p.x, p.y, p.z)).collect();
    let idx: Vec<[u32; 3]> = mesh
        .surface_triangles()
        .iter()
        .map(|t| t.map(|k| k as u32))
        .collect();
    let tm = parry3d_f64::shape::TriMesh::new(pv, idx).ok()?;
    let (lo, hi) = mesh.bounding_box();
    let reach = 2.0 * (hi - lo).norm();
    let c = mesh.centroid();
    let z = c.z.max(lo.z + radius).min(lo.z + 0.9 * (hi.z - lo.z));
    let centre = Point3::new(c.x, c.y, z);
    // (facing, width, points): facing = −n₁·n₂ of the outward normals at the two hits.
    let mut lines: Vec<(f64, f64, [Point3<f64>; 2])> = Vec::new();
    for k in 0..8 {
        let a = k as f64 * std::f64::consts::PI / 8.0;
        let d = Vector3::new(a.cos(), a.sin(), 0.0);
        let hit = |dir: Vector3<f64>| {
            let o = centre - dir * reach;
            let ray = Ray::new(PVector::new(o.x, o.y, o.z), PVector::new(dir.x, dir.y, dir.z));
            tm.cast_local_ray_and_get_normal(&ray, 2.0 * reach, false)
                .map(|h| {
                    let n = Vector3::new(h.normal.x, h.normal.y, h.normal.z);
                    (o + dir * h.time_of_impact, n)
                })
        };
        if let (Some((p, n)), Some((q, m))) = (hit(d), hit(-d)) {
            let width = (q - p).norm();
            let facing = -n.dot(&m) / (n.norm() * m.norm()).max(1e-300);
            if width > 0.0 && facing.is_finite() {
                lines.push((facing, width, [p, q]));
            }
        }
    }
    let good = 25f64.to_radians().cos();
    lines
        .iter()
        .filter(|l| l.0 >= good)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .or_else(|| lines.iter().max_by(|a, b| a.0.total_cmp(&b.0)))
        .map(|l| l.2)
}

/// Snaps the finger points (in `mesh`'s frame, set down by `pose` onto `posed`) to surface
/// nodes: a point must lie within half the local element size of the surface.
fn snap_fingers(
    posed: &TetMesh3d,
    pose: &Isometry3<f64>,
    at: &[Point3<f64>; 2],
) -> Result<[FingerSnap; 2], PickupError> {
    let mut out = [FingerSnap {
        node: 0,
        point: Point3::origin(),
        surface_distance: 0.0,
        node_distance: 0.0,
    }; 2];
    for (index, p) in at.iter().enumerate() {
        let q = pose * p;
        let (node, node_distance, surface_distance, size) = snap_to_surface(posed, &q);
        let limit = 0.5 * size;
        if surface_distance.is_nan() || surface_distance > limit {
            return Err(PickupError::NotOnSurface {
                index,
                x: p.x,
                y: p.y,
                z: p.z,
                distance: surface_distance,
                nearest: node,
                limit,
            });
        }
        out[index] = FingerSnap {
            node,
            point: q,
            surface_distance,
            node_distance,
        };
    }
    if out[0].node == out[1].node {
        return Err(PickupError::CoincidentFingers { node: out[0].node });
    }
    Ok(out)
}

/// Step 2: the object settles on the table under its weight. Returns the resting state and
/// its displacement field.
fn settle(
    driver: &mut Driver<'_>,
    posed: &TetMesh3d,
    table: &TableTriangle,
    support: &[usize],
    rest_bodies: Bodies,
) -> Result<(ContactSolution, Vec<f64>), PickupError> {
    let weight = driver.model.weight();
    let mut zero = driver.model.initial_state(rest_bodies);
    zero.gamma = 0.0;
    // The weight carried by the table triangle's corners (in proportion to the barycentric
    // coordinates of the centre of mass's projection), a start for Newton when from zero
    // forces every table pair is on the free branch and nothing resists the rigid motions.
    let carried = |scale: f64| -> ContactSolution {
        let corners = table.nodes;
        let p: Vec<Point3<f64>> = corners.iter().map(|&k| posed.vertices()[k]).collect();
        let com = posed.centroid();
        let area = |a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>| {
            (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y)
        };
        let whole = area(&p[0], &p[1], &p[2]);
        let mut lambda = [
            area(&com, &p[1], &p[2]) / whole,
            area(&p[0], &com, &p[2]) / whole,
            area(&p[0], &p[1], &com) / whole,
        ];
        if lambda.iter().any(|l| !l.is_finite() || *l < 0.0) {
            lambda = [1.0 / 3.0; 3];
        }
        let mut s = zero.clone();
        s.gamma = scale;
        s.pairs = corners
            .iter()
            .zip(lambda)
            .map(|(&node, l)| Pair {
                node,
                body: Body::Table,
                status: Status::Stick,
                force: Vector3::new(0.0, 0.0, scale * weight * l),
                relative: posed.vertices()[node].coords,
                gap: 0.0,
            })
            .collect();
        s
    };
    // The weight carried by every node on the resting facet, in proportion to its share of
    // the facet's area (a third of each facet triangle's), all sticking: the start for a base
    // with many contacts (a flat base, a ring, feet), close to the bonded solution.
    let spread = |scale: f64| -> ContactSolution {
        let v = posed.vertices();
        let on: std::collections::HashSet<usize> = support.iter().copied().collect();
        let mut share: std::collections::HashMap<usize, f64> = std::collections::HashMap::new();
        for t in posed.surface_triangles() {
            if t.iter().all(|k| on.contains(k)) {
                let a = 0.5 * (v[t[1]] - v[t[0]]).cross(&(v[t[2]] - v[t[0]])).norm();
                for &k in t {
                    *share.entry(k).or_default() += a / 3.0;
                }
            }
        }
        let total: f64 = share.values().sum();
        let mut s = zero.clone();
        s.gamma = scale;
        s.pairs = support
            .iter()
            .map(|&node| {
                let w = if total > 0.0 {
                    share.get(&node).copied().unwrap_or(0.0) / total
                } else {
                    1.0 / support.len() as f64
                };
                Pair {
                    node,
                    body: Body::Table,
                    status: Status::Stick,
                    force: Vector3::new(0.0, 0.0, scale * weight * w),
                    relative: v[node].coords,
                    gap: 0.0,
                }
            })
            .collect();
        s
    };
    // The weight at once (from zero forces; from the corners carrying it when that start
    // leaves the object unheld; from the whole facet carrying it when that does not settle);
    // if Newton cannot settle the table contacts that way (nodes exactly at the kink
    // g = f_N = 0), the weight applied gradually in 4, 16, 64 steps, from the facet.
    let unsettled = |s: &Result<(ContactSolution, Vec<f64>), PickupError>| {
        matches!(
            s,
            Err(PickupError::Contact(
                Contact3dError::NotHeld { .. } | Contact3dError::NoConvergence { .. }
            ))
        )
    };
    let many = support.len() > 3;
    let mut settled = if many {
        driver.solve_with(&zero, rest_bodies, 1.0, Start::Frozen(&spread(1.0)))
    } else {
        driver.solve_from(&zero, rest_bodies, 1.0, None)
    };
    if many && unsettled(&settled) {
        settled = driver.solve_from(&zero, rest_bodies, 1.0, None);
    }
    if unsettled(&settled) {
        settled = driver.solve_from(&zero, rest_bodies, 1.0, Some(&carried(1.0)));
    }
    for n in [4, 16, 64] {
        if !matches!(
            settled,
            Err(PickupError::Contact(Contact3dError::NoConvergence { .. }))
        ) {
            break;
        }
        let mut s = (zero.clone(), Vec::new());
        let first = if support.len() > 3 {
            spread(1.0 / n as f64)
        } else {
            carried(1.0 / n as f64)
        };
        settled = (1..=n)
            .try_for_each(|k| {
                let start = match k {
                    1 if many => Start::Frozen(&first),
                    1 => Start::Guess(&first),
                    _ => Start::Previous,
                };
                s = driver.solve_with(&s.0, rest_bodies, k as f64 / n as f64, start)?;
                Ok::<(), PickupError>(())
            })
            .map(|()| s);
    }
    let (rest, rest_u) = settled?;
    driver.check(&zero, &rest, &rest_u, 0, Phase::Rest)?;
    Ok((rest, rest_u))
}

/// The events of settling: contacts beyond the table triangle's corners, and sliding at rest
/// (shown as a slip status).
fn rest_events(
    model: &ContactSolid,
    rest_bodies: Bodies,
    rest: &ContactSolution,
    corners: &[usize; 3],
) -> Vec<Event> {
    let mut events: Vec<Event> = changes(&model.initial_state(rest_bodies), rest)
        .into_iter()
        .filter(|(node, _, kind)| !(*kind == PickupEventKind::NewContact && corners.contains(node)))
        .map(|(node, body, kind)| Event {
            depth: 0.0,
            lift: 0.0,
            node,
            body,
            kind,
            phase: Phase::Rest,
        })
        .collect();
    for p in rest.active() {
        if p.status == Status::Slip {
            events.push(Event {
                depth: 0.0,
                lift: 0.0,
                node: p.node,
                body: p.body,
                kind: PickupEventKind::StickToSlip,
                phase: Phase::Rest,
            });
        }
    }
    events
}

/// The finger (0 or 1) all of whose contacts slide, if one does.
/// Why the liftable weight stayed zero when a fingertip touches the object at one or two
/// nodes only (empty otherwise): such point-like contacts do not resist the object turning
/// about the line through them.
fn point_contact_note(s: &ContactSolution, w: f64) -> String {
    if w > 0.0 {
        return String::new();
    }
    let counts = [Body::Finger1, Body::Finger2].map(|b| s.active().filter(|p| p.body == b).count());
    if counts.iter().all(|&n| n > 2) {
        return String::new();
    }
    format!(
        " (the fingertips touch {} and {} nodes: point-like contacts give no resistance to turning about the line through them; larger tips or a finer mesh give contact patches)",
        counts[0], counts[1]
    )
}

fn slipped_out(s: &ContactSolution) -> Option<usize> {
    (0..2).find(|&i| {
        let body = if i == 0 { Body::Finger1 } else { Body::Finger2 };
        let mut on = s.active().filter(|p| p.body == body).peekable();
        on.peek().is_some() && on.all(|p| p.status == Status::Slip)
    })
}

/// One step of the march from `state` at `t0` toward `target`, its state checked; `Ok(None)`
/// when the run ends there (the reason is in the report: the contacts no longer hold the
/// object, or the state could not be solved).
fn march(
    driver: &mut Driver<'_>,
    report: &mut Pickup,
    state: &ContactSolution,
    (t0, target): (f64, f64),
    what: &str,
    at: &dyn Fn(f64) -> Bodies,
) -> Result<Option<Advance>, PickupError> {
    let phase = report.phase;
    let index = report.states.len();
    let step = driver
        .advance(state, t0, target, at)
        .and_then(|(from, s, su, t, ev)| {
            driver.check(&from, &s, &su, index, phase)?;
            Ok((from, s, su, t, ev))
        });
    match step {
        Ok(x) => Ok(Some(x)),
        Err(PickupError::Contact(Contact3dError::NotHeld { pairs })) => {
            report.reason = not_held(pairs, what, target);
            Ok(None)
        }
        Err(PickupError::Cancelled) => Err(PickupError::Cancelled),
        Err(e) => {
            report.reason = format!(
                "the {what} state at {target:.4e} m could not be solved, even on steps halved six times: {e}"
            );
            report.unsolved = true;
            Ok(None)
        }
    }
}

/// Steps 3–4: squeeze from `state` until the object is liftable. Returns the state, field and
/// depth the lift starts from, or `None` when the run ends in the squeeze (reason in the
/// report).
fn squeeze(
    driver: &mut Driver<'_>,
    report: &mut Pickup,
    mut state: ContactSolution,
    mut u: Vec<f64>,
    squeeze_at: &dyn Fn(f64) -> Bodies,
) -> Result<Option<(ContactSolution, Vec<f64>, f64)>, PickupError> {
    let params = driver.params;
    let weight = report.weight;
    let h_w = params.weight_step.unwrap_or(weight / 50.0);
    let needed = params.lift_factor * weight;
    let mut rho = 0.0;
    let mut w = 0.0;
    loop {
        if w >= needed {
            return Ok(Some((state, u, rho)));
        }
        if rho >= params.max_depth - 1e-12 * params.max_depth {
            report.reason = format!(
                "squeeze limit reached: at depth {:.4e} m the liftable weight is {:.4e} N, less than the {:.4e} N needed{}",
                rho,
                w,
                needed,
                point_contact_note(&state, w)
            );
            return Ok(None);
        }
        let target = (rho + params.step).min(params.max_depth);
        let Some((_, s, su, t, ev)) =
            march(driver, report, &state, (rho, target), "squeeze depth", squeeze_at)?
        else {
            return Ok(None);
        };
        for (node, body, kind) in ev {
            report.events.push(Event {
                depth: t,
                lift: 0.0,
                node,
                body,
                kind,
                phase: Phase::Squeeze,
            });
        }
        state = s;
        u = su;
        rho = t;
        w = liftable_weight(
            &driver.model,
            &state,
            &u,
            w,
            h_w,
            params.slide_fraction,
            1.05 * needed,
        );
        report.liftable_weight.push(Liftable { depth: rho, w });
        report.states.push(RecordedState {
            phase: Phase::Squeeze,
            depth: rho,
            lift: 0.0,
            contacts: state.clone(),
            displacement: params.record_fields.then(|| u.clone()),
        });
        if let Some(p) = driver.progress {
            p.done
                .store((rho / params.step) as usize, std::sync::atomic::Ordering::Relaxed);
        }
        if let Some(i) = slipped_out(&state) {
            report.reason = format!(
                "every contact of finger {} slides at squeeze depth {:.4e} m: the finger slips on the object",
                i + 1,
                rho
            );
            return Ok(None);
        }
    }
}

/// Step 5: lift the fingers from `state` at squeeze depth `rho`. Returns the last state and
/// its field (the reason in the report when the lift ended early).
fn lift(
    driver: &mut Driver<'_>,
    report: &mut Pickup,
    mut state: ContactSolution,
    mut u: Vec<f64>,
    rho: f64,
    lift_at: &dyn Fn(f64) -> Bodies,
) -> Result<(ContactSolution, Vec<f64>), PickupError> {
    let params = driver.params;
    let mut l = 0.0;
    while l < params.lift - 1e-12 * params.lift.max(1e-300) {
        let target = (l + params.step).min(params.lift);
        let Some((_, s, su, t, ev)) = march(driver, report, &state, (l, target), "lift height", lift_at)?
        else {
            break;
        };
        for (node, body, kind) in ev {
            report.events.push(Event {
                depth: rho,
                lift: t,
                node,
                body,
                kind,
                phase: Phase::Lift,
            });
        }
        state = s;
        u = su;
        l = t;
        report.states.push(RecordedState {
            phase: Phase::Lift,
            depth: rho,
            lift: l,
            contacts: state.clone(),
            displacement: params.record_fields.then(|| u.clone()),
        });
        if let Some(p) = driver.progress {
            p.done.store(
                ((params.max_depth + l) / params.step) as usize,
                std::sync::atomic::Ordering::Relaxed,
            );
        }
        if let Some(i) = slipped_out(&state) {
            report.reason = format!(
                "every contact of finger {} slides at lift height {:.4e} m: the object slips out of the grasp",
                i + 1,
                l
            );
            break;
        }
    }
    Ok((state, u))
}

/// The pose in which [`pickup`] puts `mesh` on the table: its table triangle (on surface
/// triangle `triangle` when given, else on the resting facet of
/// [`crate::mesh::placement`]) and the rigid transform from `mesh`'s frame that sets it down
/// (what [`Pickup::table_triangle`] and [`Pickup::pose`] report after a run). The workbench
/// draws the object in this pose before running.
pub fn resting_pose(
    mesh: &TetMesh3d,
    triangle: Option<usize>,
) -> Result<(TableTriangle, Isometry3<f64>), PickupError> {
    posed_on(mesh, triangle).map(|(tri, _, pose)| (tri, pose))
}

/// The table triangle, the mesh set down on the table and the transform from `mesh`'s frame:
/// on surface triangle `triangle` (turned so that it lies on z = 0), or by default on the
/// resting facet (an object already resting on a horizontal facet at its lowest z is not
/// moved) with three support nodes under the centre of mass.
fn posed_on(
    mesh: &TetMesh3d,
    triangle: Option<usize>,
) -> Result<(TableTriangle, TetMesh3d, Isometry3<f64>), PickupError> {
    let count = mesh.surface_triangles().len();
    match triangle {
        Some(i) if i >= count => Err(PickupError::NoSuchTriangle { index: i, count }),
        Some(i) => {
            let (posed, pose) =
                level_on(mesh, i).map_err(|why| PickupError::CannotRestOn { triangle: i, why })?;
            let table = TableTriangle {
                nodes: mesh.surface_triangles()[i],
                surface_triangle: Some(i),
            };
            Ok((table, posed, pose))
        }
        None => {
            let com = mesh.centroid();
            let facet = resting_facet(mesh.vertices(), mesh.surface_nodes(), &com)?;
            let (pose, moved) = facet.rest_motion(&com);
            let posed = if moved {
                mesh.transformed(&pose)
            } else {
                mesh.clone()
            };
            let facet = facet.moved_by(&pose);
            let table = table_triangle(
                posed.vertices(),
                posed.surface_triangles(),
                &facet.support,
                &posed.centroid(),
            )?;
            Ok((table, posed, pose))
        }
    }
}
