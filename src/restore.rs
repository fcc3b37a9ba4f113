//! Restoring the gravity-free shape of an object observed under gravity (thesis Chapter 7).
//!
//! The observed shape P̃ is the gravity-free shape P plus the sag Δ it suffers on its
//! supports: P + Δ = P̃ with K(P) Δ = G. The damped fixed-point iteration (7.2)
//!
//! Δ⁽ˡ⁺¹⁾ = (1 − r) Δ⁽ˡ⁾ + r β(Δ⁽ˡ⁾),  β(Δ) = K(P̃ − Δ)⁻¹ G,  0 < r ≤ 1,
//!
//! starts from Δ⁽⁰⁾ = 0, rebuilds K on each estimate P̃ − Δ⁽ˡ⁾ (the assembly pattern and the
//! symbolic factorization are reused: only values change) and keeps Δ = 0 at the supports.
//! It stops when ‖Δ⁽ˡ⁺¹⁾ − Δ⁽ˡ⁾‖₂ < tol (the thesis's 10⁻⁶), reports divergence with its
//! reason (update norms growing past a bound, an element inverting, the iteration limit), and
//! records the diagnostics of §7.1: the update norms (Fig. 7.4) and the ratios
//! ‖J_α x‖/‖x‖ along the iterates by (7.6) (Fig. 7.2).
//!
//! Beyond the thesis, Anderson acceleration of the same fixed point (Walker & Ni 2011, window
//! m) with a safeguard: a step whose residual grows is replaced by the damped step (7.2).
//!
//! [`flip`] and [`ShapeMeasures`] give the flipped-object prediction of Table 7.1.

use faer::sparse::SparseColMat;
use nalgebra::{DMatrix, DVector, Point, Point3, Vector3};

use crate::fem::{Element, FeMesh, MaterialOf, gravity_loads};
use crate::gravity::{GravityError, GravitySolver, MovedMesh, down, moved_vertices};
use crate::mesh::{TetMesh3d, TetMeshError};
use crate::task::Progress;

/// Why a restoration could not be run (bad input). A run that diverges is not an error: it
/// returns its whole [`Restoration`] with `diverged` set.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RestoreError {
    /// The damping parameter is outside (0, 1].
    #[error("damping r = {0} must satisfy 0 < r ≤ 1 (7.2)")]
    Damping(f64),
    /// The stopping tolerance is not a positive number.
    #[error("tolerance {0} must be positive and finite")]
    Tolerance(f64),
    /// No iterations allowed.
    #[error("the iteration limit must be at least 1")]
    NoIterations,
    /// The Anderson window is empty.
    #[error("the Anderson window m must be at least 1")]
    AndersonWindow,
    /// The divergence bound is not above 1.
    #[error("the divergence bound {0} must be finite and greater than 1")]
    GrowthBound(f64),
    /// The observed mesh has an element of non-positive volume.
    #[error(
        "element {element} of the observed shape has volume {volume:e}: the observed mesh is inverted or flat"
    )]
    InvertedInput { element: usize, volume: f64 },
    /// The supports or the first solve were refused.
    #[error(transparent)]
    Gravity(#[from] GravityError),
    /// The flipped mesh could not be built.
    #[error(transparent)]
    Mesh(#[from] TetMeshError),
    /// A displacement vector of the wrong length.
    #[error("the displacement has {got} entries; the mesh needs {expected}")]
    DeltaLength { expected: usize, got: usize },
    /// The computation was cancelled.
    #[error("cancelled")]
    Cancelled,
}

/// Options of the restoration (defaults: the thesis's undamped iteration to 10⁻⁶).
#[derive(Debug, Clone, PartialEq)]
pub struct RestoreOptions {
    /// Damping r of (7.2), 0 < r ≤ 1 (default 1: β itself, as for the jelly).
    pub r: f64,
    /// Anderson acceleration window m (default none: the plain iteration (7.2)).
    pub anderson: Option<usize>,
    /// Stop when ‖Δ⁽ˡ⁺¹⁾ − Δ⁽ˡ⁾‖₂ < tol (m; default 10⁻⁶, the thesis's).
    pub tol: f64,
    /// Iteration limit (default 100).
    pub max_iter: usize,
    /// Divergence: an update norm above `growth_bound` times the first one (default 10).
    pub growth_bound: f64,
    /// Keep every iterate Δ⁽ˡ⁾ (for the workbench's morph; default false).
    pub keep_iterates: bool,
}

impl Default for RestoreOptions {
    fn default() -> Self {
        Self {
            r: 1.0,
            anderson: None,
            tol: 1e-6,
            max_iter: 100,
            growth_bound: 10.0,
            keep_iterates: false,
        }
    }
}

impl RestoreOptions {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), RestoreError> {
        if !(self.r.is_finite() && self.r > 0.0 && self.r <= 1.0) {
            return Err(RestoreError::Damping(self.r));
        }
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(RestoreError::Tolerance(self.tol));
        }
        if self.max_iter == 0 {
            return Err(RestoreError::NoIterations);
        }
        if self.anderson == Some(0) {
            return Err(RestoreError::AndersonWindow);
        }
        if !(self.growth_bound.is_finite() && self.growth_bound > 1.0) {
            return Err(RestoreError::GrowthBound(self.growth_bound));
        }
        Ok(())
    }
}

