//! `softgrasp bench fem3d`: the 3D FEM pipeline.

use super::fem2d::Exponents;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use softgrasp::bench::{
    CandidateComplianceRow, Fem3dBenchRow, candidate_compliance_bench, cube_with_vertices, fem3d_bench_mesh,
    fitted_exponent,
};

#[derive(Debug, Serialize)]
struct Fem3dBenchReport {
    rows: Vec<Fem3dBenchRow>,
    /// Fitted growth exponents t ∝ n^k over the rows (absent for a single mesh).
    exponents: Option<Exponents>,
    /// The compliance of each mesh's contact candidates (near the fingertips; also the table
    /// band) from one factorization with the set ordered last.
    compliance: Vec<CandidateComplianceRow>,
}

pub(super) fn fem3d_bench(
    sizes: &[usize],
    mesh: Option<&std::path::Path>,
    reps: usize,
    json: bool,
) -> anyhow::Result<()> {
    if sizes.is_empty() || sizes.iter().any(|&s| s < 8) {
        anyhow::bail!("give sizes of at least 8 vertices");
    }
    let given = mesh.map(|p| softgrasp::io::load_tet_mesh(p, None)).transpose()?;
    let meshes: Vec<usize> = if given.is_some() { vec![0] } else { sizes.to_vec() };
    let bar = ProgressBar::new(meshes.len() as u64);
    bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} meshes {msg}")?);
    let mut rows = Vec::new();
    let mut compliance = Vec::new();
    let budget_bytes = softgrasp::solve::DEFAULT_COMPLIANCE_BUDGET;
    for &target in &meshes {
        let m = match &given {
            Some(m) => m.clone(),
            None => cube_with_vertices(target)?,
        };
        bar.set_message(format!("{} vertices", m.num_vertices()));
        rows.push(fem3d_bench_mesh(&m, reps)?);
        for table in [false, true] {
            compliance.push(candidate_compliance_bench(&m, table, budget_bytes)?);
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let exponents = (rows.len() >= 2).then(|| {
        let n: Vec<f64> = rows.iter().map(|r| r.vertices as f64).collect();
        let fit = |f: fn(&Fem3dBenchRow) -> f64| fitted_exponent(&n, &rows.iter().map(f).collect::<Vec<_>>());
        Exponents {
            assembly: fit(|r| r.assembly_s),
            symbolic: fit(|r| r.symbolic_s),
            numeric: fit(|r| r.numeric_s),
            solve: fit(|r| r.solve_s),
        }
    });
    let report = Fem3dBenchReport {
        rows,
        exponents,
        compliance,
    };
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    outln!(
        "{:>9} {:>9} {:>9} {:>11} {:>11} {:>10} {:>11} {:>11} {:>11} {:>11} {:>11} {:>11} {:>6} {:>8}",
        "vertices",
        "tets",
        "dofs",
        "L nnz",
        "L nnz amd",
        "pattern_s",
        "assembly_s",
        "symbolic_s",
        "numeric_s",
        "solve_s",
        "f32 num_s",
        "f32 solve_s",
        "refine",
        "gravity"
    );
    for r in &report.rows {
        outln!(
            "{:>9} {:>9} {:>9} {:>11} {:>11} {:>10.3e} {:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e} {:>6} {:>8}",
            r.vertices,
            r.tetrahedra,
            r.dofs,
            r.factor_nnz,
            r.amd_factor_nnz,
            r.pattern_s,
            r.assembly_s,
            r.symbolic_s,
            r.numeric_s,
            r.solve_s,
            r.mixed_numeric_s,
            r.mixed_solve_s,
            r.mixed_refinement_iterations,
            r.precision
        );
    }
    if let Some(e) = &report.exponents {
        outln!(
            "growth exponents (t ∝ n^k): assembly {:.2}, symbolic {:.2}, numeric {:.2}, solve {:.2}",
            e.assembly,
            e.symbolic,
            e.numeric,
            e.solve
        );
    }
    outln!("compliance of the contact candidates (one factorization, the set ordered last):");
    for c in &report.compliance {
        match (&c.refused, c.schur_s) {
            (Some(e), _) => outln!(
                "  {:>9} vertices, {:<13} {:>5} nodes ({} DOFs): refused: {e}",
                c.vertices,
                c.set,
                c.candidates,
                c.dofs
            ),
            (None, Some(t)) => outln!(
                "  {:>9} vertices, {:<13} {:>5} nodes ({} DOFs): {:.3} s (assembly, ordering, factor {} entries, C {:.1} MB); peak RSS {:.0} MB{}",
                c.vertices,
                c.set,
                c.candidates,
                c.dofs,
                t,
                c.factor_nnz.unwrap_or(0),
                c.compliance_bytes as f64 / 1e6,
                c.peak_rss_bytes.map_or(f64::NAN, |b| b as f64 / 1e6),
                match (c.solves_s, c.solves_rel_diff) {
                    (Some(s), Some(d)) =>
                        format!("; one solve per DOF {s:.3} s, max difference {d:.1e} of max |C|"),
                    _ => String::new(),
                }
            ),
            (None, None) => {}
        }
    }
    Ok(())
}
