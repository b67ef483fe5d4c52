//! `radar-ogm baselines`: reference predictors on a dataset (DESIGN.md §4 scene folders with
//! `first_return.npy` labels), each scored with the core's [`Evaluator`] (MAE and mIoU over the
//! valid mask, thesis §3.2.4):
//!
//! - **always no-hit**: every column predicted no-hit (index R), without radar;
//! - **column prior** (no radar): per azimuth column the median label first return over all
//!   frames of the training scenes (default 1, 3, 4, 5, 7; no-hit counts as R), predicted
//!   constantly; `prior-loso` is the same fitted on the six other scenes (leave one scene out);
//!   `prior-self` is the same fitted on the scored scene itself, an oracle: per column the
//!   median is the constant with the least absolute error, so no radar-free constant profile
//!   scores a lower MAE on that scene, and `prior-loso` − `prior-self` is what the scene's
//!   difference from the other scenes costs the leave-one-out prior;
//! - **3× median**: on the Doppler-max magnitude map, per column the first range bin whose value
//!   exceeds 3× the median of its range row over the valid columns (none → no-hit);
//! - **`cfar-ism`**: the CFAR plugin's estimator built by name from its registry with default
//!   parameters, fed the dataset's odometry poses and radar extrinsic.
//!
//! With `--compare DIR2` (a dataset of the same presets from another seed) it also prints, per
//! scene, the Pearson correlation across valid columns of the two datasets' mean per-column
//! first-return profiles (m, no-hit = R·Δr).
//!
//! Always no-hit and the column prior are `radar-ogm-baselines`' functions
//! ([`always_no_hit`], [`fit_column_prior`], also registered there as estimators);
//! [`three_times_median`] is a plain function here.
#![allow(
    clippy::indexing_slicing,
    reason = "maps and labels are checked against the first scene's geometry before any index (shape errors are typed)"
)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use serde::Serialize;

use radar_ogm::dataset::{row_to_pose, SceneReader};
use radar_ogm::estimator::{EstimatorInput, EstimatorRegistry};
use radar_ogm::geometry::PolarGeometry;
use radar_ogm::metrics::{Evaluator, SequenceMetrics};
use radar_ogm::{FirstReturn, RdaCube};
pub use radar_ogm_baselines::{always_no_hit, fit_column_prior};

/// Reference predictors (no-hit, column prior, 3× median, cfar-ism) per scene of a dataset.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Dataset folder with `scene_1` … `scene_N`.
    #[arg(long)]
    pub data: PathBuf,
    /// Scenes the column prior is fitted on.
    #[arg(long, value_delimiter = ',', default_value = "1,3,4,5,7")]
    pub train: Vec<usize>,
    /// A second dataset (another seed) for the profile correlation per scene.
    #[arg(long)]
    pub compare: Option<PathBuf>,
    /// Write the report as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Skip `cfar-ism` (fast look at the radar-free baselines).
    #[arg(long)]
    pub no_cfar: bool,
    /// Write each scene's `cfar-ism` first returns here as `scene_N_cfar-ism.npy` ((T, A) int32
    /// range bins, R = no hit), for inspection next to the labels.
    #[arg(long)]
    pub dump: Option<PathBuf>,
}

/// One method's scores on one scene.
#[derive(Clone, Debug, Serialize)]
pub struct Score {
    /// Method name.
    pub method: String,
    /// Mean first-return MAE over frames, m.
    pub mae_m: f64,
    /// Mean mIoU over frames.
    pub miou: f64,
    /// Part of the MAE from predictions nearer than the label (false early returns), m.
    pub early_m: f64,
    /// Part of the MAE from predictions farther than the label (misses, late returns), m.
    pub late_m: f64,
}

/// All scores of one scene.
#[derive(Clone, Debug, Serialize)]
pub struct SceneScores {
    /// Scene number.
    pub scene: usize,
    /// Frames evaluated.
    pub frames: usize,
    /// Share of valid label columns that are no-hit.
    pub no_hit_share: f64,
    /// Scores in a fixed method order.
    pub methods: Vec<Score>,
    /// Profile correlation with the `--compare` dataset, if given.
    pub profile_correlation: Option<f64>,
}

