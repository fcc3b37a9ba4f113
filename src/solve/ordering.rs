//! Fill-reducing orderings from the geometry: nested dissection by recursive coordinate
//! bisection.
//!
//! faer's sparse Cholesky orders by approximate minimum degree, which on 3D meshes leaves
//! several times the fill of nested dissection (on a 28³-node Kuhn cube: 83 M factor entries
//! against about 25 M). The mesh's coordinates give good separators directly: cut the nodes at
//! the median of their longest axis, take the nodes on one side that touch the other side as
//! the separator, order both halves recursively and the separator last (George 1973; the
//! geometric variant of Miller, Teng, Thurston and Vavasis). The ordering is handed to faer as
//! a custom permutation; faer still does the symbolic analysis and the factorization.

use nalgebra::Point;

/// Node sets at most this large are ordered as they come (their fill is small): 64 nodes in
/// 3D; 8 in 2D, where the leaves' dense blocks would otherwise dominate the fill (on the
/// 98k-vertex lobed solid with its boundary last: 27 M factor entries with 8, 28 M with 64,
/// against 21 M by METIS, for the same numeric factorization time).
const fn leaf_size(dim: usize) -> usize {
    if dim < 3 { 8 } else { 64 }
}

/// The nodes 0..n not in `last`, in order (entries of `last` out of range are ignored).
fn all_but(n: usize, last: &[usize]) -> Vec<usize> {
    let mut is_last = vec![false; n];
    for &v in last.iter().filter(|&&v| v < n) {
        is_last[v] = true;
    }
    (0..n).filter(|&v| !is_last[v]).collect()
}

/// A nested-dissection elimination order of the nodes of a mesh with `vertices` and the node
/// adjacency `neighbours` (symmetric; self-loops ignored), with the `last` nodes (if any)
/// eliminated after all others, in the given order. Every node appears exactly once.
pub fn nested_dissection<const D: usize>(
    vertices: &[Point<f64, D>],
    neighbours: &[Vec<usize>],
    last: &[usize],
) -> Vec<usize> {
    let n = vertices.len();
    let nodes = all_but(n, last);
    // side[v]: scratch marks, 0 = not in the current set.
    let mut mark = vec![0u8; n];
    let mut order = Vec::with_capacity(n);
    dissect(vertices, neighbours, nodes, &mut mark, &mut order);
    let mut seen = vec![false; n];
    for &v in &order {
        seen[v] = true;
    }
    for &v in last {
        if v < n && !seen[v] {
            seen[v] = true;
            order.push(v);
        }
    }
    order
}

/// One geometric bisection of `set`: the nodes cut at the median of the set's longest axis, the
/// nodes of one side that touch the other (the smaller such set) as the separator.
enum Cut {
    /// The two parts and the separator between them (both parts non-empty).
    Halves(Vec<usize>, Vec<usize>, Vec<usize>),
    /// No useful cut (e.g. all nodes on one plane of a thin set): the set, in a valid order.
    None(Vec<usize>),
}

fn cut<const D: usize>(
    vertices: &[Point<f64, D>],
    neighbours: &[Vec<usize>],
    set: Vec<usize>,
    mark: &mut [u8],
) -> Cut {
    // Longest axis of the set's bounding box, and the median along it.
    let mut lo = [f64::INFINITY; D];
    let mut hi = [f64::NEG_INFINITY; D];
    for &v in &set {
        for c in 0..D {
            lo[c] = lo[c].min(vertices[v][c]);
            hi[c] = hi[c].max(vertices[v][c]);
        }
    }
    let axis = (0..D)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap_or(0);
    let mut sorted = set;
    let mid = sorted.len() / 2;
    sorted.select_nth_unstable_by(mid, |&a, &b| {
        vertices[a][axis].total_cmp(&vertices[b][axis]).then(a.cmp(&b))
    });
    let (left, right) = sorted.split_at(mid);
    // Marks: 1 = left, 2 = right.
    for &v in left {
        mark[v] = 1;
    }
    for &v in right {
        mark[v] = 2;
    }
    let touching = |side: &[usize], other: u8, mark: &[u8]| -> Vec<bool> {
        side.iter()
            .map(|&v| neighbours[v].iter().any(|&w| w != v && mark[w] == other))
            .collect()
    };
    let left_touch = touching(left, 2, mark);
    let right_touch = touching(right, 1, mark);
    // The smaller one-sided separator.
    let (sep_side, sep_flags, other) =
        if left_touch.iter().filter(|&&t| t).count() <= right_touch.iter().filter(|&&t| t).count() {
            (left, &left_touch, right)
        } else {
            (right, &right_touch, left)
        };
    let mut sep = Vec::new();
    let mut rest = Vec::new();
    for (&v, &t) in sep_side.iter().zip(sep_flags) {
        if t { sep.push(v) } else { rest.push(v) }
    }
    let other = other.to_vec();
    for &v in rest.iter().chain(&other).chain(&sep) {
        mark[v] = 0;
    }
    if rest.is_empty() || other.is_empty() {
        rest.extend(other);
        rest.extend(sep);
        return Cut::None(rest);
    }
    Cut::Halves(rest, other, sep)
}

