//! Verification of the plane-stress FEM core (thesis §3.2) and its solvers.

mod common;

use common::*;
use nalgebra::Vector2;
use softgrasp::fem::{Material, StiffnessAssembler, assemble_stiffness, gravity_loads};
use softgrasp::mesh::{MeshOptions, Shape, TriMesh2d};
use softgrasp::solve::{
    ConstrainedSolver, RigidModes2d, SolveError, SparsePseudoInverse, SpectralDecomposition,
};

fn material() -> Material {
    Material::new(5.0e4, 0.3, 0.0254, 30.0).unwrap()
}

#[test]
fn stiffness_is_symmetric_psd_with_rank_2n_minus_3_and_rigid_null_space() {
    for (name, mesh) in small_meshes() {
        let k = assemble_stiffness(&mesh, &material()).unwrap();
        let d = k.as_ref().to_dense();
        let n = d.nrows();
        let kmax = (0..n).map(|i| d[(i, i)]).fold(0.0, f64::max);
        for i in 0..n {
            for j in 0..n {
                assert!(
                    (d[(i, j)] - d[(j, i)]).abs() <= 1e-12 * kmax,
                    "{name}: K not symmetric at ({i},{j})"
                );
            }
        }
        let spec = SpectralDecomposition::new(&k).unwrap();
        let ev = spec.eigenvalues();
        let lmax = ev[n - 1];
        assert!(ev[0] >= -1e-10 * lmax, "{name}: negative eigenvalue {}", ev[0]);
        assert_eq!(
            spec.numerical_rank(1e-10),
            n - 3,
            "{name}: rank is not 2n-3 (n = {})",
            n / 2
        );
        assert!(
            ev[3] > 1e-8 * lmax,
            "{name}: fourth eigenvalue {} is not clearly positive",
            ev[3]
        );
        // The rigid fields (3.4) are in the null space ...
        let modes = RigidModes2d::new(mesh.vertices());
        for b in modes.basis() {
            assert!(
                norm(&matvec(&k, b)) <= 1e-10 * lmax,
                "{name}: K v_rigid is not zero"
            );
        }
        // ... and span it: the eigenvectors of the three zero eigenvalues lie in their span.
        let u = spec.eigenvectors();
        for c in 0..3 {
            let mut col: Vec<f64> = (0..n).map(|i| u[(i, c)]).collect();
            modes.project_out(&mut col);
            assert!(
                norm(&col) < 1e-6,
                "{name}: null eigenvector {c} is not rigid ({})",
                norm(&col)
            );
        }
    }
}

#[test]
fn patch_test_linear_field_is_reproduced_exactly() {
    // An unstructured mesh: any linear displacement field gives zero force at interior nodes
    // and is recovered exactly (up to rigid motion) from its boundary forces.
    let mesh = Shape::Lobed {
        radius: 0.05,
        amplitude: 0.18,
        lobes: 3,
    }
    .mesh(&MeshOptions::with_size(0.008))
    .unwrap();
    let k = assemble_stiffness(&mesh, &material()).unwrap();
    let (a, b, c, d, e, f) = (1e-3, 0.02, -0.013, -2e-3, 0.007, 0.031);
    let u: Vec<f64> = mesh
        .vertices()
        .iter()
        .flat_map(|p| [a + b * p.x + c * p.y, d + e * p.x + f * p.y])
        .collect();
    let load = matvec(&k, &u);
    let fmax = load.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(fmax > 0.0);
    for v in 0..mesh.num_vertices() {
        if mesh.boundary_position(v).is_none() {
            assert!(
                load[2 * v].abs() < 1e-10 * fmax && load[2 * v + 1].abs() < 1e-10 * fmax,
                "interior node {v} is loaded"
            );
        }
    }
    let pinv = SparsePseudoInverse::new(k, mesh.vertices()).unwrap();
    let got = pinv.apply(&load).unwrap();
    let mut want = u.clone();
    pinv.rigid_modes().project_out(&mut want);
    assert!(
        diff_norm(&got, &want) < 1e-9 * norm(&want),
        "patch test error {}",
        diff_norm(&got, &want) / norm(&want)
    );
}

