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
    if let Some(i) = scan.points.iter().position(|p| !p[..fields].iter().all(|v| v.is_finite())) {
        return Err(format_err(path, format!("point {i} has a non-finite field: {:?}", &scan.points[i][..fields])));
    }
    Ok(scan)
}

/// Read a KITTI `.bin`: headerless little-endian float32, 4 per point.
pub fn read_kitti_bin(path: &Path) -> Result<LidarScan> {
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
            let f = |k: usize| f32::from_le_bytes([c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]]);
            [f(0), f(1), f(2), f(3)]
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
    let arr: ArrayD<f32> = npy::read(path)?;
    let shape = arr.shape().to_vec();
    if shape.len() != 2 || !(shape[1] == 3 || shape[1] == 4) {
        return Err(format_err(path, format!("expected shape (N, 3) or (N, 4), found {shape:?}")));
    }
    let c = shape[1];
    let flat: Vec<f32> = arr.iter().copied().collect();
    let points = flat.chunks_exact(c).map(|r| [r[0], r[1], r[2], if c == 4 { r[3] } else { 0.0 }]).collect();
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
