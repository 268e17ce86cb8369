//! An FMI 2.0 and FMI 3.0 Co-Simulation importer, and an FMI 2.0 Model Exchange one with a
//! solver, that no FMU can crash: archives are unpacked safely, modelDescription.xml is checked
//! against the standard, every function is resolved up front, and every status comes back as a
//! `Result`. An FMI 3.0 FMU is driven through the same calls as an FMI 2.0 one, its arrays
//! flattened to one value reference per element; a Model Exchange FMU through the same calls
//! too, each step integrated with CVODE.

pub mod archive;
mod cvode;
mod either;
mod error;
mod instance;
mod instance3;
mod library;
pub mod me;
pub mod scratch;
pub use model_description::text;

use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use archive::Limits;
pub use cvode::Method;
pub use either::Instance;
pub use error::{Error, ErrorKind, Result};
pub use fmi2_types::status_kind;
pub use instance::{FmuState, LogRecord, LogSink, Status};
pub use library::{PythonPreload, preload_libpython};
pub use model_description::{self as description, ModelDescription};

use instance::{Instance2, Instantiation};
use instance3::{Instance3, Instantiation3};
use library::{Api3, Loaded};

/// How to open an FMU.
#[derive(Clone)]
pub struct Options {
    /// Bounds on unpacking.
    pub limits: Limits,
    /// Whether to make libpython global first.
    pub python: PythonPreload,
    /// Where the FMU's log messages go.
    pub sink: LogSink,
    /// Which interface to run an FMU through.
    pub interface: Interface,
    /// How Model Exchange FMUs are integrated.
    pub solver: me::Solver,
}

/// Which FMI interface an FMU is run through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Interface {
    /// Co-Simulation when the FMU has it, else Model Exchange.
    #[default]
    Auto,
    /// Model Exchange when the FMU has it (FMI 2.0), else Co-Simulation.
    PreferModelExchange,
    /// Co-Simulation: the FMU steps itself.
    CoSimulation,
    /// Model Exchange (FMI 2.0): this importer integrates it.
    ModelExchange,
}

impl Interface {
    /// Its short name (`cs`, `me`).
    pub fn name(self) -> &'static str {
        match self {
            Interface::Auto => "auto",
            Interface::PreferModelExchange => "prefer-me",
            Interface::CoSimulation => "cs",
            Interface::ModelExchange => "me",
        }
    }
}

impl Default for Options {
    fn default() -> Self {
        Options {
            limits: Limits::default(),
            python: PythonPreload::default(),
            sink: Arc::new(|r: &LogRecord| eprintln!("{r}")),
            interface: Interface::Auto,
            solver: me::Solver::default(),
        }
    }
}

/// An opened FMU: its description and, unless it runs in another process, its loaded library.
pub struct Fmu {
    description: ModelDescription,
    root: PathBuf,
    shown: String,
    /// The unpacked archive, removed when the FMU and its last instance are gone.
    folder: Option<Arc<tempfile::TempDir>>,
    loaded: Option<Binary>,
    sink: LogSink,
    /// The interface it runs through (never `Auto`).
    interface: Interface,
    solver: me::Solver,
}

/// A loaded binary: its functions are FMI 2.0's or FMI 3.0's.
#[derive(Clone)]
enum Binary {
    Fmi2(Arc<Loaded>),
    Fmi3(Arc<Loaded<Api3>>),
}

