//! Cheap, accurate kernels: ln, exp, |x|^γ and tanh, written for the IFSMO switching function
//! (issue 7, speed; the function itself is [`crate::numeric::control::switching`]).
//!
//! The observer evaluates, per sample and per axis, s = ĩ + χ·|ĩ|^γ·sgn(ĩ) (eq. 7) and
//! Γ = tanh(π·s/Δ) inside the boundary layer (eq. 6). `f64::powf` and `f64::tanh` go through
//! libm calls with general special-case handling; here χ, γ and Δ are fixed between parameter
//! changes, so the whole switching function Γ(ĩ) is prepared once ([`BoundaryLayer::new`](crate::numeric::control::switching::BoundaryLayer::new): the
//! saturation point, 2^(γE) per binade and m^γ per mantissa sub-interval) and evaluated per
//! sample without a call ([`BoundaryLayer::eval2`](crate::numeric::control::switching::BoundaryLayer::eval2), both axes side by side). The general
//! kernels below remain (|x|^γ prepared once in [`PowGamma::new`], `tanh` beyond the series):
//!
//! * [`ln`]: x = 2^e·m from the bits (subnormals normalised first), m ∈ [√½, √2);
//!   f = m − 1, s = f/(2 + f), ln m = f − ½f² + s·(½f² + R(s²)) with the classic fdlibm minimax
//!   polynomial R of degree 7 in s²; ln x = e·ln2_hi + (ln m + e·ln2_lo) (Cody–Waite split of
//!   ln 2, ln2_hi has 32 significant bits so e·ln2_hi is exact).
//! * [`exp`]: x = k·ln2 + r, k = round(x/ln2) by the 1.5·2^52 shift trick, r = (x − k·ln2_hi) −
//!   k·ln2_lo, |r| ≤ ln2/2 + tiny; e^r = 1 + (r + r²·P(r)) with the degree-13 Taylor polynomial
//!   (truncation < 4.3e-18 relative on |r| ≤ 0.3466), evaluated by Estrin's scheme (no division,
//!   short dependency chains); scaling by 2^k built from the bits (`f64::from_bits`). Hot range
//!   |x| < 708 is one multiplication; outside it, a cold path gives +inf above ln(f64::MAX),
//!   correctly rounded (from p) subnormals by a two-step scaling, and exactly 0 below −745.2.
//! * [`PowGamma::pow`], γ ∈ (0, 1), x ∈ [2^-64, 2^64) (the hot path): x = 2^e·m, m ∈ [1, 2),
//!   j = top 5 fraction bits, r = m·inv_j − 1 (exact up to one rounding, |r| ≤ 2^-6),
//!   x^γ = 2^(γe)·inv_j^(−γ)·(1+r)^γ with the first two factors from small tables built with
//!   `powf` in [`PowGamma::new`] and (1+r)^γ the binomial series to degree 8. No division.
//! * [`PowGamma::pow`] otherwise (tiny/huge x, γ outside (0, 1]): exp(γ·ln x) with γ·ln x
//!   carried as hi + lo: γ = γ_hi + γ_lo with γ_hi of 10 significant bits, so γ_hi·(e·ln2_hi)
//!   (≤ 43 + 10 bits) is exact and the large part of γ·ln x (up to ~745 in magnitude) carries no
//!   rounding error; exp takes the pair (its reduction x_hi − k·ln2_hi is exact). The error is
//!   thus a few ulp over the whole range, not |γ·ln x|·ulp as with a plain exp(γ·ln x).
//!   γ = 1 → x, γ = ½ → `sqrt` (one correctly rounded instruction).
//! * [`tanh`]: |y| < 0.02 (the sliding manifold): the odd Taylor series to a⁹, a = |y|, no
//!   division; |y| < 0.625: a + a·z·P(z)/Q(z), z = a² (Cephes rational, degrees 2/3,
//!   no cancellation near 0); 0.625 ≤ |y| < 22: t = e^{−2|y|} ∈ (0, 0.287],
//!   tanh = (1 − t)/(1 + t) (1 − t is benign for t ≤ 0.29, so no expm1 is needed); |y| ≥ 22: 1
//!   exactly (tanh rounds to 1 above 19.06); the sign of y copied at the end (exactly odd,
//!   tanh(±0) = ±0); NaN → NaN.
//!
//! Measured maximum relative errors against std (glibc, itself ≤ ~0.5 ulp for exp/ln/pow and
//! ≤ ~2 ulp for tanh): dense grids in the tests below plus a 2·10^7-point random scan
//! (`cargo test --release --lib fastmath_scan -- --ignored --nocapture`):
//!
//! | function | domain | max rel. error vs std | asserted in tests |
//! |---|---|---|---|
//! | `PowGamma::pow`, table path | x ∈ [2^-64, 2^64), γ ∈ {1e-4, 0.1, 0.37, 0.6, 0.75, 0.9, 0.999999}, random γ | 6.3e-16 | 1e-15 |
//! | `PowGamma::pow`, exp(γ ln x) path | x ∈ [5e-324, 1e308], same γ (normal results) | 4.6e-16 | 1e-15 |
//! | `PowGamma::pow`, γ = ½, 1 | all x ≥ 0 | 2.2e-16 (sqrt) / 0 | 1e-15 |
//! | `tanh` | all y (linear 0..45, geometric 1e-300..1e3, around 0.625) | 4.8e-16 | 6e-16 |
//! | `exp` | [−708, 709.7] | 2.2e-16 | 3.5e-16 |
//! | `ln` | [5e-324, 1.7e308] (absolute/max(|ln x|, 2^-10)) | 2.2e-16 | 3.5e-16 |
//!
//! Against exact values (mpmath, 3·10^4 random points each, offline check) the kernels are
//! within ~1.6 ulp (exp(γ ln x) path), 1.5 ulp (tanh), 0.9 ulp (exp). All far below the 1e-13
//! aimed at, so closed-loop results change only at the rounding-noise level.
//!
//! Cost per call (x86-64 baseline SSE2, no FMA, 2-core VM shared with other builds, 64
//! independent realistic inputs; `cargo bench --bench fastmath -- fastmath`), two runs (quiet /
//! load ≈ 3.6): pow 6.3 / 5.5 ns (std `powf` 10.7 / 16.0 ns), tanh 2.2 / 3.3 ns (std 5.6 /
//! 8.5 ns), a whole axis Γ(s(ĩ)) 10.4 / 18.8 ns (std 23.9 / 37.1 ns): about 2.3× faster.
//!
//! Plain safe Rust: no allocation, no `unsafe`, no dependencies; the only tables are the
//! 32 constants `INV` and the per-γ tables inside `PowGamma` (64 f64).

