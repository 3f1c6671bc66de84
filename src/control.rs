//! Run control shared by every long stage: cooperative cancellation (Ctrl-C
//! in the REPL or `run`) and progress reports (drawn by the binary as
//! progress bars; the core never draws anything itself).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A stage stopped because the user cancelled it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("cancelled by the user")]
pub struct Cancelled;

/// Receives `(stage, done, total)` progress reports; `total` is `None`
/// when the amount of work is not known in advance.
pub type ProgressFn = dyn Fn(&str, u64, Option<u64>) + Send + Sync;

/// Cancellation flag and progress sink handed to long stages.
#[derive(Clone, Default)]
pub struct Control {
    cancel: Arc<AtomicBool>,
    progress: Option<Arc<ProgressFn>>,
}

impl std::fmt::Debug for Control {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Control")
            .field("cancelled", &self.is_cancelled())
            .finish()
    }
}

impl Control {
    /// A control that is never cancelled and reports nowhere.
    pub fn none() -> Control {
        Control::default()
    }

    /// A control sharing the given cancellation flag.
    pub fn with_flag(flag: Arc<AtomicBool>) -> Control {
        Control {
            cancel: flag,
            progress: None,
        }
    }

    /// The same control reporting progress to `f`.
    pub fn with_progress(mut self, f: Arc<ProgressFn>) -> Control {
        self.progress = Some(f);
        self
    }

    /// The shared cancellation flag.
    pub fn flag(&self) -> Arc<AtomicBool> {
        self.cancel.clone()
    }

    /// Requests cancellation.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// True once cancellation was requested.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// `Err(Cancelled)` once cancellation was requested: call it between
    /// units of work (cheap: one relaxed load).
    pub fn check(&self) -> Result<(), Cancelled> {
        if self.is_cancelled() {
            Err(Cancelled)
        } else {
            Ok(())
        }
    }

    /// Reports progress of `stage`.
    pub fn progress(&self, stage: &str, done: u64, total: Option<u64>) {
        if let Some(f) = &self.progress {
            f(stage, done, total);
        }
    }
}
