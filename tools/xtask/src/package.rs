//! Packaging: release cdylibs and their modelDescription.xml into reproducible `.fmu` archives.

use std::fs;
use std::io::Write;
use std::path::Path;

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

use crate::teleoperation;
use crate::{cargo, root, run};

/// One FMU crate of the workspace: its package name and the model it exports.
pub struct FmuCrate {
    /// The package, e.g. `fmu-plant`.
    pub package: String,
    /// The model identifier (the name of its XML and of its binary), e.g. `TwoLinkArm`.
    pub model: String,
}

/// The workspace's FMU crates: the members whose manifest has `[package.metadata.fmu]`, as
/// `cargo metadata` reports them (a new model needs no list edited).
pub fn fmu_crates() -> Result<Vec<FmuCrate>, String> {
    let output = cargo()
        .args(["metadata", "--format-version", "1", "--no-deps", "--offline"])
        .current_dir(root())
        .output()
        .map_err(|e| format!("cannot run cargo metadata: {e}"))?;
    if !output.status.success() {
        return Err(format!(
            "cargo metadata failed: {}",
            String::from_utf8_lossy(&output.stderr)
        ));
    }
    let metadata: serde_json::Value =
        serde_json::from_slice(&output.stdout).map_err(|e| format!("cargo metadata printed no JSON: {e}"))?;
    let mut crates: Vec<FmuCrate> = metadata["packages"]
        .as_array()
        .ok_or("cargo metadata lists no packages")?
        .iter()
        .filter_map(|p| {
            Some(FmuCrate {
                package: p["name"].as_str()?.to_string(),
                model: p["metadata"]["fmu"]["model"].as_str()?.to_string(),
            })
        })
        .collect();
    crates.sort_by(|a, b| a.model.cmp(&b.model));
    if crates.is_empty() {
        return Err("no workspace member has [package.metadata.fmu]".into());
    }
    Ok(crates)
}

/// The Rust target of the FMUs' `binaries/win64` DLLs.
pub const WINDOWS: &str = "x86_64-pc-windows-gnu";

/// The Rust target of the FMI 3.0 FMUs' `binaries/aarch64-linux` libraries (FMI 2.0 names no
/// such platform).
pub const AARCH64: &str = "aarch64-unknown-linux-gnu";

/// What each cross target needs installed, for the message when its build fails.
fn needs(target: &str) -> &'static str {
    if target == WINDOWS {
        "`rustup target add x86_64-pc-windows-gnu` and `apt-get install gcc-mingw-w64-x86-64`"
    } else {
        "`rustup target add aarch64-unknown-linux-gnu` and `apt-get install gcc-aarch64-linux-gnu`"
    }
}

/// Builds every FMU crate in release mode, for Linux, Windows and (for FMI 3.0) aarch64 Linux, and writes
/// `target/fmu/<model>.fmu` (FMI 2.0: linux64, win64) and `target/fmu/fmi3/<model>.fmu` (FMI
/// 3.0, its description generated from the FMI 2.0 one: x86_64-linux, x86_64-windows,
/// aarch64-linux); one binary per platform exports both standards' functions.
pub fn package_all() -> Result<(), String> {
    let fmus = fmu_crates()?;
    for target in [None, Some(WINDOWS), Some(AARCH64)] {
        let mut build = cargo();
        build.args(["build", "--release"]);
        if let Some(target) = target {
            build.args(["--target", target]);
        }
        for fmu in &fmus {
            build.args(["-p", &fmu.package]);
        }
        run(&mut build).map_err(|e| match target {
            Some(target) => format!(
                "{e}\nthe FMUs carry {target} binaries too, so packaging needs that target and its linker: {} (.ci/run does both)",
                needs(target)
            ),
            None => e,
        })?;
    }
    let root = root();
    let out = root.join("target/fmu");
    let out3 = out.join("fmi3");
    fs::create_dir_all(&out3).map_err(|e| format!("cannot create {}: {e}", out3.display()))?;
    for FmuCrate {
        package: krate,
        model,
    } in &fmus
    {
        let library = root
            .join("target/release")
            .join(format!("lib{}.so", krate.replace('-', "_")));
        let dll = root
            .join("target")
            .join(WINDOWS)
            .join("release")
            .join(format!("{}.dll", krate.replace('-', "_")));
        let arm64 = root
            .join("target")
            .join(AARCH64)
            .join("release")
            .join(format!("lib{}.so", krate.replace('-', "_")));
        let description = root.join("modelDescription").join(format!("{model}.xml"));
        let xml = read(&description)?;
        let fmu = out.join(format!("{model}.fmu"));
        write_zip(
            &fmu,
            &[
                ("modelDescription.xml".to_string(), xml.clone()),
                (format!("binaries/linux64/{model}.so"), read(&library)?),
                (format!("binaries/win64/{model}.dll"), read(&dll)?),
            ],
        )?;
        println!("wrote {}", fmu.display());
        let text = String::from_utf8(xml).map_err(|_| format!("{} is not UTF-8", description.display()))?;
        let xml3 = model_description::fmi3::render(&text, &format!("modelDescription/{model}.xml"))
            .map_err(|e| format!("{}: {e}", description.display()))?;
        let fmu3 = out3.join(format!("{model}.fmu"));
        write_zip(
            &fmu3,
            &[
                ("modelDescription.xml".to_string(), xml3.into_bytes()),
                (format!("binaries/x86_64-linux/{model}.so"), read(&library)?),
                (format!("binaries/x86_64-windows/{model}.dll"), read(&dll)?),
                (format!("binaries/aarch64-linux/{model}.so"), read(&arm64)?),
            ],
        )?;
        println!("wrote {}", fmu3.display());
    }
    write_ssp(&out, &out, &teleoperation::teleoperation(), "")?;
    write_ssp(&out, &out, &teleoperation::multilateral(), "")?;
    // The same system of FMI 3.0 FMUs: SSP 1.0 names FMUs by file, so only the files change.
    write_ssp(&out, &out3, &teleoperation::teleoperation(), "3")
}

