//! The egui panels: file and scene, object, material and friction, fingers, the squeeze
//! timeline and verdict, view settings with the colour legend, background tasks, and the
//! graspable-region map. Panels only send [`WorkbenchCommand`]s.

use bevy::prelude::*;
use bevy::window::FileDragAndDrop;
use bevy_egui::{EguiContexts, egui};

use super::files::{DialogBackend, FileDialogs, FilePurpose};
use super::mode_panel::{ModePanel, ModePanels, PanelOut};
use super::modes::{Mode, ModeJobs, ModeStates};
use super::record::{RecordOutput, RecordSettings, Recorder, Track};
use super::state::{Workbench, WorkbenchCommand};
use super::view::{HomeView, Legend, OrbitCamera, WorkbenchCamera};
use crate::draw::ramp;
use crate::grasp::EngineKind;
use crate::scene::{ClipPlane, ColorMode, FingerContact};

/// Where some controls were drawn last frame, in logical window pixels (for scripted input
/// and the pointer tests), and the 3D view's rectangle.
#[derive(Resource, Debug, Clone, Default, PartialEq)]
pub struct UiLayout {
    pub open: Option<Rect>,
    pub save_scene: Option<Rect>,
    pub reset_view: Option<Rect>,
    pub record: Option<Rect>,
    /// The 3D view between the panels.
    pub view: Option<Rect>,
    /// A solid's clipping-plane checkbox.
    pub clip: Option<Rect>,
    /// A solid's standard views, in the order of [`STANDARD_VIEWS`].
    pub standard_views: Vec<Rect>,
    /// The error banner's Dismiss button.
    pub dismiss_error: Option<Rect>,
    /// The banner's "Mesh it graded" button.
    pub open_graded: Option<Rect>,
    /// A solid file's rows of unit and up-axis buttons, and the button that takes the
    /// suggested unit.
    pub solid_unit: Option<Rect>,
    pub solid_up: Option<Rect>,
    pub suggested_unit: Option<Rect>,
}

/// The standard views of a solid (z up): name, yaw and pitch of the [`OrbitCamera`].
pub const STANDARD_VIEWS: [(&str, f32, f32); 4] = [
    ("top", 0.0, 0.0),
    ("front", 0.0, std::f32::consts::FRAC_PI_2),
    ("side", std::f32::consts::FRAC_PI_2, std::f32::consts::FRAC_PI_2),
    // Looking down the diagonal of a cube: pitch atan √2.
    ("iso", std::f32::consts::FRAC_PI_4, 0.955_316_6),
];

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

fn color32(c: [f32; 4]) -> egui::Color32 {
    egui::Color32::from_rgb((c[0] * 255.0) as u8, (c[1] * 255.0) as u8, (c[2] * 255.0) as u8)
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

/// An egui rectangle (points) in logical window pixels.
fn logical(r: egui::Rect, points_to_logical: f32) -> Rect {
    Rect::new(
        r.min.x * points_to_logical,
        r.min.y * points_to_logical,
        r.max.x * points_to_logical,
        r.max.y * points_to_logical,
    )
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

/// `v` with `decimals` places, without the sign of a value that rounds to zero ("0.0000", not
/// "-0.0000" for a round-off −1e-17).
fn fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// The lower end of a range of magnitudes (|δ| over the nodes): "0" where it is round-off
/// against the upper end (a fixed or pinned node shows 1e-18 m otherwise), else 3 digits.
fn magnitude_floor(lo: f64, hi: f64) -> String {
    if lo.abs() <= 1e-12 * hi.abs() {
        "0".to_string()
    } else {
        format!("{lo:.3e}")
    }
}

/// The colour ramp of the fields as a bar (low values left).
fn color_bar(ui: &mut egui::Ui) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(220.0, 12.0), egui::Sense::hover());
    let steps = 40;
    for k in 0..steps {
        let x0 = rect.left() + rect.width() * k as f32 / steps as f32;
        let x1 = rect.left() + rect.width() * (k + 1) as f32 / steps as f32;
        ui.painter().rect_filled(
            egui::Rect::from_min_max(egui::pos2(x0, rect.top()), egui::pos2(x1, rect.bottom())),
            0.0,
            color32(ramp(k as f64 / (steps - 1) as f64)),
        );
    }
}

