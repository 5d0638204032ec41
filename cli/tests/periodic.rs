//! `ksph approx --periodic --box LO:HI` (docs/method.md §11): the output is the library's
//! evaluation in the periodic box, cell for cell (the command line is a thin layer), differs from
//! the open box's at the faces, treats a target outside the box as its image inside, and every
//! bad box or support is refused with one message naming the flag or the file's line.

use crate::util::*;
use ksph::scene::{self, Layout};
use ksph::{Approximator, Config, KernelKind, ParticleSet, PeriodicBox, Smoothing};

/// A jittered 12 × 12 lattice in the unit square with volumes Δx² and the periodic field
/// `f = sin 2πx cos 2πy`.
fn scene(dir: &Dir) -> (String, Vec<[f64; 3]>, Vec<f64>, f64) {
    let (pts, dx) = scene::layout(Layout::Jittered, 2, 144, 3);
    let f: Vec<f64> = pts
        .iter()
        .map(|p| (2.0 * std::f64::consts::PI * p[0]).sin() * (2.0 * std::f64::consts::PI * p[1]).cos())
        .collect();
    let rows: Vec<Vec<f64>> = pts.iter().zip(&f).map(|(p, v)| vec![p[0], p[1], dx * dx, *v]).collect();
    (dir.write("p.csv", csv_text(&["x", "y", "vol", "f"], &rows)), pts, f, dx)
}

fn library(pts: &[[f64; 3]], dx: f64, b: Option<PeriodicBox>) -> ParticleSet {
    let coords: Vec<f64> = pts.iter().flat_map(|p| [p[0], p[1]]).collect();
    let set = ParticleSet::new(2, &coords)
        .unwrap()
        .with_volumes(vec![dx * dx; pts.len()])
        .unwrap();
    match b {
        Some(b) => set.with_periodic_box(b).unwrap(),
        None => set,
    }
}

/// Every derivative cell of `table` is the library's number, bit for bit.
fn assert_same(table: &Table, eval: &ksph::Evaluation, what: &str) {
    let names = ["f", "f_x", "f_y", "f_xx", "f_xy", "f_yy"];
    for t in 0..eval.len() {
        assert_eq!(table.status(t), eval.status(t).name(), "{what} row {t}");
        for (i, name) in names.iter().enumerate() {
            let want = eval.get(t, 0, i).expect("ok");
            assert_eq!(table.num(t, name).to_bits(), want.to_bits(), "{what} row {t} {name}");
        }
    }
}

#[test]
fn the_output_is_the_librarys_periodic_evaluation() {
    let dir = Dir::new("periodic-output");
    let (p, pts, f, dx) = scene(&dir);
    let h = 1.6 * dx;
    let hs = fmt(h);
    let common = ["--particles", &p, "--kernel", "wendland-c4", "--h", &hs, "--order", "2"];
    let run = |extra: &[&str]| {
        let mut args = common.to_vec();
        args.extend_from_slice(extra);
        approx_ok(&args).0
    };
    let config = Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(h));
    let evaluate = |set: &ParticleSet| {
        Approximator::new(set, config.clone())
            .unwrap()
            .evaluate_at_particles(&[&f])
            .unwrap()
    };

    let periodic = run(&["--periodic", "--box", "0,0:1,1"]);
    let in_box = library(&pts, dx, Some(PeriodicBox::new(&[0.0, 0.0], &[1.0, 1.0]).unwrap()));
    assert_same(&periodic, &evaluate(&in_box), "--periodic");
    // `--periodic x,y` is every axis too; `--periodic x` a box open along y.
    assert_eq!(run(&["--periodic", "x,y", "--box", "0,0:1,1"]).rows, periodic.rows);
    let channel = run(&["--periodic", "x", "--box", "0,0:1,1"]);
    let open_y = library(
        &pts,
        dx,
        Some(PeriodicBox::with_open_axes(&[0.0, 0.0], &[Some(1.0), None]).unwrap()),
    );
    assert_same(&channel, &evaluate(&open_y), "--periodic x");

    // In the open box the rows of the targets near a face differ (their kernels are cut).
    let open = run(&[]);
    let face: Vec<usize> = (0..pts.len())
        .filter(|&t| pts[t][0] < dx || pts[t][0] > 1.0 - dx)
        .collect();
    assert!(!face.is_empty());
    for &t in &face {
        assert_ne!(open.rows[t], periodic.rows[t], "face row {t}");
    }

    // A target stands for its images: one a whole period out is the one inside, and its row
    // keeps the coordinates it was given.
    let t = dir.write("t.csv", "x,y\n0.25,0.5\n1.25,-1.5\n");
    let targets = run(&["--periodic", "--box", "0,0:1,1", "--targets", &t]);
    assert_eq!((targets.cell(1, "x"), targets.cell(1, "y")), ("1.25", "-1.5"));
    assert_eq!(targets.rows[0][2..], targets.rows[1][2..]);
}

