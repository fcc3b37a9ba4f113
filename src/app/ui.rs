//! The egui side panel: file menu, statistics of the object, view toggles, errors.

use bevy::prelude::*;
use bevy::window::FileDragAndDrop;
use bevy_egui::{EguiContexts, egui};

use super::state::{Workbench, WorkbenchCommand};
use super::view::OrbitCamera;

fn side_panel(
    mut contexts: EguiContexts,
    bench: Res<Workbench>,
    mut orbit: ResMut<OrbitCamera>,
    mut out: MessageWriter<WorkbenchCommand>,
    mut camera: Single<&mut Camera, With<Camera3d>>,
    window: Single<&Window, With<bevy::window::PrimaryWindow>>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let mut root = egui::Ui::new(
        ctx.clone(),
        "root".into(),
        egui::UiBuilder::new()
            .layer_id(egui::LayerId::background())
            .max_rect(ctx.viewport_rect()),
    );
    let panel = egui::Panel::left("object")
        .default_size(260.0)
        .show(&mut root, |ui| {
            ui.heading("softgrasp");
            ui.horizontal(|ui| {
                if ui.button("Open…").clicked()
                    && let Some(path) = rfd::FileDialog::new()
                        .add_filter(
                            "meshes and outlines",
                            &["msh", "obj", "svg", "xy", "txt", "outline", "csv"],
                        )
                        .pick_file()
                {
                    out.write(WorkbenchCommand::Open(path));
                }
                if ui.button("Reset view").clicked() {
                    *orbit = OrbitCamera::framing(&bench.mesh);
                }
            });
            ui.separator();
            ui.label(egui::RichText::new(&bench.source).strong());
            let i = &bench.info;
            egui::Grid::new("stats")
                .num_columns(2)
                .striped(true)
                .show(ui, |ui| {
                    ui.label("nodes");
                    ui.label(i.nodes.to_string());
                    ui.end_row();
                    ui.label("triangles");
                    ui.label(i.triangles.to_string());
                    ui.end_row();
                    ui.label("boundary nodes");
                    ui.label(i.boundary_nodes.to_string());
                    ui.end_row();
                    ui.label("area");
                    ui.label(format!("{:.4e} m²", i.area));
                    ui.end_row();
                    ui.label("min / max angle");
                    ui.label(format!("{:.1}° / {:.1}°", i.min_angle_deg, i.max_angle_deg));
                    ui.end_row();
                    let [lo, hi] = i.bounding_box;
                    ui.label("size");
                    ui.label(format!("{:.4} × {:.4} m", hi[0] - lo[0], hi[1] - lo[1]));
                    ui.end_row();
                });
            ui.separator();
            for (k, l) in i.loops.iter().enumerate() {
                ui.label(format!(
                    "loop {k}: {} nodes, {:.4} m, {}",
                    l.nodes,
                    l.length,
                    if l.ccw { "outer" } else { "hole" }
                ));
            }
            ui.separator();
            let mut edges = bench.show_edges;
            if ui.checkbox(&mut edges, "mesh edges").changed() {
                out.write(WorkbenchCommand::SetShowEdges(edges));
            }
            if let Some(e) = &bench.error {
                ui.separator();
                ui.colored_label(egui::Color32::from_rgb(230, 80, 70), e);
                if ui.button("Dismiss").clicked() {
                    out.write(WorkbenchCommand::DismissError);
                }
            }
            ui.with_layout(egui::Layout::bottom_up(egui::Align::Min), |ui| {
                ui.small("drag: orbit · right-drag: pan · wheel: zoom · drop a file to open");
            });
        });
    // The 3D view fills the window right of the panel.
    let left = (panel.response.rect.width() * window.scale_factor()) as u32;
    let (w, h) = (window.physical_width(), window.physical_height());
    if left < w && h > 0 {
        camera.viewport = Some(bevy::camera::Viewport {
            physical_position: UVec2::new(left, 0),
            physical_size: UVec2::new(w - left, h),
            ..default()
        });
    }
    Ok(())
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
    app.add_systems(bevy_egui::EguiPrimaryContextPass, side_panel)
        .add_systems(Update, drop_files);
}
