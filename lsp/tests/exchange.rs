//! In-process LSP exchanges (`Connection::memory()`): initialize, didOpen/didChange,
//! publishDiagnostics (fast and slow pass), hover, definition, references, completion,
//! formatting, document symbols, rename, code lenses and shutdown, for every spec in
//! `specs/` and for the malformed corpus in `tests/malformed/`.

use crate::common;
use common::*;

use std::time::{Duration, Instant};

use lsp_types::request::{
    CodeLensRequest, Completion, DocumentSymbolRequest, Formatting, GotoDefinition, HoverRequest,
    References, Rename,
};
use lsp_types::{
    CodeLensParams, CompletionParams, CompletionResponse, DiagnosticSeverity,
    DocumentFormattingParams, DocumentSymbolParams, DocumentSymbolResponse, GotoDefinitionParams,
    GotoDefinitionResponse, HoverContents, HoverParams, NumberOrString, ReferenceContext,
    ReferenceParams, RenameParams, TextDocumentIdentifier, Url,
};

/// The fast pass's budget (the 50 ms), measured from the notification to the
/// diagnostics.
const FAST: Duration = Duration::from_millis(50);

/// Every spec, and whether all three conditions hold for each of its problems (as
/// `slipc check` says, tests/cli_commands.rs).
const HOLDS: &[(&str, bool)] = &[
    ("alternating", true),
    ("alternating_actuated", true),
    ("circle", true),
    ("circle_actuated", true),
    ("compass", true),
    ("e1", true),
    ("e2", true),
    ("fit_e1_family", true),
    ("fit_e1_three", true),
    ("fit_e2_family", true),
    ("g", true),
    ("lane_change", true),
    ("lane_change_in_place", true),
    ("lane_change_in_place_actuated", true),
    ("long_horizon", true),
    ("one_step_actuated", false),
    ("one_step_path", false),
    ("one_step_path_actuated", false),
    ("one_step_trajectory", false),
    ("path", true),
    ("synergy_search", false), // its family writes no synergies of its own: condition 1 fails
    ("time_based", true),
    ("time_based_lane_change", true),
    ("two_step_actuated", true),
    ("vertical_s1", true),
    ("vertical_s2", true),
    ("vertical_s3", true),
];

fn hover(c: &mut Client, uri: &Url, p: lsp_types::Position) -> Option<String> {
    let h = c.request::<HoverRequest>(HoverParams {
        text_document_position_params: lsp_types::TextDocumentPositionParams::new(
            TextDocumentIdentifier::new(uri.clone()),
            p,
        ),
        work_done_progress_params: Default::default(),
    })?;
    match h.contents {
        HoverContents::Markup(m) => Some(m.value),
        other => panic!("markdown hovers only, got {other:?}"),
    }
}

fn complete(c: &mut Client, uri: &Url, p: lsp_types::Position) -> Vec<String> {
    let r = c.request::<Completion>(CompletionParams {
        text_document_position: lsp_types::TextDocumentPositionParams::new(
            TextDocumentIdentifier::new(uri.clone()),
            p,
        ),
        work_done_progress_params: Default::default(),
        partial_result_params: Default::default(),
        context: None,
    });
    match r {
        Some(CompletionResponse::Array(items)) => items.into_iter().map(|i| i.label).collect(),
        Some(CompletionResponse::List(l)) => l.items.into_iter().map(|i| i.label).collect(),
        None => Vec::new(),
    }
}

fn definition(c: &mut Client, uri: &Url, p: lsp_types::Position) -> Option<lsp_types::Range> {
    match c.request::<GotoDefinition>(GotoDefinitionParams {
        text_document_position_params: lsp_types::TextDocumentPositionParams::new(
            TextDocumentIdentifier::new(uri.clone()),
            p,
        ),
        work_done_progress_params: Default::default(),
        partial_result_params: Default::default(),
    })? {
        GotoDefinitionResponse::Scalar(l) => Some(l.range),
        other => panic!("one location, got {other:?}"),
    }
}

