//! Fuzz target: the frontend (`CascadeFrontend`, compact sensor) on arbitrary ADC samples, not
//! only on what the file readers accept (`adc_file` covers the files).
//!
//! Input layout: byte 0 picks the scale of the samples (1, 2^6, 2^12 or 2^15: up to a 16-bit
//! ADC's full scale); the rest are samples, one byte per real or imaginary part mapped to
//! (b − 128)·scale/128, repeated over the frame (so a short input fills all 128 × 32 × 12
//! samples); byte 0xFF is a NaN and 0xFE an infinity (a frame is bad when one lands in a channel
//! the chain processes, `processed_channels`).
//!
//! Invariants: a finite frame gives a cube of the sensor's geometry whose magnitudes are finite
//! and ≥ 0; doubling every sample doubles every magnitude (the chain is linear up to the
//! magnitude, and ×2 is exact in floating point); a frame with a NaN or an infinity is refused
//! with an error naming the sample, and the frontend then processes the next good frame
//! exactly as before.
#![no_main]

use std::cell::RefCell;

use libfuzzer_sys::fuzz_target;
use num_complex::Complex32;
use radar_ogm::{AdcFrame, RadarFrontend, RdaCube, SensorConfig};
use radar_ogm_frontend::{CascadeFrontend, FrontendParams};

struct State {
    fe: CascadeFrontend,
    adc: AdcFrame,
    cube: RdaCube,
    doubled: RdaCube,
}

thread_local! {
    static STATE: RefCell<Option<State>> = const { RefCell::new(None) };
}

fuzz_target!(|data: &[u8]| STATE.with_borrow_mut(|slot| {
    let Some((&mode, body)) = data.split_first() else { return };
    if body.len() < 2 {
        return;
    }
    let st = slot.get_or_insert_with(|| {
        let sensor = SensorConfig::compact();
        let fe = CascadeFrontend::new(sensor.clone(), FrontendParams::default()).expect("compact frontend");
        let cube = RdaCube::zeros(fe.geometry());
        State { doubled: cube.clone(), cube, adc: AdcFrame::zeros(&sensor), fe }
    });
    let scale = [1.0f32, 64.0, 4096.0, 32768.0][mode as usize % 4] / 128.0;
    let value = |b: u8| match b {
        0xFF => f32::NAN,
        0xFE => f32::INFINITY,
        _ => (b as f32 - 128.0) * scale,
    };
    let pairs = body.len() / 2;
    for (i, x) in st.adc.data.iter_mut().enumerate() {
        let k = 2 * (i % pairs);
        *x = Complex32::new(value(body[k]), value(body[k + 1]));
    }
    // Bad = a NaN or infinity in a channel the chain reads (samples of channels it does not
    // process, e.g. the duplicate of an overlapping virtual pair, are never looked at).
    let used = st.fe.processed_channels().to_vec();
    let bad =
        st.adc.data.indexed_iter().any(|((_, _, c), x)| used.contains(&c) && !(x.re.is_finite() && x.im.is_finite()));
    match st.fe.process(&st.adc, &mut st.cube) {
        Ok(()) => {
            assert!(!bad, "a frame with a NaN or an infinity was accepted");
            assert_eq!(st.cube.dim(), st.fe.geometry().cube_shape());
            assert!(st.cube.as_slice().iter().all(|v| v.is_finite() && *v >= 0.0), "non-finite or negative magnitude");
        }
        Err(e) => {
            assert!(bad, "a finite frame was refused: {e}");
            let m = e.to_string();
            assert!(m.contains("ADC sample") && m.contains("sample "), "the error does not name the sample: {m}");
            // The next good frame is processed as if the bad one had not been seen.
            st.adc.data.iter_mut().for_each(|x| {
                if !(x.re.is_finite() && x.im.is_finite()) {
                    *x = Complex32::new(0.0, 0.0)
                }
            });
            st.fe.process(&st.adc, &mut st.cube).expect("a good frame after a bad one");
            let first = st.cube.clone();
            st.fe.process(&st.adc, &mut st.cube).expect("the same frame again");
            assert_eq!(st.cube, first, "the frontend kept state from the refused frame");
        }
    }
    if !bad {
        st.adc.data.iter_mut().for_each(|x| *x *= 2.0);
        st.fe.process(&st.adc, &mut st.doubled).expect("doubled frame");
        for (i, (&one, &two)) in st.cube.as_slice().iter().zip(st.doubled.as_slice()).enumerate() {
            // Exact unless the value is subnormal (then ×2 is still exact, but a product inside the
            // chain may round differently): allow one ulp of the doubled value.
            let tol = (2.0 * one).abs() * f32::EPSILON;
            assert!((two - 2.0 * one).abs() <= tol, "cell {i}: doubling the input gave {two}, expected {}", 2.0 * one);
        }
    }
}));
