//! Squeezes the foam square between two round fingertips and prints the event log.
use std::sync::Arc;

use softgrasp::contact::{AreaSqueeze, AreaSqueezeParams};
use softgrasp::fem::Material;
use softgrasp::grasp::{EngineKind, SqueezeSolver};
use softgrasp::mesh::{MeshOptions, Shape};

fn main() {
    let mesh = Arc::new(
        Shape::Rectangle {
            width: 0.1,
            height: 0.1,
        }
        .mesh(&MeshOptions::with_size(0.005))
        .unwrap(),
    );
    let solver = SqueezeSolver::new(mesh.clone(), &Material::foam(), EngineKind::Compliance).unwrap();
    let top = solver.snap(nalgebra::Point2::new(0.0, 0.05)).unwrap();
    let bottom = solver.snap(nalgebra::Point2::new(0.0, -0.05)).unwrap();
    for mu in [0.05, 0.5, 5.0] {
        let sq = AreaSqueeze::new(
            &solver,
            AreaSqueezeParams {
                still: bottom,
                moving: top,
                radius: 0.02,
                mu,
                depth: 0.01,
                step: None,
                tolerance: None,
            },
        )
        .unwrap();
        let r = sq.run().unwrap();
        println!(
            "mu {mu}: success {} {:?}, {} events, contacts {}, F2 = {:?}, F1 = {:?}, work {:.4e}",
            r.success,
            r.reason,
            r.events.len(),
            r.final_state.contacts.len(),
            r.final_state.finger_force(2),
            r.final_state.finger_force(1),
            r.work
        );
        for e in r.events.iter().take(12) {
            println!(
                "   {:.5e} node {} finger {} {:?}",
                e.depth, e.node, e.finger, e.kind
            );
        }
    }
}
