//! The linear solves of the Newton steps of a contact solve ([`StepSolver`]) and the
//! factorizations they reuse: the last solve's single-precision LU of its reduced Newton
//! matrix, kept by the model ([`LuCache`]), and that LU mapped onto the current pair set as a
//! preconditioner for BiCGSTAB ([`StaleLu`]), with the forcing term of the inexact steps.

use std::sync::atomic::Ordering::Relaxed;

use faer::Mat;
use faer::linalg::solvers::Solve;

use super::contact_types::{Body, FACTORIZATIONS, KRYLOV};

/// BiCGSTAB iterations allowed per Newton step before a fresh factorization. Measured on the
/// cup of the corpus (reduced systems of 850–1,440 unknowns: hundreds of table contacts), a
/// single-precision LU costs 6–8 iterations (each iteration is two products with the dense
/// double-precision matrix and two triangular solves); on the jelly (≤ 400 unknowns) about
/// five.
const KRYLOV_MAX: usize = 10;

/// A Newton step whose BiCGSTAB solve took more iterations than this refactorises at the next
/// step.
const KRYLOV_REFACTOR: usize = 6;

/// BiCGSTAB iterations allowed with a fresh single-precision LU of the same matrix: it
/// converges in one to three unless the matrix is too ill-conditioned for single precision
/// (contacts about to lift off a table all at once); then a double-precision LU solves the
/// step directly instead.
const KRYLOV_FRESH: usize = 4;
/// A factorised (reduced) Newton matrix, in single precision.
pub(super) type Lu = faer::linalg::solvers::PartialPivLu<f32>;

/// The last Newton factorization of a model and its pair set, reused by its next solve.
#[derive(Default)]
pub(super) struct LuCache(std::sync::Mutex<Option<CachedLu>>);

/// A factorization and the pair set it belongs to.
pub(super) type CachedLu = (Vec<(usize, Body)>, Lu);

impl LuCache {
    /// The cached factorization, leaving the cache empty.
    pub(super) fn take(&self) -> Option<CachedLu> {
        self.0.lock().ok()?.take()
    }

    fn put(&self, key: Vec<(usize, Body)>, lu: Lu) {
        if let Ok(mut g) = self.0.lock() {
            *g = Some((key, lu));
        }
    }
}

/// The forcing term of the inexact Newton steps: the relative accuracy of the linear solve at
/// a relative residual `r` (loose far from the solution, tight near it for a quadratic rate).
pub(super) fn forcing(r: f64) -> f64 {
    (0.1 * r).clamp(1e-13, 1e-2)
}

/// A dense LU of an earlier Newton matrix used as a preconditioner for the current one, held
/// in single precision (half the memory traffic of each application; BiCGSTAB works on the
/// double-precision matrix and residual, so the step keeps its accuracy): `map[i]` is the old
/// position of the current unknown i (pairs matched by (node, body), the six rigid unknowns
/// last), `usize::MAX` for unknowns the old matrix did not have.
struct StaleLu {
    key: Vec<(usize, Body)>,
    lu: Lu,
    /// The pair set the map is for.
    now: Vec<(usize, Body)>,
    map: Vec<usize>,
    old_dim: usize,
}

/// `m` rounded to single precision, column by column.
fn single_precision(m: faer::MatRef<'_, f64>) -> Mat<f32> {
    let mut out = Mat::<f32>::zeros(m.nrows(), m.ncols());
    for j in 0..m.ncols() {
        for (o, x) in out.col_mut(j).iter_mut().zip(m.col(j).iter()) {
            *o = *x as f32;
        }
    }
    out
}

impl std::fmt::Debug for StaleLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("StaleLu")
    }
}

impl StaleLu {
    /// The preconditioner from `lu` (of the pair set `old`) for the pair set `now`; `None`
    /// when fewer than half of the current pairs are in the old set.
    fn new(old: Vec<(usize, Body)>, lu: Lu, now: &[(usize, Body)]) -> Option<Self> {
        let index: std::collections::HashMap<(usize, Body), usize> =
            old.iter().enumerate().map(|(i, k)| (*k, i)).collect();
        let (no, nn) = (old.len(), now.len());
        let mut map = Vec::with_capacity(3 * nn + 6);
        let mut found = 0;
        for k in now {
            match index.get(k) {
                Some(&i) => {
                    found += 1;
                    map.extend([3 * i, 3 * i + 1, 3 * i + 2]);
                }
                None => map.extend([usize::MAX; 3]),
            }
        }
        map.extend((0..6).map(|m| 3 * no + m));
        (2 * found >= nn).then_some(Self {
            key: old,
            lu,
            now: now.to_vec(),
            map,
            old_dim: 3 * no + 6,
        })
    }

    /// The same factorization mapped onto the pair set `now`.
    fn remap(self, now: &[(usize, Body)]) -> Option<Self> {
        if self.now == now {
            Some(self)
        } else {
            Self::new(self.key, self.lu, now)
        }
    }

