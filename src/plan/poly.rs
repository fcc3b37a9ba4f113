//! Real polynomials of low degree and their real roots on an interval.
//!
//! The constraints of §8.2.3 restricted to a line are polynomials of degree ≤ 4 in the line
//! parameter. Their real roots are isolated without any starting guess: the roots of p′ (found
//! the same way, recursively) split the interval into pieces on which p is monotone, and each
//! piece holds a root exactly when p changes sign over it; that root is then bisected to full
//! precision. No root is missed because of a poor initial guess, and double roots (where p only
//! touches zero) are harmless for the sign questions asked here.

/// A real polynomial c₀ + c₁t + c₂t² + … (ascending coefficients).
#[derive(Debug, Clone, PartialEq)]
pub struct Poly {
    coeffs: Vec<f64>,
}

impl Poly {
    /// The polynomial with ascending coefficients `coeffs` (exact trailing zeros dropped).
    pub fn new(coeffs: &[f64]) -> Self {
        let mut c = coeffs.to_vec();
        while c.len() > 1 && c[c.len() - 1] == 0.0 {
            c.pop();
        }
        if c.is_empty() {
            c.push(0.0);
        }
        Self { coeffs: c }
    }

    /// Ascending coefficients.
    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// Degree (0 for constants, including the zero polynomial).
    pub fn degree(&self) -> usize {
        self.coeffs.len() - 1
    }

    /// Value at `t` (Horner).
    pub fn eval(&self, t: f64) -> f64 {
        self.coeffs.iter().rev().fold(0.0, |acc, &c| acc * t + c)
    }

    /// The derivative.
    pub fn derivative(&self) -> Self {
        if self.coeffs.len() <= 1 {
            return Self::new(&[0.0]);
        }
        let d: Vec<f64> = self
            .coeffs
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, &c)| k as f64 * c)
            .collect();
        Self::new(&d)
    }

    /// Sum of two polynomials.
    pub fn add(&self, other: &Self) -> Self {
        let n = self.coeffs.len().max(other.coeffs.len());
        let c: Vec<f64> = (0..n)
            .map(|k| self.coeffs.get(k).unwrap_or(&0.0) + other.coeffs.get(k).unwrap_or(&0.0))
            .collect();
        Self::new(&c)
    }

    /// Product of two polynomials.
    pub fn mul(&self, other: &Self) -> Self {
        let mut c = vec![0.0; self.coeffs.len() + other.coeffs.len() - 1];
        for (i, a) in self.coeffs.iter().enumerate() {
            for (j, b) in other.coeffs.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Self::new(&c)
    }

    /// The polynomial times a constant.
    pub fn scale(&self, s: f64) -> Self {
        Self::new(&self.coeffs.iter().map(|c| c * s).collect::<Vec<_>>())
    }

    /// A bound B such that every real root lies in [−B, B] (Cauchy's bound).
    pub fn root_bound(&self) -> f64 {
        let n = self.degree();
        if n == 0 {
            return 0.0;
        }
        let lead = self.coeffs[n].abs();
        1.0 + self.coeffs[..n]
            .iter()
            .map(|c| c.abs() / lead)
            .fold(0.0, f64::max)
    }

    /// The points in [lo, hi] where p changes sign (and its zeros at the knots), increasing.
    /// Each is located to within a few ulps by bisection on a piece where p is monotone.
    pub fn sign_change_roots(&self, lo: f64, hi: f64) -> Vec<f64> {
        if lo.is_nan() || hi.is_nan() || lo > hi || self.degree() == 0 {
            return Vec::new();
        }
        // Knots: lo, the sign changes of p′ inside (lo, hi), hi. p is monotone between knots.
        let mut knots = vec![lo];
        if self.degree() >= 2 {
            knots.extend(
                self.derivative()
                    .sign_change_roots(lo, hi)
                    .into_iter()
                    .filter(|&t| t > lo && t < hi),
            );
        }
        knots.push(hi);
        let mut roots: Vec<f64> = Vec::new();
        let push = |t: f64, roots: &mut Vec<f64>| {
            if roots.last().is_none_or(|&r| r < t) {
                roots.push(t);
            }
        };
        for w in knots.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (pa, pb) = (self.eval(a), self.eval(b));
            if pa == 0.0 {
                push(a, &mut roots);
            }
            if pa != 0.0 && pb != 0.0 && (pa < 0.0) != (pb < 0.0) {
                push(bisect(self, a, b, pa), &mut roots);
            }
        }
        if self.eval(hi) == 0.0 {
            push(hi, &mut roots);
        }
        roots
    }

    /// The maximal sub-intervals of [lo, hi] on which p ≥ 0, in increasing order. Isolated
    /// points where p only touches zero from below are not reported.
    pub fn nonnegative_intervals(&self, lo: f64, hi: f64) -> Vec<(f64, f64)> {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Vec::new();
        }
        let mut cuts = vec![lo];
        cuts.extend(
            self.sign_change_roots(lo, hi)
                .into_iter()
                .filter(|&t| t > lo && t < hi),
        );
        cuts.push(hi);
        let mut out: Vec<(f64, f64)> = Vec::new();
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            let mid = if b > a { 0.5 * (a + b) } else { a };
            if self.eval(mid) >= 0.0 {
                match out.last_mut() {
                    Some(last) if last.1 >= a => last.1 = b,
                    _ => out.push((a, b)),
                }
            }
        }
        out
    }

    /// The smallest t in [lo, hi] where p < 0, if any (the start of the first negative piece).
    pub fn first_negative(&self, lo: f64, hi: f64) -> Option<f64> {
        if self.eval(lo) < 0.0 {
            return Some(lo);
        }
        let ok = self.nonnegative_intervals(lo, hi);
        match ok.first() {
            Some(&(a, b)) if a <= lo && b >= hi => None,
            Some(&(a, b)) if a <= lo => Some(b),
            _ => Some(lo),
        }
    }
}

