//! The one sequence of `ksph approx`, whatever runs it: check the flags, read the particles, build
//! and check the configuration, pick the targets, open the output, evaluate, sum the statuses up,
//! write. A [`Runner`] supplies the steps that depend on how many processes share the work
//! (reading, evaluating, writing, the summary, the agreement on a failure); everything else is
//! here, once.

use super::checks::{self, Setup, fast_gauss_note, fast_gauss_plan};
use crate::failure::Failure;
use crate::flags::ApproxArgs;
use crate::flags::checks::{Given, config_failure, smoothing};
use crate::input::grid::{Grid, bounding_box};
use crate::input::periodic::{self, BoxChoice};
use crate::input::snapshot::{self, HConvention, Part, Snapshot};
use crate::input::vectors;
use crate::output::csv::{self as csv_output, VectorOutput};
use crate::output::image;
use crate::output::timings::Timings;
use crate::output::{Results, RunInfo};
use ksph::{Approximator, Column, Config, Error, Evaluation, ParticleSet, Smoothing};
use std::process::ExitCode;

/// What one process evaluates: its particles (and their approximator, where it has particles),
/// its fields and targets.
// One process evaluates through the approximator alone; the particles, configuration and
// coordinates are what the distributed evaluation takes.
#[cfg_attr(not(feature = "mpi"), allow(dead_code))]
pub struct Work<'a> {
    pub dim: usize,
    pub particles: &'a ParticleSet,
    /// `None` on a process that holds no particles (it still takes part).
    pub approximator: Option<&'a Approximator<'a>>,
    pub config: &'a Config,
    /// The particles' coordinates, row-major.
    pub coords: &'a [f64],
    pub fields: &'a [&'a [f64]],
    /// Row-major `n × dim`: this process's part of the targets.
    pub targets: &'a [f64],
    /// The targets are the particles themselves (each process's own).
    pub at_particles: bool,
}

/// The steps that differ between one process and many.
pub trait Runner {
    /// Where the results go, opened before the work.
    type Out;

    /// Refuses by name, before any work, what this runner cannot do.
    fn refuse(&self, args: &ApproxArgs) -> Result<(), Failure>;
    /// The outcome of a step that can fail on one process only, agreed by all.
    fn agree<T>(&self, step: Result<T, Failure>) -> Result<T, Failure>;
    /// This process's rows of the particle file.
    fn read(&self, args: &ApproxArgs) -> Result<Snapshot, Failure>;
    /// The particles over every process, given this one's.
    fn total(&self, mine: usize) -> usize;
    /// Which part of the targets (a file's rows, a grid's points) this process evaluates.
    fn part(&self) -> Part;
    /// The particles' bounding box over every process, given this one's.
    fn bounds(&self, mine: Vec<(f64, f64)>) -> Vec<(f64, f64)>;
    /// Prints a note on stderr (once, whatever the number of processes).
    fn note(&self, text: &str);
    /// Opens `--out` (a `.npy` holds one of `quantities`; `.vti` needs a grid).
    fn open(&self, args: &ApproxArgs, grid: bool, quantities: &[String]) -> Result<Self::Out, Failure>;
    /// Evaluates this process's targets; `failure_of` names the flag or line of a library error.
    fn evaluate(&self, work: &Work, failure_of: &dyn Fn(Error) -> Failure) -> Result<Evaluation, Failure>;
    /// The one-line summary of the statuses over every process, and whether every target is ok.
    fn summary(&self, evaluation: &Evaluation, fallback: bool) -> (String, bool);
    /// Writes the results and puts the output in place.
    fn write(&self, out: Self::Out, results: &Results) -> Result<(), Failure>;
    /// The summary on stderr, and with `KSPH_TIMINGS=1` the time of each phase.
    fn report(&self, summary: &str, timings: &Timings);
}

/// The checked particles and what the flags make of them.
struct Prepared {
    periodic: Option<BoxChoice>,
    vectors: Vec<ksph::Vector>,
    smoothing_note: Option<String>,
    grid: Option<Grid>,
    particles: ParticleSet,
    setup: Setup,
}

/// The flags as given, with the box as the run has it (from the flags or a snapshot's header).
fn given_in(args: &ApproxArgs, periodic: Option<&BoxChoice>) -> Given {
    let mut given = args.given();
    if let Some(choice) = periodic {
        given.periodic = Some(choice.source.clone());
    }
    given
}

