//! Positions in a document: byte offsets (what the slipc library's spans use) ↔ LSP
//! positions (0-based line, column in UTF-16 code units, as the protocol wants).
//!
//! Owns only this conversion. Every input is clamped: a position past the end of a line or
//! of the document, or inside a surrogate pair, maps to the nearest character boundary, so no
//! client can make the server slice a string in the middle of a character. It must not know
//! about the .slip language.

use lsp_types::{Position, Range};

/// Line starts of a text, for converting between byte offsets and positions. Lines end at
/// `\n` (a `\r` before it is part of the line's text, and is never counted in a column the
/// client could point past).
#[derive(Debug, Clone)]
pub struct LineIndex {
    starts: Vec<usize>,
    len: usize,
}

impl LineIndex {
    pub fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        LineIndex {
            starts,
            len: text.len(),
        }
    }

    /// The position of byte offset `at` (clamped to the text and down to a char boundary).
    pub fn position(&self, text: &str, at: usize) -> Position {
        let at = floor_boundary(text, at.min(self.len));
        // `starts[0] == 0 <= at`, so the partition point is at least 1.
        let line = self.starts.partition_point(|&s| s <= at).saturating_sub(1);
        let start = self.starts.get(line).copied().unwrap_or(0).min(at);
        let column: usize = text
            .get(start..at)
            .unwrap_or("")
            .chars()
            .map(char::len_utf16)
            .sum();
        Position::new(to_u32(line), to_u32(column))
    }

    /// The byte range of a span, as an LSP range.
    pub fn range(&self, text: &str, span: &std::ops::Range<usize>) -> Range {
        let start = self.position(text, span.start);
        let end = self.position(text, span.end.max(span.start));
        Range::new(start, end)
    }

    /// The byte offset of a position: a line past the end is the end of the text, a column
    /// past the end of its line is the line's end, a column inside a character its start.
    pub fn offset(&self, text: &str, p: Position) -> usize {
        let line = p.line as usize;
        let Some(&start) = self.starts.get(line) else {
            return self.len;
        };
        let end = self
            .starts
            .get(line + 1)
            .map_or(self.len, |&next| next.saturating_sub(1));
        let line_text = text.get(start..end).unwrap_or("");
        let want = p.character as usize;
        let mut units = 0;
        for (i, c) in line_text.char_indices() {
            let next = units + c.len_utf16();
            if next > want {
                return start + i;
            }
            units = next;
        }
        end
    }
}

fn floor_boundary(s: &str, mut at: usize) -> usize {
    // Bounded: a UTF-8 character is at most 4 bytes, and offset 0 is a boundary.
    while at > 0 && !s.is_char_boundary(at) {
        at -= 1;
    }
    at
}

fn to_u32(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utf16_columns_count_surrogate_pairs_and_accents() {
        // `é` is 2 bytes and 1 UTF-16 unit; `𝜃` is 4 bytes and 2 units.
        let text = "# é 𝜃\nmass = 1 kg\n";
        let ix = LineIndex::new(text);
        let at = text.find("𝜃").unwrap_or(0);
        assert_eq!(ix.position(text, at), Position::new(0, 4));
        assert_eq!(ix.position(text, at + 4), Position::new(0, 6));
        assert_eq!(ix.offset(text, Position::new(0, 6)), at + 4);
        // Inside the surrogate pair: the character's start.
        assert_eq!(ix.offset(text, Position::new(0, 5)), at);
        let m = text.find("mass").unwrap_or(0);
        assert_eq!(ix.position(text, m), Position::new(1, 0));
        assert_eq!(ix.offset(text, Position::new(1, 0)), m);
    }

    #[test]
    fn out_of_range_positions_clamp() {
        let text = "ab\ncd";
        let ix = LineIndex::new(text);
        assert_eq!(ix.offset(text, Position::new(0, 99)), 2);
        assert_eq!(ix.offset(text, Position::new(9, 0)), text.len());
        assert_eq!(ix.position(text, 999), Position::new(1, 2));
        // Inside a multi-byte character: its start.
        let t = "é";
        assert_eq!(LineIndex::new(t).position(t, 1), Position::new(0, 0));
    }
}
