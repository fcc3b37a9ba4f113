//! Force closure of frictional point contacts on a rigid body (Algorithm 2, step 1), decided
//! by a second-order-cone program solved with clarabel.
//!
//! Contacts i at points r_i with inward unit normals n_i and friction μ_i can resist every
//! external wrench exactly when the grasp map G (6 × 3k: forces and their moments about a
//! reference point) has full rank and some internal force (G f = 0) lies strictly inside every
//! friction cone (Murray, Li & Sastry 1994, Prop. 5.2). The program maximises the margin t with
//! G f = 0, ‖f_{i,T}‖ ≤ μ_i f_{i,N} − t and f_{i,N} ≤ 1; force closure iff rank G = 6 and
//! t* > 0.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};
use nalgebra::{DMatrix, Point3, Vector3};

/// One frictional point contact on the rigid shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointContact {
    /// Where the contact touches (m).
    pub point: Point3<f64>,
    /// Unit normal pointing into the object (the direction a pushing force acts).
    pub normal: Vector3<f64>,
    /// Friction coefficient μ ≥ 0.
    pub mu: f64,
}

/// The verdict of the force-closure test.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ForceClosure {
    /// Whether the contacts are in force closure.
    pub closure: bool,
    /// Rank of the grasp map (6 needed).
    pub rank: usize,
    /// The optimal margin t* (N for unit-bounded normal forces): how far inside its cone the
    /// best internal force stays; ≤ 0 without force closure.
    pub margin: f64,
    /// Why not, in words (empty with force closure).
    pub reason: String,
}

/// Why the test could not be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClosureError {
    /// A contact has a non-finite point or normal, a zero normal, or μ < 0.
    #[error("contact {index} is invalid: {why}")]
    BadContact { index: usize, why: &'static str },
    /// The cone program failed numerically.
    #[error("the force-closure cone program did not solve: {0}")]
    Solver(String),
}

