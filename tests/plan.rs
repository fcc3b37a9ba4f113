//! Chapter 8 planning: the polynomial constraints against a direct evaluation on the deformed
//! ring, exact segment checks, the goal against a fine scan of β, dense checks of planned paths,
//! and the truncated normal sampler (statistically).

use nalgebra::{Vector3, Vector4};
use rand::{RngExt, SeedableRng};
use softgrasp::plan::{
    ConeRatioDistribution, ConfigurationSpace, PlanError, PlanRng, RingLift, RingLiftParams, RingPlanOptions,
    RingSpace, RrtParams, Sampling, TruncatedNormal, path_samples, plan_ring,
};
use softgrasp::task::Progress;

fn case() -> RingLift {
    RingLift::section_8_4(120, 0.0, RingLiftParams::default()).unwrap()
}

fn random_psi(rng: &mut PlanRng, scale: f64) -> Vector4<f64> {
    RingLift::expand(&Vector3::from_fn(|_, _| {
        scale * (2.0 * rng.random::<f64>() - 1.0)
    }))
}

fn direct_ok(lift: &RingLift, psi: &Vector4<f64>, slack: f64) -> bool {
    let r = lift.direct_cone_ratios(psi);
    let s = lift.support_forces(psi);
    r[0] <= 1.0 + slack && r[1] <= 1.0 + slack && s.min() >= -slack * lift.setup.rest_support.norm()
}

#[test]
fn polynomial_constraints_agree_with_the_deformed_ring() {
    let lift = case();
    let mut rng = PlanRng::seed_from_u64(7);
    let mut inside = 0;
    for _ in 0..400 {
        let psi = random_psi(&mut rng, 0.02);
        let (poly, direct) = (lift.cone_ratios(&psi), lift.direct_cone_ratios(&psi));
        for i in 0..2 {
            assert!(
                (poly[i] - direct[i]).abs() < 1e-8 * (1.0 + direct[i]),
                "{poly:?} vs {direct:?}"
            );
        }
        // The polynomial feasibility test and the direct one agree away from the boundary.
        if (direct[0] - 1.0).abs() > 1e-6 && (direct[1] - 1.0).abs() > 1e-6 {
            assert_eq!(lift.is_feasible(&psi), direct_ok(&lift, &psi, 0.0), "{psi:?}");
        }
        inside += usize::from(lift.is_feasible(&psi));
    }
    // The sample reaches both sides of the boundary.
    assert!(inside > 20 && inside < 380, "{inside} of 400 feasible");
}

#[test]
fn segment_checks_are_exact() {
    let lift = case();
    let mut rng = PlanRng::seed_from_u64(11);
    let mut blocked = 0;
    for _ in 0..150 {
        let a = random_psi(&mut rng, 0.015);
        if !lift.is_feasible(&a) {
            continue;
        }
        let b = random_psi(&mut rng, 0.015);
        let tv = lift.first_violation(&a, &b);
        // A dense direct scan finds the first violation at the same place (within its step).
        let n = 2000;
        let first = (0..=n)
            .map(|k| k as f64 / n as f64)
            .find(|&t| !direct_ok(&lift, &(a + (b - a) * t), 1e-7));
        match (tv, first) {
            (None, None) => {}
            (Some(t), Some(s)) => {
                blocked += 1;
                assert!(
                    s >= t - 1e-9 && s <= t + 1.0 / n as f64 + 1e-9,
                    "exact {t}, scan {s}"
                );
            }
            (Some(t), None) => assert!(t > 1.0 - 1.0 / n as f64, "exact {t}, scan found none"),
            (None, Some(s)) => panic!("scan found a violation at {s}, the exact check none"),
        }
    }
    assert!(blocked > 10, "only {blocked} blocked segments were tried");
}

