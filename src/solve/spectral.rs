//! Dense spectral decomposition K = U Λ Uᵀ (3.6): the thesis's reference method.

use faer::{Mat, MatRef, Side};

use super::SolveError;

/// Largest number of DOFs for which a dense decomposition is attempted (O(n³) time, O(n²)
/// memory: 20,000 DOFs need 3.2 GB).
pub const SPECTRAL_MAX_DOFS: usize = 20_000;

/// Eigen-decomposition of the symmetric stiffness matrix, eigenvalues in non-decreasing
/// order: the first three are the (numerically) zero rigid modes of Theorem 2.
#[derive(Debug, Clone)]
pub struct SpectralDecomposition {
    values: Vec<f64>,
    vectors: Mat<f64>,
}

impl SpectralDecomposition {
    /// Decomposes a sparse symmetric K (both triangles stored; the lower one is read).
    pub fn new(k: &faer::sparse::SparseColMat<usize, f64>) -> Result<Self, SolveError> {
        let n = k.nrows();
        if n > SPECTRAL_MAX_DOFS {
            return Err(SolveError::TooLarge {
                dofs: n,
                limit: SPECTRAL_MAX_DOFS,
            });
        }
        let dense = k.as_ref().to_dense();
        Self::from_dense(dense.as_ref())
    }

    /// Decomposes a dense symmetric matrix.
    pub fn from_dense(k: MatRef<'_, f64>) -> Result<Self, SolveError> {
        if k.nrows() != k.ncols() {
            return Err(SolveError::DimensionMismatch {
                expected: k.nrows(),
                got: k.ncols(),
            });
        }
        let evd = k
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| SolveError::Eigen(format!("{e:?}")))?;
        let s = evd.S();
        let values: Vec<f64> = (0..k.nrows()).map(|i| s[i]).collect();
        Ok(Self {
            values,
            vectors: evd.U().to_owned(),
        })
    }

    /// Eigenvalues λ in non-decreasing order.
    pub fn eigenvalues(&self) -> &[f64] {
        &self.values
    }

    /// Orthonormal eigenvectors U, column i for eigenvalue i.
    pub fn eigenvectors(&self) -> MatRef<'_, f64> {
        self.vectors.as_ref()
    }

    /// Number of eigenvalues above `rel_tol` times the largest.
    pub fn numerical_rank(&self, rel_tol: f64) -> usize {
        let max = self.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        self.values.iter().filter(|v| v.abs() > rel_tol * max).count()
    }

    /// Δ = K⁺F = Σ_{i≥3} u_i (u_iᵀ F) / λ_i: the three smallest eigenpairs are the rigid null
    /// space of a planar mesh (Theorem 2) and are dropped, as in (3.6). Errors if the fourth
    /// eigenvalue is not clearly positive (an extra mechanism: the mesh is not one elastic body).
    pub fn pseudo_inverse_apply(&self, load: &[f64]) -> Result<Vec<f64>, SolveError> {
        self.pseudo_inverse_apply_dropping(load, 3)
    }

    /// Δ = K⁺F dropping the `rigid` smallest eigenpairs (3 in the plane, 6 in space (6.33)).
    pub fn pseudo_inverse_apply_dropping(&self, load: &[f64], rigid: usize) -> Result<Vec<f64>, SolveError> {
        let n = self.values.len();
        if load.len() != n {
            return Err(SolveError::DimensionMismatch {
                expected: n,
                got: load.len(),
            });
        }
        let max = self.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if n <= rigid || self.values[rigid] <= 1e-12 * max {
            return Err(SolveError::NotPositiveDefinite { dof: rigid });
        }
        let u = self.vectors.as_ref();
        let f = MatRef::from_column_major_slice(load, n, 1);
        // Coefficients c = Uᵀ F, scaled by 1/λ, then Δ = U c.
        let mut c = u.transpose() * f;
        for i in 0..n {
            c[(i, 0)] = if i < rigid {
                0.0
            } else {
                c[(i, 0)] / self.values[i]
            };
        }
        let x = u * c;
        Ok((0..n).map(|i| x[(i, 0)]).collect())
    }
}
