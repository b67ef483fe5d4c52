//! Field checks shared by every parameter struct of the core and the plugins.
//!
//! Each helper checks one property of one named field and returns the value on success, or an
//! [`Error::InvalidParams`] naming the field (dotted path, e.g. `"cfar2d.train_range"`) and
//! saying what was required and what was found. Integer arithmetic that sizes a window, a crop
//! or a buffer goes through the `checked_*` helpers, so a value near `usize::MAX` is a typed
//! error at construction instead of a wrap-around and a panic later on slice indexing.
//!
//! ```
//! use radar_ogm::check;
//! let sigma = check::positive("ism.occupied_sigma_bins", 2.0f32).unwrap();
//! assert_eq!(sigma, 2.0);
//! let err = check::checked_add("cfar2d.train_range + cfar2d.guard_range", usize::MAX, 1).unwrap_err();
//! assert!(err.to_string().contains("cfar2d.train_range"));
//! ```

use std::ops::Range;

use crate::error::{Error, Result};

fn invalid(field: &str, reason: String) -> Error {
    Error::InvalidParams { field: field.into(), reason }
}

/// `value` is finite (not NaN, not ±∞).
pub fn finite<T: Copy + Into<f64>>(field: &str, value: T) -> Result<T> {
    let v: f64 = value.into();
    if v.is_finite() {
        Ok(value)
    } else {
        Err(invalid(field, format!("must be a finite number, got {v}")))
    }
}

/// Every value of `values` is finite; the error names the first offender's index.
pub fn all_finite<T: Copy + Into<f64>>(field: &str, values: &[T]) -> Result<()> {
    match values.iter().enumerate().find(|(_, v)| !(**v).into().is_finite()) {
        None => Ok(()),
        Some((i, &v)) => Err(invalid(&format!("{field}[{i}]"), format!("must be a finite number, got {}", v.into()))),
    }
}

/// `value` is finite and > 0.
pub fn positive<T: Copy + Into<f64>>(field: &str, value: T) -> Result<T> {
    let v: f64 = value.into();
    if v.is_finite() && v > 0.0 {
        Ok(value)
    } else {
        Err(invalid(field, format!("must be a finite number > 0, got {v}")))
    }
}

/// `value` is finite and < 0.
pub fn negative<T: Copy + Into<f64>>(field: &str, value: T) -> Result<T> {
    let v: f64 = value.into();
    if v.is_finite() && v < 0.0 {
        Ok(value)
    } else {
        Err(invalid(field, format!("must be a finite number < 0, got {v}")))
    }
}

/// `value` is finite and ≥ 0.
pub fn non_negative<T: Copy + Into<f64>>(field: &str, value: T) -> Result<T> {
    let v: f64 = value.into();
    if v.is_finite() && v >= 0.0 {
        Ok(value)
    } else {
        Err(invalid(field, format!("must be a finite number ≥ 0, got {v}")))
    }
}

/// `value` is finite and in the closed interval [`min`, `max`].
pub fn in_range<T: Copy + Into<f64>>(field: &str, value: T, min: f64, max: f64) -> Result<T> {
    let v: f64 = value.into();
    if v.is_finite() && v >= min && v <= max {
        Ok(value)
    } else {
        Err(invalid(field, format!("must be a finite number in [{min}, {max}], got {v}")))
    }
}

/// `value` is finite and in the open interval (`min`, `max`) (e.g. a probability in (0, 1)).
pub fn in_open_range<T: Copy + Into<f64>>(field: &str, value: T, min: f64, max: f64) -> Result<T> {
    let v: f64 = value.into();
    if v.is_finite() && v > min && v < max {
        Ok(value)
    } else {
        Err(invalid(field, format!("must be a finite number in ({min}, {max}), got {v}")))
    }
}

/// `value` is finite and in the half-open interval (`min`, `max`].
pub fn in_left_open_range<T: Copy + Into<f64>>(field: &str, value: T, min: f64, max: f64) -> Result<T> {
    let v: f64 = value.into();
    if v.is_finite() && v > min && v <= max {
        Ok(value)
    } else {
        Err(invalid(field, format!("must be a finite number in ({min}, {max}], got {v}")))
    }
}

