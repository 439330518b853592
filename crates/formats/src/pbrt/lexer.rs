//! Tokens of the pbrt-v4 scene format (pbrt-v4 User's Guide, "Scene file format"):
//! quoted strings, numbers, brackets and bare words, with `#` comments to the end of the
//! line. Every token remembers its byte offset, for file:line:col messages.

use crate::error::{FormatError, Location};
use std::path::Path;

/// A token's kind and text.
#[derive(Clone, Debug, PartialEq)]
pub enum Tok {
    /// A bare word: a statement name, `true` or `false`.
    Word(String),
    /// A quoted string, unescaped.
    Str(String),
    /// A number.
    Num(f64),
    /// `[`.
    Open,
    /// `]`.
    Close,
}

/// A token and where it starts.
#[derive(Clone, Debug, PartialEq)]
pub struct Token {
    /// What it is.
    pub tok: Tok,
    /// Its byte offset in the file.
    pub offset: usize,
}

/// Splits `text` (the contents of `path`) into tokens.
///
/// # Errors
/// An unterminated string, a malformed number, or a character that starts no token, at its
/// position.
pub fn tokenize(path: &Path, text: &str) -> Result<Vec<Token>, FormatError> {
    let bytes = text.as_bytes();
    let err = |offset: usize, msg: String| FormatError::at(Location::from_offset(path, text, offset), msg);
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        match c {
            b' ' | b'\t' | b'\r' | b'\n' => i += 1,
            b'#' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'[' => {
                out.push(Token { tok: Tok::Open, offset: i });
                i += 1;
            }
            b']' => {
                out.push(Token { tok: Tok::Close, offset: i });
                i += 1;
            }
            b'"' => {
                let start = i;
                i += 1;
                let mut s = String::new();
                loop {
                    let Some(&b) = bytes.get(i) else {
                        return Err(err(start, "unterminated string (expected a closing \")".into()));
                    };
                    match b {
                        b'"' => {
                            i += 1;
                            break;
                        }
                        b'\n' => {
                            return Err(err(
                                start,
                                "unterminated string (expected a closing \" before the end of the line)"
                                    .into(),
                            ));
                        }
                        b'\\' => {
                            let Some(e) = text.get(i + 1..).and_then(|t| t.chars().next()) else {
                                return Err(err(start, "unterminated string (expected a closing \")".into()));
                            };
                            s.push(match e {
                                'n' => '\n',
                                't' => '\t',
                                'b' => '\u{8}',
                                'f' => '\u{c}',
                                'r' => '\r',
                                other => other,
                            });
                            // The escaped character may be several bytes long (found by fuzzing).
                            i += 1 + e.len_utf8();
                        }
                        _ => {
                            // Copy one UTF-8 character.
                            let ch_len = text[i..].chars().next().map_or(1, char::len_utf8);
                            s.push_str(&text[i..i + ch_len]);
                            i += ch_len;
                        }
                    }
                }
                out.push(Token { tok: Tok::Str(s), offset: start });
            }
            b'-' | b'+' | b'.' | b'0'..=b'9' => {
                let start = i;
                while i < bytes.len() && matches!(bytes[i], b'-' | b'+' | b'.' | b'0'..=b'9' | b'e' | b'E') {
                    i += 1;
                }
                let s = &text[start..i];
                let v: f64 =
                    s.parse().map_err(|_| err(start, format!("expected a number, found \"{s}\"")))?;
                out.push(Token { tok: Tok::Num(v), offset: start });
            }
            b'a'..=b'z' | b'A'..=b'Z' | b'_' => {
                let start = i;
                while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                    i += 1;
                }
                out.push(Token { tok: Tok::Word(text[start..i].to_owned()), offset: start });
            }
            _ => {
                let ch = text[i..].chars().next().unwrap_or('?');
                return Err(err(i, format!("unexpected character '{ch}'")));
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toks(s: &str) -> Vec<Tok> {
        tokenize(Path::new("t.pbrt"), s).unwrap().into_iter().map(|t| t.tok).collect()
    }

    #[test]
    fn statements_parameters_and_comments() {
        assert_eq!(
            toks("Shape \"sphere\" \"float radius\" [ 2.5e-1 ] # a comment\nWorldBegin"),
            vec![
                Tok::Word("Shape".into()),
                Tok::Str("sphere".into()),
                Tok::Str("float radius".into()),
                Tok::Open,
                Tok::Num(0.25),
                Tok::Close,
                Tok::Word("WorldBegin".into())
            ]
        );
        assert_eq!(toks("\"a\\\"b\\n\""), vec![Tok::Str("a\"b\n".into())]);
        assert_eq!(toks("-1 +2 .5"), vec![Tok::Num(-1.0), Tok::Num(2.0), Tok::Num(0.5)]);
        // An escaped multi-byte character (found by fuzzing: it split a character).
        assert_eq!(toks("\"a\\é\""), vec![Tok::Str("aé".into())]);
    }

    #[test]
    fn errors_are_located() {
        let e = tokenize(Path::new("t.pbrt"), "Shape \"sphere\n").unwrap_err().to_string();
        assert_eq!(e, "t.pbrt:1:7: unterminated string (expected a closing \" before the end of the line)");
        let e = tokenize(Path::new("t.pbrt"), "Translate 1 2 3-\n").unwrap_err().to_string();
        assert!(e.starts_with("t.pbrt:1:15: expected a number"), "{e}");
        let e = tokenize(Path::new("t.pbrt"), "WorldBegin\n  @").unwrap_err().to_string();
        assert_eq!(e, "t.pbrt:2:3: unexpected character '@'");
    }
}
