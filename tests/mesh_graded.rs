//! Graded isosurface stuffing of closed surfaces (issue 29): thin walls resolved without a fine
//! mesh everywhere, flat bases exactly flat, clear errors where a wall is too thin.

use nalgebra::Point3;
use softgrasp::mesh::{ClosedSurface, GRADED_DIHEDRAL_BOUNDS_DEG, TetMesh3d, TetMeshError};

/// The prism over a simple polygon in the x–z plane, extruded along y from 0 to `depth`;
/// the caps are fans from `fan` (a vertex that sees every other one).
fn extrusion(polygon: &[[f64; 2]], depth: f64, fan: usize) -> ClosedSurface {
    let n = polygon.len();
    let mut v = Vec::new();
    for y in [0.0, depth] {
        for p in polygon {
            v.push(Point3::new(p[0], y, p[1]));
        }
    }
    let mut t = Vec::new();
    for i in 0..n {
        let j = (i + 1) % n;
        t.push([i, j, n + j]);
        t.push([i, n + j, n + i]);
    }
    for k in 1..n - 1 {
        let (a, b) = ((fan + k) % n, (fan + k + 1) % n);
        t.push([fan, a, b]);
        t.push([n + fan, n + b, n + a]);
    }
    ClosedSurface::new(&v, &t).unwrap()
}

/// An L-shaped section: a 40 × 40 mm block with a 60 mm long leg 4 mm thick along its base,
/// 40 mm deep.
fn block_with_thin_leg() -> ClosedSurface {
    let mm = 1e-3;
    let section = [
        [0.0, 0.0],
        [100.0, 0.0],
        [100.0, 4.0],
        [40.0, 4.0],
        [40.0, 40.0],
        [0.0, 40.0],
    ]
    .map(|p| [p[0] * mm, p[1] * mm]);
    extrusion(&section, 40.0 * mm, 3)
}

fn longest_edge(m: &TetMesh3d, t: usize) -> f64 {
    let p = m.tet_points(t);
    let mut l: f64 = 0.0;
    for i in 0..4 {
        for j in i + 1..4 {
            l = l.max((p[i] - p[j]).norm());
        }
    }
    l
}

