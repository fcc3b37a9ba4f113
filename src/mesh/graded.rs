//! Graded isosurface stuffing: the stencils of [`super::stuffing`] on a background mesh that
//! is fine where the surface needs it and coarse inside.
//!
//! 1. Background: the BCC lattice of spacing H (`--size`), refined by conforming longest-edge
//!    bisection (Rivara's longest-edge propagation path, ties between equal edges broken by a
//!    global order on the edges' integer end coordinates, so that every tetrahedron sharing an
//!    edge bisects it the same way and the mesh stays conforming). Bisection of BCC
//!    tetrahedra cycles through four similarity classes (the BCC tetrahedron, its half, the
//!    Kuhn tetrahedron and its half; every third generation is a BCC tetrahedron at half the
//!    scale), whose dihedral angles all lie between 45° and 120°.
//! 2. Sizing: a target edge length per surface triangle, [`THICKNESS_FACTOR`] × the local
//!    thickness (a ray cast from the triangle's centroid along its inward normal to the
//!    opposite side of the surface), clamped to `[min size, H]`. A background tetrahedron is
//!    bisected while its longest edge exceeds the target of the nearest surface triangle
//!    plus [`GRADING`] × its distance from the surface: small at thin walls and small
//!    features, growing inside up to H.
//! 3. Stuffing: f at the background vertices, cut points on crossing edges, warping with the
//!    threshold [`GRADED_ALPHA`] of the edge length, and the stencils of
//!    the uniform mesher's stencils. A quadrilateral a cut leaves on a face is split along its
//!    shorter diagonal (a rule that looks only at the face, so both tetrahedra sharing it
//!    agree); a prism whose three side diagonals turn cyclically gets a vertex at its centroid
//!    and eight tetrahedra.
//! 4. Repair: where the result folds, pinches (two sheets touching), falls into pieces or has a
//!    dihedral angle below [`GRADED_DIHEDRAL_BOUNDS_DEG`], the background is bisected around the
//!    trouble and stuffed again, a few rounds at most.
//! 5. Coarsening ([`super::coarsen`]): vertices removed by quality-bounded edge collapse, so
//!    that a thin wall, resolved by small elements in step 2, keeps two elements across it but
//!    gets flat elements up to H long along it.
//!
//! Labelle and Shewchuk's dihedral bounds are proven for their uniform lattice and their
//! graded octree, not for this background, so the bounds here are measured: see
//! [`GRADED_DIHEDRAL_BOUNDS_DEG`] and the tests.

use rustc_hash::FxHashMap as HashMap;

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use super::TetMesh3d;
use super::coarsen::coarsen;
use super::limits::check_count;
use super::stuffing::{Sign, Stencils, check_lattice, stencil, tets_around_black_edge};
use super::tet_error::TetMeshError;
use super::tet_mesh::orient3d;
use super::tet_quality::tet_quality;

/// Target element size as a fraction of the local wall thickness (two or more elements
/// through every wall).
pub const THICKNESS_FACTOR: f64 = 0.5;
/// A tetrahedron is bisected when its longest edge exceeds this multiple of the target size
/// (one bisection shortens the longest edge by a factor between 0.71 and 1, so targets just
/// under the size would otherwise halve the elements of walls barely thinner than 2 H).
pub const REFINE_SLACK: f64 = 1.25;
/// How fast the target size grows with the distance from the surface.
pub const GRADING: f64 = 0.5;
/// Warping threshold of the graded background, as a fraction of the edge's length.
pub const GRADED_ALPHA: f64 = 0.3;
/// The dihedral-angle range (degrees) graded stuffing aims for: a stuffing with a smaller angle
/// is refined around it and stuffed again (see the module's step 4). It is measured, not proven:
/// when the repair rounds run out the last valid mesh is returned with its quality reported
/// (on the corpus, `softgrasp bench mesh`, the smallest angle is 10.0°). Coarsening keeps the
/// tetrahedra it changes within [`super::COARSEN_DIHEDRAL_BOUNDS_DEG`], inside these bounds.
pub const GRADED_DIHEDRAL_BOUNDS_DEG: (f64, f64) = (10.0, 165.0);

