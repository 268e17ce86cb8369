//! Where unpacked archives live: one folder per user under `base()` (`$TMPDIR`, or memory), one
//! subfolder per running process (`run-<pid>-<start>`), so that the folders of a run that was
//! killed or crashed are recognised and removed by the next run. A run holds an exclusive lock
//! on the file [`LOCK`] in its folder for as long as it lives, and a folder is judged dead only
//! when that lock can be taken: evidence that holds across PID namespaces (containers sharing
//! `/tmp`) and hosts sharing a scratch folder, where a process id means nothing. On Windows the
//! base is the user's own temp folder (private by its access rights) and the lock is the file's.
#![forbid(unsafe_code)]

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

#[cfg(unix)]
use unix::{private, try_lock, user_folder};
#[cfg(windows)]
use windows::{private, try_lock, user_folder};

/// The process's start time in clock ticks since boot (field 22 of `/proc/<pid>/stat`): with
/// the pid it names a process uniquely, even when pids are reused. (Windows: none; the lock
/// alone tells a live run.)
fn start_ticks(pid: &str) -> Option<String> {
    if cfg!(windows) {
        return None;
    }
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after the last `)`.
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(19).map(str::to_string)
}

/// Unix: a folder per user id, in memory when there is room, made mode 0700, and `flock`.
#[cfg(unix)]
mod unix {
    use std::fs;
    use std::os::unix::fs::{DirBuilderExt, MetadataExt};
    use std::path::PathBuf;

    /// Makes the folders `builder` creates readable by their owner only.
    pub(super) fn private(builder: &mut fs::DirBuilder) -> &mut fs::DirBuilder {
        builder.mode(0o700)
    }

    /// The memory file system a machine usually has.
    const SHM: &str = "/dev/shm";

    /// The free space [`SHM`] needs to be used: unpacked FMUs are rarely larger than a few hundred
    /// megabytes, and a small one (Docker gives 64 MB) is better left alone.
    const SHM_MIN_FREE: u64 = 1 << 30;

    /// Where the per-user folder goes: `$TMPDIR` when it is set; otherwise [`SHM`] if it is
    /// writable, allows executables and has room ([`SHM_MIN_FREE`]), since writing the binaries
    /// there and removing them costs far less than on a disk (ext4 mounted with `discard` even
    /// waits for the device as the files are removed); otherwise the system's temp folder.
    fn base() -> PathBuf {
        use rustix::fs::StatVfsMountFlags as Flags;
        if std::env::var_os("TMPDIR").is_none()
            && let Ok(shm) = rustix::fs::statvfs(SHM)
            && !shm.f_flag.intersects(Flags::NOEXEC | Flags::RDONLY)
            && shm.f_bavail.saturating_mul(shm.f_frsize) >= SHM_MIN_FREE
        {
            return PathBuf::from(SHM);
        }
        std::env::temp_dir()
    }

    /// The per-user parent folder: created private, refused if another user owns it.
    pub(super) fn user_folder() -> std::io::Result<PathBuf> {
        let uid = fs::metadata("/proc/self")?.uid();
        let folder = base().join(format!("teleop-fmi-{uid}"));
        match private(&mut fs::DirBuilder::new()).create(&folder) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(e),
        }
        let owner = fs::symlink_metadata(&folder)?;
        if !owner.is_dir() || owner.uid() != uid {
            return Err(std::io::Error::other(format!(
                "{} is not a folder of this user",
                folder.display()
            )));
        }
        Ok(folder)
    }

    /// Takes the exclusive lock on `file` if nobody holds it.
    pub(super) fn try_lock(file: &fs::File) -> bool {
        rustix::fs::flock(file, rustix::fs::FlockOperation::NonBlockingLockExclusive).is_ok()
    }
}

/// Windows: the user's temp folder is already theirs alone; the lock is `LockFileEx`'s.
#[cfg(windows)]
mod windows {
    use std::fs;
    use std::path::PathBuf;

    /// The folders inherit the access rights of the user's temp folder.
    pub(super) fn private(builder: &mut fs::DirBuilder) -> &mut fs::DirBuilder {
        builder
    }

    /// The user's temp folder.
    fn base() -> PathBuf {
        std::env::temp_dir()
    }

    /// The parent folder of the runs, in the user's temp folder.
    pub(super) fn user_folder() -> std::io::Result<PathBuf> {
        let folder = base().join("teleop-fmi");
        fs::create_dir_all(&folder)?;
        Ok(folder)
    }

    /// Takes the exclusive lock on `file` if nobody holds it.
    pub(super) fn try_lock(file: &fs::File) -> bool {
        file.try_lock().is_ok()
    }
}

