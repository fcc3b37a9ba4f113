//! Bidirectional rapidly-exploring random trees (§8.2.5, after Kuffner and LaValle's
//! RRT-Connect) and the thesis's path shortcutting, over any configuration space whose segments
//! can be checked exactly.
//!
//! Each iteration draws a sample, extends the nearest node of one tree along the straight
//! segment toward it up to the first blocked point (the segment check is exact, so a node is
//! never placed beyond an obstacle), then tries to join the new node to the nearest node of the
//! other tree with one free segment. When that fails the other tree is extended toward the new
//! node as far as is free, and the trees swap roles.

use rand::SeedableRng;

use super::{PlanError, PlanRng};
use crate::task::Progress;

/// A configuration space with exact segment checks.
pub trait ConfigurationSpace {
    /// Number of coordinates.
    fn dim(&self) -> usize;
    /// One random configuration (the planner's sampling distribution).
    fn sample(&self, rng: &mut PlanRng) -> Vec<f64>;
    /// The first t ∈ [0, 1] at which the segment a + t (b − a) leaves the free space; None when
    /// the whole segment is free.
    fn first_violation(&self, a: &[f64], b: &[f64]) -> Option<f64>;
}

/// Planner settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrtParams {
    /// Seed of the random generator: equal seeds give equal trees and paths.
    pub seed: u64,
    /// Iterations before giving up.
    pub max_iterations: usize,
    /// Fraction of the free part of a blocked segment that an extension keeps (< 1 keeps new
    /// nodes off the boundary of the free space).
    pub backoff: f64,
}

impl Default for RrtParams {
    fn default() -> Self {
        Self {
            seed: 1,
            max_iterations: 20_000,
            backoff: 0.98,
        }
    }
}

/// A tree of configurations; node 0 is its root.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tree {
    pub nodes: Vec<Vec<f64>>,
    pub parent: Vec<Option<usize>>,
}

impl Tree {
    fn new(root: &[f64]) -> Self {
        Self {
            nodes: vec![root.to_vec()],
            parent: vec![None],
        }
    }

    fn push(&mut self, q: Vec<f64>, parent: usize) -> usize {
        self.nodes.push(q);
        self.parent.push(Some(parent));
        self.nodes.len() - 1
    }

    fn nearest(&self, q: &[f64]) -> usize {
        let d2 = |a: &[f64]| a.iter().zip(q).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
        (0..self.nodes.len())
            .min_by(|&a, &b| d2(&self.nodes[a]).total_cmp(&d2(&self.nodes[b])))
            .unwrap_or(0)
    }

    /// Node `k` back to the root.
    fn branch(&self, mut k: usize) -> Vec<Vec<f64>> {
        let mut out = vec![self.nodes[k].clone()];
        while let Some(p) = self.parent[k] {
            out.push(self.nodes[p].clone());
            k = p;
        }
        out
    }
}

/// What the planner found.
#[derive(Debug, Clone, PartialEq)]
pub struct RrtOutcome {
    /// Way-points from start to goal.
    pub path: Vec<Vec<f64>>,
    /// The start tree and the goal tree.
    pub trees: [Tree; 2],
    /// Iterations used (0 when the straight segment was free).
    pub iterations: usize,
}

fn lerp(a: &[f64], b: &[f64], t: f64) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect()
}

/// Plans a path from `start` to `goal` (both must be free). `observer` sees the trees every
/// few iterations (for live drawing); `progress` counts iterations and can cancel.
pub fn rrt_connect<S: ConfigurationSpace + ?Sized>(
    space: &S,
    start: &[f64],
    goal: &[f64],
    params: &RrtParams,
    progress: &Progress,
    observer: &mut dyn FnMut(&[Tree; 2], usize),
) -> Result<RrtOutcome, PlanError> {
    if !(params.backoff > 0.0 && params.backoff <= 1.0) {
        return Err(PlanError::InvalidParameter {
            name: "backoff (must be in (0, 1])",
            value: params.backoff,
        });
    }
    for (name, q) in [("start", start), ("goal", goal)] {
        if q.len() != space.dim() || q.iter().any(|x| !x.is_finite()) {
            return Err(PlanError::BadConfiguration(name));
        }
        if space.first_violation(q, q).is_some() {
            return Err(PlanError::NotFree(name));
        }
    }
    let mut trees = [Tree::new(start), Tree::new(goal)];
    progress.start(params.max_iterations);
    if space.first_violation(start, goal).is_none() {
        observer(&trees, 0);
        return Ok(RrtOutcome {
            path: vec![start.to_vec(), goal.to_vec()],
            trees,
            iterations: 0,
        });
    }
    let scale = start
        .iter()
        .zip(goal)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt();
    let tiny = 1e-9 * scale.max(1e-300);
    let mut rng = PlanRng::seed_from_u64(params.seed);
    // Extends `tree` from its node nearest to `target` as far as the free space allows.
    let extend = |tree: &mut Tree, target: &[f64]| -> Option<(usize, bool)> {
        let near = tree.nearest(target);
        let from = tree.nodes[near].clone();
        let (t, reached) = match space.first_violation(&from, target) {
            None => (1.0, true),
            Some(t) => (t * params.backoff, false),
        };
        let q = if reached {
            target.to_vec()
        } else {
            lerp(&from, target, t)
        };
        let moved = q
            .iter()
            .zip(&from)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        if moved <= tiny {
            return if reached { Some((near, true)) } else { None };
        }
        Some((tree.push(q, near), reached))
    };
    for it in 1..=params.max_iterations {
        if progress.is_cancelled() {
            return Err(PlanError::Cancelled);
        }
        progress.done.store(it, std::sync::atomic::Ordering::Relaxed);
        let (a, b) = if it % 2 == 1 { (0, 1) } else { (1, 0) };
        let x = space.sample(&mut rng);
        let Some((new, _)) = extend(&mut trees[a], &x) else {
            continue;
        };
        let qs = trees[a].nodes[new].clone();
        if let Some((other, reached)) = extend(&mut trees[b], &qs)
            && reached
        {
            let mut from_a = trees[a].branch(new);
            from_a.reverse();
            let to_b = trees[b].branch(other);
            // The joining configuration ends one branch and starts the other: keep it once
            // (an exact copy; a node merely near it stays, so every segment was checked).
            let mut path = from_a;
            for q in to_b {
                if path.last() != Some(&q) {
                    path.push(q);
                }
            }
            if a == 1 {
                path.reverse();
            }
            observer(&trees, it);
            return Ok(RrtOutcome {
                path,
                trees,
                iterations: it,
            });
        }
        if it % 16 == 0 {
            observer(&trees, it);
        }
    }
    observer(&trees, params.max_iterations);
    Err(PlanError::NotFound {
        iterations: params.max_iterations,
    })
}

/// The thesis's linear-time shortcutting: walk the path once and drop every way-point whose
/// neighbours (the last kept one and the next) are joined by a free segment.
pub fn shortcut<S: ConfigurationSpace + ?Sized>(space: &S, path: &[Vec<f64>]) -> Vec<Vec<f64>> {
    if path.len() <= 2 {
        return path.to_vec();
    }
    let mut out = vec![path[0].clone()];
    for i in 1..path.len() - 1 {
        let last = out.last().expect("the start is kept");
        if space.first_violation(last, &path[i + 1]).is_some() {
            out.push(path[i].clone());
        }
    }
    out.push(path[path.len() - 1].clone());
    out
}
