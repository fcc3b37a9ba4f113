//! The 2D panels of the area-contact squeeze (Chapter 5) and of the planning mode (Chapter 8).

use bevy::prelude::*;
use bevy_egui::egui;

use super::widgets::fixed;
use crate::app::state::{Workbench, WorkbenchCommand};

/// The area-contact squeeze: outcome, event timeline (click to jump) and the force profile
/// along each fingertip at the current depth.
pub(super) fn area_panel(ui: &mut egui::Ui, bench: &Workbench, out: &mut MessageWriter<WorkbenchCommand>) {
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
pub(super) fn planning_panel(
    ui: &mut egui::Ui,
    bench: &Workbench,
    out: &mut MessageWriter<WorkbenchCommand>,
) {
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
