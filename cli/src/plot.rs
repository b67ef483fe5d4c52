//! The comparison's pictures (PNG, `plotters` bitmap backend): per-frame metric curves with a
//! moving average (thesis Figs. 4.1–4.2) and, for chosen frames, the radar range–azimuth input,
//! the polar range–azimuth panel and the Cartesian bird's-eye view with every method's frontier
//! (Figs. 4.3–4.5).
//!
//! Text is drawn with the DejaVu Sans font embedded from the `dejavu` crate through plotters'
//! `ab_glyph` backend: no system font or fontconfig is needed. Pixels are encoded to PNG by
//! `image`. Every function returns a [`PlotInfo`] with the legend labels it drew, so tests can
//! check them without reading text back from pixels.
#![allow(clippy::indexing_slicing, reason = "plot data series are built here with one value per axis point")]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ndarray::Array2;
use plotters::prelude::*;
use radar_ogm::{FirstReturn, PolarGeometry};

/// Why a picture could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The embedded font could not be registered.
    #[error("cannot register the embedded DejaVu Sans font with plotters")]
    Font,
    /// plotters failed while drawing.
    #[error("drawing `{path}`: {message}")]
    Draw {
        /// The picture.
        path: PathBuf,
        /// plotters' message.
        message: String,
    },
    /// The PNG could not be written.
    #[error("writing `{path}`: {message}")]
    Write {
        /// The picture.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
    /// The inputs do not fit together (lengths, shapes).
    #[error("picture `{path}`: {reason}")]
    Input {
        /// The picture.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// What a picture function drew.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotInfo {
    /// The PNG.
    pub path: PathBuf,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// Legend labels, in order.
    pub legend: Vec<String>,
}

/// One method's per-frame values (frame index, value).
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend label.
    pub name: String,
    /// (frame index, value) in frame order.
    pub points: Vec<(usize, f64)>,
}

/// One method's first return on a chosen frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Frontier {
    /// Legend label.
    pub name: String,
    /// The first return (R = no-hit).
    pub first_return: FirstReturn,
}

const FONT: &str = "sans-serif";
static FONT_READY: OnceLock<bool> = OnceLock::new();

fn ensure_font() -> Result<(), PlotError> {
    let ok = *FONT_READY.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// The method colours, in row order (colour-blind-safe Tableau 10).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Trailing moving average over `window` frames (fewer at the start).
pub fn moving_average(values: &[f64], window: usize) -> Vec<f64> {
    let window = window.max(1);
    let mut out = Vec::with_capacity(values.len());
    let mut sum = 0.0;
    for (i, v) in values.iter().enumerate() {
        sum += v;
        if i >= window {
            sum -= values[i - window];
        }
        out.push(sum / (i + 1).min(window) as f64);
    }
    out
}

fn draw_err(path: &Path) -> impl Fn(String) -> PlotError + '_ {
    move |message| PlotError::Draw { path: path.to_path_buf(), message }
}

/// Render `draw` into an RGB buffer of `size` and save it as PNG at `path`.
fn render_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<(), String>,
) -> Result<(), PlotError> {
    ensure_font()?;
    let mut buffer = vec![255u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string()).map_err(draw_err(path))?;
        draw(&root).map_err(draw_err(path))?;
        root.present().map_err(|e| e.to_string()).map_err(draw_err(path))?;
    }
    let image = image::RgbImage::from_raw(size.0, size.1, buffer)
        .ok_or_else(|| PlotError::Write { path: path.to_path_buf(), message: "buffer size".into() })?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| PlotError::Write { path: path.to_path_buf(), message: e.to_string() })?;
    }
    image.save(path).map_err(|e| PlotError::Write { path: path.to_path_buf(), message: e.to_string() })
}

