//! The reproducing-polynomial audit: does a particle layout, with a kernel, a smoothing length and
//! an order, achieve the discrete consistency it asks for (docs/method.md §3)?
//!
//! It exists because polynomial reproduction is the method's one promise that can be checked on
//! the user's own particles, target by target, without knowing the field. For every target it
//!
//! - runs every monomial of degree ≤ `degree` through both ways of evaluating (the solve that
//!   [`Approximator::evaluate`] runs and the stencil weights of [`crate::Stencils`]) and measures
//!   the scaled reproduction error of the value and of every derivative up to the order,
//! - compares it with docs/method.md §3's tolerance `C ε κ₁(Â) max_j |f_j|`,
//! - records the reciprocal condition number and the status, and
//! - measures the discrete moment defects of the *uncorrected* kernel, which show where plain
//!   SPH loses consistency.
//!
//! **Which monomials.** The monomials are `y^β` in the target's scaled coordinates
//! `y = (x − x_t)/H` (`H` the target's scaling length, docs/method.md §4), not globally centred ones.
//! This is the basis the system itself is built in, so `max_j |f_j| ≤ R^{|β|}` is of order one and
//! the §3 bound applies as it stands; any polynomial of degree ≤ k is a combination of them, and the
//! method is linear. Global monomials `((x − c)/L)^β` would mix in the conditioning of the
//! polynomial's own representation: far from `c` their values are large, their derivatives at the
//! target are differences of large terms, and at coordinates near `1e6` they lose every digit
//! before the solve even starts. The error measured would be the polynomial's, not `Â`'s.
//!
//! **Scaled error.** For monomial `β` and derivative `α` (`|α| ≤ k`) at target `t`:
//! `e_{βα} = |H^{|α|} c_α − β! δ_{αβ}| / max_j |y_j^β|`, since `H^{|α|} D^α y^β = β! δ_{αβ}` at
//! `y = 0`. A target passes when `e_{βα} ≤ C ε κ₁(Â)` for every `|β| ≤ k` and every `α`, with
//! `C = n + 4M` by default ([`default_constant`]: `n` neighbours, `M` unknowns; the reasoning is in
//! the reproduction tests). Monomials of degree above the order (`degree > order`) are not
//! reproduced by design; their errors are the truncation constants of the method and are reported
//! but never fail the audit.

pub mod scene;
pub mod testing;

use crate::error::Error;
use crate::eval::approximator::Approximator;
use crate::kernel::{Kernel, KernelKind, poly};
use crate::multi_index::{self, MultiIndex};
use crate::search::neighbourhood::Neighbourhood;
use crate::solve::system::{self, Method, SystemSpec, Workspace};
use crate::status::Status;
use rayon::prelude::*;

/// What to audit beyond the approximator's own configuration.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AuditOptions {
    /// Highest monomial degree (default: the order). Degrees above the order are reported as
    /// truncation constants and do not count towards passing.
    pub degree: Option<u32>,
    /// The constant `C` of the tolerance `C ε κ₁(Â)`; default [`default_constant`]`(n, M)` per
    /// target. `Some(0.0)` makes any rounding error a failure.
    pub constant: Option<f64>,
}

/// docs/method.md §3's constant for a target with `n` neighbours and `M` unknowns: `C = n + 4M` (the
/// neighbour sums carry a relative error up to `nε`, the LU factorisation and solve a backward
/// error up to `3Mε`, the evaluation of the right-hand side one rounding per unknown).
pub fn default_constant(neighbours: usize, unknowns: usize) -> f64 {
    (neighbours + 4 * unknowns) as f64
}

/// The discrete moments of the uncorrected kernel at one target, in units of the target's
/// scaling length `H` (docs/method.md §2 and §8):
/// `m₀ = Σ_j K(x_j − x; h_j) ΔΩ_j`, `m₁ = Σ_j (x_j − x)/H · K ΔΩ_j`,
/// `m₂ = Σ_j (x_j − x)(x_j − x)ᵀ/H² · K ΔΩ_j`. Their continuum values are `1`, `0` and `μ₂ I`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    pub zeroth: f64,
    pub first: [f64; 3],
    pub second: [[f64; 3]; 3],
}

impl Moments {
    /// `|m₀ − 1|`.
    pub fn zeroth_defect(&self) -> f64 {
        (self.zeroth - 1.0).abs()
    }