#[test]
fn goal_is_the_constrained_minimum_of_a_fine_beta_scan() {
    let lift = case();
    let g = lift.goal().unwrap();
    // On the lift line: both support forces vanish.
    assert!(lift.support_forces(&g.psi).norm() < 1e-9 * lift.setup.rest_support.norm());
    assert!(g.v2.dot(&Vector4::new(1.0, 0.0, 1.0, 0.0)).abs() < 1e-12);
    assert!((g.work - lift.work(&g.psi)).abs() < 1e-15);
    // The goal is feasible (just inside the cones).
    assert!(lift.is_feasible(&g.psi));
    let r = lift.direct_cone_ratios(&g.psi);
    assert!(r[0] <= 1.0 && r[1] <= 1.0, "{r:?}");
    // The constraint binds: the unconstrained minimum of W is not feasible.
    let free = g.psi_c + g.v2 * g.unconstrained_beta;
    assert!(!direct_ok(&lift, &free, 0.0));
    // Fine scan of β evaluated on the deformed ring.
    let span = 20.0 * g.psi_c.norm();
    let n = 400_000;
    let best = (0..=n)
        .map(|k| -span + 2.0 * span * k as f64 / n as f64)
        .map(|b| g.psi_c + g.v2 * b)
        .filter(|p| {
            let r = lift.direct_cone_ratios(p);
            r[0] <= 1.0 && r[1] <= 1.0 && lift.finger_forces(p).iter().all(|f| f.norm() > 0.0)
        })
        .min_by(|a, b| lift.work(a).total_cmp(&lift.work(b)))
        .unwrap();
    let step = 2.0 * span / n as f64;
    assert!(lift.work(&best) >= g.work * (1.0 - 1e-9), "scan found less work");
    assert!(
        (best - g.psi).norm() <= 2.0 * step,
        "scan minimum {best:?} vs goal {:?}",
        g.psi
    );
}

#[test]
fn planned_paths_hold_every_constraint_densely() {
    let lift = case();
    for (seed, sampling) in [
        (1, Sampling::Uniform),
        (2, Sampling::Uniform),
        (3, Sampling::Uniform),
        (
            4,
            Sampling::ConeBiased(ConeRatioDistribution::new([0.0, 0.0], [0.5, 0.5]).unwrap()),
        ),
    ] {
        let options = RingPlanOptions {
            rrt: RrtParams {
                seed,
                ..RrtParams::default()
            },
            sampling,
            ..RingPlanOptions::default()
        };
        let plan = plan_ring(&lift, &options, &Progress::new(), &mut |_, _| {}).unwrap();
        assert_eq!(plan.path[0], Vector4::zeros());
        assert!((plan.path.last().unwrap() - plan.goal.psi).norm() < 1e-15);
        assert!(plan.path.len() <= plan.raw_path.len());
        assert!(plan.path.iter().all(|p| plan.raw_path.contains(p)));
        // The straight path fails here, so the planner had to turn.
        assert!(plan.straight_failure_fraction.is_some() && plan.path.len() >= 3);
        // Dense samples (4000 along the shortened path, 2000 along the raw one).
        for (path, count) in [(&plan.path, 4000), (&plan.raw_path, 2000)] {
            for s in path_samples(&lift, path, count) {
                assert!(
                    s.cone_ratio[0] <= 1.0 + 1e-6 && s.cone_ratio[1] <= 1.0 + 1e-6,
                    "seed {seed}: cone ratio {:?} at t = {}",
                    s.cone_ratio,
                    s.t
                );
                assert!(
                    s.support_force.min() >= -1e-9,
                    "support force {:?}",
                    s.support_force
                );
            }
        }
    }
}

#[test]
fn planning_is_reproducible_and_seeds_matter() {
    let lift = case();
    let run = |seed| {
        let options = RingPlanOptions {
            rrt: RrtParams {
                seed,
                ..RrtParams::default()
            },
            ..RingPlanOptions::default()
        };
        plan_ring(&lift, &options, &Progress::new(), &mut |_, _| {}).unwrap()
    };
    assert_eq!(run(5).raw_path, run(5).raw_path);
    assert!((1..8).map(run).any(|p| p.raw_path != run(5).raw_path));
}

#[test]
fn bad_parameters_are_refused() {
    let bad = |p: RingLiftParams| RingLift::section_8_4(120, 0.0, p).unwrap_err();
    let d = RingLiftParams::default();
    assert!(matches!(
        bad(RingLiftParams { mu: -0.1, ..d }),
        PlanError::InvalidParameter { .. }
    ));
    assert!(matches!(
        bad(RingLiftParams { mu: f64::NAN, ..d }),
        PlanError::InvalidParameter { .. }
    ));
    assert!(matches!(
        bad(RingLiftParams { kappa: 0.0, ..d }),
        PlanError::InvalidParameter { .. }
    ));
    assert!(matches!(
        RingLift::section_8_4(100, 0.0, d).unwrap_err(),
        PlanError::InvalidParameter { .. }
    ));
    assert!(matches!(
        RingLift::section_8_4(120, 95.0, d).unwrap_err(),
        PlanError::InvalidParameter { .. }
    ));
    // Without friction no lift state keeps the forces on the normals.
    let frictionless = RingLift::section_8_4(120, 0.0, RingLiftParams { mu: 0.0, ..d }).unwrap();
    assert!(matches!(frictionless.goal(), Err(PlanError::NoLiftState { .. })));
}

