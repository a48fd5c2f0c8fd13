//! `exp` four lanes at a time, returning bit for bit what the scalar `f64::exp` returns.
//!
//! The learner spends much of its time in `exp` (softmax over 7 actions, probability ratios,
//! sigmoids). `f64::exp` calls the platform libm; on x86-64 glibc (2.28 and later) with AVX2
//! and FMA that is the table-driven algorithm of Szabolcs Nagy (glibc `sysdeps/ieee754/dbl-64/
//! e_exp.c`, N = 128 table entries, degree-5 polynomial, compiled with FMA contraction). This
//! module evaluates the same operations in the same order on four lanes with AVX2/FMA, so
//! every lane is rounded exactly as the scalar call would round it. Lanes outside the fast
//! path (|x| >= 512, NaN) make the whole vector fall back to the scalar call; |x| < 2^-54
//! returns `1 + x`, as glibc does.
//!
//! Guarantee: *exact replica, checked*. The replica is used only when the CPU has AVX2 and
//! FMA and a self-check at first use finds it bit-identical to `f64::exp` on inputs covering
//! every table entry and the whole fast-path range ([`vector_exp_enabled`]); otherwise every
//! caller gets the scalar `f64::exp`. Either way the results are those of `f64::exp`. The test
//! `exp4_matches_libm` checks millions more inputs.
//!
//! Cost: the table (2 x 128 u64) is computed once from its definition, `2^(k/128) = H_k (1 +
//! T_k)` with `H_k` the double nearest to `2^(k/128)` and `T_k` the double nearest to the
//! relative remainder, by exact integer arithmetic (a 128-th root of `2^(k + 128 * 200)`).

use std::sync::OnceLock;

use num_bigint::{BigInt, BigUint, Sign};
use num_traits::{One, ToPrimitive};

pub mod ln;

const TABLE_BITS: u32 = 7;
const N: usize = 1 << TABLE_BITS;
/// The constants of the algorithm, as bit patterns: N / ln 2, the rounding shift 1.5 * 2^52,
/// -ln 2 / N split in a high part with zero low bits and the rest, and the polynomial.
const INV_LN2_N: u64 = 0x4067_1547_652b_82fe;
const SHIFT: u64 = 0x4338_0000_0000_0000;
const NEG_LN2_HI_N: u64 = 0xbf76_2e42_fefa_0000;
const NEG_LN2_LO_N: u64 = 0xbd0c_f79a_bc9e_3b3a;
const C2: u64 = 0x3fdf_ffff_ffff_fdbd;
const C3: u64 = 0x3fc5_5555_5555_543c;
const C4: u64 = 0x3fa5_5555_cf17_2b91;
const C5: u64 = 0x3f81_1111_67a4_d017;

/// `tab[2k]` = bits of T_k, `tab[2k + 1]` = bits of H_k minus `k << 45` (the exponent part
/// `k / N` that the scaled index adds back).
fn table() -> &'static [u64; 2 * N] {
    static TABLE: OnceLock<[u64; 2 * N]> = OnceLock::new();
    TABLE.get_or_init(|| {
        const P: u32 = 200;
        let mut tab = [0u64; 2 * N];
        for k in 0..N {
            // x = floor(2^(k/N) * 2^P), with P + 1 bits.
            let x = (BigUint::one() << (k as u32 + N as u32 * P)).nth_root(N as u32);
            let shift = P - 52;
            let mut mant = &x >> shift;
            if x.bit(u64::from(shift - 1)) {
                mant += 1u32;
            }
            let h_int = &mant << shift;
            let h = mant.to_u64().expect("53-bit mantissa") as f64 * 2f64.powi(-52);
            let diff = BigInt::from(x) - BigInt::from(h_int.clone());
            let q: BigUint = (diff.magnitude() << 140u32) / &h_int;
            let t = q.to_u128().expect("remainder fits") as f64 * 2f64.powi(-140);
            let t = if diff.sign() == Sign::Minus { -t } else { t };
            tab[2 * k] = t.to_bits();
            tab[2 * k + 1] = h.to_bits().wrapping_sub((k as u64) << (52 - TABLE_BITS));
        }
        tab
    })
}

