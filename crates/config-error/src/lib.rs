//! Configuration errors that name the file, the dotted key, the line and the column —
//! written once for both programs (the RCS's `config/rcs.toml` + arm file and the OCU's
//! `config/ocu.toml`).
//!
//! Every octarm config is parsed in two stages: TOML → raw serde structs whose values are
//! wrapped in [`toml::Spanned`] (so each remembers its byte range), then a checked, typed
//! config. This crate is the part both stages share:
//!
//! - [`ConfigError`]: the one error type, printed as `file:line:col: `key`: message`;
//! - [`Ctx`]: one file being validated; [`Ctx::at`] turns a span into an error,
//!   [`Ctx::toml_error`] turns a TOML/serde error into one with its dotted key recovered;
//! - [`line_col`] and [`key_at`]: byte offset → 1-based line/column, and → dotted key
//!   (`watchdog.stale_ms`, `section[1].length_max_m`);
//! - bounds helpers ([`pos`], [`opt_in`], [`opt_pos_at_most`], [`opt_int`], [`int`]) that
//!   check a value and name it when it is out of range.
//!
//! Why not a kept crate: `toml`'s own errors carry the span but print a multi-line snippet
//! and no dotted key, and validation errors (a value in range for serde but not for the
//! arm) never pass through serde at all; `serde_path_to_error` recovers the key path of
//! serde errors only, and `miette`/`annotate-snippets` render reports rather than the one-line
//! `file:line:col: key: message` form the programs, their tests and `docs/` promise. What is
//! left is ~200 lines of span arithmetic, kept here once.
//!
//! ```
//! use config_error::{Ctx, opt_in};
//! use std::path::Path;
//!
//! #[derive(serde::Deserialize)]
//! struct Raw { rate_hz: Option<toml::Spanned<f64>> }
//!
//! let src = "# loop\nrate_hz = 9000.0\n";
//! let ctx = Ctx { file: Path::new("rcs.toml"), src };
//! let raw: Raw = ctx.parse().unwrap();
//! let e = opt_in(ctx, "rate_hz", raw.rate_hz.as_ref(), 500.0, 1.0, 5000.0).unwrap_err();
//! assert_eq!(e.to_string(), "rcs.toml:2:11: `rate_hz`: must be within [1, 5000], got 9000");
//! assert_eq!((e.key(), e.line()), (Some("rate_hz"), Some(2)));
//! ```

use std::ops::Range;
use std::path::{Path, PathBuf};

use toml::Spanned;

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
        /// 1-based column (in characters).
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

/// Reads a config file, naming it if it cannot be read.
pub fn read(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// One file being validated: turns spans into lines and builds errors.
#[derive(Debug, Clone, Copy)]
pub struct Ctx<'a> {
    /// The file, as it is to be named in errors.
    pub file: &'a Path,
    /// Its text.
    pub src: &'a str,
}

impl Ctx<'_> {
    /// An error at `span` for `key`.
    #[must_use]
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

    /// Parses the text into raw serde structs (stage one).
    pub fn parse<T: serde::de::DeserializeOwned>(&self) -> Result<T, ConfigError> {
        toml::from_str(self.src).map_err(|e| self.toml_error(&e))
    }

    /// A toml/serde error, with the key recovered from its span (and from the message, for
    /// a missing or unknown field).
    #[must_use]
    pub fn toml_error(&self, e: &toml::de::Error) -> ConfigError {
        let message = e.message().trim().to_string();
        let span = e.span().unwrap_or(0..0);
        let mut key = key_at(self.src, span.start);
        if let Some(missing) = between(&message, "missing field `", "`") {
            // toml gives a missing top-level field the empty span at 0, a missing field of
            // a table the table's span.
            key = if span == (0..0) {
                missing.to_string()
            } else {
                join(&key, missing)
            };
        } else if let Some(unknown) = between(&message, "unknown field `", "`")
            && !key.ends_with(unknown)
        {
            key = join(&key, unknown);
        }
        self.at(&key, span, message)
    }
}

fn join(table: &str, key: &str) -> String {
    if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    }
}

