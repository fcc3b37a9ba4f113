//! The workbench's restoration mode (thesis Chapter 7, issue 14): headless with MinimalPlugins
//! and the state plugin, driven by the messages the panel sends — and, at the end, the real app
//! without a GPU driven by window input (clicks on the mode's buttons).
#![cfg(feature = "gui")]

use std::time::{Duration, Instant};

use bevy::prelude::*;
use softgrasp::app::restore::{
    FLIPPED_SCALE, FlippedSolid, RestoreCommand, RestoreLayout, RestoreMode, RestoredSurface,
    flipped_drawn_points,
};
use softgrasp::app::solid_view::SolidSurface;
use softgrasp::app::state::{Workbench, WorkbenchCommand};
use softgrasp::fem::SolidMaterial;
use softgrasp::restore::{RestoreOptions, restore};
use softgrasp::scene::{RestorationScene, Scene};

#[path = "common/headless_app.rs"]
mod headless_app;
#[path = "common/windowed_app.rs"]
mod windowed_app;
use headless_app::{app, bench, send, send_message, settle};

fn restore_cmd(app: &mut App, c: RestoreCommand) {
    send_message(app, c);
}

/// The mode's state (None while it is off).
fn restore_mode(app: &App) -> Option<&RestoreMode> {
    app.world().get_resource::<RestoreMode>()
}

fn idle(app: &App) -> bool {
    softgrasp::app::idle::is_idle(app.world())
}

fn params(r: f64, anderson: usize) -> RestoreCommand {
    RestoreCommand::SetParams {
        r,
        anderson,
        tol: 1e-6,
        max_iter: 100,
    }
}

fn scene_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(format!("{name}.json"))
}

fn max_diff(a: &[nalgebra::Point3<f64>], b: &[nalgebra::Point3<f64>]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs().max())
        .fold(0.0, f64::max)
}

/// The iterations of the finished run and whether it converged.
fn outcome(app: &App) -> (usize, bool) {
    let run = restore_mode(app)
        .and_then(|m| m.run.as_ref())
        .expect("a finished restoration");
    (run.result.iterations, run.result.converged)
}

