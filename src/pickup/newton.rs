//! The semismooth Newton method of one contact solve of [`super::contact3d`]: the unknowns are
//! the tracked pairs' forces f and the six rigid coefficients b, the displacements of the
//! pairs' nodes u = W f + γ K⁺G + N b, and each pair's residual is its Alart–Curnier function
//! (the module documentation of [`super::contact3d`]).
//!
//! By phase: [`System`] holds what one solve reads (the pairs, their rigid-mode rows, the
//! compliance block W gathered for their nodes, the weight's displacement, each pair's
//! augmentation, the scales) and computes W x, the pairs' displacements, their local
//! quantities ([`Local`]), the residual with its linearization and the Newton system reduced to
//! the pairs in contact; `lu_cache`'s `StepSolver` solves that system; [`System::line_search`]
//! backtracks along the step; [`System::solution`] assembles the converged state. [`solve`]
//! drives them.

use std::sync::atomic::Ordering::Relaxed;

use faer::Mat;
use nalgebra::{Matrix3, Point3, Vector3};

use super::contact_types::{
    Bodies, Body, Contact3dError, ContactSolution, ITERATIONS, Pair, SOLVES, Start, Status,
};
use super::lu_cache::{LuCache, StepSolver, forcing};
use crate::solve::RigidModes3d;

/// Newton iterations after which a solve must keep making progress, and the window over
/// which it must: the best residual of the last `STALL_WINDOW` iterations at most a tenth of
/// the best before them.
const STALL_START: usize = 40;
const STALL_WINDOW: usize = 25;

/// Relative tolerance of the Newton solve (on forces, relative to the weight).
const NEWTON_TOL: f64 = 1e-10;
/// Relative margin by which |q| must exceed μτ for a converged pair to count as slipping: ten
/// times the Newton tolerance, so that a pair resting on its cone's boundary without moving
/// (|q| = μτ to the solve's accuracy) is classified by the physics, not by round-off (a
/// mirrored run otherwise reported a stick → slip the original run did not).
const STATUS_TOL: f64 = 10.0 * NEWTON_TOL;

/// The augmentation of the Alart–Curnier functions in one Newton solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Augmentation {
    /// The model's r for every pair (the inverse mean diagonal compliance of the candidates).
    Uniform,
    /// Each pair's own: the inverse mean diagonal compliance of its node.
    PerPair,
}

/// A pair tracked in a solve: its node's candidate index, the body, the node's position in the
/// body's frame in the previous state, and its initial force.
pub(super) type Tracked = (usize, Body, Vector3<f64>, Vector3<f64>);

/// What a Newton solve reads of the model (`ContactSolid`'s fields, borrowed).
pub(super) struct Model<'a> {
    /// The reference (gravity-free) vertex positions.
    pub(super) reference: &'a [Point3<f64>],
    /// The candidate contact nodes.
    pub(super) candidates: &'a [usize],
    pub(super) modes: &'a RigidModes3d,
    /// K⁺G (3n).
    pub(super) kg: &'a [f64],
    /// NᵀG.
    pub(super) ntg: &'a [f64; 6],
    /// The object's weight m g (N).
    pub(super) weight: f64,
    /// K⁺ between candidate DOFs (3m × 3m), rigid part removed.
    pub(super) w: &'a Mat<f64>,
    pub(super) mu_finger: f64,
    pub(super) mu_table: f64,
    /// The model's augmentation r (N/m).
    pub(super) r: f64,
    /// The last Newton factorization, reused while the pair set is the same.
    pub(super) lu_cache: &'a LuCache,
}

impl Model<'_> {
    /// Friction coefficient of a body.
    fn mu(&self, body: Body) -> f64 {
        if body == Body::Table {
            self.mu_table
        } else {
            self.mu_finger
        }
    }
}

/// A Newton restart: frozen branches, forces and rigid coefficients.
type Restart = (Vec<Status>, Vec<Vector3<f64>>, [f64; 6]);

/// One Newton linearization of the pairs' Alart–Curnier residuals: J = A + B [W N] with
/// 3 × 3 blocks per pair, and the branch each pair was evaluated on.
#[derive(Default)]
struct Linearization {
    a: Vec<Matrix3<f64>>,
    b: Vec<Matrix3<f64>>,
    branch: Vec<Status>,
}

