//! The range of every numeric model key, checked at load time ([`super::Model::validate`]).
//!
//! Each section states the ranges of its own keys (`RANGES` beside its `DOCS`); this module
//! joins them and checks a resolved model by walking every number of its TOML form, so that a
//! numeric key without a range cannot slip through (a unit test walks models of every kind and
//! fails on a number whose key has none). The bounds are physical: a value outside is no
//! worm, neuron or circuit anyone builds, and the extremes of the ranges still solve within the
//! solver's step budget (the property test `tests/it/model_ranges.rs` of the `undulate` crate runs
//! them). A range is one line of the error: key, value and range.

use super::{Violation, fmt_f, violation};

pub use crate::range::{Range, closed, positive};

impl Range {
    /// Whether `x` lies in the range (NaN never does).
    pub fn contains(&self, x: f64) -> bool {
        let above = if self.min_open {
            x > self.min
        } else {
            x >= self.min
        };
        above && x <= self.max
    }

    /// The range as the error states it: `between 1e-6 and 100 mV`, `greater than 0 and at most
    /// 1e4 time units`.
    pub fn describe(&self) -> String {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        let (lo, hi) = (num(self.min), num(self.max));
        match (self.min_open, self.max.is_infinite()) {
            (true, true) => format!("must be greater than {lo}{unit}"),
            (true, false) => format!("must be greater than {lo} and at most {hi}{unit}"),
            (false, true) => format!("must be at least {lo}{unit}"),
            (false, false) => format!("must be between {lo} and {hi}{unit}"),
        }
    }
}

