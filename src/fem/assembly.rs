//! Sparse global assembly of the stiffness matrix K ((3.3) in 2D, (6.23) in 3D), lumped
//! gravity loads and strain-energy densities, written once for every [`FeMesh`].
//!
//! The sparsity pattern and the element-to-value scatter map depend only on the mesh
//! connectivity, so [`StiffnessAssembler`] computes them once; re-assembling for another
//! material, or for moved vertices with the same connectivity (the restoration of Chapter 7),
//! only recomputes the values.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use nalgebra::SVector;

use super::FemError;
use super::element::{Element, FeMesh, MaterialOf, element_points};
use super::material::ElasticMaterial;

/// Global stiffness assembly for one mesh connectivity with a cached sparsity pattern.
///
/// DOF numbering: vertex k owns DOFs D k … D k + D − 1.
#[derive(Debug, Clone)]
pub struct StiffnessAssembler {
    symbolic: SymbolicSparseColMat<usize>,
    /// Dimension D (DOFs per vertex).
    dim: usize,
    /// Local matrix size (nodes per element × D).
    local: usize,
    /// For each element, the position in the value array of each of its local² entries
    /// (row-major over the local matrix), `local²` entries per element.
    scatter: Vec<u32>,
}

impl StiffnessAssembler {
    /// Builds the full (both triangles) sparsity pattern of K for `mesh`.
    pub fn new<const D: usize, M: FeMesh<D>>(mesh: &M) -> Result<Self, FemError> {
        let n = mesh.vertices().len();
        let ne = mesh.num_elements();
        let nodes = <M::Element as Element<D>>::NODES;
        let dofs = n.checked_mul(D).ok_or(FemError::TooLarge { dofs: usize::MAX })?;
        // The node → element incidence, with the local index of the node in each element.
        let mut first = vec![0usize; n + 1];
        for e in 0..ne {
            for &a in mesh.element(e) {
                first[a + 1] += 1;
            }
        }
        for v in 0..n {
            first[v + 1] += first[v];
        }
        let mut incident = vec![0usize; first[n]];
        let mut local_index = vec![0usize; first[n]];
        let mut fill = first.clone();
        for e in 0..ne {
            for (j, &a) in mesh.element(e).iter().enumerate() {
                incident[fill[a]] = e;
                local_index[fill[a]] = j;
                fill[a] += 1;
            }
        }
        // Per vertex v: its sorted neighbour list (itself included; a mark per neighbour
        // instead of sorting repeats away) gives the D columns of v, and for each element e
        // holding v as node j the place in that list of each node i of e, through `pos_of`
        // (no search), stored element by element: place[(e·nodes + j)·nodes + i].
        let mut mark = vec![usize::MAX; n];
        let mut pos_of = vec![0u32; n];
        let mut place = vec![0u32; ne * nodes * nodes];
        let mut list = Vec::new();
        let mut col_ptr = Vec::with_capacity(dofs + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0usize);
        for v in 0..n {
            let incident = &incident[first[v]..first[v + 1]];
            list.clear();
            list.push(v);
            mark[v] = v;
            for &e in incident {
                for &w in mesh.element(e) {
                    if mark[w] != v {
                        mark[w] = v;
                        list.push(w);
                    }
                }
            }
            list.sort_unstable();
            for (p, &w) in list.iter().enumerate() {
                pos_of[w] = p as u32;
            }
            for _c in 0..D {
                for &w in &list {
                    row_idx.extend((0..D).map(|r| D * w + r));
                }
                col_ptr.push(row_idx.len());
            }
            if row_idx.len() > u32::MAX as usize {
                return Err(FemError::TooLarge { dofs });
            }
            for (&e, &j) in incident.iter().zip(&local_index[first[v]..first[v + 1]]) {
                let at = (e * nodes + j) * nodes;
                for (p, &w) in place[at..at + nodes].iter_mut().zip(mesh.element(e)) {
                    *p = pos_of[w];
                }
            }
        }
        // Element by element: entry (D i + ci, D j + cj) is row D·el[i] + ci of column
        // D·el[j] + cj, at D·place + ci in that column (D·len entries each).
        let local = nodes * D;
        let mut scatter = vec![0u32; ne * local * local];
        for (e, s) in scatter.chunks_exact_mut(local * local).enumerate() {
            let el = mesh.element(e);
            for (j, &vj) in el.iter().enumerate() {
                let at = (e * nodes + j) * nodes;
                let stride = (col_ptr[D * vj + 1] - col_ptr[D * vj]) as u32;
                let col0 = col_ptr[D * vj] as u32;
                for (i, &p) in place[at..at + nodes].iter().enumerate() {
                    for cj in 0..D {
                        let base = col0 + cj as u32 * stride + D as u32 * p;
                        for ci in 0..D {
                            s[(D * i + ci) * local + D * j + cj] = base + ci as u32;
                        }
                    }
                }
            }
        }
        let symbolic = SymbolicSparseColMat::new_checked(dofs, dofs, col_ptr, None, row_idx);
        Ok(Self {
            symbolic,
            dim: D,
            local,
            scatter,
        })
    }

