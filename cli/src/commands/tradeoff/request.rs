//! The flags of `ksph tradeoff` checked and turned into a [`Request`]: the scene, the kernels, the
//! configurations and the tolerances of `--want`.

use crate::failure::Failure;
use crate::flags::TradeoffArgs;
use crate::flags::checks::{Given, config_failure};
use crate::tradeoff_model::HChoice;
use crate::tradeoff_model::Request;
use crate::tradeoff_model::Variant;
use crate::tradeoff_model::Want;
use crate::tradeoff_model::fast_gauss_series;
use crate::tradeoff_model::parse_quantity;
use ksph::approximator::MAX_ORDER;
use ksph::scene::{Layout, TestFunction};
use ksph::{Backend, Config, Error, KernelKind, Method, Smoothing};

pub const DEFAULT_SUPPORT_OVER_DX: f64 = 4.0;

pub fn names<T: Copy>(all: &[T], name: impl Fn(T) -> &'static str) -> String {
    all.iter().map(|&t| name(t)).collect::<Vec<_>>().join(", ")
}

pub fn positive(flag: &str, v: f64) -> Result<f64, Failure> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Failure(format!("{flag} {v}: must be finite and > 0")))
    }
}

pub fn parse_request(args: &TradeoffArgs) -> Result<Request, Failure> {
    if !(1..=3).contains(&args.dim) {
        return Err(Failure(format!(
            "--dim {}: {}",
            args.dim,
            Error::Dimension { dim: args.dim }
        )));
    }
    let dim = args.dim;
    let layout = Layout::from_name(&args.layout).ok_or_else(|| {
        Failure(format!(
            "--layout {}: unknown layout; the layouts are {}",
            args.layout,
            names(&Layout::ALL, Layout::name)
        ))
    })?;
    let function = TestFunction::from_name(&args.function).ok_or_else(|| {
        Failure(format!(
            "--function {}: unknown test function; the functions are {}",
            args.function,
            names(&TestFunction::ALL, TestFunction::name)
        ))
    })?;
    let mut n = args.n.clone();
    if let Some(&bad) = n.iter().find(|&&c| c < 2) {
        return Err(Failure(format!("--n {bad}: each particle count must be at least 2")));
    }
    n.sort_unstable();
    n.dedup();
    let mut kernels = Vec::new();
    for name in &args.kernels {
        let k: KernelKind = name.parse().map_err(|e: Error| Failure(format!("--kernels: {e}")))?;
        if !kernels.contains(&k) {
            kernels.push(k);
        }
    }
    if args.max_order > MAX_ORDER {
        let e = Error::OrderTooHigh {
            order: args.max_order,
            max: MAX_ORDER,
        };
        return Err(Failure(format!("--max-order {}: {e}", args.max_order)));
    }
    let h = match (args.h_over_dx, args.support_over_dx, args.neighbours) {
        (Some(x), _, _) => HChoice::HOverDx(positive("--h-over-dx", x)?),
        (None, Some(s), _) => HChoice::SupportOverDx(positive("--support-over-dx", s)?),
        (None, None, Some(0)) => return Err(Failure("--neighbors 0: must be at least 1".into())),
        (None, None, Some(nb)) => HChoice::Adaptive(nb),
        (None, None, None) => HChoice::SupportOverDx(DEFAULT_SUPPORT_OVER_DX),
    };
    if args.repeat == 0 {
        return Err(Failure("--repeat 0: must be at least 1".into()));
    }
    if args.threads == Some(0) {
        return Err(Failure("--threads 0: must be at least 1".into()));
    }
    let mut wants = Vec::new();
    for text in &args.want {
        let bad = |why: &str| Failure(format!("--want {text}: {why}"));
        let (name, tol) = text
            .split_once('=')
            .ok_or_else(|| bad("expected NAME=TOL, e.g. f_x=1e-4"))?;
        let quantity = parse_quantity(name.trim(), dim).ok_or_else(|| {
            bad(&format!(
                "unknown quantity {:?} in {dim}-D (use f, f_x, f_xy, … with letters among {}, or gradient, \
                 laplacian, hessian)",
                name.trim(),
                &"xyz"[..dim]
            ))
        })?;
        let tolerance: f64 = tol
            .trim()
            .parse()
            .map_err(|_| bad(&format!("{:?} is not a number", tol.trim())))?;
        if !(tolerance.is_finite() && tolerance > 0.0) {
            return Err(bad("the tolerance must be finite and > 0"));
        }
        wants.push(Want {
            text: text.clone(),
            quantity,
            tolerance,
        });
    }
    let wanted_degree = wants.iter().map(|w| w.quantity.degree()).max().unwrap_or(0);
    let mut variants = Vec::new();
    let mut notes = Vec::new();
    for &kernel in &kernels {
        let smooth = kernel.smoothness().unwrap_or(u32::MAX);
        // Plain SPH differentiates the kernel: up to the Hessian, or what --want asks for.
        let plain = wanted_degree.max(2).min(smooth).min(MAX_ORDER);
        variants.push(Variant {
            kernel,
            method: Method::PlainSph,
            order: plain,
            fast_gauss: None,
        });
        let top = args.max_order.min(smooth);
        if top < args.max_order {
            notes.push(format!(
                "{kernel} is smooth to order {smooth}: orders {}..={} skipped",
                top + 1,
                args.max_order
            ));
        }
        for order in 0..=top {
            variants.push(Variant {
                kernel,
                method: Method::Corrected,
                order,
                fast_gauss: None,
            });
        }
    }
    let tolerances = fast_gauss_variants(args, dim, h, &mut variants, &mut notes)?;
    let exact_order = variants.iter().map(|v| v.order).max().unwrap_or(0);
    Ok(Request {
        dim,
        layout,
        function,
        n,
        kernels,
        tolerances,
        max_order: args.max_order,
        h,
        variants,
        notes,
        wants,
        exact_order,
    })
}

