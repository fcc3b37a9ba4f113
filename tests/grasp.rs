//! Squeeze grasps with point contacts (thesis Chapter 4): the theorems as properties, the two
//! engines against each other, and the behaviour of the graspable maps.

mod common;

use std::sync::Arc;

use common::*;
use nalgebra::{Rotation2, Vector2};
use proptest::prelude::*;
use softgrasp::fem::{Material, assemble_stiffness};
use softgrasp::grasp::{EngineKind, GraspError, SqueezeSolver};
use softgrasp::mesh::{MeshOptions, Shape, TriMesh2d};

fn solver(mesh: &TriMesh2d, mat: &Material, kind: EngineKind) -> SqueezeSolver {
    SqueezeSolver::new(Arc::new(mesh.clone()), mat, kind).unwrap()
}

/// Small meshes of varied shape, topology and size for the property tests.
fn mesh_strategy() -> impl Strategy<Value = TriMesh2d> {
    prop_oneof![
        (0.6f64..1.6).prop_map(|ar| Shape::Rectangle {
            width: 0.1,
            height: 0.1 * ar
        }),
        (0.5f64..1.0).prop_map(|e| Shape::Ellipse { a: 0.06, b: 0.06 * e }),
        (0.12f64..0.25).prop_map(|amp| Shape::Lobed {
            radius: 0.05,
            amplitude: amp,
            lobes: 3
        }),
        (0.7f64..1.0).prop_map(|e| Shape::Ring {
            a: 0.06,
            b: 0.06 * e,
            wall: 0.012
        }),
    ]
    .prop_map(|s| s.mesh(&MeshOptions::with_size(0.012)).unwrap())
}

fn material_strategy() -> impl Strategy<Value = Material> {
    (1.0e4f64..1.0e7, -0.3f64..0.49, 0.001f64..0.05)
        .prop_map(|(e, nu, h)| Material::new(e, nu, h, 0.0).unwrap())
}

