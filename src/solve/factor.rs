//! The sparse Cholesky factor of a constrained solve: the fill-reducing ordering, the symbolic
//! and numeric factorizations in f64 or f32 (mixed precision), and its solve as an operator
//! and a preconditioner ([`super::constrained`] builds and holds it).

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMat;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::{Conj, Mat, MatMut, Side};

use super::{FactorizationFault, SolveError};

/// The fill-reducing ordering of the free DOFs used by the sparse Cholesky factorization.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub enum Ordering {
    /// Approximate minimum degree on all free DOFs (faer's default).
    #[default]
    Amd,
    /// Approximate minimum degree on the other free DOFs, then these DOFs last, in the given
    /// order: the trailing block of the factor then holds the Schur complement on them.
    AmdThenLast(Vec<usize>),
    /// This elimination order of the DOFs (global indices; fixed DOFs are skipped, free DOFs
    /// it omits go last), e.g. a nested dissection from [`super::nested_dissection`].
    Custom(Vec<usize>),
}

impl Ordering {
    /// The ordering softgrasp uses for a mesh with `vertices` and stiffness pattern `pattern`
    /// (D DOFs per vertex): in 3D METIS's nested dissection of the node graph (its geometric
    /// counterpart [`super::nested_dissection`] if METIS refuses the graph), where minimum
    /// degree fills far more (on a 20.8k-vertex Gmsh cube: 46 M factor entries against 57 M
    /// for coordinate bisection and 80 M for minimum degree); minimum degree in 2D, where it
    /// is as good.
    pub fn for_mesh<const D: usize>(
        vertices: &[nalgebra::Point<f64, D>],
        pattern: faer::sparse::SymbolicSparseColMatRef<'_, usize>,
    ) -> Self {
        if D < 3 {
            return Ordering::Amd;
        }
        Self::for_node_graph(vertices, &super::node_adjacency(pattern, D))
    }

    /// As [`Self::for_mesh`] from the node graph `adjacency` (e.g. [`super::element_adjacency`]
    /// of the mesh's elements: the same graph as the stiffness pattern's, without the pattern).
    pub fn for_node_graph<const D: usize>(
        vertices: &[nalgebra::Point<f64, D>],
        adjacency: &[Vec<usize>],
    ) -> Self {
        if D < 3 {
            return Ordering::Amd;
        }
        let order = super::metis_nested_dissection(adjacency, &[])
            .unwrap_or_else(|| super::nested_dissection(vertices, adjacency, &[]));
        Ordering::Custom(super::node_order_to_dofs(&order, D))
    }

    /// As [`Self::for_mesh`], with the DOFs `last` (free DOFs, each once) eliminated after all
    /// others in the given order, so that the trailing block of the factor is the Cholesky
    /// factor of the Schur complement on them: a nested dissection of the node graph without
    /// the nodes of `last`, then `last`. In 3D METIS's (its geometric counterpart if METIS
    /// refuses the graph); in 2D the geometric one ([`super::nested_dissection`]), which fills
    /// somewhat more but orders ten times faster for the same factorization time (on the
    /// 98k-vertex lobed solid with its boundary last: 27 M factor entries, 43 ms of ordering
    /// and 0.91 s of factorization, against 21 M, 0.50 s and 0.98 s by METIS, CPU seconds);
    /// minimum degree on the interior fills more (28 M).
    pub fn for_mesh_then_last<const D: usize>(
        vertices: &[nalgebra::Point<f64, D>],
        pattern: faer::sparse::SymbolicSparseColMatRef<'_, usize>,
        last: &[usize],
    ) -> Self {
        Self::for_node_graph_then_last(vertices, &super::node_adjacency(pattern, D), last)
    }

