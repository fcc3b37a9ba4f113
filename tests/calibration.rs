//! Calibration against measurements (issue 18): Appendix A's similarity in 2D and 3D against
//! known transforms, noise and a generic Gauss–Newton minimisation; Appendix B on cuboids
//! pressed by our own 3D FEM; the fit of ν (and E) to a noisy simulated squeeze; bad input.

use std::sync::Arc;

use nalgebra::{Matrix3, Point2, Point3, Rotation3, Vector2, Vector3};
use rand::{RngExt, SeedableRng};

use softgrasp::calibrate::{
    AlignOptions, AppendixACoefficients, BoundaryCurves, CalibrationError, Correspondence, CuboidSample,
    FitOptions, Plates, PressTest, Scaling, Similarity, SqueezeFit, compare_with_boundary, estimate_material,
    match_planar, match_spatial, press_cuboid,
};
use softgrasp::fem::{Material, SolidMaterial};
use softgrasp::grasp::{EngineKind, SqueezeSolver};
use softgrasp::mesh::TriMesh2d;

type Rng = rand::rngs::Xoshiro256PlusPlus;

/// A standard normal draw (Box–Muller).
fn gauss(rng: &mut Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn random_planar(rng: &mut Rng, n: usize, half: f64) -> Vec<Point2<f64>> {
    (0..n)
        .map(|_| {
            Point2::new(
                half * (2.0 * rng.random::<f64>() - 1.0),
                half * (2.0 * rng.random::<f64>() - 1.0),
            )
        })
        .collect()
}

fn random_spatial(rng: &mut Rng, n: usize, half: f64) -> Vec<Point3<f64>> {
    (0..n)
        .map(|_| Point3::from(Vector3::from_fn(|_, _| half * (2.0 * rng.random::<f64>() - 1.0))))
        .collect()
}

fn spatial(scale: f64, axis: Vector3<f64>, angle: f64, t: Vector3<f64>) -> Similarity<3> {
    Similarity {
        scale,
        rotation: *Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle).matrix(),
        translation: t,
    }
}

#[test]
fn a_known_planar_similarity_is_recovered_to_1e_12() {
    let mut rng = Rng::seed_from_u64(1);
    for (s, theta, t) in [
        (2.5, 0.7, Vector2::new(3.0, -1.0)),
        (1.0 / 1250.0, -2.9, Vector2::new(0.02, 0.3)), // pixels → metres, θ beyond ±π/2
        (1.0, 3.0, Vector2::new(-5.0, 2.0)),
    ] {
        let truth = Similarity::planar(s, theta, t);
        // Q in "pixels" far from the origin (the centred form loses no digits there).
        let q: Vec<Point2<f64>> = random_planar(&mut rng, 50, 60.0)
            .into_iter()
            .map(|p| p + Vector2::new(800.0, 600.0))
            .collect();
        let p: Vec<Point2<f64>> = q.iter().map(|x| truth.apply(x)).collect();
        let m = match_planar(&p, &q, Scaling::Free).unwrap();
        let err_s = (m.transform.scale - s).abs() / s;
        let err_th = (m.transform.angle() - theta).abs();
        let err_t = (m.transform.translation - t).norm() / t.norm();
        println!(
            "planar s = {s}, θ = {theta}: errors s {err_s:.1e}, θ {err_th:.1e}, t {err_t:.1e}, rms {:.1e}",
            m.rms
        );
        assert!(
            err_s < 1e-12 && err_th < 1e-12 && err_t < 1e-12,
            "{err_s:e} {err_th:e} {err_t:e}"
        );
        assert!(m.rms < 1e-12 * s * 60.0);
        // The literal (A.7)–(A.10) give the same transform, to the digits their cancellation leaves.
        let (s2, th2, tx, ty) = AppendixACoefficients::from_points(&p, &q)
            .unwrap()
            .thesis_solution();
        println!(
            "  literal (A.7)–(A.10): errors s {:.1e}, θ {:.1e}, t {:.1e}",
            (s2 - s).abs() / s,
            (th2 - theta).abs(),
            (Vector2::new(tx, ty) - t).norm() / t.norm()
        );
        assert!((s2 - s).abs() < 1e-7 * s && (th2 - theta).abs() < 1e-7);
        assert!((Vector2::new(tx, ty) - t).norm() < 1e-6 * t.norm());
        if s == 1.0 {
            let r = match_planar(&p, &q, Scaling::Fixed).unwrap();
            assert!((r.transform.angle() - theta).abs() < 1e-12 && r.rms < 1e-9);
        }
    }
}

