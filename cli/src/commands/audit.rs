//! `ksph audit`: the reproducing-polynomial audit of [`ksph::audit`] on the user's own particle
//! files. It reads the files exactly as `ksph approx` does (the same checks, the same messages),
//! runs the library audit, and reports it as text or one JSON object, optionally with the
//! per-target figures as a VTK unstructured grid (`--vtu`, points with point data, which ParaView
//! opens) and, for 2-D layouts, an SVG map of the moment defects, rcond and the amplification
//! indicator Λ̂ (`--plot`). Λ̂ per target comes from the library's evaluate path with no field
//! (`Evaluation::lambda`, the same number `ksph approx --lambda` writes in its `lambda` column);
//! the audit always computes it, whatever it costs, and judges it like `approx --lambda`.

use crate::failure::Failure;
use crate::flags::AuditArgs;
use crate::flags::checks;
use crate::input::csv_input::{ParticleFile, read_targets};
use crate::output::audit::{Amplification, map_svg, write_vtu};
use crate::output::progress::Progress;
use crate::output::safe_file::{self, refuse_stdout};
use crate::output::table::{Table, sci};
use crate::output::{Need, OutputFile};
use ksph::approximator::MAX_ORDER;
use ksph::audit::{self, Audit, AuditOptions, Spread, Verdict};
use ksph::{Approximator, Config, MultiIndex, Smoothing};
use serde_json::{Map, Value, json};
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

/// How many failing targets the report lists.
const LISTED_FAILURES: usize = 10;

/// `Evaluation::lambda` of each target, from the evaluate path with no field.
fn amplification_of(approx: &Approximator<'_>, targets: &[f64]) -> Result<Amplification, Failure> {
    let eval = approx.evaluate(targets, &[]).map_err(|e| Failure(e.to_string()))?;
    Ok(Amplification {
        values: (0..eval.len()).map(|t| eval.lambda(t)).collect(),
        threshold: approx.spec().lambda_max,
    })
}

fn position(p: &[f64; 3], dim: usize) -> String {
    let c: Vec<String> = p[..dim].iter().map(|v| format!("{v}")).collect();
    format!("({})", c.join(", "))
}

fn monomial_name(b: MultiIndex) -> String {
    if b.degree() == 0 { "1".into() } else { b.letters() }
}

fn spread_json(s: Option<Spread>) -> Value {
    match s {
        Some(s) => json!({ "min": s.min, "median": s.median, "max": s.max }),
        None => json!({ "min": null, "median": null, "max": null }),
    }
}

fn smoothing_json(s: Smoothing) -> Value {
    match s {
        Smoothing::Fixed(h) => json!({ "kind": "fixed", "h": h }),
        Smoothing::PerParticle => json!({ "kind": "per_particle" }),
        Smoothing::Adaptive { neighbours } => json!({ "kind": "adaptive", "neighbors": neighbours }),
        // `Smoothing` may grow (it is non-exhaustive): a new kind is named, never dropped.
        other => json!({ "kind": format!("{other:?}") }),
    }
}

fn describe_smoothing(s: Smoothing) -> String {
    match s {
        Smoothing::Fixed(h) => format!("fixed h = {h}"),
        Smoothing::PerParticle => "per-particle h (the h column)".into(),
        Smoothing::Adaptive { neighbours } => format!("adaptive h, {neighbours} neighbours"),
        other => format!("{other:?}"),
    }
}

fn failing(a: &Audit) -> Vec<usize> {
    (0..a.targets.len()).filter(|&t| a.targets[t].failed()).collect()
}

/// The statuses of the targets that could not be checked: `12 too_few_neighbors, 8 ill_conditioned`.
fn unchecked_statuses(a: &Audit) -> String {
    let parts: Vec<String> = a
        .status_counts()
        .into_iter()
        .filter(|&(s, n)| !s.is_ok() && n > 0)
        .map(|(s, n)| format!("{n} {}", s.name()))
        .collect();
    parts.join(", ")
}

fn constant_text(a: &Audit) -> String {
    match a.constant {
        Some(c) => format!("C = {c}"),
        None => "C = n + 4M".into(),
    }
}

