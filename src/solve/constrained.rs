//! Sparse Cholesky solves of K Δ = F with some DOFs prescribed (Dirichlet constraints).

use std::sync::{Arc, OnceLock};

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::supernodal::SupernodalLltRef;
use faer::sparse::linalg::cholesky::{SymbolicCholesky, SymbolicCholeskyRaw};
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Mat, MatMut};

use super::SolveError;
use super::factor::{Factor, Values, numeric_factor, symbolic_factor};
pub use super::factor::{MIXED_MAX_ITERS, MIXED_REL_TOL, Ordering, Precision};

/// Solution of a constrained solve.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstrainedSolution {
    /// Full displacement vector (2n), with the prescribed values at the fixed DOFs.
    pub displacement: Vec<f64>,
    /// Reaction at each fixed DOF (same order as [`ConstrainedSolver::fixed_dofs`]): the force
    /// the constraint applies, (K Δ − F) at that DOF.
    pub reactions: Vec<f64>,
}

/// K restricted to its free DOFs, factorised as L Lᵀ (faer sparse Cholesky).
///
/// The symbolic factorization (fill-reducing ordering and elimination tree) is computed once;
/// [`ConstrainedSolver::refactor`] redoes only the numeric part for a matrix with the same
/// pattern (another material on the same mesh).
#[derive(Debug, Clone)]
pub struct ConstrainedSolver {
    k: SparseColMat<usize, f64>,
    fixed: Vec<usize>,
    free: Vec<usize>,
    /// dof → index among the free DOFs, or `usize::MAX` for a fixed DOF.
    free_index: Vec<usize>,
    reduced: SymbolicSparseColMat<usize>,
    /// For each stored entry of the reduced lower triangle, its index in `k`'s values.
    value_map: Vec<usize>,
    factor: Factor,
    /// For a mixed-precision factor: the f64 factorization of the same K, made the first time
    /// a refinement fails to converge or an f64 factor is asked for.
    double: OnceLock<Result<Factor, SolveError>>,
    /// The precision asked for (refactorizations ask again).
    requested: Precision,
}

/// The symbolic half of a [`ConstrainedSolver`]: the free DOFs, the reduced pattern and the
/// symbolic Cholesky factorization for one sparsity pattern, supports and ordering — all that
/// does not need K's values, so it can be computed while K is being assembled.
#[derive(Debug, Clone)]
pub struct ConstrainedPlan {
    fixed: Vec<usize>,
    free: Vec<usize>,
    free_index: Vec<usize>,
    reduced: SymbolicSparseColMat<usize>,
    value_map: Vec<usize>,
    symbolic: Arc<SymbolicCholesky<usize>>,
    /// The pattern the plan was made for (to check the matrix given to [`Self::factor`]).
    pattern: SymbolicSparseColMat<usize>,
}

