//! The compliance K⁺ between the DOFs of a chosen node set, from one sparse factorization, in
//! any dimension.
//!
//! The squeeze system (4.21) needs the responses f Wᵀ P of (4.20) at the finger nodes, i.e. the
//! entries of K⁺ = U Λ⁺ Uᵀ (4.15)–(4.19) between boundary DOFs; the contact problems of
//! Chapter 5 and the pick-up of Chapter 6 need the same block for the nodes that can touch a
//! finger or the table. For a node set S with D DOFs per node this module computes the dense
//! block C = (K⁺)_SS without the spectral decomposition:
//!
//! 1. Pin D(D+1)/2 DOFs that stop every rigid motion ([`super::rigid_pins`]); the pinned
//!    compliance is G = E_f K_ff⁻¹ E_fᵀ (zero on the pinned DOFs).
//! 2. Factorise K_ff = Pᵀ L Lᵀ P with a fill-reducing ordering of the other DOFs and the free
//!    DOFs of S last ([`Ordering::for_mesh_then_last`]). The trailing t × t block L₂₂ of L is
//!    the Cholesky factor of the Schur complement Σ = K_SS − K_SI K_II⁻¹ K_IS, so
//!    G_SS = Σ⁻¹ = L₂₂⁻ᵀ L₂₂⁻¹: one dense triangular inversion and product (faer's
//!    `llt::inverse`).
//! 3. Remove the rigid part exactly: K⁺ = Q G Q with Q = I − N Nᵀ, N the orthonormal rigid
//!    modes ((3.4), (6.33)). With W = G N (D(D+1)/2 solves) and M = Nᵀ W,
//!    C = G_SS − W_S N_Sᵀ − N_S W_Sᵀ + N_S M N_Sᵀ.
//!
//! The cost is one sparse factorization (whose trailing block is dense) and O(t³) dense work,
//! instead of D·|S| solves ([`ComplianceMethod::Solves`], the previous path, kept as a checked
//! fallback). The K⁺ columns of S over every DOF (for whole displacement fields in O(n) per
//! load) come from one backward substitution, Lᵀ X = [0; L₂₂⁻¹], on first use.

use std::sync::{Arc, OnceLock};

use faer::linalg::matmul::matmul;
use faer::sparse::SparseColMat;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use nalgebra::Point;

use super::dense::trailing_inverse;
use super::rigid::norm;
use super::{FactorizationFault, Ordering, RigidModes, SolveError, SparsePseudoInverse, rigid_pins};
use crate::fem::{FeMesh, MaterialOf};

/// What the global factorization is built from after [`ComplianceMethod::Substructured`]: the
/// parts' stiffness matrices (local DOF → global DOF), the vertices, the parts' factor size.
struct Deferred<const D: usize> {
    parts: Vec<(SparseColMat<usize, f64>, Vec<usize>)>,
    vertices: Vec<Point<f64, D>>,
    factor_nnz: usize,
}

/// Default budget for the dense working memory of a compliance block (1 GiB): about 5,400
/// DOFs with [`ComplianceMethod::Schur`] (1,800 nodes of a solid, 2,700 of a planar mesh).
pub const DEFAULT_COMPLIANCE_BUDGET: usize = 1 << 30;

/// Default budget for stored K⁺ columns over all DOFs (200 MB, 25 M entries): above it whole
/// displacement fields are computed by one sparse solve each instead.
pub const DEFAULT_COLUMNS_BUDGET: usize = 200_000_000;

/// Right-hand sides per blocked solve.
const BLOCK: usize = 64;

/// How the compliance block is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ComplianceMethod {
    /// The node set's DOFs ordered last in one factorization; C from the trailing block of L
    /// (the Schur complement) by a dense inversion.
    Schur,
    /// One solve per DOF of the set (blocked, 64 right-hand sides at a time) through a
    /// minimum-degree factorization: the previous path, kept as a check.
    Solves,
    /// As [`Self::Schur`], with the rest of the mesh split by its top separator into two parts
    /// factorised at once on two threads, C from their factors' trailing blocks and one dense
    /// factorization on the separator (module `substructure`); the global factorization,
    /// needed for whole fields only, is built on first use. It needs the mesh's elements ([`NodeCompliance::for_mesh`]): from an
    /// assembled K, and where it does not pay ([`super::substructure_pays`]: interiors below
    /// [`super::SUBSTRUCTURE_MIN_INTERIOR_NODES`] nodes, 3D interiors above
    /// [`super::SUBSTRUCTURE_MAX_INTERIOR_NODES_3D`]), C is computed by [`Self::Schur`]. The
    /// default.
    #[default]
    Substructured,
}

impl std::str::FromStr for ComplianceMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "schur" => Ok(Self::Schur),
            "solves" => Ok(Self::Solves),
            "substructured" => Ok(Self::Substructured),
            other => Err(format!(
                "unknown compliance method {other:?} (schur, substructured or solves)"
            )),
        }
    }
}

impl ComplianceMethod {
    /// A few words on how C was computed, for a user interface.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Schur => "Schur complement of one factorization",
            Self::Solves => "one solve per DOF of the set",
            Self::Substructured => "two substructures at once (global factor on first field)",
        }
    }
}

impl std::fmt::Display for ComplianceMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Schur => "schur",
            Self::Solves => "solves",
            Self::Substructured => "substructured",
        })
    }
}

