//! The Rhai scripting layer: the only part of penumbra that knows Rhai.
//!
//! [`create_engine`] builds a sandboxed engine from one sibling module per
//! domain, each with `pub fn register(engine: &mut Engine, ctx:
//! &ScriptContext)`: [`scene`] (vectors, materials, scenes and builders),
//! [`files`] (CSV/text and the path sandbox), and the stage bindings
//! [`disc`], [`global`], [`local`], [`render`]. Shared helpers: [`options`]
//! (option maps), [`convert`] (points, colours), [`limits`] (sandbox sizes),
//! [`resolver`] (`import`), [`error`] (located errors), [`repl`].
//!
//! Adding a binding: write it in the stage's module, take points and
//! colours through [`convert`], options through [`options::Options`],
//! paths through [`ScriptContext::resolve_read`] /
//! [`ScriptContext::write_file`], the run control from
//! [`ScriptContext::control`], and turn library errors into
//! [`lib_error`] so cancellation and messages surface uniformly.

pub mod convert;
pub mod disc;
pub mod error;
pub mod files;
pub mod global;
pub mod limits;
pub mod local;
pub mod options;
pub mod render;
pub mod repl;
pub mod resolver;
pub mod scene;

pub use error::{ErrorKind, ScriptError};
pub use files::FileError;
pub use limits::Limits;
pub use scene::SceneHandle;

use crate::control::{Cancelled, Control};
use rhai::{AST, Array, Dynamic, Engine, EvalAltResult, Position, Scope};
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// A line sink: where `print` output ([`Settings::output`]) or warnings and
/// `debug` lines ([`Settings::diagnostics`]) go.
pub type OutputFn = dyn Fn(&str) + Send + Sync;

/// How a script run is configured: every field has a sensible default.
#[derive(Clone, Default)]
pub struct Settings {
    /// The output folder (default `out/` under the current directory).
    pub out_dir: Option<PathBuf>,
    /// Extra folders scripts may read.
    pub allow_read: Vec<PathBuf>,
    /// Extra folders scripts may write (and read).
    pub allow_write: Vec<PathBuf>,
    /// Sandbox limits.
    pub limits: Limits,
    /// Suppress warnings and `debug` output.
    pub quiet: bool,
    /// Cancellation and progress for long stages.
    pub control: Control,
    /// Receives `print` output; stdout when `None`.
    pub output: Option<Arc<OutputFn>>,
    /// Receives warnings (`warning: …`) and `debug` output (`[script:3] …`),
    /// one line per call; standard error when `None`. An embedder (or the
    /// fuzz sandbox) can keep them without losing them to quiet.
    pub diagnostics: Option<Arc<OutputFn>>,
}

/// What the bindings may touch: the script's folder, the output folder,
/// the allowed folders, the run control and the sandbox limits. Cheap to
/// clone (shared).
#[derive(Clone)]
pub struct ScriptContext {
    inner: Arc<Inner>,
}

struct Inner {
    script_dir: PathBuf,
    script_file: Option<PathBuf>,
    out_dir: PathBuf,
    allow_read: Vec<PathBuf>,
    allow_write: Vec<PathBuf>,
    settings: Settings,
    /// Warnings already printed (each is printed once per run).
    warned: Mutex<HashSet<String>>,
}

impl std::fmt::Debug for ScriptContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScriptContext")
            .field("script_dir", &self.inner.script_dir)
            .field("out_dir", &self.inner.out_dir)
            .finish()
    }
}

fn absolute(p: &Path) -> Result<PathBuf, FileError> {
    std::path::absolute(p).map_err(|e| FileError::Io {
        path: p.display().to_string(),
        message: e.to_string(),
    })
}

