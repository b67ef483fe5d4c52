//! Reading and writing NumPy `.npy` files — the one npy implementation of the workspace.
//!
//! Supported: format versions 1–3; C and Fortran order; little- and big-endian data; the
//! element types `bool`, `u8`, `i16`, `i32`, `i64`, `f32`, `f64`, complex64 and complex128
//! ([`Dtype`]). Writers produce version-1 (or 2 for huge headers), little-endian, C-order files
//! that numpy reads.
//!
//! Reading is defensive: the header is parsed and checked (dtype, order, shape, number of
//! dimensions) and the declared shape × item size is compared with the file's length *before*
//! anything is allocated, so a 40-byte file that declares (1e9, 3) is an
//! [`Error::Format`] naming the file, not an allocation abort. Truncated data, trailing bytes and
//! wrong dtypes are [`Error::Format`] as well; errors opening or reading the file are
//! [`Error::Io`]. Every message names the file.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use ndarray::{ArrayBase, ArrayD, Dimension, IxDyn, ShapeBuilder};
use num_complex::{Complex32, Complex64};

use crate::atomic::AtomicFile;
use crate::error::{Error, Result};

/// Element types of `.npy` files this module reads and writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dtype {
    /// numpy `bool` (`|b1`), one byte, 0 or 1.
    Bool,
    /// `uint8` (`|u1`).
    U8,
    /// `int16` (`i2`).
    I16,
    /// `int32` (`i4`).
    I32,
    /// `int64` (`i8`).
    I64,
    /// `float32` (`f4`).
    F32,
    /// `float64` (`f8`).
    F64,
    /// `complex64` (`c8`): two float32, real then imaginary.
    Complex64,
    /// `complex128` (`c16`): two float64.
    Complex128,
}

impl Dtype {
    /// Bytes per element.
    pub fn item_size(self) -> usize {
        match self {
            Dtype::Bool | Dtype::U8 => 1,
            Dtype::I16 => 2,
            Dtype::I32 | Dtype::F32 => 4,
            Dtype::I64 | Dtype::F64 | Dtype::Complex64 => 8,
            Dtype::Complex128 => 16,
        }
    }

    /// numpy's name (`"float32"`, …).
    pub fn numpy_name(self) -> &'static str {
        match self {
            Dtype::Bool => "bool",
            Dtype::U8 => "uint8",
            Dtype::I16 => "int16",
            Dtype::I32 => "int32",
            Dtype::I64 => "int64",
            Dtype::F32 => "float32",
            Dtype::F64 => "float64",
            Dtype::Complex64 => "complex64",
            Dtype::Complex128 => "complex128",
        }
    }

    /// The type code without byte order (`"f4"`, `"b1"`, …).
    fn code(self) -> &'static str {
        match self {
            Dtype::Bool => "b1",
            Dtype::U8 => "u1",
            Dtype::I16 => "i2",
            Dtype::I32 => "i4",
            Dtype::I64 => "i8",
            Dtype::F32 => "f4",
            Dtype::F64 => "f8",
            Dtype::Complex64 => "c8",
            Dtype::Complex128 => "c16",
        }
    }

    /// The `descr` written for this type (little endian; `|` for one-byte types).
    pub fn descr(self) -> String {
        self.descr_with(false)
    }

    fn descr_with(self, big_endian: bool) -> String {
        let order = if self.item_size() == 1 {
            '|'
        } else if big_endian {
            '>'
        } else {
            '<'
        };
        format!("{order}{}", self.code())
    }

    /// Parse a numpy `descr` (`"<f4"`, `">i2"`, `"|b1"`, `"=f8"`, …) into the type and whether its
    /// data are big endian. `None` for types this module does not support.
    pub fn parse_descr(descr: &str) -> Option<(Dtype, bool)> {
        let (order, code) = match descr.chars().next()? {
            c @ ('<' | '>' | '|' | '=') => (c, &descr[1..]),
            _ => ('=', descr),
        };
        let dtype = [
            Dtype::Bool,
            Dtype::U8,
            Dtype::I16,
            Dtype::I32,
            Dtype::I64,
            Dtype::F32,
            Dtype::F64,
            Dtype::Complex64,
            Dtype::Complex128,
        ]
        .into_iter()
        .find(|d| d.code() == code || (code == "?" && *d == Dtype::Bool) || (code == "B" && *d == Dtype::U8))?;
        let big_endian = match order {
            '>' => true,
            '<' | '|' => false,
            _ => cfg!(target_endian = "big"),
        };
        Some((dtype, big_endian && dtype.item_size() > 1))
    }
}

