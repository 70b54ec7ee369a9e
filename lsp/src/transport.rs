//! The stdio transport: Content-Length frames in and out, on two threads, feeding the same
//! `lsp_server::Connection` channels the protocol loop reads (ARCHITECTURE.md, the language
//! server, says why it is not `lsp_server::Connection::stdio`).
//!
//! Owns framing only, and its promise: no frame, however malformed, ends the server or makes
//! it allocate more than [`MAX_FRAME`]. A frame without a usable `Content-Length` is skipped
//! up to the next header; a body beyond the limit is read past in small pieces; a body that is
//! not UTF-8 or not JSON is logged on stderr and dropped; JSON that is not JSON-RPC gets an
//! `Invalid Request` (-32600) answer when it has an `id`, else a line on stderr; a lone UTF-16
//! surrogate escape (`\udc00`, which an editor buffer can hold) becomes U+FFFD. It must not
//! interpret messages: that is `server`'s.

use std::io::{self, BufRead, Read, Write};
use std::thread::JoinHandle;

use crossbeam_channel::{Receiver, Sender};
use lsp_server::{Connection, Message, RequestId, Response};
use serde_json::Value;

/// Largest frame body read into memory (32 MiB): far beyond a spec (the parser reads at most
/// 1 MiB, `slipc::syntax::parse::MAX_SOURCE_BYTES`) with JSON escaping and every other field.
pub const MAX_FRAME: usize = 32 << 20;
/// Longest header line kept (bytes); the rest of a longer line is read past.
const MAX_HEADER_LINE: usize = 4096;

/// The reader and writer threads of [`stdio`].
pub struct IoThreads {
    reader: JoinHandle<io::Result<()>>,
    writer: JoinHandle<io::Result<()>>,
}

impl IoThreads {
    /// Wait for both threads; an IO error of either (stdout closed) is returned.
    pub fn join(self) -> io::Result<()> {
        let r = self
            .reader
            .join()
            .unwrap_or_else(|_| Err(io::Error::other("the reader thread panicked")));
        let w = self
            .writer
            .join()
            .unwrap_or_else(|_| Err(io::Error::other("the writer thread panicked")));
        r.and(w)
    }
}

/// A connection over this process's stdin and stdout.
pub fn stdio() -> io::Result<(Connection, IoThreads)> {
    let (to_server, receiver) = crossbeam_channel::bounded::<Message>(0);
    let (sender, from_server) = crossbeam_channel::bounded::<Message>(0);
    let answers = sender.clone();
    let writer = std::thread::Builder::new()
        .name("lsp-writer".into())
        .spawn(move || write_all(&from_server, &mut io::stdout().lock()))?;
    let reader = std::thread::Builder::new()
        .name("lsp-reader".into())
        .spawn(move || {
            let stdin = io::stdin();
            let mut input = stdin.lock();
            read_all(&mut input, &to_server, &answers, &mut io::stderr())
        })?;
    Ok((
        Connection { sender, receiver },
        IoThreads { reader, writer },
    ))
}

fn write_all(from_server: &Receiver<Message>, out: &mut impl Write) -> io::Result<()> {
    for m in from_server {
        m.write(out)?;
    }
    Ok(())
}

/// One read from the input.
#[derive(Debug)]
pub enum Frame {
    /// A message for the server.
    Message(Message),
    /// A request that is not JSON-RPC: answer it with this error.
    Invalid(RequestId, String),
    /// Something to log and drop.
    Skipped(String),
    /// The input ended.
    End,
}

/// Read frames until the input ends or the server goes away; malformed ones are logged on
/// `log` (or answered on `answers`) and never end the loop.
pub fn read_all(
    input: &mut impl BufRead,
    to_server: &Sender<Message>,
    answers: &Sender<Message>,
    log: &mut impl Write,
) -> io::Result<()> {
    loop {
        match read_frame(input)? {
            Frame::Message(m) => {
                let exit = matches!(&m, Message::Notification(n) if n.method == "exit");
                if to_server.send(m).is_err() || exit {
                    return Ok(());
                }
            }
            Frame::Invalid(id, why) => {
                let _ = writeln!(log, "slipc-lsp: invalid request: {why}");
                let r = Response::new_err(id, -32600, format!("Invalid Request: {why}"));
                if answers.send(Message::Response(r)).is_err() {
                    return Ok(());
                }
            }
            Frame::Skipped(why) => {
                let _ = writeln!(log, "slipc-lsp: frame skipped: {why}");
            }
            Frame::End => return Ok(()),
        }
    }
}

