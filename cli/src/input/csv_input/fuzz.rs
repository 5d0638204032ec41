//! Fuzzing of the CSV reader, run by `cargo test`: arbitrary bytes must never panic, and
//! well-formed files with at most one planted defect must be read back bit for bit or rejected
//! with a message that names the file, the line and the column of the defect.
//!
//! Longer runs: `KSPH_FUZZ_CASES=100000 cargo test --release -p ksph-cli --bin ksph csv_input::fuzz`.

use super::{Lines, ParticleFile, Table, parse_rows, parse_table, targets_from_table};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::path::Path;

const FILE: &str = "P.csv";

fn runner(default_cases: u32) -> TestRunner {
    let cases = std::env::var("KSPH_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default_cases);
    TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    })
}

/// Bytes that are mostly CSV-shaped: separators, names the reader treats specially, numbers
/// that are not values, quotes, a byte-order mark, invalid UTF-8.
fn csv_ish_bytes() -> impl Strategy<Value = Vec<u8>> {
    let token = prop_oneof![
        Just(b",".to_vec()),
        Just(b"\n".to_vec()),
        Just(b"\r\n".to_vec()),
        Just(b"\r".to_vec()),
        Just(b"\"".to_vec()),
        Just(b" ".to_vec()),
        Just(b"x".to_vec()),
        Just(b"y".to_vec()),
        Just(b"z".to_vec()),
        Just(b"vol".to_vec()),
        Just(b"h".to_vec()),
        Just(b"f".to_vec()),
        Just("\u{feff}".as_bytes().to_vec()),
        Just(b"nan".to_vec()),
        Just(b"-inf".to_vec()),
        Just(b"1e999".to_vec()),
        Just(b"-0".to_vec()),
        Just(b"4.9e-324".to_vec()),
        // Pieces of numbers, for cells the two float parsers might read differently.
        Just(b"1".to_vec()),
        Just(b".".to_vec()),
        Just(b"e".to_vec()),
        Just(b"E".to_vec()),
        Just(b"+".to_vec()),
        Just(b"-".to_vec()),
        Just(vec![0xff, 0xfe]),
        any::<f64>().prop_map(|v| v.to_string().into_bytes()),
        any::<u8>().prop_map(|b| vec![b]),
    ];
    prop::collection::vec(token, 0..60).prop_map(|t| t.concat())
}

/// A failure names the file first, and the line when there is one.
fn names_the_file(message: &str) -> bool {
    message.starts_with("P.csv: ") || message.starts_with("P.csv, line ")
}

/// The fast path for plain files (`plain.rs`) reads the table the csv reader reads, bit for
/// bit and line for line, or leaves the file to it; either way a failure is the csv path's.
fn check_same_table(data: &[u8]) -> Result<(), TestCaseError> {
    let file = Path::new(FILE);
    // Not every column wanted, as for a target file.
    let wanted = |name: &str| name != "f";
    let fast = parse_rows(file, data, &wanted, Lines::new(data), true);
    let slow = parse_rows(file, data, &wanted, Lines::new(data), false);
    match (fast, slow) {
        (Ok(a), Ok(b)) => prop_assert!(same(&a, &b), "the two paths read different tables"),
        (Err(a), Err(b)) => prop_assert_eq!(a.0, b.0),
        (Ok(_), Err(e)) => return Err(TestCaseError::fail(format!("only the csv path rejects it: {}", e.0))),
        (Err(e), Ok(_)) => return Err(TestCaseError::fail(format!("only the fast path rejects it: {}", e.0))),
    }
    Ok(())
}

/// Whether the fast path reads `data` (a header line, then rows of `cells` cells) by itself.
fn fast_path_takes(data: &[u8], cells: usize) -> bool {
    let start = data.iter().position(|&b| b == b'\n').map_or(data.len(), |i| i + 1);
    let body = super::plain::Body {
        data,
        start,
        gap: usize::MAX,
        skipped: 0,
    };
    super::plain::rows(&body, cells, &vec![true; cells]).is_some()
}

