//! TI MMWCAS cascade capture reader: layout, frame numbering, calibration, bad input (moved from
//! the frontend plugin; the point target through capture and frontend is in the root
//! `tests/radelft_capture.rs`, which may combine plugins).

use std::f64::consts::PI;
use std::fs::OpenOptions;
use std::io::{Seek, SeekFrom, Write};
use std::path::Path;

use num_complex::{Complex32, Complex64};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use radar_ogm::{AdcFrame, SensorConfig};
use radar_ogm_radelft::ti::{
    frame_bytes_per_device, sample_byte_offset, TiCalibration, TiCapture, DEVICES, TI_CASCADE_RX_ID,
};
use radar_ogm_radelft::RadelftError;

use crate::capture_writer::{data_name, small_sensor, write_capture_frames, write_capture_raw, write_idx};

/// (device, n, l, t, r, byte offset in the frame, I, Q, output channel v).
type Poke = (usize, usize, usize, usize, usize, u64, i16, i16, usize);

/// Hand-computed byte offsets in full RaDelft-sized files (sparse, zero-filled), and where each
/// poked sample lands after the device concatenation and the RX reorder.
#[test]
fn radelft_layout_hand_computed_offsets() {
    let s = SensorConfig::radelft();
    let fb = frame_bytes_per_device(&s);
    assert_eq!(fb, 6_291_456, "radelft.md §1: 6 291 456 bytes per frame and device");
    // (device, n, l, t, r, hand-computed byte offset within the frame, I, Q, expected channel v)
    // offset = 2 bytes · (IQ + 2·(r + 4·(n + 256·(t + 12·l)))).
    // slave2 RX r=1 is device-order RX 10 (1-based); TI_Cascade_RX_ID(10) = 10 → k = 9: v = 16·7 + 9.
    // master RX 0 is RX 1; TI_Cascade_RX_ID(5) = 1 → k = 4: v = 4.
    // slave1 RX 2 is RX 7; TI_Cascade_RX_ID(15) = 7 → k = 14: v = 14.
    // slave3 RX 3 is RX 16; TI_Cascade_RX_ID(4) = 16 → k = 3: v = 16·11 + 3 = 179; last 4 bytes.
    let pokes: [Poke; 4] = [
        (2, 5, 3, 7, 1, 176_212, 1234, -567, 121),
        (0, 0, 0, 0, 0, 0, 7, -8, 4),
        (1, 1, 0, 0, 2, 24, i16::MAX, i16::MIN, 14),
        (3, 255, 127, 11, 3, 6_291_452, -1, 1, 179),
    ];
    let dir = tempfile::tempdir().expect("tempdir");
    for (d, device) in DEVICES.iter().enumerate() {
        let path = dir.path().join(format!("{device}_0000_data.bin"));
        let mut f = OpenOptions::new().create(true).write(true).truncate(true).open(&path).expect("create");
        f.set_len(2 * fb).expect("set_len");
        // File frame 0 (skipped) gets a decoy at the same positions.
        for &(pd, n, l, t, r, off, i, q, _) in &pokes {
            if pd != d {
                continue;
            }
            assert_eq!(sample_byte_offset(&s, n, l, t, r), off, "offset formula at {:?}", (n, l, t, r));
            for (frame, (i, q)) in [(0u64, (99i16, 99i16)), (1, (i, q))] {
                f.seek(SeekFrom::Start(frame * fb + off)).expect("seek");
                f.write_all(&i.to_le_bytes()).expect("write");
                f.write_all(&q.to_le_bytes()).expect("write");
            }
        }
        write_idx(&dir.path().join(format!("{device}_0000_idx.bin")), 2);
    }
    let mut cap = TiCapture::open(dir.path(), &s).expect("open");
    assert_eq!(cap.frames(), 1, "2 valid frames, the first skipped");
    let mut adc = AdcFrame::zeros(&s);
    cap.read_frame(0, &mut adc).expect("read");
    for &(_, n, l, _, _, _, i, q, v) in &pokes {
        assert_eq!(adc.data[[n, l, v]], Complex32::new(i as f32, q as f32), "sample {n} loop {l} channel {v}");
    }
    let nonzero = adc.data.iter().filter(|x| x.re != 0.0 || x.im != 0.0).count();
    assert_eq!(nonzero, pokes.len(), "nothing else is non-zero");
    assert!(matches!(cap.read_frame(1, &mut adc), Err(RadelftError::FrameOutOfRange { index: 1, frames: 1 })));
}

