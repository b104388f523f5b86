//! Node parameters: declared with a type, a range and a description, set from the
//! defaults, then ROS 2 YAML parameter files (`--params-file`), then `-p name:=value`,
//! validated at start and again on every set through the parameter services.
//!
//! ROS 2 YAML: a map from node names to `ros__parameters`; `/**` matches every node,
//! and nested maps flatten with `.` (`qos_overrides: {/topic: {publisher: {depth: 5}}}`
//! is `qos_overrides./topic.publisher.depth`). A key that no parameter of this node
//! declares is an error in the node's own section and ignored under `/**` (a shared
//! file holds the parameters of every node of the suite).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A parameter value (the ROS 2 parameter types the suite uses).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// `bool`.
    Bool(bool),
    /// `integer` (i64).
    Integer(i64),
    /// `double`.
    Double(f64),
    /// `string`.
    String(String),
    /// `string_array`.
    StringArray(Vec<String>),
}

impl ParamValue {
    /// From a YAML scalar or sequence of strings.
    pub fn from_yaml(y: &serde_yaml::Value) -> Result<Self, ValueError> {
        use serde_yaml::Value as Y;
        Ok(match y {
            Y::Bool(b) => Self::Bool(*b),
            Y::Number(n) => {
                if let Some(i) = n.as_i64() {
                    Self::Integer(i)
                } else if let Some(f) = n.as_f64() {
                    Self::Double(f)
                } else {
                    return Err(ValueError::Number {
                        number: n.to_string(),
                    });
                }
            }
            Y::String(s) => Self::String(s.clone()),
            Y::Null => Self::String(String::new()),
            Y::Sequence(items) => Self::StringArray(
                items
                    .iter()
                    .map(|i| match i {
                        Y::String(s) => Ok(s.clone()),
                        Y::Number(n) => Ok(n.to_string()),
                        o => Err(ValueError::ArrayItem {
                            item: format!("{o:?}"),
                        }),
                    })
                    .collect::<Result<_, _>>()?,
            ),
            Y::Mapping(_) | Y::Tagged(_) => return Err(ValueError::Map),
        })
    }

    fn type_name(&self) -> &'static str {
        match self {
            Self::Bool(_) => "bool",
            Self::Integer(_) => "integer",
            Self::Double(_) => "double",
            Self::String(_) => "string",
            Self::StringArray(_) => "string array",
        }
    }

    /// To ros2-client's value.
    pub fn to_ros(&self) -> ros2_client::ParameterValue {
        use ros2_client::ParameterValue as P;
        match self {
            Self::Bool(b) => P::Boolean(*b),
            Self::Integer(i) => P::Integer(*i),
            Self::Double(d) => P::Double(*d),
            Self::String(s) => P::String(s.clone()),
            Self::StringArray(a) => P::StringArray(a.clone()),
        }
    }

    /// From ros2-client's value (`None` for a type the suite does not use).
    pub fn from_ros(v: &ros2_client::ParameterValue) -> Option<Self> {
        use ros2_client::ParameterValue as P;
        Some(match v {
            P::Boolean(b) => Self::Bool(*b),
            P::Integer(i) => Self::Integer(*i),
            P::Double(d) => Self::Double(*d),
            P::String(s) => Self::String(s.clone()),
            P::StringArray(a) => Self::StringArray(a.clone()),
            _ => return None,
        })
    }
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Bool(b) => write!(f, "{b}"),
            Self::Integer(i) => write!(f, "{i}"),
            Self::Double(d) => write!(f, "{d}"),
            Self::String(s) => write!(f, "{s:?}"),
            Self::StringArray(a) => write!(f, "{a:?}"),
        }
    }
}

/// What values a parameter accepts.
#[derive(Debug, Clone, PartialEq)]
pub enum Range {
    /// Any value of the default's type.
    Any,
    /// An integer in `min..=max`.
    Integer {
        /// Smallest.
        min: i64,
        /// Largest.
        max: i64,
    },
    /// A finite double in `min..=max`.
    Double {
        /// Smallest.
        min: f64,
        /// Largest.
        max: f64,
    },
    /// One of these strings.
    Choice(Vec<&'static str>),
}

/// A declared parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    /// Name.
    pub name: String,
    /// Default (also gives the type).
    pub default: ParamValue,
    /// Accepted values.
    pub range: Range,
    /// Whether a set through the parameter services takes effect at run time; the others
    /// are refused there ("read-only") and set at start.
    pub dynamic: bool,
    /// One line for `--help`.
    pub description: String,
}