/// Free beam in pure bending: linear end tractions σx = σ0 y/c; exact plane-stress field
/// u = σ0 x y/(cE), v = −σ0 (x² + ν y²)/(2cE). Returns the relative error of the nodal field
/// (rigid parts removed from both).
fn bending_error(size: f64) -> f64 {
    let (len, height) = (1.0, 0.2);
    let c = height / 2.0;
    let mat = Material::new(1.0e6, 0.3, 0.01, 0.0).unwrap();
    let sigma0 = 100.0;
    let mesh = Shape::Rectangle { width: len, height }
        .mesh(&MeshOptions::with_size(size))
        .unwrap();
    let k = assemble_stiffness(&mesh, &mat).unwrap();
    let mut load = vec![0.0; 2 * mesh.num_vertices()];
    let v = mesh.vertices();
    let l = &mesh.loops()[0];
    for i in 0..l.len() {
        let (a, b) = (l.nodes[i], l.nodes[(i + 1) % l.len()]);
        let (pa, pb) = (v[a], v[b]);
        for (end, sign) in [(len / 2.0, 1.0), (-len / 2.0, -1.0)] {
            if (pa.x - end).abs() < 1e-12 && (pb.x - end).abs() < 1e-12 {
                // Consistent nodal loads of a linear traction over the edge.
                let (ta, tb) = (sign * sigma0 * pa.y / c, sign * sigma0 * pb.y / c);
                let w = mat.thickness * (pb - pa).norm() / 6.0;
                load[2 * a] += w * (2.0 * ta + tb);
                load[2 * b] += w * (ta + 2.0 * tb);
            }
        }
    }
    let pinv = SparsePseudoInverse::new(k, v).unwrap();
    let got = pinv.apply(&load).unwrap();
    let (e, nu) = (mat.young, mat.poisson);
    let mut want: Vec<f64> = v
        .iter()
        .flat_map(|p| {
            [
                sigma0 * p.x * p.y / (c * e),
                -sigma0 * (p.x * p.x + nu * p.y * p.y) / (2.0 * c * e),
            ]
        })
        .collect();
    pinv.rigid_modes().project_out(&mut want);
    diff_norm(&got, &want) / norm(&want)
}

#[test]
fn pure_bending_converges_to_the_elasticity_solution() {
    let sizes = [0.1, 0.05, 0.025, 0.0125];
    let errs: Vec<f64> = sizes.iter().map(|&h| bending_error(h)).collect();
    for w in errs.windows(2) {
        assert!(w[1] < w[0], "error does not decrease under refinement: {errs:?}");
    }
    let order = (errs[2] / errs[3]).ln() / (sizes[2] / sizes[3]).ln();
    eprintln!("pure bending: sizes {sizes:?}, relative errors {errs:?}, observed order {order:.2}");
    assert!(order > 1.5, "observed order {order} (errors {errs:?})");
    assert!(errs[3] < 0.03, "finest error {} (errors {errs:?})", errs[3]);
}

/// Column of height H under its own weight, base supported (ν = 0):
/// v(y) = −ρ g (H y − y²/2)/E. Returns the max nodal error relative to the tip value.
fn column_error(size: f64) -> f64 {
    let (w, h) = (0.02, 0.1);
    let mat = Material::new(2.0e5, 0.0, 0.01, 1000.0).unwrap();
    let g = 9.81;
    let mesh = Shape::Rectangle { width: w, height: h }
        .mesh(&MeshOptions::with_size(size))
        .unwrap();
    let k = assemble_stiffness(&mesh, &mat).unwrap();
    let load = gravity_loads(&mesh, &mat, Vector2::new(0.0, -g)).unwrap();
    let v = mesh.vertices();
    let base = -h / 2.0;
    let mut fixed = Vec::new();
    let mut corner = None;
    for (i, p) in v.iter().enumerate() {
        if (p.y - base).abs() < 1e-12 {
            fixed.push(2 * i + 1);
            if corner.is_none() {
                corner = Some(i);
            }
        }
    }
    fixed.push(2 * corner.unwrap());
    let solver = ConstrainedSolver::new(k, &fixed).unwrap();
    let values = vec![0.0; solver.fixed_dofs().len()];
    let sol = solver.solve(&load, &values).unwrap();
    // The reactions carry the whole weight.
    let weight = mat.density * mat.thickness * w * h * g;
    let react: f64 = sol.reactions.iter().sum();
    assert!(
        (react - weight).abs() < 1e-9 * weight,
        "reactions {react} vs weight {weight}"
    );
    let tip = mat.density * g * (h * h / 2.0) / mat.young;
    v.iter()
        .enumerate()
        .map(|(i, p)| {
            let y = p.y - base;
            let exact = -mat.density * g * (h * y - y * y / 2.0) / mat.young;
            (sol.displacement[2 * i + 1] - exact).abs() / tip
        })
        .fold(0.0, f64::max)
}

#[test]
fn column_under_its_own_weight_converges() {
    let errs: Vec<f64> = [0.01, 0.005, 0.0025].iter().map(|&s| column_error(s)).collect();
    eprintln!("column under gravity: max nodal error / tip deflection {errs:?}");
    assert!(errs[2] < errs[0], "no convergence: {errs:?}");
    assert!(errs[2] < 0.01, "finest error {errs:?}");
}

#[test]
fn sparse_and_dense_pseudo_inverses_agree() {
    for (name, mesh) in small_meshes() {
        let k = assemble_stiffness(&mesh, &material()).unwrap();
        let spec = SpectralDecomposition::new(&k).unwrap();
        let pinv = SparsePseudoInverse::new(k, mesh.vertices()).unwrap();
        for seed in 1..4 {
            let mut f = pseudo_random(seed, 2 * mesh.num_vertices());
            pinv.rigid_modes().project_out(&mut f);
            let a = pinv.apply(&f).unwrap();
            let b = spec.pseudo_inverse_apply(&f).unwrap();
            let rel = diff_norm(&a, &b) / norm(&b);
            assert!(rel < 1e-8, "{name}: sparse vs dense differ by {rel:e}");
        }
    }
}

