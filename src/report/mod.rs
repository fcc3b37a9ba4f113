//! Plots as PNG images, made headless with plotters (bitmap backend, embedded DejaVu Sans).

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::grasp::GraspMap;
use crate::mesh::TriMesh2d;

/// Errors of drawing a report.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReportError {
    /// The plotting backend failed (usually: the file cannot be written).
    #[error("cannot draw {}: {message}", path.display())]
    Draw {
        path: std::path::PathBuf,
        message: String,
    },
}

static FONT: OnceLock<bool> = OnceLock::new();

/// Registers the embedded font once (plotters draws no text without one).
fn ensure_font() {
    FONT.get_or_init(|| {
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../../assets/fonts/DejaVuSans.ttf"),
        )
        .is_ok()
    });
}

const BLUE_C: RGBColor = RGBColor(40, 90, 200);
const RED_C: RGBColor = RGBColor(215, 70, 60);
const SEG_A: RGBColor = RGBColor(20, 140, 60);
const SEG_B: RGBColor = RGBColor(200, 110, 0);

fn cell_edges(map: &GraspMap) -> Vec<f64> {
    let mut e = map.arc_length.clone();
    e.push(map.loop_length);
    e
}

/// Draws the grasp map (axes in arc length, Fig. 4.8) beside the object with the maximum
/// independent segments highlighted. With `second` (a map at a larger ρ), cells graspable at
/// both depths are blue and those graspable only at the first depth red (Fig. 4.9); otherwise
/// blue cells are ρ-squeeze grasps and red ones grasps only if the object were rigid (Fig. 4.6).
pub fn grasp_map_png(
    mesh: &TriMesh2d,
    map: &GraspMap,
    second: Option<&GraspMap>,
    path: &Path,
) -> Result<(), ReportError> {
    ensure_font();
    let err = |e: String| ReportError::Draw {
        path: path.to_path_buf(),
        message: e,
    };
    let root = BitMapBackend::new(path, (1400, 680)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (left, right) = root.split_horizontally(700);
    let l = map.loop_length;
    let title = match second {
        Some(s) => format!(
            "graspable: μ = {}, ρ = {} (blue: also ρ = {})",
            map.mu, map.rho, s.rho
        ),
        None => format!("graspable placements: μ = {}, ρ = {}", map.mu, map.rho),
    };
    let mut chart = ChartBuilder::on(&left)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..l, 0.0..l)
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("arc length of finger 1 (m)")
        .y_desc("arc length of finger 2 (m)")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    let edges = cell_edges(map);
    let m = map.len();
    let mut cells = Vec::new();
    for i in 0..m {
        for j in 0..m {
            let color = match second {
                Some(s) if map.graspable(i, j) && s.graspable(i, j) => Some(BLUE_C),
                Some(_) if map.graspable(i, j) => Some(RED_C),
                None if map.graspable(i, j) => Some(BLUE_C),
                None if map.rigid_graspable(i, j) => Some(RED_C),
                _ => None,
            };
            if let Some(c) = color {
                cells.push(Rectangle::new(
                    [(edges[i], edges[j]), (edges[i + 1], edges[j + 1])],
                    c.filled(),
                ));
            }
        }
    }
    chart.draw_series(cells).map_err(|e| err(e.to_string()))?;
    let segs = map.independent_segments();
    if let Some(s) = segs {
        // The rectangle may wrap around the loop: draw each unwrapped piece.
        let pieces = |start: usize, len: usize| -> Vec<(f64, f64)> {
            let end = start + len;
            if end <= m {
                vec![(edges[start], edges[end])]
            } else {
                vec![(edges[start], l), (0.0, edges[end - m])]
            }
        };
        for &(x0, x1) in &pieces(s.a.0, s.a_len) {
            for &(y0, y1) in &pieces(s.b.0, s.b_len) {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x0, y0), (x1, y1)],
                        BLACK.stroke_width(3),
                    )))
                    .map_err(|e| err(e.to_string()))?;
            }
        }
    }

    // The object with the independent segments.
    let (lo, hi) = mesh.bounding_box();
    let pad = 0.05 * (hi - lo).norm();
    let span = (hi.x - lo.x).max(hi.y - lo.y) / 2.0 + pad;
    let (cx, cy) = ((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0);
    let mut obj = ChartBuilder::on(&right)
        .caption("object and maximum independent segments", ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(cx - span..cx + span, cy - span..cy + span)
        .map_err(|e| err(e.to_string()))?;
    obj.configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    let v = mesh.vertices();
    for lp in mesh.loops() {
        let mut pts: Vec<(f64, f64)> = lp.nodes.iter().map(|&k| (v[k].x, v[k].y)).collect();
        pts.push(pts[0]);
        obj.draw_series(LineSeries::new(pts, BLACK.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?;
    }
    if let Some(s) = segs {
        for (start, len, color) in [(s.a.0, s.a_len, SEG_A), (s.b.0, s.b_len, SEG_B)] {
            let pts: Vec<(f64, f64)> = (0..len)
                .map(|k| {
                    let p = v[map.nodes[(start + k) % m]];
                    (p.x, p.y)
                })
                .collect();
            obj.draw_series(LineSeries::new(pts, color.stroke_width(6)))
                .map_err(|e| err(e.to_string()))?;
        }
    }
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}

/// Force profiles of an area-contact squeeze (Fig. 5.3): per finger, the contact force
/// magnitude per unit boundary length against the polar angle on the tip at the final depth,
/// and the moving finger's force against the squeeze depth.
pub fn area_profiles_png(r: &crate::contact::AreaSqueezeResult, path: &Path) -> Result<(), ReportError> {
    ensure_font();
    let err = |e: String| ReportError::Draw {
        path: path.to_path_buf(),
        message: e,
    };
    let root = BitMapBackend::new(path, (1500, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let panels = root.split_evenly((1, 3));
    let s = &r.final_state;
    for (k, f) in [1u8, 2].into_iter().enumerate() {
        let mut pts: Vec<(f64, f64)> = s
            .contacts
            .iter()
            .enumerate()
            .filter(|(_, c)| c.finger == f)
            .map(|(i, _)| (s.angles[i].to_degrees(), s.forces[i].norm()))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (x0, x1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
        let ymax = pts.iter().map(|p| p.1).fold(0.0, f64::max).max(1e-12);
        let (x0, x1) = if x1 > x0 {
            (x0 - 1.0, x1 + 1.0)
        } else {
            (x0 - 5.0, x0 + 5.0)
        };
        let mut chart = ChartBuilder::on(&panels[k])
            .caption(
                format!("finger {f}: nodal contact forces at d = {:.3e} m", s.depth),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, 0.0..1.1 * ymax)
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("polar angle on the fingertip (°)")
            .y_desc("|f| (N)")
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        chart
            .draw_series(LineSeries::new(pts.clone(), BLUE_C.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, BLUE_C.filled())))
            .map_err(|e| err(e.to_string()))?;
    }
    let dmax = r.history.last().map_or(1.0, |h| h.0).max(1e-12);
    let fmax = r.history.iter().map(|h| h.1).fold(0.0, f64::max).max(1e-12);
    let mut chart = ChartBuilder::on(&panels[2])
        .caption("moving finger force along its motion", ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..dmax, 0.0..1.1 * fmax)
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("squeeze depth (m)")
        .y_desc("force (N)")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    chart
        .draw_series(LineSeries::new(r.history.iter().copied(), RED_C.stroke_width(2)))
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}
