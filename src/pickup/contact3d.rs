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

use super::lu_cache::LuCache;
use super::newton::{self, Augmentation, Model, Tracked};
use crate::fem::{SolidMaterial, assemble_stiffness, gravity_loads};
use crate::gravity::down;
use crate::mesh::TetMesh3d;
use crate::solve::{
    ComplianceMethod, ComplianceOptions, NodeCompliance, RigidModes3d, SolveError, SparsePseudoInverse,
};

pub use super::contact_types::{
    Bodies, Body, Contact3dError, ContactSolution, FACTORIZATIONS, ITERATIONS, KRYLOV, Pair, SOLVES, Start,
    Status, Violation,
};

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
        let mut pairs: Vec<Tracked> = Vec::new(); // (cand, body, prev rel, initial force)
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

    /// One Newton solve of the tracked `pairs` (the semismooth Newton method of `newton`).
    fn newton(
        &self,
        prev: &ContactSolution,
        bodies: Bodies,
        gamma: f64,
        pairs: Vec<Tracked>,
        start: Start<'_>,
        augmentation: Augmentation,
    ) -> Result<ContactSolution, Contact3dError> {
        let model = Model {
            reference: &self.reference,
            candidates: &self.candidates,
            modes: &self.modes,
            kg: &self.kg,
            ntg: &self.ntg,
            weight: self.weight,
            w: &self.w,
            mu_finger: self.mu_finger,
            mu_table: self.mu_table,
            r: self.r,
            lu_cache: &self.lu_cache,
        };
        newton::solve(&model, prev, bodies, gamma, pairs, start, augmentation)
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
