//! The compliance G_SS = (K_ff⁻¹)_SS of a node set S by two substructures factorised at once
//! ([`super::ComplianceMethod::Substructured`]).
//!
//! [`super::ComplianceMethod::Schur`] eliminates everything but S in one sparse factorization,
//! whose supernodes faer visits one after another: on a 2D mesh most of its time goes to many
//! small supernodes on one core. Here the top separator of the nested dissection
//! ([`super::bisection`]) splits the other nodes into two parts with no element between them.
//! Each set node that only one part's elements hold joins that part (S_h); the separator and the
//! set nodes both parts hold form Σ'. In the order [I₁, S₁, I₂, S₂, Σ'] K is block
//! arrow-shaped, K = [A₁ 0 B₁; 0 A₂ B₂; B₁ᵀ B₂ᵀ K_Σ'Σ'] with A_h the part's own block on
//! I_h ∪ S_h, and
//!
//! K⁻¹ = A⁻¹ + A⁻¹B T⁻¹ BᵀA⁻¹ (top left), −A⁻¹B T⁻¹, T⁻¹;  T = K_Σ'Σ' − Σ_h B_hᵀ A_h⁻¹ B_h.
//!
//! Each part h (its own elements only) is factorised on its own thread in the order
//! [I_h, S_h, Σ'_h] with αI added on Σ'_h (α, the mean diagonal of K^h there, makes that block
//! definite although a part alone floats). Its factor's trailing block is
//! [L_SS 0; X_S L̃_h]: L_SS L_SSᵀ is the Schur complement of I_h on S_h inside A_h, so
//! (A_h⁻¹)_SS = (L_SS L_SSᵀ)⁻¹; the S_h rows of A_h⁻¹ B_h are Q_h = L_SS⁻ᵀ X_Sᵀ; and
//! L̃_h L̃_hᵀ − αI = S_h^Σ, the part's share of T. With L_Σ the dense Cholesky factor of
//! T = Σ_h S_h^Σ:
//!
//! G_SS = blockdiag_h (A_h⁻¹)_SS + V Vᵀ,  Vᵀ = L_Σ⁻¹ Uᵀ,
//!
//! U's rows Q_h on S_h and −e (the DOF's unit row) on the set DOFs in Σ'. No dense block of a
//! part is factorised only to be multiplied out again but L̃_h (Σ' alone), and the only global
//! dense factorization is T's. The rigid part (W = G N on S and M = Nᵀ G N) splits the same
//! way: each part's forward solve of N gives Y_h (its rows on S_h: Y_S) and, from its Σ' rows
//! W_h, X_h Y_h = −L̃_h W_h; then Y_Σ = L_Σ⁻¹ (N_Σ' − Σ_h X_h Y_h), M = Σ_h Y_hᵀ Y_h + Y_Σᵀ Y_Σ,
//! W_Σ = L_Σ⁻ᵀ Y_Σ, and W on S_h is L_SS⁻ᵀ Y_S − Q_h W_Σ (on Σ', W_Σ).
//!
//! Nothing else of the parts is kept but their stiffness matrices, from which the one global
//! factorization that whole displacement fields need is built on first use.

use faer::linalg::matmul::triangular::{BlockStructure, matmul as tri_matmul};
use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Accum, Mat, Par};
use nalgebra::Point;

use super::ordering::Bisection;
use super::{FactorizationFault, SolveError};
use crate::fem::{Element, FeMesh, MaterialOf, StiffnessAssembler};

/// Interiors below this many nodes are not split: the two threads' hand-off and the parts'
/// own dense blocks cost more than the halved factorization saves.
pub const SUBSTRUCTURE_MIN_INTERIOR_NODES: usize = 1_000;

/// In 3D, interiors above this many nodes are not split: a tet mesh's separators are large
/// (about n^(2/3) nodes against n^(1/2) in 2D), so the parts' dense trailing blocks (set share
/// and separator together, factorised inside each part) and the separator's dense block cost
/// more than the two threads save. Measured on cubes with the pick-up's contact candidates
/// (2026-12-17, the same minutes): 2,744 vertices 0.165 s substructured vs 0.18–0.19 s in one
/// factorization, 10,648 vertices 2.08–2.23 vs 2.05–2.12 s (even), 29,791 vertices
/// 15.2–15.4 vs 12.0–12.4 s. In 2D there is no upper limit: refined lobed solids took
/// (set-up and map, alternating runs, before the block-arrow form of the module docs made
/// the split cheaper still) 0.25–0.27 s against 0.30–0.33 s at 29,450 vertices, 1.19–1.32 s
/// against 1.30–1.36 s at 98,024 and 3.22–3.31 s against 3.27–3.39 s at 200,000.
pub const SUBSTRUCTURE_MAX_INTERIOR_NODES_3D: usize = 5_000;

