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
    // Graded: small in the leg, large deep inside the block. The leg's elements are flat after
    // coarsening (about half the leg's thickness high, up to the size long), so their size is
    // the edge of a regular tetrahedron of the same volume.
    let mut leg = Vec::new();
    let mut deep = Vec::new();
    for t in 0..m.num_tets() {
        let c = m
            .tet_points(t)
            .iter()
            .fold(nalgebra::Vector3::zeros(), |s, q| s + q.coords)
            / 4.0;
        let equivalent_edge = (6.0 * 2f64.sqrt() * m.tet_volume(t)).cbrt();
        if c.x > 0.05 {
            leg.push(equivalent_edge);
            assert!(
                longest_edge(&m, t) <= size * (1.0 + 1e-9),
                "tet {t} longer than the size"
            );
        } else if (c - nalgebra::Vector3::new(0.02, 0.02, 0.02)).abs().max() < 0.008 {
            deep.push(equivalent_edge);
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(!leg.is_empty() && !deep.is_empty());
    assert!(mean(&leg) < 0.4 * size, "leg {}", mean(&leg));
    assert!(mean(&deep) > 0.7 * size, "deep {}", mean(&deep));
    assert!(report.collapsed > 0, "{report:?}");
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

/// An angle section of two 2 mm walls, 60 mm each way, meshed by the uniform lattice at 10 mm: no
/// lattice cell falls inside it. That is a size too coarse for the wall (where, how thick,
/// which size), not an empty mesh; the graded mesher meshes it.
#[test]
fn a_uniform_lattice_that_misses_every_wall_says_the_size_is_too_coarse() {
    let mm = 1e-3;
    let section = [
        [0.0, 0.0],
        [60.0, 0.0],
        [60.0, 2.0],
        [2.0, 2.0],
        [2.0, 60.0],
        [0.0, 60.0],
    ]
    .map(|p| [p[0] * mm, p[1] * mm]);
    let s = extrusion(&section, 40.0 * mm, 3);
    match s.mesh(0.01) {
        Err(TetMeshError::SizeTooCoarse {
            thickness, suggested, ..
        }) => {
            assert!((thickness - 0.002).abs() < 1e-6, "{thickness}");
            assert!(suggested <= 0.001, "{suggested}");
        }
        other => panic!("expected SizeTooCoarse, got {other:?}"),
    }
    let (m, _) = s.mesh_graded(0.01, None).unwrap();
    assert!((m.volume() - s.volume()).abs() < 0.01 * s.volume());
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
    let gmsh: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("gmsh_volume_reference.json")).unwrap())
            .unwrap();
    // Vertices at most this many times Gmsh's at the same size: the mug's 4 mm walls at 5 mm
    // need about Gmsh's count per layer; t13's 0.45 mm walls at 4 mm keep two layers of
    // elements no flatter than the dihedral bound, which Gmsh's single layer does not.
    for (file, scale, size, ratio) in [
        ("mug_thin.stl", 1.0, 0.005, 3.3),
        ("gmsh_t13_data.stl", 1e-3, 0.004, 6.0),
    ] {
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
        assert!(rel < 0.01, "{file}: volume off by {rel}");
        let name = file.split('.').next().unwrap();
        let theirs = gmsh[name]["vertices"].as_u64().unwrap() as f64;
        let ours = m.num_vertices() as f64;
        assert!(ours <= ratio * theirs, "{file}: {ours} vertices, Gmsh {theirs}");
        let q = m.quality();
        assert!(
            q.min_dihedral_deg >= GRADED_DIHEDRAL_BOUNDS_DEG.0,
            "{file}: {q:?}"
        );
        let (lo, hi) = m.bounding_box();
        let (slo, shi) = s.bounding_box();
        assert!(
            (lo - slo).norm() < size && (hi - shi).norm() < size,
            "{file}: {lo:?} {hi:?}"
        );
    }
}

/// Graded meshing of the corpus ball (a fine triangulated sphere): the volume error against
/// the surface falls at second order in the size, coarsening included.
#[test]
fn the_balls_graded_volume_error_falls_at_second_order() {
    use softgrasp::io::{AnyMeshSource, SolidSource, read_any};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/objects/ball.ply");
    let s = match read_any(&path).unwrap() {
        AnyMeshSource::Solid(SolidSource::Surface(s)) => s,
        _ => panic!("ball.ply is not a surface"),
    };
    let (lo, hi) = s.bounding_box();
    let d = (hi - lo).max();
    let error = |size: f64| {
        let (m, _) = s.mesh_graded(size, None).unwrap();
        (m.volume() - s.volume()).abs() / s.volume()
    };
    let (coarse, fine) = (error(d / 6.0), error(d / 12.0));
    assert!(
        fine < coarse / 2.8,
        "volume error {coarse} at size d/6, {fine} at d/12"
    );
}

