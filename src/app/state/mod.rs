//! Workbench state as plain data, and the messages that change it. Nothing here draws, so it
//! is tested headless with `MinimalPlugins`. Expensive work (engine preprocessing, grasp
//! maps) runs as [`BackgroundTask`]s polled each frame.

use std::path::PathBuf;
use std::sync::Arc;

use bevy::prelude::*;
use nalgebra::Point2;

use crate::app::modes::Mode;
mod command;
mod open;

pub use command::WorkbenchCommand;

use crate::app::planning::Planning;
use crate::app::solid_bench::SolidBench;
use crate::app::tasks::{BackgroundTask, JobError, LatestJob, flatten};
use crate::contact2d::{AreaSqueeze, AreaSqueezeParams, AreaSqueezeResult};
use crate::grasp::{EngineKind, GraspMap, GraspTest, IndependentSegments, SqueezeSolver};
use crate::mesh::{BoundaryPicker, MeshInfo, TriMesh2d};
use crate::scene::{ColorMode, FingerContact, ObjectSource, PlanningScene, Scene};

/// Seconds for a full squeeze (depth 0 → ρ) when playing.
pub const PLAY_SECONDS: f64 = 2.5;

/// The object on the bench, the grasp under study and what the UI shows about it.
#[derive(Resource)]
pub struct Workbench {
    /// Everything a scene file stores.
    pub scene: Scene,
    /// The object's mesh.
    pub mesh: Arc<TriMesh2d>,
    /// Nearest-boundary-node queries for clicks.
    pub picker: BoundaryPicker,
    /// Where the object came from (a file path or the built-in name).
    pub source: String,
    /// Statistics shown in the side panel.
    pub info: MeshInfo,
    /// The squeeze engine for the current mesh and material, once its preprocessing is done.
    pub solver: Option<Arc<SqueezeSolver>>,
    /// The ρ-squeeze test at the full depth ρ.
    pub full: Option<GraspTest>,
    /// Δ at the full depth.
    pub full_displacement: Vec<f64>,
    /// The test at the current depth (fraction `scene.depth` of ρ).
    pub current: Option<GraspTest>,
    /// Δ at the current depth (true scale; the view multiplies by the deformation scale).
    pub displacement: Vec<f64>,
    /// The graspable map of the outer loop, when computed.
    pub map: Option<GraspMap>,
    /// Its maximum independent segments.
    pub segments: Option<IndependentSegments>,
    /// The map cell under the pointer: shown as a placement on the object.
    pub hover: Option<(usize, usize)>,
    /// Whether the depth animates.
    pub playing: bool,
    /// Which finger a click on the boundary places next (0 = still, 1 = moving).
    pub next_finger: usize,
    /// The area-contact squeeze (Chapter 5) when the scene uses round fingertips.
    pub area: Option<AreaRun>,
    /// The planning mode (Chapter 8), when active.
    pub planning: Option<Planning>,
    /// The 3D object (a scene with [`Scene::solid`]): while it is set, the view and the panels
    /// show the solid and its sag, and the 2D fields above are idle.
    pub solid: Option<SolidBench>,
    /// The last error, shown in the UI until dismissed.
    pub error: Option<String>,
    /// Recently opened files, newest first.
    pub recent: Vec<PathBuf>,
    /// Bumped when the mesh changes (the view rebuilds its geometry).
    pub revision: u64,
    /// Bumped when the deformation or the verdict changes (the view updates positions).
    pub shape_revision: u64,
    /// The 2D engine's preprocessing; inputs that change while it runs queue one more (so
    /// dragging a material value runs at most one preprocessing at a time).
    solver_job: LatestJob<SolverInputs, Result<SqueezeSolver, String>>,
    map_task: Option<BackgroundTask<Result<GraspMap, crate::grasp::GraspError>>>,
    area_task: Option<BackgroundTask<Result<AreaRun, String>>>,
    /// A solid file being read (and a surface meshed) in the background, with the scene it
    /// goes into and the path it came from.
    opening: Option<Opening>,
    /// The mode to enter once this frame's commands are applied (a new object, a mode that
    /// started or stopped): [`sync_mode`] passes it to `NextState<Mode>`.
    pub mode_request: Option<Mode>,
    /// A surface that the uniform lattice could not mesh (or that needs repair): the scene and
    /// path to open it with the graded mesher, offered by the error banner.
    pub retry_graded: Option<(Scene, PathBuf)>,
    squeeze_dirty: bool,
    map_dirty: bool,
    area_dirty: bool,
}