/// Kolmogorov–Smirnov statistic of `xs` against `cdf`.
fn ks(xs: &mut [f64], cdf: impl Fn(f64) -> f64) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len() as f64;
    xs.iter()
        .enumerate()
        .map(|(i, &x)| {
            let c = cdf(x);
            (c - i as f64 / n).abs().max((c - (i + 1) as f64 / n).abs())
        })
        .fold(0.0, f64::max)
}

#[test]
fn truncated_normal_sampler_matches_its_distribution() {
    let mut rng = PlanRng::seed_from_u64(2024);
    let n = 20_000;
    // 1.63 / √n is the 1 % critical value of the KS statistic.
    let critical = 1.63 / (n as f64).sqrt();
    for (mean, sigma, lo, hi) in [
        (0.0, 0.5, 0.0, 1.0),
        (0.7, 0.1, 0.0, 1.0),
        (-0.5, 0.3, 0.0, 1.0),
        (2.0, 1.0, -1.0, 0.5),
    ] {
        let t = TruncatedNormal::new(mean, sigma, lo, hi).unwrap();
        let mut xs: Vec<f64> = (0..n).map(|_| t.sample(&mut rng)).collect();
        assert!(xs.iter().all(|&x| x >= lo && x <= hi));
        let d = ks(&mut xs, |x| t.cdf(x));
        assert!(
            d < critical,
            "KS {d} ≥ {critical} for N({mean}, {sigma}) on [{lo}, {hi}]"
        );
        // The mean against ∫ x dF = hi − ∫ F dx.
        let m: f64 = xs.iter().sum::<f64>() / n as f64;
        let k = 4000;
        let h = (hi - lo) / k as f64;
        let int_f: f64 = (0..k).map(|i| t.cdf(lo + (i as f64 + 0.5) * h) * h).sum();
        let sd = (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!(
            (m - (hi - int_f)).abs() < 4.0 * sd / (n as f64).sqrt(),
            "mean {m} vs {}",
            hi - int_f
        );
    }
    assert!(TruncatedNormal::new(0.0, 0.0, 0.0, 1.0).is_err());
    assert!(TruncatedNormal::new(50.0, 0.1, 0.0, 1.0).is_err());
    assert!(TruncatedNormal::new(0.0, 1.0, 1.0, 0.0).is_err());
}

#[test]
fn biased_samples_are_feasible_and_concentrate_near_the_normals() {
    // The drawn ratios follow (8.43) exactly (tested above); a configuration is then found for
    // them. Ratio pairs that no configuration in the box reaches are drawn again, so the samples
    // follow (8.43) restricted to the reachable pairs: feasible by construction, and much closer
    // to the normals than uniform samples that happen to be feasible.
    let lift = case();
    let g = lift.goal().unwrap();
    let dist = ConeRatioDistribution::new([0.0, 0.0], [0.5, 0.5]).unwrap();
    let biased = RingSpace::around_goal(&lift, &g.psi, 0.5, Sampling::ConeBiased(dist));
    let uniform = RingSpace::around_goal(&lift, &g.psi, 0.5, Sampling::Uniform);
    let mut rng = PlanRng::seed_from_u64(99);
    let n = 1000;
    let mean_ratio = |space: &RingSpace, rng: &mut PlanRng, feasible_only: bool| {
        let mut sum = 0.0;
        let mut k = 0;
        while k < n {
            let q = space.sample(rng);
            let free = space.first_violation(&q, &q).is_none();
            if feasible_only && !free {
                continue;
            }
            assert!(free, "a biased sample violates a constraint");
            let r = lift.direct_cone_ratios(&RingLift::expand(&Vector3::from_column_slice(&q)));
            sum += 0.5 * (r[0] + r[1]);
            k += 1;
        }
        sum / n as f64
    };
    let mb = mean_ratio(&biased, &mut rng, false);
    let mu = mean_ratio(&uniform, &mut rng, true);
    eprintln!("mean cone ratio: biased {mb:.3}, uniform feasible {mu:.3}");
    assert_eq!(biased.fallbacks(), 0);
    // Means of the ratio: ≈ 0.40 under (8.43) alone; uniform feasible samples sit near the edge.
    assert!(
        mb < 0.45 && mb < 0.9 * mu,
        "biased mean ratio {mb}, uniform feasible {mu}"
    );
}
