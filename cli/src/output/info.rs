//! The attributes every array output carries about its run: the kernel, order, method,
//! smoothing, the h convention of the file, the source, the status counts, the box, and the
//! fast Gauss transform's tolerance when it ran.

use super::results::RunInfo;
use crate::input::periodic::BoxChoice;
use crate::input::snapshot::Snapshot;
use ksph::{Backend, Config, Smoothing};

impl RunInfo {
    /// The attributes of a run of `config` on `input` with the status summary `summary`.
    pub fn new(plain: bool, input: &Snapshot, choice: Option<&BoxChoice>, c: &Config, summary: &str) -> RunInfo {
        let mut pairs: Vec<(&'static str, String)> = vec![
            ("ksph_version", env!("CARGO_PKG_VERSION").to_string()),
            ("kernel", c.kernel.name().to_string()),
            ("order", c.order.to_string()),
            (
                "method",
                if plain {
                    "plain SPH"
                } else {
                    "corrected (docs/method.md §3)"
                }
                .to_string(),
            ),
            ("smoothing", describe_smoothing(c.smoothing)),
            (
                "h_convention",
                match (&input.smoothing, c.smoothing) {
                    (Some(h), Smoothing::PerParticle) => {
                        format!("{}: {}", h.source, h.convention.describe(c.kernel, input.dim))
                    }
                    _ => "not used (one h, or a neighbour count, from the flags)".to_string(),
                },
            ),
            ("source", input.path.display().to_string()),
            ("source_format", input.format.name().to_string()),
            ("status_counts", summary.trim_start_matches("ksph: ").to_string()),
        ];
        if let Backend::FastGauss { tolerance } = c.backend {
            pairs.push((
                "backend",
                format!("fast Gauss transform, every moment within {tolerance:e} of Σ|weights| of the direct sum"),
            ));
        }
        if let Some(g) = &input.group {
            pairs.push(("particle_type", g.clone()));
        }
        if let Some(b) = &input.box_size {
            pairs.push((
                "box_size",
                b.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", "),
            ));
        }
        let periodic = match (choice, input.periodic) {
            (Some(c), _) => format!("yes: searches wrap around {}", c.source),
            (None, Some(true)) => {
                "no: the header says the box is periodic, the evaluation treats it as open".to_string()
            }
            (None, Some(false)) => "no".to_string(),
            (None, None) => "no (the file does not say)".to_string(),
        };
        pairs.push(("periodic", periodic));
        if let Some(t) = input.time {
            pairs.push(("time", t.to_string()));
        }
        RunInfo { pairs }
    }
}

fn describe_smoothing(s: Smoothing) -> String {
    match s {
        Smoothing::Fixed(h) => format!("one h = {h} for every particle and target"),
        Smoothing::PerParticle => "per particle (each particle's kernel uses its own h)".into(),
        Smoothing::Adaptive { neighbours } => format!("per target, the {neighbours} nearest particles"),
        _ => format!("{s:?}"),
    }
}
