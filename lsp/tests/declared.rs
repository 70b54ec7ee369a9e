//! A declared hybrid model (docs/models.md) in the editor, on `specs/models/slip3d.slip`:
//! hovers on its words and the names it declares (snapshot), completion of declared names
//! in its expressions and of the words each block takes (both asked of the checker), the
//! semantic tokens of its words and names, definition, references and rename of a position
//! together with its velocity, and the outline's phases, events and section.

use crate::common;
use common::*;

use lsp_types::request::{
    Completion, DocumentSymbolRequest, GotoDefinition, References, SemanticTokensFullRequest,
};
use lsp_types::{
    CompletionParams, CompletionResponse, DocumentSymbolParams, DocumentSymbolResponse,
    GotoDefinitionParams, GotoDefinitionResponse, Position, ReferenceContext, ReferenceParams,
    RenameParams, SemanticTokensParams, SemanticTokensResult, TextDocumentIdentifier, Url,
};
use slipc_lsp::analysis::Analysis;
use slipc_lsp::features;

fn slip3d() -> String {
    std::fs::read_to_string(root().join("specs/models/slip3d.slip")).expect("slip3d")
}

fn offset(text: &str, needle: &str, nth: usize, shift: usize) -> usize {
    let a = slipc_lsp::text::LineIndex::new(text);
    a.offset(text, find_code(text, needle, nth, shift))
}

#[test]
fn hovers_of_slip3d() {
    let text = slip3d();
    let a = Analysis::new(text.clone());
    assert!(a.diagnostics.is_empty(), "{:?}", a.diagnostics);
    let mut out = String::new();
    for (needle, nth, shift) in [
        ("model slip3d", 0, 6),
        ("parameter mass", 0, 0),
        ("parameter mass", 0, 10),
        ("position z", 0, 0),
        ("position z", 0, 9),
        ("position x", 0, 9),
        ("discrete fx", 0, 9),
        ("control theta", 0, 8),
        ("control kc", 0, 8),
        ("let length", 0, 4),
        ("let radial", 0, 4),
        ("margin body_height", 0, 7),
        ("phase flight", 0, 0),
        ("phase compression", 0, 6),
        ("event touchdown", 0, 0),
        ("event touchdown", 0, 6),
        ("section apex", 0, 0),
        ("section apex", 0, 8),
        ("accel x", 0, 0),
        ("accel z", 0, 6),
        ("margin leg_length", 0, 7),
        ("der", 0, 0),
        ("kc * (leg", 0, 0),
        ("kc * (leg", 0, 6),
        ("mass * height", 0, 0),
        ("- ground", 0, 2),
        ("* zd", 0, 2),
        ("from = flight", 0, 0),
        ("from = flight", 0, 7),
        ("direction = down", 0, 12),
        ("set fx", 0, 0),
        ("set fx", 0, 4),
        ("set zd", 0, 4),
        ("guard = zd", 0, 0),
        ("coordinates", 0, 0),
        ("x, xd", 0, 3),
    ] {
        if needle == "der" {
            // slip3d has no first-order state: the word's hover is the docs' sentence.
            let d = slipc_lsp::docs::word_meaning("der").expect("der");
            out.push_str(&format!("--- der (the word)\n{d}\n"));
            continue;
        }
        let at = offset(&text, needle, nth, shift);
        let (h, _) = features::hover_text(&a, None, at)
            .unwrap_or_else(|| panic!("a hover at {needle} (+{shift})"));
        out.push_str(&format!("--- {needle} (+{shift})\n{h}\n"));
    }
    // What the brief of this feature quotes, in the server's own numbers.
    for claim in [
        "position `z` (m), declared 0.886023 m; its velocity is `zd`",
        "control `kc` (N/m), reference 18773.0 N/m",
        "parameter `mass` = 72.7 kg",
        "velocity `zd` of position `z` (m/s)",
        "`accel`**: the second derivative of a position in this phase",
    ] {
        assert!(out.contains(claim), "no `{claim}` in\n{out}");
    }
    insta::assert_snapshot!(out);
}

/// Labels and details of a completion at `p`.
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
        .map(|i| (i.label, i.detail.unwrap_or_default()))
        .collect()
}

fn labels(items: &[(String, String)]) -> Vec<&str> {
    items.iter().map(|(l, _)| l.as_str()).collect()
}

