//! `ksph demo`, and `ksph` with no arguments (the same): Franke's function on 10⁴ Halton points
//! through plain and corrected SPH, a table of errors and timings on stdout.

use crate::util::ksph;

/// The table rows of the demo: method name → cells after the name.
fn demo_rows(stdout: &str) -> Vec<(String, Vec<String>)> {
    stdout
        .lines()
        .filter(|l| l.starts_with("plain SPH") || l.starts_with("corrected k="))
        .map(|l| {
            let (name, rest) = l.split_at(15);
            (
                name.trim().to_string(),
                rest.split_whitespace().map(str::to_string).collect(),
            )
        })
        .collect()
}

#[test]
fn demo_and_no_arguments_print_the_same_table() {
    let demo = ksph(&["demo"]);
    assert_eq!(demo.code, Some(0), "{}", demo.stderr);
    let bare = ksph(&[]);
    assert_eq!(bare.code, Some(0), "{}", bare.stderr);
    for s in [
        "N = 10000",
        "Halton",
        "gaussian",
        "h/Δx = 1.3",
        "rayon threads",
        "µs/target",
    ] {
        assert!(demo.stdout.contains(s), "{s:?} missing:\n{}", demo.stdout);
    }
    let rows = demo_rows(&demo.stdout);
    let names: Vec<&str> = rows.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["plain SPH", "corrected k=1", "corrected k=2", "corrected k=3"]);
    let num = |r: usize, c: usize| rows[r].1[c].parse::<f64>().unwrap();
    for (r, (_, cells)) in rows.iter().enumerate() {
        assert_eq!(cells.len(), 8, "{cells:?}");
        assert_eq!(cells[6], "0", "no failed target on Halton points");
        assert!(num(r, 7) > 0.0);
    }
    // Order 1 has no Hessian.
    assert_eq!((rows[1].1[4].as_str(), rows[1].1[5].as_str()), ("—", "—"));
    // Correction beats plain SPH, and the error of f falls with the order.
    assert!(
        num(1, 0) < num(0, 0) && num(2, 0) < num(1, 0) && num(3, 0) < num(2, 0),
        "{:?}",
        rows
    );
    assert!(num(2, 4) < num(0, 4), "Hessian: corrected order 2 beats plain SPH");
    // Everything but the timings is deterministic.
    let strip = |s: &str| {
        demo_rows(s)
            .into_iter()
            .map(|(n, mut c)| (n, c.drain(..7).collect::<Vec<_>>()))
            .collect::<Vec<_>>()
    };
    assert_eq!(strip(&bare.stdout), strip(&demo.stdout));
}