fn dissect<const D: usize>(
    vertices: &[Point<f64, D>],
    neighbours: &[Vec<usize>],
    nodes: Vec<usize>,
    mark: &mut [u8],
    order: &mut Vec<usize>,
) {
    // An explicit stack of (set, separator to emit after it) keeps deep recursions off the
    // call stack: entries are either a set to split or a finished separator.
    enum Task {
        Split(Vec<usize>),
        Emit(Vec<usize>),
    }
    let mut stack = vec![Task::Split(nodes)];
    while let Some(task) = stack.pop() {
        let set = match task {
            Task::Emit(sep) => {
                order.extend(sep);
                continue;
            }
            Task::Split(set) => set,
        };
        if set.len() <= leaf_size(D) {
            order.extend(set);
            continue;
        }
        match cut(vertices, neighbours, set, mark) {
            Cut::None(set) => order.extend(set),
            Cut::Halves(rest, other, sep) => {
                stack.push(Task::Emit(sep));
                stack.push(Task::Split(other));
                stack.push(Task::Split(rest));
            }
        }
    }
}

/// The top level of [`nested_dissection`]: the nodes other than `last` split by one separator
/// into two parts with no edge between them, each part in its own nested-dissection order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Bisection {
    /// The two parts, each in elimination order.
    pub parts: [Vec<usize>; 2],
    /// The separator: every path between the parts passes through it or through `last`.
    pub separator: Vec<usize>,
}

/// The first cut of [`nested_dissection`] of the nodes other than `last`, with both parts
/// ordered (on two threads); `None` when the nodes give no useful cut (too few of them, or
/// one part would be empty). The same order as [`nested_dissection`] is the parts, the
/// separator and then `last`.
pub fn bisection<const D: usize>(
    vertices: &[Point<f64, D>],
    neighbours: &[Vec<usize>],
    last: &[usize],
) -> Option<Bisection> {
    let n = vertices.len();
    let nodes = all_but(n, last);
    if nodes.len() <= leaf_size(D) {
        return None;
    }
    let mut mark = vec![0u8; n];
    let Cut::Halves(a, b, separator) = cut(vertices, neighbours, nodes, &mut mark) else {
        return None;
    };
    let order = |part: Vec<usize>, mut mark: Vec<u8>| {
        let mut order = Vec::with_capacity(part.len());
        dissect(vertices, neighbours, part, &mut mark, &mut order);
        order
    };
    let other_mark = mark.clone();
    let (a, b) = rayon::join(|| order(a, mark), || order(b, other_mark));
    Some(Bisection {
        parts: [a, b],
        separator,
    })
}

