//! Conversions between Rhai values and the library's types, shared by every
//! binding: points are `vec3(x, y, z)` or `[x, y, z]`, colours `[r, g, b]`
//! (a single number is a grey).

use crate::geom::DVec3;
use crate::scene::Spectrum;
use rhai::{Array, Dynamic, EvalAltResult, Position};

/// The result type of fallible bindings.
pub type RhaiResult<T> = Result<T, Box<EvalAltResult>>;

/// A Rhai runtime error carrying `message`; Rhai adds the position of the
/// call that raised it.
pub fn runtime_error(message: impl Into<String>) -> Box<EvalAltResult> {
    Box::new(EvalAltResult::ErrorRuntime(
        Dynamic::from(message.into()),
        Position::NONE,
    ))
}

/// The Rhai type name of a value, for error messages.
pub fn type_of(v: &Dynamic) -> String {
    if v.is::<DVec3>() {
        "vec3".into()
    } else if v.is_float() || v.is_int() {
        "number".into()
    } else {
        v.type_name().rsplit("::").next().unwrap_or("value").into()
    }
}

/// A number (int or float) as f64.
pub fn to_number(v: &Dynamic) -> Option<f64> {
    if let Ok(f) = v.as_float() {
        Some(f)
    } else {
        v.as_int().ok().map(|i| i as f64)
    }
}

/// A number for `what`, with an error naming it.
pub fn number(v: &Dynamic, what: &str) -> RhaiResult<f64> {
    to_number(v).ok_or_else(|| {
        runtime_error(format!(
            "expected a number for `{what}`, got {}",
            type_of(v)
        ))
    })
}

fn triple(v: &Dynamic) -> Option<[f64; 3]> {
    let a = v.read_lock::<Array>()?;
    if a.len() != 3 {
        return None;
    }
    Some([to_number(&a[0])?, to_number(&a[1])?, to_number(&a[2])?])
}

/// A point or vector for `what`: `vec3(x, y, z)` or `[x, y, z]`.
pub fn to_point(v: &Dynamic, what: &str) -> RhaiResult<DVec3> {
    if let Some(p) = v.read_lock::<DVec3>() {
        return Ok(*p);
    }
    triple(v).map(DVec3::from_array).ok_or_else(|| {
        runtime_error(format!(
            "expected a point (vec3(x, y, z) or [x, y, z]) for `{what}`, got {}",
            describe(v)
        ))
    })
}

/// An array of points for `what`.
pub fn to_points(v: &Dynamic, what: &str) -> RhaiResult<Vec<DVec3>> {
    let a = v.read_lock::<Array>().ok_or_else(|| {
        runtime_error(format!(
            "expected an array of points for `{what}`, got {}",
            type_of(v)
        ))
    })?;
    a.iter()
        .enumerate()
        .map(|(i, p)| to_point(p, &format!("{what}[{i}]")))
        .collect()
}

/// A colour for `what`: `[r, g, b]`, or one number for a grey.
pub fn to_color(v: &Dynamic, what: &str) -> RhaiResult<Spectrum> {
    if let Some(x) = to_number(v) {
        return Ok(Spectrum::splat(x));
    }
    triple(v).map(Spectrum).ok_or_else(|| {
        runtime_error(format!(
            "expected a colour [r, g, b] for `{what}`, got {}",
            describe(v)
        ))
    })
}

/// `[x, y, z]` as a Rhai array.
pub fn point_to_array(p: DVec3) -> Array {
    vec![p.x.into(), p.y.into(), p.z.into()]
}

/// `[r, g, b]` as a Rhai array.
pub fn color_to_array(c: Spectrum) -> Array {
    c.0.iter().map(|&x| Dynamic::from_float(x)).collect()
}

/// A non-negative integer id for `what`, or an error.
pub fn to_index(v: i64, what: &str) -> RhaiResult<usize> {
    usize::try_from(v).map_err(|_| {
        runtime_error(format!(
            "expected a non-negative integer for `{what}`, got {v}"
        ))
    })
}

/// A short description of a value: its type, and its length for arrays.
fn describe(v: &Dynamic) -> String {
    match v.read_lock::<Array>() {
        Some(a) => format!("an array of {} elements", a.len()),
        None => type_of(v),
    }
}
