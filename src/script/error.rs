//! Script errors as users see them: `file:line:col: message`, then the
//! offending source line with a caret under the column.

use rhai::{EvalAltResult, ParseError, Position};

/// What kind of failure ended a script.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The script does not parse.
    Parse,
    /// The script raised an error while running.
    Runtime,
    /// The user cancelled the run (Ctrl-C).
    Cancelled,
    /// The script file could not be read.
    Io,
}

/// A script failure located in its source.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScriptError {
    /// The kind of failure.
    pub kind: ErrorKind,
    /// The script's name (its path as given).
    pub file: String,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// 1-based column, when known.
    pub column: Option<usize>,
    /// What went wrong (innermost error first, then the call chain).
    pub message: String,
    /// The source line at `line`, when known.
    pub source_line: Option<String>,
}

impl std::fmt::Display for ScriptError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.render())
    }
}

impl std::error::Error for ScriptError {}

/// Cancellation surfaces in Rhai as this termination token.
pub(crate) const CANCELLED_TOKEN: &str = "cancelled by the user";

impl ScriptError {
    /// `file:line:col: message` followed by the source line and a caret.
    pub fn render(&self) -> String {
        let mut s = self.file.clone();
        if let Some(l) = self.line {
            s.push_str(&format!(":{l}"));
            if let Some(c) = self.column {
                s.push_str(&format!(":{c}"));
            }
        }
        s.push_str(": ");
        s.push_str(&self.message);
        if let (Some(src), Some(c)) = (&self.source_line, self.column) {
            let lead: String = src
                .chars()
                .take(c.saturating_sub(1))
                .map(|ch| if ch == '\t' { '\t' } else { ' ' })
                .collect();
            s.push_str(&format!("\n    {src}\n    {lead}^"));
        }
        s
    }

    /// A failure to read the script itself.
    pub fn io(file: &str, message: impl Into<String>) -> ScriptError {
        ScriptError {
            kind: ErrorKind::Io,
            file: file.to_string(),
            line: None,
            column: None,
            message: message.into(),
            source_line: None,
        }
    }

    fn located(kind: ErrorKind, file: &str, source: &str, pos: Position, message: String) -> Self {
        let line = pos.line();
        ScriptError {
            kind,
            file: file.to_string(),
            line,
            column: pos.position(),
            message,
            source_line: line
                .and_then(|l| source.lines().nth(l - 1))
                .map(str::to_string),
        }
    }

    /// A parse error of `source` (named `file`).
    pub fn from_parse(file: &str, source: &str, e: &ParseError) -> ScriptError {
        ScriptError::located(
            ErrorKind::Parse,
            file,
            source,
            e.position(),
            e.err_type().to_string(),
        )
    }

    /// A runtime error of `source` (named `file`). The position is the
    /// innermost one inside this script; errors inside functions and
    /// modules add "in call to ..." notes.
    pub fn from_eval(file: &str, source: &str, e: &EvalAltResult) -> ScriptError {
        let mut notes = Vec::new();
        let mut pos = e.position();
        let mut cur = e;
        let mut in_this_file = true;
        loop {
            match cur {
                EvalAltResult::ErrorInFunctionCall(name, src, inner, p) => {
                    if in_this_file && !p.is_none() {
                        pos = *p;
                    }
                    if !src.is_empty() && src != file {
                        in_this_file = false;
                    }
                    notes.push(format!("in call to `{name}`"));
                    cur = inner;
                }
                EvalAltResult::ErrorInModule(name, inner, p) => {
                    if in_this_file && !p.is_none() {
                        pos = *p;
                    }
                    in_this_file = false;
                    notes.push(format!("in module \"{name}\""));
                    cur = inner;
                }
                _ => break,
            }
        }
        if in_this_file && !cur.position().is_none() {
            pos = cur.position();
        } else if !in_this_file && let Some(line) = cur.position().line() {
            notes.insert(0, format!("at line {line} of the module"));
        }
        let kind = match cur {
            EvalAltResult::ErrorTerminated(t, _) if t.to_string() == CANCELLED_TOKEN => {
                ErrorKind::Cancelled
            }
            _ => ErrorKind::Runtime,
        };
        let mut message = describe(cur);
        if kind == ErrorKind::Cancelled {
            message = CANCELLED_TOKEN.to_string();
        }
        if !notes.is_empty() {
            message.push_str(&format!(" ({})", collapse(&notes).join(", ")));
        }
        ScriptError::located(kind, file, source, pos, message)
    }
}

/// The message of an error without its position.
fn describe(e: &EvalAltResult) -> String {
    match e {
        EvalAltResult::ErrorRuntime(v, _) => {
            if v.is_string() {
                v.to_string()
            } else {
                format!("runtime error: {v}")
            }
        }
        EvalAltResult::ErrorTooManyOperations(_) => {
            "too many operations: the script exceeded its operation budget (is there an endless loop? raise it with --max-operations)".into()
        }
        EvalAltResult::ErrorStackOverflow(_) => {
            "too many nested function calls (runaway recursion? raise it with --max-call-levels)".into()
        }
        // The memory check's message ([`super::Limits::check_memory`]).
        EvalAltResult::ErrorTerminated(token, _) if token.is_string() => token.to_string(),
        EvalAltResult::ErrorDataTooLarge(what, _) => {
            format!("{what} exceeds the sandbox limit (see --max-string-size, --max-array-size, --max-map-size)")
        }
        other => {
            let text = other.to_string();
            let pos = other.position();
            if pos.is_none() {
                text
            } else {
                let suffix = format!(" ({pos})");
                text.strip_suffix(&suffix).unwrap_or(&text).to_string()
            }
        }
    }
}

/// Runs of equal notes (deep recursion) shown once with a count.
fn collapse(notes: &[String]) -> Vec<String> {
    let mut out: Vec<(String, usize)> = Vec::new();
    for n in notes {
        match out.last_mut() {
            Some((last, k)) if last == n => *k += 1,
            _ => out.push((n.clone(), 1)),
        }
    }
    out.into_iter()
        .map(|(n, k)| if k > 1 { format!("{n} ×{k}") } else { n })
        .collect()
}
