//! `ksph approx --vector [NAME=]U,V[,W]` with the vector operators of `--derivs` (docs/method.md
//! §11): the columns are named and ordered as documented and hold the library's numbers bit for
//! bit, match the closed forms of 3-D periodic flows and converge at the method's order, an
//! overflowing divergence leaves a `non_finite` row with empty cells, and every bad vector is
//! refused with one message naming the flag.

use crate::common::flows::{self, Flow};
use crate::util::*;
use ksph::scene::{self, Layout};
use ksph::{Approximator, KernelKind, ParticleSet, Request, Smoothing, Vector};

/// A jittered lattice in 2-D or 3-D with volumes Δx² and fields `rho`, `u`, `v` (, `w`).
fn scene(dir: &Dir, dim: usize) -> (String, Vec<[f64; 3]>, Vec<Vec<f64>>, f64) {
    let (pts, dx) = scene::layout(Layout::Jittered, dim, if dim == 2 { 144 } else { 343 }, 5);
    let fields: Vec<Vec<f64>> = (0..=dim)
        .map(|i| {
            pts.iter()
                .map(|p| (1.0 + i as f64) * p[0] * p[1] + (p[(i + 1) % dim] * 3.0).sin() + p[2])
                .collect()
        })
        .collect();
    let names: Vec<&str> = ["x", "y", "z"][..dim]
        .iter()
        .copied()
        .chain(["vol", "rho", "u", "v", "w"][..dim + 2].iter().copied())
        .collect();
    let rows: Vec<Vec<f64>> = (0..pts.len())
        .map(|j| {
            let mut r: Vec<f64> = pts[j][..dim].to_vec();
            r.push(dx.powi(dim as i32));
            r.extend(fields.iter().map(|f| f[j]));
            r
        })
        .collect();
    (dir.write("p.csv", csv_text(&names, &rows)), pts, fields, dx)
}

#[test]
fn vector_columns_are_named_in_order_and_hold_the_librarys_numbers() {
    let dir = Dir::new("vector-columns");
    for dim in [2, 3] {
        let (p, pts, fields, dx) = scene(&dir, dim);
        let h = 1.6 * dx;
        let hs = fmt(h);
        let list = "value,divergence,curl,gradient-tensor,strain-rate";
        let components = if dim == 2 { "vel=u,v" } else { "vel=u,v,w" };
        let (table, _) = approx_ok(&[
            "--particles",
            &p,
            "--kernel",
            "wendland-c4",
            "--h",
            &hs,
            "--derivs",
            list,
            "--vector",
            components,
        ]);
        let axes = ["x", "y", "z"];
        let mut want: Vec<String> = axes[..dim].iter().map(|a| a.to_string()).collect();
        want.extend(["rho", "u", "v", "w"][..=dim].iter().map(|s| s.to_string()));
        want.push("vel_divergence".into());
        if dim == 2 {
            want.push("vel_curl".into());
        } else {
            want.extend(axes.iter().map(|a| format!("vel_curl_{a}")));
        }
        for i in 0..dim {
            for j in 0..dim {
                want.push(format!("vel_grad_{}{}", axes[i], axes[j]));
            }
        }
        for i in 0..dim {
            for j in i..dim {
                want.push(format!("vel_strain_{}{}", axes[i], axes[j]));
            }
        }
        want.extend(["rcond".to_string(), "lambda".to_string(), "status".to_string()]);
        assert_eq!(table.header, want, "{dim}-D");
        // The library's numbers.
        let coords: Vec<f64> = pts.iter().flat_map(|q| q[..dim].to_vec()).collect();
        let set = ParticleSet::new(dim, &coords)
            .unwrap()
            .with_volumes(vec![dx.powi(dim as i32); pts.len()])
            .unwrap();
        let vel = Vector::new("vel", &(1..=dim).collect::<Vec<_>>());
        let request: Request = list.parse().unwrap();
        let config = request
            .config_with_vectors(
                KernelKind::WendlandC4,
                None,
                Smoothing::Fixed(h),
                dim,
                vec![vel.clone()],
            )
            .unwrap();
        let refs: Vec<&[f64]> = fields.iter().map(Vec::as_slice).collect();
        let eval = Approximator::new(&set, config)
            .unwrap()
            .evaluate(&coords, &refs)
            .unwrap();
        let mut ok = 0;
        for t in 0..pts.len() {
            assert_eq!(table.status(t), eval.status(t).name());
            for c in request.vector_columns(dim).unwrap() {
                let cell = table.cell(t, &c.name("vel", dim));
                match c.value(&eval, dim, t, &vel) {
                    Some(v) => assert_eq!(cell, fmt(v), "{dim}-D row {t} {c:?}"),
                    None => assert_eq!(cell, "", "{dim}-D row {t} {c:?}"),
                }
            }
            ok += usize::from(eval.status(t).is_ok());
        }
        assert!(ok > pts.len() / 2);
        // The default name joins the components; the components get their own columns too.
        let (table, _) = approx_ok(&[
            "--particles",
            &p,
            "--kernel",
            "wendland-c4",
            "--h",
            &hs,
            "--derivs",
            "x,divergence",
            "--vector",
            components.trim_start_matches("vel="),
        ]);
        let name = if dim == 2 { "uv" } else { "uvw" };
        assert!(
            table.header.contains(&format!("{name}_divergence")),
            "{:?}",
            table.header
        );
        assert!(table.header.contains(&"u_x".to_string()) && table.header.contains(&"rho_x".to_string()));
    }
}

