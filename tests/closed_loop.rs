//! Closed-loop targets of the drive with the reference plant (in process, `ifsmo_fmu::sim`),
//! paper profile, T_s = 1 µs, rotor at θ = 0. All metrics are computed on the plant's true speed
//! and angle. The targets are those of docs/tuning.md; where the design misses one, the target
//! is kept as an `#[ignore]`d test that states the measured figure and the reason, and a
//! regression bound (named as such) guards the measured value.
//!
//! Run the ignored ones with `cargo test --release --test closed_loop -- --ignored`.

use ifsmo_fmu::numeric::{Drive, DriveInputs, DriveParams, ObserverKind};
use ifsmo_fmu::sim::{self, Event, Metrics, Scenario, SegmentMetrics};
use proptest::prelude::*;

fn metrics(sc: &Scenario) -> Metrics {
    let tr = sim::run(sc).expect("valid parameters");
    let m = Metrics::compute(sc, &tr);
    assert!(m.finite, "{}: non-finite values", sc.name);
    m
}

fn named(name: &str, kind: ObserverKind) -> Scenario {
    Scenario::named(name, kind).expect("known scenario")
}

/// Steady-state targets of a speed step (S1/S2): fluctuation, estimate error, angle error, lock.
fn assert_steady(tag: &str, s: &SegmentMetrics) {
    assert!(
        s.fluctuation <= 0.15,
        "{tag}: steady fluctuation {} r/min > 0.15",
        s.fluctuation
    );
    assert!(
        s.max_speed_err_steady <= 0.55,
        "{tag}: steady max |n_est - n| {} r/min > 0.55",
        s.max_speed_err_steady
    );
    assert!(
        s.angle_err_max <= 0.01,
        "{tag}: steady angle error {} rad > 0.01",
        s.angle_err_max
    );
    assert_eq!(
        s.locked_fraction, 1.0,
        "{tag}: not locked in the steady window"
    );
}

fn conv_ms(s: &SegmentMetrics) -> f64 {
    s.convergence.expect("never settled in the 2 % band") * 1e3
}

#[test]
fn s1_steady_targets_ifsmo_and_fsmo() {
    for kind in [ObserverKind::Ifsmo, ObserverKind::Fsmo] {
        let m = metrics(&named("S1", kind));
        let s = m.first();
        assert_steady(&format!("S1 {kind:?}"), s);
        // Regression bound, not the target (the 5 ms target is missed, see the ignored test):
        // measured 8.95 ms (IFSMO) / 9.03 ms (FSMO) with the defaults.
        assert!(
            conv_ms(s) <= 10.0,
            "S1 {kind:?}: convergence {} ms",
            conv_ms(s)
        );
    }
}

#[test]
fn s2_steady_targets_ifsmo_and_fsmo() {
    for kind in [ObserverKind::Ifsmo, ObserverKind::Fsmo] {
        let m = metrics(&named("S2", kind));
        let s = m.first();
        assert_steady(&format!("S2 {kind:?}"), s);
        // Regression bound, not the 7 ms target: measured 9.8 ms (IFSMO) / 11.2 ms (FSMO).
        assert!(
            conv_ms(s) <= 12.5,
            "S2 {kind:?}: convergence {} ms",
            conv_ms(s)
        );
    }
}

/// Target: S1 into the 2 % band within 5 ms. Missed: 8.95 ms. The speed loop is P-dominated
/// (τ = J/(kp·K_t) = 2 ms with kp = 0.5, so 3.9·τ ≈ 7.8 ms even for an ideal first-order
/// response) and overshoots by ≈ 60 r/min; kp ≈ 0.8 reaches ≈ 6.8 ms (docs/tuning.md).
#[test]
#[ignore = "known miss: S1 converges in 8.95 ms with the Table 2 kp = 0.5 (docs/tuning.md)"]
fn s1_converges_within_5_ms() {
    let m = metrics(&named("S1", ObserverKind::Ifsmo));
    assert!(conv_ms(m.first()) <= 5.0, "{} ms", conv_ms(m.first()));
}

