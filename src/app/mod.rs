//! The Bevy + egui workbench. It only calls the headless core; its own state is plain data
//! ([`state`]) changed by messages, so it is tested without a window.

pub mod capture;
pub mod compare;
pub mod files;
pub mod idle;
pub mod input;
pub mod mode_panel;
pub mod modes;
pub mod picking;
pub mod pickup;
pub mod planning;
pub mod record;
pub mod restore;
pub mod screenshot;
pub mod solid_bench;
pub mod solid_meshes;
pub mod solid_view;
pub mod state;
pub mod tasks;
pub mod ui;
pub mod view;

use std::path::{Path, PathBuf};

use bevy::prelude::*;
use bevy::window::WindowResolution;

pub use state::{Workbench, WorkbenchCommand};

use crate::mesh::placement::{Unit, UpAxis};
use crate::report::raster::{self, ImageDiff};

/// The window size of the workbench, its screenshots and animations (logical pixels).
pub const WINDOW_SIZE: (u32, u32) = (1400, 860);

/// The whole workbench on top of `DefaultPlugins` (added by the caller).
pub fn plugin(app: &mut App) {
    use bevy_egui::EguiPostUpdateSet;
    app.add_plugins(bevy_egui::EguiPlugin::default())
        .add_plugins((logic_plugin, view::plugin, solid_view::plugin, input::plugin))
        .add_plugins((ui::plugin, record::plugin))
        .add_plugins((restore::view_plugin, pickup::view_plugin))
        .add_plugins(compare::view_plugin)
        // bevy_egui applies egui's texture updates (new glyphs in the font atlas) to the image
        // assets in `PostProcessOutput`, unordered with the flush of asset events: when the flush
        // ran first, the GPU copy of the atlas was updated one frame late and text drawn with
        // new glyphs showed gaps for a frame. Flush after the update.
        .configure_sets(
            PostUpdate,
            EguiPostUpdateSet::PostProcessOutput.before(bevy::asset::AssetEventSystems),
        )
        // The panels set the 3D camera's viewport; compute its projection from that viewport in
        // the same frame, so the frame drawn and the picking use the same camera.
        .configure_sets(
            PostUpdate,
            EguiPostUpdateSet::EndPass.before(bevy::camera::CameraUpdateSystems),
        );
}

/// The workbench's state and its modes' logic (state, messages, systems), without rendering
/// or windowing: what the headless tests and runs add. A mode with a plugin of its own is added
/// here and, for its drawing and panels, in [`plugin`].
pub fn logic_plugin(app: &mut App) {
    app.add_plugins((state::plugin, compare::plugin, restore::plugin, pickup::plugin));
}

/// What the workbench opens at start: a scene (`.json`), mesh, outline or surface file (none:
/// the built-in default scene) and, for a solid's mesh or surface file, the unit of its
/// coordinates and its up axis (`--unit`, `--up`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Launch {
    pub path: Option<PathBuf>,
    pub unit: Unit,
    pub up: UpAxis,
    /// How a surface file is meshed (`--mesher`).
    pub mesher: crate::mesh::SurfaceMesher,
}

impl Launch {
    /// Opens `path` (or the default scene) as it is: metres, +z up.
    pub fn file(path: Option<PathBuf>) -> Self {
        Self {
            path,
            ..Self::default()
        }
    }
}

/// The workbench on a scene (`.json`) or a mesh/outline file, or on the built-in default scene.
pub fn workbench_for(path: Option<PathBuf>) -> anyhow::Result<Workbench> {
    workbench_for_launch(&Launch::file(path))
}

/// The workbench on what `launch` names; a file that cannot be opened is an error.
pub fn workbench_for_launch(launch: &Launch) -> anyhow::Result<Workbench> {
    let mut bench = Workbench::default_scene();
    if let Some(p) = &launch.path {
        bench.open_placed(p, launch.unit, launch.up, launch.mesher);
        if let Some(e) = bench.error.take() {
            anyhow::bail!(e);
        }
    }
    Ok(bench)
}

