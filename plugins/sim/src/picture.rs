//! Camera-free pictures of a frame: a bird's-eye view with the LiDAR points, the scatterers and
//! the ego path (left), and the radar range–azimuth map (dB over the noise floor, max over
//! Doppler, drawn in Cartesian) with the LiDAR first return per column (right). Both panels
//! share the vehicle frame: x forward up the image, y left to the left, 100 m × 100 m.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

use image::{Rgb, RgbImage};
use nalgebra::{Isometry3, Point3};

use radar_ogm::cube::RdaCube;
use radar_ogm::geometry::PolarGeometry;

use crate::lidar::{HitKind, PointTruth};
use crate::scatterer::{Scatterer, ScattererKind};
use crate::scene::ObjectClass;

/// Panel size, pixels.
pub const PANEL_PX: u32 = 600;
/// Extent: x from −20 to +80 m, y from −50 to +50 m.
const X_MIN: f64 = -20.0;
const SPAN_M: f64 = 100.0;

/// Everything a picture shows.
pub struct PictureInput<'a> {
    /// The radar cube.
    pub cube: &'a RdaCube,
    /// Its geometry.
    pub geometry: &'a PolarGeometry,
    /// Mean noise magnitude of the cube.
    pub noise_floor: f64,
    /// LiDAR points (LiDAR frame) and truth.
    pub lidar: Option<(&'a [[f32; 4]], &'a [PointTruth])>,
    /// Vehicle ← LiDAR.
    pub lidar_extrinsic: Isometry3<f64>,
    /// Vehicle ← radar.
    pub radar_extrinsic: Isometry3<f64>,
    /// Scatterers (radar frame).
    pub scatterers: &'a [Scatterer],
    /// Ego path in the current vehicle frame, (x, y) m.
    pub ego_path: &'a [[f64; 2]],
    /// First return per column (range bin, R = no-hit).
    pub first_return: &'a [usize],
}

fn to_px(x: f64, y: f64) -> Option<(u32, u32)> {
    let s = PANEL_PX as f64 / SPAN_M;
    let col = (SPAN_M / 2.0 - y) * s;
    let row = (X_MIN + SPAN_M - x) * s;
    if col >= 0.0 && row >= 0.0 && col < PANEL_PX as f64 && row < PANEL_PX as f64 {
        Some((col as u32, row as u32))
    } else {
        None
    }
}

fn put(img: &mut RgbImage, off: u32, x: f64, y: f64, c: Rgb<u8>, size: u32) {
    if let Some((col, row)) = to_px(x, y) {
        for dy in 0..size {
            for dx in 0..size {
                let (cx, cy) = (col + dx, row + dy);
                if cx < PANEL_PX && cy < PANEL_PX {
                    img.put_pixel(off + cx, cy, c);
                }
            }
        }
    }
}

fn class_colour(c: Option<ObjectClass>) -> Rgb<u8> {
    use ObjectClass::*;
    match c {
        Some(Building) | Some(Wall) => Rgb([170, 170, 200]),
        Some(Kerb) => Rgb([120, 120, 120]),
        Some(Car) => Rgb([80, 160, 255]),
        Some(Cyclist) => Rgb([255, 160, 40]),
        Some(Pedestrian) => Rgb([255, 60, 60]),
        Some(Pole) | Some(GuardRail) => Rgb([240, 240, 90]),
        Some(Fence) => Rgb([200, 120, 200]),
        Some(Hedge) | Some(TreeCanopy) => Rgb([60, 190, 60]),
        Some(TreeTrunk) => Rgb([160, 110, 60]),
        None => Rgb([90, 90, 90]),
    }
}

/// A perceptual-ish dark-blue → yellow colour map on t ∈ [0, 1].
fn colormap(t: f64) -> Rgb<u8> {
    let t = t.clamp(0.0, 1.0);
    let stops = [
        (0.0, [10.0, 10.0, 40.0]),
        (0.35, [60.0, 30.0, 140.0]),
        (0.6, [200.0, 60.0, 90.0]),
        (0.8, [250.0, 150.0, 40.0]),
        (1.0, [250.0, 250.0, 120.0]),
    ];
    for w in stops.windows(2) {
        let ((a, ca), (b, cb)) = (w[0], w[1]);
        if t <= b {
            let u = (t - a) / (b - a);
            return Rgb([0, 1, 2].map(|k| (ca[k] + u * (cb[k] - ca[k])) as u8));
        }
    }
    Rgb([250, 250, 120])
}

