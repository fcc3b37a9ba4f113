//! §3.3 boundary elements: rigid motion gives no traction, a uniformly loaded plate and the
//! pressurised annulus (Lamé) against their analytic solutions with observed orders, and BEM
//! against FEM for the finger set-up (3.30) on the foam square.

use nalgebra::{Point2, Vector2};
use softgrasp::bem::{BemModel, BoundaryConditions};
use softgrasp::fem::Material;
use softgrasp::grasp::compare_with_fem;
use softgrasp::mesh::{MeshOptions, Shape};

fn material() -> Material {
    Material::new(1e6, 0.3, 0.01, 0.0).unwrap()
}

/// The 0.1 m foam square meshed at element size `size`.
fn foam_square(size: f64) -> softgrasp::mesh::TriMesh2d {
    Shape::Rectangle {
        width: 0.1,
        height: 0.1,
    }
    .mesh(&MeshOptions::with_size(size))
    .unwrap()
}

fn order(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// Largest nodal difference after removing the rigid part of the difference (least squares).
fn rigid_free_error(points: &[Point2<f64>], u: &[Vector2<f64>], exact: &[Vector2<f64>]) -> f64 {
    let d: Vec<Vector2<f64>> = u.iter().zip(exact).map(|(a, b)| a - b).collect();
    let n = d.len() as f64;
    let c = points.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / n;
    let mean = d.iter().fold(Vector2::zeros(), |a, v| a + v) / n;
    let (num, den) = points.iter().zip(&d).fold((0.0, 0.0), |(a, b), (p, v)| {
        let r = p.coords - c;
        (a + r.perp(&(v - mean)), b + r.norm_squared())
    });
    let w = num / den;
    points
        .iter()
        .zip(&d)
        .map(|(p, v)| {
            let r = p.coords - c;
            (v - mean - Vector2::new(-r.y, r.x) * w).norm()
        })
        .fold(0.0, f64::max)
}

#[test]
fn rigid_motion_gives_no_traction() {
    for mesh in [
        Shape::Disk { radius: 0.05 }
            .mesh(&MeshOptions::with_size(0.006))
            .unwrap(),
        Shape::Rectangle {
            width: 0.1,
            height: 0.06,
        }
        .mesh(&MeshOptions::with_size(0.006))
        .unwrap(),
    ] {
        let bem = BemModel::new(&mesh, &material()).unwrap();
        let mut bc = BoundaryConditions::traction_free(&bem);
        // A translation plus a small rotation prescribed everywhere.
        let w = 1e-3;
        for (k, p) in bem.points.clone().iter().enumerate() {
            bc.fix(k, Vector2::new(2e-4 - w * p.y, -1e-4 + w * p.x));
        }
        let sol = bem.solve(&bc).unwrap();
        let tmax = sol.t.iter().flatten().map(|t| t.norm()).fold(0.0, f64::max);
        // Scale: the traction of a strain of the same size, E·w.
        let scale = 1e6 * w;
        assert!(
            tmax < 1e-8 * scale,
            "rigid motion gave traction {tmax} (scale {scale})"
        );
    }
}

#[test]
fn uniformly_loaded_plate_matches_the_analytic_solution() {
    let (a, b, sigma) = (0.2, 0.1, 1e3);
    let m = material();
    let mut errors = Vec::new();
    for size in [0.02, 0.01, 0.005] {
        let mesh = Shape::Rectangle { width: a, height: b }
            .mesh(&MeshOptions::with_size(size))
            .unwrap();
        let bem = BemModel::new(&mesh, &m).unwrap();
        let mut bc = BoundaryConditions::traction_free(&bem);
        for e in 0..bem.num_elements() {
            let [p, q] = bem.elements[e];
            let (pp, pq) = (bem.points[p], bem.points[q]);
            // Elements on the vertical sides x = ±a/2 carry ±σ along x.
            if (pp.x - pq.x).abs() < 1e-12 && (pp.x.abs() - a / 2.0).abs() < 1e-12 {
                bc.load_element(e, Vector2::new(sigma * pp.x.signum(), 0.0));
            }
        }
        let sol = bem.solve(&bc).unwrap();
        let exact: Vec<Vector2<f64>> = bem
            .points
            .iter()
            .map(|p| Vector2::new(sigma * p.x / m.young, -m.poisson * sigma * p.y / m.young))
            .collect();
        let scale = sigma * a / m.young;
        errors.push(rigid_free_error(&bem.points, &sol.u, &exact) / scale);
        // Interior points by Somigliana's identity.
        let x = Point2::new(0.03, -0.02);
        let ui = bem.interior_displacement(&sol, x).unwrap();
        let centre = bem.interior_displacement(&sol, Point2::origin()).unwrap();
        let rel = ui - centre;
        let want = Vector2::new(sigma * x.x / m.young, -m.poisson * sigma * x.y / m.young);
        assert!((rel - want).norm() < 1e-3 * scale, "interior {rel:?} vs {want:?}");
    }
    eprintln!("uniform plate: relative errors {errors:?}");
    // A linear field is represented exactly by linear elements: only quadrature error remains.
    assert!(errors.iter().all(|&e| e < 1e-4), "{errors:?}");
}

#[test]
fn pressurised_annulus_matches_lame_with_second_order_convergence() {
    let (ro, ri, p) = (0.05, 0.025, 1e3);
    let m = material();
    let mut errors = Vec::new();
    for size in [0.008, 0.004, 0.002] {
        let mesh = Shape::Ring {
            a: ro,
            b: ro,
            wall: ro - ri,
        }
        .mesh(&MeshOptions::with_size(size))
        .unwrap();
        let bem = BemModel::new(&mesh, &m).unwrap();
        let mut bc = BoundaryConditions::traction_free(&bem);
        for e in 0..bem.num_elements() {
            let [a, b] = bem.elements[e];
            let (pa, pb) = (bem.points[a], bem.points[b]);
            if pa.coords.norm() < 0.5 * (ro + ri) {
                // Inner boundary: the pressure pushes outward, away from the centre, on each end.
                bc.traction[e] = [pa.coords.normalize() * p, pb.coords.normalize() * p];
            }
        }
        let sol = bem.solve(&bc).unwrap();
        // Plane stress: u_r = p ri² / (E (ro² − ri²)) ((1 − ν) r + (1 + ν) ro² / r).
        let k = p * ri * ri / (m.young * (ro * ro - ri * ri));
        let exact: Vec<Vector2<f64>> = bem
            .points
            .iter()
            .map(|q| {
                let r = q.coords.norm();
                q.coords / r * (k * ((1.0 - m.poisson) * r + (1.0 + m.poisson) * ro * ro / r))
            })
            .collect();
        let scale = exact.iter().map(|v| v.norm()).fold(0.0, f64::max);
        errors.push(rigid_free_error(&bem.points, &sol.u, &exact) / scale);
    }
    let orders = order(&errors);
    eprintln!("Lamé annulus: relative errors {errors:?}, observed orders {orders:?}");
    assert!(errors[2] < 0.01, "{errors:?}");
    assert!(orders.iter().all(|&o| o > 1.5), "orders {orders:?}");
}

#[test]
fn bem_and_fem_agree_on_the_finger_setup_and_converge_together() {
    let m = Material::foam();
    let mut diffs = Vec::new();
    for size in [0.01, 0.005, 0.0025] {
        let mesh = foam_square(size);
        let pick = |p: Point2<f64>| softgrasp::grasp::snap_to_boundary(&mesh, p).unwrap();
        let (still, moving) = (pick(Point2::new(0.0, -0.05)), pick(Point2::new(0.0, 0.05)));
        let c = compare_with_fem(&mesh, &m, still, moving, 0.05).unwrap();
        let (fb, ff) = (Vector2::from(c.force_bem), Vector2::from(c.force_fem));
        eprintln!(
            "{} boundary nodes: max rel diff {:.4}, force bem {fb:?} fem {ff:?}",
            c.boundary_nodes, c.max_rel_diff
        );
        assert!((fb - ff).norm() < 0.1 * ff.norm(), "forces {fb:?} vs {ff:?}");
        diffs.push(c.max_rel_diff);
    }
    assert!(diffs[2] < 0.05, "{diffs:?}");
    assert!(
        diffs[2] < diffs[0],
        "BEM and FEM do not converge together: {diffs:?}"
    );
}

#[test]
fn bem_squeeze_engine_agrees_with_the_compliance_engine() {
    use softgrasp::grasp::{EngineKind, SqueezeSolver};
    use std::sync::Arc;
    let mesh = Arc::new(foam_square(0.004));
    let m = Material::foam();
    let fem = SqueezeSolver::new(mesh.clone(), &m, EngineKind::Compliance).unwrap();
    let bem = SqueezeSolver::new(mesh.clone(), &m, EngineKind::Bem).unwrap();
    let b = mesh.loops()[0].nodes.clone();
    let n = b.len();
    let (mut agree, mut total, mut worst) = (0, 0, 0.0f64);
    for i in (0..n).step_by(7) {
        let j = (i + n / 2 + 3) % n;
        let (a, c) = (b[i], b[j]);
        let tf = fem.grasp_test(a, c, 0.05, 0.5).unwrap();
        let tb = bem.grasp_test(a, c, 0.05, 0.5).unwrap();
        // Point loads are log-singular in both methods; forces agree to tens of percent.
        let rel = (tb.squeeze.f - tf.squeeze.f).abs() / tf.squeeze.f;
        worst = worst.max(rel);
        assert!(
            rel < 0.35,
            "forces {} vs {} ({a}, {c})",
            tb.squeeze.f,
            tf.squeeze.f
        );
        total += 1;
        agree += usize::from(tf.grasp == tb.grasp);
        // The squeeze holds the prescribed displacements exactly.
        let ds = bem.displacement_at(&tb.squeeze, a);
        let dm = bem.displacement_at(&tb.squeeze, c);
        assert!(ds.norm() < 1e-12 && (dm - tb.squeeze.d).norm() < 1e-12 * tb.squeeze.d.norm());
    }
    eprintln!("verdicts agree in {agree} of {total}; worst force difference {worst:.3}");
    assert!(agree * 10 >= total * 8, "verdicts agree in {agree} of {total}");
    // The whole field: interior points by Somigliana's identity, close to FEM's.
    let tf = fem.grasp_test(b[3], b[n / 2 + 3], 0.05, 0.5).unwrap();
    let tb = bem.grasp_test(b[3], b[n / 2 + 3], 0.05, 0.5).unwrap();
    let (uf, ub) = (fem.displacement(&tf.squeeze), bem.displacement(&tb.squeeze));
    let max = uf.iter().map(|x| x.abs()).fold(0.0, f64::max);
    let diff = uf.iter().zip(&ub).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    eprintln!(
        "whole field: max difference {:.3} of the largest displacement",
        diff / max
    );
    assert!(diff < 0.1 * max, "field diff {diff} of {max}");
}

#[test]
fn bad_input_is_refused() {
    let mesh = Shape::Disk { radius: 0.05 }
        .mesh(&MeshOptions::with_size(0.01))
        .unwrap();
    let bad = Material {
        poisson: 0.5,
        ..material()
    };
    assert!(BemModel::new(&mesh, &bad).is_err());
    let bem = BemModel::new(&mesh, &material()).unwrap();
    // Conditions for another boundary, and a finger off the boundary.
    let mut bc = BoundaryConditions::traction_free(&bem);
    bc.kind.pop();
    assert!(bem.solve(&bc).is_err());
    let inside = (0..mesh.num_vertices())
        .find(|&k| mesh.boundary_position(k).is_none())
        .unwrap();
    assert!(
        bem.finger_conditions(inside, bem.mesh_nodes[0], Vector2::new(0.0, 1e-3))
            .is_err()
    );
    // One fixed component does not hold the object: singular, reported.
    let mut bc = BoundaryConditions::traction_free(&bem);
    bc.kind[0][0] = softgrasp::bem::Prescribed::Displacement(0.0);
    assert!(matches!(bem.solve(&bc), Err(softgrasp::bem::BemError::Singular)));
}

#[test]
fn area_contact_runs_on_the_bem_engine() {
    use softgrasp::contact2d::{AreaSqueeze, AreaSqueezeParams};
    use softgrasp::grasp::{EngineKind, SqueezeSolver, snap_to_boundary};
    use std::sync::Arc;
    let mesh = Arc::new(foam_square(0.004));
    let still = snap_to_boundary(&mesh, Point2::new(0.0, -0.05)).unwrap();
    let moving = snap_to_boundary(&mesh, Point2::new(0.0, 0.05)).unwrap();
    let params = AreaSqueezeParams {
        still,
        moving,
        radius: 0.02,
        mu: 0.3,
        depth: 0.01,
        step: None,
        tolerance: None,
        newton_iterations: None,
    };
    let mut forces = Vec::new();
    for kind in [EngineKind::Compliance, EngineKind::Bem] {
        let solver = SqueezeSolver::new(mesh.clone(), &Material::foam(), kind).unwrap();
        let sq = AreaSqueeze::new(&solver, params).unwrap();
        let r = sq.run().unwrap();
        assert!(r.success, "{kind:?}: {:?}", r.reason);
        let field = sq.field(&r.final_state).unwrap();
        assert!(field.iter().all(|x| x.is_finite()));
        forces.push(r.final_state.finger_force(2).norm());
    }
    eprintln!(
        "area contact finger force: compliance {:.4} N, bem {:.4} N",
        forces[0], forces[1]
    );
    assert!((forces[0] - forces[1]).abs() < 0.1 * forces[0], "{forces:?}");
}

#[test]
fn mixed_conditions_rollers_reproduce_the_stretched_plate() {
    // Rollers: u_x = 0 (t_y = 0) on the left side, u_y = 0 (t_x = 0) on the bottom, traction σ
    // on the right, free top: u = (σ (x + a/2) / E, −ν σ (y + b/2) / E) exactly, no rigid part.
    use softgrasp::bem::Prescribed;
    let (a, b, sigma) = (0.2, 0.1, 1e3);
    let m = material();
    let mesh = Shape::Rectangle { width: a, height: b }
        .mesh(&MeshOptions::with_size(0.01))
        .unwrap();
    let bem = BemModel::new(&mesh, &m).unwrap();
    let mut bc = BoundaryConditions::traction_free(&bem);
    for (k, p) in bem.points.clone().iter().enumerate() {
        if (p.x + a / 2.0).abs() < 1e-12 {
            bc.kind[k][0] = Prescribed::Displacement(0.0);
        }
        if (p.y + b / 2.0).abs() < 1e-12 {
            bc.kind[k][1] = Prescribed::Displacement(0.0);
        }
    }
    for e in 0..bem.num_elements() {
        let [p, q] = bem.elements[e];
        let (pp, pq) = (bem.points[p], bem.points[q]);
        let on = |x: f64, y: f64| (x - y).abs() < 1e-12;
        if on(pp.x, a / 2.0) && on(pq.x, a / 2.0) {
            bc.load_element(e, Vector2::new(sigma, 0.0));
        }
        // Corners: where a roller meets another side, that side's traction component is given.
        for (end, n) in [(0, pp), (1, pq)] {
            let along_bottom = on(pp.y, -b / 2.0) && on(pq.y, -b / 2.0);
            let along_left = on(pp.x, -a / 2.0) && on(pq.x, -a / 2.0);
            if on(n.x, -a / 2.0) && !along_left {
                bc.give_end_traction(e, end, 0, 0.0); // t_x = 0 on the bottom and top
            }
            if on(n.y, -b / 2.0) && !along_bottom {
                bc.give_end_traction(e, end, 1, 0.0); // t_y = 0 on the left and right
            }
        }
    }
    let sol = bem.solve(&bc).unwrap();
    let scale = sigma * a / m.young;
    for (k, p) in bem.points.iter().enumerate() {
        let exact = Vector2::new(
            sigma * (p.x + a / 2.0) / m.young,
            -m.poisson * sigma * (p.y + b / 2.0) / m.young,
        );
        assert!(
            (sol.u[k] - exact).norm() < 1e-9 * scale,
            "node {k}: {:?} vs {exact:?}",
            sol.u[k]
        );
    }
    // The left rollers carry the load: ∫ t_x = −σ b on that side (reaction), t_y = 0 there.
    let left: Vec<usize> = (0..bem.num_nodes())
        .filter(|&k| (bem.points[k].x + a / 2.0).abs() < 1e-12)
        .collect();
    let reaction: f64 = (0..bem.num_elements())
        .filter(|&e| bem.elements[e].iter().all(|k| left.contains(k)))
        .map(|e| {
            let [p, q] = bem.elements[e];
            0.5 * (sol.t[e][0].x + sol.t[e][1].x) * (bem.points[q] - bem.points[p]).norm()
        })
        .sum();
    assert!(
        (reaction + sigma * b).abs() < 1e-6 * sigma * b,
        "reaction {reaction}"
    );
}
