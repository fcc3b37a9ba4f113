//! Mesh generation: polygon outlines with holes → constrained Delaunay triangulation with
//! quality refinement (spade), and procedural outlines of the thesis's objects.

use std::collections::HashSet;
use std::f64::consts::PI;

use nalgebra::{Point2, Vector2};
use spade::{AngleLimit, ConstrainedDelaunayTriangulation, RefinementParameters, Triangulation};

use super::TriMesh2d;
use super::error::MeshError;
use super::geometry::{ensure_no_crossing, orient2d, point_in_polygon, polygon_signed_area};

/// A planar region bounded by closed polygonal loops: `loops[0]` is the outer boundary and
/// the others are holes. Orientation is normalised on construction (outer counter-clockwise,
/// holes clockwise); a repeated closing point is dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct Outline {
    loops: Vec<Vec<Point2<f64>>>,
}

impl Outline {
    /// Validates and normalises an outline: finite points, at least three distinct points per
    /// loop, non-zero area, no crossing segments, every hole inside the outer loop and not
    /// inside another hole.
    pub fn new(loops: Vec<Vec<Point2<f64>>>) -> Result<Self, MeshError> {
        if loops.is_empty() {
            return Err(MeshError::OutlineTooShort {
                loop_index: 0,
                points: 0,
            });
        }
        let mut clean = Vec::with_capacity(loops.len());
        for (li, l) in loops.into_iter().enumerate() {
            let mut pts: Vec<Point2<f64>> = Vec::with_capacity(l.len());
            for (k, p) in l.into_iter().enumerate() {
                if !p.x.is_finite() || !p.y.is_finite() {
                    return Err(MeshError::NonFiniteCoordinate {
                        vertex: k,
                        x: p.x,
                        y: p.y,
                    });
                }
                if pts.last() != Some(&p) {
                    pts.push(p);
                }
            }
            while pts.len() > 1 && pts.first() == pts.last() {
                pts.pop();
            }
            if pts.len() < 3 {
                return Err(MeshError::OutlineTooShort {
                    loop_index: li,
                    points: pts.len(),
                });
            }
            let scale = {
                let (lo, hi) = super::geometry::bounding_box(&pts);
                (hi - lo).norm_squared()
            };
            // All points on one line: no area at all (checked before crossings, which a
            // degenerate loop would also report).
            let far = (1..pts.len())
                .max_by(|&i, &j| {
                    (pts[i] - pts[0])
                        .norm_squared()
                        .total_cmp(&(pts[j] - pts[0]).norm_squared())
                })
                .unwrap_or(1);
            let spread = pts
                .iter()
                .map(|p| orient2d(&pts[0], &pts[far], p).abs())
                .fold(0.0, f64::max);
            if spread <= 1e-12 * scale {
                return Err(MeshError::OutlineZeroArea { loop_index: li });
            }
            clean.push(pts);
        }
        let refs: Vec<&[Point2<f64>]> = clean.iter().map(|l| l.as_slice()).collect();
        ensure_no_crossing(&refs)?;
        // Simple loops now: orient the outer one counter-clockwise and the holes clockwise.
        let mut reversed = false;
        for (li, pts) in clean.iter_mut().enumerate() {
            if (polygon_signed_area(pts) > 0.0) != (li == 0) {
                pts.reverse();
                reversed = true;
            }
        }
        if reversed {
            // The crossing test decides near-touching segments by floating-point predicates
            // whose rounding can depend on the segment order: check the loops as stored too, so
            // that an accepted outline is accepted again (Outline::new is idempotent).
            let refs: Vec<&[Point2<f64>]> = clean.iter().map(|l| l.as_slice()).collect();
            ensure_no_crossing(&refs)?;
        }
        for h in 1..clean.len() {
            if !point_in_polygon(&clean[h][0], &clean[0]) {
                return Err(MeshError::HoleOutside {
                    hole: h - 1,
                    loop_index: h,
                });
            }
            for g in 1..clean.len() {
                if g != h && point_in_polygon(&clean[h][0], &clean[g]) {
                    return Err(MeshError::NestedHole {
                        hole: h - 1,
                        outer_hole: g - 1,
                    });
                }
            }
        }
        Ok(Self { loops: clean })
    }

    /// The loops: outer (counter-clockwise) first, then holes (clockwise).
    pub fn loops(&self) -> &[Vec<Point2<f64>>] {
        &self.loops
    }

