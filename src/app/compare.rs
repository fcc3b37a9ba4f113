//! "Compare with a measurement" (issue 18): measured points of a deformed outline (CSV of
//! x,y per line, read by [`crate::io::read_points`]) aligned to the squeeze the workbench
//! shows by the similarity of Appendix A ([`compare_with_boundary`]: closest points, then
//! Gauss–Newton on the point-to-curve distances), drawn with their residual vectors, and the
//! ν fit of `softgrasp fit-material` ([`SqueezeFit::fit`]) run in the background.
//!
//! The shape compared with is the one drawn: the boundary of [`Workbench::mesh`] moved by
//! [`Workbench::displacement`] (true scale) at the current depth. The fit models that squeeze
//! as `fit-material` does: the pure squeeze of Chapter 4 with the scene's fingers at the
//! relative depth ρ · depth, point contacts, every boundary loop, the default
//! [`FitOptions`] (scale free, closest points, range [−0.9, 0.49], 95 % interval).
//!
//! A plugin of its own ([`plugin`]: the [`Compare`] resource and its systems, which act on the
//! workbench's measurement commands; [`view_plugin`]: the drawn residuals and the panel's
//! section). The workbench's state does not name it.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use bevy::prelude::*;
use bevy_egui::egui;
use nalgebra::{Point2, Vector2};

use super::files::FilePurpose;
use super::mode_panel::{ModePanel, ModePanels, PanelOut};
use super::modes::{Mode, ModeJobs};
use super::state::{Workbench, WorkbenchCommand, WorkbenchSystems};
use super::tasks::{BackgroundTask, JobError, flatten};
use crate::calibrate::{
    AlignOptions, BoundaryCurves, CalibrationError, Comparison, FitOptions, PoissonFit, SqueezeFit,
    compare_with_boundary,
};
use crate::io::PointSet;
use crate::scene::{FingerContact, MeasurementScene};

/// Where an aligned point's partner lies on the deformed boundary: between mesh nodes `a`
/// and `b` at the fraction `tau` (so the view can carry it onto the exaggerated drawing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Anchor {
    pub a: usize,
    pub b: usize,
    pub tau: f64,
}

/// The squeeze a fit was made for: the fingers and the relative depth ρ · depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SqueezeKey {
    pub fingers: [usize; 2],
    pub rho: f64,
}

/// A finished ν fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOutcome {
    pub fit: PoissonFit,
    /// The squeeze it models.
    pub squeeze: SqueezeKey,
    /// Wall time of the fit (s).
    pub seconds: f64,
}

/// The measurement on the bench, its alignment to the drawn shape and the ν fit.
#[derive(Resource, Debug, Default)]
pub struct Compare {
    /// The file the points came from.
    pub path: Option<PathBuf>,
    /// The measured points, in the file's frame and units.
    pub measured: Vec<Point2<f64>>,
    /// The alignment to the current shape (None until computed, or when it failed).
    pub comparison: Option<Arc<Comparison>>,
    /// Where each partner lies on the boundary (same order as the points).
    pub anchors: Vec<Anchor>,
    /// The largest residual length (model units).
    pub max_residual: f64,
    /// The last fit (kept when the squeeze changes; [`Self::fit_is_current`] says).
    pub fit: Option<Arc<FitOutcome>>,
    /// A note for the panel (a cancelled fit).
    pub note: Option<String>,
    /// The shape the alignment is for: (mesh revision, displacement).
    aligned_to: Option<(u64, Vec<f64>)>,
    /// The scene's measurement file last tried (not read again after an error).
    tried: Option<PathBuf>,
    task: Option<BackgroundTask<Result<FitOutcome, CalibrationError>>>,
    /// The alignment being computed (tens of ms: off the frame), with the shape it is for.
    align_task: Option<BackgroundTask<AlignJob>>,
    /// The object the measurement belongs to ([`Workbench::revision`]): a new one drops it.
    object: Option<u64>,
}

/// An alignment computed in the background: the shape (mesh revision, displacement) and the
/// result.
type AlignJob = (u64, Vec<f64>, Result<(Comparison, Vec<Anchor>), CalibrationError>);

