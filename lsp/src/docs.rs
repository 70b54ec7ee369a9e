//! What hover and completion say about the language's words: a field's meaning, a gait
//! kind's, a variable's, a function's. Dimensions, rules and which fields a kind takes come
//! from the library's kind tables (`slipc::check::spec`) and its resolver (`dim_of`); this
//! file adds the one-line prose.
//!
//! Owns that prose only. It must not decide what is valid: the checker does, and completion
//! lists its tables.

use slipc::check::units::Dim;
use slipc::check::{
    FieldDef, GAIT_KINDS, INTEGRATOR_SETTINGS, MANEUVER_KINDS, MODEL_FIELDS, PROBLEM_FIELDS,
    SOLVER_SETTINGS, ValueRule,
};

/// One-line meanings of field and setting names (docs/language.md says more).
const FIELDS: &[(&str, &str)] = &[
    ("mass", "the body's mass"),
    ("leg", "the leg's rest length l"),
    ("gravity", "the gravitational acceleration"),
    (
        "spring",
        "the spring law f_k(r): `linear`, `air` or an expression of `r` and `k`",
    ),
    (
        "contact_time",
        "the measured stance (contact) time of a step",
    ),
    ("flight_time", "the measured flight time of a step"),
    ("contact_speed", "the mean forward speed during contact"),
    ("theta", "the touchdown angle theta* from the vertical"),
    ("k", "the reference spring parameter k* (kc* = kd* = k*)"),
    ("apex_height", "the height z* of the reference apex"),
    ("speed", "the forward speed at the reference apex"),
    (
        "turn",
        "the turn of the direction of motion each step (positive to the left)",
    ),
    (
        "sway",
        "the lateral offset of the feet from the line of progression",
    ),
    (
        "shift",
        "the lateral shift of the target apexes (positive to the left)",
    ),
    (
        "from_step",
        "the first apex whose target is shifted (the initial apex is step 0)",
    ),
    (
        "gait",
        "the reference gait (or a maneuver on one) the problem corrects towards",
    ),
    ("horizon", "the number of steps N the correction takes"),
    (
        "chart",
        "the control chart: `angles` (theta, phi, kc, kd) or `foot` (fx, fy, kc, kd)",
    ),
    (
        "correct",
        "the criteria: a preset (`trajectory`, `path`, `compass`) or a block of expressions of the final apex",
    ),
    (
        "free",
        "the controls left free at every step (the others are held at the reference)",
    ),
    (
        "hold",
        "the controls held at their reference values (the others are free)",
    ),
    (
        "synergies",
        "equations between the controls: unknowns - criteria of them are needed (condition 1)",
    ),
    ("solver", "Newton and continuation settings (§2.5)"),
    ("integrator", "stance integration settings"),
    ("let", "a named expression"),
    (
        "coordinates",
        "in a declared model: the section's coordinates, the states that carry from one step to the next, in the order of every Jacobian",
    ),
    (
        "longest_phase",
        "in a declared model: the longest a phase may last before its events are declared never to fire (default 10 s)",
    ),
    (
        "family",
        "candidate synergy sets for `slipc synergies`: `hold`, `pairs`, equations, `choose: s`, `limit: n`",
    ),
    (
        "fit",
        "parameters of synergies and criteria fitted to observations by `slipc fit`: `a = start` or `a = bounded(start, lower, upper)`",
    ),
    (
        "actuation",
        "more leg actuation (Appendix B): further decompression stiffnesses `k2 = extension(0.5)` or `k2 = after(20 ms)`, and a rest-length change at bottom `dl = rest_length`",
    ),
    (
        "tolerance",
        "in `solver`: Newton stops when the residual's max-norm is below this; in `integrator`: the bound on each step's apex position error (m)",
    ),
    ("max_iterations", "Newton iterations per continuation point"),
    (
        "min_increment",
        "the smallest continuation increment before giving up (fraction of the segment)",
    ),
    (
        "initial_increment",
        "the first continuation increment (fraction of the segment)",
    ),
];

