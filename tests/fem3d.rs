//! 3D finite elements (thesis §6.1–6.2) on tetrahedral meshes: patch test, rank 3n − 6 with the
//! (6.33) null space, a column under its own weight against the closed form (second-order
//! convergence), a slender cantilever against beam theory, K⁺ in space, and the gravity solve.

use nalgebra::{Matrix3, Point3, Vector3};
use softgrasp::fem::{SolidMaterial, StiffnessAssembler, assemble_stiffness, gravity_loads};
use softgrasp::gravity::{self, GravityError, GravitySolver, Support};
use softgrasp::mesh::{SolidShape, TetMesh3d};
use softgrasp::solve::{
    ConstrainedSolver, MIXED_MAX_ITERS, Precision, RigidModes3d, SolveError, SparsePseudoInverse,
    SpectralDecomposition, element_adjacency, node_adjacency,
};

fn boxed(extent: [f64; 3], size: f64) -> TetMesh3d {
    SolidShape::Box { extent }.mesh(size).unwrap()
}

fn foam() -> SolidMaterial {
    SolidMaterial::new(5.0e4, 0.3, 30.0).unwrap()
}

#[test]
fn patch_test_reproduces_a_linear_field() {
    let mesh = boxed([0.1, 0.08, 0.06], 0.02);
    let k = assemble_stiffness(&mesh, &foam()).unwrap();
    let a = Matrix3::new(1e-3, 2e-4, -3e-4, -1e-4, 5e-4, 7e-4, 4e-4, -6e-4, -2e-3);
    let b = Vector3::new(1e-3, -2e-3, 5e-4);
    let field = |p: &Point3<f64>| a * p.coords + b;
    let surface: Vec<usize> = mesh.surface_nodes().to_vec();
    assert!(
        surface.len() < mesh.num_vertices(),
        "the mesh needs interior nodes"
    );
    let fixed: Vec<usize> = surface
        .iter()
        .flat_map(|&v| [3 * v, 3 * v + 1, 3 * v + 2])
        .collect();
    let solver = ConstrainedSolver::new(k, &fixed).unwrap();
    let values: Vec<f64> = solver
        .fixed_dofs()
        .iter()
        .map(|&d| field(&mesh.vertices()[d / 3])[d % 3])
        .collect();
    let sol = solver
        .solve(&vec![0.0; 3 * mesh.num_vertices()], &values)
        .unwrap();
    let mut worst = 0.0f64;
    for (v, p) in mesh.vertices().iter().enumerate() {
        let want = field(p);
        for c in 0..3 {
            worst = worst.max((sol.displacement[3 * v + c] - want[c]).abs());
        }
    }
    let scale = field(&Point3::new(0.1, 0.08, 0.06)).norm();
    assert!(
        worst < 1e-9 * scale,
        "patch test error {worst:e} (scale {scale:e})"
    );
}

