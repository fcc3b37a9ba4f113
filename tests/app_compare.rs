//! The workbench's "Compare with a measurement" (issue 18), headless: MinimalPlugins and the
//! state plugin, driven by the messages the panel sends. The measurement is
//! `assets/measurements/lobed_squeeze_nu015.csv` (made by `make_the_measurement` below).
#![cfg(feature = "gui")]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use bevy::prelude::*;
use nalgebra::{Point2, Vector2};
use rand::{RngExt, SeedableRng};

use softgrasp::app::state::{Workbench, WorkbenchCommand};
use softgrasp::calibrate::{
    AlignOptions, BoundaryCurves, FitOptions, Similarity, SqueezeFit, compare_with_boundary,
};
use softgrasp::fem::Material;
use softgrasp::grasp::{EngineKind, SqueezeSolver};
use softgrasp::io::{PointSet, read_points};
use softgrasp::scene::Scene;

#[path = "common/headless_app.rs"]
mod headless_app;
use headless_app::{app, bench, send, settle};
#[path = "common/windowed_app.rs"]
mod windowed_app;
use windowed_app::thread_cpu_ms;

/// ν of the squeeze the measurement was made from.
const TRUE_NU: f64 = 0.15;
/// The digitiser's frame: millimetres, turned by 0.5 rad, shifted.
fn digitiser() -> Similarity<2> {
    Similarity::planar(1000.0, 0.5, Vector2::new(120.0, -35.0))
}
/// Noise per coordinate (mm, so 3 µm).
const NOISE_MM: f64 = 0.003;
const POINTS: usize = 240;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn measurement_path() -> PathBuf {
    root().join("assets/measurements/lobed_squeeze_nu015.csv")
}

fn measured() -> Vec<Point2<f64>> {
    match read_points(&measurement_path()).unwrap() {
        PointSet::Planar(p) => p,
        PointSet::Spatial(_) => panic!("planar points expected"),
    }
}

/// The comparison's state.
fn cmp(app: &App) -> &softgrasp::app::compare::Compare {
    app.world().resource::<softgrasp::app::compare::Compare>()
}

/// The core's alignment of the measurement to the shape the workbench shows.
fn core_alignment(b: &Workbench) -> softgrasp::calibrate::Comparison {
    let curves = BoundaryCurves::deformed(&b.mesh, &b.displacement, false).unwrap();
    compare_with_boundary(&measured(), &curves, &AlignOptions::default()).unwrap()
}

