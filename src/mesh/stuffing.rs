//! Isosurface stuffing (Labelle & Shewchuk, "Isosurface Stuffing: Fast Tetrahedral Meshes
//! with Good Dihedral Angles", SIGGRAPH 2007): a tetrahedral mesh of the region f ≤ 0 of a
//! signed function f (negative inside, zero on the surface, positive outside).
//!
//! 1. The body-centred cubic (BCC) lattice of spacing h: the corners of a cubic grid and the
//!    centres of its cubes. Its tetrahedra each have two "black" edges of length h (between
//!    neighbouring corners, or neighbouring centres) and four "red" edges of length √3 h / 2
//!    (corner to centre); uncut they have dihedral angles of 60° and 90° only.
//! 2. f at every lattice vertex; on every edge whose ends have opposite signs, the cut point
//!    where f = 0 (found by safeguarded regula falsi on f along the edge).
//! 3. Warping: a lattice vertex that a cut point on one of its edges lies closer to than
//!    α·|edge| (α = 0.24999 on black edges, 0.41189 on red ones) moves onto the nearest such
//!    cut point and becomes a surface vertex (f = 0); the cut points of its edges are
//!    dropped. Warping removes the slivers that cutting close to a vertex would create.
//! 4. Stencils: each lattice tetrahedron with at least one inside vertex keeps the part where
//!    (the piecewise-linear) f ≤ 0, split into at most three tetrahedra; one with no inside
//!    vertex is dropped (also when all four lie on the surface: it would be a sliver along
//!    it). A quadrilateral that a cut leaves on a lattice face is split by a rule that looks
//!    only at that face, so the two tetrahedra sharing it agree: by the colour of the face's
//!    edges, and where the face is symmetric (its inside edge black) by a parity rule, the
//!    diagonal leaving the inside vertex with even lattice coordinate along that edge. The
//!    quadrilateral a cut leaves inside a tetrahedron takes the better-shaped diagonal.
//!
//! With these α Labelle and Shewchuk prove the dihedral angles of their stencils lie between
//! 10.78° and 164.74°. Our face rules are our own consistent choice (the paper's figures were
//! not at hand), so the bound is checked, not inherited: the tests sweep the built-in curved
//! solids over every size they accept and 40 random spheres and ellipsoids, and the measured
//! angles stay within about 16.6°–152.6°. On a lattice too coarse for the surface (a sphere
//! of radius 2 h) angles down to 9.8° were seen; see
//! [`SolidShape::max_quality_size`](super::SolidShape::max_quality_size).

use std::collections::HashMap;

use nalgebra::Point3;
use rayon::prelude::*;

use super::TetMesh3d;
use super::limits::{check_count, check_estimate};
use super::tet_error::TetMeshError;
use super::tet_mesh::orient3d;

/// Warping threshold on black (long, length h) lattice edges.
pub const ALPHA_LONG: f64 = 0.24999;
/// Warping threshold on red (short, length √3 h / 2) lattice edges.
pub const ALPHA_SHORT: f64 = 0.41189;
/// The dihedral-angle bounds (degrees) isosurface stuffing guarantees with
/// [`ALPHA_LONG`] and [`ALPHA_SHORT`] (Labelle & Shewchuk 2007); checked by the tests.
pub const STUFFING_DIHEDRAL_BOUNDS_DEG: (f64, f64) = (10.7829, 164.7397);

/// Largest number of BCC lattice vertices the mesher evaluates f at.
const MAX_LATTICE: u64 = 16_000_000;

/// The sign class of a lattice vertex.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Sign {
    Neg,
    Zero,
    Pos,
}

impl Sign {
    /// The sign class of a value of f.
    pub(super) fn of(x: f64) -> Self {
        if x < 0.0 {
            Sign::Neg
        } else if x > 0.0 {
            Sign::Pos
        } else {
            Sign::Zero
        }
    }
}

/// The BCC lattice over a box, indexed in doubled integer coordinates: corners ("A" points)
/// have even coordinates, cube centres ("B" points) odd ones; a point's position is
/// `origin + (h / 2) · (I, J, K)`.
struct Lattice {
    origin: Point3<f64>,
    h: f64,
    /// Smallest doubled coordinate per axis (odd: a row of B points).
    dmin: [i64; 3],
    /// A points per axis; B points are one more.
    na: [usize; 3],
}

