//! Least-squares similarity between two matched point sets (thesis Appendix A).
//!
//! Given P = {p₁ … pₙ} and Q = {q₁ … qₙ}, pᵢ matching qᵢ, find the scale s > 0, rotation R
//! and translation t applied to Q that minimise (A.1)
//!
//! e = Σᵢ ‖pᵢ − (s R qᵢ + t)‖².
//!
//! **In the plane** the thesis solves the four normal equations (A.3)–(A.6) in closed form
//! (A.7)–(A.10). With the moments c₁ … c₁₀ of Appendix A (means of p_x, p_y, q_x, q_y,
//! p_x q_x, p_x q_y, p_y q_x, p_y q_y, q_x², q_y²):
//!
//! - θ = atan2(c₇ − c₆ + c₁c₄ − c₂c₃, c₈ + c₅ − (c₁c₃ + c₂c₄))  (A.10),
//! - s = √([c₁c₃ + c₂c₄ − (c₈ + c₅)]² + [c₁c₄ − c₂c₃ + (c₇ − c₆)]²) / (c₉ + c₁₀ − (c₃² + c₄²))  (A.9),
//! - t_x, t_y from (A.7), (A.8), which are t = p̄ − s R q̄.
//!
//! The brackets are the centred cross moments (c₅ + c₈ − c₁c₃ − c₂c₄ = mean (p − p̄)·(q − q̄),
//! c₇ − c₆ + c₁c₄ − c₂c₃ = mean (q − q̄) × (p − p̄)) and the denominator is the variance of Q.
//! [`match_planar`] evaluates them on the centred sets (the thesis's own special case
//! c₃ = c₄ = 0), which is the same formula without the cancellation of c₉ + c₁₀ − (c₃² + c₄²)
//! when the points lie far from the origin (pixel coordinates, say); [`AppendixACoefficients`]
//! keeps the literal (A.7)–(A.10) for comparison. Without the scale (s = 1) the optimal θ is
//! the same and t = p̄ − R q̄.
//!
//! **In space** [`match_spatial`] uses Umeyama's method (IEEE PAMI 13(4), 1991): with the
//! cross-covariance Σ = mean (pᵢ − p̄)(qᵢ − q̄)ᵀ = U D Vᵀ (singular values descending),
//! S = diag(1, 1, sign det(U) det(V)), R = U S Vᵀ (a proper rotation, det R = +1, never a
//! reflection), s = tr(D S) / var(Q), t = p̄ − s R q̄.
//!
//! **Notes on the thesis's text.** (A.7)–(A.10) are right (they agree with the centred
//! derivation above term by term), and so are (A.3)–(A.6). The matrix printed in ∂e/∂θ is
//! not: ∂(s R q)/∂θ = s [[−sin θ, −cos θ], [cos θ, −sin θ]] q, so the factor after 2s should be
//! [[sin θ, cos θ], [−cos θ, sin θ]], not [[sin θ, −cos θ], [cos θ, −sin θ]]; (A.5) follows from
//! the correct one. The closing special case is written in an older notation (a … j for
//! c₁ … c₁₀, "c = d = 0" for c₃ = c₄ = 0). "c₉ + c₁₀ > c₃² + c₄² for n ≥ 2" holds only when
//! the qᵢ are not all equal; that case, n < 2 and non-finite data are refused here.

use nalgebra::{Matrix2, Matrix3, Point, Point2, Point3, SMatrix, SVector, Vector2, Vector3};
use serde::Serialize;

use super::CalibrationError;

/// Whether a match fits the scale s or keeps s = 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Scaling {
    /// Fit s > 0 (Appendix A: "the data come in different metrics").
    #[default]
    Free,
    /// s = 1: a rigid motion only (both sets in the same units).
    Fixed,
}

/// A similarity transform x ↦ s R x + t in D dimensions (R a proper rotation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity<const D: usize> {
    /// Scale s > 0.
    pub scale: f64,
    /// Rotation R (orthogonal, det R = +1).
    pub rotation: SMatrix<f64, D, D>,
    /// Translation t.
    pub translation: SVector<f64, D>,
}

impl<const D: usize> Similarity<D> {
    /// The identity.
    pub fn identity() -> Self {
        Self {
            scale: 1.0,
            rotation: SMatrix::identity(),
            translation: SVector::zeros(),
        }
    }

    /// s R x + t.
    pub fn apply(&self, x: &Point<f64, D>) -> Point<f64, D> {
        Point::from(self.rotation * x.coords * self.scale + self.translation)
    }

    /// The inverse map x ↦ (1/s) Rᵀ (x − t).
    pub fn inverse(&self) -> Self {
        let rt = self.rotation.transpose();
        Self {
            scale: 1.0 / self.scale,
            rotation: rt,
            translation: -(rt * self.translation) / self.scale,
        }
    }

