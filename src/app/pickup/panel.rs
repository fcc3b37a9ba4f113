//! The pick-up mode's panels: its controls in the left panel (material, fingertips, settings,
//! Run, the verdict and the shown state), the right panel with w(ρ) and the timeline of events,
//! and the entry button under the solid's panel. They draw a [`PickupPanel`], a snapshot of the
//! mode the mode's systems refresh every frame, and send [`PickupCommand`]s.

use std::sync::Arc;

use bevy::prelude::*;
use bevy_egui::egui;
use nalgebra::{Isometry3, Vector3};

use super::{PickupCommand, PickupMode, PickupRun, RunInputs, TimelineRow, body_index, wanted};
use crate::app::mode_panel::{ModePanel, ModePanels, PanelOut, mode_header, update_in_memory};
use crate::app::modes::Mode;
use crate::app::state::{Workbench, WorkbenchCommand};
use crate::pickup::{Body, Phase, Status};

/// Where the mode's controls were drawn last frame, in logical window pixels (for scripted
/// input and the pointer tests).
#[derive(Resource, Debug, Clone, Default, PartialEq)]
pub struct PickupLayout {
    /// The entry button under the solid's panel (mode off).
    pub start: Option<Rect>,
    pub run: Option<Rect>,
    pub play: Option<Rect>,
    pub exit: Option<Rect>,
    /// The timeline strip (one column per recorded state).
    pub strip: Option<Rect>,
    /// The timeline's rows drawn (state index, rectangle).
    pub rows: Vec<(usize, Rect)>,
}

/// The same in egui points, kept in egui's memory by the panels for [`store_layout`].
#[derive(Debug, Clone, Default)]
struct PanelRects {
    start: Option<egui::Rect>,
    run: Option<egui::Rect>,
    play: Option<egui::Rect>,
    exit: Option<egui::Rect>,
    strip: Option<egui::Rect>,
    rows: Vec<(usize, egui::Rect)>,
}

fn rects_id() -> egui::Id {
    egui::Id::new("softgrasp-pickup-rects")
}

fn update_rects(ui: &egui::Ui, f: impl FnOnce(&mut PanelRects)) {
    update_in_memory(ui, rects_id(), f);
}

const GREEN: egui::Color32 = egui::Color32::from_rgb(60, 200, 90);
const RED: egui::Color32 = egui::Color32::from_rgb(235, 80, 60);
const SHOWN: egui::Color32 = egui::Color32::from_rgb(230, 220, 80);

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Rest => "rest",
        Phase::Squeeze => "squeeze",
        Phase::Lift => "lift",
    }
}

/// Colour of a phase on the timeline.
fn phase_color(p: Phase) -> egui::Color32 {
    match p {
        Phase::Rest => egui::Color32::from_rgb(90, 90, 100),
        Phase::Squeeze => egui::Color32::from_rgb(50, 90, 150),
        Phase::Lift => egui::Color32::from_rgb(45, 130, 80),
    }
}

/// The entry to the mode, drawn under the solid's panel when no mode is on.
pub(super) fn entry(ui: &mut egui::Ui, bench: &Workbench, out: &mut PanelOut) {
    let Some(solid) = &bench.solid else {
        return;
    };
    let b = ui
        .button("Pick it up with two fingertips (Ch. 6)…")
        .on_hover_text(if solid.picked.len() == 2 {
            "squeeze the solid at the two picked points and lift it off the table"
        } else {
            "then click two surface points to place the fingertips"
        });
    update_rects(ui, |r| r.start = Some(b.rect));
    if b.clicked() {
        out.message(PickupCommand::Start);
    }
}

/// What the panels show of the mode (refreshed every frame while it is on).
pub(super) struct PickupPanel {
    pose: Result<Isometry3<f64>, String>,
    placement: Option<[usize; 2]>,
    task: Option<(String, f64)>,
    running: bool,
    run: Option<Arc<PickupRun>>,
    last_error: Option<String>,
    playing: bool,
    /// The inputs a Run would take now.
    wanted: Option<RunInputs>,
    /// The recorded state shown.
    shown: Option<usize>,
}