// The polynomial constants are written as published (fdlibm/musl log, Cephes tanh) with all
// their digits; they round to the intended doubles (some checked bit for bit in the tests).
#![allow(clippy::excessive_precision)]

use std::hint::black_box;

/// ln 2 high part, 0x3fe62e42fee00000 (32 significant bits: k·LN2_HI exact for |k| < 2^21).
const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
/// ln 2 − LN2_HI, 0x3dea39ef35793c76.
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
/// 1/ln 2.
const INV_LN2: f64 = core::f64::consts::LOG2_E;
/// 1.5·2^52: adding it rounds to an integer held in the low mantissa bits.
const SHIFT: f64 = 6_755_399_441_055_744.0;

// fdlibm / musl log: ln((1+s)/(1−s)) = 2s + s·R(s²), |R − true| < 2^-58.45 on |s| ≤ 0.1716.
const LG1: f64 = 6.666_666_666_666_735_130e-1;
const LG2: f64 = 3.999_999_999_940_941_908e-1;
const LG3: f64 = 2.857_142_874_366_239_149e-1;
const LG4: f64 = 2.222_219_843_214_978_396e-1;
const LG5: f64 = 1.818_357_216_161_805_012e-1;
const LG6: f64 = 1.531_383_769_920_937_332e-1;
const LG7: f64 = 1.479_819_860_511_658_591e-1;

/// 2^k for k in the normal exponent range [−1022, 1023].
#[inline(always)]
fn pow2i(k: i32) -> f64 {
    f64::from_bits(((k + 1023) as u64) << 52)
}

/// e^r − 1 − r − r²/2 … as q = r + r²·(1/2 + r/6 + …) with the Taylor polynomial to degree 13,
/// Estrin's scheme. Returns e^r = 1 + q with the 1 added last (one rounding near 1).
#[inline(always)]
fn exp_poly(r: f64) -> f64 {
    const C2: f64 = 1.0 / 2.0;
    const C3: f64 = 1.0 / 6.0;
    const C4: f64 = 1.0 / 24.0;
    const C5: f64 = 1.0 / 120.0;
    const C6: f64 = 1.0 / 720.0;
    const C7: f64 = 1.0 / 5040.0;
    const C8: f64 = 1.0 / 40320.0;
    const C9: f64 = 1.0 / 362_880.0;
    const C10: f64 = 1.0 / 3_628_800.0;
    const C11: f64 = 1.0 / 39_916_800.0;
    const C12: f64 = 1.0 / 479_001_600.0;
    const C13: f64 = 1.0 / 6_227_020_800.0;
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    // P(r) = C2 + C3 r + … + C13 r^11
    let a0 = C2 + C3 * r;
    let a1 = C4 + C5 * r;
    let a2 = C6 + C7 * r;
    let a3 = C8 + C9 * r;
    let a4 = C10 + C11 * r;
    let a5 = C12 + C13 * r;
    let b0 = a0 + a1 * r2;
    let b1 = a2 + a3 * r2;
    let b2 = a4 + a5 * r2;
    let p = (b0 + b1 * r4) + b2 * r8;
    1.0 + (r + r2 * p)
}

