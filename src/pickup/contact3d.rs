//! Quasi-static frictional contact of a linear-elastic solid with rigid bodies: a table (the
//! plane z = 0) and two spherical fingertips (thesis §6.4–6.6).
//!
//! The solid is free: its displacement is u = K⁺(F + γG) + N b, with F the contact forces at
//! candidate surface nodes, G the nodal weight (scaled by γ for the liftability test), N the
//! six rigid modes (6.33) and b their coefficients; F + γG must be self-equilibrated
//! (Nᵀ(F + γG) = 0). Only the compliance W = K⁺ between the candidate DOFs, the gravity field
//! K⁺G and the rigid rows are needed per step: K is factorised once, candidate columns are
//! computed once (one sparse solve each, more when a new node comes into play).
//!
//! Each step of the loading parameter (squeeze depth, lift height) is an implicit Coulomb
//! problem solved by a semismooth Newton method on Alart–Curnier's augmented Lagrangian
//! functions (the formulation behind Siconos' 3D friction solvers): per contact pair,
//!
//! f_N = max(0, f_N − r g_N),  f_T = proj_{‖·‖ ≤ μ max(0, f_N − r g_N)}(f_T − r Δs_T),
//!
//! with g_N the gap to the body and Δs_T the tangential slip of the node relative to the body
//! over the step. Its solution is free (no force, gap open), sticking (no relative tangential
//! motion: fixed in the frame of what it touches) or sliding (force on its cone edge (6.40)–
//! (6.42), tangential part opposite to the slip — in 3D the slip direction is an unknown, not
//! a sign). Every returned state can be checked by [`ContactSolid::verify`].

use faer::Mat;
use faer::linalg::solvers::Solve;
use nalgebra::{Point3, Vector3};

use crate::fem::{SolidMaterial, assemble_stiffness, gravity_loads};
use crate::gravity::down;
use crate::mesh::TetMesh3d;
use crate::solve::{
    ComplianceMethod, ComplianceOptions, NodeCompliance, RigidModes3d, SolveError, SparsePseudoInverse,
};

/// A rigid body the solid can touch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Body {
    /// The moving fingertip F1.
    Finger1,
    /// The other fingertip F2.
    Finger2,
    /// The table, the plane z = 0.
    Table,
}

impl Body {
    /// The fingertip's index (0 or 1), `None` for the table.
    pub fn finger(self) -> Option<usize> {
        match self {
            Body::Finger1 => Some(0),
            Body::Finger2 => Some(1),
            Body::Table => None,
        }
    }
}

/// How a node relates to a body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// No contact: no force.
    Free,
    /// In contact, fixed in the body's frame.
    Stick,
    /// In contact, sliding with its force on the cone edge.
    Slip,
}

/// Where the bodies are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bodies {
    /// Whether the table is present (the liftability test removes it).
    pub table: bool,
    /// Fingertip centres (m), `None` for a finger not (yet) in play.
    pub fingers: [Option<Point3<f64>>; 2],
    /// Fingertip radius R (m).
    pub radius: f64,
}

impl Bodies {
    fn present(&self, body: Body) -> bool {
        match body.finger() {
            Some(i) => self.fingers[i].is_some(),
            None => self.table,
        }
    }

    /// Gap g_N (m, negative when penetrating), outward normal of the body at the node (the
    /// direction it pushes), and the node's position relative to the body's frame.
    pub fn gap(&self, body: Body, x: &Point3<f64>) -> (f64, Vector3<f64>, Vector3<f64>) {
        match body.finger().and_then(|i| self.fingers[i]) {
            Some(c) => {
                let d = x - c;
                let dist = d.norm();
                let n = if dist > 0.0 { d / dist } else { Vector3::z() };
                (dist - self.radius, n, d)
            }
            None => (x.z, Vector3::z(), x.coords),
        }
    }
}

/// One node–body contact pair in a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pair {
    pub node: usize,
    pub body: Body,
    pub status: Status,
    /// Force the body exerts on the node (N).
    pub force: Vector3<f64>,
    /// The node's position in the body's frame (relative to the fingertip centre, or absolute
    /// for the table) in this state.
    pub relative: Vector3<f64>,
    /// The gap in this state (m).
    pub gap: f64,
}

/// A solved contact configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSolution {
    pub bodies: Bodies,
    /// Weight scale γ (1: the object's own weight).
    pub gamma: f64,
    /// Pairs tracked in this state (active ones and free ones near a body).
    pub pairs: Vec<Pair>,
    /// Rigid-mode coefficients b.
    pub rigid: [f64; 6],
}

impl ContactSolution {
    /// The pairs in contact.
    pub fn active(&self) -> impl Iterator<Item = &Pair> {
        self.pairs.iter().filter(|p| p.status != Status::Free)
    }

    /// Total force a body exerts on the object (N).
    pub fn body_force(&self, body: Body) -> Vector3<f64> {
        self.pairs
            .iter()
            .filter(|p| p.body == body)
            .map(|p| p.force)
            .sum()
    }

    /// The status of (node, body), free when not tracked.
    pub fn status(&self, node: usize, body: Body) -> Status {
        self.pairs
            .iter()
            .find(|p| p.node == node && p.body == body)
            .map(|p| p.status)
            .unwrap_or(Status::Free)
    }
}

/// Why a contact solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Contact3dError {
    /// The contacts do not hold the object: the system is singular (it would fall or spin).
    #[error("the contacts do not hold the object in place (singular contact system with {pairs} pairs)")]
    NotHeld { pairs: usize },
    /// Newton's method did not converge.
    #[error(
        "the contact problem did not converge in {iterations} Newton iterations (residual {residual:e} N)"
    )]
    NoConvergence { iterations: usize, residual: f64 },
    /// A node index is not on the surface or out of range.
    #[error("node {0} is not a surface node of the mesh")]
    NotOnSurface(usize),
    #[error(transparent)]
    Solve(#[from] SolveError),
    #[error(transparent)]
    Fem(#[from] crate::fem::FemError),
}

/// A state that fails its own conditions (see [`ContactSolid::verify`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Violation {
    #[error(
        "contact forces and weight are not in equilibrium: residual force {force:e} N, moment {moment:e} N·m (relative {relative:e})"
    )]
    Equilibrium { force: f64, moment: f64, relative: f64 },
    #[error("node {node} penetrates {body:?} by {depth:e} m")]
    Penetration { node: usize, body: Body, depth: f64 },
    #[error("node {node} pulls on {body:?} (normal force {normal:e} N)")]
    Tensile { node: usize, body: Body, normal: f64 },
    #[error(
        "node {node}'s force on {body:?} is outside its friction cone (|f_T| = {tangential:e} > μ f_N = {limit:e})"
    )]
    OutsideCone {
        node: usize,
        body: Body,
        tangential: f64,
        limit: f64,
    },
    #[error("sticking node {node} moved by {slip:e} m in the frame of {body:?}")]
    StickMoved { node: usize, body: Body, slip: f64 },
    #[error(
        "sliding node {node} on {body:?}: force not on the cone edge or not opposite to the slip ({why})"
    )]
    SlipLaw { node: usize, body: Body, why: String },
    #[error("node {node} in contact with {body:?} has a gap of {gap:e} m")]
    Gap { node: usize, body: Body, gap: f64 },
}

/// The solid, factorised once, with the compliance of its candidate contact nodes.
#[derive(Debug, Clone)]
pub struct ContactSolid {
    reference: Vec<Point3<f64>>,
    surface: Vec<usize>,
    pinv: SparsePseudoInverse<3>,
    modes: RigidModes3d,
    /// Nodal weight G (3n), the object's own weight along −z.
    gravity: Vec<f64>,
    /// K⁺G (3n).
    kg: Vec<f64>,
    /// NᵀG.
    ntg: [f64; 6],
    weight: f64,
    candidates: Vec<usize>,
    index: Vec<usize>,
    /// K⁺ between candidate DOFs (3m × 3m), rigid part removed.
    w: Mat<f64>,
    mu_finger: f64,
    mu_table: f64,
    /// Augmentation r of the Alart–Curnier functions (N/m).
    r: f64,
    /// The last Newton factorization, reused while the pair set is the same.
    lu_cache: LuCache,
}

