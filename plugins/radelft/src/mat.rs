//! MATLAB `.mat` readers for the devkit's `RadarCubes/` files (radelft.md §5).
//!
//! | file | variable | class | MATLAB shape | here |
//! |---|---|---|---|---|
//! | `Pow_Frame_<n>.mat` | `radarCube` | single (double accepted) | [R, D, A] = [500, 128, 240] | [`RdaCube`] (R, D, A) |
//! | `Ele_Frame_<n>.mat` | `elevationIndex` | uint8, 1-based | [R, D, A] | `Array3<u8>` (R, D, A) |
//! | `DopFold_Frame_<n>.mat` | `dopplerFold` | int16, 1-based unwrapped | [R, D] | `Array2<i16>` (R, D) |
//! | `timestamps.mat` | `unixDateTime` | double, s (Unix) | [1, N] or [N, 1] | `Vec<f64>` |
//!
//! MATLAB arrays are **column-major**: element (r, d, a) (0-based) of a [R, D, A] array is at
//! linear index r + R·(d + D·a); [`RdaCube`] is row-major (A fastest), so the readers transpose.
//!
//! # Format and the `matfile` crate
//!
//! The devkit writes with MATLAB's default `save` (v7): a 128-byte header, then one
//! zlib-compressed `miCOMPRESSED` element per variable. The [`matfile`] crate (0.5) reads these
//! (checked on scipy `savemat(..., do_compression=True)` output and on the test suite's own
//! MATLAB v5 writer, for single, double, uint8 and int16 arrays), so it does the parsing. Around
//! it this module adds what a dataset reader needs and `matfile` does not give:
//!
//! * **v7.3 (HDF5)** files are recognised — header text `MATLAB 7.3 MAT-file` or the HDF5
//!   signature at byte 0 or 512 — and refused with "not supported, re-save as v7";
//! * a **structural walk** of the top-level elements before parsing, so that a truncated file
//!   (an element declaring more bytes than remain) is a [`RadelftError::MatTruncated`] naming the
//!   byte offsets, rather than an opaque parse error;
//! * typed errors naming the file for a missing variable (listing the variables found), a wrong
//!   shape or class, and out-of-domain values.
//!
//! Only numeric arrays are read (what the devkit writes); `matfile` skips other classes.

use std::path::Path;

use matfile::{Array, MatFile, NumericData};
use ndarray::{Array2, Array3};

use radar_ogm::{PolarGeometry, RdaCube};

use crate::error::RadelftError;

/// Accepted names of the Pow cube variable.
pub const POW_VARIABLES: &[&str] = &["radarCube"];
/// Accepted names of the elevation-index variable.
pub const ELE_VARIABLES: &[&str] = &["elevationIndex"];
/// Accepted names of the Doppler-fold variable.
pub const DOPFOLD_VARIABLES: &[&str] = &["dopplerFold"];
/// Accepted names of the timestamp variable of `timestamps.mat`: the devkit's `unixDateTime`
/// (radelft.md §5); how the file was produced is not in the repo (§10.2), so the obvious
/// alternatives are accepted too.
pub const TIMESTAMP_VARIABLES: &[&str] = &["unixDateTime", "timestamps", "timestamp"];
/// Largest elevation index accepted: 34 bins in data v5, 44 in older data (radelft.md §0).
pub const MAX_ELEVATION_INDEX: u8 = 44;

const HDF5_SIGNATURE: &[u8; 8] = b"\x89HDF\r\n\x1a\n";
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;

/// Read and parse a MATLAB v5/v7 `.mat` file (checks in the module docs).
pub fn read_mat(path: &Path) -> Result<MatFile, RadelftError> {
    let bytes = std::fs::read(path).map_err(|source| RadelftError::Io { path: path.to_path_buf(), source })?;
    parse_mat(path, &bytes)
}

