//! What holds for the `ksph` command as a whole, whatever the subcommand: `--help` and
//! `--version` succeed on stdout, an unknown subcommand or flag is a usage error (exit 2,
//! nothing on stdout, clap's message on stderr). Each subcommand's own options and exit
//! statuses are tested in its module.

use crate::util::ksph;

#[test]
fn help_and_version_exit_0_on_stdout() {
    let help = ksph(&["--help"]);
    assert_eq!(help.code, Some(0), "{}", help.stderr);
    assert!(help.stderr.is_empty(), "{}", help.stderr);
    for sub in ["approx", "demo", "tradeoff", "audit"] {
        assert!(help.stdout.contains(sub), "{sub} missing from:\n{}", help.stdout);
    }
    for args in [
        &["help", "approx"][..],
        &["approx", "--help"],
        &["tradeoff", "-h"],
        &["audit", "--help"],
    ] {
        let run = ksph(args);
        assert_eq!(run.code, Some(0), "{args:?}: {}", run.stderr);
        assert!(run.stdout.contains("Usage: ksph "), "{args:?}:\n{}", run.stdout);
    }
    let version = ksph(&["--version"]);
    assert_eq!(version.code, Some(0), "{}", version.stderr);
    assert_eq!(version.stdout, format!("ksph {}\n", env!("CARGO_PKG_VERSION")));
}

#[test]
fn unknown_subcommands_and_flags_are_usage_errors() {
    for args in [&["frobnicate"][..], &["--frobnicate"], &["demo", "--frobnicate"]] {
        let run = ksph(args);
        assert_eq!(run.code, Some(2), "{args:?}: {}", run.stderr);
        assert!(run.stdout.is_empty(), "{args:?}");
        assert!(run.stderr.contains("error"), "{args:?}: {}", run.stderr);
    }
}