/// The rows of `part` of row-major `n × dim` coordinates.
fn rows_of(coords: Vec<f64>, dim: usize, part: Part) -> Vec<f64> {
    if part == Part::WHOLE {
        return coords;
    }
    let rows = part.rows(coords.len() / dim);
    coords[rows.start * dim..rows.end * dim].to_vec()
}

/// A stand-in set for a process that holds no particles (never evaluated): it carries the box.
fn stand_in(dim: usize, periodic: Option<&BoxChoice>) -> Result<ParticleSet, Failure> {
    let fail = |e: Error| Failure(e.to_string());
    match periodic {
        Some(choice) => ParticleSet::new(dim, choice.periodic.origin())
            .and_then(|s| s.with_periodic_box(choice.periodic.clone()))
            .map_err(fail),
        None => ParticleSet::new(dim, &vec![0.0; dim]).map_err(fail),
    }
}

/// The box, the vectors, the smoothing, the grid, the particle set and the configuration, each
/// checked against the file (errors at its line and column).
fn prepare(
    args: &ApproxArgs,
    flags: &checks::Flags,
    input: &mut Snapshot,
    total: usize,
    bounds: &[(f64, f64)],
) -> Result<Prepared, Failure> {
    let dim = input.dim;
    let periodic = periodic::parse(&args.periodic, input)?;
    if periodic.is_some() {
        // Only a snapshot's header gets here with --fast-gauss: `--periodic` was refused with the
        // flags.
        checks::fast_gauss_in_a_box(&given_in(args, periodic.as_ref()))?;
    }
    let vectors = vectors::parse(&args.vectors, input)?;
    let (smoothing, smoothing_note) = smoothing(&args.kernel, &args.particles, input.has_smoothing_lengths())?;
    let known_box = periodic.as_ref().map(|c| c.extent.as_slice());
    let grid = Grid::from_args(&args.grid, input, known_box, bounds)?;
    let particles = match (total, input.len()) {
        (0, _) => return Err(input.empty_failure()),
        (_, 0) => stand_in(dim, periodic.as_ref())?,
        _ => {
            let set = input.particle_set(flags.kernel, matches!(smoothing, Smoothing::PerParticle))?;
            // The box from the flags (`--periodic [--box]`) or the snapshot's header.
            periodic::apply(input, set, periodic.as_ref())?
        }
    };
    let setup = checks::setup(args, flags, dim, smoothing, &vectors)?;
    Ok(Prepared {
        periodic,
        vectors,
        smoothing_note,
        grid,
        particles,
        setup,
    })
}

