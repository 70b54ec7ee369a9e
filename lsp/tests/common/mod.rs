//! An in-process LSP client for the tests: the server runs on a thread over
//! `Connection::memory()`, the client sends requests and notifications and collects what
//! the server publishes.

#![allow(dead_code)]

use std::collections::VecDeque;
use std::path::PathBuf;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use lsp_server::{Connection, Message, Notification, Request, RequestId};
use lsp_types::notification::Notification as _;
use lsp_types::{
    Diagnostic, Position, PublishDiagnosticsParams, TextDocumentIdentifier, TextDocumentItem,
    TextDocumentPositionParams, Url, VersionedTextDocumentIdentifier,
};
use slipc_lsp::ServerError;

/// How long the tests wait for anything (far above what any answer takes).
pub const PATIENCE: Duration = Duration::from_secs(60);

pub struct Client {
    conn: Connection,
    server: Option<JoinHandle<Result<(), ServerError>>>,
    next_id: i32,
    /// Notifications received while waiting for something else, oldest first.
    pub inbox: VecDeque<Notification>,
    /// Requests the server sent the client.
    pub requests: Vec<Request>,
}

impl Client {
    pub fn start() -> Self {
        Self::start_with(lsp_types::InitializeParams::default())
    }

    pub fn start_with(init: lsp_types::InitializeParams) -> Self {
        let (server, conn) = Connection::memory();
        let handle = std::thread::spawn(move || slipc_lsp::serve(&server));
        let mut c = Client {
            conn,
            server: Some(handle),
            next_id: 0,
            inbox: VecDeque::new(),
            requests: Vec::new(),
        };
        let caps: lsp_types::InitializeResult = serde_json::from_value(
            c.raw_request("initialize", serde_json::to_value(init).unwrap()),
        )
        .expect("an InitializeResult");
        assert!(caps.capabilities.hover_provider.is_some());
        c.notify::<lsp_types::notification::Initialized>(lsp_types::InitializedParams {});
        c
    }

    pub fn notify<N: lsp_types::notification::Notification>(&self, params: N::Params) {
        self.conn
            .sender
            .send(Message::Notification(Notification::new(
                N::METHOD.into(),
                params,
            )))
            .expect("the server is listening");
    }

    fn raw_request(&mut self, method: &str, params: serde_json::Value) -> serde_json::Value {
        match self.try_raw_request(method, params) {
            Ok(v) => v,
            Err(e) => panic!("{method} failed: {e:?}"),
        }
    }

