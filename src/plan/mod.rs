//! Planning finger paths that lift an object (thesis Chapter 8).
//!
//! - [`poly`]: low-degree polynomials and their real roots on an interval (no starting guess);
//! - [`ring_lift`]: the ring lift problem of §8.2 — constraints (8.33)–(8.37) as polynomials in the
//!   finger displacement Ψ, the minimum-work goal (8.38)–(8.42);
//! - [`rrt`]: bidirectional RRT with exact segment checks and the thesis's shortcutting;
//! - [`sampler`]: the truncated normal of the stability-biased sampling (8.43);
//! - [`plate_lift`]: solid (plate) objects (§8.3) in the (squeeze, lift) plane with area contact.
//!
//! [`plan_ring`] puts them together: goal, raw and shortened paths, the straight path's failure
//! point and dense samples of the shortened path.

pub mod plate_lift;
pub mod poly;
pub mod ring_lift;
pub mod rrt;
pub mod sampler;

use nalgebra::{SVector, Vector2, Vector3, Vector4};
use rand::RngExt;

pub use plate_lift::{SolidLift, SolidLiftParams, SolidPlan, SolidProblem};
pub use ring_lift::{Goal, RingLift, RingLiftParams};
pub use rrt::{ConfigurationSpace, RrtOutcome, RrtParams, Tree, rrt_connect, shortcut};
pub use sampler::{ConeRatioDistribution, TruncatedNormal};

use crate::lift::LiftError;
use crate::solve::SolveError;
use crate::task::Progress;
use crate::thin_ring::RingError;

/// The random generator of the planners (xoshiro256++, seeded: runs are reproducible).
pub type PlanRng = rand::rngs::Xoshiro256PlusPlus;

