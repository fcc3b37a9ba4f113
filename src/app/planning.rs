//! The planning mode (Chapter 8) as plain data: a lift is planned on a background thread (the
//! trees it reports are kept for drawing), then the shortened path is executed by a slider or
//! Play. [`Planning::overlay`] turns the state into world-space lines for the view.

use std::sync::{Arc, Mutex};

use nalgebra::{Point2, Vector2, Vector3, Vector4};

use super::tasks::{BackgroundTask, JobError, flatten};
use crate::fem::Material;
use crate::mesh::TriMesh2d;
use crate::plan::{
    ConeRatioDistribution, PlanError, RingLift, RingLiftParams, RingPlan, RingPlanOptions, RrtParams,
    Sampling, SolidLiftParams, SolidPlan, SolidProblem, plan_ring,
};
use crate::scene::{PlanTarget, PlanningScene};

/// Seconds to execute the whole path when playing, and to replay the trees' growth.
pub const EXECUTE_SECONDS: f64 = 3.0;
pub const GROW_SECONDS: f64 = 1.5;

/// A finished plan.
#[derive(Debug, Clone)]
pub enum PlanOutcome {
    Ring {
        lift: Arc<RingLift>,
        plan: Arc<RingPlan>,
    },
    Solid {
        plan: Arc<SolidPlan>,
    },
}

/// Trees as reported by the planner: finger displacements Ψ with parent links.
pub type PsiTrees = [Vec<(Vector4<f64>, Option<usize>)>; 2];

/// The planning mode's state.
#[derive(Debug)]
pub struct Planning {
    pub settings: PlanningScene,
    /// Latest trees of the running planner and its iteration count.
    pub live: Arc<Mutex<(usize, PsiTrees)>>,
    pub outcome: Option<PlanOutcome>,
    pub playing: bool,
    /// Fraction of the final trees drawn (the growth is replayed after a fast plan).
    pub reveal: f64,
    pub task: Option<BackgroundTask<Result<PlanOutcome, PlanError>>>,
    /// Rest positions of the two fingers (Ψ is measured from them).
    pub finger_rest: [Point2<f64>; 2],
    /// The finger nodes of a solid.
    solid_fingers: Option<[usize; 2]>,
    /// The solid's rest vertices.
    solid_rest: Option<Arc<TriMesh2d>>,
}

/// World-space lines for the view.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlanOverlay {
    /// Closed outline of the ring (empty for solids, which are drawn as the plate).
    pub outline: Vec<Point2<f64>>,
    /// Table height and its x-extent.
    pub table: Option<(f64, f64, f64)>,
    /// Finger positions, force vectors (N) and cone axes (unit) with half-angle.
    pub fingers: [Point2<f64>; 2],
    pub forces: Vec<(Point2<f64>, Vector2<f64>)>,
    pub cones: Vec<(Point2<f64>, Vector2<f64>, f64, bool)>,
    /// Support (table) forces: point and upward force (N).
    pub supports: Vec<(Point2<f64>, f64)>,
    /// Tree edges and the two paths, as finger positions (finger 1 and finger 2).
    pub tree_edges: Vec<[Point2<f64>; 2]>,
    pub raw_path: [Vec<Point2<f64>>; 2],
    pub path: [Vec<Point2<f64>>; 2],
    /// A force scale (N per metre drawn).
    pub force_scale: f64,
}

/// The largest force of an overlay (N), at least a tiny positive value.
fn largest(o: &PlanOverlay) -> f64 {
    o.forces
        .iter()
        .map(|(_, f)| f.norm())
        .chain(o.supports.iter().map(|(_, f)| f.abs()))
        .fold(1e-300, f64::max)
}

