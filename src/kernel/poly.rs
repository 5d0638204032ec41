//! Polynomials and Laurent polynomials in the radius `q`, enough to define the piecewise kernels
//! and to derive their radial functions `F_m` exactly (up to one rounding per coefficient).

use std::ops::{Add, Mul};

/// `Σ_n c_n q^n` for `n = low, low + 1, …`; `low` may be negative (`F_m` of non-smooth terms).
#[derive(Clone, Debug, PartialEq)]
pub struct Laurent {
    pub low: i32,
    pub coeffs: Vec<f64>,
}

impl Laurent {
    /// An ordinary polynomial with coefficients of `q^0, q^1, …`.
    pub fn poly(coeffs: &[f64]) -> Laurent {
        Laurent { low: 0, coeffs: coeffs.to_vec() }.trimmed()
    }

    /// `a + b q`.
    pub fn linear(a: f64, b: f64) -> Laurent {
        Laurent::poly(&[a, b])
    }

    pub fn pow(&self, n: u32) -> Laurent {
        (0..n).fold(Laurent::poly(&[1.0]), |acc, _| &acc * self)
    }

    pub(crate) fn trimmed(mut self) -> Laurent {
        while self.coeffs.last() == Some(&0.0) {
            self.coeffs.pop();
        }
        let lead = self.coeffs.iter().take_while(|&&c| c == 0.0).count();
        self.coeffs.drain(..lead);
        self.low += lead as i32;
        if self.coeffs.is_empty() {
            self.low = 0;
        }
        self
    }

    /// `F'(q)/q`: the radial recurrence of METHOD.md §7, term by term
    /// (`c_n q^n → n c_n q^(n−2)`).
    pub fn derivative_over_q(&self) -> Laurent {
        let coeffs = self
            .coeffs
            .iter()
            .enumerate()
            .map(|(i, &c)| c * f64::from(self.low + i as i32))
            .collect();
        Laurent { low: self.low - 2, coeffs }.trimmed()
    }

    /// `∫_a^b F(q) q^p dq` (only for non-negative powers after multiplying by `q^p`).
    pub fn integral_with_weight(&self, p: i32, a: f64, b: f64) -> f64 {
        self.coeffs
            .iter()
            .enumerate()
            .map(|(i, &c)| {
                let n = self.low + i as i32 + p + 1;
                debug_assert!(n > 0);
                c * (b.powi(n) - a.powi(n)) / f64::from(n)
            })
            .sum()
    }

    /// The value at `q`. Terms with negative powers are dropped below `q = 1e-30`: they only ever
    /// appear multiplied by a polynomial `P_{r,m}(y)` that vanishes faster (METHOD.md §7), so the
    /// product's limit is what dropping them gives, to within `1e-30` relative.
    #[inline]
    pub fn eval(&self, q: f64) -> f64 {
        const TINY: f64 = 1e-30;
        let mut acc = 0.0;
        for &c in self.coeffs.iter().rev() {
            acc = acc * q + c;
        }
        if self.low >= 0 {
            acc * q.powi(self.low)
        } else if q >= TINY {
            acc * q.powi(self.low)
        } else {
            // Only the non-negative powers survive: Σ_{n ≥ 0} c_n q^n.
            let skip = (-self.low) as usize;
            let mut acc = 0.0;
            for &c in self.coeffs.iter().skip(skip).rev() {
                acc = acc * q + c;
            }
            acc
        }
    }
}

impl Mul for &Laurent {
    type Output = Laurent;
    fn mul(self, o: &Laurent) -> Laurent {
        if self.coeffs.is_empty() || o.coeffs.is_empty() {
            return Laurent { low: 0, coeffs: vec![] };
        }
        let mut coeffs = vec![0.0; self.coeffs.len() + o.coeffs.len() - 1];
        for (i, &a) in self.coeffs.iter().enumerate() {
            for (j, &b) in o.coeffs.iter().enumerate() {
                coeffs[i + j] += a * b;
            }
        }
        Laurent { low: self.low + o.low, coeffs }.trimmed()
    }
}

impl Mul<f64> for Laurent {
    type Output = Laurent;
    fn mul(mut self, s: f64) -> Laurent {
        self.coeffs.iter_mut().for_each(|c| *c *= s);
        self.trimmed()
    }
}

