//! The 3D object on the workbench: a tetrahedral solid on the table, its sag under its own
//! weight solved in the background ([`crate::gravity::GravitySolver`]), and the surface nodes
//! picked on it. Plain data, like [`super::state`]: the view draws it, the panels change it
//! through [`super::WorkbenchCommand`]s.

use std::sync::Arc;

use nalgebra::Point3;

use super::tasks::{LatestJob, flatten};
use crate::fem::SolidMaterial;
use crate::gravity::{GravitySolver, Sag};
use crate::mesh::{SolidInfo, TetMesh3d};
use crate::scene::{ClipPlane, SolidScene};

/// A finished gravity solve and what it cost.
#[derive(Debug, Clone)]
pub struct SagRun {
    pub sag: Sag,
    /// The material it was solved for.
    pub material: SolidMaterial,
    /// Wall time of assembly, factorization and solve (s).
    pub seconds: f64,
    /// Strain-energy density ½ εᵀDε of every tetrahedron (J/m³).
    pub energy: Vec<f64>,
    /// Its colours (log scale) and their range, computed once with the solve so that moving
    /// the clipping plane only looks them up.
    pub energy_colors: Vec<[f32; 4]>,
    pub energy_range: (f64, f64),
}

/// The solid on the bench (the settings live in the scene's [`SolidScene`]).
pub struct SolidBench {
    pub mesh: Arc<TetMesh3d>,
    /// Where it came from (a file path or the built-in name).
    pub source: String,
    pub info: SolidInfo,
    /// The nodes held fixed (from the scene's support).
    pub fixed: Vec<usize>,
    /// The last finished sag (of the material in [`SagRun::material`]).
    pub sag: Option<SagRun>,
    /// Picked surface nodes, oldest first (at most [`MAX_PICKS`]).
    pub picked: Vec<usize>,
    /// How a file's coordinates became the mesh's (unit, up axis, resting motion).
    pub placement: crate::mesh::placement::Placement,
    /// Support nodes of the facet it rests on (a file set down on the table).
    pub resting_support: Option<usize>,
    /// The element size a surface file was meshed at (m).
    pub meshed_at: Option<f64>,
    /// The shortest and longest tetrahedron edge of a meshed surface (m).
    pub edge_range: Option<(f64, f64)>,
    /// What was wrong with a surface that was not one closed manifold (repaired).
    pub defects: Option<crate::mesh::SurfaceDefects>,
    /// Bumped when the drawn shape changes (sag, exaggeration, clipping plane, colours).
    pub shape_revision: u64,
    /// The tetrahedron across each face of each tetrahedron (for the clipping plane).
    neighbours: Arc<Vec<[usize; 4]>>,
    /// The gravity solve (a material change while one runs queues another).
    job: LatestJob<SagInputs, Result<SagRun, String>>,
}

/// The shortest and longest edge of the tetrahedra of `mesh` (m).
fn edge_range(mesh: &TetMesh3d) -> (f64, f64) {
    let mut range = (f64::INFINITY, 0.0f64);
    for t in 0..mesh.num_tets() {
        let p = mesh.tet_points(t);
        for i in 0..4 {
            for j in i + 1..4 {
                let l = (p[i] - p[j]).norm();
                range = (range.0.min(l), range.1.max(l));
            }
        }
    }
    range
}

/// What a gravity solve needs: the mesh, its fixed nodes, the material.
type SagInputs = (Arc<TetMesh3d>, Vec<usize>, SolidMaterial);

/// The background gravity solve of the solid view.
fn sag_job() -> LatestJob<SagInputs, Result<SagRun, String>> {
    LatestJob::new(
        |_: &SagInputs| "gravity: assembling, factorizing and solving K Δ = G".to_string(),
        |(mesh, fixed, material): SagInputs, _p| {
            let start = std::time::Instant::now();
            let solver = GravitySolver::new(&*mesh, &material, &fixed).map_err(|e| e.to_string())?;
            let sag = solver.solve(&*mesh, &material).map_err(|e| e.to_string())?;
            let seconds = start.elapsed().as_secs_f64();
            let energy = crate::fem::strain_energy_density(&*mesh, &material, &sag.displacement);
            let (energy_colors, energy_range) = crate::draw::log_colors(&energy);
            Ok(SagRun {
                sag,
                material,
                seconds,
                energy,
                energy_colors,
                energy_range,
            })
        },
    )
}

/// How many picked points are kept (two: a pair of contact points).
pub const MAX_PICKS: usize = 2;

impl std::fmt::Debug for SolidBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SolidBench")
            .field("source", &self.source)
            .field("nodes", &self.mesh.num_vertices())
            .field("fixed", &self.fixed.len())
            .field("picked", &self.picked)
            .finish()
    }
}

