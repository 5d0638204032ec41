//! `ksph::distributed::evaluate_at` (feature `mpi`) against one process: at every target, the
//! status, rcond, λ, scale, neighbour count, order used and every number are bit for bit those
//! [`Approximator::evaluate`] computes holding every particle. Fixed h, per-particle h, a
//! neighbour count, the adaptive support, a fallback and refinement against the data; open and
//! periodic boxes, 2-D and 3-D; targets inside the particles, in a void, outside their bounding
//! box (near and far), through the periodic faces, on particles; ranks holding no particles or
//! no targets, and a rank whose targets see no particle at all.
//!
//! A test binary without the test harness (`harness = false`): run by `cargo test`, it starts
//! itself under `timeout 300 mpirun -np P` for every P of `KSPH_MPI_RANKS` (default `1,2,4`) and
//! requires every rank to finish with every case identical; started by `mpirun` (a launcher's
//! variables are set), it is one rank. Without `mpirun` it says so and passes (MPI is optional).
//!
//! ```sh
//! KSPH_MPI_RANKS=1,2,4 cargo test -p ksph --features mpi --test mpi_targets
//! ```

use ksph::distributed::{DistributedError, Share, Stats, evaluate_at};
use ksph::{Approximator, Config, Evaluation, Fallback, KernelKind, ParticleSet, PeriodicBox, Refinement, Smoothing};
use mpi::traits::{Communicator, CommunicatorCollectives};
use std::process::{Command, ExitCode};

fn main() -> ExitCode {
    let launched = ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"]
        .iter()
        .any(|v| std::env::var_os(v).is_some());
    if launched { rank() } else { launch() }
}

/// The test as `cargo test` runs it: this binary under `mpirun` at every rank count.
fn launch() -> ExitCode {
    let found = Command::new("mpirun")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        println!("mpi_targets: skipped: no `mpirun` on PATH (install OpenMPI to run it)");
        return ExitCode::SUCCESS;
    }
    let ranks: Vec<usize> = std::env::var("KSPH_MPI_RANKS")
        .unwrap_or_else(|_| "1,2,4".into())
        .split(',')
        .map(|s| s.trim().parse().expect("KSPH_MPI_RANKS: comma-separated rank counts"))
        .collect();
    let me = std::env::current_exe().expect("the test binary's path");
    let mut failed = false;
    for p in ranks {
        let out = Command::new("timeout")
            .args([
                "300",
                "mpirun",
                "--allow-run-as-root",
                "--oversubscribe",
                "--bind-to",
                "none",
                "-np",
            ])
            .arg(p.to_string())
            .arg(&me)
            .stdin(std::process::Stdio::null())
            .output()
            .expect("timeout and mpirun run");
        let stdout = String::from_utf8_lossy(&out.stdout);
        print!("{stdout}");
        eprint!("{}", String::from_utf8_lossy(&out.stderr));
        let passed = stdout.lines().filter(|l| l.starts_with("ok ")).count();
        if !out.status.success() || passed != CASES.len() + 1 {
            println!(
                "mpi_targets: FAILED at P = {p} (exit {:?}, {passed} of {} cases passed)",
                out.status.code(),
                CASES.len() + 1
            );
            failed = true;
        } else {
            println!("mpi_targets: P = {p}: every case bit for bit one process's");
        }
    }
    if failed { ExitCode::FAILURE } else { ExitCode::SUCCESS }
}

/// One case: a scene and a configuration.
struct Case {
    name: &'static str,
    dim: usize,
    scene: Scene,
    periodic: bool,
    /// Per-particle smoothing lengths between `h` and `1.5 h`.
    per_particle_h: Option<f64>,
    config: fn(usize) -> Config,
}

#[derive(Clone, Copy)]
enum Scene {
    /// Uniform in the unit box but for a void (a ball of radius 0.15 around 0.3, 0.6, …).
    Holed(usize),
    /// Uniform in the lower-left and upper-right quarters of the unit square: the empty quarters'
    /// blocks are owned by a rank whose particles lie elsewhere, beside another rank's particles.
    Quarters(usize),
    /// Three particles, at the corners of the unit square away from the origin: with more ranks
    /// than particles rank 0 owns the blocks around the origin and no particle, and its targets
    /// see none (it is lent one).
    Three,
}

const C4: KernelKind = KernelKind::WendlandC4;

