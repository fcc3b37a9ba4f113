//! Finger kinematics of the Barrett hand with mounted round fingertips (thesis Appendix C).
//!
//! With fingers F1 and F2 in line (spread 1575), the distance d between the fingertip centres
//! and the direction θ of the tip's centre line follow from the joint-1/2 motor parameter P:
//!
//! d = 2 (A_w + A_1 + A_2 cos(Φ₂ + P/125) + A_3 cos(Φ₂ + Φ₃ + 4P/375))   (C.1)
//! θ = Φ₂ + Φ₃ + 4P/375                                                   (C.2)
//!
//! (angles in degrees inside the cosines, as in the hand's manual). Given d, Newton's method on
//! P recovers θ; outside the motor's normal range the relation is strongly non-linear and the
//! inverse is refused with an error instead of a guess.

/// Why an inverse kinematics query failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    /// The requested tip distance cannot be reached inside the motor range.
    #[error(
        "fingertip distance {d} m is outside the reachable range [{min}, {max}] m (motor parameter P in [{p_min}, {p_max}])"
    )]
    OutOfRange {
        d: f64,
        min: f64,
        max: f64,
        p_min: f64,
        p_max: f64,
    },
    /// Newton's method did not converge (should not happen inside the range).
    #[error("Newton's method did not converge for fingertip distance {d} m (last P = {p})")]
    NoConvergence { d: f64, p: f64 },
}

/// Geometry of the Barrett hand with mounted tips, in metres and degrees ((C.3)–(C.8)).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BarrettHand {
    pub a_w: f64,
    pub a1: f64,
    pub a2: f64,
    /// Distance of the tip centre from the distal joint axis (62 mm with the mounted tips).
    pub a3: f64,
    pub phi2_deg: f64,
    pub phi3_deg: f64,
    /// The motor's normal range of P, where the inverse is well behaved (5000–12000).
    pub p_range: (f64, f64),
}

impl Default for BarrettHand {
    fn default() -> Self {
        Self {
            a_w: 0.025,
            a1: 0.070,
            a2: 0.070,
            a3: 0.062,
            phi2_deg: 2.46,
            phi3_deg: 50.0,
            p_range: (5000.0, 12000.0),
        }
    }
}

impl BarrettHand {
    /// Tip-centre distance d (m) and tip direction θ (rad) for motor parameter P: (C.1), (C.2).
    pub fn forward(&self, p: f64) -> (f64, f64) {
        let a = (self.phi2_deg + p / 125.0).to_radians();
        let theta = (self.phi2_deg + self.phi3_deg + 4.0 * p / 375.0).to_radians();
        let d = 2.0 * (self.a_w + self.a1 + self.a2 * a.cos() + self.a3 * theta.cos());
        (d, theta)
    }

    /// dd/dP.
    fn d_prime(&self, p: f64) -> f64 {
        let a = (self.phi2_deg + p / 125.0).to_radians();
        let theta = (self.phi2_deg + self.phi3_deg + 4.0 * p / 375.0).to_radians();
        let k = std::f64::consts::PI / 180.0;
        2.0 * (-self.a2 * a.sin() * k / 125.0 - self.a3 * theta.sin() * 4.0 * k / 375.0)
    }

    /// The reachable tip distances [min, max] over the normal motor range (d falls as P grows).
    pub fn distance_range(&self) -> (f64, f64) {
        let (d0, _) = self.forward(self.p_range.0);
        let (d1, _) = self.forward(self.p_range.1);
        (d0.min(d1), d0.max(d1))
    }

