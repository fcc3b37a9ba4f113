//! The egui panels: file and scene, object, material and friction, fingers, the squeeze
//! timeline and verdict, view settings with the colour legend, background tasks, and the
//! graspable-region map. Panels only send [`WorkbenchCommand`]s.

use bevy::prelude::*;
use bevy::window::FileDragAndDrop;
use bevy_egui::{EguiContexts, egui};

mod plate_panels;
mod solid_panel;
mod widgets;

use plate_panels::{area_panel, planning_panel};
use solid_panel::solid_panel;
pub use widgets::{STANDARD_VIEWS, UiLayout};
use widgets::{color_bar, logical, magnitude_floor};

use crate::app::files::{DialogBackend, FileDialogs, FilePurpose};
use crate::app::mode_panel::{ModePanel, ModePanels, PanelOut};
use crate::app::modes::{Mode, ModeJobs, ModeStates};
use crate::app::record::{RecordOutput, RecordSettings, Recorder, Track};
use crate::app::state::{Workbench, WorkbenchCommand};
use crate::app::view::{HomeView, Legend, OrbitCamera, WorkbenchCamera};
use crate::grasp::EngineKind;
use crate::scene::{ColorMode, FingerContact};

/// Settings of the Record button.
#[derive(Resource, Debug, Clone, Copy, PartialEq)]
pub struct RecordPanel {
    pub frames: u32,
    pub fps: f64,
    /// Also turn the camera once around the object.
    pub orbit: bool,
}

impl Default for RecordPanel {
    fn default() -> Self {
        Self {
            frames: 40,
            fps: 20.0,
            orbit: false,
        }
    }
}

/// The map image uploaded to egui, keyed by the map it shows.
#[derive(Default)]
struct MapTexture {
    key: Option<(usize, u64, u64, usize)>,
    handle: Option<egui::TextureHandle>,
}

/// The resources the panels change besides sending commands.
#[derive(bevy::ecs::system::SystemParam)]
struct PanelState<'w> {
    orbit: ResMut<'w, OrbitCamera>,
    home: Res<'w, HomeView>,
    dialogs: ResMut<'w, FileDialogs>,
    recorder: ResMut<'w, Recorder>,
    record: ResMut<'w, RecordPanel>,
    layout: ResMut<'w, UiLayout>,
}

/// What the modes show in the panels: the active mode, its panels, every mode's entry, the
/// modes' work and recorded states.
#[derive(bevy::ecs::system::SystemParam)]
struct ModeParams<'w> {
    mode: Res<'w, State<Mode>>,
    panels: Res<'w, ModePanels>,
    jobs: Res<'w, ModeJobs>,
    states: Res<'w, ModeStates>,
}

impl ModeParams<'_> {
    /// The active mode's panels, when it has its own.
    fn active(&self) -> Option<&dyn ModePanel> {
        self.panels.active(*self.mode.get())
    }
}