const CASES: [Case; 14] = [
    Case {
        name: "fixed h, 2-D, two quarters (empty blocks beside another rank's particles)",
        dim: 2,
        scene: Scene::Quarters(1600),
        periodic: false,
        per_particle_h: None,
        config: |_| Config::new(C4, 2, Smoothing::Fixed(0.03)),
    },
    Case {
        name: "neighbour count, 2-D, two quarters",
        dim: 2,
        scene: Scene::Quarters(1600),
        periodic: false,
        per_particle_h: None,
        config: |_| Config::new(C4, 1, Smoothing::Adaptive { neighbours: 12 }),
    },
    Case {
        name: "fixed h, 2-D, open",
        dim: 2,
        scene: Scene::Holed(900),
        periodic: false,
        per_particle_h: None,
        config: |_| Config::new(C4, 2, Smoothing::Fixed(0.06)),
    },
    Case {
        name: "fixed h, 2-D, periodic",
        dim: 2,
        scene: Scene::Holed(900),
        periodic: true,
        per_particle_h: None,
        config: |_| Config::new(C4, 2, Smoothing::Fixed(0.06)),
    },
    Case {
        name: "fixed h, 3-D, periodic",
        dim: 3,
        scene: Scene::Holed(1500),
        periodic: true,
        per_particle_h: None,
        config: |_| Config::new(C4, 2, Smoothing::Fixed(0.14)),
    },
    Case {
        name: "fixed h, adaptive support, 2-D, open",
        dim: 2,
        scene: Scene::Holed(900),
        periodic: false,
        per_particle_h: None,
        config: |_| Config::new(C4, 2, Smoothing::Fixed(0.028)).support(ksph::Support::adaptive()),
    },
    Case {
        name: "fixed h, fallback and refinement against the data, 2-D, open",
        dim: 2,
        scene: Scene::Holed(900),
        periodic: false,
        per_particle_h: None,
        config: |_| {
            Config::new(C4, 3, Smoothing::Fixed(0.05))
                .fallback(Fallback::LowerOrder)
                .refine(Refinement::Data)
        },
    },
    Case {
        name: "per-particle h, 2-D, open",
        dim: 2,
        scene: Scene::Holed(900),
        periodic: false,
        per_particle_h: Some(0.05),
        config: |_| Config::new(C4, 2, Smoothing::PerParticle),
    },
    Case {
        name: "per-particle h, 3-D, periodic",
        dim: 3,
        scene: Scene::Holed(1500),
        periodic: true,
        per_particle_h: Some(0.12),
        config: |_| Config::new(C4, 1, Smoothing::PerParticle),
    },
    Case {
        name: "neighbour count, 2-D, open",
        dim: 2,
        scene: Scene::Holed(900),
        periodic: false,
        per_particle_h: None,
        config: |_| Config::new(C4, 2, Smoothing::Adaptive { neighbours: 24 }),
    },
    Case {
        name: "neighbour count, adaptive support, 2-D, periodic",
        dim: 2,
        scene: Scene::Holed(900),
        periodic: true,
        per_particle_h: None,
        config: |_| Config::new(C4, 2, Smoothing::Adaptive { neighbours: 16 }).support(ksph::Support::adaptive()),
    },
    Case {
        name: "neighbour count, 3-D, open",
        dim: 3,
        scene: Scene::Holed(1500),
        periodic: false,
        per_particle_h: None,
        config: |_| Config::new(C4, 1, Smoothing::Adaptive { neighbours: 30 }),
    },
    Case {
        name: "fixed h, three particles, 2-D",
        dim: 2,
        scene: Scene::Three,
        periodic: false,
        per_particle_h: None,
        config: |_| Config::new(C4, 1, Smoothing::Fixed(0.02)),
    },
    Case {
        name: "per-particle h, three particles, 2-D",
        dim: 2,
        scene: Scene::Three,
        periodic: false,
        per_particle_h: Some(0.02),
        config: |_| Config::new(C4, 1, Smoothing::PerParticle),
    },
];

/// A fixed LCG: the same scene on every rank and every run.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The whole problem, as one process holds it.
struct Problem {
    dim: usize,
    coords: Vec<f64>,
    volumes: Vec<f64>,
    h: Option<Vec<f64>>,
    fields: Vec<Vec<f64>>,
    targets: Vec<f64>,
    periodic: Option<PeriodicBox>,
}

