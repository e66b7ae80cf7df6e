//! Writing to standard output and standard error without panicking (`println!` panics when
//! the write fails): a closed pipe on standard output (`hydroring … | head -1`) ends the
//! process quietly with the conventional status 141 (128 + SIGPIPE); any other write error
//! (`> /dev/full`) is an [`Error::Io`] (exit 1 from the command line). Messages on standard
//! error are best effort: if they cannot be written there is nowhere else to say so.

use crate::error::{Error, Result};
use std::io::Write;

/// Exit status after a closed pipe on standard output (128 + SIGPIPE).
pub const BROKEN_PIPE_STATUS: i32 = 141;

/// Write `text` to standard output and flush it.
pub fn stdout(text: &str) -> Result<()> {
    let mut o = std::io::stdout().lock();
    match o.write_all(text.as_bytes()).and_then(|()| o.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
            std::process::exit(BROKEN_PIPE_STATUS)
        }
        Err(e) => Err(Error::Output {
            reason: e.to_string(),
        }),
    }
}

/// Write the line `text` to standard error, ignoring failures.
pub fn stderr(text: &str) {
    let mut e = std::io::stderr().lock();
    let _ = writeln!(e, "{text}");
}
