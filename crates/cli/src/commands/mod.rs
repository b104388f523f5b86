//! One module per subcommand, each with `run(args) -> Result`.

pub mod bag;
pub mod data;
#[cfg(feature = "learn")]
pub mod demo;
#[cfg(feature = "learn")]
pub mod embed;
pub mod eval;
#[cfg(feature = "learn")]
pub mod experiment;
pub mod kin;
#[cfg(feature = "learn")]
pub mod learn;
#[cfg(feature = "learn")]
pub mod model;
pub mod msgs;
#[cfg(feature = "learn")]
pub mod predict;
#[cfg(feature = "learn")]
pub mod seqmodel;
#[cfg(feature = "learn")]
pub mod suite;
#[cfg(feature = "learn")]
pub mod suite_bench;
pub mod synth;
#[cfg(feature = "learn")]
pub mod train;

/// Clap value parser: a finite number > 0 (NaN, infinities, zero and negatives refused
/// at parse time, with the flag named by clap).
pub fn positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("{s:?}: must be a finite number > 0")),
    }
}

/// `--policy offline|online` with `--look-ahead L` (online only; 0 = causal when absent):
/// how `m2v predict` and `m2v seqmodel` label frames.
#[cfg(feature = "learn")]
pub fn labelling_policy(
    policy: &str,
    look_ahead: Option<u64>,
) -> anyhow::Result<m2v_model::predict::Policy> {
    use m2v_model::predict::Policy;
    Ok(match (policy, look_ahead) {
        ("offline", None) => Policy::Offline,
        ("offline", Some(_)) => anyhow::bail!("--look-ahead applies to --policy online"),
        ("online", l) => Policy::Online(l.unwrap_or(0) as usize),
        (p, _) => anyhow::bail!("--policy {p:?}: expected offline or online"),
    })
}

/// Clap value parser: a finite number >= 0.
pub fn non_negative(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("{s:?}: must be a finite number >= 0")),
    }
}

/// Clap value parser: a probability in [0, 1] (`[semi] min_confidence`).
#[cfg(feature = "learn")]
pub fn probability(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(p) if (0.0..=1.0).contains(&p) => Ok(p),
        Ok(p) => Err(format!("{p} is not a probability (0 to 1)")),
        Err(e) => Err(e.to_string()),
    }
}

/// Clap value parser: the standard deviation of Gaussian noise on unit-vector
/// embeddings, in [0, 1] (`[segmenter] input_noise`).
#[cfg(feature = "learn")]
pub fn embedding_noise(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && (0.0..=1.0).contains(&v) => Ok(v),
        _ => Err(format!(
            "{s:?}: must be a number in [0, 1] (the embeddings are unit vectors)"
        )),
    }
}

/// Clap value parser: `KEY=VALUE`, the VALUE a TOML value (`0.4`, `true`, `"random"`)
/// or, when it reads as none, a bare string (`loss.mining=random`).
#[cfg(feature = "learn")]
pub fn toml_setting(s: &str) -> Result<(String, toml::Value), String> {
    let (key, value) = s
        .split_once('=')
        .ok_or_else(|| format!("{s:?}: expected KEY=VALUE, e.g. loss.mining=random"))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(format!("{s:?}: no KEY before the '='"));
    }
    let value = value.trim();
    let parsed = format!("v = {value}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"));
    Ok((
        key.to_string(),
        parsed.unwrap_or_else(|| toml::Value::String(value.to_string())),
    ))
}

/// Clap value parser: a frame rate in (0, 240] frames per second.
pub fn frame_rate(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 240.0 => Ok(v),
        _ => Err(format!("{s:?}: must be a frame rate in (0, 240] fps")),
    }
}

/// The largest side `WxH` flags take (pixels).
pub const MAX_SIDE: u32 = 8192;

/// Parses `WxH`, e.g. `320x240`, each side even and at most [`MAX_SIDE`].
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("{s:?}: expected WxH, e.g. 320x240"))?;
    let w: u32 = w.parse().map_err(|_| format!("{s:?}: bad width"))?;
    let h: u32 = h.parse().map_err(|_| format!("{s:?}: bad height"))?;
    if w == 0 || h == 0 || w % 2 == 1 || h % 2 == 1 {
        return Err(format!("{s:?}: width and height must be even and non-zero"));
    }
    // 8K UHD is 7680x4320: beyond, a frame is no video a user has
    if w > MAX_SIDE || h > MAX_SIDE {
        return Err(format!(
            "{s:?}: width and height must be at most {MAX_SIDE} (8K video is 7680x4320)"
        ));
    }
    Ok((w, h))
}

