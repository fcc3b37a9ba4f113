//! Element quality measures for 3-node triangles.

use nalgebra::Point2;

use super::TriMesh2d;

/// Quality of one triangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleQuality {
    /// Smallest interior angle in degrees (60 for an equilateral triangle).
    pub min_angle_deg: f64,
    /// Largest interior angle in degrees.
    pub max_angle_deg: f64,
    /// Radius ratio 2·r_in / r_circ, in (0, 1]; 1 for an equilateral triangle.
    pub radius_ratio: f64,
}

/// Quality of the triangle with corners `a`, `b`, `c`.
pub fn triangle_quality(a: &Point2<f64>, b: &Point2<f64>, c: &Point2<f64>) -> TriangleQuality {
    let la = (c - b).norm();
    let lb = (a - c).norm();
    let lc = (b - a).norm();
    let angle = |opp: f64, s1: f64, s2: f64| {
        ((s1 * s1 + s2 * s2 - opp * opp) / (2.0 * s1 * s2))
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    };
    let angles = [angle(la, lb, lc), angle(lb, la, lc), angle(lc, la, lb)];
    let area = 0.5 * ((b - a).perp(&(c - a))).abs();
    let s = 0.5 * (la + lb + lc);
    let r_in = area / s;
    let r_circ = la * lb * lc / (4.0 * area);
    TriangleQuality {
        min_angle_deg: angles.iter().copied().fold(f64::INFINITY, f64::min),
        max_angle_deg: angles.iter().copied().fold(0.0, f64::max),
        radius_ratio: 2.0 * r_in / r_circ,
    }
}

/// Summary of element quality over a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshQuality {
    pub min_angle_deg: f64,
    pub max_angle_deg: f64,
    pub min_radius_ratio: f64,
    pub mean_radius_ratio: f64,
}

impl TriMesh2d {
    /// Quality of triangle `t`.
    pub fn triangle_quality(&self, t: usize) -> TriangleQuality {
        let [a, b, c] = self.triangles()[t].map(|v| self.vertices()[v]);
        triangle_quality(&a, &b, &c)
    }

    /// Quality summary over all triangles.
    pub fn quality(&self) -> MeshQuality {
        let mut q = MeshQuality {
            min_angle_deg: f64::INFINITY,
            max_angle_deg: 0.0,
            min_radius_ratio: f64::INFINITY,
            mean_radius_ratio: 0.0,
        };
        for t in 0..self.num_triangles() {
            let e = self.triangle_quality(t);
            q.min_angle_deg = q.min_angle_deg.min(e.min_angle_deg);
            q.max_angle_deg = q.max_angle_deg.max(e.max_angle_deg);
            q.min_radius_ratio = q.min_radius_ratio.min(e.radius_ratio);
            q.mean_radius_ratio += e.radius_ratio;
        }
        q.mean_radius_ratio /= self.num_triangles() as f64;
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equilateral_is_perfect() {
        let q = triangle_quality(
            &Point2::new(0.0, 0.0),
            &Point2::new(1.0, 0.0),
            &Point2::new(0.5, 3f64.sqrt() / 2.0),
        );
        assert!((q.min_angle_deg - 60.0).abs() < 1e-9);
        assert!((q.radius_ratio - 1.0).abs() < 1e-12);
    }

    #[test]
    fn right_isoceles() {
        let q = triangle_quality(
            &Point2::new(0.0, 0.0),
            &Point2::new(1.0, 0.0),
            &Point2::new(0.0, 1.0),
        );
        assert!((q.min_angle_deg - 45.0).abs() < 1e-9);
        assert!((q.max_angle_deg - 90.0).abs() < 1e-9);
    }
}