#[test]
fn a_known_spatial_similarity_is_recovered_to_1e_12() {
    let mut rng = Rng::seed_from_u64(2);
    for truth in [
        spatial(
            3.7,
            Vector3::new(1.0, -2.0, 0.5),
            2.4,
            Vector3::new(0.3, -1.2, 4.0),
        ),
        spatial(
            0.02,
            Vector3::new(0.0, 0.0, 1.0),
            -3.1,
            Vector3::new(10.0, 0.0, -3.0),
        ),
        spatial(1.0, Vector3::new(1.0, 1.0, 1.0), 0.3, Vector3::new(0.0, 1.0, 0.0)),
    ] {
        let q: Vec<Point3<f64>> = random_spatial(&mut rng, 40, 0.05)
            .into_iter()
            .map(|p| p + Vector3::new(0.5, -0.2, 0.1))
            .collect();
        let p: Vec<Point3<f64>> = q.iter().map(|x| truth.apply(x)).collect();
        let m = match_spatial(&p, &q, Scaling::Free).unwrap();
        let t = &m.transform;
        let err_s = (t.scale - truth.scale).abs() / truth.scale;
        let err_r = (t.rotation - truth.rotation).norm();
        let err_t = (t.translation - truth.translation).norm() / truth.translation.norm();
        println!(
            "spatial s = {}: errors s {err_s:.1e}, R {err_r:.1e}, t {err_t:.1e}, det R − 1 = {:.1e}",
            truth.scale,
            t.rotation.determinant() - 1.0
        );
        assert!(
            err_s < 1e-12 && err_r < 1e-12 && err_t < 1e-12,
            "{err_s:e} {err_r:e} {err_t:e}"
        );
        assert!((t.rotation.determinant() - 1.0).abs() < 1e-12);
        if truth.scale == 1.0 {
            let r = match_spatial(&p, &q, Scaling::Fixed).unwrap();
            assert!((r.transform.rotation - truth.rotation).norm() < 1e-12 && r.rms < 1e-12);
        }
    }
}

/// Noise vectors of RMS length σ (each coordinate σ/√D): the residual RMS is
/// σ √(1 − p/(D n)) in expectation, p the transform's parameters.
#[test]
fn noise_of_sigma_gives_an_rms_of_about_sigma() {
    let mut rng = Rng::seed_from_u64(3);
    let n = 2000;
    let sigma = 1e-3;
    let truth2 = Similarity::planar(1.7, 0.4, Vector2::new(0.1, 0.2));
    let q = random_planar(&mut rng, n, 0.05);
    let c = sigma / 2f64.sqrt();
    let p: Vec<Point2<f64>> = q
        .iter()
        .map(|x| truth2.apply(x) + Vector2::new(c * gauss(&mut rng), c * gauss(&mut rng)))
        .collect();
    let m = match_planar(&p, &q, Scaling::Free).unwrap();
    let expect = sigma * (1.0 - 4.0 / (2.0 * n as f64)).sqrt();
    println!(
        "2D: σ = {sigma:e}, rms {:.5e} ({:+.2} %), scale error {:.1e}",
        m.rms,
        100.0 * (m.rms / expect - 1.0),
        (m.transform.scale - 1.7).abs()
    );
    assert!((m.rms / expect - 1.0).abs() < 0.05);
    assert!((m.transform.scale - 1.7).abs() < 0.01 && (m.transform.angle() - 0.4).abs() < 0.01);

    let truth3 = spatial(
        0.8,
        Vector3::new(0.2, 1.0, -0.4),
        1.1,
        Vector3::new(1.0, 2.0, 3.0),
    );
    let q = random_spatial(&mut rng, n, 0.05);
    let c = sigma / 3f64.sqrt();
    let p: Vec<Point3<f64>> = q
        .iter()
        .map(|x| truth3.apply(x) + Vector3::from_fn(|_, _| c * gauss(&mut rng)))
        .collect();
    let m = match_spatial(&p, &q, Scaling::Free).unwrap();
    let expect = sigma * (1.0 - 7.0 / (3.0 * n as f64)).sqrt();
    println!(
        "3D: σ = {sigma:e}, rms {:.5e} ({:+.2} %)",
        m.rms,
        100.0 * (m.rms / expect - 1.0)
    );
    assert!((m.rms / expect - 1.0).abs() < 0.05);
    // The residuals are those of the returned transform.
    let r0 = p[0] - m.transform.apply(&q[0]);
    assert!((r0 - m.residuals[0]).norm() < 1e-15);
}

