//! Does `ok` mean right on a real snapshot at the default settings? PySPH's Taylor–Green vortex
//! (`tests/data/taylor_green_nx30.hdf5`, its own `h`, which is half the advised `h/Δx` for
//! Wendland C4 at order 3) on a 128² grid of the periodic unit square (issue 22): no target that
//! ksph calls `ok` may have a u error above 10 % of max|u| against the exact solution
//! (`tests/data/README.md`, `t` from the file's `/solver_data`), and the run must warn that `h` is
//! below the advice. The sweep over the trust options is `studies/taylor_green_trust.py`.

use crate::util::*;
use std::f64::consts::PI;

fn file() -> String {
    format!("{}/tests/data/taylor_green_nx30.hdf5", env!("CARGO_MANIFEST_DIR"))
}

/// The file's time.
fn time() -> f64 {
    h5::open(file())
        .group("solver_data")
        .unwrap()
        .attr("t")
        .unwrap()
        .read_scalar::<f64>()
        .unwrap()
}

#[test]
#[ignore = "issue 22, not met at today's defaults (Λ̂ on: 28 ok targets above 10 %, largest 33.8 %): \
            it needs the value's error-estimate threshold of docs/stability.md, \"The default status rule\""]
fn at_the_defaults_no_ok_target_has_a_u_error_above_ten_percent() {
    let args = [
        "approx",
        "--particles",
        &file(),
        "--fields",
        "u,v",
        "--order",
        "3",
        "--kernel",
        "wendland-c4",
        "--grid",
        "128x128",
        "--periodic",
        "--box",
        "0,0:1,1",
        "--vector",
        "vel=u,v",
        "--derivs",
        "value,curl",
    ];
    let run = ksph(&args);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert_eq!(run.stderr.matches("below the advised").count(), 1, "{}", run.stderr);
    let table = Table::parse(&run.stdout);
    assert_eq!(table.rows.len(), 128 * 128);
    let a = (-8.0 * PI * PI / 100.0 * time()).exp();
    let (mut ok, mut worst, mut over) = (0usize, 0.0f64, 0usize);
    for r in 0..table.rows.len() {
        if table.status(r) != "ok" {
            continue;
        }
        ok += 1;
        let (x, y) = (2.0 * PI * table.num(r, "x"), 2.0 * PI * table.num(r, "y"));
        let e = (table.num(r, "u") + a * x.cos() * y.sin()).abs() / a;
        worst = worst.max(e);
        over += usize::from(e > 0.1);
    }
    eprintln!("Taylor–Green nx30 at the defaults: {ok} of 16384 ok, largest u error {worst:.3} of max|u|");
    // Vacuous if nothing is ok: at least half the grid must be.
    assert!(ok >= 128 * 128 / 2, "only {ok} ok targets");
    assert_eq!(
        over, 0,
        "{over} ok targets with a u error above 10 % of max|u| (largest {worst:.3})"
    );
}
