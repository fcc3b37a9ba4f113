//! Static deformation of an object under its own weight with some nodes held fixed — the sag
//! of a solid resting on its base (thesis (7.1) with F = 0: K Δ = G, Δ = 0 at the supports),
//! written once for both dimensions. Gravity acts along −(last coordinate): −z in space,
//! −y in the plane, g = 9.81 m/s².
//!
//! [`GravitySolver`] keeps the assembly pattern and the symbolic factorization, so re-solving
//! for another material, or for moved vertices with the same connectivity (the restoration of
//! Chapter 7), redoes only the numeric work.

use nalgebra::{Point, SVector};

use crate::fem::{Element, FeMesh, FemError, MaterialOf, StiffnessAssembler, gravity_loads};
use crate::solve::{ConstrainedPlan, ConstrainedSolver, Ordering, Precision, SolveError};

/// Standard gravity (m/s²).
pub const G: f64 = 9.81;

/// Why a gravity problem was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GravityError {
    /// No node is held fixed: the object would fall.
    #[error("no node is fixed: the object needs supports (e.g. the nodes on its base)")]
    NoFixedNode,
    /// Every node is fixed: nothing can deform.
    #[error("all {nodes} nodes are fixed; nothing is left to deform")]
    AllFixed { nodes: usize },
    /// A support node index does not exist.
    #[error("support node {node} does not exist (the mesh has {nodes} nodes)")]
    NodeOutOfRange { node: usize, nodes: usize },
    /// The fixed nodes lie on a line (in 3D) or coincide (in 2D), so a rigid rotation about
    /// them is free (Lemma 2: at least three non-collinear nodes in 3D).
    #[error(
        "the {fixed} fixed nodes span only a {span}-dimensional set; at least {needed} dimensions are needed to stop every rigid motion (Lemma 2)"
    )]
    UnderConstrained {
        fixed: usize,
        span: usize,
        needed: usize,
    },
    /// A support option is out of range (e.g. `Lowest(0)`, a non-finite height).
    #[error("invalid support: {0}")]
    InvalidSupport(String),
    /// The mesh changed connectivity since the solver was built.
    #[error("the mesh has {got} elements, the solver was built for {expected}")]
    MeshChanged { expected: usize, got: usize },
    #[error(transparent)]
    Fem(#[from] FemError),
    #[error(transparent)]
    Solve(#[from] SolveError),
}

/// Which nodes hold the object.
#[derive(Debug, Clone, PartialEq)]
pub enum Support {
    /// The nodes on the base plane: height within [`BASE_PLANE_TOL`] × the object's size (its
    /// bounding-box diagonal) of the lowest node's, so that single-precision coordinates
    /// count. On an object set on its resting facet ([`crate::mesh::placement`]) these are
    /// the nodes on that facet: a flat base, a ring, feet, or a ball's three (the default of
    /// `softgrasp gravity`).
    BasePlane,
    /// The nodes whose height is at most this value (m).
    Below(f64),
    /// The `n` lowest nodes (ties broken by index).
    Lowest(usize),
    /// These nodes.
    Nodes(Vec<usize>),
}

/// Height tolerance of [`Support::BasePlane`], relative to the bounding-box diagonal (the
/// resting facet's, [`crate::mesh::placement::RESTING_TOL`]).
pub const BASE_PLANE_TOL: f64 = crate::mesh::placement::RESTING_TOL;

impl Support {
    /// The fixed nodes (sorted, unique) of `vertices` for this support.
    pub fn nodes<const D: usize>(&self, vertices: &[Point<f64, D>]) -> Result<Vec<usize>, GravityError> {
        let n = vertices.len();
        let h = |k: usize| vertices[k][D - 1];
        let (lo, hi) = vertices.iter().fold(
            ([f64::INFINITY; D], [f64::NEG_INFINITY; D]),
            |(mut lo, mut hi), p| {
                for c in 0..D {
                    lo[c] = lo[c].min(p[c]);
                    hi[c] = hi[c].max(p[c]);
                }
                (lo, hi)
            },
        );
        let diag = (0..D).map(|c| (hi[c] - lo[c]).powi(2)).sum::<f64>().sqrt();
        let lo = lo[D - 1];
        let mut nodes: Vec<usize> = match self {
            Support::BasePlane => {
                let tol = BASE_PLANE_TOL * diag;
                (0..n).filter(|&k| h(k) <= lo + tol).collect()
            }
            Support::Below(z) => {
                if !z.is_finite() {
                    return Err(GravityError::InvalidSupport(format!("height {z} is not finite")));
                }
                (0..n).filter(|&k| h(k) <= *z).collect()
            }
            Support::Lowest(count) => {
                if *count == 0 {
                    return Err(GravityError::InvalidSupport(
                        "the number of lowest nodes must be at least 1".into(),
                    ));
                }
                let mut order: Vec<usize> = (0..n).collect();
                order.sort_by(|&a, &b| h(a).total_cmp(&h(b)).then(a.cmp(&b)));
                order.truncate(*count);
                order
            }
            Support::Nodes(list) => {
                if let Some(&node) = list.iter().find(|&&k| k >= n) {
                    return Err(GravityError::NodeOutOfRange { node, nodes: n });
                }
                list.clone()
            }
        };
        nodes.sort_unstable();
        nodes.dedup();
        if nodes.is_empty() {
            return Err(GravityError::NoFixedNode);
        }
        if nodes.len() == n {
            return Err(GravityError::AllFixed { nodes: n });
        }
        let span = affine_span(&nodes.iter().map(|&k| vertices[k]).collect::<Vec<_>>());
        // Fixing every component of the nodes stops all rigid motions when they span D − 1
        // dimensions: two distinct nodes in the plane, three non-collinear ones in space.
        if span + 1 < D {
            return Err(GravityError::UnderConstrained {
                fixed: nodes.len(),
                span,
                needed: D - 1,
            });
        }
        Ok(nodes)
    }
}

pub use crate::mesh::geometry::affine_span;

/// The deformation of an object under its weight, with what the workbench and the CLI report.
#[derive(Debug, Clone, PartialEq)]
pub struct Sag {
    /// Displacement of every node (D n entries), zero at the fixed nodes.
    pub displacement: Vec<f64>,
    /// The fixed nodes, sorted.
    pub fixed: Vec<usize>,
    /// Reaction force at each fixed DOF (D per fixed node, in order): the supports carry the
    /// weight.
    pub reactions: Vec<f64>,
    /// Largest nodal displacement |δ_k| (m).
    pub max_displacement: f64,
    /// Height (extent along the vertical axis) before and after (m).
    pub height: [f64; 2],
    /// Volume before and after (m³; area × thickness for a plate).
    pub volume: [f64; 2],
    /// The weight m g carried by the supports (N).
    pub weight: f64,
}

/// Gravity solves on one mesh connectivity and support set, with the assembly pattern and
/// the symbolic factorization kept between solves.
#[derive(Debug, Clone)]
pub struct GravitySolver {
    assembler: StiffnessAssembler,
    solver: ConstrainedSolver,
    fixed: Vec<usize>,
    elements: usize,
    dim: usize,
}

/// A mesh seen with other vertex positions and the same elements (an estimate of the
/// gravity-free shape, the deformed shape): what re-assembly on a moved mesh needs.
#[derive(Debug, Clone, Copy)]
pub struct MovedMesh<'a, const D: usize, M> {
    /// The mesh whose elements are used.
    pub mesh: &'a M,
    /// Vertex positions (as many as the mesh has).
    pub vertices: &'a [Point<f64, D>],
}