/// Errors of planning.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error(transparent)]
    Lift(#[from] LiftError),
    #[error(transparent)]
    Ring(#[from] RingError),
    #[error(transparent)]
    Solve(#[from] SolveError),
    #[error(transparent)]
    Fem(#[from] crate::fem::FemError),
    #[error(transparent)]
    Grasp(#[from] crate::grasp::GraspError),
    #[error(transparent)]
    Contact(#[from] crate::contact2d::AreaContactError),
    #[error("invalid {name} = {value}")]
    InvalidParameter { name: &'static str, value: f64 },
    /// C2 lost rank (Theorem 8 fails): the supports do not constrain the lift.
    #[error("the support block C2 of the reduced stiffness is rank deficient (Theorem 8 fails)")]
    RankDeficientC2,
    /// No state on the lift line keeps both finger forces inside their cones.
    #[error(
        "no finger displacement lifts the object with both forces inside their cones \
         (mu = {mu}, kappa = {kappa}); move the fingers lower or raise mu"
    )]
    NoLiftState { mu: f64, kappa: f64 },
    /// A start or goal with the wrong length or a non-finite entry.
    #[error("the {0} configuration has the wrong dimension or a non-finite entry")]
    BadConfiguration(&'static str),
    /// The start or goal violates a constraint.
    #[error("the {0} configuration violates a constraint")]
    NotFree(&'static str),
    #[error("no path found in {iterations} iterations")]
    NotFound { iterations: usize },
    #[error("planning was cancelled")]
    Cancelled,
    /// The area-contact squeeze that estimates the contacts stopped before its depth.
    #[error(
        "the squeeze to depth {depth:.4e} m failed at {reached:.4e} m ({reason}): no lift can be planned on its partial state"
    )]
    SqueezeFailed {
        depth: f64,
        reached: f64,
        reason: String,
    },
}

/// How the planner draws configurations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sampling {
    /// Uniform in the planning box.
    Uniform,
    /// Stability-biased (8.43): the cone-angle ratios follow truncated normals on [0, 1]².
    ConeBiased(ConeRatioDistribution),
}

/// The ring lift problem as a 3D configuration space: reduced coordinates q (Ψ = B q, the
/// x-translation removed) inside an axis-aligned box.
#[derive(Debug, Clone)]
pub struct RingSpace<'a> {
    pub lift: &'a RingLift,
    pub lo: Vector3<f64>,
    pub hi: Vector3<f64>,
    pub sampling: Sampling,
    fallbacks: std::cell::Cell<usize>,
}

impl<'a> RingSpace<'a> {
    /// The box around the segment from 0 to the goal, enlarged by `margin` × |goal| per side.
    pub fn around_goal(lift: &'a RingLift, goal: &Vector4<f64>, margin: f64, sampling: Sampling) -> Self {
        let q = RingLift::reduce(goal);
        let m = margin * q.norm();
        Self {
            lift,
            lo: q.map(|x| x.min(0.0) - m),
            hi: q.map(|x| x.max(0.0) + m),
            sampling,
            fallbacks: std::cell::Cell::new(0),
        }
    }

    /// Biased draws that fell back to a uniform draw (no configuration found for the ratios).
    pub fn fallbacks(&self) -> usize {
        self.fallbacks.get()
    }

    fn uniform(&self, rng: &mut PlanRng) -> Vector3<f64> {
        Vector3::from_fn(|k, _| self.lo[k] + (self.hi[k] - self.lo[k]) * rng.random::<f64>())
    }

    fn inside(&self, q: &Vector3<f64>) -> bool {
        (0..3).all(|k| q[k] >= self.lo[k] && q[k] <= self.hi[k])
    }

    /// A configuration whose signed force angles over θm equal `target` (Gauss–Newton with the
    /// minimum-norm step from `q`: 2 equations in 3 unknowns), if one is found in the box.
    fn solve_angles(&self, mut q: Vector3<f64>, target: [f64; 2]) -> Option<Vector3<f64>> {
        let half = self.lift.half_angle();
        let size = (self.hi - self.lo).norm();
        let residual = |q: &Vector3<f64>| {
            let a = self.lift.force_angles(&RingLift::expand(q));
            let wrap =
                |x: f64| (x + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            Vector2::new(wrap(target[0] * half - a[0]), wrap(target[1] * half - a[1]))
        };
        for _ in 0..40 {
            let r = residual(&q);
            if r.amax() < 1e-9 {
                return self.inside(&q).then_some(q);
            }
            let h = 1e-7 * size;
            let mut jac = nalgebra::Matrix2x3::zeros();
            for k in 0..3 {
                let mut e = Vector3::zeros();
                e[k] = h;
                let d = (residual(&(q - e)) - residual(&(q + e))) / (2.0 * h);
                jac.set_column(k, &d);
            }
            let gram = jac * jac.transpose();
            let step = jac.transpose() * gram.try_inverse()? * r;
            let step = if step.norm() > 0.25 * size {
                step * (0.25 * size / step.norm())
            } else {
                step
            };
            q += step;
        }
        None
    }
}

impl ConfigurationSpace for RingSpace<'_> {
    fn dim(&self) -> usize {
        3
    }

    fn sample(&self, rng: &mut PlanRng) -> Vec<f64> {
        let Sampling::ConeBiased(dist) = self.sampling else {
            return self.uniform(rng).as_slice().to_vec();
        };
        // Keep the drawn ratios through many restarts (random sides of the normal, random
        // starts): redrawing early would under-represent ratios that are harder to reach.
        for _ in 0..20 {
            let d = dist.sample(rng);
            for _ in 0..64 {
                let signs = [0, 1].map(|_| if rng.random::<bool>() { 1.0 } else { -1.0 });
                let target = [signs[0] * d[0], signs[1] * d[1]];
                let start = self.uniform(rng);
                if let Some(q) = self.solve_angles(start, target)
                    && (!self.lift.params.keep_supports || {
                        let s = self.lift.support_forces(&RingLift::expand(&q));
                        s.x >= 0.0 && s.y >= 0.0
                    })
                {
                    return q.as_slice().to_vec();
                }
            }
        }
        self.fallbacks.set(self.fallbacks.get() + 1);
        self.uniform(rng).as_slice().to_vec()
    }

    fn first_violation(&self, a: &[f64], b: &[f64]) -> Option<f64> {
        let pa = RingLift::expand(&Vector3::from_column_slice(a));
        let pb = RingLift::expand(&Vector3::from_column_slice(b));
        self.lift.first_violation(&pa, &pb)
    }
}

/// Settings of [`plan_ring`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingPlanOptions {
    pub rrt: RrtParams,
    pub sampling: Sampling,
    /// Planning box: the segment 0 → goal enlarged by this × |goal| on every side.
    pub margin: f64,
    /// Number of dense samples of the shortened path.
    pub samples: usize,
}

impl Default for RingPlanOptions {
    fn default() -> Self {
        Self {
            rrt: RrtParams::default(),
            sampling: Sampling::Uniform,
            margin: 0.5,
            samples: 400,
        }
    }
}

/// One dense sample of a path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSample {
    /// Arc-length fraction along the path, in [0, 1].
    pub t: f64,
    pub psi: Vector4<f64>,
    /// |force angle| / atan(κμ) at p3 and p4, from the full deformed ring.
    pub cone_ratio: [f64; 2],
    /// Support forces (f1y, f2y).
    pub support_force: Vector2<f64>,
}

/// A planned lift of a ring.
#[derive(Debug, Clone, PartialEq)]
pub struct RingPlan {
    pub goal: Goal,
    /// Way-points found by the RRT, from Ψ = 0 to the goal.
    pub raw_path: Vec<Vector4<f64>>,
    /// After shortcutting.
    pub path: Vec<Vector4<f64>>,
    /// Finger work at the goal (J).
    pub work: f64,
    /// Where the straight segment 0 → goal first violates a constraint (None: it does not).
    pub straight_failure_fraction: Option<f64>,
    /// The parts of the straight segment (fractions of the goal) where every constraint holds.
    pub straight_feasible: Vec<(f64, f64)>,
    pub samples: Vec<PathSample>,
    /// Start and goal trees (in Ψ) with parent links.
    pub trees: [Vec<(Vector4<f64>, Option<usize>)>; 2],
    pub iterations: usize,
    /// Biased draws that fell back to uniform.
    pub sampling_fallbacks: usize,
}

