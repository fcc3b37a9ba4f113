//! The workbench's pointer input, end to end without a GPU: the real app (DefaultPlugins with
//! rendering switched off and no winit, the workbench plugin with its camera, viewport and egui
//! pass) driven by the window messages winit would send — cursor moves and mouse buttons —
//! never by `WorkbenchCommand`s. Screen positions of boundary nodes come from the camera's
//! matrices and viewport the way the GPU maps them (clip space → viewport), independent of the
//! app's picking code.
#![cfg(feature = "gui")]

use bevy::input::ButtonState;
use bevy::input::mouse::MouseButtonInput;
use bevy::prelude::*;
use bevy::window::{CursorMoved, WindowEvent};
use softgrasp::app::ui::UiLayout;
use softgrasp::app::view::{self, HomeView, OrbitCamera, WorkbenchCamera};
use softgrasp::app::{Workbench, WorkbenchCommand};

#[path = "common/windowed_app.rs"]
mod windowed_app;
use windowed_app::{app_on, probe_stage, settle, single_threaded, window};

/// The workbench on the default scene in a `w × h` (logical) window at `scale` physical
/// pixels per logical pixel.
fn app(w: u32, h: u32, scale: f32) -> App {
    app_on(Workbench::default_scene(), w, h, scale)
}

/// What winit does on a cursor move: set the window's cursor and send `CursorMoved` (also as
/// a `WindowEvent`, which egui reads), and the device's raw `MouseMotion`. `pos` in logical
/// pixels.
fn move_to(app: &mut App, pos: Vec2) {
    send_move(app, pos);
    app.update();
}

/// The messages of a cursor move, without running a frame.
fn send_move(app: &mut App, pos: Vec2) {
    let w = window(app);
    let world = app.world_mut();
    let mut win = world.get_mut::<Window>(w).unwrap();
    let sf = win.resolution.scale_factor();
    let physical = (pos * sf).as_dvec2();
    let delta = win
        .physical_cursor_position()
        .map(|last| (physical.as_vec2() - last) / sf);
    win.set_physical_cursor_position(Some(physical));
    let msg = CursorMoved {
        window: w,
        position: (physical / f64::from(sf)).as_vec2(),
        delta,
    };
    if let Some(d) = delta {
        let motion = bevy::input::mouse::MouseMotion { delta: d };
        world.write_message(motion);
        world.write_message(WindowEvent::MouseMotion(motion));
    }
    world.write_message(msg.clone());
    world.write_message(WindowEvent::CursorMoved(msg));
}

/// The messages of a button going down or up, without running a frame.
fn send_button(app: &mut App, button: MouseButton, state: ButtonState) {
    let w = window(app);
    let msg = MouseButtonInput {
        button,
        state,
        window: w,
    };
    app.world_mut().write_message(msg);
    app.world_mut().write_message(WindowEvent::MouseButtonInput(msg));
}

fn mouse(app: &mut App, button: MouseButton, state: ButtonState) {
    send_button(app, button, state);
    app.update();
}

fn click(app: &mut App, pos: Vec2) {
    move_to(app, pos);
    mouse(app, MouseButton::Left, ButtonState::Pressed);
    mouse(app, MouseButton::Left, ButtonState::Released);
    settle(app);
}

/// A quick click: press and release arrive within one frame (as with `xdotool click`).
fn quick_click(app: &mut App, pos: Vec2) {
    move_to(app, pos);
    send_button(app, MouseButton::Left, ButtonState::Pressed);
    send_button(app, MouseButton::Left, ButtonState::Released);
    app.update();
    settle(app);
}

/// A drag with `button` from `a` to `b` in `steps` cursor moves.
fn drag(app: &mut App, button: MouseButton, a: Vec2, b: Vec2, steps: usize) {
    move_to(app, a);
    mouse(app, button, ButtonState::Pressed);
    for i in 1..=steps {
        move_to(app, a.lerp(b, i as f32 / steps as f32));
    }
    mouse(app, button, ButtonState::Released);
    settle(app);
}

/// Where the GPU draws world point `p`: clip = P · V⁻¹ · p, NDC to the camera's viewport
/// (physical pixels, y down), then logical pixels.
fn screen_of(app: &mut App, p: Vec3) -> Vec2 {
    let world = app.world_mut();
    let (cam, gt) = world
        .query_filtered::<(&Camera, &GlobalTransform), With<WorkbenchCamera>>()
        .single(world)
        .unwrap();
    let clip = cam.clip_from_view() * gt.to_matrix().inverse() * p.extend(1.0);
    let ndc = clip.truncate() / clip.w;
    let vp = cam.viewport.clone().expect("the panels set the 3D viewport");
    let (pos, size) = (vp.physical_position.as_vec2(), vp.physical_size.as_vec2());
    let physical = pos + Vec2::new((ndc.x + 1.0) / 2.0 * size.x, (1.0 - ndc.y) / 2.0 * size.y);
    let sf = cam.target_scaling_factor().unwrap();
    physical / sf
}