impl std::fmt::Display for Dtype {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} (`{}`)", self.numpy_name(), self.descr())
    }
}

/// A Rust element type stored in `.npy` files as one [`Dtype`].
pub trait NpyElement: Copy + Sized + 'static {
    /// The file's element type.
    const DTYPE: Dtype;
    /// Decode one element from its `DTYPE.item_size()` bytes; `None` for an invalid value (a
    /// `bool` byte other than 0 or 1).
    fn decode(bytes: &[u8], big_endian: bool) -> Option<Self>;
    /// Append the element's little-endian bytes.
    fn encode(self, out: &mut Vec<u8>, big_endian: bool);
}

/// The first N bytes as an array (reversed for big endian); `None` if there are fewer.
fn arr<const N: usize>(bytes: &[u8], big_endian: bool) -> Option<[u8; N]> {
    let mut a: [u8; N] = bytes.get(..N)?.try_into().ok()?;
    if big_endian {
        a.reverse();
    }
    Some(a)
}

fn put<const N: usize>(out: &mut Vec<u8>, mut le: [u8; N], big_endian: bool) {
    if big_endian {
        le.reverse();
    }
    out.extend_from_slice(&le);
}

macro_rules! scalar_element {
    ($t:ty, $d:expr, $n:literal) => {
        impl NpyElement for $t {
            const DTYPE: Dtype = $d;
            fn decode(bytes: &[u8], big_endian: bool) -> Option<Self> {
                Some(<$t>::from_le_bytes(arr::<$n>(bytes, big_endian)?))
            }
            fn encode(self, out: &mut Vec<u8>, big_endian: bool) {
                put(out, self.to_le_bytes(), big_endian)
            }
        }
    };
}

scalar_element!(u8, Dtype::U8, 1);
scalar_element!(i16, Dtype::I16, 2);
scalar_element!(i32, Dtype::I32, 4);
scalar_element!(i64, Dtype::I64, 8);
scalar_element!(f32, Dtype::F32, 4);
scalar_element!(f64, Dtype::F64, 8);

impl NpyElement for bool {
    const DTYPE: Dtype = Dtype::Bool;
    fn decode(bytes: &[u8], _big_endian: bool) -> Option<Self> {
        match bytes.first()? {
            0 => Some(false),
            1 => Some(true),
            _ => None,
        }
    }
    fn encode(self, out: &mut Vec<u8>, _big_endian: bool) {
        out.push(self as u8)
    }
}

impl NpyElement for Complex32 {
    const DTYPE: Dtype = Dtype::Complex64;
    fn decode(bytes: &[u8], big_endian: bool) -> Option<Self> {
        Some(Complex32::new(
            f32::from_le_bytes(arr::<4>(bytes, big_endian)?),
            f32::from_le_bytes(arr::<4>(bytes.get(4..)?, big_endian)?),
        ))
    }
    fn encode(self, out: &mut Vec<u8>, big_endian: bool) {
        put(out, self.re.to_le_bytes(), big_endian);
        put(out, self.im.to_le_bytes(), big_endian);
    }
}

impl NpyElement for Complex64 {
    const DTYPE: Dtype = Dtype::Complex128;
    fn decode(bytes: &[u8], big_endian: bool) -> Option<Self> {
        Some(Complex64::new(
            f64::from_le_bytes(arr::<8>(bytes, big_endian)?),
            f64::from_le_bytes(arr::<8>(bytes.get(8..)?, big_endian)?),
        ))
    }
    fn encode(self, out: &mut Vec<u8>, big_endian: bool) {
        put(out, self.re.to_le_bytes(), big_endian);
        put(out, self.im.to_le_bytes(), big_endian);
    }
}

/// The parsed, checked header of an `.npy` file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NpyHeader {
    /// numpy `descr` as written in the file (e.g. `<f4`, `>c8`).
    pub descr: String,
    /// The element type.
    pub dtype: Dtype,
    /// Whether multi-byte elements are stored big endian.
    pub big_endian: bool,
    /// Whether the data are Fortran (column-major) ordered.
    pub fortran_order: bool,
    /// Array shape.
    pub shape: Vec<usize>,
    /// Byte offset of the first element.
    pub data_offset: u64,
}