/// The local contact quantities of a pair at (f, u): gap, normal, τ = f_N − r g_N,
/// q = f_T − r Δs_T, and the natural branch of the Alart–Curnier function.
struct Local {
    g_n: f64,
    n: Vector3<f64>,
    f_n: f64,
    f_t: Vector3<f64>,
    tau: f64,
    q: Vector3<f64>,
    mu: f64,
    /// The pair's augmentation.
    r: f64,
}

impl Local {
    fn natural(&self) -> Status {
        if self.tau <= 0.0 {
            Status::Free
        } else if self.q.norm() <= self.mu * self.tau {
            Status::Stick
        } else {
            Status::Slip
        }
    }

    /// Whether `status` is consistent with these quantities to a relative `tol`.
    fn admits(&self, status: Status, scale: f64, tol: f64) -> bool {
        let t = tol * scale;
        match status {
            Status::Free => self.tau <= t,
            Status::Stick => self.tau >= -t && self.q.norm() <= self.mu * self.tau + t,
            Status::Slip => self.tau >= -t && self.q.norm() >= self.mu * self.tau - t,
        }
    }
}

/// The Alart–Curnier residual of one pair on `branch`, with its derivatives in f (A) and
/// in u at frozen normal (B).
fn ac_residual(l: &Local, branch: Status) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let (n, f_n, f_t, q, g_n, mu, r) = (l.n, l.f_n, l.f_t, l.q, l.g_n, l.mu, l.r);
    let pt = Matrix3::identity() - n * n.transpose();
    let qn = q.norm();
    let (proj, a_t, b_t) = match branch {
        Status::Free => (Vector3::zeros(), pt, Matrix3::zeros()),
        Status::Stick => (q, Matrix3::zeros(), pt * r),
        Status::Slip if qn > 0.0 => {
            let rad = mu * l.tau;
            let qh = q / qn;
            let k = rad / qn;
            let m = (Matrix3::identity() - qh * qh.transpose()) * k;
            let a = pt - (m * pt + qh * n.transpose() * mu);
            let bb = m * pt * r + qh * n.transpose() * (r * mu);
            (qh * rad, a, bb)
        }
        Status::Slip => (Vector3::zeros(), pt, Matrix3::zeros()),
    };
    let (r_n, a_n, b_n) = if branch == Status::Free {
        (f_n, n, Vector3::zeros())
    } else {
        (r * g_n, Vector3::zeros(), n * r)
    };
    (
        n * r_n + (f_t - proj),
        n * a_n.transpose() + a_t,
        n * b_n.transpose() + b_t,
    )
}

fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// A Newton iterate: the pairs' forces f, the rigid coefficients b, W f and the residual there.
/// W f is carried with f: a step δ updates it by W δ, and the line search's trials along δ are
/// linear in W δ, so each Newton iteration costs one product with W.
struct Iterate {
    f: Vec<Vector3<f64>>,
    b: [f64; 6],
    wf: Vec<f64>,
    res: Vec<f64>,
}

/// The state of one solve's iterations.
struct Newton {
    at: Iterate,
    /// The frozen branches, if any: at a kink of the semismooth functions Newton may only
    /// creep; then the branches are frozen (a smooth system, solved by plain Newton) and checked
    /// afterwards.
    forced: Option<Vec<Status>>,
    /// A guess's statuses, for a restart with its branches frozen when the natural ones give
    /// a singular system (every pair of a just-touching object on the free branch: nothing
    /// resists its rigid motions yet).
    restart: Option<Restart>,
    iterations: usize,
    /// The residual norm at the start of each iteration.
    history: Vec<f64>,
    /// Changes of the frozen branches.
    switches: usize,
    /// Line searches in a row that made little progress on frozen branches.
    stalled: usize,
}

/// How a line search ended.
enum Search {
    /// The step (or a fraction of it) was taken; `creeping` when it made too little progress.
    Accepted { creeping: bool },
    /// It found the system singular and Newton restarted from the guess's frozen branches.
    Restarted,
}

/// What one Newton solve reads: the tracked pairs and the model's data gathered for them.
struct System<'a> {
    model: &'a Model<'a>,
    bodies: Bodies,
    gamma: f64,
    pairs: Vec<Tracked>,
    np: usize,
    /// Unknowns: three per pair and the six rigid coefficients.
    dim: usize,
    /// The force scale of the tolerance.
    scale: f64,
    /// The scale of the equilibrium rows (√n, to force units).
    eq_scale: f64,
    /// The rigid-mode rows of the pairs' nodes.
    rows: Vec<[Vec<f64>; 3]>,
    /// The augmentation of each pair.
    rs: Vec<f64>,
    /// The compliance between the pairs' DOFs (3 np × 3 np).
    wsub: Mat<f64>,
    /// γ K⁺G at the pairs' DOFs.
    base: Vec<f64>,
    /// The pairs as (node, body).
    key: Vec<(usize, Body)>,
}

