//! The `penumbra` command: a REPL by default, `penumbra run FILE.rhai
//! [ARGS...]` to run a script, `penumbra check FILE...` to parse scripts.
//!
//! Exit codes: 0 success, 1 script error, 2 usage error, 130 cancelled.

use anyhow::Context as _;
use clap::{Args, Parser, Subcommand};
use penumbra::control::Control;
use penumbra::script::{self, ErrorKind, Limits, ScriptContext, Settings};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};

#[derive(Parser)]
#[command(
    name = "penumbra",
    version,
    about = "A scriptable lighting workbench: hierarchical radiosity with discontinuity meshing",
    long_about = "A scriptable lighting workbench: hierarchical radiosity with discontinuity meshing.\n\
                  Without a command it starts the interactive REPL."
)]
struct Cli {
    #[command(flatten)]
    opts: Opts,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a script; ARGS are visible to it as the constant array `ARGS`.
    Run {
        /// The script (.rhai).
        file: PathBuf,
        /// Arguments passed to the script.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
    /// Parse scripts without running them.
    Check {
        /// The scripts.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Start the interactive REPL (the default).
    Repl,
}

#[derive(Args)]
struct Opts {
    /// No progress bars or debug output.
    #[arg(short, long, global = true)]
    quiet: bool,
    /// Also allow scripts to read files under DIR (repeatable).
    #[arg(long, value_name = "DIR", global = true)]
    allow_read: Vec<PathBuf>,
    /// Also allow scripts to write (and read) files under DIR (repeatable).
    #[arg(long, value_name = "DIR", global = true)]
    allow_write: Vec<PathBuf>,
    /// The output folder scripts may write to [default: ./out].
    #[arg(long, value_name = "DIR", global = true)]
    out: Option<PathBuf>,
    /// Most script operations per run (0 = unlimited) [default: 1e9].
    #[arg(long, value_name = "N", global = true)]
    max_operations: Option<u64>,
    /// Deepest script function call nesting [default: 128].
    #[arg(
        long,
        visible_alias = "max-call-depth",
        value_name = "N",
        global = true
    )]
    max_call_levels: Option<usize>,
    /// Deepest expression nesting [default: 256].
    #[arg(long, value_name = "N", global = true)]
    max_expr_depth: Option<usize>,
    /// Longest string in bytes [default: 16 MiB].
    #[arg(long, value_name = "N", global = true)]
    max_string_size: Option<usize>,
    /// Largest array in elements [default: 10 000 000].
    #[arg(long, value_name = "N", global = true)]
    max_array_size: Option<usize>,
    /// Largest object map in entries [default: 1 000 000].
    #[arg(long, value_name = "N", global = true)]
    max_map_size: Option<usize>,
    /// Deepest chain of nested imports [default: 32].
    #[arg(long, value_name = "N", global = true)]
    max_import_depth: Option<usize>,
    /// Most pixels of one image (camera or polygon image) [default: 64 Mi].
    #[arg(long, value_name = "N", global = true)]
    max_image_pixels: Option<u64>,
}

impl Opts {
    fn limits(&self) -> Limits {
        let d = Limits::default();
        Limits {
            max_operations: self.max_operations.unwrap_or(d.max_operations),
            max_call_levels: self.max_call_levels.unwrap_or(d.max_call_levels),
            max_expr_depth: self.max_expr_depth.unwrap_or(d.max_expr_depth),
            max_function_expr_depth: self
                .max_expr_depth
                .map(|n| n.div_ceil(2))
                .unwrap_or(d.max_function_expr_depth),
            max_string_size: self.max_string_size.unwrap_or(d.max_string_size),
            max_array_size: self.max_array_size.unwrap_or(d.max_array_size),
            max_map_size: self.max_map_size.unwrap_or(d.max_map_size),
            max_import_depth: self.max_import_depth.unwrap_or(d.max_import_depth),
            max_image_pixels: self.max_image_pixels.unwrap_or(d.max_image_pixels),
            ..d
        }
    }

    fn settings(&self, control: Control) -> Settings {
        Settings {
            out_dir: self.out.clone(),
            allow_read: self.allow_read.clone(),
            allow_write: self.allow_write.clone(),
            limits: self.limits(),
            quiet: self.quiet,
            control,
            output: None,
        }
    }
}

/// Progress reports drawn as one indicatif bar per stage on stderr; when
/// stderr is not a terminal (indicatif hides itself), stage starts and ends
/// are printed as lines instead so logs still show them.
fn progress_reporter() -> Arc<penumbra::control::ProgressFn> {
    let tty = std::io::stderr().is_terminal();
    let current: Mutex<Option<(String, indicatif::ProgressBar)>> = Mutex::new(None);
    Arc::new(move |stage: &str, done: u64, total: Option<u64>| {
        let mut cur = current.lock().unwrap_or_else(|e| e.into_inner());
        if cur.as_ref().is_none_or(|(s, _)| s != stage) {
            if let Some((_, bar)) = cur.take() {
                bar.finish_and_clear();
            }
            let bar = match total {
                Some(t) => indicatif::ProgressBar::new(t),
                None => indicatif::ProgressBar::new_spinner(),
            };
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{msg:>12} [{bar:30}] {pos}/{len} {elapsed}",
            ) {
                bar.set_style(style.progress_chars("=> "));
            }
            bar.set_message(stage.to_string());
            if !tty {
                eprintln!("[{stage}] started");
            }
            *cur = Some((stage.to_string(), bar));
        }
        if let Some((_, bar)) = cur.as_ref() {
            bar.set_position(done);
            if total.is_some_and(|t| done >= t) {
                bar.finish_and_clear();
                if !tty {
                    eprintln!("[{stage}] done ({done})");
                }
                *cur = None;
            }
        }
    })
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let mut control = Control::none();
    if !cli.opts.quiet {
        control = control.with_progress(progress_reporter());
    }
    let flag = control.flag();
    // The first Ctrl-C asks the running script or stage to stop; a second
    // one, before the first took effect, leaves at once.
    let handler = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::Relaxed) {
            std::process::exit(130);
        }
    });
    if let Err(e) = handler {
        eprintln!("warning: Ctrl-C will not cancel scripts: {e}");
    }
    match run(cli, control) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(cli: Cli, control: Control) -> anyhow::Result<ExitCode> {
    let settings = cli.opts.settings(control);
    match cli.command.unwrap_or(Command::Repl) {
        Command::Run { file, args } => {
            if !file.is_file() {
                eprintln!("penumbra: no script file at {}", file.display());
                return Ok(ExitCode::from(2));
            }
            match script::run_file(&file, settings, &args) {
                Ok(_) => Ok(ExitCode::SUCCESS),
                Err(e) if e.kind == ErrorKind::Cancelled => {
                    eprintln!("{}: cancelled", e.file);
                    Ok(ExitCode::from(130))
                }
                Err(e) => {
                    eprintln!("{e}");
                    Ok(ExitCode::from(1))
                }
            }
        }
        Command::Check { files } => {
            let mut failed = false;
            for f in files {
                if let Err(e) = script::check_file(&f, settings.clone()) {
                    eprintln!("{e}");
                    failed = true;
                }
            }
            Ok(ExitCode::from(u8::from(failed)))
        }
        Command::Repl => {
            let here = std::env::current_dir().context("cannot find the current folder")?;
            let stack = settings.limits.stack_size;
            let ctx = ScriptContext::for_dir(&here, settings)?;
            script::on_big_stack(stack, move || script::repl::run(ctx))
                .context("the REPL failed")?;
            Ok(ExitCode::SUCCESS)
        }
    }
}
