//! `ksph tradeoff`: what each choice costs and what it buys, measured on a scene like the user's.
//!
//! Users choose between plain SPH and orders 0..K, between kernels and smoothing lengths. This
//! runs a synthetic scene (a layout in the unit cube, a test function with exact derivatives of
//! every order) through each configuration and reports, per configuration, the time per target
//! split into neighbour search, assembly + solve and apply, and the RMS and maximum errors of the
//! value, the gradient, the Hessian and the Laplacian, separately for the interior and for the
//! boundary band (targets whose kernel support reaches outside the cube). With several
//! resolutions it fits the observed convergence rates; `--want` names the cheapest configuration
//! that met a tolerance; `--out` and `--plot` write the numbers and the two figures.
//!
//! Timing uses only the public API: search is [`Approximator::neighbourhood`] for every target
//! (in parallel, as the library does it), assembly + solve is [`Approximator::stencils`] minus the
//! search, apply is [`ksph::Stencils::apply`] for one field. The errors are those of the applied
//! stencils; the amplification indicator Λ̂ (median and max per configuration) is the stencils' own
//! (`Stencils::lambda`, computed with no threshold: reported, never judged), and every status is
//! counted.
//!
//! `--fast-gauss TOL,…` adds rows on the fast Gauss transform (`Backend::FastGauss`), which forms
//! no stencils: they are timed as one [`Approximator::evaluate`] of every target (the assembly +
//! solve column; no search, apply or Λ̂), their errors are the evaluation's.

use super::Failure;
use super::output::safe_file::{self, refuse_stdout};
use super::output::{Need, OutputFile};
use super::plot::{self, Marker, Panel, Series};
use super::progress::Progress;
use super::table::{Table, fixed, sci};
use clap::Args;
use ksph::approximator::MAX_ORDER;
use ksph::multi_index;
use ksph::request::Quantity;
use ksph::scene::{self, Layout, TestFunction};
use ksph::{
    Approximator, Backend, Config, Error, Evaluation, Kernel, KernelKind, Method, MultiIndex, Neighbourhood,
    ParticleSet, Status,
};
use ksph::{Smoothing, Stencils};
use rayon::prelude::*;
use serde_json::{Map, Value, json};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// The options of `ksph tradeoff`.
#[derive(Args, Debug)]
pub struct TradeoffArgs {
    /// Dimension of the scene, the unit cube [0, 1]^d: 1, 2 or 3.
    #[arg(long, value_name = "D", default_value_t = 2)]
    pub dim: usize,
    /// Particle layout: lattice, jittered, halton, random, clustered.
    #[arg(long, value_name = "NAME", default_value = "halton")]
    pub layout: String,
    /// Test function: franke, sine (a phase-shifted sine product), exp.
    #[arg(long, value_name = "NAME", default_value = "franke")]
    pub function: String,
    /// Particle counts, one scene each (comma-separated): a resolution sequence gives convergence
    /// rates. Lattices round each count to side^d.
    #[arg(long, value_name = "N,…", value_delimiter = ',', default_value = "2500,10000")]
    pub n: Vec<usize>,
    /// Kernels to compare (comma-separated).
    #[arg(
        long,
        value_name = "NAME,…",
        value_delimiter = ',',
        default_value = "gaussian,wendland-c4"
    )]
    pub kernels: Vec<String>,
    /// Corrected orders 0..=K are measured (each kernel up to its smoothness), with plain SPH.
    #[arg(long, value_name = "K", default_value_t = 3)]
    pub max_order: u32,
    /// Also measure the fast Gauss transform at these tolerances, each in (0, 1) (comma-separated):
    /// rows `gaussian-uncut fast-gauss TOL k=K` for every order up to --max-order that it serves,
    /// at the h gaussian gets, timed as one evaluation (no search, apply or Λ̂). Needs a fixed h.
    #[arg(long, value_name = "TOL,…", value_delimiter = ',', allow_hyphen_values = true)]
    pub fast_gauss: Vec<f64>,
    /// Fixed h = X·Δx for every kernel.
    #[arg(long, value_name = "X", allow_hyphen_values = true, conflicts_with_all = ["support_over_dx", "neighbours"])]
    pub h_over_dx: Option<f64>,
    /// Fixed h with the support radius R·h = S·Δx for each kernel (default S = 4; gaussian-uncut
    /// takes gaussian's R = 3).
    #[arg(long, value_name = "S", allow_hyphen_values = true, conflicts_with = "neighbours")]
    pub support_over_dx: Option<f64>,
    /// Adaptive h: each target's support takes its N nearest particles.
    #[arg(long = "neighbors", value_name = "N", visible_alias = "neighbours")]
    pub neighbours: Option<usize>,
    /// Seed of the jittered, random and clustered layouts.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Timed passes per configuration; each phase keeps its median.
    #[arg(long, value_name = "R", default_value_t = 1)]
    pub repeat: usize,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
    /// Write every number here: CSV (.csv) or JSON (.json). A file is replaced atomically (a
    /// symlink's target), a device or FIFO written through; `-` is refused (stdout has the tables).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Write the figures here as SVG: error against time per target with the Pareto front, and
    /// error against h (log-log) with the fitted rates. Written as --out is; `-` is refused.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// A tolerance on the maximum error over the whole scene, e.g. f_x=1e-4 (any derivative
    /// name f, f_x, f_xy, … or gradient, laplacian, hessian); prints the cheapest configuration
    /// that met it. Repeatable.
    #[arg(long, value_name = "NAME=TOL")]
    pub want: Vec<String>,
}

pub const AFTER_HELP: &str = "\
Targets are the particles; volumes are 1/N. Errors are absolute, over the targets that are ok; a
target that is not ok counts as failed. ∇f is the Euclidean norm of the gradient's error, H the
Frobenius norm of the Hessian's, Δf the Laplacian's absolute error. The boundary band holds the
targets closer to the boundary of the unit cube than their support radius R·h; the others are the
interior. Times are wall-clock microseconds per target with all worker threads.

gaussian-uncut is exp(-q²) like gaussian, cut only at 6.5h where it is below rounding: for
--support-over-dx and the boundary band it takes gaussian's R = 3, so that both get the same h.
--fast-gauss TOL,… adds rows `gaussian-uncut fast-gauss TOL k=K` (orders up to --max-order and 4
that the transform serves at TOL; the others are skipped with a note) at that same h. They form
no stencils: the time of one Approximator::evaluate of every target is their assembly column,
search and apply are —, Λ̂ is absent, nbrs counts the sources in the clusters used. The direct rows'
times are those of stencils + apply, several times an evaluation's (docs/performance.md), which
favours the fast-Gauss rows in the figure and in --want.

Λ̂ med and Λ̂ max are the median and the maximum over the targets of the amplification indicator
Λ̂ = max_α H^|α| Σ_j |φ_αj| of each target's stencil (docs/method.md §10), over the targets whose
weights were formed. Λ̂ is reported, not judged: no target is unstable_stencil here, so the errors
cover the same targets as without Λ̂ (ksph approx --lambda judges it, by default against 10^(m+1)
with m the order). Under each timing table, the configurations with targets that are not ok list
them by status; the CSV has one column per status (the statuses other than ok) and lambda_median,
lambda_max, the JSON keys statuses and lambda.

