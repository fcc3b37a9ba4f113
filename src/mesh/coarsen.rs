//! Coarsening of a graded stuffing by quality-bounded edge collapse.
//!
//! Stuffing makes elements that are about as long as they are high, so a wall four times
//! thinner than `--size` is meshed with elements four times smaller than `--size` in every
//! direction, and a thin-walled part gets tens of times the vertices a surface mesher needs.
//! This pass removes vertices by *half-edge collapse* (vertex a merged into its neighbour b,
//! b staying where it is), shortest edges first, and keeps a collapse only if:
//!
//! - topology: the link condition of Dey, Edelsbrunner, Guha and Nekhayev (1999) holds,
//!   Lk(a) ∩ Lk(b) = Lk(ab), on the complex closed by a vertex ω joined to every boundary face,
//!   so the mesh stays a 3-manifold with the same boundary topology; a boundary vertex merges
//!   only into a boundary vertex (then ab is a boundary edge);
//! - quality: every tetrahedron it changes keeps a positive volume and its dihedral angles in
//!   [`COARSEN_DIHEDRAL_BOUNDS_DEG`];
//! - size: no edge it makes is longer than the element size;
//! - the surface: every boundary triangle it changes has its centroid within
//!   [`MAX_DEVIATION`] × its longest edge of the input surface and its normal within
//!   [`MAX_NORMAL_DEG`] of the surface normal there (flat faces stay flat; a sharp edge is not
//!   cut, since a triangle across it fails both);
//! - walls: no interior edge joins two boundary vertices whose surface normals point apart
//!   (more than 90°), so a wall keeps at least two elements through its thickness.
//!
//! Boundary vertices never move, so the surface the mesh fits stays the one stuffing made.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use nalgebra::{Point3, Vector3};

/// The dihedral-angle range (degrees) of every tetrahedron a collapse makes.
pub const COARSEN_DIHEDRAL_BOUNDS_DEG: (f64, f64) = (12.0, 160.0);
/// Largest distance of a changed boundary triangle's centroid from the surface, as a fraction
/// of the triangle's longest edge.
pub const MAX_DEVIATION: f64 = 0.02;
/// Largest angle (degrees) between a changed boundary triangle's normal and the surface's.
pub const MAX_NORMAL_DEG: f64 = 12.0;
/// Passes over all edges (a collapse can make one that failed before possible; a second pass
/// removes about 1 % more).
const PASSES: usize = 2;

/// The vertex standing for "outside" in the links of boundary simplices.
const OMEGA: u32 = u32::MAX;

/// The outward faces of a positively oriented tetrahedron, opposite each of its vertices.
const FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// The surface a mesh fits: at a point, the distance to it and its outward unit normal at the
/// nearest point.
pub(crate) type SurfaceNear<'a> = &'a (dyn Fn(&Point3<f64>) -> (f64, Vector3<f64>) + Sync);

/// Positively oriented tetrahedra `tets` on `positions`, coarsened: the vertices it keeps (the
/// unused ones dropped), the tetrahedra, and how many vertices it removed.
pub(crate) fn coarsen(
    positions: Vec<Point3<f64>>,
    tets: Vec<[usize; 4]>,
    surface: SurfaceNear,
    max_edge: f64,
) -> (Vec<Point3<f64>>, Vec<[usize; 4]>, usize) {
    // Vertex numbers are u32 below OMEGA (meshes are far smaller: see `MAX_TETS`).
    if positions.len() >= OMEGA as usize {
        return (positions, tets, 0);
    }
    let mut c = Collapser::new(positions, tets, surface, max_edge);
    let mut removed = 0;
    for _ in 0..PASSES {
        let n = c.run();
        removed += n;
        if n * 200 < c.pos.len() {
            break;
        }
    }
    let (p, t) = c.compact();
    (p, t, removed)
}

