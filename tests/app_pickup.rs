//! The workbench's pick-up mode (thesis Chapter 6, issue 16): headless with MinimalPlugins and
//! the state plugin, driven by the messages the panels send — and, at the end, the real app
//! without a GPU driven by window input (clicks on the solid, on Run and on the timeline) with
//! a frame probe of the main thread.
#![cfg(feature = "gui")]

use std::time::{Duration, Instant};

use bevy::prelude::*;
use nalgebra::Point3;
use softgrasp::app::pickup::{
    PLAY_SECONDS, PickupCommand, PickupLayout, PickupMode, SLIP, STICK, contact_marks,
};
use softgrasp::app::state::{Workbench, WorkbenchCommand};
use softgrasp::pickup::{Body, Phase, Status, pickup};
use softgrasp::scene::{PickupScene, Scene};

#[path = "common/headless_app.rs"]
mod headless_app;
#[path = "common/windowed_app.rs"]
mod windowed_app;
use headless_app::{app, bench, send, send_message, settle};

fn scene_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(format!("{name}.json"))
}

fn cmd(app: &mut App, c: PickupCommand) {
    send_message(app, c);
}

/// The mode's state (None while it is off).
fn pickup_mode(app: &App) -> Option<&PickupMode> {
    app.world().get_resource::<PickupMode>()
}

fn shown(app: &App) -> usize {
    let b = bench(app);
    pickup_mode(app)
        .unwrap()
        .shown_index(b.scene.pickup.unwrap().shown)
        .expect("a run is shown")
}

fn states(app: &App) -> usize {
    pickup_mode(app)
        .unwrap()
        .run
        .as_ref()
        .expect("a finished pick-up")
        .result
        .states
        .len()
}

/// The surface node of the bench's solid nearest to `p`.
fn node_near(app: &App, p: [f64; 3]) -> usize {
    let s = bench(app).solid.as_ref().unwrap();
    let v = s.mesh.vertices();
    let q = Point3::from(p);
    *s.mesh
        .surface_nodes()
        .iter()
        .min_by(|a, b| (v[**a] - q).norm().total_cmp(&(v[**b] - q).norm()))
        .unwrap()
}

fn params(s: &PickupScene) -> PickupCommand {
    PickupCommand::SetParams {
        radius: s.radius,
        mu_finger: s.mu_finger,
        mu_table: s.mu_table,
        step: s.step,
        max_depth: s.max_depth,
        lift: s.lift,
    }
}

