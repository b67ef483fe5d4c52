//! LiDAR scan files: KITTI `.bin` (float32 x, y, z, intensity) and `.npy` (N, 3) or (N, 4)
//! float32; per-point ground masks as `.npy` bool (N,).

use std::path::Path;

use ndarray::{Array1, ArrayD};

use crate::error::{Error, Result};
use crate::npy;

/// A LiDAR scan read from a file (LiDAR frame, m).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LidarScan {
    /// Points `[x, y, z, intensity]` (intensity 0 when the file has none).
    pub points: Vec<[f32; 4]>,
    /// Whether the file carried intensity (KITTI `.bin` and (N, 4) `.npy`: yes).
    pub has_intensity: bool,
}

fn format_err(path: &Path, reason: impl Into<String>) -> Error {
    Error::Format { path: path.to_path_buf(), reason: reason.into() }
}

/// Read a scan: `.npy` by extension, anything else as a KITTI `.bin`.
///
/// Errors (typed, naming the file): unreadable file; `.bin` size not a multiple of 16 bytes;
/// `.npy` not float32 or not (N, 3)/(N, 4); a NaN or infinite coordinate (the point index is
/// given); **a scan with no points** (an empty `.bin` or an (0, 4) `.npy`: a LiDAR sweep always
/// has returns, so an empty file is a failed capture or copy, and segmenting it would give an
/// empty mask that looks like a result).
pub fn read_lidar_scan(path: &Path) -> Result<LidarScan> {
    let is_npy = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("npy"));
    let scan = if is_npy { read_npy_scan(path)? } else { read_kitti_bin(path)? };
    if scan.points.is_empty() {
        let what = if is_npy { "an .npy with 0 rows" } else { "an empty KITTI .bin (0 bytes)" };
        return Err(format_err(path, format!("the scan holds no points ({what}); a LiDAR scan needs at least one")));
    }
    let fields = if scan.has_intensity { 4 } else { 3 };
    if let Some((i, p)) = scan.points.iter().enumerate().find(|(_, p)| !p.iter().take(fields).all(|v| v.is_finite())) {
        return Err(format_err(path, format!("point {i} has a non-finite field: {:?}", &p.get(..fields).unwrap_or(p))));
    }
    Ok(scan)
}

/// Most points a scan file may hold: 2^24 (16.8 M). The densest automotive LiDARs give a few
/// hundred thousand points per sweep (a 128-beam sensor at 10 Hz ≈ 260 k; RaDelft's 64-beam
/// Hesai ≈ 115 k), so a file declaring more is a corrupt header or the wrong file, and reading
/// it would take gigabytes (16 B per point) before any check could fail.
pub const MAX_SCAN_POINTS: usize = 1 << 24;

fn too_many_points(path: &Path, points: u64) -> Error {
    format_err(
        path,
        format!("{points} points, more than the {MAX_SCAN_POINTS} a LiDAR scan may hold (MAX_SCAN_POINTS)"),
    )
}