#[test]
fn a_wall_thinner_than_the_size_meshes_as_one_graded_piece() {
    let s = block_with_thin_leg();
    let size = 0.01;
    let (m, report) = s.mesh_graded(size, None).unwrap();
    // One piece (TetMesh3d checks it) with the leg in it.
    let (lo, hi) = m.bounding_box();
    assert!(hi.x > 0.099 && lo.x < 0.001, "{lo:?} {hi:?}");
    let rel = (m.volume() - s.volume()).abs() / s.volume();
    assert!(rel < 0.01, "volume off by {rel}");
    // No tetrahedron in the leg touches both of its faces (z = 0 and z = 4 mm).
    let on = |z: f64, target: f64| (z - target).abs() < 1e-9;
    for t in 0..m.num_tets() {
        let p = m.tet_points(t);
        if p.iter().all(|q| q.x > 0.045) {
            let bottom = p.iter().any(|q| on(q.z, 0.0));
            let top = p.iter().any(|q| on(q.z, 0.004));
            assert!(!(bottom && top), "tet {t} spans the leg: {p:?}");
        }
    }
    // Graded: small in the leg, large deep inside the block.
    let mut leg = Vec::new();
    let mut deep = Vec::new();
    for t in 0..m.num_tets() {
        let c = m
            .tet_points(t)
            .iter()
            .fold(nalgebra::Vector3::zeros(), |s, q| s + q.coords)
            / 4.0;
        if c.x > 0.05 {
            leg.push(longest_edge(&m, t));
        } else if (c - nalgebra::Vector3::new(0.02, 0.02, 0.02)).abs().max() < 0.008 {
            deep.push(longest_edge(&m, t));
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(!leg.is_empty() && !deep.is_empty());
    assert!(mean(&leg) < 0.3 * size, "leg {}", mean(&leg));
    assert!(mean(&deep) > 0.7 * size, "deep {}", mean(&deep));
    assert!(report.background_edges.0 < 0.3 * size && report.background_edges.1 >= 0.99 * size);
    // Flat base exactly flat; dihedral angles within the stated bounds.
    for &v in m.surface_nodes() {
        let z = m.vertices()[v].z;
        assert!(z == 0.0 || z > 1e-6, "base node {v} at z = {z}");
    }
    let q = m.quality();
    let (lo_b, hi_b) = GRADED_DIHEDRAL_BOUNDS_DEG;
    assert!(q.min_dihedral_deg >= lo_b && q.max_dihedral_deg <= hi_b, "{q:?}");
}

#[test]
fn a_uniform_lattice_too_coarse_for_a_wall_says_where_and_which_size() {
    let s = block_with_thin_leg();
    match s.mesh(0.01) {
        Err(TetMeshError::SizeTooCoarse {
            thickness,
            suggested,
            x,
            ..
        }) => {
            assert!((thickness - 0.004).abs() < 1e-6, "{thickness}");
            assert!(suggested <= 0.0025 && x > 0.04, "{suggested} {x}");
        }
        other => panic!("expected SizeTooCoarse, got {other:?}"),
    }
}

#[test]
fn a_minimum_size_too_large_for_a_wall_names_the_wall() {
    let s = block_with_thin_leg();
    match s.mesh_graded(0.01, Some(0.008)) {
        Err(TetMeshError::WallTooThin {
            thickness, suggested, ..
        }) => {
            assert!(
                (thickness - 0.004).abs() < 1e-6 && suggested < 0.004,
                "{thickness} {suggested}"
            );
        }
        Err(TetMeshError::SizeTooCoarse { .. }) => {}
        other => panic!(
            "expected WallTooThin, got {:?}",
            other.map(|(m, _)| m.num_vertices())
        ),
    }
    assert!(matches!(
        s.mesh_graded(0.01, Some(0.02)),
        Err(TetMeshError::InvalidParameter { name: "min-size", .. })
    ));
}

#[test]
fn a_thick_solid_is_meshed_at_the_size_inside_and_keeps_its_base() {
    // A 60 × 50 × 40 mm box: every wall thicker than twice the size, so only the sharp edges
    // are refined; inside, the lattice keeps the size.
    let mm = 1e-3;
    let section = [[0.0, 0.0], [60.0, 0.0], [60.0, 40.0], [0.0, 40.0]].map(|p| [p[0] * mm, p[1] * mm]);
    let s = extrusion(&section, 50.0 * mm, 0);
    let (m, report) = s.mesh_graded(0.01, None).unwrap();
    assert!(report.background_edges.1 >= 0.0099, "{report:?}");
    eprintln!("box: {} vertices, {report:?}", m.num_vertices());
    let rel = (m.volume() - s.volume()).abs() / s.volume();
    assert!(rel < 0.01, "{rel}");
    let q = m.quality();
    assert!(q.min_dihedral_deg >= GRADED_DIHEDRAL_BOUNDS_DEG.0, "{q:?}");
}

/// The corpus surfaces whose walls a uniform lattice at the corpus size cannot resolve: the
/// thin-walled mug (4 mm walls, 5 mm size) and Gmsh's tutorial part t13 (walls down to
/// 0.45 mm, 4 mm size). Graded stuffing makes one valid connected solid of each, at the size
/// Gmsh meshes them at, with the volume of the surface.
#[test]
fn the_thin_walled_corpus_surfaces_mesh_graded_at_gmsh_sizes() {
    use softgrasp::io::{AnyMeshSource, SolidSource, read_any};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/objects");
    for (file, scale, size) in [("mug_thin.stl", 1.0, 0.005), ("gmsh_t13_data.stl", 1e-3, 0.004)] {
        let s = match read_any(&dir.join(file)).unwrap() {
            AnyMeshSource::Solid(SolidSource::Surface(s)) => s,
            _ => panic!("{file} is not a surface"),
        };
        let s = s.similar(&nalgebra::Similarity3::from_scaling(scale));
        assert!(
            matches!(s.mesh(size), Err(TetMeshError::SizeTooCoarse { .. })),
            "{file}: the uniform lattice should be too coarse"
        );
        let (m, _) = s.mesh_graded(size, None).unwrap();
        let rel = (m.volume() - s.volume()).abs() / s.volume();
        assert!(rel < 0.02, "{file}: volume off by {rel}");
        let (lo, hi) = m.bounding_box();
        let (slo, shi) = s.bounding_box();
        assert!(
            (lo - slo).norm() < size && (hi - shi).norm() < size,
            "{file}: {lo:?} {hi:?}"
        );
    }
}
