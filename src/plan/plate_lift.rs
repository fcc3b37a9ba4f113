//! Planning the lift of a solid 2D object (§8.3).
//!
//! The object sits on a frictionless table at its lowest node under gravity; two round
//! fingertips grip it in area contact. The fingers move in the plane of two basis vectors of Ψ
//! (8.44): squeeze **s** (toward each other) and lift **l** (both up); Φ = (s, l).
//!
//! Following §8.3.2–8.3.3:
//! 1. the contact region is estimated by the event-driven squeeze of Chapter 5
//!    ([`crate::contact2d::AreaSqueeze`], gravity-free) to a depth;
//! 2. with that contact set sticking, everything is linear in Φ: the contact nodes move with
//!    their fingers, the reduced stiffness (8.6)–(8.7) over the contact DOFs and the table DOF
//!    gives every contact force and the table force f_low; the object is lifted where
//!    f_low(Φ) = 0, a line in Φ (8.47);
//! 3. each finger's force resultant in the contact frames, F_a = Σ R_i F_i, must stay in its
//!    cone, |F_ax| ≤ κμ F_ay and F_ay ≥ 0 ((8.50)–(8.51), κμ in place of the thesis's 1);
//! 4. the goal minimises the potential energy ½ΔᵀKΔ − GᵀΔ (8.52) on the lift line subject to
//!    those constraints; the RRT of [`super::rrt`] plans in Φ with the same constraints (and
//!    f_low ≥ 0: the table only pushes), checked exactly along segments (they are linear and
//!    quadratic polynomials);
//! 5. the squeeze depth of the goal gives a new contact estimate; repeat until the contact
//!    set stays the same between two estimates.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Vector2, Vector4};
use rand::RngExt;

use super::poly::{Poly, intersect_intervals};
use super::rrt::{ConfigurationSpace, RrtParams, Tree, rrt_connect, shortcut};
use super::{PlanError, PlanRng};
use crate::contact2d::{AreaSqueeze, AreaSqueezeParams, AreaState};
use crate::fem::{Material, assemble_stiffness, gravity_loads};
use crate::grasp::{EngineKind, SqueezeSolver};
use crate::lift::ReducedStiffness;
use crate::mesh::TriMesh2d;
use crate::solve::SparsePseudoInverse;
use crate::task::Progress;

/// Settings of a solid lift.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolidLiftParams {
    /// Boundary nodes under finger 1 and finger 2.
    pub fingers: [usize; 2],
    /// Fingertip radius (m).
    pub radius: f64,
    /// Friction coefficient and safety factor (cone half-angle atan(κμ)).
    pub mu: f64,
    pub kappa: f64,
    /// Squeeze depth of the first contact estimate (m).
    pub depth: f64,
    /// Contact estimates before giving up on a stable contact set.
    pub max_rounds: usize,
    /// Relative slack of the constraint checks.
    pub tolerance: f64,
}

/// One contact estimate: the linear lift model for a sticking contact set.
#[derive(Debug, Clone)]
pub struct SolidLift {
    /// Contact nodes and their finger (1 or 2).
    pub contacts: Vec<(usize, u8)>,
    /// Unit contact normals (from the tip centre through the node: into the object).
    pub normals: Vec<Vector2<f64>>,
    /// The lowest node (on the table).
    pub low: usize,
    /// Squeeze depth of this estimate.
    pub depth: f64,
    /// Squeeze and lift directions in Ψ (8.44), unit vectors.
    pub s_dir: Vector4<f64>,
    pub l_dir: Vector4<f64>,
    mu: f64,
    kappa: f64,
    tolerance: f64,
    reduced: ReducedStiffness,
    /// Δ̄ at Φ = 0 and ∂Δ̄/∂Φ.
    base: DVector<f64>,
    a: DMatrix<f64>,
    k: Arc<faer::sparse::SparseColMat<usize, f64>>,
    gravity: Arc<Vec<f64>>,
    weight: f64,
}

impl SolidLift {
    /// Contact forces (one per contact) and the table force at Φ.
    pub fn forces(&self, phi: &Vector2<f64>) -> (Vec<Vector2<f64>>, f64) {
        let f = self.reduced.forces(&(&self.base + &self.a * phi));
        let m = self.contacts.len();
        (
            (0..m).map(|i| Vector2::new(f[2 * i], f[2 * i + 1])).collect(),
            f[2 * m],
        )
    }

    /// The specified DOFs (contact nodes' x, y, then the table node's y) and their
    /// displacements at Φ.
    pub fn specified(&self, phi: &Vector2<f64>) -> (&[usize], DVector<f64>) {
        (&self.reduced.dofs, &self.base + &self.a * phi)
    }

