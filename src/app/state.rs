//! Workbench state as plain data, and the messages that change it. Nothing here draws, so it
//! is tested headless with `MinimalPlugins`. Expensive work (engine preprocessing, grasp
//! maps) runs as [`BackgroundTask`]s polled each frame.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use bevy::prelude::*;
use nalgebra::Point2;

use super::modes::Mode;
use super::planning::Planning;
use super::solid_bench::SolidBench;
use super::tasks::{BackgroundTask, JobError, LatestJob, flatten};
use crate::contact2d::{AreaSqueeze, AreaSqueezeParams, AreaSqueezeResult};
use crate::fem::Material;
use crate::fem::SolidMaterial;
use crate::grasp::{EngineKind, GraspMap, GraspTest, IndependentSegments, SqueezeSolver};
use crate::mesh::placement::{Unit, UpAxis};
use crate::mesh::{BoundaryPicker, MeshInfo, TriMesh2d};
use crate::scene::{
    ClipPlane, ColorMode, FingerContact, ObjectSource, PlanTarget, PlanningScene, Scene, SolidScene,
};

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

    fn set_mesh(&mut self, scene: Scene, mesh: TriMesh2d, source: String) {
        if let Some(mut s) = self.solid.take() {
            s.cancel();
        }
        self.mode_request = Some(Mode::Plate);
        self.info = MeshInfo::of(&mesh);
        self.picker = BoundaryPicker::new(&mesh);
        self.mesh = Arc::new(mesh);
        self.source = source;
        self.scene = scene;
        self.full = None;
        self.current = None;
        self.displacement.clear();
        self.full_displacement.clear();
        self.next_finger = 0;
        self.revision += 1;
        self.shape_revision += 1;
        self.invalidate_map();
        self.start_solver();
        if let Some(t) = self.planning.take().and_then(|p| p.task) {
            t.cancel();
        }
        if let Some(p) = self.scene.planning {
            self.start_planning(p);
        }
    }

    fn remember(&mut self, path: &Path) {
        self.recent.retain(|p| p != path);
        self.recent.insert(0, path.to_path_buf());
        self.recent.truncate(8);
    }

    /// Puts the solid of `scene` on the bench (the 2D mesh stays, idle) and starts its
    /// gravity solve.
    fn set_solid(
        &mut self,
        scene: Scene,
        placed: crate::io::PlacedSolid,
        source: String,
    ) -> Result<(), String> {
        let settings = scene.solid.clone().ok_or("not a 3D scene")?;
        let solid = SolidBench::placed(placed, &settings, source.clone())?;
        if let Some(mut s) = self.solid.take() {
            s.cancel();
        }
        self.solver_job.abandon();
        self.invalidate_map();
        if let Some(t) = self.planning.take().and_then(|p| p.task) {
            t.cancel();
        }
        self.scene = scene;
        self.scene.planning = None;
        self.source = source;
        self.solid = Some(solid);
        self.mode_request = Some(Mode::of_scene(&self.scene));
        // The 2D engine and its results are dropped; opening a 2D object prepares them again.
        self.solver = None;
        self.full = None;
        self.current = None;
        self.area = None;
        self.displacement.clear();
        self.full_displacement.clear();
        self.squeeze_dirty = false;
        self.area_dirty = false;
        self.playing = false;
        self.revision += 1;
        self.shape_revision += 1;
        Ok(())
    }

    /// Opens a solid: a 3D scene's, or a tet-mesh or closed-surface file with the current
    /// solid settings (or the foam's).
    /// The scene of a solid read from `path`: the current solid's material, support, unit and
    /// view settings (the foam and the resting facet when the bench shows no solid).
    fn scene_for_solid_file(&self, path: &Path) -> Scene {
        let mesh_file = ObjectSource::File(path.to_path_buf());
        let settings = match &self.scene.solid {
            Some(s) => SolidScene {
                object: mesh_file,
                ..s.clone()
            },
            None => SolidScene::foam(mesh_file),
        };
        Scene {
            solid: Some(settings),
            fingers: None,
            ..self.scene.clone()
        }
    }

    /// Opens a solid's mesh or surface file whose coordinates are in `unit` with `up` as its
    /// up axis, meshed (a surface) by `mesher` (`softgrasp gui --unit --up --mesher`). With the
    /// defaults (metres, +z, uniform) this is
    /// [`Self::open`]; otherwise a scene file (which stores its own) or a planar file is
    /// refused with the reason in [`Self::error`].
    pub fn open_placed(&mut self, path: &Path, unit: Unit, up: UpAxis, mesher: crate::mesh::SurfaceMesher) {
        if unit == Unit::default() && up == UpAxis::default() && mesher == Default::default() {
            return self.open(path);
        }
        let is_scene = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let result = if is_scene {
            Err(
                "a scene stores its own unit, up axis and mesher (--unit, --up and --mesher apply to a mesh or surface file)"
                    .to_string(),
            )
        } else {
            match crate::io::read_any(path) {
                Ok(crate::io::AnyMeshSource::Solid(_)) => {
                    let mut scene = self.scene_for_solid_file(path);
                    if let Some(s) = scene.solid.as_mut() {
                        s.unit = unit;
                        s.up = up;
                        s.mesher = mesher;
                    }
                    self.open_solid(path, Some(scene))
                }
                Ok(_) => Err("--unit, --up and --mesher apply to a solid; this file is planar".to_string()),
                Err(e) => Err(e.to_string()),
            }
        };
        match result {
            Ok(()) => {
                self.remember(path);
                self.error = None;
            }
            Err(e) => self.error = Some(format!("cannot open {}: {e}", path.display())),
        }
    }

    fn open_solid(&mut self, path: &Path, scene: Option<Scene>) -> Result<(), String> {
        let scene = match scene {
            Some(s) => s,
            None => self.scene_for_solid_file(path),
        };
        let settings = scene.solid.as_ref().ok_or("not a 3D scene")?;
        if let ObjectSource::File(file) = &settings.object {
            // Reading a large tet mesh or meshing a surface takes a while: in the background,
            // with Cancel; the solid on the bench stays until the new one is ready.
            let (settings, name) = (settings.clone(), file.display().to_string());
            let surface = file
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| ["obj", "stl", "ply"].iter().any(|x| e.eq_ignore_ascii_case(x)));
            let label = if surface {
                format!(
                    "opening the surface {name} ({} isosurface stuffing)",
                    settings.mesher
                )
            } else {
                format!("opening {name}")
            };
            if let Some((t, _, _)) = self.opening.take() {
                t.cancel();
            }
            let task = BackgroundTask::spawn(label, move |p| settings.resolve_placed(Some(p)));
            self.opening = Some((task, scene, path.to_path_buf()));
            return Ok(());
        }
        let placed = settings.resolve_placed(None).map_err(|e| e.to_string())?;
        self.set_solid(scene, placed, path.display().to_string())
    }

    /// Puts a solid opened in the background on the bench once it is ready.
    fn poll_opening(&mut self) {
        let Some(result) = self.opening.as_mut().and_then(|(t, _, _)| t.poll()) else {
            return;
        };
        let Some((_, scene, path)) = self.opening.take() else {
            return;
        };
        // Kept to offer the graded mesher if the uniform lattice could not mesh the surface.
        let tried = scene.clone();
        let uniform = tried
            .solid
            .as_ref()
            .is_some_and(|s| s.mesher == crate::mesh::SurfaceMesher::Uniform);
        let result = flatten(result).map_err(|e| {
            let graded_helps = matches!(&e, JobError::Failed(e) if e.graded_mesher_would_help());
            (e.to_string(), graded_helps)
        });
        let result = result.and_then(|placed| {
            self.set_solid(scene, placed, path.display().to_string())
                .map_err(|e| (e, false))
        });
        match result {
            Ok(()) => {
                self.remember(&path);
                self.error = None;
                self.retry_graded = None;
            }
            Err((e, graded_helps)) => {
                self.retry_graded = (uniform && graded_helps).then(|| {
                    let mut scene = tried;
                    if let Some(s) = scene.solid.as_mut() {
                        s.mesher = crate::mesh::SurfaceMesher::Graded;
                    }
                    (scene, path.clone())
                });
                self.error = Some(format!("cannot open {}: {e}", path.display()));
            }
        }
    }

    /// Opens a scene (`.json`), a 2D mesh/outline file or a solid (tet mesh or closed surface);
    /// errors go to [`Self::error`].
    pub fn open(&mut self, path: &Path) {
        let is_scene = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let solid = if is_scene {
            match Scene::load(path) {
                Ok(s) if s.solid.is_some() => Some(self.open_solid(path, Some(s))),
                Ok(_) => None,
                Err(e) => Some(Err(e.to_string())),
            }
        } else {
            match crate::io::read_any(path) {
                Ok(crate::io::AnyMeshSource::Solid(_)) => Some(self.open_solid(path, None)),
                Ok(_) => None,
                // Neither a solid nor a planar mesh: the general reader's reason (e.g. a surface
                // that is not closed), not the planar reader's.
                Err(e) if crate::io::load_mesh(path, None).is_err() => Some(Err(e.to_string())),
                Err(_) => None,
            }
        };
        if let Some(r) = solid {
            match r {
                Ok(()) => {
                    self.remember(path);
                    self.error = None;
                }
                Err(e) => self.error = Some(format!("cannot open {}: {e}", path.display())),
            }
            return;
        }
        let result = if is_scene {
            Scene::load(path)
                .and_then(|s| s.resolve_mesh().map(|m| (s, m)))
                .map_err(|e| e.to_string())
        } else {
            crate::io::load_mesh(path, None)
                .map(|m| (Scene::with_object(ObjectSource::File(path.to_path_buf())), m))
                .map_err(|e| e.to_string())
        };
        match result {
            Ok((mut scene, mesh)) => {
                if !is_scene {
                    // A new object keeps the current material, friction and view.
                    scene.solid = None;
                    scene.material = self.scene.material;
                    scene.mu = self.scene.mu;
                    scene.rho = self.scene.rho;
                    scene.engine = self.scene.engine;
                    scene.view = self.scene.view.clone();
                }
                self.set_mesh(scene, mesh, path.display().to_string());
                self.remember(path);
                self.error = None;
            }
            Err(e) => self.error = Some(format!("cannot open {}: {e}", path.display())),
        }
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

/// Requests the workbench acts on (the UI and tests send them; nothing else mutates the state).
#[derive(Message, Debug, Clone, PartialEq)]
pub enum WorkbenchCommand {
    /// Open a scene (`.json`) or a mesh/outline file.
    Open(PathBuf),
    /// Save the scene as JSON.
    SaveScene(PathBuf),
    /// Place the next finger at the boundary node nearest to a point of the (undeformed) plane.
    PlaceAt(Point2<f64>),
    /// Place the next finger on a boundary node (a click on the drawn boundary).
    PlaceNode(usize),
    /// Put finger 0 (still) or 1 (moving) on a boundary node (dragging).
    SetFinger {
        which: usize,
        node: usize,
    },
    /// Exchange the still and the moving finger.
    SwapFingers,
    SetMu(f64),
    SetRho(f64),
    SetMaterial(Material),
    SetEngine(EngineKind),
    /// Current depth as a fraction of ρ.
    SetDepth(f64),
    SetPlaying(bool),
    /// Point contacts (Chapter 4) or round fingertips with area contact (Chapter 5).
    SetFingerContact(FingerContact),
    /// Fingertip radius (m) for area contact.
    SetRadius(f64),
    SetColor(ColorMode),
    SetScale(f64),
    SetShowEdges(bool),
    SetShowMap(bool),
    HoverCell(Option<(usize, usize)>),
    /// Use the placement of a map cell.
    PickCell(usize, usize),
    /// Enter the planning mode (Chapter 8) and plan the lift of the ring or of this solid.
    StartPlanning(PlanTarget),
    /// Re-plan with another RRT seed / sampling.
    SetPlanSeed(u64),
    SetPlanBiased(bool),
    /// Execution point along the planned path, as a fraction in [0, 1].
    SetPlanT(f64),
    SetPlanPlaying(bool),
    ExitPlanning,
    /// Stop the map computation (and planning) and hide the map.
    CancelTasks,
    DismissError,
    /// Open the surface that failed again, with the graded mesher (the banner's button).
    OpenGraded,
    /// E, ν and density of the solid (re-solves its sag in the background).
    SetSolidMaterial(SolidMaterial),
    /// Read the solid's file in this unit and with this up axis, a surface meshed by this
    /// mesher (opened anew).
    SetSolidPlacement {
        unit: crate::mesh::placement::Unit,
        up: crate::mesh::placement::UpAxis,
        mesher: crate::mesh::SurfaceMesher,
    },
    /// Drawn sag of the solid = this × its true size.
    SetExaggeration(f64),
    /// Pick a surface node of the solid (a click on its drawn surface).
    PickSolidNode(usize),
    /// Move the solid's picked point `index` (oldest first) to surface node `node`.
    MoveSolidPick {
        index: usize,
        node: usize,
    },
    /// Cut the solid open with this clipping plane (None: draw it whole).
    SetClip(Option<ClipPlane>),
    /// Read measured outline points (CSV x,y) and align them to the squeeze shown.
    LoadMeasurement(PathBuf),
    /// Drop the measurement and its fit.
    ClearMeasurement,
    /// Fit ν to the measurement in the background (as `softgrasp fit-material`).
    FitPoisson,
    /// Put the fitted ν into the scene's material.
    ApplyFittedPoisson,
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
    app.add_plugins(super::modes::plugin)
        .add_message::<WorkbenchCommand>()
        .add_systems(
            Update,
            (apply_commands, step, sync_mode).chain().in_set(WorkbenchSystems),
        );
    if !app.world().contains_resource::<Workbench>() {
        app.insert_resource(Workbench::default_scene());
    }
}
