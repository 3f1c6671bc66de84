//! The interactive REPL — the only module that knows rustyline.
//!
//! [`Session`] holds the state that persists across inputs (scope,
//! functions, imported modules) and evaluates one input at a time; it has
//! no terminal code, so it is unit-tested directly. [`run`] drives it from
//! rustyline when stdin is a terminal (history, completion, multi-line
//! input while brackets are open) and from plain stdin lines otherwise
//! (pipes, tests).

use super::{
    ScriptContext, ScriptError, compile, create_engine, error::ErrorKind, scope_with_args,
};
use rhai::{AST, Dynamic, Engine, Position, Scope};
use rustyline::completion::{Completer, Pair};
use rustyline::error::ReadlineError;
use rustyline::validate::{ValidationContext, ValidationResult, Validator};
use rustyline::{Context, Editor, Helper, Highlighter, Hinter};
use std::io::{BufRead, IsTerminal};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};

/// Rhai keywords offered by completion.
const KEYWORDS: &[&str] = &[
    "let", "const", "fn", "if", "else", "while", "loop", "for", "in", "do", "until", "break",
    "continue", "return", "throw", "try", "catch", "import", "export", "as", "true", "false",
    "switch", "private",
];

const META_HELP: &str = "\
  :help [NAME]   list functions (or show NAME's signatures and docs)
  :vars          list variables
  :quit          leave (also Ctrl-D)
Input continues on the next line while brackets are open. Ctrl-C cancels a running evaluation.
`import \"shapes\" as shapes;` on its own line keeps the module for the session.";

/// What one input produced.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Nothing to show (a statement, or a unit value).
    Nothing,
    /// The value of the input, formatted.
    Value(String),
    /// Text from a meta command.
    Text(String),
    /// The input failed; the session goes on.
    Error(String),
    /// The evaluation was cancelled (Ctrl-C); the session goes on.
    Cancelled,
    /// The user asked to leave.
    Quit,
}

/// Whether an input is ready to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Completeness {
    /// Evaluate it (it may still have errors, which evaluation reports).
    Complete,
    /// Brackets, strings or comments are open: read another line.
    Incomplete,
}

/// Decides when multi-line input is complete. It parses with a separate
/// raw engine: the session engine has strict variables, under which
/// incomplete input looks like an undefined variable.
pub struct InputValidator {
    raw: Engine,
}

impl Default for InputValidator {
    fn default() -> InputValidator {
        InputValidator {
            raw: Engine::new_raw(),
        }
    }
}

impl InputValidator {
    /// Classifies `input`.
    pub fn check(&self, input: &str) -> Completeness {
        if input.trim_start().starts_with(':') {
            return Completeness::Complete;
        }
        if open_brackets(input) || self.parses_incomplete(input) {
            Completeness::Incomplete
        } else {
            Completeness::Complete
        }
    }

    /// True when `input` parses to an unexpected end (`let x =`).
    fn parses_incomplete(&self, input: &str) -> bool {
        matches!(
            self.raw.compile(input),
            Err(e) if matches!(e.err_type(), rhai::ParseErrorType::UnexpectedEOF)
        )
    }
}

/// True while a bracket, string or block comment is still open.
fn open_brackets(input: &str) -> bool {
    let mut scan = BracketScan::default();
    scan.feed(input);
    scan.is_open()
}

/// Where [`BracketScan`] is in the text.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
enum ScanMode {
    #[default]
    Code,
    /// In a string opened by this quote (`"` or a backtick).
    String(char),
    /// In a character literal.
    Char,
    LineComment,
    BlockComment,
}

/// Bracket depth and open strings and comments, fed piece by piece, so
/// that piped input costs a scan of each line once rather than of the whole
/// pending text on every line.
#[derive(Clone, Debug, Default)]
struct BracketScan {
    depth: i64,
    mode: ScanMode,
    /// The last character was a backslash inside a string or literal.
    escape: bool,
    /// The last character was `/` in code, or `*` in a block comment.
    pending: bool,
}

impl BracketScan {
    fn feed(&mut self, text: &str) {
        for c in text.chars() {
            self.step(c);
        }
    }

