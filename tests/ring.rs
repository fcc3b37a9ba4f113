//! Thin rings as curved beams (thesis §8.1).

use std::f64::consts::PI;

use nalgebra::Point2;
use softgrasp::ring::Ring;
use softgrasp::solve::{RigidModes2d, SparsePseudoInverse, SpectralDecomposition};

#[test]
fn stiffness_has_rank_2n_minus_3_with_the_rigid_null_space() {
    let ring = Ring::ellipse(0.082, 0.059, 60, 1.8e-3, 0.012, 5e7, 1e3).unwrap();
    let k = ring.stiffness();
    let spec = SpectralDecomposition::new(&k).unwrap();
    let n = 2 * ring.len();
    assert_eq!(spec.numerical_rank(1e-10), n - 3);
    let ev = spec.eigenvalues();
    assert!(ev[0] > -1e-10 * ev[n - 1]);
    let modes = RigidModes2d::new(&ring.nodes);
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
    let pinv = SparsePseudoInverse::new(ring.stiffness(), &ring.nodes).unwrap();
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
        .map(|k| (ring.nodes[(k + 1) % ring.len()] - ring.nodes[k]).norm())
        .sum();
    let w = 1e3 * 0.012 * 1.8e-3 * length * 9.81;
    assert!((fy + w).abs() < 1e-12 * w);
    assert!(Ring::new(vec![Point2::new(0.0, 0.0); 3], 1e-3, 1e-2, 1e6, 0.0).is_err());
    assert!(Ring::ellipse(0.08, 0.05, 40, -1.0, 0.01, 1e6, 0.0).is_err());
}
