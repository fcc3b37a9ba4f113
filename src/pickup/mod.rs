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
//! Every state is computed by [`contact::ContactModel`] from one factorization of K and the
//! compliance of the candidate contact nodes, and can be verified against its conditions.

pub mod closure;
pub mod contact;

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::fem::{ElasticMaterial, SolidMaterial};
use crate::mesh::{TetMesh3d, TetMeshError};
use crate::task::Progress;
pub use closure::{ClosureError, ForceClosure, PointContact, force_closure};
pub use contact::{Bodies, Body, ContactError, ContactModel, ContactState, Pair, Status, Violation};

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
        "finger point {index} ({x}, {y}, {z}) is {distance:.3e} m from the nearest surface node {nearest}; place fingers on the surface (within {limit:.3e} m)"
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
    /// No surface triangle can carry the object with its centre of mass above it.
    #[error("no resting triangle under the centre of mass: {0}")]
    NoRestingTriangle(String),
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
    Contact(#[from] ContactError),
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

/// The four events of §5.2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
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
    pub kind: EventKind,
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
    pub contacts: ContactState,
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
    pub force_closure: ForceClosure,
    /// m g (N).
    pub weight: f64,
    /// The object as it rests on the table (before deformation): the mesh turned so its
    /// resting triangle lies on z = 0, and the transform from the file's frame.
    pub mesh: TetMesh3d,
    pub pose: Isometry3<f64>,
    /// The resting triangle (surface index) and the finger nodes p_i, p_j.
    pub resting_triangle: usize,
    pub finger_nodes: [usize; 2],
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
    /// Every accepted state (rest first).
    pub states: Vec<RecordedState>,
}

