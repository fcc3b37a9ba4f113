//! K⁺ applied to self-equilibrated loads through a sparse Cholesky factorization.

use faer::{Mat, MatMut};
use nalgebra::Point2;

use super::rigid::{RigidModes2d, norm};
use super::{ConstrainedSolver, SolveError};

/// Relative size of the rigid-body component of a load above which it is not self-equilibrated.
pub const EQUILIBRIUM_TOL: f64 = 1e-8;

/// The pseudo-inverse K⁺ of the (singular, rank 2n−3) stiffness matrix, applied without any
/// dense decomposition.
///
/// Three DOFs that fix every rigid motion are pinned (two coordinates of one vertex and one
/// coordinate of a distant vertex), the rest of K is factorised by sparse Cholesky, and the
/// rigid part of the result is projected out. For a self-equilibrated load F (no resultant
/// force or moment) the pinned problem is consistent with zero reactions, so the projected
/// result is the minimum-norm solution Δ = K⁺F of K Δ = F.
#[derive(Debug, Clone)]
pub struct SparsePseudoInverse {
    solver: ConstrainedSolver,
    modes: RigidModes2d,
}

impl SparsePseudoInverse {
    /// Factorises K (2n × 2n, both triangles stored) for the mesh with `vertices`.
    pub fn new(
        k: faer::sparse::SparseColMat<usize, f64>,
        vertices: &[Point2<f64>],
    ) -> Result<Self, SolveError> {
        if k.nrows() != 2 * vertices.len() {
            return Err(SolveError::DimensionMismatch {
                expected: 2 * vertices.len(),
                got: k.nrows(),
            });
        }
        let pins = rigid_pins(vertices);
        let solver = ConstrainedSolver::new(k, &pins)?;
        Ok(Self {
            solver,
            modes: RigidModes2d::new(vertices),
        })
    }

    /// Refactorises for a new K with the same pattern (reuses the symbolic factorization).
    pub fn refactor(&mut self, k: faer::sparse::SparseColMat<usize, f64>) -> Result<(), SolveError> {
        self.solver.refactor(k)
    }

    /// The rigid modes removed from every result.
    pub fn rigid_modes(&self) -> &RigidModes2d {
        &self.modes
    }

    /// The underlying constrained solver (pinned DOFs).
    pub fn constrained(&self) -> &ConstrainedSolver {
        &self.solver
    }

    /// Checks that `load` has no resultant force or moment (relative tolerance
    /// [`EQUILIBRIUM_TOL`]).
    pub fn check_equilibrium(&self, load: &[f64]) -> Result<(), SolveError> {
        let c = self.modes.coefficients(load);
        let rigid = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        let total = norm(load);
        if !total.is_finite() {
            return Err(SolveError::NonFinite { what: "load" });
        }
        if rigid > EQUILIBRIUM_TOL * total {
            let (fx, fy, moment) = self.modes.resultant(load);
            return Err(SolveError::NotEquilibrated {
                fx,
                fy,
                moment,
                relative: rigid / total,
            });
        }
        Ok(())
    }

    /// Δ = K⁺F for a self-equilibrated load F; errors if F has a resultant.
    pub fn apply(&self, load: &[f64]) -> Result<Vec<f64>, SolveError> {
        let n = self.solver.num_dofs();
        if load.len() != n {
            return Err(SolveError::DimensionMismatch {
                expected: n,
                got: load.len(),
            });
        }
        self.check_equilibrium(load)?;
        let mut x = load.to_vec();
        self.apply_unchecked_in_place(MatMut::from_column_major_slice_mut(&mut x, n, 1));
        Ok(x)
    }

    /// Applies K⁺ to every column of `rhs` (2n × k) in place. Each column must be
    /// self-equilibrated; this is not checked (use [`Self::check_equilibrium`]).
    pub fn apply_unchecked_in_place(&self, mut rhs: MatMut<'_, f64>) {
        let free = self.solver.free_dofs();
        let mut reduced = Mat::<f64>::zeros(free.len(), rhs.ncols());
        for j in 0..rhs.ncols() {
            for (r, &d) in free.iter().enumerate() {
                reduced[(r, j)] = rhs[(d, j)];
            }
        }
        self.solver.solve_free_in_place(reduced.as_mut());
        let mut col = vec![0.0; rhs.nrows()];
        for j in 0..rhs.ncols() {
            col.fill(0.0);
            for (r, &d) in free.iter().enumerate() {
                col[d] = reduced[(r, j)];
            }
            self.modes.project_out(&mut col);
            for (i, &v) in col.iter().enumerate() {
                rhs[(i, j)] = v;
            }
        }
    }
}

/// Three DOFs that remove the rigid motions: both coordinates of the vertex farthest from the
/// centroid, and the coordinate of the vertex farthest from it that its rotation moves most.
pub fn rigid_pins(vertices: &[Point2<f64>]) -> [usize; 3] {
    let n = vertices.len() as f64;
    let c = vertices
        .iter()
        .fold(nalgebra::Vector2::zeros(), |acc, p| acc + p.coords)
        / n;
    let far = |from: nalgebra::Vector2<f64>| {
        let mut best = (0usize, -1.0);
        for (i, p) in vertices.iter().enumerate() {
            let d = (p.coords - from).norm_squared();
            if d > best.1 {
                best = (i, d);
            }
        }
        best.0
    };
    let a = far(c);
    let b = far(vertices[a].coords);
    let d = vertices[b] - vertices[a];
    // Rotation about a moves b along (−d.y, d.x): pin the larger component.
    let comp = if d.y.abs() >= d.x.abs() { 0 } else { 1 };
    [2 * a, 2 * a + 1, 2 * b + comp]
}
