//! `ksph tradeoff --out FILE.csv`: one row per configuration, scene and region.

use crate::output::tradeoff::tables::failure_statuses;
use crate::tradeoff_model::Measured;
use crate::tradeoff_model::Measurement;
use crate::tradeoff_model::Region;
use crate::tradeoff_model::Request;
use crate::tradeoff_model::Stat;
use crate::tradeoff_model::stats::all_quantities;
use std::io::Write;

pub fn write_csv(req: &Request, all: &[Measurement], out: impl Write) -> Result<(), csv::Error> {
    let quantities = all_quantities(req);
    let mut w = csv::Writer::from_writer(out);
    let mut header: Vec<String> = [
        "label",
        "kernel",
        "method",
        "order",
        "backend",
        "fast_gauss_tolerance",
        "n",
        "dx",
        "h",
        "h_over_dx",
        "neighbours",
        "targets",
        "interior",
        "boundary",
        "failed_interior",
        "failed_boundary",
        "search_us",
        "assembly_us",
        "apply_us",
        "total_us",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for q in &quantities {
        for region in Region::ALL {
            header.push(format!("{}_{}_rms", q.label(), region.name()));
            header.push(format!("{}_{}_max", q.label(), region.name()));
        }
    }
    header.extend(failure_statuses().map(|s| s.name().to_string()));
    header.extend(["lambda_median".to_string(), "lambda_max".to_string()]);
    w.write_record(&header)?;
    let num = |v: Option<f64>| {
        v.filter(|x| x.is_finite())
            .map(|x| ryu::Buffer::new().format_finite(x).to_string())
            .unwrap_or_default()
    };
    for m in all {
        let mut row = vec![
            m.variant.label(),
            m.variant.kernel.name().into(),
            m.variant.method_name().into(),
            m.variant.order.to_string(),
            m.variant.backend_name().into(),
            num(m.variant.fast_gauss),
            m.n.to_string(),
            num(Some(m.dx)),
            num(Some(m.h)),
            num(Some(m.h / m.dx)),
            num(Some(m.neighbours)),
            m.targets[&Region::All].to_string(),
            m.targets[&Region::Interior].to_string(),
            m.targets[&Region::Boundary].to_string(),
            m.failed[&Region::Interior].to_string(),
            m.failed[&Region::Boundary].to_string(),
            num(m.phase(0)),
            num(m.phase(1)),
            num(m.phase(2)),
            num(Some(m.total())),
        ];
        for &q in &quantities {
            for region in Region::ALL {
                let s = m.stat(region, q);
                row.push(num(s.and_then(Stat::rms)));
                row.push(num(s.and_then(Stat::max)));
            }
        }
        row.extend(failure_statuses().map(|s| m.statuses[&s].to_string()));
        row.push(num(m.lambda.map(|l| l.0)));
        row.push(num(m.lambda.map(|l| l.1)));
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}
