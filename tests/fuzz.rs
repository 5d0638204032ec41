//! Fuzzing the public API without panics (issue 3), small enough for CI: arbitrary floats (NaN,
//! ±∞, subnormals, ±0, huge, tiny) as coordinates, volumes, smoothing lengths, field values,
//! targets and thresholds, and arbitrary orders, kernels, neighbour counts and derivative lists,
//! through `ParticleSet`, `Config`, `Approximator::new/evaluate/stencils`, `Stencils::apply`, and
//! `system::solve`/`system::stencil` on hand-built neighbourhoods.
//!
//! Every call must return: an `Ok` whose numbers are all finite (failed targets carry none), or a
//! typed `ksph::Error` whose conditions hold for the input and whose message names the culprit.
//! The long-running libFuzzer target of the same paths is `fuzz/` (docs/stability.md).

use ksph::approximator::MAX_ORDER;
use ksph::kernel::Kernel;
use ksph::multi_index::{self, MultiIndex};
use ksph::system::{self, Backend, Method, SystemSpec, Workspace};
use ksph::{Approximator, Config, Error, Evaluation, KernelKind, Neighbourhood, ParticleSet, Smoothing, Stencils};
use proptest::prelude::*;
use proptest::test_runner::TestRunner;

/// Floats that break code: special values, extremes, subnormals, and ordinary ones.
fn nasty() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -2.0..2.0f64,
        2 => prop_oneof![Just(0.0), Just(-0.0), Just(1.0), Just(0.5)],
        2 => prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
        2 => prop_oneof![Just(f64::MAX), Just(-f64::MAX), Just(1e300), Just(-1e300), Just(1e150)],
        2 => prop_oneof![Just(f64::MIN_POSITIVE), Just(5e-324), Just(-5e-324), Just(1e-300), Just(1e-150)],
        1 => (1u64..(1u64 << 52)).prop_map(f64::from_bits),
        2 => any::<f64>(),
    ]
}

/// Mostly sensible positive values (volumes, smoothing lengths) with nasty ones mixed in.
fn positive_or_nasty() -> impl Strategy<Value = f64> {
    prop_oneof![4 => 0.05..2.0f64, 1 => nasty()]
}

fn runner(cases: u32) -> TestRunner {
    TestRunner::new(crate::common::replay::proptest_config(file!(), cases, 1024))
}

fn first_bad(values: &[f64], ok: impl Fn(f64) -> bool) -> Option<(usize, f64)> {
    values.iter().copied().enumerate().find(|&(_, v)| !ok(v))
}

/// The message of `e` names the particle or target index and the value.
fn names(e: &Error, index: usize, value: f64) -> bool {
    let m = e.to_string();
    m.contains(&index.to_string()) && m.contains(&value.to_string())
}

