//! Self-commissioning on every zoo motor: the nameplate limited to p, i_rated and n_rated
//! (R_s, L_s, psi_f left at the defaults, J = 0), startup.mode = identify, 3 s to 50 % of n_rated;
//! prints each stage's log line and the identified values against the plant's.
//!
//! `cargo run --release --example identify_zoo -- [T_s] [motor name part]`
use ifsmo_fmu::numeric::control::ident::IdStage;
use ifsmo_fmu::numeric::{Drive, DriveInputs, Plant, PlantParams};
use ifsmo_fmu::sim::zoo::Motor;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let t_s: f64 = args.first().map_or(100e-6, |s| s.parse().unwrap());
    let only = args.get(1).cloned();
    for m in Motor::load_dir(std::path::Path::new("packaging/motors")).unwrap() {
        if only.as_ref().is_some_and(|o| !m.name.contains(o.as_str())) {
            continue;
        }
        let truth = m.drive_params(t_s, &[]).unwrap().motor;
        let p = m.identify_params(t_s, &[]).unwrap();
        let mut d = Drive::new(p).unwrap();
        let mut plant = Plant::new(PlantParams {
            h_int: t_s / 10.0,
            theta0: std::env::var("THETA0")
                .ok()
                .map_or(1.0, |v| v.parse::<f64>().unwrap().to_radians()),
            ..m.plant
        })
        .unwrap();
        let n = (3.0 / t_s) as usize;
        let mut u = ifsmo_fmu::numeric::math::frames::AlphaBeta::ZERO;
        let w_ref = 0.5 * truth.n_rated;
        println!("== {} (T_s {t_s:e})", m.name);
        let mut done_at = None;
        let noise: f64 = std::env::var("NOISE")
            .ok()
            .map_or(0.0, |v| v.parse().unwrap());
        let mut rng = ifsmo_fmu::numeric::Rng::seeded(1);
        for k in 0..n {
            let mut i_abc = plant.i_abc();
            for x in &mut i_abc {
                *x += noise * rng.normal_pair().0;
            }
            let inp = DriveInputs {
                i_abc,
                u_dc: m.u_dc,
                speed_ref: w_ref,
                enable: true,
            };
            let out = *d.step(&inp).unwrap();
            if let Some(e) = d.id_event() {
                println!("  {:8.4} s  {e}", k as f64 * t_s);
            }
            if let Some(e) = out.event {
                println!("  {:8.4} s  EVENT {e}", k as f64 * t_s);
            }
            plant.step_ab(u, 0.0, t_s);
            u = out.u_ab;
            if done_at.is_none() && d.state().ident.stage == IdStage::Done {
                done_at = Some(k as f64 * t_s);
            }
            if d.state().ident.stage == IdStage::Failed {
                break;
            }
        }
        let r = d.identified();
        let pct = |a: f64, b: f64| 100.0 * (a - b) / b;
        println!(
            "  R {:+.2}%  L {:+.2}% (Ld {:+.2} Lq {:+.2})  psi {:+.2}%  J {:+.1}%  done {:?}  stage {:?}; final speed {:.1} of {:.1} r/min",
            pct(r.r_s, truth.r_s),
            pct(r.l_s(), truth.l_s),
            pct(r.l_d, truth.l_s),
            pct(r.l_q, truth.l_s),
            pct(r.psi_f, truth.psi_f),
            pct(r.j, m.plant.j),
            done_at,
            d.state().ident.stage,
            plant.state().omega_m * 9.549,
            w_ref * 9.549
        );
    }
}