fn bench(app: &App) -> &Workbench {
    app.world().resource::<Workbench>()
}

fn fingers(app: &App) -> [usize; 2] {
    bench(app).scene.fingers.expect("fingers are placed")
}

/// The drawn position of boundary node `k` on the plate's top face.
fn node_on_screen(app: &mut App, k: usize) -> Vec2 {
    let b = bench(app);
    let p = view::drawn_points(b)[k];
    let z = softgrasp::draw::plate_half_thickness(&b.mesh);
    screen_of(app, Vec3::new(p.x as f32, p.y as f32, z))
}

/// The drawn finger marker of node `k`.
fn marker_on_screen(app: &mut App, k: usize) -> Vec2 {
    let b = bench(app);
    let p = view::drawn_points(b)[k];
    let z = softgrasp::draw::overlay_z(&b.mesh);
    screen_of(app, Vec3::new(p.x as f32, p.y as f32, z))
}

fn outer_loop(app: &App) -> Vec<usize> {
    bench(app).mesh.loops()[0].nodes.clone()
}

fn view_rect(app: &App) -> Rect {
    app.world()
        .resource::<UiLayout>()
        .view
        .expect("the 3D view has a rectangle")
}

fn orbit(app: &App) -> OrbitCamera {
    *app.world().resource::<OrbitCamera>()
}

/// Clicks the projected positions of several boundary nodes and checks that each click places
/// the next finger (still, moving, still, …) on that very node; every other click is quick.
fn clicks_land_on_nodes(app: &mut App, picks: &[usize]) {
    let l = outer_loop(app);
    for (i, &pick) in picks.iter().enumerate() {
        let k = l[pick % l.len()];
        let before = fingers(app);
        let which = bench(app).next_finger;
        let at = node_on_screen(app, k);
        assert!(
            view_rect(app).contains(at),
            "node {k} is drawn at {at}, outside the view"
        );
        if i % 2 == 0 {
            click(app, at);
        } else {
            quick_click(app, at);
        }
        let after = fingers(app);
        assert_eq!(
            after[which], k,
            "click {i} at {at} on node {k} (fingers {before:?} -> {after:?})"
        );
        assert_eq!(after[1 - which], before[1 - which], "the other finger stayed");
    }
}

#[test]
fn clicks_at_projected_boundary_nodes_place_fingers_there_in_several_views() {
    let mut app = app(1400, 860, 1.0);
    assert_eq!(bench(&app).scene.fingers, Some([0, 76]));
    // The opening view.
    clicks_land_on_nodes(&mut app, &[10, 40, 70, 100, 130, 150]);

    // Orbited by a left-drag in empty space (near the bottom-left corner of the view).
    let r = view_rect(&app);
    let corner = r.min + Vec2::new(40.0, r.height() - 40.0);
    drag(
        &mut app,
        MouseButton::Left,
        corner,
        corner + Vec2::new(120.0, -60.0),
        6,
    );
    let o = orbit(&app);
    let home = app.world().resource::<HomeView>().0;
    assert!(
        (o.yaw - home.yaw).abs() > 0.5 && (o.pitch - home.pitch).abs() > 0.2,
        "{o:?}"
    );
    clicks_land_on_nodes(&mut app, &[5, 60, 120]);

    // Panned (right-drag) and zoomed in (wheel) too.
    let c = r.min + Vec2::new(60.0, 60.0);
    drag(&mut app, MouseButton::Right, c, c + Vec2::new(80.0, 30.0), 4);
    assert_ne!(orbit(&app).target, o.target);
    move_to(&mut app, r.center());
    let wheel = bevy::input::mouse::MouseWheel {
        unit: bevy::input::mouse::MouseScrollUnit::Line,
        x: 0.0,
        y: 1.0,
        window: window(&mut app),
        phase: bevy::input::touch::TouchPhase::Moved,
    };
    app.world_mut().write_message(wheel);
    app.world_mut().write_message(WindowEvent::MouseWheel(wheel));
    settle(&mut app);
    assert!(orbit(&app).distance < o.distance, "the wheel zooms in");
    clicks_land_on_nodes(&mut app, &[30, 90]);

    // Reset view (the real button) brings back the opening view exactly; clicks still land.
    let reset = app
        .world()
        .resource::<UiLayout>()
        .reset_view
        .expect("Reset view is drawn");
    click(&mut app, reset.center());
    assert_eq!(orbit(&app), home);
    clicks_land_on_nodes(&mut app, &[20, 80, 140]);
}

