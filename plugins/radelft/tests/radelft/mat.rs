//! `.mat` readers: exact read-back, column-major order, and bad input naming the file.

use radar_ogm::PolarGeometry;
use radar_ogm_radelft::mat;
use radar_ogm_radelft::RadelftError;

use crate::fixtures::{code, col_major, mat_bytes, write_mat, write_pow, MatData};

fn small() -> PolarGeometry {
    crate::fixtures::geometry()
}

#[test]
fn pow_cube_reads_back_exactly_in_column_major_order() {
    let g = small();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("Pow_Frame_3.mat");
    write_pow(&p, &g, 3);
    let cube = mat::read_pow(&p, &g).unwrap();
    let (r, d, a) = g.cube_shape();
    for ir in 0..r {
        for id in 0..d {
            for ia in 0..a {
                assert_eq!(cube.view()[[ir, id, ia]], code(3, ir, id, ia), "({ir}, {id}, {ia})");
            }
        }
    }
    // An uncompressed (v5 without miCOMPRESSED) and a double-class file give the same cube.
    let s = g.cube_shape();
    let data = col_major(s, |r, d, a| code(3, r, d, a) as f64);
    std::fs::write(&p, mat_bytes(&[("radarCube", &[s.0, s.1, s.2], MatData::Double(data))], false)).unwrap();
    assert_eq!(mat::read_pow(&p, &g).unwrap(), cube);
}

#[test]
fn elevation_dopfold_and_timestamps_read_back() {
    let g = small();
    let (r, d, a) = g.cube_shape();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("Ele_Frame_1.mat");
    write_mat(
        &p,
        &[(
            "elevationIndex",
            &[r, d, a],
            MatData::U8(col_major((r, d, a), |r, d, a| ((r + 2 * d + 3 * a) % 34 + 1) as u8)),
        )],
    );
    let e = mat::read_ele(&p, &g).unwrap();
    assert_eq!(e[[5, 7, 11]], ((5 + 14 + 33) % 34 + 1) as u8);
    assert_eq!(e[[r - 1, d - 1, a - 1]], ((r - 1 + 2 * (d - 1) + 3 * (a - 1)) % 34 + 1) as u8);

    let p = dir.path().join("DopFold_Frame_1.mat");
    write_mat(
        &p,
        &[(
            "dopplerFold",
            &[r, d],
            MatData::I16((0..d).flat_map(|id| (0..r).map(move |ir| (ir * 7) as i16 - id as i16)).collect()),
        )],
    );
    let f = mat::read_dopfold(&p, &g).unwrap();
    assert_eq!(f[[9, 4]], 9 * 7 - 4);

    for dims in [[1usize, 3], [3, 1]] {
        let p = dir.path().join("timestamps.mat");
        write_mat(&p, &[("unixDateTime", &dims, MatData::Double(vec![1.7e9, 1.7e9 + 0.1, 1.7e9 + 0.25]))]);
        assert_eq!(mat::read_timestamps(&p).unwrap(), vec![1.7e9, 1.7e9 + 0.1, 1.7e9 + 0.25]);
    }
}

fn err(r: Result<impl std::fmt::Debug, RadelftError>) -> RadelftError {
    r.expect_err("must fail")
}

#[test]
fn bad_mat_files_give_typed_errors_naming_the_file() {
    let g = small();
    let (r, d, a) = g.cube_shape();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("Pow_Frame_9.mat");
    let good = mat_bytes(&[("radarCube", &[r, d, a], MatData::Single(vec![1.0; r * d * a]))], true);

    // truncated
    std::fs::write(&p, &good[..good.len() - 100]).unwrap();
    let e = err(mat::read_pow(&p, &g));
    assert!(matches!(e, RadelftError::MatTruncated { .. }), "{e}");
    assert!(e.to_string().contains("Pow_Frame_9.mat"), "{e}");
    std::fs::write(&p, &good[..60]).unwrap();
    assert!(matches!(err(mat::read_pow(&p, &g)), RadelftError::MatTruncated { .. } | RadelftError::MatFormat { .. }));

    // v7.3: header text, and the HDF5 signature after the 512-byte user block
    let mut v73 = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 HDF5 schema 1.00 .".to_vec();
    v73.resize(512, b' ');
    v73.extend_from_slice(b"\x89HDF\r\n\x1a\n");
    v73.resize(2048, 0);
    std::fs::write(&p, &v73).unwrap();
    let e = err(mat::read_pow(&p, &g));
    assert!(matches!(e, RadelftError::MatV73 { .. }), "{e}");
    assert!(e.to_string().contains("not supported, re-save as v7") && e.to_string().contains("Pow_Frame_9.mat"), "{e}");
    let mut h5 = b"\x89HDF\r\n\x1a\n".to_vec();
    h5.resize(1024, 0);
    std::fs::write(&p, &h5).unwrap();
    assert!(matches!(err(mat::read_pow(&p, &g)), RadelftError::MatV73 { .. }));

    // not a MAT file at all
    std::fs::write(&p, b"hello world, this is not a mat file").unwrap();
    assert!(matches!(err(mat::read_pow(&p, &g)), RadelftError::MatFormat { .. }));

    // wrong variable name: the message lists what the file has
    std::fs::write(&p, mat_bytes(&[("cube", &[r, d, a], MatData::Single(vec![1.0; r * d * a]))], true)).unwrap();
    let e = err(mat::read_pow(&p, &g));
    assert!(matches!(e, RadelftError::MatMissingVariable { .. }), "{e}");
    assert!(e.to_string().contains("`radarCube`") && e.to_string().contains("`cube` single"), "{e}");

    // wrong shape
    std::fs::write(&p, mat_bytes(&[("radarCube", &[r, a, d], MatData::Single(vec![1.0; r * d * a]))], true)).unwrap();
    let e = err(mat::read_pow(&p, &g));
    assert!(matches!(e, RadelftError::MatWrongShape { .. }), "{e}");
    assert!(e.to_string().contains(&format!("[{r}, {a}, {d}]")), "{e}");

    // wrong class
    std::fs::write(&p, mat_bytes(&[("radarCube", &[r, d, a], MatData::U8(vec![1; r * d * a]))], true)).unwrap();
    let e = err(mat::read_pow(&p, &g));
    assert!(matches!(e, RadelftError::MatWrongClass { .. }), "{e}");
    assert!(e.to_string().contains("uint8"), "{e}");

    // a negative magnitude, located
    let mut v = vec![1.0f32; r * d * a];
    v[2 + r * (1 + d * 3)] = -1.0;
    std::fs::write(&p, mat_bytes(&[("radarCube", &[r, d, a], MatData::Single(v))], true)).unwrap();
    let e = err(mat::read_pow(&p, &g));
    assert!(e.to_string().contains("(range 2, doppler 1, azimuth 3)"), "{e}");

    // elevation index out of range; a timestamp matrix; a missing file
    let q = dir.path().join("Ele_Frame_1.mat");
    write_mat(&q, &[("elevationIndex", &[r, d, a], MatData::U8(vec![0; r * d * a]))]);
    assert!(matches!(err(mat::read_ele(&q, &g)), RadelftError::MatBadValue { .. }));
    let t = dir.path().join("timestamps.mat");
    write_mat(&t, &[("unixDateTime", &[2, 2], MatData::Double(vec![1.0; 4]))]);
    assert!(matches!(err(mat::read_timestamps(&t)), RadelftError::MatWrongShape { .. }));
    assert!(matches!(err(mat::read_pow(&dir.path().join("none.mat"), &g)), RadelftError::Io { .. }));
}