/// Options of [`NodeCompliance::new`].
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ComplianceOptions {
    /// How C is computed (default: [`ComplianceMethod::Substructured`]).
    pub method: ComplianceMethod,
    /// Largest dense working memory, in bytes, for C ([`NodeCompliance::dense_bytes`]); a
    /// larger set is refused with [`SolveError::ComplianceTooLarge`] (default:
    /// [`DEFAULT_COMPLIANCE_BUDGET`], 1 GiB).
    pub budget_bytes: usize,
    /// Largest size, in bytes, of the stored K⁺ columns of the set over all DOFs
    /// (8 · D n · D |S|); above it [`NodeCompliance::columns`] is `None` and fields take one
    /// solve each (default: [`DEFAULT_COLUMNS_BUDGET`], 200 MB).
    pub columns_budget_bytes: usize,
}

impl Default for ComplianceOptions {
    fn default() -> Self {
        Self {
            method: ComplianceMethod::default(),
            budget_bytes: DEFAULT_COMPLIANCE_BUDGET,
            columns_budget_bytes: DEFAULT_COLUMNS_BUDGET,
        }
    }
}

/// The compliance K⁺ (rigid part removed) between all DOFs of a node set S of a mesh in `D`
/// dimensions, with the factorization it came from.
///
/// Row and column D·i + c of [`Self::matrix`] is DOF c of node `nodes()[i]`. In 2D with S the
/// boundary this is the block the squeeze engine tests placements with; in 3D with S the nodes
/// near the fingertips and the table it is the contact compliance of the pick-up (Ch. 6):
/// a contact solve on S needs only C and the rigid rows [`RigidModes::rows`], and the whole
/// field of the resulting contact forces is [`Self::field`].
#[derive(Clone)]
pub struct NodeCompliance<const D: usize> {
    nodes: Vec<usize>,
    /// Node → position in `nodes` (`usize::MAX` outside the set).
    position: Vec<usize>,
    c: Mat<f64>,
    /// The global factorization: made with C, or on first use from `deferred`.
    pinv: OnceLock<SparsePseudoInverse<D>>,
    /// What the global factorization is built from when C came from substructures.
    deferred: Option<Arc<Deferred<D>>>,
    modes: RigidModes<D>,
    method: ComplianceMethod,
    columns_budget: usize,
    columns: OnceLock<Option<Mat<f64>>>,
}

impl<const D: usize> std::fmt::Debug for NodeCompliance<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeCompliance")
            .field("dimension", &D)
            .field("nodes", &self.nodes.len())
            .field("method", &self.method)
            .field("factor_nnz", &self.factor_nnz())
            .field("columns_stored", &self.columns_stored())
            .finish()
    }
}

impl<const D: usize> NodeCompliance<D> {
    /// Factorises K (D n × D n, both triangles stored, as [`crate::fem::StiffnessAssembler`]
    /// builds it) for the mesh with `vertices` and computes the compliance between the DOFs
    /// of `nodes` (distinct node indices, in the order wanted for C). With
    /// [`ComplianceMethod::Substructured`], which needs the elements ([`Self::for_mesh`]), C is
    /// computed by [`ComplianceMethod::Schur`].
    ///
    /// Errors: a wrong size of K, a node out of range or listed twice, a dense working set
    /// above `options.budget_bytes` ([`SolveError::ComplianceTooLarge`], checked before any
    /// work), or a factorization failure.
    pub fn new(
        k: SparseColMat<usize, f64>,
        vertices: &[Point<f64, D>],
        nodes: &[usize],
        options: &ComplianceOptions,
    ) -> Result<Self, SolveError> {
        match options.method {
            ComplianceMethod::Schur | ComplianceMethod::Substructured => {
                Self::check(&k, vertices, nodes, options)?;
                let ordering = Self::schur_ordering(vertices, &super::node_adjacency(k.symbolic(), D), nodes);
                let plan = SparsePseudoInverse::<D>::plan(k.symbolic(), vertices, &ordering)?;
                Self::from_plan(plan, k, vertices, nodes, options)
            }
            ComplianceMethod::Solves => {
                let (position, _) = Self::check(&k, vertices, nodes, options)?;
                let columns = OnceLock::new();
                let fits = columns_fit(k.nrows(), D * nodes.len(), options.columns_budget_bytes);
                let pinv = SparsePseudoInverse::new(k, vertices)?;
                let (c, full) = solves_compliance(&pinv, nodes, fits)?;
                if fits {
                    let _ = columns.set(full);
                }
                Ok(Self::from_parts(
                    nodes,
                    position,
                    c,
                    pinv,
                    options.method,
                    options,
                    columns,
                ))
            }
        }
    }