impl ParamSpec {
    /// A parameter set at start only.
    pub fn new(name: &str, default: ParamValue, range: Range, description: &str) -> Self {
        Self {
            name: name.to_owned(),
            default,
            range,
            dynamic: false,
            description: description.to_owned(),
        }
    }

    /// Marks it settable at run time.
    pub fn dynamic(mut self) -> Self {
        self.dynamic = true;
        self
    }

    /// Checks (and coerces: an integer is accepted for a double) a value.
    pub fn check(&self, v: &ParamValue) -> Result<ParamValue, ValueError> {
        let v = match (&self.default, v) {
            (ParamValue::Double(_), ParamValue::Integer(i)) => ParamValue::Double(*i as f64),
            (d, v) if std::mem::discriminant(d) == std::mem::discriminant(v) => v.clone(),
            (d, v) => {
                return Err(ValueError::Type {
                    name: self.name.clone(),
                    expected: d.type_name(),
                    got: v.type_name(),
                    value: v.to_string(),
                });
            }
        };
        match (&self.range, &v) {
            (Range::Integer { min, max }, ParamValue::Integer(i)) if !(min..=max).contains(&i) => {
                Err(ValueError::Range {
                    name: self.name.clone(),
                    value: i.to_string(),
                    range: format!("{min}..={max}"),
                })
            }
            (Range::Double { min, max }, ParamValue::Double(d))
                if !(d.is_finite() && (min..=max).contains(&d)) =>
            {
                Err(ValueError::Range {
                    name: self.name.clone(),
                    value: d.to_string(),
                    range: format!("{min}..={max}"),
                })
            }
            (Range::Choice(c), ParamValue::String(s)) if !c.contains(&s.as_str()) => {
                Err(ValueError::Choice {
                    name: self.name.clone(),
                    value: s.clone(),
                    choices: c.join(", "),
                })
            }
            _ => Ok(v),
        }
    }

    fn range_text(&self) -> String {
        match &self.range {
            Range::Any => String::new(),
            Range::Integer { min, max } => format!(" [{min}..={max}]"),
            Range::Double { min, max } => format!(" [{min}..={max}]"),
            Range::Choice(c) => format!(" [{}]", c.join("|")),
        }
    }
}

/// A parameter value that does not fit its declaration (or any parameter value).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ValueError {
    /// A YAML number beyond a 64-bit integer or a double.
    #[error("number {number} does not fit a 64-bit integer")]
    Number {
        /// The number as written.
        number: String,
    },
    /// A sequence item that is not a string.
    #[error("array item {item} is not a string")]
    ArrayItem {
        /// The item.
        item: String,
    },
    /// A YAML map where a value belongs.
    #[error("a map is not a parameter value")]
    Map,
    /// A map key that is not a string.
    #[error("parameter key {key} is not a string")]
    Key {
        /// The key.
        key: String,
    },
    /// A value of another type than the declaration's.
    #[error("parameter {name}: expected a {expected}, got the {got} {value}")]
    Type {
        /// The parameter.
        name: String,
        /// Its declared type.
        expected: &'static str,
        /// The type given.
        got: &'static str,
        /// The value given.
        value: String,
    },
    /// A number outside the declared range (or not finite).
    #[error("parameter {name}: {value} is out of range {range}")]
    Range {
        /// The parameter.
        name: String,
        /// The value given.
        value: String,
        /// `min..=max`.
        range: String,
    },
    /// A string that is not one of the declared choices.
    #[error("parameter {name}: {value:?} is not one of {choices}")]
    Choice {
        /// The parameter.
        name: String,
        /// The value given.
        value: String,
        /// The choices, comma separated.
        choices: String,
    },
    /// A name the node does not declare.
    #[error("no parameter {name:?} (this node has: {known})")]
    Unknown {
        /// The name given.
        name: String,
        /// The node's parameters (QoS overrides left out), comma separated.
        known: String,
    },
}