impl SolidBench {
    /// A solid read from a file and set on the table ([`crate::io::load_solid`]), on the
    /// scene's support; starts the gravity solve.
    pub fn placed(
        placed: crate::io::PlacedSolid,
        scene: &SolidScene,
        source: String,
    ) -> Result<Self, String> {
        let mut b = Self::new(placed.mesh, scene, source)?;
        b.placement = placed.placement;
        b.resting_support = placed.resting.map(|f| f.support.len());
        b.meshed_at = placed.meshed_at;
        b.defects = placed.defects;
        if b.meshed_at.is_some() {
            b.edge_range = Some(edge_range(&b.mesh));
        }
        Ok(b)
    }

    /// The solid of `scene` on its support; starts the gravity solve.
    pub fn new(mesh: TetMesh3d, scene: &SolidScene, source: String) -> Result<Self, String> {
        let fixed = scene
            .support
            .nodes(&mesh)
            .map_err(|e| format!("cannot hold the solid: {e}"))?;
        let mut b = Self {
            info: SolidInfo::of(&mesh),
            neighbours: Arc::new(mesh.face_neighbours()),
            mesh: Arc::new(mesh),
            source,
            fixed,
            sag: None,
            picked: Vec::new(),
            placement: Default::default(),
            resting_support: None,
            meshed_at: None,
            edge_range: None,
            defects: None,
            shape_revision: 0,
            job: sag_job(),
        };
        b.solve(scene.material);
        Ok(b)
    }

    /// Solves the sag for `material` in the background (once the running solve finishes).
    pub fn solve(&mut self, material: SolidMaterial) {
        self.job
            .request((self.mesh.clone(), self.fixed.clone(), material));
    }

    /// Collects a finished solve; returns an error message if it failed.
    pub fn poll(&mut self) -> Result<(), String> {
        let Some(r) = self.job.poll() else {
            return Ok(());
        };
        let run = flatten(r).map_err(|e| e.to_string())?;
        self.sag = Some(run);
        self.shape_revision += 1;
        Ok(())
    }

    /// The running solve's label and progress.
    pub fn task(&self) -> Option<(String, f64)> {
        self.job.status()
    }

    /// True when no solve is running or pending.
    pub fn is_idle(&self) -> bool {
        !self.job.is_running()
    }

    /// Stops waiting for the running solve (its result is dropped).
    pub fn cancel(&mut self) {
        self.job.abandon();
    }

    /// The true-scale displacement of every node (3 per node), if solved.
    pub fn displacement(&self) -> Option<&[f64]> {
        self.sag.as_ref().map(|r| r.sag.displacement.as_slice())
    }

    /// Vertex positions as drawn: p + exaggeration · Δ (the rest shape before the solve).
    pub fn drawn_points(&self, exaggeration: f64) -> Vec<Point3<f64>> {
        match self.displacement() {
            Some(u) => self.mesh.displaced_vertices(u, exaggeration),
            None => self.mesh.vertices().to_vec(),
        }
    }

    /// The faces drawn at vertex positions `pts` (outward triangles with the tetrahedron each
    /// belongs to): the boundary surface, or with a clipping plane the boundary of the
    /// tetrahedra behind it (surface and cut faces).
    pub fn drawn_faces(&self, clip: Option<&ClipPlane>, pts: &[Point3<f64>]) -> Vec<([usize; 3], usize)> {
        match clip {
            Some(c) => self
                .mesh
                .boundary_of(&c.kept_tets(&self.mesh, pts), &self.neighbours),
            None => self
                .mesh
                .surface_triangles()
                .iter()
                .copied()
                .zip(self.mesh.surface_triangle_tets().iter().copied())
                .collect(),
        }
    }

    /// |δ| per node (zeros before the solve).
    pub fn displacement_magnitude(&self) -> Vec<f64> {
        match self.displacement() {
            Some(u) => u
                .chunks_exact(3)
                .map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
                .collect(),
            None => vec![0.0; self.mesh.num_vertices()],
        }
    }

    /// Moves picked point `index` to surface node `node` (a drag along the surface); a node
    /// that is already the other pick is refused, so the two points stay distinct.
    pub fn move_pick(&mut self, index: usize, node: usize) -> Result<(), String> {
        if !self.mesh.is_surface_node(node) {
            return Err(format!("node {node} is not on the solid's surface"));
        }
        if index >= self.picked.len() {
            return Err(format!("there is no picked point {}", index + 1));
        }
        if self
            .picked
            .iter()
            .enumerate()
            .any(|(i, &k)| i != index && k == node)
        {
            return Ok(());
        }
        self.picked[index] = node;
        Ok(())
    }

    /// Picks surface node `node` (the oldest pick is dropped beyond [`MAX_PICKS`]).
    pub fn pick(&mut self, node: usize) -> Result<(), String> {
        if !self.mesh.is_surface_node(node) {
            return Err(format!("node {node} is not on the solid's surface"));
        }
        self.picked.retain(|&k| k != node);
        self.picked.push(node);
        if self.picked.len() > MAX_PICKS {
            self.picked.remove(0);
        }
        Ok(())
    }
}
