//! What the workbench's modes share and nothing of any one mode: the active mode as a Bevy
//! [`States`] value, the background work each mode reports, the solid as the active mode draws
//! it (what clicks are cast against), and a mode's recorded states for the recorder. A mode's
//! plugin (e.g. [`super::pickup`]) writes these; the shell (state, input, panels, recorder,
//! screenshots) reads them without naming the mode. Imports no other file of the workbench.

use std::collections::BTreeMap;
use std::sync::Arc;

use bevy::prelude::*;
use nalgebra::Point3;

/// The active mode. Entering a mode is `NextState::set`; its plugin builds its resources in
/// `OnEnter` and drops them (cancelling its work) in `OnExit`, so no mode names another.
#[derive(States, Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Mode {
    /// A 2D object: the squeeze and its map, area contact, planning.
    #[default]
    Plate,
    /// A solid on the table with its sag.
    Solid,
    /// Restoring the gravity-free shape of the solid (Chapter 7).
    Restoration,
    /// Picking the solid up off the table (Chapter 6).
    Pickup,
}

impl Mode {
    /// The mode a scene opens in: its pick-up or restoration settings, else a solid's view,
    /// else the 2D workbench.
    pub fn of_scene(scene: &crate::scene::Scene) -> Self {
        if scene.solid.is_none() {
            Mode::Plate
        } else if scene.pickup.is_some() {
            Mode::Pickup
        } else if scene.restoration.is_some() {
            Mode::Restoration
        } else {
            Mode::Solid
        }
    }
}

/// The background work of the modes: each mode's plugin sets its entry every frame.
#[derive(Resource, Debug, Clone, Default, PartialEq)]
pub struct ModeJobs {
    entries: BTreeMap<&'static str, ModeWork>,
}

/// One mode's background work.
#[derive(Debug, Clone, Default, PartialEq)]
struct ModeWork {
    tasks: Vec<(String, f64)>,
    idle: bool,
}

impl ModeJobs {
    /// Sets what `mode` is doing: its running tasks (label, progress 0–1) and whether it is
    /// idle (nothing running, queued or due).
    pub fn set(&mut self, mode: &'static str, tasks: Vec<(String, f64)>, idle: bool) {
        let work = ModeWork { tasks, idle };
        if self.entries.get(mode) != Some(&work) {
            self.entries.insert(mode, work);
        }
    }

    /// Forgets `mode`'s entry (it left).
    pub fn clear(&mut self, mode: &'static str) {
        self.entries.remove(mode);
    }

    /// True when no mode has work running, queued or due.
    pub fn is_idle(&self) -> bool {
        self.entries.values().all(|w| w.idle)
    }

    /// The modes' running tasks (label, progress 0–1).
    pub fn tasks(&self) -> Vec<(String, f64)> {
        self.entries
            .values()
            .flat_map(|w| w.tasks.iter().cloned())
            .collect()
    }
}

/// The solid as the active mode draws it, when the mode draws it itself (a pick-up's shown
/// state): clicks are cast against these positions. `key` changes whenever they do.
#[derive(Resource, Debug, Clone, Default)]
pub struct DrawnSolid {
    pub drawn: Option<(u64, Arc<Vec<Point3<f64>>>)>,
}

/// A mode's recorded states that the recorder steps through (a pick-up's rest → squeeze →
/// lift): how many there are and which is shown.
#[derive(Resource, Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ModeStates {
    pub states: Option<(usize, usize)>,
}

impl ModeStates {
    /// The number of states (0 when the mode records none).
    pub fn count(&self) -> usize {
        self.states.map_or(0, |(n, _)| n)
    }

    /// The state shown.
    pub fn shown(&self) -> Option<usize> {
        self.states.map(|(_, i)| i)
    }
}

/// Asks the active mode to show its recorded state `i` (see [`ModeStates`]).
#[derive(Message, Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShowModeState(pub usize);

/// A run condition for a mode's systems: false in the frame the workbench asked for another
/// mode (or the same one on a new object). The mode on the bench then acts no more on a
/// scene that is no longer its own; messages wait for the next frame.
pub fn no_mode_change_pending(next: Res<NextState<Mode>>) -> bool {
    matches!(*next, NextState::Unchanged)
}

/// The shared resources and messages (added by the state plugin).
pub fn plugin(app: &mut App) {
    app.init_resource::<ModeJobs>()
        .init_resource::<DrawnSolid>()
        .init_resource::<ModeStates>()
        .add_message::<ShowModeState>();
    if !app.is_plugin_added::<bevy::state::app::StatesPlugin>() {
        app.add_plugins(bevy::state::app::StatesPlugin);
    }
    app.init_state::<Mode>();
}
