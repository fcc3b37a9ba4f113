//! What a pick-up reports: the whole run ([`Pickup`]), its recorded states, events, liftable
//! weights and where the fingers snapped.

use nalgebra::{Isometry3, Point3, Vector3};

use super::closure::ForceClosure;
use super::contact3d::{Body, ContactSolution};
use crate::mesh::TetMesh3d;
use crate::mesh::placement::TableTriangle;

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