    /// Enclosed area (outer minus holes).
    pub fn area(&self) -> f64 {
        self.loops.iter().map(|l| polygon_signed_area(l)).sum()
    }

    /// Total length of all loops.
    pub fn perimeter(&self) -> f64 {
        self.loops
            .iter()
            .map(|l| {
                (0..l.len())
                    .map(|i| (l[(i + 1) % l.len()] - l[i]).norm())
                    .sum::<f64>()
            })
            .sum()
    }
}

/// Options of the quality mesher.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshOptions {
    /// Target edge length inside the region (m); triangles are refined until their area is at
    /// most that of an equilateral triangle of this side.
    pub size: f64,
    /// Largest spacing of boundary vertices (m). Outline segments longer than this are split;
    /// boundary edges are kept during refinement, so this fixes the boundary resolution.
    /// Default: `size`.
    pub boundary_size: Option<f64>,
    /// Minimum interior angle that refinement aims for (degrees, default 25).
    pub min_angle_deg: f64,
}

impl MeshOptions {
    /// Options with target size `size` and the defaults otherwise.
    pub fn with_size(size: f64) -> Self {
        Self {
            size,
            boundary_size: None,
            min_angle_deg: 25.0,
        }
    }
}

/// Triangulates an outline with quality refinement. Outline vertices come first in the mesh,
/// in loop order (outer loop counter-clockwise, then each hole), then the interior vertices.
pub fn mesh_outline(outline: &Outline, opts: &MeshOptions) -> Result<TriMesh2d, MeshError> {
    let size = opts.size;
    if !(size.is_finite() && size > 0.0) {
        return Err(MeshError::InvalidParameter {
            name: "size",
            value: size,
            why: "the target element size must be a positive length",
        });
    }
    let bsize = opts.boundary_size.unwrap_or(size);
    if !(bsize.is_finite() && bsize > 0.0) {
        return Err(MeshError::InvalidParameter {
            name: "boundary_size",
            value: bsize,
            why: "the boundary spacing must be a positive length",
        });
    }
    if !(opts.min_angle_deg.is_finite() && opts.min_angle_deg >= 0.0 && opts.min_angle_deg <= 33.0) {
        return Err(MeshError::InvalidParameter {
            name: "min_angle_deg",
            value: opts.min_angle_deg,
            why: "refinement terminates only for minimum angles between 0 and about 33 degrees",
        });
    }
    let estimate = outline.area() / (3f64.sqrt() / 4.0 * size * size) + outline.perimeter() / bsize;
    if estimate.is_nan() || estimate > 5.0e7 {
        return Err(MeshError::InvalidParameter {
            name: "size",
            value: size,
            why: "this size would make more than 50 million triangles",
        });
    }
    // The triangulation, its refinement and the mesh take about BYTES_PER_TRIANGLE each.
    crate::budget::check_bytes(
        "the triangulation of this outline at this size",
        estimate as u64,
        (estimate * BYTES_PER_TRIANGLE).min(u64::MAX as f64) as u64,
    )?;

    // Resample the loops so that no boundary segment is longer than `bsize`.
    let mut points: Vec<spade::Point2<f64>> = Vec::new();
    let mut edges: Vec<[usize; 2]> = Vec::new();
    for l in outline.loops() {
        let first = points.len();
        for i in 0..l.len() {
            let a = l[i];
            let b = l[(i + 1) % l.len()];
            let len = (b - a).norm();
            let k = ((len / bsize) - 1e-9).ceil().max(1.0) as usize;
            for s in 0..k {
                let p = a + (b - a) * (s as f64 / k as f64);
                points.push(spade::Point2::new(p.x, p.y));
            }
        }
        let last = points.len();
        for i in first..last {
            let j = if i + 1 == last { first } else { i + 1 };
            edges.push([i, j]);
        }
    }
    let n_input = points.len();
    let mut conflict = None;
    let mut cdt = ConstrainedDelaunayTriangulation::<spade::Point2<f64>>::try_bulk_load_cdt(
        points.clone(),
        edges,
        |e| conflict = Some(e),
    )
    .map_err(|e| MeshError::Triangulation(format!("{e:?}")))?;
    if let Some(e) = conflict {
        return Err(MeshError::Triangulation(format!(
            "boundary segments {e:?} conflict after resampling (the outline nearly touches itself)"
        )));
    }
    if cdt.num_vertices() != n_input {
        return Err(MeshError::Triangulation(
            "two resampled boundary points coincide (the outline nearly touches itself)".into(),
        ));
    }
    let params = RefinementParameters::<f64>::new()
        .exclude_outer_faces(true)
        .keep_constraint_edges()
        .with_angle_limit(AngleLimit::from_deg(opts.min_angle_deg))
        .with_max_allowed_area(3f64.sqrt() / 4.0 * size * size)
        .with_max_additional_vertices((4.0 * estimate) as usize + 1000);
    let result = cdt.refine(params);
    let excluded: HashSet<_> = result.excluded_faces.iter().copied().collect();

    let vertices: Vec<Point2<f64>> = cdt
        .vertices()
        .map(|v| {
            let p = v.position();
            Point2::new(p.x, p.y)
        })
        .collect();
    let mut triangles = Vec::new();
    for f in cdt.inner_faces() {
        if excluded.contains(&f.fix()) {
            continue;
        }
        let [a, b, c] = f.vertices().map(|v| v.fix().index());
        triangles.push([a, b, c]);
    }
    TriMesh2d::from_raw(vertices, triangles)
}