/// Why an iteration stopped without converging.
#[derive(Debug, Clone, PartialEq)]
pub enum Divergence {
    /// An update norm exceeded the bound times the first update norm.
    Growth { iteration: usize, norm: f64, bound: f64 },
    /// An element of the estimated gravity-free shape inverted (non-positive volume).
    Inverted { iteration: usize, element: usize },
    /// The map is not a contraction along the iterates: over the last [`STALL_WINDOW`]
    /// iterations the (7.6) lower bound of ‖J_α‖ exceeded 1 at least half the time, and the
    /// update norms fell by less than half — condition (b) of the Contraction Mapping Theorem
    /// visibly fails (the thesis's failed r = 1 run on the sphere, Fig. 7.2).
    NotContracting {
        iteration: usize,
        max_ratio: f64,
        decrease: f64,
    },
    /// A solve failed on an estimate (e.g. a non-finite shape).
    Solve { iteration: usize, message: String },
    /// The iteration limit was reached before the tolerance.
    IterationLimit { iterations: usize, last_update: f64 },
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Divergence::Growth {
                iteration,
                norm,
                bound,
            } => write!(
                f,
                "diverged: the update norm {norm:.3e} m at iteration {iteration} exceeds the bound {bound:.3e} m"
            ),
            Divergence::Inverted { iteration, element } => write!(
                f,
                "diverged: element {element} of the estimated gravity-free shape inverts at iteration {iteration}"
            ),
            Divergence::NotContracting {
                iteration,
                max_ratio,
                decrease,
            } => write!(
                f,
                "diverged: not a contraction — by iteration {iteration} the (7.6) bound of ‖J_α‖ reached {max_ratio:.2} and the update norm fell only to {decrease:.2} of its value {STALL_WINDOW} iterations before"
            ),
            Divergence::Solve { iteration, message } => {
                write!(
                    f,
                    "diverged: the solve failed at iteration {iteration}: {message}"
                )
            }
            Divergence::IterationLimit {
                iterations,
                last_update,
            } => write!(
                f,
                "not converged: stopped at the iteration limit {iterations} with update norm {last_update:.3e} m"
            ),
        }
    }
}

/// The outcome of a restoration, converged or not, with its diagnostics.
#[derive(Debug, Clone, PartialEq)]
pub struct Restoration<const D: usize> {
    /// The restored (gravity-free) vertex positions P = P̃ − Δ (the last estimate when the
    /// iteration did not converge).
    pub restored: Vec<Point<f64, D>>,
    /// The sag Δ (D n entries), zero at the fixed nodes.
    pub delta: Vec<f64>,
    /// The fixed nodes, sorted.
    pub fixed: Vec<usize>,
    /// Number of iterations (evaluations of β).
    pub iterations: usize,
    /// Whether ‖Δ⁽ˡ⁺¹⁾ − Δ⁽ˡ⁾‖₂ fell below the tolerance.
    pub converged: bool,
    /// Why it stopped without converging (`None` when converged).
    pub divergence: Option<Divergence>,
    /// ‖Δ⁽ˡ⁺¹⁾ − Δ⁽ˡ⁾‖₂ for each iteration (Fig. 7.4b).
    pub update_norms: Vec<f64>,
    /// ‖Δ⁽ˡ⁾‖₂ after each iteration (Fig. 7.4a).
    pub delta_norms: Vec<f64>,
    /// ‖J_α x‖/‖x‖ with x = Δ⁽ˡ⁾ − Δ⁽ˡ⁻¹⁾ and J_β x from (7.6), for l = 1, 2, … (Fig. 7.2).
    pub jacobian_ratios: Vec<f64>,
    /// Anderson steps taken, and those replaced by the damped step by the safeguard.
    pub anderson_steps: usize,
    pub safeguard_fallbacks: usize,
    /// Δ⁽⁰⁾ = 0, Δ⁽¹⁾, … when [`RestoreOptions::keep_iterates`] is set.
    pub iterates: Vec<Vec<f64>>,
    /// How the solves were done: numeric factorizations, and solves by conjugate gradients
    /// with an older factor.
    pub solves: MapStats,
}