    /// Number of DOFs (D n).
    pub fn num_dofs(&self) -> usize {
        self.symbolic.nrows()
    }

    /// Number of stored entries of K (both triangles).
    pub fn nnz(&self) -> usize {
        self.symbolic.row_idx().len()
    }

    /// The sparsity pattern (both triangles, sorted row indices).
    pub fn pattern(&self) -> &SymbolicSparseColMat<usize> {
        &self.symbolic
    }

    /// Writes the values of K for `material` into `values` (length [`Self::nnz`]). The mesh
    /// must have the connectivity this assembler was built for; its vertices may have moved.
    pub fn assemble_values<const D: usize, M: FeMesh<D>>(
        &self,
        mesh: &M,
        material: &MaterialOf<D, M>,
        values: &mut [f64],
    ) -> Result<(), FemError> {
        material.validate()?;
        assert_eq!(
            values.len(),
            self.nnz(),
            "value buffer does not match the pattern"
        );
        let local = self.local;
        assert!(
            D == self.dim
                && <M::Element as Element<D>>::NODES * D == local
                && mesh.num_elements() * local * local == self.scatter.len(),
            "assembler built for another mesh"
        );
        if mesh.vertices().iter().any(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(FemError::NonFinite {
                what: "vertex coordinates",
            });
        }
        values.fill(0.0);
        let mut ke = [0.0; 144];
        let ke = &mut ke[..local * local];
        for (e, s) in self.scatter.chunks_exact(local * local).enumerate() {
            let (p, np) = element_points(mesh, e);
            <M::Element as Element<D>>::stiffness(&p[..np], material, ke);
            for (&slot, &k) in s.iter().zip(ke.iter()) {
                values[slot as usize] += k;
            }
        }
        Ok(())
    }

    /// Assembles K for `material`.
    pub fn assemble<const D: usize, M: FeMesh<D>>(
        &self,
        mesh: &M,
        material: &MaterialOf<D, M>,
    ) -> Result<SparseColMat<usize, f64>, FemError> {
        let mut values = vec![0.0; self.nnz()];
        self.assemble_values(mesh, material, &mut values)?;
        Ok(SparseColMat::new(self.symbolic.clone(), values))
    }
}

/// Assembles the D n × D n stiffness matrix K of `mesh` ((3.3), (6.23)), both triangles stored.
pub fn assemble_stiffness<const D: usize, M: FeMesh<D>>(
    mesh: &M,
    material: &MaterialOf<D, M>,
) -> Result<SparseColMat<usize, f64>, FemError> {
    StiffnessAssembler::new(mesh)?.assemble(mesh, material)
}

/// Lumped nodal gravity loads: each element's weight ρ V g is shared equally by its nodes.
/// `g` is the gravitational acceleration vector (m/s², e.g. (0, −9.81) in the plane or
/// (0, 0, −9.81) in space).
pub fn gravity_loads<const D: usize, M: FeMesh<D>>(
    mesh: &M,
    material: &MaterialOf<D, M>,
    g: SVector<f64, D>,
) -> Result<Vec<f64>, FemError> {
    material.validate()?;
    if g.iter().any(|c| !c.is_finite()) {
        return Err(FemError::NonFinite {
            what: "gravity vector",
        });
    }
    let nodes = <M::Element as Element<D>>::NODES;
    let mut f = vec![0.0; D * mesh.vertices().len()];
    for e in 0..mesh.num_elements() {
        let (p, np) = element_points(mesh, e);
        let w = material.density() * <M::Element as Element<D>>::volume(&p[..np], material) / nodes as f64;
        for &v in mesh.element(e) {
            for c in 0..D {
                f[D * v + c] += w * g[c];
            }
        }
    }
    Ok(f)
}

/// Strain energy density ½ εᵀ D ε (J/m³) of each element under displacement `u` (D n entries).
pub fn strain_energy_density<const D: usize, M: FeMesh<D>>(
    mesh: &M,
    material: &MaterialOf<D, M>,
    u: &[f64],
) -> Vec<f64> {
    let mut ue = [0.0; 12];
    (0..mesh.num_elements())
        .map(|e| {
            let (p, np) = element_points(mesh, e);
            for (a, &v) in mesh.element(e).iter().enumerate() {
                for c in 0..D {
                    ue[D * a + c] = u[D * v + c];
                }
            }
            <M::Element as Element<D>>::strain_energy_density(&p[..np], material, &ue[..np * D])
        })
        .collect()
}
