//! File access for scripts: the path sandbox every binding goes through
//! ([`ScriptContext::resolve_read`], [`ScriptContext::resolve_write`],
//! [`ScriptContext::write_file`]), atomic writes, and the CSV/text bindings.
//!
//! Rules: relative paths resolve against the script's folder; the resolved
//! path is canonicalised (symlinks followed) and must lie inside the
//! script's folder, the output folder, or a folder allowed on the command
//! line; a script may not overwrite itself; writes go to a temporary file
//! that is renamed into place, so a failed run never leaves half a file.

use super::ScriptContext;
use super::convert::{RhaiResult, runtime_error};
use rhai::{Array, Dynamic, Engine, FuncRegistration};
use std::path::{Component, Path, PathBuf};

/// Why a file could not be read or written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FileError {
    /// The path lies outside every allowed folder.
    #[error("access to `{path}` refused: {reason}")]
    Refused {
        /// The path as given.
        path: String,
        /// Which rule refused it.
        reason: String,
    },
    /// The file does not exist.
    #[error("`{path}` not found (looked for {resolved})")]
    NotFound {
        /// The path as given.
        path: String,
        /// Where it was looked for.
        resolved: String,
    },
    /// The file is larger than the sandbox's string limit, the most a
    /// script could hold of it.
    #[error(
        "`{path}` is {size} bytes, more than the sandbox limit of {limit} (raise it with --max-string-size)"
    )]
    TooLarge {
        /// The path as given.
        path: String,
        /// Its size in bytes.
        size: u64,
        /// The limit in bytes.
        limit: u64,
    },
    /// The operating system failed.
    #[error("`{path}`: {message}")]
    Io {
        /// The path as given.
        path: String,
        /// The operating system's reason.
        message: String,
    },
}

/// Canonicalises the longest existing ancestor of `p` (absolute) and
/// appends the rest lexically; `..` below a missing folder is refused
/// because it cannot be checked against the file system.
pub(crate) fn canonicalish(p: &Path) -> Result<PathBuf, String> {
    let mut existing = p.to_path_buf();
    let mut rest: Vec<std::ffi::OsString> = Vec::new();
    loop {
        match std::fs::canonicalize(&existing) {
            Ok(mut c) => {
                for part in rest.iter().rev() {
                    c.push(part);
                }
                return Ok(c);
            }
            Err(_) => {
                let name = match existing.components().next_back() {
                    Some(Component::Normal(n)) => n.to_os_string(),
                    Some(Component::CurDir) => std::ffi::OsString::new(),
                    Some(Component::ParentDir) => {
                        return Err("`..` below a folder that does not exist".into());
                    }
                    _ => return Err("no existing ancestor".into()),
                };
                if !name.is_empty() {
                    rest.push(name);
                }
                if !existing.pop() {
                    return Err("no existing ancestor".into());
                }
            }
        }
    }
}

