//! The squeeze solve (Theorem 3) behind one interface, with two engines.
//!
//! Both write the deformation as Δ = f K⁺a + N y: a force of magnitude f along the contact
//! segment (a = (+r at the still node, −r at the moving node), r the unit vector from the still
//! to the moving contact, Props. 1–2), plus a rigid motion N y. The four unknowns (f, y) follow
//! from δ_still = 0 and δ_moving = d: the 4 × 4 system (4.21).
//!
//! - [`EngineKind::Spectral`]: the thesis's method. K = UΛUᵀ once (dense, O(n³)); each
//!   placement needs P = Λ⁺Uᵀa (O(n)) and rows of U.
//! - [`EngineKind::Compliance`]: no dense decomposition. One sparse Cholesky of K (rigid modes
//!   pinned, boundary DOFs ordered last) gives the compliance K⁺ between all boundary DOFs from
//!   the Schur complement in its trailing block ([`NodeCompliance`], rigid part removed); each
//!   placement is then O(1), and a full deformed shape O(n) from stored columns (one backward
//!   substitution, on first use) or one solve when they do not fit ([`FieldPath`]). The
//!   previous path (2m solves) is [`ComplianceMethod::Solves`] in [`EngineOptions`].

use std::sync::Arc;

use faer::{Mat, MatRef};
use nalgebra::{Matrix4, Point2, Vector2, Vector4};

use super::GraspError;
use crate::fem::{Material, StiffnessAssembler};
use crate::mesh::TriMesh2d;
use crate::solve::{
    ComplianceMethod, ComplianceOptions, NodeCompliance, RigidModes2d, SpectralDecomposition,
};

/// Which engine solves squeezes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EngineKind {
    /// Dense spectral decomposition (the thesis's reference method, §4.5.1).
    Spectral,
    /// Sparse factorization plus boundary compliance (the default).
    #[default]
    Compliance,
    /// Boundary elements (§3.3): the boundary flexibility from one dense factorization of the
    /// BEM system, interior displacements by Somigliana's identity.
    Bem,
}

impl std::str::FromStr for EngineKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "spectral" => Ok(Self::Spectral),
            "compliance" => Ok(Self::Compliance),
            "bem" => Ok(Self::Bem),
            other => Err(format!("unknown engine {other:?} (spectral, compliance or bem)")),
        }
    }
}

/// The solution of one squeeze: finger placement, finger displacement, contact force and the
/// rigid part of the deformation.
#[derive(Debug, Clone, PartialEq)]
pub struct Squeeze {
    /// Node held by the still finger (δ = 0 there).
    pub still: usize,
    /// Node held by the moving finger (δ = d there).
    pub moving: usize,
    /// Displacement of the moving finger.
    pub d: Vector2<f64>,
    /// Force magnitude f (positive when the fingers press on the object).
    pub f: f64,
    /// Unit vector from the still to the moving contact.
    pub r: Vector2<f64>,
    /// Coefficients of the rigid motion in the engine's null-space basis.
    null: [f64; 3],
    /// Spectral engine only: P = Λ⁺Uᵀa (4.19), length 2n.
    p: Option<Vec<f64>>,
}

impl Squeeze {
    /// The force the moving finger applies to the object (toward the still finger).
    pub fn force_moving(&self) -> Vector2<f64> {
        -self.f * self.r
    }

    /// The force the still finger applies to the object (Prop. 1: opposite to the other).
    pub fn force_still(&self) -> Vector2<f64> {
        self.f * self.r
    }

    /// The same squeeze at `t` times the displacement: everything scales linearly (Cor. 1),
    /// so animating the depth needs no new solve.
    pub fn scaled(&self, t: f64) -> Squeeze {
        Squeeze {
            d: self.d * t,
            f: self.f * t,
            null: self.null.map(|y| y * t),
            ..self.clone()
        }
    }
}

/// A general finger displacement reduced to its equivalent pure squeeze (Prop. 3).
#[derive(Debug, Clone, PartialEq)]
pub struct GeneralSqueeze {
    /// The pure squeeze of the same depth.
    pub pure: Squeeze,
    /// Squeeze depth ‖p_m − p_s‖ − ‖p_m + d − p_s‖ (m).
    pub depth: f64,
    /// Relative depth ρ = depth / ‖p_m − p_s‖.
    pub rho: f64,
    /// Rotation (rad, counter-clockwise) about the still contact that takes the pure squeeze's
    /// deformed shape to the shape reached by the general displacement.
    pub rotation: f64,
}

enum Core {
    Spectral {
        /// Uᵀ (rows of U are its columns, contiguous).
        ut: Mat<f64>,
        /// 1/λ for the positive eigenvalues, 0 for the three rigid ones.
        inv: Vec<f64>,
    },
    Compliance(Box<ComplianceCore>),
    Bem(Box<BemCore>),
}