/// A root of p in [a, b] where p(a) = pa and p(b) have opposite signs.
fn bisect(p: &Poly, mut a: f64, mut b: f64, pa: f64) -> f64 {
    let neg_a = pa < 0.0;
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        let pm = p.eval(m);
        if pm == 0.0 {
            return m;
        }
        if (pm < 0.0) == neg_a {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// Intersection of two sorted lists of disjoint closed intervals.
pub fn intersect_intervals(a: &[(f64, f64)], b: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        let lo = a[i].0.max(b[j].0);
        let hi = a[i].1.min(b[j].1);
        if lo <= hi {
            out.push((lo, hi));
        }
        if a[i].1 < b[j].1 {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn from_roots(roots: &[f64], lead: f64) -> Poly {
        roots
            .iter()
            .fold(Poly::new(&[lead]), |p, &r| p.mul(&Poly::new(&[-r, 1.0])))
    }

    #[test]
    fn finds_every_simple_root_of_quartics() {
        let cases: [&[f64]; 5] = [
            &[-0.9, -0.2, 0.3, 0.95],
            &[0.1, 0.1 + 1e-7, 0.5, 0.7],
            &[-3.0, 0.25, 0.26, 2.0],
            &[0.5],
            &[-0.5, 0.5],
        ];
        for roots in cases {
            for lead in [1.0, -3e-4] {
                let p = from_roots(roots, lead);
                let found = p.sign_change_roots(-1.0, 1.0);
                let want: Vec<f64> = roots.iter().copied().filter(|r| r.abs() <= 1.0).collect();
                assert_eq!(found.len(), want.len(), "{roots:?} -> {found:?}");
                for (f, w) in found.iter().zip(&want) {
                    assert!((f - w).abs() < 1e-9, "{f} vs {w}");
                }
            }
        }
    }

    #[test]
    fn nonnegative_intervals_and_first_negative() {
        // (t − 0.2)(t − 0.6): negative on (0.2, 0.6).
        let p = from_roots(&[0.2, 0.6], 1.0);
        let ok = p.nonnegative_intervals(0.0, 1.0);
        assert_eq!(ok.len(), 2);
        assert!((ok[0].1 - 0.2).abs() < 1e-12 && (ok[1].0 - 0.6).abs() < 1e-12);
        assert!((p.first_negative(0.0, 1.0).unwrap() - 0.2).abs() < 1e-12);
        assert_eq!(p.first_negative(0.61, 1.0), None);
        // A double root touching zero from above stays non-negative.
        let q = from_roots(&[0.5, 0.5], 1.0);
        assert_eq!(q.first_negative(0.0, 1.0), None);
        // Negative at the start.
        assert_eq!(p.scale(-1.0).first_negative(0.0, 1.0), Some(0.0));
        let both = intersect_intervals(&ok, &[(0.1, 0.7)]);
        assert_eq!(both.len(), 2);
        assert!((both[0].0 - 0.1).abs() < 1e-15 && (both[1].1 - 0.7).abs() < 1e-15);
    }

    #[test]
    fn cauchy_bound_contains_the_roots() {
        let p = from_roots(&[-40.0, 3.0, 7.5], 2.0);
        let b = p.root_bound();
        assert_eq!(p.sign_change_roots(-b, b).len(), 3);
    }
}
