//! The lift set-up of thesis §8.2.1–8.2.2: an object resting on a frictionless table at two
//! support nodes p1, p2 (vertical constraint only), sagging under gravity, with two fingers in
//! point contact without slip at p3, p4. The reduced stiffness matrix C (8.6)–(8.7) maps the
//! specified displacements (δ3, δ4, δ1y, δ2y) to the contact forces (f3, f4, f1y, f2y).
//!
//! With G = K⁺ restricted to the contact DOFs and N the rigid basis rows there, (8.6) reads
//! [G N; Nᵀ 0] (F̄, b) = (Δ̄ − ḡ, −NᵀG): C, E, H are the blocks of its inverse.

use nalgebra::{DMatrix, DVector, Matrix4, Point2, SMatrix, Vector2, Vector4, Vector6};

use crate::solve::{SolveError, SparsePseudoInverse};

/// Errors of the lift set-up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LiftError {
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// The supports must be two distinct nodes at the same height (8.8).
    #[error("support nodes {0} and {1} must be distinct and at the same height (8.8)")]
    BadSupports(usize, usize),
    /// A node index is out of range or repeated.
    #[error("contact nodes must be four distinct nodes of the object (got {0:?})")]
    BadNodes([usize; 4]),
    /// The system (8.6) is singular.
    #[error("the reduced system (8.6) is singular for these contact nodes")]
    Singular,
}

/// The reduced stiffness of a set of specified DOFs, with gravity.
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedStiffness {
    /// The specified DOFs, in order.
    pub dofs: Vec<usize>,
    /// Reduced stiffness matrix C (m × m).
    pub c: DMatrix<f64>,
    /// E (m × R) and H (R × R), R the number of rigid modes (3 in 2D, 6 in 3D): the other
    /// blocks of M⁻¹.
    pub e: DMatrix<f64>,
    pub h: DMatrix<f64>,
    /// Forces at the specified DOFs when all their displacements are zero (gravity only).
    pub gravity_forces: DVector<f64>,
    /// (K⁺G) at the specified DOFs (the ḡ of (8.6)).
    pub g_bar: DVector<f64>,
    /// K⁺ columns of the specified DOFs (rigid part removed), K⁺G, the rigid basis and NᵀG:
    /// what (8.4) needs to give the displacement of every node.
    cols: Vec<Vec<f64>>,
    kg: Vec<f64>,
    basis: Vec<Vec<f64>>,
    ntg: DVector<f64>,
}

impl ReducedStiffness {
    /// Builds C, E, H for `dofs` from K⁺ (`pinv`) and the nodal gravity load `gravity` (D n),
    /// in either dimension ((8.6) in the plane, (6.36)–(6.39) in space).
    pub fn new<const D: usize>(
        pinv: &SparsePseudoInverse<D>,
        dofs: &[usize],
        gravity: &[f64],
    ) -> Result<Self, LiftError> {
        let n2 = pinv.constrained().num_dofs();
        let m = dofs.len();
        let modes = pinv.rigid_modes();
        let basis = modes.basis();
        // K⁺ e_d for each specified DOF (e_d with its rigid part removed).
        let mut cols = Vec::with_capacity(m);
        for &d in dofs {
            let mut e = vec![0.0; n2];
            e[d] = 1.0;
            modes.project_out(&mut e);
            cols.push(pinv.apply(&e)?);
        }
        let mut gproj = gravity.to_vec();
        modes.project_out(&mut gproj);
        let kg = pinv.apply(&gproj)?;
        let r = basis.len();
        let mut big = DMatrix::zeros(m + r, m + r);
        for (a, &da) in dofs.iter().enumerate() {
            for b in 0..m {
                big[(a, b)] = cols[b][da];
            }
            for (k, bk) in basis.iter().enumerate() {
                big[(a, m + k)] = bk[da];
                big[(m + k, a)] = bk[da];
            }
        }
        let inv = big.try_inverse().ok_or(LiftError::Singular)?;
        let c = inv.view((0, 0), (m, m)).into_owned();
        let e = inv.view((0, m), (m, r)).into_owned();
        let h = inv.view((m, m), (r, r)).into_owned();
        let g_bar = DVector::from_iterator(m, dofs.iter().map(|&d| kg[d]));
        let ntg = DVector::from_iterator(
            r,
            basis
                .iter()
                .map(|b| b.iter().zip(gravity).map(|(x, y)| x * y).sum::<f64>()),
        );
        // (F̄, b) = M⁻¹ (Δ̄ − ḡ, −NᵀG) at Δ̄ = 0.
        let gravity_forces = -(&c * &g_bar) - &e * &ntg;
        Ok(Self {
            dofs: dofs.to_vec(),
            c,
            e,
            h,
            gravity_forces,
            g_bar,
            cols,
            kg,
            basis: basis.to_vec(),
            ntg,
        })
    }