/// Target: S2 into the 2 % band within 7 ms. Missed: 9.8 ms, same reason as S1 (at 100 r/min the
/// band is only ±2 r/min and the P-loop's exponential tail dominates).
#[test]
#[ignore = "known miss: S2 converges in 9.8 ms with kp = 0.5 (docs/tuning.md)"]
fn s2_converges_within_7_ms() {
    let m = metrics(&named("S2", ObserverKind::Ifsmo));
    assert!(conv_ms(m.first()) <= 7.0, "{} ms", conv_ms(m.first()));
}

/// The paper's claim IFSMO ≥ FSMO, on the same runs: in the near-continuous case both reach the
/// same steady accuracy; the IFSMO (normalised, scheduled PLL) converges no slower at 100 r/min,
/// where the FSMO's fixed-gain PLL has a quarter of its design bandwidth squared.
#[test]
fn ifsmo_versus_fsmo_on_the_same_runs() {
    let i = metrics(&named("S2", ObserverKind::Ifsmo));
    let f = metrics(&named("S2", ObserverKind::Fsmo));
    assert!(conv_ms(i.first()) <= conv_ms(f.first()));
    for name in ["S1", "S3"] {
        let i = metrics(&named(name, ObserverKind::Ifsmo));
        let f = metrics(&named(name, ObserverKind::Fsmo));
        for (a, b) in i.segments.iter().zip(&f.segments) {
            // same steady angle accuracy within 10 % (both are at the ω·T_s/2 sampling offset)
            assert!(
                (a.angle_err_max - b.angle_err_max).abs() <= 0.1 * b.angle_err_max,
                "{name}: IFSMO {} vs FSMO {} rad",
                a.angle_err_max,
                b.angle_err_max
            );
        }
    }
}

#[test]
fn s3_load_step_recovers_within_50_ms_and_stays_locked() {
    for kind in [ObserverKind::Ifsmo, ObserverKind::Fsmo] {
        let m = metrics(&named("S3", kind));
        let load = m.last();
        assert!(matches!(load.event, Event::Load(_)));
        let rec = conv_ms(load);
        assert!(rec <= 50.0, "S3 {kind:?}: recovery {rec} ms");
        for s in &m.segments {
            assert_eq!(s.locked_fraction, 1.0, "S3 {kind:?}: lock lost");
        }
        assert!(load.max_drop > 0.0 && load.max_drop < 100.0);
    }
}

fn reversal(from: f64, to: f64, kind: ObserverKind) -> Scenario {
    let mut sc = named("S1", kind);
    sc.name = format!("reversal {from} -> {to}");
    sc.duration = 0.2;
    sc.events = vec![(0.0, Event::Speed(from)), (0.1, Event::Speed(to))];
    sc
}

/// S5 and its mirror image: starts in both directions and reversals through zero speed both
/// ways; both end locked, in the 2 % band, with a small steady angle error.
#[test]
fn reversal_both_directions() {
    for kind in [ObserverKind::Ifsmo, ObserverKind::Fsmo] {
        for (from, to) in [(500.0, -500.0), (-500.0, 500.0)] {
            let sc = reversal(from, to, kind);
            let m = metrics(&sc);
            for s in &m.segments {
                let tag = format!("{} {kind:?} segment n* = {}", sc.name, s.n_ref);
                assert!(s.convergence.is_some(), "{tag}: not in the 2 % band");
                assert_eq!(s.locked_fraction, 1.0, "{tag}: not locked");
                assert!(s.angle_err_max <= 0.02, "{tag}: angle {}", s.angle_err_max);
                assert!(s.steady_offset.abs() <= 0.02 * 500.0, "{tag}");
            }
        }
    }
}

/// S6a–d: the controller's R_s, L_s ±30 %, ψ_f ±10 %: locked, speed within 2 %.
#[test]
fn parameter_mismatch_stays_locked_within_2_percent() {
    for name in ["S6a", "S6b", "S6c", "S6d"] {
        let m = metrics(&named(name, ObserverKind::Ifsmo));
        for s in &m.segments {
            assert!(s.convergence.is_some(), "{name}: not in the 2 % band");
            assert_eq!(s.locked_fraction, 1.0, "{name}: not locked");
            assert!(s.steady_offset.abs() <= 0.02 * s.n_ref.abs(), "{name}");
        }
    }
}