/// First bin per column above `factor` × the per-range-row median (over the valid columns) of
/// the Doppler-max magnitude map; none → no-hit.
pub fn three_times_median(cube: &RdaCube, evaluator: &Evaluator, factor: f32) -> anyhow::Result<FirstReturn> {
    let (nr, nd, na) = cube.dim();
    let v = cube.as_slice();
    let valid = evaluator.valid_columns();
    let mut map = vec![0f32; nr * na];
    for r in 0..nr {
        for d in 0..nd {
            let row = &v[(r * nd + d) * na..(r * nd + d + 1) * na];
            for (m, &x) in map[r * na..(r + 1) * na].iter_mut().zip(row) {
                *m = m.max(x);
            }
        }
    }
    let mut out = vec![nr; na];
    let mut vals = Vec::with_capacity(valid.len());
    for r in 0..nr {
        vals.clear();
        vals.extend(valid.iter().map(|&a| map[r * na + a]));
        vals.sort_by(f32::total_cmp);
        let med = vals.get(vals.len() / 2).copied().unwrap_or(0.0);
        for (o, &x) in out.iter_mut().zip(&map[r * na..(r + 1) * na]) {
            if *o == nr && x > factor * med {
                *o = r;
            }
        }
    }
    Ok(FirstReturn::new(out, nr)?)
}

struct Scene {
    number: usize,
    reader: SceneReader,
    labels: Vec<FirstReturn>,
}

fn open_dataset(dir: &Path) -> anyhow::Result<Vec<Scene>> {
    let mut scenes = Vec::new();
    for n in 1..=7 {
        let d = dir.join(format!("scene_{n}"));
        if !d.is_dir() {
            continue;
        }
        let reader = crate::scene::open(&d).with_context(|| format!("opening {}", d.display()))?;
        let labels = reader.first_returns().with_context(|| format!("labels of {}", d.display()))?;
        if labels.len() != reader.len() {
            bail!("{}: {} labels for {} frames", d.display(), labels.len(), reader.len());
        }
        scenes.push(Scene { number: n, reader, labels });
    }
    if scenes.is_empty() {
        bail!("no scene_N folders in {}", dir.display());
    }
    Ok(scenes)
}

/// Mean per-column first-return profile (m; no-hit = R·Δr) over a scene's frames.
fn profile(labels: &[FirstReturn], geometry: &PolarGeometry) -> Vec<f64> {
    let a = geometry.azimuth_bins();
    let dr = geometry.range_bin_m();
    let mut p = vec![0.0; a];
    for f in labels {
        for (s, &b) in p.iter_mut().zip(f.bins()) {
            *s += b as f64 * dr;
        }
    }
    p.iter_mut().for_each(|s| *s /= labels.len().max(1) as f64);
    p
}

