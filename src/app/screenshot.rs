//! Headless screenshots: after a warm-up, capture the primary window, reject blank images,
//! save the first good one and exit.

use std::path::PathBuf;

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};

pub use super::capture::{captured_rgb, load_png, rgb_spread};

/// Frames rendered, with the background work done, before the first capture.
pub const WARMUP_FRAMES: u32 = 30;

/// A pending screenshot request.
#[derive(Resource, Debug, Clone)]
pub struct ScreenshotRequest {
    pub path: PathBuf,
    /// Frames to render before the first capture.
    pub warmup_frames: u32,
    /// Captures to try before giving up on blank images.
    pub max_attempts: u32,
    frame: u32,
    attempts: u32,
    in_flight: bool,
}

impl ScreenshotRequest {
    pub fn new(path: PathBuf) -> Self {
        Self {
            path,
            warmup_frames: WARMUP_FRAMES,
            max_attempts: 20,
            frame: 0,
            attempts: 0,
            in_flight: false,
        }
    }
}

/// Outcome reported back to the caller of [`super::run_screenshot`] (shared, because the
/// winit runner takes the app apart when it exits).
#[derive(Resource, Debug, Clone, Default)]
pub struct ScreenshotOutcome(pub std::sync::Arc<std::sync::Mutex<Option<Result<PathBuf, String>>>>);

impl ScreenshotOutcome {
    fn set(&self, r: Result<PathBuf, String>) {
        if let Ok(mut g) = self.0.lock() {
            *g = Some(r);
        }
    }

    /// The outcome, if the capture finished.
    pub fn get(&self) -> Option<Result<PathBuf, String>> {
        self.0.lock().ok().and_then(|g| g.clone())
    }
}

fn tick(mut commands: Commands, mut req: ResMut<ScreenshotRequest>, idle: super::idle::Idle) {
    // Frames count only once the background work (engine, map, the modes') is done.
    if !idle.is_idle() {
        return;
    }
    req.frame += 1;
    if req.in_flight || req.frame < req.warmup_frames {
        return;
    }
    req.in_flight = true;
    req.attempts += 1;
    commands.spawn(Screenshot::primary_window()).observe(on_captured);
}

fn on_captured(
    captured: On<ScreenshotCaptured>,
    mut req: ResMut<ScreenshotRequest>,
    outcome: Res<ScreenshotOutcome>,
    mut exit: MessageWriter<AppExit>,
) {
    req.in_flight = false;
    let rgb = match captured.image.clone().try_into_dynamic() {
        Ok(img) => img.to_rgb8(),
        Err(e) => {
            outcome.set(Err(format!("cannot convert the captured image: {e}")));
            exit.write(AppExit::error());
            return;
        }
    };
    if rgb_spread(rgb.as_raw()) < 2.0 {
        // Blank (early frames can be): try again a few frames later.
        req.frame = req.warmup_frames.saturating_sub(5);
        if req.attempts >= req.max_attempts {
            outcome.set(Err(format!("every one of {} captures was blank", req.attempts)));
            exit.write(AppExit::error());
        }
        return;
    }
    match rgb.save(&req.path) {
        Ok(()) => outcome.set(Ok(req.path.clone())),
        Err(e) => outcome.set(Err(format!("cannot write {}: {e}", req.path.display()))),
    }
    exit.write(AppExit::Success);
}

pub fn plugin(app: &mut App) {
    app.add_systems(Last, tick);
}
