//! An FMI 2.0 Co-Simulation importer that no FMU can crash: archives are unpacked safely,
//! modelDescription.xml is checked against the standard, every function is resolved up front,
//! and every status comes back as a `Result`.

pub mod archive;
mod error;
mod instance;
mod library;

use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use archive::Limits;
pub use error::{Error, ErrorKind, Result};
pub use instance::{FmuState, Instance, LogRecord, LogSink, Status};
pub use library::{PythonPreload, preload_libpython};
pub use model_description::{self as description, ModelDescription};

use instance::Instantiation;
use library::Loaded;

/// How to open an FMU.
#[derive(Clone)]
pub struct Options {
    /// Bounds on unpacking.
    pub limits: Limits,
    /// Whether to make libpython global first.
    pub python: PythonPreload,
    /// Where the FMU's log messages go.
    pub sink: LogSink,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            limits: Limits::default(),
            python: PythonPreload::default(),
            sink: Arc::new(|r: &LogRecord| {
                let status = r.status.map_or("?".to_string(), |s| format!("{s:?}"));
                eprintln!("[{}] {status} {}: {}", r.instance, r.category, r.message);
            }),
        }
    }
}

/// An opened FMU: its description and its loaded library.
pub struct Fmu {
    description: ModelDescription,
    root: PathBuf,
    loaded: Arc<Loaded>,
    sink: LogSink,
}

/// `path` as a `file:` URI, percent-encoding what a URI may not hold.
fn file_uri(path: &Path) -> String {
    let mut uri = String::from("file://");
    for byte in path.to_string_lossy().bytes() {
        if byte.is_ascii_alphanumeric() || b"/-._~".contains(&byte) {
            uri.push(byte as char);
        } else {
            uri.push_str(&format!("%{byte:02X}"));
        }
    }
    uri
}

fn static_text(text: *const std::ffi::c_char) -> String {
    if text.is_null() {
        return String::new();
    }
    // SAFETY: a non-NULL string from the FMU is NUL-terminated and static.
    unsafe { std::ffi::CStr::from_ptr(text) }
        .to_string_lossy()
        .into_owned()
}

impl Fmu {
    /// Opens an `.fmu` archive (or an unpacked FMU folder) and loads its Co-Simulation binary.
    pub fn open(path: &Path, options: &Options) -> Result<Fmu> {
        let (root, unpacked) = if path.is_dir() {
            (path.to_path_buf(), None)
        } else {
            let dir = tempfile::Builder::new().prefix("fmu-").tempdir().map_err(|e| {
                Error::new(
                    ErrorKind::Archive,
                    format!("cannot create a folder to unpack into: {e}"),
                )
            })?;
            archive::extract(path, dir.path(), options.limits)?;
            (dir.path().to_path_buf(), Some(dir))
        };
        let md_path = root.join("modelDescription.xml");
        let text = std::fs::read_to_string(&md_path).map_err(|e| {
            Error::new(
                ErrorKind::Description,
                format!(
                    "{}: no readable modelDescription.xml at its root ({e})",
                    path.display()
                ),
            )
        })?;
        let description = model_description::parse(&text)
            .map_err(|e| Error::new(ErrorKind::Description, format!("{}: {e}", path.display())))?;
        let cs = description.co_simulation.as_ref().ok_or_else(|| {
            Error::new(
                ErrorKind::Description,
                format!(
                    "{}: it has no <CoSimulation>; this importer runs Co-Simulation FMUs",
                    path.display()
                ),
            )
        })?;
        let binary = root
            .join("binaries/linux64")
            .join(format!("{}.so", cs.model_identifier));
        if !binary.is_file() {
            let platforms: Vec<String> = std::fs::read_dir(root.join("binaries"))
                .map(|d| {
                    d.filter_map(|e| e.ok())
                        .map(|e| e.file_name().to_string_lossy().into_owned())
                        .collect()
                })
                .unwrap_or_default();
            return Err(Error::new(
                ErrorKind::Library,
                format!(
                    "{}: missing binary binaries/linux64/{}.so (the FMU has binaries for: {})",
                    path.display(),
                    cs.model_identifier,
                    if platforms.is_empty() {
                        "none".to_string()
                    } else {
                        platforms.join(", ")
                    }
                ),
            ));
        }
        let mut loaded = library::load(&binary, options.python)?;
        loaded.unpacked = unpacked;
        Ok(Fmu {
            description,
            root,
            loaded: Arc::new(loaded),
            sink: options.sink.clone(),
        })
    }

    /// The parsed `modelDescription.xml`.
    pub fn description(&self) -> &ModelDescription {
        &self.description
    }

    /// The folder the FMU is unpacked in.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `fmi2GetVersion` of the binary.
    pub fn version(&self) -> String {
        // SAFETY: fmi2GetVersion takes no arguments and returns a static string.
        static_text(unsafe { (self.loaded.api.get_version)() })
    }

    /// `fmi2GetTypesPlatform` of the binary.
    pub fn types_platform(&self) -> String {
        // SAFETY: fmi2GetTypesPlatform takes no arguments and returns a static string.
        static_text(unsafe { (self.loaded.api.get_types_platform)() })
    }

    /// `fmi2Instantiate` as a Co-Simulation slave.
    pub fn instantiate(&self, name: &str, logging_on: bool) -> Result<Instance> {
        Instance::new(
            self.loaded.clone(),
            Instantiation {
                name,
                guid: &self.description.guid,
                resource_uri: &file_uri(&self.root.join("resources")),
                logging_on,
                sink: self.sink.clone(),
            },
        )
    }

    /// `fmi2Instantiate` with a GUID of the caller's choice (to test what an FMU does with it).
    pub fn instantiate_with_guid(&self, name: &str, guid: &str) -> Result<Instance> {
        Instance::new(
            self.loaded.clone(),
            Instantiation {
                name,
                guid,
                resource_uri: &file_uri(&self.root.join("resources")),
                logging_on: false,
                sink: self.sink.clone(),
            },
        )
    }
}