fn json_report(a: &Audit, lambda: &Amplification, smoothing: Smoothing, worst: usize) -> Value {
    let statuses: Map<String, Value> = a
        .status_counts()
        .into_iter()
        .map(|(s, n)| (s.name().into(), json!(n)))
        .collect();
    let worst_list: Vec<Value> = a
        .worst_conditioned(worst)
        .into_iter()
        .map(|t| {
            let r = &a.targets[t];
            json!({ "target": t, "position": &r.position[..a.dim], "rcond": r.rcond, "status": r.status.name(), "neighbours": r.neighbours })
        })
        .collect();
    let per_monomial: Vec<Value> = a
        .per_monomial
        .iter()
        .map(|m| {
            let errors: Map<String, Value> = a
                .derivatives
                .iter()
                .zip(&m.errors)
                .map(|(d, &e)| (d.column_name("f"), json!(e)))
                .collect();
            json!({
                "monomial": monomial_name(m.monomial), "degree": m.monomial.degree(), "reproduced": m.reproduced,
                "max_scaled_error": m.max(), "worst_target": m.worst_target, "errors": errors,
            })
        })
        .collect();
    let failures: Vec<Value> = failing(a)
        .into_iter()
        .take(LISTED_FAILURES)
        .map(|t| {
            let r = &a.targets[t];
            json!({
                "target": t, "position": &r.position[..a.dim], "max_scaled_error": r.max_scaled_error,
                "tolerance": if r.tolerance.is_finite() { json!(r.tolerance) } else { Value::Null },
                "monomial": r.worst.map(|w| monomial_name(w.0)), "derivative": r.worst.map(|w| w.1.column_name("f")),
                "paths_agree": r.paths_agree,
            })
        })
        .collect();
    let rcond = a.rcond();
    let q = lambda.quantiles();
    let lambda_worst: Vec<Value> = lambda
        .largest(worst)
        .into_iter()
        .map(|t| {
            let r = &a.targets[t];
            json!({ "target": t, "position": &r.position[..a.dim], "lambda": lambda.at(t), "status": r.status.name(), "neighbours": r.neighbours })
        })
        .collect();
    json!({
        "passed": a.passed(),
        "verdict": a.verdict().name(),
        "targets": a.targets.len(),
        "checked_targets": a.checked_targets(),
        "failed_targets": a.failed_targets(),
        "not_ok_targets": a.unchecked_targets(),
        "statuses": statuses,
        "max_scaled_error": a.max_scaled_error(),
        "max_observed_constant": a.max_observed_constant(),
        "tolerance": {
            "formula": "C * eps * kappa_1(A_hat)",
            "constant": match a.constant { Some(c) => json!(c), None => json!("n + 4M") },
            "epsilon": f64::EPSILON,
        },
        "rcond": {
            "min": rcond.map(|s| s.min), "median": rcond.map(|s| s.median), "max": rcond.map(|s| s.max),
            "worst": worst_list,
        },
        "lambda": {
            "min": q.map(|q| q.spread.min), "median": q.map(|q| q.spread.median), "p99": q.map(|q| q.p99),
            "max": q.map(|q| q.spread.max),
            "threshold": if lambda.threshold.is_finite() { json!(lambda.threshold) } else { json!("inf") },
            "worst": lambda_worst,
        },
        "per_monomial": per_monomial,
        "monomials": "y^beta with y = (x - x_t)/H, the target's scaled coordinates",
        "moments": {
            "mu2": a.mu2,
            "zeroth": spread_json(a.zeroth_moment_defects()),
            "first": spread_json(a.first_moment_defects()),
            "second": spread_json(a.second_moment_defects()),
        },
        "failures": failures,
        "dim": a.dim,
        "kernel": a.kernel.name(),
        "order": a.order,
        "degree": a.degree,
        "unknowns": a.unknowns,
        "smoothing": smoothing_json(smoothing),
    })
}

