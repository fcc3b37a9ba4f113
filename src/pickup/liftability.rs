//! The liftability test of the squeeze (§6.6): the liftable weight w(ρ) with the table removed
//! and the finger contacts clamped.

use nalgebra::Vector3;

use super::contact3d::{Body, ContactSolid, ContactSolution, Pair};

/// The finger force and sliding counts of the liftability test at weight scale γ.
fn lift_test(
    model: &ContactSolid,
    finger_pairs: &[Pair],
    f0: &[Vector3<f64>],
    f1: &[Vector3<f64>],
    gamma: f64,
    normals: &[Vector3<f64>],
    slide_fraction: f64,
) -> bool {
    let mut slid = [0usize; 2];
    let mut count = [0usize; 2];
    for (k, p) in finger_pairs.iter().enumerate() {
        let f = f0[k] + f1[k] * gamma;
        let n = normals[k];
        let f_n = f.dot(&n);
        let f_t = (f - n * f_n).norm();
        let i = p.body.finger().unwrap_or(0);
        count[i] += 1;
        if f_n <= 0.0 || f_t > model.mu(p.body) * f_n {
            slid[i] += 1;
        }
    }
    let total: usize = count.iter().sum();
    let sliding: usize = slid.iter().sum();
    let finger_slides = (0..2).any(|i| count[i] == 0 || slid[i] == count[i]);
    !(finger_slides || (sliding as f64) > slide_fraction * total as f64)
}

/// The liftable weight w at `state` (table removed, finger contacts clamped where they are):
/// the forces are linear in the weight, f = f0 + γ f1; w is raised from `w_prev` in steps `h`
/// until the test fails (§6.6). Returns w(ρ).
pub(super) fn liftable_weight(
    model: &ContactSolid,
    state: &ContactSolution,
    u: &[f64],
    w_prev: f64,
    h: f64,
    slide_fraction: f64,
    w_cap: f64,
) -> f64 {
    let pairs: Vec<Pair> = state
        .active()
        .filter(|p| p.body != Body::Table)
        .copied()
        .collect();
    if pairs.is_empty() {
        return w_prev;
    }
    let Some((f0, f1)) = model.clamped_forces(&pairs, u) else {
        return w_prev;
    };
    let normals: Vec<Vector3<f64>> = pairs
        .iter()
        .map(|p| {
            let x =
                model.reference()[p.node] + Vector3::new(u[3 * p.node], u[3 * p.node + 1], u[3 * p.node + 2]);
            state.bodies.gap(p.body, &x).1
        })
        .collect();
    let mg = model.weight();
    let mut k = 1usize;
    let cap = (((w_cap - w_prev) / h).ceil().max(1.0) as usize) + 1;
    while k <= cap {
        let w = w_prev + k as f64 * h;
        if !lift_test(model, &pairs, &f0, &f1, w / mg, &normals, slide_fraction) {
            break;
        }
        k += 1;
    }
    w_prev + (k - 1) as f64 * h
}
