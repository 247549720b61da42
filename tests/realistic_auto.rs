//! Auto tuning against the realistic plant: switched 10 kHz inverter, 1 µs blanking time, 0.1 A
//! rms current noise, a 2 N·m load; I/f start from θ0 = 2.5 rad to 1000 r/min, judged on the
//! plant's true speed and angle over the last 0.1 s of 1.5 s. The figures of every case:
//! `cargo test --release --test realistic_auto -- --ignored --nocapture`.

use ifsmo_fmu::numeric::math::frames::wrap_pi;
use ifsmo_fmu::numeric::{DriveParams, InverterModel, InverterParams, PlantParams, SensorParams};

mod inverter_loop;
use inverter_loop::{auto_paper_motor, switched};

const RPM: f64 = 60.0 / (2.0 * std::f64::consts::PI);

/// (mean speed r/min, max angle error deg, locked fraction, supervision events)
fn run(
    name: &str,
    p: DriveParams,
    inv: InverterParams,
    sensor: SensorParams,
    load: f64,
) -> (f64, f64, f64, usize) {
    let t_s = p.control.t_s;
    let plant = PlantParams {
        h_int: 10e-6,
        theta0: 2.5,
        ..Default::default()
    };
    let n = (1.5 / t_s).round() as usize;
    let window = (0.1 / t_s).round() as usize;
    let (mut sum, mut amax, mut restarts, mut locked) = (0.0, 0.0f64, 0, 0usize);
    let torque = |t: f64| if t > 1.0 { load } else { 0.0 };
    inverter_loop::run(
        p,
        plant,
        inv,
        sensor,
        n,
        1000.0 / RPM,
        torque,
        |k, out, sys| {
            restarts += out.event.is_some() as usize;
            if k >= n - window {
                sum += sys.plant.state().omega_m * RPM;
                amax = amax.max(
                    wrap_pi(out.theta_est - sys.plant.theta_e())
                        .abs()
                        .to_degrees(),
                );
                locked += out.observer_locked as usize;
            }
        },
    );
    let f = (
        sum / window as f64,
        amax,
        locked as f64 / window as f64,
        restarts,
    );
    eprintln!(
        "{name}: mean {:.1} r/min, max angle error {:.2} deg, locked {:.0} % of the last 0.1 s, {restarts} supervision events",
        f.0,
        f.1,
        100.0 * f.2
    );
    f
}

/// With the blanking time compensated, the nameplate-tuned drive starts and runs through PWM,
/// 1 µs of blanking, 0.1 A of noise and a 2 N·m load: within 1 % of the speed, 0.5° of angle,
/// locked, no supervision event. (Uncompensated, the same blanking stops the I/f start: the
/// ignored test below prints it.)
#[test]
fn compensated_blanking_and_noise_with_auto_tuning() {
    let mut p = auto_paper_motor();
    p.control.dead_time = 1e-6;
    p.control.dead_time_comp = true;
    let noisy = SensorParams {
        noise_rms: 0.1,
        seed: 7,
        ..Default::default()
    };
    let (n, angle, locked, events) = run("compensated", p, switched(1e-6), noisy, 2.0);
    assert!((n - 1000.0).abs() < 10.0, "{n} r/min");
    assert!(angle < 0.5, "{angle} deg");
    assert!(
        locked > 0.99 && events == 0,
        "locked {locked}, {events} events"
    );
}

#[test]
#[ignore = "figures, not assertions"]
fn auto_tuning_with_a_switched_inverter_and_noisy_sensors() {
    let p = auto_paper_motor();
    let sw = InverterParams {
        model: InverterModel::Switched,
        ..Default::default()
    };
    let quiet = SensorParams::default();
    let noisy = SensorParams {
        noise_rms: 0.1,
        seed: 1,
        ..Default::default()
    };
    run("auto, averaged", p, InverterParams::default(), quiet, 0.0);
    run("auto, PWM", p, sw, quiet, 0.0);
    let dead = InverterParams {
        dead_time: 1e-6,
        ..sw
    };
    run("auto, PWM + 1 us blanking", p, dead, quiet, 0.0);
    let mut known = p;
    known.control.dead_time = 1e-6;
    run(
        "auto, PWM + 1 us blanking, told (observer fed the real voltage)",
        known,
        dead,
        quiet,
        0.0,
    );
    known.control.dead_time_comp = true;
    run(
        "auto, PWM + 1 us blanking, compensated",
        known,
        dead,
        quiet,
        0.0,
    );
    run(
        "auto, compensated, + 0.1 A noise + 2 N.m",
        known,
        InverterParams {
            dead_time: 1e-6,
            ..sw
        },
        noisy,
        2.0,
    );
    run("auto, PWM + 0.1 A noise + 2 N.m", p, sw, noisy, 2.0);
    let m = DriveParams::digital_10k();
    run("digital-10k, PWM + 0.1 A noise + 2 N.m", m, sw, noisy, 2.0);
}
