//! A real snapshot: PySPH's Taylor–Green vortex (`cli/tests/data/README.md` has the commands that
//! made the three files, `nx` = 20, 30, 40), read by `ksph approx` as a PySPH file. The
//! exact solution `u = −A cos 2πx sin 2πy`, `v = A sin 2πx cos 2πy`, `A = U e^{bt}`, gives the
//! vorticity `ω = v_x − u_y = 4πA cos 2πx cos 2πy` and the divergence `u_x + v_y = 0`.
//!
//! What is checked, per file:
//! - the CLI read what the file holds: its derivatives and its vector operators (`--vector
//!   vel=u,v --derivs gradient,divergence,curl`) are bit for bit those of the library on the
//!   file's arrays (positions, volumes `m/ρ`, PySPH's `h` as ksph's `h`) in the same periodic box;
//! - the vorticity and divergence from the file's velocities are within a bound at every ok
//!   target: ksph's weights `φ` reproduce degree-2 polynomials, so (docs/method.md §10) the error
//!   of `D^α` applied to the exact field is at most `Λ_α (√d R h)^{k+1}/(k+1)! · A (2π)^{k+1}`
//!   (`Λ_α = Σ_j |φ_{αj}|`, every third derivative of `u`, `v` bounded by `A (2π)³`), the
//!   simulation's own error `δu = u_file − u_exact` adds at most `Λ_α max_j |δu_j|`, and rounding
//!   at most `C ε/rcond · max|u| / H` (the reproduction bound of docs/method.md §3);
//! - on the exact velocities sampled at the same disordered particles the error converges with
//!   the resolution, at least at first order where §10 predicts second (`k + 1 − |α|` = 2) for
//!   bounded `Λ̂` — the margin allows the layouts' constants to differ.
//!
//! The measured errors are printed (`cargo test -p ksph-cli --test main real_snapshot -- --nocapture`)
//! and quoted in docs/formats.md. PySPH does not store its domain, so the periodic unit square is
//! given by the flags (`--periodic --box 0,0:1,1`): every target then has a whole neighbourhood,
//! and the errors at the faces are those inside (the "faces" figures are the targets within `R h`
//! of a face).

use crate::common::{EPS, c_reproduction};
use crate::util::*;
use ksph::{Approximator, Config, KernelKind, MultiIndex, ParticleSet, PeriodicBox, Smoothing, Vector, VectorColumn};
use std::f64::consts::PI;

const KERNEL: KernelKind = KernelKind::QuinticSpline;
const ORDER: u32 = 2;
const RE: f64 = 100.0;

fn data(nx: usize) -> String {
    format!("{}/tests/data/taylor_green_nx{nx}.hdf5", env!("CARGO_MANIFEST_DIR"))
}

/// The arrays of one file, read with the hdf5 crate (not through the CLI).
struct Snapshot {
    x: Vec<f64>,
    y: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    vol: Vec<f64>,
    h: Vec<f64>,
    t: f64,
}

impl Snapshot {
    fn read(nx: usize) -> Snapshot {
        let f = h5::open(data(nx));
        let a = |name: &str| {
            f.dataset(&format!("particles/fluid/arrays/{name}"))
                .unwrap()
                .read_raw::<f64>()
                .unwrap()
        };
        let (m, rho) = (a("m"), a("rho"));
        let t = f
            .group("solver_data")
            .unwrap()
            .attr("t")
            .unwrap()
            .read_scalar::<f64>()
            .unwrap();
        Snapshot {
            x: a("x"),
            y: a("y"),
            u: a("u"),
            v: a("v"),
            vol: m.iter().zip(&rho).map(|(m, r)| m / r).collect(),
            h: a("h"),
            t,
        }
    }

    fn amplitude(&self) -> f64 {
        (-8.0 * PI * PI / RE * self.t).exp()
    }

    fn exact(&self, i: usize) -> (f64, f64) {
        let a = self.amplitude();
        let (x, y) = (2.0 * PI * self.x[i], 2.0 * PI * self.y[i]);
        (-a * x.cos() * y.sin(), a * x.sin() * y.cos())
    }

    fn vorticity(&self, i: usize) -> f64 {
        4.0 * PI * self.amplitude() * (2.0 * PI * self.x[i]).cos() * (2.0 * PI * self.y[i]).cos()
    }

    fn coords(&self) -> Vec<f64> {
        self.x.iter().zip(&self.y).flat_map(|(&x, &y)| [x, y]).collect()
    }

    fn len(&self) -> usize {
        self.x.len()
    }
}

