//! What `ksph tradeoff` measures and reports: the quantities, regions and error statistics, the
//! configurations (`Variant`), the request the flags make, and one configuration's measurement;
//! `stats` holds what is derived from the measurements. A room of its own, below both the command
//! (`commands::tradeoff`, which fills it in) and its writers (`output::tradeoff`, which read it),
//! so that the command imports the writers and never the other way round.

pub mod stats;

use ksph::request::Quantity;
use ksph::scene::{Layout, TestFunction};
use ksph::{KernelKind, Method, MultiIndex, Status};
use std::collections::BTreeMap;

/// What an error is measured on: the quantities of `--derivs` ([`ksph::request::Quantity`]),
/// named here as the tables' columns (`f`, `f_xy`) and symbols (`∇f`).
pub trait Measured {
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

pub const VALUE: Quantity = Quantity::Derivative(MultiIndex::ZERO);

/// `--want`'s quantity: `f`, `f_xy`, `gradient`, `laplacian` or `hessian` (the spellings of the
/// output, so not `--derivs`' `value` or bare letters), with axes within the dimension.
pub fn parse_quantity(name: &str, dim: usize) -> Option<Quantity> {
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
    pub const ALL: [Region; 3] = [Region::Interior, Region::Boundary, Region::All];

    pub fn name(self) -> &'static str {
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
    pub sum_sq: f64,
    pub max: f64,
    pub count: usize,
}

impl Stat {
    pub fn add(&mut self, e: f64) {
        self.sum_sq += e * e;
        self.max = self.max.max(e);
        self.count += 1;
    }

    pub fn rms(&self) -> Option<f64> {
        (self.count > 0).then(|| (self.sum_sq / self.count as f64).sqrt())
    }

    pub fn max(&self) -> Option<f64> {
        (self.count > 0).then_some(self.max)
    }
}

/// One configuration: a kernel and a method with its order, on the direct path or on the fast
/// Gauss transform at a tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variant {
    pub kernel: KernelKind,
    pub method: Method,
    pub order: u32,
    /// `Some(tolerance)`: `Backend::FastGauss` (kernel gaussian-uncut, corrected method).
    pub fast_gauss: Option<f64>,
}

impl Variant {
    pub fn label(&self) -> String {
        format!("{} {}", self.kernel, self.method_label())
    }

    /// `plain`, `k=2`, `fast-gauss 1e-8 k=2`.
    pub fn method_label(&self) -> String {
        match self.fast_gauss {
            Some(tol) => format!("fast-gauss {tol:e} {}", self.order_label()),
            None => self.order_label(),
        }
    }

    /// `plain` or `k=2`: what the colour of the figures says.
    pub fn order_label(&self) -> String {
        match self.method {
            Method::PlainSph => "plain".into(),
            Method::Corrected => format!("k={}", self.order),
            other => format!("{other:?}"),
        }
    }

    /// The figures' series: the kernel, or `gaussian-uncut fast-gauss 1e-8`.
    pub fn series_label(&self) -> String {
        match self.fast_gauss {
            Some(tol) => fast_gauss_series(tol),
            None => self.kernel.name().into(),
        }
    }

    pub fn backend_name(&self) -> &'static str {
        if self.fast_gauss.is_some() {
            "fast-gauss"
        } else {
            "direct"
        }
    }

    pub fn method_name(&self) -> &'static str {
        if self.method == Method::PlainSph {
            "plain"
        } else {
            "corrected"
        }
    }

    /// Whether it computes this quantity.
    pub fn has(&self, q: Quantity) -> bool {
        q.degree() <= self.order
    }
}

#[derive(Clone, Copy, Debug)]
pub enum HChoice {
    HOverDx(f64),
    SupportOverDx(f64),
    Adaptive(usize),
}

pub struct Want {
    pub text: String,
    pub quantity: Quantity,
    pub tolerance: f64,
}

impl Want {
    /// The tolerance as the user wrote it.
    pub fn tolerance_text(&self) -> &str {
        self.text.split_once('=').map_or("", |(_, t)| t.trim())
    }
}

/// `gaussian-uncut fast-gauss 1e-8`: the rows of one tolerance.
pub fn fast_gauss_series(tolerance: f64) -> String {
    format!("{} fast-gauss {tolerance:e}", KernelKind::GaussianUncut)
}

/// The radius `R` that sizes h (`--support-over-dx`: `R·h = S·Δx`) and the boundary band (`R·h`):
/// the kernel's support radius, but for gaussian-uncut that of gaussian, 3. Why: the uncut kernel
/// is the same `exp(−q²)`, and its 6.5 is where it falls below rounding, not a width; with 6.5 it
/// would get h = 0.6 Δx at the default S = 4, too few particles within its width for the corrected
/// systems, where gaussian gets 1.33 Δx. With 3, gaussian, gaussian-uncut and the fast-Gauss rows
/// share one h and one band, so that their rows differ only by the cut and by the backend.
pub fn sizing_radius(kernel: KernelKind) -> f64 {
    if kernel == KernelKind::GaussianUncut {
        KernelKind::Gaussian.support_radius()
    } else {
        kernel.support_radius()
    }
}

pub struct Request {
    pub dim: usize,
    pub layout: Layout,
    pub function: TestFunction,
    pub n: Vec<usize>,
    pub kernels: Vec<KernelKind>,
    /// `--fast-gauss`'s tolerances, each once, in the given order.
    pub tolerances: Vec<f64>,
    pub max_order: u32,
    pub h: HChoice,
    pub variants: Vec<Variant>,
    /// Notes about orders skipped for a kernel's smoothness.
    pub notes: Vec<String>,
    pub wants: Vec<Want>,
    /// The highest derivative order whose exact values are needed.
    pub exact_order: u32,
}

/// One configuration on one scene.
pub struct Measurement {
    pub variant: Variant,
    pub n: usize,
    pub dx: f64,
    /// The mean scaling length over the targets (the fixed h, or the mean adaptive one).
    pub h: f64,
    pub neighbours: f64,
    /// µs per target: search, assembly + solve, apply.
    pub times: [f64; 3],
    /// Targets per region (failed ones included) and failed targets per region.
    pub targets: BTreeMap<Region, usize>,
    pub failed: BTreeMap<Region, usize>,
    /// Targets per status, every status of [`Status::ALL`] present.
    pub statuses: BTreeMap<Status, usize>,
    /// Median and max of `Λ̂` over the targets that have one.
    pub lambda: Option<(f64, f64)>,
    pub errors: BTreeMap<(Region, Quantity), Stat>,
}

impl Measurement {
    /// An empty measurement of `variant` on a scene of `n` points spaced `dx`.
    pub fn new(variant: Variant, n: usize, dx: f64) -> Measurement {
        Measurement {
            variant,
            n,
            dx,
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

    pub fn total(&self) -> f64 {
        self.times.iter().sum()
    }

    /// The time of phase `i` (search, assembly + solve, apply); `None` for the phases a
    /// fast-Gauss row does not have apart (its evaluation is all in the assembly).
    pub fn phase(&self, i: usize) -> Option<f64> {
        (self.variant.fast_gauss.is_none() || i == 1).then_some(self.times[i])
    }

    pub fn stat(&self, region: Region, q: Quantity) -> Option<&Stat> {
        self.errors.get(&(region, q)).filter(|s| s.count > 0)
    }

    pub fn all_ok(&self) -> bool {
        self.failed[&Region::All] == 0
    }
}
