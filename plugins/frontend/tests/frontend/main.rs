//! Integration tests of the cascade frontend, one module per topic.

mod bad_input;
mod closed_form;
mod devkit;
mod naive;
mod reference;
mod scaling;
mod sim;

use radar_ogm::{RadarFrontend, RdaCube, SensorConfig};
use radar_ogm_frontend::{CascadeFrontend, FrontendParams};

/// Run the fast chain once; returns the cube and the Doppler fold.
pub fn run_fast(
    sensor: &SensorConfig,
    params: FrontendParams,
    adc: &radar_ogm::AdcFrame,
) -> (RdaCube, ndarray::Array2<i16>) {
    let mut fe = CascadeFrontend::new(sensor.clone(), params).expect("valid sensor");
    let mut cube = RdaCube::zeros(fe.geometry());
    fe.process(adc, &mut cube).expect("process");
    (cube, fe.doppler_fold().to_owned())
}

/// (range row, Doppler bin, azimuth column) of the cube maximum.
pub fn argmax3(cube: &RdaCube) -> (usize, usize, usize) {
    let (_, d, a) = cube.dim();
    let (i, _) =
        cube.as_slice().iter().enumerate().fold((0, f32::MIN), |best, (i, &v)| if v > best.1 { (i, v) } else { best });
    (i / (d * a), (i / a) % d, i % a)
}
