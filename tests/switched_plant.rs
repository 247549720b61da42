//! The digital-10k drive in closed loop with the switched-inverter plant (core pieces, in
//! process, `inverter_loop`). Run with
//! `cargo test --release --test switched_plant -- --nocapture` for the figures.

use ifsmo_fmu::model::profiles::digital_10k_plant;
use ifsmo_fmu::numeric::math::frames::wrap_pi;
use ifsmo_fmu::numeric::{DriveParams, InverterModel, InverterParams, SensorParams};

mod inverter_loop;

const RPM: f64 = 60.0 / (2.0 * std::f64::consts::PI);

struct Figures {
    /// Mean speed (r/min), max − min of the speed (r/min), max |angle error| (deg), over the
    /// last 50 ms.
    mean: f64,
    fluctuation: f64,
    angle_max: f64,
}

/// S7a-like: 0 → 1000 r/min, 0.5 s, if_ramp start, with the given inverter and sensors.
fn run(inv: InverterParams, sensor: SensorParams) -> Figures {
    let p = DriveParams::digital_10k();
    let t_s = p.control.t_s;
    let n = (0.5 / t_s).round() as usize;
    let window = (0.05 / t_s).round() as usize;
    let (mut sum, mut lo, mut hi, mut amax) = (0.0, f64::MAX, f64::MIN, 0.0f64);
    let plant = digital_10k_plant();
    inverter_loop::run(
        p,
        plant,
        inv,
        sensor,
        n,
        1000.0 / RPM,
        |_| 0.0,
        |k, out, sys| {
            if k >= n - window {
                let s = sys.plant.state();
                let rpm = s.omega_m * RPM;
                sum += rpm;
                lo = lo.min(rpm);
                hi = hi.max(rpm);
                // the estimate after this sample is for the end of the step, as the plant's angle
                let err = wrap_pi(out.theta_est - sys.plant.theta_e());
                amax = amax.max(err.abs().to_degrees());
            }
        },
    );
    Figures {
        mean: sum / window as f64,
        fluctuation: hi - lo,
        angle_max: amax,
    }
}

/// The switched inverter at 10 kHz (carrier period = T_s = step) against the averaged one: the
/// drive reaches 1000 r/min with both, and PWM alone costs little (bounds: mean speed within
/// 1 %, fluctuation ≤ 2 r/min, max angle error ≤ 0.5°; the averaged run as a reference in the
/// printout). With 1 µs of uncompensated blanking the figures are printed, not asserted (the
/// controller's compensation is its own work).
#[test]
fn digital_10k_drive_with_the_switched_inverter() {
    let switched = InverterParams {
        model: InverterModel::Switched,
        ..Default::default()
    };
    let avg = run(InverterParams::default(), SensorParams::default());
    let pwm = run(switched, SensorParams::default());
    let dead = run(
        InverterParams {
            dead_time: 1e-6,
            ..switched
        },
        SensorParams::default(),
    );
    for (name, f) in [
        ("averaged", &avg),
        ("switched", &pwm),
        ("switched, 1 us dead time", &dead),
    ] {
        eprintln!(
            "{name}: mean {:.2} r/min, fluctuation {:.3} r/min, max angle error {:.3} deg",
            f.mean, f.fluctuation, f.angle_max
        );
    }
    assert!((pwm.mean - 1000.0).abs() < 10.0, "mean {}", pwm.mean);
    assert!(pwm.fluctuation < 2.0, "fluctuation {}", pwm.fluctuation);
    assert!(pwm.angle_max < 0.5, "angle {}", pwm.angle_max);
}
