//! Area contact with round fingertips (thesis Chapter 5): the event-driven squeeze.

use std::collections::HashMap;
use std::sync::Arc;

use nalgebra::Point2;
use softgrasp::contact2d::{AreaEventKind, AreaSqueeze, AreaSqueezeParams, AreaSqueezeResult, Mode};
use softgrasp::fem::Material;
use softgrasp::grasp::{EngineKind, SqueezeSolver};
use softgrasp::mesh::{MeshOptions, Outline, TriMesh2d, mesh_outline};

/// A mesh of the square [-w, w] × [-w, w] that is exactly mirror-symmetric about x = 0: the
/// right half is meshed and mirrored.
fn mirrored_square(w: f64, size: f64) -> (TriMesh2d, HashMap<usize, usize>) {
    let half = Outline::new(vec![vec![
        Point2::new(0.0, -w),
        Point2::new(w, -w),
        Point2::new(w, w),
        Point2::new(0.0, w),
    ]])
    .unwrap();
    let h = mesh_outline(&half, &MeshOptions::with_size(size)).unwrap();
    let mut verts = h.vertices().to_vec();
    let mut mirror = vec![0usize; verts.len()];
    for (i, p) in h.vertices().iter().enumerate() {
        if p.x.abs() < 1e-12 * w {
            mirror[i] = i;
        } else {
            mirror[i] = verts.len();
            verts.push(Point2::new(-p.x, p.y));
        }
    }
    let mut tris = h.triangles().to_vec();
    for t in h.triangles() {
        tris.push([mirror[t[0]], mirror[t[2]], mirror[t[1]]]);
    }
    let mesh = TriMesh2d::new(verts, tris).unwrap();
    let mut map = HashMap::new();
    for (i, &m) in mirror.iter().enumerate() {
        map.insert(i, m);
        map.insert(m, i);
    }
    (mesh, map)
}

/// The compliance engine on `mesh` and a squeeze of the top-middle node toward the
/// bottom-middle one with 0.02 m tips.
fn top_bottom(
    mesh: &TriMesh2d,
    mu: f64,
    depth: f64,
    step: Option<f64>,
) -> (SqueezeSolver, AreaSqueezeParams) {
    let solver =
        SqueezeSolver::new(Arc::new(mesh.clone()), &Material::foam(), EngineKind::Compliance).unwrap();
    let w = mesh.bounding_box().1.y;
    let top = solver.snap(Point2::new(0.0, w)).unwrap();
    let bottom = solver.snap(Point2::new(0.0, -w)).unwrap();
    let params = AreaSqueezeParams {
        still: bottom,
        moving: top,
        radius: 0.02,
        mu,
        depth,
        step,
        tolerance: None,
        newton_iterations: None,
    };
    (solver, params)
}

fn run(mesh: &TriMesh2d, mu: f64, depth: f64, step: Option<f64>) -> AreaSqueezeResult {
    let (solver, params) = top_bottom(mesh, mu, depth, step);
    AreaSqueeze::new(&solver, params).unwrap().run().unwrap()
}

#[test]
fn mirror_symmetric_setup_gives_mirror_symmetric_contacts_and_forces() {
    let (mesh, mirror) = mirrored_square(0.05, 0.005);
    let r = run(&mesh, 0.3, 0.01, None);
    assert!(r.success, "{:?}", r.reason);
    let s = &r.final_state;
    let by_node: HashMap<usize, usize> = s.contacts.iter().enumerate().map(|(i, c)| (c.node, i)).collect();
    let fmax = s.forces.iter().map(|f| f.norm()).fold(0.0, f64::max);
    for (i, c) in s.contacts.iter().enumerate() {
        let j = *by_node
            .get(&mirror[&c.node])
            .unwrap_or_else(|| panic!("mirror of contact {} is not in contact", c.node));
        let (fi, fj) = (s.forces[i], s.forces[j]);
        assert!(
            (fi.x + fj.x).abs() < 1e-6 * fmax && (fi.y - fj.y).abs() < 1e-6 * fmax,
            "forces at {} and its mirror",
            c.node
        );
        assert_eq!(
            matches!(c.mode, Mode::Slip { .. }),
            matches!(s.contacts[j].mode, Mode::Slip { .. }),
            "modes at {} and its mirror",
            c.node
        );
    }
    // Events come in mirror pairs at the same depth (up to the location tolerance).
    for e in &r.events {
        if mirror[&e.node] != e.node {
            assert!(
                r.events.iter().any(|o| o.node == mirror[&e.node]
                    && o.kind == e.kind
                    && (o.depth - e.depth).abs() < 1e-6),
                "event {e:?} has no mirror partner"
            );
        }
    }
    // Total finger forces along the squeeze axis only.
    assert!(s.finger_force(2).x.abs() < 1e-6 * s.finger_force(2).norm());
}