#[allow(clippy::too_many_arguments)]
fn panels(
    mut contexts: EguiContexts,
    bench: Res<Workbench>,
    legend: Res<Legend>,
    mut st: PanelState,
    modes: ModeParams,
    mut out: MessageWriter<WorkbenchCommand>,
    mut commands: Commands,
    mut camera: Single<&mut Camera, With<WorkbenchCamera>>,
    window: Single<&Window, With<bevy::window::PrimaryWindow>>,
    mut tex: Local<MapTexture>,
) -> Result {
    let ctx = contexts.ctx_mut()?.clone();
    // egui points → logical window pixels (egui's own zoom on top of the window's scale).
    let to_logical = ctx.pixels_per_point() / window.scale_factor();
    let mut layout = UiLayout::default();
    // A file chosen in a dialog (the built-in browser is drawn here, over everything).
    let start_dir = std::env::current_dir().ok();
    if let Some((purpose, path)) = st.dialogs.update(&ctx) {
        match purpose {
            FilePurpose::Open => {
                out.write(WorkbenchCommand::Open(path));
            }
            FilePurpose::SaveScene => {
                out.write(WorkbenchCommand::SaveScene(path));
            }
            FilePurpose::Measurement => {
                out.write(WorkbenchCommand::LoadMeasurement(path));
            }
            FilePurpose::Record => {
                let mut tracks = Track::for_scene(&bench);
                if st.record.orbit {
                    tracks.push(Track::Orbit { turns: 1.0 });
                }
                let settings = RecordOutput::from_path(&path).map(|output| RecordSettings {
                    tracks,
                    frames: st.record.frames,
                    fps: st.record.fps,
                    downscale: 1,
                    output,
                });
                let orbit = *st.orbit;
                if let Err(e) = settings.and_then(|s| st.recorder.start(s, &bench, &modes.states, &orbit)) {
                    st.recorder.status = Some(Err(e));
                }
            }
        }
    }
    let mut root = egui::Ui::new(
        ctx.clone(),
        "root".into(),
        egui::UiBuilder::new()
            .layer_id(egui::LayerId::background())
            .max_rect(ctx.viewport_rect()),
    );
    let scene = &bench.scene;
    // The map panel first: panels shown later get only the space that is left.
    let mut right_width = 0.0;
    if scene.view.show_map {
        right_width = egui::Panel::right("map")
            .exact_size(440.0)
            .show(&mut root, |ui| {
                ui.heading("Graspable placements");
                match &bench.map {
                    None => {
                        ui.label("computing…");
                    }
                    Some(map) => {
                        ui.label(format!(
                            "outer loop, μ = {:.2}, ρ = {:.3}: blue = ρ-squeeze grasp, red = rigid only",
                            map.mu, map.rho
                        ));
                        let m = map.len();
                        let key = (m, map.mu.to_bits(), map.rho.to_bits(), map.count());
                        if tex.key != Some(key) {
                            let mut px = vec![egui::Color32::WHITE; m * m];
                            for i in 0..m {
                                for j in 0..m {
                                    // Row 0 at the bottom, like the plot axes.
                                    let c = if map.graspable(i, j) {
                                        egui::Color32::from_rgb(40, 90, 200)
                                    } else if map.rigid_graspable(i, j) {
                                        egui::Color32::from_rgb(215, 70, 60)
                                    } else {
                                        egui::Color32::WHITE
                                    };
                                    px[(m - 1 - j) * m + i] = c;
                                }
                            }
                            let img = egui::ColorImage::new([m, m], px);
                            tex.handle =
                                Some(ctx.load_texture("grasp-map", img, egui::TextureOptions::NEAREST));
                            tex.key = Some(key);
                        }
                        if let Some(h) = &tex.handle {
                            let side = ui.available_width().min(400.0);
                            let resp = ui.add(
                                egui::Image::new((h.id(), egui::vec2(side, side)))
                                    .sense(egui::Sense::click()),
                            );
                            let rect = resp.rect;
                            // Independent segments as a rectangle on the map.
                            if let Some(s) = &bench.segments {
                                let cell = side / m as f32;
                                let x0 = rect.left() + s.a.0 as f32 * cell;
                                let y1 = rect.bottom() - s.b.0 as f32 * cell;
                                let r = egui::Rect::from_min_max(
                                    egui::pos2(x0, y1 - s.b_len as f32 * cell),
                                    egui::pos2(x0 + s.a_len as f32 * cell, y1),
                                );
                                ui.painter().rect_stroke(
                                    r,
                                    0.0,
                                    egui::Stroke::new(2.0, egui::Color32::BLACK),
                                    egui::StrokeKind::Middle,
                                );
                            }
                            let cell_at = |pos: egui::Pos2| {
                                let i = (((pos.x - rect.left()) / side) * m as f32).floor() as isize;
                                let j = (((rect.bottom() - pos.y) / side) * m as f32).floor() as isize;
                                (i >= 0 && j >= 0 && (i as usize) < m && (j as usize) < m)
                                    .then_some((i as usize, j as usize))
                            };
                            let hovered = resp.hover_pos().and_then(cell_at);
                            if hovered != bench.hover {
                                out.write(WorkbenchCommand::HoverCell(hovered));
                            }
                            if resp.clicked()
                                && let Some((i, j)) = resp.interact_pointer_pos().and_then(cell_at)
                            {
                                out.write(WorkbenchCommand::PickCell(i, j));
                            }
                            if let Some((i, j)) = hovered {
                                ui.label(format!(
                                    "finger 1 at s = {:.4} m, finger 2 at s = {:.4} m: {}",
                                    map.arc_length[i],
                                    map.arc_length[j],
                                    if map.graspable(i, j) { "grasp" } else { "no grasp" }
                                ));
                            }
                        }
                        if let Some(s) = &bench.segments {
                            ui.label(format!(
                                "independent segments: [{:.4}, {:.4}] m and [{:.4}, {:.4}] m",
                                s.a_arc[0], s.a_arc[1], s.b_arc[0], s.b_arc[1]
                            ));
                        }
                        ui.small("hover: show the placement · click: use it");
                    }
                }
            })
            .response
            .rect
            .width();
    }

    if let Some(panel) = modes.active() {
        let mut pout = PanelOut {
            workbench: &mut out,
            commands: &mut commands,
            file_dialog: None,
            dialogs_open: st.dialogs.is_open(),
        };
        right_width += panel.side(&mut root, &bench, &mut pout);
    }

    let left = egui::Panel::left("controls").default_size(300.0).show(&mut root, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("softgrasp");
            ui.horizontal(|ui| {
                let open = ui.add_enabled(!st.dialogs.is_open(), egui::Button::new("Open…"));
                layout.open = Some(logical(open.rect, to_logical));
                if open.clicked() {
                    st.dialogs.request(FilePurpose::Open, start_dir.as_deref());
                }
                let save = ui.add_enabled(!st.dialogs.is_open(), egui::Button::new("Save scene…"));
                layout.save_scene = Some(logical(save.rect, to_logical));
                if save.clicked() {
                    st.dialogs.request(FilePurpose::SaveScene, start_dir.as_deref());
                }
                let reset = ui.button("Reset view");
                layout.reset_view = Some(logical(reset.rect, to_logical));
                if reset.clicked() {
                    *st.orbit = st.home.0;
                }
            });
            match st.dialogs.backend.clone() {
                DialogBackend::Builtin(why) => {
                    ui.small(why);
                }
                DialogBackend::System(name) => {
                    ui.horizontal(|ui| {
                        ui.small(format!("file dialogs: {name}"));
                        if ui.small_button("built-in browser…").clicked() {
                            st.dialogs.open_builtin(FilePurpose::Open, start_dir.as_deref());
                        }
                    });
                }
            }
            if let Some(note) = &st.dialogs.note {
                ui.small(note.as_str());
            }
            if !bench.recent.is_empty() {
                ui.collapsing("Recent files", |ui| {
                    for p in &bench.recent {
                        if ui.link(p.display().to_string()).clicked() {
                            out.write(WorkbenchCommand::Open(p.clone()));
                        }
                    }
                });
            }
            layout.standard_views.clear();
            if bench.solid.is_some() {
                ui.horizontal(|ui| {
                    ui.small("view:");
                    for (name, yaw, pitch) in STANDARD_VIEWS {
                        let b = ui.small_button(name);
                        layout.standard_views.push(logical(b.rect, to_logical));
                        if b.clicked() {
                            st.orbit.yaw = yaw;
                            st.orbit.pitch = pitch;
                        }
                    }
                });
            }
            ui.separator();
            ui.label(egui::RichText::new(&bench.source).strong());
            if bench.solid.is_some() {
                let mut pout = PanelOut {
                    workbench: &mut out,
                    commands: &mut commands,
                    file_dialog: None,
                    dialogs_open: st.dialogs.is_open(),
                };
                if let Some(panel) = modes.active() {
                    panel.controls(ui, &bench, &mut pout);
                } else {
                    // The direction from the target to the camera: a clipping normal "facing the view".
                    let toward_eye = st.orbit.transform().rotation * Vec3::Z;
                    let clip = solid_panel(ui, &bench, &legend, toward_eye, &mut layout, to_logical, pout.workbench);
                    layout.clip = clip.map(|r| logical(r, to_logical));
                    for entry in modes.panels.entries() {
                        entry(ui, &bench, &mut pout);
                    }
                }
                ui.separator();
                record_panel(ui, &bench, &mut st, &mut layout, to_logical, start_dir.as_deref());
                tasks_and_error(ui, &bench, &modes.jobs, &mut out);
                return;
            }
            let i = &bench.info;
            ui.label(format!(
                "{} nodes, {} triangles, {} boundary nodes, {} loop(s)",
                i.nodes,
                i.triangles,
                i.boundary_nodes,
                i.loops.len()
            ));

            if bench.planning.is_some() {
                ui.separator();
                planning_panel(ui, &bench, &mut out);
            }

            ui.separator();
            ui.label(egui::RichText::new("Material and friction").strong());
            let mut m = scene.material;
            let mut changed = false;
            egui::Grid::new("material").num_columns(2).show(ui, |ui| {
                ui.label("E (Pa)");
                let speed = m.young * 0.01;
                changed |= ui.add(egui::DragValue::new(&mut m.young).speed(speed).range(1.0..=1e12)).changed();
                ui.end_row();
                ui.label("ν");
                changed |= ui.add(egui::DragValue::new(&mut m.poisson).speed(0.005).range(-0.99..=0.499)).changed();
                ui.end_row();
                ui.label("thickness (m)");
                let speed = m.thickness * 0.01;
                changed |= ui.add(egui::DragValue::new(&mut m.thickness).speed(speed).range(1e-6..=10.0)).changed();
                ui.end_row();
            });
            if changed {
                out.write(WorkbenchCommand::SetMaterial(m));
            }
            let mut mu = scene.mu;
            if ui.add(egui::Slider::new(&mut mu, 0.0..=1.5).text("μ")).changed() {
                out.write(WorkbenchCommand::SetMu(mu));
            }
            let mut rho = scene.rho;
            if ui.add(egui::Slider::new(&mut rho, 0.005..=0.3).text("ρ (full depth)")).changed() {
                out.write(WorkbenchCommand::SetRho(rho));
            }
            ui.horizontal(|ui| {
                ui.label("engine");
                for (k, name, tip) in [
                    (EngineKind::Compliance, "compliance", "sparse FEM Cholesky + boundary compliance"),
                    (EngineKind::Spectral, "spectral", "the thesis's dense K = UΛUᵀ (slow)"),
                    (EngineKind::Bem, "bem", "boundary elements (§3.3): boundary flexibility, Somigliana inside"),
                ] {
                    if ui.selectable_label(scene.engine == k, name).on_hover_text(tip).clicked() {
                        out.write(WorkbenchCommand::SetEngine(k));
                    }
                }
            });
            if scene.engine == EngineKind::Bem
                && let Some(solver) = &bench.solver
                && let Some(model) = solver.bem_model()
            {
                ui.small(format!(
                    "BEM: {} boundary nodes, {} linear elements (white dots); tractions at the contacts in red",
                    model.num_nodes(),
                    model.num_elements()
                ));
            }
            if let Some(solver) = &bench.solver {
                // Which way the drawn field Δ comes from (issue 15): stored columns or a solve.
                match solver.compliance_method() {
                    Some(method) => ui.small(format!(
                        "C: {} · field Δ: {}",
                        method.describe(),
                        solver.field_path()
                    )),
                    None => ui.small(format!("field Δ: {}", solver.field_path())),
                };
            }

            ui.separator();
            ui.label(egui::RichText::new("Fingers").strong());
            match bench.placement() {
                Some([s, mv]) => {
                    ui.label(format!("still: node {s}   moving: node {mv}"));
                    if ui.button("Swap still / moving").clicked() {
                        out.write(WorkbenchCommand::SwapFingers);
                    }
                }
                None => {
                    ui.label(format!(
                        "click the boundary to place the {} finger",
                        if bench.next_finger == 0 { "still" } else { "moving" }
                    ));
                }
            }
            ui.small("click: place · drag a finger: move it along the boundary");

            ui.separator();
            ui.label(egui::RichText::new("Squeeze").strong());
            ui.horizontal(|ui| {
                let label = if bench.playing { "⏸ Pause" } else { "▶ Play" };
                if ui.button(label).clicked() {
                    if !bench.playing && scene.depth >= 1.0 {
                        out.write(WorkbenchCommand::SetDepth(0.0));
                    }
                    out.write(WorkbenchCommand::SetPlaying(!bench.playing));
                }
                let mut t = scene.depth;
                if ui.add(egui::Slider::new(&mut t, 0.0..=1.0).text("of ρ")).changed() {
                    out.write(WorkbenchCommand::SetPlaying(false));
                    out.write(WorkbenchCommand::SetDepth(t));
                }
            });
            ui.horizontal(|ui| {
                ui.label("contact");
                for (c, name) in [(FingerContact::Point, "point"), (FingerContact::Area, "round tips (area)")] {
                    if ui.selectable_label(scene.contact == c, name).clicked() {
                        out.write(WorkbenchCommand::SetFingerContact(c));
                    }
                }
            });
            if scene.contact == FingerContact::Area {
                let mut r = scene.radius;
                if ui.add(egui::Slider::new(&mut r, 0.002..=0.05).logarithmic(true).text("tip radius (m)")).changed() {
                    out.write(WorkbenchCommand::SetRadius(r));
                }
                area_panel(ui, &bench, &mut out);
            } else {
                if let Some(t) = &bench.current {
                    let sq = &t.squeeze;
                    ui.label(format!("depth {:.3e} m, force {:.3e} N", sq.d.norm(), sq.f));
                    ui.label(format!(
                        "cone half-angle {:.1}°; segment to axis: still {:.1}°  ->  {:.1}°, moving {:.1}°  ->  {:.1}°",
                        t.half_angle.to_degrees(),
                        t.before[0].to_degrees(),
                        t.after[0].to_degrees(),
                        t.before[1].to_degrees(),
                        t.after[1].to_degrees()
                    ));
                    match t.reason() {
                        None => {
                            ui.colored_label(egui::Color32::from_rgb(60, 200, 90), "GRASP — both cones contain the contact segment");
                        }
                        Some(r) => {
                            ui.colored_label(egui::Color32::from_rgb(235, 80, 60), format!("NO GRASP — {r}"));
                        }
                    }
                } else if bench.solver.is_none() {
                    ui.label("waiting for the engine…");
                }
            }

            let mut pout = PanelOut {
                workbench: &mut out,
                commands: &mut commands,
                file_dialog: None,
                dialogs_open: st.dialogs.is_open(),
            };
            for section in modes.panels.sections(*modes.mode.get()) {
                ui.separator();
                section.controls(ui, &bench, &mut pout);
            }
            if let Some(purpose) = pout.file_dialog {
                st.dialogs.request(purpose, start_dir.as_deref());
            }

            ui.separator();
            ui.label(egui::RichText::new("View").strong());
            ui.horizontal(|ui| {
                for (c, name) in [
                    (ColorMode::Plain, "plain"),
                    (ColorMode::Displacement, "|δ|"),
                    (ColorMode::StrainEnergy, "strain energy"),
                ] {
                    if ui.selectable_label(scene.view.color == c, name).clicked() {
                        out.write(WorkbenchCommand::SetColor(c));
                    }
                }
            });
            if let Some((lo, hi)) = legend.0 {
                color_bar(ui);
                if scene.view.color == ColorMode::StrainEnergy {
                    ui.label(format!("{lo:.3e} … {hi:.3e} J/m³ (log scale)"));
                } else {
                    ui.label(format!("{} … {hi:.3e} m", magnitude_floor(lo, hi)));
                }
            }
            let mut s = scene.view.deformation_scale;
            if ui.add(egui::Slider::new(&mut s, 1.0..=50.0).logarithmic(true).text("× deformation (drawn)")).changed() {
                out.write(WorkbenchCommand::SetScale(s));
            }
            if s > 1.0 {
                ui.small(format!("deformation drawn exaggerated {s:.1}×; verdicts use the true scale"));
            }
            let mut edges = scene.view.show_edges;
            if ui.checkbox(&mut edges, "mesh edges").changed() {
                out.write(WorkbenchCommand::SetShowEdges(edges));
            }
            let mut show_map = scene.view.show_map;
            if ui.checkbox(&mut show_map, "graspable-region map").changed() {
                out.write(WorkbenchCommand::SetShowMap(show_map));
            }

            ui.separator();
            record_panel(ui, &bench, &mut st, &mut layout, to_logical, start_dir.as_deref());

            if bench.planning.is_none() {
                ui.separator();
                planning_panel(ui, &bench, &mut out);
            }

            tasks_and_error(ui, &bench, &modes.jobs, &mut out);
        });
    });

    // An error stays at the top of the view until dismissed (a file that does not open, a
    // solve that fails), over the view so that it does not move it.
    if let Some(e) = &bench.error {
        let (x0, x1) = (
            left.response.rect.right(),
            ctx.viewport_rect().right() - right_width,
        );
        let graded = bench.retry_graded.is_some();
        error_banner(&ctx, e, graded, x0, x1, &mut layout, to_logical, &mut out);
    }

    // The 3D view fills the window between the panels (egui points → physical pixels).
    let ppp = ctx.pixels_per_point();
    let l = (left.response.rect.width() * ppp).round() as u32;
    let r = (right_width * ppp).round() as u32;
    let (w, h) = (window.physical_width(), window.physical_height());
    if l + r < w && h > 0 {
        let viewport = bevy::camera::Viewport {
            physical_position: UVec2::new(l, 0),
            physical_size: UVec2::new(w - l - r, h),
            ..default()
        };
        let same = camera.viewport.as_ref().is_some_and(|v| {
            (v.physical_position, v.physical_size) == (viewport.physical_position, viewport.physical_size)
        });
        if !same {
            camera.viewport = Some(viewport);
        }
        let sf = window.scale_factor();
        layout.view = Some(Rect::new(l as f32 / sf, 0.0, (w - r) as f32 / sf, h as f32 / sf));
    }
    if *st.layout != layout {
        *st.layout = layout;
    }
    Ok(())
}