/// Per-frame curves of every method (thin) with their `window`-frame moving average (thick),
/// e.g. mIoU or MAE against the frame index.
pub fn curves(
    path: &Path,
    title: &str,
    y_label: &str,
    series: &[Series],
    window: usize,
) -> Result<PlotInfo, PlotError> {
    // The legend has its own panel right of the chart, so it hides no curve.
    let (chart_w, legend_w) = (1120u32, 400u32);
    let size = (chart_w + legend_w, 600);
    let all = series.iter().flat_map(|s| s.points.iter());
    let (mut x_max, mut y_min, mut y_max) = (1usize, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in all {
        x_max = x_max.max(x + 1);
        if y.is_finite() {
            y_min = y_min.min(y);
            y_max = y_max.max(y);
        }
    }
    if !y_min.is_finite() {
        return Err(PlotError::Input { path: path.to_path_buf(), reason: "no finite value to plot".into() });
    }
    let pad = ((y_max - y_min) * 0.05).max(1e-3);
    let (y0, y1) = (y_min - pad, y_max + pad);
    let legend: Vec<String> = series.iter().map(|s| format!("{} ({window}-frame mean)", s.name)).collect();
    render_png(path, size, |root| {
        let (left, right) = root.split_horizontally(chart_w);
        let mut chart = ChartBuilder::on(&left)
            .caption(title, (FONT, 24))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(0f64..x_max as f64, y0..y1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("frame index")
            .y_desc(y_label)
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, s) in series.iter().enumerate() {
            let c = colour(i);
            let pts: Vec<(f64, f64)> =
                s.points.iter().filter(|p| p.1.is_finite()).map(|&(x, y)| (x as f64, y)).collect();
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), c.mix(0.3).stroke_width(1)))
                .map_err(|e| e.to_string())?;
            let values: Vec<f64> = pts.iter().map(|p| p.1).collect();
            let avg = moving_average(&values, window);
            chart
                .draw_series(LineSeries::new(pts.iter().zip(avg).map(|(p, a)| (p.0, a)), c.stroke_width(3)))
                .map_err(|e| e.to_string())?;
        }
        // Legend panel: one row per series, from the height of the plot's top edge.
        for (i, label) in legend.iter().enumerate() {
            let y = 70 + 24 * i as i32;
            let c = colour(i);
            right.draw(&PathElement::new(vec![(4, y), (32, y)], c.stroke_width(3))).map_err(|e| e.to_string())?;
            right.draw(&Text::new(label.clone(), (40, y - 8), (FONT, 15).into_font())).map_err(|e| e.to_string())?;
        }
        Ok(())
    })?;
    Ok(PlotInfo { path: path.to_path_buf(), width: size.0, height: size.1, legend })
}

/// Range (m) drawn for a first-return bin: the bin centre, or the far edge for no-hit.
fn frontier_range(geometry: &PolarGeometry, bin: usize) -> f64 {
    let r = geometry.range_bins();
    if bin >= r {
        far_edge(geometry)
    } else {
        geometry.range_of(bin)
    }
}

fn far_edge(geometry: &PolarGeometry) -> f64 {
    geometry.range_of(geometry.range_bins() - 1) + 0.5 * geometry.range_bin_m()
}

fn near_edge(geometry: &PolarGeometry) -> f64 {
    (geometry.range_of(0) - 0.5 * geometry.range_bin_m()).max(0.0)
}

/// Azimuth edges (deg) of column `i`: half-way to the neighbouring centres.
fn azimuth_edges_deg(geometry: &PolarGeometry, i: usize) -> (f64, f64) {
    let c = geometry.azimuth_centres();
    let deg = |k: usize| c[k].to_degrees();
    let lo = if i + 1 < c.len() { 0.5 * (deg(i) + deg(i + 1)) } else { deg(i) - 0.5 * (deg(i - 1) - deg(i)) };
    let hi = if i > 0 { 0.5 * (deg(i) + deg(i - 1)) } else { deg(i) + 0.5 * (deg(i) - deg(i + 1)) };
    (lo.min(hi), lo.max(hi))
}

/// A blue → yellow colour ramp for t in [0, 1].
fn ramp(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let stops = [(0.0, (13, 8, 135)), (0.35, (126, 3, 168)), (0.65, (225, 100, 98)), (1.0, (240, 249, 33))];
    for w in stops.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let f = (t - t0) / (t1 - t0);
            let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
            return RGBColor(mix(c0.0, c1.0), mix(c0.1, c1.1), mix(c0.2, c1.2));
        }
    }
    RGBColor(240, 249, 33)
}

/// The inputs of [`frame_panels`].
pub struct FramePanels<'a> {
    /// The geometry.
    pub geometry: &'a PolarGeometry,
    /// Scene name and frame index, for the titles.
    pub title: String,
    /// Doppler-max of the cube in dB (R, A).
    pub radar_db: &'a Array2<f32>,
    /// The ground-truth (LiDAR) first return.
    pub target: &'a FirstReturn,
    /// Each method's first return.
    pub methods: &'a [Frontier],
}

