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
//! State lives in [`Workbench::restoration`] and [`crate::scene::Scene::restoration`]; the
//! workbench calls [`apply`], [`step`], [`advance`], [`is_idle`] and [`tasks`] from its own
//! methods, and the left panel calls [`panel`].

use std::sync::Arc;

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use bevy_egui::egui;
use nalgebra::Point3;

use super::solid_view::{FIXED, SolidEdges, SolidGhost, SolidSurface, surface_edge_mesh};
use super::state::{Workbench, WorkbenchCommand};
use super::tasks::{JobError, LatestJob, flatten};
use super::view::OrbitCamera;
use crate::draw::{PLAIN, ramp};
use crate::fem::SolidMaterial;
use crate::mesh::TetMesh3d;
use crate::restore::{FlipTable, FlippedShape, Restoration, RestoreError, ShapeMeasures};
use crate::scene::RestorationScene;

/// Seconds for a full morph (observed → restored) when playing.
pub const PLAY_SECONDS: f64 = 3.0;

/// Requests of the restoration mode (sent as [`WorkbenchCommand::Restore`]).
#[derive(Debug, Clone, PartialEq)]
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
pub struct RestoreMode {
    /// The observed shape P̃: the solid's rest mesh.
    pub mesh: Arc<TetMesh3d>,
    /// The fixed nodes (the scene's support).
    pub fixed: Vec<usize>,
    /// The last finished run.
    pub run: Option<RestoreRun>,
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
            self.run = Some(run);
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

/// Enters or leaves the mode when a solid is put on the bench: on when its scene has
/// restoration settings.
pub fn on_solid_changed(b: &mut Workbench) {
    b.restoration = match (&b.solid, b.scene.restoration) {
        (Some(solid), Some(_)) => Some(RestoreMode::new(solid.mesh.clone(), solid.fixed.clone())),
        _ => None,
    };
}

/// Applies a [`RestoreCommand`].
pub fn apply(b: &mut Workbench, c: &RestoreCommand) {
    match c {
        RestoreCommand::Start => {
            let Some(solid) = &b.solid else {
                b.error = Some(
                    "the restoration mode needs a solid on the bench: open a 3D scene or a tet mesh".into(),
                );
                return;
            };
            let settings = b.scene.restoration.unwrap_or_default();
            let mode = RestoreMode::new(solid.mesh.clone(), solid.fixed.clone());
            // One mode at a time: the pick-up gives way.
            b.pickup = None;
            b.scene.pickup = None;
            b.scene.restoration = Some(settings);
            b.restoration = Some(mode);
            // [`step`] starts the run.
        }
        RestoreCommand::SetParams {
            r,
            anderson,
            tol,
            max_iter,
        } => {
            let Some(current) = b.scene.restoration else {
                return;
            };
            let next = RestorationScene {
                r: *r,
                anderson: *anderson,
                tol: *tol,
                max_iter: *max_iter,
                ..current
            };
            match next.validate() {
                Ok(()) => b.scene.restoration = Some(next),
                Err(e) => b.error = Some(format!("restoration settings refused: {e}")),
            }
        }
        RestoreCommand::SetMorph(t) => {
            if !(0.0..=1.0).contains(t) {
                b.error = Some(format!("restoration: the morph position {t} must be in [0, 1]"));
                return;
            }
            if let (Some(s), Some(mode)) = (b.scene.restoration.as_mut(), b.restoration.as_mut()) {
                s.shown = *t;
                mode.playing = false;
                mode.revision += 1;
            }
        }
        RestoreCommand::SetPlaying(on) => {
            if let (Some(s), Some(mode)) = (b.scene.restoration.as_mut(), b.restoration.as_mut()) {
                if *on && s.shown >= 1.0 {
                    s.shown = 0.0;
                    mode.revision += 1;
                }
                mode.playing = *on;
            }
        }
        RestoreCommand::Cancel => {
            if let Some(mode) = b.restoration.as_mut() {
                mode.cancel();
            }
        }
        RestoreCommand::Exit => {
            b.restoration = None;
            b.scene.restoration = None;
            if let Some(solid) = b.solid.as_mut() {
                // The solid view draws the sag again.
                solid.shape_revision += 1;
            }
        }
    }
}

/// Collects a finished run (its verdict goes to [`Workbench::error`] when it did not
/// converge) and starts a run when the settings or the material changed.
pub fn step(b: &mut Workbench) {
    let want = wanted(b);
    let Some(mode) = b.restoration.as_mut() else {
        return;
    };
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
pub fn advance(b: &mut Workbench, dt: f64) {
    let (Some(mode), Some(s)) = (b.restoration.as_mut(), b.scene.restoration.as_mut()) else {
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

/// True when the mode is off, or no run is going, queued or due.
pub fn is_idle(b: &Workbench) -> bool {
    match &b.restoration {
        None => true,
        Some(mode) => !mode.is_running() && wanted(b).is_none_or(|w| mode.latest() == Some(w)),
    }
}

/// The running restoration as a background task (label, progress).
pub fn tasks(b: &Workbench) -> Option<(String, f64)> {
    b.restoration.as_ref().and_then(|m| m.task())
}

// ---- the panel ----

/// Where the mode's controls were drawn last frame, in logical window pixels (for scripted
/// input and the pointer tests).
#[derive(Resource, Debug, Clone, Default, PartialEq)]
pub struct RestoreLayout {
    pub play: Option<Rect>,
    pub exit: Option<Rect>,
    pub start: Option<Rect>,
    pub anderson: Option<Rect>,
}

/// The same in egui points, kept in egui's memory by [`panel`] for [`store_layout`].
#[derive(Debug, Clone, Copy, Default)]
struct PanelRects {
    play: Option<egui::Rect>,
    exit: Option<egui::Rect>,
    start: Option<egui::Rect>,
    anderson: Option<egui::Rect>,
}

fn rects_id() -> egui::Id {
    egui::Id::new("softgrasp-restore-rects")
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

/// The entry to the mode, drawn under the solid's panel when the mode is off.
pub fn entry(ui: &mut egui::Ui, bench: &Workbench, out: &mut MessageWriter<WorkbenchCommand>) {
    if bench.solid.is_none() || bench.restoration.is_some() {
        return;
    }
    ui.separator();
    let b = ui
        .button("Restore the gravity-free shape (Ch. 7)…")
        .on_hover_text(
            "take this solid as the observed (sagging) shape and compute its shape without gravity",
        );
    update_rects(ui, |r| r.start = Some(b.rect));
    if b.clicked() {
        out.write(WorkbenchCommand::Restore(RestoreCommand::Start));
    }
}

/// The mode's panel (drawn instead of the solid's panel while the mode is on); returns false
/// (drawing nothing) when the mode is off.
pub fn panel(ui: &mut egui::Ui, bench: &Workbench, out: &mut MessageWriter<WorkbenchCommand>) -> bool {
    let (Some(mode), Some(settings), Some(solid), Some(solid_scene)) = (
        &bench.restoration,
        bench.scene.restoration,
        &bench.solid,
        &bench.scene.solid,
    ) else {
        return false;
    };
    let mut rects = PanelRects::default();
    let send = |out: &mut MessageWriter<WorkbenchCommand>, c: RestoreCommand| {
        out.write(WorkbenchCommand::Restore(c));
    };
    ui.horizontal(|ui| {
        ui.label(egui::RichText::new("Gravity-free shape (Ch. 7)").strong());
        let exit = ui.button("Exit");
        rects.exit = Some(exit.rect);
        if exit.clicked() {
            send(out, RestoreCommand::Exit);
        }
    });
    let i = &solid.info;
    let m = solid_scene.material;
    ui.label(format!(
        "observed shape: {} nodes, {} tetrahedra; {} nodes fixed",
        i.nodes,
        i.tetrahedra,
        mode.fixed.len()
    ));
    ui.label(format!(
        "E = {:.3e} Pa, ν = {}, ρ = {} kg/m³",
        m.young, m.poisson, m.density
    ));

    // Iteration settings: any change re-runs in the background.
    ui.separator();
    let (mut r, mut anderson, mut tol, mut max_iter) =
        (settings.r, settings.anderson, settings.tol, settings.max_iter);
    let mut changed = false;
    egui::Grid::new("restore-settings").num_columns(2).show(ui, |ui| {
        ui.label("damping r");
        changed |= ui
            .add(egui::Slider::new(&mut r, 0.05..=1.0).step_by(0.05))
            .on_hover_text("Δ ← (1 − r) Δ + r β(Δ)  (7.2)")
            .changed();
        ui.end_row();
        ui.label("Anderson m");
        let a = ui
            .add(egui::DragValue::new(&mut anderson).range(0..=20))
            .on_hover_text("window of Anderson acceleration; 0 = off (the plain iteration)");
        rects.anderson = Some(a.rect);
        changed |= a.changed();
        ui.end_row();
        ui.label("tol (m)");
        changed |= ui
            .add(
                egui::Slider::new(&mut tol, 1e-10..=1e-3)
                    .logarithmic(true)
                    .custom_formatter(|v, _| format!("{v:.0e}")),
            )
            .on_hover_text("stop when |Δ(l+1) − Δ(l)|₂ < tol")
            .changed();
        ui.end_row();
        ui.label("iteration limit");
        changed |= ui
            .add(egui::DragValue::new(&mut max_iter).range(1..=crate::scene::MAX_RESTORE_ITERATIONS))
            .changed();
        ui.end_row();
    });
    if changed {
        send(
            out,
            RestoreCommand::SetParams {
                r,
                anderson,
                tol,
                max_iter,
            },
        );
    }
    if let Some(k) = mode.live_iterations() {
        ui.horizontal(|ui| {
            ui.label(format!("restoring… iteration {k}"));
            if ui.button("Cancel").clicked() {
                send(out, RestoreCommand::Cancel);
            }
        });
    }

    let Some(run) = &mode.run else {
        if !mode.is_running() {
            ui.label("no restoration yet");
        }
        update_rects(ui, |r| *r = rects);
        return true;
    };
    let res = &run.result;
    let s = &run.inputs.settings;
    let how = match s.anderson {
        0 => format!("r = {}", s.r),
        m => format!("r = {}, Anderson m = {m}", s.r),
    };
    let status = ui.colored_label(
        if res.converged { GREEN } else { RED },
        if res.converged {
            format!("converged in {} iterations ({how})", res.iterations)
        } else {
            format!("{} — {} iterations ({how})", res.reason(), res.iterations)
        },
    );
    // The run time varies from run to run: a tooltip, so screenshots stay comparable.
    status.on_hover_text(format!(
        "{:.0} ms (assembly, factorization and solve per iteration); {} Anderson steps, {} safeguard fallbacks",
        1e3 * run.seconds,
        res.anderson_steps,
        res.safeguard_fallbacks
    ));
    if s.anderson > 0 {
        ui.small(format!(
            "{} Anderson steps, {} safeguard fallbacks to the damped step",
            res.anderson_steps, res.safeguard_fallbacks
        ));
    }
    let delta_norm = res.delta.iter().map(|x| x * x).sum::<f64>().sqrt();
    ui.label(format!(
        "|Δ|₂ = {delta_norm:.3e} m (all nodes), max |Δ| = {:.3e} m at a node",
        run.max_delta
    ));

    // The morph over the iterations.
    ui.separator();
    let l = run.iterations();
    ui.horizontal(|ui| {
        let play = ui.button(if mode.playing { "⏸ Pause" } else { "▶ Play" });
        rects.play = Some(play.rect);
        if play.clicked() {
            send(out, RestoreCommand::SetPlaying(!mode.playing));
        }
        let mut it = settings.shown * l as f64;
        if ui
            .add(egui::Slider::new(&mut it, 0.0..=l.max(1) as f64).text(format!("iteration of {l}")))
            .on_hover_text("0: the observed shape; the last iteration: the restored shape")
            .changed()
        {
            send(
                out,
                RestoreCommand::SetMorph((it / l.max(1) as f64).clamp(0.0, 1.0)),
            );
        }
    });
    let mut x = solid_scene.exaggeration;
    if ui
        .add(
            egui::Slider::new(&mut x, 1.0..=10_000.0)
                .logarithmic(true)
                .text("× Δ (drawn)"),
        )
        .changed()
    {
        out.write(WorkbenchCommand::SetExaggeration(x));
    }
    ui.small("white outline: the observed shape · shaded: the restored shape (observed − x·Δ) coloured by |Δ| · red: fixed nodes");
    ui.horizontal(|ui| {
        color_bar(ui, 160.0);
        ui.small(format!("|Δ| 0 … {:.2e} m", run.max_delta));
    });

    ui.small("the convergence plots and Table 7.1 are in the right panel");
    update_rects(ui, |r| *r = rects);
    true
}

/// Width of the right panel of the mode (egui points).
pub const SIDE_PANEL_WIDTH: f32 = 420.0;

/// The mode's right panel: the convergence plots and Table 7.1 of the last run. Returns its
/// width (0 when the mode is off), which the 3D view leaves free.
pub fn side_panel(root: &mut egui::Ui, bench: &Workbench) -> f32 {
    let (Some(mode), Some(settings)) = (&bench.restoration, bench.scene.restoration) else {
        return 0.0;
    };
    egui::Panel::right("restoration")
        .exact_size(SIDE_PANEL_WIDTH)
        .show(root, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                ui.heading("Convergence");
                let Some(run) = &mode.run else {
                    ui.label(if mode.is_running() {
                        "restoring…"
                    } else {
                        "no restoration yet"
                    });
                    return;
                };
                convergence_plots(ui, run, settings.shown * run.iterations() as f64);
                ui.separator();
                table_panel(ui, run);
            });
        })
        .response
        .rect
        .width()
}

/// The update norms on a log scale (Fig. 7.4b) with the tolerance, and the (7.6) ratios
/// ‖J_α x‖/‖x‖ with the contraction bound 1 (Fig. 7.2); a vertical line at the shown iteration.
fn convergence_plots(ui: &mut egui::Ui, run: &RestoreRun, now: f64) {
    let res = &run.result;
    let tol = run.inputs.settings.tol;
    ui.label("update norm |Δ(l+1) − Δ(l)|₂ per iteration (m, log scale; dashed: tol)");
    let log: Vec<[f64; 2]> = res
        .update_norms
        .iter()
        .enumerate()
        .filter(|(_, u)| u.is_finite() && **u > 0.0)
        .map(|(k, u)| [(k + 1) as f64, u.log10()])
        .collect();
    egui_plot::Plot::new("restore-updates")
        .height(170.0)
        .y_axis_min_width(34.0)
        .y_grid_spacer(egui_plot::uniform_grid_spacer(|_| [1.0, 5.0, 10.0]))
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_double_click_reset(false)
        .include_x(0.0)
        .include_y(tol.log10() - 0.5)
        .y_axis_formatter(|m, _| format!("1e{}", m.value.round() as i64))
        .x_axis_formatter(|m, _| format!("{}", m.value.round() as i64))
        .label_formatter(|h| match h {
            egui_plot::HoverPosition::NearDataPoint { position, .. } => Some(format!(
                "iteration {:.0}: {:.2e} m",
                position.x,
                10f64.powf(position.y)
            )),
            _ => None,
        })
        .show(ui, |p| {
            p.hline(
                egui_plot::HLine::new("tol", tol.log10())
                    .color(egui::Color32::from_rgb(120, 120, 120))
                    .style(egui_plot::LineStyle::dashed_loose()),
            );
            p.vline(egui_plot::VLine::new("shown", now).color(egui::Color32::from_rgb(200, 200, 80)));
            p.line(
                egui_plot::Line::new("update norm", egui_plot::PlotPoints::from(log.clone()))
                    .color(egui::Color32::from_rgb(90, 160, 240)),
            );
            p.points(
                egui_plot::Points::new("iterations", egui_plot::PlotPoints::from(log))
                    .radius(2.5)
                    .color(egui::Color32::from_rgb(90, 160, 240)),
            );
        });
    ui.label("Jacobian ratio |J_α x| / |x| by (7.6) per iteration (< 1: contracting)");
    let ratios: Vec<[f64; 2]> = res
        .jacobian_ratios
        .iter()
        .enumerate()
        .filter(|(_, x)| x.is_finite())
        .map(|(k, x)| [(k + 1) as f64, *x])
        .collect();
    egui_plot::Plot::new("restore-ratios")
        .height(130.0)
        .y_axis_min_width(34.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_double_click_reset(false)
        .include_x(0.0)
        .include_y(0.0)
        .include_y(1.2)
        .x_axis_formatter(|m, _| format!("{}", m.value.round() as i64))
        .show(ui, |p| {
            p.hline(
                egui_plot::HLine::new("1", 1.0)
                    .color(egui::Color32::from_rgb(200, 90, 80))
                    .style(egui_plot::LineStyle::dashed_loose()),
            );
            p.vline(egui_plot::VLine::new("shown", now).color(egui::Color32::from_rgb(200, 200, 80)));
            p.line(
                egui_plot::Line::new("ratio", egui_plot::PlotPoints::from(ratios.clone()))
                    .color(egui::Color32::from_rgb(240, 150, 60)),
            );
            p.points(
                egui_plot::Points::new("ratio points", egui_plot::PlotPoints::from(ratios))
                    .radius(2.5)
                    .color(egui::Color32::from_rgb(240, 150, 60)),
            );
        });
}

/// A row of Table 7.1: its label, the measure, whether it is a volume (else a length).
type MeasureRow = (&'static str, fn(&ShapeMeasures) -> f64, bool);

/// Table 7.1: the observed and the restored shape, and the flipped object predicted from each.
fn table_panel(ui: &mut egui::Ui, run: &RestoreRun) {
    let t = match &run.table {
        Ok(t) => t,
        Err(e) => {
            ui.small(format!("measures unavailable: {e}"));
            return;
        }
    };
    let ok = run.result.converged;
    let mm = |x: f64| format!("{:.3}", 1e3 * x);
    let cm3 = |x: f64| format!("{:.3}", 1e6 * x);
    let rows: [MeasureRow; 4] = [
        ("height (mm)", |m| m.height, false),
        ("top Ø (mm)", |m| m.top_diameter, false),
        ("bottom Ø (mm)", |m| m.bottom_diameter, false),
        ("volume (cm³)", |m| m.volume, true),
    ];
    // A face of a single node (a ball's top) has no diameter: a dash, not 0.
    let cell = |m: &ShapeMeasures, f: fn(&ShapeMeasures) -> f64, vol: bool| {
        if vol {
            cm3(f(m))
        } else if f(m) > 0.0 {
            mm(f(m))
        } else {
            "—".into()
        }
    };
    ui.label(egui::RichText::new("Shape (Table 7.1)").strong());
    egui::Grid::new("restore-shape")
        .num_columns(4)
        .striped(true)
        .show(ui, |ui| {
            ui.label("");
            ui.label("observed");
            ui.label("restored");
            ui.label("change");
            ui.end_row();
            for (name, f, vol) in rows {
                ui.label(name);
                ui.label(cell(&t.observed, f, vol));
                if ok {
                    ui.label(cell(&t.restored, f, vol));
                    ui.label(if f(&t.observed) > 0.0 {
                        format!("{:+.2} %", 100.0 * (f(&t.restored) / f(&t.observed) - 1.0))
                    } else {
                        "—".into()
                    });
                } else {
                    ui.label("—");
                    ui.label("—");
                }
                ui.end_row();
            }
        });
    ui.label(egui::RichText::new("Turned upside down, predicted").strong());
    let flipped = |r: &Result<FlippedShape, RestoreError>| match r {
        Ok(f) => Ok(f.measures),
        Err(e) => Err(e.to_string()),
    };
    let (a, b) = (
        flipped(&t.flipped_from_observed),
        if ok {
            flipped(&t.flipped_from_restored)
        } else {
            Err("the restoration did not converge".into())
        },
    );
    egui::Grid::new("restore-flipped")
        .num_columns(3)
        .striped(true)
        .show(ui, |ui| {
            ui.label("");
            ui.label("from observed");
            ui.label("from restored");
            ui.end_row();
            for (name, f, vol) in rows {
                ui.label(name);
                for side in [&a, &b] {
                    ui.label(match side {
                        Ok(m) => cell(m, f, vol),
                        Err(_) => "—".into(),
                    });
                }
                ui.end_row();
            }
        });
    match (&a, &b) {
        (Err(e), Err(f)) if e == f => {
            ui.small(format!("no flipped prediction: {e}"));
        }
        _ => {
            for (which, side) in [("observed", &a), ("restored", &b)] {
                if let Err(e) = side {
                    ui.small(format!("no flipped prediction from the {which} shape: {e}"));
                }
            }
        }
    }
    if let (Ok(a), Ok(b)) = (&a, &b) {
        ui.small(format!(
            "drawn beside the solid (true shape, ×{FLIPPED_SCALE} in size): turned over as predicted from the observed mesh (blue, left) and from the restored mesh (green, right)"
        ));
        ui.small(format!(
            "the restored model predicts the flipped height {:+.2} % from the observed one's",
            100.0 * (b.height / a.height - 1.0)
        ));
    }
}

/// The colour ramp as a bar (low values left).
fn color_bar(ui: &mut egui::Ui, width: f32) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(width, 10.0), egui::Sense::hover());
    let steps = 32;
    for k in 0..steps {
        let x0 = rect.left() + rect.width() * k as f32 / steps as f32;
        let x1 = rect.left() + rect.width() * (k + 1) as f32 / steps as f32;
        let c = ramp(k as f64 / (steps - 1) as f64);
        ui.painter().rect_filled(
            egui::Rect::from_min_max(egui::pos2(x0, rect.top()), egui::pos2(x1, rect.bottom())),
            0.0,
            egui::Color32::from_rgb((c[0] * 255.0) as u8, (c[1] * 255.0) as u8, (c[2] * 255.0) as u8),
        );
    }
}

/// Copies the rectangles [`panel`] kept in egui's memory into [`RestoreLayout`] (logical
/// window pixels; one frame late, like [`super::ui::UiLayout`]).
fn store_layout(
    mut contexts: bevy_egui::EguiContexts,
    window: Single<&Window, With<bevy::window::PrimaryWindow>>,
    bench: Res<Workbench>,
    mut layout: ResMut<RestoreLayout>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let k = ctx.pixels_per_point() / window.scale_factor();
    let r: PanelRects = ctx.data(|d| d.get_temp(rects_id())).unwrap_or_default();
    let lg = |r: Option<egui::Rect>| r.map(|r| Rect::new(r.min.x * k, r.min.y * k, r.max.x * k, r.max.y * k));
    let on = bench.restoration.is_some();
    let next = RestoreLayout {
        play: lg(r.play).filter(|_| on),
        exit: lg(r.exit).filter(|_| on),
        anderson: lg(r.anderson).filter(|_| on),
        start: lg(r.start).filter(|_| !on && bench.solid.is_some()),
    };
    if *layout != next {
        *layout = next;
    }
    Ok(())
}

// ---- the view ----

/// Marks the restored shape's surface.
#[derive(Component)]
pub struct RestoredSurface;

/// Marks the restored shape's surface edges.
#[derive(Component)]
pub struct RestoredEdges;

/// Gizmos of the observed shape's ghost outline and the fixed nodes: drawn in front of the
/// restored shape (which mostly contains the observed one).
#[derive(Default, Reflect, GizmoConfigGroup)]
pub struct GhostGizmos;

/// At most this many fixed nodes are marked in front of the restored shape.
const MAX_FRONT_MARKERS: usize = 12;

/// Colour of the surface before the first run.
/// Colour of the observed shape's ghost outline.
const GHOST: Color = Color::srgba(0.92, 0.96, 1.0, 0.95);

fn setup_view(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    commands.spawn((
        Mesh3d(meshes.add(Mesh::new(
            PrimitiveTopology::TriangleList,
            RenderAssetUsages::default(),
        ))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::WHITE,
            perceptual_roughness: 0.6,
            ..default()
        })),
        Visibility::Hidden,
        RestoredSurface,
    ));
    commands.spawn((
        Mesh3d(meshes.add(Mesh::new(
            PrimitiveTopology::LineList,
            RenderAssetUsages::default(),
        ))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgba(0.05, 0.04, 0.03, 0.35),
            unlit: true,
            alpha_mode: AlphaMode::Blend,
            ..default()
        })),
        Visibility::Hidden,
        RestoredEdges,
    ));
    for which in 0..2 {
        commands.spawn((
            Mesh3d(meshes.add(Mesh::new(
                PrimitiveTopology::TriangleList,
                RenderAssetUsages::default(),
            ))),
            MeshMaterial3d(materials.add(StandardMaterial {
                base_color: Color::WHITE,
                perceptual_roughness: 0.7,
                ..default()
            })),
            Visibility::Hidden,
            FlippedSolid(which),
        ));
    }
}