impl NpyHeader {
    /// Number of elements (the product of the shape; checked against overflow when parsed).
    pub fn elements(&self) -> usize {
        self.shape.iter().product()
    }

    /// Number of data bytes the header declares.
    pub fn data_bytes(&self) -> u64 {
        self.elements() as u64 * self.dtype.item_size() as u64
    }

    /// The shape as numpy prints it, e.g. `(3,)` or `(2, 4)`.
    pub fn shape_text(&self) -> String {
        shape_text(&self.shape)
    }
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [d] => format!("({d},)"),
        _ => format!("({})", shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

fn bad(path: &Path, reason: impl Into<String>) -> Error {
    Error::Format { path: path.to_path_buf(), reason: reason.into() }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.to_path_buf(), source }
}

/// The value text after `'key':` in a header dict.
fn dict_value<'a>(text: &'a str, key: &str) -> Option<&'a str> {
    let quoted = [format!("'{key}'"), format!("\"{key}\"")];
    let start = quoted.iter().find_map(|q| text.find(q.as_str()).map(|i| i + q.len()))?;
    Some(text[start..].trim_start().strip_prefix(':')?.trim_start())
}

/// Parse an npy header from a reader positioned at the start of the file; `path` names the
/// file in errors. Does not look at the data.
pub fn parse_header(path: &Path, reader: &mut impl Read) -> Result<NpyHeader> {
    let mut pre = [0u8; 8];
    reader.read_exact(&mut pre).map_err(|_| bad(path, "not an npy file: shorter than the 8-byte npy preamble"))?;
    if &pre[..6] != b"\x93NUMPY" {
        return Err(bad(path, "not an npy file: it does not start with the npy magic `\\x93NUMPY`"));
    }
    let (len, offset) = match pre[6] {
        1 => {
            let mut l = [0u8; 2];
            reader.read_exact(&mut l).map_err(|_| bad(path, "npy header is truncated (no header length)"))?;
            (u16::from_le_bytes(l) as usize, 10u64)
        }
        2 | 3 => {
            let mut l = [0u8; 4];
            reader.read_exact(&mut l).map_err(|_| bad(path, "npy header is truncated (no header length)"))?;
            (u32::from_le_bytes(l) as usize, 12u64)
        }
        v => return Err(bad(path, format!("npy format version {v}.{} is not supported (1, 2 or 3)", pre[7]))),
    };
    const MAX_HEADER: usize = 1 << 20;
    if len > MAX_HEADER {
        return Err(bad(path, format!("npy header declares {len} bytes, more than the {MAX_HEADER} accepted")));
    }
    let mut text = vec![0u8; len];
    reader
        .read_exact(&mut text)
        .map_err(|_| bad(path, format!("npy header is truncated (it declares {len} header bytes)")))?;
    let text = String::from_utf8(text).map_err(|_| bad(path, "npy header is not valid text"))?;
    let descr_text = dict_value(&text, "descr").ok_or_else(|| bad(path, "npy header has no `descr` entry"))?;
    let quote = descr_text.chars().next().filter(|c| *c == '\'' || *c == '"');
    let descr = quote
        .and_then(|q| descr_text[1..].split(q).next())
        .ok_or_else(|| {
            bad(path, format!("npy `descr` must be a simple type string, found `{}`", descr_text.trim_end()))
        })?
        .to_string();
    let (dtype, big_endian) = Dtype::parse_descr(&descr).ok_or_else(|| {
        bad(
            path,
            format!(
                "element type `{descr}` is not supported (bool, uint8, int16, int32, int64, float32, float64, \
                 complex64, complex128)"
            ),
        )
    })?;
    let fortran_text =
        dict_value(&text, "fortran_order").ok_or_else(|| bad(path, "npy header has no `fortran_order` entry"))?;
    let fortran_order = if fortran_text.starts_with("True") {
        true
    } else if fortran_text.starts_with("False") {
        false
    } else {
        return Err(bad(path, "npy `fortran_order` must be True or False"));
    };
    let shape_text = dict_value(&text, "shape")
        .and_then(|s| s.strip_prefix('('))
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| bad(path, "npy header has no `shape` tuple"))?;
    let shape = shape_text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.trim_end_matches('L')
                .parse::<usize>()
                .map_err(|_| bad(path, format!("npy shape entry `{s}` is not a non-negative integer")))
        })
        .collect::<Result<Vec<_>>>()?;
    let elements = shape.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d));
    let fits = elements.and_then(|n| n.checked_mul(dtype.item_size())).is_some_and(|b| b as u64 <= u64::MAX / 2);
    if !fits {
        return Err(bad(path, format!("npy shape {} declares more elements than can be addressed", shape_text)));
    }
    Ok(NpyHeader { descr, dtype, big_endian, fortran_order, shape, data_offset: offset + len as u64 })
}