fn same(a: &Table, b: &Table) -> bool {
    let bits = |c: &Option<Vec<f64>>| c.as_ref().map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    a.header_line == b.header_line
        && a.names == b.names
        && a.lines == b.lines
        && a.columns.iter().map(bits).eq(b.columns.iter().map(bits))
}

/// Whatever the bytes, reading them returns; a success holds only finite numbers of consistent
/// shape, and a failure names the file.
fn check_any_bytes(data: &[u8]) -> Result<(), TestCaseError> {
    check_same_table(data)?;
    let file = Path::new(FILE);
    match ParticleFile::parse(file, data) {
        Ok(p) => {
            prop_assert!((1..=3).contains(&p.dim));
            let n = p.coords.len() / p.dim;
            prop_assert_eq!(p.coords.len(), n * p.dim);
            prop_assert!(p.coords.iter().all(|v| v.is_finite()));
            for f in &p.fields {
                prop_assert_eq!(f.len(), n);
                prop_assert!(f.iter().all(|v| v.is_finite()));
            }
            if let Err(e) = p.particle_set() {
                prop_assert!(names_the_file(&e.0), "{}", e.0);
            }
        }
        Err(e) => prop_assert!(names_the_file(&e.0), "{}", e.0),
    }
    for dim in 1..=3 {
        if let Ok(table) = parse_table(file, data, &|name| super::AXES.contains(&name)) {
            match targets_from_table(file, table, dim, Path::new("Q.csv")) {
                Ok(t) => prop_assert!(t.len() % dim == 0 && t.iter().all(|v| v.is_finite())),
                Err(e) => prop_assert!(names_the_file(&e.0), "{}", e.0),
            }
        }
    }
    Ok(())
}

#[test]
fn arbitrary_bytes_never_panic() {
    let strategy = prop_oneof![prop::collection::vec(any::<u8>(), 0..200), csv_ish_bytes()];
    runner(1024).run(&strategy, |data| check_any_bytes(&data)).unwrap();
}

/// A cell of a planted defect.
#[derive(Clone, Debug)]
enum Defect {
    /// A cell that is not a finite number: the text to write instead of the value.
    Cell(&'static str),
    /// A row with one cell too many or too few.
    ExtraCell,
    MissingCell,
    /// A volume or smoothing length that is not positive (read fine, rejected by the library).
    NotPositive(&'static str),
}

#[derive(Clone, Debug)]
struct Scene {
    /// Column names in file order.
    names: Vec<String>,
    /// One value per row and column.
    rows: Vec<Vec<f64>>,
    /// Per value: `{}`, `{:e}` or quoted.
    styles: Vec<Vec<u8>>,
    crlf: bool,
    bom: bool,
    trailing_newline: bool,
    /// Insert a blank line before this row.
    blank_before: Option<usize>,
    /// Row, column and kind of the one defect, if any.
    defect: Option<(usize, usize, Defect)>,
}

/// Any finite `f64`: subnormals, ±0, huge and tiny magnitudes included.
fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>().prop_filter("finite", |v| v.is_finite()),
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE / 4.0),
        Just(f64::MAX),
        -1e3..1e3f64,
    ]
}

fn positive() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>().prop_filter("positive", |v| v.is_finite() && *v > 0.0),
        Just(f64::MIN_POSITIVE / 4.0),
        1e-3..10.0f64,
    ]
}

