//! # radar-ogm-radelft
//!
//! The RaDelft dataset's readers in one crate (facts: `reference/radelft.md`, cited as §n):
//!
//! * [`mat`] — `Pow_Frame_<n>.mat` → [`radar_ogm::RdaCube`] (column-major [R, D, A] → row-major
//!   (R, D, A)), `Ele_Frame_<n>.mat`, `DopFold_Frame_<n>.mat`, `timestamps.mat` (§5). MATLAB
//!   v5/v7 with zlib `miCOMPRESSED` elements through the [`matfile`] crate, which reads them;
//!   this crate adds v7.3/HDF5 detection ("not supported, re-save as v7"), truncation checks and
//!   typed errors (module docs say why and how).
//! * [`lidar`] — the `rosDS/rslidar_points/<sec>.<nsec>.npy` sweeps (structured or plain).
//! * [`odometry`] — the `rosDS/<topic>.topic.json` odometry topics.
//! * [`scene`] — a scene folder as a [`radar_ogm::FrameSource`]: cubes, LiDAR and odometry
//!   synchronised by nearest timestamp with stated maximum offsets; frames beyond them are
//!   reported and skipped ([`scene::RadelftScene::skipped`]).
//! * [`rig`] — sensor configuration and extrinsics of the rig, each number with its source.
//! * [`cube_index`] — the [`radar_ogm::dataset::CubeFileReader`] for prepared scenes whose
//!   `cube_index.json` points at the `.mat` files instead of a `cubes.npy`.
//! * [`ti`] and [`adc_file`] — TI MMWCAS raw captures (the `RawData` folders, §1) and ADC frame
//!   files (`.npy` complex64 / raw f32 I/Q), moved here from the frontend plugin so that it is
//!   signal processing only; the CLI combines the two.
//!
//! ```no_run
//! use radar_ogm::FrameSource;
//! use radar_ogm_radelft::scene::{RadelftParams, RadelftScene};
//!
//! let mut scene = RadelftScene::open("RaDelft/Scene1", &RadelftParams::default())?;
//! for s in scene.skipped() {
//!     eprintln!("frame {} skipped: {}", s.frame, s.reason);
//! }
//! while let Some(frame) = scene.next_frame()? {
//!     let _cube = frame.radar; // (500, 128, 240) linear magnitude, with frame.lidar and the odometry
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]
// Library code returns typed errors instead of panicking (issue 16): an `unwrap`/`expect` or an
// index that could panic needs a targeted `allow` with the reason it cannot fail (numeric kernels
// carry a module-level `allow` stating the invariant that bounds their indices). Tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing))]

pub mod adc_file;
pub mod cube_index;
pub mod error;
pub mod lidar;
pub mod mat;
pub mod odometry;
pub mod rig;
pub mod scene;
pub mod ti;

pub use cube_index::MatCubes;
pub use error::RadelftError;
pub use scene::{RadelftParams, RadelftScene};
pub use ti::{TiCalibration, TiCapture};

/// The plugin's name, used as the label of its errors (`radelft.<field>`).
pub const NAME: &str = "radelft";