/// Marks the two small flipped predictions drawn beside the restored shape (0: from the
/// observed, 1: from the restored mesh).
#[derive(Component, Debug, Clone, Copy, PartialEq, Eq)]
pub struct FlippedSolid(pub usize);

/// Scale of the flipped predictions drawn beside the solid.
pub const FLIPPED_SCALE: f64 = 0.3;

/// Colours of the flipped predictions: from the observed (blue), from the restored (green).
const FLIPPED_COLORS: [[f32; 4]; 2] = [[0.50, 0.62, 0.92, 1.0], [0.45, 0.82, 0.50, 1.0]];

/// Where flipped prediction `which` is drawn: `shape` (at true scale) scaled by
/// [`FLIPPED_SCALE`] about its bottom centre and set on the table beside the observed solid,
/// along the opening view's left–right direction (0 on the left: from the observed mesh; 1 on
/// the right: from the restored mesh).
pub fn flipped_drawn_points(observed: &TetMesh3d, shape: &[Point3<f64>], which: usize) -> Vec<Point3<f64>> {
    let (lo, hi) = observed.bounding_box();
    let (flo, fhi) = crate::mesh::bounding_box_3d(shape);
    let s = FLIPPED_SCALE;
    let ext = (hi.x - lo.x).max(hi.y - lo.y);
    let fext = (fhi.x - flo.x).max(fhi.y - flo.y);
    let side = if which == 0 { -1.0 } else { 1.0 };
    // The opening view (OrbitCamera::framing_solid, yaw 0.5) has screen-right along this.
    let right = nalgebra::Vector3::new(0.5f64.cos(), 0.5f64.sin(), 0.0);
    let c = nalgebra::center(&lo, &hi);
    let anchor = Point3::new(c.x, c.y, lo.z) + right * (side * (0.5 * ext + 0.5 * s * fext + 0.06 * ext));
    let base = Point3::new(0.5 * (flo.x + fhi.x), 0.5 * (flo.y + fhi.y), flo.z);
    shape.iter().map(|p| anchor + (p - base) * s).collect()
}

