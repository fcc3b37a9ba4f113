//! `softgrasp squeeze-area`: the event-driven squeeze with round fingertips (Chapter 5).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use clap::Args;
use nalgebra::Point2;
use serde::Serialize;

use super::grasp_cmd::{MaterialArgs, parse_point};
use softgrasp::contact2d::{AreaEventKind, AreaSqueeze, AreaSqueezeParams, Mode};
use softgrasp::grasp::{EngineKind, SqueezeSolver};
use softgrasp::kinematics::BarrettHand;

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct AreaArgs {
    /// Mesh (or outline) file of the object.
    pub mesh: PathBuf,
    /// Fingertip placements X,Y (m): the first finger stays still, the second moves toward it.
    #[arg(long = "at", value_parser = parse_point, allow_hyphen_values = true, num_args = 1, required = true)]
    pub at: Vec<[f64; 2]>,
    /// Fingertip radius (m).
    #[arg(long)]
    pub radius: f64,
    /// Target squeeze depth (m).
    #[arg(long)]
    pub depth: f64,
    /// Coefficient of friction μ ≥ 0.
    #[arg(long, allow_negative_numbers = true)]
    pub mu: f64,
    #[command(flatten)]
    pub material: MaterialArgs,
    /// Engine for the boundary compliance: compliance (sparse FEM, default), spectral or bem.
    #[arg(long, default_value = "compliance")]
    pub engine: EngineKind,
    /// Let the fingers turn as a Barrett hand's do while closing (Appendix C).
    #[arg(long)]
    pub barrett: bool,
    /// Depth step between event checks (m; default depth/100).
    #[arg(long)]
    pub step: Option<f64>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// PNG of the force profiles along each contact and the finger force against depth.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

#[derive(Debug, Serialize)]
struct EventOut {
    depth: f64,
    node: usize,
    finger: u8,
    kind: AreaEventKind,
}

#[derive(Debug, Serialize)]
struct ContactOut {
    node: usize,
    finger: u8,
    state: &'static str,
    position: [f64; 2],
    force: [f64; 2],
}

#[derive(Debug, Serialize)]
struct FinalOut {
    depth: f64,
    force_finger1: [f64; 2],
    force_finger2: [f64; 2],
    contacts: Vec<ContactOut>,
}

#[derive(Debug, Serialize)]
struct AreaReport {
    success: bool,
    reason: Option<String>,
    events: Vec<EventOut>,
    #[serde(rename = "final")]
    final_state: FinalOut,
    work: f64,
}

pub fn run(a: &AreaArgs) -> anyhow::Result<()> {
    if a.at.len() != 2 {
        anyhow::bail!(
            "give exactly two finger placements with --at X,Y (got {})",
            a.at.len()
        );
    }
    softgrasp::grasp::check_mu(a.mu)?;
    let material = a.material.material()?;
    let mesh = Arc::new(
        softgrasp::io::load_mesh(&a.mesh, None)
            .with_context(|| format!("cannot load {}", a.mesh.display()))?,
    );
    let still = softgrasp::grasp::snap_to_boundary(&mesh, Point2::new(a.at[0][0], a.at[0][1]))?;
    let moving = softgrasp::grasp::snap_to_boundary(&mesh, Point2::new(a.at[1][0], a.at[1][1]))?;
    let solver = SqueezeSolver::new(mesh.clone(), &material, a.engine)?;
    let params = AreaSqueezeParams {
        still,
        moving,
        radius: a.radius,
        mu: a.mu,
        depth: a.depth,
        step: a.step,
        tolerance: None,
        newton_iterations: None,
    };
    let mut squeeze = AreaSqueeze::new(&solver, params)?;
    if a.barrett {
        let hand = BarrettHand::default();
        let d0 = (squeeze.centre(1, 0.0) - squeeze.centre(2, 0.0)).norm();
        // Both ends of the squeeze must be reachable; the fingers turn symmetrically.
        hand.inverse(d0)?;
        hand.inverse(d0 - a.depth)?;
        // The senses follow the fingers' sides, not the order of --at.
        let [s1, s2] = softgrasp::kinematics::rotation_senses(squeeze.centre(1, 0.0), squeeze.centre(2, 0.0));
        squeeze = squeeze.with_rotation(move |d| {
            let al = hand.alpha(d0, d0 - d).unwrap_or(0.0);
            [s1 * al, s2 * al]
        });
    }
    let r = squeeze.run()?;
    if let Some(out) = &a.output {
        softgrasp::report::area_profiles_png(&mesh, a.radius, &r, out)?;
    }
    let s = &r.final_state;
    let report = AreaReport {
        success: r.success,
        reason: r.reason.clone(),
        events: r
            .events
            .iter()
            .map(|e| EventOut {
                depth: e.depth,
                node: e.node,
                finger: e.finger,
                kind: e.kind,
            })
            .collect(),
        final_state: FinalOut {
            depth: s.depth,
            force_finger1: s.finger_force(1).into(),
            force_finger2: s.finger_force(2).into(),
            contacts: s
                .contacts
                .iter()
                .enumerate()
                .map(|(i, c)| ContactOut {
                    node: c.node,
                    finger: c.finger,
                    state: match c.mode {
                        Mode::Stick { .. } => "stick",
                        Mode::Slip { .. } => "slip",
                    },
                    position: [s.positions[i].x, s.positions[i].y],
                    force: s.forces[i].into(),
                })
                .collect(),
        },
        work: r.work,
    };
    if a.json {
        outln!("{}", serde_json::to_string(&report)?);
    } else {
        outln!(
            "{}: depth {:.4e} m, {} events, {} contacts; finger forces F1 = ({:.4e}, {:.4e}) N, F2 = ({:.4e}, {:.4e}) N; work {:.4e} J",
            if r.success { "grasp held" } else { "grasp failed" },
            s.depth,
            r.events.len(),
            s.contacts.len(),
            report.final_state.force_finger1[0],
            report.final_state.force_finger1[1],
            report.final_state.force_finger2[0],
            report.final_state.force_finger2[1],
            r.work
        );
        if let Some(reason) = &r.reason {
            outln!("reason: {reason}");
        }
        for e in &r.events {
            outln!(
                "  {:.5e} m  node {:>5}  finger {}  {:?}",
                e.depth,
                e.node,
                e.finger,
                e.kind
            );
        }
    }
    Ok(())
}
