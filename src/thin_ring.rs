//! Thin rings as curved beams (thesis §8.1): a closed centre curve with a rectangular cross
//! section (in-plane thickness h, out-of-plane width w), strain energy (8.1)
//!
//! U = ½ ∫ E w (h ε² + h³/12 ζ²) ds,  ε the elongation, ζ the change of curvature,
//!
//! discretised with two displacement DOFs per node. Each segment stores its elongation
//! Δl = t·(δ_j − δ_i) and rotation ω = n·(δ_j − δ_i)/l; the curvature at a node is the turning
//! angle θ between its two segments over the mean length l̄, so its linearised change is
//! Δκ = (ω_b − ω_a)/l̄ − θ Δl̄/l̄². Translations and the linearised rotation leave every Δl and
//! every ω_b − ω_a zero, so K keeps exactly the three rigid null vectors.

use faer::sparse::{SparseColMat, Triplet};
use nalgebra::{Point2, Vector2};

use crate::mesh::geometry::polygon_signed_area;

/// Why a ring could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RingError {
    #[error("a ring needs at least 4 nodes, got {0}")]
    TooFewNodes(usize),
    #[error("ring nodes {0} and {1} coincide")]
    Coincident(usize, usize),
    #[error("invalid {name} = {value}: must be positive and finite")]
    Invalid { name: &'static str, value: f64 },
    /// An elliptic ring needs at least 8 nodes to be a closed curve of its shape.
    #[error("an elliptic ring needs at least 8 nodes, got {0}")]
    TooFewEllipseNodes(usize),
    /// A node is not finite.
    #[error("ring node {index} = ({x}, {y}) is not finite")]
    NonFiniteNode { index: usize, x: f64, y: f64 },
    /// The nodes enclose no area (all on a line).
    #[error("the ring nodes enclose no area")]
    ZeroArea,
}

/// A thin ring: closed centre curve (counter-clockwise) and cross section. The fields are
/// private so that every ring went through [`Ring::new`]'s checks; read them with the
/// accessors.
#[derive(Debug, Clone, PartialEq)]
pub struct Ring {
    /// Nodes of the centre curve, counter-clockwise, not repeating the first.
    nodes: Vec<Point2<f64>>,
    /// In-plane thickness h (m).
    thickness: f64,
    /// Out-of-plane width w (m).
    width: f64,
    /// Young's modulus E (Pa).
    young: f64,
    /// Density (kg/m³).
    density: f64,
}

