//! The compliance of a node set from one factorization ([`NodeCompliance`], the Schur
//! complement in the trailing block of L): against the previous path of one solve per DOF in
//! 2D (boundary compliance, maps, forces, fields, to 1e-10), against the dense K⁺ of the
//! spectral decomposition in 3D (a contact-candidate set of a tet mesh), and its refusals.

mod common;

use std::sync::Arc;

use common::*;
use faer::MatRef;
use nalgebra::Vector2;
use softgrasp::fem::{Material, SolidMaterial, assemble_stiffness};
use softgrasp::grasp::{EngineKind, EngineOptions, FieldPath, SqueezeSolver};
use softgrasp::mesh::{SolidShape, TetMesh3d, TriMesh2d};
use softgrasp::solve::{
    ComplianceMethod, ComplianceOptions, NodeCompliance, SolveError, SpectralDecomposition, compliance_block,
    rigid_pins,
};

fn options(method: ComplianceMethod) -> ComplianceOptions {
    ComplianceOptions {
        method,
        ..ComplianceOptions::default()
    }
}

/// max |a − b| / max |b| over two matrices of the same shape.
fn rel_diff(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
    let (mut d, mut m) = (0.0f64, 0.0f64);
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            d = d.max((a[(i, j)] - b[(i, j)]).abs());
            m = m.max(b[(i, j)].abs());
        }
    }
    assert!(m > 0.0, "reference is zero");
    d / m
}

fn boundary_nodes(mesh: &TriMesh2d) -> Vec<usize> {
    mesh.loops()
        .iter()
        .flat_map(|l| l.nodes.iter().copied())
        .collect()
}

fn engine(mesh: &Arc<TriMesh2d>, method: ComplianceMethod, columns_budget: usize) -> SqueezeSolver {
    let options = EngineOptions {
        compliance: ComplianceOptions {
            method,
            columns_budget_bytes: columns_budget,
            ..ComplianceOptions::default()
        },
    };
    SqueezeSolver::with_options(mesh.clone(), &Material::foam(), EngineKind::Compliance, &options).unwrap()
}

#[test]
fn boundary_compliance_equals_the_solves_path() {
    let mut meshes = small_meshes();
    meshes.push(("lobed 3111", softgrasp::mesh::reference::lobed_solid()));
    for (name, mesh) in meshes {
        let k = assemble_stiffness(&mesh, &Material::foam()).unwrap();
        let nodes = boundary_nodes(&mesh);
        // The rigid pins lie on the boundary: the pinned DOFs are part of the block.
        let pins = rigid_pins(mesh.vertices());
        assert!(pins.iter().all(|&d| nodes.contains(&(d / 2))), "{name}");
        let schur = NodeCompliance::new(
            k.clone(),
            mesh.vertices(),
            &nodes,
            &options(ComplianceMethod::Schur),
        )
        .unwrap();
        let solves =
            NodeCompliance::new(k, mesh.vertices(), &nodes, &options(ComplianceMethod::Solves)).unwrap();
        assert_eq!(schur.method(), ComplianceMethod::Schur);
        let e = rel_diff(schur.matrix(), solves.matrix());
        assert!(e < 1e-10, "{name}: C differs by {e:e}");
        let e = rel_diff(schur.columns().unwrap(), solves.columns().unwrap());
        assert!(e < 1e-10, "{name}: columns differ by {e:e}");
        // The set rows of the columns are C itself.
        let cols = schur.columns().unwrap();
        for (i, &v) in nodes.iter().enumerate().step_by(7) {
            for j in (0..2 * nodes.len()).step_by(5) {
                let (a, b) = (cols[(2 * v + 1, j)], schur.matrix()[(2 * i + 1, j)]);
                assert!((a - b).abs() <= 1e-10 * b.abs().max(1e-12), "{name}");
            }
        }
    }
}