    /// As [`Self::for_mesh_then_last`] from the node graph `adjacency` (one list per vertex,
    /// e.g. [`super::element_adjacency`]): the same order, without the stiffness pattern.
    pub fn for_node_graph_then_last<const D: usize>(
        vertices: &[nalgebra::Point<f64, D>],
        adjacency: &[Vec<usize>],
        last: &[usize],
    ) -> Self {
        let n = adjacency.len();
        let mut is_last = vec![false; D * n];
        let mut node_last = vec![false; n];
        let mut last_nodes = Vec::new();
        for &d in last.iter().filter(|&&d| d < D * n) {
            if !node_last[d / D] {
                node_last[d / D] = true;
                last_nodes.push(d / D);
            }
            is_last[d] = true;
        }
        let order = if D < 3 {
            super::nested_dissection(vertices, adjacency, &last_nodes)
        } else {
            super::metis_nested_dissection(adjacency, &last_nodes)
                .unwrap_or_else(|| super::nested_dissection(vertices, adjacency, &last_nodes))
        };
        let mut dofs: Vec<usize> = super::node_order_to_dofs(&order, D)
            .into_iter()
            .filter(|&d| !is_last[d])
            .collect();
        dofs.extend_from_slice(last);
        Ordering::Custom(dofs)
    }
}

/// The floating-point precision of the numeric Cholesky factorization.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Precision {
    /// L Lᵀ in f64; a solve is one forward and one backward substitution.
    #[default]
    Double,
    /// L Lᵀ in f32 — about 0.6 of the time and half the memory of the f64 factorization of a
    /// large 3D stiffness (on the 20.8k-vertex Gmsh cube: 1.6 s against 2.7 s, 184 MB against
    /// 368 MB) — with every solve refined in f64: conjugate gradients on K (f64) preconditioned
    /// by the f32 factor, to a relative residual of [`MIXED_REL_TOL`] (about that of the f64
    /// solve; mixed-precision iterative refinement, as PARDISO offers with a single-precision
    /// factorization). A right-hand side whose refinement does not converge within
    /// [`MIXED_MAX_ITERS`] (K so ill-conditioned that single precision cannot precondition it)
    /// is solved with an f64 factorization made then, once, and kept; a K whose f32
    /// factorization meets a non-positive pivot is factorised in f64 from the start
    /// ([`super::ConstrainedSolver::precision`] then says `Double`).
    Mixed,
}

/// The relative residual ‖b − K x‖ / ‖b‖ a mixed-precision solve is refined to.
pub const MIXED_REL_TOL: f64 = 1e-12;

/// Refinement iterations (each one f32 solve and one f64 product with K) before a
/// mixed-precision solve falls back to an f64 factorization.
pub const MIXED_MAX_ITERS: usize = 20;

/// The factor's values in their precision.
#[derive(Debug, Clone)]
pub(super) enum Values {
    Double(Vec<f64>),
    Single(Vec<f32>),
}

/// A sparse L Lᵀ factorization whose symbolic part (ordering, elimination tree, supernodes) is
/// shared and reused by numeric refactorizations.
#[derive(Debug, Clone)]
pub(super) struct Factor {
    pub(super) symbolic: Arc<SymbolicCholesky<usize>>,
    pub(super) values: Values,
}

/// Factors with fewer entries than this are factorised and solved on one thread: below it the
/// hand-off to the thread pool costs more than it saves (the 1,085-vertex jelly, 0.5 M
/// entries, restores faster sequentially).
pub const PARALLEL_MIN_FACTOR_NNZ: usize = 2_000_000;

/// The parallelism for a factor of `nnz` entries: faer's global setting, or sequential for
/// small factors.
pub(super) fn parallelism_for(nnz: usize) -> faer::Par {
    if nnz < PARALLEL_MIN_FACTOR_NNZ {
        faer::Par::Seq
    } else {
        faer::get_global_parallelism()
    }
}

impl Factor {
    pub(super) fn precision(&self) -> Precision {
        match self.values {
            Values::Double(_) => Precision::Double,
            Values::Single(_) => Precision::Mixed,
        }
    }

    /// The f64 values, if the factor is in f64.
    pub(super) fn double(&self) -> Option<&[f64]> {
        match &self.values {
            Values::Double(v) => Some(v),
            Values::Single(_) => None,
        }
    }