#[test]
fn opening_pickup_jelly_runs_in_the_background_and_shows_the_core_result() {
    let mut app = app();
    // The first frame after the open only starts the run: the frame does not wait for it.
    app.world_mut()
        .write_message(WorkbenchCommand::Open(scene_path("pickup_jelly")));
    // One frame applies the open and asks for the mode, the next enters it and starts the run.
    app.update();
    app.update();
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    let mode = pickup_mode(&app).expect("the scene opens in the pick-up mode");
    assert!(
        mode.is_running() && !softgrasp::app::idle::is_idle(app.world()),
        "the pick-up runs in the background"
    );
    assert!(
        softgrasp::app::idle::tasks(app.world())
            .iter()
            .any(|(l, _)| l.starts_with("picking up"))
    );
    let t0 = Instant::now();
    settle(&mut app);
    let wall = t0.elapsed();
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    let mode = pickup_mode(&app).unwrap();
    let settings = b.scene.pickup.unwrap();
    let run = mode.run.as_ref().expect("the pick-up finished");
    let res = &run.result;
    assert!(res.success, "{}", res.reason);
    assert!(res.force_closure.closure);
    // The two picks are the scene's finger points (snapped to surface nodes).
    let solid = b.solid.as_ref().unwrap();
    let at = settings.at.unwrap();
    assert_eq!(solid.picked, vec![node_near(&app, at[0]), node_near(&app, at[1])]);
    assert_eq!(mode.placement.map(|p| p.to_vec()), Some(solid.picked.clone()));
    assert_eq!(res.finger_nodes.to_vec(), solid.picked);
    // Every recorded state keeps its displacement; the scene's shown state is shown.
    assert!(res.states.iter().all(|s| s.displacement.is_some()));
    let k = shown(&app);
    assert_eq!(Some(k), settings.shown);
    assert_eq!(res.states[k].phase, Phase::Lift);

    // The same pick-up as the core's on the same mesh and parameters.
    let core = pickup(
        &solid.mesh,
        &b.scene.solid.as_ref().unwrap().material,
        &settings.params(at.map(Point3::from)),
        None,
    )
    .unwrap();
    assert_eq!(core.states.len(), res.states.len());
    assert_eq!(core.events, res.events);
    assert_eq!(core.lift_depth, res.lift_depth);
    assert_eq!(core.liftable_weight, res.liftable_weight);
    let (a, c) = (core.final_state().unwrap(), res.final_state().unwrap());
    for body in [Body::Finger1, Body::Finger2] {
        assert!((a.contacts.body_force(body) - c.contacts.body_force(body)).norm() < 1e-12);
    }
    // The drawn shape is the posed mesh moved by the shown state's displacement, and the
    // fingertips are the state's.
    let u = res.states[k].displacement.as_ref().unwrap();
    let x = res.mesh.vertices();
    let worst = (0..x.len())
        .map(|k| (mode.points[k] - x[k]) - nalgebra::Vector3::new(u[3 * k], u[3 * k + 1], u[3 * k + 2]))
        .map(|d| d.norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "{worst}");
    let tips = mode
        .finger_centres(Some(k), settings.radius)
        .expect("tips are drawn");
    assert_eq!(tips[0], res.states[k].contacts.bodies.fingers[0].unwrap());
    // The timeline accounts for every event, each at the state it leads to.
    let total: usize = run.timeline.iter().map(|r| r.count()).sum();
    assert_eq!(total, res.events.len());
    for r in &run.timeline {
        let s = &res.states[r.state];
        assert_eq!((s.phase, s.depth, s.lift), (r.phase, r.depth, r.lift));
    }
    for e in &res.events {
        let row = run
            .timeline
            .iter()
            .find(|r| {
                r.phase == e.phase
                    && match e.phase {
                        Phase::Rest => true,
                        Phase::Squeeze => (r.depth - e.depth).abs() < 1e-12,
                        Phase::Lift => (r.lift - e.lift).abs() < 1e-12,
                    }
            })
            .unwrap_or_else(|| panic!("no timeline row for {e:?}"));
        assert!(row.count() > 0);
    }
    eprintln!(
        "pickup_jelly: {} states, {} events, {} timeline rows; pick-up {:.2} s (open + run {:.2} s), lift depth {:.2} mm, lifted {:.2} mm",
        res.states.len(),
        res.events.len(),
        run.timeline.len(),
        run.seconds,
        wall.as_secs_f64(),
        1e3 * res.lift_depth.unwrap(),
        1e3 * res.lifted_height
    );
}