struct BemCore {
    modes: RigidModes2d,
    bindex: Vec<usize>,
    /// Boundary flexibility (2m × 2m), as the compliance engine's `c`.
    c: Mat<f64>,
    /// Displacements of every node (2n × 2m) for the same unit loads (Somigliana inside):
    /// computed on first use (maps need the boundary only), when affordable.
    full: std::sync::OnceLock<Option<Mat<f64>>>,
    vertices: Vec<Point2<f64>>,
    model: crate::bem::BemModel,
}

impl BemCore {
    fn fits(&self) -> bool {
        2 * self.vertices.len() * self.c.ncols() <= FULL_COLUMNS_BUDGET
    }

    fn full(&self) -> Option<&Mat<f64>> {
        self.full
            .get_or_init(|| {
                self.fits()
                    .then(|| SqueezeSolver::bem_full(&self.model, &self.bindex, &self.vertices, &self.c))
            })
            .as_ref()
    }
}

struct ComplianceCore {
    modes: RigidModes2d,
    /// Node → position among the boundary nodes (`usize::MAX` inside).
    bindex: Vec<usize>,
    /// K⁺ between boundary DOFs (2m × 2m), its factorization and, on first use when they fit,
    /// the K⁺ columns of the boundary DOFs over all DOFs (2n × 2m).
    block: NodeCompliance<2>,
}

/// Largest number of entries (2n · 2m) for which the `bem` engine keeps its interior influence
/// (≈ 200 MB, as [`crate::solve::DEFAULT_COLUMNS_BUDGET`] for the compliance columns).
const FULL_COLUMNS_BUDGET: usize = 25_000_000;

/// Options of [`SqueezeSolver::with_options`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct EngineOptions {
    /// How the `compliance` engine computes the boundary compliance, its memory budget and the
    /// budget of stored field columns (default: [`ComplianceOptions::default`]: the Schur
    /// complement, 1 GiB, 200 MB).
    pub compliance: ComplianceOptions,
}

/// How [`SqueezeSolver::displacement`] computes a whole displacement field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FieldPath {
    /// O(n) per field from stored K⁺ columns of the boundary DOFs over all nodes (2n × 2m),
    /// built once, on first use or by [`SqueezeSolver::prepare_interior`]; `ready` once built.
    Columns { ready: bool },
    /// One sparse solve per field with the engine's factorization (the columns would exceed
    /// their budget).
    Solve,
    /// The `bem` engine without its influence matrix: Somigliana's identity at every interior
    /// node per field (O(n m)).
    Somigliana,
    /// The spectral engine: Δ = U (f P + y), O(n²) per field ((4.17), (4.19)).
    Spectral,
}

impl std::fmt::Display for FieldPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Columns { ready: true } => f.write_str("O(n) from stored compliance columns"),
            Self::Columns { ready: false } => {
                f.write_str("O(n) from compliance columns (built on first use)")
            }
            Self::Solve => f.write_str("one sparse solve per field (columns over budget)"),
            Self::Somigliana => f.write_str("Somigliana's identity per field (influence over budget)"),
            Self::Spectral => f.write_str("O(n²) from the spectral decomposition"),
        }
    }
}

/// Squeeze solves on one mesh and material, with the expensive set-up done once.
pub struct SqueezeSolver {
    mesh: Arc<TriMesh2d>,
    kind: EngineKind,
    core: Core,
}

impl std::fmt::Debug for SqueezeSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SqueezeSolver")
            .field("kind", &self.kind)
            .field("vertices", &self.mesh.num_vertices())
            .finish()
    }
}

impl SqueezeSolver {
    /// Assembles K and runs the engine's preprocessing (dense decomposition, or sparse
    /// factorization plus boundary compliance), with default [`EngineOptions`].
    pub fn new(mesh: Arc<TriMesh2d>, material: &Material, kind: EngineKind) -> Result<Self, GraspError> {
        Self::with_options(mesh, material, kind, &EngineOptions::default())
    }

