//! Typed stage parameters. Every stage kind declares one parameter struct with
//! [`stage_params!`](crate::stage_params): each field's name, type, default and help text are
//! written once, and from that one declaration come
//! - the struct itself and its `Default`,
//! - parsing from a pipeline's TOML `params` (unknown names get a "did you mean", a wrong type
//!   an error naming the parameter), followed by the struct's own [`Check`] (ranges),
//! - the resolved TOML table that goes into the lock file and the definition hash,
//! - the documentation printed by `poecal stages`,
//! - the command-line flags of the single-stage commands (`--poses-per-set 20` for
//!   `poses_per_set`), which the binary builds from [`StageParams::docs`] (clap is the
//!   binary's: `src/cli.rs`).

use crate::text::did_you_mean;

/// One parameter, documented (for `poecal stages`).
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDoc {
    pub name: &'static str,
    pub type_name: &'static str,
    /// The default as TOML text (`-` when there is none: the value comes from elsewhere).
    pub default: String,
    pub help: &'static str,
}

/// A parameter that cannot be used: which one and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("parameter '{name}': {message}")]
pub struct ParamError {
    pub name: String,
    pub message: String,
}

impl ParamError {
    pub fn new(name: &str, message: impl Into<String>) -> Self {
        ParamError {
            name: name.to_string(),
            message: message.into(),
        }
    }
}

/// Each `(name, value)` a positive, finite number ([`crate::num::positive_finite`]), or the
/// error naming the first that is not.
pub fn positive(values: &[(&str, f64)]) -> Result<(), ParamError> {
    match values.iter().find(|(_, v)| !crate::num::positive_finite(*v)) {
        Some((name, v)) => Err(ParamError::new(
            name,
            format!("must be a positive number, got {v}"),
        )),
        None => Ok(()),
    }
}

/// The typed parameters of a stage kind (implemented by [`stage_params!`](crate::stage_params)).
pub trait StageParams: Sized + Clone + Default + std::fmt::Debug + Send + Sync + 'static {
    /// Every parameter: name, type, default, help.
    fn docs() -> Vec<ParamDoc>;
    /// From a TOML table: defaults for absent keys, errors for unknown keys and wrong types,
    /// then [`Check::check`].
    fn from_table(t: &toml::Table) -> Result<Self, ParamError>;
    /// Every parameter with its value (parameters without a value are left out).
    fn to_table(&self) -> toml::Table;
}

/// Checks of values beyond their type (ranges, combinations); `Ok` by default.
pub trait Check {
    fn check(&self) -> Result<(), ParamError> {
        Ok(())
    }
    /// Where the value of parameter `name` comes from when it is unset and has no default of
    /// its own (help texts and `poecal stages`); None: nowhere.
    fn fallback(_name: &str) -> Option<String>
    where
        Self: Sized,
    {
        None
    }
}

/// A type a parameter can have: read from and written to a TOML value.
pub trait ParamValue: Sized {
    fn from_value(v: &toml::Value) -> Result<Self, String>;
    /// None for "no value" (an unset optional parameter).
    fn to_value(&self) -> Option<toml::Value>;
}

fn found(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => format!("the string \"{s}\""),
        other => other.to_string(),
    }
}

impl ParamValue for f64 {
    fn from_value(v: &toml::Value) -> Result<Self, String> {
        match v {
            toml::Value::Float(x) => Ok(*x),
            toml::Value::Integer(x) => Ok(*x as f64),
            other => Err(format!("expected a number, found {}", found(other))),
        }
    }
    fn to_value(&self) -> Option<toml::Value> {
        Some(toml::Value::Float(*self))
    }
}

impl ParamValue for usize {
    fn from_value(v: &toml::Value) -> Result<Self, String> {
        match v {
            toml::Value::Integer(x) if *x >= 0 => Ok(*x as usize),
            other => Err(format!("expected a non-negative integer, found {}", found(other))),
        }
    }
    fn to_value(&self) -> Option<toml::Value> {
        Some(toml::Value::Integer(*self as i64))
    }
}

impl ParamValue for u64 {
    fn from_value(v: &toml::Value) -> Result<Self, String> {
        usize::from_value(v).map(|x| x as u64)
    }
    fn to_value(&self) -> Option<toml::Value> {
        Some(toml::Value::Integer(*self as i64))
    }
}

