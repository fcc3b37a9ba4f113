//! File dialogs for Open…, Save scene… and Record: the desktop's dialog (rfd: the
//! xdg-desktop-portal, else zenity) run on a background thread so the window keeps drawing,
//! or, where the desktop has neither (a bare X session, many lab machines, WSL), the in-app
//! browser of `egui-file-dialog`. Which one is used, and why, is shown in the UI.

use std::path::{Path, PathBuf};

use bevy::prelude::*;
use bevy_egui::egui;

use super::tasks::BackgroundTask;

/// What a file is being chosen for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilePurpose {
    /// A scene (`.json`), mesh or outline to open.
    Open,
    /// Where to save the scene.
    SaveScene,
    /// Where to write a recorded animation (`.gif`).
    Record,
    /// Measured points (CSV of x,y per line) to compare the squeeze with.
    Measurement,
}

/// Extensions the workbench opens: scenes, tet meshes, closed surfaces, planar meshes and
/// outlines (every format [`crate::io::read_any`] reads).
pub const OPEN_TYPES: [&str; 13] = [
    "json", "msh", "mesh", "node", "ele", "stl", "ply", "obj", "svg", "xy", "txt", "outline", "csv",
];

/// Extensions offered for measured points.
pub const MEASUREMENT_TYPES: [&str; 3] = ["csv", "txt", "xy"];

/// Which dialog is used.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DialogBackend {
    /// The desktop's dialog, found as named (`"xdg-desktop-portal"` or `"zenity"`).
    System(String),
    /// The in-app browser; the reason the system dialog is not used.
    Builtin(String),
}

/// Looks for a desktop file dialog rfd can use: an xdg-desktop-portal with a FileChooser
/// backend on a D-Bus session, or zenity on an X or Wayland display. The environment variable
/// `SOFTGRASP_FILE_DIALOG=builtin` (or `system`) overrides the search.
pub fn detect_backend() -> DialogBackend {
    match std::env::var("SOFTGRASP_FILE_DIALOG").ok().as_deref() {
        Some("builtin") => return DialogBackend::Builtin("SOFTGRASP_FILE_DIALOG=builtin".into()),
        Some("system") => return DialogBackend::System("forced by SOFTGRASP_FILE_DIALOG".into()),
        _ => {}
    }
    let data_dirs = std::env::var("XDG_DATA_DIRS")
        .ok()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "/usr/local/share:/usr/share".into());
    let dirs: Vec<PathBuf> = data_dirs.split(':').map(PathBuf::from).collect();
    let session_bus = std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some()
        || std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| Path::new(&d).join("bus").exists());
    let portal = session_bus
        && dirs.iter().any(|d| {
            d.join("dbus-1/services/org.freedesktop.portal.Desktop.service")
                .exists()
        })
        && dirs
            .iter()
            .any(|d| portal_has_file_chooser(&d.join("xdg-desktop-portal/portals")));
    if portal {
        return DialogBackend::System("xdg-desktop-portal".into());
    }
    let display = std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some();
    let zenity = std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join("zenity").is_file()));
    if zenity && display {
        return DialogBackend::System("zenity".into());
    }
    DialogBackend::Builtin(
        "no desktop file dialog here (no xdg-desktop-portal with a file chooser on a D-Bus \
         session, no zenity): using the built-in browser"
            .into(),
    )
}

fn portal_has_file_chooser(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries.flatten().any(|e| {
            std::fs::read_to_string(e.path())
                .is_ok_and(|t| t.contains("org.freedesktop.impl.portal.FileChooser"))
        })
    })
}

/// The file dialogs of the workbench (one open at a time).
#[derive(Resource)]
pub struct FileDialogs {
    /// The dialog used for the next request.
    pub backend: DialogBackend,
    builtin: egui_file_dialog::FileDialog,
    builtin_for: Option<FilePurpose>,
    system: Option<(FilePurpose, BackgroundTask<Option<PathBuf>>)>,
    /// A note for the UI about the last request (e.g. nothing was chosen).
    pub note: Option<String>,
}

impl Default for FileDialogs {
    fn default() -> Self {
        Self::new(detect_backend())
    }
}

impl std::fmt::Debug for FileDialogs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FileDialogs")
            .field("backend", &self.backend)
            .field("builtin_for", &self.builtin_for)
            .field("system", &self.system.as_ref().map(|s| s.0))
            .finish()
    }
}

impl FileDialogs {
    pub fn new(backend: DialogBackend) -> Self {
        Self {
            backend,
            builtin: egui_file_dialog::FileDialog::new(),
            builtin_for: None,
            system: None,
            note: None,
        }
    }

