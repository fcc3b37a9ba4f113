//! Picking: the cursor's ray through the camera that draws the frame, cast against the drawn
//! geometry (a triangle surface, parry's BVH ray cast), then snapped to the nearest pickable
//! point (boundary nodes where they are drawn).
//!
//! The pieces are independent of what is drawn: a [`PickSurface`] is any triangle surface in
//! world coordinates (today the plate of a 2D object, with its top, bottom and side walls; a
//! tet mesh's surface for 3D objects) and [`PickPoints`] any set of points with ids (boundary
//! nodes today, surface nodes in 3D). Bevy's glam (f32, 0.32) and parry's glam (f64, 0.33)
//! meet only here, through plain arrays.

use bevy::prelude::*;
use nalgebra::{Point3, Vector3};
use parry3d_f64::math::Vector as PVector;
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::TriMesh;

fn p3(v: Vec3) -> Point3<f64> {
    Point3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

/// A ray from the cursor into the scene, in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PickRay {
    /// Where the ray starts (on the camera's near plane).
    pub origin: Point3<f64>,
    /// Unit direction.
    pub dir: Vector3<f64>,
    /// The world size of one logical pixel at distance `t` along the ray is
    /// `pixel.0 + pixel.1 · t` (a constant for orthographic views, growing for perspective).
    pub pixel: (f64, f64),
}

impl PickRay {
    /// The ray under the logical window position `cursor` through `camera`, the camera that
    /// draws the frame: [`Camera::viewport_to_world`] maps window coordinates through the
    /// camera's own viewport rectangle and projection, so no offset may be applied here.
    pub fn through_cursor(camera: &Camera, transform: &GlobalTransform, cursor: Vec2) -> Option<Self> {
        let a = camera.viewport_to_world(transform, cursor).ok()?;
        let b = camera.viewport_to_world(transform, cursor + Vec2::X).ok()?;
        let (oa, ob) = (p3(a.origin), p3(b.origin));
        let (da, db) = (p3(*a.direction).coords, p3(*b.direction).coords);
        Some(Self {
            origin: oa,
            dir: da.normalize(),
            pixel: ((ob - oa).norm(), (db.normalize() - da.normalize()).norm()),
        })
    }

    /// The point at distance `t`.
    pub fn at(&self, t: f64) -> Point3<f64> {
        self.origin + self.dir * t
    }

    /// World size of one logical pixel at distance `t`.
    pub fn pixel_size(&self, t: f64) -> f64 {
        (self.pixel.0 + self.pixel.1 * t.max(0.0)).max(f64::MIN_POSITIVE)
    }

    /// The distance `t` of the point of the ray nearest to `p`, and the distance between them.
    pub fn nearest_to(&self, p: &Point3<f64>) -> (f64, f64) {
        let t = (p - self.origin).dot(&self.dir).max(0.0);
        (t, (p - self.at(t)).norm())
    }
}

/// A triangle surface in world coordinates, as drawn, for ray casts.
pub struct PickSurface {
    mesh: TriMesh,
}

impl std::fmt::Debug for PickSurface {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PickSurface")
            .field("triangles", &self.mesh.num_triangles())
            .finish()
    }
}

/// Where a ray meets a [`PickSurface`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceHit {
    /// Distance along the ray.
    pub t: f64,
    pub point: Point3<f64>,
    /// Index of the triangle hit (in the order given to [`PickSurface::new`]).
    pub triangle: u32,
}

impl PickSurface {
    /// The surface of the triangle list `indices` over `positions` (the arrays the drawn mesh
    /// is made of). `None` when there is no valid triangle.
    pub fn new(positions: &[[f32; 3]], indices: &[u32]) -> Option<Self> {
        let vertices = positions
            .iter()
            .map(|p| PVector::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
            .collect();
        let n = positions.len() as u32;
        let tris: Vec<[u32; 3]> = indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .filter(|t| t.iter().all(|&i| i < n))
            .collect();
        if tris.is_empty() {
            return None;
        }
        TriMesh::new(vertices, tris).ok().map(|mesh| Self { mesh })
    }

    /// The first hit of the ray (both faces of every triangle count).
    pub fn cast(&self, ray: &PickRay) -> Option<SurfaceHit> {
        let r = Ray::new(
            PVector::new(ray.origin.x, ray.origin.y, ray.origin.z),
            PVector::new(ray.dir.x, ray.dir.y, ray.dir.z),
        );
        let hit = self.mesh.cast_local_ray_and_get_normal(&r, f64::MAX, false)?;
        Some(SurfaceHit {
            t: hit.time_of_impact,
            point: ray.at(hit.time_of_impact),
            triangle: hit.subshape,
        })
    }
}

/// Points a pick can land on, each with an id (e.g. boundary nodes at their drawn positions).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PickPoints {
    points: Vec<(Point3<f64>, usize)>,
}

