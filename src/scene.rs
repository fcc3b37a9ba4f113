//! A workbench scene as a versioned JSON file: the object, its material and friction, the
//! finger placement, the squeeze depth and the view settings. Loading a saved scene gives the
//! identical result (meshes are referenced by file or by a deterministic built-in name).
//!
//! Version 2 adds the 3D object ([`SolidScene`]: a tet mesh on the table, its material, how it
//! is held and the drawn exaggeration of its sag); version-1 files (2D only) still open.

use std::path::{Path, PathBuf};

use crate::fem::{Material, SolidMaterial};
use crate::grasp::EngineKind;
use crate::gravity::{GravityError, Support};
use crate::mesh::placement::{Unit, UpAxis};
use crate::mesh::{SolidShape, TetMesh3d, TriMesh2d};

/// The scene format version written by this build.
pub const SCENE_VERSION: u32 = 2;

/// The oldest scene format version this build still reads (version 1: 2D scenes).
pub const OLDEST_SCENE_VERSION: u32 = 1;

/// Where the object comes from.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectSource {
    /// A built-in reference object by name: `lobed` (the default), `square`, `ring`, `disk`.
    Builtin(String),
    /// A mesh or outline file (relative paths are relative to the scene file).
    File(PathBuf),
}

/// How the object is coloured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColorMode {
    /// One colour.
    #[default]
    Plain,
    /// Magnitude of the displacement |δ|.
    Displacement,
    /// Strain-energy density ½ εᵀDε.
    StrainEnergy,
}

/// Contact model of the squeeze.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FingerContact {
    /// Point contacts and the ρ-squeeze test (Chapter 4).
    #[default]
    Point,
    /// Round fingertips with area contact and events (Chapter 5).
    Area,
}

fn default_radius() -> f64 {
    0.02
}

/// View settings saved with a scene.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ViewSettings {
    pub color: ColorMode,
    /// Drawn deformation = scale × Δ (1 = true scale).
    pub deformation_scale: f64,
    pub show_edges: bool,
    /// Show the graspable-region map panel (computed in the background).
    pub show_map: bool,
}

impl Default for ViewSettings {
    fn default() -> Self {
        Self {
            color: ColorMode::Displacement,
            deformation_scale: 1.0,
            show_edges: true,
            show_map: false,
        }
    }
}

/// A scene.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scene {
    /// Format version ([`SCENE_VERSION`]).
    pub version: u32,
    pub object: ObjectSource,
    pub material: Material,
    /// Coefficient of friction μ.
    pub mu: f64,
    /// Relative squeeze depth ρ of the full squeeze.
    pub rho: f64,
    /// Boundary nodes of the still and the moving finger.
    pub fingers: Option<[usize; 2]>,
    /// Current depth as a fraction of ρ, in [0, 1].
    pub depth: f64,
    pub engine: EngineKind,
    #[serde(default)]
    pub view: ViewSettings,
    /// Point or area contact (default point).
    #[serde(default)]
    pub contact: FingerContact,
    /// Fingertip radius for area contact (m; default 0.02).
    #[serde(default = "default_radius")]
    pub radius: f64,
    /// Open in the planning mode (Chapter 8) with these settings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planning: Option<PlanningScene>,
    /// A 3D scene: the solid on the table (version 2). When set, the workbench shows the solid
    /// and its sag under gravity; the 2D fields above are kept but not used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solid: Option<SolidScene>,
    /// Open the solid in the restoration mode (Chapter 7) with these settings: the solid's
    /// rest mesh is the observed shape P̃, its support the fixed nodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restoration: Option<RestorationScene>,
    /// Measured points of the deformed outline to compare the squeeze with (the workbench's
    /// "Compare with a measurement"; none by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measurement: Option<MeasurementScene>,
    /// Open the solid in the pick-up mode (Chapter 6, Algorithm 2) with these settings: two
    /// fingertips squeeze it on the table and lift it ([`crate::pickup`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pickup: Option<PickupScene>,
}