/// [`read_mat`] on bytes already in memory; `path` names the file in errors.
pub fn parse_mat(path: &Path, bytes: &[u8]) -> Result<MatFile, RadelftError> {
    let p = || path.to_path_buf();
    if bytes.starts_with(HDF5_SIGNATURE) || bytes.get(512..520).is_some_and(|s| s == HDF5_SIGNATURE) {
        return Err(RadelftError::MatV73 { path: p(), found: "the HDF5 signature".into() });
    }
    let text_len = bytes.len().min(116);
    let text = String::from_utf8_lossy(bytes.get(..text_len).unwrap_or_default());
    if text.starts_with("MATLAB 7.3 MAT-file") {
        return Err(RadelftError::MatV73 { path: p(), found: format!("header text `{}`", text.trim_end()) });
    }
    if !text.starts_with("MATLAB 5.0 MAT-file") {
        let shown: String = text.chars().take(40).collect();
        return Err(RadelftError::MatFormat {
            path: p(),
            reason: format!(
                "the header text does not start with `MATLAB 5.0 MAT-file` (found `{}`)",
                shown.escape_debug()
            ),
        });
    }
    if bytes.len() < 128 {
        return Err(RadelftError::MatTruncated {
            path: p(),
            reason: format!("{} bytes, shorter than the 128-byte MAT header", bytes.len()),
        });
    }
    let little = match bytes.get(126..128).unwrap_or_default() {
        b"IM" => true,
        b"MI" => false,
        other => {
            return Err(RadelftError::MatFormat {
                path: p(),
                reason: format!("bad endian indicator {other:?} at bytes 126..128 (expected `IM` or `MI`)"),
            })
        }
    };
    walk_elements(path, bytes, little)?;
    MatFile::parse(bytes).map_err(|e| RadelftError::MatFormat { path: p(), reason: format!("{e} ({e:?})") })
}

/// Check that every top-level element fits in the file and is a matrix or compressed element.
fn walk_elements(path: &Path, bytes: &[u8], little: bool) -> Result<(), RadelftError> {
    // Only called with at + 8 ≤ bytes.len() (checked in the loop); 0 otherwise.
    let word = |at: usize| {
        let w: [u8; 4] = bytes.get(at..at + 4).and_then(|w| w.try_into().ok()).unwrap_or_default();
        if little {
            u32::from_le_bytes(w)
        } else {
            u32::from_be_bytes(w)
        }
    };
    let mut at = 128usize;
    let mut element = 0usize;
    while at < bytes.len() {
        if bytes.len() - at < 8 {
            return Err(RadelftError::MatTruncated {
                path: path.to_path_buf(),
                reason: format!(
                    "element {element} at byte {at}: only {} bytes left for its 8-byte tag",
                    bytes.len() - at
                ),
            });
        }
        let (kind, size) = (word(at), word(at + 4) as usize);
        if kind != MI_MATRIX && kind != MI_COMPRESSED {
            return Err(RadelftError::MatFormat {
                path: path.to_path_buf(),
                reason: format!(
                    "element {element} at byte {at} has data type {kind} (expected 14 miMATRIX or 15 miCOMPRESSED)"
                ),
            });
        }
        let remaining = bytes.len() - at - 8;
        if size > remaining {
            return Err(RadelftError::MatTruncated {
                path: path.to_path_buf(),
                reason: format!(
                    "element {element} at byte {at} declares {size} bytes, only {remaining} remain (file of {} bytes)",
                    bytes.len()
                ),
            });
        }
        at += 8 + size;
        if kind == MI_MATRIX {
            at = at.div_ceil(8) * 8; // uncompressed elements are 8-byte aligned
        }
        element += 1;
    }
    if element == 0 {
        return Err(RadelftError::MatFormat {
            path: path.to_path_buf(),
            reason: "no variables after the header".into(),
        });
    }
    Ok(())
}

/// MATLAB class name of a numeric array.
pub fn class_name(data: &NumericData) -> &'static str {
    match data {
        NumericData::Int8 { .. } => "int8",
        NumericData::UInt8 { .. } => "uint8",
        NumericData::Int16 { .. } => "int16",
        NumericData::UInt16 { .. } => "uint16",
        NumericData::Int32 { .. } => "int32",
        NumericData::UInt32 { .. } => "uint32",
        NumericData::Int64 { .. } => "int64",
        NumericData::UInt64 { .. } => "uint64",
        NumericData::Single { .. } => "single",
        NumericData::Double { .. } => "double",
    }
}

fn is_complex(data: &NumericData) -> bool {
    match data {
        NumericData::Int8 { imag, .. } => imag.is_some(),
        NumericData::UInt8 { imag, .. } => imag.is_some(),
        NumericData::Int16 { imag, .. } => imag.is_some(),
        NumericData::UInt16 { imag, .. } => imag.is_some(),
        NumericData::Int32 { imag, .. } => imag.is_some(),
        NumericData::UInt32 { imag, .. } => imag.is_some(),
        NumericData::Int64 { imag, .. } => imag.is_some(),
        NumericData::UInt64 { imag, .. } => imag.is_some(),
        NumericData::Single { imag, .. } => imag.is_some(),
        NumericData::Double { imag, .. } => imag.is_some(),
    }
}