/// The RX reorder table itself, spelled out per radelft.md §1.
#[test]
fn rx_reorder_table() {
    assert_eq!(TI_CASCADE_RX_ID, [13, 14, 15, 16, 1, 2, 3, 4, 9, 10, 11, 12, 5, 6, 7, 8]);
    let map = radar_ogm_radelft::ti::device_rx_to_output();
    // Device-order RX 1 (master RX 1) → output 5 (1-based); RX 13 (slave3 RX 1) → output 1.
    assert_eq!(map[0], 4);
    assert_eq!(map[12], 0);
    assert_eq!(map[4], 12);
    assert_eq!(map[8], 8);
}

/// Random frames round-trip exactly through the encoder and reader.
#[test]
fn random_frames_round_trip() {
    let s = small_sensor();
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let n = s.samples_per_chirp * s.chirp_loops * s.virtual_channels();
    let frames: Vec<Vec<(i16, i16)>> = (0..2).map(|_| (0..n).map(|_| (rng.gen(), rng.gen())).collect()).collect();
    let dir = tempfile::tempdir().expect("tempdir");
    write_capture_frames(dir.path(), &s, 0, &frames);
    let mut cap = TiCapture::open(dir.path(), &s).expect("open");
    assert_eq!(cap.frames(), 2);
    let mut adc = AdcFrame::zeros(&s);
    for (k, frame) in frames.iter().enumerate() {
        cap.read_frame(k, &mut adc).expect("read");
        for (x, &(i, q)) in adc.data.iter().zip(frame) {
            assert_eq!(*x, Complex32::new(i as f32, q as f32));
        }
    }
}

/// Frame 1 of each capture file is skipped and the output numbering runs on across indices;
/// the idx count (not the file size) bounds the frames.
#[test]
fn frame_skip_and_numbering_across_captures() {
    let s = small_sensor();
    let dir = tempfile::tempdir().expect("tempdir");
    // Capture 0002: 4 frames in the files, 3 valid; capture 0010: 2 frames, 2 valid.
    let tag = |idx: u32, f: usize| (100 * idx as i16 + f as i16, -(idx as i16) - 1);
    write_capture_raw(dir.path(), &s, 10, 2, 2, |f, _, _, _, _, _| tag(10, f));
    write_capture_raw(dir.path(), &s, 2, 4, 3, |f, _, _, _, _, _| tag(2, f));
    let mut cap = TiCapture::open(dir.path(), &s).expect("open");
    let indices: Vec<u32> = cap.captures().iter().map(|c| c.index).collect();
    assert_eq!(indices, vec![2, 10]);
    assert_eq!(cap.frames(), 3, "(3 − 1) + (2 − 1)");
    let expected = [(2u32, 1usize), (2, 2), (10, 1)];
    let mut adc = AdcFrame::zeros(&s);
    for (k, &(idx, f)) in expected.iter().enumerate() {
        cap.read_frame(k, &mut adc).expect("read");
        let (i, q) = tag(idx, f);
        assert!(
            adc.data.iter().all(|x| *x == Complex32::new(i as f32, q as f32)),
            "output frame {k}: capture {idx:04} file frame {f}"
        );
        assert_eq!(cap.locate(k).expect("locate"), (if idx == 2 { 0 } else { 1 }, f as u64));
    }
    assert!(matches!(cap.read_frame(3, &mut adc), Err(RadelftError::FrameOutOfRange { index: 3, frames: 3 })));
}

fn random_calibration(s: &SensorConfig, rng: &mut ChaCha8Rng, fs_ratio: f64) -> TiCalibration {
    TiCalibration {
        range_mat: (0..12).map(|_| (0..16).map(|_| 161.0 + rng.gen_range(-2.0..2.0)).collect()).collect(),
        peak_val_mat: (0..12)
            .map(|_| {
                (0..16)
                    .map(|_| {
                        let z = Complex64::from_polar(rng.gen_range(0.3..3.0), rng.gen_range(-PI..PI));
                        [z.re, z.im]
                    })
                    .collect()
            })
            .collect(),
        sampling_rate_sps: s.sample_rate_hz * fs_ratio,
        slope_mhz_per_us: s.chirp_slope_hz_per_s / 1e12,
        tx_to_enable: (1..=12).rev().collect(),
        calibration_interp: 5.0,
    }
}