    /// The usable cone half-angle atan(κμ).
    pub fn half_angle(&self) -> f64 {
        (self.kappa * self.mu).atan()
    }

    /// The object's weight (N).
    pub fn weight(&self) -> f64 {
        self.weight
    }

    /// Finger displacement Ψ = s **s** + l **l**.
    pub fn psi(&self, phi: &Vector2<f64>) -> Vector4<f64> {
        self.s_dir * phi.x + self.l_dir * phi.y
    }

    /// Each finger's resultant in the contact frames (tangential, normal), F_a = Σ R_i F_i.
    pub fn resultants(&self, phi: &Vector2<f64>) -> [Vector2<f64>; 2] {
        let (f, _) = self.forces(phi);
        let mut out = [Vector2::zeros(); 2];
        for ((&(_, finger), n), fi) in self.contacts.iter().zip(&self.normals).zip(&f) {
            out[(finger - 1) as usize] += Vector2::new(n.y * fi.x - n.x * fi.y, n.dot(fi));
        }
        out
    }

    /// |angle of F_a from the normal| / atan(κμ) per finger (≤ 1 inside the cone).
    pub fn cone_ratios(&self, phi: &Vector2<f64>) -> [f64; 2] {
        let half = (self.kappa * self.mu).atan();
        self.resultants(phi).map(|r| r.x.abs().atan2(r.y) / half)
    }

    /// Every node's displacement at Φ (8.4).
    pub fn displacement(&self, phi: &Vector2<f64>) -> Vec<f64> {
        self.reduced.displacement(&(&self.base + &self.a * phi))
    }

    /// Potential energy ½ΔᵀKΔ − GᵀΔ at Φ (8.52).
    pub fn energy(&self, phi: &Vector2<f64>) -> f64 {
        let u = self.displacement(phi);
        let k = self.k.as_ref();
        let (cp, ri, val) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val());
        let mut e = 0.0;
        for j in 0..u.len() {
            for p in cp[j]..cp[j + 1] {
                e += 0.5 * u[ri[p]] * val[p] * u[j];
            }
        }
        e - self.gravity.iter().zip(&u).map(|(g, x)| g * x).sum::<f64>()
    }

    /// Constraints along Φ(t) = a + t (b − a), each ≥ 0: per finger (8.50) and (8.51), then
    /// the table force if `table`.
    fn constraint_polys(&self, a: &Vector2<f64>, b: &Vector2<f64>, table: bool, slack: f64) -> Vec<Poly> {
        let (ra, rb) = (self.resultants(a), self.resultants(b));
        let k2 = (self.kappa * self.mu).powi(2) * (1.0 + slack);
        let mut out = Vec::new();
        for i in 0..2 {
            let x = Poly::new(&[ra[i].x, rb[i].x - ra[i].x]);
            let y = Poly::new(&[ra[i].y, rb[i].y - ra[i].y]);
            out.push(y.mul(&y).scale(k2).add(&x.mul(&x).scale(-1.0)));
            out.push(y);
        }
        if table {
            let (fa, fb) = (self.forces(a).1, self.forces(b).1);
            out.push(Poly::new(&[fa + slack * self.weight, fb - fa]));
        }
        out
    }

    /// The first t ∈ [0, 1] where the segment a → b leaves the constraints.
    pub fn first_violation(&self, a: &Vector2<f64>, b: &Vector2<f64>) -> Option<f64> {
        self.constraint_polys(a, b, true, self.tolerance)
            .iter()
            .filter_map(|p| p.first_negative(0.0, 1.0))
            .min_by(f64::total_cmp)
    }

    /// The minimum-energy lift state: on f_low(Φ) = 0, minimise (8.52) subject to (8.50)–(8.51).
    pub fn goal(&self) -> Result<Vector2<f64>, PlanError> {
        let f0 = self.forces(&Vector2::zeros()).1;
        let g = Vector2::new(
            self.forces(&Vector2::x()).1 - f0,
            self.forces(&Vector2::y()).1 - f0,
        );
        if g.norm() == 0.0 {
            return Err(PlanError::NoLiftState {
                mu: self.mu,
                kappa: self.kappa,
            });
        }
        let p0 = -g * (f0 / g.norm_squared());
        let w = Vector2::new(-g.y, g.x) / g.norm();
        // E(t) on the line is quadratic: three values fix it.
        let (em, e0, ep) = (self.energy(&(p0 - w)), self.energy(&p0), self.energy(&(p0 + w)));
        let (e1, e2) = (0.5 * (ep - em), 0.5 * (ep + em) - e0);
        // The energy must grow along the line (K is positive definite on deformations).
        if e2.is_nan() || e2 <= 0.0 {
            return Err(PlanError::NoLiftState {
                mu: self.mu,
                kappa: self.kappa,
            });
        }
        let free = -e1 / (2.0 * e2);
        let polys = self.constraint_polys(&p0, &(p0 + w), false, -self.tolerance);
        // Every root and the unconstrained minimum lie inside ±bound.
        let bound = polys.iter().map(Poly::root_bound).fold(1.0, f64::max) + free.abs();
        let feasible = polys.iter().fold(vec![(-bound, bound)], |acc, p| {
            intersect_intervals(&acc, &p.nonnegative_intervals(-bound, bound))
        });
        let energy = |t: f64| e0 + e1 * t + e2 * t * t;
        let t = feasible
            .iter()
            .map(|&(lo, hi)| free.clamp(lo, hi))
            .min_by(|a, b| energy(*a).total_cmp(&energy(*b)))
            .ok_or(PlanError::NoLiftState {
                mu: self.mu,
                kappa: self.kappa,
            })?;
        Ok(p0 + w * t)
    }
}

