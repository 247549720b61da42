//! The serialised drive state in every sample of identification runs (each motor through all
//! stages; failures at the first pulse, in the resistance test and in the spin): it reads back
//! to the same identification state and writes the same bytes again. Each run prints
//! `identbytes NAME HASH STAGES`, an FNV-1a hash of every sample's bytes, for comparing the
//! state format of two versions of the code (`-- --nocapture`).
use ifsmo_fmu::numeric::math::frames::AlphaBeta;
use ifsmo_fmu::numeric::{Drive, DriveInputs, Plant, PlantParams};
use ifsmo_fmu::sim::zoo::Motor;

fn motor(name: &str) -> Motor {
    Motor::load(std::path::Path::new(&format!(
        "packaging/motors/{name}.json"
    )))
    .unwrap()
}

struct Fnv(u64);
impl Fnv {
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

fn run(
    name: &str,
    tweak: &dyn Fn(&mut ifsmo_fmu::numeric::DriveParams, &mut PlantParams),
    u_dc: Option<f64>,
    w_ref: f64,
    dur: f64,
    theta0: f64,
) {
    let m = motor(name);
    let t_s = 100e-6;
    let mut p = m.identify_params(t_s, &[]).unwrap();
    let mut pl = PlantParams {
        h_int: t_s / 10.0,
        theta0,
        ..m.plant
    };
    tweak(&mut p, &mut pl);
    let u_dc = u_dc.unwrap_or(m.u_dc);
    let mut drive = Drive::new(p).unwrap();
    let mut plant = Plant::new(pl).unwrap();
    let mut u = AlphaBeta::ZERO;
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    let mut stages = Vec::new();
    for _ in 0..(dur / t_s) as usize {
        let inp = DriveInputs {
            i_abc: plant.i_abc(),
            u_dc,
            speed_ref: w_ref,
            enable: true,
        };
        let out = *drive.step(&inp).unwrap();
        plant.step_ab(u, 0.0, t_s);
        u = out.u_ab;
        let mut buf = Vec::new();
        drive.state().save(&mut buf);
        h.bytes(&buf);
        let st = drive.state().ident.stage;
        if stages.last() != Some(&st) {
            stages.push(st);
        }
        let back = ifsmo_fmu::numeric::DriveState::load(
            &mut ifsmo_fmu::model::state_io::Reader::new(&buf),
        )
        .unwrap();
        assert_eq!(back.ident, drive.state().ident);
        let mut again = Vec::new();
        back.save(&mut again);
        assert_eq!(again, buf);
    }
    println!("identbytes {name} {:016x} {:?}", h.0, stages);
}

#[test]
fn ident_state_bytes() {
    let none = |_: &mut ifsmo_fmu::numeric::DriveParams, _: &mut PlantParams| {};
    for name in ["paper", "industrial-2k2", "drone-dji2312-920kv", "bldc-24v"] {
        run(
            name,
            &none,
            None,
            0.5 * motor(name).drive_params(100e-6, &[]).unwrap().motor.n_rated,
            3.5,
            2.0,
        );
    }
    // failures: current limit at the first step, EMF too small, a rotor from 180 deg (paper: over-current)
    run(
        "paper",
        &|p, pl| {
            p.motor.i_rated = 0.01;
            pl.l_s = 1e-6;
            pl.r_s = 1e-3;
            pl.h_int = 1e-6;
        },
        Some(300.0),
        50.0,
        0.5,
        0.0,
    );
    run(
        "servo-400w-estun",
        &|_, pl| {
            pl.psi_f = 1e-7;
            pl.h_int = 10e-6;
        },
        None,
        100.0,
        3.0,
        0.0,
    );
    run("paper", &none, None, 50.0, 2.0, 3.0);
    run(
        "industrial-2k2",
        &|_, pl| {
            pl.j *= 40.0;
        },
        None,
        50.0,
        3.0,
        1.0,
    );
    run(
        "paper",
        &|_, pl| {
            pl.r_s *= 30.0;
        },
        Some(40.0),
        50.0,
        1.0,
        1.0,
    );
    run(
        "paper",
        &|_, pl| {
            pl.r_s *= 10.0;
        },
        Some(60.0),
        50.0,
        1.0,
        1.0,
    );
}
