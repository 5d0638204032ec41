//! Every instruction-set level the processor has passes the agreement checks (`agreement.rs`:
//! the generated path against the reference path) when forced with `KSPH_ISA`. The level is
//! chosen once per process, so each level runs in a child process: this test binary again, with
//! `KSPH_ISA` set and a filter on the agreement tests and on the ignored
//! [`forced_level_is_the_requested_one`], which checks that the child really runs the level.

use std::process::Command;

#[test]
fn every_available_level_passes_the_agreement_checks() {
    let exe = std::env::current_exe().expect("the test binary's path");
    let levels = ksph::isa::available();
    assert_eq!(levels.last(), Some(&"portable"), "{levels:?}");
    for level in levels {
        let out = Command::new(&exe)
            .env("KSPH_ISA", level)
            .env_remove("KSPH_NO_SIMD")
            .args([
                "--include-ignored",
                "agreement::",
                "isa::forced_level_is_the_requested_one",
            ])
            .output()
            .expect("the test binary runs");
        let stdout = String::from_utf8_lossy(&out.stdout);
        let report = format!("KSPH_ISA={level}:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
        assert!(out.status.success(), "{report}");
        // The filters must have matched: the level check and the agreement tests ran and passed.
        for test in [
            "isa::forced_level_is_the_requested_one",
            "agreement::generated_and_reference_paths_agree",
            "agreement::stencils_agree_with_direct_solves",
        ] {
            assert!(
                stdout.contains(&format!("test {test} ... ok")),
                "{test} did not pass; {report}"
            );
        }
    }
}

/// Run by [`every_available_level_passes_the_agreement_checks`] with `KSPH_ISA` set to a level
/// the processor has: that level is the one that runs.
#[test]
#[ignore = "run by every_available_level_passes_the_agreement_checks, with KSPH_ISA set"]
fn forced_level_is_the_requested_one() {
    let want = std::env::var("KSPH_ISA").expect("KSPH_ISA is set");
    assert_eq!(ksph::isa::active(), want);
}
