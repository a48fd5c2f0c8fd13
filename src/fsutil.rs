//! File-system helpers for results. Results are written atomically: to a temporary file
//! beside the target, then renamed, so a
//! crash never leaves a half-written result that a later run would trust.

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// Writes `bytes` to `path` atomically (temp file in the same directory + rename).
pub fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let res = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = res {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// Removes, below `dir`, the temporary files [`write`] leaves when it is interrupted between
/// creating and renaming them (`.NAME.PID.tmp`). Call it only when no other writer is working
/// in `dir`.
pub fn remove_stale_temporaries(dir: &Path) -> Result<()> {
    remove_temporaries(dir, true)
}

fn remove_temporaries(dir: &Path, below: bool) -> Result<()> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(Error::io(dir, e)),
    };
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        let kind = entry.file_type().map_err(|e| Error::io(&path, e))?;
        if kind.is_dir() && below {
            remove_temporaries(&path, true)?;
        } else if kind.is_file() && name.starts_with('.') && name.ends_with(".tmp") {
            std::fs::remove_file(&path).map_err(|e| Error::io(&path, e))?;
        }
    }
    Ok(())
}

/// Runs `f` holding an exclusive lock on `dir/.lock` (an advisory `flock`, released when the
/// process dies), so that several processes sharing `dir`, e.g. the tasks of a Slurm array on
/// a shared filesystem, take turns at the files they all write.
pub fn locked<T>(dir: &Path, f: impl FnOnce() -> Result<T>) -> Result<T> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let path = dir.join(".lock");
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| Error::io(&path, e))?;
    file.lock().map_err(|e| {
        Error::Other(format!(
            "{}: cannot lock ({e}): the output directory needs a filesystem with file locks \
             (on Lustre, mount with -o flock), or run one process per directory",
            path.display()
        ))
    })?;
    let out = f();
    let _ = file.unlock();
    out
}

/// [`remove_stale_temporaries`] for the files directly in `dir`, not below it.
pub fn remove_stale_temporaries_here(dir: &Path) -> Result<()> {
    remove_temporaries(dir, false)
}

/// Writes `bytes` to standard output; a closed pipe (`| head`) is the reader's choice, not an
/// error.
pub fn print(bytes: &[u8]) -> Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(bytes)
        .and_then(|()| out.flush())
        .or_else(|e| {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                Ok(())
            } else {
                Err(Error::io("<stdout>", e))
            }
        })
}

/// Writes `bytes` atomically to `path`, or to standard output without one.
pub fn write_or_print(path: Option<&Path>, bytes: &[u8]) -> Result<()> {
    match path {
        Some(p) => write(p, bytes),
        None => print(bytes),
    }
}

/// Fails early, before long work, if `path` cannot be written.
pub fn check_writable(path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if let Err(e) = std::fs::create_dir_all(dir) {
        return Err(Error::io(dir, e));
    }
    let probe = dir.join(format!(".rewardbias-probe.{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(Error::Other(format!(
            "{}: cannot write there ({e}): choose another output path",
            path.display()
        ))),
    }
}

/// `-o`, for the commands that print to standard output without it (clap; written with
/// [`write_or_print`]).
#[derive(clap::Args, Clone, Debug)]
pub struct MaybeOutput {
    /// Write to this file (atomically) instead of standard output.
    #[arg(short, long)]
    pub output: Option<std::path::PathBuf>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_replaces_and_stale_temporaries_are_removed() {
        let dir = std::env::temp_dir().join(format!("rb-atomic-{}", std::process::id()));
        let sub = dir.join("runs");
        std::fs::create_dir_all(&sub).unwrap();
        write(&sub.join("a.csv"), b"one").unwrap();
        write(&sub.join("a.csv"), b"two").unwrap();
        assert_eq!(std::fs::read(sub.join("a.csv")).unwrap(), b"two");
        std::fs::write(sub.join(".a.csv.123.tmp"), b"half").unwrap();
        std::fs::write(dir.join(".summary.csv.9.tmp"), b"half").unwrap();
        remove_stale_temporaries(&dir).unwrap();
        let mut left: Vec<String> = std::fs::read_dir(&sub)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        left.sort();
        assert_eq!(left, vec!["a.csv"]);
        assert!(!dir.join(".summary.csv.9.tmp").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
