//! JSON reading with the failing field named.
//!
//! `serde_json`'s own messages give a line and column ("invalid type: string \"a\", expected
//! usize at line 3 column 14") but not the field; a user with a 40-line configuration wants
//! `range_crop.start`. [`from_str`] deserialises through `serde_path_to_error`, which tracks the
//! path of the value being read, and puts it in the error's `what`:
//! `sensor.json, field range_crop.start: invalid type: …`.
//!
//! Every user-facing JSON reader of the project goes through here (configs, `scene.json`,
//! `cube_index.json`, model and calibration files), so one strictness rule holds for all:
//! unknown fields are refused by the types' `deny_unknown_fields`, and the error names the
//! file and the field.

use serde::de::DeserializeOwned;

use crate::error::{Error, Result};

/// Deserialise `text`; an error is [`Error::Json`] whose `what` is `what` followed by the path
/// of the failing field (omitted when the error is at the top level, e.g. a syntax error
/// before any field).
pub fn from_str<T: DeserializeOwned>(text: &str, what: &str) -> Result<T> {
    from_str_field(text).map_err(|(field, source)| Error::Json { what: describe(what, &field), source })
}

/// Deserialise `text`; on error, the failing field's path ("" at the top level) and the
/// `serde_json` error. For plugins with their own error types.
pub fn from_str_field<T: DeserializeOwned>(text: &str) -> std::result::Result<T, (String, serde_json::Error)> {
    let mut de = serde_json::Deserializer::from_str(text);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| (field_of(e.path()), e.into_inner()))?;
    // Trailing characters after the value are an error, as in `serde_json::from_str`.
    de.end().map_err(|e| (String::new(), e))?;
    Ok(value)
}

/// [`from_str`] for an already parsed JSON value (estimator `params`, a config's section).
pub fn from_value<T: DeserializeOwned>(value: serde_json::Value, what: &str) -> Result<T> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let field = field_of(e.path());
        Error::Json { what: describe(what, &field), source: e.into_inner() }
    })
}

/// The path as text, "" when it names no field (the top level, or only unknown segments, which
/// `serde_path_to_error` shows as `?`, e.g. for a syntax error).
fn field_of(path: &serde_path_to_error::Path) -> String {
    if path.iter().all(|s| matches!(s, serde_path_to_error::Segment::Unknown)) {
        String::new()
    } else {
        path.to_string()
    }
}

/// `what` with `, field PATH` appended when `field` is not empty.
pub fn describe(what: &str, field: &str) -> String {
    if field.is_empty() {
        what.to_string()
    } else {
        format!("{what}, field {field}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SensorConfig;

    #[test]
    fn names_the_nested_field() {
        let mut v = serde_json::to_value(SensorConfig::compact()).unwrap();
        v["range_crop"]["start"] = serde_json::Value::String("three".into());
        let e = from_str::<SensorConfig>(&v.to_string(), "sensor.json").unwrap_err().to_string();
        assert!(e.starts_with("sensor.json, field range_crop.start: invalid type"), "{e}");
    }

    #[test]
    fn names_an_array_element_and_an_unknown_field() {
        let mut v = serde_json::to_value(SensorConfig::compact()).unwrap();
        v["virtual_array"]["tx_azimuth"][1] = serde_json::Value::from("one");
        let e = from_str::<SensorConfig>(&v.to_string(), "s.json").unwrap_err().to_string();
        assert!(e.contains("field virtual_array.tx_azimuth[1]"), "{e}");
        let mut v = serde_json::to_value(SensorConfig::compact()).unwrap();
        v["range_crop"]["stat"] = serde_json::Value::from(1);
        let e = from_str::<SensorConfig>(&v.to_string(), "s.json").unwrap_err().to_string();
        assert!(e.contains("unknown field `stat`"), "{e}");
        assert!(e.contains("field range_crop"), "{e}");
    }

    #[test]
    fn syntax_errors_and_trailing_text() {
        let e = from_str::<SensorConfig>("{", "s.json").unwrap_err().to_string();
        assert!(e.starts_with("s.json: "), "{e}");
        let json = serde_json::to_string(&SensorConfig::compact()).unwrap();
        assert!(from_str::<SensorConfig>(&json, "s.json").is_ok());
        let e = from_str::<SensorConfig>(&format!("{json} x"), "s.json").unwrap_err().to_string();
        assert!(e.contains("trailing characters"), "{e}");
    }
}