/// Settings of the workbench's pick-up mode saved with a 3D scene: the parameters of
/// [`crate::pickup::PickupParams`] that the mode exposes (the others keep their defaults) and
/// the recorded state shown.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct PickupScene {
    /// Where the fingertips first touch, in the mesh file's frame (m): snapped to the nearest
    /// surface nodes p_i, p_j (the workbench's two picked points). None: not placed yet.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub at: Option<[[f64; 3]; 2]>,
    /// Fingertip radius R (m; default 0.01).
    pub radius: f64,
    /// Friction at the fingers μ_F (default 0.8) and at the table μ_P (default 0.5).
    pub mu_finger: f64,
    pub mu_table: f64,
    /// Step of the squeeze depth and of the lift (m; default 2.5·10⁻⁴).
    pub step: f64,
    /// Squeeze limit (m; default 0.01): the pick-up fails if w(ρ) < m g there.
    pub max_depth: f64,
    /// How far the fingers lift the object (m; default 0.005).
    pub lift: f64,
    /// The recorded state shown (0 the resting state; None: the last one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shown: Option<usize>,
}

impl Default for PickupScene {
    fn default() -> Self {
        let p = crate::pickup::PickupParams::new([nalgebra::Point3::origin(); 2], 0.01);
        Self {
            at: None,
            radius: p.radius,
            mu_finger: p.mu_finger,
            mu_table: p.mu_table,
            step: p.step,
            max_depth: p.max_depth,
            lift: p.lift,
            shown: None,
        }
    }
}

/// At most this many squeeze and lift steps per pick-up in the workbench: it keeps the
/// displacement of every recorded state for the slider, so the count bounds its memory.
pub const MAX_PICKUP_STEPS: f64 = 20_000.0;

impl PickupScene {
    /// Checks the values the workbench can run with: R, the step, the squeeze limit positive,
    /// μ and the lift non-negative, all finite, at most [`MAX_PICKUP_STEPS`] steps, and finite
    /// finger points.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad =
            |what: &str, v: f64, why: &str| Err(SceneError::Invalid(format!("pick-up: {what} {v} {why}")));
        for (what, v) in [
            ("fingertip radius", self.radius),
            ("step", self.step),
            ("squeeze limit", self.max_depth),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(what, v, "must be positive");
            }
        }
        for (what, v) in [
            ("finger friction μ_F", self.mu_finger),
            ("table friction μ_P", self.mu_table),
            ("lift", self.lift),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(what, v, "must be finite and non-negative");
            }
        }
        let steps = (self.max_depth + self.lift) / self.step;
        if steps > MAX_PICKUP_STEPS {
            return Err(SceneError::Invalid(format!(
                "pick-up: {steps:.0} steps of {} m to the squeeze limit and the lift exceed {MAX_PICKUP_STEPS}",
                self.step
            )));
        }
        if let Some(at) = &self.at
            && !at.iter().flatten().all(|x| x.is_finite())
        {
            return Err(SceneError::Invalid(format!(
                "pick-up: finger points {at:?} must be finite"
            )));
        }
        Ok(())
    }

    /// The core's parameters for finger points `at` (every state's displacement recorded).
    pub fn params(&self, at: [nalgebra::Point3<f64>; 2]) -> crate::pickup::PickupParams {
        let mut p = crate::pickup::PickupParams::new(at, self.radius);
        p.mu_finger = self.mu_finger;
        p.mu_table = self.mu_table;
        p.step = self.step;
        p.max_depth = self.max_depth;
        p.lift = self.lift;
        p.record_fields = true;
        p
    }
}

/// A measurement a scene opens with: a CSV of x,y per line (as `fit-material --measured`).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct MeasurementScene {
    /// The points file (relative paths are relative to the scene's folder).
    pub points: PathBuf,
    /// Fit ν to the points when the scene opens (default false).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub fit: bool,
}