/// Writes the measurement: the default scene (lobed solid, fingers on nodes 0 and 76, the
/// squeeze shown at depth 0.6 of ρ = 0.1, so ρ · depth = 0.06) squeezed by the compliance
/// engine at ν = 0.15 instead of the scene's 0.3; 240 points spread evenly in arc length over
/// the deformed outline, in a digitiser's frame (mm, turned 0.5 rad, shifted by (120, −35)
/// mm), with Gaussian noise of 3 µm per coordinate (seed 18).
/// `cargo test --release --test app_compare -- --ignored make_the_measurement`
#[test]
#[ignore = "writes assets/measurements/lobed_squeeze_nu015.csv"]
fn make_the_measurement() {
    let scene = Scene::default();
    let mesh = std::sync::Arc::new(scene.resolve_mesh().unwrap());
    let material = Material {
        poisson: TRUE_NU,
        ..scene.material
    };
    let solver = SqueezeSolver::new(mesh.clone(), &material, EngineKind::Compliance).unwrap();
    let [still, moving] = scene.fingers.unwrap();
    let sq = solver
        .pure_squeeze(still, moving, scene.rho * scene.depth)
        .unwrap();
    let u = solver.displacement(&sq);
    let b = BoundaryCurves::deformed(&mesh, &u, true).unwrap();
    let l = &b.loops()[0];
    let mut cum = vec![0.0];
    for k in 0..l.len() {
        let next = cum[k] + (l[(k + 1) % l.len()] - l[k]).norm();
        cum.push(next);
    }
    let total = *cum.last().unwrap();
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(18);
    let mut gauss = || {
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    let t = digitiser();
    let mut text = format!(
        "# Measured outline of the lobed solid (the workbench's default scene) squeezed between\n\
         # boundary nodes {still} (still) and {moving} (moving) at relative depth {:.2}, nu = {TRUE_NU}:\n\
         # {POINTS} points evenly spaced in arc length, in a digitiser frame (mm, turned 0.5 rad,\n\
         # shifted by (120, -35) mm), Gaussian noise {NOISE_MM} mm per coordinate (seed 18).\n\
         # Made by tests/app_compare.rs (make_the_measurement).\nx,y\n",
        scene.rho * scene.depth
    );
    for i in 0..POINTS {
        let s = total * (i as f64 + 0.5) / POINTS as f64;
        let k = cum.partition_point(|&c| c <= s) - 1;
        let f = (s - cum[k]) / (cum[k + 1] - cum[k]);
        let p = l[k] + (l[(k + 1) % l.len()] - l[k]) * f;
        let q = t.apply(&p) + Vector2::new(NOISE_MM * gauss(), NOISE_MM * gauss());
        text += &format!("{:.6},{:.6}\n", q.x, q.y);
    }
    std::fs::create_dir_all(measurement_path().parent().unwrap()).unwrap();
    std::fs::write(measurement_path(), text).unwrap();
}

#[test]
fn loading_the_measurement_aligns_it_to_the_squeeze_shown() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::LoadMeasurement(measurement_path()));
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    let c = cmp(&app).comparison.as_deref().expect("aligned");
    assert_eq!(c.aligned.len(), POINTS);
    assert_eq!(cmp(&app).anchors.len(), POINTS);
    let core = core_alignment(b);
    assert_eq!(c, &core, "the panel shows the core's alignment");
    // The digitiser's transform is undone: mm → m and the turn back.
    let inv = digitiser().inverse();
    assert!(
        (c.transform.scale / inv.scale - 1.0).abs() < 1e-3,
        "{}",
        c.transform.scale
    );
    assert!((c.transform.angle() - inv.angle()).abs() < 1e-3);
    // At the scene's ν = 0.3 (the truth is 0.15) the residual is small but above the noise.
    let noise = NOISE_MM * 1e-3;
    println!(
        "alignment at ν = 0.3: rms {:.3e} m, max {:.3e} m (noise {noise:.1e} m per coordinate)",
        c.rms,
        cmp(&app).max_residual
    );
    assert!(c.rms < 1e-4, "{}", c.rms);
    assert!(c.rms > noise, "{}", c.rms);
    let start = Instant::now();
    for _ in 0..10 {
        softgrasp::app::compare::align_to_shape(&b.mesh, &b.displacement, &measured()).unwrap();
    }
    println!("one alignment: {:.1} ms", start.elapsed().as_secs_f64() * 100.0);
    let max = c.residuals.iter().map(|r| r.norm()).fold(0.0, f64::max);
    assert_eq!(max, cmp(&app).max_residual);
    // The scene remembers it.
    assert_eq!(
        b.scene.measurement.as_ref().map(|m| m.points.clone()),
        Some(measurement_path())
    );
}

