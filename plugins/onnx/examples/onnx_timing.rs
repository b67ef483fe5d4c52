//! Timing helper for `scripts/bench_vs_python.py` (which runs it next to Python's
//! onnxruntime on the same models, inputs and thread count, and prints the ratios).
//!
//! ```text
//! onnx_timing geometry compact|radelft OUT.json     write a shipped geometry's JSON
//! onnx_timing time DIR THREADS ITERS                time the models in DIR (see below)
//! ```
//!
//! `time` loads every model of DIR that exists among `first_return.onnx`,
//! `first_return_doppler_max.onnx`, `polarnet.onnx`,
//! `temporal_encoder.onnx` / `temporal_fusion_head.onnx` (with their `.parity_input.npy`),
//! and prints one JSON line per measurement: the median wall time of ITERS runs (after 3
//! warm-up runs) of the bare model (`OnnxModel::run` on the parity input) and of the
//! estimator per frame (cube → grid, `estimate_into`; temporal: streaming, one encoder run
//! and one head run per frame).

use std::path::{Path, PathBuf};
use std::time::Instant;

use ndarray::{Array3, ArrayD, Ix3};
use radar_ogm::{Estimate, EstimatorInput, OccupancyEstimator, PolarGeometry, RdaCube};
use radar_ogm_onnx::{
    FirstReturnEstimator, FirstReturnParams, ModelKind, OnnxModel, PolarNetEstimator, PolarNetParams, SessionParams,
    TemporalEstimator, TemporalParams, ThreadPool,
};

type AnyResult<T> = Result<T, Box<dyn std::error::Error>>;

