//! [`MatCubes`]: the [`CubeFileReader`] of prepared RaDelft scenes (`cube_index.json` with
//! `"format": "radelft-mat-v7"`, written by `radar-ogm prepare --radelft`).

use std::path::Path;

use radar_ogm::dataset::CubeFileReader;
use radar_ogm::{PolarGeometry, RdaCube};

use crate::mat;

/// The `format` of RaDelft cube indices.
pub const FORMAT: &str = "radelft-mat-v7";

/// The layout text written into `cube_index.json`.
pub const LAYOUT: &str = "MATLAB v7 (zlib miCOMPRESSED) .mat, variable radarCube, single, column-major [range, doppler, azimuth]; elevation: elevationIndex uint8 1-based";

/// Reads `Pow_Frame_<n>.mat` cubes for [`radar_ogm::dataset::SceneReader::open_with`].
#[derive(Clone, Copy, Debug, Default)]
pub struct MatCubes;

impl MatCubes {
    /// As a shared reader for [`radar_ogm::dataset::SceneReader::open_with`].
    pub fn shared() -> std::sync::Arc<dyn CubeFileReader> {
        std::sync::Arc::new(MatCubes)
    }
}

impl CubeFileReader for MatCubes {
    fn format(&self) -> &str {
        FORMAT
    }
    fn read_cube_into(&self, path: &Path, geometry: &PolarGeometry, out: &mut RdaCube) -> radar_ogm::Result<()> {
        Ok(mat::read_pow_into(path, geometry, out)?)
    }
}