/// A solid file's unit and up axis (each change opens the file anew), a note with a button
/// when its size suggests another unit, and how it was set on the table.
fn placement_controls(
    ui: &mut egui::Ui,
    solid: &super::solid_bench::SolidBench,
    settings: &crate::scene::SolidScene,
    layout: &mut UiLayout,
    to_logical: f32,
    out: &mut MessageWriter<WorkbenchCommand>,
) {
    use crate::mesh::placement::{Unit, UpAxis};
    // One click each (no pop-up menus): the file's unit, then its up axis.
    let (mut unit, mut up, mut mesher) = (settings.unit, settings.up, settings.mesher);
    let row = ui.horizontal(|ui| {
        ui.label("file in");
        for x in Unit::ALL {
            ui.selectable_value(&mut unit, x, x.name());
        }
    });
    layout.solid_unit = Some(logical(row.response.rect, to_logical));
    let row = ui.horizontal(|ui| {
        ui.label("up axis");
        for x in UpAxis::ALL {
            ui.selectable_value(&mut up, x, x.name());
        }
    });
    layout.solid_up = Some(logical(row.response.rect, to_logical));
    if solid.meshed_at.is_some() {
        ui.horizontal(|ui| {
            ui.label("mesher").on_hover_text(
                "graded: fine at thin walls and sharp edges, up to the size inside; uniform: one lattice",
            );
            for x in crate::mesh::SurfaceMesher::ALL {
                ui.selectable_value(&mut mesher, x, x.name());
            }
        });
    }
    let (lo, hi) = solid.mesh.bounding_box();
    let extent = (hi - lo).norm();
    if let Some(better) = settings.unit.suggestion(extent) {
        let other = extent / settings.unit.metres() * better.metres();
        ui.colored_label(
            egui::Color32::from_rgb(240, 190, 80),
            format!(
                "read in {}, the object is {extent:.3e} m across: if its file is in {better} it is {other:.3} m across",
                settings.unit
            ),
        );
        let b = ui.button(format!("Read it in {better}"));
        layout.suggested_unit = Some(logical(b.rect, to_logical));
        if b.clicked() {
            unit = better;
        }
    }
    if (unit, up, mesher) != (settings.unit, settings.up, settings.mesher) {
        out.write(WorkbenchCommand::SetSolidPlacement { unit, up, mesher });
    }
    let support = solid
        .resting_support
        .map(|n| format!(", resting on {n} support nodes"))
        .unwrap_or_default();
    if solid.placement.moved {
        let t = solid.placement.translation();
        ui.small(format!(
            "set down on its resting facet (turned and moved by ({:.4}, {:.4}, {:.4}) m){support}",
            t[0], t[1], t[2]
        ));
    } else if settings.up != UpAxis::Z {
        ui.small(format!(
            "turned so that the file's {} points up, then on the table as it lies{support}",
            settings.up
        ));
    } else {
        ui.small(format!("on the table as in the file{support}"));
    }
    if let Some(h) = solid.meshed_at {
        let edges = solid
            .edge_range
            .map(|(a, b)| format!(", edges {a:.2e}–{b:.2e} m"))
            .unwrap_or_default();
        ui.small(format!(
            "surface meshed at {h:.4} m ({}): {} vertices{edges}",
            settings.mesher,
            solid.mesh.num_vertices()
        ));
    }
    if let Some(d) = &solid.defects {
        ui.colored_label(
            egui::Color32::from_rgb(240, 190, 80),
            format!("not one closed surface ({d}): repaired and meshed by its winding number"),
        );
    }
}