fn median_ms(iters: usize, mut f: impl FnMut() -> AnyResult<()>) -> AnyResult<f64> {
    for _ in 0..3 {
        f()?;
    }
    let mut times = Vec::with_capacity(iters);
    for _ in 0..iters {
        let t0 = Instant::now();
        f()?;
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

fn npy(path: &Path) -> AnyResult<ArrayD<f32>> {
    Ok(radar_ogm::npy::read::<f32, ndarray::IxDyn>(path)?)
}

fn cube_from_parity(dir: &Path, stem: &str, g: &PolarGeometry) -> AnyResult<RdaCube> {
    let x = npy(&dir.join(format!("{stem}.parity_input.npy")))?;
    let dra = x.index_axis(ndarray::Axis(0), 0).into_dimensionality::<Ix3>()?.to_owned();
    let rda: Array3<f32> = dra.permuted_axes([1, 0, 2]).as_standard_layout().to_owned();
    Ok(RdaCube::from_array(rda, g)?)
}

fn line(what: &str, model: &Path, threads: usize, ms: f64) {
    println!(r#"{{"what": "{what}", "model": "{}", "threads": {threads}, "ms": {ms:.4}}}"#, model.display());
}

fn time(dir: &Path, threads: usize, iters: usize) -> AnyResult<()> {
    let g: PolarGeometry = serde_json::from_str(&std::fs::read_to_string(dir.join("geometry.json"))?)?;
    let session = SessionParams { intra_threads: threads, ..SessionParams::default() };
    for stem in ["first_return", "first_return_doppler_max"] {
        let fr = dir.join(format!("{stem}.onnx"));
        if !fr.exists() {
            continue;
        }
        let mut m = OnnxModel::load(&fr, ModelKind::FirstReturn, &g, &session)?;
        let x = npy(&dir.join(format!("{stem}.parity_input.npy")))?;
        let x = x.as_slice().ok_or("parity input not contiguous")?;
        line("model", &fr, threads, median_ms(iters, || m.run(x).map(|_| ()).map_err(Into::into))?);
        let params = FirstReturnParams { model: fr.clone(), session: session.clone(), ..Default::default() };
        let mut est = FirstReturnEstimator::new(&params, &g)?;
        let cube = cube_from_parity(dir, stem, &g)?;
        let mut out = Estimate::empty(&g);
        let input = EstimatorInput::new(&cube, 0.0);
        line("estimator", &fr, threads, median_ms(iters, || Ok(est.estimate_into(&input, &mut out)?))?);
    }
    let pn = dir.join("polarnet.onnx");
    if pn.exists() {
        let mut m = OnnxModel::load(&pn, ModelKind::PolarNet, &g, &session)?;
        let x = npy(&dir.join("polarnet.parity_input.npy"))?;
        let x = x.as_slice().ok_or("parity input not contiguous")?;
        line("model", &pn, threads, median_ms(iters, || m.run(x).map(|_| ()).map_err(Into::into))?);
        let params = PolarNetParams { model: pn.clone(), session: session.clone(), ..Default::default() };
        let mut est = PolarNetEstimator::new(&params, &g)?;
        let (r, d, a) = g.cube_shape();
        let cube = RdaCube::from_array(Array3::from_shape_fn((r, d, a), |(ri, _, ai)| x[ri * a + ai]), &g)?;
        let mut out = Estimate::empty(&g);
        let input = EstimatorInput::new(&cube, 0.0);
        line("estimator", &pn, threads, median_ms(iters, || Ok(est.estimate_into(&input, &mut out)?))?);
    }
    let enc = dir.join("temporal_encoder.onnx");
    let head = dir.join("temporal_fusion_head.onnx");
    if enc.exists() && head.exists() {
        for (path, kind, stem) in [
            (&enc, ModelKind::TemporalEncoder, "temporal_encoder"),
            (&head, ModelKind::TemporalFusionHead, "temporal_fusion_head"),
        ] {
            let mut m = OnnxModel::load(path, kind, &g, &session)?;
            let x = npy(&dir.join(format!("{stem}.parity_input.npy")))?;
            let x = x.as_slice().ok_or("parity input not contiguous")?;
            line("model", path, threads, median_ms(iters, || m.run(x).map(|_| ()).map_err(Into::into))?);
        }
        // The thesis' no-cache temporal model: all three frames re-encoded, then the head.
        // Two sessions alternate here as in the streaming estimator: spinning off, as there.
        let quiet = SessionParams { intra_spinning: false, ..session.clone() };
        let mut me = OnnxModel::load(&enc, ModelKind::TemporalEncoder, &g, &quiet)?;
        let mut mh = OnnxModel::load(&head, ModelKind::TemporalFusionHead, &g, &quiet)?;
        let xe = npy(&dir.join("temporal_encoder.parity_input.npy"))?;
        let xe = xe.as_slice().ok_or("parity input not contiguous")?;
        let xh = npy(&dir.join("temporal_fusion_head.parity_input.npy"))?;
        let xh = xh.as_slice().ok_or("parity input not contiguous")?;
        let ms = median_ms(iters, || {
            for _ in 0..3 {
                me.run(xe)?;
            }
            mh.run(xh)?;
            Ok(())
        })?;
        line("no-cache", &head, threads, ms);
        drop((me, mh));
        let cube = cube_from_parity(dir, "temporal_encoder", &g)?;
        let shared = SessionParams { intra_threads: 0, thread_pool: ThreadPool::Shared, ..session.clone() };
        for (what, session) in [
            ("estimator-streaming", SessionParams { intra_spinning: false, ..session.clone() }),
            ("estimator-streaming-spinning", SessionParams { intra_spinning: true, ..session.clone() }),
            ("estimator-streaming-shared", shared),
        ] {
            let params = TemporalParams {
                encoder: enc.clone(),
                fusion_head: head.clone(),
                session,
                max_gap_s: 1e9,
                ..Default::default()
            };
            let mut est = TemporalEstimator::new(&params, &g)?;
            let mut out = Estimate::empty(&g);
            let mut t = 0.0;
            let ms = median_ms(iters, || {
                t += 0.1;
                Ok(est.estimate_into(&EstimatorInput::new(&cube, t), &mut out)?)
            })?;
            line(what, &head, threads, ms);
        }
    }
    Ok(())
}

fn main() -> AnyResult<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
        ["geometry", name, out] => {
            let g = match *name {
                "compact" => PolarGeometry::compact(),
                "radelft" => PolarGeometry::radelft(),
                other => return Err(format!("unknown geometry `{other}` (compact, radelft)").into()),
            };
            std::fs::write(out, serde_json::to_string(&g)?)?;
            Ok(())
        }
        ["time", dir, threads, iters] => time(&PathBuf::from(dir), threads.parse()?, iters.parse()?),
        _ => Err("usage: onnx_timing geometry compact|radelft OUT.json | onnx_timing time DIR THREADS ITERS".into()),
    }
}