/// Gauss–Newton on e(x) of (A.1), written here independently of the closed form, with
/// x = (s, θ, tx, ty) in the plane and (s, rotation vector, t) in space.
#[test]
fn the_closed_form_agrees_with_a_gauss_newton_minimisation() {
    let mut rng = Rng::seed_from_u64(4);
    let n = 30;
    // Planar.
    let q = random_planar(&mut rng, n, 1.0);
    let truth = Similarity::planar(0.6, -1.2, Vector2::new(2.0, 1.0));
    let p: Vec<Point2<f64>> = q
        .iter()
        .map(|x| truth.apply(x) + Vector2::new(0.05 * gauss(&mut rng), 0.05 * gauss(&mut rng)))
        .collect();
    let e2 = |x: &[f64; 4]| -> f64 {
        let t = Similarity::planar(x[0], x[1], Vector2::new(x[2], x[3]));
        p.iter()
            .zip(&q)
            .map(|(a, b)| (a - t.apply(b)).norm_squared())
            .sum()
    };
    let mut x = [1.0f64, -0.5, 0.0, 0.0];
    for _ in 0..50 {
        let (s, th) = (x[0], x[1]);
        let (sn, cs) = th.sin_cos();
        let mut jtj = nalgebra::Matrix4::<f64>::zeros();
        let mut jtr = nalgebra::Vector4::<f64>::zeros();
        for (a, b) in p.iter().zip(&q) {
            let model = Vector2::new(s * (cs * b.x - sn * b.y) + x[2], s * (sn * b.x + cs * b.y) + x[3]);
            let r = a.coords - model;
            // ∂model/∂(s, θ, tx, ty).
            let j = nalgebra::Matrix2x4::new(
                cs * b.x - sn * b.y,
                s * (-sn * b.x - cs * b.y),
                1.0,
                0.0,
                sn * b.x + cs * b.y,
                s * (cs * b.x - sn * b.y),
                0.0,
                1.0,
            );
            jtj += j.transpose() * j;
            jtr += j.transpose() * r;
        }
        let d = jtj.lu().solve(&jtr).unwrap();
        for k in 0..4 {
            x[k] += d[k];
        }
    }
    let m = match_planar(&p, &q, Scaling::Free).unwrap();
    let t = &m.transform;
    let diff = [
        (t.scale - x[0]).abs(),
        (t.angle() - x[1]).abs(),
        (t.translation.x - x[2]).abs(),
        (t.translation.y - x[3]).abs(),
    ];
    println!(
        "planar closed form − Gauss–Newton: {diff:?}; e = {:.10e} vs {:.10e}",
        e2(&[t.scale, t.angle(), t.translation.x, t.translation.y]),
        e2(&x)
    );
    assert!(diff.iter().all(|d| *d < 1e-12), "{diff:?}");
    // And it is a minimum: perturbing any parameter increases e.
    let e0 = e2(&x);
    for k in 0..4 {
        for h in [-1e-4, 1e-4] {
            let mut y = x;
            y[k] += h;
            assert!(e2(&y) > e0);
        }
    }

    // Spatial: R ← exp([δω]×) R.
    let q = random_spatial(&mut rng, n, 1.0);
    let truth = spatial(
        2.0,
        Vector3::new(0.3, -0.1, 1.0),
        2.0,
        Vector3::new(-1.0, 0.5, 0.0),
    );
    let p: Vec<Point3<f64>> = q
        .iter()
        .map(|x| truth.apply(x) + Vector3::from_fn(|_, _| 0.05 * gauss(&mut rng)))
        .collect();
    let (mut s, mut r, mut tr) = (1.0, Matrix3::identity(), Vector3::zeros());
    for _ in 0..60 {
        let mut jtj = nalgebra::SMatrix::<f64, 7, 7>::zeros();
        let mut jtr = nalgebra::SVector::<f64, 7>::zeros();
        for (a, b) in p.iter().zip(&q) {
            let rb = r * b.coords;
            let res = a.coords - (s * rb + tr);
            let mut j = nalgebra::SMatrix::<f64, 3, 7>::zeros();
            j.fixed_view_mut::<3, 1>(0, 0).copy_from(&rb);
            // ∂(s exp([ω]×) R b)/∂ω at 0 = −s [R b]×.
            j.fixed_view_mut::<3, 3>(0, 1)
                .copy_from(&(-s * rb.cross_matrix()));
            j.fixed_view_mut::<3, 3>(0, 4).copy_from(&Matrix3::identity());
            jtj += j.transpose() * j;
            jtr += j.transpose() * res;
        }
        let d = jtj.lu().solve(&jtr).unwrap();
        s += d[0];
        r = *Rotation3::new(Vector3::new(d[1], d[2], d[3])).matrix() * r;
        tr += Vector3::new(d[4], d[5], d[6]);
    }
    let m = match_spatial(&p, &q, Scaling::Free).unwrap();
    let t = &m.transform;
    let (ds, dr, dt) = (
        (t.scale - s).abs(),
        (t.rotation - r).norm(),
        (t.translation - tr).norm(),
    );
    println!("spatial closed form − Gauss–Newton: s {ds:.1e}, R {dr:.1e}, t {dt:.1e}");
    assert!(ds < 1e-12 && dr < 1e-12 && dt < 1e-12);
}