/// The words of a declared model (docs/models.md): what a statement, block or entry with
/// each says, one sentence each; and the settings, fields and option words of its blocks.
/// Which word is valid where is the checker's (completion asks it).
pub const WORDS: &[(&str, &str)] = &[
    (
        "parameter",
        "a constant of the model, folded into every expression",
    ),
    (
        "position",
        "a position of second-order dynamics with its velocity, named with a `d` (`z` → `zd`)",
    ),
    (
        "state",
        "a state of first-order dynamics, given by `der` in every phase",
    ),
    (
        "discrete",
        "a state constant within each phase, changed only by an event's `set`",
    ),
    ("control", "a per-step control, at its reference value"),
    (
        "margin",
        "a quantity that must stay positive, in every phase (or, inside a `phase`, in that phase)",
    ),
    (
        "phase",
        "a phase of the dynamics: `accel` for every position, `der` for every first-order state, and its own margins",
    ),
    (
        "event",
        "a switch between phases: it fires when its guard crosses zero in its direction during its `from` phase",
    ),
    (
        "section",
        "the event that ends a step, where the section map's coordinates are read",
    ),
    ("accel", "the second derivative of a position in this phase"),
    (
        "der",
        "the first derivative of a first-order state in this phase",
    ),
    (
        "set",
        "a reset of a state when the event fires (every reset reads the states before any is written)",
    ),
];

/// The entries of an `event` or `section` block and the values of `direction`.
pub const SETTINGS: &[(&str, &str)] = &[
    ("from", "the phase during which the event can fire"),
    (
        "guard",
        "the expression of the state whose zero crossing fires the event",
    ),
    (
        "direction",
        "the way the guard must cross zero: `down`, `up` or `either` (the default)",
    ),
    (
        "to",
        "the phase the event leads to (for the section, the phase the next step starts in; default its `from`)",
    ),
    (
        "down",
        "the guard crosses zero from positive to zero or below",
    ),
    (
        "up",
        "the guard crosses zero from negative to zero or above",
    ),
    ("either", "the guard crosses zero either way"),
];

/// The fields of a declared model that take no word.
pub const DECLARED_FIELDS: [&str; 2] = ["coordinates", "longest_phase"];

/// The values `direction` takes.
pub const DIRECTIONS: [&str; 3] = ["down", "up", "either"];

/// The prose of a declared model's word.
pub fn word_meaning(word: &str) -> Option<&'static str> {
    WORDS.iter().find(|(w, _)| *w == word).map(|(_, m)| *m)
}

/// The prose of an event's setting or a direction.
pub fn setting_meaning(name: &str) -> Option<&'static str> {
    SETTINGS.iter().find(|(w, _)| *w == name).map(|(_, m)| *m)
}

/// Meanings of the gait and maneuver kinds.
const KINDS: &[(&str, &str)] = &[
    (
        "fit",
        "a neutral gait fitted to measured contact time, flight time and contact speed (§3.4)",
    ),
    (
        "neutral",
        "a neutral gait given by three of theta, k, apex_height and speed; the fourth is solved",
    ),
    (
        "vertical",
        "hopping on a vertical line (Figs. 2, 4); problems default to `free = kc, kd`",
    ),
    (
        "in_place",
        "the spatial hopper with zero forward speed (Fig. 5); problems default to the foot chart",
    ),
    (
        "circle",
        "circle hopping (§3.6): the direction turns by `turn` each step",
    ),
    (
        "back_and_forth",
        "back-and-forth hopping: circle hopping with a turn of 180 deg",
    ),
    (
        "alternating",
        "the alternating gait (§3.6): feet at +sway and -sway, a two-step period",
    ),
    (
        "lane_change",
        "a lane change (§3.6): targets shifted sideways from a step on",
    ),
];