/// Whether [`super::ComplianceMethod::Substructured`] splits an interior of `interior` nodes
/// of a `dim`-dimensional mesh (otherwise C is computed as [`super::ComplianceMethod::Schur`]).
pub fn substructure_pays(dim: usize, interior: usize) -> bool {
    interior >= SUBSTRUCTURE_MIN_INTERIOR_NODES && (dim < 3 || interior <= SUBSTRUCTURE_MAX_INTERIOR_NODES_3D)
}

/// The dense Σ' block is factorised on all threads from this many DOFs (nothing else runs
/// beside it); the 3,111-vertex solid's (126 DOFs) stays on one thread, where the hand-off
/// costs more than it saves.
const PARALLEL_GAMMA_MIN_DOFS: usize = 600;

/// The set's dense products (Vᵀ = L_Σ⁻¹ Uᵀ and V Vᵀ) run on all threads from this many free set
/// DOFs: on the 3,111-vertex solid (309) warm loops of set-up and map, alternating, took a
/// median 12.7–13.0 ms against 13.2–13.7 ms on one thread.
const PARALLEL_SET_MIN_DOFS: usize = 256;

/// The mesh of one part: its elements renumbered onto its own vertices (the part's nodes, then
/// its set and Σ' nodes).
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
    /// Positions in the set's free DOFs (`tail`) of the part's own set DOFs S_h (increasing).
    set: Vec<usize>,
    /// Positions in Σ' of the part's free Σ' DOFs (increasing).
    sigma: Vec<usize>,
    /// S_h^Σ = L̃_h L̃_hᵀ − αI on those Σ' DOFs (lower triangle).
    schur: Mat<f64>,
    /// (L_SS L_SSᵀ)⁻¹ on S_h (lower triangle): the part's own compliance with Σ' held.
    inverse: Mat<f64>,
    /// Q_h = L_SS⁻ᵀ X_Sᵀ (|S_h| × |Σ'_h|): the S_h rows of A_h⁻¹ B_h.
    q: Mat<f64>,
    /// L_SS⁻ᵀ Y_S (|S_h| × r), Y_S the S_h rows of the part's forward solve of N.
    w_set: Mat<f64>,
    /// X_h Y_h on the Σ' DOFs (one column per rigid mode).
    coupling: Mat<f64>,
    /// Y_hᵀ Y_h.
    gram: Mat<f64>,
    /// The part's stiffness (without α) and each local DOF's global DOF.
    k: SparseColMat<usize, f64>,
    dof_map: Vec<usize>,
    factor_nnz: usize,
}

/// G_SS and the rigid part's quantities of the set, with the parts' matrices.
pub(super) struct Substructured {
    /// G_SS = (K_ff⁻¹) on the set's free DOFs in the order of `tail` (t × t, lower triangle).
    pub inverse: Mat<f64>,
    /// W = G N on the set's free DOFs (t × r).
    pub w_set: Mat<f64>,
    /// M = Nᵀ G N (r × r).
    pub gram: Mat<f64>,
    /// The parts' stiffness matrices and DOF maps, whose sum is K.
    pub parts: Vec<(SparseColMat<usize, f64>, Vec<usize>)>,
    /// Entries of the parts' sparse factors and of L_Σ.
    pub factor_nnz: usize,
}

/// The parallelism for a dense block of `n` rows that runs with nothing beside it.
fn dense_par(n: usize) -> Par {
    if n >= PARALLEL_GAMMA_MIN_DOFS {
        faer::get_global_parallelism()
    } else {
        Par::Seq
    }
}

