//! A point target encoded into a TI MMWCAS capture (`radar-ogm-radelft`), read back and run
//! through the cascade frontend (`radar-ogm-frontend`): a test that needs both plugins, so it
//! lives here (plugins never import each other).

use radar_ogm::geometry::BinCrop;
use radar_ogm::{AdcFrame, RadarFrontend, RdaCube};
use radar_ogm_frontend::{CascadeFrontend, FrontendParams};
use radar_ogm_radelft::ti::TiCapture;

#[path = "../plugins/radelft/tests/radelft/capture_writer.rs"]
mod capture_writer;
#[path = "../plugins/frontend/tests/frontend/sim.rs"]
#[allow(dead_code)]
mod sim;

use capture_writer::{quantise, reduced_radelft, write_capture_frames};
use sim::{azimuth_of_column, range_of_row, simulate, Target};

/// (range row, Doppler bin, azimuth column) of the cube maximum.
fn argmax3(cube: &RdaCube) -> (usize, usize, usize) {
    let (_, d, a) = cube.dim();
    let (i, _) =
        cube.as_slice().iter().enumerate().fold((0, f32::MIN), |best, (i, &v)| if v > best.1 { (i, v) } else { best });
    (i / (d * a), (i / a) % d, i % a)
}

/// A point target encoded into a TI capture, read back, through `CascadeFrontend`: its peak
/// lands at the expected range row, zero Doppler and azimuth column, as the unquantised frame.
#[test]
fn point_target_through_capture_and_frontend() {
    let s = reduced_radelft("radelft-e2e", 64, 16, BinCrop { start: 10, len: 116 });
    let (row, col) = (57.3, 141.6);
    let adc = simulate(&s, &[Target::new(range_of_row(&s, row), 0.0, azimuth_of_column(&s, col))], 0.01, 5);
    let dir = tempfile::tempdir().expect("tempdir");
    write_capture_frames(dir.path(), &s, 3, &[quantise(&adc, 4000.0)]);

    let mut cap = TiCapture::open(dir.path(), &s).expect("open");
    assert_eq!(cap.frames(), 1);
    let mut read = AdcFrame::zeros(&s);
    cap.read_frame(0, &mut read).expect("read");
    let mut fe = CascadeFrontend::new(s.clone(), FrontendParams::default()).expect("frontend");
    let mut cube = RdaCube::zeros(fe.geometry());
    fe.process(&read, &mut cube).expect("process");
    let (r, d, a) = argmax3(&cube);
    assert!(r.abs_diff(57) <= 1, "range row {r}, expected {row}");
    assert_eq!(d, 8, "zero Doppler is bin D/2");
    assert!(a.abs_diff(142) <= 1, "azimuth column {a}, expected {col}");
    let mut reference = RdaCube::zeros(fe.geometry());
    fe.process(&adc, &mut reference).expect("process");
    assert_eq!(argmax3(&reference), (r, d, a), "same peak as the unquantised frame");
}
