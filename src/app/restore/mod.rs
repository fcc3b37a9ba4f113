//! The restoration mode (thesis Chapter 7): the solid on the bench is taken as the *observed*
//! shape P̃ (as scanned, already sagging under its weight) and its gravity-free shape P is
//! restored by the damped fixed-point iteration (7.2) — or Anderson's acceleration of it —
//! with the scene's support as the fixed nodes ([`crate::restore::restore`]).
//!
//! The run is a [`BackgroundTask`] with progress and *Cancel*; changing r, the Anderson window,
//! the tolerance, the iteration limit or the material re-runs it (one run at a time, the
//! latest values win). The view draws the observed shape as a ghost outline (its silhouette
//! and sharp edges, always in front) over the restored shape, shaded and coloured by |Δ|; a
//! slider and *Play* morph P̃ → P through the iterates Δ⁽⁰⁾ = 0, Δ⁽¹⁾, …; the panel plots
//! the update norms (Fig. 7.4b, log scale) and the (7.6) Jacobian ratios (Fig. 7.2) and lists
//! Table 7.1's measures and flipped predictions from the observed and from the restored mesh.
//!
//! The mode is a plugin ([`plugin`]: its state, messages and systems; [`view_plugin`]: its
//! drawing and panels). Its state is the [`RestoreMode`] resource, built when the workbench
//! enters [`Mode::Restoration`] and dropped (its run cancelled) when it leaves; its settings
//! are the scene's [`crate::scene::Scene::restoration`]. It is driven by [`RestoreCommand`]
//! messages.

mod panel;
mod view;

use std::sync::Arc;

use bevy::prelude::*;
use nalgebra::Point3;

pub use panel::{RestoreLayout, SIDE_PANEL_WIDTH};
pub use view::{
    FLIPPED_SCALE, FlippedSolid, GhostGizmos, RestoredEdges, RestoredSurface, flipped_drawn_points,
    restored_colors, view_plugin,
};

use super::mode_panel::ModePanels;
use super::modes::{Mode, ModeJobs, no_mode_change_pending};
use super::state::{Workbench, WorkbenchCommand, WorkbenchSystems};
use super::tasks::{JobError, LatestJob, flatten};
use crate::fem::SolidMaterial;
use crate::mesh::TetMesh3d;
use crate::restore::{FlipTable, Restoration, RestoreError};
use crate::scene::RestorationScene;

/// Seconds for a full morph (observed → restored) when playing.
pub const PLAY_SECONDS: f64 = 3.0;

/// Requests of the restoration mode.
#[derive(Message, Debug, Clone, PartialEq)]
pub enum RestoreCommand {
    /// Enter the mode on the solid on the bench (with the scene's restoration settings, or
    /// the defaults: r = 1, no Anderson, tol 10⁻⁶, 100 iterations) and run it.
    Start,
    /// New iteration settings (re-runs in the background; the latest values win).
    SetParams {
        /// Damping r of (7.2), 0 < r ≤ 1.
        r: f64,
        /// Anderson window m (0 = off).
        anderson: usize,
        /// Stop when |Δ(l+1) − Δ(l)|₂ < tol (m).
        tol: f64,
        max_iter: usize,
    },
    /// The morph position as a fraction of the iterations, in [0, 1]: 0 the observed shape, 1
    /// the last iterate (the restored shape).
    SetMorph(f64),
    /// Play the morph from the observed to the restored shape (from the start when at the end).
    SetPlaying(bool),
    /// Stop the running restoration (the last finished one stays shown).
    Cancel,
    /// Leave the mode (the solid and its sag stay on the bench).
    Exit,
}

/// What a run restores with: the iteration settings and the material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunInputs {
    /// r, Anderson, tol and the iteration limit (`shown` is not used by the run).
    pub settings: RestorationScene,
    pub material: SolidMaterial,
}

impl RunInputs {
    fn of(settings: RestorationScene, material: SolidMaterial) -> Self {
        Self {
            // The morph position is not an input of the run.
            settings: RestorationScene {
                shown: 1.0,
                ..settings
            },
            material,
        }
    }
}

/// A finished restoration with its diagnostics and Table 7.1.
#[derive(Debug, Clone)]
pub struct RestoreRun {
    pub inputs: RunInputs,
    /// The core's result, with every iterate kept (`iterates[0]` = 0, the last = `delta`).
    pub result: Restoration<3>,
    /// Measures of the observed and the restored shape and the flipped predictions from each.
    pub table: Result<FlipTable, String>,
    /// Wall time of the restoration alone (s).
    pub seconds: f64,
    /// Largest |Δ| of a node in the last iterate (m): the colour scale.
    pub max_delta: f64,
}