/// The largest iteration limit of the restoration mode: it keeps every iterate (3 n values
/// each) for the morph, so the limit bounds its memory.
pub const MAX_RESTORE_ITERATIONS: usize = 10_000;

/// Settings of the restoration mode saved with a 3D scene (see [`crate::restore`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct RestorationScene {
    /// Damping r of (7.2), 0 < r ≤ 1 (default 1).
    pub r: f64,
    /// Anderson window m; 0 = off, the plain iteration (7.2) (default 0).
    pub anderson: usize,
    /// Stop when ‖Δ⁽ˡ⁺¹⁾ − Δ⁽ˡ⁾‖₂ < tol (m; default 10⁻⁶).
    pub tol: f64,
    /// Iteration limit (default 100).
    pub max_iter: usize,
    /// The shape shown, as a fraction of the iterations in [0, 1]: 0 the observed shape, 1 the
    /// last iterate (the restored shape), in between Δ interpolated between iterates
    /// (default 1).
    pub shown: f64,
}

impl Default for RestorationScene {
    fn default() -> Self {
        let o = crate::restore::RestoreOptions::default();
        Self {
            r: o.r,
            anderson: 0,
            tol: o.tol,
            max_iter: o.max_iter,
            shown: 1.0,
        }
    }
}

impl RestorationScene {
    /// The core's options for these settings (the iterates kept, for the morph).
    pub fn options(&self) -> crate::restore::RestoreOptions {
        crate::restore::RestoreOptions {
            r: self.r,
            anderson: (self.anderson > 0).then_some(self.anderson),
            tol: self.tol,
            max_iter: self.max_iter,
            keep_iterates: true,
            ..Default::default()
        }
    }

    /// Checks r, tol, the iteration limit (at most [`MAX_RESTORE_ITERATIONS`]: the workbench
    /// keeps every iterate) and the shown fraction.
    pub fn validate(&self) -> Result<(), SceneError> {
        self.options()
            .validate()
            .map_err(|e| SceneError::Invalid(e.to_string()))?;
        if self.max_iter > MAX_RESTORE_ITERATIONS {
            return Err(SceneError::Invalid(format!(
                "restoration: the iteration limit {} exceeds {MAX_RESTORE_ITERATIONS}",
                self.max_iter
            )));
        }
        if !(0.0..=1.0).contains(&self.shown) {
            return Err(SceneError::Invalid(format!(
                "restoration: the shown fraction {} must be in [0, 1]",
                self.shown
            )));
        }
        Ok(())
    }
}

/// How a solid is held on the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolidSupport {
    /// Every node on the lowest plane is fixed (a flat base: the jelly, a cube).
    #[default]
    BasePlane,
    /// The three vertices of the lowest surface triangle are fixed (a ball on its lowest facet,
    /// as in Chapter 7).
    LowestFacet,
}

impl SolidSupport {
    /// The fixed nodes of `mesh` (sorted).
    pub fn nodes(&self, mesh: &TetMesh3d) -> Result<Vec<usize>, GravityError> {
        let support = match self {
            SolidSupport::BasePlane => Support::BasePlane,
            SolidSupport::LowestFacet => {
                let t = mesh
                    .surface_triangles()
                    .get(mesh.lowest_surface_triangle())
                    .copied()
                    .unwrap_or_default();
                Support::Nodes(t.to_vec())
            }
        };
        support.nodes(mesh.vertices())
    }
}

fn one() -> f64 {
    1.0
}