fn problem(case: &Case) -> Problem {
    let dim = case.dim;
    let mut rng = Lcg(17 + dim as u64);
    let mut coords = Vec::new();
    match case.scene {
        Scene::Holed(n) => {
            let centre = [0.3, 0.6, 0.5];
            while coords.len() < n * dim {
                let p: Vec<f64> = (0..dim).map(|_| rng.next()).collect();
                let d2: f64 = p.iter().zip(centre).map(|(x, c)| (x - c) * (x - c)).sum();
                if d2 > 0.15 * 0.15 {
                    coords.extend(p);
                }
            }
        }
        Scene::Quarters(n) => {
            for i in 0..n {
                let shift = if i % 2 == 0 { 0.0 } else { 0.5 };
                coords.extend((0..dim).map(|_| shift + 0.5 * rng.next()));
            }
        }
        Scene::Three => {
            for corner in [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]] {
                coords.extend(&corner[..dim]);
            }
        }
    }
    let n = coords.len() / dim;
    let h = case
        .per_particle_h
        .map(|h| (0..n).map(|_| h * (1.0 + 0.5 * rng.next())).collect());
    let f = coords
        .chunks(dim)
        .map(|p| (3.0 * p[0]).sin() + p.iter().sum::<f64>())
        .collect();
    let g = coords.chunks(dim).map(|p| p[0] * p[dim - 1] * p[dim - 1]).collect();
    // Targets: scattered over a box wider than the particles' (outside their bounding box, and
    // in a periodic box through its faces), the void's centre, far away, and on particles.
    let mut targets = Vec::new();
    for _ in 0..400 {
        targets.extend((0..dim).map(|_| -0.3 + 1.6 * rng.next()));
    }
    targets.extend([0.3, 0.6, 0.5][..dim].iter());
    targets.extend([5.0, -4.0, 3.0][..dim].iter());
    targets.extend([-0.02, 0.5, 1.01][..dim].iter());
    targets.extend(&coords[..3 * dim]);
    let periodic = case
        .periodic
        .then(|| PeriodicBox::new(&vec![0.0; dim], &vec![1.0; dim]).expect("the unit box"));
    Problem {
        dim,
        volumes: vec![1.0 / n as f64; n],
        coords,
        h,
        fields: vec![f, g],
        targets,
        periodic,
    }
}

/// Everything a target's result is made of, as bits.
fn fingerprint(e: &Evaluation, t: usize) -> String {
    let bits = |v: Option<f64>| v.map(f64::to_bits);
    let mut out = format!(
        "{:?} rcond {:?} lambda {:?} scale {:x} neighbours {} order {}",
        e.status(t),
        bits(e.rcond(t)),
        bits(e.lambda(t)),
        e.scale(t).to_bits(),
        e.neighbour_count(t),
        e.order_used(t)
    );
    for f in 0..e.n_fields() {
        for i in 0..e.derivatives().len() {
            out += &format!(" {:?}", bits(e.get(t, f, i)));
        }
    }
    out
}

/// Which rank hands in target `i` of `m`: interleaved, and with more than two ranks the last
/// holds none.
fn target_rank(i: usize, ranks: usize) -> usize {
    let holders = if ranks > 2 { ranks - 1 } else { ranks };
    (i * 7 + i / 3) % holders
}