    /// The compliance of `nodes` of `mesh` with `material`: assembles K and computes C by
    /// `options.method`, overlapping independent steps on two threads. For
    /// [`ComplianceMethod::Schur`] the elimination order (from the element graph) runs beside
    /// the pattern, the symbolic analysis beside the assembly; for
    /// [`ComplianceMethod::Substructured`] the two parts of the top separator are assembled
    /// and factorised at once (where [`super::substructure_pays`] and a separator is found;
    /// otherwise as [`ComplianceMethod::Schur`];
    /// [`Self::method`] tells which). The same C to round-off
    /// as [`Self::new`] on the assembled K.
    ///
    /// # Errors
    /// Those of [`Self::new`], and [`SolveError::Fem`] when the material or the mesh cannot
    /// be assembled.
    pub fn for_mesh<M: FeMesh<D>>(
        mesh: &M,
        material: &MaterialOf<D, M>,
        nodes: &[usize],
        options: &ComplianceOptions,
    ) -> Result<Self, SolveError> {
        use crate::fem::{ElasticMaterial, StiffnessAssembler};
        let vertices = mesh.vertices();
        match options.method {
            ComplianceMethod::Solves => {
                let k = StiffnessAssembler::new(mesh)?.assemble(mesh, material)?;
                Self::new(k, vertices, nodes, options)
            }
            ComplianceMethod::Schur => Self::schur_for_mesh(mesh, material, nodes, options, None),
            ComplianceMethod::Substructured => {
                material.validate().map_err(crate::fem::FemError::from)?;
                let (position, set_dofs) = Self::check_set(D * vertices.len(), nodes, options)?;
                let adjacency = super::element_adjacency(
                    vertices.len(),
                    (0..mesh.num_elements()).map(|e| mesh.element(e)),
                );
                let interior = vertices.len().saturating_sub(nodes.len());
                let split = super::substructure_pays(D, interior)
                    .then(|| super::bisection(vertices, &adjacency, nodes))
                    .flatten();
                if let Some(split) = split {
                    match Self::substructured(mesh, material, &split, nodes, position, &set_dofs, options) {
                        // A part that alone is not definite with its Σ' block regularised (e.g. held by
                        // a single node) or split badly: one factorization instead, which also
                        // reports a K that is singular in itself.
                        Err(SolveError::NotPositiveDefinite { .. } | SolveError::Factorization(_)) => {}
                        done => return done,
                    }
                }
                // (Reported as Schur: from_plan sets the method it used.)
                Self::schur_for_mesh(mesh, material, nodes, options, Some(adjacency))
            }
        }
    }

    /// [`ComplianceMethod::Schur`] for [`Self::for_mesh`]: the elimination order (from the
    /// element graph `adjacency`, built here when `None`) beside the pattern, the symbolic
    /// analysis beside the assembly.
    fn schur_for_mesh<M: FeMesh<D>>(
        mesh: &M,
        material: &MaterialOf<D, M>,
        nodes: &[usize],
        options: &ComplianceOptions,
        adjacency: Option<Vec<Vec<usize>>>,
    ) -> Result<Self, SolveError> {
        use crate::fem::StiffnessAssembler;
        let vertices = mesh.vertices();
        let (assembler, ordering) = rayon::join(
            || StiffnessAssembler::new(mesh),
            || {
                let adjacency = adjacency.unwrap_or_else(|| {
                    super::element_adjacency(
                        vertices.len(),
                        (0..mesh.num_elements()).map(|e| mesh.element(e)),
                    )
                });
                Self::schur_ordering(vertices, &adjacency, nodes)
            },
        );
        let assembler = assembler?;
        let (k, plan) = rayon::join(
            || assembler.assemble(mesh, material),
            || SparsePseudoInverse::<D>::plan(assembler.pattern().as_ref(), vertices, &ordering),
        );
        // The pattern and scatter map are not needed by the factorization: freed before it.
        drop(assembler);
        Self::from_plan(plan?, k?, vertices, nodes, options)
    }

    /// C by [`ComplianceMethod::Substructured`] with the parts of `split`.
    fn substructured<M: FeMesh<D>>(
        mesh: &M,
        material: &MaterialOf<D, M>,
        split: &super::Bisection,
        nodes: &[usize],
        position: Vec<usize>,
        set_dofs: &[usize],
        options: &ComplianceOptions,
    ) -> Result<Self, SolveError> {
        let vertices = mesh.vertices();
        let pins = rigid_pins(vertices);
        let modes = RigidModes::new(vertices);
        // The set's free DOFs, as (index among the set DOFs, DOF), in C's order.
        let tail: Vec<(usize, usize)> = set_dofs
            .iter()
            .enumerate()
            .filter(|(_, d)| !pins.contains(d))
            .map(|(i, &d)| (i, d))
            .collect();
        let tail_dofs: Vec<usize> = tail.iter().map(|&(_, d)| d).collect();
        let parts = super::substructure::factorize(mesh, material, split, &tail_dofs, &pins, modes.basis())?;
        let rigid = RigidSet::from_set_rows(parts.w_set, parts.gram, set_dofs, &tail, modes.basis());
        let c = compliance_from_inverse(parts.inverse, &rigid, &tail, set_dofs.len());
        let deferred = Deferred {
            parts: parts.parts,
            vertices: vertices.to_vec(),
            factor_nnz: parts.factor_nnz,
        };
        Ok(Self {
            nodes: nodes.to_vec(),
            position,
            c,
            pinv: OnceLock::new(),
            deferred: Some(Arc::new(deferred)),
            modes,
            method: ComplianceMethod::Substructured,
            columns_budget: options.columns_budget_bytes,
            columns: OnceLock::new(),
        })
    }

    /// The elimination order [`ComplianceMethod::Schur`] factorises K in: a nested dissection of
    /// the node graph `adjacency` (one list per vertex, e.g. [`super::element_adjacency`] of the
    /// mesh's elements) with the free DOFs of `nodes` last. With
    /// [`SparsePseudoInverse::plan`] it gives the plan [`Self::from_plan`] takes; both need
    /// only the mesh, so they can run while K is assembled.
    pub fn schur_ordering(vertices: &[Point<f64, D>], adjacency: &[Vec<usize>], nodes: &[usize]) -> Ordering {
        // The pins SparsePseudoInverse uses (a function of the vertices alone).
        let pins = rigid_pins(vertices);
        let tail: Vec<usize> = nodes
            .iter()
            .flat_map(|&v| (0..D).map(move |c| D * v + c))
            .filter(|d| !pins.contains(d))
            .collect();
        Ordering::for_node_graph_then_last(vertices, adjacency, &tail)
    }

