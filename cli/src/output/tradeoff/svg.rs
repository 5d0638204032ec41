//! `ksph tradeoff --plot FILE.svg`: error against time with the Pareto front, error against h.

use crate::output::plot::{self, Marker, Panel, Series};
use crate::output::table::fixed;
use crate::output::tradeoff::tables::describe_h;
use crate::tradeoff_model::Measured;
use crate::tradeoff_model::Measurement;
use crate::tradeoff_model::Region;
use crate::tradeoff_model::Request;
use crate::tradeoff_model::Stat;
use crate::tradeoff_model::Variant;
use crate::tradeoff_model::fast_gauss_series;
use crate::tradeoff_model::stats::fronts;
use crate::tradeoff_model::stats::headline;
use crate::tradeoff_model::stats::rate;
use crate::tradeoff_model::stats::series_of;
use ksph::Method;
use ksph::request::Quantity;

/// Colour index of a variant: plain SPH first, then the orders (the fast-Gauss rows share the
/// colour of their order).
pub fn colour_index(v: &Variant) -> usize {
    match v.method {
        Method::PlainSph => 0,
        Method::Corrected => v.order as usize + 1,
        _ => 0,
    }
}

pub fn figure(req: &Request, all: &[Measurement]) -> Result<String, String> {
    let heads = headline(req.dim);
    let quantities: Vec<Quantity> = heads.iter().copied().filter(|&q| q != Quantity::Laplacian).collect();
    let finest = all.iter().map(|m| m.n).max().unwrap_or(0);
    // One marker per kernel, then one per fast-Gauss tolerance, so that each tolerance is a series
    // of its own.
    let marker_at = |i: usize| Marker::ALL[i % Marker::ALL.len()];
    let marker_of = |v: &Variant| match v.fast_gauss {
        Some(tol) => marker_at(req.kernels.len() + req.tolerances.iter().position(|&t| t == tol).unwrap_or(0)),
        None => marker_at(req.kernels.iter().position(|&x| x == v.kernel).unwrap_or(0)),
    };
    // The tolerances with rows (a plan may serve no order at one), with their marker's index.
    let served: Vec<(usize, f64)> = req
        .tolerances
        .iter()
        .copied()
        .enumerate()
        .filter(|&(_, t)| req.variants.iter().any(|v| v.fast_gauss == Some(t)))
        .collect();
    let front = fronts(all, &quantities);
    let mut top = Vec::new();
    for &q in &quantities {
        let mut series = Vec::new();
        for m in all.iter().filter(|m| m.n == finest) {
            if let Some(s) = m.stat(Region::All, q) {
                series.push(Series {
                    label: None,
                    colour: plot::colour(colour_index(&m.variant)),
                    points: vec![(m.total(), s.max)],
                    line: plot::Line::None,
                    marker: Some(marker_of(&m.variant)),
                    hollow: !m.all_ok(),
                });
            }
        }
        let mut pts: Vec<(f64, f64)> = front[&q]
            .iter()
            .map(|&i| (all[i].total(), all[i].stat(Region::All, q).unwrap().max))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        if !pts.is_empty() {
            series.push(Series {
                label: Some("Pareto front".into()),
                colour: plot::BLACK,
                points: plot::staircase(&pts),
                line: plot::Line::Dotted,
                marker: None,
                hollow: false,
            });
        }
        top.push(Panel {
            title: format!("(a) {}: max error vs time, N = {finest}", q.symbol()),
            x_label: "µs per target (search + assembly + apply)".into(),
            y_label: format!("max |error| of {}", q.symbol()),
            series,
            legend: plot::SeriesLabelPosition::UpperRight,
        });
    }
    let resolutions = all.iter().map(|m| m.n).collect::<std::collections::BTreeSet<_>>();
    let mut bottom = Vec::new();
    if resolutions.len() >= 2 {
        // A row per kernel's direct rows, then one per fast-Gauss tolerance.
        let rows = req
            .kernels
            .iter()
            .map(|&k| (k.name().to_string(), None))
            .chain(served.iter().map(|&(_, t)| (fast_gauss_series(t), Some(t))));
        for (name, backend) in rows {
            let mut row = Vec::new();
            for &q in &quantities {
                let mut series = Vec::new();
                for v in req
                    .variants
                    .iter()
                    .filter(|v| v.series_label() == name && v.fast_gauss == backend && v.has(q))
                {
                    let s = series_of(all, v);
                    for (region, line) in [
                        (Region::Interior, plot::Line::Solid),
                        (Region::Boundary, plot::Line::Dashed),
                    ] {
                        let pts: Vec<(f64, f64)> = s
                            .iter()
                            .filter_map(|m| m.stat(region, q).and_then(Stat::rms).map(|e| (m.h, e)))
                            .collect();
                        let label = (region == Region::Interior).then(|| {
                            format!(
                                "{}: {} / {}",
                                v.order_label(),
                                fixed(rate(&s, Region::Interior, q), 1),
                                fixed(rate(&s, Region::Boundary, q), 1)
                            )
                        });
                        series.push(Series {
                            label,
                            colour: plot::colour(colour_index(v)),
                            points: pts,
                            line,
                            marker: Some(if region == Region::Interior {
                                Marker::Circle
                            } else {
                                Marker::Cross
                            }),
                            hollow: false,
                        });
                    }
                }
                row.push(Panel {
                    title: format!("(b) {name}: {} RMS error vs h", q.symbol()),
                    x_label: "h".into(),
                    y_label: format!("RMS |error| of {}", q.symbol()),
                    series,
                    legend: plot::SeriesLabelPosition::LowerRight,
                });
            }
            bottom.push(row);
        }
    }
    let mut legend: Vec<(String, plot::Rgb, Option<Marker>)> = Vec::new();
    for (i, &k) in req.kernels.iter().enumerate() {
        legend.push((k.name().into(), plot::GREY, Some(marker_at(i))));
    }
    for &(i, t) in &served {
        legend.push((fast_gauss_series(t), plot::GREY, Some(marker_at(req.kernels.len() + i))));
    }
    let mut methods: Vec<(usize, String)> = req
        .variants
        .iter()
        .map(|v| (colour_index(v), v.order_label()))
        .collect();
    methods.sort();
    methods.dedup();
    for (c, label) in methods {
        legend.push((label, plot::colour(c), None));
    }
    legend.push(("(a) hollow: targets failed".into(), plot::GREY, None));
    let title = format!(
        "ksph tradeoff: {} on {} points in [0, 1]^{}, {}",
        req.function.name(),
        req.layout.name(),
        req.dim,
        describe_h(req)
    );
    let note = "(a) marker = kernel or fast-Gauss tolerance, colour = method, error = max over all targets; (b) solid, ● = \
                interior, dashed, × = boundary band; the panel legends give the fitted rates interior / boundary";
    plot::tradeoff_figure(&title, top, bottom, &legend, note)
}
