//! Cost per call of the IFSMO switching-function kernels (issue 7): std's `powf`/`tanh` against
//! `numeric::math::fastmath`, over small arrays of realistic inputs (|ĩ| ≈ 1e-3..1 A, y = π·s/Δ ≈
//! 1e-4..0.1), and one whole axis Γ(s(ĩ)) (eqs. 6, 7). Each row reports the time per call: an
//! iteration evaluates the whole array (independent calls, as the α and β axes are) and the
//! elapsed time is divided by its length.
//!
//! `cargo bench --bench fastmath -- fastmath`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use ifsmo_fmu::numeric::math::fastmath::{tanh, PowGamma};
use std::f64::consts::PI;
use std::time::{Duration, Instant};

const N: usize = 64;

/// Geometric spread a..b with alternating signs when `signed`.
fn inputs(a: f64, b: f64, signed: bool) -> [f64; N] {
    let mut x = [0.0; N];
    for (i, v) in x.iter_mut().enumerate() {
        // a permuted order so that nothing is monotone in the loop
        let j = (i * 37) % N;
        let t = (a.ln() + (b.ln() - a.ln()) * j as f64 / (N - 1) as f64).exp();
        *v = if signed && i % 2 == 1 { -t } else { t };
    }
    x
}

fn per_call<F: Fn(f64) -> f64>(
    c: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    xs: &[f64; N],
    f: F,
) {
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let mut out = [0.0; N];
            let t0 = Instant::now();
            for _ in 0..iters {
                let xs = black_box(xs);
                for (o, &x) in out.iter_mut().zip(xs.iter()) {
                    *o = f(x);
                }
                black_box(&mut out);
            }
            t0.elapsed() / N as u32
        })
    });
}

fn fastmath(c: &mut Criterion) {
    let (chi, gam, delta) = (2.0, 0.6, 50.0);
    let xs = inputs(1e-3, 1.0, false);
    let ys = inputs(1e-4, 0.1, true);
    let es = inputs(1e-3, 1.0, true);
    let pg = PowGamma::new(gam);
    let mut g = c.benchmark_group("fastmath");
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(2));
    per_call(&mut g, "pow_std", &xs, |x| x.powf(gam));
    per_call(&mut g, "pow_fast", &xs, |x| pg.pow(x));
    per_call(&mut g, "tanh_std", &ys, |y| y.tanh());
    per_call(&mut g, "tanh_fast", &ys, tanh);
    // one axis: Γ(s(ĩ)) with s = ĩ + χ|ĩ|^γ sgn ĩ, Γ = tanh(π s/Δ) inside |s| < Δ
    per_call(&mut g, "axis_std", &es, |e| {
        let s = e + chi * e.abs().powf(gam) * e.signum();
        if s.abs() >= delta {
            s.signum()
        } else {
            (PI * s / delta).tanh()
        }
    });
    per_call(&mut g, "axis_fast", &es, |e| {
        let s = e + chi * pg.pow(e.abs()) * e.signum();
        if s.abs() >= delta {
            s.signum()
        } else {
            tanh(PI * s / delta)
        }
    });
    g.finish();
}

criterion_group!(benches, fastmath);
criterion_main!(benches);