/// Read a KITTI `.bin`: headerless little-endian float32, 4 per point. The file's size is
/// checked against [`MAX_SCAN_POINTS`] before it is read.
pub fn read_kitti_bin(path: &Path) -> Result<LidarScan> {
    let len = std::fs::metadata(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?.len();
    if len / 16 > MAX_SCAN_POINTS as u64 {
        return Err(too_many_points(path, len / 16));
    }
    let bytes = std::fs::read(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    if bytes.len() % 16 != 0 {
        return Err(format_err(
            path,
            format!(
                "KITTI .bin size {} bytes is not a multiple of 16 (4 float32 fields x, y, z, intensity per point)",
                bytes.len()
            ),
        ));
    }
    let points = bytes
        .chunks_exact(16)
        .map(|c| {
            let mut p = [0f32; 4];
            for (v, w) in p.iter_mut().zip(c.chunks_exact(4)) {
                *v = w.try_into().map_or(f32::NAN, f32::from_le_bytes);
            }
            p
        })
        .collect();
    Ok(LidarScan { points, has_intensity: true })
}

/// Read an `.npy` scan: float32, shape (N, 3) or (N, 4).
pub fn read_npy_scan(path: &Path) -> Result<LidarScan> {
    let header = npy::read_header(path)?;
    if header.dtype != npy::Dtype::F32 {
        return Err(format_err(
            path,
            format!("element type is {}, expected float32 (`<f4`) of shape (N, 3) or (N, 4)", header.dtype),
        ));
    }
    if let Some(&rows) = header.shape.first() {
        if rows > MAX_SCAN_POINTS {
            return Err(too_many_points(path, rows as u64));
        }
    }
    let arr: ArrayD<f32> = npy::read(path)?;
    let shape = arr.shape().to_vec();
    if !matches!(shape.as_slice(), [_, 3] | [_, 4]) {
        return Err(format_err(path, format!("expected shape (N, 3) or (N, 4), found {shape:?}")));
    }
    let c = shape.get(1).copied().unwrap_or(0);
    let flat: Vec<f32> = arr.iter().copied().collect();
    let points = flat
        .chunks_exact(c)
        .map(|r| {
            let mut p = [0.0; 4];
            p.iter_mut().zip(r).for_each(|(o, &v)| *o = v);
            p
        })
        .collect();
    Ok(LidarScan { points, has_intensity: c == 4 })
}

/// Write a per-point bool mask (N,) as `.npy`.
pub fn write_mask_npy(path: &Path, mask: &[bool]) -> Result<()> {
    npy::write(path, &Array1::from(mask.to_vec()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bin_round_trip_and_bad_sizes() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.bin");
        let vals: Vec<f32> = vec![1.0, 2.0, 3.0, 0.5, -1.0, -2.0, -3.0, 0.25];
        std::fs::write(&p, vals.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>()).unwrap();
        let s = read_lidar_scan(&p).unwrap();
        assert_eq!(s.points, vec![[1.0, 2.0, 3.0, 0.5], [-1.0, -2.0, -3.0, 0.25]]);
        std::fs::write(&p, [0u8; 20]).unwrap();
        assert!(read_lidar_scan(&p).unwrap_err().to_string().contains("not a multiple of 16"));
        let nan: Vec<u8> = [0.0f32, f32::NAN, 0.0, 0.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(&p, nan).unwrap();
        assert!(read_lidar_scan(&p).unwrap_err().to_string().contains("point 0"));
        assert!(matches!(read_lidar_scan(&dir.path().join("missing.bin")), Err(Error::Io { .. })));
    }

    #[test]
    fn oversized_scans_are_refused_before_reading() {
        let dir = tempfile::tempdir().unwrap();
        // A sparse file one point over the limit: refused from its size, nothing is read.
        let p = dir.path().join("huge.bin");
        let f = std::fs::File::create(&p).unwrap();
        f.set_len(16 * (MAX_SCAN_POINTS as u64 + 1)).unwrap();
        let e = read_lidar_scan(&p).unwrap_err().to_string();
        assert!(e.contains("huge.bin") && e.contains("MAX_SCAN_POINTS"), "{e}");
        // An .npy declaring too many rows: refused from its header.
        let p = dir.path().join("huge.npy");
        let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, 4), }}", MAX_SCAN_POINTS + 1);
        while (header.len() + 11) % 64 != 0 {
            header.push(' ');
        }
        header.push('\n');
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
        bytes.extend_from_slice(header.as_bytes());
        let data_offset = bytes.len() as u64;
        std::fs::write(&p, bytes).unwrap();
        // Sparse data of the declared size, so that the header's length check passes.
        std::fs::OpenOptions::new()
            .write(true)
            .open(&p)
            .unwrap()
            .set_len(data_offset + 16 * (MAX_SCAN_POINTS as u64 + 1))
            .unwrap();
        let e = read_lidar_scan(&p).unwrap_err().to_string();
        assert!(e.contains("huge.npy") && e.contains("MAX_SCAN_POINTS"), "{e}");
    }

    #[test]
    fn npy_shapes_and_dtypes() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        npy::write(&p, &ndarray::arr2(&[[1.0f32, 2.0, 3.0]])).unwrap();
        let s = read_lidar_scan(&p).unwrap();
        assert!(!s.has_intensity);
        assert_eq!(s.points, vec![[1.0, 2.0, 3.0, 0.0]]);
        npy::write(&p, &ndarray::arr2(&[[1.0f64, 2.0, 3.0]])).unwrap();
        assert!(read_lidar_scan(&p).unwrap_err().to_string().contains("float32"));
        npy::write(&p, &ndarray::arr2(&[[1.0f32, 2.0, 3.0, 4.0, 5.0]])).unwrap();
        assert!(read_lidar_scan(&p).unwrap_err().to_string().contains("(N, 3) or (N, 4)"));
        let m = dir.path().join("m.npy");
        write_mask_npy(&m, &[true, false]).unwrap();
        let back: Array1<bool> = npy::read(&m).unwrap();
        assert_eq!(back.to_vec(), vec![true, false]);
    }
}