/// The flipped predictions of the last converged run, if both were made.
fn flipped_pair(mode: &RestoreMode) -> Option<[&FlippedShape; 2]> {
    let run = mode.run.as_ref().filter(|r| r.result.converged)?;
    let t = run.table.as_ref().ok()?;
    match (&t.flipped_from_observed, &t.flipped_from_restored) {
        (Ok(a), Ok(b)) => Some([a, b]),
        _ => None,
    }
}

/// Draws the two flipped predictions beside the restored shape while the mode shows a
/// converged run that has both.
fn sync_flipped(
    bench: Res<Workbench>,
    mut last: Local<Option<(u64, u64)>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut solids: Query<(&FlippedSolid, &Mesh3d, &mut Visibility)>,
) {
    let pair = bench
        .restoration
        .as_ref()
        .and_then(|m| flipped_pair(m).map(|p| (m, p)));
    let Some((mode, pair)) = pair else {
        *last = None;
        for (_, _, mut v) in &mut solids {
            v.set_if_neq(Visibility::Hidden);
        }
        return;
    };
    let key = (bench.revision, mode.revision);
    if *last != Some(key) {
        *last = Some(key);
        for (which, h, _) in &solids {
            let Some(shape) = pair.get(which.0) else {
                continue;
            };
            let pts = flipped_drawn_points(&mode.mesh, &shape.vertices, which.0);
            let colors = vec![FLIPPED_COLORS[which.0.min(1)]; pts.len()];
            if let Some(mut m) = meshes.get_mut(&h.0) {
                *m = restored_surface_mesh(&mode.mesh, &pts, &colors);
            }
        }
    }
    for (_, _, mut v) in &mut solids {
        v.set_if_neq(Visibility::Visible);
    }
}