impl ParamValue for bool {
    fn from_value(v: &toml::Value) -> Result<Self, String> {
        match v {
            toml::Value::Boolean(b) => Ok(*b),
            other => Err(format!("expected true or false, found {}", found(other))),
        }
    }
    fn to_value(&self) -> Option<toml::Value> {
        Some(toml::Value::Boolean(*self))
    }
}

impl ParamValue for String {
    fn from_value(v: &toml::Value) -> Result<Self, String> {
        match v {
            toml::Value::String(s) => Ok(s.clone()),
            other => Err(format!("expected a string, found {}", found(other))),
        }
    }
    fn to_value(&self) -> Option<toml::Value> {
        Some(toml::Value::String(self.clone()))
    }
}

impl ParamValue for Vec<String> {
    fn from_value(v: &toml::Value) -> Result<Self, String> {
        match v {
            toml::Value::Array(a) => a
                .iter()
                .map(|x| match x {
                    toml::Value::String(s) => Ok(s.clone()),
                    other => Err(format!("expected a list of strings, found {}", found(other))),
                })
                .collect(),
            other => Err(format!("expected a list of strings, found {}", found(other))),
        }
    }
    fn to_value(&self) -> Option<toml::Value> {
        Some(toml::Value::Array(
            self.iter().map(|s| toml::Value::String(s.clone())).collect(),
        ))
    }
}

impl ParamValue for Vec<f64> {
    fn from_value(v: &toml::Value) -> Result<Self, String> {
        match v {
            toml::Value::Array(a) => a.iter().map(f64::from_value).collect(),
            other => Err(format!("expected a list of numbers, found {}", found(other))),
        }
    }
    fn to_value(&self) -> Option<toml::Value> {
        Some(toml::Value::Array(
            self.iter().map(|x| toml::Value::Float(*x)).collect(),
        ))
    }
}

impl<T: ParamValue> ParamValue for Option<T> {
    fn from_value(v: &toml::Value) -> Result<Self, String> {
        T::from_value(v).map(Some)
    }
    fn to_value(&self) -> Option<toml::Value> {
        self.as_ref().and_then(|x| x.to_value())
    }
}

/// Implements [`ParamValue`] for a type written as a string in TOML, through its `FromStr`
/// and a `fn(&T) -> &str` naming a value.
#[macro_export]
macro_rules! param_value_via_str {
    ($ty:ty, $name:expr) => {
        impl $crate::stages::params::ParamValue for $ty {
            fn from_value(v: &toml::Value) -> Result<Self, String> {
                match v {
                    toml::Value::String(s) => s.parse::<$ty>().map_err(|e| e.to_string()),
                    other => Err(format!("expected a string, found {other}")),
                }
            }
            fn to_value(&self) -> Option<toml::Value> {
                let f: fn(&$ty) -> &str = $name;
                Some(toml::Value::String(f(self).to_string()))
            }
        }
    };
}

/// Parses one parameter's value (used by [`stage_params!`](crate::stage_params)).
pub fn parse<T: ParamValue>(name: &str, v: &toml::Value) -> Result<T, ParamError> {
    T::from_value(v).map_err(|m| ParamError::new(name, m))
}

/// The error for a parameter the kind does not have (used by [`stage_params!`](crate::stage_params)).
pub fn unknown(name: &str, known: &[&str]) -> ParamError {
    let hint = did_you_mean(name, known.iter().copied())
        .map(|s| format!(" (did you mean '{s}'?)"))
        .unwrap_or_default();
    ParamError::new(
        name,
        format!(
            "unknown parameter{hint}; the parameters are: {}",
            if known.is_empty() {
                "none".to_string()
            } else {
                known.join(", ")
            }
        ),
    )
}

/// A value as TOML text, `-` for none.
pub fn value_text<T: ParamValue>(v: &T) -> String {
    match v.to_value() {
        Some(toml::Value::String(s)) => s,
        Some(toml::Value::Float(x)) => format!("{x:?}"),
        Some(other) => other.to_string(),
        None => "-".into(),
    }
}

/// Help text of a command-line flag: the parameter's help and its default.
pub fn cli_help<P: StageParams + Check>(name: &str, help: &str) -> String {
    match P::docs().into_iter().find(|d| d.name == name) {
        Some(d) if d.default != "-" => format!("{help} [default: {}]", d.default),
        _ => help.to_string(),
    }
}