/// METIS's nested dissection (`METIS_NodeND`, multilevel bisection with vertex separators) of
/// the graph `neighbours` (symmetric, self-loops ignored), with the `last` nodes eliminated
/// after all others. `None` when the graph is too large for METIS's 32-bit indices or METIS
/// reports an error (the caller falls back to [`nested_dissection`]).
///
/// Calls are serialised: METIS keeps its random-number state in a process-wide variable
/// (GKlib's `random.c`), so concurrent calls would race on it and give orderings that depend
/// on the timing of other threads. One at a time, each call reseeds and the order is
/// reproducible.
pub fn metis_nested_dissection(neighbours: &[Vec<usize>], last: &[usize]) -> Option<Vec<usize>> {
    use metis_sys::idx_t;
    let n = neighbours.len();
    let mut is_last = vec![false; n];
    for &v in last {
        if v < n {
            is_last[v] = true;
        }
    }
    // The graph without the `last` nodes, renumbered.
    let head: Vec<usize> = (0..n).filter(|&v| !is_last[v]).collect();
    let mut local = vec![usize::MAX; n];
    for (i, &v) in head.iter().enumerate() {
        local[v] = i;
    }
    let mut xadj: Vec<idx_t> = Vec::with_capacity(head.len() + 1);
    let mut adjncy: Vec<idx_t> = Vec::new();
    xadj.push(0);
    for &v in &head {
        for &w in &neighbours[v] {
            if w != v && w < n && local[w] != usize::MAX {
                adjncy.push(idx_t::try_from(local[w]).ok()?);
            }
        }
        xadj.push(idx_t::try_from(adjncy.len()).ok()?);
    }
    let mut order = Vec::with_capacity(n);
    if !head.is_empty() {
        let mut nvtxs = idx_t::try_from(head.len()).ok()?;
        let mut perm: Vec<idx_t> = vec![0; head.len()];
        let mut iperm: Vec<idx_t> = vec![0; head.len()];
        let mut options = [0 as idx_t; metis_sys::METIS_NOPTIONS as usize];
        static METIS: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let _one_at_a_time = METIS.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        // SAFETY: `options` has METIS_NOPTIONS entries; xadj (nvtxs + 1 entries, non-decreasing
        // from 0 to adjncy.len()), adjncy (every entry in 0..nvtxs, no self-loops) and
        // perm/iperm (nvtxs entries each) are valid for the duration of the calls, which keep
        // no pointer to them; vwgt may be null.
        let status = unsafe {
            metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr());
            metis_sys::METIS_NodeND(
                &mut nvtxs,
                xadj.as_mut_ptr(),
                adjncy.as_mut_ptr(),
                std::ptr::null_mut(),
                options.as_mut_ptr(),
                perm.as_mut_ptr(),
                iperm.as_mut_ptr(),
            )
        };
        if status != metis_sys::rstatus_et_METIS_OK as std::os::raw::c_int {
            return None;
        }
        // Row i of the permuted matrix is row perm[i] of the original: perm is the order.
        let mut seen = vec![false; head.len()];
        for &p in &perm {
            let p = usize::try_from(p).ok().filter(|&p| p < head.len() && !seen[p])?;
            seen[p] = true;
            order.push(head[p]);
        }
    }
    let mut seen = vec![false; n];
    for &v in last {
        if v < n && !seen[v] {
            seen[v] = true;
            order.push(v);
        }
    }
    Some(order)
}

/// The node adjacency of a sparse pattern with `dim` DOFs per node (both triangles stored):
/// nodes are adjacent when any of their DOFs couple.
pub fn node_adjacency(
    pattern: faer::sparse::SymbolicSparseColMatRef<'_, usize>,
    dim: usize,
) -> Vec<Vec<usize>> {
    let nodes = pattern.ncols() / dim;
    let (cp, ri) = (pattern.col_ptr(), pattern.row_idx());
    // mark[w] == v: w already listed for v (each row index visited once, no sort of repeats).
    let mut mark = vec![usize::MAX; nodes];
    (0..nodes)
        .map(|v| {
            let mut adj = Vec::new();
            for c in 0..dim {
                for &r in &ri[cp[dim * v + c]..cp[dim * v + c + 1]] {
                    let w = r / dim;
                    if w != v && w < nodes && mark[w] != v {
                        mark[w] = v;
                        adj.push(w);
                    }
                }
            }
            adj.sort_unstable();
            adj
        })
        .collect()
}

/// The node adjacency of a mesh of `nodes` vertices whose elements list the given nodes: two
/// nodes are adjacent when an element holds both (the graph of the stiffness pattern, built
/// without it). Each list sorted, without the node itself or repeats; element nodes out of
/// range are ignored.
pub fn element_adjacency<'a>(nodes: usize, elements: impl Iterator<Item = &'a [usize]>) -> Vec<Vec<usize>> {
    let elements: Vec<&[usize]> = elements.collect();
    // The node → element incidence (compressed), then each node's neighbours marked once into
    // a reused buffer and copied out at their exact size.
    let mut first = vec![0usize; nodes + 1];
    for element in &elements {
        for &a in element.iter().filter(|&&a| a < nodes) {
            first[a + 1] += 1;
        }
    }
    for v in 0..nodes {
        first[v + 1] += first[v];
    }
    let mut incident = vec![0usize; first[nodes]];
    let mut fill = first.clone();
    for (e, element) in elements.iter().enumerate() {
        for &a in element.iter().filter(|&&a| a < nodes) {
            incident[fill[a]] = e;
            fill[a] += 1;
        }
    }
    let mut mark = vec![usize::MAX; nodes];
    let mut scratch = Vec::new();
    (0..nodes)
        .map(|v| {
            scratch.clear();
            mark[v] = v;
            for &e in &incident[first[v]..first[v + 1]] {
                for &w in elements[e] {
                    if w < nodes && mark[w] != v {
                        mark[w] = v;
                        scratch.push(w);
                    }
                }
            }
            scratch.sort_unstable();
            scratch.to_vec()
        })
        .collect()
}

