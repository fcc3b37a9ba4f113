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

/// The cosine (clamped to [−1, 1]) of the angle between the direction from `contact` to
/// `other` and the inward normal at `contact`, whose tangent runs from `prev` to `next` (the
/// object lies on the left of that direction); the cone angle is its arc cosine. `Err` with
/// the tangent and segment vectors when either has no direction (zero length, or not
/// finite): the angle is then not a number and no verdict can be drawn from it.
fn cone_cosine(
    contact: Point2<f64>,
    other: Point2<f64>,
    prev: Point2<f64>,
    next: Point2<f64>,
) -> Result<f64, ([f64; 2], [f64; 2])> {
    let (tangent, segment) = (next - prev, other - contact);
    let unit = |v: Vector2<f64>| {
        let n = v.norm();
        (n.is_finite() && n > 0.0).then(|| v / n)
    };
    let (Some(t), Some(dir)) = (unit(tangent), unit(segment)) else {
        return Err(([tangent.x, tangent.y], [segment.x, segment.y]));
    };
    let inward = Vector2::new(-t.y, t.x);
    Ok(dir.dot(&inward).clamp(-1.0, 1.0))
}

/// A cone cosine, or the error that says which cone gave no verdict.
fn verdict(
    contact: ContactRole,
    stage: Stage,
    cosine: Result<f64, ([f64; 2], [f64; 2])>,
) -> Result<f64, GraspError> {
    cosine.map_err(|(tangent, segment)| GraspError::NoVerdict {
        contact,
        stage,
        tangent,
        segment,
    })
}

/// Checks a friction-cone half-angle φ = atan μ: finite, in [0, π/2).
pub fn check_half_angle(half_angle: f64) -> Result<f64, GraspError> {
    if half_angle.is_finite() && (0.0..std::f64::consts::FRAC_PI_2).contains(&half_angle) {
        Ok(half_angle)
    } else {
        Err(GraspError::InvalidHalfAngle(half_angle))
    }
}

/// Whether a cone angle acos(`cosine`) exceeds `limit` (half-angle plus [`ANGLE_TOL`]), given
/// `cos_limit` = cos(limit): decided on the cosines when they differ by more than 10⁻¹² (acos
/// is monotone with slope ≤ −1, so the comparison of the angles cannot differ there), by the
/// angles otherwise — the same verdict as comparing `cosine.acos()` with `limit`.
fn exceeds(cosine: f64, limit: f64, cos_limit: f64) -> bool {
    if cosine < cos_limit - COS_MARGIN {
        true
    } else if cosine > cos_limit + COS_MARGIN {
        false
    } else {
        cosine.acos() > limit
    }
}

/// Whether acos(`cosine`) ≤ `limit`, decided as in [`exceeds`] (false for a NaN cosine, as the
/// comparison of angles).
fn within(cosine: f64, limit: f64, cos_limit: f64) -> bool {
    if cosine > cos_limit + COS_MARGIN {
        true
    } else if cosine < cos_limit - COS_MARGIN {
        false
    } else {
        cosine.acos() <= limit
    }
}

/// Cosines this far apart decide a comparison of cone angles without the arc cosine.
const COS_MARGIN: f64 = 1e-12;

impl SqueezeSolver {
    /// The cosines of the two cone angles before the squeeze, [still, moving], for fingers on
    /// `still` and `moving` with loop neighbours `ps` and `pm`: geometry of the undeformed
    /// mesh only.
    fn cone_cosines_before(
        &self,
        (still, moving): (usize, usize),
        ps: (usize, usize),
        pm: (usize, usize),
    ) -> Result<[f64; 2], GraspError> {
        let v = self.mesh().vertices();
        Ok([
            verdict(
                ContactRole::Still,
                Stage::Before,
                cone_cosine(v[still], v[moving], v[ps.0], v[ps.1]),
            )?,
            verdict(
                ContactRole::Moving,
                Stage::Before,
                cone_cosine(v[moving], v[still], v[pm.0], v[pm.1]),
            )?,
        ])
    }

    /// The cosines of the two cone angles after a solved squeeze, [still, moving].
    fn cone_cosines_after(
        &self,
        sq: &Squeeze,
        ps: (usize, usize),
        pm: (usize, usize),
    ) -> Result<[f64; 2], GraspError> {
        let v = self.mesh().vertices();
        let moved = |k: usize| v[k] + self.displacement_at_checked(sq, k);
        let (s, m) = (moved(sq.still), moved(sq.moving));
        Ok([
            verdict(
                ContactRole::Still,
                Stage::After,
                cone_cosine(s, m, moved(ps.0), moved(ps.1)),
            )?,
            verdict(
                ContactRole::Moving,
                Stage::After,
                cone_cosine(m, s, moved(pm.0), moved(pm.1)),
            )?,
        ])
    }