impl PickupPanel {
    fn of(mode: &PickupMode, bench: &Workbench) -> Self {
        Self {
            pose: mode.pose.clone(),
            placement: mode.placement,
            task: mode.task(),
            running: mode.is_running(),
            run: mode.run.clone(),
            last_error: mode.last_error.clone(),
            playing: mode.playing,
            wanted: wanted(bench, mode),
            shown: mode.shown_index(bench.scene.pickup.and_then(|p| p.shown)),
        }
    }

    fn is_running(&self) -> bool {
        self.running
    }

    fn task(&self) -> Option<(String, f64)> {
        self.task.clone()
    }
}

impl ModePanel for PickupPanel {
    fn controls(&self, ui: &mut egui::Ui, bench: &Workbench, out: &mut PanelOut) {
        controls(self, ui, bench, out);
    }

    fn side(&self, root: &mut egui::Ui, _bench: &Workbench, out: &mut PanelOut) -> f32 {
        side_panel(self, root, out)
    }
}

/// Puts the mode's snapshot into [`ModePanels`] (while the mode is on).
pub(super) fn publish(mode: Res<PickupMode>, bench: Res<Workbench>, mut panels: ResMut<ModePanels>) {
    panels.set(Mode::Pickup, Arc::new(PickupPanel::of(&mode, &bench)));
}

fn mm(x: f64) -> String {
    format!("{:.2}", 1e3 * x)
}

fn vec3(v: &Vector3<f64>) -> String {
    format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z)
}

