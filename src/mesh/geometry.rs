//! Small geometry helpers shared by the mesh code (f64, nalgebra points).

use nalgebra::{Point, Point2, SVector};

/// Twice the signed area of the triangle (a, b, c): positive when counter-clockwise.
#[inline]
pub fn orient2d(a: &Point2<f64>, b: &Point2<f64>, c: &Point2<f64>) -> f64 {
    (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x)
}

/// Signed area of a closed polygon (shoelace formula); positive when counter-clockwise.
pub fn polygon_signed_area(points: &[Point2<f64>]) -> f64 {
    let n = points.len();
    let mut s = 0.0;
    for i in 0..n {
        let p = points[i];
        let q = points[(i + 1) % n];
        s += p.x * q.y - q.x * p.y;
    }
    0.5 * s
}

/// Axis-aligned bounding box (min, max) of a point set.
pub fn bounding_box(points: &[Point2<f64>]) -> (Point2<f64>, Point2<f64>) {
    let mut lo = Point2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in points {
        lo.x = lo.x.min(p.x);
        lo.y = lo.y.min(p.y);
        hi.x = hi.x.max(p.x);
        hi.y = hi.y.max(p.y);
    }
    (lo, hi)
}

/// Even-odd point-in-polygon test.
pub fn point_in_polygon(p: &Point2<f64>, poly: &[Point2<f64>]) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// If the closed segments (p1, p2) and (q1, q2) intersect, a point of their intersection.
/// Collinear overlaps count as intersections; touching at a shared endpoint is for the caller
/// to exclude.
pub fn segments_intersect(
    p1: &Point2<f64>,
    p2: &Point2<f64>,
    q1: &Point2<f64>,
    q2: &Point2<f64>,
) -> Option<Point2<f64>> {
    let d1 = orient2d(q1, q2, p1);
    let d2 = orient2d(q1, q2, p2);
    let d3 = orient2d(p1, p2, q1);
    let d4 = orient2d(p1, p2, q2);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        let t = d1 / (d1 - d2);
        return Some(p1 + (p2 - p1) * t);
    }
    let on = |a: &Point2<f64>, b: &Point2<f64>, c: &Point2<f64>| {
        c.x >= a.x.min(b.x) && c.x <= a.x.max(b.x) && c.y >= a.y.min(b.y) && c.y <= a.y.max(b.y)
    };
    if d1 == 0.0 && on(q1, q2, p1) {
        return Some(*p1);
    }
    if d2 == 0.0 && on(q1, q2, p2) {
        return Some(*p2);
    }
    if d3 == 0.0 && on(p1, p2, q1) {
        return Some(*q1);
    }
    if d4 == 0.0 && on(p1, p2, q2) {
        return Some(*q2);
    }
    None
}

/// A segment of a set of closed loops: (loop index, segment index within the loop).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SegmentId {
    pub loop_index: usize,
    pub segment: usize,
}

