//! Fuzz target: the checks `OnnxModel::load` applies to what a model file declares — its
//! `radar_ogm.*` metadata (DESIGN.md §5) and the shapes of its input and output — on arbitrary
//! values, for every model kind. (Parsing the ONNX protobuf is ONNX Runtime's job; what this
//! crate reads from it is these strings and dimensions.)
//!
//! Input layout: byte 0 picks the kind, byte 1 which metadata keys are present (one bit each),
//! then the text (UTF-8, lossy) split at `\n` into kind, version, variant and geometry JSON;
//! the last 8·k bytes after a `\0`, if any, are dimensions (i64 little endian) for the shape
//! check of the kind's output.
//!
//! Invariants: nothing panics; an accepted model has exactly the kind, the format version and
//! the geometry asked for; an accepted shape has batch 1, the contract's dimensions and at most
//! `MAX_TENSOR_ELEMENTS` elements; every error names the model file.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use radar_ogm::PolarGeometry;
use radar_ogm_onnx::model::{check_metadata, check_shape, FORMAT_VERSION, MAX_TENSOR_ELEMENTS};
use radar_ogm_onnx::ModelKind;

const KINDS: [ModelKind; 4] =
    [ModelKind::FirstReturn, ModelKind::PolarNet, ModelKind::TemporalEncoder, ModelKind::TemporalFusionHead];

fuzz_target!(|data: &[u8]| {
    let [k, present, rest @ ..] = data else { return };
    let kind = KINDS[*k as usize % 4];
    let g = PolarGeometry::compact();
    let path = Path::new("fuzzed.onnx");
    let (text, dims) = match rest.iter().position(|&b| b == 0) {
        Some(i) => (&rest[..i], &rest[i + 1..]),
        None => (rest, &[][..]),
    };
    let text = String::from_utf8_lossy(text);
    let mut fields = text.splitn(4, '\n');
    let values: Vec<Option<String>> = (0..4)
        .map(|i| {
            let v = fields.next().unwrap_or("").to_string();
            // Byte 1's low bits keep a key present; a valid geometry is the fourth value "g".
            (present & (1 << i) != 0)
                .then(|| if i == 3 && v == "g" { serde_json::to_string(&g).unwrap_or(v) } else { v })
        })
        .collect();
    let keys = ["radar_ogm.kind", "radar_ogm.version", "radar_ogm.variant", "radar_ogm.geometry"];
    let lookup = |key: &str| Ok(keys.iter().position(|k| *k == key).and_then(|i| values[i].clone()));
    match check_metadata(path, kind, &g, lookup) {
        Ok(variant) => {
            assert_eq!(values[0].as_deref(), Some(kind.as_str()));
            assert_eq!(values[1].as_deref(), Some(FORMAT_VERSION));
            assert_eq!(Some(variant), values[2].clone());
            let model: PolarGeometry =
                serde_json::from_str(values[3].as_deref().unwrap_or("")).expect("accepted geometry");
            assert_eq!(model.spec(), g.spec());
        }
        Err(e) => assert!(e.to_string().contains("fuzzed.onnx"), "the error does not name the model: {e}"),
    }
    let shape: Vec<i64> = dims.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap_or([0; 8]))).collect();
    let (_, expected) = kind.shapes(&g);
    match check_shape(path, "output", "x", &shape, &expected) {
        Ok(out) => {
            assert_eq!(out.len(), shape.len());
            assert_eq!(out[0], 1);
            assert!(shape[0] < 0 || shape[0] == 1);
            for ((&o, &s), want) in out[1..].iter().zip(&shape[1..]).zip(&expected) {
                assert_eq!(o as i64, s);
                if let Some(w) = want {
                    assert_eq!(o, *w);
                }
            }
            assert!(out.iter().product::<usize>() <= MAX_TENSOR_ELEMENTS);
        }
        Err(e) => assert!(e.to_string().contains("fuzzed.onnx"), "the error does not name the model: {e}"),
    }
});