/// The mode's left panel (drawn instead of the solid's panel while the mode is on).
fn controls(mode: &PickupPanel, ui: &mut egui::Ui, bench: &Workbench, out: &mut PanelOut) {
    let (Some(settings), Some(solid), Some(solid_scene)) =
        (bench.scene.pickup, &bench.solid, &bench.scene.solid)
    else {
        return;
    };
    let mut rects = PanelRects::default();
    let send = |out: &mut PanelOut, c: PickupCommand| out.message(c);
    let exit = mode_header(ui, "Pick-up (Ch. 6, Algorithm 2)");
    rects.exit = Some(exit.rect);
    if exit.clicked() {
        send(out, PickupCommand::Exit);
    }
    let i = &solid.info;
    ui.label(format!("{} nodes, {} tetrahedra", i.nodes, i.tetrahedra));
    let mut m = solid_scene.material;
    let mut changed = false;
    ui.horizontal(|ui| {
        ui.label("E (Pa)");
        let speed = m.young * 0.01;
        changed |= ui
            .add(egui::DragValue::new(&mut m.young).speed(speed).range(1.0..=1e12))
            .changed();
        ui.label("ν");
        changed |= ui
            .add(
                egui::DragValue::new(&mut m.poisson)
                    .speed(0.005)
                    .range(-0.99..=0.499),
            )
            .changed();
        ui.label("density (kg/m³)");
        let speed = (m.density * 0.01).max(0.1);
        changed |= ui
            .add(egui::DragValue::new(&mut m.density).speed(speed).range(0.0..=1e5))
            .changed();
    });
    if changed {
        out.send(WorkbenchCommand::SetSolidMaterial(m));
    }
    if let Err(e) = &mode.pose {
        ui.colored_label(RED, format!("cannot rest on the table: {e}"));
    }

    ui.separator();
    ui.label(egui::RichText::new("Fingertips").strong());
    match mode.placement {
        Some(nodes) => {
            let v = solid.mesh.vertices();
            for (k, node) in nodes.iter().enumerate() {
                let p = v[*node];
                ui.label(format!(
                    "F{}: node {node} at ({:.4}, {:.4}, {:.4}) m",
                    k + 1,
                    p.x,
                    p.y,
                    p.z
                ));
            }
        }
        None => {
            ui.colored_label(
                SHOWN,
                "click two surface points to place the fingertips (then Run)",
            );
        }
    }
    let mut s = settings;
    let (mut r, mut step, mut depth, mut lift) =
        (1e3 * s.radius, 1e3 * s.step, 1e3 * s.max_depth, 1e3 * s.lift);
    let mut changed = false;
    egui::Grid::new("pickup-params").num_columns(2).show(ui, |ui| {
        ui.label("radius R (mm)");
        changed |= ui
            .add(egui::DragValue::new(&mut r).speed(0.1).range(0.1..=1e3))
            .changed();
        ui.end_row();
        ui.label("μ_F (fingers)");
        changed |= ui
            .add(
                egui::DragValue::new(&mut s.mu_finger)
                    .speed(0.01)
                    .range(0.0..=10.0),
            )
            .changed();
        ui.end_row();
        ui.label("μ_P (table)");
        changed |= ui
            .add(
                egui::DragValue::new(&mut s.mu_table)
                    .speed(0.01)
                    .range(0.0..=10.0),
            )
            .changed();
        ui.end_row();
        ui.label("step (mm)");
        changed |= ui
            .add(egui::DragValue::new(&mut step).speed(0.01).range(0.01..=100.0))
            .on_hover_text("step of the squeeze depth and of the lift")
            .changed();
        ui.end_row();
        ui.label("squeeze limit (mm)");
        changed |= ui
            .add(egui::DragValue::new(&mut depth).speed(0.1).range(0.01..=1e3))
            .changed();
        ui.end_row();
        ui.label("lift (mm)");
        changed |= ui
            .add(egui::DragValue::new(&mut lift).speed(0.1).range(0.0..=1e3))
            .changed();
        ui.end_row();
    });
    if changed {
        send(
            out,
            PickupCommand::SetParams {
                radius: r * 1e-3,
                mu_finger: s.mu_finger,
                mu_table: s.mu_table,
                step: step * 1e-3,
                max_depth: depth * 1e-3,
                lift: lift * 1e-3,
            },
        );
    }
    let current = mode.wanted;
    ui.horizontal(|ui| {
        let run = ui.add_enabled(
            current.is_some() && !mode.is_running(),
            egui::Button::new(egui::RichText::new("▶ Run").strong()),
        );
        rects.run = Some(run.rect);
        if run.clicked() {
            send(out, PickupCommand::Run);
        }
        if let Some((_, frac)) = mode.task() {
            ui.add(
                egui::ProgressBar::new(frac as f32)
                    .desired_width(110.0)
                    .show_percentage(),
            );
            if ui.button("Cancel").clicked() {
                send(out, PickupCommand::Cancel);
            }
        }
    });
    if let (Some(run), Some(w)) = (&mode.run, current)
        && run.inputs != w
    {
        ui.colored_label(SHOWN, "the settings changed since this run: Run to update");
    }

    let Some(run) = &mode.run else {
        if !mode.is_running() && mode.placement.is_some() {
            match &mode.last_error {
                Some(e) => {
                    ui.colored_label(RED, format!("no report: {e}"));
                }
                None => {
                    ui.label("not run yet");
                }
            }
        }
        update_rects(ui, |r| {
            r.run = rects.run;
            r.play = rects.play;
            r.exit = rects.exit;
        });
        return;
    };
    ui.separator();
    let res = &run.result;
    let verdict = if res.success {
        format!(
            "lifted: liftable at ρ = {} mm, lowest point {} mm above the table",
            res.lift_depth.map_or("—".into(), mm),
            mm(res.lifted_height)
        )
    } else {
        format!("failed: {}", res.reason)
    };
    ui.colored_label(if res.success { GREEN } else { RED }, verdict)
        .on_hover_text(format!("computed in {:.0} ms", 1e3 * run.seconds));
    ui.label(format!(
        "force closure: {} · weight m g = {:.4} N",
        if res.force_closure.closure { "yes" } else { "no" },
        res.weight
    ));
    ui.label(format!(
        "{} states, {} events; at rest {} table contacts, max |δ| {} mm",
        res.states.len(),
        res.events.len(),
        res.rest_table_contacts,
        mm(res.rest_max_displacement)
    ));

    // The recorded states.
    ui.separator();
    let n = res.states.len();
    let shown = mode.shown.unwrap_or(0);
    ui.horizontal(|ui| {
        let play = ui.button(if mode.playing { "⏸ Pause" } else { "▶ Play" });
        rects.play = Some(play.rect);
        if play.clicked() {
            send(out, PickupCommand::SetPlaying(!mode.playing));
        }
        let mut k = shown;
        if ui
            .add(egui::Slider::new(&mut k, 0..=n.saturating_sub(1)).text(format!("state of {}", n - 1)))
            .changed()
        {
            send(out, PickupCommand::SetShown(k));
        }
    });
    let st = run.state(shown);
    ui.label(match st.phase {
        Phase::Rest => "resting on the table under its weight".to_string(),
        Phase::Squeeze => format!(
            "squeeze: ρ = {} mm, w(ρ) = {:.4} N",
            mm(st.depth),
            run.liftable_at(shown)
        ),
        Phase::Lift => format!("lift: ρ = {} mm, fingers up {} mm", mm(st.depth), mm(st.lift)),
    });
    let mut counts = [[0usize; 2]; 3];
    for p in st.contacts.active() {
        counts[body_index(p.body)][usize::from(p.status == Status::Slip)] += 1;
    }
    ui.label(format!(
        "contacts (stick / slip): F1 {} / {} · F2 {} / {} · table {} / {}",
        counts[0][0], counts[0][1], counts[1][0], counts[1][1], counts[2][0], counts[2][1]
    ));
    for (name, body) in [
        ("F1", Body::Finger1),
        ("F2", Body::Finger2),
        ("table", Body::Table),
    ] {
        ui.small(format!(
            "force of {name} on the object {} N",
            vec3(&st.contacts.body_force(body))
        ));
    }
    ui.separator();
    ui.horizontal_wrapped(|ui| {
        ui.small("contact nodes:");
        ui.colored_label(GREEN, "stick");
        ui.colored_label(RED, "slip");
        ui.small("· cones: friction cones at the contacts (axis: the body's normal, half-angle atan μ) · yellow: contact forces · spheres: the fingertips");
    });
    update_rects(ui, |r| {
        r.run = rects.run;
        r.play = rects.play;
        r.exit = rects.exit;
    });
}