/// Runs `ksph approx` on `runner`.
pub fn drive<R: Runner>(args: &ApproxArgs, runner: &R) -> Result<ExitCode, Failure> {
    // The same checks in every process: they agree without a word.
    let flags = checks::check_flags(args)?;
    runner.refuse(args)?;
    let mut timings = Timings::start();
    let mut input = runner.read(args)?;
    for note in &input.notes {
        runner.note(note);
    }
    let dim = input.dim;
    let plan = match flags.fast_gauss {
        Some(tolerance) => Some(fast_gauss_plan(args, tolerance, dim, flags.order)?),
        None => None,
    };
    let total = runner.total(input.len());
    // A grid spans the particles of every process (unless a box or --extent says otherwise).
    let bounds = match args.grid.grid {
        Some(_) => runner.bounds(bounding_box(&input)),
        None => Vec::new(),
    };
    let prepared = runner.agree(prepare(args, &flags, &mut input, total, &bounds))?;
    let Prepared {
        periodic,
        vectors,
        smoothing_note,
        grid,
        particles,
        setup,
    } = prepared;
    // The library's errors, with the flag or file line they come from.
    let given = given_in(args, periodic.as_ref());
    let failure_of = |e: Error| {
        periodic::support_failure(&args.kernel, &args.periodic, &input, periodic.as_ref(), &e)
            .unwrap_or_else(|| config_failure(&given, e))
    };
    let approximator = match input.len() {
        0 => None,
        _ => Some(Approximator::new(&particles, setup.config.clone()).map_err(failure_of)),
    }
    .transpose();
    let approximator = runner.agree(approximator)?;
    let Setup {
        config,
        columns,
        vector_columns,
        fallback,
    } = setup;

    let columns = columns.unwrap_or_else(|| {
        let all = approximator.as_ref().map_or_else(
            // A process without particles has no approximator: every derivative up to the order.
            || ksph::multi_index::up_to(dim, flags.order),
            |a| a.derivatives(),
        );
        all.into_iter().map(Column::Derivative).collect()
    });
    let field_names = input.field_names();
    let vector_output = VectorOutput {
        vectors: &vectors,
        columns: &vector_columns,
    };
    let extra = csv_output::Extra {
        h_used: flags.adaptive_support,
        order_used: fallback,
    };
    let header = csv_output::header(dim, &field_names, &columns, &vector_output, extra);
    if let Some(name) = csv_output::repeated_name(&header) {
        let at = match input.header_line {
            Some(line) => format!("{}, line {line}", args.particles.display()),
            None => input.describe(),
        };
        return Err(Failure(format!(
            "{at}: the output would have two columns named {name:?} (a field or vector is named like a \
             coordinate, rcond, lambda, h_used, order_used, status or another field's derivative); rename it"
        )));
    }
    // Every output quantity, the vector operators' columns too (`--show vel_curl`, one `.npy`).
    let quantities: Vec<String> = field_names
        .iter()
        .flat_map(|f| columns.iter().map(move |c| c.name(f)))
        .chain(
            vectors
                .iter()
                .flat_map(|v| vector_columns.iter().map(move |c| c.name(v.name(), dim))),
        )
        .collect();
    let shown = image::quantity(&args.grid, grid.as_ref(), &quantities)?;
    // This process's part of the targets; at the particles, its own.
    let part = runner.part();
    let target_coords;
    let targets: &[f64] = match (&args.targets, &grid) {
        (Some(path), _) => {
            target_coords = rows_of(snapshot::read_targets(path, dim, &args.particles)?, dim, part);
            &target_coords
        }
        (None, Some(g)) => {
            target_coords = rows_of(g.targets(), dim, part);
            &target_coords
        }
        (None, None) => &input.coords,
    };
    let at_particles = args.targets.is_none() && grid.is_none();
    // Opened before the work, so that an unwritable path fails at once.
    let out = runner.open(args, grid.is_some(), &quantities)?;
    if let Some(note) = smoothing_note {
        runner.note(&note);
    }
    if let Some(h) = &input.smoothing
        && matches!(config.smoothing, Smoothing::PerParticle)
        && h.convention != HConvention::Ksph
    {
        runner.note(&format!(
            "ksph: note: {} of {}: {}",
            h.source,
            input.describe(),
            h.convention.describe(flags.kernel, dim)
        ));
    }
    // The advice on h/Δx (docs/stability.md, "Recommended h/Δx"), once, before the work: on the
    // particles this process holds (under mpirun rank 0's share, whose spacing is the run's).
    if input.len() > 1
        && let Some(advice) = ksph::advice::check(&particles, &config)
    {
        runner.note(&format!("ksph: warning: {advice}"));
    }
    let generated = approximator
        .as_ref()
        .map_or_else(|| ksph::is_generated(dim, config.order), |a| a.uses_generated_code());
    if let Some(plan) = &plan {
        // Neither the generated nor the reference path: the reference-path note does not apply.
        runner.note(&fast_gauss_note(plan, flags.order));
    } else if !generated {
        runner.note(&format!(
            "note: (d={dim}, k={}) is not generated in this build; using the reference path (slower)",
            config.order
        ));
    }

    timings.mark("read");
    let fields: Vec<&[f64]> = input.fields.iter().map(|f| f.values.as_slice()).collect();
    let work = Work {
        dim,
        particles: &particles,
        approximator: approximator.as_ref(),
        config: &config,
        coords: &input.coords,
        fields: &fields,
        targets,
        at_particles,
    };
    let evaluation = runner.evaluate(&work, &failure_of)?;
    timings.mark("evaluate");

    let (summary, all_ok) = runner.summary(&evaluation, fallback);
    let info_config = approximator.as_ref().map_or(&config, |a| a.config());
    let results = Results {
        dim,
        snapshot: &input,
        field_names: &field_names,
        columns: &columns,
        header: &header,
        targets,
        grid: grid.as_ref(),
        at_particles,
        evaluation: &evaluation,
        vectors: &vector_output,
        extra,
        info: RunInfo::new(args.plain, &input, periodic.as_ref(), info_config, &summary),
    };
    if let (Some(path), Some(grid), Some(shown)) = (&args.grid.image, &grid, shown) {
        image::render_results(path, grid, &results, shown)?;
    }
    runner.write(out, &results)?;
    timings.mark("write");
    runner.report(&summary, &timings);
    Ok(if args.strict && !all_ok {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