    /// `|m₁|` (Euclidean norm): `|Σ_j (x_j − x) K ΔΩ_j| / H`.
    pub fn first_defect(&self) -> f64 {
        self.first.iter().map(|v| v * v).sum::<f64>().sqrt()
    }

    /// `max_{ab} |(m₂)_{ab} − μ₂ δ_{ab}| / μ₂`: the second moments' defect relative to their
    /// continuum value `μ₂` (see [`second_moment`]).
    pub fn second_defect(&self, mu2: f64, dim: usize) -> f64 {
        let mut worst = 0.0f64;
        for a in 0..dim {
            for b in 0..dim {
                let want = if a == b { mu2 } else { 0.0 };
                worst = worst.max((self.second[a][b] - want).abs());
            }
        }
        worst / mu2
    }
}

/// The continuum second moment `μ₂ = ∫ y₁² K(y; 1) dy` of the kernel in `dim` dimensions (the
/// variance of one coordinate, in units of `h²`): `(1/d) |S^{d−1}| ∫₀^R q^{d+1} K(q) dq`, by
/// 16-point Gauss–Legendre on each unit interval (exact for the polynomial pieces, whose breaks
/// are at integers).
pub fn second_moment(kind: KernelKind, dim: usize) -> Result<f64, Error> {
    let kernel = Kernel::new(kind, dim, 0)?;
    let area = match dim {
        1 => 2.0,
        2 => 2.0 * std::f64::consts::PI,
        _ => 4.0 * std::f64::consts::PI,
    };
    let support = kind.support_radius().ceil() as usize;
    let radial = (0..support)
        .map(|i| {
            poly::gauss_legendre(i as f64, i as f64 + 1.0, |q| {
                q.powi(dim as i32 + 1) * kernel.value(&[q, 0.0, 0.0])
            })
        })
        .sum::<f64>();
    Ok(area * radial / dim as f64)
}

/// Everything measured at one target.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetReport {
    /// The target (components beyond the dimension are 0).
    pub position: [f64; 3],
    /// The status of the evaluate path's solve.
    pub status: Status,
    /// `1/κ₁(Â)` (0 when no system was formed).
    pub rcond: f64,
    /// Particles in the target's neighbourhood.
    pub neighbours: usize,
    /// The scaling length `H`.
    pub scale: f64,
    /// The largest scaled error over the reproduced monomials (degree ≤ order), both paths, every
    /// derivative; 0 when the target is not ok.
    pub max_scaled_error: f64,
    /// `C ε κ₁(Â)`, the tolerance of [`TargetReport::max_scaled_error`]; infinite when `κ` is.
    pub tolerance: f64,
    /// The `(monomial, derivative)` of the largest scaled error.
    pub worst: Option<(MultiIndex, MultiIndex)>,
    /// Whether the stencil path agreed with the evaluate path on the status. A disagreement is a
    /// failure of the target.
    pub paths_agree: bool,
    /// The uncorrected kernel's discrete moments.
    pub moments: Moments,
}

impl TargetReport {
    /// An ok target that did not reproduce every monomial of degree ≤ order within tolerance.
    pub fn failed(&self) -> bool {
        self.status.is_ok()
            && (self.max_scaled_error > self.tolerance || self.max_scaled_error.is_nan() || !self.paths_agree)
    }

    /// `e / (ε κ₁(Â))`: the constant the target actually needed (0 when not ok).
    pub fn observed_constant(&self) -> f64 {
        if self.status.is_ok() && self.rcond > 0.0 {
            self.max_scaled_error * self.rcond / f64::EPSILON
        } else {
            0.0
        }
    }
}

/// The scaled errors of every monomial and derivative at one target, both paths
/// ([`target_errors`]).
#[derive(Clone, Debug, PartialEq)]
pub struct TargetErrors {
    pub status: Status,
    pub stencil_status: Status,
    pub rcond: f64,
    pub neighbours: usize,
    pub scale: f64,
    /// The monomials `β`, docs/method.md §6 order, degree ≤ the audited degree.
    pub monomials: Vec<MultiIndex>,
    /// The derivatives `α`, degree ≤ the order.
    pub derivatives: Vec<MultiIndex>,
    /// `evaluate[b * derivatives.len() + a] = e_{βα}` on the evaluate path (0 when not ok).
    pub evaluate: Vec<f64>,
    /// The same on the stencil path.
    pub stencil: Vec<f64>,
    pub moments: Moments,
}