/// Integer steps per half lattice spacing: midpoints stay exact for 60 bisections.
const SCALE: i64 = 1 << 20;

/// Largest number of background tetrahedra.
const MAX_BACKGROUND: usize = 12_000_000;

/// The sizing of a graded mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grading {
    /// Largest element edge (m): the background lattice's spacing.
    pub max_size: f64,
    /// Smallest element edge (m) the sizing may ask for.
    pub min_size: f64,
}

/// What graded stuffing made, besides the mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct GradedReport {
    /// Shortest and longest edge of the background mesh where it meets the solid (m).
    pub background_edges: (f64, f64),
    /// Prisms that needed a centroid vertex.
    pub steiner_points: usize,
    /// Vertices the coarsening pass ([`super::coarsen`]) removed from the stuffing.
    pub collapsed: usize,
}

/// A surface to be meshed: the signed function and the sizing.
pub(crate) trait GradedSurface: Sync {
    /// Signed distance (negative inside) and the nearest triangle.
    fn signed_distance(&self, p: &Point3<f64>) -> (f64, usize);
    /// The element size wanted at `p`, whose signed distance is `d` and nearest triangle
    /// `tri`.
    fn target_size(&self, p: &Point3<f64>, d: f64, tri: usize) -> f64;
    /// The outward unit normal of surface triangle `tri`.
    fn normal(&self, tri: usize) -> Vector3<f64>;
    /// Where f changes sign on the segment `a`–`b` (f(a) = `fa`, f(b) = `fb` of opposite
    /// signs), as the fraction of the way from `a`.
    fn cut(&self, a: &Point3<f64>, b: &Point3<f64>, fa: f64, fb: f64) -> f64;
}

type Key = (i64, [i64; 3], [i64; 3]);

/// The background: integer coordinates (one step = `unit`), tetrahedra, and for every edge
/// the live tetrahedra around it.
struct Background {
    origin: Point3<f64>,
    unit: f64,
    coords: Vec<[i64; 3]>,
    at: HashMap<[i64; 3], u32>,
    tets: Vec<[u32; 4]>,
    alive: Vec<bool>,
    edges: HashMap<(u32, u32), Vec<u32>>,
}

fn pair(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

impl Background {
    fn vertex(&mut self, c: [i64; 3]) -> u32 {
        if let Some(&v) = self.at.get(&c) {
            return v;
        }
        let v = self.coords.len() as u32;
        self.coords.push(c);
        self.at.insert(c, v);
        v
    }

    fn position(&self, v: u32) -> Point3<f64> {
        let c = self.coords[v as usize];
        Point3::new(
            self.origin.x + self.unit * c[0] as f64,
            self.origin.y + self.unit * c[1] as f64,
            self.origin.z + self.unit * c[2] as f64,
        )
    }

    /// A total order on edges: length, then the end coordinates.
    fn key(&self, a: u32, b: u32) -> Key {
        let (ca, cb) = (self.coords[a as usize], self.coords[b as usize]);
        let d = [0, 1, 2].map(|k| cb[k] - ca[k]);
        let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let (lo, hi) = if ca <= cb { (ca, cb) } else { (cb, ca) };
        (len2, lo, hi)
    }

    /// The edge a tetrahedron is bisected at: its longest, ties broken by [`Self::key`].
    fn refinement_edge(&self, t: u32) -> (u32, u32) {
        let v = self.tets[t as usize];
        let mut best = (v[0], v[1]);
        let mut best_key = self.key(v[0], v[1]);
        for (i, j) in [(0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
            let k = self.key(v[i], v[j]);
            if k > best_key {
                best_key = k;
                best = (v[i], v[j]);
            }
        }
        pair(best.0, best.1)
    }

    fn add(&mut self, t: [u32; 4]) {
        let id = self.tets.len() as u32;
        self.tets.push(t);
        self.alive.push(true);
        for (i, j) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
            self.edges.entry(pair(t[i], t[j])).or_default().push(id);
        }
    }

    fn kill(&mut self, id: u32) {
        self.alive[id as usize] = false;
        let t = self.tets[id as usize];
        for (i, j) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
            let e = pair(t[i], t[j]);
            if let Some(list) = self.edges.get_mut(&e) {
                if let Some(k) = list.iter().position(|&x| x == id) {
                    list.swap_remove(k);
                }
                if list.is_empty() {
                    self.edges.remove(&e);
                }
            }
        }
    }

    /// Bisects edge `e` in every tetrahedron around it, first bisecting (recursively) the
    /// longer refinement edges of neighbours that would otherwise be split elsewhere.
    fn bisect(&mut self, e: (u32, u32)) {
        loop {
            let Some(list) = self.edges.get(&e) else {
                return;
            };
            let blocker = list.iter().map(|&t| self.refinement_edge(t)).find(|&r| r != e);
            match blocker {
                Some(r) => self.bisect(r),
                None => break,
            }
        }
        let Some(list) = self.edges.get(&e).cloned() else {
            return;
        };
        let (ca, cb) = (self.coords[e.0 as usize], self.coords[e.1 as usize]);
        let m = self.vertex([0, 1, 2].map(|k| (ca[k] + cb[k]) / 2));
        for t in list {
            let v = self.tets[t as usize];
            self.kill(t);
            self.add(v.map(|x| if x == e.1 { m } else { x }));
            self.add(v.map(|x| if x == e.0 { m } else { x }));
        }
    }

    fn longest_edge(&self, t: u32) -> f64 {
        let (a, b) = self.refinement_edge(t);
        (self.key(a, b).0 as f64).sqrt() * self.unit
    }

    fn centroid(&self, t: u32) -> Point3<f64> {
        let v = self.tets[t as usize];
        let s = v
            .iter()
            .fold(nalgebra::Vector3::zeros(), |s, &x| s + self.position(x).coords);
        Point3::from(s / 4.0)
    }
}