/// A tone whose per-(TX, device RX) frequency offset and phase are those the calibration
/// describes comes out identical on every channel after the correction (and not before).
#[test]
fn calibration_flattens_tone() {
    let s = small_sensor();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let fs_ratio = 2.0; // calibration captured at twice this f_s: δ doubles
    let cal_written = random_calibration(&s, &mut rng, fs_ratio);
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("cal.json");
    std::fs::write(&path, serde_json::to_string(&cal_written).expect("json")).expect("write cal");
    let cal = TiCalibration::from_json_file(&path).expect("read cal");
    // serde_json's float parsing may differ from the written value in the last bit.
    for (a, b) in cal.range_mat.iter().flatten().zip(cal_written.range_mat.iter().flatten()) {
        assert!((a - b).abs() < 1e-12);
    }
    assert_eq!(cal.tx_to_enable, cal_written.tx_to_enable);
    let n_s = s.samples_per_chirp as f64;
    let tx_ref = cal.tx_to_enable[0] - 1;
    let p = |tx: usize, g: usize| Complex64::new(cal.peak_val_mat[tx][g][0], cal.peak_val_mat[tx][g][1]);
    let (amp, omega0) = (8000.0, 2.0 * PI * 3.3 / n_s);
    let signal = |t: usize, g: usize, n: usize, l: usize| -> Complex64 {
        let tx = cal.tx_to_enable[t] - 1;
        let delta = (cal.range_mat[tx][g] - cal.range_mat[tx_ref][0]) * fs_ratio;
        let omega = 2.0 * PI * delta / (n_s * 5.0);
        let phi = p(tx, g).arg() - p(tx_ref, 0).arg();
        Complex64::from_polar(amp, omega0 * n as f64 + omega * n as f64 + phi + 0.1 * l as f64)
    };
    write_capture_raw(dir.path(), &s, 0, 2, 2, |_, d, n, l, t, r| {
        let x = signal(t, 4 * d + r, n, l);
        (x.re.round() as i16, x.im.round() as i16)
    });

    let mut adc = AdcFrame::zeros(&s);
    let deviation = |adc: &AdcFrame| {
        let mut worst = 0.0f64;
        for ((n, l, _), x) in adc.data.indexed_iter() {
            let want = Complex64::from_polar(amp, omega0 * n as f64 + 0.1 * l as f64);
            worst = worst.max((Complex64::new(x.re as f64, x.im as f64) - want).norm());
        }
        worst
    };
    let mut raw = TiCapture::open(dir.path(), &s).expect("open");
    raw.read_frame(0, &mut adc).expect("read");
    assert!(deviation(&adc) > 1000.0, "uncalibrated channels differ");
    let mut cap = TiCapture::open(dir.path(), &s).expect("open").with_calibration(&cal).expect("calibrate");
    cap.read_frame(0, &mut adc).expect("read");
    // int16 rounding: ≤ 0.5 per component, the unit-magnitude correction keeps it.
    let dev = deviation(&adc);
    assert!(dev < 0.75, "calibrated deviation {dev}");
}

/// The correction table's entries at hand-picked positions.
#[test]
fn calibration_table_formula() {
    let s = small_sensor();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut cal = random_calibration(&s, &mut rng, 1.0);
    cal.slope_mhz_per_us *= 0.5; // S/S_calib = 2
    let table = cal.correction_table(&s).expect("table");
    let n_s = s.samples_per_chirp;
    assert_eq!(table.len(), 12 * 16 * n_s);
    // TX slot 0 (TX id 12, the reference), RX 0: no correction at all.
    for c in &table[..n_s] {
        assert!((c - Complex32::new(1.0, 0.0)).norm() < 1e-6);
    }
    // Slot 3 = TX id 9, device RX 5, sample 7.
    let (t, g, n) = (3usize, 5usize, 7usize);
    let delta = (cal.range_mat[8][g] - cal.range_mat[11][0]) * 2.0;
    let omega = 2.0 * PI * delta / (n_s as f64 * 5.0);
    let pr = Complex64::new(cal.peak_val_mat[11][0][0], cal.peak_val_mat[11][0][1]);
    let pt = Complex64::new(cal.peak_val_mat[8][g][0], cal.peak_val_mat[8][g][1]);
    let want = Complex64::from_polar(1.0, (pr / pt).arg() - omega * n as f64);
    let got = table[(t * 16 + g) * n_s + n];
    assert!((Complex64::new(got.re as f64, got.im as f64) - want).norm() < 1e-6, "{got} vs {want}");
}

