//! The 2D elastostatic boundary-element method of thesis §3.3.
//!
//! - Kelvin's fundamental solution (3.9) for plane stress (the plane-strain kernels with
//!   ν̄ = ν/(1+ν), shear modulus G = E/(2(1+ν))); tractions are stresses (Pa), forces are
//!   thickness × ∫ t ds.
//! - Linear boundary elements (3.13)–(3.18) on the mesh's boundary loops (holes included), one
//!   collocation point per node: \[H\]{u} = \[G\]{t} (3.19). Displacements are continuous; tractions
//!   are kept per element end, so a traction jump at a corner is represented exactly where the
//!   traction is given, and assumed continuous where it is unknown.
//! - The log-singular G integrals in closed form (3.22)–(3.24); the strongly singular diagonal
//!   blocks of H from rigid translations (3.27) (this also yields the free term at corners); the
//!   remaining integrals by Gauss–Legendre quadrature on sub-segments refined until each is
//!   shorter than its distance to the source point.
//! - Mixed boundary conditions per node and component (§3.3.5), the finger set-up (3.30),
//!   tractions, contact forces and interior displacements (Somigliana's identity).
//! - [`BemModel::flexibility`]: boundary displacements for unit nodal forces (a nodal force F at
//!   node k is the hat traction F/(h L_k), L_k half the adjacent element lengths), used as the
//!   `bem` squeeze engine.

use faer::Mat;
use faer::linalg::solvers::Solve;
use nalgebra::{Matrix2, Point2, Vector2};

use crate::fem::Material;
use crate::mesh::TriMesh2d;

/// Errors of the boundary-element solver.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BemError {
    #[error(transparent)]
    Material(#[from] crate::fem::MaterialError),
    #[error("boundary element {element} has zero length (nodes {a} and {b} coincide)")]
    ZeroLength { element: usize, a: usize, b: usize },
    #[error("node {0} is not a boundary node of the object")]
    NotOnBoundary(usize),
    #[error("the boundary conditions do not fix the object (the BEM system is singular)")]
    Singular,
    #[error("the boundary conditions have {got} entries for {expected} boundary nodes")]
    BadConditions { expected: usize, got: usize },
    #[error("interior point ({0}, {1}) is outside the object or on its boundary")]
    NotInterior(f64, f64),
    /// The dense H, G and system matrices would exceed the memory budget.
    #[error(transparent)]
    Budget(#[from] crate::budget::BudgetError),
}

/// Somigliana rows of an interior point: per boundary DOF, the (x, y) coefficients of the
/// nodal force and of the boundary displacement.
pub type InteriorRows = (Vec<[f64; 2]>, Vec<[f64; 2]>);

/// What is prescribed for one displacement component at a node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Prescribed {
    /// The displacement component (m); its traction is unknown (continuous at the node).
    Displacement(f64),
    /// The traction component is given per element end (see [`BoundaryConditions`]).
    Traction,
}

/// Boundary conditions: per node and component a displacement or a traction (the four types of
/// §3.3.5 in any mix), and the given tractions per element end.
///
/// Where a node's displacement component is prescribed its traction is unknown, one value
/// shared by both element ends — unless an end is marked in `known_end` (a corner where that
/// traction component is given on one side, e.g. a roller meeting a loaded or free side): that
/// end keeps its given traction and only the other end carries the unknown.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryConditions {
    pub kind: Vec<[Prescribed; 2]>,
    /// Tractions (Pa) at the two ends of each element, used where `kind` says Traction or
    /// `known_end` says given.
    pub traction: Vec<[Vector2<f64>; 2]>,
    /// Per element, end and component: the traction is given although the node's displacement
    /// component is prescribed.
    pub known_end: Vec<[[bool; 2]; 2]>,
}

impl BoundaryConditions {
    /// Traction-free everywhere.
    pub fn traction_free(model: &BemModel) -> Self {
        Self {
            kind: vec![[Prescribed::Traction; 2]; model.num_nodes()],
            traction: vec![[Vector2::zeros(); 2]; model.num_elements()],
            known_end: vec![[[false; 2]; 2]; model.num_elements()],
        }
    }