/// e^(hi + lo), |lo| small against 1 (≤ ~1), hi + lo in the hot range |·| < 708 → fast path.
/// The reduction hi − k·LN2_HI is exact whenever hi is a multiple of 2^-45 or so (always true
/// for the pow caller, which passes an exact product; for plain `exp`, hi − k·LN2_HI is exact by
/// Sterbenz-type arguments, as in fdlibm).
#[inline(always)]
fn exp_hilo(hi: f64, lo: f64) -> f64 {
    let x = hi + lo;
    let hot = x.abs() < 708.0; // false for NaN too
    if !hot {
        return exp_cold(hi, lo);
    }
    let kf = x * INV_LN2 + SHIFT;
    let k = kf.to_bits() as i32; // low 32 bits hold k (two's complement)
    let kd = kf - SHIFT;
    let r = (hi - kd * LN2_HI) + (lo - kd * LN2_LO);
    exp_poly(r) * pow2i(k)
}

/// Outside |hi + lo| < 708: overflow, subnormal results, underflow to 0, NaN.
#[cold]
#[inline(never)]
fn exp_cold(hi: f64, lo: f64) -> f64 {
    let x = hi + lo;
    if x.is_nan() {
        return x;
    }
    if x > 709.8 {
        return f64::INFINITY;
    }
    if x < -745.2 {
        return 0.0;
    }
    let kf = x * INV_LN2 + SHIFT;
    let k = kf.to_bits() as i32;
    let kd = kf - SHIFT;
    let r = (hi - kd * LN2_HI) + (lo - kd * LN2_LO);
    let p = exp_poly(r);
    if k > 0 {
        // k ∈ [1021, 1025]: p·2^1000 exact, the second product overflows to inf if it must.
        p * pow2i(1000) * pow2i(k - 1000)
    } else {
        // k ∈ [−1076, −1021]: p·2^(k+1000) exact (normal), one rounding into the subnormals.
        p * pow2i(k + 1000) * pow2i(-1000)
    }
}

/// e^x. Domain: all f64; |x| < 708 is the fast path; +inf above ln(f64::MAX) ≈ 709.78, exactly
/// 0 below −745.2 (e^x < 2^-1075), subnormals in between; NaN → NaN, −inf → 0, +inf → +inf.
/// Measured max relative error against std on normal results: 2.2e-16 (≤ 0.9 ulp vs exact).
#[inline]
pub fn exp(x: f64) -> f64 {
    exp_hilo(x, 0.0)
}

/// The pieces of ln x for finite x > 0: (e, ln m) with x = 2^e·m, m ∈ [√½, √2).
#[inline(always)]
fn ln_parts(x: f64) -> (f64, f64) {
    let mut bits = x.to_bits();
    let mut e_adj = 0i32;
    if bits < 0x0010_0000_0000_0000 {
        // subnormal: normalise (exact)
        bits = (x * 18_014_398_509_481_984.0).to_bits(); // 2^54
        e_adj = -54;
    }
    // Shift so that the mantissa range [√½, √2) maps onto one binade boundary (musl's trick).
    let ix = bits.wrapping_add(0x3ff0_0000_0000_0000 - 0x3fe6_a09e_667f_3bcd);
    let e = (ix >> 52) as i32 - 0x3ff + e_adj;
    let m = f64::from_bits((ix & 0x000f_ffff_ffff_ffff) + 0x3fe6_a09e_667f_3bcd);
    let f = m - 1.0; // exact (Sterbenz)
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let hfsq = 0.5 * f * f;
    let lnm = s * (hfsq + (t1 + t2)) - hfsq + f;
    (e as f64, lnm)
}

