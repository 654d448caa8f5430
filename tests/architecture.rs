//! The one-way flow of docs/design.md, held by reading the source: the pure core
//! (`gear/`, `dynamics/`, `sensor/`, `analysis/`) never names `config` (config builds the
//! core's parameter structs, not the other way), and no pure module names an edge
//! (`bag`, `ros`, `dataset`, `cli`, `plot`). A `use` that breaks the cut fails here with its
//! file and line.

use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Lines of the files under `src/<rooms>` that name one of `forbidden` as a crate path.
fn offending_lines(rooms: &[&str], forbidden: &[&str]) -> Vec<String> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    for room in rooms {
        let p = src.join(room);
        if p.is_dir() {
            rust_files(&p, &mut files);
        } else {
            files.push(p.with_extension("rs"));
        }
    }
    assert!(files.len() >= rooms.len(), "no files under {rooms:?}");
    let mut found = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        for (i, line) in text.lines().enumerate() {
            for m in forbidden {
                if line.contains(&format!("crate::{m}::")) || line.contains(&format!("crate::{m};"))
                {
                    found.push(format!("{}:{}: {}", f.display(), i + 1, line.trim()));
                }
            }
        }
    }
    found
}

#[test]
fn the_core_never_imports_config() {
    let found = offending_lines(&["gear", "dynamics", "sensor", "analysis"], &["config"]);
    assert!(
        found.is_empty(),
        "the core names config:\n{}",
        found.join("\n")
    );
}

#[test]
fn no_pure_module_imports_an_edge() {
    let pure = [
        "gear",
        "dynamics",
        "sensor",
        "analysis",
        "config",
        "telemetry",
        "diagnosis",
        "study",
        "msgs",
        "description",
    ];
    let found = offending_lines(&pure, &["bag", "ros", "dataset", "cli", "plot"]);
    assert!(
        found.is_empty(),
        "a pure module names an edge:\n{}",
        found.join("\n")
    );
}
