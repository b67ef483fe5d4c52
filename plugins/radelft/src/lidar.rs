//! LiDAR sweep files: `rosDS/rslidar_points/<ts>.npy` (radelft.md §8.1–8.2).
//!
//! **Names**: `<ts>` = `SSSSSSSSSSSS.NNNNNNNNN` (12-digit seconds, 9-digit nanoseconds), time
//! = sec + nsec·10⁻⁹ s ([`parse_timestamp`]); other lengths of the two digit groups are accepted.
//!
//! **Contents**: the raw sweeps are numpy structured arrays whose field names and types are not
//! in the devkit (§10.5; "presumably x, y, z, intensity"), and the devkit's own conversion
//! (`structured_to_unstructured`) suggests plain arrays as well. Accepted, so:
//!
//! * a structured array (`descr` a list of fields) with fields `x`, `y`, `z` (any float or
//!   integer type) and optionally an intensity field named `intensity`, `i`, `reflectivity` or
//!   `intensities`; other fields (`ring`, `timestamp`, …) and numpy's `''`/`|V` padding are
//!   skipped by their offsets;
//! * a plain float32/float64 array of shape (N, k) with k ≥ 3: columns x, y, z[, intensity];
//!
//! either byte order, C or Fortran order (scipy and `structured_to_unstructured` can both give
//! Fortran order, §7). Points with a NaN or infinite coordinate are RoboSense's "no return" in a
//! non-dense cloud and are dropped (counted in [`LidarSweepFile::dropped_non_finite`]). Anything
//! else is a [`RadelftError::Lidar`] that names the file and prints what was found.

use std::io::Read;
use std::path::Path;

use crate::error::RadelftError;

/// Time (s) and exact nanoseconds of a sweep file name `SSSS.NNNN.npy`, or `None`.
pub fn parse_timestamp(name: &str) -> Option<(f64, i128)> {
    let stem = name.strip_suffix(".npy")?;
    let (s, ns) = stem.split_once('.')?;
    if s.is_empty() || ns.is_empty() || ns.len() > 9 || !s.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    if !ns.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let sec: i128 = s.parse().ok()?;
    // Fewer than 9 digits: a decimal fraction (e.g. `12.5` = 12 s 500 ms).
    let frac: i128 = ns.parse().ok()?;
    let nsec = frac * 10i128.pow(9 - ns.len() as u32);
    let total = sec.checked_mul(1_000_000_000)?.checked_add(nsec)?;
    Some((sec as f64 + nsec as f64 * 1e-9, total))
}

/// A read sweep: (x, y, z, intensity) per point in the LiDAR frame, m.
#[derive(Clone, Debug, PartialEq)]
pub struct LidarSweepFile {
    /// Points (x, y, z, intensity); intensity 0 where the file has none.
    pub points: Vec<[f32; 4]>,
    /// Points dropped for a non-finite coordinate.
    pub dropped_non_finite: usize,
}

/// Largest field of a structured record accepted, bytes.
const MAX_FIELD_BYTES: usize = 1 << 16;

fn lidar_err(path: &Path, reason: impl Into<String>) -> RadelftError {
    RadelftError::Lidar { path: path.to_path_buf(), reason: reason.into() }
}

/// A scalar numpy type: (kind, size, big endian).
#[derive(Clone, Copy, Debug)]
struct Scalar {
    kind: u8,
    size: usize,
    big: bool,
}

impl Scalar {
    fn parse(descr: &str) -> Option<Scalar> {
        if descr.len() < 2 {
            return None;
        }
        // `get` rather than slicing: the header is lossy UTF-8 from the file, so a byte offset
        // may fall inside a multi-byte character (then the descr is simply not a type we know).
        let (order, rest) = match descr.as_bytes().first()? {
            b'<' | b'=' | b'|' => (false, descr.get(1..)?),
            b'>' => (true, descr.get(1..)?),
            _ => (false, descr),
        };
        let kind = *rest.as_bytes().first()?;
        let size: usize = rest.get(1..)?.parse().ok()?;
        // numpy's largest scalar is 16 bytes; a padding field (`|V…`) may be larger, but not
        // beyond a sane record (this also keeps the record-size sum from overflowing).
        if size == 0 || size > MAX_FIELD_BYTES {
            return None;
        }
        Some(Scalar { kind, size, big: order })
    }

    fn numeric(&self) -> bool {
        matches!((self.kind, self.size), (b'f', 2 | 4 | 8) | (b'i' | b'u', 1 | 2 | 4 | 8))
    }

