//! Gravity-free shape restoration (thesis Chapter 7): consistency, a column against its closed
//! form, the thesis's sphere and jelly, Anderson acceleration, Theorem 5, bad input.

use nalgebra::Point3;
use softgrasp::fem::SolidMaterial;
use softgrasp::gravity::{self, Support};
use softgrasp::mesh::{SolidShape, TetMesh3d};
use softgrasp::restore::{
    Divergence, GravityMap, RestoreError, RestoreOptions, ShapeMeasures, face_nodes, flip, restore,
};

fn sphere() -> TetMesh3d {
    SolidShape::Sphere { radius: 0.05 }.mesh(0.0165).unwrap()
}

/// The three vertices of the lowest surface triangle: the facet the sphere rests on (§7.1).
fn lowest_facet(mesh: &TetMesh3d) -> Vec<usize> {
    mesh.surface_triangles()[mesh.lowest_surface_triangle()].to_vec()
}

fn jelly() -> TetMesh3d {
    SolidShape::Frustum {
        bottom_radius: 0.031,
        top_radius: 0.025,
        height: 0.031,
    }
    .mesh(0.0055)
    .unwrap()
}

fn opts(r: f64, anderson: Option<usize>) -> RestoreOptions {
    RestoreOptions {
        r,
        anderson,
        ..Default::default()
    }
}

#[test]
fn loading_the_restored_shape_by_gravity_gives_back_the_observed_one() {
    let mesh = jelly();
    let m = SolidMaterial::jelly();
    let fixed = Support::BasePlane.nodes(mesh.vertices()).unwrap();
    let res = restore(&mesh, &m, &fixed, &opts(1.0, None), None).unwrap();
    assert!(res.converged, "{}", res.reason());
    let restored = TetMesh3d::new(res.restored.clone(), mesh.tets().to_vec()).unwrap();
    let sag = gravity::sag(&restored, &m, &Support::Nodes(fixed.clone())).unwrap();
    let landed = gravity::moved_vertices(restored.vertices(), &sag.displacement, 1.0);
    let miss: f64 = landed
        .iter()
        .zip(mesh.vertices())
        .map(|(a, b)| (a - b).norm_squared())
        .sum::<f64>()
        .sqrt();
    // The last update was below 1e-6 and the map contracts by ~0.08 per step.
    assert!(miss < 1e-6, "‖P + Δ(P) − P̃‖ = {miss:e}");
    // Restoration lifts the jelly: taller, and the supports are untouched.
    assert!(gravity::height(&res.restored) > gravity::height(mesh.vertices()));
    for &k in &fixed {
        assert_eq!(res.restored[k], mesh.vertices()[k]);
    }
}

#[test]
fn a_column_restores_to_its_closed_form_gravity_free_length() {
    // ν = 0: a column of free length L sags at the top by ρ g L² / (2E), so the observed height
    // is H = L − ρ g L² / (2E) and L = (E / ρg)(1 − √(1 − 2ρgH/E)).
    let (h, rho, e) = (0.04, 1000.0, 8.0e3);
    let observed = SolidShape::Box {
        extent: [0.02, 0.02, h],
    }
    .mesh(0.0025)
    .unwrap();
    let m = SolidMaterial::new(e, 0.0, rho).unwrap();
    let fixed = Support::BasePlane.nodes(observed.vertices()).unwrap();
    let res = restore(&observed, &m, &fixed, &opts(1.0, None), None).unwrap();
    assert!(res.converged, "{} {:?}", res.reason(), res.update_norms);
    let a = rho * gravity::G / e;
    let free = (1.0 - (1.0 - 2.0 * a * h).sqrt()) / a;
    let got = gravity::height(&res.restored);
    let sag = free - h;
    assert!(sag > 0.02 * h, "the test needs a sizeable sag ({sag})");
    // FEM error of the tip sag on this mesh is a few per cent of the sag itself.
    assert!(
        (got - free).abs() < 0.03 * sag,
        "restored {got}, closed form {free} (sag {sag})"
    );
}

#[test]
fn the_sphere_converges_with_r_one_half_and_fails_with_r_one() {
    let mesh = sphere();
    let m = SolidMaterial::sphere();
    let facet = lowest_facet(&mesh);
    let half = restore(&mesh, &m, &facet, &opts(0.5, None), None).unwrap();
    assert!(half.converged, "{}", half.reason());
    let one = restore(&mesh, &m, &facet, &opts(1.0, None), None).unwrap();
    assert!(!one.converged && one.diverged(), "{}", one.reason());
    assert!(matches!(one.divergence, Some(Divergence::NotContracting { .. })));
    // Fig. 7.2: the (7.6) bound stays above 1 for r = 1 and falls below it for r = 0.5.
    assert!(one.jacobian_ratios.iter().step_by(2).all(|&x| x > 1.0));
    assert!(half.jacobian_ratios.iter().skip(1).all(|&x| x < 1.0));
    assert_eq!(half.update_norms.len(), half.iterations);
    assert!(half.update_norms.last().unwrap() < &1e-6);
}