#[test]
fn opening_restore_jelly_converges_and_shows_the_restored_shape() {
    let mut app = app();
    let t0 = Instant::now();
    send(&mut app, WorkbenchCommand::Open(scene_path("restore_jelly")));
    let wall = t0.elapsed();
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    let solid = b.solid.as_ref().expect("the jelly is on the bench");
    let mode = restore_mode(&app).expect("the scene opens in the restoration mode");
    let settings = b.scene.restoration.expect("the scene's settings");
    assert_eq!((settings.r, settings.anderson, settings.shown), (1.0, 0, 1.0));
    let run = mode.run.as_ref().expect("the restoration ran in the background");
    assert!(run.result.converged, "{}", run.result.reason());
    assert_eq!(run.result.iterates.len(), run.result.iterations + 1);
    assert_eq!(run.iterations(), run.result.iterations);
    assert_eq!(run.result.update_norms.len(), run.result.iterations);

    // The same shape as the core's restoration of the rest mesh on the scene's support.
    let core = restore(
        &*solid.mesh,
        &SolidMaterial::jelly(),
        &solid.fixed,
        &RestoreOptions::default(),
        None,
    )
    .unwrap();
    assert!(
        core.iterates.is_empty(),
        "the core keeps no iterates unless asked"
    );
    assert_eq!(core.iterations, run.result.iterations);
    let shown = mode.morph_points(1.0, 1.0);
    assert!(max_diff(&shown, &core.restored) < 1e-12);
    assert!(max_diff(&run.result.restored, &core.restored) < 1e-12);

    // The morph: t = 0 is the observed shape, t = 1 the restored one, in between in between.
    assert_eq!(mode.morph_points(0.0, 1.0), solid.mesh.vertices().to_vec());
    assert_eq!(mode.morph_points(0.0, 40.0), solid.mesh.vertices().to_vec());
    let h = |p: &[nalgebra::Point3<f64>]| softgrasp::gravity::height(p);
    let (h0, h1, hm) = (
        h(solid.mesh.vertices()),
        h(&shown),
        h(&mode.morph_points(0.5, 1.0)),
    );
    assert!(h0 < hm && hm < h1, "{h0} {hm} {h1}");
    // Exaggerated drawing: P̃ − x Δ.
    let x3 = mode.morph_points(1.0, 3.0);
    let k = solid
        .mesh
        .vertices()
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.z.total_cmp(&b.1.z))
        .unwrap()
        .0;
    let d = shown[k] - solid.mesh.vertices()[k];
    assert!(((x3[k] - solid.mesh.vertices()[k]) - 3.0 * d).norm() < 1e-12);

    // Table 7.1: the restored jelly is taller, the flipped predictions are made.
    let t = run.table.as_ref().expect("measures");
    assert!(t.restored.height > t.observed.height);
    assert!(t.restored.volume > t.observed.volume);
    let (a, c) = (
        t.flipped_from_observed
            .as_ref()
            .expect("flipped from the observed mesh")
            .measures,
        t.flipped_from_restored
            .as_ref()
            .expect("flipped from the restored mesh")
            .measures,
    );
    assert!(c.height > a.height, "{} vs {}", c.height, a.height);
    // Drawn beside the solid, scaled, standing on the table.
    let f = t.flipped_from_restored.as_ref().unwrap();
    let drawn = flipped_drawn_points(&solid.mesh, &f.vertices, 1);
    let hd = softgrasp::gravity::height(&drawn);
    assert!((hd - FLIPPED_SCALE * c.height).abs() < 1e-12, "{hd}");
    let (lo, hi) = solid.mesh.bounding_box();
    assert!(
        // Outside the jelly's base circle (radius 31 mm about its axis).
        drawn.iter().all(|p| {
            let (dx, dy) = (p.x - 0.5 * (lo.x + hi.x), p.y - 0.5 * (lo.y + hi.y));
            (dx * dx + dy * dy).sqrt() > 0.5 * (hi.x - lo.x)
        }),
        "beside, not inside the solid"
    );
    assert!((drawn.iter().map(|p| p.z).fold(f64::INFINITY, f64::min) - lo.z).abs() < 1e-12);
    eprintln!(
        "restore_jelly: {} iterations, restoration {:.1} ms (whole open + run {:.0} ms), height {:.5} → {:.5} m, flipped {:.5} vs {:.5} m",
        run.result.iterations,
        1e3 * run.seconds,
        1e3 * wall.as_secs_f64(),
        t.observed.height,
        t.restored.height,
        a.height,
        c.height
    );
}