fn text_report(
    a: &Audit,
    lambda: &Amplification,
    smoothing: Smoothing,
    source: &str,
    worst: usize,
    out: &mut dyn Write,
) -> std::io::Result<()> {
    writeln!(
        out,
        "ksph audit: {} targets ({source}), {}-D, {} kernel, order {} (M = {}), {}",
        a.targets.len(),
        a.dim,
        a.kernel,
        a.order,
        a.unknowns,
        describe_smoothing(smoothing)
    )?;
    writeln!(
        out,
        "monomials y^β, |β| ≤ {}, in each target's scaled coordinates y = (x − x_t)/H; scaled error\n\
         |H^|α| D^α − β! δ_αβ| / max_j |y_j^β| on the evaluate and stencil paths; tolerance C ε κ₁(Â), {}.",
        a.degree,
        constant_text(a)
    )?;
    let counts: Vec<String> = a
        .status_counts()
        .into_iter()
        .filter(|&(s, n)| s.is_ok() || n > 0)
        .map(|(s, n)| format!("{n} {}", s.name()))
        .collect();
    writeln!(out, "statuses: {}", counts.join(", "))?;
    let errors = || {
        format!(
            "max scaled error {}, largest observed C = {:.2}",
            sci(Some(a.max_scaled_error())),
            a.max_observed_constant()
        )
    };
    match a.verdict() {
        Verdict::Passed => writeln!(out, "reproduction: PASSED at every ok target; {}", errors())?,
        Verdict::PassedPartly { checked, unchecked } => writeln!(
            out,
            "reproduction: PASSED on {checked} of {} targets; {unchecked} could not be checked ({}); {}",
            a.targets.len(),
            unchecked_statuses(a),
            errors()
        )?,
        Verdict::NothingChecked { targets } => writeln!(
            out,
            "reproduction: NOT CHECKED: checked 0 of {targets} targets{}; no target is ok, so no reproduction was verified",
            if targets == 0 {
                String::new()
            } else {
                format!(" ({})", unchecked_statuses(a))
            }
        )?,
        // `Verdict` may grow (it is non-exhaustive): anything else is reported as a failure.
        v => {
            let bad = failing(a);
            let unchecked = match v {
                Verdict::Failed { unchecked, .. } if unchecked > 0 => {
                    format!("; {unchecked} could not be checked ({})", unchecked_statuses(a))
                }
                _ => String::new(),
            };
            writeln!(
                out,
                "reproduction: FAILED at {} of {} ok targets{unchecked}:",
                bad.len(),
                a.checked_targets()
            )?;
            for &t in bad.iter().take(LISTED_FAILURES) {
                let r = &a.targets[t];
                let (b, d) = r
                    .worst
                    .map(|w| (monomial_name(w.0), w.1.column_name("f")))
                    .unwrap_or_default();
                writeln!(
                    out,
                    "  target {t} at {}: {d} of y^{b} off by {} > {} (rcond {}){}",
                    position(&r.position, a.dim),
                    sci(Some(r.max_scaled_error)),
                    sci(Some(r.tolerance)),
                    sci(Some(r.rcond)),
                    if r.paths_agree {
                        ""
                    } else {
                        "; the stencil path's status differs"
                    }
                )?;
            }
        }
    }
    writeln!(out, "\nper monomial: max over the ok targets of the scaled error")?;
    let mut header = vec!["monomial".to_string()];
    header.extend(a.derivatives.iter().map(|d| d.column_name("f")));
    header.push("worst target".into());
    let mut t = Table::new(header);
    for m in &a.per_monomial {
        let mut cells = vec![if m.reproduced {
            monomial_name(m.monomial)
        } else {
            format!("{} (truncation)", monomial_name(m.monomial))
        }];
        cells.extend(m.errors.iter().map(|&e| sci(Some(e))));
        cells.push(m.worst_target.map_or("—".into(), |t| t.to_string()));
        t.row(cells);
    }
    write!(out, "{}", t.render())?;
    match a.rcond() {
        Some(s) => writeln!(
            out,
            "\nrcond = 1/κ₁(Â): min {}, median {}, max {}",
            sci(Some(s.min)),
            sci(Some(s.median)),
            sci(Some(s.max))
        )?,
        None => writeln!(out, "\nrcond: no target formed a system")?,
    }
    for t in a.worst_conditioned(worst) {
        let r = &a.targets[t];
        writeln!(
            out,
            "  target {t} at {}: rcond {}, {}, {} neighbours",
            position(&r.position, a.dim),
            sci(Some(r.rcond)),
            r.status,
            r.neighbours
        )?;
    }
    let threshold = if lambda.threshold.is_finite() {
        sci(Some(lambda.threshold))
    } else {
        "inf".into()
    };
    match lambda.quantiles() {
        Some(q) => writeln!(
            out,
            "\nΛ̂ = max_α H^|α| Σ_j |φ_αj| (amplification; unstable_stencil above {threshold}): min {}, median {}, 99 % {}, max {}",
            sci(Some(q.spread.min)),
            sci(Some(q.spread.median)),
            sci(Some(q.p99)),
            sci(Some(q.spread.max))
        )?,
        None => writeln!(out, "\nΛ̂: no target formed weights")?,
    }
    for t in lambda.largest(worst) {
        let r = &a.targets[t];
        writeln!(
            out,
            "  target {t} at {}: Λ̂ {}, {}, {} neighbours",
            position(&r.position, a.dim),
            sci(lambda.at(t)),
            r.status,
            r.neighbours
        )?;
    }
    writeln!(
        out,
        "\nmoment defects of the uncorrected kernel over the targets (continuum values 1, 0, μ₂ = {:.6} h²)",
        a.mu2
    )?;
    let mut t = Table::new(["defect", "min", "median", "max"]);
    for (name, s) in [
        ("|Σ K ΔΩ − 1|", a.zeroth_moment_defects()),
        ("|Σ (x_j − x) K ΔΩ| / h", a.first_moment_defects()),
        ("max |m₂ − μ₂ I| / μ₂", a.second_moment_defects()),
    ] {
        t.row([
            name.to_string(),
            sci(s.map(|s| s.min)),
            sci(s.map(|s| s.median)),
            sci(s.map(|s| s.max)),
        ]);
    }
    write!(out, "{}", t.render())?;
    Ok(())
}