    /// Gives traction component `c` at end `end` of element `e` even where the node's
    /// displacement is prescribed (see the type's notes).
    pub fn give_end_traction(&mut self, e: usize, end: usize, c: usize, value: f64) -> &mut Self {
        self.known_end[e][end][c] = true;
        self.traction[e][end][c] = value;
        self
    }

    /// Prescribes the displacement of local node `k`.
    pub fn fix(&mut self, k: usize, u: Vector2<f64>) -> &mut Self {
        self.kind[k] = [Prescribed::Displacement(u.x), Prescribed::Displacement(u.y)];
        self
    }

    /// A constant traction on element `e` (both ends).
    pub fn load_element(&mut self, e: usize, t: Vector2<f64>) -> &mut Self {
        self.traction[e] = [t, t];
        self
    }
}

/// A boundary solution.
#[derive(Debug, Clone, PartialEq)]
pub struct BemSolution {
    /// Displacement of every boundary node (local order).
    pub u: Vec<Vector2<f64>>,
    /// Traction at both ends of every element.
    pub t: Vec<[Vector2<f64>; 2]>,
}

/// The boundary of one object with its H and G matrices.
#[derive(Debug, Clone)]
pub struct BemModel {
    /// Boundary nodes (local order: loop after loop) and their mesh indices.
    pub points: Vec<Point2<f64>>,
    pub mesh_nodes: Vec<usize>,
    /// Elements as local node pairs, the object on the left of a → b.
    pub elements: Vec<[usize; 2]>,
    /// Mesh node → local node (`usize::MAX` inside).
    pub local: Vec<usize>,
    pub thickness: f64,
    shear: f64,
    nu: f64,
    /// H (2m × 2m) and G per element end (2m × 4E).
    h: Mat<f64>,
    g: Mat<f64>,
}

const GAUSS8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_48),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_48),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

impl BemModel {
    /// The boundary model of `mesh` with `material` (plane stress).
    pub fn new(mesh: &TriMesh2d, material: &Material) -> Result<Self, BemError> {
        material.validate()?;
        let mut points = Vec::new();
        let mut mesh_nodes = Vec::new();
        let mut elements = Vec::new();
        let mut local = vec![usize::MAX; mesh.num_vertices()];
        let v = mesh.vertices();
        for l in mesh.loops() {
            let start = points.len();
            let n = l.nodes.len();
            for (i, &k) in l.nodes.iter().enumerate() {
                local[k] = points.len();
                points.push(v[k]);
                mesh_nodes.push(k);
                elements.push([start + i, start + (i + 1) % n]);
            }
        }
        for (e, &[a, b]) in elements.iter().enumerate() {
            if (points[b] - points[a]).norm() == 0.0 {
                return Err(BemError::ZeroLength {
                    element: e,
                    a: mesh_nodes[a],
                    b: mesh_nodes[b],
                });
            }
        }
        // H (2m × 2m), G (2m × 4E = 4m²·2), then the flexibility's continuous G, the bordered
        // system and its LU: about six 2m × 2m blocks at the peak.
        let dofs = 2 * points.len();
        crate::budget::check_entries(
            "the boundary-element matrices H, G and the system LU (about six 2m × 2m blocks)",
            crate::budget::dense_entries(dofs, dofs, 6),
        )?;
        let nu = material.poisson / (1.0 + material.poisson);
        let shear = material.young / (2.0 * (1.0 + material.poisson));
        let mut model = Self {
            points,
            mesh_nodes,
            elements,
            local,
            thickness: material.thickness,
            shear,
            nu,
            h: Mat::zeros(0, 0),
            g: Mat::zeros(0, 0),
        };
        model.assemble();
        Ok(model)
    }

    /// Number of boundary nodes m.
    pub fn num_nodes(&self) -> usize {
        self.points.len()
    }

    /// Number of elements.
    pub fn num_elements(&self) -> usize {
        self.elements.len()
    }