impl Lattice {
    fn nb(&self) -> [usize; 3] {
        self.na.map(|n| n + 1)
    }

    fn count_a(&self) -> usize {
        self.na.iter().product()
    }

    fn count(&self) -> usize {
        self.count_a() + self.nb().iter().product::<usize>()
    }

    /// The vertex index of the lattice point at doubled coordinates `d` (all even or all odd,
    /// inside the range).
    fn index(&self, d: [i64; 3]) -> usize {
        let off = [0, 1, 2].map(|k| (d[k] - self.dmin[k]) as usize);
        if d[0].rem_euclid(2) == 0 {
            let a = off.map(|o| (o - 1) / 2);
            a[0] + self.na[0] * (a[1] + self.na[1] * a[2])
        } else {
            let nb = self.nb();
            let b = off.map(|o| o / 2);
            self.count_a() + b[0] + nb[0] * (b[1] + nb[1] * b[2])
        }
    }

    /// Doubled coordinates of vertex `v`.
    fn coords(&self, v: usize) -> [i64; 3] {
        let na = self.count_a();
        if v < na {
            let a = [
                v % self.na[0],
                (v / self.na[0]) % self.na[1],
                v / (self.na[0] * self.na[1]),
            ];
            [0, 1, 2].map(|k| self.dmin[k] + 1 + 2 * a[k] as i64)
        } else {
            let nb = self.nb();
            let w = v - na;
            let b = [w % nb[0], (w / nb[0]) % nb[1], w / (nb[0] * nb[1])];
            [0, 1, 2].map(|k| self.dmin[k] + 2 * b[k] as i64)
        }
    }

    fn position(&self, d: [i64; 3]) -> Point3<f64> {
        let half = 0.5 * self.h;
        Point3::new(
            self.origin.x + half * d[0] as f64,
            self.origin.y + half * d[1] as f64,
            self.origin.z + half * d[2] as f64,
        )
    }

    fn contains(&self, d: [i64; 3]) -> bool {
        (0..3).all(|k| {
            let hi = self.dmin[k] + 2 * self.na[k] as i64;
            d[k] >= self.dmin[k] && d[k] <= hi
        })
    }
}

/// A cut point on a lattice edge `a`–`b` (a < b): `point = a + t (b − a)` with f(point) = 0.
#[derive(Debug, Clone, Copy)]
struct Cut {
    a: usize,
    b: usize,
    t: f64,
    point: Point3<f64>,
    alive: bool,
}

/// Whether the lattice edge between doubled coordinates `a` and `b` is black (same
/// sublattice, length h) rather than red.
fn is_black(a: [i64; 3], b: [i64; 3]) -> bool {
    a[0].rem_euclid(2) == b[0].rem_euclid(2)
}

/// Root of g on [0, 1] with g(0) and g(1) of opposite signs: regula falsi with the Illinois
/// modification and a bisection step every third iteration (so the bracket at least halves
/// every three steps). Stops when the bracket is narrower than 1e-13 or |g| falls below
/// 1e-14 of its values at the ends (for a distance-like g: the point is within 1e-14 h of
/// the surface).
pub(super) fn find_root(g: impl Fn(f64) -> f64, g0: f64, g1: f64) -> f64 {
    let (mut lo, mut hi, mut glo, mut ghi) = (0.0, 1.0, g0, g1);
    let small = 1e-14 * g0.abs().max(g1.abs());
    let mut side = 0i32;
    for iter in 0..200 {
        if hi - lo <= 1e-13 {
            break;
        }
        let mut t = if iter % 3 == 2 {
            0.5 * (lo + hi)
        } else {
            (lo * ghi - hi * glo) / (ghi - glo)
        };
        if !(t > lo && t < hi) {
            t = 0.5 * (lo + hi);
        }
        let gt = g(t);
        if gt.abs() <= small {
            return t;
        }
        if (gt < 0.0) == (glo < 0.0) {
            lo = t;
            glo = gt;
            if side == -1 {
                ghi *= 0.5;
            }
            side = -1;
        } else {
            hi = t;
            ghi = gt;
            if side == 1 {
                glo *= 0.5;
            }
            side = 1;
        }
    }
    // The bracket end with the smaller |g|.
    if glo.abs() < ghi.abs() { lo } else { hi }
}

