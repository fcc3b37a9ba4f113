//! The restoration mode's panels: its controls in the left panel (settings, the morph, the
//! verdict), the right panel with the convergence plots and Table 7.1, and the entry button
//! under the solid's panel. They draw a [`RestorePanel`], a snapshot of the mode refreshed
//! every frame, and send [`RestoreCommand`]s.

use std::sync::Arc;

use bevy::prelude::*;
use bevy_egui::egui;

use super::FLIPPED_SCALE;
use super::{RestoreCommand, RestoreMode, RestoreRun};
use crate::app::mode_panel::{ModePanel, ModePanels, PanelOut, mode_header, update_in_memory};
use crate::app::modes::Mode;
use crate::app::state::{Workbench, WorkbenchCommand};
use crate::draw::ramp;
use crate::restore::{FlippedShape, RestoreError, ShapeMeasures};

/// Where the mode's controls were drawn last frame, in logical window pixels (for scripted
/// input and the pointer tests).
#[derive(Resource, Debug, Clone, Default, PartialEq)]
pub struct RestoreLayout {
    pub play: Option<Rect>,
    pub exit: Option<Rect>,
    pub start: Option<Rect>,
    pub anderson: Option<Rect>,
}

/// The same in egui points, kept in egui's memory by [`panel`] for [`store_layout`].
#[derive(Debug, Clone, Copy, Default)]
struct PanelRects {
    play: Option<egui::Rect>,
    exit: Option<egui::Rect>,
    start: Option<egui::Rect>,
    anderson: Option<egui::Rect>,
}

fn rects_id() -> egui::Id {
    egui::Id::new("softgrasp-restore-rects")
}

fn update_rects(ui: &egui::Ui, f: impl FnOnce(&mut PanelRects)) {
    update_in_memory(ui, rects_id(), f);
}

const GREEN: egui::Color32 = egui::Color32::from_rgb(60, 200, 90);
const RED: egui::Color32 = egui::Color32::from_rgb(235, 80, 60);

/// The entry to the mode, drawn under the solid's panel when no mode is on.
pub(super) fn entry(ui: &mut egui::Ui, bench: &Workbench, out: &mut PanelOut) {
    if bench.solid.is_none() {
        return;
    }
    ui.separator();
    let b = ui
        .button("Restore the gravity-free shape (Ch. 7)…")
        .on_hover_text(
            "take this solid as the observed (sagging) shape and compute its shape without gravity",
        );
    update_rects(ui, |r| r.start = Some(b.rect));
    if b.clicked() {
        out.message(RestoreCommand::Start);
    }
}

/// What the panels show of the mode (refreshed every frame while it is on).
pub(super) struct RestorePanel {
    fixed: usize,
    live_iterations: Option<usize>,
    running: bool,
    run: Option<Arc<RestoreRun>>,
    playing: bool,
}

impl RestorePanel {
    fn is_running(&self) -> bool {
        self.running
    }

    fn live_iterations(&self) -> Option<usize> {
        self.live_iterations
    }
}

impl ModePanel for RestorePanel {
    fn controls(&self, ui: &mut egui::Ui, bench: &Workbench, out: &mut PanelOut) {
        controls(self, ui, bench, out);
    }

    fn side(&self, root: &mut egui::Ui, bench: &Workbench, _out: &mut PanelOut) -> f32 {
        side_panel(self, root, bench)
    }
}

/// Puts the mode's snapshot into [`ModePanels`] (while the mode is on).
pub(super) fn publish(mode: Res<RestoreMode>, mut panels: ResMut<ModePanels>) {
    let panel = RestorePanel {
        fixed: mode.fixed.len(),
        live_iterations: mode.live_iterations(),
        running: mode.is_running(),
        run: mode.run.clone(),
        playing: mode.playing,
    };
    panels.set(Mode::Restoration, Arc::new(panel));
}

