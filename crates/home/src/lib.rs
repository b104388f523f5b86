//! Where a Motion2Vec checkout's files are, found at run time, and the build id that ties
//! a binary to the sources it was built from.
//!
//! A binary never carries the path of the checkout that compiled it: the shipped model,
//! the test bags, the sample configs and the scripts are looked up when it runs, in this
//! order (the first that holds a checkout wins):
//!
//! 1. the checkout the executable lies in (`<checkout>/target/debug/m2v`);
//! 2. the directory named by `M2V_HOME`;
//! 3. the checkout the working directory lies in.
//!
//! A checkout is a directory with `models/`, `bags/` and `crates/home/Cargo.toml`; a
//! `M2V_HOME` only needs to exist (it may be an installed copy of `models/`, `bags/`, ...).
//!
//! ```
//! let dir = tempfile::tempdir().unwrap();
//! for d in ["models", "bags", "crates/home"] {
//!     std::fs::create_dir_all(dir.path().join(d)).unwrap();
//! }
//! std::fs::write(dir.path().join("crates/home/Cargo.toml"), "").unwrap();
//! let inner = dir.path().join("crates/home/src");
//! std::fs::create_dir_all(&inner).unwrap();
//! let home = m2v_home::Home::find_from(None, None, Some(&inner)).unwrap();
//! assert_eq!(home.root, dir.path());
//! assert_eq!(home.found_by, m2v_home::FoundBy::WorkingDir);
//! assert!(home.shipped_model().ends_with("models/suturing-quick"));
//! ```

use std::path::{Path, PathBuf};

/// A hash of the sources this binary was built from (every crate's `src/` and
/// `Cargo.toml`, the message definitions, the URDF, `Cargo.lock`): equal for two binaries
/// built from the same sources, different otherwise (`build.rs`).
pub const BUILD_ID: &str = env!("M2V_BUILD_ID");

/// The flag a node binary answers with its [`BUILD_ID`] on stdout (and exits 0).
pub const BUILD_ID_FLAG: &str = "--m2v-build-id";

/// The environment variable that names a home when the executable is not in a checkout.
pub const HOME_VAR: &str = "M2V_HOME";

/// Why no home was found.
#[derive(Debug, thiserror::Error)]
pub enum HomeError {
    /// Nothing found in any of the three places.
    #[error(
        "no Motion2Vec checkout found: not around the executable {exe}, {HOME_VAR} is not set, \
         and the working directory {cwd} is not inside a checkout; {what}"
    )]
    NotFound {
        /// The executable's path.
        exe: String,
        /// The working directory.
        cwd: String,
        /// What to pass instead.
        what: String,
    },
    /// A binary that cannot be run, or answers another build id than this one's.
    #[error("{exe} {detail}")]
    OtherBuild {
        /// The binary.
        exe: String,
        /// How it differs.
        detail: String,
    },
    /// `M2V_HOME` names a directory that does not exist.
    #[error("{HOME_VAR}={path} is not a directory")]
    BadVar {
        /// The value.
        path: String,
    },
}

/// Which of the three places gave the home.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FoundBy {
    /// The checkout the executable lies in.
    Executable,
    /// `M2V_HOME`.
    EnvVar,
    /// The checkout the working directory lies in.
    WorkingDir,
}

impl std::fmt::Display for FoundBy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FoundBy::Executable => "the executable's checkout",
            FoundBy::EnvVar => HOME_VAR,
            FoundBy::WorkingDir => "the working directory's checkout",
        })
    }
}

/// A checkout (or an `M2V_HOME`) and how it was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Home {
    /// Its root directory.
    pub root: PathBuf,
    /// How it was found.
    pub found_by: FoundBy,
}

/// Whether `dir` is the root of a Motion2Vec checkout.
pub fn is_checkout(dir: &Path) -> bool {
    dir.join("models").is_dir()
        && dir.join("bags").is_dir()
        && dir.join("crates/home/Cargo.toml").is_file()
}

fn checkout_above(start: &Path) -> Option<PathBuf> {
    start
        .ancestors()
        .find(|d| is_checkout(d))
        .map(Path::to_path_buf)
}

impl Home {
    /// The home of this process: its executable, `M2V_HOME`, its working directory.
    pub fn find() -> Result<Home, HomeError> {
        let exe = std::env::current_exe().ok();
        let var = std::env::var_os(HOME_VAR).map(PathBuf::from);
        let cwd = std::env::current_dir().ok();
        Home::find_from(exe.as_deref(), var.as_deref(), cwd.as_deref())
    }

    /// [`Home::find`] over given places (testable without touching the process).
    pub fn find_from(
        exe: Option<&Path>,
        var: Option<&Path>,
        cwd: Option<&Path>,
    ) -> Result<Home, HomeError> {
        // the executable's real path: a symlink on the PATH points into the checkout
        let exe_real = exe.map(|e| std::fs::canonicalize(e).unwrap_or_else(|_| e.to_owned()));
        if let Some(root) = exe_real
            .as_deref()
            .and_then(|e| e.parent())
            .and_then(checkout_above)
        {
            return Ok(Home {
                root,
                found_by: FoundBy::Executable,
            });
        }
        if let Some(v) = var.filter(|v| !v.as_os_str().is_empty()) {
            if !v.is_dir() {
                return Err(HomeError::BadVar {
                    path: v.display().to_string(),
                });
            }
            return Ok(Home {
                root: v.to_owned(),
                found_by: FoundBy::EnvVar,
            });
        }
        if let Some(root) = cwd.and_then(checkout_above) {
            return Ok(Home {
                root,
                found_by: FoundBy::WorkingDir,
            });
        }
        Err(HomeError::NotFound {
            exe: exe.map_or_else(|| "?".into(), |e| e.display().to_string()),
            cwd: cwd.map_or_else(|| "?".into(), |c| c.display().to_string()),
            what: format!("set {HOME_VAR} to a checkout, or name the file you mean"),
        })
    }

