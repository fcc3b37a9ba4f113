//! The workbench's state logic, headless: MinimalPlugins and the state plugin only, with a
//! fixed time step, driven by the same messages the UI sends.
#![cfg(feature = "gui")]

use std::time::Duration;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use softgrasp::app::state::{self, Workbench, WorkbenchCommand};
use softgrasp::scene::Scene;

#[path = "common/headless_app.rs"]
mod headless_app;
use headless_app::{app, bench, send, settle};

#[test]
fn starts_on_a_default_scene_that_grasps() {
    let app = app();
    let b = bench(&app);
    assert_eq!(b.info.boundary_nodes, 156);
    assert!(b.error.is_none(), "{:?}", b.error);
    let t = b.current.as_ref().expect("the default placement is solved");
    assert!(t.grasp, "{:?}", t.reason());
    assert_eq!(b.displacement.len(), 2 * b.info.nodes);
}

#[test]
fn placing_fingers_and_changing_parameters_update_the_squeeze() {
    let mut app = app();
    let v = bench(&app).mesh.vertices().to_vec();
    let l = bench(&app).mesh.loops()[0].nodes.clone();
    // Clicks near two boundary nodes place the still, then the moving finger.
    let (a, b) = (l[10], l[90]);
    send(
        &mut app,
        WorkbenchCommand::PlaceAt(nalgebra::Point2::new(v[a].x * 1.01, v[a].y * 1.01)),
    );
    send(&mut app, WorkbenchCommand::PlaceAt(v[b]));
    assert_eq!(bench(&app).placement(), Some([a, b]));
    let f1 = bench(&app).current.as_ref().unwrap().squeeze.f;
    // The depth scales the force (Cor. 1).
    send(&mut app, WorkbenchCommand::SetDepth(0.3));
    let f2 = bench(&app).current.as_ref().unwrap().squeeze.f;
    assert!((f2 / f1 - 0.3 / 0.6).abs() < 1e-9, "{f1} {f2}");
    // A larger ρ squeezes harder; μ changes the cone half-angle.
    send(&mut app, WorkbenchCommand::SetRho(0.2));
    let f3 = bench(&app).current.as_ref().unwrap().squeeze.f;
    assert!((f3 / f2 - 2.0).abs() < 1e-9);
    send(&mut app, WorkbenchCommand::SetMu(0.1));
    assert!((bench(&app).current.as_ref().unwrap().half_angle - 0.1f64.atan()).abs() < 1e-12);
    // Dragging moves a finger; swapping exchanges roles.
    send(
        &mut app,
        WorkbenchCommand::SetFinger {
            which: 1,
            node: l[80],
        },
    );
    assert_eq!(bench(&app).placement(), Some([a, l[80]]));
    send(&mut app, WorkbenchCommand::SwapFingers);
    assert_eq!(bench(&app).placement(), Some([l[80], a]));
    // Bad values are refused with a message; the state stays.
    send(&mut app, WorkbenchCommand::SetMu(-1.0));
    assert!(bench(&app).error.as_ref().unwrap().contains("μ"));
    assert!((bench(&app).scene.mu - 0.1).abs() < 1e-15);
}

#[test]
fn playing_animates_the_depth_to_the_full_squeeze() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::SetDepth(0.0));
    send(&mut app, WorkbenchCommand::SetPlaying(true));
    let mut last = 0.0;
    for _ in 0..10 {
        app.update();
        let d = bench(&app).scene.depth;
        assert!(d >= last);
        last = d;
    }
    assert!(last > 0.2 && last < 1.0, "depth after 1 s of play: {last}");
    for _ in 0..40 {
        app.update();
    }
    assert_eq!(bench(&app).scene.depth, 1.0);
    assert!(!bench(&app).playing, "stops at the full depth");
}

