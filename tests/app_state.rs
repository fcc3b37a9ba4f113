//! The workbench's state logic, headless: MinimalPlugins and the state plugin only.
#![cfg(feature = "gui")]

use bevy::prelude::*;
use softgrasp::app::state::{self, Workbench, WorkbenchCommand};

fn app() -> App {
    let mut app = App::new();
    app.add_plugins(MinimalPlugins).add_plugins(state::plugin);
    app.update();
    app
}

#[test]
fn starts_on_the_default_scene() {
    let app = app();
    let b = app.world().resource::<Workbench>();
    assert_eq!(b.info.boundary_nodes, 156);
    assert!((3000..3300).contains(&b.info.nodes));
    assert!(b.error.is_none());
}

#[test]
fn opening_a_mesh_replaces_the_object_and_a_broken_file_reports_an_error() {
    let mut app = app();
    let good = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("meshes/square_tri3_751.msh");
    app.world_mut().write_message(WorkbenchCommand::Open(good));
    app.update();
    let b = app.world().resource::<Workbench>();
    assert_eq!(b.info.nodes, 751);
    assert_eq!(b.revision, 1);

    let bad = std::env::temp_dir().join(format!("softgrasp-app-{}.msh", std::process::id()));
    std::fs::write(&bad, "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n").unwrap();
    app.world_mut().write_message(WorkbenchCommand::Open(bad.clone()));
    app.update();
    let b = app.world().resource::<Workbench>();
    let err = b.error.clone().expect("an error is shown");
    assert!(err.contains("no 3-node triangles"), "{err}");
    assert_eq!(b.info.nodes, 751, "the previous object stays");
    std::fs::remove_file(bad).ok();

    app.world_mut().write_message(WorkbenchCommand::DismissError);
    app.world_mut()
        .write_message(WorkbenchCommand::SetShowEdges(false));
    app.update();
    let b = app.world().resource::<Workbench>();
    assert!(b.error.is_none() && !b.show_edges);
}
