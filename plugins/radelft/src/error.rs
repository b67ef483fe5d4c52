//! [`RadelftError`]: what can go wrong reading the RaDelft dataset's files (MATLAB `.mat` cubes
//! and timestamps, TI raw captures and ADC frame files, LiDAR sweeps, odometry topics) and
//! assembling a scene. Every file error names the file.

use std::path::PathBuf;

/// Errors of `radar-ogm-radelft`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RadelftError {
    /// A parameter field is invalid.
    #[error("invalid {} parameter `{field}`: {reason}", crate::NAME)]
    InvalidParams {
        /// Dotted path of the field.
        field: String,
        /// Why it is invalid.
        reason: String,
    },
    /// An error of the core crate.
    #[error(transparent)]
    Core(radar_ogm::Error),
    /// An I/O error on a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not an npy file or its header cannot be parsed.
    #[error("{path}: bad npy file: {reason}")]
    BadHeader {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The file's element type is not the one required.
    #[error("{path}: wrong dtype `{found}` (expected {expected})")]
    WrongDtype {
        /// The file.
        path: PathBuf,
        /// Expected element type.
        expected: String,
        /// The numpy descr found.
        found: String,
    },
    /// The file's array shape does not fit the sensor.
    #[error("{path}: wrong shape {found} (expected {expected})")]
    WrongShape {
        /// The file.
        path: PathBuf,
        /// Expected shape, with axis names.
        expected: String,
        /// Shape found.
        found: String,
    },
    /// The file holds fewer (or more) bytes than its header or the sensor config require.
    #[error("{path}: {found_bytes} data bytes, expected {expected_bytes} ({what})")]
    WrongLength {
        /// The file.
        path: PathBuf,
        /// What the expectation was based on.
        what: String,
        /// Expected number of data bytes.
        expected_bytes: u64,
        /// Number of data bytes present.
        found_bytes: u64,
    },
    /// A sample in a file is finite but beyond `radar_ogm::adc::MAX_ADC_SAMPLE` (corrupt data:
    /// ADCs give at most 2^23 counts, and the chain's output would overflow f32).
    #[error("{path}: ADC sample {value} at {location} is beyond ±{max:e} (MAX_ADC_SAMPLE); corrupt data?", max = radar_ogm::adc::MAX_ADC_SAMPLE)]
    SampleOutOfRange {
        /// The file.
        path: PathBuf,
        /// (sample, loop, channel) of the first offender.
        location: String,
        /// The offending value.
        value: f32,
    },
    /// A sample in a file is NaN or infinite.
    #[error("{path}: non-finite ADC sample {value} at {location}")]
    NonFiniteSample {
        /// The file.
        path: PathBuf,
        /// (sample, loop, channel) of the first offender.
        location: String,
        /// The offending value.
        value: f32,
    },
    /// A TI MMWCAS capture folder lacks a device's `_data.bin` or `_idx.bin` file.
    #[error("{dir}: TI capture: missing {device} {what}{}", index.as_ref().map(|i| format!(" for capture index {i}")).unwrap_or_default())]
    TiMissingFile {
        /// The capture folder.
        dir: PathBuf,
        /// `master`, `slave1`, `slave2` or `slave3`.
        device: String,
        /// The capture index (`%04d`), when one is concerned.
        index: Option<String>,
        /// Which file (`data file *_<idx>_data.bin`, `index file *_<idx>_idx.bin`).
        what: String,
    },
    /// The devices of a TI capture folder do not have the same capture indices.
    #[error("{dir}: TI capture: {device} has capture indices {found}, master has {master}")]
    TiMismatchedIndices {
        /// The capture folder.
        dir: PathBuf,
        /// The device whose indices differ from the master's.
        device: String,
        /// The master's capture indices.
        master: String,
        /// This device's capture indices.
        found: String,
    },
    /// A TI capture file name does not follow `<...device...>_<idx>_..._<idx>_data.bin`, or two
    /// files claim the same device and index.
    #[error("{path}: TI capture file name: {reason}")]
    TiBadFileName {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A TI device data file does not hold a whole number of frames.
    #[error("{path}: {file_bytes} bytes is not a multiple of the frame size {frame_bytes} bytes ({what})")]
    TiPartialFrame {
        /// The data file.
        path: PathBuf,
        /// Its size, bytes.
        file_bytes: u64,
        /// Bytes per frame and device from the sensor config.
        frame_bytes: u64,
        /// The frame layout the size was derived from.
        what: String,
    },
    /// A TI device data file holds fewer frames than the master's `_idx.bin` declares valid.
    #[error("{path}: holds {frames_in_file} frames, but {idx_path} declares {valid_frames} valid frames")]
    TiTooFewFrames {
        /// The data file.
        path: PathBuf,
        /// Whole frames in it.
        frames_in_file: u64,
        /// Valid frames from the master index file.
        valid_frames: u64,
        /// The master index file.
        idx_path: PathBuf,
    },
    /// A TI `_idx.bin` file is too short to hold the header word with the valid-frame count.
    #[error("{path}: TI index file of {bytes} bytes is too short (the valid-frame count is the 4th little-endian uint32, bytes 12..16, so at least {needed} bytes are needed)")]
    TiIdxHeaderTooShort {
        /// The index file.
        path: PathBuf,
        /// Its size, bytes.
        bytes: u64,
        /// Bytes needed.
        needed: u64,
    },
    /// A frame index past the end of a capture.
    #[error("frame {index} is out of range: the capture has {frames} frames (0-based output numbering)")]
    FrameOutOfRange {
        /// The index asked for (0-based).
        index: usize,
        /// Frames available.
        frames: usize,
    },
    /// A TI calibration JSON file is malformed or does not fit the sensor.
    #[error("{path}: bad TI calibration `{field}`: {reason}")]
    Calibration {
        /// The calibration file (or `<memory>`).
        path: PathBuf,
        /// The JSON field at fault.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A `.mat` file is a MAT v7.3 (HDF5) file, which this crate does not read.
    #[error(
        "{path}: MAT v7.3 (HDF5) files are not supported, re-save as v7 (MATLAB `save(..., '-v7')`; found {found})"
    )]
    MatV73 {
        /// The file.
        path: PathBuf,
        /// What gave it away (the header text or the HDF5 signature).
        found: String,
    },
    /// A `.mat` file ends before its declared contents (a truncated download or copy).
    #[error("{path}: truncated MAT file: {reason}")]
    MatTruncated {
        /// The file.
        path: PathBuf,
        /// What was cut off.
        reason: String,
    },
    /// A file is not a MATLAB v5/v7 MAT file, or cannot be parsed.
    #[error("{path}: not a readable MATLAB v5/v7 MAT file: {reason}")]
    MatFormat {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The variable expected in a `.mat` file is not there.
    #[error("{path}: no variable {expected} (found {found})")]
    MatMissingVariable {
        /// The file.
        path: PathBuf,
        /// The accepted names.
        expected: String,
        /// The numeric variables present, with their shapes and classes.
        found: String,
    },
    /// A `.mat` variable has the wrong shape.
    #[error("{path}: variable `{variable}` has shape {found}, expected {expected}")]
    MatWrongShape {
        /// The file.
        path: PathBuf,
        /// The variable.
        variable: String,
        /// Expected shape, with axis names.
        expected: String,
        /// Shape found.
        found: String,
    },
    /// A `.mat` variable has the wrong MATLAB class (element type).
    #[error("{path}: variable `{variable}` is {found}, expected {expected}")]
    MatWrongClass {
        /// The file.
        path: PathBuf,
        /// The variable.
        variable: String,
        /// Expected class.
        expected: String,
        /// Class found.
        found: String,
    },
    /// A value in a `.mat` variable is out of its domain (a NaN or negative magnitude, an
    /// elevation index outside 1..bins, a non-finite timestamp).
    #[error("{path}: variable `{variable}`: {reason}")]
    MatBadValue {
        /// The file.
        path: PathBuf,
        /// The variable.
        variable: String,
        /// What is wrong and where.
        reason: String,
    },
    /// A LiDAR sweep file cannot be read (not npy, unknown layout, truncated, non-finite point).
    #[error("{path}: unreadable LiDAR sweep: {reason}")]
    Lidar {
        /// The file.
        path: PathBuf,
        /// What is wrong (with what was found).
        reason: String,
    },
    /// An odometry topic file cannot be read or has no usable pose messages.
    #[error("{path}: odometry topic: {reason}")]
    Odometry {
        /// The file.
        path: PathBuf,
        /// What is wrong (with what was found).
        reason: String,
    },
    /// A scene folder does not have the RaDelft layout (radelft.md §8.1).
    #[error("{path}: RaDelft scene: {reason}")]
    Scene {
        /// The folder or file.
        path: PathBuf,
        /// What is missing or wrong.
        reason: String,
    },
}

impl RadelftError {
    /// Shorthand for [`RadelftError::InvalidParams`].
    pub fn params(field: impl Into<String>, reason: impl Into<String>) -> Self {
        RadelftError::InvalidParams { field: field.into(), reason: reason.into() }
    }
}

impl From<RadelftError> for radar_ogm::Error {
    fn from(e: RadelftError) -> Self {
        match e {
            RadelftError::Core(e) => e,
            RadelftError::InvalidParams { field, reason } => {
                radar_ogm::Error::params(format!("{}.{field}", crate::NAME), reason)
            }
            RadelftError::Io { path, source } => radar_ogm::Error::Io { path, source },
            other => radar_ogm::Error::plugin(crate::NAME, other),
        }
    }
}

impl From<radar_ogm::Error> for RadelftError {
    /// A core parameter check becomes [`RadelftError::InvalidParams`]; other core errors are wrapped.
    fn from(e: radar_ogm::Error) -> Self {
        match e {
            radar_ogm::Error::InvalidParams { field, reason } => RadelftError::InvalidParams { field, reason },
            other => RadelftError::Core(other),
        }
    }
}
