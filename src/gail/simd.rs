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
//! The table (2 x 128 u64) is `2^(k/128) = H_k (1 + T_k)` with `H_k` the double nearest to
//! `2^(k/128)` and `T_k` the double nearest to the relative remainder. It is a constant: its
//! computation from that definition by exact integer arithmetic (a 128-th root of
//! `2^(k + 128 * 200)`, `table_from_definition`) took 1.6 % of a 1M-frame training process,
//! so the test `the_table_is_its_definition` recomputes it instead.

use std::sync::OnceLock;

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
#[inline(always)]
fn table() -> &'static [u64; 2 * N] {
    &TABLE
}

/// [`table`]'s values (also glibc's `__exp_data.tab`).
#[rustfmt::skip]
const TABLE: [u64; 2 * N] = [
    0x0000_0000_0000_0000, 0x3ff0_0000_0000_0000, 0x3c9b_3b4f_1a88_bf6e, 0x3fef_f63d_a9fb_3335,
    0xbc71_6013_9cd8_dc5d, 0x3fef_ec9a_3e77_8061, 0xbc90_5e7a_1087_66d1, 0x3fef_e315_e86e_7f85,
    0x3c8c_d252_3567_f613, 0x3fef_d9b0_d315_8574, 0xbc8b_ce80_23f9_8efa, 0x3fef_d06b_29dd_f6de,
    0x3c60_f74e_61e6_c861, 0x3fef_c745_1875_9bc8, 0x3c90_a3e4_5b33_d399, 0x3fef_be3e_cac6_f383,
    0x3c97_9aa6_5d83_7b6d, 0x3fef_b558_6cf9_890f, 0x3c8e_b51a_92fd_effc, 0x3fef_ac92_2b72_47f7,
    0x3c3e_be3d_702f_9cd1, 0x3fef_a3ec_32d3_d1a2, 0xbc6a_0334_8990_6e0b, 0x3fef_9b66_affe_d31b,
    0xbc95_5652_2a2f_bd0e, 0x3fef_9301_d012_5b51, 0xbc50_80ef_8c4e_ea55, 0x3fef_8abd_c06c_31cc,
    0xbc91_c923_b9d5_f416, 0x3fef_829a_aea9_2de0, 0x3c80_d3e3_e95c_55af, 0x3fef_7a98_c8a5_8e51,
    0xbc80_1b15_eaa5_9348, 0x3fef_72b8_3c7d_517b, 0xbc8f_1ff0_55de_323d, 0x3fef_6af9_388c_8dea,
    0x3c8b_898c_3f13_53bf, 0x3fef_635b_eb6f_cb75, 0xbc96_d99c_7611_eb26, 0x3fef_5be0_8404_5cd4,
    0x3c9a_ecf7_3e3a_2f60, 0x3fef_5487_3168_b9aa, 0xbc8f_e782_cb86_389d, 0x3fef_4d50_22fc_d91d,
    0x3c8a_6f41_44a6_c38d, 0x3fef_463b_8862_8cd6, 0x3c80_7a05_b0e4_047d, 0x3fef_3f49_917d_dc96,
    0x3c96_8efd_e3a8_a894, 0x3fef_387a_6e75_6238, 0x3c87_5e18_f274_487d, 0x3fef_31ce_4fb2_a63f,
    0x3c80_472b_981f_e7f2, 0x3fef_2b45_65e2_7cdd, 0xbc96_b87b_3f71_085e, 0x3fef_24df_e1f5_6381,
    0x3c82_f7e1_6d09_ab31, 0x3fef_1e9d_f51f_dee1, 0xbc3d_219b_1a6f_bffa, 0x3fef_187f_d0da_d990,
    0x3c8b_3782_720c_0ab4, 0x3fef_1285_a6e4_030b, 0x3c6e_1492_89ce_cb8f, 0x3fef_0caf_a93e_2f56,
    0x3c83_4d75_4db0_abb6, 0x3fef_06fe_0a31_b715, 0x3c86_4201_e2ac_744c, 0x3fef_0170_fc4c_d831,
    0x3c8f_dd39_5dd3_f84a, 0x3fee_fc08_b264_16ff, 0xbc86_a380_3b8e_5b04, 0x3fee_f6c5_5f92_9ff1,
    0xbc92_4aed_cc4b_5068, 0x3fee_f1a7_373a_a9cb, 0xbc99_07f8_1b51_2d8e, 0x3fee_ecae_6d05_d866,
    0xbc71_d1e8_3e94_36d2, 0x3fee_e7db_34e5_9ff7, 0xbc99_1919_b3ce_1b15, 0x3fee_e32d_c313_a8e5,
    0x3c85_9f48_a72a_4c6d, 0x3fee_dea6_4c12_3422, 0xbc93_1260_7a28_698a, 0x3fee_da45_04ac_801c,
    0xbc58_a78f_4817_895b, 0x3fee_d60a_21f7_2e2a, 0xbc7c_2c9b_6749_9a1b, 0x3fee_d1f5_d950_a897,
    0x3c43_63ed_60c2_ac11, 0x3fee_ce08_6061_892d, 0x3c96_6609_3b06_64ef, 0x3fee_ca41_ed1d_0057,
    0x3c6e_cce1_daa1_0379, 0x3fee_c6a2_b5c1_3cd0, 0x3c93_ff8e_3f0f_1230, 0x3fee_c32a_f0d7_d3de,
    0x3c76_90ce_bb7a_afb0, 0x3fee_bfda_d536_2a27, 0x3c93_1dbd_eb54_e077, 0x3fee_bcb2_99fd_dd0d,
    0xbc8f_9434_0071_a38e, 0x3fee_b9b2_769d_2ca7, 0xbc87_decc_dc93_a349, 0x3fee_b6da_a2cf_6642,
    0xbc78_dec6_bd0f_385f, 0x3fee_b42b_569d_4f82, 0xbc86_1246_ec7b_5cf6, 0x3fee_b1a4_ca5d_920f,
    0x3c93_3505_18fd_d78e, 0x3fee_af47_36b5_27da, 0x3c7b_98b7_2f8a_9b05, 0x3fee_ad12_d497_c7fd,
    0x3c90_63e1_e21c_5409, 0x3fee_ab07_dd48_5429, 0x3c34_c785_5019_c6ea, 0x3fee_a926_8a59_46b7,
    0x3c94_32e6_2b64_c035, 0x3fee_a76f_15ad_2148, 0xbc8c_e44a_6199_769f, 0x3fee_a5e1_b976_dc09,
    0xbc8c_33c5_3bef_4da8, 0x3fee_a47e_b03a_5585, 0xbc84_5378_892b_e9ae, 0x3fee_a346_34cc_c320,
    0xbc93_cedd_7856_5858, 0x3fee_a238_8255_2225, 0x3c57_10aa_807e_1964, 0x3fee_a155_d44c_a973,
    0xbc93_b3ef_bf5e_2228, 0x3fee_a09e_667f_3bcd, 0xbc6a_12ad_8734_b982, 0x3fee_a012_750b_dabf,
    0xbc63_67ef_b86d_a9ee, 0x3fee_9fb2_3c65_1a2f, 0xbc80_dc3d_54e0_8851, 0x3fee_9f7d_f951_9484,
    0xbc78_1f64_7e5a_3ecf, 0x3fee_9f75_e8ec_5f74, 0xbc86_ee4a_c08b_7db0, 0x3fee_9f9a_48a5_8174,
    0xbc86_1932_1e55_e68a, 0x3fee_9feb_5642_67c9, 0x3c90_9ccb_5e09_d4d3, 0x3fee_a069_4fde_5d3f,
    0xbc7b_32dc_b94d_a51d, 0x3fee_a114_73eb_0187, 0x3c94_ecfd_5467_c06b, 0x3fee_a1ed_0130_c132,
    0x3c65_ebe1_abd6_6c55, 0x3fee_a2f3_36cf_4e62, 0xbc88_a1c5_2fb3_cf42, 0x3fee_a427_543e_1a12,
    0xbc93_69b6_f13b_3734, 0x3fee_a589_994c_ce13, 0xbc80_5e84_3a19_ff1e, 0x3fee_a71a_4623_c7ad,
    0xbc94_d450_d872_576e, 0x3fee_a8d9_9b44_92ed, 0x3c90_ad67_5b0e_8a00, 0x3fee_aac7_d98a_6699,
    0x3c8d_b72f_c1f0_eab4, 0x3fee_ace5_422a_a0db, 0xbc65_b660_9cc5_e7ff, 0x3fee_af32_16b5_448c,
    0x3c7b_f683_59f3_5f44, 0x3fee_b1ae_9915_7736, 0xbc93_091f_a71e_3d83, 0x3fee_b45b_0b91_ffc6,
    0xbc5d_a9b8_8b6c_1e29, 0x3fee_b737_b0cd_c5e5, 0xbc6c_23f9_7c90_b959, 0x3fee_ba44_cbc8_520f,
    0xbc92_4343_22f4_f9aa, 0x3fee_bd82_9fde_4e50, 0xbc85_ca6c_d766_8e4b, 0x3fee_c0f1_70ca_07ba,
    0x3c71_affc_2b91_ce27, 0x3fee_c491_82a3_f090, 0x3c6d_d235_e10a_73bb, 0x3fee_c863_19e3_2323,
    0xbc87_c504_2262_2263, 0x3fee_cc66_7b5d_e565, 0x3c8b_1c86_e3e2_31d5, 0x3fee_d09b_ec4a_2d33,
    0xbc91_bbd1_d3bc_bb15, 0x3fee_d503_b23e_255d, 0x3c90_cc31_9cee_31d2, 0x3fee_d99e_1330_b358,
    0x3c84_6984_6e73_5ab3, 0x3fee_de6b_5579_fdbf, 0xbc82_dfcd_978e_9db4, 0x3fee_e36b_bfd3_f37a,
    0x3c8c_1a77_92cb_3387, 0x3fee_e89f_995a_d3ad, 0xbc90_7b8f_4ad1_d9fa, 0x3fee_ee07_298d_b666,
    0xbc55_c3d9_56dc_aeba, 0x3fee_f3a2_b84f_15fb, 0xbc90_a40e_3da6_f640, 0x3fee_f972_8de5_593a,
    0xbc68_d6f4_38ad_9334, 0x3fee_ff76_f2fb_5e47, 0xbc91_eee2_6b58_8a35, 0x3fef_05b0_30a1_064a,
    0x3c74_ffd7_0a5f_ddcd, 0x3fef_0c1e_904b_c1d2, 0xbc91_bdfb_fa92_98ac, 0x3fef_12c2_5bd7_1e09,
    0x3c73_6eae_30af_0cb3, 0x3fef_199b_dd85_529c, 0x3c8e_e332_5c9f_fd94, 0x3fef_20ab_5fff_d07a,
    0x3c84_e08f_d109_59ac, 0x3fef_27f1_2e57_d14b, 0x3c63_cdaf_384e_1a67, 0x3fef_2f6d_9406_e7b5,
    0x3c67_6b2c_6c92_1968, 0x3fef_3720_dcef_9069, 0xbc80_8a18_83cc_b5d2, 0x3fef_3f0b_555d_c3fa,
    0xbc8f_ad5d_3fff_fa6f, 0x3fef_472d_4a07_897c, 0xbc90_0dae_3875_a949, 0x3fef_4f87_080d_89f2,
    0x3c74_a385_a63d_07a7, 0x3fef_5818_dcfb_a487, 0xbc82_919e_2040_220f, 0x3fef_60e3_16c9_8398,
    0x3c8e_5a50_d5c1_92ac, 0x3fef_69e6_03db_3285, 0x3c84_3a59_ac01_6b4b, 0x3fef_7321_f301_b460,
    0xbc82_d521_07b4_3e1f, 0x3fef_7c97_337b_9b5f, 0xbc89_2ab9_3b47_0dc9, 0x3fef_8646_14f5_a129,
    0x3c74_b604_603a_88d3, 0x3fef_902e_e78b_3ff6, 0x3c83_c5ec_519d_7271, 0x3fef_9a51_fbc7_4c83,
    0xbc8f_f712_8fd3_91f0, 0x3fef_a4af_a2a4_90da, 0xbc8d_ae98_e223_747d, 0x3fef_af48_2d8e_67f1,
    0x3c8e_c3bc_41aa_2008, 0x3fef_ba1b_ee61_5a27, 0x3c84_2b94_c3a9_eb32, 0x3fef_c52b_376b_ba97,
    0x3c8a_64a9_31d1_85ee, 0x3fef_d076_5b6e_4540, 0xbc8e_37ba_e43b_e3ed, 0x3fef_dbfd_ad9c_be14,
    0x3c77_893b_4d91_cd9d, 0x3fef_e7c1_819e_90d8, 0x3c53_05c1_4160_cc89, 0x3fef_f3c2_2b8f_71f1,
];

/// [`table`] computed from its definition, by exact integer arithmetic.
#[cfg(test)]
fn table_from_definition() -> [u64; 2 * N] {
    use num_bigint::{BigInt, BigUint, Sign};
    use num_traits::{One, ToPrimitive};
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
    fn the_table_is_its_definition() {
        assert_eq!(table_from_definition(), TABLE);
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