/// Natural logarithm. Domain: x > 0 finite incl. subnormals; ln(±0) = −inf, ln(x < 0) = NaN,
/// ln(+inf) = +inf, NaN → NaN (as libm). Measured max error against std: 2.2e-16 relative
/// (absolute near x = 1).
#[inline]
pub fn ln(x: f64) -> f64 {
    if !(x > 0.0 && x < f64::INFINITY) {
        return if x == 0.0 {
            f64::NEG_INFINITY
        } else if x == f64::INFINITY {
            x
        } else {
            f64::NAN
        };
    }
    let (e, lnm) = ln_parts(x);
    (lnm + e * LN2_LO) + e * LN2_HI
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum PowKind {
    /// γ = 1: x.
    One,
    /// γ = ½: `sqrt`.
    Half,
    /// γ ∈ (0, 1) other: the table path for x ∈ [2^-64, 2^64), exp(γ·ln x) outside.
    Table,
    /// Any other finite γ: exp(γ·ln x).
    General,
}

/// Number of mantissa sub-intervals of [1, 2) in the table path.
const NJ: usize = 32;
/// inv_j = n_j/1024 ≈ 1/c_j, c_j = 1 + (j + ½)/32 the sub-interval midpoints (n_j = round(1024/c_j),
/// 10 significant bits, so m_hi·inv_j is exact for m_hi of 42 bits). |m·inv_j − 1| ≤ 2^-6.
const INV: [f64; NJ] = {
    const N: [u16; NJ] = [
        1008, 978, 950, 923, 898, 874, 851, 830, 809, 790, 771, 753, 736, 720, 705, 690, 676, 662,
        649, 636, 624, 612, 601, 590, 580, 570, 560, 551, 542, 533, 524, 516,
    ];
    let mut t = [0.0; NJ];
    let mut j = 0;
    while j < NJ {
        t[j] = N[j] as f64 / 1024.0;
        j += 1;
    }
    t
};
/// Bits of 2^-64, the low end of the table path; the high end is 2^64 (exclusive).
const TAB_LO_BITS: u64 = (1023 - 64) << 52;
const TAB_RANGE: u64 = 128 << 52;

/// x ↦ x^γ for a fixed exponent γ, prepared once at parameter time.
///
/// Domain: γ finite (the observer uses γ ∈ (0, 1]), x ≥ 0. Special values follow libm's `pow`:
/// pow(±0) = 0^γ (0 for γ > 0), pow(+inf) = inf^γ, x < 0 or NaN → NaN.
///
/// Method:
/// * γ = 1 → x; γ = ½ → `sqrt` (correctly rounded, one instruction).
/// * γ ∈ (0, 1), x ∈ [2^-64, 2^64) (the hot path; |ĩ| in A is always there unless it is below
///   5e-20): x = 2^e·m, m ∈ [1, 2), j = the top 5 fraction bits, r = m·inv_j − 1 computed
///   exactly up to one rounding (m split into 42 + 11 bits, inv_j of 10 bits, |r| ≤ 2^-6), and
///   x^γ = (A\[e mod 16\]·B\[e div 16\])·(T\[j\]·(1+r)^γ) with A, B = 2^(γ·e) pieces and
///   T\[j\] = inv_j^(−γ) computed with `powf` in [`PowGamma::new`] from exact bases, and (1+r)^γ
///   the binomial series to degree 8 (truncation < 6e-18), Estrin's scheme. No division, no
///   libm call, ~25 flops.
/// * otherwise (tiny/huge x, or γ outside (0, 1]): exp(γ·ln x) with γ·ln x in hi + lo form (see
///   the module doc), valid from the smallest subnormal to f64::MAX.
///
/// Max relative error measured against std `powf`: 6.3e-16 (table path), 4.6e-16 (exp path).
/// Size: 69 f64 + a tag (≈ 560 bytes), `Copy`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowGamma {
    gamma: f64,
    g_hi: f64,
    g_lo: f64,
    at_zero: f64,
    at_inf: f64,
    kind: PowKind,
    /// binomial coefficients C(γ, k), k = 1..=8
    b: [f64; 8],
    /// A[i] = 2^(γ·i), i = 0..16
    a: [f64; 16],
    /// B[h] = 2^(γ·(16h − 64)), h = 0..8
    bb: [f64; 8],
    /// T[j] = inv_j^(−γ)
    t: [f64; NJ],
}

impl PowGamma {
    /// Prepare x^γ (calls `powf` 56 times: do it at parameter time, not per sample).
    /// `gamma` should be finite (a NaN γ makes every result NaN).
    pub fn new(gamma: f64) -> Self {
        // γ_hi: the top 10 significant bits of γ (clear the low 43 fraction bits).
        let g_hi = f64::from_bits(gamma.to_bits() & !((1u64 << 43) - 1));
        let kind = if gamma == 1.0 {
            PowKind::One
        } else if gamma == 0.5 {
            PowKind::Half
        } else if gamma > 0.0 && gamma < 1.0 {
            PowKind::Table
        } else {
            PowKind::General
        };
        let mut b = [0.0; 8];
        let mut c = 1.0;
        for (k, bk) in b.iter_mut().enumerate() {
            c *= (gamma - k as f64) / (k + 1) as f64;
            *bk = c;
        }
        // `black_box` on the exact bases 2^i: with a base LLVM can see as a constant power of
        // two it rewrites pow(2^i, γ) as exp2(i·γ), and the rounding of i·γ costs up to ~11 ulp
        // (measured 2.4e-15 for 2^48), which the grid tests catch.
        let pow2_to_gamma = |i: i32| black_box(f64::powi(2.0, i)).powf(gamma);
        let mut a = [0.0; 16];
        for (i, ai) in a.iter_mut().enumerate() {
            *ai = pow2_to_gamma(i as i32);
        }
        let mut bb = [0.0; 8];
        for (h, bh) in bb.iter_mut().enumerate() {
            *bh = pow2_to_gamma(16 * h as i32 - 64);
        }
        let mut t = [0.0; NJ];
        for (tj, inv) in t.iter_mut().zip(INV.iter()) {
            *tj = inv.powf(-gamma);
        }
        PowGamma {
            gamma,
            g_hi,
            g_lo: gamma - g_hi,
            at_zero: 0.0f64.powf(gamma),
            at_inf: f64::INFINITY.powf(gamma),
            kind,
            b,
            a,
            bb,
            t,
        }
    }