/// Variables and constants an expression may name, with their meaning (their dimensions are
/// the library's: [`dim_of`]).
pub const VARIABLES: &[(&str, &str)] = &[
    ("x", "the final apex's forward position"),
    ("xd", "the final apex's forward speed"),
    ("y", "the final apex's lateral position"),
    ("yd", "the final apex's lateral speed"),
    ("z", "the final apex's height"),
    ("r", "the leg length during stance (spring laws only)"),
    ("k", "the spring's modulation parameter (spring laws only)"),
    ("mass", "the model's mass"),
    ("leg", "the model's leg rest length"),
    ("gravity", "the model's gravitational acceleration"),
    ("centre_x", "x of the circle gait's centre"),
    ("centre_y", "y of the circle gait's centre"),
    (
        "radius",
        "the radius of the circle through the reference apexes",
    ),
];

/// The controls, written `name[step]` in synergies and `name*` for reference values, with
/// their meaning (dimensions: [`dim_of`]).
pub const CONTROLS: &[(&str, &str)] = &[
    ("theta", "the touchdown angle from the vertical"),
    ("phi", "the touchdown direction about the vertical"),
    ("fx", "the foot's forward offset from the body at touchdown"),
    ("fy", "the foot's lateral offset from the body at touchdown"),
    ("kc", "the spring parameter during compression"),
    ("kd", "the spring parameter during decompression"),
    (
        "k2",
        "the spring parameter after the first switch of the decompression schedule (`actuation`)",
    ),
    (
        "k3",
        "the spring parameter after the second schedule switch (`actuation`)",
    ),
    (
        "k4",
        "the spring parameter after the third schedule switch (`actuation`)",
    ),
    (
        "k5",
        "the spring parameter after the fourth schedule switch (`actuation`)",
    ),
    (
        "dl",
        "the change of the leg's rest length at bottom (`actuation { dl = rest_length }`)",
    ),
];

/// The dimension of a built-in name (a variable, constant or control), from the library.
pub fn dim_of(name: &str) -> Option<Dim> {
    slipc::check::symbols::builtin_dim(name)
}

/// The prose of a control.
pub fn control_meaning(name: &str) -> Option<&'static str> {
    CONTROLS.iter().find(|(n, _)| *n == name).map(|(_, m)| *m)
}

/// The prose of a variable or constant.
pub fn variable_meaning(name: &str) -> Option<&'static str> {
    VARIABLES.iter().find(|(n, _)| *n == name).map(|(_, m)| *m)
}

/// The functions with their arity.
pub const FUNCTIONS: &[(&str, &str)] = &[
    ("sqrt", "sqrt(a): square root (halves dimensions)"),
    (
        "bounded",
        "bounded(start, lower, upper): in a problem's `fit` block, a parameter's start and bounds",
    ),
    (
        "extension",
        "extension(f): in `actuation`, a schedule switch when the leg has re-extended the fraction f of its bottom compression",
    ),
    (
        "after",
        "after(t): in `actuation`, a schedule switch the time t after bottom",
    ),
    ("sin", "sin(a): sine of an angle"),
    ("cos", "cos(a): cosine of an angle"),
    ("tan", "tan(a): tangent of an angle"),
    ("exp", "exp(a): exponential of a plain number"),
    ("log", "log(a): natural logarithm of a plain number"),
    ("abs", "abs(a): absolute value"),
    ("atan2", "atan2(a, b): the angle of (b, a), an angle"),
    ("hypot", "hypot(a, b): sqrt(a^2 + b^2)"),
    ("min", "min(a, b): the smaller"),
    ("max", "max(a, b): the larger"),
];

/// Option words: field values that are not names of declarations.
pub const OPTIONS: &[(&str, &str, &str)] = &[
    ("spring", "linear", "k (l - r)"),
    ("spring", "air", "k l (l - r) / r"),
    (
        "chart",
        "angles",
        "controls (theta, phi, kc, kd): the paper's, singular at theta = 0",
    ),
    (
        "chart",
        "foot",
        "controls (fx, fy, kc, kd): the foot's offset, regular at theta = 0",
    ),
];

pub fn field_meaning(name: &str) -> Option<&'static str> {
    FIELDS.iter().find(|(n, _)| *n == name).map(|(_, m)| *m)
}

pub fn kind_meaning(name: &str) -> Option<&'static str> {
    KINDS.iter().find(|(n, _)| *n == name).map(|(_, m)| *m)
}

