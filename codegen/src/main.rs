//! `ksph-codegen`: print one generated module or the dispatch table, export the derivative
//! tables, or write every file.
//!
//! ```text
//! cargo run -p ksph-codegen -- --print d2k2
//! cargo run -p ksph-codegen -- --print pairs
//! cargo run -p ksph-codegen -- --export-json tables.json [--max-order 4]
//! cargo run -p ksph-codegen -- --out-dir DIR
//! ```

use std::process::ExitCode;

fn parse_pair(s: &str) -> Option<(usize, u32)> {
    let s = s.strip_prefix('d')?;
    let (d, k) = s.split_once(['k', '_'])?;
    let k = k.strip_prefix('k').unwrap_or(k);
    let (d, k): (usize, u32) = (d.parse().ok()?, k.parse().ok()?);
    (1..=3).contains(&d).then_some((d, k))
}

fn usage() -> ExitCode {
    eprintln!(
        "usage: ksph-codegen --print dDkK | --print pairs | --export-json FILE [--max-order K] | --out-dir DIR\n\
         e.g. --print d2k2 prints the module for dimension 2, order 2; --print pairs the default\n\
         build's pairs.rs (the dispatch table and the shared LU codelets)"
    );
    ExitCode::from(2)
}

fn run(args: &[String]) -> Result<(), String> {
    match args {
        [flag, what] if flag == "--print" && what == "pairs" => {
            print!("{}", ksph_codegen::dispatch_text(&ksph_codegen::default_pairs())?);
            Ok(())
        }
        [flag, pair] if flag == "--print" => {
            let (d, k) = parse_pair(pair).ok_or_else(|| format!("not a pair like d2k2: {pair:?}"))?;
            print!("{}", ksph_codegen::module_text(d, k)?);
            Ok(())
        }
        [flag, file, rest @ ..] if flag == "--export-json" => {
            let pairs = match rest {
                [] => ksph_codegen::default_pairs(),
                [o, k] if o == "--max-order" => {
                    let k: u32 = k
                        .parse()
                        .map_err(|_| format!("--max-order takes a whole number, got {k:?}"))?;
                    (1..=3).flat_map(|d| (0..=k).map(move |k| (d, k))).collect()
                }
                _ => return Err("unexpected arguments after --export-json FILE".into()),
            };
            std::fs::write(file, ksph_codegen::json::derivative_tables(&pairs))
                .map_err(|e| format!("cannot write {file}: {e}"))
        }
        [flag, dir] if flag == "--out-dir" => {
            for f in ksph_codegen::generate(&ksph_codegen::default_pairs())? {
                let path = std::path::Path::new(dir).join(&f.name);
                std::fs::write(&path, f.text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            }
            Ok(())
        }
        _ => Err(String::new()),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is_empty() => usage(),
        Err(e) => {
            eprintln!("ksph-codegen: {e}");
            ExitCode::FAILURE
        }
    }
}
