//! `ksph tradeoff --out FILE.json`: every number as one JSON object.

use crate::flags::TradeoffArgs;
use crate::output::tradeoff::tables::sized_kernels;
use crate::tradeoff_model::HChoice;
use crate::tradeoff_model::Measured;
use crate::tradeoff_model::Measurement;
use crate::tradeoff_model::Region;
use crate::tradeoff_model::Request;
use crate::tradeoff_model::Stat;
use crate::tradeoff_model::sizing_radius;
use crate::tradeoff_model::stats::Answer;
use crate::tradeoff_model::stats::all_quantities;
use crate::tradeoff_model::stats::fronts;
use crate::tradeoff_model::stats::headline;
use crate::tradeoff_model::stats::rate;
use crate::tradeoff_model::stats::series_of;
use serde_json::{Map, Value, json};

pub fn stat_json(s: Option<&Stat>) -> Value {
    match s {
        Some(s) => json!({ "rms": s.rms(), "max": s.max(), "count": s.count }),
        None => Value::Null,
    }
}

pub fn json_report(req: &Request, args: &TradeoffArgs, all: &[Measurement], answers: &[(usize, Answer)]) -> Value {
    let quantities = all_quantities(req);
    let heads = headline(req.dim);
    let front = fronts(all, &heads);
    let smoothing = match req.h {
        HChoice::HOverDx(x) => json!({ "kind": "fixed", "h_over_dx": x }),
        HChoice::SupportOverDx(s) => json!({
            "kind": "fixed",
            "support_over_dx": s,
            "h_over_dx": sized_kernels(req).iter().map(|k| (k.name().to_string(), json!(s / sizing_radius(*k)))).collect::<Map<_, _>>(),
        }),
        HChoice::Adaptive(n) => json!({ "kind": "adaptive", "neighbors": n }),
    };
    let measurements: Vec<Value> = all
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let mut errors = Map::new();
            for region in Region::ALL {
                let per: Map<String, Value> = quantities
                    .iter()
                    .filter(|&&q| m.variant.has(q))
                    .map(|&q| (q.label(), stat_json(m.stat(region, q))))
                    .collect();
                errors.insert(region.name().into(), Value::Object(per));
            }
            let on_front: Vec<String> =
                front.iter().filter(|(_, idx)| idx.contains(&i)).map(|(q, _)| q.label()).collect();
            json!({
                "label": m.variant.label(),
                "kernel": m.variant.kernel.name(),
                "method": m.variant.method_name(),
                "order": m.variant.order,
                "backend": m.variant.backend_name(),
                "fast_gauss_tolerance": m.variant.fast_gauss,
                "n": m.n,
                "dx": m.dx,
                "h": m.h,
                "h_over_dx": m.h / m.dx,
                "neighbours": m.neighbours,
                "targets": Region::ALL.iter().map(|r| (r.name().to_string(), json!(m.targets[r]))).collect::<Map<_, _>>(),
                "failed": Region::ALL.iter().map(|r| (r.name().to_string(), json!(m.failed[r]))).collect::<Map<_, _>>(),
                "statuses": m.statuses.iter().map(|(s, &n)| (s.name().to_string(), json!(n))).collect::<Map<_, _>>(),
                "lambda": { "median": m.lambda.map(|l| l.0), "max": m.lambda.map(|l| l.1) },
                "time_us_per_target": { "search": m.phase(0), "assembly": m.phase(1), "apply": m.phase(2), "total": m.total() },
                "errors": errors,
                "pareto": on_front,
            })
        })
        .collect();
    let mut rates = Vec::new();
    for v in &req.variants {
        let s = series_of(all, v);
        for region in [Region::Interior, Region::Boundary, Region::All] {
            for &q in quantities.iter().filter(|&&q| v.has(q)) {
                rates.push(json!({
                    "label": v.label(), "kernel": v.kernel.name(), "order": v.order, "method": v.method_name(),
                    "backend": v.backend_name(), "fast_gauss_tolerance": v.fast_gauss,
                    "region": region.name(), "quantity": q.label(), "rate": rate(&s, region, q),
                }));
            }
        }
    }
    let wants: Vec<Value> = answers
        .iter()
        .map(|(w, a)| {
            let want = &req.wants[*w];
            match a.best {
                Some(m) => json!({
                    "want": want.text, "quantity": want.quantity.label(), "tolerance": want.tolerance, "met": true,
                    "label": m.variant.label(), "backend": m.variant.backend_name(),
                    "fast_gauss_tolerance": m.variant.fast_gauss,
                    "n": m.n, "max_error": m.stat(Region::All, want.quantity).map(|s| s.max),
                    "total_us_per_target": m.total(),
                }),
                None => json!({
                    "want": want.text, "quantity": want.quantity.label(), "tolerance": want.tolerance, "met": false, "why": a.why,
                }),
            }
        })
        .collect();
    json!({
        "scene": {
            "dim": req.dim, "layout": req.layout.name(), "function": req.function.name(), "seed": args.seed,
            "n": req.n, "kernels": req.kernels.iter().map(|k| k.name()).collect::<Vec<_>>(), "max_order": req.max_order,
            "fast_gauss": req.tolerances,
            "smoothing": smoothing, "threads": rayon::current_num_threads(), "repeat": args.repeat,
            "domain": "unit cube", "volumes": "1/N", "targets": "particles",
        },
        "measurements": measurements,
        "rates": rates,
        "want": wants,
    })
}