struct Collapser<'a> {
    pos: Vec<Point3<f64>>,
    tets: Vec<[u32; 4]>,
    alive: Vec<bool>,
    /// The live tetrahedra of each vertex.
    around: Vec<Vec<u32>>,
    boundary: Vec<bool>,
    /// The outward normals of the stuffing's boundary faces at each boundary vertex (several
    /// sides at a sharp edge or corner).
    normals: Vec<Vec<Vector3<f64>>>,
    surface: SurfaceNear<'a>,
    max_edge: f64,
    cos_normal: f64,
    /// Cosines of the dihedral bounds: every changed tetrahedron's lie between them.
    cos_bounds: (f64, f64),
    /// The boundary faces of each vertex, while its star is unchanged.
    bfaces: Vec<Option<Vec<[u32; 3]>>>,
}

/// The links of a vertex: vertices, edges and triangles (sorted, OMEGA for outside).
#[derive(Default)]
struct Link {
    verts: Vec<u32>,
    edges: Vec<(u32, u32)>,
    tris: Vec<[u32; 3]>,
}

/// The cosines of the six dihedral angles of the tetrahedron `p`.
fn dihedral_cosines(p: &[Point3<f64>; 4]) -> [f64; 6] {
    let n = FACES.map(|f| {
        let m = (p[f[1]] - p[f[0]]).cross(&(p[f[2]] - p[f[0]]));
        m / m.norm()
    });
    // The edge (i, j) is shared by the faces opposite k and l; its dihedral angle is π minus
    // the angle between their outward normals.
    [(2, 3), (1, 3), (1, 2), (0, 3), (0, 2), (0, 1)].map(|(k, l)| -n[k].dot(&n[l]))
}

/// The M = N − 1 vertices of the simplex `t` other than `a` (a vertex of `t`).
fn others<const N: usize, const M: usize>(t: [u32; N], a: u32) -> [u32; M] {
    let mut o = [0; M];
    let mut k = 0;
    for v in t {
        if v != a && k < M {
            o[k] = v;
            k += 1;
        }
    }
    o
}

fn sorted2(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

fn sorted3(mut t: [u32; 3]) -> [u32; 3] {
    t.sort_unstable();
    t
}

/// Whether sorted `a` and sorted `b` share an element not in sorted `allowed`.
fn meet_outside<T: Ord + Copy>(a: &[T], b: &[T], allowed: &[T]) -> bool {
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                if allowed.binary_search(&a[i]).is_err() {
                    return true;
                }
                i += 1;
                j += 1;
            }
        }
    }
    false
}

impl<'a> Collapser<'a> {
    fn new(
        positions: Vec<Point3<f64>>,
        tets: Vec<[usize; 4]>,
        surface: SurfaceNear<'a>,
        max_edge: f64,
    ) -> Self {
        let n = positions.len();
        let tets: Vec<[u32; 4]> = tets.iter().map(|t| t.map(|v| v as u32)).collect();
        let mut around = vec![Vec::new(); n];
        for (i, t) in tets.iter().enumerate() {
            for &v in t {
                around[v as usize].push(i as u32);
            }
        }
        let mut c = Collapser {
            pos: positions,
            alive: vec![true; tets.len()],
            tets,
            around,
            boundary: vec![false; n],
            normals: vec![Vec::new(); n],
            surface,
            max_edge,
            cos_normal: MAX_NORMAL_DEG.to_radians().cos(),
            cos_bounds: (
                COARSEN_DIHEDRAL_BOUNDS_DEG.1.to_radians().cos(),
                COARSEN_DIHEDRAL_BOUNDS_DEG.0.to_radians().cos(),
            ),
            bfaces: vec![None; n],
        };
        for t in 0..c.tets.len() as u32 {
            for f in c.faces(t) {
                if c.is_boundary_face(t, f) {
                    let p = f.map(|v| c.pos[v as usize]);
                    let m = (p[1] - p[0]).cross(&(p[2] - p[0])).try_normalize(0.0);
                    for v in f {
                        c.boundary[v as usize] = true;
                        // A degenerate face has no normal; its vertices have others.
                        c.normals[v as usize].extend(m);
                    }
                }
            }
        }
        c
    }

