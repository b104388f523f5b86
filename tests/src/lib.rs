//! Helpers for the end-to-end tests in `tests/tests/`: the golden message values
//! and the project's Python tools.

pub mod modules;

use std::path::PathBuf;

/// The repository root.
///
/// Cargo sets `CARGO_MANIFEST_DIR` when it runs a test, so the checkout is found at run
/// time: a test binary built by another clone into the shared target dir (and reused by
/// cargo, whose fingerprints use paths relative to the workspace) still reads this
/// clone's files.
pub fn root() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
        .join("..")
}

/// The Python of the project venv (`M2V_PYTHON`, set by scripts/setup.sh's cargo config).
pub fn python() -> PathBuf {
    std::env::var_os("M2V_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("python3"))
}

/// `msgs/tests/golden/values.json`: one case per message type.
pub fn golden_values_path() -> PathBuf {
    root().join("msgs/tests/golden/values.json")
}

/// Runs a Python script of the repo with arguments; returns stdout, failing with stderr.
pub fn run_python(script: &str, args: &[&str]) -> Result<String, String> {
    let out = std::process::Command::new(python())
        .arg(root().join(script))
        .args(args)
        .output()
        .map_err(|e| format!("running {}: {e}", python().display()))?;
    if !out.status.success() {
        return Err(format!(
            "{script} {args:?} failed: {}\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}