#[test]
fn bad_boxes_and_supports_are_refused_by_name() {
    let dir = Dir::new("periodic-bad");
    let (p, pts, _, dx) = scene(&dir);
    let h = fmt(1.6 * dx);
    let reject = |extra: &[&str], needles: &[&str]| {
        let mut args = vec!["approx", "--particles", &p, "--kernel", "wendland-c4", "--order", "1"];
        if !extra.contains(&"--neighbors") {
            args.extend_from_slice(&["--h", &h]);
        }
        args.extend_from_slice(extra);
        assert_rejected(&ksph(&args), needles);
    };
    reject(
        &["--periodic"],
        &["--periodic needs the box", "--box LO:HI (e.g. --box 0,0:1,1)"],
    );
    reject(
        &["--periodic", "--box", "0,0,1,1"],
        &["--box 0,0,1,1: give the lower and upper corners as LO:HI"],
    );
    reject(
        &["--periodic", "--box", "0:1"],
        &["--box 0:1: the lower corner has 1 coordinate, but", "is 2-D (x, y)"],
    );
    reject(
        &["--periodic", "--box", "0,a:1,1"],
        &["--box 0,a:1,1: \"a\" in the lower corner is not a finite number"],
    );
    reject(
        &["--periodic", "--box", "0,1:1,1"],
        &["--box 0,1:1,1: the upper corner is not above the lower one along y"],
    );
    reject(
        &["--periodic", "--box", "-1,-1:1,inf"],
        &["\"inf\" in the upper corner is not a finite number"],
    );
    reject(
        &["--periodic", "q", "--box", "0,0:1,1"],
        &["--periodic q: unknown axis \"q\""],
    );
    reject(
        &["--periodic", "x,z", "--box", "0,0:1,1"],
        &["--periodic x,z:", "is 2-D (axes x, y), it has no axis z"],
    );
    // A particle outside: the file, its line and the coordinate's column.
    let row = pts.iter().position(|q| q[1] > 0.5).unwrap();
    reject(
        &["--periodic", "--box", "0,0:1,0.5"],
        &[
            &format!(
                "line {}, column 2 (y): particle {row} has y = {}",
                row + 2,
                fmt(pts[row][1])
            ),
            "outside the periodic box [0, 0.5] along y (--box 0,0:1,0.5)",
        ],
    );
    // Supports above half the box: the flag that set h.
    assert_rejected(
        &ksph(&[
            "approx",
            "--particles",
            &p,
            "--kernel",
            "wendland-c4",
            "--order",
            "1",
            "--h",
            "0.3",
            "--periodic",
            "--box",
            "0,0:1,1",
        ]),
        &[
            "--h 0.3 --box 0,0:1,1: the smoothing length h = 0.3 gives a kernel support R·h = 0.6",
            "along x (L = 1)",
        ],
    );
    reject(
        // 130 of 144 particles: a disc of radius L/2 holds about π/4 of them, 113.
        &["--neighbors", "130", "--periodic", "--box", "0,0:1,1"],
        &["--neighbors 130 --box 0,0:1,1: the adaptive smoothing length of target 0 (130 neighbours)"],
    );
    // Per-particle h: the line and the h column of the widest.
    let mut text = String::from("x,y,h,f\n");
    for (j, q) in pts.iter().enumerate() {
        let hj = if j == 7 { 0.26 } else { 1.6 * dx };
        text += &format!("{},{},{},1\n", fmt(q[0]), fmt(q[1]), fmt(hj));
    }
    let ph = dir.write("ph.csv", text);
    assert_rejected(
        &ksph(&[
            "approx",
            "--particles",
            &ph,
            "--kernel",
            "wendland-c4",
            "--order",
            "1",
            "--periodic",
            "--box",
            "0,0:1,1",
        ]),
        &[
            "ph.csv, line 9, column 3 (h): the smoothing length of particle 7 h = 0.26",
            "(--box 0,0:1,1)",
        ],
    );
    // --box without --periodic is a usage error.
    let run = ksph(&[
        "approx",
        "--particles",
        &p,
        "--kernel",
        "wendland-c4",
        "--order",
        "1",
        "--h",
        &h,
        "--box",
        "0,0:1,1",
    ]);
    assert_eq!(run.code, Some(2), "{}", run.stderr);
    assert!(
        run.stderr.contains("--periodic") && run.stdout.is_empty(),
        "{}",
        run.stderr
    );
}
