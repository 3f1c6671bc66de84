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
use std::time::{Duration, Instant};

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
    /// No progress bars, debug output or warnings.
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
    /// Most memory the process may hold while a script runs, in MiB
    /// (0 = unlimited) [default: 3/4 of physical memory].
    #[arg(long, value_name = "MIB", global = true)]
    max_memory: Option<u64>,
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
            max_memory: self
                .max_memory
                .map_or(d.max_memory, |mib| mib.saturating_mul(1 << 20)),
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
            diagnostics: None,
        }
    }
}

/// Wall time per stage, from the progress reports: a run of a stage lasts
/// from its first report (every stage reports 0 done when it starts) to
/// its final one, and the runs of a stage that runs several times (one
/// render per view, one local pass per method) are summed. A run that
/// never reports its end (a stage that failed or was cancelled) lasts
/// until the next stage starts or the summary is taken: stages run one
/// at a time, and a global pass stopped by `max_links` in its first
/// iteration, seconds in, had reported only its start (0.00 s). Script
/// work between a caught failure and the next stage counts to the failed
/// stage.
#[derive(Default)]
struct StageTimes {
    /// Stage names in the order they first ran, with their summed time.
    done: Vec<(String, Duration)>,
    /// The run in progress, as (stage, first report, last report): stages
    /// run one at a time.
    open: Option<(String, Instant, Instant)>,
}

impl StageTimes {
    /// Records a report; false for a straggler (a parallel worker's report
    /// that arrives after the stage's final one), which starts nothing.
    fn report(&mut self, stage: &str, done: u64, finished: bool) -> bool {
        let now = Instant::now();
        match &mut self.open {
            Some((s, _, last)) if s == stage => *last = now,
            _ if done == 0 || !self.done.iter().any(|(s, _)| s == stage) => {
                // A new stage: a run still open ended unfinished.
                self.close_open(now);
                self.open = Some((stage.to_string(), now, now));
            }
            _ => return false,
        }
        if finished && let Some((s, first, last)) = self.open.take() {
            self.add(s, last - first);
        }
        true
    }

    fn add(&mut self, stage: String, time: Duration) {
        match self.done.iter_mut().find(|(s, _)| *s == stage) {
            Some((_, t)) => *t += time,
            None => self.done.push((stage, time)),
        }
    }

    /// Ends the unfinished run (a failed or cancelled stage) at `end`.
    fn close_open(&mut self, end: Instant) {
        if let Some((s, first, _)) = self.open.take() {
            self.add(s, end - first);
        }
    }

    /// Closes an unfinished run and returns `stages: initial linking 1.2 s ·
    /// global pass 3.1 s · …`, or `None` when no stage ran.
    fn summary(&mut self) -> Option<String> {
        self.close_open(Instant::now());
        if self.done.is_empty() {
            return None;
        }
        let parts: Vec<String> = self
            .done
            .iter()
            .map(|(s, t)| format!("{s} {}", seconds(t.as_secs_f64())))
            .collect();
        Some(format!("stages: {}", parts.join(" · ")))
    }
}

/// `0.04 s`, `1.2 s`, `34 s`.
fn seconds(t: f64) -> String {
    if t < 1.0 {
        format!("{t:.2} s")
    } else if t < 10.0 {
        format!("{t:.1} s")
    } else {
        format!("{t:.0} s")
    }
}

