//! Publishing outputs whole: a reader of an output directory sees the old set of files or the
//! new one, never a mix, never a half-written file (docs/interface.md, "Output files").
//!
//! - [`Staging`]: the new files are written into a fresh directory `.OUT.PID-K.staging` beside
//!   the output directory `OUT` (in its parent), then swapped with `OUT` in one atomic rename
//!   (`renameat2(RENAME_EXCHANGE)` on Linux; elsewhere two renames, with a moment without `OUT`
//!   but never a mix); the old directory is removed afterwards. The swap is refused (nothing
//!   changed) when `OUT` holds an entry the new output does not replace, so that nothing the
//!   command did not write is ever deleted.
//! - [`Temp`]: a temporary file or directory removed when dropped (on every error path) and by
//!   the SIGINT/SIGTERM handler ([`install_signal_cleanup`]) while it exists; those of a
//!   process killed outright (SIGKILL, a crash) are removed by the next publication of the
//!   same output.
//! - A lock (`flock` on `OUT`, or on the replaced file) held while publishing: a second process
//!   publishing into the same output at the same moment gets [`Error::Busy`] (exit 1).
//! - A fault hook for tests: with `HYDRORING_FAULT_AFTER=k` the process aborts at the `k`-th
//!   filesystem operation of publishing (counted from 0), as a crash would.

use crate::error::{Error, Result};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Temporaries that exist now (removed by the signal handler).
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
/// Serial number of temporaries of this process.
static SERIAL: AtomicUsize = AtomicUsize::new(0);
/// Filesystem operations of publishing so far (the fault hook's clock).
static OPS: AtomicUsize = AtomicUsize::new(0);
/// Held across the swap of a staging directory with its output, and by the signal handler
/// from its first removal to the exit: the handler never empties a staging directory while
/// it is being swapped (`remove_dir_all` works through an open handle, so it would empty the
/// new output instead, leaving neither the old files nor the new).
static SWAP: Mutex<()> = Mutex::new(());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Count one filesystem operation; abort here if `HYDRORING_FAULT_AFTER` says so.
pub fn fault_point() {
    static AT: std::sync::OnceLock<Option<usize>> = std::sync::OnceLock::new();
    let at = AT.get_or_init(|| {
        std::env::var("HYDRORING_FAULT_AFTER")
            .ok()
            .and_then(|v| v.parse().ok())
    });
    let k = OPS.fetch_add(1, Ordering::SeqCst);
    if *at == Some(k) {
        std::process::abort();
    }
}

/// Remove every live temporary, then die of `signal` as if no handler were installed.
/// Installed once by the command line; library users keep their own signal handling.
pub fn install_signal_cleanup() {
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
            return;
        };
        std::thread::spawn(move || {
            if let Some(sig) = signals.forever().next() {
                // Hold both until the end: no swap and no new temporary meanwhile.
                let _swap = SWAP.lock().unwrap_or_else(|e| e.into_inner());
                let live = live();
                for p in live.iter() {
                    // The main thread may still be writing into it: try again.
                    for _ in 0..3 {
                        remove(p);
                        if !p.exists() {
                            break;
                        }
                    }
                }
                let _ = signal_hook::low_level::emulate_default_handler(sig);
                std::process::exit(128 + sig);
            }
        });
    }
}

fn remove(p: &Path) {
    if std::fs::remove_dir_all(p).is_err() {
        let _ = std::fs::remove_file(p);
    }
}

/// A temporary file or directory, removed when dropped unless [`Temp::keep`] was called.
#[derive(Debug)]
pub struct Temp {
    path: Option<PathBuf>,
}

impl Temp {
    /// The fresh name `.NAME.PID-K.TAG` beside `path` (nothing created yet).
    pub fn sibling(path: &Path, tag: &str) -> Temp {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
        let k = SERIAL.fetch_add(1, Ordering::SeqCst);
        let tmp = path.with_file_name(format!(
            ".{}.{}-{k}.{tag}",
            name.unwrap_or_default(),
            std::process::id()
        ));
        live().push(tmp.clone());
        Temp { path: Some(tmp) }
    }