impl<const D: usize> Restoration<D> {
    /// Whether the iteration diverged (growth or inversion or a failed solve); the iteration
    /// limit alone is "not converged", not "diverged".
    pub fn diverged(&self) -> bool {
        matches!(
            self.divergence,
            Some(
                Divergence::Growth { .. }
                    | Divergence::Inverted { .. }
                    | Divergence::NotContracting { .. }
                    | Divergence::Solve { .. }
            )
        )
    }

    /// The stop reason as text (empty when converged).
    pub fn reason(&self) -> String {
        self.divergence
            .as_ref()
            .map(|d| d.to_string())
            .unwrap_or_default()
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The element with a non-positive volume at these vertices, if any.
fn inverted_element<const D: usize, M: FeMesh<D>>(
    mesh: &M,
    material: &MaterialOf<D, M>,
) -> Option<(usize, f64)> {
    (0..mesh.num_elements()).find_map(|e| {
        let (p, np) = crate::fem::element_points(mesh, e);
        let v = <M::Element as Element<D>>::volume(&p[..np], material);
        (v.is_nan() || v <= 0.0).then_some((e, v))
    })
}

/// Restores the gravity-free shape of `observed` (vertices P̃ and elements) under `material`
/// with the `fixed` nodes held (Δ = 0 there). `progress` counts iterations and can cancel.
pub fn restore<const D: usize, M: FeMesh<D>>(
    observed: &M,
    material: &MaterialOf<D, M>,
    fixed: &[usize],
    options: &RestoreOptions,
    progress: Option<&Progress>,
) -> Result<Restoration<D>, RestoreError> {
    options.validate()?;
    if let Some((element, volume)) = inverted_element(observed, material) {
        return Err(RestoreError::InvertedInput { element, volume });
    }
    let p_obs = observed.vertices();
    let n = p_obs.len();
    let mut map = GravityMap::new(observed, material, fixed)?;
    let fixed = map.fixed().to_vec();
    if let Some(p) = progress {
        p.start(options.max_iter);
    }
    let mut delta = vec![0.0; D * n];
    let mut out = Restoration {
        restored: p_obs.to_vec(),
        delta: delta.clone(),
        fixed,
        iterations: 0,
        converged: false,
        divergence: None,
        update_norms: Vec::new(),
        delta_norms: Vec::new(),
        jacobian_ratios: Vec::new(),
        anderson_steps: 0,
        safeguard_fallbacks: 0,
        iterates: if options.keep_iterates {
            vec![delta.clone()]
        } else {
            Vec::new()
        },
        solves: MapStats::default(),
    };
    let r = options.r;
    // Anderson memory: differences of residuals f = β(Δ) − Δ and of images g = Δ + r f.
    let mut df: Vec<Vec<f64>> = Vec::new();
    let mut dg: Vec<Vec<f64>> = Vec::new();
    let mut last: Option<(Vec<f64>, Vec<f64>)> = None; // (f, g) at the previous iterate
    let mut first_update = None;
    // β at the current iterate; the solver holds the factorization of K there.
    let mut beta = map.beta(&delta)?;
    loop {
        if progress.is_some_and(|p| p.is_cancelled()) {
            return Err(RestoreError::Cancelled);
        }
        let f: Vec<f64> = beta.iter().zip(&delta).map(|(b, d)| b - d).collect();
        let g: Vec<f64> = delta.iter().zip(&f).map(|(d, fi)| d + r * fi).collect();
        // The next iterate: damped (7.2), or Anderson's combination of the last m images.
        let mut next = g.clone();
        if let Some(m) = options.anderson {
            if let Some((f_prev, g_prev)) = &last {
                let fnorm_prev = norm(f_prev);
                if norm(&f) > fnorm_prev && !df.is_empty() {
                    // Safeguard: the residual grew after an Anderson step; restart the memory
                    // and take the damped step.
                    df.clear();
                    dg.clear();
                    out.safeguard_fallbacks += 1;
                } else {
                    df.push(f.iter().zip(f_prev).map(|(a, b)| a - b).collect());
                    dg.push(g.iter().zip(g_prev).map(|(a, b)| a - b).collect());
                    if df.len() > m {
                        df.remove(0);
                        dg.remove(0);
                    }
                }
            }
            if !df.is_empty()
                && let Some(gamma) = least_squares(&df, &f)
            {
                for (k, gk) in gamma.iter().enumerate() {
                    for (x, d) in next.iter_mut().zip(&dg[k]) {
                        *x -= gk * d;
                    }
                }
                out.anderson_steps += 1;
            }
            last = Some((f.clone(), g));
        }
        // Fixed nodes stay put.
        for &v in &out.fixed {
            for c in 0..D {
                next[D * v + c] = 0.0;
            }
        }
        let update: Vec<f64> = next.iter().zip(&delta).map(|(a, b)| a - b).collect();
        let un = norm(&update);
        out.iterations += 1;
        out.update_norms.push(un);
        let first = *first_update.get_or_insert(un);
        let prev_delta = std::mem::replace(&mut delta, next);
        out.delta_norms.push(norm(&delta));
        if options.keep_iterates {
            out.iterates.push(delta.clone());
        }
        if let Some(p) = progress {
            p.done.store(out.iterations, std::sync::atomic::Ordering::Relaxed);
        }
        if !un.is_finite() || un > options.growth_bound * first {
            out.divergence = Some(Divergence::Growth {
                iteration: out.iterations,
                norm: un,
                bound: options.growth_bound * first,
            });
            break;
        }
        // The estimate must stay a valid mesh.
        let est = moved_vertices(p_obs, &delta, -1.0);
        let view = MovedMesh {
            mesh: observed,
            vertices: &est,
        };
        if let Some((element, _)) = inverted_element(&view, material) {
            out.divergence = Some(Divergence::Inverted {
                iteration: out.iterations,
                element,
            });
            break;
        }
        // (7.6) for the step just taken, x = Δ⁽ˡ⁺¹⁾ − Δ⁽ˡ⁾ at Δ⁽ˡ⁾, while the solver still
        // holds the factorization of K(Δ⁽ˡ⁾).
        if let Some(ratio) = jacobian_ratio(&mut map, &prev_delta, &delta, &beta, r) {
            out.jacobian_ratios.push(ratio);
        }
        if un < options.tol {
            out.converged = true;
            break;
        }
        if let Some(d) = not_contracting(&out.update_norms, &out.jacobian_ratios) {
            out.divergence = Some(d);
            break;
        }
        if out.iterations >= options.max_iter {
            out.divergence = Some(Divergence::IterationLimit {
                iterations: out.iterations,
                last_update: un,
            });
            break;
        }
        beta = match map.beta(&delta) {
            Ok(b) => b,
            Err(e) => {
                let message = e.to_string();
                out.divergence = Some(Divergence::Solve {
                    iteration: out.iterations,
                    message,
                });
                break;
            }
        };
    }
    out.restored = moved_vertices(p_obs, &delta, -1.0);
    out.delta = delta;
    out.solves = map.stats();
    Ok(out)
}

/// Iterations over which a stalled, non-contracting iteration is recognised.
pub const STALL_WINDOW: usize = 10;

/// The [`Divergence::NotContracting`] test on the history so far.
fn not_contracting(updates: &[f64], ratios: &[f64]) -> Option<Divergence> {
    let l = updates.len();
    if l <= STALL_WINDOW || ratios.len() < STALL_WINDOW {
        return None;
    }
    let recent = &ratios[ratios.len() - STALL_WINDOW..];
    let above = recent.iter().filter(|&&x| x > 1.0).count();
    let decrease = updates[l - 1] / updates[l - 1 - STALL_WINDOW];
    (2 * above >= STALL_WINDOW && decrease > 0.5).then(|| Divergence::NotContracting {
        iteration: l,
        max_ratio: recent.iter().copied().fold(0.0, f64::max),
        decrease,
    })
}

/// Relative residual to which a β is solved by conjugate gradients with an older factor.
const NEARBY_TOL: f64 = 1e-12;
/// Relative residual of the (7.6) solves by conjugate gradients: the ratio is a diagnostic
/// (Fig. 7.2), and the right-hand side (K(Δ⁽ˡ⁾) − K(Δ⁽ˡ⁻¹⁾)) β is already the small
/// difference, so this is the ratio's relative accuracy.
const NEARBY_RATIO_TOL: f64 = 1e-6;
/// Conjugate-gradient iterations tried before a numeric refactorization is cheaper: a solve
/// with the factor costs about a twentieth of the factorization on the jelly, less at scale.
const NEARBY_MAX_ITERS: usize = 15;

/// How a [`GravityMap`] spent its solves.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MapStats {
    /// Numeric factorizations of K (the first one included).
    pub factorizations: usize,
    /// Solves done by conjugate gradients with an older factor instead of a factorization.
    pub nearby_solves: usize,
    /// Conjugate-gradient iterations in those solves (each one solve with the factor).
    pub krylov_iterations: usize,
}

/// The map β(Δ) = K(P̃ − Δ)⁻¹ G(P̃ − Δ) of (7.4) on one observed mesh and support set: each
/// evaluation re-assembles K on the cached pattern. The factorization is reused while K stays
/// close to the factorised one — β is then solved by conjugate gradients preconditioned with
/// the old factor to a relative residual of 10⁻¹² (a few solves with the factor instead of a
/// new factorization) — and redone numerically (symbolic part reused) when those do not
/// converge within `NEARBY_MAX_ITERS` (15) iterations.
pub struct GravityMap<'a, const D: usize, M: FeMesh<D>> {
    observed: &'a M,
    material: MaterialOf<D, M>,
    solver: GravitySolver,
    /// K at the last estimate asked for by [`Self::stiffness_at`], kept for [`Self::beta`].
    assembled: Option<(Vec<f64>, SparseColMat<usize, f64>)>,
    /// The estimate whose K the solver has factorised (Δ = 0 after set-up).
    factored_at: Vec<f64>,
    /// The estimate of the last β solved with an older factor, and its K.
    nearby: Option<(Vec<f64>, SparseColMat<usize, f64>)>,
    stats: MapStats,
}