--want is met by a configuration whose maximum error over all targets is within the tolerance and
whose every target is ok; the cheapest is the one with the least total time (per-target time ×
targets), so that a coarser resolution that suffices wins.

Exit status: 0, or 1 when some --want was met by no configuration, 2 for bad input or usage.";

/// Targets per block: stencils are built, applied and dropped block by block, so that memory
/// stays bounded in 3-D at high order.
const BLOCK: usize = 4096;
/// Targets of the untimed warm-up run of each configuration.
const WARM_UP: usize = 512;
const DEFAULT_SUPPORT_OVER_DX: f64 = 4.0;

// ---------------------------------------------------------------------------------------------
// Quantities, regions, statistics

/// What an error is measured on: the quantities of `--derivs` ([`ksph::request::Quantity`]),
/// named here as the tables' columns (`f`, `f_xy`) and symbols (`∇f`).
trait Measured {
    /// The name of the JSON and CSV output and of `--want`: `f`, `f_x`, `gradient`, …
    fn label(self) -> String;
    /// The short name of the tables.
    fn symbol(self) -> String;
}

impl Measured for Quantity {
    fn label(self) -> String {
        match self {
            Quantity::Derivative(a) => a.column_name("f"),
            Quantity::Gradient => "gradient".into(),
            Quantity::Hessian => "hessian".into(),
            Quantity::Laplacian => "laplacian".into(),
            // `Quantity` may grow (it is non-exhaustive).
            other => format!("{other:?}").to_lowercase(),
        }
    }

    fn symbol(self) -> String {
        match self {
            Quantity::Derivative(a) => a.column_name("f"),
            Quantity::Gradient => "∇f".into(),
            Quantity::Hessian => "H".into(),
            Quantity::Laplacian => "Δf".into(),
            other => format!("{other:?}").to_lowercase(),
        }
    }
}

const VALUE: Quantity = Quantity::Derivative(MultiIndex::ZERO);

/// `--want`'s quantity: `f`, `f_xy`, `gradient`, `laplacian` or `hessian` (the spellings of the
/// output, so not `--derivs`' `value` or bare letters), with axes within the dimension.
fn parse_quantity(name: &str, dim: usize) -> Option<Quantity> {
    let spelled = matches!(name, "f" | "gradient" | "hessian" | "laplacian") || name.starts_with("f_");
    match name.parse::<Quantity>().ok().filter(|_| spelled)? {
        Quantity::Derivative(a) if a.0[dim..].iter().any(|&e| e > 0) => None,
        q => Some(q),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Region {
    Interior,
    Boundary,
    All,
}

impl Region {
    const ALL: [Region; 3] = [Region::Interior, Region::Boundary, Region::All];

    fn name(self) -> &'static str {
        match self {
            Region::Interior => "interior",
            Region::Boundary => "boundary",
            Region::All => "all",
        }
    }
}

/// RMS and maximum of absolute errors.
#[derive(Clone, Copy, Debug, Default)]
pub struct Stat {
    sum_sq: f64,
    max: f64,
    count: usize,
}

impl Stat {
    fn add(&mut self, e: f64) {
        self.sum_sq += e * e;
        self.max = self.max.max(e);
        self.count += 1;
    }

    fn rms(&self) -> Option<f64> {
        (self.count > 0).then(|| (self.sum_sq / self.count as f64).sqrt())
    }

    fn max(&self) -> Option<f64> {
        (self.count > 0).then_some(self.max)
    }
}

// ---------------------------------------------------------------------------------------------
// The request

/// One configuration: a kernel and a method with its order, on the direct path or on the fast
/// Gauss transform at a tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Variant {
    kernel: KernelKind,
    method: Method,
    order: u32,
    /// `Some(tolerance)`: `Backend::FastGauss` (kernel gaussian-uncut, corrected method).
    fast_gauss: Option<f64>,
}

impl Variant {
    fn label(&self) -> String {
        format!("{} {}", self.kernel, self.method_label())
    }

    /// `plain`, `k=2`, `fast-gauss 1e-8 k=2`.
    fn method_label(&self) -> String {
        match self.fast_gauss {
            Some(tol) => format!("fast-gauss {tol:e} {}", self.order_label()),
            None => self.order_label(),
        }
    }

    /// `plain` or `k=2`: what the colour of the figures says.
    fn order_label(&self) -> String {
        match self.method {
            Method::PlainSph => "plain".into(),
            Method::Corrected => format!("k={}", self.order),
            other => format!("{other:?}"),
        }
    }

    /// The figures' series: the kernel, or `gaussian-uncut fast-gauss 1e-8`.
    fn series_label(&self) -> String {
        match self.fast_gauss {
            Some(tol) => fast_gauss_series(tol),
            None => self.kernel.name().into(),
        }
    }

    fn backend_name(&self) -> &'static str {
        if self.fast_gauss.is_some() {
            "fast-gauss"
        } else {
            "direct"
        }
    }

    fn method_name(&self) -> &'static str {
        if self.method == Method::PlainSph {
            "plain"
        } else {
            "corrected"
        }
    }

    /// Whether it computes this quantity.
    fn has(&self, q: Quantity) -> bool {
        q.degree() <= self.order
    }
}

#[derive(Clone, Copy, Debug)]
enum HChoice {
    HOverDx(f64),
    SupportOverDx(f64),
    Adaptive(usize),
}

struct Want {
    text: String,
    quantity: Quantity,
    tolerance: f64,
}

impl Want {
    /// The tolerance as the user wrote it.
    fn tolerance_text(&self) -> &str {
        self.text.split_once('=').map_or("", |(_, t)| t.trim())
    }
}

/// `gaussian-uncut fast-gauss 1e-8`: the rows of one tolerance.
fn fast_gauss_series(tolerance: f64) -> String {
    format!("{} fast-gauss {tolerance:e}", KernelKind::GaussianUncut)
}

/// The radius `R` that sizes h (`--support-over-dx`: `R·h = S·Δx`) and the boundary band (`R·h`):
/// the kernel's support radius, but for gaussian-uncut that of gaussian, 3. Why: the uncut kernel
/// is the same `exp(−q²)`, and its 6.5 is where it falls below rounding, not a width; with 6.5 it
/// would get h = 0.6 Δx at the default S = 4, too few particles within its width for the corrected
/// systems, where gaussian gets 1.33 Δx. With 3, gaussian, gaussian-uncut and the fast-Gauss rows
/// share one h and one band, so that their rows differ only by the cut and by the backend.
fn sizing_radius(kernel: KernelKind) -> f64 {
    if kernel == KernelKind::GaussianUncut {
        KernelKind::Gaussian.support_radius()
    } else {
        kernel.support_radius()
    }
}

struct Request {
    dim: usize,
    layout: Layout,
    function: TestFunction,
    n: Vec<usize>,
    kernels: Vec<KernelKind>,
    /// `--fast-gauss`'s tolerances, each once, in the given order.
    tolerances: Vec<f64>,
    max_order: u32,
    h: HChoice,
    variants: Vec<Variant>,
    /// Notes about orders skipped for a kernel's smoothness.
    notes: Vec<String>,
    wants: Vec<Want>,
    /// The highest derivative order whose exact values are needed.
    exact_order: u32,
}