/// A scan-like surface — the corpus ball with five triangles removed, ten flipped and a second,
/// slightly shifted copy of a cap overlapping it — is refused as a closed surface, repaired as a
/// soup that says what was wrong, and meshed (inside by the winding number) into one valid solid
/// within 2 % of the intact ball's volume.
#[test]
fn a_scan_like_surface_meshes_by_its_winding_number() {
    use softgrasp::io::{AnyMeshSource, SolidSource, read_any};
    use softgrasp::mesh::TriangleSoup;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/objects");
    let ball = match read_any(&dir.join("ball.ply")).unwrap() {
        AnyMeshSource::Solid(SolidSource::Surface(s)) => s,
        _ => panic!("ball.ply is not a surface"),
    };
    let mut v = ball.vertices().to_vec();
    let mut t: Vec<[usize; 3]> = ball.triangles().to_vec();
    let removed: Vec<usize> = (0..5).map(|k| 100 + 397 * k).collect();
    let centroid =
        |tri: &[usize; 3], v: &[Point3<f64>]| (v[tri[0]].coords + v[tri[1]].coords + v[tri[2]].coords) / 3.0;
    let (lo, hi) = ball.bounding_box();
    let mid = nalgebra::center(&lo, &hi);
    let cap: Vec<[usize; 3]> = t
        .iter()
        .filter(|tri| centroid(tri, &v).x - mid.x > 0.02)
        .copied()
        .collect();
    let mut kept: Vec<[usize; 3]> = t
        .iter()
        .enumerate()
        .filter(|(k, _)| !removed.contains(k))
        .map(|(_, tri)| *tri)
        .collect();
    for (k, tri) in kept.iter_mut().enumerate() {
        if k % 211 == 7 {
            tri.swap(1, 2);
        }
    }
    // The overlapping copy: its own vertices, 0.2 mm along +x.
    let base = v.len();
    let shift = nalgebra::Vector3::new(2e-4, 0.0, 0.0);
    let mut copy_of = std::collections::HashMap::new();
    for tri in &cap {
        let new = tri.map(|old| {
            *copy_of.entry(old).or_insert_with(|| {
                v.push(v[old] + shift);
                v.len() - 1
            })
        });
        kept.push(new);
    }
    assert!(v.len() > base);
    t = kept;
    assert!(
        ClosedSurface::new(&v, &t).is_err(),
        "the broken ball must not pass as closed"
    );
    let soup = TriangleSoup::new(&v, &t).unwrap();
    let d = *soup.defects();
    assert_eq!(d.holes, 5 + 1, "{d:?}"); // five removed triangles and the copy's rim
    assert!(d.flipped >= 10 && d.pieces == 2, "{d:?}");
    assert!(d.to_string().contains("holes"), "{d}");
    let (m, _) = soup.mesh_graded(0.004, None).unwrap();
    let rel = (m.volume() - ball.volume()).abs() / ball.volume();
    assert!(
        rel < 0.02,
        "volume off by {rel} ({} vs {})",
        m.volume(),
        ball.volume()
    );
    let (intact, _) = ball.mesh_graded(0.004, None).unwrap();
    eprintln!(
        "scan-like ball: {} vertices (intact {}), volume {:+.3} % of the surface's; {d}",
        m.num_vertices(),
        intact.num_vertices(),
        100.0 * (m.volume() - ball.volume()) / ball.volume()
    );
}

/// From the command line: an STL with three triangles missing is refused as it was (the uniform
/// mesher needs a closed surface) and meshed with `--mesher graded`, whose JSON report says what
/// was wrong with it.
#[test]
fn the_mesh_command_repairs_an_open_surface_with_the_graded_mesher() {
    use softgrasp::io::{AnyMeshSource, SolidSource, read_any};
    use std::fmt::Write as _;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/objects");
    let ball = match read_any(&dir.join("ball.ply")).unwrap() {
        AnyMeshSource::Solid(SolidSource::Surface(s)) => s,
        _ => panic!("ball.ply is not a surface"),
    };
    let mut stl = String::from("solid open_ball\n");
    for (k, t) in ball.triangles().iter().enumerate() {
        if [10, 500, 1500].contains(&k) {
            continue;
        }
        let p = t.map(|v| ball.vertices()[v]);
        let _ = writeln!(stl, "facet normal 0 0 0\nouter loop");
        for q in p {
            let _ = writeln!(stl, "vertex {:e} {:e} {:e}", q.x, q.y, q.z);
        }
        let _ = writeln!(stl, "endloop\nendfacet");
    }
    stl.push_str("endsolid open_ball\n");
    let tmp = std::env::temp_dir().join(format!("softgrasp-graded-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let input = tmp.join("open_ball.stl");
    std::fs::write(&input, stl).unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec![
            "mesh".to_string(),
            input.display().to_string(),
            "--size".into(),
            "0.004".into(),
            "-o".into(),
            tmp.join("out.msh").display().to_string(),
            "--json".into(),
        ];
        args.extend(extra.iter().map(|s| s.to_string()));
        std::process::Command::new(env!("CARGO_BIN_EXE_softgrasp"))
            .args(&args)
            .output()
            .unwrap()
    };
    let refused = run(&[]);
    assert!(!refused.status.success());
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains("not closed"), "{err}");
    let ok = run(&["--mesher", "graded"]);
    let err = String::from_utf8_lossy(&ok.stderr);
    assert!(ok.status.success(), "{err}");
    assert!(err.contains("3 holes (9 open edges)"), "{err}");
    let json: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    let text = json.to_string();
    assert!(text.contains("\"holes\":3"), "{text}");
    let _ = std::fs::remove_dir_all(&tmp);
}