fn scene() -> impl Strategy<Value = Scene> {
    (1usize..=3, 0usize..3, any::<bool>(), any::<bool>(), 1usize..6).prop_flat_map(|(dim, fields, vol, h, n)| {
        let mut names: Vec<String> = ["x", "y", "z"][..dim].iter().map(|s| s.to_string()).collect();
        names.extend((0..fields).map(|f| format!("f{f}")));
        if vol {
            names.push("vol".into());
        }
        if h {
            names.push("h".into());
        }
        let columns = names.len();
        let shuffled = Just(names).prop_shuffle();
        shuffled.prop_flat_map(move |names| {
            let row: Vec<BoxedStrategy<f64>> = names
                .iter()
                .map(|name| match name.as_str() {
                    "vol" | "h" => positive().boxed(),
                    _ => finite().boxed(),
                })
                .collect();
            let defect = prop_oneof![
                2 => Just(None),
                1 => (
                    0..n,
                    0..columns,
                    prop_oneof![
                        Just(Defect::Cell("nan")),
                        Just(Defect::Cell("NaN")),
                        Just(Defect::Cell("inf")),
                        Just(Defect::Cell("-infinity")),
                        Just(Defect::Cell("1e999")),
                        Just(Defect::Cell("")),
                        Just(Defect::Cell("abc")),
                        Just(Defect::Cell("1.2.3")),
                        Just(Defect::Cell("0x10")),
                        Just(Defect::ExtraCell),
                        Just(Defect::MissingCell),
                        Just(Defect::NotPositive("0")),
                        Just(Defect::NotPositive("-0")),
                        Just(Defect::NotPositive("-1e-300")),
                    ]
                )
                    .prop_map(Some),
            ];
            (
                Just(names.clone()),
                prop::collection::vec(row, n),
                prop::collection::vec(prop::collection::vec(0u8..3, columns), n),
                any::<(bool, bool, bool)>(),
                prop::option::of(0..n),
                defect,
            )
                .prop_map(
                    |(names, rows, styles, (crlf, bom, trailing_newline), blank_before, defect)| {
                        // A "not positive" defect only makes sense in `vol` or `h`; in a one-column
                        // file an empty or missing cell is a blank line, which CSV skips.
                        let defect = defect.filter(|(_, c, d)| match d {
                            Defect::NotPositive(_) => matches!(names[*c].as_str(), "vol" | "h"),
                            Defect::Cell("") | Defect::MissingCell => names.len() > 1,
                            _ => true,
                        });
                        Scene {
                            names,
                            rows,
                            styles,
                            crlf,
                            bom,
                            trailing_newline,
                            blank_before,
                            defect,
                        }
                    },
                )
        })
    })
}

impl Scene {
    /// The file's bytes, and the line of each row (the header is line 1).
    fn render(&self) -> (Vec<u8>, Vec<u64>) {
        let newline = if self.crlf { "\r\n" } else { "\n" };
        let mut text = String::new();
        if self.bom {
            text.push('\u{feff}');
        }
        text.push_str(&self.names.join(","));
        let mut line = 1;
        let mut lines = Vec::new();
        for (r, row) in self.rows.iter().enumerate() {
            text.push_str(newline);
            if self.blank_before == Some(r) {
                text.push_str(newline);
                line += 1;
            }
            line += 1;
            lines.push(line);
            let mut cells: Vec<String> = row
                .iter()
                .zip(&self.styles[r])
                .map(|(v, style)| match style {
                    0 => format!("{v}"),
                    1 => format!("{v:e}"),
                    _ => format!("\"{v:?}\""),
                })
                .collect();
            match &self.defect {
                Some((dr, c, Defect::Cell(text) | Defect::NotPositive(text))) if *dr == r => {
                    cells[*c] = text.to_string()
                }
                Some((dr, _, Defect::ExtraCell)) if *dr == r => cells.push("1".into()),
                Some((dr, _, Defect::MissingCell)) if *dr == r => {
                    cells.pop();
                }
                _ => {}
            }
            text.push_str(&cells.join(","));
        }
        if self.trailing_newline {
            text.push_str(newline);
        }
        (text.into_bytes(), lines)
    }
}

