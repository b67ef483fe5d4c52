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
    pub fn shapes(self, g: &PolarGeometry) -> (Vec<Option<usize>>, Vec<Option<usize>>) {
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

/// Most elements a model's input or output may have at batch 1: [`radar_ogm::geometry::MAX_CELLS`]
/// (1 GiB of f32). Only the feature channel count C is free in the contract; a model declaring a
/// C that would exceed this is refused before its buffers are allocated.
pub const MAX_TENSOR_ELEMENTS: usize = radar_ogm::geometry::MAX_CELLS;

/// Check one outlet's name, element type and shape; return the concrete shape (batch 1).
fn check_outlet(
    path: &Path,
    role: &str,
    outlets: &[ort::value::Outlet],
    name: &str,
    expected: &[Option<usize>],
) -> Result<Vec<usize>> {
    let names: Vec<&str> = outlets.iter().map(|o| o.name()).collect();
    let [outlet] = outlets else {
        return Err(OnnxError::model(path, format!("{role}s are {names:?}, expected [\"{name}\"] (DESIGN.md §5)")));
    };
    if outlet.name() != name {
        return Err(OnnxError::model(path, format!("{role}s are {names:?}, expected [\"{name}\"] (DESIGN.md §5)")));
    }
    let (ty, shape) = match outlet.dtype() {
        ort::value::ValueType::Tensor { ty, shape, .. } => (*ty, shape.to_vec()),
        other => return Err(OnnxError::model(path, format!("{role} `{name}` is {other:?}, expected an f32 tensor"))),
    };
    if ty != ort::value::TensorElementType::Float32 {
        return Err(OnnxError::model(path, format!("{role} `{name}` has element type {ty:?}, expected f32")));
    }
    check_shape(path, role, name, &shape, expected)
}

/// Check the shape an ONNX model declares for one input or output against the contract's
/// `expected` dimensions (without the batch axis; `None` = any positive size): the batch axis
/// must be dynamic (negative) or 1, every other dimension must match, and the element count at
/// batch 1 must not exceed [`MAX_TENSOR_ELEMENTS`]. Returns the concrete shape at batch 1.
pub fn check_shape(
    path: &Path,
    role: &str,
    name: &str,
    shape: &[i64],
    expected: &[Option<usize>],
) -> Result<Vec<usize>> {
    let mismatch = || {
        OnnxError::model(
            path,
            format!("{role} `{name}` has shape {}, expected {}", dims_text(shape), expected_text(expected)),
        )
    };
    let Some((&batch, rest)) = shape.split_first() else { return Err(mismatch()) };
    if rest.len() != expected.len() || !(batch < 0 || batch == 1) {
        return Err(mismatch());
    }
    let mut out = vec![1usize];
    let mut elements = 1usize;
    for (&got, want) in rest.iter().zip(expected) {
        let dim = match (got, want) {
            (g, Some(w)) if u64::try_from(g).ok() == Some(*w as u64) => *w,
            (g, None) if g > 0 => usize::try_from(g).map_err(|_| mismatch())?,
            _ => return Err(mismatch()),
        };
        elements = elements.checked_mul(dim).filter(|&n| n <= MAX_TENSOR_ELEMENTS).ok_or_else(|| {
            OnnxError::model(
                path,
                format!(
                    "{role} `{name}` has shape {}: more than {MAX_TENSOR_ELEMENTS} elements (MAX_TENSOR_ELEMENTS)",
                    dims_text(shape)
                ),
            )
        })?;
        out.push(dim);
    }
    Ok(out)
}

/// Check a model's `radar_ogm.*` metadata (DESIGN.md §5) through `meta`, a key → value lookup
/// (ONNX Runtime's custom metadata in [`OnnxModel::load`]): `radar_ogm.kind` = `kind`,
/// `radar_ogm.version` = [`FORMAT_VERSION`], `radar_ogm.variant` present, `radar_ogm.geometry`
/// a JSON [`PolarGeometry`] equal to `geometry`. Returns the variant.
pub fn check_metadata(
    path: &Path,
    kind: ModelKind,
    geometry: &PolarGeometry,
    meta: impl Fn(&str) -> Result<Option<String>>,
) -> Result<String> {
    let get = |key: &str| -> Result<String> {
        meta(key)?.ok_or_else(|| OnnxError::model(path, format!("metadata key `{key}` is missing")))
    };
    let found_kind = get("radar_ogm.kind")?;
    if found_kind != kind.as_str() {
        return Err(OnnxError::model(
            path,
            format!("radar_ogm.kind is `{}`, this estimator needs `{}`", found_kind.escape_debug(), kind.as_str()),
        ));
    }
    let version = get("radar_ogm.version")?;
    if version != FORMAT_VERSION {
        return Err(OnnxError::model(
            path,
            format!("radar_ogm.version is `{}`, this crate reads `{FORMAT_VERSION}`", version.escape_debug()),
        ));
    }
    let variant = get("radar_ogm.variant")?;
    let geometry_json = get("radar_ogm.geometry")?;
    let model_geometry: PolarGeometry = radar_ogm::json::from_str(&geometry_json, "radar_ogm.geometry")
        .map_err(|e| OnnxError::model(path, format!("not a PolarGeometry: {e}")))?;
    if model_geometry.spec() != geometry.spec() {
        return Err(OnnxError::GeometryMismatch {
            path: path.to_path_buf(),
            model: describe_geometry(&model_geometry),
            estimator: describe_geometry(geometry),
        });
    }
    Ok(variant)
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
        let variant = {
            let metadata =
                session.metadata().map_err(|e| OnnxError::model(path, format!("cannot read ONNX metadata: {e}")))?;
            check_metadata(path, kind, geometry, |key| Ok(metadata.custom(key)))?
        };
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
            #[allow(clippy::indexing_slicing, reason = "`load` checked that the session has exactly one output")]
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

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("m.onnx")
    }

    #[test]
    fn shapes_follow_the_contract() {
        let g = PolarGeometry::compact();
        let (r, d, a) = (g.range_bins() as i64, g.doppler_bins() as i64, g.azimuth_bins() as i64);
        let (inp, out) = ModelKind::TemporalEncoder.shapes(&g);
        assert_eq!(
            check_shape(p(), "input", "radar_cube", &[-1, d, r, a], &inp).unwrap(),
            [1, d as usize, r as usize, a as usize]
        );
        assert_eq!(check_shape(p(), "input", "radar_cube", &[1, d, r, a], &inp).unwrap()[0], 1);
        assert_eq!(check_shape(p(), "output", "features", &[-1, 24, r, a], &out).unwrap()[1], 24);
        for bad in
            [vec![2, d, r, a], vec![-1, d, r], vec![-1, d, r, a, 1], vec![-1, d + 1, r, a], vec![-1, -1, r, a], vec![]]
        {
            let e = check_shape(p(), "input", "radar_cube", &bad, &inp).unwrap_err().to_string();
            assert!(e.contains("m.onnx") && e.contains("radar_cube"), "{bad:?}: {e}");
        }
        // The free channel count may not make the buffer unbounded (nor overflow).
        for c in [i64::MAX, 1 << 40, (MAX_TENSOR_ELEMENTS as i64 / (r * a)) + 1] {
            let e = check_shape(p(), "output", "features", &[-1, c, r, a], &out).unwrap_err().to_string();
            assert!(e.contains("MAX_TENSOR_ELEMENTS"), "{c}: {e}");
        }
        assert!(check_shape(p(), "output", "features", &[-1, 0, r, a], &out).is_err());
    }

    #[test]
    fn metadata_checks_name_the_key() {
        let g = PolarGeometry::compact();
        let good = |key: &str| -> Option<String> {
            match key {
                "radar_ogm.kind" => Some("first_return".into()),
                "radar_ogm.version" => Some(FORMAT_VERSION.into()),
                "radar_ogm.variant" => Some("dse".into()),
                "radar_ogm.geometry" => Some(serde_json::to_string(&g).unwrap()),
                _ => None,
            }
        };
        assert_eq!(check_metadata(p(), ModelKind::FirstReturn, &g, |k| Ok(good(k))).unwrap(), "dse");
        let e = check_metadata(p(), ModelKind::PolarNet, &g, |k| Ok(good(k))).unwrap_err().to_string();
        assert!(e.contains("radar_ogm.kind is `first_return`"), "{e}");
        for missing in ["radar_ogm.kind", "radar_ogm.version", "radar_ogm.variant", "radar_ogm.geometry"] {
            let e = check_metadata(p(), ModelKind::FirstReturn, &g, |k| Ok(if k == missing { None } else { good(k) }))
                .unwrap_err()
                .to_string();
            assert!(e.contains(&format!("`{missing}` is missing")), "{e}");
        }
        let e = check_metadata(p(), ModelKind::FirstReturn, &g, |k| {
            Ok(if k == "radar_ogm.geometry" { Some(r#"{"name": "x", "range_bins": "many"}"#.into()) } else { good(k) })
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("radar_ogm.geometry, field range_bins"), "{e}");
        let radelft = PolarGeometry::radelft();
        let e = check_metadata(p(), ModelKind::FirstReturn, &radelft, |k| Ok(good(k))).unwrap_err();
        assert!(matches!(e, OnnxError::GeometryMismatch { .. }), "{e}");
    }
}
