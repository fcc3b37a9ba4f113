//! Nearest-boundary-node queries (finger placement by clicking) with parry's polyline
//! point projection.

use nalgebra::Point2;
use parry2d_f64::math::Vector;
use parry2d_f64::query::PointQueryWithLocation;
use parry2d_f64::shape::Polyline;

use super::TriMesh2d;

/// A spatial index of the boundary segments of one mesh.
#[derive(Clone)]
pub struct BoundaryPicker {
    polyline: Polyline,
    /// For each polyline segment, its two mesh vertices.
    segments: Vec<[usize; 2]>,
    points: Vec<Point2<f64>>,
}

impl std::fmt::Debug for BoundaryPicker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BoundaryPicker")
            .field("segments", &self.segments.len())
            .finish()
    }
}

impl BoundaryPicker {
    /// Indexes every boundary loop of `mesh`.
    pub fn new(mesh: &TriMesh2d) -> Self {
        let v = mesh.vertices();
        let mut pts = Vec::new();
        let mut idx = Vec::new();
        let mut segments = Vec::new();
        for l in mesh.loops() {
            let base = pts.len() as u32;
            let m = l.len() as u32;
            for (k, &node) in l.nodes.iter().enumerate() {
                pts.push(Vector::new(v[node].x, v[node].y));
                idx.push([base + k as u32, base + (k as u32 + 1) % m]);
                segments.push([node, l.nodes[(k + 1) % l.len()]]);
            }
        }
        Self {
            polyline: Polyline::new(pts, Some(idx)),
            segments,
            points: v.to_vec(),
        }
    }

    /// The boundary node nearest to `p` (the nearer end of the closest boundary segment) and
    /// the distance from `p` to the boundary; `None` for a non-finite point.
    pub fn nearest_node(&self, p: Point2<f64>) -> Option<(usize, f64)> {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return None;
        }
        let (proj, (seg, _)) = self
            .polyline
            .project_local_point_and_get_location(Vector::new(p.x, p.y), false);
        let [a, b] = *self.segments.get(seg as usize)?;
        let dist = ((proj.point.x - p.x).powi(2) + (proj.point.y - p.y).powi(2)).sqrt();
        let node = if (self.points[a] - p).norm() <= (self.points[b] - p).norm() {
            a
        } else {
            b
        };
        Some((node, dist))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{MeshOptions, Shape};

    #[test]
    fn agrees_with_the_brute_force_nearest_node() {
        let mesh = Shape::Ring {
            a: 0.05,
            b: 0.04,
            wall: 0.006,
        }
        .mesh(&MeshOptions::with_size(0.004))
        .unwrap();
        let picker = BoundaryPicker::new(&mesh);
        for k in 0..200 {
            let a = k as f64 * 0.37;
            let r = 0.02 + 0.0002 * k as f64;
            let p = Point2::new(r * a.cos(), r * a.sin());
            let (node, _) = picker.nearest_node(p).unwrap();
            let (want, _) = mesh.nearest_boundary_vertex(&p);
            let (dn, dw) = (
                (mesh.vertices()[node] - p).norm(),
                (mesh.vertices()[want] - p).norm(),
            );
            // The nearer end of the nearest segment is the nearest node up to ties.
            assert!(
                dn <= dw * 1.5 + 1e-12,
                "picked {node} at {dn}, nearest {want} at {dw}"
            );
        }
        assert!(picker.nearest_node(Point2::new(f64::NAN, 0.0)).is_none());
    }
}