/// The lit, flat-shaded surface of `mesh` at `pts`, coloured per node.
pub fn restored_surface_mesh(mesh: &TetMesh3d, pts: &[Point3<f64>], colors: &[[f32; 4]]) -> Mesh {
    let tris = mesh.surface_triangles();
    let (mut pos, mut nrm, mut col) = (
        Vec::with_capacity(3 * tris.len()),
        Vec::with_capacity(3 * tris.len()),
        Vec::with_capacity(3 * tris.len()),
    );
    for t in tris {
        let [a, b, c] = [pts[t[0]], pts[t[1]], pts[t[2]]];
        let n = (b - a).cross(&(c - a));
        let n = n / n.norm().max(f64::MIN_POSITIVE);
        for &k in t {
            pos.push([pts[k].x as f32, pts[k].y as f32, pts[k].z as f32]);
            nrm.push([n.x as f32, n.y as f32, n.z as f32]);
            col.push(colors[k]);
        }
    }
    let idx: Vec<u32> = (0..pos.len() as u32).collect();
    Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, pos)
        .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, nrm)
        .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, col)
        .with_inserted_indices(Indices::U32(idx))
}

/// Colours of the restored shape at morph position `t`: |Δ(t)| over the run's largest |Δ|.
pub fn restored_colors(mode: &RestoreMode, t: f64) -> Vec<[f32; 4]> {
    match &mode.run {
        None => vec![PLAIN; mode.mesh.num_vertices()],
        Some(run) => {
            let span = run.max_delta.max(f64::MIN_POSITIVE);
            mode.delta_magnitude(t).iter().map(|x| ramp(x / span)).collect()
        }
    }
}