    /// As [`Self::new`] with [`ComplianceMethod::Schur`] from a plan made beforehand:
    /// [`SparsePseudoInverse::plan`] of K's pattern with [`Self::schur_ordering`] (the same
    /// factorization and result as [`Self::new`]). With `options.method` =
    /// [`ComplianceMethod::Solves`] the plan is not used: as [`Self::new`].
    ///
    /// # Errors
    /// Those of [`Self::new`]; [`SolveError::PatternMismatch`] for a plan of another pattern or
    /// pins; [`SolveError::Factorization`] for a plan whose ordering does not end with the set.
    pub fn from_plan(
        plan: super::ConstrainedPlan,
        k: SparseColMat<usize, f64>,
        vertices: &[Point<f64, D>],
        nodes: &[usize],
        options: &ComplianceOptions,
    ) -> Result<Self, SolveError> {
        if options.method == ComplianceMethod::Solves {
            return Self::new(k, vertices, nodes, options);
        }
        let (position, set_dofs) = Self::check(&k, vertices, nodes, options)?;
        let pinv = SparsePseudoInverse::from_plan(plan, k, vertices)?;
        let c = schur_compliance(&pinv, &set_dofs)?;
        Ok(Self::from_parts(
            nodes,
            position,
            c,
            pinv,
            ComplianceMethod::Schur,
            options,
            OnceLock::new(),
        ))
    }

    fn from_parts(
        nodes: &[usize],
        position: Vec<usize>,
        c: Mat<f64>,
        pinv: SparsePseudoInverse<D>,
        method: ComplianceMethod,
        options: &ComplianceOptions,
        columns: OnceLock<Option<Mat<f64>>>,
    ) -> Self {
        let modes = pinv.rigid_modes().clone();
        Self {
            nodes: nodes.to_vec(),
            position,
            c,
            pinv: OnceLock::from(pinv),
            deferred: None,
            modes,
            method,
            columns_budget: options.columns_budget_bytes,
            columns,
        }
    }

    /// Checks K's size, the node set and the dense budget: each node's position in the set
    /// (`usize::MAX` off it) and the set's DOFs.
    fn check(
        k: &SparseColMat<usize, f64>,
        vertices: &[Point<f64, D>],
        nodes: &[usize],
        options: &ComplianceOptions,
    ) -> Result<(Vec<usize>, Vec<usize>), SolveError> {
        let n = vertices.len();
        if k.nrows() != D * n || k.ncols() != D * n {
            return Err(SolveError::DimensionMismatch {
                expected: D * n,
                got: if k.nrows() != D * n { k.nrows() } else { k.ncols() },
            });
        }
        Self::check_set(D * n, nodes, options)
    }

    /// Checks the node set of a system of `dofs` DOFs and the dense budget (see [`Self::check`]).
    fn check_set(
        dofs: usize,
        nodes: &[usize],
        options: &ComplianceOptions,
    ) -> Result<(Vec<usize>, Vec<usize>), SolveError> {
        let n = dofs / D;
        let mut position = vec![usize::MAX; n];
        for (i, &v) in nodes.iter().enumerate() {
            if v >= n {
                return Err(SolveError::InvalidNode { node: v, nodes: n });
            }
            if position[v] != usize::MAX {
                return Err(SolveError::DuplicateNode { node: v });
            }
            position[v] = i;
        }
        let ns = D * nodes.len();
        let bytes = Self::dense_bytes(options.method, ns, dofs);
        if bytes > options.budget_bytes {
            return Err(SolveError::ComplianceTooLarge {
                dofs: ns,
                bytes,
                budget: options.budget_bytes,
            });
        }
        let set_dofs: Vec<usize> = nodes
            .iter()
            .flat_map(|&v| (0..D).map(move |c| D * v + c))
            .collect();
        Ok((position, set_dofs))
    }

    /// Dense working memory (bytes) that computing the compliance of `set_dofs` DOFs of a
    /// system of `dofs` DOFs takes with `method`, what [`ComplianceOptions::budget_bytes`] is
    /// checked against: for [`ComplianceMethod::Schur`] 4.5 (D|S|)² doubles (C, the trailing
    /// block L₂₂, its inverse and faer's scratch for it, and the dense half-block the sparse
    /// factor stores), the same for [`ComplianceMethod::Substructured`] (whose peak, the two
    /// parts' dense trailing blocks held at once, counts to about 3.8 (D|S|)² for a separator
    /// of 0.4× the set's DOFs, as on the 98k-vertex lobed solid); for [`ComplianceMethod::Solves`] C
    /// and two blocks of 64 right-hand sides.
    pub fn dense_bytes(method: ComplianceMethod, set_dofs: usize, dofs: usize) -> usize {
        let e = set_dofs.saturating_mul(set_dofs);
        let doubles = match method {
            ComplianceMethod::Schur | ComplianceMethod::Substructured => {
                e.saturating_mul(4).saturating_add(e / 2)
            }
            ComplianceMethod::Solves => e.saturating_add(dofs.saturating_mul(2 * BLOCK)),
        };
        doubles.saturating_mul(8)
    }

