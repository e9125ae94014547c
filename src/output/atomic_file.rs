//! [`AtomicFile`]: an output written under a temporary name beside its target and renamed onto
//! it only when complete, so a failed, interrupted or killed write never leaves a partial file.
//! The target may only ever be a regular file (or not exist): a directory, a device such as
//! `/dev/null`, a FIFO or a socket is refused, before the write and again before the rename.
//! Temporary files in flight are registered so that SIGINT, SIGTERM and SIGHUP remove them
//! ([`remove_temporaries_on_signals`]).

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::error::Error;

/// Temporary files being written now (removed by the signal handler).
static IN_FLIGHT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn register(p: &Path) {
    IN_FLIGHT.lock().unwrap_or_else(|e| e.into_inner()).push(p.to_path_buf());
}

fn unregister(p: &Path) {
    IN_FLIGHT.lock().unwrap_or_else(|e| e.into_inner()).retain(|q| q != p);
}

/// Installs a handler thread that, on SIGINT, SIGTERM or SIGHUP, removes every temporary file
/// in flight and exits with 128 + the signal number (130, 143, 129), as shells report it.
/// Call once, from the binary.
pub fn remove_temporaries_on_signals() -> Result<(), Error> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])
        .map_err(|e| Error::Internal(format!("cannot install signal handlers: {e}")))?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                // Hold the lock while exiting: no new temporary can start after the sweep.
                let pending = IN_FLIGHT.lock().unwrap_or_else(|e| e.into_inner());
                for p in pending.iter() {
                    let _ = std::fs::remove_file(p);
                }
                // Never `eprintln!`: with stderr closed (a pipe whose reader exited) it panics,
                // the thread dies, and the process would ignore the signal and run on.
                use std::io::Write as _;
                let _ = writeln!(std::io::stderr(), "pyrolight: interrupted (signal {sig}); no partial output left");
                // `_exit`: no atexit handlers or static destructors (OpenVDB's, TBB's) run while
                // the render threads are still working, which could crash the exit itself.
                signal_hook::low_level::exit(128 + sig);
            }
        })
        .map_err(|e| Error::Internal(format!("cannot start the signal thread: {e}")))?;
    Ok(())
}

/// Checks that `path` can be an output: it does not exist, or it is a regular file (following
/// a symbolic link to what it names).
pub fn check_output_target(path: &Path) -> Result<(), Error> {
    let fail = |detail: String| Error::Output { path: path.display().to_string(), detail };
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() => Ok(()),
        Ok(m) => {
            let ft = m.file_type();
            let what = if ft.is_dir() {
                "a directory"
            } else {
                use std::os::unix::fs::FileTypeExt;
                if ft.is_char_device() || ft.is_block_device() {
                    "a device"
                } else if ft.is_fifo() {
                    "a FIFO"
                } else if ft.is_socket() {
                    "a socket"
                } else {
                    "not a regular file"
                }
            };
            Err(fail(format!("it is {what}; pyrolight only writes regular files")))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(fail(e.to_string())),
    }
}

/// An output being written: fill [`tmp_path`](Self::tmp_path), then [`commit`](Self::commit).
/// Dropped uncommitted, the temporary file is removed.
#[derive(Debug)]
pub struct AtomicFile {
    target: PathBuf,
    tmp: PathBuf,
    committed: bool,
}

impl AtomicFile {
    /// Prepares to write `target`: its directory must exist and the target must be a regular
    /// file or absent.
    pub fn new(target: &Path) -> Result<Self, Error> {
        let fail = |detail: String| Error::Output { path: target.display().to_string(), detail };
        let dir = target.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if !dir.is_dir() {
            return Err(fail(format!("directory {} does not exist", dir.display())));
        }
        check_output_target(target)?;
        let name = target.file_name().ok_or_else(|| fail("no file name".into()))?.to_string_lossy();
        let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
        register(&tmp);
        Ok(AtomicFile { target: target.to_path_buf(), tmp, committed: false })
    }

    /// Where to write the content.
    pub fn tmp_path(&self) -> &Path {
        &self.tmp
    }

    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Renames the complete temporary file onto the target (checked again: it must still be a
    /// regular file or absent).
    pub fn commit(mut self) -> Result<(), Error> {
        let fail = |detail: String| Error::Output { path: self.target.display().to_string(), detail };
        check_output_target(&self.target)?;
        std::fs::rename(&self.tmp, &self.target).map_err(|e| fail(e.to_string()))?;
        self.committed = true;
        unregister(&self.tmp);
        Ok(())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
            unregister(&self.tmp);
        }
    }
}

/// Writes `path` atomically: `write` fills the temporary file, which is renamed onto `path`
/// only if it succeeds (and removed otherwise).
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), Error> {
    let file = AtomicFile::new(path)?;
    write(file.tmp_path()).map_err(|detail| Error::Output { path: path.display().to_string(), detail })?;
    file.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_and_directories_are_refused() {
        let e = write_atomically(Path::new("/dev/null"), |p| std::fs::write(p, b"x").map_err(|e| e.to_string()));
        assert!(e.unwrap_err().to_string().contains("a device"));
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device(), "the device is untouched");
        let dir = std::env::temp_dir().join(format!("pyrolight-atomic-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub.exr")).unwrap();
        let e = write_atomically(&dir.join("sub.exr"), |_| Ok(())).unwrap_err().to_string();
        assert!(e.contains("a directory"), "{e}");
        // A failed write leaves nothing behind; a good one replaces the file.
        let target = dir.join("a.exr");
        assert!(write_atomically(&target, |p| {
            std::fs::write(p, b"partial").unwrap();
            Err("disk full".into())
        })
        .is_err());
        assert!(!target.exists());
        write_atomically(&target, |p| std::fs::write(p, b"ok").map_err(|e| e.to_string())).unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"ok");
        let leftovers: Vec<_> = std::fs::read_dir(&dir).unwrap().filter_map(|e| e.ok()).collect();
        assert_eq!(leftovers.len(), 2, "only sub.exr and a.exr");
        // Other tests of the crate may have writes in flight; none of this test's remain.
        assert!(!IN_FLIGHT.lock().unwrap().iter().any(|p| p.starts_with(&dir)));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
