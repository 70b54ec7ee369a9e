//! The one writer of every command's output files: atomic writes (a temporary file beside the
//! target, then a rename; through symlinks, keeping the mode), the refusal of outputs that
//! would overwrite an input or each other (files compared by device and inode), and the one
//! failure a file that cannot be written gets from every command (code `io`, exit 1).
//!
//! Owns file output only; what goes into a file is computed by the stages (CSV bytes, figures
//! rendered by `crate::plot::render`). Interrupted writes are cleaned up by `signals`.

use std::path::{Path, PathBuf};

use crate::plot::style::StyleFlags;
use crate::plot::{Accepts, Drawing, Format, Style};
use crate::report::Failure;

use super::signals;

/// One file a command writes: the flag that asked for it, where, and its bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct FileOut {
    pub flag: String,
    pub path: PathBuf,
    pub bytes: Vec<u8>,
    /// What it holds, for the CLI's `wrote FILE (…)` line, e.g. `6 steps`; empty for none.
    pub what: String,
}

impl FileOut {
    pub fn new(flag: &str, path: &Path, bytes: Vec<u8>, what: impl Into<String>) -> FileOut {
        FileOut {
            flag: flag.to_string(),
            path: path.to_path_buf(),
            bytes,
            what: what.into(),
        }
    }

    /// `wrote FILE` or `wrote FILE (what)`.
    pub fn wrote(&self) -> String {
        if self.what.is_empty() {
            format!("wrote {}", self.path.display())
        } else {
            format!("wrote {} ({})", self.path.display(), self.what)
        }
    }
}

/// Write every file atomically, in order; the first that cannot be written is the failure
/// (code `io`, exit 1; the ones before it are written, none is half-written).
pub fn write(files: &[FileOut]) -> Result<(), Failure> {
    for f in files {
        write_one(&f.path, &f.bytes)?;
    }
    Ok(())
}

/// Write one file atomically, failing as [`write()`] does.
pub fn write_one(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    write_atomically(path, bytes).map_err(|e| cannot_write(path, &e))
}

/// The failure of an output that cannot be written: code `io`, exit 1 (docs/cli.md).
pub fn cannot_write(path: &Path, e: &dyn std::fmt::Display) -> Failure {
    Failure::coded("io", format!("cannot write {}: {e}", path.display()), 1)
}

/// The failure of an input that cannot be read (missing, a directory, unreadable): a wrong
/// argument, exit 2, as docs/cli.md says of a missing file.
pub fn cannot_read(path: &Path, e: &dyn std::fmt::Display) -> Failure {
    Failure::coded("io", format!("cannot read {}: {e}", path.display()), 2)
}

/// Read an input file, failing as [`cannot_read`] says.
pub fn read(path: &Path) -> Result<Vec<u8>, Failure> {
    std::fs::read(path).map_err(|e| cannot_read(path, &e))
}

/// The format of a figure file from its extension: `.png`, `.svg` or `.pdf`, else a usage
/// failure naming the flag (bytes of one format under another name would mislead every
/// viewer).
pub fn figure_format(flag: &str, path: &Path) -> Result<crate::plot::Format, Failure> {
    crate::plot::Format::of(path).ok_or_else(|| {
        Failure::argument(format!(
            "{flag} {}: a figure file must end in .png, .svg or .pdf (the format is taken from the extension)",
            path.display()
        ))
    })
}

/// The figures a command is asked for: each file with its format, the options they share,
/// and how the front end spells those options (for its messages).
#[derive(Debug, Clone, PartialEq)]
pub struct Figures<'a> {
    pub files: Vec<(&'a Path, Format)>,
    pub style: Style,
    pub flags: StyleFlags,
}

impl Default for Figures<'_> {
    fn default() -> Self {
        Figures {
            files: Vec::new(),
            style: Style::default(),
            flags: crate::plot::style::CLI_FLAGS,
        }
    }
}

