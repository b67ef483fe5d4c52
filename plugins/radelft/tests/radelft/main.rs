//! Integration tests of the RaDelft plugin, one module per topic. Every fixture is written by
//! the tests themselves (`fixtures`: a MATLAB v5 compressed writer, LiDAR and odometry files).

mod adc_file;
mod capture_writer;
mod fixtures;
mod mat;
mod scene;
mod ti;