#[test]
fn scenes_round_trip_and_broken_files_report_errors() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::SetMu(0.37));
    send(&mut app, WorkbenchCommand::SetDepth(0.45));
    let before = bench(&app).current.clone().unwrap();
    let dir = std::env::temp_dir().join(format!("softgrasp-app-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scene.json");
    send(&mut app, WorkbenchCommand::SaveScene(path.clone()));
    assert_eq!(Scene::load(&path).unwrap(), bench(&app).scene);

    let mut other = self::app();
    send(&mut other, WorkbenchCommand::Open(path.clone()));
    let after = bench(&other).current.clone().unwrap();
    assert_eq!(after.grasp, before.grasp);
    assert_eq!(after.squeeze.f, before.squeeze.f, "identical result");
    assert_eq!(after.after, before.after);
    assert_eq!(bench(&other).recent[0], path);

    let broken = dir.join("broken.msh");
    std::fs::write(&broken, "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n").unwrap();
    send(&mut other, WorkbenchCommand::Open(broken));
    let err = bench(&other).error.clone().expect("an error is shown");
    assert!(err.contains("no 3-node triangles"), "{err}");
    assert_eq!(bench(&other).info.nodes, 3111, "the previous object stays");
    send(&mut other, WorkbenchCommand::DismissError);
    assert!(bench(&other).error.is_none());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_map_is_computed_in_the_background_and_cells_set_the_placement() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::SetShowMap(true));
    let (m, seg) = {
        let b = bench(&app);
        let map = b.map.as_ref().expect("map computed");
        (map.len(), b.segments.expect("independent segments"))
    };
    assert_eq!(m, 156);
    let (i, j) = (seg.a.0, seg.b.0);
    send(&mut app, WorkbenchCommand::PickCell(i, j));
    let b = bench(&app);
    let map = b.map.as_ref().unwrap();
    assert_eq!(b.placement(), Some([map.nodes[i], map.nodes[j]]));
    assert!(
        b.full.as_ref().unwrap().grasp,
        "a cell of the independent segments grasps"
    );
    // Changing μ recomputes the map.
    send(&mut app, WorkbenchCommand::SetMu(0.8));
    assert!((bench(&app).map.as_ref().unwrap().mu - 0.8).abs() < 1e-15);
}

#[test]
fn area_contact_mode_runs_the_event_driven_squeeze_in_the_background() {
    let mut app = app();
    send(
        &mut app,
        WorkbenchCommand::SetFingerContact(softgrasp::scene::FingerContact::Area),
    );
    let (events, target) = {
        let run = bench(&app).area.as_ref().expect("the area squeeze ran");
        assert!(run.result.success, "{:?}", run.result.reason);
        assert_eq!(run.fields.len(), run.result.states.len());
        (run.result.events.clone(), run.target)
    };
    assert!(!events.is_empty(), "contacts grow");
    // Jumping to an event shows the state recorded there.
    let e = events[0];
    send(&mut app, WorkbenchCommand::SetDepth(e.depth / target));
    let b = bench(&app);
    let run = b.area.as_ref().unwrap();
    let i = run.index_at(b.scene.depth * run.target);
    assert!((run.result.states[i].depth - e.depth).abs() < 1e-12);
    assert_eq!(b.displacement, run.fields[i]);
    // A new radius re-runs it.
    send(&mut app, WorkbenchCommand::SetRadius(0.01));
    assert!((bench(&app).area.as_ref().unwrap().radius - 0.01).abs() < 1e-15);
}

