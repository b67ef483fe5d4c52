//! The range–Doppler–azimuth cube.
#![allow(
    clippy::indexing_slicing,
    reason = "layout conversion of a cube whose (R, D, A) shape was checked against the geometry; the ranges are rows of that shape"
)]

use ndarray::{Array2, Array3, ArrayView3, ArrayViewMut3, Axis};

use crate::error::{Error, Result};
use crate::geometry::PolarGeometry;

/// A radar cube of **linear magnitude** |X| (not power, not dB), f32, shape (R, D, A),
/// row-major with azimuth fastest — RaDelft's axis order. Networks take (D, R, A); convert once
/// with [`RdaCube::to_dra`] or [`RdaCube::write_dra`] at the ONNX boundary.
#[derive(Clone, Debug, PartialEq)]
pub struct RdaCube {
    data: Array3<f32>,
}

impl Default for RdaCube {
    /// An empty 0 × 0 × 0 cube (no allocation): a placeholder buffer that a source or frontend
    /// resizes on first use.
    fn default() -> Self {
        RdaCube { data: Array3::zeros((0, 0, 0)) }
    }
}

impl RdaCube {
    /// A zero cube for a geometry (use it as the caller-owned buffer of a frontend).
    pub fn zeros(geometry: &PolarGeometry) -> Self {
        RdaCube { data: Array3::zeros(geometry.cube_shape()) }
    }

    /// Wrap an (R, D, A) array, checking its shape against the geometry and that every value is
    /// finite and non-negative.
    pub fn from_array(data: Array3<f32>, geometry: &PolarGeometry) -> Result<Self> {
        let expected = geometry.cube_shape();
        if data.dim() != expected {
            return Err(Error::shape(
                format!("RdaCube for geometry `{}`", geometry.name()),
                format!("{expected:?} (R, D, A)"),
                format!("{:?}", data.dim()),
            ));
        }
        let data = if data.is_standard_layout() { data } else { data.as_standard_layout().to_owned() };
        let slice = data.as_slice().unwrap_or(&[]);
        if let Some((i, &v)) = slice.iter().enumerate().find(|(_, v)| !v.is_finite() || **v < 0.0) {
            let (d, a) = (expected.1, expected.2);
            let location = format!("(range {}, doppler {}, azimuth {})", i / (d * a), (i / a) % d, i % a);
            let value = v as f64;
            return Err(if value.is_finite() {
                Error::InvalidValue {
                    what: "RdaCube magnitude".into(),
                    location,
                    value,
                    requirement: "a linear magnitude must be ≥ 0".into(),
                }
            } else {
                Error::NonFinite { what: "RdaCube magnitude".into(), location, value }
            });
        }
        Ok(RdaCube { data })
    }