/// True when no fit runs, the scene's measurement has been read and the alignment is up to
/// date with the drawn shape.
pub fn is_idle(bench: &Workbench, c: &Compare) -> bool {
    if bench.solid.is_some() {
        return true;
    }
    let read = bench
        .scene
        .measurement
        .as_ref()
        .is_none_or(|m| c.tried.as_ref() == Some(&m.points));
    read && c.task.is_none()
        && c.align_task.is_none()
        && (c.measured.is_empty()
            || c.aligned_to
                .as_ref()
                .is_some_and(|(r, u)| *r == bench.revision && *u == bench.displacement))
}

impl Compare {
    /// The running fit's progress in [0, 1].
    pub fn fit_progress(&self) -> Option<f64> {
        self.task.as_ref().map(|t| t.progress.fraction())
    }

    /// Stops a running fit (its result is dropped).
    pub fn cancel(&mut self) {
        if let Some(t) = self.task.take() {
            t.cancel();
            self.note = Some("ν fit cancelled".into());
        }
    }

    /// Drops the measurement and any fit.
    pub fn clear(&mut self) {
        if let Some(t) = self.task.take() {
            t.cancel();
        }
        // The object the bench shows stays: only the measurement goes.
        *self = Self {
            object: self.object,
            ..Self::default()
        };
    }

    /// Whether the fit was made for the squeeze now shown.
    pub fn fit_is_current(&self, bench: &Workbench) -> bool {
        fit_is_current(self.fit.as_deref(), bench)
    }
}

fn fit_is_current(fit: Option<&FitOutcome>, bench: &Workbench) -> bool {
    fit.is_some_and(|f| squeeze_key(bench).is_ok_and(|k| k == f.squeeze))
}

/// Reads measured points: a CSV of x,y per line (the reader of `fit-material --measured`).
pub fn read_measurement(path: &Path) -> Result<Vec<Point2<f64>>, String> {
    match crate::io::read_points(path) {
        Ok(PointSet::Planar(p)) => Ok(p),
        Ok(PointSet::Spatial(_)) => Err(format!(
            "{}: the workbench compares planar outlines; give x,y per line",
            path.display()
        )),
        Err(e) => Err(format!(
            "cannot read measured points from {}: {e}",
            path.display()
        )),
    }
}

/// The squeeze the fit models: the placed fingers at ρ · depth (point contacts, no planning).
pub fn squeeze_key(bench: &Workbench) -> Result<SqueezeKey, String> {
    if bench.planning.is_some() {
        return Err("the ν fit models the squeeze; leave the planning mode first".into());
    }
    if bench.scene.contact != FingerContact::Point {
        return Err(
            "the ν fit models point contacts (the squeeze of `fit-material`); switch the contact to point"
                .into(),
        );
    }
    let fingers = bench
        .placement()
        .ok_or("place both fingers first: the ν fit needs the squeeze")?;
    let rho = bench.scene.rho * bench.scene.depth;
    if !(rho > 0.0 && rho < 1.0) {
        return Err(format!(
            "the squeeze shown has depth ρ · depth = {rho}; move the depth slider above 0 to fit ν"
        ));
    }
    Ok(SqueezeKey { fingers, rho })
}

/// The fit options of the workbench: those of `softgrasp fit-material` without flags.
pub fn fit_options() -> FitOptions {
    FitOptions::default()
}

/// Loads measured points from `path` and aligns them at the next step; errors go to
/// [`Workbench::error`] and leave the current measurement.
pub fn load(bench: &mut Workbench, cmp: &mut Compare, path: &Path) {
    let checked = read_measurement(path).and_then(|points| {
        let min = crate::calibrate::align::min_points(&AlignOptions::default(), false);
        crate::calibrate::align::check_measured(&points, min)
            .map(|()| points)
            .map_err(|e| format!("{}: {e}", path.display()))
    });
    match checked {
        Ok(points) => {
            cmp.clear();
            cmp.tried = Some(path.to_path_buf());
            cmp.path = Some(path.to_path_buf());
            cmp.measured = points;
            let fit = bench
                .scene
                .measurement
                .as_ref()
                .is_some_and(|m| m.points == path && m.fit);
            bench.scene.measurement = Some(MeasurementScene {
                points: path.to_path_buf(),
                fit,
            });
            bench.error = None;
        }
        Err(e) => bench.error = Some(e),
    }
}

