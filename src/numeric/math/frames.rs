//! Reference frames and angle arithmetic (docs/design.md §1).
//!
//! * Clarke is amplitude-invariant with α on phase a:
//!   x_α = (2/3)(x_a − x_b/2 − x_c/2), x_β = (x_b − x_c)/√3.
//! * Park rotates α-β into a frame whose d axis is at angle θ from α:
//!   x_d = cos θ x_α + sin θ x_β, x_q = −sin θ x_α + cos θ x_β.
//! * Angles are electrical, in radians.

use core::f64::consts::{PI, TAU};
use core::ops::{Add, Mul, Neg, Sub};

/// 1/√3.
pub const FRAC_1_SQRT_3: f64 = 0.577_350_269_189_625_8;
/// √3/2.
pub const SQRT_3_2: f64 = 0.866_025_403_784_438_6;

/// A vector in the stationary α-β frame (unit of the quantity it holds: A, V, Wb …).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AlphaBeta {
    pub alpha: f64,
    pub beta: f64,
}

/// A vector in a rotating d-q frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dq {
    pub d: f64,
    pub q: f64,
}

impl AlphaBeta {
    pub const ZERO: Self = Self {
        alpha: 0.0,
        beta: 0.0,
    };

    #[inline]
    pub const fn new(alpha: f64, beta: f64) -> Self {
        Self { alpha, beta }
    }

    /// Euclidean magnitude.
    #[inline]
    pub fn norm(self) -> f64 {
        self.alpha.hypot(self.beta)
    }

    /// J₂·x, the rotation by +90° (the paper's "I" matrix, docs/design.md §1).
    #[inline]
    pub fn j2(self) -> Self {
        Self::new(-self.beta, self.alpha)
    }

    /// Rotation by the angle whose cosine and sine are given.
    #[inline]
    pub fn rotate(self, cs: CosSin) -> Self {
        Self::new(
            cs.cos * self.alpha - cs.sin * self.beta,
            cs.sin * self.alpha + cs.cos * self.beta,
        )
    }

    /// Apply `f` to both components.
    #[inline]
    pub fn map(self, mut f: impl FnMut(f64) -> f64) -> Self {
        Self::new(f(self.alpha), f(self.beta))
    }

    #[inline]
    pub fn is_finite(self) -> bool {
        self.alpha.is_finite() && self.beta.is_finite()
    }
}

impl Add for AlphaBeta {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self::new(self.alpha + o.alpha, self.beta + o.beta)
    }
}

impl Sub for AlphaBeta {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self::new(self.alpha - o.alpha, self.beta - o.beta)
    }
}

impl Neg for AlphaBeta {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::new(-self.alpha, -self.beta)
    }
}

impl Mul<f64> for AlphaBeta {
    type Output = Self;
    #[inline]
    fn mul(self, k: f64) -> Self {
        Self::new(self.alpha * k, self.beta * k)
    }
}

impl Dq {
    #[inline]
    pub const fn new(d: f64, q: f64) -> Self {
        Self { d, q }
    }

    #[inline]
    pub fn norm(self) -> f64 {
        self.d.hypot(self.q)
    }
}

/// cos θ and sin θ of one angle, computed once and reused by Park and inverse Park.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CosSin {
    pub cos: f64,
    pub sin: f64,
}

impl CosSin {
    /// The angle 0.
    pub const IDENTITY: Self = Self { cos: 1.0, sin: 0.0 };

    #[inline]
    pub fn of(theta: f64) -> Self {
        let (sin, cos) = theta.sin_cos();
        Self { cos, sin }
    }

    /// cos and sin of a small angle (the advance of one sample, ω·T_s) by their Taylor series,
    /// to full double precision: for |x| ≤ 10⁻³ to x⁵/x⁴ (the first omitted terms, x⁶/720 ≤
    /// 1.4·10⁻²¹ and x⁷/5040, are far below half an ulp of the results), for |x| ≤ 0.05 to x¹¹/x¹², for |x| ≤ 0.25 to x¹⁵/x¹⁶ (below 2·10⁻²⁵ too); larger
    /// angles are computed with `sin_cos`. A few multiply-adds instead of an argument reduction
    /// and two kernels.
    #[inline(always)]
    pub fn small(x: f64) -> Self {
        let x2 = x * x;
        if x.abs() <= 1e-3 {
            Self {
                cos: 1.0 - x2 * (0.5 - x2 * (1.0 / 24.0)),
                sin: x * (1.0 - x2 * (1.0 / 6.0 - x2 * (1.0 / 120.0))),
            }
        } else {
            Self::small_longer(x)
        }
    }