/// Meshes the region f ≤ 0 of `surface` inside the box `lo`–`hi` by graded isosurface
/// stuffing: lattice spacing `grading.max_size` with a corner at `anchor`, refined to the
/// surface's target sizes.
pub(crate) fn stuff_graded(
    surface: &dyn GradedSurface,
    lo: Point3<f64>,
    hi: Point3<f64>,
    anchor: Point3<f64>,
    grading: &Grading,
    volume_estimate: f64,
) -> Result<(TetMesh3d, GradedReport), TetMeshError> {
    let (mesh, mut report) = stuff_refined(surface, lo, hi, anchor, grading, volume_estimate)?;
    let near = |p: &Point3<f64>| {
        let (d, tri) = surface.signed_distance(p);
        (d, surface.normal(tri))
    };
    let (positions, tets, collapsed) = coarsen(
        mesh.vertices().to_vec(),
        mesh.tets().to_vec(),
        &near,
        grading.max_size,
    );
    // The collapses keep the mesh a manifold solid with positive tetrahedra (they do not test
    // the surface against distant parts of itself, a slot narrower than 2 % of an edge); should
    // the result not be a valid solid, the stuffing stands (and `collapsed` says 0).
    if check_solid(&positions, &tets).is_err() {
        return Ok((mesh, report));
    }
    match TetMesh3d::new(positions, tets) {
        Ok(coarse) => {
            report.collapsed = collapsed;
            Ok((coarse, report))
        }
        Err(_) => Ok((mesh, report)),
    }
}