/// The error banner across the top of the 3D view (between x0 and x1, egui points), with its
/// Dismiss button (and, for a surface the uniform lattice cannot mesh, a button that opens it
/// with the graded mesher).
#[allow(clippy::too_many_arguments)]
fn error_banner(
    ctx: &egui::Context,
    message: &str,
    offer_graded: bool,
    x0: f32,
    x1: f32,
    layout: &mut UiLayout,
    to_logical: f32,
    out: &mut MessageWriter<WorkbenchCommand>,
) {
    let width = (x1 - x0 - 24.0).max(120.0);
    egui::Area::new("error-banner".into())
        .order(egui::Order::Foreground)
        .fixed_pos(egui::pos2(x0 + 12.0, 10.0))
        .show(ctx, |ui| {
            egui::Frame::new()
                .fill(egui::Color32::from_rgb(120, 28, 24))
                .stroke(egui::Stroke::new(1.0, egui::Color32::from_rgb(240, 110, 100)))
                .inner_margin(egui::Margin::same(8))
                .corner_radius(4.0)
                .show(ui, |ui| {
                    ui.set_width(width);
                    ui.horizontal_wrapped(|ui| {
                        ui.label(egui::RichText::new("⚠").color(egui::Color32::WHITE).strong());
                        ui.label(egui::RichText::new(message).color(egui::Color32::WHITE));
                    });
                    ui.horizontal(|ui| {
                        let dismiss = ui.button("Dismiss");
                        layout.dismiss_error = Some(logical(dismiss.rect, to_logical));
                        if dismiss.clicked() {
                            out.write(WorkbenchCommand::DismissError);
                        }
                        if offer_graded {
                            let b = ui.button("Mesh it graded");
                            layout.open_graded = Some(logical(b.rect, to_logical));
                            if b.clicked() {
                                out.write(WorkbenchCommand::OpenGraded);
                            }
                        }
                    });
                });
        });
}