#[test]
fn anderson_converges_where_plain_r_one_fails_and_beats_r_one_half() {
    let mesh = sphere();
    let m = SolidMaterial::sphere();
    let facet = lowest_facet(&mesh);
    let half = restore(&mesh, &m, &facet, &opts(0.5, None), None).unwrap();
    let aa = restore(&mesh, &m, &facet, &opts(1.0, Some(5)), None).unwrap();
    assert!(aa.converged, "{}", aa.reason());
    assert!(aa.anderson_steps > 0);
    assert!(
        aa.iterations < half.iterations,
        "Anderson {} vs r = 0.5 {}",
        aa.iterations,
        half.iterations
    );
    // The same fixed point.
    let diff = aa
        .delta
        .iter()
        .zip(&half.delta)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(diff < 1e-5, "{diff:e}");
}

#[test]
fn the_jelly_converges_undamped_and_grows_as_a_column_would() {
    let mesh = jelly();
    let m = SolidMaterial::jelly();
    let fixed = Support::BasePlane.nodes(mesh.vertices()).unwrap();
    let res = restore(&mesh, &m, &fixed, &opts(1.0, None), None).unwrap();
    assert!(
        res.converged && res.iterations <= 8,
        "{} in {}",
        res.reason(),
        res.iterations
    );
    let (top, bottom) = face_nodes(mesh.vertices());
    let before = ShapeMeasures::of(&mesh, mesh.vertices(), &top, &bottom);
    let after = ShapeMeasures::of(&mesh, &res.restored, &top, &bottom);
    let growth = after.height / before.height - 1.0;
    // A column of the same height sags by ρ g H / (2E) of its height; a frustum narrowing
    // upwards carries less weight per area, with its base clamped: less, but of that size.
    let column = m.density * gravity::G * before.height / (2.0 * m.young);
    assert!(
        growth > 0.6 * column && growth < column,
        "growth {growth}, column {column}"
    );
    assert!(after.volume > before.volume);
    assert!((after.bottom_diameter - before.bottom_diameter).abs() < 1e-12);
}

#[test]
fn flipping_turns_the_object_over_onto_its_top_face() {
    let mesh = jelly();
    let flipped = flip(&mesh).unwrap();
    assert!((flipped.volume() - mesh.volume()).abs() < 1e-12 * mesh.volume());
    let (top, bottom) = face_nodes(flipped.vertices());
    let m = ShapeMeasures::of(&flipped, flipped.vertices(), &top, &bottom);
    assert!((m.top_diameter - 0.062).abs() < 1e-3, "{m:?}");
    assert!((m.bottom_diameter - 0.050).abs() < 1e-3, "{m:?}");
    assert!((m.height - 0.031).abs() < 1e-12);
    let lowest = flipped
        .vertices()
        .iter()
        .map(|p| p.z)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(lowest, 0.0);
}

/// J_β by central differences of β at Δ, on the free DOFs (columns), as a dense matrix.
fn jacobian_fd(
    map: &mut GravityMap<'_, 3, TetMesh3d>,
    delta: &[f64],
    free: &[usize],
    h: f64,
) -> Vec<Vec<f64>> {
    let mut j = vec![vec![0.0; free.len()]; free.len()];
    for (col, &d) in free.iter().enumerate() {
        let mut plus = delta.to_vec();
        let mut minus = delta.to_vec();
        plus[d] += h;
        minus[d] -= h;
        let bp = map.beta(&plus).unwrap();
        let bm = map.beta(&minus).unwrap();
        for (row, &e) in free.iter().enumerate() {
            j[row][col] = (bp[e] - bm[e]) / (2.0 * h);
        }
    }
    j
}

#[test]
fn theorem_5_on_a_small_mesh() {
    for young in [2.5e5, 5e4, 2.5e4, 1e4] {
        theorem_5_case(young);
    }
}

