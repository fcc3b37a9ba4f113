//! Opening objects: a scene, a 2D mesh or outline, a solid's tet mesh or surface (read and
//! meshed in the background), and putting them on the bench.

use std::path::Path;

use super::Workbench;
use crate::app::modes::Mode;
use crate::app::solid_bench::SolidBench;
use crate::app::tasks::{BackgroundTask, JobError, flatten};
use crate::mesh::placement::{Unit, UpAxis};
use crate::mesh::{BoundaryPicker, MeshInfo, TriMesh2d};
use crate::scene::{ObjectSource, Scene, SolidScene};
use std::sync::Arc;

impl Workbench {
    pub(super) fn set_mesh(&mut self, scene: Scene, mesh: TriMesh2d, source: String) {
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

    pub(super) fn remember(&mut self, path: &Path) {
        self.recent.retain(|p| p != path);
        self.recent.insert(0, path.to_path_buf());
        self.recent.truncate(8);
    }

    /// Puts the solid of `scene` on the bench (the 2D mesh stays, idle) and starts its
    /// gravity solve.
    pub(super) fn set_solid(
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
    pub(super) fn scene_for_solid_file(&self, path: &Path) -> Scene {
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

    pub(super) fn open_solid(&mut self, path: &Path, scene: Option<Scene>) -> Result<(), String> {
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
    pub(super) fn poll_opening(&mut self) {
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
}