fn foam3() -> SolidMaterial {
    SolidMaterial::new(5.0e4, 0.3, 30.0).unwrap()
}

/// Appendix B on cuboids pressed by our own FEM (ν = 0.3, E = 5×10⁴ Pa).
#[test]
fn appendix_b_recovers_the_material_of_a_simulated_cuboid() {
    // Frictionless plates: uniaxial stress, which linear tetrahedra reproduce exactly.
    let mut samples = Vec::new();
    for (h, a, b, strain) in [
        (0.08, 0.06, 0.04, 0.01),
        (0.1, 0.07, 0.05, 0.02),
        (0.06, 0.05, 0.05, 0.005),
    ] {
        let out = press_cuboid(&PressTest {
            h,
            a,
            b,
            material: foam3(),
            dh: strain * h,
            plates: Plates::Frictionless,
            size: 0.01,
        })
        .unwrap();
        let e = out.mean.estimate(0).unwrap();
        println!(
            "frictionless {a}×{b}×{h} m, Δh/h = {strain}: F = {:.5} N, E = {:.6e}, p1 = {:.5}, p2 = {:.5}, ν_lin = {:.8}, ν_H = {:.5} ({} tets)",
            out.mean.force, e.young, e.p1, e.p2, e.poisson_linear, e.poisson_hencky, out.tets
        );
        assert!((e.young / 5.0e4 - 1.0).abs() < 1e-8, "E = {}", e.young);
        assert!((e.poisson_linear - 0.3).abs() < 1e-8);
        assert!((e.p1 - 0.3).abs() < 0.02 && (e.p2 - 0.3).abs() < 0.02);
        assert!((out.mean.da - out.caliper.da).abs() < 1e-12 && (out.mean.db - out.caliper.db).abs() < 1e-12);
        samples.push(out.mean);
    }
    let est = estimate_material(&samples).unwrap();
    let spread = est.spread.unwrap();
    println!(
        "three samples: E = {:.6e} (spread {:.1e}), ν = {:.5} (spread {:.1e}), p1 − p2 = {:.1e}",
        est.young, spread.young, est.poisson, spread.poisson, est.isotropy.difference
    );
    assert!((est.poisson - 0.3).abs() < 0.02 && est.isotropy.isotropic);
    // The printed exponent's bias grows with the strain (module docs): at 5 %, p1 ≈ 0.3097.
    let big = press_cuboid(&PressTest {
        h: 0.08,
        a: 0.06,
        b: 0.04,
        material: foam3(),
        dh: 0.004,
        plates: Plates::Frictionless,
        size: 0.01,
    })
    .unwrap()
    .mean
    .estimate(0)
    .unwrap();
    println!(
        "Δh/h = 5 %: p1 = {:.5}, ν_lin = {:.5}, ν_H = {:.5}",
        big.p1, big.poisson_linear, big.poisson_hencky
    );
    assert!((big.p1 - 0.30976).abs() < 1e-4 && (big.poisson_hencky - 0.29026).abs() < 1e-4);

    // Bonded plates: the sides barrel, the block is stiffer than E a b / h.
    for size in [0.01, 0.005] {
        let out = press_cuboid(&PressTest {
            h: 0.08,
            a: 0.06,
            b: 0.04,
            material: foam3(),
            dh: 0.0008,
            plates: Plates::Bonded,
            size,
        })
        .unwrap();
        let (m, c) = (out.mean.estimate(0).unwrap(), out.caliper.estimate(0).unwrap());
        println!(
            "bonded, size {size}: E = {:.5e} ({:+.1} %), ν from the mean faces {:.4} (p1 {:.4}, p2 {:.4}), from calipers {:.4} ({} tets)",
            m.young,
            100.0 * (m.young / 5.0e4 - 1.0),
            m.poisson,
            m.p1,
            m.p2,
            c.poisson,
            out.tets
        );
        assert!(m.young > 5.0e4 && c.poisson > m.poisson);
    }
}

