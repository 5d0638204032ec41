//! The rows of a plain file read fast: no quotes, valid UTF-8, every row with the header's
//! number of cells, every wanted cell a finite number. That is nearly every file ksph is given,
//! and for it the csv reader's general state machine, its per-record bookkeeping and the line
//! counting behind good messages cost more than the numbers. Anything else (a quote, a bad cell,
//! a short row) returns `None`, and the caller reads the file again with the csv reader, which
//! then finds the defect and names it; so this path never has to say what is wrong, only be sure
//! that nothing is. The fuzz tests check that both paths give the same table.
//!
//! The rows are parsed in chunks on the rayon pool and joined in order: the same table for any
//! number of threads.

use rayon::prelude::*;

/// About this many bytes per chunk: enough rows to make a task worth spawning.
const CHUNK_BYTES: usize = 1 << 18;

/// What [`rows`] reads.
pub(super) struct Rows {
    /// Per column: its values if the column was wanted.
    pub columns: Vec<Option<Vec<f64>>>,
    /// The line of each row (the file's first line is 1).
    pub lines: Vec<u64>,
}

/// Where the rows are and how their lines are numbered.
pub(super) struct Body<'d> {
    /// The whole data; the rows start at byte `start`.
    pub data: &'d [u8],
    pub start: usize,
    /// One MPI rank's share: `skipped` lines of the file lie between the header and the rows
    /// at byte `gap` and beyond (see `Lines`).
    pub gap: usize,
    pub skipped: u64,
}

/// The rows of `body` with `cells` cells each, the cells of the columns `wanted` says yes to
/// parsed; `None` where the file is not plain (see the module's comment).
pub(super) fn rows(body: &Body, cells: usize, wanted: &[bool]) -> Option<Rows> {
    let rest = &body.data[body.start..];
    if memchr::memchr(b'"', rest).is_some() {
        return None;
    }
    // The csv reader reads every cell as UTF-8, the unwanted ones too.
    std::str::from_utf8(rest).ok()?;
    let chunks = chunks(rest);
    let parsed: Vec<Chunk> = chunks
        .par_iter()
        .map(|&(at, chunk)| parse_chunk(chunk, body.start + at, cells, wanted))
        .collect::<Option<_>>()?;

    // Line numbers: the newlines before the rows, then each chunk's own.
    let mut before = memchr::memchr_iter(b'\n', &body.data[..body.start]).count() as u64;
    let total_rows = parsed.iter().map(|c| c.lines.len()).sum();
    let mut columns: Vec<Option<Vec<f64>>> = wanted
        .iter()
        .map(|&w| w.then(|| Vec::with_capacity(total_rows)))
        .collect();
    let mut lines = Vec::with_capacity(total_rows);
    for chunk in parsed {
        for &(newlines, at) in &chunk.lines {
            lines.push(before + newlines + 1 + if at >= body.gap { body.skipped } else { 0 });
        }
        before += chunk.newlines;
        for (all, part) in columns.iter_mut().zip(chunk.columns) {
            if let (Some(all), Some(part)) = (all, part) {
                all.extend_from_slice(&part);
            }
        }
    }
    Some(Rows { columns, lines })
}

/// `text` cut after newlines into pieces of about [`CHUNK_BYTES`], each with its byte offset.
fn chunks(text: &[u8]) -> Vec<(usize, &[u8])> {
    let mut pieces = Vec::with_capacity(text.len() / CHUNK_BYTES + 1);
    let mut at = 0;
    while at < text.len() {
        let mut end = (at + CHUNK_BYTES).min(text.len());
        if end < text.len() {
            end = memchr::memchr(b'\n', &text[end..]).map_or(text.len(), |i| end + i + 1);
        }
        pieces.push((at, &text[at..end]));
        at = end;
    }
    pieces
}

/// One chunk's rows.
struct Chunk {
    columns: Vec<Option<Vec<f64>>>,
    /// Per row: the newlines before it in the chunk, and its byte offset in the data.
    lines: Vec<(u64, usize)>,
    newlines: u64,
}

