//! Aligning measured points to a model boundary by a similarity (Appendix A), with or without
//! known correspondences.
//!
//! With [`Correspondence::ByOrder`] row k is boundary node k and the closed form of
//! Appendix A gives the transform at once. With [`Correspondence::Closest`] (an outline from
//! a photo: no correspondences) we minimise S(T) = Σₖ dist(T mₖ, B)² over similarities T:
//!
//! 1. starts from the moments of both sets (centroids, the ratio of their spreads as the
//!    scale, principal axes for the angle) at several rotations spread over the circle;
//! 2. from each, iterative closest points with the Appendix A closed form as the inner step
//!    (S never increases); the best start is kept;
//! 3. Gauss–Newton on the distances themselves: with the feet cₖ and the unit normals nₖ
//!    fixed, the residual nₖ·(T mₖ − cₖ) is linear in (s cos θ, s sin θ, t), so each step
//!    is a small linear least-squares problem ("point-to-line"), whose fixed point satisfies
//!    the true first-order conditions of S (∇ dist² = 2 dist n); steps are halved until S
//!    decreases.
//!
//! A boundary may also move with a free amplitude λ of its displacement (B(λ) = X + λ U, the
//! squeeze's outline at λ times the nominal depth): then λ joins the Gauss–Newton unknowns,
//! the residual −λ nₖ·u(cₖ) being linear in it as well.

use nalgebra::{DMatrix, DVector, Matrix2, Point2, Vector2};
use parry2d_f64::math::Vector as PVector;
use parry2d_f64::query::PointQueryWithLocation;
use parry2d_f64::shape::Polyline;

use super::CalibrationError;
use super::matching::{Scaling, Similarity, match_planar};
use crate::mesh::TriMesh2d;
use crate::solve::SolveError;

/// Closed polylines (a deformed boundary: one per loop) with a spatial index for
/// closest-point queries.
#[derive(Clone)]
pub struct BoundaryCurves {
    loops: Vec<Vec<Point2<f64>>>,
    polyline: Polyline,
    /// All loops' points, one loop after the other.
    points: Vec<Point2<f64>>,
    /// Segment k runs from `points[segments[k][0]]` to `points[segments[k][1]]`.
    segments: Vec<[usize; 2]>,
}

impl std::fmt::Debug for BoundaryCurves {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BoundaryCurves")
            .field("loops", &self.loops.len())
            .field("segments", &self.segments.len())
            .finish()
    }
}

/// The nearest boundary point to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Foot {
    pub point: Point2<f64>,
    /// Unit gradient of the distance (from the foot toward the query point; the segment's
    /// normal when the point is on the curve).
    pub normal: Vector2<f64>,
    pub distance: f64,
    /// Segment index and the foot's parameter τ ∈ [0, 1] along it.
    pub segment: usize,
    pub tau: f64,
}

impl BoundaryCurves {
    /// Closed curves through the given points (each loop closes from its last point back to
    /// its first). Refuses loops of fewer than two points and non-finite coordinates.
    pub fn new(loops: Vec<Vec<Point2<f64>>>) -> Result<Self, CalibrationError> {
        let mut pts = Vec::new();
        let mut idx = Vec::new();
        let mut points = Vec::new();
        let mut segments = Vec::new();
        for l in &loops {
            if l.len() < 2 {
                return Err(CalibrationError::EmptyBoundary);
            }
            if let Some(k) = l.iter().position(|p| !(p.x.is_finite() && p.y.is_finite())) {
                return Err(CalibrationError::NonFinite {
                    set: "the boundary",
                    index: points.len() + k,
                });
            }
            let base = points.len();
            let m = l.len();
            for (k, p) in l.iter().enumerate() {
                pts.push(PVector::new(p.x, p.y));
                idx.push([(base + k) as u32, (base + (k + 1) % m) as u32]);
                segments.push([base + k, base + (k + 1) % m]);
                points.push(*p);
            }
        }
        if segments.is_empty() {
            return Err(CalibrationError::EmptyBoundary);
        }
        Ok(Self {
            loops,
            polyline: Polyline::new(pts, Some(idx)),
            points,
            segments,
        })
    }

