//! Every mesh and outline validation error is produced by some input.

mod common;

use common::p;
use softgrasp::mesh::{MeshError, MeshOptions, Outline, Shape, TriMesh2d, mesh_outline};

fn square() -> Vec<nalgebra::Point2<f64>> {
    vec![p(0., 0.), p(1., 0.), p(1., 1.), p(0., 1.)]
}

#[test]
fn empty() {
    assert!(matches!(
        TriMesh2d::new(vec![], vec![]),
        Err(MeshError::Empty { .. })
    ));
    assert!(matches!(
        TriMesh2d::new(square(), vec![]),
        Err(MeshError::Empty { triangles: 0, .. })
    ));
}

#[test]
fn non_finite_coordinate() {
    let mut v = square();
    v[2].x = f64::NAN;
    let e = TriMesh2d::new(v, vec![[0, 1, 2], [0, 2, 3]]).unwrap_err();
    assert!(
        matches!(e, MeshError::NonFiniteCoordinate { vertex: 2, .. }),
        "{e}"
    );
}

#[test]
fn index_out_of_range() {
    let e = TriMesh2d::new(square(), vec![[0, 1, 7]]).unwrap_err();
    assert_eq!(
        e,
        MeshError::IndexOutOfRange {
            triangle: 0,
            vertex: 7,
            count: 4
        }
    );
}

#[test]
fn unreferenced_vertex() {
    let mut v = square();
    v.push(p(5., 5.));
    let e = TriMesh2d::new(v, vec![[0, 1, 2], [0, 2, 3]]).unwrap_err();
    assert!(
        matches!(e, MeshError::UnreferencedVertex { vertex: 4, .. }),
        "{e}"
    );
}

#[test]
fn duplicate_vertex() {
    let mut v = square();
    v.push(p(1., 1.));
    let e = TriMesh2d::new(v, vec![[0, 1, 2], [0, 4, 3]]).unwrap_err();
    assert!(
        matches!(
            e,
            MeshError::DuplicateVertex {
                first: 2,
                second: 4,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn zero_area_triangle() {
    let v = vec![p(0., 0.), p(1., 0.), p(2., 0.), p(1., 1.)];
    let e = TriMesh2d::new(v.clone(), vec![[0, 1, 2]]).unwrap_err();
    assert!(
        matches!(e, MeshError::ZeroAreaTriangle { triangle: 0, .. }),
        "{e}"
    );
    let e = TriMesh2d::new(v, vec![[0, 1, 1]]).unwrap_err();
    assert!(matches!(e, MeshError::ZeroAreaTriangle { .. }), "{e}");
}

#[test]
fn inverted_triangle() {
    let e = TriMesh2d::new(square(), vec![[0, 1, 2], [0, 3, 2]]).unwrap_err();
    assert!(
        matches!(e, MeshError::InvertedTriangle { triangle: 1, .. }),
        "{e}"
    );
    // All clockwise is a file convention that from_raw fixes; mixed is still an error.
    assert!(TriMesh2d::from_raw(square(), vec![[0, 2, 1], [0, 3, 2]]).is_ok());
    assert!(matches!(
        TriMesh2d::from_raw(square(), vec![[0, 1, 2], [0, 3, 2]]),
        Err(MeshError::InvertedTriangle { .. })
    ));
}

#[test]
fn non_manifold_edge() {
    let v = vec![p(0., 0.), p(1., 0.), p(0.5, 1.), p(0.5, -1.), p(0.4, 2.)];
    let e = TriMesh2d::new(v, vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]]).unwrap_err();
    assert!(matches!(e, MeshError::NonManifoldEdge { a: 0, b: 1, .. }), "{e}");
}

#[test]
fn non_manifold_vertex() {
    let v = vec![p(0., 0.), p(1., 0.), p(0., 1.), p(-1., 0.), p(0., -1.)];
    let e = TriMesh2d::new(v, vec![[0, 1, 2], [0, 3, 4]]).unwrap_err();
    assert!(matches!(e, MeshError::NonManifoldVertex { vertex: 0, .. }), "{e}");
}

#[test]
fn disconnected() {
    let v = vec![p(0., 0.), p(1., 0.), p(0., 1.), p(5., 0.), p(6., 0.), p(5., 1.)];
    let e = TriMesh2d::new(v, vec![[0, 1, 2], [3, 4, 5]]).unwrap_err();
    assert_eq!(e, MeshError::Disconnected { components: 2 });
}

#[test]
fn self_intersecting_mesh_boundary() {
    // A fan of seven 60° triangles around one vertex: the seventh overlaps the first.
    let mut v = vec![p(0., 0.)];
    for k in 0..8 {
        let a = (60.0 * k as f64).to_radians();
        let r = 1.0 + 0.1 * k as f64;
        v.push(p(r * a.cos(), r * a.sin()));
    }
    let tris: Vec<[usize; 3]> = (1..8).map(|k| [0, k, k + 1]).collect();
    let e = TriMesh2d::new(v, tris).unwrap_err();
    assert!(matches!(e, MeshError::SelfIntersecting { .. }), "{e}");
}

#[test]
fn self_intersecting_outline() {
    let bow = vec![p(0., 0.), p(1., 1.), p(1., 0.), p(0., 1.)];
    assert!(matches!(
        Outline::new(vec![bow]),
        Err(MeshError::SelfIntersecting { .. })
    ));
    // A hole touching the outer boundary.
    let hole = vec![p(1., 0.5), p(0.5, 0.4), p(0.5, 0.6)];
    assert!(matches!(
        Outline::new(vec![square(), hole]),
        Err(MeshError::SelfIntersecting { .. })
    ));
}

#[test]
fn outline_too_short_zero_area_hole_outside_nested_hole() {
    assert!(matches!(
        Outline::new(vec![]),
        Err(MeshError::OutlineTooShort { .. })
    ));
    assert!(matches!(
        Outline::new(vec![vec![p(0., 0.), p(1., 0.), p(1., 0.), p(0., 0.)]]),
        Err(MeshError::OutlineTooShort {
            loop_index: 0,
            points: 2
        })
    ));
    assert!(matches!(
        Outline::new(vec![vec![p(0., 0.), p(1., 0.), p(2., 0.)]]),
        Err(MeshError::OutlineZeroArea { loop_index: 0 })
    ));
    let far = vec![p(5., 5.), p(6., 5.), p(6., 6.)];
    assert!(matches!(
        Outline::new(vec![square(), far]),
        Err(MeshError::HoleOutside { hole: 0, .. })
    ));
    let h1 = vec![p(0.1, 0.1), p(0.9, 0.1), p(0.9, 0.9), p(0.1, 0.9)];
    let h2 = vec![p(0.4, 0.4), p(0.6, 0.4), p(0.6, 0.6)];
    assert!(matches!(
        Outline::new(vec![square(), h1, h2]),
        Err(MeshError::NestedHole { .. })
    ));
    let mut nan = square();
    nan[1].y = f64::INFINITY;
    assert!(matches!(
        Outline::new(vec![nan]),
        Err(MeshError::NonFiniteCoordinate { .. })
    ));
}

#[test]
fn invalid_parameters() {
    let o = Outline::new(vec![square()]).unwrap();
    for bad in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            mesh_outline(&o, &MeshOptions::with_size(bad)),
            Err(MeshError::InvalidParameter { name: "size", .. })
        ));
    }
    let opts = MeshOptions {
        min_angle_deg: 45.0,
        ..MeshOptions::with_size(0.1)
    };
    assert!(matches!(
        mesh_outline(&o, &opts),
        Err(MeshError::InvalidParameter {
            name: "min_angle_deg",
            ..
        })
    ));
    assert!(matches!(
        mesh_outline(&o, &MeshOptions::with_size(1e-6)),
        Err(MeshError::InvalidParameter { name: "size", .. })
    ));
    assert!(matches!(
        Shape::Ring {
            a: 0.05,
            b: 0.01,
            wall: 0.01
        }
        .outline(0.001),
        Err(MeshError::InvalidParameter { name: "wall", .. })
    ));
    assert!(matches!(
        Shape::Disk { radius: -1.0 }.outline(0.1),
        Err(MeshError::InvalidParameter { name: "radius", .. })
    ));
}