    fn step(&mut self, c: char) {
        match self.mode {
            ScanMode::Code => {
                if std::mem::take(&mut self.pending) {
                    match c {
                        '/' => return self.mode = ScanMode::LineComment,
                        '*' => return self.mode = ScanMode::BlockComment,
                        _ => {}
                    }
                }
                match c {
                    '(' | '[' | '{' => self.depth += 1,
                    ')' | ']' | '}' => self.depth -= 1,
                    '"' | '`' => self.mode = ScanMode::String(c),
                    '\'' => self.mode = ScanMode::Char,
                    '/' => self.pending = true,
                    _ => {}
                }
            }
            ScanMode::String(q) => self.in_literal(c, q),
            ScanMode::Char => self.in_literal(c, '\''),
            ScanMode::LineComment => {
                if c == '\n' {
                    self.mode = ScanMode::Code;
                }
            }
            ScanMode::BlockComment => {
                if std::mem::take(&mut self.pending) && c == '/' {
                    self.mode = ScanMode::Code;
                } else if c == '*' {
                    self.pending = true;
                }
            }
        }
    }

    fn in_literal(&mut self, c: char, close: char) {
        if std::mem::take(&mut self.escape) {
            return;
        }
        if c == '\\' {
            self.escape = true;
        } else if c == close {
            self.mode = ScanMode::Code;
        }
    }

    /// True while a bracket, a string or a block comment is open (an
    /// unclosed character literal or line comment does not hold input).
    fn is_open(&self) -> bool {
        self.depth > 0 || matches!(self.mode, ScanMode::String(_) | ScanMode::BlockComment)
    }
}

/// Gathers piped lines into complete inputs. Brackets are scanned
/// incrementally, and the parse that tells `let x =` from `let x = 1;`
/// runs only with every bracket closed: a function of 20,000 lines is
/// parsed once, not 20,000 times. After an incomplete parse, blank and
/// comment lines cannot complete the text and are not parsed again for
/// (`let x =` then a thousand blank lines). Each further line of a chain of
/// operators is parsed, but the parser's depth limit ends such chains
/// within a few dozen lines.
#[derive(Default)]
struct PlainReader {
    validator: InputValidator,
    pending: String,
    scan: BracketScan,
    /// The last parse of the pending text found it incomplete.
    incomplete: bool,
    /// Parses run (for tests).
    parses: usize,
}

impl PlainReader {
    /// Adds a line; returns the gathered input once it is complete.
    fn push_line(&mut self, line: &str) -> Option<String> {
        self.pending.push_str(line);
        self.pending.push('\n');
        self.scan.feed(line);
        self.scan.step('\n');
        let command = self.pending.trim_start().starts_with(':');
        if !command {
            if self.scan.is_open() {
                return None;
            }
            let filler = {
                let t = line.trim_start();
                t.is_empty() || t.starts_with("//")
            };
            if self.incomplete && filler {
                return None;
            }
            self.parses += 1;
            self.incomplete = self.validator.parses_incomplete(&self.pending);
            if self.incomplete {
                return None;
            }
        }
        self.scan = BracketScan::default();
        self.incomplete = false;
        Some(std::mem::take(&mut self.pending))
    }

    /// What is left at the end of the input, if anything.
    fn finish(&mut self) -> Option<String> {
        let rest = std::mem::take(&mut self.pending);
        (!rest.trim().is_empty()).then_some(rest)
    }
}

/// The names completion offers; shared between the session and the editor.
#[derive(Clone, Default)]
pub struct Names(Arc<Mutex<Vec<String>>>);

impl Names {
    fn set(&self, mut names: Vec<String>) {
        names.sort();
        names.dedup();
        *self.0.lock().unwrap_or_else(|e| e.into_inner()) = names;
    }

    /// `(start, candidates)` completing the word that ends at `pos`.
    pub fn complete(&self, line: &str, pos: usize) -> (usize, Vec<String>) {
        let head = &line[..pos];
        let start = head
            .char_indices()
            .rev()
            .find(|&(_, c)| !(c.is_alphanumeric() || c == '_' || c == ':'))
            .map(|(i, c)| i + c.len_utf8())
            .unwrap_or(0);
        let word = &head[start..];
        if word.is_empty() {
            return (start, Vec::new());
        }
        let names = self.0.lock().unwrap_or_else(|e| e.into_inner());
        (
            start,
            names
                .iter()
                .filter(|n| n.starts_with(word))
                .cloned()
                .collect(),
        )
    }
}