/// The drawn position of boundary node `k` moved `inward` (a fraction of the object's size)
/// along the inward normal, on the top face.
fn inside_node_on_screen(app: &mut App, k: usize, inward: f32) -> Vec2 {
    let b = bench(app);
    let pts = view::drawn_points(b);
    let pos = b.mesh.boundary_position(k).unwrap();
    let (prev, next) = b.mesh.loops()[pos.loop_index].neighbours(pos.position);
    let t = (pts[next] - pts[prev]).normalize();
    let n = Vec2::new(-t.y as f32, t.x as f32); // the outer loop is counter-clockwise
    let p = Vec2::new(pts[k].x as f32, pts[k].y as f32) + n * inward * softgrasp::draw::plate_size(&b.mesh);
    let z = softgrasp::draw::plate_half_thickness(&b.mesh);
    screen_of(app, p.extend(z))
}

#[test]
fn clicks_on_the_plate_near_the_boundary_pick_the_nearest_boundary_node() {
    let mut app = app(1400, 860, 1.0);
    let l = outer_loop(&app);
    for pick in [12, 50, 88, 126] {
        let k = l[pick];
        let which = bench(&app).next_finger;
        let at = inside_node_on_screen(&mut app, k, 0.03);
        quick_click(&mut app, at);
        assert_eq!(fingers(&app)[which], k, "click at {at} inside node {k}");
    }
}

#[test]
fn clicks_land_with_the_map_panel_open_on_a_high_dpi_window_of_another_size() {
    let mut app = app(1500, 900, 2.0);
    app.world_mut().write_message(WorkbenchCommand::SetShowMap(true));
    settle(&mut app);
    assert!(bench(&app).map.is_some());
    let r = view_rect(&app);
    assert!(
        r.max.x < 1500.0 - 400.0,
        "the map panel takes the right side: {r:?}"
    );
    clicks_land_on_nodes(&mut app, &[15, 55, 95, 135]);
    // A click in empty space (a corner of the view) moves no finger.
    let before = fingers(&app);
    click(&mut app, r.min + Vec2::new(20.0, 20.0));
    assert_eq!(fingers(&app), before);
}

#[test]
fn dragging_a_finger_moves_it_along_the_boundary_and_other_drags_orbit() {
    let mut app = app(1400, 860, 1.0);
    let l = outer_loop(&app);
    let [still, moving] = fingers(&app);
    let pos = l.iter().position(|&k| k == moving).unwrap();
    let target = l[(pos + 6) % l.len()];
    let o = orbit(&app);
    // Press on the moving finger's marker, drag through the boundary nodes to `target`.
    let at = marker_on_screen(&mut app, moving);
    move_to(&mut app, at);
    mouse(&mut app, MouseButton::Left, ButtonState::Pressed);
    for step in 1..=6 {
        let k = l[(pos + step) % l.len()];
        // The deformed shape changes as the finger moves: aim at where the node is drawn now.
        let at = node_on_screen(&mut app, k);
        move_to(&mut app, at);
        settle(&mut app);
        assert_eq!(fingers(&app)[1], k, "dragged onto node {k}");
    }
    mouse(&mut app, MouseButton::Left, ButtonState::Released);
    settle(&mut app);
    assert_eq!(fingers(&app), [still, target]);
    assert_eq!(orbit(&app), o, "dragging a finger does not orbit");

    // A drag that starts away from the fingers (on the object's interior) orbits.
    let middle = orbit(&app).target;
    let centre = screen_of(&mut app, middle);
    drag(
        &mut app,
        MouseButton::Left,
        centre,
        centre + Vec2::new(-90.0, -40.0),
        5,
    );
    assert_eq!(fingers(&app), [still, target], "orbiting moves no finger");
    let o2 = orbit(&app);
    assert!((o2.yaw - (o.yaw + 0.008 * 90.0)).abs() < 1e-4, "{o2:?}");
    assert!((o2.pitch - (o.pitch + 0.008 * 40.0)).abs() < 1e-4, "{o2:?}");
}

