//! How a user's solid is put on the table: the length unit and the up axis of its file, and
//! the facet it rests on.
//!
//! A file is read in its own unit ([`Unit`]) and turned so that its up axis ([`UpAxis`]) is
//! +z. Then it is set down as it would lie on a table: on its *resting facet* — among the
//! facets of its convex hull on which it is stable (the centre of mass projects inside the
//! facet), the one whose outward normal is closest to −z — turned so that the facet lies in
//! z = 0 and moved so that the centre of mass is on the z axis. An object that already rests
//! on a horizontal facet at its lowest z (the built-in solids, a part exported standing on its
//! base) is left exactly where it is.
//!
//! The facet's *support* is every node within [`RESTING_TOL`] × the object's size of its
//! plane (so single-precision coordinates count): a flat base, a ring, three feet, or one
//! facet's three nodes on a ball.

use std::collections::HashMap;

use nalgebra::{Isometry3, Point2, Point3, Rotation3, Similarity3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::math::Vector as PVector;

/// Nodes within this fraction of the object's bounding-box diagonal of the resting facet's
/// plane are on it (and the default support holds them).
pub const RESTING_TOL: f64 = 1e-5;

/// A facet whose outward normal is within this angle of −z (radians) is horizontal: an object
/// resting on it at its lowest z is used as it is.
pub const HORIZONTAL_TOL: f64 = 1e-6;

/// Objects larger than this across (m) get a note that their unit may be wrong.
pub const LARGEST_HAND_SIZE: f64 = 2.0;
/// Objects smaller than this across (m) get a note that their unit may be wrong.
pub const SMALLEST_HAND_SIZE: f64 = 2e-3;

/// Why an object could not be placed on the table.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlacementError {
    /// `--unit` names no unit.
    #[error("unknown unit {0:?} (expected m, cm, mm or in)")]
    UnknownUnit(String),
    /// `--up` names no axis.
    #[error("unknown up axis {0:?} (expected z, -z, y, -y, x or -x)")]
    UnknownUp(String),
    /// The points do not span a solid.
    #[error("the object's {points} points span only {span} dimensions; a solid spans 3")]
    Degenerate { points: usize, span: usize },
    /// The convex hull could not be built.
    #[error("the convex hull of the object's {points} points could not be built: {why}")]
    Hull { points: usize, why: String },
    /// No hull facet can carry the object (only numerically degenerate input gets here: every
    /// convex body has a stable facet).
    #[error(
        "no facet of the convex hull ({facets} tried) carries the object: the centre of mass ({x:.4e}, {y:.4e}, {z:.4e}) projects outside every one"
    )]
    NoStableFacet { facets: usize, x: f64, y: f64, z: f64 },
    /// The support has no three non-collinear nodes under the centre of mass.
    #[error("the {nodes} support nodes hold no triangle under the centre of mass")]
    NoTableTriangle { nodes: usize },
}

/// The length unit of a file's coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Unit {
    /// Metres (softgrasp's own unit).
    #[default]
    M,
    Cm,
    Mm,
    /// Inches (25.4 mm).
    In,
}

impl Unit {
    /// Every unit, smallest last.
    pub const ALL: [Unit; 4] = [Unit::M, Unit::In, Unit::Cm, Unit::Mm];

    /// One of this unit in metres.
    pub fn metres(self) -> f64 {
        match self {
            Unit::M => 1.0,
            Unit::Cm => 0.01,
            Unit::Mm => 0.001,
            Unit::In => 0.0254,
        }
    }

    /// The name used on the command line and in scenes.
    pub fn name(self) -> &'static str {
        match self {
            Unit::M => "m",
            Unit::Cm => "cm",
            Unit::Mm => "mm",
            Unit::In => "in",
        }
    }

    /// When an object read in this unit is `extent` metres across and that is not hand-sized
    /// (between [`SMALLEST_HAND_SIZE`] and [`LARGEST_HAND_SIZE`]), the unit that makes it so
    /// (the one nearest 10 cm across); `None` when it is hand-sized or no unit helps.
    pub fn suggestion(self, extent: f64) -> Option<Unit> {
        if !(extent.is_finite() && extent > 0.0) {
            return None;
        }
        let hand = |e: f64| (SMALLEST_HAND_SIZE..=LARGEST_HAND_SIZE).contains(&e);
        if hand(extent) {
            return None;
        }
        let raw = extent / self.metres();
        Unit::ALL
            .into_iter()
            .filter(|u| hand(raw * u.metres()))
            .min_by(|a, b| {
                let d = |u: &Unit| (raw * u.metres() / 0.1).ln().abs();
                d(a).total_cmp(&d(b))
            })
    }
}