/// digital-10k (T_s = 100 µs): S1/S2-like steps run stably and lock (IFSMO).
#[test]
fn digital_10k_steps_are_stable() {
    for name in ["S7a", "S7b"] {
        let m = metrics(&named(name, ObserverKind::Ifsmo));
        let s = m.first();
        assert!(s.convergence.is_some(), "{name}: not in the 2 % band");
        assert_eq!(s.locked_fraction, 1.0, "{name}: not locked");
        // pll.midpoint removes the ω·T_s/2 = 0.021 rad offset (measured 0.00084 / 0.00145 rad);
        // the S7 targets (≤ 0.2° / ≤ 0.5°) are asserted in tests/startup.rs
        assert!(s.angle_err_max <= 0.01, "{name}: angle {}", s.angle_err_max);
    }
}

#[derive(Clone, Debug)]
struct Sample {
    i_abc: [f64; 3],
    u_dc: f64,
    speed_ref: f64,
    enable: bool,
}

fn sample() -> impl Strategy<Value = Sample> {
    (
        prop::array::uniform3(-300.0f64..300.0),
        0.0f64..800.0,
        -400.0f64..400.0,
        prop::bool::weighted(0.95),
    )
        .prop_map(|(i_abc, u_dc, speed_ref, enable)| Sample {
            i_abc,
            u_dc,
            speed_ref,
            enable,
        })
}

fn inputs(s: &Sample) -> DriveInputs {
    DriveInputs {
        i_abc: s.i_abc,
        u_dc: s.u_dc,
        speed_ref: s.speed_ref,
        enable: s.enable,
    }
}

fn profile(k: u8) -> DriveParams {
    let mut p = match k % 2 {
        0 => DriveParams::default(),
        _ => DriveParams::digital_10k(),
    };
    p.observer.kind = match (k / 2) % 3 {
        0 => ObserverKind::Ifsmo,
        1 => ObserverKind::Fsmo,
        _ => ObserverKind::SmoLpf,
    };
    p
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Arbitrary finite inputs within physical bounds (any sequence, not a consistent motor)
    /// never make an output NaN or infinite, whatever the profile and observer.
    #[test]
    fn finite_inputs_give_finite_outputs(
        k in 0u8..6,
        seq in prop::collection::vec(sample(), 1..400),
    ) {
        let mut d = Drive::new(profile(k)).unwrap();
        for s in &seq {
            let o = *d.step(&inputs(s)).unwrap();
            let vals = [
                o.u_abc[0], o.u_abc[1], o.u_abc[2], o.u_ab.alpha, o.u_ab.beta,
                o.duty[0], o.duty[1], o.duty[2], o.theta_est, o.omega_est, o.speed_est,
                o.e_ab_est.alpha, o.e_ab_est.beta, o.i_dq.d, o.i_dq.q, o.i_dq_ref.d, o.i_dq_ref.q,
            ];
            prop_assert!(vals.iter().all(|v| v.is_finite()), "{:?}", o);
            prop_assert!(o.duty.iter().all(|x| (0.0..=1.0).contains(x)));
            prop_assert!((0.0..core::f64::consts::TAU).contains(&o.theta_est));
        }
    }

    /// A NaN or infinite input is rejected with its name and leaves the state as it was.
    #[test]
    fn non_finite_inputs_are_rejected_without_changing_state(
        k in 0u8..6,
        seq in prop::collection::vec(sample(), 0..200),
        which in 0usize..5,
        bad in prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY]),
        last in sample(),
    ) {
        let mut d = Drive::new(profile(k)).unwrap();
        for s in &seq {
            d.step(&inputs(s)).unwrap();
        }
        let before = *d.state();
        let mut inp = inputs(&last);
        let name = match which {
            0 => { inp.i_abc[0] = bad; "i_a" }
            1 => { inp.i_abc[1] = bad; "i_b" }
            2 => { inp.i_abc[2] = bad; "i_c" }
            3 => { inp.u_dc = bad; "u_dc" }
            _ => { inp.speed_ref = bad; "speed_ref" }
        };
        let e = d.step(&inp).unwrap_err();
        prop_assert_eq!(e.name, name);
        prop_assert_eq!(*d.state(), before);
    }
}