/// A per-target summary: min, median and max.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    pub min: f64,
    pub median: f64,
    pub max: f64,
}

impl Spread {
    /// Of the finite values; `None` when there are none.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Spread> {
        let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Some(Spread {
            min: v[0],
            median,
            max: v[n - 1],
        })
    }
}

/// One monomial's row of the audit: the largest scaled error over the ok targets, per derivative.
#[derive(Clone, Debug, PartialEq)]
pub struct MonomialReport {
    pub monomial: MultiIndex,
    /// Whether the order promises reproduction (degree ≤ order).
    pub reproduced: bool,
    /// Per derivative (the audit's `derivatives`), the max over ok targets of `e_{βα}`.
    pub errors: Vec<f64>,
    /// The target of the largest error over all derivatives (`None` without ok targets).
    pub worst_target: Option<usize>,
}

impl MonomialReport {
    pub fn max(&self) -> f64 {
        self.errors.iter().copied().fold(0.0, f64::max)
    }
}

/// The audit of one particle layout, kernel, smoothing and order.
#[derive(Clone, Debug, PartialEq)]
pub struct Audit {
    pub dim: usize,
    pub kernel: KernelKind,
    pub order: u32,
    /// The highest monomial degree audited.
    pub degree: u32,
    /// `M`.
    pub unknowns: usize,
    /// The derivatives checked (all of degree ≤ order).
    pub derivatives: Vec<MultiIndex>,
    pub per_monomial: Vec<MonomialReport>,
    pub targets: Vec<TargetReport>,
    /// `μ₂` of the kernel ([`second_moment`]).
    pub mu2: f64,
    /// The constant asked for, if not the default `n + 4M`.
    pub constant: Option<f64>,
}

/// What an audit concluded about the targets it was given ([`Audit::verdict`]). Only an `ok`
/// target is checked: a target that is not ok has no numbers, so its reproduction was not
/// verified, and an audit in which no target is ok has verified nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Verdict {
    /// Every target was ok and reproduced every monomial of degree ≤ order within tolerance.
    Passed,
    /// Every checked target passed, but `unchecked` of the `checked + unchecked` targets were
    /// not ok and could not be checked.
    PassedPartly { checked: usize, unchecked: usize },
    /// `failed` of the `checked` targets did not reproduce within tolerance (and `unchecked`
    /// targets were not ok).
    Failed {
        failed: usize,
        checked: usize,
        unchecked: usize,
    },
    /// No target was ok (or there was no target): nothing was checked, of `targets`.
    NothingChecked { targets: usize },
}

impl Verdict {
    /// At least one target was checked and none failed: [`Verdict::Passed`] or
    /// [`Verdict::PassedPartly`].
    pub fn passed(self) -> bool {
        matches!(self, Verdict::Passed | Verdict::PassedPartly { .. })
    }

    /// Every target was checked and passed.
    pub fn passed_everywhere(self) -> bool {
        self == Verdict::Passed
    }

    /// `passed`, `passed_partly`, `failed` or `nothing_checked`.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Passed => "passed",
            Verdict::PassedPartly { .. } => "passed_partly",
            Verdict::Failed { .. } => "failed",
            Verdict::NothingChecked { .. } => "nothing_checked",
        }
    }
}

impl Audit {
    /// The audit's conclusion: passed at every target, passed at the checked (ok) targets only,
    /// failed at some checked target, or nothing checked.
    pub fn verdict(&self) -> Verdict {
        let checked = self.checked_targets();
        let unchecked = self.targets.len() - checked;
        let failed = self.failed_targets();
        if checked == 0 {
            Verdict::NothingChecked {
                targets: self.targets.len(),
            }
        } else if failed > 0 {
            Verdict::Failed {
                failed,
                checked,
                unchecked,
            }
        } else if unchecked > 0 {
            Verdict::PassedPartly { checked, unchecked }
        } else {
            Verdict::Passed
        }
    }

    /// At least one target was checked and no checked target failed ([`Verdict::passed`]). An
    /// audit in which no target is ok does not pass: it checked nothing.
    pub fn passed(&self) -> bool {
        self.verdict().passed()
    }

    /// The targets whose reproduction was checked: those that are ok (a target that is not ok
    /// has no numbers to check).
    pub fn checked_targets(&self) -> usize {
        self.targets.iter().filter(|t| t.status.is_ok()).count()
    }

