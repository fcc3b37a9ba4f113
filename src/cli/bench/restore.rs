//! `softgrasp bench restore`: restoring the gravity-free shape.

use indicatif::ProgressBar;
use serde::Serialize;
use softgrasp::bench::{Fem3dBenchRow, fem3d_bench_mesh};

#[derive(Debug, Serialize)]
struct SphereRun {
    label: String,
    iterations: usize,
    converged: bool,
    diverged: bool,
    reason: String,
    seconds: f64,
}

#[derive(Debug, Serialize)]
struct RestoreBenchReport {
    /// The Chapter 7 jelly (frustum, ~1,100 vertices, r = 1).
    jelly: softgrasp::bench::RestoreBenchRow,
    /// The thesis's sphere on its lowest facet: r = 1, r = 0.5 and Anderson (m = 5, r = 1).
    sphere: Vec<SphereRun>,
    /// A frustum of about `large` vertices: two iterations.
    large: Option<softgrasp::bench::RestoreBenchRow>,
    /// One `bench fem3d` row on the same large mesh (pattern, assembly, analysis, factor, solve).
    large_fem3d: Option<Fem3dBenchRow>,
    /// per_iteration_s / (the fem3d row's whole solve from scratch).
    iteration_over_solve: Option<f64>,
}

pub(super) fn restore_bench(large: usize, plot: Option<&std::path::Path>, json: bool) -> anyhow::Result<()> {
    use softgrasp::fem::SolidMaterial;
    use softgrasp::mesh::SolidShape;
    use softgrasp::restore::{RestoreOptions, restore};
    let frustum = |size: f64| {
        SolidShape::Frustum {
            bottom_radius: 0.031,
            top_radius: 0.025,
            height: 0.031,
        }
        .mesh(size)
    };
    let spinner = ProgressBar::new_spinner();
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    spinner.set_message("jelly");
    let jelly = softgrasp::bench::restore_bench_mesh(
        &frustum(0.0055)?,
        &SolidMaterial::jelly(),
        &RestoreOptions::default(),
    )?;
    spinner.set_message("sphere");
    let sphere = SolidShape::Sphere { radius: 0.05 }.mesh(0.0165)?;
    let facet = sphere.surface_triangles()[sphere.lowest_surface_triangle()].to_vec();
    let mut runs = Vec::new();
    let mut curves = Vec::new();
    for (label, r, anderson) in [
        ("r = 1", 1.0, None),
        ("r = 0.5", 0.5, None),
        ("Anderson m = 5, r = 1", 1.0, Some(5)),
    ] {
        let options = RestoreOptions {
            r,
            anderson,
            ..Default::default()
        };
        let t = std::time::Instant::now();
        let res = restore(&sphere, &SolidMaterial::sphere(), &facet, &options, None)?;
        runs.push(SphereRun {
            label: label.into(),
            iterations: res.iterations,
            converged: res.converged,
            diverged: res.diverged(),
            reason: res.reason(),
            seconds: t.elapsed().as_secs_f64(),
        });
        curves.push((label, res.update_norms, res.jacobian_ratios));
    }
    if let Some(p) = plot {
        let series: Vec<softgrasp::report::ConvergenceRun<'_>> = curves
            .iter()
            .map(|(l, u, j)| softgrasp::report::ConvergenceRun {
                label: l,
                update_norms: u,
                jacobian_ratios: j,
            })
            .collect();
        softgrasp::report::restore_convergence_png(&series, 1e-6, p)?;
    }
    let (mut large_row, mut large_fem3d, mut ratio) = (None, None, None);
    if large > 0 {
        spinner.set_message(format!("frustum of ~{large} vertices"));
        // Vertex count grows as size⁻³: 1,085 vertices at 5.5 mm.
        let size = 0.0055 * (1085.0 / large as f64).cbrt();
        let mesh = frustum(size)?;
        let options = RestoreOptions {
            max_iter: 2,
            ..Default::default()
        };
        let row = softgrasp::bench::restore_bench_mesh(&mesh, &SolidMaterial::jelly(), &options)?;
        let fem = fem3d_bench_mesh(&mesh, 1)?;
        let from_scratch = fem.pattern_s + fem.assembly_s + fem.symbolic_s + fem.numeric_s + fem.solve_s;
        ratio = Some(row.per_iteration_s / from_scratch);
        large_row = Some(row);
        large_fem3d = Some(fem);
    }
    spinner.finish_and_clear();
    let report = RestoreBenchReport {
        jelly,
        sphere: runs,
        large: large_row,
        large_fem3d,
        iteration_over_solve: ratio,
    };
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let j = &report.jelly;
    outln!(
        "jelly ({} vertices): {} iterations, {:.3} s whole ({:.3} s set-up, {:.4} s per iteration; {} factorizations, {} solves by conjugate gradients with {} iterations)",
        j.vertices,
        j.iterations,
        j.whole_s,
        j.setup_s,
        j.per_iteration_s,
        j.factorizations,
        j.nearby_solves,
        j.krylov_iterations
    );
    for s in &report.sphere {
        outln!(
            "sphere, {}: {} iterations, {} ({:.3} s){}",
            s.label,
            s.iterations,
            if s.converged { "converged" } else { "not converged" },
            s.seconds,
            if s.reason.is_empty() {
                String::new()
            } else {
                format!(": {}", s.reason)
            }
        );
    }
    if let (Some(l), Some(f), Some(r)) = (&report.large, &report.large_fem3d, report.iteration_over_solve) {
        outln!(
            "frustum ({} vertices): {:.3} s per iteration vs {:.3} s for one bench fem3d solve from scratch (ratio {:.2})",
            l.vertices,
            l.per_iteration_s,
            f.pattern_s + f.assembly_s + f.symbolic_s + f.numeric_s + f.solve_s,
            r
        );
    }
    Ok(())
}