/// `lo` and `hi` are finite and `lo ≤ hi` (`strict`: `lo < hi`); `field` names the pair.
pub fn ordered<T: Copy + Into<f64>>(field: &str, lo: T, hi: T, strict: bool) -> Result<(T, T)> {
    let (l, h): (f64, f64) = (lo.into(), hi.into());
    let ok = l.is_finite() && h.is_finite() && if strict { l < h } else { l <= h };
    if ok {
        Ok((lo, hi))
    } else {
        let rel = if strict { "<" } else { "≤" };
        Err(invalid(field, format!("needs finite bounds with min {rel} max, got [{l}, {h}]")))
    }
}

/// An integer count is ≥ 1.
pub fn at_least_one(field: &str, value: usize) -> Result<usize> {
    if value >= 1 {
        Ok(value)
    } else {
        Err(invalid(field, "must be ≥ 1, got 0".into()))
    }
}

/// An integer is in the closed interval [`min`, `max`] (use it to bound sizes, iterations and
/// counts, so a configuration cannot ask for unbounded work or memory).
pub fn int_in_range(field: &str, value: usize, min: usize, max: usize) -> Result<usize> {
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(invalid(field, format!("must be in {min}..={max}, got {value}")))
    }
}

/// An integer is odd.
pub fn odd(field: &str, value: usize) -> Result<usize> {
    if value % 2 == 1 {
        Ok(value)
    } else {
        Err(invalid(field, format!("must be odd, got {value}")))
    }
}

/// An integer is even.
pub fn even(field: &str, value: usize) -> Result<usize> {
    if value % 2 == 0 {
        Ok(value)
    } else {
        Err(invalid(field, format!("must be even, got {value}")))
    }
}

/// A list is not empty.
pub fn non_empty<'a, T>(field: &str, values: &'a [T]) -> Result<&'a [T]> {
    if values.is_empty() {
        Err(invalid(field, "must not be empty".into()))
    } else {
        Ok(values)
    }
}

/// A string is not empty (after trimming white space).
pub fn non_empty_str<'a>(field: &str, value: &'a str) -> Result<&'a str> {
    if value.trim().is_empty() {
        Err(invalid(field, "must not be empty".into()))
    } else {
        Ok(value)
    }
}

/// `a + b` without wrap-around; `field` names the sum (e.g. `"train_range + guard_range"`).
pub fn checked_add(field: &str, a: usize, b: usize) -> Result<usize> {
    a.checked_add(b).ok_or_else(|| invalid(field, format!("{a} + {b} overflows ({} is the largest size)", usize::MAX)))
}

/// `a · b` without wrap-around; `field` names the product.
pub fn checked_mul(field: &str, a: usize, b: usize) -> Result<usize> {
    a.checked_mul(b).ok_or_else(|| invalid(field, format!("{a} × {b} overflows ({} is the largest size)", usize::MAX)))
}

/// The product of `dims` without wrap-around (an element count); `field` names the shape.
pub fn checked_product(field: &str, dims: &[usize]) -> Result<usize> {
    dims.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d)).ok_or_else(|| {
        invalid(field, format!("the element count of {dims:?} overflows ({} is the largest size)", usize::MAX))
    })
}

/// `2·half + 1`, the length of a symmetric window of half-size `half`, without wrap-around.
pub fn window_len(field: &str, half: usize) -> Result<usize> {
    half.checked_mul(2)
        .and_then(|v| v.checked_add(1))
        .ok_or_else(|| invalid(field, format!("window of half-size {half} overflows")))
}

/// `start .. start + len` lies inside `0 .. total` (a crop of an axis of `total` elements), with
/// `len ≥ 1` and no wrap-around; returns the range.
pub fn crop(field: &str, start: usize, len: usize, total: usize) -> Result<Range<usize>> {
    if len == 0 {
        return Err(invalid(&format!("{field}.len"), "must be ≥ 1, got 0".into()));
    }
    match start.checked_add(len) {
        Some(end) if end <= total => Ok(start..end),
        Some(end) => Err(invalid(field, format!("{start}..{end} exceeds the axis length {total}"))),
        None => Err(invalid(field, format!("start {start} + len {len} overflows (axis length {total})"))),
    }
}

