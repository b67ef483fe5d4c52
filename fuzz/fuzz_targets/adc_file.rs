//! Fuzz target: arbitrary bytes as an ADC frame file (raw f32 I/Q and complex64 `.npy`) for the
//! compact sensor, then through the frontend.
//!
//! Invariants: a file is accepted only with exactly the sensor's (samples, loops, channels)
//! and finite samples within ±`MAX_ADC_SAMPLE`; the frontend turns an accepted frame into a cube of the sensor's
//! geometry whose magnitudes are finite and ≥ 0; every error names the file.
#![no_main]

#[path = "common.rs"]
mod common;

use std::cell::RefCell;

use libfuzzer_sys::fuzz_target;
use radar_ogm::{RadarFrontend, RdaCube, SensorConfig};
use radar_ogm_frontend::{CascadeFrontend, FrontendParams};
use radar_ogm_radelft::adc_file;

thread_local! {
    static FRONTEND: RefCell<Option<(CascadeFrontend, RdaCube)>> = const { RefCell::new(None) };
}

fuzz_target!(|data: &[u8]| FRONTEND.with_borrow_mut(|slot| {
    let sensor = SensorConfig::compact();
    let (fe, cube) = slot.get_or_insert_with(|| {
        let fe = CascadeFrontend::new(sensor.clone(), FrontendParams::default()).expect("compact frontend");
        let cube = RdaCube::zeros(fe.geometry());
        (fe, cube)
    });
    for name in ["adc.bin", "adc.npy"] {
        let path = common::file(name, data);
        match adc_file::read_adc(&path, &sensor) {
            Ok(adc) => {
                assert_eq!(adc.data.dim(), (sensor.samples_per_chirp, sensor.chirp_loops, sensor.virtual_channels()));
                assert!(adc.data.iter().all(|x| radar_ogm::adc::sample_in_range(*x)));
                fe.process(&adc, cube).expect("the frontend accepts a checked frame");
                assert!(cube.as_slice().iter().all(|v| v.is_finite() && *v >= 0.0), "non-finite or negative magnitude");
            }
            Err(e) => common::assert_names(&e.to_string(), &path),
        }
    }
}));
