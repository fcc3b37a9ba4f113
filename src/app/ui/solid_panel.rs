//! The solid's panel: its size, material, support, placement, colours, clipping plane and
//! sag, and the rows of buttons for a file's unit, up axis and mesher.

use bevy::prelude::*;
use bevy_egui::egui;

use super::widgets::{UiLayout, color_bar, logical, magnitude_floor};
use crate::app::state::{Workbench, WorkbenchCommand};
use crate::app::view::Legend;
use crate::scene::{ClipPlane, ColorMode};

/// A solid file's unit and up axis (each change opens the file anew), a note with a button
/// when its size suggests another unit, and how it was set on the table.
fn placement_controls(
    ui: &mut egui::Ui,
    solid: &crate::app::solid_bench::SolidBench,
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
pub(super) fn solid_panel(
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
