//! Standard output and standard error for every command: one locked stdout, on which a closed
//! pipe (`brakeval metrics *.mcap | head`) is the end of the output, not an error; and messages
//! to stderr that never panic when it is closed.

use std::io::{ErrorKind, Write};
use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::{Error, Result};

/// Set once a write found stdout's reader gone: nothing more is written, and work whose only
/// purpose is output may stop.
static CLOSED: AtomicBool = AtomicBool::new(false);

/// Write `text` to stdout, whole, and flush it. A reader that has gone away ends the output
/// quietly; any other failure (a full disk behind a redirection) is an error.
pub fn print(text: &str) -> Result<()> {
    if is_closed() {
        return Ok(());
    }
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == ErrorKind::BrokenPipe => {
            CLOSED.store(true, Ordering::Relaxed);
            Ok(())
        }
        Err(e) => Err(Error::output(
            "standard output",
            format!("cannot write: {e}"),
        )),
    }
}

/// Whether stdout's reader has gone away.
pub fn is_closed() -> bool {
    CLOSED.load(Ordering::Relaxed)
}

/// One line to stderr (`brakeval: note: …`); a closed stderr loses it rather than panic.
pub fn eprint_line(line: &str) {
    let mut err = std::io::stderr().lock();
    let _ = err
        .write_all(line.as_bytes())
        .and_then(|()| err.write_all(b"\n"));
}