impl std::fmt::Display for Unit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Unit {
    type Err = PlacementError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Unit::ALL
            .into_iter()
            .find(|u| u.name() == s)
            .ok_or_else(|| PlacementError::UnknownUnit(s.to_string()))
    }
}

/// The axis of a file that points up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize)]
pub enum UpAxis {
    #[default]
    #[serde(rename = "z")]
    Z,
    #[serde(rename = "-z")]
    NegZ,
    #[serde(rename = "y")]
    Y,
    #[serde(rename = "-y")]
    NegY,
    #[serde(rename = "x")]
    X,
    #[serde(rename = "-x")]
    NegX,
}

impl UpAxis {
    /// Every axis.
    pub const ALL: [UpAxis; 6] = [
        UpAxis::Z,
        UpAxis::NegZ,
        UpAxis::Y,
        UpAxis::NegY,
        UpAxis::X,
        UpAxis::NegX,
    ];

    /// The name used on the command line and in scenes.
    pub fn name(self) -> &'static str {
        match self {
            UpAxis::Z => "z",
            UpAxis::NegZ => "-z",
            UpAxis::Y => "y",
            UpAxis::NegY => "-y",
            UpAxis::X => "x",
            UpAxis::NegX => "-x",
        }
    }

    /// The axis as a unit vector of the file's frame.
    pub fn vector(self) -> Vector3<f64> {
        match self {
            UpAxis::Z => Vector3::z(),
            UpAxis::NegZ => -Vector3::z(),
            UpAxis::Y => Vector3::y(),
            UpAxis::NegY => -Vector3::y(),
            UpAxis::X => Vector3::x(),
            UpAxis::NegX => -Vector3::x(),
        }
    }

    /// The proper rotation (a quarter or half turn about a coordinate axis) that takes this
    /// axis to +z: +y up turns about x by +90° ((x, y, z) → (x, −z, y)), +x up about y by −90°,
    /// −z up about x by 180°.
    pub fn rotation(self) -> Rotation3<f64> {
        use std::f64::consts::{FRAC_PI_2, PI};
        match self {
            UpAxis::Z => Rotation3::identity(),
            UpAxis::NegZ => Rotation3::from_axis_angle(&Vector3::x_axis(), PI),
            UpAxis::Y => Rotation3::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2),
            UpAxis::NegY => Rotation3::from_axis_angle(&Vector3::x_axis(), -FRAC_PI_2),
            UpAxis::X => Rotation3::from_axis_angle(&Vector3::y_axis(), -FRAC_PI_2),
            UpAxis::NegX => Rotation3::from_axis_angle(&Vector3::y_axis(), FRAC_PI_2),
        }
    }
}

impl std::fmt::Display for UpAxis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for UpAxis {
    type Err = PlacementError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        UpAxis::ALL
            .into_iter()
            .find(|u| u.name() == s)
            .ok_or_else(|| PlacementError::UnknownUp(s.to_string()))
    }
}

/// How a file's coordinates become the object on the table: scaled by its unit, turned so
/// its up axis is +z, then moved rigidly by `rest` onto its resting facet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub unit: Unit,
    pub up: UpAxis,
    /// The rigid motion that sets the scaled, upright object on its resting facet (the
    /// identity when it already rested there, or when it was not set down).
    pub rest: Isometry3<f64>,
    /// Whether `rest` moves the object.
    pub moved: bool,
}

impl Default for Placement {
    fn default() -> Self {
        Self::upright(Unit::M, UpAxis::Z)
    }
}

impl Placement {
    /// The file scaled and turned upright, not moved.
    pub fn upright(unit: Unit, up: UpAxis) -> Self {
        Self {
            unit,
            up,
            rest: Isometry3::identity(),
            moved: false,
        }
    }