fn lobed() -> Arc<TriMesh2d> {
    let path = format!("{}/meshes/lobed_tri3_3111.msh", env!("CARGO_MANIFEST_DIR"));
    Arc::new(softgrasp::io::load_mesh(std::path::Path::new(&path), None).unwrap())
}

/// Points spread uniformly in arc length over the outer loop of the deformed `mesh`.
fn sample_outline(mesh: &TriMesh2d, u: &[f64], n: usize, rng: &mut Rng) -> Vec<Point2<f64>> {
    let b = BoundaryCurves::deformed(mesh, u, true).unwrap();
    let l = &b.loops()[0];
    let mut cum = vec![0.0];
    for k in 0..l.len() {
        let next = cum[k] + (l[(k + 1) % l.len()] - l[k]).norm();
        cum.push(next);
    }
    let total = *cum.last().unwrap();
    let offset = rng.random::<f64>();
    (0..n)
        .map(|i| {
            let s = total * ((i as f64 + offset) / n as f64);
            let k = cum.partition_point(|&c| c <= s) - 1;
            let t = (s - cum[k]) / (cum[k + 1] - cum[k]);
            l[k] + (l[(k + 1) % l.len()] - l[k]) * t
        })
        .collect()
}

/// The model's squeeze (prescribed finger DOFs, refactorised per ν) is the engines' pure squeeze.
#[test]
fn the_fit_model_is_the_pure_squeeze_of_the_engines() {
    let mesh = lobed();
    let (still, moving) = (
        softgrasp::grasp::snap_to_boundary(&mesh, Point2::new(0.06, 0.0)).unwrap(),
        softgrasp::grasp::snap_to_boundary(&mesh, Point2::new(-0.04, 0.0)).unwrap(),
    );
    let mut fit = SqueezeFit::new(mesh.clone(), still, moving, 0.1, 0.0254).unwrap();
    for nu in [0.3, -0.5, 0.45] {
        let material = Material::new(5.0e4, nu, 0.0254, 0.0).unwrap();
        let solver = SqueezeSolver::new(mesh.clone(), &material, EngineKind::Compliance).unwrap();
        let sq = solver.pure_squeeze(still, moving, 0.1).unwrap();
        let want = solver.displacement(&sq);
        let got = fit.solve(nu).unwrap();
        let scale = want.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let err = want
            .iter()
            .zip(&got.displacement)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        let ferr = (got.force_per_young * 5.0e4 / sq.f - 1.0).abs();
        println!(
            "ν = {nu}: displacement difference {:.1e} of max, force {:.1e}",
            err / scale,
            ferr
        );
        assert!(err < 1e-8 * scale && ferr < 1e-8);
    }
}

struct Synthetic {
    measured: Vec<Point2<f64>>,
    force: f64,
    pixels: Similarity<2>,
}

/// A photo of the lobed solid squeezed at ν = 0.3 (E = 5×10⁴ Pa) by the compliance engine:
/// `n` outline points in pixels (2000 px/m, turned, shifted) with noise of RMS length σ px.
fn photo(mesh: &Arc<TriMesh2d>, nu: f64, n: usize, sigma_px: f64, seed: u64) -> Synthetic {
    let material = Material::new(5.0e4, nu, 0.0254, 0.0).unwrap();
    let solver = SqueezeSolver::new(mesh.clone(), &material, EngineKind::Compliance).unwrap();
    let still = solver.snap(Point2::new(0.06, 0.0)).unwrap();
    let moving = solver.snap(Point2::new(-0.04, 0.0)).unwrap();
    let sq = solver.pure_squeeze(still, moving, 0.1).unwrap();
    let u = solver.displacement(&sq);
    let mut rng = Rng::seed_from_u64(seed);
    let pixels = Similarity::planar(2000.0, 0.4, Vector2::new(640.0, 480.0));
    let c = sigma_px / 2f64.sqrt();
    let measured = sample_outline(mesh, &u, n, &mut rng)
        .iter()
        .map(|p| pixels.apply(p) + Vector2::new(c * gauss(&mut rng), c * gauss(&mut rng)))
        .collect();
    Synthetic {
        measured,
        force: sq.f,
        pixels,
    }
}