#[test]
fn the_fit_recovers_nu_and_equals_the_core_fit() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::LoadMeasurement(measurement_path()));
    let before = cmp(&app).comparison.as_ref().unwrap().rms;
    send(&mut app, WorkbenchCommand::FitPoisson);
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    let f = cmp(&app).fit.clone().expect("fitted");
    let r = &f.fit;
    println!(
        "fitted ν = {:.5} (true {TRUE_NU}), 95 % interval [{:.5}, {:.5}], rms {:.3e} m, σ̂ {:.3e} m, {} evaluations in {:.2} s",
        r.poisson, r.interval[0], r.interval[1], r.rms, r.sigma, r.evaluations, f.seconds
    );
    assert!(r.interval[0] <= TRUE_NU && TRUE_NU <= r.interval[1]);
    assert!((r.poisson - TRUE_NU).abs() < 0.02);
    assert!(!r.at_bound);
    assert!(cmp(&app).fit_is_current(b));
    // The same fit as `fit-material` computes (the core's SqueezeFit with default options).
    let [still, moving] = b.scene.fingers.unwrap();
    let mut model = SqueezeFit::new(
        b.mesh.clone(),
        still,
        moving,
        b.scene.rho * b.scene.depth,
        b.scene.material.thickness,
    )
    .unwrap();
    let core = model.fit(&measured(), &FitOptions::default(), None).unwrap();
    assert!((core.poisson - r.poisson).abs() < 1e-9);
    assert!((core.rms - r.rms).abs() < 1e-9 * core.rms);
    assert!((core.interval[0] - r.interval[0]).abs() < 1e-9);
    assert!((core.interval[1] - r.interval[1]).abs() < 1e-9);
    assert_eq!(core.curve.len(), r.curve.len());
    // And `softgrasp fit-material` on the same mesh (its MSH file), fingers and depth.
    let v = b.mesh.vertices();
    let at = |k: usize| format!("{:?},{:?}", v[k].x, v[k].y);
    let cli = std::process::Command::new(env!("CARGO_BIN_EXE_softgrasp"))
        .arg("fit-material")
        .arg(root().join("meshes/lobed_tri3_3111.msh"))
        .args(["--at", &at(still), "--at", &at(moving)])
        .args(["--rho", &format!("{:?}", b.scene.rho * b.scene.depth)])
        .arg("--measured")
        .arg(measurement_path())
        .arg("--json")
        .output()
        .unwrap();
    assert!(cli.status.success(), "{}", String::from_utf8_lossy(&cli.stderr));
    let json: serde_json::Value = serde_json::from_slice(&cli.stdout).unwrap();
    assert_eq!(json["still_node"], still);
    assert_eq!(json["moving_node"], moving);
    let cli_nu = json["poisson"].as_f64().unwrap();
    println!("fit-material: ν = {cli_nu:.12}, workbench: ν = {:.12}", r.poisson);
    assert!((cli_nu - r.poisson).abs() < 1e-9);
    assert!((json["interval"][0].as_f64().unwrap() - r.interval[0]).abs() < 1e-9);
    assert!((json["interval"][1].as_f64().unwrap() - r.interval[1]).abs() < 1e-9);
    // Applying it re-solves the squeeze at the fitted ν; the residual drops to about the noise.
    send(&mut app, WorkbenchCommand::ApplyFittedPoisson);
    let b = bench(&app);
    assert_eq!(b.scene.material.poisson, r.poisson);
    let after = cmp(&app).comparison.as_ref().unwrap().rms;
    println!("rms at ν = 0.3: {before:.3e} m; at the fitted ν: {after:.3e} m");
    assert!(after < 0.5 * before, "{after} vs {before}");
    assert_eq!(cmp(&app).comparison.as_deref().unwrap(), &core_alignment(b));
}