    /// The transform from the file's coordinates to the table's (metres, z up): p ↦ R s p + t.
    pub fn similarity(&self) -> Similarity3<f64> {
        let up = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_rotation_matrix(&self.up.rotation()),
        );
        Similarity3::from_isometry(self.rest * up, self.unit.metres())
    }

    /// The scaling and the upright turn alone (no resting motion).
    pub fn upright_similarity(&self) -> Similarity3<f64> {
        Self::upright(self.unit, self.up).similarity()
    }

    /// `p` of the file in the table's frame.
    pub fn to_table(&self, p: &Point3<f64>) -> Point3<f64> {
        self.similarity() * p
    }

    /// A point of the table's frame in the file's coordinates.
    pub fn to_file(&self, p: &Point3<f64>) -> Point3<f64> {
        self.similarity().inverse() * p
    }

    /// The rotation R of [`similarity`](Self::similarity) (row-major rows).
    pub fn rotation_rows(&self) -> [[f64; 3]; 3] {
        let r = self.similarity().isometry.rotation.to_rotation_matrix();
        let m = r.matrix();
        [0, 1, 2].map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]])
    }

    /// The translation t of [`similarity`](Self::similarity) (m).
    pub fn translation(&self) -> [f64; 3] {
        let t = self.similarity().isometry.translation.vector;
        [t.x, t.y, t.z]
    }

    /// Whether the file's coordinates are changed at all (a unit other than metres, another up
    /// axis, or a resting motion).
    pub fn changes_coordinates(&self) -> bool {
        self.unit != Unit::M || self.up != UpAxis::Z || self.moved
    }

    /// This placement followed by the rigid motion `more` (the object set down once more, e.g.
    /// after meshing a surface).
    pub fn then(self, more: &Isometry3<f64>, moved: bool) -> Self {
        Self {
            rest: more * self.rest,
            moved: self.moved || moved,
            ..self
        }
    }
}

/// The facet an object rests on, in the frame of the points it was found from.
#[derive(Debug, Clone, PartialEq)]
pub struct RestingFacet {
    /// Outward unit normal of the facet's plane.
    pub normal: Vector3<f64>,
    /// The plane is n·p = offset; every point has n·p ≤ offset (to the tolerance).
    pub offset: f64,
    /// The points within [`RESTING_TOL`] × the object's size of the plane (indices, sorted).
    pub support: Vec<usize>,
    /// The convex polygon of the support (indices, counter-clockwise seen from outside).
    pub polygon: Vec<usize>,
    /// Area of the polygon (m²).
    pub area: f64,
    /// Distance of the centre of mass's projection from the polygon's edges (m; > 0 inside).
    pub margin: f64,
    /// How many hull facets were tried before this one.
    pub tried: usize,
    /// The length tolerance of "on the plane" ([`RESTING_TOL`] × the bounding-box diagonal).
    pub tolerance: f64,
}

impl RestingFacet {
    /// Whether the facet faces straight down (within [`HORIZONTAL_TOL`]).
    pub fn is_horizontal(&self) -> bool {
        self.normal.dot(&-Vector3::z()) >= HORIZONTAL_TOL.cos()
    }

    /// The same facet after the rigid motion `iso` of the points (indices unchanged).
    pub fn moved_by(&self, iso: &Isometry3<f64>) -> Self {
        let normal = iso.rotation * self.normal;
        Self {
            normal,
            offset: self.offset + normal.dot(&iso.translation.vector),
            ..self.clone()
        }
    }

    /// Whether the object already rests on this facet on the table: the facet is horizontal
    /// and lies in z = 0 (within the tolerance).
    pub fn rests_as_it_is(&self) -> bool {
        self.is_horizontal() && self.offset.abs() <= self.tolerance
    }

    /// The rigid motion that lays the facet in z = 0 (facing down) with the centre of mass
    /// `com` on the z axis; the identity when the object already rests on it
    /// ([`rests_as_it_is`](Self::rests_as_it_is)), so it stays exactly where it is. A
    /// horizontal facet elsewhere is only moved, not turned.
    pub fn rest_motion(&self, com: &Point3<f64>) -> (Isometry3<f64>, bool) {
        if self.rests_as_it_is() {
            return (Isometry3::identity(), false);
        }
        let down = -Vector3::z();
        let rot = if self.is_horizontal() {
            Rotation3::identity()
        } else {
            Rotation3::rotation_between(&self.normal, &down)
                .unwrap_or_else(|| Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI))
        };
        let c = rot * com;
        let iso = Isometry3::from_parts(
            Translation3::new(-c.x, -c.y, self.offset),
            UnitQuaternion::from_rotation_matrix(&rot),
        );
        (iso, true)
    }
}