impl PickPoints {
    pub fn new(points: Vec<(Point3<f64>, usize)>) -> Self {
        Self { points }
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The point nearest to `p`: its id, position and distance.
    pub fn nearest(&self, p: &Point3<f64>) -> Option<(usize, Point3<f64>, f64)> {
        self.points
            .iter()
            .map(|(q, id)| (*id, *q, (q - p).norm()))
            .min_by(|a, b| a.2.total_cmp(&b.2))
    }

    /// The point nearest to the ray in screen terms (distance over the pixel size at its
    /// depth): its id, position and distance in logical pixels.
    pub fn nearest_to_ray(&self, ray: &PickRay) -> Option<(usize, Point3<f64>, f64)> {
        self.points
            .iter()
            .filter(|(q, _)| (q - ray.origin).dot(&ray.dir) > 0.0)
            .map(|(q, id)| {
                let (t, d) = ray.nearest_to(q);
                (*id, *q, d / ray.pixel_size(t))
            })
            .min_by(|a, b| a.2.total_cmp(&b.2))
    }
}

/// How far from the cursor a pick may land.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PickTolerance {
    /// On a surface hit: the largest world distance from the hit to the chosen point.
    pub world: f64,
    /// Without a hit (the cursor just beside the drawn geometry), or when `world` is smaller
    /// than this many pixels at the hit's depth: the largest screen distance, logical pixels.
    pub pixels: f64,
}

/// A pick: the chosen point's id and position, and whether the ray met the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pick {
    pub id: usize,
    pub point: Point3<f64>,
    pub hit: Option<SurfaceHit>,
}

/// The point a ray designates: where the ray meets the surface, the point nearest to the hit
/// (so a point on the far side of the object can never be chosen through it); where it misses,
/// the point nearest to the ray on screen.
pub fn pick(
    surface: Option<&PickSurface>,
    points: &PickPoints,
    ray: &PickRay,
    tol: PickTolerance,
) -> Option<Pick> {
    if let Some(hit) = surface.and_then(|s| s.cast(ray)) {
        let (id, point, d) = points.nearest(&hit.point)?;
        let limit = tol.world.max(tol.pixels * ray.pixel_size(hit.t));
        return (d <= limit).then_some(Pick {
            id,
            point,
            hit: Some(hit),
        });
    }
    let (id, point, px) = points.nearest_to_ray(ray)?;
    (px <= tol.pixels).then_some(Pick { id, point, hit: None })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn down_ray(x: f64, y: f64) -> PickRay {
        PickRay {
            origin: Point3::new(x, y, 10.0),
            dir: Vector3::new(0.0, 0.0, -1.0),
            pixel: (0.01, 0.0),
        }
    }

    /// The unit square at z = 0 as two triangles, with its four corners pickable.
    fn square() -> (PickSurface, PickPoints) {
        let pos = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let s = PickSurface::new(&pos, &[0, 1, 2, 0, 2, 3]).unwrap();
        let pts = pos
            .iter()
            .enumerate()
            .map(|(i, p)| {
                (
                    Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])),
                    10 + i,
                )
            })
            .collect();
        (s, PickPoints::new(pts))
    }

    #[test]
    fn a_hit_snaps_to_the_nearest_point_within_the_world_tolerance() {
        let (s, pts) = square();
        let tol = PickTolerance {
            world: 0.2,
            pixels: 5.0,
        };
        let p = pick(Some(&s), &pts, &down_ray(0.9, 0.95), tol).unwrap();
        assert_eq!(p.id, 12);
        let hit = p.hit.unwrap();
        assert!((hit.t - 10.0).abs() < 1e-12 && (hit.point.x - 0.9).abs() < 1e-12);
        // The middle of the square is far from every corner.
        assert_eq!(pick(Some(&s), &pts, &down_ray(0.5, 0.5), tol), None);
    }

    #[test]
    fn a_miss_uses_the_screen_distance_to_the_points() {
        let (s, pts) = square();
        let tol = PickTolerance {
            world: 0.2,
            pixels: 5.0,
        };
        // 0.03 beside the corner (1, 0): 3 pixels of 0.01.
        let p = pick(Some(&s), &pts, &down_ray(1.03, -0.0), tol).unwrap();
        assert_eq!((p.id, p.hit), (11, None));
        assert_eq!(pick(Some(&s), &pts, &down_ray(1.08, 0.0), tol), None);
        assert!(PickSurface::new(&[[0.0; 3]; 3], &[0, 1, 7]).is_none());
    }

    #[test]
    fn perspective_pixels_grow_with_distance() {
        let r = PickRay {
            origin: Point3::origin(),
            dir: Vector3::x(),
            pixel: (0.0, 0.002),
        };
        assert!((r.pixel_size(10.0) - 0.02).abs() < 1e-15);
        let (t, d) = r.nearest_to(&Point3::new(3.0, 4.0, 0.0));
        assert!((t - 3.0).abs() < 1e-15 && (d - 4.0).abs() < 1e-15);
    }
}
