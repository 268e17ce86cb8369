//! Where unpacked archives live: one folder per user under `base()` (`$TMPDIR`, or memory), one
//! subfolder per running process named after it (`run-<pid>-<start>`), so that the folders of a
//! run that was killed or crashed are recognised and removed by the next run.
#![forbid(unsafe_code)]

use std::fs;
use std::os::unix::fs::{DirBuilderExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The process's start time in clock ticks since boot (field 22 of `/proc/<pid>/stat`): with
/// the pid it names a process uniquely, even when pids are reused.
fn start_ticks(pid: &str) -> Option<String> {
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after the last `)`.
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(19).map(str::to_string)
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
fn user_folder() -> std::io::Result<PathBuf> {
    let uid = fs::metadata("/proc/self")?.uid();
    let folder = base().join(format!("teleop-fmi-{uid}"));
    match fs::DirBuilder::new().mode(0o700).create(&folder) {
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

/// Removes the run folders of processes that no longer exist.
fn sweep(parent: &Path) {
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix("run-") else {
            continue;
        };
        let Some((pid, ticks)) = rest.split_once('-') else {
            continue;
        };
        if start_ticks(pid).as_deref() != Some(ticks) {
            let _ = fs::remove_dir_all(entry.path());
        }
    }
}

/// This process's run folder (created, and stale siblings swept, on first use).
pub fn run_folder() -> std::io::Result<&'static Path> {
    static FOLDER: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    let made = FOLDER.get_or_init(|| {
        let parent = user_folder().map_err(|e| e.to_string())?;
        sweep(&parent);
        let pid = std::process::id().to_string();
        let ticks = start_ticks(&pid).unwrap_or_else(|| "0".into());
        let folder = parent.join(format!("run-{pid}-{ticks}"));
        fs::DirBuilder::new()
            .mode(0o700)
            .recursive(true)
            .create(&folder)
            .map_err(|e| e.to_string())?;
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
    fn this_process_is_recognised_and_a_dead_one_is_not() {
        let me = std::process::id().to_string();
        assert!(start_ticks(&me).is_some());
        assert_eq!(start_ticks("999999999"), None);
    }
}