#[test]
fn finger_forces_balance_and_grow_with_depth() {
    let (mesh, _) = mirrored_square(0.05, 0.005);
    let r = run(&mesh, 0.5, 0.01, None);
    let s = &r.final_state;
    let (f1, f2) = (s.finger_force(1), s.finger_force(2));
    assert!(
        (f1 + f2).norm() < 1e-8 * f2.norm(),
        "Newton's third law over the object: {f1} vs {f2}"
    );
    // Moment balance about the origin.
    let m: f64 = s
        .contacts
        .iter()
        .zip(&s.forces)
        .map(|(c, f)| mesh.vertices()[c.node].coords.perp(f))
        .sum();
    assert!(m.abs() < 1e-8 * f2.norm() * 0.1);
    // The moving finger pushes down, harder as the squeeze deepens; the work is positive.
    assert!(f2.y < 0.0);
    let hist = &r.history;
    assert!(
        hist.windows(2).all(|w| w[1].1 >= w[0].1 - 1e-12),
        "force grows with depth"
    );
    assert!(r.work > 0.0);
    // Contact regions grow from a single node.
    assert!(s.contacts.iter().filter(|c| c.finger == 1).count() >= 3);
}

#[test]
fn high_friction_never_slips_and_no_friction_only_slides() {
    let (mesh, _) = mirrored_square(0.05, 0.005);
    let r = run(&mesh, 50.0, 0.01, None);
    assert!(
        r.events.iter().all(|e| e.kind == AreaEventKind::NewContact),
        "{:?}",
        r.events
    );
    assert!(r.success);
    let r = run(&mesh, 1e-4, 0.01, None);
    // Every node that comes into contact (off the symmetry axis) slides at once.
    let news: Vec<_> = r
        .events
        .iter()
        .filter(|e| e.kind == AreaEventKind::NewContact)
        .collect();
    assert!(!news.is_empty());
    for e in &news {
        assert!(
            r.events.iter().any(|s| s.node == e.node
                && s.kind == AreaEventKind::StickToSlip
                && s.depth - e.depth < 1e-6),
            "node {} did not slide at once with almost no friction",
            e.node
        );
    }
}

#[test]
fn event_depths_converge_as_the_step_is_refined() {
    let (mesh, _) = mirrored_square(0.05, 0.005);
    let first = |step: f64| {
        let r = run(&mesh, 0.3, 0.006, Some(step));
        r.events.iter().map(|e| (e.node, e.depth)).collect::<Vec<_>>()
    };
    let coarse = first(0.0006);
    let fine = first(0.00015);
    let finer = first(0.0000375);
    assert!(!finer.is_empty());
    let diff = |a: &[(usize, f64)], b: &[(usize, f64)]| {
        a.iter()
            .filter_map(|(n, d)| b.iter().find(|(m, _)| m == n).map(|(_, e)| (d - e).abs()))
            .fold(0.0, f64::max)
    };
    let (d1, d2) = (diff(&coarse, &finer), diff(&fine, &finer));
    eprintln!("event depth differences to the finest run: step 6e-4: {d1:.3e}, step 1.5e-4: {d2:.3e}");
    assert!(
        d2 <= d1 + 1e-9,
        "refining the step does not move the events away: {d1} {d2}"
    );
    assert!(d2 < 1e-5, "events located to the tolerance: {d2}");
}

/// (a) A fingertip pressed lightly on a large plate: the contact half-width matches Hertz,
/// a = sqrt(4 F' R / (π E*)) with F' the force per unit thickness and E* = E in plane stress.
/// The FEM half-width comes from the second moment of the nodal contact forces (∫x²p / ∫p =
/// a²/4 for the elliptic Hertz pressure), which does not depend on where the edge falls
/// between two nodes.
#[test]
fn light_contact_half_width_matches_hertz() {
    use softgrasp::mesh::Shape;
    let (w, h, radius) = (0.2, 0.1, 0.05);
    let mesh = Arc::new(
        Shape::Rectangle { width: w, height: h }
            .mesh(&MeshOptions::with_size(0.002))
            .unwrap(),
    );
    let mat = Material::new(5.0e4, 0.3, 0.0254, 0.0).unwrap();
    let solver = SqueezeSolver::new(mesh.clone(), &mat, EngineKind::Compliance).unwrap();
    let top = solver.snap(Point2::new(0.0, h / 2.0)).unwrap();
    let bottom = solver.snap(Point2::new(0.0, -h / 2.0)).unwrap();
    let params = AreaSqueezeParams {
        still: bottom,
        moving: top,
        radius,
        mu: 10.0,
        depth: 0.001,
        step: None,
        tolerance: None,
        newton_iterations: None,
    };
    let r = AreaSqueeze::new(&solver, params).unwrap().run().unwrap();
    let s = &r.final_state;
    let (mut m0, mut m2, mut count) = (0.0, 0.0, 0);
    for (i, c) in s.contacts.iter().enumerate().filter(|(_, c)| c.finger == 2) {
        let x = mesh.vertices()[c.node].x;
        m0 += s.forces[i].norm();
        m2 += s.forces[i].norm() * x * x;
        count += 1;
    }
    let a_fem = 2.0 * (m2 / m0).sqrt();
    let fprime = s.finger_force(2).norm() / mat.thickness;
    let a_hertz = (4.0 * fprime * radius / (std::f64::consts::PI * mat.young)).sqrt();
    eprintln!(
        "Hertz: {count} contact nodes, a_fem {a_fem:.4e} m, a_hertz {a_hertz:.4e} m, ratio {:.3}",
        a_fem / a_hertz
    );
    assert!(count >= 5, "the contact spans several nodes");
    assert!(a_hertz < 0.1 * radius, "a light contact");
    assert!(
        (a_fem / a_hertz - 1.0).abs() < 0.10,
        "a_fem {a_fem}, a_hertz {a_hertz}"
    );
}

