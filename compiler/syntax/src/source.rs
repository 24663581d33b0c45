//! Source files, byte spans and line/column lookup.
//!
//! INVARIANT: a `Span` always lies inside the text of the file it names and
//! on UTF-8 character boundaries; every constructor that takes offsets from
//! outside (importers, the parser) clamps them.

use std::fmt;
use std::sync::OnceLock;

/// Index of a file in a [`SourceMap`].
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Default,
    serde::Serialize,
    serde::Deserialize,
)]
pub struct FileId(pub u32);

/// A byte range in one source file.
///
/// Spans are excluded from equality and hashing: two trees that differ only
/// in where they were written compare equal (the formatter round trip relies
/// on this).
#[derive(Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct Span {
    /// The file the span lies in.
    pub file: FileId,
    /// Byte offset of the first byte.
    pub start: u32,
    /// Byte offset just past the last byte; never less than `start`.
    pub end: u32,
}

impl Span {
    /// The span of bytes `start..end`; an offset past `u32::MAX` saturates, and an
    /// `end` before `start` becomes `start`.
    pub fn new(file: FileId, start: usize, end: usize) -> Span {
        let start = u32::try_from(start).unwrap_or(u32::MAX);
        let end = u32::try_from(end).unwrap_or(u32::MAX).max(start);
        Span { file, start, end }
    }

    /// The empty span at `offset`.
    pub fn point(file: FileId, offset: usize) -> Span {
        Span::new(file, offset, offset)
    }

    /// The smallest span covering both (they must be in the same file; if
    /// not, `self` is returned).
    pub fn to(self, other: Span) -> Span {
        if self.file != other.file {
            return self;
        }
        Span {
            file: self.file,
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }

    /// Length in bytes.
    pub fn len(self) -> usize {
        (self.end - self.start) as usize
    }

    /// Whether the span covers no bytes.
    pub fn is_empty(self) -> bool {
        self.end == self.start
    }

    /// The byte range, for slicing the file's text.
    pub fn range(self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }

    /// Position-aware comparison, for sorting diagnostics.
    pub fn key(self) -> (FileId, u32, u32) {
        (self.file, self.start, self.end)
    }
}

impl PartialEq for Span {
    fn eq(&self, _: &Span) -> bool {
        true
    }
}
impl Eq for Span {}
impl std::hash::Hash for Span {
    fn hash<H: std::hash::Hasher>(&self, _: &mut H) {}
}

impl fmt::Debug for Span {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}..{}", self.start, self.end)
    }
}

/// One source text with its display name.
#[derive(Debug, Clone)]
pub struct SourceFile {
    /// The name diagnostics show for the file: its path, or `<std::tabletop>`
    /// for a stdlib module.
    pub name: String,
    /// The whole text of the file.
    pub text: String,
    /// Where its lines start and how many characters precede each chunk,
    /// computed the first time a position is asked for: most files (every
    /// stdlib module, a correct task) never need one.
    lines: OnceLock<Lines>,
}

/// The tables that turn a byte offset into a line and a column.
#[derive(Debug, Clone)]
struct Lines {
    /// Byte offset of the start of every line. A line ends at `\n`, at
    /// `\r\n`, or at a `\r` alone (old Mac files).
    starts: Vec<usize>,
    /// Number of characters in `text[..k * CHAR_CHUNK]`, so that a column is
    /// found in constant time even on a line of megabytes (a minified task
    /// file with a diagnostic per entry).
    chars_before: Vec<usize>,
}

impl Lines {
    /// The tables of `text`.
    fn of(text: &str) -> Lines {
        let bytes = text.as_bytes();
        let mut starts = vec![0];
        for (i, &b) in bytes.iter().enumerate() {
            let lone_cr = b == b'\r' && bytes.get(i + 1) != Some(&b'\n');
            if b == b'\n' || lone_cr {
                starts.push(i + 1);
            }
        }
        let mut chars_before = vec![0];
        let mut total = 0;
        for chunk in bytes.chunks(CHAR_CHUNK) {
            total += count_chars(chunk);
            chars_before.push(total);
        }
        Lines {
            starts,
            chars_before,
        }
    }
}

/// Granularity of [`Lines::chars_before`], in bytes.
const CHAR_CHUNK: usize = 1024;

/// Number of characters in `bytes` (UTF-8): the bytes that do not continue
/// a character.
fn count_chars(bytes: &[u8]) -> usize {
    bytes.iter().filter(|&&b| (b & 0xC0) != 0x80).count()
}

impl SourceFile {
    /// A file named `name`; its line tables are made when first needed.
    pub fn new(name: impl Into<String>, text: impl Into<String>) -> SourceFile {
        SourceFile {
            name: name.into(),
            text: text.into(),
            lines: OnceLock::new(),
        }
    }

    /// The file's line tables, made on first use.
    fn lines(&self) -> &Lines {
        self.lines.get_or_init(|| Lines::of(&self.text))
    }

