//! The one way a request fails: a complete message, printed as `ksph: error: …` on stderr with
//! exit status 2. Every room returns it, so every subcommand fails alike.

/// A request that cannot be carried out: bad input, a bad flag, an unwritable output. The
/// message is complete (it names the file, line and column where there is one).
#[derive(Debug)]
pub struct Failure(pub String);

/// Exit status for bad input, the same as clap's for usage errors.
pub const EXIT_BAD_INPUT: u8 = 2;