impl<'a> Figures<'a> {
    /// The figure files alone, with every figure's own look.
    pub fn plain(files: Vec<(&'a Path, Format)>) -> Figures<'a> {
        Figures {
            files,
            ..Figures::default()
        }
    }

    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    /// Refuse, before anything is computed, options a figure of this kind cannot honour
    /// (`accepts`: what it will honour); the same check runs again when it is drawn.
    pub fn check(&self, accepts: &Accepts) -> Result<(), Failure> {
        if self.files.is_empty() {
            return Ok(());
        }
        self.style
            .check(accepts, self.flags)
            .map_err(Failure::argument)
    }

    /// The figure drawn in each file's format, as files to write: a
    /// usage failure (exit 2) for options it cannot honour, code `figure` (exit 1) if
    /// drawing fails.
    pub fn render<D: Drawing>(&self, figure: &D) -> Result<Vec<FileOut>, Failure> {
        self.check(&figure.accepts())?;
        self.files
            .iter()
            .map(|(path, format)| {
                let bytes = crate::plot::render(figure, *format, &self.style).map_err(|e| {
                    Failure::coded("figure", format!("drawing the figure failed: {e}"), 1)
                })?;
                Ok(FileOut::new(self.flags.figure, path, bytes, ""))
            })
            .collect()
    }
}

/// Refuse outputs that would overwrite an input of the same command or that name one file
/// twice, as a usage failure (exit 2) before anything is computed.
pub fn check(inputs: &[&Path], outputs: &[(&str, &Path)]) -> Result<(), Failure> {
    check_outputs(inputs, outputs).map_err(|e| Failure::argument(e.to_string()))
}

/// Where a write to `path` lands: the file a symlink (or a chain of them, at most 40) points
/// to, so that writing replaces the target and keeps the link.
fn resolve(path: &Path) -> std::io::Result<std::path::PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&p)?;
                p = match p.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(std::io::Error::other(format!(
        "{}: too many levels of symbolic links",
        path.display()
    )))
}

/// Write `bytes` to `path` atomically: a temporary file in the same folder, then a rename, so
/// a reader never sees half a file and a failure leaves any previous file intact. A symlink is
/// written through (its target is replaced, the link kept) and an existing file keeps its
/// permissions; a new one gets the usual ones (0666 less the umask).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let target = resolve(path)?;
    let dir = target
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let existing = std::fs::metadata(&target).ok().map(|m| m.permissions());
    let prefix = temp_prefix(&target);
    sweep_stale(dir, &prefix);
    let own = format!("{prefix}{}.", std::process::id());
    let mut builder = tempfile::Builder::new();
    builder.prefix(&own);
    #[cfg(unix)]
    let new_file = {
        use std::os::unix::fs::PermissionsExt;
        std::fs::Permissions::from_mode(0o666)
    };
    #[cfg(unix)]
    builder.permissions(new_file);
    let mut tmp = builder.tempfile_in(dir)?;
    // Removed by the signal handler if SIGTERM or SIGINT comes before the rename.
    let _in_flight = signals::InFlight::new(tmp.path());
    tmp.write_all(bytes)?;
    test_pause();
    if let Some(p) = existing {
        tmp.as_file().set_permissions(p)?;
    }
    tmp.as_file().sync_all()?;
    tmp.persist(&target).map_err(|e| e.error)?;
    Ok(())
}

/// The test hook of `tests/hostile.rs`: `SLIPC_TEST_WRITE_PAUSE_MS` holds every write between
/// its temporary file and the rename, so a test can signal the process in between.
fn test_pause() {
    if let Some(ms) = std::env::var("SLIPC_TEST_WRITE_PAUSE_MS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    {
        std::thread::sleep(std::time::Duration::from_millis(ms.min(60_000)));
    }
}

/// When this process started (or first wrote), for [`sweep_stale`].
static STARTED: std::sync::OnceLock<std::time::SystemTime> = std::sync::OnceLock::new();