/// The rustyline helper: completion from [`Names`], validation from
/// [`InputValidator`].
#[derive(Helper, Highlighter, Hinter)]
struct ReplHelper {
    names: Names,
    validator: InputValidator,
}

impl Completer for ReplHelper {
    type Candidate = Pair;
    fn complete(
        &self,
        line: &str,
        pos: usize,
        _ctx: &Context<'_>,
    ) -> rustyline::Result<(usize, Vec<Pair>)> {
        let (start, names) = self.names.complete(line, pos);
        Ok((
            start,
            names
                .into_iter()
                .map(|n| Pair {
                    display: n.clone(),
                    replacement: n,
                })
                .collect(),
        ))
    }
}

impl Validator for ReplHelper {
    fn validate(&self, ctx: &mut ValidationContext) -> rustyline::Result<ValidationResult> {
        Ok(match self.validator.check(ctx.input()) {
            Completeness::Complete => ValidationResult::Valid(None),
            Completeness::Incomplete => ValidationResult::Incomplete,
        })
    }
}

/// One function's documentation, from the engine's metadata.
#[derive(Debug, Clone)]
struct FnDoc {
    name: String,
    signature: String,
    doc: String,
}

/// The state of a REPL session.
pub struct Session {
    ctx: ScriptContext,
    engine: Engine,
    scope: Scope<'static>,
    functions: AST,
    modules: Vec<String>,
    docs: Vec<FnDoc>,
    names: Names,
    inputs: usize,
}

impl Session {
    /// A fresh session under `ctx`.
    pub fn new(ctx: ScriptContext) -> Session {
        let engine = create_engine(&ctx);
        let docs = collect_docs(&engine);
        let mut s = Session {
            ctx,
            engine,
            scope: scope_with_args(&[]),
            functions: AST::empty(),
            modules: Vec::new(),
            docs,
            names: Names::default(),
            inputs: 0,
        };
        s.refresh_names();
        s
    }

    /// The names completion offers (updated after every input).
    pub fn names(&self) -> Names {
        self.names.clone()
    }

    fn refresh_names(&mut self) {
        let mut names: Vec<String> = KEYWORDS.iter().map(|k| k.to_string()).collect();
        names.extend(
            self.engine
                .gen_fn_signatures(true)
                .iter()
                .filter_map(|s| s.split('(').next())
                .map(|s| s.trim().to_string())
                .filter(|s| {
                    s.chars()
                        .next()
                        .is_some_and(|c| c.is_alphabetic() || c == '_')
                })
                .filter(|s| !s.starts_with("get$") && !s.starts_with("set$")),
        );
        names.extend(self.scope.iter_raw().map(|(n, _, _)| n.to_string()));
        names.extend(self.functions.iter_functions().map(|f| f.name.to_string()));
        names.extend(self.modules.iter().cloned());
        self.names.set(names);
    }

    /// Evaluates one complete input (a meta command or Rhai code).
    pub fn eval(&mut self, input: &str) -> Outcome {
        let trimmed = input.trim();
        if trimmed.is_empty() {
            return Outcome::Nothing;
        }
        if let Some(cmd) = trimmed.strip_prefix(':') {
            return self.meta(cmd.trim());
        }
        if let Some((path, alias)) = parse_import(trimmed) {
            return self.import(&path, &alias);
        }
        self.inputs += 1;
        let name = format!("<repl:{}>", self.inputs);
        // A Ctrl-C between inputs must not cancel this one.
        self.ctx.control().flag().store(false, Ordering::Relaxed);
        let out = match compile(&self.engine, &self.scope, &name, input) {
            Err(e) => Outcome::Error(e.render()),
            Ok(ast) => {
                let merged = self.functions.merge(&ast);
                self.functions = self.functions.merge(&ast.clone_functions_only());
                match self
                    .engine
                    .eval_ast_with_scope::<Dynamic>(&mut self.scope, &merged)
                {
                    Ok(v) if v.is_unit() => Outcome::Nothing,
                    Ok(v) => Outcome::Value(self.format_value(v)),
                    Err(e) => {
                        let e = ScriptError::from_eval(&name, input, &e);
                        if e.kind == ErrorKind::Cancelled {
                            Outcome::Cancelled
                        } else {
                            Outcome::Error(e.render())
                        }
                    }
                }
            }
        };
        self.ctx.control().flag().store(false, Ordering::Relaxed);
        self.refresh_names();
        out
    }

