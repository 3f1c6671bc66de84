//! Atomic file output shared by every writer of the stage (images, meshes,
//! plots): bytes go to a temporary file in the destination folder, which is
//! renamed over the target only once everything was written and synced, so a
//! failed or interrupted write never leaves a partial file behind.

use crate::control::{Cancelled, Control};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Distinguishes temporary files of concurrent writes from one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Lower-case extension of `path` ("" when it has none).
pub(crate) fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default()
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".to_string());
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = format!(".{name}.{}.{k}.tmp", std::process::id());
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

/// Writes `bytes` to `path` atomically (temporary file, sync, rename). On
/// any error the temporary file is removed and the target is untouched.
pub(crate) fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    atomic_write_with(path, bytes, &Control::none())
}

/// Bytes written between two checks of the control in [`atomic_write_with`].
const WRITE_CHUNK: usize = 8 << 20;

/// [`atomic_write`], checking `control` every [`WRITE_CHUNK`] bytes: an
/// export of hundreds of megabytes stops with an `Interrupted` error and
/// leaves no file behind.
pub(crate) fn atomic_write_with(
    path: &Path,
    bytes: &[u8],
    control: &Control,
) -> std::io::Result<()> {
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        for chunk in bytes.chunks(WRITE_CHUNK) {
            if control.is_cancelled() {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::Interrupted,
                    Cancelled,
                ));
            }
            f.write_all(chunk)?;
        }
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