impl ConstrainedPlan {
    /// Plans the factorization of matrices with `pattern` (both triangles, sorted row
    /// indices) with the DOFs in `fixed` removed and the free DOFs in `ordering`.
    pub fn new(
        pattern: faer::sparse::SymbolicSparseColMatRef<'_, usize>,
        fixed: &[usize],
        ordering: &Ordering,
    ) -> Result<Self, SolveError> {
        let n = pattern.nrows();
        if pattern.ncols() != n {
            return Err(SolveError::DimensionMismatch {
                expected: n,
                got: pattern.ncols(),
            });
        }
        let mut fixed: Vec<usize> = fixed.to_vec();
        fixed.sort_unstable();
        fixed.dedup();
        if let Some(&d) = fixed.iter().find(|&&d| d >= n) {
            return Err(SolveError::InvalidDof { dof: d, dofs: n });
        }
        if fixed.len() >= n {
            return Err(SolveError::NothingFree);
        }
        let mut free_index = vec![0usize; n];
        let mut free = Vec::with_capacity(n - fixed.len());
        let mut fi = 0;
        for (d, slot) in free_index.iter_mut().enumerate() {
            if fi < fixed.len() && fixed[fi] == d {
                *slot = usize::MAX;
                fi += 1;
            } else {
                *slot = free.len();
                free.push(d);
            }
        }
        let (col_ptr, row_idx) = (pattern.col_ptr(), pattern.row_idx());
        let mut r_col_ptr = Vec::with_capacity(free.len() + 1);
        let mut r_row_idx = Vec::new();
        let mut value_map = Vec::new();
        r_col_ptr.push(0usize);
        for (jr, &j) in free.iter().enumerate() {
            for p in col_ptr[j]..col_ptr[j + 1] {
                let ir = free_index[row_idx[p]];
                if ir != usize::MAX && ir >= jr {
                    r_row_idx.push(ir);
                    value_map.push(p);
                }
            }
            r_col_ptr.push(r_row_idx.len());
        }
        let m = free.len();
        let reduced = SymbolicSparseColMat::new_checked(m, m, r_col_ptr, None, r_row_idx);
        let symbolic = Arc::new(symbolic_factor(&reduced, &free_index, ordering)?);
        Ok(Self {
            fixed,
            free,
            free_index,
            reduced,
            value_map,
            symbolic,
            pattern: pattern.to_owned().map_err(|_| SolveError::OutOfMemory {
                bytes: (row_idx.len() + col_ptr.len()).saturating_mul(8),
            })?,
        })
    }

    /// The fixed DOFs, sorted.
    pub fn fixed_dofs(&self) -> &[usize] {
        &self.fixed
    }

    /// Entries of the Cholesky factor the plan gives.
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }

    /// The numeric factorization of `k` (with the planned pattern), in f64.
    pub fn factor(self, k: SparseColMat<usize, f64>) -> Result<ConstrainedSolver, SolveError> {
        self.factor_with(k, Precision::Double)
    }

    /// The numeric factorization of `k` (with the planned pattern) in `precision`.
    pub fn factor_with(
        self,
        k: SparseColMat<usize, f64>,
        precision: Precision,
    ) -> Result<ConstrainedSolver, SolveError> {
        if k.symbolic().col_ptr() != self.pattern.col_ptr()
            || k.symbolic().row_idx() != self.pattern.row_idx()
        {
            return Err(SolveError::PatternMismatch);
        }
        let factor = ConstrainedSolver::factor(
            &k,
            &self.reduced,
            &self.value_map,
            &self.symbolic,
            &self.free,
            precision,
        )?;
        Ok(ConstrainedSolver {
            k,
            fixed: self.fixed,
            free: self.free,
            free_index: self.free_index,
            reduced: self.reduced,
            value_map: self.value_map,
            factor,
            double: OnceLock::new(),
            requested: precision,
        })
    }
}

impl ConstrainedSolver {
    /// Factorises K with the DOFs in `fixed` removed. `k` must store both triangles
    /// (as [`crate::fem::StiffnessAssembler`] does) with sorted row indices.
    pub fn new(k: SparseColMat<usize, f64>, fixed: &[usize]) -> Result<Self, SolveError> {
        Self::with_ordering(k, fixed, &Ordering::Amd)
    }

    /// As [`Self::new`] with a chosen fill-reducing ordering of the free DOFs.
    pub fn with_ordering(
        k: SparseColMat<usize, f64>,
        fixed: &[usize],
        ordering: &Ordering,
    ) -> Result<Self, SolveError> {
        ConstrainedPlan::new(k.symbolic(), fixed, ordering)?.factor(k)
    }