/// Solves the contact problem of the tracked `pairs` with the bodies at `bodies` and weight
/// scale `gamma`, one implicit step from `prev`, Newton started as `start` says and the
/// Alart–Curnier functions augmented as `augmentation` says.
///
/// Semismooth Newton with the exact generalised Jacobian each iteration, reduced to the pairs
/// off the free branch, its systems solved by BiCGSTAB (faer) preconditioned with the last LU
/// factorization (of this or an earlier solve, pairs matched by (node, body); new pairs get the
/// identity): a status change or a new pair perturbs the Jacobian by a few rows, so a handful
/// of Krylov iterations replace a dense refactorization. A fresh LU is computed when the
/// Krylov solve does not converge quickly, or at the next step after a slow one.
pub(super) fn solve(
    model: &Model<'_>,
    prev: &ContactSolution,
    bodies: Bodies,
    gamma: f64,
    pairs: Vec<Tracked>,
    start: Start<'_>,
    augmentation: Augmentation,
) -> Result<ContactSolution, Contact3dError> {
    SOLVES.fetch_add(1, Relaxed);
    let sys = System::new(model, prev, bodies, gamma, pairs, augmentation);
    let mut steps = StepSolver::new(model.lu_cache, &sys.key);
    let mut lin = Linearization::default();
    let mut newton = sys.start(prev, start);
    loop {
        if norm_inf(&newton.at.res) <= NEWTON_TOL * sys.scale {
            if sys.accepts(&mut newton)? {
                break;
            }
            continue;
        }
        if sys.gives_up(&newton)? {
            break;
        }
        newton.iterations += 1;
        newton.history.push(norm_inf(&newton.at.res));
        ITERATIONS.fetch_add(1, Relaxed);
        let at = &newton.at;
        sys.eval(&at.f, &at.wf, &at.b, Some(&mut lin), newton.forced.as_deref());
        let (jr, rhs, act) = sys.reduced(&lin, &at.res);
        let act_key: Vec<(usize, Body)> = act.iter().map(|&p| sys.key[p]).collect();
        let eta = forcing(norm_inf(&at.res) / sys.scale);
        let Some(xr) = steps.solve(&jr, &rhs, &act_key, eta) else {
            return Err(Contact3dError::NotHeld { pairs: sys.np });
        };
        let step = sys.whole_step(&lin, &at.res, &act, &xr);
        if (0..sys.dim).any(|i| !step[(i, 0)].is_finite()) {
            if sys.restart(&mut newton) {
                continue;
            }
            return Err(Contact3dError::NotHeld { pairs: sys.np });
        }
        match sys.line_search(&mut newton, &step)? {
            Search::Restarted => continue,
            Search::Accepted { creeping: true } => sys.refreeze(&mut newton)?,
            Search::Accepted { creeping: false } => {}
        }
    }
    steps.keep(model.lu_cache);
    Ok(sys.solution(newton))
}