/// Finds a crossing between segments of closed polygonal loops (segments of one loop that share
/// an endpoint are adjacent and do not count). A sweep over x keeps this near O(s log s) for
/// well-spread outlines.
pub fn find_loop_crossing(loops: &[&[Point2<f64>]]) -> Option<(SegmentId, SegmentId, Point2<f64>)> {
    struct Seg {
        id: SegmentId,
        a: Point2<f64>,
        b: Point2<f64>,
        xmin: f64,
        xmax: f64,
        n: usize,
    }
    let mut segs = Vec::new();
    for (li, pts) in loops.iter().enumerate() {
        let n = pts.len();
        for i in 0..n {
            let a = pts[i];
            let b = pts[(i + 1) % n];
            segs.push(Seg {
                id: SegmentId {
                    loop_index: li,
                    segment: i,
                },
                a,
                b,
                xmin: a.x.min(b.x),
                xmax: a.x.max(b.x),
                n,
            });
        }
    }
    segs.sort_by(|s, t| s.xmin.total_cmp(&t.xmin));
    let mut active: Vec<usize> = Vec::new();
    for k in 0..segs.len() {
        let s = &segs[k];
        active.retain(|&j| segs[j].xmax >= s.xmin);
        for &j in &active {
            let t = &segs[j];
            if s.a.y.max(s.b.y) < t.a.y.min(t.b.y) || t.a.y.max(t.b.y) < s.a.y.min(s.b.y) {
                continue;
            }
            let adjacent = s.id.loop_index == t.id.loop_index && {
                let (i, j2, n) = (s.id.segment, t.id.segment, s.n);
                (i + 1) % n == j2 || (j2 + 1) % n == i
            };
            if adjacent {
                // Adjacent segments share one endpoint; they cross only if they fold back on
                // each other (collinear overlap beyond the shared vertex).
                let (shared, other_s, other_t) = if (s.id.segment + 1) % s.n == t.id.segment {
                    (s.b, s.a, t.b)
                } else {
                    (s.a, s.b, t.a)
                };
                if orient2d(&shared, &other_s, &other_t) == 0.0
                    && (other_s - shared).dot(&(other_t - shared)) > 0.0
                    && s.n > 2
                {
                    return Some((s.id, t.id, shared));
                }
                continue;
            }
            if let Some(p) = segments_intersect(&s.a, &s.b, &t.a, &t.b) {
                return Some((t.id, s.id, p));
            }
        }
        active.push(k);
    }
    None
}

/// [`find_loop_crossing`] as a validation step: the first crossing becomes
/// [`MeshError::SelfIntersecting`](super::MeshError::SelfIntersecting).
pub fn ensure_no_crossing(loops: &[&[Point2<f64>]]) -> Result<(), super::MeshError> {
    match find_loop_crossing(loops) {
        None => Ok(()),
        Some((a, b, x)) => Err(super::MeshError::SelfIntersecting {
            loop_a: a.loop_index,
            seg_a: a.segment,
            loop_b: b.loop_index,
            seg_b: b.segment,
            x: x.x,
            y: x.y,
        }),
    }
}

/// Dimension of the affine hull of `points` (0 for one point, 1 for collinear ones, …), with a
/// relative tolerance of 1e-9 of their extent.
pub fn affine_span<const D: usize>(points: &[Point<f64, D>]) -> usize {
    let Some(first) = points.first() else {
        return 0;
    };
    let mut basis: Vec<SVector<f64, D>> = Vec::new();
    let extent = points.iter().map(|p| (p - first).norm()).fold(0.0, f64::max);
    if extent == 0.0 {
        return 0;
    }
    // Greedy Gram–Schmidt on the offsets, largest residual first.
    let mut rest: Vec<SVector<f64, D>> = points.iter().map(|p| p - first).collect();
    while let Some((i, r)) = rest
        .iter()
        .enumerate()
        .map(|(i, v)| (i, v.norm()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
    {
        if r <= 1e-9 * extent || basis.len() == D {
            break;
        }
        let b = rest[i] / r;
        for v in rest.iter_mut() {
            *v -= b * b.dot(v);
        }
        basis.push(b);
    }
    basis.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64) -> Point2<f64> {
        Point2::new(x, y)
    }

    #[test]
    fn square_has_no_crossing_and_bowtie_has_one() {
        let sq = [p(0., 0.), p(1., 0.), p(1., 1.), p(0., 1.)];
        assert!(find_loop_crossing(&[&sq]).is_none());
        let bow = [p(0., 0.), p(1., 1.), p(1., 0.), p(0., 1.)];
        let (_, _, x) = find_loop_crossing(&[&bow]).expect("bow-tie crosses");
        assert!((x.x - 0.5).abs() < 1e-12 && (x.y - 0.5).abs() < 1e-12);
    }

    #[test]
    fn signed_area_and_inside() {
        let sq = [p(0., 0.), p(2., 0.), p(2., 1.), p(0., 1.)];
        assert_eq!(polygon_signed_area(&sq), 2.0);
        assert!(point_in_polygon(&p(1.0, 0.5), &sq));
        assert!(!point_in_polygon(&p(3.0, 0.5), &sq));
    }
}