fn format(c: &mut Client, uri: &Url) -> Option<Vec<lsp_types::TextEdit>> {
    c.request::<Formatting>(DocumentFormattingParams {
        text_document: TextDocumentIdentifier::new(uri.clone()),
        options: Default::default(),
        work_done_progress_params: Default::default(),
    })
}

fn symbols(c: &mut Client, uri: &Url) -> Vec<lsp_types::DocumentSymbol> {
    match c.request::<DocumentSymbolRequest>(DocumentSymbolParams {
        text_document: TextDocumentIdentifier::new(uri.clone()),
        work_done_progress_params: Default::default(),
        partial_result_params: Default::default(),
    }) {
        Some(DocumentSymbolResponse::Nested(s)) => s,
        Some(DocumentSymbolResponse::Flat(s)) if s.is_empty() => Vec::new(),
        other => panic!("nested symbols, got {other:?}"),
    }
}

/// A non-ASCII comment line (two-unit UTF-16 characters included) before every line, so
/// that every column and line the server reports is tested against UTF-16 counting.
fn with_unicode_comments(text: &str) -> String {
    text.lines()
        .map(|l| format!("# ünïcödé 𝜃𝜙 ✓\n{l}\n"))
        .collect()
}

#[test]
fn every_spec_gets_diagnostics_hover_definition_completion_formatting_and_symbols() {
    let mut c = Client::start();
    let (mut slowest_open, mut slowest) = (Duration::ZERO, Duration::ZERO);
    for (name, bytes) in slip_files("specs") {
        let text = String::from_utf8(bytes).expect("specs are text");
        let uri = uri(&name);
        let holds = HOLDS
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("{name} is listed in HOLDS"))
            .1;

        let t = Instant::now();
        c.open(&uri, &text);
        let fast = c.fast(&uri, 1);
        slowest_open = slowest_open.max(t.elapsed());
        assert!(fast.is_empty(), "{name}: {fast:?}");

        // The slow pass: one finding per problem, as `slipc check` judges it.
        let slow = c.slow(&uri, 1);
        let problems = text.matches("\nproblem ").count();
        assert_eq!(
            slow.iter().filter(|d| is_slow(d)).count(),
            problems,
            "{name}"
        );
        let first = slow.iter().find(|d| is_slow(d)).expect("a problem");
        let want = if holds {
            DiagnosticSeverity::INFORMATION
        } else {
            DiagnosticSeverity::WARNING
        };
        assert_eq!(first.severity, Some(want), "{name}: {}", first.message);
        if holds {
            assert!(
                first.message.contains("a deadbeat law exists"),
                "{}",
                first.message
            );
            assert!(
                first.message.contains("smallest margin"),
                "{}",
                first.message
            );
        } else {
            assert!(first.message.contains("fails"), "{}", first.message);
        }

        // The same text under non-ASCII comments: still clean, and fast.
        let shifted = with_unicode_comments(&text);
        let t = Instant::now();
        c.change(&uri, 2, &shifted);
        let fast = c.fast(&uri, 2);
        slowest = slowest.max(t.elapsed());
        assert!(fast.is_empty(), "{name}: {fast:?}");
        let slow = c.slow(&uri, 2);
        let problem_at = find(&shifted, "\nproblem ", 0, 9);
        let d = slow.iter().find(|d| is_slow(d)).expect("a problem");
        assert_eq!(
            d.range.start, problem_at,
            "{name}: the problem's name, in UTF-16"
        );

        // Hover on the model's leg length gives its SI value.
        let spec = slipc::check::check_source(&text).expect("specs check");
        let want = slipc_lsp::docs::quantity(
            spec.models[0].params.leg(),
            slipc::check::units::Dim::LENGTH,
        );
        let leg = find(&shifted, "leg = ", 0, 1);
        let h = hover(&mut c, &uri, leg).unwrap_or_default();
        assert!(h.contains(&format!("a length (m) = {want}")), "{name}: {h}");

        // The problem's gait: go to its definition.
        let gait_value = find(&shifted, "    gait = ", 0, 12);
        let target = definition(&mut c, &uri, gait_value).expect("the gait is declared");
        let line = shifted
            .lines()
            .nth(target.start.line as usize)
            .unwrap_or("");
        assert!(
            line.starts_with("gait ") || line.starts_with("maneuver "),
            "{name}: {line}"
        );

        // Completion of a problem's fields on a fresh line of its block.
        let mut edited = shifted.clone();
        let body = edited.find("    gait = ").expect("a problem's gait");
        edited.insert_str(body, "    \n");
        c.change(&uri, 3, &edited);
        let labels = complete(&mut c, &uri, find(&edited, "    \n", 0, 4));
        for f in ["horizon", "correct", "synergies", "chart", "free"] {
            assert!(labels.iter().any(|l| l == f), "{name}: {labels:?}");
        }

        // Formatting is `slipc fmt`: specs are formatted already, the edited text is not.
        assert_eq!(format(&mut c, &uri).map(|e| e.len()), Some(1), "{name}");
        c.change(&uri, 4, &text);
        assert_eq!(format(&mut c, &uri), Some(Vec::new()), "{name}");

        // One symbol per top-level item.
        let items = text
            .lines()
            .filter(|l| {
                ["model ", "gait ", "maneuver ", "problem ", "let "]
                    .iter()
                    .any(|k| l.starts_with(k))
            })
            .count();
        assert_eq!(symbols(&mut c, &uri).len(), items, "{name}");
    }
    assert!(slowest_open < FAST, "the fast pass took {slowest_open:?}");
    assert!(slowest < FAST, "the fast pass took {slowest:?}");
    eprintln!(
        "slowest didOpen → diagnostics {slowest_open:?}; didChange → diagnostics (with the \
         {:?} debounce) {slowest:?}",
        slipc_lsp::server::DEBOUNCE
    );
    c.shutdown();
}

