//! Writing runs as logs (MCAP, CSV) and writing any output atomically.

pub mod csv;
pub mod mcap;
pub mod protobuf;
pub mod ros2msg;
pub mod report;

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// Write a file atomically: into a temporary file beside it, then renamed over it, so a reader
/// never sees half a file and a failed run leaves the old one in place.
pub fn atomic_write(path: &Path, fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<()> {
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
    let mut tmp = builder
        .tempfile_in(dir)
        .map_err(|e| Error::output(&label, format!("cannot create a file in {}: {e}", dir.display())))?;
    {
        let mut buffered = std::io::BufWriter::with_capacity(1 << 20, tmp.as_file_mut());
        fill(&mut buffered).map_err(|e| Error::output(&label, format!("cannot write: {e}")))?;
        buffered.flush().map_err(|e| Error::output(&label, format!("cannot write: {e}")))?;
    }
    tmp.persist(path).map_err(|e| Error::output(&label, format!("cannot move the finished file into place: {}", e.error)))?;
    Ok(())
}

/// Write `text` to `path` atomically.
pub fn atomic_write_text(path: &Path, text: &str) -> Result<()> {
    atomic_write(path, |w| w.write_all(text.as_bytes()))
}