/// The resting facet of an object: among the facets of the convex hull of `points[candidates]`
/// on which the object is stable (its centre of mass `com` projects inside the facet), the one
/// whose outward normal is closest to −z (ties: the larger facet). The support is every
/// candidate within [`RESTING_TOL`] × the bounding-box diagonal of its plane.
pub fn resting_facet(
    points: &[Point3<f64>],
    candidates: &[usize],
    com: &Point3<f64>,
) -> Result<RestingFacet, PlacementError> {
    let cand: Vec<usize> = candidates.iter().copied().filter(|&k| k < points.len()).collect();
    let pts: Vec<Point3<f64>> = cand.iter().map(|&k| points[k]).collect();
    let dim = super::geometry::affine_span(&pts);
    if dim < 3 {
        return Err(PlacementError::Degenerate {
            points: pts.len(),
            span: dim,
        });
    }
    let (lo, hi) = super::bounding_box_3d(&pts);
    let diag = (hi - lo).norm();
    let tol = RESTING_TOL * diag;
    // The hull, with its vertices mapped back to the candidates (the first of equal points).
    let mut index: HashMap<[u64; 3], usize> = HashMap::with_capacity(pts.len());
    for (i, p) in pts.iter().enumerate() {
        index
            .entry([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
            .or_insert(i);
    }
    let unique: Vec<usize> = {
        let mut u: Vec<usize> = index.values().copied().collect();
        u.sort_unstable();
        u
    };
    let input: Vec<PVector> = unique
        .iter()
        .map(|&i| PVector::new(pts[i].x, pts[i].y, pts[i].z))
        .collect();
    let hull = std::panic::catch_unwind(|| parry3d_f64::transformation::try_convex_hull(&input));
    let (hv, ht) = match hull {
        Ok(Ok(h)) => h,
        Ok(Err(e)) => {
            return Err(PlacementError::Hull {
                points: pts.len(),
                why: format!("{e:?}"),
            });
        }
        Err(_) => {
            return Err(PlacementError::Hull {
                points: pts.len(),
                why: "the hull builder failed".into(),
            });
        }
    };
    let mut hull_to_pt = Vec::with_capacity(hv.len());
    for v in &hv {
        let key = [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
        let Some(&i) = index.get(&key) else {
            return Err(PlacementError::Hull {
                points: pts.len(),
                why: "a hull vertex is not one of the points".into(),
            });
        };
        hull_to_pt.push(i);
    }
    let hull_pts: Vec<usize> = {
        let mut h = hull_to_pt.clone();
        h.sort_unstable();
        h.dedup();
        h
    };
    let inner =
        Point3::from(hull_pts.iter().map(|&i| pts[i].coords).sum::<Vector3<f64>>() / hull_pts.len() as f64);
    // Triangles as point indices with outward normals.
    let mut tris: Vec<([usize; 3], Vector3<f64>, f64)> = Vec::with_capacity(ht.len());
    for t in &ht {
        let Some(tri) = t
            .iter()
            .map(|&v| hull_to_pt.get(v as usize).copied())
            .collect::<Option<Vec<usize>>>()
        else {
            continue;
        };
        let [a, b, c] = [pts[tri[0]], pts[tri[1]], pts[tri[2]]];
        let n = (b - a).cross(&(c - a));
        let len = n.norm();
        if !(len > 0.0 && len.is_finite()) {
            continue;
        }
        let mut n = n / len;
        if n.dot(&(a - inner)) < 0.0 {
            n = -n;
        }
        tris.push(([tri[0], tri[1], tri[2]], n, 0.5 * len));
    }
    // Coplanar hull triangles make one facet: flood fill over shared edges.
    let mut by_edge: HashMap<(usize, usize), Vec<usize>> = HashMap::with_capacity(3 * tris.len());
    for (i, (t, _, _)) in tris.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            by_edge.entry((a.min(b), a.max(b))).or_default().push(i);
        }
    }
    let mut order: Vec<usize> = (0..tris.len()).collect();
    order.sort_by(|&a, &b| tris[b].2.total_cmp(&tris[a].2));
    let mut group = vec![usize::MAX; tris.len()];
    // (normal, offset, hull points on it, area)
    let mut facets: Vec<(Vector3<f64>, f64, Vec<usize>)> = Vec::new();
    for &seed in &order {
        if group[seed] != usize::MAX {
            continue;
        }
        let g = facets.len();
        let (n, d) = (tris[seed].1, tris[seed].1.dot(&pts[tris[seed].0[0]].coords));
        let on = |k: usize| (n.dot(&pts[k].coords) - d).abs() <= tol;
        let mut stack = vec![seed];
        group[seed] = g;
        let mut members = Vec::new();
        while let Some(t) = stack.pop() {
            members.extend_from_slice(&tris[t].0);
            for e in 0..3 {
                let (a, b) = (tris[t].0[e], tris[t].0[(e + 1) % 3]);
                for &u in by_edge.get(&(a.min(b), a.max(b))).into_iter().flatten() {
                    if group[u] == usize::MAX && tris[u].0.iter().all(|&k| on(k)) && tris[u].1.dot(&n) > 0.0 {
                        group[u] = g;
                        stack.push(u);
                    }
                }
            }
        }
        members.sort_unstable();
        members.dedup();
        facets.push((n, d, members));
    }
    // The most downward-facing first.
    let mut by_down: Vec<usize> = (0..facets.len()).collect();
    by_down.sort_by(|&a, &b| facets[a].0.z.total_cmp(&facets[b].0.z));
    for (done, f) in by_down.into_iter().enumerate() {
        let tried = done + 1;
        let (n, _, members) = &facets[f];
        let n = *n;
        // The supporting plane: the outermost hull point along n.
        let offset = hull_pts
            .iter()
            .map(|&k| n.dot(&pts[k].coords))
            .fold(f64::NEG_INFINITY, f64::max);
        let on_plane: Vec<usize> = hull_pts
            .iter()
            .copied()
            .filter(|&k| n.dot(&pts[k].coords) >= offset - tol)
            .collect();
        if on_plane.len() < 3 || members.is_empty() {
            continue;
        }
        let Some((polygon, area, margin)) = stable_polygon(&pts, &on_plane, &n, com) else {
            continue;
        };
        if margin < -1e-12 * diag {
            continue;
        }
        // Every candidate point on the inner side of the plane, and the support.
        let worst = pts
            .iter()
            .map(|p| n.dot(&p.coords))
            .fold(f64::NEG_INFINITY, f64::max);
        if worst > offset + tol {
            continue;
        }
        let mut support: Vec<usize> = (0..pts.len())
            .filter(|&k| n.dot(&pts[k].coords) >= offset - tol)
            .map(|k| cand[k])
            .collect();
        support.sort_unstable();
        support.dedup();
        return Ok(RestingFacet {
            normal: n,
            offset,
            support,
            polygon: polygon.into_iter().map(|k| cand[k]).collect(),
            area,
            margin,
            tried,
            tolerance: tol,
        });
    }
    Err(PlacementError::NoStableFacet {
        facets: facets.len(),
        x: com.x,
        y: com.y,
        z: com.z,
    })
}

/// An orthonormal basis (u, v) of the plane with normal `n`, with u × v = n.
fn plane_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = n.cross(&helper).normalize();
    let v = n.cross(&u);
    (u, v)
}