    /// As [`Self::new`] with chosen options (the compliance method and its memory budgets).
    pub fn with_options(
        mesh: Arc<TriMesh2d>,
        material: &Material,
        kind: EngineKind,
        options: &EngineOptions,
    ) -> Result<Self, GraspError> {
        Self::check_budget(&mesh, kind)?;
        let core = match kind {
            EngineKind::Compliance => Self::compliance_core(&mesh, material, &options.compliance)?,
            EngineKind::Spectral => {
                let k = StiffnessAssembler::new(&*mesh)?.assemble(&*mesh, material)?;
                let spec = SpectralDecomposition::new(&k)?;
                let ev = spec.eigenvalues();
                let max = ev.last().copied().unwrap_or(0.0);
                if ev.len() < 4 || ev[3] <= 1e-12 * max {
                    return Err(crate::solve::SolveError::NotPositiveDefinite { dof: 3 }.into());
                }
                let inv = ev
                    .iter()
                    .enumerate()
                    .map(|(i, &l)| if i < 3 { 0.0 } else { 1.0 / l })
                    .collect();
                Core::Spectral {
                    ut: spec.eigenvectors().transpose().to_owned(),
                    inv,
                }
            }
            EngineKind::Bem => {
                // (The material's checks and errors as for the FEM engines.)
                material.validate().map_err(crate::fem::FemError::from)?;
                let model = crate::bem::BemModel::new(&mesh, material)?;
                let c = model.flexibility()?;
                let mut bindex = vec![usize::MAX; mesh.num_vertices()];
                for (b, &v) in model.mesh_nodes.iter().enumerate() {
                    bindex[v] = b;
                }
                Core::Bem(Box::new(BemCore {
                    modes: RigidModes2d::new(mesh.vertices()),
                    bindex,
                    c,
                    full: std::sync::OnceLock::new(),
                    vertices: mesh.vertices().to_vec(),
                    model,
                }))
            }
        };
        Ok(Self { mesh, kind, core })
    }

    /// Refuses, before anything is assembled, an engine whose dense matrices would exceed the
    /// [memory budget](crate::budget): the spectral engine's dense K, eigenvectors U and Uᵀ
    /// (2n × 2n each, five at the peak with the decomposition's workspace). The compliance
    /// engine's 2m × 2m block is checked by [`NodeCompliance::new`] against
    /// [`ComplianceOptions::budget_bytes`], the `bem` engine's matrices by
    /// [`crate::bem::BemModel`].
    fn check_budget(mesh: &TriMesh2d, kind: EngineKind) -> Result<(), GraspError> {
        use crate::budget::{check_entries, dense_entries};
        let dofs = 2 * mesh.num_vertices();
        if kind == EngineKind::Spectral {
            check_entries(
                "the spectral engine's dense K, U and Uᵀ (2n × 2n)",
                dense_entries(dofs, dofs, 5),
            )?;
        }
        Ok(())
    }

    /// The boundary nodes, loop after loop: the compliance engine's node set.
    fn boundary_nodes(mesh: &TriMesh2d) -> Vec<usize> {
        mesh.loops()
            .iter()
            .flat_map(|l| l.nodes.iter().copied())
            .collect()
    }

    /// The compliance engine by [`NodeCompliance::for_mesh`] (the Schur complement, its set-up
    /// overlapped on two threads, or the substructured Schur complement).
    fn compliance_core(
        mesh: &TriMesh2d,
        material: &Material,
        options: &ComplianceOptions,
    ) -> Result<Core, GraspError> {
        let nodes = Self::boundary_nodes(mesh);
        let block = NodeCompliance::<2>::for_mesh(mesh, material, &nodes, options).map_err(|e| match e {
            crate::solve::SolveError::Fem(e) => GraspError::Fem(e),
            e => GraspError::Solve(e),
        })?;
        let mut bindex = vec![usize::MAX; mesh.num_vertices()];
        for (b, &v) in nodes.iter().enumerate() {
            bindex[v] = b;
        }
        Ok(Core::Compliance(Box::new(ComplianceCore {
            modes: block.rigid_modes().clone(),
            bindex,
            block,
        })))
    }

    /// The mesh.
    pub fn mesh(&self) -> &TriMesh2d {
        &self.mesh
    }

    /// The shared mesh handle.
    pub fn mesh_arc(&self) -> &Arc<TriMesh2d> {
        &self.mesh
    }

    /// Computes now what whole-field displacements need later (the `bem` engine's interior
    /// influence, otherwise built on first use); a no-op for the other engines.
    pub fn prepare_interior(&self) {
        match &self.core {
            Core::Bem(bc) => {
                let _ = bc.full();
            }
            Core::Compliance(cc) => {
                let _ = cc.block.columns();
            }
            Core::Spectral { .. } => {}
        }
    }

    /// How whole displacement fields ([`Self::displacement`]) are computed with this engine.
    pub fn field_path(&self) -> FieldPath {
        match &self.core {
            Core::Compliance(cc) if cc.block.columns_fit() => FieldPath::Columns {
                ready: cc.block.columns_stored(),
            },
            Core::Compliance(_) => FieldPath::Solve,
            Core::Bem(bc) => match bc.full.get() {
                Some(Some(_)) => FieldPath::Columns { ready: true },
                Some(None) => FieldPath::Somigliana,
                None if bc.fits() => FieldPath::Columns { ready: false },
                None => FieldPath::Somigliana,
            },
            Core::Spectral { .. } => FieldPath::Spectral,
        }
    }

