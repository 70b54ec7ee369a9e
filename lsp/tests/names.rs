//! The server asks the checker: definition, references, hover, rename and completion come
//! from the symbol table `slipc check` builds (`slipc::check::symbols`), so they agree with
//! what `check` reports. The cases are those where a copy of the scope rules disagreed: a
//! `let` that shadows a top-level one and reads it on its right, a forward reference
//! (E0201), renames onto built-in names (E0202), and names offered in `synergies` that the
//! checker refuses there (E0208). Also the code lens's states and the loops' tokens.

use crate::common;
use common::*;

use lsp_types::request::{CodeLensRequest, Completion, GotoDefinition, HoverRequest};
use lsp_types::{
    CodeLensParams, CompletionParams, CompletionResponse, GotoDefinitionParams,
    GotoDefinitionResponse, HoverParams, Position, RenameParams, TextDocumentIdentifier, Url,
};

const HEAD: &str = "model sprinter {\n    mass = 72.7 kg\n    leg = 0.97 m\n    gravity = 9.81 m/s^2\n}\ngait running = fit sprinter {\n    contact_time = 0.110 s\n    flight_time = 0.141 s\n    contact_speed = 8.1 m/s\n}\n";

fn shadowing() -> String {
    format!(
        "let w = 2\n{HEAD}problem p {{\n    gait = running\n    horizon = 2\n    free = kc, kd\n    let w = w * 1\n    correct = trajectory\n    synergies {{\n        kc[0] = w * kd[1]\n        kc[1] = kd[0]\n    }}\n}}\n"
    )
}

fn definition(c: &mut Client, uri: &Url, p: Position) -> Option<Position> {
    match c.request::<GotoDefinition>(GotoDefinitionParams {
        text_document_position_params: lsp_types::TextDocumentPositionParams::new(
            TextDocumentIdentifier::new(uri.clone()),
            p,
        ),
        work_done_progress_params: Default::default(),
        partial_result_params: Default::default(),
    })? {
        GotoDefinitionResponse::Scalar(l) => Some(l.range.start),
        other => panic!("one location, got {other:?}"),
    }
}

fn hover(c: &mut Client, uri: &Url, p: Position) -> Option<String> {
    let h = c.request::<HoverRequest>(HoverParams {
        text_document_position_params: lsp_types::TextDocumentPositionParams::new(
            TextDocumentIdentifier::new(uri.clone()),
            p,
        ),
        work_done_progress_params: Default::default(),
    })?;
    match h.contents {
        lsp_types::HoverContents::Markup(m) => Some(m.value),
        other => panic!("markdown, got {other:?}"),
    }
}

fn rename_params(uri: &Url, p: Position, new: &str) -> RenameParams {
    RenameParams {
        text_document_position: lsp_types::TextDocumentPositionParams::new(
            TextDocumentIdentifier::new(uri.clone()),
            p,
        ),
        new_name: new.into(),
        work_done_progress_params: Default::default(),
    }
}

/// The text after a rename at `p`, or the server's error message.
fn renamed(
    c: &mut Client,
    uri: &Url,
    text: &str,
    p: Position,
    new: &str,
) -> Result<String, String> {
    let v = c
        .try_raw_request(
            "textDocument/rename",
            serde_json::to_value(rename_params(uri, p, new)).unwrap(),
        )
        .map_err(|e| {
            assert_eq!(e.code, lsp_server::ErrorCode::InvalidParams as i32);
            e.message
        })?;
    let edit: lsp_types::WorkspaceEdit = serde_json::from_value(v).expect("an edit");
    let mut edits = edit.changes.expect("changes")[uri].clone();
    edits.sort_by_key(|e| std::cmp::Reverse((e.range.start.line, e.range.start.character)));
    let mut out = text.to_string();
    for e in edits {
        let ix = slipc_lsp::text::LineIndex::new(&out);
        let (s, t) = (ix.offset(&out, e.range.start), ix.offset(&out, e.range.end));
        out.replace_range(s..t, &e.new_text);
    }
    Ok(out)
}

fn codes(text: &str) -> Vec<String> {
    match slipc::check::check_source(text) {
        Ok(_) => Vec::new(),
        Err(d) => d.0.iter().map(|d| d.code.as_str().to_string()).collect(),
    }
}