    /// The node set, in the order of C's rows.
    pub fn nodes(&self) -> &[usize] {
        &self.nodes
    }

    /// Position of `node` in the set.
    pub fn position(&self, node: usize) -> Option<usize> {
        self.position.get(node).copied().filter(|&p| p != usize::MAX)
    }

    /// C = (K⁺)_SS, D|S| × D|S|, symmetric, rigid part removed.
    pub fn matrix(&self) -> MatRef<'_, f64> {
        self.c.as_ref()
    }

    /// The block C, consuming the rest.
    pub fn into_matrix(self) -> Mat<f64> {
        self.c
    }

    /// The block C and the factorization, for callers that go on solving with it (the
    /// pick-up's contact model adds candidate nodes and computes fields with it); the global
    /// factorization is made now if C came from substructures.
    ///
    /// # Errors
    /// Those of [`Self::pseudo_inverse`].
    pub fn into_parts(self) -> Result<(Mat<f64>, SparsePseudoInverse<D>), SolveError> {
        self.pseudo_inverse()?;
        let Self { c, mut pinv, .. } = self;
        match pinv.take() {
            Some(p) => Ok((c, p)),
            None => Err(SolveError::Factorization(FactorizationFault::MissingGlobalFactor)),
        }
    }

    /// The entry of K⁺ between DOF `ca` of node `a` and DOF `cb` of node `b`, both in the set
    /// (`None` otherwise, or for a component ≥ D).
    pub fn entry(&self, a: usize, ca: usize, b: usize, cb: usize) -> Option<f64> {
        let (ia, ib) = (self.position(a)?, self.position(b)?);
        (ca < D && cb < D).then(|| self.c[(D * ia + ca, D * ib + cb)])
    }

    /// How C was computed.
    pub fn method(&self) -> ComplianceMethod {
        self.method
    }

    /// The rigid modes removed from every result.
    pub fn rigid_modes(&self) -> &RigidModes<D> {
        &self.modes
    }

    /// The global factorization (K with its rigid modes pinned, the set's DOFs last), for
    /// further K⁺ solves. After [`ComplianceMethod::Substructured`] it is made on the first
    /// call (K summed from the parts' matrices, then as [`ComplianceMethod::Schur`] factorises
    /// it); later calls return it.
    ///
    /// # Errors
    /// The factorization's, on the call that makes it.
    pub fn pseudo_inverse(&self) -> Result<&SparsePseudoInverse<D>, SolveError> {
        if let Some(p) = self.pinv.get() {
            return Ok(p);
        }
        let Some(deferred) = self.deferred.as_ref() else {
            return Err(SolveError::Factorization(FactorizationFault::MissingGlobalFactor));
        };
        let vertices = &deferred.vertices;
        let k = super::substructure::assemble_parts(D * vertices.len(), &deferred.parts)?;
        let ordering = Self::schur_ordering(vertices, &super::node_adjacency(k.symbolic(), D), &self.nodes);
        let pinv = SparsePseudoInverse::with_ordering(k, vertices, &ordering)?;
        Ok(self.pinv.get_or_init(|| pinv))
    }

    /// Whether the global factorization exists yet (always, except after
    /// [`ComplianceMethod::Substructured`] before the first [`Self::pseudo_inverse`]).
    pub fn has_pseudo_inverse(&self) -> bool {
        self.pinv.get().is_some()
    }

    /// Entries of the sparse Cholesky factor; after [`ComplianceMethod::Substructured`] (until
    /// the global factorization is made) those of the parts' factors and the dense Σ' block.
    pub fn factor_nnz(&self) -> usize {
        match (self.pinv.get(), self.deferred.as_ref()) {
            (Some(p), _) => p.constrained().factor_nnz(),
            (None, Some(d)) => d.factor_nnz,
            (None, None) => 0,
        }
    }

    /// Whether the K⁺ columns of the set over all DOFs fit their budget
    /// ([`ComplianceOptions::columns_budget_bytes`]).
    pub fn columns_fit(&self) -> bool {
        columns_fit(D * self.position.len(), self.c.ncols(), self.columns_budget)
    }

    /// Whether the columns have been computed already.
    pub fn columns_stored(&self) -> bool {
        self.columns.get().is_some_and(|c| c.is_some())
    }

    /// The K⁺ columns of the set's DOFs over all DOFs (D n × D|S|, rigid part removed; rows of
    /// set nodes equal C's), computed on first use when they fit their budget: one backward
    /// substitution with the factor for [`ComplianceMethod::Schur`], kept from the solves for
    /// [`ComplianceMethod::Solves`]. `None` when they do not fit.
    pub fn columns(&self) -> Option<MatRef<'_, f64>> {
        self.columns
            .get_or_init(|| {
                self.columns_fit()
                    .then(|| match self.method {
                        // (A failed solve leaves the columns unstored: the field then takes one
                        // solve, which reports the error.)
                        ComplianceMethod::Schur | ComplianceMethod::Substructured => {
                            self.schur_columns().ok()
                        }
                        ComplianceMethod::Solves => self
                            .pseudo_inverse()
                            .ok()
                            .and_then(|p| solves_compliance(p, &self.nodes, true).ok())
                            .and_then(|(_, full)| full),
                    })
                    .flatten()
            })
            .as_ref()
            .map(|m| m.as_ref())
    }

    /// The displacement field Δ = K⁺F (D n entries, rigid part removed) of nodal forces on the
    /// set (`forces`: D|S| entries in C's order, self-equilibrated): O(n |S|) from the stored
    /// columns when they fit, else one sparse solve.
    pub fn field(&self, forces: &[f64]) -> Result<Vec<f64>, SolveError> {
        let ns = self.c.ncols();
        if forces.len() != ns {
            return Err(SolveError::DimensionMismatch {
                expected: ns,
                got: forces.len(),
            });
        }
        if !norm(forces).is_finite() {
            return Err(SolveError::NonFinite { what: "forces" });
        }
        let nd = D * self.position.len();
        let mut load = vec![0.0; nd];
        for (i, &v) in self.nodes.iter().enumerate() {
            load[D * v..D * v + D].copy_from_slice(&forces[D * i..D * i + D]);
        }
        let pinv = self.pseudo_inverse()?;
        match self.columns() {
            Some(cols) => {
                pinv.check_equilibrium(&load)?;
                let mut u = vec![0.0; nd];
                for (j, &f) in forces.iter().enumerate().filter(|(_, f)| **f != 0.0) {
                    let column = cols.col(j);
                    for (i, x) in u.iter_mut().enumerate() {
                        *x += f * column[i];
                    }
                }
                Ok(u)
            }
            None => pinv.apply(&load),
        }
    }

    /// The columns by one backward substitution: the pinned columns G E_S are
    /// Pᵀ L⁻ᵀ [0; L₂₂⁻¹] on the free DOFs (zero on pinned ones), then
    /// K⁺ E_S = G E_S − W N_Sᵀ − N (W_Sᵀ − M N_Sᵀ).
    fn schur_columns(&self) -> Result<Mat<f64>, SolveError> {
        let pinv = self.pseudo_inverse()?;
        let solver = pinv.constrained();
        let (nd, ns) = (solver.num_dofs(), self.c.ncols());
        let set_dofs = self.set_dofs();
        let tail = tail_of(pinv, &set_dofs);
        let (m, t) = (solver.free_dofs().len(), tail.len());
        let par = faer::get_global_parallelism();
        let mut y = Mat::<f64>::zeros(t, t);
        faer::linalg::triangular_inverse::invert_lower_triangular(
            y.as_mut(),
            solver.trailing_factor(t)?.as_ref(),
            par,
        );
        let order = solver.elimination_order();
        let free = solver.free_dofs();
        let mut cols = Mat::<f64>::zeros(nd, ns);
        let mut p0 = 0;
        while p0 < t {
            let width = BLOCK.min(t - p0);
            let mut rhs = Mat::<f64>::zeros(m, width);
            for jc in 0..width {
                let p = p0 + jc;
                for r in p..t {
                    rhs[(m - t + r, jc)] = y[(r, p)];
                }
            }
            solver.solve_lt_in_place(rhs.as_mut())?;
            for jc in 0..width {
                let j = tail[p0 + jc].0;
                for (q, &f) in order.iter().enumerate() {
                    cols[(free[f], j)] = rhs[(q, jc)];
                }
            }
            p0 += width;
        }
        let rigid = RigidPart::new(pinv, &set_dofs)?;
        // − W N_Sᵀ
        matmul(
            cols.as_mut(),
            Accum::Add,
            rigid.w.as_ref(),
            rigid.n_s.transpose(),
            -1.0,
            par,
        );
        // − N (W_Sᵀ − M N_Sᵀ)
        let mut b = rigid.w_s.transpose().to_owned();
        matmul(
            b.as_mut(),
            Accum::Add,
            rigid.m.as_ref(),
            rigid.n_s.transpose(),
            -1.0,
            par,
        );
        matmul(cols.as_mut(), Accum::Add, rigid.n.as_ref(), b.as_ref(), -1.0, par);
        Ok(cols)
    }

    fn set_dofs(&self) -> Vec<usize> {
        self.nodes
            .iter()
            .flat_map(|&v| (0..D).map(move |c| D * v + c))
            .collect()
    }
}