/// Progress reports drawn as one indicatif bar per stage on stderr (counts,
/// elapsed time and an ETA when the amount of work is known, a spinner when
/// it is not); when stderr is not a terminal (indicatif hides itself),
/// stage starts and ends are printed as lines instead so logs still show
/// them. Every report also feeds `times`.
fn progress_reporter(times: Arc<Mutex<StageTimes>>) -> Arc<penumbra::control::ProgressFn> {
    let tty = std::io::stderr().is_terminal();
    let current: Mutex<Option<(String, indicatif::ProgressBar)>> = Mutex::new(None);
    Arc::new(move |stage: &str, done: u64, total: Option<u64>| {
        let finished = total.is_some_and(|t| done >= t);
        let mut cur = current.lock().unwrap_or_else(|e| e.into_inner());
        let live = times
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .report(stage, done, finished);
        if !live {
            return;
        }
        if cur.as_ref().is_none_or(|(s, _)| s != stage) {
            if let Some((_, bar)) = cur.take() {
                bar.finish_and_clear();
            }
            let (bar, template) = match total {
                Some(t) => (
                    indicatif::ProgressBar::new(t),
                    "{msg:>15} [{bar:30}] {pos}/{len} {elapsed} (eta {eta})",
                ),
                None => (
                    indicatif::ProgressBar::new_spinner(),
                    "{msg:>15} {spinner} {pos} {elapsed}",
                ),
            };
            if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
                bar.set_style(style.progress_chars("=> "));
            }
            bar.set_message(stage.to_string());
            if !tty {
                eprintln!("[{stage}] started");
            }
            *cur = Some((stage.to_string(), bar));
        }
        if let Some((_, bar)) = cur.as_ref() {
            if let Some(t) = total
                && bar.length() != Some(t)
            {
                bar.set_length(t);
            }
            bar.set_position(done);
            if finished {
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
    let times = Arc::new(Mutex::new(StageTimes::default()));
    if !cli.opts.quiet {
        control = control.with_progress(progress_reporter(times.clone()));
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
    match run(cli, control, &times) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(cli: Cli, control: Control, times: &Mutex<StageTimes>) -> anyhow::Result<ExitCode> {
    let quiet = cli.opts.quiet;
    let settings = cli.opts.settings(control);
    match cli.command.unwrap_or(Command::Repl) {
        Command::Run { file, args } => {
            if !file.is_file() {
                eprintln!("penumbra: no script file at {}", file.display());
                return Ok(ExitCode::from(2));
            }
            let result = script::run_file(&file, settings, &args);
            // The per-stage summary, also after a failure or a cancel (the
            // stages that did run are still worth knowing).
            if !quiet && let Some(line) = times.lock().unwrap_or_else(|e| e.into_inner()).summary()
            {
                eprintln!("{line}");
            }
            match result {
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

#[cfg(test)]
mod tests {
    use super::StageTimes;
    use std::time::{Duration, Instant};

    fn time_of(t: &StageTimes, stage: &str) -> Duration {
        t.done
            .iter()
            .find(|(s, _)| s == stage)
            .map(|(_, d)| *d)
            .unwrap_or_else(|| panic!("no {stage} in {:?}", t.done))
    }

    #[test]
    fn a_stage_that_never_finishes_lasts_until_the_next_one_starts() {
        let mut t = StageTimes::default();
        let before = Instant::now();
        assert!(t.report("global pass", 0, false));
        std::thread::sleep(Duration::from_millis(30));
        assert!(t.report("render", 0, false));
        let after = Instant::now();
        assert!(t.report("render", 4, true));
        let global = time_of(&t, "global pass");
        assert!(global >= Duration::from_millis(30), "{global:?}");
        assert!(global <= after - before, "{global:?}");
        // A late worker report of the closed stage starts nothing.
        assert!(!t.report("global pass", 3, false));
        assert!(t.open.is_none());
    }

    #[test]
    fn a_stage_open_at_the_summary_lasts_until_the_summary() {
        let mut t = StageTimes::default();
        assert!(t.report("initial linking", 0, false));
        assert!(t.report("initial linking", 9, true));
        assert!(t.report("global pass", 0, false));
        std::thread::sleep(Duration::from_millis(30));
        let line = t.summary().expect("two stages ran");
        assert!(time_of(&t, "global pass") >= Duration::from_millis(30));
        assert!(line.starts_with("stages: initial linking "), "{line}");
        assert!(line.contains(" · global pass "), "{line}");
    }
}