impl Pickup {
    /// The last state.
    pub fn final_state(&self) -> &RecordedState {
        self.states.last().expect("a pick-up records its resting state")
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
fn level_on(mesh: &TetMesh3d, tri: usize) -> Result<(TetMesh3d, Isometry3<f64>), String> {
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
        return Err(format!(
            "surface triangle {tri} is not on the convex hull: node {k} would be {:.3e} m below the table",
            -placed[k].z
        ));
    }
    let posed = TetMesh3d::new(placed, mesh.tets().to_vec()).map_err(|e| e.to_string())?;
    let c = posed.centroid();
    let [a, b, cc] = t.map(|k| posed.vertices()[k]);
    let side = |p: Point3<f64>, q: Point3<f64>| (q.x - p.x) * (c.y - p.y) - (q.y - p.y) * (c.x - p.x);
    let area = ((b.x - a.x) * (cc.y - a.y) - (cc.x - a.x) * (b.y - a.y)).abs();
    let eps = 1e-9 * area;
    let (s1, s2, s3) = (side(a, b), side(b, cc), side(cc, a));
    let inside = (s1 >= -eps && s2 >= -eps && s3 >= -eps) || (s1 <= eps && s2 <= eps && s3 <= eps);
    if !inside {
        return Err(format!(
            "the vertical projection of the centre of mass ({:.4}, {:.4}) lies outside surface triangle {tri}: the object would tip over",
            c.x, c.y
        ));
    }
    Ok((posed, iso))
}

/// The default resting triangle: the lowest surface triangle whose vertical projection
/// contains that of the centre of mass, when the object can rest on it (it is a facet of the
/// convex hull with the centre of mass above it). Curved meshes often have no such triangle
/// exactly below the centre of mass (a node a few µm lower beside it); then the object rests
/// on the hull facet that faces most downward among those with the centre of mass above them.
fn default_resting_triangle(mesh: &TetMesh3d) -> Result<usize, PickupError> {
    let c = mesh.centroid();
    let v = mesh.vertices();
    let tris = mesh.surface_triangles();
    let mut best: Option<(f64, usize)> = None;
    for (i, t) in tris.iter().enumerate() {
        let [a, b, d] = t.map(|k| v[k]);
        let det = (b.x - a.x) * (d.y - a.y) - (d.x - a.x) * (b.y - a.y);
        if det.abs() < 1e-300 {
            continue;
        }
        let l1 = ((b.x - c.x) * (d.y - c.y) - (d.x - c.x) * (b.y - c.y)) / det;
        let l2 = ((d.x - c.x) * (a.y - c.y) - (a.x - c.x) * (d.y - c.y)) / det;
        let l3 = 1.0 - l1 - l2;
        if l1 >= -1e-12 && l2 >= -1e-12 && l3 >= -1e-12 {
            let z = l1 * a.z + l2 * b.z + l3 * d.z;
            if best.is_none_or(|(bz, _)| z < bz) {
                best = Some((z, i));
            }
        }
    }
    if let Some((_, i)) = best
        && can_rest_on(mesh, i)
    {
        return Ok(i);
    }
    // The hull facets with the centre of mass above them, the most downward-facing first.
    let mut order: Vec<(f64, usize)> = tris
        .iter()
        .enumerate()
        .filter_map(|(i, t)| {
            let n = (v[t[1]] - v[t[0]]).cross(&(v[t[2]] - v[t[0]]));
            let len = n.norm();
            (len > 0.0).then(|| (-n.z / len, i))
        })
        .collect();
    order.sort_by(|x, y| y.0.total_cmp(&x.0));
    order
        .into_iter()
        .map(|(_, i)| i)
        .find(|&i| can_rest_on(mesh, i))
        .ok_or_else(|| {
            PickupError::NoRestingTriangle(
                "no surface triangle is a facet of the convex hull with the centre of mass above it".into(),
            )
        })
}

/// Whether the object can rest on surface triangle `tri`: every node on the inner side of its
/// plane (to a relative 1e-9 of the object's size) and the centre of mass projecting inside it.
fn can_rest_on(mesh: &TetMesh3d, tri: usize) -> bool {
    let v = mesh.vertices();
    let t = mesh.surface_triangles()[tri];
    let [a, b, d] = t.map(|k| v[k]);
    let n = (b - a).cross(&(d - a));
    let area2 = n.norm();
    if area2.is_nan() || area2 <= 0.0 {
        return false;
    }
    let n = n / area2;
    let (lo, hi) = mesh.bounding_box();
    let tol = 1e-9 * (hi - lo).norm();
    if v.iter().any(|p| (p - a).dot(&n) > tol) {
        return false;
    }
    // The centre of mass projected on the plane, in barycentric coordinates.
    let c = mesh.centroid();
    let q = c - n * (c - a).dot(&n);
    let inside = |p: Point3<f64>, r: Point3<f64>| (r - p).cross(&(q - p)).dot(&n) >= -1e-12 * area2;
    inside(a, b) && inside(b, d) && inside(d, a)
}

/// The failure reason when the contacts cannot hold the object in place.
fn not_held(pairs: usize, what: &str, at: f64) -> String {
    format!(
        "at {what} {at:.4e} m the {pairs} contacts no longer hold the object in place: it can turn freely (two point-like finger contacts give no resistance to turning about the line through them)"
    )
}

/// Pair statuses as a map for comparing states.
fn statuses(s: &ContactState) -> Vec<((usize, Body), Status)> {
    let mut v: Vec<((usize, Body), Status)> = s.pairs.iter().map(|p| ((p.node, p.body), p.status)).collect();
    v.sort_by_key(|a| a.0);
    v
}

/// The events between two states (by pair status).
fn changes(before: &ContactState, after: &ContactState) -> Vec<(usize, Body, EventKind)> {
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
            (Status::Free, Status::Stick | Status::Slip) => Some(EventKind::NewContact),
            (Status::Stick | Status::Slip, Status::Free) => Some(EventKind::Break),
            (Status::Stick, Status::Slip) => Some(EventKind::StickToSlip),
            (Status::Slip, Status::Stick) => Some(EventKind::SlipToStick),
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
    ContactState,
    ContactState,
    Vec<f64>,
    f64,
    Vec<(usize, Body, EventKind)>,
);

/// The stepping machinery shared by the squeeze and the lift.
struct Driver<'a> {
    model: ContactModel,
    mesh: &'a TetMesh3d,
    params: &'a PickupParams,
    band: f64,
    gap_tol: f64,
    progress: Option<&'a Progress>,
    /// The last two accepted states of the march with their parameters (for the predictor).
    trail: Option<[(f64, ContactState); 2]>,
}