impl RestoreRun {
    /// Iterations run (the number of steps between the iterates).
    pub fn iterations(&self) -> usize {
        self.result.iterates.len().saturating_sub(1)
    }

    /// Δ at morph position `t` ∈ [0, 1]: the iterates are spaced evenly, Δ is interpolated
    /// linearly between neighbours; `t = 0` is Δ⁽⁰⁾ = 0 and `t = 1` exactly the last iterate.
    pub fn delta_at(&self, t: f64) -> Vec<f64> {
        let it = &self.result.iterates;
        let Some(last) = it.last() else {
            return self.result.delta.clone();
        };
        let l = it.len() - 1;
        let s = t.clamp(0.0, 1.0) * l as f64;
        if l == 0 || s >= l as f64 {
            return last.clone();
        }
        let i = (s.floor() as usize).min(l - 1);
        let w = s - i as f64;
        if w == 0.0 {
            return it[i].clone();
        }
        it[i]
            .iter()
            .zip(&it[i + 1])
            .map(|(a, b)| (1.0 - w) * a + w * b)
            .collect()
    }
}

/// The restoration mode's state (its settings live in the scene's [`RestorationScene`]).
#[derive(Resource)]
pub struct RestoreMode {
    /// The observed shape P̃: the solid's rest mesh.
    pub mesh: Arc<TetMesh3d>,
    /// The fixed nodes (the scene's support).
    pub fixed: Vec<usize>,
    /// The last finished run.
    pub run: Option<Arc<RestoreRun>>,
    /// Whether the morph plays.
    pub playing: bool,
    /// Bumped when the drawn shape changes (a new run, the morph position).
    pub revision: u64,
    job: LatestJob<RunInputs, Result<RestoreRun, RestoreError>>,
}

impl std::fmt::Debug for RestoreMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RestoreMode")
            .field("nodes", &self.mesh.num_vertices())
            .field("fixed", &self.fixed.len())
            .field("iterations", &self.run.as_ref().map(|r| r.iterations()))
            .field("job", &self.job)
            .finish()
    }
}

impl RestoreMode {
    /// The mode on `mesh` (the observed shape) held at `fixed`; nothing runs yet.
    pub fn new(mesh: Arc<TetMesh3d>, fixed: Vec<usize>) -> Self {
        // Leaving the mode (or opening another object) drops the job, which stops its run.
        let job = {
            let (mesh, fixed) = (mesh.clone(), fixed.clone());
            LatestJob::new(
                |inputs: &RunInputs| match inputs.settings.anderson {
                    0 => format!(
                        "restoring the gravity-free shape (7.2), r = {}",
                        inputs.settings.r
                    ),
                    m => format!(
                        "restoring the gravity-free shape, r = {}, Anderson m = {m}",
                        inputs.settings.r
                    ),
                },
                move |inputs, p| run_restoration(&mesh, &fixed, inputs, Some(p)),
            )
        };
        Self {
            mesh,
            fixed,
            run: None,
            playing: false,
            revision: 0,
            job,
        }
    }

    /// Runs the restoration for `inputs` in the background: at once, or — when a run is
    /// going — after it has stopped (it is cancelled: its result would be stale).
    pub fn request(&mut self, inputs: RunInputs) {
        self.job.request(inputs);
    }

    /// The inputs the mode runs or will run next (the latest request).
    pub fn latest(&self) -> Option<RunInputs> {
        self.job.latest().copied()
    }

    /// Collects a finished run (`None` while running, or when the finished run was superseded
    /// by a newer request, which then starts).
    pub fn poll(&mut self) -> Option<Result<(), JobError<RestoreError>>> {
        let r = flatten(self.job.poll()?);
        Some(r.map(|run| {
            self.run = Some(Arc::new(run));
            self.revision += 1;
        }))
    }

    /// Stops the running restoration (and forgets a queued one).
    pub fn cancel(&mut self) {
        self.job.cancel();
    }

    /// True when a run is going or queued.
    pub fn is_running(&self) -> bool {
        self.job.is_running()
    }

    /// The running restoration's label and progress (iterations of the limit).
    pub fn task(&self) -> Option<(String, f64)> {
        self.job.status()
    }

    /// Iterations done by the running restoration.
    pub fn live_iterations(&self) -> Option<usize> {
        self.job
            .progress()
            .map(|p| p.done.load(std::sync::atomic::Ordering::Relaxed))
    }