/// The replica on one value with scalar FMAs (`mul_add`): the reference the vector code
/// follows operation by operation, used by the self-check and the tests.
pub fn exp_replica(x: f64) -> f64 {
    let f = f64::from_bits;
    let ax = x.abs();
    if ax < f64::from_bits(0x3c90_0000_0000_0000) {
        return 1.0 + x;
    }
    if ax >= 512.0 || ax.is_nan() {
        return x.exp();
    }
    let tab = table();
    let z = x.mul_add(f(INV_LN2_N), f(SHIFT));
    let ki = z.to_bits();
    let kd = z - f(SHIFT);
    let r = kd.mul_add(f(NEG_LN2_LO_N), kd.mul_add(f(NEG_LN2_HI_N), x));
    let idx = 2 * (ki % N as u64) as usize;
    let top = ki << (52 - TABLE_BITS);
    let tail = f(tab[idx]);
    let sbits = tab[idx + 1].wrapping_add(top);
    let r2 = r * r;
    let p23 = r.mul_add(f(C3), f(C2));
    let p45 = r.mul_add(f(C5), f(C4));
    let tmp = (r2 * r2).mul_add(p45, p23.mul_add(r2, r + tail));
    let scale = f(sbits);
    scale.mul_add(tmp, scale)
}

/// Whether the four-lane replica is in use (AVX2 + FMA present and the self-check passed).
pub fn vector_exp_enabled() -> bool {
    static ENABLED: OnceLock<bool> = OnceLock::new();
    *ENABLED.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                table();
                // SAFETY: the features were just detected.
                return unsafe { avx2::self_check() };
            }
        }
        false
    })
}

/// Self-check inputs: every table index at several fractional positions, over the fast-path
/// range, plus the values the learner feeds most (small negative shifts, zero, tiny).
fn check_inputs() -> Vec<f64> {
    let mut xs = Vec::new();
    let step = std::f64::consts::LN_2 / N as f64;
    let mut k = -745.0 / step;
    while k * step < 512.0 {
        for frac in [0.0, 0.13, 0.5, 0.77, 0.999] {
            xs.push((k + frac) * step);
        }
        k += 7.0;
    }
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    for _ in 0..8192 {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let u = (s >> 11) as f64 / (1u64 << 53) as f64;
        xs.push(-40.0 * u);
        xs.push(2.0 * u - 1.0);
    }
    xs.extend([0.0, -0.0, 1e-300, -1e-17, 1e-16, 600.0, -800.0, f64::NAN]);
    while !xs.len().is_multiple_of(4) {
        xs.push(0.5);
    }
    xs
}

/// `exp` of each element of `x` in place, bit-identical to `f64::exp` per element.
#[inline]
pub fn exp_in_place(x: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if vector_exp_enabled() {
        // SAFETY: enabled only after AVX2 and FMA were detected.
        return unsafe { avx2::exp_slice(x) };
    }
    for v in x.iter_mut() {
        *v = v.exp();
    }
}

/// The AVX2/FMA kernels. Every function here requires AVX2 and FMA at run time.
#[cfg(target_arch = "x86_64")]
pub mod avx2 {
    use std::arch::x86_64::*;

    use super::*;