/// Where Newton starts a contact solve.
#[derive(Debug, Clone, Copy)]
pub enum Start<'a> {
    /// From the previous state's forces and rigid coefficients.
    Previous,
    /// From a predicted state's forces and rigid coefficients (its statuses are tried, frozen,
    /// when the natural ones leave the object unheld).
    Guess(&'a ContactSolution),
    /// From a state's forces with its statuses frozen for the first Newton steps: from a
    /// sticking guess the first step solves the bonded problem exactly, and the branches are
    /// then freed and checked — the start for settling a base with many contacts.
    Frozen(&'a ContactSolution),
}

impl<'a> Start<'a> {
    fn state(self) -> Option<&'a ContactSolution> {
        match self {
            Start::Previous => None,
            Start::Guess(g) | Start::Frozen(g) => Some(g),
        }
    }
}

/// The augmentation of the Alart–Curnier functions in one Newton solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Augmentation {
    /// The model's r for every pair (the inverse mean diagonal compliance of the candidates).
    Uniform,
    /// Each pair's own: the inverse mean diagonal compliance of its node.
    PerPair,
}

/// The factorised Newton matrix of the last solve and its pair set.
type Lu = faer::linalg::solvers::PartialPivLu<f32>;

#[derive(Default)]
struct LuCache(std::sync::Mutex<Option<CachedLu>>);

/// A factorization and the pair set it belongs to.
type CachedLu = (Vec<(usize, Body)>, Lu);

impl LuCache {
    fn take(&self) -> Option<CachedLu> {
        self.0.lock().ok()?.take()
    }

    fn put(&self, key: Vec<(usize, Body)>, lu: Lu) {
        if let Ok(mut g) = self.0.lock() {
            *g = Some((key, lu));
        }
    }
}

/// The forcing term of the inexact Newton steps: the relative accuracy of the linear solve at
/// a relative residual `r` (loose far from the solution, tight near it for a quadratic rate).
fn forcing(r: f64) -> f64 {
    (0.1 * r).clamp(1e-13, 1e-2)
}

/// A dense LU of an earlier Newton matrix used as a preconditioner for the current one, held
/// in single precision (half the memory traffic of each application; BiCGSTAB works on the
/// double-precision matrix and residual, so the step keeps its accuracy): `map[i]` is the old position of the current unknown i (pairs matched by (node, body), the
/// six rigid unknowns last), `usize::MAX` for unknowns the old matrix did not have.
struct StaleLu {
    key: Vec<(usize, Body)>,
    lu: Lu,
    /// The pair set the map is for.
    now: Vec<(usize, Body)>,
    map: Vec<usize>,
    old_dim: usize,
}

/// `m` rounded to single precision, column by column.
fn single_precision(m: faer::MatRef<'_, f64>) -> Mat<f32> {
    let mut out = Mat::<f32>::zeros(m.nrows(), m.ncols());
    for j in 0..m.ncols() {
        for (o, x) in out.col_mut(j).iter_mut().zip(m.col(j).iter()) {
            *o = *x as f32;
        }
    }
    out
}

/// A Newton restart: frozen branches, forces and rigid coefficients.
type Restart = (Vec<Status>, Vec<Vector3<f64>>, [f64; 6]);

/// One Newton linearization of the pairs' Alart–Curnier residuals: J = A + B [W N] with
/// 3 × 3 blocks per pair, and the branch each pair was evaluated on.
#[derive(Default)]
struct Linearization {
    a: Vec<nalgebra::Matrix3<f64>>,
    b: Vec<nalgebra::Matrix3<f64>>,
    branch: Vec<Status>,
}

impl std::fmt::Debug for StaleLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("StaleLu")
    }
}

impl StaleLu {
    /// The preconditioner from `lu` (of the pair set `old`) for the pair set `now`; `None`
    /// when fewer than half of the current pairs are in the old set.
    fn new(old: Vec<(usize, Body)>, lu: Lu, now: &[(usize, Body)]) -> Option<Self> {
        let index: std::collections::HashMap<(usize, Body), usize> =
            old.iter().enumerate().map(|(i, k)| (*k, i)).collect();
        let (no, nn) = (old.len(), now.len());
        let mut map = Vec::with_capacity(3 * nn + 6);
        let mut found = 0;
        for k in now {
            match index.get(k) {
                Some(&i) => {
                    found += 1;
                    map.extend([3 * i, 3 * i + 1, 3 * i + 2]);
                }
                None => map.extend([usize::MAX; 3]),
            }
        }
        map.extend((0..6).map(|m| 3 * no + m));
        (2 * found >= nn).then_some(Self {
            key: old,
            lu,
            now: now.to_vec(),
            map,
            old_dim: 3 * no + 6,
        })
    }

    /// The same factorization mapped onto the pair set `now`.
    fn remap(self, now: &[(usize, Body)]) -> Option<Self> {
        if self.now == now {
            Some(self)
        } else {
            Self::new(self.key, self.lu, now)
        }
    }

    /// Solves J x = rhs by BiCGSTAB with this preconditioner to the relative tolerance `eta`
    /// (an inexact Newton step); `None` if it does not converge within a few iterations (then a
    /// fresh factorization is cheaper).
    fn solve(
        &self,
        j: faer::MatRef<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        eta: f64,
        max_iters: usize,
    ) -> Option<(Mat<f64>, usize)> {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::matrix_free::{IdentityPrecond, bicgstab::BicgParams};
        let dim = j.nrows();
        let par = faer::Par::Seq;
        let right = self;
        let params = BicgParams {
            // (With `Zero`, faer 0.24's BiCGSTAB leaves its first residual unset.)
            initial_guess: faer::matrix_free::InitialGuessStatus::MaybeNonZero,
            rel_tolerance: eta,
            max_iters,
            ..Default::default()
        };
        let req = faer::matrix_free::bicgstab::bicgstab_scratch(IdentityPrecond { dim }, right, j, 1, par);
        let mut mem = MemBuffer::try_new(req).ok()?;
        let mut x = Mat::<f64>::zeros(dim, 1);
        let out = faer::matrix_free::bicgstab::bicgstab(
            x.as_mut(),
            IdentityPrecond { dim },
            right,
            j,
            rhs,
            params,
            |_| {},
            par,
            MemStack::new(&mut mem),
        );
        match out {
            Ok(info) if (0..dim).all(|i| x[(i, 0)].is_finite()) => {
                KRYLOV.fetch_add(info.iter_count, std::sync::atomic::Ordering::Relaxed);
                Some((x, info.iter_count))
            }
            _ => {
                KRYLOV.fetch_add(max_iters, std::sync::atomic::Ordering::Relaxed);
                None
            }
        }
    }

    fn precondition(&self, mut v: faer::MatMut<'_, f64>) {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::linalg::lu::partial_pivoting::solve;
        // Sequential: at these sizes threads cost more than they save.
        let par = faer::Par::Seq;
        let mut mem = MemBuffer::new(solve::solve_in_place_scratch::<usize, f32>(self.old_dim, 1, par));
        for col in 0..v.ncols() {
            let mut old = Mat::<f32>::zeros(self.old_dim, 1);
            for (i, &o) in self.map.iter().enumerate() {
                if o != usize::MAX {
                    old[(o, 0)] = v[(i, col)] as f32;
                }
            }
            solve::solve_in_place_with_conj(
                self.lu.L(),
                self.lu.U(),
                self.lu.P(),
                faer::Conj::No,
                old.as_mut(),
                par,
                MemStack::new(&mut mem),
            );
            for (i, &o) in self.map.iter().enumerate() {
                if o != usize::MAX {
                    v[(i, col)] = old[(o, 0)] as f64;
                }
            }
        }
    }
}

impl faer::matrix_free::LinOp<f64> for StaleLu {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: faer::Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.map.len()
    }
    fn ncols(&self) -> usize {
        self.map.len()
    }
    fn apply(
        &self,
        mut out: faer::MatMut<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        _par: faer::Par,
        _stack: &mut faer::dyn_stack::MemStack,
    ) {
        out.copy_from(rhs);
        self.precondition(out);
    }
    fn conj_apply(
        &self,
        out: faer::MatMut<'_, f64>,
        rhs: faer::MatRef<'_, f64>,
        par: faer::Par,
        stack: &mut faer::dyn_stack::MemStack,
    ) {
        self.apply(out, rhs, par, stack);
    }
}

impl faer::matrix_free::Precond<f64> for StaleLu {}

impl Clone for LuCache {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl std::fmt::Debug for LuCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("LuCache")
    }
}

