//! The arguments every command shares, declared once and flattened into each command's
//! clap struct: the spec with its `--set` overrides, `--problem`, `--json`, and the one
//! figure flag (`--figure FILE`, the format from the extension).
//!
//! Owns the flags' names and help texts; what they mean is the commands layer's.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::commands::spec::{self, Loaded};
use crate::report::Failure;

/// The spec file and the overrides applied to it.
#[derive(Debug, Args)]
pub struct SpecArgs {
    /// The spec file (`-`: standard input).
    pub spec: PathBuf,
    #[command(flatten)]
    pub set: SetArg,
}

/// `--set NAME=VALUE`, alone for the commands whose spec is optional or comes with others.
#[derive(Debug, Args)]
pub struct SetArg {
    /// Override a field of the spec, e.g. `running.contact_speed=7.5m/s`,
    /// `sprinter.mass=80kg` (repeatable; checked like the spec and echoed in the report).
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
}

impl SpecArgs {
    /// Read and check the spec with its overrides; diagnostics coloured only for text on a
    /// terminal.
    pub fn load(&self, json: bool) -> Result<Loaded, Failure> {
        spec::load(&self.spec, &self.set.set, crate::diag::use_color() && !json)
    }

    pub fn path(&self) -> &Path {
        &self.spec
    }
}

/// `--problem NAME`.
#[derive(Debug, Args)]
pub struct ProblemArg {
    /// The problem (default: the first in the file).
    #[arg(long)]
    pub problem: Option<String>,
}

/// `--json`.
#[derive(Debug, Args)]
pub struct JsonArg {
    /// Print the stable JSON document instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `--figure FILE`, repeatable: the command's figure, PNG or SVG by the file's extension.
#[derive(Debug, Args)]
pub struct FigureArg {
    /// Write the figure to FILE, PNG or SVG by its extension (repeatable, e.g. `--figure
    /// d.png --figure d.svg`).
    #[arg(long = "figure", value_name = "FILE")]
    pub figures: Vec<PathBuf>,
}

impl FigureArg {
    /// Each figure file with its format; an extension other than `.png` or `.svg` is refused
    /// before anything is computed.
    pub fn formats(&self) -> Result<Vec<(&Path, crate::plot::Format)>, Failure> {
        self.figures
            .iter()
            .map(|p| {
                Ok((
                    p.as_path(),
                    crate::commands::files::figure_format("--figure", p)?,
                ))
            })
            .collect()
    }

    /// The files, for the clash check.
    pub fn outputs(&self) -> Vec<(&'static str, &Path)> {
        self.figures
            .iter()
            .map(|p| ("--figure", p.as_path()))
            .collect()
    }
}

/// Write a command's files (atomically, through the one writer) and say so on `err` for a
/// text report.
pub fn write_files(
    files: &[crate::commands::files::FileOut],
    json: bool,
    err: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    for f in files {
        crate::commands::files::write_one(&f.path, &f.bytes)?;
        if !json {
            let _ = writeln!(err, "{}", f.wrote());
        }
    }
    Ok(())
}