impl<'a> System<'a> {
    /// The pairs' data gathered from `model`: the compliance, gravity field and rigid rows of
    /// their nodes, so that u = W f + γ K⁺G + N b is one dense product per evaluation.
    fn new(
        model: &'a Model<'a>,
        prev: &ContactSolution,
        bodies: Bodies,
        gamma: f64,
        pairs: Vec<Tracked>,
        augmentation: Augmentation,
    ) -> Self {
        let np = pairs.len();
        let dim = 3 * np + 6;
        // The force scale of the tolerance: the weight carried, the forces already there, and
        // the force r·|Δc| that moving a fingertip by Δc from the last state calls for (a
        // weightless object pressed by a finger must converge too).
        let motion = (0..2)
            .filter_map(|i| Some((bodies.fingers[i]? - prev.bodies.fingers[i]?).norm()))
            .fold(0.0, f64::max);
        let scale = (gamma.abs() * model.weight)
            .max(pairs.iter().map(|p| p.3.norm()).fold(0.0, f64::max))
            .max(model.r * motion)
            .max(1e-12);
        let eq_scale = (model.reference.len() as f64).sqrt();
        let nodes: Vec<usize> = pairs.iter().map(|p| p.0).collect();
        let rows: Vec<[Vec<f64>; 3]> = nodes
            .iter()
            .map(|&c| model.modes.rows(model.candidates[c]))
            .collect();
        // The augmentation of each pair: the model's r, or the inverse of the pair node's own
        // mean diagonal compliance (the usual choice for the Alart–Curnier functions when the
        // candidates' compliances differ widely: slivers, thin feet, stiff and soft parts).
        let rs: Vec<f64> = match augmentation {
            Augmentation::Uniform => vec![model.r; np],
            Augmentation::PerPair => nodes
                .iter()
                .map(|&c| {
                    let d = (0..3).map(|a| model.w[(3 * c + a, 3 * c + a)]).sum::<f64>() / 3.0;
                    if d > 0.0 && d.is_finite() {
                        1.0 / d
                    } else {
                        model.r
                    }
                })
                .collect(),
        };
        let dofs: Vec<usize> = nodes
            .iter()
            .flat_map(|&c| [3 * c, 3 * c + 1, 3 * c + 2])
            .collect();
        let mut wsub = Mat::<f64>::zeros(3 * np, 3 * np);
        for (j, &dj) in dofs.iter().enumerate() {
            let src = model.w.col(dj);
            for (dst, &di) in wsub.col_mut(j).iter_mut().zip(&dofs) {
                *dst = src[di];
            }
        }
        let base: Vec<f64> = (0..3 * np)
            .map(|i| gamma * model.kg[3 * model.candidates[nodes[i / 3]] + i % 3])
            .collect();
        let key: Vec<(usize, Body)> = pairs.iter().map(|p| (model.candidates[p.0], p.1)).collect();
        Self {
            model,
            bodies,
            gamma,
            pairs,
            np,
            dim,
            scale,
            eq_scale,
            rows,
            rs,
            wsub,
            base,
            key,
        }
    }

    /// The first iterate: the forces and rigid coefficients of the state `start` names (else
    /// `prev`'s), its residual, and the branches frozen or kept for a restart.
    fn start(&self, prev: &ContactSolution, start: Start<'_>) -> Newton {
        let guess = start.state();
        let f: Vec<Vector3<f64>> = match guess {
            Some(g) => {
                let given: std::collections::HashMap<(usize, Body), Vector3<f64>> =
                    g.pairs.iter().map(|p| ((p.node, p.body), p.force)).collect();
                self.pairs
                    .iter()
                    .map(|p| {
                        let f = given
                            .get(&(self.model.candidates[p.0], p.1))
                            .copied()
                            .unwrap_or(p.3);
                        if f.iter().all(|x| x.is_finite()) { f } else { p.3 }
                    })
                    .collect()
            }
            None => self.pairs.iter().map(|p| p.3).collect(),
        };
        let b = match guess {
            Some(g) if g.rigid.iter().all(|x| x.is_finite()) => g.rigid,
            _ => prev.rigid,
        };
        let mut forced: Option<Vec<Status>> = None;
        let mut restart: Option<Restart> = guess.map(|g| {
            let st = self
                .pairs
                .iter()
                .map(|p| {
                    g.pairs
                        .iter()
                        .find(|q| q.node == self.model.candidates[p.0] && q.body == p.1)
                        .map_or(Status::Free, |q| q.status)
                })
                .collect();
            (st, f.clone(), b)
        });
        if let Start::Frozen(_) = start
            && let Some((st, _, _)) = restart.take()
        {
            forced = Some(st);
        }
        let wf = self.w_times(&f);
        let res = self.eval(&f, &wf, &b, None, forced.as_deref());
        Newton {
            at: Iterate { f, b, wf, res },
            forced,
            restart,
            iterations: 0,
            history: Vec::new(),
            switches: 0,
            stalled: 0,
        }
    }

    /// W x for the pairs' DOFs, x given per pair: a sum of W's columns over the nonzero
    /// entries (the free pairs, often most of those tracked near a flat base, carry none),
    /// sequential (at these sizes threads cost more than they save).
    fn w_times(&self, x: &[Vector3<f64>]) -> Vec<f64> {
        let mut y = vec![0.0; 3 * self.np];
        for (p, xp) in x.iter().enumerate() {
            for (c, &s) in xp.iter().enumerate() {
                if s != 0.0 {
                    let col = self.wsub.col(3 * p + c);
                    for (yi, wi) in y.iter_mut().zip(col.iter()) {
                        *yi += wi * s;
                    }
                }
            }
        }
        y
    }