    /// Vertex positions drawn at morph position `t`: P̃ − `exaggeration` · Δ(t) (the observed
    /// shape before the first run).
    pub fn morph_points(&self, t: f64, exaggeration: f64) -> Vec<Point3<f64>> {
        match &self.run {
            Some(run) => {
                crate::gravity::moved_vertices(self.mesh.vertices(), &run.delta_at(t), -exaggeration)
            }
            None => self.mesh.vertices().to_vec(),
        }
    }

    /// |Δ(t)| per node (zeros before the first run).
    pub fn delta_magnitude(&self, t: f64) -> Vec<f64> {
        match &self.run {
            Some(run) => run
                .delta_at(t)
                .chunks_exact(3)
                .map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
                .collect(),
            None => vec![0.0; self.mesh.num_vertices()],
        }
    }
}

/// One restoration with its Table 7.1 (what the background task runs).
pub fn run_restoration(
    mesh: &TetMesh3d,
    fixed: &[usize],
    inputs: RunInputs,
    progress: Option<&crate::task::Progress>,
) -> Result<RestoreRun, RestoreError> {
    let start = std::time::Instant::now();
    let result = crate::restore::restore(
        mesh,
        &inputs.material,
        fixed,
        &inputs.settings.options(),
        progress,
    )?;
    let seconds = start.elapsed().as_secs_f64();
    let table = FlipTable::new(mesh, &result.restored, &inputs.material).map_err(|e| e.to_string());
    let max_delta = result
        .delta
        .chunks_exact(3)
        .map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
        .fold(0.0, f64::max);
    Ok(RestoreRun {
        inputs,
        result,
        table,
        seconds,
        max_delta,
    })
}

/// The inputs the scene asks for now (its restoration settings and the solid's material).
fn wanted(b: &Workbench) -> Option<RunInputs> {
    let (Some(settings), Some(solid)) = (b.scene.restoration, b.scene.solid.as_ref()) else {
        return None;
    };
    Some(RunInputs::of(settings, solid.material))
}

/// The mode on the solid on the bench (`OnEnter(Mode::Restoration)`), held at the scene's
/// support; its first run starts in [`update`].
fn enter(mut commands: Commands, bench: Res<Workbench>) {
    if let (Some(solid), Some(_)) = (&bench.solid, bench.scene.restoration) {
        commands.insert_resource(RestoreMode::new(solid.mesh.clone(), solid.fixed.clone()));
    }
}

/// Leaves the mode (`OnExit(Mode::Restoration)`): the run is cancelled with the resource;
/// unless the mode is entered again (another object with restoration settings), the scene
/// forgets its settings and the solid view draws the sag again.
fn leave(
    mut commands: Commands,
    mut bench: ResMut<Workbench>,
    state: Res<State<Mode>>,
    mut jobs: ResMut<ModeJobs>,
    mut panels: Option<ResMut<ModePanels>>,
) {
    commands.remove_resource::<RestoreMode>();
    jobs.clear(JOB);
    if let Some(panels) = panels.as_deref_mut() {
        panels.clear(Mode::Restoration);
    }
    if *state.get() != Mode::Restoration {
        bench.scene.restoration = None;
        if let Some(solid) = bench.solid.as_mut() {
            solid.shape_revision += 1;
        }
    }
}

/// The name of the mode's entry in [`ModeJobs`].
const JOB: &str = "restoration";

/// Enters the mode on the solid on the bench (with the scene's settings or the defaults).
fn start(b: &mut Workbench, next: &mut NextState<Mode>) {
    if b.solid.is_none() {
        b.error =
            Some("the restoration mode needs a solid on the bench: open a 3D scene or a tet mesh".into());
        return;
    }
    b.scene.restoration = Some(b.scene.restoration.unwrap_or_default());
    // One mode at a time: the active one gives way (its `OnExit`), this one is built anew.
    next.set(Mode::Restoration);
}

