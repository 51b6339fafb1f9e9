//! Reading an input file as text. Every poselab text input (CSV, JSON, RON)
//! must be UTF-8; a file that is not is refused with the place of its first
//! invalid byte as an editor shows it, `FILE:LINE:COLUMN: not valid UTF-8`:
//! the 1-based line counts the newlines before that byte, the 1-based
//! column the characters between the last of them and the byte.

use std::path::Path;

use thiserror::Error;

use super::FormatError;

/// Why a text input could not be read.
#[derive(Debug, Error)]
pub enum ReadError {
    /// The file could not be read at all (missing, a directory, no permission).
    #[error("cannot read ({source}): {file}")]
    Io {
        /// The file (as the user named it).
        file: String,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The file was read but is not UTF-8 text; the error has its line and column.
    #[error(transparent)]
    NotText(#[from] FormatError),
}

/// Reads a whole file as UTF-8 text (the path, displayed, names it in messages).
pub fn read_text(path: &Path) -> Result<String, ReadError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
        file: file.clone(),
        source,
    })?;
    Ok(text_from_bytes(bytes, &file)?)
}

/// The bytes of `file` as text, or an error at the line and column of the
/// first byte that is not UTF-8.
pub fn text_from_bytes(bytes: Vec<u8>, file: &str) -> Result<String, FormatError> {
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        // `valid_up_to` ends on a character boundary, so the prefix is text.
        let prefix = std::str::from_utf8(valid).unwrap_or_default();
        let line = prefix.matches('\n').count() as u64 + 1;
        let last_line = prefix.rsplit('\n').next().unwrap_or_default();
        let column = last_line.chars().count() as u64 + 1;
        FormatError::at_column(file, line, column, "not valid UTF-8")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn place(bytes: &[u8]) -> (Option<u64>, Option<u64>, String) {
        let e = text_from_bytes(bytes.to_vec(), "m.csv").unwrap_err();
        (e.line, e.column, e.to_string())
    }

    #[test]
    fn an_invalid_byte_is_placed_by_line_and_column() {
        // Line 3, after "P1,2," (5 characters): column 6.
        let (line, column, message) = place(b"point,cycle\nP1,1\nP1,2,\xff,0\n");
        assert_eq!((line, column), (Some(3), Some(6)));
        assert_eq!(message, "m.csv:3:6: not valid UTF-8");
        // The first byte of the file.
        assert_eq!(place(b"\xfeabc").2, "m.csv:1:1: not valid UTF-8");
        // CRLF line ends: the CR belongs to the line before.
        assert_eq!(place(b"a\r\nb\r\n\x80").2, "m.csv:3:1: not valid UTF-8");
        // A truncated multi-byte sequence at the end of the file.
        assert_eq!(place(b"x\ny\xe2\x82").2, "m.csv:2:2: not valid UTF-8");
    }

    #[test]
    fn columns_count_characters_not_bytes() {
        // "µm," is 3 characters but 4 bytes; a BOM is one character.
        let (_, column, _) = place(
            "\u{feff}a\nµm,"
                .bytes()
                .chain([0xc0])
                .collect::<Vec<_>>()
                .as_slice(),
        );
        assert_eq!(column, Some(4));
        let text = "\u{feff}µm,x\r\n".to_string();
        assert_eq!(
            text_from_bytes(text.clone().into_bytes(), "m.csv").unwrap(),
            text
        );
    }

    #[test]
    fn read_text_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.json");
        std::fs::write(&path, b"{\"format\":1,\n \"x\":\"\xff\"}").unwrap();
        let e = read_text(&path).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("{}:2:7: not valid UTF-8", path.display())
        );
        assert!(matches!(e, ReadError::NotText(_)));
        let missing = dir.path().join("missing.json");
        let e = read_text(&missing).unwrap_err();
        assert!(matches!(e, ReadError::Io { .. }), "{e}");
        assert!(e.to_string().ends_with("missing.json"), "{e}");
        std::fs::write(&path, "ok").unwrap();
        assert_eq!(read_text(&path).unwrap(), "ok");
    }
}