/// The solid of a 3D scene: a tetrahedral mesh resting on the table z = 0 (or at its lowest
/// point), sagging under its own weight with the `support` nodes fixed.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolidScene {
    /// A built-in solid (`sphere`, `jelly`, `foam_cube`) or a file (tet mesh: MSH, MEDIT,
    /// TetGen, VTU; closed surface: OBJ, STL, PLY, meshed on open).
    pub object: ObjectSource,
    /// E (Pa), ν and density (kg/m³).
    pub material: SolidMaterial,
    /// Which nodes hold the solid (default: its base plane — for a file, the facet it rests
    /// on).
    #[serde(default)]
    pub support: SolidSupport,
    /// The unit of a file's coordinates (default m).
    #[serde(default, skip_serializing_if = "is_default")]
    pub unit: Unit,
    /// The file's axis that points up (default z).
    #[serde(default, skip_serializing_if = "is_default")]
    pub up: UpAxis,
    /// How a surface file is meshed (default uniform).
    #[serde(default, skip_serializing_if = "is_default")]
    pub mesher: crate::mesh::SurfaceMesher,
    /// The sag is drawn `exaggeration` × its true size (default 1).
    #[serde(default = "one")]
    pub exaggeration: f64,
    /// A clipping plane that hides the part of the solid in front of it (none by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clip: Option<ClipPlane>,
}

/// A clipping plane through a solid: the tetrahedra whose centroid lies on the side `normal`
/// points to are hidden, so the tetrahedra behind the plane and their cut faces show the
/// inside (coloured by the same field as the surface).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ClipPlane {
    /// Direction the plane faces (towards the hidden side); need not be of unit length.
    pub normal: [f64; 3],
    /// Where the plane lies along the normal, as a fraction of the solid's rest extent in
    /// that direction: 0 at its back (everything hidden), 1 at its front (nothing hidden).
    pub position: f64,
}

impl Default for ClipPlane {
    /// Facing −y (the opening view looks from −y), through the middle.
    fn default() -> Self {
        Self {
            normal: [0.0, -1.0, 0.0],
            position: 0.5,
        }
    }
}

impl ClipPlane {
    /// The unit normal, or None for a zero or non-finite normal or a position outside [0, 1].
    pub fn unit_normal(&self) -> Option<nalgebra::Vector3<f64>> {
        let n = nalgebra::Vector3::from(self.normal);
        let len = n.norm();
        (len.is_finite() && len > 0.0 && (0.0..=1.0).contains(&self.position)).then(|| n / len)
    }

    /// Which tetrahedra stay drawn: those whose centroid at `points` (the drawn vertex
    /// positions) is behind the plane. The plane's offset comes from the rest shape, so it
    /// stays put while the drawn sag changes. All kept for an invalid plane.
    pub fn kept_tets(&self, mesh: &TetMesh3d, points: &[nalgebra::Point3<f64>]) -> Vec<bool> {
        let Some(n) = self.unit_normal() else {
            return vec![true; mesh.num_tets()];
        };
        let (lo, hi) = mesh
            .vertices()
            .iter()
            .map(|p| p.coords.dot(&n))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), d| {
                (a.min(d), b.max(d))
            });
        let cut = lo + self.position * (hi - lo);
        mesh.tets()
            .iter()
            .map(|t| t.iter().map(|&v| points[v].coords.dot(&n)).sum::<f64>() <= 4.0 * cut)
            .collect()
    }
}

/// A built-in solid by name (deterministic meshes, the objects of `meshes/`):
/// `sphere` — the Chapter 7 ball, R = 0.05 m (367 vertices); `jelly` — the Chapter 7 frustum
/// (1,085 vertices); `foam_cube` — a 0.05 m foam cube (11³ vertices).
pub fn builtin_solid(name: &str) -> Result<TetMesh3d, SceneError> {
    let (shape, size) = match name {
        "sphere" => (SolidShape::Sphere { radius: 0.05 }, 0.0165),
        "jelly" => (
            SolidShape::Frustum {
                bottom_radius: 0.031,
                top_radius: 0.025,
                height: 0.031,
            },
            0.0055,
        ),
        "foam_cube" => (SolidShape::Box { extent: [0.05; 3] }, 0.005),
        other => return Err(SceneError::UnknownBuiltin(other.into())),
    };
    shape.mesh(size).map_err(|e| SceneError::Invalid(e.to_string()))
}