/// A solid being read or meshed in the background, the scene it goes into, and its path.
type Opening = (
    BackgroundTask<Result<crate::io::PlacedSolid, crate::scene::SceneError>>,
    Scene,
    PathBuf,
);

/// A finished area-contact squeeze with the displacement field of every recorded state.
#[derive(Debug, Clone)]
pub struct AreaRun {
    pub result: AreaSqueezeResult,
    /// Δ of each recorded state (same order as `result.states`).
    pub fields: Vec<Vec<f64>>,
    /// Tip centres at depth 0 and the moving finger's unit direction.
    pub centres: [Point2<f64>; 2],
    pub dir: nalgebra::Vector2<f64>,
    pub radius: f64,
    /// The target depth (m): ρ times the finger distance.
    pub target: f64,
}

impl AreaRun {
    /// Index of the recorded state shown at depth `d`.
    pub fn index_at(&self, d: f64) -> usize {
        self.result
            .states
            .partition_point(|s| s.depth <= d)
            .saturating_sub(1)
    }

    /// Tip centre of finger 1 or 2 at depth d.
    pub fn centre(&self, finger: u8, d: f64) -> Point2<f64> {
        if finger == 1 {
            self.centres[0]
        } else {
            self.centres[1] + self.dir * d
        }
    }
}

/// What the 2D engine is prepared from: the mesh, the material, the engine.
type SolverInputs = (Arc<TriMesh2d>, crate::fem::Material, EngineKind);

/// The background preprocessing of the 2D engine.
fn solver_job() -> LatestJob<SolverInputs, Result<SqueezeSolver, String>> {
    LatestJob::new(
        |(_, _, kind): &SolverInputs| {
            match kind {
                EngineKind::Compliance => "preparing the compliance engine",
                EngineKind::Spectral => "dense spectral decomposition (slow for large meshes)",
                EngineKind::Bem => "assembling and factorizing the boundary-element system",
            }
            .to_string()
        },
        |(mesh, material, kind): SolverInputs, _p| {
            let solver = SqueezeSolver::new(mesh, &material, kind).map_err(|e| e.to_string())?;
            // The plate shows whole fields: build the interior part here, off the UI thread.
            solver.prepare_interior();
            Ok(solver)
        },
    )
}

impl Workbench {
    /// A workbench on `scene` (its mesh already resolved).
    pub fn new(scene: Scene, mesh: TriMesh2d, source: impl Into<String>) -> Self {
        let mut b = Self {
            info: MeshInfo::of(&mesh),
            picker: BoundaryPicker::new(&mesh),
            mesh: Arc::new(mesh),
            source: source.into(),
            scene,
            solver: None,
            full: None,
            full_displacement: Vec::new(),
            current: None,
            displacement: Vec::new(),
            map: None,
            segments: None,
            hover: None,
            playing: false,
            next_finger: 0,
            planning: None,
            solid: None,
            error: None,
            recent: Vec::new(),
            revision: 0,
            shape_revision: 0,
            solver_job: solver_job(),
            map_task: None,
            area: None,
            area_task: None,
            opening: None,
            retry_graded: None,
            mode_request: None,
            squeeze_dirty: true,
            map_dirty: true,
            area_dirty: true,
        };
        b.start_solver();
        if let Some(p) = b.scene.planning {
            b.start_planning(p);
        }
        b
    }

    /// Enters the planning mode and starts planning (in the background).
    fn start_planning(&mut self, settings: PlanningScene) {
        if let Some(t) = self.planning.as_ref().and_then(|p| p.task.as_ref()) {
            t.cancel();
        }
        let fingers = self.placement();
        match Planning::start(
            settings,
            self.mesh.clone(),
            self.scene.material,
            self.scene.mu,
            self.scene.radius,
            fingers,
        ) {
            Ok(p) => {
                self.scene.planning = Some(settings);
                self.planning = Some(p);
                self.playing = false;
            }
            Err(e) => {
                self.error = Some(e);
                self.planning = None;
                self.scene.planning = None;
            }
        }
        self.shape_revision += 1;
    }

    /// Shows the planned state at the current execution point (solids deform the plate).
    fn sync_planning(&mut self) {
        if let Some(p) = &self.planning {
            self.scene.planning = Some(p.settings);
            if let Some(u) = p.solid_displacement() {
                self.displacement = u;
            }
        }
        self.shape_revision += 1;
    }

