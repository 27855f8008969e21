//! `slosh fmu`: a scenario's whole lander as an FMI 2.0 Co-Simulation FMU (its description from
//! `eom_core::solve::fmu`, its entry points the C library's `fmi2`): a zip of
//! `modelDescription.xml`, `resources/scenario.json` (the document as given, whose hash with the
//! FMU's kind is the GUID; `resources/fmu.json` marks an effector FMU) and
//! `binaries/<platform>/slosh.<ext>`, the C library (`libslosh`) that carries the FMI entry
//! points. The server does not link that library: it packs the file built beside it.

use super::failure::Failure;
use anyhow::Context;
use std::io::Write;
use std::path::{Path, PathBuf};

/// FMI 2.0's name of this platform's binaries folder and the library's extension.
fn platform() -> Result<(&'static str, &'static str), Failure> {
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => Ok(("linux64", "so")),
        ("linux", "x86") => Ok(("linux32", "so")),
        ("macos", _) => Ok(("darwin64", "dylib")),
        ("windows", "x86_64") => Ok(("win64", "dll")),
        (os, arch) => Err(Failure::invalid(format!(
            "FMI 2.0 names no binaries folder for {os}/{arch}"
        ))),
    }
}

/// The C library: `library`, or `libslosh` beside this executable (or in its
/// `deps/`, where cargo builds it).
fn find_library(library: Option<&Path>, ext: &str) -> Result<PathBuf, Failure> {
    if let Some(path) = library {
        return Ok(path.to_path_buf());
    }
    let exe = std::env::current_exe().context("locating this executable")?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    let name = if ext == "dll" {
        "slosh.dll".to_string()
    } else {
        format!("libslosh.{ext}")
    };
    [dir.join(&name), dir.join("deps").join(&name)]
        .into_iter()
        .find(|p| p.exists())
        .ok_or_else(|| {
            Failure::invalid(format!(
                "no {name} beside {}: build it (`cargo build --release -p eom-ffi`) or give --library",
                exe.display()
            ))
        })
}

/// Writes the FMU of `scenario` (JSON text) to `output`: the lander, or its slosh effector.
pub fn write(
    scenario: &str,
    output: &Path,
    library: Option<&Path>,
    kind: eom_core::solve::fmu::FmuKind,
) -> Result<(), Failure> {
    let system = eom_core::solve::fmu::system_of(scenario).map_err(Failure::invalid)?;
    if system.formulation != eom_core::document::scenario::Formulation::Multibody {
        return Err(Failure::invalid(
            "an FMU flies the multibody model: leave `formulation` out".into(),
        ));
    }
    let (folder, ext) = platform()?;
    let library = find_library(library, ext)?;
    let binary =
        std::fs::read(&library).with_context(|| format!("reading {}", library.display()))?;
    let name = serde_json::from_str::<serde_json::Value>(scenario)
        .ok()
        .and_then(|v| v.get("name").and_then(|n| n.as_str()).map(String::from))
        .unwrap_or_else(|| "sloshgen lander".into());
    let description = eom_core::solve::fmu::model_description(scenario, &system, &name, kind);
    let file =
        std::fs::File::create(output).with_context(|| format!("creating {}", output.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let mut add = |path: &str, bytes: &[u8]| -> anyhow::Result<()> {
        zip.start_file(path, options)?;
        zip.write_all(bytes)?;
        Ok(())
    };
    add("modelDescription.xml", description.as_bytes())?;
    add("resources/scenario.json", scenario.as_bytes())?;
    if kind == eom_core::solve::fmu::FmuKind::Effector {
        add("resources/fmu.json", b"{\"kind\": \"effector\"}\n")?;
    }
    add(&format!("binaries/{folder}/slosh.{ext}"), &binary)?;
    zip.finish().context("finishing the FMU")?;
    Ok(())
}
