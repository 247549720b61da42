//! The IFSMO's switching function: the boundary layer of eq. (6) on the power-law sliding
//! surface of eq. (7), prepared once per parameter set and evaluated per sample from the
//! general kernels of [`crate::numeric::math::fastmath`].

use crate::numeric::math::fastmath::*;
use std::hint::black_box;

/// Sub-intervals of the mantissa [1, 2) in [`BoundaryLayer`] (top 3 fraction bits).
const BL_SUB: usize = 8;
/// Coefficients of each sub-interval's polynomial (degree 7).
const BL_NC: usize = 8;
/// Binades [`BoundaryLayer`] tabulates 2^(γ·E) for, ending with the one of the saturation point.
const BL_BINADES: usize = 24;

/// The IFSMO's switching function of one current error, prepared once per parameter set:
///
/// ```text
/// Γ(ĩ) = sgn(ĩ)·G(|ĩ|),  G(a) = 1 for a ≥ a_sat,  tanh(π·(a + χ·a^γ)/Δ) below,
/// ```
///
/// the boundary layer of eq. (6) applied to the power-law surface of eq. (7) (s is odd and
/// monotone in ĩ, so |s| ≥ Δ ⇔ |ĩ| ≥ a_sat, the root of a + χ·a^γ = Δ, found once by bisection on
/// the doubles with the libm formula: the saturation decision is the reference's, bit for bit).
///
/// Below a_sat, with a = 2^E·m, m ∈ [1, 2): a^γ = 2^(γE)·m^γ, 2^(γE)·πχ/Δ from a table of the
/// 24 binades below a_sat's (included), and m^γ from a polynomial of degree 7 in
/// t ∈ [−1, 1) on each of 8 sub-intervals of [1, 2) (Chebyshev interpolation of `powf`, so
/// near-minimax; t is built exactly from the remaining 49 mantissa bits). Then y = π·a/Δ +
/// πχ·a^γ/Δ and tanh(y) by its series when y < 0.02 (the sliding manifold), [`tanh`] otherwise.
/// Errors below 2^-(E_sat − 23) (about a_sat·10^-7, rare single samples near ĩ = 0), zero and NaN
/// take the reference path (`powf`, `tanh`).
///
/// Measured largest relative error against the libm reference (tests below, several χ, γ, Δ):
/// 1.9e-14 (γ = 0.3; 1.3e-14 at the paper's γ = 0.6, the truncation of the degree-7 fit), asserted:
/// 2.5e-14. About 50 instructions per axis, no call, no division.
/// Size: 91 f64 (728 bytes), `Copy`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundaryLayer {
    /// |ĩ| at and above which G = 1 (A).
    a_sat: f64,
    /// π/Δ (1/A).
    c_lin: f64,
    /// Bits of 2^E_lo, the bottom of the tabulated binades.
    lo_bits: u64,
    chi: f64,
    gamma: f64,
    delta: f64,
    /// 2^(γ·E)·πχ/Δ for E = E_lo … E_lo + BL_BINADES − 1.
    scale: [f64; BL_BINADES],
    /// m^γ on sub-interval j: Σ_k poly[j][k]·t^k, m = 1 + (j + (t + 1)/2)/8.
    poly: [[f64; BL_NC]; BL_SUB],
}