#[test]
fn stiffness_has_rank_3n_minus_6_and_the_null_space_of_6_33() {
    let mesh = boxed([0.03, 0.02, 0.02], 0.01);
    let n = mesh.num_vertices();
    let k = assemble_stiffness(&mesh, &foam()).unwrap();
    let spec = SpectralDecomposition::new(&k).unwrap();
    assert_eq!(spec.numerical_rank(1e-10), 3 * n - 6);
    // The six vectors of (6.33): translations, then (y, −x, 0), (z, 0, −x), (0, z, −y).
    let v = mesh.vertices();
    let field = |f: &dyn Fn(&Point3<f64>) -> [f64; 3]| -> Vec<f64> { v.iter().flat_map(f).collect() };
    let null = [
        field(&|_| [1.0, 0.0, 0.0]),
        field(&|_| [0.0, 1.0, 0.0]),
        field(&|_| [0.0, 0.0, 1.0]),
        field(&|p| [p.y, -p.x, 0.0]),
        field(&|p| [p.z, 0.0, -p.x]),
        field(&|p| [0.0, p.z, -p.y]),
    ];
    let knorm = k.val().iter().map(|x| x * x).sum::<f64>().sqrt();
    for x in &null {
        let kx = &k * faer::Mat::from_fn(3 * n, 1, |i, _| x[i]);
        let r = (0..3 * n).map(|i| kx[(i, 0)].powi(2)).sum::<f64>().sqrt();
        let xn = x.iter().map(|a| a * a).sum::<f64>().sqrt();
        assert!(r < 1e-12 * knorm * xn, "K v = {r:e}");
    }
    // RigidModes3d spans the same space, orthonormally.
    let modes = RigidModes3d::new(v);
    assert_eq!(modes.len(), 6);
    for (i, a) in modes.basis().iter().enumerate() {
        for (j, b) in modes.basis().iter().enumerate() {
            let d: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
            assert!((d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
        }
    }
    for x in &null {
        let mut r = x.clone();
        modes.project_out(&mut r);
        let rn = r.iter().map(|a| a * a).sum::<f64>().sqrt();
        let xn = x.iter().map(|a| a * a).sum::<f64>().sqrt();
        assert!(rn < 1e-12 * xn);
    }
}

#[test]
fn sparse_pseudo_inverse_in_space_matches_the_dense_one() {
    let mesh = boxed([0.04, 0.03, 0.02], 0.01);
    let n = mesh.num_vertices();
    let k = assemble_stiffness(&mesh, &foam()).unwrap();
    let spec = SpectralDecomposition::new(&k).unwrap();
    let pinv = SparsePseudoInverse::new(k, mesh.vertices()).unwrap();
    // A self-equilibrated load: equal and opposite forces on two nodes along their line.
    let (a, b) = (0, n - 1);
    let d = (mesh.vertices()[b] - mesh.vertices()[a]).normalize();
    let mut f = vec![0.0; 3 * n];
    for c in 0..3 {
        f[3 * a + c] = -d[c];
        f[3 * b + c] = d[c];
    }
    let sparse = pinv.apply(&f).unwrap();
    let dense = spec.pseudo_inverse_apply_dropping(&f, 6).unwrap();
    let scale = dense.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let diff = sparse
        .iter()
        .zip(&dense)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(diff < 1e-8 * scale, "sparse vs dense K⁺: {diff:e} of {scale:e}");
    // A load with a resultant is refused with its force and its moment.
    let mut g = vec![0.0; 3 * n];
    g[2] = 1.0;
    match pinv.apply(&g) {
        Err(SolveError::NotEquilibrated { force, moment, .. }) => {
            assert_eq!(force.len(), 3);
            assert!((force[2] - 1.0).abs() < 1e-12);
            assert_eq!(moment.len(), 3);
        }
        other => panic!("expected NotEquilibrated, got {other:?}"),
    }
}

/// Max over nodes of |u_h − u| for u_z(z) = −ρ g (H z − z²/2) / E (ν = 0, base clamped, sides
/// free), relative to the tip value ρ g H² / (2E), and the largest lateral displacement (zero
/// in the exact solution) relative to the same.
fn column_error(size: f64) -> (f64, f64) {
    let (h, rho, e) = (0.04, 1000.0, 1.0e5);
    let mesh = boxed([0.02, 0.02, h], size);
    let material = SolidMaterial::new(e, 0.0, rho).unwrap();
    let sag = gravity::sag(&mesh, &material, &Support::BasePlane).unwrap();
    let exact = |z: f64| -rho * gravity::G * (h * z - z * z / 2.0) / e;
    let tip = rho * gravity::G * h * h / (2.0 * e);
    assert!((sag.weight - rho * gravity::G * 0.02 * 0.02 * h).abs() < 1e-9 * sag.weight);
    let u = &sag.displacement;
    let mut worst = 0.0f64;
    let mut lateral = 0.0f64;
    for (k, p) in mesh.vertices().iter().enumerate() {
        worst = worst.max((u[3 * k + 2] - exact(p.z)).abs());
        lateral = lateral.max(u[3 * k].abs()).max(u[3 * k + 1].abs());
    }
    (worst / tip, lateral / tip)
}

#[test]
fn column_under_its_own_weight_converges_at_second_order() {
    // Kuhn tetrahedra are not mirror-symmetric: they couple the shortening to small lateral
    // motions, largest near the clamped base, which vanish under refinement like the rest.
    let errors: Vec<(f64, f64)> = [0.005, 0.0025, 0.00125]
        .iter()
        .map(|&s| column_error(s))
        .collect();
    let order = |i: usize, f: fn(&(f64, f64)) -> f64| (f(&errors[i]) / f(&errors[i + 1])).log2();
    for f in [|e: &(f64, f64)| e.0, |e: &(f64, f64)| e.1] {
        assert!(
            order(0, f) > 1.5 && order(1, f) > 1.7 && order(1, f) < 2.3,
            "{errors:?}"
        );
    }
    assert!(errors[2].0 < 6e-3, "{errors:?}");
}

/// Tip deflection of a clamped beam of length l = 10 a and square section a × a under a tip
/// shear P spread over the end face, over Timoshenko beam theory. The mesh has `cells` layers
/// through the depth (the bending direction), 10 × `cells` along the beam and two across its
/// width: the bending stress does not vary across the width, so that direction needs no
/// resolution. It is a uniform Kuhn box scaled to the beam's proportions.
fn cantilever_ratio(cells: usize) -> f64 {
    // ν = 0: no anticlastic bending and no Poisson constraint at the clamp, as beam theory.
    let (a, e, nu, p) = (0.05, 1.0e6, 0.0, 1.0);
    let l = 10.0 * a;
    let along = 10 * cells;
    let unit = boxed([along as f64, 2.0, cells as f64], 1.0);
    let scale = Vector3::new(l / along as f64, a / 2.0, a / cells as f64);
    let v: Vec<Point3<f64>> = unit
        .vertices()
        .iter()
        .map(|q| Point3::new(q.x * scale.x + l / 2.0, q.y * scale.y, q.z * scale.z))
        .collect();
    let mesh = TetMesh3d::new(v, unit.tets().to_vec()).unwrap();
    let material = SolidMaterial::new(e, nu, 0.0).unwrap();
    let n = mesh.num_vertices();
    let v = mesh.vertices();
    let fixed: Vec<usize> = (0..n)
        .filter(|&k| v[k].x.abs() < 1e-12)
        .flat_map(|k| [3 * k, 3 * k + 1, 3 * k + 2])
        .collect();
    // A uniform shear traction −P/a² (z) on the end face x = l, as consistent nodal loads.
    let mut f = vec![0.0; 3 * n];
    for tri in mesh.surface_triangles() {
        if tri.iter().all(|&k| (v[k].x - l).abs() < 1e-12) {
            let area = 0.5 * (v[tri[1]] - v[tri[0]]).cross(&(v[tri[2]] - v[tri[0]])).norm();
            for &k in tri {
                f[3 * k + 2] -= p / (a * a) * area / 3.0;
            }
        }
    }
    let k = assemble_stiffness(&mesh, &material).unwrap();
    let sol = ConstrainedSolver::new(k, &fixed)
        .unwrap()
        .solve(&f, &vec![0.0; fixed.len()])
        .unwrap();
    let tip: Vec<usize> = (0..n).filter(|&k| (v[k].x - l).abs() < 1e-12).collect();
    let w = -tip.iter().map(|&k| sol.displacement[3 * k + 2]).sum::<f64>() / tip.len() as f64;
    let i = a.powi(4) / 12.0;
    let g = e / (2.0 * (1.0 + nu));
    let kappa = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu);
    let beam = p * l.powi(3) / (3.0 * e * i) + p * l / (kappa * g * a * a);
    w / beam
}

#[test]
fn slender_cantilever_matches_beam_theory_within_two_percent() {
    let ratios: Vec<f64> = [4, 8, 16].iter().map(|&c| cantilever_ratio(c)).collect();
    // Linear tetrahedra are too stiff in bending and converge from below.
    assert!(ratios.windows(2).all(|w| w[0] < w[1]), "{ratios:?}");
    let finest = ratios[2];
    assert!((finest - 1.0).abs() < 0.02, "ratios {ratios:?}");
}

#[test]
fn gravity_solver_reuses_its_factorization_for_another_material_and_a_moved_mesh() {
    let mesh = boxed([0.05, 0.05, 0.05], 0.01);
    let m1 = SolidMaterial::foam();
    let fixed = Support::BasePlane.nodes(mesh.vertices()).unwrap();
    let mut solver = GravitySolver::new(&mesh, &m1, &fixed).unwrap();
    let s1 = solver.solve(&mesh, &m1).unwrap();
    // The supports carry the weight.
    let carried: f64 = s1.reactions.iter().skip(2).step_by(3).sum();
    assert!((carried - s1.weight).abs() < 1e-9 * s1.weight);
    assert!(s1.height[1] < s1.height[0] && s1.volume[1] < s1.volume[0]);
    // Twice as stiff: half the sag, through a numeric refactorization only.
    let m2 = SolidMaterial {
        young: 2.0 * m1.young,
        ..m1
    };
    solver.refactor(&mesh, &m2).unwrap();
    let s2 = solver.solve(&mesh, &m2).unwrap();
    assert!((s2.max_displacement - 0.5 * s1.max_displacement).abs() < 1e-9 * s1.max_displacement);
    // A moved mesh (same elements) gives what a fresh solver gives.
    let moved = gravity::moved_vertices(mesh.vertices(), &s1.displacement, 10.0);
    let view = gravity::MovedMesh {
        mesh: &mesh,
        vertices: &moved,
    };
    solver.refactor(&view, &m1).unwrap();
    let again = solver.solve(&view, &m1).unwrap();
    let fresh = TetMesh3d::new(moved.clone(), mesh.tets().to_vec()).unwrap();
    let direct = gravity::sag(&fresh, &m1, &Support::Nodes(fixed.clone())).unwrap();
    let diff = again
        .displacement
        .iter()
        .zip(&direct.displacement)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(diff < 1e-12 * direct.max_displacement);
    // Gravity loads sum to the weight.
    let g = gravity_loads(&mesh, &m1, Vector3::new(0.0, 0.0, -gravity::G)).unwrap();
    let total: f64 = g.iter().skip(2).step_by(3).sum();
    assert!((total + m1.density * gravity::G * mesh.volume()).abs() < 1e-12 * s1.weight);
    let asm = StiffnessAssembler::new(&mesh).unwrap();
    assert_eq!(asm.num_dofs(), 3 * mesh.num_vertices());
}

#[test]
fn supports_that_cannot_hold_the_object_are_refused() {
    let mesh = boxed([0.02, 0.02, 0.02], 0.01);
    let v = mesh.vertices();
    let m = SolidMaterial::foam();
    assert_eq!(Support::Nodes(vec![]).nodes(v), Err(GravityError::NoFixedNode));
    assert_eq!(
        Support::Below(1.0).nodes(v),
        Err(GravityError::AllFixed { nodes: v.len() })
    );
    assert!(matches!(
        Support::Lowest(0).nodes(v),
        Err(GravityError::InvalidSupport(_))
    ));
    assert!(matches!(
        Support::Below(f64::NAN).nodes(v),
        Err(GravityError::InvalidSupport(_))
    ));
    assert_eq!(
        Support::Nodes(vec![v.len()]).nodes(v),
        Err(GravityError::NodeOutOfRange {
            node: v.len(),
            nodes: v.len()
        })
    );
    // Two nodes, or several on one line, leave a rotation free (Lemma 2).
    let line: Vec<usize> = (0..v.len())
        .filter(|&k| v[k].y.abs() < 1e-12 && v[k].z.abs() < 1e-12)
        .collect();
    assert!(line.len() >= 2);
    assert!(matches!(
        gravity::sag(&mesh, &m, &Support::Nodes(line)),
        Err(GravityError::UnderConstrained {
            span: 1,
            needed: 2,
            ..
        })
    ));
    // The four lowest nodes (a row of three and one more) are not collinear: accepted.
    assert!(gravity::sag(&mesh, &m, &Support::Lowest(4)).is_ok());
    // Bad material.
    let bad = SolidMaterial { poisson: 0.5, ..m };
    assert!(matches!(
        gravity::sag(&mesh, &bad, &Support::BasePlane),
        Err(GravityError::Fem(_))
    ));
}

#[test]
fn a_nearby_stiffness_is_solved_with_the_old_factor_as_a_fresh_factorization_would() {
    let mesh = boxed([0.05, 0.04, 0.03], 0.01);
    let m = foam();
    let assembler = StiffnessAssembler::new(&mesh).unwrap();
    let k = assembler.assemble(&mesh, &m).unwrap();
    let base: Vec<usize> = Support::BasePlane.nodes(mesh.vertices()).unwrap();
    let fixed: Vec<usize> = base.iter().flat_map(|&v| [3 * v, 3 * v + 1, 3 * v + 2]).collect();
    let solver = ConstrainedSolver::new(k.clone(), &fixed).unwrap();
    // The same mesh squashed by 5 % and sheared a little: K' close to K.
    let moved: Vec<Point3<f64>> = mesh
        .vertices()
        .iter()
        .map(|p| Point3::new(p.x + 0.1 * p.z, p.y, 0.95 * p.z))
        .collect();
    let view = gravity::MovedMesh {
        mesh: &mesh,
        vertices: &moved,
    };
    let k2 = assembler.assemble(&view, &m).unwrap();
    let load = gravity_loads(&view, &m, gravity::down::<3>()).unwrap();
    let prescribed: Vec<f64> = (0..fixed.len()).map(|i| 1e-4 * (i % 3) as f64).collect();
    let mut fresh = solver.clone();
    fresh.refactor(k2.clone()).unwrap();
    let want = fresh.solve(&load, &prescribed).unwrap();
    let (got, its) = solver
        .solve_nearby(&k2, &load, &prescribed, 1e-12, 50)
        .unwrap()
        .expect("converges");
    assert!(its > 1 && its < 50, "{its} iterations");
    let err: f64 = got
        .displacement
        .iter()
        .zip(&want.displacement)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let size: f64 = want.displacement.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(err < 1e-10 * size, "{err:e} against {size:e}");
    for (a, b) in got.reactions.iter().zip(&want.reactions) {
        assert!((a - b).abs() < 1e-8 * want.reactions.iter().fold(0.0f64, |s, r| s.max(r.abs())));
    }
    // Too few iterations: no answer (factorise instead), never a rough one.
    assert!(
        solver
            .solve_nearby(&k2, &load, &prescribed, 1e-12, 2)
            .unwrap()
            .is_none()
    );
    // Another pattern is refused.
    let other = assemble_stiffness(&boxed([0.05, 0.04, 0.03], 0.02), &m).unwrap();
    assert!(matches!(
        solver.solve_nearby(&other, &load, &prescribed, 1e-12, 50),
        Err(SolveError::PatternMismatch | SolveError::DimensionMismatch { .. })
    ));
    // Non-finite input is an error.
    let mut bad = load.clone();
    bad[5] = f64::NAN;
    assert!(matches!(
        solver.solve_nearby(&k2, &bad, &prescribed, 1e-12, 50),
        Err(SolveError::NonFinite { .. })
    ));
}

fn max_rel_difference(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

#[test]
fn a_mixed_precision_factor_gives_the_double_precision_answer() {
    let mesh = boxed([0.1, 0.1, 0.1], 0.01);
    let material = foam();
    let fixed = Support::BasePlane.nodes(mesh.vertices()).unwrap();
    let double = GravitySolver::with_precision(&mesh, &material, &fixed, Some(Precision::Double)).unwrap();
    let mut mixed = GravitySolver::with_precision(&mesh, &material, &fixed, Some(Precision::Mixed)).unwrap();
    assert_eq!(double.constrained().precision(), Precision::Double);
    assert_eq!(mixed.constrained().precision(), Precision::Mixed);
    let (a, b) = (
        double.solve(&mesh, &material).unwrap(),
        mixed.solve(&mesh, &material).unwrap(),
    );
    assert!(max_rel_difference(&b.displacement, &a.displacement) < 1e-10);
    assert!(max_rel_difference(&b.reactions, &a.reactions) < 1e-8);
    // The refinement converged in a few iterations (no fallback to an f64 factor).
    let cs = mixed.constrained();
    let mut rhs: Vec<f64> = (0..cs.free_dofs().len())
        .map(|i| ((i * 7919) % 101) as f64 - 50.0)
        .collect();
    let orig = rhs.clone();
    let its = cs
        .solve_free_in_place(faer::MatMut::from_column_major_slice_mut(&mut rhs, orig.len(), 1))
        .unwrap();
    assert!((1..MIXED_MAX_ITERS).contains(&its), "{its} refinement iterations");
    let mut exact = orig.clone();
    double
        .constrained()
        .solve_free_in_place(faer::MatMut::from_column_major_slice_mut(
            &mut exact,
            orig.len(),
            1,
        ))
        .unwrap();
    assert!(max_rel_difference(&rhs, &exact) < 1e-10);
    // The dense trailing block comes from an f64 factorization made on demand.
    let t = 30;
    let (lm, ld) = (
        cs.trailing_factor(t).unwrap(),
        double.constrained().trailing_factor(t).unwrap(),
    );
    let scale = (0..t).map(|i| ld[(i, i)].abs()).fold(0.0, f64::max);
    for j in 0..t {
        for i in j..t {
            assert!((lm[(i, j)] - ld[(i, j)]).abs() <= 1e-12 * scale);
        }
    }
    // A refactorization keeps the precision.
    let stiffer = SolidMaterial {
        young: 3.0 * material.young,
        ..material
    };
    mixed.refactor(&mesh, &stiffer).unwrap();
    assert_eq!(mixed.constrained().precision(), Precision::Mixed);
    let c = mixed.solve(&mesh, &stiffer).unwrap();
    assert!((c.max_displacement * 3.0 - a.max_displacement).abs() < 1e-10 * a.max_displacement);
}

#[test]
fn a_stiffness_too_ill_conditioned_for_single_precision_is_still_solved_to_double_accuracy() {
    // Nearly incompressible, with one layer of tiny elements: κ(K) far beyond 1/ε_f32, so the
    // f32 factor either meets a non-positive pivot or cannot precondition the refinement.
    let mesh = boxed([0.1, 0.1, 0.002], 0.002);
    let material = SolidMaterial::new(5.0e4, 0.499_999, 30.0).unwrap();
    let fixed = Support::BasePlane.nodes(mesh.vertices()).unwrap();
    let double = GravitySolver::with_precision(&mesh, &material, &fixed, Some(Precision::Double)).unwrap();
    let mixed = GravitySolver::with_precision(&mesh, &material, &fixed, Some(Precision::Mixed)).unwrap();
    let (a, b) = (
        double.solve(&mesh, &material).unwrap(),
        mixed.solve(&mesh, &material).unwrap(),
    );
    let cs = mixed.constrained();
    let mut rhs = vec![1.0; cs.free_dofs().len()];
    let n = rhs.len();
    let its = cs
        .solve_free_in_place(faer::MatMut::from_column_major_slice_mut(&mut rhs, n, 1))
        .unwrap();
    // Either the f32 factorization was refused or the refinement gave up for the f64 factor.
    assert!(cs.precision() == Precision::Double || its == MIXED_MAX_ITERS);
    assert!(max_rel_difference(&b.displacement, &a.displacement) < 1e-8);
}

#[test]
fn the_node_graph_from_the_elements_is_the_stiffness_pattern_graph() {
    let mesh = SolidShape::Sphere { radius: 0.05 }.mesh(0.01).unwrap();
    let asm = StiffnessAssembler::new(&mesh).unwrap();
    let from_pattern = node_adjacency(asm.pattern().as_ref(), 3);
    let from_elements = element_adjacency(mesh.num_vertices(), mesh.tets().iter().map(|t| &t[..]));
    assert_eq!(from_pattern, from_elements);
}