#[test]
fn two_picks_then_start_run_the_pick_up_and_new_picks_drop_the_old_run() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::Open(scene_path("foam_cube")));
    assert!(pickup_mode(&app).is_none());
    // Entering without a placement: the mode waits for two points, Run says so.
    cmd(&mut app, PickupCommand::Start);
    assert!(pickup_mode(&app).unwrap().placement.is_none());
    cmd(&mut app, PickupCommand::Run);
    let e = bench(&app)
        .error
        .clone()
        .expect("Run without a placement is refused");
    assert!(e.contains("click two surface points"), "{e}");
    send(&mut app, WorkbenchCommand::DismissError);

    let (a, c) = (
        node_near(&app, [-0.025, 0.0, 0.02]),
        node_near(&app, [0.025, 0.0, 0.02]),
    );
    send(&mut app, WorkbenchCommand::PickSolidNode(a));
    send(&mut app, WorkbenchCommand::PickSolidNode(c));
    let b = bench(&app);
    assert_eq!(pickup_mode(&app).unwrap().placement, Some([a, c]));
    assert!(pickup_mode(&app).unwrap().run.is_none(), "no run before Run");
    let v = b.solid.as_ref().unwrap().mesh.vertices();
    assert_eq!(
        b.scene.pickup.unwrap().at,
        Some([v[a], v[c]].map(|p| [p.x, p.y, p.z]))
    );
    cmd(&mut app, PickupCommand::Run);
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    let run = pickup_mode(&app).unwrap().run.as_ref().expect("Run ran");
    assert!(run.result.success, "{}", run.result.reason);
    assert_eq!(run.result.finger_nodes, [a, c]);
    assert_eq!(shown(&app), states(&app) - 1, "a new run shows its last state");

    // Exit and enter again with the picks kept: Start runs at once.
    cmd(&mut app, PickupCommand::Exit);
    assert!(pickup_mode(&app).is_none() && bench(&app).scene.pickup.is_none());
    cmd(&mut app, PickupCommand::Start);
    assert!(pickup_mode(&app).unwrap().run.is_some());

    // A new pick is a new placement: the run made for the old one goes.
    let d = node_near(&app, [0.0, -0.025, 0.02]);
    send(&mut app, WorkbenchCommand::PickSolidNode(d));
    let mode = pickup_mode(&app).unwrap();
    assert_eq!(mode.placement, Some([c, d]));
    assert!(mode.run.is_none());
}

#[test]
fn cancel_stops_the_run_and_the_last_finished_one_stays() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::Open(scene_path("pickup_jelly")));
    let before = pickup_mode(&app).unwrap().run.clone().unwrap();
    let mut s = bench(&app).scene.pickup.unwrap();
    s.mu_finger = 0.9;
    cmd(&mut app, params(&s));
    app.world_mut().write_message(PickupCommand::Run);
    app.update();
    assert!(pickup_mode(&app).unwrap().is_running());
    let t0 = Instant::now();
    cmd(&mut app, PickupCommand::Cancel);
    let stopped = t0.elapsed();
    let b = bench(&app);
    assert_eq!(b.error.as_deref(), Some("pick-up cancelled"));
    let mode = pickup_mode(&app).unwrap();
    assert!(!mode.is_running());
    let after = mode.run.as_ref().unwrap();
    assert_eq!(after.inputs, before.inputs, "the last finished run stays");
    assert_eq!(after.inputs.settings.mu_finger, 1.0);
    assert!(
        stopped < Duration::from_secs(2),
        "the run stops soon after Cancel ({stopped:?})"
    );
    // Cancel from the task list (CancelTasks) stops it too.
    app.world_mut().write_message(PickupCommand::Run);
    app.update();
    send(&mut app, WorkbenchCommand::CancelTasks);
    assert!(!pickup_mode(&app).unwrap().is_running());
    assert_eq!(bench(&app).error.as_deref(), Some("pick-up cancelled"));
}