/// A bad parameter, naming where it was set.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{source_name}: {detail}")]
pub struct ParamError {
    /// `-p name:=value`, or the file (and key).
    pub source_name: String,
    /// Why.
    pub detail: String,
}

/// The validated values of a node's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    specs: Vec<ParamSpec>,
    values: BTreeMap<String, ParamValue>,
}

impl Params {
    /// The defaults.
    pub fn defaults(specs: Vec<ParamSpec>) -> Self {
        let values = specs
            .iter()
            .map(|s| (s.name.clone(), s.default.clone()))
            .collect();
        Self { specs, values }
    }

    /// The declarations.
    pub fn specs(&self) -> &[ParamSpec] {
        &self.specs
    }

    fn spec(&self, name: &str) -> Option<&ParamSpec> {
        self.specs.iter().find(|s| s.name == name)
    }

    /// Sets one value after checking it.
    pub fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ValueError> {
        let spec = self.spec(name).ok_or_else(|| ValueError::Unknown {
            name: name.to_owned(),
            known: self
                .specs
                .iter()
                .map(|s| s.name.as_str())
                .filter(|n| !n.starts_with("qos_overrides."))
                .collect::<Vec<_>>()
                .join(", "),
        })?;
        let v = spec.check(v)?;
        self.values.insert(name.to_owned(), v);
        Ok(())
    }

    /// Applies a ROS 2 YAML parameter file's sections for node `full_name` (`/ns/name`).
    pub fn apply_yaml(
        &mut self,
        file: &Path,
        text: &str,
        full_name: &str,
    ) -> Result<(), ParamError> {
        let err = |detail: String| ParamError {
            source_name: file.display().to_string(),
            detail,
        };
        let doc: serde_yaml::Value =
            serde_yaml::from_str(text).map_err(|e| err(format!("not YAML: {e}")))?;
        let serde_yaml::Value::Mapping(nodes) = doc else {
            return Err(err("expected a map of node names to ros__parameters".into()));
        };
        let base = full_name.rsplit('/').next().unwrap_or(full_name);
        let full = full_name.trim_start_matches('/');
        // `/**` first, then the node's own sections, so that the specific one wins
        let mut sections: Vec<(bool, &serde_yaml::Value)> = Vec::new();
        for (k, v) in &nodes {
            let Some(k) = k.as_str() else {
                return Err(err(format!("node key {k:?} is not a string")));
            };
            let kt = k.trim_start_matches('/');
            let wildcard = k == "/**" || k == "**";
            let own = kt == full || kt == base || kt == format!("**/{base}");
            if wildcard {
                sections.insert(0, (false, v));
            } else if own {
                sections.push((true, v));
            }
        }
        for (strict, section) in sections {
            let params = section
                .get("ros__parameters")
                .ok_or_else(|| err("a node section without ros__parameters".into()))?;
            let mut flat = Vec::new();
            flatten("", params, &mut flat).map_err(|e| err(e.to_string()))?;
            for (name, y) in flat {
                let v = ParamValue::from_yaml(y).map_err(|d| err(format!("{name}: {d}")))?;
                match self.set(&name, &v) {
                    Ok(()) => {}
                    Err(d) if !strict && self.spec(&name).is_none() => {
                        log::debug!("{}: {d} (under /**: ignored)", file.display());
                    }
                    Err(d) => return Err(err(d.to_string())),
                }
            }
        }
        Ok(())
    }

    /// Defaults, then the parameter files, then `-p`.
    pub fn resolve(
        specs: Vec<ParamSpec>,
        files: &[PathBuf],
        cli: &[(String, ParamValue)],
        full_name: &str,
    ) -> Result<Self, ParamError> {
        let mut p = Self::defaults(specs);
        for f in files {
            let text = std::fs::read_to_string(f).map_err(|e| ParamError {
                source_name: f.display().to_string(),
                detail: e.to_string(),
            })?;
            p.apply_yaml(f, &text, full_name)?;
        }
        for (k, v) in cli {
            p.set(k, v).map_err(|e| ParamError {
                source_name: format!("-p {k}:={v}"),
                detail: e.to_string(),
            })?;
        }
        Ok(p)
    }

    /// A value.
    pub fn get(&self, name: &str) -> Option<&ParamValue> {
        self.values.get(name)
    }