impl Ring {
    /// A ring on the closed polyline `nodes` (either orientation; stored counter-clockwise).
    pub fn new(
        mut nodes: Vec<Point2<f64>>,
        thickness: f64,
        width: f64,
        young: f64,
        density: f64,
    ) -> Result<Self, RingError> {
        for (name, value) in [("thickness", thickness), ("width", width), ("young", young)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(RingError::Invalid { name, value });
            }
        }
        if !(density.is_finite() && density >= 0.0) {
            return Err(RingError::Invalid {
                name: "density",
                value: density,
            });
        }
        if nodes.len() < 4 {
            return Err(RingError::TooFewNodes(nodes.len()));
        }
        if let Some((index, p)) = nodes
            .iter()
            .enumerate()
            .find(|(_, p)| !(p.x.is_finite() && p.y.is_finite()))
        {
            return Err(RingError::NonFiniteNode {
                index,
                x: p.x,
                y: p.y,
            });
        }
        let n = nodes.len();
        for i in 0..n {
            if (nodes[(i + 1) % n] - nodes[i]).norm() == 0.0 {
                return Err(RingError::Coincident(i, (i + 1) % n));
            }
        }
        let area = polygon_signed_area(&nodes);
        if !(area.is_finite() && area != 0.0) {
            return Err(RingError::ZeroArea);
        }
        if area < 0.0 {
            nodes.reverse();
        }
        Ok(Self {
            nodes,
            thickness,
            width,
            young,
            density,
        })
    }

    /// An elliptic ring with semi-axes a, b sampled at `n` ≥ 8 nodes equally spaced in arc
    /// length.
    pub fn ellipse(
        a: f64,
        b: f64,
        n: usize,
        thickness: f64,
        width: f64,
        young: f64,
        density: f64,
    ) -> Result<Self, RingError> {
        for (name, value) in [("semi-axis a", a), ("semi-axis b", b)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(RingError::Invalid { name, value });
            }
        }
        if n < 8 {
            return Err(RingError::TooFewEllipseNodes(n));
        }
        let pts = crate::mesh::sample_closed_curve_n(|t| Point2::new(a * t.cos(), b * t.sin()), n);
        Self::new(pts, thickness, width, young, density)
    }

    /// Nodes of the centre curve, counter-clockwise, not repeating the first.
    pub fn nodes(&self) -> &[Point2<f64>] {
        &self.nodes
    }

    /// In-plane thickness h (m).
    pub fn thickness(&self) -> f64 {
        self.thickness
    }

    /// Out-of-plane width w (m).
    pub fn width(&self) -> f64 {
        self.width
    }

    /// Young's modulus E (Pa).
    pub fn young(&self) -> f64 {
        self.young
    }

    /// Density (kg/m³).
    pub fn density(&self) -> f64 {
        self.density
    }

    /// Number of nodes n (K is 2n × 2n).
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Never empty once built.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The stiffness matrix K of the discretised (8.1) (both triangles stored).
    pub fn stiffness(&self) -> SparseColMat<usize, f64> {
        let n = self.len();
        let p = &self.nodes;
        let ea = self.young * self.width * self.thickness;
        let ei = self.young * self.width * self.thickness.powi(3) / 12.0;
        // Per segment e = (e, e+1): unit tangent, normal, length.
        let seg: Vec<(Vector2<f64>, Vector2<f64>, f64)> = (0..n)
            .map(|e| {
                let d = p[(e + 1) % n] - p[e];
                let l = d.norm();
                let t = d / l;
                (t, Vector2::new(-t.y, t.x), l)
            })
            .collect();
        let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(36 * n + 16 * n);
        let mut add = |dofs: &[usize], g: &[f64], c: f64| {
            for (a, &da) in dofs.iter().enumerate() {
                for (b, &db) in dofs.iter().enumerate() {
                    trip.push(Triplet::new(da, db, c * g[a] * g[b]));
                }
            }
        };
        // Stretching: ½ (EA/l) Δl², Δl = t·(δ_j − δ_i).
        for (e, &(t, _, l)) in seg.iter().enumerate() {
            let (i, j) = (e, (e + 1) % n);
            add(
                &[2 * i, 2 * i + 1, 2 * j, 2 * j + 1],
                &[-t.x, -t.y, t.x, t.y],
                ea / l,
            );
        }
        // Bending: ½ EI l̄ Δκ², Δκ = (ω_b − ω_a)/l̄ − θ Δl̄/l̄² at node i between a = (i−1, i), b = (i, i+1).
        for i in 0..n {
            let (h, j) = ((i + n - 1) % n, (i + 1) % n);
            let (ta, na, la) = seg[h];
            let (tb, nb, lb) = seg[i];
            let theta = ta.perp(&tb).atan2(ta.dot(&tb));
            let lbar = 0.5 * (la + lb);
            // Coefficients on (δ_h, δ_i, δ_j).
            let mut g = [0.0; 6];
            let mut put = |node: usize, v: Vector2<f64>| {
                g[2 * node] += v.x;
                g[2 * node + 1] += v.y;
            };
            // ω_b = nb·(δ_j − δ_i)/lb, ω_a = na·(δ_i − δ_h)/la.
            put(2, nb / (lb * lbar));
            put(1, -nb / (lb * lbar) - na / (la * lbar));
            put(0, na / (la * lbar));
            // Δl̄ = ½ (ta·(δ_i − δ_h) + tb·(δ_j − δ_i)).
            let k = -theta / (lbar * lbar) * 0.5;
            put(1, ta * k - tb * k);
            put(0, -ta * k);
            put(2, tb * k);
            add(
                &[2 * h, 2 * h + 1, 2 * i, 2 * i + 1, 2 * j, 2 * j + 1],
                &g,
                ei * lbar,
            );
        }
        SparseColMat::try_new_from_triplets(2 * n, 2 * n, &trip).expect("indices are in range")
    }

    /// Lumped gravity loads: each segment's weight ρ w h l g split between its two nodes.
    pub fn gravity_loads(&self, g: Vector2<f64>) -> Vec<f64> {
        let n = self.len();
        let mut f = vec![0.0; 2 * n];
        for e in 0..n {
            let j = (e + 1) % n;
            let m = self.density * self.width * self.thickness * (self.nodes[j] - self.nodes[e]).norm();
            for k in [e, j] {
                f[2 * k] += 0.5 * m * g.x;
                f[2 * k + 1] += 0.5 * m * g.y;
            }
        }
        f
    }
}