#[test]
fn the_timeline_jumps_to_states_and_the_slider_and_play_go_through_every_state() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::Open(scene_path("pickup_foam_cube")));
    let run = pickup_mode(&app).unwrap().run.clone().unwrap();
    assert!(!run.result.success);
    assert!(run.timeline.len() >= 3, "{:?}", run.timeline);
    for r in &run.timeline {
        cmd(&mut app, PickupCommand::SetShown(r.state));
        assert_eq!(shown(&app), r.state);
        assert_eq!(bench(&app).scene.pickup.unwrap().shown, Some(r.state));
        let mode = pickup_mode(&app).unwrap();
        let u = run.result.states[r.state].displacement.as_ref().unwrap();
        let k = run.result.finger_nodes[0];
        let expect =
            run.result.mesh.vertices()[k] + nalgebra::Vector3::new(u[3 * k], u[3 * k + 1], u[3 * k + 2]);
        assert!((mode.points[k] - expect).norm() < 1e-15);
    }
    // Play from the start: the shown state advances n / PLAY_SECONDS per second, through the
    // last state, then stops.
    cmd(&mut app, PickupCommand::SetShown(0));
    cmd(&mut app, PickupCommand::SetPlaying(true));
    let n = states(&app);
    let mut seen = vec![shown(&app)];
    let mut frames: usize = 0;
    while pickup_mode(&app).unwrap().playing {
        app.update();
        seen.push(shown(&app));
        frames += 1;
        assert!(frames < 1000, "Play did not end");
    }
    assert!(seen.windows(2).all(|w| w[1] >= w[0]), "{seen:?}");
    assert_eq!(*seen.last().unwrap(), n - 1);
    // 100 ms per frame: n states in PLAY_SECONDS.
    let expect = (PLAY_SECONDS / 0.1 * (n - 1) as f64 / n as f64).ceil() as usize;
    assert!(
        frames.abs_diff(expect) <= 1,
        "{frames} frames, about {expect} expected"
    );
    // Play at the end starts from the beginning.
    cmd(&mut app, PickupCommand::SetPlaying(true));
    assert_eq!(shown(&app), 0);
    cmd(&mut app, PickupCommand::SetPlaying(false));
}

#[test]
fn the_lift_is_drawn_as_it_happened_and_contacts_are_coloured_by_the_core_states() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::Open(scene_path("pickup_jelly")));
    let run = pickup_mode(&app).unwrap().run.clone().unwrap();
    let res = &run.result;
    let lift: Vec<usize> = (0..res.states.len())
        .filter(|&i| res.states[i].phase == Phase::Lift)
        .collect();
    assert!(lift.len() > 10);
    let (mut stick, mut slip) = (0, 0);
    let mut lowest_prev = f64::NEG_INFINITY;
    for i in 0..res.states.len() {
        cmd(&mut app, PickupCommand::SetShown(i));
        let mode = pickup_mode(&app).unwrap();
        let st = &res.states[i];
        // Every contact of the core's state is drawn, in the colour of its status, the cone
        // about the body's normal containing the force (the core keeps forces in their cones).
        let marks = contact_marks(mode, Some(i));
        let active: Vec<_> = st.contacts.active().collect();
        assert_eq!(marks.len(), active.len(), "state {i}");
        for (m, p) in marks.iter().zip(&active) {
            assert_eq!((m.node, m.body, m.status), (p.node, p.body, p.status));
            assert_eq!(m.color, if p.status == Status::Slip { SLIP } else { STICK });
            if p.force.norm() > 1e-9 {
                let angle = (-m.axis).angle(&p.force);
                assert!(
                    angle <= m.half_angle + 1e-6,
                    "state {i}: node {} force at {angle} rad from the normal, cone {}",
                    p.node,
                    m.half_angle
                );
            }
            match p.status {
                Status::Stick => stick += 1,
                Status::Slip => slip += 1,
                Status::Free => unreachable!("active pairs touch"),
            }
        }
        // During the lift the object and the tips go up with the fingers.
        if st.phase == Phase::Lift {
            let tips = mode.finger_centres(Some(i), 0.0).unwrap();
            let start = res.finger_start[0] + res.directions[0] * st.depth;
            assert!((tips[0].z - start.z - st.lift).abs() < 1e-12);
            let lowest = mode.points.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
            assert!(lowest >= lowest_prev - 1e-9, "state {i}: the object sinks");
            lowest_prev = lowest;
        }
    }
    assert!(
        stick > 0 && slip > 0,
        "both colours drawn: {stick} stick, {slip} slip"
    );
    assert!(
        (lowest_prev - res.lifted_height).abs() < 1e-12,
        "{lowest_prev} vs {}",
        res.lifted_height
    );
    assert!(lowest_prev > 0.0, "the jelly hangs above the table at the end");
}

