//! The Python test environment: a virtual environment in `target/venv` from `tests/requirements.txt`.

use std::fs;
use std::path::PathBuf;
use std::process::Command;

use crate::{root, run};

/// Creates or refreshes the venv when the requirements change; returns its interpreter.
pub fn venv() -> Result<PathBuf, String> {
    let root = root();
    let venv = root.join("target/venv");
    let python = venv.join("bin/python");
    let requirements = root.join("tests/requirements.txt");
    let wanted = fs::read_to_string(&requirements)
        .map_err(|e| format!("cannot read {}: {e}", requirements.display()))?;
    let stamp = venv.join("requirements.installed");
    if python.exists() && fs::read_to_string(&stamp).ok().as_deref() == Some(wanted.as_str()) {
        return Ok(python);
    }
    let system_python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    run(Command::new(system_python).arg("-m").arg("venv").arg(&venv))?;
    run(Command::new(&python)
        .args(["-m", "pip", "install", "--disable-pip-version-check", "-r"])
        .arg(&requirements))?;
    fs::write(&stamp, wanted).map_err(|e| format!("cannot write {}: {e}", stamp.display()))?;
    Ok(python)
}

/// Builds and installs `teleop_fmi` (tools/python, PyO3 + maturin) into the venv, as
/// `pip install tools/python` does, with the venv's maturin (no download, no isolation).
pub fn install_teleop_fmi(python: &std::path::Path) -> Result<(), String> {
    let bin = python.parent().ok_or("the venv's python has no folder")?;
    let path = std::env::var("PATH").unwrap_or_default();
    run(Command::new(python)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "--no-build-isolation",
            "--no-deps",
            "--force-reinstall",
            "./tools/python",
        ])
        .env("PATH", format!("{}:{path}", bin.display())))
}