/// One round of §8.3.3: the contact estimate and the goal it gives.
#[derive(Debug, Clone, PartialEq)]
pub struct SolidRound {
    pub depth: f64,
    /// Contact nodes of finger 1 and finger 2.
    pub contacts: [Vec<usize>; 2],
    pub goal: Vector2<f64>,
}

/// A planned lift of a solid.
#[derive(Debug, Clone)]
pub struct SolidPlan {
    pub lift: SolidLift,
    pub rounds: Vec<SolidRound>,
    /// Goal Φ* = (s, l) and Ψ*.
    pub goal: Vector2<f64>,
    pub goal_psi: Vector4<f64>,
    pub raw_path: Vec<Vector2<f64>>,
    pub path: Vec<Vector2<f64>>,
    /// Finger work: the potential energy at the goal minus at the start (J).
    pub work: f64,
    pub straight_failure_fraction: Option<f64>,
    pub trees: [Tree; 2],
    pub iterations: usize,
    /// Whether the §8.3.3 contact estimates converged (the last round repeated the previous
    /// round's contact set); `false` when the loop stopped at
    /// [`SolidLiftParams::max_rounds`] or at a non-positive goal squeeze, and the plan rests on
    /// the last estimate.
    pub contacts_converged: bool,
}

/// The solid planning problem: the mesh, its stiffness and gravity, and the two engines.
pub struct SolidProblem {
    pub mesh: Arc<TriMesh2d>,
    pub material: Material,
    pub params: SolidLiftParams,
    solver: SqueezeSolver,
    pinv: SparsePseudoInverse,
    k: Arc<faer::sparse::SparseColMat<usize, f64>>,
    gravity: Arc<Vec<f64>>,
    low: usize,
}