/// One rank of the `mpirun` job: every case, its share against the single-process result.
fn rank() -> ExitCode {
    let universe = mpi::initialize().expect("MPI initialised");
    let world = universe.world();
    let (me, ranks) = (world.rank() as usize, world.size() as usize);
    let mut all_ok = true;
    for case in &CASES {
        let pb = problem(case);
        let (dim, n) = (pb.dim, pb.coords.len() / pb.dim);
        let config = (case.config)(dim);
        // One process: every particle, every target.
        let mut set = ParticleSet::new(dim, &pb.coords)
            .unwrap()
            .with_volumes(pb.volumes.clone())
            .unwrap();
        if let Some(h) = &pb.h {
            set = set.with_smoothing_lengths(h.clone()).unwrap();
        }
        if let Some(b) = &pb.periodic {
            set = set.with_periodic_box(b.clone()).unwrap();
        }
        let fields: Vec<&[f64]> = pb.fields.iter().map(Vec::as_slice).collect();
        let want = Approximator::new(&set, config.clone())
            .unwrap()
            .evaluate(&pb.targets, &fields)
            .unwrap();
        // This rank's share of the particles (rank 0 holds none with more than one rank) and
        // of the targets.
        let (a, b) = match (ranks, me) {
            (1, _) => (0, n),
            (_, 0) => (0, 0),
            _ => (n * (me - 1) / (ranks - 1), n * me / (ranks - 1)),
        };
        let share_fields: Vec<&[f64]> = pb.fields.iter().map(|f| &f[a..b]).collect();
        let share = Share {
            dim,
            coords: &pb.coords[a * dim..b * dim],
            volumes: Some(&pb.volumes[a..b]),
            smoothing_lengths: pb.h.as_ref().map(|h| &h[a..b]),
            fields: &share_fields,
        };
        let mine: Vec<usize> = (0..pb.targets.len() / dim)
            .filter(|&i| target_rank(i, ranks) == me)
            .collect();
        let targets: Vec<f64> = mine
            .iter()
            .flat_map(|&i| pb.targets[i * dim..(i + 1) * dim].to_vec())
            .collect();
        let (got, stats) = evaluate_at(&world, &share, &targets, pb.periodic.as_ref(), &config).expect("evaluate_at");
        let mut wrong = Vec::new();
        if got.len() != mine.len() {
            wrong.push(format!("{} results for {} targets", got.len(), mine.len()));
        }
        for (t, &i) in mine.iter().enumerate().take(got.len()) {
            if fingerprint(&got, t) != fingerprint(&want, i) {
                wrong.push(format!(
                    "target {i} ({:?}): {:?} != {:?}",
                    &pb.targets[i * dim..(i + 1) * dim],
                    fingerprint(&got, t),
                    fingerprint(&want, i)
                ));
            }
        }
        let wrong_anywhere = sum(&world, wrong.len() as u64);
        let spread = spread(&world, &stats, !matches!(case.scene, Scene::Three));
        // Ranks whose targets saw no particle (they were lent one): with more ranks than
        // particles and a fine grid (fixed h) there must be one, or the case does not test what
        // it is for.
        let lonely = sum(
            &world,
            (stats.owned == 0 && stats.ghosts == 1 && stats.targets > 0) as u64,
        );
        let fine = matches!(config.smoothing, Smoothing::Fixed(_));
        let lonely_ok = !(matches!(case.scene, Scene::Three) && fine && ranks > n) || lonely > 0;
        if me == 0 {
            if wrong_anywhere == 0 && (ranks == 1 || spread) && lonely_ok {
                println!("ok {} ({lonely} ranks with targets and no particle near)", case.name);
            } else {
                println!(
                    "FAILED {}: {wrong_anywhere} targets differ (work spread over the ranks: {spread}; {lonely} ranks lent a particle)",
                    case.name
                );
            }
        }
        if !wrong.is_empty() {
            all_ok = false;
            for w in wrong.iter().take(5) {
                eprintln!("rank {me}, {}: {w}", case.name);
            }
        }
        all_ok &= (ranks == 1 || spread) && lonely_ok;
    }
    all_ok &= a_bad_target_fails_everywhere(&world);
    if all_ok { ExitCode::SUCCESS } else { ExitCode::FAILURE }
}

fn sum<C: CommunicatorCollectives>(comm: &C, v: u64) -> u64 {
    let mut out = 0u64;
    comm.all_reduce_into(&v, &mut out, mpi::collective::SystemOperation::sum());
    out
}

/// Whether at least two ranks evaluated targets and (if `ghosts`) two held ghosts: a run that
/// left everything on one rank would be identical trivially.
fn spread<C: CommunicatorCollectives>(comm: &C, stats: &Stats, ghosts: bool) -> bool {
    sum(comm, (stats.targets > 0) as u64) >= 2 && (!ghosts || sum(comm, (stats.ghosts > 0) as u64) >= 2)
}

/// A target with a missing coordinate on rank 0: rank 0 returns the error, every other rank
/// learns that rank 0 failed, and none is left waiting.
fn a_bad_target_fails_everywhere<C: CommunicatorCollectives>(comm: &C) -> bool {
    let me = comm.rank() as usize;
    let coords: Vec<f64> = (0..40).map(|i| i as f64 / 19.0).collect();
    let f: Vec<f64> = coords.iter().step_by(2).copied().collect();
    let fields = [f.as_slice()];
    let share = Share {
        dim: 2,
        coords: &coords,
        volumes: None,
        smoothing_lengths: None,
        fields: &fields,
    };
    let targets: &[f64] = if me == 0 { &[0.5, 0.5, 0.25] } else { &[0.5, 0.5] };
    let config = Config::new(C4, 1, Smoothing::Fixed(0.3));
    let ok = match evaluate_at(comm, &share, targets, None, &config) {
        Err(DistributedError::Here(ksph::Error::TargetDimension { expected: 2, found: 1 })) => me == 0,
        Err(DistributedError::Elsewhere { rank: 0 }) => me != 0,
        other => {
            eprintln!("rank {me}: a bad target gave {other:?}");
            false
        }
    };
    let fine = sum(comm, ok as u64) == comm.size() as u64;
    if me == 0 {
        println!(
            "{} a bad target on rank 0 fails on every rank",
            if fine { "ok" } else { "FAILED" }
        );
    }
    fine
}