/// The convex polygon (indices into `pts`, counter-clockwise about `n`) of the points `on`,
/// its area and the signed distance of `com`'s projection from its edges (positive inside);
/// `None` if the points are collinear.
fn stable_polygon(
    pts: &[Point3<f64>],
    on: &[usize],
    n: &Vector3<f64>,
    com: &Point3<f64>,
) -> Option<(Vec<usize>, f64, f64)> {
    let (u, v) = plane_basis(n);
    let flat: Vec<Point2<f64>> = on
        .iter()
        .map(|&k| Point2::new(pts[k].coords.dot(&u), pts[k].coords.dot(&v)))
        .collect();
    let hull = convex_polygon(&flat);
    if hull.len() < 3 {
        return None;
    }
    let poly: Vec<Point2<f64>> = hull.iter().map(|&i| flat[i]).collect();
    let area = 0.5
        * (0..poly.len())
            .map(|i| {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                a.x * b.y - b.x * a.y
            })
            .sum::<f64>();
    // (NaN counts as no area.)
    if area.is_nan() || area <= 0.0 {
        return None;
    }
    let c = Point2::new(com.coords.dot(&u), com.coords.dot(&v));
    let margin = (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let e = b - a;
            let len = e.norm();
            // Counter-clockwise: the inside is to the left of every edge.
            (e.x * (c.y - a.y) - e.y * (c.x - a.x)) / len
        })
        .fold(f64::INFINITY, f64::min);
    Some((hull.iter().map(|&i| on[i]).collect(), area, margin))
}

