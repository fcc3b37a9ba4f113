//! Measured figures for `softgrasp bench …`: the routines time real work on generated meshes
//! and return plain numbers; the CLI prints them. (Benchmarks, not tests: nothing here asserts
//! a time.)

use std::time::Instant;

use faer::Side;
use faer::sparse::linalg::solvers::SymbolicLlt;

use crate::fem::{Material, SolidMaterial, StiffnessAssembler, gravity_loads};
use crate::gravity::{self, Support};
use crate::mesh::{MeshError, MeshOptions, Shape, SolidShape, TetMesh3d, TetMeshError, TriMesh2d};
use crate::solve::{ConstrainedSolver, Ordering, SolveError, SparsePseudoInverse};

/// Errors of a benchmark run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Fem(#[from] crate::fem::FemError),
    #[error(transparent)]
    Solve(#[from] SolveError),
    #[error(transparent)]
    TetMesh(#[from] TetMeshError),
    #[error(transparent)]
    Gravity(#[from] gravity::GravityError),
    #[error(transparent)]
    Restore(#[from] crate::restore::RestoreError),
}

/// A unit square meshed to about `target` vertices (the element size is calibrated once).
pub fn square_with_vertices(target: usize) -> Result<TriMesh2d, MeshError> {
    let shape = Shape::Rectangle {
        width: 1.0,
        height: 1.0,
    };
    // About 1.15 / h² vertices for an equilateral-ish mesh of a unit square.
    let mut h = (1.15 / target as f64).sqrt();
    let mut mesh = shape.mesh(&MeshOptions::with_size(h))?;
    for _ in 0..2 {
        let ratio = mesh.num_vertices() as f64 / target as f64;
        if (ratio - 1.0).abs() < 0.1 {
            break;
        }
        h *= ratio.sqrt();
        mesh = shape.mesh(&MeshOptions::with_size(h))?;
    }
    Ok(mesh)
}

/// One row of the FEM scaling benchmark (times in seconds).
#[derive(Debug, Clone, serde::Serialize)]
pub struct FemBenchRow {
    pub vertices: usize,
    pub triangles: usize,
    pub dofs: usize,
    pub nnz: usize,
    /// Building the sparsity pattern and scatter map (once per mesh).
    pub pattern_s: f64,
    /// Computing and scattering element matrices (per material).
    pub assembly_s: f64,
    /// Symbolic Cholesky analysis of the pinned K (once per mesh).
    pub symbolic_s: f64,
    /// Numeric Cholesky factorization (per material).
    pub numeric_s: f64,
    /// One application of K⁺ to a self-equilibrated load.
    pub solve_s: f64,
}

/// Least-squares slope of log(y) against log(x): the growth exponent of y(x) ∝ x^k.
pub fn fitted_exponent(x: &[f64], y: &[f64]) -> f64 {
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.max(1e-12).ln()).collect();
    let n = lx.len() as f64;
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

fn best_of<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(r);
    }
    (best, out.expect("at least one repetition"))
}

/// Times pattern set-up, assembly, symbolic and numeric factorization and one K⁺ solve on
/// `mesh` (best of `reps` for the cheap steps).
pub fn fem_bench_mesh(mesh: &TriMesh2d, reps: usize) -> Result<FemBenchRow, BenchError> {
    let material = Material::foam();
    let (pattern_s, asm) = best_of(reps, || StiffnessAssembler::new(mesh));
    let asm = asm?;
    let (assembly_s, k) = best_of(reps, || asm.assemble(mesh, &material));
    let k = k?;
    // Symbolic analysis alone, on the same pinned pattern the solver uses.
    let pins = crate::solve::rigid_pins(mesh.vertices());
    let solver = crate::solve::ConstrainedSolver::new(k.clone(), &pins)?;
    let (symbolic_s, _s) = best_of(reps, || {
        SymbolicLlt::try_new(solver.reduced_pattern(), Side::Lower)
    });
    let mut pinv = SparsePseudoInverse::new(k.clone(), mesh.vertices())?;
    let (numeric_s, r) = best_of(reps, || pinv.refactor(k.clone()));
    r?;
    // A self-equilibrated load: a pair of equal and opposite forces on two boundary nodes.
    let l = &mesh.loops()[0];
    let (a, b) = (l.nodes[0], l.nodes[l.len() / 2]);
    let dir = (mesh.vertices()[b] - mesh.vertices()[a]).normalize();
    let mut f = vec![0.0; k.nrows()];
    f[2 * a] = -dir.x;
    f[2 * a + 1] = -dir.y;
    f[2 * b] = dir.x;
    f[2 * b + 1] = dir.y;
    let (solve_s, u) = best_of(reps, || pinv.apply(&f));
    u?;
    Ok(FemBenchRow {
        vertices: mesh.num_vertices(),
        triangles: mesh.num_triangles(),
        dofs: k.nrows(),
        nnz: asm.nnz(),
        pattern_s,
        assembly_s,
        symbolic_s,
        numeric_s,
        solve_s,
    })
}

/// A cube of edge 0.1 m (a Kuhn box: six tetrahedra per cell) with about `target` vertices.
pub fn cube_with_vertices(target: usize) -> Result<TetMesh3d, TetMeshError> {
    let cells = ((target as f64).cbrt() - 1.0).round().max(1.0);
    SolidShape::Box { extent: [0.1; 3] }.mesh(0.1 / cells)
}

/// One row of the 3D FEM benchmark: a solid on its base under its weight (times in seconds).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Fem3dBenchRow {
    pub vertices: usize,
    pub tetrahedra: usize,
    pub dofs: usize,
    /// Stored entries of K (both triangles).
    pub nnz: usize,
    /// Stored entries of the Cholesky factor L of K restricted to the free DOFs (METIS nested
    /// dissection, the ordering softgrasp uses in 3D).
    pub factor_nnz: usize,
    /// The same with faer's minimum-degree ordering (symbolic analysis only).
    pub amd_factor_nnz: usize,
    /// The same with nested dissection by coordinate bisection (symbolic analysis only).
    pub geometric_factor_nnz: usize,
    /// Building the sparsity pattern and scatter map (once per mesh).
    pub pattern_s: f64,
    /// Computing and scattering element matrices (per material or shape).
    pub assembly_s: f64,
    /// Symbolic analysis: the nested-dissection ordering and faer's symbolic Cholesky
    /// (elimination tree, column counts, supernodes).
    pub symbolic_s: f64,
    /// Numeric Cholesky factorization.
    pub numeric_s: f64,
    /// One solve K Δ = G (gravity, base fixed).
    pub solve_s: f64,
}

