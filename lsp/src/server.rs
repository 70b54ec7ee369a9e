//! The protocol loop: documents in memory, full-document sync, the fast pass after a short
//! debounce, the slow pass handed to the worker, and one handler per request.
//!
//! Owns the documents and their generations, and the order of events: a change bumps the
//! generation (which cancels the slow pass in flight), the fast pass runs once the edits
//! pause for [`DEBOUNCE`] (or at once when a request needs it), its diagnostics are
//! published, then the slow pass's are added when they arrive for the same generation. It
//! must not compute answers: `features` does, from the library.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use crossbeam_channel::select;
use lsp_server::{Connection, ExtractError, Message, Notification, Request, RequestId, Response};
use lsp_types::notification::{
    DidChangeTextDocument, DidCloseTextDocument, DidOpenTextDocument, Notification as _,
    PublishDiagnostics,
};
use lsp_types::request::{
    CodeLensRefresh, CodeLensRequest, Completion, DocumentSymbolRequest, Formatting,
    GotoDefinition, HoverRequest, PrepareRenameRequest, References, Rename, Request as _,
    SemanticTokensFullRequest,
};
use lsp_types::{
    CodeLensOptions, CompletionOptions, GotoDefinitionResponse, HoverProviderCapability,
    InitializeResult, OneOf, PrepareRenameResponse, RenameOptions, ServerCapabilities, ServerInfo,
    TextDocumentContentChangeEvent, TextDocumentSyncCapability, TextDocumentSyncKind, Url,
};

use crate::analysis::Analysis;
use crate::features;
use crate::slow::{Done, Job, SlowReport, Worker};
use crate::text::LineIndex;

/// How long edits must pause before the fast pass runs.
pub const DEBOUNCE: Duration = Duration::from_millis(15);