fn between<'m>(s: &'m str, start: &str, end: &str) -> Option<&'m str> {
    let i = s.find(start)? + start.len();
    let j = s[i..].find(end)? + i;
    Some(&s[i..j])
}

/// 1-based line and column (in characters) of byte `offset` in `src`. An offset past the
/// end means the end; one inside a character means that character.
#[must_use]
pub fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(src.len());
    while !src.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &src[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// The dotted key path of the value (or key, or table header) at byte `offset`: the
/// innermost `[table]` / `[[array]]` header above it (arrays get their index) joined with
/// the key on that line. Empty at the top level outside any key.
#[must_use]
pub fn key_at(src: &str, offset: usize) -> String {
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
            return join(&header, key);
        }
        pos = end;
    }
    header
}

/// A bound as written: one that is exactly an `f32` (e.g. from an `f32` constant) prints
/// as that `f32`, so `0.9_f32` reads `0.9`, not `0.8999999761581421`.
fn bound(x: f64) -> String {
    #[allow(clippy::cast_possible_truncation)]
    let narrow = x as f32;
    if f64::from(narrow) == x {
        narrow.to_string()
    } else {
        x.to_string()
    }
}

/// A finite value > 0.
pub fn pos(ctx: Ctx<'_>, key: &str, v: &Spanned<f64>) -> Result<f64, ConfigError> {
    let x = *v.get_ref();
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(ctx.at(
            key,
            v.span(),
            format!("must be a finite number > 0, got {x}"),
        ))
    }
}

/// An optional finite value in `[lo, hi]`, `default` when absent.
pub fn opt_in(
    ctx: Ctx<'_>,
    key: &str,
    v: Option<&Spanned<f64>>,
    default: f64,
    lo: f64,
    hi: f64,
) -> Result<f64, ConfigError> {
    let Some(v) = v else { return Ok(default) };
    let x = *v.get_ref();
    if x.is_finite() && x >= lo && x <= hi {
        Ok(x)
    } else {
        Err(ctx.at(
            key,
            v.span(),
            format!("must be within [{}, {}], got {x}", bound(lo), bound(hi)),
        ))
    }
}

/// An optional finite value in `(0, hi]`, `default` when absent.
pub fn opt_pos_at_most(
    ctx: Ctx<'_>,
    key: &str,
    v: Option<&Spanned<f64>>,
    default: f64,
    hi: f64,
) -> Result<f64, ConfigError> {
    let Some(v) = v else { return Ok(default) };
    let x = *v.get_ref();
    if x.is_finite() && x > 0.0 && x <= hi {
        Ok(x)
    } else {
        Err(ctx.at(
            key,
            v.span(),
            format!("must be within (0, {}], got {x}", bound(hi)),
        ))
    }
}

/// An optional integer in `[lo, hi]`, `default` when absent.
pub fn opt_int(
    ctx: Ctx<'_>,
    key: &str,
    v: Option<&Spanned<i64>>,
    default: i64,
    lo: i64,
    hi: i64,
) -> Result<i64, ConfigError> {
    int(ctx, key, v, default, lo, hi)
}