/// Refuses, before any work, an output that already exists ([`write_new`] would refuse
/// it only after the work).
pub fn refuse_existing(path: Option<&std::path::Path>) -> anyhow::Result<()> {
    match path {
        Some(p) if p.exists() => anyhow::bail!(
            "{}: already exists (refusing to overwrite an existing file)",
            p.display()
        ),
        _ => Ok(()),
    }
}

/// Writes a new file; an existing one is never overwritten (an error says so).
pub fn write_new(path: &std::path::Path, text: &str) -> anyhow::Result<()> {
    use std::io::Write as _;
    let mut f = std::fs::File::options()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                anyhow::anyhow!(
                    "{}: already exists (refusing to overwrite an existing file)",
                    path.display()
                )
            } else {
                anyhow::anyhow!("{}: {e}", path.display())
            }
        })?;
    f.write_all(text.as_bytes())
        .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))
}

/// `given`, or the shipped model of the checkout found at run time (`m2v_home`).
#[cfg(feature = "learn")]
pub fn model_or_shipped(given: Option<&std::path::Path>) -> anyhow::Result<std::path::PathBuf> {
    match given {
        Some(m) => Ok(m.to_owned()),
        None => Ok(m2v_home::shipped(
            "model directory",
            "--model DIR",
            m2v_home::Home::shipped_model,
        )?),
    }
}

/// `given`, or the shipped test bag of the checkout found at run time (`m2v_home`).
#[cfg(feature = "learn")]
pub fn bag_or_shipped(given: Option<&std::path::Path>) -> anyhow::Result<std::path::PathBuf> {
    match given {
        Some(b) => Ok(b.to_owned()),
        None => Ok(m2v_home::shipped(
            "bag",
            "--bag FILE",
            m2v_home::Home::shipped_bag,
        )?),
    }
}

/// The project venv's Python (scripts/setup.sh), else `python3`.
pub fn project_python() -> String {
    let cache = std::env::var_os("M2V_CACHE")
        .map(std::path::PathBuf::from)
        .or_else(|| {
            std::env::var_os("HOME").map(|h| std::path::PathBuf::from(h).join(".cache/motion2vec"))
        });
    cache
        .map(|c| c.join("venv-py/bin/python"))
        .filter(|p| p.exists())
        .map_or_else(|| "python3".to_owned(), |p| p.display().to_string())
}

/// The Python a command runs a project script with: `--python`, else `$M2V_PYTHON`,
/// else [`project_python`].
pub fn python_for(flag: Option<&str>) -> String {
    flag.map(str::to_owned)
        .or_else(|| std::env::var("M2V_PYTHON").ok())
        .unwrap_or_else(project_python)
}

/// A file of the checkout found at run time (a script, a sample config), or an error that
/// says where it was looked for.
pub fn home_file(rel: &str) -> anyhow::Result<std::path::PathBuf> {
    let home = m2v_home::Home::find()?;
    let p = home.join(rel);
    if !p.exists() {
        anyhow::bail!("{} not found in {}", rel, home.describe());
    }
    Ok(p)
}

/// Runs the suite once (`m2v suite`, `m2v demo`): its report on stdout, the summary as
/// JSON where `cfg.json` says, and exit 1 when labels were lost.
#[cfg(feature = "learn")]
pub fn run_and_report(cfg: &m2v_suite::suite::SuiteConfig) -> anyhow::Result<()> {
    let summary = m2v_ros::runtime::runtime()?.block_on(m2v_suite::suite::run_suite(cfg))?;
    print!("{}", summary.report());
    if let Some(j) = &cfg.json {
        write_new(j, &(serde_json::to_string_pretty(&summary)? + "\n"))?;
        println!("summary: {}", j.display());
    }
    if !summary.complete {
        anyhow::bail!(
            "the suite did not complete: {} of {} expected stereo pairs labelled (exit 1); by stage: {}",
            summary.segments,
            summary.expected_labels,
            summary
                .lost
                .as_ref()
                .map_or_else(|| "not counted".to_owned(), |l| l.stages())
        );
    }
    Ok(())
}
