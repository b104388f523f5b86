//! Message definitions of types the suite does not define, found as rosbag2 finds
//! them: `share/<pkg>/msg/<Type>.msg` under each directory of `AMENT_PREFIX_PATH`, with
//! every nested type after it (a line of 80 `=`, a line `MSG: pkg/Type`, its text), the
//! `ros2msg` schema text a bag carries so that readers such as rosbags can decode it.

use std::collections::BTreeSet;
use std::path::PathBuf;

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// The directories of `AMENT_PREFIX_PATH` (empty when it is unset).
pub fn ament_prefixes() -> Vec<PathBuf> {
    std::env::var_os("AMENT_PREFIX_PATH")
        .map(|v| std::env::split_paths(&v).collect())
        .unwrap_or_default()
}

/// The nested message types a `.msg` text names (`pkg/Type`), resolving a bare `Type`
/// to `pkg` (and `Header` to `std_msgs/Header`, as ROS 2 does).
pub fn nested_types(pkg: &str, text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        let Some(ty) = line.split_whitespace().next() else {
            continue;
        };
        let Some(name) = line.split_whitespace().nth(1) else {
            continue;
        };
        if name.contains('=') || line.split_whitespace().nth(2) == Some("=") {
            continue; // a constant: primitive type only
        }
        // strip array and bound suffixes: int32[], Foo[3], string<=10, Bar[<=4]
        let base = ty.split(['[', '<']).next().unwrap_or(ty);
        if base.is_empty() || PRIMITIVES.contains(&base) {
            continue;
        }
        let full = match base.split('/').collect::<Vec<_>>()[..] {
            [p, "msg", t] => format!("{p}/{t}"),
            [p, t] => format!("{p}/{t}"),
            ["Header"] => "std_msgs/Header".to_owned(),
            [t] => format!("{pkg}/{t}"),
            _ => continue,
        };
        if !out.contains(&full) {
            out.push(full);
        }
    }
    out
}

fn find_msg(prefixes: &[PathBuf], pkg: &str, name: &str) -> Option<(PathBuf, String)> {
    prefixes.iter().find_map(|p| {
        let f = p
            .join("share")
            .join(pkg)
            .join("msg")
            .join(format!("{name}.msg"));
        std::fs::read_to_string(&f).ok().map(|t| (f, t))
    })
}

/// A message definition that cannot be put together.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DefinitionError {
    /// Not of the form `pkg/msg/Type`.
    #[error("{type_name:?} is not a message type pkg/msg/Type")]
    NotAType {
        /// The name given.
        type_name: String,
    },
    /// The type's own `.msg` file is not found.
    #[error("no {file} ({looked})")]
    Missing {
        /// `pkg/msg/Type.msg`.
        file: String,
        /// Where it was looked for.
        looked: String,
    },
    /// A type it uses is not found.
    #[error("{type_name} needs {file}, which is not found ({looked})")]
    Nested {
        /// The type asked for.
        type_name: String,
        /// `pkg/msg/Type.msg` of the nested type.
        file: String,
        /// Where it was looked for.
        looked: String,
    },
}

/// The full `ros2msg` definition of `type_name` (`pkg/msg/Type`) from the `.msg` files
/// under `prefixes`, nested types included. The error names the type that is missing
/// and where it was looked for.
pub fn definition(type_name: &str, prefixes: &[PathBuf]) -> Result<String, DefinitionError> {
    let mut parts = type_name.split('/');
    let (Some(pkg), Some("msg"), Some(name), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err(DefinitionError::NotAType {
            type_name: type_name.to_owned(),
        });
    };
    let where_ = || {
        if prefixes.is_empty() {
            "AMENT_PREFIX_PATH is not set".to_owned()
        } else {
            format!(
                "looked in share/<pkg>/msg/ of {}",
                prefixes
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
    };
    let (_, text) = find_msg(prefixes, pkg, name).ok_or_else(|| DefinitionError::Missing {
        file: format!("{pkg}/msg/{name}.msg"),
        looked: where_(),
    })?;
    let mut out = text.trim_end().to_owned();
    out.push('\n');
    let mut seen = BTreeSet::new();
    let mut todo: Vec<String> = nested_types(pkg, &text);
    todo.reverse();
    while let Some(t) = todo.pop() {
        if !seen.insert(t.clone()) {
            continue;
        }
        let (p, n) = t.split_once('/').unwrap_or(("", &t));
        let nested = match find_msg(prefixes, p, n) {
            Some((_, text)) => text,
            None => {
                // our own types carry their text
                match motion2vec_msgs::known_types()
                    .into_iter()
                    .find(|(k, _)| *k == format!("{p}/msg/{n}"))
                {
                    Some((_, full)) => full
                        .split(motion2vec_msgs::SCHEMA_SEPARATOR)
                        .next()
                        .unwrap_or("")
                        .to_owned(),
                    None => {
                        return Err(DefinitionError::Nested {
                            type_name: type_name.to_owned(),
                            file: format!("{p}/msg/{n}.msg"),
                            looked: where_(),
                        });
                    }
                }
            }
        };
        out.push_str(motion2vec_msgs::SCHEMA_SEPARATOR);
        out.push_str(&format!("\nMSG: {t}\n"));
        out.push_str(nested.trim_end());
        out.push('\n');
        for d in nested_types(p, &nested).into_iter().rev() {
            todo.push(d);
        }
    }
    Ok(out)
}

/// [`definition`] under `AMENT_PREFIX_PATH`.
pub fn definition_from_env(type_name: &str) -> Result<String, DefinitionError> {
    definition(type_name, &ament_prefixes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_types_resolve_packages_arrays_and_constants() {
        let text = "# comment\nint32 A=1\nstring B = \"x\"\nHeader header\nPoint[] pts\ngeometry_msgs/Pose pose\nfoo_msgs/msg/Baz[<=3] baz\nfloat64[3] v\nstring<=8 s\n";
        assert_eq!(
            nested_types("foo_msgs", text),
            vec![
                "std_msgs/Header",
                "foo_msgs/Point",
                "geometry_msgs/Pose",
                "foo_msgs/Baz"
            ]
        );
    }

    #[test]
    fn a_definition_has_its_nested_types_after_it() {
        let dir = std::env::temp_dir().join(format!("m2v-msgdef-{}", std::process::id()));
        let msg = dir.join("share/foo_msgs/msg");
        std::fs::create_dir_all(&msg).unwrap();
        std::fs::write(
            msg.join("Bar.msg"),
            "int32 a\nInner inner\nstd_msgs/Header h\n",
        )
        .unwrap();
        std::fs::write(msg.join("Inner.msg"), "float64[] xs\n").unwrap();
        let d = definition("foo_msgs/msg/Bar", std::slice::from_ref(&dir)).unwrap();
        assert!(d.starts_with("int32 a\nInner inner\n"), "{d}");
        assert!(d.contains("\nMSG: foo_msgs/Inner\nfloat64[] xs\n"), "{d}");
        // std_msgs/Header is not on disk here: our own text is used, with its Time
        assert!(d.contains("\nMSG: std_msgs/Header\n"), "{d}");
        assert!(d.contains("\nMSG: builtin_interfaces/Time\n"), "{d}");
        let e = definition("foo_msgs/msg/Missing", std::slice::from_ref(&dir)).unwrap_err();
        assert!(
            matches!(&e, DefinitionError::Missing { file, .. } if file == "foo_msgs/msg/Missing.msg"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