    /// The boundary loops of `mesh` moved by `displacement` (2 entries per vertex): the
    /// deformed shape the workbench draws. `outer_only` keeps the outer loop alone.
    pub fn deformed(
        mesh: &TriMesh2d,
        displacement: &[f64],
        outer_only: bool,
    ) -> Result<Self, CalibrationError> {
        Outline::from_mesh(mesh, displacement, outer_only)?.curves(1.0)
    }

    /// The loops' points.
    pub fn loops(&self) -> &[Vec<Point2<f64>>] {
        &self.loops
    }

    /// Every loop's points, one loop after the other (the order of [`Correspondence::ByOrder`]).
    pub fn points(&self) -> &[Point2<f64>] {
        &self.points
    }

    /// Total length of the curves.
    pub fn length(&self) -> f64 {
        self.segments
            .iter()
            .map(|[a, b]| (self.points[*b] - self.points[*a]).norm())
            .sum()
    }

    /// The nearest point of the curves to `x` and the distance.
    pub fn closest_point(&self, x: Point2<f64>) -> (Point2<f64>, f64) {
        let f = self.foot(x);
        (f.point, f.distance)
    }

    pub(crate) fn foot(&self, x: Point2<f64>) -> Foot {
        let (proj, (seg, _)) = self
            .polyline
            .project_local_point_and_get_location(PVector::new(x.x, x.y), false);
        let point = Point2::new(proj.point.x, proj.point.y);
        let diff = x - point;
        let distance = diff.norm();
        let segment = seg as usize;
        let [ia, ib] = self.segments[segment];
        let (a, b) = (self.points[ia], self.points[ib]);
        let tangent = b - a;
        let len2 = tangent.norm_squared();
        let tau = if len2 > 0.0 {
            ((point - a).dot(&tangent) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let scale = a.coords.norm().max(b.coords.norm()).max(tangent.norm());
        let normal = if distance > 1e-13 * scale {
            diff / distance
        } else {
            Vector2::new(-tangent.y, tangent.x).normalize()
        };
        Foot {
            point,
            normal,
            distance,
            segment,
            tau,
        }
    }

    /// Length-weighted centroid and second central moment (2 × 2) of the curves.
    pub(crate) fn moments(&self) -> (Point2<f64>, Matrix2<f64>) {
        let mut len = 0.0;
        let mut first = Vector2::zeros();
        let mut second = Matrix2::zeros();
        for &[ia, ib] in &self.segments {
            let (u, v) = (self.points[ia].coords, self.points[ib].coords);
            let l = (v - u).norm();
            len += l;
            first += l * (u + v) / 2.0;
            second += l
                * (u * u.transpose() + v * v.transpose() + (u * v.transpose() + v * u.transpose()) / 2.0)
                / 3.0;
        }
        let c = first / len;
        (Point2::from(c), second / len - c * c.transpose())
    }
}

/// A boundary X + λ U: rest points X and displacements U of every loop's nodes, flat in loop
/// order; without displacements λ changes nothing.
#[derive(Debug, Clone)]
pub(crate) struct Outline {
    loops: Vec<usize>,
    rest: Vec<Point2<f64>>,
    disp: Vec<Vector2<f64>>,
}

impl Outline {
    pub fn fixed(curves: &BoundaryCurves) -> Self {
        Self {
            loops: curves.loops.iter().map(Vec::len).collect(),
            rest: curves.points.clone(),
            disp: vec![Vector2::zeros(); curves.points.len()],
        }
    }

    pub fn from_mesh(
        mesh: &TriMesh2d,
        displacement: &[f64],
        outer_only: bool,
    ) -> Result<Self, CalibrationError> {
        if displacement.len() != 2 * mesh.num_vertices() {
            return Err(SolveError::DimensionMismatch {
                expected: 2 * mesh.num_vertices(),
                got: displacement.len(),
            }
            .into());
        }
        let v = mesh.vertices();
        let take = if outer_only { 1 } else { mesh.loops().len() };
        let loops = &mesh.loops()[..take];
        let nodes = loops.iter().flat_map(|l| l.nodes.iter().copied());
        Ok(Self {
            loops: loops.iter().map(|l| l.len()).collect(),
            rest: nodes.clone().map(|k| v[k]).collect(),
            disp: nodes
                .map(|k| Vector2::new(displacement[2 * k], displacement[2 * k + 1]))
                .collect(),
        })
    }

    /// The nodes at amplitude λ, flat.
    pub fn nodes(&self, lambda: f64) -> Vec<Point2<f64>> {
        self.rest
            .iter()
            .zip(&self.disp)
            .map(|(x, u)| x + u * lambda)
            .collect()
    }

    pub fn rest(&self) -> &[Point2<f64>] {
        &self.rest
    }

    pub fn disp(&self) -> &[Vector2<f64>] {
        &self.disp
    }

    pub fn curves(&self, lambda: f64) -> Result<BoundaryCurves, CalibrationError> {
        let flat = self.nodes(lambda);
        let mut loops = Vec::with_capacity(self.loops.len());
        let mut start = 0;
        for &n in &self.loops {
            loops.push(flat[start..start + n].to_vec());
            start += n;
        }
        BoundaryCurves::new(loops)
    }

    /// U interpolated at a foot on `curves` (built by [`Self::curves`]).
    fn disp_at(&self, curves: &BoundaryCurves, foot: &Foot) -> Vector2<f64> {
        let [a, b] = curves.segments[foot.segment];
        self.disp[a] * (1.0 - foot.tau) + self.disp[b] * foot.tau
    }
}

/// How measured points correspond to the model's boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Correspondence {
    /// Each point's partner is its nearest boundary point (an outline from a photo).
    #[default]
    Closest,
    /// Row k is boundary node k, all loops in order (markers on the nodes, as in Appendix A).
    ByOrder,
}

/// Options of the alignment of measured points to a boundary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignOptions {
    /// Fit the scale (default) or keep s = 1.
    pub scaling: Scaling,
    /// Closest points (default) or rows matched to boundary nodes by order.
    pub correspondence: Correspondence,
    /// Start from this transform (measured → model frame) instead of the moment-based starts.
    pub initial: Option<Similarity<2>>,
    /// Number of starting rotations spread over the circle for the moment-based starts
    /// (default 8; the best one is kept).
    pub starts: usize,
    /// Largest number of Gauss–Newton iterations (default 100; the closest-point iterations
    /// before them stop at 50).
    pub max_iterations: usize,
}

