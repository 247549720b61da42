//! The `realistic-10k` profile in process (drive + switched plant, `inverter_loop`).
//! Figures: `cargo test --release --test realistic_10k -- --ignored --nocapture`.

use ifsmo_fmu::model::profiles::{realistic_10k, realistic_10k_plant};
use ifsmo_fmu::numeric::math::frames::wrap_pi;
use ifsmo_fmu::numeric::plant::inverter::blanking_fraction;
use ifsmo_fmu::numeric::{DriveParams, InverterParams, PlantParams, SensorParams};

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

/// The blanking error the switched inverter really makes, against the phase current: mean leg
/// voltage over a period minus duty·u_dc, binned by the period's mean true current. Figures.
#[test]
#[ignore = "figures"]
fn blanking_error_against_current() {
    for rpm in [150.0, 1000.0] {
        let p = realistic_10k();
        let (plant, inv, _) = realistic_10k_plant();
        let t_s = p.control.t_s;
        let n = (0.8 / t_s).round() as usize;
        let mut bins = [(0.0f64, 0usize, 0.0f64, 0.0f64); 41]; // -10 A .. +10 A in 0.5 A
        let (mut prev_duty, mut i0) = ([0.5; 3], [0.0; 3]);
        inverter_loop::run(
            p,
            plant,
            inv,
            SensorParams::default(),
            n,
            rpm / RPM,
            |t| if t > 0.4 { 2.0 } else { 0.0 },
            |k, out, sys| {
                let vs = sys.inverter.volt_seconds();
                let i1 = sys.i_true();
                if k > n / 2 {
                    let gain = inv.u_dc * t_s / (2.0 * p.motor.l_s);
                    let f = blanking_fraction(prev_duty, i0, 1e-3, gain);
                    for x in 0..3 {
                        let pred = -f[x] * inv.u_dc * inv.dead_time / t_s;
                        let err = vs[x] / t_s - prev_duty[x] * inv.u_dc;
                        let i = 0.5 * (i0[x] + i1[x]);
                        let b = ((i / 0.5).round() + 20.0).clamp(0.0, 40.0) as usize;
                        bins[b].0 += err;
                        bins[b].1 += 1;
                        bins[b].2 += (err - pred).powi(2);
                        bins[b].3 += (err + i0[x].signum() * 3.0).powi(2);
                    }
                }
                prev_duty = out.duty;
                i0 = i1;
            },
        );
        for (j, (s, c, e, e0)) in bins.iter().enumerate() {
            if *c > 0 {
                let c = *c as f64;
                eprintln!(
                    "{rpm} r/min: i = {:5.1} A: mean error {:6.2} V, rms vs ripple model {:5.2} V, vs sgn(i) {:5.2} V ({c})",
                    (j as f64 - 20.0) * 0.5,
                    s / c,
                    (e / c).sqrt(),
                    (e0 / c).sqrt()
                );
            }
        }
    }
}

/// Time history of a low-speed run (figures): phase, speeds, angle error every 20 ms.
#[test]
#[ignore = "figures"]
fn low_speed_history() {
    let env = |k: &str, d: f64| {
        std::env::var(k)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let (rpm, load) = (env("RPM", 150.0), env("LOAD", 2.0));
    let mut p = realistic_10k();
    p.control.dead_time_comp = env("COMP", 1.0) != 0.0;
    p.control.dead_time *= env("TOLD", 1.0);
    let (plant, inv, _) = realistic_10k_plant();
    let t_s = p.control.t_s;
    let n = (0.8 / t_s).round() as usize;
    inverter_loop::run(
        p,
        plant,
        inv,
        SensorParams::default(),
        n,
        rpm / RPM,
        |t| if t > 0.4 { load } else { 0.0 },
        |k, out, sys| {
            if k % 200 == 0 {
                eprintln!(
                    "t {:.3} {:?} n {:7.2} n^ {:7.2} err {:7.2} deg i_dq {:6.2} {:6.2} ref {:6.2} {:6.2}",
                    k as f64 * t_s,
                    out.startup_phase,
                    sys.plant.state().omega_m * RPM,
                    out.speed_est * RPM,
                    wrap_pi(out.theta_est - sys.plant.theta_e()).to_degrees(),
                    out.i_dq.d,
                    out.i_dq.q,
                    out.i_dq_ref.d,
                    out.i_dq_ref.q
                );
            }
        },
    );
}

/// What each imperfection adds to the 1000 r/min, 2 N·m speed fluctuation (figures): the
/// realistic-10k drive with the plant's pieces switched on one after the other; mean, max − min
/// of the speed and the largest angle error over the last 20 ms of 0.8 s.
#[test]
#[ignore = "figures"]
fn fluctuation_budget_at_1000_rpm() {
    let (plant, inv, sensor) = realistic_10k_plant();
    let mut untold = realistic_10k();
    untold.control.dead_time = 0.0;
    untold.control.dead_time_comp = false;
    let averaged = InverterParams {
        model: ifsmo_fmu::numeric::InverterModel::Averaged,
        dead_time: 0.0,
        ..inv
    };
    let pwm = InverterParams {
        dead_time: 0.0,
        ..inv
    };
    let adc = SensorParams {
        noise_rms: 0.0,
        ..sensor
    };
    let ideal = SensorParams::default();
    let cases = [
        ("averaged inverter, ideal sensors", untold, averaged, ideal),
        ("PWM", untold, pwm, ideal),
        ("PWM + compensated blanking", realistic_10k(), inv, ideal),
        ("+ 12-bit ADC", realistic_10k(), inv, adc),
        (
            "+ 1 LSB noise (realistic-10k)",
            realistic_10k(),
            inv,
            sensor,
        ),
    ];
    for (name, p, i, s) in cases {
        let t_s = p.control.t_s;
        let n = (0.8 / t_s).round() as usize;
        let w = (0.02 / t_s).round() as usize;
        let (mut sum, mut lo, mut hi, mut amax) = (0.0, f64::MAX, f64::MIN, 0.0f64);
        inverter_loop::run(
            p,
            plant,
            i,
            s,
            n,
            1000.0 / RPM,
            |t| if t > 0.4 { 2.0 } else { 0.0 },
            |k, out, sys| {
                if k >= n - w {
                    let v = sys.plant.state().omega_m * RPM;
                    sum += v;
                    lo = lo.min(v);
                    hi = hi.max(v);
                    amax = amax.max(
                        wrap_pi(out.theta_est - sys.plant.theta_e())
                            .abs()
                            .to_degrees(),
                    );
                }
            },
        );
        eprintln!(
            "{name}: mean {:.2} r/min, fluctuation {:.3} r/min, angle {:.3} deg",
            sum / w as f64,
            hi - lo,
            amax
        );
    }
}