    fn factor(
        k: &SparseColMat<usize, f64>,
        reduced: &SymbolicSparseColMat<usize>,
        value_map: &[usize],
        symbolic: &Arc<SymbolicCholesky<usize>>,
        free: &[usize],
        precision: Precision,
    ) -> Result<Factor, SolveError> {
        let vals = k.val();
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(SolveError::NonFinite {
                what: "stiffness matrix",
            });
        }
        let values = match precision {
            Precision::Double => {
                let r_vals: Vec<f64> = value_map.iter().map(|&p| vals[p]).collect();
                Values::Double(numeric_factor(reduced, &r_vals, symbolic, free)?)
            }
            Precision::Mixed => {
                let r_vals: Vec<f32> = value_map.iter().map(|&p| vals[p] as f32).collect();
                match numeric_factor(reduced, &r_vals, symbolic, free) {
                    Ok(values) => Values::Single(values),
                    // K too ill-conditioned for a single-precision factorization (a pivot
                    // rounded to ≤ 0): factorise in double.
                    Err(SolveError::NotPositiveDefinite { .. }) => {
                        drop(r_vals);
                        let r_vals: Vec<f64> = value_map.iter().map(|&p| vals[p]).collect();
                        Values::Double(numeric_factor(reduced, &r_vals, symbolic, free)?)
                    }
                    Err(e) => return Err(e),
                }
            }
        };
        Ok(Factor {
            symbolic: symbolic.clone(),
            values,
        })
    }

    /// The precision of the held factorization (`Double` for a mixed-precision request whose
    /// f32 factorization failed).
    pub fn precision(&self) -> Precision {
        self.factor.precision()
    }

    /// The f64 factor: the held one, or for a mixed-precision solver the f64 factorization of
    /// the same K (made on first use, then kept).
    fn double_factor(&self) -> Result<&Factor, SolveError> {
        if self.factor.double().is_some() {
            return Ok(&self.factor);
        }
        self.double
            .get_or_init(|| {
                Self::factor(
                    &self.k,
                    &self.reduced,
                    &self.value_map,
                    &self.factor.symbolic,
                    &self.free,
                    Precision::Double,
                )
            })
            .as_ref()
            .map_err(Clone::clone)
    }

    /// Replaces K by a matrix with the same sparsity pattern and refactorises, reusing the
    /// symbolic factorization.
    pub fn refactor(&mut self, k: SparseColMat<usize, f64>) -> Result<(), SolveError> {
        self.check_pattern(&k)?;
        self.factor = Self::factor(
            &k,
            &self.reduced,
            &self.value_map,
            &self.factor.symbolic,
            &self.free,
            self.requested,
        )?;
        self.double = OnceLock::new();
        self.k = k;
        Ok(())
    }

    /// The number of factor entries `ordering` would give, from the symbolic analysis alone.
    pub fn symbolic_factor_nnz(
        k: &SparseColMat<usize, f64>,
        fixed: &[usize],
        ordering: &Ordering,
    ) -> Result<usize, SolveError> {
        let n = k.nrows();
        let mut is_fixed = vec![false; n];
        for &d in fixed {
            if d >= n {
                return Err(SolveError::InvalidDof { dof: d, dofs: n });
            }
            is_fixed[d] = true;
        }
        let mut free_index = vec![usize::MAX; n];
        let mut m = 0;
        for (d, slot) in free_index.iter_mut().enumerate() {
            if !is_fixed[d] {
                *slot = m;
                m += 1;
            }
        }
        let (cp, ri) = (k.symbolic().col_ptr(), k.symbolic().row_idx());
        let mut col_ptr = vec![0usize];
        let mut row_idx = Vec::new();
        for j in 0..n {
            let jr = free_index[j];
            if jr == usize::MAX {
                continue;
            }
            for &i in &ri[cp[j]..cp[j + 1]] {
                let ir = free_index[i];
                if ir != usize::MAX && ir >= jr {
                    row_idx.push(ir);
                }
            }
            col_ptr.push(row_idx.len());
        }
        let reduced = SymbolicSparseColMat::new_checked(m, m, col_ptr, None, row_idx);
        Ok(symbolic_factor(&reduced, &free_index, ordering)?.len_val())
    }

    /// Number of stored entries of the Cholesky factor L (its memory is 8 bytes each).
    pub fn factor_nnz(&self) -> usize {
        self.factor.symbolic.len_val()
    }

    /// The fill-reducing permutation of the free DOFs: `perm()[i]` is the free index
    /// eliminated i-th.
    pub fn elimination_order(&self) -> Vec<usize> {
        match self.factor.symbolic.perm() {
            Some(p) => p.arrays().0.to_vec(),
            None => (0..self.free.len()).collect(),
        }
    }

    /// The stiffness matrix this solver factorised.
    pub fn matrix(&self) -> &SparseColMat<usize, f64> {
        &self.k
    }

    /// Sparsity pattern of the lower triangle of K restricted to the free DOFs.
    pub fn reduced_pattern(&self) -> faer::sparse::SymbolicSparseColMatRef<'_, usize> {
        self.reduced.as_ref()
    }

    /// The fixed DOFs, sorted.
    pub fn fixed_dofs(&self) -> &[usize] {
        &self.fixed
    }

    /// The free DOFs, sorted.
    pub fn free_dofs(&self) -> &[usize] {
        &self.free
    }

    /// Number of DOFs (2n).
    pub fn num_dofs(&self) -> usize {
        self.k.nrows()
    }

    /// Checks a load and prescribed values against this system.
    fn check_load(&self, load: &[f64], fixed_values: &[f64]) -> Result<(), SolveError> {
        let n = self.num_dofs();
        if load.len() != n {
            return Err(SolveError::DimensionMismatch {
                expected: n,
                got: load.len(),
            });
        }
        if fixed_values.len() != self.fixed.len() {
            return Err(SolveError::DimensionMismatch {
                expected: self.fixed.len(),
                got: fixed_values.len(),
            });
        }
        if load.iter().chain(fixed_values).any(|v| !v.is_finite()) {
            return Err(SolveError::NonFinite {
                what: "load or prescribed displacement",
            });
        }
        Ok(())
    }

    /// The right-hand side on the free DOFs, F_f − K_fc Δ_c, for the matrix `k`.
    fn free_rhs(&self, k: &SparseColMat<usize, f64>, load: &[f64], fixed_values: &[f64]) -> Vec<f64> {
        let (col_ptr, row_idx, vals) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val());
        let mut rhs: Vec<f64> = self.free.iter().map(|&d| load[d]).collect();
        for (&c, &uc) in self.fixed.iter().zip(fixed_values) {
            if uc != 0.0 {
                for p in col_ptr[c]..col_ptr[c + 1] {
                    let ir = self.free_index[row_idx[p]];
                    if ir != usize::MAX {
                        rhs[ir] -= vals[p] * uc;
                    }
                }
            }
        }
        rhs
    }

    /// The full displacement from its free part and the reactions (K Δ − F at the fixed DOFs)
    /// for the matrix `k`.
    fn solution(
        &self,
        k: &SparseColMat<usize, f64>,
        load: &[f64],
        fixed_values: &[f64],
        free_part: &[f64],
    ) -> ConstrainedSolution {
        let (col_ptr, row_idx, vals) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val());
        let mut u = vec![0.0; self.num_dofs()];
        for (&d, &x) in self.free.iter().zip(free_part) {
            u[d] = x;
        }
        for (&c, &uc) in self.fixed.iter().zip(fixed_values) {
            u[c] = uc;
        }
        let reactions = self
            .fixed
            .iter()
            .map(|&c| {
                let mut s = -load[c];
                for p in col_ptr[c]..col_ptr[c + 1] {
                    s += vals[p] * u[row_idx[p]];
                }
                s
            })
            .collect();
        ConstrainedSolution {
            displacement: u,
            reactions,
        }
    }

    /// Solves K Δ = F + R with Δ prescribed at the fixed DOFs (`fixed_values`, in the order of
    /// [`Self::fixed_dofs`]) and the reactions R non-zero only there.
    pub fn solve(&self, load: &[f64], fixed_values: &[f64]) -> Result<ConstrainedSolution, SolveError> {
        self.check_load(load, fixed_values)?;
        let mut rhs = self.free_rhs(&self.k, load, fixed_values);
        self.solve_free_in_place(MatMut::from_column_major_slice_mut(&mut rhs, self.free.len(), 1))?;
        Ok(self.solution(&self.k, load, fixed_values, &rhs))
    }

    /// As [`Self::solve`] for another matrix `k` with the same pattern and supports — the
    /// stiffness of a nearby configuration (the restoration's next estimate) — without
    /// factorising it: conjugate gradients on the free DOFs (faer's), preconditioned by the
    /// factorization held, each iteration one solve with that factor and one product with `k`
    /// against a whole numeric factorization. `Ok(None)` when the relative residual has not
    /// fallen below `rel_tol` within `max_iters` iterations or `k` is not positive definite
    /// (then factorise `k` with [`Self::refactor`]).
    pub fn solve_nearby(
        &self,
        k: &SparseColMat<usize, f64>,
        load: &[f64],
        fixed_values: &[f64],
        rel_tol: f64,
        max_iters: usize,
    ) -> Result<Option<(ConstrainedSolution, usize)>, SolveError> {
        self.check_load(load, fixed_values)?;
        self.check_pattern(k)?;
        let rhs = self.free_rhs(k, load, fixed_values);
        Ok(self
            .solve_free_nearby(k, &rhs, rel_tol, max_iters)?
            .map(|(x, its)| (self.solution(k, load, fixed_values, &x), its)))
    }

    /// Solves K'_ff x = b on the free DOFs (rows in the order of [`Self::free_dofs`]) for a
    /// matrix `k` = K' with the pattern of K, by conjugate gradients preconditioned with the
    /// factorization held (see [`Self::solve_nearby`]): the solution and the iterations, or
    /// `None` without convergence to `rel_tol` within `max_iters`.
    pub fn solve_free_nearby(
        &self,
        k: &SparseColMat<usize, f64>,
        rhs: &[f64],
        rel_tol: f64,
        max_iters: usize,
    ) -> Result<Option<(Vec<f64>, usize)>, SolveError> {
        self.check_pattern(k)?;
        let m = self.free.len();
        if rhs.len() != m {
            return Err(SolveError::DimensionMismatch {
                expected: m,
                got: rhs.len(),
            });
        }
        if k.val().iter().chain(rhs).any(|v| !v.is_finite()) {
            return Err(SolveError::NonFinite {
                what: "stiffness matrix or right-hand side",
            });
        }
        self.conjugate_gradients(k, rhs, rel_tol, max_iters)
    }

    /// Conjugate gradients on K'_ff x = b (`k` = K', b = `rhs` on the free DOFs) preconditioned
    /// by the held factor in its precision, from x = 0: the solution and the iterations, or
    /// `None` when the relative residual, recomputed at the end from K' x, is not below
    /// `rel_tol` after `max_iters` iterations (or the iterate is not finite).
    fn conjugate_gradients(
        &self,
        k: &SparseColMat<usize, f64>,
        rhs: &[f64],
        rel_tol: f64,
        max_iters: usize,
    ) -> Result<Option<(Vec<f64>, usize)>, SolveError> {
        use faer::matrix_free::InitialGuessStatus;
        use faer::matrix_free::LinOp;
        use faer::matrix_free::conjugate_gradient::{
            CgParams, conjugate_gradient, conjugate_gradient_scratch,
        };
        let m = self.free.len();
        let op = FreeOperator { solver: self, k };
        let pre = FactorPrecond { solver: self };
        let par = faer::Par::Seq;
        let params = CgParams {
            // (With `Zero`, faer 0.24's CG leaves its first residual uninitialised; x starts
            // at zero either way.)
            initial_guess: InitialGuessStatus::MaybeNonZero,
            abs_tolerance: 0.0,
            rel_tolerance: rel_tol,
            max_iters,
            ..Default::default()
        };
        let req = conjugate_gradient_scratch(&pre, &op, 1, par);
        let mut mem = MemBuffer::try_new(req).map_err(|_| SolveError::OutOfMemory {
            bytes: req.size_bytes(),
        })?;
        let mut x = Mat::<f64>::zeros(m, 1);
        let b = faer::MatRef::from_column_major_slice(rhs, m, 1);
        let iterations = match conjugate_gradient(
            x.as_mut(),
            &pre,
            &op,
            b,
            params,
            |_| {},
            par,
            MemStack::new(&mut mem),
        ) {
            Ok(info) => info.iter_count,
            Err(_) => return Ok(None),
        };
        // The true residual, not CG's recurrence: the answer is accepted on what K' x gives.
        let mut kx = Mat::<f64>::zeros(m, 1);
        op.apply(
            kx.as_mut(),
            x.as_ref(),
            par,
            MemStack::new(&mut MemBuffer::new(faer::dyn_stack::StackReq::EMPTY)),
        );
        let (mut r2, mut b2) = (0.0, 0.0);
        for (i, &bi) in rhs.iter().enumerate() {
            r2 += (bi - kx[(i, 0)]).powi(2);
            b2 += bi * bi;
        }
        if !(r2.is_finite() && r2 <= (rel_tol * rel_tol) * b2 * 4.0) {
            return Ok(None);
        }
        Ok(Some(((0..m).map(|i| x[(i, 0)]).collect(), iterations)))
    }

    fn check_pattern(&self, k: &SparseColMat<usize, f64>) -> Result<(), SolveError> {
        if k.symbolic().col_ptr() != self.k.symbolic().col_ptr()
            || k.symbolic().row_idx() != self.k.symbolic().row_idx()
        {
            return Err(SolveError::PatternMismatch);
        }
        Ok(())
    }

    /// Solves K_ff X = B in place for right-hand sides given on the free DOFs only
    /// (rows in the order of [`Self::free_dofs`]). With an f64 factor, one substitution per
    /// column; with a mixed-precision one ([`Precision::Mixed`]), each column refined to
    /// [`MIXED_REL_TOL`] (falling back to an f64 factorization when it does not converge).
    /// Returns the most refinement iterations a column took: 0 for an f64 factor,
    /// [`MIXED_MAX_ITERS`] when a column fell back to the f64 factor.
    ///
    /// # Errors
    /// [`SolveError::NonFinite`] for a non-finite right-hand side; for a mixed-precision factor
    /// whose refinement fails, the errors of the f64 factorization (memory, positivity).
    pub fn solve_free_in_place(&self, mut rhs: MatMut<'_, f64>) -> Result<usize, SolveError> {
        if self.factor.double().is_some() {
            self.factor.apply_in_place(rhs);
            return Ok(0);
        }
        let m = self.free.len();
        if rhs.nrows() != m {
            return Err(SolveError::DimensionMismatch {
                expected: m,
                got: rhs.nrows(),
            });
        }
        let mut most = 0;
        let mut column = vec![0.0; m];
        for j in 0..rhs.ncols() {
            for (i, c) in column.iter_mut().enumerate() {
                *c = rhs[(i, j)];
            }
            if column.iter().any(|v| !v.is_finite()) {
                return Err(SolveError::NonFinite {
                    what: "right-hand side",
                });
            }
            let x = match self.conjugate_gradients(&self.k, &column, MIXED_REL_TOL, MIXED_MAX_ITERS)? {
                Some((x, its)) => {
                    most = most.max(its);
                    x
                }
                None => {
                    let mut x = column.clone();
                    self.double_factor()?
                        .apply_in_place(MatMut::from_column_major_slice_mut(&mut x, m, 1));
                    most = most.max(MIXED_MAX_ITERS);
                    x
                }
            };
            for (i, v) in x.into_iter().enumerate() {
                rhs[(i, j)] = v;
            }
        }
        Ok(most)
    }

    /// The last `t` rows and columns of the Cholesky factor L (in elimination order) as a dense
    /// lower-triangular t × t matrix. When the last t eliminated DOFs are a set B (an ordering
    /// such as [`Ordering::for_mesh_then_last`]), this block L₂₂ is the Cholesky factor of the
    /// Schur complement S = K_BB − K_BI K_II⁻¹ K_IB of K restricted to the free DOFs on B:
    /// (K_ff⁻¹)_BB = S⁻¹ = L₂₂⁻ᵀ L₂₂⁻¹. Reads faer's supernodal or simplicial storage.
    ///
    /// For a mixed-precision solver this is the f64 factor's block (factorised on first use).
    ///
    /// # Errors
    /// Those of the f64 factorization of a mixed-precision solver.
    ///
    /// # Panics
    /// If `t` exceeds the number of free DOFs.
    pub fn trailing_factor(&self, t: usize) -> Result<Mat<f64>, SolveError> {
        let m = self.free.len();
        assert!(t <= m, "trailing block of {t} rows in a factor of {m}");
        let off = m - t;
        let mut l = Mat::<f64>::zeros(t, t);
        let factor = self.double_factor()?;
        let values = factor.double().unwrap_or(&[]);
        match factor.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(sym) => {
                let llt = SupernodalLltRef::new(sym, values);
                for s in 0..sym.n_supernodes() {
                    let (begin, end) = (sym.supernode_begin()[s], sym.supernode_end()[s]);
                    if end <= off {
                        continue;
                    }
                    let node = llt.supernode(s);
                    let val = node.val();
                    let width = end - begin;
                    for c in begin.max(off)..end {
                        let jc = c - begin;
                        // The diagonal block holds rows begin..end (lower part valid).
                        for r in c..end {
                            l[(r - off, c - off)] = val[(r - begin, jc)];
                        }
                        for (p, &r) in node.pattern().iter().enumerate() {
                            l[(r - off, c - off)] = val[(width + p, jc)];
                        }
                    }
                }
            }
            SymbolicCholeskyRaw::Simplicial(sym) => {
                let (cp, ri) = (sym.col_ptr(), sym.row_idx());
                for c in off..m {
                    for p in cp[c]..cp[c + 1] {
                        l[(ri[p] - off, c - off)] = values[p];
                    }
                }
            }
        }
        Ok(l)
    }

    /// Solves L Y = B in place, B given in elimination order (row i is the free DOF
    /// [`Self::elimination_order`]`()[i]`): the forward half of a solve (with the f64 factor,
    /// factorised on first use for a mixed-precision solver). Yᵀ Y = Bᵀ K_ff⁻¹ B for B in
    /// that order.
    ///
    /// # Errors
    /// Those of the f64 factorization of a mixed-precision solver.
    ///
    /// # Panics
    /// If `rhs` does not have one row per free DOF.
    pub fn solve_l_in_place(&self, rhs: MatMut<'_, f64>) -> Result<(), SolveError> {
        self.triangular_half_in_place(rhs, false)
    }

    /// Solves Lᵀ X = B in place, B given in elimination order (row i is the free DOF
    /// [`Self::elimination_order`]`()[i]`): the backward half of a solve (with the f64 factor,
    /// factorised on first use for a mixed-precision solver).
    ///
    /// # Errors
    /// Those of the f64 factorization of a mixed-precision solver.
    ///
    /// # Panics
    /// If `rhs` does not have one row per free DOF.
    pub fn solve_lt_in_place(&self, rhs: MatMut<'_, f64>) -> Result<(), SolveError> {
        self.triangular_half_in_place(rhs, true)
    }

    /// L Y = B (`transpose` false) or Lᵀ X = B (true) in place with the f64 factor.
    fn triangular_half_in_place(&self, rhs: MatMut<'_, f64>, transpose: bool) -> Result<(), SolveError> {
        use faer::sparse::linalg::triangular_solve as tri;
        let par = faer::get_global_parallelism();
        let factor = self.double_factor()?;
        let values = factor.double().unwrap_or(&[]);
        match factor.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(sym) => {
                let req = sym.solve_in_place_scratch::<f64>(rhs.ncols(), par);
                let mut mem = MemBuffer::new(req);
                let llt = SupernodalLltRef::new(sym, values);
                let stack = MemStack::new(&mut mem);
                if transpose {
                    llt.l_transpose_solve_with_conj(Conj::No, rhs, par, stack);
                } else {
                    llt.l_solve_with_conj(Conj::No, rhs, par, stack);
                }
            }
            SymbolicCholeskyRaw::Simplicial(sym) => {
                let l = SparseColMatRef::new(sym.factor(), values);
                if transpose {
                    tri::solve_lower_triangular_transpose_in_place(l, Conj::No, rhs, par);
                } else {
                    tri::solve_lower_triangular_in_place(l, Conj::No, rhs, par);
                }
            }
        }
        Ok(())
    }

    /// Index of `dof` among the free DOFs, if it is free.
    pub fn free_index(&self, dof: usize) -> Option<usize> {
        self.free_index.get(dof).copied().filter(|&i| i != usize::MAX)
    }
}