    /// The map cell of a pure squeeze (bit 0: ρ-squeeze grasp, bit 1: rigid grasp) with the
    /// still finger at loop position `i` and the moving one at `j` of loop `l`: the verdicts of
    /// [`Self::grasp_test`] (same arithmetic, same comparisons) without its per-call checks,
    /// boundary look-ups and, away from a cone edge, its arc cosines. A cell whose cone already
    /// fails before the squeeze is decided without solving the squeeze (which then raises no
    /// error for it either).
    pub(super) fn map_cell(
        &self,
        l: &crate::mesh::BoundaryLoop,
        (i, j): (usize, usize),
        rho: f64,
        half_angle: f64,
    ) -> Result<u8, GraspError> {
        let v = self.mesh().vertices();
        let (still, moving) = (l.nodes[i], l.nodes[j]);
        let (ps, pm) = (l.neighbours(i), l.neighbours(j));
        let limit = half_angle + ANGLE_TOL;
        let cos_limit = limit.cos();
        // As GraspTest: a grasp when no angle exceeds the limit, a rigid grasp when both angles
        // before the squeeze are within it. A cone that already fails before the squeeze
        // decides both bits (no grasp, no rigid grasp) whatever the deformation does: the
        // squeeze is solved only for the other cells.
        let before = self.cone_cosines_before((still, moving), ps, pm)?;
        if before.iter().any(|&c| exceeds(c, limit, cos_limit)) {
            return Ok(0);
        }
        let rigid = before.iter().all(|&c| within(c, limit, cos_limit));
        let sq = self.squeeze_checked(still, moving, (v[still] - v[moving]) * rho)?;
        let after = self.cone_cosines_after(&sq, ps, pm)?;
        let grasp = !after.iter().any(|&c| exceeds(c, limit, cos_limit));
        Ok(u8::from(grasp) | (u8::from(rigid) << 1))
    }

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
        self.try_test_squeeze(sq, mu.atan())
    }

    /// Cone checks for a solved squeeze with half-angle φ. A squeeze or half-angle that gives
    /// no verdict (a non-finite value, see [`Self::try_test_squeeze`]) never counts as a
    /// grasp: the result then has `grasp == false` and a failure whose angle is NaN. Prefer
    /// [`Self::try_test_squeeze`], which reports such inputs as an error.
    pub fn test_squeeze(&self, sq: Squeeze, half_angle: f64) -> GraspTest {
        match self.try_test_squeeze(sq.clone(), half_angle) {
            Ok(t) => t,
            Err(e) => {
                let (contact, stage) = match e {
                    GraspError::NoVerdict { contact, stage, .. } => (contact, stage),
                    _ => (ContactRole::Still, Stage::Before),
                };
                GraspTest {
                    squeeze: sq,
                    half_angle,
                    before: [f64::NAN; 2],
                    after: [f64::NAN; 2],
                    grasp: false,
                    failure: Some(ConeFailure {
                        contact,
                        stage,
                        angle: f64::NAN,
                        excess: f64::NAN,
                    }),
                }
            }
        }
    }

    /// Cone checks for a solved squeeze with half-angle φ. Errors (instead of a verdict) when
    /// φ is not in [0, π/2), the squeeze is not finite or not on two boundary nodes, or a cone
    /// angle is not a number (a zero-length tangent or contact segment).
    pub fn try_test_squeeze(&self, sq: Squeeze, half_angle: f64) -> Result<GraspTest, GraspError> {
        let half_angle = check_half_angle(half_angle)?;
        self.check_squeeze(&sq)?;
        let mesh = self.mesh();
        let nb = |k: usize| {
            let pos = mesh
                .boundary_position(k)
                .ok_or(GraspError::NotOnBoundary { node: k })?;
            Ok::<_, GraspError>(mesh.loops()[pos.loop_index].neighbours(pos.position))
        };
        let (ps, pm) = (nb(sq.still)?, nb(sq.moving)?);
        let [b0, b1] = self.cone_cosines_before((sq.still, sq.moving), ps, pm)?;
        let [a0, a1] = self.cone_cosines_after(&sq, ps, pm)?;
        let before = [b0.acos(), b1.acos()];
        let after = [a0.acos(), a1.acos()];
        use ContactRole::{Moving, Still};
        use Stage::{After, Before};
        let checks = [
            (Still, Before, before[0]),
            (Moving, Before, before[1]),
            (Still, After, after[0]),
            (Moving, After, after[1]),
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
        Ok(GraspTest {
            squeeze: sq,
            half_angle,
            before,
            after,
            grasp: failure.is_none(),
            failure,
        })
    }
}