/// The mode's panel (drawn instead of the solid's panel while the mode is on).
fn controls(mode: &RestorePanel, ui: &mut egui::Ui, bench: &Workbench, out: &mut PanelOut) {
    let (Some(settings), Some(solid), Some(solid_scene)) =
        (bench.scene.restoration, &bench.solid, &bench.scene.solid)
    else {
        return;
    };
    let mut rects = PanelRects::default();
    let send = |out: &mut PanelOut, c: RestoreCommand| out.message(c);
    let exit = mode_header(ui, "Gravity-free shape (Ch. 7)");
    rects.exit = Some(exit.rect);
    if exit.clicked() {
        send(out, RestoreCommand::Exit);
    }
    let i = &solid.info;
    let m = solid_scene.material;
    ui.label(format!(
        "observed shape: {} nodes, {} tetrahedra; {} nodes fixed",
        i.nodes, i.tetrahedra, mode.fixed
    ));
    ui.label(format!(
        "E = {:.3e} Pa, ν = {}, ρ = {} kg/m³",
        m.young, m.poisson, m.density
    ));

    // Iteration settings: any change re-runs in the background.
    ui.separator();
    let (mut r, mut anderson, mut tol, mut max_iter) =
        (settings.r, settings.anderson, settings.tol, settings.max_iter);
    let mut changed = false;
    egui::Grid::new("restore-settings").num_columns(2).show(ui, |ui| {
        ui.label("damping r");
        changed |= ui
            .add(egui::Slider::new(&mut r, 0.05..=1.0).step_by(0.05))
            .on_hover_text("Δ ← (1 − r) Δ + r β(Δ)  (7.2)")
            .changed();
        ui.end_row();
        ui.label("Anderson m");
        let a = ui
            .add(egui::DragValue::new(&mut anderson).range(0..=20))
            .on_hover_text("window of Anderson acceleration; 0 = off (the plain iteration)");
        rects.anderson = Some(a.rect);
        changed |= a.changed();
        ui.end_row();
        ui.label("tol (m)");
        changed |= ui
            .add(
                egui::Slider::new(&mut tol, 1e-10..=1e-3)
                    .logarithmic(true)
                    .custom_formatter(|v, _| format!("{v:.0e}")),
            )
            .on_hover_text("stop when |Δ(l+1) − Δ(l)|₂ < tol")
            .changed();
        ui.end_row();
        ui.label("iteration limit");
        changed |= ui
            .add(egui::DragValue::new(&mut max_iter).range(1..=crate::scene::MAX_RESTORE_ITERATIONS))
            .changed();
        ui.end_row();
    });
    if changed {
        send(
            out,
            RestoreCommand::SetParams {
                r,
                anderson,
                tol,
                max_iter,
            },
        );
    }
    if let Some(k) = mode.live_iterations() {
        ui.horizontal(|ui| {
            ui.label(format!("restoring… iteration {k}"));
            if ui.button("Cancel").clicked() {
                send(out, RestoreCommand::Cancel);
            }
        });
    }

    let Some(run) = &mode.run else {
        if !mode.is_running() {
            ui.label("no restoration yet");
        }
        update_rects(ui, |r| *r = rects);
        return;
    };
    let res = &run.result;
    let s = &run.inputs.settings;
    let how = match s.anderson {
        0 => format!("r = {}", s.r),
        m => format!("r = {}, Anderson m = {m}", s.r),
    };
    let status = ui.colored_label(
        if res.converged { GREEN } else { RED },
        if res.converged {
            format!("converged in {} iterations ({how})", res.iterations)
        } else {
            format!("{} — {} iterations ({how})", res.reason(), res.iterations)
        },
    );
    // The run time varies from run to run: a tooltip, so screenshots stay comparable.
    status.on_hover_text(format!(
        "{:.0} ms (assembly, factorization and solve per iteration); {} Anderson steps, {} safeguard fallbacks",
        1e3 * run.seconds,
        res.anderson_steps,
        res.safeguard_fallbacks
    ));
    if s.anderson > 0 {
        ui.small(format!(
            "{} Anderson steps, {} safeguard fallbacks to the damped step",
            res.anderson_steps, res.safeguard_fallbacks
        ));
    }
    let delta_norm = res.delta.iter().map(|x| x * x).sum::<f64>().sqrt();
    ui.label(format!(
        "|Δ|₂ = {delta_norm:.3e} m (all nodes), max |Δ| = {:.3e} m at a node",
        run.max_delta
    ));

    // The morph over the iterations.
    ui.separator();
    let l = run.iterations();
    ui.horizontal(|ui| {
        let play = ui.button(if mode.playing { "⏸ Pause" } else { "▶ Play" });
        rects.play = Some(play.rect);
        if play.clicked() {
            send(out, RestoreCommand::SetPlaying(!mode.playing));
        }
        let mut it = settings.shown * l as f64;
        if ui
            .add(egui::Slider::new(&mut it, 0.0..=l.max(1) as f64).text(format!("iteration of {l}")))
            .on_hover_text("0: the observed shape; the last iteration: the restored shape")
            .changed()
        {
            send(
                out,
                RestoreCommand::SetMorph((it / l.max(1) as f64).clamp(0.0, 1.0)),
            );
        }
    });
    let mut x = solid_scene.exaggeration;
    if ui
        .add(
            egui::Slider::new(&mut x, 1.0..=10_000.0)
                .logarithmic(true)
                .text("× Δ (drawn)"),
        )
        .changed()
    {
        out.send(WorkbenchCommand::SetExaggeration(x));
    }
    ui.small("white outline: the observed shape · shaded: the restored shape (observed − x·Δ) coloured by |Δ| · red: fixed nodes");
    ui.horizontal(|ui| {
        color_bar(ui, 160.0);
        ui.small(format!("|Δ| 0 … {:.2e} m", run.max_delta));
    });

    ui.small("the convergence plots and Table 7.1 are in the right panel");
    update_rects(ui, |r| *r = rects);
}

