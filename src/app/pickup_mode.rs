//! The pick-up mode (thesis Chapter 6, Algorithm 2): the solid on the bench rests on the table
//! in the pose [`crate::pickup::resting_pose`] gives; the two picked surface points are where
//! two spherical fingertips of radius R first touch it. *Run* computes the pick-up
//! ([`crate::pickup::pickup`]: force closure, the resting state under gravity, the squeeze with
//! its events and the liftable weight w(ρ), the lift) as a [`BackgroundTask`] with progress and
//! *Cancel*; every recorded state keeps its displacement, so a slider and *Play* step through
//! them and the lift is drawn as it happened (true scale: the object and the fingertips move).
//!
//! The view draws the table, the object in the shown state, the fingertips as translucent
//! spheres, the contact nodes coloured by their state (stick green, slip red), the friction
//! cone of every contact (apex at the node, axis along the normal of the body it touches,
//! half-angle atan μ, opening into the body) and the contact forces as arrows whose shafts lie
//! in the cones when the forces are inside them. The right panel plots w(ρ) against the weight
//! m g and lists the events by phase (rest, squeeze, lift) on a timeline: a click jumps to the
//! state an event belongs to.
//!
//! State lives in [`Workbench::pickup`] and [`crate::scene::Scene::pickup`]; the workbench
//! calls [`apply`], [`step`], [`advance`], [`is_idle`] and [`tasks`] from its own methods, and
//! the panels call [`entry`], [`panel`] and [`side_panel`].

use std::sync::Arc;

use bevy::asset::RenderAssetUsages;
use bevy::mesh::PrimitiveTopology;
use bevy::prelude::*;
use bevy_egui::egui;
use nalgebra::{Isometry3, Point3, Vector3};

use super::solid_view::{PICKS, SolidEdges, SolidGhost, SolidSurface, TablePlane, surface_edge_mesh};
use super::state::{Workbench, WorkbenchCommand};
use super::tasks::{JobError, LatestJob, flatten};
use super::view::{HomeView, OrbitCamera};
use crate::draw::solid_size;
use crate::fem::SolidMaterial;
use crate::mesh::TetMesh3d;
use crate::pickup::{Body, Phase, Pickup, PickupError, PickupEventKind, RecordedState, Status};
use crate::scene::PickupScene;

/// Seconds to play every recorded state once.
pub const PLAY_SECONDS: f64 = 6.0;

/// Requests of the pick-up mode (sent as [`WorkbenchCommand::Pickup`]).
#[derive(Debug, Clone, PartialEq)]
pub enum PickupCommand {
    /// Enter the mode on the solid on the bench (with the scene's pick-up settings or the
    /// defaults); the two picked points are the fingertips' first contacts. Runs at once when
    /// both are placed.
    Start,
    /// New parameters (checked; refused with a message). Take effect at the next *Run*.
    SetParams {
        /// Fingertip radius R (m).
        radius: f64,
        /// Friction at the fingers μ_F and at the table μ_P.
        mu_finger: f64,
        mu_table: f64,
        /// Step of the squeeze depth and of the lift (m).
        step: f64,
        /// Squeeze limit (m).
        max_depth: f64,
        /// Lift height (m).
        lift: f64,
    },
    /// Run the pick-up for the current placement and parameters in the background (a running
    /// one is cancelled and this one runs after it has stopped).
    Run,
    /// Stop the running pick-up (the last finished one stays shown).
    Cancel,
    /// Show recorded state `i` (0 is the resting state).
    SetShown(usize),
    /// Play every recorded state in order (from the start when at the end).
    SetPlaying(bool),
    /// Leave the mode (the solid, its sag and its picks stay on the bench).
    Exit,
}

/// What a run picks up with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunInputs {
    /// The parameters (`shown` is not an input: None).
    pub settings: PickupScene,
    /// The finger points (file frame) and the surface nodes they were picked at.
    pub at: [[f64; 3]; 2],
    pub material: SolidMaterial,
}

/// The events of one recorded state, counted by kind and by body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimelineRow {
    /// Index of the recorded state the events lead to.
    pub state: usize,
    pub phase: Phase,
    /// Squeeze depth ρ and lift height of that state (m).
    pub depth: f64,
    pub lift: f64,
    /// Events by kind: new contact, break, stick → slip, slip → stick.
    pub kinds: [usize; 4],
    /// Events by body: finger 1, finger 2, table.
    pub bodies: [usize; 3],
}

impl TimelineRow {
    /// Number of events.
    pub fn count(&self) -> usize {
        self.kinds.iter().sum()
    }
}

fn kind_index(k: PickupEventKind) -> usize {
    match k {
        PickupEventKind::NewContact => 0,
        PickupEventKind::Break => 1,
        PickupEventKind::StickToSlip => 2,
        PickupEventKind::SlipToStick => 3,
    }
}

fn body_index(b: Body) -> usize {
    match b {
        Body::Finger1 => 0,
        Body::Finger2 => 1,
        Body::Table => 2,
    }
}

/// The events of `p` grouped by the recorded state they belong to (in state order): a rest
/// event to the resting state, a squeeze (lift) event to the first squeeze (lift) state at or
/// beyond its depth (height) — the state solved at the end of the step it was found in.
pub fn timeline(p: &Pickup, step: f64) -> Vec<TimelineRow> {
    let tol = 1e-9 * step;
    let mut rows: std::collections::BTreeMap<usize, TimelineRow> = Default::default();
    for e in &p.events {
        let in_phase = |s: &RecordedState| s.phase == e.phase;
        let found = match e.phase {
            Phase::Rest => Some(0),
            Phase::Squeeze => p
                .states
                .iter()
                .position(|s| in_phase(s) && s.depth >= e.depth - tol),
            Phase::Lift => p
                .states
                .iter()
                .position(|s| in_phase(s) && s.lift >= e.lift - tol),
        };
        // An event beyond the last state of its phase belongs to that last state.
        let Some(i) = found.or_else(|| p.states.iter().rposition(in_phase)) else {
            continue;
        };
        let s = &p.states[i];
        let row = rows.entry(i).or_insert(TimelineRow {
            state: i,
            phase: s.phase,
            depth: s.depth,
            lift: s.lift,
            kinds: [0; 4],
            bodies: [0; 3],
        });
        row.kinds[kind_index(e.kind)] += 1;
        row.bodies[body_index(e.body)] += 1;
    }
    rows.into_values().collect()
}

/// A finished pick-up with what the view and the panels need.
#[derive(Debug, Clone)]
pub struct PickupRun {
    pub inputs: RunInputs,
    /// The core's report, with the displacement of every recorded state.
    pub result: Pickup,
    /// Its events by state.
    pub timeline: Vec<TimelineRow>,
    /// The largest contact force of a node over all states (N): the arrows' scale.
    pub max_force: f64,
    /// Wall time of the pick-up (s).
    pub seconds: f64,
}

impl PickupRun {
    /// The recorded state `i`, clamped to the last.
    pub fn state(&self, i: usize) -> &RecordedState {
        let n = self.result.states.len();
        &self.result.states[i.min(n.saturating_sub(1))]
    }