    /// Kelvin displacement kernel U (rows: load direction) at field point p for source q.
    fn kernel_u(&self, q: Point2<f64>, p: Point2<f64>) -> Matrix2<f64> {
        let d = p - q;
        let r = d.norm();
        let rd = d / r;
        let c = 1.0 / (8.0 * std::f64::consts::PI * self.shear * (1.0 - self.nu));
        let lnr = -(3.0 - 4.0 * self.nu) * r.ln();
        Matrix2::new(
            c * (lnr + rd.x * rd.x),
            c * rd.x * rd.y,
            c * rd.x * rd.y,
            c * (lnr + rd.y * rd.y),
        )
    }

    /// Kelvin traction kernel T at field point p with outward normal n, source q.
    fn kernel_t(&self, q: Point2<f64>, p: Point2<f64>, n: Vector2<f64>) -> Matrix2<f64> {
        let d = p - q;
        let r = d.norm();
        let rd = d / r;
        let drdn = rd.dot(&n);
        let c = -1.0 / (4.0 * std::f64::consts::PI * (1.0 - self.nu) * r);
        let a = 1.0 - 2.0 * self.nu;
        Matrix2::from_fn(|i, j| {
            let delta = if i == j { 1.0 } else { 0.0 };
            c * ((a * delta + 2.0 * rd[i] * rd[j]) * drdn - a * (rd[i] * n[j] - rd[j] * n[i]))
        })
    }

    /// Element geometry: start, unit tangent, outward normal, length.
    fn geometry(&self, e: usize) -> (Point2<f64>, Vector2<f64>, Vector2<f64>, f64) {
        let [a, b] = self.elements[e];
        let d = self.points[b] - self.points[a];
        let l = d.norm();
        let t = d / l;
        (self.points[a], t, Vector2::new(t.y, -t.x), l)
    }

    /// ∫ over element e of (U N_a, U N_b, T N_a, T N_b) for a source q off the element, by
    /// Gauss quadrature on sub-segments no longer than their distance to q.
    fn integrate(&self, q: Point2<f64>, e: usize) -> [Matrix2<f64>; 4] {
        let (pa, t, n, l) = self.geometry(e);
        let mut out = [Matrix2::zeros(); 4];
        let mut stack = vec![(0.0, l, 0usize)];
        while let Some((s0, s1, depth)) = stack.pop() {
            let len = s1 - s0;
            let mid = pa + t * (0.5 * (s0 + s1));
            let dist = (mid - q).norm() - 0.5 * len;
            if len > dist.max(0.0) && depth < 30 {
                let sm = 0.5 * (s0 + s1);
                stack.push((s0, sm, depth + 1));
                stack.push((sm, s1, depth + 1));
                continue;
            }
            for (x, w) in GAUSS8 {
                let s = s0 + 0.5 * (x + 1.0) * len;
                let p = pa + t * s;
                let wt = 0.5 * len * w;
                let (na, nb) = (1.0 - s / l, s / l);
                let u = self.kernel_u(q, p) * wt;
                let tk = self.kernel_t(q, p, n) * wt;
                out[0] += u * na;
                out[1] += u * nb;
                out[2] += tk * na;
                out[3] += tk * nb;
            }
        }
        out
    }