impl Default for AlignOptions {
    fn default() -> Self {
        Self {
            scaling: Scaling::Free,
            correspondence: Correspondence::Closest,
            initial: None,
            starts: 8,
            max_iterations: 100,
        }
    }
}

/// Measured points aligned to a boundary.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The similarity taking measured points into the model's frame (p ≈ s R m + t, p on the
    /// boundary).
    pub transform: Similarity<2>,
    /// The measured points after the transform.
    pub aligned: Vec<Point2<f64>>,
    /// Each aligned point's partner on the boundary (nearest point, or its node by order).
    pub partners: Vec<Point2<f64>>,
    /// partner − aligned: the residual vector from each aligned point to the model.
    pub residuals: Vec<Vector2<f64>>,
    /// √(mean ‖residual‖²) in model units.
    pub rms: f64,
    /// Σ ‖residual‖².
    pub sum_squares: f64,
    /// Alignment iterations used.
    pub iterations: usize,
}

pub(crate) fn check_measured(measured: &[Point2<f64>], min: usize) -> Result<(), CalibrationError> {
    if measured.len() < min {
        return Err(CalibrationError::TooFewPoints {
            n: measured.len(),
            min,
        });
    }
    if let Some(index) = measured
        .iter()
        .position(|p| !(p.x.is_finite() && p.y.is_finite()))
    {
        return Err(CalibrationError::NonFinite {
            set: "the measured points",
            index,
        });
    }
    let n = measured.len() as f64;
    let c = measured.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / n;
    let var = measured
        .iter()
        .map(|p| (p.coords - c).norm_squared())
        .sum::<f64>()
        / n;
    let size = measured.iter().map(|p| p.coords.norm_squared()).sum::<f64>() / n;
    if var <= 1e-20 * size {
        return Err(CalibrationError::Coincident {
            set: "the measured points",
            spread: var.sqrt(),
        });
    }
    Ok(())
}

/// Fewest measured points for an alignment: one more than the fitted parameters.
pub(crate) fn min_points(options: &AlignOptions, free_depth: bool) -> usize {
    let p = match options.scaling {
        Scaling::Free => 4,
        Scaling::Fixed => 3,
    } + usize::from(free_depth);
    match options.correspondence {
        Correspondence::Closest => p + 1,
        Correspondence::ByOrder => 2.max(p.div_ceil(2) + 1),
    }
}