    /// Number of characters before byte `offset` (a char boundary).
    fn chars_upto(&self, offset: usize) -> usize {
        let offset = offset.min(self.text.len());
        let k = offset / CHAR_CHUNK;
        let base = self.lines().chars_before.get(k).copied().unwrap_or(0);
        base + count_chars(
            self.text
                .as_bytes()
                .get(k * CHAR_CHUNK..offset)
                .unwrap_or(&[]),
        )
    }

    /// Number of lines (a final line without a line break counts).
    pub fn line_count(&self) -> usize {
        self.lines().starts.len()
    }

    /// Byte offset of the start of 0-based line `line` (the end of the text
    /// past the last line).
    pub fn line_start(&self, line: usize) -> usize {
        self.lines()
            .starts
            .get(line)
            .copied()
            .unwrap_or(self.text.len())
    }

    /// 0-based line of a byte offset.
    pub fn line_index(&self, offset: usize) -> usize {
        let offset = offset.min(self.text.len());
        match self.lines().starts.binary_search(&offset) {
            Ok(i) => i,
            Err(i) => i.saturating_sub(1),
        }
    }

    /// 1-based line and 1-based column (in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = floor_char_boundary(&self.text, offset);
        let line = self.line_index(offset);
        let start = self
            .lines()
            .starts
            .get(line)
            .copied()
            .unwrap_or(0)
            .min(offset);
        let col = self.chars_upto(offset) - self.chars_upto(start);
        (line + 1, col + 1)
    }

    /// The text under a span (empty when the span does not fit).
    pub fn slice(&self, span: Span) -> &str {
        self.text.get(span.range()).unwrap_or("")
    }
}

/// All files of one compilation: the embedded stdlib modules and the user's.
#[derive(Debug, Clone, Default)]
pub struct SourceMap {
    files: Vec<SourceFile>,
}

impl SourceMap {
    /// An empty map.
    pub fn new() -> SourceMap {
        SourceMap::default()
    }

    /// Adds a file and returns its id: the next index, in the order added.
    pub fn add(&mut self, name: impl Into<String>, text: impl Into<String>) -> FileId {
        let id = FileId(u32::try_from(self.files.len()).unwrap_or(u32::MAX));
        self.files.push(SourceFile::new(name, text));
        id
    }

    /// The file with id `id`, if there is one.
    pub fn get(&self, id: FileId) -> Option<&SourceFile> {
        self.files.get(id.0 as usize)
    }

    /// The display name of a file; `<unknown>` for an id not in the map.
    pub fn name(&self, id: FileId) -> &str {
        self.get(id).map(|f| f.name.as_str()).unwrap_or("<unknown>")
    }

    /// The text of a file; empty for an id not in the map.
    pub fn text(&self, id: FileId) -> &str {
        self.get(id).map(|f| f.text.as_str()).unwrap_or("")
    }

    /// The text under a span; empty when its file is unknown or the span does not
    /// fit.
    pub fn slice(&self, span: Span) -> &str {
        self.get(span.file).map(|f| f.slice(span)).unwrap_or("")
    }

    /// 1-based line and column (in characters) of the start of a span; `(1, 1)`
    /// for an unknown file.
    pub fn line_col(&self, span: Span) -> (usize, usize) {
        self.get(span.file)
            .map(|f| f.line_col(span.start as usize))
            .unwrap_or((1, 1))
    }

    /// Every file with its id, in id order.
    pub fn files(&self) -> impl Iterator<Item = (FileId, &SourceFile)> {
        self.files
            .iter()
            .enumerate()
            .map(|(i, f)| (FileId(u32::try_from(i).unwrap_or(u32::MAX)), f))
    }
}

/// Largest char boundary in `text` at or below `offset`.
pub fn floor_char_boundary(text: &str, offset: usize) -> usize {
    let mut o = offset.min(text.len());
    while o > 0 && !text.is_char_boundary(o) {
        o -= 1;
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_characters() {
        let f = SourceFile::new("t", "ab\ncé d\n");
        assert_eq!(f.line_col(0), (1, 1));
        assert_eq!(f.line_col(3), (2, 1));
        // 'é' is two bytes; the space after it is the third character.
        assert_eq!(f.line_col(6), (2, 3));
        assert_eq!(f.line_col(100), (3, 1));
    }

    #[test]
    fn a_lone_carriage_return_ends_a_line() {
        let f = SourceFile::new("t", "a\rb\r\nc\nd");
        assert_eq!(f.line_col(2), (2, 1));
        assert_eq!(f.line_col(5), (3, 1));
        assert_eq!(f.line_col(7), (4, 1));
        assert_eq!(f.line_count(), 4);
    }

    #[test]
    fn columns_on_a_long_line_count_characters() {
        let text = format!("{}é{}x", "a".repeat(5000), "b".repeat(3000));
        let f = SourceFile::new("t", text.as_str());
        let x = text.len() - 1;
        assert_eq!(f.line_col(x), (1, 8002));
        assert_eq!(f.line_col(5002), (1, 5002));
    }

    #[test]
    fn spans_compare_equal_regardless_of_position() {
        assert_eq!(Span::new(FileId(0), 1, 2), Span::new(FileId(3), 7, 9));
    }
}
