//! `softgrasp bench fem`: the 2D FEM pipeline's times and growth.

use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use softgrasp::bench::{FemBenchRow, fem_bench_mesh, fitted_exponent, square_with_vertices};

#[derive(Debug, Serialize)]
struct FemBenchReport {
    rows: Vec<FemBenchRow>,
    /// Fitted growth exponents t ∝ n^k over the rows.
    exponents: Exponents,
}

/// Fitted growth exponents t ∝ n^k of the FEM pipeline's phases (shared with `bench fem3d`).
#[derive(Debug, Serialize)]
pub(super) struct Exponents {
    pub(super) assembly: f64,
    pub(super) symbolic: f64,
    pub(super) numeric: f64,
    pub(super) solve: f64,
}

/// The 2D FEM pipeline (assembly, symbolic and numeric factorization, solve) on squares of
/// about `sizes` vertices, with fitted growth exponents.
pub(super) fn fem2d_bench(sizes: &[usize], reps: usize, json: bool) -> anyhow::Result<()> {
    if sizes.len() < 2 || sizes.iter().any(|&s| s < 10) {
        anyhow::bail!("give at least two sizes of at least 10 vertices");
    }
    let bar = ProgressBar::new(sizes.len() as u64);
    bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} meshes {msg}")?);
    let mut rows = Vec::new();
    for &s in sizes {
        bar.set_message(format!("~{s} vertices"));
        let mesh = square_with_vertices(s)?;
        rows.push(fem_bench_mesh(&mesh, reps)?);
        bar.inc(1);
    }
    bar.finish_and_clear();
    let n: Vec<f64> = rows.iter().map(|r| r.vertices as f64).collect();
    let fit = |f: fn(&FemBenchRow) -> f64| fitted_exponent(&n, &rows.iter().map(f).collect::<Vec<_>>());
    let exponents = Exponents {
        assembly: fit(|r| r.assembly_s),
        symbolic: fit(|r| r.symbolic_s),
        numeric: fit(|r| r.numeric_s),
        solve: fit(|r| r.solve_s),
    };
    let report = FemBenchReport { rows, exponents };
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        outln!(
            "{:>9} {:>9} {:>11} {:>11} {:>11} {:>11} {:>11}",
            "vertices",
            "dofs",
            "pattern_s",
            "assembly_s",
            "symbolic_s",
            "numeric_s",
            "solve_s"
        );
        for r in &report.rows {
            outln!(
                "{:>9} {:>9} {:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e}",
                r.vertices,
                r.dofs,
                r.pattern_s,
                r.assembly_s,
                r.symbolic_s,
                r.numeric_s,
                r.solve_s
            );
        }
        let e = &report.exponents;
        outln!(
            "growth exponents (t ∝ n^k): assembly {:.2}, symbolic {:.2}, numeric {:.2}, solve {:.2}",
            e.assembly,
            e.symbolic,
            e.numeric,
            e.solve
        );
    }
    Ok(())
}