/// Width of the right panel of the mode (egui points).
pub const SIDE_PANEL_WIDTH: f32 = 420.0;

/// The mode's right panel: the convergence plots and Table 7.1 of the last run. Returns its
/// width, which the 3D view leaves free.
fn side_panel(mode: &RestorePanel, root: &mut egui::Ui, bench: &Workbench) -> f32 {
    let Some(settings) = bench.scene.restoration else {
        return 0.0;
    };
    egui::Panel::right("restoration")
        .exact_size(SIDE_PANEL_WIDTH)
        .show(root, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                ui.heading("Convergence");
                let Some(run) = &mode.run else {
                    ui.label(if mode.is_running() {
                        "restoring…"
                    } else {
                        "no restoration yet"
                    });
                    return;
                };
                convergence_plots(ui, run, settings.shown * run.iterations() as f64);
                ui.separator();
                table_panel(ui, run);
            });
        })
        .response
        .rect
        .width()
}

/// The update norms on a log scale (Fig. 7.4b) with the tolerance, and the (7.6) ratios
/// ‖J_α x‖/‖x‖ with the contraction bound 1 (Fig. 7.2); a vertical line at the shown iteration.
fn convergence_plots(ui: &mut egui::Ui, run: &RestoreRun, now: f64) {
    let res = &run.result;
    let tol = run.inputs.settings.tol;
    ui.label("update norm |Δ(l+1) − Δ(l)|₂ per iteration (m, log scale; dashed: tol)");
    let log: Vec<[f64; 2]> = res
        .update_norms
        .iter()
        .enumerate()
        .filter(|(_, u)| u.is_finite() && **u > 0.0)
        .map(|(k, u)| [(k + 1) as f64, u.log10()])
        .collect();
    egui_plot::Plot::new("restore-updates")
        .height(170.0)
        .y_axis_min_width(34.0)
        .y_grid_spacer(egui_plot::uniform_grid_spacer(|_| [1.0, 5.0, 10.0]))
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_double_click_reset(false)
        .include_x(0.0)
        .include_y(tol.log10() - 0.5)
        .y_axis_formatter(|m, _| format!("1e{}", m.value.round() as i64))
        .x_axis_formatter(|m, _| format!("{}", m.value.round() as i64))
        .label_formatter(|h| match h {
            egui_plot::HoverPosition::NearDataPoint { position, .. } => Some(format!(
                "iteration {:.0}: {:.2e} m",
                position.x,
                10f64.powf(position.y)
            )),
            _ => None,
        })
        .show(ui, |p| {
            p.hline(
                egui_plot::HLine::new("tol", tol.log10())
                    .color(egui::Color32::from_rgb(120, 120, 120))
                    .style(egui_plot::LineStyle::dashed_loose()),
            );
            p.vline(egui_plot::VLine::new("shown", now).color(egui::Color32::from_rgb(200, 200, 80)));
            p.line(
                egui_plot::Line::new("update norm", egui_plot::PlotPoints::from(log.clone()))
                    .color(egui::Color32::from_rgb(90, 160, 240)),
            );
            p.points(
                egui_plot::Points::new("iterations", egui_plot::PlotPoints::from(log))
                    .radius(2.5)
                    .color(egui::Color32::from_rgb(90, 160, 240)),
            );
        });
    ui.label("Jacobian ratio |J_α x| / |x| by (7.6) per iteration (< 1: contracting)");
    let ratios: Vec<[f64; 2]> = res
        .jacobian_ratios
        .iter()
        .enumerate()
        .filter(|(_, x)| x.is_finite())
        .map(|(k, x)| [(k + 1) as f64, *x])
        .collect();
    egui_plot::Plot::new("restore-ratios")
        .height(130.0)
        .y_axis_min_width(34.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_double_click_reset(false)
        .include_x(0.0)
        .include_y(0.0)
        .include_y(1.2)
        .x_axis_formatter(|m, _| format!("{}", m.value.round() as i64))
        .show(ui, |p| {
            p.hline(
                egui_plot::HLine::new("1", 1.0)
                    .color(egui::Color32::from_rgb(200, 90, 80))
                    .style(egui_plot::LineStyle::dashed_loose()),
            );
            p.vline(egui_plot::VLine::new("shown", now).color(egui::Color32::from_rgb(200, 200, 80)));
            p.line(
                egui_plot::Line::new("ratio", egui_plot::PlotPoints::from(ratios.clone()))
                    .color(egui::Color32::from_rgb(240, 150, 60)),
            );
            p.points(
                egui_plot::Points::new("ratio points", egui_plot::PlotPoints::from(ratios))
                    .radius(2.5)
                    .color(egui::Color32::from_rgb(240, 150, 60)),
            );
        });
}

/// A row of Table 7.1: its label, the measure, whether it is a volume (else a length).
type MeasureRow = (&'static str, fn(&ShapeMeasures) -> f64, bool);

/// Table 7.1: the observed and the restored shape, and the flipped object predicted from each.
fn table_panel(ui: &mut egui::Ui, run: &RestoreRun) {
    let t = match &run.table {
        Ok(t) => t,
        Err(e) => {
            ui.small(format!("measures unavailable: {e}"));
            return;
        }
    };
    let ok = run.result.converged;
    let mm = |x: f64| format!("{:.3}", 1e3 * x);
    let cm3 = |x: f64| format!("{:.3}", 1e6 * x);
    let rows: [MeasureRow; 4] = [
        ("height (mm)", |m| m.height, false),
        ("top Ø (mm)", |m| m.top_diameter, false),
        ("bottom Ø (mm)", |m| m.bottom_diameter, false),
        ("volume (cm³)", |m| m.volume, true),
    ];
    // A face of a single node (a ball's top) has no diameter: a dash, not 0.
    let cell = |m: &ShapeMeasures, f: fn(&ShapeMeasures) -> f64, vol: bool| {
        if vol {
            cm3(f(m))
        } else if f(m) > 0.0 {
            mm(f(m))
        } else {
            "—".into()
        }
    };
    ui.label(egui::RichText::new("Shape (Table 7.1)").strong());
    egui::Grid::new("restore-shape")
        .num_columns(4)
        .striped(true)
        .show(ui, |ui| {
            ui.label("");
            ui.label("observed");
            ui.label("restored");
            ui.label("change");
            ui.end_row();
            for (name, f, vol) in rows {
                ui.label(name);
                ui.label(cell(&t.observed, f, vol));
                if ok {
                    ui.label(cell(&t.restored, f, vol));
                    ui.label(if f(&t.observed) > 0.0 {
                        format!("{:+.2} %", 100.0 * (f(&t.restored) / f(&t.observed) - 1.0))
                    } else {
                        "—".into()
                    });
                } else {
                    ui.label("—");
                    ui.label("—");
                }
                ui.end_row();
            }
        });
    ui.label(egui::RichText::new("Turned upside down, predicted").strong());
    let flipped = |r: &Result<FlippedShape, RestoreError>| match r {
        Ok(f) => Ok(f.measures),
        Err(e) => Err(e.to_string()),
    };
    let (a, b) = (
        flipped(&t.flipped_from_observed),
        if ok {
            flipped(&t.flipped_from_restored)
        } else {
            Err("the restoration did not converge".into())
        },
    );
    egui::Grid::new("restore-flipped")
        .num_columns(3)
        .striped(true)
        .show(ui, |ui| {
            ui.label("");
            ui.label("from observed");
            ui.label("from restored");
            ui.end_row();
            for (name, f, vol) in rows {
                ui.label(name);
                for side in [&a, &b] {
                    ui.label(match side {
                        Ok(m) => cell(m, f, vol),
                        Err(_) => "—".into(),
                    });
                }
                ui.end_row();
            }
        });
    match (&a, &b) {
        (Err(e), Err(f)) if e == f => {
            ui.small(format!("no flipped prediction: {e}"));
        }
        _ => {
            for (which, side) in [("observed", &a), ("restored", &b)] {
                if let Err(e) = side {
                    ui.small(format!("no flipped prediction from the {which} shape: {e}"));
                }
            }
        }
    }
    if let (Ok(a), Ok(b)) = (&a, &b) {
        ui.small(format!(
            "drawn beside the solid (true shape, ×{FLIPPED_SCALE} in size): turned over as predicted from the observed mesh (blue, left) and from the restored mesh (green, right)"
        ));
        ui.small(format!(
            "the restored model predicts the flipped height {:+.2} % from the observed one's",
            100.0 * (b.height / a.height - 1.0)
        ));
    }
}

/// The colour ramp as a bar (low values left).
fn color_bar(ui: &mut egui::Ui, width: f32) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(width, 10.0), egui::Sense::hover());
    let steps = 32;
    for k in 0..steps {
        let x0 = rect.left() + rect.width() * k as f32 / steps as f32;
        let x1 = rect.left() + rect.width() * (k + 1) as f32 / steps as f32;
        let c = ramp(k as f64 / (steps - 1) as f64);
        ui.painter().rect_filled(
            egui::Rect::from_min_max(egui::pos2(x0, rect.top()), egui::pos2(x1, rect.bottom())),
            0.0,
            egui::Color32::from_rgb((c[0] * 255.0) as u8, (c[1] * 255.0) as u8, (c[2] * 255.0) as u8),
        );
    }
}