type RestoredSurfaceQuery<'w, 's> = Query<
    'w,
    's,
    (&'static Mesh3d, &'static mut Visibility),
    (With<RestoredSurface>, Without<RestoredEdges>),
>;
type RestoredEdgesQuery<'w, 's> = Query<
    'w,
    's,
    (&'static Mesh3d, &'static mut Visibility),
    (With<RestoredEdges>, Without<RestoredSurface>),
>;
type SolidEntitiesQuery<'w, 's> = Query<
    'w,
    's,
    &'static mut Visibility,
    (
        Or<(With<SolidSurface>, With<SolidEdges>, With<SolidGhost>)>,
        Without<RestoredSurface>,
        Without<RestoredEdges>,
    ),
>;

/// Draws the restored shape at the morph position while the mode is on (and hides the solid
/// view's sag surface, edges and ghost, which [`super::solid_view::sync_solid`] shows).
fn sync_restored(
    bench: Res<Workbench>,
    mut last: Local<Option<(u64, u64, u64, u64)>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut surface: RestoredSurfaceQuery,
    mut edges: RestoredEdgesQuery,
    mut solid: SolidEntitiesQuery,
) {
    let (Some(mode), Some(settings), Some(solid_scene)) =
        (&bench.restoration, bench.scene.restoration, &bench.scene.solid)
    else {
        *last = None;
        for (_, mut v) in surface.iter_mut() {
            v.set_if_neq(Visibility::Hidden);
        }
        for (_, mut v) in edges.iter_mut() {
            v.set_if_neq(Visibility::Hidden);
        }
        return;
    };
    for mut v in &mut solid {
        v.set_if_neq(Visibility::Hidden);
    }
    let key = (
        bench.revision,
        mode.revision,
        settings.shown.to_bits(),
        solid_scene.exaggeration.to_bits(),
    );
    if *last != Some(key) {
        *last = Some(key);
        let pts = mode.morph_points(settings.shown, solid_scene.exaggeration);
        let colors = restored_colors(mode, settings.shown);
        for (h, _) in &surface {
            if let Some(mut m) = meshes.get_mut(&h.0) {
                *m = restored_surface_mesh(&mode.mesh, &pts, &colors);
            }
        }
        for (h, _) in &edges {
            if let Some(mut m) = meshes.get_mut(&h.0) {
                *m = surface_edge_mesh(&mode.mesh, &pts);
            }
        }
    }
    for (_, mut v) in &mut surface {
        v.set_if_neq(Visibility::Visible);
    }
    let show_edges = if bench.scene.view.show_edges {
        Visibility::Visible
    } else {
        Visibility::Hidden
    };
    for (_, mut v) in &mut edges {
        v.set_if_neq(show_edges);
    }
}

