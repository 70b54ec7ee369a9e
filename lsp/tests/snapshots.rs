//! Snapshots of what an editor shows: the diagnostics (code, UTF-16 range, message) of
//! every file of the malformed corpus, and the hovers of e1 once its slow pass is done (the
//! values docs/editor.md quotes among them).

use crate::common;
use common::*;

use std::sync::Arc;
use std::sync::atomic::AtomicU64;

use slipc::expr::{Control, Reference, Slot};
use slipc_lsp::analysis::Analysis;
use slipc_lsp::features;
use slipc_lsp::slow::{Job, run};

fn range(r: &lsp_types::Range) -> String {
    format!(
        "{}:{}-{}:{}",
        r.start.line, r.start.character, r.end.line, r.end.character
    )
}

#[test]
fn diagnostics_of_the_malformed_corpus() {
    let mut out = String::new();
    for (name, bytes) in slip_files("tests/malformed") {
        let a = Analysis::new(String::from_utf8_lossy(&bytes).into_owned());
        out.push_str(&format!("{name}:\n"));
        for d in features::diagnostics(&a, None) {
            let code = match &d.code {
                Some(lsp_types::NumberOrString::String(s)) => s.clone(),
                _ => String::new(),
            };
            let first = d.message.lines().next().unwrap_or("");
            out.push_str(&format!("  {code} {} {first}\n", range(&d.range)));
        }
    }
    insta::assert_snapshot!(out);
}

#[test]
fn hovers_of_e1_with_its_gait_solved() {
    let text = std::fs::read_to_string(root().join("specs/e1.slip")).expect("e1");
    let a = Analysis::new(text.clone());
    let report = run(&Job {
        uri: uri("e1"),
        generation: 0,
        newest: Arc::new(AtomicU64::new(0)),
        specs: a.slow_specs(),
    })
    .expect("a current job runs");
    let mut out = String::new();
    for (needle, shift) in [
        ("model sprinter", 6),
        ("mass = ", 0),
        ("72.7 kg", 0),
        ("gravity = ", 0),
        ("gait running", 5),
        ("= fit", 2),
        ("fit sprinter", 4),
        ("contact_speed", 0),
        ("8.1 m/s", 0),
        ("problem e1", 8),
        ("gait = running", 7),
        ("horizon", 0),
        ("correct = trajectory", 10),
        ("kc[0]", 0),
        ("= k*", 2),
    ] {
        let p = find_code(&text, needle, 0, shift);
        let at = a.index.offset(&a.text, p);
        let (h, _) = features::hover_text(&a, Some(&report), at)
            .unwrap_or_else(|| panic!("a hover at {needle}"));
        out.push_str(&format!("--- {needle} (+{shift})\n{h}\n"));
    }
    // docs/editor.md quotes the reference values a hover shows: they are these.
    let editor = std::fs::read_to_string(root().join("docs/editor.md")).expect("docs");
    for (slot, claim) in [
        (
            Slot::Reference(Reference::Control(Control::Theta)),
            "`theta*` → ",
        ),
        (Slot::Reference(Reference::K), "`k*` → "),
    ] {
        let v = report.problems[0].constant(slot).expect("solved");
        let shown = if claim.contains("theta") {
            slipc_lsp::docs::angle(v)
        } else {
            slipc_lsp::docs::quantity(v, slipc::check::units::Dim::STIFFNESS)
        };
        assert!(
            editor.contains(&format!("{claim}{shown}")),
            "docs/editor.md should say {claim}{shown}"
        );
    }
    insta::assert_snapshot!(out);
}