    /// Fingertip centres in state `i` (at rest, where they first touch).
    pub fn finger_centres(&self, i: usize) -> [Point3<f64>; 2] {
        let f = self.state(i).contacts.bodies.fingers;
        [0, 1].map(|k| f[k].unwrap_or(self.result.finger_start[k]))
    }

    /// w(ρ) at the depth of state `i` (the last value computed at or before it).
    pub fn liftable_at(&self, i: usize) -> f64 {
        let d = self.state(i).depth;
        self.result
            .liftable_weight
            .iter()
            .rev()
            .find(|l| l.depth <= d + 1e-12)
            .map_or(0.0, |l| l.w)
    }
}

/// One pick-up with its timeline (what the background task runs).
pub fn run_pickup(
    mesh: &TetMesh3d,
    inputs: RunInputs,
    progress: Option<&crate::task::Progress>,
) -> Result<PickupRun, PickupError> {
    let start = std::time::Instant::now();
    let at = inputs.at.map(Point3::from);
    let result = crate::pickup::pickup(mesh, &inputs.material, &inputs.settings.params(at), progress)?;
    let seconds = start.elapsed().as_secs_f64();
    let timeline = timeline(&result, inputs.settings.step);
    let max_force = result
        .states
        .iter()
        .flat_map(|s| s.contacts.active().map(|p| p.force.norm()))
        .fold(0.0, f64::max);
    Ok(PickupRun {
        inputs,
        result,
        timeline,
        max_force,
        seconds,
    })
}

/// The pick-up mode's state (its settings live in the scene's [`PickupScene`]).
pub struct PickupMode {
    /// The object in its file's frame (the solid's rest mesh).
    pub mesh: Arc<TetMesh3d>,
    /// The resting pose on the table (file frame → table frame), or why there is none.
    pub pose: Result<Isometry3<f64>, String>,
    /// The rest mesh in the resting pose and its outward surface normals there.
    pub posed: Vec<Point3<f64>>,
    normals: Vec<Vector3<f64>>,
    /// The two surface nodes the fingertips are placed at (the solid's picks).
    pub placement: Option<[usize; 2]>,
    /// The last finished run (for the current placement).
    pub run: Option<PickupRun>,
    pub playing: bool,
    play_pos: f64,
    /// Vertex positions drawn (the shown state, or the posed rest mesh before a run).
    pub points: Vec<Point3<f64>>,
    /// Bumped when the drawn shape changes (a new run, another state, another placement).
    pub revision: u64,
    /// Why the last run ended without a report (an error of the core, or Cancel).
    pub last_error: Option<String>,
    /// A run is due (entering the mode with both points placed).
    due: bool,
    /// The scene's shown state applies to the first run only.
    keep_shown: bool,
    job: LatestJob<RunInputs, Result<PickupRun, PickupError>>,
}

impl std::fmt::Debug for PickupMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PickupMode")
            .field("nodes", &self.mesh.num_vertices())
            .field("placement", &self.placement)
            .field("states", &self.run.as_ref().map(|r| r.result.states.len()))
            .field("job", &self.job)
            .finish()
    }
}

impl PickupMode {
    /// The mode on `mesh` (file frame) with fingertips at `placement`; nothing runs yet.
    pub fn new(mesh: Arc<TetMesh3d>, placement: Option<[usize; 2]>) -> Self {
        let pose = crate::pickup::resting_pose(&mesh, None)
            .map(|(_, pose)| pose)
            .map_err(|e| e.to_string());
        let iso = pose.as_ref().map_or(Isometry3::identity(), |p| *p);
        let posed: Vec<Point3<f64>> = mesh.vertices().iter().map(|p| iso * p).collect();
        let normals = crate::pickup::surface_normals(&mesh, &posed);
        let mesh_for_job = mesh.clone();
        Self {
            points: posed.clone(),
            mesh,
            pose,
            posed,
            normals,
            placement,
            run: None,
            playing: false,
            play_pos: 0.0,
            revision: 0,
            last_error: None,
            due: false,
            keep_shown: false,
            job: LatestJob::new(
                |inputs: &RunInputs| {
                    let s = inputs.settings;
                    format!(
                        "picking up (Algorithm 2): R = {} mm, μ_F = {}, μ_P = {}",
                        1e3 * s.radius,
                        s.mu_finger,
                        s.mu_table
                    )
                },
                {
                    let mesh = mesh_for_job;
                    move |inputs, p| run_pickup(&mesh, inputs, Some(p))
                },
            ),
        }
    }

    /// Runs the pick-up for `inputs` in the background: at once, or after the running one
    /// has stopped (it is cancelled: its result would be stale).
    pub fn request(&mut self, inputs: RunInputs) {
        self.job.request(inputs);
    }

    /// Collects a finished run (`None` while running, or when a newer request superseded it).
    pub fn poll(&mut self) -> Option<Result<(), JobError<PickupError>>> {
        let r = flatten(self.job.poll()?);
        Some(r.map(|run| {
            self.run = Some(run);
            self.playing = false;
            self.revision += 1;
        }))
    }

    /// Stops the running pick-up (and forgets a queued one).
    pub fn cancel(&mut self) {
        self.job.cancel();
        self.due = false;
    }

    /// True while a run is going or queued.
    pub fn is_running(&self) -> bool {
        self.job.is_running()
    }

    /// The running pick-up's label and progress.
    pub fn task(&self) -> Option<(String, f64)> {
        self.job.status()
    }

    /// The index of the state shown for the scene's `shown` (None before a run).
    pub fn shown_index(&self, shown: Option<usize>) -> Option<usize> {
        let n = self.run.as_ref()?.result.states.len();
        Some(shown.unwrap_or(n.saturating_sub(1)).min(n.saturating_sub(1)))
    }

    /// Recomputes the drawn positions for the shown state.
    fn refresh(&mut self, shown: Option<usize>) {
        let i = self.shown_index(shown);
        self.points = match (&self.run, i) {
            (Some(run), Some(i)) => {
                let x = run.result.mesh.vertices();
                match &run.state(i).displacement {
                    Some(u) => crate::gravity::moved_vertices(x, u, 1.0),
                    None => x.to_vec(),
                }
            }
            _ => self.posed.clone(),
        };
        self.revision += 1;
    }

    /// Fingertip centres drawn: the shown state's, or before a run where the tips would touch
    /// the posed rest shape at the placement (R along the outward normal).
    pub fn finger_centres(&self, shown: Option<usize>, radius: f64) -> Option<[Point3<f64>; 2]> {
        if let (Some(run), Some(i)) = (&self.run, self.shown_index(shown)) {
            return Some(run.finger_centres(i));
        }
        let [a, b] = self.placement?;
        let at = |k: usize| self.posed[k] + self.normals[k] * radius;
        Some([at(a), at(b)])
    }
}

/// The inputs the scene asks for now (None without a placement).
fn wanted(b: &Workbench) -> Option<RunInputs> {
    let (Some(settings), Some(solid), Some(mode)) = (b.scene.pickup, b.scene.solid.as_ref(), &b.pickup)
    else {
        return None;
    };
    Some(RunInputs {
        settings: PickupScene {
            shown: None,
            ..settings
        },
        at: settings.at?,
        material: solid.material,
    })
    .filter(|_| mode.placement.is_some())
}