    /// `to_string` of a value through the engine, so registered types show
    /// their own formatting.
    fn format_value(&self, v: Dynamic) -> String {
        let mut tmp = Scope::new();
        tmp.push("__repl_value", v.clone());
        let shown = if v.is_string() {
            self.engine
                .eval_with_scope::<String>(&mut tmp, "to_debug(__repl_value)")
        } else {
            self.engine
                .eval_with_scope::<String>(&mut tmp, "to_string(__repl_value)")
        };
        shown.unwrap_or_else(|_| v.to_string())
    }

    fn import(&mut self, path: &str, alias: &str) -> Outcome {
        match self
            .engine
            .module_resolver()
            .resolve(&self.engine, None, path, Position::NONE)
        {
            Ok(m) => {
                self.engine.register_static_module(alias, m);
                if !self.modules.iter().any(|a| a == alias) {
                    self.modules.push(alias.to_string());
                }
                self.docs = collect_docs(&self.engine);
                self.refresh_names();
                Outcome::Nothing
            }
            Err(e) => Outcome::Error(ScriptError::from_eval("<repl>", "", &e).render()),
        }
    }

    fn meta(&mut self, cmd: &str) -> Outcome {
        let mut parts = cmd.split_whitespace();
        match (parts.next(), parts.next()) {
            (Some("quit" | "q" | "exit"), _) => Outcome::Quit,
            (Some("help" | "h" | "?"), topic) | (None, topic) => Outcome::Text(self.help(topic)),
            (Some("vars" | "v"), _) => Outcome::Text(self.vars()),
            (Some(other), _) => Outcome::Error(format!(
                "unknown command `:{other}`; the commands are:\n{META_HELP}"
            )),
        }
    }

    /// `:help` text: every penumbra function with its one-line doc, or the
    /// signatures and docs of `topic`.
    pub fn help(&self, topic: Option<&str>) -> String {
        let mut out = String::new();
        match topic {
            None => {
                out.push_str("penumbra functions (`:help NAME` for details):\n");
                let mut seen = std::collections::BTreeMap::<&str, &str>::new();
                for d in &self.docs {
                    let first = d.doc.lines().next().unwrap_or("");
                    let e = seen.entry(d.name.as_str()).or_insert(first);
                    if e.is_empty() {
                        *e = first;
                    }
                }
                for (name, doc) in seen {
                    out.push_str(&format!("  {name:<16} {doc}\n"));
                }
                out.push_str("commands:\n");
                out.push_str(META_HELP);
            }
            Some(t) => {
                let matches: Vec<&FnDoc> = self.docs.iter().filter(|d| d.name == t).collect();
                if matches.is_empty() {
                    out.push_str(&format!("no penumbra function named `{t}`"));
                }
                for d in matches {
                    out.push_str(&format!("{}\n", d.signature));
                    for l in d.doc.lines() {
                        out.push_str(&format!("    {l}\n"));
                    }
                }
            }
        }
        out.trim_end().to_string()
    }

    /// `:vars` text: each variable with its type.
    pub fn vars(&self) -> String {
        let mut out = String::new();
        for (name, constant, value) in self.scope.iter_raw() {
            let kind = if constant { "const" } else { "let" };
            let mut shown = self.format_value(value.clone());
            if shown.len() > 60 {
                shown = format!("{}…", shown.chars().take(60).collect::<String>());
            }
            out.push_str(&format!(
                "  {kind} {name}: {} = {shown}\n",
                self.engine.map_type_name(value.type_name())
            ));
        }
        if out.is_empty() {
            out.push_str("  (no variables)");
        }
        out.trim_end().to_string()
    }
}