#[test]
fn hover_shows_dimensions_si_values_and_solved_references() {
    let mut c = Client::start();
    let text = std::fs::read_to_string(root().join("specs/e1.slip")).expect("e1");
    let uri = uri("e1");
    c.open(&uri, &text);
    c.slow(&uri, 1);
    let stiff = hover(&mut c, &uri, find_code(&text, "= k*", 0, 2)).expect("a hover on k*");
    assert!(stiff.contains("= 18773.0 N/m"), "{stiff}");
    let pos = find_code(&text, "    leg", 0, 4);
    let leg = hover(&mut c, &uri, pos).expect("a hover on leg");
    assert!(leg.contains("0.97 m"), "{leg}");
    let contact = hover(&mut c, &uri, find_code(&text, "contact_time", 0, 0)).expect("field");
    assert!(contact.contains("stance (contact) time"), "{contact}");
    assert!(
        contact.contains("a time (s), positive, from 1e-6 to 1e9 in SI units, required"),
        "{contact}"
    );
    let unit = hover(&mut c, &uri, find_code(&text, "0.110 s", 0, 0)).expect("number");
    assert!(unit.contains("= 0.11 s: a time (s)"), "{unit}");
    let kind = hover(&mut c, &uri, find_code(&text, "= fit", 0, 2)).expect("gait kind");
    assert!(
        kind.contains("contact_time, flight_time, contact_speed"),
        "{kind}"
    );
    let gait = hover(&mut c, &uri, find_code(&text, "gait running", 0, 5)).expect("gait");
    assert!(
        gait.contains("theta* = ") && gait.contains("kc* = 18773.0 N/m"),
        "{gait}"
    );
    let preset = hover(
        &mut c,
        &uri,
        find_code(&text, "correct = trajectory", 0, 10),
    )
    .expect("preset");
    assert!(preset.contains("x, xd, y, yd, z"), "{preset}");
    let control = hover(&mut c, &uri, find_code(&text, "kd[1]", 0, 0)).expect("control");
    assert!(
        control.contains("step 1") && control.contains("N/m"),
        "{control}"
    );

    // theta* in a problem of the same gait reads in degrees.
    let with_theta = text.replace(
        "        kc[0] = kc[1] = kd[1] = k*\n",
        "        kc[0] = kc[1] = kd[1] = k*\n        theta[1] = theta*\n",
    );
    let with_theta = with_theta.replace("correct = trajectory", "correct = path");
    c.change(&uri, 2, &with_theta);
    assert_eq!(c.fast(&uri, 2), Vec::new());
    c.slow(&uri, 2);
    let theta = hover(&mut c, &uri, find_code(&with_theta, "theta*", 0, 0)).expect("theta*");
    assert!(theta.contains("rad (") && theta.contains("°)"), "{theta}");
    c.shutdown();
}

