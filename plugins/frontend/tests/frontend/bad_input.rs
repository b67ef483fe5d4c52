//! Bad input → typed errors.

use ndarray::{Array2, Array3};
use num_complex::Complex32;
use radar_ogm::{AdcFrame, Error, RadarFrontend, RdaCube, SensorConfig};
use radar_ogm_frontend::{CascadeFrontend, FrontendError, FrontendParams};

fn compact_frontend() -> CascadeFrontend {
    CascadeFrontend::new(SensorConfig::compact(), FrontendParams::default()).unwrap()
}

#[test]
fn wrong_sample_and_channel_counts() {
    let s = SensorConfig::compact();
    let mut fe = compact_frontend();
    let mut cube = RdaCube::zeros(fe.geometry());
    let adc = AdcFrame { data: Array3::zeros((s.samples_per_chirp - 1, s.chirp_loops, s.virtual_channels())) };
    let e = fe.process(&adc, &mut cube).unwrap_err();
    assert!(matches!(e, Error::Shape { .. }), "{e}");
    assert!(e.to_string().contains("sample count"), "{e}");
    let adc = AdcFrame { data: Array3::zeros((s.samples_per_chirp, s.chirp_loops, s.virtual_channels() + 1)) };
    let e = fe.process(&adc, &mut cube).unwrap_err();
    assert!(e.to_string().contains("virtual-channel count"), "{e}");
    let adc = AdcFrame { data: Array3::zeros((s.samples_per_chirp, s.chirp_loops + 2, s.virtual_channels())) };
    assert!(fe.process(&adc, &mut cube).unwrap_err().to_string().contains("chirp-loop count"));
}

#[test]
fn wrong_cube_and_fold_buffers() {
    let mut fe = compact_frontend();
    let adc = AdcFrame::zeros(&SensorConfig::compact());
    let mut wrong = RdaCube::zeros(&radar_ogm::PolarGeometry::radelft());
    assert!(matches!(fe.process(&adc, &mut wrong), Err(Error::Shape { .. })));
    let mut cube = RdaCube::zeros(fe.geometry());
    let mut fold = Array2::zeros((3, 3));
    assert!(fe.process_with_fold(&adc, &mut cube, &mut fold).is_err());
}

#[test]
fn non_finite_sample_is_located() {
    let s = SensorConfig::compact();
    let mut fe = compact_frontend();
    let mut cube = RdaCube::zeros(fe.geometry());
    let mut adc = AdcFrame::zeros(&s);
    adc.data[[5, 6, 0]] = Complex32::new(f32::NAN, 0.0);
    let e = fe.process(&adc, &mut cube).unwrap_err();
    assert!(matches!(e, Error::NonFinite { .. }), "{e}");
    assert!(e.to_string().contains("(sample 5, loop 6, channel 0)"), "{e}");
}

#[test]
fn config_inconsistencies() {
    let mut s = SensorConfig::compact();
    s.range_crop.len = 300; // beyond the 256-point range FFT
    let e = CascadeFrontend::new(s, FrontendParams::default()).unwrap_err();
    // A core parameter check surfaces as the plugin's own `InvalidParams`, naming the field.
    assert!(matches!(&e, FrontendError::InvalidParams { field, .. } if field == "range_crop"), "{e}");

    // A crop start near usize::MAX used to wrap in `start + len` and panic on slice indexing.
    let mut s = SensorConfig::compact();
    s.range_crop.start = usize::MAX - 1;
    let e = CascadeFrontend::new(s, FrontendParams::default()).unwrap_err();
    assert!(
        matches!(&e, FrontendError::InvalidParams { field, reason } if field == "range_crop" && reason.contains("overflows")),
        "{e}"
    );

    // Sizes are bounded: 2^30 samples per chirp would need gigabytes per frame.
    let mut s = SensorConfig::compact();
    s.samples_per_chirp = 1 << 30;
    s.range_fft_size = 1 << 30;
    let e = CascadeFrontend::new(s, FrontendParams::default()).unwrap_err();
    assert!(matches!(&e, FrontendError::InvalidParams { field, .. } if field == "samples_per_chirp"), "{e}");

    let mut s = SensorConfig::compact();
    s.azimuth_crop.start = 10; // 10 + 64 > 68
    assert!(CascadeFrontend::new(s, FrontendParams::default()).is_err());

    let mut s = SensorConfig::compact();
    s.virtual_array.tx_azimuth = vec![0, 5, 10]; // positions 4 and 9 missing from the ULA
    let e = CascadeFrontend::new(s, FrontendParams::default()).unwrap_err();
    assert!(e.to_string().contains("gap"), "{e}");

    let mut s = SensorConfig::compact();
    s.virtual_array.tx_azimuth = vec![0, 4, 8]; // filled 12-element ULA, but no overlap pairs
    let e = CascadeFrontend::new(s.clone(), FrontendParams::default()).unwrap_err();
    assert!(matches!(e, FrontendError::InvalidParams { .. }), "{e}");
    assert!(CascadeFrontend::new(s, FrontendParams::without_tdma()).is_ok());
}