/// `import "path" as alias;` alone on a line.
fn parse_import(input: &str) -> Option<(String, String)> {
    let rest = input.strip_prefix("import")?.trim_start();
    let rest = rest.strip_prefix('"')?;
    let (path, rest) = rest.split_once('"')?;
    let rest = rest.trim_start().strip_prefix("as")?;
    if !rest.starts_with(char::is_whitespace) {
        return None;
    }
    let alias = rest.trim().trim_end_matches(';').trim_end();
    let valid = !alias.is_empty()
        && alias.chars().all(|c| c.is_alphanumeric() || c == '_')
        && !alias.starts_with(|c: char| c.is_ascii_digit());
    valid.then(|| (path.to_string(), alias.to_string()))
}

/// Documentation of the engine's non-standard functions, from its
/// metadata (doc comments given at registration).
fn collect_docs(engine: &Engine) -> Vec<FnDoc> {
    let Ok(json) = engine.gen_fn_metadata_to_json(false) else {
        return Vec::new();
    };
    let Ok(map) = engine.parse_json(json, true) else {
        return Vec::new();
    };
    let mut docs = Vec::new();
    let mut add = |f: &Dynamic, prefix: &str| {
        let Some(f) = f.read_lock::<rhai::Map>() else {
            return;
        };
        let get = |k: &str| f.get(k).map(|v| v.to_string()).unwrap_or_default();
        let name = get("name");
        if name.starts_with("get$")
            || name.starts_with("set$")
            || !name.starts_with(char::is_alphabetic)
        {
            return;
        }
        let doc = f
            .get("docComments")
            .and_then(|d| d.read_lock::<rhai::Array>().map(|a| a.clone()))
            .unwrap_or_default()
            .iter()
            .map(|l| {
                l.to_string()
                    .lines()
                    .map(|x| x.trim_start_matches("///").trim().to_string())
                    .collect::<Vec<_>>()
                    .join("\n")
            })
            .collect::<Vec<_>>()
            .join("\n");
        docs.push(FnDoc {
            name: format!("{prefix}{name}"),
            signature: format!("{prefix}{}", get("signature")),
            doc,
        });
    };
    if let Some(fs) = map
        .get("functions")
        .and_then(|f| f.read_lock::<rhai::Array>().map(|a| a.clone()))
    {
        for f in &fs {
            add(f, "");
        }
    }
    if let Some(mods) = map
        .get("modules")
        .and_then(|m| m.read_lock::<rhai::Map>().map(|m| m.clone()))
    {
        for (alias, m) in mods {
            let fs = m
                .read_lock::<rhai::Map>()
                .and_then(|m| {
                    m.get("functions")
                        .and_then(|f| f.read_lock::<rhai::Array>().map(|a| a.clone()))
                })
                .unwrap_or_default();
            for f in &fs {
                add(f, &format!("{alias}::"));
            }
        }
    }
    docs
}

fn show(outcome: &Outcome) -> bool {
    match outcome {
        Outcome::Nothing => {}
        Outcome::Value(v) => println!("=> {v}"),
        Outcome::Text(t) => println!("{t}"),
        Outcome::Error(e) => eprintln!("{e}"),
        Outcome::Cancelled => eprintln!("cancelled"),
        Outcome::Quit => return false,
    }
    true
}

fn history_path() -> Option<std::path::PathBuf> {
    if let Some(d) = std::env::var_os("XDG_STATE_HOME").filter(|d| !d.is_empty()) {
        return Some(std::path::PathBuf::from(d).join("penumbra_history"));
    }
    std::env::var_os("HOME")
        .filter(|d| !d.is_empty())
        .map(|h| std::path::PathBuf::from(h).join(".penumbra_history"))
}