#[test]
fn refactor_reuses_the_symbolic_factorization_and_matches_a_fresh_solver() {
    let mesh = Shape::Disk { radius: 0.05 }
        .mesh(&MeshOptions::with_size(0.006))
        .unwrap();
    let asm = StiffnessAssembler::new(&mesh).unwrap();
    let m1 = material();
    let m2 = Material::new(2.0 * m1.young, 0.45, m1.thickness, m1.density).unwrap();
    let mut pinv = SparsePseudoInverse::new(asm.assemble(&mesh, &m1).unwrap(), mesh.vertices()).unwrap();
    let mut f = pseudo_random(7, 2 * mesh.num_vertices());
    pinv.rigid_modes().project_out(&mut f);
    let u1 = pinv.apply(&f).unwrap();
    // Doubling E alone halves the displacement.
    let m1b = Material::new(2.0 * m1.young, m1.poisson, m1.thickness, m1.density).unwrap();
    pinv.refactor(asm.assemble(&mesh, &m1b).unwrap()).unwrap();
    let u1b = pinv.apply(&f).unwrap();
    let halved: Vec<f64> = u1.iter().map(|x| 0.5 * x).collect();
    assert!(diff_norm(&u1b, &halved) < 1e-10 * norm(&halved));
    // Another ν: the refactorised solver matches a fresh one.
    pinv.refactor(asm.assemble(&mesh, &m2).unwrap()).unwrap();
    let fresh = SparsePseudoInverse::new(asm.assemble(&mesh, &m2).unwrap(), mesh.vertices()).unwrap();
    let (a, b) = (pinv.apply(&f).unwrap(), fresh.apply(&f).unwrap());
    assert!(diff_norm(&a, &b) < 1e-12 * norm(&b));
    // A matrix of another mesh is refused.
    let other = Shape::Disk { radius: 0.05 }
        .mesh(&MeshOptions::with_size(0.01))
        .unwrap();
    assert_eq!(
        pinv.refactor(assemble_stiffness(&other, &m1).unwrap())
            .unwrap_err(),
        SolveError::PatternMismatch
    );
}

#[test]
fn a_load_with_a_resultant_is_refused() {
    let mesh = Shape::Rectangle {
        width: 0.1,
        height: 0.1,
    }
    .mesh(&MeshOptions::with_size(0.02))
    .unwrap();
    let k = assemble_stiffness(&mesh, &material()).unwrap();
    let pinv = SparsePseudoInverse::new(k, mesh.vertices()).unwrap();
    let mut f = vec![0.0; 2 * mesh.num_vertices()];
    f[0] = 1.0;
    match pinv.apply(&f) {
        Err(SolveError::NotEquilibrated { force, .. }) => {
            assert!((force[0] - 1.0).abs() < 1e-12 && force[1].abs() < 1e-12);
        }
        other => panic!("expected NotEquilibrated, got {other:?}"),
    }
    let mut nan = vec![0.0; 2 * mesh.num_vertices()];
    nan[3] = f64::NAN;
    assert!(matches!(pinv.apply(&nan), Err(SolveError::NonFinite { .. })));
    assert!(matches!(
        pinv.apply(&[0.0; 3]),
        Err(SolveError::DimensionMismatch { .. })
    ));
}

#[test]
fn constraints_that_leave_a_rigid_motion_are_reported() {
    let mesh = Shape::Rectangle {
        width: 0.1,
        height: 0.1,
    }
    .mesh(&MeshOptions::with_size(0.02))
    .unwrap();
    let k = assemble_stiffness(&mesh, &material()).unwrap();
    // Fixing only x of one node leaves y-translation and rotation free.
    let err = ConstrainedSolver::new(k.clone(), &[0]).unwrap_err();
    assert!(matches!(err, SolveError::NotPositiveDefinite { .. }), "{err:?}");
    assert!(matches!(
        ConstrainedSolver::new(k, &[10_000]),
        Err(SolveError::InvalidDof { .. })
    ));
}

#[test]
fn gravity_loads_sum_to_the_weight() {
    let mesh: TriMesh2d = Shape::Ring {
        a: 0.08,
        b: 0.06,
        wall: 0.01,
    }
    .mesh(&MeshOptions::with_size(0.005))
    .unwrap();
    let m = Material::new(1e5, 0.3, 0.02, 500.0).unwrap();
    let f = gravity_loads(&mesh, &m, Vector2::new(0.0, -9.81)).unwrap();
    let fy: f64 = f.iter().skip(1).step_by(2).sum();
    let fx: f64 = f.iter().step_by(2).sum();
    let w = 500.0 * 0.02 * mesh.area() * 9.81;
    assert!((fy + w).abs() < 1e-12 * w && fx.abs() < 1e-15);
}