/// Memory a triangle of a generated mesh takes while it is made (spade's half-edge structure,
/// refinement queues, the mesh itself), a little above what was measured.
const BYTES_PER_TRIANGLE: f64 = 400.0;

/// Most points [`sample_closed_curve`] returns (a spacing of zero or far below the curve's
/// length asks for more).
pub const MAX_CURVE_POINTS: usize = 10_000_000;

/// Samples a closed parametric curve `f(t)`, `t ∈ [0, 2π)`, at points equally spaced in arc
/// length, with spacing at most `spacing` (and at least 8 points, at most
/// `MAX_CURVE_POINTS` = 10⁷; a spacing that is not a positive number gives 8).
pub fn sample_closed_curve(f: impl Fn(f64) -> Point2<f64>, spacing: f64) -> Vec<Point2<f64>> {
    let (ts, _, cum) = arc_table(&f);
    let total = cum[cum.len() - 1];
    let want = (total / spacing).ceil();
    let n = if want.is_nan() {
        8
    } else {
        want.clamp(8.0, MAX_CURVE_POINTS as f64) as usize
    };
    sample_on_table(&f, &ts, &cum, n)
}

/// Exactly `n` points of the closed curve `f(t)`, `t ∈ [0, 2π)`, equally spaced in arc length
/// (the first at t = 0); none for `n` = 0.
pub fn sample_closed_curve_n(f: impl Fn(f64) -> Point2<f64>, n: usize) -> Vec<Point2<f64>> {
    let (ts, _, cum) = arc_table(&f);
    sample_on_table(&f, &ts, &cum, n)
}

/// Parameters, points and cumulative arc length of a fine polygon of the curve.
#[allow(clippy::type_complexity)]
fn arc_table(f: &impl Fn(f64) -> Point2<f64>) -> (Vec<f64>, Vec<Point2<f64>>, Vec<f64>) {
    let fine = 8192;
    let ts: Vec<f64> = (0..=fine).map(|i| 2.0 * PI * i as f64 / fine as f64).collect();
    let pts: Vec<Point2<f64>> = ts.iter().map(|&t| f(t)).collect();
    let mut cum = vec![0.0; fine + 1];
    for i in 1..=fine {
        cum[i] = cum[i - 1] + (pts[i] - pts[i - 1]).norm();
    }
    (ts, pts, cum)
}

fn sample_on_table(f: &impl Fn(f64) -> Point2<f64>, ts: &[f64], cum: &[f64], n: usize) -> Vec<Point2<f64>> {
    let fine = ts.len() - 1;
    let total = cum[fine];
    let mut out = Vec::with_capacity(n);
    let mut j = 0;
    for k in 0..n {
        let s = total * k as f64 / n as f64;
        while j + 1 < fine && cum[j + 1] < s {
            j += 1;
        }
        let w = if cum[j + 1] > cum[j] {
            (s - cum[j]) / (cum[j + 1] - cum[j])
        } else {
            0.0
        };
        let t = ts[j] + w * (ts[j + 1] - ts[j]);
        out.push(f(t));
    }
    out
}