/// Work counters (solves, factorizations, Newton iterations) for benchmarks.
pub static SOLVES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
pub static FACTORIZATIONS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
pub static ITERATIONS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
/// BiCGSTAB iterations of the Newton steps.
pub static KRYLOV: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// BiCGSTAB iterations allowed per Newton step before a fresh factorization. Measured on the
/// cup of the corpus (reduced systems of 850–1,440 unknowns: hundreds of table contacts), a
/// single-precision LU costs 6–8 iterations (each iteration is two products with the dense
/// double-precision matrix and two triangular solves); on the jelly (≤ 400 unknowns) about
/// five.
const KRYLOV_MAX: usize = 10;

/// A Newton step whose BiCGSTAB solve took more iterations than this refactorises at the next
/// step.
const KRYLOV_REFACTOR: usize = 6;

/// BiCGSTAB iterations allowed with a fresh single-precision LU of the same matrix: it
/// converges in one to three unless the matrix is too ill-conditioned for single precision
/// (contacts about to lift off a table all at once); then a double-precision LU solves the
/// step directly instead.
const KRYLOV_FRESH: usize = 4;

/// Newton iterations after which a solve must keep making progress, and the window over
/// which it must: the best residual of the last `STALL_WINDOW` iterations at most a tenth of
/// the best before them.
const STALL_START: usize = 40;
const STALL_WINDOW: usize = 25;

/// Relative tolerance of the Newton solve (on forces, relative to the weight).
const NEWTON_TOL: f64 = 1e-10;
/// Relative margin by which |q| must exceed μτ for a converged pair to count as slipping: ten
/// times the Newton tolerance, so that a pair resting on its cone's boundary without moving
/// (|q| = μτ to the solve's accuracy) is classified by the physics, not by round-off (a
/// mirrored run otherwise reported a stick → slip the original run did not).
const STATUS_TOL: f64 = 10.0 * NEWTON_TOL;

impl ContactSolid {
    /// Assembles and factorises K of `mesh` once, and computes the compliance of the
    /// `candidates` (surface nodes that may touch a body) from that factorization
    /// ([`NodeCompliance`] with its default options).
    pub fn new(
        mesh: &TetMesh3d,
        material: &SolidMaterial,
        mu_finger: f64,
        mu_table: f64,
        candidates: &[usize],
    ) -> Result<Self, Contact3dError> {
        Self::with_compliance(
            mesh,
            material,
            mu_finger,
            mu_table,
            candidates,
            &ComplianceOptions::default(),
        )
    }

    /// [`new`](Self::new) with the candidates' compliance computed as `options` say: by the
    /// Schur complement of one factorization with the candidates ordered last (the default),
    /// or by one solve per candidate DOF ([`ComplianceMethod::Solves`], also the fallback when
    /// the Schur complement's dense work exceeds `options.budget_bytes`).
    pub fn with_compliance(
        mesh: &TetMesh3d,
        material: &SolidMaterial,
        mu_finger: f64,
        mu_table: f64,
        candidates: &[usize],
        options: &ComplianceOptions,
    ) -> Result<Self, Contact3dError> {
        let surface = mesh.surface_nodes();
        let mut initial: Vec<usize> = Vec::with_capacity(candidates.len());
        for &v in candidates {
            if v >= mesh.num_vertices() || surface.binary_search(&v).is_err() {
                return Err(Contact3dError::NotOnSurface(v));
            }
            if !initial.contains(&v) {
                initial.push(v);
            }
        }
        let k = assemble_stiffness(mesh, material)?;
        // The candidates' compliance from one factorization with their DOFs ordered last (the
        // Schur complement, `NodeCompliance`); when its dense work exceeds the budget, or when
        // asked, one solve per DOF with a plain factorization instead.
        let schur = if options.method != ComplianceMethod::Solves && !initial.is_empty() {
            match NodeCompliance::<3>::new(k.clone(), mesh.vertices(), &initial, options) {
                Ok(nc) => Some(nc.into_parts()?),
                Err(SolveError::ComplianceTooLarge { .. }) => None,
                Err(e) => return Err(e.into()),
            }
        } else {
            None
        };
        let (w, pinv) = match schur {
            Some(parts) => parts,
            None => (Mat::zeros(0, 0), SparsePseudoInverse::new(k, mesh.vertices())?),
        };
        let from_schur = w.nrows() == 3 * initial.len() && !initial.is_empty();
        let modes = pinv.rigid_modes().clone();
        let gravity = gravity_loads(mesh, material, down::<3>())?;
        let weight = -gravity.iter().skip(2).step_by(3).sum::<f64>();
        let mut projected = gravity.clone();
        modes.project_out(&mut projected);
        let kg = pinv.apply(&projected)?;
        let c = modes.coefficients(&gravity);
        let ntg = [c[0], c[1], c[2], c[3], c[4], c[5]];
        let mut model = Self {
            reference: mesh.vertices().to_vec(),
            surface: mesh.surface_nodes().to_vec(),
            pinv,
            modes,
            gravity,
            kg,
            ntg,
            weight,
            candidates: Vec::new(),
            index: vec![usize::MAX; mesh.num_vertices()],
            w: Mat::zeros(0, 0),
            mu_finger,
            mu_table,
            r: 1.0,
            lu_cache: LuCache::default(),
        };
        if from_schur {
            for (i, &v) in initial.iter().enumerate() {
                model.index[v] = i;
            }
            model.candidates = initial;
            model.w = w;
            model.set_augmentation();
        } else {
            model.add_candidates(&initial)?;
        }
        Ok(model)
    }

    /// The object's weight m g (N).
    pub fn weight(&self) -> f64 {
        self.weight
    }

    /// The reference (gravity-free) vertex positions.
    pub fn reference(&self) -> &[Point3<f64>] {
        &self.reference
    }

    /// The candidate contact nodes.
    pub fn candidates(&self) -> &[usize] {
        &self.candidates
    }

    /// Friction coefficient of a body.
    pub fn mu(&self, body: Body) -> f64 {
        if body == Body::Table {
            self.mu_table
        } else {
            self.mu_finger
        }
    }

    /// Adds candidate nodes (surface nodes only): one sparse solve per new DOF.
    pub fn add_candidates(&mut self, nodes: &[usize]) -> Result<(), Contact3dError> {
        let mut new: Vec<usize> = Vec::new();
        for &v in nodes {
            if v >= self.reference.len() || self.surface.binary_search(&v).is_err() {
                return Err(Contact3dError::NotOnSurface(v));
            }
            if self.index[v] == usize::MAX && !new.contains(&v) {
                new.push(v);
            }
        }
        if new.is_empty() {
            return Ok(());
        }
        let n3 = 3 * self.reference.len();
        let old = self.candidates.len();
        for &v in &new {
            self.index[v] = self.candidates.len();
            self.candidates.push(v);
        }
        let m = self.candidates.len();
        // K⁺ e_d for the new DOFs (e_d with its rigid part removed), in blocks.
        let cols = 3 * new.len();
        let mut rhs = Mat::<f64>::zeros(n3, cols);
        let mut e = vec![0.0; n3];
        for (j, &v) in new.iter().enumerate() {
            for c in 0..3 {
                e.fill(0.0);
                e[3 * v + c] = 1.0;
                self.modes.project_out(&mut e);
                for (i, x) in e.iter().enumerate() {
                    rhs[(i, 3 * j + c)] = *x;
                }
            }
        }
        self.pinv.apply_unchecked_in_place(rhs.as_mut())?;
        let mut w = Mat::<f64>::zeros(3 * m, 3 * m);
        for i in 0..3 * old {
            for j in 0..3 * old {
                w[(i, j)] = self.w[(i, j)];
            }
        }
        for (jn, _) in new.iter().enumerate() {
            for cj in 0..3 {
                let col = 3 * (old + jn) + cj;
                for (ic, &u) in self.candidates.iter().enumerate() {
                    for ci in 0..3 {
                        let x = rhs[(3 * u + ci, 3 * jn + cj)];
                        w[(3 * ic + ci, col)] = x;
                        w[(col, 3 * ic + ci)] = x;
                    }
                }
            }
        }
        self.w = w;
        self.set_augmentation();
        Ok(())
    }

    /// The augmentation r: the inverse mean diagonal compliance of the candidates.
    fn set_augmentation(&mut self) {
        let m = self.w.nrows();
        let diag: f64 = (0..m).map(|i| self.w[(i, i)]).sum::<f64>() / m.max(1) as f64;
        self.r = if diag > 0.0 { 1.0 / diag } else { 1.0 };
    }