/// The running background tasks with progress and Cancel, and the last error.
fn tasks_and_error(
    ui: &mut egui::Ui,
    bench: &Workbench,
    jobs: &ModeJobs,
    out: &mut MessageWriter<WorkbenchCommand>,
) {
    for (label, frac) in bench.tasks().into_iter().chain(jobs.tasks()) {
        ui.separator();
        ui.label(&label);
        ui.horizontal(|ui| {
            ui.add(
                egui::ProgressBar::new(frac as f32)
                    .desired_width(180.0)
                    .animate(true),
            );
            if ui.button("Cancel").clicked() {
                out.write(WorkbenchCommand::CancelTasks);
            }
        });
    }
    if bench.error.is_some() {
        ui.separator();
        ui.colored_label(
            egui::Color32::from_rgb(230, 80, 70),
            "an error is shown at the top of the view",
        );
    }
}

/// The Record button: renders the scene's animation (squeeze, area-contact states or the
/// planned path; optionally one turn of the camera) from the current view into a GIF.
fn record_panel(
    ui: &mut egui::Ui,
    bench: &Workbench,
    st: &mut PanelState,
    layout: &mut UiLayout,
    to_logical: f32,
    start_dir: Option<&std::path::Path>,
) {
    ui.label(egui::RichText::new("Record").strong());
    if st.recorder.is_active() {
        // The panel is in the frames: no frame counter here, or every frame would differ.
        if !st.recorder.exit_when_done {
            ui.horizontal(|ui| {
                ui.label("recording…");
                if ui.button("Cancel").clicked() {
                    st.recorder.cancel();
                }
            });
        }
        return;
    }
    ui.horizontal(|ui| {
        let rec = ui.add_enabled(!st.dialogs.is_open(), egui::Button::new("⏺ Record…"));
        layout.record = Some(logical(rec.rect, to_logical));
        if rec
            .on_hover_text(if bench.solid.is_some() {
                "the sag growing from nothing to the drawn exaggeration, from this view, into an animated GIF"
            } else if bench.planning.is_some() {
                "the planned path, from this view, into an animated GIF"
            } else {
                "the squeeze from depth 0 to ρ, from this view, into an animated GIF"
            })
            .clicked()
        {
            st.dialogs.request(FilePurpose::Record, start_dir);
        }
        ui.add(
            egui::DragValue::new(&mut st.record.frames)
                .range(2..=600)
                .suffix(" frames"),
        );
        ui.add(
            egui::DragValue::new(&mut st.record.fps)
                .range(1.0..=60.0)
                .speed(0.5)
                .suffix(" fps"),
        );
        ui.checkbox(&mut st.record.orbit, "orbit");
    });
    match &st.recorder.status {
        Some(Ok(p)) => {
            ui.small(format!("wrote {}", p.display()));
        }
        Some(Err(e)) => {
            ui.colored_label(egui::Color32::from_rgb(230, 80, 70), e.as_str());
        }
        None => {}
    }
}

fn drop_files(mut drops: MessageReader<FileDragAndDrop>, mut out: MessageWriter<WorkbenchCommand>) {
    for d in drops.read() {
        if let FileDragAndDrop::DroppedFile { path_buf, .. } = d {
            out.write(WorkbenchCommand::Open(path_buf.clone()));
        }
    }
}

/// The egui panels (needs bevy_egui's plugin).
pub fn plugin(app: &mut App) {
    app.init_resource::<FileDialogs>()
        .init_resource::<UiLayout>()
        .init_resource::<RecordPanel>()
        .add_systems(bevy_egui::EguiPrimaryContextPass, panels)
        .add_systems(Update, drop_files);
}