#[test]
fn interior_node_sets_work_too() {
    let mesh = softgrasp::mesh::reference::lobed_solid();
    let k = assemble_stiffness(&mesh, &Material::foam()).unwrap();
    // A scattered set of interior and boundary nodes, in no particular order.
    let nodes: Vec<usize> = (0..mesh.num_vertices()).rev().step_by(97).collect();
    let schur = NodeCompliance::new(
        k.clone(),
        mesh.vertices(),
        &nodes,
        &options(ComplianceMethod::Schur),
    )
    .unwrap();
    let solves = NodeCompliance::new(
        k.clone(),
        mesh.vertices(),
        &nodes,
        &options(ComplianceMethod::Solves),
    )
    .unwrap();
    let e = rel_diff(schur.matrix(), solves.matrix());
    assert!(e < 1e-10, "C differs by {e:e}");
    let c = compliance_block(k, mesh.vertices(), &nodes).unwrap();
    assert_eq!(c, schur.matrix().to_owned());
    assert_eq!(schur.entry(nodes[3], 1, nodes[5], 0), Some(c[(7, 10)]));
    assert_eq!(schur.entry(1, 0, nodes[0], 0), None, "node 1 is not in the set");
}

#[test]
fn maps_forces_and_fields_equal_the_solves_path() {
    let mesh = Arc::new(softgrasp::mesh::reference::lobed_solid());
    let old = engine(
        &mesh,
        ComplianceMethod::Solves,
        softgrasp::solve::DEFAULT_COLUMNS_BUDGET,
    );
    assert_eq!(old.compliance_method(), Some(ComplianceMethod::Solves));
    for method in [ComplianceMethod::Schur, ComplianceMethod::Substructured] {
        let new = engine(&mesh, method, softgrasp::solve::DEFAULT_COLUMNS_BUDGET);
        assert_eq!(new.compliance_method(), Some(method));
        agrees_with_the_solves_path(&mesh, &new, &old);
    }
}

fn agrees_with_the_solves_path(mesh: &TriMesh2d, new: &SqueezeSolver, old: &SqueezeSolver) {
    for (rho, mu) in [(0.1, 0.5), (0.05, 0.3), (0.3, 0.8)] {
        let (a, b) = (
            new.grasp_map(0, rho, mu, None).unwrap(),
            old.grasp_map(0, rho, mu, None).unwrap(),
        );
        assert_eq!(a, b, "maps differ at ρ = {rho}, μ = {mu}");
        assert!(a.count() > 0 && a.count() < a.len() * a.len());
    }
    let nodes = &mesh.loops()[0].nodes;
    let m = nodes.len();
    let (mut worst_f, mut worst_u) = (0.0f64, 0.0f64);
    for (i, j) in [(0, m / 2), (3, m / 3), (m / 5, 4 * m / 5), (10, 11), (m - 1, 7)] {
        let (s, t) = (nodes[i], nodes[j]);
        let (a, b) = (
            new.pure_squeeze(s, t, 0.1).unwrap(),
            old.pure_squeeze(s, t, 0.1).unwrap(),
        );
        worst_f = worst_f.max((a.f - b.f).abs() / b.f.abs());
        let (ua, ub) = (new.displacement(&a), old.displacement(&b));
        worst_u = worst_u.max(diff_norm(&ua, &ub) / norm(&ub));
        // A general displacement: 10 % toward the still finger and 2 % sideways (Prop. 3).
        let along = mesh.vertices()[s] - mesh.vertices()[t];
        let d = along * 0.1 + Vector2::new(-along.y, along.x) * 0.02;
        let g = new.general_squeeze(s, t, d).unwrap();
        let h = old.general_squeeze(s, t, d).unwrap();
        worst_f = worst_f.max((g.pure.f - h.pure.f).abs() / h.pure.f.abs());
    }
    assert!(worst_f < 1e-10, "forces differ by {worst_f:e}");
    assert!(worst_u < 1e-10, "fields differ by {worst_u:e}");
    // Interior entries come from the columns, built on first use.
    let interior = (0..mesh.num_vertices())
        .find(|&v| mesh.boundary_position(v).is_none())
        .unwrap();
    let (a, b) = (
        new.compliance(interior, 1, nodes[4], 0).unwrap(),
        old.compliance(interior, 1, nodes[4], 0).unwrap(),
    );
    assert!((a - b).abs() < 1e-10 * b.abs());
}