/// A particle set from nasty input, checked against the rules `ParticleSet` documents.
fn build_particles(
    dim: usize,
    coords: &[f64],
    volumes: Option<Vec<f64>>,
    lengths: Option<Vec<f64>>,
) -> Result<Option<ParticleSet>, TestCaseError> {
    let p = ParticleSet::new(dim, coords);
    if !(1..=3).contains(&dim) {
        prop_assert_eq!(p.unwrap_err(), Error::Dimension { dim });
        return Ok(None);
    }
    if !coords.len().is_multiple_of(dim) {
        let e = p.unwrap_err();
        prop_assert!(
            matches!(e, Error::Length { .. }) && e.to_string().contains("coordinates"),
            "{e}"
        );
        return Ok(None);
    }
    if let Some((i, v)) = first_bad(coords, f64::is_finite) {
        let e = p.unwrap_err();
        let axis = format!("coordinate {}", ['x', 'y', 'z'][i % dim]);
        prop_assert!(
            matches!(&e, Error::NonFinite { what, item: "particle", index, .. } if *what == axis && *index == i / dim),
            "{e:?} for {v} at {i}"
        );
        prop_assert!(names(&e, i / dim, v), "{e}");
        return Ok(None);
    }
    if coords.is_empty() {
        prop_assert_eq!(p.unwrap_err(), Error::EmptyParticleSet);
        return Ok(None);
    }
    let mut p = p.map_err(|e| TestCaseError::fail(format!("rejected valid coordinates: {e}")))?;
    let n = p.len();
    for (what, values) in [("volume", volumes), ("smoothing length", lengths)] {
        let Some(values) = values else { continue };
        let r = if what == "volume" {
            p.with_volumes(values.clone())
        } else {
            p.with_smoothing_lengths(values.clone())
        };
        if values.len() != n {
            let e = r.unwrap_err();
            prop_assert!(
                matches!(e, Error::Length { expected, found, .. } if expected == n && found == values.len()),
                "{e}"
            );
            return Ok(None);
        }
        if let Some((i, v)) = first_bad(&values, |v| v.is_finite() && v > 0.0) {
            let e = r.unwrap_err();
            let typed = match &e {
                Error::NonFinite { index, .. } => !v.is_finite() && *index == i,
                Error::NonPositiveVolume { index, .. } => what == "volume" && v <= 0.0 && *index == i,
                Error::NonPositiveSmoothingLength { index, .. } => what != "volume" && v <= 0.0 && *index == i,
                _ => false,
            };
            prop_assert!(typed && names(&e, i, v), "{e:?} for {what} {v} at {i}");
            return Ok(None);
        }
        p = r.map_err(|e| TestCaseError::fail(format!("rejected valid {what}s: {e}")))?;
    }
    Ok(Some(p))
}

/// Every number an evaluation hands out is finite; failed targets hand out none.
fn check_evaluation(eval: &Evaluation, n_targets: usize, n_fields: usize) -> Result<(), TestCaseError> {
    prop_assert_eq!(eval.len(), n_targets);
    for t in 0..eval.len() {
        prop_assert!(
            eval.rcond(t).is_none_or(|r| r.is_finite() && r >= 0.0),
            "rcond {:?}",
            eval.rcond(t)
        );
        for f in 0..n_fields {
            match eval.row(t, f) {
                Some(row) => prop_assert!(eval.status(t).is_ok() && row.iter().all(|v| v.is_finite()), "{row:?}"),
                None => prop_assert!(!eval.status(t).is_ok()),
            }
        }
    }
    Ok(())
}

fn check_stencils(st: &Stencils) -> Result<(), TestCaseError> {
    for t in 0..st.len() {
        let o = st.outcome(t);
        prop_assert!(o.rcond.is_none_or(|r| r.is_finite() && r >= 0.0), "{o:?}");
        match st.weights(t) {
            Some((_, w)) => prop_assert!(o.status.is_ok() && w.iter().all(|v| v.is_finite())),
            None => prop_assert!(!o.status.is_ok()),
        }
    }
    Ok(())
}

/// Particle sets from arbitrary coordinates, volumes and smoothing lengths: built, or rejected
/// with the error and the index the rules say.
#[test]
fn particle_sets_from_arbitrary_floats() {
    let strategy = (
        0usize..5,
        proptest::collection::vec(nasty(), 0..24),
        proptest::option::of(proptest::collection::vec(positive_or_nasty(), 0..12)),
        proptest::option::of(proptest::collection::vec(positive_or_nasty(), 0..12)),
    );
    runner(512)
        .run(&strategy, |(dim, coords, volumes, lengths)| {
            build_particles(dim, &coords, volumes, lengths).map(|_| ())
        })
        .unwrap();
}

#[derive(Clone, Debug)]
struct Request {
    dim: usize,
    coords: Vec<f64>,
    lengths: Option<Vec<f64>>,
    kernel: KernelKind,
    order: u32,
    smoothing: Smoothing,
    method: Method,
    backend: Backend,
    rcond_min: f64,
    derivatives: Option<Vec<[u8; 3]>>,
    targets: Vec<f64>,
    field: Vec<f64>,
}