fn is_default<T: Default + PartialEq>(x: &T) -> bool {
    *x == T::default()
}

impl SolidScene {
    /// `object` in the §5.5 foam on its resting facet, drawn at true scale, read in metres
    /// with +z up: the settings of a solid opened on a bench that shows none.
    pub fn foam(object: ObjectSource) -> Self {
        Self {
            object,
            material: SolidMaterial::foam(),
            support: SolidSupport::BasePlane,
            unit: Default::default(),
            up: Default::default(),
            mesher: Default::default(),
            exaggeration: 1.0,
            clip: None,
        }
    }

    /// The solid's tetrahedral mesh (a file's in metres, set down on its resting facet).
    pub fn resolve(&self) -> Result<TetMesh3d, SceneError> {
        Ok(self.resolve_placed(None)?.mesh)
    }

    /// The solid and how it was placed: a built-in as it is; a file read in [`Self::unit`]
    /// and [`Self::up`], meshed if it is a surface and set down on its resting facet
    /// ([`crate::io::load_solid`], with its steps counted on `progress`).
    pub fn resolve_placed(
        &self,
        progress: Option<&crate::task::Progress>,
    ) -> Result<crate::io::PlacedSolid, SceneError> {
        match &self.object {
            ObjectSource::Builtin(name) => Ok(crate::io::PlacedSolid {
                mesh: builtin_solid(name)?,
                placement: crate::mesh::placement::Placement::default(),
                resting: None,
                meshed_at: None,
                defects: None,
            }),
            ObjectSource::File(p) => {
                let options = crate::io::SolidOptions {
                    unit: self.unit,
                    up: self.up,
                    mesher: self.mesher,
                    ..Default::default()
                };
                Ok(crate::io::load_solid(p, &options, progress)?)
            }
        }
    }

    /// Checks the material and the exaggeration.
    pub fn validate(&self) -> Result<(), SceneError> {
        use crate::fem::ElasticMaterial;
        self.material
            .validate()
            .map_err(|e| SceneError::Invalid(e.to_string()))?;
        if !(self.exaggeration.is_finite() && self.exaggeration > 0.0) {
            return Err(SceneError::Invalid(format!(
                "exaggeration {} must be positive",
                self.exaggeration
            )));
        }
        Ok(())
    }
}

/// What the planning mode lifts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanTarget {
    /// The §8.4 elliptic ring on its two supports.
    Ring,
    /// The scene's object as a solid, gripped at its fingers with round tips (§8.3).
    Solid,
}

/// Planning settings saved with a scene.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlanningScene {
    pub target: PlanTarget,
    /// RRT seed.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Stability-biased sampling (8.43).
    #[serde(default)]
    pub biased: bool,
    /// Fraction of the planned path executed, in [0, 1].
    #[serde(default)]
    pub t: f64,
}

fn default_seed() -> u64 {
    1
}

/// Why a scene could not be read, written or resolved.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: not a softgrasp scene: {message}", path.display())]
    Format { path: PathBuf, message: String },
    #[error("{}: scene version {found} is not supported (this build reads versions {OLDEST_SCENE_VERSION} to {SCENE_VERSION})", path.display())]
    Version { path: PathBuf, found: u32 },
    #[error("unknown built-in object {0:?} (2D: lobed, square, ring, disk; 3D: sphere, jelly, foam_cube)")]
    UnknownBuiltin(String),
    #[error("finger node {node} is not a boundary node of the object")]
    BadFinger { node: usize },
    #[error("invalid scene value: {0}")]
    Invalid(String),
    #[error(transparent)]
    Load(#[from] crate::io::IoError),
}

