//! Smooth periodic flows with their first derivatives and curl written out by hand, and the
//! documented meaning of every vector column (docs/method.md §11), for checking the vector
//! operators against closed forms rather than against the library's own definitions.

use std::f64::consts::PI;

const TWO_PI: f64 = 2.0 * PI;

/// A divergence-free flow periodic in the box `[0, side)^dim`.
pub struct Flow {
    pub name: &'static str,
    pub dim: usize,
    pub side: f64,
    pub components: fn(&[f64; 3]) -> [f64; 3],
    /// `grad[i][j] = ∂u_i/∂x_j`.
    pub gradient: fn(&[f64; 3]) -> [[f64; 3]; 3],
    /// `∇ × u` (in 2-D its z component, the vorticity).
    pub curl: fn(&[f64; 3]) -> [f64; 3],
    /// A bound on every `|D^β u_i|` with `|β| = k + 1`, such that the Taylor remainder of degree
    /// `k` at offset `o` is at most `sup(k) ‖o‖₁^{k+1}/(k+1)!` (per component: for a sum of terms
    /// each depending on one axis, `Σ_a c_a |o_a|^{k+1} ≤ max_a c_a ‖o‖₁^{k+1}`; for a product of
    /// sines and cosines, the multinomial sum `Σ_{|β|=k+1} |o^β|/β! = ‖o‖₁^{k+1}/(k+1)!`).
    pub sup: fn(u32) -> f64,
}

/// The 2-D Taylor–Green vortex in the unit box: `u = sin 2πx cos 2πy`, `v = −cos 2πx sin 2πy`;
/// vorticity `v_x − u_y = 4π sin 2πx sin 2πy`.
pub fn taylor_green_2d() -> Flow {
    Flow {
        name: "Taylor–Green 2-D",
        dim: 2,
        side: 1.0,
        components: |p| {
            let (x, y) = (TWO_PI * p[0], TWO_PI * p[1]);
            [x.sin() * y.cos(), -x.cos() * y.sin(), 0.0]
        },
        gradient: |p| {
            let (x, y) = (TWO_PI * p[0], TWO_PI * p[1]);
            [
                [TWO_PI * x.cos() * y.cos(), -TWO_PI * x.sin() * y.sin(), 0.0],
                [TWO_PI * x.sin() * y.sin(), -TWO_PI * x.cos() * y.cos(), 0.0],
                [0.0; 3],
            ]
        },
        curl: |p| {
            let (x, y) = (TWO_PI * p[0], TWO_PI * p[1]);
            [0.0, 0.0, 2.0 * TWO_PI * x.sin() * y.sin()]
        },
        sup: |k| TWO_PI.powi(k as i32 + 1),
    }
}

/// The ABC amplitudes, unequal so that a swapped axis or component shows.
pub const ABC: [f64; 3] = [1.0, 0.8, 0.6];

/// The ABC (Arnold–Beltrami–Childress) flow in `[0, 2π)³`:
/// `u = A sin z + C cos y`, `v = B sin x + A cos z`, `w = C sin y + B cos x`, a Beltrami flow:
/// `∇ × u = u` exactly.
pub fn abc() -> Flow {
    Flow {
        name: "ABC",
        dim: 3,
        side: TWO_PI,
        components: |p| {
            let [a, b, c] = ABC;
            let (x, y, z) = (p[0], p[1], p[2]);
            [
                a * z.sin() + c * y.cos(),
                b * x.sin() + a * z.cos(),
                c * y.sin() + b * x.cos(),
            ]
        },
        gradient: |p| {
            let [a, b, c] = ABC;
            let (x, y, z) = (p[0], p[1], p[2]);
            [
                [0.0, -c * y.sin(), a * z.cos()],
                [b * x.cos(), 0.0, -a * z.sin()],
                [-b * x.sin(), c * y.cos(), 0.0],
            ]
        },
        // Curl u = u: the identity, not the derivatives above.
        curl: |p| (abc().components)(p),
        sup: |_| 1.0,
    }
}