fn request() -> impl Strategy<Value = Request> {
    (1usize..=3, 1usize..14).prop_flat_map(|(dim, n)| {
        let finite_coord = prop_oneof![8 => -1.0..1.0f64, 1 => prop_oneof![Just(1e300), Just(-1e300), Just(5e-324), Just(f64::MAX), Just(-0.0)]];
        (
            proptest::collection::vec(finite_coord, dim * n),
            proptest::option::of(proptest::collection::vec(prop_oneof![4 => 0.05..1.5f64, 1 => prop_oneof![Just(f64::MIN_POSITIVE), Just(5e-324), Just(1e300), Just(f64::MAX)]], n)),
            proptest::sample::select(KernelKind::ALL.to_vec()),
            prop_oneof![12 => 0u32..3, 4 => 3u32..5, 1 => 5u32..13, 1 => Just(u32::MAX)],
            prop_oneof![
                6 => prop_oneof![6 => 0.1..1.5f64, 1 => nasty()].prop_map(Smoothing::Fixed),
                1 => Just(Smoothing::PerParticle),
                // Counts beyond the particle count, but not near usize::MAX: see
                // `adaptive_with_huge_neighbour_counts`.
                2 => (0usize..40).prop_map(|neighbours| Smoothing::Adaptive { neighbours }),
            ],
            prop_oneof![Just(Method::Corrected), Just(Method::PlainSph)],
            prop_oneof![Just(Backend::Auto), Just(Backend::Reference)],
            prop_oneof![8 => Just(1e-12), 4 => 0.0..1.0f64, 1 => nasty()],
            prop_oneof![3 => Just(None), 1 => proptest::collection::vec(proptest::array::uniform3(0u8..3), 0..5).prop_map(Some)],
            proptest::collection::vec(prop_oneof![20 => -1.5..1.5f64, 1 => nasty()], 0..(3 * dim + 1)),
            proptest::collection::vec(prop_oneof![40 => -10.0..10.0f64, 1 => nasty()], n),
        )
            .prop_map(
                move |(coords, lengths, kernel, order, smoothing, method, backend, rcond_min, derivatives, targets, field)| {
                    Request { dim, coords, lengths, kernel, order, smoothing, method, backend, rcond_min, derivatives, targets, field }
                },
            )
    })
}

/// Whether `Approximator::new` may reject `config` with `e`: the error's own condition holds.
fn justified(e: &Error, config: &Config, particles: &ParticleSet) -> bool {
    let dim = particles.dim();
    let m = multi_index::count(dim, config.order.min(MAX_ORDER));
    match e {
        Error::OrderTooHigh { order, max } => *order == config.order && config.order > *max,
        Error::OrderAboveSmoothness {
            kernel,
            order,
            smoothness,
        } => {
            *kernel == config.kernel.name()
                && *order == config.order
                && config.kernel.smoothness() == Some(*smoothness)
                && *order > *smoothness
        }
        Error::BadSmoothingLength { value } => {
            matches!(config.smoothing, Smoothing::Fixed(h) if h.to_bits() == value.to_bits() && !(h.is_finite() && h > 0.0))
        }
        Error::MissingSmoothingLengths => {
            config.smoothing == Smoothing::PerParticle && particles.smoothing_lengths().is_none()
        }
        Error::TooFewNeighboursRequested {
            requested, unknowns, ..
        } => {
            matches!(config.smoothing, Smoothing::Adaptive { neighbours } if neighbours == *requested)
                && requested < unknowns
                && (*unknowns == m || (config.method == Method::PlainSph && *unknowns == 1))
        }
        Error::BadThreshold { value } => {
            value.to_bits() == config.rcond_min.to_bits() && !(0.0..1.0).contains(&config.rcond_min)
        }
        Error::BadDerivative { name, .. } => config.derivatives.as_ref().is_some_and(|ds| {
            ds.iter().any(|a| {
                (a.0[dim..].iter().any(|&e| e > 0) || a.degree() > config.order) && name.contains(&a.letters())
            })
        }),
        _ => false,
    }
}

