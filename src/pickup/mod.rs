//! Picking a soft solid off a table with two round fingertips (thesis Chapter 6, Algorithm 2).
//!
//! 1. Force closure of the two finger contacts with the centre of the resting triangle, as
//!    frictional point contacts on the rigid shape ([`closure`], a cone program).
//! 2. The resting configuration under gravity (§6.5): table contacts grow where nodes would
//!    go below the plane and slide where their force leaves the table's cone.
//! 3. and 4. The squeeze (§6.6): fingertip F1 translates along d̂1 and F2 along d̂2 by s per unit of
//!    F1; contacts appear, break, stick and slip (the four events of §5.2, each located in depth
//!    by bisection to [`EVENT_TOLERANCE`] of the step); after each state the liftable weight
//!    w(ρ) is updated with the table removed and the finger contacts clamped, in steps h,
//!    until a finger would slide or the sliding fraction passes a threshold.
//! 5. Once w(ρ) ≥ m g both fingers translate up: table contacts break; success when the
//!    object hangs free in the fingers, failure when all contacts of one finger slide (it
//!    slips out) or the squeeze limit comes first.
//!
//! Every state is computed by [`contact3d::ContactSolid`] from one factorization of K and the
//! compliance of the candidate contact nodes, and can be verified against its conditions.
//!
//! The code by concept: `params.rs` (what a run is given and why it is refused:
//! [`PickupParams`], [`PickupError`]), `report.rs` (what it returns: [`Pickup`]), `pose.rs`
//! (the object set down on the table, [`resting_pose`]; the fingers snapped to its surface;
//! [`opposite_points`]), `driver.rs` (one step of the march: a solve with candidates added for
//! untracked penetrations, steps halved, events located by bisection, states predicted along
//! the path), `liftability.rs` (w(ρ)) and `phases.rs` (settling, squeeze, lift); [`pickup`]
//! runs them in order. The contact solver is [`contact3d`], with its shared types in
//! `contact_types.rs`, the Newton method in `newton.rs` and its linear solves in `lu_cache.rs`.

pub mod closure;
pub mod contact3d;
mod contact_types;
mod driver;
mod liftability;
mod lu_cache;
mod newton;
mod params;
mod phases;
mod pose;
mod report;

use nalgebra::{Point3, Vector3};

use crate::fem::{ElasticMaterial, SolidMaterial};
use crate::mesh::TetMesh3d;
use crate::mesh::placement::TableTriangle;
use crate::task::Progress;
pub use closure::{ClosureError, ForceClosure, PointContact, force_closure};
pub use contact3d::{
    Bodies, Body, Contact3dError, ContactSolid, ContactSolution, Pair, Start, Status, Violation,
};
use driver::Driver;
pub use driver::EVENT_TOLERANCE;
pub use params::{PickupError, PickupParams, RestingFailure};
use phases::{rest_phase, squeeze_and_lift};
use pose::{finger_paths, posed_on, snap_fingers};
pub use pose::{opposite_points, resting_pose, surface_normals};
pub use report::{Event, FingerSnap, Liftable, Phase, Pickup, PickupEventKind, RecordedState};