#[test]
fn map_cells_give_the_verdicts_of_the_grasp_test() {
    for (name, mesh) in small_meshes() {
        let mesh = Arc::new(mesh);
        let s = engine(
            &mesh,
            ComplianceMethod::Schur,
            softgrasp::solve::DEFAULT_COLUMNS_BUDGET,
        );
        for (rho, mu) in [(0.1, 0.5), (0.2, 0.2)] {
            let map = s.grasp_map(0, rho, mu, None).unwrap();
            let nodes = &mesh.loops()[0].nodes;
            for i in 0..nodes.len() {
                for j in 0..nodes.len() {
                    if i == j {
                        continue;
                    }
                    // The map tests each unordered pair once with the earlier node still.
                    let (a, b) = (i.min(j), i.max(j));
                    let t = s.grasp_test(nodes[a], nodes[b], rho, mu).unwrap();
                    assert_eq!(map.graspable(i, j), t.grasp, "{name} ({i}, {j})");
                    assert_eq!(map.rigid_graspable(i, j), t.rigid_grasp(), "{name} ({i}, {j})");
                }
            }
        }
    }
}

#[test]
fn field_paths_are_reported_and_agree() {
    let mesh = Arc::new(softgrasp::mesh::reference::lobed_solid());
    let stored = engine(
        &mesh,
        ComplianceMethod::Schur,
        softgrasp::solve::DEFAULT_COLUMNS_BUDGET,
    );
    assert_eq!(stored.field_path(), FieldPath::Columns { ready: false });
    stored.prepare_interior();
    assert_eq!(stored.field_path(), FieldPath::Columns { ready: true });
    let solved = engine(&mesh, ComplianceMethod::Schur, 0);
    assert_eq!(solved.field_path(), FieldPath::Solve);
    solved.prepare_interior();
    assert_eq!(solved.field_path(), FieldPath::Solve);
    let nodes = &mesh.loops()[0].nodes;
    let interior = (0..mesh.num_vertices())
        .find(|&v| mesh.boundary_position(v).is_none())
        .unwrap();
    assert!(
        solved.compliance(interior, 0, nodes[0], 0).is_none(),
        "no columns, no interior entries"
    );
    assert!(stored.compliance(interior, 0, nodes[0], 0).is_some());
    let (a, b) = (
        stored.pure_squeeze(nodes[2], nodes[60], 0.1).unwrap(),
        solved.pure_squeeze(nodes[2], nodes[60], 0.1).unwrap(),
    );
    assert_eq!(a.f, b.f, "the boundary block does not depend on the field path");
    let (ua, ub) = (stored.displacement(&a), solved.displacement(&b));
    assert!(diff_norm(&ua, &ub) < 1e-10 * norm(&ub));
    let spectral = SqueezeSolver::new(
        Arc::new(small_meshes().remove(0).1),
        &Material::foam(),
        EngineKind::Spectral,
    )
    .unwrap();
    assert_eq!(spectral.field_path(), FieldPath::Spectral);
}

#[test]
fn the_dense_budget_is_enforced_with_the_bytes_needed() {
    let mesh = softgrasp::mesh::reference::lobed_solid();
    let k = assemble_stiffness(&mesh, &Material::foam()).unwrap();
    let nodes = boundary_nodes(&mesh);
    let need = NodeCompliance::<2>::dense_bytes(ComplianceMethod::Schur, 2 * nodes.len(), k.nrows());
    let tight = ComplianceOptions {
        budget_bytes: need - 1,
        ..ComplianceOptions::default()
    };
    let err = NodeCompliance::new(k.clone(), mesh.vertices(), &nodes, &tight).unwrap_err();
    assert_eq!(
        err,
        SolveError::ComplianceTooLarge {
            dofs: 2 * nodes.len(),
            bytes: need,
            budget: need - 1
        }
    );
    assert!(err.to_string().contains(&need.to_string()));
    let enough = ComplianceOptions {
        budget_bytes: need,
        ..ComplianceOptions::default()
    };
    assert!(NodeCompliance::new(k, mesh.vertices(), &nodes, &enough).is_ok());
    // Through the engine, as a grasp error.
    let options = EngineOptions { compliance: tight };
    let err = SqueezeSolver::with_options(
        Arc::new(mesh),
        &Material::foam(),
        EngineKind::Compliance,
        &options,
    )
    .unwrap_err();
    assert!(err.to_string().contains("budget"), "{err}");
}