/// The flags of `ksph tradeoff` that the fast Gauss transform's refusals name.
fn given(args: &TradeoffArgs, tolerance: f64) -> Given {
    Given {
        kernel: format!("--kernels {}", KernelKind::GaussianUncut),
        neighbours: args.neighbours,
        fast_gauss: Some(tolerance),
        one_width: "give --support-over-dx S or --h-over-dx X",
        ..Given::default()
    }
}

/// `--fast-gauss`: its tolerances (checked, each once), with a variant per order the transform
/// serves and a note for the orders it does not.
pub fn fast_gauss_variants(
    args: &TradeoffArgs,
    dim: usize,
    h: HChoice,
    variants: &mut Vec<Variant>,
    notes: &mut Vec<String>,
) -> Result<Vec<f64>, Failure> {
    let mut tolerances = Vec::new();
    for &tolerance in &args.fast_gauss {
        let fast =
            Config::new(KernelKind::GaussianUncut, 0, Smoothing::Fixed(1.0)).backend(Backend::FastGauss { tolerance });
        fast.check().map_err(|e| config_failure(&given(args, tolerance), e))?;
        if !tolerances.contains(&tolerance) {
            tolerances.push(tolerance);
        }
    }
    if let (Some(&tolerance), HChoice::Adaptive(neighbours)) = (tolerances.first(), h) {
        let fast = Config::new(KernelKind::GaussianUncut, 0, Smoothing::Adaptive { neighbours })
            .backend(Backend::FastGauss { tolerance });
        fast.check().map_err(|e| config_failure(&given(args, tolerance), e))?;
    }
    for &tolerance in &tolerances {
        for order in 0..=args.max_order {
            if let Err(e) = ksph::fast_gauss::plan_for_order(tolerance, dim, order) {
                // A higher order needs moments of a higher degree, whose rounding is larger: the
                // orders above are not served either.
                notes.push(format!(
                    "{}: orders {order}..={} skipped ({e})",
                    fast_gauss_series(tolerance),
                    args.max_order
                ));
                break;
            }
            variants.push(Variant {
                kernel: KernelKind::GaussianUncut,
                method: Method::Corrected,
                order,
                fast_gauss: Some(tolerance),
            });
        }
    }
    Ok(tolerances)
}