/// Draw the two panels.
pub fn render(input: &PictureInput<'_>) -> RgbImage {
    let mut img = RgbImage::from_pixel(2 * PANEL_PX, PANEL_PX, Rgb([0, 0, 0]));
    // Left: LiDAR points.
    if let Some((points, truth)) = input.lidar {
        for (p, t) in points.iter().zip(truth) {
            let v = input.lidar_extrinsic * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            let (c, size) = match t.kind {
                HitKind::Ground => (Rgb([55, 55, 55]), 1),
                HitKind::EgoBody => (Rgb([255, 255, 255]), 1),
                HitKind::Object if t.height_above_road_m >= 0.1 && t.height_above_road_m <= 2.5 => {
                    (class_colour(t.class), 2)
                }
                HitKind::Object => (Rgb([40, 90, 40]), 1),
            };
            put(&mut img, 0, v.x, v.y, c, size);
        }
    }
    // Scatterers: ghosts magenta, others by strength (white), ground skipped (it is everywhere).
    for s in input.scatterers {
        let v = input.radar_extrinsic * Point3::from(s.position);
        match s.kind {
            ScattererKind::Ghost => put(&mut img, 0, v.x, v.y, Rgb([255, 0, 255]), 3),
            ScattererKind::Actor => put(&mut img, 0, v.x, v.y, Rgb([0, 255, 255]), 2),
            _ => {}
        }
    }
    // Ego path.
    for w in input.ego_path.windows(2) {
        let n = 20;
        for k in 0..n {
            let u = k as f64 / n as f64;
            put(
                &mut img,
                0,
                w[0][0] + u * (w[1][0] - w[0][0]),
                w[0][1] + u * (w[1][1] - w[0][1]),
                Rgb([255, 220, 0]),
                2,
            );
        }
    }
    // Right: range–azimuth map in Cartesian.
    let (nr, nd, na) = input.cube.dim();
    let data = input.cube.as_slice();
    let mut ra = vec![0f32; nr * na];
    for r in 0..nr {
        for d in 0..nd {
            for a in 0..na {
                let v = data[(r * nd + d) * na + a];
                if v > ra[r * na + a] {
                    ra[r * na + a] = v;
                }
            }
        }
    }
    let radar_from_vehicle = input.radar_extrinsic.inverse();
    let s = SPAN_M / PANEL_PX as f64;
    for row in 0..PANEL_PX {
        for col in 0..PANEL_PX {
            let x = X_MIN + SPAN_M - (row as f64 + 0.5) * s;
            let y = SPAN_M / 2.0 - (col as f64 + 0.5) * s;
            let q = radar_from_vehicle * Point3::new(x, y, input.radar_extrinsic.translation.z);
            if q.x <= 0.0 {
                continue;
            }
            let range = (q.x * q.x + q.y * q.y).sqrt();
            let (Some(rb), Some(ab)) =
                (input.geometry.nearest_range_bin(range), input.geometry.nearest_azimuth_bin(q.y.atan2(q.x)))
            else {
                continue;
            };
            let db = 20.0 * (ra[rb * na + ab] as f64 / input.noise_floor).max(1e-6).log10();
            let mut c = colormap((db - 5.0) / 55.0);
            if !input.geometry.column_is_valid(ab) {
                c = Rgb([c[0] / 2, c[1] / 2, c[2] / 2]);
            }
            img.put_pixel(PANEL_PX + col, row, c);
        }
    }
    // LiDAR first return per column on the radar map.
    let centres = input.geometry.azimuth_centres();
    for (a, &rb) in input.first_return.iter().enumerate() {
        if rb >= nr {
            continue;
        }
        let r = input.geometry.range_of(rb);
        let th = centres[a];
        let v = input.radar_extrinsic * Point3::new(r * th.cos(), r * th.sin(), 0.0);
        put(&mut img, PANEL_PX, v.x, v.y, Rgb([255, 255, 255]), 3);
    }
    // Panel separator.
    for row in 0..PANEL_PX {
        img.put_pixel(PANEL_PX, row, Rgb([255, 255, 255]));
    }
    img
}