/// Andrew's monotone chain: the convex hull of `p` counter-clockwise (indices), collinear
/// points dropped.
pub fn convex_polygon(p: &[Point2<f64>]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..p.len()).collect();
    idx.sort_by(|&a, &b| p[a].x.total_cmp(&p[b].x).then(p[a].y.total_cmp(&p[b].y)));
    idx.dedup_by(|a, b| p[*a] == p[*b]);
    if idx.len() < 3 {
        return idx;
    }
    let cross = |o: Point2<f64>, a: Point2<f64>, b: Point2<f64>| (a - o).perp(&(b - o));
    let mut lower: Vec<usize> = Vec::new();
    for &i in &idx {
        while lower.len() >= 2 && cross(p[lower[lower.len() - 2]], p[lower[lower.len() - 1]], p[i]) <= 0.0 {
            lower.pop();
        }
        lower.push(i);
    }
    let mut upper: Vec<usize> = Vec::new();
    for &i in idx.iter().rev() {
        while upper.len() >= 2 && cross(p[upper[upper.len() - 2]], p[upper[upper.len() - 1]], p[i]) <= 0.0 {
            upper.pop();
        }
        upper.push(i);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// The points of `p` on the boundary of its convex hull, counter-clockwise (indices): the
/// corners and the points on the edges between them (within `tol`).
pub fn hull_boundary(p: &[Point2<f64>], tol: f64) -> Vec<usize> {
    let corners = convex_polygon(p);
    if corners.len() < 3 {
        return corners;
    }
    let mut out = Vec::new();
    for i in 0..corners.len() {
        let (a, b) = (p[corners[i]], p[corners[(i + 1) % corners.len()]]);
        let e = b - a;
        let len = e.norm();
        // The points on edge a → b, ordered along it (a first, b left for the next edge).
        let mut on: Vec<(f64, usize)> = (0..p.len())
            .filter_map(|k| {
                let d = p[k] - a;
                let t = d.dot(&e) / (len * len);
                let off = (e.x * d.y - e.y * d.x).abs() / len;
                (off <= tol && (0.0..1.0).contains(&t)).then_some((t, k))
            })
            .collect();
        on.sort_by(|x, y| x.0.total_cmp(&y.0));
        out.extend(on.into_iter().map(|(_, k)| k));
    }
    out.dedup();
    out
}

/// Three support nodes that carry an object resting on z = 0: the triangle the thesis's
/// force-closure test puts its table contact at (its centre) and whose corners carry the
/// weight at first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TableTriangle {
    /// The three nodes.
    pub nodes: [usize; 3],
    /// The surface triangle with these nodes, when they are one.
    pub surface_triangle: Option<usize>,
}

/// The table triangle of an object resting on z = 0 with `support` nodes on the table: the
/// lowest surface triangle made of support nodes whose vertical projection contains the
/// centre of mass's (as the thesis rests a solid on one surface triangle); where none does (a
/// ring, feet, a base meshed coarsely), the triangle of support nodes on the support's convex
/// polygon whose smallest barycentric coordinate of the centre of mass is largest.
pub fn table_triangle(
    points: &[Point3<f64>],
    surface_triangles: &[[usize; 3]],
    support: &[usize],
    com: &Point3<f64>,
) -> Result<TableTriangle, PlacementError> {
    let n = points.len();
    let on: Vec<bool> = {
        let mut on = vec![false; n];
        for &k in support.iter().filter(|&&k| k < n) {
            on[k] = true;
        }
        on
    };
    let bary = |t: [usize; 3]| -> Option<[f64; 3]> {
        let [a, b, d] = t.map(|k| points[k]);
        let det = (b.x - a.x) * (d.y - a.y) - (d.x - a.x) * (b.y - a.y);
        if det.abs() < 1e-300 || !det.is_finite() {
            return None;
        }
        let l1 = ((b.x - com.x) * (d.y - com.y) - (d.x - com.x) * (b.y - com.y)) / det;
        let l2 = ((d.x - com.x) * (a.y - com.y) - (a.x - com.x) * (d.y - com.y)) / det;
        Some([l1, l2, 1.0 - l1 - l2])
    };
    let mut best: Option<(f64, usize)> = None;
    for (i, t) in surface_triangles.iter().enumerate() {
        if !t.iter().all(|&k| k < n && on[k]) {
            continue;
        }
        if let Some(l) = bary(*t)
            && l.iter().all(|&x| x >= -1e-12)
        {
            let z = l[0] * points[t[0]].z + l[1] * points[t[1]].z + l[2] * points[t[2]].z;
            if best.is_none_or(|(bz, _)| z < bz) {
                best = Some((z, i));
            }
        }
    }
    if let Some((_, i)) = best {
        return Ok(TableTriangle {
            nodes: surface_triangles[i],
            surface_triangle: Some(i),
        });
    }
    // Around the boundary of the support's convex polygon (its corners and the nodes on its
    // edges: a rectangle's corners alone make no triangle with its centre inside; at most 60
    // of them, evenly spread).
    let nodes: Vec<usize> = support.iter().copied().filter(|&k| k < n).collect();
    let flat: Vec<Point2<f64>> = nodes
        .iter()
        .map(|&k| Point2::new(points[k].x, points[k].y))
        .collect();
    let (lo, hi) = super::geometry::bounding_box(&flat);
    let tol = RESTING_TOL * (hi - lo).norm();
    let ring: Vec<usize> = hull_boundary(&flat, tol).into_iter().map(|i| nodes[i]).collect();
    let picked: Vec<usize> = if ring.len() > 60 {
        (0..60).map(|i| ring[i * ring.len() / 60]).collect()
    } else {
        ring
    };
    let mut top: Option<(f64, [usize; 3])> = None;
    for a in 0..picked.len() {
        for b in a + 1..picked.len() {
            for c in b + 1..picked.len() {
                let t = [picked[a], picked[b], picked[c]];
                if let Some(l) = bary(t) {
                    let m = l[0].min(l[1]).min(l[2]);
                    if m >= 0.0 && top.is_none_or(|(bm, _)| m > bm) {
                        top = Some((m, t));
                    }
                }
            }
        }
    }
    let (_, mut nodes3) = top.ok_or(PlacementError::NoTableTriangle { nodes: nodes.len() })?;
    // Counter-clockwise seen from above, as surface triangles of a base are seen from below
    // clockwise: keep the orientation of the projection positive.
    let [a, b, d] = nodes3.map(|k| points[k]);
    if (b.x - a.x) * (d.y - a.y) - (d.x - a.x) * (b.y - a.y) < 0.0 {
        nodes3.swap(1, 2);
    }
    Ok(TableTriangle {
        nodes: nodes3,
        surface_triangle: None,
    })
}

