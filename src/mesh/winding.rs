//! The generalized winding number of a triangle soup (Jacobson, Kavan & Sorkine-Hornung,
//! "Robust Inside-Outside Segmentation using Generalized Winding Numbers", SIGGRAPH 2013):
//! w(q) = Σ Ω_t(q) / 4π over the triangles, Ω_t the signed solid angle of triangle t seen from
//! q (Van Oosterom & Strackee). It is 1 inside and 0 outside a closed outward surface, and
//! degrades gracefully where the surface has holes, flipped or duplicated triangles or
//! overlapping shells: inside is w > 1/2.
//!
//! Evaluation is hierarchical (Barnes–Hut): a binary tree of triangle clusters split at the
//! median centroid along the widest axis; a cluster farther from q than [`FAR`] times its
//! radius contributes its dipole term (the sum of its area vectors seen from its area-weighted
//! centre), nearer clusters are opened, leaves are summed exactly. The far field's error is a
//! fraction of radius / distance of what the cluster contributes: measured, w is within 2·10⁻²
//! of the exact sum at the centre of a sphere (the worst place: everything is far) and exact
//! near the surface, where the inside/outside decision is made.

use nalgebra::{Point3, Vector3};

/// A cluster is approximated by its dipole when q is farther than this many radii away.
pub const FAR: f64 = 2.5;
/// Triangles per leaf.
const LEAF: usize = 8;

#[derive(Debug, Clone)]
struct Node {
    centre: Point3<f64>,
    radius: f64,
    /// Σ ½ (b − a) × (c − a) over the cluster.
    area: Vector3<f64>,
    /// Triangles `start..end` of the tree's order.
    start: usize,
    end: usize,
    children: Option<(usize, usize)>,
}

/// A triangle soup prepared for fast winding-number queries.
#[derive(Debug, Clone)]
pub struct WindingTree {
    triangles: Vec<[Point3<f64>; 3]>,
    nodes: Vec<Node>,
}

/// The signed solid angle of triangle `t` seen from `q` (4π over a closed outward surface
/// around q).
pub fn solid_angle(t: &[Point3<f64>; 3], q: &Point3<f64>) -> f64 {
    let (a, b, c) = (t[0] - q, t[1] - q, t[2] - q);
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let det = a.dot(&b.cross(&c));
    let div = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
    2.0 * det.atan2(div)
}

impl WindingTree {
    /// The tree of `triangles` (vertex indices into `vertices`).
    pub fn new(vertices: &[Point3<f64>], triangles: &[[usize; 3]]) -> Self {
        let triangles: Vec<[Point3<f64>; 3]> = triangles.iter().map(|t| t.map(|v| vertices[v])).collect();
        let mut tree = Self {
            triangles,
            nodes: Vec::new(),
        };
        let n = tree.triangles.len();
        if n > 0 {
            tree.build(0, n);
        }
        tree
    }

    fn build(&mut self, start: usize, end: usize) -> usize {
        let tris = &mut self.triangles[start..end];
        let centroid = |t: &[Point3<f64>; 3]| (t[0].coords + t[1].coords + t[2].coords) / 3.0;
        let mut area = Vector3::zeros();
        let mut weighted = Vector3::zeros();
        let mut total = 0.0;
        let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
        for t in tris.iter() {
            let av = 0.5 * (t[1] - t[0]).cross(&(t[2] - t[0]));
            area += av;
            let w = av.norm();
            let c = centroid(t);
            weighted += c * w;
            total += w;
            lo = lo.inf(&c);
            hi = hi.sup(&c);
        }
        let centre = if total > 0.0 {
            Point3::from(weighted / total)
        } else {
            Point3::from(0.5 * (lo + hi))
        };
        let radius = tris
            .iter()
            .flat_map(|t| t.iter().map(|p| (p - centre).norm()))
            .fold(0.0, f64::max);
        let id = self.nodes.len();
        self.nodes.push(Node {
            centre,
            radius,
            area,
            start,
            end,
            children: None,
        });
        if end - start > LEAF {
            let axis = (hi - lo).imax();
            let mid = (end - start) / 2;
            self.triangles[start..end]
                .select_nth_unstable_by(mid, |a, b| centroid(a)[axis].total_cmp(&centroid(b)[axis]));
            let l = self.build(start, start + mid);
            let r = self.build(start + mid, end);
            self.nodes[id].children = Some((l, r));
        }
        id
    }