    /// Applies (L Lᵀ)⁻¹ in the factor's precision: the exact solve of an f64 factor, the
    /// preconditioner of a mixed-precision one.
    pub(super) fn apply_in_place(&self, mut rhs: MatMut<'_, f64>) {
        let par = parallelism_for(self.symbolic.len_val());
        match &self.values {
            Values::Double(values) => {
                let req = self.symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), par);
                let mut mem = MemBuffer::new(req);
                LltRef::new(&self.symbolic, values).solve_in_place_with_conj(
                    Conj::No,
                    rhs,
                    par,
                    MemStack::new(&mut mem),
                );
            }
            Values::Single(values) => {
                let mut single = Mat::<f32>::from_fn(rhs.nrows(), rhs.ncols(), |i, j| rhs[(i, j)] as f32);
                let req = self.symbolic.solve_in_place_scratch::<f32>(rhs.ncols(), par);
                let mut mem = MemBuffer::new(req);
                LltRef::new(&self.symbolic, values).solve_in_place_with_conj(
                    Conj::No,
                    single.as_mut(),
                    par,
                    MemStack::new(&mut mem),
                );
                for j in 0..rhs.ncols() {
                    for i in 0..rhs.nrows() {
                        rhs[(i, j)] = f64::from(single[(i, j)]);
                    }
                }
            }
        }
    }
}

/// A float whose all-zero bit pattern is 0.0 (f32, f64): a factor's values can come from zeroed
/// memory.
pub(super) trait ZeroBits: faer::traits::ComplexField + Copy {}
impl ZeroBits for f32 {}
impl ZeroBits for f64 {}

/// `len` zeros from the allocator's zeroed memory (fresh pages from the system for a large
/// factor: no pass writing the zeros, which faer's factorization overwrites anyway), or `None`
/// when the memory cannot be had.
pub(super) fn zeroed_values<T: ZeroBits>(len: usize) -> Option<Vec<T>> {
    if len == 0 {
        return Some(Vec::new());
    }
    let layout = std::alloc::Layout::array::<T>(len).ok()?;
    // SAFETY: the layout has a non-zero size; a non-null result is a zeroed allocation of
    // `len` T (f32 or f64, whose all-zero bits are 0.0) from the global allocator with T's
    // alignment — what `Vec::from_raw_parts` requires for a vector of length and capacity `len`.
    unsafe {
        let ptr = std::alloc::alloc_zeroed(layout).cast::<T>();
        if ptr.is_null() {
            return None;
        }
        Some(Vec::from_raw_parts(ptr, len, len))
    }
}

/// The numeric L Lᵀ factorization of the reduced lower triangle with values `r_vals` (in the
/// precision of T) on `symbolic`.
pub(super) fn numeric_factor<T: ZeroBits>(
    reduced: &SymbolicSparseColMat<usize>,
    r_vals: &[T],
    symbolic: &SymbolicCholesky<usize>,
    free: &[usize],
) -> Result<Vec<T>, SolveError> {
    let mat = faer::sparse::SparseColMatRef::new(reduced.as_ref(), r_vals);
    let len = symbolic.len_val();
    let mut values = zeroed_values::<T>(len).ok_or(SolveError::OutOfMemory {
        bytes: len.saturating_mul(std::mem::size_of::<T>()),
    })?;
    let par = parallelism_for(len);
    let req = symbolic.factorize_numeric_llt_scratch::<T>(par, Default::default());
    let mut mem = MemBuffer::try_new(req).map_err(|_| SolveError::OutOfMemory {
        bytes: req.size_bytes(),
    })?;
    symbolic
        .factorize_numeric_llt(
            &mut values,
            mat,
            Side::Lower,
            Default::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        )
        .map_err(|e| {
            let faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index } = e;
            SolveError::NotPositiveDefinite {
                dof: symbolic
                    .perm()
                    .and_then(|p| p.arrays().0.get(index).copied())
                    .and_then(|i| free.get(i).copied())
                    .unwrap_or(index),
            }
        })?;
    Ok(values)
}

