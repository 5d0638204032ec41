//! `Request` (issue 5) through the library: a request keeps only its rows, and every kept
//! number is the full evaluation's, bit for bit (the same system, fewer rows of the solution),
//! on the fused pipeline, the per-target path and the stencils.

use ksph::scene::{Layout, TestFunction, layout};
use ksph::{Approximator, Column, Config, KernelKind, MultiIndex, ParticleSet, Request, Smoothing};

fn scene() -> (ParticleSet, Vec<f64>, Vec<f64>, f64) {
    let (pts, dx) = layout(Layout::Halton, 2, 900, 0);
    let coords: Vec<f64> = pts.iter().flat_map(|p| [p[0], p[1]]).collect();
    let particles = ParticleSet::new(2, &coords)
        .unwrap()
        .with_volumes(vec![dx * dx; pts.len()])
        .unwrap();
    let f = pts.iter().map(|p| TestFunction::Franke.value(p, 2)).collect();
    (particles, coords, f, dx)
}

fn letters(names: &[&str]) -> Vec<MultiIndex> {
    names.iter().map(|l| MultiIndex::from_letters(l, 2).unwrap()).collect()
}

#[test]
fn a_request_keeps_only_its_rows_with_the_full_evaluations_bits() {
    let (particles, coords, f, dx) = scene();
    let request: Request = "gradient,laplacian".parse().unwrap();
    for (kernel, smoothing) in [
        (KernelKind::Gaussian, Smoothing::Fixed(1.3 * dx)),
        (KernelKind::WendlandC4, Smoothing::Adaptive { neighbours: 14 }),
    ] {
        let config = request.config(kernel, None, smoothing, 2).unwrap();
        assert_eq!(config.order, 2);
        let part = Approximator::new(&particles, config).unwrap();
        let full = Approximator::new(&particles, Config::new(kernel, 2, smoothing)).unwrap();
        assert_eq!(part.derivatives(), letters(&["x", "y", "xx", "yy"]));
        let (pe, fe) = (
            part.evaluate(&coords, &[&f]).unwrap(),
            full.evaluate(&coords, &[&f]).unwrap(),
        );
        let mut ok = 0;
        for t in 0..pe.len() {
            assert_eq!(pe.status(t), fe.status(t));
            assert_eq!(pe.rcond(t).map(f64::to_bits), fe.rcond(t).map(f64::to_bits));
            for &a in pe.derivatives() {
                let (p, q) = (pe.derivative(t, 0, a), fe.derivative(t, 0, a));
                assert_eq!(p.map(f64::to_bits), q.map(f64::to_bits), "target {t} {a:?}");
            }
            assert_eq!(pe.value(t, 0), None, "the value was not kept");
            let lap = Column::Laplacian.value(&pe, 2, t, 0);
            let want = fe.row(t, 0).map(|r| r[3] + r[5]);
            assert_eq!(lap.map(f64::to_bits), want.map(f64::to_bits));
            ok += usize::from(lap.is_some());
        }
        assert!(ok > pe.len() / 2, "{kernel}: only {ok} targets ok");

        let (ps, fs) = (part.stencils(&coords).unwrap(), full.stencils(&coords).unwrap());
        assert_eq!(ps.stored_weights() * 6, fs.stored_weights() * 4);
        let kept = [1, 2, 3, 5];
        for t in 0..ps.len() {
            let (Some((pn, pw)), Some((fnb, fw))) = (ps.weights(t), fs.weights(t)) else {
                assert_eq!(ps.outcome(t), fs.outcome(t));
                continue;
            };
            assert_eq!(pn, fnb);
            let n = pn.len();
            for (i, &r) in kept.iter().enumerate() {
                let (a, b) = (&pw[i * n..(i + 1) * n], &fw[r * n..(r + 1) * n]);
                assert!(
                    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "target {t} row {r}"
                );
            }
        }
    }
}

#[test]
fn a_given_order_below_the_request_is_refused_and_a_higher_one_taken() {
    let (particles, _, _, dx) = scene();
    let request: Request = "xy".parse().unwrap();
    let smoothing = Smoothing::Fixed(1.5 * dx);
    let e = request.config(KernelKind::Gaussian, Some(1), smoothing, 2).unwrap_err();
    assert_eq!(e.to_string(), "order 1 is below the order 2 that xy needs");
    let config = request.config(KernelKind::Gaussian, Some(3), smoothing, 2).unwrap();
    let approx = Approximator::new(&particles, config).unwrap();
    assert_eq!(approx.spec().order, 3);
    assert_eq!(approx.spec().rows, [4]);
}

/// `Evaluation::into_values` is `get` as one array: the same bits where `get` has a number, NaN
/// exactly where it has none — at failed targets and above a lower `order_used`, both present.
#[test]
fn into_values_is_get_with_nan_where_there_is_no_number() {
    let (particles, coords, f, dx) = scene();
    let g: Vec<f64> = f.iter().map(|v| 2.0 * v - 1.0).collect();
    let config = Config::new(KernelKind::WendlandC2, 2, Smoothing::Fixed(0.9 * dx))
        .rcond_min(1e-3)
        .fallback(ksph::Fallback::LowerOrder);
    let approx = Approximator::new(&particles, config).unwrap();
    // The particles, and a few targets far outside the square, which fail.
    let mut targets = coords.clone();
    targets.extend_from_slice(&[5.0, 5.0, -3.0, 0.5]);
    let eval = approx.evaluate(&targets, &[&f, &g]).unwrap();
    let (t_n, f_n, w) = (eval.len(), eval.n_fields(), eval.derivatives().len());
    let mut want = Vec::with_capacity(t_n * f_n * w);
    let (mut failed, mut lowered) = (0, 0);
    for t in 0..t_n {
        failed += usize::from(!eval.status(t).is_ok());
        lowered += usize::from(eval.status(t).is_ok() && eval.order_used(t) < 2);
        for field in 0..f_n {
            for i in 0..w {
                want.push(eval.get(t, field, i));
            }
        }
    }
    assert!(
        failed > 0 && lowered > 0,
        "both kinds of missing numbers: {failed} failed, {lowered} lowered"
    );
    let got = eval.into_values();
    assert_eq!(got.len(), want.len());
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        match w {
            Some(v) => assert_eq!(g.to_bits(), v.to_bits(), "entry {k}"),
            None => assert!(g.is_nan(), "entry {k}: {g}"),
        }
    }
}