    /// The pairs' displacements u = W f + γ K⁺G + N b from W f.
    fn pair_u(&self, wf: &[f64], b: &[f64; 6]) -> Vec<Vector3<f64>> {
        (0..self.np)
            .map(|p| {
                Vector3::from_fn(|a, _| {
                    let i = 3 * p + a;
                    let mut x = wf[i] + self.base[i];
                    for (m, bm) in b.iter().enumerate() {
                        x += self.rows[p][a][m] * bm;
                    }
                    x
                })
            })
            .collect()
    }

    /// The local contact quantities of pair p at force `f` and displacement `u`.
    fn local(&self, p: usize, f: &Vector3<f64>, u: &Vector3<f64>) -> Local {
        let (ci, body, prev_rel, _) = self.pairs[p];
        let r = self.rs[p];
        let x = self.model.reference[self.model.candidates[ci]] + u;
        let (g_n, n, rel) = self.bodies.gap(body, &x);
        let ds = rel - prev_rel;
        let ds_t = ds - n * ds.dot(&n);
        let f_n = f.dot(&n);
        let f_t = f - n * f_n;
        let tau = f_n - r * g_n;
        Local {
            g_n,
            n,
            f_n,
            f_t,
            tau,
            q: f_t - ds_t * r,
            mu: self.model.mu(body),
            r,
        }
    }

    /// The natural branches at (f, b).
    fn natural_statuses(&self, f: &[Vector3<f64>], wf: &[f64], b: &[f64; 6]) -> Vec<Status> {
        let us = self.pair_u(wf, b);
        (0..self.np)
            .map(|p| self.local(p, &f[p], &us[p]).natural())
            .collect()
    }

    /// The residual at (f, b) (on the `forced` branches, else the natural ones) and, when
    /// asked, the pairs' linearization: J = A + B [W N] with A, B block diagonal (3 × 3 per
    /// pair) and the branch each pair was evaluated on.
    fn eval(
        &self,
        f: &[Vector3<f64>],
        wf: &[f64],
        b: &[f64; 6],
        lin: Option<&mut Linearization>,
        forced: Option<&[Status]>,
    ) -> Vec<f64> {
        let np = self.np;
        let mut res = vec![0.0; self.dim];
        let us = self.pair_u(wf, b);
        let mut lin = lin;
        if let Some(l) = lin.as_deref_mut() {
            l.a.clear();
            l.b.clear();
            l.branch.clear();
        }
        for p in 0..np {
            let l = self.local(p, &f[p], &us[p]);
            let branch = forced.map(|s| s[p]).unwrap_or_else(|| l.natural());
            let (rp, a_blk, mut b_blk) = ac_residual(&l, branch);
            if lin.is_some() && self.pairs[p].1 != Body::Table && branch != Status::Free {
                self.sphere_derivative(p, &f[p], &us[p], branch, &mut b_blk);
            }
            for i in 0..3 {
                res[3 * p + i] = rp[i];
            }
            if let Some(l) = lin.as_deref_mut() {
                l.a.push(a_blk);
                l.b.push(b_blk);
                l.branch.push(branch);
            }
        }
        // Equilibrium rows: Σ N_cᵀ f + γ NᵀG = 0 (scaled by √n to force units).
        for m in 0..6 {
            let mut s = self.gamma * self.model.ntg[m];
            for (p, fp) in f.iter().enumerate() {
                for a in 0..3 {
                    s += self.rows[p][a][m] * fp[a];
                }
            }
            res[3 * np + m] = s * self.eq_scale;
        }
        res
    }

    /// B of pair p (a fingertip's) at force `f` and displacement `u` on `branch`, into `b_blk`:
    /// on a sphere the normal turns with the node, so the local residual is differentiated in
    /// u numerically (same branch) for Newton's quadratic rate.
    fn sphere_derivative(
        &self,
        p: usize,
        f: &Vector3<f64>,
        u: &Vector3<f64>,
        branch: Status,
        b_blk: &mut Matrix3<f64>,
    ) {
        let h = 1e-7 * self.bodies.radius;
        for e in 0..3 {
            let mut up = *u;
            let mut um = *u;
            up[e] += h;
            um[e] -= h;
            let rp_plus = ac_residual(&self.local(p, f, &up), branch).0;
            let rp_minus = ac_residual(&self.local(p, f, &um), branch).0;
            let col = (rp_plus - rp_minus) / (2.0 * h);
            for i in 0..3 {
                b_blk[(i, e)] = col[i];
            }
        }
    }

