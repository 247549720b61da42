//! The low-speed I/f's pull-out check behind the real inverter (switched PWM, 1 % blanking
//! compensated, a 12-bit ADC over ±2·i_max with 2 LSB rms of noise and calibrated per-phase
//! offsets, nameplate and auto tuning): a rotor that follows the forced vector never trips it,
//! and a rated-torque step at 10 % of rated speed — more than a forced vector at i_max carries
//! from a small load angle — is noticed and the rotor taken back into a locked closed loop
//! instead of running away under the active load (docs/tuning.md §6).

use ifsmo_fmu::sim::holdmap::{run, setup};
use ifsmo_fmu::sim::holdmap_map::load_motors;
use ifsmo_fmu::sim::zoo::Motor;

fn motors() -> Vec<Motor> {
    let m = load_motors(std::path::Path::new("packaging/motors"), None).unwrap();
    assert_eq!(m.len(), 8);
    m
}

/// At 10 % of rated speed (in the low-speed I/f on every zoo motor behind this inverter) with
/// no load and with half the rated torque from 2.5 s: no supervision event at all. A false
/// pull-out would restart the drive through the catch.
#[test]
fn following_rotor_is_no_pull_out() {
    for m in &motors() {
        let s = setup(m, 2.0, true).unwrap();
        let t_rated = m.rated_torque;
        for load in [0.0, 0.5] {
            let r = run(
                &s,
                m,
                0.1 * m.n_rated_rpm(),
                3.0,
                |t| if t >= 2.5 { load * t_rated } else { 0.0 },
                &[(2.8, 3.0)],
                None,
            )
            .unwrap();
            println!("{} load {load}: {r:?}", m.name);
            assert_eq!(r.events, 0, "{} at load {load}: {r:?}", m.name);
        }
    }
}

/// A rated-torque step at 10 % of rated speed pulls the rotor out of the forced vector. On the
/// motors whose rotor stays below the bus speed while the catch runs with the gates off (the
/// anaheim, drone and hub motors; the paper's and the gimbal motor's rated torque accelerate
/// them to rated speed within 3.5 and 0.9 ms), the drive logs the pull-out, catches the rotor
/// and holds it in a locked closed loop: over the last 0.1 s the flag true and the estimate
/// within 2° of the true angle (before the check the rotor ran away with the forced vector
/// still applied, the estimate 180° off).
#[test]
fn rated_step_at_low_speed_is_caught() {
    for m in motors().iter().filter(|m| {
        ["anaheim-bly172s", "drone-dji2312-920kv", "hoverboard-hub"].contains(&m.name.as_str())
    }) {
        let s = setup(m, 2.0, true).unwrap();
        let t_rated = m.rated_torque;
        let r = run(
            &s,
            m,
            0.1 * m.n_rated_rpm(),
            3.0,
            |t| if t >= 2.5 { t_rated } else { 0.0 },
            &[(2.9, 3.0)],
            None,
        )
        .unwrap();
        println!("{}: {r:?}", m.name);
        assert!(r.events >= 1 && !r.stopped, "{}: {r:?}", m.name);
        let w = &r.windows[0];
        assert!(w.locked && w.angle_deg <= 2.0, "{}: {r:?}", m.name);
    }
}
