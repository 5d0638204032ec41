//! The one way every output of ksph is written (issue 20): `approx --out` in every format,
//! `--image`, `tradeoff --out/--plot`, `audit --vtu/--plot`, the MPI writer, and standard output.
//!
//! - A regular file, or a name that does not exist yet, is replaced atomically: a temporary in
//!   the same folder, fsync, rename, fsync of the folder. A failed run leaves the old file and no
//!   temporary.
//! - A symlink (or a chain of them) is followed, and its final target is replaced so in its own
//!   folder: the link stays a link.
//! - Anything else (a device such as /dev/null, a FIFO, /dev/stdout) is opened and written
//!   through, never replaced or removed. A format that needs a real file (a zip archive, HDF5
//!   by path) is written to a temporary file first and its bytes copied through at the end.
//! - A reader that went away (EPIPE) ends the program quietly with status 141, as SIGPIPE would
//!   in a C program: [`broken_pipe`], after removing this process's temporaries.

use crate::failure::Failure;
use std::fmt::Display;
use std::fs::{self, File, OpenOptions, Permissions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use tempfile::NamedTempFile;

/// The exit status of a program killed by SIGPIPE in a shell: 128 + 13.
pub const EXIT_BROKEN_PIPE: i32 = 141;

/// Links followed before giving up, as Linux's ELOOP limit.
const MAX_LINKS: usize = 40;

/// What a writer needs from its output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Need {
    /// Bytes in order (CSV, XML, images): a device or pipe gets them as they come.
    Stream,
    /// A real file to seek in or to name (a zip archive, HDF5 through the C library).
    File,
}

/// Temporaries alive in this process, removed by [`broken_pipe`]: `process::exit` runs no
/// destructors.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Ends the program quietly because the reader of its output went away: status 141, no message,
/// no temporary left behind.
pub fn broken_pipe() -> ! {
    for path in live().iter() {
        let _ = fs::remove_file(path);
    }
    std::process::exit(EXIT_BROKEN_PIPE)
}

/// Passes `r` on, unless it is a closed pipe, which ends the program ([`broken_pipe`]).
fn quiet<T>(r: io::Result<T>) -> io::Result<T> {
    match r {
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => broken_pipe(),
        r => r,
    }
}

/// Standard output for reports and tables: a reader that went away (`ksph demo | head -1`) ends
/// the program quietly instead of an error or a panic.
pub struct Stdout(io::StdoutLock<'static>);

pub fn stdout() -> Stdout {
    Stdout(io::stdout().lock())
}

impl Write for Stdout {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        quiet(self.0.write(buf))
    }

    fn flush(&mut self) -> io::Result<()> {
        quiet(self.0.flush())
    }
}

/// Refuses `-` for a flag that does not write to standard output, by name and with the reason
/// (`why`: what standard output carries), so that `-` is never taken for a file name.
pub fn refuse_stdout(flag: &str, path: &Path, why: &str) -> Result<(), Failure> {
    if path == Path::new("-") {
        return Err(Failure(format!(
            "{flag} -: {flag} writes a file, not standard output ({why}); give a file name, or /dev/stdout to \
             write through to it"
        )));
    }
    Ok(())
}

/// The reason of a writer's failure: the system's own message where an I/O error is behind it
/// (a full disk is "No space left on device" in every format), else the writer's.
pub fn reason(e: &(dyn std::error::Error + 'static)) -> String {
    let mut at = Some(e);
    while let Some(e) = at {
        if let Some(io) = e.downcast_ref::<io::Error>() {
            return io.to_string();
        }
        at = e.source();
    }
    e.to_string()
}

/// A temporary file, registered in [`LIVE`] while it exists.
struct Temp {
    file: NamedTempFile,
    _live: Live,
}

/// The registration of a temporary in [`LIVE`], undone when dropped. (`NamedTempFile`'s own drop
/// removes the file.)
struct Live(PathBuf);

impl Drop for Live {
    fn drop(&mut self) {
        live().retain(|p| *p != self.0);
    }
}

impl Temp {
    /// Hidden, named after the target, with the permissions a plain `File::create` gives under
    /// the usual umask, not tempfile's 0600.
    fn new(name: &str, folder: &Path) -> io::Result<Temp> {
        let prefix = format!(".{name}.");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".part");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(Permissions::from_mode(0o644));
        }
        let file = builder.tempfile_in(folder)?;
        live().push(file.path().to_path_buf());
        let registered = Live(file.path().to_path_buf());
        Ok(Temp {
            file,
            _live: registered,
        })
    }

    fn path(&self) -> &Path {
        self.file.path()
    }

    fn as_file(&self) -> &File {
        self.file.as_file()
    }

    fn as_file_mut(&mut self) -> &mut File {
        self.file.as_file_mut()
    }

    /// Renames the file to `to`; on failure it is removed.
    fn persist(self, to: &Path) -> io::Result<()> {
        let Temp { file, _live } = self;
        drop(_live);
        file.persist(to).map(drop).map_err(|e| e.error)
    }
}

