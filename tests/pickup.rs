//! Picking a solid off the table (Chapter 6, Algorithm 2): every recorded state checked, mirror
//! equivariance, friction limits, step halving, Hertz contact, w(ρ), force closure, bad input.

use nalgebra::{Point3, Vector3};
use softgrasp::fem::SolidMaterial;
use softgrasp::mesh::{SolidShape, TetMesh3d};
use softgrasp::pickup::{
    Bodies, Body, ContactSolid, Phase, Pickup, PickupError, PickupEventKind, PickupParams, pickup,
};

/// The foam cube of the issue (0.05 m, E = 5×10⁴ Pa, ν = 0.3, 30 kg/m³), coarse for speed.
fn foam_cube(size: f64) -> TetMesh3d {
    SolidShape::Box {
        extent: [0.05, 0.05, 0.05],
    }
    .mesh(size)
    .unwrap()
}

fn foam() -> SolidMaterial {
    SolidMaterial::new(5.0e4, 0.3, 30.0).unwrap()
}

/// Fingers on the cube's ±x faces at height z.
fn cube_params(z: f64) -> PickupParams {
    let mut p = PickupParams::new([Point3::new(-0.025, 0.0, z), Point3::new(0.025, 0.0, z)], 0.01);
    p.mu_finger = 0.8;
    p.mu_table = 0.5;
    p.step = 5e-4;
    p.max_depth = 0.006;
    p.lift = 0.01;
    p.verify = true;
    p
}

fn run(mesh: &TetMesh3d, params: &PickupParams) -> Pickup {
    pickup(mesh, &foam(), params, None).unwrap()
}

#[test]
fn foam_cube_lifts_with_every_state_verified() {
    let mesh = foam_cube(0.00625);
    let r = run(&mesh, &cube_params(0.02));
    assert!(r.success, "{}", r.reason);
    assert!(r.reason.is_empty());
    assert!(r.force_closure.closure);
    assert!(r.lifted_height > 0.0);
    assert!((r.weight - 0.05f64.powi(3) * 30.0 * 9.81).abs() < 1e-3 * r.weight);
    // The phases in order: rest, squeeze, lift.
    let phases: Vec<Phase> = r.states.iter().map(|s| s.phase).collect();
    assert_eq!(phases[0], Phase::Rest);
    let first_lift = phases.iter().position(|&p| p == Phase::Lift).unwrap();
    assert!(phases[1..first_lift].iter().all(|&p| p == Phase::Squeeze));
    assert!(phases[first_lift..].iter().all(|&p| p == Phase::Lift));
    // Hanging free: the fingers carry the weight (the table force is zero).
    let last = &r.final_state().unwrap().contacts;
    assert!(!last.active().any(|p| p.body == Body::Table));
    let up = last.body_force(Body::Finger1).z + last.body_force(Body::Finger2).z;
    assert!(
        (up - r.weight).abs() < 1e-8 * r.weight.max(1.0),
        "{up} vs {}",
        r.weight
    );
    // The table contacts break during the lift.
    assert!(
        r.events
            .iter()
            .any(|e| e.phase == Phase::Lift && e.body == Body::Table && e.kind == PickupEventKind::Break)
    );
    // w(ρ) is non-decreasing until the lift and reaches the weight there.
    let w: Vec<f64> = r.liftable_weight.iter().map(|l| l.w).collect();
    assert!(w.windows(2).all(|p| p[1] >= p[0]), "{w:?}");
    assert!(*w.last().unwrap() >= r.weight);
    let depths: Vec<f64> = r.liftable_weight.iter().map(|l| l.depth).collect();
    assert!(depths.windows(2).all(|p| p[1] > p[0]));
    assert_eq!(r.lift_depth, depths.last().copied());
}

/// The mirror image x → −x of a mesh (node numbering kept).
fn mirrored(mesh: &TetMesh3d) -> TetMesh3d {
    let v = mesh
        .vertices()
        .iter()
        .map(|p| Point3::new(-p.x, p.y, p.z))
        .collect();
    TetMesh3d::new(v, mesh.tets().to_vec()).unwrap()
}

