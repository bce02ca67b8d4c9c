//! Input files and positions in them: reading a scenario, scene, study or track safely (a
//! regular file, under a size limit, UTF-8, with the position of the first bad byte), quoting
//! user input in bounded length, and byte offsets as lines and columns.

use std::io::Read;
use std::path::Path;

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

/// Opens `path` for reading if it is a regular file (checked before opening, so a FIFO never
/// blocks) of at most `limit` bytes; returns it and its size. A reader that streams it takes
/// `limit + 1` bytes at most and refuses the file when it gets them (it grew).
pub fn open_limited(path: &Path, limit: u64) -> Result<(std::fs::File, u64), ReadError> {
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
    let file = std::fs::File::open(path).map_err(ReadError::Io)?;
    Ok((file, meta.len()))
}

/// Reads `path` as UTF-8 text: it must be a regular file (checked before opening, so a FIFO
/// never blocks) of at most `limit` bytes (checked again while reading, for files that grow).
pub fn read_text(path: &Path, limit: u64) -> Result<String, ReadError> {
    let (file, size) = open_limited(path, limit)?;
    let mut bytes = Vec::with_capacity(size as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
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