/// The surface node of `mesh` nearest to `p`.
fn nearest_surface_node(mesh: &TetMesh3d, p: Point3<f64>) -> Option<usize> {
    let v = mesh.vertices();
    mesh.surface_nodes()
        .iter()
        .copied()
        .min_by(|&a, &b| (v[a] - p).norm().total_cmp(&(v[b] - p).norm()))
}

/// Enters the mode when a solid is put on the bench with pick-up settings: the settings'
/// finger points become the solid's two picks, and a run is due.
pub fn on_solid_changed(b: &mut Workbench) {
    b.pickup = None;
    let (Some(solid), Some(settings)) = (b.solid.as_mut(), b.scene.pickup) else {
        return;
    };
    if let Some(at) = settings.at {
        let nodes = at.map(|p| nearest_surface_node(&solid.mesh, Point3::from(p)));
        if let [Some(a), Some(c)] = nodes
            && a != c
        {
            solid.picked = vec![a, c];
        }
    }
    let placement = match solid.picked[..] {
        [a, c] => Some([a, c]),
        _ => None,
    };
    let mut mode = PickupMode::new(solid.mesh.clone(), placement);
    mode.due = placement.is_some();
    mode.keep_shown = true;
    b.pickup = Some(mode);
}

/// Applies a [`PickupCommand`].
pub fn apply(b: &mut Workbench, c: &PickupCommand) {
    match c {
        PickupCommand::Start => {
            if b.solid.is_none() {
                b.error =
                    Some("the pick-up mode needs a solid on the bench: open a 3D scene or a tet mesh".into());
                return;
            }
            // One mode at a time: the restoration gives way.
            b.restoration = None;
            b.scene.restoration = None;
            let mut settings = b.scene.pickup.unwrap_or_default();
            let picked = b.solid.as_ref().map(|s| s.picked.clone()).unwrap_or_default();
            if let (Some(solid), [x, y]) = (&b.solid, &picked[..]) {
                let v = solid.mesh.vertices();
                settings.at = Some([v[*x], v[*y]].map(|p| [p.x, p.y, p.z]));
            }
            settings.shown = None;
            b.scene.pickup = Some(settings);
            on_solid_changed(b);
            if let Some(solid) = b.solid.as_mut() {
                solid.shape_revision += 1;
            }
        }
        PickupCommand::SetParams {
            radius,
            mu_finger,
            mu_table,
            step,
            max_depth,
            lift,
        } => {
            let Some(current) = b.scene.pickup else {
                return;
            };
            let next = PickupScene {
                radius: *radius,
                mu_finger: *mu_finger,
                mu_table: *mu_table,
                step: *step,
                max_depth: *max_depth,
                lift: *lift,
                ..current
            };
            match next.validate() {
                Ok(()) => {
                    b.scene.pickup = Some(next);
                    if let Some(mode) = b.pickup.as_mut() {
                        // The preview tips move with R.
                        mode.revision += 1;
                    }
                }
                Err(e) => b.error = Some(format!("pick-up settings refused: {e}")),
            }
        }
        PickupCommand::Run => match (wanted(b), b.pickup.as_mut()) {
            (Some(w), Some(mode)) => {
                mode.due = false;
                mode.request(w);
            }
            (None, Some(_)) => {
                b.error = Some("pick-up: click two surface points to place the fingertips first".into());
            }
            _ => {}
        },
        PickupCommand::Cancel => {
            if let Some(mode) = b.pickup.as_mut() {
                mode.cancel();
            }
        }
        PickupCommand::SetShown(i) => {
            let (Some(mode), Some(settings)) = (b.pickup.as_mut(), b.scene.pickup.as_mut()) else {
                return;
            };
            let n = mode.run.as_ref().map_or(0, |r| r.result.states.len());
            if *i >= n {
                b.error = Some(format!(
                    "pick-up: there is no state {i} to show (the run recorded {n})"
                ));
                return;
            }
            settings.shown = Some(*i);
            mode.playing = false;
            mode.play_pos = *i as f64;
            mode.refresh(settings.shown);
        }
        PickupCommand::SetPlaying(on) => {
            let (Some(mode), Some(settings)) = (b.pickup.as_mut(), b.scene.pickup.as_mut()) else {
                return;
            };
            let Some(i) = mode.shown_index(settings.shown) else {
                return;
            };
            let n = mode.run.as_ref().map_or(0, |r| r.result.states.len());
            mode.play_pos = i as f64;
            if *on && i + 1 >= n {
                mode.play_pos = 0.0;
                settings.shown = Some(0);
                mode.refresh(settings.shown);
            }
            mode.playing = *on;
        }
        PickupCommand::Exit => {
            b.pickup = None;
            b.scene.pickup = None;
            if let Some(solid) = b.solid.as_mut() {
                // The solid view draws the sag again.
                solid.shape_revision += 1;
            }
        }
    }
}

/// Follows the solid's picks (a new placement drops the run made for the old one), collects a
/// finished run and starts a due one.
pub fn step(b: &mut Workbench) {
    let picks = b.solid.as_ref().map(|s| s.picked.clone()).unwrap_or_default();
    let (Some(mode), Some(settings), Some(solid)) = (b.pickup.as_mut(), b.scene.pickup.as_mut(), &b.solid)
    else {
        return;
    };
    let placement = match picks[..] {
        [x, y] => Some([x, y]),
        _ => None,
    };
    if placement != mode.placement {
        mode.placement = placement;
        if let Some([x, y]) = placement {
            let v = solid.mesh.vertices();
            settings.at = Some([v[x], v[y]].map(|p| [p.x, p.y, p.z]));
        }
        mode.run = None;
        mode.last_error = None;
        mode.playing = false;
        settings.shown = None;
        mode.refresh(None);
    }
    let outcome = mode.poll();
    if let Some(Ok(())) = outcome {
        if !mode.keep_shown {
            settings.shown = None;
        }
        mode.play_pos = mode.shown_index(settings.shown).unwrap_or(0) as f64;
        mode.refresh(settings.shown);
    }
    if outcome.is_some() {
        mode.keep_shown = false;
    }
    let finished = matches!(outcome, Some(Ok(())));
    let message = match &outcome {
        Some(Err(JobError::Failed(PickupError::Cancelled))) => Some("pick-up cancelled".to_string()),
        // The contact solves stopped (or a state failed its check): not the input's fault.
        Some(Err(JobError::Failed(e @ (PickupError::Contact(_) | PickupError::Verification { .. })))) => {
            Some(format!("pick-up failed: {e}"))
        }
        Some(Err(JobError::Panicked(e))) => Some(format!("pick-up failed: {e}")),
        Some(Err(JobError::Failed(e))) => Some(format!("pick-up refused: {e}")),
        _ => None,
    };
    if outcome.is_some() {
        mode.last_error = message.clone();
    }
    if mode.due && !mode.is_running() {
        mode.due = false;
        if let Some(w) = wanted(b)
            && let Some(mode) = b.pickup.as_mut()
        {
            mode.request(w);
        }
    }
    match message {
        Some(m) => b.error = Some(m),
        // A finished run clears an earlier pick-up message (not other errors).
        None if finished && b.error.as_deref().is_some_and(|e| e.starts_with("pick-up")) => b.error = None,
        None => {}
    }
}