/// What [`stencil`] needs of a background mesh whose vertices have been classified, cut and
/// warped: the uniform BCC lattice here, the graded one in [`super::graded`].
pub(super) trait Stencils {
    /// The sign class of vertex `v` after warping.
    fn sign(&self, v: usize) -> Sign;
    /// Output id of the cut point on the edge between an inside and an outside vertex.
    fn cut(&self, a: usize, b: usize) -> usize;
    /// Emits an output tetrahedron (any vertex order: it is oriented by the stencil's
    /// unwarped geometry).
    fn emit(&mut self, t: [usize; 4]);
    /// The face rule of [`Stuffer::diagonal_from_n1`]: depends only on the face.
    fn diagonal_from_n1(&self, n1: usize, n2: usize, p: usize) -> bool;
    /// Warped position of output vertex `v`.
    fn position(&self, v: usize) -> Point3<f64>;
    /// A prism between triangles `a` and `b` whose side diagonals `diag` turn cyclically.
    fn unsplittable(&mut self, a: [usize; 3], b: [usize; 3], diag: [bool; 3]);
}

/// Output vertex ids of the stencils: lattice vertices keep their index, cut points come
/// after them.
struct Stuffer<'a> {
    lattice: &'a Lattice,
    sign: Vec<Sign>,
    /// Output vertex id of the live cut point on each lattice edge (a < b).
    cut_of: HashMap<(usize, usize), usize>,
    /// Actual positions: lattice vertices (after warping), then cut points.
    positions: Vec<Point3<f64>>,
    tets: Vec<[usize; 4]>,
    folded: usize,
}

impl Stuffer<'_> {
    fn reference(&self, v: usize) -> Point3<f64> {
        let n = self.lattice.count();
        if v < n {
            self.lattice.position(self.lattice.coords(v))
        } else {
            self.positions[v]
        }
    }

    /// Output id of the cut point on the edge `a`–`b` between an inside and an outside
    /// vertex. Such an edge always has a live cut point: its ends had opposite strict signs
    /// from the start, and a cut point is only dropped when one of its ends is warped, which
    /// makes that end a surface vertex.
    fn cut(&self, a: usize, b: usize) -> usize {
        self.cut_of[&(a.min(b), a.max(b))]
    }

    /// Emits a tetrahedron, ordered to be positive in the unwarped lattice geometry (where
    /// every stencil is a true subdivision of its lattice tetrahedron); counts it as folded
    /// if warping inverted or flattened it.
    fn emit(&mut self, t: [usize; 4]) {
        let r = t.map(|v| self.reference(v));
        let mut t = t;
        if orient3d(&r[0], &r[1], &r[2], &r[3]) < 0.0 {
            t.swap(2, 3);
        }
        let p = t.map(|v| self.positions[v]);
        if orient3d(&p[0], &p[1], &p[2], &p[3]) <= 0.0 {
            self.folded += 1;
        }
        self.tets.push(t);
    }

    /// The diagonal that splits the quadrilateral `n1 n2 c(n2, p) c(n1, p)` a cut leaves on the
    /// lattice face `n1 n2 p` (n1, n2 inside, p outside): true for `n1`–`c(n2, p)`, false for
    /// `n2`–`c(n1, p)`. Depends only on the face, so both tetrahedra sharing it agree.
    ///
    /// If `n1 n2` is red, one of the two cut edges is black, and [`QUAD_TO_BLACK_CUT`] says
    /// which cut point the diagonal ends at. If `n1 n2` is black the face is symmetric and
    /// the parity rule picks the diagonal from the inside vertex with even lattice
    /// coordinate along that edge.
    fn diagonal_from_n1(&self, n1: usize, n2: usize, p: usize) -> bool {
        let l = self.lattice;
        let (d1, d2, dp) = (l.coords(n1), l.coords(n2), l.coords(p));
        if is_black(d1, d2) {
            // Symmetric face: the parity rule. The inside vertices differ along one axis;
            // the diagonal leaves the one whose lattice coordinate along it is even.
            let axis = (0..3).find(|&k| d1[k] != d2[k]).unwrap_or(0);
            let even = |d: [i64; 3]| (d[axis].div_euclid(2)).rem_euclid(2) == 0;
            even(d1)
        } else if is_black(d1, dp) {
            // c(n1, p) on the black edge: join it to n2.
            !QUAD_TO_BLACK_CUT
        } else {
            QUAD_TO_BLACK_CUT
        }
    }
}

