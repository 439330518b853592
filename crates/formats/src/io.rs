//! Reading files that may be gzip-compressed.

use crate::error::FormatError;
use flate2::read::MultiGzDecoder;
use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

/// The most bytes a (possibly decompressed) input may expand to: a guard against
/// decompression bombs, far above any mesh a CPU renderer can hold.
pub const MAX_INPUT_BYTES: u64 = 8 << 30;

/// Whether `path` ends in `.gz`.
#[must_use]
pub fn is_gzip(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("gz"))
}

/// The extension that says what the file is, looking through a trailing `.gz`
/// (`dragon.ply.gz` → `ply`), lower-cased.
#[must_use]
pub fn format_extension(path: &Path) -> Option<String> {
    let inner = if is_gzip(path) { Path::new(path.file_stem()?) } else { path };
    inner.extension().map(|e| e.to_string_lossy().to_ascii_lowercase())
}

/// A buffered reader over the file, decompressing `.gz` files as they are read.
///
/// # Errors
/// The file cannot be opened.
pub fn open(path: &Path) -> Result<Box<dyn BufRead>, FormatError> {
    let file = File::open(path).map_err(|e| FormatError::io(path, &e))?;
    if is_gzip(path) {
        Ok(Box::new(BufReader::new(MultiGzDecoder::new(file).take(MAX_INPUT_BYTES))))
    } else {
        Ok(Box::new(BufReader::new(file)))
    }
}

/// The whole file as bytes, decompressed if it is `.gz`.
///
/// # Errors
/// The file cannot be read, is corrupt gzip, or expands past [`MAX_INPUT_BYTES`].
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, FormatError> {
    let mut out = Vec::new();
    open(path)?.read_to_end(&mut out).map_err(|e| FormatError::io(path, &e))?;
    if out.len() as u64 >= MAX_INPUT_BYTES {
        return Err(FormatError::invalid(path, format!("expands to more than {MAX_INPUT_BYTES} bytes")));
    }
    Ok(out)
}

/// The whole file as UTF-8 text, decompressed if it is `.gz`.
///
/// # Errors
/// As [`read_bytes`], or the text is not UTF-8.
pub fn read_text(path: &Path) -> Result<String, FormatError> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let text = String::from_utf8_lossy(good);
        FormatError::at(
            crate::error::Location::from_offset(path, &text, good.len()),
            "the file is not valid UTF-8 text",
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extensions_look_through_gz() {
        assert_eq!(format_extension(Path::new("a/dragon.PLY.gz")).as_deref(), Some("ply"));
        assert_eq!(format_extension(Path::new("bunny.obj")).as_deref(), Some("obj"));
        assert_eq!(format_extension(Path::new("noext")), None);
        assert!(is_gzip(Path::new("x.GZ")));
    }
}