#[test]
fn mirrored_object_and_placement_give_mirrored_forces_and_events() {
    // An off-centre placement so that the answer is not symmetric by itself.
    let mesh = foam_cube(0.00625);
    let mut p = cube_params(0.02);
    p.at = [
        Point3::new(-0.025, 0.00625, 0.01875),
        Point3::new(0.025, -0.00625, 0.025),
    ];
    p.verify = false;
    let a = run(&mesh, &p);
    let mesh_m = mirrored(&mesh);
    let mut q = p.clone();
    q.at = p.at.map(|x| Point3::new(-x.x, x.y, x.z));
    let b = run(&mesh_m, &q);
    assert_eq!(a.success, b.success);
    assert_eq!(a.finger_nodes, b.finger_nodes);
    let key = |r: &Pickup| {
        let mut e: Vec<(usize, Body, PickupEventKind, Phase, i64)> = r
            .events
            .iter()
            .map(|e| {
                (
                    e.node,
                    e.body,
                    e.kind,
                    e.phase,
                    ((e.depth + e.lift) / 5e-4).round() as i64,
                )
            })
            .collect();
        e.sort_by_key(|x| (x.0, x.1, x.4));
        e
    };
    assert_eq!(key(&a), key(&b));
    let mirror = |v: Vector3<f64>| Vector3::new(-v.x, v.y, v.z);
    let (fa, fb) = (
        &a.final_state().unwrap().contacts,
        &b.final_state().unwrap().contacts,
    );
    for body in [Body::Finger1, Body::Finger2, Body::Table] {
        let (x, y) = (mirror(fa.body_force(body)), fb.body_force(body));
        assert!((x - y).norm() < 1e-6 * x.norm().max(1e-3), "{body:?}: {x} vs {y}");
    }
}

#[test]
fn large_friction_gives_no_finger_slip_events() {
    // With μ large the fingers never slip. Table nodes still slip for any finite μ where the
    // squeeze lifts them off (f_N → 0 with a tangential force left), but fewer of them.
    let mesh = foam_cube(0.00625);
    let slips = |mu: f64| {
        let mut p = cube_params(0.02);
        p.mu_finger = mu;
        p.mu_table = mu;
        let r = run(&mesh, &p);
        assert!(r.success, "μ = {mu}: {}", r.reason);
        let slip = |e: &&softgrasp::pickup::Event| {
            matches!(
                e.kind,
                PickupEventKind::StickToSlip | PickupEventKind::SlipToStick
            )
        };
        let fingers = r
            .events
            .iter()
            .filter(slip)
            .filter(|e| e.body != Body::Table)
            .count();
        let table = r
            .events
            .iter()
            .filter(slip)
            .filter(|e| e.body == Body::Table)
            .count();
        (fingers, table)
    };
    let (f_large, t_large) = slips(5.0);
    assert_eq!(f_large, 0, "finger slip events with μ = 5");
    let (_, t_small) = slips(0.3);
    assert!(
        t_large < t_small,
        "table slips: {t_large} at μ = 5, {t_small} at μ = 0.3"
    );
}

#[test]
fn small_friction_fails_to_lift_with_a_reason() {
    let mesh = foam_cube(0.00625);
    let mut p = cube_params(0.02);
    p.mu_finger = 0.005;
    p.max_depth = 0.003;
    let r = run(&mesh, &p);
    assert!(!r.success);
    assert!(
        r.reason.contains("squeeze limit") || r.reason.contains("slides"),
        "{}",
        r.reason
    );
    assert_eq!(r.lift_depth, None);
    assert!(r.liftable_weight.iter().all(|l| l.w < r.weight));
}

