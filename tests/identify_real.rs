//! Self-commissioning behind the real inverter: switched PWM (and the textbook model of its
//! blanking error), blanking of 1 % of the carrier period, compensated (told, or identified), a
//! 12-bit ADC over ±2·i_max with 2 LSB rms of noise and per-phase offsets (calibrated), from
//! p, i_rated and n_rated only; the identified values against the plant's
//! (`ifsmo_fmu::sim::holdmap::commission`). docs/commissioning.md has the tables.

use ifsmo_fmu::numeric::InverterModel;
use ifsmo_fmu::sim::holdmap::{commission, held, run, setup_with, Commissioning, Setup};
use ifsmo_fmu::sim::holdmap_map::load_motors;
use ifsmo_fmu::sim::zoo::Motor;

fn motors() -> Vec<Motor> {
    let m = load_motors(std::path::Path::new("packaging/motors"), None).unwrap();
    assert_eq!(m.len(), 8);
    m
}

/// Whether the drive with the motor's datasheet values (the hold map's run) holds half the
/// rated speed without load behind the inverter of `s`, judged over the same window as the run
/// after identification (the last 0.2 s of 4 s): where it does, the identified drive must too.
fn datasheet_holds(s: &Setup, m: &Motor) -> bool {
    let r = run(
        s,
        m,
        0.5 * m.n_rated_rpm(),
        4.0,
        |_| 0.0,
        &[(3.8, 4.0)],
        None,
    )
    .unwrap();
    if std::env::var("IDSHOW").is_ok() {
        println!("datasheet {}: {:?}", m.name, r.windows[0]);
    }
    held(&r.windows[0], 0.5)
}

/// Commission every zoo motor on both inverter models at 2 LSB (all but the paper motor on the
/// textbook model: the miss, docs/commissioning.md), the blanking time told or not; the
/// failure-free completion within the bounds is checked, then `judge(motor, model, setup,
/// commissioning)`.
fn each_commissioning(
    blanking_known: bool,
    mut judge: impl FnMut(&Motor, InverterModel, &Setup, &Commissioning),
) {
    for model in [InverterModel::Switched, InverterModel::Textbook] {
        for m in &motors() {
            if model == InverterModel::Textbook && m.name == "paper" {
                continue;
            }
            let s = setup_with(m, 2.0, true, model).unwrap();
            let c = commission(&s, m, 4.0, blanking_known).unwrap();
            let e = c.errors_pct(&s.plant);
            let what = format!(
                "{} on {model:?}: R_s, L_d, L_q, psi_f, J {e:+.2?} %, {c:?}",
                m.name
            );
            println!("{what}");
            assert!(c.failure.is_none(), "{what}");
            assert!(c.within_bounds(&s.plant), "{what}");
            judge(m, model, &s, &c);
        }
    }
}

/// The blanking time told (`control.dead_time`): every zoo motor (24 V to 540 V, 18 µH to
/// 36 mH, rated acceleration times from 0.9 ms to 0.3 s) on the switched inverter, all but the
/// paper motor on the textbook model: R_s and L_s within 5 %, ψ_f within 3 %, J within 25 %,
/// done within 3 s; then, at half the rated speed without load, held as the hold map judges it
/// (locked, mean within 1 %, fluctuation within 1 % of the rated speed, angle within 2°)
/// wherever the drive with the datasheet values holds it on the same inverter. The paper motor
/// on the textbook model is the miss (docs/commissioning.md).
#[test]
fn commissions_behind_a_real_inverter() {
    let mut compared = [0, 0];
    each_commissioning(true, |m, model, s, c| {
        if datasheet_holds(s, m) {
            compared[(model == InverterModel::Textbook) as usize] += 1;
            assert!(held(&c.then, 0.5), "{} on {model:?}: {c:?}", m.name);
        }
    });
    // (the datasheet drive holds that point on six motors behind the switched inverter and on
    // two behind the textbook model: docs/holdmap.md)
    assert!(
        compared[0] >= 5,
        "switched: {} motors compared",
        compared[0]
    );
    assert!(
        compared[1] >= 1,
        "textbook: {} motors compared",
        compared[1]
    );
}

/// The blanking time not told (`control.dead_time = 0`, its compensation on): identified from
/// the resistance test's error voltage within 5 % on every zoo motor on the switched inverter
/// and all but the paper motor on the textbook model (as above), every other value within its
/// bounds, and the drive then holds half the rated speed wherever the drive with the datasheet
/// values and the blanking time told holds it (with the angle error within 3° rather than 2°).
#[test]
fn identifies_the_blanking_time_behind_a_real_inverter() {
    each_commissioning(false, |m, model, s, c| {
        let t_d = c.identified.dead_time / s.inv.dead_time - 1.0;
        let what = format!(
            "{} on {model:?}: blanking {:+.2} %, {c:?}",
            m.name,
            100.0 * t_d
        );
        println!("{what}");
        assert!(t_d.abs() < 0.05, "{what}");
        if datasheet_holds(s, m) {
            // the speed held as the hold map judges it, the angle within 3° (the 2.2 kW
            // machine sits at 1.4–2.0° with its datasheet values or identified ones, across
            // runs that differ only in timing)
            let w = &c.then;
            assert!(w.locked && w.mean_err_pct.abs() <= 1.0, "{what}");
            assert!(w.fluct_pct <= 1.0 && w.angle_deg <= 3.0, "{what}");
        }
    });
}

/// The tables of docs/commissioning.md: every zoo motor, `IDN` LSB rms of noise (2), on the
/// inverter `IDINV` (`switched` or `textbook`); `IDDT=1`: the blanking time identified.
#[test]
#[ignore]
fn commissioning_map() {
    let noise: f64 = std::env::var("IDN")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2.0);
    let model = match std::env::var("IDINV").as_deref() {
        Ok("textbook") => InverterModel::Textbook,
        _ => InverterModel::Switched,
    };
    let known = std::env::var("IDDT").is_err();
    let only = std::env::var("IDM").ok();
    let motors = load_motors(std::path::Path::new("packaging/motors"), only.as_deref()).unwrap();
    let bl = if known { "" } else { " blanking |" };
    println!(
        "| motor |{bl} R_s | L_d | L_q | ψ_f | J | done | then: held, mean, fluctuation, angle |"
    );
    println!(
        "|---|{}---|---|---|---|---|---|---|",
        if known { "" } else { "---|" }
    );
    for m in motors {
        let s = setup_with(&m, noise, true, model).unwrap();
        let c = commission(&s, &m, 4.0, known).unwrap();
        let e = c.errors_pct(&s.plant);
        let done = match (c.done_at, &c.failure) {
            (Some(t), _) => format!("{t:.2} s"),
            (None, Some(f)) => format!("stops: \"{f}\""),
            (None, None) => "not done".into(),
        };
        let j = if c.identified.j > 0.0 {
            format!("{:+.1} %", e[4])
        } else {
            "–".into()
        };
        let t_d = if known {
            String::new()
        } else {
            format!(
                " {:+.1} % |",
                100.0 * (c.identified.dead_time / s.inv.dead_time - 1.0)
            )
        };
        let w = &c.then;
        println!(
            "| {} |{t_d} {:+.2} % | {:+.2} % | {:+.2} % | {:+.2} % | {j} | {done} | {}, {:+.2} %, {:.2} %, {:.2}° |",
            m.name,
            e[0],
            e[1],
            e[2],
            e[3],
            if held(w, 0.5) { "yes" } else { "no" },
            w.mean_err_pct,
            w.fluct_pct,
            w.angle_deg
        );
    }
}
