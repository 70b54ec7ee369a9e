//! Diagnostics of the .slip front end: stable codes, messages with source spans and hints,
//! rendered for people (ariadne, colour only when asked) and for machines (JSON with 1-based
//! line and column).
//!
//! Owns the code table, which is also the user documentation (docs/language.md repeats it and
//! a test keeps the two in step). It must not know how specs are parsed or checked: the
//! parser and the checker build `Diagnostic`s, this module only presents them.

use serde::Serialize;
use std::fmt;
use std::ops::Range;
use thiserror::Error;

/// A byte range into the spec source.
pub type Span = Range<usize>;

macro_rules! codes {
    ($( $(#[doc = $doc:literal])* $name:ident = $code:literal, )*) => {
        /// Every diagnostic the front end can emit. Codes are stable: never renumber one,
        /// only add new ones. Serializes as its code string (`"E0101"`).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Code {
            $( $(#[doc = $doc])* $name, )*
        }

        impl Code {
            /// Every code, in numeric order.
            pub const ALL: &'static [Code] = &[$(Code::$name,)*];

            /// The stable code, e.g. `E0101`.
            pub fn as_str(self) -> &'static str {
                match self { $(Code::$name => $code,)* }
            }

            /// The documentation of the code (its doc comment), one paragraph.
            pub fn explain(self) -> &'static str {
                match self { $(Code::$name => concat!($($doc, "\n",)*),)* }
            }
        }
    };
}

codes! {
    /// Syntax error: the text does not follow the grammar at this point. The message lists
    /// what was expected.
    Syntax = "E0101",
    /// Parentheses, brackets or operator chains nest deeper than the parser allows (64
    /// levels of brackets, 256 operators deep). Name intermediate results with `let`.
    TooDeep = "E0102",
    /// The spec declares nothing: no model, gait, maneuver or problem.
    Empty = "E0103",
    /// The file is not text: it holds bytes that are not UTF-8 or control characters.
    NotText = "E0104",
    /// A number is out of range: it overflows to infinity, or a step index is too large.
    NumberRange = "E0105",
    /// An expression grows too large when its `let` bindings are inlined (more than 10,000
    /// operations): e.g. bindings that each use the previous one twice double at every step.
    ExpansionTooLarge = "E0106",
    /// The spec is larger than the parser reads (1 MiB, `syntax::parse::MAX_SOURCE_BYTES`):
    /// refused before it is parsed, so no input can make the parser hold gigabytes.
    SourceTooLarge = "E0107",
    /// A name is not defined where it is used. The hint suggests the nearest known name.
    UnknownName = "E0201",
    /// A name is defined twice in the same scope (declarations, fields, `let` bindings,
    /// controls), a `let` would hide a built-in name, or a criterion or synergy repeats an
    /// earlier one (its Jacobian row would be a copy).
    Duplicate = "E0202",
    /// A field that this declaration (or gait kind) does not take, or a field written as a
    /// block (or a block as a field).
    UnknownField = "E0203",
    /// A field that this declaration needs is missing (also: a gait without `= kind model`,
    /// a neutral gait without exactly three values).
    MissingField = "E0204",
    /// An unknown gait or maneuver kind after `=` in a header, or a header where none
    /// belongs.
    UnknownKind = "E0205",
    /// An unknown function, or a function called with the wrong number of arguments.
    UnknownFunction = "E0206",
    /// A name of the wrong sort: e.g. a problem's `gait` naming a model.
    WrongSort = "E0207",
    /// A variable that cannot be used here: an apex component in a synergy, a control in a
    /// criterion, a control outside the problem's chart, `r` outside the spring law.
    OutOfContext = "E0208",
    /// A control that the problem holds at its reference value is used in a synergy. Held
    /// controls are not unknowns.
    HeldControl = "E0209",
    /// An option that is not one of the allowed words (e.g. `chart = feet`), a criterion
    /// written as an equation, a synergy without `=`, a setting not of the form
    /// `name = value`.
    InvalidOption = "E0210",
    /// Dimensions do not match: `mass = 0.97 m`, adding a length to a time, an equation
    /// whose sides differ, a spring law that is not a force.
    Dimension = "E0301",
    /// A power of a dimensioned quantity that is not a constant keeping whole exponents, an
    /// exponent with a dimension, or `sqrt` of a quantity with odd dimensions.
    DimensionPower = "E0302",
    /// A function that needs a dimensionless argument (`sin`, `exp`, `log`, ...) was given a
    /// dimensioned one.
    DimensionArgument = "E0303",
    /// A unit power is out of range (beyond ±9).
    BadUnit = "E0304",
    /// A non-physical number: mass, leg length, gravity, times, speeds, heights or
    /// stiffnesses that must be positive are not; a touchdown angle not within ±90 deg; a
    /// turn not within [1e-4 rad, 180 deg).
    NonPhysical = "E0401",
    /// A field needs a constant, but the expression uses a variable.
    NotConstant = "E0402",
    /// A field needs a whole number (horizon 1 to 200, iterations 1 to 1000, steps, step index).
    NotInteger = "E0403",
    /// A constant expression evaluates to a non-finite number (division by zero, log of a
    /// negative number, ...).
    NotFinite = "E0404",
    /// A control index beyond the horizon: `kd[2]` in a 2-step problem (steps are 0-based).
    IndexRange = "E0405",
    /// A problem too large to check in a few seconds: its free controls times its horizon
    /// exceed 200 unknowns.
    TooLarge = "E0406",
    /// The spring law is not positive on `(0, l)` for some sampled `k` (§2.1).
    SpringNotPositive = "E0501",
    /// The spring law is not decreasing in `r` for some sampled `k` (§2.1).
    SpringNotDecreasing = "E0502",
    /// The spring law is not increasing in the modulation parameter `k` (§2.1).
    SpringNotIncreasing = "E0503",
    /// The spring law does not vanish at the rest length `r = leg`.
    SpringNotRest = "E0504",
    /// The spring law is not finite at a sampled point of `(0, l]`.
    SpringNotFinite = "E0505",
    /// A synergy that involves no unknown control (a constant equation), or a criterion
    /// that does not depend on the final apex.
    SynergyConstant = "E0601",
    /// A criterion refers to a gait's centre (`centre_x`, `centre_y`, `radius`) for a gait
    /// that has none (only circle gaits do).
    NoCentre = "E0602",
    /// Both `free` and `hold` are given; say one of them.
    FreeAndHold = "E0603",
    /// No control is left free: the problem has no unknowns.
    NoUnknowns = "E0604",
    /// The reference trajectory of the problem's gait leaves the model's domain: the gait is
    /// impossible for its model (e.g. an apex too low for the leg to touch down).
    ReferenceOutside = "E0701",
    /// A criterion, a synergy or the return map is not finite at the reference point (its
    /// value or one of its derivatives is infinite or NaN), e.g. `k* / 0`, or `hypot(y, yd)`
    /// whose derivative is 0/0 where both vanish.
    NotFiniteAtReference = "E0702",
    /// A synergy does not hold at the reference controls. A synergy is an equation the
    /// reference gait must satisfy (its targets are never moved); write it through the
    /// reference, e.g. `kd[1] = kd*`.
    SynergyOffReference = "E0703",
    /// A synergy family (`family { … }`) has no candidate: nothing to choose (condition 1
    /// needs no more synergies), `choose: 0`, or more to choose than its pool holds.
    FamilyEmpty = "E0611",
    /// A synergy family has more candidates than its limit (`limit: n`, default 10,000, at
    /// most 1,000,000); they are counted, never enumerated, so the check is instant.
    FamilyTooLarge = "E0612",
    /// An `actuation { … }` entry is not `k2 = extension(f)` (0 < f < 1), `k2 = after(t)`
    /// (a time > 0), or `dl = rest_length`, or its stiffnesses are not `k2`, `k3`, … in
    /// order (paper Appendix B).
    Actuation = "E0620",
    /// A declared model's event or section can never fire (its guard depends on no state),
    /// a phase is never entered, or the step from the declared state never reaches the
    /// section (docs/models.md).
    EventNeverFires = "E0801",
    /// A declared model's reset leaves its own guard satisfied in the phase the event fires
    /// from, so the event would fire again at once (Zeno).
    Zeno = "E0802",
    /// A declared model's control is read by no equation, guard, reset or margin.
    UnusedControl = "E0803",
    /// A declared model's step from its declared state at the reference controls leaves
    /// the domain: dynamics not finite, a margin reached, an inaccurate phase.
    ModelAtReference = "E0804",
}

impl Serialize for Code {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl fmt::Display for Code {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One finding about a spec: what is wrong, where, and how to fix it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diagnostic {
    pub code: Code,
    pub message: String,
    /// Byte range of the offending text.
    pub span: Span,
    /// Short text under the underline.
    pub label: String,
    pub hint: Option<String>,
}

impl Diagnostic {
    pub fn new(code: Code, span: Span, message: impl Into<String>) -> Self {
        Diagnostic {
            code,
            message: message.into(),
            span,
            label: String::new(),
            hint: None,
        }
    }

    pub fn label(mut self, label: impl Into<String>) -> Self {
        self.label = label.into();
        self
    }

    pub fn hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }

    pub fn maybe_hint(mut self, hint: Option<String>) -> Self {
        self.hint = hint;
        self
    }
}

/// The machine form of a diagnostic (`--json`): keys are stable.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiagnosticJson {
    pub code: &'static str,
    pub message: String,
    /// 1-based line of the span start.
    pub line: usize,
    /// 1-based column (in characters) of the span start.
    pub column: usize,
    pub hint: Option<String>,
}

/// The one error object of every `--json` document (`{"schema": 1, "error": …}`) and of a
/// simulation's `stop.error`: the same keys whatever failed, `null` where a key does not apply.
/// `message` is one plain sentence (never the rendered source excerpt); `detail` is the
/// failure's structured form (the diagnostics of a spec, the continuation of a solve, the
/// model's exit of a domain error), documented per code in `docs/cli.md`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrorObject {
    pub code: String,
    pub message: String,
    /// 1-based line and column (in characters) of the offending text, for a spec error.
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub hint: Option<String>,
    pub detail: Option<serde_json::Value>,
}