fn lobed_fit(mesh: &Arc<TriMesh2d>) -> SqueezeFit {
    SqueezeFit::at_points(
        mesh.clone(),
        Point2::new(0.06, 0.0),
        Point2::new(-0.04, 0.0),
        0.1,
        0.0254,
    )
    .unwrap()
}

#[test]
fn the_fit_recovers_nu_from_a_noisy_squeeze() {
    let mesh = lobed();
    let mut fit = lobed_fit(&mesh);
    // Noise of 0.05 px = 0.025 mm RMS on a 0.1 m object; 800 points.
    let shot = photo(&mesh, 0.3, 800, 0.05, 5);
    let options = FitOptions {
        force: Some(shot.force),
        ..FitOptions::default()
    };
    let start = std::time::Instant::now();
    let r = fit.fit(&shot.measured, &options, None).unwrap();
    let elapsed = start.elapsed().as_secs_f64();
    let e = r.young.unwrap();
    let [lo, hi] = r.interval;
    let [elo, ehi] = r.young_interval.unwrap();
    println!(
        "ν = {:.5} (error {:+.5}), 95 % interval [{lo:.5}, {hi:.5}] (width {:.5}), SE {:.2e}; rms {:.3e} m = {:.3} px (σ/√2 per coordinate: {:.3e} m normal to the outline), σ̂ {:.3e} m",
        r.poisson,
        r.poisson - 0.3,
        hi - lo,
        r.standard_error,
        r.rms,
        r.rms * 2000.0,
        0.05 / 2000.0 / 2f64.sqrt(),
        r.sigma
    );
    println!(
        "E = {e:.5e} Pa (error {:+.2} %), interval [{elo:.4e}, {ehi:.4e}]; scale {:.4} (1/2000 = {:.4e}), θ {:.5} (−0.4); {} evaluations in {elapsed:.2} s",
        100.0 * (e / 5.0e4 - 1.0),
        r.comparison.transform.scale,
        1.0 / 2000.0,
        r.comparison.transform.angle(),
        r.evaluations
    );
    assert!((r.poisson - 0.3).abs() < 0.01, "ν = {}", r.poisson);
    assert!(lo <= 0.3 && 0.3 <= hi, "interval [{lo}, {hi}]");
    assert!(!r.at_bound);
    assert!((e / 5.0e4 - 1.0).abs() < 0.02);
    assert!(elo <= 5.0e4 && 5.0e4 <= ehi);
    // The alignment undid the photo's transform.
    let inv = shot.pixels.inverse();
    assert!((r.comparison.transform.scale / inv.scale - 1.0).abs() < 1e-3);
    assert!((r.comparison.transform.angle() - inv.angle()).abs() < 1e-3);
    // The noise normal to the outline is σ/√2: the residual RMS is about that.
    let sigma_n = 0.05 / 2000.0 / 2f64.sqrt();
    assert!((r.rms / sigma_n - 1.0).abs() < 0.15, "rms {} vs {sigma_n}", r.rms);
    // The curve has its minimum at the fit and covers the range.
    let min = r.curve.iter().min_by(|a, b| a.rms.total_cmp(&b.rms)).unwrap();
    assert!((min.poisson - r.poisson).abs() < 1e-3);
    assert!(r.curve.first().unwrap().poisson <= -0.89 && r.curve.last().unwrap().poisson >= 0.48);
}

/// Over repeated photos the 95 % interval covers the truth about 95 % of the time, and its
/// standard error matches the spread of the estimates.
#[test]
fn the_interval_covers_the_truth_at_its_level() {
    let mesh = lobed();
    let mut fit = lobed_fit(&mesh);
    let runs = 20;
    let (mut covered, mut est, mut se) = (0, Vec::new(), Vec::new());
    for seed in 0..runs {
        let shot = photo(&mesh, 0.3, 200, 0.6, 100 + seed);
        let r = fit.fit(&shot.measured, &FitOptions::default(), None).unwrap();
        if r.interval[0] <= 0.3 && 0.3 <= r.interval[1] {
            covered += 1;
        }
        est.push(r.poisson);
        se.push(r.standard_error);
    }
    let mean = est.iter().sum::<f64>() / runs as f64;
    let sd = (est.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (runs as f64 - 1.0)).sqrt();
    let mean_se = se.iter().sum::<f64>() / runs as f64;
    println!(
        "{runs} photos at σ = 0.6 px: covered {covered}, mean ν̂ {mean:.5}, spread {sd:.2e}, mean SE {mean_se:.2e}"
    );
    assert!(covered >= 16, "covered {covered} of {runs}");
    assert!(sd / mean_se > 0.5 && sd / mean_se < 2.0);
    assert!((mean - 0.3).abs() < 3.0 * sd / (runs as f64).sqrt() + 1e-3);
}