/// `path` as a `file:` URI, percent-encoding what a URI may not hold; on Windows `C:\a\b` is
/// `file:///C:/a/b` (RFC 8089), a verbatim `\\?\` prefix dropped.
fn file_uri(path: &Path) -> String {
    let text = path.to_string_lossy();
    #[cfg(windows)]
    let text = format!("/{}", text.trim_start_matches(r"\\?\").replace('\\', "/"));
    let mut uri = String::from("file://");
    for (at, byte) in text.bytes().enumerate() {
        let drive = cfg!(windows) && at == 2 && byte == b':';
        if byte.is_ascii_alphanumeric() || b"/-._~".contains(&byte) || drive {
            uri.push(byte as char);
        } else {
            uri.push_str(&format!("%{byte:02X}"));
        }
    }
    uri
}

/// A static string from the FMU as text ("" for NULL).
fn static_text(text: *const std::ffi::c_char) -> String {
    if text.is_null() {
        return String::new();
    }
    // SAFETY: a non-NULL string from the FMU is NUL-terminated and static.
    unsafe { std::ffi::CStr::from_ptr(text) }
        .to_string_lossy()
        .into_owned()
}

/// An FMU unpacked (or found unpacked) with its description read.
struct Unpacked {
    root: PathBuf,
    folder: Option<tempfile::TempDir>,
    description: ModelDescription,
    interface: Interface,
}

/// Where an FMU comes from: an archive or unpacked folder, or an archive held in memory.
#[derive(Debug, Clone, Copy)]
pub enum Source<'a> {
    /// An `.fmu` file or an unpacked FMU folder.
    Path(&'a Path),
    /// An `.fmu` archive's bytes (kept in memory from an SSP).
    Bytes(&'a [u8]),
    /// An `.fmu` archive stored as `len` bytes from `start` in an open file (an SSP).
    Part {
        /// The file holding it.
        file: &'a std::fs::File,
        /// The offset of its first byte.
        start: u64,
        /// Its length.
        len: u64,
    },
}

/// A new private folder to unpack into.
fn unpack_folder() -> Result<tempfile::TempDir> {
    scratch::folder("fmu-").map_err(|e| {
        Error::new(
            ErrorKind::Archive,
            format!("cannot create a folder to unpack into: {e}"),
        )
    })
}

/// The platform folder of `binaries/` this importer loads FMI 2.0 binaries from.
pub const PLATFORM: &str = if cfg!(windows) { "win64" } else { "linux64" };

/// The file name ending of an FMU's binary on this platform (both FMI versions).
pub const BINARY_SUFFIX: &str = if cfg!(windows) { "dll" } else { "so" };

/// FMI 3.0's name of the same platform.
pub const PLATFORM3: &str = fmi2_types::fmi3::PLATFORM;

/// Where this platform's binary of `model_identifier` is inside an FMU: on Linux
/// `binaries/linux64/<id>.so` for FMI 2.0, `binaries/x86_64-linux/<id>.so` for FMI 3.0
/// (`win64`, `x86_64-windows` and `.dll` on Windows).
pub fn binary_entry(fmi3: bool, model_identifier: &str) -> String {
    let platform = if fmi3 { PLATFORM3 } else { PLATFORM };
    format!("binaries/{platform}/{model_identifier}.{BINARY_SUFFIX}")
}

/// Unpacks (or finds) an FMU and parses its description; loads nothing.
fn unpack_and_describe(
    source: Source<'_>,
    shown: &str,
    limits: Limits,
    interface: Interface,
) -> Result<Unpacked> {
    // Only this platform's binaries are written out: the others are never loaded here.
    let limits = Limits {
        binaries_for: Some(&[PLATFORM, PLATFORM3]),
        ..limits
    };
    let (root, unpacked) = match source {
        Source::Path(path) if path.is_dir() => (path.to_path_buf(), None),
        Source::Path(path) => {
            let dir = unpack_folder()?;
            archive::extract(path, dir.path(), limits)?;
            (dir.path().to_path_buf(), Some(dir))
        }
        Source::Bytes(bytes) => {
            let dir = unpack_folder()?;
            archive::extract_bytes(bytes, shown, dir.path(), limits)?;
            (dir.path().to_path_buf(), Some(dir))
        }
        Source::Part { file, start, len } => {
            let dir = unpack_folder()?;
            archive::extract_part(file, start, len, shown, dir.path(), limits)?;
            (dir.path().to_path_buf(), Some(dir))
        }
    };
    let md_path = root.join("modelDescription.xml");
    let xml = archive::read_limited(&md_path, limits.max_text_bytes).map_err(|e| {
        Error::new(
            ErrorKind::Description,
            format!("{shown}: no readable modelDescription.xml at its root ({e})"),
        )
    })?;
    let description = model_description::parse(&xml).map_err(|e| {
        Error::new(
            ErrorKind::Description,
            format!("{shown}: modelDescription.xml {e}"),
        )
    })?;
    let interface = choose_interface(&description, interface)
        .map_err(|why| Error::new(ErrorKind::Description, format!("{shown}: {why}")))?;
    let mut description = description;
    // Run as Model Exchange, its input-dependent outputs are read at the sample instant.
    if interface == Interface::ModelExchange && description.feedthrough_outputs().next().is_some() {
        description.output_timing = model_description::OutputTiming::SampleInstant;
    }
    let id = model_identifier(&description, interface);
    // FMI 2.0: the identifier prefixes C functions and names the library file, so it is a plain name.
    if id.is_empty()
        || !id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        || id.starts_with(|c: char| c.is_ascii_digit())
    {
        return Err(Error::new(
            ErrorKind::Description,
            format!(
                "{shown}: modelIdentifier `{}` is not a plain C name (letters, digits, `_`); refused",
                text::cap(id)
            ),
        ));
    }
    Ok(Unpacked {
        root,
        folder: unpacked,
        description,
        interface,
    })
}

/// The interface to run the FMU through, given what it has and what was asked.
fn choose_interface(md: &ModelDescription, asked: Interface) -> std::result::Result<Interface, String> {
    let cs = md.co_simulation.is_some();
    let me = md.model_exchange.is_some();
    match asked {
        Interface::PreferModelExchange if me && md.fmi3.is_none() => Ok(Interface::ModelExchange),
        Interface::PreferModelExchange if cs => Ok(Interface::CoSimulation),
        Interface::Auto | Interface::PreferModelExchange if cs => Ok(Interface::CoSimulation),
        Interface::Auto | Interface::PreferModelExchange if md.fmi3.is_some() => {
            Err("it has no <CoSimulation>; this importer runs FMI 3.0 FMUs through Co-Simulation only".into())
        }
        Interface::Auto | Interface::PreferModelExchange if me => Ok(Interface::ModelExchange),
        Interface::Auto | Interface::PreferModelExchange => {
            Err("it has neither <CoSimulation> nor <ModelExchange>".into())
        }
        Interface::CoSimulation if cs => Ok(Interface::CoSimulation),
        Interface::CoSimulation => Err(format!(
            "it has no <CoSimulation>{}",
            if me {
                "; run it as Model Exchange (--interface me)"
            } else {
                ""
            }
        )),
        Interface::ModelExchange if md.fmi3.is_some() => {
            Err("FMI 3.0 Model Exchange is not supported; run it as Co-Simulation (--interface cs)".into())
        }
        Interface::ModelExchange if me => Ok(Interface::ModelExchange),
        Interface::ModelExchange => Err(format!(
            "it has no <ModelExchange>{}",
            if cs {
                "; run it as Co-Simulation (--interface cs)"
            } else {
                ""
            }
        )),
    }
}

/// The model identifier of the interface chosen.
fn model_identifier(md: &ModelDescription, interface: Interface) -> &str {
    match interface {
        Interface::ModelExchange => md.model_exchange.as_ref().map(|me| me.model_identifier.as_str()),
        _ => md.co_simulation.as_ref().map(|cs| cs.model_identifier.as_str()),
    }
    .unwrap_or("")
}

/// Reads an FMU's `modelDescription.xml` (unpacking the archive safely) without loading its
/// binary; `shown` names the FMU in messages.
pub fn read_description(source: Source<'_>, shown: &str, limits: Limits) -> Result<ModelDescription> {
    unpack_and_describe(source, shown, limits, Interface::Auto).map(|u| u.description)
}

impl Fmu {
    /// Opens an `.fmu` archive (or an unpacked FMU folder) and loads its Co-Simulation binary.
    pub fn open(path: &Path, options: &Options) -> Result<Fmu> {
        Fmu::open_as(path, &text::path(path), options)
    }

    /// [`Fmu::open`], naming the FMU `shown` in messages (an archive entry, say).
    pub fn open_as(path: &Path, shown: &str, options: &Options) -> Result<Fmu> {
        let mut fmu = Fmu::unpack_as(Source::Path(path), shown, options)?;
        fmu.load(options.python)?;
        Ok(fmu)
    }

    /// An FMU's description alone, unpacked: no binary is needed and none can be loaded (for a
    /// component a master implements itself).
    pub fn described_as(source: Source<'_>, shown: &str, options: &Options) -> Result<Fmu> {
        let Unpacked {
            root,
            folder,
            description,
            interface,
        } = unpack_and_describe(source, shown, options.limits, options.interface)?;
        Ok(Fmu {
            description,
            root,
            shown: shown.to_string(),
            folder: folder.map(Arc::new),
            loaded: None,
            sink: options.sink.clone(),
            interface,
            solver: options.solver,
        })
    }

    /// Unpacks an FMU and checks that it has a Linux binary, without loading it (for an FMU
    /// that is to run in another process).
    pub fn unpack_as(source: Source<'_>, shown: &str, options: &Options) -> Result<Fmu> {
        let fmu = Fmu::described_as(source, shown, options)?;
        let model_identifier = fmu.model_identifier().to_string();
        if !fmu.binary(&model_identifier).is_file() {
            let platforms: Vec<String> = std::fs::read_dir(fmu.root.join("binaries"))
                .map(|d| {
                    d.filter_map(|e| e.ok())
                        .map(|e| text::cap(&e.file_name().to_string_lossy()))
                        .collect()
                })
                .unwrap_or_default();
            return Err(Error::new(
                ErrorKind::Library,
                format!(
                    "{shown}: missing binary {} (the FMU has binaries for: {})",
                    fmu.binary_entry(&model_identifier),
                    if platforms.is_empty() {
                        "none".to_string()
                    } else {
                        platforms.join(", ")
                    }
                ),
            ));
        }
        Ok(fmu)
    }

    /// Whether the FMU is FMI 3.0.
    pub fn is_fmi3(&self) -> bool {
        self.description.fmi3.is_some()
    }

    /// Where this platform's binary is inside the FMU (see [`binary_entry`]).
    pub fn binary_entry(&self, model_identifier: &str) -> String {
        binary_entry(self.is_fmi3(), model_identifier)
    }

    fn binary(&self, model_identifier: &str) -> PathBuf {
        self.root.join(self.binary_entry(model_identifier))
    }

    /// Loads the binary into this process (once).
    pub fn load(&mut self, python: PythonPreload) -> Result<()> {
        if self.loaded.is_some() {
            return Ok(());
        }
        let id = self.model_identifier().to_string();
        let shown = format!("{} inside {}", self.binary_entry(&id), self.shown);
        let path = self.binary(&id);
        self.loaded = Some(if self.is_fmi3() {
            let mut loaded = library::load::<Api3>(&path, &shown, python)?;
            loaded.unpacked = self.folder.clone();
            Binary::Fmi3(Arc::new(loaded))
        } else {
            let mut loaded = library::load::<library::Api>(&path, &shown, python)?;
            let missing = match self.interface {
                Interface::ModelExchange => loaded.api.me.as_ref().err(),
                _ => loaded.api.cs.as_ref().err(),
            };
            if let Some(missing) = missing {
                return Err(Error::new(
                    ErrorKind::Library,
                    format!(
                        "{shown}: lacks {}: not a complete FMI 2.0 {} binary",
                        missing.join(", "),
                        self.interface_words()
                    ),
                ));
            }
            loaded.unpacked = self.folder.clone();
            Binary::Fmi2(Arc::new(loaded))
        });
        Ok(())
    }

    /// How messages name this FMU (its path, or its entry in an SSP).
    pub fn shown(&self) -> &str {
        &self.shown
    }

    fn model_identifier(&self) -> &str {
        model_identifier(&self.description, self.interface)
    }

    /// The interface it runs through (`CoSimulation` or `ModelExchange`).
    pub fn interface(&self) -> Interface {
        self.interface
    }

    fn interface_words(&self) -> &'static str {
        match self.interface {
            Interface::ModelExchange => "Model Exchange",
            _ => "Co-Simulation",
        }
    }

    fn library(&self) -> Result<&Binary> {
        self.loaded.as_ref().ok_or_else(|| {
            Error::new(
                ErrorKind::Usage,
                format!("{}: its binary is not loaded in this process", self.shown),
            )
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

    /// `fmi2GetVersion` (or `fmi3GetVersion`) of the binary.
    pub fn version(&self) -> Result<String> {
        // SAFETY: both functions take no arguments and return a static string.
        Ok(static_text(unsafe {
            match self.library()? {
                Binary::Fmi2(l) => (l.api.common.get_version)(),
                Binary::Fmi3(l) => (l.api.get_version)(),
            }
        }))
    }

    /// An instance (`fmi2Instantiate`, `fmi3InstantiateCoSimulation`), stepped as Co-Simulation
    /// (a Model Exchange FMU integrated by this importer).
    pub fn instantiate(&self, name: &str, logging_on: bool) -> Result<Instance> {
        self.instantiate_as(name, &self.description.guid, logging_on)
    }

    fn instantiate_as(&self, name: &str, guid: &str, logging_on: bool) -> Result<Instance> {
        let resources = self.root.join("resources");
        Ok(match self.library()? {
            Binary::Fmi2(loaded) => {
                let model_exchange = self.interface == Interface::ModelExchange;
                let instance = Instance2::new(
                    loaded.clone(),
                    Instantiation {
                        name,
                        guid,
                        resource_uri: &file_uri(&resources),
                        logging_on,
                        sink: self.sink.clone(),
                        model_exchange,
                    },
                )?;
                if model_exchange {
                    me::InstanceMe::new(instance, &self.description, self.solver).into()
                } else {
                    instance.into()
                }
            }
            Binary::Fmi3(loaded) => Instance3::new(
                loaded.clone(),
                Instantiation3 {
                    name,
                    token: guid,
                    // FMI 3.0 passes a native path with a trailing separator.
                    resource_path: &format!("{}/", resources.to_string_lossy()),
                    logging_on,
                    sink: self.sink.clone(),
                    description: &self.description,
                },
            )?
            .into(),
        })
    }

    /// An instance made with a GUID (instantiation token) of the caller's choice (to test what
    /// an FMU does with it).
    pub fn instantiate_with_guid(&self, name: &str, guid: &str) -> Result<Instance> {
        self.instantiate_as(name, guid, false)
    }
}

#[cfg(test)]
mod tests {
    use super::file_uri;
    use std::path::Path;

    #[test]
    #[cfg(unix)]
    fn a_unix_path_is_a_file_uri_with_what_a_uri_cannot_hold_encoded() {
        assert_eq!(file_uri(Path::new("/tmp/a b/ü")), "file:///tmp/a%20b/%C3%BC");
    }

    #[test]
    #[cfg(windows)]
    fn a_windows_path_is_a_file_uri_of_its_drive_with_forward_slashes() {
        assert_eq!(
            file_uri(Path::new(r"C:\Users\a b\Temp")),
            "file:///C:/Users/a%20b/Temp"
        );
        assert_eq!(file_uri(Path::new(r"\\?\D:\x:y")), "file:///D:/x%3Ay");
    }
}
