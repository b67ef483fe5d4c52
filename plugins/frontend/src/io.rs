//! Output files of the frontend: the cube as `.npy` f32 (R, D, A) and the Doppler fold as
//! `.npy` int16 (R, D). (ADC input files — `.npy` frames, raw f32 I/Q frames and TI MMWCAS raw
//! captures — are read by the `radar-ogm-radelft` plugin, so this crate is signal processing only.)

use std::path::Path;

use ndarray::Array2;

use radar_ogm::npy;
use radar_ogm::RdaCube;

use crate::error::FrontendError;

/// Write a cube as `.npy` f32 (R, D, A).
pub fn write_cube_npy(path: &Path, cube: &RdaCube) -> Result<(), FrontendError> {
    Ok(npy::write(path, &cube.view())?)
}

/// Write a Doppler fold as `.npy` int16 (R, D).
pub fn write_fold_npy(path: &Path, fold: &Array2<i16>) -> Result<(), FrontendError> {
    Ok(npy::write(path, fold)?)
}