    /// cos and sin of an angle near zero (a PLL's correction of one sample): for |x| ≤ 10⁻⁴
    /// 1 − x²/2 and x − x³/6 (the first omitted terms, x⁴/24 ≤ 4.2·10⁻¹⁸ and x⁵/120, are below
    /// half an ulp of the results), otherwise [`CosSin::small`].
    #[inline(always)]
    pub fn near_zero(x: f64) -> Self {
        if x.abs() <= 1e-4 {
            let x2 = x * x;
            Self {
                cos: 1.0 - 0.5 * x2,
                sin: x - x * x2 * (1.0 / 6.0),
            }
        } else {
            Self::small(x)
        }
    }

    /// The longer series of [`CosSin::small`] (|x| > 10⁻³), out of line.
    #[inline(never)]
    fn small_longer(x: f64) -> Self {
        let a = x.abs();
        let x2 = x * x;
        if a <= 0.05 {
            // to x¹¹/x¹²: the first omitted terms are below 3·10⁻²⁷ (the 10 kHz advance)
            let s = 1.0
                - x2 * (1.0 / 6.0)
                    * (1.0
                        - x2 * (1.0 / 20.0)
                            * (1.0
                                - x2 * (1.0 / 42.0)
                                    * (1.0 - x2 * (1.0 / 72.0) * (1.0 - x2 * (1.0 / 110.0)))));
            let c = 1.0
                - x2 * 0.5
                    * (1.0
                        - x2 * (1.0 / 12.0)
                            * (1.0
                                - x2 * (1.0 / 30.0)
                                    * (1.0
                                        - x2 * (1.0 / 56.0)
                                            * (1.0
                                                - x2 * (1.0 / 90.0)
                                                    * (1.0 - x2 * (1.0 / 132.0))))));
            Self { cos: c, sin: x * s }
        } else if a <= 0.25 {
            // Horner in x² with the factorial ratios:
            // sin = x(1 − x²/(2·3)(1 − x²/(4·5)(1 − …))), cos = 1 − x²/(1·2)(1 − x²/(3·4)(1 − …))
            const S: [f64; 7] = [
                1.0 / 6.0,
                1.0 / 20.0,
                1.0 / 42.0,
                1.0 / 72.0,
                1.0 / 110.0,
                1.0 / 156.0,
                1.0 / 210.0,
            ];
            const C: [f64; 8] = [
                1.0 / 2.0,
                1.0 / 12.0,
                1.0 / 30.0,
                1.0 / 56.0,
                1.0 / 90.0,
                1.0 / 132.0,
                1.0 / 182.0,
                1.0 / 240.0,
            ];
            let mut s = 1.0;
            for r in S.iter().rev() {
                s = 1.0 - x2 * r * s;
            }
            let mut c = 1.0;
            for r in C.iter().rev() {
                c = 1.0 - x2 * r * c;
            }
            Self { cos: c, sin: x * s }
        } else {
            Self::of(x)
        }
    }

    /// cos and sin of twice the angle: cos 2x = (c − s)(c + s), sin 2x = 2cs.
    #[inline]
    pub fn double(self) -> Self {
        Self {
            cos: (self.cos - self.sin) * (self.cos + self.sin),
            sin: 2.0 * self.cos * self.sin,
        }
    }

    /// cos and sin of the sum of the two angles.
    #[inline]
    pub fn plus(self, o: Self) -> Self {
        Self {
            cos: self.cos * o.cos - self.sin * o.sin,
            sin: self.sin * o.cos + self.cos * o.sin,
        }
    }
}

