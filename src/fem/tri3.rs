//! The plane-stress 3-node triangle (constant strain triangle).

use nalgebra::{Point2, SMatrix};

use super::Material;

/// 6 × 6 element stiffness matrix of a 3-node plane-stress triangle, DOF order
/// (u0, v0, u1, v1, u2, v2): K_e = h A Bᵀ D B, the element part of the strain energy (3.2).
///
/// The triangle must be counter-clockwise with positive area (a validated mesh guarantees it).
pub fn tri3_stiffness(p: [Point2<f64>; 3], material: &Material) -> SMatrix<f64, 6, 6> {
    let (b, area) = tri3_strain_matrix(p);
    let d = material.plane_stress_matrix();
    b.transpose() * d * b * (material.thickness * area)
}

/// Strain-displacement matrix B (ε = B u_e) and area of a 3-node triangle.
pub fn tri3_strain_matrix(p: [Point2<f64>; 3]) -> (SMatrix<f64, 3, 6>, f64) {
    let [p0, p1, p2] = p;
    let area = 0.5 * ((p1.x - p0.x) * (p2.y - p0.y) - (p2.x - p0.x) * (p1.y - p0.y));
    let b = [p1.y - p2.y, p2.y - p0.y, p0.y - p1.y];
    let c = [p2.x - p1.x, p0.x - p2.x, p1.x - p0.x];
    let inv = 1.0 / (2.0 * area);
    let mut m = SMatrix::<f64, 3, 6>::zeros();
    for i in 0..3 {
        m[(0, 2 * i)] = b[i] * inv;
        m[(1, 2 * i + 1)] = c[i] * inv;
        m[(2, 2 * i)] = c[i] * inv;
        m[(2, 2 * i + 1)] = b[i] * inv;
    }
    (m, area)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_stiffness_is_symmetric_with_rigid_null_space() {
        let p = [
            Point2::new(0.1, 0.0),
            Point2::new(1.0, 0.2),
            Point2::new(0.3, 0.9),
        ];
        let k = tri3_stiffness(p, &Material::new(2.0e5, 0.3, 0.01, 0.0).unwrap());
        assert!((k - k.transpose()).norm() < 1e-9 * k.norm());
        let mut rot = SMatrix::<f64, 6, 1>::zeros();
        for i in 0..3 {
            rot[2 * i] = -p[i].y;
            rot[2 * i + 1] = p[i].x;
        }
        assert!((k * rot).norm() < 1e-10 * k.norm() * rot.norm());
        let tx = SMatrix::<f64, 6, 1>::from_row_slice(&[1., 0., 1., 0., 1., 0.]);
        assert!((k * tx).norm() < 1e-10 * k.norm());
    }
}
