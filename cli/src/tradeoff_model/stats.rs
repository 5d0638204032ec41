//! Statistics over the measurements: convergence rates, Pareto fronts, and the form of the answer
//! to `--want` (the command finds it: `commands::tradeoff::answer`).

use crate::tradeoff_model::Measurement;
use crate::tradeoff_model::Region;
use crate::tradeoff_model::Request;
use crate::tradeoff_model::Stat;
use crate::tradeoff_model::VALUE;
use crate::tradeoff_model::Variant;
use ksph::multi_index;
use ksph::request::Quantity;
use std::collections::BTreeMap;

/// The least-squares slope of `log y` against `log x`; `None` with fewer than two usable points.
pub fn fit_slope(points: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|&(x, y)| (x.ln(), y.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// The quantities of the tables, plots and rates.
pub fn headline(dim: usize) -> Vec<Quantity> {
    if dim == 1 {
        // In 1-D the gradient is f_x and the Hessian and the Laplacian are f_xx.
        vec![VALUE, Quantity::Gradient, Quantity::Hessian]
    } else {
        vec![VALUE, Quantity::Gradient, Quantity::Hessian, Quantity::Laplacian]
    }
}

/// Every quantity that some measurement has, in a fixed order.
pub fn all_quantities(req: &Request) -> Vec<Quantity> {
    let mut q = vec![Quantity::Gradient, Quantity::Hessian, Quantity::Laplacian];
    q.extend(
        multi_index::up_to(req.dim, req.exact_order)
            .into_iter()
            .map(Quantity::Derivative),
    );
    q
}

/// The measurements of one variant across resolutions, coarsest first.
pub fn series_of<'m>(all: &'m [Measurement], v: &Variant) -> Vec<&'m Measurement> {
    all.iter().filter(|m| m.variant == *v).collect()
}

/// The rate of `q` in `region` for one variant: slope of log RMS error against log h.
pub fn rate(series: &[&Measurement], region: Region, q: Quantity) -> Option<f64> {
    let pts: Vec<(f64, f64)> = series
        .iter()
        .filter_map(|m| m.stat(region, q).and_then(Stat::rms).map(|e| (m.h, e)))
        .collect();
    fit_slope(&pts)
}

/// Indices (into `points`) of the Pareto-optimal ones: no other point is at most as slow and at
/// most as wrong and better in one.
pub fn pareto(points: &[(f64, f64)]) -> Vec<usize> {
    (0..points.len())
        .filter(|&i| {
            let (ti, ei) = points[i];
            !points.iter().any(|&(t, e)| t <= ti && e <= ei && (t < ti || e < ei))
        })
        .collect()
}

/// For each quantity, the labels on the Pareto front of the finest resolution: error is the
/// maximum over all targets, cost the total time per target; configurations with failed targets
/// are not candidates.
pub fn fronts(all: &[Measurement], quantities: &[Quantity]) -> BTreeMap<Quantity, Vec<usize>> {
    let finest = all.iter().map(|m| m.n).max().unwrap_or(0);
    quantities
        .iter()
        .map(|&q| {
            let idx: Vec<usize> = (0..all.len())
                .filter(|&i| all[i].n == finest && all[i].all_ok() && all[i].stat(Region::All, q).is_some())
                .collect();
            let pts: Vec<(f64, f64)> = idx
                .iter()
                .map(|&i| (all[i].total(), all[i].stat(Region::All, q).unwrap().max))
                .collect();
            (q, pareto(&pts).into_iter().map(|j| idx[j]).collect())
        })
        .collect()
}

/// The answer to one `--want`.
pub struct Answer<'m> {
    pub best: Option<&'m Measurement>,
    /// Why nothing met it, when nothing did.
    pub why: String,
}
