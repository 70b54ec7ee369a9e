//! `slipc lsp` hands over to the `slipc-lsp` binary: it passes arguments and stdio on, and
//! without a server it exits 2 naming the install command.

use crate::common;

fn slipc_lsp(server: &str, args: &[&str]) -> (i32, String, String) {
    let mut all = vec!["lsp"];
    all.extend_from_slice(args);
    common::slipc_env(&all, &[("SLIPC_LSP", server)])
}

#[test]
fn a_missing_server_exits_2_with_the_install_command() {
    let (status, _, err) = slipc_lsp("/nonexistent/slipc-lsp", &[]);
    assert_eq!(status, 2, "{err}");
    assert!(err.contains("cargo install --path lsp"), "{err}");
}

#[cfg(unix)]
#[test]
fn the_server_gets_the_arguments_and_the_terminal() {
    // `echo` stands in for the server: what it prints is what the server was given.
    let echo = ["/bin/echo", "/usr/bin/echo"]
        .into_iter()
        .find(|p| std::path::Path::new(p).is_file())
        .expect("echo exists on Unix");
    let (status, out, err) = slipc_lsp(echo, &["--stdio"]);
    assert_eq!(status, 0, "{err}");
    assert_eq!(out.trim(), "--stdio");
}
