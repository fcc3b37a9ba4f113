//! The linear 4-node tetrahedron (thesis §6.1, (6.9)–(6.23)): linear shape functions, constant
//! strain, K_e = V Bᵀ D B with the isotropic D of (6.2)–(6.7).

use nalgebra::{Matrix3, Point3, SMatrix, SVector, Vector3};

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
    let (grad, volume) = tet4_gradients(&p);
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
    (b, volume)
}

/// The shape-function gradients ∇N_a (rows of J⁻¹ for nodes 1–3, minus their sum for node 0)
/// and the signed volume of a tetrahedron; non-finite gradients for a degenerate one.
fn tet4_gradients(p: &[Point3<f64>; 4]) -> ([Vector3<f64>; 4], f64) {
    let j = Matrix3::from_columns(&[p[1] - p[0], p[2] - p[0], p[3] - p[0]]);
    let det = j.determinant();
    let inv = j.try_inverse().unwrap_or_else(|| Matrix3::from_element(f64::NAN));
    let mut grad = [Vector3::zeros(); 4];
    for (a, g) in grad.iter_mut().enumerate().skip(1) {
        *g = inv.row(a - 1).transpose();
    }
    grad[0] = -(grad[1] + grad[2] + grad[3]);
    (grad, det / 6.0)
}

/// 12 × 12 element stiffness of a positively oriented tetrahedron: V Bᵀ D B, the element part
/// of the strain energy (6.8) summed in (6.23).
pub fn tet4_stiffness(p: [Point3<f64>; 4], material: &SolidMaterial) -> SMatrix<f64, 12, 12> {
    let mut out = [0.0; 144];
    tet4_stiffness_into(&p, material, &mut out);
    SMatrix::<f64, 12, 12>::from_row_slice(&out)
}

/// V Bᵀ D B written out for the isotropic D: the 3 × 3 block of nodes a, b is
/// V (λ ∇N_a ∇N_bᵀ + μ ∇N_b ∇N_aᵀ + μ (∇N_a · ∇N_b) I), about a tenth of the products of the
/// matrix form (the assembly of every refactorization computes it for each element). `out`
/// is row-major, 144 entries.
fn tet4_stiffness_into(p: &[Point3<f64>; 4], material: &SolidMaterial, out: &mut [f64]) {
    let (g, volume) = tet4_gradients(p);
    let (lambda, mu) = material.lame();
    let (lv, mv) = (lambda * volume, mu * volume);
    for a in 0..4 {
        for b in a..4 {
            let (ga, gb) = (&g[a], &g[b]);
            let dot = mv * ga.dot(gb);
            for i in 0..3 {
                for j in 0..3 {
                    let mut k = lv * ga[i] * gb[j] + mv * ga[j] * gb[i];
                    if i == j {
                        k += dot;
                    }
                    out[(3 * a + i) * 12 + 3 * b + j] = k;
                    out[(3 * b + j) * 12 + 3 * a + i] = k;
                }
            }
        }
    }
}

impl Element<3> for Tet4 {
    const NODES: usize = 4;
    const NAME: &'static str = "Tet4";
    type Material = SolidMaterial;

    fn stiffness(p: &[Point3<f64>], material: &SolidMaterial, out: &mut [f64]) {
        tet4_stiffness_into(&[p[0], p[1], p[2], p[3]], material, &mut out[..144]);
    }

    fn volume(p: &[Point3<f64>], _material: &SolidMaterial) -> f64 {
        let (a, b, c) = (p[1] - p[0], p[2] - p[0], p[3] - p[0]);
        a.dot(&b.cross(&c)) / 6.0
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
    fn the_written_out_stiffness_is_the_matrix_product() {
        let m = SolidMaterial::new(3.0e3, 0.4, 960.0).unwrap();
        for p in [
            tet(),
            [
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(1e-3, 0.0, 0.0),
                Point3::new(0.0, 2e-3, 0.0),
                Point3::new(3e-4, 4e-4, 5e-4),
            ],
        ] {
            let (b, v) = tet4_strain_matrix(p);
            let want = b.transpose() * m.isotropic_matrix() * b * v;
            let got = tet4_stiffness(p, &m);
            assert!(
                (got - want).norm() <= 1e-13 * want.norm(),
                "{}",
                (got - want).norm() / want.norm()
            );
            let mut flat = [0.0; 144];
            Tet4::stiffness(&p, &m, &mut flat);
            assert_eq!(SMatrix::<f64, 12, 12>::from_row_slice(&flat), got);
        }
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