fn shape_text(size: &[usize]) -> String {
    format!("[{}]", size.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", "))
}

/// What a file holds, for error messages: `name class [shape]` per numeric variable.
pub fn describe(file: &MatFile) -> String {
    if file.arrays().is_empty() {
        return "no numeric variables".into();
    }
    file.arrays()
        .iter()
        .map(|a| format!("`{}` {} {}", a.name(), class_name(a.data()), shape_text(a.size())))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The first variable named one of `names`; a typed error listing what the file holds otherwise.
pub fn find_variable<'a>(path: &Path, file: &'a MatFile, names: &[&str]) -> Result<&'a Array, RadelftError> {
    names.iter().find_map(|n| file.find_by_name(n)).ok_or_else(|| RadelftError::MatMissingVariable {
        path: path.to_path_buf(),
        expected: names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(" or "),
        found: describe(file),
    })
}

fn check_shape(path: &Path, a: &Array, expected: &[usize], axes: &str) -> Result<(), RadelftError> {
    // MATLAB drops trailing singleton dimensions; compare with them removed on both sides.
    let trim = |s: &[usize]| {
        let mut v = s.to_vec();
        while v.len() > 2 && v.last() == Some(&1) {
            v.pop();
        }
        v
    };
    if trim(a.size()) != trim(expected) {
        return Err(RadelftError::MatWrongShape {
            path: path.to_path_buf(),
            variable: a.name().into(),
            expected: format!("{} {axes}", shape_text(expected)),
            found: shape_text(a.size()),
        });
    }
    Ok(())
}

fn wrong_class(path: &Path, a: &Array, expected: &str) -> RadelftError {
    RadelftError::MatWrongClass {
        path: path.to_path_buf(),
        variable: a.name().into(),
        expected: expected.into(),
        found: format!("{}{}", if is_complex(a.data()) { "complex " } else { "" }, class_name(a.data())),
    }
}

fn check_len(path: &Path, a: &Array, len: usize, expected: usize) -> Result<(), RadelftError> {
    if len != expected {
        return Err(RadelftError::MatFormat {
            path: path.to_path_buf(),
            reason: format!(
                "variable `{}` holds {len} values for its shape {} ({expected})",
                a.name(),
                shape_text(a.size())
            ),
        });
    }
    Ok(())
}

/// Copy a column-major [R, D, A] slice into a row-major (R, D, A) slice (lengths checked by the caller).
fn transpose_rda<T: Copy, U>(src: &[T], (r, d, a): (usize, usize, usize), dst: &mut [U], f: impl Fn(T) -> U) {
    if r == 0 || d == 0 {
        return;
    }
    // Column c = id + D·ia of the MATLAB array is src[c·R .. (c+1)·R].
    for (c, col) in src.chunks_exact(r).enumerate().take(d * a) {
        let (id, ia) = (c % d, c / d);
        for (ir, &v) in col.iter().enumerate() {
            if let Some(o) = dst.get_mut((ir * d + id) * a + ia) {
                *o = f(v);
            }
        }
    }
}

/// Read a `Pow_Frame_<n>.mat` cube into `out` (replaced by a zero cube of `geometry` when its
/// shape differs). Values must be finite and ≥ 0 (linear magnitude).
pub fn read_pow_into(path: &Path, geometry: &PolarGeometry, out: &mut RdaCube) -> Result<(), RadelftError> {
    let file = read_mat(path)?;
    let a = find_variable(path, &file, POW_VARIABLES)?;
    let shape = geometry.cube_shape();
    check_shape(path, a, &[shape.0, shape.1, shape.2], "[range, doppler, azimuth]")?;
    if out.dim() != shape {
        *out = RdaCube::zeros(geometry);
    }
    let dst = out.as_slice_mut();
    match a.data() {
        NumericData::Single { real, imag: None } => {
            check_len(path, a, real.len(), dst.len())?;
            transpose_rda(real, shape, dst, |v| v)
        }
        NumericData::Double { real, imag: None } => {
            check_len(path, a, real.len(), dst.len())?;
            transpose_rda(real, shape, dst, |v| v as f32)
        }
        _ => return Err(wrong_class(path, a, "real single (or double)")),
    }
    let (_, d, az) = shape;
    if let Some((i, &v)) = dst.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
        return Err(RadelftError::MatBadValue {
            path: path.to_path_buf(),
            variable: a.name().into(),
            reason: format!(
                "magnitude {v} at (range {}, doppler {}, azimuth {}) (0-based); must be finite and ≥ 0",
                i / (d * az),
                (i / az) % d,
                i % az
            ),
        });
    }
    Ok(())
}

