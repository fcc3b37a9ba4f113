//! Regression tests for the known defects of issue 17: each test is named for the defect it
//! pins (a NaN that passed for a grasp, a panic or an abort on bad input, unbounded work, a
//! silent wrong answer).

use std::sync::Arc;
use std::time::{Duration, Instant};

use nalgebra::{Point2, Vector2};
use softgrasp::bem::{BemError, BemModel, BoundaryConditions};
use softgrasp::fem::Material;
use softgrasp::grasp::{EngineKind, EngineOptions, GraspError, SqueezeSolver};
use softgrasp::mesh::{MeshOptions, Outline, TriMesh2d, mesh_outline};
use softgrasp::thin_ring::{Ring, RingError};

fn square(w: f64, size: f64) -> TriMesh2d {
    let o = Outline::new(vec![vec![
        Point2::new(-w, -w),
        Point2::new(w, -w),
        Point2::new(w, w),
        Point2::new(-w, w),
    ]])
    .unwrap();
    mesh_outline(&o, &MeshOptions::with_size(size)).unwrap()
}

fn solver(kind: EngineKind) -> SqueezeSolver {
    SqueezeSolver::new(Arc::new(square(0.05, 0.01)), &Material::foam(), kind).unwrap()
}

fn fingers(s: &SqueezeSolver) -> (usize, usize) {
    (
        s.snap(Point2::new(-0.05, 0.0)).unwrap(),
        s.snap(Point2::new(0.05, 0.0)).unwrap(),
    )
}

#[test]
fn nan_half_angle_is_never_a_grasp() {
    for kind in [EngineKind::Compliance, EngineKind::Spectral] {
        let s = solver(kind);
        let (a, b) = fingers(&s);
        let sq = s.pure_squeeze(a, b, 0.05).unwrap();
        // Before: every comparison with NaN was false and the placement counted as a grasp.
        let t = s.test_squeeze(sq.clone(), f64::NAN);
        assert!(!t.grasp, "{kind:?}: a NaN half-angle gave a grasp");
        assert!(!t.rigid_grasp());
        assert!(matches!(
            s.try_test_squeeze(sq.clone(), f64::NAN),
            Err(GraspError::InvalidHalfAngle(_))
        ));
        for bad in [-0.1, std::f64::consts::FRAC_PI_2, f64::INFINITY] {
            assert!(s.try_test_squeeze(sq.clone(), bad).is_err(), "{bad}");
        }
        // A sane half-angle still gives the usual verdict.
        assert!(s.try_test_squeeze(sq, 0.8f64.atan()).unwrap().grasp);
    }
}

#[test]
fn nan_squeeze_is_never_a_grasp_and_gives_an_error() {
    for kind in [EngineKind::Compliance, EngineKind::Spectral] {
        let s = solver(kind);
        let (a, b) = fingers(&s);
        let sq = s.pure_squeeze(a, b, 0.05).unwrap().scaled(f64::NAN);
        // Before: the NaN deformation gave NaN cone angles, which passed every cone check.
        let t = s.test_squeeze(sq.clone(), 0.5);
        assert!(!t.grasp, "{kind:?}: a NaN squeeze gave a grasp");
        assert!(matches!(
            s.try_test_squeeze(sq, 0.5),
            Err(GraspError::NonFiniteSqueeze { .. })
        ));
    }
}

#[test]
fn displacement_of_a_nan_squeeze_does_not_panic() {
    // Without stored columns the compliance engine solves for the field; the NaN load made
    // `pinv.apply(..).expect(..)` panic before.
    let mut opts = EngineOptions::default();
    opts.compliance.columns_budget_bytes = 0;
    let mesh = Arc::new(square(0.05, 0.01));
    for s in [
        SqueezeSolver::with_options(mesh.clone(), &Material::foam(), EngineKind::Compliance, &opts).unwrap(),
        SqueezeSolver::new(mesh.clone(), &Material::foam(), EngineKind::Spectral).unwrap(),
        SqueezeSolver::new(mesh.clone(), &Material::foam(), EngineKind::Bem).unwrap(),
    ] {
        let (a, b) = fingers(&s);
        let sq = s.pure_squeeze(a, b, 0.05).unwrap();
        let bad = sq.scaled(f64::NAN);
        let u = s.displacement(&bad);
        assert_eq!(u.len(), 2 * mesh.num_vertices());
        assert!(u.iter().all(|x| x.is_nan()));
        assert!(matches!(
            s.try_displacement(&bad),
            Err(GraspError::NonFiniteSqueeze { .. })
        ));
        assert!(s.displacement_at(&bad, a).x.is_nan());
        // A squeeze of another engine (no P for the spectral one) is an error, not a panic.
        let other = solver(EngineKind::Compliance);
        let foreign = other.pure_squeeze(a, b, 0.05).unwrap();
        if s.kind() == EngineKind::Spectral {
            assert!(matches!(
                s.try_displacement(&foreign),
                Err(GraspError::ForeignSqueeze)
            ));
        }
        assert!(s.try_displacement(&sq).unwrap().iter().all(|x| x.is_finite()));
    }
}