#[test]
fn bad_measurement_files_give_errors_not_panics() {
    let dir = std::env::temp_dir().join(format!("softgrasp-compare-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let mut app = app();
    let cases: Vec<(PathBuf, &str)> = vec![
        (dir.join("missing.csv"), "cannot read"),
        (write("garbage.csv", "hello, world\nfoo\n"), "cannot read"),
        (write("one.csv", "0.01,0.02\n"), "at least"),
        (write("two.csv", "0,0\n0.05,0.01\n"), "at least"),
        (
            write("nan.csv", "0,0\n0.05,0\n0.05,0.05\n0,0.05\nNaN,0.02\n0.02,0.01\n"),
            "finite",
        ),
        (write("space.csv", "0,0,0\n1,0,0\n0,1,0\n"), "planar"),
        (write("same.csv", "1,1\n1,1\n1,1\n1,1\n1,1\n1,1\n"), "coincide"),
    ];
    for (p, want) in &cases {
        send(&mut app, WorkbenchCommand::LoadMeasurement(p.clone()));
        let b = bench(&app);
        let e = b
            .error
            .as_ref()
            .unwrap_or_else(|| panic!("{}: no error", p.display()));
        assert!(e.contains(want), "{}: {e}", p.display());
        assert!(cmp(&app).measured.is_empty(), "a bad file is not loaded");
        send(&mut app, WorkbenchCommand::DismissError);
    }
    // A good file after the bad ones loads; a bad one after it keeps it.
    send(&mut app, WorkbenchCommand::LoadMeasurement(measurement_path()));
    assert!(cmp(&app).comparison.is_some());
    send(&mut app, WorkbenchCommand::LoadMeasurement(cases[3].0.clone()));
    assert!(bench(&app).error.is_some());
    assert_eq!(cmp(&app).measured.len(), POINTS);
    // Fitting without a squeeze to fit to, or without points, is refused with a message.
    send(&mut app, WorkbenchCommand::SetDepth(0.0));
    send(&mut app, WorkbenchCommand::FitPoisson);
    assert!(
        bench(&app).error.as_ref().unwrap().contains("depth"),
        "{:?}",
        bench(&app).error
    );
    send(&mut app, WorkbenchCommand::ClearMeasurement);
    assert!(cmp(&app).comparison.is_none() && bench(&app).scene.measurement.is_none());
    send(&mut app, WorkbenchCommand::FitPoisson);
    assert!(
        bench(&app)
            .error
            .as_ref()
            .unwrap()
            .contains("load measured points")
    );
    send(&mut app, WorkbenchCommand::ApplyFittedPoisson);
    assert!(bench(&app).error.as_ref().unwrap().contains("no fitted"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_running_fit_can_be_cancelled() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::LoadMeasurement(measurement_path()));
    app.world_mut().write_message(WorkbenchCommand::FitPoisson);
    app.update();
    assert!(
        !softgrasp::app::idle::is_idle(app.world()),
        "the fit counts as background work"
    );
    assert!(cmp(&app).fit_progress().is_some());
    send(&mut app, WorkbenchCommand::CancelTasks);
    let b = bench(&app);
    assert!(cmp(&app).fit.is_none());
    assert!(cmp(&app).fit_progress().is_none());
    assert_eq!(cmp(&app).note.as_deref(), Some("ν fit cancelled"));
    assert!(b.error.is_none(), "{:?}", b.error);
}

#[test]
fn the_alignment_follows_the_depth() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::LoadMeasurement(measurement_path()));
    send(&mut app, WorkbenchCommand::FitPoisson);
    let at_06 = cmp(&app).comparison.clone().unwrap();
    // The re-alignment runs off the frame: right after the change it is pending and the last
    // alignment is still shown.
    app.world_mut().write_message(WorkbenchCommand::SetDepth(0.3));
    app.update();
    assert!(!softgrasp::app::idle::is_idle(app.world()));
    assert_eq!(cmp(&app).comparison.as_ref(), Some(&at_06));
    settle(&mut app);
    let b = bench(&app);
    let at_03 = cmp(&app).comparison.as_deref().cloned().unwrap();
    assert_eq!(at_03, core_alignment(b), "re-aligned to the new shape");
    assert_ne!(at_03.rms, at_06.rms);
    println!(
        "rms at depth 0.6: {:.3e} m, at depth 0.3: {:.3e} m",
        at_06.rms, at_03.rms
    );
    // The measurement was made at depth 0.6: the shallower squeeze fits it worse.
    assert!(at_03.rms > at_06.rms);
    // The fit stays, marked as made for another squeeze.
    assert!(cmp(&app).fit.is_some() && !cmp(&app).fit_is_current(b));
    assert_eq!(cmp(&app).measured.len(), POINTS);
    // A display-only change (the drawn exaggeration) keeps the alignment.
    send(&mut app, WorkbenchCommand::SetScale(10.0));
    assert_eq!(cmp(&app).comparison.as_deref(), Some(&at_03));
}

fn scene_path(name: &str) -> PathBuf {
    root().join("assets/scenes").join(name)
}

#[test]
fn the_compare_scene_opens_with_the_measurement_and_its_fit() {
    let mut app = app();
    send(
        &mut app,
        WorkbenchCommand::Open(scene_path("compare_measurement.json")),
    );
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    assert_eq!(cmp(&app).measured.len(), POINTS);
    assert!(cmp(&app).comparison.is_some());
    let f = cmp(&app).fit.as_ref().expect("the scene fits on open");
    assert!((f.fit.poisson - TRUE_NU).abs() < 0.02);
    // Saved and opened again, the measurement comes along (the path made absolute).
    let dir = std::env::temp_dir().join(format!("softgrasp-compare-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let saved = dir.join("s.json");
    send(&mut app, WorkbenchCommand::SaveScene(saved.clone()));
    let s = Scene::load(&saved).unwrap();
    let m = s.measurement.expect("saved with the scene");
    assert!(Path::new(&m.points).is_absolute() && m.points.exists());
    // Opening a scene without one clears it; older scenes still load.
    send(
        &mut app,
        WorkbenchCommand::Open(scene_path("default_mid_squeeze.json")),
    );
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    assert!(b.scene.measurement.is_none() && cmp(&app).measured.is_empty() && cmp(&app).fit.is_none());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn residual_magnification_is_a_round_number() {
    use softgrasp::app::compare::residual_magnification;
    assert_eq!(residual_magnification(1e-5, 0.1), 500.0);
    assert_eq!(residual_magnification(3e-5, 0.1), 100.0);
    assert_eq!(residual_magnification(0.1, 0.1), 1.0);
    assert_eq!(residual_magnification(0.0, 0.1), 1.0);
    assert_eq!(residual_magnification(f64::NAN, 0.1), 1.0);
}

/// Loading, re-aligning while the depth plays and fitting never compute on the frame: every
/// frame's main-thread CPU time stays under 50 ms (one alignment alone takes about 60 ms).
#[test]
fn comparing_and_fitting_never_block_a_frame() {
    use bevy::ecs::schedule::SingleThreadedExecutor;
    let mut app = app();
    app.edit_schedule(Update, |s| {
        s.set_executor(SingleThreadedExecutor::new());
    });
    let mut worst = 0.0_f64;
    let mut frames = 0;
    let mut frame = |app: &mut App, c: Option<WorkbenchCommand>| {
        if let Some(c) = c {
            app.world_mut().write_message(c);
        }
        let t = thread_cpu_ms();
        app.update();
        worst = worst.max(thread_cpu_ms() - t);
        frames += 1;
        std::thread::sleep(Duration::from_millis(4));
    };
    frame(
        &mut app,
        Some(WorkbenchCommand::LoadMeasurement(measurement_path())),
    );
    frame(&mut app, Some(WorkbenchCommand::FitPoisson));
    frame(&mut app, Some(WorkbenchCommand::SetPlaying(true)));
    let start = Instant::now();
    while bench(&app).playing || !softgrasp::app::idle::is_idle(app.world()) {
        frame(&mut app, None);
        assert!(start.elapsed() < Duration::from_secs(120));
    }
    println!("{frames} frames, worst main-thread CPU time {worst:.1} ms");
    assert!(worst < 50.0, "{worst} ms");
    let b = bench(&app);
    assert!(cmp(&app).fit.is_some() && cmp(&app).comparison.is_some());
    assert_eq!(cmp(&app).comparison.as_deref().unwrap(), &core_alignment(b));
}
