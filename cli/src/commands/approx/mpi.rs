//! `mpirun -np P ksph approx …` (feature `mpi`, docs/distributed.md): the same arguments and
//! the same output file as one process, through the same driver. This runner supplies what
//! differs: each rank reads a contiguous share of the particle CSV (byte ranges cut at line
//! starts) or of an HDF5 snapshot's rows, and its part of the targets (of a `--targets` file's
//! rows, of a grid's points, or its own particles); `ksph::distributed` decomposes, exchanges and
//! evaluates with the unchanged pipeline and gives each rank its targets' results; the ranks then
//! write their rows at once (each into a file of its own, then copied to its byte offset, the
//! sizes of the ranks before it) into a temporary file that rank 0 renames once every rank has
//! succeeded.
//!
//! Every step that can fail on one rank ends in an agreement: the lowest failing rank's message
//! is printed once (by rank 0) and every rank exits non-zero. A panic aborts the whole job
//! (`MPI_Abort`) after printing its message, so that no rank waits forever.

use super::checks::summary_of;
use super::driver::{Runner, Work, drive};
use crate::failure::{EXIT_BAD_INPUT, Failure};
use crate::flags::ApproxArgs;
use crate::input::snapshot::{self, Format, Part, Snapshot, format_of};
use crate::output::csv as csv_output;
use crate::output::timings::Timings;
use crate::output::{Need, OutputFile, OutputFormat, Results};
use ksph::distributed::{DistributedError, Share, Stats};
use ksph::{Error, Evaluation, Smoothing, Status};
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::{Communicator, CommunicatorCollectives, Root};
use std::cell::RefCell;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Whether this process was started by an MPI launcher (`mpirun`, `srun`): then `ksph approx`
/// runs distributed, even with one rank.
pub fn launched() -> bool {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"]
        .iter()
        .any(|v| std::env::var_os(v).is_some())
}

/// Runs `ksph approx` on every rank of the world.
pub fn run(args: &ApproxArgs) -> ExitCode {
    let Some(universe) = mpi::initialize() else {
        eprintln!("ksph: error: MPI could not be initialised");
        return ExitCode::from(EXIT_BAD_INPUT);
    };
    let world = universe.world();
    // A panic on one rank would leave the others waiting in a collective: print it, then end
    // the whole job.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        hook(info);
        let rank = SimpleCommunicator::world().rank();
        eprintln!("ksph: error: rank {rank} panicked; aborting the MPI job");
        SimpleCommunicator::world().abort(101);
    }));
    // One rayon thread per rank unless RAYON_NUM_THREADS says otherwise: the ranks are the
    // parallelism (P ranks × all cores each would oversubscribe the machine). The results do not
    // depend on the thread count.
    if world.size() > 1 && std::env::var_os("RAYON_NUM_THREADS").is_none() {
        let _ = rayon::ThreadPoolBuilder::new().num_threads(1).build_global();
    }
    let runner = Mpi {
        rank: world.rank() as usize,
        ranks: world.size() as usize,
        world,
        stats: RefCell::new(None),
    };
    let code = match drive(args, &runner) {
        Ok(code) => code,
        Err(Failure(message)) => {
            if runner.rank == 0 {
                eprintln!("ksph: error: {message}");
            }
            ExitCode::from(EXIT_BAD_INPUT)
        }
    };
    // Every rank has agreed on the outcome; MPI is finalised when `universe` drops.
    drop(universe);
    code
}

/// Every rank of the world, each with its share of the particles.
struct Mpi {
    world: SimpleCommunicator,
    rank: usize,
    ranks: usize,
    /// The distributed evaluation's statistics, for the timings.
    stats: RefCell<Option<Stats>>,
}

/// Rank 0's temporary output file (`None` on the other ranks) and its path, known to every rank.
struct Output {
    atomic: Option<OutputFile>,
    temp_path: PathBuf,
    out: PathBuf,
}

impl Runner for Mpi {
    type Out = Output;

    fn refuse(&self, args: &ApproxArgs) -> Result<(), Failure> {
        unsupported(args)
    }

    fn agree<T>(&self, step: Result<T, Failure>) -> Result<T, Failure> {
        agree(&self.world, step)
    }