    fn assemble(&mut self) {
        let m = self.num_nodes();
        let ne = self.num_elements();
        let mut h = Mat::<f64>::zeros(2 * m, 2 * m);
        let mut g = Mat::<f64>::zeros(2 * m, 4 * ne);
        let c1 = 1.0 / (8.0 * std::f64::consts::PI * self.shear * (1.0 - self.nu));
        let c2 = (1.0 - 2.0 * self.nu) / (4.0 * std::f64::consts::PI * (1.0 - self.nu));
        for i in 0..m {
            let q = self.points[i];
            for e in 0..ne {
                let [a, b] = self.elements[e];
                let (_, t, n, l) = self.geometry(e);
                let blocks = if i == a || i == b {
                    // Log-singular G in closed form (3.22)–(3.24): the r,i r,j part is constant
                    // on a straight element. The T part towards the other node is finite:
                    // ∫ N/r ds = 1 with r̂ along the element.
                    let (near, far) = if i == a { (1.5, 0.5) } else { (0.5, 1.5) };
                    let ln = -(3.0 - 4.0 * self.nu);
                    let tt = t * t.transpose();
                    let ga = (Matrix2::identity() * (ln * 0.5 * l * (l.ln() - near)) + tt * (0.5 * l)) * c1;
                    let gb = (Matrix2::identity() * (ln * 0.5 * l * (l.ln() - far)) + tt * (0.5 * l)) * c1;
                    let rd = if i == a { t } else { -t };
                    let skew = Matrix2::from_fn(|r, s| c2 * (rd[r] * n[s] - rd[s] * n[r]));
                    if i == a {
                        [ga, gb, Matrix2::zeros(), skew]
                    } else {
                        [ga, gb, skew, Matrix2::zeros()]
                    }
                } else {
                    self.integrate(q, e)
                };
                for r in 0..2 {
                    for s in 0..2 {
                        g[(2 * i + r, 4 * e + s)] += blocks[0][(r, s)];
                        g[(2 * i + r, 4 * e + 2 + s)] += blocks[1][(r, s)];
                        if a != i {
                            h[(2 * i + r, 2 * a + s)] += blocks[2][(r, s)];
                        }
                        if b != i {
                            h[(2 * i + r, 2 * b + s)] += blocks[3][(r, s)];
                        }
                    }
                }
            }
            // Diagonal block from rigid translations (3.27): H applied to a translation is 0.
            for r in 0..2 {
                for s in 0..2 {
                    let sum: f64 = (0..m)
                        .filter(|&j| j != i)
                        .map(|j| h[(2 * i + r, 2 * j + s)])
                        .sum();
                    h[(2 * i + r, 2 * i + s)] = -sum;
                }
            }
        }
        self.h = h;
        self.g = g;
    }

    /// G with continuous nodal tractions: the columns of the element ends at each node summed.
    fn g_continuous(&self) -> Mat<f64> {
        let m = self.num_nodes();
        let mut gc = Mat::<f64>::zeros(2 * m, 2 * m);
        for (e, nodes) in self.elements.iter().enumerate() {
            for (end, &k) in nodes.iter().enumerate() {
                for c in 0..2 {
                    for row in 0..2 * m {
                        gc[(row, 2 * k + c)] += self.g[(row, 4 * e + 2 * end + c)];
                    }
                }
            }
        }
        gc
    }

    /// The orthonormal rigid-motion basis on the boundary nodes (2m × 3).
    fn rigid_basis(&self) -> Mat<f64> {
        let m = self.num_nodes();
        let c = self.points.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / m as f64;
        let mut n = Mat::<f64>::zeros(2 * m, 3);
        for (k, p) in self.points.iter().enumerate() {
            n[(2 * k, 0)] = 1.0;
            n[(2 * k + 1, 1)] = 1.0;
            n[(2 * k, 2)] = -(p.y - c.y);
            n[(2 * k + 1, 2)] = p.x - c.x;
        }
        // Gram–Schmidt on the three columns.
        for j in 0..3 {
            for i in 0..j {
                let d: f64 = (0..2 * m).map(|r| n[(r, i)] * n[(r, j)]).sum();
                for r in 0..2 * m {
                    n[(r, j)] -= d * n[(r, i)];
                }
            }
            let norm: f64 = (0..2 * m).map(|r| n[(r, j)] * n[(r, j)]).sum::<f64>().sqrt();
            for r in 0..2 * m {
                n[(r, j)] /= norm;
            }
        }
        n
    }

