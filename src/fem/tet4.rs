//! The linear 4-node tetrahedron (thesis §6.1, (6.9)–(6.23)): linear shape functions, constant
//! strain, K_e = V Bᵀ D B with the isotropic D of (6.2)–(6.7).

use nalgebra::{Matrix3, Point3, SMatrix, SVector};

use super::element::{Element, FeMesh};
use super::material::SolidMaterial;
use crate::mesh::TetMesh3d;

/// The linear tetrahedron ("Tet4").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tet4;

/// Strain-displacement matrix B (ε = B u_e, ε = (εx, εy, εz, γxy, γyz, γzx) as in (6.1)) and
/// signed volume of a tetrahedron p0 p1 p2 p3 (positive when det[p1−p0, p2−p0, p3−p0] > 0).
///
/// The gradients of the linear shape functions (6.9)–(6.12) are the rows of J⁻¹ for nodes 1–3,
/// J = [p1−p0, p2−p0, p3−p0], and minus their sum for node 0. A degenerate tetrahedron gives
/// a zero volume and non-finite B (a validated mesh has none).
pub fn tet4_strain_matrix(p: [Point3<f64>; 4]) -> (SMatrix<f64, 6, 12>, f64) {
    let j = Matrix3::from_columns(&[p[1] - p[0], p[2] - p[0], p[3] - p[0]]);
    let det = j.determinant();
    let inv = j.try_inverse().unwrap_or_else(|| Matrix3::from_element(f64::NAN));
    let mut grad = [SVector::<f64, 3>::zeros(); 4];
    for (a, g) in grad.iter_mut().enumerate().skip(1) {
        *g = inv.row(a - 1).transpose();
    }
    grad[0] = -(grad[1] + grad[2] + grad[3]);
    let mut b = SMatrix::<f64, 6, 12>::zeros();
    for (a, g) in grad.iter().enumerate() {
        let c = 3 * a;
        b[(0, c)] = g.x;
        b[(1, c + 1)] = g.y;
        b[(2, c + 2)] = g.z;
        b[(3, c)] = g.y;
        b[(3, c + 1)] = g.x;
        b[(4, c + 1)] = g.z;
        b[(4, c + 2)] = g.y;
        b[(5, c)] = g.z;
        b[(5, c + 2)] = g.x;
    }
    (b, det / 6.0)
}

/// 12 × 12 element stiffness of a positively oriented tetrahedron: V Bᵀ D B, the element part
/// of the strain energy (6.8) summed in (6.23).
pub fn tet4_stiffness(p: [Point3<f64>; 4], material: &SolidMaterial) -> SMatrix<f64, 12, 12> {
    let (b, volume) = tet4_strain_matrix(p);
    b.transpose() * material.isotropic_matrix() * b * volume
}

impl Element<3> for Tet4 {
    const NODES: usize = 4;
    const NAME: &'static str = "Tet4";
    type Material = SolidMaterial;

    fn stiffness(p: &[Point3<f64>], material: &SolidMaterial, out: &mut [f64]) {
        let ke = tet4_stiffness([p[0], p[1], p[2], p[3]], material);
        for i in 0..12 {
            for j in 0..12 {
                out[i * 12 + j] = ke[(i, j)];
            }
        }
    }

    fn volume(p: &[Point3<f64>], _material: &SolidMaterial) -> f64 {
        tet4_strain_matrix([p[0], p[1], p[2], p[3]]).1
    }

    fn strain_energy_density(p: &[Point3<f64>], material: &SolidMaterial, u: &[f64]) -> f64 {
        let (b, _) = tet4_strain_matrix([p[0], p[1], p[2], p[3]]);
        let ue = SVector::<f64, 12>::from_fn(|i, _| u[i]);
        let eps: SVector<f64, 6> = b * ue;
        0.5 * eps.dot(&(material.isotropic_matrix() * eps))
    }
}

impl FeMesh<3> for TetMesh3d {
    type Element = Tet4;

    fn vertices(&self) -> &[Point3<f64>] {
        TetMesh3d::vertices(self)
    }

    fn num_elements(&self) -> usize {
        self.num_tets()
    }

    fn element(&self, e: usize) -> &[usize] {
        &self.tets()[e]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tet() -> [Point3<f64>; 4] {
        [
            Point3::new(0.1, 0.0, 0.05),
            Point3::new(1.0, 0.2, -0.1),
            Point3::new(0.3, 0.9, 0.2),
            Point3::new(0.2, 0.3, 1.1),
        ]
    }

    #[test]
    fn element_stiffness_is_symmetric_with_six_rigid_modes() {
        let p = tet();
        let k = tet4_stiffness(p, &SolidMaterial::new(2.0e5, 0.3, 0.0).unwrap());
        assert!((k - k.transpose()).norm() < 1e-10 * k.norm());
        // (6.33): three translations and three rotations.
        let mut modes = Vec::new();
        for axis in 0..3 {
            let mut t = SVector::<f64, 12>::zeros();
            for a in 0..4 {
                t[3 * a + axis] = 1.0;
            }
            modes.push(t);
        }
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            let mut r = SVector::<f64, 12>::zeros();
            for a in 0..4 {
                // rotation in the (i, j) plane: u_i = x_j, u_j = −x_i.
                r[3 * a + i] = p[a][j];
                r[3 * a + j] = -p[a][i];
            }
            modes.push(r);
        }
        for m in &modes {
            assert!((k * m).norm() < 1e-10 * k.norm() * m.norm(), "{}", (k * m).norm());
        }
        // Rank 6: the other eigenvalues are clearly positive.
        let ev = k.symmetric_eigenvalues();
        let mut v: Vec<f64> = ev.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        assert!(v[5].abs() < 1e-9 * v[11]);
        assert!(v[6] > 1e-6 * v[11]);
    }

    #[test]
    fn a_uniform_strain_gives_the_analytic_energy_density() {
        // u = ε0 x: εx = ε0, others zero → U0 = ½ (λ + 2μ) ε0².
        let p = tet();
        let m = SolidMaterial::new(1.0e6, 0.25, 0.0).unwrap();
        let e0 = 1e-3;
        let mut u = [0.0; 12];
        for a in 0..4 {
            u[3 * a] = e0 * p[a].x;
        }
        let (lambda, mu) = m.lame();
        let want = 0.5 * (lambda + 2.0 * mu) * e0 * e0;
        let got = Tet4::strain_energy_density(&p, &m, &u);
        assert!((got - want).abs() < 1e-12 * want);
        // Volume of the element against a direct triple product.
        let v = (p[1] - p[0]).cross(&(p[2] - p[0])).dot(&(p[3] - p[0])) / 6.0;
        assert!((Tet4::volume(&p, &m) - v).abs() < 1e-15);
    }
}
