//! The `realistic-10k` profile in process (drive + switched plant, `inverter_loop`).
//! Figures: `cargo test --release --test realistic_10k -- --ignored --nocapture`.

use ifsmo_fmu::core::frames::wrap_pi;
use ifsmo_fmu::core::params::TuningMode;
use ifsmo_fmu::core::{tuning, DriveParams, InverterParams, PlantParams, SensorParams};
use ifsmo_fmu::model::profiles::{realistic_10k, realistic_10k_plant};

mod inverter_loop;

const RPM: f64 = 60.0 / (2.0 * std::f64::consts::PI);

/// (mean speed, fluctuation r/min, max angle error deg, locked fraction) over the last 0.1 s of
/// 0.8 s at `rpm`, load `load` from 0.4 s.
fn run(
    p: DriveParams,
    plant: (PlantParams, InverterParams, SensorParams),
    rpm: f64,
    load: f64,
) -> (f64, f64, f64, f64) {
    let t_s = p.control.t_s;
    let n = (0.8 / t_s).round() as usize;
    let window = (0.1 / t_s).round() as usize;
    let (mut sum, mut lo, mut hi, mut amax, mut locked) = (0.0, f64::MAX, f64::MIN, 0.0f64, 0);
    inverter_loop::run(
        p,
        plant.0,
        plant.1,
        plant.2,
        n,
        rpm / RPM,
        |t| if t > 0.4 { load } else { 0.0 },
        |k, out, sys| {
            if k >= n - window {
                let w = sys.plant.state().omega_m * RPM;
                sum += w;
                lo = lo.min(w);
                hi = hi.max(w);
                amax = amax.max(
                    wrap_pi(out.theta_est - sys.plant.theta_e())
                        .abs()
                        .to_degrees(),
                );
                locked += out.observer_locked as usize;
            }
        },
    );
    (
        sum / window as f64,
        hi - lo,
        amax,
        locked as f64 / window as f64,
    )
}

#[test]
#[ignore = "figures"]
fn dead_time_band_experiment() {
    let (q, _) = tuning::derive(&realistic_10k());
    let plant = realistic_10k_plant();
    let quiet = (plant.0, plant.1, SensorParams::default());
    for band in [1e-3, 0.1, 0.3, 1.5, 5.0] {
        let mut m = q;
        m.tuning.mode = TuningMode::Manual;
        m.control.dead_time_band = band;
        for (rpm, load) in [(100.0, 0.0), (100.0, 2.0), (1000.0, 2.0)] {
            let f = run(m, quiet, rpm, load);
            eprintln!("band {band}: {rpm} r/min {load} N.m: {f:.3?}");
        }
    }
}
