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
//! Timing uses only the public API: search is [`ksph::Approximator::neighbourhood`] for every target
//! (in parallel, as the library does it), assembly + solve is [`ksph::Approximator::stencils`] minus the
//! search, apply is [`ksph::Stencils::apply`] for one field. The errors are those of the applied
//! stencils; the amplification indicator Λ̂ (median and max per configuration) is the stencils' own
//! (`Stencils::lambda`, computed with no threshold: reported, never judged), and every status is
//! counted.
//!
//! `--fast-gauss TOL,…` adds rows on the fast Gauss transform (`Backend::FastGauss`), which forms
//! no stencils: they are timed as one [`ksph::Approximator::evaluate`] of every target (the assembly +
//! solve column; no search, apply or Λ̂), their errors are the evaluation's.

pub mod answer;
pub mod measure;
pub mod request;
pub mod synthetic;

use crate::commands::tradeoff::answer::answer;
use crate::commands::tradeoff::measure::measure;
use crate::commands::tradeoff::request::parse_request;
use crate::commands::tradeoff::synthetic::Scene;
use crate::failure::Failure;
use crate::flags::TradeoffArgs;
use crate::output::progress::Progress;
use crate::output::safe_file::{self, refuse_stdout};
use crate::output::table::{fixed, sci};
use crate::output::tradeoff::csv::write_csv;
use crate::output::tradeoff::json::json_report;
use crate::output::tradeoff::svg::figure;
use crate::output::tradeoff::tables::describe_h;
use crate::output::tradeoff::tables::print_tables;
use crate::output::{Need, OutputFile};
use crate::tradeoff_model::HChoice;
use crate::tradeoff_model::Measured;
use crate::tradeoff_model::Region;
use crate::tradeoff_model::stats::Answer;
use ksph::multi_index;
use ksph::{Error, Kernel, Method};
use std::io::Write;
use std::process::ExitCode;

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
