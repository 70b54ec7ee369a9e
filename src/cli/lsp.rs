//! `slipc lsp`: hands the process over to the language server, the separate `slipc-lsp`
//! binary of the workspace member `lsp/` (docs/editor.md), so that the core crate carries no
//! LSP dependency.
//!
//! Owns only finding that binary: `$SLIPC_LSP` if set, else `slipc-lsp` beside this
//! executable, else on `PATH`. It must not speak the protocol itself. A missing server is a
//! usage failure (exit 2) that names the install command.

use std::path::PathBuf;
use std::process::Command;

use clap::Args;

use super::output::Failure;

/// The command that installs the server.
pub const INSTALL: &str = "cargo install --path lsp";

#[derive(Debug, Args)]
pub struct LspArgs {
    /// Arguments for the server, passed on unchanged (editors add `--stdio`; the server
    /// always speaks over stdio).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<String>,
}

/// Run the server with inherited stdio; returns its exit status (never on Unix, where the
/// server replaces this process).
pub fn run(a: &LspArgs) -> Result<i32, Failure> {
    let server = find().map_err(|why| {
        Failure::argument(format!(
            "the language server `slipc-lsp` is not installed ({why}); install it with `{INSTALL}` \
             from the slipc repository, so that it lies beside `slipc` or on PATH"
        ))
    })?;
    let mut cmd = Command::new(&server);
    cmd.args(&a.args);
    let failed =
        |e: std::io::Error| Failure::argument(format!("cannot start {}: {e}", server.display()));
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        // `exec` returns only when it failed.
        Err(failed(cmd.exec()))
    }
    #[cfg(not(unix))]
    {
        let status = cmd.status().map_err(failed)?;
        Ok(status.code().unwrap_or(2))
    }
}

fn find() -> Result<PathBuf, String> {
    let name = format!("slipc-lsp{}", std::env::consts::EXE_SUFFIX);
    if let Some(p) = std::env::var_os("SLIPC_LSP") {
        let p = PathBuf::from(p);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(format!("SLIPC_LSP={} is not a file", p.display()))
        };
    }
    if let Some(beside) = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(|dir| dir.join(&name)))
        .filter(|p| p.is_file())
    {
        return Ok(beside);
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .map(|dir| dir.join(&name))
        .find(|p| p.is_file())
        .ok_or_else(|| "not beside slipc, not on PATH".to_string())
}
