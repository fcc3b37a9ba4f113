//! The ring lift problem of §8.2: a thin ring resting on a frictionless table at p1, p2, two
//! fingers at p3, p4 without slip, finger displacement Ψ = (ψ3x, ψ3y, ψ4x, ψ4y) from the rest
//! pose. Everything the planner needs is a polynomial in Ψ:
//!
//! - finger forces f_i = R_i Ψ (8.35), R_i the rows of C1 (at rest the fingers only touch);
//! - unnormalised inward normals n_i + L_i Ψ (8.34), from the neighbours' displacements;
//! - support forces F_S = C2 Ψ + J (8.38), J the resting support forces;
//! - the cone constraints (8.36) f·N ≥ 0 and (8.37) (f·N)² ≥ |f|²|N|² / (1 + (κμ)²);
//! - the finger work W = ½ ΨᵀC1Ψ.
//!
//! Restricted to a segment Ψ(t) = a + t(b − a), (8.36) is a quadratic and (8.37) a quartic in t,
//! checked exactly on [0, 1] with [`Poly`]. While the fingers move we also keep both support
//! forces non-negative (the table can only push; a path that pulls on it is not executable);
//! this linear constraint is ours, not the thesis's, and can be switched off.

use nalgebra::{Matrix2x4, Matrix4, SymmetricEigen, Vector2, Vector3, Vector4};

use super::PlanError;
use super::poly::{Poly, intersect_intervals};
use crate::lift::LiftSetup;
use crate::solve::SparsePseudoInverse;
use crate::thin_ring::Ring;

/// Friction and safety parameters of the lift problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingLiftParams {
    /// Coefficient of friction μ ≥ 0 at the fingers.
    pub mu: f64,
    /// Safety factor κ ∈ (0, 1] of (8.33): the usable cone half-angle is atan(κμ).
    pub kappa: f64,
    /// Keep both support forces ≥ 0 along the path (ours; see the module notes).
    pub keep_supports: bool,
    /// Relative slack of the constraint checks (cos² of the cone, support force over |J|).
    pub tolerance: f64,
}

impl Default for RingLiftParams {
    fn default() -> Self {
        Self {
            mu: 0.8,
            kappa: 1.0,
            keep_supports: true,
            tolerance: 1e-9,
        }
    }
}

/// The minimum-work lift state (§8.2.4).
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    /// Ψ* = Ψc + β* V2.
    pub psi: Vector4<f64>,
    pub beta: f64,
    /// Finger work ½ Ψ*ᵀ C1 Ψ* (J).
    pub work: f64,
    /// Minimum-norm lift state Ψc = −C2ᵀ(C2C2ᵀ)⁻¹J and the null direction V2 (unit, ⊥ V1).
    pub psi_c: Vector4<f64>,
    pub v2: Vector4<f64>,
    /// W(β) = w0 + w1 β + w2 β² (8.40).
    pub work_coeffs: [f64; 3],
    /// The β minimising W without constraints.
    pub unconstrained_beta: f64,
    /// The feasible β intervals from (8.41)–(8.42), increasing.
    pub feasible: Vec<(f64, f64)>,
}

/// The ring lift problem with its constant matrices.
#[derive(Debug, Clone)]
pub struct RingLift {
    pub ring: Ring,
    pub setup: LiftSetup,
    /// Boundary neighbours (previous, next) of p3 and p4.
    pub neighbours: [[usize; 2]; 2],
    pub params: RingLiftParams,
    r: [Matrix2x4<f64>; 2],
    n0: [Vector2<f64>; 2],
    l: [Matrix2x4<f64>; 2],
    c1: Matrix4<f64>,
    c2: Matrix2x4<f64>,
    j: Vector2<f64>,
}