#[test]
fn a_finger_drag_whose_events_arrive_in_one_slow_frame_still_moves_the_finger() {
    let mut app = app(1400, 860, 1.0);
    let l = outer_loop(&app);
    let [still, moving] = fingers(&app);
    let pos = l.iter().position(|&k| k == moving).unwrap();
    let target = l[(pos + l.len() - 3) % l.len()];
    let o = orbit(&app);
    // Press on the moving finger, move to node `target`, release — all before the next frame.
    let (from, to) = (
        marker_on_screen(&mut app, moving),
        node_on_screen(&mut app, target),
    );
    move_to(&mut app, from);
    send_button(&mut app, MouseButton::Left, ButtonState::Pressed);
    for i in 1..=4 {
        send_move(&mut app, from.lerp(to, i as f32 / 4.0));
    }
    send_button(&mut app, MouseButton::Left, ButtonState::Released);
    app.update();
    settle(&mut app);
    assert_eq!(fingers(&app), [still, target]);
    assert_eq!(orbit(&app), o, "no orbit");
}

#[test]
fn the_panel_takes_clicks_over_it_and_the_view_ignores_them() {
    let mut app = app(1400, 860, 1.0);
    let before = fingers(&app);
    let o = orbit(&app);
    let r = view_rect(&app);
    // A drag that starts over the left panel (below its controls) neither orbits nor places.
    let a = Vec2::new(r.min.x * 0.5, r.max.y - 30.0);
    drag(&mut app, MouseButton::Left, a, a + Vec2::new(400.0, -200.0), 5);
    assert_eq!(orbit(&app), o);
    assert_eq!(fingers(&app), before);
}

/// Frames in which egui changed a texture (the font atlas) and frames in which the image
/// assets announced a change of an egui texture.
#[derive(Resource, Default, Debug)]
struct TextureLog {
    frame: u32,
    delta_frames: Vec<u32>,
    event_frames: Vec<u32>,
}

fn log_texture_deltas(outputs: Query<&bevy_egui::EguiRenderOutput>, mut log: ResMut<TextureLog>) {
    if outputs.iter().any(|o| !o.textures_delta.set.is_empty()) {
        let f = log.frame;
        log.delta_frames.push(f);
    }
}

fn log_texture_events(
    mut events: MessageReader<AssetEvent<Image>>,
    managed: Res<bevy_egui::EguiManagedTextures>,
    mut log: ResMut<TextureLog>,
) {
    let ids: Vec<AssetId<Image>> = managed.0.values().map(|t| t.handle.id()).collect();
    let f = log.frame;
    if events.read().any(|e| match e {
        AssetEvent::Added { id } | AssetEvent::Modified { id } => ids.contains(id),
        _ => false,
    }) && log.event_frames.last() != Some(&f)
    {
        log.event_frames.push(f);
    }
    log.frame += 1;
}

#[test]
fn new_glyphs_reach_the_gpu_copy_of_the_font_atlas_in_the_frame_that_draws_them() {
    use bevy_egui::EguiPostUpdateSet;
    let mut app = app(1400, 860, 1.0);
    app.init_resource::<TextureLog>()
        .add_systems(
            PostUpdate,
            log_texture_deltas
                .after(EguiPostUpdateSet::ProcessOutput)
                .before(EguiPostUpdateSet::PostProcessOutput),
        )
        .add_systems(Last, log_texture_events);
    // New text, new glyphs: a failing placement's verdict, other numbers, an error message.
    let l = outer_loop(&app);
    for (i, c) in [
        WorkbenchCommand::SetFinger {
            which: 0,
            node: l[41],
        },
        WorkbenchCommand::SetMu(1.37),
        WorkbenchCommand::SetRho(-1.0),
        WorkbenchCommand::SetDepth(0.123),
    ]
    .into_iter()
    .enumerate()
    {
        app.world_mut().write_message(c);
        settle(&mut app);
        let log = app.world().resource::<TextureLog>();
        assert!(!log.delta_frames.is_empty(), "step {i}: egui drew no glyph");
    }
    let log = app.world().resource::<TextureLog>();
    assert!(log.delta_frames.len() >= 2, "{log:?}");
    // The asset change is announced (and so extracted to the render world) in the same frame.
    assert_eq!(log.event_frames, log.delta_frames, "{log:?}");
}

// ---- 3D: picking on the drawn, deformed surface of a solid ----

/// The workbench on a built-in 3D scene (`assets/scenes/NAME.json`), its sag solved.
fn solid_app(name: &str, w: u32, h: u32, scale: f32) -> App {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(format!("{name}.json"));
    let b = softgrasp::app::workbench_for(Some(path)).expect("the 3D scene opens");
    assert!(b.solid.is_some());
    let app = app_on(b, w, h, scale);
    assert!(
        bench(&app).solid.as_ref().unwrap().sag.is_some(),
        "the sag is solved"
    );
    app
}