/// The JSON field names are the devkit's; `calibrationInterp` defaults to 5.
#[test]
fn calibration_json_field_names() {
    let s = small_sensor();
    let row = format!("[{}]", vec!["161.5"; 16].join(", "));
    let prow = format!("[{}]", vec!["[1.0, -0.5]"; 16].join(", "));
    let text = format!(
        r#"{{"RangeMat": [{rows}], "PeakValMat": [{prows}], "Sampling_Rate_sps": 12e6, "Slope_MHzperus": 35.003,
            "TxToEnable": [12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1]}}"#,
        rows = vec![row; 12].join(", "),
        prows = vec![prow; 12].join(", ")
    );
    let cal = TiCalibration::from_json_str(&text, Path::new("c.json")).expect("parse");
    assert_eq!(cal.calibration_interp, 5.0);
    assert_eq!(cal.range_mat[3][7], 161.5);
    assert_eq!(cal.peak_val_mat[11][15], [1.0, -0.5]);
    assert_eq!(cal.sampling_rate_sps, 12e6);
    assert_eq!(cal.slope_mhz_per_us, 35.003);
    cal.validate(&s, Path::new("c.json")).expect("valid");
    // Equal peaks and positions everywhere: the correction is the identity.
    let table = cal.correction_table(&s).expect("table");
    assert!(table.iter().all(|c| (c - Complex32::new(1.0, 0.0)).norm() < 1e-6));
}

fn err_of<T: std::fmt::Debug>(r: Result<T, RadelftError>) -> RadelftError {
    r.expect_err("bad input must fail")
}

#[test]
fn bad_captures_give_typed_errors() {
    let s = small_sensor();
    let fb = frame_bytes_per_device(&s) as usize;
    let fresh = || {
        let dir = tempfile::tempdir().expect("tempdir");
        write_capture_raw(dir.path(), &s, 0, 3, 3, |_, _, _, _, _, _| (1, 2));
        dir
    };

    let empty = tempfile::tempdir().expect("tempdir");
    let e = err_of(TiCapture::open(empty.path(), &s));
    assert!(matches!(&e, RadelftError::TiMissingFile { device, index: None, .. } if device == "master"), "{e}");

    let dir = fresh();
    std::fs::remove_file(dir.path().join(data_name(2, 0))).expect("rm");
    let e = err_of(TiCapture::open(dir.path(), &s));
    assert!(
        matches!(&e, RadelftError::TiMissingFile { device, index: Some(i), .. } if device == "slave2" && i == "0000"),
        "{e}"
    );

    let dir = fresh();
    std::fs::remove_file(dir.path().join("slave3_0000_idx.bin")).expect("rm");
    let e = err_of(TiCapture::open(dir.path(), &s));
    assert!(
        matches!(&e, RadelftError::TiMissingFile { device, what, .. } if device == "slave3" && what.contains("index file")),
        "{e}"
    );

    // slave1 has an index the master lacks.
    let dir = fresh();
    std::fs::copy(dir.path().join(data_name(1, 0)), dir.path().join(data_name(1, 1))).expect("cp");
    let e = err_of(TiCapture::open(dir.path(), &s));
    assert!(matches!(&e, RadelftError::TiMismatchedIndices { device, .. } if device == "slave1"), "{e}");

    // The index between the first and second underscore differs from the one before `_data.bin`.
    let dir = fresh();
    std::fs::write(dir.path().join("master_0001_x_0002_data.bin"), b"").expect("write");
    let e = err_of(TiCapture::open(dir.path(), &s));
    assert!(matches!(&e, RadelftError::TiBadFileName { .. }), "{e}");

    let dir = fresh();
    std::fs::write(dir.path().join("slave2_00a0_data.bin"), b"").expect("write");
    let e = err_of(TiCapture::open(dir.path(), &s));
    assert!(matches!(&e, RadelftError::TiBadFileName { .. }), "{e}");

    // Not a whole number of frames.
    let dir = fresh();
    let mut f = OpenOptions::new().append(true).open(dir.path().join(data_name(1, 0))).expect("open");
    f.write_all(&[0, 0, 0]).expect("append");
    drop(f);
    let e = err_of(TiCapture::open(dir.path(), &s));
    assert!(
        matches!(&e, RadelftError::TiPartialFrame { file_bytes, frame_bytes, .. } if *file_bytes == 3 * fb as u64 + 3 && *frame_bytes == fb as u64),
        "{e}"
    );

    // The idx declares more frames than a data file holds.
    let dir = fresh();
    write_idx(&dir.path().join("master_0000_idx.bin"), 4);
    let e = err_of(TiCapture::open(dir.path(), &s));
    assert!(matches!(&e, RadelftError::TiTooFewFrames { frames_in_file: 3, valid_frames: 4, .. }), "{e}");

    // idx header too short for the 4th word.
    let dir = fresh();
    std::fs::write(dir.path().join("master_0000_idx.bin"), [0u8; 15]).expect("write");
    let e = err_of(TiCapture::open(dir.path(), &s));
    assert!(matches!(&e, RadelftError::TiIdxHeaderTooShort { bytes: 15, needed: 16, .. }), "{e}");

    // A sensor without 4 × 4 RX.
    let dir = fresh();
    let e = err_of(TiCapture::open(dir.path(), &SensorConfig::compact()));
    assert!(matches!(&e, RadelftError::InvalidParams { field, .. } if field == "virtual_array.rx_azimuth"), "{e}");

    // A wrong-sized output buffer, an out-of-range frame.
    let mut cap = TiCapture::open(dir.path(), &s).expect("open");
    assert_eq!(cap.frames(), 2);
    let mut wrong = AdcFrame::zeros(&SensorConfig::radelft());
    assert!(matches!(err_of(cap.read_frame(0, &mut wrong)), RadelftError::Core(_)));
    let mut adc = AdcFrame::zeros(&s);
    assert!(matches!(err_of(cap.read_frame(2, &mut adc)), RadelftError::FrameOutOfRange { index: 2, frames: 2 }));
    assert!(matches!(err_of(cap.read_frame(usize::MAX, &mut adc)), RadelftError::FrameOutOfRange { .. }));
    cap.read_frame(1, &mut adc).expect("in range");

    // Zero valid frames: an empty, readable capture.
    let dir = fresh();
    write_idx(&dir.path().join("master_0000_idx.bin"), 0);
    let cap = TiCapture::open(dir.path(), &s).expect("open");
    assert_eq!(cap.frames(), 0);
}