/// Runs the REPL on stdin/stdout until `:quit` or end of input. Errors in
/// inputs never end the session; only terminal failures are returned.
pub fn run(ctx: ScriptContext) -> std::io::Result<()> {
    let mut session = Session::new(ctx);
    if !std::io::stdin().is_terminal() {
        return run_plain(&mut session, std::io::stdin().lock());
    }
    let helper = ReplHelper {
        names: session.names(),
        validator: InputValidator::default(),
    };
    let config = rustyline::Config::builder().auto_add_history(true).build();
    let mut editor: Editor<ReplHelper, rustyline::history::DefaultHistory> =
        Editor::with_config(config).map_err(std::io::Error::other)?;
    editor.set_helper(Some(helper));
    let history = history_path();
    if let Some(h) = &history {
        let _ = editor.load_history(h);
    }
    println!(
        "penumbra {} — :help lists functions, :quit leaves",
        env!("CARGO_PKG_VERSION")
    );
    loop {
        match editor.readline("penumbra> ") {
            Ok(line) => {
                if !show(&session.eval(&line)) {
                    break;
                }
            }
            Err(ReadlineError::Interrupted) => continue,
            Err(ReadlineError::Eof) => break,
            Err(e) => return Err(std::io::Error::other(e)),
        }
    }
    if let Some(h) = &history {
        let _ = editor.save_history(h);
    }
    Ok(())
}