    /// True while a dialog is open.
    pub fn is_open(&self) -> bool {
        self.system.is_some() || self.builtin_for.is_some()
    }

    /// What the open built-in browser is choosing a file for.
    pub fn builtin_open_for(&self) -> Option<FilePurpose> {
        self.builtin_for
    }

    /// Opens a dialog for `purpose` (`start`: the folder to start in). Ignored while one is open.
    pub fn request(&mut self, purpose: FilePurpose, start: Option<&Path>) {
        if self.is_open() {
            return;
        }
        self.note = None;
        match &self.backend {
            DialogBackend::System(_) => {
                let start = start.map(Path::to_path_buf);
                let task = BackgroundTask::spawn("file dialog", move |_p| {
                    let mut d = rfd::FileDialog::new();
                    if let Some(dir) = start {
                        d = d.set_directory(dir);
                    }
                    match purpose {
                        FilePurpose::Open => d
                            .add_filter("scenes, meshes, surfaces, outlines", &OPEN_TYPES)
                            .pick_file(),
                        FilePurpose::SaveScene => d
                            .add_filter("scene", &["json"])
                            .set_file_name("scene.json")
                            .save_file(),
                        FilePurpose::Record => d
                            .add_filter("animated GIF", &["gif"])
                            .set_file_name("softgrasp.gif")
                            .save_file(),
                        FilePurpose::Measurement => d
                            .add_filter("measured points (x,y per line)", &MEASUREMENT_TYPES)
                            .pick_file(),
                    }
                });
                self.system = Some((purpose, task));
            }
            DialogBackend::Builtin(_) => self.open_builtin(purpose, start),
        }
    }

    /// Opens the in-app browser for `purpose`, whatever the backend.
    pub fn open_builtin(&mut self, purpose: FilePurpose, start: Option<&Path>) {
        if self.is_open() {
            return;
        }
        let mut d = egui_file_dialog::FileDialog::new()
            .id("softgrasp-file-dialog")
            .default_size([720.0, 460.0]);
        if let Some(dir) = start.filter(|d| d.is_dir()) {
            d = d.initial_directory(dir.to_path_buf());
        }
        d = match purpose {
            FilePurpose::Open => d
                .title("Open a scene, mesh, surface or outline")
                .add_file_filter_extensions("scenes, meshes, surfaces, outlines", OPEN_TYPES.to_vec())
                .default_file_filter("scenes, meshes, surfaces, outlines"),
            FilePurpose::SaveScene => d
                .title("Save the scene")
                .add_save_extension("scene (.json)", "json")
                .default_save_extension("scene (.json)")
                .default_file_name("scene.json"),
            FilePurpose::Record => d
                .title("Record the animation as")
                .add_save_extension("animated GIF", "gif")
                .default_save_extension("animated GIF")
                .default_file_name("softgrasp.gif"),
            FilePurpose::Measurement => d
                .title("Load measured points (x,y per line)")
                .add_file_filter_extensions("measured points", MEASUREMENT_TYPES.to_vec())
                .default_file_filter("measured points"),
        };
        match purpose {
            FilePurpose::Open | FilePurpose::Measurement => d.pick_file(),
            FilePurpose::SaveScene | FilePurpose::Record => d.save_file(),
        }
        self.builtin = d;
        self.builtin_for = Some(purpose);
    }

    /// Draws the in-app browser when open and returns a chosen file.
    pub fn update(&mut self, ctx: &egui::Context) -> Option<(FilePurpose, PathBuf)> {
        if let Some((purpose, task)) = self.system.as_mut()
            && let Some(result) = task.poll()
        {
            let purpose = *purpose;
            self.system = None;
            return match result {
                Ok(Some(path)) => Some((purpose, path)),
                Err(e) => {
                    self.note = Some(format!("the file dialog failed: {e}"));
                    None
                }
                Ok(None) => {
                    self.note = Some(format!(
                        "no file chosen in the {} dialog (if none appeared, use the built-in browser)",
                        match &self.backend {
                            DialogBackend::System(name) => name.as_str(),
                            DialogBackend::Builtin(_) => "built-in",
                        }
                    ));
                    None
                }
            };
        }
        let purpose = self.builtin_for?;
        self.builtin.update(ctx);
        match self.builtin.state() {
            egui_file_dialog::DialogState::Open => None,
            egui_file_dialog::DialogState::Picked(_) => {
                self.builtin_for = None;
                self.builtin.take_picked().map(|p| (purpose, p))
            }
            _ => {
                self.builtin_for = None;
                None
            }
        }
    }
}