/// Note the process's start: temporary files older than it were left by an earlier run.
pub fn mark_process_start() {
    STARTED.get_or_init(std::time::SystemTime::now);
}

/// The name of `target`'s temporary files up to their writer's process id:
/// `.slipc-write.NAME.` (the name cut to 100 bytes, so the whole stays a legal file name).
fn temp_prefix(target: &Path) -> String {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut cut = name.len().min(100);
    while !name.is_char_boundary(cut) {
        cut -= 1;
    }
    format!(".slipc-write.{}.", &name[..cut])
}

/// Remove what an interrupted write of the same output left in `dir`: files named
/// `PREFIX<pid>.<random>` whose writer is not running (Linux: no `/proc/<pid>`) and which are
/// older than this process. Nothing else is touched; a failure to remove is ignored.
fn sweep_stale(dir: &Path, prefix: &str) {
    let started = *STARTED.get_or_init(std::time::SystemTime::now);
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let me = std::process::id();
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(prefix)) else {
            continue;
        };
        let Some((pid, random)) = rest.split_once('.') else {
            continue;
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        if pid == me || random.is_empty() || random.contains('.') {
            continue;
        }
        let proc = Path::new("/proc");
        if proc.is_dir() && proc.join(pid.to_string()).exists() {
            continue;
        }
        let old = e
            .metadata()
            .ok()
            .filter(|m| m.is_file())
            .and_then(|m| m.modified().ok())
            .is_some_and(|t| t < started);
        if old {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Why a command's outputs cannot be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OutputClash {
    #[error("{output} would overwrite {input}, an input of this command")]
    Input { output: String, input: String },
    #[error("{first} and {second} are the same file: give each output its own path")]
    Outputs { first: String, second: String },
}

/// A file's identity for comparison. An existing file is its device and inode (so a hard
/// link, `./spec.slip`, an absolute path and a symlink all name the same file), else for a
/// file still to be written its canonical folder and name (symlinks followed, as
/// [`write_atomically`] follows them).
#[derive(Debug, Clone, PartialEq, Eq)]
enum Identity {
    #[cfg(unix)]
    Inode(u64, u64),
    Path(std::path::PathBuf),
}

fn identity(path: &Path) -> Identity {
    let target = resolve(path).unwrap_or_else(|_| path.to_path_buf());
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let Ok(m) = std::fs::metadata(&target) {
            return Identity::Inode(m.dev(), m.ino());
        }
    }
    if let Ok(c) = std::fs::canonicalize(&target) {
        return Identity::Path(c);
    }
    let dir = target
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    Identity::Path(match (std::fs::canonicalize(dir), target.file_name()) {
        (Ok(d), Some(n)) => d.join(n),
        _ => target,
    })
}

/// Refuse outputs that would overwrite an input of the same command (the spec, a data file,
/// a checkpoint or shard being read) or that name one file twice. `outputs` are `(flag,
/// path)`; standard input and output (`-`) are never files here.
pub fn check_outputs(inputs: &[&Path], outputs: &[(&str, &Path)]) -> Result<(), OutputClash> {
    let is_stdio = |p: &Path| p.as_os_str() == "-";
    let ins: Vec<(usize, Identity)> = inputs
        .iter()
        .enumerate()
        .filter(|(_, p)| !is_stdio(p))
        .map(|(k, p)| (k, identity(p)))
        .collect();
    let mut seen: Vec<(String, Identity)> = Vec::new();
    for (flag, p) in outputs {
        let id = identity(p);
        let shown = format!("{flag} {}", p.display());
        if let Some((k, _)) = ins.iter().find(|(_, i)| *i == id) {
            return Err(OutputClash::Input {
                output: shown,
                input: inputs[*k].display().to_string(),
            });
        }
        if let Some((first, _)) = seen.iter().find(|(_, q)| *q == id) {
            return Err(OutputClash::Outputs {
                first: first.clone(),
                second: shown,
            });
        }
        seen.push((shown, id));
    }
    Ok(())
}
