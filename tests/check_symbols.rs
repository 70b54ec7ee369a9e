//! The checker's symbol table (`slipc::check::symbols`, from `check_symbols`): definitions,
//! the meaning the checker gave every name it resolved, and the names valid in a recorded
//! scope. The cases are the ones an editor got wrong when it rebuilt scopes on its own:
//! a `let` shadowing a top-level one and reading it on its right, a forward reference
//! (E0201: no definition), loop variables, item references, and a synergy's names.

use slipc::check::RESERVED;
use slipc::check::check_symbols;
use slipc::check::resolve::MODEL_CONSTS;
use slipc::check::symbols::{DefKind, Symbols, is_reserved};
use slipc::expr::{ApexVar, Control, GaitConst};
use slipc::syntax::parse;

#[test]
fn every_built_in_name_is_reserved() {
    let mut builtins: Vec<&str> = ApexVar::ALL.iter().map(|a| a.name()).collect();
    builtins.extend(Control::ALL.iter().map(|c| c.name()));
    builtins.extend([GaitConst::CentreX, GaitConst::CentreY, GaitConst::Radius].map(|g| g.name()));
    builtins.extend(MODEL_CONSTS.iter().map(|(n, _)| *n));
    // `r`, `k` of a spring law; `ground`, the last step's ground height in criteria.
    builtins.extend(["r", "k", "ground"]);
    for b in &builtins {
        assert!(
            is_reserved(b),
            "`{b}` is a built-in name but `let {b}` is not refused"
        );
    }
    for r in RESERVED {
        assert!(builtins.contains(&r), "`{r}` is reserved but names nothing");
    }
}

#[test]
fn let_centre_x_is_refused_like_every_built_in_name() {
    for name in ["centre_x", "centre_y", "radius", "x", "k2", "dl", "mass"] {
        let text = format!("let {name} = 1\n");
        let ast = parse(&text).unwrap_or_else(|d| panic!("{d}"));
        let (verdict, table) = check_symbols(&ast, &text);
        let d = verdict.expect_err(name);
        assert!(
            d.0.iter()
                .any(|d| d.code.as_str() == "E0202" && d.span == (4..4 + name.len())),
            "{name}: {d:?}"
        );
        assert!(table.defs[0].refused.is_some(), "{name}");
    }
}

const SPEC: &str = "let w = 2\nmodel m {\n    mass = 80 kg; leg = 1 m; gravity = 9.81 m/s^2\n}\ngait g = fit m {\n    contact_time = 0.1 s; flight_time = 0.1 s; contact_speed = 5 m/s\n}\nproblem p {\n    gait = g\n    horizon = 2\n    free = kc, kd\n    let w = w * 1\n    let v = b\n    let b = 1\n    correct = trajectory\n    synergies {\n        kc[0] = kc[1] * w\n        for j in 0..horizon { kd[j] = k* }\n    }\n}\n";

fn table() -> Symbols {
    let ast = parse(SPEC).unwrap_or_else(|d| panic!("{d}"));
    check_symbols(&ast, SPEC).1
}

fn at(needle: &str, nth: usize) -> usize {
    SPEC.match_indices(needle)
        .nth(nth)
        .map(|(i, _)| i)
        .unwrap_or_else(|| panic!("{needle} #{nth}"))
}

#[test]
fn a_shadowing_let_reads_the_outer_binding_on_its_right() {
    let s = table();
    let outer = s.def_at(at("w", 0)).expect("top-level w");
    let inner = s.def_at(at("let w = w", 0) + 4).expect("inner w");
    assert_ne!(outer, inner);
    // `let w = w * 1`: the right-hand `w` is the outer one.
    assert_eq!(s.symbol_at(at("= w * 1", 0) + 2), Some(outer));
    // The synergy's `w` is the inner one.
    assert_eq!(s.symbol_at(at("* w", 0) + 2), Some(inner));
    assert_eq!(s.occurrences(outer).len(), 2);
    assert_eq!(s.occurrences(inner).len(), 2);
    assert_eq!(s.defs[inner].item, s.item_at(at("problem", 0)));
    assert_eq!(s.defs[outer].item, None);
}

#[test]
fn a_forward_reference_resolves_to_nothing() {
    let s = table();
    let b_use = at("= b", 0) + 2;
    assert!(s.use_at(b_use).is_none());
    assert_eq!(s.symbol_at(b_use), None);
    let b = s.def_at(at("let b", 0) + 4).expect("let b");
    assert_eq!(s.occurrences(b).len(), 1);
    // `v` is defined but not bound: its value did not resolve.
    let v = s.def_at(at("let v", 0) + 4).expect("let v");
    assert!(s.defs[v].value.is_none());
}

#[test]
fn loop_variables_items_and_model_constants_are_recorded() {
    let s = table();
    let j = s.def_at(at("for j", 0) + 4).expect("j");
    assert_eq!(s.defs[j].kind, DefKind::LoopVar);
    assert_eq!(s.symbol_at(at("kd[j]", 0) + 3), Some(j));
    let g = s.def_at(at("gait g", 0) + 5).expect("gait g");
    assert_eq!(s.symbol_at(at("gait = g", 0) + 7), Some(g));
    let m = s.def_at(at("model m", 0) + 6).expect("model m");
    assert_eq!(s.symbol_at(at("fit m", 0) + 4), Some(m));
    let p = s.item_at(at("problem", 0)).expect("p");
    assert_eq!(s.model_of(p), Some(m));
    assert_eq!(s.model_of(g), Some(m));
}

#[test]
fn a_synergy_sees_no_apex_no_spring_variable_and_no_held_control() {
    let s = table();
    let scope = s.scope_at(at("kc[1] * w", 0)).expect("the synergy's scope");
    let names: Vec<String> = s.names_in(scope).into_iter().map(|n| n.text).collect();
    for bad in [
        "x", "xd", "y", "yd", "z", "r", "k", "theta[0]", "phi[0]", "v", "centre_x",
    ] {
        assert!(
            !names.iter().any(|n| n == bad),
            "{bad} offered in {names:?}"
        );
    }
    for good in ["w", "b", "mass", "kc[0]", "kd[0]", "k*", "theta*", "sqrt"] {
        assert!(
            names.iter().any(|n| n == good),
            "{good} missing from {names:?}"
        );
    }
    // A criterion sees the final apex, but no control.
    let crit = s.scopes.iter().find(|r| {
        matches!(
            r.place,
            slipc::check::symbols::PlaceRecord::Criterion { .. }
        )
    });
    assert!(
        crit.is_none(),
        "`correct = trajectory` lowers no expression"
    );
}