impl SceneError {
    /// True when the graded mesher would open what this error refused (see
    /// [`crate::io::IoError::graded_mesher_would_help`]).
    pub fn graded_mesher_would_help(&self) -> bool {
        matches!(self, SceneError::Load(e) if e.graded_mesher_would_help())
    }
}

impl Default for Scene {
    /// The built-in default scene: the lobed solid squeezed across its width, a placement
    /// that grasps at μ = 0.5, ρ = 0.1.
    fn default() -> Self {
        Self {
            version: SCENE_VERSION,
            object: ObjectSource::Builtin("lobed".into()),
            material: Material::foam(),
            mu: 0.5,
            rho: 0.1,
            fingers: Some([0, 76]),
            depth: 0.6,
            engine: EngineKind::Compliance,
            view: ViewSettings::default(),
            contact: FingerContact::Point,
            radius: default_radius(),
            planning: None,
            solid: None,
            restoration: None,
            measurement: None,
            pickup: None,
        }
    }
}

/// A built-in reference object by name.
pub fn builtin_object(name: &str) -> Result<TriMesh2d, SceneError> {
    use crate::mesh::{MeshOptions, Shape};
    let m = match name {
        "lobed" => Ok(crate::mesh::reference::lobed_solid()),
        "square" => Shape::Rectangle {
            width: 0.1,
            height: 0.1,
        }
        .mesh(&MeshOptions::with_size(0.005)),
        "ring" => Shape::Ring {
            a: 0.082,
            b: 0.059,
            wall: 0.002,
        }
        .mesh(&MeshOptions::with_size(0.0007)),
        "disk" => Shape::Disk { radius: 0.05 }.mesh(&MeshOptions::with_size(0.004)),
        other => return Err(SceneError::UnknownBuiltin(other.into())),
    }
    .map_err(|e| SceneError::Invalid(e.to_string()))?;
    Ok(m)
}

impl Scene {
    /// A default scene on another object (no fingers placed yet).
    pub fn with_object(object: ObjectSource) -> Self {
        Self {
            object,
            fingers: None,
            ..Self::default()
        }
    }

    /// Checks the values (material ranges, μ, ρ, depth).
    pub fn validate(&self) -> Result<(), SceneError> {
        self.material
            .validate()
            .map_err(|e| SceneError::Invalid(e.to_string()))?;
        crate::grasp::check_mu(self.mu).map_err(|e| SceneError::Invalid(e.to_string()))?;
        crate::grasp::check_rho(self.rho).map_err(|e| SceneError::Invalid(e.to_string()))?;
        if !(0.0..=1.0).contains(&self.depth) {
            return Err(SceneError::Invalid(format!(
                "depth fraction {} must be in [0, 1]",
                self.depth
            )));
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(SceneError::Invalid(format!(
                "fingertip radius {} must be positive",
                self.radius
            )));
        }
        if let Some(p) = &self.planning
            && !(0.0..=1.0).contains(&p.t)
        {
            return Err(SceneError::Invalid(format!(
                "planning path fraction {} must be in [0, 1]",
                p.t
            )));
        }
        if let Some(solid) = &self.solid {
            solid.validate()?;
        }
        if let Some(r) = &self.restoration {
            if self.solid.is_none() {
                return Err(SceneError::Invalid(
                    "restoration: the scene has no solid to restore".into(),
                ));
            }
            r.validate()?;
        }
        if let Some(p) = &self.pickup {
            if self.solid.is_none() {
                return Err(SceneError::Invalid(
                    "pick-up: the scene has no solid to pick up".into(),
                ));
            }
            if self.restoration.is_some() {
                return Err(SceneError::Invalid(
                    "a scene opens in one mode: restoration or pick-up, not both".into(),
                ));
            }
            p.validate()?;
        }
        if !(self.view.deformation_scale.is_finite() && self.view.deformation_scale > 0.0) {
            return Err(SceneError::Invalid(format!(
                "deformation scale {} must be positive",
                self.view.deformation_scale
            )));
        }
        Ok(())
    }

