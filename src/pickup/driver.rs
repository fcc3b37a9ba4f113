//! The stepping machinery shared by the squeeze and the lift ([`Driver`]): one contact solve
//! per step with candidates added for untracked penetrations, steps halved when a solve does
//! not converge, events located by bisection, states predicted along the path and verified.

use nalgebra::Vector3;

use super::contact3d::{Bodies, Body, Contact3dError, ContactSolid, ContactSolution, Pair, Start, Status};
use super::params::{PickupError, PickupParams};
use super::report::{Phase, PickupEventKind};
use crate::task::Progress;

/// Events are located within this fraction of the step (by bisection).
pub const EVENT_TOLERANCE: f64 = 1.0;

/// Pair statuses as a map for comparing states.
fn statuses(s: &ContactSolution) -> Vec<((usize, Body), Status)> {
    let mut v: Vec<((usize, Body), Status)> = s.pairs.iter().map(|p| ((p.node, p.body), p.status)).collect();
    v.sort_by_key(|a| a.0);
    v
}

/// The events between two states (by pair status).
pub(super) fn changes(
    before: &ContactSolution,
    after: &ContactSolution,
) -> Vec<(usize, Body, PickupEventKind)> {
    let a = statuses(before);
    let b = statuses(after);
    let get = |v: &[((usize, Body), Status)], key: (usize, Body)| {
        v.binary_search_by_key(&key, |x| x.0)
            .map(|i| v[i].1)
            .unwrap_or(Status::Free)
    };
    let mut keys: Vec<(usize, Body)> = a.iter().chain(&b).map(|x| x.0).collect();
    keys.sort();
    keys.dedup();
    let mut out = Vec::new();
    for key in keys {
        let (s0, s1) = (get(&a, key), get(&b, key));
        let kind = match (s0, s1) {
            (Status::Free, Status::Stick | Status::Slip) => Some(PickupEventKind::NewContact),
            (Status::Stick | Status::Slip, Status::Free) => Some(PickupEventKind::Break),
            (Status::Stick, Status::Slip) => Some(PickupEventKind::StickToSlip),
            (Status::Slip, Status::Stick) => Some(PickupEventKind::SlipToStick),
            _ => None,
        };
        if let Some(k) = kind {
            out.push((key.0, key.1, k));
        }
    }
    out
}

/// One step of the march: the state it was solved from, the accepted state, its field, its
/// parameter and the events at it.
pub(super) type Advance = (
    ContactSolution,
    ContactSolution,
    Vec<f64>,
    f64,
    Vec<(usize, Body, PickupEventKind)>,
);

/// The stepping machinery shared by the squeeze and the lift.
pub(super) struct Driver<'a> {
    pub(super) model: ContactSolid,
    pub(super) params: &'a PickupParams,
    /// Pairs are tracked for candidate nodes within this distance of a body (m).
    band: f64,
    /// The penetration (and gap) tolerance of the states (m).
    gap_tol: f64,
    pub(super) progress: Option<&'a Progress>,
    /// The last two accepted states of the march with their parameters (for the predictor).
    trail: Option<[(f64, ContactSolution); 2]>,
}

/// The state `a + w (b − a)`: forces matched by (node, body) (a pair missing on one side has
/// zero force there) and rigid coefficients blended; `a`'s bodies and statuses.
fn blend(a: &ContactSolution, b: &ContactSolution, w: f64) -> ContactSolution {
    let mut out = a.clone();
    out.pairs.clear();
    let from_b: std::collections::HashMap<(usize, Body), Vector3<f64>> =
        b.pairs.iter().map(|p| ((p.node, p.body), p.force)).collect();
    for p in &a.pairs {
        let fb = from_b.get(&(p.node, p.body)).copied().unwrap_or_default();
        out.pairs.push(Pair {
            force: p.force + (fb - p.force) * w,
            ..*p
        });
    }
    for p in &b.pairs {
        if !a.pairs.iter().any(|q| q.node == p.node && q.body == p.body) {
            out.pairs.push(Pair {
                force: p.force * w,
                ..*p
            });
        }
    }
    for (m, x) in out.rigid.iter_mut().enumerate() {
        *x += (b.rigid[m] - *x) * w;
    }
    out
}

impl<'a> Driver<'a> {
    /// The driver over `model` for a run with `params`: pairs tracked within `band` of a
    /// body, states checked to `gap_tol`.
    pub(super) fn new(
        model: ContactSolid,
        params: &'a PickupParams,
        band: f64,
        gap_tol: f64,
        progress: Option<&'a Progress>,
    ) -> Self {
        Self {
            model,
            params,
            band,
            gap_tol,
            progress,
            trail: None,
        }
    }

    /// The predicted state at `t1` from `prev` at `t0`: linear extrapolation through the state
    /// accepted before it when the march goes on from there (same weight scale), else none.
    fn predict(&self, prev: &ContactSolution, t0: f64, t1: f64) -> Option<ContactSolution> {
        let [(ta, a), (tb, b)] = self.trail.as_ref()?;
        if *tb != t0 || b != prev || a.gamma != b.gamma || tb == ta {
            return None;
        }
        Some(blend(a, b, (t1 - ta) / (tb - ta)))
    }

    /// Records the accepted step from `from` at `t0` to `to` at `t1`.
    fn accepted(&mut self, from: &ContactSolution, t0: f64, to: &ContactSolution, t1: f64) {
        self.trail = Some([(t0, from.clone()), (t1, to.clone())]);
    }