/// Copies the rectangles [`panel`] kept in egui's memory into [`RestoreLayout`] (logical
/// window pixels; one frame late, like [`crate::app::ui::UiLayout`]).
pub(super) fn store_layout(
    mut contexts: bevy_egui::EguiContexts,
    window: Single<&Window, With<bevy::window::PrimaryWindow>>,
    bench: Res<Workbench>,
    mode: Option<Res<RestoreMode>>,
    state: Res<State<Mode>>,
    mut layout: ResMut<RestoreLayout>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let k = ctx.pixels_per_point() / window.scale_factor();
    let r: PanelRects = ctx.data(|d| d.get_temp(rects_id())).unwrap_or_default();
    let lg = |r: Option<egui::Rect>| r.map(|r| Rect::new(r.min.x * k, r.min.y * k, r.max.x * k, r.max.y * k));
    let on = mode.is_some();
    let next = RestoreLayout {
        play: lg(r.play).filter(|_| on),
        exit: lg(r.exit).filter(|_| on),
        anderson: lg(r.anderson).filter(|_| on),
        // The entry is drawn when no mode is on.
        start: lg(r.start).filter(|_| *state.get() == Mode::Solid && bench.solid.is_some()),
    };
    if *layout != next {
        *layout = next;
    }
    Ok(())
}
