//! Mesh and outline file formats.

mod common;

use std::path::Path;

use softgrasp::io::{
    self, IoError, SvgOptions, VtkField, parse_msh, parse_obj, parse_polyline, parse_svg, write_msh,
    write_vtk,
};
use softgrasp::mesh::{MeshOptions, Shape};

fn data(name: &str) -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(name),
    )
    .unwrap()
}

#[test]
fn reads_msh41_written_by_gmsh_with_points_lines_and_triangles() {
    // tests/data/plate_with_hole.geo, meshed by Gmsh 4.8 with -save_all: point (15), line (1)
    // and triangle (2) elements, 1-based node tags, $PhysicalNames and $Entities sections.
    let m = parse_msh(&data("plate_with_hole_gmsh.msh")).unwrap();
    assert_eq!(m.num_vertices(), 138);
    assert_eq!(m.num_triangles(), 223);
    assert_eq!(m.loops().len(), 2);
    assert!(m.loops()[0].is_ccw() && !m.loops()[1].is_ccw());
    assert!((m.loops()[0].length - 0.4).abs() < 1e-9);
    let hole = 2.0 * std::f64::consts::PI * 0.02;
    assert!((m.loops()[1].length - hole).abs() < 0.01 * hole);
    let exact = 0.01 - std::f64::consts::PI * 0.02f64.powi(2);
    assert!((m.area() - exact).abs() < 0.01 * exact);
}

#[test]
fn reads_msh22_written_by_gmsh() {
    let m = parse_msh(&data("square_gmsh22.msh")).unwrap();
    assert!((m.area() - 1.0).abs() < 1e-12);
    assert_eq!(m.loops().len(), 1);
    assert_eq!(m.loops()[0].len(), 16);
}

#[test]
fn msh_round_trip_preserves_the_mesh() {
    let m = Shape::Ring {
        a: 0.05,
        b: 0.04,
        wall: 0.006,
    }
    .mesh(&MeshOptions::with_size(0.004))
    .unwrap();
    let back = parse_msh(&write_msh(&m)).unwrap();
    assert_eq!(back.vertices(), m.vertices());
    assert_eq!(back.triangles(), m.triangles());
}

#[test]
fn msh_errors_name_the_problem() {
    assert!(matches!(parse_msh("hello"), Err(IoError::Parse { .. })));
    assert!(matches!(
        parse_msh("$MeshFormat\n4.1 1 8\n$EndMeshFormat\n"),
        Err(IoError::Unsupported { .. })
    ));
    assert!(matches!(
        parse_msh("$MeshFormat\n3.0 0 8\n$EndMeshFormat\n"),
        Err(IoError::Unsupported { .. })
    ));
    assert!(matches!(
        parse_msh("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n"),
        Err(IoError::Nothing { .. })
    ));
    let quad = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 4 1 4\n2 1 0 4\n1\n2\n3\n4\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n$EndNodes\n$Elements\n1 1 1 1\n2 1 3 1\n1 1 2 3 4\n$EndElements\n";
    let e = parse_msh(quad).unwrap_err();
    assert!(e.to_string().contains("quadrangle"), "{e}");
    let missing = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 3 1 3\n2 1 0 3\n1\n2\n3\n0 0 0\n1 0 0\n1 1 0\n$EndNodes\n$Elements\n1 1 1 1\n2 1 2 1\n1 1 2 9\n$EndElements\n";
    assert!(parse_msh(missing).unwrap_err().to_string().contains("node 9"));
    let truncated = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 3 1 3\n2 1 0 3\n1\n2\n";
    assert!(matches!(parse_msh(truncated), Err(IoError::Parse { .. })));
    let tilted = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 3 1 3\n2 1 0 3\n1\n2\n3\n0 0 0\n1 0 0\n1 1 1\n$EndNodes\n$Elements\n1 1 1 1\n2 1 2 1\n1 1 2 3\n$EndElements\n";
    assert!(matches!(parse_msh(tilted), Err(IoError::NotPlanar { .. })));
}

#[test]
fn reads_planar_obj_with_polygons_and_slashes() {
    let obj = "# square\nv 0 0 0.5\nv 1 0 0.5\nv 1 1 0.5\nv 0 1 0.5\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\n";
    let m = parse_obj(obj).unwrap();
    assert_eq!(m.num_triangles(), 2);
    assert!((m.area() - 1.0).abs() < 1e-12);
    // Clockwise files are flipped as a whole; negative indices are relative.
    let cw = "v 0 0 0\nv 0 1 0\nv 1 1 0\nv 1 0 0\nf -4 -3 -2\nf -4 -2 -1\n";
    assert!((parse_obj(cw).unwrap().area() - 1.0).abs() < 1e-12);
    assert!(matches!(
        parse_obj("v 0 0 0\nv 1 0 0\nv 0 0 1\nv 1 1 1\nf 1 2 3\nf 2 4 3\n"),
        Err(IoError::NotPlanar { .. })
    ));
    assert!(matches!(
        parse_obj("v 0 0 0\nf 1 2 3\n"),
        Err(IoError::Parse { .. })
    ));
    assert!(matches!(parse_obj("v 0 0 0\n"), Err(IoError::Nothing { .. })));
}