/// Aligns measured points to a boundary (see the module docs) and returns the transform, the
/// aligned points, their residual vectors to the boundary and the RMS: the workbench's
/// "Compare with a measurement". Refuses fewer than five points (four without scale), NaN,
/// coincident points, and with [`Correspondence::ByOrder`] a count other than the boundary's.
pub fn compare_with_boundary(
    measured: &[Point2<f64>],
    boundary: &BoundaryCurves,
    options: &AlignOptions,
) -> Result<Comparison, CalibrationError> {
    let outline = Outline::fixed(boundary);
    let keep: Vec<usize> = (0..measured.len()).collect();
    Ok(align(measured, &outline, &keep, 1.0, false, options)?.0)
}

/// Aligns `measured` to `outline` at amplitude `lambda` (fitted too when `free_depth`);
/// `keep` lists the boundary nodes that are partners by order (all of them for closest
/// points). Returns the comparison and λ.
pub(crate) fn align(
    measured: &[Point2<f64>],
    outline: &Outline,
    keep: &[usize],
    lambda: f64,
    free_depth: bool,
    options: &AlignOptions,
) -> Result<(Comparison, f64), CalibrationError> {
    check_measured(measured, min_points(options, free_depth))?;
    match options.correspondence {
        Correspondence::ByOrder => {
            if keep.len() != measured.len() {
                return Err(CalibrationError::MatchedCount {
                    expected: keep.len(),
                    got: measured.len(),
                });
            }
            by_order(measured, outline, keep, lambda, free_depth, options.scaling)
        }
        Correspondence::Closest => {
            let curves = outline.curves(lambda)?;
            let starts = match options.initial {
                Some(t) => vec![t],
                None => moment_starts(measured, &curves, options.scaling, options.starts.max(1)),
            };
            let mut best: Option<(Similarity<2>, f64, usize)> = None;
            for t0 in starts {
                let (t, s, it) = icp(measured, &curves, t0, options.scaling)?;
                if best.as_ref().is_none_or(|b| s < b.1) {
                    best = Some((t, s, it));
                }
            }
            let (t, _, it1) = best.expect("at least one start");
            let (t, lambda, curves, it2) = refine(
                measured,
                outline,
                curves,
                t,
                lambda,
                free_depth,
                options.scaling,
                options.max_iterations,
            )?;
            let aligned: Vec<Point2<f64>> = measured.iter().map(|p| t.apply(p)).collect();
            let partners: Vec<Point2<f64>> = aligned.iter().map(|&p| curves.foot(p).point).collect();
            Ok((comparison(t, aligned, partners, it1 + it2), lambda))
        }
    }
}

fn comparison(
    transform: Similarity<2>,
    aligned: Vec<Point2<f64>>,
    partners: Vec<Point2<f64>>,
    iterations: usize,
) -> Comparison {
    let residuals: Vec<Vector2<f64>> = partners.iter().zip(&aligned).map(|(b, a)| b - a).collect();
    let sum_squares: f64 = residuals.iter().map(|r| r.norm_squared()).sum();
    Comparison {
        transform,
        rms: (sum_squares / aligned.len() as f64).sqrt(),
        aligned,
        partners,
        residuals,
        sum_squares,
        iterations,
    }
}