    /// The Newton system reduced to the pairs in contact: on the free branch the residual
    /// of a pair is its force (A = I, B = 0), so its step is −f_p and only the other pairs
    /// and the six rigid unknowns remain, with the free steps moved to the right-hand side.
    /// Returns the reduced matrix, its right-hand side and the pairs kept.
    fn reduced(&self, lin: &Linearization, res: &[f64]) -> (Mat<f64>, Mat<f64>, Vec<usize>) {
        let (np, rows, eq_scale) = (self.np, &self.rows, self.eq_scale);
        let act: Vec<usize> = (0..np).filter(|&p| lin.branch[p] != Status::Free).collect();
        let na = act.len();
        let rd = 3 * na + 6;
        let mut j = Mat::<f64>::zeros(rd, rd);
        let mut rhs = Mat::<f64>::zeros(rd, 1);
        // W (−δf_free) = W f_free for the right-hand side.
        let g: Vec<Vector3<f64>> = (0..np)
            .map(|p| {
                if lin.branch[p] == Status::Free {
                    Vector3::new(res[3 * p], res[3 * p + 1], res[3 * p + 2])
                } else {
                    Vector3::zeros()
                }
            })
            .collect();
        let wg = self.w_times(&g);
        for (ii, &p) in act.iter().enumerate() {
            let bp = &lin.b[p];
            let w3 = Vector3::new(wg[3 * p], wg[3 * p + 1], wg[3 * p + 2]);
            let corr = bp * w3;
            for a in 0..3 {
                rhs[(3 * ii + a, 0)] = -res[3 * p + a] + corr[a];
                for c in 0..3 {
                    j[(3 * ii + a, 3 * ii + c)] = lin.a[p][(a, c)];
                }
                for m in 0..6 {
                    let mut s = 0.0;
                    for e in 0..3 {
                        s += bp[(a, e)] * rows[p][e][m];
                    }
                    j[(3 * ii + a, 3 * na + m)] = s;
                    j[(3 * na + m, 3 * ii + a)] = rows[p][a][m] * eq_scale;
                }
            }
        }
        for m in 0..6 {
            let mut s = -res[3 * np + m];
            for p in 0..np {
                if lin.branch[p] == Status::Free {
                    for a in 0..3 {
                        s += rows[p][a][m] * res[3 * p + a] * eq_scale;
                    }
                }
            }
            rhs[(3 * na + m, 0)] = s;
        }
        self.add_bw(lin, &act, &mut j);
        (j, rhs, act)
    }

    /// Adds B_p W[p, kept] to the reduced matrix `j` of the kept pairs `act`: column by column
    /// over contiguous slices.
    fn add_bw(&self, lin: &Linearization, act: &[usize], j: &mut Mat<f64>) {
        let nonzero: Vec<bool> = act.iter().map(|&p| lin.b[p].iter().any(|&x| x != 0.0)).collect();
        for (jj, &q) in act.iter().enumerate() {
            for c in 0..3 {
                let wcol = self.wsub.col(3 * q + c);
                let mut jcol = j.col_mut(3 * jj + c);
                for (ii, &p) in act.iter().enumerate() {
                    if !nonzero[ii] {
                        continue;
                    }
                    let bp = &lin.b[p];
                    let w = [wcol[3 * p], wcol[3 * p + 1], wcol[3 * p + 2]];
                    for a in 0..3 {
                        jcol[3 * ii + a] += bp[(a, 0)] * w[0] + bp[(a, 1)] * w[1] + bp[(a, 2)] * w[2];
                    }
                }
            }
        }
    }

    /// The whole step from the reduced solution `xr`: −f on the free pairs, the reduced
    /// solution on the others (`act`) and the rigid unknowns.
    fn whole_step(&self, lin: &Linearization, res: &[f64], act: &[usize], xr: &Mat<f64>) -> Mat<f64> {
        let np = self.np;
        let mut step = Mat::<f64>::zeros(self.dim, 1);
        for p in 0..np {
            if lin.branch[p] == Status::Free {
                for a in 0..3 {
                    step[(3 * p + a, 0)] = -res[3 * p + a];
                }
            }
        }
        for (ii, &p) in act.iter().enumerate() {
            for a in 0..3 {
                step[(3 * p + a, 0)] = xr[(3 * ii + a, 0)];
            }
        }
        for m in 0..6 {
            step[(3 * np + m, 0)] = xr[(3 * act.len() + m, 0)];
        }
        step
    }