    /// Where it is.
    pub fn path(&self) -> &Path {
        self.path
            .as_deref()
            .expect("a temporary has a path until kept")
    }

    /// Stop tracking it (it has been renamed away or must stay).
    pub fn keep(mut self) {
        if let Some(p) = self.path.take() {
            live().retain(|x| x != &p);
        }
    }

    /// Rename it to `dest` (atomic on one filesystem).
    pub fn rename_to(self, dest: &Path) -> Result<()> {
        fault_point();
        std::fs::rename(self.path(), dest).map_err(|e| Error::io(dest, e))?;
        self.keep();
        Ok(())
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        if let Some(p) = self.path.take() {
            remove(&p);
            live().retain(|x| x != &p);
        }
    }
}

/// Lock `path` (a file or a directory) for this process, or [`Error::Busy`].
pub fn lock(path: &Path) -> Result<File> {
    let mut o = std::fs::OpenOptions::new();
    o.read(true);
    // Non-blocking: a FIFO swapped in for the output after its check must not block the open.
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut o, libc::O_NONBLOCK);
    let f = o.open(path).map_err(|e| Error::io(path, e))?;
    match f.try_lock() {
        Ok(()) => Ok(f),
        Err(std::fs::TryLockError::WouldBlock) => Err(Error::Busy {
            path: path.display().to_string(),
        }),
        Err(std::fs::TryLockError::Error(e)) => Err(Error::io(path, e)),
    }
}

/// The new contents of an output directory, written beside it and published at once.
#[derive(Debug)]
pub struct Staging {
    out: PathBuf,
    dir: Temp,
}

impl Staging {
    /// A fresh, empty staging directory for the output directory `out` (parents created).
    pub fn new(out: &Path) -> Result<Staging> {
        if out.file_name().is_none() {
            return Err(Error::Io {
                path: out.display().to_string(),
                reason: "an output directory needs a name of its own (not `.`, `..` or `/`)".into(),
            });
        }
        let parent = out.parent().filter(|p| !p.as_os_str().is_empty());
        if let Some(p) = parent {
            std::fs::create_dir_all(p).map_err(|e| Error::io(p, e))?;
        }
        remove_abandoned(out);
        let dir = Temp::sibling(out, "staging");
        fault_point();
        std::fs::create_dir(dir.path()).map_err(|e| Error::io(dir.path(), e))?;
        Ok(Staging {
            out: out.to_path_buf(),
            dir,
        })
    }

    /// The staging directory (write the new files under it).
    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// Write `bytes` to `rel` under the staging directory (fsync'd if `sync`).
    pub fn write(&self, rel: &str, bytes: &[u8], sync: bool) -> Result<()> {
        use std::io::Write;
        let path = self.path().join(rel);
        let io = |e| Error::io(&path, e);
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d).map_err(|e| Error::io(d, e))?;
        }
        fault_point();
        let mut f = File::create_new(&path).map_err(io)?;
        fault_point();
        f.write_all(bytes).map_err(io)?;
        if sync {
            f.sync_all().map_err(io)?;
        }
        Ok(())
    }

    /// Replace the output directory by the staging directory. Entries of the old directory
    /// that the new one does not replace must satisfy `stale` (files an earlier run of the
    /// same command wrote), else nothing changes and the error names the first other entry.
    pub fn publish(self, stale: &dyn Fn(&Path) -> bool) -> Result<()> {
        let out = &self.out;
        match std::fs::symlink_metadata(out) {
            Ok(m) if !m.is_dir() => {
                return Err(Error::Io {
                    path: out.display().to_string(),
                    reason: "exists and is not a directory".into(),
                })
            }
            Ok(_) => {}
            Err(_) => {
                fault_point();
                let _ = std::fs::create_dir(out);
            }
        }
        let _lock = lock(out)?;
        self.check_foreign(stale)?;
        fault_point();
        let swap = SWAP.lock().unwrap_or_else(|e| e.into_inner());
        exchange(self.path(), out)?;
        drop(swap);
        fault_point();
        drop(self.dir); // now the old directory
        Ok(())
    }

    fn check_foreign(&self, stale: &dyn Fn(&Path) -> bool) -> Result<()> {
        let rd = std::fs::read_dir(&self.out).map_err(|e| Error::io(&self.out, e))?;
        for e in rd {
            let e = e.map_err(|e| Error::io(&self.out, e))?;
            let name = e.file_name();
            if self.path().join(&name).exists() || stale(&e.path()) {
                continue;
            }
            return Err(Error::Io {
                path: self.out.display().to_string(),
                reason: format!(
                    "holds {:?}, which this command does not write; choose an empty or \
                     dedicated output directory (nothing was changed)",
                    name.to_string_lossy()
                ),
            });
        }
        Ok(())
    }
}

