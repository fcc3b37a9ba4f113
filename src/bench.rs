//! Measured figures for `softgrasp bench …`: the routines time real work on generated meshes
//! and return plain numbers; the CLI prints them. (Benchmarks, not tests: nothing here asserts
//! a time.)

use std::time::Instant;

use faer::Side;
use faer::sparse::linalg::solvers::SymbolicLlt;

use crate::fem::{Material, SolidMaterial, StiffnessAssembler, gravity_loads};
use crate::gravity::{self, Support};
use crate::mesh::{MeshError, MeshOptions, Shape, SolidShape, TetMesh3d, TetMeshError, TriMesh2d};
use crate::solve::{
    ConstrainedPlan, ConstrainedSolver, Ordering, Precision, SolveError, SparsePseudoInverse,
};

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
    /// The precision `softgrasp gravity` factorises this mesh's K in: "double", or "mixed"
    /// for factors of at least [`gravity::MIXED_MIN_FACTOR_NNZ`] entries.
    pub precision: &'static str,
    /// Numeric Cholesky factorization in single precision ([`Precision::Mixed`]).
    pub mixed_numeric_s: f64,
    /// One solve K Δ = G with the single-precision factor, refined in double to
    /// [`crate::solve::MIXED_REL_TOL`].
    pub mixed_solve_s: f64,
    /// Refinement iterations of that solve (conjugate gradients preconditioned by the f32
    /// factor).
    pub mixed_refinement_iterations: usize,
    /// max |Δ_mixed − Δ_double| / max |Δ_double|.
    pub mixed_rel_difference: f64,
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
    let u = u?.displacement;
    let mut mixed =
        ConstrainedPlan::new(k.symbolic(), &dofs, &ordering)?.factor_with(k.clone(), Precision::Mixed)?;
    let (mixed_numeric_s, r) = best_of(reps, || mixed.refactor(k.clone()));
    r?;
    let (mixed_solve_s, v) = best_of(reps, || mixed.solve(&load, &zeros));
    let v = v?.displacement;
    let mut free: Vec<f64> = mixed.free_dofs().iter().map(|&d| load[d]).collect();
    let mixed_refinement_iterations = mixed.solve_free_in_place(
        faer::MatMut::from_column_major_slice_mut(&mut free, mixed.free_dofs().len(), 1),
    )?;
    let scale = u.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let diff = u.iter().zip(&v).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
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
        precision: if solver.factor_nnz() >= gravity::MIXED_MIN_FACTOR_NNZ {
            "mixed"
        } else {
            "double"
        },
        mixed_numeric_s,
        mixed_solve_s,
        mixed_refinement_iterations,
        mixed_rel_difference: if scale > 0.0 { diff / scale } else { diff },
    })
}