    /// At a residual within the tolerance: whether Newton is done. With frozen branches it is
    /// when the solution admits them; else the branches that it does not admit are set to the
    /// natural ones and Newton goes on (`false`), up to a limit.
    fn accepts(&self, n: &mut Newton) -> Result<bool, Contact3dError> {
        let Some(st) = &n.forced else {
            return Ok(true);
        };
        // Accept the frozen branches if the solution admits them.
        let at = &n.at;
        let us = self.pair_u(&at.wf, &at.b);
        let bad: Vec<usize> = (0..self.np)
            .filter(|&p| !self.local(p, &at.f[p], &us[p]).admits(st[p], self.scale, 1e-7))
            .collect();
        if bad.is_empty() {
            return Ok(true);
        }
        n.switches += 1;
        if n.switches > 8 {
            // Branches cycling at a kink: accept the natural branches when
            // their residual is as small (the pair sits on the boundary).
            let natural = self.eval(&at.f, &at.wf, &at.b, None, None);
            if norm_inf(&natural) <= 1e2 * NEWTON_TOL * self.scale {
                n.forced = None;
                return Ok(true);
            }
            return Err(Contact3dError::NoConvergence {
                iterations: n.iterations,
                residual: norm_inf(&natural),
            });
        }
        let mut st = st.clone();
        let nat = self.natural_statuses(&at.f, &at.wf, &at.b);
        for p in bad {
            st[p] = nat[p];
        }
        n.forced = Some(st);
        n.at.res = self.eval(&n.at.f, &n.at.wf, &n.at.b, None, n.forced.as_deref());
        Ok(false)
    }

    /// Before an iteration: whether Newton stops here, accepting the iterate (`true`) or
    /// failing (an error).
    fn gives_up(&self, n: &Newton) -> Result<bool, Contact3dError> {
        // A solve whose best residual has not fallen tenfold in its last 25 iterations is
        // cycling among branches (contacts lifting off a table all at once): it ends here,
        // as a shorter step (the caller's remedy) is cheaper than more iterations. Every
        // converging solve of the corpus and the built-in scenes passes this test.
        if n.iterations >= STALL_START {
            let (old, recent) = n.history.split_at(n.history.len() - STALL_WINDOW);
            let best = |h: &[f64]| h.iter().copied().fold(f64::INFINITY, f64::min);
            if best(recent) > 0.1 * best(old) {
                return Err(Contact3dError::NoConvergence {
                    iterations: n.iterations,
                    residual: norm_inf(&n.at.res),
                });
            }
        }
        if n.iterations >= 120 {
            // Semismooth Newton can stall at a kink just short of the tolerance; a residual
            // this small still meets every check of `verify`.
            if norm_inf(&n.at.res) <= 1e3 * NEWTON_TOL * self.scale {
                return Ok(true);
            }
            return Err(Contact3dError::NoConvergence {
                iterations: n.iterations,
                residual: norm_inf(&n.at.res),
            });
        }
        Ok(false)
    }

    /// Restarts from the guess's branches, frozen, and its forces and rigid coefficients, if
    /// there is a restart and no branch is frozen yet (the restart is used up either way).
    fn restart(&self, n: &mut Newton) -> bool {
        let Some((st, f0, b0)) = n.restart.take().filter(|_| n.forced.is_none()) else {
            return false;
        };
        (n.forced, n.at.f, n.at.b) = (Some(st), f0, b0);
        n.at.wf = self.w_times(&n.at.f);
        n.at.res = self.eval(&n.at.f, &n.at.wf, &n.at.b, None, n.forced.as_deref());
        true
    }

    /// The iterate a fraction `alpha` along `step` (with W step `wstep`) from `at`.
    fn trial(
        &self,
        at: &Iterate,
        forced: Option<&[Status]>,
        step: &Mat<f64>,
        wstep: &[f64],
        alpha: f64,
    ) -> Iterate {
        let f: Vec<Vector3<f64>> =
            at.f.iter()
                .enumerate()
                .map(|(p, fp)| {
                    fp + Vector3::new(step[(3 * p, 0)], step[(3 * p + 1, 0)], step[(3 * p + 2, 0)]) * alpha
                })
                .collect();
        let mut b = at.b;
        for (m, x) in b.iter_mut().enumerate() {
            *x += alpha * step[(3 * self.np + m, 0)];
        }
        let wf: Vec<f64> = at.wf.iter().zip(wstep).map(|(x, d)| x + alpha * d).collect();
        let res = self.eval(&f, &wf, &b, None, forced);
        Iterate { f, b, wf, res }
    }

