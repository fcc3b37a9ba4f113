//! Fitting the material to a measured deformation (beyond the thesis).
//!
//! **The problem.** A planar object is squeezed with specified finger displacements (the pure
//! squeeze of Chapter 4: the still finger on node i, the moving finger on node j displaced by
//! d = ρ (pᵢ − pⱼ), Theorem 3), and its deformed outline is measured: points mₖ in the
//! measurement's own frame and units (a photo in pixels, say). Under specified displacements
//! the deformed shape depends on ν only — E and the thickness scale the forces, not the shape
//! — so the outline determines ν, and a measured finger force F then gives E = F / f₁(ν), f₁
//! the model's force per unit E.
//!
//! **The residual.** For a trial ν the model's deformed boundary B(ν) (every boundary loop as
//! a closed polyline, [`BoundaryCurves`]) is computed, the measured points are aligned to it by
//! a similarity T (Appendix A; see [`super::align`] for the closest-point alignment), and
//!
//! S(ν) = min_T Σₖ dist(T mₖ, B(ν))²,  RMS(ν) = √(S(ν)/n).
//!
//! **Point contacts and the depth.** Under a point load the displacement is log-singular, so
//! a mesh's finger nodes indent by an amount that grows as the mesh is refined: for the same
//! prescribed d, a finer mesh puts more of d into the indentation and deforms the rest of the
//! body less. Real fingertips are not points either. Away from the fingers (Saint-Venant) the
//! deformation is fixed by the force, not by d. Two options make the fit use only that far
//! field: [`FitOptions::exclude`] drops the measured points within a radius of either finger,
//! and [`FitOptions::free_depth`] fits the amplitude λ of the deformation (B = X + λ U(ν),
//! Cor. 1: the deformation is linear in d), so that only the *shape* of the deformation
//! decides ν. With a free depth the force gives E = F / (λ f₁(ν)). On the reference lobed
//! solid (3,111 vertices, ν = 0.3) an exact photo made on a 4× finer mesh gives ν = −0.033
//! with the plain model, 0.243 with a free depth and 0.338 with a free depth and the points
//! within 2 cm of the fingers left out; 0.314 with the same options on a 2× finer model mesh
//! (tests/calibration.rs). The outline is only weakly sensitive to ν (after the alignment a
//! unit change of ν moves the points by about 0.2 mm RMS for a 1 cm squeeze of this 10 cm
//! solid), so model errors of a few µm matter.
//!
//! **The minimisation.** S(ν) is scanned on a grid over the search range (default
//! [−0.9, 0.49]), and Brent's method (golden section with parabolic steps) refines the best
//! grid interval. The set-up is reused: the stiffness pattern and the symbolic Cholesky
//! factorization of K with the four finger DOFs prescribed are computed once; each ν costs one
//! re-assembly of values, one numeric refactorization, one solve and one alignment started
//! from the one found at the reference ν (0.3).
//!
//! **The statistics.** Model: each measured point lies on the true deformed boundary up to
//! independent errors whose component normal to the boundary has variance σ² (the tangential
//! component does not change a distance); by order, both components count. Near its
//! minimum S(ν, θ) ≈ S_min + ½ δᵀ H δ with H ≈ 2 JᵀJ (J the Jacobian of the residuals in all
//! parameters: ν, the transform and λ), so the least-squares covariance σ² (JᵀJ)⁻¹ is 2σ² H⁻¹.
//! The profile S(ν) = min_θ S(ν, θ) has the curvature S″ = 1 / (H⁻¹)_νν (a Schur complement),
//! hence
//!
//! Var ν̂ ≈ 2 σ̂² / S″(ν̂),  σ̂² = S_min / (N − p),
//!
//! N the number of scalar residuals (n distances, or 2n coordinates by order) and p the
//! number of fitted parameters (ν, 4 for a similarity or 3 without scale, 1 for a free
//! depth). S″ is the second difference of S at ν̂ ± 0.01. The interval is
//! ν̂ ± t_{(1+c)/2, N−p} · SE (Student t, c the confidence, default 0.95) — in the quadratic
//! approximation the same as the set where S(ν) ≤ S_min (1 + t²/(N − p)) — clipped to the
//! search range. E's interval is the image of ν's through E(ν); the force's own error is not
//! known here and is not included. What the interval does not contain: errors of the model
//! (mesh discretisation, point contacts, ρ and the placements), correlated measurement
//! errors (neighbouring edge points of one photo), and a wrong alignment minimum. A residual
//! RMS much larger than the measurement's known precision signals a model error.