fn names<T: Copy>(all: &[T], name: impl Fn(T) -> &'static str) -> String {
    all.iter().map(|&t| name(t)).collect::<Vec<_>>().join(", ")
}

fn positive(flag: &str, v: f64) -> Result<f64, Failure> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Failure(format!("{flag} {v}: must be finite and > 0")))
    }
}

fn parse_request(args: &TradeoffArgs) -> Result<Request, Failure> {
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

/// `--fast-gauss`: its tolerances (checked, each once), with a variant per order the transform
/// serves and a note for the orders it does not.
fn fast_gauss_variants(
    args: &TradeoffArgs,
    dim: usize,
    h: HChoice,
    variants: &mut Vec<Variant>,
    notes: &mut Vec<String>,
) -> Result<Vec<f64>, Failure> {
    let mut tolerances = Vec::new();
    for &tolerance in &args.fast_gauss {
        ksph::fast_gauss::check_tolerance(tolerance).map_err(|e| Failure(format!("--fast-gauss: {e}")))?;
        if !tolerances.contains(&tolerance) {
            tolerances.push(tolerance);
        }
    }
    if let (Some(&tolerance), HChoice::Adaptive(n)) = (tolerances.first(), h) {
        let e = Error::FastGaussUnsupported {
            what: ksph::fast_gauss::ONE_WIDTH_ONLY,
        };
        return Err(Failure(format!(
            "--fast-gauss {tolerance:e} --neighbors {n}: {e}; give --support-over-dx S or --h-over-dx X"
        )));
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

// ---------------------------------------------------------------------------------------------
// The scene

struct Scene {
    dim: usize,
    dx: f64,
    points: Vec<[f64; 3]>,
    coords: Vec<f64>,
    particles: ParticleSet,
    f: Vec<f64>,
    /// `exact[i][t]`: derivative `derivatives[i]` at target `t`.
    derivatives: Vec<MultiIndex>,
    exact: Vec<Vec<f64>>,
    /// Distance of each target to the boundary of the unit cube.
    to_boundary: Vec<f64>,
}

impl Scene {
    fn new(req: &Request, n: usize, seed: u64) -> Result<Scene, Failure> {
        let dim = req.dim;
        let (points, dx) = scene::layout(req.layout, dim, n, seed);
        let count = points.len();
        let coords: Vec<f64> = points.iter().flat_map(|p| p[..dim].to_vec()).collect();
        let particles = ParticleSet::new(dim, &coords)
            .and_then(|p| p.with_volumes(vec![1.0 / count as f64; count]))
            .map_err(|e| Failure(e.to_string()))?;
        let f: Vec<f64> = points.iter().map(|p| req.function.value(p, dim)).collect();
        let derivatives = multi_index::up_to(dim, req.exact_order);
        let exact = derivatives
            .iter()
            .map(|&a| points.iter().map(|p| req.function.derivative(a, p, dim)).collect())
            .collect();
        let to_boundary = points
            .iter()
            .map(|p| p[..dim].iter().map(|&c| c.min(1.0 - c)).fold(f64::INFINITY, f64::min))
            .collect();
        Ok(Scene {
            dim,
            dx,
            points,
            coords,
            particles,
            f,
            derivatives,
            exact,
            to_boundary,
        })
    }

    fn len(&self) -> usize {
        self.points.len()
    }
}

// ---------------------------------------------------------------------------------------------
// Measuring

/// One configuration on one scene.
pub struct Measurement {
    variant: Variant,
    n: usize,
    dx: f64,
    /// The mean scaling length over the targets (the fixed h, or the mean adaptive one).
    h: f64,
    neighbours: f64,
    /// µs per target: search, assembly + solve, apply.
    times: [f64; 3],
    /// Targets per region (failed ones included) and failed targets per region.
    targets: BTreeMap<Region, usize>,
    failed: BTreeMap<Region, usize>,
    /// Targets per status, every status of [`Status::ALL`] present.
    statuses: BTreeMap<Status, usize>,
    /// Median and max of `Λ̂` over the targets that have one.
    lambda: Option<(f64, f64)>,
    errors: BTreeMap<(Region, Quantity), Stat>,
}

impl Measurement {
    fn new(variant: Variant, scene: &Scene) -> Measurement {
        Measurement {
            variant,
            n: scene.len(),
            dx: scene.dx,
            h: 0.0,
            neighbours: 0.0,
            times: [0.0; 3],
            targets: Region::ALL.iter().map(|&r| (r, 0)).collect(),
            failed: Region::ALL.iter().map(|&r| (r, 0)).collect(),
            statuses: Status::ALL.iter().map(|&s| (s, 0)).collect(),
            lambda: None,
            errors: BTreeMap::new(),
        }
    }

    fn total(&self) -> f64 {
        self.times.iter().sum()
    }

    /// The time of phase `i` (search, assembly + solve, apply); `None` for the phases a
    /// fast-Gauss row does not have apart (its evaluation is all in the assembly).
    fn phase(&self, i: usize) -> Option<f64> {
        (self.variant.fast_gauss.is_none() || i == 1).then_some(self.times[i])
    }

    fn stat(&self, region: Region, q: Quantity) -> Option<&Stat> {
        self.errors.get(&(region, q)).filter(|s| s.count > 0)
    }

    fn all_ok(&self) -> bool {
        self.failed[&Region::All] == 0
    }
}

fn smoothing_for(req: &Request, kernel: KernelKind, dx: f64) -> Smoothing {
    match req.h {
        HChoice::HOverDx(x) => Smoothing::Fixed(x * dx),
        HChoice::SupportOverDx(s) => Smoothing::Fixed(s * dx / sizing_radius(kernel)),
        HChoice::Adaptive(n) => Smoothing::Adaptive { neighbours: n },
    }
}

fn library_failure(flag: &str, e: Error) -> Failure {
    match e {
        Error::TooFewNeighboursRequested { requested, .. } => Failure(format!("--neighbors {requested}: {e}")),
        _ => Failure(format!("{flag}{e}")),
    }
}

/// Gathers every target's neighbourhood, in parallel chunks as the library does; returns the
/// total neighbour count (so that the work cannot be optimised away).
fn search(approx: &Approximator<'_>, points: &[[f64; 3]]) -> usize {
    points
        .par_chunks(256)
        .map_init(Neighbourhood::default, |nb, chunk| {
            chunk
                .iter()
                .map(|x| {
                    approx.neighbourhood(x, nb);
                    nb.len()
                })
                .sum::<usize>()
        })
        .sum()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Adds the errors of targets `offset..offset + eval.len()` of the scene.
fn accumulate(m: &mut Measurement, scene: &Scene, eval: &Evaluation, offset: usize, support: f64) {
    let dim = scene.dim;
    let kept = eval.derivatives();
    let index_of = |a: MultiIndex| {
        scene
            .derivatives
            .iter()
            .position(|&b| b == a)
            .expect("exact up to every order")
    };
    let exact_rows: Vec<usize> = kept.iter().map(|&a| index_of(a)).collect();
    let firsts = multi_index::of_degree(dim, 1);
    let seconds = multi_index::of_degree(dim, 2);
    let pos = |a: MultiIndex| kept.iter().position(|&b| b == a);
    let first_pos: Option<Vec<usize>> = firsts.iter().map(|&a| pos(a)).collect();
    let second_pos: Option<Vec<usize>> = seconds.iter().map(|&a| pos(a)).collect();
    let mut e = vec![0.0; kept.len()];
    for t in 0..eval.len() {
        let g = offset + t;
        let region = if scene.to_boundary[g] < support * eval.scale(t) {
            Region::Boundary
        } else {
            Region::Interior
        };
        for r in [region, Region::All] {
            *m.targets.entry(r).or_default() += 1;
        }
        let Some(row) = eval.row(t, 0) else {
            for r in [region, Region::All] {
                *m.failed.entry(r).or_default() += 1;
            }
            continue;
        };
        for (i, (&v, &x)) in row.iter().zip(&exact_rows).enumerate() {
            e[i] = v - scene.exact[x][g];
        }
        let mut add = |q: Quantity, v: f64| {
            for r in [region, Region::All] {
                m.errors.entry((r, q)).or_default().add(v);
            }
        };
        for (i, &a) in kept.iter().enumerate() {
            add(Quantity::Derivative(a), e[i].abs());
        }
        if let Some(p) = &first_pos {
            add(Quantity::Gradient, p.iter().map(|&i| e[i] * e[i]).sum::<f64>().sqrt());
        }
        if let Some(p) = &second_pos {
            // Frobenius norm of the symmetric Hessian: off-diagonal entries count twice.
            let frob: f64 = p
                .iter()
                .zip(&seconds)
                .map(|(&i, a)| {
                    if a.0.contains(&2) {
                        e[i] * e[i]
                    } else {
                        2.0 * e[i] * e[i]
                    }
                })
                .sum();
            add(Quantity::Hessian, frob.sqrt());
            let lap: f64 = p
                .iter()
                .zip(&seconds)
                .filter(|(_, a)| a.0.contains(&2))
                .map(|(&i, _)| e[i])
                .sum();
            add(Quantity::Laplacian, lap.abs());
        }
    }
}

fn measure(
    req: &Request,
    scene: &Scene,
    variant: Variant,
    repeat: usize,
    progress: &dyn Fn(usize),
) -> Result<Measurement, Failure> {
    if let Some(tolerance) = variant.fast_gauss {
        return measure_fast_gauss(req, scene, variant, tolerance, repeat, progress);
    }
    let smoothing = smoothing_for(req, variant.kernel, scene.dx);
    // Λ̂ is one of the figures the trade-off reports; it is not judged here (no threshold), so the
    // accuracy figures cover the same targets as without it. The stencils have their weights
    // anyway, so Λ̂ costs them one sum.
    let config = Config::new(variant.kernel, variant.order, smoothing)
        .method(variant.method)
        .lambda_max(f64::INFINITY);
    let approx = Approximator::new(&scene.particles, config).map_err(|e| library_failure("", e))?;
    let n = scene.len();
    let dim = scene.dim;
    let lib = |e: Error| Failure(e.to_string());
    let fields: [&[f64]; 1] = [&scene.f];
    // Untimed: starts the thread pool and faults the buffers in.
    let warm = WARM_UP.min(n);
    approx
        .stencils(&scene.coords[..warm * dim])
        .and_then(|s| s.apply(&fields))
        .map_err(lib)?;
    let mut m = Measurement::new(variant, scene);
    let mut lambdas = Vec::new();
    let mut passes: Vec<[f64; 3]> = Vec::with_capacity(repeat);
    let mut sum_h = 0.0;
    let mut sum_nb = 0usize;
    let mut checksum = 0usize;
    for pass in 0..repeat {
        let mut t = [0.0; 3];
        for start in (0..n).step_by(BLOCK) {
            let end = (start + BLOCK).min(n);
            let t0 = Instant::now();
            checksum = checksum.wrapping_add(search(&approx, &scene.points[start..end]));
            let t1 = Instant::now();
            let stencils: Stencils = approx.stencils(&scene.coords[start * dim..end * dim]).map_err(lib)?;
            let t2 = Instant::now();
            let eval = stencils.apply(&fields).map_err(lib)?;
            let t3 = Instant::now();
            if pass + 1 == repeat {
                lambdas.extend(
                    (0..stencils.len())
                        .filter_map(|i| stencils.lambda(i))
                        .filter(|l| l.is_finite()),
                );
                for i in 0..stencils.len() {
                    *m.statuses.entry(stencils.outcome(i).status).or_default() += 1;
                }
            }
            drop(stencils);
            let search_s = (t1 - t0).as_secs_f64();
            t[0] += search_s;
            t[1] += ((t2 - t1).as_secs_f64() - search_s).max(0.0);
            t[2] += (t3 - t2).as_secs_f64();
            if pass + 1 == repeat {
                for i in 0..eval.len() {
                    sum_h += eval.scale(i);
                    sum_nb += eval.neighbour_count(i);
                }
                accumulate(&mut m, scene, &eval, start, sizing_radius(variant.kernel));
            }
            progress(end - start);
        }
        passes.push(t.map(|s| s * 1e6 / n as f64));
    }
    std::hint::black_box(checksum);
    for (phase, time) in m.times.iter_mut().enumerate() {
        *time = median(passes.iter().map(|p| p[phase]).collect());
    }
    m.h = sum_h / n as f64;
    m.neighbours = sum_nb as f64 / n as f64;
    if !lambdas.is_empty() {
        let max = lambdas.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        m.lambda = Some((median(lambdas), max));
    }
    Ok(m)
}

/// A fast-Gauss row: no stencils on that backend, so one [`Approximator::evaluate`] of every
/// target (the transform of the particles' weights, then each target's moments and solve) is
/// timed whole, into the assembly + solve phase, and its derivatives give the errors. All targets
/// in one call, not in blocks as the stencils are: the transform is built once per evaluation,
/// and an evaluation holds only its values.
fn measure_fast_gauss(
    req: &Request,
    scene: &Scene,
    variant: Variant,
    tolerance: f64,
    repeat: usize,
    progress: &dyn Fn(usize),
) -> Result<Measurement, Failure> {
    let smoothing = smoothing_for(req, variant.kernel, scene.dx);
    let config = Config::new(variant.kernel, variant.order, smoothing).backend(Backend::FastGauss { tolerance });
    let approx = Approximator::new(&scene.particles, config)
        .map_err(|e| library_failure(&format!("--fast-gauss {tolerance:e}: "), e))?;
    let n = scene.len();
    let dim = scene.dim;
    let lib = |e: Error| Failure(e.to_string());
    let fields: [&[f64]; 1] = [&scene.f];
    // Untimed: starts the thread pool and faults the buffers in.
    let warm = WARM_UP.min(n);
    approx.evaluate(&scene.coords[..warm * dim], &fields).map_err(lib)?;
    let mut m = Measurement::new(variant, scene);
    let mut passes = Vec::with_capacity(repeat);
    let mut last = None;
    for _ in 0..repeat {
        let t0 = Instant::now();
        let eval = approx.evaluate(&scene.coords, &fields).map_err(lib)?;
        passes.push(t0.elapsed().as_secs_f64() * 1e6 / n as f64);
        progress(n);
        last = Some(eval);
    }
    let eval = last.expect("--repeat is at least 1");
    for t in 0..eval.len() {
        *m.statuses.entry(eval.status(t)).or_default() += 1;
    }
    accumulate(&mut m, scene, &eval, 0, sizing_radius(variant.kernel));
    m.times = [0.0, median(passes), 0.0];
    m.h = (0..n).map(|t| eval.scale(t)).sum::<f64>() / n as f64;
    m.neighbours = (0..n).map(|t| eval.neighbour_count(t) as f64).sum::<f64>() / n as f64;
    Ok(m)
}

// ---------------------------------------------------------------------------------------------
// Rates, Pareto fronts, recommendations

/// The least-squares slope of `log y` against `log x`; `None` with fewer than two usable points.
pub fn fit_slope(points: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|&(x, y)| (x.ln(), y.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// The quantities of the tables, plots and rates.
fn headline(dim: usize) -> Vec<Quantity> {
    if dim == 1 {
        // In 1-D the gradient is f_x and the Hessian and the Laplacian are f_xx.
        vec![VALUE, Quantity::Gradient, Quantity::Hessian]
    } else {
        vec![VALUE, Quantity::Gradient, Quantity::Hessian, Quantity::Laplacian]
    }
}

/// Every quantity that some measurement has, in a fixed order.
fn all_quantities(req: &Request) -> Vec<Quantity> {
    let mut q = vec![Quantity::Gradient, Quantity::Hessian, Quantity::Laplacian];
    q.extend(
        multi_index::up_to(req.dim, req.exact_order)
            .into_iter()
            .map(Quantity::Derivative),
    );
    q
}

/// The measurements of one variant across resolutions, coarsest first.
fn series_of<'m>(all: &'m [Measurement], v: &Variant) -> Vec<&'m Measurement> {
    all.iter().filter(|m| m.variant == *v).collect()
}

/// The rate of `q` in `region` for one variant: slope of log RMS error against log h.
fn rate(series: &[&Measurement], region: Region, q: Quantity) -> Option<f64> {
    let pts: Vec<(f64, f64)> = series
        .iter()
        .filter_map(|m| m.stat(region, q).and_then(Stat::rms).map(|e| (m.h, e)))
        .collect();
    fit_slope(&pts)
}

/// Indices (into `points`) of the Pareto-optimal ones: no other point is at most as slow and at
/// most as wrong and better in one.
pub fn pareto(points: &[(f64, f64)]) -> Vec<usize> {
    (0..points.len())
        .filter(|&i| {
            let (ti, ei) = points[i];
            !points.iter().any(|&(t, e)| t <= ti && e <= ei && (t < ti || e < ei))
        })
        .collect()
}

/// For each quantity, the labels on the Pareto front of the finest resolution: error is the
/// maximum over all targets, cost the total time per target; configurations with failed targets
/// are not candidates.
fn fronts(all: &[Measurement], quantities: &[Quantity]) -> BTreeMap<Quantity, Vec<usize>> {
    let finest = all.iter().map(|m| m.n).max().unwrap_or(0);
    quantities
        .iter()
        .map(|&q| {
            let idx: Vec<usize> = (0..all.len())
                .filter(|&i| all[i].n == finest && all[i].all_ok() && all[i].stat(Region::All, q).is_some())
                .collect();
            let pts: Vec<(f64, f64)> = idx
                .iter()
                .map(|&i| (all[i].total(), all[i].stat(Region::All, q).unwrap().max))
                .collect();
            (q, pareto(&pts).into_iter().map(|j| idx[j]).collect())
        })
        .collect()
}

struct Answer<'m> {
    best: Option<&'m Measurement>,
    /// Why nothing met it, when nothing did.
    why: String,
}

fn answer<'m>(all: &'m [Measurement], want: &Want) -> Answer<'m> {
    let q = want.quantity;
    let cost = |m: &Measurement| m.total() * m.n as f64;
    let best = all
        .iter()
        .filter(|m| m.all_ok() && m.stat(Region::All, q).is_some_and(|s| s.max <= want.tolerance))
        .min_by(|a, b| cost(a).total_cmp(&cost(b)));
    let why = if best.is_some() {
        String::new()
    } else if !all.iter().any(|m| m.variant.has(q)) {
        format!(
            "no configuration computes {} (orders up to {})",
            q.label(),
            all.iter().map(|m| m.variant.order).max().unwrap_or(0)
        )
    } else {
        let closest = all
            .iter()
            .filter_map(|m| m.stat(Region::All, q).map(|s| (m, s.max)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match closest {
            Some((m, e)) => format!(
                "the smallest max error was {} ({} at N = {}{})",
                sci(Some(e)),
                m.variant.label(),
                m.n,
                if m.all_ok() {
                    String::new()
                } else {
                    format!(", {} failed targets", m.failed[&Region::All])
                }
            ),
            None => "no configuration had an ok target".into(),
        }
    };
    Answer { best, why }
}

// ---------------------------------------------------------------------------------------------
// Output

fn describe_h(req: &Request) -> String {
    match req.h {
        HChoice::HOverDx(x) => format!("fixed h = {x}·Δx for every kernel"),
        HChoice::SupportOverDx(s) => {
            let per: Vec<String> = sized_kernels(req)
                .iter()
                .map(|k| format!("h/Δx = {:.3} {k}", s / sizing_radius(*k)))
                .collect();
            format!("fixed h with support radius R·h = {s}·Δx ({})", per.join(", "))
        }
        HChoice::Adaptive(n) => format!("adaptive h: each target's support holds its {n} nearest particles"),
    }
}

/// The kernels that get an h: `--kernels`, and gaussian-uncut for the fast-Gauss rows.
fn sized_kernels(req: &Request) -> Vec<KernelKind> {
    let mut kernels = req.kernels.clone();
    if !req.tolerances.is_empty() && !kernels.contains(&KernelKind::GaussianUncut) {
        kernels.push(KernelKind::GaussianUncut);
    }
    kernels
}

fn print_tables(req: &Request, all: &[Measurement], out: &mut dyn Write) -> std::io::Result<()> {
    let heads = headline(req.dim);
    for &n in &all.iter().map(|m| m.n).collect::<std::collections::BTreeSet<_>>() {
        let rows: Vec<&Measurement> = all.iter().filter(|m| m.n == n).collect();
        let first = rows[0];
        writeln!(
            out,
            "\nN = {n}, Δx = {}: {} interior targets, {} in the boundary band",
            sci(Some(first.dx)),
            first.targets[&Region::Interior],
            first.targets[&Region::Boundary]
        )?;
        let mut t = Table::new([
            "time (µs/target)",
            "h",
            "nbrs",
            "search",
            "assembly",
            "apply",
            "total",
            "failed",
            "Λ̂ med",
            "Λ̂ max",
        ]);
        for m in &rows {
            t.row([
                m.variant.label(),
                sci(Some(m.h)),
                fixed(Some(m.neighbours), 1),
                fixed(m.phase(0), 2),
                fixed(m.phase(1), 2),
                fixed(m.phase(2), 2),
                fixed(Some(m.total()), 2),
                format!("{}/{}", m.failed[&Region::Interior], m.failed[&Region::Boundary]),
                sci(m.lambda.map(|l| l.0)),
                sci(m.lambda.map(|l| l.1)),
            ]);
        }
        write!(out, "{}", t.render())?;
        for m in &rows {
            if let Some(list) = not_ok(m) {
                writeln!(out, "not ok: {}: {list}", m.variant.label())?;
            }
        }
        for region in [Region::Interior, Region::Boundary] {
            let mut header = vec![format!(
                "errors, {}",
                if region == Region::Interior {
                    "interior"
                } else {
                    "boundary band"
                }
            )];
            for q in &heads {
                header.push(format!("{} rms", q.symbol()));
                header.push(format!("{} max", q.symbol()));
            }
            let mut t = Table::new(header);
            for m in &rows {
                let mut cells = vec![m.variant.label()];
                for &q in &heads {
                    let s = m.stat(region, q);
                    cells.push(sci(s.and_then(Stat::rms)));
                    cells.push(sci(s.and_then(Stat::max)));
                }
                t.row(cells);
            }
            write!(out, "{}", t.render())?;
        }
    }
    let resolutions = all.iter().map(|m| m.n).collect::<std::collections::BTreeSet<_>>();
    if resolutions.len() >= 2 {
        writeln!(
            out,
            "\nobserved rates: slope of log RMS error against log h over N = {}",
            resolutions.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")
        )?;
        let mut header = vec!["rate".to_string()];
        for region in ["int", "bnd"] {
            for q in &heads {
                header.push(format!("{} {region}", q.symbol()));
            }
        }
        let mut t = Table::new(header);
        for v in &req.variants {
            let s = series_of(all, v);
            let mut cells = vec![v.label()];
            for region in [Region::Interior, Region::Boundary] {
                for &q in &heads {
                    cells.push(fixed(rate(&s, region, q), 2));
                }
            }
            t.row(cells);
        }
        write!(out, "{}", t.render())?;
    }
    Ok(())
}

/// `12 unstable_stencil, 3 ill_conditioned`: the statuses of the targets that are not ok, in
/// [`Status::ALL`] order; `None` when every target is ok.
fn not_ok(m: &Measurement) -> Option<String> {
    let parts: Vec<String> = m
        .statuses
        .iter()
        .filter(|&(s, &n)| !s.is_ok() && n > 0)
        .map(|(s, n)| format!("{n} {}", s.name()))
        .collect();
    (!parts.is_empty()).then(|| parts.join(", "))
}

/// The statuses other than ok, the CSV's status columns.
fn failure_statuses() -> impl Iterator<Item = Status> {
    Status::ALL.into_iter().filter(|s| !s.is_ok())
}

fn stat_json(s: Option<&Stat>) -> Value {
    match s {
        Some(s) => json!({ "rms": s.rms(), "max": s.max(), "count": s.count }),
        None => Value::Null,
    }
}

fn json_report(req: &Request, args: &TradeoffArgs, all: &[Measurement], answers: &[(usize, Answer)]) -> Value {
    let quantities = all_quantities(req);
    let heads = headline(req.dim);
    let front = fronts(all, &heads);
    let smoothing = match req.h {
        HChoice::HOverDx(x) => json!({ "kind": "fixed", "h_over_dx": x }),
        HChoice::SupportOverDx(s) => json!({
            "kind": "fixed",
            "support_over_dx": s,
            "h_over_dx": sized_kernels(req).iter().map(|k| (k.name().to_string(), json!(s / sizing_radius(*k)))).collect::<Map<_, _>>(),
        }),
        HChoice::Adaptive(n) => json!({ "kind": "adaptive", "neighbors": n }),
    };
    let measurements: Vec<Value> = all
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let mut errors = Map::new();
            for region in Region::ALL {
                let per: Map<String, Value> = quantities
                    .iter()
                    .filter(|&&q| m.variant.has(q))
                    .map(|&q| (q.label(), stat_json(m.stat(region, q))))
                    .collect();
                errors.insert(region.name().into(), Value::Object(per));
            }
            let on_front: Vec<String> =
                front.iter().filter(|(_, idx)| idx.contains(&i)).map(|(q, _)| q.label()).collect();
            json!({
                "label": m.variant.label(),
                "kernel": m.variant.kernel.name(),
                "method": m.variant.method_name(),
                "order": m.variant.order,
                "backend": m.variant.backend_name(),
                "fast_gauss_tolerance": m.variant.fast_gauss,
                "n": m.n,
                "dx": m.dx,
                "h": m.h,
                "h_over_dx": m.h / m.dx,
                "neighbours": m.neighbours,
                "targets": Region::ALL.iter().map(|r| (r.name().to_string(), json!(m.targets[r]))).collect::<Map<_, _>>(),
                "failed": Region::ALL.iter().map(|r| (r.name().to_string(), json!(m.failed[r]))).collect::<Map<_, _>>(),
                "statuses": m.statuses.iter().map(|(s, &n)| (s.name().to_string(), json!(n))).collect::<Map<_, _>>(),
                "lambda": { "median": m.lambda.map(|l| l.0), "max": m.lambda.map(|l| l.1) },
                "time_us_per_target": { "search": m.phase(0), "assembly": m.phase(1), "apply": m.phase(2), "total": m.total() },
                "errors": errors,
                "pareto": on_front,
            })
        })
        .collect();
    let mut rates = Vec::new();
    for v in &req.variants {
        let s = series_of(all, v);
        for region in [Region::Interior, Region::Boundary, Region::All] {
            for &q in quantities.iter().filter(|&&q| v.has(q)) {
                rates.push(json!({
                    "label": v.label(), "kernel": v.kernel.name(), "order": v.order, "method": v.method_name(),
                    "backend": v.backend_name(), "fast_gauss_tolerance": v.fast_gauss,
                    "region": region.name(), "quantity": q.label(), "rate": rate(&s, region, q),
                }));
            }
        }
    }
    let wants: Vec<Value> = answers
        .iter()
        .map(|(w, a)| {
            let want = &req.wants[*w];
            match a.best {
                Some(m) => json!({
                    "want": want.text, "quantity": want.quantity.label(), "tolerance": want.tolerance, "met": true,
                    "label": m.variant.label(), "backend": m.variant.backend_name(),
                    "fast_gauss_tolerance": m.variant.fast_gauss,
                    "n": m.n, "max_error": m.stat(Region::All, want.quantity).map(|s| s.max),
                    "total_us_per_target": m.total(),
                }),
                None => json!({
                    "want": want.text, "quantity": want.quantity.label(), "tolerance": want.tolerance, "met": false, "why": a.why,
                }),
            }
        })
        .collect();
    json!({
        "scene": {
            "dim": req.dim, "layout": req.layout.name(), "function": req.function.name(), "seed": args.seed,
            "n": req.n, "kernels": req.kernels.iter().map(|k| k.name()).collect::<Vec<_>>(), "max_order": req.max_order,
            "fast_gauss": req.tolerances,
            "smoothing": smoothing, "threads": rayon::current_num_threads(), "repeat": args.repeat,
            "domain": "unit cube", "volumes": "1/N", "targets": "particles",
        },
        "measurements": measurements,
        "rates": rates,
        "want": wants,
    })
}

fn write_csv(req: &Request, all: &[Measurement], out: impl Write) -> Result<(), csv::Error> {
    let quantities = all_quantities(req);
    let mut w = csv::Writer::from_writer(out);
    let mut header: Vec<String> = [
        "label",
        "kernel",
        "method",
        "order",
        "backend",
        "fast_gauss_tolerance",
        "n",
        "dx",
        "h",
        "h_over_dx",
        "neighbours",
        "targets",
        "interior",
        "boundary",
        "failed_interior",
        "failed_boundary",
        "search_us",
        "assembly_us",
        "apply_us",
        "total_us",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for q in &quantities {
        for region in Region::ALL {
            header.push(format!("{}_{}_rms", q.label(), region.name()));
            header.push(format!("{}_{}_max", q.label(), region.name()));
        }
    }
    header.extend(failure_statuses().map(|s| s.name().to_string()));
    header.extend(["lambda_median".to_string(), "lambda_max".to_string()]);
    w.write_record(&header)?;
    let num = |v: Option<f64>| {
        v.filter(|x| x.is_finite())
            .map(|x| ryu::Buffer::new().format_finite(x).to_string())
            .unwrap_or_default()
    };
    for m in all {
        let mut row = vec![
            m.variant.label(),
            m.variant.kernel.name().into(),
            m.variant.method_name().into(),
            m.variant.order.to_string(),
            m.variant.backend_name().into(),
            num(m.variant.fast_gauss),
            m.n.to_string(),
            num(Some(m.dx)),
            num(Some(m.h)),
            num(Some(m.h / m.dx)),
            num(Some(m.neighbours)),
            m.targets[&Region::All].to_string(),
            m.targets[&Region::Interior].to_string(),
            m.targets[&Region::Boundary].to_string(),
            m.failed[&Region::Interior].to_string(),
            m.failed[&Region::Boundary].to_string(),
            num(m.phase(0)),
            num(m.phase(1)),
            num(m.phase(2)),
            num(Some(m.total())),
        ];
        for &q in &quantities {
            for region in Region::ALL {
                let s = m.stat(region, q);
                row.push(num(s.and_then(Stat::rms)));
                row.push(num(s.and_then(Stat::max)));
            }
        }
        row.extend(failure_statuses().map(|s| m.statuses[&s].to_string()));
        row.push(num(m.lambda.map(|l| l.0)));
        row.push(num(m.lambda.map(|l| l.1)));
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}

/// Colour index of a variant: plain SPH first, then the orders (the fast-Gauss rows share the
/// colour of their order).
fn colour_index(v: &Variant) -> usize {
    match v.method {
        Method::PlainSph => 0,
        Method::Corrected => v.order as usize + 1,
        _ => 0,
    }
}

fn figure(req: &Request, all: &[Measurement]) -> Result<String, String> {
    let heads = headline(req.dim);
    let quantities: Vec<Quantity> = heads.iter().copied().filter(|&q| q != Quantity::Laplacian).collect();
    let finest = all.iter().map(|m| m.n).max().unwrap_or(0);
    // One marker per kernel, then one per fast-Gauss tolerance, so that each tolerance is a series
    // of its own.
    let marker_at = |i: usize| Marker::ALL[i % Marker::ALL.len()];
    let marker_of = |v: &Variant| match v.fast_gauss {
        Some(tol) => marker_at(req.kernels.len() + req.tolerances.iter().position(|&t| t == tol).unwrap_or(0)),
        None => marker_at(req.kernels.iter().position(|&x| x == v.kernel).unwrap_or(0)),
    };
    // The tolerances with rows (a plan may serve no order at one), with their marker's index.
    let served: Vec<(usize, f64)> = req
        .tolerances
        .iter()
        .copied()
        .enumerate()
        .filter(|&(_, t)| req.variants.iter().any(|v| v.fast_gauss == Some(t)))
        .collect();
    let front = fronts(all, &quantities);
    let mut top = Vec::new();
    for &q in &quantities {
        let mut series = Vec::new();
        for m in all.iter().filter(|m| m.n == finest) {
            if let Some(s) = m.stat(Region::All, q) {
                series.push(Series {
                    label: None,
                    colour: plot::colour(colour_index(&m.variant)),
                    points: vec![(m.total(), s.max)],
                    line: plot::Line::None,
                    marker: Some(marker_of(&m.variant)),
                    hollow: !m.all_ok(),
                });
            }
        }
        let mut pts: Vec<(f64, f64)> = front[&q]
            .iter()
            .map(|&i| (all[i].total(), all[i].stat(Region::All, q).unwrap().max))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        if !pts.is_empty() {
            series.push(Series {
                label: Some("Pareto front".into()),
                colour: plot::BLACK,
                points: plot::staircase(&pts),
                line: plot::Line::Dotted,
                marker: None,
                hollow: false,
            });
        }
        top.push(Panel {
            title: format!("(a) {}: max error vs time, N = {finest}", q.symbol()),
            x_label: "µs per target (search + assembly + apply)".into(),
            y_label: format!("max |error| of {}", q.symbol()),
            series,
            legend: plot::SeriesLabelPosition::UpperRight,
        });
    }
    let resolutions = all.iter().map(|m| m.n).collect::<std::collections::BTreeSet<_>>();
    let mut bottom = Vec::new();
    if resolutions.len() >= 2 {
        // A row per kernel's direct rows, then one per fast-Gauss tolerance.
        let rows = req
            .kernels
            .iter()
            .map(|&k| (k.name().to_string(), None))
            .chain(served.iter().map(|&(_, t)| (fast_gauss_series(t), Some(t))));
        for (name, backend) in rows {
            let mut row = Vec::new();
            for &q in &quantities {
                let mut series = Vec::new();
                for v in req
                    .variants
                    .iter()
                    .filter(|v| v.series_label() == name && v.fast_gauss == backend && v.has(q))
                {
                    let s = series_of(all, v);
                    for (region, line) in [
                        (Region::Interior, plot::Line::Solid),
                        (Region::Boundary, plot::Line::Dashed),
                    ] {
                        let pts: Vec<(f64, f64)> = s
                            .iter()
                            .filter_map(|m| m.stat(region, q).and_then(Stat::rms).map(|e| (m.h, e)))
                            .collect();
                        let label = (region == Region::Interior).then(|| {
                            format!(
                                "{}: {} / {}",
                                v.order_label(),
                                fixed(rate(&s, Region::Interior, q), 1),
                                fixed(rate(&s, Region::Boundary, q), 1)
                            )
                        });
                        series.push(Series {
                            label,
                            colour: plot::colour(colour_index(v)),
                            points: pts,
                            line,
                            marker: Some(if region == Region::Interior {
                                Marker::Circle
                            } else {
                                Marker::Cross
                            }),
                            hollow: false,
                        });
                    }
                }
                row.push(Panel {
                    title: format!("(b) {name}: {} RMS error vs h", q.symbol()),
                    x_label: "h".into(),
                    y_label: format!("RMS |error| of {}", q.symbol()),
                    series,
                    legend: plot::SeriesLabelPosition::LowerRight,
                });
            }
            bottom.push(row);
        }
    }
    let mut legend: Vec<(String, plot::Rgb, Option<Marker>)> = Vec::new();
    for (i, &k) in req.kernels.iter().enumerate() {
        legend.push((k.name().into(), plot::GREY, Some(marker_at(i))));
    }
    for &(i, t) in &served {
        legend.push((fast_gauss_series(t), plot::GREY, Some(marker_at(req.kernels.len() + i))));
    }
    let mut methods: Vec<(usize, String)> = req
        .variants
        .iter()
        .map(|v| (colour_index(v), v.order_label()))
        .collect();
    methods.sort();
    methods.dedup();
    for (c, label) in methods {
        legend.push((label, plot::colour(c), None));
    }
    legend.push(("(a) hollow: targets failed".into(), plot::GREY, None));
    let title = format!(
        "ksph tradeoff: {} on {} points in [0, 1]^{}, {}",
        req.function.name(),
        req.layout.name(),
        req.dim,
        describe_h(req)
    );
    let note = "(a) marker = kernel or fast-Gauss tolerance, colour = method, error = max over all targets; (b) solid, ● = \
                interior, dashed, × = boundary band; the panel legends give the fitted rates interior / boundary";
    plot::tradeoff_figure(&title, top, bottom, &legend, note)
}

// ---------------------------------------------------------------------------------------------
// The command

enum OutKind {
    Csv,
    Json,
}

pub fn run(args: &TradeoffArgs) -> Result<ExitCode, Failure> {
    let req = parse_request(args)?;
    for v in &req.variants {
        // The library's own checks (smoothness, neighbour counts) before any work.
        Kernel::new(v.kernel, req.dim, v.order).map_err(|e| Failure(format!("--kernels {}: {e}", v.kernel)))?;
        if let HChoice::Adaptive(nb) = req.h {
            let needed = if v.method == Method::PlainSph {
                1
            } else {
                multi_index::count(req.dim, v.order)
            };
            if nb < needed {
                let e = Error::TooFewNeighboursRequested {
                    requested: nb,
                    unknowns: needed,
                    order: v.order,
                    dim: req.dim,
                };
                return Err(Failure(format!(
                    "--neighbors {nb}: {e} (lower --max-order or raise --neighbors)"
                )));
            }
        }
    }
    // Standard output carries the tables: `-` is refused by name, never taken for a file name.
    for (flag, path) in [("--out", &args.out), ("--plot", &args.plot)] {
        if let Some(p) = path {
            refuse_stdout(flag, p, "it carries the tables")?;
        }
    }
    let out_kind = match &args.out {
        None => None,
        Some(p) => match p
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("csv") => Some(OutKind::Csv),
            Some("json") => Some(OutKind::Json),
            _ => {
                return Err(Failure(format!(
                    "--out {}: the file name must end in .csv or .json",
                    p.display()
                )));
            }
        },
    };
    // Opened before the work, so that an unwritable path fails at once.
    let out_file = args
        .out
        .as_deref()
        .map(|p| OutputFile::create("--out", p, Need::Stream))
        .transpose()?;
    let plot_file = args
        .plot
        .as_deref()
        .map(|p| OutputFile::create("--plot", p, Need::Stream))
        .transpose()?;
    if let Some(t) = args.threads {
        // Fails only if the pool was already built, which the command never does before.
        let _ = rayon::ThreadPoolBuilder::new().num_threads(t).build_global();
    }

    let mut so = safe_file::stdout();
    let io = |e: std::io::Error| Failure(format!("cannot write to stdout: {e}"));
    writeln!(
        so,
        "ksph tradeoff: {} on N = {} {} points in [0, 1]^{}, volumes 1/N, targets = particles; {} worker threads.\n\
         {}; boundary band: targets within R·h of the boundary.\n\
         Absolute errors over the ok targets; ∇f: Euclidean norm, H: Frobenius norm, Δf: Laplacian of the error.\n\
         failed = targets not ok, interior/boundary; Λ̂ = amplification indicator of the stencils \
         (docs/method.md §10), median and max over the targets.",
        req.function.name(),
        req.n.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", "),
        req.layout.name(),
        req.dim,
        rayon::current_num_threads(),
        describe_h(&req),
    )
    .map_err(io)?;
    if !req.tolerances.is_empty() {
        writeln!(
            so,
            "fast-gauss TOL rows: gaussian-uncut on the fast Gauss transform (every moment within TOL·Σ|weights|), \
             timed as one evaluation in the assembly column (no stencils: no search, apply or Λ̂); nbrs = sources \
             in the clusters used."
        )
        .map_err(io)?;
    }
    for note in &req.notes {
        writeln!(so, "note: {note}").map_err(io)?;
    }

    let scenes: Vec<Scene> = req
        .n
        .iter()
        .map(|&n| Scene::new(&req, n, args.seed))
        .collect::<Result<_, _>>()?;
    let work: usize = scenes.iter().map(|s| s.len()).sum::<usize>() * req.variants.len() * args.repeat;
    let progress = Progress::new(work);
    let done = std::cell::Cell::new(0usize);
    let mut all = Vec::new();
    for scene in &scenes {
        for &v in &req.variants {
            let m = measure(&req, scene, v, args.repeat, &|k| {
                done.set(done.get() + k);
                progress.update(done.get());
            })?;
            all.push(m);
        }
    }
    progress.finish();
    print_tables(&req, &all, &mut so).map_err(io)?;

    let answers: Vec<(usize, Answer)> = req
        .wants
        .iter()
        .enumerate()
        .map(|(i, w)| (i, answer(&all, w)))
        .collect();
    if !answers.is_empty() {
        writeln!(so).map_err(io)?;
    }
    for (i, a) in &answers {
        let w = &req.wants[*i];
        match a.best {
            Some(m) => writeln!(
                so,
                "want {} ≤ {}: cheapest {} at N = {} (max error {}, {} µs/target, {} ms for the scene)",
                w.quantity.label(),
                w.tolerance_text(),
                m.variant.label(),
                m.n,
                sci(m.stat(Region::All, w.quantity).map(|s| s.max)),
                fixed(Some(m.total()), 2),
                fixed(Some(m.total() * m.n as f64 / 1e3), 1)
            ),
            None => writeln!(
                so,
                "want {} ≤ {}: no measured configuration met it; {}",
                w.quantity.label(),
                w.tolerance_text(),
                a.why
            ),
        }
        .map_err(io)?;
    }

    so.flush().map_err(io)?;
    if let (Some(mut file), Some(kind)) = (out_file, out_kind) {
        let written = (|| -> Result<(), String> {
            let mut buf = std::io::BufWriter::new(&mut file);
            match kind {
                OutKind::Csv => write_csv(&req, &all, &mut buf).map_err(|e| e.to_string())?,
                OutKind::Json => {
                    let v = json_report(&req, args, &all, &answers);
                    serde_json::to_writer_pretty(&mut buf, &v).map_err(|e| e.to_string())?;
                    writeln!(buf).map_err(|e| e.to_string())?;
                }
            }
            buf.flush().map_err(|e| e.to_string())
        })();
        written.map_err(|e| file.cannot(&e))?;
        file.commit()?;
    }
    if let Some(mut file) = plot_file {
        let svg = figure(&req, &all).map_err(Failure)?;
        file.write_all(svg.as_bytes()).map_err(|e| file.cannot(&e))?;
        file.commit()?;
    }
    let unmet = answers.iter().any(|(_, a)| a.best.is_none());
    Ok(if unmet { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}
