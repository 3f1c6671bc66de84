//! `import "name" as m;` — modules come from the script's folder (confined
//! to it: the path is canonicalised and must stay inside, unlike Rhai's
//! `FileModuleResolver`), then from the standard library embedded in the
//! binary, so `import "shapes"` works from anywhere.
//!
//! Imports nest (a module may import others). A module that is still being
//! loaded when it is imported again is a cycle: the import fails with the
//! chain (`a.rhai → b.rhai → a.rhai`) instead of recursing until the stack
//! overflows. Chains deeper than [`super::Limits::max_import_depth`] fail
//! the same way.

use super::ScriptContext;
use rhai::{Engine, EvalAltResult, Module, ModuleResolver, Position, Scope};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::thread::ThreadId;

/// A loaded module, shared between imports.
type SharedModule = Arc<Module>;

/// The standard library: (module name, source), embedded at build time.
pub const STDLIB: &[(&str, &str)] = &[
    ("shapes", include_str!("../../stdlib/shapes.rhai")),
    ("testing", include_str!("../../stdlib/testing.rhai")),
    ("scenes", include_str!("../../stdlib/scenes.rhai")),
];

/// Resolves imports against the script's folder, then [`STDLIB`]; caches
/// each module so repeated imports are cheap.
pub struct Resolver {
    ctx: ScriptContext,
    cache: Mutex<HashMap<String, SharedModule>>,
    /// Per thread, the display names of the modules being loaded, outermost
    /// first (a module's imports run on the thread that imports it).
    loading: Mutex<HashMap<ThreadId, Vec<(String, String)>>>,
}

/// Pops the innermost loading module when the load ends, however it ends.
struct LoadingGuard<'a> {
    loading: &'a Mutex<HashMap<ThreadId, Vec<(String, String)>>>,
}

impl Drop for LoadingGuard<'_> {
    fn drop(&mut self) {
        let mut map = self.loading.lock().unwrap_or_else(|e| e.into_inner());
        let id = std::thread::current().id();
        if let Some(stack) = map.get_mut(&id) {
            stack.pop();
            if stack.is_empty() {
                map.remove(&id);
            }
        }
    }
}

impl Resolver {
    /// A resolver for scripts run under `ctx`.
    pub fn new(ctx: ScriptContext) -> Resolver {
        Resolver {
            ctx,
            cache: Mutex::new(HashMap::new()),
            loading: Mutex::new(HashMap::new()),
        }
    }

    /// How `key` (a canonical path or `<stdlib>/name`) is named in chains:
    /// relative to the script's folder when inside it.
    fn display_name(&self, key: &str) -> String {
        let p = std::path::Path::new(key);
        match p.strip_prefix(self.ctx.script_dir()) {
            Ok(rel) => rel.display().to_string(),
            Err(_) => key.to_string(),
        }
    }

    /// Marks `key` as loading on this thread, or explains the cycle (or the
    /// too-deep chain) that importing it would make. The script file being
    /// run counts as the outermost module, so importing it back is a cycle.
    fn enter(&self, key: &str) -> Result<LoadingGuard<'_>, String> {
        let mut map = self.loading.lock().unwrap_or_else(|e| e.into_inner());
        let stack = map.entry(std::thread::current().id()).or_default();
        if stack.is_empty()
            && let Some(me) = self.ctx.script_file()
        {
            let k = me.display().to_string();
            stack.push((self.display_name(&k), k));
        }
        let chain = |stack: &[(String, String)], last: String| {
            stack
                .iter()
                .map(|(n, _)| n.clone())
                .chain(std::iter::once(last))
                .collect::<Vec<_>>()
                .join(" → ")
        };
        if let Some(i) = stack.iter().position(|(_, k)| k == key) {
            return Err(format!(
                "import cycle: {}",
                chain(&stack[i..], self.display_name(key))
            ));
        }
        let max = self.ctx.limits().max_import_depth;
        // The script file itself is not an import.
        let depth = stack.len() - usize::from(self.ctx.script_file().is_some());
        if depth >= max {
            return Err(format!(
                "imports nested more than {max} deep (raise --max-import-depth): {}",
                chain(stack, self.display_name(key))
            ));
        }
        stack.push((self.display_name(key), key.to_string()));
        Ok(LoadingGuard {
            loading: &self.loading,
        })
    }

    /// The file `name` (with `.rhai` appended when missing) inside the
    /// script's folder, if it exists there; an error when it resolves
    /// outside the folder.
    fn local_file(&self, name: &str) -> Result<Option<PathBuf>, String> {
        let file = if name.ends_with(".rhai") {
            name.to_string()
        } else {
            format!("{name}.rhai")
        };
        let dir = self.ctx.script_dir();
        let joined = dir.join(&file);
        let resolved = super::files::canonicalish(&joined)?;
        if !resolved.starts_with(dir) {
            return Err(format!(
                "module `{name}` resolves to {}, outside the script's folder {}",
                resolved.display(),
                dir.display()
            ));
        }
        Ok(resolved.is_file().then_some(resolved))
    }
}

fn stdlib_source(name: &str) -> Option<&'static str> {
    let name = name.strip_suffix(".rhai").unwrap_or(name);
    STDLIB.iter().find(|(n, _)| *n == name).map(|(_, s)| *s)
}

impl ModuleResolver for Resolver {
    fn resolve(
        &self,
        engine: &Engine,
        _source: Option<&str>,
        path: &str,
        pos: Position,
    ) -> Result<SharedModule, Box<EvalAltResult>> {
        let in_module =
            |e: Box<EvalAltResult>| Box::new(EvalAltResult::ErrorInModule(path.into(), e, pos));
        let refuse = |m: String| {
            in_module(Box::new(EvalAltResult::ErrorRuntime(
                m.into(),
                Position::NONE,
            )))
        };
        let (key, source) = match self.local_file(path).map_err(refuse)? {
            Some(file) => {
                let text = std::fs::read_to_string(&file)
                    .map_err(|e| refuse(format!("cannot read {}: {e}", file.display())))?;
                (file.display().to_string(), text)
            }
            None => match stdlib_source(path) {
                Some(s) => (format!("<stdlib>/{path}"), s.to_string()),
                None => {
                    return Err(Box::new(EvalAltResult::ErrorModuleNotFound(
                        path.to_string(),
                        pos,
                    )));
                }
            },
        };
        if let Some(m) = self
            .cache
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(&key)
        {
            return Ok(m.clone());
        }
        let _guard = self.enter(&key).map_err(refuse)?;
        let mut ast = engine.compile(&source).map_err(|e| in_module(e.into()))?;
        ast.set_source(key.as_str());
        let module: SharedModule =
            Arc::new(Module::eval_ast_as_new(Scope::new(), &ast, engine).map_err(in_module)?);
        self.cache
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(key, module.clone());
        Ok(module)
    }
}