    /// The built-in default scene.
    pub fn default_scene() -> Self {
        let scene = Scene::default();
        let mesh = scene.resolve_mesh().expect("the default scene resolves");
        Self::new(scene, mesh, "built-in: lobed solid")
    }

    /// Labels and progress (0–1) of the running background tasks.
    pub fn tasks(&self) -> Vec<(String, f64)> {
        let mut t = Vec::new();
        if let Some((o, _, _)) = &self.opening {
            // The step it is in ("meshing the surface", …), as the task counts them.
            let stage = o.progress.stage();
            let label = if stage.is_empty() {
                o.label.clone()
            } else {
                format!("{}: {stage}", o.label)
            };
            t.push((label, o.progress.fraction()));
        }
        if let Some(s) = self.solver_job.status() {
            t.push(s);
        }
        if let Some(m) = &self.map_task {
            t.push((m.label.clone(), m.progress.fraction()));
        }
        if let Some(a) = &self.area_task {
            t.push((a.label.clone(), a.progress.fraction()));
        }
        if let Some(p) = self.planning.as_ref().and_then(|p| p.task.as_ref()) {
            t.push((p.label.clone(), p.progress.fraction()));
        }
        if let Some(s) = self.solid.as_ref().and_then(|s| s.task()) {
            t.push(s);
        }
        t
    }

    /// True when no background work is pending and the displayed state is up to date.
    pub fn is_idle(&self) -> bool {
        if self.opening.is_some() {
            return false;
        }
        if let Some(s) = &self.solid {
            return s.is_idle();
        }
        !self.solver_job.is_running()
            && self.map_task.is_none()
            && self.area_task.is_none()
            && !(self.scene.contact == FingerContact::Area && self.area_dirty)
            && !self.squeeze_dirty
            && !(self.scene.view.show_map && self.map_dirty)
            && self
                .planning
                .as_ref()
                .is_none_or(|p| p.task.is_none() && p.reveal >= 1.0)
    }

    fn start_solver(&mut self) {
        if self.solid.is_some() {
            // The 2D engine is idle while a solid is on the bench.
            return;
        }
        self.solver = None;
        self.squeeze_dirty = true;
        self.map_dirty = true;
        self.map = None;
        self.segments = None;
        self.solver_job
            .request((self.mesh.clone(), self.scene.material, self.scene.engine));
    }

    fn invalidate_map(&mut self) {
        if let Some(t) = self.map_task.take() {
            t.cancel();
        }
        self.map = None;
        self.segments = None;
        self.hover = None;
        self.map_dirty = true;
    }

    /// Places the next finger at the boundary node nearest to `p` of the undeformed object
    /// (alternating still, moving).
    pub fn place_at(&mut self, p: Point2<f64>) {
        if let Some((node, _)) = self.picker.nearest_node(p) {
            self.place_node(node);
        }
    }

    /// Places the next finger (alternating still, moving) on boundary node `node`.
    pub fn place_node(&mut self, node: usize) {
        if self.mesh.boundary_position(node).is_none() {
            self.error = Some(format!("node {node} is not on the boundary"));
            return;
        }
        self.set_finger(self.next_finger, node);
        self.next_finger = 1 - self.next_finger;
    }

    /// Puts finger `which` (0 still, 1 moving) on `node`.
    pub fn set_finger(&mut self, which: usize, node: usize) {
        if self.mesh.boundary_position(node).is_none() || which > 1 {
            self.error = Some(format!("node {node} is not on the boundary"));
            return;
        }
        let mut f = self.scene.fingers.unwrap_or([node, node]);
        f[which] = node;
        if self.scene.fingers.is_none() {
            // First finger only: the other one is placed by the next click.
            f[1 - which] = usize::MAX;
        }
        self.scene.fingers = Some(f);
        self.squeeze_dirty = true;
    }

    /// The finger nodes if both are placed on distinct nodes.
    pub fn placement(&self) -> Option<[usize; 2]> {
        self.scene
            .fingers
            .filter(|f| f[0] != f[1] && f.iter().all(|&n| n < self.mesh.num_vertices()))
    }

    fn set_checked(&mut self, what: &str, ok: bool, apply: impl FnOnce(&mut Self)) {
        if ok {
            apply(self);
        } else {
            self.error = Some(format!("invalid {what}"));
        }
    }

