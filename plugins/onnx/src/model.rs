//! One ONNX model of the DESIGN.md §5 contract: loaded, checked against the estimator's
//! geometry, and run on a caller-filled input buffer.

use std::path::{Path, PathBuf};

use radar_ogm::PolarGeometry;

use crate::error::{OnnxError, Result};
use crate::runtime::SessionParams;

/// The model kinds of DESIGN.md §5 (`radar_ogm.kind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelKind {
    /// `radar_cube` [N, D, R, A] → `first_return_logits` [N, A, R+1].
    FirstReturn,
    /// `ra_max` [N, 1, R, A] → `open_logits` [N, 1, R, A].
    PolarNet,
    /// `radar_cube` [N, D, R, A] → `features` [N, C, R, A].
    TemporalEncoder,
    /// `features` [N, 3, C, R, A] → `first_return_logits` [N, A, R+1].
    TemporalFusionHead,
}

/// The metadata format version this crate reads (`radar_ogm.version`).
pub const FORMAT_VERSION: &str = "1";

impl ModelKind {
    /// The `radar_ogm.kind` string.
    pub fn as_str(self) -> &'static str {
        match self {
            ModelKind::FirstReturn => "first_return",
            ModelKind::PolarNet => "polarnet",
            ModelKind::TemporalEncoder => "temporal_encoder",
            ModelKind::TemporalFusionHead => "temporal_fusion_head",
        }
    }
    /// Input and output tensor names.
    pub fn names(self) -> (&'static str, &'static str) {
        match self {
            ModelKind::FirstReturn => ("radar_cube", "first_return_logits"),
            ModelKind::PolarNet => ("ra_max", "open_logits"),
            ModelKind::TemporalEncoder => ("radar_cube", "features"),
            ModelKind::TemporalFusionHead => ("features", "first_return_logits"),
        }
    }
    /// Expected input and output shapes without the batch axis; `None` = any size (the
    /// feature channel count C, which the encoder fixes).
    fn shapes(self, g: &PolarGeometry) -> (Vec<Option<usize>>, Vec<Option<usize>>) {
        let (r, d, a) = (g.range_bins(), g.doppler_bins(), g.azimuth_bins());
        match self {
            ModelKind::FirstReturn => (vec![Some(d), Some(r), Some(a)], vec![Some(a), Some(r + 1)]),
            ModelKind::PolarNet => (vec![Some(1), Some(r), Some(a)], vec![Some(1), Some(r), Some(a)]),
            ModelKind::TemporalEncoder => (vec![Some(d), Some(r), Some(a)], vec![None, Some(r), Some(a)]),
            ModelKind::TemporalFusionHead => (vec![Some(3), None, Some(r), Some(a)], vec![Some(a), Some(r + 1)]),
        }
    }
}

/// A short description of a geometry for error messages: name and (R, D, A).
pub fn describe_geometry(g: &PolarGeometry) -> String {
    format!("`{}` (R {}, D {}, A {})", g.name(), g.range_bins(), g.doppler_bins(), g.azimuth_bins())
}

/// A loaded, checked model with its output buffer.
pub struct OnnxModel {
    session: ort::session::Session,
    path: PathBuf,
    kind: ModelKind,
    variant: String,
    input_shape: Vec<usize>,
    output_shape: Vec<usize>,
    output: Vec<f32>,
}

impl std::fmt::Debug for OnnxModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OnnxModel")
            .field("path", &self.path)
            .field("kind", &self.kind)
            .field("variant", &self.variant)
            .field("input_shape", &self.input_shape)
            .field("output_shape", &self.output_shape)
            .finish()
    }
}

fn dims_text(dims: &[i64]) -> String {
    let parts: Vec<String> = dims.iter().map(|d| if *d < 0 { "?".to_string() } else { d.to_string() }).collect();
    format!("[{}]", parts.join(", "))
}

fn expected_text(dims: &[Option<usize>]) -> String {
    let parts: Vec<String> =
        std::iter::once("N".to_string()).chain(dims.iter().map(|d| d.map_or("C".into(), |v| v.to_string()))).collect();
    format!("[{}]", parts.join(", "))
}

/// Check one outlet's name, element type and shape; return the concrete shape (batch 1).
fn check_outlet(
    path: &Path,
    role: &str,
    outlets: &[ort::value::Outlet],
    name: &str,
    expected: &[Option<usize>],
) -> Result<Vec<usize>> {
    let names: Vec<&str> = outlets.iter().map(|o| o.name()).collect();
    if names != [name] {
        return Err(OnnxError::model(path, format!("{role}s are {names:?}, expected [\"{name}\"] (DESIGN.md §5)")));
    }
    let outlet = &outlets[0];
    let (ty, shape) = match outlet.dtype() {
        ort::value::ValueType::Tensor { ty, shape, .. } => (*ty, shape.to_vec()),
        other => return Err(OnnxError::model(path, format!("{role} `{name}` is {other:?}, expected an f32 tensor"))),
    };
    if ty != ort::value::TensorElementType::Float32 {
        return Err(OnnxError::model(path, format!("{role} `{name}` has element type {ty:?}, expected f32")));
    }
    let mismatch = || {
        OnnxError::model(
            path,
            format!("{role} `{name}` has shape {}, expected {}", dims_text(&shape), expected_text(expected)),
        )
    };
    if shape.len() != expected.len() + 1 || !(shape[0] < 0 || shape[0] == 1) {
        return Err(mismatch());
    }
    let mut out = vec![1usize];
    for (&got, want) in shape[1..].iter().zip(expected) {
        match (got, want) {
            (g, Some(w)) if g == *w as i64 => out.push(*w),
            (g, None) if g > 0 => out.push(g as usize),
            _ => return Err(mismatch()),
        }
    }
    Ok(out)
}