impl ScriptContext {
    /// The context of the script file `file` (its folder is the base of
    /// relative paths and imports).
    pub fn for_script(file: &Path, settings: Settings) -> Result<ScriptContext, FileError> {
        let canon = std::fs::canonicalize(file).map_err(|e| FileError::Io {
            path: file.display().to_string(),
            message: e.to_string(),
        })?;
        let dir = canon
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("/"));
        ScriptContext::build(dir, Some(canon), settings)
    }

    /// The context of code typed in `dir` (the REPL) or of an inline
    /// script there.
    pub fn for_dir(dir: &Path, settings: Settings) -> Result<ScriptContext, FileError> {
        let canon = std::fs::canonicalize(dir).map_err(|e| FileError::Io {
            path: dir.display().to_string(),
            message: e.to_string(),
        })?;
        ScriptContext::build(canon, None, settings)
    }

    fn build(
        script_dir: PathBuf,
        script_file: Option<PathBuf>,
        settings: Settings,
    ) -> Result<ScriptContext, FileError> {
        let out_dir = match &settings.out_dir {
            Some(d) => absolute(d)?,
            None => absolute(Path::new("out"))?,
        };
        let allow_read = settings
            .allow_read
            .iter()
            .map(|p| absolute(p))
            .collect::<Result<_, _>>()?;
        let allow_write = settings
            .allow_write
            .iter()
            .map(|p| absolute(p))
            .collect::<Result<_, _>>()?;
        Ok(ScriptContext {
            inner: Arc::new(Inner {
                script_dir,
                script_file,
                out_dir,
                allow_read,
                allow_write,
                settings,
                warned: Mutex::default(),
            }),
        })
    }

    /// The script's folder (canonical).
    pub fn script_dir(&self) -> &Path {
        &self.inner.script_dir
    }

    /// The script file (canonical), when running a file.
    pub fn script_file(&self) -> Option<&Path> {
        self.inner.script_file.as_deref()
    }

    /// The output folder (absolute; it may not exist yet).
    pub fn out_dir(&self) -> &Path {
        &self.inner.out_dir
    }

    /// The run control to hand to long stages.
    pub fn control(&self) -> &Control {
        &self.inner.settings.control
    }

    /// The sandbox limits.
    pub fn limits(&self) -> &Limits {
        &self.inner.settings.limits
    }

    /// True when progress and debug output are suppressed.
    pub fn quiet(&self) -> bool {
        self.inner.settings.quiet
    }

    /// Reports `warning: {message}` (to [`Settings::diagnostics`], else
    /// standard error), unless quiet, and
    /// only the first time this run (or REPL session) meets this exact
    /// message: a sweep solving one flawed scene twenty times warns once.
    /// For survivable trouble found when a stage consumes a scene (the
    /// scene's own [`crate::scene::Diagnostic`]s stay queryable through
    /// `s.diagnostics()`).
    pub fn warn(&self, message: &str) {
        if self.quiet() {
            return;
        }
        let first = self
            .inner
            .warned
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(message.to_string());
        if first {
            self.diagnose(&format!("warning: {message}"));
        }
    }

    /// Writes one diagnostic line (a warning or `debug` output) to
    /// [`Settings::diagnostics`], else standard error; quiet is the
    /// caller's business.
    fn diagnose(&self, line: &str) {
        match &self.inner.settings.diagnostics {
            Some(f) => f(line),
            None => {
                use std::io::Write;
                let _ = writeln!(std::io::stderr().lock(), "{line}");
            }
        }
    }

    /// Writes one line of script output. A closed standard output (the
    /// reader of `penumbra run … | head` went away) drops the line instead
    /// of panicking as `println!` would.
    pub fn print(&self, s: &str) {
        match &self.inner.settings.output {
            Some(f) => f(s),
            None => {
                use std::io::Write;
                let _ = writeln!(std::io::stdout().lock(), "{s}");
            }
        }
    }
}

/// A library error as a Rhai error: cancellation (anywhere in the source
/// chain) becomes Rhai's termination, so the run stops with exit code 130;
/// anything else becomes a runtime error `call: message` at the call site.
pub fn lib_error<E: std::error::Error + 'static>(call: &str, e: E) -> Box<EvalAltResult> {
    // A `#[error(transparent)]` wrapper (such as `GlobalError::Cancelled`)
    // hides the `Cancelled` it holds from `source()`, so a link whose
    // message is exactly `Cancelled`'s counts too.
    let cancel_text = Cancelled.to_string();
    let mut cur: Option<&(dyn std::error::Error + 'static)> = Some(&e);
    while let Some(err) = cur {
        if err.is::<Cancelled>() || err.to_string() == cancel_text {
            return cancelled();
        }
        cur = err.source();
    }
    convert::runtime_error(format!("{call}: {e}"))
}

/// The Rhai error that stops a run as cancelled.
pub fn cancelled() -> Box<EvalAltResult> {
    Box::new(EvalAltResult::ErrorTerminated(
        Dynamic::from(error::CANCELLED_TOKEN),
        Position::NONE,
    ))
}