#[test]
fn the_sphere_converges_at_r_one_half_diverges_at_r_one_and_anderson_is_faster() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::Open(scene_path("restore_sphere")));
    assert!(bench(&app).error.is_none(), "{:?}", bench(&app).error);
    assert_eq!(restore_mode(&app).unwrap().fixed.len(), 3);
    let (half, ok) = outcome(&app);
    assert!(ok, "r = 0.5 converges");

    // r = 1: reported as diverged in the UI state, not a crash; the run and its plots stay.
    restore_cmd(&mut app, params(1.0, 0));
    let b = bench(&app);
    let run = restore_mode(&app).unwrap().run.as_ref().unwrap();
    assert_eq!(run.inputs.settings.r, 1.0);
    assert!(
        !run.result.converged && run.result.diverged(),
        "{}",
        run.result.reason()
    );
    let e = b.error.as_deref().expect("the divergence is reported");
    assert!(e.starts_with("restoration diverged"), "{e}");
    assert!(!e.contains('‖'), "{e}");
    assert!(run.result.jacobian_ratios.iter().any(|&x| x > 1.0));
    let diverged_at = run.result.iterations;

    // Anderson (m = 5) on the undamped map converges, in fewer iterations than r = 0.5; the
    // divergence message goes.
    restore_cmd(&mut app, params(1.0, 5));
    let (aa, ok) = outcome(&app);
    assert!(ok, "Anderson converges");
    assert!(aa < half, "Anderson {aa} vs r = 0.5 {half}");
    assert!(bench(&app).error.is_none(), "{:?}", bench(&app).error);
    let run = restore_mode(&app).unwrap().run.as_ref().unwrap();
    assert!(run.result.anderson_steps > 0);
    // The sphere cannot stand on its top "face" (a single node): the flipped prediction says so.
    let t = run.table.as_ref().unwrap();
    assert!(t.flipped_from_observed.is_err());

    // Back to r = 0.5: the same count as on opening.
    restore_cmd(&mut app, params(0.5, 0));
    assert_eq!(outcome(&app), (half, true));
    eprintln!(
        "restore_sphere: r = 0.5 {half} iterations, r = 1 diverged at {diverged_at}, Anderson m = 5 {aa}"
    );

    // Invalid settings are refused with a message and change nothing.
    restore_cmd(&mut app, params(1.5, 0));
    assert!(bench(&app).error.as_deref().unwrap().contains("0 < r ≤ 1"));
    restore_cmd(
        &mut app,
        RestoreCommand::SetParams {
            r: 0.5,
            anderson: 0,
            tol: 1e-6,
            max_iter: 1_000_000,
        },
    );
    assert!(bench(&app).error.as_deref().unwrap().contains("exceeds 10000"));
    assert_eq!(bench(&app).scene.restoration.unwrap().r, 0.5);
}

#[test]
fn the_morph_slider_and_play_go_from_the_observed_to_the_restored_shape() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::Open(scene_path("restore_jelly")));
    restore_cmd(&mut app, RestoreCommand::SetMorph(0.0));
    let b = bench(&app);
    assert_eq!(b.scene.restoration.unwrap().shown, 0.0);
    let mode = restore_mode(&app).unwrap();
    let observed = b.solid.as_ref().unwrap().mesh.vertices().to_vec();
    assert_eq!(
        mode.morph_points(b.scene.restoration.unwrap().shown, 1.0),
        observed
    );
    let rev = mode.revision;
    restore_cmd(&mut app, RestoreCommand::SetMorph(1.0));
    let mode = restore_mode(&app).unwrap();
    assert!(mode.revision > rev);
    let run = mode.run.as_ref().unwrap();
    assert!(max_diff(&mode.morph_points(1.0, 1.0), &run.result.restored) < 1e-12);
    // Between two iterates the shape is their interpolation.
    let l = run.iterations() as f64;
    let mid = run.delta_at(1.5 / l);
    let (a, c) = (&run.result.iterates[1], &run.result.iterates[2]);
    for ((m, a), c) in mid.iter().zip(a).zip(c) {
        assert!((m - 0.5 * (a + c)).abs() < 1e-15);
    }
    restore_cmd(&mut app, RestoreCommand::SetMorph(1.2));
    assert!(bench(&app).error.is_some());
    send(&mut app, WorkbenchCommand::DismissError);

    // Play from the end starts over and runs to the restored shape in PLAY_SECONDS.
    restore_cmd(&mut app, RestoreCommand::SetPlaying(true));
    assert!(restore_mode(&app).unwrap().playing);
    let s0 = bench(&app).scene.restoration.unwrap().shown;
    assert!(s0 < 0.2, "{s0}");
    app.update();
    app.update();
    let s1 = bench(&app).scene.restoration.unwrap().shown;
    assert!(s1 > s0, "{s0} {s1}");
    restore_cmd(&mut app, RestoreCommand::SetPlaying(false));
    let s2 = bench(&app).scene.restoration.unwrap().shown;
    app.update();
    assert_eq!(bench(&app).scene.restoration.unwrap().shown, s2, "paused");
    restore_cmd(&mut app, RestoreCommand::SetPlaying(true));
    for _ in 0..40 {
        app.update();
    }
    let b = bench(&app);
    assert_eq!(b.scene.restoration.unwrap().shown, 1.0);
    assert!(
        !restore_mode(&app).unwrap().playing,
        "stops at the restored shape"
    );
}