use std::sync::Arc;

use nalgebra::{Point2, Vector2};

use super::CalibrationError;
use super::align::{
    AlignOptions, BoundaryCurves, Comparison, Correspondence, Outline, align, check_measured, min_points,
};
use super::matching::Scaling;
use crate::fem::{Material, StiffnessAssembler};
use crate::grasp::{GraspError, check_rho, snap_to_boundary};
use crate::mesh::TriMesh2d;
use crate::solve::ConstrainedSolver;
use crate::task::Progress;

/// Options of [`SqueezeFit::fit`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// The alignment (scale, correspondence, starts).
    pub align: AlignOptions,
    /// Search range of ν (default [−0.9, 0.49]; inside (−1, 0.5)).
    pub range: [f64; 2],
    /// Grid points of the initial scan (default 15, at least 3).
    pub scan: usize,
    /// Tolerance on ν of Brent's method (default 1e-6).
    pub tolerance: f64,
    /// Compare with the outer loop only (default: every loop).
    pub outer_only: bool,
    /// Confidence level of the interval (default 0.95).
    pub confidence: f64,
    /// Measured finger force (N), for E.
    pub force: Option<f64>,
    /// Fit the amplitude λ of the deformation too (default false: λ = 1, the nominal depth).
    pub free_depth: bool,
    /// Leave out measured points within this distance (model units, m) of either finger's
    /// deformed contact after the reference alignment (default 0: keep all).
    pub exclude: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            align: AlignOptions::default(),
            range: [-0.9, 0.49],
            scan: 15,
            tolerance: 1e-6,
            outer_only: false,
            confidence: 0.95,
            force: None,
            free_depth: false,
            exclude: 0.0,
        }
    }
}

impl FitOptions {
    fn validate(&self) -> Result<(), CalibrationError> {
        let [lo, hi] = self.range;
        let bad = |name, value, why| Err(CalibrationError::InvalidOption { name, value, why });
        if !(lo.is_finite() && lo > -1.0) {
            return bad("range (low end)", lo, "must be finite and above -1");
        }
        if !(hi.is_finite() && hi < 0.5 && lo + 0.02 < hi) {
            return bad(
                "range (high end)",
                hi,
                "must be finite, below 0.5 and above the low end + 0.02",
            );
        }
        if self.scan < 3 {
            return bad("scan", self.scan as f64, "must be at least 3");
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad("tolerance", self.tolerance, "must be positive");
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return bad("confidence", self.confidence, "must lie in (0, 1)");
        }
        if !(self.exclude.is_finite() && self.exclude >= 0.0) {
            return bad("exclude", self.exclude, "must be a non-negative distance (m)");
        }
        if let Some(f) = self.force
            && !(f.is_finite() && f > 0.0)
        {
            return bad("force", f, "must be a positive force (N)");
        }
        Ok(())
    }

    fn parameters(&self) -> usize {
        1 + match self.align.scaling {
            Scaling::Free => 4,
            Scaling::Fixed => 3,
        } + usize::from(self.free_depth)
    }
}

/// One point of the curve RMS(ν).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CurvePoint {
    pub poisson: f64,
    pub rms: f64,
}

/// The model's squeeze at one ν.
#[derive(Debug, Clone, PartialEq)]
pub struct SqueezeState {
    /// ν of this state.
    pub poisson: f64,
    /// Δ of every node (2n), the still finger's node at rest.
    pub displacement: Vec<f64>,
    /// Contact force magnitude per unit Young's modulus (N/Pa), positive when pressing: the
    /// force is E times this.
    pub force_per_young: f64,
}

