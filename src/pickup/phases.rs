//! The phases of a pick-up: settling on the table (step 2), the squeeze until liftable (steps
//! 3–4) and the lift (step 5), each a march of [`Driver`] steps that records its states and
//! events in the report.

use nalgebra::{Point3, Vector3};

use super::contact3d::{Bodies, Body, Contact3dError, ContactSolid, ContactSolution, Pair, Start, Status};
use super::driver::{Advance, Driver, changes};
use super::liftability::liftable_weight;
use super::params::PickupError;
use super::report::{Event, Liftable, Phase, Pickup, PickupEventKind, RecordedState};
use crate::mesh::TetMesh3d;
use crate::mesh::placement::TableTriangle;

/// The failure reason when the contacts cannot hold the object in place.
fn not_held(pairs: usize, what: &str, at: f64) -> String {
    format!(
        "at {what} {at:.4e} m the {pairs} contacts no longer hold the object in place: it can turn freely (two point-like finger contacts give no resistance to turning about the line through them)"
    )
}

/// The resting configuration (step 2) and what the report says of it.
pub(super) struct Rest {
    /// The resting state and its field, or why it could not be solved.
    pub(super) state: Result<(ContactSolution, Vec<f64>), PickupError>,
    /// The events of settling.
    pub(super) events: Vec<Event>,
    /// The largest displacement at rest (m; 0 when unsolved).
    pub(super) max_displacement: f64,
    /// Table contacts at rest.
    pub(super) table_contacts: usize,
}