    /// The targets that could not be checked (not ok), with [`Audit::status_counts`] saying why.
    pub fn unchecked_targets(&self) -> usize {
        self.targets.len() - self.checked_targets()
    }

    /// Ok targets that failed the reproduction check.
    pub fn failed_targets(&self) -> usize {
        self.targets.iter().filter(|t| t.failed()).count()
    }

    /// The largest scaled error of a reproduced monomial over the ok targets.
    pub fn max_scaled_error(&self) -> f64 {
        self.targets.iter().map(|t| t.max_scaled_error).fold(0.0, f64::max)
    }

    /// The largest [`TargetReport::observed_constant`].
    pub fn max_observed_constant(&self) -> f64 {
        self.targets
            .iter()
            .map(TargetReport::observed_constant)
            .fold(0.0, f64::max)
    }

    /// How many targets ended with each status, in [`Status::ALL`] order.
    pub fn status_counts(&self) -> Vec<(Status, usize)> {
        Status::ALL
            .iter()
            .map(|&s| (s, self.targets.iter().filter(|t| t.status == s).count()))
            .collect()
    }

    /// The rcond of the targets whose system was formed (rcond > 0).
    pub fn rcond(&self) -> Option<Spread> {
        Spread::of(self.targets.iter().map(|t| t.rcond).filter(|&r| r > 0.0))
    }

    /// The `n` targets with the smallest rcond (those with no system first), worst first.
    pub fn worst_conditioned(&self, n: usize) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.targets.len()).collect();
        order.sort_by(|&a, &b| self.targets[a].rcond.total_cmp(&self.targets[b].rcond).then(a.cmp(&b)));
        order.truncate(n);
        order
    }

    /// `|m₀ − 1|` over all targets.
    pub fn zeroth_moment_defects(&self) -> Option<Spread> {
        Spread::of(self.targets.iter().map(|t| t.moments.zeroth_defect()))
    }

    /// `|m₁|` over all targets.
    pub fn first_moment_defects(&self) -> Option<Spread> {
        Spread::of(self.targets.iter().map(|t| t.moments.first_defect()))
    }

    /// `max |m₂ − μ₂ I| / μ₂` over all targets.
    pub fn second_moment_defects(&self) -> Option<Spread> {
        Spread::of(self.targets.iter().map(|t| t.moments.second_defect(self.mu2, self.dim)))
    }
}

/// The spec the audit runs: the approximator's kernel, order, backend and threshold, corrected,
/// every derivative kept.
fn audit_spec(approx: &Approximator<'_>) -> SystemSpec {
    let mut spec = approx.spec().clone();
    spec.method = Method::Corrected;
    spec.rows = (0..spec.unknowns()).collect();
    spec
}

/// Checks and pads row-major `n × dim` target coordinates.
fn target_points(dim: usize, targets: &[f64]) -> Result<Vec<[f64; 3]>, Error> {
    if !targets.len().is_multiple_of(dim) {
        return Err(Error::TargetDimension {
            expected: dim,
            found: targets.len() % dim,
        });
    }
    targets
        .chunks_exact(dim)
        .enumerate()
        .map(|(index, c)| {
            let mut p = [0.0; 3];
            for (axis, (&v, slot)) in c.iter().zip(&mut p).enumerate() {
                if !v.is_finite() {
                    let what = format!("coordinate {}", ['x', 'y', 'z'][axis]);
                    return Err(Error::NonFinite {
                        what,
                        item: "target",
                        index,
                        value: v,
                    });
                }
                *slot = v;
            }
            Ok(p)
        })
        .collect()
}

/// Per-thread state.
#[derive(Default)]
struct Scratch {
    nb: Neighbourhood,
    local: Neighbourhood,
    ws: Workspace,
    fields: Vec<Vec<f64>>,
    out: Vec<f64>,
    weights: Vec<f64>,
}

/// The shared, per-audit facts.
struct Plan<'a> {
    approx: &'a Approximator<'a>,
    spec: SystemSpec,
    kernel0: Kernel,
    monomials: Vec<MultiIndex>,
    derivatives: Vec<MultiIndex>,
}

