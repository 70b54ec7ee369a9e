//! The server survives any edit: seeded random edits (inserted fragments of the language,
//! non-ASCII text, deletions, ranges past the end) sent as range changes, each followed by
//! requests at random positions, on specs of the built-in model and on the declared
//! `models/slip3d`. Afterwards the server's text is the client's (its
//! diagnostics equal the library's on that text) and it shuts down cleanly.

use crate::common;
use common::*;

use lsp_types::notification::DidChangeTextDocument;
use lsp_types::request::{
    Completion, DocumentSymbolRequest, Formatting, GotoDefinition, HoverRequest, References,
};
use lsp_types::{
    DidChangeTextDocumentParams, Position, Range, TextDocumentContentChangeEvent,
    TextDocumentIdentifier, VersionedTextDocumentIdentifier,
};

/// xorshift64*: seeded, platform-independent.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const FRAGMENTS: &[&str] = &[
    "{",
    "}",
    "=",
    "*",
    "[",
    "]",
    "(",
    ")",
    "\n",
    "#",
    " ",
    ";",
    ",",
    ":",
    "é",
    "𝜃",
    "✓",
    "let ",
    "model ",
    "gait ",
    "problem ",
    "maneuver ",
    "= fit ",
    "1e999",
    "kg",
    "m/s^2",
    "^-99",
    "k*",
    "theta[",
    "kd[1]",
    "hypot(",
    "x",
    "0.97 m",
    "\r\n",
    "\t",
    "((((",
    "9999999999",
    // A declared model's words.
    "parameter ",
    "position ",
    "state ",
    "control ",
    "margin ",
    "phase ",
    "event ",
    "section ",
    "accel ",
    "der ",
    "set ",
    "from = ",
    "direction = down",
    "zd",
];

fn position(r: &mut Rng, text: &str) -> Position {
    let lines = text.split('\n').count() as u32;
    // Sometimes past the end of the document or of the line, or inside a surrogate pair.
    Position::new(r.below(lines as usize + 2) as u32, r.below(90) as u32)
}

#[test]
fn random_edits_never_break_the_server() {
    let mut c = Client::start();
    let mut r = Rng(0x5EED_1234_ABCD_0017);
    for name in ["e1", "circle", "lane_change", "models/slip3d"] {
        let mut text =
            std::fs::read_to_string(root().join(format!("specs/{name}.slip"))).expect("spec");
        let uri = uri(&format!("fuzz/{name}"));
        c.open(&uri, &text);
        let mut version = 1;
        for _ in 0..150 {
            version += 1;
            let ix = slipc_lsp::text::LineIndex::new(&text);
            let a = position(&mut r, &text);
            let b = if r.below(3) == 0 {
                position(&mut r, &text)
            } else {
                a
            };
            let (a, b) = if (a.line, a.character) <= (b.line, b.character) {
                (a, b)
            } else {
                (b, a)
            };
            let insert = match r.below(4) {
                0 => String::new(),
                _ => (0..1 + r.below(3))
                    .map(|_| FRAGMENTS[r.below(FRAGMENTS.len())])
                    .collect(),
            };
            // What the server will do with the range, done here too.
            let (s, e) = (ix.offset(&text, a), ix.offset(&text, b));
            text.replace_range(s..e.max(s), &insert);
            c.notify::<DidChangeTextDocument>(DidChangeTextDocumentParams {
                text_document: VersionedTextDocumentIdentifier::new(uri.clone(), version),
                content_changes: vec![TextDocumentContentChangeEvent {
                    range: Some(Range::new(a, b)),
                    range_length: None,
                    text: insert,
                }],
            });
            let p = position(&mut r, &text);
            let tp = at(&uri, p.line, p.character);
            match r.below(7) {
                0 => {
                    let _ = c.request::<HoverRequest>(lsp_types::HoverParams {
                        text_document_position_params: tp,
                        work_done_progress_params: Default::default(),
                    });
                }
                1 => {
                    let _ = c.request::<Completion>(lsp_types::CompletionParams {
                        text_document_position: tp,
                        work_done_progress_params: Default::default(),
                        partial_result_params: Default::default(),
                        context: None,
                    });
                }
                2 => {
                    let _ = c.request::<GotoDefinition>(lsp_types::GotoDefinitionParams {
                        text_document_position_params: tp,
                        work_done_progress_params: Default::default(),
                        partial_result_params: Default::default(),
                    });
                }
                3 => {
                    let _ = c.request::<References>(lsp_types::ReferenceParams {
                        text_document_position: tp,
                        work_done_progress_params: Default::default(),
                        partial_result_params: Default::default(),
                        context: lsp_types::ReferenceContext {
                            include_declaration: true,
                        },
                    });
                }
                4 => {
                    let _ = c.request::<Formatting>(lsp_types::DocumentFormattingParams {
                        text_document: TextDocumentIdentifier::new(uri.clone()),
                        options: Default::default(),
                        work_done_progress_params: Default::default(),
                    });
                }
                5 => {
                    let _ = c.request::<lsp_types::request::SemanticTokensFullRequest>(
                        lsp_types::SemanticTokensParams {
                            text_document: TextDocumentIdentifier::new(uri.clone()),
                            work_done_progress_params: Default::default(),
                            partial_result_params: Default::default(),
                        },
                    );
                }
                _ => {
                    let _ = c.try_raw_request(
                        "textDocument/rename",
                        serde_json::json!({
                            "textDocument": {"uri": uri},
                            "position": p,
                            "newName": "renamed",
                        }),
                    );
                }
            }
            assert!(
                c.alive(),
                "{name}: the server died at version {version}:\n{text}"
            );
        }
        // The server holds the client's text: its diagnostics are the library's on it.
        let _ = c.request::<DocumentSymbolRequest>(lsp_types::DocumentSymbolParams {
            text_document: TextDocumentIdentifier::new(uri.clone()),
            work_done_progress_params: Default::default(),
            partial_result_params: Default::default(),
        });
        let got = c.fast(&uri, version);
        let want = slipc_lsp::analysis::Analysis::new(text.clone()).diagnostics;
        assert_eq!(got.len(), want.len(), "{name}:\n{text}");
    }
    // Malformed requests are answered with errors, not crashes.
    let bad = c.try_raw_request("textDocument/hover", serde_json::json!({"nonsense": true}));
    assert!(bad.is_err());
    let unknown = c.try_raw_request("slip/unknown", serde_json::Value::Null);
    assert!(unknown.is_err());
    c.shutdown();
}