/// What a destination turned out to be.
enum Resolved {
    /// A regular file (with its permissions) or a new name: this path, links followed.
    Replace(PathBuf, Option<Permissions>),
    /// Not a regular file, or a file this process already has open (through /proc).
    Through {
        append: bool,
    },
    Folder,
}

/// Follows the links of `path` one by one (a link's target is read relative to the link's
/// folder) to what it names.
fn resolve(path: &Path) -> io::Result<Resolved> {
    let mut at = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        let meta = match fs::symlink_metadata(&at) {
            Ok(m) => m,
            // A new name (also a link's missing target); its folder is checked by the caller.
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Resolved::Replace(at, None)),
            Err(e) => return Err(e),
        };
        let kind = meta.file_type();
        if kind.is_symlink() {
            let folder = fs::canonicalize(folder_of(&at))?;
            // /dev/stdout and /dev/fd/N lead to /proc/self/fd/N: a file this process already has
            // open, perhaps for appending (`>>`), which must get the bytes, not be replaced.
            if folder.starts_with("/proc") {
                let regular = fs::metadata(path).is_ok_and(|m| m.is_file());
                return Ok(Resolved::Through { append: regular });
            }
            at = folder.join(fs::read_link(&at)?);
        } else if kind.is_file() {
            return Ok(Resolved::Replace(at, Some(meta.permissions())));
        } else if kind.is_dir() {
            return Ok(Resolved::Folder);
        } else {
            return Ok(Resolved::Through { append: false });
        }
    }
    Err(io::Error::other("too many levels of symbolic links"))
}

fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Where the bytes go besides the temporary.
enum Through {
    Stdout(io::Stdout),
    File(File),
}

impl Write for Through {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            Through::Stdout(s) => s.write(buf),
            Through::File(f) => f.write(buf),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        match self {
            Through::Stdout(s) => s.flush(),
            Through::File(f) => f.flush(),
        }
    }
}

enum Sink {
    /// A temporary in the target's folder, renamed over it by `commit`.
    Replace {
        temp: Temp,
        target: PathBuf,
        permissions: Option<Permissions>,
    },
    /// Written through; with [`Need::File`] to a temporary first, copied through by `commit`.
    Through { to: Through, staging: Option<Temp> },
}

/// One output being written. Bytes go in through [`Write`] (or [`OutputFile::file`] /
/// [`OutputFile::temp_path`] for writers that need a real file); [`OutputFile::commit`] puts
/// them in place. Dropped without a commit, it leaves no temporary (a device or pipe may have
/// had some bytes already).
pub struct OutputFile {
    /// The path as the user gave it, for messages; `None`: standard output.
    shown: Option<PathBuf>,
    sink: Sink,
}

impl OutputFile {
    /// Opens `path` for `flag` (before the work, so that an unwritable path fails at once).
    pub fn create(flag: &str, path: &Path, need: Need) -> Result<OutputFile, Failure> {
        // The callers that take `-` for standard output decide so before: here it is no name.
        refuse_stdout(flag, path, "not in this run")?;
        let cannot = |e: &dyn Display| Failure(format!("cannot write {}: {e}", path.display()));
        let sink = match resolve(path).map_err(|e| cannot(&e))? {
            Resolved::Folder => return Err(cannot(&"it is a folder")),
            Resolved::Replace(target, permissions) => {
                let folder = folder_of(&target);
                if !folder.is_dir() {
                    return Err(cannot(&format_args!("the folder {} does not exist", folder.display())));
                }
                let name = target.file_name().and_then(|n| n.to_str()).unwrap_or("out");
                let temp = Temp::new(name, folder).map_err(|e| cannot(&temp_error(&e)))?;
                Sink::Replace {
                    temp,
                    target,
                    permissions,
                }
            }
            Resolved::Through { append } => {
                // No truncation: a device has none, and a file reached through /proc was opened
                // by the shell as it wanted. A FIFO blocks here until it has a reader.
                let mut options = OpenOptions::new();
                if append {
                    options.append(true);
                } else {
                    options.write(true);
                }
                let to = Through::File(options.open(path).map_err(|e| cannot(&e))?);
                Sink::Through {
                    to,
                    staging: staging(need).map_err(|e| cannot(&temp_error(&e)))?,
                }
            }
        };
        Ok(OutputFile {
            shown: Some(path.to_path_buf()),
            sink,
        })
    }

