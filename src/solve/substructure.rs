//! The trailing factor of a node set's Schur complement by two substructures factorised at once
//! ([`super::ComplianceMethod::Substructured`]).
//!
//! [`super::ComplianceMethod::Schur`] eliminates everything but the set S in one sparse
//! factorization, whose supernodes faer visits one after another: on a 2D mesh most of its
//! time goes to many small supernodes on one core. Here the top separator Σ of the nested
//! dissection ([`super::bisection`]) splits the other nodes into two parts with no element
//! between them; with Γ = Σ ∪ S each part h (its own elements only) is factorised on its own
//! thread with its Γ DOFs last and αI added to them:
//!
//! [K_II  K_IΓ; K_ΓI  K^h_ΓΓ + αI] = L^h L^hᵀ,  L^h = [L_h 0; X_h L̃_h],
//!
//! so the part's Schur complement on Γ is S_h = L̃_h L̃_hᵀ − αI (α, the mean diagonal of K^h on Γ,
//! makes the trailing block definite although a part alone floats; it changes no entry of
//! S_h beyond round-off of its own size). Σ_h S_h is the Schur complement S_Γ of all the
//! interior on Γ; its dense Cholesky factor L_Γ (Σ first, then S) ends with L₂₂, the trailing
//! factor of S that one factorization with S last gives (a Cholesky factor is unique). The
//! rigid part's forward solves Y = L⁻¹N_f split the same way: Z_h = L_h⁻¹ N_h from each part's
//! forward solve (which also gives X_h Z_h = −L̃_h W_h from its Γ rows W_h), then
//! Y_Γ = L_Γ⁻¹ (N_Γ − Σ_h X_h Z_h), so Yᵀ Y = Σ_h Z_hᵀ Z_h + Y_Γᵀ Y_Γ and Y's rows on S are Y_Γ's
//! last.
//!
//! Nothing else of the parts is kept but their stiffness matrices, from which the one global
//! factorization that whole displacement fields need is built on first use.

use faer::linalg::matmul::triangular::{BlockStructure, matmul as tri_matmul};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Accum, Mat, Par};
use nalgebra::Point;

use super::SolveError;
use super::ordering::Bisection;
use crate::fem::{Element, FeMesh, MaterialOf, StiffnessAssembler};

/// Interiors below this many nodes are not split: the two threads' hand-off and the parts'
/// own dense Γ blocks cost more than the halved factorization saves.
pub const SUBSTRUCTURE_MIN_INTERIOR_NODES: usize = 1_000;

/// In 3D, interiors above this many nodes are not split: a tet mesh's separators are large
/// (about n^(2/3) nodes against n^(1/2) in 2D), so the parts' own dense Γ blocks (each
/// factorised and multiplied out, about 2 |Γ_h|³/3 flops apiece) cost more than the two
/// threads save. Measured on cubes with the pick-up's contact candidates (2026-12-17, the
/// same minutes): 2,744 vertices 0.18–0.19 s substructured vs 0.17–0.20 s in one
/// factorization (even), 10,648 vertices 2.44 vs 1.83–1.88 s, 29,791 vertices 18.7–18.8 vs
/// 11.7–12.0 s. In 2D there is no upper limit: refined lobed solids took (set-up and map,
/// alternating runs) 0.25–0.27 s against 0.30–0.33 s at 29,450 vertices, 1.19–1.32 s against
/// 1.30–1.36 s at 98,024 and 3.22–3.31 s against 3.27–3.39 s at 200,000.
pub const SUBSTRUCTURE_MAX_INTERIOR_NODES_3D: usize = 5_000;

/// Whether [`super::ComplianceMethod::Substructured`] splits an interior of `interior` nodes
/// of a `dim`-dimensional mesh (otherwise C is computed as [`super::ComplianceMethod::Schur`]).
pub fn substructure_pays(dim: usize, interior: usize) -> bool {
    interior >= SUBSTRUCTURE_MIN_INTERIOR_NODES && (dim < 3 || interior <= SUBSTRUCTURE_MAX_INTERIOR_NODES_3D)
}

/// A dense Γ block of at least this many DOFs is factorised on all threads (nothing else runs
/// beside it): 29,450 vertices 0.25 vs 0.33 s set-up and map, 98,024 1.07 vs 1.23 s for the
/// factorization. The 3,111-vertex solid's block (431 DOFs) stays on one thread, where the
/// hand-off costs more than it saves.
const PARALLEL_GAMMA_MIN_DOFS: usize = 600;