/// Two distinct boundary nodes chosen by fractions of the boundary node list.
fn placement(mesh: &TriMesh2d, a: f64, b: f64) -> (usize, usize) {
    let nodes: Vec<usize> = mesh
        .loops()
        .iter()
        .flat_map(|l| l.nodes.iter().copied())
        .collect();
    let i = ((a * nodes.len() as f64) as usize).min(nodes.len() - 1);
    let mut j = ((b * nodes.len() as f64) as usize).min(nodes.len() - 1);
    if j == i {
        j = (i + nodes.len() / 2) % nodes.len();
    }
    (nodes[i], nodes[j])
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    diff_norm(a, b) / norm(b).max(1e-300)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

    /// Theorem 3 and Props. 1–2: the computed Δ satisfies K Δ = F with F zero except at the two
    /// contacts, where the forces are equal, opposite and along the contact segment; δ_still = 0
    /// and δ_moving = d. The two engines give the same Δ, f and verdict.
    #[test]
    fn squeeze_is_the_unique_equilibrium_and_engines_agree(
        mesh in mesh_strategy(), mat in material_strategy(),
        a in 0.0f64..1.0, b in 0.0f64..1.0, rho in 0.01f64..0.3, mu in 0.1f64..1.2,
    ) {
        let (s, m) = placement(&mesh, a, b);
        let comp = solver(&mesh, &mat, EngineKind::Compliance);
        let spec = solver(&mesh, &mat, EngineKind::Spectral);
        let sq = comp.pure_squeeze(s, m, rho).unwrap();
        let u = comp.displacement(&sq);
        let v = mesh.vertices();
        // Constraints.
        let scale = sq.d.norm();
        prop_assert!((u[2 * s].powi(2) + u[2 * s + 1].powi(2)).sqrt() < 1e-9 * scale);
        prop_assert!(((u[2 * m] - sq.d.x).powi(2) + (u[2 * m + 1] - sq.d.y).powi(2)).sqrt() < 1e-9 * scale);
        // Equilibrium: K Δ is the finger load only.
        let k = assemble_stiffness(&mesh, &mat).unwrap();
        let f = matvec(&k, &u);
        let fmax = sq.f.abs();
        prop_assert!(sq.f > 0.0, "a squeeze presses: f = {}", sq.f);
        for node in 0..mesh.num_vertices() {
            if node != s && node != m {
                prop_assert!(f[2 * node].abs() < 1e-7 * fmax && f[2 * node + 1].abs() < 1e-7 * fmax);
            }
        }
        let (fs, fm) = (Vector2::new(f[2 * s], f[2 * s + 1]), Vector2::new(f[2 * m], f[2 * m + 1]));
        prop_assert!((fs + fm).norm() < 1e-7 * fmax, "Prop. 1");
        let r = (v[m] - v[s]).normalize();
        prop_assert!(fs.perp(&r).abs() < 1e-7 * fmax, "Prop. 2");
        prop_assert!((fm - sq.force_moving()).norm() < 1e-7 * fmax);
        // Engines agree.
        let sq2 = spec.pure_squeeze(s, m, rho).unwrap();
        prop_assert!(((sq.f - sq2.f) / sq.f).abs() < 1e-8, "f: {} vs {}", sq.f, sq2.f);
        prop_assert!(rel(&spec.displacement(&sq2), &u) < 1e-8);
        let (t1, t2) = (comp.grasp_test(s, m, rho, mu).unwrap(), spec.grasp_test(s, m, rho, mu).unwrap());
        prop_assert_eq!(t1.grasp, t2.grasp);
        for k in 0..2 {
            prop_assert!((t1.after[k] - t2.after[k]).abs() < 1e-8);
        }
    }

    /// Cor. 1 (linear in d) and Cor. 2 (swapping the fingers only translates the result).
    #[test]
    fn squeeze_is_linear_and_symmetric_in_the_fingers(
        mesh in mesh_strategy(), mat in material_strategy(), a in 0.0f64..1.0, b in 0.0f64..1.0,
        rho in 0.01f64..0.2, mu in 0.1f64..1.2,
    ) {
        let (s, m) = placement(&mesh, a, b);
        let e = solver(&mesh, &mat, EngineKind::Compliance);
        let one = e.pure_squeeze(s, m, rho).unwrap();
        let two = e.pure_squeeze(s, m, 2.0 * rho).unwrap();
        let (u1, u2) = (e.displacement(&one), e.displacement(&two));
        let doubled: Vec<f64> = u1.iter().map(|x| 2.0 * x).collect();
        prop_assert!(rel(&u2, &doubled) < 1e-9);
        prop_assert!((two.f - 2.0 * one.f).abs() < 1e-9 * two.f.abs());
        // Swap: still on m, moving s by −d.
        let sw = e.squeeze(m, s, -one.d).unwrap();
        let us = e.displacement(&sw);
        let shifted: Vec<f64> = u1.iter().enumerate().map(|(i, x)| x - one.d[i % 2]).collect();
        prop_assert!(rel(&us, &shifted) < 1e-8);
        prop_assert!((sw.f - one.f).abs() < 1e-8 * one.f.abs());
        let (t, ts) = (e.grasp_test(s, m, rho, mu).unwrap(), e.grasp_test(m, s, rho, mu).unwrap());
        prop_assert_eq!(t.grasp, ts.grasp);
    }

    /// Prop. 3: a displacement of the same depth in another direction is the pure squeeze up
    /// to a rotation. In linear elasticity the sideways part of the displacement is a pure
    /// (linearised) rotation about the still contact, which does not deform the object.
    #[test]
    fn same_depth_means_same_shape_up_to_rotation(
        mesh in mesh_strategy(), a in 0.0f64..1.0, b in 0.0f64..1.0,
        rho in 0.01f64..0.2, alpha in -0.3f64..0.3,
    ) {
        let mat = Material::foam();
        let (s, m) = placement(&mesh, a, b);
        let e = solver(&mesh, &mat, EngineKind::Compliance);
        let v = mesh.vertices();
        let pure = e.pure_squeeze(s, m, rho).unwrap();
        // Move the contact to where the pure squeeze puts it, rotated by α about the still one.
        let target = v[s] + Rotation2::new(alpha) * (v[m] + pure.d - v[s]);
        let d = target - v[m];
        let g = e.general_squeeze(s, m, d).unwrap();
        prop_assert!((g.rho - rho).abs() < 1e-9, "depth {} vs {}", g.rho, rho);
        prop_assert!((g.rotation - alpha).abs() < 1e-9);
        prop_assert!((g.pure.f - pure.f).abs() < 1e-9 * pure.f && (g.pure.d - pure.d).norm() < 1e-12);
        // Linear FEM: a displacement perpendicular to the contact segment is a pure
        // (linearised) rotation about the still contact: no force, no deformation.
        let side = (v[m] - v[s]).normalize().perp(&(d - pure.d));
        let r = (v[m] - v[s]).normalize();
        let sideways = e.squeeze(s, m, Vector2::new(-r.y, r.x) * side).unwrap();
        prop_assert!(sideways.f.abs() < 1e-9 * pure.f, "sideways motion deforms: f = {}", sideways.f);
    }
}

