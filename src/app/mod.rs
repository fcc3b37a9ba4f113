//! The Bevy + egui workbench. It only calls the headless core; its own state is plain data
//! ([`state`]) changed by messages, so it is tested without a window.

pub mod planning;
pub mod screenshot;
pub mod state;
pub mod tasks;
pub mod ui;
pub mod view;

use std::path::PathBuf;

use bevy::prelude::*;
use bevy::window::WindowResolution;

pub use state::{Workbench, WorkbenchCommand};

/// The whole workbench on top of `DefaultPlugins` (added by the caller).
pub fn plugin(app: &mut App) {
    app.add_plugins(bevy_egui::EguiPlugin::default())
        .add_plugins((state::plugin, view::plugin, ui::plugin));
}

/// The workbench on a scene (`.json`) or a mesh/outline file, or on the built-in default scene.
pub fn workbench_for(path: Option<PathBuf>) -> anyhow::Result<Workbench> {
    let mut bench = Workbench::default_scene();
    if let Some(p) = path {
        bench.open(&p);
        if let Some(e) = bench.error.take() {
            anyhow::bail!(e);
        }
    }
    Ok(bench)
}

fn base_app(path: Option<PathBuf>, title: &str) -> anyhow::Result<App> {
    let mut app = App::new();
    app.insert_resource(workbench_for(path)?);
    app.add_plugins(DefaultPlugins.set(WindowPlugin {
        primary_window: Some(Window {
            title: title.into(),
            resolution: WindowResolution::new(1400, 860),
            ..default()
        }),
        ..default()
    }))
    .add_plugins(plugin);
    Ok(app)
}

/// Where the recent-files list is kept between sessions.
#[derive(Resource, Debug, Clone)]
pub struct RecentStore(pub PathBuf);

impl RecentStore {
    /// `$XDG_CONFIG_HOME/softgrasp/recent.json` or `~/.config/softgrasp/recent.json`.
    pub fn default_location() -> Option<Self> {
        let base = std::env::var_os("XDG_CONFIG_HOME")
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
        Some(Self(base.join("softgrasp").join("recent.json")))
    }

    /// The stored list (empty when missing or unreadable).
    pub fn load(&self) -> Vec<PathBuf> {
        std::fs::read_to_string(&self.0)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default()
    }
}

/// Writes the recent-files list when it changes (best effort: a read-only home is not an error).
fn save_recent(bench: Res<Workbench>, store: Res<RecentStore>, mut last: Local<Option<Vec<PathBuf>>>) {
    if last.as_ref() != Some(&bench.recent) {
        if last.is_some()
            && let Some(dir) = store.0.parent()
            && std::fs::create_dir_all(dir).is_ok()
            && let Ok(text) = serde_json::to_string_pretty(&bench.recent)
        {
            let _ = std::fs::write(&store.0, text);
        }
        *last = Some(bench.recent.clone());
    }
}

/// Opens the workbench window (on a scene or mesh file, or on the built-in default scene).
pub fn run(path: Option<PathBuf>) -> anyhow::Result<()> {
    let mut app = base_app(path, "softgrasp workbench")?;
    if let Some(store) = RecentStore::default_location() {
        let stored = store.load();
        let mut bench = app.world_mut().resource_mut::<Workbench>();
        for p in stored {
            if !bench.recent.contains(&p) && bench.recent.len() < 8 {
                bench.recent.push(p);
            }
        }
        app.insert_resource(store).add_systems(Update, save_recent);
    }
    match app.run() {
        AppExit::Success => Ok(()),
        AppExit::Error(code) => anyhow::bail!("the workbench exited with code {code}"),
    }
}

/// Renders the workbench on a scene or mesh (or the default scene) into a PNG once its
/// background work is done and after a warm-up; refuses to write a blank image.
pub fn run_screenshot(path: Option<PathBuf>, output: PathBuf) -> anyhow::Result<PathBuf> {
    let mut app = base_app(path, "softgrasp screenshot")?;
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