/// Loads the measurement a scene names once (and starts its fit when the scene asks).
fn open_scene_measurement(bench: &mut Workbench, cmp: &mut Compare) {
    let Some(m) = bench.scene.measurement.clone() else {
        return;
    };
    if cmp.tried.as_ref() == Some(&m.points) {
        return;
    }
    cmp.tried = Some(m.points.clone());
    load(bench, cmp, &m.points);
    if m.fit && cmp.path.as_ref() == Some(&m.points) {
        start_fit(bench, cmp);
    }
}

/// Drops the measurement (and the scene's reference to it).
pub fn clear(bench: &mut Workbench, cmp: &mut Compare) {
    cmp.clear();
    bench.scene.measurement = None;
}

/// Starts the ν fit of the measurement to the squeeze shown, in the background.
pub fn start_fit(bench: &mut Workbench, cmp: &mut Compare) {
    if cmp.measured.is_empty() {
        bench.error = Some("load measured points first (Compare with a measurement)".into());
        return;
    }
    let key = match squeeze_key(bench) {
        Ok(k) => k,
        Err(e) => {
            bench.error = Some(e);
            return;
        }
    };
    if let Some(t) = cmp.task.take() {
        t.cancel();
    }
    cmp.note = None;
    let (mesh, thickness) = (bench.mesh.clone(), bench.scene.material.thickness);
    let measured = cmp.measured.clone();
    let label = format!(
        "fitting ν to {} measured points (ρ · depth = {:.4})",
        measured.len(),
        key.rho
    );
    cmp.task = Some(BackgroundTask::spawn(label, move |p| {
        let start = Instant::now();
        let [still, moving] = key.fingers;
        let mut model = SqueezeFit::new(mesh, still, moving, key.rho, thickness)?;
        let fit = model.fit(&measured, &fit_options(), Some(p))?;
        Ok(FitOutcome {
            fit,
            squeeze: key,
            seconds: start.elapsed().as_secs_f64(),
        })
    }));
}

/// Puts the fitted ν into the scene's material (the engine is prepared again).
pub fn apply_fitted(bench: &mut Workbench, cmp: &Compare) {
    let Some(nu) = cmp.fit.as_ref().map(|f| f.fit.poisson) else {
        bench.error = Some("no fitted ν to apply: run Fit ν first".into());
        return;
    };
    let mut m = bench.scene.material;
    m.poisson = nu;
    bench.apply(&WorkbenchCommand::SetMaterial(m));
}

/// Collects a finished fit and re-aligns the measurement when the drawn shape changed.
pub fn step(bench: &mut Workbench, cmp: &mut Compare) {
    if bench.solid.is_some() {
        return;
    }
    open_scene_measurement(bench, cmp);
    if let Some(t) = cmp.task.as_mut()
        && let Some(r) = t.poll()
    {
        cmp.task = None;
        match flatten(r) {
            Ok(f) => cmp.fit = Some(Arc::new(f)),
            Err(JobError::Failed(CalibrationError::Cancelled)) => cmp.note = Some("ν fit cancelled".into()),
            Err(e) => bench.error = Some(format!("ν fit failed: {e}")),
        }
    }
    if let Some(t) = cmp.align_task.as_mut()
        && let Some(done) = t.poll()
    {
        cmp.align_task = None;
        let (revision, u, r) = match done {
            Ok(d) => d,
            Err(e) => {
                bench.error = Some(format!("aligning the measurement failed: {e}"));
                return;
            }
        };
        cmp.aligned_to = Some((revision, u));
        match r {
            Ok((c, anchors)) => {
                cmp.max_residual = c.residuals.iter().map(|r| r.norm()).fold(0.0, f64::max);
                cmp.anchors = anchors;
                cmp.comparison = Some(Arc::new(c));
            }
            Err(e) => {
                cmp.comparison = None;
                cmp.anchors.clear();
                bench.error = Some(format!("cannot align the measured points: {e}"));
            }
        }
    }
    if cmp.measured.is_empty() || cmp.align_task.is_some() {
        return;
    }
    let current = cmp
        .aligned_to
        .as_ref()
        .is_some_and(|(r, u)| *r == bench.revision && *u == bench.displacement);
    if current {
        return;
    }
    // The shape changed: align again in the background (the last alignment stays drawn).
    let (mesh, u, measured) = (
        bench.mesh.clone(),
        bench.displacement.clone(),
        cmp.measured.clone(),
    );
    let revision = bench.revision;
    cmp.align_task = Some(BackgroundTask::spawn("aligning the measurement", move |_p| {
        let r = align_to_shape(&mesh, &u, &measured);
        (revision, u, r)
    }));
}