#[test]
fn bad_calibrations_give_typed_errors() {
    let s = small_sensor();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let good = random_calibration(&s, &mut rng, 1.0);
    good.validate(&s, Path::new("c.json")).expect("valid");
    type Breaker = Box<dyn Fn(&mut TiCalibration)>;
    let cases: Vec<(&str, Breaker)> = vec![
        (
            "TxToEnable",
            Box::new(|c| {
                c.tx_to_enable.pop();
            }),
        ),
        ("TxToEnable", Box::new(|c| c.tx_to_enable[3] = 13)),
        ("TxToEnable", Box::new(|c| c.tx_to_enable[0] = 0)),
        (
            "RangeMat",
            Box::new(|c| {
                c.range_mat[2].pop();
            }),
        ),
        ("PeakValMat", Box::new(|c| c.peak_val_mat.truncate(11))),
        ("PeakValMat", Box::new(|c| c.peak_val_mat[4][7] = [0.0, 0.0])),
        ("Sampling_Rate_sps", Box::new(|c| c.sampling_rate_sps = 0.0)),
        ("Slope_MHzperus", Box::new(|c| c.slope_mhz_per_us = -1.0)),
    ];
    for (field, break_it) in cases {
        let mut c = good.clone();
        break_it(&mut c);
        let e = err_of(c.validate(&s, Path::new("c.json")));
        assert!(matches!(&e, RadelftError::Calibration { field: f, .. } if f == field), "{field}: {e}");
    }
    let e = err_of(TiCalibration::from_json_str("{\"RangeMat\": 3}", Path::new("c.json")));
    assert!(matches!(&e, RadelftError::Calibration { field, .. } if field == "RangeMat"), "{e}");
    // Unknown fields are refused (one strictness rule for every JSON, issue 16), naming the field.
    let mut v = serde_json::to_value(&good).expect("serialise");
    v["TxToEnabel"] = serde_json::json!([1, 2]);
    let e = err_of(TiCalibration::from_json_str(&v.to_string(), Path::new("c.json")));
    assert!(e.to_string().contains("unknown field `TxToEnabel`"), "{e}");
    // The TX-slot count must match the sensor's.
    let mut three_tx = s.clone();
    three_tx.virtual_array.tx_azimuth.truncate(3);
    three_tx.virtual_array.tx_elevation.truncate(3);
    assert!(matches!(err_of(good.validate(&three_tx, Path::new("c.json"))), RadelftError::Calibration { .. }));
}