    /// Solves J x = rhs by BiCGSTAB with this preconditioner to the relative tolerance `eta`
    /// (an inexact Newton step); `None` if it does not converge within a few iterations (then a
    /// fresh factorization is cheaper).
    fn solve(
        &self,
        j: faer::MatRef<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        eta: f64,
        max_iters: usize,
    ) -> Option<(Mat<f64>, usize)> {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::matrix_free::{IdentityPrecond, bicgstab::BicgParams};
        let dim = j.nrows();
        let par = faer::Par::Seq;
        let right = self;
        let params = BicgParams {
            // (With `Zero`, faer 0.24's BiCGSTAB leaves its first residual unset.)
            initial_guess: faer::matrix_free::InitialGuessStatus::MaybeNonZero,
            rel_tolerance: eta,
            max_iters,
            ..Default::default()
        };
        let req = faer::matrix_free::bicgstab::bicgstab_scratch(IdentityPrecond { dim }, right, j, 1, par);
        let mut mem = MemBuffer::try_new(req).ok()?;
        let mut x = Mat::<f64>::zeros(dim, 1);
        let out = faer::matrix_free::bicgstab::bicgstab(
            x.as_mut(),
            IdentityPrecond { dim },
            right,
            j,
            rhs,
            params,
            |_| {},
            par,
            MemStack::new(&mut mem),
        );
        match out {
            Ok(info) if (0..dim).all(|i| x[(i, 0)].is_finite()) => {
                KRYLOV.fetch_add(info.iter_count, std::sync::atomic::Ordering::Relaxed);
                Some((x, info.iter_count))
            }
            _ => {
                KRYLOV.fetch_add(max_iters, std::sync::atomic::Ordering::Relaxed);
                None
            }
        }
    }

    fn precondition(&self, mut v: faer::MatMut<'_, f64>) {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::linalg::lu::partial_pivoting::solve;
        // Sequential: at these sizes threads cost more than they save.
        let par = faer::Par::Seq;
        let mut mem = MemBuffer::new(solve::solve_in_place_scratch::<usize, f32>(self.old_dim, 1, par));
        for col in 0..v.ncols() {
            let mut old = Mat::<f32>::zeros(self.old_dim, 1);
            for (i, &o) in self.map.iter().enumerate() {
                if o != usize::MAX {
                    old[(o, 0)] = v[(i, col)] as f32;
                }
            }
            solve::solve_in_place_with_conj(
                self.lu.L(),
                self.lu.U(),
                self.lu.P(),
                faer::Conj::No,
                old.as_mut(),
                par,
                MemStack::new(&mut mem),
            );
            for (i, &o) in self.map.iter().enumerate() {
                if o != usize::MAX {
                    v[(i, col)] = old[(o, 0)] as f64;
                }
            }
        }
    }
}

impl faer::matrix_free::LinOp<f64> for StaleLu {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: faer::Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.map.len()
    }
    fn ncols(&self) -> usize {
        self.map.len()
    }
    fn apply(
        &self,
        mut out: faer::MatMut<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        _par: faer::Par,
        _stack: &mut faer::dyn_stack::MemStack,
    ) {
        out.copy_from(rhs);
        self.precondition(out);
    }
    fn conj_apply(
        &self,
        out: faer::MatMut<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        par: faer::Par,
        stack: &mut faer::dyn_stack::MemStack,
    ) {
        self.apply(out, rhs, par, stack);
    }
}

impl faer::matrix_free::Precond<f64> for StaleLu {}

impl Clone for LuCache {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl std::fmt::Debug for LuCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("LuCache")
    }
}

/// The linear solver of the reduced Newton steps: BiCGSTAB preconditioned with a stale LU
/// (of an earlier step or solve), a fresh single-precision LU when that does not converge
/// quickly, and a double-precision LU when single precision fails on a fresh one.
pub(super) struct StepSolver {
    precond: Option<StaleLu>,
    /// The last solve needed many iterations: refactorise at the next.
    refactor: bool,
    /// Single precision has failed on a fresh LU: every later step of this solve is solved by
    /// a double-precision LU (the systems are too ill-conditioned for the preconditioner).
    double: bool,
}

impl StepSolver {
    /// Starts from the factorization `cache` holds, mapped onto the pairs `key`.
    pub(super) fn new(cache: &LuCache, key: &[(usize, Body)]) -> Self {
        Self {
            precond: cache.take().and_then(|(old, lu)| StaleLu::new(old, lu, key)),
            refactor: false,
            double: false,
        }
    }

    /// Solves the reduced system `jr` x = `rhs` of the kept pairs `act_key` to the relative
    /// accuracy `eta` (the double-precision LU: exactly).
    pub(super) fn solve(
        &mut self,
        jr: &Mat<f64>,
        rhs: &Mat<f64>,
        act_key: &[(usize, Body)],
        eta: f64,
    ) -> Option<Mat<f64>> {
        let refactor = self.refactor;
        self.precond = self
            .precond
            .take()
            .and_then(|pc| pc.remap(act_key))
            .filter(|_| !refactor);
        if self.double {
            self.precond = None;
        }
        let reduced_step = self
            .precond
            .as_ref()
            .and_then(|pc| pc.solve(jr.as_ref(), rhs.as_ref(), eta, KRYLOV_MAX));
        // A preconditioner that needed many iterations is replaced at the next iteration.
        self.refactor = reduced_step.as_ref().is_some_and(|(_, k)| *k > KRYLOV_REFACTOR);
        let mut reduced_step = reduced_step.map(|(x, _)| x);
        if reduced_step.is_none() && !self.double {
            FACTORIZATIONS.fetch_add(1, Relaxed);
            let lu = single_precision(jr.as_ref()).partial_piv_lu();
            self.precond = StaleLu::new(act_key.to_vec(), lu, act_key);
            reduced_step = self
                .precond
                .as_ref()
                .and_then(|pc| pc.solve(jr.as_ref(), rhs.as_ref(), eta, KRYLOV_FRESH))
                .map(|(x, _)| x);
            self.double = reduced_step.is_none();
        }
        if reduced_step.is_none() {
            FACTORIZATIONS.fetch_add(1, Relaxed);
            let mut x = rhs.clone();
            jr.partial_piv_lu().solve_in_place(x.as_mut());
            reduced_step = Some(x);
        }
        reduced_step
    }

    /// Keeps the last factorization in `cache` for the next solve.
    pub(super) fn keep(self, cache: &LuCache) {
        if let Some(pc) = self.precond {
            cache.put(pc.key, pc.lu);
        }
    }
}