#[test]
fn completion_offers_declared_names_and_the_words_of_each_block() {
    let text = slip3d();
    let mut c = Client::start();
    let uri = uri("models/slip3d");
    // An expression of a phase, being typed: `accel z = ` on a new line of compression.
    let line = "        accel y = kc * (leg - length) / mass * (y - fy) / length\n";
    let edited = text.replacen(line, &format!("{line}        accel z = \n"), 1);
    let edited = edited.replacen(
        "        accel z = kc * (leg - length) / mass * height / length - gravity\n",
        "",
        1,
    );
    c.open(&uri, &edited);
    c.fast(&uri, 1);
    let p = find(&edited, "accel z = \n", 0, 10);
    let offered = complete(&mut c, &uri, p);
    let l = labels(&offered);
    for good in [
        "x", "xd", "z", "zd", "fx", "fy", "kc", "theta", "mass", "leg", "length", "radial", "sqrt",
        "ground",
    ] {
        assert!(l.contains(&good), "{good} missing: {offered:?}");
    }
    let detail = |name: &str| {
        offered
            .iter()
            .find(|(l, _)| l == name)
            .map(|(_, d)| d.clone())
            .unwrap_or_default()
    };
    assert_eq!(detail("zd"), "velocity, a speed (m/s)");
    assert_eq!(detail("z"), "position, a length (m)");
    assert_eq!(detail("kc"), "control, a stiffness (N/m)");
    assert_eq!(detail("mass"), "parameter, a mass (kg)");
    assert_eq!(detail("fx"), "discrete, a length (m)");
    // Every one of them is accepted by the checker there.
    for (label, _) in &offered {
        let written = if slipc::expr::Func2::by_name(label).is_some() {
            format!("{label}(1 m/s^2, 1 m/s^2)")
        } else if slipc::expr::Func1::by_name(label).is_some() {
            continue;
        } else {
            format!("0 * {label}")
        };
        let t = text.replacen(
            "* z / length - gravity",
            &format!("* z / length - gravity + 0 m/s^2 * ({written}) / ({written})"),
            1,
        );
        if let Err(d) = slipc::check::check_source(&t) {
            let names: Vec<&str> = ["E0201", "E0208"].to_vec();
            let refused: Vec<_> =
                d.0.iter()
                    .filter(|d| names.contains(&d.code.as_str()))
                    .collect();
            assert!(refused.is_empty(), "{label}: {refused:?}");
        }
    }

    // At the start of a line of a phase: the words a phase takes.
    let phase = text.replacen("    phase flight {\n", "    phase flight {\n        \n", 1);
    c.change(&uri, 2, &phase);
    c.fast(&uri, 2);
    let offered = complete(&mut c, &uri, find(&phase, "phase flight {\n", 0, 23));
    let mut l = labels(&offered);
    l.sort();
    assert_eq!(l, ["accel", "der", "margin"], "{offered:?}");

    // In an event: `set` and its settings.
    let event = text.replacen("    event bottom {\n", "    event bottom {\n        \n", 1);
    c.change(&uri, 3, &event);
    c.fast(&uri, 3);
    let offered = complete(&mut c, &uri, find(&event, "event bottom {\n", 0, 23));
    let mut l = labels(&offered);
    l.sort();
    assert_eq!(
        l,
        ["direction", "from", "guard", "set", "to"],
        "{offered:?}"
    );
    // After `from =`: the phases; after `direction =`: the directions; after `set `: states.
    let from = event.replacen("        \n", "        from = \n", 1);
    c.change(&uri, 4, &from);
    let offered = complete(&mut c, &uri, find(&from, "        from = \n", 0, 15));
    let mut l = labels(&offered);
    l.sort();
    assert_eq!(l, ["compression", "decompression", "flight"], "{offered:?}");
    let dir = event.replacen("        \n", "        direction = \n", 1);
    c.change(&uri, 5, &dir);
    let mut l: Vec<String> = complete(&mut c, &uri, find(&dir, "        direction = \n", 0, 20))
        .into_iter()
        .map(|(l, _)| l)
        .collect();
    l.sort();
    assert_eq!(l, ["down", "either", "up"]);
    let set = event.replacen("        \n", "        set \n", 1);
    c.change(&uri, 6, &set);
    let offered = complete(&mut c, &uri, find(&set, "        set \n", 0, 12));
    let l = labels(&offered);
    for good in ["z", "zd", "fx"] {
        assert!(l.contains(&good), "{good} missing: {offered:?}");
    }
    for bad in ["kc", "mass", "length", "sqrt"] {
        assert!(!l.contains(&bad), "{bad} offered: {offered:?}");
    }

    // At the start of a statement of the model: its words and fields, not the built-in
    // model's.
    let stmt = text.replacen(
        "    margin body_height = height\n",
        "    margin body_height = height\n    \n",
        1,
    );
    c.change(&uri, 7, &stmt);
    c.fast(&uri, 7);
    let offered = complete(&mut c, &uri, find(&stmt, "body_height = height\n", 0, 25));
    let l = labels(&offered);
    for good in [
        "parameter",
        "position",
        "state",
        "discrete",
        "control",
        "margin",
        "phase",
        "event",
        "section",
        "coordinates",
        "longest_phase",
        "let",
    ] {
        assert!(l.contains(&good), "{good} missing: {offered:?}");
    }
    for bad in ["accel", "der", "set", "mass", "spring"] {
        assert!(!l.contains(&bad), "{bad} offered: {offered:?}");
    }
    c.shutdown();
}

