//! What a file is, by its first bytes rather than its name: the HDF5 signature, a zip archive
//! (`.npz`), NumPy's magic (`.npy`), text (CSV) or something else. Extensions lie (a CSV saved as
//! `x.hdf5`, a snapshot renamed `.csv`); the content decides, and a note says when it disagrees
//! with the name.

use crate::failure::Failure;
use std::io::Read;
use std::path::Path;

/// The first bytes of every HDF5 file (the format's signature; the HDF5 specification also allows
/// a user block before it at 512, 1024, … bytes, which SPH codes do not write).
pub const HDF5_SIGNATURE: [u8; 8] = *b"\x89HDF\r\n\x1a\n";
/// NumPy's `.npy` magic string.
const NPY_MAGIC: [u8; 6] = *b"\x93NUMPY";
/// A zip archive's local-file header, and the end record that an empty archive starts with.
const ZIP_MAGIC: [[u8; 4]; 2] = [*b"PK\x03\x04", *b"PK\x05\x06"];
/// How much of a file is looked at to call it text.
const SNIFF: usize = 8192;

/// A file's kind by content.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Content {
    Hdf5,
    Zip,
    Npy,
    /// UTF-8 without NUL bytes in the first 8 KiB (also an empty file), up to a bad byte per
    /// hundred.
    Text,
    Binary,
}

impl Content {
    /// What the kind is called in messages.
    pub fn describe(self) -> &'static str {
        match self {
            Content::Hdf5 => "an HDF5 file",
            Content::Zip => "a zip archive (.npz)",
            Content::Npy => "a NumPy .npy file",
            Content::Text => "CSV text",
            Content::Binary => "binary data",
        }
    }

    /// The kind a file name promises by its extension, if it promises one.
    pub fn by_name(path: &Path) -> Option<Content> {
        let extension = path.extension().and_then(|e| e.to_str())?.to_ascii_lowercase();
        Some(match extension.as_str() {
            "h5" | "hdf5" | "he5" | "hdf" => Content::Hdf5,
            "npz" => Content::Zip,
            "npy" => Content::Npy,
            "csv" | "txt" | "tsv" => Content::Text,
            _ => return None,
        })
    }
}

/// The first bytes of `path`, named in a message when it cannot be opened.
fn head(path: &Path) -> Result<Vec<u8>, Failure> {
    let file = std::fs::File::open(path).map_err(|e| Failure(format!("cannot read {}: {e}", path.display())))?;
    let mut head = Vec::with_capacity(SNIFF);
    file.take(SNIFF as u64)
        .read_to_end(&mut head)
        .map_err(|e| Failure(format!("cannot read {}: {e}", path.display())))?;
    Ok(head)
}

/// The kind of `bytes`, the start of a file (`complete` when they are the whole file).
pub fn classify(bytes: &[u8], complete: bool) -> Content {
    if bytes.starts_with(&HDF5_SIGNATURE) {
        return Content::Hdf5;
    }
    if bytes.starts_with(&NPY_MAGIC) {
        return Content::Npy;
    }
    if ZIP_MAGIC.iter().any(|m| bytes.starts_with(m)) {
        return Content::Zip;
    }
    if bytes.contains(&0) {
        return Content::Binary;
    }
    // Text with a few bad bytes (a Latin-1 "é" in a header, one bad cell) is still a CSV file,
    // whose reader names the line and column; binary data is mostly bad bytes.
    let mut bad: usize = bytes.utf8_chunks().map(|c| c.invalid().len()).sum();
    if !complete {
        // A character cut by the end of the sample is not a bad byte.
        bad = bad.saturating_sub(3);
    }
    if bad > bytes.len() / 100 + 1 {
        Content::Binary
    } else {
        Content::Text
    }
}

/// The kind of the file at `path`, by content; with a note on stderr when its name promises
/// another kind (`what` names the flag, e.g. `--particles`).
pub fn sniff(path: &Path, what: &str) -> Result<Content, Failure> {
    let bytes = head(path)?;
    let content = classify(&bytes, bytes.len() < SNIFF);
    if let Some(named) = Content::by_name(path)
        && named != content
        && content != Content::Binary
        // A build without HDF5 refuses such a file in one message that says what it is.
        && !(content == Content::Hdf5 && cfg!(not(feature = "hdf5")))
    {
        eprintln!(
            "ksph: note: {what} {}: the name says {}, but the content is {}; read as {}",
            path.display(),
            named.describe(),
            content.describe(),
            content.describe()
        );
    }
    Ok(content)
}

/// The message for a file that is none of the kinds ksph reads.
pub fn unreadable(path: &Path, what: &str, readable: &str) -> Failure {
    let bytes = head(path).unwrap_or_default();
    let shown: Vec<String> = bytes.iter().take(8).map(|b| format!("{b:02x}")).collect();
    Failure(format!(
        "{what} {}: not a file ksph can read: it is neither {readable} (no HDF5 signature, no zip or \
         NumPy magic, and not UTF-8 text; it starts with the bytes {})",
        path.display(),
        shown.join(" ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_by_their_first_bytes() {
        assert_eq!(classify(b"\x89HDF\r\n\x1a\n\0\0", false), Content::Hdf5);
        assert_eq!(classify(b"\x93NUMPY\x01\x00", false), Content::Npy);
        assert_eq!(classify(b"PK\x03\x04rest", false), Content::Zip);
        assert_eq!(classify(b"x,y,f\n0,0,1\n", true), Content::Text);
        assert_eq!(classify(b"", true), Content::Text);
        assert_eq!(classify(b"\xff\xfe\xfdx,y\n", true), Content::Binary);
        // One bad byte (Latin-1 in a header, a bad cell): a CSV file, whose reader names it.
        assert_eq!(classify(b"x,\xe9y\n0,1\n", true), Content::Text);
        assert_eq!(classify(b"x,y\n0,\xff\n", true), Content::Text);
        assert_eq!(classify(b"x,\0y", true), Content::Binary);
        // "é" cut after its first byte at the end of a sample, not of the file.
        assert_eq!(classify(b"x,\xc3", false), Content::Text);
    }

    #[test]
    fn names_promise_kinds() {
        assert_eq!(Content::by_name(Path::new("a/b.HDF5")), Some(Content::Hdf5));
        assert_eq!(Content::by_name(Path::new("b.npz")), Some(Content::Zip));
        assert_eq!(Content::by_name(Path::new("b.csv")), Some(Content::Text));
        assert_eq!(Content::by_name(Path::new("b")), None);
    }
}
