//! Maps of graspable placements over the arc length of one boundary loop (Figs. 4.8, 4.9),
//! the rigid-vs-deformable comparison (Fig. 4.6), and maximum independent graspable segments.

use std::sync::atomic::Ordering;

use rayon::prelude::*;

use super::{GraspError, SqueezeSolver, check_mu, check_rho};
use crate::task::Progress;

/// Cell flags of a [`GraspMap`].
const DEFORMABLE: u8 = 1;
const RIGID: u8 = 2;

/// The ρ-squeeze test over all pairs of nodes of one boundary loop.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspMap {
    /// The loop the fingers are on.
    pub loop_index: usize,
    /// Its nodes in loop order (row/column k of the map is node `nodes[k]`).
    pub nodes: Vec<usize>,
    /// Arc length of each node from the loop's first node (the map's axes).
    pub arc_length: Vec<f64>,
    /// Length of the loop.
    pub loop_length: f64,
    pub rho: f64,
    pub mu: f64,
    /// Row-major m × m cells: bit 0 = ρ-squeeze grasp, bit 1 = grasp if the object were rigid
    /// (cones before the squeeze only). The diagonal is 0.
    cells: Vec<u8>,
}

impl GraspMap {
    /// Number of loop nodes m.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the map is empty (never, for a valid loop).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Whether placing the fingers on loop positions i and j is a ρ-squeeze grasp.
    pub fn graspable(&self, i: usize, j: usize) -> bool {
        self.cells[i * self.len() + j] & DEFORMABLE != 0
    }

    /// Whether the placement would grasp the object if it were rigid.
    pub fn rigid_graspable(&self, i: usize, j: usize) -> bool {
        self.cells[i * self.len() + j] & RIGID != 0
    }

    /// The map as 0/1 rows (the JSON `matrix`).
    pub fn matrix(&self) -> Vec<Vec<u8>> {
        let m = self.len();
        (0..m)
            .map(|i| (0..m).map(|j| self.graspable(i, j) as u8).collect())
            .collect()
    }

    /// Placements where rigid and deformable verdicts differ (rigid grasps that the
    /// deformation breaks, Fig. 4.6), as 0/1 rows.
    pub fn disagreement(&self) -> Vec<Vec<u8>> {
        let m = self.len();
        (0..m)
            .map(|i| {
                (0..m)
                    .map(|j| (self.graspable(i, j) != self.rigid_graspable(i, j)) as u8)
                    .collect()
            })
            .collect()
    }

    /// Number of graspable ordered placements.
    pub fn count(&self) -> usize {
        self.cells.iter().filter(|&&c| c & DEFORMABLE != 0).count()
    }

    /// Number of ordered placements that grasp the object if rigid.
    pub fn rigid_count(&self) -> usize {
        self.cells.iter().filter(|&&c| c & RIGID != 0).count()
    }

    /// The maximum independent graspable segments of this map.
    pub fn independent_segments(&self) -> Option<IndependentSegments> {
        let m = self.len();
        max_independent_segments(m, |i, j| self.graspable(i, j)).map(|mut s| {
            s.a_arc = [self.arc_length[s.a.0], self.arc_length[s.a.1]];
            s.b_arc = [self.arc_length[s.b.0], self.arc_length[s.b.1]];
            s
        })
    }
}

/// Graspable at two depths ρ₁ < ρ₂ (Fig. 4.9): 0 neither, 1 only at ρ₁, 2 only at ρ₂, 3 both.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoLevelMap {
    pub first: GraspMap,
    pub second: GraspMap,
}

impl TwoLevelMap {
    /// The level of loop positions (i, j).
    pub fn level(&self, i: usize, j: usize) -> u8 {
        self.first.graspable(i, j) as u8 | ((self.second.graspable(i, j) as u8) << 1)
    }
}

/// Two segments of a loop on which the fingers can be placed anywhere independently and the
/// placement is a grasp: the largest all-graspable rectangle of the cyclic grasp matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndependentSegments {
    /// First segment as loop positions (first, last), inclusive, running forward along the
    /// loop (it wraps past position 0 when last < first).
    pub a: (usize, usize),
    /// Second segment, likewise.
    pub b: (usize, usize),
    /// Number of nodes in each segment.
    pub a_len: usize,
    pub b_len: usize,
    /// The segments in arc length [start, end] (end < start when a segment wraps).
    pub a_arc: [f64; 2],
    pub b_arc: [f64; 2],
}