impl BoundaryLayer {
    /// Prepare Γ for the surface s = ĩ + χ·|ĩ|^γ·sgn(ĩ) (χ ≥ 0, γ ∈ (0, 1]) and the layer
    /// Δ > 0 (A). About 1400 libm calls: at parameter time, not per sample.
    pub fn new(chi: f64, gamma: f64, delta: f64) -> Self {
        let s_ref = |a: f64| a + chi * a.powf(gamma);
        // smallest double a ≥ 0 with s(a) ≥ Δ: s is monotone, s(Δ) ≥ Δ
        let (mut lo, mut hi) = (0u64, delta.to_bits());
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if s_ref(f64::from_bits(mid)) >= delta {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let a_sat = f64::from_bits(hi);
        // the binade of a_sat and the ones below it (kept within the normal range)
        let e_sat = ((a_sat.to_bits() >> 52) as i64 - 1023).clamp(-1000, 1000);
        let e_lo = e_sat - (BL_BINADES as i64 - 1);
        let c_pow = PI_F * chi / delta;
        let mut scale = [0.0; BL_BINADES];
        for (i, s) in scale.iter_mut().enumerate() {
            // black_box: keep powf of an exact power of two (see PowGamma::new)
            let two_e = black_box(f64::powi(2.0, (e_lo + i as i64) as i32));
            *s = two_e.powf(gamma) * c_pow;
        }
        let mut poly = [[0.0; BL_NC]; BL_SUB];
        for (j, p) in poly.iter_mut().enumerate() {
            *p =
                chebyshev_fit(|t| (1.0 + (j as f64 + 0.5 * (t + 1.0)) / BL_SUB as f64).powf(gamma));
        }
        Self {
            a_sat,
            c_lin: PI_F / delta,
            lo_bits: ((e_lo + 1023) as u64) << 52,
            chi,
            gamma,
            delta,
            scale,
            poly,
        }
    }

    /// |ĩ| at and above which the switching function is saturated (A).
    pub fn a_sat(&self) -> f64 {
        self.a_sat
    }

    /// Γ(ĩ) (1).
    #[inline(always)]
    pub fn eval(&self, i_err: f64) -> f64 {
        let a = i_err.abs();
        if a >= self.a_sat {
            return 1.0f64.copysign(i_err);
        }
        let bits = a.to_bits();
        let u = bits.wrapping_sub(self.lo_bits);
        let e = (u >> 52) as usize;
        if e >= BL_BINADES {
            return self.reference(i_err);
        }
        let p = &self.poly[((bits >> 49) & 7) as usize];
        let f = f64::from_bits(((bits << 3) & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
        let t = 2.0 * f - 3.0; // exact
        let mut m_g = p[BL_NC - 1];
        for &c in p[..BL_NC - 1].iter().rev() {
            m_g = m_g * t + c;
        }
        let y = self.c_lin * a + self.scale[e] * m_g;
        let g = if y < 0.02 {
            // tanh's odd series to y⁹ (as in `tanh`)
            let z = y * y;
            y + y * z * (-1.0 / 3.0 + z * (2.0 / 15.0 + z * (-17.0 / 315.0 + z * (62.0 / 2835.0))))
        } else {
            tanh_off_manifold(y)
        };
        g.copysign(i_err)
    }

    /// Γ of both axes' errors at once: the same values as [`eval`](Self::eval) each, with the two
    /// lanes' arithmetic side by side (paired as SIMD by the compiler where the target has it).
    #[inline(always)]
    pub fn eval2(&self, e: [f64; 2]) -> [f64; 2] {
        let a = e.map(f64::abs);
        let bits = a.map(f64::to_bits);
        let ex = bits.map(|b| (b.wrapping_sub(self.lo_bits) >> 52) as usize);
        if !(a[0] < self.a_sat && a[1] < self.a_sat && ex[0] < BL_BINADES && ex[1] < BL_BINADES) {
            // saturated, tiny, zero or NaN on either axis
            return self.eval_each(e);
        }
        let p = bits.map(|b| &self.poly[((b >> 49) & 7) as usize]);
        let t = bits.map(|b| {
            2.0 * f64::from_bits(((b << 3) & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000) - 3.0
        });
        let mut m_g = [p[0][BL_NC - 1], p[1][BL_NC - 1]];
        for k in (0..BL_NC - 1).rev() {
            m_g = [m_g[0] * t[0] + p[0][k], m_g[1] * t[1] + p[1][k]];
        }
        let y = [
            self.c_lin * a[0] + self.scale[ex[0]] * m_g[0],
            self.c_lin * a[1] + self.scale[ex[1]] * m_g[1],
        ];
        let series = |y: f64| {
            let z = y * y;
            y + y * z * (-1.0 / 3.0 + z * (2.0 / 15.0 + z * (-17.0 / 315.0 + z * (62.0 / 2835.0))))
        };
        let g = if y[0] < 0.02 && y[1] < 0.02 {
            [series(y[0]), series(y[1])]
        } else {
            y.map(|y| {
                if y < 0.02 {
                    series(y)
                } else {
                    tanh_off_manifold(y)
                }
            })
        };
        [g[0].copysign(e[0]), g[1].copysign(e[1])]
    }

    /// [`eval`](Self::eval) of each axis, out of line (the hot path keeps its registers).
    #[cold]
    #[inline(never)]
    fn eval_each(&self, e: [f64; 2]) -> [f64; 2] {
        e.map(|e| self.eval(e))
    }

    /// The libm reference: s with `powf`, sgn(s) for |s| ≥ Δ, `tanh` inside.
    #[cold]
    #[inline(never)]
    pub fn reference(&self, i_err: f64) -> f64 {
        let a = i_err.abs();
        let s = a + self.chi * a.powf(self.gamma);
        let g = if s >= self.delta {
            1.0
        } else {
            (PI_F * s / self.delta).tanh()
        };
        g.copysign(i_err)
    }
}

const PI_F: f64 = core::f64::consts::PI;

/// [`tanh`] out of line, for [`BoundaryLayer::eval`]'s arguments beyond the series (y ≥ 0.02).
#[inline(never)]
fn tanh_off_manifold(y: f64) -> f64 {
    tanh(y)
}

/// Monomial coefficients in t of the degree-(BL_NC − 1) polynomial interpolating `f` at the
/// Chebyshev nodes of [−1, 1].
fn chebyshev_fit(f: impl Fn(f64) -> f64) -> [f64; BL_NC] {
    let n = BL_NC;
    let nodes: [f64; BL_NC] = core::array::from_fn(|i| (PI_F * (i as f64 + 0.5) / n as f64).cos());
    let vals = nodes.map(&f);
    // Chebyshev coefficients c_k = (2/n)·Σ f(t_i)·T_k(t_i)
    let mut out = [0.0; BL_NC];
    // T_k as monomial coefficients, by T_{k+1} = 2t·T_k − T_{k−1}
    let mut t_prev = [0.0; BL_NC];
    let mut t_cur = [0.0; BL_NC];
    t_cur[0] = 1.0;
    for k in 0..n {
        let c: f64 = (0..n)
            .map(|i| vals[i] * (k as f64 * (PI_F * (i as f64 + 0.5) / n as f64)).cos())
            .sum::<f64>()
            * (2.0 / n as f64)
            * if k == 0 { 0.5 } else { 1.0 };
        for (o, tk) in out.iter_mut().zip(t_cur) {
            *o += c * tk;
        }
        let mut next = [0.0; BL_NC];
        for d in 0..n {
            let shifted = if d > 0 { 2.0 * t_cur[d - 1] } else { 0.0 };
            next[d] = shifted - if k == 0 { 0.0 } else { t_prev[d] };
        }
        if k == 0 {
            // T_1 = t
            next = [0.0; BL_NC];
            next[1] = 1.0;
        }
        t_prev = t_cur;
        t_cur = next;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::math::fastmath::tests::{geom, rel};

    /// Bound asserted for [`BoundaryLayer::eval`] against its libm reference.
    const BL_TOL: f64 = 2.5e-14;

    /// The switching function against the libm reference over the whole range, both signs, for
    /// several surfaces and layers (the paper's χ = 2, γ = 0.6, Δ = 50 among them): relative
    /// error, and the saturation exactly where the reference saturates.
    #[test]
    fn fastmath_boundary_layer_vs_libm() {
        let mut worst_all: f64 = 0.0;
        for &(chi, gamma, delta) in &[
            (2.0, 0.6, 50.0),
            (2.0, 0.6, 0.5),
            (0.5, 0.9, 5.0),
            (8.0, 0.3, 200.0),
            (1.0, 1.0, 2.0),
            (0.0, 0.6, 50.0),
            (3.0, 0.001, 10.0),
            (2.0, 0.5, 1e4),
        ] {
            let bl = BoundaryLayer::new(chi, gamma, delta);
            let mut worst = (0.0f64, 0.0f64);
            let mut check = |x: f64| {
                for x in [x, -x] {
                    let (g, w) = (bl.eval(x), bl.reference(x));
                    let e = rel(g, w);
                    if e > worst.0 {
                        worst = (e, x);
                    }
                }
            };
            let a_sat = bl.a_sat();
            for x in geom(1e-300, 2.0 * a_sat, 200_000) {
                check(x);
            }
            for k in 0..=100_000 {
                check(a_sat * 1.2 * k as f64 / 100_000.0);
            }
            // ulp by ulp around the saturation point and a sub-interval edge
            for c in [a_sat, a_sat * 0.5, 1.0, 1.125, 2f64.powi(-10)] {
                let mut x = f64::from_bits(c.to_bits() - 300);
                for _ in 0..600 {
                    check(x);
                    x = f64::from_bits(x.to_bits() + 1);
                }
            }
            // both axes at once: the same values
            for x in geom(1e-12, 2.0 * a_sat, 20_000) {
                for pair in [[x, -0.37 * x], [-x, 1e-30], [x, 3.0 * a_sat], [x, f64::NAN]] {
                    let g = bl.eval2(pair);
                    for (g, e) in g.into_iter().zip(pair) {
                        assert!(g.to_bits() == bl.eval(e).to_bits() || g.is_nan() && e.is_nan());
                    }
                }
            }
            println!(
                "boundary layer χ={chi} γ={gamma} Δ={delta}: max rel err {:.3e} at {:e}",
                worst.0, worst.1
            );
            worst_all = worst_all.max(worst.0);
            // saturation where the reference's s reaches Δ
            let s = |a: f64| a + chi * a.powf(gamma);
            assert!(s(a_sat) >= delta);
            assert!(s(f64::from_bits(a_sat.to_bits() - 1)) < delta);
            assert_eq!(bl.eval(a_sat), 1.0);
            assert_eq!(bl.eval(-a_sat), -1.0);
            assert_eq!(bl.eval(f64::INFINITY), 1.0);
            assert_eq!(bl.eval(0.0).to_bits(), 0);
            assert_eq!(bl.eval(-0.0).to_bits(), (-0.0f64).to_bits());
            assert!(bl.eval(f64::NAN).is_nan());
        }
        println!("boundary layer: max rel err {worst_all:.3e}");
        assert!(worst_all <= BL_TOL, "{worst_all:e}");
    }
}
