//! Tetrahedral meshes: validation (every error produced by some input), the boundary
//! surface, quality, and the built-in solid meshers.

use nalgebra::Point3;
use softgrasp::mesh::{SolidShape, TetMesh3d, TetMeshError};

fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
    Point3::new(x, y, z)
}

/// Corner tetrahedron plus a second one glued to its slanted face.
fn two_tets() -> (Vec<Point3<f64>>, Vec<[usize; 4]>) {
    (
        vec![
            p(0., 0., 0.),
            p(1., 0., 0.),
            p(0., 1., 0.),
            p(0., 0., 1.),
            p(1., 1., 1.),
        ],
        vec![[0, 1, 2, 3], [1, 2, 3, 4]],
    )
}

/// Checks the invariants every valid mesh has: positive tets, outward closed surface whose
/// enclosed volume (divergence theorem) equals the tet volume, sorted surface nodes.
pub fn assert_consistent(m: &TetMesh3d) {
    for t in 0..m.num_tets() {
        assert!(m.tet_volume(t) > 0.0, "tet {t} not positive");
    }
    let mut enclosed = 0.0;
    for tri in m.surface_triangles() {
        let [a, b, c] = tri.map(|v| m.vertices()[v].coords);
        enclosed += a.dot(&b.cross(&c)) / 6.0;
    }
    let v = m.volume();
    assert!(
        (enclosed - v).abs() <= 1e-9 * v.abs(),
        "surface encloses {enclosed}, tets {v}"
    );
    assert!(m.surface_nodes().windows(2).all(|w| w[0] < w[1]));
    for &s in m.surface_nodes() {
        assert!(m.is_surface_node(s));
    }
    // Euler characteristic of a closed surface of genus g: V − E + F = 2 − 2g (≤ 2).
    let chi =
        m.surface_nodes().len() as i64 - m.surface_edges().len() as i64 + m.surface_triangles().len() as i64;
    assert!(chi <= 2 && chi % 2 == 0, "Euler characteristic {chi}");
}

#[test]
fn glued_tets_orient_and_share_their_face() {
    let (v, mut t) = two_tets();
    t[1] = [1, 3, 2, 4]; // negative orientation: re-ordered
    let m = TetMesh3d::new(v, t).unwrap();
    assert_consistent(&m);
    assert_eq!(m.surface_triangles().len(), 6);
    assert_eq!(m.surface_nodes(), &[0, 1, 2, 3, 4]);
    assert_eq!(m.surface_edges().len(), 9);
    assert!((m.volume() - (1.0 / 6.0 + 1.0 / 3.0)).abs() < 1e-14);
    let (lo, hi) = m.bounding_box();
    assert_eq!((lo, hi), (p(0., 0., 0.), p(1., 1., 1.)));
}

#[test]
fn empty() {
    assert!(matches!(
        TetMesh3d::new(vec![], vec![]),
        Err(TetMeshError::Empty { .. })
    ));
    let (v, _) = two_tets();
    assert!(matches!(
        TetMesh3d::new(v, vec![]),
        Err(TetMeshError::Empty { elements: 0, .. })
    ));
}

#[test]
fn non_finite_coordinate() {
    let (mut v, t) = two_tets();
    v[3].z = f64::INFINITY;
    let e = TetMesh3d::new(v, t).unwrap_err();
    assert!(
        matches!(e, TetMeshError::NonFiniteCoordinate { vertex: 3, .. }),
        "{e}"
    );
}

#[test]
fn index_out_of_range() {
    let (v, _) = two_tets();
    let e = TetMesh3d::new(v.clone(), vec![[0, 1, 2, 9]]).unwrap_err();
    assert_eq!(
        e,
        TetMeshError::IndexOutOfRange {
            element: 0,
            vertex: 9,
            count: 5
        }
    );
    assert!(matches!(
        TetMesh3d::from_raw(v, vec![[0, 1, 2, 9]]),
        Err(TetMeshError::IndexOutOfRange { vertex: 9, .. })
    ));
}

#[test]
fn unreferenced_vertex_is_an_error_but_from_raw_drops_it() {
    let (mut v, t) = two_tets();
    v.push(p(5., 5., 5.));
    let e = TetMesh3d::new(v.clone(), t.clone()).unwrap_err();
    assert!(
        matches!(e, TetMeshError::UnreferencedVertex { vertex: 5, .. }),
        "{e}"
    );
    let m = TetMesh3d::from_raw(v, t).unwrap();
    assert_eq!(m.num_vertices(), 5);
}