#[test]
fn cancel_stops_a_run_and_the_last_finished_one_stays() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::Open(scene_path("restore_sphere")));
    let (half, _) = outcome(&app);
    // A heavily damped run to a tight tolerance: thousands of iterations.
    app.world_mut().write_message(RestoreCommand::SetParams {
        r: 0.01,
        anderson: 0,
        tol: 1e-12,
        max_iter: 10_000,
    });
    let start = Instant::now();
    while restore_mode(&app)
        .unwrap()
        .live_iterations()
        .is_none_or(|k| k < 5)
    {
        app.update();
        assert!(start.elapsed() < Duration::from_secs(30), "the run did not start");
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(!idle(&app));
    assert_eq!(
        softgrasp::app::idle::tasks(app.world()).len(),
        1,
        "the run is a background task"
    );
    let t = Instant::now();
    send(&mut app, WorkbenchCommand::CancelTasks);
    let stopped = t.elapsed();
    let b = bench(&app);
    assert!(idle(&app));
    assert!(stopped < Duration::from_secs(5), "{stopped:?}");
    assert_eq!(b.error.as_deref(), Some("restoration cancelled"));
    let run = restore_mode(&app).unwrap().run.as_ref().unwrap();
    assert_eq!((run.inputs.settings.r, run.result.iterations), (0.5, half));
    // The cancelled settings are not re-run by themselves; new ones run.
    for _ in 0..5 {
        app.update();
    }
    assert!(idle(&app));
    restore_cmd(&mut app, params(1.0, 5));
    assert!(outcome(&app).1);
    // The mode's own Cancel works the same way.
    app.world_mut().write_message(RestoreCommand::SetParams {
        r: 0.01,
        anderson: 0,
        tol: 1e-12,
        max_iter: 10_000,
    });
    app.update();
    assert!(!idle(&app));
    restore_cmd(&mut app, RestoreCommand::Cancel);
    assert_eq!(bench(&app).error.as_deref(), Some("restoration cancelled"));
}

#[test]
fn the_latest_settings_win_with_one_run_at_a_time() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::Open(scene_path("restore_sphere")));
    // Three changes in one frame, as a dragged slider sends them: the last one is run.
    for r in [0.3, 0.4, 0.6] {
        app.world_mut().write_message(params(r, 0));
    }
    app.update();
    assert!(softgrasp::app::idle::tasks(app.world()).len() <= 1);
    settle(&mut app);
    let run = restore_mode(&app).unwrap().run.clone().unwrap();
    assert_eq!(run.inputs.settings.r, 0.6);
    assert!(run.result.converged, "{}", run.result.reason());
    // A new material re-runs the restoration.
    let mut m = run.inputs.material;
    m.young *= 2.0;
    send(&mut app, WorkbenchCommand::SetSolidMaterial(m));
    let run = restore_mode(&app).unwrap().run.clone().unwrap();
    assert_eq!(run.inputs.material, m);
}