/// The observed shape's surface edges with their two faces, the faces' outward normals and
/// centres (for the ghost outline), cached per mesh.
#[derive(Default)]
struct GhostCache {
    key: Option<(u64, usize)>,
    edges: Vec<([usize; 2], [usize; 2])>,
    normals: Vec<Vec3>,
    centres: Vec<Vec3>,
    pts: Vec<Vec3>,
}

impl GhostCache {
    fn build(mesh: &TetMesh3d) -> Self {
        let v: Vec<Vec3> = mesh
            .vertices()
            .iter()
            .map(|p| Vec3::new(p.x as f32, p.y as f32, p.z as f32))
            .collect();
        let tris = mesh.surface_triangles();
        let mut normals = Vec::with_capacity(tris.len());
        let mut centres = Vec::with_capacity(tris.len());
        let mut by_edge: std::collections::HashMap<[usize; 2], Vec<usize>> = Default::default();
        for (f, t) in tris.iter().enumerate() {
            let [a, b, c] = [v[t[0]], v[t[1]], v[t[2]]];
            normals.push((b - a).cross(c - a).normalize_or_zero());
            centres.push((a + b + c) / 3.0);
            for k in 0..3 {
                let (p, q) = (t[k], t[(k + 1) % 3]);
                by_edge.entry([p.min(q), p.max(q)]).or_default().push(f);
            }
        }
        let mut edges: Vec<([usize; 2], [usize; 2])> = by_edge
            .into_iter()
            .map(|(e, fs)| (e, [fs[0], *fs.get(1).unwrap_or(&fs[0])]))
            .collect();
        edges.sort_unstable_by_key(|e| e.0);
        Self {
            key: None,
            edges,
            normals,
            centres,
            pts: v,
        }
    }
}