impl Planning {
    /// Starts planning `settings.target`. For a solid: `mesh`, `material`, `mu`, the fingertip
    /// radius and the finger nodes of the scene.
    pub fn start(
        settings: PlanningScene,
        mesh: Arc<TriMesh2d>,
        material: Material,
        mu: f64,
        radius: f64,
        fingers: Option<[usize; 2]>,
    ) -> Result<Self, String> {
        let live = Arc::new(Mutex::new((0usize, PsiTrees::default())));
        let rrt = RrtParams {
            seed: settings.seed,
            ..RrtParams::default()
        };
        let solid_rest = (settings.target == PlanTarget::Solid).then(|| mesh.clone());
        let (task, finger_rest) = match settings.target {
            PlanTarget::Ring => {
                let lift = Arc::new(
                    RingLift::section_8_4(120, 0.0, RingLiftParams::default()).map_err(|e| e.to_string())?,
                );
                let rest = lift.setup.displacement(&Vector4::zeros());
                let [_, _, p3, p4] = lift.setup.nodes;
                let finger_rest =
                    [p3, p4].map(|k| lift.ring.nodes()[k] + Vector2::new(rest[2 * k], rest[2 * k + 1]));
                let sampling = if settings.biased {
                    Sampling::ConeBiased(
                        ConeRatioDistribution::new([0.0, 0.0], [0.5, 0.5]).map_err(|e| e.to_string())?,
                    )
                } else {
                    Sampling::Uniform
                };
                let live2 = live.clone();
                let task = BackgroundTask::spawn("planning the ring lift (RRT)", move |progress| {
                    let options = RingPlanOptions {
                        rrt,
                        sampling,
                        ..RingPlanOptions::default()
                    };
                    let plan = plan_ring(&lift, &options, progress, &mut |trees, it| {
                        let psi = trees.clone().map(|t| {
                            t.nodes
                                .iter()
                                .zip(&t.parent)
                                .map(|(q, p)| (RingLift::expand(&Vector3::from_column_slice(q)), *p))
                                .collect()
                        });
                        if let Ok(mut g) = live2.lock() {
                            *g = (it, psi);
                        }
                    })?;
                    Ok(PlanOutcome::Ring {
                        lift,
                        plan: Arc::new(plan),
                    })
                });
                (task, finger_rest)
            }
            PlanTarget::Solid => {
                let Some(f) = fingers.filter(|f| f[0] != f[1] && f.iter().all(|&k| k < mesh.num_vertices()))
                else {
                    return Err("place both fingers on the object before planning its lift".into());
                };
                let v = mesh.vertices();
                let finger_rest = [v[f[0]], v[f[1]]];
                let depth = 0.05 * (v[f[0]] - v[f[1]]).norm();
                let params = SolidLiftParams {
                    fingers: f,
                    radius,
                    mu,
                    kappa: 1.0,
                    depth,
                    max_rounds: 10,
                    tolerance: 1e-9,
                };
                let material = Material {
                    density: if material.density > 0.0 {
                        material.density
                    } else {
                        30.0
                    },
                    ..material
                };
                let task =
                    BackgroundTask::spawn("planning the solid lift (contacts, RRT)", move |progress| {
                        let problem = SolidProblem::new(mesh, &material, params)?;
                        let plan = problem.plan(&rrt, 0.5, progress)?;
                        Ok(PlanOutcome::Solid { plan: Arc::new(plan) })
                    });
                (task, finger_rest)
            }
        };
        Ok(Self {
            settings,
            live,
            outcome: None,
            playing: false,
            reveal: 0.0,
            task: Some(task),
            finger_rest,
            solid_fingers: fingers,
            solid_rest,
        })
    }

    /// Collects the finished plan; true when it arrived this call. Errors are returned.
    pub fn poll(&mut self) -> Result<bool, JobError<PlanError>> {
        let Some(t) = self.task.as_mut() else {
            return Ok(false);
        };
        let Some(r) = t.poll() else {
            return Ok(false);
        };
        // A plan cancelled after it finished (the cancel raced the last iteration) is still
        // cancelled: what the user asked for, whatever the timing.
        let cancelled = t.progress.is_cancelled();
        self.task = None;
        if cancelled {
            return Err(JobError::Failed(PlanError::Cancelled));
        }
        let outcome = flatten(r)?;
        // A solid's fingers start where the gripped (squeezed) state puts their nodes.
        if let (PlanOutcome::Solid { plan }, Some(f), Some(mesh)) =
            (&outcome, self.solid_fingers, &self.solid_rest)
        {
            let u = plan.lift.displacement(&Vector2::zeros());
            let v = mesh.vertices();
            self.finger_rest = f.map(|k| v[k] + Vector2::new(u[2 * k], u[2 * k + 1]));
        }
        self.outcome = Some(outcome);
        Ok(true)
    }

