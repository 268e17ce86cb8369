//! Safe extraction of `.fmu` and `.ssp` archives: nothing lands outside the target folder, and
//! neither a zip bomb nor a lying header can exhaust the disk.

use std::fs;
use std::io::{self, Read};
use std::path::{Component, Path, PathBuf};

use crate::error::{Error, ErrorKind, Result};

/// Bounds on what an archive may unpack to.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Most entries.
    pub max_entries: usize,
    /// Most bytes unpacked, all entries together.
    pub max_total_bytes: u64,
    /// Largest unpacked/packed ratio of one entry (binaries pack about 3:1, XML about 10:1).
    pub max_ratio: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_entries: 10_000,
            max_total_bytes: 2 << 30,
            max_ratio: 200,
        }
    }
}

fn refuse(archive: &Path, message: String) -> Error {
    Error::new(ErrorKind::Archive, format!("{}: {message}", archive.display()))
}

/// The relative path an entry may be written to, or why it may not.
fn safe_relative_path(name: &str) -> std::result::Result<PathBuf, &'static str> {
    if name.starts_with('/') || name.starts_with('\\') || name.get(1..2) == Some(":") {
        return Err("is an absolute path");
    }
    if name.contains('\\') {
        return Err("contains a backslash");
    }
    let mut path = PathBuf::new();
    for component in Path::new(name).components() {
        match component {
            Component::Normal(part) => path.push(part),
            Component::CurDir => {}
            Component::ParentDir => return Err("contains a `..` component"),
            Component::RootDir | Component::Prefix(_) => return Err("is an absolute path"),
        }
    }
    Ok(path)
}

/// Unpacks `archive` into `target` (which must exist), refusing absolute paths, `..`
/// components, symbolic links and anything beyond `limits`; each refusal names the entry.
pub fn extract(archive: &Path, target: &Path, limits: Limits) -> Result<()> {
    let file = fs::File::open(archive).map_err(|e| refuse(archive, format!("cannot open: {e}")))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| {
        refuse(
            archive,
            format!("is not a readable zip archive ({e}); is it truncated?"),
        )
    })?;
    if zip.len() > limits.max_entries {
        return Err(refuse(
            archive,
            format!(
                "has {} entries, more than the limit of {}",
                zip.len(),
                limits.max_entries
            ),
        ));
    }
    let mut total: u64 = 0;
    for index in 0..zip.len() {
        let mut entry = zip
            .by_index(index)
            .map_err(|e| refuse(archive, format!("entry #{index} cannot be read ({e})")))?;
        let name = entry
            .name()
            .map_err(|e| refuse(archive, format!("entry #{index} has an unreadable name ({e})")))?
            .into_owned();
        let relative = safe_relative_path(&name)
            .map_err(|why| refuse(archive, format!("entry `{name}` {why}; refused")))?;
        if entry.is_symlink() {
            return Err(refuse(
                archive,
                format!("entry `{name}` is a symbolic link; refused"),
            ));
        }
        let destination = target.join(&relative);
        if entry.is_dir() {
            fs::create_dir_all(&destination)
                .map_err(|e| refuse(archive, format!("cannot create `{name}`: {e}")))?;
            continue;
        }
        let packed = entry.compressed_size().max(1);
        let declared = entry.size();
        if declared / packed > limits.max_ratio {
            return Err(refuse(
                archive,
                format!(
                    "entry `{name}` would expand {}-fold (limit {}): a zip bomb?",
                    declared / packed,
                    limits.max_ratio
                ),
            ));
        }
        if let Some(parent) = destination.parent() {
            fs::create_dir_all(parent)
                .map_err(|e| refuse(archive, format!("cannot create a folder for `{name}`: {e}")))?;
        }
        let budget = (limits.max_total_bytes - total).min(packed.saturating_mul(limits.max_ratio));
        let mut out = fs::File::create(&destination)
            .map_err(|e| refuse(archive, format!("cannot write `{name}`: {e}")))?;
        // The header may lie: count the bytes actually inflated.
        let written = io::copy(&mut (&mut entry).take(budget + 1), &mut out)
            .map_err(|e| refuse(archive, format!("entry `{name}` is corrupt ({e})")))?;
        if written > budget {
            return Err(refuse(
                archive,
                format!(
                    "entry `{name}` unpacks to more than allowed ({budget} bytes left of the {} byte limit, ratio limit {})",
                    limits.max_total_bytes, limits.max_ratio
                ),
            ));
        }
        total += written;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unsafe_names_are_refused() {
        assert!(safe_relative_path("../../x").is_err());
        assert!(safe_relative_path("a/../../x").is_err());
        assert!(safe_relative_path("/etc/passwd").is_err());
        assert!(safe_relative_path("C:/x").is_err());
        assert!(safe_relative_path("a\\..\\x").is_err());
        assert_eq!(
            safe_relative_path("./binaries/linux64/a.so").unwrap(),
            PathBuf::from("binaries/linux64/a.so")
        );
    }
}