impl OnnxModel {
    /// Load `path` as a model of `kind` for `geometry`. Checks, in order: the file is readable;
    /// ONNX Runtime accepts it; metadata `radar_ogm.kind` = `kind`, `radar_ogm.version` =
    /// [`FORMAT_VERSION`], `radar_ogm.geometry` parses and equals `geometry`; input and output
    /// names, element types and shapes follow DESIGN.md §5 for `geometry`.
    pub fn load(path: &Path, kind: ModelKind, geometry: &PolarGeometry, options: &SessionParams) -> Result<Self> {
        match std::fs::metadata(path) {
            Ok(m) if m.is_file() => {}
            Ok(_) => return Err(OnnxError::model(path, "not a file")),
            Err(e) => return Err(OnnxError::model(path, format!("cannot read: {e}"))),
        }
        let session = options.open(path)?;
        let meta = |key: &str| -> Result<String> {
            let m =
                session.metadata().map_err(|e| OnnxError::model(path, format!("cannot read ONNX metadata: {e}")))?;
            m.custom(key).ok_or_else(|| OnnxError::model(path, format!("metadata key `{key}` is missing")))
        };
        let found_kind = meta("radar_ogm.kind")?;
        if found_kind != kind.as_str() {
            return Err(OnnxError::model(
                path,
                format!("radar_ogm.kind is `{found_kind}`, this estimator needs `{}`", kind.as_str()),
            ));
        }
        let version = meta("radar_ogm.version")?;
        if version != FORMAT_VERSION {
            return Err(OnnxError::model(
                path,
                format!("radar_ogm.version is `{version}`, this crate reads `{FORMAT_VERSION}`"),
            ));
        }
        let variant = meta("radar_ogm.variant")?;
        let geometry_json = meta("radar_ogm.geometry")?;
        let model_geometry: PolarGeometry = serde_json::from_str(&geometry_json)
            .map_err(|e| OnnxError::model(path, format!("radar_ogm.geometry is not a PolarGeometry: {e}")))?;
        if model_geometry.spec() != geometry.spec() {
            return Err(OnnxError::GeometryMismatch {
                path: path.to_path_buf(),
                model: describe_geometry(&model_geometry),
                estimator: describe_geometry(geometry),
            });
        }
        let (input_name, output_name) = kind.names();
        let (input_dims, output_dims) = kind.shapes(geometry);
        let input_shape = check_outlet(path, "input", session.inputs(), input_name, &input_dims)?;
        let output_shape = check_outlet(path, "output", session.outputs(), output_name, &output_dims)?;
        let output = vec![0.0; output_shape.iter().product()];
        Ok(OnnxModel { session, path: path.to_path_buf(), kind, variant, input_shape, output_shape, output })
    }

    /// The model file.
    pub fn path(&self) -> &Path {
        &self.path
    }
    /// The model kind.
    pub fn kind(&self) -> ModelKind {
        self.kind
    }
    /// `radar_ogm.variant` (the encoder / input variant, e.g. `dse`, `doppler_max`).
    pub fn variant(&self) -> &str {
        &self.variant
    }
    /// Input shape at batch 1.
    pub fn input_shape(&self) -> &[usize] {
        &self.input_shape
    }
    /// Output shape at batch 1.
    pub fn output_shape(&self) -> &[usize] {
        &self.output_shape
    }
    /// The output of the last successful [`run`](Self::run) (zeros before the first).
    pub fn last_output(&self) -> &[f32] {
        &self.output
    }
    /// Number of input elements at batch 1.
    pub fn input_len(&self) -> usize {
        self.input_shape.iter().product()
    }

    /// Run on one input (batch 1, row-major, [`input_shape`](Self::input_shape)); the output
    /// (batch 1, [`output_shape`](Self::output_shape)) is copied into the model's own buffer,
    /// returned. Errors if the input length is wrong, ONNX Runtime fails, the output has
    /// another shape, or it holds a non-finite value.
    pub fn run(&mut self, input: &[f32]) -> Result<&[f32]> {
        if input.len() != self.input_len() {
            return Err(radar_ogm::Error::shape(
                format!("input of model `{}`", self.path.display()),
                format!("{:?} ({} values)", self.input_shape, self.input_len()),
                format!("{} values", input.len()),
            )
            .into());
        }
        let path = self.path.clone();
        let fail = |message: String| OnnxError::Runtime { action: "run".into(), path: path.clone(), message };
        let session = &mut self.session;
        let shape = &self.input_shape;
        let output = &mut self.output;
        let output_shape = &self.output_shape;
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> Result<()> {
            let tensor =
                ort::value::TensorRef::from_array_view((shape.clone(), input)).map_err(|e| fail(e.to_string()))?;
            let outputs = session.run(ort::inputs![tensor]).map_err(|e| fail(e.to_string()))?;
            let (got_shape, data) = outputs[0].try_extract_tensor::<f32>().map_err(|e| fail(e.to_string()))?;
            let want: Vec<i64> = output_shape.iter().map(|&v| v as i64).collect();
            if got_shape.to_vec() != want || data.len() != output.len() {
                return Err(fail(format!("output shape {} , expected {:?}", dims_text(got_shape), output_shape)));
            }
            output.copy_from_slice(data);
            Ok(())
        }));
        result.unwrap_or_else(|_| Err(fail("ort panicked".into())))?;
        if let Some((i, v)) = self.output.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(radar_ogm::Error::NonFinite {
                what: format!("output of model `{}`", self.path.display()),
                location: format!("flat index {i}"),
                value: *v as f64,
            }
            .into());
        }
        Ok(&self.output)
    }
}
