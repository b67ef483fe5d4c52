//! Print the strongest scatterers of one frame in a range–azimuth window: what makes a return.
//!
//! `cargo run --release -p radar-ogm-sim --example scatterers_near -- PRESET SEED FRAME R0 R1 AZ0 AZ1`
//! (ranges in m, azimuths in degrees, radar frame, left positive).
use radar_ogm_sim::scene::Preset;
use radar_ogm_sim::{SimConfig, SimSource};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() != 7 {
        return Err("usage: PRESET SEED FRAME R0 R1 AZ0 AZ1".into());
    }
    let f = |i: usize| a[i].parse::<f64>();
    let cfg = SimConfig {
        preset: Preset::from_name(&a[0])?,
        seed: a[1].parse()?,
        frames: a[2].parse::<usize>()? + 1,
        ..SimConfig::default()
    };
    let k: usize = a[2].parse()?;
    let (r0, r1, az0, az1) = (f(3)?, f(4)?, f(5)?, f(6)?);
    let mut src = SimSource::new(cfg)?;
    let mut rows: Vec<_> = src
        .scatterers_at(k)
        .iter()
        .filter_map(|s| {
            let r = s.position.norm();
            let az = s.position.y.atan2(s.position.x).to_degrees();
            (r >= r0 && r <= r1 && az >= az0 && az <= az1).then_some((s.rcs_m2 / r.powi(4), r, az, s))
        })
        .collect();
    rows.sort_by(|x, y| y.0.total_cmp(&x.0));
    for (p, r, az, s) in rows.iter().take(25) {
        println!(
            "{:>8.1} dB(rcs/r^4)  r {r:6.2} m  az {az:6.1}°  z {:5.2} m  rcs {:8.3} m²  {:?}",
            10.0 * p.log10(),
            s.position.z,
            s.rcs_m2,
            s.kind
        );
    }
    Ok(())
}