/// Read and check the header of an `.npy` file, including that the file holds exactly the
/// declared shape × item size bytes of data (truncated files and trailing bytes are errors).
pub fn read_header(path: &Path) -> Result<NpyHeader> {
    let file = File::open(path).map_err(io_err(path))?;
    let file_len = file.metadata().map_err(io_err(path))?.len();
    let mut reader = BufReader::new(file);
    let header = parse_header(path, &mut reader)?;
    check_length(path, &header, file_len)?;
    Ok(header)
}

fn check_length(path: &Path, header: &NpyHeader, file_len: u64) -> Result<()> {
    let have = file_len.saturating_sub(header.data_offset);
    let need = header.data_bytes();
    if have != need {
        let what = if have < need { "truncated" } else { "has trailing bytes" };
        return Err(bad(
            path,
            format!(
                "{what}: shape {} of {} needs {need} data bytes, the file has {have} after its {}-byte header",
                header.shape_text(),
                header.dtype,
                header.data_offset
            ),
        ));
    }
    Ok(())
}

/// Read an `.npy` array of element type `T` and dimensionality `D` (use [`IxDyn`] for any).
///
/// Errors ([`Error::Format`], naming the file) when the file's dtype is not `T`'s, its number
/// of dimensions is not `D`'s, or its data length does not match the header — all checked
/// before the array is allocated.
pub fn read<T: NpyElement, D: Dimension>(path: &Path) -> Result<ndarray::Array<T, D>> {
    let file = File::open(path).map_err(io_err(path))?;
    let file_len = file.metadata().map_err(io_err(path))?.len();
    let mut reader = BufReader::with_capacity(1 << 16, file);
    let header = parse_header(path, &mut reader)?;
    if header.dtype != T::DTYPE {
        return Err(bad(path, format!("element type is {}, expected {}", header.dtype, T::DTYPE)));
    }
    if let Some(ndim) = D::NDIM {
        if header.shape.len() != ndim {
            return Err(bad(
                path,
                format!("array has {} dimensions (shape {}), expected {ndim}", header.shape.len(), header.shape_text()),
            ));
        }
    }
    check_length(path, &header, file_len)?;
    let values = read_values::<T>(path, &mut reader, &header)?;
    let shape = IxDyn(&header.shape);
    let array = if header.fortran_order {
        // Returned in standard (C) layout, so callers may rely on `as_slice()`.
        ArrayD::from_shape_vec(shape.f(), values).map(|a| a.as_standard_layout().into_owned())
    } else {
        ArrayD::from_shape_vec(shape, values)
    }
    .map_err(|e| bad(path, format!("array shape {}: {e}", header.shape_text())))?;
    array.into_dimensionality::<D>().map_err(|e| bad(path, format!("array shape {}: {e}", header.shape_text())))
}

/// Read the data of an already parsed header, in file order.
fn read_values<T: NpyElement>(path: &Path, reader: &mut impl Read, header: &NpyHeader) -> Result<Vec<T>> {
    let item = T::DTYPE.item_size();
    let n = header.elements();
    let mut values = Vec::with_capacity(n);
    let mut chunk = vec![0u8; item * 8192.min(n.max(1))];
    let mut left = n;
    while left > 0 {
        let take = left.min(chunk.len() / item);
        // take·item ≤ chunk.len() by the choice of take; `get_mut` keeps that local argument
        // from becoming a panic if the arithmetic above is ever changed.
        let bytes = chunk.get_mut(..take * item).ok_or_else(|| bad(path, "internal: read chunk size"))?;
        reader.read_exact(bytes).map_err(|e| {
            if e.kind() == std::io::ErrorKind::UnexpectedEof {
                bad(path, format!("truncated: data end after {} of {n} elements", n - left))
            } else {
                Error::Io { path: path.to_path_buf(), source: e }
            }
        })?;
        for (k, b) in bytes.chunks_exact(item).enumerate() {
            let v = T::decode(b, header.big_endian).ok_or_else(|| {
                bad(
                    path,
                    format!(
                        "element {} is not a valid {} (byte {:#04x})",
                        n - left + k,
                        T::DTYPE,
                        b.first().copied().unwrap_or(0)
                    ),
                )
            })?;
            values.push(v);
        }
        left -= take;
    }
    Ok(values)
}

