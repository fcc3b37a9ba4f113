//! Shared helpers of the integration tests.
#![allow(dead_code)]

use nalgebra::Point2;
use softgrasp::mesh::{MeshOptions, Shape, TriMesh2d};

/// y = K x.
pub fn matvec(k: &faer::sparse::SparseColMat<usize, f64>, x: &[f64]) -> Vec<f64> {
    let (cp, ri, v) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val());
    let mut y = vec![0.0; k.nrows()];
    for j in 0..k.ncols() {
        for p in cp[j]..cp[j + 1] {
            y[ri[p]] += v[p] * x[j];
        }
    }
    y
}

pub fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

pub fn diff_norm(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt()
}

/// A few small meshes of different topology for property checks.
pub fn small_meshes() -> Vec<(&'static str, TriMesh2d)> {
    vec![
        (
            "square",
            Shape::Rectangle {
                width: 0.1,
                height: 0.1,
            }
            .mesh(&MeshOptions::with_size(0.025))
            .unwrap(),
        ),
        (
            "ring",
            Shape::Ring {
                a: 0.05,
                b: 0.035,
                wall: 0.008,
            }
            .mesh(&MeshOptions::with_size(0.006))
            .unwrap(),
        ),
        (
            "lobed",
            Shape::Lobed {
                radius: 0.05,
                amplitude: 0.18,
                lobes: 3,
            }
            .mesh(&MeshOptions::with_size(0.012))
            .unwrap(),
        ),
    ]
}

/// A deterministic pseudo-random sequence in [-1, 1) (xorshift), for seeded tests.
pub fn pseudo_random(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed.wrapping_mul(0x9E3779B97F4A7C15) | 1;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        })
        .collect()
}

pub fn p(x: f64, y: f64) -> Point2<f64> {
    Point2::new(x, y)
}

/// Every `.rs` file below `dir` (for the tests that read the sources).
pub fn rust_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}