    /// The outward faces of tetrahedron `t`.
    fn faces(&self, t: u32) -> [[u32; 3]; 4] {
        let v = self.tets[t as usize];
        FACES.map(|f| f.map(|k| v[k]))
    }

    fn is_boundary_face(&self, t: u32, f: [u32; 3]) -> bool {
        !self.around[f[0] as usize].iter().any(|&s| {
            s != t && {
                let w = self.tets[s as usize];
                w.contains(&f[1]) && w.contains(&f[2])
            }
        })
    }

    /// The outward boundary faces that contain `a` (none for an interior vertex).
    fn boundary_faces(&mut self, a: u32) -> &[[u32; 3]] {
        if self.bfaces[a as usize].is_none() {
            let f = if self.boundary[a as usize] {
                self.find_boundary_faces(a)
            } else {
                Vec::new()
            };
            self.bfaces[a as usize] = Some(f);
        }
        self.bfaces[a as usize].as_deref().unwrap_or(&[])
    }

    fn find_boundary_faces(&self, a: u32) -> Vec<[u32; 3]> {
        let mut out = Vec::new();
        for &t in &self.around[a as usize] {
            for f in self.faces(t) {
                if f.contains(&a) && self.is_boundary_face(t, f) {
                    out.push(f);
                }
            }
        }
        out
    }

    fn link(&self, a: u32, bfaces: &[[u32; 3]]) -> Link {
        let mut l = Link::default();
        for &t in &self.around[a as usize] {
            let o: [u32; 3] = others(self.tets[t as usize], a);
            l.verts.extend_from_slice(&o);
            l.edges
                .extend([sorted2(o[0], o[1]), sorted2(o[0], o[2]), sorted2(o[1], o[2])]);
            l.tris.push(sorted3([o[0], o[1], o[2]]));
        }
        for f in bfaces {
            let o: [u32; 2] = others(*f, a);
            l.verts.push(OMEGA);
            l.edges.extend([sorted2(o[0], OMEGA), sorted2(o[1], OMEGA)]);
            l.tris.push(sorted3([o[0], o[1], OMEGA]));
        }
        l.verts.sort_unstable();
        l.verts.dedup();
        l.edges.sort_unstable();
        l.edges.dedup();
        l.tris.sort_unstable();
        l.tris.dedup();
        l
    }

    /// Whether merging a into b keeps the sizes and the quality: if so the largest dihedral
    /// cosine of the tetrahedra it changes (the smaller the better).
    fn quality(&self, a: u32, b: u32) -> Option<f64> {
        let (ai, bi) = (a as usize, b as usize);
        if self.boundary[ai] && !self.boundary[bi] {
            return None;
        }
        let pb = self.pos[bi];
        let (lo, hi) = self.cos_bounds;
        // The score when no tetrahedron changes (cannot happen: a has one not containing b,
        // or the link condition fails).
        let mut worst = -1.0f64;
        for &t in &self.around[ai] {
            let v = self.tets[t as usize];
            if v.contains(&b) {
                continue;
            }
            let w = v.map(|x| if x == a { b } else { x });
            let p = w.map(|x| self.pos[x as usize]);
            for q in &p {
                if (q - pb).norm() > self.max_edge {
                    return None;
                }
            }
        }
        for &t in &self.around[ai] {
            let v = self.tets[t as usize];
            if v.contains(&b) {
                continue;
            }
            let p = v.map(|x| self.pos[if x == a { bi } else { x as usize }]);
            let vol = (p[1] - p[0]).dot(&(p[2] - p[0]).cross(&(p[3] - p[0])));
            if vol.is_nan() || vol <= 0.0 {
                return None;
            }
            for c in dihedral_cosines(&p) {
                // NaN fails both comparisons' negation.
                if !(c >= lo && c <= hi) {
                    return None;
                }
                worst = worst.max(c);
            }
        }
        Some(worst)
    }