impl SolidProblem {
    /// Factorizes the object once (compliance engine for the squeeze, K⁺ for the lift model).
    pub fn new(
        mesh: Arc<TriMesh2d>,
        material: &Material,
        params: SolidLiftParams,
    ) -> Result<Self, PlanError> {
        let bad = |name, value| Err(PlanError::InvalidParameter { name, value });
        if !(params.mu.is_finite() && params.mu > 0.0) {
            return bad("mu (must be positive)", params.mu);
        }
        if !(params.kappa > 0.0 && params.kappa <= 1.0) {
            return bad("kappa (must be in (0, 1])", params.kappa);
        }
        if !(params.depth.is_finite() && params.depth > 0.0) {
            return bad("depth (must be positive)", params.depth);
        }
        if !(params.tolerance > 0.0 && params.tolerance < 1e-3) {
            return bad("tolerance (must be in (0, 1e-3))", params.tolerance);
        }
        if !(params.radius.is_finite() && params.radius > 0.0) {
            return bad("radius (must be positive)", params.radius);
        }
        if material.density.is_nan() || material.density <= 0.0 {
            return bad("density (a lift needs weight)", material.density);
        }
        let solver = SqueezeSolver::new(mesh.clone(), material, EngineKind::Compliance)?;
        let k = assemble_stiffness(&*mesh, material)?;
        let pinv = SparsePseudoInverse::new(k.clone(), mesh.vertices())?;
        let gravity = gravity_loads(&*mesh, material, Vector2::new(0.0, -9.81))?;
        // The lowest boundary node; among equally low ones the one nearest the middle.
        let v = mesh.vertices();
        let cx = v.iter().map(|p| p.x).sum::<f64>() / v.len() as f64;
        let ymin = v.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
        let size = v.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max) - ymin;
        let low = (0..v.len())
            .filter(|&k| mesh.boundary_position(k).is_some() && v[k].y <= ymin + 1e-9 * size)
            .min_by(|&a, &b| (v[a].x - cx).abs().total_cmp(&(v[b].x - cx).abs()))
            .ok_or(PlanError::BadConfiguration("lowest node"))?;
        Ok(Self {
            mesh,
            material: *material,
            params,
            solver,
            pinv,
            k: Arc::new(k),
            gravity: Arc::new(gravity),
            low,
        })
    }

    /// The event-driven squeeze to `depth` (Chapter 5), gravity-free.
    pub fn squeeze(&self, depth: f64) -> Result<(AreaSqueeze<'_>, AreaState), PlanError> {
        let p = &self.params;
        let sq = AreaSqueeze::new(
            &self.solver,
            AreaSqueezeParams {
                still: p.fingers[0],
                moving: p.fingers[1],
                radius: p.radius,
                mu: p.mu,
                depth,
                step: None,
                tolerance: None,
                newton_iterations: None,
            },
        )?;
        let r = sq.run()?;
        if !r.success {
            // The squeeze stopped early (the object escapes): its final state is partial, and
            // no lift can be planned on it.
            return Err(PlanError::SqueezeFailed {
                depth,
                reached: r.final_state.depth,
                reason: r.reason.unwrap_or_else(|| "the squeeze failed".into()),
            });
        }
        Ok((sq, r.final_state))
    }

    /// The linear lift model of the contact set found by squeezing to `depth`.
    pub fn estimate(&self, depth: f64) -> Result<SolidLift, PlanError> {
        let (sq, state) = self.squeeze(depth)?;
        let fingers_in_contact = [1u8, 2].map(|f| state.contacts.iter().any(|c| c.finger == f));
        if !fingers_in_contact.iter().all(|&b| b) {
            return Err(PlanError::NoLiftState {
                mu: self.params.mu,
                kappa: self.params.kappa,
            });
        }
        let u = sq.field(&state)?;
        let v = self.mesh.vertices();
        let contacts: Vec<(usize, u8)> = state.contacts.iter().map(|c| (c.node, c.finger)).collect();
        let normals: Vec<Vector2<f64>> = state
            .contacts
            .iter()
            .zip(&state.positions)
            .map(|(c, pos)| (pos - sq.centre(c.finger, state.depth)).normalize())
            .collect();
        if contacts.iter().any(|&(k, _)| k == self.low) {
            return Err(PlanError::BadConfiguration("finger contact at the table node"));
        }
        let mut dofs: Vec<usize> = contacts.iter().flat_map(|&(k, _)| [2 * k, 2 * k + 1]).collect();
        dofs.push(2 * self.low + 1);
        let reduced = ReducedStiffness::new(&self.pinv, &dofs, &self.gravity)?;
        // Base: the squeezed state moved vertically so that the lowest node is on the table.
        let shift = u[2 * self.low + 1];
        let m = contacts.len();
        let mut base = DVector::zeros(2 * m + 1);
        for (i, &(k, _)) in contacts.iter().enumerate() {
            base[2 * i] = u[2 * k];
            base[2 * i + 1] = u[2 * k + 1] - shift;
        }
        // Squeeze and lift directions (8.44) from the tip contact points.
        let (q1, q2) = (v[self.params.fingers[0]], v[self.params.fingers[1]]);
        let d = q2 - q1;
        let s_dir = Vector4::new(d.x, d.y, -d.x, -d.y) / (2f64.sqrt() * d.norm());
        let l_dir = Vector4::new(0.0, 1.0, 0.0, 1.0) / 2f64.sqrt();
        let mut a = DMatrix::zeros(2 * m + 1, 2);
        for (i, &(_, f)) in contacts.iter().enumerate() {
            let o = 2 * (f as usize - 1);
            for r in 0..2 {
                a[(2 * i + r, 0)] = s_dir[o + r];
                a[(2 * i + r, 1)] = l_dir[o + r];
            }
        }
        let weight = self.gravity.iter().skip(1).step_by(2).map(|g| g.abs()).sum();
        Ok(SolidLift {
            contacts,
            normals,
            low: self.low,
            depth: state.depth,
            s_dir,
            l_dir,
            mu: self.params.mu,
            kappa: self.params.kappa,
            tolerance: self.params.tolerance,
            reduced,
            base,
            a,
            k: self.k.clone(),
            gravity: self.gravity.clone(),
            weight,
        })
    }

    /// §8.3.3: estimate the contacts, find the goal, re-estimate at the goal's squeeze until the
    /// contact set repeats, then plan with the RRT in Φ and shorten the path.
    pub fn plan(&self, rrt: &RrtParams, margin: f64, progress: &Progress) -> Result<SolidPlan, PlanError> {
        let mut depth = self.params.depth;
        let mut rounds: Vec<SolidRound> = Vec::new();
        let sets = |l: &SolidLift| {
            [1u8, 2].map(|f| {
                let mut s: Vec<usize> = l.contacts.iter().filter(|c| c.1 == f).map(|c| c.0).collect();
                s.sort_unstable();
                s
            })
        };
        let mut lift = self.estimate(depth)?;
        let mut converged = false;
        loop {
            let goal = lift.goal()?;
            let contacts = sets(&lift);
            let repeated = rounds.last().is_some_and(|r| r.contacts == contacts);
            rounds.push(SolidRound {
                depth,
                contacts,
                goal,
            });
            if repeated {
                converged = true;
                break;
            }
            if rounds.len() >= self.params.max_rounds.max(1) {
                break;
            }
            // The goal squeezes by s: the fingers approach each other by √2 s.
            let next = depth + 2f64.sqrt() * goal.x;
            if next.is_nan() || next <= 0.0 {
                break;
            }
            let candidate = self.estimate(next)?;
            depth = next;
            lift = candidate;
        }
        let goal = rounds.last().expect("one round").goal;
        let space = SolidSpace::around(&lift, &goal, margin);
        let out = rrt_connect(
            &space,
            &[0.0, 0.0],
            goal.as_slice(),
            rrt,
            progress,
            &mut |_, _| {},
        )?;
        let short = shortcut(&space, &out.path);
        let to_phi = |q: &Vec<f64>| Vector2::new(q[0], q[1]);
        Ok(SolidPlan {
            work: lift.energy(&goal) - lift.energy(&Vector2::zeros()),
            straight_failure_fraction: lift.first_violation(&Vector2::zeros(), &goal),
            goal_psi: lift.psi(&goal),
            raw_path: out.path.iter().map(to_phi).collect(),
            path: short.iter().map(to_phi).collect(),
            trees: out.trees,
            iterations: out.iterations,
            goal,
            rounds,
            lift,
            contacts_converged: converged,
        })
    }

    /// The mesh's lowest node (the table contact).
    pub fn low(&self) -> usize {
        self.low
    }

    /// The stiffness matrix.
    pub fn stiffness(&self) -> &faer::sparse::SparseColMat<usize, f64> {
        &self.k
    }

    /// Nodal gravity loads.
    pub fn gravity(&self) -> &[f64] {
        &self.gravity
    }
}