impl<'a> Plan<'a> {
    fn new(approx: &'a Approximator<'a>, degree: u32) -> Result<Plan<'a>, Error> {
        let spec = audit_spec(approx);
        let dim = spec.dim();
        Ok(Plan {
            approx,
            kernel0: Kernel::new(spec.kernel.kind(), dim, 0)?,
            monomials: multi_index::up_to(dim, degree),
            derivatives: multi_index::up_to(dim, spec.order),
            spec,
        })
    }

    /// The scaled errors of one target into a fresh [`TargetErrors`].
    fn target(&self, x: &[f64; 3], s: &mut Scratch) -> TargetErrors {
        let dim = self.spec.dim();
        self.approx.neighbourhood(x, &mut s.nb);
        let nb = &s.nb;
        let n = nb.len();
        // The same neighbourhood with local indices, so that the monomial fields have n values.
        s.local.clone_from(nb);
        s.local.index.clear();
        s.local.index.extend(0..n as u32);
        let h = nb.scale;
        let (nm, nd) = (self.monomials.len(), self.derivatives.len());
        s.fields.resize_with(nm, Vec::new);
        let mut max_abs = vec![0.0f64; nm];
        for (b, beta) in self.monomials.iter().enumerate() {
            let field = &mut s.fields[b];
            field.clear();
            field.extend(nb.offset.iter().map(|o| beta.monomial(&o.map(|v| v / h))));
            max_abs[b] = field.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        }
        let refs: Vec<&[f64]> = s.fields.iter().map(Vec::as_slice).collect();
        s.out.clear();
        s.out.resize(nm * nd, 0.0);
        let outcome = system::solve(&s.local, &self.spec, &refs, &mut s.ws, &mut s.out);
        let stencil_outcome = system::stencil(&s.local, &self.spec, &mut s.ws, &mut s.weights);

        let exact = |beta: MultiIndex, alpha: MultiIndex| if alpha == beta { beta.factorial() } else { 0.0 };
        let scaled_error = |b: usize, a: usize, c: f64| {
            let (beta, alpha) = (self.monomials[b], self.derivatives[a]);
            let mut got = c;
            for _ in 0..alpha.degree() {
                got *= h;
            }
            let e = (got - exact(beta, alpha)).abs();
            if max_abs[b] > 0.0 { e / max_abs[b] } else { e }
        };
        let mut evaluate = vec![0.0; nm * nd];
        if outcome.status.is_ok() {
            for b in 0..nm {
                for a in 0..nd {
                    evaluate[b * nd + a] = scaled_error(b, a, s.out[b * nd + a]);
                }
            }
        }
        let mut stencil = vec![0.0; nm * nd];
        if stencil_outcome.status.is_ok() {
            for (b, field) in s.fields.iter().enumerate() {
                for a in 0..nd {
                    let row = &s.weights[a * n..(a + 1) * n];
                    let c: f64 = row.iter().zip(field).map(|(w, f)| w * f).sum();
                    stencil[b * nd + a] = scaled_error(b, a, c);
                }
            }
        }
        TargetErrors {
            status: outcome.status,
            stencil_status: stencil_outcome.status,
            rcond: outcome.rcond.unwrap_or(0.0),
            neighbours: n,
            scale: h,
            monomials: self.monomials.clone(),
            derivatives: self.derivatives.clone(),
            evaluate,
            stencil,
            moments: moments(nb, &self.kernel0, dim),
        }
    }
}

/// The uncorrected kernel's moments over a neighbourhood, `K(x_j − x; h_j) = h_j^{-d} K(·/h_j; 1)`.
fn moments(nb: &Neighbourhood, kernel: &Kernel, dim: usize) -> Moments {
    let mut m = Moments::default();
    let h = nb.scale;
    for j in 0..nb.len() {
        let hj = nb.h[j];
        let o = nb.offset[j];
        let k = kernel.value(&o.map(|v| v / hj)) / hj.powi(dim as i32) * nb.volume[j];
        let y = o.map(|v| v / h);
        m.zeroth += k;
        for a in 0..dim {
            m.first[a] += y[a] * k;
            for b in 0..dim {
                m.second[a][b] += y[a] * y[b] * k;
            }
        }
    }
    m
}

/// The scaled errors of every monomial of degree ≤ `degree` (default: the order) and every
/// derivative at the single target `x`, on both paths: the per-target layer of [`audit`].
pub fn target_errors(approx: &Approximator<'_>, x: &[f64; 3], degree: Option<u32>) -> Result<TargetErrors, Error> {
    let plan = Plan::new(approx, degree.unwrap_or(approx.config().order))?;
    let p = target_points(approx.particles().dim(), &x[..approx.particles().dim()])?;
    Ok(plan.target(&p[0], &mut Scratch::default()))
}

