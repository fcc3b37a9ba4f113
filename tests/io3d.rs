//! 3D files: tetrahedral meshes and closed surfaces written by real tools (Gmsh 4.15 and
//! meshio 5.3, see tests/data/3d/make_3d.py), dimension dispatch, round trips, and corrupt
//! headers.

use std::path::{Path, PathBuf};

use nalgebra::Point3;
use softgrasp::io::{
    self, AnyMesh, IoError, VtuField, parse_medit, parse_msh, parse_tet_msh, parse_tetgen, read_ply_surface,
    read_stl_surface, write_tet_msh, write_vtu,
};
use softgrasp::mesh::{ClosedSurface, STUFFING_DIHEDRAL_BOUNDS_DEG, SolidShape, TetMesh3d, TetMeshError};

fn path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/3d")
        .join(name)
}

fn bytes(name: &str) -> Vec<u8> {
    std::fs::read(path(name)).unwrap()
}

fn text(name: &str) -> String {
    std::fs::read_to_string(path(name)).unwrap()
}

fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
}

fn assert_same_mesh(a: &TetMesh3d, b: &TetMesh3d, tol: f64) {
    assert_eq!(a.num_vertices(), b.num_vertices());
    assert_eq!(a.tets(), b.tets());
    for (p, q) in a.vertices().iter().zip(b.vertices()) {
        assert!((p - q).norm() <= tol, "{p:?} vs {q:?}");
    }
}

#[test]
fn reads_gmsh_sphere_in_msh41_ascii_and_binary_msh22_and_medit() {
    // Gmsh's own sphere of radius 0.05 m at size R/5: 661 nodes, 2694 tetrahedra, 1.37 %
    // short of 4/3 π R³ (its file also has point, line and triangle elements).
    let a = parse_tet_msh(&bytes("sphere_gmsh41.msh")).unwrap();
    assert_eq!((a.num_vertices(), a.num_tets()), (661, 2694));
    let rel = (a.volume() - sphere_volume(0.05)) / sphere_volume(0.05);
    assert!((-0.0145..-0.013).contains(&rel), "{rel}");
    let b = parse_tet_msh(&bytes("sphere_gmsh41_binary.msh")).unwrap();
    assert_same_mesh(&a, &b, 1e-16);
    let c = parse_tet_msh(&bytes("sphere_gmsh22.msh")).unwrap();
    assert_same_mesh(&a, &c, 1e-15); // 2.2 and MEDIT: 14 digits
    let d = parse_medit(&text("sphere_gmsh.mesh")).unwrap();
    assert_same_mesh(&a, &d, 1e-15);
    assert!(a.bounding_box().0.z.abs() < 1e-12);
}

#[test]
fn reads_gmsh_physical_group_files_with_scattered_node_tags() {
    for name in ["box_gmsh41_physical.msh", "box_gmsh41_physical_binary.msh"] {
        let m = parse_tet_msh(&bytes(name)).unwrap();
        assert!((m.volume() - 0.04 * 0.03 * 0.02).abs() < 1e-15, "{name}");
        let (lo, hi) = m.bounding_box();
        assert!((lo - Point3::new(-0.02, -0.015, 0.0)).norm() < 1e-15, "{name}");
        assert!((hi - Point3::new(0.02, 0.015, 0.02)).norm() < 1e-15, "{name}");
    }
}

#[test]
fn reads_tetgen_written_by_meshio_as_the_same_mesh_as_gmsh_wrote() {
    let g = parse_tet_msh(&bytes("cylinder_gmsh41.msh")).unwrap();
    let t = parse_tetgen(&text("cylinder_meshio.node"), &text("cylinder_meshio.ele")).unwrap();
    assert_eq!((t.num_vertices(), t.num_tets()), (g.num_vertices(), g.num_tets()));
    assert!((t.volume() - g.volume()).abs() < 1e-15);
    // Through the dispatcher, by either file of the pair.
    for name in ["cylinder_meshio.node", "cylinder_meshio.ele"] {
        let m = io::load_tet_mesh(&path(name), None).unwrap();
        assert_eq!(m.num_tets(), g.num_tets());
    }
}

