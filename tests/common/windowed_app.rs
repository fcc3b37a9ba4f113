//! The real workbench without a GPU or winit, for the tests that drive it by window input:
//! DefaultPlugins with rendering switched off, the workbench plugin with its camera, viewport
//! and egui pass, frames at a fixed 16 ms, and a main-thread CPU-time frame probe.
#![allow(dead_code)]

use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy::render::RenderPlugin;
use bevy::render::settings::WgpuSettings;
use bevy::time::TimeUpdateStrategy;
use bevy::window::{ExitCondition, PrimaryWindow, WindowResolution};
use softgrasp::app::Workbench;

/// The workbench on `bench` in a `w × h` (logical) window at `scale` physical pixels per
/// logical pixel, run until its background work is done.
pub fn app_on(bench: Workbench, w: u32, h: u32, scale: f32) -> App {
    let mut app = App::new();
    app.insert_resource(bench);
    app.add_plugins(
        DefaultPlugins
            .set(WindowPlugin {
                primary_window: Some(Window {
                    resolution: WindowResolution::new((w as f32 * scale) as u32, (h as f32 * scale) as u32)
                        .with_scale_factor_override(scale),
                    ..default()
                }),
                exit_condition: ExitCondition::DontExit,
                ..default()
            })
            .set(RenderPlugin {
                render_creation: WgpuSettings {
                    backends: None,
                    ..default()
                }
                .into(),
                ..default()
            })
            .disable::<bevy::winit::WinitPlugin>()
            .disable::<bevy::log::LogPlugin>(),
    )
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_millis(16)))
    .add_plugins(softgrasp::app::plugin);
    app.finish();
    app.cleanup();
    frames(&mut app, 5);
    settle(&mut app);
    app
}

pub fn frames(app: &mut App, n: usize) {
    for _ in 0..n {
        app.update();
    }
}

/// Updates until the background work is done and the last commands are applied.
pub fn settle(app: &mut App) {
    let start = Instant::now();
    loop {
        frames(app, 3);
        if softgrasp::app::idle::is_idle(app.world()) {
            frames(app, 2);
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "background work did not finish"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

pub fn window(app: &mut App) -> Entity {
    app.world_mut()
        .query_filtered::<Entity, With<PrimaryWindow>>()
        .single(app.world())
        .unwrap()
}

/// CPU time of the calling thread (ms): what a frame computes on the main thread.
pub fn thread_cpu_ms() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    ts.tv_sec as f64 * 1e3 + ts.tv_nsec as f64 * 1e-6
}

/// Puts every main schedule on the main thread, so that its CPU time is the whole frame's
/// compute.
pub fn single_threaded(app: &mut App) {
    use bevy::ecs::schedule::{ScheduleLabel, SingleThreadedExecutor};
    for label in [
        First.intern(),
        PreUpdate.intern(),
        Update.intern(),
        PostUpdate.intern(),
        Last.intern(),
    ] {
        app.edit_schedule(label, |s| {
            s.set_executor(SingleThreadedExecutor::new());
        });
    }
}

/// Runs frames until idle (at least `min`), calling `between` before each: the worst and mean
/// main-thread CPU ms and the number of frames.
pub fn probe(app: &mut App, min: usize, between: impl Fn(&mut App, usize)) -> (f64, f64, usize) {
    probe_stage(app, "frames", min, between)
}

/// As [`probe`], naming the `stage` in the failure message (no idle within 180 s). Between
/// frames that leave background work running it sleeps 4 ms, giving the background threads
/// the cores as a display's frame pacing does.
pub fn probe_stage(
    app: &mut App,
    stage: &str,
    min: usize,
    between: impl Fn(&mut App, usize),
) -> (f64, f64, usize) {
    let start = Instant::now();
    let (mut worst, mut total, mut n) = (0.0_f64, 0.0, 0);
    let idle = |app: &App| softgrasp::app::idle::is_idle(app.world());
    while n < min || !idle(app) {
        between(app, n);
        let t = thread_cpu_ms();
        app.update();
        let dt = thread_cpu_ms() - t;
        worst = worst.max(dt);
        total += dt;
        n += 1;
        assert!(
            start.elapsed() < Duration::from_secs(180),
            "{stage}: did not finish"
        );
        if !idle(app) {
            std::thread::sleep(Duration::from_millis(4));
        }
    }
    (worst, total / n as f64, n)
}
