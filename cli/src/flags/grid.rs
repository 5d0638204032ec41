//! The grid, slice and picture flags of `ksph approx` (`--grid`, `--slice`, `--extent`,
//! `--image`, `--show`); `input::grid` makes the grid of targets from them.

use clap::Args;
use std::path::PathBuf;

/// The grid, slice and picture flags of `ksph approx`.
#[derive(Args, Debug, Default, Clone)]
pub struct GridArgs {
    /// Evaluate on a regular grid of N×M (×K) points instead of --targets: one count per axis
    /// that --slice leaves (x, y, z order), at the centres of equal cells over --extent.
    #[arg(long, value_name = "NxM", conflicts_with = "targets")]
    pub grid: Option<String>,
    /// Fix one axis of the grid: `z=0.5` (repeatable; the grid spans the other axes).
    #[arg(long, value_name = "AXIS=VALUE", requires = "grid", action = clap::ArgAction::Append, allow_hyphen_values = true)]
    pub slice: Vec<String>,
    /// The grid's range per grid axis, `x0:x1,y0:y1` (default: the box of --box or of the
    /// snapshot's header, else the particles' bounding box).
    #[arg(long, value_name = "RANGES", requires = "grid", allow_hyphen_values = true)]
    pub extent: Option<String>,
    /// Render one evaluated quantity of a 2-D grid as a map (.png or .svg) with a colour bar;
    /// points where the target is not ok are drawn as "no data". Written as --out is; `-` is
    /// refused (stdout may carry the CSV; /dev/stdout writes through).
    #[arg(long, value_name = "MAP.png", requires = "grid")]
    pub image: Option<PathBuf>,
    /// The quantity --image shows: an output column's name, e.g. `u_y` (default: the first).
    #[arg(long, value_name = "NAME", requires = "image")]
    pub show: Option<String>,
}