#[test]
fn bad_parameters_are_refused_with_a_message() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::Open(scene_path("pickup_foam_cube")));
    let good = bench(&app).scene.pickup.unwrap();
    type Change = fn(&mut PickupScene);
    let cases: [(&str, Change); 6] = [
        ("fingertip radius", |s| s.radius = -0.01),
        ("fingertip radius", |s| s.radius = f64::NAN),
        ("finger friction", |s| s.mu_finger = -0.1),
        ("step", |s| s.step = 0.0),
        ("lift", |s| s.lift = f64::INFINITY),
        ("exceed", |s| s.step = 1e-9),
    ];
    for (what, f) in cases {
        let mut s = good;
        f(&mut s);
        cmd(&mut app, params(&s));
        let b = bench(&app);
        let e = b.error.clone().expect("refused");
        assert!(
            e.starts_with("pick-up settings refused") && e.contains(what),
            "{what}: {e}"
        );
        assert_eq!(b.scene.pickup.unwrap(), good, "{what}: the settings stay");
        send(&mut app, WorkbenchCommand::DismissError);
    }
    // A state that does not exist.
    cmd(&mut app, PickupCommand::SetShown(10_000));
    assert!(bench(&app).error.as_deref().unwrap().contains("no state 10000"));
    send(&mut app, WorkbenchCommand::DismissError);
    // The core refuses a placement whose fingertip would cut through the table, with its
    // reason, and the last run stays.
    let low = node_near(&app, [-0.025, 0.0, 0.0]);
    send(&mut app, WorkbenchCommand::PickSolidNode(low));
    cmd(&mut app, PickupCommand::Run);
    let e = bench(&app).error.clone().expect("refused by the core");
    assert!(
        e.starts_with("pick-up refused") && e.contains("through the table"),
        "{e}"
    );
    // The panel shows it too, in place of the report.
    let mode = pickup_mode(&app).unwrap();
    assert!(mode.run.is_none());
    assert_eq!(mode.last_error.as_deref(), Some(e.as_str()));
    // The mode needs a solid.
    send(
        &mut app,
        WorkbenchCommand::Open(scene_path("default_mid_squeeze")),
    );
    cmd(&mut app, PickupCommand::Start);
    assert!(pickup_mode(&app).is_none());
    assert!(bench(&app).error.as_deref().unwrap().contains("needs a solid"));
}