/// Advances *Play* by `dt` seconds.
pub fn advance(b: &mut Workbench, dt: f64) {
    let (Some(mode), Some(settings)) = (b.pickup.as_mut(), b.scene.pickup.as_mut()) else {
        return;
    };
    let Some(run) = &mode.run else {
        return;
    };
    if !mode.playing {
        return;
    }
    let n = run.result.states.len();
    mode.play_pos += dt * n as f64 / PLAY_SECONDS;
    let mut i = mode.play_pos.floor() as usize;
    if i + 1 >= n {
        i = n.saturating_sub(1);
        mode.playing = false;
    }
    if mode.shown_index(settings.shown) != Some(i) {
        settings.shown = Some(i);
        mode.refresh(settings.shown);
    }
}

/// True when the mode is off, or no run is going, queued or due.
pub fn is_idle(b: &Workbench) -> bool {
    b.pickup.as_ref().is_none_or(|m| !m.is_running() && !m.due)
}

/// The running pick-up as a background task (label, progress).
pub fn tasks(b: &Workbench) -> Option<(String, f64)> {
    b.pickup.as_ref().and_then(|m| m.task())
}

/// The vertex positions the mode draws (None when it is off): the pick-up's drawn surface is
/// also what clicks are cast against.
pub fn drawn_points(b: &Workbench) -> Option<&[Point3<f64>]> {
    b.pickup.as_ref().map(|m| m.points.as_slice())
}

/// A key that changes whenever [`drawn_points`] does.
pub fn view_key(b: &Workbench) -> Option<u64> {
    b.pickup.as_ref().map(|m| m.revision)
}

// ---- the panels ----

/// Where the mode's controls were drawn last frame, in logical window pixels (for scripted
/// input and the pointer tests).
#[derive(Resource, Debug, Clone, Default, PartialEq)]
pub struct PickupLayout {
    /// The entry button under the solid's panel (mode off).
    pub start: Option<Rect>,
    pub run: Option<Rect>,
    pub play: Option<Rect>,
    pub exit: Option<Rect>,
    /// The timeline strip (one column per recorded state).
    pub strip: Option<Rect>,
    /// The timeline's rows drawn (state index, rectangle).
    pub rows: Vec<(usize, Rect)>,
}

/// The same in egui points, kept in egui's memory by the panels for [`store_layout`].
#[derive(Debug, Clone, Default)]
struct PanelRects {
    start: Option<egui::Rect>,
    run: Option<egui::Rect>,
    play: Option<egui::Rect>,
    exit: Option<egui::Rect>,
    strip: Option<egui::Rect>,
    rows: Vec<(usize, egui::Rect)>,
}

fn rects_id() -> egui::Id {
    egui::Id::new("softgrasp-pickup-rects")
}

fn update_rects(ui: &egui::Ui, f: impl FnOnce(&mut PanelRects)) {
    ui.ctx().data_mut(|d| {
        let mut r: PanelRects = d.get_temp(rects_id()).unwrap_or_default();
        f(&mut r);
        d.insert_temp(rects_id(), r);
    });
}

const GREEN: egui::Color32 = egui::Color32::from_rgb(60, 200, 90);
const RED: egui::Color32 = egui::Color32::from_rgb(235, 80, 60);
const SHOWN: egui::Color32 = egui::Color32::from_rgb(230, 220, 80);

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Rest => "rest",
        Phase::Squeeze => "squeeze",
        Phase::Lift => "lift",
    }
}

/// Colour of a phase on the timeline.
fn phase_color(p: Phase) -> egui::Color32 {
    match p {
        Phase::Rest => egui::Color32::from_rgb(90, 90, 100),
        Phase::Squeeze => egui::Color32::from_rgb(50, 90, 150),
        Phase::Lift => egui::Color32::from_rgb(45, 130, 80),
    }
}

/// The entry to the mode, drawn under the solid's panel when no mode is on.
pub fn entry(ui: &mut egui::Ui, bench: &Workbench, out: &mut MessageWriter<WorkbenchCommand>) {
    let Some(solid) = &bench.solid else {
        return;
    };
    if bench.pickup.is_some() || bench.restoration.is_some() {
        return;
    }
    let b = ui
        .button("Pick it up with two fingertips (Ch. 6)…")
        .on_hover_text(if solid.picked.len() == 2 {
            "squeeze the solid at the two picked points and lift it off the table"
        } else {
            "then click two surface points to place the fingertips"
        });
    update_rects(ui, |r| r.start = Some(b.rect));
    if b.clicked() {
        out.write(WorkbenchCommand::Pickup(PickupCommand::Start));
    }
}

fn mm(x: f64) -> String {
    format!("{:.2}", 1e3 * x)
}

fn vec3(v: &Vector3<f64>) -> String {
    format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z)
}

