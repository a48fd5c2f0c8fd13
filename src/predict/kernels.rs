//! The two inner loops of [`super::occupancy`]'s passes, each in a plain version and an AVX2
//! version (chosen at run time) that computes the same doubles: the AVX2 one does the plain
//! one's multiplications and additions lane by lane, in the same order, with no fused
//! multiply-add, and only gathers the operands four at a time.
//!
//! - [`gather_sum`]: `out[j] = Σ_e cur[slot_l[e nb + j]] · slot_pi[e nb + j]`, from 0, `e`
//!   increasing (a target's predecessors in their fixed order; padding slots add `+0`).
//! - [`backward_row`]: for one action over a block's states, `q = r + γ v_next[next]`,
//!   `acc += m q`, `v += π q`.
//!
//! # Complexity
//! O(len) each; the AVX2 versions do four lanes per instruction.

/// Whether the AVX2 versions can run on this processor.
pub fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
/// Checks the index invariants the AVX2 gathers rely on.
fn check(indices: &[u32], len: usize) {
    assert!(
        indices
            .iter()
            .all(|&i| (i as usize) < len && i < i32::MAX as u32),
        "predict kernels: an index out of range (a bug in the block tables)"
    );
}

/// `out[j] = Σ_{e < d} cur[slot_l[e * nb + j]] * slot_pi[e * nb + j]` (module docs), `nb =
/// out.len()`. `simd`: use the AVX2 version (only where [`avx2`] is true).
pub fn gather_sum(
    cur: &[f64],
    slot_l: &[u32],
    slot_pi: &[f64],
    d: usize,
    out: &mut [f64],
    simd: bool,
) {
    let nb = out.len();
    assert!(slot_l.len() == d * nb && slot_pi.len() == d * nb);
    #[cfg(target_arch = "x86_64")]
    if simd {
        if cfg!(debug_assertions) {
            check(slot_l, cur.len());
        }
        // SAFETY: AVX2 is present (the caller checked `avx2()`); the block tables index
        // below `cur.len()` (checked when built, `BlockTables::build`), lengths asserted above.
        unsafe { avx2::gather_sum(cur, slot_l, slot_pi, d, out) };
        return;
    }
    let _ = simd;
    gather_sum_plain(cur, slot_l, slot_pi, d, out, 0);
}

fn gather_sum_plain(
    cur: &[f64],
    slot_l: &[u32],
    slot_pi: &[f64],
    d: usize,
    out: &mut [f64],
    from: usize,
) {
    let nb = out.len();
    for j in from..nb {
        let mut v = 0.0;
        for e in 0..d {
            v += cur[slot_l[e * nb + j] as usize] * slot_pi[e * nb + j];
        }
        out[j] = v;
    }
}

/// One action's backward step over a block's states (module docs): `acc`, `r`, `pi`, `next`,
/// `mt`, `vc` of one length, `v_next` indexed by `next`.
#[allow(clippy::too_many_arguments)]
pub fn backward_row(
    acc: &mut [f64],
    r: &[f64],
    pi: &[f64],
    next: &[u32],
    mt: &[f64],
    vc: &mut [f64],
    v_next: &[f64],
    gamma: f64,
    simd: bool,
) {
    let n = acc.len();
    assert!(r.len() == n && pi.len() == n && next.len() == n && mt.len() == n && vc.len() == n);
    #[cfg(target_arch = "x86_64")]
    if simd {
        if cfg!(debug_assertions) {
            check(next, v_next.len());
        }
        // SAFETY: as in `gather_sum`: AVX2 present, `next` below `v_next.len()` (built so),
        // lengths asserted.
        unsafe { avx2::backward_row(acc, r, pi, next, mt, vc, v_next, gamma) };
        return;
    }
    let _ = simd;
    backward_row_plain(acc, r, pi, next, mt, vc, v_next, gamma, 0);
}

#[allow(clippy::too_many_arguments)]
fn backward_row_plain(
    acc: &mut [f64],
    r: &[f64],
    pi: &[f64],
    next: &[u32],
    mt: &[f64],
    vc: &mut [f64],
    v_next: &[f64],
    gamma: f64,
    from: usize,
) {
    for l in from..acc.len() {
        let q = r[l] + gamma * v_next[next[l] as usize];
        acc[l] += mt[l] * q;
        vc[l] += pi[l] * q;
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    /// [`super::gather_sum`], four targets per lane group, the rest plain.
    #[target_feature(enable = "avx2")]
    pub unsafe fn gather_sum(
        cur: &[f64],
        slot_l: &[u32],
        slot_pi: &[f64],
        d: usize,
        out: &mut [f64],
    ) {
        let nb = out.len();
        let n4 = nb / 4 * 4;
        let (c, sl, sp) = (cur.as_ptr(), slot_l.as_ptr(), slot_pi.as_ptr());
        let mut j = 0;
        while j < n4 {
            let mut v = _mm256_setzero_pd();
            for e in 0..d {
                let o = e * nb + j;
                let idx = _mm_loadu_si128(sl.add(o).cast::<__m128i>());
                let x = _mm256_i32gather_pd::<8>(c, idx);
                let p = _mm256_loadu_pd(sp.add(o));
                v = _mm256_add_pd(v, _mm256_mul_pd(x, p));
            }
            _mm256_storeu_pd(out.as_mut_ptr().add(j), v);
            j += 4;
        }
        super::gather_sum_plain(cur, slot_l, slot_pi, d, out, n4);
    }

    /// [`super::backward_row`], four states per lane group, the rest plain.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2")]
    pub unsafe fn backward_row(
        acc: &mut [f64],
        r: &[f64],
        pi: &[f64],
        next: &[u32],
        mt: &[f64],
        vc: &mut [f64],
        v_next: &[f64],
        gamma: f64,
    ) {
        let n = acc.len();
        let n4 = n / 4 * 4;
        let g = _mm256_set1_pd(gamma);
        let mut l = 0;
        while l < n4 {
            let idx = _mm_loadu_si128(next.as_ptr().add(l).cast::<__m128i>());
            let vn = _mm256_i32gather_pd::<8>(v_next.as_ptr(), idx);
            let q = _mm256_add_pd(_mm256_loadu_pd(r.as_ptr().add(l)), _mm256_mul_pd(g, vn));
            let a = acc.as_mut_ptr().add(l);
            _mm256_storeu_pd(
                a,
                _mm256_add_pd(
                    _mm256_loadu_pd(a),
                    _mm256_mul_pd(_mm256_loadu_pd(mt.as_ptr().add(l)), q),
                ),
            );
            let w = vc.as_mut_ptr().add(l);
            _mm256_storeu_pd(
                w,
                _mm256_add_pd(
                    _mm256_loadu_pd(w),
                    _mm256_mul_pd(_mm256_loadu_pd(pi.as_ptr().add(l)), q),
                ),
            );
            l += 4;
        }
        super::backward_row_plain(acc, r, pi, next, mt, vc, v_next, gamma, n4);
    }
}
