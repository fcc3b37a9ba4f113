//! Where the object and the fingers are before the squeeze: the pose that sets the object down
//! on the table ([`resting_pose`]), the finger points snapped to surface nodes, the fingertips'
//! starts and squeeze directions, the surface normals, and two opposite points to grip
//! ([`opposite_points`]).

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::params::{PickupError, PickupParams, RestingFailure};
use super::report::FingerSnap;
use crate::mesh::TetMesh3d;
use crate::mesh::placement::{TableTriangle, resting_facet, table_triangle};

/// Area-weighted outward normals of the surface at every node, for vertices `x` (+z where a
/// node has no surface area).
pub fn surface_normals(mesh: &TetMesh3d, x: &[Point3<f64>]) -> Vec<Vector3<f64>> {
    let mut n = vec![Vector3::zeros(); x.len()];
    for t in mesh.surface_triangles() {
        let a = (x[t[1]] - x[t[0]]).cross(&(x[t[2]] - x[t[0]]));
        for &v in t {
            n[v] += a;
        }
    }
    n.iter()
        .map(|v| {
            if v.norm() > 0.0 {
                v.normalize()
            } else {
                Vector3::z()
            }
        })
        .collect()
}

/// Turns `mesh` so that surface triangle `tri` lies on z = 0 facing down, and checks that the
/// centre of mass is above it and the object above the table.
fn level_on(mesh: &TetMesh3d, tri: usize) -> Result<(TetMesh3d, Isometry3<f64>), RestingFailure> {
    let t = mesh.surface_triangles()[tri];
    let v = mesh.vertices();
    let n = (v[t[1]] - v[t[0]]).cross(&(v[t[2]] - v[t[0]])).normalize();
    let down = -Vector3::z();
    let rot = Rotation3::rotation_between(&n, &down)
        .unwrap_or_else(|| Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
    let turned: Vec<Point3<f64>> = v.iter().map(|p| rot * p).collect();
    let z0 = turned[t[0]].z;
    let iso = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, -z0),
        UnitQuaternion::from_rotation_matrix(&rot),
    );
    let placed: Vec<Point3<f64>> = v.iter().map(|p| iso * p).collect();
    let h = placed.iter().map(|p| p.z).fold(0.0, f64::max);
    if let Some(k) = (0..placed.len()).find(|&k| placed[k].z < -1e-9 * h.max(1e-300)) {
        return Err(RestingFailure::NotOnHull {
            node: k,
            depth: -placed[k].z,
        });
    }
    let posed = TetMesh3d::new(placed, mesh.tets().to_vec())?;
    let c = posed.centroid();
    let [a, b, cc] = t.map(|k| posed.vertices()[k]);
    let side = |p: Point3<f64>, q: Point3<f64>| (q.x - p.x) * (c.y - p.y) - (q.y - p.y) * (c.x - p.x);
    let area = ((b.x - a.x) * (cc.y - a.y) - (cc.x - a.x) * (b.y - a.y)).abs();
    let eps = 1e-9 * area;
    let (s1, s2, s3) = (side(a, b), side(b, cc), side(cc, a));
    let inside = (s1 >= -eps && s2 >= -eps && s3 >= -eps) || (s1 <= eps && s2 <= eps && s3 <= eps);
    if !inside {
        return Err(RestingFailure::Tips { x: c.x, y: c.y });
    }
    Ok((posed, iso))
}