/// The ghost: the observed shape's silhouette (seen from the camera) and its sharp edges
/// (faces meeting at more than 35°), and the fixed nodes, in front of everything.
fn draw_ghost(
    bench: Res<Workbench>,
    orbit: Option<Res<OrbitCamera>>,
    mut cache: Local<GhostCache>,
    mut gizmos: Gizmos<GhostGizmos>,
) {
    let (Some(mode), Some(orbit)) = (&bench.restoration, orbit) else {
        return;
    };
    let key = (bench.revision, mode.mesh.num_vertices());
    if cache.key != Some(key) {
        *cache = GhostCache::build(&mode.mesh);
        cache.key = Some(key);
    }
    let eye = orbit.transform().translation;
    let front: Vec<bool> = cache
        .normals
        .iter()
        .zip(&cache.centres)
        .map(|(n, c)| n.dot(eye - *c) > 0.0)
        .collect();
    let sharp = 35f32.to_radians().cos();
    for (e, [f, g]) in &cache.edges {
        let silhouette = front[*f] != front[*g];
        let crease = cache.normals[*f].dot(cache.normals[*g]) < sharp && (front[*f] || front[*g]);
        if silhouette || crease {
            gizmos.line(cache.pts[e[0]], cache.pts[e[1]], GHOST);
        }
    }
    let (lo, hi) = mode.mesh.bounding_box();
    let size = (hi - lo).norm() as f32;
    // A few fixed nodes (a ball on its facet, hidden under it) are marked in front; a fixed
    // base of many nodes keeps the solid view's small depth-tested dots.
    if mode.fixed.len() <= MAX_FRONT_MARKERS {
        for &k in &mode.fixed {
            if let Some(p) = cache.pts.get(k) {
                gizmos.sphere(Isometry3d::from_translation(*p), 0.012 * size, FIXED);
            }
        }
    }
}

/// The mode's view (the restored surface, the ghost) and its layout record; needs the
/// render and egui plugins.
pub fn view_plugin(app: &mut App) {
    app.insert_gizmo_config(
        GhostGizmos,
        GizmoConfig {
            depth_bias: -1.0,
            line: GizmoLineConfig {
                width: 2.0,
                ..default()
            },
            ..default()
        },
    )
    .init_resource::<RestoreLayout>()
    .add_systems(Startup, setup_view)
    .add_systems(
        Update,
        (sync_restored, sync_flipped, draw_ghost).after(super::solid_view::sync_solid),
    )
    .add_systems(bevy_egui::EguiPrimaryContextPass, store_layout);
}
