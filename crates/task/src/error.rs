//! Error types: every rejection of a task file is a [`Diagnostic`] pointing at
//! a line and column of the source with the dotted field path.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// One precise complaint about a task file.
///
/// `Display` renders a single line:
/// `tasks/bad.toml:7:9: objects[1].shape: unknown value "cube"; allowed: one of "box", "cylinder", "bottle", "sphere"`
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    /// The task file (as given to the parser; only used for messages).
    pub path: PathBuf,
    /// 1-based line of the offending value, key or table header.
    pub line: usize,
    /// 1-based column (in characters) of the offending value, key or table header.
    pub column: usize,
    /// Dotted field path such as `objects[1].shape`, `steps[0].kind` or `<document>`.
    pub field: String,
    /// What is wrong.
    pub message: String,
    /// What would have been accepted, e.g. `one of "box", "cylinder"` or `a finite number > 0`.
    pub allowed: Option<String>,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}: {}",
            self.path.display(),
            self.line,
            self.column,
            self.field,
            self.message
        )?;
        if let Some(allowed) = &self.allowed {
            write!(f, "; allowed: {allowed}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostic {}

/// Why a task file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    /// The file could not be read.
    #[error("{}: cannot read task file: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The path is not a regular file.
    #[error("{}: is {kind}, not a task file (a regular TOML file)", path.display())]
    NotAFile { path: PathBuf, kind: &'static str },
    /// The file is larger than a task file can be.
    #[error("{}: larger than {limit} bytes, not a task file", path.display())]
    TooLarge { path: PathBuf, limit: u64 },
    /// The file was read but is not a valid task file.
    #[error("{0}")]
    Invalid(Box<Diagnostic>),
    /// The file does not validate against the JSON Schema (`at`: a JSON pointer to the value).
    #[error("{}: {at}: {message} (JSON Schema, schemas/task.schema.json)", path.display())]
    Schema {
        path: PathBuf,
        at: String,
        message: String,
    },
}

impl TaskError {
    /// The diagnostic, if this is a validation (not an I/O) error.
    pub fn diagnostic(&self) -> Option<&Diagnostic> {
        match self {
            TaskError::Invalid(d) => Some(d),
            TaskError::Io { .. }
            | TaskError::NotAFile { .. }
            | TaskError::TooLarge { .. }
            | TaskError::Schema { .. } => None,
        }
    }
}

impl From<Box<Diagnostic>> for TaskError {
    fn from(d: Box<Diagnostic>) -> Self {
        TaskError::Invalid(d)
    }
}

/// Source text plus file name: turns byte spans into diagnostics.
pub(crate) struct Ctx<'s> {
    pub(crate) src: &'s str,
    pub(crate) path: &'s Path,
}

impl Ctx<'_> {
    /// 1-based (line, column) of a byte offset; column counts characters.
    /// Never panics: offsets past the end are clamped.
    pub(crate) fn line_col(&self, offset: usize) -> (usize, usize) {
        let bytes = self.src.as_bytes();
        let offset = offset.min(bytes.len());
        let before = bytes.get(..offset).unwrap_or_default();
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        let line_start = before
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |p| p + 1);
        let column = match self.src.get(line_start..offset) {
            Some(s) => s.chars().count() + 1,
            None => offset.saturating_sub(line_start) + 1,
        };
        (line, column)
    }

    pub(crate) fn diag(
        &self,
        span: Range<usize>,
        field: impl Into<String>,
        message: impl Into<String>,
        allowed: Option<String>,
    ) -> Box<Diagnostic> {
        let (line, column) = self.line_col(span.start);
        let mut field = field.into();
        if field.is_empty() {
            field = "<document>".to_owned();
        }
        let mut message = message.into();
        if message.is_empty() {
            message = "invalid value".to_owned();
        }
        Box::new(Diagnostic {
            path: self.path.to_path_buf(),
            line,
            column,
            field,
            message: one_line(&message),
            allowed: allowed.map(|a| one_line(&a)),
        })
    }
}

/// Collapse any line breaks so `Display` stays on one line.
fn one_line(s: &str) -> String {
    if s.contains(['\n', '\r']) {
        s.split(['\n', '\r'])
            .map(str::trim)
            .filter(|p| !p.is_empty())
            .collect::<Vec<_>>()
            .join("; ")
    } else {
        s.to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_chars_and_clamps() {
        let ctx = Ctx {
            src: "ab\nc\u{e9}d\n",
            path: Path::new("x.toml"),
        };
        assert_eq!(ctx.line_col(0), (1, 1));
        assert_eq!(ctx.line_col(2), (1, 3));
        assert_eq!(ctx.line_col(3), (2, 1));
        // 'é' is two bytes; 'd' is the third character of line 2.
        assert_eq!(ctx.line_col(6), (2, 3));
        // Inside a multi-byte char: byte-based fallback, no panic.
        let _ = ctx.line_col(5);
        assert_eq!(ctx.line_col(10_000), (3, 1));
    }

    #[test]
    fn display_is_one_line() {
        let d = Diagnostic {
            path: PathBuf::from("tasks/bad.toml"),
            line: 7,
            column: 9,
            field: "objects[1].shape".into(),
            message: "unknown value \"cube\"".into(),
            allowed: Some(r#"one of "box", "cylinder", "bottle", "sphere""#.into()),
        };
        assert_eq!(
            d.to_string(),
            r#"tasks/bad.toml:7:9: objects[1].shape: unknown value "cube"; allowed: one of "box", "cylinder", "bottle", "sphere""#
        );
        let e = TaskError::Invalid(Box::new(d.clone()));
        assert_eq!(e.to_string(), d.to_string());
        assert_eq!(e.diagnostic(), Some(&d));
    }

    #[test]
    fn messages_are_flattened() {
        let ctx = Ctx {
            src: "",
            path: Path::new("x.toml"),
        };
        let d = ctx.diag(0..0, "", "a\nb", Some("c\r\nd".into()));
        assert_eq!(d.field, "<document>");
        assert_eq!(d.message, "a; b");
        assert_eq!(d.allowed.as_deref(), Some("c; d"));
        assert_eq!((d.line, d.column), (1, 1));
    }
}
