//! `softgrasp pickup`: picking a solid off the table with two round fingertips (Chapter 6,
//! Algorithm 2).

use std::path::PathBuf;
use std::sync::atomic::Ordering::Relaxed;
use std::time::Duration;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::{Point3, Vector3};
use serde::Serialize;

use softgrasp::fem::SolidMaterial;
use softgrasp::pickup::{self, Body, Phase, Pickup, PickupParams, Status};
use softgrasp::report::{self, ProfileCurve};
use softgrasp::task::Progress;

use super::mesh_cmd::triple;
use super::object::{PlaceArgs, PlacementOut};

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct PickupArgs {
    /// Tet mesh (.msh, .mesh, .node/.ele) or closed surface (.obj, .stl, .ply; meshed first).
    pub mesh: PathBuf,
    /// Where a fingertip first touches the object, X,Y,Z in the file's frame and --unit (twice:
    /// F1, F2): within half the local element size of the surface, snapped to the nearest
    /// surface node.
    #[arg(long = "at", value_parser = triple, allow_hyphen_values = true, num_args = 1, required = true)]
    pub at: Vec<[f64; 3]>,
    /// Squeeze directions d̂1, d̂2 in the resting frame (twice; default: F1 toward F2 and back).
    #[arg(long = "dir", value_parser = triple, allow_hyphen_values = true, num_args = 1)]
    pub dir: Vec<[f64; 3]>,
    /// F2 moves S per unit of F1.
    #[arg(long, default_value_t = 1.0)]
    pub s: f64,
    /// Fingertip radius R (m).
    #[arg(long)]
    pub radius: f64,
    /// Friction coefficient at the fingers μ_F.
    #[arg(long)]
    pub mu_finger: f64,
    /// Friction coefficient at the table μ_P.
    #[arg(long)]
    pub mu_table: f64,
    /// Young's modulus E (Pa).
    #[arg(long)]
    pub young: f64,
    /// Poisson's ratio ν.
    #[arg(long)]
    pub poisson: f64,
    /// Density (kg/m³).
    #[arg(long)]
    pub density: f64,
    /// Step of the squeeze depth and of the lift (m).
    #[arg(long, default_value_t = 2.5e-4)]
    pub step: f64,
    /// Squeeze limit (m): the pick-up fails if the object is not liftable by then.
    #[arg(long, default_value_t = 0.01)]
    pub max_depth: f64,
    /// How far the fingers lift (m).
    #[arg(long, default_value_t = 0.01)]
    pub lift: f64,
    /// Squeeze until w(ρ) ≥ FACTOR × m g before lifting (1: the thesis's rule).
    #[arg(long, default_value_t = 1.0)]
    pub lift_factor: f64,
    /// The surface triangle the object rests on, in the file's frame (default: the object is
    /// set down on its resting facet, three support nodes under its centre of mass).
    #[arg(long)]
    pub resting_triangle: Option<usize>,
    /// Element size for meshing a surface file (in --unit).
    #[arg(long)]
    pub size: Option<f64>,
    #[command(flatten)]
    pub place: PlaceArgs,
    /// Check every recorded state (equilibrium, penetration, cones, stick, slip).
    #[arg(long)]
    pub verify: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Plot w(ρ) against the weight and the finger forces against depth (.png).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

#[derive(Debug, Serialize)]
struct Rest {
    table_contacts: usize,
    max_displacement: f64,
}

#[derive(Debug, Serialize)]
struct EventOut {
    depth: f64,
    lift: f64,
    node: usize,
    body: Body,
    kind: pickup::PickupEventKind,
    phase: Phase,
}

#[derive(Debug, Serialize)]
struct ContactOut {
    node: usize,
    body: Body,
    state: &'static str,
    force: [f64; 3],
}

#[derive(Debug, Serialize)]
struct Final {
    force_finger1: [f64; 3],
    force_finger2: [f64; 3],
    contacts: Vec<ContactOut>,
}

#[derive(Debug, Serialize)]
struct ClosureOut {
    closure: bool,
    rank: usize,
    margin: f64,
    reason: String,
}

#[derive(Debug, Serialize)]
struct Report {
    success: bool,
    reason: String,
    /// Whether the two finger points and the resting triangle's centre are in force closure.
    force_closure: bool,
    force_closure_detail: ClosureOut,
    weight: f64,
    rest: Rest,
    events: Vec<EventOut>,
    liftable_weight: Vec<pickup::Liftable>,
    lift_depth: Option<f64>,
    lifted_height: f64,
    #[serde(rename = "final")]
    final_: Final,
    /// The surface triangle the object rests on, when the table triangle is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    resting_triangle: Option<usize>,
    /// The three nodes the object rests on first.
    table_triangle: [usize; 3],
    finger_nodes: [usize; 2],
    /// The finger points in the resting frame, the nodes they snapped to and the distances.
    fingers: [FingerOut; 2],
    states: usize,
    /// The phase the run ended in: rest, squeeze or lift.
    phase: Phase,
    /// The run ended because a state could not be solved (exit code 1).
    unsolved: bool,
    /// How the file's coordinates became the resting frame's.
    placement: PlacementOut,
}

#[derive(Debug, Serialize)]
struct FingerOut {
    node: usize,
    point: [f64; 3],
    surface_distance: f64,
    node_distance: f64,
}

fn arr(v: Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn report_of(r: &Pickup, placement: PlacementOut) -> Report {
    let last = r.final_state().map(|s| s.contacts.clone());
    let finger = |f: &pickup::FingerSnap| FingerOut {
        node: f.node,
        point: [f.point.x, f.point.y, f.point.z],
        surface_distance: f.surface_distance,
        node_distance: f.node_distance,
    };
    Report {
        success: r.success,
        reason: r.reason.clone(),
        force_closure: r.force_closure.closure,
        force_closure_detail: ClosureOut {
            closure: r.force_closure.closure,
            rank: r.force_closure.rank,
            margin: r.force_closure.margin,
            reason: r.force_closure.reason.clone(),
        },
        weight: r.weight,
        rest: Rest {
            table_contacts: r.rest_table_contacts,
            max_displacement: r.rest_max_displacement,
        },
        events: r
            .events
            .iter()
            .map(|e| EventOut {
                depth: e.depth,
                lift: e.lift,
                node: e.node,
                body: e.body,
                kind: e.kind,
                phase: e.phase,
            })
            .collect(),
        liftable_weight: r.liftable_weight.clone(),
        lift_depth: r.lift_depth,
        lifted_height: r.lifted_height,
        final_: Final {
            force_finger1: last
                .as_ref()
                .map_or([0.0; 3], |l| arr(l.body_force(Body::Finger1))),
            force_finger2: last
                .as_ref()
                .map_or([0.0; 3], |l| arr(l.body_force(Body::Finger2))),
            contacts: last
                .iter()
                .flat_map(|l| l.active())
                .map(|p| ContactOut {
                    node: p.node,
                    body: p.body,
                    state: if p.status == Status::Slip { "slip" } else { "stick" },
                    force: arr(p.force),
                })
                .collect(),
        },
        resting_triangle: r.table_triangle.surface_triangle,
        table_triangle: r.table_triangle.nodes,
        finger_nodes: r.finger_nodes,
        fingers: r.fingers.each_ref().map(finger),
        states: r.states.len(),
        phase: r.phase,
        unsolved: r.unsolved,
        placement,
    }
}

/// The finger force curves of the profile plot: |F| and its vertical part per finger, against
/// depth during the squeeze and depth + lift height during the lift.
fn force_curves(r: &Pickup) -> Vec<(String, Vec<(f64, f64)>)> {
    let mut out = Vec::new();
    for (name, body) in [("F1", Body::Finger1), ("F2", Body::Finger2)] {
        let x = |s: &pickup::RecordedState| s.depth + s.lift;
        let states = r.states.iter().filter(|s| s.phase != Phase::Rest);
        out.push((
            format!("|{name}| (N)"),
            states
                .clone()
                .map(|s| (x(s), s.contacts.body_force(body).norm()))
                .collect(),
        ));
        out.push((
            format!("{name} vertical (N)"),
            states.map(|s| (x(s), s.contacts.body_force(body).z)).collect(),
        ));
    }
    out
}

pub fn pickup(a: &PickupArgs) -> anyhow::Result<()> {
    if a.at.len() != 2 {
        anyhow::bail!(
            "give exactly two finger points: --at X,Y,Z --at X,Y,Z (got {})",
            a.at.len()
        );
    }
    if !a.dir.is_empty() && a.dir.len() != 2 {
        anyhow::bail!("give no --dir or exactly two (got {})", a.dir.len());
    }
    let material = SolidMaterial::new(a.young, a.poisson, a.density)?;
    // Set down on its resting facet unless a surface triangle of the file is named.
    let solid = super::object::load_solid(&a.mesh, &a.place, a.size, a.resting_triangle.is_none())?;
    let mesh = &solid.mesh;
    let p = |x: [f64; 3]| solid.placement.to_table(&Point3::new(x[0], x[1], x[2]));
    let mut params = PickupParams::new([p(a.at[0]), p(a.at[1])], a.radius);
    if a.dir.len() == 2 {
        let v = |x: [f64; 3]| Vector3::new(x[0], x[1], x[2]);
        params.dirs = Some([v(a.dir[0]), v(a.dir[1])]);
    }
    params.s = a.s;
    params.mu_finger = a.mu_finger;
    params.mu_table = a.mu_table;
    params.step = a.step;
    params.max_depth = a.max_depth;
    params.lift = a.lift;
    params.lift_factor = a.lift_factor;
    params.resting_triangle = a.resting_triangle;
    params.verify = a.verify;
    let progress = Progress::new();
    let bar = ProgressBar::new(0);
    bar.set_style(ProgressStyle::with_template(
        "{bar:30} {pos}/{len} steps of the pick-up",
    )?);
    let result = std::thread::scope(|s| {
        let h = s.spawn(|| pickup::pickup(mesh, &material, &params, Some(&progress)));
        while !h.is_finished() {
            bar.set_length(progress.total.load(Relaxed) as u64);
            bar.set_position(progress.done.load(Relaxed) as u64);
            std::thread::sleep(Duration::from_millis(50));
        }
        h.join()
    });
    bar.finish_and_clear();
    let r = result.map_err(|_| anyhow::anyhow!("the pick-up thread panicked"))??;
    if let Some(path) = &a.output {
        let lift: Vec<(f64, f64)> = r.liftable_weight.iter().map(|l| (l.depth, l.w)).collect();
        let curves = force_curves(&r);
        let curves: Vec<ProfileCurve<'_>> = curves
            .iter()
            .map(|(label, points)| ProfileCurve {
                label,
                points: points.clone(),
            })
            .collect();
        report::pickup_profile_png(&lift, r.weight, &curves, r.lift_depth, path)?;
    }
    let placement = solid
        .placement
        .then(&r.pose, r.pose != nalgebra::Isometry3::identity());
    let out = report_of(&r, PlacementOut::with(&solid, &placement));
    if a.json {
        println!("{}", serde_json::to_string(&out)?);
    } else {
        if let Some(line) = out.placement.text() {
            println!("{line}");
        }
        for (i, f) in r.fingers.iter().enumerate() {
            println!(
                "finger {}: at ({:.5}, {:.5}, {:.5}) m, {:.3e} m from the surface, on node {} ({:.3e} m away)",
                i + 1,
                f.point.x,
                f.point.y,
                f.point.z,
                f.surface_distance,
                f.node,
                f.node_distance
            );
        }
        println!(
            "{}: {}",
            if r.success { "lifted" } else { "not lifted" },
            if r.success {
                "the object hangs free in the fingers"
            } else {
                r.reason.as_str()
            }
        );
        println!(
            "weight {:.4e} N; force closure {}; at rest {} table contacts, max |δ| {:.3e} m",
            r.weight,
            if r.force_closure.closure { "yes" } else { "no" },
            r.rest_table_contacts,
            r.rest_max_displacement
        );
        if let Some(d) = r.lift_depth {
            println!(
                "liftable at squeeze depth {d:.4e} m; lowest point {:.3e} m above the table",
                r.lifted_height
            );
        }
        let count = |phase: Phase| r.events.iter().filter(|e| e.phase == phase).count();
        println!(
            "events: {} at rest, {} in the squeeze, {} in the lift; {} states",
            count(Phase::Rest),
            count(Phase::Squeeze),
            count(Phase::Lift),
            r.states.len()
        );
        println!(
            "final finger forces F1 {:?} N, F2 {:?} N",
            out.final_.force_finger1.map(|x| (x * 1e4).round() / 1e4),
            out.final_.force_finger2.map(|x| (x * 1e4).round() / 1e4)
        );
    }
    if r.unsolved {
        anyhow::bail!(
            "the pick-up stopped in the {} phase: {}",
            r.phase.name(),
            r.reason
        );
    }
    Ok(())
}
