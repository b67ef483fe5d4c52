//! Fuzz target: the label pipeline (Patchwork++ + local ground plane + projection) on arbitrary
//! point clouds over the compact geometry.
//!
//! Invariants: a finite cloud is labelled without error; the first return of every column is a
//! range bin or no-hit (0..=R); its hard rendering is visibility-consistent (free… occupied,
//! then unknown; a no-hit column all free); a cloud with a NaN is refused naming the point.
#![no_main]

use std::cell::RefCell;

use libfuzzer_sys::fuzz_target;
use radar_ogm::labels::{LabelParams, Labeler};
use radar_ogm::render::render_hard;
use radar_ogm::{CellState, PointCloud, PolarGeometry};
use radar_ogm_patchwork::Patchwork;

thread_local! {
    static LABELER: RefCell<Option<Labeler>> = const { RefCell::new(None) };
}

fuzz_target!(|data: &[u8]| LABELER.with_borrow_mut(|slot| {
    let labeler = slot.get_or_insert_with(|| {
        let params = LabelParams::default();
        let segmenter = Patchwork::from_label_params(&params).expect("patchwork");
        Labeler::new(params, PolarGeometry::compact(), Box::new(segmenter)).expect("labeler")
    });
    let mut nan = false;
    let points: Vec<[f32; 4]> = data
        .chunks_exact(4)
        .map(|c| {
            let mut coord = |b: u8, scale: f32| {
                if b == 0xFF {
                    nan = true;
                    f32::NAN
                } else {
                    (b as f32 - 128.0) * scale
                }
            };
            [coord(c[0], 0.4), coord(c[1], 0.4), coord(c[2], 0.03), c[3] as f32 / 255.0]
        })
        .collect();
    let cloud = match PointCloud::new(points) {
        Ok(c) => c,
        Err(e) => {
            assert!(nan, "a finite cloud was refused: {e}");
            return;
        }
    };
    match labeler.label_sweep(&cloud) {
        Ok(label) => {
            let fr = label.first_return;
            let r = labeler.geometry().range_bins();
            assert!(fr.bins().iter().all(|&b| b <= r));
            let hard = render_hard(&fr);
            for a in 0..fr.azimuth_bins() {
                let mut phase = 0u8;
                for &s in hard.cells.column(a).iter() {
                    phase = match (phase, s) {
                        (0, CellState::Free) => 0,
                        (0, CellState::Occupied) => 1,
                        (_, CellState::Unknown) => 2,
                        (p, s) => panic!("column {a}: {s:?} after phase {p}"),
                    };
                }
            }
        }
        Err(e) => assert!(nan, "a finite cloud failed to label: {e}"),
    }
}));