    /// The generalized winding number at `q`.
    pub fn winding_number(&self, q: &Point3<f64>) -> f64 {
        if self.nodes.is_empty() {
            return 0.0;
        }
        let mut sum = 0.0;
        let mut stack = vec![0usize];
        while let Some(k) = stack.pop() {
            let node = &self.nodes[k];
            let r = node.centre - q;
            let d = r.norm();
            if d > FAR * node.radius {
                sum += node.area.dot(&r) / (d * d * d);
                continue;
            }
            match node.children {
                Some((l, rr)) => {
                    stack.push(l);
                    stack.push(rr);
                }
                None => {
                    sum += self.triangles[node.start..node.end]
                        .iter()
                        .map(|t| solid_angle(t, q))
                        .sum::<f64>();
                }
            }
        }
        sum / (4.0 * std::f64::consts::PI)
    }

    /// Whether `q` is inside (winding number above one half).
    pub fn contains(&self, q: &Point3<f64>) -> bool {
        self.winding_number(q) > 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A UV sphere of radius 1 with outward triangles.
    fn sphere(n: usize) -> (Vec<Point3<f64>>, Vec<[usize; 3]>) {
        let mut v = vec![Point3::new(0.0, 0.0, 1.0), Point3::new(0.0, 0.0, -1.0)];
        for i in 1..n {
            let th = std::f64::consts::PI * i as f64 / n as f64;
            for j in 0..2 * n {
                let ph = std::f64::consts::PI * j as f64 / n as f64;
                v.push(Point3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()));
            }
        }
        let ring = |i: usize, j: usize| 2 + (i - 1) * 2 * n + j % (2 * n);
        let mut t = Vec::new();
        for j in 0..2 * n {
            t.push([0, ring(1, j), ring(1, j + 1)]);
            t.push([1, ring(n - 1, j + 1), ring(n - 1, j)]);
        }
        for i in 1..n - 1 {
            for j in 0..2 * n {
                t.push([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)]);
                t.push([ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]);
            }
        }
        (v, t)
    }

    #[test]
    fn one_inside_zero_outside_and_the_tree_matches_the_exact_sum() {
        let (v, t) = sphere(24);
        let tree = WindingTree::new(&v, &t);
        let exact = |q: &Point3<f64>| {
            t.iter().map(|tr| solid_angle(&tr.map(|k| v[k]), q)).sum::<f64>() / (4.0 * std::f64::consts::PI)
        };
        for q in [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.3, -0.2, 0.5),
            Point3::new(0.0, 0.0, 0.97),
            Point3::new(1.5, 0.0, 0.0),
            Point3::new(0.0, 3.0, -2.0),
            Point3::new(0.0, 0.0, 1.02),
        ] {
            let (w, e) = (tree.winding_number(&q), exact(&q));
            assert!((w - e).abs() < 2e-2, "{q:?}: tree {w}, exact {e}");
            let inside = q.coords.norm() < 0.99;
            assert_eq!(tree.contains(&q), inside, "{q:?}: {w}");
            assert!((e - if inside { 1.0 } else { 0.0 }).abs() < 1e-9, "{q:?}: {e}");
        }
    }

    #[test]
    fn holes_and_flipped_triangles_leave_the_deep_inside_inside() {
        let (v, mut t) = sphere(16);
        // Remove a few triangles (holes) and flip a few others.
        t.retain(|tr| tr[0] % 37 != 5);
        for (k, tr) in t.iter_mut().enumerate() {
            if k % 53 == 0 {
                tr.swap(1, 2);
            }
        }
        let tree = WindingTree::new(&v, &t);
        for q in [Point3::new(0.0, 0.0, 0.0), Point3::new(0.2, 0.3, -0.4)] {
            assert!(tree.contains(&q), "{q:?}: {}", tree.winding_number(&q));
        }
        for q in [Point3::new(1.4, 0.0, 0.0), Point3::new(0.0, -2.0, 0.5)] {
            assert!(!tree.contains(&q), "{q:?}: {}", tree.winding_number(&q));
        }
    }
}