/// The fields of a declaration: `keyword` is `model`, `gait`, `maneuver` or `problem`;
/// `kind` the gait or maneuver kind of its header. Unknown kinds take no fields.
pub fn fields_of(keyword: &str, kind: Option<&str>) -> Vec<&'static str> {
    match keyword {
        "model" => MODEL_FIELDS.to_vec(),
        "problem" => PROBLEM_FIELDS.to_vec(),
        "gait" => def_fields(GAIT_KINDS.iter().map(|d| (d.keyword, d.fields)), kind),
        "maneuver" => def_fields(MANEUVER_KINDS.iter().map(|d| (d.keyword, d.fields)), kind),
        _ => Vec::new(),
    }
}

fn def_fields<'a>(
    mut defs: impl Iterator<Item = (&'a str, &'static [FieldDef])>,
    kind: Option<&str>,
) -> Vec<&'static str> {
    defs.find(|(k, _)| Some(*k) == kind)
        .map(|(_, f)| f.iter().map(|f| f.name).collect())
        .unwrap_or_default()
}

/// The settings of a `solver` or `integrator` block.
pub fn settings_of(block: &str) -> Vec<&'static str> {
    match block {
        "solver" => SOLVER_SETTINGS.iter().map(|(n, _, _)| *n).collect(),
        "integrator" => INTEGRATOR_SETTINGS.iter().map(|(n, _, _)| *n).collect(),
        _ => Vec::new(),
    }
}

/// The library's table row of a field of a gait or maneuver kind.
pub fn field_def(keyword: &str, kind: Option<&str>, name: &str) -> Option<FieldDef> {
    let fields: &[FieldDef] = match keyword {
        "gait" => GAIT_KINDS
            .iter()
            .find(|d| Some(d.keyword) == kind)
            .map(|d| d.fields)?,
        "maneuver" => MANEUVER_KINDS
            .iter()
            .find(|d| Some(d.keyword) == kind)
            .map(|d| d.fields)?,
        _ => return None,
    };
    fields.iter().find(|f| f.name == name).copied()
}

pub fn rule_text(rule: ValueRule) -> &'static str {
    match rule {
        ValueRule::Positive => "positive",
        ValueRule::Finite => "finite",
        ValueRule::TouchdownAngle => "strictly between -90 deg and 90 deg",
        ValueRule::TurnAngle => "a turn strictly between 0 and 180 deg, either sign",
        ValueRule::Index => "a whole number >= 0",
        ValueRule::Count => "a whole number >= 1",
        ValueRule::Fraction => "a fraction in (0, 1]",
        ValueRule::Tolerance => "an integrator tolerance in [1e-13, 1e-3] m",
        ValueRule::Physical => "positive, from 1e-6 to 1e9 in SI units",
        ValueRule::Iterations => "a whole number from 1 to 1000",
    }
}

/// The SI unit of a dimension, for values: `N/m`, `m/s^2`, `kg m^2` ("" for none).
pub fn si_unit(d: Dim) -> String {
    match d {
        Dim::NONE => String::new(),
        Dim::MASS => "kg".into(),
        Dim::LENGTH => "m".into(),
        Dim::TIME => "s".into(),
        Dim::SPEED => "m/s".into(),
        Dim::ACCELERATION => "m/s^2".into(),
        Dim::FORCE => "N".into(),
        Dim::STIFFNESS => "N/m".into(),
        Dim(e) => e
            .iter()
            .zip(["kg", "m", "s"])
            .filter(|(p, _)| **p != 0)
            .map(|(p, u)| {
                if *p == 1 {
                    u.to_string()
                } else {
                    format!("{u}^{p}")
                }
            })
            .collect::<Vec<_>>()
            .join(" "),
    }
}

/// A value with its SI unit, to 6 significant digits: `18773.0 N/m`, `0.97 m`.
pub fn quantity(v: f64, d: Dim) -> String {
    let u = si_unit(d);
    let n = number(v);
    if u.is_empty() { n } else { format!("{n} {u}") }
}

