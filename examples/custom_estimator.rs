//! A user-defined estimator in a few dozen lines, registered next to the built-ins and compared
//! against them through a `--config` row file — "swap the estimator behind a trait".
//!
//! `cargo run --release --example custom_estimator -- [--data DIR] [--frames N] [--out DIR]`
//! (default: the main job's scene, 60 frames, `out/custom_estimator`).

use std::path::PathBuf;

use radar_ogm::render::polar::render_hard_into;
use radar_ogm::{Estimate, EstimatorInput, OccupancyEstimator, PolarGeometry};
use radar_ogm_cli::compare::{self, CompareOptions, RowConfig, RowSpec};

/// Per azimuth column, the first range bin whose Doppler-max magnitude exceeds `factor` × the
/// column's median (none → no-hit). No history.
struct ColumnThreshold {
    geometry: PolarGeometry,
    factor: f32,
    column: Vec<f32>,
}

impl OccupancyEstimator for ColumnThreshold {
    fn name(&self) -> &str {
        "column-threshold"
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> radar_ogm::Result<()> {
        input.cube.check_geometry(&self.geometry)?;
        let (r, d, a) = input.cube.dim();
        let cube = input.cube.as_slice();
        out.prepare(&self.geometry);
        for azimuth_bin in 0..a {
            // Doppler max of every range bin of this column, then its median.
            self.column.clear();
            self.column.extend(
                (0..r).map(|range_bin| {
                    (0..d).map(|dop| cube[(range_bin * d + dop) * a + azimuth_bin]).fold(0.0, f32::max)
                }),
            );
            let mut sorted = self.column.clone();
            sorted.sort_by(f32::total_cmp);
            let threshold = self.factor * sorted[r / 2];
            let first = self.column.iter().position(|&v| v > threshold).unwrap_or(r);
            out.first_return.set(azimuth_bin, first)?;
        }
        render_hard_into(&out.first_return, &mut out.grid)?;
        (out.distribution, out.log_odds) = (None, None);
        Ok(())
    }
    fn reset(&mut self) {}
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let mut options =
        CompareOptions { out: PathBuf::from("out/custom_estimator"), frames: Some(60), ..Default::default() };
    while let Some(flag) = args.next() {
        let value = args.next().ok_or_else(|| anyhow::anyhow!("{flag} needs a value"))?;
        match flag.as_str() {
            "--data" => options.data = Some(value.into()),
            "--frames" => options.frames = Some(value.parse()?),
            "--out" => options.out = value.into(),
            other => anyhow::bail!("unknown flag {other} (use --data, --frames, --out)"),
        }
    }
    // 1. Register the new estimator by name, with its serde parameters.
    let mut registry = compare::default_registry();
    registry.register(
        "column-threshold",
        Box::new(|params, geometry| {
            let factor = params.get("factor").and_then(|f| f.as_f64()).unwrap_or(4.0) as f32;
            if !(factor.is_finite() && factor > 0.0) {
                return Err(radar_ogm::Error::params("column-threshold.factor", "must be > 0"));
            }
            Ok(Box::new(ColumnThreshold { geometry: geometry.clone(), factor, column: Vec::new() })
                as Box<dyn OccupancyEstimator>)
        }),
    );
    // 2. A `--config` row file naming it; 3. compare it with built-in rows.
    std::fs::create_dir_all(&options.out)?;
    let config = RowConfig {
        rows: vec![RowSpec {
            name: "column-threshold (custom)".into(),
            key: Some("column-threshold".into()),
            kind: "column-threshold".into(),
            params: serde_json::json!({"factor": 4.0}),
            shuffled_radar: false,
            models: vec![],
        }],
    };
    let path = options.out.join("estimators.json");
    std::fs::write(&path, serde_json::to_string_pretty(&config)?)?;
    options.config = Some(path);
    options.estimators =
        Some(["always-no-hit", "column-prior", "cfar-ism", "column-threshold"].map(String::from).to_vec());
    compare::run(&options, &registry)?;
    Ok(())
}
