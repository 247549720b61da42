//! The `realistic-10k` profile in process (drive + switched plant, `inverter_loop`).
//! Figures: `cargo test --release --test realistic_10k -- --ignored --nocapture`.

use ifsmo_fmu::core::frames::wrap_pi;
use ifsmo_fmu::core::{DriveParams, InverterParams, PlantParams, SensorParams};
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

/// The profile's 1000 r/min targets in process (the report measures the same through FMPy): I/f
/// start from the unknown angle, 2 N·m from 0.4 s; over the last 0.1 s of 0.8 s the mean speed
/// within 1 %, the angle error ≤ 0.4°, locked throughout.
#[test]
fn realistic_10k_meets_the_1000_rpm_targets_with_load() {
    let (mean, fluct, angle, locked) = run(realistic_10k(), realistic_10k_plant(), 1000.0, 2.0);
    eprintln!("mean {mean:.2} r/min, fluctuation {fluct:.3} r/min, angle {angle:.3} deg, locked {locked:.2}");
    assert!((mean - 1000.0).abs() < 10.0, "mean {mean}");
    assert!(angle <= 0.4, "angle {angle} deg");
    assert!(locked == 1.0, "locked {locked}");
}

/// Why low speed fails under realistic-10k (docs/observers.md): the drive at 150 r/min with 2 N·m,
/// with the noise and with the compensated blanking time, each alone. Figures, not assertions.
#[test]
#[ignore = "figures"]
fn low_speed_blanking_against_noise() {
    let p = realistic_10k();
    let (plant, inv, sensor) = realistic_10k_plant();
    let no_blanking = InverterParams {
        dead_time: 0.0,
        ..inv
    };
    let mut told_none = p;
    told_none.control.dead_time = 0.0;
    told_none.control.dead_time_comp = false;
    let cases = [
        (
            "no blanking, ideal sensors",
            told_none,
            no_blanking,
            SensorParams::default(),
        ),
        (
            "no blanking, ADC + 1 LSB noise",
            told_none,
            no_blanking,
            sensor,
        ),
        (
            "blanking compensated, ideal sensors",
            p,
            inv,
            SensorParams::default(),
        ),
        ("blanking compensated, ADC + 1 LSB noise", p, inv, sensor),
    ];
    for (name, d, i, s) in cases {
        // at the handover speed (150 r/min), where the start hands over to the closed loop
        let f = run(d, (plant, i, s), 150.0, 2.0);
        eprintln!("{name}: 150 r/min, 2 N.m: {f:.3?}");
    }
}
