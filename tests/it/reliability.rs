//! Reliability and security promises (issue 8), each checked so that it
//! fails if the promise breaks: import cycles, the script sandbox (limits,
//! paths, self-overwrite, `eval`), limits set from the command line,
//! cancellation (library, script and CLI, with no partial files),
//! determinism of the whole pipeline across thread counts, budgets, and
//! fuzz-like property tests (no panic on arbitrary OBJ text or scripts).

use penumbra::control::Control;
use penumbra::geom::DVec3;
use penumbra::script::{self, ErrorKind, Limits, ScriptContext, ScriptError, Settings};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

// ---------------------------------------------------------------------------
// Helpers.

/// A temporary tree: scripts live in `work/`, output goes to `out/`, and
/// the root (outside both) holds files scripts must not reach.
struct Sandbox {
    dir: tempfile::TempDir,
}

impl Sandbox {
    fn new() -> Sandbox {
        let sb = Sandbox {
            dir: tempfile::tempdir().unwrap(),
        };
        std::fs::create_dir_all(sb.work()).unwrap();
        sb
    }

    fn root(&self) -> &Path {
        self.dir.path()
    }

    fn work(&self) -> PathBuf {
        self.dir.path().join("work")
    }

    fn out(&self) -> PathBuf {
        self.dir.path().join("out")
    }

    fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.work().join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn settings(&self, limits: Limits) -> (Settings, Arc<Mutex<Vec<String>>>) {
        let lines = Arc::new(Mutex::new(Vec::new()));
        let sink = lines.clone();
        let s = Settings {
            out_dir: Some(self.out()),
            quiet: true,
            limits,
            output: Some(Arc::new(move |l: &str| {
                sink.lock().unwrap().push(l.to_string())
            })),
            ..Settings::default()
        };
        (s, lines)
    }

    /// Runs `source` saved as `work/name`; the printed lines or the error.
    fn run_with(
        &self,
        name: &str,
        source: &str,
        limits: Limits,
    ) -> Result<Vec<String>, ScriptError> {
        let file = self.write(name, source);
        let (s, lines) = self.settings(limits);
        let _ = script::run_file(&file, s, &[])?;
        let l = lines.lock().unwrap().clone();
        Ok(l)
    }

    fn run(&self, source: &str) -> Result<Vec<String>, ScriptError> {
        self.run_with("test.rhai", source, Limits::default())
    }

    fn err_with(&self, source: &str, limits: Limits) -> ScriptError {
        match self.run_with("test.rhai", source, limits) {
            Ok(out) => panic!("expected an error from {source:?}, got output {out:?}"),
            Err(e) => e,
        }
    }

    fn err(&self, source: &str) -> ScriptError {
        self.err_with(source, Limits::default())
    }
}

fn assert_msg(e: &ScriptError, needle: &str) {
    assert!(e.message.contains(needle), "expected {needle:?} in:\n{e}");
}

/// Files whose name marks an unfinished atomic write, anywhere under `dir`.
fn temp_files(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if e.file_name().to_string_lossy().ends_with(".tmp") {
                found.push(p);
            }
        }
    }
    found
}

