//! Reading option maps (`#{ tolerance: 0.01, accuracy: "high" }`): every
//! binding that takes options goes through [`Options`], so an unknown key is
//! always an error listing the valid keys, and a mistyped value always says
//! what was expected for which key.
//!
//! ```ignore
//! let mut o = Options::new("global_pass", map, &["accuracy", "tolerance"])?;
//! let tol = o.number("tolerance")?.unwrap_or(0.01);
//! let acc = o.choice("accuracy", &["low", "medium", "high"])?;
//! ```

use super::convert::{RhaiResult, runtime_error, to_color, to_number, to_point, type_of};
use crate::geom::DVec3;
use crate::scene::Spectrum;
use rhai::{Array, Dynamic, Map};

/// An option map being read by the binding `call`.
#[derive(Debug)]
pub struct Options {
    call: String,
    map: Map,
}

impl Options {
    /// Checks that every key of `map` is in `valid`; the error names the
    /// unknown key, suggests the closest valid one and lists them all.
    pub fn new(call: &str, map: Map, valid: &[&str]) -> RhaiResult<Options> {
        for key in map.keys() {
            if !valid.contains(&key.as_str()) {
                let list = valid
                    .iter()
                    .map(|k| format!("`{k}`"))
                    .collect::<Vec<_>>()
                    .join(", ");
                let hint = closest(key, valid)
                    .map(|k| format!(" (did you mean `{k}`?)"))
                    .unwrap_or_default();
                return Err(runtime_error(format!(
                    "{call}: unknown option `{key}`{hint}; valid options are {list}"
                )));
            }
        }
        Ok(Options {
            call: call.to_string(),
            map,
        })
    }

    /// An empty option set (for calls made without a map).
    pub fn empty(call: &str) -> Options {
        Options {
            call: call.to_string(),
            map: Map::new(),
        }
    }

    fn error(&self, key: &str, expected: &str, got: &Dynamic) -> Box<rhai::EvalAltResult> {
        runtime_error(format!(
            "{}: expected {expected} for `{key}`, got {}",
            self.call,
            type_of(got)
        ))
    }

    /// The raw value of `key`, if present.
    pub fn dynamic(&self, key: &str) -> Option<Dynamic> {
        self.map.get(key).cloned()
    }

    /// True when `key` was given.
    pub fn has(&self, key: &str) -> bool {
        self.map.contains_key(key)
    }