    /// The rotation's rows (row-major), as the command line prints it.
    pub fn rotation_rows(&self) -> Vec<Vec<f64>> {
        (0..D)
            .map(|i| (0..D).map(|j| self.rotation[(i, j)]).collect())
            .collect()
    }
}

impl Similarity<2> {
    /// The planar similarity of scale s, angle θ (radians, counter-clockwise) and translation t.
    pub fn planar(scale: f64, angle: f64, translation: Vector2<f64>) -> Self {
        let (sn, cs) = angle.sin_cos();
        Self {
            scale,
            rotation: Matrix2::new(cs, -sn, sn, cs),
            translation,
        }
    }

    /// The rotation angle θ ∈ (−π, π].
    pub fn angle(&self) -> f64 {
        self.rotation[(1, 0)].atan2(self.rotation[(0, 0)])
    }

    /// The homogeneous matrix M of (A.2).
    pub fn matrix(&self) -> Matrix3<f64> {
        let (r, s, t) = (&self.rotation, self.scale, &self.translation);
        Matrix3::new(
            s * r[(0, 0)],
            s * r[(0, 1)],
            t.x,
            s * r[(1, 0)],
            s * r[(1, 1)],
            t.y,
            0.0,
            0.0,
            1.0,
        )
    }
}

/// The result of matching P with Q: the transform applied to Q, the residual pᵢ − (s R qᵢ + t)
/// of every point and their RMS, √(e / n) with e of (A.1).
#[derive(Debug, Clone, PartialEq)]
pub struct PointMatch<const D: usize> {
    /// The least-squares transform, p ≈ s R q + t.
    pub transform: Similarity<D>,
    /// pᵢ − (s R qᵢ + t), in the order of the points.
    pub residuals: Vec<SVector<f64, D>>,
    /// √(mean ‖residual‖²).
    pub rms: f64,
}

impl<const D: usize> PointMatch<D> {
    fn new(transform: Similarity<D>, p: &[Point<f64, D>], q: &[Point<f64, D>]) -> Self {
        let residuals: Vec<SVector<f64, D>> =
            p.iter().zip(q).map(|(pi, qi)| pi - transform.apply(qi)).collect();
        let rms = (residuals.iter().map(|r| r.norm_squared()).sum::<f64>() / p.len() as f64).sqrt();
        Self {
            transform,
            residuals,
            rms,
        }
    }
}

/// The ten moments c₁ … c₁₀ of Appendix A and the literal closed form (A.7)–(A.10).
///
/// Kept as the thesis writes it, for comparison: [`match_planar`] uses the same formulas on
/// centred sets, which lose no digits when the points are far from the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AppendixACoefficients(pub [f64; 10]);

impl AppendixACoefficients {
    /// c = (1/n) Σᵢ (p_x, p_y, q_x, q_y, p_x q_x, p_x q_y, p_y q_x, p_y q_y, q_x², q_y²).
    pub fn from_points(p: &[Point2<f64>], q: &[Point2<f64>]) -> Result<Self, CalibrationError> {
        check_sets(p, q, 2)?;
        let mut c = [0.0; 10];
        for (pi, qi) in p.iter().zip(q) {
            let terms = [
                pi.x,
                pi.y,
                qi.x,
                qi.y,
                pi.x * qi.x,
                pi.x * qi.y,
                pi.y * qi.x,
                pi.y * qi.y,
                qi.x * qi.x,
                qi.y * qi.y,
            ];
            for (ck, t) in c.iter_mut().zip(terms) {
                *ck += t;
            }
        }
        let n = p.len() as f64;
        Ok(Self(c.map(|ck| ck / n)))
    }

    /// (s, θ, t_x, t_y) by (A.9), (A.10), (A.7), (A.8) exactly as printed.
    pub fn thesis_solution(&self) -> (f64, f64, f64, f64) {
        let [c1, c2, c3, c4, c5, c6, c7, c8, c9, c10] = self.0;
        let den = c9 + c10 - (c3 * c3 + c4 * c4);
        let tx = (c4 * (c7 - c6) - c3 * (c8 + c5) + c1 * (c9 + c10)) / den;
        let ty = (c2 * (c9 + c10) - c4 * (c8 + c5) - c3 * (c7 - c6)) / den;
        let s =
            ((c1 * c3 + c2 * c4 - (c8 + c5)).powi(2) + (c1 * c4 - c2 * c3 + (c7 - c6)).powi(2)).sqrt() / den;
        let theta = (c7 - c6 + c1 * c4 - c2 * c3).atan2(c8 + c5 - (c1 * c3 + c2 * c4));
        (s, theta, tx, ty)
    }
}