#[test]
fn semantic_tokens_of_words_and_declared_names() {
    let text = slip3d();
    let a = Analysis::new(text.clone());
    let toks = slipc_lsp::semantic::raw_tokens(&a);
    let types = slipc_lsp::semantic::TYPES;
    let names: Vec<&str> = types.iter().map(|t| t.as_str()).collect();
    let token = |needle: &str, nth: usize, shift: usize| {
        let at = offset(&text, needle, nth, shift);
        toks.iter()
            .find(|(s, _, _)| s.start == at)
            .map(|(s, k, m)| (text[s.clone()].to_string(), names[*k as usize], *m))
            .unwrap_or_else(|| panic!("no token at {needle} (+{shift})"))
    };
    let want = [
        (("parameter mass", 0, 0), ("parameter", "keyword", 0)),
        (("parameter mass", 0, 10), ("mass", "variable", 3)),
        (("position z", 0, 0), ("position", "keyword", 0)),
        (("position z", 0, 9), ("z", "variable", 1)),
        (("discrete fx", 0, 0), ("discrete", "keyword", 0)),
        (("control kc", 0, 8), ("kc", "parameter", 1)),
        (("margin body_height", 0, 0), ("margin", "keyword", 0)),
        (("margin body_height", 0, 7), ("body_height", "label", 1)),
        (("phase flight", 0, 0), ("phase", "keyword", 0)),
        (("phase flight", 0, 6), ("flight", "namespace", 1)),
        (("event touchdown", 0, 0), ("event", "keyword", 0)),
        (("event touchdown", 0, 6), ("touchdown", "event", 1)),
        (("section apex", 0, 0), ("section", "keyword", 0)),
        (("section apex", 0, 8), ("apex", "event", 1)),
        (("accel x", 0, 0), ("accel", "keyword", 0)),
        (("accel x", 0, 6), ("x", "variable", 0)),
        (("margin leg_length", 0, 0), ("margin", "keyword", 0)),
        (("margin leg_length", 0, 7), ("leg_length", "label", 1)),
        (("set fx", 0, 0), ("set", "keyword", 0)),
        (("from = flight", 0, 0), ("from", "property", 0)),
        (("from = flight", 0, 7), ("flight", "namespace", 0)),
        (("direction = down", 0, 12), ("down", "enumMember", 0)),
        (("kc * (leg", 0, 0), ("kc", "parameter", 0)),
        (("kc * (leg", 0, 6), ("leg", "variable", 2)),
        (("* zd", 0, 2), ("zd", "variable", 0)),
        (("coordinates", 0, 0), ("coordinates", "property", 0)),
    ];
    for ((needle, nth, shift), (word, ty, mods)) in want {
        let (w, t, m) = token(needle, nth, shift);
        assert_eq!(
            (w.as_str(), t, m),
            (word, ty, mods),
            "at {needle} (+{shift})"
        );
    }
    // The server sends them, and they are sorted and apart (its encoding is relative).
    let mut c = Client::start();
    let uri = uri("models/slip3d");
    c.open(&uri, &text);
    let r = c.request::<SemanticTokensFullRequest>(SemanticTokensParams {
        text_document: TextDocumentIdentifier::new(uri.clone()),
        work_done_progress_params: Default::default(),
        partial_result_params: Default::default(),
    });
    let Some(SemanticTokensResult::Tokens(t)) = r else {
        panic!("tokens, got {r:?}");
    };
    assert_eq!(t.data.len(), toks.len());
    c.shutdown();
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

/// The text after a rename at `p`, or the server's error message.
fn renamed(
    c: &mut Client,
    uri: &Url,
    text: &str,
    p: Position,
    new: &str,
) -> Result<String, String> {
    let params = RenameParams {
        text_document_position: lsp_types::TextDocumentPositionParams::new(
            TextDocumentIdentifier::new(uri.clone()),
            p,
        ),
        new_name: new.into(),
        work_done_progress_params: Default::default(),
    };
    let v = c
        .try_raw_request("textDocument/rename", serde_json::to_value(params).unwrap())
        .map_err(|e| e.message)?;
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

#[test]
fn definition_references_and_rename_of_declared_names() {
    let text = slip3d();
    let mut c = Client::start();
    let uri = uri("models/slip3d");
    c.open(&uri, &text);
    c.fast(&uri, 1);
    let z = find_code(&text, "position z", 0, 9);
    // A use, the target of an entry's word and a velocity all lead to the position.
    for (needle, shift) in [
        ("height = z", 9),
        ("accel z", 6),
        ("* zd", 2),
        ("set zd", 4),
        ("guard = zd", 8),
    ] {
        assert_eq!(
            definition(&mut c, &uri, find_code(&text, needle, 0, shift)),
            Some(z),
            "{needle}"
        );
    }
    let kc = find_code(&text, "control kc", 0, 8);
    assert_eq!(
        definition(&mut c, &uri, find_code(&text, "kc * (leg", 0, 0)),
        Some(kc)
    );
    let fx = find_code(&text, "discrete fx", 0, 9);
    assert_eq!(
        definition(&mut c, &uri, find_code(&text, "set fx", 0, 4)),
        Some(fx)
    );
    // An event's phases lead to their blocks.
    assert_eq!(
        definition(&mut c, &uri, find_code(&text, "to = compression", 0, 6)),
        Some(find_code(&text, "phase compression", 0, 6))
    );
    // References of `kc`: its statement, the compression phase's three equations, the E1
    // problem's synergy `kc[0] = kc[1] = kd[1] = kc*`, and the four of `e1_three`'s family
    // (`kc[0] - kc* = …`, `kc[1] - kc* = …`).
    let refs = c
        .request::<References>(ReferenceParams {
            text_document_position: lsp_types::TextDocumentPositionParams::new(
                TextDocumentIdentifier::new(uri.clone()),
                kc,
            ),
            work_done_progress_params: Default::default(),
            partial_result_params: Default::default(),
            context: ReferenceContext {
                include_declaration: true,
            },
        })
        .unwrap_or_default();
    assert_eq!(refs.len(), 11, "{refs:?}");

    // Renaming the position renames its velocity; the renamed model checks as before.
    let r = renamed(&mut c, &uri, &text, z, "h").expect("renamed");
    assert!(r.contains("position h = 0.8860227091 m"), "{r}");
    assert!(r.contains("accel h = -gravity"), "{r}");
    assert!(
        r.contains("guard = hd") && r.contains("set hd = 0 m/s"),
        "{r}"
    );
    assert!(r.contains("(y - fy) * yd + height * hd"), "{r}");
    assert!(r.contains("let height = h - ground"), "{r}");
    assert!(
        !r.contains("= zd") && !r.contains("set zd") && !r.contains("accel z"),
        "{r}"
    );
    slipc::check::check_source(&r).expect("the renamed model checks");
    // From a velocity: its new name keeps the `d`.
    let at_zd = find_code(&text, "guard = zd", 0, 8);
    let r = renamed(&mut c, &uri, &text, at_zd, "elevationd").expect("renamed");
    assert!(r.contains("position elevation = ") && r.contains("set elevationd = 0 m/s"));
    slipc::check::check_source(&r).expect("the renamed model checks");
    let e = renamed(&mut c, &uri, &text, at_zd, "vz").expect_err("refused");
    assert!(e.contains("velocity of position `z`"), "{e}");
    // Onto a name the model declares already: the checker refuses, so the rename is.
    let e = renamed(&mut c, &uri, &text, kc, "kd").expect_err("refused");
    assert!(e.contains("E0202"), "{e}");
    // A control renamed everywhere it is used.
    let r = renamed(&mut c, &uri, &text, kc, "k_compression").expect("renamed");
    assert_eq!(r.matches("k_compression").count(), 11);
    assert!(
        r.contains("k_compression[0] = k_compression[1] = kd[1] = k_compression*"),
        "{r}"
    );
    slipc::check::check_source(&r).expect("the renamed model checks");
    c.shutdown();
}

#[test]
fn the_outline_lists_phases_events_and_the_section() {
    let text = slip3d();
    let mut c = Client::start();
    let uri = uri("models/slip3d");
    c.open(&uri, &text);
    let Some(DocumentSymbolResponse::Nested(items)) =
        c.request::<DocumentSymbolRequest>(DocumentSymbolParams {
            text_document: TextDocumentIdentifier::new(uri.clone()),
            work_done_progress_params: Default::default(),
            partial_result_params: Default::default(),
        })
    else {
        panic!("nested symbols");
    };
    // The model, its gait and the two problems on it.
    assert_eq!(items.len(), 4);
    assert_eq!(items[0].detail.as_deref(), Some("declared model"));
    let children = items[0].children.clone().unwrap_or_default();
    let of = |word: &str| -> Vec<String> {
        children
            .iter()
            .filter(|s| s.detail.as_deref() == Some(word))
            .map(|s| s.name.clone())
            .collect()
    };
    assert_eq!(of("phase"), ["flight", "compression", "decompression"]);
    assert_eq!(of("event"), ["touchdown", "bottom", "liftoff"]);
    assert_eq!(of("section"), ["apex"]);
    assert_eq!(of("control"), ["theta", "phi", "kc", "kd"]);
    let phase = children
        .iter()
        .find(|s| s.name == "flight")
        .expect("flight");
    assert_eq!(phase.kind, lsp_types::SymbolKind::NAMESPACE);
    let event = children.iter().find(|s| s.name == "apex").expect("apex");
    assert_eq!(event.kind, lsp_types::SymbolKind::EVENT);
    c.shutdown();
}

#[test]
fn every_request_anywhere_in_slip3d_answers_without_panicking() {
    let text = slip3d();
    let a = Analysis::new(text.clone());
    let uri = uri("models/slip3d");
    let t = std::time::Instant::now();
    for at in (0..=text.len()).filter(|&i| text.is_char_boundary(i)) {
        let _ = features::hover_text(&a, None, at);
        let _ = features::definition(&a, &uri, at);
        let _ = features::references(&a, &uri, at, true);
        let _ = features::prepare_rename(&a, at);
    }
    // Completion re-checks the text it probes: every line's start, middle and end.
    let mut n = 0;
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        for at in [start, start + line.len() / 2, start + line.len() - 1] {
            if text.is_char_boundary(at) {
                let _ = features::completion(&a, at);
                n += 1;
            }
        }
        start += line.len();
    }
    assert!(n > 100);
    assert!(
        t.elapsed() < std::time::Duration::from_secs(60),
        "{:?}",
        t.elapsed()
    );
}

#[test]
fn a_built_in_model_is_offered_its_fields_and_the_words_not_the_declared_fields() {
    let text = std::fs::read_to_string(root().join("specs/e1.slip")).expect("e1");
    let edited = text.replacen("    leg = 0.97 m\n", "    leg = 0.97 m\n    \n", 1);
    let a = Analysis::new(edited.clone());
    let at = a
        .index
        .offset(&edited, find_code(&edited, "leg = 0.97 m\n", 0, 17));
    let offered: Vec<String> = features::completion(&a, at)
        .into_iter()
        .map(|i| i.label)
        .collect();
    for good in [
        "mass",
        "leg",
        "gravity",
        "spring",
        "let",
        "parameter",
        "phase",
    ] {
        assert!(offered.iter().any(|o| o == good), "{good}: {offered:?}");
    }
    for bad in ["coordinates", "longest_phase", "accel", "set"] {
        assert!(!offered.iter().any(|o| o == bad), "{bad}: {offered:?}");
    }
}
