//! The logistic function over a slice, with the doubles of
//! [`crate::gail::discriminator::sigmoid`] (`1 / (1 + e^-x)` for `x >= 0`, `e^x / (1 + e^x)`
//! otherwise), four lanes at a time where that is proven to give the same bits.
//!
//! The scalar function's cost is the C library's `exp`. The four lanes take their `exp` from
//! the learner's replica of it ([`crate::gail::simd`]: glibc's table method, operation for
//! operation, its table computed from its definition and checked once per process against the
//! scalar `exp`); the rest of the function is the same IEEE additions and divisions as the
//! scalar one. Whether the whole four-lane sigmoid gives the scalar function's bits is checked
//! once per process as well ([`vector_ok`]: a few thousand arguments, bit for bit); where it
//! does not (another C library, a processor without FMA), every value comes from the scalar
//! function. The test `predict_linear::the_vector_sigmoid_gives_the_bits_of_the_scalar_one`
//! compares millions.
//!
//! # Complexity
//! O(len), four lanes per step.

use std::sync::OnceLock;

use crate::gail::discriminator::sigmoid;

/// `σ(x)` in place for every element, the bits of the scalar [`sigmoid`] (module docs).
pub fn sigmoid_in_place(xs: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if vector_ok() {
        // SAFETY: `vector_ok` is true only where AVX2 and FMA are present.
        unsafe { avx2::sigmoid_in_place(xs) };
        return;
    }
    for x in xs.iter_mut() {
        *x = sigmoid(*x);
    }
}

/// Whether the four-lane path gives the scalar function's bits here (module docs): AVX2
/// and FMA present and a fixed set of arguments over the whole main range agreeing bit
/// for bit. Decided once per process.
pub fn vector_ok() -> bool {
    static OK: OnceLock<bool> = OnceLock::new();
    *OK.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if !(std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
                && crate::gail::simd::vector_exp_enabled())
            {
                return false;
            }
            let xs = probe_arguments();
            let mut ys = xs.clone();
            // SAFETY: AVX2 and FMA checked just above.
            unsafe { avx2::sigmoid_in_place(&mut ys) };
            xs.iter()
                .zip(&ys)
                .all(|(&x, &y)| sigmoid(x).to_bits() == y.to_bits())
        }
        #[cfg(not(target_arch = "x86_64"))]
        false
    })
}

/// Arguments for [`vector_ok`]: a grid over `[-600, 600]`, every table index and both
/// edges of the main range, and a fixed pseudo-random spread of exponents and mantissas.
fn probe_arguments() -> Vec<f64> {
    let mut v: Vec<f64> = (-6000..=6000).map(|i| i as f64 * 0.1).collect();
    v.extend((0..512).map(|i| (i as f64 - 256.0) * std::f64::consts::LN_2 / 128.0 + 1e-3));
    v.extend([
        512.0,
        -512.0,
        511.999,
        -511.999,
        2f64.powi(-54),
        -(2f64.powi(-54)),
        0.0,
        -0.0,
    ]);
    let mut z: u64 = 0x9e37_79b9_7f4a_7c15;
    for _ in 0..8192 {
        z = z
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        // Exponents 2^-60 .. 2^10, any mantissa, either sign.
        let e = 963 + (z >> 58) % 71;
        let bits = (z & (1 << 63)) | (e << 52) | (z >> 12 & ((1 << 52) - 1));
        v.push(f64::from_bits(bits));
    }
    v
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use crate::gail::discriminator::sigmoid;
    use crate::gail::simd::avx2::exp4;

    /// [`super::sigmoid_in_place`]: four lanes at a time, the scalar function for the tail.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn sigmoid_in_place(xs: &mut [f64]) {
        let n4 = xs.len() / 4 * 4;
        let one = _mm256_set1_pd(1.0);
        let zero = _mm256_setzero_pd();
        let mut i = 0;
        while i < n4 {
            let p = xs.as_mut_ptr().add(i);
            let x = _mm256_loadu_pd(p);
            // x >= 0: 1 / (1 + exp(-x)); else exp(x) / (1 + exp(x)).
            let pos = _mm256_cmp_pd::<_CMP_GE_OQ>(x, zero);
            let y = _mm256_blendv_pd(x, _mm256_xor_pd(x, _mm256_set1_pd(-0.0)), pos);
            // The learner's replica of the C library's exp, four lanes (its own fallback
            // to the scalar call for the lanes outside the table method's range).
            let e = exp4(y);
            let num = _mm256_blendv_pd(e, one, pos);
            _mm256_storeu_pd(p, _mm256_div_pd(num, _mm256_add_pd(one, e)));
            i += 4;
        }
        for v in &mut xs[n4..] {
            *v = sigmoid(*v);
        }
    }
}