/// (e) The final state agrees with a much finer incremental run (20× smaller steps and
/// event tolerance).
#[test]
fn final_state_agrees_with_a_much_finer_run() {
    let (mesh, _) = mirrored_square(0.05, 0.005);
    let coarse = run(&mesh, 0.3, 0.008, Some(0.0002));
    let fine = run(&mesh, 0.3, 0.008, Some(0.00001));
    let (a, b) = (&coarse.final_state, &fine.final_state);
    assert_eq!(a.contacts.len(), b.contacts.len());
    let rel = (a.finger_force(2) - b.finger_force(2)).norm() / b.finger_force(2).norm();
    eprintln!("final finger force, coarse vs 20x finer run: relative difference {rel:.2e}");
    assert!(rel < 1e-4, "{rel}");
    for (i, c) in a.contacts.iter().enumerate() {
        let j = b
            .contacts
            .iter()
            .position(|d| d.node == c.node)
            .expect("same contact set");
        assert!((a.forces[i] - b.forces[j]).norm() < 1e-3 * b.finger_force(2).norm());
    }
}

#[test]
fn the_displacement_field_puts_contact_nodes_where_the_state_says() {
    let (mesh, _) = mirrored_square(0.05, 0.005);
    let (solver, params) = top_bottom(&mesh, 0.3, 0.008, None);
    let sq = AreaSqueeze::new(&solver, params).unwrap();
    let r = sq.run().unwrap();
    let mid = r.state_at(0.004);
    assert!(mid.depth <= 0.004 && mid.depth > 0.0035);
    for s in [mid, &r.final_state] {
        let u = sq.field(s).unwrap();
        for (i, c) in s.contacts.iter().enumerate() {
            let p = mesh.vertices()[c.node] + nalgebra::Vector2::new(u[2 * c.node], u[2 * c.node + 1]);
            assert!((p - s.positions[i]).norm() < 1e-9, "node {}", c.node);
            // Every contact node lies on its fingertip.
            let o = sq.centre(c.finger, s.depth);
            assert!(((p - o).norm() - sq.radius()).abs() < 1e-9);
        }
    }
}

/// Fingers that turn while squeezing (§5.4, here with the Barrett hand of Appendix C): the
/// squeeze stays balanced and sticking nodes turn with their tips.
#[test]
fn rotating_fingers_follow_the_barrett_kinematics() {
    use softgrasp::kinematics::BarrettHand;
    let (mesh, _) = mirrored_square(0.05, 0.005);
    let (solver, params) = top_bottom(&mesh, 0.5, 0.008, None);
    let hand = BarrettHand::default();
    let sq = AreaSqueeze::new(&solver, params).unwrap();
    let d0 = (sq.centre(1, 0.0) - sq.centre(2, 0.0)).norm();
    assert!(hand.inverse(d0).is_ok() && hand.inverse(d0 - 0.008).is_ok());
    let turning = AreaSqueeze::new(&solver, params)
        .unwrap()
        .with_rotation(move |d| {
            let a = hand.alpha(d0, d0 - d).unwrap();
            [a, -a]
        });
    let (r0, r1) = (sq.run().unwrap(), turning.run().unwrap());
    let s = &r1.final_state;
    assert!((s.finger_force(1) + s.finger_force(2)).norm() < 1e-8 * s.finger_force(2).norm());
    assert!(s.alpha[0] > 0.0 && (s.alpha[0] + s.alpha[1]).abs() < 1e-15);
    // Turning tips drag their sticking nodes sideways: the result differs from fixed tips.
    assert!((r0.final_state.finger_force(2) - s.finger_force(2)).norm() > 1e-6 * s.finger_force(2).norm());
    for (i, c) in s.contacts.iter().enumerate() {
        if let Mode::Stick { theta } = c.mode {
            let a = s.alpha[(c.finger - 1) as usize];
            assert!(
                (s.angles[i] - (theta + a)).abs() < 1e-9,
                "node {} turns with its tip",
                c.node
            );
        }
    }
}
