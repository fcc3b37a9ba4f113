//! The rigid-body null space of K in any dimension: D translations and D(D−1)/2 linearised
//! rotations — (3.4) in the plane (three modes), (6.33) in space (six modes).

use nalgebra::{Point, SVector};

/// Number of rigid-body modes of a body in `dim` dimensions: D(D+1)/2 (3 in 2D, 6 in 3D).
pub const fn rigid_mode_count(dim: usize) -> usize {
    dim * (dim + 1) / 2
}

/// An orthonormal basis of the rigid displacement fields of a mesh in `D` dimensions: the `D`
/// translations, then the linearised rotations about the vertex centroid (one per coordinate
/// plane (i, j), i < j: u_i = −(x_j − c_j), u_j = x_i − c_i), orthonormalised by
/// Gram–Schmidt as (3.5) arranges. The translations are orthogonal to the rotations because the
/// rotations are taken about the centroid.
#[derive(Debug, Clone)]
pub struct RigidModes<const D: usize> {
    /// Basis vectors, each of length D n: translations first, then rotations.
    basis: Vec<Vec<f64>>,
    /// Centre used for the rotation fields.
    center: Point<f64, D>,
    /// Vertex positions relative to the centre (D n), for resultants.
    offsets: Vec<f64>,
}

/// The three rigid modes of a planar mesh (3.4).
pub type RigidModes2d = RigidModes<2>;
/// The six rigid modes of a solid (6.33).
pub type RigidModes3d = RigidModes<3>;

/// The resultant of a nodal load: total force and moment about the vertex centroid.
#[derive(Debug, Clone, PartialEq)]
pub struct Resultant<const D: usize> {
    /// Total force Σ f_k (N).
    pub force: SVector<f64, D>,
    /// Total moment about the centroid (N·m): one component (about z) in 2D, the axial vector
    /// (Mx, My, Mz) in 3D.
    pub moment: Vec<f64>,
}

/// The coordinate planes (i, j), i < j, of `D`-space: one rotation each.
fn planes(d: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..d).flat_map(move |i| (i + 1..d).map(move |j| (i, j)))
}

impl<const D: usize> RigidModes<D> {
    /// Rigid modes for a set of vertices (not all on one line).
    pub fn new(vertices: &[Point<f64, D>]) -> Self {
        let n = vertices.len();
        let mut c = SVector::<f64, D>::zeros();
        for p in vertices {
            c += p.coords;
        }
        let center = Point::from(c / n as f64);
        let s = 1.0 / (n as f64).sqrt();
        let mut basis = Vec::with_capacity(rigid_mode_count(D));
        for axis in 0..D {
            let mut t = vec![0.0; D * n];
            for k in 0..n {
                t[D * k + axis] = s;
            }
            basis.push(t);
        }
        for (i, j) in planes(D) {
            let mut r = vec![0.0; D * n];
            for (k, p) in vertices.iter().enumerate() {
                r[D * k + i] = -(p[j] - center[j]);
                r[D * k + j] = p[i] - center[i];
            }
            // Gram–Schmidt against the rotations already in the basis (twice, for round-off).
            for _ in 0..2 {
                for b in &basis[D..] {
                    let w = dot(b, &r);
                    for (x, bk) in r.iter_mut().zip(b) {
                        *x -= w * bk;
                    }
                }
            }
            let rn = node_grouped_norm::<D>(&r);
            for x in r.iter_mut() {
                *x /= rn;
            }
            basis.push(r);
        }
        let offsets = vertices
            .iter()
            .flat_map(|p| (0..D).map(move |c| p[c] - center[c]))
            .collect();
        Self {
            basis,
            center,
            offsets,
        }
    }

    /// The orthonormal basis vectors (translations, then rotations).
    pub fn basis(&self) -> &[Vec<f64>] {
        &self.basis
    }

    /// Number of modes, D(D+1)/2.
    pub fn len(&self) -> usize {
        self.basis.len()
    }

    /// Never empty; provided for API symmetry.
    pub fn is_empty(&self) -> bool {
        self.basis.is_empty()
    }

    /// The point about which the rotation modes turn (the vertex centroid).
    pub fn center(&self) -> Point<f64, D> {
        self.center
    }

    /// Components of `v` along the basis vectors.
    pub fn coefficients(&self, v: &[f64]) -> Vec<f64> {
        self.basis.iter().map(|b| dot(b, v)).collect()
    }

    /// The rows of the basis at node k: `rows[c][m]` is mode m's component c at node k.
    pub fn rows(&self, k: usize) -> [Vec<f64>; D] {
        std::array::from_fn(|c| self.basis.iter().map(|b| b[D * k + c]).collect())
    }

    /// Removes the rigid part of `v` in place (orthogonal projection onto the range of K).
    pub fn project_out(&self, v: &mut [f64]) {
        let c = self.coefficients(v);
        for (b, ck) in self.basis.iter().zip(c) {
            for (x, bk) in v.iter_mut().zip(b) {
                *x -= ck * bk;
            }
        }
    }

    /// Resultant of a nodal load vector: total force and moment about [`Self::center`].
    pub fn resultant(&self, load: &[f64]) -> Resultant<D> {
        let mut force = SVector::<f64, D>::zeros();
        let mut planar = vec![0.0; rigid_mode_count(D) - D];
        for (f, p) in load.chunks_exact(D).zip(self.offsets.chunks_exact(D)) {
            for c in 0..D {
                force[c] += f[c];
            }
            for (m, (i, j)) in planes(D).enumerate() {
                planar[m] += p[i] * f[j] - p[j] * f[i];
            }
        }
        let moment = match D {
            // The single plane (x, y): the moment about z.
            2 => planar,
            // Planes (x,y), (x,z), (y,z) → (Mx, My, Mz) = (M_yz, −M_xz, M_xy).
            3 => vec![planar[2], -planar[1], planar[0]],
            _ => planar,
        };
        Resultant { force, moment }
    }
}

/// ‖v‖ summing each node's squared components first (the order (3.4)'s norm was taken in).
fn node_grouped_norm<const D: usize>(v: &[f64]) -> f64 {
    v.chunks_exact(D)
        .map(|c| c.iter().map(|x| x * x).sum::<f64>())
        .sum::<f64>()
        .sqrt()
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub(crate) fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}