/// Peak resident memory of this process so far (`VmHWM` of `/proc/self/status`, bytes);
/// `None` where that file does not exist (not Linux).
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Resets the peak resident memory to the current one (writes `5` to `/proc/self/clear_refs`,
/// Linux ≥ 4.0), so that [`peak_rss_bytes`] measures what follows; `false` where unsupported.
pub fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// CPU time (s) spent so far by the live threads of this process (the sum of the first field
/// of `/proc/self/task/*/schedstat`, in ns); `None` where that does not exist (not Linux).
/// Unlike the wall time it does not grow when other processes compete for the cores.
pub fn process_cpu_s() -> Option<f64> {
    let mut ns: u64 = 0;
    for task in std::fs::read_dir("/proc/self/task").ok()?.flatten() {
        let stat = std::fs::read_to_string(task.path().join("schedstat")).ok()?;
        ns += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(ns as f64 * 1e-9)
}

/// One engine's whole-map timing on one mesh (seconds), with its memory.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MapTiming {
    pub nodes: usize,
    pub boundary: usize,
    /// Unordered placements tested (m(m−1)/2 for the loop).
    pub pairs: usize,
    /// Whole runs (preprocessing and map) made; the times are those of the fastest.
    pub reps: usize,
    /// Engine preprocessing (assembly, decomposition or factorization plus compliance).
    pub preprocess_s: f64,
    /// Testing all placements after preprocessing.
    pub map_s: f64,
    /// Preprocessing plus map.
    pub total_s: f64,
    /// CPU time of all threads during the fastest run ([`process_cpu_s`]; with two threads it
    /// can exceed the wall time).
    pub cpu_s: Option<f64>,
    /// Graspable ordered placements found.
    pub graspable: usize,
    /// `compliance` engine: the sparse Cholesky factor (8 bytes per entry).
    pub factor_bytes: Option<usize>,
    /// `compliance` engine: the boundary compliance C kept for the map ((2m)² doubles).
    pub compliance_bytes: Option<usize>,
    /// `compliance` engine: the dense working memory of computing C, the figure checked
    /// against the budget ([`crate::solve::NodeCompliance::dense_bytes`]).
    pub dense_work_bytes: Option<usize>,
    /// Peak resident memory of the process during these runs (Linux `VmHWM`, reset before
    /// them; it includes the mesh and the process's baseline).
    pub peak_rss_bytes: Option<u64>,
    /// `compliance` engine: how C was computed (`schur`, `substructured` or `solves`).
    pub method: Option<crate::solve::ComplianceMethod>,
}

/// Times the whole grasp map of loop 0 with one engine; returns the timing and the map.
pub fn time_grasp_map(
    mesh: &std::sync::Arc<TriMesh2d>,
    kind: crate::grasp::EngineKind,
    rho: f64,
    mu: f64,
) -> Result<(MapTiming, crate::grasp::GraspMap), crate::grasp::GraspError> {
    time_grasp_map_with(mesh, kind, &crate::grasp::EngineOptions::default(), rho, mu, 1)
}

/// As [`time_grasp_map`] with engine options, `reps` whole runs (each from the assembly of K
/// to the last placement; the fastest is kept) and the peak memory over them.
pub fn time_grasp_map_with(
    mesh: &std::sync::Arc<TriMesh2d>,
    kind: crate::grasp::EngineKind,
    options: &crate::grasp::EngineOptions,
    rho: f64,
    mu: f64,
    reps: usize,
) -> Result<(MapTiming, crate::grasp::GraspMap), crate::grasp::GraspError> {
    let reset = reset_peak_rss();
    let mut best: Option<(f64, f64)> = None;
    let mut cpu_s = None;
    let mut out = None;
    for _ in 0..reps.max(1) {
        let c0 = process_cpu_s();
        let t0 = Instant::now();
        let solver =
            crate::grasp::SqueezeSolver::with_options(mesh.clone(), &Material::foam(), kind, options)?;
        let preprocess_s = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let map = solver.grasp_map(0, rho, mu, None)?;
        let map_s = t1.elapsed().as_secs_f64();
        if best.is_none_or(|(p, m)| preprocess_s + map_s < p + m) {
            best = Some((preprocess_s, map_s));
            cpu_s = c0.zip(process_cpu_s()).map(|(a, b)| b - a);
        }
        let memory = solver.node_compliance().map(|c| {
            let ns = c.matrix().ncols();
            (
                8 * c.factor_nnz(),
                8 * ns * ns,
                crate::solve::NodeCompliance::<2>::dense_bytes(c.method(), ns, 2 * mesh.num_vertices()),
                c.method(),
            )
        });
        out = Some((map, memory));
    }
    let peak_rss_bytes = if reset { peak_rss_bytes() } else { None };
    let ((preprocess_s, map_s), (map, memory)) = (best.unwrap_or_default(), out.expect("one run at least"));
    let m = map.len();
    Ok((
        MapTiming {
            nodes: mesh.num_vertices(),
            boundary: mesh.num_boundary_vertices(),
            pairs: m * (m - 1) / 2,
            reps: reps.max(1),
            preprocess_s,
            map_s,
            total_s: preprocess_s + map_s,
            cpu_s,
            graspable: map.count(),
            factor_bytes: memory.map(|m| m.0),
            compliance_bytes: memory.map(|m| m.1),
            dense_work_bytes: memory.map(|m| m.2),
            peak_rss_bytes,
            method: memory.map(|m| m.3),
        },
        map,
    ))
}

/// The typed refusal of the `compliance` engine on `mesh` with a dense budget of
/// `budget_bytes`: its message, or `None` if the engine accepted the mesh.
pub fn compliance_refusal(
    mesh: &std::sync::Arc<TriMesh2d>,
    budget_bytes: usize,
) -> Result<Option<String>, crate::grasp::GraspError> {
    let options = crate::grasp::EngineOptions {
        compliance: crate::solve::ComplianceOptions {
            budget_bytes,
            ..Default::default()
        },
    };
    match crate::grasp::SqueezeSolver::with_options(
        mesh.clone(),
        &Material::foam(),
        crate::grasp::EngineKind::Compliance,
        &options,
    ) {
        Ok(_) => Ok(None),
        Err(e @ crate::grasp::GraspError::Solve(SolveError::ComplianceTooLarge { .. })) => {
            Ok(Some(e.to_string()))
        }
        Err(e) => Err(e),
    }
}

/// What one workbench frame computes on the CPU when a finger moves (times in µs).
#[derive(Debug, Clone, serde::Serialize)]
pub struct FingerMoveRow {
    pub nodes: usize,
    pub boundary: usize,
    pub engine: crate::grasp::EngineKind,
    /// How whole displacement fields are computed ([`crate::grasp::FieldPath`]).
    pub field_path: String,
    /// Engine preprocessing (s).
    pub setup_s: f64,
    /// Building what whole fields need (the compliance columns), once, before the moves (s).
    pub interior_s: f64,
    /// Finger positions tried (every boundary node of loop 0 but the still finger's).
    pub moves: usize,
    /// State update per move: the squeeze solve and verdict at ρ, the whole field Δ, the
    /// verdict and Δ at the current depth (what the workbench's `recompute_squeeze` does).
    pub solve_mean_us: f64,
    pub solve_median_us: f64,
    pub solve_max_us: f64,
    /// The same plus the rebuilt geometry: drawn points, colours by |δ|, the plate's vertex,
    /// normal, colour and index arrays and the edge lines, by the functions of
    /// [`crate::draw`] the workbench's view calls (without Bevy's mesh wrapper and the GPU
    /// upload).
    pub frame_mean_us: f64,
    pub frame_median_us: f64,
    pub frame_max_us: f64,
    /// The frame budget at 60 Hz.
    pub budget_us: f64,
}

/// Moves the moving finger over every boundary node of loop 0 of `mesh` (the still finger on
/// node 0 of the loop) and times what a workbench frame does on the CPU for each move: the
/// state update (squeeze at ρ, verdict, whole field Δ, state at the drawn depth), then the drawn
/// geometry (displaced points, colours by |δ|, plate and edge arrays). Placements the squeeze
/// refuses (a finger next to the other) are timed as well, as the workbench spends that time too.
/// `depth` is the drawn depth as a fraction of ρ (1: the full squeeze).
pub fn finger_move_bench(
    mesh: std::sync::Arc<TriMesh2d>,
    kind: crate::grasp::EngineKind,
    rho: f64,
    mu: f64,
    depth: f64,
) -> Result<FingerMoveRow, crate::grasp::GraspError> {
    let t0 = Instant::now();
    let solver = crate::grasp::SqueezeSolver::new(mesh.clone(), &Material::foam(), kind)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    solver.prepare_interior();
    let interior_s = t1.elapsed().as_secs_f64();
    let nodes = mesh
        .loops()
        .first()
        .map(|l| l.nodes.clone())
        .ok_or(crate::grasp::GraspError::NoSuchLoop { index: 0, loops: 0 })?;
    let still = nodes[0];
    // The view lists the edges once per mesh.
    let edges = crate::draw::PlateEdges::new(&mesh);
    let (mut solve, mut frame) = (Vec::new(), Vec::new());
    let mut displacement: Vec<f64> = Vec::new();
    for &node in nodes.iter().skip(1) {
        let t0 = Instant::now();
        let state = solver.grasp_test(still, node, rho, mu).map(|t| {
            let full = solver.displacement(&t.squeeze);
            let current = solver.test_squeeze(t.squeeze.scaled(depth), t.half_angle);
            displacement.clear();
            displacement.extend(full.iter().map(|u| u * depth));
            current
        });
        if state.is_err() {
            displacement.clear();
        }
        std::hint::black_box(&state);
        let t1 = Instant::now();
        let pts = if displacement.len() == 2 * mesh.num_vertices() {
            mesh.displaced_vertices(&displacement, 1.0)
        } else {
            mesh.vertices().to_vec()
        };
        let field: Vec<f64> = displacement.chunks(2).map(|c| c[0].hypot(c[1])).collect();
        // What the view builds: colours by |δ| (plain before a state), the plate's arrays and
        // its edge lines.
        let colors: Vec<[f32; 4]> = if field.is_empty() {
            vec![crate::draw::PLAIN; mesh.num_vertices()]
        } else {
            crate::draw::linear_colors(&field).0
        };
        let plate = crate::draw::plate_geometry(&mesh, &pts);
        let plate_colors: Vec<[f32; 4]> = plate.nodes.iter().map(|&i| colors[i]).collect();
        let lines = edges.lines(&pts);
        let plate = (plate, plate_colors);
        std::hint::black_box((plate, lines));
        let t2 = Instant::now();
        solve.push((t1 - t0).as_secs_f64() * 1e6);
        frame.push((t2 - t0).as_secs_f64() * 1e6);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let median = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    Ok(FingerMoveRow {
        nodes: mesh.num_vertices(),
        boundary: mesh.num_boundary_vertices(),
        engine: kind,
        field_path: solver.field_path().to_string(),
        setup_s,
        interior_s,
        moves: solve.len(),
        solve_mean_us: mean(&solve),
        solve_median_us: median(&solve),
        solve_max_us: max(&solve),
        frame_mean_us: mean(&frame),
        frame_median_us: median(&frame),
        frame_max_us: max(&frame),
        budget_us: 1e6 / 60.0,
    })
}

/// The contact candidates of a solid for the pick-up (Ch. 6), by the rule of the pick-up
/// driver: the surface nodes within a tenth of the bounding-box diagonal of
/// two fingertips (the surface nodes nearest the centres of the x-min and x-max sides), and,
/// when `table` is set, every surface node within 5 % of the height above the lowest point.
pub fn contact_candidates(mesh: &TetMesh3d, table: bool) -> Vec<usize> {
    let v = mesh.vertices();
    let surface = mesh.surface_nodes();
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in v {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    let mid = |c: usize| 0.5 * (lo[c] + hi[c]);
    let diag = ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt();
    let tips: Vec<usize> = [lo[0], hi[0]]
        .iter()
        .filter_map(|&x| {
            let target = nalgebra::Point3::new(x, mid(1), mid(2));
            surface
                .iter()
                .copied()
                .min_by(|&a, &b| (v[a] - target).norm().total_cmp(&(v[b] - target).norm()))
        })
        .collect();
    let (reach, band) = (0.1 * diag, lo[2] + 0.05 * (hi[2] - lo[2]));
    surface
        .iter()
        .copied()
        .filter(|&k| (table && v[k].z <= band) || tips.iter().any(|&f| (v[k] - v[f]).norm() <= reach))
        .collect()
}

/// The node-set compliance of one candidate set of a solid (3D, [`crate::solve::NodeCompliance`]).
#[derive(Debug, Clone, serde::Serialize)]
pub struct CandidateComplianceRow {
    /// `fingers` (near the two fingertips) or `fingers+table` (also the table band).
    pub set: String,
    pub vertices: usize,
    pub candidates: usize,
    /// 3 × candidates.
    pub dofs: usize,
    /// Assembly of K, the ordering with the set last, the factorization and C (s); `None`
    /// when refused.
    pub schur_s: Option<f64>,
    /// Entries of the Cholesky factor with the set last.
    pub factor_nnz: Option<usize>,
    /// The dense working memory checked against the budget, and the budget.
    pub dense_work_bytes: usize,
    pub budget_bytes: usize,
    /// C itself (dofs² doubles).
    pub compliance_bytes: usize,
    /// Peak resident memory during the computation (Linux `VmHWM`, reset before it).
    pub peak_rss_bytes: Option<u64>,
    /// The same C by one solve per DOF (the checked fallback), where that is affordable
    /// (DOFs × factor entries ≤ 2·10⁹), and the largest difference relative to max |C|.
    pub solves_s: Option<f64>,
    pub solves_rel_diff: Option<f64>,
    /// The typed error when the budget refused the set.
    pub refused: Option<String>,
}

/// Computes the compliance of the contact candidates of `mesh` ([`contact_candidates`]) by
/// the Schur complement, within `budget_bytes` of dense memory.
pub fn candidate_compliance_bench(
    mesh: &TetMesh3d,
    table: bool,
    budget_bytes: usize,
) -> Result<CandidateComplianceRow, BenchError> {
    use crate::solve::{ComplianceMethod, ComplianceOptions, NodeCompliance};
    let nodes = contact_candidates(mesh, table);
    let dofs = 3 * nodes.len();
    let material = SolidMaterial::foam();
    let options = ComplianceOptions {
        budget_bytes,
        ..Default::default()
    };
    let reset = reset_peak_rss();
    let t = Instant::now();
    let k = StiffnessAssembler::new(mesh)?.assemble(mesh, &material)?;
    let result = NodeCompliance::<3>::new(k.clone(), mesh.vertices(), &nodes, &options);
    let schur_s = t.elapsed().as_secs_f64();
    let peak = if reset { peak_rss_bytes() } else { None };
    let mut row = CandidateComplianceRow {
        set: if table { "fingers+table" } else { "fingers" }.to_string(),
        vertices: mesh.num_vertices(),
        candidates: nodes.len(),
        dofs,
        schur_s: None,
        factor_nnz: None,
        dense_work_bytes: NodeCompliance::<3>::dense_bytes(ComplianceMethod::Schur, dofs, k.nrows()),
        budget_bytes,
        compliance_bytes: 8 * dofs * dofs,
        peak_rss_bytes: peak,
        solves_s: None,
        solves_rel_diff: None,
        refused: None,
    };
    let block = match result {
        Ok(b) => b,
        Err(e @ SolveError::ComplianceTooLarge { .. }) => {
            row.refused = Some(e.to_string());
            return Ok(row);
        }
        Err(e) => return Err(e.into()),
    };
    row.schur_s = Some(schur_s);
    row.factor_nnz = Some(block.factor_nnz());
    if (dofs as f64) * (block.factor_nnz() as f64) <= 2e9 {
        let t = Instant::now();
        let solves = NodeCompliance::<3>::new(
            k,
            mesh.vertices(),
            &nodes,
            &ComplianceOptions {
                method: ComplianceMethod::Solves,
                columns_budget_bytes: 0,
                ..options
            },
        )?;
        row.solves_s = Some(t.elapsed().as_secs_f64());
        let (a, b) = (block.matrix(), solves.matrix());
        let (mut diff, mut top) = (0.0f64, 0.0f64);
        for j in 0..dofs {
            for i in 0..dofs {
                diff = diff.max((a[(i, j)] - b[(i, j)]).abs());
                top = top.max(b[(i, j)].abs());
            }
        }
        row.solves_rel_diff = Some(diff / top.max(f64::MIN_POSITIVE));
    }
    Ok(row)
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
    /// (whole − set-up) / iterations: assembly, the solve of β (by conjugate gradients with
    /// the factor held, or a numeric refactorization when K moved too far) and the (7.6)
    /// diagnostic per iteration.
    pub per_iteration_s: f64,
    /// Numeric factorizations in the whole run (the set-up's included).
    pub factorizations: usize,
    /// Solves by conjugate gradients with an older factor, and their iterations.
    pub nearby_solves: usize,
    pub krylov_iterations: usize,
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
        factorizations: res.solves.factorizations,
        nearby_solves: res.solves.nearby_solves,
        krylov_iterations: res.solves.krylov_iterations,
    })
}