/// The (s, l) plane of one contact estimate as a configuration space.
pub struct SolidSpace<'a> {
    pub lift: &'a SolidLift,
    pub lo: Vector2<f64>,
    pub hi: Vector2<f64>,
}

impl<'a> SolidSpace<'a> {
    /// The box around the segment 0 → goal, enlarged by `margin` × |goal|.
    pub fn around(lift: &'a SolidLift, goal: &Vector2<f64>, margin: f64) -> Self {
        let m = margin * goal.norm();
        Self {
            lift,
            lo: goal.map(|x| x.min(0.0) - m),
            hi: goal.map(|x| x.max(0.0) + m),
        }
    }
}

impl ConfigurationSpace for SolidSpace<'_> {
    fn dim(&self) -> usize {
        2
    }

    fn sample(&self, rng: &mut PlanRng) -> Vec<f64> {
        (0..2)
            .map(|k| self.lo[k] + (self.hi[k] - self.lo[k]) * rng.random::<f64>())
            .collect()
    }

    fn first_violation(&self, a: &[f64], b: &[f64]) -> Option<f64> {
        self.lift
            .first_violation(&Vector2::new(a[0], a[1]), &Vector2::new(b[0], b[1]))
    }
}

/// `count` points evenly spaced in arc length along a path in Φ (way-points included):
/// (fraction, Φ).
pub fn path_samples(path: &[Vector2<f64>], count: usize) -> Vec<(f64, Vector2<f64>)> {
    super::arc_length_samples(path, count)
        .into_iter()
        .map(|(t, q, _)| (t, q))
        .collect()
}