    /// Shape (R, D, A).
    pub fn dim(&self) -> (usize, usize, usize) {
        self.data.dim()
    }
    /// View of the (R, D, A) data.
    pub fn view(&self) -> ArrayView3<'_, f32> {
        self.data.view()
    }
    /// Mutable view (frontends and simulators write here).
    pub fn view_mut(&mut self) -> ArrayViewMut3<'_, f32> {
        self.data.view_mut()
    }
    /// The flat row-major data.
    #[allow(
        clippy::expect_used,
        reason = "every constructor (zeros, from_array) stores a standard-layout array and views cannot re-stride it"
    )]
    pub fn as_slice(&self) -> &[f32] {
        self.data.as_slice().expect("RdaCube is always standard layout")
    }
    /// The flat row-major data, mutable.
    #[allow(
        clippy::expect_used,
        reason = "every constructor (zeros, from_array) stores a standard-layout array and views cannot re-stride it"
    )]
    pub fn as_slice_mut(&mut self) -> &mut [f32] {
        self.data.as_slice_mut().expect("RdaCube is always standard layout")
    }
    /// The underlying array.
    pub fn into_array(self) -> Array3<f32> {
        self.data
    }
    /// Error unless this cube has the geometry's shape.
    pub fn check_geometry(&self, geometry: &PolarGeometry) -> Result<()> {
        if self.dim() != geometry.cube_shape() {
            return Err(Error::shape(
                format!("RdaCube for geometry `{}`", geometry.name()),
                format!("{:?}", geometry.cube_shape()),
                format!("{:?}", self.dim()),
            ));
        }
        Ok(())
    }

    /// Doppler-mean range–azimuth map (R, A) (thesis eq. 3.13).
    pub fn doppler_mean(&self) -> Array2<f32> {
        self.data.mean_axis(Axis(1)).unwrap_or_else(|| Array2::zeros((self.dim().0, self.dim().2)))
    }

    /// Doppler-max range–azimuth map (R, A) (thesis eq. 3.14).
    pub fn doppler_max(&self) -> Array2<f32> {
        let (r, _, a) = self.dim();
        let mut out = Array2::zeros((r, a));
        self.doppler_max_into(&mut out);
        out
    }

    /// Doppler-max map written into a caller-owned (R, A) buffer (resized if needed).
    pub fn doppler_max_into(&self, out: &mut Array2<f32>) {
        let (r, _, a) = self.dim();
        if out.dim() != (r, a) {
            *out = Array2::zeros((r, a));
        }
        for (mut row, plane) in out.outer_iter_mut().zip(self.data.outer_iter()) {
            row.fill(0.0);
            for spectrum in plane.outer_iter() {
                row.zip_mut_with(&spectrum, |m, &v| *m = m.max(v));
            }
        }
    }

    /// Doppler-summed power Σ_d |X|² (R, A), the CFAR's 2-D input.
    pub fn doppler_power_sum(&self) -> Array2<f32> {
        let (r, _, a) = self.dim();
        let mut out = Array2::zeros((r, a));
        for (mut row, plane) in out.outer_iter_mut().zip(self.data.outer_iter()) {
            for spectrum in plane.outer_iter() {
                row.zip_mut_with(&spectrum, |m, &v| *m += v * v);
            }
        }
        out
    }

    /// The (D, R, A) network layout, as a new array.
    pub fn to_dra(&self) -> Array3<f32> {
        self.data.view().permuted_axes([1, 0, 2]).as_standard_layout().to_owned()
    }

    /// Write the (D, R, A) layout into a caller-owned slice of length D·R·A.
    pub fn write_dra(&self, out: &mut [f32]) -> Result<()> {
        let (r, d, a) = self.dim();
        if out.len() != r * d * a {
            return Err(Error::shape("(D, R, A) output buffer", r * d * a, out.len()));
        }
        let src = self.as_slice();
        for ri in 0..r {
            for di in 0..d {
                let s = &src[(ri * d + di) * a..(ri * d + di + 1) * a];
                out[(di * r + ri) * a..(di * r + ri + 1) * a].copy_from_slice(s);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_and_layout() {
        let g = PolarGeometry::compact();
        let mut c = RdaCube::zeros(&g);
        c.view_mut()[[3, 5, 7]] = 2.0;
        c.view_mut()[[3, 6, 7]] = 1.0;
        assert_eq!(c.doppler_max()[[3, 7]], 2.0);
        assert!((c.doppler_mean()[[3, 7]] - 3.0 / 32.0).abs() < 1e-7);
        assert_eq!(c.doppler_power_sum()[[3, 7]], 5.0);
        let dra = c.to_dra();
        assert_eq!(dra.dim(), (32, 128, 64));
        assert_eq!(dra[[5, 3, 7]], 2.0);
        let mut buf = vec![0.0; 32 * 128 * 64];
        c.write_dra(&mut buf).unwrap();
        assert_eq!(buf.as_slice(), dra.as_slice().unwrap());
    }

    #[test]
    fn rejects_bad_input() {
        let g = PolarGeometry::compact();
        assert!(RdaCube::from_array(Array3::zeros((2, 2, 2)), &g).is_err());
        let mut a = Array3::zeros(g.cube_shape());
        a[[1, 2, 3]] = f32::NAN;
        let e = RdaCube::from_array(a, &g).unwrap_err().to_string();
        assert!(e.contains("range 1, doppler 2, azimuth 3"), "{e}");
    }
}