fn theorem_5_case(young: f64) {
    // A coarse sphere on one facet: J_β from finite differences of β.
    let mesh = SolidShape::Sphere { radius: 0.05 }.mesh(0.03).unwrap();
    assert!(mesh.num_vertices() < 120, "{}", mesh.num_vertices());
    let m = SolidMaterial {
        young,
        ..SolidMaterial::sphere()
    };
    let facet = lowest_facet(&mesh);
    let mut map = GravityMap::new(&mesh, &m, &facet).unwrap();
    let n = mesh.num_vertices();
    let free: Vec<usize> = (0..3 * n).filter(|d| !facet.contains(&(d / 3))).collect();
    let delta = map.beta(&vec![0.0; 3 * n]).unwrap();
    let j = jacobian_fd(&mut map, &delta, &free, 1e-7);
    let k = free.len();
    let s: Vec<f64> = (0..k)
        .map(|i| (0..k).filter(|&c| c != i).map(|c| j[i][c].abs()).sum())
        .collect();
    let c = (0..k).map(|i| s[i] + j[i][i]).fold(f64::NEG_INFINITY, f64::max);
    let d = (0..k)
        .filter(|&i| j[i][i] < 0.0)
        .map(|i| s[i] - j[i][i])
        .fold(f64::NEG_INFINITY, f64::max);
    let norm = |r: f64| -> f64 {
        (0..k)
            .map(|i| {
                (0..k)
                    .map(|c| {
                        let a = r * j[i][c] + if c == i { 1.0 - r } else { 0.0 };
                        a.abs()
                    })
                    .sum::<f64>()
            })
            .fold(0.0, f64::max)
    };
    let rs: Vec<f64> = (1..=20).map(|i| i as f64 / 20.0).collect();
    let norms: Vec<f64> = rs.iter().map(|&r| norm(r)).collect();
    for (&r, &nr) in rs.iter().zip(&norms) {
        // The proof's closed form: ‖J_α(r)‖∞ = max{r(c − 1) + 1, r(d + 1) − 1}.
        let formula = (r * (c - 1.0) + 1.0).max(r * (d + 1.0) - 1.0);
        assert!(
            (nr - formula).abs() < 1e-9 * formula.max(1.0),
            "r {r}: {nr} vs {formula}"
        );
    }
    // Theorem 5: a contraction at r2 is one at every r1 < r2.
    for (i2, &n2) in norms.iter().enumerate() {
        if n2 < 1.0 {
            assert!(norms[..i2].iter().all(|&n1| n1 < 1.0), "{norms:?}");
        }
    }
    // The case of the proof this mesh is in, and the behaviour it predicts.
    if c >= 1.0 {
        // Case 1: no r makes the ∞-norm a contraction; it falls toward 1 as r decreases.
        assert!(norms.iter().all(|&x| x >= 1.0 - 1e-12));
        assert!(norms.windows(2).all(|w| w[0] <= w[1] + 1e-12), "{norms:?}");
    } else if d <= c {
        // Case 2: a contraction for every r.
        assert!(norms.iter().all(|&x| x < 1.0));
    } else {
        // Case 3: a contraction for r ≤ 2/(d − c + 2); above it the norm grows with r.
        let r0 = 2.0 / (d - c + 2.0);
        for (&r, &x) in rs.iter().zip(&norms) {
            if r < r0 - 1e-9 {
                assert!(x < 1.0, "r {r} below {r0}: {x}");
            }
        }
        let above: Vec<f64> = rs
            .iter()
            .zip(&norms)
            .filter(|(r, _)| **r > r0)
            .map(|(_, x)| *x)
            .collect();
        assert!(above.windows(2).all(|w| w[0] < w[1]), "{above:?}");
    }
    eprintln!(
        "Theorem 5 mesh: {n} vertices, E = {young:e} Pa: c = {c:.3}, d = {d:.3}, ‖J_α(r)‖∞ = {:.3} at r = 0.05 … {:.3} at r = 1",
        norms[0], norms[19]
    );
}

#[test]
fn bad_input_is_refused_with_a_clear_error() {
    let mesh = jelly();
    let m = SolidMaterial::jelly();
    let fixed = Support::BasePlane.nodes(mesh.vertices()).unwrap();
    for r in [0.0, -0.5, 1.5, f64::NAN] {
        assert!(matches!(
            restore(&mesh, &m, &fixed, &opts(r, None), None),
            Err(RestoreError::Damping(_))
        ));
    }
    assert!(matches!(
        restore(&mesh, &m, &[], &opts(1.0, None), None),
        Err(RestoreError::Gravity(gravity::GravityError::NoFixedNode))
    ));
    let all: Vec<usize> = (0..mesh.num_vertices()).collect();
    assert!(matches!(
        restore(&mesh, &m, &all, &opts(1.0, None), None),
        Err(RestoreError::Gravity(gravity::GravityError::AllFixed { .. }))
    ));
    let tol = RestoreOptions {
        tol: 0.0,
        ..Default::default()
    };
    assert!(matches!(
        restore(&mesh, &m, &fixed, &tol, None),
        Err(RestoreError::Tolerance(_))
    ));
    assert!(matches!(
        restore(&mesh, &m, &fixed, &opts(1.0, Some(0)), None),
        Err(RestoreError::AndersonWindow)
    ));
    // An observed shape with an inverted element.
    let mut v = mesh.vertices().to_vec();
    let t = mesh.tets()[0];
    v[t[0]] = Point3::new(
        2.0 * v[t[1]].x - v[t[0]].x,
        2.0 * v[t[1]].y - v[t[0]].y,
        2.0 * v[t[1]].z - v[t[0]].z,
    );
    let folded = gravity::MovedMesh {
        mesh: &mesh,
        vertices: &v,
    };
    assert!(matches!(
        restore(&folded, &m, &fixed, &opts(1.0, None), None),
        Err(RestoreError::InvertedInput { .. })
    ));
    // A material so soft that the first estimate turns elements inside out: reported, not an error.
    let soft = SolidMaterial { young: 20.0, ..m };
    let res = restore(&mesh, &soft, &fixed, &opts(1.0, None), None).unwrap();
    assert!(res.diverged() && !res.converged, "{}", res.reason());
    assert!(!res.reason().is_empty());
}