fn base_app(launch: &Launch, title: &str) -> anyhow::Result<App> {
    let mut app = App::new();
    app.insert_resource(workbench_for_launch(launch)?);
    app.add_plugins(DefaultPlugins.set(WindowPlugin {
        primary_window: Some(Window {
            title: title.into(),
            resolution: WindowResolution::new(WINDOW_SIZE.0, WINDOW_SIZE.1),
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
pub fn run(launch: &Launch) -> anyhow::Result<()> {
    let mut app = base_app(launch, "softgrasp workbench")?;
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

/// A snapshot comparison: the reference image, the tolerance on the metric and the per-pixel
/// threshold (see [`crate::report::raster::compare`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SnapshotCheck {
    pub reference: PathBuf,
    /// Largest accepted fraction of changed pixels.
    pub tolerance: f64,
    /// A pixel is changed when a channel differs by more than this (0–255).
    pub threshold: u8,
}

/// Default tolerance of `softgrasp screenshot --compare`: the fraction of changed pixels
/// accepted (see the README's snapshot section for the measurements behind it).
pub const DEFAULT_SNAPSHOT_TOLERANCE: f64 = 2e-4;

/// Renders the workbench on a scene or mesh (or the default scene) into a PNG once its
/// background work is done and after a warm-up; refuses to write a blank image.
pub fn run_screenshot(launch: &Launch, output: PathBuf) -> anyhow::Result<PathBuf> {
    let mut app = base_app(launch, "softgrasp screenshot")?;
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

/// Compares a rendered PNG with a reference PNG by the snapshot metric.
pub fn compare_snapshot(image: &Path, check: &SnapshotCheck) -> anyhow::Result<ImageDiff> {
    let a = screenshot::load_png(image).map_err(anyhow::Error::msg)?;
    let b = screenshot::load_png(&check.reference).map_err(anyhow::Error::msg)?;
    Ok(raster::compare(&a, &b, check.threshold)?)
}

/// Renders the scene's animation headless (see [`record`]) into a GIF or a directory of PNG
/// frames: the scene's own track ([`record::Track::for_scene`]) followed by `settings.tracks`.
pub fn run_animation(launch: &Launch, mut settings: record::RecordSettings) -> anyhow::Result<PathBuf> {
    settings.validate().map_err(anyhow::Error::msg)?;
    let mut app = base_app(launch, "softgrasp animate")?;
    let mut tracks = record::Track::for_scene(app.world().resource::<Workbench>());
    tracks.append(&mut settings.tracks);
    settings.tracks = tracks;
    app.insert_resource(StartRecording(Some(settings)))
        .add_systems(Update, start_recording);
    app.world_mut().resource_mut::<record::Recorder>().exit_when_done = true;
    let outcome = SharedStatus::default();
    app.insert_resource(outcome.clone())
        .add_systems(Last, copy_status.after(record::RecorderSystems));
    app.run();
    match outcome.get() {
        Some(Ok(p)) => Ok(p),
        Some(Err(e)) => anyhow::bail!("animation failed: {e}"),
        None => anyhow::bail!("the window closed before the animation was written"),
    }
}

/// A recording to start once the scene is ready.
#[derive(Resource)]
struct StartRecording(Option<record::RecordSettings>);

/// The recorder's outcome, shared with [`run_animation`] (the winit runner takes the app
/// apart when it exits).
#[derive(Resource, Clone, Default)]
struct SharedStatus(std::sync::Arc<std::sync::Mutex<Option<Result<PathBuf, String>>>>);

impl SharedStatus {
    fn get(&self) -> Option<Result<PathBuf, String>> {
        self.0.lock().ok().and_then(|g| g.clone())
    }
}

fn copy_status(rec: Res<record::Recorder>, shared: Res<SharedStatus>) {
    if rec.is_changed()
        && let Some(s) = &rec.status
        && let Ok(mut g) = shared.0.lock()
    {
        *g = Some(s.clone());
    }
}

/// Starts the pending recording after a warm-up with the background work done.
fn start_recording(
    mut pending: ResMut<StartRecording>,
    mut recorder: ResMut<record::Recorder>,
    idle: idle::Idle,
    states: Res<modes::ModeStates>,
    orbit: Option<Res<view::OrbitCamera>>,
    mut warm: Local<u32>,
    mut exit: MessageWriter<AppExit>,
) {
    let Some(orbit) = orbit else {
        return;
    };
    if pending.0.is_none() || !idle.is_idle() {
        return;
    }
    *warm += 1;
    if *warm < screenshot::WARMUP_FRAMES {
        return;
    }
    if let Some(settings) = pending.0.take()
        && let Err(e) = recorder.start(settings, idle.bench(), &states, &orbit)
    {
        recorder.status = Some(Err(e));
        exit.write(AppExit::error());
    }
}