/// The state `a + w (b − a)`: forces matched by (node, body) (a pair missing on one side has
/// zero force there) and rigid coefficients blended; `a`'s bodies and statuses.
fn blend(a: &ContactState, b: &ContactState, w: f64) -> ContactState {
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
    fn predict(&self, prev: &ContactState, t0: f64, t1: f64) -> Option<ContactState> {
        let [(ta, a), (tb, b)] = self.trail.as_ref()?;
        if *tb != t0 || b != prev || a.gamma != b.gamma || tb == ta {
            return None;
        }
        Some(blend(a, b, (t1 - ta) / (tb - ta)))
    }

    /// Records the accepted step from `from` at `t0` to `to` at `t1`.
    fn accepted(&mut self, from: &ContactState, t0: f64, to: &ContactState, t1: f64) {
        self.trail = Some([(t0, from.clone()), (t1, to.clone())]);
    }

    /// Solves one step from `prev` to `bodies`, Newton started from `guess` (else `prev`),
    /// adding candidates for untracked penetrations.
    fn solve_from(
        &mut self,
        prev: &ContactState,
        bodies: Bodies,
        gamma: f64,
        guess: Option<&ContactState>,
    ) -> Result<(ContactState, Vec<f64>), PickupError> {
        let mut band = self.band;
        for _ in 0..6 {
            let s = self.model.solve_from(prev, bodies, gamma, band, guess)?;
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
        let s = self.model.solve_from(prev, bodies, gamma, band, guess)?;
        let u = self.model.field(&s)?;
        Ok((s, u))
    }

    fn check(
        &self,
        prev: &ContactState,
        s: &ContactState,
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
        prev: &ContactState,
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
        prev: &ContactState,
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
                Err(PickupError::Contact(ContactError::NoConvergence { .. })) if halvings < 6 => {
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
                Err(PickupError::Contact(ContactError::NoConvergence { .. })) => break,
                Err(e) => return Err(e),
            };
            if changes(&base, &sm).is_empty() {
                // No event yet: go on from the state at mid.
                lo = mid;
                base = sm;
                let (sh, uh) = match self.solve_from(&base, at(hi), prev.gamma, Some(&hit)) {
                    Ok(x) => x,
                    Err(PickupError::Contact(ContactError::NoConvergence { .. })) => {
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
    model: &ContactModel,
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
    model: &ContactModel,
    state: &ContactState,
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

/// Runs Algorithm 2 on `mesh` (in its file's frame) with `material` and `params`.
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
        .map_err(ContactError::from)?;
    // The resting pose.
    let (tri, posed, pose) = posed_on(mesh, params.resting_triangle)?;
    let v = posed.vertices();
    let (lo, hi) = posed.bounding_box();
    let diag = (hi - lo).norm();
    // Finger nodes.
    let limit = 0.02 * diag;
    let mut finger_nodes = [0usize; 2];
    for (index, p) in params.at.iter().enumerate() {
        let q = pose * p;
        let (nearest, distance) = posed
            .surface_nodes()
            .iter()
            .map(|&k| (k, (v[k] - q).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f64::INFINITY));
        if distance > limit {
            return Err(PickupError::NotOnSurface {
                index,
                x: p.x,
                y: p.y,
                z: p.z,
                distance,
                nearest,
                limit,
            });
        }
        finger_nodes[index] = nearest;
    }
    if finger_nodes[0] == finger_nodes[1] {
        return Err(PickupError::CoincidentFingers {
            node: finger_nodes[0],
        });
    }
    // Candidates: the nodes near the table and near the finger points.
    let height = hi.z - lo.z;
    let reach = (0.6 * params.radius).max(4.0 * params.step).min(0.5 * diag);
    let candidates: Vec<usize> = posed
        .surface_nodes()
        .iter()
        .copied()
        .filter(|&k| v[k].z <= 0.05 * height || finger_nodes.iter().any(|&f| (v[k] - v[f]).norm() <= reach))
        .collect();
    let model = ContactModel::new(&posed, material, params.mu_finger, params.mu_table, &candidates)?;
    let weight = model.weight();
    let mut driver = Driver {
        model,
        mesh: &posed,
        params,
        band: 0.05 * height,
        gap_tol: 1e-9 * diag,
        progress,
        trail: None,
    };
    let _ = driver.mesh;
    // Step 2: the resting configuration.
    let rest_bodies = Bodies {
        table: true,
        fingers: [None, None],
        radius: params.radius,
    };
    let mut zero = driver.model.initial_state(rest_bodies);
    zero.gamma = 0.0;
    // The weight carried by the resting triangle's corners (in proportion to the barycentric
    // coordinates of the centre of mass's projection), a start for Newton when from zero
    // forces every table pair is on the free branch and nothing resists the rigid motions.
    let carried = |scale: f64| -> ContactState {
        let corners = posed.surface_triangles()[tri];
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
    // The weight at once (from zero forces; from the corners carrying it when that start
    // leaves the object unheld); if Newton cannot settle the table contacts that way (nodes
    // exactly at the kink g = f_N = 0), the weight applied gradually in 4, 16, 64 steps.
    let mut settled = driver.solve_from(&zero, rest_bodies, 1.0, None);
    if matches!(settled, Err(PickupError::Contact(ContactError::NotHeld { .. }))) {
        settled = driver.solve_from(&zero, rest_bodies, 1.0, Some(&carried(1.0)));
    }
    for n in [4, 16, 64] {
        if !matches!(
            settled,
            Err(PickupError::Contact(ContactError::NoConvergence { .. }))
        ) {
            break;
        }
        let mut s = (zero.clone(), Vec::new());
        let first = carried(1.0 / n as f64);
        settled = (1..=n)
            .try_for_each(|k| {
                let guess = (k == 1).then_some(&first);
                s = driver.solve_from(&s.0, rest_bodies, k as f64 / n as f64, guess)?;
                Ok::<(), PickupError>(())
            })
            .map(|()| s);
    }
    let (rest, rest_u) = settled?;
    driver.check(&zero, &rest, &rest_u, 0, Phase::Rest)?;
    let triangle_nodes = posed.surface_triangles()[tri];
    let mut events: Vec<Event> = changes(&driver.model.initial_state(rest_bodies), &rest)
        .into_iter()
        .filter(|(node, _, kind)| !(*kind == EventKind::NewContact && triangle_nodes.contains(node)))
        .map(|(node, body, kind)| Event {
            depth: 0.0,
            lift: 0.0,
            node,
            body,
            kind,
            phase: Phase::Rest,
        })
        .collect();
    // Sliding at rest shows as a slip status.
    for p in rest.active() {
        if p.status == Status::Slip {
            events.push(Event {
                depth: 0.0,
                lift: 0.0,
                node: p.node,
                body: p.body,
                kind: EventKind::StickToSlip,
                phase: Phase::Rest,
            });
        }
    }
    let rest_max_displacement = rest_u
        .chunks_exact(3)
        .map(|c| (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt())
        .fold(0.0, f64::max);
    let rest_table_contacts = rest.active().filter(|p| p.body == Body::Table).count();
    // Fingertips touching the resting object at p_i, p_j.
    let x_rest: Vec<Point3<f64>> = crate::gravity::moved_vertices(v, &rest_u, 1.0);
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
        (x_rest[triangle_nodes[0]].coords
            + x_rest[triangle_nodes[1]].coords
            + x_rest[triangle_nodes[2]].coords)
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
    let mut states = vec![RecordedState {
        phase: Phase::Rest,
        depth: 0.0,
        lift: 0.0,
        contacts: rest.clone(),
        displacement: params.record_fields.then(|| rest_u.clone()),
    }];
    let mut report = Pickup {
        success: false,
        reason: String::new(),
        force_closure: fc.clone(),
        weight,
        mesh: posed.clone(),
        pose,
        resting_triangle: tri,
        finger_nodes,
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
    if !fc.closure {
        report.reason = format!("no force closure: {}", fc.reason);
        report.states = states;
        return Ok(report);
    }
    let h_w = params.weight_step.unwrap_or(weight / 50.0);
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
    let mut u = rest_u;
    state.bodies = squeeze_at(0.0);
    let mut rho = 0.0;
    let mut w = 0.0;
    let slipped_out = |s: &ContactState| -> Option<usize> {
        (0..2).find(|&i| {
            let body = if i == 0 { Body::Finger1 } else { Body::Finger2 };
            let mut on = s.active().filter(|p| p.body == body).peekable();
            on.peek().is_some() && on.all(|p| p.status == Status::Slip)
        })
    };
    let needed = params.lift_factor * weight;
    loop {
        if w >= needed {
            break;
        }
        if rho >= params.max_depth - 1e-12 * params.max_depth {
            report.reason = format!(
                "squeeze limit reached: at depth {:.4e} m the liftable weight is {:.4e} N, less than the {:.4e} N needed",
                rho, w, needed
            );
            break;
        }
        let target = (rho + step).min(params.max_depth);
        let (from, s, su, t, ev) = match driver.advance(&state, rho, target, &squeeze_at) {
            Err(PickupError::Contact(ContactError::NotHeld { pairs })) => {
                report.reason = not_held(pairs, "squeeze depth", target);
                break;
            }
            x => x?,
        };
        driver.check(&from, &s, &su, states.len(), Phase::Squeeze)?;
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
        states.push(RecordedState {
            phase: Phase::Squeeze,
            depth: rho,
            lift: 0.0,
            contacts: state.clone(),
            displacement: params.record_fields.then(|| u.clone()),
        });
        if let Some(p) = progress {
            p.done
                .store((rho / step) as usize, std::sync::atomic::Ordering::Relaxed);
        }
        if let Some(i) = slipped_out(&state) {
            report.reason = format!(
                "every contact of finger {} slides at squeeze depth {:.4e} m: the finger slips on the object",
                i + 1,
                rho
            );
            break;
        }
    }
    if !report.reason.is_empty() {
        report.lifted_height = 0.0;
        report.states = states;
        return Ok(report);
    }
    // Step 5: lift.
    report.lift_depth = Some(rho);
    let lift_at = move |l: f64| {
        let mut b = squeeze_at(rho);
        for c in b.fingers.iter_mut().flatten() {
            c.z += l;
        }
        b
    };
    let mut l = 0.0;
    let mut free_at: Option<f64> = None;
    while l < params.lift - 1e-12 * params.lift.max(1e-300) {
        let target = (l + step).min(params.lift);
        let (from, s, su, t, ev) = match driver.advance(&state, l, target, &lift_at) {
            Err(PickupError::Contact(ContactError::NotHeld { pairs })) => {
                report.reason = not_held(pairs, "lift height", target);
                break;
            }
            x => x?,
        };
        driver.check(&from, &s, &su, states.len(), Phase::Lift)?;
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
        states.push(RecordedState {
            phase: Phase::Lift,
            depth: rho,
            lift: l,
            contacts: state.clone(),
            displacement: params.record_fields.then(|| u.clone()),
        });
        if let Some(p) = progress {
            p.done.store(
                ((params.max_depth + l) / step) as usize,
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
        if free_at.is_none() && !state.active().any(|p| p.body == Body::Table) {
            free_at = Some(l);
        }
    }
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
    report.states = states;
    Ok(report)
}

/// The pose in which [`pickup`] puts `mesh` on the table: the resting triangle (`triangle`, or
/// the default one) and the rigid transform from the mesh file's frame that lays it on z = 0
/// (what [`Pickup::resting_triangle`] and [`Pickup::pose`] report after a run). The workbench
/// draws the object in this pose before running.
pub fn resting_pose(
    mesh: &TetMesh3d,
    triangle: Option<usize>,
) -> Result<(usize, Isometry3<f64>), PickupError> {
    posed_on(mesh, triangle).map(|(tri, _, pose)| (tri, pose))
}

/// The resting triangle (`triangle`, or the default under the centre of mass), the mesh
/// turned so that it lies on z = 0, and the transform from the file's frame.
fn posed_on(
    mesh: &TetMesh3d,
    triangle: Option<usize>,
) -> Result<(usize, TetMesh3d, Isometry3<f64>), PickupError> {
    let count = mesh.surface_triangles().len();
    let tri = match triangle {
        Some(i) if i >= count => return Err(PickupError::NoSuchTriangle { index: i, count }),
        Some(i) => i,
        None => default_resting_triangle(mesh)?,
    };
    let (posed, pose) = level_on(mesh, tri).map_err(PickupError::NoRestingTriangle)?;
    Ok((tri, posed, pose))
}