    pub fn try_raw_request(
        &mut self,
        method: &str,
        params: serde_json::Value,
    ) -> Result<serde_json::Value, lsp_server::ResponseError> {
        self.next_id += 1;
        let id = RequestId::from(self.next_id);
        self.conn
            .sender
            .send(Message::Request(Request::new(
                id.clone(),
                method.into(),
                params,
            )))
            .expect("the server is listening");
        let deadline = Instant::now() + PATIENCE;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.conn.receiver.recv_timeout(left) {
                Ok(Message::Response(r)) if r.id == id => {
                    return match r.error {
                        Some(e) => Err(e),
                        None => Ok(r.result.unwrap_or(serde_json::Value::Null)),
                    };
                }
                Ok(Message::Notification(n)) => self.inbox.push_back(n),
                Ok(Message::Request(r)) => self.requests.push(r),
                Ok(_) => {}
                Err(e) => panic!("no answer to {method}: {e}"),
            }
        }
    }

    pub fn request<R: lsp_types::request::Request>(&mut self, params: R::Params) -> R::Result {
        let v = self.raw_request(R::METHOD, serde_json::to_value(params).unwrap());
        serde_json::from_value(v).expect("a well-formed result")
    }

    pub fn open(&self, uri: &Url, text: &str) {
        self.notify::<lsp_types::notification::DidOpenTextDocument>(
            lsp_types::DidOpenTextDocumentParams {
                text_document: TextDocumentItem::new(uri.clone(), "slip".into(), 1, text.into()),
            },
        );
    }

    pub fn change(&self, uri: &Url, version: i32, text: &str) {
        self.notify::<lsp_types::notification::DidChangeTextDocument>(
            lsp_types::DidChangeTextDocumentParams {
                text_document: VersionedTextDocumentIdentifier::new(uri.clone(), version),
                content_changes: vec![lsp_types::TextDocumentContentChangeEvent {
                    range: None,
                    range_length: None,
                    text: text.into(),
                }],
            },
        );
    }

    /// The next publishDiagnostics for `uri` matching `want`, waiting at most `PATIENCE`.
    pub fn published(
        &mut self,
        uri: &Url,
        want: impl Fn(&PublishDiagnosticsParams) -> bool,
    ) -> PublishDiagnosticsParams {
        let deadline = Instant::now() + PATIENCE;
        loop {
            while let Some(n) = self.inbox.pop_front() {
                if n.method == lsp_types::notification::PublishDiagnostics::METHOD {
                    let p: PublishDiagnosticsParams =
                        serde_json::from_value(n.params).expect("publishDiagnostics params");
                    if &p.uri == uri && want(&p) {
                        return p;
                    }
                }
            }
            let left = deadline.saturating_duration_since(Instant::now());
            match self.conn.receiver.recv_timeout(left) {
                Ok(Message::Notification(n)) => self.inbox.push_back(n),
                Ok(Message::Request(r)) => self.requests.push(r),
                Ok(_) => {}
                Err(e) => panic!("no diagnostics for {uri}: {e}"),
            }
        }
    }

    /// The fast pass's diagnostics of `version`.
    pub fn fast(&mut self, uri: &Url, version: i32) -> Vec<Diagnostic> {
        self.published(uri, |p| p.version == Some(version))
            .diagnostics
    }

    /// The diagnostics of `version` once the slow pass has added its findings.
    pub fn slow(&mut self, uri: &Url, version: i32) -> Vec<Diagnostic> {
        self.published(uri, |p| {
            p.version == Some(version) && p.diagnostics.iter().any(is_slow)
        })
        .diagnostics
    }

    pub fn shutdown(mut self) {
        let _: () = self.request::<lsp_types::request::Shutdown>(());
        self.notify::<lsp_types::notification::Exit>(());
        let handle = self.server.take().expect("started");
        handle
            .join()
            .expect("the server thread did not panic")
            .expect("the server stopped cleanly");
    }

    /// Whether the server thread is still running.
    pub fn alive(&self) -> bool {
        self.server.as_ref().is_some_and(|h| !h.is_finished())
    }
}

pub fn is_slow(d: &Diagnostic) -> bool {
    d.source.as_deref() == Some("slipc check")
}

pub fn at(uri: &Url, line: u32, character: u32) -> TextDocumentPositionParams {
    TextDocumentPositionParams::new(
        TextDocumentIdentifier::new(uri.clone()),
        Position::new(line, character),
    )
}

/// The position of the `nth` occurrence of `needle` in `text` (+ `shift` characters), in
/// UTF-16 units.
pub fn find(text: &str, needle: &str, nth: usize, shift: usize) -> Position {
    let (byte, _) = text
        .match_indices(needle)
        .nth(nth)
        .unwrap_or_else(|| panic!("`{needle}` #{nth} not in the text"));
    let byte = byte + shift;
    let line_start = text[..byte].rfind('\n').map_or(0, |i| i + 1);
    let line = text[..byte].matches('\n').count();
    let col: usize = text[line_start..byte].chars().map(char::len_utf16).sum();
    Position::new(line as u32, col as u32)
}

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every `*.slip` file of a folder of the repository, sorted: (name, bytes).
pub fn slip_files(dir: &str) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(root().join(dir))
        .expect("the folder exists")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "slip"))
        .map(|p| {
            let name = p.file_stem().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).expect("readable"))
        })
        .collect();
    out.sort();
    out
}

pub fn uri(name: &str) -> Url {
    Url::parse(&format!("file:///specs/{name}.slip")).expect("a valid URI")
}

/// Like [`find`], counting only occurrences outside comments.
pub fn find_code(text: &str, needle: &str, nth: usize, shift: usize) -> Position {
    let byte = text
        .match_indices(needle)
        .map(|(i, _)| i)
        .filter(|&i| {
            let line_start = text[..i].rfind('\n').map_or(0, |s| s + 1);
            !text[line_start..i].contains('#')
        })
        .nth(nth)
        .unwrap_or_else(|| panic!("`{needle}` #{nth} not in the code"));
    let k = text[..byte].matches(needle).count();
    find(text, needle, k, shift)
}