/// Runs Algorithm 2 on `mesh` with `material` and `params` (finger points in `mesh`'s frame;
/// the object is first set down on its resting facet, [`resting_pose`]).
///
/// Bad input is an error. A run that fails — no force closure, a finger that slips, the
/// squeeze limit, or a state that cannot be solved even on refined steps
/// ([`Pickup::unsolved`]) — returns its whole report with the states so far.
pub fn pickup(
    mesh: &TetMesh3d,
    material: &SolidMaterial,
    params: &PickupParams,
    progress: Option<&Progress>,
) -> Result<Pickup, PickupError> {
    params.validate()?;
    material
        .validate()
        .map_err(crate::fem::FemError::from)
        .map_err(Contact3dError::from)?;
    let (table, posed, pose) = posed_on(mesh, params.resting_triangle)?;
    let fingers = snap_fingers(&posed, &pose, &params.at)?;
    let finger_nodes = fingers.map(|f| f.node);
    let (mut driver, support) = contact_model(&posed, material, params, finger_nodes, progress)?;
    let weight = driver.model.weight();
    // Step 2: the resting configuration.
    let rest = rest_phase(&mut driver, &posed, &table, &support)?;
    // Fingertips touching the resting object at p_i, p_j (the undeformed object when the
    // resting state could not be solved).
    let v = posed.vertices();
    let x_rest: Vec<Point3<f64>> = match &rest.state {
        Ok((_, u)) => crate::gravity::moved_vertices(v, u, 1.0),
        Err(_) => v.to_vec(),
    };
    let normals = surface_normals(&posed, &x_rest);
    let (finger_start, directions) = finger_paths(params, &x_rest, &normals, finger_nodes)?;
    // Step 1: force closure on the rigid (resting) shape.
    let fc = closure_at_rest(params, &posed, &table, &x_rest, &normals, finger_nodes)?;
    let mut report = Pickup {
        success: false,
        reason: String::new(),
        phase: Phase::Rest,
        unsolved: false,
        force_closure: fc.clone(),
        weight,
        mesh: posed.clone(),
        pose,
        table_triangle: table,
        finger_nodes,
        fingers,
        directions,
        finger_start,
        radius: params.radius,
        rest_table_contacts: rest.table_contacts,
        rest_max_displacement: rest.max_displacement,
        events: rest.events,
        liftable_weight: vec![Liftable { depth: 0.0, w: 0.0 }],
        lift_depth: None,
        lifted_height: 0.0,
        states: Vec::new(),
    };
    let (rest, rest_u) = match rest.state {
        Ok(s) => s,
        Err(e) => {
            report.reason = format!("the resting state could not be solved: {e}");
            report.unsolved = true;
            return Ok(report);
        }
    };
    report.states.push(RecordedState {
        phase: Phase::Rest,
        depth: 0.0,
        lift: 0.0,
        contacts: rest.clone(),
        displacement: params.record_fields.then(|| rest_u.clone()),
    });
    if !fc.closure {
        report.reason = format!("no force closure: {}", fc.reason);
        return Ok(report);
    }
    // Steps 3–5: squeeze until liftable, then lift.
    squeeze_and_lift(&mut driver, &mut report, rest, rest_u)?;
    Ok(report)
}

/// The contact model of the object `posed` on the table and the driver of the march over it:
/// K factorised once and the compliance of the candidates (the nodes near the table and near
/// the finger nodes); also the nodes on the table plane (the resting facet's support).
fn contact_model<'a>(
    posed: &TetMesh3d,
    material: &SolidMaterial,
    params: &'a PickupParams,
    finger_nodes: [usize; 2],
    progress: Option<&'a Progress>,
) -> Result<(Driver<'a>, Vec<usize>), PickupError> {
    let v = posed.vertices();
    let (lo, hi) = posed.bounding_box();
    let diag = (hi - lo).norm();
    // The nodes on the table plane (the resting facet's support).
    let support: Vec<usize> = posed
        .surface_nodes()
        .iter()
        .copied()
        .filter(|&k| v[k].z <= crate::mesh::placement::RESTING_TOL * diag)
        .collect();
    // Candidates: the nodes near the table and near the finger points.
    let height = hi.z - lo.z;
    let reach = (0.6 * params.radius).max(4.0 * params.step).min(0.5 * diag);
    let candidates: Vec<usize> = posed
        .surface_nodes()
        .iter()
        .copied()
        .filter(|&k| v[k].z <= 0.05 * height || finger_nodes.iter().any(|&f| (v[k] - v[f]).norm() <= reach))
        .collect();
    let model = ContactSolid::new(posed, material, params.mu_finger, params.mu_table, &candidates)?;
    let driver = Driver::new(model, params, 0.05 * height, 1e-9 * diag, progress);
    Ok((driver, support))
}

/// Step 1: force closure of the two finger contacts (at the finger nodes, along the inward
/// `normals`) with the centre of the table triangle, as frictional point contacts on the
/// rigid resting shape `x_rest`.
fn closure_at_rest(
    params: &PickupParams,
    posed: &TetMesh3d,
    table: &TableTriangle,
    x_rest: &[Point3<f64>],
    normals: &[Vector3<f64>],
    [pi, pj]: [usize; 2],
) -> Result<ForceClosure, PickupError> {
    let (lo, hi) = posed.bounding_box();
    let diag = (hi - lo).norm();
    let tri_centre = Point3::from(
        table
            .nodes
            .iter()
            .map(|&k| x_rest[k].coords)
            .sum::<Vector3<f64>>()
            / 3.0,
    );
    let com = posed.centroid();
    let fc = force_closure(
        &[
            PointContact {
                point: x_rest[pi],
                normal: -normals[pi],
                mu: params.mu_finger,
            },
            PointContact {
                point: x_rest[pj],
                normal: -normals[pj],
                mu: params.mu_finger,
            },
            PointContact {
                point: tri_centre,
                normal: Vector3::z(),
                mu: params.mu_table,
            },
        ],
        com,
        diag,
    )?;
    Ok(fc)
}