/// The procedural shapes of the thesis's objects. All are centred at the origin, in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Axis-aligned rectangle of the given width and height (the foam square is 0.1 × 0.1).
    Rectangle { width: f64, height: f64 },
    /// Rectangle with corners rounded by `radius`.
    RoundedRectangle { width: f64, height: f64, radius: f64 },
    /// Solid disk.
    Disk { radius: f64 },
    /// Solid ellipse with semi-axes `a` (along x) and `b` (along y).
    Ellipse { a: f64, b: f64 },
    /// Elliptic ring: outer ellipse with semi-axes `a`, `b`, inner boundary the inward offset
    /// of the outer one by the wall thickness `wall` (constant wall; a circular annulus when
    /// `a == b`).
    Ring { a: f64, b: f64, wall: f64 },
    /// Smooth lobed solid r(θ) = R (1 + ε cos kθ + ε/3 sin 2θ): non-convex when ε k² > 1.
    Lobed { radius: f64, amplitude: f64, lobes: u32 },
}

fn positive(name: &'static str, v: f64) -> Result<(), MeshError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(MeshError::InvalidParameter {
            name,
            value: v,
            why: "must be a positive length",
        })
    }
}

impl Shape {
    /// The outline of the shape with boundary points at most `spacing` apart (curved parts
    /// sampled equally in arc length; straight parts are split by the mesher).
    pub fn outline(&self, spacing: f64) -> Result<Outline, MeshError> {
        positive("spacing", spacing)?;
        match *self {
            Shape::Rectangle { width, height } => {
                positive("width", width)?;
                positive("height", height)?;
                let (w, h) = (width / 2.0, height / 2.0);
                Outline::new(vec![vec![
                    Point2::new(-w, -h),
                    Point2::new(w, -h),
                    Point2::new(w, h),
                    Point2::new(-w, h),
                ]])
            }
            Shape::RoundedRectangle {
                width,
                height,
                radius,
            } => {
                positive("width", width)?;
                positive("height", height)?;
                positive("radius", radius)?;
                if 2.0 * radius > width.min(height) {
                    return Err(MeshError::InvalidParameter {
                        name: "radius",
                        value: radius,
                        why: "the corner radius must be at most half the smaller side",
                    });
                }
                let (cx, cy) = (width / 2.0 - radius, height / 2.0 - radius);
                let mut pts = Vec::new();
                let corners = [
                    (cx, cy, 0.0),
                    (-cx, cy, 0.5 * PI),
                    (-cx, -cy, PI),
                    (cx, -cy, 1.5 * PI),
                ];
                let arc_n = ((0.5 * PI * radius / spacing).ceil() as usize).max(2);
                for &(x, y, a0) in corners.iter() {
                    for k in 0..=arc_n {
                        let a = a0 + 0.5 * PI * k as f64 / arc_n as f64;
                        pts.push(Point2::new(x + radius * a.cos(), y + radius * a.sin()));
                    }
                }
                Outline::new(vec![pts])
            }
            Shape::Disk { radius } => {
                positive("radius", radius)?;
                Outline::new(vec![sample_closed_curve(
                    |t| Point2::new(radius * t.cos(), radius * t.sin()),
                    spacing,
                )])
            }
            Shape::Ellipse { a, b } => {
                positive("a", a)?;
                positive("b", b)?;
                Outline::new(vec![sample_closed_curve(
                    |t| Point2::new(a * t.cos(), b * t.sin()),
                    spacing,
                )])
            }
            Shape::Ring { a, b, wall } => {
                positive("a", a)?;
                positive("b", b)?;
                positive("wall", wall)?;
                // The inner offset curve stays smooth while the wall is thinner than the
                // smallest radius of curvature of the outer ellipse.
                let min_curv_radius = (a.min(b)).powi(2) / a.max(b);
                if wall >= min_curv_radius {
                    return Err(MeshError::InvalidParameter {
                        name: "wall",
                        value: wall,
                        why: "the wall must be thinner than the smallest radius of curvature of the outer ellipse",
                    });
                }
                let outer = sample_closed_curve(|t| Point2::new(a * t.cos(), b * t.sin()), spacing);
                let inner = sample_closed_curve(
                    |t| {
                        let p = Point2::new(a * t.cos(), b * t.sin());
                        let n = Vector2::new(b * t.cos(), a * t.sin()).normalize();
                        p - n * wall
                    },
                    spacing,
                );
                Outline::new(vec![outer, inner])
            }
            Shape::Lobed {
                radius,
                amplitude,
                lobes,
            } => {
                positive("radius", radius)?;
                if !(amplitude.is_finite() && (0.0..0.6).contains(&amplitude)) {
                    return Err(MeshError::InvalidParameter {
                        name: "amplitude",
                        value: amplitude,
                        why: "the lobe amplitude must be in [0, 0.6)",
                    });
                }
                let k = lobes as f64;
                Outline::new(vec![sample_closed_curve(
                    |t| {
                        let r =
                            radius * (1.0 + amplitude * (k * t).cos() + amplitude / 3.0 * (2.0 * t).sin());
                        Point2::new(r * t.cos(), r * t.sin())
                    },
                    spacing,
                )])
            }
        }
    }