#[test]
fn bad_node_sets_are_refused() {
    let mesh = small_meshes().remove(0).1;
    let k = assemble_stiffness(&mesh, &Material::foam()).unwrap();
    let n = mesh.num_vertices();
    let o = ComplianceOptions::default();
    let err = NodeCompliance::new(k.clone(), mesh.vertices(), &[0, n], &o).unwrap_err();
    assert_eq!(err, SolveError::InvalidNode { node: n, nodes: n });
    let err = NodeCompliance::new(k.clone(), mesh.vertices(), &[3, 5, 3], &o).unwrap_err();
    assert_eq!(err, SolveError::DuplicateNode { node: 3 });
    let err = NodeCompliance::new(k.clone(), &mesh.vertices()[1..], &[0], &o).unwrap_err();
    assert!(matches!(err, SolveError::DimensionMismatch { .. }), "{err:?}");
    // An empty set is a valid, empty block.
    let empty = NodeCompliance::new(k.clone(), mesh.vertices(), &[], &o).unwrap();
    assert_eq!(empty.matrix().nrows(), 0);
    // Forces must be self-equilibrated and of the set's size.
    let c = NodeCompliance::new(k, mesh.vertices(), &[1, 2], &o).unwrap();
    assert!(matches!(
        c.field(&[1.0, 0.0, 0.0, 0.0]),
        Err(SolveError::NotEquilibrated { .. })
    ));
    assert!(matches!(
        c.field(&[1.0]),
        Err(SolveError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        c.field(&[f64::NAN, 0.0, 0.0, 0.0]),
        Err(SolveError::NonFinite { .. })
    ));
}

fn solid() -> (TetMesh3d, SolidMaterial) {
    let mesh = SolidShape::Box {
        extent: [0.06, 0.05, 0.04],
    }
    .mesh(0.01)
    .unwrap();
    (mesh, SolidMaterial::new(5.0e4, 0.3, 30.0).unwrap())
}

/// Contact candidates of a pick-up: surface nodes near two fingertips (on the faces x = ±0.03,
/// within 15 mm of their centres) and on the base z = 0, as a Chapter 6 set-up would choose
/// them; the rigid pins too.
fn candidates(mesh: &TetMesh3d) -> Vec<usize> {
    let v = mesh.vertices();
    let mut set: Vec<usize> = mesh
        .surface_nodes()
        .iter()
        .copied()
        .filter(|&k| {
            let p = v[k];
            let tip = |x: f64| (p.x - x).abs() < 1e-9 && p.y.abs() < 0.015 && (p.z - 0.02).abs() < 0.015;
            tip(-0.03) || tip(0.03) || p.z.abs() < 1e-9
        })
        .collect();
    for d in rigid_pins(v) {
        if !set.contains(&(d / 3)) {
            set.push(d / 3);
        }
    }
    set
}

#[test]
fn node_set_compliance_of_a_solid_matches_the_dense_pseudo_inverse() {
    let (mesh, material) = solid();
    let k = assemble_stiffness(&mesh, &material).unwrap();
    let nodes = candidates(&mesh);
    assert!(
        nodes.len() > 20 && nodes.len() < mesh.num_vertices() / 2,
        "{}",
        nodes.len()
    );
    let c = NodeCompliance::new(k.clone(), mesh.vertices(), &nodes, &ComplianceOptions::default()).unwrap();
    let spec = SpectralDecomposition::new(&k).unwrap();
    let nd = k.nrows();
    let ns = 3 * nodes.len();
    // Dense K⁺ columns of the set: K⁺ e_j with the six rigid eigenpairs dropped (6.33).
    let mut dense = faer::Mat::<f64>::zeros(nd, ns);
    for (i, &v) in nodes.iter().enumerate() {
        for comp in 0..3 {
            let mut e = vec![0.0; nd];
            e[3 * v + comp] = 1.0;
            let col = spec.pseudo_inverse_apply_dropping(&e, 6).unwrap();
            for (r, x) in col.iter().enumerate() {
                dense[(r, 3 * i + comp)] = *x;
            }
        }
    }
    let block = faer::Mat::from_fn(ns, ns, |a, b| dense[(3 * nodes[a / 3] + a % 3, b)]);
    let e = rel_diff(c.matrix(), block.as_ref());
    assert!(e < 1e-8, "C differs from the dense K⁺ by {e:e}");
    let e = rel_diff(c.columns().unwrap(), dense.as_ref());
    assert!(e < 1e-8, "columns differ from the dense K⁺ by {e:e}");
    // The solves path agrees to round-off.
    let solves = NodeCompliance::new(
        k.clone(),
        mesh.vertices(),
        &nodes,
        &options(ComplianceMethod::Solves),
    )
    .unwrap();
    let e = rel_diff(c.matrix(), solves.matrix());
    assert!(e < 1e-10, "Schur vs solves: {e:e}");
    // A whole field of equilibrated contact forces (a squeeze between the two tips, the base
    // pushing back), from the columns and from one solve.
    let v = mesh.vertices();
    let opposite: Vec<(usize, usize)> = (0..nodes.len())
        .filter(|&i| (v[nodes[i]].x + 0.03).abs() < 1e-9)
        .filter_map(|i| {
            let p = v[nodes[i]];
            (0..nodes.len())
                .find(|&j| {
                    let q = v[nodes[j]];
                    (q.x - 0.03).abs() < 1e-9 && (q.y - p.y).abs() < 1e-9 && (q.z - p.z).abs() < 1e-9
                })
                .map(|j| (i, j))
        })
        .collect();
    assert!(opposite.len() >= 2);
    let mut forces = vec![0.0; ns];
    for (&(i, j), f) in opposite.iter().zip([2.0, 0.5]) {
        // Equal and opposite pushes along the line joining the two tips: no resultant.
        forces[3 * i] = f;
        forces[3 * j] = -f;
    }
    let u = c.field(&forces).unwrap();
    let mut load = vec![0.0; nd];
    for (i, &v) in nodes.iter().enumerate() {
        for comp in 0..3 {
            load[3 * v + comp] = forces[3 * i + comp];
        }
    }
    let want = spec.pseudo_inverse_apply_dropping(&load, 6).unwrap();
    assert!(diff_norm(&u, &want) < 1e-8 * norm(&want));
    let no_columns = ComplianceOptions {
        columns_budget_bytes: 0,
        ..ComplianceOptions::default()
    };
    let c0 = NodeCompliance::new(k, mesh.vertices(), &nodes, &no_columns).unwrap();
    assert!(!c0.columns_fit() && c0.columns().is_none());
    let u0 = c0.field(&forces).unwrap();
    assert!(diff_norm(&u0, &u) < 1e-10 * norm(&u));
}

// The benchmark routines of issue 15 on small meshes: they measure real work, so check that
// the work is right (the figures themselves are not asserted).

#[test]
fn bench_candidate_compliance_matches_the_solves_and_refuses_over_budget() {
    let cube = softgrasp::bench::cube_with_vertices(300).unwrap();
    let fingers = softgrasp::bench::contact_candidates(&cube, false);
    let all = softgrasp::bench::contact_candidates(&cube, true);
    assert!(!fingers.is_empty() && fingers.len() < all.len());
    assert!(all.iter().all(|v| cube.surface_nodes().binary_search(v).is_ok()));
    let row = softgrasp::bench::candidate_compliance_bench(&cube, true, 1 << 30).unwrap();
    assert_eq!(row.dofs, 3 * all.len());
    assert!(row.refused.is_none() && row.schur_s.is_some());
    assert!(row.solves_rel_diff.unwrap() < 1e-10, "{row:?}");
    let tight = softgrasp::bench::candidate_compliance_bench(&cube, true, row.dense_work_bytes - 1).unwrap();
    assert!(tight.schur_s.is_none());
    assert!(tight.refused.unwrap().contains("over the budget"));
}

#[test]
fn bench_grasp_map_reports_memory_and_the_refusal() {
    let mesh = std::sync::Arc::new(softgrasp::mesh::reference::lobed_solid_with_vertices(800));
    let (t, map) = softgrasp::bench::time_grasp_map_with(
        &mesh,
        EngineKind::Compliance,
        &EngineOptions::default(),
        0.1,
        0.5,
        2,
    )
    .unwrap();
    let m = mesh.num_boundary_vertices();
    assert_eq!(t.reps, 2);
    assert_eq!(map.len(), m);
    assert_eq!(t.compliance_bytes, Some(8 * 4 * m * m));
    assert!(t.factor_bytes.unwrap() > 0 && t.dense_work_bytes.unwrap() > t.compliance_bytes.unwrap());
    if cfg!(target_os = "linux") {
        assert!(t.peak_rss_bytes.unwrap() > 0);
    }
    assert!(
        softgrasp::bench::compliance_refusal(&mesh, 1 << 30)
            .unwrap()
            .is_none()
    );
    let refused = softgrasp::bench::compliance_refusal(&mesh, 1024)
        .unwrap()
        .unwrap();
    assert!(refused.contains("over the budget of 1024 bytes"), "{refused}");
}

#[test]
fn bench_finger_move_visits_every_boundary_node() {
    let mesh = std::sync::Arc::new(softgrasp::mesh::reference::lobed_solid_with_vertices(800));
    let row =
        softgrasp::bench::finger_move_bench(mesh.clone(), EngineKind::Compliance, 0.1, 0.5, 1.0).unwrap();
    assert_eq!(row.moves, mesh.loops()[0].len() - 1);
    assert!(
        row.field_path.contains("stored compliance columns"),
        "{}",
        row.field_path
    );
    assert!(row.solve_median_us <= row.solve_max_us && row.frame_median_us <= row.frame_max_us);
    let edges = softgrasp::draw::mesh_edges(&mesh);
    // Euler: E = V + T − 1 for a triangulated disk (one loop).
    assert_eq!(edges.len(), mesh.num_vertices() + mesh.num_triangles() - 1);
}

#[test]
fn a_plan_made_from_the_element_graph_gives_the_compliance_of_the_assembled_matrix() {
    use softgrasp::fem::StiffnessAssembler;
    use softgrasp::solve::{SparsePseudoInverse, element_adjacency};
    let mesh = softgrasp::mesh::reference::lobed_solid();
    let nodes = boundary_nodes(&mesh);
    let opts = options(ComplianceMethod::Schur);
    let k = assemble_stiffness(&mesh, &Material::foam()).unwrap();
    let direct = NodeCompliance::<2>::new(k.clone(), mesh.vertices(), &nodes, &opts).unwrap();
    // The ordering from the triangles alone, the plan from the pattern alone (what the engine
    // computes while K is assembled): the same factorization, so the same C to the last bit.
    let adjacency = element_adjacency(mesh.num_vertices(), mesh.triangles().iter().map(|t| &t[..]));
    let ordering = NodeCompliance::<2>::schur_ordering(mesh.vertices(), &adjacency, &nodes);
    let pattern = StiffnessAssembler::new(&mesh).unwrap();
    let plan =
        SparsePseudoInverse::<2>::plan(pattern.pattern().as_ref(), mesh.vertices(), &ordering).unwrap();
    let planned = NodeCompliance::from_plan(plan, k.clone(), mesh.vertices(), &nodes, &opts).unwrap();
    assert_eq!(rel_diff(planned.matrix(), direct.matrix()), 0.0);
    // A plan with other pins is refused, not used.
    let wrong = softgrasp::solve::ConstrainedPlan::new(k.symbolic(), &[0, 1, 2], &ordering).unwrap();
    assert!(matches!(
        NodeCompliance::from_plan(wrong, k, mesh.vertices(), &nodes, &opts),
        Err(SolveError::PatternMismatch)
    ));
}

#[test]
fn the_forward_half_solve_gives_the_energy_form_of_the_inverse() {
    // Yᵀ Y = Bᵀ K_ff⁻¹ B for Y = L⁻¹ B (B in elimination order): what the Schur path's rigid
    // part takes M from; here against full solves, for a supernodal (3D) and a 2D factor.
    let (solid, mat) = solid();
    let k3 = assemble_stiffness(&solid, &mat).unwrap();
    let plate = softgrasp::mesh::reference::lobed_solid();
    let k2 = assemble_stiffness(&plate, &Material::foam()).unwrap();
    for (name, k, pins) in [
        ("solid", k3, rigid_pins(solid.vertices())),
        ("plate", k2, rigid_pins(plate.vertices())),
    ] {
        let solver = softgrasp::solve::ConstrainedSolver::new(k, &pins).unwrap();
        let m = solver.free_dofs().len();
        let order = solver.elimination_order();
        let b = faer::Mat::<f64>::from_fn(m, 3, |i, j| ((i * 7 + j * 13) % 11) as f64 - 5.0);
        let mut y = faer::Mat::<f64>::from_fn(m, 3, |q, j| b[(order[q], j)]);
        solver.solve_l_in_place(y.as_mut()).unwrap();
        let gram = y.transpose() * &y;
        let mut x = b.clone();
        solver.solve_free_in_place(x.as_mut()).unwrap();
        let reference = b.transpose() * &x;
        let e = rel_diff(gram.as_ref(), reference.as_ref());
        assert!(e < 1e-10, "{name}: YᵀY differs from Bᵀ K⁻¹ B by {e:e}");
    }
}

/// Self-equilibrated forces on the set of `c` (C's order): opposite pairs along the lines
/// joining pseudo-random pairs of set nodes (no resultant force or moment).
fn equilibrated_forces<const D: usize>(
    c: &NodeCompliance<D>,
    vertices: &[nalgebra::Point<f64, D>],
) -> Vec<f64> {
    let m = c.nodes().len();
    let mut f = vec![0.0; D * m];
    for (q, s) in pseudo_random(3, 6).into_iter().enumerate() {
        let (i, j) = ((q * 37) % m, (q * 61 + m / 2) % m);
        if i == j {
            continue;
        }
        let d = vertices[c.nodes()[j]] - vertices[c.nodes()[i]];
        for k in 0..D {
            f[D * i + k] += s * d[k];
            f[D * j + k] -= s * d[k];
        }
    }
    f
}

/// K, then C of `nodes` by one factorization and by substructures (checked to have split).
fn one_and_two<const D: usize, M: softgrasp::fem::FeMesh<D>>(
    mesh: &M,
    material: &softgrasp::fem::MaterialOf<D, M>,
    nodes: &[usize],
) -> (
    faer::sparse::SparseColMat<usize, f64>,
    NodeCompliance<D>,
    NodeCompliance<D>,
) {
    let k = assemble_stiffness(mesh, material).unwrap();
    let schur = options(ComplianceMethod::Schur);
    let one = NodeCompliance::new(k.clone(), mesh.vertices(), nodes, &schur).unwrap();
    let two =
        NodeCompliance::for_mesh(mesh, material, nodes, &options(ComplianceMethod::Substructured)).unwrap();
    assert_eq!(two.method(), ComplianceMethod::Substructured);
    (k, one, two)
}

#[test]
fn substructured_compliance_matches_one_factorization_in_2d_and_3d() {
    let sub = options(ComplianceMethod::Substructured);
    // 2D: the reference lobed solid (about 2,900 interior nodes: split).
    let mesh = softgrasp::mesh::reference::lobed_solid();
    let material = Material::foam();
    let nodes = boundary_nodes(&mesh);
    let (k, one, two) = one_and_two(&mesh, &material, &nodes);
    assert!(
        !two.has_pseudo_inverse(),
        "the global factorization waits for a field"
    );
    assert!(two.factor_nnz() > 0);
    let e = rel_diff(two.matrix(), one.matrix());
    assert!(e < 1e-10, "2D: C differs from one factorization's by {e:e}");
    // Whole fields from the global factorization made on first use, and its columns.
    let f = equilibrated_forces(&one, mesh.vertices());
    let (u1, u2) = (one.field(&f).unwrap(), two.field(&f).unwrap());
    assert!(two.has_pseudo_inverse());
    assert!(norm(&u1) > 0.0 && diff_norm(&u1, &u2) < 1e-10 * norm(&u1));
    let e = rel_diff(two.columns().unwrap(), one.columns().unwrap());
    assert!(e < 1e-10, "2D: columns differ by {e:e}");
    assert_eq!(
        two.clone().into_parts().unwrap().1.constrained().num_dofs(),
        k.nrows()
    );
    // A small mesh is not split: computed as Schur, and reported so.
    for (name, small) in small_meshes() {
        let nodes = boundary_nodes(&small);
        let c = NodeCompliance::for_mesh(&small, &material, &nodes, &sub).unwrap();
        assert_eq!(c.method(), ComplianceMethod::Schur, "{name}");
        let k = assemble_stiffness(&small, &material).unwrap();
        let one =
            NodeCompliance::new(k, small.vertices(), &nodes, &options(ComplianceMethod::Schur)).unwrap();
        assert!(rel_diff(c.matrix(), one.matrix()) < 1e-12, "{name}");
    }
    // A large 2D interior is split too (no upper limit in 2D).
    let large = softgrasp::mesh::reference::lobed_solid_with_vertices(24_000);
    let nodes = boundary_nodes(&large);
    assert!(large.num_vertices() - nodes.len() > softgrasp::solve::SUBSTRUCTURE_MAX_INTERIOR_NODES_3D);
    let c = NodeCompliance::for_mesh(&large, &material, &nodes, &sub).unwrap();
    assert_eq!(c.method(), ComplianceMethod::Substructured);
    // (Its dense Γ block, over 600 DOFs, is factorised on all threads.)
    let one = NodeCompliance::for_mesh(&large, &material, &nodes, &options(ComplianceMethod::Schur)).unwrap();
    assert_eq!(one.method(), ComplianceMethod::Schur);
    let e = rel_diff(c.matrix(), one.matrix());
    assert!(
        e < 1e-10,
        "2D, 24k vertices: C differs from one factorization's by {e:e}"
    );
    // 3D: a box of about 2,400 nodes with the pick-up's contact candidates (the same code in D).
    let solid = SolidShape::Box {
        extent: [0.06, 0.05, 0.04],
    }
    .mesh(0.004)
    .unwrap();
    let material = SolidMaterial::new(5.0e4, 0.3, 30.0).unwrap();
    let nodes = candidates(&solid);
    assert!(solid.num_vertices() - nodes.len() >= softgrasp::solve::SUBSTRUCTURE_MIN_INTERIOR_NODES);
    let (_, one, two) = one_and_two(&solid, &material, &nodes);
    let e = rel_diff(two.matrix(), one.matrix());
    assert!(e < 1e-10, "3D: C differs from one factorization's by {e:e}");
    let e = rel_diff(two.columns().unwrap(), one.columns().unwrap());
    assert!(e < 1e-10, "3D: columns differ by {e:e}");
    // A large 3D interior is not split (one factorization pays there), and says so.
    let big = SolidShape::Box {
        extent: [0.06, 0.05, 0.04],
    }
    .mesh(0.0025)
    .unwrap();
    let big_nodes = candidates(&big);
    assert!(big.num_vertices() - big_nodes.len() > softgrasp::solve::SUBSTRUCTURE_MAX_INTERIOR_NODES_3D);
    let c = NodeCompliance::for_mesh(&big, &material, &big_nodes, &sub).unwrap();
    assert_eq!(c.method(), ComplianceMethod::Schur);
    assert!(!softgrasp::solve::substructure_pays(
        3,
        big.num_vertices() - big_nodes.len()
    ));
    assert!(softgrasp::solve::substructure_pays(
        2,
        big.num_vertices() - big_nodes.len()
    ));
    // Bad input is refused as before: a repeated node, a bad material.
    assert!(matches!(
        NodeCompliance::for_mesh(&solid, &material, &[nodes[0], nodes[0]], &sub),
        Err(SolveError::DuplicateNode { .. })
    ));
    let mut soft = material;
    soft.poisson = 0.5;
    assert!(matches!(
        NodeCompliance::for_mesh(&solid, &soft, &nodes, &sub),
        Err(SolveError::Fem(_))
    ));
}
