//! `KSPH_TIMINGS=1 ksph approx …`: the wall time of each phase (read, evaluate, write) and the
//! process's peak resident memory on stderr, for the scale study (`cargo bench -p ksph-cli
//! --bench snapshot_scale`, docs/formats.md). Off unless the variable is set, so that normal runs
//! print nothing more.

use std::time::Instant;

/// Phases timed from the start of the run.
pub struct Timings {
    on: bool,
    last: Instant,
    phases: Vec<(&'static str, f64)>,
}

impl Timings {
    pub fn start() -> Timings {
        Timings {
            on: std::env::var_os("KSPH_TIMINGS").is_some_and(|v| !v.is_empty() && v != "0"),
            last: Instant::now(),
            phases: Vec::new(),
        }
    }

    /// Ends the phase `name` (it began where the last one ended).
    pub fn mark(&mut self, name: &'static str) {
        let now = Instant::now();
        self.phases.push((name, (now - self.last).as_secs_f64()));
        self.last = now;
    }

    /// The seconds of phase `name` (0 if it was not marked).
    pub fn seconds(&self, name: &str) -> f64 {
        self.phases.iter().find(|(n, _)| *n == name).map_or(0.0, |&(_, s)| s)
    }

    /// `ksph: timings: read 1.234 s, evaluate 5.678 s, write 0.912 s; peak memory 1234.5 MB`.
    pub fn report(&self) {
        if !self.on {
            return;
        }
        let phases: Vec<String> = self.phases.iter().map(|(n, s)| format!("{n} {s:.3} s")).collect();
        let peak = peak_memory_mb().map_or("unknown".to_string(), |mb| format!("{mb:.1} MB"));
        eprintln!("ksph: timings: {}; peak memory {peak}", phases.join(", "));
    }
}

/// The peak resident set size (`VmHWM` of /proc/self/status, Linux), in MB (10⁶ bytes).
fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0 / 1e6)
}