    /// Reads and validates a scene file; relative object paths become relative to it.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and validates scene JSON `text` read from `path` (relative object paths become
    /// relative to its folder; the object itself is not read).
    pub fn parse(text: &str, path: &Path) -> Result<Self, SceneError> {
        let raw: serde_json::Value = serde_json::from_str(text).map_err(|e| SceneError::Format {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let found = raw.get("version").and_then(|v| v.as_u64()).unwrap_or(0) as u32;
        if !(OLDEST_SCENE_VERSION..=SCENE_VERSION).contains(&found) {
            return Err(SceneError::Version {
                path: path.to_path_buf(),
                found,
            });
        }
        let mut scene: Scene = serde_json::from_value(raw).map_err(|e| SceneError::Format {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        if let ObjectSource::File(p) = &scene.object
            && p.is_relative()
            && let Some(dir) = path.parent()
        {
            scene.object = ObjectSource::File(dir.join(p));
        }
        if let Some(solid) = &mut scene.solid
            && let ObjectSource::File(p) = &solid.object
            && p.is_relative()
            && let Some(dir) = path.parent()
        {
            solid.object = ObjectSource::File(dir.join(p));
        }
        if let Some(m) = &mut scene.measurement
            && m.points.is_relative()
            && let Some(dir) = path.parent()
        {
            m.points = dir.join(&m.points);
        }
        // Read as the current version: saving it again writes version 2.
        scene.version = SCENE_VERSION;
        scene.validate()?;
        Ok(scene)
    }

    /// Writes the scene as pretty JSON.
    pub fn save(&self, path: &Path) -> Result<(), SceneError> {
        let text = serde_json::to_string_pretty(self).expect("scenes serialise");
        std::fs::write(path, text).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Loads the object's mesh and checks the finger nodes against it.
    pub fn resolve_mesh(&self) -> Result<TriMesh2d, SceneError> {
        let mesh = match &self.object {
            ObjectSource::Builtin(name) => builtin_object(name)?,
            ObjectSource::File(p) => crate::io::load_mesh(p, None)?,
        };
        if let Some(f) = self.fingers {
            for node in f {
                if node >= mesh.num_vertices() || mesh.boundary_position(node).is_none() {
                    return Err(SceneError::BadFinger { node });
                }
            }
        }
        Ok(mesh)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_version_check() {
        let dir = std::env::temp_dir().join(format!("softgrasp-scene-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("s.json");
        let s = Scene::default();
        s.save(&p).unwrap();
        assert_eq!(Scene::load(&p).unwrap(), s);
        std::fs::write(
            &p,
            serde_json::to_string(&serde_json::json!({"version": 99})).unwrap(),
        )
        .unwrap();
        assert!(matches!(
            Scene::load(&p),
            Err(SceneError::Version { found: 99, .. })
        ));
        std::fs::write(&p, "{").unwrap();
        assert!(matches!(Scene::load(&p), Err(SceneError::Format { .. })));
        std::fs::remove_dir_all(&dir).ok();
        let bad = Scene {
            mu: -1.0,
            ..Scene::default()
        };
        assert!(bad.validate().is_err());
        assert!(matches!(
            builtin_object("teapot"),
            Err(SceneError::UnknownBuiltin(_))
        ));
    }

    fn scenes_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes")
    }

    #[test]
    fn version_1_scenes_still_open_and_are_saved_as_version_2() {
        let p = scenes_dir().join("default_mid_squeeze.json");
        let raw: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert_eq!(raw["version"], 1, "the committed 2D scenes are version-1 files");
        let s = Scene::load(&p).unwrap();
        assert_eq!(s.version, SCENE_VERSION);
        assert_eq!(s.solid, None);
        assert_eq!(s.fingers, Some([0, 76]));
    }

    #[test]
    fn a_solid_scene_round_trips_and_resolves_its_built_in_solids() {
        let dir = std::env::temp_dir().join(format!("softgrasp-solid-scene-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let s = Scene {
            solid: Some(SolidScene {
                object: ObjectSource::Builtin("sphere".into()),
                material: SolidMaterial::sphere(),
                support: SolidSupport::LowestFacet,
                unit: Unit::M,
                up: UpAxis::Z,
                mesher: Default::default(),
                exaggeration: 100.0,
                clip: None,
            }),
            fingers: None,
            ..Scene::default()
        };
        let p = dir.join("s.json");
        s.save(&p).unwrap();
        assert_eq!(Scene::load(&p).unwrap(), s);
        let mesh = s.solid.as_ref().unwrap().resolve().unwrap();
        assert_eq!(
            mesh.num_vertices(),
            367,
            "the sphere of meshes/sphere_tet4_367.msh"
        );
        assert_eq!(SolidSupport::LowestFacet.nodes(&mesh).unwrap().len(), 3);
        // A ball touches its base plane at too few nodes to hold it.
        assert!(SolidSupport::BasePlane.nodes(&mesh).is_err());
        assert_eq!(builtin_solid("jelly").unwrap().num_vertices(), 1085);
        assert_eq!(builtin_solid("foam_cube").unwrap().num_vertices(), 1331);
        // A relative mesh path is relative to the scene file.
        let mut f = s.clone();
        f.solid.as_mut().unwrap().object = ObjectSource::File("ball.msh".into());
        f.save(&p).unwrap();
        let back = Scene::load(&p).unwrap();
        assert_eq!(
            back.solid.unwrap().object,
            ObjectSource::File(dir.join("ball.msh"))
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn the_built_in_3d_scenes_open_round_trip_and_resolve() {
        let dir = std::env::temp_dir().join(format!("softgrasp-scene3d-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (name, nodes, support) in [
            ("sphere", 367, SolidSupport::LowestFacet),
            ("jelly", 1085, SolidSupport::BasePlane),
            ("foam_cube", 1331, SolidSupport::BasePlane),
        ] {
            let s = Scene::load(&scenes_dir().join(format!("{name}.json"))).unwrap();
            let solid = s.solid.as_ref().expect("a 3D scene");
            assert_eq!(solid.object, ObjectSource::Builtin(name.into()));
            assert_eq!(solid.support, support);
            let mesh = solid.resolve().unwrap();
            assert_eq!(mesh.num_vertices(), nodes, "{name}");
            let fixed = solid.support.nodes(&mesh).unwrap();
            assert!(fixed.len() >= 3, "{name}: {} fixed nodes", fixed.len());
            let p = dir.join(format!("{name}.json"));
            s.save(&p).unwrap();
            assert_eq!(Scene::load(&p).unwrap(), s);
        }
        // The foam cube is 0.05 m of the §5.5 foam.
        let s = Scene::load(&scenes_dir().join("foam_cube.json")).unwrap();
        let solid = s.solid.unwrap();
        assert_eq!((solid.material.young, solid.material.poisson), (5e4, 0.3));
        let (lo, hi) = solid.resolve().unwrap().bounding_box();
        assert!(((hi - lo) - nalgebra::Vector3::repeat(0.05)).norm() < 1e-12);
        // Invalid values are refused.
        let mut bad = Scene::load(&scenes_dir().join("jelly.json")).unwrap();
        bad.solid.as_mut().unwrap().exaggeration = 0.0;
        assert!(bad.validate().is_err());
        bad.solid.as_mut().unwrap().exaggeration = 1.0;
        bad.solid.as_mut().unwrap().material.poisson = 0.5;
        assert!(bad.validate().is_err());
        assert!(matches!(
            builtin_solid("teapot"),
            Err(SceneError::UnknownBuiltin(_))
        ));
        std::fs::remove_dir_all(&dir).ok();
    }
}