/// What can stop the server.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    #[error("protocol: {0}")]
    Protocol(#[from] lsp_server::ProtocolError),
    #[error("the client's connection is closed")]
    Disconnected,
    #[error("cannot start the worker thread: {0}")]
    Thread(std::io::Error),
    #[error("stdio: {0}")]
    Io(#[from] std::io::Error),
    #[error("`exit` without `shutdown` first: exit status 1, as the protocol says")]
    ExitWithoutShutdown,
    #[error("initialize: {0}")]
    Json(#[from] serde_json::Error),
}

/// The capabilities this server offers.
pub fn capabilities() -> ServerCapabilities {
    ServerCapabilities {
        text_document_sync: Some(TextDocumentSyncCapability::Kind(TextDocumentSyncKind::FULL)),
        hover_provider: Some(HoverProviderCapability::Simple(true)),
        definition_provider: Some(OneOf::Left(true)),
        references_provider: Some(OneOf::Left(true)),
        completion_provider: Some(CompletionOptions {
            trigger_characters: Some(vec!["=".into()]),
            ..Default::default()
        }),
        document_formatting_provider: Some(OneOf::Left(true)),
        document_symbol_provider: Some(OneOf::Left(true)),
        rename_provider: Some(OneOf::Right(RenameOptions {
            prepare_provider: Some(true),
            work_done_progress_options: Default::default(),
        })),
        code_lens_provider: Some(CodeLensOptions {
            resolve_provider: Some(false),
        }),
        semantic_tokens_provider: Some(
            lsp_types::SemanticTokensServerCapabilities::SemanticTokensOptions(
                lsp_types::SemanticTokensOptions {
                    legend: crate::semantic::legend(),
                    full: Some(lsp_types::SemanticTokensFullOptions::Bool(true)),
                    range: None,
                    work_done_progress_options: Default::default(),
                },
            ),
        ),
        ..Default::default()
    }
}

struct Doc {
    version: i32,
    text: String,
    /// The fast pass of `text`, or `None` while an edit waits for its debounce.
    analysis: Option<Analysis>,
    generation: u64,
    newest: Arc<AtomicU64>,
    slow: Option<SlowReport>,
    /// Whether the slow pass of this generation is queued or running (its lenses say
    /// "pending" only then).
    slow_running: bool,
    due: Option<Instant>,
}

/// Run the server on `conn` until the client says `exit` (or goes away).
pub fn serve(conn: &Connection) -> Result<(), ServerError> {
    let (id, params) = conn.initialize_start()?;
    // A client that can refresh code lenses is asked to when the slow pass has news.
    let refresh_lenses = serde_json::from_value::<lsp_types::InitializeParams>(params)
        .ok()
        .and_then(|p| p.capabilities.workspace?.code_lens?.refresh_support)
        .unwrap_or(false);
    let result = InitializeResult {
        capabilities: capabilities(),
        server_info: Some(ServerInfo {
            name: "slipc-lsp".into(),
            version: Some(env!("CARGO_PKG_VERSION").into()),
        }),
    };
    conn.initialize_finish(id, serde_json::to_value(result)?)?;
    let worker = Worker::start().map_err(ServerError::Thread)?;
    let mut s = Server {
        conn,
        docs: HashMap::new(),
        worker: &worker,
        refresh_lenses,
        requests_sent: 0,
    };
    let outcome = s.run();
    for d in s.docs.values() {
        d.newest.fetch_add(1, Ordering::AcqRel);
    }
    drop(s);
    worker.stop();
    outcome
}

struct Server<'c> {
    conn: &'c Connection,
    docs: HashMap<Url, Doc>,
    worker: &'c Worker,
    refresh_lenses: bool,
    /// Requests this server sent the client (their answers are not needed).
    requests_sent: u64,
}

impl Server<'_> {
    fn run(&mut self) -> Result<(), ServerError> {
        // The server's lifetime: ends on `exit` or when the client's side closes.
        loop {
            let wait = self
                .docs
                .values()
                .filter_map(|d| d.due)
                .min()
                .map_or(Duration::from_secs(3600), |due| {
                    due.saturating_duration_since(Instant::now())
                });
            select! {
                recv(self.conn.receiver) -> msg => {
                    let Ok(msg) = msg else { return Ok(()) };
                    if self.message(msg)? {
                        return Ok(());
                    }
                }
                recv(self.worker.done) -> done => {
                    if let Ok(done) = done {
                        self.slow_done(done)?;
                    }
                }
                default(wait) => {}
            }
            let now = Instant::now();
            let due: Vec<Url> = self
                .docs
                .iter()
                .filter(|(_, d)| d.due.is_some_and(|t| t <= now))
                .map(|(u, _)| u.clone())
                .collect();
            for uri in due {
                self.fast_pass(&uri)?;
            }
        }
    }

    /// Handle one message; `true` when the server should stop.
    fn message(&mut self, msg: Message) -> Result<bool, ServerError> {
        match msg {
            Message::Request(req) => {
                if self.conn.handle_shutdown(&req)? {
                    return Ok(true);
                }
                let resp = self.request(req)?;
                self.send(Message::Response(resp))?;
            }
            Message::Notification(n) => {
                // `handle_shutdown` reads the `exit` that follows `shutdown`; one that comes
                // alone is the client's error, exit status 1.
                if n.method == "exit" {
                    return Err(ServerError::ExitWithoutShutdown);
                }
                self.notification(n)?;
            }
            Message::Response(_) => {}
        }
        Ok(false)
    }

    fn send(&self, m: Message) -> Result<(), ServerError> {
        self.conn
            .sender
            .send(m)
            .map_err(|_| ServerError::Disconnected)
    }

    fn notification(&mut self, n: Notification) -> Result<(), ServerError> {
        match n.method.as_str() {
            DidOpenTextDocument::METHOD => {
                let Ok(p) =
                    n.extract::<lsp_types::DidOpenTextDocumentParams>(DidOpenTextDocument::METHOD)
                else {
                    return Ok(());
                };
                let d = p.text_document;
                self.docs.insert(
                    d.uri.clone(),
                    Doc {
                        version: d.version,
                        text: d.text,
                        analysis: None,
                        generation: 0,
                        newest: Arc::new(AtomicU64::new(0)),
                        slow: None,
                        slow_running: false,
                        due: None,
                    },
                );
                self.fast_pass(&d.uri)?;
            }
            DidChangeTextDocument::METHOD => {
                let Ok(p) = n.extract::<lsp_types::DidChangeTextDocumentParams>(
                    DidChangeTextDocument::METHOD,
                ) else {
                    return Ok(());
                };
                let Some(doc) = self.docs.get_mut(&p.text_document.uri) else {
                    return Ok(());
                };
                for c in p.content_changes {
                    apply(&mut doc.text, c);
                }
                doc.version = p.text_document.version;
                doc.generation += 1;
                // Cancels the slow pass of the previous text.
                doc.newest.store(doc.generation, Ordering::Release);
                doc.analysis = None;
                doc.slow = None;
                doc.slow_running = false;
                doc.due = Some(Instant::now() + DEBOUNCE);
            }
            DidCloseTextDocument::METHOD => {
                let Ok(p) = n
                    .extract::<lsp_types::DidCloseTextDocumentParams>(DidCloseTextDocument::METHOD)
                else {
                    return Ok(());
                };
                if let Some(d) = self.docs.remove(&p.text_document.uri) {
                    d.newest.fetch_add(1, Ordering::AcqRel);
                    self.publish(&p.text_document.uri, Vec::new(), None)?;
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// Analyse a document now, publish its diagnostics and queue its slow pass.
    fn fast_pass(&mut self, uri: &Url) -> Result<(), ServerError> {
        let Some(doc) = self.docs.get_mut(uri) else {
            return Ok(());
        };
        doc.due = None;
        let analysis = Analysis::new(doc.text.clone());
        let diags = features::diagnostics(&analysis, None);
        let specs = analysis.slow_specs();
        // The worker outlives every document; a send fails only once it has stopped.
        doc.slow_running = !specs.is_empty()
            && self
                .worker
                .jobs
                .send(Job {
                    uri: uri.clone(),
                    generation: doc.generation,
                    newest: doc.newest.clone(),
                    specs,
                })
                .is_ok();
        doc.analysis = Some(analysis);
        let version = doc.version;
        self.publish(uri, diags, Some(version))
    }

    fn slow_done(&mut self, done: Done) -> Result<(), ServerError> {
        let Some(doc) = self.docs.get_mut(&done.uri) else {
            return Ok(());
        };
        if doc.generation != done.generation {
            return Ok(());
        }
        doc.slow = Some(done.report);
        doc.slow_running = false;
        let Some(a) = &doc.analysis else {
            return Ok(());
        };
        let diags = features::diagnostics(a, doc.slow.as_ref());
        let version = doc.version;
        self.publish(&done.uri, diags, Some(version))?;
        if self.refresh_lenses {
            self.requests_sent += 1;
            let id = RequestId::from(format!("slipc-lsp/{}", self.requests_sent));
            self.send(Message::Request(Request::new(
                id,
                CodeLensRefresh::METHOD.into(),
                serde_json::Value::Null,
            )))?;
        }
        Ok(())
    }

    fn publish(
        &self,
        uri: &Url,
        diagnostics: Vec<lsp_types::Diagnostic>,
        version: Option<i32>,
    ) -> Result<(), ServerError> {
        let params = lsp_types::PublishDiagnosticsParams {
            uri: uri.clone(),
            diagnostics,
            version,
        };
        self.send(Message::Notification(Notification::new(
            PublishDiagnostics::METHOD.into(),
            params,
        )))
    }

    /// The analysis of a document, running a pending fast pass first.
    fn analysed(
        &mut self,
        uri: &Url,
    ) -> Result<Option<(&Analysis, Option<&SlowReport>)>, ServerError> {
        if self.docs.get(uri).is_some_and(|d| d.analysis.is_none()) {
            self.fast_pass(uri)?;
        }
        Ok(self
            .docs
            .get(uri)
            .and_then(|d| d.analysis.as_ref().map(|a| (a, d.slow.as_ref()))))
    }

    /// Whether a document's slow pass is queued or running now.
    fn slow_running(&self, uri: &Url) -> bool {
        self.docs.get(uri).is_some_and(|d| d.slow_running)
    }

    fn request(&mut self, req: Request) -> Result<Response, ServerError> {
        let id = req.id.clone();
        let method = req.method.clone();
        macro_rules! params {
            ($r:ty) => {
                match req.extract::<<$r as lsp_types::request::Request>::Params>(
                    <$r as lsp_types::request::Request>::METHOD,
                ) {
                    Ok((_, p)) => p,
                    Err(ExtractError::JsonError { error, .. }) => {
                        return Ok(invalid(id, error.to_string()));
                    }
                    Err(ExtractError::MethodMismatch(_)) => return Ok(not_found(id, &method)),
                }
            };
        }
        let value = match method.as_str() {
            HoverRequest::METHOD => {
                let p = params!(HoverRequest);
                let tp = p.text_document_position_params;
                self.with(&tp.text_document.uri, |a, slow| {
                    features::hover(a, slow, features::offset(a, tp.position))
                })?
            }
            GotoDefinition::METHOD => {
                let p = params!(GotoDefinition);
                let tp = p.text_document_position_params;
                let uri = tp.text_document.uri.clone();
                self.with(&uri, |a, _| {
                    features::definition(a, &uri, features::offset(a, tp.position))
                        .map(GotoDefinitionResponse::Scalar)
                })?
            }
            References::METHOD => {
                let p = params!(References);
                let tp = p.text_document_position;
                let uri = tp.text_document.uri.clone();
                self.with(&uri, |a, _| {
                    Some(features::references(
                        a,
                        &uri,
                        features::offset(a, tp.position),
                        p.context.include_declaration,
                    ))
                })?
            }
            Completion::METHOD => {
                let p = params!(Completion);
                let tp = p.text_document_position;
                self.with(&tp.text_document.uri, |a, _| {
                    Some(features::completion(a, features::offset(a, tp.position)))
                })?
            }
            Formatting::METHOD => {
                let p = params!(Formatting);
                self.with(&p.text_document.uri, |a, _| features::formatting(a))?
            }
            DocumentSymbolRequest::METHOD => {
                let p = params!(DocumentSymbolRequest);
                self.with(&p.text_document.uri, |a, _| {
                    Some(lsp_types::DocumentSymbolResponse::Nested(
                        features::document_symbols(a),
                    ))
                })?
            }
            CodeLensRequest::METHOD => {
                let p = params!(CodeLensRequest);
                // The slow pass's news may be waiting in the worker's channel: take it first,
                // so that a request after the pass ends gets the final text.
                while let Ok(done) = self.worker.done.try_recv() {
                    self.slow_done(done)?;
                }
                let uri = p.text_document.uri;
                self.analysed(&uri)?;
                let running = self.slow_running(&uri);
                self.with(&uri, |a, slow| {
                    Some(features::code_lenses(a, slow, running))
                })?
            }
            SemanticTokensFullRequest::METHOD => {
                let p = params!(SemanticTokensFullRequest);
                self.with(&p.text_document.uri, |a, _| {
                    Some(lsp_types::SemanticTokensResult::Tokens(
                        lsp_types::SemanticTokens {
                            result_id: None,
                            data: crate::semantic::tokens(a),
                        },
                    ))
                })?
            }
            PrepareRenameRequest::METHOD => {
                let p = params!(PrepareRenameRequest);
                self.with(&p.text_document.uri, |a, _| {
                    features::prepare_rename(a, features::offset(a, p.position))
                        .map(PrepareRenameResponse::Range)
                })?
            }
            Rename::METHOD => {
                let p = params!(Rename);
                let tp = p.text_document_position;
                let uri = tp.text_document.uri.clone();
                let Some((a, _)) = self.analysed(&uri)? else {
                    return Ok(Response::new_ok(id, serde_json::Value::Null));
                };
                return Ok(
                    match features::rename(a, &uri, features::offset(a, tp.position), &p.new_name) {
                        Ok(edit) => Response::new_ok(id, edit),
                        Err(e) => Response::new_err(
                            id,
                            lsp_server::ErrorCode::InvalidParams as i32,
                            e.to_string(),
                        ),
                    },
                );
            }
            _ => return Ok(not_found(id, &method)),
        };
        Ok(Response::new_ok(id, value))
    }

    /// Answer from a document's analysis: JSON `null` for an unknown document or no answer.
    fn with<T: serde::Serialize>(
        &mut self,
        uri: &Url,
        f: impl FnOnce(&Analysis, Option<&SlowReport>) -> Option<T>,
    ) -> Result<serde_json::Value, ServerError> {
        let answer = self.analysed(uri)?.and_then(|(a, slow)| f(a, slow));
        Ok(serde_json::to_value(answer).unwrap_or(serde_json::Value::Null))
    }
}

fn invalid(id: RequestId, why: String) -> Response {
    Response::new_err(id, lsp_server::ErrorCode::InvalidParams as i32, why)
}

fn not_found(id: RequestId, method: &str) -> Response {
    Response::new_err(
        id,
        lsp_server::ErrorCode::MethodNotFound as i32,
        format!("slipc-lsp does not handle `{method}`"),
    )
}

/// Apply one change: the whole text (full sync), or a range edit from a client that sends
/// them anyway (ranges clamped to the text).
fn apply(text: &mut String, c: TextDocumentContentChangeEvent) {
    match c.range {
        None => *text = c.text,
        Some(r) => {
            let ix = LineIndex::new(text);
            let start = ix.offset(text, r.start);
            let end = ix.offset(text, r.end).max(start);
            text.replace_range(start..end, &c.text);
        }
    }
}