    /// The exponent γ.
    #[inline]
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// x^γ for x ≥ 0 (see the type doc for special values).
    #[inline]
    pub fn pow(&self, x: f64) -> f64 {
        if self.kind == PowKind::Table {
            let bits = x.to_bits();
            let u = bits.wrapping_sub(TAB_LO_BITS);
            if u < TAB_RANGE {
                return self.table(bits, u);
            }
        }
        self.pow_other(x)
    }

    #[inline(always)]
    fn table(&self, bits: u64, u: u64) -> f64 {
        let idx = (u >> 52) as usize; // e + 64 ∈ [0, 128)
        let j = ((bits >> 47) & 31) as usize;
        let m_bits = (bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000;
        let m = f64::from_bits(m_bits);
        let m_hi = f64::from_bits(m_bits & !0x7ff);
        let m_lo = m - m_hi; // exact, ≤ 11 bits
        let inv = INV[j];
        let r = (m_hi * inv - 1.0) + m_lo * inv; // both terms exact, one rounding
        let b = &self.b;
        let r2 = r * r;
        let r4 = r2 * r2;
        let p01 = b[0] + b[1] * r;
        let p23 = b[2] + b[3] * r;
        let p45 = b[4] + b[5] * r;
        let p67 = b[6] + b[7] * r;
        let q = (p01 + p23 * r2) + (p45 + p67 * r2) * r4;
        let mg = self.t[j] * (1.0 + r * q);
        (self.a[idx & 15] * self.bb[(idx >> 4) & 7]) * mg
    }

    #[inline]
    fn pow_other(&self, x: f64) -> f64 {
        if !(x > 0.0 && x < f64::INFINITY) {
            return self.special(x);
        }
        match self.kind {
            PowKind::One => x,
            PowKind::Half => x.sqrt(),
            PowKind::Table | PowKind::General => self.general(x),
        }
    }

    /// exp(γ·ln x) for finite x > 0, from the smallest subnormal to f64::MAX.
    #[inline(never)]
    fn general(&self, x: f64) -> f64 {
        let (e, lnm) = ln_parts(x);
        let hi = e * LN2_HI; // exact
        let lo = lnm + e * LN2_LO;
        let yh = self.g_hi * hi; // exact: 10 × 43 significant bits
        let yl = self.g_lo * hi + self.gamma * lo;
        exp_hilo(yh, yl)
    }

    #[cold]
    #[inline(never)]
    fn special(&self, x: f64) -> f64 {
        if x == 0.0 {
            self.at_zero
        } else if x == f64::INFINITY {
            self.at_inf
        } else {
            f64::NAN
        }
    }

    /// exp(γ·ln x) regardless of the table path (for tests and comparison).
    #[cfg(test)]
    fn pow_general(&self, x: f64) -> f64 {
        if !(x > 0.0 && x < f64::INFINITY) {
            return self.special(x);
        }
        self.general(x)
    }
}

/// Hyperbolic tangent. Domain: all f64. |y| < 0.02: the odd series to y⁹ (no division);
/// |y| < 0.625: Cephes rational y + y·z·P(z)/Q(z), z = y²;
/// 0.625 ≤ |y| < 22: ±(1 − t)/(1 + t), t = e^{−2|y|}; |y| ≥ 22: ±1 exactly; NaN → NaN.
/// Odd exactly (evaluated on |y|, the sign copied at the end);
/// tanh(±0) = ±0. Measured max relative error against std: 4.8e-16 (≤ 1.5 ulp vs exact).
#[inline]
pub fn tanh(y: f64) -> f64 {
    const P0: f64 = -1.614_687_684_417_084_479_52e3;
    const P1: f64 = -9.928_772_310_019_185_865_64e1;
    const P2: f64 = -9.643_991_794_250_522_386_28e-1;
    const Q0: f64 = 4.844_063_053_251_254_860_48e3;
    const Q1: f64 = 2.235_488_390_601_004_485_83e3;
    const Q2: f64 = 1.128_116_784_916_329_314_02e2;
    let a = y.abs();
    let t = if a < 0.02 {
        // near the sliding manifold: the odd series to a⁹, no division (the first omitted term,
        // 1382a¹¹/155925, is below 1e-19 of a)
        let z = a * a;
        a + a * z * (-1.0 / 3.0 + z * (2.0 / 15.0 + z * (-17.0 / 315.0 + z * (62.0 / 2835.0))))
    } else if a < 0.625 {
        let z = a * a;
        let p = P0 + z * (P1 + z * P2);
        let q = Q0 + z * (Q1 + z * (Q2 + z));
        a + a * z * (p / q)
    } else if a < 22.0 {
        let t = exp_hilo(-2.0 * a, 0.0);
        (1.0 - t) / (1.0 + t)
    } else if a >= 22.0 {
        1.0 // also a = +inf
    } else {
        return y; // NaN
    };
    t.copysign(y)
}

/// The larger of a and b, one `maxsd`: a if a > b, else b (so b when either is NaN, where
/// `f64::max` returns the other operand; the drive calls it with b a parameter or a constant).
#[inline(always)]
pub fn max(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// The smaller of a and b, one `minsd`: a if a < b, else b (b when either is NaN).
#[inline(always)]
pub fn min(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// x limited to [lo, hi] (lo ≤ hi), without `f64::clamp`'s check of the bounds: min(max(x, lo), hi).
#[inline(always)]
pub fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    min(max(x, lo), hi)
}

/// Sign with sgn(0) = 0 (and sgn(NaN) = 0): −1, 0 or +1.
#[inline]
pub fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// ±1 with the sign of x (x = ±0 gives ±1, like `f64::signum`; a NaN gives ±1, not NaN).
#[inline(always)]
pub fn sign(x: f64) -> f64 {
    1.0f64.copysign(x)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Relative error of `got` against `want` (std/glibc); 0 when both equal (incl. inf, 0).
    pub(crate) fn rel(got: f64, want: f64) -> f64 {
        if got == want {
            0.0
        } else {
            ((got - want) / want).abs()
        }
    }

    /// Geometric grid from a to b (a, b > 0) with n points.
    pub(crate) fn geom(a: f64, b: f64, n: usize) -> impl Iterator<Item = f64> {
        let (la, lb) = (a.ln(), b.ln());
        (0..n).map(move |i| (la + (lb - la) * i as f64 / (n - 1) as f64).exp())
    }

    /// Bounds asserted (a bit above the measured maxima printed with --nocapture).
    const POW_TOL: f64 = 1e-15;
    const TANH_TOL: f64 = 6e-16;
    const EXP_TOL: f64 = 3.5e-16;
    const LN_TOL: f64 = 3.5e-16;

    #[test]
    fn fastmath_constants() {
        assert_eq!(LN2_HI.to_bits(), 0x3fe6_2e42_fee0_0000);
        assert_eq!(LN2_LO.to_bits(), 0x3dea_39ef_3579_3c76);
        assert_eq!(LG1.to_bits(), 0x3fe5_5555_5555_5593);
        assert_eq!(LG7.to_bits(), 0x3fc2_f112_df3e_5244);
        // LN2_HI + LN2_LO is ln 2 to ~2^-85
        assert_eq!(LN2_HI + LN2_LO, core::f64::consts::LN_2);
    }

    #[test]
    fn fastmath_exp_vs_std() {
        let mut worst = (0.0, 0.0);
        let n = 400_000;
        for i in 0..=n {
            let x = -708.3 + (709.7 + 708.3) * i as f64 / n as f64;
            let e = rel(exp(x), x.exp());
            if e > worst.0 {
                worst = (e, x);
            }
        }
        for x in geom(1e-300, 700.0, 100_000) {
            for x in [x, -x] {
                let e = rel(exp(x), x.exp());
                if e > worst.0 {
                    worst = (e, x);
                }
            }
        }
        println!("exp: max rel err {:.3e} at x = {:e}", worst.0, worst.1);
        assert!(worst.0 <= EXP_TOL, "{worst:?}");
        // edges: overflow, subnormals, underflow to exactly 0, specials
        assert_eq!(exp(709.79), f64::INFINITY);
        assert_eq!(exp(1000.0), f64::INFINITY);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(-745.3), 0.0);
        assert_eq!(exp(-1e10), 0.0);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(0.0), 1.0);
        let big = 709.78;
        assert!(rel(exp(big), big.exp()) < EXP_TOL);
        for x in [-708.5, -720.0, -730.0, -740.0, -744.0, -745.0, -745.13] {
            let (g, w) = (exp(x), x.exp());
            // subnormal: within 1 unit of the smallest subnormal-scale ulp
            assert!((g - w).abs() <= 5e-324, "{x}: {g:e} vs {w:e}");
        }
    }

