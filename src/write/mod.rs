//! Writing runs as logs (MCAP, CSV) and writing any output atomically.

pub mod csv;
pub mod mcap;
pub mod mcap_writer;
pub mod protobuf;
pub mod ros2msg;
pub mod sink;
pub mod report;

use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::error::{Error, Result};

/// The temporary files of outputs being written now: removed by [`remove_unfinished`] when the
/// process is interrupted, so that Ctrl-C leaves no partial file behind.
static UNFINISHED: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

fn unfinished() -> std::sync::MutexGuard<'static, BTreeSet<PathBuf>> {
    UNFINISHED.lock().unwrap_or_else(|e| e.into_inner())
}

/// Remove the temporary files of every output not finished yet, and return holding the lock,
/// so that none is moved into place (or started) before the process exits. For an interrupt
/// handler that exits right after.
pub fn remove_unfinished() -> std::sync::MutexGuard<'static, BTreeSet<PathBuf>> {
    let mut pending = unfinished();
    for path in std::mem::take(&mut *pending) {
        let _ = std::fs::remove_file(path);
    }
    pending
}

/// Write a file atomically: into a temporary file beside it, then renamed over it, so a reader
/// never sees half a file and a failed run leaves the old one in place.
pub fn atomic_write(path: &Path, fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<()> {
    atomic_write_seekable(path, |w| fill(w))
}

/// [`atomic_write`] for a writer that seeks, such as MCAP's, which goes back over each chunk to
/// fill in its length: the temporary file behind a 1 MiB buffer, written as it is filled (a long
/// output is never held in memory).
pub fn atomic_write_seekable(path: &Path, fill: impl FnOnce(&mut std::io::BufWriter<&mut std::fs::File>) -> std::io::Result<()>) -> Result<()> {
    let label = path.display().to_string();
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".brakeval-");
    // A temporary file is private (0600); the finished output is an ordinary file (0644).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    let mut tmp = {
        let mut pending = unfinished();
        let tmp = builder
            .tempfile_in(dir)
            .map_err(|e| Error::output(&label, format!("cannot create a file in {}: {e}", dir.display())))?;
        pending.insert(tmp.path().to_path_buf());
        tmp
    };
    let tmp_path = tmp.path().to_path_buf();
    // While a long output is written, its pages are sent to the disk a quarter second at a time
    // by a thread of its own, so that the final sync below waits for the last of them only (for
    // a 2 GB log it waited a second). A second handle on the file; without one, no early sync.
    let early = tmp.as_file().try_clone().ok();
    let (stop, stopped) = std::sync::mpsc::channel::<()>();
    let written = std::thread::scope(|scope| {
        if let Some(file) = &early {
            scope.spawn(move || {
                while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) = stopped.recv_timeout(std::time::Duration::from_millis(250)) {
                    // An error here is the final sync's to report.
                    let _ = file.sync_data();
                }
            });
        }
        let mut buffered = std::io::BufWriter::with_capacity(1 << 20, tmp.as_file_mut());
        let filled = fill(&mut buffered).and_then(|()| buffered.flush());
        drop(buffered);
        drop(stop);
        filled
    });
    let written = (|| {
        written.map_err(|e| Error::output(&label, format!("cannot write: {e}")))?;
        // On disk before it takes the output's name: a crash after the rename cannot leave an
        // empty or partial file under it.
        tmp.as_file().sync_all().map_err(|e| Error::output(&label, format!("cannot write to disk: {e}")))
    })();
    let mut pending = unfinished();
    pending.remove(&tmp_path);
    written?;
    tmp.persist(path).map_err(|e| Error::output(&label, format!("cannot move the finished file into place: {}", e.error)))?;
    drop(pending);
    Ok(())
}

/// Write `text` to `path` atomically.
pub fn atomic_write_text(path: &Path, text: &str) -> Result<()> {
    atomic_write(path, |w| w.write_all(text.as_bytes()))
}