/// Configurations, targets and fields from arbitrary input, through `Approximator::new`,
/// `evaluate`, `stencils` and `Stencils::apply`.
#[test]
fn approximator_on_arbitrary_requests() {
    let ran = std::cell::Cell::new([0usize; 3]);
    let bump = |i: usize| {
        let mut r = ran.get();
        r[i] += 1;
        ran.set(r);
    };
    runner(384)
        .run(&request(), |r| {
            let Some(particles) = build_particles(r.dim, &r.coords, None, r.lengths.clone())? else {
                return Ok(());
            };
            let mut config = Config::new(r.kernel, r.order, r.smoothing)
                .method(r.method)
                .backend(r.backend)
                .rcond_min(r.rcond_min);
            if let Some(ds) = &r.derivatives {
                config = config.derivatives(ds.iter().map(|&e| MultiIndex(e)).collect());
            }
            let approx = match Approximator::new(&particles, config.clone()) {
                Ok(a) => a,
                Err(e) => {
                    prop_assert!(
                        justified(&e, &config, &particles),
                        "unjustified rejection {e:?} of {config:?}"
                    );
                    bump(0);
                    return Ok(());
                }
            };
            // Accepted: nothing that should have been rejected was.
            prop_assert!(config.order <= MAX_ORDER && (0.0..1.0).contains(&config.rcond_min));
            let field: &[f64] = &r.field;
            let eval = approx.evaluate(&r.targets, &[field]);
            let bad_target = r.targets.len() % r.dim != 0 || r.targets.iter().any(|v| !v.is_finite());
            let bad_field = r.field.iter().any(|v| !v.is_finite());
            match eval {
                Err(e) => {
                    prop_assert!(bad_target || bad_field, "unjustified {e:?}");
                    if let Error::NonFinite { index, value, .. } = &e {
                        prop_assert!(names(&e, *index, *value), "{e}");
                    }
                    bump(1);
                }
                Ok(eval) => {
                    prop_assert!(!bad_target && !bad_field);
                    check_evaluation(&eval, r.targets.len() / r.dim, 1)?;
                    let st = approx.stencils(&r.targets).expect("the targets were accepted");
                    check_stencils(&st)?;
                    let applied = st.apply(&[field]).expect("the field was accepted");
                    check_evaluation(&applied, r.targets.len() / r.dim, 1)?;
                    bump(2);
                }
            }
            Ok(())
        })
        .unwrap();
    let ran = ran.get();
    eprintln!(
        "approximator fuzz: {} configs rejected, {} inputs rejected, {} evaluated",
        ran[0], ran[1], ran[2]
    );
    assert!(ran.iter().all(|&c| c > 10), "each branch must be exercised: {ran:?}");
}

#[derive(Clone, Debug)]
struct HandBuilt {
    dim: usize,
    order: u32,
    kernel: KernelKind,
    method: Method,
    backend: Backend,
    rcond_min: f64,
    scale: f64,
    offsets: Vec<[f64; 3]>,
    h: Vec<f64>,
    volumes: Vec<f64>,
    values: Vec<f64>,
}

fn hand_built() -> impl Strategy<Value = HandBuilt> {
    (
        1usize..=3,
        0u32..=4,
        proptest::sample::select(KernelKind::ALL.to_vec()),
        0usize..30,
    )
        .prop_flat_map(|(dim, order, kernel, n)| {
            let coord = prop_oneof![60 => -2.5..2.5f64, 1 => nasty()];
            (
                prop_oneof![Just(Method::Corrected), Just(Method::PlainSph)],
                prop_oneof![Just(Backend::Auto), Just(Backend::Reference)],
                prop_oneof![6 => Just(1e-12), 1 => Just(0.0), 1 => nasty()],
                prop_oneof![6 => Just(1.0), 1 => nasty()],
                proptest::collection::vec(proptest::array::uniform3(coord), n),
                proptest::collection::vec(prop_oneof![40 => 0.5..1.5f64, 1 => nasty()], n),
                proptest::collection::vec(prop_oneof![40 => 0.01..1.0f64, 1 => nasty()], n),
                proptest::collection::vec(prop_oneof![20 => -1.0..1.0f64, 1 => nasty()], n),
            )
                .prop_map(
                    move |(method, backend, rcond_min, scale, offsets, h, volumes, values)| HandBuilt {
                        dim,
                        order,
                        kernel,
                        method,
                        backend,
                        rcond_min,
                        scale,
                        offsets,
                        h,
                        volumes,
                        values,
                    },
                )
        })
}

