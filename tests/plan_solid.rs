//! §8.3: planning the lift of a solid (the foam square) with area contact: the linear lift
//! model against an independent constrained solve, the goal against a scan of the lift line,
//! dense checks along the path, and the contact-estimate iteration.

use std::sync::Arc;

use nalgebra::{Point2, Vector2};
use softgrasp::fem::Material;
use softgrasp::grasp::snap_to_boundary;
use softgrasp::plan::{PlanError, RrtParams, SolidLiftParams, SolidProblem};
use softgrasp::solve::ConstrainedSolver;
use softgrasp::task::Progress;

fn params(mesh: &softgrasp::mesh::TriMesh2d) -> SolidLiftParams {
    let v = mesh.vertices();
    let (x0, x1) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.x), b.max(p.x))
    });
    let (y0, y1) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.y), b.max(p.y))
    });
    let ym = 0.5 * (y0 + y1);
    SolidLiftParams {
        fingers: [
            snap_to_boundary(mesh, Point2::new(x0, ym)).unwrap(),
            snap_to_boundary(mesh, Point2::new(x1, ym)).unwrap(),
        ],
        radius: 0.02,
        mu: 0.8,
        kappa: 1.0,
        depth: 0.005,
        max_rounds: 8,
        tolerance: 1e-9,
    }
}

fn foam_square() -> SolidProblem {
    let mesh = Arc::new(
        softgrasp::io::load_mesh(
            std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/square_tri3_751.msh")),
            None,
        )
        .unwrap(),
    );
    let p = params(&mesh);
    SolidProblem::new(mesh, &Material::foam(), p).unwrap()
}

#[test]
fn linear_lift_model_matches_a_direct_constrained_solve() {
    let p = foam_square();
    let lift = p.estimate(0.005).unwrap();
    assert!(lift.contacts.len() >= 4, "area contact: {:?}", lift.contacts);
    for phi in [Vector2::zeros(), Vector2::new(-1e-3, 2e-3), lift.goal().unwrap()] {
        let (dofs, values) = lift.specified(&phi);
        let solver = ConstrainedSolver::new(p.stiffness().clone(), dofs).unwrap();
        let order: Vec<usize> = solver.fixed_dofs().to_vec();
        let prescribed: Vec<f64> = order
            .iter()
            .map(|d| values[dofs.iter().position(|x| x == d).unwrap()])
            .collect();
        let sol = solver.solve(p.gravity(), &prescribed).unwrap();
        let (forces, table) = lift.forces(&phi);
        let at = |d: usize| sol.reactions[order.iter().position(|&x| x == d).unwrap()];
        let scale = forces.iter().map(|f| f.norm()).fold(lift.weight(), f64::max);
        for (i, f) in forces.iter().enumerate() {
            assert!((at(dofs[2 * i]) - f.x).abs() < 1e-8 * scale);
            assert!((at(dofs[2 * i + 1]) - f.y).abs() < 1e-8 * scale);
        }
        assert!((at(dofs[dofs.len() - 1]) - table).abs() < 1e-8 * scale);
        // The whole deformed shape agrees too.
        let u = lift.displacement(&phi);
        let diff = u
            .iter()
            .zip(&sol.displacement)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let size = sol.displacement.iter().map(|x| x.abs()).fold(1e-12, f64::max);
        assert!(diff < 1e-8 * size, "{diff} vs {size}");
    }
}

#[test]
fn goal_is_the_minimum_energy_on_the_lift_line() {
    let p = foam_square();
    let lift = p.estimate(0.005).unwrap();
    let g = lift.goal().unwrap();
    assert!(
        lift.forces(&g).1.abs() < 1e-9 * lift.weight(),
        "table force at the goal"
    );
    let r = lift.cone_ratios(&g);
    assert!(r[0] <= 1.0 && r[1] <= 1.0);
    // Scan the lift line f_low = 0 through the goal.
    let f0 = lift.forces(&Vector2::zeros()).1;
    let grad = Vector2::new(
        lift.forces(&Vector2::x()).1 - f0,
        lift.forces(&Vector2::y()).1 - f0,
    );
    let w = Vector2::new(-grad.y, grad.x).normalize();
    let n = 200_000;
    let span = 20.0 * g.norm();
    let step = 2.0 * span / n as f64;
    let best = (0..=n)
        .map(|k| g + w * (-span + step * k as f64))
        .filter(|q| {
            let r = lift.cone_ratios(q);
            r[0] <= 1.0 && r[1] <= 1.0
        })
        .min_by(|a, b| lift.energy(a).total_cmp(&lift.energy(b)))
        .unwrap();
    assert!(lift.energy(&best) >= lift.energy(&g) - 1e-12 * lift.energy(&g).abs());
    assert!((best - g).norm() <= 2.0 * step);
}

#[test]
fn planned_solid_lift_holds_the_constraints_densely() {
    let p = foam_square();
    let plan = p.plan(&RrtParams::default(), 0.5, &Progress::new()).unwrap();
    // The contact estimate was iterated until it repeated.
    let n = plan.rounds.len();
    assert!(
        n >= 2 && plan.rounds[n - 1].contacts == plan.rounds[n - 2].contacts,
        "{:?}",
        plan.rounds
    );
    assert!(
        plan.rounds[0].contacts[0].len() >= 2,
        "the first estimate is an area contact"
    );
    assert_eq!(plan.path[0], Vector2::zeros());
    assert_eq!(*plan.path.last().unwrap(), plan.goal);
    assert!(plan.work.is_finite());
    let lift = &plan.lift;
    for w in plan.path.windows(2) {
        for k in 0..=2000 {
            let q = w[0] + (w[1] - w[0]) * (k as f64 / 2000.0);
            let r = lift.cone_ratios(&q);
            assert!(r[0] <= 1.0 + 1e-6 && r[1] <= 1.0 + 1e-6, "{r:?}");
            assert!(lift.forces(&q).1 >= -1e-9 * lift.weight());
        }
    }
}

#[test]
fn bad_solid_parameters_are_refused() {
    let mesh = Arc::new(
        softgrasp::io::load_mesh(
            std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/square_tri3_751.msh")),
            None,
        )
        .unwrap(),
    );
    let good = params(&mesh);
    let weightless = Material {
        density: 0.0,
        ..Material::foam()
    };
    let err = |p: SolidLiftParams, m: &Material| SolidProblem::new(mesh.clone(), m, p).err().unwrap();
    assert!(matches!(
        err(good, &weightless),
        PlanError::InvalidParameter { .. }
    ));
    assert!(matches!(
        err(SolidLiftParams { mu: -1.0, ..good }, &Material::foam()),
        PlanError::InvalidParameter { .. }
    ));
    assert!(matches!(
        err(
            SolidLiftParams {
                depth: f64::NAN,
                ..good
            },
            &Material::foam()
        ),
        PlanError::InvalidParameter { .. }
    ));
    let same = SolidLiftParams {
        fingers: [good.fingers[0]; 2],
        ..good
    };
    let p = SolidProblem::new(mesh.clone(), &Material::foam(), same).unwrap();
    assert!(matches!(p.estimate(0.005), Err(PlanError::Contact(_))));
}
