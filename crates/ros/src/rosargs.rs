//! ROS 2 command-line arguments, parsed as rcl does: everything between `--ros-args`
//! and `--` (or the end) is `-p name:=value` / `--param`, `--params-file FILE`,
//! `-r from:=to` / `--remap` (with the special `__ns` and `__node`), `--log-level L`
//! (also `--log-level name:=L`), `--enable-rosout-logs` / `--disable-rosout-logs`.
//! Values are YAML, as in ROS 2: `-p rate_hz:=3.0`, `-p fusion:=left`, `-p x:=[1, 2]`.

use crate::params::ParamValue;
use std::path::PathBuf;

/// A bad command line, naming the argument.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("command line: {arg:?}: {detail}")]
pub struct ArgError {
    /// The argument at fault.
    pub arg: String,
    /// Why.
    pub detail: String,
}

/// The parsed ROS arguments.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `-p name:=value`, in order (later wins).
    pub params: Vec<(String, ParamValue)>,
    /// `--params-file FILE`, in order (later wins; `-p` wins over every file).
    pub params_files: Vec<PathBuf>,
    /// `-r from:=to` topic remappings.
    pub remaps: Vec<(String, String)>,
    /// `-r __node:=name`.
    pub node_name: Option<String>,
    /// `-r __ns:=/ns`.
    pub namespace: Option<String>,
    /// `--log-level`.
    pub log_level: Option<String>,
    /// `--disable-rosout-logs`.
    pub rosout_disabled: bool,
    /// Arguments outside `--ros-args` (the node's own).
    pub other: Vec<String>,
}

fn split_assign(arg: &str, what: &str) -> Result<(String, String), ArgError> {
    let (k, v) = arg.split_once(":=").ok_or_else(|| ArgError {
        arg: arg.to_owned(),
        detail: format!("{what} must be NAME:=VALUE"),
    })?;
    if k.is_empty() {
        return Err(ArgError {
            arg: arg.to_owned(),
            detail: format!("{what} has an empty name"),
        });
    }
    Ok((k.to_owned(), v.to_owned()))
}

/// Parses a YAML value of `-p name:=value`.
pub fn parse_value(arg: &str, text: &str) -> Result<ParamValue, ArgError> {
    let y: serde_yaml::Value = serde_yaml::from_str(text).map_err(|e| ArgError {
        arg: arg.to_owned(),
        detail: format!("value {text:?} is not YAML: {e}"),
    })?;
    ParamValue::from_yaml(&y).map_err(|e| ArgError {
        arg: arg.to_owned(),
        detail: e.to_string(),
    })
}

