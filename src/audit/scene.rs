//! Test scenes: particle layouts and smooth functions with exact derivatives of every order,
//! for the demo, the trade-off study, the tests and the benchmarks.

use crate::multi_index::MultiIndex;

/// SplitMix64: a tiny, well-known generator whose sequence is fixed by its seed on every
/// platform and version (scenes must be reproducible from their seed alone).
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u = 1.0 - self.uniform();
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// The radical inverse of `i` in `base` (one coordinate of a Halton point).
pub fn radical_inverse(mut i: u64, base: u64) -> f64 {
    let mut inv = 1.0 / base as f64;
    let mut f = inv;
    let mut r = 0.0;
    while i > 0 {
        r += f * (i % base) as f64;
        i /= base;
        f *= inv;
    }
    inv = r;
    inv
}

/// Particle layouts in the unit cube `[0, 1]^d`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Layout {
    /// A regular lattice with `n` points per side (cell-centred: spacing `1/n`, offset `1/2n`).
    Lattice,
    /// The lattice with every point moved uniformly by up to ±0.35 of the spacing per axis.
    Jittered,
    /// The Halton sequence in bases 2, 3, 5 (starting at index 1).
    Halton,
    /// Independent uniform points.
    Random,
    /// Points drawn around 8 random centres with a normal spread of 0.08 (folded into the cube),
    /// mixed with 30 % uniform points.
    Clustered,
}

impl Layout {
    pub const ALL: [Layout; 5] = [
        Layout::Lattice,
        Layout::Jittered,
        Layout::Halton,
        Layout::Random,
        Layout::Clustered,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Layout::Lattice => "lattice",
            Layout::Jittered => "jittered",
            Layout::Halton => "halton",
            Layout::Random => "random",
            Layout::Clustered => "clustered",
        }
    }

    pub fn from_name(s: &str) -> Option<Layout> {
        Layout::ALL.into_iter().find(|l| l.name() == s)
    }
}

/// About `n` points (exactly `side^d` for the lattices, `side = round(n^{1/d})`) in `[0, 1]^d`,
/// as padded `[x, y, z]`, with the spacing `Δx = n^{-1/d}` they correspond to.
pub fn layout(layout: Layout, dim: usize, n: usize, seed: u64) -> (Vec<[f64; 3]>, f64) {
    let side = ((n as f64).powf(1.0 / dim as f64).round() as usize).max(1);
    let mut rng = SplitMix64::new(seed);
    let pts: Vec<[f64; 3]> = match layout {
        Layout::Lattice | Layout::Jittered => {
            let total = side.pow(dim as u32);
            let dx = 1.0 / side as f64;
            (0..total)
                .map(|i| {
                    let mut p = [0.0; 3];
                    let mut rest = i;
                    for c in p.iter_mut().take(dim) {
                        *c = ((rest % side) as f64 + 0.5) * dx;
                        rest /= side;
                        if layout == Layout::Jittered {
                            *c = (*c + 0.7 * (rng.uniform() - 0.5) * dx).clamp(0.0, 1.0);
                        }
                    }
                    p
                })
                .collect()
        }
        Layout::Halton => (1..=n as u64)
            .map(|i| {
                let mut p = [0.0; 3];
                for (c, base) in p.iter_mut().zip([2, 3, 5]).take(dim) {
                    *c = radical_inverse(i, base);
                }
                p
            })
            .collect(),
        Layout::Random => (0..n)
            .map(|_| {
                let mut p = [0.0; 3];
                for c in p.iter_mut().take(dim) {
                    *c = rng.uniform();
                }
                p
            })
            .collect(),
        Layout::Clustered => {
            let centres: Vec<[f64; 3]> = (0..8).map(|_| [rng.uniform(), rng.uniform(), rng.uniform()]).collect();
            (0..n)
                .map(|_| {
                    let mut p = [0.0; 3];
                    let uniform = rng.uniform() < 0.3;
                    let c = centres[(rng.next_u64() % 8) as usize];
                    for (axis, v) in p.iter_mut().enumerate().take(dim) {
                        *v = if uniform {
                            rng.uniform()
                        } else {
                            fold(c[axis] + 0.08 * rng.normal())
                        };
                    }
                    p
                })
                .collect()
        }
    };
    let dx = (pts.len() as f64).powf(-1.0 / dim as f64);
    (pts, dx)
}

/// Reflects into `[0, 1]`.
fn fold(v: f64) -> f64 {
    let v = v.rem_euclid(2.0);
    if v > 1.0 { 2.0 - v } else { v }
}

/// `d^n/dx^n exp(p x² + q x + r)` for `n = 0..=max`, by `g^{(n+1)} = Q' g^{(n)} + 2 p n g^{(n−1)}`.
fn exp_quadratic_derivatives(p: f64, q: f64, r: f64, x: f64, max: usize) -> Vec<f64> {
    let mut g = Vec::with_capacity(max + 1);
    g.push((p * x * x + q * x + r).exp());
    let dq = 2.0 * p * x + q;
    for n in 0..max {
        let prev = if n > 0 { g[n - 1] } else { 0.0 };
        g.push(dq * g[n] + 2.0 * p * n as f64 * prev);
    }
    g
}

/// Smooth test functions with exact derivatives of every order (none of them vanish at the
/// boundary of the unit cube).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum TestFunction {
    /// Franke's function (Franke 1979), extended to 3-D with the `z` factor of each exponential
    /// built like its `y` factor.
    Franke,
    /// `Π_i sin(π (i + 1) x_i + 0.3 + 0.4 i)`: a phase-shifted sine product.
    SineProduct,
    /// `exp(0.7 x − 0.4 y + 0.5 z)`.
    Exponential,
}