#[test]
fn lets_hover_go_to_definition_find_references_and_rename() {
    let mut c = Client::start();
    let text = std::fs::read_to_string(root().join("specs/circle.slip")).expect("circle");
    let uri = uri("circle");
    c.open(&uri, &text);
    c.fast(&uri, 1);
    // `dx` is bound once and used in `distance` and both speeds.
    let use_ = find(&text, "hypot(dx", 0, 6);
    let def = definition(&mut c, &uri, use_).expect("dx is bound");
    assert_eq!(def.start, find(&text, "let dx", 0, 4));
    let h = hover(&mut c, &uri, use_).expect("a hover on dx");
    assert!(
        h.contains("let dx = x - centre_x") && h.contains("a length (m)"),
        "{h}"
    );
    let refs = c
        .request::<References>(ReferenceParams {
            text_document_position: lsp_types::TextDocumentPositionParams::new(
                TextDocumentIdentifier::new(uri.clone()),
                use_,
            ),
            work_done_progress_params: Default::default(),
            partial_result_params: Default::default(),
            context: ReferenceContext {
                include_declaration: true,
            },
        })
        .unwrap_or_default();
    // `let dx`, `hypot(dx, dy)` and the two speeds.
    assert_eq!(refs.len(), 4, "{refs:?}");

    let edit = c
        .request::<Rename>(RenameParams {
            text_document_position: lsp_types::TextDocumentPositionParams::new(
                TextDocumentIdentifier::new(uri.clone()),
                use_,
            ),
            new_name: "east".into(),
            work_done_progress_params: Default::default(),
        })
        .expect("an edit");
    let mut edits = edit.changes.expect("changes")[&uri].clone();
    assert_eq!(edits.len(), refs.len());
    // Apply back to front, then the renamed spec checks as before.
    edits.sort_by_key(|e| std::cmp::Reverse((e.range.start.line, e.range.start.character)));
    let mut renamed = text.clone();
    for e in edits {
        let ix = slipc_lsp::text::LineIndex::new(&renamed);
        let (s, t) = (
            ix.offset(&renamed, e.range.start),
            ix.offset(&renamed, e.range.end),
        );
        renamed.replace_range(s..t, &e.new_text);
    }
    assert!(!renamed.contains("dx ") && renamed.contains("let east = x - centre_x"));
    assert!(slipc::check::check_source(&renamed).is_ok());

    // `leg` in an expression goes to the model's field.
    let with_leg = text.replace(
        "let distance = hypot(dx, dy)",
        "let distance = hypot(dx, dy) + 0 * leg",
    );
    c.change(&uri, 2, &with_leg);
    let leg_use = find(&with_leg, "* leg", 0, 2);
    assert_eq!(
        definition(&mut c, &uri, leg_use).map(|r| r.start),
        Some(find(&with_leg, "    leg = ", 0, 4))
    );
    c.change(&uri, 3, &text);
    // Models, gaits and problems navigate too: the gait's model.
    let base = find(&text, "circle sprinter", 0, 7);
    assert_eq!(
        definition(&mut c, &uri, base).map(|r| r.start),
        Some(find(&text, "model sprinter", 0, 6))
    );
    // A rename onto a taken name is refused.
    let refused = c.try_raw_request(
        "textDocument/rename",
        serde_json::to_value(RenameParams {
            text_document_position: lsp_types::TextDocumentPositionParams::new(
                TextDocumentIdentifier::new(uri.clone()),
                use_,
            ),
            new_name: "dy".into(),
            work_done_progress_params: Default::default(),
        })
        .unwrap(),
    );
    assert!(refused.is_err());
    c.shutdown();
}

