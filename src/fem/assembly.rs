//! Sparse global assembly of the stiffness matrix K (3.3) and of lumped gravity loads.
//!
//! The sparsity pattern and the element-to-value scatter map depend only on the mesh
//! connectivity, so [`StiffnessAssembler`] computes them once; re-assembling for another
//! material only recomputes the values.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use nalgebra::{Point2, Vector2};

use super::tri3::tri3_stiffness;
use super::{FemError, Material};
use crate::mesh::TriMesh2d;

/// Global stiffness assembly for one mesh with a cached sparsity pattern.
///
/// DOF numbering: vertex k owns DOFs 2k (x) and 2k+1 (y), as Δ = (δ0ᵀ, …, δ_{n−1}ᵀ)ᵀ in §3.2.
#[derive(Debug, Clone)]
pub struct StiffnessAssembler {
    symbolic: SymbolicSparseColMat<usize>,
    /// For each triangle, the position in the value array of each of its 36 local entries
    /// (row-major over the local 6 × 6 matrix).
    scatter: Vec<[u32; 36]>,
}

impl StiffnessAssembler {
    /// Builds the full (both triangles) sparsity pattern of K for `mesh`.
    pub fn new(mesh: &TriMesh2d) -> Result<Self, FemError> {
        let n = mesh.num_vertices();
        // Vertex adjacency including the vertex itself.
        let mut adj: Vec<Vec<usize>> = (0..n).map(|v| vec![v]).collect();
        for t in mesh.triangles() {
            for &a in t {
                for &b in t {
                    if a != b {
                        adj[a].push(b);
                    }
                }
            }
        }
        for a in adj.iter_mut() {
            a.sort_unstable();
            a.dedup();
        }
        let nnz: usize = adj.iter().map(|a| 4 * a.len()).sum();
        if nnz > u32::MAX as usize {
            return Err(FemError::TooLarge { dofs: 2 * n });
        }
        let mut col_ptr = Vec::with_capacity(2 * n + 1);
        let mut row_idx = Vec::with_capacity(nnz);
        col_ptr.push(0usize);
        for a in &adj {
            for _c in 0..2 {
                for &w in a {
                    row_idx.push(2 * w);
                    row_idx.push(2 * w + 1);
                }
                col_ptr.push(row_idx.len());
            }
        }
        let mut scatter = Vec::with_capacity(mesh.num_triangles());
        for t in mesh.triangles() {
            let mut s = [0u32; 36];
            for (i, &vi) in t.iter().enumerate() {
                for (j, &vj) in t.iter().enumerate() {
                    // Column dofs of vj, rows of vi: position of vertex vi in adj[vj].
                    let pos = adj[vj]
                        .binary_search(&vi)
                        .expect("adjacency contains every triangle pair");
                    for cj in 0..2 {
                        let col = 2 * vj + cj;
                        let base = col_ptr[col] + 2 * pos;
                        for ci in 0..2 {
                            s[(2 * i + ci) * 6 + 2 * j + cj] = (base + ci) as u32;
                        }
                    }
                }
            }
            scatter.push(s);
        }
        let symbolic = SymbolicSparseColMat::new_checked(2 * n, 2 * n, col_ptr, None, row_idx);
        Ok(Self { symbolic, scatter })
    }

    /// Number of DOFs (2n).
    pub fn num_dofs(&self) -> usize {
        self.symbolic.nrows()
    }

    /// Number of stored entries of K (both triangles).
    pub fn nnz(&self) -> usize {
        self.symbolic.row_idx().len()
    }

    /// Writes the values of K for `material` into `values` (length [`Self::nnz`]).
    pub fn assemble_values(
        &self,
        mesh: &TriMesh2d,
        material: &Material,
        values: &mut [f64],
    ) -> Result<(), FemError> {
        material.validate()?;
        assert_eq!(
            values.len(),
            self.nnz(),
            "value buffer does not match the pattern"
        );
        assert_eq!(
            mesh.num_triangles(),
            self.scatter.len(),
            "assembler built for another mesh"
        );
        values.fill(0.0);
        let v = mesh.vertices();
        for (t, s) in mesh.triangles().iter().zip(&self.scatter) {
            let ke = tri3_stiffness([v[t[0]], v[t[1]], v[t[2]]], material);
            for i in 0..6 {
                for j in 0..6 {
                    values[s[i * 6 + j] as usize] += ke[(i, j)];
                }
            }
        }
        Ok(())
    }

    /// Assembles K for `material`.
    pub fn assemble(
        &self,
        mesh: &TriMesh2d,
        material: &Material,
    ) -> Result<SparseColMat<usize, f64>, FemError> {
        let mut values = vec![0.0; self.nnz()];
        self.assemble_values(mesh, material, &mut values)?;
        Ok(SparseColMat::new(self.symbolic.clone(), values))
    }
}

/// Assembles the 2n × 2n stiffness matrix K of `mesh` (3.3), both triangles stored.
pub fn assemble_stiffness(
    mesh: &TriMesh2d,
    material: &Material,
) -> Result<SparseColMat<usize, f64>, FemError> {
    StiffnessAssembler::new(mesh)?.assemble(mesh, material)
}

/// Lumped nodal gravity loads: each triangle's weight ρ h A g is shared equally by its three
/// vertices. `g` is the gravitational acceleration vector (m/s², e.g. (0, −9.81)).
pub fn gravity_loads(mesh: &TriMesh2d, material: &Material, g: Vector2<f64>) -> Result<Vec<f64>, FemError> {
    material.validate()?;
    if !(g.x.is_finite() && g.y.is_finite()) {
        return Err(FemError::NonFinite {
            what: "gravity vector",
        });
    }
    let mut f = vec![0.0; 2 * mesh.num_vertices()];
    for (t, tri) in mesh.triangles().iter().enumerate() {
        let w = material.density * material.thickness * mesh.triangle_area(t) / 3.0;
        for &v in tri {
            f[2 * v] += w * g.x;
            f[2 * v + 1] += w * g.y;
        }
    }
    Ok(f)
}

/// Strain energy density ½ εᵀ D ε (J/m³) of each triangle under displacement `u`.
pub fn strain_energy_density(mesh: &TriMesh2d, material: &Material, u: &[f64]) -> Vec<f64> {
    let d = material.plane_stress_matrix();
    let v = mesh.vertices();
    mesh.triangles()
        .iter()
        .map(|t| {
            let p: [Point2<f64>; 3] = [v[t[0]], v[t[1]], v[t[2]]];
            let (b, _) = super::tri3::tri3_strain_matrix(p);
            let ue = nalgebra::SVector::<f64, 6>::from_fn(|i, _| u[2 * t[i / 2] + i % 2]);
            let eps = b * ue;
            0.5 * eps.dot(&(d * eps))
        })
        .collect()
}