/// Declares a stage kind's parameter struct (see the module docs).
///
/// ```ignore
/// stage_params! {
///     /// Parameters of stage `split`.
///     pub struct SplitParams {
///         verify: usize = 60 => "poses held out for verification",
///         seed: u64 = 1 => "seed of the shuffle",
///     }
/// }
/// impl Check for SplitParams {}
/// ```
#[macro_export]
macro_rules! stage_params {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $field:ident : $ty:ty = $default:expr => $help:literal ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Debug, PartialEq)]
        pub struct $name {
            $( #[doc = $help] pub $field: $ty, )*
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $( $field: $default, )* }
            }
        }

        impl $crate::stages::params::StageParams for $name {
            #[allow(unused_variables)]
            fn docs() -> Vec<$crate::stages::params::ParamDoc> {
                let d = <$name as Default>::default();
                vec![$( $crate::stages::params::ParamDoc {
                    name: stringify!($field),
                    type_name: stringify!($ty),
                    default: match $crate::stages::params::value_text(&d.$field) {
                        none if none == "-" => <$name as $crate::stages::params::Check>::fallback(stringify!($field))
                            .unwrap_or(none),
                        v => v,
                    },
                    help: $help,
                } ),*]
            }

            #[allow(unused_mut, unused_variables)]
            fn from_table(t: &toml::Table) -> Result<Self, $crate::stages::params::ParamError> {
                let known: &[&str] = &[$( stringify!($field) ),*];
                if let Some(key) = t.keys().find(|k| !known.contains(&k.as_str())) {
                    return Err($crate::stages::params::unknown(key, known));
                }
                let mut p = <$name as Default>::default();
                for (key, value) in t {
                    match key.as_str() {
                        $( stringify!($field) => p.$field = $crate::stages::params::parse(key, value)?, )*
                        _ => {}
                    }
                }
                $crate::stages::params::Check::check(&p)?;
                Ok(p)
            }

            #[allow(unused_mut)]
            fn to_table(&self) -> toml::Table {
                let mut t = toml::Table::new();
                $(
                    if let Some(v) = $crate::stages::params::ParamValue::to_value(&self.$field) {
                        t.insert(stringify!($field).to_string(), v);
                    }
                )*
                t
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    crate::stage_params! {
        /// Test parameters.
        pub struct Demo {
            count: usize = 3 => "how many",
            rate: f64 = 0.5 => "a rate in (0, 1]",
            label: Option<String> = None => "an optional label",
        }
    }

    impl Check for Demo {
        fn check(&self) -> Result<(), ParamError> {
            if !(self.rate > 0.0 && self.rate <= 1.0) {
                return Err(ParamError::new(
                    "rate",
                    format!("must be in (0, 1], got {}", self.rate),
                ));
            }
            Ok(())
        }
    }

    fn table(text: &str) -> toml::Table {
        text.parse().unwrap()
    }

    #[test]
    fn defaults_parse_and_round_trip() {
        let p = Demo::from_table(&table("count = 7\nrate = 1")).unwrap();
        assert_eq!(p.count, 7);
        assert_eq!(p.rate, 1.0);
        assert_eq!(p.label, None);
        let t = p.to_table();
        assert_eq!(t.len(), 2, "unset optional parameters are left out: {t:?}");
        assert_eq!(Demo::from_table(&t).unwrap(), p);
        let docs = Demo::docs();
        let names: Vec<&str> = docs.iter().map(|d| d.name).collect();
        assert_eq!(names, ["count", "rate", "label"]);
        assert_eq!(docs[1].default, "0.5");
        assert_eq!(docs[2].default, "-");
        assert_eq!(cli_help::<Demo>("count", "how many"), "how many [default: 3]");
    }

    #[test]
    fn errors_name_the_parameter() {
        let e = Demo::from_table(&table("cuont = 1")).unwrap_err();
        assert_eq!(e.name, "cuont");
        assert!(e.message.contains("did you mean 'count'"), "{e}");
        let e = Demo::from_table(&table("count = -2")).unwrap_err();
        assert!(
            e.to_string().contains("parameter 'count'") && e.message.contains("non-negative"),
            "{e}"
        );
        let e = Demo::from_table(&table("rate = \"fast\"")).unwrap_err();
        assert!(e.message.contains("expected a number"), "{e}");
        let e = Demo::from_table(&table("rate = 2.0")).unwrap_err();
        assert_eq!(e.name, "rate");
    }
}