#[test]
fn the_fit_by_order_and_without_scale() {
    let mesh = lobed();
    let mut fit = lobed_fit(&mesh);
    let truth = fit.solve(0.3).unwrap();
    let nodes = BoundaryCurves::deformed(&mesh, &truth.displacement, false)
        .unwrap()
        .points()
        .to_vec();
    // In metres, turned and shifted, noise 0.1 mm per point.
    let mut rng = Rng::seed_from_u64(9);
    let rigid = Similarity::planar(1.0, -0.3, Vector2::new(0.2, -0.1));
    let measured: Vec<Point2<f64>> = nodes
        .iter()
        .map(|p| rigid.apply(p) + Vector2::new(7e-5 * gauss(&mut rng), 7e-5 * gauss(&mut rng)))
        .collect();
    for (correspondence, scaling) in [
        (Correspondence::ByOrder, Scaling::Free),
        (Correspondence::ByOrder, Scaling::Fixed),
        (Correspondence::Closest, Scaling::Fixed),
    ] {
        let options = FitOptions {
            align: AlignOptions {
                correspondence,
                scaling,
                ..AlignOptions::default()
            },
            ..FitOptions::default()
        };
        let r = fit.fit(&measured, &options, None).unwrap();
        println!(
            "{correspondence:?}, {scaling:?}: ν = {:.5} (error {:+.1e}), interval width {:.2e}, rms {:.2e} m",
            r.poisson,
            r.poisson - 0.3,
            r.interval[1] - r.interval[0],
            r.rms
        );
        assert!((r.poisson - 0.3).abs() < 0.01);
        assert!(r.interval[0] <= 0.3 && 0.3 <= r.interval[1]);
    }
}

/// The model's own discretisation error: a photo made on a 4× finer mesh of the same solid
/// (exact, no noise), fitted with the reference mesh and a 2× finer one. Point contacts are
/// log-singular, so the plain model (λ = 1, every point) is far off; a free depth and leaving
/// out the points near the fingers fit the far field only, and the error shrinks with the
/// model's mesh.
#[test]
fn a_finer_mesh_photo_shows_the_model_error() {
    let lobed_mesh = |size: f64| {
        Arc::new(
            softgrasp::mesh::Shape::Lobed {
                radius: 0.05,
                amplitude: 0.18,
                lobes: 3,
            }
            .mesh(&softgrasp::mesh::MeshOptions::with_size(size))
            .unwrap(),
        )
    };
    let fine = lobed_mesh(0.0011);
    let shot = photo(&fine, 0.3, 400, 0.0, 5);
    let mut errors = Vec::new();
    for (model, free_depth, exclude) in [
        (lobed(), false, 0.0),
        (lobed(), true, 0.0),
        (lobed(), true, 0.02),
        (lobed_mesh(0.0016), true, 0.02),
    ] {
        let options = FitOptions {
            free_depth,
            exclude,
            force: Some(shot.force),
            ..FitOptions::default()
        };
        let r = lobed_fit(&model).fit(&shot.measured, &options, None).unwrap();
        println!(
            "photo on {} vertices fitted on {} vertices, free depth {free_depth}, exclude {exclude} m: ν = {:.5} (error {:+.4}), λ = {:.4}, E = {:.4e} Pa ({:+.1} %), rms {:.2e} m, interval [{:.4}, {:.4}], {} points left out",
            fine.num_vertices(),
            model.num_vertices(),
            r.poisson,
            r.poisson - 0.3,
            r.depth_factor,
            r.young.unwrap(),
            100.0 * (r.young.unwrap() / 5.0e4 - 1.0),
            r.rms,
            r.interval[0],
            r.interval[1],
            r.excluded.len()
        );
        errors.push((r.poisson - 0.3).abs());
    }
    assert!(errors[2] < 0.06 && errors[3] < 0.06, "{errors:?}");
    assert!(errors[2] < errors[0] / 4.0);
}

