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
//! The mode is a plugin ([`plugin`]: its state, messages and systems; [`view_plugin`]: its
//! drawing and panels). Its state is the [`PickupMode`] resource, built when the workbench
//! enters [`Mode::Pickup`] and dropped (its run cancelled) when it leaves; its settings are the
//! scene's [`crate::scene::Scene::pickup`]. It is driven by [`PickupCommand`] messages.

mod panel;
mod view;

use std::sync::Arc;

use bevy::prelude::*;
use nalgebra::{Isometry3, Point3, Vector3};

pub use panel::{PickupLayout, SIDE_PANEL_WIDTH};
pub use view::{ContactMark, PickupGizmos, PickupPart, SLIP, STICK, contact_marks, view_plugin};

use super::mode_panel::ModePanels;
use super::modes::{DrawnSolid, Mode, ModeJobs, ModeStates, ShowModeState, no_mode_change_pending};
use super::state::{Workbench, WorkbenchCommand, WorkbenchSystems};
use super::tasks::{JobError, LatestJob, flatten};
use crate::fem::SolidMaterial;
use crate::mesh::TetMesh3d;
use crate::pickup::{Body, Phase, Pickup, PickupError, PickupEventKind, RecordedState};
use crate::scene::PickupScene;

/// Seconds to play every recorded state once.
pub const PLAY_SECONDS: f64 = 6.0;

