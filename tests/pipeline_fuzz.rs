//! No panic and no NaN through the whole pipeline (check, gait, lower, conditions, solve) for
//! specs whose numbers are pushed around at random — including far outside the physical range.
//! Bounded for CI; `SLIPC_FUZZ_CASES=N` runs more.

use proptest::prelude::*;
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

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn the_pipeline_never_panics_and_never_reports_nan(
        which in 0..SPECS.len(),
        k in 0usize..12,
        factor in prop_oneof![0.5f64..2.0, 1e-3f64..1e3],
        dy in -0.2f64..0.2,
        dz in -0.05f64..0.05,
    ) {
        let src = scale_number(SPECS[which], k, factor);
        let Ok(spec) = slipc::check::check_source(&src) else { return Ok(()) };
        for p in &spec.problems {
            let Ok(map) = TargetMap::lower(&spec, p) else { continue };
            let report = check(&map);
            for v in &report.singular_values {
                prop_assert!(v.is_finite());
            }
            for m in &report.margins {
                prop_assert!(m.value.is_finite(), "{}: {}", m.name, m.value);
            }
            if map.dim() == map.equations.len() {
                let x0 = Perturbation([0.0, 0.0, dy, 0.0, dz]).apply(&map.reference_apexes[0]);
                if let Ok(s) = law::solve(&map, &x0, &law::config(&map)) {
                    prop_assert!(s.residual.is_finite() && s.one_step_distance.is_finite());
                    for u in &s.controls {
                        prop_assert!(u.theta.is_finite() && u.kc.is_finite() && u.kd.is_finite());
                    }
                }
            }
        }
    }
}