impl TestFunction {
    pub const ALL: [TestFunction; 3] = [
        TestFunction::Franke,
        TestFunction::SineProduct,
        TestFunction::Exponential,
    ];

    pub fn name(self) -> &'static str {
        match self {
            TestFunction::Franke => "franke",
            TestFunction::SineProduct => "sine",
            TestFunction::Exponential => "exp",
        }
    }

    pub fn from_name(s: &str) -> Option<TestFunction> {
        TestFunction::ALL.into_iter().find(|f| f.name() == s)
    }

    /// `D^α f(x)` in `dim` dimensions.
    pub fn derivative(self, alpha: MultiIndex, x: &[f64; 3], dim: usize) -> f64 {
        let e = alpha.0.map(usize::from);
        match self {
            TestFunction::Franke => {
                // Each term is c · exp(Qx(x)) · exp(Qy(y)) · exp(Qz(z)), Q quadratic or linear:
                // (p, q, r) of p t² + q t + r per axis, in the variable 9 x_i.
                type Axis = (f64, f64, f64);
                let terms: [(f64, Axis, Axis); 4] = [
                    (0.75, (-0.25, 1.0, -1.0), (-0.25, 1.0, -1.0)),
                    (0.75, (-1.0 / 49.0, -2.0 / 49.0, -1.0 / 49.0), (0.0, -0.1, -0.1)),
                    (0.5, (-0.25, 3.5, -12.25), (-0.25, 1.5, -2.25)),
                    (-0.2, (-1.0, 8.0, -16.0), (-1.0, 14.0, -49.0)),
                ];
                terms
                    .iter()
                    .map(|&(c, ax, ay)| {
                        let axes = [ax, ay, ay];
                        let mut v = c;
                        for i in 0..dim {
                            let (p, q, r) = axes[i];
                            // d/dx = 9 d/dt with t = 9x.
                            let g = exp_quadratic_derivatives(p, q, r, 9.0 * x[i], e[i]);
                            v *= g[e[i]] * 9f64.powi(e[i] as i32);
                        }
                        v
                    })
                    .sum()
            }
            TestFunction::SineProduct => (0..dim)
                .map(|i| {
                    let w = std::f64::consts::PI * (i as f64 + 1.0);
                    let phase = w * x[i] + 0.3 + 0.4 * i as f64 + e[i] as f64 * std::f64::consts::FRAC_PI_2;
                    w.powi(e[i] as i32) * phase.sin()
                })
                .product(),
            TestFunction::Exponential => {
                let a: [f64; 3] = [0.7, -0.4, 0.5];
                (0..dim).map(|i| a[i].powi(e[i] as i32)).product::<f64>()
                    * (0..dim).map(|i| a[i] * x[i]).sum::<f64>().exp()
            }
        }
    }

    pub fn value(self, x: &[f64; 3], dim: usize) -> f64 {
        self.derivative(MultiIndex::ZERO, x, dim)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn franke_matches_its_closed_form_and_finite_differences() {
        let f = |x: f64, y: f64| {
            0.75 * (-((9.0 * x - 2.0).powi(2) + (9.0 * y - 2.0).powi(2)) / 4.0).exp()
                + 0.75 * (-(9.0 * x + 1.0).powi(2) / 49.0 - (9.0 * y + 1.0) / 10.0).exp()
                + 0.5 * (-((9.0 * x - 7.0).powi(2) + (9.0 * y - 3.0).powi(2)) / 4.0).exp()
                - 0.2 * (-(9.0 * x - 4.0).powi(2) - (9.0 * y - 7.0).powi(2)).exp()
        };
        let x = [0.31, 0.67, 0.0];
        let v = TestFunction::Franke.value(&x, 2);
        assert!((v - f(x[0], x[1])).abs() < 1e-14);
        let h = 1e-5;
        let fd_x = (f(x[0] + h, x[1]) - f(x[0] - h, x[1])) / (2.0 * h);
        let fx = TestFunction::Franke.derivative(MultiIndex([1, 0, 0]), &x, 2);
        assert!((fd_x - fx).abs() < 1e-8, "{fd_x} vs {fx}");
        let fd_xy = (f(x[0] + h, x[1] + h) - f(x[0] + h, x[1] - h) - f(x[0] - h, x[1] + h) + f(x[0] - h, x[1] - h))
            / (4.0 * h * h);
        let fxy = TestFunction::Franke.derivative(MultiIndex([1, 1, 0]), &x, 2);
        assert!((fd_xy - fxy).abs() < 1e-4 * fxy.abs().max(1.0), "{fd_xy} vs {fxy}");
    }

    #[test]
    fn sine_and_exponential_derivatives() {
        let x = [0.2, 0.4, 0.9];
        let s = TestFunction::SineProduct;
        let h = 1e-6;
        let mut xp = x;
        xp[1] += h;
        let mut xm = x;
        xm[1] -= h;
        let fd = (s.value(&xp, 3) - s.value(&xm, 3)) / (2.0 * h);
        assert!((fd - s.derivative(MultiIndex([0, 1, 0]), &x, 3)).abs() < 1e-7);
        let e = TestFunction::Exponential;
        assert!((e.derivative(MultiIndex([2, 0, 1]), &x, 3) - 0.49 * 0.5 * e.value(&x, 3)).abs() < 1e-15);
    }

    #[test]
    fn layouts_have_the_requested_size() {
        for l in Layout::ALL {
            let (p, _) = layout(l, 2, 400, 1);
            assert_eq!(p.len(), 400, "{}", l.name());
            assert!(
                p.iter()
                    .all(|q| (0.0..=1.0).contains(&q[0]) && (0.0..=1.0).contains(&q[1]))
            );
        }
    }
}