/// Sizes, finiteness and count checks shared by both dimensions.
fn check_sets<const D: usize>(
    p: &[Point<f64, D>],
    q: &[Point<f64, D>],
    min: usize,
) -> Result<(), CalibrationError> {
    if p.len() != q.len() {
        return Err(CalibrationError::CountMismatch {
            p: p.len(),
            q: q.len(),
        });
    }
    if p.len() < min {
        return Err(CalibrationError::TooFewPoints { n: p.len(), min });
    }
    for (set, pts) in [("P", p), ("Q", q)] {
        if let Some(index) = pts.iter().position(|x| x.iter().any(|c| !c.is_finite())) {
            return Err(CalibrationError::NonFinite { set, index });
        }
    }
    Ok(())
}

/// Centroid and the centred points.
fn centred<const D: usize>(pts: &[Point<f64, D>]) -> (SVector<f64, D>, Vec<SVector<f64, D>>) {
    let n = pts.len() as f64;
    let mean = pts.iter().fold(SVector::zeros(), |acc, x| acc + x.coords) / n;
    (mean, pts.iter().map(|x| x.coords - mean).collect())
}

/// Variance mean ‖xᵢ − x̄‖², refusing a set whose points coincide (to rounding).
fn spread<const D: usize>(
    set: &'static str,
    pts: &[Point<f64, D>],
    c: &[SVector<f64, D>],
) -> Result<f64, CalibrationError> {
    let n = pts.len() as f64;
    let var = c.iter().map(|v| v.norm_squared()).sum::<f64>() / n;
    let size = pts.iter().map(|x| x.coords.norm_squared()).sum::<f64>() / n;
    if var <= 1e-20 * size {
        return Err(CalibrationError::Coincident {
            set,
            spread: var.sqrt(),
        });
    }
    Ok(var)
}

/// The least-squares similarity p ≈ s R q + t between matched planar sets, in closed form
/// (A.7)–(A.10) (see the module docs), or the rigid motion when `scaling` is
/// [`Scaling::Fixed`].
///
/// Refuses sets of different sizes, fewer than two points, non-finite coordinates, sets whose
/// points all coincide, and uncorrelated sets (no rotation is better than another).
pub fn match_planar(
    p: &[Point2<f64>],
    q: &[Point2<f64>],
    scaling: Scaling,
) -> Result<PointMatch<2>, CalibrationError> {
    check_sets(p, q, 2)?;
    let (pm, pc) = centred(p);
    let (qm, qc) = centred(q);
    let var_q = spread("Q", q, &qc)?;
    let var_p = spread("P", p, &pc)?;
    let n = p.len() as f64;
    // Centred brackets of (A.9)/(A.10): a = mean p·q, b = mean q × p (centred).
    let (mut a, mut b) = (0.0, 0.0);
    for (u, v) in pc.iter().zip(&qc) {
        a += u.x * v.x + u.y * v.y;
        b += v.x * u.y - v.y * u.x;
    }
    a /= n;
    b /= n;
    let norm = a.hypot(b);
    if norm <= 1e-12 * (var_p * var_q).sqrt() {
        return Err(CalibrationError::RotationUndetermined {
            why: "P and Q are uncorrelated (every rotation fits equally)",
        });
    }
    let theta = b.atan2(a); // (A.10)
    let scale = match scaling {
        Scaling::Free => norm / var_q, // (A.9)
        Scaling::Fixed => 1.0,
    };
    let r = Similarity::planar(scale, theta, Vector2::zeros()).rotation;
    let transform = Similarity {
        scale,
        rotation: r,
        translation: pm - r * qm * scale, // (A.7), (A.8)
    };
    Ok(PointMatch::new(transform, p, q))
}

