//! [`super::adam_loop`] four lanes at a time with AVX2 intrinsics, skipping the square root
//! and the division of elements whose parameter provably keeps its bits.
//!
//! Why: the square root and the division are the loop's bound (one of each per parameter,
//! 983 x 8 parameters per DoorKey minibatch), and a row that no sample touches any more
//! decays its first moment to a subnormal (handled by [`super::decayed_element`]) and then
//! to +0, where it stays while the row gets no gradient. For such an element the update is
//! `p - (+0)`, which is `p` ([`super::Skip`]). The compiler does not vectorise the
//! two-pass form below (it scalarised both passes), hence the intrinsics.
//!
//! Bits: every lane computes the operations of [`super::adam_plain`] on the same operands in
//! the same order (multiplications, additions, a square root, a division and a subtraction,
//! each correctly rounded; no FMA), so each element gets the bits of the scalar loop. The
//! test `adam_avx2_matches_the_formula` (tests/all/numerics.rs) compares them.
//!
//! Cost: per block of [`BLOCK`] 4-element chunks, pass 1 updates the moments and lists, with
//! no branch on the data, the chunks whose new first moment is not all +0; pass 2 updates
//! the parameters of the listed chunks. O(n) per step; the square roots and divisions only
//! for the listed chunks.

use std::arch::x86_64::*;
use std::sync::OnceLock;

use super::{adam_element, Decay, Skip};

/// 4-element chunks per block (the list lives on the stack; a block's moments, 8 KB of
/// them, stay in L1 between the passes).
const BLOCK: usize = 256;

/// Whether the CPU has AVX2 (detected once).
#[inline(always)]
pub(super) fn available() -> bool {
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| std::is_x86_feature_detected!("avx2"))
}