/// The fitted ν (and E) with residual, interval and the scanned curve.
#[derive(Debug, Clone, PartialEq)]
pub struct PoissonFit {
    /// ν̂.
    pub poisson: f64,
    /// RMS residual at ν̂ over the points used (model units).
    pub rms: f64,
    /// The alignment at ν̂ of the points used: transform, aligned points, residual vectors.
    pub comparison: Comparison,
    /// Indices of the measured points left out near the fingers ([`FitOptions::exclude`]).
    pub excluded: Vec<usize>,
    /// The fitted amplitude λ of the deformation (1 unless [`FitOptions::free_depth`]).
    pub depth_factor: f64,
    /// Confidence interval of ν (see the module docs), within the search range.
    pub interval: [f64; 2],
    /// Its confidence level.
    pub confidence: f64,
    /// Standard error of ν̂ (infinite when S has no positive curvature at ν̂).
    pub standard_error: f64,
    /// Noise estimate σ̂ = √(S_min / (N − p)) (model units).
    pub sigma: f64,
    /// S″(ν̂) (m² per unit ν²).
    pub curvature: f64,
    /// N: scalar residuals.
    pub observations: usize,
    /// p: fitted parameters (ν, the transform's, λ).
    pub parameters: usize,
    /// The model's force per unit E at ν̂ and the nominal depth (N/Pa).
    pub force_per_young: f64,
    /// E = F / (λ f₁(ν̂)) when a force was given and the fitted depth λ is positive (Pa).
    pub young: Option<f64>,
    /// E over the ν interval (Pa; the upper end infinite when λ vanishes inside it).
    pub young_interval: Option<[f64; 2]>,
    /// ν̂ lies at an end of the search range (the minimum may lie outside it).
    pub at_bound: bool,
    /// Every evaluated (ν, RMS), sorted by ν.
    pub curve: Vec<CurvePoint>,
    /// Number of model evaluations.
    pub evaluations: usize,
}

/// The model of a displacement-specified pure squeeze of a planar object for any ν, with the
/// set-up (pattern, symbolic factorization with the four finger DOFs prescribed) done once.
#[derive(Debug, Clone)]
pub struct SqueezeFit {
    mesh: Arc<TriMesh2d>,
    still: usize,
    moving: usize,
    rho: f64,
    thickness: f64,
    assembler: StiffnessAssembler,
    solver: ConstrainedSolver,
    /// Prescribed values in the order of the solver's fixed DOFs.
    values: Vec<f64>,
}

/// An evaluation of S(ν): the comparison, λ and the force per unit E.
struct Evaluation {
    comparison: Comparison,
    lambda: f64,
    force_per_young: f64,
}

/// What every evaluation of one fit shares: the points used, their partners by order, and
/// the start (the reference alignment).
struct Problem<'a> {
    measured: Vec<Point2<f64>>,
    keep_nodes: Vec<usize>,
    excluded: Vec<usize>,
    align: AlignOptions,
    lambda: f64,
    options: &'a FitOptions,
}

/// Evaluations of a fit: (ν, RMS) of each, and the best (ν, evaluation).
struct Tracker {
    curve: Vec<(f64, f64)>,
    best: Option<(f64, Evaluation)>,
}

impl SqueezeFit {
    /// Sets up the pure squeeze of relative depth ρ with the still finger on boundary node
    /// `still` and the moving one on `moving`, for a plate of thickness `thickness` (m; it
    /// only scales the force).
    pub fn new(
        mesh: Arc<TriMesh2d>,
        still: usize,
        moving: usize,
        rho: f64,
        thickness: f64,
    ) -> Result<Self, CalibrationError> {
        check_rho(rho)?;
        for v in [still, moving] {
            if v >= mesh.num_vertices() || mesh.boundary_position(v).is_none() {
                return Err(GraspError::NotOnBoundary { node: v }.into());
            }
        }
        if still == moving {
            return Err(GraspError::CoincidentFingers { node: still }.into());
        }
        let material = Material::new(1.0, 0.3, thickness, 0.0).map_err(crate::fem::FemError::from)?;
        let assembler = StiffnessAssembler::new(&*mesh)?;
        let k = assembler.assemble(&*mesh, &material)?;
        let mut fixed = [2 * still, 2 * still + 1, 2 * moving, 2 * moving + 1];
        fixed.sort_unstable();
        let solver = ConstrainedSolver::new(k, &fixed)?;
        let v = mesh.vertices();
        let d = (v[still] - v[moving]) * rho;
        let values = solver
            .fixed_dofs()
            .iter()
            .map(|&dof| if dof / 2 == moving { d[dof % 2] } else { 0.0 })
            .collect();
        Ok(Self {
            mesh,
            still,
            moving,
            rho,
            thickness,
            assembler,
            solver,
            values,
        })
    }

