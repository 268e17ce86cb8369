//! Safe extraction of `.fmu` and `.ssp` archives: nothing lands outside the target folder, and
//! neither a zip bomb nor a lying header can exhaust the disk.
#![forbid(unsafe_code)]

use std::collections::BTreeMap;
use std::fs;
use std::io::{self, Cursor, Read, Seek, SeekFrom};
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
    /// When unpacking an FMU: the platform folders of `binaries/` to write (`linux64`, FMI
    /// 3.0's `x86_64-linux`); the other platforms' binaries are left in the archive, unread.
    pub binaries_for: Option<&'static [&'static str]>,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_entries: 10_000,
            max_total_bytes: 2 << 30,
            max_ratio: 200,
            max_text_bytes: 256 << 20,
            binaries_for: None,
        }
    }
}

fn refuse(archive: &str, message: String) -> Error {
    Error::new(ErrorKind::Archive, format!("{archive}: {message}"))
}

fn lying(archive: &str, name: &str) -> Error {
    refuse(
        archive,
        format!("entry `{name}` unpacks to a size other than it declares; refused"),
    )
}

/// Reads a whole text file of at most `limit` bytes (a device or a huge file is refused, not read).
pub fn read_limited(path: &Path, limit: u64) -> io::Result<String> {
    // Opened without blocking (a FIFO or device in its place cannot hang the run), then
    // checked as it is open, never before.
    let mut options = fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut options, rustix::fs::OFlags::NONBLOCK.bits() as i32);
    let file = options.open(path)?;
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
fn check_declared<R: Read + Seek>(archive: &str, zip: &mut zip::ZipArchive<R>, limits: Limits) -> Result<()> {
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
    extract_keeping(archive, target, limits, None).map(drop)
}

/// Which entries [`extract_keeping`] holds back instead of writing them.
#[derive(Debug, Clone, Copy)]
pub struct Keep {
    /// Names ending so (`.fmu`: the FMUs inside an SSP, unpacked in turn, need no file).
    pub suffix: &'static str,
    /// At most this many bytes of deflated entries are held in memory, all together; the
    /// rest are written (stored entries stay in the archive, whatever their size).
    pub max_bytes: u64,
}

/// An entry [`extract_keeping`] held back instead of writing it.
#[derive(Debug)]
pub enum Held {
    /// Its bytes (a deflated entry, inflated).
    Bytes(Vec<u8>),
    /// A stored entry: where its bytes lie in the archive (see [`Kept::archive`]).
    Stored {
        /// The offset of its first byte.
        start: u64,
        /// Its length.
        len: u64,
    },
}

/// The entries [`extract_keeping`] held back, by their path inside the archive, and the
/// archive, kept open for the stored ones.
#[derive(Debug)]
pub struct Kept {
    /// The archive file.
    pub archive: fs::File,
    /// The entries held back.
    pub entries: BTreeMap<PathBuf, Held>,
    /// The bytes written out (or held in memory), all entries together.
    pub unpacked_bytes: u64,
}

/// [`extract`], holding back the entries that `keep` names instead of writing them: a stored
/// one stays where it is in the archive (nothing is copied), a deflated one is inflated into
/// memory.
pub fn extract_keeping(archive: &Path, target: &Path, limits: Limits, keep: Option<Keep>) -> Result<Kept> {
    let shown = crate::text::path(archive);
    let file = fs::File::open(archive).map_err(|e| refuse(&shown, format!("cannot open: {e}")))?;
    let (entries, unpacked_bytes) = unpack(&file, &shown, target, limits, keep, true)?;
    Ok(Kept {
        archive: file,
        entries,
        unpacked_bytes,
    })
}

/// [`extract`] of an archive held in memory (an FMU kept from an SSP); `shown` names it.
pub fn extract_bytes(bytes: &[u8], shown: &str, target: &Path, limits: Limits) -> Result<()> {
    unpack(Cursor::new(bytes), shown, target, limits, None, false).map(drop)
}