#[test]
fn completion_offers_kinds_presets_charts_controls_and_fields() {
    let mut c = Client::start();
    let uri = uri("typing");
    let cases: &[(&str, &[&str])] = &[
        ("gait g = ", &["fit", "neutral", "circle", "alternating"]),
        ("model m {\n    mass = 1 kg\n}\ngait g = fit ", &["m"]),
        ("maneuver l = ", &["lane_change"]),
        (
            "gait g = fit m {\n    ",
            &["contact_time", "flight_time", "contact_speed"],
        ),
        ("gait g = circle m {\n    ", &["turn", "speed", "k"]),
        ("model m {\n    ", &["mass", "leg", "gravity", "spring"]),
        ("model m {\n    spring = ", &["linear", "air"]),
        (
            "problem p {\n    correct = ",
            &["trajectory", "path", "compass"],
        ),
        ("problem p {\n    chart = ", &["angles", "foot"]),
        ("problem p {\n    free = ", &["theta", "phi", "kc", "kd"]),
        (
            "problem p {\n    synergies {\n        ",
            &["kc", "k*", "theta*", "hypot"],
        ),
        (
            "problem p {\n    solver {\n        ",
            &["tolerance", "max_iterations"],
        ),
        ("", &["model", "gait", "maneuver", "problem", "let"]),
    ];
    for (version, (text, want)) in cases.iter().enumerate() {
        let version = version as i32 + 1;
        if version == 1 {
            c.open(&uri, text);
        } else {
            c.change(&uri, version, text);
        }
        let end = find(&format!("{text}\u{0}"), "\u{0}", 0, 0);
        let labels = complete(&mut c, &uri, end);
        for w in *want {
            assert!(
                labels.iter().any(|l| l == w),
                "{text:?}: {w} not in {labels:?}"
            );
        }
    }
    c.shutdown();
}

#[test]
fn broken_specs_get_every_diagnostic_with_its_code_and_the_server_keeps_answering() {
    let mut c = Client::start();
    for (name, bytes) in slip_files("tests/malformed") {
        // Editors hold text: bytes that are not UTF-8 arrive replaced.
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let uri = uri(&format!("malformed/{name}"));
        c.open(&uri, &text);
        let got = c.fast(&uri, 1);
        let codes: Vec<String> = got
            .iter()
            .filter_map(|d| match &d.code {
                Some(NumberOrString::String(s)) => Some(s.clone()),
                _ => None,
            })
            .collect();
        assert_eq!(
            codes.len(),
            got.len(),
            "{name}: every diagnostic has a code"
        );
        // Exactly the library's findings: its parse errors, else its check errors.
        let expected: Vec<String> = match slipc::syntax::parse(&text) {
            Err(d) => d.0.iter().map(|d| d.code.to_string()).collect(),
            Ok(_) => match slipc::check::check_source(&text) {
                Err(d) => d.0.iter().map(|d| d.code.to_string()).collect(),
                Ok(_) => Vec::new(),
            },
        };
        for code in &expected {
            assert!(
                codes.contains(code),
                "{name}: {code} missing from {codes:?}"
            );
        }
        if slipc::syntax::parse(&text).is_ok() {
            // Nothing is broken: exactly what `slipc check` reports, in source order.
            assert_eq!(codes, expected, "{name}");
        }
        if slipc::check::check_source(&text).is_ok() {
            // Checks, but a condition fails: the slow pass says which.
            let slow = c.slow(&uri, 1);
            let d = slow.iter().find(|d| is_slow(d)).expect("a slow finding");
            assert!(d.message.contains("fails"), "{name}: {}", d.message);
        } else {
            assert!(!codes.is_empty(), "{name}: the library rejects it");
        }
        // Every diagnostic lies inside the document.
        let lines = text.split('\n').count() as u32;
        for d in &got {
            assert!(d.range.start <= d.range.end, "{name}: {d:?}");
            assert!(d.range.end.line < lines, "{name}: {d:?}");
        }
        // Requests anywhere still get answers.
        for line in [0, 1, 3, 1000] {
            for ch in [0, 2, 5, 400] {
                let p = lsp_types::Position::new(line, ch);
                let _ = hover(&mut c, &uri, p);
                let _ = complete(&mut c, &uri, p);
                let _ = definition(&mut c, &uri, p);
            }
        }
        let _ = format(&mut c, &uri);
        let _ = symbols(&mut c, &uri);
        let _ = c.request::<CodeLensRequest>(CodeLensParams {
            text_document: TextDocumentIdentifier::new(uri.clone()),
            work_done_progress_params: Default::default(),
            partial_result_params: Default::default(),
        });
        assert!(c.alive(), "{name}");
    }
    c.shutdown();
}