    #[test]
    fn fastmath_ln_vs_std() {
        let mut worst = (0.0f64, 0.0f64);
        for x in geom(5e-324, 1.7e308, 400_000).chain(geom(0.5, 2.0, 200_000)) {
            let (g, w) = (ln(x), x.ln());
            // relative error, but near x = 1 (ln x → 0) measure against max(|ln x|, 2^-10)
            let e = (g - w).abs() / w.abs().max(1.0 / 1024.0);
            if e > worst.0 {
                worst = (e, x);
            }
        }
        println!("ln: max err {:.3e} at x = {:e}", worst.0, worst.1);
        assert!(worst.0 <= LN_TOL, "{worst:?}");
        assert_eq!(ln(1.0), 0.0);
        assert_eq!(ln(0.0), f64::NEG_INFINITY);
        assert_eq!(ln(-0.0), f64::NEG_INFINITY);
        assert!(ln(-1.0).is_nan());
        assert!(ln(f64::NAN).is_nan());
        assert_eq!(ln(f64::INFINITY), f64::INFINITY);
        assert!(rel(ln(5e-324), (5e-324f64).ln()) < 1e-15);
    }

    const GAMMAS: [f64; 9] = [0.1, 0.37, 0.5, 0.6, 0.9, 1.0, 0.999_999, 0.000_1, 0.75];