/// The 3D object: mesh statistics, material, the sag under gravity with its numbers, the
/// exaggeration, the colour field with its bar, the clipping plane and the picked points.
/// Returns where the clipping checkbox was drawn.
fn solid_panel(
    ui: &mut egui::Ui,
    bench: &Workbench,
    legend: &Legend,
    toward_eye: Vec3,
    layout: &mut UiLayout,
    to_logical: f32,
    out: &mut MessageWriter<WorkbenchCommand>,
) -> Option<egui::Rect> {
    let (Some(solid), Some(settings)) = (&bench.solid, &bench.scene.solid) else {
        return None;
    };
    let i = &solid.info;
    ui.label(format!(
        "{} nodes, {} tetrahedra, {} surface triangles; {} nodes fixed",
        i.nodes,
        i.tetrahedra,
        i.surface_triangles,
        solid.fixed.len()
    ));
    ui.label(format!(
        "{:.3} × {:.3} × {:.3} m, volume {:.4e} m³",
        i.bbox[1][0] - i.bbox[0][0],
        i.bbox[1][1] - i.bbox[0][1],
        i.bbox[1][2] - i.bbox[0][2],
        i.volume
    ));
    if let crate::scene::ObjectSource::File(_) = &settings.object {
        placement_controls(ui, solid, settings, layout, to_logical, out);
    }

    ui.separator();
    ui.label(egui::RichText::new("Material").strong());
    let mut m = settings.material;
    let mut changed = false;
    egui::Grid::new("solid-material").num_columns(2).show(ui, |ui| {
        ui.label("E (Pa)");
        let speed = m.young * 0.01;
        changed |= ui
            .add(egui::DragValue::new(&mut m.young).speed(speed).range(1.0..=1e12))
            .changed();
        ui.end_row();
        ui.label("ν");
        changed |= ui
            .add(
                egui::DragValue::new(&mut m.poisson)
                    .speed(0.005)
                    .range(-0.99..=0.499),
            )
            .changed();
        ui.end_row();
        ui.label("density (kg/m³)");
        let speed = (m.density * 0.01).max(0.1);
        changed |= ui
            .add(egui::DragValue::new(&mut m.density).speed(speed).range(0.0..=1e5))
            .changed();
        ui.end_row();
    });
    if changed {
        out.write(WorkbenchCommand::SetSolidMaterial(m));
    }

    ui.separator();
    ui.label(egui::RichText::new("Gravity").strong());
    match &solid.sag {
        Some(run) => {
            let s = &run.sag;
            ui.label(format!("max |δ| = {:.4e} m", s.max_displacement));
            ui.label(format!(
                "height {:.5} m -> {:.5} m ({:+.3e} m)",
                s.height[0],
                s.height[1],
                s.height[1] - s.height[0]
            ));
            ui.label(format!(
                "volume {:.5e} m³ -> {:.5e} m³ ({:+.3} %)",
                s.volume[0],
                s.volume[1],
                100.0 * (s.volume[1] / s.volume[0] - 1.0)
            ));
            // The solve time varies from run to run: a tooltip, so screenshots stay comparable.
            ui.label(format!(
                "weight {:.4} N on {} fixed nodes",
                s.weight,
                s.fixed.len()
            ))
            .on_hover_text(format!(
                "assembled, factorized and solved in {:.0} ms",
                1e3 * run.seconds
            ));
            if run.material != settings.material {
                ui.small("re-solving for the new material…");
            }
        }
        None => {
            ui.label("solving…");
        }
    }
    let mut x = settings.exaggeration;
    if ui
        .add(
            egui::Slider::new(&mut x, 1.0..=10_000.0)
                .logarithmic(true)
                .text("× sag (drawn)"),
        )
        .changed()
    {
        out.write(WorkbenchCommand::SetExaggeration(x));
    }
    ui.small("the sag is drawn exaggerated; the numbers are at true scale");

    ui.separator();
    ui.label(egui::RichText::new("View").strong());
    ui.horizontal(|ui| {
        for (c, name) in [
            (ColorMode::Displacement, "|δ|"),
            (ColorMode::StrainEnergy, "strain energy"),
            (ColorMode::Plain, "plain"),
        ] {
            if ui.selectable_label(bench.scene.view.color == c, name).clicked() {
                out.write(WorkbenchCommand::SetColor(c));
            }
        }
    });
    if let Some((lo, hi)) = legend.0 {
        color_bar(ui);
        if bench.scene.view.color == ColorMode::StrainEnergy {
            ui.label(format!("strain energy: {lo:.3e} … {hi:.3e} J/m³ (log scale)"));
        } else {
            ui.label(format!("|δ|: {} … {hi:.3e} m", magnitude_floor(lo, hi)));
        }
    }
    let mut on = settings.clip.is_some();
    let clip_box = ui.checkbox(&mut on, "clipping plane");
    if clip_box.changed() {
        out.write(WorkbenchCommand::SetClip(on.then(ClipPlane::default)));
    }
    if let Some(mut c) = settings.clip {
        let mut changed = false;
        ui.horizontal_wrapped(|ui| {
            ui.small("normal");
            for (name, n) in [
                ("x", [1.0, 0.0, 0.0]),
                ("y", [0.0, 1.0, 0.0]),
                ("z", [0.0, 0.0, 1.0]),
                ("−x", [-1.0, 0.0, 0.0]),
                ("−y", [0.0, -1.0, 0.0]),
                ("−z", [0.0, 0.0, -1.0]),
            ] {
                if ui.selectable_label(c.normal == n, name).clicked() {
                    c.normal = n;
                    changed = true;
                }
            }
            if ui
                .small_button("facing the view")
                .on_hover_text("normal towards the camera: hides the near part")
                .clicked()
            {
                c.normal = [
                    f64::from(toward_eye.x),
                    f64::from(toward_eye.y),
                    f64::from(toward_eye.z),
                ];
                changed = true;
            }
        });
        let n = c.unit_normal().map_or([0.0; 3], |n| [n.x, n.y, n.z]);
        ui.small(format!("normal ({:.2}, {:.2}, {:.2})", n[0], n[1], n[2]));
        changed |= ui
            .add(egui::Slider::new(&mut c.position, 0.0..=1.0).text("position"))
            .changed();
        if changed {
            out.write(WorkbenchCommand::SetClip(Some(c)));
        }
        ui.small("hides the tetrahedra in front of the plane; the cut faces show the inside");
    }
    let mut edges = bench.scene.view.show_edges;
    if ui.checkbox(&mut edges, "surface edges").changed() {
        out.write(WorkbenchCommand::SetShowEdges(edges));
    }
    ui.small("light lines: the undeformed shape · red dots: fixed nodes · grey: the table");

    ui.separator();
    ui.label(egui::RichText::new("Picked points").strong());
    let v = solid.mesh.vertices();
    let u = solid.displacement();
    for (n, &k) in solid.picked.iter().enumerate() {
        let p = v[k];
        let sag = u.map_or(0.0, |u| {
            (u[3 * k].powi(2) + u[3 * k + 1].powi(2) + u[3 * k + 2].powi(2)).sqrt()
        });
        ui.label(format!(
            "{}: node {k} at ({:.4}, {:.4}, {:.4}) m, |δ| = {:.3e} m",
            n + 1,
            p.x,
            p.y,
            p.z,
            sag
        ));
    }
    if let [a, b] = solid.picked[..] {
        ui.label(format!("distance {:.4} m", (v[a] - v[b]).norm()));
    }
    ui.small("click the surface: pick a point · drag: orbit · right-drag: pan · wheel: zoom");
    Some(clip_box.rect)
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

/// The area-contact squeeze: outcome, event timeline (click to jump) and the force profile
/// along each fingertip at the current depth.
fn area_panel(ui: &mut egui::Ui, bench: &Workbench, out: &mut MessageWriter<WorkbenchCommand>) {
    let Some(run) = &bench.area else {
        ui.label("solving the area-contact squeeze…");
        return;
    };
    let r = &run.result;
    let d = bench.scene.depth * run.target;
    let state = &r.states[run.index_at(d)];
    match &r.reason {
        None => {
            ui.colored_label(
                egui::Color32::from_rgb(60, 200, 90),
                format!("GRASP held to {:.3e} m", run.target),
            );
        }
        Some(reason) => {
            ui.colored_label(egui::Color32::from_rgb(235, 80, 60), format!("FAILED — {reason}"));
        }
    }
    let (f1, f2) = (state.finger_force(1), state.finger_force(2));
    ui.label(format!(
        "depth {:.3e} m: {} contacts, |F1| = {:.3e} N, |F2| = {:.3e} N",
        state.depth,
        state.contacts.len(),
        f1.norm(),
        f2.norm()
    ));
    ui.label(format!("{} events (click one to jump there):", r.events.len()));
    egui::ScrollArea::vertical()
        .id_salt("events")
        .max_height(120.0)
        .show(ui, |ui| {
            for e in &r.events {
                let text = format!(
                    "{:.4e} m  node {}  finger {}  {:?}",
                    e.depth, e.node, e.finger, e.kind
                );
                if ui
                    .selectable_label((e.depth - state.depth).abs() < 1e-12, text)
                    .clicked()
                {
                    out.write(WorkbenchCommand::SetPlaying(false));
                    out.write(WorkbenchCommand::SetDepth((e.depth / run.target).clamp(0.0, 1.0)));
                }
            }
        });
    let series = |f: u8| -> Vec<[f64; 2]> {
        let mut p: Vec<[f64; 2]> = state
            .contacts
            .iter()
            .enumerate()
            .filter(|(_, c)| c.finger == f)
            .map(|(i, _)| [state.angles[i].to_degrees(), state.forces[i].norm()])
            .collect();
        p.sort_by(|a, b| a[0].total_cmp(&b[0]));
        p
    };
    ui.label("nodal contact force |f| (N) against the polar angle on the tip (°)");
    for f in [1u8, 2] {
        egui_plot::Plot::new(format!("profile{f}"))
            .height(90.0)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .show(ui, |p| {
                p.line(egui_plot::Line::new(
                    format!("finger {f}"),
                    egui_plot::PlotPoints::from(series(f)),
                ));
                p.points(
                    egui_plot::Points::new(
                        format!("finger {f} nodes"),
                        egui_plot::PlotPoints::from(series(f)),
                    )
                    .radius(3.0),
                );
            });
    }
}

/// The planning mode (Chapter 8): start, re-plan, results, execution and the constraint
/// margins along the path.
fn planning_panel(ui: &mut egui::Ui, bench: &Workbench, out: &mut MessageWriter<WorkbenchCommand>) {
    use crate::app::planning::PlanOutcome;
    use crate::scene::PlanTarget;
    ui.label(egui::RichText::new("Plan a lift (Ch. 8)").strong());
    ui.horizontal(|ui| {
        if ui
            .button("§8.4 ring")
            .on_hover_text("plan finger paths that lift the elliptic ring")
            .clicked()
        {
            out.write(WorkbenchCommand::StartPlanning(PlanTarget::Ring));
        }
        if ui
            .add_enabled(bench.placement().is_some(), egui::Button::new("this solid"))
            .on_hover_text("grip the object at its fingers with round tips and plan its lift (§8.3)")
            .clicked()
        {
            out.write(WorkbenchCommand::StartPlanning(PlanTarget::Solid));
        }
        if bench.planning.is_some() && ui.button("Exit").clicked() {
            out.write(WorkbenchCommand::ExitPlanning);
        }
    });
    let Some(p) = &bench.planning else {
        return;
    };
    ui.horizontal(|ui| {
        let mut seed = p.settings.seed;
        ui.label("seed");
        if ui
            .add(egui::DragValue::new(&mut seed).range(0..=u64::MAX))
            .changed()
        {
            out.write(WorkbenchCommand::SetPlanSeed(seed));
        }
        let mut biased = p.settings.biased;
        if p.settings.target == PlanTarget::Ring
            && ui.checkbox(&mut biased, "biased sampling (8.43)").changed()
        {
            out.write(WorkbenchCommand::SetPlanBiased(biased));
        }
    });
    let Some(outcome) = &p.outcome else {
        let (it, trees) = p
            .live
            .lock()
            .map(|g| (g.0, g.1[0].len() + g.1[1].len()))
            .unwrap_or((0, 0));
        ui.label(format!("planning… {it} iterations, {trees} tree nodes"));
        return;
    };
    let fmt = |v: &nalgebra::Vector4<f64>| {
        format!(
            "({:.2}, {:.2}, {:.2}, {:.2}) mm",
            1e3 * v[0],
            1e3 * v[1],
            1e3 * v[2],
            1e3 * v[3]
        )
    };
    let (goal, work, straight, raw, short) = match outcome {
        PlanOutcome::Ring { plan, .. } => (
            plan.goal.psi,
            plan.work,
            plan.straight_failure_fraction,
            plan.raw_path.len(),
            plan.path.len(),
        ),
        PlanOutcome::Solid { plan } => (
            plan.goal_psi,
            plan.work,
            plan.straight_failure_fraction,
            plan.raw_path.len(),
            plan.path.len(),
        ),
    };
    ui.label(format!("goal Ψ* = {}", fmt(&goal)));
    ui.label(format!(
        "finger work {work:.3e} J; way-points {raw} (RRT) -> {short} (shortened)"
    ));
    ui.label(match straight {
        Some(t) => format!("the straight path leaves the cones at {t:.2} of the goal"),
        None => "the straight path would work too".to_string(),
    });
    if let PlanOutcome::Solid { plan } = outcome {
        ui.label(format!(
            "{} contact estimate(s); final contacts {} + {} nodes",
            plan.rounds.len(),
            plan.lift.contacts.iter().filter(|c| c.1 == 1).count(),
            plan.lift.contacts.iter().filter(|c| c.1 == 2).count()
        ));
    }
    ui.horizontal(|ui| {
        let label = if p.playing { "Pause" } else { "Execute" };
        if ui.button(label).clicked() {
            out.write(WorkbenchCommand::SetPlanPlaying(!p.playing));
        }
        let mut t = p.settings.t;
        if ui
            .add(egui::Slider::new(&mut t, 0.0..=1.0).text("path"))
            .changed()
        {
            out.write(WorkbenchCommand::SetPlanT(t));
        }
    });
    if let Some((ratios, supports)) = p.readout() {
        ui.label(format!(
            "cone ratios {:.2}, {:.2} (≤ 1 inside); support force{} {}",
            ratios[0],
            ratios[1],
            if supports.len() > 1 { "s" } else { "" },
            supports
                .iter()
                .map(|&f| format!("{} N", fixed(f, 4)))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if let PlanOutcome::Ring { plan, .. } = outcome {
        ui.label("along the shortened path: cone ratios and support forces / resting value");
        let rest = plan
            .samples
            .first()
            .map_or(1.0, |s| s.support_force.x.abs().max(1e-300));
        let series = |f: &dyn Fn(&crate::plan::PathSample) -> f64| -> Vec<[f64; 2]> {
            plan.samples.iter().map(|s| [s.t, f(s)]).collect()
        };
        egui_plot::Plot::new("plan_margins")
            .height(110.0)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .legend(egui_plot::Legend::default())
            .show(ui, |pl| {
                pl.line(egui_plot::Line::new(
                    "r3",
                    egui_plot::PlotPoints::from(series(&|s| s.cone_ratio[0])),
                ));
                pl.line(egui_plot::Line::new(
                    "r4",
                    egui_plot::PlotPoints::from(series(&|s| s.cone_ratio[1])),
                ));
                pl.line(egui_plot::Line::new(
                    "f1/f1(0)",
                    egui_plot::PlotPoints::from(series(&|s| s.support_force.x / rest)),
                ));
                pl.line(egui_plot::Line::new(
                    "f2/f2(0)",
                    egui_plot::PlotPoints::from(series(&|s| s.support_force.y / rest)),
                ));
                pl.vline(egui_plot::VLine::new("now", p.settings.t));
            });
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_off_shows_as_zero() {
        assert_eq!(fixed(-1e-17, 4), "0.0000");
        assert_eq!(fixed(-0.0, 2), "0.00");
        assert_eq!(fixed(-0.00004, 4), "0.0000");
        assert_eq!(fixed(-0.00006, 4), "-0.0001");
        assert_eq!(fixed(1.23456, 4), "1.2346");
        assert_eq!(magnitude_floor(2.2e-18, 5.994e-3), "0");
        assert_eq!(magnitude_floor(0.0, 0.0), "0");
        assert_eq!(magnitude_floor(1.5e-6, 5.994e-3), "1.500e-6");
    }
}
