//! The answer to `--want`: the cheapest configuration that met the tolerance, or why none did.

use crate::output::table::sci;
use crate::tradeoff_model::stats::Answer;
use crate::tradeoff_model::{Measured, Measurement, Region, Want};

/// The cheapest configuration without failed targets whose maximum error of `want`'s quantity is
/// within its tolerance (cost: time per target × targets), or why there is none.
pub fn answer<'m>(all: &'m [Measurement], want: &Want) -> Answer<'m> {
    let q = want.quantity;
    let cost = |m: &Measurement| m.total() * m.n as f64;
    let best = all
        .iter()
        .filter(|m| m.all_ok() && m.stat(Region::All, q).is_some_and(|s| s.max <= want.tolerance))
        .min_by(|a, b| cost(a).total_cmp(&cost(b)));
    let why = if best.is_some() {
        String::new()
    } else if !all.iter().any(|m| m.variant.has(q)) {
        format!(
            "no configuration computes {} (orders up to {})",
            q.label(),
            all.iter().map(|m| m.variant.order).max().unwrap_or(0)
        )
    } else {
        let closest = all
            .iter()
            .filter_map(|m| m.stat(Region::All, q).map(|s| (m, s.max)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match closest {
            Some((m, e)) => format!(
                "the smallest max error was {} ({} at N = {}{})",
                sci(Some(e)),
                m.variant.label(),
                m.n,
                if m.all_ok() {
                    String::new()
                } else {
                    format!(", {} failed targets", m.failed[&Region::All])
                }
            ),
            None => "no configuration had an ok target".into(),
        }
    };
    Answer { best, why }
}