    /// The `compliance` engine's boundary compliance with its factorization (`None` for the
    /// other engines).
    pub fn node_compliance(&self) -> Option<&NodeCompliance<2>> {
        match &self.core {
            Core::Compliance(cc) => Some(&cc.block),
            _ => None,
        }
    }

    /// How the `compliance` engine computed its boundary compliance.
    pub fn compliance_method(&self) -> Option<ComplianceMethod> {
        self.node_compliance().map(|b| b.method())
    }

    /// The boundary-element model of the `bem` engine.
    pub fn bem_model(&self) -> Option<&crate::bem::BemModel> {
        match &self.core {
            Core::Bem(bc) => Some(&bc.model),
            _ => None,
        }
    }

    /// The engine in use.
    pub fn kind(&self) -> EngineKind {
        self.kind
    }

    fn check_node(&self, v: usize) -> Result<(), GraspError> {
        if v >= self.mesh.num_vertices() || self.mesh.boundary_position(v).is_none() {
            return Err(GraspError::NotOnBoundary { node: v });
        }
        Ok(())
    }

    /// (K⁺a)_k for a = (+r at `still`, −r at `moving`), given P for the spectral engine.
    fn response(
        &self,
        still: usize,
        moving: usize,
        r: Vector2<f64>,
        p: Option<&[f64]>,
        k: usize,
    ) -> Vector2<f64> {
        match &self.core {
            Core::Compliance(cc) => {
                // The columns are built on first use only when an interior node asks.
                let full = if cc.bindex[k] == usize::MAX {
                    cc.block.columns()
                } else {
                    None
                };
                pair_response(&cc.bindex, cc.block.matrix(), full, still, moving, r, k)
            }
            Core::Bem(bc) => {
                // The interior influence is built on first use only when an interior node asks.
                let full = if bc.bindex[k] == usize::MAX {
                    bc.full().map(|f| f.as_ref())
                } else {
                    None
                };
                pair_response(&bc.bindex, bc.c.as_ref(), full, still, moving, r, k)
            }
            Core::Spectral { ut, inv } => {
                // A squeeze of another engine or mesh carries no (fitting) P: no response.
                let Some(p) = p.filter(|p| p.len() == inv.len()) else {
                    return Vector2::new(f64::NAN, f64::NAN);
                };
                let dot = |dof: usize| {
                    ut.col_as_slice(dof)
                        .iter()
                        .zip(p)
                        .map(|(a, b)| a * b)
                        .sum::<f64>()
                };
                Vector2::new(dot(2 * k), dot(2 * k + 1))
            }
        }
    }

    /// The entry of K⁺ between DOF `ca` of node `a` and DOF `cb` of node `b` (rigid part
    /// removed): O(1) for boundary nodes with the compliance engine (or any node when full
    /// columns are kept), O(n) with the spectral engine. `None` when not available.
    pub fn compliance(&self, a: usize, ca: usize, b: usize, cb: usize) -> Option<f64> {
        match &self.core {
            Core::Compliance(cc) => {
                let (ia, ib) = (*cc.bindex.get(a)?, *cc.bindex.get(b)?);
                if ib == usize::MAX {
                    return None;
                }
                if ia != usize::MAX {
                    Some(cc.block.matrix()[(2 * ia + ca, 2 * ib + cb)])
                } else {
                    cc.block.columns().map(|f| f[(2 * a + ca, 2 * ib + cb)])
                }
            }
            Core::Bem(bc) => {
                let (ia, ib) = (*bc.bindex.get(a)?, *bc.bindex.get(b)?);
                (ia != usize::MAX && ib != usize::MAX).then(|| bc.c[(2 * ia + ca, 2 * ib + cb)])
            }
            Core::Spectral { ut, inv } => {
                let (ua, ub) = (ut.col_as_slice(2 * a + ca), ut.col_as_slice(2 * b + cb));
                Some(ua.iter().zip(ub).zip(inv).map(|((x, y), l)| x * y * l).sum())
            }
        }
    }

    /// K⁺F for a self-equilibrated nodal load F (2n entries): one sparse solve with the
    /// compliance engine, O(n²) with the spectral one.
    pub fn apply_pseudo_inverse(&self, load: &[f64]) -> Result<Vec<f64>, GraspError> {
        match &self.core {
            Core::Compliance(cc) => Ok(cc.block.pseudo_inverse()?.apply(load)?),
            Core::Bem(bc) => Self::bem_field(bc, self.mesh.vertices(), load),
            Core::Spectral { ut, inv } => {
                let n = load.len();
                let q: Vec<f64> = (0..n)
                    .map(|k| {
                        let row: f64 = (0..n).map(|dof| ut[(k, dof)] * load[dof]).sum();
                        row * inv[k]
                    })
                    .collect();
                Ok((0..n)
                    .map(|dof| ut.col_as_slice(dof).iter().zip(&q).map(|(a, b)| a * b).sum())
                    .collect())
            }
        }
    }