/// The compliance K⁺ (rigid part removed) between all DOFs of `nodes` of the mesh with
/// `vertices` and stiffness `k`, by [`ComplianceMethod::Schur`] with the default budget
/// (row D·i + c is DOF c of `nodes[i]`). See [`NodeCompliance`] to keep the factorization for
/// whole fields, choose the method or the budget.
pub fn compliance_block<const D: usize>(
    k: SparseColMat<usize, f64>,
    vertices: &[Point<f64, D>],
    nodes: &[usize],
) -> Result<Mat<f64>, SolveError> {
    Ok(NodeCompliance::new(k, vertices, nodes, &ComplianceOptions::default())?.into_matrix())
}

fn columns_fit(dofs: usize, set_dofs: usize, budget: usize) -> bool {
    dofs.saturating_mul(set_dofs).saturating_mul(8) <= budget
}

/// The set DOFs that are free, as (index among the set DOFs, free index), in the set's order:
/// by construction of the ordering they are the last eliminated, in this order.
fn tail_of<const D: usize>(pinv: &SparsePseudoInverse<D>, set_dofs: &[usize]) -> Vec<(usize, usize)> {
    let solver = pinv.constrained();
    set_dofs
        .iter()
        .enumerate()
        .filter_map(|(i, &d)| solver.free_index(d).map(|f| (i, f)))
        .collect()
}