    /// Solves the mixed problem. Without any prescribed displacement the object is free: the
    /// rigid part of u is then removed (Nᵀu = 0), and the tractions should be in equilibrium.
    pub fn solve(&self, bc: &BoundaryConditions) -> Result<BemSolution, BemError> {
        let m = self.num_nodes();
        if bc.kind.len() != m
            || bc.traction.len() != self.num_elements()
            || bc.known_end.len() != self.num_elements()
        {
            return Err(BemError::BadConditions {
                expected: m,
                got: bc.kind.len(),
            });
        }
        // Columns of the unknown nodal tractions: the element ends at each node that do not
        // have a given traction.
        let mut gc = Mat::<f64>::zeros(2 * m, 2 * m);
        let mut carried = vec![[false; 2]; m];
        for (e, nodes) in self.elements.iter().enumerate() {
            for (end, &k) in nodes.iter().enumerate() {
                for c in 0..2 {
                    if matches!(bc.kind[k][c], Prescribed::Displacement(_)) && !bc.known_end[e][end][c] {
                        carried[k][c] = true;
                        for row in 0..2 * m {
                            gc[(row, 2 * k + c)] += self.g[(row, 4 * e + 2 * end + c)];
                        }
                    }
                }
            }
        }
        if let Some(k) = (0..m)
            .find(|&k| (0..2).any(|c| matches!(bc.kind[k][c], Prescribed::Displacement(_)) && !carried[k][c]))
        {
            // Both ends given and the displacement prescribed: nothing left to solve for there.
            return Err(BemError::BadConditions { expected: m, got: k });
        }
        let free = bc
            .kind
            .iter()
            .all(|k| k.iter().all(|p| matches!(p, Prescribed::Traction)));
        if !free {
            // The prescribed displacement components must fix all three rigid motions.
            let n = self.rigid_basis();
            let rows: Vec<usize> = (0..2 * m)
                .filter(|&r| matches!(bc.kind[r / 2][r % 2], Prescribed::Displacement(_)))
                .collect();
            let sub = nalgebra::DMatrix::from_fn(rows.len(), 3, |i, j| n[(rows[i], j)]);
            let sv = sub.singular_values();
            let max = sv.max();
            if sv.len() < 3 || sv.iter().filter(|&&x| x > 1e-8 * max).count() < 3 {
                return Err(BemError::Singular);
            }
        }
        let extra = if free { 3 } else { 0 };
        let dim = 2 * m + extra;
        let mut a = Mat::<f64>::zeros(dim, dim);
        let mut rhs = Mat::<f64>::zeros(dim, 1);
        // Known tractions: + G t on the right.
        for (e, nodes) in self.elements.iter().enumerate() {
            for (end, &k) in nodes.iter().enumerate() {
                for c in 0..2 {
                    if matches!(bc.kind[k][c], Prescribed::Traction) || bc.known_end[e][end][c] {
                        let t = bc.traction[e][end][c];
                        if t != 0.0 {
                            for row in 0..2 * m {
                                rhs[(row, 0)] += self.g[(row, 4 * e + 2 * end + c)] * t;
                            }
                        }
                    }
                }
            }
        }
        for k in 0..m {
            for c in 0..2 {
                let col = 2 * k + c;
                match bc.kind[k][c] {
                    Prescribed::Traction => {
                        for row in 0..2 * m {
                            a[(row, col)] = self.h[(row, col)];
                        }
                    }
                    Prescribed::Displacement(u) => {
                        for row in 0..2 * m {
                            a[(row, col)] = -gc[(row, col)];
                            rhs[(row, 0)] -= self.h[(row, col)] * u;
                        }
                    }
                }
            }
        }
        if free {
            let n = self.rigid_basis();
            for j in 0..3 {
                for row in 0..2 * m {
                    a[(row, 2 * m + j)] = n[(row, j)];
                    a[(2 * m + j, row)] = n[(row, j)];
                }
            }
        }
        let b = rhs.clone();
        let lu = a.partial_piv_lu();
        lu.solve_in_place(rhs.as_mut());
        // A (nearly) singular system shows as a solution that does not solve it.
        let residual = &a * &rhs - &b;
        let rn = (0..dim).map(|r| residual[(r, 0)].abs()).fold(0.0, f64::max);
        let bn = (0..dim).map(|r| b[(r, 0)].abs()).fold(0.0, f64::max);
        if (0..dim).any(|r| !rhs[(r, 0)].is_finite()) || rn > 1e-8 * bn.max(1e-300) {
            return Err(BemError::Singular);
        }
        let mut u = vec![Vector2::zeros(); m];
        let mut tn = vec![Vector2::zeros(); m];
        for k in 0..m {
            for c in 0..2 {
                match bc.kind[k][c] {
                    Prescribed::Traction => u[k][c] = rhs[(2 * k + c, 0)],
                    Prescribed::Displacement(v) => {
                        u[k][c] = v;
                        tn[k][c] = rhs[(2 * k + c, 0)];
                    }
                }
            }
        }
        let t = self
            .elements
            .iter()
            .enumerate()
            .map(|(e, nodes)| {
                [0, 1].map(|end| {
                    let k = nodes[end];
                    Vector2::from_fn(|c, _| match bc.kind[k][c] {
                        Prescribed::Traction => bc.traction[e][end][c],
                        Prescribed::Displacement(_) if bc.known_end[e][end][c] => bc.traction[e][end][c],
                        Prescribed::Displacement(_) => tn[k][c],
                    })
                })
            })
            .collect();
        Ok(BemSolution { u, t })
    }

