//! Generates the message types from the `.msg` files: every `ros/<pkg>/msg/*.msg` (copies of
//! the standard ROS 2 messages, for code generation only) and `pneumarm_msgs/msg/*.msg` (the
//! suite's own interface package). The output is `$OUT_DIR/generated.rs`, included by `lib.rs`.
//! A `.msg` file the parser does not understand is a build error naming the file and line.
//!
//! It also generates `$OUT_DIR/fixtures.rs` from `tests/fixtures/<pkg>/msg/*.msg`: messages
//! that exercise what the real ones do not (bounded strings and sequences, long arrays,
//! defaults, keywords as field names); only the crate's tests include it.

mod codegen;

use std::path::{Path, PathBuf};

use codegen::parse::{parse_message, MessageDef, ParseError};

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR")?);
    let out_dir = PathBuf::from(std::env::var("OUT_DIR")?);
    for watched in [
        "build.rs",
        "codegen",
        "ros",
        "pneumarm_msgs/msg",
        "tests/fixtures",
    ] {
        println!("cargo:rerun-if-changed={watched}");
    }

    let mut dirs = package_dirs(&manifest.join("ros"))?;
    dirs.push((
        "pneumarm_msgs".to_string(),
        manifest.join("pneumarm_msgs").join("msg"),
    ));
    let code = codegen::generate::generate(&load(&dirs)?, "crate")?;
    std::fs::write(out_dir.join("generated.rs"), code)?;

    let fixtures = manifest.join("tests").join("fixtures");
    let code = if fixtures.is_dir() {
        codegen::generate::generate(&load(&package_dirs(&fixtures)?)?, "::pneumarm_interfaces")?
    } else {
        String::new()
    };
    std::fs::write(out_dir.join("fixtures.rs"), code)?;
    Ok(())
}

/// The `(package, <dir>/<package>/msg)` pairs of the package directories in `dir`.
fn package_dirs(dir: &Path) -> Result<Vec<(String, PathBuf)>, String> {
    let mut dirs = Vec::new();
    for entry in sorted_entries(dir)? {
        if entry.is_dir() {
            let package = entry
                .file_name()
                .and_then(|s| s.to_str())
                .ok_or_else(|| format!("{}: name is not UTF-8", entry.display()))?
                .to_string();
            let msg_dir = entry.join("msg");
            if !msg_dir.is_dir() {
                return Err(format!(
                    "{}: a package without a msg/ directory",
                    entry.display()
                ));
            }
            dirs.push((package, msg_dir));
        }
    }
    Ok(dirs)
}

/// Parses every `.msg` file of the given msg directories.
fn load(dirs: &[(String, PathBuf)]) -> Result<Vec<MessageDef>, Box<dyn std::error::Error>> {
    let mut messages = Vec::new();
    for (package, dir) in dirs {
        for path in sorted_entries(dir)? {
            let file = path.display().to_string();
            if path.extension().is_some_and(|e| e == "msg") {
                println!("cargo:rerun-if-changed={file}");
                let name = path
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .ok_or_else(|| format!("{file}: file name is not UTF-8"))?;
                let text = std::fs::read_to_string(&path).map_err(|e| ParseError {
                    file: file.clone(),
                    line: 0,
                    message: format!("cannot read: {e}"),
                })?;
                messages.push(parse_message(package, name, &file, &text)?);
            } else {
                return Err(format!(
                    "{file}: unexpected entry in a msg/ directory (only *.msg files are understood)"
                )
                .into());
            }
        }
    }
    Ok(messages)
}

fn sorted_entries(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let read = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: cannot read directory: {e}", dir.display()))?;
    let mut entries = Vec::new();
    for entry in read {
        entries.push(entry.map_err(|e| format!("{}: {e}", dir.display()))?.path());
    }
    entries.sort();
    Ok(entries)
}