#[test]
fn halving_the_step_keeps_the_lift_depth_and_final_forces() {
    let mesh = foam_cube(0.00625);
    let mut p = cube_params(0.02);
    p.verify = false;
    let a = run(&mesh, &p);
    p.step *= 0.5;
    let b = run(&mesh, &p);
    assert!(a.success && b.success);
    // Events are located to the step (EVENT_TOLERANCE = 1 step), and w(ρ) is tested at every
    // step: the lift starts within one coarse step.
    let (da, db) = (a.lift_depth.unwrap(), b.lift_depth.unwrap());
    assert!((da - db).abs() <= 5e-4 + 1e-12, "{da} vs {db}");
    // At the depths both runs visit, the finger forces agree to the path error of friction.
    let mut compared = 0;
    for sa in a.states.iter().filter(|s| s.phase == Phase::Squeeze) {
        let Some(sb) = b
            .states
            .iter()
            .find(|s| s.phase == Phase::Squeeze && (s.depth - sa.depth).abs() < 1e-12)
        else {
            continue;
        };
        for body in [Body::Finger1, Body::Finger2] {
            let fa = sa.contacts.body_force(body);
            let fb = sb.contacts.body_force(body);
            let rel = (fa - fb).norm() / fa.norm().max(1e-9);
            eprintln!("depth {:.4e} {body:?}: |ΔF|/|F| = {rel:.3e}", sa.depth);
            assert!(rel <= 0.01, "depth {} {body:?}: {fa} vs {fb}", sa.depth);
        }
        compared += 1;
    }
    assert!(compared >= 3, "{compared} common depths");
}

#[test]
fn rigid_sphere_into_an_elastic_block_follows_hertz() {
    // A block 0.08 × 0.08 × 0.04 m graded toward the top centre, pressed by a frictionless
    // sphere of R = 0.04 m; the block rests on the (sticking) table with a tiny weight.
    let (hx, h) = (0.04, 0.04);
    let uniform = SolidShape::Box {
        extent: [2.0 * hx, 2.0 * hx, h],
    }
    .mesh(0.08 / 24.0)
    .unwrap();
    let grade = |x: f64, half: f64| x.signum() * half * (x.abs() / half).powf(2.5);
    let v: Vec<Point3<f64>> = uniform
        .vertices()
        .iter()
        .map(|p| Point3::new(grade(p.x, hx), grade(p.y, hx), h - h * ((h - p.z) / h).powf(2.5)))
        .collect();
    let mesh = TetMesh3d::new(v, uniform.tets().to_vec()).unwrap();
    let (young, nu) = (1.0e5, 0.3);
    let material = SolidMaterial::new(young, nu, 4.0).unwrap();
    let radius = 0.04;
    let vtx = mesh.vertices();
    let candidates: Vec<usize> = mesh
        .surface_nodes()
        .iter()
        .copied()
        .filter(|&k| vtx[k].z < 1e-12 || (vtx[k].z > h - 1e-12 && vtx[k].x.hypot(vtx[k].y) < 0.014))
        .collect();
    let model = ContactSolid::new(&mesh, &material, 0.0, 1.0, &candidates).unwrap();
    let at = |d: f64| Bodies {
        table: true,
        fingers: [Some(Point3::new(0.0, 0.0, h + radius - d)), None],
        radius,
    };
    let e_star = young / (1.0 - nu * nu);
    let mut state = model.initial_state(at(0.0));
    state.gamma = 1.0;
    let mut d: f64 = 0.0;
    for target in [5e-4, 1e-3] {
        // Small steps toward each depth (the contact grows gradually).
        while d < target - 1e-12 {
            d = (d + 2.5e-4).min(target);
            state = model.solve(&state, at(d), 1.0, 0.005).unwrap();
        }
        let f = state.body_force(Body::Finger1).z.abs();
        let hertz = 4.0 / 3.0 * e_star * radius.sqrt() * d.powf(1.5);
        // The block is a layer of thickness h bonded to the (sticking) table, not a half-space:
        // its finite thickness stiffens it by the factor of Dimitriadis et al. (Biophys. J.
        // 2002, bonded layer, their α₀ and β₀ for this ν) in χ = √(R d)/h (≈ 1.11 here).
        let chi = (radius * d).sqrt() / h;
        let a0 = -(1.2876 - 1.4678 * nu + 1.3442 * nu * nu) / (1.0 - nu);
        let b0 = (0.6387 - 1.0277 * nu + 1.5164 * nu * nu) / (1.0 - nu);
        let pi = std::f64::consts::PI;
        let layer = 1.0 - 2.0 * a0 / pi * chi + 4.0 * a0 * a0 / (pi * pi) * chi * chi
            - 8.0 / pi.powi(3) * (a0.powi(3) + 4.0 * pi * pi / 15.0 * b0) * chi.powi(3);
        let expected = hertz * layer;
        let err = (f - expected).abs() / expected;
        eprintln!(
            "d = {d}: F = {f:.5} N, Hertz {hertz:.5} N, with the layer factor {layer:.4} {expected:.5} N ({:+.1} %)",
            100.0 * (f / expected - 1.0)
        );
        assert!(
            err < 0.15,
            "d = {d}: F = {f} N, expected {expected} N ({:.1} %)",
            100.0 * err
        );
    }
}