#[test]
fn a_shadowing_let_reads_the_outer_binding_and_renames_keep_that() {
    let text = shadowing();
    assert_eq!(codes(&text), Vec::<String>::new(), "the spec checks");
    let mut c = Client::start();
    let uri = uri("shadowing");
    c.open(&uri, &text);
    c.fast(&uri, 1);
    let outer = find(&text, "let w", 0, 4);
    let inner = find(&text, "let w", 1, 4);
    let right = find(&text, "= w * 1", 0, 2);
    let synergy = find(&text, "w * kd", 0, 0);
    // `check` reads the right-hand `w` as the top-level one.
    assert_eq!(definition(&mut c, &uri, right), Some(outer));
    assert_eq!(definition(&mut c, &uri, synergy), Some(inner));
    let h = hover(&mut c, &uri, right).expect("a hover");
    assert!(h.contains("let w = 2"), "{h}");

    // Rename the inner `w`: its use in the synergy follows, the right-hand `w` does not.
    let r = renamed(&mut c, &uri, &text, inner, "w2").expect("renamed");
    assert!(r.contains("let w2 = w * 1"), "{r}");
    assert!(r.contains("kc[0] = w2 * kd[1]"), "{r}");
    assert_eq!(codes(&r), Vec::<String>::new(), "{r}");
    // Rename the outer `w`: the right-hand use follows.
    let r = renamed(&mut c, &uri, &text, outer, "base").expect("renamed");
    assert!(
        r.contains("let base = 2") && r.contains("let w = base * 1"),
        "{r}"
    );
    assert!(r.contains("kc[0] = w * kd[1]"), "{r}");
    assert_eq!(codes(&r), Vec::<String>::new(), "{r}");
    // From a use too (the right-hand `w` is the outer one).
    let r = renamed(&mut c, &uri, &text, right, "base").expect("renamed");
    assert!(
        r.contains("let base = 2") && r.contains("let w = base * 1"),
        "{r}"
    );
    // Renaming the outer `w` to a name the problem binds would capture its use on the
    // right of `let w = w * 1`.
    let with_q = text.replace("free = kc, kd", "free = kc, kd\n    let q = 3");
    c.change(&uri, 2, &with_q);
    let captured = renamed(&mut c, &uri, &with_q, find(&with_q, "let w", 0, 4), "q");
    assert!(
        captured
            .as_ref()
            .is_err_and(|e| e.contains("change what `w`")),
        "{captured:?}"
    );
    c.shutdown();
}

#[test]
fn a_forward_reference_that_check_refuses_has_no_definition_and_no_hover() {
    let text = format!(
        "{HEAD}problem p {{\n    gait = running\n    horizon = 2\n    let a = b\n    let b = 1\n    correct = trajectory\n    synergies {{\n        kc[0] = kc[1] = kd[1] = k*\n    }}\n}}\n"
    );
    assert!(codes(&text).contains(&"E0201".to_string()));
    let mut c = Client::start();
    let uri = uri("forward");
    c.open(&uri, &text);
    let diags = c.fast(&uri, 1);
    let at = find(&text, "= b", 0, 2);
    assert!(
        diags.iter().any(|d| d.range.start == at
            && d.code == Some(lsp_types::NumberOrString::String("E0201".into()))),
        "{diags:?}"
    );
    assert_eq!(definition(&mut c, &uri, at), None);
    assert_eq!(hover(&mut c, &uri, at), None);
    // The `let b` itself still navigates to itself and hovers.
    let b = find(&text, "let b", 0, 4);
    assert_eq!(definition(&mut c, &uri, b), Some(b));
    assert!(hover(&mut c, &uri, b).is_some_and(|h| h.contains("let b = 1")));
    c.shutdown();
}

#[test]
fn rename_refuses_every_name_check_would_refuse() {
    let text = std::fs::read_to_string(root().join("specs/circle.slip")).expect("circle");
    let mut c = Client::start();
    let uri = uri("circle");
    c.open(&uri, &text);
    c.fast(&uri, 1);
    let dx = find(&text, "hypot(dx", 0, 6);
    for new in [
        "x", "xd", "y", "yd", "z", "theta", "phi", "fx", "fy", "kc", "kd", "k2", "dl", "leg",
        "mass", "gravity", "k", "r", "centre_x", "centre_y", "radius",
    ] {
        let e = renamed(&mut c, &uri, &text, dx, new).expect_err(new);
        assert!(e.contains("E0202") && e.contains(new), "{new}: {e}");
    }
    // Keywords, non-names and a name bound in the same scope.
    for new in ["let", "for", "problem", "2x", "dy"] {
        assert!(renamed(&mut c, &uri, &text, dx, new).is_err(), "{new}");
    }
    // A free name is fine, and the result checks.
    let r = renamed(&mut c, &uri, &text, dx, "east").expect("renamed");
    assert!(slipc::check::check_source(&r).is_ok());
    c.shutdown();
}