#[test]
fn reads_closed_surfaces_from_stl_obj_ply_and_msh_and_meshes_them() {
    let torus = 2.0 * std::f64::consts::PI.powi(2) * 0.04 * 0.015f64.powi(2);
    let ascii = read_stl_surface(&bytes("torus_gmsh_ascii.stl")).unwrap();
    let binary = read_stl_surface(&bytes("torus_gmsh_binary.stl")).unwrap();
    assert_eq!(ascii.1, binary.1);
    let s = ClosedSurface::new(&ascii.0, &ascii.1).unwrap();
    // Gmsh's surface at size 0.008 is 3.3 % short of the torus.
    let rel = (s.volume() - torus) / torus;
    assert!((-0.04..0.0).contains(&rel), "{rel}");
    let m = s.mesh(0.003).unwrap();
    let q = m.quality();
    let (lo, hi) = STUFFING_DIHEDRAL_BOUNDS_DEG;
    assert!(q.min_dihedral_deg >= lo && q.max_dihedral_deg <= hi, "{q:?}");
    assert!(((m.volume() - s.volume()) / s.volume()).abs() < 0.02);
    // The same surface as a triangle-only MSH in space: read as a solid and meshed.
    let from_msh = io::load_tet_mesh(&path("torus_surface_gmsh.msh"), Some(0.003)).unwrap();
    assert!(((from_msh.volume() - m.volume()) / m.volume()).abs() < 0.01);
    // The cylinder's surface through meshio: OBJ, ASCII and binary PLY (with the unused
    // interior nodes of the volume mesh, which are dropped).
    let g = parse_tet_msh(&bytes("cylinder_gmsh41.msh")).unwrap();
    let obj = io::parse_obj_surface(&text("cylinder_surface_meshio.obj")).unwrap();
    let pa = read_ply_surface(&bytes("cylinder_surface_meshio_ascii.ply")).unwrap();
    let pb = read_ply_surface(&bytes("cylinder_surface_meshio_binary.ply")).unwrap();
    assert_eq!(obj.1, pa.1);
    assert_eq!(pa.1, pb.1);
    for (v, t) in [obj, pa, pb] {
        let s = ClosedSurface::new(&v, &t).unwrap();
        assert!((s.volume() - g.volume()).abs() < 1e-12 * g.volume());
        assert_eq!(s.vertices().len(), g.surface_nodes().len());
    }
    let m = io::load_tet_mesh(&path("cylinder_surface_meshio_binary.ply"), Some(0.004)).unwrap();
    assert_eq!(m.bounding_box().0.z, 0.0, "flat base kept in its plane");
}