    /// Rows (x and y) of the engine's orthonormal rigid-motion basis at node k (2 × 3).
    pub fn rigid_rows(&self, k: usize) -> [[f64; 3]; 2] {
        self.null_rows(k)
    }

    /// Rows of the null-space basis at node k (2 × 3).
    fn null_rows(&self, k: usize) -> [[f64; 3]; 2] {
        match &self.core {
            Core::Bem(bc) => basis_rows(&bc.modes, k),
            Core::Compliance(cc) => basis_rows(&cc.modes, k),
            Core::Spectral { ut, .. } => [
                [ut[(0, 2 * k)], ut[(1, 2 * k)], ut[(2, 2 * k)]],
                [ut[(0, 2 * k + 1)], ut[(1, 2 * k + 1)], ut[(2, 2 * k + 1)]],
            ],
        }
    }

    /// Solves the squeeze with the still finger on node `still` and the moving finger on node
    /// `moving` displaced by `d` (Theorem 3, (4.21)).
    pub fn squeeze(&self, still: usize, moving: usize, d: Vector2<f64>) -> Result<Squeeze, GraspError> {
        self.check_node(still)?;
        self.check_node(moving)?;
        if still == moving {
            return Err(GraspError::CoincidentFingers { node: still });
        }
        if !(d.x.is_finite() && d.y.is_finite()) {
            return Err(GraspError::NonFiniteDisplacement(d.x, d.y));
        }
        self.squeeze_checked(still, moving, d)
    }

    /// [`Self::squeeze`] for nodes and a displacement already checked (two distinct boundary
    /// nodes, finite d).
    pub(super) fn squeeze_checked(
        &self,
        still: usize,
        moving: usize,
        d: Vector2<f64>,
    ) -> Result<Squeeze, GraspError> {
        let v = self.mesh.vertices();
        let r = (v[moving] - v[still]).normalize();
        let p = match &self.core {
            Core::Spectral { ut, inv } => {
                // P = Λ⁺ Uᵀ a: a combination of the four rows of U at the finger DOFs.
                let a = [
                    (2 * still, r.x),
                    (2 * still + 1, r.y),
                    (2 * moving, -r.x),
                    (2 * moving + 1, -r.y),
                ];
                let mut p = vec![0.0; inv.len()];
                for (dof, w) in a {
                    for (pk, u) in p.iter_mut().zip(ut.col_as_slice(dof)) {
                        *pk += w * u;
                    }
                }
                for (pk, l) in p.iter_mut().zip(inv) {
                    *pk *= l;
                }
                Some(p)
            }
            Core::Compliance(_) | Core::Bem(_) => None,
        };
        let gi = self.response(still, moving, r, p.as_deref(), still);
        let gj = self.response(still, moving, r, p.as_deref(), moving);
        let ni = self.null_rows(still);
        let nj = self.null_rows(moving);
        let m = Matrix4::new(
            gi.x, ni[0][0], ni[0][1], ni[0][2], //
            gi.y, ni[1][0], ni[1][1], ni[1][2], //
            gj.x, nj[0][0], nj[0][1], nj[0][2], //
            gj.y, nj[1][0], nj[1][1], nj[1][2],
        );
        let sol = m
            .lu()
            .solve(&Vector4::new(0.0, 0.0, d.x, d.y))
            .filter(|s| s.iter().all(|x| x.is_finite()))
            .ok_or(GraspError::Singular { still, moving })?;
        Ok(Squeeze {
            still,
            moving,
            d,
            f: sol[0],
            r,
            null: [sol[1], sol[2], sol[3]],
            p,
        })
    }

    /// The pure squeeze of relative depth ρ: d = ρ (p_still − p_moving).
    pub fn pure_squeeze(&self, still: usize, moving: usize, rho: f64) -> Result<Squeeze, GraspError> {
        super::check_rho(rho)?;
        self.check_node(still)?;
        self.check_node(moving)?;
        let v = self.mesh.vertices();
        self.squeeze(still, moving, (v[still] - v[moving]) * rho)
    }