/// The surface node nearest to `q`, the distance from `q` to the surface and the size of the
/// surface triangle nearest to it (its mean edge length).
fn snap_to_surface(mesh: &TetMesh3d, q: &Point3<f64>) -> (usize, f64, f64, f64) {
    use parry3d_f64::math::Vector as PVector;
    use parry3d_f64::query::PointQuery;
    let v = mesh.vertices();
    let pv = |p: &Point3<f64>| PVector::new(p.x, p.y, p.z);
    let at = pv(q);
    let mut nearest_tri = (f64::INFINITY, 0.0);
    for t in mesh.surface_triangles() {
        let [a, b, c] = t.map(|k| v[k]);
        let tri = parry3d_f64::shape::Triangle::new(pv(&a), pv(&b), pv(&c));
        let d = tri.distance_to_local_point(at, true);
        if d < nearest_tri.0 {
            let size = ((b - a).norm() + (c - b).norm() + (a - c).norm()) / 3.0;
            nearest_tri = (d, size);
        }
    }
    let (node, node_distance) = mesh
        .surface_nodes()
        .iter()
        .map(|&k| (k, (v[k] - q).norm()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((0, f64::INFINITY));
    (node, node_distance, nearest_tri.0, nearest_tri.1)
}

/// Two opposite points of the surface of an object resting on z = 0 where two fingertips of
/// radius `radius` can take it: on a horizontal line through the centre of mass (at the
/// centre of mass's height, at least `radius` above the table and at most 90 % of the
/// height), the outermost surface points on either side. Of eight directions (every 22.5°)
/// the line whose two surfaces face each other best (outward normals within 25° of
/// opposite), the narrowest of those; else the best facing. `None` if no line meets the
/// surface.
pub fn opposite_points(mesh: &TetMesh3d, radius: f64) -> Option<[Point3<f64>; 2]> {
    use parry3d_f64::math::Vector as PVector;
    use parry3d_f64::query::{Ray, RayCast};
    let v = mesh.vertices();
    let pv: Vec<PVector> = v.iter().map(|p| PVector::new(p.x, p.y, p.z)).collect();
    let idx: Vec<[u32; 3]> = mesh
        .surface_triangles()
        .iter()
        .map(|t| t.map(|k| k as u32))
        .collect();
    let tm = parry3d_f64::shape::TriMesh::new(pv, idx).ok()?;
    let (lo, hi) = mesh.bounding_box();
    let reach = 2.0 * (hi - lo).norm();
    let c = mesh.centroid();
    let z = c.z.max(lo.z + radius).min(lo.z + 0.9 * (hi.z - lo.z));
    let centre = Point3::new(c.x, c.y, z);
    // (facing, width, points): facing = −n₁·n₂ of the outward normals at the two hits.
    let mut lines: Vec<(f64, f64, [Point3<f64>; 2])> = Vec::new();
    for k in 0..8 {
        let a = k as f64 * std::f64::consts::PI / 8.0;
        let d = Vector3::new(a.cos(), a.sin(), 0.0);
        let hit = |dir: Vector3<f64>| {
            let o = centre - dir * reach;
            let ray = Ray::new(PVector::new(o.x, o.y, o.z), PVector::new(dir.x, dir.y, dir.z));
            tm.cast_local_ray_and_get_normal(&ray, 2.0 * reach, false)
                .map(|h| {
                    let n = Vector3::new(h.normal.x, h.normal.y, h.normal.z);
                    (o + dir * h.time_of_impact, n)
                })
        };
        if let (Some((p, n)), Some((q, m))) = (hit(d), hit(-d)) {
            let width = (q - p).norm();
            let facing = -n.dot(&m) / (n.norm() * m.norm()).max(1e-300);
            if width > 0.0 && facing.is_finite() {
                lines.push((facing, width, [p, q]));
            }
        }
    }
    let good = 25f64.to_radians().cos();
    lines
        .iter()
        .filter(|l| l.0 >= good)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .or_else(|| lines.iter().max_by(|a, b| a.0.total_cmp(&b.0)))
        .map(|l| l.2)
}

/// Snaps the finger points (in `mesh`'s frame, set down by `pose` onto `posed`) to surface
/// nodes: a point must lie within half the local element size of the surface.
pub(super) fn snap_fingers(
    posed: &TetMesh3d,
    pose: &Isometry3<f64>,
    at: &[Point3<f64>; 2],
) -> Result<[FingerSnap; 2], PickupError> {
    let mut out = [FingerSnap {
        node: 0,
        point: Point3::origin(),
        surface_distance: 0.0,
        node_distance: 0.0,
    }; 2];
    for (index, p) in at.iter().enumerate() {
        let q = pose * p;
        let (node, node_distance, surface_distance, size) = snap_to_surface(posed, &q);
        let limit = 0.5 * size;
        if surface_distance.is_nan() || surface_distance > limit {
            return Err(PickupError::NotOnSurface {
                index,
                x: p.x,
                y: p.y,
                z: p.z,
                distance: surface_distance,
                nearest: node,
                limit,
            });
        }
        out[index] = FingerSnap {
            node,
            point: q,
            surface_distance,
            node_distance,
        };
    }
    if out[0].node == out[1].node {
        return Err(PickupError::CoincidentFingers { node: out[0].node });
    }
    Ok(out)
}

/// The fingertips' centres at squeeze depth 0 and their squeeze directions.
pub(super) type FingerPaths = ([Point3<f64>; 2], [Vector3<f64>; 2]);

/// The fingertips' centres where they touch the resting object (vertices `x_rest`, outward
/// `normals`) at the finger nodes, and their squeeze directions (d̂1, and d̂2 scaled by s;
/// by default from p_i toward p_j and back). A fingertip that would cut through the table at
/// the start or at the squeeze limit is an error.
pub(super) fn finger_paths(
    params: &PickupParams,
    x_rest: &[Point3<f64>],
    normals: &[Vector3<f64>],
    [pi, pj]: [usize; 2],
) -> Result<FingerPaths, PickupError> {
    let finger_start = [
        x_rest[pi] + normals[pi] * params.radius,
        x_rest[pj] + normals[pj] * params.radius,
    ];
    let directions = match params.dirs {
        Some([d1, d2]) => [d1.normalize(), d2.normalize() * params.s],
        None => {
            let d = (x_rest[pj] - x_rest[pi]).normalize();
            [d, -d * params.s]
        }
    };
    for (index, (c, d)) in finger_start.iter().zip(&directions).enumerate() {
        for depth in [0.0, params.max_depth] {
            let centre_z = c.z + d.z * depth;
            if centre_z < params.radius * (1.0 - 1e-9) {
                return Err(PickupError::FingerThroughTable {
                    index: index + 1,
                    centre_z,
                    depth,
                    radius: params.radius,
                });
            }
        }
    }
    Ok((finger_start, directions))
}

/// The pose in which [`pickup`](super::pickup) puts `mesh` on the table: its table triangle (on surface
/// triangle `triangle` when given, else on the resting facet of
/// [`crate::mesh::placement`]) and the rigid transform from `mesh`'s frame that sets it down
/// (what [`Pickup::table_triangle`](super::Pickup::table_triangle) and
/// [`Pickup::pose`](super::Pickup::pose) report after a run). The workbench
/// draws the object in this pose before running.
pub fn resting_pose(
    mesh: &TetMesh3d,
    triangle: Option<usize>,
) -> Result<(TableTriangle, Isometry3<f64>), PickupError> {
    posed_on(mesh, triangle).map(|(tri, _, pose)| (tri, pose))
}

/// The table triangle, the mesh set down on the table and the transform from `mesh`'s frame:
/// on surface triangle `triangle` (turned so that it lies on z = 0), or by default on the
/// resting facet (an object already resting on a horizontal facet at its lowest z is not
/// moved) with three support nodes under the centre of mass.
pub(super) fn posed_on(
    mesh: &TetMesh3d,
    triangle: Option<usize>,
) -> Result<(TableTriangle, TetMesh3d, Isometry3<f64>), PickupError> {
    let count = mesh.surface_triangles().len();
    match triangle {
        Some(i) if i >= count => Err(PickupError::NoSuchTriangle { index: i, count }),
        Some(i) => {
            let (posed, pose) =
                level_on(mesh, i).map_err(|why| PickupError::CannotRestOn { triangle: i, why })?;
            let table = TableTriangle {
                nodes: mesh.surface_triangles()[i],
                surface_triangle: Some(i),
            };
            Ok((table, posed, pose))
        }
        None => {
            let com = mesh.centroid();
            let facet = resting_facet(mesh.vertices(), mesh.surface_nodes(), &com)?;
            let (pose, moved) = facet.rest_motion(&com);
            let posed = if moved {
                mesh.transformed(&pose)
            } else {
                mesh.clone()
            };
            let facet = facet.moved_by(&pose);
            let table = table_triangle(
                posed.vertices(),
                posed.surface_triangles(),
                &facet.support,
                &posed.centroid(),
            )?;
            Ok((table, posed, pose))
        }
    }
}
