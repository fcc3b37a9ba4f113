//! K⁺ applied to self-equilibrated loads through a sparse Cholesky factorization.

use faer::{Mat, MatMut};
use nalgebra::{Point, SVector};

use super::rigid::{RigidModes, norm, rigid_mode_count};
use super::{ConstrainedSolver, SolveError};

/// Relative size of the rigid-body component of a load above which it is not self-equilibrated.
pub const EQUILIBRIUM_TOL: f64 = 1e-8;

/// The pseudo-inverse K⁺ of the singular stiffness matrix (rank D n − D(D+1)/2: 2n − 3 in the
/// plane, 3n − 6 in space), applied without any dense decomposition.
///
/// D(D+1)/2 DOFs that fix every rigid motion are pinned ([`rigid_pins`]), the rest of K is
/// factorised by sparse Cholesky, and the rigid part of the result is projected out. For a
/// self-equilibrated load F (no resultant force or moment) the pinned problem is consistent
/// with zero reactions, so the projected result is the minimum-norm solution Δ = K⁺F of
/// K Δ = F.
#[derive(Debug, Clone)]
pub struct SparsePseudoInverse<const D: usize = 2> {
    solver: ConstrainedSolver,
    modes: RigidModes<D>,
}

impl<const D: usize> SparsePseudoInverse<D> {
    /// Factorises K (D n × D n, both triangles stored) for the mesh with `vertices`.
    pub fn new(
        k: faer::sparse::SparseColMat<usize, f64>,
        vertices: &[Point<f64, D>],
    ) -> Result<Self, SolveError> {
        Self::with_ordering(k, vertices, &super::Ordering::Amd)
    }

    /// As [`Self::new`] with a chosen fill-reducing ordering of the unpinned DOFs (e.g.
    /// [`super::Ordering::for_mesh_then_last`] for the compliance of a node set).
    pub fn with_ordering(
        k: faer::sparse::SparseColMat<usize, f64>,
        vertices: &[Point<f64, D>],
        ordering: &super::Ordering,
    ) -> Result<Self, SolveError> {
        if k.nrows() != D * vertices.len() {
            return Err(SolveError::DimensionMismatch {
                expected: D * vertices.len(),
                got: k.nrows(),
            });
        }
        let pins = rigid_pins(vertices);
        let solver = ConstrainedSolver::with_ordering(k, &pins, ordering)?;
        Ok(Self {
            solver,
            modes: RigidModes::new(vertices),
        })
    }

    /// As [`Self::with_ordering`] from a plan made beforehand (e.g. while K was assembled) for
    /// K's pattern with the pins of [`Self::plan`].
    ///
    /// # Errors
    /// [`SolveError::DimensionMismatch`] for a K of the wrong size,
    /// [`SolveError::PatternMismatch`] for a plan of another pattern or other pins, and the
    /// factorization's errors.
    pub fn from_plan(
        plan: super::ConstrainedPlan,
        k: faer::sparse::SparseColMat<usize, f64>,
        vertices: &[Point<f64, D>],
    ) -> Result<Self, SolveError> {
        if k.nrows() != D * vertices.len() {
            return Err(SolveError::DimensionMismatch {
                expected: D * vertices.len(),
                got: k.nrows(),
            });
        }
        let mut pins = rigid_pins(vertices);
        pins.sort_unstable();
        if plan.fixed_dofs() != pins.as_slice() {
            return Err(SolveError::PatternMismatch);
        }
        Ok(Self {
            solver: plan.factor(k)?,
            modes: RigidModes::new(vertices),
        })
    }

    /// The symbolic plan [`Self::from_plan`] takes: K's `pattern` with the rigid pins of
    /// `vertices` fixed, the free DOFs in `ordering`.
    pub fn plan(
        pattern: faer::sparse::SymbolicSparseColMatRef<'_, usize>,
        vertices: &[Point<f64, D>],
        ordering: &super::Ordering,
    ) -> Result<super::ConstrainedPlan, SolveError> {
        super::ConstrainedPlan::new(pattern, &rigid_pins(vertices), ordering)
    }

    /// Refactorises for a new K with the same pattern (reuses the symbolic factorization).
    pub fn refactor(&mut self, k: faer::sparse::SparseColMat<usize, f64>) -> Result<(), SolveError> {
        self.solver.refactor(k)
    }