    /// A CSV's byte range (its line numbers counted from the ranks before it), or an HDF5
    /// snapshot's part of the rows.
    fn read(&self, args: &ApproxArgs) -> Result<Snapshot, Failure> {
        let format = format_of(&args.input, &args.particles)?;
        match format {
            Format::Csv => {
                let bytes = self.agree(
                    read_share(&args.particles, self.rank, self.ranks)
                        .map_err(|e| Failure(format!("cannot read {}: {e}", args.particles.display()))),
                )?;
                let mut before = 0u64;
                self.world
                    .exclusive_scan_into(&bytes.newlines, &mut before, SystemOperation::sum());
                if self.rank == 0 {
                    before = 0;
                }
                let input = snapshot::csv_share(&args.particles, &args.input, &bytes.data, bytes.gap, before);
                drop(bytes);
                self.agree(input)
            }
            Format::Swift | Format::Gadget | Format::Pysph if cfg!(feature = "hdf5") => {
                let part = Part {
                    index: self.rank,
                    count: self.ranks,
                };
                self.agree(snapshot::read(&args.particles, &args.input, part))
            }
            _ => Err(Failure(format!(
                "{}: {} files are not read under MPI yet (CSV and HDF5 snapshots are; docs/distributed.md)",
                args.particles.display(),
                format.name()
            ))),
        }
    }

    fn total(&self, mine: usize) -> usize {
        let mut total = 0u64;
        self.world
            .all_reduce_into(&(mine as u64), &mut total, SystemOperation::sum());
        total as usize
    }

    fn part(&self) -> Part {
        Part {
            index: self.rank,
            count: self.ranks,
        }
    }

    fn bounds(&self, mine: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
        let (lo, hi): (Vec<f64>, Vec<f64>) = mine.into_iter().unzip();
        let (mut lowest, mut highest) = (vec![0.0; lo.len()], vec![0.0; hi.len()]);
        self.world
            .all_reduce_into(&lo[..], &mut lowest[..], SystemOperation::min());
        self.world
            .all_reduce_into(&hi[..], &mut highest[..], SystemOperation::max());
        lowest.into_iter().zip(highest).collect()
    }

    fn note(&self, text: &str) {
        if self.rank == 0 {
            eprintln!("{text}");
        }
    }

    /// Rank 0 opens the temporary file at once, so that an unwritable path fails before any work;
    /// every rank learns its name.
    fn open(&self, args: &ApproxArgs, _grid: bool, _quantities: &[String]) -> Result<Output, Failure> {
        let out = args.out.clone().expect("checked by `unsupported`");
        let atomic = self.agree(if self.rank == 0 {
            OutputFile::create("--out", &out, Need::File).map(Some)
        } else {
            Ok(None)
        })?;
        let root = self.world.process_at_rank(0);
        let mut temp = atomic
            .as_ref()
            .map_or_else(Vec::new, |a| a.temp_path().as_os_str().as_encoded_bytes().to_vec());
        let mut temp_len = temp.len() as u64;
        root.broadcast_into(&mut temp_len);
        temp.resize(temp_len as usize, 0);
        root.broadcast_into(&mut temp[..]);
        let temp_path = PathBuf::from(String::from_utf8_lossy(&temp).into_owned());
        Ok(Output { atomic, temp_path, out })
    }

    fn evaluate(&self, work: &Work, failure_of: &dyn Fn(Error) -> Failure) -> Result<Evaluation, Failure> {
        let share = Share {
            dim: work.dim,
            coords: work.coords,
            volumes: Some(work.particles.volumes()),
            smoothing_lengths: work
                .particles
                .smoothing_lengths()
                .filter(|_| matches!(work.config.smoothing, Smoothing::PerParticle)),
            fields: work.fields,
        };
        let periodic = work.particles.periodic_box();
        let result = if work.at_particles {
            ksph::distributed::evaluate_at_particles(&self.world, &share, periodic, work.config)
        } else {
            ksph::distributed::evaluate_at(&self.world, &share, work.targets, periodic, work.config)
        };
        let (evaluation, stats) = self.agree(result.map_err(|e| match e {
            DistributedError::Here(e) => failure_of(e),
            DistributedError::Elsewhere { rank } => Failure(format!("rank {rank} failed")),
        }))?;
        *self.stats.borrow_mut() = Some(stats);
        Ok(evaluation)
    }

    /// The counts summed over every rank.
    fn summary(&self, evaluation: &Evaluation, fallback: bool) -> (String, bool) {
        let mut counts: Vec<u64> = evaluation.status_counts().iter().map(|&(_, n)| n as u64).collect();
        counts.push(evaluation.lower_order_count() as u64);
        counts.push(evaluation.len() as u64);
        let mut sums = vec![0u64; counts.len()];
        self.world
            .all_reduce_into(&counts[..], &mut sums[..], SystemOperation::sum());
        let by_status: Vec<(Status, usize)> = Status::ALL.iter().zip(&sums).map(|(&s, &n)| (s, n as usize)).collect();
        let lower = sums[Status::ALL.len()] as usize;
        let targets = sums[Status::ALL.len() + 1] as usize;
        let all_ok = by_status.iter().all(|&(s, n)| s.is_ok() || n == 0);
        (summary_of(&by_status, lower, targets, fallback), all_ok)
    }

