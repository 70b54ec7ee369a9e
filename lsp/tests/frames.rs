//! Hostile frames over the real binary's stdio (issue 28): a body that is not JSON, JSON that
//! is not JSON-RPC, a Content-Length short or missing, invalid UTF-8, a lone surrogate escape
//! and a Content-Length of 9 GB. The server logs each, answers what has an `id` with -32600,
//! keeps serving, and exits 1 on `exit` without `shutdown`. The generator at the end sends
//! many damaged frames between good ones.

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

fn frame(v: &Value) -> Vec<u8> {
    raw(v.to_string().as_bytes())
}

fn raw(body: &[u8]) -> Vec<u8> {
    let mut f = format!("Content-Length: {}\r\n\r\n", body.len()).into_bytes();
    f.extend_from_slice(body);
    f
}

fn read_message(r: &mut impl BufRead) -> Value {
    let mut len = 0;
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

struct Server {
    child: Child,
    input: ChildStdin,
    output: BufReader<ChildStdout>,
}

impl Server {
    fn start() -> Server {
        let mut child = Command::new(env!("CARGO_BIN_EXE_slipc-lsp"))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("the server starts");
        let input = child.stdin.take().expect("stdin");
        let output = BufReader::new(child.stdout.take().expect("stdout"));
        let mut s = Server {
            child,
            input,
            output,
        };
        s.send(&frame(
            &json!({"jsonrpc": "2.0", "id": 1, "method": "initialize",
            "params": {"capabilities": {}}}),
        ));
        let init = read_message(&mut s.output);
        assert_eq!(init["id"], 1);
        s.send(&frame(
            &json!({"jsonrpc": "2.0", "method": "initialized", "params": {}}),
        ));
        s
    }

    fn send(&mut self, bytes: &[u8]) {
        self.input.write_all(bytes).expect("the server reads");
        self.input.flush().unwrap();
    }

    /// Open a document and wait for its diagnostics: the server is alive and in sync.
    fn alive(&mut self, k: usize) {
        let uri = format!("file:///alive{k}.slip");
        self.send(&frame(
            &json!({"jsonrpc": "2.0", "method": "textDocument/didOpen",
            "params": {"textDocument": {"uri": uri, "languageId": "slip", "version": 1,
            "text": "model m {\n    mass = 0.97 m\n}\n"}}}),
        ));
        loop {
            let m = read_message(&mut self.output);
            if m["method"] == "textDocument/publishDiagnostics" && m["params"]["uri"] == uri {
                return;
            }
        }
    }

    /// Shut down properly; the exit status.
    fn finish(mut self) -> i32 {
        self.send(&frame(
            &json!({"jsonrpc": "2.0", "id": 999, "method": "shutdown"}),
        ));
        loop {
            let m = read_message(&mut self.output);
            if m["id"] == 999 {
                break;
            }
        }
        self.send(&frame(&json!({"jsonrpc": "2.0", "method": "exit"})));
        self.wait()
    }

    fn wait(mut self) -> i32 {
        drop(self.input);
        let t = Instant::now();
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s.code().unwrap_or(-1);
            }
            assert!(
                t.elapsed() < Duration::from_secs(20),
                "the server did not exit"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

#[test]
fn the_server_survives_every_bad_frame_and_stays_in_sync() {
    let mut s = Server::start();
    let did_open = |text: &[u8]| {
        let mut b = br#"{"jsonrpc":"2.0","method":"textDocument/didOpen","params":{"textDocument":{"uri":"file:///x.slip","languageId":"slip","version":1,"text":""#.to_vec();
        b.extend_from_slice(text);
        b.extend_from_slice(br#""}}}"#);
        b
    };
    let good = frame(&json!({"jsonrpc": "2.0", "method": "initialized", "params": {}}));
    let bad: Vec<Vec<u8>> = vec![
        raw(b"this is not json"),
        raw(br#"{"hello":"world"}"#),
        raw(&did_open(b"model m { mass = 1\xff\xfe kg }")),
        raw(&did_open(br"model m { mass = 1 kg } # \udc00")),
        // Five bytes short: the rest lands before the next header.
        {
            let body = good[good.len() - 49..].to_vec();
            let mut f = format!("Content-Length: {}\r\n\r\n", body.len() - 5).into_bytes();
            f.extend(body);
            f
        },
        // No Content-Length at all.
        b"Content-Type: application/json\r\n\r\n{}".to_vec(),
        b"\r\n\r\ngarbage line\r\n".to_vec(),
        b"Content-Length: twelve\r\n\r\n".to_vec(),
    ];
    for (k, b) in bad.iter().enumerate() {
        s.send(b);
        s.alive(k);
    }
    // JSON that is not JSON-RPC but has an id is answered -32600.
    s.send(&raw(br#"{"id": 41, "hello": "world"}"#));
    loop {
        let m = read_message(&mut s.output);
        if m["id"] == 41 {
            assert_eq!(m["error"]["code"], -32600, "{m}");
            break;
        }
    }
    s.alive(100);
    assert_eq!(s.finish(), 0);
}

#[test]
fn a_huge_content_length_allocates_nothing_and_the_server_ends_cleanly() {
    let mut s = Server::start();
    let t = Instant::now();
    s.send(b"Content-Length: 9000000000\r\n\r\n{}");
    // The client goes away in the middle of the announced body.
    let status = s.wait();
    assert!(status == 0 || status == 1, "{status}");
    assert!(t.elapsed() < Duration::from_secs(10));
}

#[test]
fn exit_without_shutdown_exits_1() {
    let mut s = Server::start();
    s.alive(0);
    s.send(&frame(&json!({"jsonrpc": "2.0", "method": "exit"})));
    assert_eq!(s.wait(), 1);
}

/// Damaged frames between good ones, generated: every prefix cut, every byte flipped once in a
/// few places, lengths off by a little; the server answers a request after each.
#[test]
fn generated_damaged_frames_never_end_the_server() {
    let mut s = Server::start();
    let base = frame(&json!({"jsonrpc": "2.0", "method": "textDocument/didOpen",
        "params": {"textDocument": {"uri": "file:///g.slip", "languageId": "slip",
        "version": 1, "text": "model m {\n    mass = 72.7 kg\n}\n"}}}));
    let mut k = 0;
    let mut damaged: Vec<Vec<u8>> = Vec::new();
    for cut in (0..base.len()).step_by(17) {
        damaged.push(base[..cut].to_vec());
    }
    for at in (0..base.len()).step_by(23) {
        for byte in [0u8, b'"', b'\\', b'{', 0xff, b'\n'] {
            let mut b = base.clone();
            b[at] = byte;
            damaged.push(b);
        }
    }
    let body = &base[base.iter().position(|c| *c == b'{').unwrap()..];
    for delta in [-7i64, -1, 1, 3] {
        let n = (body.len() as i64 + delta) as usize;
        let mut f = format!("Content-Length: {n}\r\n\r\n").into_bytes();
        f.extend_from_slice(body);
        damaged.push(f);
    }
    for d in damaged {
        s.send(&d);
        // A frame cut short, or a length too long, swallows bytes of what follows: blank
        // lines (which the reader skips between frames) pad it out before the check.
        s.send(&[b'\n'; 1000]);
        s.alive(k);
        k += 1;
    }
    assert_eq!(s.finish(), 0);
}

/// A 20 MB document is refused by the parser's size limit (`E0107`) within seconds, and a
/// frame beyond the transport's limit (a 50 MB document) is read past; the server stays.
#[test]
fn huge_documents_are_refused_within_seconds() {
    let mut s = Server::start();
    let t = Instant::now();
    let text = format!("horizon = 2{}", "+0".repeat(10_000_000));
    s.send(&frame(
        &json!({"jsonrpc": "2.0", "method": "textDocument/didOpen",
        "params": {"textDocument": {"uri": "file:///big.slip", "languageId": "slip",
        "version": 1, "text": text}}}),
    ));
    loop {
        let m = read_message(&mut s.output);
        if m["method"] == "textDocument/publishDiagnostics"
            && m["params"]["uri"] == "file:///big.slip"
        {
            let codes: Vec<&str> = m["params"]["diagnostics"]
                .as_array()
                .unwrap()
                .iter()
                .filter_map(|d| d["code"].as_str())
                .collect();
            assert_eq!(codes, ["E0107"], "{m}");
            break;
        }
    }
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
    let huge = format!("horizon = 2{}", "+0".repeat(25_000_000));
    s.send(&frame(
        &json!({"jsonrpc": "2.0", "method": "textDocument/didOpen",
        "params": {"textDocument": {"uri": "file:///huge.slip", "languageId": "slip",
        "version": 1, "text": huge}}}),
    ));
    s.alive(0);
    assert!(t.elapsed() < Duration::from_secs(20), "{:?}", t.elapsed());
    assert_eq!(s.finish(), 0);
}
