//! `softgrasp bench plan`: the §8.4 RRT over seeds.

use indicatif::ProgressBar;

pub(super) fn plan_bench(seeds: usize, iterations: usize, json: bool) -> anyhow::Result<()> {
    use softgrasp::plan::{ConeRatioDistribution, RingLift, RingLiftParams, Sampling};
    let t0 = std::time::Instant::now();
    let lift = RingLift::section_8_4(120, 0.0, RingLiftParams::default())?;
    let setup_ms = 1e3 * t0.elapsed().as_secs_f64();
    let bar = ProgressBar::new(2 * seeds as u64);
    let biased = Sampling::ConeBiased(ConeRatioDistribution::new([0.0, 0.0], [0.5, 0.5])?);
    let rows = [("uniform", Sampling::Uniform), ("biased (8.43)", biased)]
        .map(|(name, s)| softgrasp::bench::plan_seeds(&lift, s, name, seeds, iterations, || bar.inc(1)));
    bar.finish_and_clear();
    if json {
        outln!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    outln!(
        "§8.4 ellipse, 120 nodes, fingers at the equator, μ = 0.8, κ = 1; set-up (K, K⁺, C, L) {setup_ms:.2} ms; {seeds} seeds each"
    );
    for r in &rows {
        outln!(
            "  {:<14} success {}/{}; time mean {:.2} ms, median {:.2} ms, max {:.2} ms; iterations {:.1}; tree nodes {:.1}; way-points raw {:.2} -> shortened {:.2}",
            r.sampling,
            r.successes,
            r.seeds,
            1e3 * r.mean_s,
            1e3 * r.median_s,
            1e3 * r.max_s,
            r.mean_iterations,
            r.mean_tree_nodes,
            r.mean_raw_points,
            r.mean_short_points
        );
    }
    Ok(())
}