#[test]
fn thin_annulus_maps_behave_like_fig_4_9() {
    // A thin elliptic annulus (semi-axes 0.05 × 0.035 m, 3 mm wall); fingers on the outer loop.
    let mesh = Shape::Ring {
        a: 0.05,
        b: 0.035,
        wall: 0.003,
    }
    .mesh(&MeshOptions::with_size(0.0015))
    .unwrap();
    let e = solver(
        &mesh,
        &Material::new(8e8, 0.4, 0.011, 950.0).unwrap(),
        EngineKind::Compliance,
    );
    let mut counts = Vec::new();
    for &mu in &[0.3, 0.5, 0.7] {
        let low = e.grasp_map(0, 0.01, mu, None).unwrap();
        let high = e.grasp_map(0, 0.10, mu, None).unwrap();
        let m = low.len();
        // Symmetric about the diagonal, checked against directly computed transposed cells.
        for (i, j) in [(0, m / 3), (5, m / 2), (m / 4, m - 3)] {
            let t = e.grasp_test(low.nodes[j], low.nodes[i], 0.01, mu).unwrap();
            assert_eq!(t.grasp, low.graspable(i, j), "Cor. 2 at ({i}, {j})");
            assert_eq!(low.graspable(i, j), low.graspable(j, i));
        }
        eprintln!(
            "annulus mu = {mu}: graspable ordered pairs at rho 1% {}, at 10% {}, rigid {}",
            low.count(),
            high.count(),
            low.rigid_count()
        );
        counts.push((low.count(), high.count()));
    }
    for w in counts.windows(2) {
        assert!(
            w[1].0 > w[0].0 && w[1].1 > w[0].1,
            "regions grow with mu: {counts:?}"
        );
    }
    for &(low, high) in &counts {
        assert!(high <= low, "deeper squeezes cannot add grasps here: {counts:?}");
        assert!(
            high as f64 >= 0.8 * low as f64,
            "regions shrink little with rho: {counts:?}"
        );
    }
}

#[test]
fn independent_segments_are_all_graspable() {
    let mesh = Shape::Lobed {
        radius: 0.05,
        amplitude: 0.18,
        lobes: 3,
    }
    .mesh(&MeshOptions::with_size(0.006))
    .unwrap();
    let e = solver(&mesh, &Material::foam(), EngineKind::Compliance);
    let map = e.grasp_map(0, 0.05, 0.6, None).unwrap();
    let s = map.independent_segments().expect("some placement grasps");
    let m = map.len();
    assert!(s.a_len >= 2 && s.b_len >= 2);
    for a in 0..s.a_len {
        for b in 0..s.b_len {
            assert!(map.graspable((s.a.0 + a) % m, (s.b.0 + b) % m));
        }
    }
    // Rigid verdicts are necessary for deformable ones.
    for i in 0..m {
        for j in 0..m {
            assert!(!map.graspable(i, j) || map.rigid_graspable(i, j));
        }
    }
}

#[test]
fn bad_input_is_refused() {
    let mesh = Shape::Disk { radius: 0.05 }
        .mesh(&MeshOptions::with_size(0.01))
        .unwrap();
    let e = solver(&mesh, &Material::foam(), EngineKind::Compliance);
    let b = &mesh.loops()[0].nodes;
    assert_eq!(
        e.pure_squeeze(b[0], b[0], 0.1).unwrap_err(),
        GraspError::CoincidentFingers { node: b[0] }
    );
    assert!(matches!(
        e.pure_squeeze(b[0], b[3], 0.0),
        Err(GraspError::InvalidRho(_))
    ));
    assert!(matches!(
        e.pure_squeeze(b[0], b[3], 1.0),
        Err(GraspError::InvalidRho(_))
    ));
    assert!(matches!(
        e.grasp_test(b[0], b[3], 0.1, -0.1),
        Err(GraspError::InvalidMu(_))
    ));
    assert!(matches!(
        e.grasp_test(b[0], b[3], 0.1, f64::NAN),
        Err(GraspError::InvalidMu(_))
    ));
    let interior = (0..mesh.num_vertices())
        .find(|&v| mesh.boundary_position(v).is_none())
        .unwrap();
    assert_eq!(
        e.pure_squeeze(b[0], interior, 0.1).unwrap_err(),
        GraspError::NotOnBoundary { node: interior }
    );
    assert!(matches!(
        e.snap(nalgebra::Point2::new(0.0, 0.0)),
        Err(GraspError::FarFromBoundary { .. })
    ));
    assert!(matches!(
        e.grasp_map(3, 0.1, 0.5, None),
        Err(GraspError::NoSuchLoop { .. })
    ));
}
