//! The master's Rust tests built for Windows and run under Wine: the importer's and the
//! master's unit and integration tests, as on Linux (`cargo test --target x86_64-pc-windows-gnu`
//! with Wine as the runner).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::{cargo, package::WINDOWS, root, run};

/// The crates whose tests run under Wine: everything the Windows `cosim.exe` is made of.
const CRATES: &[&str] = &["fmi-import", "cosim"];

/// A program of Wine's: `name` on the PATH, or where Debian's packages put it, or `fallback`.
fn wine_program(name: &str, fallback: &str) -> Result<PathBuf, String> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    let on_path = |name: &str| {
        std::env::split_paths(&path)
            .map(|d| d.join(name))
            .find(|p| p.is_file())
    };
    on_path(name)
        .or_else(|| Some(Path::new("/usr/lib/wine").join(name)).filter(|p| p.is_file()))
        .or_else(|| on_path(fallback))
        .ok_or_else(|| format!("{name} is missing: apt-get install wine64 (.ci/run does)"))
}

/// The two stand-in DLLs Wine 8.0 needs for current Rust's binaries (see tests/platforms), built
/// into `folder` with mingw.
fn stand_ins(folder: &Path) -> Result<(), String> {
    let platforms = root().join("tests/platforms");
    std::fs::create_dir_all(folder).map_err(|e| format!("cannot create {}: {e}", folder.display()))?;
    let mingw = "x86_64-w64-mingw32-gcc";
    run(Command::new(mingw)
        .arg("-shared")
        .arg("-o")
        .arg(folder.join("bcryptprimitives.dll"))
        .arg(platforms.join("bcryptprimitives.c"))
        .arg("-ladvapi32"))?;
    run(Command::new(mingw)
        .arg("-shared")
        .arg("-o")
        .arg(folder.join("api-ms-win-core-synch-l1-2-0.dll"))
        .arg(platforms.join("empty.c"))
        .arg(platforms.join("synch.def")))
}

/// Runs [`CRATES`]' tests for Windows under Wine, in a Wine prefix of its own under `target/`.
pub fn test() -> Result<(), String> {
    let folder = root().join("target/wine");
    stand_ins(&folder)?;
    let mut test = cargo();
    test.args(["test", "--quiet", "--target", WINDOWS]);
    for krate in CRATES {
        test.args(["-p", krate]);
    }
    let prefix = folder.join("prefix");
    std::fs::create_dir_all(&prefix).map_err(|e| format!("cannot create {}: {e}", prefix.display()))?;
    // One wineserver for every test process: a client that arrives while the last one's server
    // is shutting down can be dropped by it ("recvmsg: Connection reset by peer", exit 1).
    let server = wine_program("wineserver", "wineserver64")?;
    run(Command::new(&server)
        .arg("--persistent")
        .env("WINEPREFIX", &prefix))?;
    let tested = (|| {
        // The prefix made, and Wine's own services started, before the tests: they outlive the
        // process that starts them, and would hold its output open.
        let wine = wine_program("wine64", "wine")?;
        run(Command::new(&wine)
            .args(["wineboot", "--init"])
            .env("WINEPREFIX", &prefix)
            .env("WINEDEBUG", "-all")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null()))?;
        run(test
            .env("CARGO_TARGET_X86_64_PC_WINDOWS_GNU_RUNNER", &wine)
            .env("WINEPREFIX", &prefix)
            .env("WINEDEBUG", "-all")
            // Wine maps the root folder to Z:, and looks for DLLs on WINEPATH too.
            .env("WINEPATH", format!("Z:{}", folder.display())))
    })();
    // The persistent server goes, whatever happened since it started.
    let _ = Command::new(&server)
        .arg("--kill")
        .env("WINEPREFIX", &prefix)
        .status();
    tested
}