    /// The value at the start of `bytes`; NaN for a non-numeric type or too few bytes (callers
    /// check the data length first, so that only happens on a bug, and a NaN point is dropped).
    fn read(&self, bytes: &[u8]) -> f64 {
        if !self.numeric() {
            return f64::NAN;
        }
        // numeric() ⇒ size ≤ 8: the value fills the low bytes of a little-endian u64 buffer.
        let Some(src) = bytes.get(..self.size) else { return f64::NAN };
        let mut buf = [0u8; 8];
        if self.big {
            buf.iter_mut().zip(src.iter().rev()).for_each(|(o, &b)| *o = b);
        } else {
            buf.iter_mut().zip(src).for_each(|(o, &b)| *o = b);
        }
        match (self.kind, self.size) {
            (b'f', 2) => half_to_f64(u16::from_le_bytes([buf[0], buf[1]])),
            (b'f', 4) => f32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]]) as f64,
            (b'f', 8) => f64::from_le_bytes(buf),
            (b'u', _) => u64::from_le_bytes(buf) as f64,
            (b'i', n) => {
                let shift = 64 - 8 * n as u32;
                ((i64::from_le_bytes(buf) << shift) >> shift) as f64
            }
            _ => f64::NAN,
        }
    }
}

fn half_to_f64(h: u16) -> f64 {
    let sign = if h >> 15 == 1 { -1.0 } else { 1.0 };
    let exp = ((h >> 10) & 0x1f) as i32;
    let frac = (h & 0x3ff) as f64;
    match exp {
        0 => sign * frac * 2f64.powi(-24),
        31 if frac == 0.0 => sign * f64::INFINITY,
        31 => f64::NAN,
        e => sign * (1.0 + frac / 1024.0) * 2f64.powi(e - 15),
    }
}

/// The value text after `'key':` in a header dict.
fn dict_value<'a>(text: &'a str, key: &str) -> Option<&'a str> {
    let q = format!("'{key}'");
    let start = text.find(&q)? + q.len();
    Some(text.get(start..)?.trim_start().strip_prefix(':')?.trim_start())
}

/// Split `[('x', '<f4'), ('y', '<f4')]` into (name, descr) pairs; `None` on nested shapes.
fn parse_fields(list: &str) -> Option<Vec<(String, String)>> {
    let inner = list.trim().strip_prefix('[')?;
    let end = inner.find(']')?;
    let mut out = Vec::new();
    for part in inner.get(..end)?.split(')') {
        let part = part.trim().trim_start_matches(',').trim();
        if part.is_empty() {
            continue;
        }
        let tuple = part.strip_prefix('(')?;
        let items: Vec<&str> = tuple.split(',').map(|s| s.trim().trim_matches('\'').trim_matches('"')).collect();
        let [name, ty] = items[..] else {
            return None; // a sub-array field ('x', '<f4', (3,)) or something else
        };
        out.push((name.to_string(), ty.to_string()));
    }
    Some(out)
}

/// Read a sweep file (layouts in the module docs).
pub fn read_sweep(path: &Path) -> Result<LidarSweepFile, RadelftError> {
    let mut file = std::fs::File::open(path).map_err(|source| RadelftError::Io { path: path.to_path_buf(), source })?;
    let mut bytes = Vec::new();
    file.read_to_end(&mut bytes).map_err(|source| RadelftError::Io { path: path.to_path_buf(), source })?;
    parse_sweep(path, &bytes)
}