    /// The link condition for the edge a–b (`fa`, `fb` their boundary faces; the condition is
    /// the same for either direction): if it holds, the vertices of the links of a and b.
    fn link_condition(
        &self,
        a: u32,
        b: u32,
        fa: &[[u32; 3]],
        fb: &[[u32; 3]],
    ) -> Option<(Vec<u32>, Vec<u32>)> {
        let ai = a as usize;
        let la = self.link(a, fa);
        let lb = self.link(b, fb);
        let mut lab = Link::default();
        for &t in &self.around[ai] {
            let v = self.tets[t as usize];
            if v.contains(&b) {
                let o: [u32; 2] = others(others::<4, 3>(v, a), b);
                lab.verts.extend_from_slice(&o);
                lab.edges.push(sorted2(o[0], o[1]));
            }
        }
        for f in fa {
            if f.contains(&b)
                && let Some(&p) = f.iter().find(|&&x| x != a && x != b)
            {
                lab.verts.extend([p, OMEGA]);
                lab.edges.push(sorted2(p, OMEGA));
            }
        }
        lab.verts.sort_unstable();
        lab.verts.dedup();
        lab.edges.sort_unstable();
        lab.edges.dedup();
        if meet_outside(&la.verts, &lb.verts, &lab.verts)
            || meet_outside(&la.edges, &lb.edges, &lab.edges)
            || meet_outside(&la.tris, &lb.tris, &[])
        {
            return None;
        }
        Some((la.verts, lb.verts))
    }

    /// Whether merging a into b (`fa` the boundary faces of a, `b_link` the vertices of the
    /// link of b) keeps the surface and two elements across every wall.
    fn keeps_surface(&self, a: u32, b: u32, fa: &[[u32; 3]], b_link: &[u32]) -> bool {
        let bi = b as usize;
        // The surface: the boundary triangles a had become b's.
        let mut on_new_face: Vec<u32> = Vec::new();
        for f in fa {
            if f.contains(&b) {
                continue;
            }
            let g = f.map(|x| if x == a { b } else { x });
            let p = g.map(|x| self.pos[x as usize]);
            let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
            let len = n.norm();
            if len.is_nan() || len <= 0.0 {
                return false;
            }
            let longest = (p[1] - p[0])
                .norm()
                .max((p[2] - p[1]).norm())
                .max((p[0] - p[2]).norm());
            let c = Point3::from((p[0].coords + p[1].coords + p[2].coords) / 3.0);
            let (d, normal) = (self.surface)(&c);
            // Written so that NaN fails.
            if !(d.abs() <= MAX_DEVIATION * longest && n.dot(&normal) >= self.cos_normal * len) {
                return false;
            }
            on_new_face.extend(g.iter().copied().filter(|&x| x != b));
        }
        // Walls: no new interior edge between boundary vertices on opposite sides.
        if self.boundary[bi] {
            for &t in &self.around[a as usize] {
                for x in self.tets[t as usize] {
                    let xi = x as usize;
                    if x == a || x == b || !self.boundary[xi] || on_new_face.contains(&x) {
                        continue;
                    }
                    let new_edge = b_link.binary_search(&x).is_err();
                    if new_edge && self.apart(bi, xi) {
                        return false;
                    }
                }
            }
        }
        true
    }

    /// Whether boundary vertices `u` and `w` lie on sides of the surface that face apart (two
    /// of their normals more than 90° apart).
    fn apart(&self, u: usize, w: usize) -> bool {
        self.normals[u]
            .iter()
            .any(|n| self.normals[w].iter().any(|m| n.dot(m) < 0.0))
    }

    /// Merges `a` into `b`; `link` is the neighbours of `a`.
    fn collapse(&mut self, a: u32, b: u32, link: &[u32]) {
        for &x in link {
            self.bfaces[x as usize] = None;
        }
        self.bfaces[a as usize] = None;
        let list = std::mem::take(&mut self.around[a as usize]);
        for t in list {
            let v = self.tets[t as usize];
            if v.contains(&b) {
                self.alive[t as usize] = false;
                for x in v {
                    if x != a {
                        self.around[x as usize].retain(|&s| s != t);
                    }
                }
            } else {
                self.tets[t as usize] = v.map(|x| if x == a { b } else { x });
                self.around[b as usize].push(t);
            }
        }
    }