    /// Displacement of candidate node `ci` (candidate index) for pair forces `f` on the pairs'
    /// candidate indices `nodes`, weight scale γ and rigid coefficients b.
    fn candidate_u(
        &self,
        ci: usize,
        nodes: &[usize],
        f: &[Vector3<f64>],
        gamma: f64,
        b: &[f64; 6],
    ) -> Vector3<f64> {
        let v = self.candidates[ci];
        let mut u = Vector3::new(self.kg[3 * v], self.kg[3 * v + 1], self.kg[3 * v + 2]) * gamma;
        for (&cj, fj) in nodes.iter().zip(f) {
            for a in 0..3 {
                for c in 0..3 {
                    u[a] += self.w[(3 * ci + a, 3 * cj + c)] * fj[c];
                }
            }
        }
        let rows = self.modes.rows(v);
        for a in 0..3 {
            for (m, bm) in b.iter().enumerate() {
                u[a] += rows[a][m] * bm;
            }
        }
        u
    }

    /// The displacement of every node (3n) in `state`: one sparse solve.
    pub fn field(&self, state: &ContactSolution) -> Result<Vec<f64>, Contact3dError> {
        let n3 = 3 * self.reference.len();
        let mut load = vec![0.0; n3];
        for p in &state.pairs {
            for c in 0..3 {
                load[3 * p.node + c] += p.force[c];
            }
        }
        self.modes.project_out(&mut load);
        let mut u = vec![0.0; n3];
        if load.iter().any(|&x| x != 0.0) {
            let mut m = load.clone();
            self.pinv
                .apply_unchecked_in_place(faer::MatMut::from_column_major_slice_mut(&mut m, n3, 1))?;
            u = m;
        }
        for (ui, g) in u.iter_mut().zip(&self.kg) {
            *ui += state.gamma * g;
        }
        for (m, bm) in state.rigid.iter().enumerate() {
            for (ui, x) in u.iter_mut().zip(&self.modes.basis()[m]) {
                *ui += bm * x;
            }
        }
        Ok(u)
    }

    /// The unloaded state: no contact, no weight, no motion.
    pub fn initial_state(&self, bodies: Bodies) -> ContactSolution {
        ContactSolution {
            bodies,
            gamma: 0.0,
            pairs: Vec::new(),
            rigid: [0.0; 6],
        }
    }

    /// Solves the contact problem with the bodies at `bodies` and weight scale `gamma`, one
    /// implicit step from `prev` (the last accepted state: its pairs' positions relative to the
    /// bodies define the slips). Pairs are tracked for candidate nodes within `band` (m) of a
    /// body; others must stay clear (checked). `sticking` forces every tracked pair that is in
    /// contact to stick (the liftability test's clamped fingers) when set.
    pub fn solve(
        &self,
        prev: &ContactSolution,
        bodies: Bodies,
        gamma: f64,
        band: f64,
    ) -> Result<ContactSolution, Contact3dError> {
        self.solve_from(prev, bodies, gamma, band, None)
    }

    /// [`solve`](Self::solve) with Newton started from the forces and rigid coefficients of
    /// `guess` (a predicted state, e.g. extrapolated along the path) instead of `prev`'s.
    /// The solution is the same to the solver's tolerance; a good guess saves iterations.
    pub fn solve_from(
        &self,
        prev: &ContactSolution,
        bodies: Bodies,
        gamma: f64,
        band: f64,
        guess: Option<&ContactSolution>,
    ) -> Result<ContactSolution, Contact3dError> {
        self.solve_with(
            prev,
            bodies,
            gamma,
            band,
            guess.map_or(Start::Previous, Start::Guess),
        )
    }

    /// [`solve`](Self::solve) with Newton started as `start` says.
    pub fn solve_with(
        &self,
        prev: &ContactSolution,
        bodies: Bodies,
        gamma: f64,
        band: f64,
        start: Start<'_>,
    ) -> Result<ContactSolution, Contact3dError> {
        let prev_u: Vec<Vector3<f64>> = {
            let nodes: Vec<usize> = prev.pairs.iter().map(|p| self.index[p.node]).collect();
            let forces: Vec<Vector3<f64>> = prev.pairs.iter().map(|p| p.force).collect();
            (0..self.candidates.len())
                .map(|ci| self.candidate_u(ci, &nodes, &forces, prev.gamma, &prev.rigid))
                .collect()
        };
        // Pairs: the previously active ones and every candidate near a present body.
        let bodies_list = [Body::Finger1, Body::Finger2, Body::Table];
        let mut pairs: Vec<(usize, Body, Vector3<f64>, Vector3<f64>)> = Vec::new(); // (cand, body, prev rel, initial force)
        for (ci, &v) in self.candidates.iter().enumerate() {
            let x_prev = self.reference[v] + prev_u[ci];
            for &body in &bodies_list {
                if !bodies.present(body) {
                    continue;
                }
                let old = prev.pairs.iter().find(|p| p.node == v && p.body == body);
                let (gap, _, _) = bodies.gap(body, &x_prev);
                if old.is_some_and(|p| p.status != Status::Free) || gap < band {
                    // The previous relative position: in the previous bodies' frame.
                    let prev_rel = match old {
                        Some(p) => p.relative,
                        None => prev_bodies_rel(&prev.bodies, &bodies, body, &x_prev),
                    };
                    pairs.push((ci, body, prev_rel, old.map(|p| p.force).unwrap_or_default()));
                }
            }
        }
        // With the model's one augmentation first (the states of the built-in scenes come
        // from it); where that does not converge or finds nothing holding the object, once more
        // with every pair's own.
        match self.newton(prev, bodies, gamma, pairs.clone(), start, Augmentation::Uniform) {
            Err(Contact3dError::NoConvergence { .. } | Contact3dError::NotHeld { .. }) => {
                self.newton(prev, bodies, gamma, pairs, start, Augmentation::PerPair)
            }
            x => x,
        }
    }

