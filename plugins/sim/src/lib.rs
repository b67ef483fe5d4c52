//! `radar-ogm-sim`: a synthetic driving world (scenes, ego motion, LiDAR, radar, odometry).
//!
//! Under construction: the world side (scene, ego, LiDAR, scatterer extraction, FrameSource)
//! and the radar side (ADC-level and cube-level synthesis from [`scatterer::Scatterer`]s) are
//! built in parallel and meet at the scatterer list.
#![deny(missing_docs)]

pub mod error;
pub mod radar;
pub mod scatterer;

pub use error::SimError;