/// Width of the mode's right panel (egui points).
pub const SIDE_PANEL_WIDTH: f32 = 420.0;

/// The right panel: w(ρ) with the weight line and the timeline of events. Returns its width,
/// which the 3D view leaves free.
fn side_panel(mode: &PickupPanel, root: &mut egui::Ui, out: &mut PanelOut) -> f32 {
    egui::Panel::right("pickup")
        .exact_size(SIDE_PANEL_WIDTH)
        .show(root, |ui| {
            ui.heading("Liftable weight");
            let Some(run) = &mode.run else {
                ui.label(if mode.is_running() {
                    "picking up…"
                } else {
                    "no pick-up yet"
                });
                return;
            };
            let shown = mode.shown.unwrap_or(0);
            liftable_plot(ui, run, shown);
            ui.separator();
            ui.heading("Events");
            timeline_panel(ui, run, shown, mode.playing, out);
        })
        .response
        .rect
        .width()
}

/// w(ρ) against the squeeze depth with the weight m g (dashed) and the shown depth.
fn liftable_plot(ui: &mut egui::Ui, run: &PickupRun, shown: usize) {
    let res = &run.result;
    ui.label("w(ρ) (N): the weight the grip holds at depth ρ; dashed: m g");
    let pts: Vec<[f64; 2]> = res.liftable_weight.iter().map(|l| [1e3 * l.depth, l.w]).collect();
    let now = 1e3 * run.state(shown).depth;
    egui_plot::Plot::new("pickup-liftable")
        .height(170.0)
        .y_axis_min_width(34.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_double_click_reset(false)
        .include_x(0.0)
        .include_y(0.0)
        .include_y(1.15 * res.weight)
        .x_axis_label("ρ (mm)")
        .label_formatter(|h| match h {
            egui_plot::HoverPosition::NearDataPoint { position, .. } => {
                Some(format!("ρ = {:.2} mm, w = {:.4} N", position.x, position.y))
            }
            _ => None,
        })
        .show(ui, |p| {
            p.hline(
                egui_plot::HLine::new("m g", res.weight)
                    .color(egui::Color32::from_rgb(200, 90, 80))
                    .style(egui_plot::LineStyle::dashed_loose()),
            );
            p.vline(egui_plot::VLine::new("shown", now).color(SHOWN));
            p.line(
                egui_plot::Line::new("w(ρ)", egui_plot::PlotPoints::from(pts.clone()))
                    .color(egui::Color32::from_rgb(90, 160, 240)),
            );
            p.points(
                egui_plot::Points::new("states", egui_plot::PlotPoints::from(pts))
                    .radius(2.0)
                    .color(egui::Color32::from_rgb(90, 160, 240)),
            );
        });
}

/// A row of the timeline list: depth (or lift) and the events by kind and body.
fn row_text(r: &TimelineRow) -> String {
    let at = match r.phase {
        Phase::Rest => "at rest".to_string(),
        Phase::Squeeze => format!("ρ {} mm", mm(r.depth)),
        Phase::Lift => format!("up {} mm", mm(r.lift)),
    };
    let names = ["new", "break", "stick to slip", "slip to stick"];
    let kinds: Vec<String> = r
        .kinds
        .iter()
        .zip(names)
        .filter(|(c, _)| **c > 0)
        .map(|(c, n)| format!("{c} {n}"))
        .collect();
    let bodies: Vec<String> = r
        .bodies
        .iter()
        .zip(["F1", "F2", "table"])
        .filter(|(c, _)| **c > 0)
        .map(|(c, n)| format!("{n} {c}"))
        .collect();
    format!("{at}: {} ({})", kinds.join(", "), bodies.join(", "))
}

/// The timeline: a strip over every recorded state (phases coloured, a tick per state with
/// events, the shown state marked; click or drag to jump) and the events listed by phase
/// (click a row to show its state).
fn timeline_panel(ui: &mut egui::Ui, run: &PickupRun, shown: usize, playing: bool, out: &mut PanelOut) {
    let res = &run.result;
    let n = res.states.len();
    let mut rects = PanelRects::default();
    let width = ui.available_width();
    let (rect, resp) = ui.allocate_exact_size(egui::vec2(width, 34.0), egui::Sense::click_and_drag());
    rects.strip = Some(rect);
    let painter = ui.painter_at(rect);
    let bar = egui::Rect::from_min_max(rect.min, egui::pos2(rect.max.x, rect.min.y + 22.0));
    let span = (n.max(2) - 1) as f32;
    let x_of = |i: usize| bar.left() + bar.width() * (i as f32 + 0.5) / (span + 1.0);
    let col_w = bar.width() / (span + 1.0);
    for (i, s) in res.states.iter().enumerate() {
        let x = x_of(i);
        painter.rect_filled(
            egui::Rect::from_min_max(
                egui::pos2(x - 0.5 * col_w, bar.top()),
                egui::pos2(x + 0.5 * col_w, bar.bottom()),
            ),
            0.0,
            phase_color(s.phase),
        );
    }
    let most = run.timeline.iter().map(|r| r.count()).max().unwrap_or(1).max(1) as f32;
    for r in &run.timeline {
        let h = bar.height() * (1.0 + r.count() as f32).ln() / (1.0 + most).ln();
        let x = x_of(r.state);
        painter.line_segment(
            [
                egui::pos2(x, bar.bottom()),
                egui::pos2(x, bar.bottom() - h.max(3.0)),
            ],
            egui::Stroke::new(col_w.clamp(1.0, 3.0), egui::Color32::from_rgb(235, 235, 235)),
        );
    }
    let xs = x_of(shown);
    painter.line_segment(
        [egui::pos2(xs, bar.top()), egui::pos2(xs, rect.bottom())],
        egui::Stroke::new(2.0, SHOWN),
    );
    // Phase names under their bands.
    for phase in [Phase::Rest, Phase::Squeeze, Phase::Lift] {
        let first = res.states.iter().position(|s| s.phase == phase);
        let last = res.states.iter().rposition(|s| s.phase == phase);
        if let (Some(a), Some(b)) = (first, last) {
            let x = 0.5 * (x_of(a) + x_of(b));
            painter.text(
                egui::pos2(
                    x.clamp(rect.left() + 14.0, rect.right() - 20.0),
                    bar.bottom() + 1.0,
                ),
                egui::Align2::CENTER_TOP,
                phase_name(phase),
                egui::FontId::proportional(10.0),
                egui::Color32::from_rgb(190, 190, 190),
            );
        }
    }
    if let Some(pos) = resp.interact_pointer_pos()
        && (resp.clicked() || resp.dragged())
    {
        let i = (((pos.x - bar.left()) / col_w).floor().max(0.0) as usize).min(n.saturating_sub(1));
        if i != shown {
            out.message(PickupCommand::SetShown(i));
        }
    }
    ui.small("columns: the recorded states (grey rest, blue squeeze, green lift) · white ticks: events · click or drag to jump");

    egui::ScrollArea::vertical()
        .id_salt("pickup-events")
        .auto_shrink([false, true])
        .show(ui, |ui| {
            for phase in [Phase::Rest, Phase::Squeeze, Phase::Lift] {
                let rows: Vec<&TimelineRow> = run.timeline.iter().filter(|r| r.phase == phase).collect();
                let events: usize = rows.iter().map(|r| r.count()).sum();
                let states = res.states.iter().filter(|s| s.phase == phase).count();
                if states == 0 {
                    continue;
                }
                egui::CollapsingHeader::new(format!(
                    "{}: {events} events in {} of {states} states",
                    phase_name(phase),
                    rows.len()
                ))
                .id_salt(("pickup-phase", phase_name(phase)))
                .default_open(true)
                .show(ui, |ui| {
                    for r in rows {
                        let b = ui.selectable_label(r.state == shown, row_text(r));
                        if playing && r.state == shown {
                            // Playing: the list follows the shown state.
                            b.scroll_to_me(None);
                        }
                        if ui.clip_rect().contains_rect(b.rect) {
                            rects.rows.push((r.state, b.rect));
                        }
                        if b.clicked() {
                            out.message(PickupCommand::SetShown(r.state));
                        }
                    }
                });
            }
        });
    update_rects(ui, |r| {
        r.strip = rects.strip;
        r.rows = rects.rows;
    });
}

/// Copies the rectangles the panels kept in egui's memory into [`PickupLayout`] (logical
/// window pixels; one frame late, like [`crate::app::ui::UiLayout`]).
pub(super) fn store_layout(
    mut contexts: bevy_egui::EguiContexts,
    window: Single<&Window, With<bevy::window::PrimaryWindow>>,
    bench: Res<Workbench>,
    mode: Option<Res<PickupMode>>,
    state: Res<State<Mode>>,
    mut layout: ResMut<PickupLayout>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let k = ctx.pixels_per_point() / window.scale_factor();
    let r: PanelRects = ctx.data(|d| d.get_temp(rects_id())).unwrap_or_default();
    let lg = |r: egui::Rect| Rect::new(r.min.x * k, r.min.y * k, r.max.x * k, r.max.y * k);
    let on = mode.is_some();
    let ran = mode.as_ref().is_some_and(|m| m.run.is_some());
    let next = PickupLayout {
        // The entry is drawn when no mode is on.
        start: r
            .start
            .map(lg)
            .filter(|_| *state.get() == Mode::Solid && bench.solid.is_some()),
        run: r.run.map(lg).filter(|_| on),
        play: r.play.map(lg).filter(|_| ran),
        exit: r.exit.map(lg).filter(|_| on),
        strip: r.strip.map(lg).filter(|_| ran),
        rows: if ran {
            r.rows.iter().map(|(i, r)| (*i, lg(*r))).collect()
        } else {
            Vec::new()
        },
    };
    if *layout != next {
        *layout = next;
    }
    Ok(())
}
