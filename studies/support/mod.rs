//! What the stability examples (`forward_error`, `rcond_survey`) share: seeded random
//! neighbourhoods and polynomials, quantiles, Markdown cells and the machine line that every
//! printed figure carries.

#![allow(dead_code)]

use ksph::KernelKind;
use ksph::multi_index::{self, MultiIndex};
use ksph::scene::SplitMix64;
use ksph::testing::{NeighbourhoodSpec, Polynomial, Region};

/// The kernels smooth enough for order `k`.
pub fn kernels_for(k: u32) -> Vec<KernelKind> {
    KernelKind::ALL
        .into_iter()
        .filter(|kind| kind.smoothness().is_none_or(|s| s >= k))
        .collect()
}

/// Uniform in `[lo, hi)`.
pub fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.uniform()
}

/// A random neighbourhood like `ksph::testing::neighbourhood`'s: `n` points in the ball of
/// radius `0.8 R h`, in `region`, relative volumes in `[0.25, 4]`, and (when `variable_h`) smoothing
/// lengths in `[0.8, 1.25] h`.
pub fn random_spec(
    rng: &mut SplitMix64,
    dim: usize,
    n: usize,
    region: Region,
    h: f64,
    variable_h: bool,
) -> NeighbourhoodSpec {
    NeighbourhoodSpec {
        dim,
        region,
        h,
        variable_h,
        cube_points: (0..n).map(|_| [0; 3].map(|_| uniform(rng, -1.0, 1.0))).collect(),
        volumes: (0..n).map(|_| uniform(rng, 0.25, 4.0)).collect(),
        h_factors: (0..n).map(|_| uniform(rng, 0.8, 1.25)).collect(),
    }
}

pub fn random_region(rng: &mut SplitMix64) -> Region {
    [Region::Interior, Region::Edge, Region::Corner][(rng.next_u64() % 3) as usize]
}

/// A random polynomial of degree ≤ `k` in the target's scaled coordinates, coefficients and
/// centre shift in `[-1, 1]` (as `ksph::testing::polynomial`).
pub fn random_polynomial(rng: &mut SplitMix64, dim: usize, k: u32) -> Polynomial {
    let mut shift = [0.0; 3];
    for s in shift.iter_mut().take(dim) {
        *s = uniform(rng, -1.0, 1.0);
    }
    Polynomial {
        dim,
        terms: multi_index::up_to(dim, k)
            .into_iter()
            .map(|b| (b, uniform(rng, -1.0, 1.0)))
            .collect(),
        shift,
    }
}

/// The multi-index `β − α` (`β ≥ α`).
pub fn minus(b: MultiIndex, a: MultiIndex) -> MultiIndex {
    MultiIndex([b.0[0] - a.0[0], b.0[1] - a.0[1], b.0[2] - a.0[2]])
}

/// The `q`-quantile (`0 ≤ q ≤ 1`, nearest rank) of `v`, which it sorts; `NaN` when empty.
pub fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let i = ((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1);
    v[i]
}

/// A short number for a table cell: `1.2e-7`, `0.53`, `—` for `NaN`.
pub fn cell(v: f64) -> String {
    if v.is_nan() {
        "—".into()
    } else if v == 0.0 {
        "0".into()
    } else if (0.01..100.0).contains(&v.abs()) {
        format!("{v:.2}")
    } else {
        format!("{v:.1e}")
    }
}

/// The processor model (from `/proc/cpuinfo`) and the logical core count, for the header of
/// every printed table.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown processor".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{cpu}, {cores} logical cores")
}

/// `--name value` from the command line, or `default`.
pub fn arg<T: std::str::FromStr>(name: &str, default: T) -> T {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(|v| v.parse().unwrap_or_else(|_| panic!("{name} takes a value like {v}")))
        .unwrap_or(default)
}