/// The mode's left panel (drawn instead of the solid's panel while the mode is on); returns
/// false (drawing nothing) when the mode is off.
pub fn panel(ui: &mut egui::Ui, bench: &Workbench, out: &mut MessageWriter<WorkbenchCommand>) -> bool {
    let (Some(mode), Some(settings), Some(solid), Some(solid_scene)) = (
        &bench.pickup,
        bench.scene.pickup,
        &bench.solid,
        &bench.scene.solid,
    ) else {
        return false;
    };
    let mut rects = PanelRects::default();
    let send = |out: &mut MessageWriter<WorkbenchCommand>, c: PickupCommand| {
        out.write(WorkbenchCommand::Pickup(c));
    };
    ui.horizontal(|ui| {
        ui.label(egui::RichText::new("Pick-up (Ch. 6, Algorithm 2)").strong());
        let exit = ui.button("Exit");
        rects.exit = Some(exit.rect);
        if exit.clicked() {
            send(out, PickupCommand::Exit);
        }
    });
    let i = &solid.info;
    ui.label(format!("{} nodes, {} tetrahedra", i.nodes, i.tetrahedra));
    let mut m = solid_scene.material;
    let mut changed = false;
    ui.horizontal(|ui| {
        ui.label("E (Pa)");
        let speed = m.young * 0.01;
        changed |= ui
            .add(egui::DragValue::new(&mut m.young).speed(speed).range(1.0..=1e12))
            .changed();
        ui.label("ν");
        changed |= ui
            .add(
                egui::DragValue::new(&mut m.poisson)
                    .speed(0.005)
                    .range(-0.99..=0.499),
            )
            .changed();
        ui.label("density (kg/m³)");
        let speed = (m.density * 0.01).max(0.1);
        changed |= ui
            .add(egui::DragValue::new(&mut m.density).speed(speed).range(0.0..=1e5))
            .changed();
    });
    if changed {
        out.write(WorkbenchCommand::SetSolidMaterial(m));
    }
    if let Err(e) = &mode.pose {
        ui.colored_label(RED, format!("cannot rest on the table: {e}"));
    }

    ui.separator();
    ui.label(egui::RichText::new("Fingertips").strong());
    match mode.placement {
        Some(nodes) => {
            let v = solid.mesh.vertices();
            for (k, node) in nodes.iter().enumerate() {
                let p = v[*node];
                ui.label(format!(
                    "F{}: node {node} at ({:.4}, {:.4}, {:.4}) m",
                    k + 1,
                    p.x,
                    p.y,
                    p.z
                ));
            }
        }
        None => {
            ui.colored_label(
                SHOWN,
                "click two surface points to place the fingertips (then Run)",
            );
        }
    }
    let mut s = settings;
    let (mut r, mut step, mut depth, mut lift) =
        (1e3 * s.radius, 1e3 * s.step, 1e3 * s.max_depth, 1e3 * s.lift);
    let mut changed = false;
    egui::Grid::new("pickup-params").num_columns(2).show(ui, |ui| {
        ui.label("radius R (mm)");
        changed |= ui
            .add(egui::DragValue::new(&mut r).speed(0.1).range(0.1..=1e3))
            .changed();
        ui.end_row();
        ui.label("μ_F (fingers)");
        changed |= ui
            .add(
                egui::DragValue::new(&mut s.mu_finger)
                    .speed(0.01)
                    .range(0.0..=10.0),
            )
            .changed();
        ui.end_row();
        ui.label("μ_P (table)");
        changed |= ui
            .add(
                egui::DragValue::new(&mut s.mu_table)
                    .speed(0.01)
                    .range(0.0..=10.0),
            )
            .changed();
        ui.end_row();
        ui.label("step (mm)");
        changed |= ui
            .add(egui::DragValue::new(&mut step).speed(0.01).range(0.01..=100.0))
            .on_hover_text("step of the squeeze depth and of the lift")
            .changed();
        ui.end_row();
        ui.label("squeeze limit (mm)");
        changed |= ui
            .add(egui::DragValue::new(&mut depth).speed(0.1).range(0.01..=1e3))
            .changed();
        ui.end_row();
        ui.label("lift (mm)");
        changed |= ui
            .add(egui::DragValue::new(&mut lift).speed(0.1).range(0.0..=1e3))
            .changed();
        ui.end_row();
    });
    if changed {
        send(
            out,
            PickupCommand::SetParams {
                radius: r * 1e-3,
                mu_finger: s.mu_finger,
                mu_table: s.mu_table,
                step: step * 1e-3,
                max_depth: depth * 1e-3,
                lift: lift * 1e-3,
            },
        );
    }
    let current = wanted(bench);
    ui.horizontal(|ui| {
        let run = ui.add_enabled(
            current.is_some() && !mode.is_running(),
            egui::Button::new(egui::RichText::new("▶ Run").strong()),
        );
        rects.run = Some(run.rect);
        if run.clicked() {
            send(out, PickupCommand::Run);
        }
        if let Some((_, frac)) = mode.task() {
            ui.add(
                egui::ProgressBar::new(frac as f32)
                    .desired_width(110.0)
                    .show_percentage(),
            );
            if ui.button("Cancel").clicked() {
                send(out, PickupCommand::Cancel);
            }
        }
    });
    if let (Some(run), Some(w)) = (&mode.run, current)
        && run.inputs != w
    {
        ui.colored_label(SHOWN, "the settings changed since this run: Run to update");
    }

    let Some(run) = &mode.run else {
        if !mode.is_running() && mode.placement.is_some() {
            match &mode.last_error {
                Some(e) => {
                    ui.colored_label(RED, format!("no report: {e}"));
                }
                None => {
                    ui.label("not run yet");
                }
            }
        }
        update_rects(ui, |r| {
            r.run = rects.run;
            r.play = rects.play;
            r.exit = rects.exit;
        });
        return true;
    };
    ui.separator();
    let res = &run.result;
    let verdict = if res.success {
        format!(
            "lifted: liftable at ρ = {} mm, lowest point {} mm above the table",
            res.lift_depth.map_or("—".into(), mm),
            mm(res.lifted_height)
        )
    } else {
        format!("failed: {}", res.reason)
    };
    ui.colored_label(if res.success { GREEN } else { RED }, verdict)
        .on_hover_text(format!("computed in {:.0} ms", 1e3 * run.seconds));
    ui.label(format!(
        "force closure: {} · weight m g = {:.4} N",
        if res.force_closure.closure { "yes" } else { "no" },
        res.weight
    ));
    ui.label(format!(
        "{} states, {} events; at rest {} table contacts, max |δ| {} mm",
        res.states.len(),
        res.events.len(),
        res.rest_table_contacts,
        mm(res.rest_max_displacement)
    ));

    // The recorded states.
    ui.separator();
    let n = res.states.len();
    let shown = mode.shown_index(settings.shown).unwrap_or(0);
    ui.horizontal(|ui| {
        let play = ui.button(if mode.playing { "⏸ Pause" } else { "▶ Play" });
        rects.play = Some(play.rect);
        if play.clicked() {
            send(out, PickupCommand::SetPlaying(!mode.playing));
        }
        let mut k = shown;
        if ui
            .add(egui::Slider::new(&mut k, 0..=n.saturating_sub(1)).text(format!("state of {}", n - 1)))
            .changed()
        {
            send(out, PickupCommand::SetShown(k));
        }
    });
    let st = run.state(shown);
    ui.label(match st.phase {
        Phase::Rest => "resting on the table under its weight".to_string(),
        Phase::Squeeze => format!(
            "squeeze: ρ = {} mm, w(ρ) = {:.4} N",
            mm(st.depth),
            run.liftable_at(shown)
        ),
        Phase::Lift => format!("lift: ρ = {} mm, fingers up {} mm", mm(st.depth), mm(st.lift)),
    });
    let mut counts = [[0usize; 2]; 3];
    for p in st.contacts.active() {
        counts[body_index(p.body)][usize::from(p.status == Status::Slip)] += 1;
    }
    ui.label(format!(
        "contacts (stick / slip): F1 {} / {} · F2 {} / {} · table {} / {}",
        counts[0][0], counts[0][1], counts[1][0], counts[1][1], counts[2][0], counts[2][1]
    ));
    for (name, body) in [
        ("F1", Body::Finger1),
        ("F2", Body::Finger2),
        ("table", Body::Table),
    ] {
        ui.small(format!(
            "force of {name} on the object {} N",
            vec3(&st.contacts.body_force(body))
        ));
    }
    ui.separator();
    ui.horizontal_wrapped(|ui| {
        ui.small("contact nodes:");
        ui.colored_label(GREEN, "stick");
        ui.colored_label(RED, "slip");
        ui.small("· cones: friction cones at the contacts (axis: the body's normal, half-angle atan μ) · yellow: contact forces · spheres: the fingertips");
    });
    update_rects(ui, |r| {
        r.run = rects.run;
        r.play = rects.play;
        r.exit = rects.exit;
    });
    true
}