/// The rigid-mode quantities of step 3: W = G N (D n × r, r = D(D+1)/2 pinned solves), N,
/// their rows on the set W_S and N_S, and M = Nᵀ W.
struct RigidPart {
    w: Mat<f64>,
    n: Mat<f64>,
    w_s: Mat<f64>,
    n_s: Mat<f64>,
    m: Mat<f64>,
}

impl RigidPart {
    fn new<const D: usize>(pinv: &SparsePseudoInverse<D>, set_dofs: &[usize]) -> Result<Self, SolveError> {
        let solver = pinv.constrained();
        let basis = pinv.rigid_modes().basis();
        let (nd, r) = (solver.num_dofs(), basis.len());
        let free = solver.free_dofs();
        let mut x = Mat::<f64>::zeros(free.len(), r);
        for (col, b) in basis.iter().enumerate() {
            for (fi, &d) in free.iter().enumerate() {
                x[(fi, col)] = b[d];
            }
        }
        solver.solve_free_in_place(x.as_mut())?;
        let mut w = Mat::<f64>::zeros(nd, r);
        let mut n = Mat::<f64>::zeros(nd, r);
        for (col, b) in basis.iter().enumerate() {
            for (fi, &d) in free.iter().enumerate() {
                w[(d, col)] = x[(fi, col)];
            }
            for (d, &v) in b.iter().enumerate() {
                n[(d, col)] = v;
            }
        }
        let m = n.transpose() * &w;
        let ns = set_dofs.len();
        let w_s = Mat::from_fn(ns, r, |i, j| w[(set_dofs[i], j)]);
        let n_s = Mat::from_fn(ns, r, |i, j| n[(set_dofs[i], j)]);
        Ok(Self { w, n, w_s, n_s, m })
    }
}

/// The rigid-mode quantities C needs (those of [`RigidPart`] on the set: W_S, N_S, M) from the
/// forward halves of the r pinned solves only: with Y = L⁻¹ N_f (rows in elimination order),
/// M = Nᵀ G N = Yᵀ Y and, the set's free DOFs being eliminated last, W_S = L₂₂⁻ᵀ Y₂ on them
/// (zero on the set's pinned DOFs).
struct RigidSet {
    w_s: Mat<f64>,
    n_s: Mat<f64>,
    m: Mat<f64>,
}

impl RigidSet {
    fn new<const D: usize>(
        pinv: &SparsePseudoInverse<D>,
        set_dofs: &[usize],
        tail: &[(usize, usize)],
        l22: MatRef<'_, f64>,
    ) -> Result<Self, SolveError> {
        let solver = pinv.constrained();
        let basis = pinv.rigid_modes().basis();
        let free = solver.free_dofs();
        let (m, r, t) = (free.len(), basis.len(), tail.len());
        let order = solver.elimination_order();
        let mut y = Mat::<f64>::zeros(m, r);
        for (col, b) in basis.iter().enumerate() {
            for (q, &f) in order.iter().enumerate() {
                y[(q, col)] = b[free[f]];
            }
        }
        solver.solve_l_in_place(y.as_mut())?;
        let gram = y.transpose() * &y;
        let y_set = y.subrows(m - t, t).to_owned();
        Ok(Self::from_forward(y_set, gram, l22, set_dofs, tail, basis))
    }

    /// From Y's rows on the set's free DOFs (`tail` order) and Yᵀ Y.
    fn from_forward(
        y_set: Mat<f64>,
        gram: Mat<f64>,
        l22: MatRef<'_, f64>,
        set_dofs: &[usize],
        tail: &[(usize, usize)],
        basis: &[Vec<f64>],
    ) -> Self {
        let mut x = y_set;
        faer::linalg::triangular_solve::solve_upper_triangular_in_place(
            l22.transpose(),
            x.as_mut(),
            Par::Seq,
        );
        Self::from_set_rows(x, gram, set_dofs, tail, basis)
    }

    /// From W = G N on the set's free DOFs (`tail` order) and M = Nᵀ G N.
    fn from_set_rows(
        x: Mat<f64>,
        gram: Mat<f64>,
        set_dofs: &[usize],
        tail: &[(usize, usize)],
        basis: &[Vec<f64>],
    ) -> Self {
        let r = basis.len();
        let ns = set_dofs.len();
        let mut w_s = Mat::<f64>::zeros(ns, r);
        for (p, &(i, _)) in tail.iter().enumerate() {
            for col in 0..r {
                w_s[(i, col)] = x[(p, col)];
            }
        }
        let n_s = Mat::from_fn(ns, r, |i, j| basis[j][set_dofs[i]]);
        Self { w_s, n_s, m: gram }
    }
}

/// Set sizes (free DOFs) from which the inverse of the trailing block uses faer's parallel
/// kernels beside the rigid part's solves ([`ComplianceMethod::Schur`]); below, one thread
/// inverts while the other does the solves.
const PARALLEL_INVERSE_MIN_DOFS: usize = 1024;