/// `system::solve` and `system::stencil` on consistent but otherwise arbitrary neighbourhoods
/// (NaN or infinite offsets, zero or negative volumes and smoothing lengths, any scale, any
/// threshold): an outcome, never a panic; finite numbers when ok, zeros otherwise.
#[test]
fn solve_on_arbitrary_neighbourhoods() {
    let statuses = std::cell::RefCell::new(std::collections::BTreeMap::new());
    runner(768)
        .run(&hand_built(), |b| {
            let order = b.order.min(b.kernel.smoothness().unwrap_or(4));
            let kernel = Kernel::new(b.kernel, b.dim, order).unwrap();
            let mut spec = SystemSpec::new(kernel, order);
            spec.method = b.method;
            spec.backend = b.backend;
            spec.rcond_min = b.rcond_min;
            let n = b.offsets.len();
            let nb = Neighbourhood {
                dim: b.dim,
                scale: b.scale,
                index: (0..n as u32).rev().collect(),
                offset: b.offsets.clone(),
                h: b.h.clone(),
                volume: b.volumes.clone(),
            };
            // Two fields: the arbitrary values and their negation scaled by 3.
            let other: Vec<f64> = b.values.iter().map(|v| -3.0 * v).collect();
            let mut out = vec![f64::NAN; 2 * spec.rows.len()];
            let mut ws = Workspace::default();
            let o = system::solve(&nb, &spec, &[&b.values, &other], &mut ws, &mut out);
            *statuses.borrow_mut().entry(o.status).or_insert(0usize) += 1;
            prop_assert!(out.iter().all(|v| v.is_finite()), "{o:?}: {out:?}");
            if !o.status.is_ok() {
                prop_assert!(out.iter().all(|&v| v == 0.0));
            }
            prop_assert!(o.rcond.is_none_or(|r| r.is_finite() && r >= 0.0), "{o:?}");
            let mut w = Vec::new();
            let o2 = system::stencil(&nb, &spec, &mut ws, &mut w);
            prop_assert_eq!(w.len(), spec.rows.len() * n);
            prop_assert!(w.iter().all(|v| v.is_finite()), "{o2:?}");
            if !o2.status.is_ok() {
                prop_assert!(w.iter().all(|&v| v == 0.0));
            }
            Ok(())
        })
        .unwrap();
    let statuses = statuses.into_inner();
    eprintln!("hand-built neighbourhoods: {statuses:?}");
    assert!(statuses.len() >= 3, "most statuses should occur: {statuses:?}");
}

/// An adaptive smoothing length asking for more neighbours than there are particles (up to
/// `usize::MAX`) takes them all.
#[test]
fn adaptive_with_huge_neighbour_counts() {
    let coords: Vec<f64> = (0..20).map(|i| i as f64 * 0.1).collect();
    let particles = ParticleSet::new(1, &coords).unwrap();
    let f: Vec<f64> = coords.iter().map(|x| 2.0 * x + 1.0).collect();
    // usize::MAX first: today it panics (debug) before the larger-than-memory requests abort.
    for neighbours in [1000, usize::MAX, usize::MAX - 1, 1 << 40] {
        let config = Config::new(KernelKind::Gaussian, 1, Smoothing::Adaptive { neighbours });
        let approx = Approximator::new(&particles, config).unwrap();
        let eval = approx.evaluate(&[0.55], &[&f]).unwrap();
        assert_eq!(eval.neighbour_count(0), 20, "neighbours = {neighbours}");
        let d = eval.row(0, 0).expect("ok");
        assert!((d[0] - 2.1).abs() < 1e-12 && (d[1] - 2.0).abs() < 1e-12, "{d:?}");
    }
}