/// Width of the mode's right panel (egui points).
pub const SIDE_PANEL_WIDTH: f32 = 420.0;

/// The right panel: w(ρ) with the weight line and the timeline of events. Returns its width
/// (0 when the mode is off), which the 3D view leaves free.
pub fn side_panel(root: &mut egui::Ui, bench: &Workbench, out: &mut MessageWriter<WorkbenchCommand>) -> f32 {
    let (Some(mode), Some(settings)) = (&bench.pickup, bench.scene.pickup) else {
        return 0.0;
    };
    egui::Panel::right("pickup")
        .exact_size(SIDE_PANEL_WIDTH)
        .show(root, |ui| {
            ui.heading("Liftable weight");
            let Some(run) = &mode.run else {
                ui.label(if mode.is_running() {
                    "picking up…"
                } else {
                    "no pick-up yet"
                });
                return;
            };
            let shown = mode.shown_index(settings.shown).unwrap_or(0);
            liftable_plot(ui, run, shown);
            ui.separator();
            ui.heading("Events");
            timeline_panel(ui, run, shown, mode.playing, out);
        })
        .response
        .rect
        .width()
}

/// w(ρ) against the squeeze depth with the weight m g (dashed) and the shown depth.
fn liftable_plot(ui: &mut egui::Ui, run: &PickupRun, shown: usize) {
    let res = &run.result;
    ui.label("w(ρ) (N): the weight the grip holds at depth ρ; dashed: m g");
    let pts: Vec<[f64; 2]> = res.liftable_weight.iter().map(|l| [1e3 * l.depth, l.w]).collect();
    let now = 1e3 * run.state(shown).depth;
    egui_plot::Plot::new("pickup-liftable")
        .height(170.0)
        .y_axis_min_width(34.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_double_click_reset(false)
        .include_x(0.0)
        .include_y(0.0)
        .include_y(1.15 * res.weight)
        .x_axis_label("ρ (mm)")
        .label_formatter(|h| match h {
            egui_plot::HoverPosition::NearDataPoint { position, .. } => {
                Some(format!("ρ = {:.2} mm, w = {:.4} N", position.x, position.y))
            }
            _ => None,
        })
        .show(ui, |p| {
            p.hline(
                egui_plot::HLine::new("m g", res.weight)
                    .color(egui::Color32::from_rgb(200, 90, 80))
                    .style(egui_plot::LineStyle::dashed_loose()),
            );
            p.vline(egui_plot::VLine::new("shown", now).color(SHOWN));
            p.line(
                egui_plot::Line::new("w(ρ)", egui_plot::PlotPoints::from(pts.clone()))
                    .color(egui::Color32::from_rgb(90, 160, 240)),
            );
            p.points(
                egui_plot::Points::new("states", egui_plot::PlotPoints::from(pts))
                    .radius(2.0)
                    .color(egui::Color32::from_rgb(90, 160, 240)),
            );
        });
}

/// A row of the timeline list: depth (or lift) and the events by kind and body.
fn row_text(r: &TimelineRow) -> String {
    let at = match r.phase {
        Phase::Rest => "at rest".to_string(),
        Phase::Squeeze => format!("ρ {} mm", mm(r.depth)),
        Phase::Lift => format!("up {} mm", mm(r.lift)),
    };
    let names = ["new", "break", "stick to slip", "slip to stick"];
    let kinds: Vec<String> = r
        .kinds
        .iter()
        .zip(names)
        .filter(|(c, _)| **c > 0)
        .map(|(c, n)| format!("{c} {n}"))
        .collect();
    let bodies: Vec<String> = r
        .bodies
        .iter()
        .zip(["F1", "F2", "table"])
        .filter(|(c, _)| **c > 0)
        .map(|(c, n)| format!("{n} {c}"))
        .collect();
    format!("{at}: {} ({})", kinds.join(", "), bodies.join(", "))
}

/// The timeline: a strip over every recorded state (phases coloured, a tick per state with
/// events, the shown state marked; click or drag to jump) and the events listed by phase
/// (click a row to show its state).
fn timeline_panel(
    ui: &mut egui::Ui,
    run: &PickupRun,
    shown: usize,
    playing: bool,
    out: &mut MessageWriter<WorkbenchCommand>,
) {
    let res = &run.result;
    let n = res.states.len();
    let mut rects = PanelRects::default();
    let width = ui.available_width();
    let (rect, resp) = ui.allocate_exact_size(egui::vec2(width, 34.0), egui::Sense::click_and_drag());
    rects.strip = Some(rect);
    let painter = ui.painter_at(rect);
    let bar = egui::Rect::from_min_max(rect.min, egui::pos2(rect.max.x, rect.min.y + 22.0));
    let span = (n.max(2) - 1) as f32;
    let x_of = |i: usize| bar.left() + bar.width() * (i as f32 + 0.5) / (span + 1.0);
    let col_w = bar.width() / (span + 1.0);
    for (i, s) in res.states.iter().enumerate() {
        let x = x_of(i);
        painter.rect_filled(
            egui::Rect::from_min_max(
                egui::pos2(x - 0.5 * col_w, bar.top()),
                egui::pos2(x + 0.5 * col_w, bar.bottom()),
            ),
            0.0,
            phase_color(s.phase),
        );
    }
    let most = run.timeline.iter().map(|r| r.count()).max().unwrap_or(1).max(1) as f32;
    for r in &run.timeline {
        let h = bar.height() * (1.0 + r.count() as f32).ln() / (1.0 + most).ln();
        let x = x_of(r.state);
        painter.line_segment(
            [
                egui::pos2(x, bar.bottom()),
                egui::pos2(x, bar.bottom() - h.max(3.0)),
            ],
            egui::Stroke::new(col_w.clamp(1.0, 3.0), egui::Color32::from_rgb(235, 235, 235)),
        );
    }
    let xs = x_of(shown);
    painter.line_segment(
        [egui::pos2(xs, bar.top()), egui::pos2(xs, rect.bottom())],
        egui::Stroke::new(2.0, SHOWN),
    );
    // Phase names under their bands.
    for phase in [Phase::Rest, Phase::Squeeze, Phase::Lift] {
        let first = res.states.iter().position(|s| s.phase == phase);
        let last = res.states.iter().rposition(|s| s.phase == phase);
        if let (Some(a), Some(b)) = (first, last) {
            let x = 0.5 * (x_of(a) + x_of(b));
            painter.text(
                egui::pos2(
                    x.clamp(rect.left() + 14.0, rect.right() - 20.0),
                    bar.bottom() + 1.0,
                ),
                egui::Align2::CENTER_TOP,
                phase_name(phase),
                egui::FontId::proportional(10.0),
                egui::Color32::from_rgb(190, 190, 190),
            );
        }
    }
    if let Some(pos) = resp.interact_pointer_pos()
        && (resp.clicked() || resp.dragged())
    {
        let i = (((pos.x - bar.left()) / col_w).floor().max(0.0) as usize).min(n.saturating_sub(1));
        if i != shown {
            out.write(WorkbenchCommand::Pickup(PickupCommand::SetShown(i)));
        }
    }
    ui.small("columns: the recorded states (grey rest, blue squeeze, green lift) · white ticks: events · click or drag to jump");

    egui::ScrollArea::vertical()
        .id_salt("pickup-events")
        .auto_shrink([false, true])
        .show(ui, |ui| {
            for phase in [Phase::Rest, Phase::Squeeze, Phase::Lift] {
                let rows: Vec<&TimelineRow> = run.timeline.iter().filter(|r| r.phase == phase).collect();
                let events: usize = rows.iter().map(|r| r.count()).sum();
                let states = res.states.iter().filter(|s| s.phase == phase).count();
                if states == 0 {
                    continue;
                }
                egui::CollapsingHeader::new(format!(
                    "{}: {events} events in {} of {states} states",
                    phase_name(phase),
                    rows.len()
                ))
                .id_salt(("pickup-phase", phase_name(phase)))
                .default_open(true)
                .show(ui, |ui| {
                    for r in rows {
                        let b = ui.selectable_label(r.state == shown, row_text(r));
                        if playing && r.state == shown {
                            // Playing: the list follows the shown state.
                            b.scroll_to_me(None);
                        }
                        if ui.clip_rect().contains_rect(b.rect) {
                            rects.rows.push((r.state, b.rect));
                        }
                        if b.clicked() {
                            out.write(WorkbenchCommand::Pickup(PickupCommand::SetShown(r.state)));
                        }
                    }
                });
            }
        });
    update_rects(ui, |r| {
        r.strip = rects.strip;
        r.rows = rects.rows;
    });
}

/// Copies the rectangles the panels kept in egui's memory into [`PickupLayout`] (logical
/// window pixels; one frame late, like [`super::ui::UiLayout`]).
fn store_layout(
    mut contexts: bevy_egui::EguiContexts,
    window: Single<&Window, With<bevy::window::PrimaryWindow>>,
    bench: Res<Workbench>,
    mut layout: ResMut<PickupLayout>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let k = ctx.pixels_per_point() / window.scale_factor();
    let r: PanelRects = ctx.data(|d| d.get_temp(rects_id())).unwrap_or_default();
    let lg = |r: egui::Rect| Rect::new(r.min.x * k, r.min.y * k, r.max.x * k, r.max.y * k);
    let on = bench.pickup.is_some();
    let ran = bench.pickup.as_ref().is_some_and(|m| m.run.is_some());
    let next = PickupLayout {
        start: r
            .start
            .map(lg)
            .filter(|_| !on && bench.solid.is_some() && bench.restoration.is_none()),
        run: r.run.map(lg).filter(|_| on),
        play: r.play.map(lg).filter(|_| ran),
        exit: r.exit.map(lg).filter(|_| on),
        strip: r.strip.map(lg).filter(|_| ran),
        rows: if ran {
            r.rows.iter().map(|(i, r)| (*i, lg(*r))).collect()
        } else {
            Vec::new()
        },
    };
    if *layout != next {
        *layout = next;
    }
    Ok(())
}

// ---- the view ----

/// The mode's entities: the object's surface and edges, the table and the two fingertips.
#[derive(Component, Debug, Clone, Copy, PartialEq, Eq)]
pub enum PickupPart {
    Surface,
    Edges,
    Table,
    /// Fingertip 0 (F1) or 1 (F2).
    Finger(usize),
}

/// Gizmos of the contacts, cones and forces: drawn in front, since they sit where the object
/// meets the fingertips and the table.
#[derive(Default, Reflect, GizmoConfigGroup)]
pub struct PickupGizmos;

/// Colour of the object's surface.
const OBJECT: [f32; 4] = [0.80, 0.72, 0.86, 1.0];
/// Colours of sticking and sliding contact nodes.
pub const STICK: Color = Color::srgb(0.2, 0.85, 0.35);
pub const SLIP: Color = Color::srgb(0.95, 0.25, 0.2);
/// Colour of the force arrows.
const FORCE: Color = Color::srgb(0.95, 0.9, 0.2);

fn setup_view(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let empty = |t| Mesh::new(t, RenderAssetUsages::default());
    commands.spawn((
        Mesh3d(meshes.add(empty(PrimitiveTopology::TriangleList))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::WHITE,
            perceptual_roughness: 0.6,
            ..default()
        })),
        Visibility::Hidden,
        PickupPart::Surface,
    ));
    commands.spawn((
        Mesh3d(meshes.add(empty(PrimitiveTopology::LineList))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgba(0.05, 0.04, 0.08, 0.3),
            unlit: true,
            alpha_mode: AlphaMode::Blend,
            ..default()
        })),
        Visibility::Hidden,
        PickupPart::Edges,
    ));
    commands.spawn((
        Mesh3d(meshes.add(empty(PrimitiveTopology::TriangleList))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgb(0.42, 0.44, 0.47),
            perceptual_roughness: 0.95,
            ..default()
        })),
        Visibility::Hidden,
        PickupPart::Table,
    ));
    let sphere = meshes.add(Sphere::new(1.0).mesh().uv(48, 24));
    for (k, color) in PICKS.iter().enumerate() {
        commands.spawn((
            Mesh3d(sphere.clone()),
            MeshMaterial3d(materials.add(StandardMaterial {
                base_color: color.with_alpha(0.3),
                alpha_mode: AlphaMode::Blend,
                perceptual_roughness: 0.3,
                ..default()
            })),
            Transform::default(),
            Visibility::Hidden,
            PickupPart::Finger(k),
        ));
    }
}

