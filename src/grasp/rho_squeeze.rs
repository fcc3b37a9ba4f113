//! The ρ-squeeze grasp test (Definition 1, Algorithm 1): the contact segment must lie inside
//! both friction cones before the squeeze, and the segment between the displaced contacts
//! inside both cones of the deformed shape after it.

use nalgebra::{Point2, Vector2};

use super::{GraspError, Squeeze, SqueezeSolver, check_mu};

/// Which finger a cone belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ContactRole {
    Still,
    Moving,
}

/// Before or after the squeeze.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    Before,
    After,
}

/// The first cone (in Algorithm 1's order) that does not contain the contact segment.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ConeFailure {
    pub contact: ContactRole,
    pub stage: Stage,
    /// Angle between the contact segment and the cone axis (rad).
    pub angle: f64,
    /// How far beyond the half-angle (rad).
    pub excess: f64,
}

/// The outcome of a ρ-squeeze test.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspTest {
    /// The squeeze that was tested.
    pub squeeze: Squeeze,
    /// Friction cone half-angle φ = atan μ (rad).
    pub half_angle: f64,
    /// Angles (rad) between the contact segment and the cone axes before the squeeze,
    /// [still, moving].
    pub before: [f64; 2],
    /// The same after the squeeze, on the deformed shape.
    pub after: [f64; 2],
    /// Whether every cone contains the segment.
    pub grasp: bool,
    /// The first failing cone, if any.
    pub failure: Option<ConeFailure>,
}

impl GraspTest {
    /// Whether the placement passes the rigid-body test alone (cones before the squeeze).
    pub fn rigid_grasp(&self) -> bool {
        self.before.iter().all(|&a| a <= self.half_angle + ANGLE_TOL)
    }

    /// A sentence saying why the test failed, or `None` when it passed.
    pub fn reason(&self) -> Option<String> {
        let f = self.failure?;
        let who = match f.contact {
            ContactRole::Still => "still",
            ContactRole::Moving => "moving",
        };
        let when = match f.stage {
            Stage::Before => "before the squeeze",
            Stage::After => "after the squeeze (on the deformed shape)",
        };
        Some(format!(
            "the contact segment lies outside the friction cone at the {who} finger {when}: {:.2}° from the cone axis, {:.2}° beyond the half-angle {:.2}°",
            f.angle.to_degrees(),
            f.excess.to_degrees(),
            self.half_angle.to_degrees()
        ))
    }
}

/// Tolerance on cone angles (rad): a segment exactly on a cone edge does not slip (§4.3).
const ANGLE_TOL: f64 = 1e-12;

/// Angle between the direction from `contact` to `other` and the inward normal at `contact`,
/// whose tangent runs from `prev` to `next` (the object lies on the left of that direction).
pub fn cone_angle(contact: Point2<f64>, other: Point2<f64>, prev: Point2<f64>, next: Point2<f64>) -> f64 {
    let t = (next - prev).normalize();
    let inward = Vector2::new(-t.y, t.x);
    let dir = (other - contact).normalize();
    dir.dot(&inward).clamp(-1.0, 1.0).acos()
}

impl SqueezeSolver {
    /// Algorithm 1: tests the placement (still on `still`, moving on `moving`) for a ρ-squeeze
    /// grasp with friction coefficient μ. All four cone angles are computed even when the
    /// test fails early, so callers can show them.
    pub fn grasp_test(
        &self,
        still: usize,
        moving: usize,
        rho: f64,
        mu: f64,
    ) -> Result<GraspTest, GraspError> {
        let mu = check_mu(mu)?;
        let sq = self.pure_squeeze(still, moving, rho)?;
        Ok(self.test_squeeze(sq, mu.atan()))
    }

    /// Cone checks for a solved squeeze with half-angle φ.
    pub fn test_squeeze(&self, sq: Squeeze, half_angle: f64) -> GraspTest {
        let mesh = self.mesh();
        let v = mesh.vertices();
        let nb = |k: usize| {
            let pos = mesh.boundary_position(k).expect("fingers are on the boundary");
            mesh.loops()[pos.loop_index].neighbours(pos.position)
        };
        let (ps, pm) = (nb(sq.still), nb(sq.moving));
        let before = [
            cone_angle(v[sq.still], v[sq.moving], v[ps.0], v[ps.1]),
            cone_angle(v[sq.moving], v[sq.still], v[pm.0], v[pm.1]),
        ];
        let moved = |k: usize| v[k] + self.displacement_at(&sq, k);
        let (s, m) = (moved(sq.still), moved(sq.moving));
        let after = [
            cone_angle(s, m, moved(ps.0), moved(ps.1)),
            cone_angle(m, s, moved(pm.0), moved(pm.1)),
        ];
        let checks = [
            (ContactRole::Still, Stage::Before, before[0]),
            (ContactRole::Moving, Stage::Before, before[1]),
            (ContactRole::Still, Stage::After, after[0]),
            (ContactRole::Moving, Stage::After, after[1]),
        ];
        let failure = checks
            .iter()
            .find(|c| c.2 > half_angle + ANGLE_TOL)
            .map(|&(contact, stage, angle)| ConeFailure {
                contact,
                stage,
                angle,
                excess: angle - half_angle,
            });
        GraspTest {
            squeeze: sq,
            half_angle,
            before,
            after,
            grasp: failure.is_none(),
            failure,
        }
    }
}