/// Goal, RRT path, shortcut and dense samples for a ring lift.
pub fn plan_ring(
    lift: &RingLift,
    options: &RingPlanOptions,
    progress: &Progress,
    observer: &mut dyn FnMut(&[Tree; 2], usize),
) -> Result<RingPlan, PlanError> {
    if !(options.margin.is_finite() && options.margin >= 0.0) {
        return Err(PlanError::InvalidParameter {
            name: "margin",
            value: options.margin,
        });
    }
    let goal = lift.goal()?;
    let space = RingSpace::around_goal(lift, &goal.psi, options.margin, options.sampling);
    let start = [0.0; 3];
    let end = RingLift::reduce(&goal.psi);
    let out = rrt_connect(&space, &start, end.as_slice(), &options.rrt, progress, observer)?;
    let short = shortcut(&space, &out.path);
    let to_psi = |q: &Vec<f64>| RingLift::expand(&Vector3::from_column_slice(q));
    let raw_path: Vec<Vector4<f64>> = out.path.iter().map(to_psi).collect();
    let path: Vec<Vector4<f64>> = short.iter().map(to_psi).collect();
    let trees = [0, 1].map(|k| {
        let t = &out.trees[k];
        t.nodes
            .iter()
            .zip(&t.parent)
            .map(|(q, p)| (to_psi(q), *p))
            .collect()
    });
    Ok(RingPlan {
        work: goal.work,
        straight_failure_fraction: lift.first_violation(&Vector4::zeros(), &goal.psi),
        straight_feasible: lift.feasible_intervals(&Vector4::zeros(), &goal.psi),
        samples: path_samples(lift, &path, options.samples),
        goal,
        raw_path,
        path,
        trees,
        iterations: out.iterations,
        sampling_fallbacks: space.fallbacks(),
    })
}

/// Points evenly spaced in arc length along a polyline (`count` intervals, way-points added):
/// (arc-length fraction, point, direction of its segment).
pub fn arc_length_samples<const D: usize>(
    path: &[SVector<f64, D>],
    count: usize,
) -> Vec<(f64, SVector<f64, D>, SVector<f64, D>)> {
    let Some(&first) = path.first() else {
        return Vec::new();
    };
    let lengths: Vec<f64> = path.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let total: f64 = lengths.iter().sum();
    if total == 0.0 {
        return vec![(0.0, first, SVector::zeros())];
    }
    let mut ts: Vec<f64> = (0..=count.max(1))
        .map(|k| k as f64 / count.max(1) as f64)
        .collect();
    let mut acc = 0.0;
    for l in &lengths {
        acc += l;
        ts.push(acc / total);
    }
    ts.sort_by(f64::total_cmp);
    ts.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    ts.into_iter()
        .map(|t| {
            let (q, d) = point_along(path, t);
            (t, q, d)
        })
        .collect()
}

/// The point at arc-length fraction `t` ∈ [0, 1] of a polyline and the direction of its segment
/// (zero for an empty or degenerate path).
pub fn point_along<const D: usize>(path: &[SVector<f64, D>], t: f64) -> (SVector<f64, D>, SVector<f64, D>) {
    let Some(&first) = path.first() else {
        return (SVector::zeros(), SVector::zeros());
    };
    let total: f64 = path.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let mut s = t.clamp(0.0, 1.0) * total;
    let last = path.len().saturating_sub(2);
    for (k, w) in path.windows(2).enumerate() {
        let l = (w[1] - w[0]).norm();
        if s <= l || k == last {
            let u = if l > 0.0 { (s / l).min(1.0) } else { 0.0 };
            return (w[0] + (w[1] - w[0]) * u, w[1] - w[0]);
        }
        s -= l;
    }
    (first, SVector::zeros())
}

/// `count` samples evenly spaced in arc length along `path` (way-points included). Where a
/// finger force vanishes (at Ψ = 0) its ratio is the limit along the path.
pub fn path_samples(lift: &RingLift, path: &[Vector4<f64>], count: usize) -> Vec<PathSample> {
    arc_length_samples(path, count)
        .into_iter()
        .map(|(t, psi, dir)| {
            let forces = lift.finger_forces(&psi);
            let mut ratio = lift.direct_cone_ratios(&psi);
            for (i, f) in forces.iter().enumerate() {
                if f.norm_squared() == 0.0 && dir.norm() > 0.0 {
                    ratio[i] = lift.direct_cone_ratios(&(psi + dir * 1e-9))[i];
                }
            }
            PathSample {
                t,
                psi,
                cone_ratio: ratio,
                support_force: lift.support_forces(&psi),
            }
        })
        .collect()
}