impl<const D: usize, M: FeMesh<D>> FeMesh<D> for MovedMesh<'_, D, M> {
    type Element = M::Element;
    fn vertices(&self) -> &[Point<f64, D>] {
        self.vertices
    }
    fn num_elements(&self) -> usize {
        self.mesh.num_elements()
    }
    fn element(&self, e: usize) -> &[usize] {
        self.mesh.element(e)
    }
}

/// The vertices of `mesh` moved by `scale × displacement`.
pub fn moved_vertices<const D: usize>(
    vertices: &[Point<f64, D>],
    displacement: &[f64],
    scale: f64,
) -> Vec<Point<f64, D>> {
    vertices
        .iter()
        .zip(displacement.chunks_exact(D))
        .map(|(p, u)| p + SVector::<f64, D>::from_fn(|c, _| scale * u[c]))
        .collect()
}

/// Volume of `mesh` (area × thickness for plates) at its current vertices.
pub fn mesh_volume<const D: usize, M: FeMesh<D>>(mesh: &M, material: &MaterialOf<D, M>) -> f64 {
    (0..mesh.num_elements())
        .map(|e| {
            let (p, np) = crate::fem::element_points(mesh, e);
            <M::Element as Element<D>>::volume(&p[..np], material)
        })
        .sum()
}