    /// A number (int or float).
    pub fn number(&self, key: &str) -> RhaiResult<Option<f64>> {
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => to_number(v)
                .map(Some)
                .ok_or_else(|| self.error(key, "a number", v)),
        }
    }

    /// A number that must be finite and > 0.
    pub fn positive(&self, key: &str) -> RhaiResult<Option<f64>> {
        match self.number(key)? {
            Some(x) if !(x > 0.0 && x.is_finite()) => Err(runtime_error(format!(
                "{}: expected a positive number for `{key}`, got {x}",
                self.call
            ))),
            x => Ok(x),
        }
    }

    /// An integer.
    pub fn int(&self, key: &str) -> RhaiResult<Option<i64>> {
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => v
                .as_int()
                .map(Some)
                .map_err(|_| self.error(key, "an integer", v)),
        }
    }

    /// A boolean.
    pub fn bool(&self, key: &str) -> RhaiResult<Option<bool>> {
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => v
                .as_bool()
                .map(Some)
                .map_err(|_| self.error(key, "true or false", v)),
        }
    }

    /// A string.
    pub fn string(&self, key: &str) -> RhaiResult<Option<String>> {
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => v
                .clone()
                .into_string()
                .map(Some)
                .map_err(|_| self.error(key, "a string", v)),
        }
    }

    /// One of the strings in `choices`.
    pub fn choice(&self, key: &str, choices: &[&str]) -> RhaiResult<Option<String>> {
        let list = || {
            choices
                .iter()
                .map(|c| format!("\"{c}\""))
                .collect::<Vec<_>>()
                .join(", ")
        };
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => match v.clone().into_string() {
                Ok(s) if choices.contains(&s.as_str()) => Ok(Some(s)),
                Ok(s) => Err(runtime_error(format!(
                    "{}: `{key}` is \"{s}\"; expected one of {}",
                    self.call,
                    list()
                ))),
                Err(_) => Err(self.error(key, &format!("one of {}", list()), v)),
            },
        }
    }

    /// A point: `vec3(x, y, z)` or `[x, y, z]`.
    pub fn point(&self, key: &str) -> RhaiResult<Option<DVec3>> {
        self.map
            .get(key)
            .map(|v| to_point(v, key).map_err(|e| self.prefix(*e)))
            .transpose()
    }

    /// A colour `[r, g, b]` (or one number for a grey).
    pub fn color(&self, key: &str) -> RhaiResult<Option<Spectrum>> {
        self.map
            .get(key)
            .map(|v| to_color(v, key).map_err(|e| self.prefix(*e)))
            .transpose()
    }

    /// An array.
    pub fn array(&self, key: &str) -> RhaiResult<Option<Array>> {
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => v
                .clone()
                .try_cast::<Array>()
                .map(Some)
                .ok_or_else(|| self.error(key, "an array", v)),
        }
    }

    /// A value of a registered type `T` (named `type_name` in messages).
    pub fn typed<T: Clone + Send + Sync + 'static>(
        &self,
        key: &str,
        type_name: &str,
    ) -> RhaiResult<Option<T>> {
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => v
                .clone()
                .try_cast::<T>()
                .map(Some)
                .ok_or_else(|| self.error(key, type_name, v)),
        }
    }

    fn prefix(&self, e: rhai::EvalAltResult) -> Box<rhai::EvalAltResult> {
        match e {
            rhai::EvalAltResult::ErrorRuntime(m, p) => Box::new(rhai::EvalAltResult::ErrorRuntime(
                format!("{}: {m}", self.call).into(),
                p,
            )),
            other => Box::new(other),
        }
    }
}

/// The valid key within edit distance 2 of `key`, if any.
fn closest<'a>(key: &str, valid: &[&'a str]) -> Option<&'a str> {
    valid
        .iter()
        .map(|v| (edit_distance(key, v), *v))
        .filter(|(d, _)| *d <= 2)
        .min_by_key(|(d, _)| *d)
        .map(|(_, v)| v)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(pairs: &[(&str, Dynamic)]) -> Map {
        pairs
            .iter()
            .map(|(k, v)| ((*k).into(), v.clone()))
            .collect()
    }

    #[test]
    fn unknown_key_lists_valid_ones_and_suggests() {
        let e = Options::new(
            "global_pass",
            map(&[("tolerence", Dynamic::from_float(0.1))]),
            &["accuracy", "tolerance"],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("unknown option `tolerence`"), "{e}");
        assert!(e.contains("did you mean `tolerance`"), "{e}");
        assert!(e.contains("`accuracy`, `tolerance`"), "{e}");
    }

    #[test]
    fn type_errors_name_the_key() {
        let o = Options::new(
            "global_pass",
            map(&[("tolerance", Dynamic::from("big"))]),
            &["tolerance"],
        )
        .unwrap();
        let e = o.number("tolerance").unwrap_err().to_string();
        assert!(e.contains("expected a number for `tolerance`"), "{e}");
        let o = Options::new("f", map(&[("n", Dynamic::from_int(3))]), &["n"]).unwrap();
        assert_eq!(o.number("n").unwrap(), Some(3.0));
        assert_eq!(o.int("n").unwrap(), Some(3));
        assert_eq!(o.number("missing").unwrap(), None);
    }

    #[test]
    fn choices_are_checked() {
        let o = Options::new("f", map(&[("a", Dynamic::from("huge"))]), &["a"]).unwrap();
        let e = o.choice("a", &["low", "high"]).unwrap_err().to_string();
        assert!(e.contains("expected one of \"low\", \"high\""), "{e}");
    }

    #[test]
    fn edit_distance_is_levenshtein() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("same", "same"), 0);
    }
}