fn display_roots(roots: &[PathBuf]) -> String {
    roots
        .iter()
        .map(|r| r.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

impl ScriptContext {
    fn absolute(&self, path: &str) -> PathBuf {
        let p = Path::new(path);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.script_dir().join(p)
        }
    }

    fn roots(&self, write: bool) -> Vec<PathBuf> {
        let mut roots = vec![
            self.script_dir().to_path_buf(),
            self.out_dir().to_path_buf(),
        ];
        roots.extend(self.inner.allow_write.iter().cloned());
        if !write {
            roots.extend(self.inner.allow_read.iter().cloned());
        }
        roots.iter().filter_map(|r| canonicalish(r).ok()).collect()
    }

    fn confine(&self, path: &str, write: bool) -> Result<PathBuf, FileError> {
        let refused = |reason: String| FileError::Refused {
            path: path.to_string(),
            reason,
        };
        if path.is_empty() {
            return Err(refused("the path is empty".into()));
        }
        let resolved = canonicalish(&self.absolute(path)).map_err(refused)?;
        let roots = self.roots(write);
        if !roots.iter().any(|r| resolved.starts_with(r)) {
            let flag = if write {
                "--allow-write"
            } else {
                "--allow-read"
            };
            return Err(refused(format!(
                "it resolves to {}, outside the allowed folders ({}); allow it with {flag} DIR",
                resolved.display(),
                display_roots(&roots)
            )));
        }
        Ok(resolved)
    }

    /// The canonical path of an existing file a script may read, or why not.
    pub fn resolve_read(&self, path: &str) -> Result<PathBuf, FileError> {
        let resolved = self.confine(path, false)?;
        if !resolved.exists() {
            return Err(FileError::NotFound {
                path: path.to_string(),
                resolved: resolved.display().to_string(),
            });
        }
        Ok(resolved)
    }

    /// The canonical path a script may write to (its folder may not exist
    /// yet), or why not.
    pub fn resolve_write(&self, path: &str) -> Result<PathBuf, FileError> {
        let resolved = self.confine(path, true)?;
        if let Some(me) = &self.inner.script_file
            && &resolved == me
        {
            return Err(FileError::Refused {
                path: path.to_string(),
                reason: "a script may not overwrite itself".into(),
            });
        }
        if resolved.is_dir() {
            return Err(FileError::Io {
                path: path.to_string(),
                message: "is a folder".into(),
            });
        }
        Ok(resolved)
    }

    /// Checks the `mtllib` statements of the OBJ file `obj` (already
    /// confined): every material library it names, resolved against the
    /// OBJ's folder as the importer will, must also lie inside the allowed
    /// folders. A library that does not exist is left to the importer (it
    /// warns); one outside the sandbox is refused, so `mtllib ../../x.mtl`
    /// cannot read files the script itself may not.
    pub fn check_obj_libraries(&self, obj: &Path) -> Result<(), FileError> {
        let Ok(text) = std::fs::read(obj) else {
            // The importer reports unreadable files itself.
            return Ok(());
        };
        let text = String::from_utf8_lossy(&text);
        let dir = obj.parent().unwrap_or(obj);
        for line in text.lines() {
            let Some(rest) = line.trim_start().strip_prefix("mtllib") else {
                continue;
            };
            if !rest.starts_with(char::is_whitespace) {
                continue;
            }
            let rest = rest.trim();
            // Both readings of the line: one name per word, or one name
            // with spaces.
            let names = rest.split_whitespace().chain(std::iter::once(rest));
            for name in names.filter(|n| !n.is_empty()) {
                let lib = dir.join(name);
                let shown = lib.display().to_string();
                match self.confine(&shown, false) {
                    Ok(_) => {}
                    Err(FileError::Refused { reason, .. }) => {
                        return Err(FileError::Refused {
                            path: obj.display().to_string(),
                            reason: format!("its `mtllib {name}` {reason}"),
                        });
                    }
                    // `..` below a missing folder and the like: refuse too.
                    Err(e) => {
                        return Err(FileError::Refused {
                            path: obj.display().to_string(),
                            reason: format!("its `mtllib {name}` cannot be checked: {e}"),
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Reads a whole file through the sandbox, refusing one larger than
    /// the string limit ([`super::Limits::max_string_size`], 0 = none)
    /// before reading it: the text could not be held anyway, and a CSV's
    /// cells take some 40 bytes each before Rhai sees them.
    pub fn read_file(&self, path: &str) -> Result<Vec<u8>, FileError> {
        use std::io::Read;
        let resolved = self.resolve_read(path)?;
        let io = |e: std::io::Error| FileError::Io {
            path: path.to_string(),
            message: e.to_string(),
        };
        let limit = self.limits().max_string_size as u64;
        let file = std::fs::File::open(&resolved).map_err(io)?;
        let size = file.metadata().map_err(io)?.len();
        let too_large = |size| FileError::TooLarge {
            path: path.to_string(),
            size,
            limit,
        };
        if limit > 0 && size > limit {
            return Err(too_large(size));
        }
        // The size can change while reading (a file being written): read
        // at most one byte past the limit.
        let mut bytes = Vec::with_capacity(size as usize);
        let cap = if limit > 0 { limit + 1 } else { u64::MAX };
        file.take(cap).read_to_end(&mut bytes).map_err(io)?;
        if limit > 0 && bytes.len() as u64 > limit {
            return Err(too_large(bytes.len() as u64));
        }
        Ok(bytes)
    }

    /// Writes `bytes` through the sandbox, atomically; returns where.
    pub fn write_file(&self, path: &str, bytes: &[u8]) -> Result<PathBuf, FileError> {
        let resolved = self.resolve_write(path)?;
        write_atomic(&resolved, bytes).map_err(|e| FileError::Io {
            path: path.to_string(),
            message: e.to_string(),
        })?;
        Ok(resolved)
    }
}

/// Writes `bytes` to `path` through a temporary file in the same folder and
/// a rename, creating missing folders. Readers never see a partial file.
/// The one atomic writer, shared with images, meshes and plots.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .ok_or_else(|| std::io::Error::other("the path has no folder"))?;
    std::fs::create_dir_all(dir)?;
    if path.file_name().is_none() {
        return Err(std::io::Error::other("the path has no file name"));
    }
    crate::render::atomic_write(path, bytes)
}

fn file_err(call: &str, e: FileError) -> Box<rhai::EvalAltResult> {
    runtime_error(format!("{call}: {e}"))
}

/// Formats one CSV cell; strings are quoted when they need it.
fn csv_cell(v: &Dynamic, row: usize, col: usize) -> RhaiResult<String> {
    if let Ok(i) = v.as_int() {
        Ok(i.to_string())
    } else if let Ok(f) = v.as_float() {
        Ok(f.to_string())
    } else if let Ok(b) = v.as_bool() {
        Ok(b.to_string())
    } else if v.is_string() {
        let s = v.to_string();
        if s.contains([',', '"', '\n', '\r']) || s.starts_with(' ') || s.ends_with(' ') {
            Ok(format!("\"{}\"", s.replace('"', "\"\"")))
        } else {
            Ok(s.to_string())
        }
    } else {
        Err(runtime_error(format!(
            "write_csv: expected numbers or strings, got {} in row {row}, column {col}",
            super::convert::type_of(v)
        )))
    }
}

/// Renders a header and rows as CSV text.
fn csv_text(header: &Array, rows: &Array) -> RhaiResult<String> {
    let mut out = String::new();
    let width = header.len();
    let mut line = |cells: &Array, r: usize| -> RhaiResult<()> {
        let parts = cells
            .iter()
            .enumerate()
            .map(|(c, v)| csv_cell(v, r, c))
            .collect::<RhaiResult<Vec<_>>>()?;
        out.push_str(&parts.join(","));
        out.push('\n');
        Ok(())
    };
    line(header, 0)?;
    for (i, row) in rows.iter().enumerate() {
        let cells = row.read_lock::<Array>().ok_or_else(|| {
            runtime_error(format!(
                "write_csv: expected each row to be an array, row {} is {}",
                i + 1,
                super::convert::type_of(row)
            ))
        })?;
        if width > 0 && cells.len() != width {
            return Err(runtime_error(format!(
                "write_csv: row {} has {} cells; the header has {width}",
                i + 1,
                cells.len()
            )));
        }
        line(&cells, i + 1)?;
    }
    Ok(out)
}

/// Splits CSV text into rows of fields (RFC 4180 quoting).
pub fn parse_csv(text: &str) -> Result<Vec<Vec<String>>, String> {
    let mut rows = Vec::new();
    let mut row = Vec::new();
    let mut field = String::new();
    let mut chars = text.chars().peekable();
    let mut quoted = false;
    let mut line = 1;
    let mut any = false;
    while let Some(c) = chars.next() {
        if quoted {
            match c {
                '"' if chars.peek() == Some(&'"') => {
                    chars.next();
                    field.push('"');
                }
                '"' => quoted = false,
                '\n' => {
                    line += 1;
                    field.push(c);
                }
                _ => field.push(c),
            }
            continue;
        }
        match c {
            '"' if field.is_empty() => {
                quoted = true;
                any = true;
            }
            ',' => {
                row.push(std::mem::take(&mut field));
                any = true;
            }
            '\r' => {}
            '\n' => {
                line += 1;
                if any || !field.is_empty() {
                    row.push(std::mem::take(&mut field));
                    rows.push(std::mem::take(&mut row));
                }
                any = false;
            }
            _ => {
                field.push(c);
                any = true;
            }
        }
    }
    if quoted {
        return Err(format!("unterminated quoted field at line {line}"));
    }
    if any || !field.is_empty() {
        row.push(field);
        rows.push(row);
    }
    Ok(rows)
}

fn csv_value(s: String) -> Dynamic {
    if let Ok(i) = s.trim().parse::<i64>() {
        Dynamic::from_int(i)
    } else if let Ok(f) = s.trim().parse::<f64>() {
        Dynamic::from_float(f)
    } else {
        Dynamic::from(s)
    }
}

/// Registers `write_csv`, `read_csv`, `write_text`, `read_text`,
/// `file_exists` and `out_path`.
pub fn register(engine: &mut Engine, ctx: &ScriptContext) {
    let c = ctx.clone();
    FuncRegistration::new("write_csv")
        .with_comments(["/// Writes a CSV table: `write_csv(path, [\"x\", \"E\"], [[0.0, 1.5], ...])`. Returns the path written."])
        .with_params_info(["path: &str", "header: Array", "rows: Array", "String"])
        .register_into_engine(engine, move |path: &str, header: Array, rows: Array| -> RhaiResult<String> {
            let text = csv_text(&header, &rows)?;
            c.write_file(path, text.as_bytes())
                .map(|p| p.display().to_string())
                .map_err(|e| file_err("write_csv", e))
        });
    let c = ctx.clone();
    FuncRegistration::new("read_csv")
        .with_comments([
            "/// Reads a CSV file as an array of rows, header first; numeric cells become numbers.",
        ])
        .with_params_info(["path: &str", "Array"])
        .register_into_engine(engine, move |path: &str| -> RhaiResult<Array> {
            let bytes = c.read_file(path).map_err(|e| file_err("read_csv", e))?;
            let text = String::from_utf8(bytes)
                .map_err(|_| runtime_error(format!("read_csv: `{path}` is not UTF-8 text")))?;
            let rows =
                parse_csv(&text).map_err(|e| runtime_error(format!("read_csv: `{path}`: {e}")))?;
            Ok(rows
                .into_iter()
                .enumerate()
                .map(|(i, r)| {
                    let cells: Array = if i == 0 {
                        r.into_iter().map(Dynamic::from).collect()
                    } else {
                        r.into_iter().map(csv_value).collect()
                    };
                    Dynamic::from_array(cells)
                })
                .collect())
        });
    let c = ctx.clone();
    FuncRegistration::new("write_text")
        .with_comments(["/// Writes a string to a file (atomically). Returns the path written."])
        .with_params_info(["path: &str", "text: &str", "String"])
        .register_into_engine(
            engine,
            move |path: &str, text: &str| -> RhaiResult<String> {
                c.write_file(path, text.as_bytes())
                    .map(|p| p.display().to_string())
                    .map_err(|e| file_err("write_text", e))
            },
        );
    let c = ctx.clone();
    FuncRegistration::new("read_text")
        .with_comments(["/// Reads a whole text file."])
        .with_params_info(["path: &str", "String"])
        .register_into_engine(engine, move |path: &str| -> RhaiResult<String> {
            let bytes = c.read_file(path).map_err(|e| file_err("read_text", e))?;
            String::from_utf8(bytes)
                .map_err(|_| runtime_error(format!("read_text: `{path}` is not UTF-8 text")))
        });
    let c = ctx.clone();
    FuncRegistration::new("file_exists")
        .with_comments([
            "/// True when a readable file exists at the path (inside the allowed folders).",
        ])
        .with_params_info(["path: &str", "bool"])
        .register_into_engine(engine, move |path: &str| -> bool {
            c.resolve_read(path).is_ok()
        });
    let c = ctx.clone();
    FuncRegistration::new("out_path")
        .with_comments(["/// The path of `name` inside the output folder (`out/` by default): `img.save(out_path(\"room.png\"))`."])
        .with_params_info(["name: &str", "String"])
        .register_into_engine(engine, move |name: &str| -> String {
            c.out_dir().join(name).display().to_string()
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trip_with_quotes() {
        let header: Array = vec!["name".into(), "value".into()];
        let rows: Array = vec![
            Dynamic::from_array(vec!["a, \"b\"".into(), Dynamic::from_float(0.5)]),
            Dynamic::from_array(vec!["plain".into(), Dynamic::from_int(3)]),
        ];
        let text = csv_text(&header, &rows).unwrap();
        assert_eq!(text, "name,value\n\"a, \"\"b\"\"\",0.5\nplain,3\n");
        let parsed = parse_csv(&text).unwrap();
        assert_eq!(
            parsed,
            vec![
                vec!["name".to_string(), "value".into()],
                vec!["a, \"b\"".into(), "0.5".into()],
                vec!["plain".into(), "3".into()],
            ]
        );
    }

    #[test]
    fn csv_rejects_ragged_rows_and_bad_quotes() {
        let header: Array = vec!["a".into(), "b".into()];
        let rows: Array = vec![Dynamic::from_array(vec![Dynamic::from_int(1)])];
        assert!(csv_text(&header, &rows).is_err());
        assert!(parse_csv("a,\"b\n").is_err());
    }

    #[test]
    fn canonicalish_appends_missing_parts_and_refuses_dotdot_below_them() {
        let d = tempfile::tempdir().unwrap();
        let base = std::fs::canonicalize(d.path()).unwrap();
        assert_eq!(
            canonicalish(&base.join("new/sub/f.csv")).unwrap(),
            base.join("new/sub/f.csv")
        );
        assert!(canonicalish(&base.join("new/../../x")).is_err());
        assert_eq!(canonicalish(&base.join("./a")).unwrap(), base.join("a"));
    }
}