#[test]
fn columns_are_utf16_units() {
    let mut c = Client::start();
    let uri = uri("columns");
    // A control character after a comment with a two-unit character: E0104 at UTF-16
    // column 4 (`# 𝜃` is 3 characters, 6 bytes, 4 units).
    let text = "# 𝜃\u{7}\nmodel m {\n}\n";
    c.open(&uri, text);
    let d = c.fast(&uri, 1);
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(d[0].code, Some(NumberOrString::String("E0104".into())));
    assert_eq!(d[0].range.start, lsp_types::Position::new(0, 4));
    // A checker error on the line after a non-ASCII comment: line and column as written.
    let text = "# ümlaut 𝜃\nmodel m {\n    mass = 0.97 m\n}\n";
    c.change(&uri, 2, text);
    let d = c.fast(&uri, 2);
    let dim = d
        .iter()
        .find(|d| d.code == Some(NumberOrString::String("E0301".into())))
        .expect("mass in metres is a dimension error");
    assert_eq!(dim.range.start, lsp_types::Position::new(2, 11));
    // A syntax error at a two-unit character ends after both units, never inside them.
    let text = "model m {\n    mass = 𝜃\n}\n";
    c.change(&uri, 3, text);
    let d = c.fast(&uri, 3);
    assert_eq!(d[0].code, Some(NumberOrString::String("E0101".into())));
    assert_eq!(d[0].range.start, lsp_types::Position::new(1, 11));
    assert!(d[0].range.end.character != 12, "{:?}", d[0].range);
    c.shutdown();
}

