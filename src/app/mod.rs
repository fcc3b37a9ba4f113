//! The Bevy + egui workbench. It only calls the headless core; its own state is plain data
//! ([`state`]) changed by messages, so it is tested without a window.

pub mod screenshot;
pub mod state;
pub mod ui;
pub mod view;

use std::path::PathBuf;

use bevy::prelude::*;
use bevy::window::WindowResolution;

pub use state::{Workbench, WorkbenchCommand, default_mesh};

/// The whole workbench on top of `DefaultPlugins` (added by the caller).
pub fn plugin(app: &mut App) {
    app.add_plugins(bevy_egui::EguiPlugin::default())
        .add_plugins((state::plugin, view::plugin, ui::plugin));
}

fn base_app(mesh: Option<PathBuf>, title: &str) -> anyhow::Result<App> {
    let mut app = App::new();
    if let Some(path) = mesh {
        let m = crate::io::load_mesh(&path, None)
            .map_err(|e| anyhow::anyhow!("cannot open {}: {e}", path.display()))?;
        app.insert_resource(Workbench::new(m, path.display().to_string()));
    }
    app.add_plugins(DefaultPlugins.set(WindowPlugin {
        primary_window: Some(Window {
            title: title.into(),
            resolution: WindowResolution::new(1280, 800),
            ..default()
        }),
        ..default()
    }))
    .add_plugins(plugin);
    Ok(app)
}

/// Opens the workbench window (on `mesh`, or on the built-in default scene).
pub fn run(mesh: Option<PathBuf>) -> anyhow::Result<()> {
    let mut app = base_app(mesh, "softgrasp workbench")?;
    match app.run() {
        AppExit::Success => Ok(()),
        AppExit::Error(code) => anyhow::bail!("the workbench exited with code {code}"),
    }
}

/// Renders the workbench on `mesh` (or the default scene) into a PNG after a warm-up and
/// exits; refuses to write a blank image.
pub fn run_screenshot(mesh: Option<PathBuf>, output: PathBuf) -> anyhow::Result<PathBuf> {
    let mut app = base_app(mesh, "softgrasp screenshot")?;
    let outcome = screenshot::ScreenshotOutcome::default();
    app.insert_resource(screenshot::ScreenshotRequest::new(output))
        .insert_resource(outcome.clone())
        .add_plugins(screenshot::plugin);
    app.run();
    match outcome.get() {
        Some(Ok(p)) => Ok(p),
        Some(Err(e)) => anyhow::bail!("screenshot failed: {e}"),
        None => anyhow::bail!("the window closed before a screenshot was taken"),
    }
}