/// Amplitude-invariant Clarke transform of phase quantities (a, b, c).
#[inline]
pub fn clarke(abc: [f64; 3]) -> AlphaBeta {
    let [a, b, c] = abc;
    AlphaBeta::new(
        (2.0 / 3.0) * (a - 0.5 * b - 0.5 * c),
        (b - c) * FRAC_1_SQRT_3,
    )
}

/// Inverse amplitude-invariant Clarke transform (zero sequence = 0).
#[inline]
pub fn inv_clarke(ab: AlphaBeta) -> [f64; 3] {
    let a = ab.alpha;
    let b = -0.5 * ab.alpha + SQRT_3_2 * ab.beta;
    let c = -0.5 * ab.alpha - SQRT_3_2 * ab.beta;
    [a, b, c]
}

/// Park transform into the frame at angle θ (given as cos/sin).
#[inline]
pub fn park(ab: AlphaBeta, cs: CosSin) -> Dq {
    Dq::new(
        cs.cos * ab.alpha + cs.sin * ab.beta,
        -cs.sin * ab.alpha + cs.cos * ab.beta,
    )
}

/// Inverse Park transform from the frame at angle θ (given as cos/sin).
#[inline]
pub fn inv_park(dq: Dq, cs: CosSin) -> AlphaBeta {
    AlphaBeta::new(cs.cos * dq.d - cs.sin * dq.q, cs.sin * dq.d + cs.cos * dq.q)
}

/// Wrap an angle to [0, 2π).
#[inline]
pub fn wrap_2pi(x: f64) -> f64 {
    // One revolution either way (every per-sample advance) without the division of rem_euclid;
    // the same results: x − 2π is exact there (Sterbenz), and x + 2π is what rem_euclid adds.
    if (0.0..TAU).contains(&x) {
        return x;
    }
    if (TAU..2.0 * TAU).contains(&x) {
        return x - TAU;
    }
    // (−2π itself goes to rem_euclid, which keeps the sign of its zero)
    let y = if x > -TAU && x < 0.0 {
        x + TAU
    } else {
        x.rem_euclid(TAU)
    };
    // rem_euclid can round up to exactly TAU for tiny negative inputs.
    if y >= TAU {
        0.0
    } else {
        y
    }
}