/// Row k ↔ node `keep[k]`: Appendix A at fixed λ; with a free λ the problem is linear in
/// (s cos θ, s sin θ, t, λ) with the scale, and alternates Appendix A with λ's closed form
/// without it.
fn by_order(
    measured: &[Point2<f64>],
    outline: &Outline,
    keep: &[usize],
    lambda: f64,
    free_depth: bool,
    scaling: Scaling,
) -> Result<(Comparison, f64), CalibrationError> {
    let rest: Vec<Point2<f64>> = keep.iter().map(|&k| outline.rest()[k]).collect();
    let disp: Vec<Vector2<f64>> = keep.iter().map(|&k| outline.disp()[k]).collect();
    let at = |l: f64| -> Vec<Point2<f64>> { rest.iter().zip(&disp).map(|(x, u)| x + u * l).collect() };
    let mut lambda = lambda;
    let mut iterations = 1;
    let transform = match (free_depth, scaling) {
        (false, _) => match_planar(&at(lambda), measured, scaling)?.transform,
        (true, Scaling::Free) => {
            // x + λ u ≈ A(m) (a, b, tx, ty): unknowns (a, b, tx, ty, λ).
            let n = measured.len();
            let mut a = DMatrix::<f64>::zeros(2 * n, 5);
            let mut y = DVector::<f64>::zeros(2 * n);
            for (k, (m, (x, u))) in measured.iter().zip(rest.iter().zip(&disp)).enumerate() {
                a.row_mut(2 * k).copy_from_slice(&[m.x, -m.y, 1.0, 0.0, -u.x]);
                a.row_mut(2 * k + 1).copy_from_slice(&[m.y, m.x, 0.0, 1.0, -u.y]);
                y[2 * k] = x.x;
                y[2 * k + 1] = x.y;
            }
            let sol =
                a.svd(true, true)
                    .solve(&y, 1e-14)
                    .map_err(|_| CalibrationError::RotationUndetermined {
                        why: "the matched points do not determine the transform and the depth",
                    })?;
            lambda = sol[4];
            Similarity {
                scale: sol[0].hypot(sol[1]),
                rotation: Similarity::planar(1.0, sol[1].atan2(sol[0]), Vector2::zeros()).rotation,
                translation: Vector2::new(sol[2], sol[3]),
            }
        }
        (true, Scaling::Fixed) => {
            let uu: f64 = disp.iter().map(|u| u.norm_squared()).sum();
            let mut t = match_planar(&at(lambda), measured, scaling)?.transform;
            let mut prev = f64::INFINITY;
            for _ in 0..200 {
                iterations += 1;
                if uu > 0.0 {
                    lambda = measured
                        .iter()
                        .zip(rest.iter().zip(&disp))
                        .map(|(m, (x, u))| u.dot(&(t.apply(m) - x)))
                        .sum::<f64>()
                        / uu;
                }
                let m = match_planar(&at(lambda), measured, scaling)?;
                t = m.transform;
                let s = m.rms * m.rms;
                if prev - s <= 1e-14 * prev {
                    break;
                }
                prev = s;
            }
            t
        }
    };
    let aligned: Vec<Point2<f64>> = measured.iter().map(|p| transform.apply(p)).collect();
    Ok((comparison(transform, aligned, at(lambda), iterations), lambda))
}

/// Σ dist(T mₖ, B)².
fn sum_squares(measured: &[Point2<f64>], curves: &BoundaryCurves, t: &Similarity<2>) -> f64 {
    measured
        .iter()
        .map(|p| curves.foot(t.apply(p)).distance.powi(2))
        .sum()
}

/// Starting transforms from the centroids, spreads and principal axes of both sets, at
/// `count` rotations spread over the circle.
fn moment_starts(
    measured: &[Point2<f64>],
    curves: &BoundaryCurves,
    scaling: Scaling,
    count: usize,
) -> Vec<Similarity<2>> {
    let n = measured.len() as f64;
    let mc = measured.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / n;
    let mcov = measured.iter().fold(Matrix2::zeros(), |a, p| {
        a + (p.coords - mc) * (p.coords - mc).transpose()
    }) / n;
    let (bc, bcov) = curves.moments();
    let scale = match scaling {
        Scaling::Free => (bcov.trace() / mcov.trace()).sqrt(),
        Scaling::Fixed => 1.0,
    };
    let axis = |c: &Matrix2<f64>| 0.5 * (2.0 * c[(0, 1)]).atan2(c[(0, 0)] - c[(1, 1)]);
    let theta0 = axis(&bcov) - axis(&mcov);
    (0..count)
        .map(|k| {
            let theta = theta0 + std::f64::consts::TAU * k as f64 / count as f64;
            let r = Similarity::planar(scale, theta, Vector2::zeros());
            Similarity {
                translation: bc.coords - r.rotation * mc * scale,
                ..r
            }
        })
        .collect()
}

/// A sum of squares below which the fit is exact to rounding: n (1e-13 L)², L the curves'
/// length.
fn floor(n: usize, curves: &BoundaryCurves) -> f64 {
    n as f64 * (1e-13 * curves.length()).powi(2)
}

