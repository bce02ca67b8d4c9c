//! Input files and positions in them: reading a scenario, scene or track safely (a regular file,
//! under a size limit, UTF-8, with the position of the first bad byte), and turning a TOML key
//! path such as `uavs[1].camera.width_px` into the line and column where its value is written.

use std::io::Read;
use std::ops::Range;
use std::path::Path;

/// Largest scenario or scene file read (bytes).
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

/// Messages quote user input (keys, names, paths) only up to this many characters.
pub const MAX_QUOTE_CHARS: usize = 120;

/// Why an input file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("cannot read")]
    Io(#[source] std::io::Error),
    /// The path is a folder, a FIFO, a device…: only regular files are read.
    #[error("not a regular file but {kind}; expected a regular file")]
    NotRegular {
        /// What it is.
        kind: &'static str,
    },
    /// The file is larger than the limit.
    #[error("{size} bytes; files of this kind are limited to {limit} bytes")]
    TooLarge {
        /// Its size (bytes), or the limit + 1 when it grew while being read.
        size: u64,
        /// The limit (bytes).
        limit: u64,
    },
    /// The file is not UTF-8 text.
    #[error("{line}:{column}: not UTF-8 text (the first invalid byte is here)")]
    NotUtf8 {
        /// 1-based line of the first invalid byte.
        line: usize,
        /// 1-based column (in characters) of the first invalid byte.
        column: usize,
    },
}

fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "a folder";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "not a file"
}

/// Reads `path` as UTF-8 text: it must be a regular file (checked before opening, so a FIFO
/// never blocks) of at most `limit` bytes (checked again while reading, for files that grow).
pub fn read_text(path: &Path, limit: u64) -> Result<String, ReadError> {
    let meta = std::fs::metadata(path).map_err(ReadError::Io)?;
    if !meta.is_file() {
        return Err(ReadError::NotRegular {
            kind: kind_of(&meta),
        });
    }
    if meta.len() > limit {
        return Err(ReadError::TooLarge {
            size: meta.len(),
            limit,
        });
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)
        .and_then(|f| f.take(limit + 1).read_to_end(&mut bytes))
        .map_err(ReadError::Io)?;
    if bytes.len() as u64 > limit {
        return Err(ReadError::TooLarge {
            size: limit + 1,
            limit,
        });
    }
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        // The valid prefix is UTF-8 by construction.
        let before = String::from_utf8_lossy(valid);
        let (line, column) = line_column(&before, before.len());
        ReadError::NotUtf8 { line, column }
    })
}

/// `text` cut to [`MAX_QUOTE_CHARS`] characters, with an ellipsis when cut.
pub fn clip(text: &str) -> String {
    let mut out: String = text.chars().take(MAX_QUOTE_CHARS).collect();
    if text.chars().nth(MAX_QUOTE_CHARS).is_some() {
        out.push('…');
    }
    out
}

/// 1-based line and column (in characters) of byte `offset` in `text`.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// One step of a key path into a TOML document.
#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

/// `uavs[1].camera.width_px` → segments.
fn parse_path(path: &str) -> Vec<Seg> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let mut rest = part;
        if let Some(i) = rest.find('[') {
            out.push(Seg::Key(rest[..i].to_string()));
            rest = &rest[i..];
            while let Some(end) = rest.find(']') {
                if let Ok(n) = rest[1..end].parse() {
                    out.push(Seg::Index(n));
                }
                rest = &rest[end + 1..];
            }
        } else {
            out.push(Seg::Key(rest.to_string()));
        }
    }
    out
}

/// The byte span of the deepest existing element on `path` (the start of the file if none).
pub fn locate(text: &str, path: &str) -> Range<usize> {
    use toml::de::{DeTable, DeValue};
    let Ok(root) = DeTable::parse(text) else {
        return 0..0;
    };
    let mut span = 0..0;
    let mut value: Option<&DeValue> = None;
    let mut table: Option<&DeTable> = Some(root.get_ref());
    for seg in parse_path(path) {
        let next = match (&seg, table, value) {
            (Seg::Key(k), Some(t), _) => t
                .iter()
                .find(|(key, _)| key.get_ref().as_ref() as &str == k.as_str())
                .map(|(_, v)| v),
            (Seg::Index(i), _, Some(DeValue::Array(a))) => a.get(*i),
            _ => None,
        };
        let Some(next) = next else { break };
        span = next.span();
        value = Some(next.get_ref());
        table = match next.get_ref() {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
    }
    span
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_are_one_based_characters() {
        let text = "a = 1\nbé = [1, 2]\n";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 6), (2, 1));
        // "bé = [": the bracket is the 6th character of line 2, byte 13 of the text.
        assert_eq!(line_column(text, text.find('[').unwrap()), (2, 6));
        assert_eq!(line_column(text, 9999), (3, 1));
    }

    #[test]
    fn key_paths_find_their_values() {
        let text = "x = 1\n[[uavs]]\nalt = 5\n[[uavs]]\ncamera = { w = 3 }\n";
        let at = |p: &str| line_column(text, locate(text, p).start);
        assert_eq!(at("x"), (1, 5));
        assert_eq!(at("uavs[0].alt"), (3, 7));
        assert_eq!(at("uavs[1].camera.w"), (5, 16));
        // A key that is not written: the deepest element that is.
        assert_eq!(at("uavs[1].camera.h"), (5, 10));
        assert_eq!(at("nowhere"), (1, 1));
    }

    #[test]
    fn reading_refuses_what_is_not_a_small_regular_utf8_file() {
        let dir = std::env::temp_dir().join(format!("skytrack-source-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let ok = dir.join("ok.toml");
        std::fs::write(&ok, "a = 1\n").unwrap();
        assert_eq!(read_text(&ok, 100).unwrap(), "a = 1\n");
        assert!(matches!(
            read_text(&ok, 3),
            Err(ReadError::TooLarge { size: 6, limit: 3 })
        ));
        assert!(matches!(
            read_text(&dir, 100),
            Err(ReadError::NotRegular { kind: "a folder" })
        ));
        assert!(matches!(
            read_text(Path::new("/dev/zero"), 100),
            Err(ReadError::NotRegular { .. })
        ));
        assert!(matches!(
            read_text(&dir.join("missing"), 100),
            Err(ReadError::Io(_))
        ));
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, b"a = 1\nb = \"x\xff\"\n").unwrap();
        assert!(matches!(
            read_text(&bad, 100),
            Err(ReadError::NotUtf8 { line: 2, column: 7 })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
        let long = "k".repeat(500);
        assert_eq!(clip(&long).chars().count(), MAX_QUOTE_CHARS + 1);
        assert_eq!(clip("short"), "short");
    }
}
