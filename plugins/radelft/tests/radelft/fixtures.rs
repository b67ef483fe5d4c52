//! Test fixtures in the RaDelft on-disk layout, written here: a small MATLAB v5 writer
//! (`miCOMPRESSED` zlib elements, as MATLAB's default `save` writes), LiDAR sweeps and odometry
//! topic files.
#![allow(dead_code)]

use std::io::Write;
use std::path::Path;

use nalgebra::{Isometry3, Vector3};
use radar_ogm::PolarGeometry;
use radar_ogm_radelft::{lidar, odometry};

/// Numeric data of one variable, column-major.
pub enum MatData {
    Single(Vec<f32>),
    Double(Vec<f64>),
    U8(Vec<u8>),
    I16(Vec<i16>),
}

fn pad8(v: &mut Vec<u8>) {
    while v.len() % 8 != 0 {
        v.push(0);
    }
}

fn element(kind: u32, data: &[u8]) -> Vec<u8> {
    let mut v = Vec::new();
    v.extend_from_slice(&kind.to_le_bytes());
    v.extend_from_slice(&(data.len() as u32).to_le_bytes());
    v.extend_from_slice(data);
    pad8(&mut v);
    v
}

/// One miMATRIX element (uncompressed) for a real numeric array.
pub fn matrix_element(name: &str, dims: &[usize], data: &MatData) -> Vec<u8> {
    let (class, kind, bytes): (u32, u32, Vec<u8>) = match data {
        MatData::Single(x) => (7, 7, x.iter().flat_map(|v| v.to_le_bytes()).collect()),
        MatData::Double(x) => (6, 9, x.iter().flat_map(|v| v.to_le_bytes()).collect()),
        MatData::U8(x) => (9, 2, x.clone()),
        MatData::I16(x) => (10, 3, x.iter().flat_map(|v| v.to_le_bytes()).collect()),
    };
    let mut body = Vec::new();
    let mut flags = Vec::new();
    flags.extend_from_slice(&class.to_le_bytes());
    flags.extend_from_slice(&0u32.to_le_bytes());
    body.extend(element(6, &flags)); // miUINT32 array flags
    let d: Vec<u8> = dims.iter().flat_map(|&x| (x as i32).to_le_bytes()).collect();
    body.extend(element(5, &d)); // miINT32 dimensions
    body.extend(element(1, name.as_bytes())); // miINT8 name
    body.extend(element(kind, &bytes));
    let mut out = Vec::new();
    out.extend_from_slice(&14u32.to_le_bytes());
    out.extend_from_slice(&(body.len() as u32).to_le_bytes());
    out.extend(body);
    out
}

/// A whole MAT v5 file; `compress` wraps each variable in a zlib `miCOMPRESSED` element.
pub fn mat_bytes(vars: &[(&str, &[usize], MatData)], compress: bool) -> Vec<u8> {
    let mut text = b"MATLAB 5.0 MAT-file, Platform: radar-ogm tests, Created on: fixture".to_vec();
    text.resize(116, b' ');
    let mut out = text;
    out.extend_from_slice(&[0u8; 8]);
    out.extend_from_slice(&0x0100u16.to_le_bytes());
    out.extend_from_slice(b"IM");
    for (name, dims, data) in vars {
        let m = matrix_element(name, dims, data);
        if compress {
            let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
            z.write_all(&m).expect("zlib");
            let z = z.finish().expect("zlib");
            out.extend_from_slice(&15u32.to_le_bytes());
            out.extend_from_slice(&(z.len() as u32).to_le_bytes());
            out.extend(z);
        } else {
            out.extend(m);
        }
    }
    out
}

/// Write a compressed MAT file.
pub fn write_mat(path: &Path, vars: &[(&str, &[usize], MatData)]) {
    std::fs::write(path, mat_bytes(vars, true)).expect("write mat");
}

/// Value of cube element (r, d, a) that encodes its indices (exact in f32 for small cubes).
pub fn code(frame: usize, r: usize, d: usize, a: usize) -> f32 {
    (frame * 1_000_000 + r * 10_000 + d * 100 + a) as f32
}

/// Column-major [R, D, A] data of `f`.
pub fn col_major<T>(shape: (usize, usize, usize), f: impl Fn(usize, usize, usize) -> T) -> Vec<T> {
    let (r, d, a) = shape;
    let mut v = Vec::with_capacity(r * d * a);
    for ia in 0..a {
        for id in 0..d {
            for ir in 0..r {
                v.push(f(ir, id, ia));
            }
        }
    }
    v
}