    /// Applies one command.
    pub fn apply(&mut self, c: &WorkbenchCommand) {
        match c {
            WorkbenchCommand::Open(path) => self.open(path),
            WorkbenchCommand::SaveScene(path) => match self.scene.save(path) {
                Ok(()) => self.remember(path),
                Err(e) => self.error = Some(format!("cannot save the scene: {e}")),
            },
            WorkbenchCommand::PlaceAt(p) => self.place_at(*p),
            WorkbenchCommand::PlaceNode(node) => self.place_node(*node),
            WorkbenchCommand::SetFinger { which, node } => self.set_finger(*which, *node),
            WorkbenchCommand::SwapFingers => {
                if let Some(f) = self.scene.fingers.as_mut() {
                    f.swap(0, 1);
                    self.squeeze_dirty = true;
                }
            }
            WorkbenchCommand::SetMu(mu) => {
                let ok = crate::grasp::check_mu(*mu).is_ok();
                self.set_checked(&format!("friction coefficient μ = {mu}"), ok, |b| {
                    b.scene.mu = *mu;
                    b.squeeze_dirty = true;
                    b.invalidate_map();
                })
            }
            WorkbenchCommand::SetRho(rho) => {
                let ok = crate::grasp::check_rho(*rho).is_ok();
                self.set_checked(&format!("squeeze depth ρ = {rho}"), ok, |b| {
                    b.scene.rho = *rho;
                    b.squeeze_dirty = true;
                    b.invalidate_map();
                })
            }
            WorkbenchCommand::SetMaterial(m) => match m.validate() {
                Ok(()) => {
                    self.scene.material = *m;
                    self.invalidate_map();
                    self.start_solver();
                }
                Err(e) => self.error = Some(e.to_string()),
            },
            WorkbenchCommand::SetEngine(k) => {
                if self.scene.engine != *k {
                    self.scene.engine = *k;
                    self.start_solver();
                }
            }
            WorkbenchCommand::SetDepth(t) => {
                let ok = (0.0..=1.0).contains(t);
                self.set_checked(&format!("depth fraction {t}"), ok, |b| {
                    b.scene.depth = *t;
                    b.update_current();
                })
            }
            WorkbenchCommand::SetPlaying(p) => self.playing = *p,
            WorkbenchCommand::SetFingerContact(c) => {
                if self.scene.contact != *c {
                    self.scene.contact = *c;
                    self.area = None;
                    self.area_dirty = true;
                    self.squeeze_dirty = true;
                }
            }
            WorkbenchCommand::SetRadius(r) => {
                let ok = r.is_finite() && *r > 0.0;
                self.set_checked(&format!("fingertip radius {r}"), ok, |b| {
                    b.scene.radius = *r;
                    b.area = None;
                    b.area_dirty = true;
                })
            }
            WorkbenchCommand::SetColor(c) => {
                self.scene.view.color = *c;
                self.shape_revision += 1;
                if let Some(solid) = self.solid.as_mut() {
                    solid.shape_revision += 1;
                }
            }
            WorkbenchCommand::SetScale(s) => {
                let ok = s.is_finite() && *s > 0.0;
                self.set_checked(&format!("deformation scale {s}"), ok, |b| {
                    b.scene.view.deformation_scale = *s;
                    b.shape_revision += 1;
                })
            }
            WorkbenchCommand::SetShowEdges(on) => self.scene.view.show_edges = *on,
            WorkbenchCommand::SetShowMap(on) => self.scene.view.show_map = *on,
            WorkbenchCommand::HoverCell(c) => self.hover = *c,
            WorkbenchCommand::PickCell(i, j) => {
                if let Some(map) = &self.map
                    && *i < map.len()
                    && *j < map.len()
                    && i != j
                {
                    self.scene.fingers = Some([map.nodes[*i], map.nodes[*j]]);
                    self.squeeze_dirty = true;
                }
            }
            WorkbenchCommand::StartPlanning(target) => {
                let mut settings = self.scene.planning.unwrap_or(PlanningScene {
                    target: *target,
                    seed: 1,
                    biased: false,
                    t: 0.0,
                });
                settings.target = *target;
                settings.t = 0.0;
                self.start_planning(settings);
            }
            WorkbenchCommand::SetPlanSeed(seed) => {
                if let Some(mut s) = self.scene.planning {
                    s.seed = *seed;
                    s.t = 0.0;
                    self.start_planning(s);
                }
            }
            WorkbenchCommand::SetPlanBiased(on) => {
                if let Some(mut s) = self.scene.planning {
                    s.biased = *on;
                    s.t = 0.0;
                    self.start_planning(s);
                }
            }
            WorkbenchCommand::SetPlanT(t) => {
                let ok = (0.0..=1.0).contains(t);
                self.set_checked(&format!("path fraction {t}"), ok, |b| {
                    if let Some(p) = b.planning.as_mut() {
                        p.settings.t = *t;
                        p.playing = false;
                    }
                    b.sync_planning();
                })
            }
            WorkbenchCommand::SetPlanPlaying(on) => {
                if let Some(p) = self.planning.as_mut() {
                    if *on && p.settings.t >= 1.0 {
                        p.settings.t = 0.0;
                    }
                    p.playing = *on;
                }
            }
            WorkbenchCommand::ExitPlanning => {
                if let Some(t) = self.planning.take().and_then(|p| p.task) {
                    t.cancel();
                }
                self.scene.planning = None;
                self.squeeze_dirty = true;
                self.area_dirty = true;
                self.shape_revision += 1;
            }
            WorkbenchCommand::CancelTasks => {
                if let Some(s) = self.solid.as_mut() {
                    s.cancel();
                }
                if let Some((t, _, _)) = self.opening.take() {
                    t.cancel();
                }
                if let Some(t) = self.map_task.take() {
                    t.cancel();
                }
                if let Some(t) = self.planning.as_ref().and_then(|p| p.task.as_ref()) {
                    t.cancel();
                }
                self.map_dirty = false;
                self.scene.view.show_map = false;
            }
            WorkbenchCommand::DismissError => {
                self.error = None;
                self.retry_graded = None;
            }
            WorkbenchCommand::OpenGraded => {
                if let Some((scene, path)) = self.retry_graded.take() {
                    self.error = None;
                    if let Err(e) = self.open_solid(&path, Some(scene)) {
                        self.error = Some(format!("cannot open {}: {e}", path.display()));
                    }
                }
            }
            WorkbenchCommand::SetSolidMaterial(m) => {
                use crate::fem::ElasticMaterial;
                match (m.validate(), self.scene.solid.as_mut(), self.solid.as_mut()) {
                    (Err(e), _, _) => self.error = Some(e.to_string()),
                    (Ok(()), Some(settings), Some(solid)) => {
                        settings.material = *m;
                        solid.solve(*m);
                    }
                    _ => {}
                }
            }
            WorkbenchCommand::SetSolidPlacement { unit, up, mesher } => {
                // A file read in another unit or with another up axis: opened anew (in the
                // background; the solid on the bench stays until it is ready).
                let reopen = match self.scene.solid.as_ref().map(|s| &s.object) {
                    Some(ObjectSource::File(path)) => {
                        let path = path.clone();
                        let mut scene = self.scene.clone();
                        if let Some(s) = scene.solid.as_mut() {
                            s.unit = *unit;
                            s.up = *up;
                            s.mesher = *mesher;
                        }
                        Some((path, scene))
                    }
                    _ => None,
                };
                match reopen {
                    Some((path, scene)) => {
                        if let Err(e) = self.open_solid(&path, Some(scene)) {
                            self.error = Some(format!("cannot open {}: {e}", path.display()));
                        }
                    }
                    None => {
                        self.error = Some("the unit and up axis apply to a solid read from a file".into())
                    }
                }
            }
            WorkbenchCommand::SetExaggeration(x) => {
                let ok = x.is_finite() && *x > 0.0;
                self.set_checked(&format!("exaggeration {x}"), ok, |b| {
                    if let (Some(settings), Some(solid)) = (b.scene.solid.as_mut(), b.solid.as_mut()) {
                        settings.exaggeration = *x;
                        solid.shape_revision += 1;
                    }
                })
            }
            WorkbenchCommand::MoveSolidPick { index, node } => {
                if let Some(solid) = self.solid.as_mut()
                    && let Err(e) = solid.move_pick(*index, *node)
                {
                    self.error = Some(e);
                }
            }
            WorkbenchCommand::SetClip(clip) => {
                let ok = clip.is_none_or(|c| c.unit_normal().is_some());
                self.set_checked(&format!("clipping plane {clip:?}"), ok, |b| {
                    if let (Some(settings), Some(solid)) = (b.scene.solid.as_mut(), b.solid.as_mut()) {
                        settings.clip = *clip;
                        solid.shape_revision += 1;
                    }
                })
            }
            WorkbenchCommand::PickSolidNode(node) => {
                if let Some(solid) = self.solid.as_mut()
                    && let Err(e) = solid.pick(*node)
                {
                    self.error = Some(e);
                }
            }
            // The comparison with a measurement acts on these (a plugin of its own).
            WorkbenchCommand::LoadMeasurement(_)
            | WorkbenchCommand::ClearMeasurement
            | WorkbenchCommand::FitPoisson
            | WorkbenchCommand::ApplyFittedPoisson => {}
        }
    }