/// [`extract`] of an archive stored as `len` bytes from `start` in `file` (an FMU stored in an
/// SSP); `shown` names it.
pub fn extract_part(
    file: &fs::File,
    start: u64,
    len: u64,
    shown: &str,
    target: &Path,
    limits: Limits,
) -> Result<()> {
    let window = Window {
        file,
        start,
        len,
        at: 0,
    };
    unpack(window, shown, target, limits, None, false).map(drop)
}

/// A stretch of a file read as a file of its own, by positioned reads: windows on one file
/// (unpacked on several threads) share no position.
struct Window<'a> {
    file: &'a fs::File,
    start: u64,
    len: u64,
    at: u64,
}

impl Read for Window<'_> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let left = self.len.saturating_sub(self.at);
        let n = (buf.len() as u64).min(left) as usize;
        if n == 0 {
            return Ok(0);
        }
        let offset = self
            .start
            .checked_add(self.at)
            .ok_or_else(|| io::Error::other("offset beyond the file"))?;
        #[cfg(unix)]
        let got = std::os::unix::fs::FileExt::read_at(self.file, &mut buf[..n], offset)?;
        // Windows' positioned read also moves the file's cursor, which no window reads from.
        #[cfg(windows)]
        let got = std::os::windows::fs::FileExt::seek_read(self.file, &mut buf[..n], offset)?;
        self.at += got as u64;
        Ok(got)
    }
}

impl Seek for Window<'_> {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        let at = match to {
            SeekFrom::Start(at) => Some(at),
            SeekFrom::End(by) => self.len.checked_add_signed(by),
            SeekFrom::Current(by) => self.at.checked_add_signed(by),
        };
        self.at = at.ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "seek before the start"))?;
        Ok(self.at)
    }
}