/// A bound as an error writes it: `100`, `1e-6`, `1e12`.
fn num(x: f64) -> String {
    if x != 0.0 && (x.abs() >= 1e5 || x.abs() < 1e-3) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A value as an error writes it: as TOML reads it back (`1e20`, `5e-324`, `0.5`, `nan`).
fn value(x: f64) -> String {
    if x.is_finite() && x != 0.0 && (x.abs() >= 1e5 || x.abs() < 1e-3) {
        format!("{x:e}")
    } else {
        fmt_f(x)
    }
}

/// Every range, by the generic key of the docs (`neurons.*.alpha`, `network.edges.*.D`).
pub fn all_ranges() -> Vec<(&'static str, Range)> {
    let mut all: Vec<(&'static str, Range)> = Vec::new();
    all.extend_from_slice(super::sections::RANGES);
    all.extend_from_slice(crate::neuron::MORRIS_LECAR_RANGES);
    all.extend_from_slice(super::body::RANGES);
    all.extend_from_slice(super::environment::RANGES);
    all.extend_from_slice(super::proprioception::RANGES);
    all.extend_from_slice(super::circuit::RANGES);
    all
}

/// The range of a dotted key (`neurons.head.alpha`), if it has one.
pub fn range_of(key: &str) -> Option<Range> {
    let generic = generic_leaf(key);
    all_ranges()
        .into_iter()
        .find(|(k, _)| *k == generic)
        .map(|(_, r)| r)
}

/// Checks one value against its key's range.
pub fn check(key: &str, x: f64, r: &Range) -> Result<(), Violation> {
    if r.contains(x) {
        Ok(())
    } else {
        Err(violation(key, value(x), r.describe()))
    }
}

/// Checks every number of a model's table against its key's range, in table order. Keys
/// without a range (none, in a resolved model: see the tests) are left to the sections' own
/// checks.
pub(crate) fn check_table(table: &toml::Table) -> Result<(), Violation> {
    let ranges = all_ranges();
    let mut key = String::new();
    walk(table, &mut key, &ranges)
}

fn walk(
    table: &toml::Table,
    key: &mut String,
    ranges: &[(&'static str, Range)],
) -> Result<(), Violation> {
    for (k, v) in table {
        let len = key.len();
        if !key.is_empty() {
            key.push('.');
        }
        key.push_str(k);
        walk_value(v, key, ranges)?;
        key.truncate(len);
    }
    Ok(())
}

fn walk_value(
    v: &toml::Value,
    key: &mut String,
    ranges: &[(&'static str, Range)],
) -> Result<(), Violation> {
    let x = match v {
        toml::Value::Table(t) => return walk(t, key, ranges),
        toml::Value::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                let len = key.len();
                key.push('.');
                key.push_str(&i.to_string());
                walk_value(item, key, ranges)?;
                key.truncate(len);
            }
            return Ok(());
        }
        toml::Value::Float(x) => *x,
        toml::Value::Integer(i) => *i as f64,
        _ => return Ok(()),
    };
    let generic = generic_leaf(key);
    match ranges.iter().find(|(k, _)| *k == generic) {
        Some((_, r)) => check(key, x, r),
        None => Ok(()),
    }
}

/// The generic key of a leaf: array indices and class names as `*`; both entries of an
/// `[initial]` state (`initial.V0.1`) fall under the state's key, `initial.*`.
fn generic_leaf(key: &str) -> String {
    let g = super::generic_path(key);
    if g == "initial.*.*" {
        "initial.*".to_string()
    } else {
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;

    /// Models of every kind: the default chain, a custom network with drives, edges and
    /// initial states, Morris-Lecar classes, the elastic body with feedback.
    fn models() -> Vec<Model> {
        let custom = "[network]\ntopology = \"custom\"\n\
            [[network.neurons]]\nname = \"A\"\nclass = \"ml\"\ndrive = 0.1\npair = 0\n\
            [[network.neurons]]\nname = \"B\"\n\
            [[network.edges]]\nfrom = \"A\"\nto = \"B\"\nD = 0.1\n\
            [initial]\nA = [0.5, 0.1]\n\
            [neurons.ml]\nmodel = \"morris_lecar\"\n";
        vec![
            Model::default(),
            Model::from_toml_str(custom, "custom.toml", &[] as &[&str]).unwrap(),
            Model::from_toml_str(
                "",
                "elastic",
                &[
                    "body.mechanics=elastic",
                    "proprioception.gain=0.1",
                    "environment.c_normal=0.1",
                    "environment.c_tangential=0.01",
                ],
            )
            .unwrap(),
        ]
    }

    fn numeric_leaves(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
        match v {
            toml::Value::Table(t) => {
                for (k, x) in t {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    numeric_leaves(&key, x, out);
                }
            }
            toml::Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    numeric_leaves(&format!("{prefix}.{i}"), x, out);
                }
            }
            toml::Value::Float(_) | toml::Value::Integer(_) => out.push(prefix.to_string()),
            _ => {}
        }
    }

    #[test]
    fn every_numeric_key_has_a_range_that_holds_its_default() {
        for m in models() {
            let mut keys = Vec::new();
            numeric_leaves("", &toml::Value::Table(m.to_table()), &mut keys);
            assert!(keys.len() > 50, "{}", keys.len());
            let table = toml::Value::Table(m.to_table());
            for key in keys {
                let r = range_of(&key).unwrap_or_else(|| panic!("{key} has no range"));
                let mut v = &table;
                for p in key.split('.') {
                    v = match v {
                        toml::Value::Table(t) => &t[p],
                        toml::Value::Array(a) => &a[p.parse::<usize>().unwrap()],
                        _ => unreachable!(),
                    };
                }
                let x = v.as_float().or(v.as_integer().map(|i| i as f64)).unwrap();
                assert!(r.contains(x), "{key} = {x} outside {}", r.describe());
            }
        }
    }

    #[test]
    fn every_range_names_a_documented_key() {
        let known = crate::model::docs::known_keys();
        for (k, r) in all_ranges() {
            assert!(known.contains(&k), "{k} is no documented key");
            assert!(r.min <= r.max && !r.min.is_nan(), "{k}");
        }
    }

    #[test]
    fn a_value_outside_is_one_line_with_key_value_and_range() {
        let e = Model::from_toml_str("", "x", &["coupling.gap=1e20"]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "--set coupling.gap=1e20: coupling.gap = 1e20: must be between -100 and 100"
        );
        let e = Model::from_toml_str("", "x", &["neurons.head.epsilon=5e-324"]).unwrap_err();
        assert!(
            e.to_string()
                .contains("neurons.head.epsilon = 5e-324: must be between 1e-6 and 100"),
            "{e}"
        );
        let e = Model::from_toml_str("[initial]\nV0 = [1e9, 0.0]\n", "f.toml", &[] as &[&str])
            .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("f.toml:2: initial.V0.0 = 1e9: must be between -1000 and 1000"),
            "{e}"
        );
    }

    #[test]
    fn describe_names_the_bounds() {
        assert_eq!(
            positive(1e4, "time units").describe(),
            "must be greater than 0 and at most 10000 time units"
        );
        assert_eq!(closed(-1.0, 1.0, "").describe(), "must be between -1 and 1");
        assert_eq!(
            positive(f64::INFINITY, "").describe(),
            "must be greater than 0"
        );
        assert!(!closed(0.0, 1.0, "").contains(f64::NAN));
    }
}