type SolidPartsQuery<'w, 's> = Query<
    'w,
    's,
    &'static mut Visibility,
    (
        Or<(
            With<SolidSurface>,
            With<SolidEdges>,
            With<SolidGhost>,
            With<TablePlane>,
        )>,
        Without<PickupPart>,
    ),
>;

/// The camera's opening view of the pick-up: the object in its resting pose and where the
/// lift takes it, from the front, above and a little to the side (as
/// [`OrbitCamera::framing_solid`]).
fn framing_posed(mode: &PickupMode, lift: f64) -> OrbitCamera {
    let (lo, mut hi) = crate::mesh::bounding_box_3d(&mode.posed);
    hi.z += lift;
    let c = nalgebra::center(&lo, &hi);
    OrbitCamera {
        target: Vec3::new(c.x as f32, c.y as f32, c.z as f32),
        yaw: 0.5,
        pitch: 1.1,
        distance: 2.0 * (hi - lo).norm() as f32,
    }
}

/// Draws the object in the shown state, the table and the fingertips while the mode is on
/// (and hides the solid view's sag, edges, ghost and table, which
/// [`super::solid_view::sync_solid`] shows). Entering the mode frames the object in its
/// resting pose and its lift.
#[allow(clippy::too_many_arguments)]
fn sync_view(
    bench: Res<Workbench>,
    mut last: Local<Option<(u64, u64, u64)>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut parts: Query<(&PickupPart, &Mesh3d, &mut Visibility, &mut Transform)>,
    mut solid: SolidPartsQuery,
    mut orbit: ResMut<OrbitCamera>,
    mut home: ResMut<HomeView>,
) {
    let (Some(mode), Some(settings)) = (&bench.pickup, bench.scene.pickup) else {
        *last = None;
        for (_, _, mut v, _) in &mut parts {
            v.set_if_neq(Visibility::Hidden);
        }
        return;
    };
    for mut v in &mut solid {
        v.set_if_neq(Visibility::Hidden);
    }
    let key = (bench.revision, mode.revision, settings.radius.to_bits());
    if *last != Some(key) {
        let entered = last.is_none_or(|l| l.0 != key.0);
        *last = Some(key);
        if entered {
            *orbit = framing_posed(mode, settings.lift);
            home.0 = *orbit;
        }
        let pts = &mode.points;
        let size = solid_size(&mode.mesh);
        for (part, h, _, _) in &parts {
            let m = match part {
                PickupPart::Surface => {
                    let colors = vec![OBJECT; pts.len()];
                    super::restore_mode::restored_surface_mesh(&mode.mesh, pts, &colors)
                }
                PickupPart::Edges => surface_edge_mesh(&mode.mesh, pts),
                PickupPart::Table => {
                    let (lo, hi) = crate::mesh::bounding_box_3d(&mode.posed);
                    let c = nalgebra::center(&lo, &hi);
                    // Just below z = 0, so the base does not flicker against the table.
                    super::solid_view::table_mesh(c.x as f32, c.y as f32, 1.5 * size, -1e-4 * size)
                }
                PickupPart::Finger(_) => continue,
            };
            if let Some(mut slot) = meshes.get_mut(&h.0) {
                *slot = m;
            }
        }
    }
    let centres = mode.finger_centres(settings.shown, settings.radius);
    let radius = mode.run.as_ref().map_or(settings.radius, |r| r.result.radius) as f32;
    for (part, _, mut v, mut t) in &mut parts {
        let show = match part {
            PickupPart::Edges => bench.scene.view.show_edges,
            PickupPart::Finger(k) => match centres {
                Some(c) => {
                    let p = c[*k];
                    let next = Transform::from_xyz(p.x as f32, p.y as f32, p.z as f32)
                        .with_scale(Vec3::splat(radius));
                    if *t != next {
                        *t = next;
                    }
                    true
                }
                None => false,
            },
            _ => true,
        };
        v.set_if_neq(if show {
            Visibility::Visible
        } else {
            Visibility::Hidden
        });
    }
}