    /// Reduces a general displacement `d` of the moving finger to the equivalent pure squeeze
    /// and a rotation about the still contact (Prop. 3).
    pub fn general_squeeze(
        &self,
        still: usize,
        moving: usize,
        d: Vector2<f64>,
    ) -> Result<GeneralSqueeze, GraspError> {
        self.check_node(still)?;
        self.check_node(moving)?;
        if still == moving {
            return Err(GraspError::CoincidentFingers { node: still });
        }
        if !(d.x.is_finite() && d.y.is_finite()) {
            return Err(GraspError::NonFiniteDisplacement(d.x, d.y));
        }
        let v = self.mesh.vertices();
        let before = v[moving] - v[still];
        let after = before + d;
        let len = before.norm();
        let depth = len - after.norm();
        let rho = super::check_rho(depth / len)?;
        let rotation = before.perp(&after).atan2(before.dot(&after));
        Ok(GeneralSqueeze {
            pure: self.pure_squeeze(still, moving, rho)?,
            depth,
            rho,
            rotation,
        })
    }

    /// Whether `sq` is a finite squeeze this solver can evaluate: its nodes are two different
    /// boundary nodes of this mesh and, for the spectral engine, it carries this engine's P.
    pub(super) fn check_squeeze(&self, sq: &Squeeze) -> Result<(), GraspError> {
        if !(sq.f.is_finite() && sq.d.iter().chain(&sq.r).chain(&sq.null).all(|x| x.is_finite())) {
            return Err(GraspError::NonFiniteSqueeze {
                f: sq.f,
                d: [sq.d.x, sq.d.y],
            });
        }
        self.check_node(sq.still)?;
        self.check_node(sq.moving)?;
        if sq.still == sq.moving {
            return Err(GraspError::CoincidentFingers { node: sq.still });
        }
        if let Core::Spectral { inv, .. } = &self.core
            && sq.p.as_ref().is_none_or(|p| p.len() != inv.len())
        {
            return Err(GraspError::ForeignSqueeze);
        }
        Ok(())
    }

    /// Displacement δ_k of node k under a squeeze: O(1) for boundary nodes with the compliance
    /// engine (O(n) for interior ones without full columns … then use [`Self::displacement`]),
    /// O(n) with the spectral engine. NaN for a node or squeeze this solver cannot evaluate
    /// (see [`Self::try_displacement`]).
    pub fn displacement_at(&self, sq: &Squeeze, k: usize) -> Vector2<f64> {
        if k >= self.mesh.num_vertices() || self.check_squeeze(sq).is_err() {
            return Vector2::new(f64::NAN, f64::NAN);
        }
        self.displacement_at_checked(sq, k)
    }

    /// [`Self::displacement_at`] for a squeeze that passed [`Self::check_squeeze`] and a node
    /// of this mesh.
    pub(super) fn displacement_at_checked(&self, sq: &Squeeze, k: usize) -> Vector2<f64> {
        let g = self.response(sq.still, sq.moving, sq.r, sq.p.as_deref(), k);
        let nr = self.null_rows(k);
        let rigid = |row: usize| nr[row][0] * sq.null[0] + nr[row][1] * sq.null[1] + nr[row][2] * sq.null[2];
        let u = g * sq.f + Vector2::new(rigid(0), rigid(1));
        if u.x.is_nan() {
            // Interior node without stored columns.
            let full = self.displacement(sq);
            return Vector2::new(full[2 * k], full[2 * k + 1]);
        }
        u
    }

    /// The full deformation Δ (2n entries): O(n) with stored compliance columns, one sparse
    /// solve without them, O(n²) with the spectral engine. A squeeze this solver cannot
    /// evaluate (non-finite, e.g. `scaled(NaN)`, or from another solver) gives NaN everywhere;
    /// [`Self::try_displacement`] reports it as an error instead.
    pub fn displacement(&self, sq: &Squeeze) -> Vec<f64> {
        self.try_displacement(sq)
            .unwrap_or_else(|_| vec![f64::NAN; 2 * self.mesh.num_vertices()])
    }

    /// [`Self::displacement`], with an error for a squeeze this solver cannot evaluate (not
    /// finite, nodes not two different boundary nodes of this mesh, another engine's squeeze).
    pub fn try_displacement(&self, sq: &Squeeze) -> Result<Vec<f64>, GraspError> {
        self.check_squeeze(sq)?;
        let n = self.mesh.num_vertices();
        let mut u = match &self.core {
            Core::Compliance(cc) => match cc.block.columns() {
                // The rigid part in the same pass (nothing left for the loop below).
                Some(full) => return Ok(columns_field(full, &cc.bindex, sq, cc.modes.basis())),
                None => cc.block.pseudo_inverse()?.apply(&squeeze_load(sq, n))?,
            },
            Core::Bem(bc) => match bc.full() {
                Some(full) => return Ok(columns_field(full.as_ref(), &bc.bindex, sq, bc.modes.basis())),
                None => Self::bem_field(bc, self.mesh.vertices(), &squeeze_load(sq, n))?,
            },
            Core::Spectral { ut, .. } => {
                // Δ = U (f P + y), y in the three null coordinates.
                let p = sq.p.as_deref().ok_or(GraspError::ForeignSqueeze)?;
                let mut q: Vec<f64> = p.iter().map(|x| sq.f * x).collect();
                q[..3].copy_from_slice(&sq.null);
                return Ok((0..2 * n)
                    .map(|dof| ut.col_as_slice(dof).iter().zip(&q).map(|(a, b)| a * b).sum())
                    .collect());
            }
        };
        for k in 0..n {
            let nr = self.null_rows(k);
            for row in 0..2 {
                u[2 * k + row] += nr[row][0] * sq.null[0] + nr[row][1] * sq.null[1] + nr[row][2] * sq.null[2];
            }
        }
        Ok(u)
    }

