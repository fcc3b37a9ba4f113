//! The rigid-body null space of K (3.4): x- and y-translation and the linearised rotation.

use nalgebra::Point2;

/// An orthonormal basis of the three rigid displacement fields of a planar mesh, built from
/// v_x, v_y and v_r (3.4) with v_r taken about the vertex centroid, so the three are mutually
/// orthogonal before normalisation (as (3.5) arranges by Gram–Schmidt).
#[derive(Debug, Clone)]
pub struct RigidModes2d {
    /// Basis vectors, each of length 2n: [translation x, translation y, rotation].
    basis: [Vec<f64>; 3],
    /// Centre used for the rotation field.
    center: Point2<f64>,
    /// √n and the norm of the un-normalised rotation field, to turn coefficients into a
    /// physical resultant.
    scales: [f64; 3],
}

impl RigidModes2d {
    /// Rigid modes for a set of vertices (at least two distinct ones).
    pub fn new(vertices: &[Point2<f64>]) -> Self {
        let n = vertices.len();
        let mut c = nalgebra::Vector2::zeros();
        for p in vertices {
            c += p.coords;
        }
        let center = Point2::from(c / n as f64);
        let s = 1.0 / (n as f64).sqrt();
        let mut tx = vec![0.0; 2 * n];
        let mut ty = vec![0.0; 2 * n];
        let mut r = vec![0.0; 2 * n];
        let mut rn = 0.0;
        for (k, p) in vertices.iter().enumerate() {
            tx[2 * k] = s;
            ty[2 * k + 1] = s;
            r[2 * k] = -(p.y - center.y);
            r[2 * k + 1] = p.x - center.x;
            rn += (p - center).norm_squared();
        }
        let rn = rn.sqrt();
        for x in r.iter_mut() {
            *x /= rn;
        }
        Self {
            basis: [tx, ty, r],
            center,
            scales: [1.0 / s, 1.0 / s, rn],
        }
    }

    /// The orthonormal basis vectors [x-translation, y-translation, rotation].
    pub fn basis(&self) -> &[Vec<f64>; 3] {
        &self.basis
    }

    /// The point about which the rotation mode turns (the vertex centroid).
    pub fn center(&self) -> Point2<f64> {
        self.center
    }

    /// Components of `v` along the three basis vectors.
    pub fn coefficients(&self, v: &[f64]) -> [f64; 3] {
        self.basis.each_ref().map(|b| dot(b, v))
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

    /// Resultant of a nodal load vector: total force (fx, fy) and moment about [`Self::center`].
    pub fn resultant(&self, load: &[f64]) -> (f64, f64, f64) {
        let c = self.coefficients(load);
        (
            c[0] * self.scales[0],
            c[1] * self.scales[1],
            c[2] * self.scales[2],
        )
    }
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub(crate) fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}