#[test]
fn restoration_settings_save_and_reload_and_older_scenes_open_without_the_mode() {
    let mut app = app();
    // An older 3D scene has no restoration: no mode; Start enters it with the defaults.
    send(&mut app, WorkbenchCommand::Open(scene_path("jelly")));
    assert!(restore_mode(&app).is_none());
    assert!(bench(&app).scene.restoration.is_none());
    restore_cmd(&mut app, RestoreCommand::Start);
    assert_eq!(bench(&app).scene.restoration, Some(RestorationScene::default()));
    let (n, ok) = outcome(&app);
    assert!(ok && n <= 8, "{n}");

    restore_cmd(
        &mut app,
        RestoreCommand::SetParams {
            r: 0.7,
            anderson: 3,
            tol: 1e-7,
            max_iter: 50,
        },
    );
    restore_cmd(&mut app, RestoreCommand::SetMorph(0.25));
    let dir = std::env::temp_dir().join(format!("softgrasp-app-restore-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("restore.json");
    send(&mut app, WorkbenchCommand::SaveScene(p.clone()));
    let want = RestorationScene {
        r: 0.7,
        anderson: 3,
        tol: 1e-7,
        max_iter: 50,
        shown: 0.25,
    };
    assert_eq!(Scene::load(&p).unwrap().restoration, Some(want));

    // A 2D scene ends the mode; the saved scene brings it back with its settings.
    send(
        &mut app,
        WorkbenchCommand::Open(scene_path("default_mid_squeeze")),
    );
    assert!(restore_mode(&app).is_none() && bench(&app).solid.is_none());
    send(&mut app, WorkbenchCommand::Open(p.clone()));
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    assert_eq!(b.scene.restoration, Some(want));
    let run = restore_mode(&app).unwrap().run.as_ref().unwrap();
    assert_eq!(run.inputs.settings.anderson, 3);
    assert!(run.result.converged);

    // Exit leaves the solid and drops the settings from the scene.
    restore_cmd(&mut app, RestoreCommand::Exit);
    assert!(restore_mode(&app).is_none() && bench(&app).solid.is_some());
    send(&mut app, WorkbenchCommand::SaveScene(p.clone()));
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(!text.contains("restoration"), "{text}");
    assert_eq!(Scene::load(&p).unwrap().restoration, None);

    // A restoration without a solid is refused; Start without a solid is a message.
    let mut bad: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene_path("default_mid_squeeze")).unwrap()).unwrap();
    bad["restoration"] = serde_json::json!({"r": 0.5});
    std::fs::write(&p, bad.to_string()).unwrap();
    assert!(Scene::load(&p).is_err());
    let mut bad: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene_path("restore_jelly")).unwrap()).unwrap();
    bad["restoration"]["r"] = serde_json::json!(0.0);
    std::fs::write(&p, bad.to_string()).unwrap();
    assert!(Scene::load(&p).is_err());
    send(
        &mut app,
        WorkbenchCommand::Open(scene_path("default_mid_squeeze")),
    );
    restore_cmd(&mut app, RestoreCommand::Start);
    assert!(restore_mode(&app).is_none());
    assert!(bench(&app).error.as_deref().unwrap().contains("needs a solid"));
    std::fs::remove_dir_all(&dir).ok();
}

// ---- the real app, driven by window input ----

mod input {
    use super::windowed_app::{self, frames, probe, settle as settle_frames, single_threaded, window};
    use super::*;
    use bevy::input::ButtonState;
    use bevy::input::mouse::MouseButtonInput;

    use bevy::window::{CursorMoved, WindowEvent};

    fn app_on(bench: Workbench) -> App {
        windowed_app::app_on(bench, 1400, 860, 1.0)
    }

    fn move_to(app: &mut App, pos: Vec2) {
        let w = window(app);
        let world = app.world_mut();
        let mut win = world.get_mut::<Window>(w).unwrap();
        let delta = win.cursor_position().map(|last| pos - last);
        win.set_physical_cursor_position(Some(pos.as_dvec2()));
        let msg = CursorMoved {
            window: w,
            position: pos,
            delta,
        };
        world.write_message(msg.clone());
        world.write_message(WindowEvent::CursorMoved(msg));
        app.update();
    }

    fn button(app: &mut App, state: ButtonState) {
        let w = window(app);
        let msg = MouseButtonInput {
            button: MouseButton::Left,
            state,
            window: w,
        };
        app.world_mut().write_message(msg);
        app.world_mut().write_message(WindowEvent::MouseButtonInput(msg));
        app.update();
    }

    fn click(app: &mut App, pos: Vec2) {
        move_to(app, pos);
        button(app, ButtonState::Pressed);
        button(app, ButtonState::Released);
        settle_frames(app);
    }

    fn layout(app: &App) -> RestoreLayout {
        app.world().resource::<RestoreLayout>().clone()
    }