fn pearson(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx).powi(2);
        syy += (b - my).powi(2);
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return 0.0;
    }
    sxy / (sxx * syy).sqrt()
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let scenes = open_dataset(&args.data)?;
    let geometry = scenes[0].reader.meta().geometry.clone();
    let mask = scenes[0].reader.valid_mask()?;
    let evaluator = Evaluator::new(&geometry, mask)?;
    let train: Vec<&FirstReturn> =
        scenes.iter().filter(|s| args.train.contains(&s.number)).flat_map(|s| s.labels.iter()).collect();
    let prior = fit_column_prior(&train, &geometry).context("fitting the column prior on the train scenes")?;
    let no_hit = always_no_hit(&geometry);
    let other = match &args.compare {
        Some(d) => Some(open_dataset(d)?),
        None => None,
    };
    let mut registry = EstimatorRegistry::new();
    radar_ogm_cfar::register(&mut registry);
    let mut report = Vec::new();
    for s in &scenes {
        let loso: Vec<&FirstReturn> =
            scenes.iter().filter(|o| o.number != s.number).flat_map(|o| o.labels.iter()).collect();
        let prior_loso = fit_column_prior(&loso, &geometry)?;
        let own: Vec<&FirstReturn> = s.labels.iter().collect();
        let prior_self = fit_column_prior(&own, &geometry)?;
        let names = ["always-no-hit", "prior", "prior-loso", "prior-self", "3x-median", "cfar-ism"];
        let mut seqs: BTreeMap<&str, SequenceMetrics> = names.iter().map(|&n| (n, SequenceMetrics::new(n))).collect();
        // (early, late) error sums in bins per method, over frames × valid columns.
        let mut split: BTreeMap<&str, (usize, usize)> = names.iter().map(|&n| (n, (0, 0))).collect();
        let mut cells = 0usize;
        let mut cfar = if args.no_cfar {
            None
        } else {
            let mut e = registry.build_from_json(r#"{"kind": "cfar-ism"}"#, &geometry)?;
            e.reset();
            Some(e)
        };
        let extrinsic = row_to_pose(&s.reader.meta().radar_extrinsic, "radar_extrinsic")?;
        let (mut valid_cols, mut nohit_cols) = (0usize, 0usize);
        let mut dumped: Vec<i32> = Vec::new();
        for (k, label) in s.labels.iter().enumerate() {
            for &a in evaluator.valid_columns() {
                valid_cols += 1;
                if label.bins()[a] >= geometry.range_bins() {
                    nohit_cols += 1;
                }
            }
            cells += evaluator.valid_columns().len();
            let tally = |split: &mut BTreeMap<&str, (usize, usize)>, name: &str, fr: &FirstReturn| {
                if let Some(e) = split.get_mut(name) {
                    for &a in evaluator.valid_columns() {
                        let (p, t) = (fr.bins()[a], label.bins()[a]);
                        if p < t {
                            e.0 += t - p;
                        } else {
                            e.1 += p - t;
                        }
                    }
                }
            };
            let push = |seqs: &mut BTreeMap<&str, SequenceMetrics>,
                        split: &mut BTreeMap<&str, (usize, usize)>,
                        name: &str,
                        fr: &FirstReturn|
             -> anyhow::Result<()> {
                let m = evaluator.frame_first_returns(fr, label)?;
                if let Some(q) = seqs.get_mut(name) {
                    q.push(m);
                }
                tally(split, name, fr);
                Ok(())
            };
            push(&mut seqs, &mut split, "always-no-hit", &no_hit)?;
            push(&mut seqs, &mut split, "prior", &prior)?;
            push(&mut seqs, &mut split, "prior-loso", &prior_loso)?;
            push(&mut seqs, &mut split, "prior-self", &prior_self)?;
            let cube = s.reader.cube(k).with_context(|| format!("scene {} frame {k}", s.number))?;
            push(&mut seqs, &mut split, "3x-median", &three_times_median(&cube, &evaluator, 3.0)?)?;
            if let Some(e) = cfar.as_mut() {
                let input = EstimatorInput::new(&cube, s.reader.timestamps()[k])
                    .with_pose(s.reader.poses()[k])
                    .with_extrinsic(extrinsic);
                let est = e.estimate(&input).with_context(|| format!("cfar-ism, scene {} frame {k}", s.number))?;
                let m = evaluator.estimate(&est, label)?;
                if let Some(q) = seqs.get_mut("cfar-ism") {
                    q.push(m);
                }
                tally(&mut split, "cfar-ism", &est.first_return);
                if args.dump.is_some() {
                    dumped.extend(est.first_return.bins().iter().map(|&b| b as i32));
                }
            }
        }
        if let (Some(dir), false) = (&args.dump, dumped.is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let a = geometry.azimuth_bins();
            let arr = ndarray::Array2::from_shape_vec((dumped.len() / a, a), dumped)?;
            let path = dir.join(format!("scene_{}_cfar-ism.npy", s.number));
            radar_ogm::npy::write(&path, &arr).with_context(|| format!("writing {}", path.display()))?;
        }
        let mut methods = Vec::new();
        for n in names {
            let q = &seqs[n];
            if q.frames.is_empty() {
                continue;
            }
            let sm = q.summary()?;
            let (e, l) = split[n];
            let per = geometry.range_bin_m() / cells.max(1) as f64;
            methods.push(Score {
                method: n.into(),
                mae_m: sm.mae_m,
                miou: sm.miou,
                early_m: e as f64 * per,
                late_m: l as f64 * per,
            });
        }
        let profile_correlation = other.as_ref().and_then(|o| {
            o.iter().find(|x| x.number == s.number).map(|x| {
                let (p, q) = (profile(&s.labels, &geometry), profile(&x.labels, &geometry));
                let cols = evaluator.valid_columns();
                let pv: Vec<f64> = cols.iter().map(|&a| p[a]).collect();
                let qv: Vec<f64> = cols.iter().map(|&a| q[a]).collect();
                pearson(&pv, &qv)
            })
        });
        report.push(SceneScores {
            scene: s.number,
            frames: s.labels.len(),
            no_hit_share: nohit_cols as f64 / valid_cols.max(1) as f64,
            methods,
            profile_correlation,
        });
    }
    print_table(&report);
    if let Some(p) = &args.json {
        std::fs::write(p, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

fn print_table(report: &[SceneScores]) {
    let Some(first) = report.first() else { return };
    print!("{:>5} {:>6} {:>7}", "scene", "frames", "no-hit");
    for m in &first.methods {
        print!(" {:>20}", format!("{} MAE/mIoU", m.method));
    }
    println!(" {:>8}", "prof.corr");
    for s in report {
        print!("{:>5} {:>6} {:>6.1}%", s.scene, s.frames, 100.0 * s.no_hit_share);
        for m in &s.methods {
            print!(" {:>13.2} m {:>4.2}", m.mae_m, m.miou);
        }
        match s.profile_correlation {
            Some(c) => println!(" {c:>8.2}"),
            None => println!(" {:>8}", "-"),
        }
    }
    let corr: Vec<f64> = report.iter().filter_map(|s| s.profile_correlation).collect();
    if !corr.is_empty() {
        println!("mean profile correlation {:.3}", corr.iter().sum::<f64>() / corr.len() as f64);
    }
}