impl RosArgs {
    /// Parses the arguments after the program name.
    pub fn parse<I, S>(args: I) -> Result<Self, ArgError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut out = RosArgs::default();
        let mut it = args.into_iter().map(Into::into).peekable();
        let mut in_ros = false;
        let need = |flag: &str, v: Option<String>| {
            v.ok_or_else(|| ArgError {
                arg: flag.to_owned(),
                detail: "needs a value".into(),
            })
        };
        while let Some(a) = it.next() {
            if !in_ros {
                if a == "--ros-args" {
                    in_ros = true;
                } else {
                    out.other.push(a);
                }
                continue;
            }
            match a.as_str() {
                "--ros-args" => {}
                "--" => in_ros = false,
                "-p" | "--param" => {
                    let v = need(&a, it.next())?;
                    let (k, val) = split_assign(&v, "a parameter")?;
                    out.params.push((k, parse_value(&v, &val)?));
                }
                "--params-file" => out.params_files.push(need(&a, it.next())?.into()),
                "-r" | "--remap" => {
                    let v = need(&a, it.next())?;
                    let (k, to) = split_assign(&v, "a remapping")?;
                    match k.as_str() {
                        "__node" | "__name" => out.node_name = Some(to),
                        "__ns" => {
                            if !to.starts_with('/') {
                                return Err(ArgError {
                                    arg: v,
                                    detail: "a namespace must be absolute (start with /)".into(),
                                });
                            }
                            out.namespace = Some(to);
                        }
                        _ if k.contains(':') && !k.starts_with("rosservice") => {
                            // node-targeted `node:from:=to`: keep only the part after the node
                            let (_, from) = k.split_once(':').unwrap_or(("", &k));
                            out.remaps.push((from.to_owned(), to));
                        }
                        _ => out.remaps.push((k, to)),
                    }
                }
                "--log-level" => {
                    let v = need(&a, it.next())?;
                    let level = v.rsplit_once(":=").map_or(v.as_str(), |(_, l)| l);
                    let level = level.to_ascii_lowercase();
                    if !["debug", "info", "warn", "error", "fatal"].contains(&level.as_str()) {
                        return Err(ArgError {
                            arg: v,
                            detail: "log level must be debug, info, warn, error or fatal".into(),
                        });
                    }
                    out.log_level = Some(level);
                }
                "--enable-rosout-logs" => out.rosout_disabled = false,
                "--disable-rosout-logs" => out.rosout_disabled = true,
                "--enable-stdout-logs"
                | "--disable-stdout-logs"
                | "--enable-external-lib-logs"
                | "--disable-external-lib-logs" => {}
                "-e" | "--enclave" => {
                    let _ = need(&a, it.next())?;
                    log::warn!("{a}: enclaves (SROS 2) are not supported: ignored");
                }
                _ => {
                    return Err(ArgError {
                        arg: a,
                        detail: "unknown ROS argument (have: -p, --params-file, -r, --log-level, --enable/--disable-rosout-logs)".into(),
                    });
                }
            }
        }
        Ok(out)
    }

    /// Applies the remappings to an absolute topic name (relative `from` names resolve
    /// against `namespace`).
    pub fn resolve_topic(&self, topic: &str, namespace: &str) -> String {
        let abs = |n: &str| {
            if n.starts_with('/') {
                n.to_owned()
            } else if let Some(rest) = n.strip_prefix("~/") {
                format!("{}/{rest}", namespace.trim_end_matches('/'))
            } else {
                format!("{}/{n}", namespace.trim_end_matches('/'))
            }
        };
        let mut out = topic.to_owned();
        for (from, to) in &self.remaps {
            if abs(from) == topic {
                out = abs(to);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_ros2_conventions() {
        let a = RosArgs::parse([
            "--foo",
            "--ros-args",
            "-p",
            "look_ahead:=8",
            "--param",
            "fusion:=left",
            "-p",
            "slop_s:=0.01",
            "--params-file",
            "p.yaml",
            "-r",
            "__ns:=/robot1",
            "-r",
            "__node:=seg2",
            "-r",
            "/motion2vec/segment:=/out/seg",
            "-r",
            "seg2:embedding:=/e",
            "--log-level",
            "DEBUG",
            "--",
            "tail",
        ])
        .unwrap_or_default();
        assert_eq!(a.other, ["--foo", "tail"]);
        assert_eq!(a.params[0], ("look_ahead".into(), ParamValue::Integer(8)));
        assert_eq!(
            a.params[1],
            ("fusion".into(), ParamValue::String("left".into()))
        );
        assert_eq!(a.params[2], ("slop_s".into(), ParamValue::Double(0.01)));
        assert_eq!(a.params_files, [PathBuf::from("p.yaml")]);
        assert_eq!(a.namespace.as_deref(), Some("/robot1"));
        assert_eq!(a.node_name.as_deref(), Some("seg2"));
        assert_eq!(a.log_level.as_deref(), Some("debug"));
        assert_eq!(
            a.resolve_topic("/motion2vec/segment", "/robot1"),
            "/out/seg"
        );
        assert_eq!(a.resolve_topic("/robot1/embedding", "/robot1"), "/e");
        assert_eq!(a.resolve_topic("/other", "/robot1"), "/other");
    }

    #[test]
    fn bad_arguments_name_themselves() {
        let e = RosArgs::parse(["--ros-args", "-p", "look_ahead=8"]).err();
        assert!(e.is_some_and(|e| e.arg == "look_ahead=8" && e.detail.contains(":=")));
        let e = RosArgs::parse(["--ros-args", "-p"]).err();
        assert!(e.is_some_and(|e| e.arg == "-p"));
        let e = RosArgs::parse(["--ros-args", "--bogus"]).err();
        assert!(e.is_some_and(|e| e.arg == "--bogus"));
        let e = RosArgs::parse(["--ros-args", "-r", "__ns:=relative"]).err();
        assert!(e.is_some_and(|e| e.detail.contains("absolute")));
    }
}
