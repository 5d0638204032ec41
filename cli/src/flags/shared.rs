//! The argument groups more than one subcommand takes (flattened into their options, so that the
//! help reads as before), and the help texts built from the library's defaults.

use clap::Args;

/// The kernel and one smoothing length (`--kernel`, `--h`, `--neighbors`): `approx` and `audit`.
#[derive(Args, Debug, Clone)]
pub struct KernelArgs {
    /// Kernel: gaussian, gaussian-uncut, cubic-spline, quintic-spline, wendland-c2, wendland-c4,
    /// wendland-c6.
    // A string, not a clap enum, so that an unknown name gets the library's own message.
    #[arg(long = "kernel", id = "kernel", value_name = "NAME")]
    pub name: String,
    /// One smoothing length for every particle and target.
    // Values starting with '-' (`-1`, `-1e-3`) are taken as values so that they reach the
    // library's "must be > 0" check instead of being read as an unknown flag.
    #[arg(
        long = "h",
        value_name = "H",
        allow_hyphen_values = true,
        conflicts_with = "neighbours"
    )]
    pub h: Option<f64>,
    /// A per-target smoothing length that takes the N nearest particles.
    #[arg(long = "neighbors", value_name = "N", visible_alias = "neighbours")]
    pub neighbours: Option<usize>,
}

/// The periodic box (`--periodic`, `--box`, `--no-periodic`) of `approx`.
#[derive(Args, Debug, Clone, Default)]
pub struct BoxArgs {
    /// The particles live in a periodic box (given by --box): searches wrap around it and
    /// offsets are nearest images (docs/method.md §11). Alone, every axis is periodic; a list
    /// names the periodic axes (`--periodic x` for a channel periodic along x only).
    #[arg(long, value_name = "AXES", num_args = 0..=1, default_missing_value = "all", require_equals = false)]
    pub periodic: Option<String>,
    /// The periodic box as its lower and upper corners, one coordinate per axis:
    /// `--box 0,0:1,1` is the unit square, `--box 0,0,0:2,1,1` a 3-D box twice as long along x.
    #[arg(
        long = "box",
        value_name = "LO:HI",
        requires = "periodic",
        allow_hyphen_values = true
    )]
    pub periodic_box: Option<String>,
    /// Treat the box as open even where the snapshot's header says it is periodic (without
    /// --periodic, a periodic header box is wrapped: SWIFT's `InitialConditions:periodic`,
    /// GADGET's `PERIODIC`, with `BoxSize`).
    #[arg(long, conflicts_with_all = ["periodic", "periodic_box"])]
    pub no_periodic: bool,
}

/// The vector fields (`--vector`) of `approx`.
#[derive(Args, Debug, Clone, Default)]
pub struct VectorArgs {
    /// A vector field: its component columns in axis order, optionally named (`--vector u,v`,
    /// `--vector vel=vx,vy,vz`; default name: the component names joined, `uv`). Repeatable.
    /// Its operators are asked for in --derivs (divergence, curl, gradient-tensor, strain-rate);
    /// the components also get the per-field columns like any field.
    #[arg(long = "vector", value_name = "[NAME=]U,V[,W]")]
    pub vectors: Vec<String>,
}