/// One chosen frame, three panels side by side: the radar range–azimuth input (Doppler max,
/// dB), the polar range–azimuth panel (ground-truth free region, ground-truth frontier, each
/// method's frontier, excluded sectors shaded) and the same in a Cartesian bird's-eye view.
pub fn frame_panels(path: &Path, panels: &FramePanels<'_>) -> Result<PlotInfo, PlotError> {
    let g = panels.geometry;
    let (r, a) = g.grid_shape();
    if panels.radar_db.dim() != (r, a) || panels.target.azimuth_bins() != a {
        return Err(PlotError::Input {
            path: path.to_path_buf(),
            reason: format!("inputs are not (R, A) = ({r}, {a})"),
        });
    }
    if let Some(m) = panels.methods.iter().find(|m| m.first_return.azimuth_bins() != a) {
        return Err(PlotError::Input {
            path: path.to_path_buf(),
            reason: format!("`{}` has no A = {a} columns", m.name),
        });
    }
    let size = (1950, 720);
    let mut legend =
        vec!["ground truth (LiDAR) frontier".to_string(), "ground-truth free".into(), "excluded sector".into()];
    legend.extend(panels.methods.iter().map(|m| m.name.clone()));
    let (rmin, rmax) = (near_edge(g), far_edge(g));
    let (az_lo, az_hi) = (azimuth_edges_deg(g, a - 1).0, azimuth_edges_deg(g, 0).1);
    let free_colour = RGBColor(190, 235, 190);
    let excluded_colour = RGBColor(200, 200, 200);
    let columns_valid: Vec<bool> = (0..a).map(|i| g.column_is_valid(i)).collect();
    render_png(path, size, |root| {
        let areas = root.split_evenly((1, 3));
        // x = −θ (so the radar's left is drawn on the left), labelled with θ.
        let az_fmt = |v: &f64| format!("{:.0}", -v);
        // Radar input.
        let (db_min, db_max) = panels
            .radar_db
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v as f64), hi.max(v as f64)));
        let (db_lo, db_hi) =
            if db_min.is_finite() { ((db_max - 40.0).max(db_min), db_max.max(db_min + 1e-3)) } else { (0.0, 1.0) };
        {
            let mut chart = ChartBuilder::on(&areas[0])
                .caption(
                    format!("radar input, Doppler max (dB, {:.0}…{:.0}) — {}", db_lo, db_hi, panels.title),
                    (FONT, 17),
                )
                .margin(10)
                .x_label_area_size(45)
                .y_label_area_size(55)
                .build_cartesian_2d(-az_hi..-az_lo, rmin..rmax)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc("azimuth θ (deg, + = left)")
                .y_desc("range (m)")
                .x_label_formatter(&az_fmt)
                .label_style((FONT, 14))
                .axis_desc_style((FONT, 15))
                .disable_mesh()
                .draw()
                .map_err(|e| e.to_string())?;
            let mut cells = Vec::with_capacity(r * a);
            for col in 0..a {
                let (lo, hi) = azimuth_edges_deg(g, col);
                for row in 0..r {
                    let v = panels.radar_db[[row, col]] as f64;
                    let t = if v.is_finite() { (v - db_lo) / (db_hi - db_lo) } else { 0.0 };
                    let (r0, r1) = (g.range_of(row) - 0.5 * g.range_bin_m(), g.range_of(row) + 0.5 * g.range_bin_m());
                    cells.push(Rectangle::new([(-hi, r0), (-lo, r1)], ramp(t).filled()));
                }
            }
            chart.draw_series(cells).map_err(|e| e.to_string())?;
        }
        // Polar panel.
        {
            let mut chart = ChartBuilder::on(&areas[1])
                .caption(format!("polar range–azimuth — {}", panels.title), (FONT, 17))
                .margin(10)
                .x_label_area_size(45)
                .y_label_area_size(55)
                .build_cartesian_2d(-az_hi..-az_lo, rmin..rmax)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc("azimuth θ (deg, + = left)")
                .y_desc("range (m)")
                .x_label_formatter(&az_fmt)
                .label_style((FONT, 14))
                .axis_desc_style((FONT, 15))
                .draw()
                .map_err(|e| e.to_string())?;
            let mut free = Vec::new();
            let mut excluded = Vec::new();
            for (col, &valid) in columns_valid.iter().enumerate() {
                let (lo, hi) = azimuth_edges_deg(g, col);
                if !valid {
                    excluded.push(Rectangle::new([(-hi, rmin), (-lo, rmax)], excluded_colour.filled()));
                    continue;
                }
                let bin = panels.target.bins()[col];
                let top = if bin >= r { rmax } else { g.range_of(bin) - 0.5 * g.range_bin_m() };
                if top > rmin {
                    free.push(Rectangle::new([(-hi, rmin), (-lo, top)], free_colour.filled()));
                }
            }
            chart
                .draw_series(free)
                .map_err(|e| e.to_string())?
                .label(legend[1].clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 24, y + 6)], free_colour.filled()));
            chart
                .draw_series(excluded)
                .map_err(|e| e.to_string())?
                .label(legend[2].clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 24, y + 6)], excluded_colour.filled()));
            let polar_points = |fr: &FirstReturn| -> Vec<Vec<(f64, f64)>> {
                split_valid_runs(&columns_valid, |col| {
                    (-g.azimuth_centres()[col].to_degrees(), frontier_range(g, fr.bins()[col]))
                })
            };
            for (i, m) in panels.methods.iter().enumerate() {
                let c = colour(i);
                for (k, run) in polar_points(&m.first_return).into_iter().enumerate() {
                    let s = chart.draw_series(LineSeries::new(run, c.stroke_width(2))).map_err(|e| e.to_string())?;
                    if k == 0 {
                        s.label(m.name.clone())
                            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(2)));
                    }
                }
            }
            for (k, run) in polar_points(panels.target).into_iter().enumerate() {
                let s = chart.draw_series(LineSeries::new(run, BLACK.stroke_width(3))).map_err(|e| e.to_string())?;
                if k == 0 {
                    s.label(legend[0].clone())
                        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK.stroke_width(3)));
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font((FONT, 13))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(|e| e.to_string())?;
        }
        // Bird's-eye view: horizontal −y (so left is drawn left), vertical x forward.
        {
            let half = rmax * (az_hi.abs().max(az_lo.abs())).to_radians().sin().max(0.2);
            let mut chart = ChartBuilder::on(&areas[2])
                .caption(format!("bird's-eye view (radar frame) — {}", panels.title), (FONT, 17))
                .margin(10)
                .x_label_area_size(45)
                .y_label_area_size(55)
                .build_cartesian_2d(-half..half, 0.0..rmax)
                .map_err(|e| e.to_string())?;
            let y_fmt = |v: &f64| format!("{:.0}", -v);
            chart
                .configure_mesh()
                .x_desc("y (m, + = left)")
                .y_desc("x forward (m)")
                .x_label_formatter(&y_fmt)
                .label_style((FONT, 14))
                .axis_desc_style((FONT, 15))
                .draw()
                .map_err(|e| e.to_string())?;
            let bev = |theta_deg: f64, range: f64| -> (f64, f64) {
                let t = theta_deg.to_radians();
                (-range * t.sin(), range * t.cos())
            };
            // Free region: one wedge per valid column up to the ground-truth frontier.
            let mut free = Vec::new();
            let mut excluded = Vec::new();
            for (col, &valid) in columns_valid.iter().enumerate() {
                let (lo, hi) = azimuth_edges_deg(g, col);
                if !valid {
                    excluded.push(Polygon::new(
                        vec![bev(lo, rmin), bev(lo, rmax), bev(hi, rmax), bev(hi, rmin)],
                        excluded_colour.filled(),
                    ));
                    continue;
                }
                let bin = panels.target.bins()[col];
                let top = if bin >= r { rmax } else { g.range_of(bin) - 0.5 * g.range_bin_m() };
                if top > rmin {
                    free.push(Polygon::new(
                        vec![bev(lo, rmin), bev(lo, top), bev(hi, top), bev(hi, rmin)],
                        free_colour.filled(),
                    ));
                }
            }
            chart.draw_series(free).map_err(|e| e.to_string())?;
            chart.draw_series(excluded).map_err(|e| e.to_string())?;
            let bev_points = |fr: &FirstReturn| -> Vec<Vec<(f64, f64)>> {
                split_valid_runs(&columns_valid, |col| {
                    bev(g.azimuth_centres()[col].to_degrees(), frontier_range(g, fr.bins()[col]))
                })
            };
            for (i, m) in panels.methods.iter().enumerate() {
                let c = colour(i);
                for run in bev_points(&m.first_return) {
                    chart.draw_series(LineSeries::new(run, c.stroke_width(2))).map_err(|e| e.to_string())?;
                }
            }
            for run in bev_points(panels.target) {
                chart.draw_series(LineSeries::new(run, BLACK.stroke_width(3))).map_err(|e| e.to_string())?;
            }
            chart
                .draw_series(std::iter::once(TriangleMarker::new((0.0, 0.0), 8, RED.filled())))
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    })?;
    Ok(PlotInfo { path: path.to_path_buf(), width: size.0, height: size.1, legend })
}

/// Points of the valid columns, split into runs of consecutive valid columns (a line does not
/// cross an excluded sector).
fn split_valid_runs(valid: &[bool], point: impl Fn(usize) -> (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut run = Vec::new();
    for (col, &ok) in valid.iter().enumerate() {
        if ok {
            run.push(point(col));
        } else if !run.is_empty() {
            runs.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

/// Doppler max (dB, 20·log10 of the linear magnitude, floored at −200 dB) of a cube (R, D, A).
pub fn doppler_max_db(cube: &radar_ogm::RdaCube) -> Array2<f32> {
    let (r, d, a) = cube.dim();
    let v = cube.as_slice();
    let mut out = Array2::from_elem((r, a), f32::NEG_INFINITY);
    for row in 0..r {
        for dop in 0..d {
            let src = &v[(row * d + dop) * a..(row * d + dop + 1) * a];
            for (col, &x) in src.iter().enumerate() {
                let cell = &mut out[[row, col]];
                *cell = cell.max(x);
            }
        }
    }
    out.mapv_inplace(|x| 20.0 * x.max(1e-10).log10());
    out
}