/// The mesh of one part: its elements renumbered onto its own vertices (the part's nodes, then
/// its Γ nodes).
struct PartMesh<const D: usize, M: FeMesh<D>> {
    kind: std::marker::PhantomData<fn() -> M>,
    vertices: Vec<Point<f64, D>>,
    /// `NODES` local vertex indices per element.
    elements: Vec<usize>,
}

impl<const D: usize, M: FeMesh<D>> FeMesh<D> for PartMesh<D, M> {
    type Element = M::Element;

    fn vertices(&self) -> &[Point<f64, D>] {
        &self.vertices
    }

    fn num_elements(&self) -> usize {
        self.elements.len() / <M::Element as Element<D>>::NODES
    }

    fn element(&self, e: usize) -> &[usize] {
        let k = <M::Element as Element<D>>::NODES;
        &self.elements[k * e..k * (e + 1)]
    }
}

/// What one part contributes.
struct Part {
    /// Positions in Γ of the part's free Γ DOFs (increasing: the part orders them as Γ does).
    gamma: Vec<usize>,
    /// S_h = L̃_h L̃_hᵀ − αI on those DOFs (lower triangle).
    schur: Mat<f64>,
    /// X_h Z_h on those DOFs (one column per rigid mode).
    coupling: Mat<f64>,
    /// Z_hᵀ Z_h.
    gram: Mat<f64>,
    /// The part's stiffness (without α) and each local DOF's global DOF.
    k: SparseColMat<usize, f64>,
    dof_map: Vec<usize>,
    factor_nnz: usize,
}

/// The trailing factor of S and the rigid part's forward quantities, with the parts' matrices.
pub(super) struct Substructured {
    /// L₂₂ (t × t, lower), the set's free DOFs in the order of `tail`.
    pub l22: Mat<f64>,
    /// Y's rows on the set's free DOFs (t × r).
    pub y_set: Mat<f64>,
    /// Yᵀ Y = N_fᵀ K_ff⁻¹ N_f (r × r).
    pub gram: Mat<f64>,
    /// The parts' stiffness matrices and DOF maps, whose sum is K.
    pub parts: Vec<(SparseColMat<usize, f64>, Vec<usize>)>,
    /// Entries of the parts' sparse factors and of L_Γ.
    pub factor_nnz: usize,
}

/// The substructured factorization of K for the set DOFs `tail` (global DOFs, free, in C's
/// order) of `mesh`, split by `bisection` (of the nodes other than the set), with the DOFs
/// `pins` removed and the rigid `basis` (one vector of D n entries per mode).
pub(super) fn factorize<const D: usize, M: FeMesh<D>>(
    mesh: &M,
    material: &MaterialOf<D, M>,
    bisection: &Bisection,
    tail: &[usize],
    pins: &[usize],
    basis: &[Vec<f64>],
) -> Result<Substructured, SolveError> {
    let n = mesh.vertices().len();
    let nd = D * n;
    let mut pinned = vec![false; nd];
    for &d in pins.iter().filter(|&&d| d < nd) {
        pinned[d] = true;
    }
    // side: 0 = Γ, 1 and 2 = the parts.
    let mut side = vec![0u8; n];
    for (h, part) in bisection.parts.iter().enumerate() {
        for &v in part {
            side[v] = h as u8 + 1;
        }
    }
    // Γ's DOFs: the separator's free DOFs, then the set's (its free DOFs last, in C's order).
    let mut gamma_pos = vec![usize::MAX; nd];
    let mut gamma: Vec<usize> = bisection
        .separator
        .iter()
        .flat_map(|&v| (0..D).map(move |c| D * v + c))
        .filter(|&d| !pinned[d])
        .collect();
    gamma.extend_from_slice(tail);
    for (i, &d) in gamma.iter().enumerate() {
        gamma_pos[d] = i;
    }
    let (g, t) = (gamma.len(), tail.len());
    // Each element to the part that holds one of its nodes (Γ-only elements to the first).
    let mut elements: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
    for e in 0..mesh.num_elements() {
        let nodes = mesh.element(e);
        let mut owner = 0u8;
        for &v in nodes {
            let s = side[v];
            if s != 0 {
                if owner != 0 && owner != s {
                    return Err(SolveError::Factorization(format!(
                        "element {e} joins both parts of the bisection: the separator does not separate"
                    )));
                }
                owner = s;
            }
        }
        elements[usize::from(owner.max(1) - 1)].push(e);
    }
    let one = |h: usize| {
        part::<D, M>(
            mesh,
            material,
            &bisection.parts[h],
            &elements[h],
            &side,
            &gamma,
            &gamma_pos,
            &pinned,
            basis,
        )
    };
    let (a, b) = rayon::join(|| one(0), || one(1));
    let parts = [a?, b?];
    // S_Γ = Σ_h S_h, then L_Γ.
    let mut lg = Mat::<f64>::zeros(g, g);
    for p in &parts {
        for (j, &gj) in p.gamma.iter().enumerate() {
            for (i, &gi) in p.gamma.iter().enumerate().skip(j) {
                lg[(gi, gj)] += p.schur[(i, j)];
            }
        }
    }
    let par = if g >= PARALLEL_GAMMA_MIN_DOFS {
        faer::get_global_parallelism()
    } else {
        Par::Seq
    };
    let req =
        faer::linalg::cholesky::llt::factor::cholesky_in_place_scratch::<f64>(g, par, Default::default());
    let mut mem = faer::dyn_stack::MemBuffer::try_new(req).map_err(|_| SolveError::OutOfMemory {
        bytes: req.size_bytes(),
    })?;
    faer::linalg::cholesky::llt::factor::cholesky_in_place(
        lg.as_mut(),
        Default::default(),
        par,
        faer::dyn_stack::MemStack::new(&mut mem),
        Default::default(),
    )
    .map_err(|e| {
        let faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index } = e;
        SolveError::NotPositiveDefinite {
            dof: gamma.get(index).copied().unwrap_or(index),
        }
    })?;
    // Y_Γ = L_Γ⁻¹ (N_Γ − Σ_h X_h Z_h).
    let r = basis.len();
    let mut y = Mat::<f64>::from_fn(g, r, |i, c| basis[c][gamma[i]]);
    let mut gram = Mat::<f64>::zeros(r, r);
    for p in &parts {
        for (i, &gi) in p.gamma.iter().enumerate() {
            for c in 0..r {
                y[(gi, c)] -= p.coupling[(i, c)];
            }
        }
        gram += &p.gram;
    }
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(lg.as_ref(), y.as_mut(), par);
    gram += y.transpose() * &y;
    let l22 = lg.submatrix(g - t, g - t, t, t).to_owned();
    let y_set = y.subrows(g - t, t).to_owned();
    let factor_nnz = parts.iter().map(|p| p.factor_nnz).sum::<usize>() + g * (g + 1) / 2;
    Ok(Substructured {
        l22,
        y_set,
        gram,
        parts: parts.into_iter().map(|p| (p.k, p.dof_map)).collect(),
        factor_nnz,
    })
}