fn picked(app: &App) -> Vec<usize> {
    bench(app).solid.as_ref().unwrap().picked.clone()
}

/// Where surface node `k` of the solid is drawn (deformed, exaggerated).
fn surface_node_on_screen(app: &mut App, k: usize) -> Vec2 {
    let b = bench(app);
    let x = b.scene.solid.as_ref().unwrap().exaggeration;
    let p = b.solid.as_ref().unwrap().drawn_points(x)[k];
    screen_of(app, Vec3::new(p.x as f32, p.y as f32, p.z as f32))
}

/// Surface nodes of the (convex) solid that face the camera squarely (the angle between the
/// outward direction from the centre and the direction to the camera below 45°), every
/// `step`-th of them.
fn facing_nodes(app: &mut App, step: usize) -> Vec<usize> {
    let world = app.world_mut();
    let eye = world
        .query_filtered::<&GlobalTransform, With<WorkbenchCamera>>()
        .single(world)
        .unwrap()
        .translation();
    let b = bench(app);
    let s = b.solid.as_ref().unwrap();
    let x = b.scene.solid.as_ref().unwrap().exaggeration;
    let pts = s.drawn_points(x);
    let c = s.mesh.centroid();
    let eye = nalgebra::Point3::new(f64::from(eye.x), f64::from(eye.y), f64::from(eye.z));
    let nodes: Vec<usize> = s
        .mesh
        .surface_nodes()
        .iter()
        .copied()
        .filter(|&k| {
            let out = (pts[k] - c).normalize();
            let to_eye = (eye - pts[k]).normalize();
            out.dot(&to_eye) > std::f64::consts::FRAC_1_SQRT_2
        })
        .collect();
    assert!(
        nodes.len() >= 8,
        "only {} nodes face the camera at {eye:?} (centre {c:?})",
        nodes.len()
    );
    nodes.into_iter().step_by(step).collect()
}

/// Clicks (alternately slow and quick) at the projected positions of `nodes`: each picks it.
fn clicks_pick_surface_nodes(app: &mut App, nodes: &[usize]) {
    for (i, &k) in nodes.iter().enumerate() {
        let at = surface_node_on_screen(app, k);
        assert!(
            view_rect(app).contains(at),
            "node {k} drawn at {at}, outside the view"
        );
        if i % 2 == 0 {
            click(app, at);
        } else {
            quick_click(app, at);
        }
        assert_eq!(
            picked(app).last(),
            Some(&k),
            "click {i} at {at} on surface node {k}"
        );
    }
}