    /// The rigid modes removed from every result.
    pub fn rigid_modes(&self) -> &RigidModes<D> {
        &self.modes
    }

    /// The underlying constrained solver (pinned DOFs).
    pub fn constrained(&self) -> &ConstrainedSolver {
        &self.solver
    }

    /// Checks that `load` has no resultant force or moment (relative tolerance
    /// [`EQUILIBRIUM_TOL`]).
    pub fn check_equilibrium(&self, load: &[f64]) -> Result<(), SolveError> {
        let total = norm(load);
        if !total.is_finite() {
            return Err(SolveError::NonFinite { what: "load" });
        }
        let rigid = norm(&self.modes.coefficients(load));
        if rigid > EQUILIBRIUM_TOL * total {
            let r = self.modes.resultant(load);
            return Err(SolveError::NotEquilibrated {
                force: r.force.iter().copied().collect(),
                moment: r.moment,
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
        self.apply_unchecked_in_place(MatMut::from_column_major_slice_mut(&mut x, n, 1))?;
        Ok(x)
    }

    /// Applies K⁺ to every column of `rhs` (2n × k) in place. Each column must be
    /// self-equilibrated; this is not checked (use [`Self::check_equilibrium`]).
    ///
    /// # Errors
    /// Those of [`ConstrainedSolver::solve_free_in_place`] (none for the f64 factor this
    /// pseudo-inverse holds, unless `rhs` is not finite).
    pub fn apply_unchecked_in_place(&self, mut rhs: MatMut<'_, f64>) -> Result<(), SolveError> {
        let free = self.solver.free_dofs();
        let mut reduced = Mat::<f64>::zeros(free.len(), rhs.ncols());
        for j in 0..rhs.ncols() {
            for (r, &d) in free.iter().enumerate() {
                reduced[(r, j)] = rhs[(d, j)];
            }
        }
        self.solver.solve_free_in_place(reduced.as_mut())?;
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
        Ok(())
    }
}

/// D(D+1)/2 DOFs that remove the rigid motions of a body in `D` dimensions (3 in the plane,
/// 6 in space), chosen far apart for a well-conditioned pinned system:
/// every coordinate of the vertex `a` farthest from the centroid (the translations); D − 1
/// coordinates of the vertex `b` farthest from `a`, all but the one along which b − a is
/// longest (the rotations about `a` that move `b`); in 3D, one coordinate of the vertex `c`
/// farthest from the line ab, the one the rotation about that line moves most.
///
/// The vertices must not all lie on one line (in 3D) or coincide (in 2D).
pub fn rigid_pins<const D: usize>(vertices: &[Point<f64, D>]) -> Vec<usize> {
    let n = vertices.len() as f64;
    let c = vertices
        .iter()
        .fold(SVector::<f64, D>::zeros(), |acc, p| acc + p.coords)
        / n;
    let farthest = |dist: &dyn Fn(&SVector<f64, D>) -> f64| {
        let mut best = (0usize, -1.0);
        for (i, p) in vertices.iter().enumerate() {
            let d = dist(&p.coords);
            if d > best.1 {
                best = (i, d);
            }
        }
        best.0
    };
    let a = farthest(&|p| (p - c).norm_squared());
    let pa = vertices[a].coords;
    let b = farthest(&|p| (p - pa).norm_squared());
    let d = vertices[b].coords - pa;
    let mut pins: Vec<usize> = (0..D).map(|k| D * a + k).collect();
    // Ties go to the later axis (in 2D: pin x when |d.y| ≥ |d.x|).
    let along = (0..D)
        .max_by(|&i, &j| d[i].abs().total_cmp(&d[j].abs()))
        .unwrap_or(0);
    pins.extend((0..D).filter(|&k| k != along).map(|k| D * b + k));
    if D == 3 {
        // The rotation about the line ab moves a vertex p along d × (p − a).
        let dn = d.normalize();
        let off_line = |p: &SVector<f64, D>| {
            let r = p - pa;
            (r - dn * dn.dot(&r)).norm_squared()
        };
        let cv = farthest(&off_line);
        let r = vertices[cv].coords - pa;
        let t = SVector::<f64, 3>::new(d[0], d[1], d[2]).cross(&SVector::<f64, 3>::new(r[0], r[1], r[2]));
        pins.push(D * cv + t.iamax());
    }
    debug_assert_eq!(pins.len(), rigid_mode_count(D));
    pins
}