#[test]
fn the_flip_table_gives_the_flipped_predictions_and_refuses_a_wrong_length() {
    use softgrasp::restore::{FlipTable, flipped_prediction};
    let mesh = jelly();
    let m = SolidMaterial::jelly();
    let fixed = Support::BasePlane.nodes(mesh.vertices()).unwrap();
    let res = restore(&mesh, &m, &fixed, &opts(1.0, None), None).unwrap();
    let t = FlipTable::new(&mesh, &res.restored, &m).unwrap();
    let (top, bottom) = face_nodes(mesh.vertices());
    assert_eq!(
        t.observed,
        ShapeMeasures::of(&mesh, mesh.vertices(), &top, &bottom)
    );
    assert_eq!(t.restored, ShapeMeasures::of(&mesh, &res.restored, &top, &bottom));
    let a = flipped_prediction(&mesh, mesh.vertices(), &m, &top, &bottom).unwrap();
    let fa = t.flipped_from_observed.as_ref().unwrap();
    assert!((fa.measures.height - a.height).abs() < 1e-12 && (fa.measures.volume - a.volume).abs() < 1e-15);
    // The settled shape is the one measured: upside down, on the table.
    assert!((softgrasp::gravity::height(&fa.vertices) - a.height).abs() < 1e-12);
    let fr = t.flipped_from_restored.as_ref().unwrap();
    assert!(fr.measures.height > fa.measures.height);
    assert!(matches!(
        FlipTable::new(&mesh, &res.restored[1..], &m),
        Err(RestoreError::DeltaLength { .. })
    ));
    // A ball's top "face" is a single node: it cannot stand on it, and says so.
    let s = sphere();
    let t = FlipTable::new(&s, s.vertices(), &SolidMaterial::sphere()).unwrap();
    assert!(t.flipped_from_observed.is_err());
}

/// The plain iteration (7.2) with r = 1 done the slow way: a fresh assembly, ordering and
/// factorization at every estimate (the reference for the reuse of one factor).
fn fresh_iterates(mesh: &TetMesh3d, m: &SolidMaterial, fixed: &[usize], count: usize) -> Vec<Vec<f64>> {
    let mut delta = vec![0.0; 3 * mesh.num_vertices()];
    let mut out = vec![delta.clone()];
    for _ in 0..count {
        let est = gravity::moved_vertices(mesh.vertices(), &delta, -1.0);
        let moved = TetMesh3d::new(est, mesh.tets().to_vec()).unwrap();
        delta = gravity::sag(&moved, m, &Support::Nodes(fixed.to_vec()))
            .unwrap()
            .displacement;
        out.push(delta.clone());
    }
    out
}

#[test]
fn reusing_one_factor_gives_the_iterates_of_fresh_factorizations() {
    let mesh = jelly();
    let m = SolidMaterial::jelly();
    let fixed = Support::BasePlane.nodes(mesh.vertices()).unwrap();
    let options = RestoreOptions {
        keep_iterates: true,
        ..opts(1.0, None)
    };
    let res = restore(&mesh, &m, &fixed, &options, None).unwrap();
    assert!(res.converged, "{}", res.reason());
    // The solves after the first went by conjugate gradients on the first factor.
    assert!(res.solves.nearby_solves > 0, "{:?}", res.solves);
    assert!(res.solves.factorizations < res.iterations, "{:?}", res.solves);
    let fresh = fresh_iterates(&mesh, &m, &fixed, res.iterations);
    for (l, (a, b)) in res.iterates.iter().zip(&fresh).enumerate() {
        let diff: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
        let size: f64 = b.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(
            diff <= 1e-9 * size.max(1e-300),
            "iterate {l}: {diff:e} against {size:e}"
        );
    }
}
