//! The script acceptance harness: every `tests/scripts/*.rhai` must run
//! without error; every script in `scripts/`, `stdlib/` and `examples/`
//! must parse; and hostile or broken scripts must fail with the expected
//! error (checked from Rust, so the scripts above never need to throw).

use penumbra::script::{self, ErrorKind, Limits, ScriptError, Settings};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn rhai_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rhai_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rhai") {
            out.push(p);
        }
    }
}

/// Settings writing into a fresh temporary output folder and capturing
/// `print` output.
fn settings(out: &Path) -> (Settings, Arc<Mutex<Vec<String>>>) {
    let lines = Arc::new(Mutex::new(Vec::new()));
    let sink = lines.clone();
    let s = Settings {
        out_dir: Some(out.to_path_buf()),
        quiet: true,
        output: Some(Arc::new(move |l: &str| {
            sink.lock().unwrap().push(l.to_string())
        })),
        ..Settings::default()
    };
    (s, lines)
}

#[test]
fn every_acceptance_script_runs() {
    let mut files = Vec::new();
    rhai_files(&root().join("tests/scripts"), &mut files);
    files.sort();
    assert!(files.len() >= 5, "acceptance scripts missing: {files:?}");
    let mut failures = Vec::new();
    for f in &files {
        let out = tempfile::tempdir().unwrap();
        let (s, _) = settings(out.path());
        if let Err(e) = script::run_file(f, s, &[]) {
            failures.push(format!("{}:\n{e}", f.display()));
        }
    }
    assert!(
        failures.is_empty(),
        "{} script(s) failed:\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}

#[test]
fn every_script_stdlib_module_and_example_parses() {
    let mut files = Vec::new();
    for d in ["scripts", "stdlib", "examples", "tests/scripts"] {
        rhai_files(&root().join(d), &mut files);
    }
    assert!(files.iter().any(|f| f.ends_with("scripts/quickstart.rhai")));
    assert!(files.iter().any(|f| f.ends_with("stdlib/shapes.rhai")));
    let failures: Vec<String> = files
        .iter()
        .filter_map(|f| script::check_file(f, Settings::default()).err())
        .map(|e| e.to_string())
        .collect();
    assert!(
        failures.is_empty(),
        "scripts that do not parse:\n{}",
        failures.join("\n\n")
    );
}

#[test]
fn quickstart_prints_scene_statistics() {
    let out = tempfile::tempdir().unwrap();
    let (s, lines) = settings(out.path());
    let _ = script::run_file(&root().join("scripts/quickstart.rhai"), s, &[]).unwrap();
    let text = lines.lock().unwrap().join("\n");
    assert!(text.contains("scene(13 polygons, 1 emitter)"), "{text}");
    assert!(
        text.contains("discontinuities: 20 (D0 8, D1 12, D2 0)"),
        "{text}"
    );
    assert!(text.contains("converged: true"), "{text}");
    assert!(out.path().join("quickstart.png").exists(), "{text}");
}

/// Runs `source` as the file `name` in a fresh folder; returns the error.
struct Sandbox {
    dir: tempfile::TempDir,
}

impl Sandbox {
    fn new() -> Sandbox {
        Sandbox {
            dir: tempfile::tempdir().unwrap(),
        }
    }

    /// The folder scripts live in (a subfolder, so `..` has somewhere to go).
    fn scripts(&self) -> PathBuf {
        let d = self.dir.path().join("work");
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn run_with(
        &self,
        name: &str,
        source: &str,
        limits: Limits,
    ) -> Result<Vec<String>, ScriptError> {
        let file = self.scripts().join(name);
        std::fs::write(&file, source).unwrap();
        let (mut s, lines) = settings(&self.dir.path().join("out"));
        s.limits = limits;
        let _ = script::run_file(&file, s, &["first".into(), "--second".into()])?;
        let l = lines.lock().unwrap().clone();
        Ok(l)
    }

    fn run(&self, source: &str) -> Result<Vec<String>, ScriptError> {
        self.run_with("test.rhai", source, Limits::default())
    }

    fn err(&self, source: &str) -> ScriptError {
        match self.run(source) {
            Ok(out) => panic!("expected an error from {source:?}, got output {out:?}"),
            Err(e) => e,
        }
    }
}

fn assert_msg(e: &ScriptError, needle: &str) {
    assert!(e.message.contains(needle), "expected {needle:?} in:\n{e}");
}

#[test]
fn infinite_loop_stops_with_a_clear_error() {
    let sb = Sandbox::new();
    let limits = Limits {
        max_operations: 200_000,
        ..Limits::default()
    };
    let e = sb
        .run_with("spin.rhai", "let x = 0;\nloop { x += 1; }\n", limits)
        .unwrap_err();
    assert_eq!(e.kind, ErrorKind::Runtime);
    assert_msg(&e, "too many operations");
    assert_eq!(e.line, Some(2));
}

#[test]
fn cancellation_stops_a_running_script() {
    let sb = Sandbox::new();
    let file = sb.scripts().join("spin.rhai");
    std::fs::write(&file, "loop { }").unwrap();
    let (mut s, _) = settings(sb.dir.path());
    let flag = s.control.flag();
    s.limits.max_operations = 0;
    let t = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(100));
        flag.store(true, std::sync::atomic::Ordering::Relaxed);
    });
    let e = script::run_file(&file, s, &[]).unwrap_err();
    t.join().unwrap();
    assert_eq!(e.kind, ErrorKind::Cancelled, "{e}");
}