/// Rotation by +90°: turns the counter-clockwise tangent into the inward normal.
fn perp(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

impl RingLift {
    /// Sets up a ring with supports `nodes[0..2]` and fingers `nodes[2..4]` under `gravity`.
    pub fn new(
        ring: Ring,
        nodes: [usize; 4],
        gravity: Vector2<f64>,
        params: RingLiftParams,
    ) -> Result<Self, PlanError> {
        check_params(&params)?;
        let n = ring.len();
        let pinv = SparsePseudoInverse::new(ring.stiffness(), ring.nodes())?;
        let g = ring.gravity_loads(gravity);
        let setup = LiftSetup::new(&pinv, ring.nodes(), &g, nodes)?;
        let neighbours = [nodes[2], nodes[3]].map(|k| [(k + n - 1) % n, (k + 1) % n]);
        let (c1, c2, _) = setup.blocks();
        let r = [0, 1].map(|i| Matrix2x4::from_fn(|a, b| c1[(2 * i + a, b)]));
        // δ(Ψ) is affine: the neighbours' displacement at Ψ = 0 and along each unit Ψ.
        let u0 = setup.displacement(&Vector4::zeros());
        let cols: Vec<Vec<f64>> = (0..4)
            .map(|k| setup.displacement(&Vector4::from_fn(|i, _| if i == k { 1.0 } else { 0.0 })))
            .collect();
        let p = ring.nodes();
        let disp = |u: &[f64], k: usize| Vector2::new(u[2 * k], u[2 * k + 1]);
        let n0 = neighbours.map(|[a, b]| perp((p[b] + disp(&u0, b)) - (p[a] + disp(&u0, a))));
        let l = neighbours.map(|[a, b]| {
            let mut m = Matrix2x4::zeros();
            for (k, u) in cols.iter().enumerate() {
                let d = perp((disp(u, b) - disp(&u0, b)) - (disp(u, a) - disp(&u0, a)));
                m[(0, k)] = d.x;
                m[(1, k)] = d.y;
            }
            m
        });
        Ok(Self {
            j: setup.rest_support,
            ring,
            setup,
            neighbours,
            params,
            r,
            n0,
            l,
            c1,
            c2,
        })
    }

    /// The §8.4 ellipse (axes 0.164 × 0.118, thickness 1.8 mm, width 12 mm, density 10³,
    /// E = 5×10⁷) with `n` nodes (a multiple of 8) placed symmetrically about the vertical axis,
    /// node 0 at the bottom; supports at the two nodes beside the bottom, fingers at the
    /// node of parametric angle `finger_angle_deg` (of the ellipse (a cos t, b sin t); the polar
    /// angle is atan(b/a · tan t)) below the horizontal on the right (p3) and left (p4).
    pub fn section_8_4(n: usize, finger_angle_deg: f64, params: RingLiftParams) -> Result<Self, PlanError> {
        let ring = section_8_4_ring(n)?;
        let step = 360.0 / n as f64;
        let k3 = ((90.0 - finger_angle_deg) / step).round() as isize;
        let k4 = n as isize - k3;
        if k3 <= 1 || k4 as usize >= n - 1 || k3 >= k4 {
            return Err(PlanError::InvalidParameter {
                name: "finger angle",
                value: finger_angle_deg,
            });
        }
        Self::new(
            ring,
            [n - 1, 1, k3 as usize, k4 as usize],
            Vector2::new(0.0, -9.81),
            params,
        )
    }

    /// Finger forces f3, f4 (8.35).
    pub fn finger_forces(&self, psi: &Vector4<f64>) -> [Vector2<f64>; 2] {
        [0, 1].map(|i| self.r[i] * psi)
    }

    /// Support forces (f1y, f2y) while both supports touch the table.
    pub fn support_forces(&self, psi: &Vector4<f64>) -> Vector2<f64> {
        self.c2 * psi + self.j
    }

    /// Unnormalised inward normals at p3, p4 on the deformed ring (8.34).
    pub fn normals(&self, psi: &Vector4<f64>) -> [Vector2<f64>; 2] {
        [0, 1].map(|i| self.n0[i] + self.l[i] * psi)
    }

    /// The half-angle of the usable cone, atan(κμ).
    pub fn half_angle(&self) -> f64 {
        (self.params.kappa * self.params.mu).atan()
    }

    /// Signed angles from the inward normal to each finger force (0 where the force vanishes).
    pub fn force_angles(&self, psi: &Vector4<f64>) -> [f64; 2] {
        let f = self.finger_forces(psi);
        let n = self.normals(psi);
        [0, 1].map(|i| {
            if f[i].norm_squared() == 0.0 {
                0.0
            } else {
                n[i].perp(&f[i]).atan2(n[i].dot(&f[i]))
            }
        })
    }

    /// |angle| / atan(κμ) for each finger: (8.33) holds while both are ≤ 1.
    pub fn cone_ratios(&self, psi: &Vector4<f64>) -> [f64; 2] {
        let half = self.half_angle();
        self.force_angles(psi).map(|a| ratio(a, half))
    }

    /// The same ratios evaluated from the full deformed ring (the displacement of every node,
    /// (8.4)) rather than from the polynomial form: an independent check.
    pub fn direct_cone_ratios(&self, psi: &Vector4<f64>) -> [f64; 2] {
        let u = self.setup.displacement(psi);
        let p = self.ring.nodes();
        let at = |k: usize| p[k] + Vector2::new(u[2 * k], u[2 * k + 1]);
        let f = self.finger_forces(psi);
        let half = self.half_angle();
        [0, 1].map(|i| {
            let [a, b] = self.neighbours[i];
            let n = perp(at(b) - at(a));
            if f[i].norm_squared() == 0.0 {
                0.0
            } else {
                ratio(n.perp(&f[i]).atan2(n.dot(&f[i])), half)
            }
        })
    }

    /// Finger work ½ ΨᵀC1Ψ (the system is conservative, so it depends on the end state only).
    pub fn work(&self, psi: &Vector4<f64>) -> f64 {
        0.5 * psi.dot(&(self.c1 * psi))
    }

    /// Reduced coordinates (x-translation removed): Ψ = B q with the orthonormal basis
    /// (1, 0, −1, 0)/√2, (0, 1, 0, 0), (0, 0, 0, 1).
    pub fn expand(q: &Vector3<f64>) -> Vector4<f64> {
        let s = q.x * std::f64::consts::FRAC_1_SQRT_2;
        Vector4::new(s, q.y, -s, q.z)
    }

    /// The reduced coordinates of Ψ (its x-translation component dropped).
    pub fn reduce(psi: &Vector4<f64>) -> Vector3<f64> {
        Vector3::new((psi.x - psi.z) * std::f64::consts::FRAC_1_SQRT_2, psi.y, psi.w)
    }

    /// The constraints along Ψ(t) = a + t (b − a) as polynomials in t, each required ≥ 0:
    /// per finger (8.36) and (8.37) (with the relative slack `tolerance` on cos²), then the
    /// two support forces if `keep_supports`.
    pub fn constraint_polys(&self, a: &Vector4<f64>, b: &Vector4<f64>, supports: bool) -> Vec<Poly> {
        self.constraint_polys_with_slack(a, b, supports, self.params.tolerance)
    }

    /// [`Self::constraint_polys`] with the relative slack `slack` on cos² (negative: stricter).
    fn constraint_polys_with_slack(
        &self,
        a: &Vector4<f64>,
        b: &Vector4<f64>,
        supports: bool,
        slack: f64,
    ) -> Vec<Poly> {
        let d = b - a;
        let c2 = (1.0 - slack) / (1.0 + (self.params.kappa * self.params.mu).powi(2));
        let mut out = Vec::with_capacity(6);
        for i in 0..2 {
            let (fa, fd) = (self.r[i] * a, self.r[i] * d);
            let (na, nd) = (self.n0[i] + self.l[i] * a, self.l[i] * d);
            let dot = Poly::new(&[fa.dot(&na), fa.dot(&nd) + fd.dot(&na), fd.dot(&nd)]);
            let ff = Poly::new(&[fa.dot(&fa), 2.0 * fa.dot(&fd), fd.dot(&fd)]);
            let nn = Poly::new(&[na.dot(&na), 2.0 * na.dot(&nd), nd.dot(&nd)]);
            let cone = dot.mul(&dot).add(&ff.mul(&nn).scale(-c2));
            out.push(dot);
            out.push(cone);
        }
        if supports {
            let (sa, sd) = (self.support_forces(a), self.c2 * d);
            let slack = self.params.tolerance * self.j.norm();
            for k in 0..2 {
                out.push(Poly::new(&[sa[k] + slack, sd[k]]));
            }
        }
        out
    }

    /// The first t ∈ [0, 1] at which the segment from `a` to `b` leaves the feasible set
    /// (None: the whole segment is feasible). Exact up to the polynomial root accuracy.
    pub fn first_violation(&self, a: &Vector4<f64>, b: &Vector4<f64>) -> Option<f64> {
        self.constraint_polys(a, b, self.params.keep_supports)
            .iter()
            .filter_map(|p| p.first_negative(0.0, 1.0))
            .min_by(f64::total_cmp)
    }

    /// The sub-intervals of t ∈ [0, 1] on which the point a + t (b − a) satisfies every
    /// constraint (not the segment up to it: the set a straight motion would pass through).
    pub fn feasible_intervals(&self, a: &Vector4<f64>, b: &Vector4<f64>) -> Vec<(f64, f64)> {
        self.constraint_polys(a, b, self.params.keep_supports)
            .iter()
            .fold(vec![(0.0, 1.0)], |acc, p| {
                intersect_intervals(&acc, &p.nonnegative_intervals(0.0, 1.0))
            })
    }

    /// Whether Ψ satisfies every constraint.
    pub fn is_feasible(&self, psi: &Vector4<f64>) -> bool {
        self.constraint_polys(psi, psi, self.params.keep_supports)
            .iter()
            .all(|p| p.eval(0.0) >= 0.0)
    }

    /// The minimum-work lift state (§8.2.4): on the line Ψc + βV2 where both support forces
    /// vanish (8.38)–(8.39), minimise W(β) (8.40) subject to (8.41)–(8.42) for both fingers.
    /// The feasible β set is found from the real roots of those polynomials over the whole
    /// real line (inside Cauchy's root bound).
    pub fn goal(&self) -> Result<Goal, PlanError> {
        let c2 = self.c2;
        let gram = c2 * c2.transpose();
        let inv = gram.try_inverse().ok_or(PlanError::RankDeficientC2)?;
        let psi_c = -(c2.transpose() * (inv * self.j));
        // Null space of C2: the two smallest eigenvectors of C2ᵀC2; remove V1 (Gram–Schmidt).
        let eig = SymmetricEigen::new(c2.transpose() * c2);
        let mut idx = [0usize, 1, 2, 3];
        idx.sort_by(|&a, &b| eig.eigenvalues[a].abs().total_cmp(&eig.eigenvalues[b].abs()));
        let v1 = Vector4::new(1.0, 0.0, 1.0, 0.0) / 2f64.sqrt();
        let v2 = [idx[0], idx[1]]
            .iter()
            .map(|&k| {
                let v: Vector4<f64> = eig.eigenvectors.column(k).into_owned();
                v - v1 * v1.dot(&v)
            })
            .max_by(|a, b| a.norm().total_cmp(&b.norm()))
            .map(|v| v.normalize())
            .ok_or(PlanError::RankDeficientC2)?;
        let v2 = if v2.y + v2.w < 0.0 { -v2 } else { v2 };
        let w0 = self.work(&psi_c);
        let w1 = psi_c.dot(&(self.c1 * v2));
        let w2 = self.work(&v2);
        let unconstrained_beta = -w1 / (2.0 * w2);
        // Constraint polynomials in β (the segment from Ψc to Ψc + V2, extended to the line),
        // with the slack reversed: the goal lies just inside the cones, so that paths checked
        // with the normal slack reach it robustly.
        let polys = self.constraint_polys_with_slack(&psi_c, &(psi_c + v2), false, -self.params.tolerance);
        let bound = polys.iter().map(Poly::root_bound).fold(1.0, f64::max) + unconstrained_beta.abs();
        let mut feasible = vec![(-bound, bound)];
        for p in &polys {
            feasible = intersect_intervals(&feasible, &p.nonnegative_intervals(-bound, bound));
        }
        let wf = |b: f64| w0 + w1 * b + w2 * b * b;
        let beta = feasible
            .iter()
            .map(|&(lo, hi)| unconstrained_beta.clamp(lo, hi))
            .min_by(|a, b| wf(*a).total_cmp(&wf(*b)))
            .ok_or(PlanError::NoLiftState {
                mu: self.params.mu,
                kappa: self.params.kappa,
            })?;
        let psi = psi_c + v2 * beta;
        Ok(Goal {
            psi,
            beta,
            work: self.work(&psi),
            psi_c,
            v2,
            work_coeffs: [w0, w1, w2],
            unconstrained_beta,
            feasible,
        })
    }
}

/// |angle| over the half-angle; without friction (half = 0) 0 on the normal and ∞ off it.
fn ratio(angle: f64, half: f64) -> f64 {
    if half > 0.0 {
        angle.abs() / half
    } else if angle == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}

/// The §8.4 ellipse ring with `n` nodes, node 0 at the bottom, symmetric about the y axis.
pub fn section_8_4_ring(n: usize) -> Result<Ring, PlanError> {
    if n < 16 || !n.is_multiple_of(8) {
        return Err(PlanError::InvalidParameter {
            name: "ring nodes (a multiple of 8, at least 16)",
            value: n as f64,
        });
    }
    let nodes = (0..n)
        .map(|k| -std::f64::consts::FRAC_PI_2 + std::f64::consts::TAU * k as f64 / n as f64)
        .map(|t| nalgebra::Point2::new(0.082 * t.cos(), 0.059 * t.sin()))
        .collect();
    Ok(Ring::new(nodes, 1.8e-3, 0.012, 5e7, 1e3)?)
}

fn check_params(p: &RingLiftParams) -> Result<(), PlanError> {
    let bad = |name: &'static str, value: f64| Err(PlanError::InvalidParameter { name, value });
    if !(p.mu.is_finite() && p.mu >= 0.0) {
        return bad("mu (must be finite and ≥ 0)", p.mu);
    }
    if !(p.kappa > 0.0 && p.kappa <= 1.0) {
        return bad("kappa (must be in (0, 1])", p.kappa);
    }
    // A positive slack: the goal sits on the lift line and often on a cone edge, where
    // round-off alone would otherwise make it infeasible.
    if !(p.tolerance > 0.0 && p.tolerance < 1e-3) {
        return bad("tolerance (must be in (0, 1e-3))", p.tolerance);
    }
    Ok(())
}