    /// The rows of every rank at once: each formats its rows (rank 0 with the header) into a file
    /// of its own beside rank 0's temporary file, then copies them (the kernel's
    /// `copy_file_range`, no formatting again) into the temporary file at its offset, the bytes of
    /// the ranks before it; rank 0 renames it once every rank has succeeded.
    fn write(&self, out: Output, results: &Results) -> Result<(), Failure> {
        let rank = self.rank;
        fault(rank);
        let part = PathBuf::from(format!("{}.rank{rank}", out.temp_path.display()));
        let formatted = (|| -> std::io::Result<u64> {
            let mut file = std::io::BufWriter::new(std::fs::File::create(&part)?);
            // Rank 0's part begins with the header.
            csv_output::write_part(
                &mut file,
                (rank == 0).then_some(results.header),
                results.dim,
                results.columns,
                results.vectors,
                results.targets,
                results.evaluation,
                results.extra,
            )?;
            file.flush()?;
            Ok(file.get_ref().metadata()?.len())
        })();
        let cannot = |e: std::io::Error| Failure(format!("cannot write {}: {e}", out.out.display()));
        let size = self.agree(formatted.map_err(cannot))?;
        let mut at = 0u64;
        self.world.exclusive_scan_into(&size, &mut at, SystemOperation::sum());
        if rank == 0 {
            at = 0;
        }
        let copied = (|| -> std::io::Result<()> {
            let mut from = std::fs::File::open(&part)?;
            let mut to = std::fs::OpenOptions::new().write(true).open(&out.temp_path)?;
            to.seek(SeekFrom::Start(at))?;
            std::io::copy(&mut from, &mut to)?;
            to.sync_data()
        })();
        let _ = std::fs::remove_file(&part);
        self.agree(copied.map_err(cannot))?;
        let committed = match out.atomic {
            Some(a) => a.commit(),
            None => Ok(()),
        };
        self.agree(committed)
    }

    fn report(&self, summary: &str, timings: &Timings) {
        let stats = self.stats.borrow().clone().unwrap_or_default();
        report(
            &self.world,
            timings.seconds("read"),
            timings.seconds("write"),
            &stats,
            summary,
        );
    }
}

/// Agreement: if any rank failed, every rank returns the lowest failing rank's message.
fn agree<T>(world: &SimpleCommunicator, r: Result<T, Failure>) -> Result<T, Failure> {
    let size = world.size();
    let mine = if r.is_err() { world.rank() } else { size };
    let mut first = size;
    world.all_reduce_into(&mine, &mut first, SystemOperation::min());
    if first == size {
        return r;
    }
    let root = world.process_at_rank(first);
    let mut message = match &r {
        Err(Failure(m)) if world.rank() == first => m.clone().into_bytes(),
        _ => Vec::new(),
    };
    let mut len = message.len() as u64;
    root.broadcast_into(&mut len);
    message.resize(len as usize, 0);
    root.broadcast_into(&mut message[..]);
    let text = String::from_utf8_lossy(&message).into_owned();
    let text = if world.size() > 1 {
        format!("{text} (rank {first} of {})", world.size())
    } else {
        text
    };
    Err(Failure(text))
}

/// The flags and inputs the distributed run does not take yet, refused by name.
fn unsupported(args: &ApproxArgs) -> Result<(), Failure> {
    let refuse = |what: &str| {
        Err(Failure(format!(
            "{what} is not supported under MPI yet (docs/distributed.md); run ksph approx as one process"
        )))
    };
    if let Some(tolerance) = args.fast_gauss {
        // The distributed evaluation sums over whole ghost cells of the direct kernel's support;
        // the transform would need every rank's clusters.
        return refuse(&format!("--fast-gauss {tolerance:e}"));
    }
    if args.grid.image.is_some() {
        // The map is drawn from every target at once.
        return refuse("--image");
    }
    match args.out.as_deref() {
        None => return refuse("output to stdout (give --out O.csv)"),
        Some(p) if p == Path::new("-") => return refuse("output to stdout (give --out O.csv)"),
        Some(p) if OutputFormat::of(p) != OutputFormat::Csv => {
            return refuse(&format!("--out {} (only .csv output)", p.display()));
        }
        _ => {}
    }
    Ok(())
}

/// Line starts cut the file into `ranks` shares of about equal bytes after the header: the
/// header (up to and including its newline), this rank's byte range and the number of lines
/// before it that follow the header.
struct ShareBytes {
    data: Vec<u8>,
    /// Where the header ends in `data`.
    gap: usize,
    /// Newlines in this share (for the line numbers of the ranks after it).
    newlines: u64,
}