/// Expands a node order to a DOF order with `dim` consecutive DOFs per node.
pub fn node_order_to_dofs(order: &[usize], dim: usize) -> Vec<usize> {
    order
        .iter()
        .flat_map(|&v| (0..dim).map(move |c| dim * v + c))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;

    #[test]
    fn every_node_once_with_the_last_ones_last() {
        // A 20 × 20 grid graph.
        let side = 20;
        let vertices: Vec<Point2<f64>> = (0..side * side)
            .map(|k| Point2::new((k % side) as f64, (k / side) as f64))
            .collect();
        let neighbours: Vec<Vec<usize>> = (0..side * side)
            .map(|k| {
                let (i, j) = (k % side, k / side);
                let mut a = Vec::new();
                if i > 0 {
                    a.push(k - 1);
                }
                if i + 1 < side {
                    a.push(k + 1);
                }
                if j > 0 {
                    a.push(k - side);
                }
                if j + 1 < side {
                    a.push(k + side);
                }
                a
            })
            .collect();
        let last = [5, 17, 399];
        let order = nested_dissection(&vertices, &neighbours, &last);
        assert_eq!(order.len(), side * side);
        let mut seen = order.clone();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), side * side);
        assert_eq!(&order[order.len() - 3..], &last);
        // The first separator (eliminated just before the last nodes) cuts the grid in two:
        // removing it disconnects its two halves, and it is one grid line long.
        let sep_start = order.len() - 3 - side;
        let sep: Vec<usize> = order[sep_start..order.len() - 3].to_vec();
        assert!(
            sep.iter().all(|&v| v % side == sep[0] % side) || sep.iter().all(|&v| v / side == sep[0] / side)
        );
    }

    #[test]
    fn the_bisection_is_the_first_cut_of_the_nested_dissection() {
        let side = 30;
        let vertices: Vec<Point2<f64>> = (0..side * side)
            .map(|k| Point2::new((k % side) as f64, (k / side) as f64 * 0.9))
            .collect();
        let at = |i: usize, j: usize| j * side + i;
        let neighbours: Vec<Vec<usize>> = (0..side * side)
            .map(|k| {
                let (i, j) = (k % side, k / side);
                let mut a = Vec::new();
                for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1), (1, 1), (-1, -1)] {
                    let (x, y) = (i as i64 + di, j as i64 + dj);
                    if (0..side as i64).contains(&x) && (0..side as i64).contains(&y) {
                        a.push(at(x as usize, y as usize));
                    }
                }
                a
            })
            .collect();
        // The outer ring last, as the compliance orders its boundary set.
        let last: Vec<usize> = (0..side * side)
            .filter(|&k| k % side == 0 || k % side == side - 1 || k / side == 0 || k / side == side - 1)
            .collect();
        let b = bisection(&vertices, &neighbours, &last).expect("a grid interior has a cut");
        let order = nested_dissection(&vertices, &neighbours, &last);
        let joined: Vec<usize> = b.parts[0]
            .iter()
            .chain(&b.parts[1])
            .chain(&b.separator)
            .chain(&last)
            .copied()
            .collect();
        assert_eq!(joined, order);
        assert!(
            b.parts.iter().all(|p| p.len() > 300),
            "{} {}",
            b.parts[0].len(),
            b.parts[1].len()
        );
        // No edge joins the two parts.
        let mut part = vec![0u8; side * side];
        for (h, p) in b.parts.iter().enumerate() {
            for &v in p {
                part[v] = h as u8 + 1;
            }
        }
        for v in 0..side * side {
            for &w in &neighbours[v] {
                assert!(part[v] * part[w] != 2, "{v} – {w} joins the parts");
            }
        }
        // Too few nodes: no cut.
        assert_eq!(bisection(&vertices[..4], &neighbours[..4], &[]), None);
    }
}