/// Graded stuffing before coarsening: the refined background, stuffed and repaired.
fn stuff_refined(
    surface: &dyn GradedSurface,
    lo: Point3<f64>,
    hi: Point3<f64>,
    anchor: Point3<f64>,
    grading: &Grading,
    volume_estimate: f64,
) -> Result<(TetMesh3d, GradedReport), TetMeshError> {
    let h = grading.max_size;
    check_count("graded isosurface stuffing", 12.0 * volume_estimate / h.powi(3))?;
    check_lattice(
        "graded stuffing background",
        lo,
        hi,
        h,
        12.0,
        MAX_BACKGROUND as u64,
    )?;
    // The BCC lattice in doubled coordinates × SCALE: corners even, centres odd.
    let imin: [i64; 3] = [0, 1, 2].map(|k| ((lo[k] - anchor[k]) / h).floor() as i64 - 1);
    let imax: [i64; 3] = [0, 1, 2].map(|k| ((hi[k] - anchor[k]) / h).ceil() as i64 + 1);
    let mut bg = Background {
        origin: anchor,
        unit: 0.5 * h / SCALE as f64,
        coords: Vec::new(),
        at: HashMap::default(),
        tets: Vec::new(),
        alive: Vec::new(),
        edges: HashMap::default(),
    };
    for i in imin[0]..=imax[0] {
        for j in imin[1]..=imax[1] {
            for k in imin[2]..=imax[2] {
                let d = [2 * i, 2 * j, 2 * k];
                for axis in 0..3 {
                    if d[axis] + 2 > 2 * imax[axis] {
                        continue;
                    }
                    for t in tets_around_black_edge(d, axis) {
                        let v = t.map(|c| bg.vertex(c.map(|x| x * SCALE)));
                        bg.add(v);
                    }
                }
            }
        }
    }

    // Refinement: a worklist of tetrahedra to look at; what a bisection creates is looked at
    // again.
    let needs = |bg: &Background, t: u32| -> bool {
        let len = bg.longest_edge(t);
        if len <= grading.min_size * 1.0001 {
            return false;
        }
        let c = bg.centroid(t);
        let (d, tri) = surface.signed_distance(&c);
        if d > len {
            return false; // outside the solid, away from its surface
        }
        len > REFINE_SLACK * surface.target_size(&c, d, tri)
    };
    let all: Vec<u32> = (0..bg.tets.len() as u32).collect();
    bg.refine(all, |bg, t| needs(bg, t))?;

    // Stuffing; where the result is not a valid solid (folded tetrahedra, two sheets touching,
    // pieces split off) or has tetrahedra below the dihedral bound, the background is refined
    // around the trouble and stuffed again.
    let mut cache = StuffCache::default();
    // The last valid stuffing that still had slivers.
    let mut valid: Option<(TetMesh3d, GradedReport)> = None;
    for _ in 0..REPAIR_ROUNDS {
        let (points, error) = match stuff_background(&bg, surface, &mut cache) {
            Ok((mesh, report, slivers)) if slivers.is_empty() => return Ok((mesh, report)),
            Ok((mesh, report, slivers)) => {
                valid = Some((mesh, report));
                (slivers, None)
            }
            Err(Trouble { points, error }) => (points, Some(error)),
        };
        let floor = 0.5 * grading.min_size;
        // The trouble spots by grid cell of twice the size (a tetrahedron looks at most two of
        // its edges, so at most one cell, away).
        let cell = |p: &Point3<f64>| [0, 1, 2].map(|k| (p[k] / (2.0 * h)).floor() as i64);
        let mut grid: HashMap<[i64; 3], Vec<Point3<f64>>> = HashMap::default();
        for p in &points {
            grid.entry(cell(p)).or_default().push(*p);
        }
        let near = |bg: &Background, t: u32| {
            let len = bg.longest_edge(t);
            if len <= floor {
                return false;
            }
            let c = bg.centroid(t);
            let k = cell(&c);
            (-1..=1).any(|i| {
                (-1..=1).any(|j| {
                    (-1..=1).any(|l| {
                        grid.get(&[k[0] + i, k[1] + j, k[2] + l])
                            .is_some_and(|ps| ps.iter().any(|p| (p - c).norm() < 2.0 * len))
                    })
                })
            })
        };
        let candidates: Vec<u32> = (0..bg.tets.len() as u32)
            .filter(|&t| bg.alive[t as usize] && near(&bg, t))
            .collect();
        if candidates.is_empty() {
            // Nothing left to refine: the background is the one just stuffed, so its result
            // stands (the last valid mesh, else why not).
            match (valid.take(), error) {
                (Some(done), _) => return Ok(done),
                (None, Some(e)) => return Err(e),
                (None, None) => break,
            }
        }
        bg.refine(candidates, near)?;
    }
    // Out of rounds: the last stuffing if it is valid, else the last valid one with its
    // slivers, else why not.
    match stuff_background(&bg, surface, &mut cache) {
        Ok((mesh, report, _)) => Ok((mesh, report)),
        Err(t) => valid.map(Ok).unwrap_or(Err(t.error)),
    }
}