#[test]
fn force_closure_verdicts_through_the_pickup() {
    let mesh = foam_cube(0.00625);
    // Antipodal with the table: force closure.
    let p = cube_params(0.02);
    let r = run(&mesh, &p);
    assert!(r.force_closure.closure);
    // Both fingers on the same face: no force closure, and the report says so.
    let mut q = cube_params(0.02);
    q.at = [
        Point3::new(0.025, -0.0125, 0.01875),
        Point3::new(0.025, 0.0125, 0.03125),
    ];
    q.dirs = Some([Vector3::new(-1.0, 0.0, 0.0), Vector3::new(-1.0, 0.0, 0.0)]);
    let r = run(&mesh, &q);
    assert!(!r.force_closure.closure);
    assert!(!r.success);
    assert!(r.reason.contains("force closure"), "{}", r.reason);
    assert_eq!(r.states.len(), 1, "no squeeze without force closure");
}

#[test]
fn bad_input_is_a_clear_error() {
    let mesh = foam_cube(0.00625);
    let m = foam();
    let err = |p: &PickupParams| pickup(&mesh, &m, p, None).unwrap_err();
    // A point off the surface.
    let mut p = cube_params(0.02);
    p.at[0] = Point3::new(0.0, 0.0, 0.025);
    assert!(
        matches!(err(&p), PickupError::NotOnSurface { index: 0, .. }),
        "{}",
        err(&p)
    );
    // Coincident fingers.
    let mut p = cube_params(0.02);
    p.at[1] = p.at[0];
    let e = err(&p);
    assert!(matches!(e, PickupError::CoincidentFingers { .. }), "{e}");
    // μ < 0, R ≤ 0, NaN.
    for f in [
        (|p: &mut PickupParams| p.mu_finger = -0.1) as fn(&mut PickupParams),
        |p| p.mu_table = f64::NAN,
        |p| p.radius = 0.0,
        |p| p.radius = -0.01,
        |p| p.step = f64::NAN,
    ] {
        let mut p = cube_params(0.02);
        f(&mut p);
        let e = err(&p);
        assert!(matches!(e, PickupError::Invalid { .. }), "{e}");
        assert!(!e.to_string().is_empty());
    }
    // A fingertip that would cut through the table.
    let mut p = cube_params(0.005);
    p.radius = 0.01;
    assert!(matches!(
        err(&p),
        PickupError::FingerThroughTable { index: 1, .. }
    ));
    // A resting triangle that does not exist, or one the object cannot rest on: a torus on a
    // triangle of its inner (hole) side.
    let mut p = cube_params(0.02);
    p.resting_triangle = Some(1_000_000);
    assert!(matches!(err(&p), PickupError::NoSuchTriangle { .. }));
    let torus = SolidShape::Torus {
        radius: 0.04,
        tube: 0.015,
    }
    .mesh(0.006)
    .unwrap();
    let tv = torus.vertices();
    let inner = torus
        .surface_triangles()
        .iter()
        .position(|t| t.iter().all(|&k| tv[k].x.hypot(tv[k].y) < 0.03))
        .unwrap();
    let mut p = PickupParams::new(
        [tv[torus.surface_nodes()[0]], tv[torus.surface_nodes()[5]]],
        0.005,
    );
    p.resting_triangle = Some(inner);
    let e = pickup(&torus, &m, &p, None).unwrap_err();
    assert!(matches!(e, PickupError::CannotRestOn { .. }), "{e}");
    // A bad material.
    let bad = SolidMaterial {
        young: -1.0,
        ..foam()
    };
    assert!(pickup(&mesh, &bad, &cube_params(0.02), None).is_err());
}