    #[test]
    fn fastmath_pow_vs_std_grid() {
        for &g in &GAMMAS {
            let p = PowGamma::new(g);
            let mut worst = (0.0, 0.0);
            let mut worst_gen = (0.0, 0.0);
            for x in geom(1e-300, 1e6, 300_000)
                .chain(geom(1e-3, 1.0, 100_000))
                .chain(geom(5e-324, 1e-300, 20_000))
                .chain(geom(1e6, 1e308, 20_000))
            {
                let w = x.powf(g);
                if w < f64::MIN_POSITIVE {
                    continue; // subnormal result: relative error meaningless
                }
                let e = rel(p.pow(x), w);
                if e > worst.0 {
                    worst = (e, x);
                }
                let e = rel(p.pow_general(x), w);
                if e > worst_gen.0 {
                    worst_gen = (e, x);
                }
            }
            // ulp by ulp across the table-path edges 2^-64, 2^64 and the sub-interval edges
            for c in [
                2f64.powi(-64),
                2f64.powi(64),
                1.0,
                1.03125,
                1.5,
                1.96875,
                2.0,
                0.75,
            ] {
                let mut x = f64::from_bits(c.to_bits() - 300);
                for _ in 0..600 {
                    let e = rel(p.pow(x), x.powf(g));
                    if e > worst.0 {
                        worst = (e, x);
                    }
                    x = f64::from_bits(x.to_bits() + 1);
                }
            }
            println!(
                "pow γ={g}: max rel err {:.3e} at x = {:e}; exp(γ ln x) path {:.3e} at {:e}",
                worst.0, worst.1, worst_gen.0, worst_gen.1
            );
            assert!(worst.0 <= POW_TOL, "γ = {g}: {worst:?}");
            assert!(worst_gen.0 <= POW_TOL, "γ = {g}: {worst_gen:?}");
        }
    }

    #[test]
    fn fastmath_pow_special_values() {
        for &g in &GAMMAS {
            let p = PowGamma::new(g);
            assert_eq!(p.pow(0.0), 0.0);
            assert_eq!(p.pow(0.0).to_bits(), 0); // +0
            assert_eq!(p.pow(-0.0), 0.0);
            assert!(rel(p.pow(1.0), 1.0) <= POW_TOL); // not exactly 1 on the table path
            assert_eq!(p.pow(f64::INFINITY), f64::INFINITY);
            assert!(p.pow(f64::NAN).is_nan());
            assert!(p.pow(-1.0).is_nan());
            assert!(p.pow(5e-324) > 0.0);
            assert_eq!(p.gamma(), g);
        }
        // γ = 1 and ½ are the exact shortcuts
        assert_eq!(PowGamma::new(1.0).pow(0.3), 0.3);
        assert_eq!(PowGamma::new(0.5).pow(2.0), 2f64.sqrt());
        // outside the observer's (0, 1]: still libm-like
        let p2 = PowGamma::new(2.0);
        assert!(rel(p2.pow(3.0), 9.0) < 1e-15);
        assert_eq!(p2.pow(1e200), f64::INFINITY);
        assert_eq!(p2.pow(1e-200), 0.0);
        let pm = PowGamma::new(-0.5);
        assert_eq!(pm.pow(0.0), f64::INFINITY);
        assert_eq!(pm.pow(f64::INFINITY), 0.0);
        assert!(rel(pm.pow(4.0), 0.5) < 1e-15);
    }

    #[test]
    fn fastmath_pow_monotone() {
        for &g in &GAMMAS {
            let p = PowGamma::new(g);
            let mut prev = 0.0;
            let mut x = 1e-300;
            while x < 1e6 {
                let v = p.pow(x);
                assert!(v >= prev, "γ={g} x={x:e}");
                prev = v;
                x *= 1.001;
            }
            // around 1 (the ln m interval boundaries √½, √2 and the binade edges)
            for c in [
                core::f64::consts::FRAC_1_SQRT_2,
                1.0,
                core::f64::consts::SQRT_2,
                2.0,
            ] {
                let mut x = c * (1.0 - 1e-12);
                let mut prev = p.pow(x);
                for _ in 0..2000 {
                    x = f64::from_bits(x.to_bits() + 1_000);
                    let v = p.pow(x);
                    assert!(v >= prev, "γ={g} x={x:e}");
                    prev = v;
                }
            }
        }
    }