/// Rounds of refinement around an invalid stuffing before giving up.
const REPAIR_ROUNDS: usize = 6;

/// Why a stuffing is not a valid solid, and where.
struct Trouble {
    points: Vec<Point3<f64>>,
    error: TetMeshError,
}

impl Background {
    /// Bisects, starting from `work`, every tetrahedron `needs` says must be refined,
    /// looking again at what each bisection creates.
    fn refine(
        &mut self,
        mut work: Vec<u32>,
        needs: impl Fn(&Background, u32) -> bool,
    ) -> Result<(), TetMeshError> {
        while let Some(t) = work.pop() {
            if !self.alive[t as usize] || !needs(self, t) {
                continue;
            }
            let before = self.tets.len();
            self.bisect(self.refinement_edge(t));
            if self.tets.len() > MAX_BACKGROUND {
                return Err(TetMeshError::TooLarge {
                    what: "graded stuffing background",
                    count: self.tets.len() as u64,
                    limit: MAX_BACKGROUND as u64,
                });
            }
            work.extend((before as u32..self.tets.len() as u32).filter(|&c| self.alive[c as usize]));
        }
        Ok(())
    }
}

/// f at the background vertices and the cut points of edges, kept between the rounds of
/// repair (refinement only adds vertices and edges).
#[derive(Default)]
struct StuffCache {
    value: Vec<f64>,
    cut: HashMap<(u32, u32), f64>,
}

/// A valid stuffing, with the centroids of its tetrahedra below the dihedral bound.
type Stuffed = (TetMesh3d, GradedReport, Vec<Point3<f64>>);