#[test]
fn planning_mode_plans_the_ring_lift_and_executes_the_path() {
    use softgrasp::app::planning::PlanOutcome;
    use softgrasp::scene::PlanTarget;
    let mut app = app();
    send(&mut app, WorkbenchCommand::StartPlanning(PlanTarget::Ring));
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    let p = b.planning.as_ref().expect("planning mode");
    let Some(PlanOutcome::Ring { lift, plan }) = &p.outcome else {
        panic!("no ring plan");
    };
    assert!(plan.path.len() >= 2 && plan.path.len() <= plan.raw_path.len());
    let (lift, goal) = (lift.clone(), plan.goal.psi);
    // The trees' growth has been replayed: every node and both paths are drawn.
    let o = p.overlay(&[]);
    let nodes: usize = plan.trees.iter().map(Vec::len).sum();
    assert_eq!(o.tree_edges.len(), 2 * (nodes - 2));
    assert!(o.path[0].len() == plan.path.len() && o.outline.len() == lift.ring.len());
    // Executing to the end reaches the goal, where the supports carry nothing.
    send(&mut app, WorkbenchCommand::SetPlanT(1.0));
    let p = bench(&app).planning.as_ref().unwrap();
    assert!((p.psi().unwrap() - goal).norm() < 1e-12);
    let (ratios, supports) = p.readout().unwrap();
    assert!(supports.iter().all(|f| f.abs() < 1e-9) && ratios.iter().all(|r| *r <= 1.0 + 1e-6));
    // Play runs the path from the start and stops at the end.
    send(&mut app, WorkbenchCommand::SetPlanPlaying(true));
    assert!(bench(&app).planning.as_ref().unwrap().settings.t < 1.0);
    for _ in 0..40 {
        app.update();
    }
    let p = bench(&app).planning.as_ref().unwrap();
    assert!(!p.playing && p.settings.t == 1.0);
    // The scene remembers the mode; leaving it restores the squeeze.
    assert_eq!(bench(&app).scene.planning.unwrap().target, PlanTarget::Ring);
    send(&mut app, WorkbenchCommand::ExitPlanning);
    assert!(bench(&app).planning.is_none() && bench(&app).scene.planning.is_none());
    assert!(bench(&app).current.is_some());
}

#[test]
fn planning_a_solid_needs_fingers_and_deforms_the_plate() {
    use softgrasp::app::planning::PlanOutcome;
    use softgrasp::scene::PlanTarget;
    let scene = Scene::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/scenes/planning_solid.json"
    )))
    .unwrap();
    let mesh = scene.resolve_mesh().unwrap();
    let mut app = App::new();
    app.add_plugins(MinimalPlugins)
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_millis(100)))
        .insert_resource(Workbench::new(scene, mesh, "planning_solid.json"))
        .add_plugins(state::plugin);
    settle(&mut app);
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    let p = b.planning.as_ref().unwrap();
    let Some(PlanOutcome::Solid { plan }) = &p.outcome else {
        panic!("no solid plan");
    };
    assert!(plan.rounds.len() >= 2);
    // At t = 1 the plate shows the lifted state.
    let u = plan.lift.displacement(&plan.goal);
    assert_eq!(b.displacement, u);
    // Without fingers the solid cannot be planned: a message, no mode.
    let mut app = self::app();
    app.world_mut().resource_mut::<Workbench>().scene.fingers = None;
    send(&mut app, WorkbenchCommand::StartPlanning(PlanTarget::Solid));
    assert!(bench(&app).planning.is_none());
    assert!(
        bench(&app)
            .error
            .as_deref()
            .unwrap_or("")
            .contains("place both fingers")
    );
}

#[test]
fn the_bem_engine_can_be_chosen_and_solves_the_squeeze() {
    use softgrasp::grasp::EngineKind;
    let mut app = app();
    let f_fem = bench(&app).full.as_ref().unwrap().squeeze.f;
    send(&mut app, WorkbenchCommand::SetEngine(EngineKind::Bem));
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    let model = b.solver.as_ref().unwrap().bem_model().expect("a BEM engine");
    assert_eq!(model.num_nodes(), b.info.boundary_nodes);
    let t = b.full.as_ref().unwrap();
    assert!(
        (t.squeeze.f - f_fem).abs() < 0.3 * f_fem,
        "{} vs {f_fem}",
        t.squeeze.f
    );
    // The whole plate deforms (interior by Somigliana's identity), finite everywhere.
    assert_eq!(b.displacement.len(), 2 * b.info.nodes);
    assert!(b.displacement.iter().all(|x| x.is_finite()));
    assert!(b.displacement.iter().any(|x| *x != 0.0));
}

fn scene_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(format!("{name}.json"))
}

