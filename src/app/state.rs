//! Workbench state as plain data, and the messages that change it. Nothing here draws, so it
//! is tested headless with `MinimalPlugins`.

use std::path::PathBuf;

use bevy::prelude::*;

use crate::cli::MeshInfo;
use crate::mesh::TriMesh2d;

/// The object on the bench and what the UI shows about it.
#[derive(Resource, Debug, Clone)]
pub struct Workbench {
    /// The object's mesh.
    pub mesh: TriMesh2d,
    /// Where it came from (a file path or the built-in scene's name).
    pub source: String,
    /// Statistics shown in the side panel.
    pub info: MeshInfo,
    /// The last error (a file that failed to load, …), shown in the UI until dismissed.
    pub error: Option<String>,
    /// Whether mesh edges are drawn.
    pub show_edges: bool,
    /// Bumped whenever the mesh changes so the view rebuilds its geometry.
    pub revision: u64,
}

impl Workbench {
    /// A workbench holding `mesh`.
    pub fn new(mesh: TriMesh2d, source: impl Into<String>) -> Self {
        Self {
            info: MeshInfo::of(&mesh),
            mesh,
            source: source.into(),
            error: None,
            show_edges: true,
            revision: 0,
        }
    }

    /// Replaces the object.
    pub fn set_mesh(&mut self, mesh: TriMesh2d, source: impl Into<String>) {
        self.info = MeshInfo::of(&mesh);
        self.mesh = mesh;
        self.source = source.into();
        self.error = None;
        self.revision += 1;
    }
}

/// The built-in default object: the lobed solid of about 3,100 vertices, 156 on the boundary
/// (the scale of the thesis's Fig. 3.3).
pub fn default_mesh() -> TriMesh2d {
    crate::mesh::reference::lobed_solid()
}

/// Requests the workbench acts on.
#[derive(Message, Debug, Clone, PartialEq)]
pub enum WorkbenchCommand {
    /// Load a mesh or outline file.
    Open(PathBuf),
    /// Toggle drawing of mesh edges.
    SetShowEdges(bool),
    /// Dismiss the error message.
    DismissError,
}

/// Applies [`WorkbenchCommand`]s to the [`Workbench`].
pub fn apply_commands(mut commands: MessageReader<WorkbenchCommand>, mut bench: ResMut<Workbench>) {
    for c in commands.read() {
        match c {
            WorkbenchCommand::Open(path) => match crate::io::load_mesh(path, None) {
                Ok(mesh) => bench.set_mesh(mesh, path.display().to_string()),
                Err(e) => bench.error = Some(format!("cannot open {}: {e}", path.display())),
            },
            WorkbenchCommand::SetShowEdges(on) => bench.show_edges = *on,
            WorkbenchCommand::DismissError => bench.error = None,
        }
    }
}

/// State and command handling, without any rendering or windowing.
pub fn plugin(app: &mut App) {
    app.add_message::<WorkbenchCommand>()
        .add_systems(Update, apply_commands);
    if !app.world().contains_resource::<Workbench>() {
        app.insert_resource(Workbench::new(default_mesh(), "built-in: lobed solid"));
    }
}