/// How a contact of the shown state is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactMark {
    pub node: usize,
    pub body: Body,
    pub status: Status,
    /// [`STICK`] or [`SLIP`].
    pub color: Color,
    /// Where it is drawn: the node in the shown state.
    pub at: Point3<f64>,
    /// The body's unit normal at the node, pointing into the body: the axis of the drawn cone
    /// (the force on the object lies in the cone about the opposite direction).
    pub axis: Vector3<f64>,
    /// Half-angle of the friction cone, atan μ of the body.
    pub half_angle: f64,
    /// The force the body exerts on the node (N).
    pub force: Vector3<f64>,
}

/// The contacts of the shown state as drawn (empty before a run).
pub fn contact_marks(mode: &PickupMode, shown: Option<usize>) -> Vec<ContactMark> {
    let (Some(run), Some(i)) = (&mode.run, mode.shown_index(shown)) else {
        return Vec::new();
    };
    let centres = run.finger_centres(i);
    let s = &run.inputs.settings;
    run.state(i)
        .contacts
        .active()
        .map(|p| {
            let at = mode.points[p.node];
            let (axis, mu) = match p.body.finger() {
                Some(f) => (
                    (centres[f] - at).try_normalize(0.0).unwrap_or(-Vector3::z()),
                    s.mu_finger,
                ),
                None => (-Vector3::z(), s.mu_table),
            };
            ContactMark {
                node: p.node,
                body: p.body,
                status: p.status,
                color: if p.status == Status::Slip { SLIP } else { STICK },
                at,
                axis,
                half_angle: mu.atan(),
                force: p.force,
            }
        })
        .collect()
}

/// A friction cone: apex `p`, unit `axis`, half-angle `half`, generators of length `len`.
fn draw_cone(gizmos: &mut Gizmos<PickupGizmos>, p: Vec3, axis: Vec3, half: f32, len: f32, color: Color) {
    let rot = Quat::from_rotation_arc(Vec3::Z, axis);
    let (c, s) = (half.cos(), half.sin());
    for k in 0..8 {
        let phi = k as f32 * std::f32::consts::TAU / 8.0;
        let d = rot * Vec3::new(s * phi.cos(), s * phi.sin(), c);
        gizmos.line(p, p + d * len, color);
    }
    gizmos
        .circle(Isometry3d::new(p + axis * (len * c), rot), len * s, color)
        .resolution(24);
}

/// The contacts of the shown state (stick / slip), their friction cones and forces; before
/// a run, the two placed points.
fn draw_contacts(bench: Res<Workbench>, mut gizmos: Gizmos<PickupGizmos>) {
    let (Some(mode), Some(settings)) = (&bench.pickup, bench.scene.pickup) else {
        return;
    };
    let size = solid_size(&mode.mesh);
    let v3 = |p: Vector3<f64>| Vec3::new(p.x as f32, p.y as f32, p.z as f32);
    let Some(run) = &mode.run else {
        if let Some(nodes) = mode.placement {
            for (k, node) in nodes.iter().enumerate() {
                let at = v3(mode.points[*node].coords);
                gizmos
                    .sphere(Isometry3d::from_translation(at), 0.012 * size, PICKS[k])
                    .resolution(12);
            }
        }
        return;
    };
    let arrow = 0.15 * size / run.max_force.max(f64::MIN_POSITIVE) as f32;
    for m in contact_marks(mode, settings.shown) {
        let x = v3(m.at.coords);
        let (dot, cone) = if m.body == Body::Table {
            (0.004, 0.035)
        } else {
            (0.007, 0.09)
        };
        gizmos
            .sphere(Isometry3d::from_translation(x), dot * size, m.color)
            .resolution(8);
        draw_cone(
            &mut gizmos,
            x,
            v3(m.axis),
            m.half_angle as f32,
            cone * size,
            m.color.with_alpha(0.55),
        );
        let f = v3(m.force) * arrow;
        if f.length() > 1e-4 * size {
            gizmos.arrow(x - f, x, FORCE);
        }
    }
}

/// The mode's view (the object in the shown state, the table, the fingertips, the contacts)
/// and its layout record; needs the render and egui plugins.
pub fn view_plugin(app: &mut App) {
    app.insert_gizmo_config(
        PickupGizmos,
        GizmoConfig {
            depth_bias: -1.0,
            line: GizmoLineConfig {
                width: 1.5,
                ..default()
            },
            ..default()
        },
    )
    .init_resource::<PickupLayout>()
    .add_systems(Startup, setup_view)
    .add_systems(
        Update,
        (sync_view, draw_contacts).after(super::solid_view::sync_solid),
    )
    .add_systems(bevy_egui::EguiPrimaryContextPass, store_layout);
}