    /// The finger set-up (3.30): the element starting at mesh node `still` is held, the element
    /// starting at `moving` is displaced by `d`, the rest of the boundary is traction-free.
    pub fn finger_conditions(
        &self,
        still: usize,
        moving: usize,
        d: Vector2<f64>,
    ) -> Result<BoundaryConditions, BemError> {
        let mut bc = BoundaryConditions::traction_free(self);
        let mut segments = Vec::new();
        for (node, u) in [(still, Vector2::zeros()), (moving, d)] {
            let k = *self
                .local
                .get(node)
                .filter(|&&k| k != usize::MAX)
                .ok_or(BemError::NotOnBoundary(node))?;
            let [a, b] = self.elements[k];
            bc.fix(a, u).fix(b, u);
            segments.push(k);
        }
        // Only the finger segments carry traction: the neighbouring elements stay traction-free
        // right up to the segment ends (a traction jump there, as under a finger).
        for &k in &segments {
            let [a, b] = self.elements[k];
            for (e, nodes) in self.elements.iter().enumerate() {
                if segments.contains(&e) {
                    continue;
                }
                for (end, &n) in nodes.iter().enumerate() {
                    if n == a || n == b {
                        bc.give_end_traction(e, end, 0, 0.0)
                            .give_end_traction(e, end, 1, 0.0);
                    }
                }
            }
        }
        Ok(bc)
    }

    /// Force (N) the boundary carries on the elements touching local nodes `nodes`:
    /// thickness × ∫ t over those elements, each element end counted with its half.
    pub fn force_on(&self, sol: &BemSolution, nodes: &[usize]) -> Vector2<f64> {
        let mut f = Vector2::zeros();
        for (e, ends) in self.elements.iter().enumerate() {
            let (_, _, _, l) = self.geometry(e);
            for (end, k) in ends.iter().enumerate() {
                if nodes.contains(k) {
                    f += sol.t[e][end] * (0.5 * l);
                }
            }
        }
        f * self.thickness
    }

    /// Winding number of the boundary around `x`: 1 inside the object (the object lies on the
    /// left of every element), 0 outside it or in a hole; `None` for a point on an element.
    pub fn winding_number(&self, x: Point2<f64>) -> Option<f64> {
        let mut turn = 0.0;
        for &[a, b] in &self.elements {
            let (pa, pb) = (self.points[a] - x, self.points[b] - x);
            let (cross, dot) = (pa.perp(&pb), pa.dot(&pb));
            let len = (self.points[b] - self.points[a]).norm();
            // On the element (collinear and between its ends, to round-off).
            if cross.abs() <= 1e-12 * len * (pa.norm() + pb.norm()) && dot <= 0.0 {
                return None;
            }
            turn += cross.atan2(dot);
        }
        Some(turn / std::f64::consts::TAU)
    }