impl<'a, const D: usize, M: FeMesh<D>> GravityMap<'a, D, M> {
    /// Sets up β for `observed` with the `fixed` nodes held.
    pub fn new(observed: &'a M, material: &MaterialOf<D, M>, fixed: &[usize]) -> Result<Self, RestoreError> {
        let solver = GravitySolver::new(observed, material, fixed)?;
        Ok(Self {
            observed,
            material: *material,
            solver,
            assembled: None,
            factored_at: vec![0.0; D * observed.vertices().len()],
            nearby: None,
            stats: MapStats {
                factorizations: 1,
                ..Default::default()
            },
        })
    }

    /// How the solves were done so far.
    pub fn stats(&self) -> MapStats {
        self.stats
    }

    fn check_len(&self, delta: &[f64]) -> Result<(), RestoreError> {
        if delta.len() != self.factored_at.len() {
            return Err(RestoreError::DeltaLength {
                expected: self.factored_at.len(),
                got: delta.len(),
            });
        }
        Ok(())
    }

    /// K(P̃ − Δ) on the cached pattern (kept for the next [`Self::beta`] at the same Δ); the
    /// factorization is not touched.
    pub fn stiffness_at(&mut self, delta: &[f64]) -> Result<&SparseColMat<usize, f64>, RestoreError> {
        self.check_len(delta)?;
        if self.assembled.as_ref().is_none_or(|(d, _)| d != delta) {
            let est = moved_vertices(self.observed.vertices(), delta, -1.0);
            let view = MovedMesh {
                mesh: self.observed,
                vertices: &est,
            };
            let k = self.solver.assemble(&view, &self.material)?;
            self.assembled = Some((delta.to_vec(), k));
        }
        Ok(&self.assembled.as_ref().expect("just assembled").1)
    }