    /// Every node's displacement for unit nodal forces at the boundary DOFs: the flexibility on
    /// the boundary, Somigliana's identity inside (u = a F − b C F, rows in parallel).
    fn bem_full(
        model: &crate::bem::BemModel,
        bindex: &[usize],
        vertices: &[Point2<f64>],
        c: &Mat<f64>,
    ) -> Mat<f64> {
        use rayon::prelude::*;
        let n = vertices.len();
        let m2 = c.ncols();
        let interior: Vec<usize> = (0..n).filter(|&k| bindex[k] == usize::MAX).collect();
        let rows: Vec<crate::bem::InteriorRows> = interior
            .par_iter()
            .map(|&k| model.interior_rows(vertices[k]))
            .collect();
        let ni = interior.len();
        let mut a = Mat::<f64>::zeros(2 * ni, m2);
        let mut b = Mat::<f64>::zeros(2 * ni, m2);
        for (i, (ra, rb)) in rows.iter().enumerate() {
            for j in 0..m2 {
                for row in 0..2 {
                    a[(2 * i + row, j)] = ra[j][row];
                    b[(2 * i + row, j)] = rb[j][row];
                }
            }
        }
        let inside = &a - &b * c;
        let mut full = Mat::<f64>::zeros(2 * n, m2);
        for (i, &k) in interior.iter().enumerate() {
            for j in 0..m2 {
                full[(2 * k, j)] = inside[(2 * i, j)];
                full[(2 * k + 1, j)] = inside[(2 * i + 1, j)];
            }
        }
        for (k, &bk) in bindex.iter().enumerate() {
            if bk != usize::MAX {
                for j in 0..m2 {
                    full[(2 * k, j)] = c[(2 * bk, j)];
                    full[(2 * k + 1, j)] = c[(2 * bk + 1, j)];
                }
            }
        }
        full
    }

    /// The displacement of every node under nodal loads on boundary nodes, by boundary
    /// elements: the boundary from the flexibility, the interior by Somigliana's identity with
    /// the loads as hat tractions (rigid part as in the flexibility).
    fn bem_field(bc: &BemCore, vertices: &[Point2<f64>], load: &[f64]) -> Result<Vec<f64>, GraspError> {
        let n = bc.bindex.len();
        let m = bc.model.num_nodes();
        let mut fb = vec![0.0; 2 * m];
        for k in 0..n {
            let (fx, fy) = (load[2 * k], load[2 * k + 1]);
            if fx != 0.0 || fy != 0.0 {
                let b = bc.bindex[k];
                if b == usize::MAX {
                    return Err(GraspError::NotOnBoundary { node: k });
                }
                fb[2 * b] += fx;
                fb[2 * b + 1] += fy;
            }
        }
        let ub: Vec<Vector2<f64>> = (0..m)
            .map(|i| {
                Vector2::from_fn(|row, _| (0..2 * m).map(|j| bc.c[(2 * i + row, j)] * fb[j]).sum::<f64>())
            })
            .collect();
        let sol = bc.model.nodal_force_solution(&fb, ub);
        // Interior nodes by Somigliana's identity, in parallel (O(m) quadrature each).
        use rayon::prelude::*;
        let rows: Vec<Vector2<f64>> = (0..n)
            .into_par_iter()
            .map(|k| match bc.bindex[k] {
                usize::MAX => bc.model.interior_displacement(&sol, vertices[k]),
                b => Ok(sol.u[b]),
            })
            .collect::<Result<_, _>>()?;
        Ok(rows.iter().flat_map(|d| [d.x, d.y]).collect())
    }

    /// Snaps a point to the nearest boundary node; errors if it is farther than 5 % of the
    /// mesh's bounding-box diagonal.
    pub fn snap(&self, p: Point2<f64>) -> Result<usize, GraspError> {
        snap_to_boundary(&self.mesh, p)
    }
}