/// `<System><suffix>.ssp` in `out`: the SSD, the FMUs its components use (from `fmus`) and its
/// parameter sets.
fn write_ssp(out: &Path, fmus: &Path, system: &teleoperation::System, suffix: &str) -> Result<(), String> {
    let mut entries = vec![(
        "SystemStructure.ssd".to_string(),
        teleoperation::ssd(system).into_bytes(),
    )];
    let mut models: Vec<&str> = system.components.iter().map(|(_, m)| *m).collect();
    models.sort();
    models.dedup();
    for model in models {
        entries.push((
            format!("resources/{model}.fmu"),
            read(&fmus.join(format!("{model}.fmu")))?,
        ));
    }
    for (name, set) in &system.parameter_sets {
        entries.push((
            format!("resources/{name}.ssv"),
            teleoperation::ssv(name, set).into_bytes(),
        ));
    }
    let ssp = out.join(format!("{}{suffix}.ssp", system.name));
    write_zip(&ssp, &entries)?;
    println!("wrote {}", ssp.display());
    Ok(())
}

/// The bytes of `path`, or an error naming it.
pub fn read(path: &Path) -> Result<Vec<u8>, String> {
    fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

/// A zip whose bytes depend only on its contents: fixed timestamps, modes and order. FMUs
/// inside an SSP are stored as they are: they are zips already, and deflating them again saves
/// nothing but costs every run that opens the SSP an inflate of each. The FMUs' Linux binaries
/// are stored too (as Android stores native libraries in an APK): inflating four of them was a
/// third of a run's start-up (CPU), for 0.3 MB saved per FMU; the Windows DLLs, which no run
/// here unpacks, are deflated. Any zip reader takes either method.
pub fn write_zip(path: &Path, entries: &[(String, Vec<u8>)]) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", path.display());
    let mut zip = ZipWriter::new(fs::File::create(path).map_err(|e| fail(&e))?);
    let options = SimpleFileOptions::default()
        .last_modified_time(DateTime::default())
        .unix_permissions(0o644);
    for (name, bytes) in entries {
        // The Linux binary is stored (it is what our runs unpack); other platforms' deflate.
        let method = if name.ends_with(".fmu")
            || name.starts_with("binaries/linux64/")
            || name.starts_with("binaries/x86_64-linux/")
        {
            CompressionMethod::Stored
        } else {
            CompressionMethod::Deflated
        };
        let options = options.compression_method(method);
        zip.start_file(name.as_str(), options).map_err(|e| fail(&e))?;
        zip.write_all(bytes).map_err(|e| fail(&e))?;
    }
    zip.finish().map_err(|e| fail(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn archives_depend_only_on_their_contents() {
        let dir = std::env::temp_dir().join(format!("xtask-zip-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let entries = vec![
            ("a.xml".to_string(), b"<a/>".to_vec()),
            ("b/c.so".to_string(), vec![7u8; 4096]),
        ];
        write_zip(&dir.join("one.zip"), &entries).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1100));
        write_zip(&dir.join("two.zip"), &entries).unwrap();
        assert_eq!(
            fs::read(dir.join("one.zip")).unwrap(),
            fs::read(dir.join("two.zip")).unwrap()
        );
        fs::remove_dir_all(&dir).unwrap();
    }
}