    /// Collects finished background work and starts what is needed; recomputes the squeeze.
    pub fn step(&mut self) {
        self.poll_opening();
        if let Some(s) = self.solid.as_mut()
            && let Err(e) = s.poll()
        {
            self.error = Some(format!("gravity solve failed: {e}"));
        }
        if let Some(p) = self.planning.as_mut() {
            match p.poll() {
                Ok(true) => self.sync_planning(),
                Ok(false) => {
                    if p.task.is_some() {
                        self.shape_revision += 1;
                    }
                }
                Err(e) => {
                    self.error = Some(match e {
                        JobError::Failed(crate::plan::PlanError::Cancelled) => {
                            "planning cancelled".to_string()
                        }
                        e => format!("planning failed: {e}"),
                    });
                    self.planning = None;
                    self.scene.planning = None;
                }
            }
        }
        if let Some(r) = self.solver_job.poll() {
            match flatten(r) {
                Ok(s) => {
                    self.solver = Some(Arc::new(s));
                    self.squeeze_dirty = true;
                }
                Err(e) => self.error = Some(format!("engine preprocessing failed: {e}")),
            }
        }
        if let Some(t) = self.map_task.as_mut()
            && let Some(r) = t.poll()
        {
            self.map_task = None;
            match flatten(r) {
                Ok(m) => {
                    self.segments = m.independent_segments();
                    self.map = Some(m);
                    self.map_dirty = false;
                }
                Err(JobError::Failed(crate::grasp::GraspError::Cancelled)) => {}
                Err(e) => self.error = Some(format!("grasp map failed: {e}")),
            }
        }
        if let Some(t) = self.area_task.as_mut()
            && let Some(r) = t.poll()
        {
            self.area_task = None;
            match flatten(r) {
                Ok(run) => {
                    self.area = Some(run);
                    self.update_current();
                }
                Err(e) => self.error = Some(format!("area-contact squeeze failed: {e}")),
            }
        }
        if self.squeeze_dirty && self.solver.is_some() {
            self.recompute_squeeze();
        }
        if self.scene.contact == FingerContact::Area && self.area_dirty && self.area_task.is_none() {
            self.start_area();
        }
        if self.scene.view.show_map
            && self.map_dirty
            && self.map_task.is_none()
            && let Some(solver) = self.solver.clone()
        {
            let (rho, mu) = (self.scene.rho, self.scene.mu);
            self.map_task = Some(BackgroundTask::spawn("graspable-region map", move |p| {
                solver.grasp_map(0, rho, mu, Some(p))
            }));
        }
    }