    /// Displacement at an interior point by Somigliana's identity (3.11);
    /// [`BemError::NotInterior`] for a point outside the object, in a hole, on the boundary
    /// or not finite (where the identity gives no displacement of the object).
    pub fn interior_displacement(&self, sol: &BemSolution, x: Point2<f64>) -> Result<Vector2<f64>, BemError> {
        if !(x.x.is_finite() && x.y.is_finite()) || self.winding_number(x).is_none_or(|w| w.abs() < 0.5) {
            return Err(BemError::NotInterior(x.x, x.y));
        }
        let mut u = Vector2::zeros();
        for (e, &[a, b]) in self.elements.iter().enumerate() {
            let [ua, ub, ta, tb] = self.integrate(x, e);
            u += ua * sol.t[e][0] + ub * sol.t[e][1] - ta * sol.u[a] - tb * sol.u[b];
        }
        if !(u.x.is_finite() && u.y.is_finite()) {
            return Err(BemError::NotInterior(x.x, x.y));
        }
        Ok(u)
    }

    /// Somigliana's identity at an interior point x as two 2 × 2m row blocks (a, b): for nodal
    /// forces F given as hat tractions and boundary displacements u, u(x) = a F − b u.
    pub fn interior_rows(&self, x: Point2<f64>) -> InteriorRows {
        let m = self.num_nodes();
        let share = self.node_lengths();
        let mut a = vec![[0.0; 2]; 2 * m];
        let mut b = vec![[0.0; 2]; 2 * m];
        for (e, &[p, q]) in self.elements.iter().enumerate() {
            let [ua, ub, ta, tb] = self.integrate(x, e);
            for (node, u, t) in [(p, ua, ta), (q, ub, tb)] {
                let w = 1.0 / (self.thickness * share[node]);
                for c in 0..2 {
                    for row in 0..2 {
                        a[2 * node + c][row] += u[(row, c)] * w;
                        b[2 * node + c][row] += t[(row, c)];
                    }
                }
            }
        }
        (a, b)
    }

    /// Half the lengths of the elements at each node (the L_k of a nodal force's hat traction).
    pub fn node_lengths(&self) -> Vec<f64> {
        let mut share = vec![0.0; self.num_nodes()];
        for (e, &[p, q]) in self.elements.iter().enumerate() {
            let l = self.geometry(e).3;
            share[p] += 0.5 * l;
            share[q] += 0.5 * l;
        }
        share
    }

    /// The boundary solution of nodal forces `f` (2m, N) given as hat tractions f/(h L_k),
    /// with boundary displacements `u` (from [`Self::flexibility`]).
    pub fn nodal_force_solution(&self, f: &[f64], u: Vec<Vector2<f64>>) -> BemSolution {
        let share = self.node_lengths();
        let t = self
            .elements
            .iter()
            .map(|nodes| nodes.map(|k| Vector2::new(f[2 * k], f[2 * k + 1]) / (self.thickness * share[k])))
            .collect();
        BemSolution { u, t }
    }

    /// Boundary displacements (2m × 2m) of the free object under unit nodal forces at each
    /// boundary DOF (hat tractions F/(h L_k)), rigid part removed. Columns of non-equilibrated
    /// unit loads are meaningful only in self-equilibrated combinations, as for K⁺.
    pub fn flexibility(&self) -> Result<Mat<f64>, BemError> {
        let m = self.num_nodes();
        let gc = self.g_continuous();
        let n = self.rigid_basis();
        let dim = 2 * m + 3;
        let mut a = Mat::<f64>::zeros(dim, dim);
        for row in 0..2 * m {
            for col in 0..2 * m {
                a[(row, col)] = self.h[(row, col)];
            }
            for j in 0..3 {
                a[(row, 2 * m + j)] = n[(row, j)];
                a[(2 * m + j, row)] = n[(row, j)];
            }
        }
        let share = self.node_lengths();
        let mut rhs = Mat::<f64>::zeros(dim, 2 * m);
        for col in 0..2 * m {
            let scale = 1.0 / (self.thickness * share[col / 2]);
            for row in 0..2 * m {
                rhs[(row, col)] = gc[(row, col)] * scale;
            }
        }
        let lu = a.partial_piv_lu();
        lu.solve_in_place(rhs.as_mut());
        if (0..2 * m).any(|r| (0..2 * m).any(|c| !rhs[(r, c)].is_finite())) {
            return Err(BemError::Singular);
        }
        Ok(rhs.subrows(0, 2 * m).to_owned())
    }
}
