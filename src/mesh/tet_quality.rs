//! Element quality measures for 4-node tetrahedra: dihedral angles and the radius ratio.

use nalgebra::{Point3, Vector3};

use super::TetMesh3d;

/// Quality of one tetrahedron.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetElementQuality {
    /// Smallest of the six dihedral angles, in degrees (70.53 for a regular tetrahedron).
    pub min_dihedral_deg: f64,
    /// Largest of the six dihedral angles, in degrees.
    pub max_dihedral_deg: f64,
    /// Radius ratio 3·r_in / r_circ, in (0, 1]; 1 for a regular tetrahedron.
    pub radius_ratio: f64,
}

/// The six dihedral angles of the tetrahedron `p`, in degrees, at the edges
/// (0,1), (0,2), (0,3), (1,2), (1,3), (2,3).
///
/// The angle at edge (i, j) is π minus the angle between the outward normals of the two
/// faces that meet there (the faces opposite the other two vertices k and l).
pub fn dihedral_angles_deg(p: &[Point3<f64>; 4]) -> [f64; 6] {
    // Outward area normal of the face opposite vertex m.
    let normal = |m: usize| -> Vector3<f64> {
        let o: Vec<usize> = (0..4).filter(|&k| k != m).collect();
        let n = (p[o[1]] - p[o[0]]).cross(&(p[o[2]] - p[o[0]]));
        if n.dot(&(p[m] - p[o[0]])) > 0.0 { -n } else { n }
    };
    let n = [normal(0), normal(1), normal(2), normal(3)];
    let edges = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];
    edges.map(|(i, j)| {
        let (k, l) = {
            let mut o = (0..4).filter(|&m| m != i && m != j);
            (o.next().unwrap_or(0), o.next().unwrap_or(0))
        };
        let c = n[k].dot(&n[l]) / (n[k].norm() * n[l].norm());
        180.0 - c.clamp(-1.0, 1.0).acos().to_degrees()
    })
}

/// Quality of the tetrahedron with corners `p` (in either orientation).
pub fn tet_quality(p: &[Point3<f64>; 4]) -> TetElementQuality {
    let angles = dihedral_angles_deg(p);
    let (a, b, c) = (p[1] - p[0], p[2] - p[0], p[3] - p[0]);
    let six_v = a.dot(&b.cross(&c));
    let area = |i: usize, j: usize, k: usize| 0.5 * (p[j] - p[i]).cross(&(p[k] - p[i])).norm();
    let faces = area(1, 2, 3) + area(0, 2, 3) + area(0, 1, 3) + area(0, 1, 2);
    let r_in = 0.5 * six_v.abs() / faces;
    let r_circ =
        (a.norm_squared() * b.cross(&c) + b.norm_squared() * c.cross(&a) + c.norm_squared() * a.cross(&b))
            .norm()
            / (2.0 * six_v.abs());
    TetElementQuality {
        min_dihedral_deg: angles.iter().copied().fold(f64::INFINITY, f64::min),
        max_dihedral_deg: angles.iter().copied().fold(0.0, f64::max),
        radius_ratio: 3.0 * r_in / r_circ,
    }
}

/// Summary of element quality over a tetrahedral mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetQuality {
    /// Smallest dihedral angle of any tetrahedron (degrees).
    pub min_dihedral_deg: f64,
    /// Largest dihedral angle of any tetrahedron (degrees).
    pub max_dihedral_deg: f64,
    /// Smallest radius ratio 3·r_in / r_circ of any tetrahedron.
    pub min_radius_ratio: f64,
    /// Mean radius ratio over the tetrahedra.
    pub mean_radius_ratio: f64,
}

impl TetMesh3d {
    /// Quality of tetrahedron `t`.
    pub fn tet_quality(&self, t: usize) -> TetElementQuality {
        tet_quality(&self.tet_points(t))
    }

    /// Quality summary over all tetrahedra.
    pub fn quality(&self) -> TetQuality {
        let mut q = TetQuality {
            min_dihedral_deg: f64::INFINITY,
            max_dihedral_deg: 0.0,
            min_radius_ratio: f64::INFINITY,
            mean_radius_ratio: 0.0,
        };
        for t in 0..self.num_tets() {
            let e = self.tet_quality(t);
            q.min_dihedral_deg = q.min_dihedral_deg.min(e.min_dihedral_deg);
            q.max_dihedral_deg = q.max_dihedral_deg.max(e.max_dihedral_deg);
            q.min_radius_ratio = q.min_radius_ratio.min(e.radius_ratio);
            q.mean_radius_ratio += e.radius_ratio;
        }
        q.mean_radius_ratio /= self.num_tets() as f64;
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_tet_is_perfect() {
        let s = 1.0 / 2f64.sqrt();
        let p = [
            Point3::new(1.0, 0.0, -s),
            Point3::new(-1.0, 0.0, -s),
            Point3::new(0.0, 1.0, s),
            Point3::new(0.0, -1.0, s),
        ];
        let q = tet_quality(&p);
        let expect = (1.0f64 / 3.0).acos().to_degrees();
        assert!((q.min_dihedral_deg - expect).abs() < 1e-9);
        assert!((q.max_dihedral_deg - expect).abs() < 1e-9);
        assert!((q.radius_ratio - 1.0).abs() < 1e-12);
    }

    #[test]
    fn corner_tet_has_right_angles() {
        let p = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(0.0, 0.0, 1.0),
        ];
        let a = dihedral_angles_deg(&p);
        for k in [0, 1, 2] {
            assert!((a[k] - 90.0).abs() < 1e-9, "{a:?}");
        }
        let other = (1.0f64 / 3f64.sqrt()).acos().to_degrees();
        for k in [3, 4, 5] {
            assert!((a[k] - other).abs() < 1e-9, "{a:?}");
        }
    }
}