#[test]
fn pick_up_settings_save_and_reload_and_invalid_scenes_are_refused() {
    let dir = std::env::temp_dir().join(format!("softgrasp-app-pickup-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut app = app();
    send(&mut app, WorkbenchCommand::Open(scene_path("pickup_foam_cube")));
    cmd(&mut app, PickupCommand::SetShown(3));
    let p = dir.join("saved.json");
    send(&mut app, WorkbenchCommand::SaveScene(p.clone()));
    let saved = Scene::load(&p).unwrap();
    assert_eq!(saved.pickup, bench(&app).scene.pickup);
    assert_eq!(saved.pickup.unwrap().shown, Some(3));
    send(&mut app, WorkbenchCommand::Open(p.clone()));
    assert_eq!(shown(&app), 3, "the saved state is shown again");
    // Invalid scenes: a pick-up without a solid, or with the restoration mode too.
    let mut bad = Scene::load(&scene_path("pickup_jelly")).unwrap();
    bad.restoration = Some(Default::default());
    assert!(bad.validate().unwrap_err().to_string().contains("one mode"));
    let bad = Scene {
        pickup: Some(PickupScene::default()),
        ..Scene::default()
    };
    assert!(bad.validate().unwrap_err().to_string().contains("no solid"));
    // The restoration mode replaces the pick-up mode.
    send(&mut app, WorkbenchCommand::Open(scene_path("pickup_foam_cube")));
    send_message(&mut app, softgrasp::app::restore::RestoreCommand::Start);
    assert!(pickup_mode(&app).is_none() && bench(&app).scene.pickup.is_none());
    assert!(
        app.world()
            .contains_resource::<softgrasp::app::restore::RestoreMode>()
    );
    std::fs::remove_dir_all(&dir).ok();
}

// ---- the real app, driven by window input ----

mod input {
    use super::windowed_app::{self, frames, probe, settle as settle_frames, single_threaded, window};
    use super::*;
    use bevy::input::ButtonState;
    use bevy::input::keyboard::KeyboardInput;
    use bevy::input::mouse::MouseButtonInput;

    use bevy::window::{CursorMoved, WindowEvent};
    use softgrasp::app::pickup::PickupPart;
    use softgrasp::app::solid_view::SolidSurface;
    use softgrasp::app::view::WorkbenchCamera;

    fn app_on(bench: Workbench) -> App {
        windowed_app::app_on(bench, 1400, 860, 1.0)
    }

    fn send_move(app: &mut App, pos: Vec2) {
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
    }

    fn send_button(app: &mut App, state: ButtonState) {
        let w = window(app);
        let msg = MouseButtonInput {
            button: MouseButton::Left,
            state,
            window: w,
        };
        app.world_mut().write_message(msg);
        app.world_mut().write_message(WindowEvent::MouseButtonInput(msg));
    }

    fn click(app: &mut App, pos: Vec2) {
        send_move(app, pos);
        app.update();
        send_button(app, ButtonState::Pressed);
        app.update();
        send_button(app, ButtonState::Released);
        app.update();
        settle_frames(app);
    }

    fn layout(app: &App) -> PickupLayout {
        app.world().resource::<PickupLayout>().clone()
    }

    fn visible(app: &mut App, part: PickupPart) -> bool {
        let world = app.world_mut();
        world
            .query::<(&PickupPart, &Visibility)>()
            .iter(world)
            .any(|(p, v)| *p == part && *v == Visibility::Visible)
    }

    /// Where the GPU draws world point `p` (clip space → the camera's viewport → logical px).
    fn screen_of(app: &mut App, p: Point3<f64>) -> Vec2 {
        let world = app.world_mut();
        let (cam, gt) = world
            .query_filtered::<(&Camera, &GlobalTransform), With<WorkbenchCamera>>()
            .single(world)
            .unwrap();
        let p = Vec3::new(p.x as f32, p.y as f32, p.z as f32);
        let clip = cam.clip_from_view() * gt.to_matrix().inverse() * p.extend(1.0);
        let ndc = clip.truncate() / clip.w;
        let vp = cam.viewport.clone().expect("the panels set the 3D viewport");
        let (pos, size) = (vp.physical_position.as_vec2(), vp.physical_size.as_vec2());
        let physical = pos + Vec2::new((ndc.x + 1.0) / 2.0 * size.x, (1.0 - ndc.y) / 2.0 * size.y);
        physical / cam.target_scaling_factor().unwrap()
    }

    /// A surface node of the drawn object facing the camera squarely, near world point `p`.
    fn facing_node_near(app: &mut App, p: [f64; 3]) -> usize {
        let world = app.world_mut();
        let eye = world
            .query_filtered::<&GlobalTransform, With<WorkbenchCamera>>()
            .single(world)
            .unwrap()
            .translation();
        let eye = Point3::new(f64::from(eye.x), f64::from(eye.y), f64::from(eye.z));
        let b = app.world().resource::<Workbench>();
        let mode = pickup_mode(app).unwrap();
        let s = b.solid.as_ref().unwrap();
        let (lo, hi) = softgrasp::mesh::bounding_box_3d(&mode.points);
        let c = nalgebra::center(&lo, &hi);
        let q = Point3::from(p);
        *s.mesh
            .surface_nodes()
            .iter()
            .filter(|&&k| {
                let x = mode.points[k];
                (x - c).normalize().dot(&(eye - x).normalize()) > 0.3
            })
            .min_by(|a, b| {
                (mode.points[**a] - q)
                    .norm()
                    .total_cmp(&(mode.points[**b] - q).norm())
            })
            .expect("a node faces the camera")
    }

    #[test]
    fn clicks_place_the_fingertips_run_and_jump_on_the_timeline() {
        let b = softgrasp::app::workbench_for(Some(scene_path("pickup_foam_cube"))).expect("the scene opens");
        let mut app = app_on(b);
        assert!(
            pickup_mode(&app).unwrap().run.is_some(),
            "run before the first click"
        );
        assert!(visible(&mut app, PickupPart::Surface), "the object is drawn");
        assert!(visible(&mut app, PickupPart::Finger(0)) && visible(&mut app, PickupPart::Finger(1)));
        assert!(visible(&mut app, PickupPart::Table));
        let solid_shown = {
            let world = app.world_mut();
            world
                .query_filtered::<&Visibility, With<SolidSurface>>()
                .iter(world)
                .any(|v| *v == Visibility::Visible)
        };
        assert!(!solid_shown, "the sag surface is hidden in the mode");

        // A click on a timeline row shows its state.
        let rows = layout(&app).rows;
        assert!(rows.len() >= 3, "{rows:?}");
        let (state, rect) = rows[1];
        assert_ne!(shown(&app), state);
        click(&mut app, rect.center());
        assert_eq!(shown(&app), state, "the clicked row's state is shown");
        // A click on the strip jumps to the state under the pointer (the first column: rest).
        let strip = layout(&app).strip.expect("the timeline strip is drawn");
        click(&mut app, Vec2::new(strip.min.x + 2.0, strip.center().y));
        assert_eq!(shown(&app), 0);

        // Two clicks on the drawn (posed, deformed) surface place the fingertips there: the
        // two front faces' nodes of the cube, facing the camera.
        let targets = [
            facing_node_near(&mut app, [0.0, -0.025, 0.02]),
            facing_node_near(&mut app, [0.025, 0.0, 0.02]),
        ];
        for k in targets {
            let p = app.world().get_resource::<PickupMode>().unwrap().points[k];
            let at = screen_of(&mut app, p);
            click(&mut app, at);
        }
        let mode = pickup_mode(&app).unwrap();
        assert_eq!(mode.placement, Some(targets), "the clicked nodes");
        assert!(mode.run.is_none(), "the old run went with the old placement");

        // Run: the pick-up of the new placement runs in the background.
        let run = layout(&app).run.expect("Run is drawn");
        send_move(&mut app, run.center());
        app.update();
        send_button(&mut app, ButtonState::Pressed);
        app.update();
        send_button(&mut app, ButtonState::Released);
        // The panel's command is applied in the next frame's update.
        frames(&mut app, 2);
        let mode = pickup_mode(&app).unwrap();
        assert!(mode.is_running() || mode.run.is_some(), "Run started it");
        settle_frames(&mut app);
        let run = pickup_mode(&app).unwrap().run.as_ref().expect("the run finished");
        assert_eq!(run.result.finger_nodes, targets);

        // Exit: the solid view is back.
        let exit = layout(&app).exit.expect("Exit is drawn");
        click(&mut app, exit.center());
        assert!(pickup_mode(&app).is_none());
        frames(&mut app, 3);
        assert!(!visible(&mut app, PickupPart::Surface));
        let start = layout(&app).start.expect("the entry button is drawn");
        click(&mut app, start.center());
        assert!(
            pickup_mode(&app).unwrap().run.is_some(),
            "entering with two picks runs at once"
        );
    }

    fn key(app: &mut App, key: KeyCode) {
        let w = window(app);
        for state in [ButtonState::Pressed, ButtonState::Released] {
            let msg = KeyboardInput {
                key_code: key,
                logical_key: bevy::input::keyboard::Key::Unidentified(
                    bevy::input::keyboard::NativeKey::Unidentified,
                ),
                state,
                text: None,
                repeat: false,
                window: w,
            };
            app.world_mut().write_message(msg.clone());
            app.world_mut().write_message(WindowEvent::KeyboardInput(msg));
            app.update();
        }
        settle_frames(app);
    }

    #[test]
    fn arrow_keys_step_through_the_recorded_states() {
        let b = softgrasp::app::workbench_for(Some(scene_path("pickup_jelly"))).expect("the scene opens");
        let mut app = app_on(b);
        let n = states(&app);
        let saved = shown(&app);
        assert!(
            saved > 1 && saved + 1 < n,
            "the scene shows a state inside the run: {saved}"
        );
        key(&mut app, KeyCode::ArrowRight);
        assert_eq!(shown(&app), saved + 1);
        key(&mut app, KeyCode::End);
        assert_eq!(shown(&app), n - 1);
        key(&mut app, KeyCode::ArrowRight);
        assert_eq!(shown(&app), n - 1, "no state after the last");
        key(&mut app, KeyCode::ArrowLeft);
        key(&mut app, KeyCode::ArrowLeft);
        assert_eq!(shown(&app), n - 3);
        key(&mut app, KeyCode::Home);
        assert_eq!(shown(&app), 0);
        key(&mut app, KeyCode::ArrowRight);
        assert_eq!(shown(&app), 1);
        key(&mut app, KeyCode::End);
        assert_eq!(shown(&app), n - 1);
    }

    #[test]
    fn no_frame_of_the_pick_up_mode_computes_for_more_than_50_ms_on_the_main_thread() {
        let mut app = app_on(Workbench::default_scene());
        // All main schedules on the main thread: its CPU time is the whole frame's compute.
        single_threaded(&mut app);
        let send = |a: &mut App, c: WorkbenchCommand| {
            a.world_mut().write_message(c);
        };
        let send_p = |a: &mut App, c: PickupCommand| {
            a.world_mut().write_message(c);
        };
        let mut stages = Vec::new();
        stages.push((
            "open pickup_jelly (the pick-up in the background)",
            probe(&mut app, 5, |a, n| {
                if n == 0 {
                    send(a, WorkbenchCommand::Open(scene_path("pickup_jelly")));
                }
            }),
        ));
        assert!(app.world().get_resource::<PickupMode>().unwrap().run.is_some());
        stages.push((
            "play every state (the lift drawn)",
            probe(&mut app, 60, |a, n| {
                if n == 0 {
                    send_p(a, PickupCommand::SetShown(0));
                    send_p(a, PickupCommand::SetPlaying(true));
                }
            }),
        ));
        let recorded = app
            .world()
            .get_resource::<PickupMode>()
            .and_then(|m| m.run.as_ref())
            .map_or(0, |r| r.result.states.len());
        assert!(recorded > 10, "{recorded} states recorded");
        stages.push((
            "scrub the slider over every state",
            probe(&mut app, recorded, |a, n| {
                send_p(a, PickupCommand::SetShown(n % recorded));
            }),
        ));
        stages.push((
            "Run again with μ_F = 0.9",
            probe(&mut app, 5, |a, n| {
                if n == 0 {
                    let s = a.world().resource::<Workbench>().scene.pickup.unwrap();
                    send_p(a, params(&PickupScene { mu_finger: 0.9, ..s }));
                    send_p(a, PickupCommand::Run);
                }
            }),
        ));
        stages.push((
            "enter the mode on the foam cube",
            probe(&mut app, 5, |a, n| {
                if n == 0 {
                    send(a, WorkbenchCommand::Open(scene_path("pickup_foam_cube")));
                }
            }),
        ));
        for (stage, (worst, mean, n)) in &stages {
            eprintln!("{stage}: worst {worst:.1} ms, mean {mean:.2} ms over {n} frames");
        }
        for (stage, (worst, _, _)) in &stages {
            assert!(*worst < 50.0, "{stage}: a frame computed {worst:.1} ms");
        }
    }
}