/// Isosurface stuffing of the region f ≤ 0 on the background `bg`.
fn stuff_background(
    bg: &Background,
    surface: &dyn GradedSurface,
    cache: &mut StuffCache,
) -> Result<Stuffed, Trouble> {
    // Stuffing on the background.
    let n = bg.coords.len();
    let reference: Vec<Point3<f64>> = (0..n as u32).map(|v| bg.position(v)).collect();
    let known = cache.value.len();
    let fresh: Vec<f64> = reference[known..]
        .par_iter()
        .map(|p| surface.signed_distance(p).0)
        .collect();
    cache.value.extend(fresh);
    let value = &cache.value;
    if let Some(v) = value.iter().position(|x| x.is_nan()) {
        let p = reference[v];
        return Err(Trouble {
            points: Vec::new(),
            error: TetMeshError::NonFiniteCoordinate {
                vertex: v,
                x: p.x,
                y: p.y,
                z: p.z,
            },
        });
    }
    let mut sign: Vec<Sign> = value.iter().map(|&x| Sign::of(x)).collect();
    let mut crossing: Vec<(u32, u32)> = bg
        .edges
        .keys()
        .copied()
        .filter(|&(a, b)| {
            let (sa, sb) = (sign[a as usize], sign[b as usize]);
            (sa == Sign::Neg && sb == Sign::Pos) || (sa == Sign::Pos && sb == Sign::Neg)
        })
        .collect();
    crossing.sort_unstable();
    let cuts: Vec<(f64, Point3<f64>)> = crossing
        .par_iter()
        .map(|&(a, b)| {
            let (pa, pb) = (reference[a as usize], reference[b as usize]);
            let t = cache
                .cut
                .get(&(a, b))
                .copied()
                .unwrap_or_else(|| surface.cut(&pa, &pb, value[a as usize], value[b as usize]));
            (t, pa + (pb - pa) * t)
        })
        .collect();
    for (&e, c) in crossing.iter().zip(&cuts) {
        cache.cut.insert(e, c.0);
    }
    let mut alive = vec![true; cuts.len()];
    let mut incident: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (ci, &(a, b)) in crossing.iter().enumerate() {
        incident[a as usize].push(ci);
        incident[b as usize].push(ci);
    }
    let mut positions = reference.clone();
    for v in 0..n {
        let mut best: Option<(f64, usize)> = None;
        for &ci in &incident[v] {
            if !alive[ci] {
                continue;
            }
            let (a, _) = crossing[ci];
            let frac = if a as usize == v {
                cuts[ci].0
            } else {
                1.0 - cuts[ci].0
            };
            if frac < GRADED_ALPHA && best.is_none_or(|(bf, _)| frac < bf) {
                best = Some((frac, ci));
            }
        }
        if let Some((_, ci)) = best {
            positions[v] = cuts[ci].1;
            sign[v] = Sign::Zero;
            for &cj in &incident[v] {
                alive[cj] = false;
            }
        }
    }
    let mut reference = reference;
    let mut cut_of = HashMap::default();
    for (ci, &(a, b)) in crossing.iter().enumerate() {
        if alive[ci] {
            cut_of.insert((a as usize, b as usize), positions.len());
            positions.push(cuts[ci].1);
            reference.push(cuts[ci].1);
        }
    }
    let mut st = GradedStuffer {
        sign,
        cut_of,
        reference,
        positions,
        tets: Vec::new(),
        folded: Vec::new(),
        steiner: 0,
    };
    let (mut shortest, mut longest) = (f64::INFINITY, 0.0f64);
    for t in 0..bg.tets.len() {
        if !bg.alive[t] {
            continue;
        }
        let v = bg.tets[t].map(|x| x as usize);
        if v.iter().all(|&x| st.sign[x] == Sign::Pos) {
            continue;
        }
        let before = st.tets.len();
        stencil(&mut st, v);
        if st.tets.len() > before {
            let (a, b) = bg.refinement_edge(t as u32);
            longest = longest.max((bg.key(a, b).0 as f64).sqrt() * bg.unit);
            for (i, j) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
                let k = bg.key(v[i] as u32, v[j] as u32).0 as f64;
                shortest = shortest.min(k.sqrt() * bg.unit);
            }
        }
    }
    if !st.folded.is_empty() {
        return Err(Trouble {
            points: st.folded.clone(),
            error: TetMeshError::InvalidParameter {
                name: "min-size",
                value: shortest,
                why: "the surface has features smaller than the smallest element size (stuffed tetrahedra fold); use a smaller --min-size",
            },
        });
    }
    let report = GradedReport {
        background_edges: (shortest, longest),
        steiner_points: st.steiner,
        collapsed: 0,
    };
    check_solid(&st.positions, &st.tets)?;
    let slivers: Vec<Point3<f64>> = st
        .tets
        .par_iter()
        .filter_map(|t| {
            let p = t.map(|v| st.positions[v]);
            (tet_quality(&p).min_dihedral_deg < GRADED_DIHEDRAL_BOUNDS_DEG.0)
                .then(|| Point3::from((p[0].coords + p[1].coords + p[2].coords + p[3].coords) / 4.0))
        })
        .collect();
    let mesh = TetMesh3d::from_raw(st.positions.clone(), st.tets.clone()).map_err(|error| {
        let used = used_vertices(st.positions.len(), &st.tets);
        let at = |k: usize| used.get(k).map(|&v| st.positions[v]);
        let points = match &error {
            TetMeshError::NonManifoldVertex { x, y, z, .. } => vec![Point3::new(*x, *y, *z)],
            TetMeshError::NonManifoldEdge { a, b, .. } => at(*a).into_iter().chain(at(*b)).collect(),
            _ => Vec::new(),
        };
        Trouble { points, error }
    })?;
    Ok((mesh, report, slivers))
}

/// The vertices the tetrahedra use, in index order (how [`TetMesh3d::from_raw`] renumbers).
fn used_vertices(n: usize, tets: &[[usize; 4]]) -> Vec<usize> {
    let mut used = vec![false; n];
    for t in tets {
        for &v in t {
            used[v] = true;
        }
    }
    (0..n).filter(|&v| used[v]).collect()
}

