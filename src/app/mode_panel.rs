//! Where a mode's panels go in the shell's layout, without the shell naming the mode: the
//! active mode puts a [`ModePanel`] (a snapshot of what its panels show) into [`ModePanels`]
//! every frame, and each mode registers the entry button drawn under the solid's panel. The
//! panels ([`super::ui`]) call them in their places; what a mode's panel sends goes out through
//! [`PanelOut`]: the workbench's commands, or the mode's own messages queued with
//! [`Commands`].

use std::sync::Arc;

use bevy::prelude::*;
use bevy_egui::egui;

use super::files::FilePurpose;
use super::modes::Mode;
use super::state::{Workbench, WorkbenchCommand};

/// What a panel sends: the workbench's commands and, through `commands`, a mode's messages.
pub struct PanelOut<'a, 'w, 'c, 's> {
    pub workbench: &'a mut MessageWriter<'w, WorkbenchCommand>,
    pub commands: &'a mut Commands<'c, 's>,
    /// A file dialog the panel asks for (the shell opens it; the chosen file comes back as
    /// the dialog's command).
    pub file_dialog: Option<FilePurpose>,
    /// Whether a file dialog is open (buttons that open one are disabled meanwhile).
    pub dialogs_open: bool,
}

impl PanelOut<'_, '_, '_, '_> {
    /// Sends one of the workbench's commands.
    pub fn send(&mut self, c: WorkbenchCommand) {
        self.workbench.write(c);
    }

    /// Sends a mode's message (read by the mode's systems next frame).
    pub fn message<M: Message>(&mut self, m: M) {
        self.commands.write_message(m);
    }
}

/// The panels of the active mode.
pub trait ModePanel: Send + Sync + 'static {
    /// The mode's controls in the left panel, drawn instead of the solid's.
    fn controls(&self, ui: &mut egui::Ui, bench: &Workbench, out: &mut PanelOut);

    /// A panel of the mode's own at the right of the view; returns its width (egui points),
    /// which the 3D view leaves free. None by default.
    fn side(&self, _root: &mut egui::Ui, _bench: &Workbench, _out: &mut PanelOut) -> f32 {
        0.0
    }
}

/// Updates a value a panel keeps in egui's memory under `id` (where its controls were drawn,
/// read back by the mode's layout record after the pass).
pub fn update_in_memory<T: Clone + Default + Send + Sync + 'static>(
    ui: &egui::Ui,
    id: egui::Id,
    f: impl FnOnce(&mut T),
) {
    ui.ctx().data_mut(|d| {
        let mut r: T = d.get_temp(id).unwrap_or_default();
        f(&mut r);
        d.insert_temp(id, r);
    });
}

/// A mode's panel header: its title and the Exit button (returned, for the caller to act on
/// and to record where it was drawn).
pub fn mode_header(ui: &mut egui::Ui, title: &str) -> egui::Response {
    ui.horizontal(|ui| {
        ui.label(egui::RichText::new(title).strong());
        ui.button("Exit")
    })
    .inner
}

/// An entry to a mode, drawn under the solid's panel when no mode is on.
pub type ModeEntry = fn(&mut egui::Ui, &Workbench, &mut PanelOut);

/// Each mode's panels (refreshed by the mode while it is active), every mode's entry (in
/// the order the plugins were added), and sections that tools add to a mode's panel (the
/// comparison with a measurement in the 2D panel), drawn by their [`ModePanel::controls`].
#[derive(Resource, Default)]
pub struct ModePanels {
    panels: Vec<(Mode, Arc<dyn ModePanel>)>,
    entries: Vec<ModeEntry>,
    sections: Vec<(Mode, &'static str, Arc<dyn ModePanel>)>,
}

impl ModePanels {
    /// Sets `mode`'s panels (called every frame while it is active).
    pub fn set(&mut self, mode: Mode, panel: Arc<dyn ModePanel>) {
        match self.panels.iter_mut().find(|(m, _)| *m == mode) {
            Some(slot) => slot.1 = panel,
            None => self.panels.push((mode, panel)),
        }
    }

    /// Forgets `mode`'s panels (it left: nothing stale is drawn if it is entered again before
    /// it publishes).
    pub fn clear(&mut self, mode: Mode) {
        self.panels.retain(|(m, _)| *m != mode);
    }

    /// The panels of `mode` (the active one), if it has its own.
    pub fn active(&self, mode: Mode) -> Option<&dyn ModePanel> {
        self.panels
            .iter()
            .find(|(m, _)| *m == mode)
            .map(|(_, p)| p.as_ref())
    }

    /// Sets the section `name` of `mode`'s panel (called every frame while it is shown).
    pub fn set_section(&mut self, mode: Mode, name: &'static str, panel: Arc<dyn ModePanel>) {
        match self
            .sections
            .iter_mut()
            .find(|(m, n, _)| *m == mode && *n == name)
        {
            Some(slot) => slot.2 = panel,
            None => self.sections.push((mode, name, panel)),
        }
    }

    /// The sections of `mode`'s panel, in the order they were first set.
    pub fn sections(&self, mode: Mode) -> impl Iterator<Item = &dyn ModePanel> {
        self.sections
            .iter()
            .filter(move |(m, _, _)| *m == mode)
            .map(|(_, _, p)| p.as_ref())
    }

    /// Adds an entry button (called once by a mode's plugin).
    pub fn add_entry(&mut self, entry: ModeEntry) {
        self.entries.push(entry);
    }

    /// The entries in order.
    pub fn entries(&self) -> &[ModeEntry] {
        &self.entries
    }
}