#[test]
fn the_default_resting_triangle_of_a_curved_mesh_is_a_hull_facet() {
    // Below the centre of mass of a stuffed sphere the lowest triangle is often not a facet of
    // the convex hull (a node µm lower beside it); the default must still find a resting pose.
    let sphere = SolidShape::Sphere { radius: 0.03 }.mesh(0.008).unwrap();
    let c = sphere.centroid();
    let mut p = PickupParams::new(
        [
            Point3::new(c.x - 0.03, c.y, c.z),
            Point3::new(c.x + 0.03, c.y, c.z),
        ],
        0.008,
    );
    p.max_depth = 5e-4;
    p.step = 5e-4;
    p.lift = 5e-4;
    let r = pickup(&sphere, &foam(), &p, None).unwrap();
    let posed = r.mesh.vertices();
    let t = r.table_triangle.nodes;
    for k in t {
        assert!(posed[k].z.abs() < 1e-12);
    }
    assert!(posed.iter().all(|q| q.z > -1e-12));
}

/// A foam cube on the table pressed from +x by one fingertip, its contact model built with
/// the candidates' compliance computed by `method`, stepped to 1.5 mm; the states on the way.
fn pressed_cube(
    method: softgrasp::solve::ComplianceMethod,
) -> (ContactSolid, Vec<softgrasp::pickup::ContactSolution>) {
    let mesh = foam_cube(0.00625);
    let v = mesh.vertices();
    let candidates: Vec<usize> = mesh
        .surface_nodes()
        .iter()
        .copied()
        .filter(|&k| {
            v[k].z < 1e-12
                || (v[k].x > 0.025 - 1e-12 && (v[k] - Point3::new(0.025, 0.0, 0.025)).norm() < 0.012)
        })
        .collect();
    let options = softgrasp::solve::ComplianceOptions {
        method,
        ..Default::default()
    };
    let model = ContactSolid::with_compliance(&mesh, &foam(), 0.8, 0.5, &candidates, &options).unwrap();
    let radius = 0.01;
    let at = |d: f64| Bodies {
        table: true,
        fingers: [Some(Point3::new(0.025 + radius - d, 0.0, 0.025)), None],
        radius,
    };
    let mut state = model.initial_state(at(0.0));
    state.gamma = 1.0;
    state = model.solve(&state, at(0.0), 1.0, 0.002).unwrap();
    let mut states = vec![state.clone()];
    for k in 1..=6 {
        state = model.solve(&state, at(2.5e-4 * k as f64), 1.0, 0.002).unwrap();
        states.push(state.clone());
    }
    (model, states)
}

fn assert_same_states(
    a: &[softgrasp::pickup::ContactSolution],
    b: &[softgrasp::pickup::ContactSolution],
    tol: f64,
    what: &str,
) {
    assert_eq!(a.len(), b.len());
    for (k, (sa, sb)) in a.iter().zip(b).enumerate() {
        let scale = sa.pairs.iter().map(|p| p.force.norm()).fold(1e-12, f64::max);
        for pa in sa.active() {
            let pb = sb
                .pairs
                .iter()
                .find(|q| q.node == pa.node && q.body == pa.body)
                .unwrap_or_else(|| panic!("{what}: state {k}: pair ({}, {:?}) missing", pa.node, pa.body));
            assert_eq!(
                pa.status, pb.status,
                "{what}: state {k}: status of node {} on {:?}",
                pa.node, pa.body
            );
            let d = (pa.force - pb.force).norm() / scale;
            assert!(
                d < tol,
                "{what}: state {k}: node {} on {:?}: forces differ by {d:e} relative",
                pa.node,
                pa.body
            );
        }
        assert_eq!(
            sa.active().count(),
            sb.active().count(),
            "{what}: state {k}: active pairs"
        );
    }
}