/// Structurally inconsistent neighbourhoods (a dimension that is not the kernel's, vectors of
/// different lengths, particle indices beyond the fields) are misuse of a public struct with
/// public fields; `system::solve` should report them, not panic.
#[test]
fn inconsistent_neighbourhoods_are_reported_not_panics() {
    let kernel = Kernel::new(KernelKind::WendlandC4, 2, 2).unwrap();
    // Eight neighbours on a circle and the target: enough for the six unknowns of order 2.
    let n = 9;
    let good = Neighbourhood {
        dim: 2,
        scale: 1.0,
        index: (0..n as u32).collect(),
        offset: (0..n)
            .map(|j| {
                let a = j as f64 * 0.7;
                let r = if j == 0 { 0.0 } else { 0.5 + 0.1 * j as f64 };
                [r * a.cos(), r * a.sin(), 0.0]
            })
            .collect(),
        h: vec![1.0; n],
        volume: vec![0.1; n],
    };
    let field: Vec<f64> = (0..n).map(|j| j as f64).collect();
    let mut cases: Vec<(&str, Neighbourhood)> = Vec::new();
    let mut beyond = good.index.clone();
    beyond[3] = 70;
    cases.push((
        "index beyond the field",
        Neighbourhood {
            index: beyond,
            ..good.clone()
        },
    ));
    cases.push((
        "short offsets",
        Neighbourhood {
            offset: good.offset[..n - 1].to_vec(),
            ..good.clone()
        },
    ));
    cases.push((
        "short h",
        Neighbourhood {
            h: vec![1.0],
            ..good.clone()
        },
    ));
    cases.push((
        "short volumes",
        Neighbourhood {
            volume: vec![],
            ..good.clone()
        },
    ));
    cases.push(("dimension 0", Neighbourhood { dim: 0, ..good.clone() }));
    cases.push(("dimension 4", Neighbourhood { dim: 4, ..good.clone() }));
    let mut failures = Vec::new();
    // The well-formed one solves.
    let spec = SystemSpec::new(kernel.clone(), 2);
    let mut out = vec![0.0; spec.rows.len()];
    assert!(
        system::solve(&good, &spec, &[&field], &mut Workspace::default(), &mut out)
            .status
            .is_ok()
    );
    for backend in [Backend::Auto, Backend::Reference] {
        for (what, nb) in &cases {
            let mut spec = SystemSpec::new(kernel.clone(), 2);
            spec.backend = backend;
            let r = std::panic::catch_unwind(|| {
                let mut out = vec![0.0; spec.rows.len()];
                system::solve(nb, &spec, &[&field], &mut Workspace::default(), &mut out)
            });
            if r.is_err() {
                failures.push(format!("{backend:?}: {what}"));
            }
        }
    }
    assert!(failures.is_empty(), "panics: {failures:?}");
}

/// Found by `cargo fuzz run solve` (docs/stability.md): 37 neighbours on the target and one of
/// subnormal volume. The explicit inverse of `Â` comes out NaN; `f64::max` drops the NaN column
/// sums, so `‖Â⁻¹‖₁ = 0` and `rcond = 1/(‖Â‖₁ · 0) = +∞`, which passes any threshold.
#[test]
fn nan_inverse_is_not_infinitely_well_conditioned() {
    let n = 38;
    let mut offset = vec![[0.0; 3]; n];
    offset[0] = [0.354, 0.0, 0.0];
    let mut h = vec![0.01; n];
    h[0] = 0.304;
    let mut volume = vec![0.01; n];
    volume[0] = 4.4005010764e-312;
    let nb = Neighbourhood {
        dim: 1,
        scale: 1.0,
        index: (0..n as u32).rev().collect(),
        offset,
        h,
        volume,
    };
    let spec = SystemSpec::new(Kernel::new(KernelKind::WendlandC2, 1, 2).unwrap(), 2);
    let field = vec![1.0; n];
    for fields in [vec![], vec![field.as_slice()]] {
        let mut out = vec![0.0; fields.len() * spec.rows.len()];
        let o = system::solve(&nb, &spec, &fields, &mut Workspace::default(), &mut out);
        assert!(o.rcond.is_some_and(f64::is_finite), "{} fields: {o:?}", fields.len());
        assert_eq!(o.status, ksph::Status::IllConditioned, "{} fields: {o:?}", fields.len());
        let mut w = Vec::new();
        let o = system::stencil(&nb, &spec, &mut Workspace::default(), &mut w);
        assert!(o.rcond.is_some_and(f64::is_finite), "stencil: {o:?}");
    }
}
