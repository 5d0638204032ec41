//! What the accuracy helpers cost: `Approximator::evaluate` on Franke's function at Halton
//! points (as `studies/pipeline.rs`), with refinement and the lower-order fallback off and on,
//! interleaved in the same run so that machine noise hits both alike; medians of `--reps` runs.
//!
//! `cargo run --release -p ksph-studies --example helpers_cost -- [--dim 2] [--n 65536] [--order 2] [--hdx 1.3] [--kernel gaussian] [--reps 5]`

mod support;

use ksph::scene::{Layout, TestFunction, layout};
use ksph::{Approximator, Config, Fallback, KernelKind, ParticleSet, Smoothing};
use support::{arg, machine, quantile};

fn main() {
    let dim: usize = arg("--dim", 2);
    let n: usize = arg("--n", 65536);
    let k: u32 = arg("--order", 2);
    let hdx: f64 = arg("--hdx", 1.3);
    let kind: KernelKind = arg::<String>("--kernel", "gaussian".into()).parse().unwrap();
    let reps: usize = arg("--reps", 5);
    let (pts, dx) = layout(Layout::Halton, dim, n, 0);
    let coords: Vec<f64> = pts.iter().flat_map(|p| p[..dim].to_vec()).collect();
    let f: Vec<f64> = pts.iter().map(|p| TestFunction::Franke.value(p, dim)).collect();
    let particles = ParticleSet::new(dim, &coords)
        .unwrap()
        .with_volumes(vec![1.0 / pts.len() as f64; pts.len()])
        .unwrap();
    let base = Config::new(kind, k, Smoothing::Fixed(hdx * dx));
    let variants: [(&str, Config); 4] = [
        ("default", base.clone()),
        ("refine", base.clone().refine(true)),
        ("fallback", base.clone().fallback(Fallback::LowerOrder)),
        ("refine + fallback", base.refine(true).fallback(Fallback::LowerOrder)),
    ];
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); variants.len()];
    let mut notes = vec![String::new(); variants.len()];
    for _ in 0..reps {
        for (i, (_, config)) in variants.iter().enumerate() {
            let approx = Approximator::new(&particles, config.clone()).unwrap();
            let t0 = std::time::Instant::now();
            let eval = approx.evaluate(&coords, &[&f]).unwrap();
            times[i].push(t0.elapsed().as_secs_f64() / pts.len() as f64 * 1e6);
            let ok = eval.status_counts()[0].1;
            notes[i] = format!("{ok} ok, {} at a lower order", eval.lower_order_count());
        }
    }
    println!(
        "d={dim} N={} k={k} {kind} h/Δx={hdx}, {reps} interleaved runs; {}",
        pts.len(),
        machine()
    );
    println!("\n| variant | µs/target median | min | ratio to default (medians) | targets |");
    println!("|---|---|---|---|---|");
    let reference = quantile(&mut times[0].clone(), 0.5);
    for (i, (name, _)) in variants.iter().enumerate() {
        let med = quantile(&mut times[i], 0.5);
        let min = quantile(&mut times[i], 0.0);
        println!(
            "| {name} | {med:.3} | {min:.3} | {:.2} | {} |",
            med / reference,
            notes[i]
        );
    }
}