/// Times pattern, assembly, symbolic and numeric factorization and one gravity solve of
/// `mesh` with its base plane fixed (best of `reps` for each step).
pub fn fem3d_bench_mesh(mesh: &TetMesh3d, reps: usize) -> Result<Fem3dBenchRow, BenchError> {
    let material = SolidMaterial::foam();
    let (pattern_s, asm) = best_of(reps, || StiffnessAssembler::new(mesh));
    let asm = asm?;
    let (assembly_s, k) = best_of(reps, || asm.assemble(mesh, &material));
    let k = k?;
    let fixed = Support::BasePlane.nodes(mesh.vertices())?;
    let dofs: Vec<usize> = fixed
        .iter()
        .flat_map(|&v| [3 * v, 3 * v + 1, 3 * v + 2])
        .collect();
    // The minimum-degree ordering's fill, for comparison (symbolic analysis only).
    let amd_factor_nnz = ConstrainedSolver::symbolic_factor_nnz(&k, &dofs, &Ordering::Amd)?;
    let geometric = crate::solve::nested_dissection(
        mesh.vertices(),
        &crate::solve::node_adjacency(asm.pattern().as_ref(), 3),
        &[],
    );
    let geometric_factor_nnz = ConstrainedSolver::symbolic_factor_nnz(
        &k,
        &dofs,
        &Ordering::Custom(crate::solve::node_order_to_dofs(&geometric, 3)),
    )?;
    let (ordering_s, ordering) = best_of(reps, || {
        Ordering::for_mesh(mesh.vertices(), asm.pattern().as_ref())
    });
    let (analysis_s, nnz) = best_of(reps, || {
        ConstrainedSolver::symbolic_factor_nnz(&k, &dofs, &ordering)
    });
    nnz?;
    let symbolic_s = ordering_s + analysis_s;
    let mut solver = ConstrainedSolver::with_ordering(k.clone(), &dofs, &ordering)?;
    let (numeric_s, r) = best_of(reps, || solver.refactor(k.clone()));
    r?;
    let load = gravity_loads(mesh, &material, gravity::down::<3>())?;
    let zeros = vec![0.0; dofs.len()];
    let (solve_s, u) = best_of(reps, || solver.solve(&load, &zeros));
    u?;
    Ok(Fem3dBenchRow {
        vertices: mesh.num_vertices(),
        tetrahedra: mesh.num_tets(),
        dofs: k.nrows(),
        nnz: asm.nnz(),
        factor_nnz: solver.factor_nnz(),
        amd_factor_nnz,
        geometric_factor_nnz,
        pattern_s,
        assembly_s,
        symbolic_s,
        numeric_s,
        solve_s,
    })
}

/// One engine's whole-map timing on one mesh (seconds).
#[derive(Debug, Clone, serde::Serialize)]
pub struct MapTiming {
    pub nodes: usize,
    pub boundary: usize,
    /// Unordered placements tested (m(m−1)/2 for the loop).
    pub pairs: usize,
    /// Engine preprocessing (assembly, decomposition or factorization plus compliance).
    pub preprocess_s: f64,
    /// Testing all placements after preprocessing.
    pub map_s: f64,
    /// Preprocessing plus map.
    pub total_s: f64,
    /// Graspable ordered placements found.
    pub graspable: usize,
}