impl Add for &Laurent {
    type Output = Laurent;
    fn add(self, o: &Laurent) -> Laurent {
        if self.coeffs.is_empty() {
            return o.clone();
        }
        if o.coeffs.is_empty() {
            return self.clone();
        }
        let low = self.low.min(o.low);
        let high = (self.low + self.coeffs.len() as i32).max(o.low + o.coeffs.len() as i32);
        let mut coeffs = vec![0.0; (high - low) as usize];
        for (src, l) in [(self, self.low), (o, o.low)] {
            for (i, &c) in src.coeffs.iter().enumerate() {
                coeffs[(l - low) as usize + i] += c;
            }
        }
        Laurent { low, coeffs }.trimmed()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recurrence_on_a_cubic_term_gives_a_pole() {
        // w = q^3: F_1 = 3 q, F_2 = 3/q.
        let w = Laurent::poly(&[0.0, 0.0, 0.0, 1.0]);
        let f1 = w.derivative_over_q();
        assert_eq!(f1, Laurent { low: 1, coeffs: vec![3.0] });
        let f2 = f1.derivative_over_q();
        assert_eq!(f2, Laurent { low: -1, coeffs: vec![3.0] });
        assert_eq!(f2.eval(0.5), 6.0);
        assert_eq!(f2.eval(0.0), 0.0);
    }

    #[test]
    fn products_and_powers() {
        let p = Laurent::linear(1.0, -0.5).pow(2);
        assert_eq!(p, Laurent::poly(&[1.0, -1.0, 0.25]));
        let s = &p + &Laurent::poly(&[0.0, 1.0]);
        assert_eq!(s, Laurent::poly(&[1.0, 0.0, 0.25]));
        assert_eq!(p.integral_with_weight(0, 0.0, 2.0), 2.0 - 2.0 + 0.25 * 8.0 / 3.0);
    }
}

/// `(a − q)^p · L(q)`: a piece of a compactly supported kernel in factored form, so that values
/// near the edge `q → a`, where the expanded polynomial would cancel catastrophically, keep their
/// full relative accuracy.
#[derive(Clone, Debug, PartialEq)]
pub struct Factored {
    pub a: f64,
    pub p: u32,
    pub cofactor: Laurent,
}

impl Factored {
    /// A piece with no edge factor.
    pub fn plain(l: Laurent) -> Factored {
        Factored { a: 0.0, p: 0, cofactor: l }
    }

    /// `c (a − q)^p`.
    pub fn power(a: f64, p: u32, c: f64) -> Factored {
        Factored { a, p, cofactor: Laurent::poly(&[c]) }
    }

    /// `(a − q)^p · l`.
    pub fn times(a: f64, p: u32, l: Laurent) -> Factored {
        Factored { a, p, cofactor: l }
    }

    /// `F'(q)/q` with `F' = (a − q)^{p−1} [(a − q) L' − p L]`.
    pub fn derivative_over_q(&self) -> Factored {
        if self.p == 0 {
            return Factored::plain(self.cofactor.derivative_over_q());
        }
        // L'(q), then (a − q) L' − p L, then divide by q (a Laurent shift).
        let l = &self.cofactor;
        let dl = Laurent {
            low: l.low - 1,
            coeffs: l.coeffs.iter().enumerate().map(|(i, &c)| c * f64::from(l.low + i as i32)).collect(),
        }
        .trimmed();
        let bracket = &(&Laurent::linear(self.a, -1.0) * &dl) + &(l.clone() * -f64::from(self.p));
        let over_q = Laurent { low: bracket.low - 1, coeffs: bracket.coeffs }.trimmed();
        Factored { a: self.a, p: self.p - 1, cofactor: over_q }
    }

    #[inline]
    pub fn eval(&self, q: f64) -> f64 {
        let edge = if self.p == 0 { 1.0 } else { (self.a - q).powi(self.p as i32) };
        edge * self.cofactor.eval(q)
    }
}

/// `∫_a^b f(q) dq` by 16-point Gauss–Legendre quadrature: exact (up to rounding) for
/// polynomials of degree ≤ 31, and free of the cancellation of integrating expanded monomials.
pub fn gauss_legendre(a: f64, b: f64, f: impl Fn(f64) -> f64) -> f64 {
    const N: usize = 16;
    let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
    let mut sum = 0.0;
    for i in 0..N {
        // Newton's iteration on P_N from the Chebyshev guess converges to full precision.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (N as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=N {
                let k = k as f64;
                let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            dp = N as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        sum += w * f(mid + half * x);
    }
    sum * half
}

#[cfg(test)]
mod factored_tests {
    use super::*;

    #[test]
    fn factored_recurrence_matches_the_expanded_one() {
        // w = (2 − q)^4 (1 + 2q)/16: compare F_1, F_2 in both forms at a few radii.
        let expanded = &(Laurent::linear(2.0, -1.0).pow(4) * (1.0 / 16.0)) * &Laurent::poly(&[1.0, 2.0]);
        let factored = Factored::times(2.0, 4, Laurent::poly(&[1.0 / 16.0, 2.0 / 16.0]));
        let (mut e, mut f) = (expanded, factored);
        for _ in 0..3 {
            for q in [0.1, 0.7, 1.3, 1.9] {
                let (a, b) = (e.eval(q), f.eval(q));
                assert!((a - b).abs() <= 1e-13 * a.abs().max(1.0), "{a} vs {b} at {q}");
            }
            e = e.derivative_over_q();
            f = f.derivative_over_q();
        }
    }

    #[test]
    fn quadrature_is_exact_for_polynomials() {
        let v = gauss_legendre(0.0, 2.0, |q| q.powi(13));
        assert!((v - 2f64.powi(14) / 14.0).abs() < 1e-12 * v);
    }
}