/// The archive opened, its number of entries and their declared sizes checked.
fn open_checked<R: Read + Seek>(reader: R, archive: &str, limits: Limits) -> Result<zip::ZipArchive<R>> {
    let mut zip = zip::ZipArchive::new(reader).map_err(|e| {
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
    Ok(zip)
}

/// What a failed copy of entry `name` means: no room where it is unpacked, or a corrupt entry.
fn corrupt(archive: &str, name: &str, e: io::Error) -> Error {
    if matches!(
        e.kind(),
        io::ErrorKind::StorageFull | io::ErrorKind::QuotaExceeded
    ) {
        return refuse(
            archive,
            format!(
                "entry `{name}` cannot be unpacked: no space left where FMUs are unpacked ({e}); set TMPDIR to a folder with room"
            ),
        );
    }
    refuse(archive, format!("entry `{name}` is corrupt ({e})"))
}

/// Entry `name` held in memory: exactly its declared size, a lying header is an error. (Read
/// in one go: `read_to_end` through `Take` zeroes the rest of its buffer at every read.)
fn hold(limited: &mut impl Read, declared: u64, archive: &str, name: &str) -> Result<Vec<u8>> {
    let mut bytes = vec![0; declared as usize];
    let read = limited
        .read_exact(&mut bytes)
        .and_then(|()| limited.read(&mut [0]));
    match read {
        Ok(0) => Ok(bytes),
        Ok(_) => Err(lying(archive, name)),
        Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => Err(lying(archive, name)),
        Err(e) => Err(corrupt(archive, name, e)),
    }
}

/// Entry `name` written to `destination` (its folders made first); the bytes written.
fn write_out(limited: &mut impl Read, destination: &Path, archive: &str, name: &str) -> Result<u64> {
    if let Some(parent) = destination.parent() {
        fs::create_dir_all(parent)
            .map_err(|e| refuse(archive, format!("cannot create a folder for `{name}`: {e}")))?;
    }
    let mut out =
        fs::File::create(destination).map_err(|e| refuse(archive, format!("cannot write `{name}`: {e}")))?;
    io::copy(limited, &mut out).map_err(|e| corrupt(archive, name, e))
}

/// `in_place`: the reader is the archive file itself, so a stored entry can stay where it is.
fn unpack<R: Read + Seek>(
    reader: R,
    archive: &str,
    target: &Path,
    limits: Limits,
    keep: Option<Keep>,
    in_place: bool,
) -> Result<(BTreeMap<PathBuf, Held>, u64)> {
    let (mut kept, mut held) = (BTreeMap::new(), 0);
    let mut zip = open_checked(reader, archive, limits)?;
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
        if let Some(platforms) = limits.binaries_for
            && let Some(rest) = raw.strip_prefix("binaries/")
            && !platforms
                .iter()
                .any(|p| rest.strip_prefix(p).is_some_and(|r| r.starts_with('/')))
        {
            // Its folder is made (empty), so that messages can say which platforms it has.
            if let Some(other) = relative.iter().nth(1).filter(|_| relative.iter().count() > 2) {
                fs::create_dir_all(target.join("binaries").join(other))
                    .map_err(|e| refuse(archive, format!("cannot create `{name}`: {e}")))?;
            }
            continue;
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
        let budget = (limits.max_total_bytes - total).min(packed.saturating_mul(limits.max_ratio));
        let stored = entry.compression() == zip::CompressionMethod::Stored;
        let (data_start, compressed) = (entry.data_start(), entry.compressed_size());
        // The header may lie: count the bytes actually inflated.
        let mut limited = (&mut entry).take(budget + 1);
        let written = match keep {
            Some(keep) if raw.ends_with(keep.suffix) && in_place && stored => {
                // Its own entries' sizes and checksums are checked when it is unpacked in turn.
                let start = data_start
                    .ok_or_else(|| refuse(archive, format!("entry `{name}` has no data offset")))?;
                if declared != compressed {
                    return Err(lying(archive, &name));
                }
                kept.insert(relative, Held::Stored { start, len: declared });
                declared
            }
            Some(keep) if raw.ends_with(keep.suffix) && declared <= keep.max_bytes - held => {
                let bytes = hold(&mut limited, declared, archive, &name)?;
                held += declared;
                kept.insert(relative, Held::Bytes(bytes));
                declared
            }
            _ => write_out(&mut limited, &destination, archive, &name)?,
        };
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
    Ok((kept, total))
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

    /// A zip of `entries` (name, bytes), stored or deflated.
    fn zip_of(entries: &[(&str, &[u8])], deflated: bool) -> Vec<u8> {
        use std::io::Write;
        let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
        let method = if deflated {
            zip::CompressionMethod::Deflated
        } else {
            zip::CompressionMethod::Stored
        };
        let options = zip::write::SimpleFileOptions::default().compression_method(method);
        for (name, bytes) in entries {
            zip.start_file(*name, options).unwrap();
            zip.write_all(bytes).unwrap();
        }
        zip.finish().unwrap().into_inner()
    }

    #[test]
    fn kept_entries_stay_in_memory_up_to_the_budget_and_the_rest_is_written() {
        let folder = tempfile::tempdir().unwrap();
        let archive = folder.path().join("s.ssp");
        let (a, b) = (vec![1u8; 3000], vec![2u8; 3000]);
        let entries: [(&str, &[u8]); 3] = [
            ("resources/a.fmu", &a),
            ("resources/b.fmu", &b),
            ("x.ssd", b"<x/>"),
        ];
        fs::write(&archive, zip_of(&entries, true)).unwrap();
        let target = folder.path().join("out");
        fs::create_dir(&target).unwrap();
        let keep = Keep {
            suffix: ".fmu",
            max_bytes: 4000,
        };
        let kept = extract_keeping(&archive, &target, Limits::default(), Some(keep)).unwrap();
        // The first fits the budget and is held; the second would exceed it and is written.
        assert_eq!(
            kept.entries.keys().collect::<Vec<_>>(),
            [Path::new("resources/a.fmu")]
        );
        assert!(matches!(&kept.entries[Path::new("resources/a.fmu")], Held::Bytes(bytes) if *bytes == a));
        assert!(!target.join("resources/a.fmu").exists());
        assert_eq!(fs::read(target.join("resources/b.fmu")).unwrap(), b);
        assert_eq!(fs::read(target.join("x.ssd")).unwrap(), b"<x/>");
    }

    #[test]
    fn an_archive_in_memory_unpacks_as_from_a_file_and_is_named_in_refusals() {
        let folder = tempfile::tempdir().unwrap();
        let entries: [(&str, &[u8]); 1] = [("modelDescription.xml", b"<fmiModelDescription/>")];
        extract_bytes(
            &zip_of(&entries, false),
            "a.ssp!/b.fmu",
            folder.path(),
            Limits::default(),
        )
        .unwrap();
        assert!(folder.path().join("modelDescription.xml").is_file());
        let hostile: [(&str, &[u8]); 1] = [("../escape", b"x")];
        let error = extract_bytes(
            &zip_of(&hostile, false),
            "a.ssp!/b.fmu",
            folder.path(),
            Limits::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(error.contains("a.ssp!/b.fmu") && error.contains(".."), "{error}");
        assert!(!folder.path().join("../escape").exists());
    }

    #[test]
    fn only_this_platforms_binaries_are_written_the_others_leave_an_empty_folder() {
        let folder = tempfile::tempdir().unwrap();
        let entries: [(&str, &[u8]); 3] = [
            ("modelDescription.xml", b"<m/>"),
            ("binaries/linux64/x.so", &[7u8; 500]),
            ("binaries/win64/x.dll", &[9u8; 500]),
        ];
        let archive = folder.path().join("x.fmu");
        fs::write(&archive, zip_of(&entries, true)).unwrap();
        let target = folder.path().join("x");
        let limits = Limits {
            binaries_for: Some(&["linux64"]),
            ..Limits::default()
        };
        extract(&archive, &target, limits).unwrap();
        assert_eq!(
            fs::read(target.join("binaries/linux64/x.so")).unwrap(),
            [7u8; 500]
        );
        assert!(target.join("binaries/win64").is_dir() && !target.join("binaries/win64/x.dll").exists());
    }

    #[test]
    fn a_stored_archive_inside_an_archive_is_unpacked_where_it_lies() {
        let folder = tempfile::tempdir().unwrap();
        let inner: [(&str, &[u8]); 2] = [
            ("modelDescription.xml", b"<m/>"),
            ("binaries/linux64/x.so", &[7u8; 5000]),
        ];
        let fmu = zip_of(&inner, false);
        let outer: [(&str, &[u8]); 2] = [("SystemStructure.ssd", b"<s/>"), ("resources/x.fmu", &fmu)];
        let archive = folder.path().join("s.ssp");
        fs::write(&archive, zip_of(&outer, false)).unwrap();
        let (target, unpacked) = (folder.path().join("ssp"), folder.path().join("fmu"));
        fs::create_dir(&target).unwrap();
        fs::create_dir(&unpacked).unwrap();
        let keep = Keep {
            suffix: ".fmu",
            max_bytes: 0,
        };
        let kept = extract_keeping(&archive, &target, Limits::default(), Some(keep)).unwrap();
        assert!(!target.join("resources/x.fmu").exists());
        let Held::Stored { start, len } = kept.entries[Path::new("resources/x.fmu")] else {
            panic!("a stored entry is held where it lies");
        };
        assert_eq!(len, fmu.len() as u64);
        extract_part(
            &kept.archive,
            start,
            len,
            "s.ssp!/x.fmu",
            &unpacked,
            Limits::default(),
        )
        .unwrap();
        assert_eq!(
            fs::read(unpacked.join("binaries/linux64/x.so")).unwrap(),
            [7u8; 5000]
        );
        // A window that is not an archive is refused in words, naming it.
        let error = extract_part(
            &kept.archive,
            start + 1,
            len - 1,
            "s.ssp!/x.fmu",
            &unpacked,
            Limits::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(error.contains("s.ssp!/x.fmu"), "{error}");
    }
}
