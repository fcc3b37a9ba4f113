//! `softgrasp bench grasp-map`: the graspable-region map by both 2D engines.

use indicatif::ProgressBar;
use serde::Serialize;
use softgrasp::bench::{MapTiming, compliance_refusal, fitted_exponent, time_grasp_map, time_grasp_map_with};
use softgrasp::grasp::{EngineKind, EngineOptions};
use softgrasp::solve::{ComplianceMethod, ComplianceOptions};

#[derive(Debug, Serialize)]
struct GraspBenchReport {
    nodes: usize,
    boundary: usize,
    spectral_s: f64,
    compliance_s: f64,
    ratio: f64,
    per_test_us: f64,
    /// Whether both engines produced the same map.
    maps_agree: bool,
    spectral: MapTiming,
    compliance: MapTiming,
    /// Compliance engine on refined meshes (the first row is the mesh above).
    scaling: Vec<MapTiming>,
    /// Fitted exponent of the compliance engine's whole-map time against vertices.
    exponent: Option<f64>,
    /// The compliance engine's dense budget (bytes).
    budget_bytes: usize,
    /// The largest mesh again with a smaller budget: the typed refusal.
    refusal: Option<Refusal>,
}

#[derive(Debug, Serialize)]
struct Refusal {
    nodes: usize,
    budget_bytes: usize,
    /// The error's message (`None`: accepted, the budget was large enough).
    error: Option<String>,
}

/// The graspable-region map by both 2D engines, the compliance engine's growth on refined
/// meshes, and its typed refusal under a small budget.
#[allow(clippy::too_many_arguments)]
pub(super) fn grasp_map_bench(
    mesh: Option<&std::path::Path>,
    sizes: &[usize],
    rho: f64,
    mu: f64,
    reps: usize,
    method: ComplianceMethod,
    budget_mib: usize,
    refusal_budget_mib: usize,
    json: bool,
) -> anyhow::Result<()> {
    let mesh = std::sync::Arc::new(match mesh {
        Some(p) => softgrasp::io::load_mesh(p, None)?,
        None => softgrasp::mesh::reference::lobed_solid(),
    });
    let budget_bytes = budget_mib.saturating_mul(1 << 20);
    let options = EngineOptions {
        compliance: ComplianceOptions {
            budget_bytes,
            method,
            ..Default::default()
        },
    };
    let spinner = ProgressBar::new_spinner();
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    spinner.set_message("compliance engine");
    let (compliance, cmap) = time_grasp_map_with(&mesh, EngineKind::Compliance, &options, rho, mu, reps)?;
    spinner.set_message("spectral engine (dense decomposition, O(n³))");
    let (spectral, smap) = time_grasp_map(&mesh, EngineKind::Spectral, rho, mu)?;
    let mut scaling = vec![compliance.clone()];
    let mut largest = None;
    for &s in sizes.iter().filter(|&&s| s > 0) {
        spinner.set_message(format!("compliance engine, ~{s} vertices"));
        let refined = std::sync::Arc::new(softgrasp::mesh::reference::lobed_solid_with_vertices(s));
        scaling.push(time_grasp_map_with(&refined, EngineKind::Compliance, &options, rho, mu, reps)?.0);
        largest = Some(refined);
    }
    let refusal = match (refusal_budget_mib, largest.or_else(|| Some(mesh.clone()))) {
        (0, _) | (_, None) => None,
        (mib, Some(m)) => {
            spinner.set_message(format!("compliance engine with a {mib} MiB budget"));
            let budget_bytes = mib.saturating_mul(1 << 20);
            Some(Refusal {
                nodes: m.num_vertices(),
                budget_bytes,
                error: compliance_refusal(&m, budget_bytes)?,
            })
        }
    };
    spinner.finish_and_clear();
    let exponent = (scaling.len() >= 2).then(|| {
        let n: Vec<f64> = scaling.iter().map(|r| r.nodes as f64).collect();
        let t: Vec<f64> = scaling.iter().map(|r| r.total_s).collect();
        fitted_exponent(&n, &t)
    });
    let report = GraspBenchReport {
        nodes: compliance.nodes,
        boundary: compliance.boundary,
        spectral_s: spectral.total_s,
        compliance_s: compliance.total_s,
        ratio: spectral.total_s / compliance.total_s,
        per_test_us: 1e6 * compliance.map_s / compliance.pairs as f64,
        maps_agree: cmap.matrix() == smap.matrix(),
        spectral,
        compliance,
        scaling,
        exponent,
        budget_bytes,
        refusal,
    };
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        outln!(
            "{} vertices, {} boundary: whole map spectral {:.3} s, compliance {:.4} s, ratio {:.0}x, {:.2} µs per placement test; maps agree: {}",
            report.nodes,
            report.boundary,
            report.spectral_s,
            report.compliance_s,
            report.ratio,
            report.per_test_us,
            report.maps_agree
        );
        let mb = |b: Option<usize>| b.map_or(f64::NAN, |b| b as f64 / 1e6);
        for r in &report.scaling {
            outln!(
                "  compliance: {:>7} vertices, {:>5} boundary, {:>8} pairs: preprocess {:.4} s, map {:.4} s, total {:.4} s (best of {}, CPU {:.4} s); factor {:.1} MB, C {:.1} MB, dense work {:.1} MB, peak RSS {:.1} MB; C by {}",
                r.nodes,
                r.boundary,
                r.pairs,
                r.preprocess_s,
                r.map_s,
                r.total_s,
                r.reps,
                r.cpu_s.unwrap_or(f64::NAN),
                mb(r.factor_bytes),
                mb(r.compliance_bytes),
                mb(r.dense_work_bytes),
                mb(r.peak_rss_bytes.map(|b| b as usize)),
                r.method.map_or("-".to_string(), |m| m.to_string())
            );
        }
        if let Some(k) = report.exponent {
            outln!("  whole-map time ∝ n^{k:.2}");
        }
        if let Some(r) = &report.refusal {
            outln!(
                "  {} vertices with a dense budget of {} bytes: {}",
                r.nodes,
                r.budget_bytes,
                r.error.as_deref().unwrap_or("accepted")
            );
        }
    }
    Ok(())
}