#[test]
fn a_3d_scene_puts_the_solid_on_the_bench_and_solves_its_sag_in_the_background() {
    let mut app = app();
    send(&mut app, WorkbenchCommand::Open(scene_path("jelly")));
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    let s = b.solid.as_ref().expect("the jelly is on the bench");
    assert_eq!(s.mesh.num_vertices(), 1085);
    let run = s.sag.as_ref().expect("solved");
    let sag = &run.sag;
    assert!(
        sag.max_displacement > 1e-4 && sag.max_displacement < 5e-3,
        "{}",
        sag.max_displacement
    );
    assert!(sag.height[1] < sag.height[0], "the jelly sags: {:?}", sag.height);
    assert!(b.solver.is_none(), "the 2D engine stays idle");
    let field = s.displacement_magnitude();
    assert!(
        s.fixed.iter().all(|&k| field[k] == 0.0),
        "fixed nodes do not move"
    );

    // Linear elasticity: doubling E halves the sag (same ν, density).
    let d1 = sag.max_displacement;
    let mut m = run.material;
    m.young *= 2.0;
    send(&mut app, WorkbenchCommand::SetSolidMaterial(m));
    let s = bench(&app).solid.as_ref().unwrap();
    let run = s.sag.as_ref().unwrap();
    assert_eq!(run.material, m);
    assert!(
        (run.sag.max_displacement - 0.5 * d1).abs() < 1e-9 * d1,
        "{} vs {d1}",
        run.sag.max_displacement
    );

    // The exaggeration only changes the drawing.
    let rev = s.shape_revision;
    send(&mut app, WorkbenchCommand::SetExaggeration(20.0));
    let b = bench(&app);
    let s = b.solid.as_ref().unwrap();
    assert_eq!(b.scene.solid.as_ref().unwrap().exaggeration, 20.0);
    assert!(s.shape_revision > rev);
    let (v, p) = (s.mesh.vertices(), s.drawn_points(20.0));
    let k = (0..v.len())
        .max_by(|&a, &c| field[a].total_cmp(&field[c]))
        .unwrap();
    assert!(((p[k] - v[k]).norm() - 20.0 * 0.5 * d1).abs() < 1e-9);
    send(&mut app, WorkbenchCommand::SetExaggeration(-1.0));
    assert!(bench(&app).error.is_some());

    // Picking keeps the last two surface nodes; interior nodes are refused.
    let surface = bench(&app).solid.as_ref().unwrap().mesh.surface_nodes().to_vec();
    for &k in &surface[..3] {
        send(&mut app, WorkbenchCommand::PickSolidNode(k));
    }
    assert_eq!(bench(&app).solid.as_ref().unwrap().picked, surface[1..3].to_vec());
    let interior = (0..1085).find(|k| !surface.contains(k)).unwrap();
    send(&mut app, WorkbenchCommand::DismissError);
    send(&mut app, WorkbenchCommand::PickSolidNode(interior));
    assert!(bench(&app).error.is_some());

    // Saving and opening the scene gives the same solid and settings; a 2D scene brings the
    // plate back.
    let dir = std::env::temp_dir().join(format!("softgrasp-app3d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("jelly.json");
    send(&mut app, WorkbenchCommand::SaveScene(p.clone()));
    let saved = Scene::load(&p).unwrap();
    assert_eq!(saved.solid, bench(&app).scene.solid);
    send(
        &mut app,
        WorkbenchCommand::Open(scene_path("default_mid_squeeze")),
    );
    assert!(bench(&app).solid.is_none());
    assert!(bench(&app).current.is_some(), "the 2D squeeze is solved again");
    send(&mut app, WorkbenchCommand::Open(p));
    let b = bench(&app);
    assert!(b.solid.is_some() && b.error.is_none(), "{:?}", b.error);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_tet_mesh_file_opens_as_a_solid() {
    let mut app = app();
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes/cube_tet4_1331.msh");
    send(&mut app, WorkbenchCommand::Open(p));
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    let s = b.solid.as_ref().expect("a solid");
    assert_eq!(s.mesh.num_vertices(), 1331);
    assert_eq!(s.fixed.len(), 121, "the 11 × 11 nodes of the base");
    assert!(s.sag.is_some());
}

#[test]
fn the_clipping_plane_is_a_scene_setting_checked_on_input() {
    use softgrasp::scene::ClipPlane;
    let mut app = app();
    send(&mut app, WorkbenchCommand::Open(scene_path("jelly_clipped")));
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    let clip = b.scene.solid.as_ref().unwrap().clip.expect("the scene's plane");
    assert_eq!(clip, ClipPlane::default());
    let before = b.solid.as_ref().unwrap().shape_revision;

    // A zero normal or a position outside [0, 1] is refused with a message; the plane stays.
    for bad in [
        ClipPlane {
            normal: [0.0; 3],
            position: 0.5,
        },
        ClipPlane {
            normal: [f64::NAN, 0.0, 1.0],
            position: 0.5,
        },
        ClipPlane {
            normal: [0.0, 0.0, 1.0],
            position: 1.5,
        },
    ] {
        send(&mut app, WorkbenchCommand::DismissError);
        send(&mut app, WorkbenchCommand::SetClip(Some(bad)));
        let b = bench(&app);
        assert!(
            b.error.as_deref().is_some_and(|e| e.contains("clipping plane")),
            "{:?}",
            b.error
        );
        assert_eq!(b.scene.solid.as_ref().unwrap().clip, Some(clip));
    }
    send(&mut app, WorkbenchCommand::DismissError);
    let up = ClipPlane {
        normal: [0.0, 0.0, 2.0],
        position: 0.25,
    };
    send(&mut app, WorkbenchCommand::SetClip(Some(up)));
    let b = bench(&app);
    assert!(b.error.is_none());
    assert!(
        b.solid.as_ref().unwrap().shape_revision > before,
        "the view is redrawn"
    );
    // Everything drawn lies below a quarter of the height (centroids of the kept tets).
    let s = b.solid.as_ref().unwrap();
    let pts = s.mesh.vertices();
    let (lo, hi) = s.mesh.bounding_box();
    let cut = lo.z + 0.25 * (hi.z - lo.z);
    let faces = s.drawn_faces(Some(&up), pts);
    assert!(!faces.is_empty());
    assert!(
        faces
            .iter()
            .all(|(_, t)| { s.mesh.tets()[*t].iter().map(|&v| pts[v].z).sum::<f64>() / 4.0 <= cut + 1e-12 })
    );
    // Position 1 hides nothing: the drawn faces are the surface; position 0 hides everything.
    let all = ClipPlane {
        normal: [0.0, 0.0, 1.0],
        position: 1.0,
    };
    assert_eq!(
        s.drawn_faces(Some(&all), pts).len(),
        s.mesh.surface_triangles().len()
    );
    let none = ClipPlane {
        normal: [0.0, 0.0, 1.0],
        position: 0.0,
    };
    assert!(s.drawn_faces(Some(&none), pts).is_empty());

    // Saved with the scene, and older scenes without it still open (the jelly scene).
    let dir = std::env::temp_dir().join(format!("softgrasp-clip-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("cut.json");
    send(&mut app, WorkbenchCommand::SaveScene(p.clone()));
    assert_eq!(Scene::load(&p).unwrap().solid.unwrap().clip, Some(up));
    send(&mut app, WorkbenchCommand::Open(scene_path("jelly")));
    assert_eq!(bench(&app).scene.solid.as_ref().unwrap().clip, None);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_surface_file_is_meshed_in_the_background_and_can_be_cancelled() {
    // A closed surface with a flat base: the default support is the base plane.
    let surface =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/3d/cylinder_surface_meshio.obj");
    let mut app = app();
    // The command is applied in this frame; the meshing runs on another thread meanwhile.
    app.world_mut()
        .write_message(WorkbenchCommand::Open(surface.clone()));
    app.update();
    let b = bench(&app);
    assert!(b.solid.is_none(), "the 2D object stays until the solid is ready");
    let tasks = b.tasks();
    assert!(
        tasks
            .iter()
            .any(|(label, _)| label.starts_with("opening the surface")
                && label.contains("isosurface stuffing")),
        "{tasks:?}"
    );
    assert!(!b.is_idle());
    settle(&mut app);
    let b = bench(&app);
    assert!(b.error.is_none(), "{:?}", b.error);
    assert!(b.solid.as_ref().is_some_and(|s| s.mesh.num_tets() > 0));
    assert!(b.recent.first() == Some(&surface));

    // Cancelled: nothing changes, no error.
    send(
        &mut app,
        WorkbenchCommand::Open(scene_path("default_mid_squeeze")),
    );
    assert!(bench(&app).solid.is_none());
    app.world_mut().write_message(WorkbenchCommand::Open(surface));
    app.world_mut().write_message(WorkbenchCommand::CancelTasks);
    settle(&mut app);
    let b = bench(&app);
    assert!(b.solid.is_none() && b.error.is_none(), "{:?}", b.error);
    assert!(b.current.is_some(), "the 2D squeeze stays on the bench");
}

#[test]
fn open_offers_every_format_the_core_reads() {
    // Every mesh, surface and outline file in tests/data that the core reads must be choosable in
    // Open… (the dialogs filter by these extensions): an STL or PLY left out of the list cannot
    // be opened by a click at all.
    use softgrasp::app::files::OPEN_TYPES;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let mut seen = std::collections::BTreeSet::new();
    let mut stack = vec![root];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let Some(ext) = p
                .extension()
                .and_then(|x| x.to_str())
                .map(str::to_ascii_lowercase)
            else {
                continue;
            };
            if ext != "json" && softgrasp::io::read_any(&p).is_ok() {
                assert!(
                    OPEN_TYPES.contains(&ext.as_str()),
                    "{} reads but Open… does not offer .{ext}",
                    p.display()
                );
                seen.insert(ext);
            }
        }
    }
    for ext in ["stl", "ply", "obj", "msh"] {
        assert!(
            seen.contains(ext),
            "no .{ext} file in tests/data was read: {seen:?}"
        );
    }
}

#[test]
fn a_cancelled_plan_says_so_and_leaves_planning_mode() {
    use softgrasp::scene::PlanTarget;
    let mut app = app();
    app.world_mut()
        .write_message(WorkbenchCommand::StartPlanning(PlanTarget::Ring));
    app.world_mut().write_message(WorkbenchCommand::CancelTasks);
    settle(&mut app);
    let b = bench(&app);
    // The planner's typed PlanError::Cancelled, not a failure.
    assert_eq!(b.error.as_deref(), Some("planning cancelled"));
    assert!(b.planning.is_none() && b.scene.planning.is_none());
}

/// `softgrasp gui --mesher graded mug.stl`: the launch's mesher reaches the opened surface (the
/// thin mug, which the uniform lattice cannot mesh at the workbench's size).
#[test]
fn a_launch_with_the_graded_mesher_opens_a_thin_walled_surface() {
    use softgrasp::app::Launch;
    use softgrasp::mesh::SurfaceMesher;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/objects/mug_thin.stl");
    let launch = Launch {
        path: Some(path),
        mesher: SurfaceMesher::Graded,
        ..Launch::default()
    };
    let opened = softgrasp::app::workbench_for_launch(&launch).unwrap();
    let mut app = App::new();
    app.add_plugins(MinimalPlugins)
        .insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(
            std::time::Duration::from_millis(100),
        ))
        .insert_resource(opened)
        .add_plugins(softgrasp::app::state::plugin);
    settle(&mut app);
    let b = bench(&app);
    assert_eq!(b.error, None);
    let solid = b.solid.as_ref().expect("the mug is on the bench");
    assert_eq!(
        b.scene.solid.as_ref().map(|s| s.mesher),
        Some(SurfaceMesher::Graded)
    );
    assert!(solid.mesh.num_vertices() > 1000 && solid.sag.is_some());
}