/// Remove the temporaries `.NAME.PID-K.TAG` beside `out` that a process no longer running left
/// (killed by SIGKILL, or crashed, while publishing `out`).
fn remove_abandoned(out: &Path) {
    let (Some(name), Some(parent)) = (out.file_name(), out.parent()) else {
        return;
    };
    let prefix = format!(".{}.", name.to_string_lossy());
    let parent = if parent.as_os_str().is_empty() {
        Path::new(".")
    } else {
        parent
    };
    let Ok(rd) = std::fs::read_dir(parent) else {
        return;
    };
    for e in rd.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = n.strip_prefix(&prefix) else {
            continue;
        };
        // Exactly `PID-K.TAG`: another output's name must never match.
        let serial = ["staging", "tmp", "old"]
            .iter()
            .find_map(|t| rest.strip_suffix(&format!(".{t}")));
        let Some((pid, k)) = serial.and_then(|r| r.split_once('-')) else {
            continue;
        };
        let digits = |x: &str| !x.is_empty() && x.bytes().all(|b| b.is_ascii_digit());
        if digits(pid) && digits(k) && pid.parse().is_ok_and(|p| !alive(p)) {
            remove(&e.path());
        }
    }
}

/// Whether process `pid` exists (a process of another user counts as alive).
fn alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    #[cfg(unix)]
    {
        let Ok(p) = libc::pid_t::try_from(pid) else {
            return true;
        };
        // SAFETY: signal 0 only checks that the process exists.
        let r = unsafe { libc::kill(p, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        true
    }
}

/// Swap the directories `a` and `b` atomically (Linux), else rename `b` aside, `a` to `b`, and
/// the old `b` to `a`.
fn exchange(a: &Path, b: &Path) -> Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::ffi::OsStrExt;
        let c = |p: &Path| std::ffi::CString::new(p.as_os_str().as_bytes()).ok();
        if let (Some(ca), Some(cb)) = (c(a), c(b)) {
            // SAFETY: two NUL-terminated paths that outlive the call.
            let r = unsafe {
                libc::renameat2(
                    libc::AT_FDCWD,
                    ca.as_ptr(),
                    libc::AT_FDCWD,
                    cb.as_ptr(),
                    libc::RENAME_EXCHANGE,
                )
            };
            if r == 0 {
                return Ok(());
            }
        }
    }
    let aside = Temp::sibling(b, "old");
    std::fs::rename(b, aside.path()).map_err(|e| Error::io(b, e))?;
    if let Err(e) = std::fs::rename(a, b) {
        let _ = std::fs::rename(aside.path(), b);
        aside.keep();
        return Err(Error::io(b, e));
    }
    let r = std::fs::rename(aside.path(), a).map_err(|e| Error::io(a, e));
    aside.keep();
    r
}