/// Audits `approx` at `targets` (row-major `n × dim`).
pub fn audit(approx: &Approximator<'_>, targets: &[f64], options: &AuditOptions) -> Result<Audit, Error> {
    audit_with_progress(approx, targets, options, &|_| {})
}

/// [`audit`], calling `progress(done)` with the number of targets finished so far.
pub fn audit_with_progress(
    approx: &Approximator<'_>,
    targets: &[f64],
    options: &AuditOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Audit, Error> {
    let order = approx.config().order;
    let degree = options.degree.unwrap_or(order);
    let plan = Plan::new(approx, degree)?;
    let dim = plan.spec.dim();
    let points = target_points(dim, targets)?;
    let mu2 = second_moment(plan.spec.kernel.kind(), dim)?;
    let m = plan.spec.unknowns();
    let (nm, nd) = (plan.monomials.len(), plan.derivatives.len());
    let done = std::sync::atomic::AtomicUsize::new(0);

    // Per chunk of targets: the reports and the per-(β, α) maxima with their targets.
    type Maxima = Vec<(f64, usize)>;
    let chunk = 64;
    let parts: Vec<(Vec<TargetReport>, Maxima)> = points
        .par_chunks(chunk)
        .enumerate()
        .map_init(Scratch::default, |s, (c, xs)| {
            let mut reports = Vec::with_capacity(xs.len());
            let mut maxima: Maxima = vec![(0.0, usize::MAX); nm * nd];
            for (i, x) in xs.iter().enumerate() {
                let t = c * chunk + i;
                let e = plan.target(x, s);
                let ok = e.status.is_ok();
                let kappa = if e.rcond > 0.0 { 1.0 / e.rcond } else { f64::INFINITY };
                let constant = options.constant.unwrap_or_else(|| default_constant(e.neighbours, m));
                let mut worst = None;
                let mut max_err = 0.0f64;
                if ok {
                    for b in 0..nm {
                        for a in 0..nd {
                            let v = e.evaluate[b * nd + a].max(e.stencil[b * nd + a]);
                            let slot = &mut maxima[b * nd + a];
                            if slot.1 == usize::MAX || v > slot.0 {
                                *slot = (v, t);
                            }
                            if plan.monomials[b].degree() <= order && (worst.is_none() || v > max_err) {
                                max_err = v;
                                worst = Some((plan.monomials[b], plan.derivatives[a]));
                            }
                        }
                    }
                }
                reports.push(TargetReport {
                    position: *x,
                    status: e.status,
                    rcond: e.rcond,
                    neighbours: e.neighbours,
                    scale: e.scale,
                    max_scaled_error: max_err,
                    tolerance: constant * f64::EPSILON * kappa,
                    worst,
                    paths_agree: e.status == e.stencil_status,
                    moments: e.moments,
                });
            }
            let total = done.fetch_add(xs.len(), std::sync::atomic::Ordering::Relaxed) + xs.len();
            progress(total);
            (reports, maxima)
        })
        .collect();

    let mut reports = Vec::with_capacity(points.len());
    let mut maxima: Maxima = vec![(0.0, usize::MAX); nm * nd];
    for (r, mx) in parts {
        reports.extend(r);
        for (acc, v) in maxima.iter_mut().zip(mx) {
            if v.1 != usize::MAX && (acc.1 == usize::MAX || v.0 > acc.0) {
                *acc = v;
            }
        }
    }
    let per_monomial = plan
        .monomials
        .iter()
        .enumerate()
        .map(|(b, &beta)| {
            let row = &maxima[b * nd..(b + 1) * nd];
            let worst = row
                .iter()
                .filter(|v| v.1 != usize::MAX)
                .max_by(|x, y| x.0.total_cmp(&y.0));
            MonomialReport {
                monomial: beta,
                reproduced: beta.degree() <= order,
                errors: row.iter().map(|v| v.0).collect(),
                worst_target: worst.map(|v| v.1),
            }
        })
        .collect();
    Ok(Audit {
        dim,
        kernel: plan.spec.kernel.kind(),
        order,
        degree,
        unknowns: m,
        derivatives: plan.derivatives.clone(),
        per_monomial,
        targets: reports,
        mu2,
        constant: options.constant,
    })
}
