//! Thin rings as curved beams (thesis §8.1).

use std::f64::consts::PI;

use nalgebra::Point2;
use softgrasp::solve::{RigidModes2d, SparsePseudoInverse, SpectralDecomposition};
use softgrasp::thin_ring::Ring;

#[test]
fn stiffness_has_rank_2n_minus_3_with_the_rigid_null_space() {
    let ring = Ring::ellipse(0.082, 0.059, 60, 1.8e-3, 0.012, 5e7, 1e3).unwrap();
    let k = ring.stiffness();
    let spec = SpectralDecomposition::new(&k).unwrap();
    let n = 2 * ring.len();
    assert_eq!(spec.numerical_rank(1e-10), n - 3);
    let ev = spec.eigenvalues();
    assert!(ev[0] > -1e-10 * ev[n - 1]);
    let modes = RigidModes2d::new(ring.nodes());
    let d = k.as_ref().to_dense();
    for b in modes.basis() {
        let kb: f64 = (0..n)
            .map(|i| (0..n).map(|j| d[(i, j)] * b[j]).sum::<f64>().powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(kb < 1e-9 * ev[n - 1], "K v_rigid = {kb}");
    }
}

/// Diametral compression of a slender circular ring: ΔD = (π/4 − 2/π) F R³ / (E I).
#[test]
fn diametral_compression_matches_the_thin_ring_value() {
    let (r, h, w, e) = (0.05, 0.5e-3, 0.01, 2e9);
    let n = 400;
    let nodes: Vec<Point2<f64>> = (0..n)
        .map(|k| 2.0 * PI * k as f64 / n as f64 + PI / 2.0)
        .map(|t| Point2::new(r * t.cos(), r * t.sin()))
        .collect();
    let ring = Ring::new(nodes, h, w, e, 0.0).unwrap();
    let pinv = SparsePseudoInverse::new(ring.stiffness(), ring.nodes()).unwrap();
    let (top, bottom) = (0, n / 2);
    let force = 1.0;
    let mut f = vec![0.0; 2 * n];
    f[2 * top + 1] = -force;
    f[2 * bottom + 1] = force;
    let u = pinv.apply(&f).unwrap();
    let shortening = u[2 * bottom + 1] - u[2 * top + 1];
    let i = w * h.powi(3) / 12.0;
    let exact = (PI / 4.0 - 2.0 / PI) * force * r.powi(3) / (e * i);
    let rel = (shortening - exact).abs() / exact;
    eprintln!(
        "ring diametral compression: FEM {shortening:.6e} m, thin-ring {exact:.6e} m, relative difference {rel:.2e}"
    );
    assert!(rel < 0.02, "{rel}");
}

#[test]
fn gravity_loads_sum_to_the_weight_and_bad_input_is_refused() {
    let ring = Ring::ellipse(0.082, 0.059, 80, 1.8e-3, 0.012, 5e7, 1e3).unwrap();
    let g = ring.gravity_loads(nalgebra::Vector2::new(0.0, -9.81));
    let fy: f64 = g.iter().skip(1).step_by(2).sum();
    let length: f64 = (0..ring.len())
        .map(|k| (ring.nodes()[(k + 1) % ring.len()] - ring.nodes()[k]).norm())
        .sum();
    let w = 1e3 * 0.012 * 1.8e-3 * length * 9.81;
    assert!((fy + w).abs() < 1e-12 * w);
    assert!(Ring::new(vec![Point2::new(0.0, 0.0); 3], 1e-3, 1e-2, 1e6, 0.0).is_err());
    assert!(Ring::ellipse(0.08, 0.05, 40, -1.0, 0.01, 1e6, 0.0).is_err());
}

/// The §8.4 ellipse (axes 0.164 × 0.118, h = 1.8 mm, w = 12 mm, ρ = 10³, E = 5×10⁷) with `n`
/// nodes placed symmetrically about the vertical axis, node 0 at the bottom.
fn section_8_4_ellipse(n: usize) -> Ring {
    let nodes: Vec<Point2<f64>> = (0..n)
        .map(|k| -PI / 2.0 + 2.0 * PI * k as f64 / n as f64)
        .map(|t| Point2::new(0.082 * t.cos(), 0.059 * t.sin()))
        .collect();
    Ring::new(nodes, 1.8e-3, 0.012, 5e7, 1e3).unwrap()
}

mod lift {
    use super::*;
    use nalgebra::{DVector, Vector2, Vector4};
    use softgrasp::lift::LiftSetup;

    /// The §8.4 ellipse (axes 0.164 × 0.118, h = 1.8 mm, w = 12 mm, ρ = 10³, E = 5×10⁷) with
    /// nodes placed symmetrically about the vertical axis; supports beside the bottom node.
    fn setup() -> (Ring, LiftSetup, Vec<f64>) {
        let n = 120;
        let ring = section_8_4_ellipse(n);
        let g = ring.gravity_loads(Vector2::new(0.0, -9.81));
        let pinv = SparsePseudoInverse::new(ring.stiffness(), ring.nodes()).unwrap();
        // p1, p2 beside the bottom (node 0); fingers at ±12° on the left (p3) and right (p4) sides,
        // mirror images of each other (3° per node).
        let lift = LiftSetup::new(&pinv, ring.nodes(), &g, [n - 1, 1, 86, 34]).unwrap();
        (ring, lift, g)
    }

    #[test]
    fn reduced_stiffness_satisfies_theorems_6_to_8() {
        let (ring, lift, _) = setup();
        let c = &lift.reduced.c;
        let cmax = c.abs().max();
        assert!((c - c.transpose()).abs().max() < 1e-9 * cmax, "C is symmetric");
        let sv = c.clone().svd(false, false).singular_values;
        let rank = sv.iter().filter(|&&s| s > 1e-9 * cmax).count();
        assert_eq!(rank, 3, "Theorem 6: rank C = 3 ({sv})");
        assert!(
            c.clone()
                .symmetric_eigen()
                .eigenvalues
                .iter()
                .all(|&l| l > -1e-9 * cmax),
            "PSD"
        );
        let [p1, p2, p3, p4] = lift.nodes.map(|k| ring.nodes()[k]);
        for null in [
            [1.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 1.0, 1.0, 1.0],
            [-p3.y, p3.x, -p4.y, p4.x, p1.x, p2.x],
        ] {
            let v = DVector::from_column_slice(&null);
            assert!((c * &v).norm() < 1e-9 * cmax * v.norm(), "null vector {null:?}");
        }
        let (c1, c2, _) = lift.blocks();
        let s1 = c1.svd(false, false).singular_values;
        assert_eq!(
            s1.iter().filter(|&&s| s > 1e-9 * cmax).count(),
            3,
            "Theorem 7: rank C1 = 3"
        );
        let s2 = c2.svd(false, false).singular_values;
        assert_eq!(
            s2.iter().filter(|&&s| s > 1e-9 * cmax).count(),
            2,
            "Theorem 8: rank C2 = 2"
        );
    }

    #[test]
    fn resting_and_squeezed_states_are_in_equilibrium_with_gravity() {
        let (ring, lift, g) = setup();
        let weight: f64 = -g.iter().skip(1).step_by(2).sum::<f64>();
        // At rest: no finger force, the supports carry the weight, symmetrically here.
        let (ft, fs) = lift.forces(&Vector4::zeros());
        assert!(ft.norm() < 1e-9 * weight, "fingers only touch at rest: {ft}");
        assert!((fs.x + fs.y - weight).abs() < 1e-9 * weight);
        assert!(
            (fs.x - fs.y).abs() < 1e-6 * weight,
            "symmetric ring, symmetric supports: {fs}"
        );
        // Squeeze and lift a little: forces and moments balance with the weight.
        let psi = Vector4::new(0.004, 0.002, -0.004, 0.002);
        let (ft, fs) = lift.forces(&psi);
        let [p1, p2, p3, p4] = lift.nodes.map(|k| ring.nodes()[k]);
        let fx = ft[0] + ft[2];
        let fy = ft[1] + ft[3] + fs.x + fs.y - weight;
        assert!(
            fx.abs() < 1e-9 * weight && fy.abs() < 1e-9 * weight,
            "forces balance"
        );
        let mut m = p3.coords.perp(&Vector2::new(ft[0], ft[1])) + p4.coords.perp(&Vector2::new(ft[2], ft[3]));
        m += p1.x * fs.x + p2.x * fs.y;
        for (k, p) in ring.nodes().iter().enumerate() {
            m += p.x * g[2 * k + 1] - p.y * g[2 * k];
        }
        assert!(m.abs() < 1e-9 * weight * 0.1, "moments balance: {m}");
        // Raising the fingers (no squeeze) unloads the supports.
        let (_, fs_up) = lift.forces(&Vector4::new(0.0, 0.001, 0.0, 0.001));
        assert!(fs_up.x + fs_up.y < weight, "{fs_up}");
    }
}

mod lift_vs_dirichlet {
    use super::*;
    use nalgebra::{Vector2, Vector4};
    use softgrasp::lift::LiftSetup;
    use softgrasp::solve::ConstrainedSolver;

    /// The reduced-stiffness forces (8.11) against an independent solve: K with the six
    /// contact DOFs prescribed (fingers at rest sag + Ψ, supports at 0) and gravity, whose
    /// reactions are the contact forces.
    #[test]
    fn reduced_stiffness_forces_match_a_direct_constrained_solve() {
        let n = 96;
        let ring = section_8_4_ellipse(n);
        let g = ring.gravity_loads(Vector2::new(0.0, -9.81));
        let k = ring.stiffness();
        let pinv = SparsePseudoInverse::new(k.clone(), ring.nodes()).unwrap();
        let [p1, p2, p3, p4] = [n - 1, 1, 69, 27];
        let lift = LiftSetup::new(&pinv, ring.nodes(), &g, [p1, p2, p3, p4]).unwrap();
        let psi = Vector4::new(0.003, 0.004, -0.002, 0.001);
        let (ft, fs) = lift.forces(&psi);
        let d = psi + lift.rest_sag;
        let mut prescribed = [
            (2 * p3, d[0]),
            (2 * p3 + 1, d[1]),
            (2 * p4, d[2]),
            (2 * p4 + 1, d[3]),
            (2 * p1 + 1, 0.0),
            (2 * p2 + 1, 0.0),
        ];
        prescribed.sort_by_key(|p| p.0);
        let dofs: Vec<usize> = prescribed.iter().map(|p| p.0).collect();
        let values: Vec<f64> = prescribed.iter().map(|p| p.1).collect();
        let solver = ConstrainedSolver::new(k, &dofs).unwrap();
        let sol = solver.solve(&g, &values).unwrap();
        let reaction = |dof: usize| sol.reactions[dofs.iter().position(|&x| x == dof).unwrap()];
        let want = [
            reaction(2 * p3),
            reaction(2 * p3 + 1),
            reaction(2 * p4),
            reaction(2 * p4 + 1),
            reaction(2 * p1 + 1),
            reaction(2 * p2 + 1),
        ];
        let got = [ft[0], ft[1], ft[2], ft[3], fs.x, fs.y];
        let scale = want.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (a, b) in got.iter().zip(&want) {
            assert!((a - b).abs() < 1e-7 * scale, "reduced {got:?} vs direct {want:?}");
        }
        // The whole deformed shape from (8.4) matches the direct solve too.
        let u = lift.displacement(&psi);
        let umax = sol.displacement.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = u
            .iter()
            .zip(&sol.displacement)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            diff < 1e-7 * umax,
            "displacement differs by {diff:e} (max {umax:e})"
        );
        // Cone ratios of a horizontal squeeze: finite, and inside the cone with enough friction.
        let squeeze = Vector4::new(0.004, 0.0, -0.004, 0.0);
        let nb = |k: usize| [(k + n - 1) % n, (k + 1) % n];
        let r = lift.cone_ratios(ring.nodes(), [nb(p3), nb(p4)], &squeeze, 1.0, 1.0);
        assert!(r.iter().all(|x| x.is_finite() && *x >= 0.0), "{r:?}");
        let tight = lift.cone_ratios(ring.nodes(), [nb(p3), nb(p4)], &squeeze, 0.01, 1.0);
        assert!(tight[0] > r[0] && tight[1] > r[1], "less friction, tighter cones");
    }
}
