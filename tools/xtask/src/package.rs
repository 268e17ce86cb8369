//! Packaging: release cdylibs and their modelDescription.xml into reproducible `.fmu` archives.

use std::fs;
use std::io::Write;
use std::path::Path;

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

use crate::teleoperation;
use crate::{cargo, root, run};

/// Each FMU: its crate and its model identifier (the name of the XML and of the binary).
pub const FMUS: &[(&str, &str)] = &[
    ("fmu-plant", "TwoLinkArm"),
    ("fmu-controller", "AdaptiveSmc"),
    ("fmu-delay", "TransportDelay"),
    ("fmu-operator", "OperatorForce"),
];

/// Builds every FMU crate in release mode and writes `target/fmu/<model>.fmu`.
pub fn package_all() -> Result<(), String> {
    let mut build = cargo();
    build.args(["build", "--release"]);
    for (krate, _) in FMUS {
        build.args(["-p", krate]);
    }
    run(&mut build)?;
    let root = root();
    let out = root.join("target/fmu");
    fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    for (krate, model) in FMUS {
        let library = root
            .join("target/release")
            .join(format!("lib{}.so", krate.replace('-', "_")));
        let description = root.join("modelDescription").join(format!("{model}.xml"));
        let fmu = out.join(format!("{model}.fmu"));
        write_fmu(&fmu, model, &description, &library)?;
        println!("wrote {}", fmu.display());
    }
    write_ssp(&out)
}

/// `Teleoperation.ssp`: the SSD, the four FMUs and the parameter sets, beside the FMUs.
fn write_ssp(out: &Path) -> Result<(), String> {
    let mut entries = vec![(
        "SystemStructure.ssd".to_string(),
        teleoperation::ssd().into_bytes(),
    )];
    for (_, model) in FMUS {
        entries.push((
            format!("resources/{model}.fmu"),
            read(&out.join(format!("{model}.fmu")))?,
        ));
    }
    for (name, set) in teleoperation::parameter_sets() {
        entries.push((
            format!("resources/{name}.ssv"),
            teleoperation::ssv(name, &set).into_bytes(),
        ));
    }
    let ssp = out.join("Teleoperation.ssp");
    write_zip(&ssp, &entries)?;
    println!("wrote {}", ssp.display());
    Ok(())
}

fn read(path: &Path) -> Result<Vec<u8>, String> {
    fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

/// A zip whose bytes depend only on its contents: fixed timestamps, modes and order.
pub fn write_zip(path: &Path, entries: &[(String, Vec<u8>)]) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", path.display());
    let mut zip = ZipWriter::new(fs::File::create(path).map_err(|e| fail(&e))?);
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(DateTime::default())
        .unix_permissions(0o644);
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options).map_err(|e| fail(&e))?;
        zip.write_all(bytes).map_err(|e| fail(&e))?;
    }
    zip.finish().map_err(|e| fail(&e))?;
    Ok(())
}

fn write_fmu(fmu: &Path, model: &str, description: &Path, library: &Path) -> Result<(), String> {
    let entries = vec![
        ("modelDescription.xml".to_string(), read(description)?),
        (format!("binaries/linux64/{model}.so"), read(library)?),
    ];
    write_zip(fmu, &entries)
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