#[test]
fn clicks_at_projected_surface_nodes_of_a_solid_pick_them_in_several_views() {
    let mut app = solid_app("sphere", 1400, 860, 1.0);
    let home = app.world().resource::<HomeView>().0;
    assert_eq!(orbit(&app), home);
    let nodes = facing_nodes(&mut app, 7);
    clicks_pick_surface_nodes(&mut app, &nodes[..nodes.len().min(6)]);

    // A click in empty space (a corner of the view) picks nothing.
    let before = picked(&app);
    let r = view_rect(&app);
    click(&mut app, r.min + Vec2::new(20.0, 20.0));
    assert_eq!(picked(&app), before);

    // A drag in empty space orbits without picking.
    let corner = r.min + Vec2::new(40.0, r.height() - 40.0);
    drag(
        &mut app,
        MouseButton::Left,
        corner,
        corner + Vec2::new(150.0, -40.0),
        6,
    );
    let o = orbit(&app);
    assert!((o.yaw - (home.yaw - 0.008 * 150.0)).abs() < 1e-4, "{o:?}");
    assert_eq!(picked(&app), before, "orbiting picks nothing");
    // A drag that starts on the solid (away from the picked points' markers, which a drag
    // moves) orbits too, and picks nothing.
    let marks: Vec<Vec2> = before
        .iter()
        .map(|&k| surface_node_on_screen(&mut app, k))
        .collect();
    let mid = screen_of(&mut app, o.target);
    let centre = (0..16)
        .map(|i| {
            let a = i as f32 * std::f32::consts::TAU / 16.0;
            mid + 45.0 * Vec2::new(a.cos(), a.sin())
        })
        .chain([mid])
        .max_by(|a, b| {
            let d = |p: &Vec2| marks.iter().map(|m| m.distance(*p)).fold(f32::INFINITY, f32::min);
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    drag(
        &mut app,
        MouseButton::Left,
        centre,
        centre + Vec2::new(-60.0, 30.0),
        5,
    );
    assert_eq!(picked(&app), before, "a drag on the solid picks nothing");
    let nodes = facing_nodes(&mut app, 5);
    clicks_pick_surface_nodes(&mut app, &nodes[..nodes.len().min(4)]);

    // Panned and zoomed.
    let c = r.min + Vec2::new(60.0, 60.0);
    drag(&mut app, MouseButton::Right, c, c + Vec2::new(70.0, 20.0), 4);
    move_to(&mut app, r.center());
    let wheel = bevy::input::mouse::MouseWheel {
        unit: bevy::input::mouse::MouseScrollUnit::Line,
        x: 0.0,
        y: 2.0,
        window: window(&mut app),
        phase: bevy::input::touch::TouchPhase::Moved,
    };
    app.world_mut().write_message(wheel);
    app.world_mut().write_message(WindowEvent::MouseWheel(wheel));
    settle(&mut app);
    assert!(orbit(&app).distance < home.distance);
    let nodes = facing_nodes(&mut app, 3);
    clicks_pick_surface_nodes(&mut app, &nodes[..nodes.len().min(4)]);

    // Reset view returns exactly to the opening view; clicks still land.
    let reset = app
        .world()
        .resource::<UiLayout>()
        .reset_view
        .expect("Reset view is drawn");
    click(&mut app, reset.center());
    assert_eq!(orbit(&app), home);
    let nodes = facing_nodes(&mut app, 11);
    clicks_pick_surface_nodes(&mut app, &nodes[..nodes.len().min(4)]);
}

#[test]
fn picking_on_the_sagging_jelly_uses_the_drawn_exaggerated_surface() {
    // The jelly sags visibly (millimetres at ×1); draw it ×8 so the drawn and the rest surface
    // differ by far more than the node spacing near the top.
    let mut app = solid_app("jelly", 1400, 860, 1.0);
    app.world_mut()
        .write_message(WorkbenchCommand::SetExaggeration(8.0));
    settle(&mut app);
    let s = bench(&app).solid.as_ref().unwrap();
    let top = s
        .mesh
        .surface_nodes()
        .iter()
        .copied()
        .max_by(|&a, &b| {
            let (u, v) = (s.displacement_magnitude()[a], s.displacement_magnitude()[b]);
            u.total_cmp(&v)
        })
        .unwrap();
    let at = surface_node_on_screen(&mut app, top);
    quick_click(&mut app, at);
    assert_eq!(picked(&app), vec![top]);
}

// ---- 3D: clipping plane, dragging a picked point, double-click focus, standard views ----

fn layout(app: &App) -> UiLayout {
    app.world().resource::<UiLayout>().clone()
}

#[test]
fn the_clipping_plane_hides_what_is_in_front_of_it_and_shows_the_inside() {
    let mut app = solid_app("sphere", 1400, 860, 1.0);
    // The surface nodes facing the opening view (from −y, above): most lie in front of the
    // default plane (normal −y, through the middle).
    let front = facing_nodes(&mut app, 1);
    let mid = {
        let s = bench(&app).solid.as_ref().unwrap();
        let (lo, hi) = s.mesh.bounding_box();
        0.5 * (lo.y + hi.y)
    };
    let size = {
        let s = bench(&app).solid.as_ref().unwrap();
        let (lo, hi) = s.mesh.bounding_box();
        (hi - lo).norm()
    };
    let hidden: Vec<usize> = {
        let s = bench(&app).solid.as_ref().unwrap();
        front
            .iter()
            .copied()
            .filter(|&k| s.mesh.vertices()[k].y < mid - 0.15 * size)
            .collect()
    };
    assert!(
        hidden.len() >= 4,
        "{} front nodes well in front of the plane",
        hidden.len()
    );

    // Switch the plane on with a real click on its checkbox.
    let clip = layout(&app).clip.expect("the clipping checkbox is drawn");
    click(&mut app, clip.center());
    let plane = bench(&app).scene.solid.as_ref().unwrap().clip;
    assert_eq!(plane, Some(softgrasp::scene::ClipPlane::default()));

    // What is drawn: only tetrahedra behind the plane, and cut faces with interior nodes.
    {
        let b = bench(&app);
        let s = b.solid.as_ref().unwrap();
        let pts = s.drawn_points(b.scene.solid.as_ref().unwrap().exaggeration);
        let faces = s.drawn_faces(plane.as_ref(), &pts);
        for (_, t) in &faces {
            let cy: f64 = s.mesh.tets()[*t].iter().map(|&v| pts[v].y).sum::<f64>() / 4.0;
            assert!(
                cy >= mid - 1e-9,
                "tet {t} (centroid y {cy}) is in front of the plane"
            );
        }
        let inside = faces
            .iter()
            .filter(|(f, _)| f.iter().any(|&v| !s.mesh.is_surface_node(v)))
            .count();
        assert!(inside > 10, "{inside} cut faces show the inside");
    }

    // Clicks where the hidden nodes were drawn no longer pick them.
    for &k in hidden.iter().step_by(3).take(5) {
        let at = surface_node_on_screen(&mut app, k);
        click(&mut app, at);
        assert!(
            !picked(&app).contains(&k),
            "hidden node {k} was picked through the plane"
        );
    }

    // Off again (real click): the same clicks pick them.
    let clip = layout(&app).clip.unwrap();
    click(&mut app, clip.center());
    assert_eq!(bench(&app).scene.solid.as_ref().unwrap().clip, None);
    let some: Vec<usize> = hidden.iter().copied().step_by(3).take(3).collect();
    clicks_pick_surface_nodes(&mut app, &some);
}

#[test]
fn dragging_a_picked_point_moves_it_along_the_surface() {
    let mut app = solid_app("sphere", 1400, 860, 1.0);
    let nodes = facing_nodes(&mut app, 1);
    let (a, b, c) = (nodes[0], nodes[nodes.len() / 2], nodes[nodes.len() - 1]);
    clicks_pick_surface_nodes(&mut app, &[a, c]);
    assert_eq!(picked(&app), vec![a, c]);
    let home = orbit(&app);
    let (pa, pb) = (
        surface_node_on_screen(&mut app, a),
        surface_node_on_screen(&mut app, b),
    );
    drag(&mut app, MouseButton::Left, pa, pb, 8);
    assert_eq!(picked(&app), vec![b, c], "the first point moved to node {b}");
    assert_eq!(orbit(&app), home, "dragging a point does not orbit");
    // A drag onto the other point leaves the two distinct.
    let pc = surface_node_on_screen(&mut app, c);
    let pb = surface_node_on_screen(&mut app, b);
    drag(&mut app, MouseButton::Left, pc, pb, 6);
    let p = picked(&app);
    assert_eq!(p.len(), 2);
    assert_ne!(p[0], p[1]);
}

#[test]
fn a_double_click_focuses_the_point_and_standard_views_show_the_solid_from_the_axes() {
    // The sphere: no flat face is seen edge-on in the axis views.
    let mut app = solid_app("sphere", 1400, 860, 1.0);
    let nodes = facing_nodes(&mut app, 1);
    let k = nodes[nodes.len() / 3];
    let at = surface_node_on_screen(&mut app, k);
    let before = orbit(&app);
    quick_click(&mut app, at);
    assert_eq!(
        orbit(&app).target,
        before.target,
        "one click does not move the view"
    );
    quick_click(&mut app, at);
    let o = orbit(&app);
    let b = bench(&app);
    let s = b.solid.as_ref().unwrap();
    let p = s.drawn_points(b.scene.solid.as_ref().unwrap().exaggeration)[k];
    let d = (o.target - Vec3::new(p.x as f32, p.y as f32, p.z as f32)).length();
    assert!(
        d < 0.05 * softgrasp::draw::solid_size(&s.mesh),
        "the view turns about the clicked point: target {:?}, node {k} at {p:?}",
        o.target
    );
    assert_eq!(
        (o.yaw, o.pitch, o.distance),
        (before.yaw, before.pitch, before.distance)
    );
    assert_eq!(picked(&app), vec![k]);

    let views = layout(&app).standard_views;
    assert_eq!(views.len(), softgrasp::app::ui::STANDARD_VIEWS.len());
    for (i, (name, yaw, pitch)) in softgrasp::app::ui::STANDARD_VIEWS.iter().enumerate() {
        let button = layout(&app).standard_views[i].center();
        click(&mut app, button);
        let o = orbit(&app);
        assert_eq!((o.yaw, o.pitch), (*yaw, *pitch), "{name} view");
        // Clicks still land on the nodes facing this view.
        let nodes = facing_nodes(&mut app, 5);
        clicks_pick_surface_nodes(&mut app, &nodes[..nodes.len().min(3)]);
    }
}

// ---- The GUI never blocks: a frame-time probe through the workbench's stages ----

/// The worst and mean main-thread CPU time per frame of each stage.
#[derive(Default)]
struct FrameProbe {
    stages: Vec<(&'static str, f64, f64, usize)>,
}

impl FrameProbe {
    /// Runs frames until the workbench is idle (at least `min` frames), timing each.
    fn run(&mut self, app: &mut App, stage: &'static str, min: usize, between: impl Fn(&mut App, usize)) {
        let (worst, mean, n) = probe_stage(app, stage, min, between);
        self.stages.push((stage, worst, mean, n));
    }
}

#[test]
fn no_frame_of_the_workbench_computes_for_more_than_50_ms_on_the_main_thread() {
    let scene = |name: &str| {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets/scenes")
            .join(format!("{name}.json"))
    };
    let send = |app: &mut App, c: WorkbenchCommand| {
        app.world_mut().write_message(c);
    };
    let mut app = app(1400, 860, 1.0);
    single_threaded(&mut app);
    let mut probe = FrameProbe::default();

    probe.run(&mut app, "open the default 2D scene", 5, |a, n| {
        if n == 0 {
            send(a, WorkbenchCommand::Open(scene("default_mid_squeeze")));
        }
    });
    probe.run(&mut app, "squeeze: play depth 0 → ρ", 90, |a, n| {
        if n == 0 {
            send(a, WorkbenchCommand::SetDepth(0.0));
            send(a, WorkbenchCommand::SetPlaying(true));
        }
    });
    let f = fingers(&app);
    let l = outer_loop(&app);
    let i = l.iter().position(|&k| k == f[1]).unwrap();
    let target = l[(i + 6) % l.len()];
    probe.run(&mut app, "drag the moving finger", 12, |a, n| {
        let from = marker_on_screen(a, f[1]);
        let to = node_on_screen(a, target);
        match n {
            0 => send_move(a, from),
            1 => send_button(a, MouseButton::Left, ButtonState::Pressed),
            2..=10 => send_move(a, from.lerp(to, (n - 1) as f32 / 9.0)),
            11 => send_button(a, MouseButton::Left, ButtonState::Released),
            _ => {}
        }
    });
    probe.run(&mut app, "graspable map in the background", 5, |a, n| {
        if n == 0 {
            send(a, WorkbenchCommand::SetShowMap(true));
        }
    });
    probe.run(&mut app, "plan the §8.4 ring lift", 5, |a, n| {
        if n == 0 {
            send(a, WorkbenchCommand::SetShowMap(false));
            send(
                a,
                WorkbenchCommand::StartPlanning(softgrasp::scene::PlanTarget::Ring),
            );
        }
    });
    probe.run(&mut app, "execute the planned path", 60, |a, n| {
        if n == 0 {
            send(a, WorkbenchCommand::SetPlanPlaying(true));
        }
    });
    probe.run(
        &mut app,
        "open the jelly, its sag in the background",
        5,
        |a, n| {
            if n == 0 {
                send(a, WorkbenchCommand::ExitPlanning);
                send(a, WorkbenchCommand::Open(scene("jelly")));
            }
        },
    );
    probe.run(&mut app, "move the × sag slider", 40, |a, n| {
        send(a, WorkbenchCommand::SetExaggeration(1.0 + 25.0 * n as f64));
    });
    probe.run(
        &mut app,
        "move the clipping plane, strain-energy colours",
        40,
        |a, n| {
            if n == 0 {
                send(
                    a,
                    WorkbenchCommand::SetColor(softgrasp::scene::ColorMode::StrainEnergy),
                );
            }
            send(
                a,
                WorkbenchCommand::SetClip(Some(softgrasp::scene::ClipPlane {
                    normal: [0.0, -1.0, 0.0],
                    position: 0.2 + 0.6 * n as f64 / 40.0,
                })),
            );
        },
    );
    probe.run(
        &mut app,
        "change E: the sag re-solved in the background",
        5,
        |a, n| {
            if n == 0 {
                let mut m = bench(a).scene.solid.as_ref().unwrap().material;
                m.young *= 2.0;
                send(a, WorkbenchCommand::SetSolidMaterial(m));
            }
        },
    );
    // A closed surface with a flat base (the support is the base plane).
    let stl =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/3d/cylinder_surface_meshio.obj");
    probe.run(&mut app, "open a surface: meshed in the background", 5, |a, n| {
        if n == 0 {
            send(a, WorkbenchCommand::Open(stl.clone()));
        }
    });
    assert!(bench(&app).error.is_none(), "{:?}", bench(&app).error);
    assert!(bench(&app).solid.is_some(), "the cylinder is on the bench");

    eprintln!("main-thread CPU time per frame (ms): worst / mean over frames");
    for (stage, worst, mean, n) in &probe.stages {
        eprintln!("  {stage:<50} {worst:7.2} / {mean:6.2} over {n}");
    }
    for (stage, worst, _, _) in &probe.stages {
        assert!(
            *worst <= 50.0,
            "{stage}: a frame computed {worst:.1} ms on the main thread"
        );
    }
}