#[test]
fn the_slow_pass_is_cancelled_by_edits_and_never_delays_the_fast_pass() {
    let mut c = Client::start();
    let spec = std::fs::read_to_string(root().join("specs/alternating.slip")).expect("spec");
    // Thirty copies of its problem make the slow pass long enough to overlap the edits.
    let at = spec.find("\nproblem ").expect("a problem") + 1;
    let problem = &spec[at..];
    let name = problem["problem ".len()..]
        .split_whitespace()
        .next()
        .expect("a name");
    let mut text = spec.clone();
    for i in 0..30 {
        text.push_str(&problem.replacen(name, &format!("{name}_{i}"), 1));
    }
    let uri = uri("alternating");
    c.open(&uri, &text);
    c.fast(&uri, 1);
    // Edits in a burst while the slow pass of version 1 runs: each one's fast pass comes
    // within budget, and only the last version gets slow results.
    let mut worst = Duration::ZERO;
    for v in 2..=6 {
        let t = Instant::now();
        c.change(&uri, v, &format!("{text}\n# edit {v}\n"));
        c.fast(&uri, v);
        worst = worst.max(t.elapsed());
    }
    assert!(worst < FAST, "{worst:?}");
    let last = c.slow(&uri, 6);
    assert!(last.iter().any(is_slow));
    // Nothing stale arrives later: any further publication is for version 6.
    std::thread::sleep(Duration::from_millis(200));
    let _ = symbols(&mut c, &uri);
    for n in c.inbox.drain(..) {
        let p: lsp_types::PublishDiagnosticsParams = serde_json::from_value(n.params).unwrap();
        assert_eq!(p.version, Some(6));
    }
    // The code lens shows the result.
    let lenses = c
        .request::<CodeLensRequest>(CodeLensParams {
            text_document: TextDocumentIdentifier::new(uri.clone()),
            work_done_progress_params: Default::default(),
            partial_result_params: Default::default(),
        })
        .unwrap_or_default();
    assert_eq!(lenses.len(), 31);
    let title = &lenses[0].command.as_ref().expect("a label").title;
    assert!(title.starts_with("✓ a deadbeat law exists"), "{title}");
    c.shutdown();
}

