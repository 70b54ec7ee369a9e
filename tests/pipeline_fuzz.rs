//! No panic and no NaN through the whole pipeline (check, gait, lower, conditions, solve) for
//! specs whose numbers are pushed around at random — including far outside the physical range.
//! Bounded for CI; `SLIPC_FUZZ_CASES=N` runs more.
//!
//! A run counts how many cases reached each stage (parsed, checked, lowered, solved) and fails
//! when too few did: a generator whose cases all stop at the checker, or never reach the
//! solver, tests nothing downstream and must not pass.

use std::cell::Cell;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use slipc::deadbeat::check;
use slipc::deadbeat::law::{self, Perturbation};
use slipc::lower::TargetMap;

fn cases() -> u32 {
    std::env::var("SLIPC_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(24)
}

const SPECS: [&str; 4] = [
    include_str!("../specs/e1.slip"),
    include_str!("../specs/circle.slip"),
    include_str!("../specs/vertical_s3.slip"),
    include_str!("../specs/lane_change_in_place.slip"),
];

/// Multiply the `k`-th number literal of `src` by `factor`.
fn scale_number(src: &str, k: usize, factor: f64) -> String {
    let mut out = String::new();
    let mut seen = 0;
    let mut chars = src.char_indices().peekable();
    let mut in_comment = false;
    while let Some((i, c)) = chars.next() {
        if c == '#' {
            in_comment = true;
        }
        if c == '\n' {
            in_comment = false;
        }
        let starts = !in_comment
            && c.is_ascii_digit()
            && !src[..i].ends_with(|p: char| p.is_alphanumeric() || p == '_' || p == '[');
        if starts {
            let mut end = i + 1;
            while let Some(&(j, d)) = chars.peek() {
                if d.is_ascii_digit() || d == '.' {
                    end = j + 1;
                    chars.next();
                } else {
                    break;
                }
            }
            let text = &src[i..end];
            if seen == k {
                let v: f64 = text.parse().unwrap_or(1.0);
                out.push_str(&format!("{}", v * factor));
            } else {
                out.push_str(text);
            }
            seen += 1;
        } else {
            out.push(c);
        }
    }
    out
}

/// How many cases reached each stage: parsed, checked, lowered (a problem of the case lowered)
/// and solved (the law's solver ran on one of its problems).
#[derive(Debug, Default)]
struct Reached {
    cases: Cell<u32>,
    parsed: Cell<u32>,
    checked: Cell<u32>,
    lowered: Cell<u32>,
    solved: Cell<u32>,
}

fn bump(c: &Cell<u32>) {
    c.set(c.get() + 1);
}

/// One case through the pipeline: no panic, nothing non-finite reported.
fn one_case(
    reached: &Reached,
    (which, k, factor, dy, dz): (usize, usize, f64, f64, f64),
) -> Result<(), TestCaseError> {
    bump(&reached.cases);
    let src = scale_number(SPECS[which], k, factor);
    let Ok(ast) = slipc::syntax::parse(&src) else {
        return Ok(());
    };
    bump(&reached.parsed);
    let Ok(spec) = slipc::check::check(&ast, &src) else {
        return Ok(());
    };
    bump(&reached.checked);
    let (mut lowered, mut solved) = (false, false);
    for p in &spec.problems {
        let Ok(map) = TargetMap::lower(&spec, p) else {
            continue;
        };
        lowered = true;
        let report = check(&map);
        for v in &report.singular_values {
            prop_assert!(v.is_finite());
        }
        for m in &report.margins {
            prop_assert!(m.value.is_finite(), "{}: {}", m.name, m.value);
        }
        if map.dim() == map.equations.len() {
            let x0 = Perturbation([0.0, 0.0, dy, 0.0, dz]).apply(&map.reference_apexes[0]);
            solved = true;
            if let Ok(s) = law::solve(&map, &x0, &law::config(&map)) {
                prop_assert!(s.residual.is_finite() && s.one_step_distance.is_finite());
                for u in &s.controls {
                    prop_assert!(u.theta.is_finite() && u.kc.is_finite() && u.kd.is_finite());
                }
            }
        }
    }
    if lowered {
        bump(&reached.lowered);
    }
    if solved {
        bump(&reached.solved);
    }
    Ok(())
}

#[test]
fn the_pipeline_never_panics_and_never_reports_nan() {
    let n = cases();
    let mut runner = TestRunner::new(Config {
        cases: n,
        failure_persistence: None,
        ..Config::default()
    });
    let strategy = (
        0..SPECS.len(),
        0usize..12,
        prop_oneof![0.5f64..2.0, 1e-3f64..1e3],
        -0.2f64..0.2,
        -0.05f64..0.05,
    );
    let reached = Reached::default();
    if let Err(e) = runner.run(&strategy, |case| one_case(&reached, case)) {
        panic!("{e}");
    }
    // Each stage is reached by a fair share of the cases. Over 300 cases 91% parsed (a unit's
    // exponent, `m/s^2`, scaled to a fraction does not), 80% checked and 46% lowered and
    // reached the solver. The bounds are far below those rates (with 24 cases, the chance of fewer than 3
    // reaching the solver is below 1e-4) but far above nothing: a generator whose cases all
    // stop at the parser, the checker or the gait fails here.
    let (cases, parsed, checked, lowered, solved) = (
        reached.cases.get(),
        reached.parsed.get(),
        reached.checked.get(),
        reached.lowered.get(),
        reached.solved.get(),
    );
    eprintln!(
        "{cases} cases: {parsed} parsed, {checked} checked, {lowered} lowered, {solved} solved"
    );
    assert!(cases >= n, "{cases} cases run of {n}");
    assert!(parsed * 2 >= cases, "{parsed} of {cases} cases parsed");
    assert!(checked * 3 >= cases, "{checked} of {cases} cases checked");
    assert!(lowered * 8 >= cases, "{lowered} of {cases} cases lowered");
    assert!(
        solved * 8 >= cases,
        "{solved} of {cases} cases reached the solver"
    );
}
