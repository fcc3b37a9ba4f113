//! The workbench's state and commands without rendering or windowing (MinimalPlugins), shared
//! by the app tests that drive it with `WorkbenchCommand`s.
#![allow(dead_code)]

use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use softgrasp::app::state::{Workbench, WorkbenchCommand};

/// The workbench on its default scene, settled.
pub fn app() -> App {
    let mut app = App::new();
    app.add_plugins(MinimalPlugins)
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_millis(100)))
        .add_plugins(softgrasp::app::logic_plugin);
    settle(&mut app);
    app
}

/// Updates until the background work is done (engine preprocessing, maps, solves).
pub fn settle(app: &mut App) {
    let start = Instant::now();
    loop {
        app.update();
        if softgrasp::app::idle::is_idle(app.world()) {
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "background work did not finish"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Applies a command and settles.
pub fn send(app: &mut App, c: WorkbenchCommand) {
    send_message(app, c);
}

/// Writes any message (a mode's command, say) and settles.
pub fn send_message<M: Message>(app: &mut App, m: M) {
    app.world_mut().write_message(m);
    settle(app);
}

pub fn bench(app: &App) -> &Workbench {
    app.world().resource::<Workbench>()
}
