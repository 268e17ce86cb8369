//! Safe extraction of `.fmu` and `.ssp` archives: nothing lands outside the target folder, and
//! neither a zip bomb nor a lying header can exhaust the disk.
#![forbid(unsafe_code)]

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
    /// Largest text file read whole (modelDescription.xml, SystemStructure.ssd, .ssv).
    pub max_text_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_entries: 10_000,
            max_total_bytes: 2 << 30,
            max_ratio: 200,
            max_text_bytes: 256 << 20,
        }
    }
}

fn refuse(archive: &Path, message: String) -> Error {
    Error::new(
        ErrorKind::Archive,
        format!("{}: {message}", crate::text::path(archive)),
    )
}

/// Reads a whole text file of at most `limit` bytes (a device or a huge file is refused, not read).
pub fn read_limited(path: &Path, limit: u64) -> io::Result<String> {
    let file = fs::File::open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(io::Error::other("not a regular file"));
    }
    if meta.len() > limit {
        return Err(io::Error::other(format!(
            "{} bytes, more than the limit of {limit}",
            meta.len()
        )));
    }
    let mut text = String::new();
    file.take(limit + 1).read_to_string(&mut text)?;
    if text.len() as u64 > limit {
        return Err(io::Error::other(format!("more than the limit of {limit} bytes")));
    }
    Ok(text)
}

/// Refuses an archive whose entries declare more than the limits allow, before anything is written.
fn check_declared(archive: &Path, zip: &mut zip::ZipArchive<fs::File>, limits: Limits) -> Result<()> {
    let mut declared_total: u64 = 0;
    for index in 0..zip.len() {
        let entry = zip
            .by_index_raw(index)
            .map_err(|e| refuse(archive, format!("entry #{index} cannot be read ({e})")))?;
        let (packed, declared) = (entry.compressed_size().max(1), entry.size());
        if declared / packed > limits.max_ratio {
            return Err(refuse(
                archive,
                format!(
                    "entry `{}` would expand {}-fold (limit {}): a zip bomb?",
                    entry.name().map(|n| crate::text::cap(&n)).unwrap_or_default(),
                    declared / packed,
                    limits.max_ratio
                ),
            ));
        }
        declared_total = declared_total.saturating_add(declared);
    }
    if declared_total > limits.max_total_bytes {
        return Err(refuse(
            archive,
            format!(
                "declares {declared_total} bytes unpacked, more than the limit of {}; nothing was unpacked",
                limits.max_total_bytes
            ),
        ));
    }
    Ok(())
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
    check_declared(archive, &mut zip, limits)?;
    let mut total: u64 = 0;
    for index in 0..zip.len() {
        let mut entry = zip
            .by_index(index)
            .map_err(|e| refuse(archive, format!("entry #{index} cannot be read ({e})")))?;
        let raw = entry
            .name()
            .map_err(|e| refuse(archive, format!("entry #{index} has an unreadable name ({e})")))?
            .into_owned();
        let name = crate::text::cap(&raw);
        let relative = safe_relative_path(&raw)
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