/// Builds the sandboxed engine with every binding registered.
pub fn create_engine(ctx: &ScriptContext) -> Engine {
    let mut engine = Engine::new();
    ctx.limits().apply(&mut engine);
    engine
        .disable_symbol("eval")
        .set_strict_variables(true)
        .set_fail_on_invalid_map_property(true);
    let control = ctx.control().clone();
    let limits = ctx.limits().clone();
    engine.on_progress(move |operations| {
        if control.is_cancelled() {
            return Some(Dynamic::from(error::CANCELLED_TOKEN));
        }
        limits.check_memory(operations).map(Dynamic::from)
    });
    let out = ctx.clone();
    engine.on_print(move |s| out.print(s));
    let diag = ctx.clone();
    engine.on_debug(move |s, src, pos| {
        if !diag.quiet() {
            let src = src.unwrap_or("script");
            diag.diagnose(&match pos.line() {
                Some(l) => format!("[{src}:{l}] {s}"),
                None => format!("[{src}] {s}"),
            });
        }
    });
    engine.set_module_resolver(resolver::Resolver::new(ctx.clone()));
    scene::register(&mut engine, ctx);
    files::register(&mut engine, ctx);
    disc::register(&mut engine, ctx);
    global::register(&mut engine, ctx);
    local::register(&mut engine, ctx);
    render::register(&mut engine, ctx);
    engine
}

/// A scope holding the script's arguments as the constant array `ARGS`.
pub fn scope_with_args(args: &[String]) -> Scope<'static> {
    let mut scope = Scope::new();
    let a: Array = args.iter().map(|s| Dynamic::from(s.clone())).collect();
    scope.push_constant("ARGS", a);
    scope
}

/// Runs `f` on a thread with `stack` bytes of stack (Rhai recurses on the
/// native stack), or on the current thread if no thread can be made.
pub fn on_big_stack<R: Send>(stack: usize, f: impl FnOnce() -> R + Send) -> R {
    let slot = std::sync::Mutex::new(Some(f));
    let take = || slot.lock().unwrap_or_else(|e| e.into_inner()).take();
    let spawned = std::thread::scope(|s| {
        let handle = std::thread::Builder::new()
            .name("penumbra-script".into())
            .stack_size(stack)
            .spawn_scoped(s, || take().map(|f| f()));
        match handle {
            Ok(h) => h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)),
            Err(_) => None,
        }
    });
    match spawned {
        Some(r) => r,
        None => match take() {
            Some(f) => f(),
            None => unreachable!("the script closure runs exactly once"),
        },
    }
}

/// Parses `source` (named `name`) for the context's engine.
pub fn compile(
    engine: &Engine,
    scope: &Scope,
    name: &str,
    source: &str,
) -> Result<AST, ScriptError> {
    let mut ast = engine
        .compile_with_scope(scope, source)
        .map_err(|e| ScriptError::from_parse(name, source, &e))?;
    ast.set_source(name);
    Ok(ast)
}

/// Runs `source` (named `name`) under `ctx` with `args`; returns the value
/// of its last statement.
pub fn run_source(
    ctx: &ScriptContext,
    name: &str,
    source: &str,
    args: &[String],
) -> Result<Dynamic, ScriptError> {
    on_big_stack(ctx.limits().stack_size, || {
        let engine = create_engine(ctx);
        let mut scope = scope_with_args(args);
        let ast = compile(&engine, &scope, name, source)?;
        engine
            .eval_ast_with_scope::<Dynamic>(&mut scope, &ast)
            .map_err(|e| ScriptError::from_eval(name, source, &e))
    })
}

/// Runs the script file `path` (its name in messages is the path as
/// given) with `args`.
pub fn run_file(path: &Path, settings: Settings, args: &[String]) -> Result<Dynamic, ScriptError> {
    let name = path.display().to_string();
    let source = std::fs::read_to_string(path)
        .map_err(|e| ScriptError::io(&name, format!("cannot read the script: {e}")))?;
    let ctx = ScriptContext::for_script(path, settings)
        .map_err(|e| ScriptError::io(&name, e.to_string()))?;
    run_source(&ctx, &name, &source, args)
}

/// Parses the script file `path` without running it.
pub fn check_file(path: &Path, settings: Settings) -> Result<(), ScriptError> {
    let name = path.display().to_string();
    let source = std::fs::read_to_string(path)
        .map_err(|e| ScriptError::io(&name, format!("cannot read the script: {e}")))?;
    let ctx = ScriptContext::for_script(path, settings)
        .map_err(|e| ScriptError::io(&name, e.to_string()))?;
    let engine = create_engine(&ctx);
    compile(&engine, &scope_with_args(&[]), &name, &source).map(|_| ())
}