/// K'_ff as a linear operator on the free DOFs, for [`ConstrainedSolver::solve_free_nearby`].
struct FreeOperator<'a> {
    solver: &'a ConstrainedSolver,
    k: &'a SparseColMat<usize, f64>,
}

impl std::fmt::Debug for FreeOperator<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("FreeOperator")
    }
}

impl faer::matrix_free::LinOp<f64> for FreeOperator<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: faer::Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.solver.free.len()
    }
    fn ncols(&self) -> usize {
        self.solver.free.len()
    }
    fn apply(
        &self,
        mut out: MatMut<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        _par: faer::Par,
        _stack: &mut MemStack,
    ) {
        // K'_ff from its stored lower triangle (the reduced pattern, values through the value
        // map), each off-diagonal entry used twice.
        let s = self.solver;
        let (cp, ri) = (s.reduced.col_ptr(), s.reduced.row_idx());
        let vals = self.k.val();
        for c in 0..rhs.ncols() {
            let x = rhs.col(c);
            let mut y = out.as_mut().col_mut(c);
            y.fill(0.0);
            for j in 0..cp.len() - 1 {
                let xj = x[j];
                let mut acc = 0.0;
                for p in cp[j]..cp[j + 1] {
                    let (i, v) = (ri[p], vals[s.value_map[p]]);
                    if i == j {
                        acc += v * xj;
                    } else {
                        y[i] += v * xj;
                        acc += v * x[i];
                    }
                }
                y[j] += acc;
            }
        }
    }
    fn conj_apply(
        &self,
        out: MatMut<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        par: faer::Par,
        stack: &mut MemStack,
    ) {
        self.apply(out, rhs, par, stack);
    }
}