    /// Advances the growth replay and the execution.
    pub fn advance(&mut self, dt: f64) -> bool {
        if self.outcome.is_none() {
            return false;
        }
        let mut changed = false;
        if self.reveal < 1.0 {
            self.reveal = (self.reveal + dt / GROW_SECONDS).min(1.0);
            changed = true;
        }
        if self.playing {
            self.settings.t += dt / EXECUTE_SECONDS;
            if self.settings.t >= 1.0 {
                self.settings.t = 1.0;
                self.playing = false;
            }
            changed = true;
        }
        changed
    }

    /// The finger displacement at the current execution point.
    pub fn psi(&self) -> Option<Vector4<f64>> {
        match self.outcome.as_ref()? {
            PlanOutcome::Ring { plan, .. } => Some(crate::plan::point_along(&plan.path, self.settings.t).0),
            PlanOutcome::Solid { plan } => Some(plan.lift.psi(&self.phi()?)),
        }
    }

    /// The solid's state (s, l) at the current execution point.
    pub fn phi(&self) -> Option<Vector2<f64>> {
        match self.outcome.as_ref()? {
            PlanOutcome::Solid { plan } => Some(crate::plan::point_along(&plan.path, self.settings.t).0),
            PlanOutcome::Ring { .. } => None,
        }
    }

    /// The solid's displacement field at the current execution point.
    pub fn solid_displacement(&self) -> Option<Vec<f64>> {
        match self.outcome.as_ref()? {
            PlanOutcome::Solid { plan } => Some(plan.lift.displacement(&self.phi()?)),
            PlanOutcome::Ring { .. } => None,
        }
    }

    /// Cone ratios (≤ 1 inside) and support forces at the current execution point.
    pub fn readout(&self) -> Option<([f64; 2], Vec<f64>)> {
        match self.outcome.as_ref()? {
            PlanOutcome::Ring { lift, .. } => {
                let psi = self.psi()?;
                let s = lift.support_forces(&psi);
                Some((lift.cone_ratios(&psi), vec![s.x, s.y]))
            }
            PlanOutcome::Solid { plan } => {
                let phi = self.phi()?;
                Some((plan.lift.cone_ratios(&phi), vec![plan.lift.forces(&phi).1]))
            }
        }
    }

    /// The trees to draw: the live ones while planning, the final ones (partly, while the
    /// growth is replayed) afterwards.
    pub fn trees(&self) -> PsiTrees {
        match &self.outcome {
            None => self.live.lock().map(|g| g.1.clone()).unwrap_or_default(),
            Some(PlanOutcome::Ring { plan, .. }) => {
                let n: usize = plan.trees.iter().map(Vec::len).sum();
                let shown = (self.reveal * n as f64).ceil() as usize;
                let first = shown.min(plan.trees[0].len());
                [
                    plan.trees[0][..first].to_vec(),
                    plan.trees[1][..(shown - first).min(plan.trees[1].len())].to_vec(),
                ]
            }
            Some(PlanOutcome::Solid { plan }) => plan.trees.clone().map(|t| {
                t.nodes
                    .iter()
                    .zip(&t.parent)
                    .map(|(q, p)| (plan.lift.psi(&Vector2::new(q[0], q[1])), *p))
                    .collect()
            }),
        }
    }