/// Aligns `measured` to the boundary of `mesh` moved by `displacement` (the rest shape when
/// it is empty) with the default [`AlignOptions`], and locates each partner between nodes.
pub fn align_to_shape(
    mesh: &crate::mesh::TriMesh2d,
    displacement: &[f64],
    measured: &[Point2<f64>],
) -> Result<(Comparison, Vec<Anchor>), CalibrationError> {
    let rest;
    let u = if displacement.len() == 2 * mesh.num_vertices() {
        displacement
    } else {
        rest = vec![0.0; 2 * mesh.num_vertices()];
        &rest
    };
    let curves = BoundaryCurves::deformed(mesh, u, false)?;
    let c = compare_with_boundary(measured, &curves, &AlignOptions::default())?;
    // The curves' points are every loop's nodes in order; segment k runs from point k to the
    // next point of its loop.
    let nodes: Vec<usize> = mesh
        .loops()
        .iter()
        .flat_map(|l| l.nodes.iter().copied())
        .collect();
    let mut next = vec![0; nodes.len()];
    let mut base = 0;
    for l in mesh.loops() {
        let m = l.len();
        for k in 0..m {
            next[base + k] = base + (k + 1) % m;
        }
        base += m;
    }
    let anchors = c
        .partners
        .iter()
        .map(|p| {
            let f = curves.foot(*p);
            Anchor {
                a: nodes[f.segment],
                b: nodes[next[f.segment]],
                tau: f.tau,
            }
        })
        .collect();
    Ok((c, anchors))
}

/// The drawn length of residuals as a multiple of their true length: a round number (1, 2 or
/// 5 × 10ᵏ, at least 1) that draws the largest residual at about 5 % of the object's size.
pub fn residual_magnification(max_residual: f64, size: f64) -> f64 {
    if !(max_residual > 0.0 && size > 0.0) {
        return 1.0;
    }
    let want = 0.05 * size / max_residual;
    if want <= 1.0 {
        return 1.0;
    }
    let e = want.log10().floor();
    let base = 10f64.powf(e);
    let m = want / base;
    let nice = if m >= 5.0 {
        5.0
    } else if m >= 2.0 {
        2.0
    } else {
        1.0
    };
    nice * base
}

/// Measured points (magenta) and their residual vectors to the model boundary (white), on the
/// drawn (possibly exaggerated) shape; residuals magnified by [`residual_magnification`].
fn draw(bench: Res<Workbench>, cmp: Res<Compare>, mut gizmos: Gizmos) {
    if bench.solid.is_some() || bench.planning.is_some() {
        return;
    }
    let Some(c) = &cmp.comparison else {
        return;
    };
    let mesh = &bench.mesh;
    let n = mesh.num_vertices();
    let u = &bench.displacement;
    let has_u = u.len() == 2 * n;
    let s = bench.scene.view.deformation_scale;
    let size = crate::draw::plate_size(mesh);
    let z = crate::draw::overlay_z(mesh) + 0.002 * size;
    let k = residual_magnification(cmp.max_residual, f64::from(size));
    let disp = |i: usize| {
        if has_u && i < n {
            Vector2::new(u[2 * i], u[2 * i + 1])
        } else {
            Vector2::zeros()
        }
    };
    let at = |p: Point2<f64>| Vec3::new(p.x as f32, p.y as f32, z);
    let point_color = Color::srgb(1.0, 0.2, 0.85);
    let residual_color = Color::srgb(0.95, 0.95, 0.95);
    for ((partner, r), anchor) in c.partners.iter().zip(&c.residuals).zip(&cmp.anchors) {
        // The partner on the drawn shape: rest + s u = (rest + u) + (s − 1) u.
        let ui = disp(anchor.a) * (1.0 - anchor.tau) + disp(anchor.b) * anchor.tau;
        let drawn_partner = partner + ui * (s - 1.0);
        let drawn_point = drawn_partner - r * k;
        gizmos.line(at(drawn_point), at(drawn_partner), residual_color);
        gizmos.circle(
            Isometry3d::from_translation(at(drawn_point)),
            0.0025 * size,
            point_color,
        );
    }
}