/// Iterative closest points with the Appendix A closed form as the inner step: S never
/// increases; at most 50 iterations, stopping when S decreases by less than 1e-6 relatively
/// (the Gauss–Newton refinement takes it from there).
fn icp(
    measured: &[Point2<f64>],
    curves: &BoundaryCurves,
    t0: Similarity<2>,
    scaling: Scaling,
) -> Result<(Similarity<2>, f64, usize), CalibrationError> {
    let mut t = t0;
    let mut s = sum_squares(measured, curves, &t);
    let floor = floor(measured.len(), curves);
    let mut it = 0;
    while it < 50 && s > floor {
        it += 1;
        let feet: Vec<Point2<f64>> = measured.iter().map(|p| curves.foot(t.apply(p)).point).collect();
        let next = match match_planar(&feet, measured, scaling) {
            Ok(m) => m.transform,
            // Every foot on one point: this start has collapsed; keep what we have.
            Err(CalibrationError::Coincident { .. } | CalibrationError::RotationUndetermined { .. }) => break,
            Err(e) => return Err(e),
        };
        let s_next = sum_squares(measured, curves, &next);
        if s_next >= s {
            break;
        }
        let done = s - s_next <= 1e-6 * s;
        t = next;
        s = s_next;
        if done {
            break;
        }
    }
    Ok((t, s, it))
}