/// Issue 7: the fast kernels (table-driven |ĩ|^γ, series tanh/asin, cos/sin of θ̂ by rotation,
/// shared small-angle series) against the libm reference kernels (`Kernels::Libm`) on the same
/// closed loops. Tolerances: every metric of the core issue within 1e-6 of its unit (r/min, rad,
/// ms; the report prints 1e-3 r/min, 1e-5 rad, 0.01 ms), and the whole speed and angle traces,
/// start transients included, within 0.01 r/min and 1e-5 rad. Measured: metrics within 1.4e-7,
/// traces within 1.5e-3 r/min and 3.7e-7 rad (the differences of rounding, 1e-16, grow in the
/// start transient, where the estimate is most sensitive, and shrink again once locked).
#[test]
fn fast_kernels_match_the_libm_reference() {
    use ifsmo_fmu::numeric::Kernels;
    let cases = [
        ("S1", ObserverKind::Ifsmo),
        ("S2", ObserverKind::Ifsmo),
        ("S3", ObserverKind::Ifsmo),
        ("S5", ObserverKind::Ifsmo),
        ("S1", ObserverKind::Fsmo),
        ("S7a", ObserverKind::Ifsmo),
        ("S10", ObserverKind::Ifsmo),
    ];
    for (name, kind) in cases {
        let fast = named(name, kind);
        let mut reference = fast.clone();
        reference.drive.control.kernels = Kernels::Libm;
        assert_eq!(fast.drive.control.kernels, Kernels::Fast);
        let (tf, tr) = (sim::run(&fast).unwrap(), sim::run(&reference).unwrap());
        assert_eq!(
            tf.t.len(),
            tr.t.len(),
            "{name} {kind:?}: runs of different length"
        );
        let max_diff = |a: &[f64], b: &[f64], wrap: bool| {
            a.iter()
                .zip(b)
                .map(|(x, y)| {
                    let d = x - y;
                    if wrap {
                        ifsmo_fmu::numeric::math::frames::wrap_pi(d).abs()
                    } else {
                        d.abs()
                    }
                })
                .fold(0.0f64, f64::max)
        };
        let dn = max_diff(&tf.n, &tr.n, false);
        let dn_est = max_diff(&tf.n_est, &tr.n_est, false);
        let dth = max_diff(&tf.theta_est, &tr.theta_est, true);
        println!(
            "{name} {kind:?}: |Δn| {dn:.2e} r/min, |Δn̂| {dn_est:.2e} r/min, |Δθ̂| {dth:.2e} rad"
        );
        assert!(
            dn <= 0.01 && dn_est <= 0.01,
            "{name} {kind:?}: speed traces differ by {dn:e} / {dn_est:e} r/min"
        );
        assert!(
            dth <= 1e-5,
            "{name} {kind:?}: angle traces differ by {dth:e} rad"
        );
        // the switch must change something (else this test compares a run with itself)
        assert!(
            dn_est > 0.0 || dth > 0.0,
            "{name} {kind:?}: Kernels::Libm changed nothing"
        );
        let (mf, mr) = (
            Metrics::compute(&fast, &tf),
            Metrics::compute(&reference, &tr),
        );
        assert_eq!(mf.segments.len(), mr.segments.len());
        for (a, b) in mf.segments.iter().zip(&mr.segments) {
            let pairs = [
                (a.fluctuation, b.fluctuation),
                (a.max_speed_err_transient, b.max_speed_err_transient),
                (a.max_speed_err_steady, b.max_speed_err_steady),
                (a.angle_err_max, b.angle_err_max),
                (a.max_drop, b.max_drop),
                (
                    a.convergence.unwrap_or(-1.0) * 1e3,
                    b.convergence.unwrap_or(-1.0) * 1e3,
                ),
                (a.locked_fraction, b.locked_fraction),
            ];
            for (x, y) in pairs {
                assert!(
                    (x - y).abs() <= 1e-6,
                    "{name} {kind:?} segment at {} s: {x} (fast) vs {y} (libm)",
                    a.t_start
                );
            }
        }
    }
}