impl Stencils for Stuffer<'_> {
    fn sign(&self, v: usize) -> Sign {
        self.sign[v]
    }
    fn cut(&self, a: usize, b: usize) -> usize {
        Stuffer::cut(self, a, b)
    }
    fn emit(&mut self, t: [usize; 4]) {
        Stuffer::emit(self, t)
    }
    fn diagonal_from_n1(&self, n1: usize, n2: usize, p: usize) -> bool {
        Stuffer::diagonal_from_n1(self, n1, n2, p)
    }
    fn position(&self, v: usize) -> Point3<f64> {
        self.positions[v]
    }
    fn unsplittable(&mut self, _a: [usize; 3], _b: [usize; 3], _diag: [bool; 3]) {
        // The lattice's face rules never turn cyclically; counted as a fold if they did.
        self.folded += 1;
    }
}

/// In a face whose inside edge is red, the diagonal ends at the cut point on the face's black
/// edge (true) or on its red edge (false).
const QUAD_TO_BLACK_CUT: bool = true;

/// Splits the prism with triangles `a` and `b` (`b[i]` above `a[i]`) into three tetrahedra.
/// `diag[i]` names the diagonal of the side quadrilateral `a[i] a[i+1] b[i+1] b[i]`: true
/// for `a[i]`–`b[i+1]`, false for `a[i+1]`–`b[i]`. None if the diagonals turn cyclically
/// (such a prism cannot be split without a new vertex).
pub(super) fn split_prism(a: [usize; 3], b: [usize; 3], diag: [bool; 3]) -> Option<[[usize; 4]; 3]> {
    let quad_tets = |apex: usize, q: usize| -> [[usize; 4]; 2] {
        let (i, j) = (q, (q + 1) % 3);
        if diag[q] {
            [[apex, a[i], a[j], b[j]], [apex, a[i], b[j], b[i]]]
        } else {
            [[apex, a[i], a[j], b[i]], [apex, a[j], b[j], b[i]]]
        }
    };
    for i in 0..3 {
        let prev = (i + 2) % 3;
        let opposite = (i + 1) % 3;
        if diag[i] && !diag[prev] {
            let [t1, t2] = quad_tets(a[i], opposite);
            return Some([[a[i], b[0], b[1], b[2]], t1, t2]);
        }
        if !diag[i] && diag[prev] {
            let [t1, t2] = quad_tets(b[i], opposite);
            return Some([[b[i], a[0], a[1], a[2]], t1, t2]);
        }
    }
    None
}

/// The four BCC tetrahedra around the black edge from the corner `d` (doubled coordinates)
/// one step along `axis`: its two ends and two consecutive cube centres around it.
pub(super) fn tets_around_black_edge(d: [i64; 3], axis: usize) -> [[[i64; 3]; 4]; 4] {
    const RING: [[i64; 2]; 4] = [[-1, -1], [1, -1], [1, 1], [-1, 1]];
    let (u1, u2) = ((axis + 1) % 3, (axis + 2) % 3);
    let mut e = d;
    e[axis] += 2;
    let corner = |r: [i64; 2]| {
        let mut c = d;
        c[axis] += 1;
        c[u1] += r[0];
        c[u2] += r[1];
        c
    };
    [0, 1, 2, 3].map(|m| [d, e, corner(RING[m]), corner(RING[(m + 1) % 4])])
}

/// Refuses a BCC lattice over the box `lo`–`hi` at spacing `h` (two cells of margin per side)
/// with more than `limit` items, `per_cell` items per cubic cell, before allocating it.
pub(super) fn check_lattice(
    what: &'static str,
    lo: Point3<f64>,
    hi: Point3<f64>,
    h: f64,
    per_cell: f64,
    limit: u64,
) -> Result<(), TetMeshError> {
    let ext: [f64; 3] = [0, 1, 2].map(|k| (hi[k] - lo[k]) / h + 4.0);
    check_estimate(what, per_cell * ext[0] * ext[1] * ext[2], limit)
}

