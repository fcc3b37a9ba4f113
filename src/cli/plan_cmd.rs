//! `softgrasp plan`: finger paths that lift a ring off a table (Chapter 8).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::{Point2, Vector2, Vector4};
use serde::Serialize;

use super::grasp_cmd::parse_point;
use softgrasp::plan::{
    ConeRatioDistribution, RingLift, RingLiftParams, RingPlan, RingPlanOptions, RrtParams, Sampling,
    plan_ring,
};
use softgrasp::task::Progress;
use softgrasp::thin_ring::Ring;

/// The thesis's §8.4 goal, for comparison.
pub const THESIS_GOAL: [f64; 4] = [1.521e-2, 1.162e-2, 1.521e-2, 1.164e-2];

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct PlanArgs {
    /// Object to lift: a ring outline (polyline/SVG), or with --solid (or a triangle mesh file)
    /// a solid; without it, the §8.4 ellipse ring.
    pub object: Option<PathBuf>,
    /// Treat OBJECT as a solid (meshed if it is an outline) gripped in area contact (§8.3).
    #[arg(long)]
    pub solid: bool,
    /// Solid: fingertip placements X,Y (snapped to boundary nodes).
    #[arg(long = "at", value_parser = parse_point, num_args = 1, allow_hyphen_values = true)]
    pub at: Vec<[f64; 2]>,
    /// Solid: fingertip radius (m).
    #[arg(long, default_value_t = 0.02)]
    pub radius: f64,
    /// Solid: squeeze depth of the first contact estimate (m).
    #[arg(long, default_value_t = 0.005)]
    pub depth: f64,
    /// Solid: Poisson's ratio.
    #[arg(long, default_value_t = 0.3)]
    pub poisson: f64,
    /// Nodes of the §8.4 ellipse (a multiple of 8).
    #[arg(long, default_value_t = 120)]
    pub nodes: usize,
    /// Finger placement on the §8.4 ellipse: parametric angle below the horizontal (degrees).
    #[arg(long, default_value_t = 0.0)]
    pub finger_angle: f64,
    /// For an outline: the two support points X,Y (snapped to nodes; the ring is turned so that
    /// they are level).
    #[arg(long = "support", value_parser = parse_point, num_args = 1, allow_hyphen_values = true)]
    pub support: Vec<[f64; 2]>,
    /// For an outline: the two finger points X,Y (p3, p4; snapped to nodes).
    #[arg(long = "finger", value_parser = parse_point, num_args = 1, allow_hyphen_values = true)]
    pub finger: Vec<[f64; 2]>,
    /// Thickness (m): the ring's cross-section h (default 1.8e-3) or the solid plate's
    /// (default 0.0254).
    #[arg(long)]
    pub thickness: Option<f64>,
    /// Ring width w (m), for an outline.
    #[arg(long, default_value_t = 0.012)]
    pub width: f64,
    /// Young's modulus (Pa): default 5e7 for rings, 5e4 (foam) for solids.
    #[arg(long)]
    pub young: Option<f64>,
    /// Density (kg/m³): default 1e3 for rings, 30 (foam) for solids.
    #[arg(long)]
    pub density: Option<f64>,
    /// Friction coefficient at the fingers.
    #[arg(long, default_value_t = 0.8)]
    pub mu: f64,
    /// Safety factor κ ∈ (0, 1]: the usable cone half-angle is atan(κμ).
    #[arg(long, default_value_t = 1.0)]
    pub kappa: f64,
    /// Allow support forces to go negative along the path (the thesis's constraint set).
    #[arg(long)]
    pub no_support_constraint: bool,
    /// Random seed of the planner.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// RRT iterations before giving up.
    #[arg(long, default_value_t = 20_000)]
    pub iterations: usize,
    /// Stability-biased sampling (8.43) instead of uniform.
    #[arg(long)]
    pub biased: bool,
    /// σ of the biased sampling (both ratios).
    #[arg(long, default_value_t = 0.5)]
    pub sigma: f64,
    /// Planning box: the segment 0 → goal enlarged by this × |goal|.
    #[arg(long, default_value_t = 0.5)]
    pub margin: f64,
    /// Dense samples of the shortened path.
    #[arg(long, default_value_t = 400)]
    pub samples: usize,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// PNG of the finger trajectories and the trees.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

#[derive(Debug, Serialize)]
struct SampleOut {
    t: f64,
    psi: [f64; 4],
    cone_ratio: [f64; 2],
    support_force: [f64; 2],
}

#[derive(Debug, Serialize)]
struct PlanOut {
    goal: [f64; 4],
    raw_path: Vec<[f64; 4]>,
    path: Vec<[f64; 4]>,
    work: f64,
    straight_failure_fraction: Option<f64>,
    straight_feasible: Vec<[f64; 2]>,
    samples: Vec<SampleOut>,
    iterations: usize,
    tree_sizes: [usize; 2],
    thesis_goal: [f64; 4],
}

fn arr(v: &Vector4<f64>) -> [f64; 4] {
    [v[0], v[1], v[2], v[3]]
}

/// Builds the lift problem the arguments describe.
pub fn build_lift(a: &PlanArgs) -> anyhow::Result<RingLift> {
    let params = RingLiftParams {
        mu: a.mu,
        kappa: a.kappa,
        keep_supports: !a.no_support_constraint,
        ..RingLiftParams::default()
    };
    let Some(path) = &a.object else {
        return Ok(RingLift::section_8_4(a.nodes, a.finger_angle, params)?);
    };
    let outline =
        match softgrasp::io::read_file(path).with_context(|| format!("reading {}", path.display()))? {
            softgrasp::io::MeshSource::Outline(o) => o,
            softgrasp::io::MeshSource::Mesh(_) => {
                anyhow::bail!(
                    "{} is a triangle mesh; `plan` lifts rings given by an outline",
                    path.display()
                )
            }
        };
    if a.support.len() != 2 || a.finger.len() != 2 {
        anyhow::bail!("a ring outline needs --support X,Y twice and --finger X,Y twice");
    }
    let pts = outline.loops()[0].clone();
    let ring = Ring::new(
        pts,
        a.thickness.unwrap_or(1.8e-3),
        a.width,
        a.young.unwrap_or(5e7),
        a.density.unwrap_or(1e3),
    )?;
    let nearest = |p: [f64; 2]| {
        let q = Point2::new(p[0], p[1]);
        (0..ring.len())
            .min_by(|&i, &j| {
                (ring.nodes()[i] - q)
                    .norm()
                    .total_cmp(&(ring.nodes()[j] - q).norm())
            })
            .unwrap_or(0)
    };
    let nodes = [
        nearest(a.support[0]),
        nearest(a.support[1]),
        nearest(a.finger[0]),
        nearest(a.finger[1]),
    ];
    // Level the supports: turn the ring about p1 so that p2 has the same height.
    let d = ring.nodes()[nodes[1]] - ring.nodes()[nodes[0]];
    let turn = -d.y.atan2(d.x) + if d.x < 0.0 { std::f64::consts::PI } else { 0.0 };
    let rot = nalgebra::Rotation2::new(turn);
    let origin = ring.nodes()[nodes[0]];
    let mut turned: Vec<Point2<f64>> = ring.nodes().iter().map(|p| origin + rot * (p - origin)).collect();
    turned[nodes[1]].y = turned[nodes[0]].y;
    // A rotation keeps the (counter-clockwise) orientation, so Ring::new keeps the node order.
    let ring = Ring::new(
        turned,
        ring.thickness(),
        ring.width(),
        ring.young(),
        ring.density(),
    )?;
    if turn.abs() > 1e-12 {
        eprintln!(
            "note: the ring was turned by {:.3}° to level its supports",
            turn.to_degrees()
        );
    }
    Ok(RingLift::new(ring, nodes, Vector2::new(0.0, -9.81), params)?)
}

pub fn run(a: &PlanArgs) -> anyhow::Result<()> {
    if let Some(path) = &a.object
        && (a.solid
            || matches!(
                softgrasp::io::Format::from_path(path),
                Some(softgrasp::io::Format::Msh | softgrasp::io::Format::Obj)
            ))
    {
        return run_solid(a, path);
    }
    let lift = build_lift(a)?;
    let sampling = if a.biased {
        Sampling::ConeBiased(ConeRatioDistribution::new([0.0, 0.0], [a.sigma, a.sigma])?)
    } else {
        Sampling::Uniform
    };
    let options = RingPlanOptions {
        rrt: RrtParams {
            seed: a.seed,
            max_iterations: a.iterations,
            ..RrtParams::default()
        },
        sampling,
        margin: a.margin,
        samples: a.samples,
    };
    let progress = Progress::new();
    let bar = ProgressBar::new(a.iterations as u64);
    bar.set_style(
        ProgressStyle::with_template("planning {bar:40} {pos}/{len} iterations").expect("valid template"),
    );
    let plan = plan_ring(&lift, &options, &progress, &mut |trees, it| {
        bar.set_position(it as u64);
        bar.set_message(format!(
            "{} + {} nodes",
            trees[0].nodes.len(),
            trees[1].nodes.len()
        ));
    });
    bar.finish_and_clear();
    let plan = plan?;
    if let Some(out) = &a.output {
        softgrasp::report::plan_png(&lift, &plan, out)?;
    }
    if a.json {
        let out = PlanOut {
            goal: arr(&plan.goal.psi),
            raw_path: plan.raw_path.iter().map(arr).collect(),
            path: plan.path.iter().map(arr).collect(),
            work: plan.work,
            straight_failure_fraction: plan.straight_failure_fraction,
            straight_feasible: plan.straight_feasible.iter().map(|&(a, b)| [a, b]).collect(),
            samples: plan
                .samples
                .iter()
                .map(|s| SampleOut {
                    t: s.t,
                    psi: arr(&s.psi),
                    cone_ratio: s.cone_ratio,
                    support_force: [s.support_force.x, s.support_force.y],
                })
                .collect(),
            iterations: plan.iterations,
            tree_sizes: [plan.trees[0].len(), plan.trees[1].len()],
            thesis_goal: THESIS_GOAL,
        };
        outln!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print_summary(&lift, &plan);
    }
    if let Some(out) = &a.output {
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}

fn fmt4(v: &Vector4<f64>) -> String {
    format!(
        "({:.3}, {:.3}, {:.3}, {:.3})×10⁻²",
        v[0] * 100.0,
        v[1] * 100.0,
        v[2] * 100.0,
        v[3] * 100.0
    )
}

fn print_summary(lift: &RingLift, plan: &RingPlan) {
    let [p1, p2, p3, p4] = lift.setup.nodes;
    outln!(
        "ring: {} nodes; supports {p1}, {p2}; fingers {p3}, {p4}; resting support forces {:.4} N, {:.4} N",
        lift.ring.len(),
        lift.setup.rest_support.x,
        lift.setup.rest_support.y
    );
    outln!(
        "goal Ψ* = {}  (thesis: {})",
        fmt4(&plan.goal.psi),
        fmt4(&Vector4::from(THESIS_GOAL))
    );
    outln!("finger work W = {:.4e} J", plan.work);
    match plan.straight_failure_fraction {
        Some(t) => outln!(
            "straight path 0 → Ψ* leaves the constraints at {t:.3} of the goal; feasible on {}",
            plan.straight_feasible
                .iter()
                .map(|(a, b)| format!("[{a:.3}, {b:.3}]"))
                .collect::<Vec<_>>()
                .join(" ∪ ")
        ),
        None => outln!("straight path 0 → Ψ* is feasible"),
    }
    outln!(
        "RRT: {} iterations, trees {} + {} nodes; way-points raw {} → shortened {}",
        plan.iterations,
        plan.trees[0].len(),
        plan.trees[1].len(),
        plan.raw_path.len(),
        plan.path.len()
    );
    for (k, p) in plan.path.iter().enumerate() {
        outln!("  {k}: {}", fmt4(p));
    }
    let worst = plan
        .samples
        .iter()
        .map(|s| s.cone_ratio[0].max(s.cone_ratio[1]))
        .fold(0.0, f64::max);
    outln!("largest cone ratio along the path: {worst:.4} (≤ 1 inside the cones)");
}

#[derive(Debug, Serialize)]
struct RoundOut {
    depth: f64,
    contacts: [Vec<usize>; 2],
    goal_phi: [f64; 2],
}

#[derive(Debug, Serialize)]
struct SolidOut {
    goal: [f64; 4],
    raw_path: Vec<[f64; 4]>,
    path: Vec<[f64; 4]>,
    work: f64,
    straight_failure_fraction: Option<f64>,
    samples: Vec<SampleOut>,
    iterations: usize,
    goal_phi: [f64; 2],
    rounds: Vec<RoundOut>,
    contacts_converged: bool,
}

/// §8.3: a solid gripped by round fingertips.
fn run_solid(a: &PlanArgs, path: &std::path::Path) -> anyhow::Result<()> {
    use softgrasp::plan::{SolidLiftParams, SolidProblem};
    if a.at.len() != 2 {
        anyhow::bail!("a solid needs two fingertip placements: --at X,Y --at X,Y");
    }
    let mesh = std::sync::Arc::new(
        softgrasp::io::load_mesh(path, None).with_context(|| format!("loading {}", path.display()))?,
    );
    let material = softgrasp::fem::Material::new(
        a.young.unwrap_or(5e4),
        a.poisson,
        a.thickness.unwrap_or(0.0254),
        a.density.unwrap_or(30.0),
    )?;
    let snap = |p: [f64; 2]| softgrasp::grasp::snap_to_boundary(&mesh, Point2::new(p[0], p[1]));
    let params = SolidLiftParams {
        fingers: [snap(a.at[0])?, snap(a.at[1])?],
        radius: a.radius,
        mu: a.mu,
        kappa: a.kappa,
        depth: a.depth,
        max_rounds: 10,
        tolerance: 1e-9,
    };
    let problem = SolidProblem::new(mesh, &material, params)?;
    let spinner = ProgressBar::new_spinner();
    spinner.set_message("estimating contacts and planning");
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    let rrt = RrtParams {
        seed: a.seed,
        max_iterations: a.iterations,
        ..RrtParams::default()
    };
    let plan = problem.plan(&rrt, a.margin, &Progress::new());
    spinner.finish_and_clear();
    let plan = plan?;
    let lift = &plan.lift;
    if let Some(out) = &a.output {
        softgrasp::report::solid_plan_png(&problem, &plan, out)?;
    }
    let samples: Vec<SampleOut> = softgrasp::plan::plate_lift::path_samples(&plan.path, a.samples)
        .into_iter()
        .map(|(t, phi)| SampleOut {
            t,
            psi: arr(&lift.psi(&phi)),
            cone_ratio: lift.cone_ratios(&phi),
            support_force: [lift.forces(&phi).1, 0.0],
        })
        .collect();
    if a.json {
        let out = SolidOut {
            goal: arr(&plan.goal_psi),
            raw_path: plan.raw_path.iter().map(|p| arr(&lift.psi(p))).collect(),
            path: plan.path.iter().map(|p| arr(&lift.psi(p))).collect(),
            work: plan.work,
            straight_failure_fraction: plan.straight_failure_fraction,
            samples,
            iterations: plan.iterations,
            goal_phi: [plan.goal.x, plan.goal.y],
            rounds: plan
                .rounds
                .iter()
                .map(|r| RoundOut {
                    depth: r.depth,
                    contacts: r.contacts.clone(),
                    goal_phi: [r.goal.x, r.goal.y],
                })
                .collect(),
            contacts_converged: plan.contacts_converged,
        };
        outln!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        outln!(
            "solid: {} vertices; table node {}; weight {:.4e} N",
            problem.mesh.num_vertices(),
            problem.low(),
            lift.weight()
        );
        for (k, r) in plan.rounds.iter().enumerate() {
            outln!(
                "  contact estimate {}: squeeze depth {:.3e} m, contacts {} + {} nodes, goal (s, l) = ({:.3e}, {:.3e}) m",
                k + 1,
                r.depth,
                r.contacts[0].len(),
                r.contacts[1].len(),
                r.goal.x,
                r.goal.y
            );
        }
        if !plan.contacts_converged {
            outln!(
                "  warning: the contact estimates did not repeat within {} rounds; the plan uses the last one",
                plan.rounds.len()
            );
        }
        outln!(
            "goal Ψ* = {}; finger work {:.4e} J",
            fmt4(&plan.goal_psi),
            plan.work
        );
        match plan.straight_failure_fraction {
            Some(t) => outln!("straight path leaves the constraints at {t:.3} of the goal"),
            None => outln!("straight path is feasible"),
        }
        outln!(
            "RRT: {} iterations; way-points raw {} -> shortened {}",
            plan.iterations,
            plan.raw_path.len(),
            plan.path.len()
        );
    }
    if let Some(out) = &a.output {
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}
