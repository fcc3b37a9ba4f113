//! Plots as PNG images, made headless with plotters (bitmap backend, embedded DejaVu Sans);
//! raster images for snapshot tests and animated GIFs ([`raster`]).

pub mod raster;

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

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A square frame around points: centre and half-width `scale` × the larger extent (at least
/// a nanometre, so a single point still gets a frame).
fn square_frame(pts: impl IntoIterator<Item = (f64, f64)>, scale: f64) -> (f64, f64, f64) {
    let (x0, x1, y0, y1) = pts.into_iter().fold(
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY),
        |(a, b, c, d), p| (a.min(p.0), b.max(p.0), c.min(p.1), d.max(p.1)),
    );
    let half = scale * (x1 - x0).max(y1 - y0).max(1e-9);
    (0.5 * (x0 + x1), 0.5 * (y0 + y1), half)
}

/// A planner's raw path (red) and shortened path (blue) with their way-points.
fn draw_paths(chart: &mut Chart<'_, '_>, raw: &[(f64, f64)], short: &[(f64, f64)]) -> Result<(), String> {
    for (pts, c, w) in [(raw, RED_C, 2), (short, BLUE_C, 3)] {
        chart
            .draw_series(LineSeries::new(pts.to_vec(), c.stroke_width(w)))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(pts.iter().map(|&q| Circle::new(q, 4, c.filled())))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// A chart with a caption and labelled axes (`grid` draws the mesh lines).
fn axes<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
    caption: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    labels: (&str, &str),
    grid: bool,
) -> Result<Chart<'a, 'b>, String> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(62)
        .build_cartesian_2d(x, y)
        .map_err(|e| e.to_string())?;
    let mut mesh = chart.configure_mesh();
    if !grid {
        mesh.disable_mesh();
    }
    mesh.x_desc(labels.0)
        .y_desc(labels.1)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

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
    let mut chart = axes(
        &left,
        &title,
        0.0..l,
        0.0..l,
        ("arc length of finger 1 (m)", "arc length of finger 2 (m)"),
        false,
    )
    .map_err(err)?;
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
    let mut obj = axes(
        &right,
        "object and maximum independent segments",
        cx - span..cx + span,
        cy - span..cy + span,
        ("x (m)", "y (m)"),
        false,
    )
    .map_err(err)?;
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

/// Force and sliding profiles of an area-contact squeeze as one PNG: for each finger the
/// force density over arc length along the contact and the force direction (Fig. 5.3) at the
/// event depths and the final depth, then the sliding distance of every node that slid against
/// the squeeze depth (Fig. 5.5), and the moving finger's force against depth.
pub fn area_profiles_png(
    mesh: &TriMesh2d,
    radius: f64,
    r: &crate::contact2d::AreaSqueezeResult,
    path: &Path,
) -> Result<(), ReportError> {
    use std::collections::BTreeMap;
    ensure_font();
    let err = |e: String| ReportError::Draw {
        path: path.to_path_buf(),
        message: e,
    };
    // Boundary length attributed to each boundary node (half of each adjacent edge) and arc length.
    let v = mesh.vertices();
    let mut share = vec![0.0; mesh.num_vertices()];
    let mut arc = vec![0.0; mesh.num_vertices()];
    for l in mesh.loops() {
        for (i, &k) in l.nodes.iter().enumerate() {
            let (a, b) = l.neighbours(i);
            share[k] = 0.5 * ((v[k] - v[a]).norm() + (v[b] - v[k]).norm());
            arc[k] = l.arc_length[i];
        }
    }
    // Snapshots: every tenth of the final depth (the last recorded state at or below it).
    let dmax = r.final_state.depth.max(1e-300);
    let snaps: Vec<&crate::contact2d::AreaState> =
        (1..=5).map(|k| r.state_at(dmax * k as f64 / 5.0)).collect();
    let colors = [
        RGBColor(200, 200, 240),
        RGBColor(150, 160, 230),
        RGBColor(100, 120, 220),
        RGBColor(60, 80, 200),
        RGBColor(20, 30, 150),
    ];
    let root = BitMapBackend::new(path, (1600, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let cells = root.split_evenly((2, 3));
    for (col, f) in [1u8, 2].into_iter().enumerate() {
        let profile = |s: &crate::contact2d::AreaState, what: usize| -> Vec<(f64, f64)> {
            let mut p: Vec<(f64, f64)> = s
                .contacts
                .iter()
                .enumerate()
                .filter(|(_, c)| c.finger == f)
                .map(|(i, c)| {
                    let y = if what == 0 {
                        s.forces[i].norm() / share[c.node].max(1e-300)
                    } else {
                        s.forces[i].y.atan2(s.forces[i].x).to_degrees()
                    };
                    (arc[c.node], y)
                })
                .collect();
            p.sort_by(|a, b| a.0.total_cmp(&b.0));
            p
        };
        for (row, (what, ylabel)) in [(0usize, "force density (N/m)"), (1, "force direction (°)")]
            .into_iter()
            .enumerate()
        {
            let all: Vec<(f64, f64)> = snaps.iter().flat_map(|s| profile(s, what)).collect();
            if all.is_empty() {
                continue;
            }
            let (x0, x1) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.0), b.max(p.0))
            });
            let (y0, y1) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
            let pad = |a: f64, b: f64| {
                if b > a {
                    (a - 0.05 * (b - a), b + 0.05 * (b - a))
                } else {
                    (a - 1.0, b + 1.0)
                }
            };
            let ((x0, x1), (y0, y1)) = (pad(x0, x1), pad(if what == 0 { 0.0 } else { y0 }, y1));
            let mut chart = axes(
                &cells[row * 3 + col],
                &format!("finger {f}: {ylabel}"),
                x0..x1,
                y0..y1,
                ("arc length along the boundary (m)", ylabel),
                true,
            )
            .map_err(err)?;
            for (s, c) in snaps.iter().zip(colors) {
                let p = profile(s, what);
                chart
                    .draw_series(LineSeries::new(p.clone(), c.stroke_width(2)))
                    .map_err(|e| err(e.to_string()))?
                    .label(format!("d = {:.2e} m", s.depth))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)));
                chart
                    .draw_series(p.iter().map(|&q| Circle::new(q, 3, c.filled())))
                    .map_err(|e| err(e.to_string()))?;
            }
            if row == 0 {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 12))
                    .draw()
                    .map_err(|e| err(e.to_string()))?;
            }
        }
    }
    // Sliding distance r·|θ_local − θ_local at first contact| of every node that ever slid.
    let mut first: BTreeMap<usize, f64> = BTreeMap::new();
    let mut slid: BTreeMap<usize, Vec<(f64, f64)>> = BTreeMap::new();
    for s in &r.states {
        for (i, c) in s.contacts.iter().enumerate() {
            let local = s.angles[i] - s.alpha[(c.finger - 1) as usize];
            let f0 = *first.entry(c.node).or_insert(local);
            if matches!(c.mode, crate::contact2d::Mode::Slip { .. }) || slid.contains_key(&c.node) {
                slid.entry(c.node)
                    .or_default()
                    .push((s.depth, radius * (local - f0).abs()));
            }
        }
    }
    let smax = slid
        .values()
        .flatten()
        .map(|p| p.1)
        .fold(0.0, f64::max)
        .max(1e-12);
    let mut chart = axes(
        &cells[2],
        &format!("sliding distance ({} nodes slid)", slid.len()),
        0.0..dmax,
        0.0..1.1 * smax,
        ("squeeze depth (m)", "distance slid on the tip (m)"),
        true,
    )
    .map_err(err)?;
    for pts in slid.values() {
        chart
            .draw_series(LineSeries::new(pts.clone(), SEG_B.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?;
    }
    let fmax = r.history.iter().map(|h| h.1).fold(0.0, f64::max).max(1e-12);
    let mut chart = axes(
        &cells[5],
        "moving finger force along its motion",
        0.0..dmax,
        0.0..1.1 * fmax,
        ("squeeze depth (m)", "force (N)"),
        true,
    )
    .map_err(err)?;
    chart
        .draw_series(LineSeries::new(r.history.iter().copied(), RED_C.stroke_width(2)))
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}

/// Fig. 8.1/8.2 in one image: the ring at rest (sagged), at the path's lowest point and lifted,
/// with the finger forces; then each finger's trajectory in the plane — tree edges (grey), the
/// RRT path (red) and the shortened path (blue).
pub fn plan_png(
    lift: &crate::plan::RingLift,
    plan: &crate::plan::RingPlan,
    path: &Path,
) -> Result<(), ReportError> {
    use nalgebra::{Point2, Vector2, Vector4};
    ensure_font();
    let err = |e: String| ReportError::Draw {
        path: path.to_path_buf(),
        message: e,
    };
    let ring = &lift.ring;
    let shape = |psi: &Vector4<f64>| -> Vec<(f64, f64)> {
        let u = lift.setup.displacement(psi);
        let mut pts: Vec<(f64, f64)> = ring
            .nodes()
            .iter()
            .enumerate()
            .map(|(k, p)| (p.x + u[2 * k], p.y + u[2 * k + 1]))
            .collect();
        pts.push(pts[0]);
        pts
    };
    let [_, _, p3, p4] = lift.setup.nodes;
    let rest = lift.setup.displacement(&Vector4::zeros());
    let finger_rest = [p3, p4].map(|k| {
        Point2::new(
            ring.nodes()[k].x + rest[2 * k],
            ring.nodes()[k].y + rest[2 * k + 1],
        )
    });
    let finger_at = |psi: &Vector4<f64>, i: usize| -> (f64, f64) {
        (finger_rest[i].x + psi[2 * i], finger_rest[i].y + psi[2 * i + 1])
    };
    // The first intermediate way-point of the shortened path (Fig. 8.1(c)).
    let lowest = if plan.path.len() > 2 {
        plan.path[1]
    } else {
        plan.goal.psi * 0.5
    };
    let root = BitMapBackend::new(path, (1800, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let cells = root.split_evenly((1, 3));
    // Shapes.
    let all: Vec<(f64, f64)> = [Vector4::zeros(), lowest, plan.goal.psi]
        .iter()
        .flat_map(shape)
        .collect();
    let (cx, cy, half) = square_frame(all.iter().copied(), 0.58);
    let mut chart = axes(
        &cells[0],
        "ring: at rest (grey), at a way-point (orange), lifted (blue)",
        cx - half..cx + half,
        cy - half..cy + half,
        ("x (m)", "y (m)"),
        false,
    )
    .map_err(err)?;
    let table_y = ring.nodes()[lift.setup.nodes[0]].y;
    chart
        .draw_series(LineSeries::new(
            vec![(cx - half, table_y), (cx + half, table_y)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| err(e.to_string()))?;
    let colours = [RGBColor(150, 150, 150), SEG_B, BLUE_C];
    for (psi, c) in [Vector4::zeros(), lowest, plan.goal.psi].iter().zip(colours) {
        chart
            .draw_series(LineSeries::new(shape(psi), c.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?;
        // Finger forces as arrows (the largest force of the three states: a fifth of the frame).
        let f = lift.finger_forces(psi);
        let fmax = [Vector4::zeros(), lowest, plan.goal.psi]
            .iter()
            .flat_map(|p| lift.finger_forces(p))
            .map(|v| v.norm())
            .fold(1e-300, f64::max);
        for (i, fi) in f.iter().enumerate() {
            let a = finger_at(psi, i);
            let v: Vector2<f64> = fi * (0.2 * half / fmax);
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![a, (a.0 + v.x, a.1 + v.y)],
                    RED_C.stroke_width(3),
                )))
                .map_err(|e| err(e.to_string()))?;
        }
    }
    // Finger trajectories.
    for i in 0..2 {
        let pts: Vec<(f64, f64)> = plan
            .trees
            .iter()
            .flatten()
            .map(|(p, _)| finger_at(p, i))
            .chain(plan.raw_path.iter().map(|p| finger_at(p, i)))
            .collect();
        let (cx, cy, half) = square_frame(pts.iter().copied(), 0.55);
        let mut chart = axes(
            &cells[1 + i],
            &format!(
                "finger {} (p{}): tree, RRT path ({} points, red), shortened ({}, blue)",
                i + 1,
                i + 3,
                plan.raw_path.len(),
                plan.path.len()
            ),
            cx - half..cx + half,
            cy - half..cy + half,
            ("x (m)", "y (m)"),
            true,
        )
        .map_err(err)?;
        for tree in &plan.trees {
            chart
                .draw_series(tree.iter().filter_map(|(p, parent)| {
                    parent.map(|k| {
                        PathElement::new(
                            vec![finger_at(p, i), finger_at(&tree[k].0, i)],
                            RGBColor(190, 190, 190),
                        )
                    })
                }))
                .map_err(|e| err(e.to_string()))?;
        }
        let raw: Vec<(f64, f64)> = plan.raw_path.iter().map(|p| finger_at(p, i)).collect();
        let short: Vec<(f64, f64)> = plan.path.iter().map(|p| finger_at(p, i)).collect();
        draw_paths(&mut chart, &raw, &short).map_err(err)?;
    }
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}

/// §8.3 plan of a solid: the object gripped at the start and lifted at the goal (boundary,
/// table, contact forces), and the (s, l) plane with the trees, the RRT path, the shortened path
/// and the lift line f_low = 0.
pub fn solid_plan_png(
    problem: &crate::plan::SolidProblem,
    plan: &crate::plan::SolidPlan,
    path: &Path,
) -> Result<(), ReportError> {
    use nalgebra::Vector2;
    ensure_font();
    let err = |e: String| ReportError::Draw {
        path: path.to_path_buf(),
        message: e,
    };
    let lift = &plan.lift;
    let mesh = &problem.mesh;
    let v = mesh.vertices();
    let root = BitMapBackend::new(path, (1500, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (left, right) = root.split_horizontally(750);
    let outline = |phi: &Vector2<f64>| -> Vec<Vec<(f64, f64)>> {
        let u = lift.displacement(phi);
        mesh.loops()
            .iter()
            .map(|l| {
                let mut pts: Vec<(f64, f64)> = l
                    .nodes
                    .iter()
                    .map(|&k| (v[k].x + u[2 * k], v[k].y + u[2 * k + 1]))
                    .collect();
                pts.push(pts[0]);
                pts
            })
            .collect()
    };
    let (cx, cy, half) = square_frame(v.iter().map(|p| (p.x, p.y)), 0.65);
    let mut chart = axes(
        &left,
        "gripped on the table (grey) and lifted (blue); contact forces in red",
        cx - half..cx + half,
        cy - half..cy + half,
        ("x (m)", "y (m)"),
        false,
    )
    .map_err(err)?;
    let table = v[lift.low].y;
    chart
        .draw_series(LineSeries::new(
            vec![(cx - half, table), (cx + half, table)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| err(e.to_string()))?;
    for (phi, c) in [(Vector2::zeros(), RGBColor(150, 150, 150)), (plan.goal, BLUE_C)] {
        for l in outline(&phi) {
            chart
                .draw_series(LineSeries::new(l, c.stroke_width(2)))
                .map_err(|e| err(e.to_string()))?;
        }
    }
    let (forces, _) = lift.forces(&plan.goal);
    let u = lift.displacement(&plan.goal);
    let fmax = forces.iter().map(|f| f.norm()).fold(1e-300, f64::max);
    for (&(k, _), f) in lift.contacts.iter().zip(&forces) {
        let a = (v[k].x + u[2 * k], v[k].y + u[2 * k + 1]);
        let d = f * (0.15 * half / fmax);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![a, (a.0 + d.x, a.1 + d.y)],
                RED_C.stroke_width(2),
            )))
            .map_err(|e| err(e.to_string()))?;
    }
    // The (s, l) plane.
    let pts: Vec<(f64, f64)> = plan
        .trees
        .iter()
        .flat_map(|t| t.nodes.iter().map(|q| (q[0], q[1])))
        .chain([(0.0, 0.0), (plan.goal.x, plan.goal.y)])
        .collect();
    let (cx, cy, half) = square_frame(pts.iter().copied(), 0.6);
    let mut chart = axes(
        &right,
        &format!(
            "state space (s, l): RRT path {} points (red), shortened {} (blue)",
            plan.raw_path.len(),
            plan.path.len()
        ),
        cx - half..cx + half,
        cy - half..cy + half,
        ("squeeze s (m)", "lift l (m)"),
        true,
    )
    .map_err(err)?;
    // Lift line f_low(Φ) = 0 through the goal.
    let f0 = lift.forces(&Vector2::zeros()).1;
    let g = Vector2::new(
        lift.forces(&Vector2::x()).1 - f0,
        lift.forces(&Vector2::y()).1 - f0,
    );
    let w = Vector2::new(-g.y, g.x).normalize() * (3.0 * half);
    let inside = |p: &(f64, f64)| (p.0 - cx).abs() <= half && (p.1 - cy).abs() <= half;
    let line: Vec<(f64, f64)> = (0..=2000)
        .map(|k| {
            let t = -1.0 + k as f64 / 1000.0;
            (plan.goal.x + t * w.x, plan.goal.y + t * w.y)
        })
        .filter(inside)
        .collect();
    chart
        .draw_series(LineSeries::new(line, SEG_A.stroke_width(1)))
        .map_err(|e| err(e.to_string()))?
        .label("lift line: table force 0")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], SEG_A.stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    for t in &plan.trees {
        chart
            .draw_series(t.nodes.iter().zip(&t.parent).filter_map(|(q, p)| {
                p.map(|k| {
                    PathElement::new(
                        vec![(q[0], q[1]), (t.nodes[k][0], t.nodes[k][1])],
                        RGBColor(190, 190, 190),
                    )
                })
            }))
            .map_err(|e| err(e.to_string()))?;
    }
    let raw: Vec<(f64, f64)> = plan.raw_path.iter().map(|p| (p.x, p.y)).collect();
    let short: Vec<(f64, f64)> = plan.path.iter().map(|p| (p.x, p.y)).collect();
    draw_paths(&mut chart, &raw, &short).map_err(err)?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}

/// One restoration run for [`restore_convergence_png`]: its label, update norms
/// ‖Δ⁽ˡ⁺¹⁾ − Δ⁽ˡ⁾‖ and (7.6) Jacobian ratios per iteration.
#[derive(Debug, Clone, Copy)]
pub struct ConvergenceRun<'a> {
    pub label: &'a str,
    pub update_norms: &'a [f64],
    pub jacobian_ratios: &'a [f64],
}

/// The convergence of gravity-free restorations (Figs. 7.2 and 7.4): the update norm on a log
/// scale (left) and the Jacobian ratio ‖J_α x‖/‖x‖ (right) against the iteration, one curve
/// per run, with the tolerance and the ratio 1 marked.
pub fn restore_convergence_png(
    runs: &[ConvergenceRun<'_>],
    tol: f64,
    path: &Path,
) -> Result<(), ReportError> {
    ensure_font();
    let err = |e: String| ReportError::Draw {
        path: path.to_path_buf(),
        message: e,
    };
    let colors = [BLUE_C, RED_C, SEG_A, SEG_B, RGBColor(120, 60, 170)];
    let root = BitMapBackend::new(path, (1400, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (left, right) = root.split_horizontally(700);
    let iters = runs
        .iter()
        .map(|r| r.update_norms.len().max(r.jacobian_ratios.len()))
        .max()
        .unwrap_or(1)
        .max(2) as f64;
    // Left: log10 of the update norms.
    let logs: Vec<Vec<(f64, f64)>> = runs
        .iter()
        .map(|r| {
            r.update_norms
                .iter()
                .enumerate()
                .filter(|(_, u)| u.is_finite() && **u > 0.0)
                .map(|(i, u)| ((i + 1) as f64, u.log10()))
                .collect()
        })
        .collect();
    let (lo, hi) = logs
        .iter()
        .flatten()
        .map(|p| p.1)
        .chain([tol.max(1e-300).log10()])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    let (lo, hi) = if hi > lo {
        (lo - 0.3, hi + 0.3)
    } else {
        (lo - 1.0, hi + 1.0)
    };
    let mut chart = axes(
        &left,
        "update norm ‖Δ(l+1) − Δ(l)‖ (Fig. 7.4b)",
        0.5..iters + 0.5,
        lo..hi,
        ("iteration l", "log10 of the norm (m)"),
        true,
    )
    .map_err(err)?;
    let t = tol.max(1e-300).log10();
    chart
        .draw_series(LineSeries::new(
            [(0.5, t), (iters + 0.5, t)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| err(e.to_string()))?
        .label(format!("tolerance {tol:.0e} m"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLACK));
    for (k, (run, pts)) in runs.iter().zip(&logs).enumerate() {
        let c = colors[k % colors.len()];
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?
            .label(run.label.to_string())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], c.stroke_width(2)));
        chart
            .draw_series(pts.iter().map(|&q| Circle::new(q, 3, c.filled())))
            .map_err(|e| err(e.to_string()))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    // Right: the Jacobian ratios.
    let top = runs
        .iter()
        .flat_map(|r| r.jacobian_ratios.iter().copied())
        .filter(|x| x.is_finite())
        .fold(1.2f64, f64::max)
        * 1.05;
    let mut chart = axes(
        &right,
        "Jacobian ratio ‖J_α x‖/‖x‖ by (7.6) (Fig. 7.2)",
        0.5..iters + 0.5,
        0.0..top,
        ("iteration l", "ratio"),
        true,
    )
    .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            [(0.5, 1.0), (iters + 0.5, 1.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| err(e.to_string()))?;
    for (k, run) in runs.iter().enumerate() {
        let c = colors[k % colors.len()];
        let pts: Vec<(f64, f64)> = run
            .jacobian_ratios
            .iter()
            .enumerate()
            .filter(|(_, x)| x.is_finite())
            .map(|(i, x)| ((i + 1) as f64, *x))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?
            .label(run.label.to_string())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], c.stroke_width(2)));
        chart
            .draw_series(pts.iter().map(|&q| Circle::new(q, 3, c.filled())))
            .map_err(|e| err(e.to_string()))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}

/// One curve of a pick-up profile: points (x, y) with a label.
#[derive(Debug, Clone)]
pub struct ProfileCurve<'a> {
    pub label: &'a str,
    pub points: Vec<(f64, f64)>,
}

/// The pick-up profile (Chapter 6): left, the liftable weight w(ρ) against the squeeze depth
/// with the weight m g as a line; right, the finger forces against the squeeze depth (and the
/// lift, drawn after the deepest squeeze on the same axis as depth + lift height).
pub fn pickup_profile_png(
    liftable: &[(f64, f64)],
    weight: f64,
    forces: &[ProfileCurve<'_>],
    lift_from: Option<f64>,
    path: &Path,
) -> Result<(), ReportError> {
    ensure_font();
    let err = |e: String| ReportError::Draw {
        path: path.to_path_buf(),
        message: e,
    };
    let finite = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let root = BitMapBackend::new(path, (1400, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (left, right) = root.split_horizontally(700);
    let mm = |x: f64| x * 1e3;
    let x_hi = liftable
        .iter()
        .filter(finite)
        .map(|p| mm(p.0))
        .fold(0.1f64, f64::max);
    let y_hi = liftable
        .iter()
        .filter(finite)
        .map(|p| p.1)
        .fold(weight, f64::max)
        .max(1e-12)
        * 1.15;
    let mut chart = axes(
        &left,
        "liftable weight w(ρ) (§6.6)",
        0.0..x_hi * 1.05,
        0.0..y_hi,
        ("squeeze depth ρ (mm)", "weight (N)"),
        true,
    )
    .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            [(0.0, weight), (x_hi * 1.05, weight)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| err(e.to_string()))?
        .label(format!("weight m g = {weight:.4} N"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLACK));
    let pts: Vec<(f64, f64)> = liftable.iter().filter(finite).map(|p| (mm(p.0), p.1)).collect();
    chart
        .draw_series(LineSeries::new(pts.clone(), BLUE_C.stroke_width(2)))
        .map_err(|e| err(e.to_string()))?
        .label("w(ρ)")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLUE_C.stroke_width(2)));
    chart
        .draw_series(pts.iter().map(|&q| Circle::new(q, 3, BLUE_C.filled())))
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    // Right: the finger forces.
    let all = forces.iter().flat_map(|c| c.points.iter()).filter(finite);
    let (x1, y0, y1) = all.fold((0.1f64, 0.0f64, 1e-12f64), |(a, b, c), p| {
        (a.max(mm(p.0)), b.min(p.1), c.max(p.1))
    });
    let pad = 0.08 * (y1 - y0);
    let mut chart = axes(
        &right,
        "finger forces on the object",
        0.0..x1 * 1.05,
        (y0 - pad)..(y1 + pad),
        ("squeeze depth ρ, then ρ + lift height (mm)", "force (N)"),
        true,
    )
    .map_err(err)?;
    if let Some(l) = lift_from {
        chart
            .draw_series(LineSeries::new(
                [(mm(l), y0 - pad), (mm(l), y1 + pad)],
                BLACK.mix(0.5).stroke_width(1),
            ))
            .map_err(|e| err(e.to_string()))?
            .label("lift starts")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLACK.mix(0.5)));
    }
    let colors = [
        BLUE_C,
        RED_C,
        SEG_A,
        SEG_B,
        RGBColor(120, 60, 170),
        RGBColor(90, 90, 90),
    ];
    for (k, c) in forces.iter().enumerate() {
        let col = colors[k % colors.len()];
        let pts: Vec<(f64, f64)> = c.points.iter().filter(finite).map(|p| (mm(p.0), p.1)).collect();
        chart
            .draw_series(LineSeries::new(pts, col.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?
            .label(c.label.to_string())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}