    /// Backtracking on the residual norm along `step`: takes the first fraction that lowers it
    /// enough. Ends Newton (the object is not held) when even a tiny fraction makes it grow
    /// far beyond the scale, unless the guess's frozen branches are there to restart from.
    fn line_search(&self, n: &mut Newton, step: &Mat<f64>) -> Result<Search, Contact3dError> {
        let np = self.np;
        let step_f: Vec<Vector3<f64>> = (0..np)
            .map(|p| Vector3::new(step[(3 * p, 0)], step[(3 * p + 1, 0)], step[(3 * p + 2, 0)]))
            .collect();
        let wstep = self.w_times(&step_f);
        let r0 = n.at.res.iter().map(|x| x * x).sum::<f64>();
        let mut alpha = 1.0;
        loop {
            let t = self.trial(&n.at, n.forced.as_deref(), step, &wstep, alpha);
            let r1 = t.res.iter().map(|x| x * x).sum::<f64>();
            if r1 <= (1.0 - 1e-4 * alpha) * r0 || alpha < 1e-6 {
                if alpha < 1e-6 && r1 > r0 && r1.sqrt() / self.scale > 1e3 {
                    // A singular system makes no progress: the object is not held (unless
                    // the guess's branches, frozen, hold it: then Newton goes on from there).
                    if self.restart(n) {
                        return Ok(Search::Restarted);
                    }
                    return Err(Contact3dError::NotHeld { pairs: np });
                }
                n.at = t;
                // Frozen branches that hold Newton back (a pair frozen sliding that has
                // come to rest: its cone-edge law is sharply curved there) for five steps
                // in a row are frozen anew at the natural branches.
                if n.forced.is_some() {
                    n.stalled = if r1 > 0.81 * r0 { n.stalled + 1 } else { 0 };
                    return Ok(Search::Accepted {
                        creeping: n.stalled >= 5,
                    });
                }
                return Ok(Search::Accepted {
                    creeping: r1 > 0.25 * r0 && n.iterations > 4,
                });
            }
            alpha *= 0.5;
        }
    }

    /// After a creeping step: the branches frozen at the natural ones (a switch when some were
    /// frozen already, up to a limit).
    fn refreeze(&self, n: &mut Newton) -> Result<(), Contact3dError> {
        if n.forced.is_some() {
            n.switches += 1;
            n.stalled = 0;
            if n.switches > 8 {
                return Err(Contact3dError::NoConvergence {
                    iterations: n.iterations,
                    residual: norm_inf(&n.at.res),
                });
            }
        }
        n.forced = Some(self.natural_statuses(&n.at.f, &n.at.wf, &n.at.b));
        n.at.res = self.eval(&n.at.f, &n.at.wf, &n.at.b, None, n.forced.as_deref());
        Ok(())
    }

    /// The converged state: each pair's status (its frozen branch, else the natural one with
    /// the stick/slip margin [`STATUS_TOL`]), force, position and gap.
    fn solution(&self, n: Newton) -> ContactSolution {
        let Newton {
            at: Iterate { f, b, wf, .. },
            forced,
            ..
        } = n;
        let mut out = Vec::with_capacity(self.np);
        let us = self.pair_u(&wf, &b);
        for (p, &(ci, body, prev_rel, _)) in self.pairs.iter().enumerate() {
            let v = self.model.candidates[ci];
            let u = us[p];
            let chosen = forced.as_ref().map(|s| s[p]);
            let x = self.model.reference[v] + u;
            let (g_n, n, rel) = self.bodies.gap(body, &x);
            let f_n = f[p].dot(&n);
            let r = self.rs[p];
            let tau = f_n - r * g_n;
            let status = if let Some(st) = chosen {
                st
            } else if tau <= 0.0 {
                Status::Free
            } else {
                let ds_t = (Matrix3::identity() - n * n.transpose()) * (rel - prev_rel);
                let f_t = f[p] - n * f_n;
                let q = f_t - ds_t * r;
                if q.norm() <= self.model.mu(body) * tau * (1.0 + STATUS_TOL) {
                    Status::Stick
                } else {
                    Status::Slip
                }
            };
            let force = if status == Status::Free {
                Vector3::zeros()
            } else {
                f[p]
            };
            out.push(Pair {
                node: v,
                body,
                status,
                force,
                relative: rel,
                gap: g_n,
            });
        }
        ContactSolution {
            bodies: self.bodies,
            gamma: self.gamma,
            pairs: out,
            rigid: b,
        }
    }
}