/// How [`write_with`] lays out the data.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WriteOptions {
    /// Fortran (column-major) order instead of C order.
    pub fortran_order: bool,
    /// Big-endian elements instead of little-endian.
    pub big_endian: bool,
}

/// The bytes of an npy header for `dtype` and `shape`, padded so the data start at a multiple
/// of 64 bytes (version 1, or version 2 when the dict does not fit a u16 length).
pub fn header_bytes(dtype: Dtype, shape: &[usize], options: WriteOptions) -> Vec<u8> {
    let dict = header_dict(dtype, shape, options);
    let v1 = 10 + dict.len() + 1;
    let (version, pre) = if v1.div_ceil(64) * 64 - 10 <= u16::MAX as usize { (1u8, 10) } else { (2u8, 12) };
    let total = (pre + dict.len() + 1).div_ceil(64) * 64;
    assemble(version, pre, dict, total)
}

/// The bytes of a version-1 header padded to exactly `total_len` bytes, for files whose header
/// is rewritten in place once the final shape is known (streamed writers). Errors if the header
/// does not fit.
pub fn header_bytes_fixed(dtype: Dtype, shape: &[usize], total_len: usize, path: &Path) -> Result<Vec<u8>> {
    let dict = header_dict(dtype, shape, WriteOptions::default());
    if 10 + dict.len() + 1 > total_len || total_len - 10 > u16::MAX as usize {
        return Err(bad(path, format!("npy header for shape {} does not fit {total_len} bytes", shape_text(shape))));
    }
    Ok(assemble(1, 10, dict, total_len))
}

fn header_dict(dtype: Dtype, shape: &[usize], options: WriteOptions) -> String {
    format!(
        "{{'descr': '{}', 'fortran_order': {}, 'shape': {}, }}",
        dtype.descr_with(options.big_endian),
        if options.fortran_order { "True" } else { "False" },
        shape_text(shape)
    )
}

fn assemble(version: u8, pre: usize, mut dict: String, total: usize) -> Vec<u8> {
    while pre + dict.len() + 1 < total {
        dict.push(' ');
    }
    dict.push('\n');
    let mut h = Vec::with_capacity(total);
    h.extend_from_slice(b"\x93NUMPY");
    h.extend_from_slice(&[version, 0]);
    if version == 1 {
        h.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    } else {
        h.extend_from_slice(&(dict.len() as u32).to_le_bytes());
    }
    h.extend_from_slice(dict.as_bytes());
    h
}

/// Write an array as a little-endian, C-order `.npy` file (any memory layout in; elements are
/// written in logical order).
pub fn write<T, S, D>(path: &Path, array: &ArrayBase<S, D>) -> Result<()>
where
    T: NpyElement,
    S: ndarray::Data<Elem = T>,
    D: Dimension,
{
    write_with(path, array, WriteOptions::default())
}

/// Write an array with the given order and byte order.
pub fn write_with<T, S, D>(path: &Path, array: &ArrayBase<S, D>, options: WriteOptions) -> Result<()>
where
    T: NpyElement,
    S: ndarray::Data<Elem = T>,
    D: Dimension,
{
    // Written under a temporary name and renamed when complete (crate::atomic).
    let mut out = AtomicFile::create(path)?;
    out.write_all(&header_bytes(T::DTYPE, array.shape(), options))?;
    let mut buf = Vec::with_capacity(1 << 16);
    let flush = |buf: &mut Vec<u8>, out: &mut AtomicFile| -> Result<()> {
        out.write_all(buf)?;
        buf.clear();
        Ok(())
    };
    if options.fortran_order {
        // Column-major: the reversed-axes view iterates in Fortran order of the original.
        for &v in array.view().reversed_axes().iter() {
            v.encode(&mut buf, options.big_endian);
            if buf.len() >= 1 << 16 {
                flush(&mut buf, &mut out)?;
            }
        }
    } else {
        for &v in array.iter() {
            v.encode(&mut buf, options.big_endian);
            if buf.len() >= 1 << 16 {
                flush(&mut buf, &mut out)?;
            }
        }
    }
    flush(&mut buf, &mut out)?;
    out.commit()
}

