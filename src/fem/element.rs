//! Elements and meshes as the assembler sees them, written once for both dimensions.
//!
//! An [`Element`] is a kind of linear-elastic finite element in `D` dimensions: how many nodes
//! it has, its stiffness B^T D B times its volume, its volume (for weights) and its strain
//! energy density. A [`FeMesh`] is a set of vertices and elements of one kind. The assembler,
//! gravity loads, strain-energy densities, rigid modes and solvers are generic over these two
//! traits, so the plane-stress triangle ([`Tri3`], thesis (3.2)–(3.3)) and the linear
//! tetrahedron ([`super::Tet4`], (6.13)–(6.23)) share every line of that code.

use nalgebra::{Point, Point2, SMatrix, SVector};

use super::material::{ElasticMaterial, Material};
use super::tri3::{tri3_stiffness, tri3_strain_matrix};
use crate::mesh::TriMesh2d;

/// Largest number of nodes of any element kind (the linear tetrahedron's four).
pub const MAX_ELEMENT_NODES: usize = 4;

/// A kind of linear-elastic finite element in `D` dimensions.
///
/// Local DOF order everywhere: node 0's `D` components, then node 1's, and so on.
pub trait Element<const D: usize> {
    /// Nodes per element (3 for [`Tri3`], 4 for [`super::Tet4`]); at most [`MAX_ELEMENT_NODES`].
    const NODES: usize;
    /// Name of the element kind, as fenris and Gmsh name them ("Tri3", "Tet4").
    const NAME: &'static str;
    /// The material model (plane stress with a thickness in 2D, an isotropic solid in 3D).
    type Material: ElasticMaterial;

    /// Writes the element stiffness K_e = V Bᵀ D B into `out`, row-major, (NODES·D)² entries.
    /// `p` holds the element's `NODES` vertices in element order (positively oriented).
    fn stiffness(p: &[Point<f64, D>], material: &Self::Material, out: &mut [f64]);

    /// The element's volume: area × thickness for plane stress, the volume of a tetrahedron.
    /// Its weight is density × volume × g.
    fn volume(p: &[Point<f64, D>], material: &Self::Material) -> f64;

    /// Strain energy density ½ εᵀ D ε (J/m³) for the element's nodal displacements `u`
    /// (NODES·D entries, local order).
    fn strain_energy_density(p: &[Point<f64, D>], material: &Self::Material, u: &[f64]) -> f64;
}

/// A mesh of one element kind, as the assembler and the solvers see it.
///
/// Vertex `k` owns DOFs `D k … D k + D − 1`, as Δ = (δ0ᵀ, …, δ_{n−1}ᵀ)ᵀ in §3.2 and §6.1.
pub trait FeMesh<const D: usize>: Sync {
    /// The element kind of every element.
    type Element: Element<D>;
    /// Vertex positions.
    fn vertices(&self) -> &[Point<f64, D>];
    /// Number of elements.
    fn num_elements(&self) -> usize;
    /// Vertex indices of element `e` (`Element::NODES` of them).
    fn element(&self, e: usize) -> &[usize];
}

/// The material type of a mesh's elements.
pub type MaterialOf<const D: usize, M> = <<M as FeMesh<D>>::Element as Element<D>>::Material;

/// The vertices of element `e` gathered into a stack buffer; the first `NODES` are valid.
pub(crate) fn element_points<const D: usize, M: FeMesh<D>>(
    mesh: &M,
    e: usize,
) -> ([Point<f64, D>; MAX_ELEMENT_NODES], usize) {
    let v = mesh.vertices();
    let nodes = mesh.element(e);
    let mut p = [Point::<f64, D>::origin(); MAX_ELEMENT_NODES];
    for (slot, &k) in p.iter_mut().zip(nodes) {
        *slot = v[k];
    }
    (p, nodes.len())
}

/// The plane-stress 3-node triangle (constant strain triangle) of thesis §3.2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tri3;

impl Element<2> for Tri3 {
    const NODES: usize = 3;
    const NAME: &'static str = "Tri3";
    type Material = Material;

    fn stiffness(p: &[Point2<f64>], material: &Material, out: &mut [f64]) {
        let ke = tri3_stiffness([p[0], p[1], p[2]], material);
        for i in 0..6 {
            for j in 0..6 {
                out[i * 6 + j] = ke[(i, j)];
            }
        }
    }

    fn volume(p: &[Point2<f64>], material: &Material) -> f64 {
        let (_, area) = tri3_strain_matrix([p[0], p[1], p[2]]);
        area * material.thickness
    }

    fn strain_energy_density(p: &[Point2<f64>], material: &Material, u: &[f64]) -> f64 {
        let (b, _) = tri3_strain_matrix([p[0], p[1], p[2]]);
        let ue = SVector::<f64, 6>::from_fn(|i, _| u[i]);
        let eps: SMatrix<f64, 3, 1> = b * ue;
        0.5 * eps.dot(&(material.plane_stress_matrix() * eps))
    }
}

impl FeMesh<2> for TriMesh2d {
    type Element = Tri3;

    fn vertices(&self) -> &[Point2<f64>] {
        TriMesh2d::vertices(self)
    }

    fn num_elements(&self) -> usize {
        self.num_triangles()
    }

    fn element(&self, e: usize) -> &[usize] {
        &self.triangles()[e]
    }
}