    /// A path inside the home.
    pub fn join(&self, rel: impl AsRef<Path>) -> PathBuf {
        self.root.join(rel)
    }

    /// The shipped model (`models/suturing-quick`).
    pub fn shipped_model(&self) -> PathBuf {
        self.join("models/suturing-quick")
    }

    /// The shipped test bag (`bags/suturing_B001_3fps.mcap`).
    pub fn shipped_bag(&self) -> PathBuf {
        self.join("bags/suturing_B001_3fps.mcap")
    }

    /// The sample configs (`configs/`).
    pub fn configs(&self) -> PathBuf {
        self.join("configs")
    }

    /// One line for a banner or `--help`: `ROOT (found by ...)`.
    pub fn describe(&self) -> String {
        format!("{} (found by {})", self.root.display(), self.found_by)
    }
}

/// One line for `--help`: where the defaults come from in this process.
pub fn help_line() -> String {
    match Home::find() {
        Ok(h) => format!(
            "Files of the checkout (shipped model, bags, configs, scripts): {}. Looked up at run time: the executable's checkout, then ${HOME_VAR}, then the working directory's checkout.",
            h.describe()
        ),
        Err(e) => format!(
            "Files of the checkout: none found ({e}). Looked up at run time: the executable's checkout, then ${HOME_VAR}, then the working directory's checkout."
        ),
    }
}

/// The path of a shipped file, or an error that says which flag to pass.
pub fn shipped(
    what: &str,
    flag: &str,
    pick: impl FnOnce(&Home) -> PathBuf,
) -> Result<PathBuf, HomeError> {
    match Home::find() {
        Ok(h) => Ok(pick(&h)),
        Err(HomeError::NotFound { exe, cwd, .. }) => Err(HomeError::NotFound {
            exe,
            cwd,
            what: format!("pass {flag} (the {what}), or set {HOME_VAR} to a checkout"),
        }),
        Err(e) => Err(e),
    }
}

/// What a node binary at `exe` answers to [`BUILD_ID_FLAG`], compared with this binary's
/// [`BUILD_ID`]: `Ok(())` when equal, [`HomeError::OtherBuild`] saying how otherwise.
pub fn check_same_build(exe: &Path) -> Result<(), HomeError> {
    let other = |detail: String| HomeError::OtherBuild {
        exe: exe.display().to_string(),
        detail,
    };
    let out = std::process::Command::new(exe)
        .arg(BUILD_ID_FLAG)
        .stdin(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .output()
        .map_err(|e| other(format!("cannot be run: {e}")))?;
    let theirs = String::from_utf8_lossy(&out.stdout).trim().to_owned();
    if !out.status.success() || theirs.is_empty() {
        return Err(other(format!(
            "does not answer {BUILD_ID_FLAG} (built before build ids, or not one of ours)"
        )));
    }
    if theirs != BUILD_ID {
        return Err(other(format!(
            "was built from other sources (build {theirs}; this m2v is build {BUILD_ID})"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fake_checkout(dir: &Path) {
        for d in [
            "models/suturing-quick",
            "bags",
            "crates/home",
            "target/debug",
        ] {
            std::fs::create_dir_all(dir.join(d)).unwrap();
        }
        std::fs::write(dir.join("crates/home/Cargo.toml"), "").unwrap();
    }

    #[test]
    fn order_is_executable_then_var_then_cwd() {
        let a = tempfile::tempdir().unwrap();
        let b = tempfile::tempdir().unwrap();
        fake_checkout(a.path());
        fake_checkout(b.path());
        let exe_a = a.path().join("target/debug/m2v");
        std::fs::write(&exe_a, "").unwrap();
        let outside = tempfile::tempdir().unwrap();
        let exe_out = outside.path().join("m2v");
        std::fs::write(&exe_out, "").unwrap();

        let h = Home::find_from(Some(&exe_a), Some(b.path()), Some(b.path())).unwrap();
        assert_eq!(h.found_by, FoundBy::Executable);
        assert_eq!(h.root, std::fs::canonicalize(a.path()).unwrap());

        let h = Home::find_from(Some(&exe_out), Some(b.path()), Some(a.path())).unwrap();
        assert_eq!(h.found_by, FoundBy::EnvVar);
        assert_eq!(h.root, b.path());

        let h = Home::find_from(Some(&exe_out), None, Some(&b.path().join("bags"))).unwrap();
        assert_eq!(h.found_by, FoundBy::WorkingDir);
        assert_eq!(h.root, b.path());

        let e = Home::find_from(Some(&exe_out), None, Some(outside.path()))
            .expect_err("nothing to find");
        assert!(
            e.to_string().contains("no Motion2Vec checkout found"),
            "{e}"
        );
        let e = Home::find_from(Some(&exe_out), Some(&outside.path().join("nope")), None)
            .expect_err("bad var");
        assert!(e.to_string().contains("M2V_HOME="), "{e}");
    }

    #[test]
    fn build_id_is_a_hash() {
        assert_eq!(BUILD_ID.len(), 16);
        assert!(BUILD_ID.chars().all(|c| c.is_ascii_hexdigit()));
    }
}