fn check_scene(scene: &Scene) -> Result<(), TestCaseError> {
    let (data, lines) = scene.render();
    check_same_table(&data)?;
    // The same scene without quoted cells is plain unless its defect makes it not: the fast
    // path must read it (and must leave a defect to the csv path).
    let mut unquoted = scene.clone();
    unquoted.styles.iter_mut().flatten().for_each(|s| *s %= 2);
    let (plain_data, _) = unquoted.render();
    check_same_table(&plain_data)?;
    if scene.defect.is_none() {
        prop_assert!(fast_path_takes(&plain_data, scene.names.len()));
    }
    let file = Path::new(FILE);
    let parsed = ParticleFile::parse(file, &data);
    let column = |c: usize| format!("column {} ({})", c + 1, scene.names[c]);
    match &scene.defect {
        None => {
            let p = parsed.map_err(|e| TestCaseError::fail(format!("rejected a good file: {}", e.0)))?;
            let dim = p.dim;
            prop_assert_eq!(
                dim,
                scene
                    .names
                    .iter()
                    .filter(|n| ["x", "y", "z"].contains(&n.as_str()))
                    .count()
            );
            for (r, row) in scene.rows.iter().enumerate() {
                for (c, name) in scene.names.iter().enumerate() {
                    let read = match name.as_str() {
                        "x" => p.coords[r * dim],
                        "y" => p.coords[r * dim + 1],
                        "z" => p.coords[r * dim + 2],
                        "vol" | "h" => continue,
                        field => p.fields[p.field_names.iter().position(|f| f == field).unwrap()][r],
                    };
                    prop_assert_eq!(read.to_bits(), row[c].to_bits(), "row {} column {}", r, name);
                }
            }
            let set = p.particle_set();
            prop_assert!(set.is_ok(), "{}", set.err().unwrap().0);
        }
        Some((r, c, defect)) => {
            let at_line = format!("P.csv, line {}", lines[*r]);
            let message = match (defect, parsed) {
                (_, Err(e)) => e.0,
                (Defect::NotPositive(_), Ok(p)) => match p.particle_set() {
                    Err(e) => e.0,
                    Ok(_) => return Err(TestCaseError::fail("accepted a non-positive volume or h")),
                },
                (d, Ok(_)) => return Err(TestCaseError::fail(format!("accepted {d:?}"))),
            };
            prop_assert!(message.starts_with(&at_line), "{message} (expected {at_line})");
            match defect {
                Defect::Cell(_) | Defect::NotPositive(_) => {
                    prop_assert!(message.contains(&column(*c)), "{message} (expected {})", column(*c));
                }
                Defect::ExtraCell | Defect::MissingCell => {
                    prop_assert!(message.contains("but the header has"), "{message}");
                }
            }
        }
    }
    Ok(())
}

#[test]
fn planted_defects_are_found_and_named() {
    runner(512).run(&scene(), |s| check_scene(&s)).unwrap();
}

/// A file of many chunks for the fast path (blank lines, CRLF and a missing last newline among
/// them) reads as the csv reader reads it, with every row's line; and the fast path is taken.
#[test]
fn plain_files_of_many_chunks_read_as_the_csv_reader_reads_them() {
    for (crlf, last_newline) in [(false, true), (true, false)] {
        let newline = if crlf { "\r\n" } else { "\n" };
        let mut text = format!("x, y ,f{newline}");
        let mut expected_lines = Vec::new();
        let mut line = 1;
        for i in 0..40_000u32 {
            if i % 9_999 == 7 {
                text.push_str(newline);
                line += 1;
            }
            let v = f64::from(i) / 7.0;
            text.push_str(&format!("{v}, {:e},{}", -v * 1e-300, v.sin()));
            line += 1;
            expected_lines.push(line);
            if i + 1 < 40_000 || last_newline {
                text.push_str(newline);
            }
        }
        let data = text.into_bytes();
        assert!(data.len() > 4 << 18, "several chunks");
        check_same_table(&data).unwrap();
        let table = parse_table(Path::new(FILE), &data, &|_| true).unwrap();
        assert_eq!(table.lines, expected_lines);
        assert_eq!(
            table.columns[1].as_ref().unwrap()[3].to_bits(),
            (-3.0 / 7.0 * 1e-300f64).to_bits()
        );
        assert!(fast_path_takes(&data, 3), "the fast path was not taken");
    }
}