/// Factorises one part (its `nodes` in elimination order, its `elements`) with its Γ DOFs last
/// and returns its contributions.
#[allow(clippy::too_many_arguments)]
fn part<const D: usize, M: FeMesh<D>>(
    mesh: &M,
    material: &MaterialOf<D, M>,
    nodes: &[usize],
    elements: &[usize],
    side: &[u8],
    gamma: &[usize],
    gamma_pos: &[usize],
    pinned: &[bool],
    basis: &[Vec<f64>],
) -> Result<Part, SolveError> {
    let n = side.len();
    // The part's Γ nodes in Γ's order.
    let mut touches = vec![false; n];
    for &e in elements {
        for &v in mesh.element(e) {
            if side[v] == 0 {
                touches[v] = true;
            }
        }
    }
    let mut local_nodes: Vec<usize> = nodes.to_vec();
    for &d in gamma.iter() {
        let v = d / D;
        if touches[v] {
            touches[v] = false;
            local_nodes.push(v);
        }
    }
    // (A pinned Γ node has no free DOF in `gamma`: add it through its elements.)
    let mut local = vec![usize::MAX; n];
    for (i, &v) in local_nodes.iter().enumerate() {
        local[v] = i;
    }
    for &e in elements {
        for &v in mesh.element(e) {
            if local[v] == usize::MAX {
                local[v] = local_nodes.len();
                local_nodes.push(v);
            }
        }
    }
    let per = <M::Element as Element<D>>::NODES;
    let mut local_elements = Vec::with_capacity(per * elements.len());
    for &e in elements {
        local_elements.extend(mesh.element(e).iter().map(|&v| local[v]));
    }
    let sub = PartMesh::<D, M> {
        kind: std::marker::PhantomData,
        vertices: local_nodes.iter().map(|&v| mesh.vertices()[v]).collect(),
        elements: local_elements,
    };
    let k = StiffnessAssembler::new(&sub)?.assemble(&sub, material)?;
    let dof_map: Vec<usize> = local_nodes
        .iter()
        .flat_map(|&v| (0..D).map(move |c| D * v + c))
        .collect();
    let fixed: Vec<usize> = (0..dof_map.len()).filter(|&l| pinned[dof_map[l]]).collect();
    // α: the mean diagonal of K^h on the part's free Γ DOFs (after its interior DOFs).
    let first_gamma = D * nodes.len();
    let (cp, ri) = (k.symbolic().col_ptr(), k.symbolic().row_idx());
    let is_gamma = |l: usize| l >= first_gamma && !pinned[dof_map[l]];
    let diag: Vec<usize> = (first_gamma..dof_map.len())
        .filter(|&l| is_gamma(l))
        .filter_map(|l| (cp[l]..cp[l + 1]).find(|&p| ri[p] == l))
        .collect();
    let alpha = diag.iter().map(|&p| k.val()[p]).sum::<f64>() / diag.len().max(1) as f64;
    if !(alpha.is_finite() && alpha > 0.0) {
        return Err(SolveError::NonFinite {
            what: "stiffness matrix",
        });
    }
    let mut shifted = k.clone();
    for &p in &diag {
        shifted.val_mut()[p] += alpha;
    }
    let order: Vec<usize> = (0..dof_map.len()).collect();
    let solver = super::ConstrainedSolver::with_ordering(shifted, &fixed, &super::Ordering::Custom(order))?;
    let gamma_local: Vec<usize> = (first_gamma..dof_map.len()).filter(|&l| is_gamma(l)).collect();
    let th = gamma_local.len();
    let positions: Vec<usize> = gamma_local.iter().map(|&l| gamma_pos[dof_map[l]]).collect();
    if positions.contains(&usize::MAX) || positions.windows(2).any(|w| w[0] >= w[1]) {
        return Err(SolveError::Factorization(
            "a part's Γ DOFs are not in Γ's order".into(),
        ));
    }
    // (faer keeps a custom order as given; checked, as the global Schur path does.)
    let eliminated = solver.elimination_order();
    let m = eliminated.len();
    if th > m
        || gamma_local
            .iter()
            .zip(&eliminated[m - th..])
            .any(|(&l, &f)| solver.free_index(l) != Some(f))
    {
        return Err(SolveError::Factorization(
            "a part's ordering did not eliminate its Γ DOFs last".into(),
        ));
    }
    let lt = solver.trailing_factor(th)?;
    // S_h = L̃ L̃ᵀ − αI.
    let mut schur = Mat::<f64>::zeros(th, th);
    tri_matmul(
        schur.as_mut(),
        BlockStructure::TriangularLower,
        Accum::Replace,
        lt.as_ref(),
        BlockStructure::TriangularLower,
        lt.transpose(),
        BlockStructure::TriangularUpper,
        1.0,
        Par::Seq,
    );
    for i in 0..th {
        schur[(i, i)] -= alpha;
    }
    // The forward solve of [N on the part's free interior DOFs; 0 on Γ].
    let free = solver.free_dofs();
    let order = eliminated;
    let r = basis.len();
    let mut rhs = Mat::<f64>::zeros(m, r);
    for (q, &f) in order.iter().enumerate().take(m - th) {
        let d = dof_map[free[f]];
        for (c, b) in basis.iter().enumerate() {
            rhs[(q, c)] = b[d];
        }
    }
    solver.solve_l_in_place(rhs.as_mut())?;
    let z = rhs.subrows(0, m - th);
    let gram = z.transpose() * z;
    // X_h Z_h = −L̃ W_h.
    let w = rhs.subrows(m - th, th);
    let mut coupling = Mat::<f64>::zeros(th, r);
    tri_matmul(
        coupling.as_mut(),
        BlockStructure::Rectangular,
        Accum::Replace,
        lt.as_ref(),
        BlockStructure::TriangularLower,
        w,
        BlockStructure::Rectangular,
        -1.0,
        Par::Seq,
    );
    Ok(Part {
        gamma: positions,
        schur,
        coupling,
        gram,
        factor_nnz: solver.factor_nnz(),
        k,
        dof_map,
    })
}

/// K (D n × D n, both triangles) as the sum of the parts' matrices.
pub(super) fn assemble_parts(
    dofs: usize,
    parts: &[(SparseColMat<usize, f64>, Vec<usize>)],
) -> Result<SparseColMat<usize, f64>, SolveError> {
    let entries: usize = parts.iter().map(|(k, _)| k.val().len()).sum();
    let mut triplets = Vec::with_capacity(entries);
    for (k, map) in parts {
        let (cp, ri) = (k.symbolic().col_ptr(), k.symbolic().row_idx());
        for j in 0..k.ncols() {
            for p in cp[j]..cp[j + 1] {
                triplets.push(Triplet::new(map[ri[p]], map[j], k.val()[p]));
            }
        }
    }
    SparseColMat::try_new_from_triplets(dofs, dofs, &triplets)
        .map_err(|e| SolveError::Factorization(format!("summing the parts' stiffness: {e:?}")))
}