    /// `exp` of four lanes (see the module docs).
    ///
    /// # Safety
    /// Requires AVX2 and FMA.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn exp4(x: __m256d) -> __m256d {
        let c = |b: u64| _mm256_set1_pd(f64::from_bits(b));
        let ax = _mm256_andnot_pd(_mm256_set1_pd(-0.0), x);
        let ok = _mm256_cmp_pd::<_CMP_LT_OQ>(ax, _mm256_set1_pd(512.0));
        if _mm256_movemask_pd(ok) != 0xF {
            let mut v = [0.0; 4];
            _mm256_storeu_pd(v.as_mut_ptr(), x);
            return _mm256_loadu_pd(v.map(f64::exp).as_ptr());
        }
        let tiny = _mm256_cmp_pd::<_CMP_LT_OQ>(ax, c(0x3c90_0000_0000_0000));
        let tab = table().as_ptr().cast::<i64>();
        let z = _mm256_fmadd_pd(x, c(INV_LN2_N), c(SHIFT));
        let ki = _mm256_castpd_si256(z);
        let kd = _mm256_sub_pd(z, c(SHIFT));
        let r = _mm256_fmadd_pd(kd, c(NEG_LN2_HI_N), x);
        let r = _mm256_fmadd_pd(kd, c(NEG_LN2_LO_N), r);
        // Four scalar loads per column rather than `vgather`, which microcode mitigations
        // (gather data sampling) have made slower than the loads it replaces.
        let mut k = [0i64; 4];
        _mm256_storeu_si256(k.as_mut_ptr().cast(), ki);
        let j = k.map(|k| 2 * (k as usize & (N - 1)));
        let tail = _mm256_castsi256_pd(_mm256_set_epi64x(
            *tab.add(j[3]),
            *tab.add(j[2]),
            *tab.add(j[1]),
            *tab.add(j[0]),
        ));
        let hi = _mm256_set_epi64x(
            *tab.add(j[3] + 1),
            *tab.add(j[2] + 1),
            *tab.add(j[1] + 1),
            *tab.add(j[0] + 1),
        );
        let sbits = _mm256_add_epi64(hi, _mm256_slli_epi64::<{ 52 - TABLE_BITS as i32 }>(ki));
        let r2 = _mm256_mul_pd(r, r);
        let p23 = _mm256_fmadd_pd(r, c(C3), c(C2));
        let p45 = _mm256_fmadd_pd(r, c(C5), c(C4));
        let t = _mm256_fmadd_pd(p23, r2, _mm256_add_pd(r, tail));
        let tmp = _mm256_fmadd_pd(_mm256_mul_pd(r2, r2), p45, t);
        let scale = _mm256_castsi256_pd(sbits);
        let res = _mm256_fmadd_pd(scale, tmp, scale);
        _mm256_blendv_pd(res, _mm256_add_pd(_mm256_set1_pd(1.0), x), tiny)
    }

    /// [`exp4`] over a slice (the tail through `f64::exp`).
    ///
    /// # Safety
    /// Requires AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn exp_slice(x: &mut [f64]) {
        let mut chunks = x.chunks_exact_mut(4);
        for c in &mut chunks {
            let v = exp4(_mm256_loadu_pd(c.as_ptr()));
            _mm256_storeu_pd(c.as_mut_ptr(), v);
        }
        for v in chunks.into_remainder() {
            *v = v.exp();
        }
    }

    /// Compares [`exp4`] with `f64::exp` on [`check_inputs`].
    ///
    /// # Safety
    /// Requires AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn self_check() -> bool {
        let xs = check_inputs();
        let mut ys = xs.clone();
        exp_slice(&mut ys);
        xs.iter()
            .zip(&ys)
            .all(|(x, y)| x.exp().to_bits() == y.to_bits())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replica_matches_libm_where_libm_is_the_fma_algorithm() {
        if !vector_exp_enabled() {
            eprintln!("vector exp disabled on this machine; nothing to compare");
            return;
        }
        let mut s = 1u64;
        for i in 0..8_000_000u64 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (s >> 11) as f64 / (1u64 << 53) as f64;
            let x = match i % 4 {
                0 => -745.0 * u,
                1 => 1400.0 * u - 700.0,
                2 => 2.0 * u - 1.0,
                _ => f64::from_bits(s),
            };
            assert_eq!(exp_replica(x).to_bits(), x.exp().to_bits(), "x = {x:e}");
        }
    }

    #[test]
    fn exp4_matches_libm() {
        let mut s = 7u64;
        let mut xs = Vec::new();
        for i in 0..8_000_000u64 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (s >> 11) as f64 / (1u64 << 53) as f64;
            xs.push(match i % 3 {
                0 => -60.0 * u,
                1 => 1100.0 * u - 550.0,
                _ => (u - 0.5) * 1e-14,
            });
        }
        let mut ys = xs.clone();
        exp_in_place(&mut ys);
        for (x, y) in xs.iter().zip(&ys) {
            assert_eq!(y.to_bits(), x.exp().to_bits(), "x = {x:e}");
        }
    }
}