/// Snaps a point to the nearest boundary node of `mesh`; errors if it is farther than 5 % of
/// the bounding-box diagonal, or not finite.
pub fn snap_to_boundary(mesh: &TriMesh2d, p: Point2<f64>) -> Result<usize, GraspError> {
    let (lo, hi) = mesh.bounding_box();
    let limit = 0.05 * (hi - lo).norm();
    let (nearest, distance) = mesh.nearest_boundary_vertex(&p);
    if !(p.x.is_finite() && p.y.is_finite()) || distance > limit {
        return Err(GraspError::FarFromBoundary {
            x: p.x,
            y: p.y,
            distance,
            nearest,
            limit,
        });
    }
    Ok(nearest)
}

/// Rows (x, y) of a rigid-motion basis at node k (2 × 3).
fn basis_rows(modes: &RigidModes2d, k: usize) -> [[f64; 3]; 2] {
    let b = modes.basis();
    [
        [b[0][2 * k], b[1][2 * k], b[2][2 * k]],
        [b[0][2 * k + 1], b[1][2 * k + 1], b[2][2 * k + 1]],
    ]
}

/// Response at node k to the unit squeeze load (+r at `still`, −r at `moving`) from stored
/// columns: the boundary block `c` for boundary nodes, the all-node columns `full` otherwise
/// (NaN when they are not kept).
fn pair_response(
    bindex: &[usize],
    c: MatRef<'_, f64>,
    full: Option<MatRef<'_, f64>>,
    still: usize,
    moving: usize,
    r: Vector2<f64>,
    k: usize,
) -> Vector2<f64> {
    let (bi, bj) = (bindex[still], bindex[moving]);
    let (mat, row0) = match (bindex[k], full) {
        (usize::MAX, Some(full)) => (full, 2 * k),
        (usize::MAX, None) => return Vector2::new(f64::NAN, f64::NAN),
        (bk, _) => (c, 2 * bk),
    };
    Vector2::from_fn(|row, _| {
        mat[(row0 + row, 2 * bi)] * r.x + mat[(row0 + row, 2 * bi + 1)] * r.y
            - mat[(row0 + row, 2 * bj)] * r.x
            - mat[(row0 + row, 2 * bj + 1)] * r.y
    })
}

/// The squeeze's deformation (rigid part aside) from all-node columns of unit loads.
fn columns_field(full: MatRef<'_, f64>, bindex: &[usize], sq: &Squeeze, basis: &[Vec<f64>]) -> Vec<f64> {
    let (bi, bj) = (bindex[sq.still], bindex[sq.moving]);
    // One pass over the four columns and the three rigid modes (the same sums, in the same
    // order, as one pass each).
    let [c0, c1, c2, c3] = [2 * bi, 2 * bi + 1, 2 * bj, 2 * bj + 1].map(|j| full.col(j).try_as_col_major());
    let [w0, w1, w2, w3] = [sq.r.x, sq.r.y, -sq.r.x, -sq.r.y].map(|w| sq.f * w);
    let [n0, n1, n2] = sq.null;
    let rows = full.nrows();
    match (c0, c1, c2, c3, basis) {
        (Some(c0), Some(c1), Some(c2), Some(c3), [b0, b1, b2])
            if [b0, b1, b2].iter().all(|b| b.len() == rows) =>
        {
            let (c0, c1, c2, c3) = (c0.as_slice(), c1.as_slice(), c2.as_slice(), c3.as_slice());
            (0..rows)
                .map(|i| {
                    (w0 * c0[i] + w1 * c1[i] + w2 * c2[i] + w3 * c3[i])
                        + (n0 * b0[i] + n1 * b1[i] + n2 * b2[i])
                })
                .collect()
        }
        _ => {
            let [c0, c1, c2, c3] = [2 * bi, 2 * bi + 1, 2 * bj, 2 * bj + 1].map(|j| full.col(j));
            (0..rows)
                .map(|i| {
                    let rigid: f64 = basis.iter().zip(sq.null).map(|(b, y)| y * b[i]).sum();
                    (w0 * c0[i] + w1 * c1[i] + w2 * c2[i] + w3 * c3[i]) + rigid
                })
                .collect()
        }
    }
}

/// The nodal load of a squeeze (2n entries): the two finger forces.
fn squeeze_load(sq: &Squeeze, n: usize) -> Vec<f64> {
    let mut load = vec![0.0; 2 * n];
    let (fs, fm) = (sq.force_still(), sq.force_moving());
    load[2 * sq.still] = fs.x;
    load[2 * sq.still + 1] = fs.y;
    load[2 * sq.moving] = fm.x;
    load[2 * sq.moving + 1] = fm.y;
    load
}