/// The least-squares similarity p ≈ s R q + t between matched sets in space by Umeyama's
/// SVD method (proper rotations only; see the module docs), or the rigid motion when
/// `scaling` is [`Scaling::Fixed`] (then Kabsch's).
///
/// Refuses sets of different sizes, fewer than three points, non-finite coordinates,
/// coincident sets, and sets whose cross-covariance has rank < 2 (collinear points: the
/// rotation about their line is free).
pub fn match_spatial(
    p: &[Point3<f64>],
    q: &[Point3<f64>],
    scaling: Scaling,
) -> Result<PointMatch<3>, CalibrationError> {
    check_sets(p, q, 3)?;
    let (pm, pc) = centred(p);
    let (qm, qc) = centred(q);
    let var_q = spread("Q", q, &qc)?;
    let var_p = spread("P", p, &pc)?;
    let n = p.len() as f64;
    let sigma: Matrix3<f64> = pc
        .iter()
        .zip(&qc)
        .fold(Matrix3::zeros(), |acc, (u, v)| acc + u * v.transpose())
        / n;
    let svd = nalgebra::SVD::try_new(sigma, true, true, f64::EPSILON, 10_000).ok_or(CalibrationError::Svd)?;
    let (u, vt) = (
        svd.u.ok_or(CalibrationError::Svd)?,
        svd.v_t.ok_or(CalibrationError::Svd)?,
    );
    let d: Vector3<f64> = svd.singular_values;
    if d[1] <= 1e-12 * (var_p * var_q).sqrt() {
        return Err(CalibrationError::RotationUndetermined {
            why: "the points are collinear (or P and Q uncorrelated): the rotation about their line is free",
        });
    }
    let flip = if u.determinant() * vt.determinant() < 0.0 {
        -1.0
    } else {
        1.0
    };
    let s_diag = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, flip));
    let rotation = u * s_diag * vt;
    let scale = match scaling {
        Scaling::Free => (d[0] + d[1] + flip * d[2]) / var_q,
        Scaling::Fixed => 1.0,
    };
    let transform = Similarity {
        scale,
        rotation,
        translation: pm - rotation * qm * scale,
    };
    Ok(PointMatch::new(transform, p, q))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Vec<Point2<f64>> {
        vec![
            Point2::new(0.0, 0.0),
            Point2::new(1.0, 0.0),
            Point2::new(1.0, 1.0),
            Point2::new(0.0, 1.0),
        ]
    }

    #[test]
    fn planar_recovers_a_similarity_and_the_literal_formulas_agree() {
        let q = square();
        let t = Similarity::planar(2.5, 0.7, Vector2::new(3.0, -1.0));
        let p: Vec<Point2<f64>> = q.iter().map(|x| t.apply(x)).collect();
        let m = match_planar(&p, &q, Scaling::Free).unwrap();
        assert!((m.transform.scale - 2.5).abs() < 1e-14);
        assert!((m.transform.angle() - 0.7).abs() < 1e-14);
        assert!((m.transform.translation - t.translation).norm() < 1e-14);
        assert!(m.rms < 1e-14);
        let (s, th, tx, ty) = AppendixACoefficients::from_points(&p, &q)
            .unwrap()
            .thesis_solution();
        assert!((s - 2.5).abs() < 1e-13 && (th - 0.7).abs() < 1e-13);
        assert!((tx - 3.0).abs() < 1e-13 && (ty + 1.0).abs() < 1e-13);
        // (A.2) maps homogeneous q onto p.
        let h = m.transform.matrix() * nalgebra::Vector3::new(q[2].x, q[2].y, 1.0);
        assert!((Vector2::new(h.x, h.y) - p[2].coords).norm() < 1e-13);
    }

    #[test]
    fn degenerate_sets_are_refused() {
        let q = square();
        assert_eq!(
            match_planar(&q[..1], &q[..1], Scaling::Free),
            Err(CalibrationError::TooFewPoints { n: 1, min: 2 })
        );
        assert_eq!(
            match_planar(&q, &q[..3], Scaling::Free),
            Err(CalibrationError::CountMismatch { p: 4, q: 3 })
        );
        let same = vec![Point2::new(1.0, 2.0); 4];
        assert!(matches!(
            match_planar(&q, &same, Scaling::Free),
            Err(CalibrationError::Coincident { set: "Q", .. })
        ));
        assert!(matches!(
            match_planar(&same, &q, Scaling::Fixed),
            Err(CalibrationError::Coincident { set: "P", .. })
        ));
        let mut bad = q.clone();
        bad[2].y = f64::NAN;
        assert_eq!(
            match_planar(&bad, &q, Scaling::Free),
            Err(CalibrationError::NonFinite { set: "P", index: 2 })
        );
        let line: Vec<Point3<f64>> = (0..5)
            .map(|i| Point3::new(i as f64, 2.0 * i as f64, 0.5))
            .collect();
        assert!(matches!(
            match_spatial(&line, &line, Scaling::Free),
            Err(CalibrationError::RotationUndetermined { .. })
        ));
    }

    #[test]
    fn spatial_never_returns_a_reflection() {
        // P is the mirror image of Q: the best proper rotation, not the mirror.
        let q: Vec<Point3<f64>> = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]]
            .iter()
            .map(|c| Point3::new(c[0], c[1], c[2]))
            .collect();
        let p: Vec<Point3<f64>> = q.iter().map(|x| Point3::new(x.x, x.y, -x.z)).collect();
        let m = match_spatial(&p, &q, Scaling::Free).unwrap();
        assert!((m.transform.rotation.determinant() - 1.0).abs() < 1e-12);
        assert!(m.rms > 0.1);
    }
}