/// Times the whole grasp map of loop 0 with one engine; returns the timing and the map.
pub fn time_grasp_map(
    mesh: &std::sync::Arc<TriMesh2d>,
    kind: crate::grasp::EngineKind,
    rho: f64,
    mu: f64,
) -> Result<(MapTiming, crate::grasp::GraspMap), crate::grasp::GraspError> {
    let t0 = Instant::now();
    let solver = crate::grasp::SqueezeSolver::new(mesh.clone(), &Material::foam(), kind)?;
    let preprocess_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let map = solver.grasp_map(0, rho, mu, None)?;
    let map_s = t1.elapsed().as_secs_f64();
    let m = map.len();
    Ok((
        MapTiming {
            nodes: mesh.num_vertices(),
            boundary: mesh.num_boundary_vertices(),
            pairs: m * (m - 1) / 2,
            preprocess_s,
            map_s,
            total_s: preprocess_s + map_s,
            graspable: map.count(),
        },
        map,
    ))
}

/// Planning statistics over many seeds (one sampling mode).
#[derive(Debug, Clone, serde::Serialize)]
pub struct PlanBenchRow {
    pub sampling: String,
    pub seeds: usize,
    pub successes: usize,
    /// Seconds per plan (goal, RRT, shortcut; no dense samples): mean, median, max.
    pub mean_s: f64,
    pub median_s: f64,
    pub max_s: f64,
    pub mean_iterations: f64,
    pub mean_raw_points: f64,
    pub mean_short_points: f64,
    pub mean_tree_nodes: f64,
}

/// Plans the lift of `lift` for `seeds` seeds with `sampling` and collects the statistics.
pub fn plan_seeds(
    lift: &crate::plan::RingLift,
    sampling: crate::plan::Sampling,
    name: &str,
    seeds: usize,
    max_iterations: usize,
    mut tick: impl FnMut(),
) -> PlanBenchRow {
    use crate::plan::{RingPlanOptions, RrtParams, plan_ring};
    let mut times = Vec::new();
    let (mut its, mut raw, mut short, mut nodes, mut ok) = (0.0, 0.0, 0.0, 0.0, 0usize);
    for seed in 0..seeds as u64 {
        let options = RingPlanOptions {
            rrt: RrtParams {
                seed,
                max_iterations,
                ..RrtParams::default()
            },
            sampling,
            samples: 0,
            ..RingPlanOptions::default()
        };
        let t = Instant::now();
        let r = plan_ring(lift, &options, &crate::task::Progress::new(), &mut |_, _| {});
        times.push(t.elapsed().as_secs_f64());
        if let Ok(p) = r {
            ok += 1;
            its += p.iterations as f64;
            raw += p.raw_path.len() as f64;
            short += p.path.len() as f64;
            nodes += (p.trees[0].len() + p.trees[1].len()) as f64;
        }
        tick();
    }
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let k = ok.max(1) as f64;
    PlanBenchRow {
        sampling: name.to_string(),
        seeds,
        successes: ok,
        mean_s: times.iter().sum::<f64>() / seeds.max(1) as f64,
        median_s: sorted.get(seeds / 2).copied().unwrap_or(0.0),
        max_s: sorted.last().copied().unwrap_or(0.0),
        mean_iterations: its / k,
        mean_raw_points: raw / k,
        mean_short_points: short / k,
        mean_tree_nodes: nodes / k,
    }
}

/// One restoration timing (seconds).
#[derive(Debug, Clone, serde::Serialize)]
pub struct RestoreBenchRow {
    pub vertices: usize,
    pub tetrahedra: usize,
    /// Iterations run (to convergence, or the limit given).
    pub iterations: usize,
    pub converged: bool,
    /// The whole restoration: set-up (pattern, ordering, symbolic analysis) and iterations.
    pub whole_s: f64,
    /// The set-up alone.
    pub setup_s: f64,
    /// (whole − set-up) / iterations: assembly, numeric factorization, solve and the (7.6)
    /// diagnostic per iteration.
    pub per_iteration_s: f64,
}

/// Times the restoration of `mesh` (base plane fixed) with `options`.
pub fn restore_bench_mesh(
    mesh: &TetMesh3d,
    material: &SolidMaterial,
    options: &crate::restore::RestoreOptions,
) -> Result<RestoreBenchRow, BenchError> {
    let fixed = Support::BasePlane.nodes(mesh.vertices())?;
    let t = Instant::now();
    let map = crate::restore::GravityMap::new(mesh, material, &fixed)?;
    let setup_s = t.elapsed().as_secs_f64();
    drop(map);
    let t = Instant::now();
    let res = crate::restore::restore(mesh, material, &fixed, options, None)?;
    let whole_s = t.elapsed().as_secs_f64();
    Ok(RestoreBenchRow {
        vertices: mesh.num_vertices(),
        tetrahedra: mesh.num_tets(),
        iterations: res.iterations,
        converged: res.converged,
        whole_s,
        setup_s,
        per_iteration_s: (whole_s - setup_s).max(0.0) / res.iterations.max(1) as f64,
    })
}
