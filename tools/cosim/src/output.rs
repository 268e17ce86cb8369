//! Result files that nothing at their path can hijack or interleave: each is written to a fresh
//! file created exclusively (`O_EXCL`, no link followed) beside its name, and renamed over the
//! name once complete, so a symbolic link planted there is replaced, never followed, and two
//! runs writing the same name leave one whole file. A FIFO, device or folder at the name is
//! refused before anything is written.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Makes `folder` if missing and checks that a result can be written in it, before a run
/// that would only find out at its end.
pub fn check_writable(folder: &Path) -> Result<()> {
    let fail = |e: std::io::Error| {
        Error::Invalid(format!(
            "cannot write results in {}: {e}; nothing was run (choose another --out)",
            fmi_import::text::path(folder)
        ))
    };
    std::fs::create_dir_all(folder).map_err(fail)?;
    tempfile::Builder::new()
        .prefix(".cosim-check.")
        .tempfile_in(folder)
        .map(drop)
        .map_err(fail)
}

/// A result file being written; [`OutputFile::commit`] gives it its name.
pub struct OutputFile {
    temp: tempfile::NamedTempFile,
    target: PathBuf,
}

/// Refuses a name whose present entry is not a regular file or a symbolic link.
fn check_target(target: &Path) -> Result<()> {
    match std::fs::symlink_metadata(target) {
        Ok(meta) if !(meta.file_type().is_file() || meta.file_type().is_symlink()) => {
            Err(Error::Invalid(format!(
                "{} is not a regular file (a folder, FIFO or device); results are written only over regular files or new names",
                fmi_import::text::path(target)
            )))
        }
        _ => Ok(()),
    }
}

impl OutputFile {
    /// Starts the file that will be `target` (its folder is made if missing).
    pub fn create(target: &Path) -> Result<OutputFile> {
        check_target(target)?;
        let folder = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        std::fs::create_dir_all(folder).map_err(|e| Error::io("create", folder, e))?;
        let name = target
            .file_name()
            .map_or("result".into(), |n| n.to_string_lossy().into_owned());
        // Named after the result, so that what a crashed run leaves is recognisable.
        let temp = tempfile::Builder::new()
            .prefix(&format!("{name}."))
            .suffix(".partial")
            .tempfile_in(folder)
            .map_err(|e| Error::io("write", target, e))?;
        Ok(OutputFile {
            temp,
            target: target.to_path_buf(),
        })
    }

    /// The file to write into.
    pub fn file(&mut self) -> &mut File {
        self.temp.as_file_mut()
    }

    /// The name it will have.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Gives the written file its name, replacing what was there (a link itself, not what it
    /// points to).
    pub fn commit(self) -> Result<()> {
        self.into_parts().1.commit()
    }

    /// Splits into the open file and the committer (for a writer on other threads).
    pub fn into_parts(self) -> (File, Committer) {
        let (file, path) = self.temp.into_parts();
        (
            file,
            Committer {
                path,
                target: self.target,
            },
        )
    }
}

/// What gives a file written through [`OutputFile::into_parts`] its name.
pub struct Committer {
    path: tempfile::TempPath,
    target: PathBuf,
}

impl Committer {
    /// As [`OutputFile::commit`].
    pub fn commit(self) -> Result<()> {
        let Committer { path, target } = self;
        check_target(&target)?;
        // A previous result is unlinked first: renaming over it would make ext4 write the new
        // file out at once (its replace-by-rename safeguard), and freeing a large file's pages
        // takes a while, so that happens on a thread of its own.
        if std::fs::symlink_metadata(&target).is_ok_and(|m| m.file_type().is_file()) {
            let previous = File::open(&target).ok();
            let _ = std::fs::remove_file(&target);
            if let Some(previous) = previous {
                std::thread::spawn(move || drop(previous));
            }
        }
        path.persist(&target)
            .map_err(|e| Error::io("write", &target, e.error))
    }
}

/// Writes `bytes` as the file `target`.
pub fn write(target: &Path, bytes: &[u8]) -> Result<()> {
    let mut out = OutputFile::create(target)?;
    out.file()
        .write_all(bytes)
        .map_err(|e| Error::io("write", target, e))?;
    out.commit()
}

/// Writes an 8-bit RGB image of `size` as the PNG file `target`.
pub fn write_png(target: &Path, size: (u32, u32), rgb: &[u8]) -> Result<()> {
    let mut out = OutputFile::create(target)?;
    let failed = |e: png::EncodingError| {
        Error::Invalid(format!("cannot write {}: {e}", fmi_import::text::path(target)))
    };
    {
        let mut encoder = png::Encoder::new(std::io::BufWriter::new(out.file()), size.0, size.1);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(failed)?;
        writer.write_image_data(rgb).map_err(failed)?;
        writer.finish().map_err(failed)?;
    }
    out.commit()
}