/// A size (`value`, in the unit `unit`) does not exceed `limit`: refuses configurations that
/// would imply unbounded memory or work, with the figure and the limit.
pub fn at_most(field: &str, value: usize, limit: usize, unit: &str) -> Result<usize> {
    if value <= limit {
        Ok(value)
    } else {
        Err(invalid(field, format!("{value} {unit} exceeds the limit of {limit} {unit}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(e: Error) -> String {
        match e {
            Error::InvalidParams { field, .. } => field,
            other => panic!("expected InvalidParams, got {other:?}"),
        }
    }

    #[test]
    fn floats() {
        assert_eq!(positive("a", 1.5f64).unwrap(), 1.5);
        assert_eq!(field_of(positive("a", 0.0f64).unwrap_err()), "a");
        assert!(positive("a", f64::NAN).is_err());
        assert!(positive("a", f32::INFINITY).is_err());
        assert!(non_negative("b", 0.0f32).is_ok());
        assert!(non_negative("b", -1e-9f64).is_err());
        assert!(negative("c", -0.4f32).is_ok());
        assert!(negative("c", 0.0f32).is_err());
        assert!(in_range("d", 1.0f64, 1.0, 2.0).is_ok());
        assert!(in_range("d", 2.0001f64, 1.0, 2.0).is_err());
        assert!(in_open_range("p", 1.0f64, 0.0, 1.0).is_err());
        assert!(in_open_range("p", 0.5f64, 0.0, 1.0).is_ok());
        assert!(in_left_open_range("s", 0.0f64, 0.0, 1.0).is_err());
        assert!(in_left_open_range("s", 1.0f64, 0.0, 1.0).is_ok());
        assert!(ordered("h", 1.0f64, 1.0, false).is_ok());
        assert!(ordered("h", 1.0f64, 1.0, true).is_err());
        assert!(ordered("h", f64::NAN, 1.0, false).is_err());
        assert_eq!(field_of(all_finite("v", &[1.0f32, f32::NAN]).unwrap_err()), "v[1]");
    }

    #[test]
    fn integers() {
        assert!(at_least_one("n", 0).is_err());
        assert!(odd("k", 3).is_ok() && odd("k", 4).is_err());
        assert!(even("k", 4).is_ok() && even("k", 3).is_err());
        assert!(int_in_range("i", 5, 1, 4).is_err());
        assert!(non_empty::<u8>("l", &[]).is_err());
        assert!(non_empty_str("s", "  ").is_err());
        assert!(at_most("m", 11, 10, "bytes").unwrap_err().to_string().contains("limit of 10 bytes"));
    }

    #[test]
    fn arithmetic_does_not_wrap() {
        assert_eq!(checked_add("t + g", 2, 3).unwrap(), 5);
        assert_eq!(field_of(checked_add("t + g", usize::MAX, 1).unwrap_err()), "t + g");
        assert!(checked_mul("a × b", usize::MAX, 2).is_err());
        assert!(checked_product("shape", &[1 << 40, 1 << 40]).is_err());
        assert_eq!(checked_product("shape", &[]).unwrap(), 1);
        assert_eq!(window_len("w", 10).unwrap(), 21);
        assert_eq!(window_len("w", usize::MAX / 2).unwrap(), usize::MAX);
        assert!(window_len("w", usize::MAX / 2 + 1).is_err());
        assert_eq!(crop("crop", 2, 3, 5).unwrap(), 2..5);
        assert!(crop("crop", 3, 3, 5).is_err());
        assert!(crop("crop", usize::MAX - 1, 3, 5).is_err());
        assert_eq!(field_of(crop("crop", 0, 0, 5).unwrap_err()), "crop.len");
    }
}