/// The small geometry of the fixture scenes: the compact sensor's grid.
pub fn geometry() -> PolarGeometry {
    PolarGeometry::compact()
}

/// A cube file whose values encode (frame, r, d, a) — with `scale` to keep them small.
pub fn write_pow(path: &Path, g: &PolarGeometry, frame: usize) {
    let s = g.cube_shape();
    let data = col_major(s, |r, d, a| code(frame, r, d, a));
    write_mat(path, &[("radarCube", &[s.0, s.1, s.2], MatData::Single(data))]);
}

/// A LiDAR file name for a time in ns.
pub fn sweep_name(t_ns: i64) -> String {
    format!("{:012}.{:09}.npy", t_ns / 1_000_000_000, t_ns % 1_000_000_000)
}

/// A sweep: a ring of ground points and a wall 10 m ahead (LiDAR frame, LiDAR 1.82 m up).
pub fn sweep_points(seed: usize) -> Vec<[f32; 4]> {
    let mut pts = Vec::new();
    for i in 0..720 {
        let az = (i as f32 / 720.0) * std::f32::consts::TAU;
        for ring in 1..12 {
            let r = 2.0 + ring as f32 * 2.5;
            pts.push([r * az.cos(), r * az.sin(), -1.8223, 10.0]);
        }
    }
    for j in 0..200 {
        let y = -8.0 + j as f32 * 0.08;
        for k in 0..10 {
            pts.push([10.0 + 0.01 * seed as f32, y, -1.5 + 0.3 * k as f32, 50.0]);
        }
    }
    pts
}

/// What a fixture scene holds.
pub struct SceneSpec {
    /// Radar times, ns (timestamps.mat holds them in s).
    pub radar_ns: Vec<i64>,
    /// Frames (1-based) whose Pow file is not written.
    pub missing_cubes: Vec<usize>,
    /// LiDAR sweep times, ns.
    pub lidar_ns: Vec<i64>,
    /// Odometry message times, ns.
    pub odometry_ns: Vec<i64>,
}

/// Write a scene folder in the RaDelft layout; returns its path (`root/Scene<n>`).
pub fn write_scene(root: &Path, n: usize, g: &PolarGeometry, spec: &SceneSpec) -> std::path::PathBuf {
    let dir = root.join(format!("Scene{n}"));
    let cubes = dir.join("RadarCubes");
    std::fs::create_dir_all(&cubes).unwrap();
    let times: Vec<f64> = spec.radar_ns.iter().map(|&t| t as f64 * 1e-9).collect();
    write_mat(&cubes.join("timestamps.mat"), &[("unixDateTime", &[1, times.len()], MatData::Double(times))]);
    for f in 1..=spec.radar_ns.len() {
        if !spec.missing_cubes.contains(&f) {
            write_pow(&cubes.join(format!("Pow_Frame_{f}.mat")), g, f);
        }
    }
    let lid = dir.join("rosDS/rslidar_points");
    std::fs::create_dir_all(&lid).unwrap();
    for (i, &t) in spec.lidar_ns.iter().enumerate() {
        lidar::write_sweep_plain(&lid.join(sweep_name(t)), &sweep_points(i)).unwrap();
    }
    let poses: Vec<Isometry3<f64>> = spec
        .odometry_ns
        .iter()
        .map(|&t| {
            let s = t as f64 * 1e-9 - 1.7e9;
            Isometry3::new(Vector3::new(5.0 * s, 0.1 * s, 0.0), Vector3::new(0.0, 0.0, 0.02 * s))
        })
        .collect();
    odometry::write_topic(&dir.join("rosDS/gps_odom.topic.json"), "/gps/odom", &spec.odometry_ns, &poses).unwrap();
    dir
}

/// Base time of the fixtures, ns (a 2023 Unix time).
pub const T0: i64 = 1_700_000_000_000_000_000;

/// A 10 Hz radar, 10 Hz LiDAR 10 ms later, 100 Hz odometry covering it: `frames` good frames.
pub fn good_spec(frames: usize) -> SceneSpec {
    SceneSpec {
        radar_ns: (0..frames as i64).map(|k| T0 + k * 100_000_000).collect(),
        missing_cubes: vec![],
        lidar_ns: (0..frames as i64).map(|k| T0 + k * 100_000_000 + 10_000_000).collect(),
        odometry_ns: (-5..(frames as i64) * 10 + 5).map(|k| T0 + k * 10_000_000).collect(),
    }
}