/// Encode `values` as little-endian bytes of their dtype (for streamed writers).
pub fn encode_slice<T: NpyElement>(values: &[T], out: &mut Vec<u8>) {
    out.reserve(values.len() * T::DTYPE.item_size());
    for &v in values {
        v.encode(out, false);
    }
}

/// Decode little- or big-endian bytes of `T`'s dtype into `out` (lengths must match:
/// `bytes.len() == out.len() · item size`); `path` names the file in errors.
pub fn decode_slice<T: NpyElement>(path: &Path, bytes: &[u8], big_endian: bool, out: &mut [T]) -> Result<()> {
    let item = T::DTYPE.item_size();
    if bytes.len() != out.len() * item {
        return Err(bad(path, format!("{} bytes do not hold {} elements of {}", bytes.len(), out.len(), T::DTYPE)));
    }
    for (k, (b, o)) in bytes.chunks_exact(item).zip(out.iter_mut()).enumerate() {
        *o = T::decode(b, big_endian).ok_or_else(|| bad(path, format!("element {k} is not a valid {}", T::DTYPE)))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{arr2, Array1, Array2, Array3, Ix2, Ix3};

    fn reason(e: Error) -> String {
        match e {
            Error::Format { reason, .. } => reason,
            other => panic!("expected a Format error, got {other:?}"),
        }
    }

    #[test]
    fn descr_parsing() {
        assert_eq!(Dtype::parse_descr("<f4"), Some((Dtype::F32, false)));
        assert_eq!(Dtype::parse_descr(">i2"), Some((Dtype::I16, true)));
        assert_eq!(Dtype::parse_descr("|b1"), Some((Dtype::Bool, false)));
        assert_eq!(Dtype::parse_descr("|u1"), Some((Dtype::U8, false)));
        assert_eq!(Dtype::parse_descr(">u1"), Some((Dtype::U8, false)));
        assert_eq!(Dtype::parse_descr("<c16"), Some((Dtype::Complex128, false)));
        assert_eq!(Dtype::parse_descr("<U5"), None);
        assert_eq!(Dtype::parse_descr(""), None);
    }

    #[test]
    fn headers_are_aligned_and_parse_back() {
        for shape in [vec![], vec![3], vec![2, 4], vec![1_000_000, 3, 7]] {
            let h = header_bytes(Dtype::F64, &shape, WriteOptions::default());
            assert_eq!(h.len() % 64, 0);
            let p = parse_header(Path::new("x.npy"), &mut h.as_slice()).unwrap();
            assert_eq!(p.shape, shape);
            assert_eq!(p.dtype, Dtype::F64);
            assert_eq!(p.data_offset, h.len() as u64);
        }
        let h = header_bytes_fixed(Dtype::F32, &[5, 2], 128, Path::new("x")).unwrap();
        assert_eq!(h.len(), 128);
        assert!(header_bytes_fixed(Dtype::F32, &[5, 2], 32, Path::new("x")).is_err());
    }

    #[test]
    fn round_trip_every_order_and_endianness() {
        let dir = tempfile::tempdir().unwrap();
        let a = Array3::from_shape_fn((2, 3, 4), |(i, j, k)| (i * 100 + j * 10 + k) as f32 - 7.5);
        for fortran_order in [false, true] {
            for big_endian in [false, true] {
                let p = dir.path().join(format!("a_{fortran_order}_{big_endian}.npy"));
                write_with(&p, &a, WriteOptions { fortran_order, big_endian }).unwrap();
                let h = read_header(&p).unwrap();
                assert_eq!((h.fortran_order, h.big_endian), (fortran_order, big_endian));
                let back: Array3<f32> = read(&p).unwrap();
                assert_eq!(back, a);
            }
        }
    }

    #[test]
    fn every_dtype_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.npy");
        macro_rules! rt {
            ($t:ty, $v:expr) => {{
                let a: Array1<$t> = Array1::from_vec($v);
                write(&p, &a).unwrap();
                let back = read::<$t, ndarray::Ix1>(&p).unwrap();
                assert_eq!(back, a);
                write_with(&p, &a, WriteOptions { fortran_order: true, big_endian: true }).unwrap();
                let back = read::<$t, ndarray::Ix1>(&p).unwrap();
                assert_eq!(back, a);
            }};
        }
        rt!(bool, vec![true, false, true]);
        rt!(u8, vec![0u8, 255]);
        rt!(i16, vec![-3i16, i16::MAX]);
        rt!(i32, vec![-3i32, i32::MIN]);
        rt!(i64, vec![-3i64, i64::MAX]);
        rt!(f64, vec![1.5f64, -0.0]);
        rt!(Complex32, vec![Complex32::new(1.0, -2.0)]);
        rt!(Complex64, vec![Complex64::new(1.0, -2.0)]);
    }

    #[test]
    fn fortran_order_file_from_numpy_layout() {
        // What numpy writes for np.asfortranarray([[1, 2, 3], [4, 5, 6]], dtype='<f8').
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.npy");
        let mut bytes = header_bytes(Dtype::F64, &[2, 3], WriteOptions { fortran_order: true, big_endian: false });
        for v in [1.0f64, 4.0, 2.0, 5.0, 3.0, 6.0] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        std::fs::write(&p, bytes).unwrap();
        let a: Array2<f64> = read(&p).unwrap();
        assert_eq!(a, arr2(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]));
    }

    #[test]
    fn huge_declared_shape_is_refused_before_allocating() {
        // 1e9 × 3 float32 would be 12 GB; the file holds 0 data bytes. Allocating first would
        // abort the process; the length check must come first.
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("huge.npy");
        std::fs::write(&p, header_bytes(Dtype::F32, &[1_000_000_000, 3], WriteOptions::default())).unwrap();
        let r = reason(read::<f32, Ix2>(&p).unwrap_err());
        assert!(r.contains("truncated") && r.contains("12000000000"), "{r}");
        assert!(read_header(&p).is_err());
        // A shape whose element count overflows.
        std::fs::write(&p, header_bytes(Dtype::F32, &[usize::MAX / 2, 4], WriteOptions::default())).unwrap();
        assert!(reason(read::<f32, Ix2>(&p).unwrap_err()).contains("more elements than can be addressed"));
    }

    #[test]
    fn truncated_trailing_and_wrong_dtypes_are_typed_errors_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.npy");
        write(&p, &arr2(&[[1.0f32, 2.0], [3.0, 4.0]])).unwrap();
        let full = std::fs::read(&p).unwrap();
        std::fs::write(&p, &full[..full.len() - 3]).unwrap();
        let e = read::<f32, Ix2>(&p).unwrap_err();
        assert!(e.to_string().contains("t.npy") && e.to_string().contains("truncated"), "{e}");
        let mut long = full.clone();
        long.push(0);
        std::fs::write(&p, &long).unwrap();
        assert!(reason(read::<f32, Ix2>(&p).unwrap_err()).contains("trailing"));
        std::fs::write(&p, &full).unwrap();
        let e = read::<f64, Ix2>(&p).unwrap_err().to_string();
        assert!(e.contains("t.npy") && e.contains("float32") && e.contains("expected float64"), "{e}");
        let e = read::<f32, Ix3>(&p).unwrap_err().to_string();
        assert!(e.contains("2 dimensions") && e.contains("expected 3"), "{e}");
        // Not npy, empty, unsupported dtype, bad bool byte.
        std::fs::write(&p, b"hello world, not numpy").unwrap();
        assert!(reason(read::<f32, Ix2>(&p).unwrap_err()).contains("magic"));
        std::fs::write(&p, b"").unwrap();
        assert!(reason(read::<f32, Ix2>(&p).unwrap_err()).contains("preamble"));
        let mut u = header_bytes(Dtype::F32, &[1], WriteOptions::default());
        let at = u.windows(3).position(|w| w == b"<f4").unwrap();
        u[at..at + 3].copy_from_slice(b"<U1");
        u.extend_from_slice(&[0; 4]);
        std::fs::write(&p, &u).unwrap();
        assert!(reason(read::<f32, ndarray::Ix1>(&p).unwrap_err()).contains("not supported"));
        let mut b = header_bytes(Dtype::Bool, &[2], WriteOptions::default());
        b.extend_from_slice(&[1, 7]);
        std::fs::write(&p, &b).unwrap();
        assert!(reason(read::<bool, ndarray::Ix1>(&p).unwrap_err()).contains("element 1"));
        // A missing file is an I/O error naming it.
        let missing = dir.path().join("missing.npy");
        assert!(matches!(read::<f32, Ix2>(&missing), Err(Error::Io { path, .. }) if path == missing));
    }
}