/// Applies a [`RestoreCommand`] to the mode on the bench.
fn apply(b: &mut Workbench, mode: &mut RestoreMode, c: &RestoreCommand, next: &mut NextState<Mode>) {
    match c {
        RestoreCommand::Start => start(b, next),
        RestoreCommand::SetParams {
            r,
            anderson,
            tol,
            max_iter,
        } => {
            let Some(current) = b.scene.restoration else {
                return;
            };
            let settings = RestorationScene {
                r: *r,
                anderson: *anderson,
                tol: *tol,
                max_iter: *max_iter,
                ..current
            };
            match settings.validate() {
                Ok(()) => b.scene.restoration = Some(settings),
                Err(e) => b.error = Some(format!("restoration settings refused: {e}")),
            }
        }
        RestoreCommand::SetMorph(t) => {
            if !(0.0..=1.0).contains(t) {
                b.error = Some(format!("restoration: the morph position {t} must be in [0, 1]"));
                return;
            }
            if let Some(s) = b.scene.restoration.as_mut() {
                s.shown = *t;
                mode.playing = false;
                mode.revision += 1;
            }
        }
        RestoreCommand::SetPlaying(on) => {
            if let Some(s) = b.scene.restoration.as_mut() {
                if *on && s.shown >= 1.0 {
                    s.shown = 0.0;
                    mode.revision += 1;
                }
                mode.playing = *on;
            }
        }
        RestoreCommand::Cancel => mode.cancel(),
        RestoreCommand::Exit => next.set(Mode::Solid),
    }
}

/// The mode's messages, and the workbench's Cancel of every task.
fn apply_commands(
    mut commands: MessageReader<RestoreCommand>,
    mut workbench: MessageReader<WorkbenchCommand>,
    mut bench: ResMut<Workbench>,
    mut mode: Option<ResMut<RestoreMode>>,
    mut next: ResMut<NextState<Mode>>,
) {
    for c in commands.read() {
        match mode.as_deref_mut() {
            Some(m) => apply(&mut bench, m, c, &mut next),
            // Off: only Start means anything.
            None if *c == RestoreCommand::Start => start(&mut bench, &mut next),
            None => {}
        }
    }
    let cancel = workbench.read().any(|c| *c == WorkbenchCommand::CancelTasks);
    if let (true, Some(mode)) = (cancel, mode.as_deref_mut()) {
        mode.cancel();
    }
}

/// Collects a finished run (its verdict goes to [`Workbench::error`] when it did not
/// converge) and starts a run when the settings or the material changed.
fn step(b: &mut Workbench, mode: &mut RestoreMode) {
    let want = wanted(b);
    let outcome = mode.poll();
    if let Some(w) = want
        && mode.latest() != Some(w)
    {
        mode.request(w);
    }
    let message = match outcome {
        None => return,
        Some(Ok(())) => mode.run.as_ref().and_then(|run| {
            (!run.result.converged).then(|| match &run.result.divergence {
                // ‖ is not in the UI font.
                Some(d) => format!("restoration {d} (r = {})", run.inputs.settings.r).replace('‖', "|"),
                None => "restoration stopped without converging".to_string(),
            })
        }),
        Some(Err(JobError::Failed(RestoreError::Cancelled))) => Some("restoration cancelled".to_string()),
        Some(Err(e)) => Some(format!("restoration failed: {e}")),
    };
    match message {
        Some(m) => b.error = Some(m),
        // A converged run clears an earlier restoration message (not other errors).
        None => {
            if b.error.as_deref().is_some_and(|e| e.starts_with("restoration")) {
                b.error = None;
            }
        }
    }
}

/// Advances the morph animation by `dt` seconds.
fn advance(b: &mut Workbench, mode: &mut RestoreMode, dt: f64) {
    let Some(s) = b.scene.restoration.as_mut() else {
        return;
    };
    if !mode.playing {
        return;
    }
    let mut t = s.shown + dt / PLAY_SECONDS;
    if t >= 1.0 {
        t = 1.0;
        mode.playing = false;
    }
    s.shown = t;
    mode.revision += 1;
}

/// Plays, steps the mode and reports its work in [`ModeJobs`].
fn update(
    mut bench: ResMut<Workbench>,
    mode: Option<ResMut<RestoreMode>>,
    time: Res<Time>,
    mut jobs: ResMut<ModeJobs>,
) {
    let Some(mut mode) = mode else {
        return;
    };
    let mode = &mut *mode;
    advance(&mut bench, mode, time.delta_secs_f64());
    step(&mut bench, mode);
    let idle = !mode.is_running() && wanted(&bench).is_none_or(|w| mode.latest() == Some(w));
    jobs.set(JOB, mode.task().into_iter().collect(), idle);
}

/// The mode's logic systems; its drawing and panels run after them.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub struct RestoreSystems;

/// The mode's state, messages and systems (headless: no drawing).
pub fn plugin(app: &mut App) {
    app.add_message::<RestoreCommand>()
        .add_systems(OnEnter(Mode::Restoration), enter)
        .add_systems(OnExit(Mode::Restoration), leave)
        .add_systems(
            Update,
            (apply_commands, update)
                .chain()
                .in_set(RestoreSystems)
                .after(WorkbenchSystems)
                .run_if(no_mode_change_pending),
        );
}