/// Labels and what each inserts.
fn complete(c: &mut Client, uri: &Url, p: Position) -> Vec<(String, String)> {
    let r = c.request::<Completion>(CompletionParams {
        text_document_position: lsp_types::TextDocumentPositionParams::new(
            TextDocumentIdentifier::new(uri.clone()),
            p,
        ),
        work_done_progress_params: Default::default(),
        partial_result_params: Default::default(),
        context: None,
    });
    let items = match r {
        Some(CompletionResponse::Array(items)) => items,
        Some(CompletionResponse::List(l)) => l.items,
        None => Vec::new(),
    };
    items
        .into_iter()
        .map(|i| {
            let insert = i.insert_text.clone().unwrap_or_else(|| i.label.clone());
            (i.label, insert)
        })
        .collect()
}

/// The codes of the name checks: unknown, reserved, out of place, held, beyond the
/// horizon, not a function, no centre.
const NAME_CODES: [&str; 7] = [
    "E0201", "E0202", "E0208", "E0209", "E0405", "E0206", "E0602",
];

#[test]
fn completion_in_synergies_offers_only_what_check_accepts_there() {
    let body = "problem p {\n    gait = running\n    horizon = 2\n    free = kc, kd\n    let apex_based = x - 1 m\n    let half = 0.5\n    correct = trajectory\n    synergies {\n        kc[0] = kc[1] * half\n        <>\n        kd[1] = k*\n    }\n}\n";
    let template = format!("let scale = 2\n{HEAD}{body}");
    let text = template.replace("<>", "");
    let mut c = Client::start();
    let uri = uri("synergies");
    c.open(&uri, &text);
    c.fast(&uri, 1);
    let at = find(&template, "<>", 0, 0);
    let offered = complete(&mut c, &uri, at);
    let labels: Vec<&str> = offered.iter().map(|(l, _)| l.as_str()).collect();
    // What check refuses in a synergy: the final apex, the spring variables, the circle's
    // constants, a `let` of the apex, held controls.
    for bad in [
        "x",
        "y",
        "z",
        "xd",
        "yd",
        "r",
        "k",
        "centre_x",
        "radius",
        "apex_based",
        "theta",
        "phi",
    ] {
        assert!(!labels.contains(&bad), "{bad} offered: {labels:?}");
    }
    for good in [
        "kc", "kd", "k*", "theta*", "half", "scale", "mass", "leg", "sqrt", "hypot",
    ] {
        assert!(labels.contains(&good), "{good} missing: {labels:?}");
    }
    // And every one of them is accepted by check in that place.
    for (label, insert) in &offered {
        let written = if slipc::expr::Func2::by_name(insert).is_some() {
            format!("{insert}(1, 1)")
        } else if slipc::expr::Func1::by_name(insert).is_some() {
            format!("{insert}(1)")
        } else {
            insert.clone()
        };
        let t = template.replace("<>", &format!("kd[0] = kd[0] + 0 * {written}"));
        let start = t.find("kd[0] = kd[0]").expect("the line");
        let refused: Vec<String> = match slipc::check::check_source(&t) {
            Ok(_) => Vec::new(),
            Err(d) => {
                d.0.iter()
                    .filter(|d| d.span.start >= start && d.span.start < start + 40)
                    .filter(|d| NAME_CODES.contains(&d.code.as_str()))
                    .map(|d| format!("{}: {}", d.code.as_str(), d.message))
                    .collect()
            }
        };
        assert!(refused.is_empty(), "{label} ({written}): {refused:?}");
    }
    // In `correct { }` the final apex is offered and controls are not.
    let crit = format!(
        "{HEAD}problem q {{\n    gait = running\n    horizon = 1\n    correct {{\n        <>\n    }}\n}}\n"
    );
    c.change(&uri, 2, &crit.replace("<>", ""));
    let offered = complete(&mut c, &uri, find(&crit, "<>", 0, 0));
    let labels: Vec<&str> = offered.iter().map(|(l, _)| l.as_str()).collect();
    for good in ["x", "xd", "z", "theta*", "leg"] {
        assert!(labels.contains(&good), "{good} missing: {labels:?}");
    }
    for bad in ["kc", "theta", "r", "centre_x"] {
        assert!(!labels.contains(&bad), "{bad} offered: {labels:?}");
    }
    c.shutdown();
}