    /// K at an estimate β was last evaluated at (the factorised one or the last nearby one).
    fn matrix_at(&self, delta: &[f64]) -> Option<&SparseColMat<usize, f64>> {
        if self.factored_at == delta {
            Some(self.solver.constrained().matrix())
        } else {
            self.nearby.as_ref().filter(|(d, _)| d == delta).map(|(_, k)| k)
        }
    }

    /// The fixed nodes, sorted.
    pub fn fixed(&self) -> &[usize] {
        self.solver.fixed()
    }

    /// β(Δ): the sag under gravity of the estimate P̃ − Δ (D n entries, zero at the supports).
    pub fn beta(&mut self, delta: &[f64]) -> Result<Vec<f64>, RestoreError> {
        self.check_len(delta)?;
        let est = moved_vertices(self.observed.vertices(), delta, -1.0);
        let view = MovedMesh {
            mesh: self.observed,
            vertices: &est,
        };
        let load = gravity_loads(&view, &self.material, down::<D>()).map_err(GravityError::from)?;
        let zeros = vec![0.0; self.solver.constrained().fixed_dofs().len()];
        if self.factored_at != delta {
            self.stiffness_at(delta)?;
            let (_, k) = self.assembled.take().expect("assembled above");
            let cs = self.solver.constrained();
            if let Some((sol, its)) = cs
                .solve_nearby(&k, &load, &zeros, NEARBY_TOL, NEARBY_MAX_ITERS)
                .map_err(GravityError::from)?
            {
                self.stats.nearby_solves += 1;
                self.stats.krylov_iterations += its;
                self.nearby = Some((delta.to_vec(), k));
                return Ok(sol.displacement);
            }
            self.stats.krylov_iterations += NEARBY_MAX_ITERS;
            self.solver.refactor_matrix(k)?;
            self.stats.factorizations += 1;
            self.factored_at.copy_from_slice(delta);
            self.nearby = None;
        }
        let sol = self
            .solver
            .constrained()
            .solve(&load, &zeros)
            .map_err(GravityError::from)?;
        Ok(sol.displacement)
    }