/// C by the Schur complement (steps 2 and 3 of the module docs).
fn schur_compliance<const D: usize>(
    pinv: &SparsePseudoInverse<D>,
    set_dofs: &[usize],
) -> Result<Mat<f64>, SolveError> {
    let solver = pinv.constrained();
    let m = solver.free_dofs().len();
    let tail = tail_of(pinv, set_dofs);
    let t = tail.len();
    let order = solver.elimination_order();
    if tail.iter().enumerate().any(|(p, &(_, f))| order[m - t + p] != f) {
        return Err(SolveError::Factorization(FactorizationFault::SetNotLast));
    }
    let l22 = solver.trailing_factor(t)?;
    // G_SS on the free set DOFs (the inverse of the trailing block) beside the rigid part's
    // solves, sequential for a small set: faer's parallel dense kernels cost more than they
    // save there.
    let inverse_par = if t < PARALLEL_INVERSE_MIN_DOFS {
        Par::Seq
    } else {
        faer::get_global_parallelism()
    };
    compliance_from_trailing(l22.as_ref(), &tail, set_dofs.len(), inverse_par, || {
        RigidSet::new(pinv, set_dofs, &tail, l22.as_ref())
    })
}

/// C (`ns` × `ns`) from the trailing factor L₂₂ of the set's free DOFs (`tail`: their index
/// among the set's DOFs, in L₂₂'s order) and the rigid part `rigid` computes, the inverse of
/// L₂₂ L₂₂ᵀ with `inverse_par` beside it.
fn compliance_from_trailing(
    l22: MatRef<'_, f64>,
    tail: &[(usize, usize)],
    ns: usize,
    inverse_par: Par,
    rigid: impl FnOnce() -> Result<RigidSet, SolveError> + Send,
) -> Result<Mat<f64>, SolveError> {
    let (sinv, rigid) = rayon::join(|| trailing_inverse(l22, inverse_par), rigid);
    Ok(compliance_from_inverse(sinv?, &rigid?, tail, ns))
}

/// C (`ns` × `ns`) from G_SS on the set's free DOFs (`sinv`, lower triangle, in the order of
/// `tail`) and the rigid part.
fn compliance_from_inverse(sinv: Mat<f64>, rigid: &RigidSet, tail: &[(usize, usize)], ns: usize) -> Mat<f64> {
    let par = faer::get_global_parallelism();
    let mut c = Mat::<f64>::zeros(ns, ns);
    for (q, &(j, _)) in tail.iter().enumerate() {
        for (p, &(i, _)) in tail.iter().enumerate().skip(q) {
            let v = sinv[(p, q)];
            c[(i, j)] = v;
            c[(j, i)] = v;
        }
    }
    drop(sinv);
    // C = G_SS − A N_Sᵀ − N_S Aᵀ with A = W_S − ½ N_S M (= G_SS − W_S N_Sᵀ − N_S W_Sᵀ + N_S M N_Sᵀ).
    let mut a = rigid.w_s.clone();
    matmul(
        a.as_mut(),
        Accum::Add,
        rigid.n_s.as_ref(),
        rigid.m.as_ref(),
        -0.5,
        par,
    );
    matmul(
        c.as_mut(),
        Accum::Add,
        a.as_ref(),
        rigid.n_s.transpose(),
        -1.0,
        par,
    );
    matmul(
        c.as_mut(),
        Accum::Add,
        rigid.n_s.as_ref(),
        a.transpose(),
        -1.0,
        par,
    );
    c
}

/// C (and the columns over all DOFs when `keep_columns`) by one solve per set DOF: K⁺e for
/// e the unit load with its rigid part removed, 64 right-hand sides at a time (the path the
/// squeeze engine used before [`ComplianceMethod::Schur`]).
fn solves_compliance<const D: usize>(
    pinv: &SparsePseudoInverse<D>,
    nodes: &[usize],
    keep_columns: bool,
) -> Result<(Mat<f64>, Option<Mat<f64>>), SolveError> {
    let nd = pinv.constrained().num_dofs();
    let nb = D * nodes.len();
    let mut c = Mat::<f64>::zeros(nb, nb);
    let mut full = keep_columns.then(|| Mat::<f64>::zeros(nd, nb));
    let basis = pinv.rigid_modes().basis();
    let mut start = 0;
    while start < nb {
        let cols = BLOCK.min(nb - start);
        let mut rhs = Mat::<f64>::zeros(nd, cols);
        for jc in 0..cols {
            let col = start + jc;
            let dof = D * nodes[col / D] + col % D;
            // e_dof with its rigid part removed: K⁺e = K⁺(e − NNᵀe).
            rhs[(dof, jc)] = 1.0;
            for b in basis.iter() {
                let w = b[dof];
                for i in 0..nd {
                    rhs[(i, jc)] -= w * b[i];
                }
            }
        }
        pinv.apply_unchecked_in_place(rhs.as_mut())?;
        gather::<D>(&rhs, nodes, start, &mut c, full.as_mut().map(|f| f.as_mut()));
        start += cols;
    }
    Ok((c, full))
}

/// Copies solved columns `start..` into C (rows of the set's nodes) and, if given, the full
/// columns.
fn gather<const D: usize>(
    rhs: &Mat<f64>,
    nodes: &[usize],
    start: usize,
    c: &mut Mat<f64>,
    mut full: Option<MatMut<'_, f64>>,
) {
    for jc in 0..rhs.ncols() {
        let col = start + jc;
        for (row, &v) in nodes.iter().enumerate() {
            for d in 0..D {
                c[(D * row + d, col)] = rhs[(D * v + d, jc)];
            }
        }
        if let Some(full) = full.as_mut() {
            for i in 0..rhs.nrows() {
                full[(i, col)] = rhs[(i, jc)];
            }
        }
    }
}