    fn newton(
        &self,
        prev: &ContactSolution,
        bodies: Bodies,
        gamma: f64,
        pairs: Vec<(usize, Body, Vector3<f64>, Vector3<f64>)>,
        start: Start<'_>,
        augmentation: Augmentation,
    ) -> Result<ContactSolution, Contact3dError> {
        let guess = start.state();
        let np = pairs.len();
        let dim = 3 * np + 6;
        SOLVES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        // The force scale of the tolerance: the weight carried, the forces already there, and
        // the force r·|Δc| that moving a fingertip by Δc from the last state calls for (a
        // weightless object pressed by a finger must converge too).
        let motion = (0..2)
            .filter_map(|i| Some((bodies.fingers[i]? - prev.bodies.fingers[i]?).norm()))
            .fold(0.0, f64::max);
        let scale = (gamma.abs() * self.weight)
            .max(pairs.iter().map(|p| p.3.norm()).fold(0.0, f64::max))
            .max(self.r * motion)
            .max(1e-12);
        let eq_scale = (self.reference.len() as f64).sqrt();
        let nodes: Vec<usize> = pairs.iter().map(|p| p.0).collect();
        let rows: Vec<[Vec<f64>; 3]> = nodes
            .iter()
            .map(|&c| self.modes.rows(self.candidates[c]))
            .collect();
        let mut f: Vec<Vector3<f64>> = match guess {
            Some(g) => {
                let given: std::collections::HashMap<(usize, Body), Vector3<f64>> =
                    g.pairs.iter().map(|p| ((p.node, p.body), p.force)).collect();
                pairs
                    .iter()
                    .map(|p| {
                        let f = given.get(&(self.candidates[p.0], p.1)).copied().unwrap_or(p.3);
                        if f.iter().all(|x| x.is_finite()) { f } else { p.3 }
                    })
                    .collect()
            }
            None => pairs.iter().map(|p| p.3).collect(),
        };
        let mut b = match guess {
            Some(g) if g.rigid.iter().all(|x| x.is_finite()) => g.rigid,
            _ => prev.rigid,
        };
        // The augmentation of each pair: the model's r, or the inverse of the pair node's own
        // mean diagonal compliance (the usual choice for the Alart–Curnier functions when the
        // candidates' compliances differ widely: slivers, thin feet, stiff and soft parts).
        let rs: Vec<f64> = match augmentation {
            Augmentation::Uniform => vec![self.r; np],
            Augmentation::PerPair => nodes
                .iter()
                .map(|&c| {
                    let d = (0..3).map(|a| self.w[(3 * c + a, 3 * c + a)]).sum::<f64>() / 3.0;
                    if d > 0.0 && d.is_finite() { 1.0 / d } else { self.r }
                })
                .collect(),
        };
        // Residual and (optionally) Jacobian at (f, b).
        // The compliance, gravity field and rigid rows gathered for the pairs' nodes, so that
        // u = W f + γ K⁺G + N b is one dense product per evaluation.
        let dofs: Vec<usize> = nodes
            .iter()
            .flat_map(|&c| [3 * c, 3 * c + 1, 3 * c + 2])
            .collect();
        let mut wsub = Mat::<f64>::zeros(3 * np, 3 * np);
        for (j, &dj) in dofs.iter().enumerate() {
            let src = self.w.col(dj);
            for (dst, &di) in wsub.col_mut(j).iter_mut().zip(&dofs) {
                *dst = src[di];
            }
        }
        let base: Vec<f64> = (0..3 * np)
            .map(|i| gamma * self.kg[3 * self.candidates[nodes[i / 3]] + i % 3])
            .collect();
        // W x for the pairs' DOFs, x given per pair: a sum of W's columns over the nonzero
        // entries (the free pairs, often most of those tracked near a flat base, carry none),
        // sequential (at these sizes threads cost more than they save).
        let w_times = |x: &[Vector3<f64>]| -> Vec<f64> {
            let mut y = vec![0.0; 3 * np];
            for (p, xp) in x.iter().enumerate() {
                for (c, &s) in xp.iter().enumerate() {
                    if s != 0.0 {
                        let col = wsub.col(3 * p + c);
                        for (yi, wi) in y.iter_mut().zip(col.iter()) {
                            *yi += wi * s;
                        }
                    }
                }
            }
            y
        };
        // The pairs' displacements u = W f + γ K⁺G + N b from W f.
        let pair_u = |wf: &[f64], b: &[f64; 6]| -> Vec<Vector3<f64>> {
            (0..np)
                .map(|p| {
                    Vector3::from_fn(|a, _| {
                        let i = 3 * p + a;
                        let mut x = wf[i] + base[i];
                        for (m, bm) in b.iter().enumerate() {
                            x += rows[p][a][m] * bm;
                        }
                        x
                    })
                })
                .collect()
        };
        // The local contact quantities of pair p at (f, u): gap, normal, τ = f_N − r g_N,
        // q = f_T − r Δs_T, and the natural branch of the Alart–Curnier function.
        struct Local {
            g_n: f64,
            n: Vector3<f64>,
            f_n: f64,
            f_t: Vector3<f64>,
            tau: f64,
            q: Vector3<f64>,
            mu: f64,
            /// The pair's augmentation.
            r: f64,
        }
        impl Local {
            fn natural(&self) -> Status {
                if self.tau <= 0.0 {
                    Status::Free
                } else if self.q.norm() <= self.mu * self.tau {
                    Status::Stick
                } else {
                    Status::Slip
                }
            }
            /// Whether `status` is consistent with these quantities to a relative `tol`.
            fn admits(&self, status: Status, scale: f64, tol: f64) -> bool {
                let t = tol * scale;
                match status {
                    Status::Free => self.tau <= t,
                    Status::Stick => self.tau >= -t && self.q.norm() <= self.mu * self.tau + t,
                    Status::Slip => self.tau >= -t && self.q.norm() >= self.mu * self.tau - t,
                }
            }
        }
        // The Alart–Curnier residual of one pair on `branch`, with its derivatives in f (A) and
        // in u at frozen normal (B).
        fn ac_residual(
            l: &Local,
            branch: Status,
        ) -> (Vector3<f64>, nalgebra::Matrix3<f64>, nalgebra::Matrix3<f64>) {
            let (n, f_n, f_t, q, g_n, mu, r) = (l.n, l.f_n, l.f_t, l.q, l.g_n, l.mu, l.r);
            let pt = nalgebra::Matrix3::identity() - n * n.transpose();
            let qn = q.norm();
            let (proj, a_t, b_t) = match branch {
                Status::Free => (Vector3::zeros(), pt, nalgebra::Matrix3::zeros()),
                Status::Stick => (q, nalgebra::Matrix3::zeros(), pt * r),
                Status::Slip if qn > 0.0 => {
                    let rad = mu * l.tau;
                    let qh = q / qn;
                    let k = rad / qn;
                    let m = (nalgebra::Matrix3::identity() - qh * qh.transpose()) * k;
                    let a = pt - (m * pt + qh * n.transpose() * mu);
                    let bb = m * pt * r + qh * n.transpose() * (r * mu);
                    (qh * rad, a, bb)
                }
                Status::Slip => (Vector3::zeros(), pt, nalgebra::Matrix3::zeros()),
            };
            let (r_n, a_n, b_n) = if branch == Status::Free {
                (f_n, n, Vector3::zeros())
            } else {
                (r * g_n, Vector3::zeros(), n * r)
            };
            (
                n * r_n + (f_t - proj),
                n * a_n.transpose() + a_t,
                n * b_n.transpose() + b_t,
            )
        }
        let local = |p: usize, f: &Vector3<f64>, u: &Vector3<f64>| -> Local {
            let (ci, body, prev_rel, _) = pairs[p];
            let r = rs[p];
            let x = self.reference[self.candidates[ci]] + u;
            let (g_n, n, rel) = bodies.gap(body, &x);
            let ds = rel - prev_rel;
            let ds_t = ds - n * ds.dot(&n);
            let f_n = f.dot(&n);
            let f_t = f - n * f_n;
            let tau = f_n - r * g_n;
            Local {
                g_n,
                n,
                f_n,
                f_t,
                tau,
                q: f_t - ds_t * r,
                mu: self.mu(body),
                r,
            }
        };
        // The residual at (f, b) and, when asked, the pairs' linearization: J = A + B [W N]
        // with A, B block diagonal (3 × 3 per pair) and the branch each pair was evaluated on.
        let eval = |f: &[Vector3<f64>],
                    wf: &[f64],
                    b: &[f64; 6],
                    lin: Option<&mut Linearization>,
                    forced: Option<&[Status]>|
         -> Vec<f64> {
            let mut res = vec![0.0; dim];
            let us = pair_u(wf, b);
            let mut lin = lin;
            if let Some(l) = lin.as_deref_mut() {
                l.a.clear();
                l.b.clear();
                l.branch.clear();
            }
            for p in 0..np {
                let l = local(p, &f[p], &us[p]);
                let branch = forced.map(|s| s[p]).unwrap_or_else(|| l.natural());
                let (rp, a_blk, mut b_blk) = ac_residual(&l, branch);
                if lin.is_some() && pairs[p].1 != Body::Table && branch != Status::Free {
                    // On a sphere the normal turns with the node: differentiate the local
                    // residual in u numerically (same branch) for Newton's quadratic rate.
                    let h = 1e-7 * bodies.radius;
                    for e in 0..3 {
                        let mut up = us[p];
                        let mut um = us[p];
                        up[e] += h;
                        um[e] -= h;
                        let rp_plus = ac_residual(&local(p, &f[p], &up), branch).0;
                        let rp_minus = ac_residual(&local(p, &f[p], &um), branch).0;
                        let col = (rp_plus - rp_minus) / (2.0 * h);
                        for i in 0..3 {
                            b_blk[(i, e)] = col[i];
                        }
                    }
                }
                for i in 0..3 {
                    res[3 * p + i] = rp[i];
                }
                if let Some(l) = lin.as_deref_mut() {
                    l.a.push(a_blk);
                    l.b.push(b_blk);
                    l.branch.push(branch);
                }
            }
            // Equilibrium rows: Σ N_cᵀ f + γ NᵀG = 0 (scaled by √n to force units).
            for m in 0..6 {
                let mut s = gamma * self.ntg[m];
                for (p, fp) in f.iter().enumerate() {
                    for a in 0..3 {
                        s += rows[p][a][m] * fp[a];
                    }
                }
                res[3 * np + m] = s * eq_scale;
            }
            res
        };
        // The Newton system reduced to the pairs in contact: on the free branch the residual
        // of a pair is its force (A = I, B = 0), so its step is −f_p and only the other pairs
        // and the six rigid unknowns remain, with the free steps moved to the right-hand side.
        // Returns the reduced matrix, its right-hand side and the pairs kept.
        let reduced = |lin: &Linearization, res: &[f64]| -> (Mat<f64>, Mat<f64>, Vec<usize>) {
            let act: Vec<usize> = (0..np).filter(|&p| lin.branch[p] != Status::Free).collect();
            let na = act.len();
            let rd = 3 * na + 6;
            let mut j = Mat::<f64>::zeros(rd, rd);
            let mut rhs = Mat::<f64>::zeros(rd, 1);
            // W (−δf_free) = W f_free for the right-hand side.
            let g: Vec<Vector3<f64>> = (0..np)
                .map(|p| {
                    if lin.branch[p] == Status::Free {
                        Vector3::new(res[3 * p], res[3 * p + 1], res[3 * p + 2])
                    } else {
                        Vector3::zeros()
                    }
                })
                .collect();
            let wg = w_times(&g);
            for (ii, &p) in act.iter().enumerate() {
                let bp = &lin.b[p];
                let w3 = Vector3::new(wg[3 * p], wg[3 * p + 1], wg[3 * p + 2]);
                let corr = bp * w3;
                for a in 0..3 {
                    rhs[(3 * ii + a, 0)] = -res[3 * p + a] + corr[a];
                    for c in 0..3 {
                        j[(3 * ii + a, 3 * ii + c)] = lin.a[p][(a, c)];
                    }
                    for m in 0..6 {
                        let mut s = 0.0;
                        for e in 0..3 {
                            s += bp[(a, e)] * rows[p][e][m];
                        }
                        j[(3 * ii + a, 3 * na + m)] = s;
                        j[(3 * na + m, 3 * ii + a)] = rows[p][a][m] * eq_scale;
                    }
                }
            }
            for m in 0..6 {
                let mut s = -res[3 * np + m];
                for p in 0..np {
                    if lin.branch[p] == Status::Free {
                        for a in 0..3 {
                            s += rows[p][a][m] * res[3 * p + a] * eq_scale;
                        }
                    }
                }
                rhs[(3 * na + m, 0)] = s;
            }
            // B_p W[p, kept]: column by column over contiguous slices.
            let nonzero: Vec<bool> = act.iter().map(|&p| lin.b[p].iter().any(|&x| x != 0.0)).collect();
            for (jj, &q) in act.iter().enumerate() {
                for c in 0..3 {
                    let wcol = wsub.col(3 * q + c);
                    let mut jcol = j.col_mut(3 * jj + c);
                    for (ii, &p) in act.iter().enumerate() {
                        if !nonzero[ii] {
                            continue;
                        }
                        let bp = &lin.b[p];
                        let w = [wcol[3 * p], wcol[3 * p + 1], wcol[3 * p + 2]];
                        for a in 0..3 {
                            jcol[3 * ii + a] += bp[(a, 0)] * w[0] + bp[(a, 1)] * w[1] + bp[(a, 2)] * w[2];
                        }
                    }
                }
            }
            (j, rhs, act)
        };
        let norm_inf = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        // Semismooth Newton with the exact generalised Jacobian each iteration, reduced to the
        // pairs off the free branch, its systems solved by BiCGSTAB (faer) preconditioned with
        // the last LU factorization (of this or an earlier solve, pairs matched by (node,
        // body); new pairs get the identity): a status change or a new pair perturbs the
        // Jacobian by a few rows, so a handful of Krylov iterations replace a dense
        // refactorization. A fresh LU is computed when the Krylov solve does not converge
        // quickly, or at the next step after a slow one.
        let key: Vec<(usize, Body)> = pairs.iter().map(|p| (self.candidates[p.0], p.1)).collect();
        let mut precond: Option<StaleLu> = self
            .lu_cache
            .take()
            .and_then(|(old, lu)| StaleLu::new(old, lu, &key));
        let mut lin = Linearization::default();
        let mut refactor = false;
        let mut double = false;
        // At a kink of the semismooth functions Newton may only creep; then the branches are
        // frozen (a smooth system, solved by plain Newton) and checked afterwards.
        let mut forced: Option<Vec<Status>> = None;
        let mut switches = 0;
        let mut stalled = 0;
        let natural_statuses = |f: &[Vector3<f64>], wf: &[f64], b: &[f64; 6]| -> Vec<Status> {
            let us = pair_u(wf, b);
            (0..np).map(|p| local(p, &f[p], &us[p]).natural()).collect()
        };
        // A guess's statuses, for a restart with its branches frozen when the natural ones give
        // a singular system (every pair of a just-touching object on the free branch: nothing
        // resists its rigid motions yet).
        let mut restart: Option<Restart> = guess.map(|g| {
            let st = pairs
                .iter()
                .map(|p| {
                    g.pairs
                        .iter()
                        .find(|q| q.node == self.candidates[p.0] && q.body == p.1)
                        .map_or(Status::Free, |q| q.status)
                })
                .collect();
            (st, f.clone(), b)
        });
        if let Start::Frozen(_) = start
            && let Some((st, _, _)) = restart.take()
        {
            forced = Some(st);
        }
        // W f, carried with f: a step δ updates it by W δ, and the line search's trials along δ
        // are linear in W δ, so each Newton iteration costs one product with W.
        let mut wf = w_times(&f);
        let mut res = eval(&f, &wf, &b, None, forced.as_deref());
        let mut iterations = 0;
        // The residual norm at the start of each iteration.
        let mut history: Vec<f64> = Vec::new();
        'newton: loop {
            if norm_inf(&res) <= NEWTON_TOL * scale {
                match &forced {
                    None => break,
                    Some(st) => {
                        // Accept the frozen branches if the solution admits them.
                        let us = pair_u(&wf, &b);
                        let bad: Vec<usize> = (0..np)
                            .filter(|&p| !local(p, &f[p], &us[p]).admits(st[p], scale, 1e-7))
                            .collect();
                        if bad.is_empty() {
                            break;
                        }
                        switches += 1;
                        if switches > 8 {
                            // Branches cycling at a kink: accept the natural branches when
                            // their residual is as small (the pair sits on the boundary).
                            let natural = eval(&f, &wf, &b, None, None);
                            if norm_inf(&natural) <= 1e2 * NEWTON_TOL * scale {
                                forced = None;
                                break;
                            }
                            return Err(Contact3dError::NoConvergence {
                                iterations,
                                residual: norm_inf(&natural),
                            });
                        }
                        let mut st = st.clone();
                        let nat = natural_statuses(&f, &wf, &b);
                        for p in bad {
                            st[p] = nat[p];
                        }
                        forced = Some(st);
                        res = eval(&f, &wf, &b, None, forced.as_deref());
                        continue;
                    }
                }
            }
            // A solve whose best residual has not fallen tenfold in its last 25 iterations is
            // cycling among branches (contacts lifting off a table all at once): it ends here,
            // as a shorter step (the caller's remedy) is cheaper than more iterations. Every
            // converging solve of the corpus and the built-in scenes passes this test.
            if iterations >= STALL_START {
                let (old, recent) = history.split_at(history.len() - STALL_WINDOW);
                let best = |h: &[f64]| h.iter().copied().fold(f64::INFINITY, f64::min);
                if best(recent) > 0.1 * best(old) {
                    return Err(Contact3dError::NoConvergence {
                        iterations,
                        residual: norm_inf(&res),
                    });
                }
            }
            if iterations >= 120 {
                // Semismooth Newton can stall at a kink just short of the tolerance; a residual
                // this small still meets every check of `verify`.
                if norm_inf(&res) <= 1e3 * NEWTON_TOL * scale {
                    break;
                }
                return Err(Contact3dError::NoConvergence {
                    iterations,
                    residual: norm_inf(&res),
                });
            }
            iterations += 1;
            history.push(norm_inf(&res));
            ITERATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            eval(&f, &wf, &b, Some(&mut lin), forced.as_deref());
            let (jr, rhs, act) = reduced(&lin, &res);
            let act_key: Vec<(usize, Body)> = act.iter().map(|&p| key[p]).collect();
            precond = precond.and_then(|pc| pc.remap(&act_key)).filter(|_| !refactor);
            // Once single precision has failed on a fresh LU, this solve's systems are solved
            // by double-precision LUs (they are too ill-conditioned for the preconditioner).
            if double {
                precond = None;
            }
            let reduced_step = precond.as_ref().and_then(|pc| {
                pc.solve(
                    jr.as_ref(),
                    rhs.as_ref(),
                    forcing(norm_inf(&res) / scale),
                    KRYLOV_MAX,
                )
            });
            // A preconditioner that needed many iterations is replaced at the next iteration.
            refactor = reduced_step.as_ref().is_some_and(|(_, k)| *k > KRYLOV_REFACTOR);
            let mut reduced_step = reduced_step.map(|(x, _)| x);
            if reduced_step.is_none() && !double {
                FACTORIZATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let lu = single_precision(jr.as_ref()).partial_piv_lu();
                precond = StaleLu::new(act_key.clone(), lu, &act_key);
                reduced_step = precond
                    .as_ref()
                    .and_then(|pc| {
                        pc.solve(
                            jr.as_ref(),
                            rhs.as_ref(),
                            forcing(norm_inf(&res) / scale),
                            KRYLOV_FRESH,
                        )
                    })
                    .map(|(x, _)| x);
                double = reduced_step.is_none();
            }
            if reduced_step.is_none() {
                FACTORIZATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let mut x = rhs.clone();
                jr.partial_piv_lu().solve_in_place(x.as_mut());
                reduced_step = Some(x);
            }
            let Some(xr) = reduced_step else {
                return Err(Contact3dError::NotHeld { pairs: np });
            };
            // The whole step: −f on the free pairs, the reduced solution on the others.
            let mut step = Mat::<f64>::zeros(dim, 1);
            for p in 0..np {
                if lin.branch[p] == Status::Free {
                    for a in 0..3 {
                        step[(3 * p + a, 0)] = -res[3 * p + a];
                    }
                }
            }
            for (ii, &p) in act.iter().enumerate() {
                for a in 0..3 {
                    step[(3 * p + a, 0)] = xr[(3 * ii + a, 0)];
                }
            }
            for m in 0..6 {
                step[(3 * np + m, 0)] = xr[(3 * act.len() + m, 0)];
            }
            if (0..dim).any(|i| !step[(i, 0)].is_finite()) {
                if let Some((st, f0, b0)) = restart.take().filter(|_| forced.is_none()) {
                    (forced, f, b) = (Some(st), f0, b0);
                    wf = w_times(&f);
                    res = eval(&f, &wf, &b, None, forced.as_deref());
                    continue 'newton;
                }
                return Err(Contact3dError::NotHeld { pairs: np });
            }
            let step_f: Vec<Vector3<f64>> = (0..np)
                .map(|p| Vector3::new(step[(3 * p, 0)], step[(3 * p + 1, 0)], step[(3 * p + 2, 0)]))
                .collect();
            let wstep = w_times(&step_f);
            let trial = |alpha: f64| {
                let ft: Vec<Vector3<f64>> = f
                    .iter()
                    .enumerate()
                    .map(|(p, fp)| {
                        fp + Vector3::new(step[(3 * p, 0)], step[(3 * p + 1, 0)], step[(3 * p + 2, 0)])
                            * alpha
                    })
                    .collect();
                let mut bt = b;
                for (m, x) in bt.iter_mut().enumerate() {
                    *x += alpha * step[(3 * np + m, 0)];
                }
                let wft: Vec<f64> = wf.iter().zip(&wstep).map(|(x, d)| x + alpha * d).collect();
                let rt = eval(&ft, &wft, &bt, None, forced.as_deref());
                (ft, bt, rt, wft)
            };
            let r0 = res.iter().map(|x| x * x).sum::<f64>();
            // Backtracking on the residual norm.
            let mut alpha = 1.0;
            let creeping = loop {
                let (ft, bt, rt, wft) = trial(alpha);
                let r1 = rt.iter().map(|x| x * x).sum::<f64>();
                if r1 <= (1.0 - 1e-4 * alpha) * r0 || alpha < 1e-6 {
                    if alpha < 1e-6 && r1 > r0 && r1.sqrt() / scale > 1e3 {
                        // A singular system makes no progress: the object is not held (unless
                        // the guess's branches, frozen, hold it: then Newton goes on from there).
                        if let Some((st, f0, b0)) = restart.take().filter(|_| forced.is_none()) {
                            (forced, f, b) = (Some(st), f0, b0);
                            wf = w_times(&f);
                            res = eval(&f, &wf, &b, None, forced.as_deref());
                            continue 'newton;
                        }
                        return Err(Contact3dError::NotHeld { pairs: np });
                    }
                    f = ft;
                    wf = wft;
                    b = bt;
                    res = rt;
                    // Frozen branches that hold Newton back (a pair frozen sliding that has
                    // come to rest: its cone-edge law is sharply curved there) for five steps
                    // in a row are frozen anew at the natural branches.
                    if forced.is_some() {
                        stalled = if r1 > 0.81 * r0 { stalled + 1 } else { 0 };
                        break stalled >= 5;
                    }
                    break r1 > 0.25 * r0 && iterations > 4;
                }
                alpha *= 0.5;
            };
            if creeping {
                if forced.is_some() {
                    switches += 1;
                    stalled = 0;
                    if switches > 8 {
                        return Err(Contact3dError::NoConvergence {
                            iterations,
                            residual: norm_inf(&res),
                        });
                    }
                }
                forced = Some(natural_statuses(&f, &wf, &b));
                res = eval(&f, &wf, &b, None, forced.as_deref());
            }
        }
        if let Some(pc) = precond {
            self.lu_cache.put(pc.key, pc.lu);
        }
        // The converged statuses.
        let mut out = Vec::with_capacity(np);
        let us = pair_u(&wf, &b);
        for (p, &(ci, body, prev_rel, _)) in pairs.iter().enumerate() {
            let v = self.candidates[ci];
            let u = us[p];
            let chosen = forced.as_ref().map(|s| s[p]);
            let x = self.reference[v] + u;
            let (g_n, n, rel) = bodies.gap(body, &x);
            let f_n = f[p].dot(&n);
            let r = rs[p];
            let tau = f_n - r * g_n;
            let status = if let Some(st) = chosen {
                st
            } else if tau <= 0.0 {
                Status::Free
            } else {
                let ds_t = (nalgebra::Matrix3::identity() - n * n.transpose()) * (rel - prev_rel);
                let f_t = f[p] - n * f_n;
                let q = f_t - ds_t * r;
                if q.norm() <= self.mu(body) * tau * (1.0 + STATUS_TOL) {
                    Status::Stick
                } else {
                    Status::Slip
                }
            };
            let force = if status == Status::Free {
                Vector3::zeros()
            } else {
                f[p]
            };
            out.push(Pair {
                node: v,
                body,
                status,
                force,
                relative: rel,
                gap: g_n,
            });
        }
        Ok(ContactSolution {
            bodies,
            gamma,
            pairs: out,
            rigid: b,
        })
    }

    /// The liftability test's forces (§6.6): with the table removed and the `pairs`' nodes
    /// clamped at their displacements in `u`, the forces on them are linear in the weight
    /// scale γ, f = f0 + γ f1. `None` when the clamped nodes cannot hold the object (fewer than
    /// three non-collinear ones: a singular system, Lemma 2).
    #[allow(clippy::type_complexity)]
    pub fn clamped_forces(
        &self,
        pairs: &[Pair],
        u: &[f64],
    ) -> Option<(Vec<Vector3<f64>>, Vec<Vector3<f64>>)> {
        let mut nodes: Vec<usize> = Vec::new();
        for p in pairs {
            let c = *self.index.get(p.node)?;
            if c == usize::MAX {
                return None;
            }
            if !nodes.contains(&c) {
                nodes.push(c);
            }
        }
        let a = nodes.len();
        let dim = 3 * a + 6;
        let mut m = Mat::<f64>::zeros(dim, dim);
        let mut rhs = Mat::<f64>::zeros(dim, 2);
        let eq_scale = (self.reference.len() as f64).sqrt();
        for (p, &cp) in nodes.iter().enumerate() {
            let v = self.candidates[cp];
            let rows = self.modes.rows(v);
            for i in 0..3 {
                for (q, &cq) in nodes.iter().enumerate() {
                    for j in 0..3 {
                        m[(3 * p + i, 3 * q + j)] = self.w[(3 * cp + i, 3 * cq + j)];
                    }
                }
                for k in 0..6 {
                    m[(3 * p + i, 3 * a + k)] = rows[i][k];
                    m[(3 * a + k, 3 * p + i)] = rows[i][k] * eq_scale;
                }
                rhs[(3 * p + i, 0)] = u[3 * v + i];
                rhs[(3 * p + i, 1)] = u[3 * v + i] - self.kg[3 * v + i];
            }
        }
        for k in 0..6 {
            rhs[(3 * a + k, 1)] = -self.ntg[k] * eq_scale;
        }
        let lu = m.partial_piv_lu();
        let mut x = rhs.clone();
        lu.solve_in_place(x.as_mut());
        // A singular system (the clamped nodes leave a rigid motion free) shows as a bad residual.
        let res = &m * &x - &rhs;
        let (rn, bn) = (res.norm_l2(), rhs.norm_l2().max(1e-300));
        if rn.is_nan() || rn > 1e-8 * bn || (0..dim).any(|i| !x[(i, 0)].is_finite() || !x[(i, 1)].is_finite())
        {
            return None;
        }
        let at =
            |col: usize, p: usize| Vector3::new(x[(3 * p, col)], x[(3 * p + 1, col)], x[(3 * p + 2, col)]);
        let mut f0 = Vec::with_capacity(pairs.len());
        let mut f1 = Vec::with_capacity(pairs.len());
        for pr in pairs {
            let c = self.index[pr.node];
            let p = nodes.iter().position(|&x| x == c)?;
            // Only the first pair of a node carries its force.
            let first = pairs.iter().position(|q| q.node == pr.node)
                == pairs.iter().position(|q| std::ptr::eq(q, pr));
            if first {
                f0.push(at(0, p));
                f1.push(at(1, p) - at(0, p));
            } else {
                f0.push(Vector3::zeros());
                f1.push(Vector3::zeros());
            }
        }
        Some((f0, f1))
    }

    /// Nodes not tracked in `state` that penetrate a body (in the full field `u`), deepest
    /// first: new candidates for a re-solve.
    pub fn untracked_penetrations(&self, state: &ContactSolution, u: &[f64], tol: f64) -> Vec<usize> {
        let mut hits: Vec<(f64, usize)> = Vec::new();
        for &v in &self.surface {
            let x = self.reference[v] + Vector3::new(u[3 * v], u[3 * v + 1], u[3 * v + 2]);
            for body in [Body::Finger1, Body::Finger2, Body::Table] {
                if !state.bodies.present(body) {
                    continue;
                }
                let (g, _, _) = state.bodies.gap(body, &x);
                if g < -tol && !state.pairs.iter().any(|p| p.node == v && p.body == body) {
                    hits.push((g, v));
                }
            }
        }
        hits.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut out: Vec<usize> = hits.into_iter().map(|h| h.1).collect();
        out.dedup();
        out
    }

    /// Checks `state` against the conditions it must meet, given `prev` (for the slips) and
    /// the full field `u`: equilibrium of contact forces and weight (relative `tol`), no
    /// penetration beyond `gap_tol` (m) at any surface node, no tensile normal force, every
    /// force inside its cone, sticking pairs fixed in their body's frame, sliding pairs with
    /// their force on the cone edge and opposite to their slip.
    pub fn verify(
        &self,
        prev: &ContactSolution,
        state: &ContactSolution,
        u: &[f64],
        tol: f64,
        gap_tol: f64,
    ) -> Result<(), Violation> {
        let c = self.modes.center();
        let prev_nodes: Vec<usize> = prev.pairs.iter().map(|p| self.index[p.node]).collect();
        let prev_forces: Vec<Vector3<f64>> = prev.pairs.iter().map(|p| p.force).collect();
        let mut force = Vector3::new(0.0, 0.0, -state.gamma * self.weight);
        let mut moment = Vector3::zeros();
        for (k, p) in self.reference.iter().enumerate() {
            let g = Vector3::new(
                self.gravity[3 * k],
                self.gravity[3 * k + 1],
                self.gravity[3 * k + 2],
            ) * state.gamma;
            moment += (p - c).cross(&g);
        }
        let mut fmax: f64 = state.gamma.abs() * self.weight;
        for p in &state.pairs {
            force += p.force;
            moment += (self.reference[p.node] - c).cross(&p.force);
            fmax = fmax.max(p.force.norm());
        }
        let size = self
            .reference
            .iter()
            .map(|p| (p - c).norm())
            .fold(0.0, f64::max)
            .max(1e-300);
        let relative = (force.norm() + moment.norm() / size) / fmax.max(1e-300);
        if relative > tol {
            return Err(Violation::Equilibrium {
                force: force.norm(),
                moment: moment.norm(),
                relative,
            });
        }
        for &v in &self.surface {
            let x = self.reference[v] + Vector3::new(u[3 * v], u[3 * v + 1], u[3 * v + 2]);
            for body in [Body::Finger1, Body::Finger2, Body::Table] {
                if state.bodies.present(body) {
                    let (g, _, _) = state.bodies.gap(body, &x);
                    if g < -gap_tol {
                        return Err(Violation::Penetration {
                            node: v,
                            body,
                            depth: -g,
                        });
                    }
                }
            }
        }
        let ftol = tol * fmax.max(1e-300);
        for p in &state.pairs {
            if p.status == Status::Free {
                continue;
            }
            let x =
                self.reference[p.node] + Vector3::new(u[3 * p.node], u[3 * p.node + 1], u[3 * p.node + 2]);
            let (g, n, rel) = state.bodies.gap(p.body, &x);
            if g.abs() > gap_tol {
                return Err(Violation::Gap {
                    node: p.node,
                    body: p.body,
                    gap: g,
                });
            }
            let f_n = p.force.dot(&n);
            let f_t = p.force - n * f_n;
            let mu = self.mu(p.body);
            if f_n < -ftol {
                return Err(Violation::Tensile {
                    node: p.node,
                    body: p.body,
                    normal: f_n,
                });
            }
            if f_t.norm() > mu * f_n + ftol {
                return Err(Violation::OutsideCone {
                    node: p.node,
                    body: p.body,
                    tangential: f_t.norm(),
                    limit: mu * f_n,
                });
            }
            let prev_rel = prev
                .pairs
                .iter()
                .find(|q| q.node == p.node && q.body == p.body)
                .map(|q| q.relative)
                .unwrap_or_else(|| {
                    // A new pair: where the node was in the previous state (as `solve` takes it).
                    let xp = self.reference[p.node]
                        + self.candidate_u(
                            self.index[p.node],
                            &prev_nodes,
                            &prev_forces,
                            prev.gamma,
                            &prev.rigid,
                        );
                    prev_bodies_rel(&prev.bodies, &state.bodies, p.body, &xp)
                });
            let ds = rel - prev_rel;
            let ds_t = ds - n * ds.dot(&n);
            match p.status {
                Status::Stick => {
                    if ds_t.norm() > gap_tol {
                        return Err(Violation::StickMoved {
                            node: p.node,
                            body: p.body,
                            slip: ds_t.norm(),
                        });
                    }
                }
                Status::Slip => {
                    if (f_t.norm() - mu * f_n).abs() > ftol.max(1e-9 * mu * f_n) {
                        return Err(Violation::SlipLaw {
                            node: p.node,
                            body: p.body,
                            why: format!("|f_T| = {:e}, μ f_N = {:e}", f_t.norm(), mu * f_n),
                        });
                    }
                    // The direction is checked where the slip is resolved: beyond `gap_tol`
                    // (slips of 1e-14 m are round-off and have no direction).
                    if ds_t.norm() > gap_tol && f_t.norm() > ftol {
                        let cos = f_t.dot(&ds_t) / (f_t.norm() * ds_t.norm());
                        if cos > -1.0 + 1e-6 {
                            return Err(Violation::SlipLaw {
                                node: p.node,
                                body: p.body,
                                why: format!("force and slip at cos = {cos:.9}, slip {:.3e} m", ds_t.norm()),
                            });
                        }
                    }
                }
                Status::Free => {}
            }
        }
        Ok(())
    }
}

/// The relative position a node at `x` (in the previous state) had in the previous bodies'
/// frame of `body` (for a body that was not present before: the current frame).
fn prev_bodies_rel(prev: &Bodies, now: &Bodies, body: Body, x: &Point3<f64>) -> Vector3<f64> {
    let frame = if prev.present(body) { prev } else { now };
    frame.gap(body, x).2
}