/// Tests whether `contacts` are in force closure; moments are taken about `reference` and
/// scaled by `length` (the object's size) so that forces and moments weigh alike.
pub fn force_closure(
    contacts: &[PointContact],
    reference: Point3<f64>,
    length: f64,
) -> Result<ForceClosure, ClosureError> {
    for (index, c) in contacts.iter().enumerate() {
        if !(c.point.iter().all(|x| x.is_finite()) && c.normal.iter().all(|x| x.is_finite())) {
            return Err(ClosureError::BadContact {
                index,
                why: "non-finite point or normal",
            });
        }
        if c.normal.norm() < 1e-12 {
            return Err(ClosureError::BadContact {
                index,
                why: "zero normal",
            });
        }
        if !(c.mu.is_finite() && c.mu >= 0.0) {
            return Err(ClosureError::BadContact {
                index,
                why: "friction coefficient must be finite and non-negative",
            });
        }
    }
    let k = contacts.len();
    let scale = if length.is_finite() && length > 0.0 {
        length
    } else {
        1.0
    };
    // Grasp map: rows 0–2 the force sum, 3–5 the moment sum / length.
    let mut g = DMatrix::<f64>::zeros(6, 3 * k);
    for (i, c) in contacts.iter().enumerate() {
        let r = (c.point - reference) / scale;
        for a in 0..3 {
            g[(a, 3 * i + a)] = 1.0;
        }
        // r × f as a matrix acting on f.
        let cross = [[0.0, -r.z, r.y], [r.z, 0.0, -r.x], [-r.y, r.x, 0.0]];
        for a in 0..3 {
            for b in 0..3 {
                g[(3 + a, 3 * i + b)] = cross[a][b];
            }
        }
    }
    let svd = g.clone().svd(false, false);
    let smax = svd.singular_values.max();
    let rank = svd
        .singular_values
        .iter()
        .filter(|&&s| s > 1e-9 * smax.max(1e-300))
        .count();
    if rank < 6 {
        return Ok(ForceClosure {
            closure: false,
            rank,
            margin: 0.0,
            reason: format!("the contacts cannot balance every wrench: the grasp map has rank {rank} < 6"),
        });
    }
    // Variables x = (f_1, …, f_k, t); minimise −t.
    let nx = 3 * k + 1;
    let mut trip: Vec<(usize, usize, f64)> = Vec::new();
    let mut b = Vec::new();
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    // G f = 0 (zero cone).
    for a in 0..6 {
        for j in 0..3 * k {
            if g[(a, j)] != 0.0 {
                trip.push((a, j, g[(a, j)]));
            }
        }
        b.push(0.0);
    }
    cones.push(ZeroConeT(6));
    let mut row = 6;
    for (i, c) in contacts.iter().enumerate() {
        let n = c.normal.normalize();
        let t1 = if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let t1 = (t1 - n * n.dot(&t1)).normalize();
        let t2 = n.cross(&t1);
        // s = b − A x ∈ SOC: s0 = μ n·f − t, s1 = t1·f, s2 = t2·f.
        for a in 0..3 {
            trip.push((row, 3 * i + a, -c.mu * n[a]));
            trip.push((row + 1, 3 * i + a, -t1[a]));
            trip.push((row + 2, 3 * i + a, -t2[a]));
        }
        trip.push((row, nx - 1, 1.0));
        b.extend([0.0, 0.0, 0.0]);
        cones.push(SecondOrderConeT(3));
        row += 3;
    }
    // Normal forces at most 1 (non-negative cone: 1 − n·f ≥ 0).
    for (i, c) in contacts.iter().enumerate() {
        let n = c.normal.normalize();
        for a in 0..3 {
            trip.push((row, 3 * i + a, n[a]));
        }
        b.push(1.0);
        row += 1;
    }
    cones.push(NonnegativeConeT(k));
    let (ri, ci, vi): (Vec<usize>, Vec<usize>, Vec<f64>) = trip.into_iter().fold(
        (Vec::new(), Vec::new(), Vec::new()),
        |(mut r, mut c, mut v), (a, bb, x)| {
            r.push(a);
            c.push(bb);
            v.push(x);
            (r, c, v)
        },
    );
    let a = CscMatrix::new_from_triplets(row, nx, ri, ci, vi);
    let p = CscMatrix::<f64>::zeros((nx, nx));
    let mut q = vec![0.0; nx];
    q[nx - 1] = -1.0;
    let settings = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
        .map_err(|e| ClosureError::Solver(format!("{e:?}")))?;
    solver.solve();
    let status = solver.solution.status;
    match status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        other => return Err(ClosureError::Solver(format!("{other:?}"))),
    }
    let margin = solver.solution.x[nx - 1];
    let closure = margin > 1e-7;
    Ok(ForceClosure {
        closure,
        rank,
        margin,
        reason: if closure {
            String::new()
        } else {
            "no internal force lies strictly inside every friction cone (the contacts cannot squeeze the object against each other and the table)".into()
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(p: [f64; 3], n: [f64; 3], mu: f64) -> PointContact {
        PointContact {
            point: Point3::from(p),
            normal: Vector3::from(n),
            mu,
        }
    }

    #[test]
    fn antipodal_fingers_with_the_table_close_and_one_sided_ones_do_not() {
        // A unit-size object: fingers at mid-height on opposite sides, the table below.
        let table = c([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.5);
        let fc = force_closure(
            &[
                c([-0.5, 0.0, 0.5], [1.0, 0.0, 0.0], 0.5),
                c([0.5, 0.0, 0.5], [-1.0, 0.0, 0.0], 0.5),
                table,
            ],
            Point3::new(0.0, 0.0, 0.5),
            1.0,
        )
        .unwrap();
        assert!(fc.closure && fc.rank == 6 && fc.margin > 0.01, "{fc:?}");
        // Both fingers on the same side push the same way: nothing balances them.
        let fc = force_closure(
            &[
                c([-0.5, -0.2, 0.5], [1.0, 0.0, 0.0], 0.5),
                c([-0.5, 0.2, 0.6], [1.0, 0.0, 0.0], 0.5),
                table,
            ],
            Point3::new(0.0, 0.0, 0.5),
            1.0,
        )
        .unwrap();
        assert!(!fc.closure, "{fc:?}");
        assert!(!fc.reason.is_empty());
        // Without friction three point contacts cannot hold a body.
        let fc = force_closure(
            &[
                c([-0.5, 0.0, 0.5], [1.0, 0.0, 0.0], 0.0),
                c([0.5, 0.0, 0.5], [-1.0, 0.0, 0.0], 0.0),
                c([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.0),
            ],
            Point3::new(0.0, 0.0, 0.5),
            1.0,
        )
        .unwrap();
        assert!(!fc.closure);
        assert!(force_closure(&[c([0.0; 3], [0.0; 3], 0.5)], Point3::origin(), 1.0).is_err());
        assert!(force_closure(&[c([0.0; 3], [0.0, 0.0, 1.0], -0.1)], Point3::origin(), 1.0).is_err());
    }
}