/// The held factorization's solve as a preconditioner.
struct FactorPrecond<'a> {
    solver: &'a ConstrainedSolver,
}

impl std::fmt::Debug for FactorPrecond<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("FactorPrecond")
    }
}

impl faer::matrix_free::LinOp<f64> for FactorPrecond<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: faer::Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.solver.free.len()
    }
    fn ncols(&self) -> usize {
        self.solver.free.len()
    }
    fn apply(
        &self,
        mut out: MatMut<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        _par: faer::Par,
        _stack: &mut MemStack,
    ) {
        out.copy_from(rhs);
        self.solver.factor.apply_in_place(out);
    }
    fn conj_apply(
        &self,
        out: MatMut<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        par: faer::Par,
        stack: &mut MemStack,
    ) {
        self.apply(out, rhs, par, stack);
    }
}

impl faer::matrix_free::Precond<f64> for FactorPrecond<'_> {
    fn apply_in_place_scratch(&self, _rhs_ncols: usize, _par: faer::Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }
    fn apply_in_place(&self, rhs: MatMut<'_, f64>, _par: faer::Par, _stack: &mut MemStack) {
        self.solver.factor.apply_in_place(rhs);
    }
    fn conj_apply_in_place(&self, rhs: MatMut<'_, f64>, par: faer::Par, stack: &mut MemStack) {
        self.apply_in_place(rhs, par, stack);
    }
}