    /// Meshes the shape: boundary spacing from `opts.boundary_size` (default `opts.size`).
    pub fn mesh(&self, opts: &MeshOptions) -> Result<TriMesh2d, MeshError> {
        positive("size", opts.size)?;
        if let Some(b) = opts.boundary_size {
            positive("boundary_size", b)?;
        }
        let outline = self.outline(opts.boundary_size.unwrap_or(opts.size))?;
        mesh_outline(&outline, opts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_mesh_keeps_boundary_first_and_is_valid() {
        let m = Shape::Rectangle {
            width: 0.1,
            height: 0.1,
        }
        .mesh(&MeshOptions::with_size(0.01))
        .unwrap();
        assert!((m.area() - 0.01).abs() < 1e-12);
        assert_eq!(m.loops().len(), 1);
        let l = &m.loops()[0];
        assert_eq!(l.len(), 40);
        assert!((l.length - 0.4).abs() < 1e-12);
        // Boundary vertices come first, in order.
        assert_eq!(l.nodes, (0..40).collect::<Vec<_>>());
        assert!(m.quality().min_angle_deg > 20.0);
    }

    #[test]
    fn ring_has_a_clockwise_hole() {
        let m = Shape::Ring {
            a: 0.05,
            b: 0.04,
            wall: 0.005,
        }
        .mesh(&MeshOptions::with_size(0.0025))
        .unwrap();
        assert_eq!(m.loops().len(), 2);
        assert!(m.loops()[0].is_ccw());
        assert!(!m.loops()[1].is_ccw());
    }

    #[test]
    fn disk_area_converges() {
        let m = Shape::Disk { radius: 1.0 }
            .mesh(&MeshOptions::with_size(0.05))
            .unwrap();
        assert!((m.area() - PI).abs() < 0.01);
    }

    #[test]
    fn bad_outlines_are_rejected() {
        let p = Point2::new;
        let bow = vec![p(0., 0.), p(1., 1.), p(1., 0.), p(0., 1.)];
        assert!(matches!(
            Outline::new(vec![bow]),
            Err(MeshError::SelfIntersecting { .. })
        ));
        let line = vec![p(0., 0.), p(1., 0.), p(2., 0.)];
        assert!(matches!(
            Outline::new(vec![line]),
            Err(MeshError::OutlineZeroArea { .. })
        ));
        let two = vec![p(0., 0.), p(1., 0.), p(0., 0.)];
        assert!(matches!(
            Outline::new(vec![two]),
            Err(MeshError::OutlineTooShort { .. })
        ));
        let sq = vec![p(0., 0.), p(1., 0.), p(1., 1.), p(0., 1.)];
        let far = vec![p(5., 5.), p(6., 5.), p(6., 6.)];
        assert!(matches!(
            Outline::new(vec![sq.clone(), far]),
            Err(MeshError::HoleOutside { .. })
        ));
        let h1 = vec![p(0.1, 0.1), p(0.9, 0.1), p(0.9, 0.9), p(0.1, 0.9)];
        let h2 = vec![p(0.4, 0.4), p(0.6, 0.4), p(0.6, 0.6)];
        assert!(matches!(
            Outline::new(vec![sq, h1, h2]),
            Err(MeshError::NestedHole { .. })
        ));
        let r = Shape::Disk { radius: 1.0 }.mesh(&MeshOptions::with_size(-1.0));
        assert!(matches!(r, Err(MeshError::InvalidParameter { name: "size", .. })));
    }
}
