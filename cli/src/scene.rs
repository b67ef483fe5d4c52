//! Opening scene folders: the one place the CLI does it, so every command reads both kinds of
//! DESIGN.md §4 scene — cubes in `cubes.npy`, or (a prepared RaDelft scene) `cube_index.json`
//! pointing at the dataset's `.mat` files, read by `radar-ogm-radelft`.

use std::path::Path;

use radar_ogm::dataset::SceneReader;

/// Open a scene folder with every cube-file reader the CLI knows.
pub fn open(dir: impl AsRef<Path>) -> radar_ogm::Result<SceneReader> {
    SceneReader::open_with(dir, &[radar_ogm_radelft::MatCubes::shared()])
}
