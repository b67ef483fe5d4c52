//! Fuzz target: arbitrary text as every JSON configuration the project reads.
//!
//! Invariants: parsing never panics; validation never panics on any parsed value (sizes,
//! windows and iteration counts are bounded, arithmetic is checked); what parses and validates
//! serialises to JSON that parses back and validates again (no field is silently dropped:
//! unknown fields are refused). Values are not compared exactly: serde_json's float parsing may
//! differ from the written value in the last digit.
#![no_main]

use libfuzzer_sys::fuzz_target;
use serde::{de::DeserializeOwned, Serialize};

fn round_trip<T: DeserializeOwned + Serialize>(text: &str, valid: impl Fn(&T) -> bool) {
    if let Ok(v) = serde_json::from_str::<T>(text) {
        if valid(&v) {
            let json = serde_json::to_string(&v).expect("serialise");
            let back: T = serde_json::from_str(&json).expect("a serialised config parses back");
            assert!(valid(&back), "a valid config is invalid after a JSON round trip: {json}");
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    round_trip::<radar_ogm::SensorConfig>(text, |s| s.validate().is_ok() && s.geometry().is_ok());
    round_trip::<radar_ogm::dataset::SceneMeta>(text, |_| true);
    round_trip::<radar_ogm::labels::LabelParams>(text, |p| p.validate().is_ok());
    round_trip::<radar_ogm::EstimatorConfig>(text, |_| true);
    round_trip::<radar_ogm::pipeline::PipelineOptions>(text, |_| true);
    round_trip::<radar_ogm_cfar::CfarIsmParams>(text, |p| p.validate().is_ok());
    round_trip::<radar_ogm_patchwork::PatchworkParams>(text, |p| p.validate().is_ok());
    let sensor = radar_ogm::SensorConfig::compact();
    round_trip::<radar_ogm_frontend::FrontendParams>(text, |p| p.validate(&sensor).is_ok());
    // The ONNX estimators' parameters and session options.
    round_trip::<radar_ogm_onnx::SessionParams>(text, |p| p.validate("session").is_ok());
    round_trip::<radar_ogm_onnx::FirstReturnParams>(text, |p| p.validate("first_return").is_ok());
    round_trip::<radar_ogm_onnx::PolarNetParams>(text, |p| p.validate("polarnet").is_ok());
    round_trip::<radar_ogm_onnx::TemporalParams>(text, |p| p.validate("temporal").is_ok());
    round_trip::<radar_ogm_onnx::LearnedIsmParams>(text, |p| p.validate().is_ok());
    // The RaDelft plugin's scene parameters and TI calibration (against a 12-TX sensor: RaDelft's).
    round_trip::<radar_ogm_radelft::RadelftParams>(text, |p| p.validate().is_ok());
    let radelft = radar_ogm::SensorConfig::radelft();
    round_trip::<radar_ogm_radelft::ti::TiCalibration>(text, |c| {
        c.validate(&radelft, std::path::Path::new("c.json")).is_ok()
    });
    // The simulator's configuration and the baselines' parameters and prior file.
    round_trip::<radar_ogm_sim::config::SimConfig>(text, |c| c.validate().is_ok());
    round_trip::<radar_ogm_baselines::ColumnPriorParams>(text, |_| true);
    round_trip::<radar_ogm_baselines::OracleParams>(text, |_| true);
    let compact = radar_ogm::PolarGeometry::compact();
    round_trip::<radar_ogm_baselines::ColumnPrior>(text, |p| {
        p.check(std::path::Path::new("prior.json"), &compact).is_ok()
    });
    // The JSON reader with field paths must agree with serde_json on what parses.
    let direct = serde_json::from_str::<radar_ogm::SensorConfig>(text).is_ok();
    let with_path = radar_ogm::json::from_str::<radar_ogm::SensorConfig>(text, "s.json").is_ok();
    assert_eq!(direct, with_path, "radar_ogm::json::from_str and serde_json disagree");
});