    fn neighbours(&self, a: u32) -> Vec<u32> {
        let mut n: Vec<u32> = self.around[a as usize]
            .iter()
            .flat_map(|&t| self.tets[t as usize])
            .filter(|&x| x != a)
            .collect();
        n.sort_unstable();
        n.dedup();
        n
    }

    /// One pass: every edge shorter than the element size tried once, shortest first, and the
    /// edges around each collapse again. Returns the vertices removed.
    fn run(&mut self) -> usize {
        let key = |c: &Self, u: u32, v: u32| (c.pos[u as usize] - c.pos[v as usize]).norm();
        // All edges in order of length, and a heap for the edges around each collapse.
        let mut initial: Vec<(u64, u32, u32)> = Vec::new();
        for v in 0..self.pos.len() as u32 {
            for w in self.neighbours(v) {
                if v < w {
                    let l = key(self, v, w);
                    if l < self.max_edge {
                        initial.push((l.to_bits(), v, w));
                    }
                }
            }
        }
        initial.sort_unstable();
        let mut initial = initial.into_iter().peekable();
        let mut heap: BinaryHeap<Reverse<(u64, u32, u32)>> = BinaryHeap::new();
        let mut next = |heap: &mut BinaryHeap<Reverse<(u64, u32, u32)>>| match (initial.peek(), heap.peek()) {
            (Some(i), Some(Reverse(h))) if h < i => heap.pop().map(|Reverse(e)| e),
            (Some(_), _) => initial.next(),
            (None, _) => heap.pop().map(|Reverse(e)| e),
        };
        let mut removed = 0;
        while let Some((_, u, v)) = next(&mut heap) {
            if self.around[u as usize].is_empty() || self.around[v as usize].is_empty() {
                continue;
            }
            if !self.around[u as usize]
                .iter()
                .any(|&t| self.tets[t as usize].contains(&v))
            {
                continue;
            }
            // The cheap tests for both directions first, then the link condition (the same for
            // both), then the surface for the better direction, else the other.
            let mut options: Vec<(f64, u32, u32)> = [(u, v), (v, u)]
                .into_iter()
                .filter_map(|(a, b)| self.quality(a, b).map(|q| (q, a, b)))
                .collect();
            if options.is_empty() {
                continue;
            }
            options.sort_by(|x, y| x.0.total_cmp(&y.0));
            let fu = self.boundary_faces(u).to_vec();
            let fv = self.boundary_faces(v).to_vec();
            let Some((lu, lv)) = self.link_condition(u, v, &fu, &fv) else {
                continue;
            };
            let choice = options.into_iter().find_map(|(_, a, b)| {
                let (fa, b_link) = if a == u { (&fu, &lv) } else { (&fv, &lu) };
                self.keeps_surface(a, b, fa, b_link).then_some((a, b))
            });
            let Some((a, b)) = choice else { continue };
            let link = self.neighbours(a);
            self.collapse(a, b, &link);
            removed += 1;
            for w in link {
                if w == b {
                    continue;
                }
                let l = key(self, b, w);
                if l < self.max_edge {
                    heap.push(Reverse((l.to_bits(), b.min(w), b.max(w))));
                }
            }
        }
        removed
    }

    fn compact(self) -> (Vec<Point3<f64>>, Vec<[usize; 4]>) {
        let mut index = vec![usize::MAX; self.pos.len()];
        let mut positions = Vec::new();
        let mut tets = Vec::new();
        for (t, v) in self.tets.iter().enumerate() {
            if !self.alive[t] {
                continue;
            }
            tets.push(v.map(|x| {
                let i = &mut index[x as usize];
                if *i == usize::MAX {
                    *i = positions.len();
                    positions.push(self.pos[x as usize]);
                }
                *i
            }));
        }
        (positions, tets)
    }
}