/// Requests of the pick-up mode.
#[derive(Message, Debug, Clone, PartialEq)]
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
#[derive(Resource)]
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
    pub run: Option<Arc<PickupRun>>,
    pub playing: bool,
    play_pos: f64,
    /// Vertex positions drawn (the shown state, or the posed rest mesh before a run).
    pub points: Arc<Vec<Point3<f64>>>,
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
            points: Arc::new(posed.clone()),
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
            self.run = Some(Arc::new(run));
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
        self.points = Arc::new(match (&self.run, i) {
            (Some(run), Some(i)) => {
                let x = run.result.mesh.vertices();
                match &run.state(i).displacement {
                    Some(u) => crate::gravity::moved_vertices(x, u, 1.0),
                    None => x.to_vec(),
                }
            }
            _ => self.posed.clone(),
        });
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
fn wanted(b: &Workbench, mode: &PickupMode) -> Option<RunInputs> {
    let (Some(settings), Some(solid)) = (b.scene.pickup, b.scene.solid.as_ref()) else {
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

/// The mode on the solid on the bench (`OnEnter(Mode::Pickup)`): the settings' finger points
/// become the solid's two picks, and a run is due when both are placed.
fn enter(mut commands: Commands, mut bench: ResMut<Workbench>) {
    let b = &mut *bench;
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
    // The solid view stops drawing the sag: this mode draws the object in its pose.
    solid.shape_revision += 1;
    let mut mode = PickupMode::new(solid.mesh.clone(), placement);
    mode.due = placement.is_some();
    mode.keep_shown = true;
    commands.insert_resource(mode);
}

/// Leaves the mode (`OnExit(Mode::Pickup)`): its run is cancelled with the resource; unless
/// the mode is entered again (another object with pick-up settings), the scene forgets its
/// settings and the solid view draws the sag again.
fn leave(
    mut commands: Commands,
    mut bench: ResMut<Workbench>,
    state: Res<State<Mode>>,
    mut jobs: ResMut<ModeJobs>,
    mut drawn: ResMut<DrawnSolid>,
    mut states: ResMut<ModeStates>,
    mut panels: Option<ResMut<ModePanels>>,
) {
    commands.remove_resource::<PickupMode>();
    jobs.clear(JOB);
    if let Some(panels) = panels.as_deref_mut() {
        panels.clear(Mode::Pickup);
    }
    drawn.drawn = None;
    states.states = None;
    if *state.get() != Mode::Pickup {
        bench.scene.pickup = None;
        if let Some(solid) = bench.solid.as_mut() {
            solid.shape_revision += 1;
        }
    }
}

/// The name of the mode's entry in [`ModeJobs`].
const JOB: &str = "pick-up";

/// Enters the mode on the solid on the bench (with the scene's pick-up settings or the
/// defaults), the solid's two picks as the fingertips' first contacts.
fn start(b: &mut Workbench, next: &mut NextState<Mode>) {
    if b.solid.is_none() {
        b.error = Some("the pick-up mode needs a solid on the bench: open a 3D scene or a tet mesh".into());
        return;
    }
    let mut settings = b.scene.pickup.unwrap_or_default();
    let picked = b.solid.as_ref().map(|s| s.picked.clone()).unwrap_or_default();
    if let (Some(solid), [x, y]) = (&b.solid, &picked[..]) {
        let v = solid.mesh.vertices();
        settings.at = Some([v[*x], v[*y]].map(|p| [p.x, p.y, p.z]));
    }
    settings.shown = None;
    b.scene.pickup = Some(settings);
    // One mode at a time: the active one gives way (its `OnExit`), this one is built anew.
    next.set(Mode::Pickup);
}

/// Applies a [`PickupCommand`] to the mode on the bench.
fn apply(b: &mut Workbench, mode: &mut PickupMode, c: &PickupCommand, next: &mut NextState<Mode>) {
    match c {
        PickupCommand::Start => start(b, next),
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
            let settings = PickupScene {
                radius: *radius,
                mu_finger: *mu_finger,
                mu_table: *mu_table,
                step: *step,
                max_depth: *max_depth,
                lift: *lift,
                ..current
            };
            match settings.validate() {
                Ok(()) => {
                    b.scene.pickup = Some(settings);
                    // The preview tips move with R.
                    mode.revision += 1;
                }
                Err(e) => b.error = Some(format!("pick-up settings refused: {e}")),
            }
        }
        PickupCommand::Run => match wanted(b, mode) {
            Some(w) => {
                mode.due = false;
                mode.request(w);
            }
            None => {
                b.error = Some("pick-up: click two surface points to place the fingertips first".into());
            }
        },
        PickupCommand::Cancel => mode.cancel(),
        PickupCommand::SetShown(i) => show(b, mode, *i),
        PickupCommand::SetPlaying(on) => {
            let Some(settings) = b.scene.pickup.as_mut() else {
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
        PickupCommand::Exit => next.set(Mode::Solid),
    }
}

/// Shows recorded state `i`.
fn show(b: &mut Workbench, mode: &mut PickupMode, i: usize) {
    let Some(settings) = b.scene.pickup.as_mut() else {
        return;
    };
    let n = mode.run.as_ref().map_or(0, |r| r.result.states.len());
    if i >= n {
        b.error = Some(format!(
            "pick-up: there is no state {i} to show (the run recorded {n})"
        ));
        return;
    }
    settings.shown = Some(i);
    mode.playing = false;
    mode.play_pos = i as f64;
    mode.refresh(settings.shown);
}

/// The mode's messages, and the workbench's Cancel of every task.
fn apply_commands(
    mut commands: MessageReader<PickupCommand>,
    mut shown: MessageReader<ShowModeState>,
    mut workbench: MessageReader<WorkbenchCommand>,
    mut bench: ResMut<Workbench>,
    mut mode: Option<ResMut<PickupMode>>,
    mut next: ResMut<NextState<Mode>>,
) {
    for c in commands.read() {
        match mode.as_deref_mut() {
            Some(m) => apply(&mut bench, m, c, &mut next),
            // Off: only Start means anything.
            None if *c == PickupCommand::Start => start(&mut bench, &mut next),
            None => {}
        }
    }
    let Some(mode) = mode.as_deref_mut() else {
        shown.clear();
        workbench.clear();
        return;
    };
    for ShowModeState(i) in shown.read() {
        show(&mut bench, mode, *i);
    }
    if workbench.read().any(|c| *c == WorkbenchCommand::CancelTasks) {
        mode.cancel();
    }
}

/// Follows the solid's picks (a new placement drops the run made for the old one), collects a
/// finished run and starts a due one.
fn step(b: &mut Workbench, mode: &mut PickupMode) {
    let picks = b.solid.as_ref().map(|s| s.picked.clone()).unwrap_or_default();
    let (Some(settings), Some(solid)) = (b.scene.pickup.as_mut(), &b.solid) else {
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
        if let Some(w) = wanted(b, mode) {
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
fn advance(b: &mut Workbench, mode: &mut PickupMode, dt: f64) {
    let Some(settings) = b.scene.pickup.as_mut() else {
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

/// Plays, steps the mode and tells the shell what it is doing: its work ([`ModeJobs`]), the
/// solid as drawn ([`DrawnSolid`]: clicks are cast against it) and its recorded states
/// ([`ModeStates`]: the recorder steps through them).
fn update(
    mut bench: ResMut<Workbench>,
    mode: Option<ResMut<PickupMode>>,
    time: Res<Time>,
    mut jobs: ResMut<ModeJobs>,
    mut drawn: ResMut<DrawnSolid>,
    mut states: ResMut<ModeStates>,
) {
    let Some(mut mode) = mode else {
        return;
    };
    let mode = &mut *mode;
    advance(&mut bench, mode, time.delta_secs_f64());
    step(&mut bench, mode);
    let idle = !mode.is_running() && !mode.due;
    jobs.set(JOB, mode.task().into_iter().collect(), idle);
    if drawn.drawn.as_ref().is_none_or(|(k, _)| *k != mode.revision) {
        drawn.drawn = Some((mode.revision, mode.points.clone()));
    }
    let recorded = mode
        .run
        .as_ref()
        .map(|r| r.result.states.len())
        .filter(|&n| n > 0);
    let next = recorded.zip(mode.shown_index(bench.scene.pickup.and_then(|p| p.shown)));
    if states.states != next {
        states.states = next;
    }
}

/// The mode's logic systems; its drawing and panels run after them.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub struct PickupSystems;

/// The mode's state, messages and systems (headless: no drawing).
pub fn plugin(app: &mut App) {
    app.add_message::<PickupCommand>()
        .add_systems(OnEnter(Mode::Pickup), enter)
        .add_systems(OnExit(Mode::Pickup), leave)
        .add_systems(
            Update,
            (apply_commands, update)
                .chain()
                .in_set(PickupSystems)
                .after(WorkbenchSystems)
                .run_if(no_mode_change_pending),
        );
}