/// The per-target figures as a VTK XML unstructured grid (`.vtu`) of vertices: one vertex cell
/// per target, the figures as point data (status as the active scalars), inline binary arrays.
fn extension_is(path: &Path, ext: &str) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

/// The configuration the flags make with `smoothing`: the audit always reports Λ̂, whose cost does
/// not matter for a diagnosis.
fn audit_config(args: &AuditArgs, kernel: ksph::KernelKind, smoothing: Smoothing) -> Config {
    let mut config = Config::new(kernel, args.order, smoothing).amplification(true);
    if let Some(x) = args.rcond_min {
        config = config.rcond_min(x);
    }
    if let Some(x) = args.lambda_max {
        config = config.lambda_max(x);
    }
    config
}

pub fn run(args: &AuditArgs) -> Result<ExitCode, Failure> {
    let given = args.given();
    let kernel = checks::kernel(&args.kernel)?;
    // The library's checks of the flags, before any file is read.
    audit_config(args, kernel, checks::flag_smoothing(&args.kernel))
        .check()
        .map_err(|e| checks::config_failure(&given, e))?;
    if let Some(d) = args.degree
        && d > MAX_ORDER
    {
        return Err(Failure(format!(
            "--degree {d}: monomials are audited up to degree {MAX_ORDER}"
        )));
    }
    if let Some(c) = args.constant
        && !(c.is_finite() && c >= 0.0)
    {
        return Err(Failure(format!("--constant {c}: must be finite and ≥ 0")));
    }
    // Standard output carries the report: `-` is refused by name, never taken for a file name.
    for (flag, path) in [("--vtu", &args.vtu), ("--plot", &args.plot)] {
        if let Some(p) = path {
            refuse_stdout(flag, p, "it carries the report")?;
        }
    }
    if let Some(p) = &args.vtu
        && !extension_is(p, "vtu")
    {
        return Err(Failure(format!(
            "--vtu {}: the file name must end in .vtu",
            p.display()
        )));
    }
    let file = ParticleFile::read(&args.particles)?;
    if args.plot.is_some() && file.dim != 2 {
        return Err(Failure(format!(
            "--plot: the map is drawn for 2-D particles only, and {} is {}-D",
            args.particles.display(),
            file.dim
        )));
    }
    let particles = file.particle_set()?;
    let (smoothing, note) = checks::smoothing(&args.kernel, &args.particles, file.has_smoothing_lengths())?;
    let config = audit_config(args, kernel, smoothing);
    let approximator = Approximator::new(&particles, config).map_err(|e| checks::config_failure(&given, e))?;
    let target_coords;
    let (targets, source): (&[f64], String) = match &args.targets {
        Some(path) => {
            target_coords = read_targets(path, file.dim, &args.particles)?;
            (&target_coords, path.display().to_string())
        }
        None => (&file.coords, format!("the particles of {}", args.particles.display())),
    };
    // Opened before the work, so that an unwritable path fails at once.
    let vtu_out = args
        .vtu
        .as_deref()
        .map(|p| OutputFile::create("--vtu", p, Need::Stream))
        .transpose()?;
    let plot_out = args
        .plot
        .as_deref()
        .map(|p| OutputFile::create("--plot", p, Need::Stream))
        .transpose()?;
    if let Some(note) = note {
        eprintln!("{note}");
    }
    let options = AuditOptions {
        degree: args.degree,
        constant: args.constant,
    };
    // A target costs the audit several solves: counted four times, the bar shows from 5000 targets.
    let progress = Progress::new(targets.len() / file.dim * 4);
    let report = audit::audit_with_progress(&approximator, targets, &options, &|done| progress.update(done * 4))
        .map_err(|e| Failure(e.to_string()))?;
    let lambda = amplification_of(&approximator, targets)?;
    progress.finish();

    let mut so = safe_file::stdout();
    let io = |e: std::io::Error| Failure(format!("cannot write to stdout: {e}"));
    if args.json {
        let v = json_report(&report, &lambda, smoothing, args.worst);
        serde_json::to_writer_pretty(&mut so, &v).map_err(|e| Failure(format!("cannot write to stdout: {e}")))?;
        writeln!(so).map_err(io)?;
    } else {
        text_report(&report, &lambda, smoothing, &source, args.worst, &mut so).map_err(io)?;
    }
    so.flush().map_err(io)?;
    if let Some(out) = vtu_out {
        write_vtu(&report, &lambda, out)?;
    }
    if let Some(mut out) = plot_out {
        let svg = map_svg(&report, &lambda, &source).map_err(Failure)?;
        out.write_all(svg.as_bytes()).map_err(|e| out.cannot(&e))?;
        out.commit()?;
    }
    // 0 only when something was checked and nothing failed; --strict also wants every target ok.
    let verdict = report.verdict();
    Ok(if verdict.passed_everywhere() || (verdict.passed() && !args.strict) {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