/// The file in a run folder whose lock its process holds.
const LOCK: &str = ".alive";

/// A run folder without its lock file is left this long (it may be one being made).
const UNLOCKED_GRACE: std::time::Duration = std::time::Duration::from_secs(3600);

/// Whether a folder without its lock file is old enough to be a dead run's, not one being made.
fn long_unlocked(folder: &Path) -> bool {
    fs::symlink_metadata(folder)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .is_some_and(|age| age > UNLOCKED_GRACE)
}

/// Removes the run folders of processes that no longer exist: those whose lock can be taken
/// (it is held while what the folder holds is removed), and old ones without a lock file.
fn sweep(parent: &Path) {
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        if !entry.file_name().to_string_lossy().starts_with("run-") {
            continue;
        }
        let folder = entry.path();
        let dead = match fs::File::open(folder.join(LOCK)) {
            Ok(lock) => try_lock(&lock).then_some(Some(lock)),
            Err(_) => long_unlocked(&folder).then_some(None),
        };
        if let Some(held) = dead {
            // The lock file goes last, once closed: on Windows an open file keeps its folder.
            for inside in fs::read_dir(&folder).into_iter().flatten().flatten() {
                if inside.file_name() != LOCK {
                    let path = inside.path();
                    let _ = fs::remove_dir_all(&path).or_else(|_| fs::remove_file(&path));
                }
            }
            drop(held);
            let _ = fs::remove_dir_all(&folder);
        }
    }
}

/// The run folder's lock file, held open until the process ends (the kernel releases it however
/// it ends) or its folder is removed.
static ALIVE: Mutex<Option<fs::File>> = Mutex::new(None);

/// This process's run folder (created, and stale siblings swept, on first use).
pub fn run_folder() -> std::io::Result<&'static Path> {
    static FOLDER: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    let made = FOLDER.get_or_init(|| {
        let parent = user_folder().map_err(|e| e.to_string())?;
        sweep(&parent);
        let pid = std::process::id().to_string();
        // Without a start time (Windows), the time now tells this run from an earlier one
        // that had the same process id.
        let ticks = start_ticks(&pid).unwrap_or_else(|| {
            let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH);
            now.map_or(0, |t| t.as_nanos()).to_string()
        });
        let folder = parent.join(format!("run-{pid}-{ticks}"));
        private(&mut fs::DirBuilder::new())
            .recursive(true)
            .create(&folder)
            .map_err(|e| e.to_string())?;
        let lock = fs::File::create(folder.join(LOCK)).map_err(|e| e.to_string())?;
        if !try_lock(&lock) {
            return Err(format!("{} is locked by another run", folder.display()));
        }
        *ALIVE.lock().unwrap_or_else(|e| e.into_inner()) = Some(lock);
        Ok(folder)
    });
    made.as_deref().map_err(|e| std::io::Error::other(e.clone()))
}

/// A new private folder inside the run folder, removed when dropped.
pub fn folder(prefix: &str) -> std::io::Result<tempfile::TempDir> {
    tempfile::Builder::new().prefix(prefix).tempdir_in(run_folder()?)
}

/// Removes this process's run folder and everything in it (call once, at exit).
pub fn remove_run_folder() {
    if let Ok(folder) = run_folder() {
        // Closed first: on Windows a file still open keeps its folder from being removed.
        drop(ALIVE.lock().unwrap_or_else(|e| e.into_inner()).take());
        let _ = fs::remove_dir_all(folder);
        // The per-user folder goes too once no other run uses it (this fails while one does).
        if let Some(parent) = folder.parent() {
            let _ = fs::remove_dir(parent);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_is_dead_only_when_its_lock_can_be_taken() {
        let me = std::process::id().to_string();
        assert_eq!(start_ticks(&me).is_some(), cfg!(unix));
        let root = tempfile::tempdir().unwrap();
        let (held, free, bare) = (
            root.path().join("run-1-1"),
            root.path().join("run-2-2"),
            root.path().join("run-3-3"),
        );
        for folder in [&held, &free, &bare] {
            fs::create_dir(folder).unwrap();
        }
        let lock = fs::File::create(held.join(LOCK)).unwrap();
        assert!(try_lock(&lock));
        drop(fs::File::create(free.join(LOCK)).unwrap());
        sweep(root.path());
        assert!(
            held.exists(),
            "a run whose lock is held lives, whatever its pid says"
        );
        assert!(!free.exists(), "a run whose lock nobody holds is gone");
        assert!(
            bare.exists(),
            "a new folder without its lock file yet is left alone"
        );
    }
}