    fn visible<C: Component>(app: &mut App) -> bool {
        let world = app.world_mut();
        world
            .query_filtered::<&Visibility, With<C>>()
            .iter(world)
            .any(|v| *v == Visibility::Visible)
    }

    #[test]
    fn clicks_on_play_exit_and_restore_drive_the_mode() {
        let b = softgrasp::app::workbench_for(Some(scene_path("restore_jelly"))).expect("the scene opens");
        let mut app = app_on(b);
        assert!(
            restore_mode(&app).unwrap().run.is_some(),
            "restored before the first click"
        );
        assert!(
            visible::<RestoredSurface>(&mut app),
            "the restored shape is drawn"
        );
        assert!(
            !visible::<SolidSurface>(&mut app),
            "the sag surface is hidden in the mode"
        );
        assert!(
            visible::<FlippedSolid>(&mut app),
            "the flipped predictions are drawn"
        );

        let play = layout(&app).play.expect("Play is drawn");
        click(&mut app, play.center());
        let w = app.world().resource::<Workbench>();
        assert!(restore_mode(&app).unwrap().playing, "Play starts the morph");
        assert!(w.scene.restoration.unwrap().shown < 0.5);
        let pause = layout(&app).play.unwrap();
        click(&mut app, pause.center());
        assert!(!app.world().get_resource::<RestoreMode>().unwrap().playing);

        let exit = layout(&app).exit.expect("Exit is drawn");
        click(&mut app, exit.center());
        assert!(restore_mode(&app).is_none());
        frames(&mut app, 3);
        assert!(!visible::<RestoredSurface>(&mut app));
        assert!(!visible::<FlippedSolid>(&mut app));
        assert!(visible::<SolidSurface>(&mut app), "the sag is drawn again");
        let start = layout(&app).start.expect("the entry button is drawn");
        click(&mut app, start.center());
        let run = restore_mode(&app).unwrap().run.as_ref().expect("run again");
        assert!(run.result.converged);
    }

    #[test]
    fn no_frame_of_the_restoration_mode_computes_for_more_than_50_ms_on_the_main_thread() {
        let mut app = app_on(Workbench::default_scene());
        // All main schedules on the main thread: its CPU time is the whole frame's compute.
        single_threaded(&mut app);
        let send = |a: &mut App, c: WorkbenchCommand| {
            a.world_mut().write_message(c);
        };
        let send_r = |a: &mut App, c: RestoreCommand| {
            a.world_mut().write_message(c);
        };
        let mut stages = Vec::new();
        stages.push((
            "open restore_jelly (restoration in the background)",
            probe(&mut app, 5, |a, n| {
                if n == 0 {
                    send(a, WorkbenchCommand::Open(scene_path("restore_jelly")));
                }
            }),
        ));
        assert!(app.world().get_resource::<RestoreMode>().unwrap().run.is_some());
        stages.push((
            "play the morph observed → restored",
            probe(&mut app, 60, |a, n| {
                if n == 0 {
                    send_r(a, RestoreCommand::SetPlaying(true));
                }
            }),
        ));
        stages.push((
            "drag r (a re-run per frame, the latest wins)",
            probe(&mut app, 20, |a, n| {
                if n < 20 {
                    send_r(a, params(1.0 - 0.02 * n as f64, 0));
                }
            }),
        ));
        stages.push((
            "Anderson m = 5",
            probe(&mut app, 5, |a, n| {
                if n == 0 {
                    send_r(a, params(1.0, 5));
                }
            }),
        ));
        for (stage, (worst, mean, _)) in &stages {
            eprintln!("{stage}: worst {worst:.1} ms, mean {mean:.1} ms per frame");
        }
        for (stage, (worst, _, _)) in &stages {
            assert!(*worst < 50.0, "{stage}: a frame computed {worst:.1} ms");
        }
        let run = app
            .world()
            .get_resource::<RestoreMode>()
            .unwrap()
            .run
            .clone()
            .unwrap();
        assert_eq!(run.inputs.settings.anderson, 5);
        assert!(run.result.converged);
    }
}