/// What the panel's section shows of the comparison (refreshed every frame).
struct ComparePanel {
    path: Option<PathBuf>,
    measured: usize,
    comparison: Option<Arc<Comparison>>,
    max_residual: f64,
    fit: Option<Arc<FitOutcome>>,
    progress: Option<f64>,
    note: Option<String>,
}

impl ModePanel for ComparePanel {
    fn controls(&self, ui: &mut egui::Ui, bench: &Workbench, out: &mut PanelOut) {
        panel(self, ui, bench, out);
    }
}

/// Puts the section's snapshot into [`ModePanels`] (the 2D panel draws it).
fn publish(cmp: Res<Compare>, mut panels: ResMut<ModePanels>) {
    let section = ComparePanel {
        path: cmp.path.clone(),
        measured: cmp.measured.len(),
        comparison: cmp.comparison.clone(),
        max_residual: cmp.max_residual,
        fit: cmp.fit.clone(),
        progress: cmp.fit_progress(),
        note: cmp.note.clone(),
    };
    panels.set_section(Mode::Plate, "compare", Arc::new(section));
}

/// The "Compare with a measurement" section of the 2D panel.
fn panel(cmp: &ComparePanel, ui: &mut egui::Ui, bench: &Workbench, out: &mut PanelOut) {
    ui.label(egui::RichText::new("Compare with a measurement").strong());
    ui.horizontal(|ui| {
        if ui
            .add_enabled(!out.dialogs_open, egui::Button::new("Load measured points…"))
            .on_hover_text("a CSV of x,y per line, in any frame and units (as fit-material --measured)")
            .clicked()
        {
            out.file_dialog = Some(FilePurpose::Measurement);
        }
        if cmp.measured > 0 && ui.button("Clear").clicked() {
            out.send(WorkbenchCommand::ClearMeasurement);
        }
    });
    let Some(path) = &cmp.path else {
        ui.small("aligns measured outline points to the squeeze shown (Appendix A) and fits ν");
        return;
    };
    let name = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    ui.label(format!("{name}: {} points", cmp.measured));
    let nu = bench.scene.material.poisson;
    match &cmp.comparison {
        Some(c) => {
            let t = &c.transform;
            ui.label(
                egui::RichText::new(format!(
                    "RMS {:.2e} m, max {:.2e} m at ν = {nu:.3}",
                    c.rms, cmp.max_residual
                ))
                .color(egui::Color32::from_rgb(255, 120, 230)),
            );
            ui.small(format!(
                "aligned by s = {:.5e}, θ = {:.3}°, t = ({:.4}, {:.4}) m",
                t.scale,
                t.angle().to_degrees(),
                t.translation.x,
                t.translation.y
            ));
            let k = residual_magnification(cmp.max_residual, f64::from(crate::draw::plate_size(&bench.mesh)));
            ui.small(format!(
                "magenta: measured points; white: residuals to the model, drawn ×{k}"
            ));
        }
        None => {
            ui.label("aligning…");
        }
    }
    let nu_fit = cmp.fit.as_ref().map(|f| f.fit.poisson);
    ui.horizontal(|ui| {
        let running = cmp.progress;
        if ui
            .add_enabled(running.is_none(), egui::Button::new("Fit ν"))
            .on_hover_text("the ν whose squeeze matches the points best (as fit-material), in the background")
            .clicked()
        {
            out.send(WorkbenchCommand::FitPoisson);
        }
        if let Some(frac) = running {
            ui.add(
                egui::ProgressBar::new(frac as f32)
                    .desired_width(110.0)
                    .animate(true),
            );
            if ui.button("Cancel").clicked() {
                out.send(WorkbenchCommand::CancelTasks);
            }
        } else if let Some(fitted) = nu_fit
            && ui
                .add_enabled(
                    (fitted - nu).abs() > 1e-12,
                    egui::Button::new(format!("Apply ν = {fitted:.4}")),
                )
                .on_hover_text("put the fitted ν into the material (the squeeze is solved again)")
                .clicked()
        {
            out.send(WorkbenchCommand::ApplyFittedPoisson);
        }
    });
    if let Some(note) = &cmp.note {
        ui.small(note.as_str());
    }
    let Some(f) = &cmp.fit else {
        return;
    };
    let r = &f.fit;
    ui.label(
        egui::RichText::new(format!(
            "fitted ν = {:.4}, {:.0} % interval [{:.4}, {:.4}]",
            r.poisson,
            100.0 * r.confidence,
            r.interval[0],
            r.interval[1]
        ))
        .strong(),
    );
    // No wall time in the panel (screenshots are compared pixel by pixel): on hover.
    ui.small(format!(
        "RMS {:.3e} m at the fit, noise σ̂ = {:.2e} m, {} evaluations{}",
        r.rms,
        r.sigma,
        r.evaluations,
        if r.at_bound {
            "; at the end of the range"
        } else {
            ""
        }
    ))
    .on_hover_text(format!("the fit took {:.2} s", f.seconds));
    if !fit_is_current(cmp.fit.as_deref(), bench) {
        ui.small("(fitted for another squeeze: fit again)");
    }
    let curve: Vec<[f64; 2]> = r.curve.iter().map(|c| [c.poisson, 1e6 * c.rms]).collect();
    let pink = egui::Color32::from_rgb(255, 120, 230);
    let blue = egui::Color32::from_rgb(120, 200, 255);
    egui_plot::Plot::new("rms_of_nu")
        .height(115.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .include_y(0.0)
        .x_axis_label("ν")
        .y_axis_label("RMS (µm)")
        .show(ui, |p| {
            p.line(egui_plot::Line::new(
                "RMS(ν)",
                egui_plot::PlotPoints::from(curve.clone()),
            ));
            p.points(egui_plot::Points::new("evaluations", egui_plot::PlotPoints::from(curve)).radius(1.5));
            for x in r.interval {
                p.vline(
                    egui_plot::VLine::new("interval", x)
                        .color(egui::Color32::from_rgb(170, 170, 170))
                        .style(egui_plot::LineStyle::dashed_loose()),
                );
            }
            p.vline(egui_plot::VLine::new("model ν", nu).color(blue));
            p.vline(egui_plot::VLine::new("fitted ν", r.poisson).color(pink));
        });
    ui.horizontal_wrapped(|ui| {
        ui.spacing_mut().item_spacing.x = 4.0;
        ui.small("RMS after alignment per ν;");
        ui.small(egui::RichText::new("fitted ν").color(pink));
        ui.small("(dashed: interval),");
        ui.small(egui::RichText::new("model ν").color(blue));
    });
}

/// The workbench's measurement commands (Load, Clear, Fit ν, Apply) and its Cancel.
fn apply_commands(
    mut commands: MessageReader<WorkbenchCommand>,
    mut bench: ResMut<Workbench>,
    mut cmp: ResMut<Compare>,
) {
    for c in commands.read() {
        match c {
            WorkbenchCommand::LoadMeasurement(path) => load(&mut bench, &mut cmp, path),
            WorkbenchCommand::ClearMeasurement => clear(&mut bench, &mut cmp),
            WorkbenchCommand::FitPoisson => start_fit(&mut bench, &mut cmp),
            WorkbenchCommand::ApplyFittedPoisson => apply_fitted(&mut bench, &cmp),
            WorkbenchCommand::CancelTasks => cmp.cancel(),
            _ => {}
        }
    }
}

/// Drops the measurement of an object that left the bench, steps the comparison and reports
/// its work in [`ModeJobs`].
fn update(mut bench: ResMut<Workbench>, mut cmp: ResMut<Compare>, mut jobs: ResMut<ModeJobs>) {
    if cmp.object != Some(bench.revision) {
        cmp.clear();
        cmp.object = Some(bench.revision);
    }
    step(&mut bench, &mut cmp);
    // The fit's progress is drawn in the section itself, not in the list of tasks.
    jobs.set("comparison", Vec::new(), is_idle(&bench, &cmp));
}

/// The comparison's state and systems (headless: no drawing).
pub fn plugin(app: &mut App) {
    app.init_resource::<Compare>()
        .add_systems(Update, (apply_commands, update).chain().after(WorkbenchSystems));
}

/// The drawn measured points and residuals, and the 2D panel's section.
pub fn view_plugin(app: &mut App) {
    app.init_resource::<ModePanels>()
        .add_systems(Update, (draw, publish).after(update));
}