/// Read a `Pow_Frame_<n>.mat` cube.
pub fn read_pow(path: &Path, geometry: &PolarGeometry) -> Result<RdaCube, RadelftError> {
    let mut cube = RdaCube::zeros(geometry);
    read_pow_into(path, geometry, &mut cube)?;
    Ok(cube)
}

/// Read an `Ele_Frame_<n>.mat` elevation-index cube: (R, D, A) 1-based indices into the
/// elevation bins (1..=34 in data v5, up to [`MAX_ELEVATION_INDEX`] in older data).
pub fn read_ele(path: &Path, geometry: &PolarGeometry) -> Result<Array3<u8>, RadelftError> {
    let file = read_mat(path)?;
    let a = find_variable(path, &file, ELE_VARIABLES)?;
    let shape = geometry.cube_shape();
    check_shape(path, a, &[shape.0, shape.1, shape.2], "[range, doppler, azimuth]")?;
    let mut out = Array3::<u8>::zeros(shape);
    let dst = out.as_slice_mut().ok_or_else(|| RadelftError::params("ele", "non-contiguous buffer"))?;
    match a.data() {
        NumericData::UInt8 { real, imag: None } => {
            check_len(path, a, real.len(), dst.len())?;
            transpose_rda(real, shape, dst, |v| v)
        }
        _ => return Err(wrong_class(path, a, "real uint8")),
    }
    if let Some(v) = dst.iter().find(|&&v| v == 0 || v > MAX_ELEVATION_INDEX) {
        return Err(RadelftError::MatBadValue {
            path: path.to_path_buf(),
            variable: a.name().into(),
            reason: format!("elevation index {v}; must be 1-based, 1..={MAX_ELEVATION_INDEX}"),
        });
    }
    Ok(out)
}

/// Read a `DopFold_Frame_<n>.mat` Doppler fold: (R, D) 1-based unwrapped Doppler index u
/// (velocity (u − 1 − D/2)·Δv, radelft.md §3).
pub fn read_dopfold(path: &Path, geometry: &PolarGeometry) -> Result<Array2<i16>, RadelftError> {
    let file = read_mat(path)?;
    let a = find_variable(path, &file, DOPFOLD_VARIABLES)?;
    let (r, d, _) = geometry.cube_shape();
    check_shape(path, a, &[r, d], "[range, doppler]")?;
    let NumericData::Int16 { real, imag: None } = a.data() else {
        return Err(wrong_class(path, a, "real int16"));
    };
    check_len(path, a, real.len(), r * d)?;
    // Column-major [R, D] → row-major (R, D): element (r, d) at r + R·d.
    // check_len: real.len() = r·d, so every index ir + r·id < r·d.
    Ok(Array2::from_shape_fn((r, d), |(ir, id)| real.get(ir + r * id).copied().unwrap_or_default()))
}

/// Read `timestamps.mat`: one double per radar frame, Unix seconds; frame n (1-based) ↔ entry n.
/// A vector of either orientation; every value finite.
pub fn read_timestamps(path: &Path) -> Result<Vec<f64>, RadelftError> {
    let file = read_mat(path)?;
    let a = find_variable(path, &file, TIMESTAMP_VARIABLES)?;
    let size = a.size();
    let n = size.iter().product::<usize>();
    if size.iter().filter(|&&s| s != 1).count() > 1 {
        return Err(RadelftError::MatWrongShape {
            path: path.to_path_buf(),
            variable: a.name().into(),
            expected: "a vector [1, N] or [N, 1] (one time per frame)".into(),
            found: shape_text(size),
        });
    }
    let values: Vec<f64> = match a.data() {
        NumericData::Double { real, imag: None } => real.clone(),
        NumericData::Single { real, imag: None } => real.iter().map(|&v| v as f64).collect(),
        _ => return Err(wrong_class(path, a, "real double")),
    };
    check_len(path, a, values.len(), n)?;
    if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(RadelftError::MatBadValue {
            path: path.to_path_buf(),
            variable: a.name().into(),
            reason: format!("entry {} (frame {}) is {v}; times must be finite", i, i + 1),
        });
    }
    Ok(values)
}