    /// As [`Self::new`] with the fingers snapped to the boundary nodes nearest to two points
    /// (as `softgrasp squeeze --at` does).
    pub fn at_points(
        mesh: Arc<TriMesh2d>,
        still: Point2<f64>,
        moving: Point2<f64>,
        rho: f64,
        thickness: f64,
    ) -> Result<Self, CalibrationError> {
        let s = snap_to_boundary(&mesh, still)?;
        let m = snap_to_boundary(&mesh, moving)?;
        Self::new(mesh, s, m, rho, thickness)
    }

    /// The mesh.
    pub fn mesh(&self) -> &Arc<TriMesh2d> {
        &self.mesh
    }

    /// The still and the moving finger's nodes.
    pub fn fingers(&self) -> (usize, usize) {
        (self.still, self.moving)
    }

    /// The relative depth ρ.
    pub fn rho(&self) -> f64 {
        self.rho
    }

    /// The squeeze at Poisson's ratio ν (E = 1 Pa; the shape does not depend on E): one
    /// numeric refactorization and one solve.
    pub fn solve(&mut self, nu: f64) -> Result<SqueezeState, CalibrationError> {
        let material = Material::new(1.0, nu, self.thickness, 0.0).map_err(crate::fem::FemError::from)?;
        let k = self.assembler.assemble(&*self.mesh, &material)?;
        self.solver.refactor(k)?;
        let n = self.mesh.num_vertices();
        let sol = self.solver.solve(&vec![0.0; 2 * n], &self.values)?;
        let v = self.mesh.vertices();
        let toward = (v[self.still] - v[self.moving]).normalize();
        let mut reaction = Vector2::zeros();
        for (&dof, &r) in self.solver.fixed_dofs().iter().zip(&sol.reactions) {
            if dof / 2 == self.moving {
                reaction[dof % 2] = r;
            }
        }
        Ok(SqueezeState {
            poisson: nu,
            displacement: sol.displacement,
            force_per_young: reaction.dot(&toward),
        })
    }

    /// The deformed boundary at ν (nominal depth).
    pub fn deformed_boundary(
        &mut self,
        nu: f64,
        outer_only: bool,
    ) -> Result<BoundaryCurves, CalibrationError> {
        let state = self.solve(nu)?;
        BoundaryCurves::deformed(&self.mesh, &state.displacement, outer_only)
    }