#[test]
fn general_squeeze_with_the_same_node_twice_is_coincident_fingers() {
    let s = solver(EngineKind::Compliance);
    let (a, _) = fingers(&s);
    // Before: InvalidRho(NaN) from the zero contact distance.
    assert_eq!(
        s.general_squeeze(a, a, Vector2::new(0.001, 0.0)).unwrap_err(),
        GraspError::CoincidentFingers { node: a }
    );
}

#[test]
fn ellipse_ring_with_fewer_than_eight_nodes_is_refused() {
    // Before: n < 8 was sampled at 8 points and truncated to n, an open arc.
    for n in [4, 5, 7] {
        assert_eq!(
            Ring::ellipse(0.08, 0.05, n, 1.8e-3, 0.012, 5e7, 1e3).unwrap_err(),
            RingError::TooFewEllipseNodes(n)
        );
    }
    for n in [8, 9, 13] {
        let r = Ring::ellipse(0.08, 0.05, n, 1.8e-3, 0.012, 5e7, 1e3).unwrap();
        assert_eq!(r.len(), n);
        // Closed: the nodes go once around (equal spacing, the last near the first).
        let gaps: Vec<f64> = (0..n)
            .map(|k| (r.nodes()[(k + 1) % n] - r.nodes()[k]).norm())
            .collect();
        let (lo, hi) = gaps
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &g| (a.min(g), b.max(g)));
        assert!(hi < 1.5 * lo, "n = {n}: gaps {gaps:?}");
    }
    assert!(Ring::ellipse(f64::NAN, 0.05, 20, 1.8e-3, 0.012, 5e7, 1e3).is_err());
}

#[test]
fn ring_checks_cannot_be_bypassed_and_refuse_non_finite_nodes() {
    // The fields are private (a struct literal no longer compiles outside the crate); the
    // constructor refuses what the fields used to let through.
    let mut nodes: Vec<Point2<f64>> = (0..12)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / 12.0;
            Point2::new(t.cos(), t.sin())
        })
        .collect();
    nodes[3].x = f64::NAN;
    assert!(matches!(
        Ring::new(nodes, 1e-3, 1e-2, 1e6, 0.0),
        Err(RingError::NonFiniteNode { index: 3, .. })
    ));
    let line: Vec<Point2<f64>> = (0..6).map(|k| Point2::new(k as f64, 0.0)).collect();
    assert_eq!(
        Ring::new(line, 1e-3, 1e-2, 1e6, 0.0).unwrap_err(),
        RingError::ZeroArea
    );
}

#[test]
fn bem_interior_displacement_outside_the_object_is_an_error() {
    let mesh = square(0.05, 0.02);
    let bem = BemModel::new(&mesh, &Material::foam()).unwrap();
    // Uniaxial tension on the vertical sides.
    let mut bc = BoundaryConditions::traction_free(&bem);
    for e in 0..bem.num_elements() {
        let [p, q] = bem.elements[e];
        let (pp, pq) = (bem.points[p], bem.points[q]);
        if (pp.x - pq.x).abs() < 1e-12 && (pp.x.abs() - 0.05).abs() < 1e-12 {
            bc.load_element(e, Vector2::new(100.0 * pp.x.signum(), 0.0));
        }
    }
    let sol = bem.solve(&bc).unwrap();
    assert!((bem.winding_number(Point2::new(0.01, 0.0)).unwrap() - 1.0).abs() < 1e-9);
    assert!(bem.interior_displacement(&sol, Point2::new(0.01, 0.01)).is_ok());
    // Before: ≈ 0 came back outside the object, a silently wrong displacement.
    for outside in [
        Point2::new(0.2, 0.0),
        Point2::new(0.0, -0.3),
        Point2::new(0.051, 0.0),
        Point2::new(0.05, 0.0),
        Point2::new(f64::NAN, 0.0),
    ] {
        assert!(
            matches!(
                bem.interior_displacement(&sol, outside),
                Err(BemError::NotInterior(..))
            ),
            "{outside}"
        );
    }
}