fn read_share(path: &Path, rank: usize, ranks: usize) -> std::io::Result<ShareBytes> {
    let mut file = std::fs::File::open(path)?;
    let len = file.metadata()?.len();
    // The header: the first line.
    let mut header = Vec::new();
    let mut chunk = [0u8; 65536];
    loop {
        let n = file.read(&mut chunk)?;
        if n == 0 {
            break;
        }
        if let Some(i) = chunk[..n].iter().position(|&c| c == b'\n') {
            header.extend_from_slice(&chunk[..=i]);
            break;
        }
        header.extend_from_slice(&chunk[..n]);
    }
    let start = header.len() as u64;
    // The first line start at or after byte `b`.
    let mut line_start = |b: u64| -> std::io::Result<u64> {
        if b <= start {
            return Ok(start);
        }
        if b >= len {
            return Ok(len);
        }
        file.seek(SeekFrom::Start(b - 1))?;
        let mut at = b - 1;
        loop {
            let n = file.read(&mut chunk)?;
            if n == 0 {
                return Ok(len);
            }
            if let Some(i) = chunk[..n].iter().position(|&c| c == b'\n') {
                return Ok(at + i as u64 + 1);
            }
            at += n as u64;
        }
    };
    let body = len - start;
    let nominal = |r: usize| start + (body as u128 * r as u128 / ranks as u128) as u64;
    let (a, b) = (line_start(nominal(rank))?, line_start(nominal(rank + 1))?);
    let mut data = header;
    let gap = data.len();
    data.resize(gap + (b - a) as usize, 0);
    file.seek(SeekFrom::Start(a))?;
    file.read_exact(&mut data[gap..])?;
    let newlines = data[gap..].iter().filter(|&&c| c == b'\n').count() as u64;
    Ok(ShareBytes { data, gap, newlines })
}

/// `KSPH_MPI_FAULT=panic@R` or `kill@R`: rank `R` panics, or kills itself (SIGKILL), after the
/// evaluation and before any row is written, with rank 0's temporary output file open: the fault
/// tests (`cli/tests/mpi.rs`) check that the job then ends non-zero and leaves no output file.
fn fault(rank: usize) {
    let Some(spec) = std::env::var_os("KSPH_MPI_FAULT") else {
        return;
    };
    let spec = spec.to_string_lossy();
    let Some((what, at)) = spec.split_once('@') else { return };
    if at.parse::<usize>().ok() != Some(rank) {
        return;
    }
    match what {
        "panic" => panic!("KSPH_MPI_FAULT: rank {rank} panics"),
        "kill" => {
            let _ = std::process::Command::new("kill")
                .args(["-KILL", &std::process::id().to_string()])
                .status();
            std::thread::sleep(std::time::Duration::from_secs(60));
        }
        _ => {}
    }
}

/// The summary on rank 0, and with `KSPH_TIMINGS=1` the time split (the slowest rank's per
/// phase) and each rank's owned particles, ghosts and bytes exchanged.
fn report(world: &SimpleCommunicator, read: f64, write: f64, stats: &Stats, summary: &str) {
    let on = std::env::var_os("KSPH_TIMINGS").is_some_and(|v| !v.is_empty() && v != "0");
    let mine = [
        read,
        stats.decomposition,
        stats.exchange,
        stats.evaluate,
        write,
        stats.owned as f64,
        stats.ghosts as f64,
        stats.bytes_sent as f64,
        stats.bytes_received as f64,
        stats.ghost_exchanges as f64,
        stats.stored_cells as f64,
        stats.grid_cells as f64,
    ];
    let ranks = world.size() as usize;
    let mut all = vec![0.0f64; mine.len() * ranks];
    world.all_gather_into(&mine[..], &mut all[..]);
    if world.rank() != 0 {
        return;
    }
    eprintln!("{summary}");
    if !on {
        return;
    }
    let per: Vec<&[f64]> = all.chunks_exact(mine.len()).collect();
    let max = |i: usize| per.iter().map(|r| r[i]).fold(0.0, f64::max);
    eprintln!(
        "ksph: timings ({ranks} ranks, slowest per phase): read {:.3} s, decomposition {:.3} s, exchange {:.3} s, \
         evaluate {:.3} s, write {:.3} s",
        max(0),
        max(1),
        max(2),
        max(3),
        max(4)
    );
    for (r, s) in per.iter().enumerate() {
        eprintln!(
            "ksph: rank {r}: {} owned, {} ghosts (ghost fraction {:.3}), sent {} B, received {} B, {} ghost exchange(s), \
             cell list of {} of the grid's {} cells",
            s[5],
            s[6],
            if s[5] > 0.0 { s[6] / s[5] } else { 0.0 },
            s[7],
            s[8],
            s[9],
            s[10],
            s[11]
        );
    }
}