/// An optional integer in `[lo, hi]` that also fits `T`, `default` when absent.
pub fn int<T: TryFrom<i64>>(
    ctx: Ctx<'_>,
    key: &str,
    v: Option<&Spanned<i64>>,
    default: T,
    lo: i64,
    hi: i64,
) -> Result<T, ConfigError> {
    let Some(v) = v else { return Ok(default) };
    let x = *v.get_ref();
    if (lo..=hi).contains(&x)
        && let Ok(t) = T::try_from(x)
    {
        return Ok(t);
    }
    Err(ctx.at(
        key,
        v.span(),
        format!("must be an integer within [{lo}, {hi}], got {x}"),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn line_and_column() {
        let s = "a = 1\nbb = 2\n";
        assert_eq!(line_col(s, 0), (1, 1));
        assert_eq!(line_col(s, 6), (2, 1));
        assert_eq!(line_col(s, 11), (2, 6));
        assert_eq!(line_col(s, 999), (3, 1));
        // Columns count characters; an offset inside one means that character.
        let u = "k = \"äö\"x";
        assert_eq!(line_col(u, u.find('x').unwrap()), (1, 9));
        assert_eq!(line_col(u, 6), (1, 6));
    }

    #[test]
    fn keys_from_offsets() {
        let s = "arm = \"x\"\n[watchdog]\nstale_ms = 5\n[[section]]\nr = 1\n[[section]]\nr = 2\n";
        assert_eq!(key_at(s, 2), "arm");
        assert_eq!(key_at(s, s.find("stale").unwrap() + 3), "watchdog.stale_ms");
        assert_eq!(key_at(s, s.rfind("r = 2").unwrap() + 4), "section[1].r");
        assert_eq!(key_at(s, s.find("r = 1").unwrap()), "section[0].r");
        assert_eq!(key_at(s, s.find("[watchdog]").unwrap()), "watchdog");
        assert_eq!(key_at("# only a comment\n", 3), "");
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Raw {
        name: Spanned<String>,
        gain: Option<Spanned<f64>>,
        count: Option<Spanned<i64>>,
    }

    fn ctx(src: &str) -> Ctx<'_> {
        Ctx {
            file: Path::new("t.toml"),
            src,
        }
    }

    #[test]
    fn serde_errors_name_missing_unknown_and_mistyped_keys() {
        let e = ctx("gain = 1.0\n").parse::<Raw>().unwrap_err();
        assert_eq!(e.key(), Some("name"), "{e}");
        let e = ctx("name = \"a\"\n\ngian = 1.0\n")
            .parse::<Raw>()
            .unwrap_err();
        assert_eq!((e.key(), e.line()), (Some("gian"), Some(3)), "{e}");
        let e = ctx("name = \"a\"\ngain = \"x\"\n")
            .parse::<Raw>()
            .unwrap_err();
        assert_eq!((e.key(), e.line()), (Some("gain"), Some(2)), "{e}");
        assert!(e.to_string().starts_with("t.toml:2:"), "{e}");
    }

    #[test]
    fn bounds_name_key_and_print_bounds_as_written() {
        let src = "name = \"a\"\ngain = 0.95\ncount = 7\n";
        let c = ctx(src);
        let raw: Raw = c.parse().unwrap();
        let g = raw.gain.as_ref();
        let e = opt_in(c, "gain", g, 0.1, 0.0, f64::from(0.9_f32)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.toml:2:8: `gain`: must be within [0, 0.9], got 0.95"
        );
        assert_eq!(opt_in(c, "gain", g, 0.1, 0.0, 1.0).unwrap(), 0.95);
        assert_eq!(opt_in(c, "gain", None, 0.1, 0.0, 1.0).unwrap(), 0.1);
        assert!(opt_pos_at_most(c, "gain", g, 1.0, 0.5).is_err());
        assert_eq!(opt_pos_at_most(c, "gain", g, 1.0, 1.0).unwrap(), 0.95);
        let n = raw.count.as_ref();
        assert_eq!(opt_int(c, "count", n, 0, 0, 7).unwrap(), 7);
        let e = int::<u8>(c, "count", n, 0, 0, 6).unwrap_err();
        assert_eq!((e.key(), e.line()), (Some("count"), Some(3)));
        assert!(int::<u8>(c, "count", n, 0, 0, 1000).is_ok());
        assert!(pos(c, "name", &Spanned::new(0..0, 0.0)).is_err());
    }

    #[test]
    fn read_names_the_path() {
        let e = read(Path::new("/nonexistent/x.toml")).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("/nonexistent/x.toml: cannot read"),
            "{e}"
        );
        assert_eq!(e.key(), None);
    }

    proptest! {
        /// Any offset into any text gives a position inside the text, and never panics.
        #[test]
        fn positions_stay_inside_the_text(src in "\\PC{0,80}(\n\\PC{0,20}){0,4}", off in 0usize..200) {
            let (line, col) = line_col(&src, off);
            prop_assert!(line >= 1 && line <= src.lines().count().max(1) + 1);
            prop_assert!(col >= 1);
            let _ = key_at(&src, off);
        }
    }
}