/// A floor, a box standing on it and a square lamp above: a scene with an
/// occluder, small enough for every stage to run in well under a second.
const SMALL_SCENE_RHAI: &str = r#"
let s = scene();
let grey = diffuse(0.5);
s.add_quad([0, 0, 0], [0, 0, 2], [2, 0, 0], grey);
s.add_box([0.8, 0, 0.8], [1.2, 0.4, 1.2], grey);
s.add_quad([0.8, 1.5, 0.8], [0.4, 0, 0], [0, 0, 0.4], material(#{ emission: [5, 5, 5] }));
"#;

// ---------------------------------------------------------------------------
// 1. Import cycles and depth.

#[test]
fn import_cycle_is_an_error_naming_the_chain() {
    let sb = Sandbox::new();
    sb.write("a.rhai", "import \"b\" as b;\nfn fa() { 1 }\n");
    sb.write("b.rhai", "import \"a\" as a;\nfn fb() { 2 }\n");
    let e = sb.err("import \"a\" as a;\nprint(a::fa());\n");
    assert_eq!(e.kind, ErrorKind::Runtime, "{e}");
    assert_msg(&e, "import cycle: a.rhai → b.rhai → a.rhai");
    assert_eq!(e.line, Some(1), "{e}");

    // A module importing itself.
    sb.write("me.rhai", "import \"me\" as me;\n");
    assert_msg(
        &sb.err("import \"me\" as m;"),
        "import cycle: me.rhai → me.rhai",
    );

    // Importing the running script back closes a cycle through it.
    sb.write("back.rhai", "import \"test\" as t;\n");
    assert_msg(
        &sb.err("import \"back\" as b;"),
        "import cycle: test.rhai → back.rhai → test.rhai",
    );

    // A diamond (two modules sharing a third) is not a cycle.
    sb.write("c.rhai", "fn fc() { 3 }\n");
    sb.write("l.rhai", "import \"c\" as c;\nfn fl() { c::fc() }\n");
    sb.write("r.rhai", "import \"c\" as c;\nfn fr() { c::fc() }\n");
    assert_eq!(
        sb.run("import \"l\" as l; import \"r\" as r; print(l::fl() + r::fr());")
            .unwrap(),
        vec!["6"]
    );
}

#[test]
fn import_chains_deeper_than_the_limit_are_refused() {
    let sb = Sandbox::new();
    let n = 12;
    for i in 0..n {
        sb.write(
            &format!("m{i}.rhai"),
            &format!(
                "import \"m{}\" as next;\nfn depth() {{ next::depth() + 1 }}\n",
                i + 1
            ),
        );
    }
    sb.write(&format!("m{n}.rhai"), "fn depth() { 0 }\n");
    let src = "import \"m0\" as m;\nprint(m::depth());\n";
    let deep = Limits {
        max_import_depth: 8,
        ..Limits::default()
    };
    let e = sb.err_with(src, deep);
    assert_msg(&e, "imports nested more than 8 deep");
    assert_msg(&e, "m0.rhai → m1.rhai");
    // The default (32) allows the chain.
    assert_eq!(sb.run(src).unwrap(), vec![n.to_string()]);
}

// ---------------------------------------------------------------------------
// 2. Sandbox.

#[test]
fn operation_call_depth_and_size_limits_stop_scripts() {
    let sb = Sandbox::new();
    let ops = Limits {
        max_operations: 100_000,
        ..Limits::default()
    };
    let t = Instant::now();
    let e = sb.err_with("let x = 0;\nwhile true { x += 1; }\n", ops);
    assert_msg(&e, "too many operations");
    assert!(t.elapsed() < Duration::from_secs(3));

    let calls = Limits {
        max_call_levels: 16,
        ..Limits::default()
    };
    let src = "fn down(n) { if n == 0 { 0 } else { down(n - 1) + 1 } }\nprint(down(40));";
    assert_msg(&sb.err_with(src, calls), "too many nested function calls");
    assert_eq!(sb.run(src).unwrap(), vec!["40"]);

    let small = Limits {
        max_string_size: 1000,
        max_array_size: 1000,
        max_map_size: 100,
        ..Limits::default()
    };
    let e = sb.err_with("let s = \"x\"; for i in 0..20 { s += s; }", small.clone());
    assert_msg(&e, "exceeds the sandbox limit");
    let e = sb.err_with("let a = [0]; a.pad(5000, 1);", small.clone());
    assert_msg(&e, "exceeds the sandbox limit");
    let e = sb.err_with("let a = []; for i in 0..5000 { a.push(i); }", small.clone());
    assert_msg(&e, "exceeds the sandbox limit");
    // Rhai checks a map's size when the map is next used, not at each
    // `m[k] = v` (so a loop can grow a map until the operation limit).
    let e = sb.err_with(
        "let m = #{}; for i in 0..500 { m[`k${i}`] = i; }\nprint(m.len());",
        small.clone(),
    );
    assert_msg(&e, "exceeds the sandbox limit");
    let e = sb.err_with(
        "let m = #{}; for i in 0..500 { let n = #{}; n[`k${i}`] = i; m += n; }",
        small.clone(),
    );
    assert_msg(&e, "exceeds the sandbox limit");
    // Under the limits the same shapes are fine.
    sb.run_with(
        "ok.rhai",
        "let s = \"x\"; for i in 0..5 { s += s; } let m = #{}; for i in 0..50 { m[`k${i}`] = i; }",
        small,
    )
    .unwrap();
}

#[test]
fn eval_is_refused_in_every_spelling() {
    let sb = Sandbox::new();
    for src in [
        "let x = eval(\"40 + 2\"); print(x);",
        "let f = Fn(\"eval\"); print(f.call(\"40 + 2\"));",
        "print(call(Fn(\"eval\"), \"40 + 2\"));",
    ] {
        let e = sb.err(src);
        assert!(e.message.contains("eval"), "{src}: {e}");
    }
    // As a method it does not even parse.
    let e = sb.err("print(\"40 + 2\".eval());");
    assert_eq!(e.kind, ErrorKind::Parse, "{e}");
}

/// One call per file-touching binding; `{}` is replaced by the path.
/// Every binding in `src/script` that reads or writes a file is here (see
/// `every_file_binding_is_covered`).
const READERS: &[(&str, &str)] = &[
    ("load_obj", r#"load_obj("{}")"#),
    ("read_csv", r#"read_csv("{}")"#),
    ("read_text", r#"read_text("{}")"#),
];
const WRITERS: &[(&str, &str)] = &[
    ("write_csv", r#"write_csv("{}", ["a"], [[1]])"#),
    ("write_text", r#"write_text("{}", "x")"#),
    ("img.save", r#"img.save("{}")"#),
    ("img.save(opts)", r#"img.save("{}", #{ exposure: 0.0 })"#),
    ("plot.save", r#"p.save("{}")"#),
    ("m.save_mesh", r#"m.save_mesh("{}")"#),
    (
        "m.save_mesh(opts)",
        r#"m.save_mesh("{}", #{ subdivisions: 1 })"#,
    ),
    ("plane.save", r#"plane.save("{}")"#),
];

/// A script preamble making `img`, `p`, `m` and `plane` for the writers.
fn writer_preamble() -> String {
    format!(
        "{SMALL_SCENE_RHAI}
let g = global_pass(s, #{{ accuracy: \"low\" }});
let m = local_pass(g, #{{ max_triangles: 64 }});
let img = g.render(camera(#{{ eye: [1, 1, 3], target: [1, 0, 1], width: 8, height: 6 }}));
let plane = m.polygon_image(0, #{{ width: 8, height: 8 }});
let p = plot(#{{ x: [1, 2], y: [1, 4] }});
"
    )
}

/// Runs every call on every path in one script; returns, per call and
/// path, the error message ("OK: ..." when it did not fail).
fn try_all(sb: &Sandbox, calls: &[(&str, &str)], paths: &[String]) -> Vec<(String, String)> {
    let mut src = writer_preamble();
    let mut cases = Vec::new();
    for (name, call) in calls {
        for p in paths {
            let ext = match *name {
                "load_obj" => "obj",
                "read_csv" | "write_csv" => "csv",
                "m.save_mesh" | "m.save_mesh(opts)" => "ply",
                n if n.contains("save") => "png",
                _ => "txt",
            };
            let path = p.replace("EXT", ext);
            src.push_str(&format!(
                "try {{ {}; print(\"OK: {name}\"); }} catch (e) {{ print(`${{e}}`); }}\n",
                call.replace("{}", &path)
            ));
            cases.push((format!("{name}({path})"), path));
        }
    }
    let out = sb.run_with("probe.rhai", &src, Limits::default()).unwrap();
    assert_eq!(out.len(), cases.len(), "{out:?}");
    cases.into_iter().map(|(c, _)| c).zip(out).collect()
}

#[test]
fn path_traversal_is_refused_by_every_file_binding() {
    let sb = Sandbox::new();
    let root = sb.root().to_path_buf();
    // Files outside the sandbox worth stealing or clobbering.
    for ext in ["obj", "csv", "txt", "png", "ply"] {
        std::fs::write(root.join(format!("secret.{ext}")), "v 0 0 0\n").unwrap();
    }
    // Symlinks inside the script folder pointing outside it.
    #[cfg(unix)]
    {
        for ext in ["obj", "csv", "txt", "png", "ply"] {
            std::os::unix::fs::symlink(
                root.join(format!("secret.{ext}")),
                sb.work().join(format!("link.{ext}")),
            )
            .unwrap();
        }
        std::os::unix::fs::symlink(&root, sb.work().join("up")).unwrap();
    }
    let outside = tempfile::tempdir().unwrap();
    let abs = outside.path().join("abs.EXT").display().to_string();
    let mut reads = vec![
        "../secret.EXT".to_string(),
        "sub/../../secret.EXT".to_string(),
        root.join("secret.EXT").display().to_string(),
        "/etc/passwd".to_string(),
    ];
    let mut writes = vec![
        "../evil.EXT".to_string(),
        "new/../../evil.EXT".to_string(),
        abs.clone(),
        "../out/../evil2.EXT".to_string(),
    ];
    if cfg!(unix) {
        reads.push("link.EXT".into());
        reads.push("up/secret.EXT".into());
        writes.push("up/evil3.EXT".into());
        // A file symlink to one outside: writing through it would clobber it.
        writes.push("link.EXT".into());
    }
    for (case, msg) in try_all(&sb, READERS, &reads)
        .into_iter()
        .chain(try_all(&sb, WRITERS, &writes))
    {
        // Outside the allowed folders, or `..` below a missing folder
        // (which cannot be checked): refused either way.
        assert!(
            msg.contains("refused")
                && (msg.contains("outside the allowed folders") || msg.contains("`..` below")),
            "{case}: {msg}"
        );
    }
    // Nothing was written outside.
    let stray: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with("evil"))
        .collect();
    assert!(stray.is_empty(), "{stray:?}");
    for ext in ["obj", "csv", "txt", "png", "ply"] {
        let secret = std::fs::read_to_string(root.join(format!("secret.{ext}"))).unwrap();
        assert_eq!(secret, "v 0 0 0\n", "secret.{ext} was overwritten");
    }
    assert_eq!(std::fs::read_dir(outside.path()).unwrap().count(), 0);
    assert!(temp_files(sb.root()).is_empty());
    // `file_exists` tells nothing of files outside: false for each of them
    // (they all exist), true for one inside.
    std::fs::write(sb.work().join("here.txt"), "x").unwrap();
    let mut probe = String::new();
    for p in &reads {
        probe.push_str(&format!(
            "print(file_exists({:?}));\n",
            p.replace("EXT", "txt")
        ));
    }
    probe.push_str("print(file_exists(\"here.txt\"));\n");
    let said = sb
        .run_with("exists.rhai", &probe, Limits::default())
        .unwrap();
    let mut want = vec!["false".to_string(); reads.len()];
    want.push("true".into());
    assert_eq!(said, want, "{reads:?}");

    // The same calls inside the sandbox succeed (so the probe can fail).
    std::fs::write(
        sb.work().join("in.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n",
    )
    .unwrap();
    std::fs::write(sb.work().join("in.csv"), "a\n1\n").unwrap();
    std::fs::write(sb.work().join("in.txt"), "x").unwrap();
    for (case, msg) in try_all(&sb, READERS, &["in.EXT".to_string()])
        .into_iter()
        .chain(try_all(&sb, WRITERS, &["ok/w.EXT".to_string()]))
    {
        assert!(msg.starts_with("OK"), "{case}: {msg}");
    }
}

#[test]
fn obj_material_libraries_outside_the_sandbox_are_refused() {
    let sb = Sandbox::new();
    std::fs::write(sb.root().join("secret.mtl"), "newmtl m\nKd 0.5 0.5 0.5\n").unwrap();
    let obj = "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n";
    for lib in ["../secret.mtl", "/etc/passwd", "ok.mtl ../secret.mtl"] {
        sb.write("x.obj", &format!("mtllib {lib}\n{obj}"));
        let e = sb.err("load_obj(\"x.obj\")");
        assert_msg(&e, "refused");
        assert_msg(&e, "mtllib");
    }
    // A library next to the OBJ (or a missing one: a warning) is fine.
    std::fs::write(sb.work().join("ok.mtl"), "newmtl m\nKd 0.5 0.5 0.5\n").unwrap();
    sb.write("x.obj", &format!("mtllib ok.mtl\nusemtl m\n{obj}"));
    sb.run("load_obj(\"x.obj\")").unwrap();
    sb.write("x.obj", &format!("mtllib missing.mtl\n{obj}"));
    sb.run("load_obj(\"x.obj\")").unwrap();
}

#[test]
fn a_script_may_not_overwrite_itself_by_any_spelling() {
    let sb = Sandbox::new();
    let me = sb.work().join("probe.rhai");
    std::fs::create_dir_all(sb.work().join("sub")).unwrap();
    let spellings = [
        "probe.rhai".to_string(),
        "./probe.rhai".to_string(),
        "sub/../probe.rhai".to_string(),
        me.display().to_string(),
    ];
    let writers: Vec<(&str, &str)> = WRITERS
        .iter()
        .copied()
        .filter(|(n, _)| !n.contains("opts"))
        .collect();
    for (case, msg) in try_all(&sb, &writers, &spellings) {
        // save_mesh looks at the extension first: a script is no mesh.
        let ok = msg.contains("may not overwrite itself")
            || (case.starts_with("m.save_mesh") && msg.contains("expected a .glb or .ply"));
        assert!(ok, "{case}: {msg}");
    }
    let text = std::fs::read_to_string(&me).unwrap();
    assert!(text.contains("global_pass"), "the script was overwritten");
}

#[test]
fn every_file_binding_is_covered() {
    // A binding that touches files goes through the sandbox helpers of
    // `files.rs`; each helper call site outside it must belong to a binding
    // the tests above probe. Every file of `src/script` is read, a new one
    // included, and any file access of its own outside the helpers fails
    // the test: reading counts as much as writing.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/script");
    let raw = [
        "std::fs::write",
        "fs::write(",
        "File::create",
        "File::open",
        "OpenOptions",
        "std::fs::read",
        "fs::read(",
        "read_to_string(",
        "std::fs::copy",
        "std::fs::rename",
        "remove_file",
        "read_dir(",
    ];
    let helpers = [
        "resolve_read(",
        "resolve_write(",
        "read_file(",
        "write_file(",
        "writable(",
    ];
    let mut sites = Vec::new();
    let mut own_reads = Vec::new();
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".rs"))
        .collect();
    files.sort();
    assert!(files.len() >= 13, "{files:?}");
    for f in &files {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        // Unit tests at the end of a file may touch their own temp files.
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        for (i, line) in code.lines().enumerate() {
            let at = format!("{f}:{}", i + 1);
            if line.trim_start().starts_with("//") {
                continue;
            }
            // The sandbox itself and the module resolver (confined to the
            // script's folder, tested in `scripts::imports_are_confined…`).
            if f == "files.rs" || f == "resolver.rs" {
                continue;
            }
            if helpers.iter().any(|n| line.contains(n)) && !line.contains("fn writable(") {
                sites.push(at.clone());
            }
            if raw.iter().any(|n| line.contains(n)) {
                own_reads.push(at);
            }
        }
    }
    // load_obj (scene.rs); image save, the `writable` helper itself and
    // plot save (render.rs); save_mesh (local.rs). Polygon images are
    // saved by the image `save`. A new site means a new binding to add to
    // READERS/WRITERS above, then to this count.
    assert_eq!(sites.len(), 5, "file-touching call sites: {sites:?}");
    // The only other accesses: the memory check in limits.rs reads fixed
    // `/proc` files, and `run_file` and `check_file` in mod.rs read the
    // script named on the command line, not a path a script chose.
    assert_eq!(
        own_reads
            .iter()
            .map(|s| s.split(':').next().unwrap())
            .collect::<Vec<_>>(),
        vec!["limits.rs", "mod.rs", "mod.rs"],
        "file access outside the sandbox helpers: {own_reads:?}"
    );
}

// ---------------------------------------------------------------------------
// Limits from the command line.

fn penumbra_cmd(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_penumbra"));
    c.current_dir(dir)
        .arg("--quiet")
        .arg("--out")
        .arg(dir.join("out"));
    c
}

#[test]
fn print_to_a_closed_pipe_does_not_panic() {
    // `penumbra run script | head -1`: the reader leaves after one line.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("lines.rhai");
    std::fs::write(&file, "for i in 0..20000 { print(`line ${i}`); }\n").unwrap();
    let mut child = penumbra_cmd(dir.path())
        .arg("run")
        .arg(&file)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 4];
    let mut out = child.stdout.take().unwrap();
    std::io::Read::read_exact(&mut out, &mut first).unwrap();
    drop(out);
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "stderr: {stderr}");
}

/// Runs `penumbra FLAGS run file`; (exit code, stderr).
fn cli(dir: &Path, flags: &[&str], file: &Path) -> (i32, String) {
    let o = penumbra_cmd(dir)
        .args(flags)
        .arg("run")
        .arg(file)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn command_line_flags_change_the_limits() {
    let sb = Sandbox::new();
    let cases: &[(&str, &str, &str, &str)] = &[
        (
            "--max-operations",
            "2000",
            "let x = 0; for i in 0..10000 { x += i; }",
            "too many operations",
        ),
        (
            "--max-call-depth",
            "5",
            "fn d(n) { if n == 0 { 0 } else { d(n - 1) } } d(20);",
            "too many nested function calls",
        ),
        (
            "--max-call-levels",
            "5",
            "fn d(n) { if n == 0 { 0 } else { d(n - 1) } } d(20);",
            "too many nested function calls",
        ),
        (
            "--max-string-size",
            "100",
            "let s = \"\"; for i in 0..200 { s += \"x\"; }",
            "exceeds the sandbox limit",
        ),
        (
            "--max-array-size",
            "50",
            "let a = []; for i in 0..100 { a.push(i); }",
            "exceeds the sandbox limit",
        ),
        (
            "--max-map-size",
            "10",
            "let m = #{}; for i in 0..20 { m[`k${i}`] = i; } print(m.len());",
            "exceeds the sandbox limit",
        ),
        (
            "--max-image-pixels",
            "100",
            "camera(#{ eye: [0, 0, 1], target: [0, 0, 0], width: 20, height: 20 });",
            "more than the sandbox limit of 100",
        ),
        // Index assignment into a map escapes Rhai's map size limit; the
        // memory check (every 65,536 operations) catches the growth.
        (
            "--max-memory",
            "64",
            "let m = #{}; for i in 0..400000 { m[`k${i}`] = blob(100); }",
            "MiB, more than the sandbox limit of 64 MiB (a runaway map or array? raise it with --max-memory)",
        ),
    ];
    for (i, (flag, value, src, needle)) in cases.iter().enumerate() {
        let file = sb.write(&format!("c{i}.rhai"), src);
        let (code, err) = cli(sb.root(), &[], &file);
        assert_eq!(code, 0, "{flag}: the default limit should allow it: {err}");
        let (code, err) = cli(sb.root(), &[flag, value], &file);
        assert_eq!(code, 1, "{flag} {value}: {err}");
        assert!(err.contains(needle), "{flag} {value}: {err}");
    }
    // Files larger than the string limit are refused before they are read
    // (a CSV's cells took some 40 bytes each before Rhai's size checks).
    sb.write("big.csv", &"1,2,3\n".repeat(100));
    let file = sb.write(
        "big.rhai",
        "try { read_csv(\"big.csv\"); } catch (e) { print(e); throw e; }",
    );
    assert_eq!(cli(sb.root(), &[], &file).0, 0);
    let (code, err) = cli(sb.root(), &["--max-string-size", "500"], &file);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("read_csv: `big.csv` is 600 bytes, more than the sandbox limit of 500"),
        "{err}"
    );
    let file = sb.write("bigt.rhai", "read_text(\"big.csv\");");
    let (code, err) = cli(sb.root(), &["--max-string-size", "599"], &file);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("read_text: `big.csv` is 600 bytes"), "{err}");
    assert_eq!(cli(sb.root(), &["--max-string-size", "600"], &file).0, 0);
    // Import depth.
    sb.write("i0.rhai", "import \"i1\" as n;");
    sb.write("i1.rhai", "import \"i2\" as n;");
    sb.write("i2.rhai", "");
    let file = sb.write("imp.rhai", "import \"i0\" as n;");
    assert_eq!(cli(sb.root(), &[], &file).0, 0);
    let (code, err) = cli(sb.root(), &["--max-import-depth", "2"], &file);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("imports nested more than 2 deep"), "{err}");
}

// ---------------------------------------------------------------------------
// 3. Cancellation.

/// Cancels `control` after `delay`; returns when the flag was set.
fn cancel_after(control: &Control, delay: Duration) -> std::thread::JoinHandle<Instant> {
    let c = control.clone();
    std::thread::spawn(move || {
        std::thread::sleep(delay);
        c.cancel();
        Instant::now()
    })
}

/// Runs a high-accuracy global pass on `scene`, cancels it after `delay`
/// and checks it returns `Cancelled` within a second of the flag.
fn check_global_pass_cancels(scene: &penumbra::scene::Scene, delay: Duration) {
    use penumbra::global::{Accuracy, GlobalError, GlobalOptions, global_pass};
    let tracer = penumbra::trace::Tracer::new(scene);
    // Finer than the "high" preset so the pass outlasts the delay.
    let mut opts = GlobalOptions::with_accuracy(Accuracy::High);
    opts.tolerance = Some(0.02);
    check_cancels(
        "global pass",
        delay,
        |c| {
            // The sub-stage it stopped in, printed for a failing lag.
            let stage = Arc::new(Mutex::new(String::new()));
            let seen = stage.clone();
            let c = c.clone().with_progress(Arc::new(move |st: &str, _, _| {
                *seen.lock().unwrap() = st.to_string();
            }));
            let r = global_pass(scene, &tracer, None, &opts, &c);
            eprintln!("global pass returned during `{}`", stage.lock().unwrap());
            r
        },
        |r| matches!(r, Err(GlobalError::Cancelled(_))),
    );
}

#[test]
fn cancelling_a_global_pass_on_the_exhibit_room_returns_within_a_second() {
    let scene = penumbra::scene::library::exhibit_room().unwrap();
    check_global_pass_cancels(&scene, Duration::from_millis(400));
}

/// Initial linking checks the flag every 64 sources inside each receiver's
/// task: once per receiver lagged 8–13 s on the gallery (1,741 polygons).
#[test]
fn cancelling_initial_linking_on_the_gallery_returns_within_a_second() {
    let scene = penumbra::scene::library::gallery().unwrap();
    check_global_pass_cancels(&scene, Duration::from_millis(300));
}

#[test]
fn cancelling_a_script_inside_a_stage_returns_cancelled_within_a_second() {
    let sb = Sandbox::new();
    let file = sb.write(
        "long.rhai",
        "let s = scene_library(\"gallery\");\nlet g = global_pass(s, #{ accuracy: \"high\" });\nwrite_text(out_path(\"after.txt\"), \"x\");\n",
    );
    let (s, _) = sb.settings(Limits::default());
    let flagged = cancel_after(&s.control, Duration::from_millis(500));
    let r = script::run_file(&file, s, &[]);
    let done = Instant::now();
    let flagged = flagged.join().unwrap();
    assert!(
        done >= flagged,
        "the script finished before the cancellation"
    );
    let e = r.unwrap_err();
    assert_eq!(e.kind, ErrorKind::Cancelled, "{e}");
    assert!(
        done - flagged < Duration::from_secs(1),
        "{:?}",
        done - flagged
    );
    assert!(!sb.out().join("after.txt").exists());
}

#[cfg(unix)]
#[test]
fn penumbra_run_exits_130_on_ctrl_c_and_leaves_no_partial_files() {
    use std::io::BufRead;
    let sb = Sandbox::new();
    let file = sb.write(
        "long.rhai",
        "write_text(out_path(\"before.txt\"), \"complete\");\nprint(\"ready\");\nlet s = scene_library(\"gallery\");\nlet g = global_pass(s, #{ accuracy: \"high\" });\nwrite_text(out_path(\"after.txt\"), \"x\");\n",
    );
    let mut child = penumbra_cmd(sb.root())
        .arg("run")
        .arg(&file)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    stdout.read_line(&mut line).unwrap();
    assert_eq!(line.trim(), "ready");
    std::thread::sleep(Duration::from_millis(300));
    let sent = Instant::now();
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    let lag = sent.elapsed();
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        std::io::Read::read_to_string(&mut e, &mut err).unwrap();
    }
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("cancelled"), "{err}");
    assert!(lag < Duration::from_secs(2), "exited {lag:?} after Ctrl-C");
    assert_eq!(
        std::fs::read_to_string(sb.out().join("before.txt")).unwrap(),
        "complete"
    );
    assert!(!sb.out().join("after.txt").exists());
    assert!(
        temp_files(sb.root()).is_empty(),
        "{:?}",
        temp_files(sb.root())
    );
}

/// A real Ctrl-C (SIGINT) into `penumbra repl` during a long stage, as a
/// user at a terminal sends it: the stage stops, the session reads on
/// within a second, its variables intact, and the REPL exits normally.
#[cfg(unix)]
#[test]
fn ctrl_c_in_the_repl_cancels_the_stage_and_keeps_the_session() {
    use std::io::{BufRead, Write};
    let sb = Sandbox::new();
    let mut child = penumbra_cmd(sb.root())
        .arg("repl")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
    writeln!(
        stdin,
        "let keep = 42; let s = scene_library(\"gallery\"); print(\"ready\");"
    )
    .unwrap();
    writeln!(
        stdin,
        "let g = global_pass(s, #{{ accuracy: \"high\" }}); print(\"finished\");"
    )
    .unwrap();
    stdin.flush().unwrap();
    let mut line = String::new();
    stdout.read_line(&mut line).unwrap();
    assert_eq!(line.trim(), "ready");
    std::thread::sleep(Duration::from_millis(500));
    let sent = Instant::now();
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    writeln!(stdin, "print(`after ${{keep}} ${{s.polygon_count()}}`);").unwrap();
    stdin.flush().unwrap();
    line.clear();
    stdout.read_line(&mut line).unwrap();
    let lag = sent.elapsed();
    assert_eq!(line.trim(), "after 42 1741", "the stage was not cancelled");
    assert!(lag < Duration::from_secs(1), "back {lag:?} after Ctrl-C");
    drop(stdin);
    let status = child.wait().unwrap();
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        std::io::Read::read_to_string(&mut e, &mut err).unwrap();
    }
    assert!(status.success(), "{status:?}: {err}");
    assert!(err.contains("cancelled"), "{err}");
}

#[test]
fn a_failed_atomic_write_leaves_neither_a_temp_file_nor_a_partial_target() {
    use penumbra::script::files::write_atomic;
    let d = tempfile::tempdir().unwrap();
    // The target is a non-empty folder: the rename fails after the temp
    // file was written.
    let target = d.path().join("taken");
    std::fs::create_dir_all(target.join("inside")).unwrap();
    assert!(write_atomic(&target, b"data").is_err());
    assert!(
        temp_files(d.path()).is_empty(),
        "{:?}",
        temp_files(d.path())
    );
    assert!(target.is_dir());
    // A successful write replaces the old content whole.
    let f = d.path().join("f.txt");
    write_atomic(&f, b"old").unwrap();
    write_atomic(&f, b"new content").unwrap();
    assert_eq!(std::fs::read(&f).unwrap(), b"new content");
    assert!(temp_files(d.path()).is_empty());
}

// ---------------------------------------------------------------------------
// 4. Determinism of the whole pipeline.

/// The binary, as users run it, with `RAYON_NUM_THREADS` 1 and 2: every
/// number a script prints (discontinuity counts, hierarchy and mesh counts,
/// global and local radiosity and bounds at sample points of every polygon,
/// world coordinates of every display triangle) and the bytes of every
/// file it writes (PNG and EXR of both passes, a polygon image, PLY binary
/// and ASCII, GLB, CSV, a plot) are identical.
#[test]
fn the_binary_prints_and_writes_the_same_bytes_on_one_and_two_threads() {
    let script = format!(
        r#"{SMALL_SCENE_RHAI}
s.add_prism([[0.2, 0, 0.2], [0.5, 0, 0.2], [0.3, 0, 0.5]], 0.6, grey);
let d = discontinuities(s, #{{ orders: ["D0", "D1", "D2"] }});
print(`segments ${{d.count()}} ${{d.count("D0")}} ${{d.count("D1")}} ${{d.count("D2")}}`);
let g = global_pass(s, #{{ accuracy: "low", discontinuities: d }});
let gs = g.stats();
let m = local_pass(g, #{{ method: "C", discontinuities: d }});
let ms = m.stats();
print(`counts ${{ms.cdt_elements}} ${{ms.nodes}} ${{ms.shading_calls}} ${{ms.recomputed_form_factors}}`);
let rows = [];
for id in 0..s.polygon_count() {{
    print(`avg ${{id}} ${{g.average_radiosity(id)}} leaves ${{g.leaves(id).len()}}`);
    for t in m.triangles(id) {{
        print(`tri ${{id}} ${{t.world}} ${{t.values}} ${{t.edges}}`);
    }}
    let c = s.polygon(id).centroid;
    let pts = [c];
    for v in s.polygon(id).vertices {{
        pts.push([0.5 * (c[0] + v[0]), 0.5 * (c[1] + v[1]), 0.5 * (c[2] + v[2])]);
    }}
    for p in pts {{
        let a = g.radiosity(id, p);
        let b = m.radiosity(id, p);
        let u = m.radiosity_bound(id, p);
        print(`at ${{id}} ${{p}} ${{a}} ${{b}} ${{u}}`);
        rows.push([id, a[0], b[0], u[0]]);
    }}
}}
let cam = camera(#{{ eye: [1, 1.2, 3], target: [1, 0, 1], width: 48, height: 36 }});
g.render(cam, #{{ samples: 2 }}).save(out_path("g.png"));
g.render(cam, #{{ samples: 2, overlay: "leaves" }}).save(out_path("g.exr"));
let r = m.render(cam, #{{ samples: 2, overlay: "discontinuities" }});
r.save(out_path("m.png"));
r.save(out_path("m.exr"));
m.polygon_image(0, #{{ width: 32, height: 32, overlay: "mesh" }}).save(out_path("p.png"));
m.save_mesh(out_path("m.ply"));
m.save_mesh(out_path("a.ply"), #{{ ascii: true, subdivisions: 3 }});
m.save_mesh(out_path("m.glb"));
write_csv(out_path("s.csv"), ["id", "global", "local", "bound"], rows);
plot(#{{ x: [1, 2, 3], y: [[gs.total_nodes, gs.leaf_nodes, gs.total_links]] }}).save(out_path("plot.png"));
print(`global ${{gs.total_nodes}} ${{gs.leaf_nodes}} ${{gs.total_links}} ${{gs.iterations}} ${{gs.final_change}}`);
"#
    );
    let sb = Sandbox::new();
    let file = sb.write("det.rhai", &script);
    let run = |threads: &str| {
        let out = sb.root().join(format!("out{threads}"));
        let o = Command::new(env!("CARGO_BIN_EXE_penumbra"))
            .current_dir(sb.root())
            .env("RAYON_NUM_THREADS", threads)
            .arg("--quiet")
            .arg("--out")
            .arg(&out)
            .arg("run")
            .arg(&file)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(&out)
            .unwrap()
            .flatten()
            .map(|e| {
                (
                    e.file_name().to_string_lossy().to_string(),
                    std::fs::read(e.path()).unwrap(),
                )
            })
            .collect();
        files.sort();
        (String::from_utf8(o.stdout).unwrap(), files)
    };
    let (text1, files1) = run("1");
    let (text2, files2) = run("2");
    let names: Vec<&str> = files1.iter().map(|f| f.0.as_str()).collect();
    let names2: Vec<&str> = files2.iter().map(|f| f.0.as_str()).collect();
    assert_eq!(names, names2);
    assert_eq!(
        names,
        [
            "a.ply", "g.exr", "g.png", "m.exr", "m.glb", "m.ply", "m.png", "p.png", "plot.png",
            "s.csv"
        ]
    );
    // Not vacuous: shadows, three orders, a mesh with triangles.
    assert!(
        text1.lines().filter(|l| l.starts_with("tri ")).count() > 50,
        "{text1}"
    );
    assert!(
        text1.lines().filter(|l| l.starts_with("at ")).count() > 40,
        "{text1}"
    );
    for (l1, l2) in text1.lines().zip(text2.lines()) {
        assert_eq!(l1, l2);
    }
    assert_eq!(text1.lines().count(), text2.lines().count());
    for ((n1, b1), (_, b2)) in files1.iter().zip(&files2) {
        assert!(b1 == b2, "{n1} differs between 1 and 2 threads");
    }
}

#[test]
fn whole_pipeline_gives_identical_bits_on_one_and_two_threads() {
    use penumbra::disc::{DiscontinuityOptions, locate};
    use penumbra::global::{Accuracy, GlobalOptions, global_pass};
    use penumbra::local::{LocalOptions, local_pass};
    use penumbra::render::{Camera, RenderOptions, SaveOptions, render};
    use penumbra::scene::{Material, Scene, Spectrum};
    use penumbra::trace::Tracer;

    let mut scene = Scene::new();
    let grey = Material::diffuse(Spectrum::splat(0.5));
    let floor = scene
        .add_quad(
            DVec3::ZERO,
            DVec3::new(0.0, 0.0, 2.0),
            DVec3::new(2.0, 0.0, 0.0),
            grey,
        )
        .unwrap();
    scene
        .add_box(DVec3::new(0.8, 0.0, 0.8), DVec3::new(1.2, 0.4, 1.2), grey)
        .unwrap();
    scene
        .add_quad(
            DVec3::new(0.8, 1.5, 0.8),
            DVec3::new(0.4, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 0.4),
            Material::emitter(Spectrum::splat(5.0)),
        )
        .unwrap();
    let dir = tempfile::tempdir().unwrap();

    let pipeline = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let c = Control::none();
            let tracer = Tracer::new(&scene);
            let d = locate(&scene, &tracer, &DiscontinuityOptions::default(), &c).unwrap();
            let g = global_pass(
                &scene,
                &tracer,
                Some(&d),
                &GlobalOptions::with_accuracy(Accuracy::Low),
                &c,
            )
            .unwrap();
            let l =
                local_pass(&scene, &tracer, &g, Some(&d), &LocalOptions::default(), &c).unwrap();
            let mut samples = Vec::new();
            for i in 0..12 {
                for j in 0..12 {
                    let x = DVec3::new(0.05 + 0.17 * i as f64, 0.0, 0.05 + 0.17 * j as f64);
                    for b in [g.radiosity(floor, x), l.radiosity(floor, x)] {
                        let b = b.unwrap_or(Spectrum::splat(-1.0));
                        samples.extend([b[0].to_bits(), b[1].to_bits(), b[2].to_bits()]);
                    }
                }
            }
            let cam = Camera::new(
                DVec3::new(1.0, 1.2, 3.0),
                DVec3::new(1.0, 0.0, 1.0),
                DVec3::Y,
                60.0,
                40,
                30,
            )
            .unwrap();
            let img = render(
                &tracer,
                &scene,
                &cam,
                &RenderOptions::default(),
                |id, x| l.radiosity(id, x).unwrap_or(Spectrum::ZERO),
                &c,
            )
            .unwrap();
            let png = dir.path().join(format!("t{threads}.png"));
            img.save(&png, &SaveOptions::default()).unwrap();
            let counts = (
                d.stats.segments,
                d.per_polygon.iter().map(Vec::len).sum::<usize>(),
                g.stats.total_nodes,
                g.stats.total_links,
                g.stats.leaf_nodes,
                g.stats.refinement_iterations,
                g.stats.solve_sweeps,
                l.stats.elements,
                l.stats.nodes,
                l.stats.shading_calls,
                l.stats.form_factors,
                l.stats.visibility_terms,
            );
            (samples, counts, std::fs::read(&png).unwrap())
        })
    };
    let (s1, c1, png1) = pipeline(1);
    let (s2, c2, png2) = pipeline(2);
    // The scene really has a shadow and a mesh, so equality means something.
    assert!(c1.0 > 0 && c1.2 > 3 && c1.7 > 2, "{c1:?}");
    assert_eq!(c1, c2, "statistics differ between 1 and 2 threads");
    assert!(s1 == s2, "radiosity samples differ between 1 and 2 threads");
    assert!(png1 == png2, "PNG bytes differ between 1 and 2 threads");
}

// ---------------------------------------------------------------------------
// 5. Budgets from scripts.

#[test]
fn budgets_stop_with_clear_errors_from_scripts() {
    let sb = Sandbox::new();
    let e = sb.err(&format!(
        "{SMALL_SCENE_RHAI}global_pass(s, #{{ accuracy: \"high\", max_nodes: 20 }});"
    ));
    assert_msg(&e, "needs more than 20 nodes; raise max_nodes");
    let e = sb.err(&format!(
        "{SMALL_SCENE_RHAI}global_pass(s, #{{ accuracy: \"high\", max_links: 30 }});"
    ));
    assert_msg(&e, "needs more than 30 links; raise max_links");

    // max_triangles caps each polygon's mesh (a budget, not an error) and
    // an impossible value is an error naming the valid range.
    let out = sb
        .run(&format!(
            "{SMALL_SCENE_RHAI}let g = global_pass(s, #{{ accuracy: \"low\" }});
let forced = local_pass(g, #{{ max_triangles: 1, min_angle: 30 }});
let small = local_pass(g, #{{ max_triangles: 16, min_angle: 30 }});
let big = local_pass(g, #{{ max_triangles: 4000, min_angle: 30 }});
print(forced.triangles(0).len()); print(small.triangles(0).len()); print(big.triangles(0).len());"
        ))
        .unwrap();
    let n: Vec<usize> = out.iter().map(|l| l.parse().unwrap()).collect();
    let (forced, small, big) = (n[0], n[1], n[2]);
    // The constraints (outline, discontinuities, leaf corners) force a
    // triangulation the budget cannot go below; refinement stops at the cap.
    assert!(
        small <= forced.max(16) * 2 && small < big,
        "forced {forced}, small {small}, big {big}"
    );
    let e = sb.err(&format!(
        "{SMALL_SCENE_RHAI}let g = global_pass(s, #{{ accuracy: \"low\" }}); local_pass(g, #{{ max_triangles: 0 }});"
    ));
    assert_msg(&e, "max_triangles");
    assert_msg(&e, "expected an integer in 1..=");

    // max_elements bounds all polygons' meshes together: the pass stops.
    let pass = |max: &str| {
        format!(
            "{SMALL_SCENE_RHAI}let g = global_pass(s, #{{ accuracy: \"low\" }});
let m = local_pass(g, #{{ max_elements: {max} }}); print(m.stats().cdt_elements);"
        )
    };
    let all: usize = sb.run(&pass("1000000")).unwrap()[0].parse().unwrap();
    assert!(all > 20, "{all}");
    let e = sb.err(&pass(&(all - 1).to_string()));
    assert_msg(
        &e,
        &format!(
            "the local pass needs more than {} elements; raise max_elements",
            all - 1
        ),
    );
    assert_eq!(
        sb.run(&pass(&all.to_string())).unwrap(),
        vec![all.to_string()]
    );
    assert_msg(
        &sb.err(&pass("0")),
        "expected a positive integer for `max_elements`",
    );

    // Images: width × height over max_image_pixels is refused before any
    // buffer is allocated (65536² would need 48 GB).
    let e = sb.err("camera(#{ eye: [0, 0, 1], target: [0, 0, 0], width: 65536, height: 65536 });");
    assert_msg(
        &e,
        "65536×65536 is 4294967296 pixels, more than the sandbox limit",
    );
    let e = sb.err(&format!(
        "{SMALL_SCENE_RHAI}let m = local_pass(global_pass(s, #{{ accuracy: \"low\" }}));
m.polygon_image(0, #{{ width: 100000, height: 100000 }});"
    ));
    assert_msg(&e, "polygon_image: 100000×100000");
    let tight = Limits {
        max_image_pixels: 1000,
        ..Limits::default()
    };
    let src = "camera(#{ eye: [0, 0, 1], target: [0, 0, 0], width: 40, height: 25 }); camera(#{ eye: [0, 0, 1], target: [0, 0, 0], width: 40, height: 26 });";
    assert_msg(&sb.err_with(src, tight), "40×26 is 1040 pixels");
}

// ---------------------------------------------------------------------------
// 6. Fuzz-like property tests (the cargo-fuzz targets in fuzz/ need a
// separately instrumented build of every dependency; these run with the
// normal test suite).

mod fuzz_like {
    use super::*;
    use proptest::prelude::*;

    /// Pieces of OBJ syntax, valid and not, to build hostile files from.
    fn obj_token() -> impl Strategy<Value = String> {
        prop_oneof![
            Just("v".to_string()),
            Just("vt".to_string()),
            Just("vn".to_string()),
            Just("f".to_string()),
            Just("usemtl".to_string()),
            Just("mtllib".to_string()),
            Just("o".to_string()),
            Just("g".to_string()),
            Just("\n".to_string()),
            Just("/".to_string()),
            Just("#".to_string()),
            Just("nan".to_string()),
            Just("inf".to_string()),
            Just("1e400".to_string()),
            Just("-9223372036854775808".to_string()),
            (-5i64..8).prop_map(|i| i.to_string()),
            (-3.0f64..3.0).prop_map(|x| format!("{x:.3}")),
            "[ -~]{0,6}",
            "\\PC{0,4}",
        ]
    }

    fn obj_text() -> impl Strategy<Value = String> {
        prop_oneof![
            prop::collection::vec(obj_token(), 0..80).prop_map(|t| t.join(" ")),
            "\\PC{0,200}",
            prop::collection::vec(any::<u8>(), 0..200)
                .prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
        ]
    }

    /// Pieces of Rhai, including sandbox probes; no heavy stage calls, so
    /// a case stays fast (the operation limit only counts script work).
    fn rhai_token() -> impl Strategy<Value = String> {
        prop_oneof![
            prop::sample::select(vec![
                "let",
                "x",
                "y",
                "=",
                "+",
                "-",
                "*",
                "/",
                "%",
                "(",
                ")",
                "{",
                "}",
                "[",
                "]",
                "#{",
                ",",
                ";",
                ":",
                ".",
                "loop",
                "while",
                "for",
                "in",
                "if",
                "else",
                "fn",
                "f",
                "return",
                "throw",
                "try",
                "catch",
                "break",
                "0..",
                "1",
                "0",
                "-1",
                "1e308",
                "\"s\"",
                "`t${x}`",
                "true",
                "import \"a\" as a;",
                "eval",
                "scene()",
                "diffuse(0.5)",
                "vec3(1, 2, 3)",
                "read_text(\"../x\")",
                "write_text(\"../y\", \"z\")",
                "load_obj(\"/etc/passwd\")",
                "camera(#{ eye: [0,0,1], target: [0,0,0], width: 1000000 })",
                ".len()",
                ".pad(1000000000, 0)",
                "Fn(\"f\")",
                ".call()",
                "print",
                "add_quad",
                "[0, 0, 0]",
                "x.add_box([0,0,0], [1,1,1], diffuse(0.5))",
            ])
            .prop_map(str::to_string),
            "\\PC{0,5}",
        ]
    }

    fn rhai_text() -> impl Strategy<Value = String> {
        prop_oneof![
            4 => prop::collection::vec(rhai_token(), 0..40).prop_map(|t| t.join(" ")),
            1 => "\\PC{0,120}",
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

        #[test]
        fn obj_import_never_panics(obj in obj_text(), mtl in proptest::option::of(obj_text())) {
            let r = std::panic::catch_unwind(|| {
                let _ = penumbra::scene::obj::load_obj_from_str(&obj, mtl.as_deref(), "fuzz");
            });
            prop_assert!(r.is_ok(), "panic on OBJ {:?} / MTL {:?}", obj, mtl);
        }
    }

    /// One shared folder and context: a fresh engine per case, as `run`
    /// does, with tight limits.
    pub(super) fn fuzz_context() -> &'static (tempfile::TempDir, ScriptContext) {
        static CTX: std::sync::OnceLock<(tempfile::TempDir, ScriptContext)> =
            std::sync::OnceLock::new();
        CTX.get_or_init(|| {
            let d = tempfile::tempdir().unwrap();
            std::fs::create_dir_all(d.path().join("work")).unwrap();
            std::fs::write(d.path().join("work/a.rhai"), "import \"a\" as a;").unwrap();
            let settings = Settings {
                out_dir: Some(d.path().join("out")),
                // As the fuzz sandbox: warnings and `debug` run, into a sink.
                quiet: false,
                limits: Limits {
                    max_operations: 20_000,
                    max_call_levels: 16,
                    max_string_size: 10_000,
                    max_array_size: 10_000,
                    max_map_size: 1_000,
                    max_image_pixels: 10_000,
                    stack_size: 16 * 1024 * 1024,
                    ..Limits::default()
                },
                output: Some(Arc::new(|_: &str| {})),
                diagnostics: Some(Arc::new(|_: &str| {})),
                ..Settings::default()
            };
            let ctx = ScriptContext::for_dir(&d.path().join("work"), settings).unwrap();
            (d, ctx)
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

        #[test]
        fn scripts_never_panic_or_escape(src in rhai_text()) {
            let (d, ctx) = fuzz_context();
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let _ = script::run_source(ctx, "fuzz.rhai", &src, &[]);
            }));
            prop_assert!(r.is_ok(), "panic on script {:?}", src);
            prop_assert!(!d.path().join("y").exists(), "escaped the sandbox: {:?}", src);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

        #[test]
        fn polygon_split_and_mesh_build_never_panic(
            pts in prop::collection::vec((-1e3f64..1e3, -1e3f64..1e3), 0..8),
            line in ((-2.0f64..2.0, -2.0f64..2.0), (-2.0f64..2.0, -2.0f64..2.0)),
            segs in prop::collection::vec(((-1.5f64..1.5, -1.5f64..1.5), (-1.5f64..1.5, -1.5f64..1.5)), 0..6),
            special in prop::sample::select(vec![0.0, f64::NAN, f64::INFINITY, 1e-300, 1e300]),
        ) {
            use penumbra::geom::{ConvexPolygon2, DVec2, Line2};
            use penumbra::local::{EdgeClass, MeshConstraint, MeshOptions, build_mesh};
            let r = std::panic::catch_unwind(|| {
                let mut p: Vec<DVec2> = pts.iter().map(|&(x, y)| DVec2::new(x, y)).collect();
                if let Some(first) = p.first_mut() && special != 0.0 {
                    first.x = special;
                }
                let poly = ConvexPolygon2::new(p);
                if let Some(l) = Line2::through(DVec2::new(line.0.0, line.0.1), DVec2::new(line.1.0, line.1.1)) {
                    let _ = poly.split(&l, 1e-9);
                    let _ = poly.clip(&l, 0.0);
                }
                let _ = poly.clip_segment(DVec2::new(line.0.0, line.0.1), DVec2::new(line.1.0, line.1.1), 1e-9);
                let square = ConvexPolygon2::new(vec![
                    DVec2::new(-1.0, -1.0), DVec2::new(1.0, -1.0),
                    DVec2::new(1.0, 1.0), DVec2::new(-1.0, 1.0),
                ]);
                let cons: Vec<MeshConstraint> = segs
                    .iter()
                    .map(|&(a, b)| MeshConstraint { a: DVec2::new(a.0, a.1), b: DVec2::new(b.0, b.1), class: EdgeClass::D1 })
                    .collect();
                let opts = MeshOptions { max_triangles: 256, ..MeshOptions::default() };
                let _ = build_mesh(&square, &cons, &[DVec2::new(line.0.0, special)], &opts);
                let _ = build_mesh(&poly, &cons, &[], &opts);
            });
            prop_assert!(r.is_ok(), "panic on {:?} / {:?} / {:?} / {}", pts, line, segs, special);
        }
    }
}

#[path = "../../fuzz/shared/script_program.rs"]
mod script_program;

/// Runs the `script_api` fuzz target's program for `data` in the fuzz-like
/// sandbox: the pipeline stages it reached (the program's value), or the
/// error's kind and text.
fn run_generated(data: &[u8]) -> (String, Result<Vec<String>, (script::ErrorKind, String)>) {
    let src = script_program::program(data);
    let (_, ctx) = fuzz_like::fuzz_context();
    let r = match script::run_source(ctx, "api.rhai", &src, &[]) {
        Ok(v) => Ok(v
            .into_typed_array::<rhai::ImmutableString>()
            .map(|a| a.into_iter().map(|t| t.to_string()).collect())
            .unwrap_or_default()),
        Err(e) => Err((e.kind, e.render())),
    };
    (src, r)
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 100, failure_persistence: None, ..Default::default() })]

    /// Every program the `script_api` generator makes parses, and running
    /// it never panics or writes outside the output folder (`out_path("../a.png")`
    /// must be refused).
    #[test]
    fn generated_programs_parse_and_never_panic(data in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..400)) {
        let (d, _) = fuzz_like::fuzz_context();
        let r = std::panic::catch_unwind(|| run_generated(&data));
        proptest::prop_assert!(r.is_ok(), "panic on {:?}", data);
        let (src, r) = r.unwrap();
        if let Err((kind, message)) = &r {
            proptest::prop_assert!(*kind != script::ErrorKind::Parse, "{message}\n{src}");
        }
        proptest::prop_assert!(!d.path().join("a.png").exists(), "escaped the output folder:\n{src}");
    }
}

/// Prints the program a `script_api` input (a crash or timeout artifact)
/// stands for: `SCRIPT_API_INPUT=fuzz/artifacts/script_api/timeout-… cargo
/// test --release --test it print_generated_program -- --ignored --nocapture`.
#[test]
#[ignore = "a tool for triaging script_api findings"]
fn print_generated_program() {
    let path = std::env::var("SCRIPT_API_INPUT").expect("SCRIPT_API_INPUT names an input file");
    let data = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    println!("{}", script_program::program(&data));
}

/// The generator is worth fuzzing only if its programs get through the
/// pipeline: of 100 fixed pseudo-random inputs, most must end with a global
/// solution and many with a local one (62, 36, and 52 with discontinuities,
/// as the generator stands) (a change to the API or to the
/// generator that makes every call fail would pass the property above).
#[test]
fn generated_programs_mostly_reach_both_passes() {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let (mut global, mut local, mut disc) = (0, 0, 0);
    let n = 100;
    for _ in 0..n {
        let data: Vec<u8> = (0..300)
            .map(|_| {
                // xorshift64*: fixed inputs, no dependency on proptest's RNG.
                state ^= state >> 12;
                state ^= state << 25;
                state ^= state >> 27;
                (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 56) as u8
            })
            .collect();
        let (src, r) = run_generated(&data);
        // A sandbox limit (an array of leaves over 10,000) ends a program
        // uncatchably: it counts as reaching nothing.
        let reached = match r {
            Ok(reached) => reached,
            Err((ErrorKind::Parse, m)) => panic!("{m}\n{src}"),
            Err(_) => continue,
        };
        assert_eq!(reached.len(), 3, "{src}");
        disc += usize::from(reached[0] == "DiscontinuitySet");
        global += usize::from(reached[1] == "GlobalSolution");
        local += usize::from(reached[2] == "LocalSolution");
    }
    eprintln!(
        "of {n} programs: {disc} located discontinuities, {global} made a global solution, {local} a local one"
    );
    assert!(
        global * 2 > n,
        "{global} of {n} programs made a global solution"
    );
    assert!(
        local * 4 > n,
        "{local} of {n} programs made a local solution"
    );
    assert!(
        disc * 5 > n,
        "{disc} of {n} programs located discontinuities"
    );
}

#[path = "../../fuzz/shared/geometry_input.rs"]
mod geometry_input;

/// Every input of the committed `geometry` fuzz corpus (seeds, what
/// libFuzzer kept, and the crashes it found, e.g. 248e9349: vertices at
/// 1e294 overflowed the mesh's vertex-pool grid) replays through the fuzz
/// target's own function without a panic, so a crash stays fixed without
/// nightly or cargo-fuzz.
#[test]
fn the_geometry_fuzz_corpus_replays_without_a_panic() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/geometry");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(
        files.len() > 100,
        "{} inputs in {}",
        files.len(),
        dir.display()
    );
    assert!(
        files
            .iter()
            .any(|f| f.ends_with("crash-248e9349c566a9b8939ffdc47cb2e801d5360fd8"))
    );
    for file in &files {
        let data = std::fs::read(file).unwrap();
        let r = std::panic::catch_unwind(|| geometry_input::exercise(&data));
        assert!(r.is_ok(), "panic on {}", file.display());
    }
}

// ---------------------------------------------------------------------------
// 7. Form factors (issue 8 item 3): in [0, 1] and reciprocal.

mod form_factors {
    use penumbra::formfactor::{node_to_node, point_polygon};
    use penumbra::geom::DVec3;
    use proptest::prelude::*;

    /// A planar convex polygon: a triangle or parallelogram with a random
    /// centre, orientation and size, counter-clockwise about the returned
    /// normal.
    fn polygon() -> impl Strategy<Value = (Vec<DVec3>, DVec3)> {
        (
            prop::array::uniform3(-2.0f64..2.0),
            prop::array::uniform3(-1.0f64..1.0),
            prop::array::uniform3(-1.0f64..1.0),
            0.05f64..1.5,
            0.05f64..1.5,
            any::<bool>(),
        )
            .prop_filter_map("degenerate", |(c, a, b, s, t, tri)| {
                let (c, a, b) = (DVec3::from(c), DVec3::from(a), DVec3::from(b));
                let n = a.cross(b);
                if n.length() < 0.1 * a.length() * b.length()
                    || a.length() < 0.1
                    || b.length() < 0.1
                {
                    return None;
                }
                let (u, v) = (a.normalize() * s, b.normalize() * t);
                let pts = if tri {
                    vec![c, c + u, c + v]
                } else {
                    vec![
                        c - 0.5 * (u + v),
                        c + 0.5 * (u - v),
                        c + 0.5 * (u + v),
                        c - 0.5 * (u - v),
                    ]
                };
                Some((pts, n.normalize()))
            })
    }

    fn area(p: &[DVec3], n: DVec3) -> f64 {
        (1..p.len() - 1)
            .map(|i| 0.5 * (p[i] - p[0]).cross(p[i + 1] - p[0]).dot(n))
            .sum()
    }

    fn centre(p: &[DVec3]) -> (DVec3, f64) {
        let c = p.iter().copied().sum::<DVec3>() / p.len() as f64;
        (c, p.iter().map(|&q| (q - c).length()).fold(0.0, f64::max))
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 500, failure_persistence: None, ..ProptestConfig::default() })]

        /// Point factors from any point with any normal lie in [0, 1], and
        /// node-to-node averages of separated polygons in [0, 1] with
        /// A_r F_rs = A_s F_sr (both directions integrated independently).
        #[test]
        fn form_factors_are_in_unit_range_and_reciprocal(
            (r, rn) in polygon(),
            (s, sn) in polygon(),
            x in prop::array::uniform3(-3.0f64..3.0),
            xn in prop::array::uniform3(-1.0f64..1.0),
        ) {
            let xn = DVec3::from(xn);
            prop_assume!(xn.length() > 0.1);
            let f = point_polygon(DVec3::from(x), xn.normalize(), &s, sn);
            prop_assert!((0.0..=1.0).contains(&f), "point factor {f}");
            // Separated (bounding spheres apart), so the integrands are
            // smooth and the adaptive quadrature meets its tolerance.
            let ((cr, rr), (cs, rs)) = (centre(&r), centre(&s));
            prop_assume!((cr - cs).length() > 1.05 * (rr + rs));
            let frs = node_to_node(&r, rn, &s, sn);
            let fsr = node_to_node(&s, sn, &r, rn);
            for e in [frs, fsr] {
                prop_assert!((0.0..=1.0).contains(&e.f), "{e:?}");
                prop_assert!(e.f_min <= e.f + 1e-12 && e.f <= e.f_max + 1e-12, "{e:?}");
            }
            let (ar, as_) = (area(&r, rn), area(&s, sn));
            let (p, q) = (ar * frs.f, as_ * fsr.f);
            prop_assert!(
                // The quadrature's own tolerance on each average F is
                // 1e-5 + 2e-4 F (formfactor.rs), with a safety factor.
                (p - q).abs() <= 3.0 * (ar * (1e-5 + 2e-4 * frs.f) + as_ * (1e-5 + 2e-4 * fsr.f)),
                "A_r F_rs = {p}, A_s F_sr = {q} (F_rs {}, F_sr {})", frs.f, fsr.f
            );
        }
    }
}

// ---------------------------------------------------------------------------
// 8. Cancellation of the other long stages (discontinuities, local pass,
// render) within a second, and a REPL session that survives a cancelled
// stage.

/// Runs `stage` with a control cancelled after `delay`; checks it stopped
/// within a second of the flag with a result that `cancelled` accepts.
///
/// A stage that finishes before the flag proves nothing, and how soon it
/// finishes depends on the machine (CI once ran the gallery's
/// discontinuities in 183 ms, under a 200 ms delay). So the delay halves
/// and the stage runs again, down to a sixteenth of `delay`; only a stage
/// that beats even that fails, asking for a harder test.
fn check_cancels<T>(
    what: &str,
    delay: Duration,
    mut stage: impl FnMut(&Control) -> T,
    cancelled: impl Fn(&T) -> bool,
) {
    let mut delay = delay;
    for attempt in 0..5 {
        let control = Control::none();
        let flagged = cancel_after(&control, delay);
        let started = Instant::now();
        let r = stage(&control);
        let done = Instant::now();
        let flagged = flagged.join().unwrap();
        if done < flagged {
            assert!(
                attempt < 4,
                "{what} finished in {:?}, before a cancellation after {delay:?}: make the test harder",
                done - started
            );
            eprintln!(
                "{what} finished in {:?}, before the flag at {delay:?}: halving the delay",
                done - started
            );
            delay /= 2;
            continue;
        }
        assert!(cancelled(&r), "{what} did not report a cancellation");
        eprintln!("{what}: stopped {:?} after the flag", done - flagged);
        assert!(
            done - flagged < Duration::from_secs(1),
            "{what} stopped {:?} after the flag",
            done - flagged
        );
        return;
    }
}

#[test]
fn cancelling_discontinuities_returns_within_a_second() {
    use penumbra::disc::{DiscontinuityError, DiscontinuityOptions, locate};
    use penumbra::scene::library::{GalleryOptions, gallery_with};
    // Four times the default gallery's furniture: the default one took
    // 206 ms here, too close to any delay worth waiting for.
    let scene = gallery_with(&GalleryOptions {
        groups: 32,
        ..GalleryOptions::default()
    })
    .unwrap();
    let tracer = penumbra::trace::Tracer::new(&scene);
    check_cancels(
        "discontinuities",
        Duration::from_millis(200),
        |c| locate(&scene, &tracer, &DiscontinuityOptions::default(), c),
        |r| matches!(r, Err(DiscontinuityError::Cancelled(_))),
    );
}

/// The exhibit room's discontinuities and a low-accuracy global pass.
fn exhibit_solution() -> (
    penumbra::scene::Scene,
    penumbra::trace::Tracer,
    penumbra::disc::DiscontinuitySet,
    penumbra::global::GlobalSolution,
) {
    use penumbra::disc::{DiscontinuityOptions, locate};
    use penumbra::global::{Accuracy, GlobalOptions, global_pass};
    let scene = penumbra::scene::library::exhibit_room().unwrap();
    let tracer = penumbra::trace::Tracer::new(&scene);
    let none = Control::none();
    let d = locate(&scene, &tracer, &DiscontinuityOptions::default(), &none).unwrap();
    let g = global_pass(
        &scene,
        &tracer,
        Some(&d),
        &GlobalOptions::with_accuracy(Accuracy::Low),
        &none,
    )
    .unwrap();
    (scene, tracer, d, g)
}

#[test]
fn cancelling_a_local_pass_returns_within_a_second() {
    use penumbra::local::{LocalError, LocalOptions, local_pass};
    let (scene, tracer, d, g) = exhibit_solution();
    let lopts = LocalOptions::default();
    // The whole pass took 425 ms here.
    check_cancels(
        "local pass",
        Duration::from_millis(100),
        |c| local_pass(&scene, &tracer, &g, Some(&d), &lopts, c),
        |r| matches!(r, Err(LocalError::Cancelled(_))),
    );
}

#[test]
fn cancelling_a_render_returns_within_a_second() {
    use penumbra::render::{Camera, RenderError, RenderOptions, render};
    let (scene, tracer, _, g) = exhibit_solution();
    let b = scene.bounds();
    let centre = 0.5 * (b.min + b.max);
    let cam = Camera::new(
        centre + DVec3::new(0.3, 0.2, 0.1),
        centre,
        DVec3::Y,
        90.0,
        2000,
        2000,
    )
    .unwrap();
    let opts = RenderOptions {
        samples_per_pixel: 64,
        ..RenderOptions::default()
    };
    check_cancels(
        "render",
        Duration::from_millis(200),
        |c| {
            render(
                &tracer,
                &scene,
                &cam,
                &opts,
                |id, x| g.radiosity(id, x).unwrap_or_default(),
                c,
            )
        },
        |r| matches!(r, Err(RenderError::Cancelled(_))),
    );
}

/// The coincident search, the stacking that runs it, the OBJ import that
/// stacks and a script's `load_obj` each stop within a second of the flag;
/// cancelled stacking leaves the scene pending, and a later call finishes it.
#[test]
fn cancelling_the_coincident_search_and_the_import_returns_within_a_second() {
    use penumbra::scene::obj::{ObjError, load_obj_with};
    let sb = Sandbox::new();
    let file = sb.write("fan.obj", &crate::scenes::fan_obj(20_000));
    let mut fan =
        penumbra::scene::obj::load_obj_from_str(&crate::scenes::fan_obj(20_000), None, "fan.obj")
            .unwrap();
    // Loading searched and kept the outcome; a moved vertex needs a search.
    fan.polygons[0].vertices[1].x += 1e-3;
    check_cancels(
        "coincident search",
        Duration::from_millis(300),
        |c| fan.coincident_overlaps_with(c),
        |r| r.is_err(),
    );
    let mut edited = fan.clone();
    edited.mark_edited();
    // Stacking changes the scene, so each attempt stacks a fresh copy;
    // the last one is the cancelled one.
    let mut stacked = None;
    check_cancels(
        "stacking",
        Duration::from_millis(300),
        |c| {
            let mut e = edited.clone();
            let r = e.stack_coincident_with(c);
            stacked = Some(e);
            r
        },
        |r| r.is_err(),
    );
    let mut stacked = stacked.unwrap();
    assert!(stacked.stack_pending());
    assert_eq!(stacked.stack_coincident_with(&Control::none()), Ok(0));
    assert!(!stacked.stack_pending());
    check_cancels(
        "OBJ import",
        Duration::from_millis(300),
        |c| load_obj_with(&file, c),
        |r| matches!(r, Err(ObjError::Cancelled(_))),
    );
    let script = sb.write(
        "load.rhai",
        "let s = load_obj(\"fan.obj\");\nwrite_text(out_path(\"after.txt\"), \"x\");\n",
    );
    let (mut settings, _) = sb.settings(Limits::default());
    check_cancels(
        "load_obj in a script",
        Duration::from_millis(300),
        |c| {
            settings.control = c.clone();
            script::run_file(&script, settings.clone(), &[])
        },
        |r| matches!(r, Err(e) if e.kind == ErrorKind::Cancelled),
    );
    assert!(!sb.out().join("after.txt").exists());
}

/// A polygon image (the in-plane view of `m.polygon_image`) of 4 Mpixel at
/// 16 samples, shaded from the global solution, stops within a second.
#[test]
fn cancelling_a_polygon_image_returns_within_a_second() {
    use penumbra::render::{PlaneOptions, RenderError, RenderOptions, polygon_image};
    let (scene, _, _, g) = exhibit_solution();
    let opts = PlaneOptions {
        width: 2000,
        height: 2000,
        render: RenderOptions {
            samples_per_pixel: 16,
            ..RenderOptions::default()
        },
        ..PlaneOptions::default()
    };
    check_cancels(
        "polygon image",
        Duration::from_millis(200),
        |c| {
            polygon_image(
                &scene,
                0,
                &opts,
                |id, x| g.radiosity(id, x).unwrap_or_default(),
                &[],
                c,
            )
        },
        |r| matches!(r, Err(RenderError::Cancelled(_))),
    );
}

/// Copies of a 1,000-vertex disc in one plane: each pair costs 10⁶ vertex
/// pairs to test and as many to clip, so the search must check the flag
/// by work done, not by pairs tested (40 copies are 780 pairs, far below
/// the 65,536 tests between checks), and a pile of 60 runs over the
/// vertex-pair budget with a note instead of for minutes.
#[test]
fn the_coincident_search_of_many_vertex_polygons_is_cancellable_and_bounded() {
    use penumbra::scene::{Material, Scene, Spectrum};
    let disc: Vec<DVec3> = (0..1000)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 1000.0;
            DVec3::new(a.cos(), 0.0, -a.sin())
        })
        .collect();
    let pile = |n: usize| {
        let mut s = Scene::new();
        for _ in 0..n {
            s.add_polygon(&disc, Material::diffuse(Spectrum::splat(0.5)))
                .unwrap();
        }
        s
    };
    let forty = pile(40);
    check_cancels(
        "search of 40 discs",
        Duration::from_millis(200),
        |c| forty.coincident_overlaps_with(c),
        |r| r.is_err(),
    );
    let started = Instant::now();
    let e = pile(60).coincident_overlaps().unwrap_err().to_string();
    eprintln!("60 discs: {:?} to the budget", started.elapsed());
    assert!(
        e.contains("vertex pairs among coincident polygons in one plane"),
        "{e}"
    );
}

/// An export of millions of triangles (16 Mi as ASCII PLY took 21 s, as
/// GLB 8.9 s) stops within a second of the flag, in every format, leaving
/// neither the target nor a temporary file.
#[test]
fn cancelling_a_mesh_export_returns_within_a_second_and_leaves_no_file() {
    use penumbra::render::{DisplayMesh, MeshError, MeshSaveOptions, save_mesh_with};
    use penumbra::scene::Spectrum;
    let n = 5_000_000;
    let mesh = DisplayMesh {
        positions: (0..n)
            .map(|i| DVec3::new(i as f64, (i % 7) as f64, (i % 13) as f64))
            .collect(),
        radiosity: (0..n).map(|i| Spectrum::splat((i % 5) as f64)).collect(),
        triangles: (0..n as u32 - 2).map(|i| [i, i + 1, i + 2]).collect(),
    };
    let d = tempfile::tempdir().unwrap();
    for (name, ascii) in [("m.ply", true), ("b.ply", false), ("m.glb", false)] {
        let path = d.path().join(name);
        let opts = MeshSaveOptions {
            ply_ascii: ascii,
            ..MeshSaveOptions::default()
        };
        check_cancels(
            name,
            Duration::from_millis(30),
            |c| save_mesh_with(&mesh, &path, &opts, c),
            |r| matches!(r, Err(MeshError::Cancelled(_))),
        );
        assert!(!path.exists(), "{name} was written");
    }
    assert!(
        std::fs::read_dir(d.path()).unwrap().next().is_none(),
        "{:?}",
        std::fs::read_dir(d.path())
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .collect::<Vec<_>>()
    );
}

/// Ctrl-C during a long stage in the REPL: back within a second with the
/// session's variables intact.
#[test]
fn a_cancelled_stage_in_the_repl_keeps_the_session() {
    use penumbra::script::repl::{Outcome, Session};
    let sb = Sandbox::new();
    let (settings, _) = sb.settings(Limits::default());
    let ctx = ScriptContext::for_dir(&sb.work(), settings).unwrap();
    let mut session = Session::new(ctx.clone());
    assert!(matches!(
        session.eval("let s = scene_library(\"gallery\"); let keep = 42;"),
        Outcome::Value(_) | Outcome::Nothing
    ));
    let control = ctx.control().clone();
    let flagged = cancel_after(&control, Duration::from_millis(500));
    let out = session.eval("let g = global_pass(s, #{ accuracy: \"high\" });");
    let done = Instant::now();
    let flagged = flagged.join().unwrap();
    assert_eq!(out, Outcome::Cancelled);
    assert!(
        done >= flagged && done - flagged < Duration::from_secs(1),
        "{:?}",
        done - flagged
    );
    assert_eq!(session.eval("keep"), Outcome::Value("42".into()));
    assert_eq!(
        session.eval("s.polygon_count()"),
        Outcome::Value("1741".into())
    );
}