/// The 3-D Taylor–Green field in `[0, 2π)³`: `u = sin x cos y cos z`, `v = −cos x sin y cos z`,
/// `w = 0`; curl `(−cos x sin y sin z, −sin x cos y sin z, 2 sin x sin y cos z)`.
pub fn taylor_green_3d() -> Flow {
    Flow {
        name: "Taylor–Green 3-D",
        dim: 3,
        side: TWO_PI,
        components: |p| {
            let (x, y, z) = (p[0], p[1], p[2]);
            [x.sin() * y.cos() * z.cos(), -x.cos() * y.sin() * z.cos(), 0.0]
        },
        gradient: |p| {
            let (sx, cx, sy, cy, sz, cz) = (p[0].sin(), p[0].cos(), p[1].sin(), p[1].cos(), p[2].sin(), p[2].cos());
            [
                [cx * cy * cz, -sx * sy * cz, -sx * cy * sz],
                [sx * sy * cz, -cx * cy * cz, cx * sy * sz],
                [0.0; 3],
            ]
        },
        curl: |p| {
            let (sx, cx, sy, cy, sz, cz) = (p[0].sin(), p[0].cos(), p[1].sin(), p[1].cos(), p[2].sin(), p[2].cos());
            [-cx * sy * sz, -sx * cy * sz, 2.0 * sx * sy * cz]
        },
        sup: |_| 1.0,
    }
}

const AXES: [char; 3] = ['x', 'y', 'z'];

fn axis(c: char) -> usize {
    AXES.iter().position(|&a| a == c).unwrap_or_else(|| panic!("axis {c}"))
}

/// A vector column's documented meaning, from its name without the vector's (`divergence`,
/// `curl`, `curl_x`, `grad_xy`, `strain_xy`): the terms `(i, j, c)` of `Σ c ∂u_i/∂x_j`
/// (`grad_ab = ∂u_a/∂b`, `strain_ab = (∂u_a/∂b + ∂u_b/∂a)/2`, the curl's components by the
/// right-hand rule, the 2-D curl `∂v/∂x − ∂u/∂y`).
pub fn meaning(column: &str, dim: usize) -> Vec<(usize, usize, f64)> {
    let two = |s: &str| {
        let mut c = s.chars();
        let (a, b) = (axis(c.next().unwrap()), axis(c.next().unwrap()));
        assert!(c.next().is_none() && a < dim && b < dim, "{s}");
        (a, b)
    };
    match column {
        "divergence" => (0..dim).map(|i| (i, i, 1.0)).collect(),
        "curl" if dim == 2 => vec![(1, 0, 1.0), (0, 1, -1.0)],
        "curl_x" if dim == 3 => vec![(2, 1, 1.0), (1, 2, -1.0)],
        "curl_y" if dim == 3 => vec![(0, 2, 1.0), (2, 0, -1.0)],
        "curl_z" if dim == 3 => vec![(1, 0, 1.0), (0, 1, -1.0)],
        _ if column.starts_with("grad_") => {
            let (a, b) = two(&column[5..]);
            vec![(a, b, 1.0)]
        }
        _ if column.starts_with("strain_") => {
            let (a, b) = two(&column[7..]);
            vec![(a, b, 0.5), (b, a, 0.5)]
        }
        _ => panic!("unknown vector column {column}"),
    }
}

impl Flow {
    /// The column's closed form at `x`: 0 for the divergence, the hand-written curl (for ABC the
    /// identity `∇ × u = u`), the hand-written gradient and its symmetric part.
    pub fn closed_form(&self, column: &str, x: &[f64; 3]) -> f64 {
        let g = (self.gradient)(x);
        match column {
            "divergence" => 0.0,
            "curl" => (self.curl)(x)[2],
            _ if column.starts_with("curl_") => (self.curl)(x)[axis(column.chars().last().unwrap())],
            _ => meaning(column, self.dim).iter().map(|&(i, j, c)| c * g[i][j]).sum(),
        }
    }

    /// The points of `layout` (in the unit box) scaled to the flow's box, and their spacing.
    pub fn scaled(&self, pts: &[[f64; 3]], dx: f64) -> (Vec<[f64; 3]>, f64) {
        (pts.iter().map(|p| p.map(|v| v * self.side)).collect(), dx * self.side)
    }
}