#[test]
fn duplicate_vertex() {
    let (mut v, mut t) = two_tets();
    v.push(p(1., 0., 0.));
    t[1][0] = 5;
    let e = TetMesh3d::new(v, t).unwrap_err();
    assert!(
        matches!(
            e,
            TetMeshError::DuplicateVertex {
                first: 1,
                second: 5,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn zero_volume_tet() {
    let (mut v, t) = two_tets();
    v[4] = p(0.5, 0.5, 0.0) + (p(0., 0., 1.) - p(0.5, 0.5, 0.)) * 0.5; // in the plane of 1 2 3
    let e = TetMesh3d::new(v.clone(), t).unwrap_err();
    assert!(matches!(e, TetMeshError::ZeroVolumeTet { tet: 1, .. }), "{e}");
    let e = TetMesh3d::new(v, vec![[0, 1, 2, 2]]).unwrap_err();
    assert!(matches!(e, TetMeshError::ZeroVolumeTet { tet: 0, .. }), "{e}");
}

#[test]
fn overlapping_tets_make_a_non_manifold_face() {
    let (mut v, t) = two_tets();
    v[4] = p(0.2, 0.2, 0.5); // on the same side of face 1 2 3 as vertex 0
    let e = TetMesh3d::new(v, t).unwrap_err();
    assert!(
        matches!(
            e,
            TetMeshError::NonManifoldFace {
                face: [1, 2, 3],
                count: 2,
                ..
            }
        ),
        "{e}"
    );
    // Three tets on one face.
    let v = vec![
        p(0., 0., 0.),
        p(1., 0., 0.),
        p(0., 1., 0.),
        p(0., 0., 1.),
        p(0., 0., -1.),
        p(0.3, 0.3, 2.),
    ];
    let e = TetMesh3d::new(v, vec![[0, 1, 2, 3], [0, 1, 2, 4], [0, 1, 2, 5]]).unwrap_err();
    assert!(matches!(e, TetMeshError::NonManifoldFace { count: 3, .. }), "{e}");
}

#[test]
fn tets_sharing_only_an_edge_or_a_vertex_are_not_manifold() {
    let v = vec![
        p(0., 0., 0.),
        p(1., 0., 0.),
        p(0., 1., 0.),
        p(0., 0., 1.),
        p(0., -1., 0.),
        p(0., 0., -1.),
        p(-1., 0., 0.),
    ];
    // Tets 0 1 2 3 and 0 1 4 5 share the edge 0–1 only.
    let e = TetMesh3d::new(v[..6].to_vec(), vec![[0, 1, 2, 3], [0, 1, 4, 5]]).unwrap_err();
    assert!(
        matches!(e, TetMeshError::NonManifoldEdge { a: 0, b: 1, count: 4 }),
        "{e}"
    );
    // Tets 0 1 2 3 and 0 4 5 6 share the vertex 0 only.
    let e = TetMesh3d::new(v, vec![[0, 1, 2, 3], [0, 4, 5, 6]]).unwrap_err();
    assert!(
        matches!(
            e,
            TetMeshError::NonManifoldVertex {
                vertex: 0,
                fans: 2,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn disconnected_pieces() {
    let mut v: Vec<Point3<f64>> = two_tets().0[..4].to_vec();
    v.extend(
        v.clone()
            .iter()
            .map(|q| q + nalgebra::Vector3::new(3.0, 0.0, 0.0)),
    );
    let e = TetMesh3d::new(v, vec![[0, 1, 2, 3], [4, 5, 6, 7]]).unwrap_err();
    assert_eq!(e, TetMeshError::Disconnected { components: 2 });
}

#[test]
fn box_mesh_is_valid_flat_and_resting_on_the_table() {
    let extent = [0.1, 0.06, 0.04];
    let m = SolidShape::Box { extent }.mesh(0.01).unwrap();
    assert_consistent(&m);
    assert!((m.volume() - 0.1 * 0.06 * 0.04).abs() < 1e-15);
    let (lo, hi) = m.bounding_box();
    assert_eq!(lo, p(-0.05, -0.03, 0.0));
    assert_eq!(hi, p(0.05, 0.03, 0.04));
    // Every surface vertex lies exactly on one of the six planes.
    for &s in m.surface_nodes() {
        let q = m.vertices()[s];
        let on = [
            q.x == lo.x,
            q.x == hi.x,
            q.y == lo.y,
            q.y == hi.y,
            q.z == 0.0,
            q.z == hi.z,
        ];
        assert!(on.iter().any(|&b| b), "{q:?} off the faces");
    }
    assert_eq!(m.num_vertices(), 11 * 7 * 5);
    let q = m.quality();
    assert!(q.min_dihedral_deg > 44.99 && q.max_dihedral_deg < 90.01, "{q:?}");
    let c = m.centroid();
    assert!((c - p(0., 0., 0.02)).norm() < 1e-15);
}

#[test]
fn box_rejects_bad_parameters_and_absurd_sizes() {
    let e = SolidShape::Box {
        extent: [1.0, -1.0, 1.0],
    }
    .mesh(0.1)
    .unwrap_err();
    assert!(
        matches!(e, TetMeshError::InvalidParameter { name: "extent y", .. }),
        "{e}"
    );
    let e = SolidShape::Box { extent: [1.0; 3] }.mesh(f64::NAN).unwrap_err();
    assert!(
        matches!(e, TetMeshError::InvalidParameter { name: "size", .. }),
        "{e}"
    );
    let e = SolidShape::Box { extent: [1.0; 3] }.mesh(1e-4).unwrap_err();
    assert!(matches!(e, TetMeshError::TooLarge { .. }), "{e}");
}

// ---- Built-in curved solids (isosurface stuffing) ----

use softgrasp::mesh::{
    ClosedSurface, MIN_RADIUS_OVER_SIZE, STUFFING_DIHEDRAL_BOUNDS_DEG, mesh_closed_surface,
};

fn assert_within_stuffing_bounds(what: &str, m: &TetMesh3d) {
    let (lo, hi) = STUFFING_DIHEDRAL_BOUNDS_DEG;
    let q = m.quality();
    assert!(
        q.min_dihedral_deg >= lo && q.max_dihedral_deg <= hi,
        "{what}: dihedral angles {:.2}°–{:.2}° outside {lo}°–{hi}°",
        q.min_dihedral_deg,
        q.max_dihedral_deg
    );
}

#[test]
fn sphere_volume_is_within_1_5_percent_at_r_over_5_and_converges_at_second_order() {
    let r: f64 = 0.05;
    let exact = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let errors: Vec<f64> = [5.0, 10.0, 20.0]
        .iter()
        .map(|k| {
            let m = SolidShape::Sphere { radius: r }.mesh(r / k).unwrap();
            assert_consistent(&m);
            assert_within_stuffing_bounds("sphere", &m);
            (m.volume() - exact) / exact
        })
        .collect();
    // Inscribed: the mesh is short of the ball. Measured −1.01 %, −0.260 %, −0.065 %.
    assert!(errors.iter().all(|&e| e < 0.0), "{errors:?}");
    assert!(errors[0].abs() < 0.015, "{errors:?}");
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (1.7..2.4).contains(&order),
            "observed order {order} from {errors:?}"
        );
    }
}

/// The largest size at which the dihedral bounds are checked: the smallest radius of
/// curvature over 2.5.
fn coarsest(s: &SolidShape) -> f64 {
    let rho = match *s {
        SolidShape::Sphere { radius } => radius,
        SolidShape::Ellipsoid { radii } => {
            let a = radii.iter().copied().fold(0.0, f64::max);
            let c = radii.iter().copied().fold(f64::INFINITY, f64::min);
            c * c / a
        }
        SolidShape::Torus { tube, .. } => tube,
        _ => unreachable!(),
    };
    assert_eq!(s.max_quality_size(), Some(rho / MIN_RADIUS_OVER_SIZE));
    rho / MIN_RADIUS_OVER_SIZE
}

fn curved_solids() -> [SolidShape; 4] {
    [
        SolidShape::Sphere { radius: 0.05 },
        SolidShape::Ellipsoid {
            radii: [0.05, 0.03, 0.02],
        },
        SolidShape::Ellipsoid {
            radii: [0.03, 0.05, 0.04],
        },
        SolidShape::Torus {
            radius: 0.04,
            tube: 0.015,
        },
    ]
}

#[test]
fn curved_solids_rest_on_the_table_with_their_surface_nodes_on_the_surface() {
    for s in curved_solids() {
        for k in [1.0, 0.6, 0.4] {
            let size = k * coarsest(&s);
            let m = s.mesh(size).unwrap();
            assert_consistent(&m);
            assert_within_stuffing_bounds(&format!("{s:?} at {size}"), &m);
            let (lo, hi) = m.bounding_box();
            assert_eq!(lo.z, 0.0, "{s:?}");
            // Centred on the axis (the torus's lattice has a vertex on its bottom circle, so it
            // is symmetric about the x axis only).
            let sym = if matches!(s, SolidShape::Torus { .. }) {
                size
            } else {
                1e-12
            };
            assert!(
                (lo.x + hi.x).abs() < sym && (lo.y + hi.y).abs() < 1e-12,
                "{s:?} off the axis"
            );
            let f = s.implicit().unwrap();
            for &v in m.surface_nodes() {
                assert!(
                    f(&m.vertices()[v]).abs() < 1e-12 * size,
                    "{s:?}: node {v} off the surface"
                );
            }
            let rel = (m.volume() - s.volume()) / s.volume();
            assert!(rel < 0.0 && rel > -0.05, "{s:?} at {size}: volume error {rel}");
        }
    }
}

/// Measured over these sweeps: 16.6°–152.6°, inside the paper's 10.78°–164.74°.
#[test]
fn curved_solids_stay_within_the_stuffing_bounds_up_to_their_quality_size() {
    for s in curved_solids() {
        let top = coarsest(&s);
        for i in 0..12 {
            let size = top * (1.0 - i as f64 / 36.0);
            let m = s.mesh(size).unwrap();
            assert_within_stuffing_bounds(&format!("{s:?} at {size}"), &m);
        }
    }
}

/// Coarser than the quality size, up to the smallest radius: still valid meshes (angles are
/// not bounded there: down to 9.8° on a sphere at radius / size = 2).
#[test]
fn coarse_curved_solids_are_still_valid() {
    let sphere = SolidShape::Sphere { radius: 0.05 };
    for size in [0.021, 0.025, 0.03, 0.04, 0.05] {
        let m = sphere.mesh(size).unwrap();
        assert_consistent(&m);
        assert_eq!(m.bounding_box().0.z, 0.0);
    }
    let torus = SolidShape::Torus {
        radius: 0.04,
        tube: 0.015,
    };
    for size in [0.007, 0.01, 0.015] {
        assert_consistent(&torus.mesh(size).unwrap());
    }
}

#[test]
fn sizes_reach_the_thesis_meshes() {
    // Thesis: sphere of radius 0.05 m with about 367 vertices; jelly frustum (height
    // 0.031 m, bottom diameter 0.062 m, top 0.050 m) with about 1,100.
    let sphere = SolidShape::Sphere { radius: 0.05 }.mesh(0.0165).unwrap();
    assert!(
        (340..=400).contains(&sphere.num_vertices()),
        "{}",
        sphere.num_vertices()
    );
    let jelly = SolidShape::Frustum {
        bottom_radius: 0.031,
        top_radius: 0.025,
        height: 0.031,
    }
    .mesh(0.0055)
    .unwrap();
    assert!(
        (1000..=1200).contains(&jelly.num_vertices()),
        "{}",
        jelly.num_vertices()
    );
}

/// Measured over sizes 0.002–0.014 m: jelly frustum 15.6°–147.3°, cylinder 16.3°–146.4°.
const EXTRUDED_BOUNDS_DEG: (f64, f64) = (12.0, 155.0);

#[test]
fn cylinders_and_frustums_keep_their_flat_faces_exactly_flat() {
    let shapes = [
        SolidShape::Cylinder {
            radius: 0.03,
            height: 0.07,
        },
        SolidShape::Frustum {
            bottom_radius: 0.031,
            top_radius: 0.025,
            height: 0.031,
        },
    ];
    for s in shapes {
        let (r1, r2, h) = match s {
            SolidShape::Cylinder { radius, height } => (radius, radius, height),
            SolidShape::Frustum {
                bottom_radius,
                top_radius,
                height,
            } => (bottom_radius, top_radius, height),
            _ => unreachable!(),
        };
        for size in [0.008, 0.0055, 0.003] {
            let m = s.mesh(size).unwrap();
            assert_consistent(&m);
            let q = m.quality();
            assert!(
                q.min_dihedral_deg >= EXTRUDED_BOUNDS_DEG.0 && q.max_dihedral_deg <= EXTRUDED_BOUNDS_DEG.1,
                "{s:?} at {size}: {q:?}"
            );
            // Surface triangles facing down lie exactly in z = 0 and cover the base disk
            // polygon; those facing up lie exactly in z = h.
            let (mut base, mut top) = (0.0, 0.0);
            for t in m.surface_triangles() {
                let [a, b, c] = t.map(|v| m.vertices()[v]);
                let n = (b - a).cross(&(c - a));
                if n.z < -1e-3 * n.norm() && n.x.abs() + n.y.abs() < 1e-9 * n.norm() {
                    assert!(a.z == 0.0 && b.z == 0.0 && c.z == 0.0);
                    base += 0.5 * n.norm();
                } else if n.z > 0.0 && n.x.abs() + n.y.abs() < 1e-9 * n.norm() {
                    assert!(a.z == h && b.z == h && c.z == h, "{a:?} {b:?} {c:?}");
                    top += 0.5 * n.norm();
                }
            }
            let pi = std::f64::consts::PI;
            assert!(
                (base - pi * r1 * r1).abs() < 0.02 * pi * r1 * r1,
                "{s:?}: base {base}"
            );
            assert!(
                (top - pi * r2 * r2).abs() < 0.02 * pi * r2 * r2,
                "{s:?}: top {top}"
            );
            // Every surface node is on the base, the top or the side.
            for &v in m.surface_nodes() {
                let p = m.vertices()[v];
                let r = r1 + (r2 - r1) * p.z / h;
                assert!(
                    p.z == 0.0 || p.z == h || (p.x.hypot(p.y) - r).abs() < 1e-12,
                    "{s:?}: {p:?} off the surface"
                );
            }
            let rel = (m.volume() - s.volume()) / s.volume();
            assert!(rel < 0.0 && rel > -0.03, "{s:?}: {rel}");
        }
    }
}

#[test]
fn curved_solids_reject_bad_parameters() {
    let e = SolidShape::Torus {
        radius: 0.02,
        tube: 0.03,
    }
    .mesh(0.005)
    .unwrap_err();
    assert!(
        matches!(e, TetMeshError::InvalidParameter { name: "tube", .. }),
        "{e}"
    );
    let e = SolidShape::Sphere { radius: 0.05 }.mesh(0.051).unwrap_err();
    assert!(
        matches!(e, TetMeshError::InvalidParameter { name: "size", .. }),
        "{e}"
    );
    let e = SolidShape::Sphere { radius: 0.05 }.mesh(1e-4).unwrap_err();
    assert!(matches!(e, TetMeshError::TooLarge { .. }), "{e}");
    let e = SolidShape::Ellipsoid {
        radii: [0.05, 0.0, 0.02],
    }
    .mesh(0.01)
    .unwrap_err();
    assert!(
        matches!(e, TetMeshError::InvalidParameter { name: "radius y", .. }),
        "{e}"
    );
    let e = SolidShape::Frustum {
        bottom_radius: 0.03,
        top_radius: -0.01,
        height: 0.03,
    }
    .mesh(0.01)
    .unwrap_err();
    assert!(
        matches!(
            e,
            TetMeshError::InvalidParameter {
                name: "top radius",
                ..
            }
        ),
        "{e}"
    );
}

// ---- Closed surfaces ----

/// The boundary of a mesh as an unindexed triangle soup (each corner repeated, as STL).
fn soup(m: &TetMesh3d) -> (Vec<Point3<f64>>, Vec<[usize; 3]>) {
    let mut v = Vec::new();
    let mut t = Vec::new();
    for tri in m.surface_triangles() {
        let k = v.len();
        v.extend(tri.iter().map(|&i| m.vertices()[i]));
        t.push([k, k + 1, k + 2]);
    }
    (v, t)
}

#[test]
fn closed_surfaces_are_welded_oriented_and_meshed() {
    // The torus's own surface, as a triangle soup turned inside out.
    let torus = SolidShape::Torus {
        radius: 0.04,
        tube: 0.015,
    }
    .mesh(0.003)
    .unwrap();
    let (v, t) = soup(&torus);
    let inward: Vec<[usize; 3]> = t.iter().map(|t| [t[0], t[2], t[1]]).collect();
    let s = ClosedSurface::new(&v, &inward).unwrap();
    assert_eq!(s.vertices().len(), torus.surface_nodes().len());
    assert!((s.volume() - torus.volume()).abs() < 1e-12 * torus.volume());
    let m = s.mesh(0.004).unwrap();
    assert_consistent(&m);
    assert_within_stuffing_bounds("torus surface", &m);
    assert!(
        ((m.volume() - s.volume()) / s.volume()).abs() < 0.02,
        "{}",
        m.volume()
    );
    // A box surface: flat base kept in its plane, corners rounded off (volume a little short).
    let cube = SolidShape::Box { extent: [0.04; 3] }.mesh(0.02).unwrap();
    let (v, t) = soup(&cube);
    let m = mesh_closed_surface(&v, &t, 0.004).unwrap();
    assert_consistent(&m);
    assert_eq!(m.bounding_box().0.z, 0.0);
    let rel = (m.volume() - 0.04f64.powi(3)) / 0.04f64.powi(3);
    assert!(rel < 0.0 && rel > -0.08, "{rel}");
}

fn octahedron(offset: [f64; 3]) -> (Vec<Point3<f64>>, Vec<[usize; 3]>) {
    let o = nalgebra::Vector3::from(offset);
    let v = [
        p(1., 0., 0.),
        p(-1., 0., 0.),
        p(0., 1., 0.),
        p(0., -1., 0.),
        p(0., 0., 1.),
        p(0., 0., -1.),
    ]
    .map(|q| q + o)
    .to_vec();
    let t = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    (v, t)
}

fn join(
    a: (Vec<Point3<f64>>, Vec<[usize; 3]>),
    b: (Vec<Point3<f64>>, Vec<[usize; 3]>),
) -> (Vec<Point3<f64>>, Vec<[usize; 3]>) {
    let (mut v, mut t) = a;
    let k = v.len();
    v.extend(b.0);
    t.extend(b.1.iter().map(|x| x.map(|i| i + k)));
    (v, t)
}

#[test]
fn surface_errors_name_the_defect() {
    let (v, mut t) = octahedron([0.0; 3]);
    assert!(ClosedSurface::new(&v, &t).is_ok());
    let last = t.pop().unwrap();
    let e = ClosedSurface::new(&v, &t).unwrap_err();
    assert!(matches!(e, TetMeshError::SurfaceNotClosed { .. }), "{e}");
    t.push(last);
    // Two octahedra touching at a vertex (welded), sharing an edge, or apart.
    let (v2, t2) = join(octahedron([0.0; 3]), octahedron([2.0, 0.0, 0.0]));
    let e = ClosedSurface::new(&v2, &t2).unwrap_err();
    assert!(
        matches!(e, TetMeshError::NonManifoldVertex { fans: 2, .. }),
        "{e}"
    );
    let (v2, t2) = join(octahedron([0.0; 3]), octahedron([1.0, 1.0, 0.0]));
    let e = ClosedSurface::new(&v2, &t2).unwrap_err();
    assert!(matches!(e, TetMeshError::NonManifoldEdge { count: 4, .. }), "{e}");
    let (v2, t2) = join(octahedron([0.0; 3]), octahedron([5.0, 0.0, 0.0]));
    let e = ClosedSurface::new(&v2, &t2).unwrap_err();
    assert_eq!(e, TetMeshError::Disconnected { components: 2 });
    // A zero-area triangle.
    let mut v3 = v.clone();
    v3[4] = p(0.5, 0.5, 0.0);
    let e = ClosedSurface::new(&v3, &t).unwrap_err();
    assert!(
        matches!(e, TetMeshError::ZeroAreaTriangle { triangle: 0, .. }),
        "{e}"
    );
    // A flat double-sided triangle encloses nothing.
    let e = ClosedSurface::new(&v, &[[0, 2, 4], [0, 4, 2]]).unwrap_err();
    assert!(matches!(e, TetMeshError::BadSurface { .. }), "{e}");
    // The 6-vertex real projective plane: closed, manifold, not orientable.
    let rp2 = [
        [0, 1, 2],
        [0, 2, 3],
        [0, 3, 4],
        [0, 4, 5],
        [0, 5, 1],
        [1, 2, 4],
        [2, 3, 5],
        [3, 4, 1],
        [4, 5, 2],
        [5, 1, 3],
    ];
    let e = ClosedSurface::new(&v, &rp2).unwrap_err();
    assert!(
        matches!(e, TetMeshError::BadSurface { why } if why.contains("orient")),
        "{e}"
    );
    let e = ClosedSurface::new(&v, &[[0, 2, 9]]).unwrap_err();
    assert!(
        matches!(e, TetMeshError::IndexOutOfRange { vertex: 9, .. }),
        "{e}"
    );
    let mut v4 = v.clone();
    v4[1].y = f64::NAN;
    let e = ClosedSurface::new(&v4, &t).unwrap_err();
    assert!(
        matches!(e, TetMeshError::NonFiniteCoordinate { vertex: 1, .. }),
        "{e}"
    );
    assert!(matches!(
        ClosedSurface::new(&[], &[]),
        Err(TetMeshError::Empty { .. })
    ));
    let e = mesh_closed_surface(&v, &t, 1.5).unwrap_err();
    assert!(
        matches!(e, TetMeshError::InvalidParameter { name: "size", .. }),
        "{e}"
    );
}

/// Sorted vertex triples with their orientation's parity kept: a triangle as a rotation-free key.
fn canonical(t: [usize; 3]) -> [usize; 3] {
    let i = (0..3).min_by_key(|&k| t[k]).unwrap();
    [t[i], t[(i + 1) % 3], t[(i + 2) % 3]]
}

#[test]
fn face_neighbours_and_the_boundary_of_a_subset_of_tets() {
    let m = SolidShape::Sphere { radius: 0.05 }.mesh(0.0165).unwrap();
    let nb = m.face_neighbours();
    // Symmetric, and the faces without a neighbour are exactly the surface.
    let mut open = 0;
    for (t, row) in nb.iter().enumerate() {
        for &o in row {
            if o == softgrasp::mesh::NO_NEIGHBOUR {
                open += 1;
            } else {
                assert!(nb[o].contains(&t), "{t} → {o} not mutual");
            }
        }
    }
    assert_eq!(open, m.surface_triangles().len());
    let all = m.boundary_of(&vec![true; m.num_tets()], &nb);
    let mut a: Vec<_> = all.iter().map(|f| canonical(f.0)).collect();
    let mut s: Vec<_> = m.surface_triangles().iter().map(|&t| canonical(t)).collect();
    a.sort_unstable();
    s.sort_unstable();
    assert_eq!(
        a, s,
        "everything kept: the boundary is the surface, same orientation"
    );
    assert!(m.boundary_of(&vec![false; m.num_tets()], &nb).is_empty());

    // The tets whose centroid has y < 0: their boundary is the surface of that sub-mesh
    // (closed, outward), which TetMesh3d::from_raw validates and extracts independently.
    let keep: Vec<bool> = (0..m.num_tets())
        .map(|t| m.tet_points(t).iter().map(|p| p.y).sum::<f64>() < 0.0)
        .collect();
    let half = m.boundary_of(&keep, &nb);
    let kept: Vec<[usize; 4]> = (0..m.num_tets())
        .filter(|&t| keep[t])
        .map(|t| m.tets()[t])
        .collect();
    let sub = TetMesh3d::from_raw(m.vertices().to_vec(), kept).unwrap();
    assert_consistent(&sub);
    // from_raw renumbers the vertices it keeps in their order: map back.
    let used: Vec<usize> = {
        let mut u: Vec<usize> = half.iter().flat_map(|f| f.0).collect();
        u.extend((0..m.num_tets()).filter(|&t| keep[t]).flat_map(|t| m.tets()[t]));
        u.sort_unstable();
        u.dedup();
        u
    };
    let mut h: Vec<_> = half.iter().map(|f| canonical(f.0)).collect();
    let mut e: Vec<_> = sub
        .surface_triangles()
        .iter()
        .map(|t| canonical(t.map(|v| used[v])))
        .collect();
    h.sort_unstable();
    e.sort_unstable();
    assert_eq!(h, e);
    assert!(
        half.len() < all.len(),
        "the cut adds faces but drops half the surface"
    );
    for (f, t) in &half {
        assert!(keep[*t] && f.iter().all(|v| m.tets()[*t].contains(v)));
    }
}