/// One header line (without its line end), at most [`MAX_HEADER_LINE`] bytes kept; `None` at
/// the end of the input.
fn header_line(input: &mut impl BufRead) -> io::Result<Option<Vec<u8>>> {
    let mut line = Vec::new();
    let mut any = false;
    loop {
        let buf = input.fill_buf()?;
        if buf.is_empty() {
            return Ok(any.then_some(line));
        }
        any = true;
        let (used, done) = match buf.iter().position(|b| *b == b'\n') {
            Some(i) => (i + 1, true),
            None => (buf.len(), false),
        };
        let room = MAX_HEADER_LINE.saturating_sub(line.len());
        line.extend_from_slice(&buf[..used.min(room)]);
        input.consume(used);
        if done {
            while line.last().is_some_and(|b| *b == b'\n' || *b == b'\r') {
                line.pop();
            }
            return Ok(Some(line));
        }
    }
}

/// The value of a `Content-Length` header anywhere in `line` (a short body before leaves its
/// tail in front of the next header, so the header is looked for, not assumed at the start).
fn content_length(line: &[u8]) -> Option<Result<u64, String>> {
    let text = String::from_utf8_lossy(line);
    let lower = text.to_ascii_lowercase();
    let at = lower.find("content-length:")?;
    let value = text[at + "content-length:".len()..].trim();
    Some(
        value
            .parse::<u64>()
            .map_err(|_| format!("Content-Length `{value}` is not a length")),
    )
}

/// Read past `n` bytes in small pieces (a huge announced body costs no memory).
fn discard(input: &mut impl BufRead, n: u64) -> io::Result<()> {
    io::copy(&mut input.take(n), &mut io::sink())?;
    Ok(())
}

/// Read one frame.
pub fn read_frame(input: &mut impl BufRead) -> io::Result<Frame> {
    let mut length: Option<Result<u64, String>> = None;
    let mut lines = 0;
    loop {
        let Some(line) = header_line(input)? else {
            return Ok(Frame::End);
        };
        if line.is_empty() {
            if length.is_some() {
                break;
            }
            // Blank lines between frames (or after a skipped body) are read past.
            continue;
        }
        lines += 1;
        if let Some(l) = content_length(&line) {
            length = Some(l);
        } else if length.is_none() && !line.contains(&b':') {
            // Not a header: the rest of a body whose length was too short, or garbage.
            return Ok(Frame::Skipped(format!(
                "`{}` is not a header (a frame starts with `Content-Length: N`)",
                shorten(&String::from_utf8_lossy(&line))
            )));
        }
        if lines > 32 {
            return Ok(Frame::Skipped("more than 32 header lines".into()));
        }
    }
    let n = match length {
        Some(Ok(n)) => n,
        Some(Err(why)) => return Ok(Frame::Skipped(why)),
        None => return Ok(Frame::Skipped("no Content-Length".into())),
    };
    if n > MAX_FRAME as u64 {
        discard(input, n)?;
        return Ok(Frame::Skipped(format!(
            "a body of {n} bytes is beyond the limit of {MAX_FRAME} bytes"
        )));
    }
    let mut body = Vec::with_capacity(n as usize);
    input.take(n).read_to_end(&mut body)?;
    if (body.len() as u64) < n {
        return Ok(Frame::Skipped(format!(
            "the input ended {} bytes into a body of {n}",
            body.len()
        )));
    }
    Ok(decode(&body))
}

/// A frame's body as a message, or why not.
pub fn decode(body: &[u8]) -> Frame {
    let Ok(text) = std::str::from_utf8(body) else {
        return Frame::Skipped("the body is not UTF-8".into());
    };
    let text = replace_lone_surrogates(text);
    let v: Value = match serde_json::from_str(&text) {
        Ok(v) => v,
        Err(e) => {
            return Frame::Skipped(format!("the body is not JSON ({e}): `{}`", shorten(&text)));
        }
    };
    let id = v.get("id").and_then(request_id);
    let invalid = |why: &str| match &id {
        Some(id) => Frame::Invalid(id.clone(), why.to_string()),
        None => Frame::Skipped(format!("not JSON-RPC ({why}): `{}`", shorten(&text))),
    };
    let Some(obj) = v.as_object() else {
        return invalid("not an object");
    };
    let has_method = obj.get("method").is_some_and(Value::is_string);
    let is_response =
        obj.contains_key("id") && (obj.contains_key("result") || obj.contains_key("error"));
    if !has_method && !is_response {
        return invalid("neither a method nor a result");
    }
    match serde_json::from_value::<Message>(v.clone()) {
        Ok(m) => Frame::Message(m),
        Err(e) => invalid(&e.to_string()),
    }
}

fn request_id(v: &Value) -> Option<RequestId> {
    match v {
        Value::Number(n) => n
            .as_i64()
            .and_then(|i| i32::try_from(i).ok())
            .map(RequestId::from),
        Value::String(s) => Some(RequestId::from(s.clone())),
        _ => None,
    }
}

/// At most 80 characters of `s`, for a log line.
fn shorten(s: &str) -> String {
    let mut out: String = s.chars().take(80).collect();
    if s.chars().nth(80).is_some() {
        out.push('…');
    }
    out
}

