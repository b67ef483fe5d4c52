//! ADC frame files (moved here from `radar-ogm-frontend`, which is signal processing only).
//!
//! Two ADC formats, both (samples, chirp loops, virtual channels) with virtual channel
//! `v = rx_count·tx_slot + rx` (the [`AdcFrame`] order):
//!
//! * **`.npy`**: numpy complex64 (`<c8`; `<c16` is accepted and rounded to complex64), shape
//!   exactly (samples, loops, channels) of the sensor, C or Fortran order.
//! * **raw** (any other extension, e.g. `.bin`): headerless little-endian interleaved f32 I/Q
//!   pairs in C order (channel fastest, then loop, then sample): element (n, l, v) is the pair
//!   at byte offset 8·((n·L + l)·V + v). The sensor config gives the shape, so the file must be
//!   exactly N·L·V·8 bytes.

use std::io::Write;
use std::path::Path;

use ndarray::{Array3, Ix3};
use num_complex::{Complex32, Complex64};

use radar_ogm::npy::{self, Dtype};
use radar_ogm::{AdcFrame, SensorConfig};

use crate::error::RadelftError;

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RadelftError + '_ {
    move |source| RadelftError::Io { path: path.to_path_buf(), source }
}

fn expected_shape(sensor: &SensorConfig) -> (usize, usize, usize) {
    (sensor.samples_per_chirp, sensor.chirp_loops, sensor.virtual_channels())
}

/// Read an ADC frame from `.npy` (by extension) or the raw layout (anything else).
pub fn read_adc(path: &Path, sensor: &SensorConfig) -> Result<AdcFrame, RadelftError> {
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy")) {
        read_adc_npy(path, sensor)
    } else {
        read_adc_raw(path, sensor)
    }
}

/// Read a complex64 `.npy` ADC frame of shape (samples, loops, channels) for `sensor`
/// (complex128 is accepted and rounded; C or Fortran order; either byte order).
pub fn read_adc_npy(path: &Path, sensor: &SensorConfig) -> Result<AdcFrame, RadelftError> {
    let file = std::fs::File::open(path).map_err(io_err(path))?;
    let file_len = file.metadata().map_err(io_err(path))?.len();
    let header = npy::parse_header(path, &mut std::io::BufReader::new(file)).map_err(|e| match e {
        radar_ogm::Error::Format { path, reason } => RadelftError::BadHeader { path, reason },
        other => RadelftError::from(other),
    })?;
    if !matches!(header.dtype, Dtype::Complex64 | Dtype::Complex128) {
        return Err(RadelftError::WrongDtype {
            path: path.to_path_buf(),
            expected: "complex64 `<c8` (or complex128 `<c16`)".into(),
            found: header.descr.clone(),
        });
    }
    let (n, l, v) = expected_shape(sensor);
    if header.shape != [n, l, v] {
        return Err(RadelftError::WrongShape {
            path: path.to_path_buf(),
            expected: format!("({n}, {l}, {v}) (samples, loops, channels) for sensor `{}`", sensor.name),
            found: header.shape_text(),
        });
    }
    let found_bytes = file_len.saturating_sub(header.data_offset);
    if found_bytes != header.data_bytes() {
        return Err(RadelftError::WrongLength {
            path: path.to_path_buf(),
            what: format!("{n}×{l}×{v} {} elements after the header", header.descr),
            expected_bytes: header.data_bytes(),
            found_bytes,
        });
    }
    let array: Array3<Complex32> = if header.dtype == Dtype::Complex64 {
        npy::read(path)?
    } else {
        npy::read::<Complex64, Ix3>(path)?.mapv(|c| Complex32::new(c.re as f32, c.im as f32))
    };
    finish_frame(path, array)
}

/// Read a raw headerless little-endian f32 I/Q ADC frame (layout in the module docs).
pub fn read_adc_raw(path: &Path, sensor: &SensorConfig) -> Result<AdcFrame, RadelftError> {
    let (n, l, v) = expected_shape(sensor);
    let expected_bytes = (n * l * v * 8) as u64;
    let wrong_length = |found_bytes: u64| RadelftError::WrongLength {
        path: path.to_path_buf(),
        what: format!("raw f32 I/Q frame of {n} samples × {l} loops × {v} channels for sensor `{}`", sensor.name),
        expected_bytes,
        found_bytes,
    };
    // The length is checked before the file is read: a wrong (possibly huge) file is refused
    // without loading it.
    let found = std::fs::metadata(path).map_err(io_err(path))?.len();
    if found != expected_bytes {
        return Err(wrong_length(found));
    }
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    if bytes.len() as u64 != expected_bytes {
        return Err(wrong_length(bytes.len() as u64));
    }
    let word = |w: &[u8]| w.try_into().map_or(f32::NAN, f32::from_le_bytes);
    let values: Vec<Complex32> = bytes
        .chunks_exact(8)
        .map(|c| {
            let (re, im) = c.split_at(4);
            Complex32::new(word(re), word(im))
        })
        .collect();
    let array = Array3::from_shape_vec((n, l, v), values)
        .map_err(|e| RadelftError::BadHeader { path: path.to_path_buf(), reason: e.to_string() })?;
    finish_frame(path, array)
}

fn finish_frame(path: &Path, array: Array3<Complex32>) -> Result<AdcFrame, RadelftError> {
    if let Some(((n, l, v), x)) = array.indexed_iter().find(|(_, x)| !radar_ogm::adc::sample_in_range(**x)) {
        let (path, location) = (path.to_path_buf(), format!("(sample {n}, loop {l}, channel {v})"));
        return Err(if !(x.re.is_finite() && x.im.is_finite()) {
            RadelftError::NonFiniteSample { path, location, value: if x.re.is_finite() { x.im } else { x.re } }
        } else {
            let value = if x.re.abs() > radar_ogm::adc::MAX_ADC_SAMPLE { x.re } else { x.im };
            RadelftError::SampleOutOfRange { path, location, value }
        });
    }
    Ok(AdcFrame { data: array })
}

/// Write an ADC frame as complex64 `.npy` (samples, loops, channels), the format
/// [`read_adc_npy`] reads.
pub fn write_adc_npy(path: &Path, adc: &AdcFrame) -> Result<(), RadelftError> {
    Ok(npy::write(path, &adc.data)?)
}

/// Write an ADC frame in the raw layout [`read_adc_raw`] reads.
pub fn write_adc_raw(path: &Path, adc: &AdcFrame) -> Result<(), RadelftError> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).map_err(io_err(path))?);
    for x in adc.data.iter() {
        f.write_all(&x.re.to_le_bytes()).map_err(io_err(path))?;
        f.write_all(&x.im.to_le_bytes()).map_err(io_err(path))?;
    }
    f.flush().map_err(io_err(path))
}