#[test]
fn comparing_with_a_boundary_undoes_a_known_transform() {
    let mesh = lobed();
    let u = vec![0.0; 2 * mesh.num_vertices()];
    let b = BoundaryCurves::deformed(&mesh, &u, false).unwrap();
    let mut rng = Rng::seed_from_u64(11);
    let pts = sample_outline(&mesh, &u, 300, &mut rng);
    let photo = Similarity::planar(1500.0, 2.5, Vector2::new(-30.0, 900.0));
    let measured: Vec<Point2<f64>> = pts.iter().map(|p| photo.apply(p)).collect();
    let c = compare_with_boundary(&measured, &b, &AlignOptions::default()).unwrap();
    let inv = photo.inverse();
    println!(
        "exact outline: rms {:.1e} m, scale error {:.1e}, angle error {:.1e}, {} iterations",
        c.rms,
        (c.transform.scale / inv.scale - 1.0).abs(),
        (c.transform.angle() - inv.angle()).abs(),
        c.iterations
    );
    assert!(c.rms < 1e-10);
    assert!((c.transform.scale / inv.scale - 1.0).abs() < 1e-9);
    assert!((c.transform.angle() - inv.angle()).abs() < 1e-9);
    for ((a, p), r) in c.aligned.iter().zip(&c.partners).zip(&c.residuals) {
        assert!((p - a - r).norm() < 1e-15);
    }
}

#[test]
fn bad_input_gives_clear_errors() {
    let p = vec![
        Point2::new(0.0, 0.0),
        Point2::new(1.0, 0.0),
        Point2::new(0.0, 1.0),
    ];
    let e = match_planar(&p, &p[..2], Scaling::Free).unwrap_err();
    assert_eq!(e, CalibrationError::CountMismatch { p: 3, q: 2 });
    assert!(e.to_string().contains("3 and 2 points"));
    let mut nan = p.clone();
    nan[1].x = f64::NAN;
    let e = match_planar(&p, &nan, Scaling::Free).unwrap_err();
    assert!(
        e.to_string().contains("point 1 of Q has a non-finite coordinate"),
        "{e}"
    );
    let p3 = vec![Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0)];
    assert!(matches!(
        match_spatial(&p3, &p3, Scaling::Free),
        Err(CalibrationError::TooFewPoints { n: 2, min: 3 })
    ));

    let sample = CuboidSample {
        force: 1.0,
        h: 0.08,
        a: 0.06,
        b: 0.04,
        dh: 0.0,
        da: 0.001,
        db: 0.001,
    };
    let e = estimate_material(&[sample]).unwrap_err().to_string();
    assert!(e.contains("dh = 0") && e.contains("must be positive"), "{e}");
    let e = estimate_material(&[CuboidSample {
        dh: 0.001,
        force: f64::NAN,
        ..sample
    }])
    .unwrap_err()
    .to_string();
    assert!(e.contains("force = NaN"), "{e}");

    let mesh = lobed();
    let mut fit = lobed_fit(&mesh);
    let few = vec![
        Point2::new(0.0, 0.0),
        Point2::new(1.0, 0.0),
        Point2::new(0.0, 1.0),
    ];
    assert!(matches!(
        fit.fit(&few, &FitOptions::default(), None),
        Err(CalibrationError::TooFewPoints { n: 3, min: 5 })
    ));
    let mut shot = photo(&mesh, 0.3, 50, 0.1, 1).measured;
    shot[7].y = f64::INFINITY;
    let e = fit
        .fit(&shot, &FitOptions::default(), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("point 7 of the measured points"), "{e}");
    let by_order = FitOptions {
        align: AlignOptions {
            correspondence: Correspondence::ByOrder,
            ..AlignOptions::default()
        },
        ..FitOptions::default()
    };
    shot[7].y = 0.0;
    let e = fit.fit(&shot, &by_order, None).unwrap_err();
    assert!(matches!(e, CalibrationError::MatchedCount { got: 50, .. }), "{e}");
    let e = fit
        .fit(
            &shot,
            &FitOptions {
                range: [-0.5, 0.6],
                ..FitOptions::default()
            },
            None,
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            CalibrationError::InvalidOption {
                name: "range (high end)",
                ..
            }
        ),
        "{e}"
    );
    assert!(matches!(
        SqueezeFit::new(mesh.clone(), 5, 5, 0.1, 0.0254),
        Err(CalibrationError::Grasp(_))
    ));
    assert!(matches!(
        SqueezeFit::new(mesh.clone(), 0, 1, 1.5, 0.0254),
        Err(CalibrationError::Grasp(_))
    ));
}
