//! The text tables `ksph tradeoff` prints on stdout.

use crate::output::table::{Table, fixed, sci};
use crate::tradeoff_model::HChoice;
use crate::tradeoff_model::Measured;
use crate::tradeoff_model::Measurement;
use crate::tradeoff_model::Region;
use crate::tradeoff_model::Request;
use crate::tradeoff_model::Stat;
use crate::tradeoff_model::sizing_radius;
use crate::tradeoff_model::stats::headline;
use crate::tradeoff_model::stats::rate;
use crate::tradeoff_model::stats::series_of;
use ksph::{KernelKind, Status};
use std::io::Write;

pub fn describe_h(req: &Request) -> String {
    match req.h {
        HChoice::HOverDx(x) => format!("fixed h = {x}·Δx for every kernel"),
        HChoice::SupportOverDx(s) => {
            let per: Vec<String> = sized_kernels(req)
                .iter()
                .map(|k| format!("h/Δx = {:.3} {k}", s / sizing_radius(*k)))
                .collect();
            format!("fixed h with support radius R·h = {s}·Δx ({})", per.join(", "))
        }
        HChoice::Adaptive(n) => format!("adaptive h: each target's support holds its {n} nearest particles"),
    }
}

/// The kernels that get an h: `--kernels`, and gaussian-uncut for the fast-Gauss rows.
pub fn sized_kernels(req: &Request) -> Vec<KernelKind> {
    let mut kernels = req.kernels.clone();
    if !req.tolerances.is_empty() && !kernels.contains(&KernelKind::GaussianUncut) {
        kernels.push(KernelKind::GaussianUncut);
    }
    kernels
}

pub fn print_tables(req: &Request, all: &[Measurement], out: &mut dyn Write) -> std::io::Result<()> {
    let heads = headline(req.dim);
    for &n in &all.iter().map(|m| m.n).collect::<std::collections::BTreeSet<_>>() {
        let rows: Vec<&Measurement> = all.iter().filter(|m| m.n == n).collect();
        let first = rows[0];
        writeln!(
            out,
            "\nN = {n}, Δx = {}: {} interior targets, {} in the boundary band",
            sci(Some(first.dx)),
            first.targets[&Region::Interior],
            first.targets[&Region::Boundary]
        )?;
        let mut t = Table::new([
            "time (µs/target)",
            "h",
            "nbrs",
            "search",
            "assembly",
            "apply",
            "total",
            "failed",
            "Λ̂ med",
            "Λ̂ max",
        ]);
        for m in &rows {
            t.row([
                m.variant.label(),
                sci(Some(m.h)),
                fixed(Some(m.neighbours), 1),
                fixed(m.phase(0), 2),
                fixed(m.phase(1), 2),
                fixed(m.phase(2), 2),
                fixed(Some(m.total()), 2),
                format!("{}/{}", m.failed[&Region::Interior], m.failed[&Region::Boundary]),
                sci(m.lambda.map(|l| l.0)),
                sci(m.lambda.map(|l| l.1)),
            ]);
        }
        write!(out, "{}", t.render())?;
        for m in &rows {
            if let Some(list) = not_ok(m) {
                writeln!(out, "not ok: {}: {list}", m.variant.label())?;
            }
        }
        for region in [Region::Interior, Region::Boundary] {
            let mut header = vec![format!(
                "errors, {}",
                if region == Region::Interior {
                    "interior"
                } else {
                    "boundary band"
                }
            )];
            for q in &heads {
                header.push(format!("{} rms", q.symbol()));
                header.push(format!("{} max", q.symbol()));
            }
            let mut t = Table::new(header);
            for m in &rows {
                let mut cells = vec![m.variant.label()];
                for &q in &heads {
                    let s = m.stat(region, q);
                    cells.push(sci(s.and_then(Stat::rms)));
                    cells.push(sci(s.and_then(Stat::max)));
                }
                t.row(cells);
            }
            write!(out, "{}", t.render())?;
        }
    }
    let resolutions = all.iter().map(|m| m.n).collect::<std::collections::BTreeSet<_>>();
    if resolutions.len() >= 2 {
        writeln!(
            out,
            "\nobserved rates: slope of log RMS error against log h over N = {}",
            resolutions.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")
        )?;
        let mut header = vec!["rate".to_string()];
        for region in ["int", "bnd"] {
            for q in &heads {
                header.push(format!("{} {region}", q.symbol()));
            }
        }
        let mut t = Table::new(header);
        for v in &req.variants {
            let s = series_of(all, v);
            let mut cells = vec![v.label()];
            for region in [Region::Interior, Region::Boundary] {
                for &q in &heads {
                    cells.push(fixed(rate(&s, region, q), 2));
                }
            }
            t.row(cells);
        }
        write!(out, "{}", t.render())?;
    }
    Ok(())
}

/// `12 unstable_stencil, 3 ill_conditioned`: the statuses of the targets that are not ok, in
/// [`Status::ALL`] order; `None` when every target is ok.
pub fn not_ok(m: &Measurement) -> Option<String> {
    let parts: Vec<String> = m
        .statuses
        .iter()
        .filter(|&(s, &n)| !s.is_ok() && n > 0)
        .map(|(s, n)| format!("{n} {}", s.name()))
        .collect();
    (!parts.is_empty()).then(|| parts.join(", "))
}

/// The statuses other than ok, the CSV's status columns.
pub fn failure_statuses() -> impl Iterator<Item = Status> {
    Status::ALL.into_iter().filter(|s| !s.is_ok())
}