#[test]
fn msh_with_a_huge_node_count_is_a_clean_error() {
    // Before: Vec::with_capacity(count) with the count from the header aborted the process.
    let text = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n18446744073709551615\n1 0 0 0\n$EndNodes\n";
    assert!(softgrasp::io::parse_msh(text).is_err());
    let text = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4000000000000\n1 0 0 0\n$EndNodes\n";
    assert!(softgrasp::io::parse_msh(text).is_err());
    let text = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 99999999999999 1 99999999999999\n2 1 0 99999999999999\n1\n0 0 0\n$EndNodes\n";
    assert!(softgrasp::io::parse_msh(text).is_err());
}

#[test]
fn msh_element_tag_count_overflow_is_a_clean_error() {
    // Before: 3 + ntags + 3 overflowed for ntags near usize::MAX.
    let text = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n3\n1 0 0 0\n2 1 0 0\n3 0 1 0\n$EndNodes\n\
                $Elements\n1\n1 2 18446744073709551615 0 1 2 3\n$EndElements\n";
    assert!(softgrasp::io::parse_msh(text).is_err());
    let text = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n3\n1 0 0 0\n2 1 0 0\n3 0 1 0\n$EndNodes\n\
                $Elements\n1\n1 2 -1 0 1 2 3\n$EndElements\n";
    assert!(softgrasp::io::parse_msh(text).is_err());
}

#[test]
fn svg_with_a_huge_circle_is_refused_quickly() {
    // Found by mutating a small SVG: r = 1e308 (and two identical circles) kept `info` busy
    // for over a minute, allocating.
    let text = r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">
  <rect x="5" y="5" width="90" height="90"/>
  <circle cx="50" cy="50" r="1e308"/>
  <circle cx="50" cy="50" r="20"/>
  <circle cx="50" cy="50" r="20"/>
</svg>"#;
    let t = Instant::now();
    let r = softgrasp::io::parse_svg(text, &softgrasp::io::SvgOptions::default());
    assert!(r.is_err(), "accepted {r:?}");
    assert!(t.elapsed() < Duration::from_secs(2), "took {:?}", t.elapsed());
    // A large transform of a sane circle, and non-finite attributes.
    for bad in [
        r#"<svg><g transform="scale(1e300)"><circle cx="0" cy="0" r="1e10"/></g></svg>"#,
        r#"<svg><circle cx="0" cy="0" r="inf"/></svg>"#,
        r#"<svg><circle cx="NaN" cy="0" r="1"/></svg>"#,
        r#"<svg><polygon points="0,0 1e400,0 0,1"/></svg>"#,
    ] {
        let t = Instant::now();
        assert!(
            softgrasp::io::parse_svg(bad, &softgrasp::io::SvgOptions::default()).is_err(),
            "{bad}"
        );
        assert!(t.elapsed() < Duration::from_secs(2), "{bad}: {:?}", t.elapsed());
    }
    // A large but sane circle still loads, with a bounded number of points.
    let ok = r#"<svg><circle cx="0" cy="0" r="1e9"/></svg>"#;
    let o = softgrasp::io::parse_svg(ok, &softgrasp::io::SvgOptions::default()).unwrap();
    assert!(o.loops()[0].len() < 100_000);
}

#[test]
fn barrett_rotation_sense_does_not_depend_on_the_order_of_the_placements() {
    use softgrasp::kinematics::rotation_senses;
    let (left, right) = (Point2::new(-0.05, 0.0), Point2::new(0.05, 0.0));
    // Before: [α, −α] for (still, moving) whatever their sides, so swapping --at flipped the
    // sense of each physical finger.
    let [s_left, s_right] = rotation_senses(left, right);
    let [s_right2, s_left2] = rotation_senses(right, left);
    assert_eq!((s_left, s_right), (s_left2, s_right2));
    assert_eq!(s_left, -s_right);
    // Vertical placements: the lower finger takes the left finger's sense.
    let (low, high) = (Point2::new(0.0, -0.05), Point2::new(0.0, 0.05));
    assert_eq!(rotation_senses(low, high)[0], rotation_senses(high, low)[1]);
}

fn foam_square_problem(mu: f64, max_rounds: usize, offset: f64) -> softgrasp::plan::SolidProblem {
    use softgrasp::plan::{SolidLiftParams, SolidProblem};
    let mesh = Arc::new(square(0.05, 0.01));
    let fingers = [
        softgrasp::grasp::snap_to_boundary(&mesh, Point2::new(-0.05, offset)).unwrap(),
        softgrasp::grasp::snap_to_boundary(&mesh, Point2::new(0.05, -offset)).unwrap(),
    ];
    let params = SolidLiftParams {
        fingers,
        radius: 0.02,
        mu,
        kappa: 1.0,
        depth: 0.005,
        max_rounds,
        tolerance: 1e-9,
    };
    SolidProblem::new(mesh, &Material::foam(), params).unwrap()
}