/// Meshes the region f ≤ 0 inside the box `lo`–`hi` by isosurface stuffing on a BCC lattice
/// of spacing `h`. The lattice has a corner at `anchor` (put a vertex exactly where the
/// solid touches the table). `volume_estimate` bounds the output size for the
/// [`TetMeshError::TooLarge`] check.
pub(crate) fn stuff(
    f: &(dyn Fn(&Point3<f64>) -> f64 + Sync),
    lo: Point3<f64>,
    hi: Point3<f64>,
    anchor: Point3<f64>,
    h: f64,
    volume_estimate: f64,
) -> Result<TetMesh3d, TetMeshError> {
    check_count("isosurface stuffing", 12.0 * volume_estimate / h.powi(3))?;
    check_lattice("isosurface stuffing lattice", lo, hi, h, 2.0, MAX_LATTICE)?;
    // Corners from at least one cell below `lo` to one above `hi`.
    let imin: [i64; 3] = [0, 1, 2].map(|k| ((lo[k] - anchor[k]) / h).floor() as i64 - 1);
    let imax: [i64; 3] = [0, 1, 2].map(|k| ((hi[k] - anchor[k]) / h).ceil() as i64 + 1);
    let lattice = Lattice {
        origin: anchor,
        h,
        dmin: imin.map(|i| 2 * i - 1),
        na: [0, 1, 2].map(|k| (imax[k] - imin[k] + 1) as usize),
    };
    let n = lattice.count();
    let mut positions: Vec<Point3<f64>> = (0..n).map(|v| lattice.position(lattice.coords(v))).collect();
    let value: Vec<f64> = positions.par_iter().map(f).collect();
    if let Some(v) = value.iter().position(|x| x.is_nan()) {
        let p = positions[v];
        return Err(TetMeshError::NonFiniteCoordinate {
            vertex: v,
            x: p.x,
            y: p.y,
            z: p.z,
        });
    }
    let mut sign: Vec<Sign> = value.iter().map(|&x| Sign::of(x)).collect();

    // Lattice edges with ends of opposite strict sign.
    const RED: [[i64; 3]; 8] = [
        [1, 1, 1],
        [1, 1, -1],
        [1, -1, 1],
        [1, -1, -1],
        [-1, 1, 1],
        [-1, 1, -1],
        [-1, -1, 1],
        [-1, -1, -1],
    ];
    const BLACK: [[i64; 3]; 3] = [[2, 0, 0], [0, 2, 0], [0, 0, 2]];
    let mut crossing: Vec<(usize, usize)> = Vec::new();
    for v in 0..n {
        let d = lattice.coords(v);
        // Each edge once: black ones towards +x, +y, +z; red ones from the A end.
        let reds: &[[i64; 3]] = if v < lattice.count_a() { &RED } else { &[] };
        for s in BLACK.iter().chain(reds) {
            let e = [d[0] + s[0], d[1] + s[1], d[2] + s[2]];
            if !lattice.contains(e) {
                continue;
            }
            let w = lattice.index(e);
            let (sv, sw) = (sign[v], sign[w]);
            if (sv == Sign::Neg && sw == Sign::Pos) || (sv == Sign::Pos && sw == Sign::Neg) {
                crossing.push((v.min(w), v.max(w)));
            }
        }
    }
    crossing.sort_unstable();
    let mut cuts: Vec<Cut> = crossing
        .par_iter()
        .map(|&(a, b)| {
            let (pa, pb) = (positions[a], positions[b]);
            let t = find_root(|t| f(&(pa + (pb - pa) * t)), value[a], value[b]);
            Cut {
                a,
                b,
                t,
                point: pa + (pb - pa) * t,
                alive: true,
            }
        })
        .collect();

    // Warping, vertex by vertex in index order.
    let mut touched: Vec<usize> = cuts.iter().flat_map(|c| [c.a, c.b]).collect();
    touched.sort_unstable();
    touched.dedup();
    let slot: HashMap<usize, usize> = touched.iter().enumerate().map(|(i, &v)| (v, i)).collect();
    let mut incident: Vec<Vec<usize>> = vec![Vec::new(); touched.len()];
    for (ci, c) in cuts.iter().enumerate() {
        incident[slot[&c.a]].push(ci);
        incident[slot[&c.b]].push(ci);
    }
    for (k, &v) in touched.iter().enumerate() {
        let dv = lattice.coords(v);
        let mut best: Option<(f64, usize)> = None;
        for &ci in &incident[k] {
            let c = &cuts[ci];
            if !c.alive {
                continue;
            }
            let other = if c.a == v { c.b } else { c.a };
            let alpha = if is_black(dv, lattice.coords(other)) {
                ALPHA_LONG
            } else {
                ALPHA_SHORT
            };
            // Fraction of the edge between v and the cut point.
            let frac = if c.a == v { c.t } else { 1.0 - c.t };
            if frac < alpha && best.is_none_or(|(bf, _)| frac < bf) {
                best = Some((frac, ci));
            }
        }
        if let Some((_, ci)) = best {
            positions[v] = cuts[ci].point;
            sign[v] = Sign::Zero;
            for &cj in &incident[k] {
                cuts[cj].alive = false;
            }
        }
    }
    let mut cut_of = HashMap::new();
    for c in cuts.iter().filter(|c| c.alive) {
        cut_of.insert((c.a, c.b), positions.len());
        positions.push(c.point);
    }
    let mut st = Stuffer {
        lattice: &lattice,
        sign,
        cut_of,
        positions,
        tets: Vec::new(),
        folded: 0,
    };

    // The lattice tetrahedra: around every black edge between corners (A points), the four
    // cube centres (B points) in cyclic order give four tetrahedra.
    for v in 0..lattice.count_a() {
        let d = lattice.coords(v);
        for axis in 0..3 {
            let mut e = d;
            e[axis] += 2;
            if !lattice.contains(e) {
                continue;
            }
            for t in tets_around_black_edge(d, axis) {
                stencil(&mut st, t.map(|c| lattice.index(c)));
            }
        }
    }
    if st.folded > 0 {
        return Err(TetMeshError::InvalidParameter {
            name: "size",
            value: h,
            why: "the surface has features smaller than the element size (stuffed tetrahedra fold); use a smaller size",
        });
    }
    TetMesh3d::from_raw(st.positions, st.tets)
}

