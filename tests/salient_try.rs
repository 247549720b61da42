//! One-off look at a salient motor in closed loop (ignored): `SAL=file cargo test --release --test salient_try -- --ignored --nocapture`.
use ifsmo_fmu::numeric::math::frames::wrap_pi;
use ifsmo_fmu::numeric::{Drive, DriveInputs, InverterModel, InverterPlant, StartupPhase};
use ifsmo_fmu::sim::holdmap::setup_with;
use ifsmo_fmu::sim::zoo::Motor;

#[test]
#[ignore]
fn salient_try() {
    let name = std::env::var("SAL").unwrap_or("ipm-2k2-motulator".into());
    let m = Motor::load(std::path::Path::new(&format!(
        "packaging/motors-salient/{name}.json"
    )))
    .unwrap();
    for told in [true, false] {
        let mut s = setup_with(&m, 0.0, true, InverterModel::Averaged).unwrap();
        let t_s = s.drive.control.t_s;
        let mut extra = vec![];
        if !told {
            extra.push(("motor.L_d".to_string(), 0.0));
            extra.push(("motor.L_q".to_string(), 0.0));
            extra.push(("motor.L_s".to_string(), 0.5 * (m.plant.l_d + m.plant.l_q)));
        }
        if let Ok(v) = std::env::var("SAL_LQ") {
            let lq: f64 = v.parse().unwrap();
            s.plant.l_q = lq;
            extra.push(("motor.L_q".to_string(), lq));
        }
        if let Ok(v) = std::env::var("SAL_P") {
            for kv in v.split(',') {
                let (k, x) = kv.split_once('=').unwrap();
                extra.push((k.to_string(), x.parse().unwrap()));
            }
        }
        s.drive = m.drive_params(t_s, &extra).unwrap();
        s.inv.dead_time = 0.0;
        s.sensor.lsb = 0.0;
        s.sensor.offset_abc = [0.0; 3];
        let mut drive = Drive::new(s.drive).unwrap();
        {
            let q = drive.params();
            eprintln!(
                "speed kp {} ki {} current kp {} ki {} pll {:?} obs {:?} start {:?}",
                q.speed.kp, q.speed.ki, q.current.kp, q.current.ki, q.pll, q.observer, q.startup
            );
        }
        let mut sys = InverterPlant::new(s.plant, s.inv, s.sensor).unwrap();
        let rated = m.n_rated_rpm() * std::f64::consts::TAU / 60.0;
        let w = 0.5 * rated;
        let mut inp = DriveInputs {
            u_dc: s.inv.u_dc,
            speed_ref: w,
            ..Default::default()
        };
        let (mut u, mut pwm) = ([0.0; 3], false);
        let mut tq_prev = 0.0;
        let n = (4.0 / t_s) as usize;
        let (mut sum, mut cnt, mut amax, mut locked_all) = (0.0, 0, 0.0f64, true);
        let (mut sum2, mut cnt2, mut amax2, mut locked2) = (0.0, 0, 0.0f64, true);
        for k in 0..n {
            let t = k as f64 * t_s;
            inp.i_abc = sys.i_meas();
            let out = *drive.step(&inp).unwrap();
            sys.set_pwm_enable(pwm);
            let l0: f64 = std::env::var("SAL_L0")
                .map(|v| v.parse().unwrap())
                .unwrap_or(0.0);
            let load = if t > 2.5 {
                0.5 * m.rated_torque
            } else {
                l0 * m.rated_torque
            };
            sys.step(u, out.duty, load, t_s);
            (u, pwm) = (out.u_abc, out.pwm_enable);
            let sp = sys.plant.state().omega_m;
            let th = sys.plant.theta_e();
            let ip = sys.plant.state().i_ab;
            let (td, tq) = (
                ip.alpha * th.cos() + ip.beta * th.sin(),
                -ip.alpha * th.sin() + ip.beta * th.cos(),
            );
            let dl = m.plant.l_q - m.plant.l_d;
            let we = sp * 3.0;
            let e_true = we * (m.plant.psi_f - dl * td) + dl * (tq - tq_prev) / t_s;
            let e_comp = we * (m.plant.psi_f - dl * td);
            tq_prev = tq;
            let ae = wrap_pi(out.theta_est - sys.plant.theta_e()).abs();
            if (2.3..2.5).contains(&t) {
                sum += sp;
                cnt += 1;
                amax = amax.max(ae);
                locked_all &= out.observer_locked;
            }
            if (3.8..4.0).contains(&t) {
                sum2 += sp;
                cnt2 += 1;
                amax2 = amax2.max(ae);
                locked2 &= out.observer_locked;
            }
            let (t0, t1, dt): (f64, f64, f64) = std::env::var("SAL_T")
                .map(|v| {
                    let x: Vec<f64> = v.split(',').map(|y| y.parse().unwrap()).collect();
                    (x[0], x[1], x[2])
                })
                .unwrap_or((0.0, 4.0, 0.05));
            if k % ((dt / t_s).round() as usize).max(1) == 0 && (t0..t1).contains(&t) {
                let emf = out.e_ab_est.norm() / (m.plant.psi_f * out.omega_est.abs());
                let cs = (out.theta_est.cos(), out.theta_est.sin());
                let e_d = out.e_ab_est.alpha * cs.0 + out.e_ab_est.beta * cs.1;
                let e_q = -out.e_ab_est.alpha * cs.1 + out.e_ab_est.beta * cs.0;
                eprintln!("  T {t:.4} w {sp:.2} w_est {:.2} iq* {:.2} iq {:.2} id {:.2} e_dq {e_d:.2} {e_q:.1} E_ex {e_true:.1} w·psi_a {e_comp:.1}", out.omega_est / 3.0, out.i_dq_ref.q, out.i_dq.q, out.i_dq.d);
                eprintln!(
                    "  {t:.2} {:?} speed {:.1} ({:.0} %) err {:.1}° |e|/(psi w) {emf:.3} i_dq {:.2} {:.2} locked {}",
                    out.startup_phase, sp, 100.0 * sp / w, ae.to_degrees(), out.i_dq.d, out.i_dq.q, out.observer_locked
                );
            }
            let _ = StartupPhase::Catch;
            if let Some(e) = out.event {
                eprintln!(
                    "  {t:.4} event {:?} {:?} speed {:.1} locked {} e_q/psi·w? ",
                    e.kind, e.action, sp, out.observer_locked
                );
            }
        }
        eprintln!("{name} told L_d/L_q {told}: no load mean {:.2} % angle max {:.2}° locked {locked_all}; half load mean {:.2} % angle {:.2}° locked {locked2}",
            100.0 * (sum / cnt as f64 / w - 1.0), amax.to_degrees(), 100.0 * (sum2 / cnt2 as f64 / w - 1.0), amax2.to_degrees());
    }
}