#[test]
fn clients_that_can_refresh_code_lenses_are_asked_to_when_the_slow_pass_is_done() {
    let init = lsp_types::InitializeParams {
        capabilities: lsp_types::ClientCapabilities {
            workspace: Some(lsp_types::WorkspaceClientCapabilities {
                code_lens: Some(lsp_types::CodeLensWorkspaceClientCapabilities {
                    refresh_support: Some(true),
                }),
                ..Default::default()
            }),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut c = Client::start_with(init);
    let text = std::fs::read_to_string(root().join("specs/e1.slip")).expect("spec");
    let uri = uri("e1");
    c.open(&uri, &text);
    c.slow(&uri, 1);
    let _ = symbols(&mut c, &uri);
    assert!(
        c.requests
            .iter()
            .any(|r| r.method == "workspace/codeLens/refresh"),
        "{:?}",
        c.requests
    );
    c.shutdown();
}

#[test]
fn a_problem_that_checks_gets_its_conditions_while_another_item_is_broken() {
    let mut c = Client::start();
    let text = std::fs::read_to_string(root().join("specs/e1.slip")).expect("spec");
    let broken = format!("{text}\nproblem half_written {{\n    gait = running\n    horizon = \n");
    let uri = uri("half");
    c.open(&uri, &broken);
    let fast = c.fast(&uri, 1);
    assert!(!fast.is_empty());
    let slow = c.slow(&uri, 1);
    let d = slow.iter().find(|d| is_slow(d)).expect("e1's conditions");
    assert!(d.message.contains("a deadbeat law exists"), "{}", d.message);
    c.shutdown();
}

#[test]
fn semantic_tokens_mark_every_token_kind_in_utf16() {
    let mut c = Client::start();
    let types: Vec<String> = slipc_lsp::semantic::legend()
        .token_types
        .iter()
        .map(|t| t.as_str().to_string())
        .collect();
    // The declared models of `specs/models/` too: their words are keywords, the controls
    // they declare controls.
    let files = slip_files("specs")
        .into_iter()
        .chain(slip_files("specs/models"));
    for (name, bytes) in files {
        let text = with_unicode_comments(&String::from_utf8(bytes).expect("text"));
        let declared = slipc_lsp::analysis::Analysis::new(text.clone())
            .ast
            .items
            .iter()
            .any(|i| matches!(i, slipc::syntax::ast::Item::Decl(d) if slipc_lsp::features::declared_model(d)));
        let uri = uri(&name);
        c.open(&uri, &text);
        let result = c
            .request::<lsp_types::request::SemanticTokensFullRequest>(
                lsp_types::SemanticTokensParams {
                    text_document: TextDocumentIdentifier::new(uri.clone()),
                    work_done_progress_params: Default::default(),
                    partial_result_params: Default::default(),
                },
            )
            .expect("tokens");
        let lsp_types::SemanticTokensResult::Tokens(t) = result else {
            panic!("full tokens")
        };
        let lines: Vec<Vec<u16>> = text
            .split('\n')
            .map(|l| l.encode_utf16().collect())
            .collect();
        let (mut line, mut col) = (0usize, 0usize);
        let mut seen: Vec<(String, String)> = Vec::new();
        for tok in &t.data {
            if tok.delta_line > 0 {
                col = 0;
            }
            line += tok.delta_line as usize;
            col += tok.delta_start as usize;
            let units = &lines[line][col..col + tok.length as usize];
            let word = String::from_utf16(units).expect("whole characters");
            let kind = types[tok.token_type as usize].clone();
            let ident = |w: &str| {
                w.chars()
                    .next()
                    .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                    && w.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            };
            let ok = match kind.as_str() {
                "keyword" => {
                    ["model", "gait", "maneuver", "problem", "let", "for", "in"]
                        .contains(&word.as_str())
                        || (declared && slipc_lsp::docs::word_meaning(&word).is_some())
                }
                // A loop's range and the shift of its bound: `0..horizon - 1`.
                "operator" => ["..", "+", "-"].contains(&word.as_str()),
                "comment" => word.starts_with("# ") || word == "#",
                "number" => word.starts_with(|c: char| c.is_ascii_digit()),
                // `bounded(start, lower, upper)` is the form of a `fit` block's entries.
                "function" => {
                    slipc::expr::FUNCTION_NAMES.contains(&word.as_str())
                        || ["bounded", "extension", "after"].contains(&word.as_str())
                }
                "parameter" if declared => ident(&word),
                "parameter" => [
                    "theta", "phi", "fx", "fy", "kc", "kd", "k2", "k3", "k4", "k5", "dl",
                ]
                .contains(&word.as_str()),
                // Read-only: a reference value, or a declared model's parameter.
                // (`name*` of a declared control, in a problem on the model.)
                "variable" if tok.token_modifiers_bitset & 2 != 0 && declared => {
                    ident(word.trim_end_matches('*'))
                }
                "variable" if tok.token_modifiers_bitset == 2 => {
                    word.ends_with('*') && ident(word.trim_end_matches('*'))
                }
                _ => ident(&word),
            };
            assert!(ok, "{name}: {kind} `{word}` at {line}:{col}");
            seen.push((kind, word));
        }
        // Every comment line is a token, and every declaration starts with a keyword.
        let comments = text
            .lines()
            .filter(|l| l.trim_start().starts_with('#'))
            .count();
        let comment_tokens = seen
            .iter()
            .filter(|(k, w)| k == "comment" && w.starts_with('#'))
            .count();
        assert!(
            comment_tokens >= comments,
            "{name}: {comment_tokens} < {comments}"
        );
        for kw in ["model", "problem"] {
            if kw == "problem" && declared {
                continue;
            }
            assert!(
                seen.iter().any(|(k, w)| k == "keyword" && w == kw),
                "{name}: {kw}"
            );
        }
        assert!(seen.iter().any(|(k, _)| k == "number"), "{name}");
        // Loops: `for j in 0..horizon {` is keyword, variable, keyword, number, operator,
        // field.
        if text.contains("for j in 0..horizon") {
            let at = seen
                .windows(6)
                .position(|w| {
                    w.iter().map(|(_, t)| t.as_str()).collect::<Vec<_>>()
                        == ["for", "j", "in", "0", "..", "horizon"]
                })
                .unwrap_or_else(|| panic!("{name}: no tokens for the loop"));
            let kinds: Vec<&str> = seen[at..at + 6].iter().map(|(k, _)| k.as_str()).collect();
            assert_eq!(
                kinds,
                [
                    "keyword", "variable", "keyword", "number", "operator", "property"
                ],
                "{name}"
            );
        }
    }
    c.shutdown();
}