/// Fills one lattice tetrahedron `t` with the stencil of its vertex signs.
pub(super) fn stencil(st: &mut impl Stencils, t: [usize; 4]) {
    let mut neg = Vec::with_capacity(4);
    let mut zero = Vec::with_capacity(4);
    let mut pos = Vec::with_capacity(4);
    for &v in &t {
        match st.sign(v) {
            Sign::Neg => neg.push(v),
            Sign::Zero => zero.push(v),
            Sign::Pos => pos.push(v),
        }
    }
    match (neg.len(), zero.len(), pos.len()) {
        // No inside vertex (all on the surface included: such a tetrahedron would be a
        // sliver lying along the surface): outside.
        (0, _, _) => {}
        (_, _, 0) => st.emit(t),
        (1, 0, 3) => {
            let nv = neg[0];
            let c = [0, 1, 2].map(|k| st.cut(nv, pos[k]));
            st.emit([nv, c[0], c[1], c[2]]);
        }
        (1, 1, 2) => {
            let nv = neg[0];
            let (c1, c2) = (st.cut(nv, pos[0]), st.cut(nv, pos[1]));
            st.emit([nv, zero[0], c1, c2]);
        }
        (1, 2, 1) => {
            let nv = neg[0];
            let c = st.cut(nv, pos[0]);
            st.emit([nv, zero[0], zero[1], c]);
        }
        (2, 1, 1) => {
            // Pyramid: apex on the surface, base the quadrilateral on face n1 n2 p.
            let (n1, n2, p, z) = (neg[0], neg[1], pos[0], zero[0]);
            let (c1, c2) = (st.cut(n1, p), st.cut(n2, p));
            if st.diagonal_from_n1(n1, n2, p) {
                st.emit([z, n1, n2, c2]);
                st.emit([z, n1, c2, c1]);
            } else {
                st.emit([z, n1, n2, c1]);
                st.emit([z, n2, c2, c1]);
            }
        }
        (3, 0, 1) => {
            // Prism between the inside face and the three cut points.
            let p = pos[0];
            let a = [neg[0], neg[1], neg[2]];
            let b = a.map(|v| st.cut(v, p));
            let diag = [0, 1, 2].map(|i| st.diagonal_from_n1(a[i], a[(i + 1) % 3], p));
            match split_prism(a, b, diag) {
                Some(ts) => ts.into_iter().for_each(|q| st.emit(q)),
                None => st.unsplittable(a, b, diag),
            }
        }
        (2, 0, 2) => {
            // Wedge: the prism with triangles n1 c(n1,p1) c(n1,p2) and n2 c(n2,p1) c(n2,p2).
            // Its side quadrilaterals on the faces n1 n2 p1 and n1 n2 p2 follow the face rule;
            // the third lies on the cut surface and takes the better-shaped diagonal.
            let (n1, n2, p1, p2) = (neg[0], neg[1], pos[0], pos[1]);
            let a = [n1, st.cut(n1, p1), st.cut(n1, p2)];
            let b = [n2, st.cut(n2, p1), st.cut(n2, p2)];
            let d0 = st.diagonal_from_n1(n1, n2, p1);
            // Quad 2 runs a[2] a[0] b[0] b[2]: its "forward" diagonal a[2]–b[0] = c(n1,p2)–n2.
            let d2 = !st.diagonal_from_n1(n1, n2, p2);
            let options: Vec<[[usize; 4]; 3]> = [true, false]
                .into_iter()
                .filter_map(|d1| split_prism(a, b, [d0, d1, d2]))
                .collect();
            let score = |ts: &[[usize; 4]; 3]| {
                ts.iter()
                    .map(|q| super::tet_quality::tet_quality(&q.map(|v| st.position(v))).min_dihedral_deg)
                    .fold(f64::INFINITY, f64::min)
            };
            match options.iter().max_by(|x, y| score(x).total_cmp(&score(y))) {
                Some(ts) => ts.iter().for_each(|&q| st.emit(q)),
                None => st.unsplittable(a, b, [d0, true, d2]),
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn root_finder_converges_on_a_kinked_function() {
        let g = |t: f64| {
            if t < 0.3 {
                (t - 0.3) * 10.0
            } else {
                (t - 0.3) * 0.1
            }
        };
        let t = find_root(g, g(0.0), g(1.0));
        assert!((t - 0.3).abs() < 1e-12, "{t}");
        let calls = std::cell::Cell::new(0);
        let smooth = |t: f64| {
            calls.set(calls.get() + 1);
            (1.0 + t).powi(3) - 2.0
        };
        let t = find_root(smooth, -1.0, 6.0);
        assert!((t - (2f64.cbrt() - 1.0)).abs() < 1e-13, "{t}");
        assert!(calls.get() < 20, "{} evaluations", calls.get());
    }

    /// Random spheres and ellipsoids, 3 to 6 lattice spacings in radius, placed at random
    /// against the lattice: every output is valid and within the proven dihedral bounds.
    #[test]
    fn random_smooth_solids_stay_within_the_dihedral_bounds() {
        let (lo_b, hi_b) = STUFFING_DIHEDRAL_BOUNDS_DEG;
        let mut k = 12345u64;
        for i in 0..40 {
            k = k
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = |s: u64| ((k >> s) & 0xffff) as f64 / 65535.0;
            let r = 3.0 + 3.0 * u(0);
            let shift = Vector3::new(u(16), u(32), u(48));
            let (a, b, c) = (r, r * (0.8 + 0.4 * u(8)), r * (0.8 + 0.4 * u(24)));
            let f = move |p: &Point3<f64>| {
                let q = p - shift;
                if i % 2 == 0 {
                    q.coords.norm() - r
                } else {
                    (Vector3::new(q.x / a, q.y / b, q.z / c).norm() - 1.0) * a.min(b).min(c)
                }
            };
            let lo = Point3::new(-8.5, -8.5, -8.5);
            let m = stuff(&f, lo, -lo, Point3::origin(), 1.0, 1000.0).unwrap();
            let q = m.quality();
            assert!(
                q.min_dihedral_deg >= lo_b && q.max_dihedral_deg <= hi_b,
                "case {i}: {q:?}"
            );
        }
    }
}