/// Gauss–Newton on the point-to-curve distances over the transform (and λ when `free_depth`),
/// with step halving so that S never increases; stops when S decreases by less than 1e-14
/// relatively, or at the rounding floor.
#[allow(clippy::too_many_arguments)]
fn refine(
    measured: &[Point2<f64>],
    outline: &Outline,
    curves: BoundaryCurves,
    t0: Similarity<2>,
    lambda0: f64,
    free_depth: bool,
    scaling: Scaling,
    max_iterations: usize,
) -> Result<(Similarity<2>, f64, BoundaryCurves, usize), CalibrationError> {
    let (mut t, mut lambda, mut curves) = (t0, lambda0, curves);
    let mut s = sum_squares(measured, &curves, &t);
    let floor = floor(measured.len(), &curves);
    // Parameters: (a, b, tx, ty) = (s cos θ, s sin θ, t) with the scale, (θ, tx, ty) without;
    // then λ.
    let np = match scaling {
        Scaling::Free => 4,
        Scaling::Fixed => 3,
    } + usize::from(free_depth);
    let pack = |t: &Similarity<2>, lambda: f64| -> DVector<f64> {
        let mut x = match scaling {
            Scaling::Free => {
                let th = t.angle();
                vec![
                    t.scale * th.cos(),
                    t.scale * th.sin(),
                    t.translation.x,
                    t.translation.y,
                ]
            }
            Scaling::Fixed => vec![t.angle(), t.translation.x, t.translation.y],
        };
        if free_depth {
            x.push(lambda);
        }
        DVector::from_vec(x)
    };
    let unpack = |x: &DVector<f64>| -> (Similarity<2>, f64) {
        let t = match scaling {
            Scaling::Free => Similarity {
                scale: x[0].hypot(x[1]),
                rotation: Similarity::planar(1.0, x[1].atan2(x[0]), Vector2::zeros()).rotation,
                translation: Vector2::new(x[2], x[3]),
            },
            Scaling::Fixed => Similarity::planar(1.0, x[0], Vector2::new(x[1], x[2])),
        };
        (t, if free_depth { x[np - 1] } else { lambda0 })
    };
    let mut it = 0;
    while it < max_iterations && s > floor {
        it += 1;
        let mut h = DMatrix::<f64>::zeros(np, np);
        let mut g = DVector::<f64>::zeros(np);
        let mut row = DVector::<f64>::zeros(np);
        for m in measured {
            let x = t.apply(m);
            let f = curves.foot(x);
            let n = f.normal;
            let r = n.dot(&(x - f.point));
            match scaling {
                Scaling::Free => {
                    row[0] = n.x * m.x + n.y * m.y;
                    row[1] = n.y * m.x - n.x * m.y;
                    row[2] = n.x;
                    row[3] = n.y;
                }
                Scaling::Fixed => {
                    let rm = t.rotation * m.coords * t.scale;
                    row[0] = -n.x * rm.y + n.y * rm.x;
                    row[1] = n.x;
                    row[2] = n.y;
                }
            }
            if free_depth {
                row[np - 1] = -n.dot(&outline.disp_at(&curves, &f));
            }
            h += &row * row.transpose();
            g -= &row * r;
        }
        let Some(step) = h.lu().solve(&g) else { break };
        let x0 = pack(&t, lambda);
        let mut mu = 1.0;
        let mut accepted = None;
        for _ in 0..12 {
            let (trial, l) = unpack(&(&x0 + &step * mu));
            let c = if free_depth {
                outline.curves(l)?
            } else {
                curves.clone()
            };
            let st = sum_squares(measured, &c, &trial);
            if st < s {
                accepted = Some((trial, l, c, st));
                break;
            }
            mu *= 0.5;
        }
        let Some((next, l, c, s_next)) = accepted else {
            break;
        };
        let done = s - s_next <= 1e-14 * s;
        (t, lambda, curves, s) = (next, l, c, s_next);
        if done {
            break;
        }
    }
    Ok((t, lambda, curves, it))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_points_on_a_square() {
        let sq = vec![
            Point2::new(0.0, 0.0),
            Point2::new(1.0, 0.0),
            Point2::new(1.0, 1.0),
            Point2::new(0.0, 1.0),
        ];
        let b = BoundaryCurves::new(vec![sq]).unwrap();
        let (p, d) = b.closest_point(Point2::new(0.5, -0.25));
        assert!((p - Point2::new(0.5, 0.0)).norm() < 1e-15 && (d - 0.25).abs() < 1e-15);
        let (p, d) = b.closest_point(Point2::new(0.5, 0.4));
        assert!((p - Point2::new(0.5, 0.0)).norm() < 1e-15 && (d - 0.4).abs() < 1e-15);
        let f = b.foot(Point2::new(1.3, 0.25));
        assert_eq!(f.segment, 1);
        assert!((f.tau - 0.25).abs() < 1e-15 && (f.normal - Vector2::new(1.0, 0.0)).norm() < 1e-15);
        let (c, m) = b.moments();
        assert!((c - Point2::new(0.5, 0.5)).norm() < 1e-15);
        // Perimeter moments of the unit square: ∮(x − ½)² ds / 4 = 1/6.
        assert!((m[(0, 0)] - 1.0 / 6.0).abs() < 1e-15 && m[(0, 1)].abs() < 1e-15);
    }

    #[test]
    fn a_free_amplitude_is_recovered() {
        // A unit circle "squeezed" by U = (−x, 0.3 y) at λ = 0.1, seen through a similarity.
        let n = 64;
        let rest: Vec<Point2<f64>> = (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                Point2::new(a.cos(), a.sin())
            })
            .collect();
        let outline = Outline {
            loops: vec![n],
            disp: rest.iter().map(|p| Vector2::new(-p.x, 0.3 * p.y)).collect(),
            rest,
        };
        let truth = outline.curves(0.1).unwrap();
        let photo = Similarity::planar(3.0, 0.2, Vector2::new(1.0, 2.0));
        let measured: Vec<Point2<f64>> = (0..200)
            .map(|k| {
                let seg = k % n;
                let tau = 0.37;
                let [a, b] = truth.segments[seg];
                photo.apply(&(truth.points[a] + (truth.points[b] - truth.points[a]) * tau))
            })
            .collect();
        let keep: Vec<usize> = (0..n).collect();
        for scaling in [Scaling::Free, Scaling::Fixed] {
            let opts = AlignOptions {
                scaling,
                initial: Some(if scaling == Scaling::Free {
                    photo.inverse()
                } else {
                    Similarity::planar(1.0, -0.2, Vector2::zeros())
                }),
                ..AlignOptions::default()
            };
            let m: Vec<Point2<f64>> = if scaling == Scaling::Free {
                measured.clone()
            } else {
                measured.iter().map(|p| Point2::from(p.coords / 3.0)).collect()
            };
            let (c, lambda) = align(&m, &outline, &keep, 0.5, true, &opts).unwrap();
            assert!((lambda - 0.1).abs() < 1e-8, "{scaling:?}: λ = {lambda}");
            assert!(c.rms < 1e-9, "{scaling:?}: rms {}", c.rms);
        }
    }
}