#[test]
fn the_schur_complement_compliance_gives_the_contact_states_of_one_solve_per_dof() {
    use softgrasp::solve::ComplianceMethod;
    let (schur, a) = pressed_cube(ComplianceMethod::Schur);
    let (solves, b) = pressed_cube(ComplianceMethod::Solves);
    assert!(a.last().unwrap().active().any(|p| p.body == Body::Finger1));
    // The Newton tolerance (1e-10 of the force scale) bounds the difference, not the compliance.
    assert_same_states(&a, &b, 1e-8, "schur vs solves");
    let (ua, ub) = (
        schur.field(a.last().unwrap()).unwrap(),
        solves.field(b.last().unwrap()).unwrap(),
    );
    let umax = ub.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let d = ua.iter().zip(&ub).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(d < 1e-8 * umax, "fields differ by {d:e} (max {umax:e})");
}

#[test]
fn a_predicted_start_gives_the_state_of_a_plain_start() {
    use softgrasp::solve::ComplianceMethod;
    let (model, states) = pressed_cube(ComplianceMethod::Schur);
    let radius = 0.01;
    let at = |d: f64| Bodies {
        table: true,
        fingers: [Some(Point3::new(0.025 + radius - d, 0.0, 0.025)), None],
        radius,
    };
    let prev = &states[4];
    let plain = model.solve(prev, at(1.75e-3), 1.0, 0.002).unwrap();
    // Guesses: a linear extrapolation, a far-off one (forces tripled) and a non-finite one.
    let mut extrapolated = prev.clone();
    for p in &mut extrapolated.pairs {
        if let Some(q) = states[3]
            .pairs
            .iter()
            .find(|q| q.node == p.node && q.body == p.body)
        {
            p.force += (p.force - q.force) * 2.0;
        }
    }
    let mut far = prev.clone();
    for p in &mut far.pairs {
        p.force *= 3.0;
    }
    let mut nan = prev.clone();
    nan.rigid[0] = f64::NAN;
    if let Some(p) = nan.pairs.first_mut() {
        p.force.x = f64::NAN;
    }
    for (what, guess) in [("extrapolated", &extrapolated), ("far", &far), ("nan", &nan)] {
        let s = model
            .solve_from(prev, at(1.75e-3), 1.0, 0.002, Some(guess))
            .unwrap();
        assert_same_states(std::slice::from_ref(&plain), std::slice::from_ref(&s), 1e-8, what);
    }
}

#[test]
fn the_coarse_built_in_sphere_rests_on_its_facet_and_is_lifted() {
    // 367 vertices: it touches the table at its resting triangle's corners alone, where every
    // table pair starts on the free branch (Newton's system was singular: "the contacts do not
    // hold the object in place").
    let sphere = softgrasp::scene::builtin_solid("sphere").unwrap();
    assert_eq!(sphere.num_vertices(), 367);
    let mut p = PickupParams::new(
        [Point3::new(-0.05, 0.0, 0.05), Point3::new(0.05, 0.0, 0.05)],
        0.02,
    );
    p.verify = true;
    let r = pickup(&sphere, &SolidMaterial::sphere(), &p, None).unwrap();
    assert!(
        r.rest_table_contacts >= 3,
        "{} table contacts at rest",
        r.rest_table_contacts
    );
    assert!(r.success, "{}", r.reason);
    assert!(r.lifted_height > 0.0);
}