/// G_SS and the rigid quantities for the set DOFs `tail` (global DOFs, free, in C's order) of
/// `mesh`, split by `bisection` (of the nodes other than the set), with the DOFs `pins`
/// removed and the rigid `basis` (one vector of D n entries per mode).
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
    // side: 0 = Σ or the set, 1 and 2 = the parts.
    let mut side = vec![0u8; n];
    for (h, part) in bisection.parts.iter().enumerate() {
        for &v in part {
            side[v] = h as u8 + 1;
        }
    }
    let mut tail_pos = vec![usize::MAX; nd];
    for (p, &d) in tail.iter().enumerate() {
        tail_pos[d] = p;
    }
    // Each element to the part that holds one of its nodes (elements of Σ and set nodes only
    // to the first); `touch` marks the parts whose elements hold a node.
    let mut elements: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
    let mut touch = vec![0u8; n];
    for e in 0..mesh.num_elements() {
        let nodes = mesh.element(e);
        let mut owner = 0u8;
        for &v in nodes {
            let s = side[v];
            if s != 0 {
                if owner != 0 && owner != s {
                    return Err(SolveError::Factorization(
                        FactorizationFault::ElementAcrossSeparator { element: e },
                    ));
                }
                owner = s;
            }
        }
        let h = owner.max(1);
        elements[usize::from(h - 1)].push(e);
        for &v in nodes {
            touch[v] |= h;
        }
    }
    // Σ' = the separator and the set nodes that both parts hold (their free DOFs: the
    // separator's in its order, then those set DOFs in C's order); every other set node
    // belongs to the one part whose elements hold it (class 1 or 2).
    let mut class = vec![0u8; n];
    let mut sigma: Vec<usize> = bisection
        .separator
        .iter()
        .flat_map(|&v| (0..D).map(move |c| D * v + c))
        .filter(|&d| !pinned[d])
        .collect();
    for &d in tail {
        let v = d / D;
        if touch[v] == 1 || touch[v] == 2 {
            class[v] = touch[v];
        } else {
            sigma.push(d);
        }
    }
    let mut sigma_pos = vec![usize::MAX; nd];
    for (i, &d) in sigma.iter().enumerate() {
        sigma_pos[d] = i;
    }
    let (g, t) = (sigma.len(), tail.len());
    if g == 0 {
        return Err(SolveError::Factorization(FactorizationFault::NoSeparator));
    }
    let one = |h: usize| {
        part::<D, M>(
            mesh,
            material,
            &Split {
                nodes: &bisection.parts[h],
                elements: &elements[h],
                class: &class,
                own: h as u8 + 1,
                tail,
                sigma: &sigma,
                tail_pos: &tail_pos,
                sigma_pos: &sigma_pos,
                pinned: &pinned,
            },
            basis,
        )
    };
    let (a, b) = rayon::join(|| one(0), || one(1));
    let parts = [a?, b?];
    // S_Σ = Σ_h S_h^Σ, then L_Σ.
    let mut lg = Mat::<f64>::zeros(g, g);
    for p in &parts {
        for (j, &gj) in p.sigma.iter().enumerate() {
            for (i, &gi) in p.sigma.iter().enumerate().skip(j) {
                lg[(gi, gj)] += p.schur[(i, j)];
            }
        }
    }
    let par = dense_par(g);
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
            dof: sigma.get(index).copied().unwrap_or(index),
        }
    })?;
    let l_sigma = lg.as_ref();
    // Rigid part: Y_Σ = L_Σ⁻¹ (N_Σ − Σ_h X_h Y_h), M = Σ_h Y_hᵀ Y_h + Y_Σᵀ Y_Σ, W_Σ = L_Σ⁻ᵀ Y_Σ.
    let r = basis.len();
    let mut y = Mat::<f64>::from_fn(g, r, |i, c| basis[c][sigma[i]]);
    let mut gram = Mat::<f64>::zeros(r, r);
    for p in &parts {
        for (i, &gi) in p.sigma.iter().enumerate() {
            for c in 0..r {
                y[(gi, c)] -= p.coupling[(i, c)];
            }
        }
        gram += &p.gram;
    }
    solve_lower_triangular_in_place(l_sigma, y.as_mut(), Par::Seq);
    gram += y.transpose() * &y;
    let mut w_sigma = y;
    solve_upper_triangular_in_place(l_sigma.transpose(), w_sigma.as_mut(), Par::Seq);
    // G_SS = blockdiag_h (A_h⁻¹)_SS + V Vᵀ with Vᵀ = L_Σ⁻¹ Uᵀ, U's rows Q_h on S_h and −e_Σ on
    // the set DOFs in Σ' (the blocks of K⁻¹ = L⁻ᵀ L⁻¹ in the order [parts with their S_h, Σ']).
    let mut vt = Mat::<f64>::zeros(g, t);
    for p in &parts {
        for (i, &pi) in p.set.iter().enumerate() {
            for (j, &sj) in p.sigma.iter().enumerate() {
                vt[(sj, pi)] = p.q[(i, j)];
            }
        }
    }
    for (i, &d) in sigma.iter().enumerate() {
        if tail_pos[d] != usize::MAX {
            vt[(i, tail_pos[d])] = -1.0;
        }
    }
    let par = if t >= PARALLEL_SET_MIN_DOFS {
        faer::get_global_parallelism()
    } else {
        Par::Seq
    };
    solve_lower_triangular_in_place(l_sigma, vt.as_mut(), par);
    let mut inverse = Mat::<f64>::zeros(t, t);
    tri_matmul(
        inverse.as_mut(),
        BlockStructure::TriangularLower,
        Accum::Replace,
        vt.transpose(),
        BlockStructure::Rectangular,
        vt.as_ref(),
        BlockStructure::Rectangular,
        1.0,
        par,
    );
    drop(vt);
    // W_S: on S_h, L_SS⁻ᵀ (Y_S − X_Sᵀ W_Σ) = L_SS⁻ᵀ Y_S − Q_h W_Σ; on Σ', W_Σ.
    let mut w_set = Mat::<f64>::zeros(t, r);
    for p in &parts {
        for (j, &pj) in p.set.iter().enumerate() {
            for (i, &pi) in p.set.iter().enumerate().skip(j) {
                inverse[(pi, pj)] += p.inverse[(i, j)];
            }
        }
        let ws = Mat::<f64>::from_fn(p.sigma.len(), r, |i, c| w_sigma[(p.sigma[i], c)]);
        let qw = &p.q * &ws;
        for (i, &pi) in p.set.iter().enumerate() {
            for c in 0..r {
                w_set[(pi, c)] = p.w_set[(i, c)] - qw[(i, c)];
            }
        }
    }
    for (i, &d) in sigma.iter().enumerate() {
        if tail_pos[d] != usize::MAX {
            for c in 0..r {
                w_set[(tail_pos[d], c)] = w_sigma[(i, c)];
            }
        }
    }
    let factor_nnz = parts.iter().map(|p| p.factor_nnz).sum::<usize>() + g * (g + 1) / 2;
    Ok(Substructured {
        inverse,
        w_set,
        gram,
        parts: parts.into_iter().map(|p| (p.k, p.dof_map)).collect(),
        factor_nnz,
    })
}