/// [`super::adam_loop`] with the gradient scaled by `coef` when `SCALED`.
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn adam_loop<const SCALED: bool>(
    params: &mut [f64],
    grad: &mut [f64],
    m: &mut [f64],
    v: &mut [f64],
    consts: (f64, f64, f64, f64),
    coef: f64,
) {
    let n = params.len();
    assert!(grad.len() == n && m.len() == n && v.len() == n);
    let (b1, b2, step_size, eps) = consts;
    let scale = |g: f64| if SCALED { g * coef } else { g };
    let shortcut = Decay::new(b1, step_size, eps);
    let skip = Skip::new(step_size, eps).enabled;
    let vb1 = _mm256_set1_pd(b1);
    let vb1c = _mm256_set1_pd(1.0 - b1);
    let vb2 = _mm256_set1_pd(b2);
    let vb2c = _mm256_set1_pd(1.0 - b2);
    let vstep = _mm256_set1_pd(step_size);
    let veps = _mm256_set1_pd(eps);
    let vcoef = _mm256_set1_pd(coef);
    let zero = _mm256_setzero_pd();
    let zero_i = _mm256_setzero_si256();
    let abs_mask = _mm256_set1_epi64x(0x7fff_ffff_ffff_ffff);
    let min_normal = _mm256_set1_epi64x(0x0010_0000_0000_0000);
    let (pp, gp, mp, vp) = (
        params.as_mut_ptr(),
        grad.as_mut_ptr(),
        m.as_mut_ptr(),
        v.as_mut_ptr(),
    );
    // A lane is inert when its gradient is +0, its second moment finite and not negative, and
    // its first moment +0 ([`Skip`]: p keeps its bits) or a subnormal fixed point of the
    // decay ([`Decay::fixed_points`]; with |p| >= 2^-900 [`super::decayed_element`] keeps p).
    let fixed_max = _mm256_set1_epi64x(shortcut.fixed_points() as i64 + 1);
    let p_lo = _mm256_set1_epi64x(2f64.powi(-900).to_bits() as i64 - 1);
    let p_hi = _mm256_set1_epi64x(f64::INFINITY.to_bits() as i64 + 1);
    let inf = _mm256_set1_pd(f64::INFINITY);
    let skip_mask = _mm256_set1_epi64x(-i64::from(skip));
    let inert = |m: __m256d, m_abs: __m256i, g: __m256d, v: __m256d, p: __m256d| -> bool {
        let mb = _mm256_castpd_si256(m);
        let p_abs = _mm256_and_si256(_mm256_castpd_si256(p), abs_mask);
        let g_zero = _mm256_cmpeq_epi64(_mm256_castpd_si256(g), zero_i);
        let v_ok = _mm256_castpd_si256(_mm256_and_pd(
            _mm256_cmp_pd::<_CMP_GE_OQ>(v, zero),
            _mm256_cmp_pd::<_CMP_LT_OQ>(v, inf),
        ));
        let m_zero = _mm256_and_si256(_mm256_cmpeq_epi64(mb, zero_i), skip_mask);
        let m_fixed = _mm256_and_si256(
            _mm256_cmpgt_epi64(m_abs, zero_i),
            _mm256_cmpgt_epi64(fixed_max, m_abs),
        );
        let p_ok = _mm256_and_si256(
            _mm256_cmpgt_epi64(p_abs, p_lo),
            _mm256_cmpgt_epi64(p_hi, p_abs),
        );
        let ok = _mm256_and_si256(
            _mm256_and_si256(g_zero, v_ok),
            _mm256_or_si256(m_zero, _mm256_and_si256(m_fixed, p_ok)),
        );
        _mm256_movemask_pd(_mm256_castsi256_pd(ok)) == 0xf
    };
    // Element `k < n` of the four slices, through the pointers, which alone access the slices
    // in this loop.
    let element = |k: usize| {
        // SAFETY: k < n, and the four slices have length n.
        unsafe {
            (
                &mut *pp.add(k),
                &mut *gp.add(k),
                &mut *mp.add(k),
                &mut *vp.add(k),
            )
        }
    };
    let chunks = n / 4;
    let mut live = [0u32; BLOCK];
    let mut c0 = 0;
    while c0 < chunks {
        let c1 = (c0 + BLOCK).min(chunks);
        let mut n_live = 0;
        for c in c0..c1 {
            let i = 4 * c;
            // SAFETY (all accesses below): i + 4 <= n, and the four slices have length n.
            let mo = unsafe { _mm256_loadu_pd(mp.add(i)) };
            let abs = _mm256_and_si256(_mm256_castpd_si256(mo), abs_mask);
            let g_raw = unsafe { _mm256_loadu_pd(gp.add(i)) };
            let vo = unsafe { _mm256_loadu_pd(vp.add(i)) };
            if inert(mo, abs, g_raw, vo, unsafe { _mm256_loadu_pd(pp.add(i)) }) {
                // What the formula and [`super::decayed_element`] give: m and p keep their
                // bits, g is already +0, v <- b2 * v + 0.
                let vn = _mm256_add_pd(_mm256_mul_pd(vb2, vo), zero);
                unsafe { _mm256_storeu_pd(vp.add(i), vn) };
                continue;
            }
            let sub = _mm256_and_si256(
                _mm256_cmpgt_epi64(abs, zero_i),
                _mm256_cmpgt_epi64(min_normal, abs),
            );
            if _mm256_testz_si256(sub, sub) == 0 {
                // A subnormal first moment: element by element, as the scalar loop does.
                for k in i..i + 4 {
                    adam_element(&shortcut, element(k), consts, &scale);
                }
                continue;
            }
            let mut g = g_raw;
            if SCALED {
                g = _mm256_mul_pd(g, vcoef);
            }
            unsafe { _mm256_storeu_pd(gp.add(i), zero) };
            // m = b1 * m + (1 - b1) * g
            let mn = _mm256_add_pd(_mm256_mul_pd(vb1, mo), _mm256_mul_pd(vb1c, g));
            // v = b2 * v + ((1 - b2) * g) * g
            let vn = _mm256_add_pd(
                _mm256_mul_pd(vb2, vo),
                _mm256_mul_pd(_mm256_mul_pd(vb2c, g), g),
            );
            unsafe {
                _mm256_storeu_pd(mp.add(i), mn);
                _mm256_storeu_pd(vp.add(i), vn);
            }
            let m_zero = _mm256_cmpeq_epi64(_mm256_castpd_si256(mn), zero_i);
            let v_ok = _mm256_castpd_si256(_mm256_cmp_pd::<_CMP_GE_OQ>(vn, zero));
            let keep = _mm256_movemask_pd(_mm256_castsi256_pd(_mm256_and_si256(m_zero, v_ok)));
            live[n_live] = c as u32;
            n_live += usize::from(!(skip & (keep == 0xf)));
        }
        for &c in &live[..n_live] {
            let i = 4 * c as usize;
            unsafe {
                // p = p - (step_size * m) / (sqrt(v) + eps)
                let denom = _mm256_add_pd(_mm256_sqrt_pd(_mm256_loadu_pd(vp.add(i))), veps);
                let upd = _mm256_div_pd(_mm256_mul_pd(vstep, _mm256_loadu_pd(mp.add(i))), denom);
                _mm256_storeu_pd(pp.add(i), _mm256_sub_pd(_mm256_loadu_pd(pp.add(i)), upd));
            }
        }
        c0 = c1;
    }
    for k in 4 * chunks..n {
        adam_element(&shortcut, element(k), consts, &scale);
    }
}