/// Step 2: the object `posed` settles on the table (on `table`, the nodes `support` on its
/// plane). A resting state that cannot be solved is reported in [`Rest::state`]; only a
/// cancellation is an error.
pub(super) fn rest_phase(
    driver: &mut Driver<'_>,
    posed: &TetMesh3d,
    table: &TableTriangle,
    support: &[usize],
) -> Result<Rest, PickupError> {
    let rest_bodies = Bodies {
        table: true,
        fingers: [None, None],
        radius: driver.params.radius,
    };
    let state = match settle(driver, posed, table, support, rest_bodies) {
        Err(PickupError::Cancelled) => return Err(PickupError::Cancelled),
        s => s,
    };
    let mut events = Vec::new();
    let (max_displacement, table_contacts) = match &state {
        Ok((state, u)) => {
            events = rest_events(&driver.model, rest_bodies, state, &table.nodes);
            let max = u
                .chunks_exact(3)
                .map(|c| (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt())
                .fold(0.0, f64::max);
            (max, state.active().filter(|p| p.body == Body::Table).count())
        }
        Err(_) => (0.0, 0),
    };
    Ok(Rest {
        state,
        events,
        max_displacement,
        table_contacts,
    })
}

/// The weight (scaled by `scale`) carried by the table triangle's corners (in proportion to
/// the barycentric coordinates of the centre of mass's projection), from the state `zero`: a
/// start for Newton when from zero forces every table pair is on the free branch and nothing
/// resists the rigid motions.
fn corner_start(
    posed: &TetMesh3d,
    table: &TableTriangle,
    zero: &ContactSolution,
    weight: f64,
    scale: f64,
) -> ContactSolution {
    let corners = table.nodes;
    let p: Vec<Point3<f64>> = corners.iter().map(|&k| posed.vertices()[k]).collect();
    let com = posed.centroid();
    let area = |a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>| {
        (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y)
    };
    let whole = area(&p[0], &p[1], &p[2]);
    let mut lambda = [
        area(&com, &p[1], &p[2]) / whole,
        area(&p[0], &com, &p[2]) / whole,
        area(&p[0], &p[1], &com) / whole,
    ];
    if lambda.iter().any(|l| !l.is_finite() || *l < 0.0) {
        lambda = [1.0 / 3.0; 3];
    }
    let mut s = zero.clone();
    s.gamma = scale;
    s.pairs = corners
        .iter()
        .zip(lambda)
        .map(|(&node, l)| Pair {
            node,
            body: Body::Table,
            status: Status::Stick,
            force: Vector3::new(0.0, 0.0, scale * weight * l),
            relative: posed.vertices()[node].coords,
            gap: 0.0,
        })
        .collect();
    s
}

/// The weight (scaled by `scale`) carried by every node on the resting facet (`support`), in
/// proportion to its share of the facet's area (a third of each facet triangle's), all
/// sticking, from the state `zero`: the start for a base with many contacts (a flat base, a
/// ring, feet), close to the bonded solution.
fn facet_start(
    posed: &TetMesh3d,
    support: &[usize],
    zero: &ContactSolution,
    weight: f64,
    scale: f64,
) -> ContactSolution {
    let v = posed.vertices();
    let on: std::collections::HashSet<usize> = support.iter().copied().collect();
    // Ordered by node: the total below is summed in the same order every run (a hash map's
    // order, random per process, made the pick-up differ from run to run in the last bits).
    let mut share: std::collections::BTreeMap<usize, f64> = std::collections::BTreeMap::new();
    for t in posed.surface_triangles() {
        if t.iter().all(|k| on.contains(k)) {
            let a = 0.5 * (v[t[1]] - v[t[0]]).cross(&(v[t[2]] - v[t[0]])).norm();
            for &k in t {
                *share.entry(k).or_default() += a / 3.0;
            }
        }
    }
    let total: f64 = share.values().sum();
    let mut s = zero.clone();
    s.gamma = scale;
    s.pairs = support
        .iter()
        .map(|&node| {
            let w = if total > 0.0 {
                share.get(&node).copied().unwrap_or(0.0) / total
            } else {
                1.0 / support.len() as f64
            };
            Pair {
                node,
                body: Body::Table,
                status: Status::Stick,
                force: Vector3::new(0.0, 0.0, scale * weight * w),
                relative: v[node].coords,
                gap: 0.0,
            }
        })
        .collect();
    s
}

/// The object settles on the table under its weight. Returns the resting state and its
/// displacement field.
fn settle(
    driver: &mut Driver<'_>,
    posed: &TetMesh3d,
    table: &TableTriangle,
    support: &[usize],
    rest_bodies: Bodies,
) -> Result<(ContactSolution, Vec<f64>), PickupError> {
    let weight = driver.model.weight();
    let mut zero = driver.model.initial_state(rest_bodies);
    zero.gamma = 0.0;
    let carried = |scale: f64| corner_start(posed, table, &zero, weight, scale);
    let spread = |scale: f64| facet_start(posed, support, &zero, weight, scale);
    // The weight at once (from zero forces; from the corners carrying it when that start
    // leaves the object unheld; from the whole facet carrying it when that does not settle);
    // if Newton cannot settle the table contacts that way (nodes exactly at the kink
    // g = f_N = 0), the weight applied gradually in 4, 16, 64 steps, from the facet.
    let unsettled = |s: &Result<(ContactSolution, Vec<f64>), PickupError>| {
        matches!(
            s,
            Err(PickupError::Contact(
                Contact3dError::NotHeld { .. } | Contact3dError::NoConvergence { .. }
            ))
        )
    };
    let many = support.len() > 3;
    let mut settled = if many {
        driver.solve_with(&zero, rest_bodies, 1.0, Start::Frozen(&spread(1.0)))
    } else {
        driver.solve_from(&zero, rest_bodies, 1.0, None)
    };
    if many && unsettled(&settled) {
        settled = driver.solve_from(&zero, rest_bodies, 1.0, None);
    }
    if unsettled(&settled) {
        settled = driver.solve_from(&zero, rest_bodies, 1.0, Some(&carried(1.0)));
    }
    for n in [4, 16, 64] {
        if !matches!(
            settled,
            Err(PickupError::Contact(Contact3dError::NoConvergence { .. }))
        ) {
            break;
        }
        let mut s = (zero.clone(), Vec::new());
        let first = if support.len() > 3 {
            spread(1.0 / n as f64)
        } else {
            carried(1.0 / n as f64)
        };
        settled = (1..=n)
            .try_for_each(|k| {
                let start = match k {
                    1 if many => Start::Frozen(&first),
                    1 => Start::Guess(&first),
                    _ => Start::Previous,
                };
                s = driver.solve_with(&s.0, rest_bodies, k as f64 / n as f64, start)?;
                Ok::<(), PickupError>(())
            })
            .map(|()| s);
    }
    let (rest, rest_u) = settled?;
    driver.check(&zero, &rest, &rest_u, 0, Phase::Rest)?;
    Ok((rest, rest_u))
}

/// The events of settling: contacts beyond the table triangle's corners, and sliding at rest
/// (shown as a slip status).
fn rest_events(
    model: &ContactSolid,
    rest_bodies: Bodies,
    rest: &ContactSolution,
    corners: &[usize; 3],
) -> Vec<Event> {
    let mut events: Vec<Event> = changes(&model.initial_state(rest_bodies), rest)
        .into_iter()
        .filter(|(node, _, kind)| !(*kind == PickupEventKind::NewContact && corners.contains(node)))
        .map(|(node, body, kind)| Event {
            depth: 0.0,
            lift: 0.0,
            node,
            body,
            kind,
            phase: Phase::Rest,
        })
        .collect();
    for p in rest.active() {
        if p.status == Status::Slip {
            events.push(Event {
                depth: 0.0,
                lift: 0.0,
                node: p.node,
                body: p.body,
                kind: PickupEventKind::StickToSlip,
                phase: Phase::Rest,
            });
        }
    }
    events
}

/// Why the liftable weight stayed zero when a fingertip touches the object at one or two
/// nodes only (empty otherwise): such point-like contacts do not resist the object turning
/// about the line through them.
fn point_contact_note(s: &ContactSolution, w: f64) -> String {
    if w > 0.0 {
        return String::new();
    }
    let counts = [Body::Finger1, Body::Finger2].map(|b| s.active().filter(|p| p.body == b).count());
    if counts.iter().all(|&n| n > 2) {
        return String::new();
    }
    format!(
        " (the fingertips touch {} and {} nodes: point-like contacts give no resistance to turning about the line through them; larger tips or a finer mesh give contact patches)",
        counts[0], counts[1]
    )
}

/// The finger (0 or 1) all of whose contacts slide, if one does.
fn slipped_out(s: &ContactSolution) -> Option<usize> {
    (0..2).find(|&i| {
        let body = if i == 0 { Body::Finger1 } else { Body::Finger2 };
        let mut on = s.active().filter(|p| p.body == body).peekable();
        on.peek().is_some() && on.all(|p| p.status == Status::Slip)
    })
}

/// One step of the march from `state` at `t0` toward `target`, its state checked; `Ok(None)`
/// when the run ends there (the reason is in the report: the contacts no longer hold the
/// object, or the state could not be solved).
fn march(
    driver: &mut Driver<'_>,
    report: &mut Pickup,
    state: &ContactSolution,
    (t0, target): (f64, f64),
    what: &str,
    at: &dyn Fn(f64) -> Bodies,
) -> Result<Option<Advance>, PickupError> {
    let phase = report.phase;
    let index = report.states.len();
    let step = driver
        .advance(state, t0, target, at)
        .and_then(|(from, s, su, t, ev)| {
            driver.check(&from, &s, &su, index, phase)?;
            Ok((from, s, su, t, ev))
        });
    match step {
        Ok(x) => Ok(Some(x)),
        Err(PickupError::Contact(Contact3dError::NotHeld { pairs })) => {
            report.reason = not_held(pairs, what, target);
            Ok(None)
        }
        Err(PickupError::Cancelled) => Err(PickupError::Cancelled),
        Err(e) => {
            report.reason = format!(
                "the {what} state at {target:.4e} m could not be solved, even on steps halved six times: {e}"
            );
            report.unsolved = true;
            Ok(None)
        }
    }
}

/// Steps 3–5 from the resting state `rest` (field `rest_u`) of the run `report` describes:
/// the fingertips squeeze from their starts along their directions until the object is
/// liftable, then lift; the report gets the states, events, liftable weights, the height
/// lifted and the verdict.
pub(super) fn squeeze_and_lift(
    driver: &mut Driver<'_>,
    report: &mut Pickup,
    rest: ContactSolution,
    rest_u: Vec<f64>,
) -> Result<(), PickupError> {
    let params = driver.params;
    let (finger_start, directions) = (report.finger_start, report.directions);
    let (radius, step) = (params.radius, params.step);
    let squeeze_at = move |rho: f64| Bodies {
        table: true,
        fingers: [
            Some(finger_start[0] + directions[0] * rho),
            Some(finger_start[1] + directions[1] * rho),
        ],
        radius,
    };
    if let Some(p) = driver.progress {
        p.start(((params.max_depth + params.lift) / step).ceil() as usize + 1);
    }
    // Steps 3–4: squeeze until liftable.
    let mut state = rest;
    state.bodies = squeeze_at(0.0);
    report.phase = Phase::Squeeze;
    let Some((state, u, rho)) = squeeze(driver, report, state, rest_u, &squeeze_at)? else {
        report.lifted_height = 0.0;
        return Ok(());
    };
    // Step 5: lift.
    report.lift_depth = Some(rho);
    report.phase = Phase::Lift;
    let lift_at = move |l: f64| {
        let mut b = squeeze_at(rho);
        for c in b.fingers.iter_mut().flatten() {
            c.z += l;
        }
        b
    };
    let (state, u) = lift(driver, report, state, u, rho, &lift_at)?;
    lifted(report, &state, &u, params.lift);
    Ok(())
}

/// Steps 3–4: squeeze from `state` until the object is liftable. Returns the state, field and
/// depth the lift starts from, or `None` when the run ends in the squeeze (reason in the
/// report).
fn squeeze(
    driver: &mut Driver<'_>,
    report: &mut Pickup,
    mut state: ContactSolution,
    mut u: Vec<f64>,
    squeeze_at: &dyn Fn(f64) -> Bodies,
) -> Result<Option<(ContactSolution, Vec<f64>, f64)>, PickupError> {
    let params = driver.params;
    let weight = report.weight;
    let h_w = params.weight_step.unwrap_or(weight / 50.0);
    let needed = params.lift_factor * weight;
    let mut rho = 0.0;
    let mut w = 0.0;
    loop {
        if w >= needed {
            return Ok(Some((state, u, rho)));
        }
        if rho >= params.max_depth - 1e-12 * params.max_depth {
            report.reason = format!(
                "squeeze limit reached: at depth {:.4e} m the liftable weight is {:.4e} N, less than the {:.4e} N needed{}",
                rho,
                w,
                needed,
                point_contact_note(&state, w)
            );
            return Ok(None);
        }
        let target = (rho + params.step).min(params.max_depth);
        let Some((_, s, su, t, ev)) =
            march(driver, report, &state, (rho, target), "squeeze depth", squeeze_at)?
        else {
            return Ok(None);
        };
        for (node, body, kind) in ev {
            report.events.push(Event {
                depth: t,
                lift: 0.0,
                node,
                body,
                kind,
                phase: Phase::Squeeze,
            });
        }
        state = s;
        u = su;
        rho = t;
        w = liftable_weight(
            &driver.model,
            &state,
            &u,
            w,
            h_w,
            params.slide_fraction,
            1.05 * needed,
        );
        report.liftable_weight.push(Liftable { depth: rho, w });
        report.states.push(RecordedState {
            phase: Phase::Squeeze,
            depth: rho,
            lift: 0.0,
            contacts: state.clone(),
            displacement: params.record_fields.then(|| u.clone()),
        });
        if let Some(p) = driver.progress {
            p.done
                .store((rho / params.step) as usize, std::sync::atomic::Ordering::Relaxed);
        }
        if let Some(i) = slipped_out(&state) {
            report.reason = format!(
                "every contact of finger {} slides at squeeze depth {:.4e} m: the finger slips on the object",
                i + 1,
                rho
            );
            return Ok(None);
        }
    }
}

/// Step 5: lift the fingers from `state` at squeeze depth `rho`. Returns the last state and
/// its field (the reason in the report when the lift ended early).
fn lift(
    driver: &mut Driver<'_>,
    report: &mut Pickup,
    mut state: ContactSolution,
    mut u: Vec<f64>,
    rho: f64,
    lift_at: &dyn Fn(f64) -> Bodies,
) -> Result<(ContactSolution, Vec<f64>), PickupError> {
    let params = driver.params;
    let mut l = 0.0;
    while l < params.lift - 1e-12 * params.lift.max(1e-300) {
        let target = (l + params.step).min(params.lift);
        let Some((_, s, su, t, ev)) = march(driver, report, &state, (l, target), "lift height", lift_at)?
        else {
            break;
        };
        for (node, body, kind) in ev {
            report.events.push(Event {
                depth: rho,
                lift: t,
                node,
                body,
                kind,
                phase: Phase::Lift,
            });
        }
        state = s;
        u = su;
        l = t;
        report.states.push(RecordedState {
            phase: Phase::Lift,
            depth: rho,
            lift: l,
            contacts: state.clone(),
            displacement: params.record_fields.then(|| u.clone()),
        });
        if let Some(p) = driver.progress {
            p.done.store(
                ((params.max_depth + l) / params.step) as usize,
                std::sync::atomic::Ordering::Relaxed,
            );
        }
        if let Some(i) = slipped_out(&state) {
            report.reason = format!(
                "every contact of finger {} slides at lift height {:.4e} m: the object slips out of the grasp",
                i + 1,
                l
            );
            break;
        }
    }
    Ok((state, u))
}

/// The end of a run that lifted: the height of the object's lowest point (its resting
/// vertices displaced by `u`) above the table, and success when nothing touches the table any
/// more in `state`, after lifting the fingers by `lift` (unless the report already says why
/// the run failed).
fn lifted(report: &mut Pickup, state: &ContactSolution, u: &[f64], lift: f64) {
    let lowest = report
        .mesh
        .vertices()
        .iter()
        .enumerate()
        .map(|(k, p)| p.z + u[3 * k + 2])
        .fold(f64::INFINITY, f64::min);
    report.lifted_height = lowest.max(0.0);
    if report.reason.is_empty() {
        if state.active().any(|p| p.body == Body::Table) {
            report.reason = format!(
                "after lifting the fingers by {:.4e} m the object still touches the table",
                lift
            );
        } else {
            report.success = true;
        }
    }
}