    /// The displacement of every node (2n entries) for specified displacements Δ̄ (8.4):
    /// Δ = K⁺(F̄ + G) + N b with (F̄, b) from M⁻¹.
    pub fn displacement(&self, delta: &DVector<f64>) -> Vec<f64> {
        let f = self.forces(delta);
        let b = self.e.transpose() * (delta - &self.g_bar) - &self.h * &self.ntg;
        let mut u = self.kg.clone();
        for (fa, col) in f.iter().zip(&self.cols) {
            for (ui, c) in u.iter_mut().zip(col) {
                *ui += fa * c;
            }
        }
        for (bk, basis) in b.iter().zip(&self.basis) {
            for (ui, c) in u.iter_mut().zip(basis) {
                *ui += bk * c;
            }
        }
        u
    }

    /// Contact forces for specified displacements Δ̄ (same order as `dofs`).
    pub fn forces(&self, delta: &DVector<f64>) -> DVector<f64> {
        &self.c * delta + &self.gravity_forces
    }
}

/// The lift set-up: supports p1, p2 and fingers p3, p4, with the 6 × 6 reduced stiffness over
/// (δ3x, δ3y, δ4x, δ4y, δ1y, δ2y) and its blocks C1 (4 × 4), C2 (2 × 4), C3 (2 × 2) (8.17).
#[derive(Debug, Clone, PartialEq)]
pub struct LiftSetup {
    /// [p1, p2, p3, p4] node indices.
    pub nodes: [usize; 4],
    pub reduced: ReducedStiffness,
    /// Support forces (f1y, f2y) when the object rests on the table before the fingers act.
    pub rest_support: Vector2<f64>,
    /// Displacement of the finger nodes at rest (sag under gravity), (δ3', δ4').
    pub rest_sag: Vector4<f64>,
}