/// A number to 6 significant digits, always with a decimal point or an exponent.
pub fn number(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v != 0.0 && !(1e-4..1e9).contains(&v.abs()) {
        return format!("{v:.5e}");
    }
    let digits = if v == 0.0 {
        1
    } else {
        // |v| in [1e-4, 1e9): the exponent is within -4..=8.
        (5 - v.abs().log10().floor() as i32).clamp(1, 10)
    };
    let s = format!("{v:.*}", digits as usize);
    let s = s.trim_end_matches('0');
    if s.ends_with('.') {
        format!("{s}0")
    } else {
        s.to_string()
    }
}

/// An angle in radians shown in degrees too: `0.4772 rad (27.34°)`.
pub fn angle(v: f64) -> String {
    format!("{} rad ({:.2}°)", number(v), v.to_degrees())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_like_the_issue_says() {
        assert_eq!(quantity(18773.0, Dim::STIFFNESS), "18773.0 N/m");
        assert_eq!(quantity(0.97, Dim::LENGTH), "0.97 m");
        assert_eq!(number(1e-10), "1.00000e-10");
        assert_eq!(angle(27.34_f64.to_radians()), "0.477173 rad (27.34°)");
        assert_eq!(si_unit(Dim([1, 2, 0])), "kg m^2");
    }

    #[test]
    fn every_table_field_has_a_meaning() {
        for d in GAIT_KINDS {
            assert!(kind_meaning(d.keyword).is_some(), "{}", d.keyword);
            for f in d.fields {
                assert!(field_meaning(f.name).is_some(), "{}", f.name);
            }
        }
        for d in MANEUVER_KINDS {
            assert!(kind_meaning(d.keyword).is_some(), "{}", d.keyword);
            for f in d.fields {
                assert!(field_meaning(f.name).is_some(), "{}", f.name);
            }
        }
        for f in MODEL_FIELDS.iter().chain(&PROBLEM_FIELDS) {
            assert!(field_meaning(f).is_some(), "{f}");
        }
        for b in ["solver", "integrator"] {
            for s in settings_of(b) {
                assert!(field_meaning(s).is_some(), "{s}");
            }
        }
    }

    #[test]
    fn every_control_and_variable_is_described_and_has_the_library_dimension() {
        for c in slipc::expr::Control::ALL {
            assert!(control_meaning(c.name()).is_some(), "{}", c.name());
            assert_eq!(
                dim_of(c.name()),
                Some(slipc::check::resolve::control_dim(c)),
                "{}",
                c.name()
            );
        }
        for (v, _) in VARIABLES {
            assert!(dim_of(v).is_some(), "{v}");
        }
    }

    #[test]
    fn every_word_of_the_grammar_is_described() {
        // The words are the alternatives of `decl_word`, `block_word` and `entry_word`.
        let grammar = include_str!("../../grammar/slip.pest");
        let mut words = Vec::new();
        for rule in ["decl_word", "block_word", "entry_word"] {
            let line = grammar
                .lines()
                .skip_while(|l| !l.starts_with(rule))
                .take(3)
                .collect::<String>();
            let alternatives = line.split('(').nth(1).unwrap_or("");
            let alternatives = alternatives.split(')').next().unwrap_or("");
            let found: Vec<String> = alternatives
                .split('|')
                .map(|w| w.trim().trim_matches('"').to_string())
                .filter(|w| !w.is_empty())
                .collect();
            assert!(!found.is_empty(), "no words in {rule}");
            words.extend(found);
        }
        for w in &words {
            assert!(word_meaning(w).is_some(), "{w}");
        }
        assert_eq!(words.len(), 13, "{words:?}");
        for (w, _) in WORDS {
            assert!(
                words.iter().any(|x| x == w),
                "{w} is not a word of the grammar"
            );
        }
    }

    #[test]
    fn every_library_function_is_described() {
        for f in slipc::expr::FUNCTION_NAMES {
            assert!(FUNCTIONS.iter().any(|(n, _)| *n == f), "{f}");
        }
    }
}
