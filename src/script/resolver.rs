//! `import "name" as m;` — modules come from the script's folder (confined
//! to it: the path is canonicalised and must stay inside, unlike Rhai's
//! `FileModuleResolver`), then from the standard library embedded in the
//! binary, so `import "shapes"` works from anywhere.

use super::ScriptContext;
use rhai::{Engine, EvalAltResult, Module, ModuleResolver, Position, Scope};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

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
}

impl Resolver {
    /// A resolver for scripts run under `ctx`.
    pub fn new(ctx: ScriptContext) -> Resolver {
        Resolver {
            ctx,
            cache: Mutex::new(HashMap::new()),
        }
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