/// How a hot loop evaluates `exp`. The loops are generic over it so that each is compiled
/// once with the scalar libm call and once inside an AVX2/FMA function with [`Avx2Exp`]; both
/// give the same bits.
pub trait ExpImpl: Copy {
    /// `exp` of 8 lanes.
    fn exp8(self, x: [f64; 8]) -> [f64; 8];
    /// `exp` of every element, in place.
    fn exp_slice(self, x: &mut [f64]);
    /// `ln` of every element, in place (bit-identical to `f64::ln`).
    fn ln_slice(self, x: &mut [f64]);
}

/// `f64::exp`, one call per value.
#[derive(Clone, Copy, Debug)]
pub struct ScalarExp;

impl ExpImpl for ScalarExp {
    #[inline(always)]
    fn exp8(self, x: [f64; 8]) -> [f64; 8] {
        x.map(f64::exp)
    }

    #[inline(always)]
    fn exp_slice(self, x: &mut [f64]) {
        for v in x.iter_mut() {
            *v = v.exp();
        }
    }

    #[inline(always)]
    fn ln_slice(self, x: &mut [f64]) {
        for v in x.iter_mut() {
            *v = v.ln();
        }
    }
}

/// The four-lane replica. A value exists only when [`vector_exp_enabled`] (AVX2 and FMA
/// present, self-check passed), which is what makes its safe methods sound.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct Avx2Exp(());

#[cfg(target_arch = "x86_64")]
impl Avx2Exp {
    /// The token, when the replica may be used on this machine.
    #[inline]
    pub fn detect() -> Option<Self> {
        vector_exp_enabled().then_some(Avx2Exp(()))
    }
}

#[cfg(target_arch = "x86_64")]
impl ExpImpl for Avx2Exp {
    #[inline(always)]
    fn exp8(self, x: [f64; 8]) -> [f64; 8] {
        use std::arch::x86_64::*;
        let mut out = [0.0; 8];
        // SAFETY: the token proves AVX2 and FMA; the pointers cover 8 f64s.
        unsafe {
            let lo = avx2::exp4(_mm256_loadu_pd(x.as_ptr()));
            let hi = avx2::exp4(_mm256_loadu_pd(x.as_ptr().add(4)));
            _mm256_storeu_pd(out.as_mut_ptr(), lo);
            _mm256_storeu_pd(out.as_mut_ptr().add(4), hi);
        }
        out
    }

    #[inline(always)]
    fn exp_slice(self, x: &mut [f64]) {
        // SAFETY: the token proves AVX2 and FMA.
        unsafe { avx2::exp_slice(x) }
    }

    #[inline(always)]
    fn ln_slice(self, x: &mut [f64]) {
        // The `ln` replica has its own self-check: the exp token does not vouch for it.
        ln::ln_in_place(x)
    }
}

/// Calls `$body` (an expression using the identifier `$x`, an [`ExpImpl`]) with the vector
/// replica inside an AVX2/FMA function when available, else with [`ScalarExp`]. The body is
/// compiled twice; the results are the same bits either way.
#[macro_export]
#[doc(hidden)]
macro_rules! with_exp {
    (|$x:ident| $body:expr) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2,fma")]
            unsafe fn vector<R>(
                f: impl FnOnce($crate::gail::simd::Avx2Exp) -> R,
                t: $crate::gail::simd::Avx2Exp,
            ) -> R {
                f(t)
            }
            match $crate::gail::simd::Avx2Exp::detect() {
                // SAFETY: the token exists only when AVX2 and FMA are present.
                Some(t) => unsafe {
                    vector(
                        #[inline(always)]
                        |$x| $body,
                        t,
                    )
                },
                None => {
                    let $x = $crate::gail::simd::ScalarExp;
                    $body
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let $x = $crate::gail::simd::ScalarExp;
            $body
        }
    }};
}
