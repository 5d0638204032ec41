//! `Config::check` and `Error::parameter`: every refusal names the parameter it is about, and the
//! configuration alone is checked without particles, exactly as `Approximator::new` checks it.

use ksph::request::{Vector, VectorColumn};
use ksph::{
    Approximator, Backend, Config, Error, Fallback, KernelKind, Method, MultiIndex, Param, ParticleSet, PeriodicBox,
    Request, Smoothing, Support,
};

/// A 6 × 6 lattice on [0, 1]², volumes Δx².
fn lattice() -> (ParticleSet, Vec<f64>) {
    let n = 6;
    let dx = 1.0 / (n - 1) as f64;
    let coords: Vec<f64> = (0..n * n)
        .flat_map(|i| [(i % n) as f64 * dx, (i / n) as f64 * dx])
        .collect();
    let set = ParticleSet::new(2, &coords)
        .unwrap()
        .with_volumes(vec![dx * dx; n * n])
        .unwrap();
    (set, coords)
}

fn wendland(order: u32) -> Config {
    Config::new(KernelKind::WendlandC4, order, Smoothing::Fixed(0.5))
}

fn fast_gauss() -> Config {
    Config::new(KernelKind::GaussianUncut, 2, Smoothing::Fixed(0.5)).backend(Backend::FastGauss { tolerance: 1e-6 })
}

/// Configurations refused by `Config::check` alone, with the parameter each names.
fn bad_configs() -> Vec<(Param, Config)> {
    vec![
        (Param::Order, wendland(11)),
        (
            Param::Order,
            Config::new(KernelKind::CubicSpline, 3, Smoothing::Fixed(0.5)),
        ),
        (
            Param::SmoothingLength,
            Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(0.0)),
        ),
        (
            Param::SmoothingLength,
            Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(f64::NAN)),
        ),
        (Param::RcondMin, wendland(2).rcond_min(1.5)),
        (Param::RcondMin, wendland(2).rcond_min(-1e-3)),
        (Param::LambdaMax, wendland(2).lambda_max(0.0)),
        (Param::LambdaMax, wendland(2).lambda_max(f64::NAN)),
        (Param::FitRatioMax, wendland(2).fit_ratio_max(0.0)),
        (Param::FitRatioMax, wendland(2).fit_ratio_max(f64::NAN)),
        (
            Param::Support,
            wendland(2).support(Support::Adaptive {
                growth: 1.0,
                max_factor: 2.0,
            }),
        ),
        (
            Param::Support,
            wendland(2).support(Support::Adaptive {
                growth: 1.5,
                max_factor: 1.2,
            }),
        ),
        (
            Param::Vectors,
            wendland(2).vectors(vec![], vec![VectorColumn::Divergence]),
        ),
        (
            Param::Backend,
            fast_gauss().backend(Backend::FastGauss { tolerance: 1.0 }),
        ),
        (
            Param::Backend,
            fast_gauss().backend(Backend::FastGauss { tolerance: 0.0 }),
        ),
        (
            Param::Kernel,
            wendland(2).backend(Backend::FastGauss { tolerance: 1e-6 }),
        ),
        (
            Param::Kernel,
            Config::new(KernelKind::Gaussian, 2, Smoothing::Fixed(0.5)).backend(Backend::FastGauss { tolerance: 1e-6 }),
        ),
        (
            Param::Neighbours,
            Config::new(KernelKind::GaussianUncut, 2, Smoothing::Adaptive { neighbours: 20 })
                .backend(Backend::FastGauss { tolerance: 1e-6 }),
        ),
        (
            Param::SmoothingLengths,
            Config::new(KernelKind::GaussianUncut, 2, Smoothing::PerParticle)
                .backend(Backend::FastGauss { tolerance: 1e-6 }),
        ),
        (Param::Method, fast_gauss().method(Method::PlainSph)),
        (Param::Amplification, fast_gauss().amplification(true)),
        (Param::LambdaMax, fast_gauss().lambda_max(100.0)),
        (Param::FitRatioMax, fast_gauss().fit_ratio_max(2.0)),
        (Param::Refine, fast_gauss().refine(true)),
        (Param::Fallback, fast_gauss().fallback(Fallback::LowerOrder)),
        (Param::Support, fast_gauss().support(Support::adaptive())),
    ]
}

#[test]
fn config_check_refuses_without_particles_what_the_approximator_refuses() {
    let (particles, _) = lattice();
    for (param, config) in bad_configs() {
        let e = config.check().expect_err(&format!("{config:?} passes the check"));
        assert_eq!(e.parameter(), Some(param), "{e}");
        // Debug, not ==: a NaN in the error is not equal to itself.
        let built = Approximator::new(&particles, config).err();
        assert_eq!(format!("{built:?}"), format!("{:?}", Some(e)));
    }
}

