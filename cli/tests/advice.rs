//! The advice on `h/Δx` (issue 22, docs/stability.md "Recommended h/Δx"): `ksph approx` below it
//! says so once on stderr, with the `h/Δx` found, the advised value and the advised `h`, before
//! the evaluation; at the advice it says nothing. The spacing is the particles' own (no volumes
//! are given here: the estimate must not need them).

use crate::util::*;

/// A 30 × 30 jittered lattice of the unit square (spacing 1/30) with a smooth field.
fn jittered() -> (String, f64) {
    let n = 30usize;
    let dx = 1.0 / n as f64;
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut rows = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let x = (i as f64 + 0.5 + 0.35 * (uniform() - 0.5)) * dx;
            let y = (j as f64 + 0.5 + 0.35 * (uniform() - 0.5)) * dx;
            rows.push(vec![x, y, (3.0 * x).sin() * (2.0 * y).cos()]);
        }
    }
    (csv_text(&["x", "y", "f"], &rows), dx)
}

fn run(h: &str) -> Run {
    let dir = Dir::new("advice");
    let (text, _) = jittered();
    let path = dir.write("p.csv", text);
    let targets = dir.write("t.csv", "x,y\n0.5,0.5\n");
    ksph(&[
        "approx",
        "--particles",
        &path,
        "--targets",
        &targets,
        "--order",
        "3",
        "--kernel",
        "wendland-c4",
        "--h",
        h,
    ])
}

#[test]
fn below_the_advice_warns_once_with_the_advised_h() {
    let (_, dx) = jittered();
    let r = run(&fmt(dx));
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let warnings: Vec<&str> = r.stderr.lines().filter(|l| l.contains("below the advised")).collect();
    assert_eq!(warnings.len(), 1, "{}", r.stderr);
    let w = warnings[0];
    assert!(w.starts_with("ksph: warning: h gives h/Δx = "), "{w}");
    assert!(w.contains("advised 2 for wendland-c4 at order 3 in 2-D"), "{w}");
    assert!(w.contains("docs/stability.md"), "{w}");
    // The advised h is 2 Δx, within the spacing estimate's 10 %.
    let advised: f64 = w
        .split("advised h ≥ ")
        .nth(1)
        .unwrap()
        .split(';')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((1.8 * dx..=2.2 * dx).contains(&advised), "{w}");
    // Before the evaluation's summary line.
    let summary = r.stderr.find("targets:").unwrap_or(r.stderr.len());
    assert!(r.stderr.find("below the advised").unwrap() < summary, "{}", r.stderr);
}

#[test]
fn at_the_advice_is_silent() {
    let (_, dx) = jittered();
    for h in [2.0 * dx, 3.0 * dx] {
        let r = run(&fmt(h));
        assert_eq!(r.code, Some(0), "{}", r.stderr);
        assert!(!r.stderr.contains("advised"), "h = {h}: {}", r.stderr);
    }
}