    /// The reference alignment (at ν = 0.3, or the middle of the range) with every point, and
    /// the points kept from it.
    fn problem<'a>(
        &mut self,
        measured: &[Point2<f64>],
        options: &'a FitOptions,
    ) -> Result<Problem<'a>, CalibrationError> {
        options.validate()?;
        check_measured(measured, min_points(&options.align, options.free_depth))?;
        let [lo, hi] = options.range;
        let nu_ref = if (lo..=hi).contains(&0.3) {
            0.3
        } else {
            0.5 * (lo + hi)
        };
        let state = self.solve(nu_ref)?;
        let outline = Outline::from_mesh(&self.mesh, &state.displacement, options.outer_only)?;
        let all: Vec<usize> = (0..outline.rest().len()).collect();
        let (c, lambda) = align(measured, &outline, &all, 1.0, options.free_depth, &options.align)?;
        let v = self.mesh.vertices();
        let u = &state.displacement;
        let contact = |k: usize| v[k] + Vector2::new(u[2 * k], u[2 * k + 1]) * lambda;
        let contacts = [contact(self.still), contact(self.moving)];
        let near = |p: &Point2<f64>| contacts.iter().any(|c| (p - c).norm() < options.exclude);
        let excluded: Vec<usize> = match options.align.correspondence {
            Correspondence::Closest => (0..measured.len()).filter(|&k| near(&c.aligned[k])).collect(),
            Correspondence::ByOrder => (0..measured.len()).filter(|&k| near(&c.partners[k])).collect(),
        };
        let kept: Vec<usize> = (0..measured.len())
            .filter(|k| excluded.binary_search(k).is_err())
            .collect();
        let points: Vec<Point2<f64>> = kept.iter().map(|&k| measured[k]).collect();
        check_measured(&points, min_points(&options.align, options.free_depth))?;
        Ok(Problem {
            measured: points,
            keep_nodes: match options.align.correspondence {
                Correspondence::Closest => all,
                Correspondence::ByOrder => kept,
            },
            excluded,
            align: AlignOptions {
                initial: Some(c.transform),
                ..options.align
            },
            lambda,
            options,
        })
    }

    fn evaluate(&mut self, nu: f64, problem: &Problem<'_>) -> Result<Evaluation, CalibrationError> {
        let state = self.solve(nu)?;
        let outline = Outline::from_mesh(&self.mesh, &state.displacement, problem.options.outer_only)?;
        let (comparison, lambda) = align(
            &problem.measured,
            &outline,
            &problem.keep_nodes,
            problem.lambda,
            problem.options.free_depth,
            &problem.align,
        )?;
        Ok(Evaluation {
            comparison,
            lambda,
            force_per_young: state.force_per_young,
        })
    }

    /// One evaluation of S(ν) for [`Self::fit`]: counted, cancellable, remembered.
    fn tracked(
        &mut self,
        nu: f64,
        problem: &Problem<'_>,
        progress: Option<&Progress>,
        track: &mut Tracker,
    ) -> Result<f64, CalibrationError> {
        if let Some(p) = progress {
            if p.is_cancelled() {
                return Err(CalibrationError::Cancelled);
            }
            p.done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        let e = self.evaluate(nu, problem)?;
        let s = e.comparison.sum_squares;
        track.curve.push((nu, e.comparison.rms));
        if track.best.as_ref().is_none_or(|b| s < b.1.comparison.sum_squares) {
            track.best = Some((nu, e));
        }
        Ok(s)
    }

    /// RMS(ν) at the given ν's, each alignment started from the one at the reference ν: the
    /// workbench's curve. Uses `options` as [`Self::fit`] does (exclusion, free depth).
    pub fn rms_curve(
        &mut self,
        measured: &[Point2<f64>],
        nus: &[f64],
        options: &FitOptions,
    ) -> Result<Vec<CurvePoint>, CalibrationError> {
        let problem = self.problem(measured, options)?;
        nus.iter()
            .map(|&nu| {
                let e = self.evaluate(nu, &problem)?;
                Ok(CurvePoint {
                    poisson: nu,
                    rms: e.comparison.rms,
                })
            })
            .collect()
    }

    /// The measured points aligned to the model at ν (after the reference alignment and the
    /// exclusion of `options`), with λ: what the workbench draws for a chosen ν.
    pub fn compare(
        &mut self,
        measured: &[Point2<f64>],
        nu: f64,
        options: &FitOptions,
    ) -> Result<(Comparison, f64), CalibrationError> {
        let problem = self.problem(measured, options)?;
        let e = self.evaluate(nu, &problem)?;
        Ok((e.comparison, e.lambda))
    }

    /// Fits ν to the measured points (see the module docs): a scan of the range, Brent's
    /// method on the best grid interval, the interval from the curvature of S; E from
    /// `options.force` when given. `progress` counts model evaluations and can cancel.
    pub fn fit(
        &mut self,
        measured: &[Point2<f64>],
        options: &FitOptions,
        progress: Option<&Progress>,
    ) -> Result<PoissonFit, CalibrationError> {
        const H: f64 = 0.01;
        let [lo, hi] = options.range;
        if let Some(p) = progress {
            p.start(options.scan + 40);
        }
        let problem = self.problem(measured, options)?;
        let mut track = Tracker {
            curve: Vec::new(),
            best: None,
        };
        let grid: Vec<f64> = (0..options.scan)
            .map(|k| lo + (hi - lo) * k as f64 / (options.scan - 1) as f64)
            .collect();
        let mut values = Vec::with_capacity(grid.len());
        for &nu in &grid {
            values.push(self.tracked(nu, &problem, progress, &mut track)?);
        }
        let k = (0..grid.len())
            .min_by(|&i, &j| values[i].total_cmp(&values[j]))
            .expect("the grid has points");
        let (a, b) = (grid[k.saturating_sub(1)], grid[(k + 1).min(grid.len() - 1)]);
        brent(
            |nu| self.tracked(nu, &problem, progress, &mut track),
            a,
            b,
            options.tolerance,
            100,
        )?;
        let nu_hat = track.best.as_ref().expect("evaluated").0;
        // Curvature of S at ν̂ by a central second difference (one-sided near an end).
        let (n0, n1, n2) = if nu_hat - H < lo {
            (nu_hat, nu_hat + H, nu_hat + 2.0 * H)
        } else if nu_hat + H > hi {
            (nu_hat - 2.0 * H, nu_hat - H, nu_hat)
        } else {
            (nu_hat - H, nu_hat, nu_hat + H)
        };
        let mut probe = Tracker {
            curve: Vec::new(),
            best: None,
        };
        let s0 = self.tracked(n0, &problem, progress, &mut probe)?;
        let s1 = self.tracked(n1, &problem, progress, &mut probe)?;
        let s2 = self.tracked(n2, &problem, progress, &mut probe)?;
        let curvature = (s0 - 2.0 * s1 + s2) / (H * H);
        let Tracker { mut curve, best } = track;
        curve.extend(probe.curve);
        let evaluations = curve.len();
        let (poisson, best) = best.expect("evaluated");
        let observations = match options.align.correspondence {
            Correspondence::Closest => problem.measured.len(),
            Correspondence::ByOrder => 2 * problem.measured.len(),
        };
        let parameters = options.parameters();
        let dof = observations.saturating_sub(parameters).max(1);
        let sigma = (best.comparison.sum_squares / dof as f64).sqrt();
        let standard_error = if curvature > 0.0 && curvature.is_finite() {
            (2.0 * sigma * sigma / curvature).sqrt()
        } else {
            f64::INFINITY
        };
        let t = student_t_quantile(0.5 * (1.0 + options.confidence), dof as f64);
        let interval = [
            (poisson - t * standard_error).max(lo),
            (poisson + t * standard_error).min(hi),
        ];
        // E = F / (λ f₁) needs a squeeze in the data: no E when the fitted depth is not positive.
        let depth_ok = best.lambda > 1e-9 && best.force_per_young > 0.0;
        let (young, young_interval) = match options.force {
            Some(f) if depth_ok => {
                let e_hat = f / (best.lambda * best.force_per_young);
                let (mut e_lo, mut e_hi) = (e_hat, e_hat);
                for nu in interval {
                    let e = self.evaluate(nu, &problem)?;
                    if e.lambda > 1e-9 && e.force_per_young > 0.0 {
                        let en = f / (e.lambda * e.force_per_young);
                        e_lo = e_lo.min(en);
                        e_hi = e_hi.max(en);
                    } else {
                        e_hi = f64::INFINITY;
                    }
                }
                (Some(e_hat), Some([e_lo, e_hi]))
            }
            _ => (None, None),
        };
        curve.sort_by(|a, b| a.0.total_cmp(&b.0));
        curve.dedup_by(|a, b| a.0 == b.0);
        let at_bound = poisson - lo <= 10.0 * options.tolerance || hi - poisson <= 10.0 * options.tolerance;
        Ok(PoissonFit {
            poisson,
            rms: best.comparison.rms,
            comparison: best.comparison,
            excluded: problem.excluded,
            depth_factor: best.lambda,
            interval,
            confidence: options.confidence,
            standard_error,
            sigma,
            curvature,
            observations,
            parameters,
            force_per_young: best.force_per_young,
            young,
            young_interval,
            at_bound,
            curve: curve
                .into_iter()
                .map(|(poisson, rms)| CurvePoint { poisson, rms })
                .collect(),
            evaluations,
        })
    }
}