/// The rows of one chunk (it ends after a newline, or at the end of the data), in one pass
/// over the bytes: each cell found with `memchr` and parsed where it lies.
fn parse_chunk(chunk: &[u8], offset: usize, cells: usize, wanted: &[bool]) -> Option<Chunk> {
    // A carriage return ends a record for the csv reader; only the one of a CRLF line end (or
    // the data's last byte) is plain.
    if memchr::memchr_iter(b'\r', chunk).any(|i| i + 1 < chunk.len() && chunk[i + 1] != b'\n') {
        return None;
    }
    let mut columns: Vec<Option<Vec<f64>>> = wanted
        .iter()
        .map(|&w| w.then(|| Vec::with_capacity(chunk.len() / 16)))
        .collect();
    let mut lines = Vec::with_capacity(chunk.len() / 16);
    let mut newlines = 0;
    let mut i = 0;
    while i < chunk.len() {
        // Blank lines are skipped, as the csv reader skips them.
        match chunk[i] {
            b'\n' => {
                newlines += 1;
                i += 1;
                continue;
            }
            b'\r' => {
                i += 1;
                continue;
            }
            _ => {}
        }
        lines.push((newlines, offset + i));
        let mut cell = 0;
        loop {
            let end = memchr::memchr2(b',', b'\n', &chunk[i..]).map_or(chunk.len(), |e| i + e);
            if let Some(Some(values)) = columns.get_mut(cell) {
                values.push(finite(trim(&chunk[i..end]))?);
            }
            cell += 1;
            i = end + 1;
            if end == chunk.len() || chunk[end] == b'\n' {
                break;
            }
        }
        if cell != cells {
            return None;
        }
        if i <= chunk.len() {
            newlines += 1;
        }
    }
    Some(Chunk {
        columns,
        lines,
        newlines,
    })
}

/// `cell` without the whitespace around it. The csv reader trims Unicode whitespace; any
/// other than ASCII's is left here, and the cell then fails to parse (the csv path reads it).
fn trim(cell: &[u8]) -> &[u8] {
    // `char::is_whitespace` in ASCII: tab, line feed, vertical tab, form feed, return, space.
    let space = |b: &u8| matches!(b, b'\t' | b'\n' | 0x0b | 0x0c | b'\r' | b' ');
    let start = cell.iter().position(|b| !space(b)).unwrap_or(cell.len());
    let end = cell.iter().rposition(|b| !space(b)).map_or(start, |e| e + 1);
    &cell[start..end]
}

/// The cell's value if it is a finite number (`parse_cell` says why not, on the csv path).
/// fast-float2 parses what the standard library parses, a little faster; a test checks the
/// two agree on awkward cells, and the fuzz tests on many more.
fn finite(cell: &[u8]) -> Option<f64> {
    fast_float2::parse::<f64, _>(cell).ok().filter(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::finite;

    #[test]
    fn fast_float2_reads_cells_as_the_standard_library_does() {
        let cells = [
            "0",
            "-0",
            "+0",
            "1",
            "+1",
            "-1",
            "1.",
            ".5",
            "-.5",
            "+.5e-3",
            "1e5",
            "1E5",
            "1e+5",
            "1e-5",
            "1.e5",
            ".e5",
            ".",
            "e5",
            "1e",
            "1e+",
            "1e-",
            "+",
            "-",
            "",
            " 1",
            "1 ",
            "1_0",
            "0x10",
            "1,5",
            "--1",
            "+-1",
            "1e5.5",
            "1.2.3",
            "00012",
            "4.9e-324",
            "2.4e-324",
            "1e-400",
            "1.7976931348623157e308",
            "1.7976931348623159e308",
            "1e309",
            "inf",
            "-inf",
            "Infinity",
            "nan",
            "NaN",
            "infinity1",
            "0.30000000000000004",
            "123456789012345678901234567890",
            "1e00000000000000000001",
            "9007199254740993",
            "2.2250738585072011e-308",
            "１",
            "1\u{a0}",
        ];
        for cell in cells {
            let std = cell.parse::<f64>().ok().filter(|v| v.is_finite());
            assert_eq!(
                finite(cell.as_bytes()).map(f64::to_bits),
                std.map(f64::to_bits),
                "{cell:?}"
            );
        }
    }
}
