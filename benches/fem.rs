//! Criterion benchmarks of the FEM core on a ~10k-vertex unit square: pattern set-up,
//! assembly of K for a material, and the numeric Cholesky refactorization that reuses the
//! symbolic analysis. The size sweep with fitted exponents is `softgrasp bench fem`.

use criterion::{Criterion, criterion_group, criterion_main};
use softgrasp::bench::square_with_vertices;
use softgrasp::fem::{Material, StiffnessAssembler};
use softgrasp::solve::SparsePseudoInverse;

fn fem(c: &mut Criterion) {
    let mesh = square_with_vertices(10_000).expect("mesh");
    let material = Material::foam();
    c.bench_function("pattern_10k", |b| {
        b.iter(|| StiffnessAssembler::new(&mesh).unwrap())
    });
    let asm = StiffnessAssembler::new(&mesh).unwrap();
    c.bench_function("assemble_10k", |b| {
        b.iter(|| asm.assemble(&mesh, &material).unwrap())
    });
    let k = asm.assemble(&mesh, &material).unwrap();
    let mut pinv = SparsePseudoInverse::new(k.clone(), mesh.vertices()).unwrap();
    c.bench_function("refactor_10k", |b| b.iter(|| pinv.refactor(k.clone()).unwrap()));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = fem
}
criterion_main!(benches);