#[test]
fn reads_polyline_outlines_with_holes() {
    let txt = "# outer\n0 0\n0.1 0\n0.1 0.1\n0 0.1\n\n# hole\n0.04,0.04\n0.06,0.04\n0.06,0.06\n0.04,0.06\n";
    let o = parse_polyline(txt).unwrap();
    assert_eq!(o.loops().len(), 2);
    assert!((o.area() - (0.01 - 0.0004)).abs() < 1e-12);
    let e = parse_polyline("0 0\n1 x\n").unwrap_err();
    assert!(matches!(e, IoError::Parse { line: 2, .. }), "{e}");
    assert!(matches!(
        parse_polyline("0 0\n1 1\n0 1\n2 -1\n"),
        Err(IoError::Mesh(_))
    ));
}

#[test]
fn reads_svg_shapes_with_transforms_and_holes() {
    let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 200 200">
      <g transform="translate(10,10)">
        <path d="M 0 0 L 100 0 L 100 100 L 0 100 Z"/>
        <circle cx="50" cy="50" r="20"/>
      </g>
    </svg>"#;
    let o = parse_svg(svg, &SvgOptions::default()).unwrap();
    assert_eq!(o.loops().len(), 2);
    let exact = 0.1 * 0.1 - std::f64::consts::PI * 0.02 * 0.02;
    assert!((o.area() - exact).abs() < 1e-3 * exact, "area {}", o.area());
    // y is flipped (SVG's y points down): the translated square spans y in [-0.11, -0.01].
    let ys: Vec<f64> = o.loops()[0].iter().map(|p| p.y).collect();
    assert!(ys.iter().all(|&y| (-0.11 - 1e-12..=-0.01 + 1e-12).contains(&y)));
    let curvy = r#"<svg xmlns="http://www.w3.org/2000/svg"><ellipse cx="0" cy="0" rx="50" ry="30" transform="rotate(30)"/></svg>"#;
    let o = parse_svg(curvy, &SvgOptions::default()).unwrap();
    let exact = std::f64::consts::PI * 0.05 * 0.03;
    assert!((o.area() - exact).abs() < 1e-3 * exact);
    assert!(matches!(
        parse_svg(
            "<svg xmlns=\"http://www.w3.org/2000/svg\"/>",
            &SvgOptions::default()
        ),
        Err(IoError::Nothing { .. })
    ));
    assert!(matches!(
        parse_svg("<svg", &SvgOptions::default()),
        Err(IoError::Parse { .. })
    ));
}

#[test]
fn vtk_has_points_cells_and_fields() {
    let m = Shape::Rectangle {
        width: 1.0,
        height: 1.0,
    }
    .mesh(&MeshOptions::with_size(0.5))
    .unwrap();
    let u: Vec<f64> = (0..2 * m.num_vertices()).map(|i| i as f64).collect();
    let s = write_vtk(
        &m,
        &[VtkField::Vector2 {
            name: "displacement",
            values: &u,
        }],
    );
    assert!(s.contains(&format!("POINTS {} double", m.num_vertices())));
    assert!(s.contains(&format!("CELLS {} {}", m.num_triangles(), 4 * m.num_triangles())));
    assert!(s.contains("VECTORS displacement double"));
}

#[test]
fn files_dispatch_by_extension() {
    let dir = std::env::temp_dir().join(format!("softgrasp-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let m = Shape::Disk { radius: 0.05 }
        .mesh(&MeshOptions::with_size(0.01))
        .unwrap();
    let msh = dir.join("disk.msh");
    io::write_mesh(&msh, &m).unwrap();
    assert_eq!(
        io::load_mesh(&msh, None).unwrap().num_vertices(),
        m.num_vertices()
    );
    let poly = dir.join("tri.xy");
    std::fs::write(&poly, "0 0\n0.1 0\n0 0.1\n").unwrap();
    let meshed = io::load_mesh(&poly, Some(&MeshOptions::with_size(0.01))).unwrap();
    assert!((meshed.area() - 0.005).abs() < 1e-12);
    assert!(matches!(
        io::load_mesh(&dir.join("x.stl"), None),
        Err(IoError::UnknownFormat { .. })
    ));
    assert!(matches!(
        io::load_mesh(&dir.join("missing.msh"), None),
        Err(IoError::Io { .. })
    ));
    std::fs::remove_dir_all(&dir).ok();
}