#[test]
fn solid_plan_refuses_a_failed_squeeze_instead_of_planning_on_its_partial_state() {
    // Almost no friction and an oblique contact segment: the contacts slide and the squeeze
    // stops early (the object escapes). Before: its partial final state became the contact
    // estimate.
    let p = foam_square_problem(1e-4, 8, 0.03);
    match p.estimate(0.005) {
        Err(softgrasp::plan::PlanError::SqueezeFailed { depth, reached, .. }) => {
            assert_eq!(depth, 0.005);
            assert!(reached < depth);
        }
        other => panic!("expected SqueezeFailed, got {:?}", other.map(|l| l.contacts)),
    }
}

#[test]
fn solid_plan_says_when_the_contact_estimates_stop_at_the_round_limit() {
    let rrt = softgrasp::plan::RrtParams::default();
    let progress = softgrasp::task::Progress::new();
    // One round cannot repeat a contact set: before, the loop stopped there silently.
    let p = foam_square_problem(0.8, 1, 0.0);
    let plan = p.plan(&rrt, 0.5, &progress).unwrap();
    assert_eq!(plan.rounds.len(), 1);
    assert!(!plan.contacts_converged);
    let p = foam_square_problem(0.8, 8, 0.0);
    let plan = p.plan(&rrt, 0.5, &progress).unwrap();
    assert!(plan.contacts_converged, "{} rounds", plan.rounds.len());
}

#[test]
fn area_contact_converges_for_stiff_materials() {
    use softgrasp::contact2d::{AreaSqueeze, AreaSqueezeParams};
    // Steel-like stiffness and wide tips: contact forces far above 10³ N on several nodes,
    // where an absolute residual of 10⁻¹² N is below round-off.
    let mesh = Arc::new(square(0.05, 0.005));
    let steel = Material::new(2e11, 0.3, 0.0254, 7800.0).unwrap();
    let s = SqueezeSolver::new(mesh, &steel, EngineKind::Compliance).unwrap();
    let still = s.snap(Point2::new(-0.05, 0.01)).unwrap();
    let moving = s.snap(Point2::new(0.05, -0.015)).unwrap();
    let params = AreaSqueezeParams {
        still,
        moving,
        radius: 0.05,
        mu: 0.8,
        depth: 2e-3,
        step: None,
        tolerance: None,
        newton_iterations: None,
    };
    let r = AreaSqueeze::new(&s, params).unwrap().run().unwrap();
    let f = r.final_state.finger_force(2).norm();
    assert!(f > 1e4, "force {f} N");
    assert!(f.is_finite());
    assert!(
        r.final_state.contacts.len() > 2,
        "{:?}",
        r.final_state.contacts.len()
    );
}

#[test]
fn a_newton_failure_halves_the_step_instead_of_aborting_the_squeeze() {
    use softgrasp::contact2d::{AreaContactError, AreaSqueeze, AreaSqueezeParams};
    let mesh = Arc::new(square(0.05, 0.005));
    let s = SqueezeSolver::new(mesh, &Material::foam(), EngineKind::Compliance).unwrap();
    let still = s.snap(Point2::new(-0.05, 0.01)).unwrap();
    let moving = s.snap(Point2::new(0.05, -0.015)).unwrap();
    let depth = 5e-3;
    let params = |step: f64, newton: Option<usize>| AreaSqueezeParams {
        still,
        moving,
        radius: 0.03,
        mu: 0.3,
        depth,
        step: Some(step),
        tolerance: Some(depth / 1e5),
        newton_iterations: newton,
    };
    let reference = AreaSqueeze::new(&s, params(depth / 100.0, None))
        .unwrap()
        .run()
        .unwrap();
    assert_eq!(reference.step_halvings, 0);
    // One step to the whole depth, four Newton iterations per solve: after the contacts start
    // sliding, Newton cannot follow the whole step that fast, so the squeeze halves it until it
    // can — and ends where the squeeze in small steps ends. (Before, the first failure aborted
    // the run with NoConvergence.)
    let halved = AreaSqueeze::new(&s, params(depth, Some(4)))
        .unwrap()
        .run()
        .expect("a Newton failure must halve the step, not abort the squeeze");
    assert!(halved.step_halvings > 0);
    assert!(reference.success && halved.success);
    let (a, b) = (
        reference.final_state.finger_force(2),
        halved.final_state.finger_force(2),
    );
    assert!((a - b).norm() <= 1e-6 * a.norm(), "{a} against {b}");
    assert_eq!(
        reference.final_state.contacts.len(),
        halved.final_state.contacts.len()
    );
    // Zero iterations is refused.
    assert!(matches!(
        AreaSqueeze::new(&s, params(depth, Some(0))),
        Err(AreaContactError::Invalid {
            name: "newton_iterations",
            ..
        })
    ));
}