    /// Solves K(Δ)_ff w = y on the free DOFs at an estimate β was last evaluated at.
    fn solve_at(&mut self, delta: &[f64], y: &mut [f64]) -> Option<()> {
        let cs = self.solver.constrained();
        if self.factored_at == delta {
            cs.solve_free_in_place(faer::MatMut::from_column_major_slice_mut(y, y.len(), 1))
                .ok()?;
            return Some(());
        }
        let k = self.matrix_at(delta)?;
        if let Some((w, its)) = cs
            .solve_free_nearby(k, y, NEARBY_RATIO_TOL, NEARBY_MAX_ITERS)
            .ok()?
        {
            self.stats.nearby_solves += 1;
            self.stats.krylov_iterations += its;
            y.copy_from_slice(&w);
            return Some(());
        }
        // Too far from the factorised K: factorise this one.
        self.stats.krylov_iterations += NEARBY_MAX_ITERS;
        let k = self.nearby.take()?.1;
        self.solver.refactor_matrix(k).ok()?;
        self.stats.factorizations += 1;
        self.factored_at.copy_from_slice(delta);
        let cs = self.solver.constrained();
        cs.solve_free_in_place(faer::MatMut::from_column_major_slice_mut(y, y.len(), 1))
            .ok()?;
        Some(())
    }
}

/// ‖J_α x‖/‖x‖ by (7.6) with x = Δ⁽ˡ⁾ − Δ⁽ˡ⁻¹⁾: J_β x ≈ β − K(Δ⁽ˡ⁻¹⁾)⁻¹ K(Δ⁽ˡ⁾) β =
/// −K(Δ⁽ˡ⁻¹⁾)⁻¹ (K(Δ⁽ˡ⁾) − K(Δ⁽ˡ⁻¹⁾)) β with β = β(Δ⁽ˡ⁻¹⁾) (the second form has no
/// cancellation), and J_α x = (1 − r) x + r J_β x. β must be the map's last evaluation, at
/// Δ⁽ˡ⁻¹⁾.
fn jacobian_ratio<const D: usize, M: FeMesh<D>>(
    map: &mut GravityMap<'_, D, M>,
    prev_delta: &[f64],
    delta: &[f64],
    beta: &[f64],
    r: f64,
) -> Option<f64> {
    let x: Vec<f64> = delta.iter().zip(prev_delta).map(|(a, b)| a - b).collect();
    let xn = norm(&x);
    if xn.is_nan() || xn <= 0.0 {
        return None;
    }
    map.stiffness_at(delta).ok()?;
    let k_now = &map.assembled.as_ref()?.1;
    let k_prev = map.matrix_at(prev_delta)?;
    let free = map.solver.constrained().free_dofs();
    // y = (K(Δ⁽ˡ⁾) − K(Δ⁽ˡ⁻¹⁾)) β on the free DOFs (the same pattern).
    let cp = k_now.symbolic().col_ptr();
    let ri = k_now.symbolic().row_idx();
    let (now, before) = (k_now.val(), k_prev.val());
    let mut y_full = vec![0.0; beta.len()];
    for (j, &bj) in beta.iter().enumerate() {
        if bj != 0.0 {
            for p in cp[j]..cp[j + 1] {
                y_full[ri[p]] += (now[p] - before[p]) * bj;
            }
        }
    }
    let mut y: Vec<f64> = free.iter().map(|&d| y_full[d]).collect();
    let free = free.to_vec();
    map.solve_at(prev_delta, &mut y)?;
    let mut ja: Vec<f64> = x.iter().map(|xi| (1.0 - r) * xi).collect();
    for (&d, w) in free.iter().zip(&y) {
        ja[d] -= r * w;
    }
    Some(norm(&ja) / xn)
}