/// What [`part`] needs of the split.
struct Split<'a> {
    /// The part's interior nodes in elimination order, and its elements.
    nodes: &'a [usize],
    elements: &'a [usize],
    /// Per node: 1 or 2 for a set node held by that part alone, else 0.
    class: &'a [u8],
    /// This part's class.
    own: u8,
    /// The set's free DOFs (C's order) and Σ' (its order), with each DOF's position in them.
    tail: &'a [usize],
    sigma: &'a [usize],
    tail_pos: &'a [usize],
    sigma_pos: &'a [usize],
    pinned: &'a [bool],
}

/// Factorises one part (its interior in elimination order, then its own set nodes S_h, then
/// the Σ' nodes it touches, with αI on those) and returns its contributions.
fn part<const D: usize, M: FeMesh<D>>(
    mesh: &M,
    material: &MaterialOf<D, M>,
    split: &Split<'_>,
    basis: &[Vec<f64>],
) -> Result<Part, SolveError> {
    let n = split.class.len();
    // The part's Σ' nodes in Σ' order, its set nodes in C's order.
    let mut touches = vec![false; n];
    for &e in split.elements {
        for &v in mesh.element(e) {
            touches[v] = true;
        }
    }
    let mut local_nodes: Vec<usize> = split.nodes.to_vec();
    let mut push_in_order = |dofs: &[usize], local_nodes: &mut Vec<usize>, wanted: &dyn Fn(usize) -> bool| {
        for &d in dofs {
            let v = d / D;
            if touches[v] && wanted(v) {
                touches[v] = false;
                local_nodes.push(v);
            }
        }
    };
    push_in_order(split.tail, &mut local_nodes, &|v| split.class[v] == split.own);
    let first_sigma_node = local_nodes.len();
    push_in_order(split.sigma, &mut local_nodes, &|v| split.class[v] == 0);
    // (A node with no free DOF in Σ' or the set, e.g. a pinned one: added through its
    // elements, after the rest; all its DOFs are fixed.)
    let mut local = vec![usize::MAX; n];
    for (i, &v) in local_nodes.iter().enumerate() {
        local[v] = i;
    }
    for &e in split.elements {
        for &v in mesh.element(e) {
            if local[v] == usize::MAX {
                local[v] = local_nodes.len();
                local_nodes.push(v);
            }
        }
    }
    let per = <M::Element as Element<D>>::NODES;
    let mut local_elements = Vec::with_capacity(per * split.elements.len());
    for &e in split.elements {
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
    let pinned = split.pinned;
    let fixed: Vec<usize> = (0..dof_map.len()).filter(|&l| pinned[dof_map[l]]).collect();
    let free_local =
        |range: std::ops::Range<usize>| -> Vec<usize> { range.filter(|&l| !pinned[dof_map[l]]).collect() };
    let first_set = D * split.nodes.len();
    let first_sigma = D * first_sigma_node;
    let set_local = free_local(first_set..first_sigma);
    let sigma_local: Vec<usize> = free_local(first_sigma..dof_map.len())
        .into_iter()
        .filter(|&l| split.sigma_pos[dof_map[l]] != usize::MAX)
        .collect();
    if sigma_local.is_empty() {
        return Err(SolveError::Factorization(FactorizationFault::PartOffSeparator));
    }
    let set: Vec<usize> = set_local.iter().map(|&l| split.tail_pos[dof_map[l]]).collect();
    let sigma: Vec<usize> = sigma_local.iter().map(|&l| split.sigma_pos[dof_map[l]]).collect();
    let increasing = |p: &[usize]| p.iter().all(|&x| x != usize::MAX) && p.windows(2).all(|w| w[0] < w[1]);
    if !increasing(&set) || !increasing(&sigma) {
        return Err(SolveError::Factorization(FactorizationFault::PartOutOfOrder));
    }
    // α: the mean diagonal of K^h on the part's free Σ' DOFs, added there.
    let (cp, ri) = (k.symbolic().col_ptr(), k.symbolic().row_idx());
    let diag: Vec<usize> = sigma_local
        .iter()
        .filter_map(|&l| (cp[l]..cp[l + 1]).find(|&p| ri[p] == l))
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
    let (s, sg) = (set_local.len(), sigma_local.len());
    let th = s + sg;
    // (faer keeps a custom order as given; checked, as the global Schur path does.)
    let eliminated = solver.elimination_order();
    let m = eliminated.len();
    if th > m
        || set_local
            .iter()
            .chain(&sigma_local)
            .zip(&eliminated[m - th..])
            .any(|(&l, &f)| solver.free_index(l) != Some(f))
    {
        return Err(SolveError::Factorization(FactorizationFault::PartSetNotLast));
    }
    let lt = solver.trailing_factor(th)?;
    let (l_ss, x_s, l_t) = (
        lt.submatrix(0, 0, s, s),
        lt.submatrix(s, 0, sg, s),
        lt.submatrix(s, s, sg, sg),
    );
    // S_h^Σ = L̃ L̃ᵀ − αI.
    let mut schur = Mat::<f64>::zeros(sg, sg);
    tri_matmul(
        schur.as_mut(),
        BlockStructure::TriangularLower,
        Accum::Replace,
        l_t,
        BlockStructure::TriangularLower,
        l_t.transpose(),
        BlockStructure::TriangularUpper,
        1.0,
        Par::Seq,
    );
    for i in 0..sg {
        schur[(i, i)] -= alpha;
    }
    // (A_h⁻¹)_SS = (L_SS L_SSᵀ)⁻¹ and Q_h = L_SS⁻ᵀ X_Sᵀ.
    let inverse = super::dense::trailing_inverse(l_ss, Par::Seq)?;
    let mut q = x_s.transpose().to_owned();
    solve_upper_triangular_in_place(l_ss.transpose(), q.as_mut(), Par::Seq);
    // The forward solve of [N on the part's interior and set DOFs; 0 on Σ'].
    let free = solver.free_dofs();
    let r = basis.len();
    let mut rhs = Mat::<f64>::zeros(m, r);
    for (q, &f) in eliminated.iter().enumerate().take(m - sg) {
        let d = dof_map[free[f]];
        for (c, b) in basis.iter().enumerate() {
            rhs[(q, c)] = b[d];
        }
    }
    solver.solve_l_in_place(rhs.as_mut())?;
    let y = rhs.subrows(0, m - sg);
    let gram = y.transpose() * y;
    let mut w_set = rhs.subrows(m - th, s).to_owned();
    solve_upper_triangular_in_place(l_ss.transpose(), w_set.as_mut(), Par::Seq);
    // X_h Y_h = −L̃ W_h from the Σ' rows W_h of the solve.
    let w = rhs.subrows(m - sg, sg);
    let mut coupling = Mat::<f64>::zeros(sg, r);
    tri_matmul(
        coupling.as_mut(),
        BlockStructure::Rectangular,
        Accum::Replace,
        l_t,
        BlockStructure::TriangularLower,
        w,
        BlockStructure::Rectangular,
        -1.0,
        Par::Seq,
    );
    let factor_nnz = solver.factor_nnz();
    Ok(Part {
        set,
        sigma,
        schur,
        inverse,
        q,
        w_set,
        coupling,
        gram,
        factor_nnz,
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
        .map_err(|e| SolveError::Factorization(FactorizationFault::Assembly(e)))
}
