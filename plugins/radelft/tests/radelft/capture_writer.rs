//! Writers of TI MMWCAS capture folders for tests (shared by this crate's `ti` tests and the
//! root `tests/radelft_capture.rs` through `#[path]`).
#![allow(dead_code)]

use std::path::Path;

use radar_ogm::geometry::BinCrop;
use radar_ogm::{AdcFrame, SensorConfig};
use radar_ogm_radelft::ti::{frame_bytes_per_device, DEVICES, TI_CASCADE_RX_ID};

/// The RaDelft array (12 TX slots, 16 RX) with `samples` samples (range FFT 2×, cropped to
/// `crop`) and `loops` loops (Doppler FFT of the same size).
pub fn reduced_radelft(name: &str, samples: usize, loops: usize, crop: BinCrop) -> SensorConfig {
    let mut s = SensorConfig::radelft();
    s.name = name.into();
    s.samples_per_chirp = samples;
    s.chirp_loops = loops;
    s.range_fft_size = 2 * samples;
    s.range_crop = crop;
    s.doppler_fft_size = loops;
    s.validate().expect("reduced sensor is consistent");
    s
}

/// The RaDelft array with 32 samples and 8 loops.
pub fn small_sensor() -> SensorConfig {
    reduced_radelft("radelft-small", 32, 8, BinCrop { start: 4, len: 58 })
}

/// Write the `_idx.bin` header: 6 little-endian uint32 words, the 4th = valid frames.
pub fn write_idx(path: &Path, valid_frames: u32) {
    let mut bytes = Vec::new();
    for w in [0xdead_beef_u32, 1, 24, valid_frames, 0, 0] {
        bytes.extend_from_slice(&w.to_le_bytes());
    }
    bytes.extend_from_slice(&0u64.to_le_bytes());
    std::fs::write(path, bytes).expect("write idx");
}

pub fn data_name(d: usize, idx: u32) -> String {
    format!("{}_{idx:04}_data.bin", DEVICES[d])
}

/// Encoder in device order (the inverse of the reader's layout): `sample(f, d, n, l, t, r)`
/// gives (I, Q) of file frame f, device d, sample n, loop l, TX slot t, device RX r.
pub fn write_capture_raw(
    dir: &Path,
    sensor: &SensorConfig,
    idx: u32,
    file_frames: usize,
    valid_frames: u32,
    sample: impl Fn(usize, usize, usize, usize, usize, usize) -> (i16, i16),
) {
    let (n_s, n_l, n_t) = (sensor.samples_per_chirp, sensor.chirp_loops, sensor.tx_slots());
    for (d, device) in DEVICES.iter().enumerate() {
        let mut bytes = Vec::with_capacity(file_frames * frame_bytes_per_device(sensor) as usize);
        for f in 0..file_frames {
            for l in 0..n_l {
                for t in 0..n_t {
                    for n in 0..n_s {
                        for r in 0..4 {
                            let (i, q) = sample(f, d, n, l, t, r);
                            bytes.extend_from_slice(&i.to_le_bytes());
                            bytes.extend_from_slice(&q.to_le_bytes());
                        }
                    }
                }
            }
        }
        std::fs::write(dir.join(data_name(d, idx)), bytes).expect("write data");
        write_idx(&dir.join(format!("{device}_{idx:04}_idx.bin")), valid_frames);
    }
}

/// Encode AdcFrames (output order, channel 16·t + k) into a capture index: file frame 0 is a
/// junk frame (it must be skipped), file frames 1.. are `frames`.
pub fn write_capture_frames(dir: &Path, sensor: &SensorConfig, idx: u32, frames: &[Vec<(i16, i16)>]) {
    let (n_l, n_v) = (sensor.chirp_loops, sensor.virtual_channels());
    // Device-order RX g → output RX k.
    let mut k_of_g = [0usize; 16];
    for (k, &id) in TI_CASCADE_RX_ID.iter().enumerate() {
        k_of_g[id - 1] = k;
    }
    write_capture_raw(dir, sensor, idx, frames.len() + 1, frames.len() as u32 + 1, |f, d, n, l, t, r| {
        if f == 0 {
            return (i16::MAX, i16::MIN);
        }
        let v = 16 * t + k_of_g[4 * d + r];
        frames[f - 1][(n * n_l + l) * n_v + v]
    });
}

pub fn quantise(adc: &AdcFrame, scale: f32) -> Vec<(i16, i16)> {
    adc.data.iter().map(|x| ((x.re * scale).round() as i16, (x.im * scale).round() as i16)).collect()
}
