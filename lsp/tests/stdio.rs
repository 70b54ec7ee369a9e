//! The `slipc-lsp` binary over real stdio, as an editor starts it: Content-Length framed
//! JSON-RPC in, diagnostics out, exit status 0 after shutdown and exit.

use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};

use serde_json::{Value, json};

fn frame(v: &Value) -> Vec<u8> {
    let body = v.to_string();
    format!("Content-Length: {}\r\n\r\n{body}", body.len()).into_bytes()
}

fn read_message(r: &mut impl BufRead) -> Value {
    let mut len = 0;
    // Headers end at an empty line; an editor's server sends one or two headers.
    for _ in 0..8 {
        let mut line = String::new();
        r.read_line(&mut line).expect("a header line");
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some(n) = line.strip_prefix("Content-Length: ") {
            len = n.parse().expect("a length");
        }
    }
    let mut body = vec![0; len];
    r.read_exact(&mut body).expect("the body");
    serde_json::from_slice(&body).expect("JSON")
}

#[test]
fn the_binary_speaks_lsp_over_stdio() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_slipc-lsp"))
        .arg("--stdio")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("the server starts");
    let mut input = child.stdin.take().expect("stdin");
    let mut output = BufReader::new(child.stdout.take().expect("stdout"));
    input
        .write_all(&frame(
            &json!({"jsonrpc": "2.0", "id": 1, "method": "initialize",
            "params": {"capabilities": {}}}),
        ))
        .unwrap();
    let init = read_message(&mut output);
    assert_eq!(init["result"]["serverInfo"]["name"], "slipc-lsp");
    let text = "model m {\n    mass = 0.97 m\n}\n";
    for m in [
        json!({"jsonrpc": "2.0", "method": "initialized", "params": {}}),
        json!({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {"textDocument":
            {"uri": "file:///m.slip", "languageId": "slip", "version": 1, "text": text}}}),
    ] {
        input.write_all(&frame(&m)).unwrap();
    }
    let diags = read_message(&mut output);
    assert_eq!(diags["method"], "textDocument/publishDiagnostics");
    let codes: Vec<&str> = diags["params"]["diagnostics"]
        .as_array()
        .expect("diagnostics")
        .iter()
        .filter_map(|d| d["code"].as_str())
        .collect();
    assert!(codes.contains(&"E0301"), "{diags}");
    input
        .write_all(&frame(
            &json!({"jsonrpc": "2.0", "id": 2, "method": "shutdown"}),
        ))
        .unwrap();
    let bye = read_message(&mut output);
    assert_eq!(bye["id"], 2);
    input
        .write_all(&frame(&json!({"jsonrpc": "2.0", "method": "exit"})))
        .unwrap();
    drop(input);
    let status = child.wait().expect("the server exits");
    assert!(status.success(), "{status}");
}

#[test]
fn version_and_help_print_and_exit_0_without_speaking_lsp() {
    for (arg, want) in [
        (
            "--version",
            format!("slipc-lsp {}\n", env!("CARGO_PKG_VERSION")),
        ),
        ("--help", "Usage: slipc-lsp".to_string()),
    ] {
        // stdin is closed: a server would end at once, printing nothing on stdout.
        let out = Command::new(env!("CARGO_BIN_EXE_slipc-lsp"))
            .arg(arg)
            .stdin(Stdio::null())
            .output()
            .expect("the binary runs");
        assert!(out.status.success(), "{arg}: {:?}", out.status);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(stdout.contains(&want), "{arg}: {stdout}");
        assert!(!stdout.contains("Content-Length"), "{arg}: {stdout}");
    }
}
