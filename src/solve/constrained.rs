//! Sparse Cholesky solves of K Δ = F with some DOFs prescribed (Dirichlet constraints).

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{MatMut, Side};

use super::SolveError;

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
    symbolic: SymbolicLlt<usize>,
    llt: Llt<usize, f64>,
}

impl ConstrainedSolver {
    /// Factorises K with the DOFs in `fixed` removed. `k` must store both triangles
    /// (as [`crate::fem::StiffnessAssembler`] does) with sorted row indices.
    pub fn new(k: SparseColMat<usize, f64>, fixed: &[usize]) -> Result<Self, SolveError> {
        let n = k.nrows();
        if k.ncols() != n {
            return Err(SolveError::DimensionMismatch {
                expected: n,
                got: k.ncols(),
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
        let (col_ptr, row_idx) = (k.symbolic().col_ptr(), k.symbolic().row_idx());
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
        let symbolic = SymbolicLlt::try_new(reduced.as_ref(), Side::Lower)
            .map_err(|e| SolveError::Factorization(format!("{e:?}")))?;
        let llt = Self::factor(&k, &reduced, &value_map, &symbolic, &free)?;
        Ok(Self {
            k,
            fixed,
            free,
            free_index,
            reduced,
            value_map,
            symbolic,
            llt,
        })
    }

    fn factor(
        k: &SparseColMat<usize, f64>,
        reduced: &SymbolicSparseColMat<usize>,
        value_map: &[usize],
        symbolic: &SymbolicLlt<usize>,
        free: &[usize],
    ) -> Result<Llt<usize, f64>, SolveError> {
        let vals = k.val();
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(SolveError::NonFinite {
                what: "stiffness matrix",
            });
        }
        let r_vals: Vec<f64> = value_map.iter().map(|&p| vals[p]).collect();
        let mat = faer::sparse::SparseColMatRef::new(reduced.as_ref(), &r_vals);
        Llt::try_new_with_symbolic(symbolic.clone(), mat, Side::Lower).map_err(|e| match e {
            faer::sparse::linalg::LltError::Numeric(
                faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index },
            ) => SolveError::NotPositiveDefinite {
                dof: free.get(index).copied().unwrap_or(index),
            },
            other => SolveError::Factorization(format!("{other:?}")),
        })
    }

    /// Replaces K by a matrix with the same sparsity pattern and refactorises, reusing the
    /// symbolic factorization.
    pub fn refactor(&mut self, k: SparseColMat<usize, f64>) -> Result<(), SolveError> {
        if k.symbolic().col_ptr() != self.k.symbolic().col_ptr()
            || k.symbolic().row_idx() != self.k.symbolic().row_idx()
        {
            return Err(SolveError::PatternMismatch);
        }
        self.llt = Self::factor(&k, &self.reduced, &self.value_map, &self.symbolic, &self.free)?;
        self.k = k;
        Ok(())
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

    /// Solves K Δ = F + R with Δ prescribed at the fixed DOFs (`fixed_values`, in the order of
    /// [`Self::fixed_dofs`]) and the reactions R non-zero only there.
    pub fn solve(&self, load: &[f64], fixed_values: &[f64]) -> Result<ConstrainedSolution, SolveError> {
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
        let (col_ptr, row_idx, vals) = (
            self.k.symbolic().col_ptr(),
            self.k.symbolic().row_idx(),
            self.k.val(),
        );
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
        self.solve_free_in_place(MatMut::from_column_major_slice_mut(&mut rhs, self.free.len(), 1));
        let mut u = vec![0.0; n];
        for (&d, &x) in self.free.iter().zip(&rhs) {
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
        Ok(ConstrainedSolution {
            displacement: u,
            reactions,
        })
    }

    /// Solves K_ff X = B in place for right-hand sides given on the free DOFs only
    /// (rows in the order of [`Self::free_dofs`]).
    pub fn solve_free_in_place(&self, rhs: MatMut<'_, f64>) {
        self.llt.solve_in_place(rhs);
    }

    /// Index of `dof` among the free DOFs, if it is free.
    pub fn free_index(&self, dof: usize) -> Option<usize> {
        self.free_index.get(dof).copied().filter(|&i| i != usize::MAX)
    }
}