    /// A double (an undeclared name or another type is NaN: a programming error caught by tests).
    pub fn f64(&self, name: &str) -> f64 {
        match self.get(name) {
            Some(ParamValue::Double(d)) => *d,
            Some(ParamValue::Integer(i)) => *i as f64,
            _ => f64::NAN,
        }
    }

    /// An integer (0 for an undeclared name).
    pub fn i64(&self, name: &str) -> i64 {
        match self.get(name) {
            Some(ParamValue::Integer(i)) => *i,
            _ => 0,
        }
    }

    /// A string ("" for an undeclared name).
    pub fn str(&self, name: &str) -> &str {
        match self.get(name) {
            Some(ParamValue::String(s)) => s,
            _ => "",
        }
    }

    /// A bool (false for an undeclared name).
    pub fn bool(&self, name: &str) -> bool {
        matches!(self.get(name), Some(ParamValue::Bool(true)))
    }

    /// The parameters and their values, one per line (`--help`, the start log).
    pub fn describe(&self) -> String {
        self.specs
            .iter()
            .map(|s| {
                format!(
                    "  {} = {}{}{}\n      {}",
                    s.name,
                    self.values.get(&s.name).unwrap_or(&s.default),
                    s.range_text(),
                    if s.dynamic { " (dynamic)" } else { "" },
                    s.description
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// A ROS 2 parameters file for node `full_name` (`/ns/name`) holding every declared
    /// parameter at its current value, each under a comment with its description and
    /// range, nested at the dots of its name as rclcpp's files are (`<node>
    /// --params-template`): the params-file entry of each parameter, from its declaration.
    pub fn params_file(&self, full_name: &str) -> String {
        let mut out = format!(
            "# {full_name}: every parameter at its default, from the node's declarations\n{full_name}:\n  ros__parameters:\n"
        );
        // the nesting opened so far (path segments of the previous parameter)
        let mut open: Vec<String> = Vec::new();
        for spec in &self.specs {
            let parts: Vec<&str> = spec.name.split('.').collect();
            let (leaf, path) = parts.split_last().unwrap_or((&"", &[]));
            let common = open
                .iter()
                .zip(path.iter())
                .take_while(|(a, b)| a.as_str() == **b)
                .count();
            open.truncate(common);
            for seg in &path[common..] {
                out.push_str(&format!("{}{seg}:\n", "  ".repeat(2 + open.len())));
                open.push((*seg).to_owned());
            }
            let indent = "  ".repeat(2 + open.len());
            out.push_str(&format!(
                "{indent}# {}{}{}\n{indent}{leaf}: {}\n",
                spec.description,
                spec.range_text(),
                if spec.dynamic { " (dynamic)" } else { "" },
                self.values.get(&spec.name).unwrap_or(&spec.default)
            ));
        }
        out
    }

    /// What the node's `describe_parameters` service answers (`ros2 param describe`):
    /// each declared parameter's description, range, choices and whether it is read-only
    /// at run time.
    pub fn describer(
        &self,
    ) -> impl Fn(
        &str,
        &ros2_client::ParameterValue,
    ) -> Option<ros2_client::parameters::ParameterDescriptor>
    + Send
    + Sync
    + 'static {
        let specs = self.specs.clone();
        move |name, value| {
            use ros2_client::parameters::{NumericRange, ParameterDescriptor};
            let spec = specs.iter().find(|s| s.name == name)?;
            let (range, additional_constraints) = match &spec.range {
                Range::Any => (NumericRange::NotSpecified, String::new()),
                Range::Integer { min, max } => (
                    NumericRange::IntegerRange {
                        from_value: *min,
                        to_value: *max,
                        step: 0,
                    },
                    String::new(),
                ),
                Range::Double { min, max } => (
                    NumericRange::FloatingPointRange {
                        from_value: *min,
                        to_value: *max,
                        step: 0.0,
                    },
                    String::new(),
                ),
                Range::Choice(c) => (
                    NumericRange::NotSpecified,
                    format!("one of: {}", c.join(", ")),
                ),
            };
            Some(ParameterDescriptor {
                name: name.to_owned(),
                param_type: value.to_parameter_type(),
                description: spec.description.clone(),
                additional_constraints,
                read_only: !spec.dynamic,
                dynamic_typing: false,
                range,
            })
        }
    }

    /// A validator for ros2-client's parameter services: range checks for dynamic
    /// parameters, a refusal naming the reason for read-only ones.
    /// Until `started` is set, read-only parameters pass (their declaration at node
    /// creation goes through the validator too).
    pub fn validator(
        &self,
        started: std::sync::Arc<std::sync::atomic::AtomicBool>,
    ) -> impl Fn(&str, &ros2_client::ParameterValue) -> Result<(), String> + Send + Sync + 'static
    {
        let specs = self.specs.clone();
        move |name, value| {
            let started = started.load(std::sync::atomic::Ordering::SeqCst);
            let spec = specs
                .iter()
                .find(|s| s.name == name)
                .ok_or_else(|| format!("no parameter {name:?}"))?;
            if started && !spec.dynamic {
                return Err(format!(
                    "parameter {name} is read-only at run time: restart the node with -p {name}:=VALUE"
                ));
            }
            let v = ParamValue::from_ros(value)
                .ok_or_else(|| format!("parameter {name}: unsupported type"))?;
            spec.check(&v).map(|_| ()).map_err(|e| e.to_string())
        }
    }
}

fn flatten<'a>(
    prefix: &str,
    v: &'a serde_yaml::Value,
    out: &mut Vec<(String, &'a serde_yaml::Value)>,
) -> Result<(), ValueError> {
    match v {
        serde_yaml::Value::Mapping(m) => {
            for (k, v) in m {
                let k = match k {
                    serde_yaml::Value::String(s) => s.clone(),
                    o => {
                        return Err(ValueError::Key {
                            key: format!("{o:?}"),
                        });
                    }
                };
                let name = if prefix.is_empty() {
                    k
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&name, v, out)?;
            }
            Ok(())
        }
        _ => {
            out.push((prefix.to_owned(), v));
            Ok(())
        }
    }
}

/// A Rust type a parameter holds: the typed side of [`ParamValue`].
pub trait ParamType: Sized {
    /// As a parameter value.
    fn into_value(self) -> ParamValue;
    /// From a parameter value of its type (`None` for another type).
    fn from_value(v: &ParamValue) -> Option<Self>;
}

impl ParamType for f64 {
    fn into_value(self) -> ParamValue {
        ParamValue::Double(self)
    }
    fn from_value(v: &ParamValue) -> Option<Self> {
        match v {
            ParamValue::Double(d) => Some(*d),
            ParamValue::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }
}

impl ParamType for i64 {
    fn into_value(self) -> ParamValue {
        ParamValue::Integer(self)
    }
    fn from_value(v: &ParamValue) -> Option<Self> {
        match v {
            ParamValue::Integer(i) => Some(*i),
            _ => None,
        }
    }
}

impl ParamType for bool {
    fn into_value(self) -> ParamValue {
        ParamValue::Bool(self)
    }
    fn from_value(v: &ParamValue) -> Option<Self> {
        match v {
            ParamValue::Bool(b) => Some(*b),
            _ => None,
        }
    }
}

impl ParamType for String {
    fn into_value(self) -> ParamValue {
        ParamValue::String(self)
    }
    fn from_value(v: &ParamValue) -> Option<Self> {
        match v {
            ParamValue::String(s) => Some(s.clone()),
            _ => None,
        }
    }
}

/// A node's parameters as one typed struct, declared once: each field's name is the
/// parameter's, its doc comment the description (`--help`, `ros2 param describe`), then
/// its default, its [`Range`] and, for a parameter `ros2 param set` may change while the
/// node runs, `dynamic`. A misspelled parameter is then a compile error, not a 0 or "".
///
/// Generates the struct, `declared()` (the [`ParamSpec`]s), `read(&Params)` (the values
/// after the files and `-p`), `with_current(lookup)` (the dynamic ones' values now, the
/// others as read at start) and `NAMES`.
///
/// ```
/// use m2v_ros::params::{Params, ParamValue, Range};
/// m2v_ros::node_params! {
///     /// A node's parameters.
///     pub struct Demo {
///         /// future frames each label waits for
///         look_ahead: i64 = 0, Range::Integer { min: 0, max: 63 }, dynamic;
///         /// mean of the two cameras, or one
///         fusion: String = "mean".into(), Range::Choice(vec!["mean", "left"]);
///     }
/// }
/// let mut p = Params::defaults(Demo::declared());
/// p.set("look_ahead", &ParamValue::Integer(4)).unwrap();
/// let d = Demo::read(&p);
/// assert_eq!((d.look_ahead, d.fusion.as_str()), (4, "mean"));
/// assert!(Demo::declared()[0].dynamic && !Demo::declared()[1].dynamic);
/// // a dynamic parameter follows the node; a read-only one keeps its start value
/// let now = d.with_current(|_| Some(ParamValue::Integer(9)));
/// assert_eq!(now.look_ahead, 9);
/// assert_eq!(Demo::NAMES, ["look_ahead", "fusion"]);
/// ```
#[macro_export]
macro_rules! node_params {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $(
                $(#[doc = $doc:literal])+
                $field:ident : $ty:ty = $default:expr, $range:expr $(, $dynamic:ident)? ;
            )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $name {
            $(
                $(#[doc = $doc])+
                pub $field: $ty,
            )*
        }

        impl $name {
            /// The parameters' names, in declaration order.
            pub const NAMES: &'static [&'static str] = &[$(stringify!($field)),*];

            /// The declarations (name, default, range, description, dynamic or not).
            pub fn declared() -> Vec<$crate::params::ParamSpec> {
                vec![$(
                    {
                        let default: $ty = $default;
                        let description = [$($doc),+]
                            .iter()
                            .map(|l: &&str| l.trim())
                            .collect::<Vec<_>>()
                            .join(" ");
                        $crate::params::ParamSpec::new(
                            stringify!($field),
                            $crate::params::ParamType::into_value(default),
                            $range,
                            &description,
                        )
                        $(.$dynamic())?
                    }
                ),*]
            }

            /// The values after defaults, files and `-p` (validated by `Params`).
            pub fn read(p: &$crate::params::Params) -> Self {
                Self {
                    $(
                        $field: p
                            .get(stringify!($field))
                            .and_then(<$ty as $crate::params::ParamType>::from_value)
                            .unwrap_or_else(|| $default),
                    )*
                }
            }

            /// The dynamic parameters' values now (`lookup`: the node's current value
            /// of a name), the others as they were read at start.
            pub fn with_current(
                &self,
                lookup: impl Fn(&str) -> Option<$crate::params::ParamValue>,
            ) -> Self {
                let mut now = self.clone();
                $(
                    $crate::node_params!(@current now, lookup, $field, $ty $(, $dynamic)?);
                )*
                now
            }
        }
    };
    (@current $now:ident, $lookup:ident, $field:ident, $ty:ty, dynamic) => {
        if let Some(v) = $lookup(stringify!($field))
            .as_ref()
            .and_then(<$ty as $crate::params::ParamType>::from_value)
        {
            $now.$field = v;
        }
    };
    (@current $now:ident, $lookup:ident, $field:ident, $ty:ty) => {};
}

#[cfg(test)]
mod tests {
    use super::*;

    fn specs() -> Vec<ParamSpec> {
        vec![
            ParamSpec::new(
                "look_ahead",
                ParamValue::Integer(0),
                Range::Integer { min: 0, max: 63 },
                "frames",
            )
            .dynamic(),
            ParamSpec::new(
                "slop_s",
                ParamValue::Double(0.0),
                Range::Double { min: 0.0, max: 1.0 },
                "s",
            ),
            ParamSpec::new(
                "fusion",
                ParamValue::String("mean".into()),
                Range::Choice(vec!["mean", "left", "right"]),
                "cams",
            ),
            ParamSpec::new(
                "qos_overrides./a.publisher.depth",
                ParamValue::Integer(10),
                Range::Integer { min: 1, max: 100 },
                "depth",
            ),
        ]
    }

    #[test]
    fn describe_answers_description_range_choices_and_read_only() {
        use ros2_client::parameters::NumericRange;
        let p = Params::defaults(specs());
        let d = p.describer();
        let la = d("look_ahead", &ros2_client::ParameterValue::Integer(0));
        let la = la.expect("declared");
        assert_eq!(la.description, "frames");
        assert!(!la.read_only);
        assert!(matches!(
            la.range,
            NumericRange::IntegerRange {
                from_value: 0,
                to_value: 63,
                ..
            }
        ));
        let slop = d("slop_s", &ros2_client::ParameterValue::Double(0.0)).expect("declared");
        assert!(slop.read_only);
        assert!(matches!(
            slop.range,
            NumericRange::FloatingPointRange { to_value, .. } if to_value == 1.0
        ));
        let f = d(
            "fusion",
            &ros2_client::ParameterValue::String("mean".into()),
        )
        .expect("declared");
        assert_eq!(f.additional_constraints, "one of: mean, left, right");
        assert!(d("nope", &ros2_client::ParameterValue::Integer(1)).is_none());
    }

    #[test]
    fn yaml_then_cli_with_wildcards_and_nesting() {
        let yaml = "/**:\n  ros__parameters:\n    look_ahead: 4\n    other_nodes_key: 1\n\
                    /motion2vec/segmenter:\n  ros__parameters:\n    slop_s: 1\n    qos_overrides:\n      /a:\n        publisher:\n          depth: 5\n";
        let mut p = Params::defaults(specs());
        p.apply_yaml(Path::new("p.yaml"), yaml, "/motion2vec/segmenter")
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(p.i64("look_ahead"), 4);
        assert_eq!(p.f64("slop_s"), 1.0);
        assert_eq!(p.i64("qos_overrides./a.publisher.depth"), 5);
        p.set("look_ahead", &ParamValue::Integer(8))
            .unwrap_or_default();
        assert_eq!(p.i64("look_ahead"), 8);
    }

    #[test]
    fn the_params_file_template_reads_back_as_the_defaults() {
        let p = Params::defaults(specs());
        let text = p.params_file("/motion2vec/segmenter");
        assert!(
            text.contains("    qos_overrides:\n      /a:\n        publisher:\n"),
            "{text}"
        );
        assert!(
            text.contains("# frames [0..=63] (dynamic)\n    look_ahead: 0\n"),
            "{text}"
        );
        let mut back = Params::defaults(specs());
        back.set("look_ahead", &ParamValue::Integer(9))
            .unwrap_or_default();
        back.apply_yaml(Path::new("t.yaml"), &text, "/motion2vec/segmenter")
            .unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back, p);
    }

    #[test]
    fn bad_values_name_the_parameter_and_range() {
        let mut p = Params::defaults(specs());
        let e = p
            .set("look_ahead", &ParamValue::Integer(64))
            .err()
            .map(|e| e.to_string());
        assert!(e.is_some_and(|e| e.contains("look_ahead") && e.contains("0..=63")));
        let e = p
            .set("slop_s", &ParamValue::Double(f64::NAN))
            .err()
            .map(|e| e.to_string());
        assert!(e.is_some());
        let e = p
            .set("fusion", &ParamValue::String("both".into()))
            .err()
            .map(|e| e.to_string());
        assert!(e.is_some_and(|e| e.contains("mean, left, right")));
        let e = p
            .set("fusion", &ParamValue::Integer(1))
            .err()
            .map(|e| e.to_string());
        assert!(e.is_some_and(|e| e.contains("expected a string")));
        let e = p
            .set("nope", &ParamValue::Integer(1))
            .err()
            .map(|e| e.to_string());
        assert!(e.is_some_and(|e| e.contains("look_ahead")));
        let yaml = "segmenter:\n  ros__parameters:\n    typo: 1\n";
        let e = p
            .apply_yaml(Path::new("f.yaml"), yaml, "/motion2vec/segmenter")
            .err();
        assert!(e.is_some_and(|e| e.source_name == "f.yaml" && e.detail.contains("typo")));
    }

    #[test]
    fn the_service_validator_refuses_read_only_and_out_of_range() {
        let p = Params::defaults(specs());
        let started = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let v = p.validator(started.clone());
        assert!(v("slop_s", &ros2_client::ParameterValue::Double(0.1)).is_ok());
        started.store(true, std::sync::atomic::Ordering::SeqCst);
        use ros2_client::ParameterValue as P;
        assert!(v("look_ahead", &P::Integer(3)).is_ok());
        assert!(v("look_ahead", &P::Integer(99)).is_err());
        assert!(v("slop_s", &P::Double(0.1)).is_err_and(|e| e.contains("read-only")));
    }
}