    /// Standard output.
    pub fn stdout(need: Need) -> Result<OutputFile, Failure> {
        let staging = staging(need).map_err(|e| Failure(format!("cannot write to stdout: {}", temp_error(&e))))?;
        Ok(OutputFile {
            shown: None,
            sink: Sink::Through {
                to: Through::Stdout(io::stdout()),
                staging,
            },
        })
    }

    /// The message for a failure to write this output, naming the path the user gave.
    pub fn cannot(&self, e: &dyn Display) -> Failure {
        cannot_write(self.shown.as_deref(), e)
    }

    /// The path as the user gave it (`-` for standard output).
    pub fn path(&self) -> &Path {
        self.shown.as_deref().unwrap_or(Path::new("-"))
    }

    /// The real file a writer that seeks or names its file writes to (opened with
    /// [`Need::File`]); without one, this output's own path.
    pub fn temp_path(&self) -> &Path {
        match &self.sink {
            Sink::Replace { temp, .. }
            | Sink::Through {
                staging: Some(temp), ..
            } => temp.path(),
            Sink::Through { staging: None, .. } => self.path(),
        }
    }

    /// The real file behind this output (opened with [`Need::File`]).
    pub fn file(&mut self) -> io::Result<&mut File> {
        match &mut self.sink {
            Sink::Replace { temp, .. }
            | Sink::Through {
                staging: Some(temp), ..
            } => Ok(temp.as_file_mut()),
            Sink::Through { staging: None, .. } => Err(io::Error::other("not opened as a file")),
        }
    }

    /// Puts the bytes in place: renames the temporary over the target and syncs its folder, or
    /// copies the temporary's bytes through.
    pub fn commit(self) -> Result<(), Failure> {
        let OutputFile { shown, sink } = self;
        let cannot = |e: &dyn Display| cannot_write(shown.as_deref(), e);
        match sink {
            Sink::Replace {
                temp,
                target,
                permissions,
            } => {
                let file = temp.as_file();
                // The replaced file's mode, not the temporary's.
                if let Some(p) = permissions {
                    file.set_permissions(p).map_err(|e| cannot(&e))?;
                }
                file.sync_all().map_err(|e| cannot(&e))?;
                temp.persist(&target).map_err(|e| cannot(&e))?;
                sync_folder(folder_of(&target)).map_err(|e| cannot(&e))
            }
            Sink::Through { mut to, staging } => {
                if let Some(staging) = &staging {
                    // By name: HDF5 wrote it through a descriptor of its own.
                    let mut from = File::open(staging.path()).map_err(|e| cannot(&e))?;
                    quiet(io::copy(&mut from, &mut to)).map_err(|e| cannot(&e))?;
                }
                quiet(to.flush()).map_err(|e| cannot(&e))
            }
        }
    }
}

impl Write for OutputFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        // The file itself, not `NamedTempFile`, whose errors name the temporary.
        quiet(match &mut self.sink {
            Sink::Replace { temp, .. }
            | Sink::Through {
                staging: Some(temp), ..
            } => temp.as_file_mut().write(buf),
            Sink::Through { to, staging: None } => to.write(buf),
        })
    }

    fn flush(&mut self) -> io::Result<()> {
        quiet(match &mut self.sink {
            Sink::Replace { temp, .. }
            | Sink::Through {
                staging: Some(temp), ..
            } => temp.as_file_mut().flush(),
            Sink::Through { to, staging: None } => to.flush(),
        })
    }
}

fn cannot_write(shown: Option<&Path>, e: &dyn Display) -> Failure {
    match shown {
        Some(p) => Failure(format!("cannot write {}: {e}", p.display())),
        None => Failure(format!("cannot write to stdout: {e}")),
    }
}

/// A temporary for a [`Need::File`] writer whose output is not a file, in the system's folder
/// for temporaries (`TMPDIR`).
fn staging(need: Need) -> io::Result<Option<Temp>> {
    match need {
        Need::Stream => Ok(None),
        Need::File => Temp::new("ksph", &std::env::temp_dir()).map(Some),
    }
}

/// tempfile's message ends with the temporary's name, which the user never asked for.
fn temp_error(e: &io::Error) -> String {
    let message = e.to_string();
    message.split(" at path ").next().unwrap_or_default().to_string()
}

/// Makes the rename durable. A folder that cannot be opened or synced on this file system
/// (EINVAL) is no failure of the write.
fn sync_folder(folder: &Path) -> io::Result<()> {
    let Ok(dir) = File::open(folder) else {
        return Ok(());
    };
    match dir.sync_all() {
        Err(e) if matches!(e.kind(), io::ErrorKind::InvalidInput | io::ErrorKind::Unsupported) => Ok(()),
        r => r,
    }
}
