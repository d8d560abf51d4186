//! Reading the text files people write or export by hand (session, model, pipeline and
//! simulation TOML, URDF, DH tables): errors that say what is wrong with the file rather
//! than what the operating system said.
//!
//! - a missing file, or a folder where a file was expected, is named as such;
//! - a file larger than [`MAX_TEXT_BYTES`] is refused before it is read (a log or a
//!   recording named where a configuration was expected);
//! - a UTF-8 byte-order mark (Windows editors write one) is dropped;
//! - UTF-16 (a byte-order mark FF FE / FE FF) and binary files are recognised and named;
//! - bytes that are not UTF-8 are reported with their line and column.
//!
//! The errors are [`std::io::Error`]s with a message, so that every loader keeps its own
//! error type, which already prefixes the path.

use std::io::{Error, ErrorKind};
use std::path::Path;

/// The largest configuration file poecal reads (16 MiB): far above any real session, model,
/// pipeline or URDF file.
pub const MAX_TEXT_BYTES: u64 = 16 << 20;

/// The UTF-8 byte-order mark.
pub const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

/// Reads a text file (`what` names its role in messages, e.g. "session file"): see the
/// module documentation for what is checked. A UTF-8 byte-order mark is removed.
pub fn read_text(path: &Path, what: &str) -> Result<String, Error> {
    let meta = std::fs::metadata(path).map_err(|e| open_error(e, what))?;
    if meta.is_dir() {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            format!("is a folder, not a {what}"),
        ));
    }
    if meta.len() > MAX_TEXT_BYTES {
        return Err(Error::new(
            ErrorKind::InvalidData,
            format!(
                "{} bytes is too large for a {what} (at most {} MiB); is it the right file?",
                meta.len(),
                MAX_TEXT_BYTES >> 20
            ),
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| open_error(e, what))?;
    decode(&bytes, what)
        .map(|s| s.to_string())
        .map_err(|m| Error::new(ErrorKind::InvalidData, m))
}

/// The error of opening or reading a file, worded for a user.
pub fn open_error(e: Error, what: &str) -> Error {
    let msg = match e.kind() {
        ErrorKind::NotFound => format!("no such file (the {what})"),
        ErrorKind::PermissionDenied => format!("permission denied (the {what} cannot be read)"),
        _ => return e,
    };
    Error::new(e.kind(), msg)
}

/// The text of `bytes` without a UTF-8 byte-order mark, or a message saying why it is not
/// UTF-8 text (UTF-16, a known binary format, or the line and column of the first bad byte).
pub fn decode<'a>(bytes: &'a [u8], what: &str) -> Result<&'a str, String> {
    let body = bytes.strip_prefix(UTF8_BOM).unwrap_or(bytes);
    if let Some(kind) = binary_kind(bytes) {
        return Err(format!("this is {kind}, not a {what} (text)"));
    }
    std::str::from_utf8(body).map_err(|e| {
        let at = e.valid_up_to();
        let (line, col) = line_col(&body[..at]);
        format!(
            "line {line}, column {col}: byte 0x{:02X} is not UTF-8; save the {what} as UTF-8",
            body[at]
        )
    })
}

/// What a file that is not text is, from its first bytes (UTF-16 byte-order marks and the
/// binary formats someone might point a path at).
pub fn binary_kind(bytes: &[u8]) -> Option<&'static str> {
    const MAGIC: &[(&[u8], &str)] = &[
        (
            b"\xFF\xFE",
            "UTF-16 text (byte-order mark FF FE): convert it to UTF-8, e.g. iconv -f UTF-16 -t UTF-8",
        ),
        (
            b"\xFE\xFF",
            "UTF-16 text (byte-order mark FE FF): convert it to UTF-8, e.g. iconv -f UTF-16 -t UTF-8",
        ),
        (b"PAR1", "a Parquet file"),
        (b"PK\x03\x04", "a ZIP archive (an .xlsx workbook?)"),
        (b"\x1F\x8B", "a gzip file: decompress it first"),
        (b"\xD0\xCF\x11\xE0", "an old Office document (.xls?)"),
        (b"\x7FELF", "an executable"),
    ];
    MAGIC.iter().find(|(m, _)| bytes.starts_with(m)).map(|(_, k)| *k)
}

/// 1-based line and column (in characters) just after `prefix`.
fn line_col(prefix: &[u8]) -> (usize, usize) {
    let line_start = prefix.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let line = prefix.iter().filter(|&&b| b == b'\n').count() + 1;
    let col = String::from_utf8_lossy(&prefix[line_start..]).chars().count() + 1;
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bom_is_dropped_and_bad_bytes_are_located() {
        assert_eq!(decode(b"\xEF\xBB\xBFa = 1\n", "session file").unwrap(), "a = 1\n");
        let e = decode(b"a = 1\nb = \"x\xFFy\"\n", "session file").unwrap_err();
        assert!(e.starts_with("line 2, column 7: byte 0xFF"), "{e}");
        let e = decode(b"\xFF\xFEa\0", "model file").unwrap_err();
        assert!(e.contains("UTF-16"), "{e}");
        assert!(
            decode(b"PAR1\0\0", "session file")
                .unwrap_err()
                .contains("Parquet")
        );
    }

    #[test]
    fn missing_files_folders_and_huge_files_are_named() {
        let d = std::env::temp_dir().join(format!("poecal-textfile-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let e = read_text(&d.join("nope.toml"), "model file").unwrap_err();
        assert_eq!(e.to_string(), "no such file (the model file)");
        let e = read_text(&d, "model file").unwrap_err();
        assert_eq!(e.to_string(), "is a folder, not a model file");
        let big = d.join("big.toml");
        let f = std::fs::File::create(&big).unwrap();
        f.set_len(MAX_TEXT_BYTES + 1).unwrap();
        let e = read_text(&big, "pipeline file").unwrap_err().to_string();
        assert!(e.contains("too large for a pipeline file"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