    /// World-space geometry of the current state (`solid_points`: the solid's drawn vertices).
    pub fn overlay(&self, solid_points: &[Point2<f64>]) -> PlanOverlay {
        let finger_at =
            |psi: &Vector4<f64>, i: usize| self.finger_rest[i] + Vector2::new(psi[2 * i], psi[2 * i + 1]);
        let mut o = PlanOverlay::default();
        for tree in self.trees() {
            for (psi, parent) in &tree {
                if let Some(k) = parent
                    && let Some((pp, _)) = tree.get(*k)
                {
                    for i in 0..2 {
                        o.tree_edges.push([finger_at(psi, i), finger_at(pp, i)]);
                    }
                }
            }
        }
        let Some(psi) = self.psi() else {
            o.fingers = self.finger_rest;
            return o;
        };
        o.fingers = [finger_at(&psi, 0), finger_at(&psi, 1)];
        let done = self.reveal >= 1.0;
        match self.outcome.as_ref().expect("psi implies an outcome") {
            PlanOutcome::Ring { lift, plan } => {
                let u = lift.setup.displacement(&psi);
                let p = lift.ring.nodes();
                o.outline = (0..p.len())
                    .map(|k| p[k] + Vector2::new(u[2 * k], u[2 * k + 1]))
                    .collect();
                let [p1, p2, _, _] = lift.setup.nodes;
                let y = p[p1].y;
                let (lo, hi) = p.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
                    (a.min(q.x), b.max(q.x))
                });
                o.table = Some((y, lo - 0.2 * (hi - lo), hi + 0.2 * (hi - lo)));
                let f = lift.finger_forces(&psi);
                let n = lift.normals(&psi);
                let ratios = lift.cone_ratios(&psi);
                for i in 0..2 {
                    o.forces.push((o.fingers[i], f[i]));
                    o.cones.push((
                        o.fingers[i],
                        n[i].normalize(),
                        lift.half_angle(),
                        ratios[i] <= 1.0 + 1e-6,
                    ));
                }
                let s = lift.support_forces(&psi);
                o.supports = vec![(o.outline[p1], s.x), (o.outline[p2], s.y)];
                o.force_scale = 0.2 * (hi - lo) / largest(&o).max(lift.setup.rest_support.norm());
                if done {
                    for (line, out) in [(&plan.raw_path, &mut o.raw_path), (&plan.path, &mut o.path)] {
                        for (i, o) in out.iter_mut().enumerate() {
                            *o = line.iter().map(|q| finger_at(q, i)).collect();
                        }
                    }
                }
            }
            PlanOutcome::Solid { plan } => {
                let lift = &plan.lift;
                let phi = self.phi().expect("a solid outcome");
                let (forces, table) = lift.forces(&phi);
                for ((k, _), f) in lift.contacts.iter().zip(&forces) {
                    if let Some(q) = solid_points.get(*k) {
                        o.forces.push((*q, *f));
                    }
                }
                let ratios = lift.cone_ratios(&phi);
                for (i, ratio) in ratios.iter().enumerate() {
                    let (n, count) = lift
                        .contacts
                        .iter()
                        .zip(&lift.normals)
                        .filter(|((_, f), _)| *f as usize == i + 1)
                        .fold((Vector2::zeros(), 0), |(a, c), (_, n)| (a + n, c + 1));
                    if count > 0 {
                        let half = lift.half_angle();
                        o.cones
                            .push((o.fingers[i], n.normalize(), half, *ratio <= 1.0 + 1e-6));
                    }
                }
                if let Some(q) = solid_points.get(lift.low) {
                    let (lo, hi) = solid_points
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                            (a.min(p.x), b.max(p.x))
                        });
                    o.table = Some((q.y, lo - 0.2 * (hi - lo), hi + 0.2 * (hi - lo)));
                    o.supports = vec![(*q, table)];
                    o.force_scale = 0.2 * (hi - lo) / largest(&o).max(0.1 * lift.weight());
                }
                if done {
                    for (line, out) in [(&plan.raw_path, &mut o.raw_path), (&plan.path, &mut o.path)] {
                        for (i, o) in out.iter_mut().enumerate() {
                            *o = line.iter().map(|q| finger_at(&lift.psi(q), i)).collect();
                        }
                    }
                }
            }
        }
        o
    }
}