/// Over a grid of configurations, good and bad: whatever `Config::check` refuses,
/// `Approximator::new` refuses with the same error; whatever it passes, `Approximator::new`
/// refuses only for what needs the particles or their dimension.
#[test]
fn config_check_agrees_with_the_approximator_over_a_grid() {
    let (particles, _) = lattice();
    let mut refused = 0;
    for kernel in [
        KernelKind::WendlandC2,
        KernelKind::CubicSpline,
        KernelKind::GaussianUncut,
    ] {
        for order in [0, 2, 3, 4, 11] {
            for smoothing in [
                Smoothing::Fixed(0.5),
                Smoothing::Fixed(-1.0),
                Smoothing::Adaptive { neighbours: 3 },
                Smoothing::Adaptive { neighbours: 30 },
                Smoothing::PerParticle,
            ] {
                for backend in [
                    Backend::Auto,
                    Backend::Reference,
                    Backend::FastGauss { tolerance: 1e-6 },
                    Backend::FastGauss { tolerance: 1e-15 },
                ] {
                    for option in 0..4 {
                        let mut config = Config::new(kernel, order, smoothing).backend(backend);
                        config = match option {
                            0 => config,
                            1 => config.rcond_min(2.0),
                            2 => config.fallback(Fallback::LowerOrder),
                            _ => config.derivatives(vec![MultiIndex::from_letters("xxx", 2).unwrap()]),
                        };
                        let checked = config.check();
                        let built = Approximator::new(&particles, config.clone()).err();
                        match checked {
                            Err(e) => {
                                refused += 1;
                                assert_eq!(format!("{built:?}"), format!("{:?}", Some(e)), "{config:?}");
                            }
                            Ok(()) => {
                                if let Some(e) = built {
                                    assert!(
                                        matches!(
                                            e,
                                            Error::MissingSmoothingLengths
                                                | Error::TooFewNeighboursRequested { .. }
                                                | Error::BadDerivative { .. }
                                                | Error::FastGaussOrder { .. }
                                        ),
                                        "{config:?} passes the check but the approximator refuses it: {e}"
                                    );
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    assert!(refused > 100, "only {refused} refusals");
}

#[test]
fn a_good_configuration_passes_the_check() {
    for config in [
        wendland(2),
        Config::new(KernelKind::Gaussian, 10, Smoothing::Fixed(0.5)).rcond_min(0.0),
        fast_gauss(),
        wendland(2).support(Support::adaptive()).lambda_max(f64::INFINITY),
        Config::new(KernelKind::WendlandC4, 2, Smoothing::Adaptive { neighbours: 1 }),
    ] {
        assert_eq!(config.check(), Ok(()), "{config:?}");
    }
}

/// Every `Param` is named by some bad configuration or input.
#[test]
fn every_parameter_is_named_by_some_error() {
    let (particles, coords) = lattice();
    let n = particles.len();
    let f = vec![1.0; n];
    let approx = |config: Config| Approximator::new(&particles, config).err().expect("refused");
    let evaluate = |targets: &[f64], fields: &[&[f64]]| {
        Approximator::new(&particles, wendland(2))
            .unwrap()
            .evaluate(targets, fields)
            .expect_err("refused")
    };
    let mut cases: Vec<(Param, Error)> = bad_configs()
        .into_iter()
        .map(|(p, c)| (p, c.check().unwrap_err()))
        .collect();
    let nan = f64::NAN;
    cases.extend([
        (Param::Kernel, "gauss".parse::<KernelKind>().unwrap_err()),
        (
            Param::Neighbours,
            approx(Config::new(
                KernelKind::WendlandC4,
                2,
                Smoothing::Adaptive { neighbours: 5 },
            )),
        ),
        (
            Param::Derivatives,
            approx(wendland(2).derivatives(vec![MultiIndex::from_letters("xxy", 2).unwrap()])),
        ),
        (Param::Derivatives, "speed".parse::<Request>().unwrap_err()),
        (
            Param::Derivatives,
            "xxx".parse::<Request>().unwrap().order_with(Some(2)).unwrap_err(),
        ),
        (
            Param::Vectors,
            approx(wendland(2).vectors(vec![Vector::new("u", &[0])], vec![])),
        ),
        (
            Param::Order,
            approx(fast_gauss().backend(Backend::FastGauss { tolerance: 1e-15 })),
        ),
        (Param::Positions, ParticleSet::new(2, &[0.0, nan]).unwrap_err()),
        (Param::Positions, ParticleSet::new(2, &[0.0, 1.0, 2.0]).unwrap_err()),
        (Param::Positions, ParticleSet::new(2, &[]).unwrap_err()),
        (Param::Positions, ParticleSet::new(4, &[0.0; 8]).unwrap_err()),
        (Param::Volumes, lattice().0.with_volumes(vec![1.0; n - 1]).unwrap_err()),
        (Param::Volumes, lattice().0.with_volumes(vec![-1.0; n]).unwrap_err()),
        (Param::Volumes, lattice().0.with_volumes(vec![nan; n]).unwrap_err()),
        (
            Param::SmoothingLengths,
            lattice().0.with_smoothing_lengths(vec![0.0; n]).unwrap_err(),
        ),
        (
            Param::SmoothingLengths,
            lattice().0.with_smoothing_lengths(vec![1.0; 2]).unwrap_err(),
        ),
        (
            Param::SmoothingLengths,
            lattice().0.with_smoothing_lengths(vec![nan; n]).unwrap_err(),
        ),
        (
            Param::SmoothingLengths,
            approx(Config::new(KernelKind::WendlandC4, 2, Smoothing::PerParticle)),
        ),
        (Param::Fields, evaluate(&coords, &[&f[1..]])),
        (Param::Fields, evaluate(&coords, &[&f, &vec![nan; n]])),
        (Param::Targets, evaluate(&[0.5, 0.5, 0.5], &[&f])),
        (Param::Targets, evaluate(&[0.5, nan], &[&f])),
        (
            Param::PeriodicBox,
            PeriodicBox::new(&[0.0, 0.0], &[1.0, 0.0]).unwrap_err(),
        ),
        (
            Param::PeriodicBox,
            lattice()
                .0
                .with_periodic_box(PeriodicBox::new(&[0.0, 0.0], &[0.5, 0.5]).unwrap())
                .unwrap_err(),
        ),
    ]);
    // A support wider than half the box names the smoothing length that makes it so.
    let boxed = lattice()
        .0
        .with_periodic_box(PeriodicBox::new(&[0.0, 0.0], &[1.2, 1.2]).unwrap())
        .unwrap();
    cases.push((
        Param::SmoothingLength,
        Approximator::new(&boxed, wendland(2)).err().unwrap(),
    ));
    let wide = lattice()
        .0
        .with_periodic_box(PeriodicBox::new(&[0.0, 0.0], &[10.0, 10.0]).unwrap())
        .unwrap();
    cases.push((
        Param::PeriodicBox,
        Approximator::new(&wide, fast_gauss()).err().unwrap(),
    ));
    for (param, e) in &cases {
        assert_eq!(e.parameter(), Some(*param), "{e:?}: {e}");
    }
    for param in Param::ALL {
        assert!(cases.iter().any(|(p, _)| *p == param), "no case names {param:?}");
    }
}

/// The library's refusals carry what the front ends used to add.
#[test]
fn fast_gauss_refusals_say_what_to_do() {
    let (particles, _) = lattice();
    let e = Approximator::new(
        &particles,
        fast_gauss().backend(Backend::FastGauss { tolerance: 1e-15 }),
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("lower the order or loosen the tolerance"), "{e}");
    let e = fast_gauss().refine(true).check().unwrap_err();
    assert_eq!(
        e.to_string(),
        "the fast Gauss transform does not support iterative refinement"
    );
}

/// The evaluation path is decided once, from the configuration.
#[test]
fn the_path_is_decided_by_the_configuration() {
    use ksph::Refinement;
    use ksph::approximator::Path;
    let (particles, _) = lattice();
    let path = |config: Config| Approximator::new(&particles, config).unwrap().path();
    let fused = if ksph::is_generated(2, 2) {
        Path::Pipeline { h: 0.5 }
    } else {
        Path::PerTarget
    };
    assert_eq!(path(wendland(2)), fused);
    assert_eq!(path(wendland(2).refine(Refinement::Compensated)), fused);
    assert_eq!(path(wendland(2).refine(Refinement::Data)), Path::PerTarget);
    assert_eq!(path(wendland(2).backend(Backend::Reference)), Path::PerTarget);
    assert_eq!(path(wendland(2).method(Method::PlainSph)), Path::PerTarget);
    assert_eq!(
        path(Config::new(
            KernelKind::WendlandC4,
            2,
            Smoothing::Adaptive { neighbours: 12 }
        )),
        Path::PerTarget
    );
    assert_eq!(
        path(fast_gauss()),
        Path::FastGauss {
            h: 0.5,
            tolerance: 1e-6
        }
    );
}