/// One connected piece, or the vertices of the smaller pieces as the trouble.
fn check_solid(positions: &[Point3<f64>], tets: &[[usize; 4]]) -> Result<(), Trouble> {
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    let mut parent: Vec<usize> = (0..positions.len()).collect();
    for t in tets {
        for k in 1..4 {
            let (a, b) = (find(&mut parent, t[0]), find(&mut parent, t[k]));
            if a != b {
                parent[a] = b;
            }
        }
    }
    let used = used_vertices(positions.len(), tets);
    let mut count: HashMap<usize, usize> = HashMap::default();
    for &v in &used {
        *count.entry(find(&mut parent, v)).or_default() += 1;
    }
    if count.len() <= 1 {
        return Ok(());
    }
    let biggest = count
        .iter()
        .max_by_key(|(_, n)| **n)
        .map(|(r, _)| *r)
        .unwrap_or(0);
    let mut points: Vec<Point3<f64>> = used
        .iter()
        .filter(|&&v| find(&mut parent, v) != biggest)
        .map(|&v| positions[v])
        .collect();
    points.truncate(400);
    Err(Trouble {
        points,
        error: TetMeshError::Disconnected {
            components: count.len(),
        },
    })
}

struct GradedStuffer {
    sign: Vec<Sign>,
    cut_of: HashMap<(usize, usize), usize>,
    /// Unwarped positions (background vertices, then cut points and centroid vertices).
    reference: Vec<Point3<f64>>,
    positions: Vec<Point3<f64>>,
    tets: Vec<[usize; 4]>,
    /// Centroids of tetrahedra that warping folded.
    folded: Vec<Point3<f64>>,
    steiner: usize,
}

impl Stencils for GradedStuffer {
    fn sign(&self, v: usize) -> Sign {
        self.sign[v]
    }

    fn cut(&self, a: usize, b: usize) -> usize {
        self.cut_of[&(a.min(b), a.max(b))]
    }

    fn emit(&mut self, t: [usize; 4]) {
        let r = t.map(|v| self.reference[v]);
        let mut t = t;
        if orient3d(&r[0], &r[1], &r[2], &r[3]) < 0.0 {
            t.swap(2, 3);
        }
        let p = t.map(|v| self.positions[v]);
        if orient3d(&p[0], &p[1], &p[2], &p[3]) <= 0.0 {
            self.folded.push(Point3::from(
                (p[0].coords + p[1].coords + p[2].coords + p[3].coords) / 4.0,
            ));
        }
        self.tets.push(t);
    }

    /// The shorter diagonal of the quadrilateral `n1 n2 c(n2, p) c(n1, p)`; on a tie, the one
    /// from the inside vertex with the smaller index.
    fn diagonal_from_n1(&self, n1: usize, n2: usize, p: usize) -> bool {
        let (c1, c2) = (self.cut(n1, p), self.cut(n2, p));
        let d1 = (self.positions[n1] - self.positions[c2]).norm_squared();
        let d2 = (self.positions[n2] - self.positions[c1]).norm_squared();
        if d1 == d2 { n1 < n2 } else { d1 < d2 }
    }

    fn position(&self, v: usize) -> Point3<f64> {
        self.positions[v]
    }

    fn unsplittable(&mut self, a: [usize; 3], b: [usize; 3], diag: [bool; 3]) {
        let six = [a[0], a[1], a[2], b[0], b[1], b[2]];
        let mean = |pts: &[Point3<f64>]| {
            Point3::from(
                six.iter()
                    .fold(nalgebra::Vector3::zeros(), |s, &v| s + pts[v].coords)
                    / 6.0,
            )
        };
        let (r, p) = (mean(&self.reference), mean(&self.positions));
        let s = self.positions.len();
        self.reference.push(r);
        self.positions.push(p);
        self.steiner += 1;
        self.emit([s, a[0], a[1], a[2]]);
        self.emit([s, b[0], b[1], b[2]]);
        for i in 0..3 {
            let j = (i + 1) % 3;
            if diag[i] {
                self.emit([s, a[i], a[j], b[j]]);
                self.emit([s, a[i], b[j], b[i]]);
            } else {
                self.emit([s, a[i], a[j], b[i]]);
                self.emit([s, a[j], b[j], b[i]]);
            }
        }
    }
}