    /// The motor parameter P and tip direction θ (rad) that put the tip centres `d` apart:
    /// Newton's method on (C.1), started by linear interpolation and kept inside the range.
    pub fn inverse(&self, d: f64) -> Result<(f64, f64), KinematicsError> {
        let (min, max) = self.distance_range();
        let (p0, p1) = self.p_range;
        if !(d.is_finite() && d >= min && d <= max) {
            return Err(KinematicsError::OutOfRange {
                d,
                min,
                max,
                p_min: p0,
                p_max: p1,
            });
        }
        let (d_at0, _) = self.forward(p0);
        let (d_at1, _) = self.forward(p1);
        let mut p = p0 + (d - d_at0) / (d_at1 - d_at0) * (p1 - p0);
        for _ in 0..50 {
            let (dp, _) = self.forward(p);
            let step = (dp - d) / self.d_prime(p);
            p = (p - step).clamp(p0, p1);
            if step.abs() < 1e-9 {
                return Ok((p, self.forward(p).1));
            }
        }
        Err(KinematicsError::NoConvergence { d, p })
    }

    /// The change of tip orientation α(d) = θ(d) − θ(d_start) (rad) when the tip distance goes
    /// from `d_start` to `d`: the finger rotation during a squeeze (§5.4).
    pub fn alpha(&self, d_start: f64, d: f64) -> Result<f64, KinematicsError> {
        Ok(self.inverse(d)?.1 - self.inverse(d_start)?.1)
    }
}

/// Rotation senses [s₁, s₂] (±1) of the two fingertips of a closing Barrett hand whose tips
/// start at `still` (finger 1) and `moving` (finger 2): each tip turns by sᵢ α(d).
///
/// The sense belongs to the finger's side of the grasp, not to its role: the finger on the
/// left (smaller x; lower y when both are at the same x) turns counter-clockwise (+α), the
/// one on the right clockwise (−α). Swapping the two placements therefore swaps the senses
/// with them, and the hand closes the same way whichever finger is the moving one.
pub fn rotation_senses(still: nalgebra::Point2<f64>, moving: nalgebra::Point2<f64>) -> [f64; 2] {
    let d = moving - still;
    let still_on_left = if d.x != 0.0 { d.x > 0.0 } else { d.y >= 0.0 };
    if still_on_left { [1.0, -1.0] } else { [-1.0, 1.0] }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_matches_the_formulas_at_a_hand_computed_point() {
        let h = BarrettHand::default();
        // P = 9375: P/125 = 75°, 4P/375 = 100°.
        let (d, theta) = h.forward(9375.0);
        let a: f64 = (2.46f64 + 75.0).to_radians();
        let t: f64 = (2.46f64 + 50.0 + 100.0).to_radians();
        assert!((d - 2.0 * (0.025 + 0.07 + 0.07 * a.cos() + 0.062 * t.cos())).abs() < 1e-15);
        assert!((theta - t).abs() < 1e-15);
    }

    #[test]
    fn distance_decreases_monotonically_over_the_motor_range() {
        let h = BarrettHand::default();
        let mut last = f64::INFINITY;
        for k in 0..=70 {
            let p = 5000.0 + 100.0 * k as f64;
            let (d, _) = h.forward(p);
            assert!(d < last, "d(P) must decrease over the normal range");
            assert!(h.d_prime(p) < 0.0);
            last = d;
        }
    }

    #[test]
    fn inverse_recovers_p_and_theta_and_refuses_unreachable_distances() {
        let h = BarrettHand::default();
        for k in 0..=35 {
            let p = 5000.0 + 200.0 * k as f64;
            let (d, theta) = h.forward(p);
            let (p2, t2) = h.inverse(d).unwrap();
            assert!((p2 - p).abs() < 1e-5, "P {p} -> {p2}");
            assert!((t2 - theta).abs() < 1e-9);
        }
        let (min, max) = h.distance_range();
        assert!(matches!(
            h.inverse(max + 0.01),
            Err(KinematicsError::OutOfRange { .. })
        ));
        assert!(matches!(
            h.inverse(min - 0.001),
            Err(KinematicsError::OutOfRange { .. })
        ));
        assert!(matches!(
            h.inverse(f64::NAN),
            Err(KinematicsError::OutOfRange { .. })
        ));
        // α over a 1 cm squeeze: the tips turn toward each other as they close.
        let d0 = 0.5 * (min + max);
        let a = h.alpha(d0, d0 - 0.01).unwrap();
        assert!(a > 0.0 && a < 0.2, "alpha {a}");
    }
}