/// The largest error of each vector column of `ksph approx --periodic` on `flow` against its
/// closed form (tests/common/flows.rs, each column read by its documented name), on a lattice of
/// `side³` points in the flow's box at order `k`, `h = 2 Δx`, with the largest rounding bound of
/// the column over the rows; and `Δx`. The rounding bound of one term `∂u_i/∂x_j` is the
/// agreement bound of tests/vector.rs, `2 (n + 4M) ε κ₁ (max|u| + h max|∇u|)/h` (`κ₁ = 1/rcond`
/// from the output, `n` the lattice points within the support `4 Δx`, `max|u| ≤ Σ` amplitudes
/// `≤ 2`, `h max|∇u| ≤ 2h`).
fn closed_form_errors(dir: &Dir, flow: &Flow, side: usize, k: u32) -> (Vec<(String, f64, f64)>, f64) {
    let (unit, unit_dx) = scene::layout(Layout::Lattice, 3, side.pow(3), 0);
    let (pts, dx) = flow.scaled(&unit, unit_dx);
    let rows: Vec<Vec<f64>> = pts
        .iter()
        .map(|p| {
            let u = (flow.components)(p);
            vec![p[0], p[1], p[2], dx.powi(3), u[0], u[1], u[2]]
        })
        .collect();
    let file = dir.write(
        &format!("flow{side}.csv"),
        csv_text(&["x", "y", "z", "vol", "u", "v", "w"], &rows),
    );
    let s = fmt(flow.side);
    let (table, _) = approx_ok(&[
        "--particles",
        &file,
        "--order",
        &k.to_string(),
        "--kernel",
        "wendland-c6",
        "--h",
        &fmt(2.0 * dx),
        "--derivs",
        "divergence,curl,gradient-tensor,strain-rate",
        "--vector",
        "vel=u,v,w",
        "--periodic",
        "--box",
        &format!("0,0,0:{s},{s},{s}"),
    ]);
    let h = 2.0 * dx;
    // Lattice offsets within the support 2h = 4Δx (its edge included).
    let n = (-4i32..=4)
        .flat_map(|i| (-4i32..=4).flat_map(move |j| (-4i32..=4).map(move |l| i * i + j * j + l * l)))
        .filter(|&r2| r2 <= 16)
        .count();
    let m = (k as usize + 1) * (k as usize + 2) * (k as usize + 3) / 6;
    let term_rounding =
        |t: usize| 2.0 * (n + 4 * m) as f64 * f64::EPSILON / table.num(t, "rcond") * (2.0 + 2.0 * h) / h;
    let columns: Vec<String> = table.header.iter().filter(|c| c.starts_with("vel_")).cloned().collect();
    assert_eq!(columns.len(), 1 + 3 + 9 + 6, "{:?}", table.header);
    let errors = columns
        .iter()
        .map(|c| {
            let name = &c["vel_".len()..];
            let terms = flows::meaning(name, 3).len() as f64;
            let (mut worst, mut rounding) = (0.0f64, 0.0f64);
            for (t, x) in pts.iter().enumerate() {
                assert_eq!(table.status(t), "ok", "{} row {t}", flow.name);
                worst = worst.max((table.num(t, c) - flow.closed_form(name, x)).abs());
                rounding = rounding.max(terms * term_rounding(t));
            }
            (c.clone(), worst, rounding)
        })
        .collect();
    (errors, dx)
}

