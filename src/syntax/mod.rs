//! The surface syntax of .slip specs: the pest grammar (`grammar/slip.pest`), the syntax tree
//! with spans, the parser with per-item error recovery, and the canonical formatter.
//!
//! Owns text → tree and tree → text. It must not give the tree meaning (names, units,
//! physics): that is `check`. It never panics on any input (property-tested).

pub mod ast;
pub mod format;
pub mod overrides;
pub mod parse;

pub use ast::Ast;
pub use format::format_source;
pub use parse::{parse, parse_partial};

use crate::diag::{Code, Diagnostic, Diagnostics};

/// The spec text of a file's bytes, or an `E0104` diagnostic if they are not UTF-8 text.
/// Bytes beyond the parser's limit are `E0107` (a cut read may end inside a character).
pub fn source_from_bytes(bytes: &[u8]) -> Result<&str, Diagnostics> {
    if bytes.len() > parse::MAX_SOURCE_BYTES {
        return Err(Diagnostics::single(parse::too_large()));
    }
    std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        Diagnostics::single(
            Diagnostic::new(Code::NotText, at..at, "the file is not UTF-8 text")
                .label("invalid byte")
                .hint(format!(
                    "the first {at} bytes are text; is this the right file?"
                )),
        )
    })
}