#[test]
fn load_any_decides_the_dimension_from_the_data() {
    let d2 = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/plate_with_hole_gmsh.msh");
    assert!(matches!(io::load_any(&d2, None).unwrap(), AnyMesh::Planar(_)));
    for name in [
        "sphere_gmsh41.msh",
        "sphere_gmsh.mesh",
        "torus_surface_gmsh.msh",
        "torus_gmsh_binary.stl",
        "cylinder_surface_meshio.obj",
        "cylinder_surface_meshio_ascii.ply",
        "cylinder_meshio.ele",
    ] {
        let m = io::load_any(&path(name), Some(0.006)).unwrap();
        assert_eq!(m.dimension(), 3, "{name}");
    }
    let dir = std::env::temp_dir().join(format!("softgrasp-io3d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let planar = dir.join("square.obj");
    std::fs::write(&planar, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
    assert!(matches!(io::load_any(&planar, None).unwrap(), AnyMesh::Planar(_)));
    assert!(matches!(
        io::load_tet_mesh(&planar, None),
        Err(IoError::Nothing { .. })
    ));
    assert!(matches!(
        io::load_any(&dir.join("x.vtu"), None),
        Err(IoError::UnknownFormat { .. })
    ));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn msh_round_trip_is_identical() {
    for m in [
        SolidShape::Sphere { radius: 0.05 }.mesh(0.01).unwrap(),
        parse_tet_msh(&bytes("sphere_gmsh41.msh")).unwrap(),
    ] {
        let back = parse_tet_msh(write_tet_msh(&m).as_bytes()).unwrap();
        assert_eq!(back.vertices(), m.vertices());
        assert_eq!(back.tets(), m.tets());
        assert_eq!(back.surface_triangles(), m.surface_triangles());
    }
    // Through files, by extension.
    let dir = std::env::temp_dir().join(format!("softgrasp-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let m = SolidShape::Torus {
        radius: 0.04,
        tube: 0.015,
    }
    .mesh(0.006)
    .unwrap();
    let f = dir.join("torus.msh");
    io::write_tet_mesh(&f, &m).unwrap();
    let back = io::load_tet_mesh(&f, None).unwrap();
    assert_eq!(back.vertices(), m.vertices());
    assert_eq!(back.tets(), m.tets());
    assert!(matches!(
        io::write_tet_mesh(&dir.join("torus.stl"), &m),
        Err(IoError::UnknownFormat { .. })
    ));
    std::fs::remove_dir_all(&dir).ok();
}

/// The data of a VTU file as a VTK reader sees it: (name, components, values) per array.
fn vtu_arrays(xml: &str) -> Vec<(String, String, usize, Vec<f64>)> {
    let doc = roxmltree::Document::parse(xml).unwrap();
    let root = doc.root_element();
    assert_eq!(root.attribute("type"), Some("UnstructuredGrid"));
    doc.descendants()
        .filter(|n| n.has_tag_name("DataArray"))
        .map(|n| {
            let parent = n.parent_element().unwrap().tag_name().name().to_string();
            let name = n.attribute("Name").unwrap_or("").to_string();
            let comps = n
                .attribute("NumberOfComponents")
                .map_or(1, |c| c.parse().unwrap());
            assert_eq!(n.attribute("format"), Some("ascii"));
            let values = n
                .text()
                .unwrap_or("")
                .split_whitespace()
                .map(|t| t.parse::<f64>().unwrap())
                .collect();
            (parent, name, comps, values)
        })
        .collect()
}

#[test]
fn vtu_holds_points_tets_and_fields_exactly() {
    let m = SolidShape::Frustum {
        bottom_radius: 0.031,
        top_radius: 0.025,
        height: 0.031,
    }
    .mesh(0.008)
    .unwrap();
    let disp: Vec<f64> = m
        .vertices()
        .iter()
        .flat_map(|p| [0.1 * p.x, -0.2 * p.y, p.z * p.z])
        .collect();
    let energy: Vec<f64> = (0..m.num_tets()).map(|t| m.tet_volume(t)).collect();
    let xml = write_vtu(
        &m,
        &[VtuField::Vector {
            name: "displacement",
            values: &disp,
        }],
        &[VtuField::Scalar {
            name: "strain_energy_density",
            values: &energy,
        }],
    );
    let arrays = vtu_arrays(&xml);
    let find = |n: &str| arrays.iter().find(|a| a.1 == n).unwrap();
    let pts = find("Points");
    assert_eq!(pts.2, 3);
    let coords: Vec<f64> = m.vertices().iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    assert_eq!(pts.3, coords);
    let conn: Vec<f64> = m.tets().iter().flatten().map(|&v| v as f64).collect();
    let c = find("connectivity");
    assert_eq!(c.2, 1, "VTK reads connectivity only as a one-component array");
    assert_eq!(c.3, conn);
    assert_eq!(find("offsets").3.last().copied(), Some(4.0 * m.num_tets() as f64));
    assert!(find("types").3.iter().all(|&t| t == 10.0));
    let d = find("displacement");
    assert_eq!((d.0.as_str(), d.2), ("PointData", 3));
    assert_eq!(d.3, disp);
    let e = find("strain_energy_density");
    assert_eq!((e.0.as_str(), e.2), ("CellData", 1));
    assert_eq!(e.3, energy);
}

#[test]
fn corrupt_counts_are_clean_errors() {
    // Binary MSH with its node block count patched to 2^60: refused before allocating.
    let mut b = bytes("sphere_gmsh41_binary.msh");
    let at = b.windows(7).position(|w| w == b"$Nodes\n").unwrap() + 7;
    b[at..at + 8].copy_from_slice(&(1u64 << 60).to_le_bytes());
    assert!(matches!(parse_tet_msh(&b), Err(IoError::Parse { .. })));
    // The first node block's node count patched likewise, and the file cut short.
    let mut b = bytes("sphere_gmsh41_binary.msh");
    let block = at + 32;
    b[block + 12..block + 20].copy_from_slice(&u64::MAX.to_le_bytes());
    let e = parse_tet_msh(&b).unwrap_err();
    assert!(e.to_string().contains("past the end"), "{e}");
    let b = bytes("sphere_gmsh41_binary.msh");
    assert!(matches!(
        parse_tet_msh(&b[..b.len() / 2]),
        Err(IoError::Parse { .. })
    ));
    // ASCII counts larger than the data.
    let huge = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 99999999999 1 99999999999\n3 1 0 99999999999\n1\n$EndNodes\n";
    assert!(matches!(
        parse_tet_msh(huge.as_bytes()),
        Err(IoError::Parse { .. })
    ));
    let medit = "MeshVersionFormatted 2\nDimension 3\nVertices\n99999999999999\n0 0 0 1\nEnd\n";
    let e = parse_medit(medit).unwrap_err();
    assert!(e.to_string().contains("entries announced"), "{e}");
    let e = parse_tetgen("18446744073709551615 3 0 0\n0 0 0 0\n", "1 4 0\n0 0 0 0 0\n").unwrap_err();
    assert!(e.to_string().contains("announced"), "{e}");
    let stl = bytes("torus_gmsh_binary.stl");
    assert!(matches!(
        read_stl_surface(&stl[..stl.len() - 20]),
        Err(IoError::Parse { .. })
    ));
    let mut ply = bytes("cylinder_surface_meshio_binary.ply");
    let header_end = ply.windows(10).position(|w| w == b"end_header").unwrap();
    let head = String::from_utf8(ply[..header_end].to_vec())
        .unwrap()
        .replace("face 640", "face 9999999999");
    ply.splice(..header_end, head.into_bytes());
    assert!(read_ply_surface(&ply).is_err());
}

#[test]
fn validation_errors_come_through_from_files() {
    let msh = |nodes: &str, tets: &str, n: usize, t: usize| {
        format!(
            "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 {n} 1 {n}\n3 1 0 {n}\n{}\n{nodes}$EndNodes\n$Elements\n1 {t} 1 {t}\n3 1 4 {t}\n{tets}$EndElements\n",
            (1..=n).map(|i| i.to_string()).collect::<Vec<_>>().join("\n")
        )
    };
    let two_apart = msh(
        "0 0 0\n1 0 0\n0 1 0\n0 0 1\n5 0 0\n6 0 0\n5 1 0\n5 0 1\n",
        "1 1 2 3 4\n2 5 6 7 8\n",
        8,
        2,
    );
    assert!(matches!(
        parse_tet_msh(two_apart.as_bytes()),
        Err(IoError::TetMesh(TetMeshError::Disconnected { components: 2 }))
    ));
    let flat = msh("0 0 0\n1 0 0\n0 1 0\n1 1 0\n", "1 1 2 3 4\n", 4, 1);
    assert!(matches!(
        parse_tet_msh(flat.as_bytes()),
        Err(IoError::TetMesh(TetMeshError::ZeroVolumeTet { .. }))
    ));
    let missing = msh("0 0 0\n1 0 0\n0 1 0\n0 0 1\n", "1 1 2 3 9\n", 4, 1);
    assert!(
        parse_tet_msh(missing.as_bytes())
            .unwrap_err()
            .to_string()
            .contains("node 9")
    );
    let dup = "MeshVersionFormatted 2\nDimension 3\nVertices\n5\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\n1 0 0 0\nTetrahedra\n2\n1 2 3 4 0\n5 3 4 1 0\nEnd\n";
    assert!(matches!(
        parse_medit(dup),
        Err(IoError::TetMesh(TetMeshError::DuplicateVertex {
            first: 1,
            second: 4,
            ..
        }))
    ));
    // Tetrahedra given to the 2D reader, and hexahedra to either.
    let e = parse_msh(&text("sphere_gmsh41.msh")).unwrap_err();
    assert!(e.to_string().contains("tetrahedron"), "{e}");
    let hex = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n1\n1 0 0 0\n$EndNodes\n$Elements\n1\n1 5 0 1 1 1 1 1 1 1 1\n$EndElements\n";
    let e = parse_tet_msh(hex.as_bytes()).unwrap_err();
    assert!(e.to_string().contains("hexahedron"), "{e}");
    // An open surface from an STL.
    let open = "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid x\n";
    let (v, t) = read_stl_surface(open.as_bytes()).unwrap();
    assert!(matches!(
        ClosedSurface::new(&v, &t),
        Err(TetMeshError::SurfaceNotClosed { .. })
    ));
}