#[test]
fn reading_outside_the_sandbox_is_refused() {
    let sb = Sandbox::new();
    assert_msg(&sb.err(r#"read_text("/etc/passwd")"#), "refused");
    std::fs::write(sb.dir.path().join("secret.txt"), "s3cret").unwrap();
    assert_msg(&sb.err(r#"read_text("../secret.txt")"#), "refused");
    assert_msg(&sb.err(r#"read_csv("sub/../../secret.txt")"#), "refused");
    assert_msg(
        &sb.err(r#"load_obj("../../../../../../etc/passwd")"#),
        "refused",
    );
    // A symlink inside the folder pointing out of it is refused too.
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(
            sb.dir.path().join("secret.txt"),
            sb.scripts().join("link.txt"),
        )
        .unwrap();
        assert_msg(&sb.err(r#"read_text("link.txt")"#), "refused");
        std::os::unix::fs::symlink(sb.dir.path(), sb.scripts().join("up")).unwrap();
        assert_msg(&sb.err(r#"write_text("up/evil.txt", "x")"#), "refused");
        assert!(!sb.dir.path().join("evil.txt").exists());
    }
    // Inside the folder is fine.
    std::fs::write(sb.scripts().join("ok.txt"), "fine").unwrap();
    assert_eq!(
        sb.run(r#"print(read_text("ok.txt"))"#).unwrap(),
        vec!["fine".to_string()]
    );
}

#[test]
fn writing_outside_the_sandbox_or_over_the_script_is_refused() {
    let sb = Sandbox::new();
    assert_msg(&sb.err(r#"write_text("../escape.txt", "x")"#), "refused");
    assert!(!sb.dir.path().join("escape.txt").exists());
    assert_msg(
        &sb.err(r#"write_text("/tmp/penumbra-escape.txt", "x")"#),
        "refused",
    );
    let e = sb.err(r#"write_text("test.rhai", "overwritten")"#);
    assert_msg(&e, "may not overwrite itself");
    assert!(
        std::fs::read_to_string(sb.scripts().join("test.rhai"))
            .unwrap()
            .contains("write_text")
    );
    // The output folder and the script's folder are writable; no temp files remain.
    sb.run(r#"write_text(out_path("a/b.txt"), "1"); write_text("here.txt", "2");"#)
        .unwrap();
    assert_eq!(
        std::fs::read_to_string(sb.dir.path().join("out/a/b.txt")).unwrap(),
        "1"
    );
    assert_eq!(
        std::fs::read_to_string(sb.scripts().join("here.txt")).unwrap(),
        "2"
    );
    let leftovers: Vec<_> = std::fs::read_dir(sb.scripts())
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn allow_read_and_allow_write_extend_the_sandbox() {
    let sb = Sandbox::new();
    let extra = tempfile::tempdir().unwrap();
    std::fs::write(extra.path().join("data.csv"), "a,b\n1,2\n").unwrap();
    let file = sb.scripts().join("t.rhai");
    let src = format!(
        "let r = read_csv({:?}); write_text({:?}, `${{r[1][1]}}`);",
        extra.path().join("data.csv").display().to_string(),
        extra.path().join("copy.txt").display().to_string()
    );
    std::fs::write(&file, &src).unwrap();
    let (mut s, _) = settings(&sb.dir.path().join("out"));
    s.allow_read = vec![extra.path().to_path_buf()];
    let e = script::run_file(&file, s.clone(), &[]).unwrap_err();
    assert_msg(&e, "--allow-write");
    s.allow_write = vec![extra.path().to_path_buf()];
    let _ = script::run_file(&file, s, &[]).unwrap();
    assert_eq!(
        std::fs::read_to_string(extra.path().join("copy.txt")).unwrap(),
        "2"
    );
}

#[test]
fn imports_are_confined_to_the_script_folder() {
    let sb = Sandbox::new();
    std::fs::write(sb.dir.path().join("outside.rhai"), "fn f() { 1 }").unwrap();
    let e = sb.err(r#"import "../outside" as o; o::f()"#);
    assert_msg(&e, "outside the script's folder");
    let e = sb.err(r#"import "/etc/passwd" as o;"#);
    assert_msg(&e, "outside the script's folder");
    // Symlinks in the script's folder, to the module or to the folder
    // above, lead outside too.
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(
            sb.dir.path().join("outside.rhai"),
            sb.scripts().join("linked.rhai"),
        )
        .unwrap();
        std::os::unix::fs::symlink(sb.dir.path(), sb.scripts().join("up")).unwrap();
        for m in ["linked", "up/outside"] {
            let e = sb.err(&format!("import \"{m}\" as o; o::f()"));
            assert_msg(&e, "outside the script's folder");
        }
    }
    // A module next to the script is found, and beats the stdlib.
    std::fs::write(sb.scripts().join("mine.rhai"), "fn answer() { 42 }").unwrap();
    assert_eq!(
        sb.run(r#"import "mine" as m; print(m::answer())"#).unwrap(),
        vec!["42"]
    );
    let e = sb.err(r#"import "nonexistent" as m;"#);
    assert_msg(&e, "nonexistent");
}

#[test]
fn eval_is_refused() {
    let sb = Sandbox::new();
    let e = sb.err(r#"let x = eval("40 + 2");"#);
    assert_msg(&e, "eval");
}

#[test]
fn runaway_recursion_is_refused() {
    let sb = Sandbox::new();
    let e = sb.err("fn down(n) { down(n + 1) }\ndown(0)");
    assert_msg(&e, "too many nested function calls");
}

#[test]
fn huge_strings_arrays_and_maps_are_refused() {
    let sb = Sandbox::new();
    assert_msg(
        &sb.err(r#"let s = "x"; loop { s += s; }"#),
        "exceeds the sandbox limit",
    );
    let limits = Limits {
        max_array_size: 1000,
        ..Limits::default()
    };
    let e = sb
        .run_with(
            "a.rhai",
            "let a = []; for i in 0..2000 { a.push(i); }",
            limits,
        )
        .unwrap_err();
    assert_msg(&e, "exceeds the sandbox limit");
    // One call asking for 100 GB at once, a blob doubled, a padded string:
    // refused with the limits named, nothing allocated. (A map grown by
    // index assignment escapes Rhai's check: the memory limit catches it,
    // `reliability::command_line_flags_change_the_limits`.)
    for src in [
        "let b = blob(100000000000);",
        "let c = blob(1000); for i in 0..40 { c += c; }",
        r#"let s = " ".pad(100000000000, "x");"#,
    ] {
        let e = sb.err(src);
        assert_msg(&e, "exceeds the sandbox limit");
        assert_msg(&e, "--max-string-size, --max-array-size, --max-map-size");
    }
}

#[test]
fn errors_report_file_line_and_column_with_a_caret() {
    let sb = Sandbox::new();
    let src = "let m = diffuse(0.5);\nlet s = scene();\nlet b = s.add_box([0, 0, 0], [1, 1], m);\n";
    let e = sb.err(src);
    assert_eq!(e.kind, ErrorKind::Runtime);
    assert_eq!((e.line, e.column), (Some(3), Some(11)), "{e}");
    assert_msg(&e, "expected a point");
    let shown = e.to_string();
    assert!(shown.contains("test.rhai:3:11: "), "{shown}");
    assert!(
        shown.contains("\n    let b = s.add_box([0, 0, 0], [1, 1], m);\n              ^"),
        "{shown}"
    );

    // Parse errors too.
    let e = sb.err("let a = 1;\nlet b = (2 + ;\n");
    assert_eq!(e.kind, ErrorKind::Parse);
    assert_eq!(e.line, Some(2), "{e}");

    // Undefined variables are caught before anything runs.
    let e = sb.err("print(\"side effect\");\nlet y = undefined_name + 1;\n");
    assert_eq!(e.kind, ErrorKind::Parse);
    assert_eq!((e.line, e.column), (Some(2), Some(9)), "{e}");

    // An error inside a script function points into the function.
    let e = sb
        .err("fn f(s) {\n  s.add_quad([0,0,0], [1,0,0], [2,0,0], diffuse(0.1))\n}\nf(scene());\n");
    assert_eq!(e.line, Some(2), "{e}");
    assert_msg(&e, "degenerate");
    assert_msg(&e, "in call to `f`");

    // A throw inside a stdlib module names the module.
    let e = sb.err("import \"testing\" as t;\nt::assert_near(1.0, 2.0, 0.1, \"answer\");\n");
    assert_eq!(e.line, Some(2), "{e}");
    assert_msg(&e, "answer: expected 2");
}

#[test]
fn args_reach_the_script_as_a_constant() {
    let sb = Sandbox::new();
    assert_eq!(
        sb.run("print(ARGS)").unwrap(),
        vec![r#"["first", "--second"]"#]
    );
    assert_msg(&sb.err("ARGS = [];"), "ARGS");
}

/// `penumbra run` of a script that runs a low-accuracy global pass on a
/// floor lit by a lamp, with `extra` built in first; returns (exit code,
/// stderr).
fn run_global_pass_cli(extra: &str, quiet: bool) -> (i32, String) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("zfight.rhai");
    let source = format!(
        r#"let grey = material(#{{ reflectance: [0.5, 0.5, 0.5] }});
let s = scene();
s.add_quad([0, 0, 0], [0, 0, 2], [2, 0, 0], grey);
s.add_quad([0.5, 1, 0.5], [1, 0, 0], [0, 0, 1], material(#{{ emission: [5, 5, 5] }}));
{extra}
let opts = #{{ accuracy: "low", discontinuities: "none" }};
global_pass(s, opts);
global_pass(s, opts);
"#
    );
    std::fs::write(&file, source).unwrap();
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_penumbra"));
    c.current_dir(dir.path()).arg("--out").arg(dir.path());
    if quiet {
        c.arg("--quiet");
    }
    let o = c.arg("run").arg(&file).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Z-fighting quads built in a script make the global pass print one
/// warning line naming the first pairs and the total, once however many
/// passes run; a scene without them, or `--quiet`, prints none.
#[test]
fn coincident_quads_warn_once_on_stderr_unless_quiet() {
    // Four tiles on the floor, each overlapping it; the last also overlaps
    // the third.
    let tiles = "for x in [0.1, 0.6, 1.1] { s.add_quad([x, 0, 0.1], [0, 0, 0.3], [0.3, 0, 0], grey); }\n\
                 s.add_quad([1.2, 0, 0.2], [0, 0, 0.3], [0.3, 0, 0], grey);";
    let (code, err) = run_global_pass_cli(tiles, false);
    assert_eq!(code, 0, "{err}");
    let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("warning:")).collect();
    assert_eq!(
        warnings,
        [
            "warning: scene has 5 coincident overlapping polygon pairs (0 & 2, 0 & 3, 0 & 4, …): \
          the later of each lies on the earlier, which is dark beneath it; reorder or move them if \
          that is not meant (see s.coincident_pairs())"
        ],
        "{err}"
    );

    let (code, err) = run_global_pass_cli(
        "s.add_quad([0.5, 0, 0.5], [0, 0, 1], [1, 0, 0], grey);",
        false,
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains(
            "warning: scene has 1 coincident overlapping polygon pair (0 & 2): \
             the later lies on the earlier, which is dark beneath it"
        ),
        "{err}"
    );

    let (code, err) = run_global_pass_cli("", false);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("warning:"), "{err}");
    assert!(err.contains("[global pass] done"), "the pass ran: {err}");

    let (code, err) = run_global_pass_cli(tiles, true);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("warning:"), "--quiet printed {err:?}");
}

/// An embedder's `diagnostics` sink gets the warnings (each once however
/// many passes meet it) and `debug` lines, `output` gets only `print`, and
/// quiet silences the sink too.
#[test]
fn warnings_and_debug_go_to_the_diagnostics_sink_unless_quiet() {
    let source = r#"let grey = material(#{ reflectance: [0.5, 0.5, 0.5] });
let s = scene();
s.add_quad([0, 0, 0], [0, 0, 2], [2, 0, 0], grey);
s.add_quad([0.5, 0, 0.5], [0, 0, 1], [1, 0, 0], grey);
let opts = #{ accuracy: "low", discontinuities: "none" };
global_pass(s, opts);
global_pass(s, opts);
debug("two passes");
print("done");
"#;
    for quiet in [false, true] {
        let dir = tempfile::tempdir().unwrap();
        let (mut s, printed) = settings(dir.path());
        let diagnosed = Arc::new(Mutex::new(Vec::<String>::new()));
        let sink = diagnosed.clone();
        s.quiet = quiet;
        s.diagnostics = Some(Arc::new(move |l: &str| {
            sink.lock().unwrap().push(l.to_string())
        }));
        let ctx = script::ScriptContext::for_dir(dir.path(), s).unwrap();
        let _ = script::run_source(&ctx, "sink.rhai", source, &[]).unwrap();
        assert_eq!(*printed.lock().unwrap(), ["done"]);
        let diagnosed = diagnosed.lock().unwrap().clone();
        if quiet {
            assert!(diagnosed.is_empty(), "quiet, yet: {diagnosed:?}");
        } else {
            assert_eq!(
                diagnosed,
                [
                    "warning: scene has 1 coincident overlapping polygon pair (0 & 1): the later \
                     lies on the earlier, which is dark beneath it; reorder or move them if that \
                     is not meant (see s.coincident_pairs())",
                    "warning: the scene has no emitter, so every radiosity and pixel is 0; give a \
                     polygon a material with `emission` (see s.emitters())",
                    r#"[sink.rhai:8] "two passes""#,
                ]
            );
        }
    }
}

/// A scene without an emitter solves (a sweep may add the lights later),
/// but the pass says why everything is black: one line however many
/// passes run, none with `--quiet`.
#[test]
fn a_scene_without_an_emitter_warns_once_on_stderr_unless_quiet() {
    let dark = "s.set_material(1, grey);";
    let (code, err) = run_global_pass_cli(dark, false);
    assert_eq!(code, 0, "{err}");
    let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("warning:")).collect();
    assert_eq!(
        warnings,
        [
            "warning: the scene has no emitter, so every radiosity and pixel is 0; give a polygon \
          a material with `emission` (see s.emitters())"
        ],
        "{err}"
    );
    let (code, err) = run_global_pass_cli(dark, true);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("warning:"), "--quiet printed {err:?}");
}

#[test]
fn bench_summary_prints_the_exhibit_stage_table() {
    // The exhibit room at low accuracy only (the gallery takes minutes).
    let out = tempfile::tempdir().unwrap();
    let (s, lines) = settings(out.path());
    let args: Vec<String> = ["exhibit", "low"].iter().map(|a| a.to_string()).collect();
    let _ = script::run_file(&root().join("scripts/bench/summary.rhai"), s, &args).unwrap();
    let lines = lines.lock().unwrap().clone();
    let text = lines.join("\n");
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("Exhibit room (47 polygons), low accuracy, method D")),
        "{text}"
    );
    assert!(!text.contains("Gallery"), "{text}");
    let header = lines
        .iter()
        .position(|l| l.starts_with("stage "))
        .expect(&text);
    for col in ["ours (s)", "paper (s)", "paper/ours", "paper row"] {
        assert!(lines[header].contains(col), "{text}");
    }
    // Every stage row: label, our seconds, then the paper's figure and the
    // ratio (or "-" for the sub-stages the paper does not report).
    let stages = [
        ("discontinuity location", Some(1.0)),
        ("initial linking", Some(6.0)),
        ("global: other (setup, re-descent)", None),
        ("global: refine", None),
        ("global: solve", None),
        ("global: hierarchical (other+refine+solve)", Some(1.0)),
        ("local: triangulation*", Some(0.53)),
        ("local: shading (method D)*", Some(20.0)),
        ("total", Some(28.53)),
    ];
    for (i, (label, paper)) in stages.iter().enumerate() {
        let line = &lines[header + 1 + i];
        assert!(line.starts_with(label), "row {i}: {line}\n{text}");
        let cells: Vec<&str> = line[42..].split_whitespace().collect();
        let ours: f64 = cells[0].parse().expect(line);
        assert!(ours >= 0.0, "{line}");
        match paper {
            Some(p) => {
                assert_eq!(cells[1].parse::<f64>().expect(line), *p, "{line}");
                assert!(cells[2] == "-" || cells[2].parse::<f64>().is_ok(), "{line}");
                assert!(
                    line.contains("T1 ") || line.contains("sum of the T1"),
                    "{line}"
                );
            }
            None => assert_eq!(&cells[1..3], &["-", "-"], "{line}"),
        }
    }
    assert!(lines[header + 10].starts_with("* local pass "), "{text}");
    assert!(out.path().join("bench/summary.csv").exists(), "{text}");
}
