//! Configuration errors that name the file, the dotted key and the line.

use std::ops::Range;
use std::path::{Path, PathBuf};

/// Why a configuration could not be used. Every variant names the file; an invalid value
/// also names its dotted key (`watchdog.stale_ms`, `section[1].length_max_m`) and its
/// 1-based line and column.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{}: cannot read config file: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The file parsed badly or holds a value that is out of range.
    #[error("{}:{line}:{column}: `{key}`: {message}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Dotted key of the offending value (empty when the file as a whole is wrong).
        key: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong, and what would be right.
        message: String,
    },
}

impl ConfigError {
    /// The dotted key, if this is an [`ConfigError::Invalid`].
    #[must_use]
    pub fn key(&self) -> Option<&str> {
        match self {
            Self::Invalid { key, .. } => Some(key),
            Self::Read { .. } => None,
        }
    }

    /// The 1-based line, if this is an [`ConfigError::Invalid`].
    #[must_use]
    pub fn line(&self) -> Option<usize> {
        match self {
            Self::Invalid { line, .. } => Some(*line),
            Self::Read { .. } => None,
        }
    }
}

/// One file being validated: turns spans into lines and builds errors.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ctx<'a> {
    pub file: &'a Path,
    pub src: &'a str,
}

impl Ctx<'_> {
    /// An error at `span` for `key`.
    pub fn at(&self, key: &str, span: Range<usize>, message: impl Into<String>) -> ConfigError {
        let (line, column) = line_col(self.src, span.start);
        ConfigError::Invalid {
            file: self.file.to_path_buf(),
            key: key.to_string(),
            line,
            column,
            message: message.into(),
        }
    }

    /// A toml/serde error, with the key recovered from its span.
    pub fn toml_error(&self, e: &toml::de::Error) -> ConfigError {
        let message = e.message().trim().to_string();
        let span = e.span().unwrap_or(0..0);
        let mut key = key_at(self.src, span.start);
        if let Some(missing) = between(&message, "missing field `", "`") {
            key = if key.is_empty() {
                missing.to_string()
            } else {
                format!("{key}.{missing}")
            };
        } else if let Some(unknown) = between(&message, "unknown field `", "`")
            && !key.ends_with(unknown)
        {
            key = if key.is_empty() {
                unknown.to_string()
            } else {
                format!("{key}.{unknown}")
            };
        }
        self.at(&key, span, message)
    }
}

fn between<'m>(s: &'m str, start: &str, end: &str) -> Option<&'m str> {
    let i = s.find(start)? + start.len();
    let j = s[i..].find(end)? + i;
    Some(&s[i..j])
}

/// 1-based line and column of byte `offset` in `src`.
pub(crate) fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = src.get(..offset).unwrap_or(src);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// The dotted key path of the value (or key, or table header) at byte `offset`: the
/// innermost `[table]` / `[[array]]` header above it (arrays get their index) joined with
/// the key on that line.
pub(crate) fn key_at(src: &str, offset: usize) -> String {
    let mut header = String::new();
    let mut counts: Vec<(String, usize)> = Vec::new();
    let mut pos = 0;
    for line in src.split_inclusive('\n') {
        let end = pos + line.len();
        let t = line.trim();
        let is_header = t.starts_with('[');
        if is_header {
            let array = t.starts_with("[[");
            let name: String = t
                .trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim()
                .to_string();
            header = if array {
                let n = match counts.iter_mut().find(|(k, _)| *k == name) {
                    Some((_, n)) => {
                        *n += 1;
                        *n
                    }
                    None => {
                        counts.push((name.clone(), 0));
                        0
                    }
                };
                format!("{name}[{n}]")
            } else {
                name
            };
        }
        if offset < end || end == src.len() {
            if is_header || t.starts_with('#') {
                return header;
            }
            let key = line
                .split('=')
                .next()
                .unwrap_or("")
                .trim()
                .trim_matches('"');
            if !line.contains('=') || key.is_empty() {
                return header;
            }
            return if header.is_empty() {
                key.to_string()
            } else {
                format!("{header}.{key}")
            };
        }
        pos = end;
    }
    header
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column() {
        let s = "a = 1\nbb = 2\n";
        assert_eq!(line_col(s, 0), (1, 1));
        assert_eq!(line_col(s, 6), (2, 1));
        assert_eq!(line_col(s, 11), (2, 6));
        assert_eq!(line_col(s, 999), (3, 1));
    }

    #[test]
    fn keys_from_offsets() {
        let s = "arm = \"x\"\n[watchdog]\nstale_ms = 5\n[[section]]\nr = 1\n[[section]]\nr = 2\n";
        assert_eq!(key_at(s, 2), "arm");
        assert_eq!(key_at(s, s.find("stale").unwrap() + 3), "watchdog.stale_ms");
        assert_eq!(key_at(s, s.rfind("r = 2").unwrap() + 4), "section[1].r");
        assert_eq!(key_at(s, s.find("r = 1").unwrap()), "section[0].r");
        assert_eq!(key_at(s, s.find("[watchdog]").unwrap()), "watchdog");
    }
}