/// Wrap an angle to [−π, π).
#[inline]
pub fn wrap_pi(x: f64) -> f64 {
    wrap_2pi(x + PI) - PI
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Twice a small angle (the EMF model's rotation from the half-sample one) within rounding.
    #[test]
    fn double_angle_matches_sin_cos() {
        for k in -1000..=1000 {
            let x = k as f64 * 1e-4;
            let (s, c) = (2.0 * x).sin_cos();
            let d = CosSin::small(x).double();
            assert!(
                (d.sin - s).abs() <= 4.5e-16 && (d.cos - c).abs() <= 4.5e-16,
                "x = {x}"
            );
        }
    }

    /// The series of `CosSin::small` are as exact as `sin_cos` on the whole range where they are
    /// used, both signs, including the switch-over points: relative error of sin (so that a wrong
    /// high-order term shows even for tiny angles, geometric grid down to 1e-9) and absolute
    /// error of cos, both within about one ulp.
    #[test]
    fn small_angle_series_match_sin_cos_to_rounding() {
        let (mut worst_sin, mut worst_cos): (f64, f64) = (0.0, 0.0);
        let mut check = |x: f64| {
            let (s, c) = x.sin_cos();
            let r = CosSin::small(x);
            if s != 0.0 {
                worst_sin = worst_sin.max(((r.sin - s) / s).abs());
            } else {
                assert_eq!(r.sin, 0.0);
            }
            worst_cos = worst_cos.max((r.cos - c).abs());
        };
        for k in -30_000..=30_000 {
            check(k as f64 * (0.26 / 30_000.0));
        }
        let mut x = 1e-9;
        while x < 0.26 {
            check(x);
            check(-x);
            x *= 1.0001;
        }
        for &x in &[
            1e-3,
            1.000001e-3,
            0.05,
            0.0500001,
            0.25,
            0.2500001,
            1e-300,
            0.0,
        ] {
            check(x);
            check(-x);
        }
        // the two-term series of `near_zero` on its range and across the switch to `small`
        let mut x: f64 = 1e-12;
        while x < 3e-4 {
            for x in [x, -x] {
                let (s, c) = x.sin_cos();
                let r = CosSin::near_zero(x);
                worst_sin = worst_sin.max(((r.sin - s) / s).abs());
                worst_cos = worst_cos.max((r.cos - c).abs());
            }
            x *= 1.0001;
        }
        assert_eq!(CosSin::near_zero(0.0), CosSin::IDENTITY);
        assert!(
            worst_sin <= 3.4e-16,
            "largest relative difference of sin {worst_sin:e}"
        );
        assert!(
            worst_cos <= 2.3e-16,
            "largest difference of cos {worst_cos:e}"
        );
    }

    #[test]
    fn clarke_round_trip_and_amplitude_invariance() {
        for k in 0..36 {
            let th = k as f64 * 0.1745;
            let amp = 7.5;
            let abc = [
                amp * th.cos(),
                amp * (th - TAU / 3.0).cos(),
                amp * (th + TAU / 3.0).cos(),
            ];
            let ab = clarke(abc);
            assert!((ab.norm() - amp).abs() < 1e-12, "amplitude invariant");
            assert!((ab.alpha - amp * th.cos()).abs() < 1e-12);
            let back = inv_clarke(ab);
            for i in 0..3 {
                assert!((back[i] - abc[i]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn park_round_trip_and_alignment() {
        let th = 1.234;
        let cs = CosSin::of(th);
        // A vector along the d axis at θ has only a d component.
        let v = AlphaBeta::new(th.cos(), th.sin()) * 3.0;
        let dq = park(v, cs);
        assert!((dq.d - 3.0).abs() < 1e-12 && dq.q.abs() < 1e-12);
        let w = AlphaBeta::new(0.3, -2.0);
        let r = inv_park(park(w, cs), cs);
        assert!((r - w).norm() < 1e-12);
        // The back-EMF of docs/design.md §1 lies on +q for positive speed.
        let e = AlphaBeta::new(-th.sin(), th.cos()) * 10.0;
        let e_dq = park(e, cs);
        assert!(e_dq.d.abs() < 1e-12 && (e_dq.q - 10.0).abs() < 1e-12);
    }

    #[test]
    fn small_angle_and_angle_sum() {
        for k in -100..=100 {
            let x = k as f64 * 0.0006;
            let s = CosSin::small(x);
            // the documented truncation bound, plus rounding
            let bound = x.powi(6) / 720.0 + 2e-16;
            assert!((s.cos - x.cos()).abs() <= bound, "cos {x}");
            assert!((s.sin - x.sin()).abs() <= bound, "sin {x}");
        }
        let s = CosSin::small(0.3);
        assert_eq!(s, CosSin::of(0.3));
        let sum = CosSin::of(1.1).plus(CosSin::of(-0.4));
        assert!((sum.cos - 0.7f64.cos()).abs() < 1e-15 && (sum.sin - 0.7f64.sin()).abs() < 1e-15);
    }

    #[test]
    fn j2_is_plus_90_degrees() {
        let v = AlphaBeta::new(1.0, 0.0).j2();
        assert_eq!(v, AlphaBeta::new(0.0, 1.0));
        let r = AlphaBeta::new(1.0, 0.0).rotate(CosSin::of(PI / 2.0));
        assert!((r - v).norm() < 1e-15);
    }

    #[test]
    fn wrapping() {
        assert_eq!(wrap_2pi(0.0), 0.0);
        assert!((wrap_2pi(-0.1) - (TAU - 0.1)).abs() < 1e-15);
        assert!((wrap_2pi(7.0) - (7.0 - TAU)).abs() < 1e-15);
        assert!(wrap_2pi(-1e-300) < TAU);
        assert!((wrap_pi(PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
        assert!((wrap_pi(-0.2) + 0.2).abs() < 1e-15);
        for k in -50..50 {
            let x = k as f64 * 0.77;
            let w = wrap_pi(x);
            assert!((-PI..PI).contains(&w));
            assert!(((x - w) / TAU - ((x - w) / TAU).round()).abs() < 1e-9);
        }
    }
}