fn lens_titles(c: &mut Client, uri: &Url) -> Vec<String> {
    c.request::<CodeLensRequest>(CodeLensParams {
        text_document: TextDocumentIdentifier::new(uri.clone()),
        work_done_progress_params: Default::default(),
        partial_result_params: Default::default(),
    })
    .unwrap_or_default()
    .into_iter()
    .map(|l| l.command.expect("a label").title)
    .collect()
}

#[test]
fn a_lens_says_pending_only_while_the_slow_pass_runs() {
    // A client without `workspace/codeLens/refresh` (Neovim): the next request after the
    // slow pass ends gets the final text.
    let mut c = Client::start();
    let text = std::fs::read_to_string(root().join("specs/e1.slip")).expect("e1");
    let uri = uri("e1");
    c.open(&uri, &text);
    let first = lens_titles(&mut c, &uri);
    assert!(
        first[0].contains("pending") || first[0].starts_with('✓'),
        "{first:?}"
    );
    c.slow(&uri, 1);
    let done = lens_titles(&mut c, &uri);
    assert!(done[0].starts_with("✓ a deadbeat law exists"), "{done:?}");
    // A problem with errors is not checked: it says so, never "pending".
    let broken = text.replace("horizon = 2", "horizon = 2 kg");
    c.change(&uri, 2, &broken);
    c.fast(&uri, 2);
    let titles = lens_titles(&mut c, &uri);
    assert!(titles[0].contains("not checked"), "{titles:?}");
    assert!(
        c.requests
            .iter()
            .all(|r| r.method != "workspace/codeLens/refresh")
    );
    c.shutdown();
}

#[test]
fn loops_get_semantic_tokens_for_every_part() {
    let text = std::fs::read_to_string(root().join("specs/long_horizon.slip")).expect("spec");
    let a = slipc_lsp::analysis::Analysis::new(text.clone());
    let toks = slipc_lsp::semantic::raw_tokens(&a);
    let kind = |at: usize| {
        toks.iter()
            .find(|(s, _, _)| s.start == at)
            .map(|(s, k, m)| (text[s.clone()].to_string(), *k, *m))
    };
    let names: Vec<String> = slipc_lsp::semantic::TYPES
        .iter()
        .map(|t| t.as_str().to_string())
        .collect();
    let code = |i: usize| !text[text[..i].rfind('\n').map_or(0, |s| s + 1)..i].contains('#');
    for (i, _) in text.match_indices("for j in ").filter(|(i, _)| code(*i)) {
        let line = &text[i..text[i..].find('{').map_or(text.len(), |e| i + e)];
        let at = |needle: &str| {
            i + line
                .find(needle)
                .unwrap_or_else(|| panic!("{needle} in {line}"))
        };
        let want = [
            (at("for"), "for", "keyword"),
            (at(" j ") + 1, "j", "variable"),
            (at(" in ") + 1, "in", "keyword"),
            (at(".."), "..", "operator"),
            (at("horizon"), "horizon", "property"),
        ];
        for (p, word, ty) in want {
            let (w, k, _) = kind(p).unwrap_or_else(|| panic!("no token at `{word}` of {line}"));
            assert_eq!(
                (w.as_str(), names[k as usize].as_str()),
                (word, ty),
                "{line}"
            );
        }
        let bound = at("..") - 1;
        assert_eq!(
            kind(bound)
                .map(|(_, k, _)| names[k as usize].clone())
                .as_deref(),
            Some("number"),
            "{line}"
        );
    }
}

#[test]
fn a_rename_that_would_leave_an_unread_use_behind_is_refused() {
    // The gait has an error, so the checker never reads the problem's expressions: its `w`
    // is not known to be the top-level one, and a rename would leave it behind.
    let text = format!(
        "let w = 2\n{}problem p {{\n    gait = running\n    horizon = 2\n    let a = w\n    correct = trajectory\n}}\n",
        HEAD.replace("0.110 s", "-0.110 s")
    );
    let mut c = Client::start();
    let uri = uri("unread");
    c.open(&uri, &text);
    c.fast(&uri, 1);
    let e = renamed(&mut c, &uri, &text, find(&text, "let w", 0, 4), "v").expect_err("refused");
    assert!(
        e.contains("not read by the checker") && e.contains("line 15"),
        "{e}"
    );
    // Once the gait checks, the same rename goes through and reaches the problem's `w`.
    let fixed = text.replace("-0.110 s", "0.110 s");
    c.change(&uri, 2, &fixed);
    let r = renamed(&mut c, &uri, &fixed, find(&fixed, "let w", 0, 4), "v").expect("renamed");
    assert!(r.contains("let v = 2") && r.contains("let a = v"), "{r}");
    c.shutdown();
}