#[test]
fn triangulation_failure_is_an_error_not_a_panic() {
    // Coordinates beyond what the triangulator accepts (spade's limit is 2^201 ≈ 3.2e60).
    let big = 1e61;
    let o = Outline::new(vec![vec![p(0., 0.), p(big, 0.), p(big, big), p(0., big)]]).unwrap();
    let e = mesh_outline(&o, &MeshOptions::with_size(big / 10.0)).unwrap_err();
    assert!(matches!(e, MeshError::Triangulation(_)), "{e}");
}

#[test]
fn generated_meshes_are_valid_and_ordered() {
    for shape in [
        Shape::Rectangle {
            width: 0.1,
            height: 0.1,
        },
        Shape::RoundedRectangle {
            width: 0.1,
            height: 0.06,
            radius: 0.01,
        },
        Shape::Disk { radius: 0.05 },
        Shape::Ellipse { a: 0.08, b: 0.05 },
        Shape::Ring {
            a: 0.082,
            b: 0.059,
            wall: 0.004,
        },
        Shape::Lobed {
            radius: 0.05,
            amplitude: 0.18,
            lobes: 3,
        },
    ] {
        let m = shape.mesh(&MeshOptions::with_size(0.004)).unwrap();
        let q = m.quality();
        assert!(q.min_angle_deg > 20.0, "{shape:?}: min angle {}", q.min_angle_deg);
        assert!(m.loops()[0].is_ccw());
        for h in &m.loops()[1..] {
            assert!(!h.is_ccw());
        }
        // Arc length is increasing and closes at the loop length.
        for l in m.loops() {
            assert!(l.arc_length.windows(2).all(|w| w[1] > w[0]));
            assert!(l.length > *l.arc_length.last().unwrap());
        }
    }
}