/// The signed-volume centroid of a closed, outward-oriented triangle surface.
pub fn surface_centroid(vertices: &[Point3<f64>], triangles: &[[usize; 3]]) -> Point3<f64> {
    let mut c = Vector3::zeros();
    let mut vol = 0.0;
    for t in triangles {
        let [a, b, d] = t.map(|k| vertices[k].coords);
        let v = a.dot(&b.cross(&d)) / 6.0;
        c += (a + b + d) * (v / 4.0);
        vol += v;
    }
    Point3::from(c / vol)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(tilt: bool) -> Vec<Point3<f64>> {
        let mut p = Vec::new();
        for i in 0..5 {
            for j in 0..5 {
                for k in 0..5 {
                    p.push(Point3::new(
                        i as f64 * 0.01,
                        j as f64 * 0.01,
                        k as f64 * 0.01 + 0.3,
                    ));
                }
            }
        }
        if tilt {
            let r = Rotation3::from_euler_angles(0.3, -0.2, 0.1);
            p.iter_mut().for_each(|q| *q = r * *q);
        }
        p
    }

    #[test]
    fn up_axis_rotations_take_the_axis_to_plus_z() {
        for up in UpAxis::ALL {
            let r = up.rotation();
            assert!((r * up.vector() - Vector3::z()).norm() < 1e-15, "{up}");
            assert!((r.matrix().determinant() - 1.0).abs() < 1e-15);
        }
        let p = UpAxis::Y.rotation() * Point3::new(1.0, 2.0, 3.0);
        assert!((p - Point3::new(1.0, -3.0, 2.0)).norm() < 1e-15);
    }

    #[test]
    fn units_parse_and_suggest_a_hand_sized_unit() {
        assert_eq!("mm".parse::<Unit>(), Ok(Unit::Mm));
        assert!("feet".parse::<Unit>().is_err());
        assert_eq!("-y".parse::<UpAxis>(), Ok(UpAxis::NegY));
        // A 90 mm part read as metres is 90 m across: millimetres make it hand-sized.
        assert_eq!(Unit::M.suggestion(90.0), Some(Unit::Mm));
        assert_eq!(Unit::M.suggestion(0.09), None);
        // 0.5 mm read as mm: metres would give 0.5 m.
        assert_eq!(Unit::Mm.suggestion(0.0005), Some(Unit::M));
    }

    #[test]
    fn a_cube_on_its_base_is_set_down_on_the_table_and_then_rests_as_it_is() {
        let p = cube(false);
        let all: Vec<usize> = (0..p.len()).collect();
        let com = Point3::new(0.02, 0.02, 0.32);
        let f = resting_facet(&p, &all, &com).unwrap();
        assert!(f.is_horizontal());
        assert_eq!(f.support.len(), 25);
        assert!((f.margin - 0.02).abs() < 1e-12);
        // Its base is at z = 0.3: it is moved down onto the table (not turned) and centred.
        assert!(!f.rests_as_it_is());
        let (iso, moved) = f.rest_motion(&com);
        assert!(moved);
        assert_eq!(iso.rotation, UnitQuaternion::identity());
        assert!((iso * com - Point3::new(0.0, 0.0, 0.02)).norm() < 1e-15);
        // On the table it rests as it is.
        let q: Vec<Point3<f64>> = p.iter().map(|x| iso * x).collect();
        let g = resting_facet(&q, &all, &(iso * com)).unwrap();
        assert!(g.rests_as_it_is());
        assert_eq!(g.rest_motion(&(iso * com)), (Isometry3::identity(), false));
    }

    #[test]
    fn a_tilted_cube_is_set_down_on_a_face_with_its_centre_on_the_axis() {
        let p = cube(true);
        let all: Vec<usize> = (0..p.len()).collect();
        let com = Point3::from(p.iter().map(|q| q.coords).sum::<Vector3<f64>>() / p.len() as f64);
        let f = resting_facet(&p, &all, &com).unwrap();
        assert_eq!(f.support.len(), 25);
        let (iso, moved) = f.rest_motion(&com);
        assert!(moved);
        let q: Vec<Point3<f64>> = p.iter().map(|x| iso * x).collect();
        let zmin = q.iter().map(|x| x.z).fold(f64::INFINITY, f64::min);
        assert!(zmin.abs() < 1e-15);
        for &k in &f.support {
            assert!(q[k].z.abs() < 1e-15);
        }
        let c = iso * com;
        assert!(c.x.abs() < 1e-15 && c.y.abs() < 1e-15);
    }

    #[test]
    fn a_leaning_object_does_not_rest_on_its_base() {
        // An oblique prism: the unit square at z = 0 and the same square shifted by 3 along x
        // at z = 1. Its centre of mass projects outside the base, so it lies down on the
        // sloped face whose outward normal is (1, 0, −3)/√10.
        let mut p = Vec::new();
        for (dx, z) in [(0.0, 0.0), (3.0, 1.0)] {
            for (x, y) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
                p.push(Point3::new(x + dx, y, z));
            }
        }
        let all: Vec<usize> = (0..p.len()).collect();
        let com = Point3::new(2.0, 0.5, 0.5);
        let f = resting_facet(&p, &all, &com).unwrap();
        assert!(!f.is_horizontal());
        assert!((f.normal - Vector3::new(1.0, 0.0, -3.0) / 10f64.sqrt()).norm() < 1e-12);
        // The bottom edge x = 1 and the top edge x = 4.
        assert_eq!(f.support, vec![1, 2, 5, 6]);
        assert!(f.margin > 0.0);
        assert_eq!(f.tried, 2);
        let (iso, moved) = f.rest_motion(&com);
        assert!(moved);
        let zmin = p.iter().map(|x| (iso * x).z).fold(f64::INFINITY, f64::min);
        assert!(zmin.abs() < 1e-14);
    }

    #[test]
    fn a_table_triangle_around_a_hole_in_a_rectangular_base_holds_the_centre_well_inside() {
        // The support of a block with a vertical through hole: the edges of a 9 × 5 base, 1
        // apart, and no surface triangle under the centre (4.5, 2.5).
        let mut p = Vec::new();
        for i in 0..=9 {
            for j in 0..=5 {
                if i == 0 || i == 9 || j == 0 || j == 5 {
                    p.push(Point3::new(i as f64, j as f64, 0.0));
                }
            }
        }
        let support: Vec<usize> = (0..p.len()).collect();
        let t = table_triangle(&p, &[], &support, &Point3::new(4.5, 2.5, 1.0)).unwrap();
        let [a, b, c] = t.nodes.map(|k| p[k]);
        let centre = (a.coords + b.coords + c.coords) / 3.0;
        // Corners alone give at best a triangle with the centre on its edge.
        assert!(
            (centre.xy() - nalgebra::Vector2::new(4.5, 2.5)).norm() < 1.0,
            "{centre}"
        );
    }

    #[test]
    fn a_table_triangle_on_a_ring_surrounds_the_centre_of_mass() {
        // A ring of 12 support nodes around the centre of mass, no surface triangle under it.
        let mut p: Vec<Point3<f64>> = (0..12)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / 12.0;
                Point3::new(a.cos(), a.sin(), 0.0)
            })
            .collect();
        p.push(Point3::new(0.0, 0.0, 1.0));
        let support: Vec<usize> = (0..12).collect();
        let t = table_triangle(&p, &[], &support, &Point3::new(0.0, 0.0, 0.5)).unwrap();
        assert_eq!(t.surface_triangle, None);
        let [a, b, c] = t.nodes.map(|k| p[k]);
        let centre = (a.coords + b.coords + c.coords) / 3.0;
        assert!(centre.xy().norm() < 0.2);
    }
}
