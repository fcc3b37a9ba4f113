//! `softgrasp bench bem`: the boundary-element engine against the FEM one.

use indicatif::ProgressBar;
use serde::Serialize;
use softgrasp::bench::{MapTiming, time_grasp_map};
use softgrasp::grasp::EngineKind;

#[derive(Debug, Serialize)]
struct BemBenchRow {
    bem: MapTiming,
    compliance: MapTiming,
    /// Compliance total over BEM total (> 1: BEM is faster).
    speedup: f64,
    /// Placements where the verdicts differ.
    verdicts_differ: usize,
}

pub(super) fn bem_bench(sizes: &[usize], json: bool) -> anyhow::Result<()> {
    let bar = ProgressBar::new(sizes.len() as u64);
    let mut rows = Vec::new();
    for &n in sizes {
        bar.set_message(format!("~{n} vertices"));
        let mesh = std::sync::Arc::new(if n == 3_111 {
            softgrasp::mesh::reference::lobed_solid()
        } else {
            softgrasp::mesh::reference::lobed_solid_with_vertices(n)
        });
        let (bem, bmap) = time_grasp_map(&mesh, EngineKind::Bem, 0.1, 0.5)?;
        let (compliance, cmap) = time_grasp_map(&mesh, EngineKind::Compliance, 0.1, 0.5)?;
        let (bm, cm) = (bmap.matrix(), cmap.matrix());
        let differ = bm
            .iter()
            .flatten()
            .zip(cm.iter().flatten())
            .filter(|(a, b)| a != b)
            .count();
        rows.push(BemBenchRow {
            speedup: compliance.total_s / bem.total_s,
            bem,
            compliance,
            verdicts_differ: differ,
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    if json {
        outln!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    outln!("whole graspable map of the lobed solid (ρ = 0.1, μ = 0.5): BEM vs FEM compliance engine");
    for r in &rows {
        outln!(
            "  {:>7} vertices, {:>4} boundary: BEM {:.3} s (preprocess {:.3} s) | compliance {:.3} s (preprocess {:.3} s) | compliance/BEM {:.2}x | verdicts differ at {} of {} ordered placements",
            r.bem.nodes,
            r.bem.boundary,
            r.bem.total_s,
            r.bem.preprocess_s,
            r.compliance.total_s,
            r.compliance.preprocess_s,
            r.speedup,
            r.verdicts_differ,
            2 * r.bem.pairs
        );
    }
    Ok(())
}