/// The least-squares coefficients γ minimising ‖f − Σ γ_k df_k‖ (QR of the m columns).
fn least_squares(df: &[Vec<f64>], f: &[f64]) -> Option<Vec<f64>> {
    let (rows, cols) = (f.len(), df.len());
    let a = DMatrix::from_fn(rows, cols, |i, k| df[k][i]);
    let b = DVector::from_column_slice(f);
    let svd = a.svd(true, true);
    let tol = 1e-10 * svd.singular_values.max();
    let gamma = svd.solve(&b, tol).ok()?;
    gamma
        .iter()
        .all(|x| x.is_finite())
        .then(|| gamma.iter().copied().collect())
}

/// Height, top and bottom diameter and volume of a shape (Table 7.1's columns).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ShapeMeasures {
    /// Extent along z (m).
    pub height: f64,
    /// Diameter of the top face: the largest horizontal distance between two of its nodes (m).
    pub top_diameter: f64,
    /// The same for the bottom face (m).
    pub bottom_diameter: f64,
    /// Volume (m³).
    pub volume: f64,
}

/// The nodes of a mesh's top and bottom faces: within `1e-6 ×` its height of its highest and
/// lowest vertex.
pub fn face_nodes(vertices: &[Point3<f64>]) -> (Vec<usize>, Vec<usize>) {
    let (lo, hi) = vertices
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.z), hi.max(p.z))
        });
    let tol = 1e-6 * (hi - lo);
    let top = (0..vertices.len())
        .filter(|&k| vertices[k].z >= hi - tol)
        .collect();
    let bottom = (0..vertices.len())
        .filter(|&k| vertices[k].z <= lo + tol)
        .collect();
    (top, bottom)
}

impl ShapeMeasures {
    /// Measures of `mesh`'s elements at `vertices`, with the faces given as node sets (so a
    /// deformed shape is measured on the nodes of its reference faces).
    pub fn of(mesh: &TetMesh3d, vertices: &[Point3<f64>], top: &[usize], bottom: &[usize]) -> Self {
        // The face's caliper diameter: the largest horizontal distance between two of its nodes.
        let diameter = |nodes: &[usize]| {
            let mut best = 0.0f64;
            for (i, &a) in nodes.iter().enumerate() {
                for &b in &nodes[i + 1..] {
                    let (dx, dy) = (vertices[a].x - vertices[b].x, vertices[a].y - vertices[b].y);
                    best = best.max(dx * dx + dy * dy);
                }
            }
            best.sqrt()
        };
        let volume = mesh
            .tets()
            .iter()
            .map(|t| {
                crate::mesh::orient3d(&vertices[t[0]], &vertices[t[1]], &vertices[t[2]], &vertices[t[3]])
                    / 6.0
            })
            .sum();
        Self {
            height: crate::gravity::height(vertices),
            top_diameter: diameter(top),
            bottom_diameter: diameter(bottom),
            volume,
        }
    }
}

/// The object turned upside down: rotated by 180° about the x axis through its centroid and
/// put back on the table (lowest point at z = 0). Orientation is preserved.
pub fn flip(mesh: &TetMesh3d) -> Result<TetMesh3d, TetMeshError> {
    flip_vertices(mesh.vertices())
        .map(|v| TetMesh3d::new(v, mesh.tets().to_vec()))
        .unwrap_or_else(|| {
            Err(TetMeshError::Empty {
                vertices: 0,
                elements: 0,
            })
        })
}

