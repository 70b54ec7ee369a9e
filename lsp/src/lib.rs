//! slipc-lsp: the Language Server Protocol server for `.slip` specs (`slipc lsp`), a thin
//! shell over the slipc library: the same parser, checker, formatter, gait stage and
//! conditions `slipc check` uses, turned into diagnostics, hovers, navigation, completion,
//! formatting and code lenses (docs/editor.md).
//!
//! Modules: [`text`] (byte offsets ↔ UTF-16 positions), [`analysis`] (the fast pass, with the
//! checker's symbol table), [`docs`] (the prose of hovers), [`features`] (one function per
//! request), [`semantic`] (highlighting from the tree), [`slow`] (the cancellable
//! gait-and-conditions pass on a worker thread), [`server`] (the protocol loop), [`transport`]
//! (stdio framing that survives malformed frames). It must not grow a second implementation
//! of anything the library does: what a name means, where it is valid and what a rename may
//! write are the checker's (`slipc::check::symbols`).

pub mod analysis;
pub mod docs;
pub mod features;
pub mod semantic;
pub mod server;
pub mod slow;
pub mod text;
pub mod transport;

pub use server::{ServerError, capabilities, serve};

/// Serve over stdin and stdout until the client exits (framing: [`transport`]).
pub fn run_stdio() -> Result<(), ServerError> {
    let (conn, io) = transport::stdio().map_err(ServerError::Thread)?;
    serve(&conn)?;
    drop(conn);
    io.join()?;
    Ok(())
}
