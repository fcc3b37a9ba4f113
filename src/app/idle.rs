//! Whether the whole workbench is idle: the workbench's own background work, every mode's
//! ([`ModeJobs`]) and no mode change pending. Screenshots, recordings and the tests wait for it.

use bevy::ecs::system::SystemParam;
use bevy::prelude::*;

use super::modes::{Mode, ModeJobs};
use super::state::Workbench;

/// The workbench and its modes, for systems that wait until nothing is running.
#[derive(SystemParam)]
pub struct Idle<'w> {
    bench: Res<'w, Workbench>,
    jobs: Res<'w, ModeJobs>,
    next: Res<'w, NextState<Mode>>,
}

impl Idle<'_> {
    /// The workbench.
    pub fn bench(&self) -> &Workbench {
        &self.bench
    }

    /// True when no background work is running, queued or due anywhere and no mode is about
    /// to be entered.
    pub fn is_idle(&self) -> bool {
        idle(&self.bench, &self.jobs, &self.next)
    }

    /// The running tasks of the workbench and its modes (label, progress 0–1).
    pub fn tasks(&self) -> Vec<(String, f64)> {
        let mut t = self.bench.tasks();
        t.extend(self.jobs.tasks());
        t
    }
}

/// [`Idle::is_idle`] from its parts (for a system that holds the workbench mutably).
pub fn idle(bench: &Workbench, jobs: &ModeJobs, next: &NextState<Mode>) -> bool {
    bench.mode_request.is_none() && matches!(next, NextState::Unchanged) && bench.is_idle() && jobs.is_idle()
}

/// [`Idle::is_idle`] for a world (the tests' and the headless runs' loops).
pub fn is_idle(world: &World) -> bool {
    match (
        world.get_resource::<Workbench>(),
        world.get_resource::<ModeJobs>(),
        world.get_resource::<NextState<Mode>>(),
    ) {
        (Some(b), Some(j), Some(n)) => idle(b, j, n),
        (Some(b), _, _) => b.is_idle(),
        _ => true,
    }
}

/// The running tasks of the workbench and its modes, for a world.
pub fn tasks(world: &World) -> Vec<(String, f64)> {
    let mut t = world
        .get_resource::<Workbench>()
        .map(Workbench::tasks)
        .unwrap_or_default();
    if let Some(j) = world.get_resource::<ModeJobs>() {
        t.extend(j.tasks());
    }
    t
}