/// Root mean square.
fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|e| e * e).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// Errors of one file, relative to the vorticity's amplitude `4πA`.
struct Measured {
    nx: usize,
    t: f64,
    /// RMS over all ok targets and over those within `R h` of a face: vorticity from the file's velocities,
    /// divergence from them, vorticity from the exact velocities at the file's particles.
    omega: (f64, f64),
    divergence: (f64, f64),
    omega_exact_data: (f64, f64),
    /// RMS of the simulation's velocity error, relative to `A`.
    velocity_error: f64,
    /// The largest ratio of the vorticity error to its bound (how tight the bound is).
    worst_ratio: f64,
}

fn measure(nx: usize) -> Measured {
    let s = Snapshot::read(nx);
    let n = s.len();

    // The CLI on the file.
    let dir = Dir::new(&format!("tg{nx}"));
    let out = dir.path("o.h5");
    let run = ksph(&[
        "approx",
        "--particles",
        &data(nx),
        "--fields",
        "u,v",
        "--vector",
        "vel=u,v",
        "--derivs",
        "gradient,divergence,curl",
        "--periodic",
        "--box",
        "0,0:1,1",
        "--order",
        "2",
        "--kernel",
        "quintic-spline",
        "--out",
        &out,
    ]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let o = h5::open(&out);
    let col = |name: &str| o.dataset(&format!("fluid/{name}")).unwrap().read_raw::<f64>().unwrap();
    let (u_x, u_y, v_x, v_y) = (col("u_x"), col("u_y"), col("v_x"), col("v_y"));
    let (curl, div) = (col("vel_curl"), col("vel_divergence"));
    let status = o.dataset("fluid/status").unwrap().read_raw::<u8>().unwrap();
    assert_eq!(
        o.dataset("fluid/Coordinates").unwrap().read_raw::<f64>().unwrap(),
        s.coords()
    );

    // The library on the same arrays: the same numbers, bit for bit.
    let particles = ParticleSet::new(2, &s.coords())
        .unwrap()
        .with_volumes(s.vol.clone())
        .unwrap()
        .with_smoothing_lengths(s.h.clone())
        .unwrap()
        .with_periodic_box(PeriodicBox::new(&[0.0, 0.0], &[1.0, 1.0]).unwrap())
        .unwrap();
    let vel = Vector::new("vel", &[0, 1]);
    let operators = vec![VectorColumn::Divergence, VectorColumn::Curl(2)];
    let config = Config::new(KERNEL, ORDER, Smoothing::PerParticle).vectors(vec![vel.clone()], operators);
    let approx = Approximator::new(&particles, config).unwrap();
    let library = approx.evaluate(&s.coords(), &[&s.u, &s.v]).unwrap();
    let dx = MultiIndex([1, 0, 0]);
    let dy = MultiIndex([0, 1, 0]);
    for t in 0..n {
        assert_eq!(status[t] == 0, library.status(t).is_ok(), "target {t}");
        let get = |field, a| library.derivative(t, field, a).unwrap_or(f64::NAN);
        let operator = |c: VectorColumn| c.value(&library, 2, t, &vel).unwrap_or(f64::NAN);
        for (cli, lib) in [
            (u_x[t], get(0, dx)),
            (u_y[t], get(0, dy)),
            (v_x[t], get(1, dx)),
            (v_y[t], get(1, dy)),
            (curl[t], operator(VectorColumn::Curl(2))),
            (div[t], operator(VectorColumn::Divergence)),
        ] {
            assert!(
                cli.to_bits() == lib.to_bits(),
                "nx {nx}, target {t}: CLI {cli} vs library {lib}"
            );
        }
    }

    // The bound at every ok target.
    let stencils = approx.stencils_at_particles().unwrap();
    let rows = stencils.derivatives().to_vec();
    let row = |a: MultiIndex| rows.iter().position(|&r| r == a).unwrap();
    let (rx, ry) = (row(dx), row(dy));
    let amplitude = s.amplitude();
    let h = s.h.iter().copied().fold(0.0, f64::max);
    let reach = 2f64.sqrt() * KERNEL.support_radius() * h;
    // (√d R h)^{k+1}/(k+1)! · A (2π)^{k+1}
    let truncation = reach.powi(3) / 6.0 * amplitude * (2.0 * PI).powi(3);
    let du: Vec<f64> = (0..n).map(|i| s.u[i] - s.exact(i).0).collect();
    let dv: Vec<f64> = (0..n).map(|i| s.v[i] - s.exact(i).1).collect();
    let exact_u: Vec<f64> = (0..n).map(|i| s.exact(i).0).collect();
    let exact_v: Vec<f64> = (0..n).map(|i| s.exact(i).1).collect();
    let on_exact = approx.evaluate(&s.coords(), &[&exact_u, &exact_v]).unwrap();
    let max_u = s.u.iter().chain(&s.v).fold(0.0f64, |m, v| m.max(v.abs()));
    let m_unknowns = 6;

    let at_face = |i: usize| {
        let r = KERNEL.support_radius() * h;
        !(s.x[i] > r && s.x[i] < 1.0 - r && s.y[i] > r && s.y[i] < 1.0 - r)
    };
    let (mut w_all, mut w_in, mut d_all, mut d_in, mut e_all, mut e_in) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let scale = 4.0 * PI * amplitude;
    let mut ok = 0;
    let mut worst_ratio = 0.0f64;
    for t in 0..n {
        let Some((nb, w)) = stencils.weights(t) else {
            continue;
        };
        ok += 1;
        let k = nb.len();
        let lebesgue = |r: usize| w[r * k..(r + 1) * k].iter().map(|x| x.abs()).sum::<f64>();
        let (lx, ly) = (lebesgue(rx), lebesgue(ry));
        let max_nb = |d: &[f64]| nb.iter().map(|&j| d[j as usize].abs()).fold(0.0, f64::max);
        let rcond = library.rcond(t).unwrap();
        let rounding = c_reproduction(k, m_unknowns) * EPS / rcond * max_u / h;
        let (omega, divergence) = (curl[t], div[t]);
        let omega_bound = (lx + ly) * truncation + lx * max_nb(&dv) + ly * max_nb(&du) + 2.0 * rounding;
        let div_bound = (lx + ly) * truncation + lx * max_nb(&du) + ly * max_nb(&dv) + 2.0 * rounding;
        let err = omega - s.vorticity(t);
        assert!(
            err.abs() <= omega_bound,
            "nx {nx}, target {t}: vorticity error {err:e} > bound {omega_bound:e}"
        );
        worst_ratio = worst_ratio.max(err.abs() / omega_bound);
        assert!(
            divergence.abs() <= div_bound,
            "nx {nx}, target {t}: divergence {divergence:e} > bound {div_bound:e}"
        );
        let exact_err =
            on_exact.derivative(t, 1, dx).unwrap() - on_exact.derivative(t, 0, dy).unwrap() - s.vorticity(t);
        let exact_bound = (lx + ly) * truncation + 2.0 * rounding;
        assert!(
            exact_err.abs() <= exact_bound,
            "nx {nx}, target {t}: {exact_err:e} > {exact_bound:e}"
        );
        for (all, inside, e) in [
            (&mut w_all, &mut w_in, err),
            (&mut d_all, &mut d_in, divergence),
            (&mut e_all, &mut e_in, exact_err),
        ] {
            all.push(e / scale);
            if at_face(t) {
                inside.push(e / scale);
            }
        }
    }
    assert_eq!(ok, n, "nx {nx}: every target is ok on this layout");
    let velocity: Vec<f64> = du.iter().chain(&dv).map(|d| d / amplitude).collect();
    Measured {
        nx,
        t: s.t,
        omega: (rms(&w_all), rms(&w_in)),
        divergence: (rms(&d_all), rms(&d_in)),
        omega_exact_data: (rms(&e_all), rms(&e_in)),
        velocity_error: rms(&velocity),
        worst_ratio,
    }
}

#[test]
fn pysph_taylor_green_vorticity_and_divergence() {
    let measured: Vec<Measured> = [20, 30, 40].into_iter().map(measure).collect();
    eprintln!(
        "PySPH Taylor–Green, ksph order {ORDER}, {}, h from the file, periodic unit square; RMS errors relative to 4πA (all ok targets / within R h of a face)",
        KERNEL.name()
    );
    eprintln!(
        "nx   t        velocity err/A   ω from file          div from file        ω from exact u, v    max ω err/bound"
    );
    for m in &measured {
        eprintln!(
            "{:<4} {:.5}  {:.2e}         {:.2e} / {:.2e}    {:.2e} / {:.2e}    {:.2e} / {:.2e}    {:.1e}",
            m.nx,
            m.t,
            m.velocity_error,
            m.omega.0,
            m.omega.1,
            m.divergence.0,
            m.divergence.1,
            m.omega_exact_data.0,
            m.omega_exact_data.1,
            m.worst_ratio
        );
    }
    let rate = |e: fn(&Measured) -> f64| {
        let (a, b) = (&measured[0], &measured[2]);
        (e(a) / e(b)).ln() / (b.nx as f64 / a.nx as f64).ln()
    };
    let exact_rate = rate(|m| m.omega_exact_data.0);
    eprintln!(
        "observed rates nx 20 → 40 (all targets): ω from exact u, v {exact_rate:.2}; ω from file {:.2}; div from file {:.2}",
        rate(|m| m.omega.0),
        rate(|m| m.divergence.0)
    );
    assert!(
        exact_rate >= 1.0,
        "the approximation error on the exact field converges at rate {exact_rate:.2}, below first order"
    );
}
