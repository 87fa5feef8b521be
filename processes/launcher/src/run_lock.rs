//! One run per run id: the launcher holds an exclusive `flock` on
//! `<temp dir>/stance-runs/<run-id>.lock` for the whole run, so a second `stance run` with
//! the same id fails at once (exit 1) naming the running one, instead of joining its shared
//! memory and merging the two runs. The kernel drops the lock when the launcher exits,
//! however it exits, so a killed run leaves no stale lock (only its file, which the next
//! run of that id takes over); a run that ends normally removes its file. A lock taken on
//! a file another launcher removed in the meantime is retried on the new file (the inode
//! is compared), so two runs can never both hold one id. Written by hand: a dozen lines
//! over `flock(2)`, which the chosen dependencies already reach through `libc`.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// The held lock (released on drop, or when the process ends).
#[derive(Debug)]
pub struct RunLock {
    _file: File,
    path: PathBuf,
}

impl RunLock {
    /// The directory the locks live in.
    pub fn dir() -> PathBuf {
        std::env::temp_dir().join("stance-runs")
    }

    /// Takes the lock of `run_id`, writing who holds it (`pid`, config) into the file; fails
    /// naming the holder when another live process has it.
    pub fn acquire(run_id: &str, config: &Path) -> anyhow::Result<Self> {
        let dir = Self::dir();
        std::fs::create_dir_all(&dir)
            .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
        let path = dir.join(format!("{run_id}.lock"));
        for _ in 0..8 {
            let file = Self::try_once(run_id, &path)?;
            let same = match (file.metadata(), std::fs::metadata(&path)) {
                (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
                _ => false,
            };
            if same {
                return Self::claim(file, path, config);
            }
        }
        anyhow::bail!(
            "run id {run_id:?}: the lock {} kept changing under this launcher",
            path.display()
        )
    }

    /// The run ids whose lock a live launcher holds now, sorted (a file nobody holds is a
    /// killed run's leftover and is not listed).
    pub fn running() -> Vec<String> {
        let Ok(entries) = std::fs::read_dir(Self::dir()) else {
            return Vec::new();
        };
        let mut ids: Vec<String> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let name = e.file_name().into_string().ok()?;
                let id = name.strip_suffix(".lock")?.to_owned();
                let file = File::open(e.path()).ok()?;
                // SAFETY: flock on a descriptor this closure owns; no memory is passed.
                let free =
                    unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_SH | libc::LOCK_NB) } == 0;
                (!free).then_some(id)
            })
            .collect();
        ids.sort();
        ids
    }

    fn try_once(run_id: &str, path: &Path) -> anyhow::Result<File> {
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(|e| anyhow::anyhow!("cannot open the run lock {}: {e}", path.display()))?;
        // SAFETY: flock on a descriptor this function owns; no memory is passed.
        let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        if r != 0 {
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            let holder = holder.trim();
            anyhow::bail!(
                "run id {run_id:?} is in use by another stance run ({}): choose another --run-id, or stop that run first (lock {})",
                if holder.is_empty() {
                    "holder unknown"
                } else {
                    holder
                },
                path.display()
            );
        }
        Ok(file)
    }

    fn claim(mut file: File, path: PathBuf, config: &Path) -> anyhow::Result<Self> {
        file.set_len(0)?;
        file.rewind()?;
        write!(
            file,
            "launcher pid {}, config {}",
            std::process::id(),
            config.display()
        )?;
        file.flush()?;
        Ok(Self { _file: file, path })
    }
}

impl Drop for RunLock {
    /// Removes the file while still holding the lock (a launcher that opened it meanwhile
    /// sees the inode change and retries on a new file).
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}