/// The largest all-true rectangle of the cyclic m × m matrix `cell` (rows and columns wrap),
/// with at most m rows and m columns, in O(m²): largest rectangles under the column
/// histograms of the doubled matrix. Returns `None` when no cell is true.
pub fn max_independent_segments(
    m: usize,
    cell: impl Fn(usize, usize) -> bool,
) -> Option<IndependentSegments> {
    if m == 0 {
        return None;
    }
    let w = 2 * m;
    let mut heights = vec![0usize; w];
    let mut best: Option<(usize, usize, usize, usize, usize)> = None; // area, row_end, h, col_start, width
    let mut stack: Vec<usize> = Vec::with_capacity(w + 1);
    for r in 0..w {
        for (c, h) in heights.iter_mut().enumerate() {
            *h = if cell(r % m, c % m) { (*h + 1).min(m) } else { 0 };
        }
        stack.clear();
        for c in 0..=w {
            let cur = if c < w { heights[c] } else { 0 };
            while let Some(&top) = stack.last() {
                if heights[top] < cur {
                    break;
                }
                stack.pop();
                let h = heights[top];
                let left = stack.last().map_or(0, |&l| l + 1);
                let width = (c - left).min(m);
                let area = h * width;
                if h > 0 && best.is_none_or(|b| area > b.0) {
                    best = Some((area, r, h, left, width));
                }
            }
            stack.push(c);
        }
    }
    let (_, r_end, h, c0, width) = best?;
    let a0 = (r_end + 1 - h) % m;
    let b0 = c0 % m;
    Some(IndependentSegments {
        a: (a0, (a0 + h - 1) % m),
        b: (b0, (b0 + width - 1) % m),
        a_len: h,
        b_len: width,
        a_arc: [0.0; 2],
        b_arc: [0.0; 2],
    })
}

impl SqueezeSolver {
    /// The grasp map of loop `loop_index` at depth ρ and friction μ. Each unordered pair is
    /// tested once (still finger on the first node) and mirrored: swapping the fingers only
    /// translates the result (Cor. 2). Rows run in parallel; `progress` counts finished rows
    /// and can cancel.
    pub fn grasp_map(
        &self,
        loop_index: usize,
        rho: f64,
        mu: f64,
        progress: Option<&Progress>,
    ) -> Result<GraspMap, GraspError> {
        let rho = check_rho(rho)?;
        let mu = check_mu(mu)?;
        let mesh = self.mesh();
        let l = mesh.loops().get(loop_index).ok_or(GraspError::NoSuchLoop {
            index: loop_index,
            loops: mesh.loops().len(),
        })?;
        let m = l.len();
        if let Some(p) = progress {
            p.start(m);
        }
        let half = mu.atan();
        let rows: Vec<Result<Vec<u8>, GraspError>> = (0..m)
            .into_par_iter()
            .map(|i| {
                if progress.is_some_and(|p| p.is_cancelled()) {
                    return Err(GraspError::Cancelled);
                }
                let mut row = vec![0u8; m];
                for (j, cell) in row.iter_mut().enumerate().skip(i + 1) {
                    // The bits of test_squeeze(pure_squeeze(..)): grasp (1) and rigid grasp (2).
                    *cell = self.map_cell(l, (i, j), rho, half)?;
                }
                if let Some(p) = progress {
                    p.done.fetch_add(1, Ordering::Relaxed);
                }
                Ok(row)
            })
            .collect();
        let mut cells = vec![0u8; m * m];
        for (i, row) in rows.into_iter().enumerate() {
            let row = row?;
            for j in i + 1..m {
                cells[i * m + j] = row[j];
                cells[j * m + i] = row[j];
            }
        }
        Ok(GraspMap {
            loop_index,
            nodes: l.nodes.clone(),
            arc_length: l.arc_length.clone(),
            loop_length: l.length,
            rho,
            mu,
            cells,
        })
    }

    /// Maps at two depths (Fig. 4.9).
    pub fn two_level_map(
        &self,
        loop_index: usize,
        rho1: f64,
        rho2: f64,
        mu: f64,
    ) -> Result<TwoLevelMap, GraspError> {
        Ok(TwoLevelMap {
            first: self.grasp_map(loop_index, rho1, mu, None)?,
            second: self.grasp_map(loop_index, rho2, mu, None)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force over all cyclic rectangles with at most m rows and columns.
    fn brute(m: usize, cell: &dyn Fn(usize, usize) -> bool) -> usize {
        let mut best = 0;
        for r0 in 0..m {
            for h in 1..=m {
                for c0 in 0..m {
                    for w in 1..=m {
                        if h * w <= best {
                            continue;
                        }
                        let ok = (0..h).all(|a| (0..w).all(|b| cell((r0 + a) % m, (c0 + b) % m)));
                        if ok {
                            best = h * w;
                        }
                    }
                }
            }
        }
        best
    }

    #[test]
    fn matches_brute_force_on_random_cyclic_matrices() {
        let mut s: u64 = 0x1234_5678;
        for trial in 0..200 {
            let m = 3 + trial % 9;
            let mut bits = vec![false; m * m];
            for i in 0..m {
                for j in i + 1..m {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    let v = s % 100 < 65;
                    bits[i * m + j] = v;
                    bits[j * m + i] = v;
                }
            }
            let cell = |i: usize, j: usize| bits[i * m + j];
            let want = brute(m, &cell);
            let got = max_independent_segments(m, cell);
            match got {
                None => assert_eq!(want, 0),
                Some(g) => {
                    assert_eq!(g.a_len * g.b_len, want, "m = {m}, trial {trial}");
                    for a in 0..g.a_len {
                        for b in 0..g.b_len {
                            assert!(cell((g.a.0 + a) % m, (g.b.0 + b) % m));
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn wrapping_rectangle_is_found() {
        // Rows {m-1, 0} × columns {2, 3} graspable (and symmetric).
        let m = 6;
        let set = |i: usize, j: usize| {
            (i == 5 || i == 0) && (j == 2 || j == 3) || (j == 5 || j == 0) && (i == 2 || i == 3)
        };
        let s = max_independent_segments(m, set).unwrap();
        assert_eq!(s.a_len * s.b_len, 4);
    }
}
