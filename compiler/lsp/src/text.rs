//! Byte offsets (the compiler's spans) to LSP positions and back.
//!
//! LSP counts columns in UTF-16 code units (the default position encoding,
//! the one every client supports); lines end where [`SourceFile`] ends them
//! (`\n`, `\r\n`, or a lone `\r`), so a diagnostic's line here is the line
//! `grasp check` prints.
//!
//! INVARIANT: every offset handed back lies on a character boundary of the
//! text and inside it.

use grasp_compiler::source::{floor_char_boundary, SourceFile};
use lsp_types::{Position, Range};
use std::cell::Cell;

/// A text with its line table and a cursor that makes a run of increasing
/// offsets on one long line cost the length of the line once, not once
/// per offset (a minified task file with many findings on its one line).
pub struct Lines<'a> {
    file: &'a SourceFile,
    /// (offset, line, UTF-16 column) of the last conversion.
    cursor: Cell<(usize, usize, u32)>,
}

fn utf16_len(s: &str) -> u32 {
    let n: usize = s.chars().map(char::len_utf16).sum();
    u32::try_from(n).unwrap_or(u32::MAX)
}

impl<'a> Lines<'a> {
    /// The lines of `file`, with the cursor at its start.
    pub fn new(file: &'a SourceFile) -> Lines<'a> {
        Lines {
            file,
            cursor: Cell::new((0, 0, 0)),
        }
    }

    /// The whole text of the file.
    pub fn text(&self) -> &'a str {
        &self.file.text
    }

    /// The LSP position of a byte offset: its line and UTF-16 column. An
    /// offset past the end is the end of the text; one inside a character
    /// is that character's start.
    pub fn position(&self, offset: usize) -> Position {
        let text = &self.file.text;
        let offset = floor_char_boundary(text, offset.min(text.len()));
        let line = self.file.line_index(offset);
        let start = self.file.line_start(line).min(offset);
        let (c_off, c_line, c_col) = self.cursor.get();
        let (from, base) = if c_line == line && c_off >= start && c_off <= offset {
            (c_off, c_col)
        } else {
            (start, 0)
        };
        let col = base.saturating_add(utf16_len(text.get(from..offset).unwrap_or("")));
        self.cursor.set((offset, line, col));
        Position {
            line: u32::try_from(line).unwrap_or(u32::MAX),
            character: col,
        }
    }

    /// The LSP range of the bytes `start..end`; an end before `start` gives
    /// an empty range at `start`.
    pub fn range(&self, start: usize, end: usize) -> Range {
        Range {
            start: self.position(start),
            end: self.position(end.max(start)),
        }
    }

    /// The byte offset of a position; a column past the end of its line is
    /// the end of the line, a line past the end is the end of the text.
    pub fn offset(&self, pos: Position) -> usize {
        let text = &self.file.text;
        let line = pos.line as usize;
        if line >= self.file.line_count() {
            return text.len();
        }
        let start = self.file.line_start(line);
        let next = self.file.line_start(line + 1).max(start);
        let line_text = text
            .get(start..next)
            .unwrap_or("")
            .trim_end_matches(['\n', '\r']);
        let mut units = 0u32;
        for (i, c) in line_text.char_indices() {
            if units >= pos.character {
                return start + i;
            }
            units = units.saturating_add(u32::try_from(c.len_utf16()).unwrap_or(2));
        }
        start + line_text.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utf16_columns_and_back() {
        let f = SourceFile::new("t", "ab\r\n\"é𝄞\" x\rlast");
        let l = Lines::new(&f);
        // `x` is after `"é𝄞" `: 1 + 1 + 2 + 1 + 1 UTF-16 units.
        let x = f.text.find('x').unwrap_or(0);
        assert_eq!(l.position(x), Position::new(1, 6));
        assert_eq!(l.offset(Position::new(1, 6)), x);
        assert_eq!(l.position(f.text.len()), Position::new(2, 4));
        assert_eq!(l.offset(Position::new(0, 99)), 2);
        assert_eq!(l.offset(Position::new(9, 0)), f.text.len());
        // Inside a surrogate pair: the next character boundary.
        let clef = f.text.find('𝄞').unwrap_or(0);
        assert_eq!(l.offset(Position::new(1, 3)), clef + 4);
    }
}
