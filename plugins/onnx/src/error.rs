//! The plugin's error type, wrapping the core's.

use std::path::PathBuf;

/// The one command that installs the pinned ONNX Runtime (`onnxruntime==1.31.1`) into the
/// project-local `.venv`, where [`crate::runtime`] finds it.
pub const SETUP_COMMAND: &str = "./scripts/setup-python.sh";

/// Everything that can go wrong in `radar-ogm-onnx`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OnnxError {
    /// An error of the core (shapes, non-finite values, geometry, configuration).
    #[error(transparent)]
    Core(radar_ogm::Error),
    /// A parameter is invalid.
    #[error("invalid onnx estimator parameter `{field}`: {reason}")]
    InvalidParams {
        /// Dotted path of the field (e.g. `"first-return.model"`).
        field: String,
        /// Why it is invalid.
        reason: String,
    },
    /// No usable ONNX Runtime shared library was found or it could not be loaded.
    #[error("ONNX Runtime unavailable: {reason}; tried: {tried}. Fix: run `{}` (or set ORT_DYLIB_PATH to libonnxruntime.so.{})", SETUP_COMMAND, crate::runtime::ONNXRUNTIME_VERSION)]
    RuntimeUnavailable {
        /// Why (missing file, dlopen failure, wrong version, ...).
        reason: String,
        /// The candidate paths in discovery order, with what happened to each.
        tried: String,
    },
    /// ONNX Runtime refused or failed an operation (session creation, run).
    #[error("ONNX Runtime failed to {action} `{path}`: {message}")]
    Runtime {
        /// What was being done ("load model", "run", ...).
        action: String,
        /// The model file.
        path: PathBuf,
        /// ONNX Runtime's message.
        message: String,
    },
    /// The model file is not what the estimator needs (metadata, names, shapes, geometry).
    #[error("model `{path}`: {reason}")]
    Model {
        /// The model file.
        path: PathBuf,
        /// What does not match.
        reason: String,
    },
    /// The model was exported for another geometry than the estimator's.
    #[error("model `{path}` was exported for geometry {model} but the estimator's geometry is {estimator}")]
    GeometryMismatch {
        /// The model file.
        path: PathBuf,
        /// The model's geometry (name and R, D, A).
        model: String,
        /// The estimator's geometry (name and R, D, A).
        estimator: String,
    },
    /// An estimator that should wrap a distribution-yielding estimator got one without.
    #[error("`{name}` yields no first-return distribution; learned-ism needs one")]
    NoDistribution {
        /// The inner estimator's name.
        name: String,
    },
}

impl OnnxError {
    /// Shorthand for [`OnnxError::InvalidParams`].
    pub fn params(field: impl Into<String>, reason: impl Into<String>) -> Self {
        OnnxError::InvalidParams { field: field.into(), reason: reason.into() }
    }
    /// Shorthand for [`OnnxError::Model`].
    pub fn model(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        OnnxError::Model { path: path.into(), reason: reason.into() }
    }
}

impl From<OnnxError> for radar_ogm::Error {
    /// Core errors pass through unchanged; parameter errors become the core's `InvalidParams`;
    /// everything else becomes [`radar_ogm::Error::Plugin`] labelled `radar-ogm-onnx`.
    fn from(e: OnnxError) -> Self {
        match e {
            OnnxError::Core(core) => core,
            OnnxError::InvalidParams { field, reason } => radar_ogm::Error::params(field, reason),
            other => radar_ogm::Error::plugin("radar-ogm-onnx", other),
        }
    }
}

impl From<radar_ogm::Error> for OnnxError {
    fn from(e: radar_ogm::Error) -> Self {
        match e {
            radar_ogm::Error::InvalidParams { field, reason } => OnnxError::InvalidParams { field, reason },
            other => OnnxError::Core(other),
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = OnnxError> = std::result::Result<T, E>;
