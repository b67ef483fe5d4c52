//! `radar-ogm-sim`: a synthetic driving world (scenes, ego motion, LiDAR, radar, odometry).
#![deny(missing_docs)]

pub mod config;
pub mod ego;
pub mod error;
pub mod extract;
pub mod lidar;
pub mod picture;
pub mod radar;
pub mod raycast;
pub mod realism;
pub mod scatterer;
pub mod scene;
pub mod source;

pub use config::{RadarLevel, SimConfig};
pub use error::SimError;
pub use source::SimSource;