/// Brent's minimisation of f on [a, b] (golden-section steps with parabolic interpolation;
/// Brent 1973, ch. 5), to an absolute tolerance `tol` in x. Returns (x, f(x)) of the best point.
fn brent(
    mut f: impl FnMut(f64) -> Result<f64, CalibrationError>,
    a: f64,
    b: f64,
    tol: f64,
    max_iterations: usize,
) -> Result<(f64, f64), CalibrationError> {
    const GOLD: f64 = 0.381_966_011_250_105_1; // (3 − √5)/2
    let (mut a, mut b) = (a.min(b), a.max(b));
    let mut x = a + GOLD * (b - a);
    let (mut w, mut v) = (x, x);
    let mut fx = f(x)?;
    let (mut fw, mut fv) = (fx, fx);
    let (mut d, mut e): (f64, f64) = (0.0, 0.0);
    for _ in 0..max_iterations {
        let m = 0.5 * (a + b);
        let tol1 = tol + 1e-12 * x.abs();
        let tol2 = 2.0 * tol1;
        if (x - m).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol1 {
            // Parabola through (v, fv), (w, fw), (x, fx).
            let r = (x - w) * (fx - fv);
            let q0 = (x - v) * (fx - fw);
            let mut p = (x - v) * q0 - (x - w) * r;
            let mut q = 2.0 * (q0 - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            let e_prev = e;
            if p.abs() < (0.5 * q * e_prev).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol1.copysign(m - x);
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= m { a - x } else { b - x };
            d = GOLD * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else {
            x + tol1.copysign(d)
        };
        let fu = f(u)?;
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv) = (w, fw);
            (w, fw) = (x, fx);
            (x, fx) = (u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv) = (w, fw);
                (w, fw) = (u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    Ok((x, fx))
}

/// The standard normal quantile Φ⁻¹(p) (Acklam's rational approximation, relative error
/// below 1.2e-9), for 0 < p < 1.
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const LOW: f64 = 0.02425;
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p <= 1.0 - LOW {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    }
}

/// The quantile of Student's t distribution with `dof` degrees of freedom at probability p:
/// exact for 1 and 2 degrees of freedom, otherwise the Cornish–Fisher expansion about the
/// normal quantile (Abramowitz & Stegun 26.7.5, four terms; error below 1e-3 from 4 degrees
/// of freedom at p = 0.975, and shrinking as dof⁻⁵).
pub fn student_t_quantile(p: f64, dof: f64) -> f64 {
    if dof <= 1.0 {
        return (std::f64::consts::PI * (p - 0.5)).tan();
    }
    if dof <= 2.0 {
        return (2.0 * p - 1.0) / (2.0 * p * (1.0 - p)).sqrt();
    }
    let z = normal_quantile(p);
    let (z2, n) = (z * z, dof);
    let g1 = z * (z2 + 1.0) / 4.0;
    let g2 = z * ((5.0 * z2 + 16.0) * z2 + 3.0) / 96.0;
    let g3 = z * (((3.0 * z2 + 19.0) * z2 + 17.0) * z2 - 15.0) / 384.0;
    let g4 = z * ((((79.0 * z2 + 776.0) * z2 + 1482.0) * z2 - 1920.0) * z2 - 945.0) / 92160.0;
    z + g1 / n + g2 / (n * n) + g3 / (n * n * n) + g4 / (n * n * n * n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_workbench_can_fit_on_a_background_thread() {
        fn send<T: Send + 'static>() {}
        send::<SqueezeFit>();
        send::<BoundaryCurves>();
        send::<PoissonFit>();
    }

    #[test]
    fn quantiles_match_the_tables() {
        assert!((normal_quantile(0.975) - 1.959_963_985).abs() < 1e-8);
        assert!((normal_quantile(0.005) + 2.575_829_304).abs() < 1e-8);
        // Student t, p = 0.975 (tables): dof 1, 2, 4, 5, 10, 30.
        for (dof, want) in [
            (1.0, 12.706_204_74),
            (2.0, 4.302_652_73),
            (4.0, 2.776_445_11),
            (5.0, 2.570_581_84),
            (10.0, 2.228_138_85),
            (30.0, 2.042_272_46),
        ] {
            let got = student_t_quantile(0.975, dof);
            assert!((got - want).abs() < 1e-3, "dof {dof}: {got} vs {want}");
        }
    }

    #[test]
    fn brent_finds_a_minimum_to_tolerance() {
        let mut calls = 0;
        let (x, _) = brent(
            |x| {
                calls += 1;
                Ok((x - 0.123).powi(2) * (1.0 + x * x) + 2.0)
            },
            -1.0,
            0.5,
            1e-8,
            100,
        )
        .unwrap();
        assert!((x - 0.123).abs() < 1e-7, "{x}");
        assert!(calls < 40, "{calls} calls");
        // At an end of the interval.
        let (x, _) = brent(Ok, 0.0, 1.0, 1e-8, 100).unwrap();
        assert!(x < 1e-7);
    }
}