/// Extent of the vertices along the vertical (last) axis.
pub fn height<const D: usize>(vertices: &[Point<f64, D>]) -> f64 {
    let (lo, hi) = vertices
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[D - 1]), hi.max(p[D - 1]))
        });
    hi - lo
}

/// The downward gravity vector in `D` dimensions.
pub fn down<const D: usize>() -> SVector<f64, D> {
    let mut g = SVector::<f64, D>::zeros();
    g[D - 1] = -G;
    g
}

/// Factors with at least this many entries are factorised in single precision with each solve
/// refined in double ([`Precision::Mixed`]); smaller ones in double. Factorization + solve on
/// Kuhn cubes (`bench fem3d`, 2026-12-16): 1.8 M entries 44 ms mixed against 57 ms double,
/// 4.5 M 136 against 176 ms, 7.5 M 242 against 331 ms; the 20.8k-vertex Gmsh cube (46 M) 1.77
/// against 2.79 s. The threshold is set above the point where mixed starts to win, so that
/// small solids (the 1,085-vertex jelly's 0.5 M entries, the test meshes) keep the plain f64
/// path, whose results are reproducible to the last bit.
pub const MIXED_MIN_FACTOR_NNZ: usize = 4_000_000;

impl GravitySolver {
    /// Assembles K of `mesh` for `material` and factorises it with every DOF of the `fixed`
    /// nodes prescribed (to zero): in mixed precision when the factor has at least
    /// [`MIXED_MIN_FACTOR_NNZ`] entries, else in double.
    pub fn new<const D: usize, M: FeMesh<D>>(
        mesh: &M,
        material: &MaterialOf<D, M>,
        fixed: &[usize],
    ) -> Result<Self, GravityError> {
        Self::with_precision(mesh, material, fixed, None)
    }

    /// As [`Self::new`] with the factorization's precision chosen (`None`: by the factor's
    /// size, as [`Self::new`]). Solves give the f64 answer either way.
    pub fn with_precision<const D: usize, M: FeMesh<D>>(
        mesh: &M,
        material: &MaterialOf<D, M>,
        fixed: &[usize],
        precision: Option<Precision>,
    ) -> Result<Self, GravityError> {
        let fixed = Support::Nodes(fixed.to_vec()).nodes(mesh.vertices())?;
        let dofs: Vec<usize> = fixed
            .iter()
            .flat_map(|&v| (0..D).map(move |c| D * v + c))
            .collect();
        // The ordering needs only the node graph (from the elements): it runs while the
        // pattern is built, and the symbolic analysis while the values are assembled.
        let (assembler, ordering) = rayon::join(
            || StiffnessAssembler::new(mesh),
            || {
                if D < 3 {
                    return Ordering::Amd;
                }
                let adjacency = crate::solve::element_adjacency(
                    mesh.vertices().len(),
                    (0..mesh.num_elements()).map(|e| mesh.element(e)),
                );
                Ordering::for_node_graph(mesh.vertices(), &adjacency)
            },
        );
        let assembler = assembler?;
        let (k, plan) = rayon::join(
            || assembler.assemble(mesh, material),
            || ConstrainedPlan::new(assembler.pattern().as_ref(), &dofs, &ordering),
        );
        let plan = plan?;
        let precision = precision.unwrap_or(if plan.factor_nnz() >= MIXED_MIN_FACTOR_NNZ {
            Precision::Mixed
        } else {
            Precision::Double
        });
        let solver = plan.factor_with(k?, precision)?;
        Ok(Self {
            assembler,
            solver,
            fixed,
            elements: mesh.num_elements(),
            dim: D,
        })
    }

