//! Estimates the core clock from a chain of dependent multiplications, for the peak-FLOP/s
//! figure in the README: `cargo run --release -p ksph-studies --example clock`.
//!
//! Each `x *= y` must wait for the previous one, so the loop runs at one multiplication per
//! multiply latency: 4 cycles on recent Intel and AMD cores (Golden Cove, Zen 4). The clock is
//! then `4 · iterations / time`; the peak is `clock × FMA units × lanes × 2` flops per second.
use std::hint::black_box;

fn main() {
    let iterations: u64 = 400_000_000;
    let y = black_box(1.000_000_000_1f64);
    let mut x = black_box(1.0f64);
    let t = std::time::Instant::now();
    for _ in 0..iterations {
        x *= y;
    }
    let seconds = t.elapsed().as_secs_f64();
    black_box(x);
    let ghz = 4.0 * iterations as f64 / seconds / 1e9;
    println!("{ghz:.2} GHz (assuming a 4-cycle multiply latency)");
    println!(
        "peak with two 8-lane FMA units (AVX-512): {:.0} GFLOP/s per core",
        ghz * 2.0 * 8.0 * 2.0
    );
}
