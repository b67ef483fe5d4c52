//! ADC frame files (`.npy` complex64 and raw f32 I/Q): bad input and round trips (moved from
//! the frontend plugin with the readers).

use ndarray::Array3;
use num_complex::Complex32;
use radar_ogm::{AdcFrame, SensorConfig};
use radar_ogm_radelft::{adc_file as io, RadelftError};

#[test]
fn bad_files_name_the_file_and_the_problem() {
    let s = SensorConfig::compact();
    let dir = tempfile::tempdir().unwrap();
    // wrong dtype
    let p = dir.path().join("f32.npy");
    radar_ogm::npy::write(&p, &Array3::<f32>::zeros((128, 32, 12))).unwrap();
    let e = io::read_adc(&p, &s).unwrap_err();
    assert!(matches!(e, RadelftError::WrongDtype { .. }), "{e}");
    assert!(e.to_string().contains("f32.npy") && e.to_string().contains("<f4"), "{e}");
    // wrong shape
    let p = dir.path().join("shape.npy");
    io::write_adc_npy(&p, &AdcFrame { data: Array3::zeros((128, 32, 11)) }).unwrap();
    let e = io::read_adc(&p, &s).unwrap_err();
    assert!(matches!(e, RadelftError::WrongShape { .. }), "{e}");
    assert!(e.to_string().contains("shape.npy"), "{e}");
    // truncated
    let p = dir.path().join("trunc.npy");
    io::write_adc_npy(&p, &AdcFrame::zeros(&s)).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() - 8]).unwrap();
    let e = io::read_adc(&p, &s).unwrap_err();
    assert!(matches!(e, RadelftError::WrongLength { .. }), "{e}");
    // not npy
    let p = dir.path().join("junk.npy");
    std::fs::write(&p, b"hello").unwrap();
    assert!(matches!(io::read_adc(&p, &s).unwrap_err(), RadelftError::BadHeader { .. }));
    // raw of the wrong size
    let p = dir.path().join("frame.bin");
    std::fs::write(&p, vec![0u8; 100]).unwrap();
    let e = io::read_adc(&p, &s).unwrap_err();
    assert!(
        matches!(e, RadelftError::WrongLength { expected_bytes, .. } if expected_bytes == 128 * 32 * 12 * 8),
        "{e}"
    );
    // missing
    assert!(matches!(io::read_adc(&dir.path().join("none.npy"), &s).unwrap_err(), RadelftError::Io { .. }));
    // NaN in a file
    let p = dir.path().join("nan.bin");
    let mut adc = AdcFrame::zeros(&s);
    adc.data[[1, 2, 3]] = Complex32::new(0.0, f32::INFINITY);
    io::write_adc_raw(&p, &adc).unwrap();
    let e = io::read_adc(&p, &s).unwrap_err();
    assert!(e.to_string().contains("(sample 1, loop 2, channel 3)"), "{e}");
}

#[test]
fn files_round_trip() {
    let s = SensorConfig::compact();
    let dir = tempfile::tempdir().unwrap();
    let mut adc = AdcFrame::zeros(&s);
    for (i, x) in adc.data.iter_mut().enumerate() {
        *x = Complex32::new(i as f32 * 0.5, -(i as f32));
    }
    let p = dir.path().join("a.npy");
    io::write_adc_npy(&p, &adc).unwrap();
    assert_eq!(io::read_adc(&p, &s).unwrap(), adc);
    let p = dir.path().join("a.bin");
    io::write_adc_raw(&p, &adc).unwrap();
    assert_eq!(io::read_adc(&p, &s).unwrap(), adc);
}
