//! Area contact with round fingertips (thesis Chapter 5): the event-driven squeeze.

use std::collections::HashMap;
use std::sync::Arc;

use nalgebra::Point2;
use softgrasp::contact::{AreaSqueeze, AreaSqueezeParams, AreaSqueezeResult, EventKind, Mode};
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

fn run(mesh: &TriMesh2d, mu: f64, depth: f64, step: Option<f64>) -> AreaSqueezeResult {
    let solver =
        SqueezeSolver::new(Arc::new(mesh.clone()), &Material::foam(), EngineKind::Compliance).unwrap();
    let w = mesh.bounding_box().1.y;
    let top = solver.snap(Point2::new(0.0, w)).unwrap();
    let bottom = solver.snap(Point2::new(0.0, -w)).unwrap();
    AreaSqueeze::new(
        &solver,
        AreaSqueezeParams {
            still: bottom,
            moving: top,
            radius: 0.02,
            mu,
            depth,
            step,
            tolerance: None,
        },
    )
    .unwrap()
    .run()
    .unwrap()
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
        r.events.iter().all(|e| e.kind == EventKind::NewContact),
        "{:?}",
        r.events
    );
    assert!(r.success);
    let r = run(&mesh, 1e-4, 0.01, None);
    // Every node that comes into contact (off the symmetry axis) slides at once.
    let news: Vec<_> = r
        .events
        .iter()
        .filter(|e| e.kind == EventKind::NewContact)
        .collect();
    assert!(!news.is_empty());
    for e in &news {
        assert!(
            r.events
                .iter()
                .any(|s| s.node == e.node && s.kind == EventKind::StickToSlip && s.depth - e.depth < 1e-6),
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