    #[test]
    fn fastmath_tanh_vs_std_grid() {
        let mut worst = (0.0, 0.0);
        let mut check = |y: f64| {
            for y in [y, -y] {
                let e = rel(tanh(y), y.tanh());
                if e > worst.0 {
                    worst = (e, y);
                }
            }
        };
        let n = 400_000;
        for i in 0..=n {
            check(45.0 * i as f64 / n as f64); // linear 0..45 (through 0.625, 5, 20, 22, 40)
        }
        for i in 0..=n {
            check(0.6 + 0.05 * i as f64 / n as f64); // dense around the switch at 0.625
            check(0.019 + 0.002 * i as f64 / n as f64); // and around the series' end at 0.02
        }
        for y in geom(1e-300, 1e3, 200_000).chain(geom(1e-4, 0.1, 100_000)) {
            check(y);
        }
        for y in [
            1e-20,
            1e-8,
            0.5,
            1.0,
            5.0,
            20.0,
            40.0,
            5e-324,
            f64::MIN_POSITIVE,
        ] {
            check(y);
        }
        println!("tanh: max rel err {:.3e} at y = {:e}", worst.0, worst.1);
        assert!(worst.0 <= TANH_TOL, "{worst:?}");
    }

    #[test]
    fn fastmath_tanh_special_and_symmetry() {
        assert_eq!(tanh(0.0).to_bits(), 0);
        assert_eq!(tanh(-0.0).to_bits(), (-0.0f64).to_bits());
        assert_eq!(tanh(22.0), 1.0);
        assert_eq!(tanh(-30.0), -1.0);
        assert_eq!(tanh(f64::INFINITY), 1.0);
        assert_eq!(tanh(f64::NEG_INFINITY), -1.0);
        assert!(tanh(f64::NAN).is_nan());
        assert_eq!(tanh(5e-324), 5e-324);
        let mut prev = -1.0;
        let mut y = -25.0;
        while y < 25.0 {
            let t = tanh(y);
            assert_eq!(t, -tanh(-y), "odd at {y}");
            assert!(t >= prev, "monotone at {y}");
            assert!(t.abs() <= 1.0);
            prev = t;
            y += 1e-4;
        }
        // across the 0.625 switch, ulp by ulp
        let mut y = f64::from_bits(0.625f64.to_bits() - 5000);
        let mut prev = tanh(y);
        for _ in 0..10_000 {
            y = f64::from_bits(y.to_bits() + 1);
            let t = tanh(y);
            assert!(t >= prev, "monotone at {y:e}");
            prev = t;
        }
    }

    /// A long deterministic random scan (xorshift), for the documented maxima:
    /// `cargo test --release --lib fastmath_scan -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn fastmath_scan_many() {
        let mut st = 0x9e37_79b9_7f4a_7c15u64;
        let mut u = move || {
            st ^= st << 13;
            st ^= st >> 7;
            st ^= st << 17;
            (st >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 20_000_000;
        let mut wp = (0.0, 0.0, 0.0);
        let mut wt = (0.0, 0.0);
        let mut we = (0.0, 0.0);
        let mut wl = (0.0, 0.0);
        for _ in 0..n {
            let g = if u() < 0.5 { 0.6 } else { u().max(1e-3) };
            let x = (-690.0 + 704.0 * u()).exp(); // 1e-300 .. 1.2e6
            let e = rel(PowGamma::new(g).pow(x), x.powf(g));
            if e > wp.0 {
                wp = (e, x, g);
            }
            let y = if u() < 0.5 {
                25.0 * u()
            } else {
                (-20.0 + 23.0 * u()).exp()
            };
            let e = rel(tanh(y), y.tanh());
            if e > wt.0 {
                wt = (e, y);
            }
            let x = -708.0 + 1417.0 * u();
            let e = rel(exp(x), x.exp());
            if e > we.0 {
                we = (e, x);
            }
            let x = (-690.0 + 1380.0 * u()).exp();
            let (a, b) = (ln(x), x.ln());
            let e = (a - b).abs() / b.abs().max(1.0 / 1024.0);
            if e > wl.0 {
                wl = (e, x);
            }
        }
        println!("scan {n}: pow {wp:?}\n tanh {wt:?}\n exp {we:?}\n ln {wl:?}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]

        #[test]
        fn fastmath_prop_pow(x in 1e-300f64..1e6, lg in -30.0f64..14.0, g in 1e-3f64..=1.0) {
            for x in [x, lg.exp()] {
                let p = PowGamma::new(g);
                let w = x.powf(g);
                prop_assert!(rel(p.pow(x), w) <= POW_TOL, "x={x:e} γ={g} {} vs {w}", p.pow(x));
            }
        }

        #[test]
        fn fastmath_prop_tanh(y in -50.0f64..50.0, ly in -700.0f64..3.0) {
            for y in [y, ly.exp(), -ly.exp()] {
                prop_assert!(rel(tanh(y), y.tanh()) <= TANH_TOL, "y={y:e}");
                prop_assert_eq!(tanh(y), -tanh(-y));
            }
        }

        #[test]
        fn fastmath_prop_exp_ln(x in -708.0f64..709.0, u in 1e-300f64..1e300) {
            prop_assert!(rel(exp(x), x.exp()) <= EXP_TOL, "x={x}");
            let (g, w) = (ln(u), u.ln());
            prop_assert!((g - w).abs() <= LN_TOL * w.abs().max(1.0 / 1024.0), "u={u:e}");
        }
    }
}
