//! The memory budget (issue 17): dense matrices and generated meshes beyond it are refused
//! with a typed error naming the memory, instead of aborting in the allocator. One test, so
//! that the process-wide budget it lowers is not seen by other tests running in parallel.

use std::sync::Arc;

use nalgebra::Point2;
use softgrasp::budget::{BudgetError, set_memory_budget};
use softgrasp::fem::Material;
use softgrasp::grasp::{EngineKind, GraspError, SqueezeSolver};
use softgrasp::mesh::{MeshError, MeshOptions, Outline, mesh_outline};

#[test]
fn oversized_dense_matrices_and_meshes_are_refused_under_the_budget() {
    let o = Outline::new(vec![vec![
        Point2::new(0.0, 0.0),
        Point2::new(0.1, 0.0),
        Point2::new(0.1, 0.1),
        Point2::new(0.0, 0.1),
    ]])
    .unwrap();
    let mesh = Arc::new(mesh_outline(&o, &MeshOptions::with_size(0.004)).unwrap());
    set_memory_budget(Some(1 << 20));
    let spectral = SqueezeSolver::new(mesh.clone(), &Material::foam(), EngineKind::Spectral);
    let bem = SqueezeSolver::new(mesh.clone(), &Material::foam(), EngineKind::Bem);
    let bem_model = softgrasp::bem::BemModel::new(&mesh, &Material::foam());
    let fine = mesh_outline(&o, &MeshOptions::with_size(1e-4));
    set_memory_budget(None);
    match spectral {
        Err(GraspError::Budget(BudgetError { bytes, budget, .. })) => {
            assert!(bytes > budget);
            assert_eq!(budget, 1 << 20);
        }
        other => panic!("spectral engine: {other:?}"),
    }
    assert!(bem.is_err(), "bem engine accepted");
    assert!(matches!(bem_model, Err(softgrasp::bem::BemError::Budget(_))));
    match fine {
        Err(MeshError::Budget(e)) => assert!(e.to_string().contains("SOFTGRASP_MEMORY_BUDGET"), "{e}"),
        other => panic!("mesh generation: {:?}", other.map(|m| m.num_triangles())),
    }
    // Under the default budget the same engines build.
    assert!(SqueezeSolver::new(mesh.clone(), &Material::foam(), EngineKind::Bem).is_ok());
}