/// The findings about one spec, in source order. Non-empty when returned as an error.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[error("{} in spec: {}", count(.0.len()), .0.first().map(|d| d.message.as_str()).unwrap_or(""))]
pub struct Diagnostics(pub Vec<Diagnostic>);

fn count(n: usize) -> String {
    if n == 1 {
        "1 error".into()
    } else {
        format!("{n} errors")
    }
}

/// Whether to colour output written to stderr: only on a terminal and never with `NO_COLOR`.
pub fn use_color() -> bool {
    use std::io::IsTerminal;
    std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty()) && std::io::stderr().is_terminal()
}

/// 1-based line and column (in characters) of byte offset `at` in `source`.
pub fn line_column(source: &str, at: usize) -> (usize, usize) {
    let at = floor_char_boundary(source, at.min(source.len()));
    let before = &source[..at];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[start..].chars().count() + 1)
}

fn floor_char_boundary(s: &str, mut at: usize) -> usize {
    while at > 0 && !s.is_char_boundary(at) {
        at -= 1;
    }
    at
}

impl Diagnostics {
    pub fn single(d: Diagnostic) -> Self {
        Diagnostics(vec![d])
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Every diagnostic rendered with its source line and underline, separated by blank lines.
    /// `color` should come from [`use_color`] for a terminal; snapshots pass `false`.
    pub fn render(&self, source: &str, filename: &str, color: bool) -> String {
        let mut out = String::new();
        for d in &self.0 {
            out.push_str(&render_one(d, source, filename, color));
        }
        out
    }

    /// The CLI's JSON failure document (docs/cli.md, the error object): `{"schema": 1, "error":
    /// first, "errors": all}`, each `{"code", "message", "line", "column", "hint"}`.
    pub fn json_error(&self, source: &str) -> serde_json::Value {
        let all = self.to_json(source);
        serde_json::json!({
            "schema": 1,
            "error": all.first(),
            "errors": all,
        })
    }

    /// The JSON form, one object per diagnostic.
    pub fn to_json(&self, source: &str) -> Vec<DiagnosticJson> {
        self.0
            .iter()
            .map(|d| {
                let (line, column) = line_column(source, d.span.start);
                DiagnosticJson {
                    code: d.code.as_str(),
                    message: d.message.clone(),
                    line,
                    column,
                    hint: d.hint.clone(),
                }
            })
            .collect()
    }
}

fn render_one(d: &Diagnostic, source: &str, filename: &str, color: bool) -> String {
    use ariadne::{CharSet, Config, IndexType, Label, Report, ReportKind, Source};
    // Clamp to char boundaries: ariadne indexes bytes and a span must not split a character.
    let start = floor_char_boundary(source, d.span.start.min(source.len()));
    let end = floor_char_boundary(source, d.span.end.min(source.len())).max(start);
    let line_from = source[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_to = source[start..]
        .find('\n')
        .map_or(source.len(), |i| start + i);
    if line_to - line_from > MAX_SHOWN_LINE || source.len() > crate::syntax::parse::MAX_SOURCE_BYTES
    {
        return render_long_line(d, source, filename, start..end);
    }
    let span = (filename, start..end);
    let config = Config::default()
        .with_color(color)
        .with_index_type(IndexType::Byte)
        .with_char_set(CharSet::Ascii);
    let label = if d.label.is_empty() {
        Label::new(span.clone())
    } else {
        Label::new(span.clone()).with_message(&d.label)
    };
    let mut report = Report::build(ReportKind::Error, span)
        .with_config(config)
        .with_code(d.code)
        .with_message(&d.message)
        .with_label(label);
    if let Some(h) = &d.hint {
        report = report.with_help(h);
    }
    let mut buf = Vec::new();
    match report
        .finish()
        .write((filename, Source::from(source)), &mut buf)
    {
        Ok(()) => String::from_utf8_lossy(&buf).into_owned(),
        // Rendering into memory cannot fail for IO reasons; fall back to the plain form anyway.
        Err(_) => {
            let (line, column) = line_column(source, d.span.start);
            format!(
                "error[{}]: {}\n  --> {filename}:{line}:{column}\n",
                d.code, d.message
            )
        }
    }
}

/// Longest source line a rendered diagnostic shows whole (bytes); a longer one is shown as an
/// excerpt around the span, so a one-line spec of megabytes is never echoed to the terminal.
pub const MAX_SHOWN_LINE: usize = 400;

/// The plain form of a diagnostic on a line too long to show: the location, an excerpt of at
/// most 80 characters each side of the span's start (`…` where cut), and the hint.
fn render_long_line(d: &Diagnostic, source: &str, filename: &str, span: Span) -> String {
    let (line, column) = line_column(source, span.start);
    let line_from = source[..span.start].rfind('\n').map_or(0, |i| i + 1);
    let line_to = source[span.start..]
        .find('\n')
        .map_or(source.len(), |i| span.start + i);
    let before: String = {
        let mut cs: Vec<char> = source[line_from..span.start]
            .chars()
            .rev()
            .take(81)
            .collect();
        let cut = cs.len() > 80;
        cs.truncate(80);
        cs.reverse();
        let s: String = cs.into_iter().collect();
        if cut { format!("…{s}") } else { s }
    };
    let after: String = {
        let mut cs: Vec<char> = source[span.start..line_to].chars().take(81).collect();
        let cut = cs.len() > 80;
        cs.truncate(80);
        let s: String = cs.into_iter().collect();
        if cut { format!("{s}…") } else { s }
    };
    let mut out = format!(
        "[{}] Error: {}\n   ,-[ {filename}:{line}:{column} ] (a line of {} bytes, shown in part)\n   |\n   | {before}{after}\n   | {}^ {}\n",
        d.code,
        d.message,
        line_to - line_from,
        " ".repeat(before.chars().count()),
        d.label
    );
    if let Some(h) = &d.hint {
        out.push_str(&format!("   |\n   | Help: {h}\n"));
    }
    out
}

/// Levenshtein distance, for "did you mean" hints.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The candidate nearest to `name`, if it is near enough to be a plausible typo.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    let limit = (name.chars().count() / 3).max(1) + 1;
    candidates
        .into_iter()
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, c)| *d <= limit && *d < c.chars().count().max(2))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| format!("did you mean `{c}`?"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_and_suggestion() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(
            did_you_mean("gravty", ["mass", "gravity"]).as_deref(),
            Some("did you mean `gravity`?")
        );
        assert_eq!(did_you_mean("zzzz", ["mass", "gravity"]), None);
    }

    #[test]
    fn line_and_column_are_one_based() {
        assert_eq!(line_column("ab\ncd", 0), (1, 1));
        assert_eq!(line_column("ab\ncd", 4), (2, 2));
        assert_eq!(line_column("é\nx", 3), (2, 1));
    }
}