impl LiftSetup {
    /// Sets up supports `p1`, `p2` and fingers `p3`, `p4` on an object with vertices `v`.
    pub fn new(
        pinv: &SparsePseudoInverse,
        v: &[Point2<f64>],
        gravity: &[f64],
        nodes: [usize; 4],
    ) -> Result<Self, LiftError> {
        let [p1, p2, p3, p4] = nodes;
        let n = v.len();
        let mut sorted = nodes;
        sorted.sort_unstable();
        if sorted.windows(2).any(|w| w[0] == w[1]) || nodes.iter().any(|&k| k >= n) {
            return Err(LiftError::BadNodes(nodes));
        }
        let scale = (v[p1] - v[p2]).norm();
        if (v[p1].y - v[p2].y).abs() > 1e-9 * scale.max(1e-300) || scale == 0.0 {
            return Err(LiftError::BadSupports(p1, p2));
        }
        let dofs = [2 * p3, 2 * p3 + 1, 2 * p4, 2 * p4 + 1, 2 * p1 + 1, 2 * p2 + 1];
        let reduced = ReducedStiffness::new(pinv, &dofs, gravity)?;
        // At rest the fingers only touch: F_T = 0, δ1y = δ2y = 0; solve C1 δ_T = −F_grav,T in
        // the least-squares sense (C1 has the x-translation null vector; the rest pose removes it
        // by the minimum-norm choice, which does not change forces).
        let c = &reduced.c;
        let c1 = Matrix4::from_fn(|i, j| c[(i, j)]);
        let fg = Vector4::from_fn(|i, _| reduced.gravity_forces[i]);
        let svd = c1.svd(true, true);
        let rest_sag = svd
            .solve(&(-fg), 1e-12 * svd.singular_values.max())
            .map_err(|_| LiftError::Singular)?;
        let full = Vector6::new(rest_sag[0], rest_sag[1], rest_sag[2], rest_sag[3], 0.0, 0.0);
        let f = c * DVector::from_column_slice(full.as_slice()) + &reduced.gravity_forces;
        Ok(Self {
            nodes,
            reduced,
            rest_support: Vector2::new(f[4], f[5]),
            rest_sag,
        })
    }

    /// Blocks of C (8.17): C1 (finger × finger), C2 (support × finger), C3 (support × support).
    pub fn blocks(&self) -> (SMatrix<f64, 4, 4>, SMatrix<f64, 2, 4>, SMatrix<f64, 2, 2>) {
        let c = &self.reduced.c;
        (
            SMatrix::<f64, 4, 4>::from_fn(|i, j| c[(i, j)]),
            SMatrix::<f64, 2, 4>::from_fn(|i, j| c[(4 + i, j)]),
            SMatrix::<f64, 2, 2>::from_fn(|i, j| c[(4 + i, 4 + j)]),
        )
    }

    /// The displacement of every node for a finger displacement Ψ from the rest pose.
    pub fn displacement(&self, psi: &Vector4<f64>) -> Vec<f64> {
        let d = psi + self.rest_sag;
        self.reduced
            .displacement(&DVector::from_column_slice(&[d[0], d[1], d[2], d[3], 0.0, 0.0]))
    }

    /// For each finger (p3, p4): the angle between its force and the inward normal of the
    /// deformed shape (8.34) over the cone half-angle atan(κμ): the constraint (8.33) holds
    /// while this ratio is at most 1. `neighbours[i]` are the two boundary neighbours of p3, p4
    /// in counter-clockwise order; `v` the rest-free vertices.
    pub fn cone_ratios(
        &self,
        v: &[Point2<f64>],
        neighbours: [[usize; 2]; 2],
        psi: &Vector4<f64>,
        mu: f64,
        kappa: f64,
    ) -> [f64; 2] {
        let u = self.displacement(psi);
        let (ft, _) = self.forces(psi);
        let at = |k: usize| v[k] + Vector2::new(u[2 * k], u[2 * k + 1]);
        let half = (kappa * mu).atan();
        [0, 1].map(|i| {
            let [prev, next] = neighbours[i];
            let t = at(next) - at(prev);
            let normal = Vector2::new(-t.y, t.x).normalize();
            let f = Vector2::new(ft[2 * i], ft[2 * i + 1]);
            let angle = normal.perp(&f).atan2(normal.dot(&f)).abs();
            angle / half
        })
    }

    /// Finger forces (f3, f4) and support forces (f1y, f2y) for a finger displacement Ψ from
    /// the rest pose, the supports still on the table (8.11).
    pub fn forces(&self, psi: &Vector4<f64>) -> (Vector4<f64>, Vector2<f64>) {
        let d = psi + self.rest_sag;
        let full = DVector::from_column_slice(&[d[0], d[1], d[2], d[3], 0.0, 0.0]);
        let f = self.reduced.forces(&full);
        (Vector4::new(f[0], f[1], f[2], f[3]), Vector2::new(f[4], f[5]))
    }
}