    /// The fixed nodes, sorted.
    pub fn fixed(&self) -> &[usize] {
        &self.fixed
    }

    /// The constrained solver (for other loads on the same supports).
    pub fn constrained(&self) -> &ConstrainedSolver {
        &self.solver
    }

    /// K of `mesh` (the connectivity this solver was built for) with `material`, on the cached
    /// pattern, without touching the factorization.
    pub fn assemble<const D: usize, M: FeMesh<D>>(
        &self,
        mesh: &M,
        material: &MaterialOf<D, M>,
    ) -> Result<faer::sparse::SparseColMat<usize, f64>, GravityError> {
        self.check(mesh)?;
        Ok(self.assembler.assemble(mesh, material)?)
    }

    /// Re-assembles K for `mesh` (same connectivity, possibly moved vertices) and `material`
    /// and redoes the numeric factorization only.
    pub fn refactor<const D: usize, M: FeMesh<D>>(
        &mut self,
        mesh: &M,
        material: &MaterialOf<D, M>,
    ) -> Result<(), GravityError> {
        self.check(mesh)?;
        let k = self.assembler.assemble(mesh, material)?;
        self.solver.refactor(k)?;
        Ok(())
    }

    /// Refactorises (numerically) for `k`, a matrix from [`Self::assemble`].
    pub fn refactor_matrix(&mut self, k: faer::sparse::SparseColMat<usize, f64>) -> Result<(), GravityError> {
        self.solver.refactor(k)?;
        Ok(())
    }

    fn check<const D: usize, M: FeMesh<D>>(&self, mesh: &M) -> Result<(), GravityError> {
        if mesh.num_elements() != self.elements || D != self.dim {
            return Err(GravityError::MeshChanged {
                expected: self.elements,
                got: mesh.num_elements(),
            });
        }
        Ok(())
    }

    /// Solves K Δ = G for the factorised K (the caller keeps `mesh` and `material` the ones
    /// of the last factorization) and reports the sag.
    pub fn solve<const D: usize, M: FeMesh<D>>(
        &self,
        mesh: &M,
        material: &MaterialOf<D, M>,
    ) -> Result<Sag, GravityError> {
        self.check(mesh)?;
        let load = gravity_loads(mesh, material, down::<D>())?;
        let sol = self
            .solver
            .solve(&load, &vec![0.0; self.solver.fixed_dofs().len()])?;
        let u = sol.displacement;
        let max_displacement = u
            .chunks_exact(D)
            .map(|d| d.iter().map(|x| x * x).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        let v = mesh.vertices();
        let moved = moved_vertices(v, &u, 1.0);
        let after = MovedMesh {
            mesh,
            vertices: &moved,
        };
        let weight = -load.iter().skip(D - 1).step_by(D).sum::<f64>();
        Ok(Sag {
            max_displacement,
            height: [height(v), height(&moved)],
            volume: [mesh_volume(mesh, material), mesh_volume(&after, material)],
            displacement: u,
            fixed: self.fixed.clone(),
            reactions: sol.reactions,
            weight,
        })
    }
}

/// The sag of `mesh` under its weight with the `support` nodes fixed (one assembly, one
/// factorization, one solve).
pub fn sag<const D: usize, M: FeMesh<D>>(
    mesh: &M,
    material: &MaterialOf<D, M>,
    support: &Support,
) -> Result<Sag, GravityError> {
    let fixed = support.nodes(mesh.vertices())?;
    GravitySolver::new(mesh, material, &fixed)?.solve(mesh, material)
}
