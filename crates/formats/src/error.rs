//! Errors that say where: file, line and column, and what was expected.

use std::fmt;
use std::path::{Path, PathBuf};

/// A position in a text file, 1-based.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The file.
    pub file: PathBuf,
    /// The line, from 1.
    pub line: usize,
    /// The column in characters, from 1; 0 when only the line is known.
    pub column: usize,
}

impl Location {
    /// The location of byte `offset` in `text`.
    #[must_use]
    pub fn from_offset(file: &Path, text: &str, offset: usize) -> Self {
        let offset = offset.min(text.len());
        let before = text.get(..offset).unwrap_or(text);
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = before[line_start..].chars().count() + 1;
        Self { file: file.to_path_buf(), line, column }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.column > 0 {
            write!(f, "{}:{}:{}", self.file.display(), self.line, self.column)
        } else {
            write!(f, "{}:{}", self.file.display(), self.line)
        }
    }
}

/// A file could not be read, parsed or turned into a scene.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FormatError {
    /// The file could not be opened or read.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        message: String,
    },
    /// Something at a known place in a text file is wrong.
    #[error("{location}: {message}")]
    Syntax {
        /// Where.
        location: Location,
        /// What was wrong and what was expected.
        message: String,
    },
    /// The file is wrong in a way that has no single position (a binary file, say).
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl FormatError {
    /// An error at `location`.
    pub fn at(location: Location, message: impl Into<String>) -> Self {
        Self::Syntax { location, message: message.into() }
    }

    /// An error about `path` as a whole.
    pub fn invalid(path: &Path, message: impl Into<String>) -> Self {
        Self::Invalid { path: path.to_path_buf(), message: message.into() }
    }

    /// An I/O error on `path`.
    pub fn io(path: &Path, err: &std::io::Error) -> Self {
        let message = match err.kind() {
            std::io::ErrorKind::NotFound => "file not found".to_owned(),
            std::io::ErrorKind::PermissionDenied => "permission denied".to_owned(),
            _ => err.to_string(),
        };
        Self::Io { path: path.to_path_buf(), message }
    }
}

/// Non-fatal findings of a reader (an ignored statement, dropped geometry), for the
/// caller to show. Libraries do not print.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Warnings(pub Vec<String>);

impl Warnings {
    /// Records a warning.
    pub fn push(&mut self, w: impl Into<String>) {
        self.0.push(w.into());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_become_lines_and_columns() {
        let text = "a = 1\nbé = \"x\"\n";
        let p = Path::new("s.toml");
        assert_eq!(Location::from_offset(p, text, 0).to_string(), "s.toml:1:1");
        // The column counts characters, not bytes: 'é' is two bytes.
        let off = text.find('=').unwrap();
        let off2 = text[off + 1..].find('=').unwrap() + off + 1;
        assert_eq!(Location::from_offset(p, text, off2).to_string(), "s.toml:2:4");
        assert_eq!(Location::from_offset(p, text, 10_000).line, 3);
    }
}