    /// Solves the full squeeze for the current placement (O(1) + O(n) with the compliance
    /// engine) and the state at the current depth.
    pub fn recompute_squeeze(&mut self) {
        self.squeeze_dirty = false;
        self.area_dirty = true;
        self.area = None;
        let (Some(solver), Some([s, m])) = (self.solver.clone(), self.placement()) else {
            self.full = None;
            self.current = None;
            self.displacement.clear();
            self.shape_revision += 1;
            return;
        };
        match solver.grasp_test(s, m, self.scene.rho, self.scene.mu) {
            Ok(t) => {
                self.full_displacement = solver.displacement(&t.squeeze);
                self.full = Some(t);
                self.update_current();
            }
            Err(e) => {
                self.error = Some(e.to_string());
                self.full = None;
                self.current = None;
            }
        }
    }

    fn start_area(&mut self) {
        let (Some(solver), Some([s, m])) = (self.solver.clone(), self.placement()) else {
            return;
        };
        self.area_dirty = false;
        let v = self.mesh.vertices();
        let target = self.scene.rho * (v[s] - v[m]).norm();
        let params = AreaSqueezeParams {
            still: s,
            moving: m,
            radius: self.scene.radius,
            mu: self.scene.mu,
            depth: target,
            step: None,
            tolerance: None,
            newton_iterations: None,
        };
        self.area_task = Some(BackgroundTask::spawn(
            "area-contact squeeze (events)",
            move |_p| {
                let sq = AreaSqueeze::new(&solver, params).map_err(|e| e.to_string())?;
                let result = sq.run().map_err(|e| e.to_string())?;
                let fields = result
                    .states
                    .iter()
                    .map(|st| sq.field(st))
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|e| e.to_string())?;
                Ok(AreaRun {
                    centres: [sq.centre(1, 0.0), sq.centre(2, 0.0)],
                    dir: (sq.centre(2, 1.0) - sq.centre(2, 0.0)),
                    radius: sq.radius(),
                    target,
                    result,
                    fields,
                })
            },
        ));
    }

    /// The state at the current depth: everything scales with the depth (Cor. 1).
    fn update_current(&mut self) {
        if self.planning.is_some() {
            self.sync_planning();
            return;
        }
        if self.scene.contact == FingerContact::Area {
            if let Some(run) = &self.area {
                let i = run.index_at(self.scene.depth * run.target);
                self.displacement.clone_from(&run.fields[i]);
            }
            self.shape_revision += 1;
            return;
        }
        if let (Some(solver), Some(full)) = (&self.solver, &self.full) {
            let t = self.scene.depth;
            self.current = Some(solver.test_squeeze(full.squeeze.scaled(t), full.half_angle));
            self.displacement.clear();
            self.displacement
                .extend(self.full_displacement.iter().map(|u| u * t));
        }
        self.shape_revision += 1;
    }

    /// Advances the depth animation by `dt` seconds.
    pub fn advance(&mut self, dt: f64) {
        if self.planning.as_mut().is_some_and(|p| p.advance(dt)) {
            self.sync_planning();
        }
        if !self.playing {
            return;
        }
        let mut t = self.scene.depth + dt / PLAY_SECONDS;
        if t >= 1.0 {
            t = 1.0;
            self.playing = false;
        }
        self.scene.depth = t;
        self.update_current();
    }

    /// Per-vertex scalar for the colour mode (None for plain colour).
    pub fn vertex_field(&self) -> Option<Vec<f64>> {
        let n = self.mesh.num_vertices();
        if self.displacement.len() != 2 * n {
            return None;
        }
        match self.scene.view.color {
            ColorMode::Plain => None,
            ColorMode::Displacement => Some(
                self.displacement
                    .chunks(2)
                    .map(|c| (c[0] * c[0] + c[1] * c[1]).sqrt())
                    .collect(),
            ),
            ColorMode::StrainEnergy => {
                let sed =
                    crate::fem::strain_energy_density(&*self.mesh, &self.scene.material, &self.displacement);
                let mut acc = vec![0.0; n];
                let mut cnt = vec![0.0; n];
                for (t, e) in self.mesh.triangles().iter().zip(sed) {
                    for &v in t {
                        acc[v] += e;
                        cnt[v] += 1.0;
                    }
                }
                Some(acc.iter().zip(&cnt).map(|(a, c)| a / c).collect())
            }
        }
    }
}

fn apply_commands(mut commands: MessageReader<WorkbenchCommand>, mut bench: ResMut<Workbench>) {
    for c in commands.read() {
        bench.apply(c);
    }
}

fn step(mut bench: ResMut<Workbench>, time: Res<Time>) {
    bench.advance(time.delta_secs_f64());
    bench.step();
}

/// Enters the mode the workbench asked for this frame.
pub fn sync_mode(mut bench: ResMut<Workbench>, mut next: ResMut<NextState<Mode>>) {
    if let Some(m) = bench.mode_request.take() {
        next.set(m);
    }
}

/// The workbench's own systems, which the modes' systems run after.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub struct WorkbenchSystems;

/// State, commands and background tasks, without any rendering or windowing.
pub fn plugin(app: &mut App) {
    app.add_plugins(crate::app::modes::plugin)
        .add_message::<WorkbenchCommand>()
        .add_systems(
            Update,
            (apply_commands, step, sync_mode).chain().in_set(WorkbenchSystems),
        );
    if !app.world().contains_resource::<Workbench>() {
        app.insert_resource(Workbench::default_scene());
    }
}