/// [`read_sweep`] on bytes in memory; `path` names the file in errors.
pub fn parse_sweep(path: &Path, bytes: &[u8]) -> Result<LidarSweepFile, RadelftError> {
    let Some([b'\x93', b'N', b'U', b'M', b'P', b'Y', version, _, rest @ ..]) = bytes.get(..) else {
        return Err(lidar_err(path, "not an npy file (no `\\x93NUMPY` magic)"));
    };
    let (len, offset) = match (version, rest) {
        (1, [a, b, ..]) => (u16::from_le_bytes([*a, *b]) as usize, 10usize),
        (2 | 3, [a, b, c, d, ..]) => (u32::from_le_bytes([*a, *b, *c, *d]) as usize, 12),
        (1..=3, _) => return Err(lidar_err(path, "npy header is truncated")),
        (v, _) => return Err(lidar_err(path, format!("npy version {v} is not supported (1, 2 or 3)"))),
    };
    let data_start = offset
        .checked_add(len)
        .filter(|&e| e <= bytes.len())
        .ok_or_else(|| lidar_err(path, "npy header is truncated"))?;
    let (head, data) = bytes.split_at(data_start);
    let header = String::from_utf8_lossy(head.get(offset..).unwrap_or_default()).to_string();
    let descr =
        dict_value(&header, "descr").ok_or_else(|| lidar_err(path, format!("npy header without `descr`: {header}")))?;
    let fortran = dict_value(&header, "fortran_order").is_some_and(|v| v.starts_with("True"));
    let shape_text =
        dict_value(&header, "shape").ok_or_else(|| lidar_err(path, format!("npy header without `shape`: {header}")))?;
    let shape_inner = shape_text.strip_prefix('(').and_then(|s| s.split(')').next()).unwrap_or("");
    let shape: Vec<usize> = shape_inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| lidar_err(path, format!("bad npy shape `{shape_text}`")))?;
    let shape_str = format!("{shape:?}");
    let mut points = Vec::new();
    let mut dropped = 0usize;
    // Finiteness is judged after the conversion to f32: a float64 or integer coordinate beyond
    // f32's range (≈ 3.4e38) would otherwise become an infinity (found by the `radelft_files`
    // fuzz target). Such a point is dropped like RoboSense's NaN "no return" points.
    let mut push = |p: [f64; 4]| {
        let [x, y, z, i] = p.map(|v| v as f32);
        if x.is_finite() && y.is_finite() && z.is_finite() {
            points.push([x, y, z, if i.is_finite() { i } else { 0.0 }]);
        } else {
            dropped += 1;
        }
    };
    if descr.starts_with('[') {
        // Structured array: one record per point.
        let fields = parse_fields(descr).ok_or_else(|| {
            lidar_err(path, format!("unsupported structured dtype `{}`", descr.split(']').next().unwrap_or(descr)))
        })?;
        let mut layout = Vec::new();
        let mut at = 0usize;
        for (name, d) in &fields {
            let s = Scalar::parse(d)
                .ok_or_else(|| lidar_err(path, format!("field `{name}` has unsupported type `{d}`")))?;
            layout.push((name.clone(), s, at));
            // ≤ MAX_FIELD_BYTES per field, and the field count is bounded by the header length.
            at = at.saturating_add(s.size);
        }
        let item = at;
        let find = |names: &[&str]| {
            layout.iter().find(|(n, s, _)| names.contains(&n.as_str()) && s.numeric()).map(|(_, s, o)| (*s, *o))
        };
        let found = || fields.iter().map(|(n, d)| format!("{n}: {d}")).collect::<Vec<_>>().join(", ");
        let (Some(x), Some(y), Some(z)) = (find(&["x"]), find(&["y"]), find(&["z"])) else {
            return Err(lidar_err(
                path,
                format!("structured sweep without numeric fields x, y, z (found {})", found()),
            ));
        };
        let intensity = find(&["intensity", "i", "reflectivity", "intensities"]);
        let n = shape.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d));
        if shape.len() > 1 && shape.iter().filter(|&&s| s != 1).count() > 1 {
            return Err(lidar_err(path, format!("structured sweep of shape {shape_str}; expected (N,)")));
        }
        let records = n.and_then(|n| n.checked_mul(item)).and_then(|b| data.get(..b)).ok_or_else(|| {
            lidar_err(
                path,
                format!("truncated: {} data bytes for shape {shape_str} of {item}-byte records", data.len()),
            )
        })?;
        for rec in records.chunks_exact(item.max(1)) {
            let v = |(s, o): (Scalar, usize)| rec.get(o..).map_or(f64::NAN, |b| s.read(b));
            push([v(x), v(y), v(z), intensity.map_or(0.0, v)]);
        }
    } else {
        let d = descr.trim_matches(|c| c == '\'' || c == '"' || c == ',' || c == ' ');
        let d = d.split('\'').next().unwrap_or(d);
        let s = Scalar::parse(d).filter(|s| s.kind == b'f' && s.numeric()).ok_or_else(|| {
            lidar_err(
                path,
                format!("plain sweep of dtype `{d}`; expected float32/float64 (N, ≥3) or a structured array"),
            )
        })?;
        let &[n, k] = shape.as_slice() else {
            return Err(lidar_err(path, format!("plain sweep of shape {shape_str}; expected (N, k) with k ≥ 3")));
        };
        if k < 3 {
            return Err(lidar_err(path, format!("plain sweep of shape {shape_str}; expected (N, k) with k ≥ 3")));
        }
        let needed = n.checked_mul(k).and_then(|e| e.checked_mul(s.size));
        if needed.is_none_or(|b| data.len() < b) {
            let needed = needed.map_or("more than 2^64".into(), |b| b.to_string());
            return Err(lidar_err(
                path,
                format!("truncated: {} data bytes for shape {shape_str} of `{d}` ({needed} needed)", data.len()),
            ));
        }
        // In bounds: e < n·k and n·k·size ≤ data.len() (checked above, without overflow).
        let at = |i: usize, j: usize| {
            let e = if fortran { i + n * j } else { i * k + j };
            data.get(e * s.size..).map_or(f64::NAN, |b| s.read(b))
        };
        for i in 0..n {
            push([at(i, 0), at(i, 1), at(i, 2), if k > 3 { at(i, 3) } else { 0.0 }]);
        }
    }
    Ok(LidarSweepFile { points, dropped_non_finite: dropped })
}

/// Write a plain (N, 4) little-endian float32 sweep (x, y, z, intensity), C order: what
/// [`read_sweep`] reads and what the devkit's unstructured conversion holds.
pub fn write_sweep_plain(path: &Path, points: &[[f32; 4]]) -> Result<(), RadelftError> {
    let flat: Vec<f32> = points.iter().flatten().copied().collect();
    let arr = ndarray::Array2::from_shape_vec((points.len(), 4), flat)
        .map_err(|e| lidar_err(path, format!("internal: sweep array: {e}")))?;
    Ok(radar_ogm::npy::write(path, &arr)?)
}