    /// Solves one step from `prev` to `bodies`, Newton started from `guess` (else `prev`),
    /// adding candidates for untracked penetrations.
    pub(super) fn solve_from(
        &mut self,
        prev: &ContactSolution,
        bodies: Bodies,
        gamma: f64,
        guess: Option<&ContactSolution>,
    ) -> Result<(ContactSolution, Vec<f64>), PickupError> {
        self.solve_with(prev, bodies, gamma, guess.map_or(Start::Previous, Start::Guess))
    }

    /// [`solve_from`](Self::solve_from) with Newton started as `start` says.
    pub(super) fn solve_with(
        &mut self,
        prev: &ContactSolution,
        bodies: Bodies,
        gamma: f64,
        start: Start<'_>,
    ) -> Result<(ContactSolution, Vec<f64>), PickupError> {
        let mut band = self.band;
        for _ in 0..6 {
            let s = self.model.solve_with(prev, bodies, gamma, band, start)?;
            let u = self.model.field(&s)?;
            let hits = self.model.untracked_penetrations(&s, &u, self.gap_tol);
            if hits.is_empty() {
                return Ok((s, u));
            }
            let new: Vec<usize> = hits
                .iter()
                .copied()
                .filter(|v| !self.model.candidates().contains(v))
                .collect();
            if new.is_empty() {
                band *= 2.0;
            } else {
                self.model.add_candidates(&new)?;
            }
        }
        let s = self.model.solve_with(prev, bodies, gamma, band, start)?;
        let u = self.model.field(&s)?;
        Ok((s, u))
    }

    /// Checks state `index` of `phase` (solved from `prev`, field `u`) when the run verifies.
    pub(super) fn check(
        &self,
        prev: &ContactSolution,
        s: &ContactSolution,
        u: &[f64],
        index: usize,
        phase: Phase,
    ) -> Result<(), PickupError> {
        if self.params.verify {
            self.model
                .verify(prev, s, u, 1e-8, self.gap_tol)
                .map_err(|violation| PickupError::Verification {
                    state: index,
                    phase,
                    violation,
                })?;
        }
        Ok(())
    }

    /// Advances from `prev` (at parameter `t0`) toward `t1` with bodies `at(t)`, stopping at
    /// the first event (located by bisection to [`EVENT_TOLERANCE`] of the step). Returns the
    /// state it was solved from (`prev`, or an event-free state on the way), the accepted
    /// state, its field, its parameter and the events at it.
    pub(super) fn advance(
        &mut self,
        prev: &ContactSolution,
        t0: f64,
        t1: f64,
        at: &dyn Fn(f64) -> Bodies,
    ) -> Result<Advance, PickupError> {
        let (lo, step) = self.advance_located(prev, t0, t1, at)?;
        self.accepted(&step.0, lo, &step.1, step.3);
        Ok(step)
    }

    /// [`advance`](Self::advance), also returning the parameter of the state it was solved from.
    fn advance_located(
        &mut self,
        prev: &ContactSolution,
        t0: f64,
        t1: f64,
        at: &dyn Fn(f64) -> Bodies,
    ) -> Result<(f64, Advance), PickupError> {
        if self.progress.is_some_and(|p| p.is_cancelled()) {
            return Err(PickupError::Cancelled);
        }
        // A step that does not converge is halved (up to six times).
        let mut t1 = t1;
        let mut halvings = 0;
        let (s1, u1) = loop {
            let guess = self.predict(prev, t0, t1);
            match self.solve_from(prev, at(t1), prev.gamma, guess.as_ref()) {
                Ok(x) => break x,
                Err(PickupError::Contact(Contact3dError::NoConvergence { .. })) if halvings < 6 => {
                    halvings += 1;
                    t1 = t0 + 0.5 * (t1 - t0);
                }
                Err(e) => return Err(e),
            }
        };
        if changes(prev, &s1).is_empty() {
            return Ok((t0, (prev.clone(), s1, u1, t1, Vec::new())));
        }
        // (With a margin for rounding: a whole step t1 − t0 of `step` computed from parameters
        // like 0.0035 and 0.004 can exceed `step` by an ulp and would be bisected for nothing.)
        let tol = EVENT_TOLERANCE * self.params.step * (1.0 + 1e-9);
        let (mut lo, mut hi) = (t0, t1);
        let (mut base, mut hit, mut hit_u) = (prev.clone(), s1, u1);
        while hi - lo > tol {
            let mid = 0.5 * (lo + hi);
            // Locating an event is a refinement: a solve that does not converge ends it with
            // the event located as far as it got.
            let guess = blend(&base, &hit, (mid - lo) / (hi - lo));
            let (sm, um) = match self.solve_from(&base, at(mid), prev.gamma, Some(&guess)) {
                Ok(x) => x,
                Err(PickupError::Contact(Contact3dError::NoConvergence { .. })) => break,
                Err(e) => return Err(e),
            };
            if changes(&base, &sm).is_empty() {
                // No event yet: go on from the state at mid.
                lo = mid;
                base = sm;
                let (sh, uh) = match self.solve_from(&base, at(hi), prev.gamma, Some(&hit)) {
                    Ok(x) => x,
                    Err(PickupError::Contact(Contact3dError::NoConvergence { .. })) => {
                        // Accept the event-free state at mid; the march goes on from there.
                        let u_mid = self.model.field(&base)?;
                        return Ok((lo, (base.clone(), base, u_mid, mid, Vec::new())));
                    }
                    Err(e) => return Err(e),
                };
                if changes(&base, &sh).is_empty() {
                    // The event vanished on the finer path: accept hi without it.
                    return Ok((lo, (base, sh, uh, hi, Vec::new())));
                }
                hit = sh;
                hit_u = uh;
            } else {
                hi = mid;
                hit = sm;
                hit_u = um;
            }
        }
        let ev = changes(&base, &hit);
        Ok((lo, (base, hit, hit_u, hi, ev)))
    }
}