/// The 3-D vector columns of the command line against closed forms: the ABC flow (`∇ × u = u`)
/// and a Taylor–Green field in the periodic box `[0, 2π)³`, at order 2 on lattices of 10³ and
/// 14³ points. A first derivative from a stencil reproducing degree `k` is off by the Taylor
/// remainder of degree `k + 1` through weights of size `1/h`, `O(h^k)` at a fixed `h/Δx`
/// (docs/method.md §10), plus rounding. So every column's error `e₂` at the finer spacing must
/// be within `(e₁ + r₁) (Δx₂/Δx₁)^{k − 1} + r₂` (`e₁` the coarser error, `r` the rounding bounds
/// of [`closed_form_errors`]). The order asked is one below `k` because 10 to 14 points per period
/// are not yet asymptotic: the rates measured on 2026-12-23 are 1.52 to 1.91 wherever the error is
/// above rounding (errors 0.07 to 0.6 of the field's largest derivative at 10³), half an order
/// above the rate asked. A column that is wrong — a swapped axis, a sign, a missing term — fails:
/// its error stays of order one, a rate near 0.
#[test]
fn vector_columns_match_closed_forms_and_converge_at_order_k() {
    let dir = Dir::new("vector-closed-forms");
    let k = 2;
    let mut failures = vec![];
    for flow in [flows::abc(), flows::taylor_green_3d()] {
        let (coarse, dx1) = closed_form_errors(&dir, &flow, 10, k);
        let (fine, dx2) = closed_form_errors(&dir, &flow, 14, k);
        for ((name, e1, r1), (_, e2, r2)) in coarse.iter().zip(&fine) {
            let rate = (e1 / e2).ln() / (dx1 / dx2).ln();
            let allowed = (e1 + r1) * (dx2 / dx1).powf(f64::from(k) - 1.0) + r2;
            eprintln!(
                "{} {name}: {e1:.3e} -> {e2:.3e} (rounding {r2:.1e}), rate {rate:.2}",
                flow.name
            );
            if e2 > &allowed {
                failures.push(format!(
                    "{} {name}: error {e1:e} at Δx {dx1:.4}, {e2:e} at Δx {dx2:.4} (rate {rate:.2}), above {allowed:e}",
                    flow.name
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn an_overflowing_divergence_leaves_a_non_finite_row() {
    let dir = Dir::new("vector-overflow");
    let n = 9;
    let dx = 1.0 / (n - 1) as f64;
    let a = 0.9e308;
    let mut text = String::from("x,y,vol,u,v\n");
    for i in 0..n * n {
        let (x, y) = ((i % n) as f64 * dx, (i / n) as f64 * dx);
        text += &format!("{},{},{},{},{}\n", fmt(x), fmt(y), fmt(dx * dx), fmt(a * x), fmt(a * y));
    }
    let p = dir.write("p.csv", text);
    let h = fmt(1.6 * dx);
    let (table, stderr) = approx_ok(&[
        "--particles",
        &p,
        "--kernel",
        "wendland-c4",
        "--h",
        &h,
        "--derivs",
        "gradient,divergence",
        "--vector",
        "u,v",
    ]);
    for r in 0..table.rows.len() {
        assert_eq!(table.status(r), "non_finite", "row {r}");
        for name in ["u_x", "u_y", "v_x", "v_y", "uv_divergence"] {
            assert_eq!(table.cell(r, name), "", "row {r} {name}");
        }
        assert!(table.num(r, "rcond") > 0.0, "the rcond is kept");
    }
    assert!(stderr.contains(&format!("{} non_finite", n * n)), "{stderr}");
    // The curl does not overflow (v_x − u_y = 0).
    let (table, _) = approx_ok(&[
        "--particles",
        &p,
        "--kernel",
        "wendland-c4",
        "--h",
        &h,
        "--derivs",
        "curl",
        "--vector",
        "u,v",
    ]);
    assert!((0..table.rows.len()).all(|r| table.status(r) == "ok"));
}

#[test]
fn bad_vectors_are_refused_by_name() {
    let dir = Dir::new("vector-bad");
    let (p, ..) = scene(&dir, 2);
    let reject = |extra: &[&str], needles: &[&str]| {
        let mut args = vec!["approx", "--particles", &p, "--kernel", "wendland-c4", "--h", "0.15"];
        args.extend_from_slice(extra);
        assert_rejected(&ksph(&args), needles);
    };
    let derivs = ["--derivs", "divergence"];
    reject(
        &[&derivs[..], &["--vector", "u"]].concat(),
        &[
            "--vector u: 1 component, but",
            "is 2-D (x, y): give one column per axis",
        ],
    );
    reject(
        &[&derivs[..], &["--vector", "u,q"]].concat(),
        &[
            "--vector u,q:",
            "has no field column \"q\" for the component along y (its fields are \"rho\", \"u\", \"v\")",
        ],
    );
    reject(
        &[&derivs[..], &["--vector", "x,y"]].concat(),
        &["--vector x,y:", "no field column \"x\""],
    );
    reject(
        &[&derivs[..], &["--vector", "u,u"]].concat(),
        &["--vector u,u: the column \"u\" is the component along x and along y"],
    );
    reject(
        &[&derivs[..], &["--vector", "=u,v"]].concat(),
        &["--vector =u,v: the name before '=' is empty"],
    );
    reject(
        &[&derivs[..], &["--vector", "a=u,v", "--vector", "a=v,u"]].concat(),
        &["--vector a=v,u: a vector named \"a\" was given before"],
    );
    reject(
        &derivs,
        &[
            "--derivs divergence: divergence is an operator on vector fields",
            "--vector U,V[,W]",
        ],
    );
    reject(
        &["--derivs", "divergence,strain", "--vector", "u,v"],
        &["--derivs divergence,strain: unknown derivative name \"strain\""],
    );
    // A vector column named like another column.
    let pc = dir.write(
        "pc.csv",
        "x,y,u,v,vel_divergence\n0,0,1,2,3\n1,0,1,2,3\n0,1,1,2,3\n1,1,1,2,3\n",
    );
    assert_rejected(
        &ksph(&[
            "approx",
            "--particles",
            &pc,
            "--kernel",
            "wendland-c4",
            "--h",
            "1",
            "--derivs",
            "value,divergence",
            "--vector",
            "vel=u,v",
        ]),
        &["pc.csv, line 1: the output would have two columns named \"vel_divergence\""],
    );
    // The curl in 1-D.
    let p1 = dir.write("p1.csv", "x,u\n0,1\n0.1,2\n0.2,3\n0.3,4\n");
    assert_rejected(
        &ksph(&[
            "approx",
            "--particles",
            &p1,
            "--kernel",
            "wendland-c4",
            "--h",
            "0.15",
            "--derivs",
            "curl",
            "--vector",
            "u",
        ]),
        &["--derivs curl: the curl is not defined in 1-D"],
    );
}