/// The symbolic Cholesky factorization of the reduced lower triangle with `ordering` (whose
/// DOFs are global: `free_index` maps them to free positions).
pub(super) fn symbolic_factor(
    reduced: &SymbolicSparseColMat<usize>,
    free_index: &[usize],
    ordering: &Ordering,
) -> Result<SymbolicCholesky<usize>, SolveError> {
    let params = CholeskySymbolicParams::default();
    let generic = |e: faer::sparse::FaerError| SolveError::Factorization(FactorizationFault::Faer(e));
    match ordering {
        Ordering::Amd => {
            factorize_symbolic_cholesky(reduced.as_ref(), Side::Lower, SymmetricOrdering::Amd, params)
                .map_err(generic)
        }
        Ordering::Custom(order) => {
            let m = reduced.nrows();
            let mut inv = vec![usize::MAX; m];
            let mut fwd = Vec::with_capacity(m);
            for &dof in order {
                match free_index.get(dof).copied() {
                    Some(i) if i != usize::MAX => {
                        if inv[i] == usize::MAX {
                            inv[i] = fwd.len();
                            fwd.push(i);
                        }
                    }
                    Some(_) => {}
                    None => {
                        return Err(SolveError::InvalidDof {
                            dof,
                            dofs: free_index.len(),
                        });
                    }
                }
            }
            for (i, slot) in inv.iter_mut().enumerate() {
                if *slot == usize::MAX {
                    *slot = fwd.len();
                    fwd.push(i);
                }
            }
            let p = faer::perm::PermRef::new_checked(&fwd, &inv, m);
            factorize_symbolic_cholesky(
                reduced.as_ref(),
                Side::Lower,
                SymmetricOrdering::Custom(p),
                params,
            )
            .map_err(generic)
        }
        Ordering::AmdThenLast(last) => {
            let m = reduced.nrows();
            let mut is_last = vec![false; m];
            let mut tail = Vec::with_capacity(last.len());
            for &dof in last {
                match free_index.get(dof).copied() {
                    Some(i) if i != usize::MAX && !is_last[i] => {
                        is_last[i] = true;
                        tail.push(i);
                    }
                    Some(i) if i != usize::MAX => {}
                    _ => {
                        return Err(SolveError::InvalidDof {
                            dof,
                            dofs: free_index.len(),
                        });
                    }
                }
            }
            // AMD on the sub-pattern of the other DOFs.
            let head: Vec<usize> = (0..m).filter(|&i| !is_last[i]).collect();
            let mut sub_index = vec![usize::MAX; m];
            for (s, &i) in head.iter().enumerate() {
                sub_index[i] = s;
            }
            let (cp, ri) = (reduced.col_ptr(), reduced.row_idx());
            let mut s_col_ptr = vec![0usize];
            let mut s_row_idx = Vec::new();
            for &j in &head {
                for &i in &ri[cp[j]..cp[j + 1]] {
                    if sub_index[i] != usize::MAX {
                        s_row_idx.push(sub_index[i]);
                    }
                }
                s_col_ptr.push(s_row_idx.len());
            }
            let h = head.len();
            let sub = SymbolicSparseColMat::new_checked(h, h, s_col_ptr, None, s_row_idx);
            let mut perm = vec![0usize; h];
            let mut perm_inv = vec![0usize; h];
            if h > 0 {
                let req = faer::sparse::linalg::amd::order_scratch::<usize>(h, sub.compute_nnz());
                let mut mem = MemBuffer::try_new(req).map_err(|_| SolveError::OutOfMemory {
                    bytes: req.size_bytes(),
                })?;
                faer::sparse::linalg::amd::order(
                    &mut perm,
                    &mut perm_inv,
                    sub.as_ref(),
                    Default::default(),
                    MemStack::new(&mut mem),
                )
                .map_err(generic)?;
            }
            let fwd: Vec<usize> = perm.iter().map(|&s| head[s]).chain(tail).collect();
            let mut inv = vec![0usize; m];
            for (pos, &i) in fwd.iter().enumerate() {
                inv[i] = pos;
            }
            let p = faer::perm::PermRef::new_checked(&fwd, &inv, m);
            factorize_symbolic_cholesky(
                reduced.as_ref(),
                Side::Lower,
                SymmetricOrdering::Custom(p),
                params,
            )
            .map_err(generic)
        }
    }
}
