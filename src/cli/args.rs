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

/// `--figure FILE`, repeatable: the command's figure, PNG, SVG or PDF by the file's extension,
/// with the options every figure takes (docs/figures.md).
#[derive(Debug, Args)]
pub struct FigureArg {
    /// Write the figure to FILE, PNG, SVG or PDF by its extension (repeatable, e.g. `--figure
    /// d.png --figure d.pdf`).
    #[arg(long = "figure", value_name = "FILE")]
    pub figures: Vec<PathBuf>,
    /// Axis ranges of the figure by the axis's name, in the unit it shows, e.g.
    /// `--range y=-0.2:0.3,z=0.7:1` (repeatable).
    #[arg(long = "range", value_name = "NAME=LO:HI,…")]
    pub ranges: Vec<String>,
    /// `equal`: one unit as long across as up (axes in one unit only); `auto`: each axis spans
    /// what it shows (the default).
    #[arg(long, value_name = "equal|auto")]
    pub aspect: Option<String>,
    /// The colour scale's ends, the same on every panel and every figure drawn with it, e.g.
    /// `--color-range 0:20` (domain maps and synergy figures).
    #[arg(long = "color-range", value_name = "LO:HI", allow_hyphen_values = true)]
    pub color_range: Option<String>,
    /// The tick labels' size in pixels (PNG) or points (SVG, PDF); titles and axis names keep
    /// their proportion to it.
    #[arg(long = "font-size", value_name = "PX")]
    pub font_size: Option<f64>,
}

impl FigureArg {
    /// Each figure file with its format, and the options: an extension other than `.png`,
    /// `.svg` or `.pdf`, or an option that does not parse, is refused before anything is
    /// computed.
    pub fn formats(&self) -> Result<crate::commands::files::Figures<'_>, Failure> {
        use crate::plot::style;
        let files = self
            .figures
            .iter()
            .map(|p| {
                Ok((
                    p.as_path(),
                    crate::commands::files::figure_format("--figure", p)?,
                ))
            })
            .collect::<Result<Vec<_>, Failure>>()?;
        let flags = style::CLI_FLAGS;
        let mut ranges = Vec::new();
        for text in &self.ranges {
            for (name, r) in style::parse_ranges(text, flags.range).map_err(Failure::argument)? {
                if ranges.iter().any(|(n, _): &(String, _)| *n == name) {
                    return Err(Failure::argument(format!(
                        "{}: axis {name} is given twice",
                        flags.range
                    )));
                }
                ranges.push((name, r));
            }
        }
        let parsed = crate::plot::Style {
            font_size: self
                .font_size
                .map(|s| style::check_font_size(s, flags.font_size))
                .transpose()
                .map_err(Failure::argument)?,
            ranges,
            aspect: self
                .aspect
                .as_deref()
                .map(|a| style::parse_aspect(a, flags.aspect))
                .transpose()
                .map_err(Failure::argument)?,
            color_range: self
                .color_range
                .as_deref()
                .map(|c| style::parse_color_range(c, flags.color_range))
                .transpose()
                .map_err(Failure::argument)?,
        };
        if files.is_empty() && parsed != crate::plot::Style::default() {
            return Err(Failure::argument(
                "--range, --aspect, --color-range and --font-size shape a figure: ask for one with --figure FILE",
            ));
        }
        Ok(crate::commands::files::Figures {
            files,
            style: parsed,
            flags,
        })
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