/// The REPL without a terminal: lines are gathered until the input is
/// complete, then evaluated; output as in the interactive REPL.
pub fn run_plain(session: &mut Session, input: impl BufRead) -> std::io::Result<()> {
    let mut reader = PlainReader::default();
    for line in input.lines() {
        if let Some(text) = reader.push_line(&line?)
            && !show(&session.eval(&text))
        {
            return Ok(());
        }
    }
    if let Some(rest) = reader.finish() {
        show(&session.eval(&rest));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::script::Settings;

    fn session() -> Session {
        let dir = std::env::temp_dir();
        Session::new(ScriptContext::for_dir(&dir, Settings::default()).unwrap())
    }

    #[test]
    fn validator_waits_for_open_brackets_strings_and_comments() {
        let v = InputValidator::default();
        assert_eq!(v.check("let x = [1, 2,"), Completeness::Incomplete);
        assert_eq!(v.check("fn f(x) {\n  x + 1"), Completeness::Incomplete);
        assert_eq!(v.check("fn f(x) {\n  x + 1\n}"), Completeness::Complete);
        assert_eq!(v.check("let s = \"a ( b\";"), Completeness::Complete);
        assert_eq!(v.check("let s = `multi"), Completeness::Incomplete);
        assert_eq!(v.check("/* open"), Completeness::Incomplete);
        assert_eq!(v.check("// a comment with ( only"), Completeness::Complete);
        assert_eq!(v.check("let x ="), Completeness::Incomplete);
        // An undefined variable is complete: evaluation reports it.
        assert_eq!(v.check("undefined_thing + 1"), Completeness::Complete);
        // Too many closers is an error to report, not more input to wait for.
        assert_eq!(v.check("f())"), Completeness::Complete);
        assert_eq!(v.check(":help"), Completeness::Complete);
    }

    #[test]
    fn completer_offers_functions_variables_and_keywords() {
        let mut s = session();
        assert_eq!(s.eval("let my_scene = scene();"), Outcome::Nothing);
        let names = s.names();
        let (start, c) = names.complete("my_s", 4);
        assert_eq!(start, 0);
        assert_eq!(c, vec!["my_scene".to_string()]);
        let (start, c) = names.complete("x.add_bo", 8);
        assert_eq!(start, 2);
        assert!(c.contains(&"add_box".to_string()), "{c:?}");
        let (_, c) = names.complete("whi", 3);
        assert!(c.contains(&"while".to_string()));
        let (_, c) = names.complete("", 0);
        assert!(c.is_empty());
    }

    #[test]
    fn scope_and_functions_persist_and_errors_do_not_end_the_session() {
        let mut s = session();
        assert_eq!(s.eval("fn twice(x) { 2 * x }"), Outcome::Nothing);
        assert_eq!(s.eval("let a = twice(21);"), Outcome::Nothing);
        assert_eq!(s.eval("a"), Outcome::Value("42".into()));
        let e = s.eval("a + nope");
        assert!(
            matches!(&e, Outcome::Error(m) if m.contains("nope")),
            "{e:?}"
        );
        assert_eq!(s.eval("twice(a)"), Outcome::Value("84".into()));
        assert_eq!(
            s.eval("let s = scene(); s.add_box([0,0,0],[1,1,1], diffuse(0.5)); s"),
            Outcome::Value("scene(6 polygons, 0 emitters)".into())
        );
        assert_eq!(s.eval(":quit"), Outcome::Quit);
    }

    #[test]
    fn imports_persist_and_help_lists_docs() {
        let mut s = session();
        assert_eq!(s.eval("import \"testing\" as t;"), Outcome::Nothing);
        assert_eq!(
            s.eval("t::assert_near(1.0, 1.05, 0.1, \"x\"); 1"),
            Outcome::Value("1".into())
        );
        let Outcome::Text(h) = s.eval(":help") else {
            panic!()
        };
        assert!(h.contains("add_box") && h.contains("outward"), "{h}");
        let Outcome::Text(h) = s.eval(":help material") else {
            panic!()
        };
        assert!(h.contains("reflectance"), "{h}");
        let Outcome::Text(v) = s.eval(":vars") else {
            panic!()
        };
        assert!(v.contains("ARGS"), "{v}");
        assert!(matches!(s.eval(":bogus"), Outcome::Error(_)));
    }

    #[test]
    fn cancellation_returns_to_the_prompt() {
        let mut s = session();
        let flag = s.ctx.control().flag();
        let t = std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_millis(200));
            flag.store(true, Ordering::Relaxed);
        });
        assert_eq!(s.eval("loop { }"), Outcome::Cancelled);
        t.join().unwrap();
        assert_eq!(s.eval("1 + 1"), Outcome::Value("2".into()));
    }

    #[test]
    fn plain_mode_gathers_multi_line_input() {
        let mut s = session();
        let input = "fn f(x) {\n  x * 3\n}\nlet y = f(2);\n";
        run_plain(&mut s, input.as_bytes()).unwrap();
        assert_eq!(s.eval("y"), Outcome::Value("6".into()));
    }

    #[test]
    fn piped_input_is_parsed_a_linear_amount() {
        // A function of 20,000 lines is parsed once, when its brace closes.
        let mut r = PlainReader::default();
        assert_eq!(r.push_line("fn long(x) {"), None);
        for k in 0..20_000 {
            assert_eq!(r.push_line(&format!("  let v{k} = x + {k}; // ({{[")), None);
        }
        let text = r.push_line("}").expect("complete at the closing brace");
        assert!(text.starts_with("fn long(x) {\n") && text.ends_with("}\n"));
        assert_eq!(r.parses, 1);
        // Lines of `1 +` keep every bracket closed and are parsed each.
        let mut r = PlainReader::default();
        for _ in 0..50 {
            assert_eq!(r.push_line("1 +"), None);
        }
        let text = r.push_line("1;").expect("complete");
        assert_eq!(text.matches("1 +").count(), 50);
        assert_eq!(r.parses, 51);
        // Strings and comments spanning lines hold the input; commands
        // and complete lines pass at once.
        let mut r = PlainReader::default();
        assert_eq!(r.push_line("let s = `a {"), None);
        assert_eq!(r.push_line("b`; /* ("), None);
        assert_eq!(
            r.push_line(") */"),
            Some("let s = `a {\nb`; /* (\n) */\n".into())
        );
        assert_eq!(r.push_line(":help"), Some(":help\n".into()));
        assert_eq!(r.push_line("let x ="), None);
        let before = r.parses;
        for _ in 0..1_000 {
            assert_eq!(r.push_line(""), None);
            assert_eq!(r.push_line("  // a comment"), None);
        }
        assert_eq!(r.parses, before, "blank and comment lines parsed again");
        let text = r.push_line("5;").expect("complete");
        assert!(text.starts_with("let x =\n\n  // a comment\n") && text.ends_with("\n5;\n"));
        assert_eq!(r.push_line("'('"), Some("'('\n".into()));
        assert_eq!(r.finish(), None);
    }

    #[test]
    fn parse_import_accepts_only_the_plain_form() {
        assert_eq!(
            parse_import("import \"shapes\" as shapes;"),
            Some(("shapes".into(), "shapes".into()))
        );
        assert_eq!(parse_import("import \"a\" asx;"), None);
        assert_eq!(parse_import("let x = 1;"), None);
    }
}