/// The vertices turned upside down as in [`flip`].
pub fn flip_vertices(vertices: &[Point3<f64>]) -> Option<Vec<Point3<f64>>> {
    if vertices.is_empty() {
        return None;
    }
    let n = vertices.len() as f64;
    let c = vertices.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let turned: Vec<Point3<f64>> = vertices
        .iter()
        .map(|p| Point3::new(p.x, 2.0 * c.y - p.y, 2.0 * c.z - p.z))
        .collect();
    let lo = turned.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    Some(turned.iter().map(|p| Point3::new(p.x, p.y, p.z - lo)).collect())
}

/// The flipped-object prediction of Table 7.1: the shape `vertices` of `mesh` turned upside
/// down ([`flip_vertices`]), settled under its own weight with its old top face (`top` nodes,
/// now the contact face) fixed, and measured with the faces swapped (the old bottom face is on
/// top). Made from the observed mesh this predicts the flipped object as the thesis's naive
/// model would; made from the restored gravity-free mesh, as it should.
pub fn flipped_prediction(
    mesh: &TetMesh3d,
    vertices: &[Point3<f64>],
    material: &crate::fem::SolidMaterial,
    top: &[usize],
    bottom: &[usize],
) -> Result<ShapeMeasures, RestoreError> {
    flipped_shape(mesh, vertices, material, top, bottom).map(|f| f.measures)
}

/// A flipped prediction ([`flipped_prediction`]) with its settled shape.
#[derive(Debug, Clone, PartialEq)]
pub struct FlippedShape {
    /// The settled vertices of the turned object (node order of the mesh; lowest point near
    /// z = 0, where the contact face stays).
    pub vertices: Vec<Point3<f64>>,
    /// Its height, top and bottom Ø (the faces swapped) and volume.
    pub measures: ShapeMeasures,
}

/// [`flipped_prediction`] with the settled shape kept.
pub fn flipped_shape(
    mesh: &TetMesh3d,
    vertices: &[Point3<f64>],
    material: &crate::fem::SolidMaterial,
    top: &[usize],
    bottom: &[usize],
) -> Result<FlippedShape, RestoreError> {
    if vertices.len() != mesh.num_vertices() {
        return Err(RestoreError::DeltaLength {
            expected: 3 * mesh.num_vertices(),
            got: 3 * vertices.len(),
        });
    }
    let turned = TetMesh3d::new(
        flip_vertices(vertices).ok_or(TetMeshError::Empty {
            vertices: 0,
            elements: mesh.tets().len(),
        })?,
        mesh.tets().to_vec(),
    )?;
    let sag = crate::gravity::sag(&turned, material, &crate::gravity::Support::Nodes(top.to_vec()))?;
    let settled = moved_vertices(turned.vertices(), &sag.displacement, 1.0);
    Ok(FlippedShape {
        measures: ShapeMeasures::of(mesh, &settled, bottom, top),
        vertices: settled,
    })
}

/// Table 7.1 for one restoration: the measures of the observed and of the restored shape, and
/// the flipped predictions from each (`Err` with the reason where a prediction could not be
/// made, e.g. a ball whose top "face" is a single node cannot stand on it).
#[derive(Debug, Clone, PartialEq)]
pub struct FlipTable {
    /// Height, diameters and volume of the observed shape P̃.
    pub observed: ShapeMeasures,
    /// The same for the restored shape P.
    pub restored: ShapeMeasures,
    /// The flipped object predicted from P̃.
    pub flipped_from_observed: Result<FlippedShape, RestoreError>,
    /// The flipped object predicted from P.
    pub flipped_from_restored: Result<FlippedShape, RestoreError>,
}

impl FlipTable {
    /// The table for `observed` (its vertices are P̃) and the restored vertices `restored`
    /// under `material`; the faces are those of the observed shape ([`face_nodes`]). Refuses
    /// a `restored` of the wrong length.
    pub fn new(
        observed: &TetMesh3d,
        restored: &[Point3<f64>],
        material: &crate::fem::SolidMaterial,
    ) -> Result<Self, RestoreError> {
        if restored.len() != observed.num_vertices() {
            return Err(RestoreError::DeltaLength {
                expected: 3 * observed.num_vertices(),
                got: 3 * restored.len(),
            });
        }
        let (top, bottom) = face_nodes(observed.vertices());
        Ok(Self {
            observed: ShapeMeasures::of(observed, observed.vertices(), &top, &bottom),
            restored: ShapeMeasures::of(observed, restored, &top, &bottom),
            flipped_from_observed: flipped_shape(observed, observed.vertices(), material, &top, &bottom),
            flipped_from_restored: flipped_shape(observed, restored, material, &top, &bottom),
        })
    }
}