/// JSON text with every `\uXXXX` escape of an unpaired UTF-16 surrogate replaced by `\ufffd`
/// (serde_json refuses them; JSON's grammar allows them).
pub fn replace_lone_surrogates(text: &str) -> std::borrow::Cow<'_, str> {
    let b = text.as_bytes();
    let hex = |i: usize| -> Option<u16> {
        let s = text.get(i..i + 4)?;
        u16::from_str_radix(s, 16).ok()
    };
    // `\u` at byte i (after an unescaped backslash) with a surrogate value.
    let mut out: Option<String> = None;
    let mut i = 0;
    let mut copied = 0;
    while i < b.len() {
        if b[i] != b'\\' {
            i += 1;
            continue;
        }
        if b.get(i + 1) != Some(&b'u') {
            i += 2;
            continue;
        }
        let Some(u) = hex(i + 2) else {
            i += 2;
            continue;
        };
        let high = (0xD800..0xDC00).contains(&u);
        let low = (0xDC00..0xE000).contains(&u);
        let paired = high
            && b.get(i + 6) == Some(&b'\\')
            && b.get(i + 7) == Some(&b'u')
            && hex(i + 8).is_some_and(|v| (0xDC00..0xE000).contains(&v));
        if paired {
            i += 12;
        } else if high || low {
            let o = out.get_or_insert_with(String::new);
            o.push_str(&text[copied..i]);
            o.push_str("\\ufffd");
            i += 6;
            copied = i;
        } else {
            i += 6;
        }
    }
    match out {
        Some(mut o) => {
            o.push_str(&text[copied..]);
            std::borrow::Cow::Owned(o)
        }
        None => std::borrow::Cow::Borrowed(text),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(input: &[u8]) -> Vec<Frame> {
        let mut r = io::BufReader::new(input);
        let mut out = Vec::new();
        loop {
            match read_frame(&mut r).unwrap() {
                Frame::End => return out,
                f => out.push(f),
            }
        }
    }

    fn framed(body: &str) -> Vec<u8> {
        format!("Content-Length: {}\r\n\r\n{body}", body.len()).into_bytes()
    }

    const EXIT: &str = r#"{"jsonrpc":"2.0","method":"exit"}"#;

    #[test]
    fn a_short_length_is_skipped_and_the_next_frame_read() {
        let body = r#"{"jsonrpc":"2.0","method":"initialized","params":{}}"#;
        let mut input = format!("Content-Length: {}\r\n\r\n{body}", body.len() - 5).into_bytes();
        input.extend(framed(EXIT));
        let f = frames(&input);
        assert!(
            matches!(f.last(), Some(Frame::Message(Message::Notification(n))) if n.method == "exit"),
            "{f:?}"
        );
        assert!(f.iter().all(|x| !matches!(x, Frame::End)));
    }

    #[test]
    fn a_missing_length_and_garbage_are_skipped() {
        let mut input = b"Content-Type: x\r\n\r\n{}\r\n".to_vec();
        input.extend(framed(EXIT));
        let f = frames(&input);
        assert!(matches!(f.last(), Some(Frame::Message(_))), "{f:?}");
    }

    #[test]
    fn a_huge_length_costs_no_memory() {
        let input = b"Content-Length: 9000000000\r\n\r\n{}".to_vec();
        let f = frames(&input);
        assert!(
            matches!(&f[0], Frame::Skipped(w) if w.contains("9000000000")),
            "{f:?}"
        );
    }

    #[test]
    fn bodies_that_are_not_json_rpc_are_answered_or_logged() {
        assert!(matches!(decode(b"not json"), Frame::Skipped(_)));
        assert!(matches!(decode(b"\xff\xfe"), Frame::Skipped(_)));
        assert!(matches!(decode(br#"{"hello":"world"}"#), Frame::Skipped(_)));
        assert!(matches!(
            decode(br#"{"id":7,"hello":"world"}"#),
            Frame::Invalid(..)
        ));
        assert!(matches!(decode(br#"[1,2]"#), Frame::Skipped(_)));
    }

    #[test]
    fn lone_surrogates_become_replacement_characters() {
        assert_eq!(replace_lone_surrogates(r#""a\udc00b""#), r#""a\ufffdb""#);
        assert_eq!(
            replace_lone_surrogates(r#""\ud83d\ude00""#),
            r#""\ud83d\ude00""#
        );
        assert_eq!(replace_lone_surrogates(r#""\\udc00""#), r#""\\udc00""#);
        assert_eq!(replace_lone_surrogates(r#""\ud800""#), r#""\ufffd""#);
        let body = r#"{"jsonrpc":"2.0","method":"x","params":{"t":"\udc00"}}"#;
        assert!(matches!(decode(body.as_bytes()), Frame::Message(_)));
    }
}
