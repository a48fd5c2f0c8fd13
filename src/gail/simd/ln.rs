//! `ln` four lanes at a time, returning bit for bit what the scalar `f64::ln` returns.
//!
//! The PPO forward pass takes one `ln` per sample per epoch (the softmax's log-normaliser).
//! On x86-64 glibc (2.28 and later) with FMA, `f64::ln` is Szabolcs Nagy's table-driven
//! algorithm (glibc `sysdeps/ieee754/dbl-64/e_log.c`, N = 128 subintervals, a degree-6
//! polynomial, and a separate degree-12 polynomial with an exact `r^2 / 2` split for inputs
//! within about 1/16 of 1). This module evaluates the same operations in the same order on four
//! lanes, with the FMA contractions of glibc's FMA build (`__ieee754_log_fma`, read off its
//! disassembly), so every lane rounds as the scalar call does. Lanes outside the normal
//! positive range (zero, subnormal, negative, infinite, NaN) make the whole vector fall back
//! to the scalar call.
//!
//! Guarantee: *exact replica, checked*. Unlike `exp`'s table, glibc's `1/c` and `log(c)` are
//! not a closed form of `k` (each `c` was searched for so that `log(c)` rounds well), so they
//! are glibc's own values (`__log_data` of glibc 2.36, as stored in its `libm.so.6`). The
//! replica is used only when AVX2 and FMA are present and a self-check at first use finds it
//! bit-identical to `f64::ln` on every subinterval, both sides of the near-1 boundary and the
//! softmax's range [1, 7] ([`vector_ln_enabled`]); on any other libm it is off and every
//! caller gets `f64::ln`. Either way the results are those of `f64::ln`. The test
//! `ln4_matches_libm` checks millions more inputs.
//!
//! Cost: per lane the work of the scalar call, without the call and its branches; both paths
//! are computed and blended, so a vector costs about two scalar paths.

use std::sync::OnceLock;

const TABLE_BITS: u32 = 7;
const N: usize = 1 << TABLE_BITS;
/// x = 2^k z with z in [OFF, 2 OFF): the subintervals are centred on the table's `c`.
const OFF: u64 = 0x3fe6_0000_0000_0000;
/// The near-1 path: `x` with bits in [LO, HI), i.e. x in [1 - 2^-4, 1 + 0x1.09p-4).
const LO: u64 = 0x3fee_0000_0000_0000;
const HI: u64 = 0x3ff1_0900_0000_0000;
const LN2_HI: u64 = 0x3fe6_2e42_fefa_3800;
const LN2_LO: u64 = 0x3d2e_f357_93c7_6730;
/// log1p(r) - r ~ r^2 (A0 + r A1 + r^2 A2 + ...) on |r| < 1/256.
const A: [u64; 5] = [
    0xbfe0_0000_0000_0001,
    0x3fd5_5555_5551_305b,
    0xbfcf_ffff_ffeb_4590,
    0x3fc9_99b3_24f1_0111,
    0xbfc5_5575_e506_c89f,
];
/// log(1 + r) ~ r + B0 r^2 + r^3 (B1 + r B2 + ...) near 1.
const B: [u64; 11] = [
    0xbfe0_0000_0000_0000,
    0x3fd5_5555_5555_5577,
    0xbfcf_ffff_ffff_fdcb,
    0x3fc9_9999_9995_dd0c,
    0xbfc5_5555_5567_45a7,
    0x3fc2_4924_a344_de30,
    0xbfbf_ffff_a442_3d65,
    0x3fbc_7184_282a_d6ca,
    0xbfb9_99eb_43b0_68ff,
    0x3fb7_8182_f7af_d085,
    0xbfb5_5213_75d1_45cd,
];
/// 2^27: splits r into a 26-bit head whose square is exact.
const SPLIT: u64 = 0x41a0_0000_0000_0000;

/// `TAB[i] = [1/c_i, log(c_i)]`, glibc's `__log_data.tab`.
#[rustfmt::skip]
const TAB: [[u64; 2]; N] = [
    [0x3ff7_34f0_c3e0_de9f, 0xbfd7_cc7f_79e6_9000],
    [0x3ff7_1378_6a2c_e91f, 0xbfd7_6fee_c20d_0000],
    [0x3ff6_f260_08fa_b5a0, 0xbfd7_13e3_1351_e000],
    [0x3ff6_d1a6_1f13_8c7d, 0xbfd6_b85b_3828_7800],
    [0x3ff6_b149_0bc5_b4d1, 0xbfd6_5d55_9080_7800],
    [0x3ff6_9147_332f_0cba, 0xbfd6_02d0_7618_0000],
    [0x3ff6_719f_1822_4223, 0xbfd5_a8ca_8690_9000],
    [0x3ff6_524f_99a5_1ed9, 0xbfd5_4f43_5603_5000],
    [0x3ff6_3356_aa8f_24c4, 0xbfd4_f637_c36b_4000],
    [0x3ff6_14b3_6b9d_dc14, 0xbfd4_9da7_fda8_5000],
    [0x3ff5_f664_52c6_5c4c, 0xbfd4_4592_3989_a800],
    [0x3ff5_d867_b591_2c4f, 0xbfd3_edf4_39b0_b800],
    [0x3ff5_babc_cb5b_90de, 0xbfd3_96ce_448f_7000],
    [0x3ff5_9d61_f2d9_1a78, 0xbfd3_401e_17bd_a000],
    [0x3ff5_8056_1246_5687, 0xbfd2_e9e2_ef46_8000],
    [0x3ff5_6397_cee7_6bd3, 0xbfd2_941b_3830_e000],
    [0x3ff5_4725_e2a7_7f93, 0xbfd2_3ec5_8cda_8800],
    [0x3ff5_2aff_4206_4583, 0xbfd1_e9e1_2927_9000],
    [0x3ff5_0f22_dbb2_bddf, 0xbfd1_956d_2b48_f800],
    [0x3ff4_f38f_4734_ded7, 0xbfd1_4167_9ab9_f800],
    [0x3ff4_d843_cfde_2840, 0xbfd0_edd0_94ef_9800],
    [0x3ff4_bd3e_c078_a3c8, 0xbfd0_9aa5_18db_1000],
    [0x3ff4_a27f_c3e0_258a, 0xbfd0_47e6_5263_b800],
    [0x3ff4_8805_24d4_8434, 0xbfcf_eb22_4586_f000],
    [0x3ff4_6dce_1b19_2d0b, 0xbfcf_474a_7517_b000],
    [0x3ff4_53d9_d339_1854, 0xbfce_a444_3d10_3000],
    [0x3ff4_3a27_44b4_845a, 0xbfce_020d_44e9_b000],
    [0x3ff4_20b5_4115_f8fb, 0xbfcd_60a2_2977_f000],
    [0x3ff4_0782_da3e_f4b1, 0xbfcc_c001_0495_9000],
    [0x3ff3_ee8f_5d57_fe8f, 0xbfcc_2029_5689_1000],
    [0x3ff3_d5d9_a00b_4ce9, 0xbfcb_8117_8d81_1000],
    [0x3ff3_bd60_c010_c12b, 0xbfca_e2c9_ccd3_d000],
    [0x3ff3_a524_2b75_dab8, 0xbfca_4540_2e12_9000],
    [0x3ff3_8d22_cd9f_d002, 0xbfc9_a877_681d_f000],
    [0x3ff3_755b_c584_7a1c, 0xbfc9_0c6d_6948_3000],
    [0x3ff3_5dce_49ad_36e2, 0xbfc8_7120_a645_c000],
    [0x3ff3_4679_984d_d440, 0xbfc7_d68f_b414_3000],
    [0x3ff3_2f5c_ceff_cb24, 0xbfc7_3cb8_3c62_7000],
    [0x3ff3_1877_75a1_0d49, 0xbfc6_a39a_9b37_6000],
    [0x3ff3_01c8_373e_3990, 0xbfc6_0b31_54b7_a000],
    [0x3ff2_eb4e_bb95_f841, 0xbfc5_737d_7624_3000],
    [0x3ff2_d50a_0219_a9d1, 0xbfc4_dc7b_8fc2_3000],
    [0x3ff2_bef9_a8b7_fd2a, 0xbfc4_462c_51d2_0000],
    [0x3ff2_a91c_7a0c_1bab, 0xbfc3_b08a_bc83_0000],
    [0x3ff2_9372_6014_b530, 0xbfc3_1b99_6b49_0000],
    [0x3ff2_7dfa_5757_a1f5, 0xbfc2_8754_90a4_4000],
    [0x3ff2_68b3_9b1d_3bbf, 0xbfc1_f3b9_f879_a000],
    [0x3ff2_539d_838f_f5bd, 0xbfc1_60c8_252c_a000],
    [0x3ff2_3eb7_aac9_083b, 0xbfc0_ce7f_57f7_2000],
    [0x3ff2_2a01_2ba9_40b6, 0xbfc0_3cdc_49fe_a000],
    [0x3ff2_1579_96cc_4132, 0xbfbf_57bd_bc4b_8000],
    [0x3ff2_0120_1dd2_fc9b, 0xbfbe_3708_9640_4000],
    [0x3ff1_ecf4_494d_480b, 0xbfbd_1798_3ef9_4000],
    [0x3ff1_d8f5_528f_6569, 0xbfbb_f967_4ed8_a000],
    [0x3ff1_c523_1157_7e7c, 0xbfba_dc79_202f_6000],
    [0x3ff1_b17c_74cb_26e9, 0xbfb9_c0c3_e728_8000],
    [0x3ff1_9e01_0c2c_1ab6, 0xbfb8_a646_b372_c000],
    [0x3ff1_8ab0_7bb6_70bd, 0xbfb7_8d01_b3ac_0000],
    [0x3ff1_778a_25ef_bcb6, 0xbfb6_74f1_4538_0000],
    [0x3ff1_648d_354c_31da, 0xbfb5_5e0e_6d87_8000],
    [0x3ff1_51b9_9027_5fdd, 0xbfb4_485c_dea1_e000],
    [0x3ff1_3f0e_a432_d24c, 0xbfb3_33d9_4d6a_a000],
    [0x3ff1_2c8b_7210_f9da, 0xbfb2_2079_f8c5_6000],
    [0x3ff1_1a30_28ec_b531, 0xbfb1_0e46_9862_2000],
    [0x3ff1_07fb_da84_34af, 0xbfaf_fa6c_6ad2_0000],
    [0x3ff0_f5ee_0f4e_6bb3, 0xbfad_da8d_4a77_4000],
    [0x3ff0_e406_5d2a_9fce, 0xbfab_bcec_e485_0000],
    [0x3ff0_d244_632c_a521, 0xbfa9_a189_4012_c000],
    [0x3ff0_c0a7_7ce2_981a, 0xbfa7_8858_3302_c000],
    [0x3ff0_af2f_83c6_36d1, 0xbfa5_715e_67d6_8000],
    [0x3ff0_9ddb_98a0_1339, 0xbfa3_5c8a_4965_8000],
    [0x3ff0_8cab_af52_e7df, 0xbfa1_49e3_6415_4000],
    [0x3ff0_7b9f_2f4e_28fb, 0xbf9e_72c0_82eb_8000],
    [0x3ff0_6ab5_8c35_8f19, 0xbf9a_55f1_5252_8000],
    [0x3ff0_59ee_a5ec_f92c, 0xbf96_3d62_cf81_8000],
    [0x3ff0_4949_cdd1_2c90, 0xbf92_28fb_8caa_0000],
    [0x3ff0_38c6_c6f0_ada9, 0xbf8c_317b_20f9_0000],
    [0x3ff0_2865_1379_32a9, 0xbf84_1935_5daa_0000],
    [0x3ff0_1824_27ea_7348, 0xbf78_1203_c2ec_0000],
    [0x3ff0_0804_0614_b195, 0xbf60_0409_7924_0000],
    [0x3fef_e01f_f726_fa1a, 0x3f6f_eff3_8490_0000],
    [0x3fef_a11c_c261_ea74, 0x3f87_dc41_353d_0000],
    [0x3fef_6310_b081_992e, 0x3f93_cea3_c4c2_8000],
    [0x3fef_25f6_3cee_adcd, 0x3f9b_9fc1_1489_0000],
    [0x3fee_e9c8_0391_13e7, 0x3fa1_b0d8_ce11_0000],
    [0x3fee_ae80_78cb_b1ab, 0x3fa5_8a5b_d001_c000],
    [0x3fee_741a_a29d_0c9b, 0x3fa9_5c83_40d8_8000],
    [0x3fee_3a91_830a_99b5, 0x3fad_276a_ef57_8000],
    [0x3fee_01e0_0960_9a56, 0x3fb0_7598_e598_c000],
    [0x3fed_ca01_e577_bb98, 0x3fb2_53f5_e30d_2000],
    [0x3fed_92f2_0b7c_9103, 0x3fb4_2edd_8b38_0000],
    [0x3fed_5cac_66fb_5cce, 0x3fb6_0659_8757_c000],
    [0x3fed_272c_aa5e_de9d, 0x3fb7_da76_356a_0000],
    [0x3fec_f26e_3e6b_2ccd, 0x3fb9_ab43_4e1c_6000],
    [0x3fec_be6d_a2a7_7902, 0x3fbb_78c7_bb0d_6000],
    [0x3fec_8b26_6d37_086d, 0x3fbd_4313_32e7_2000],
    [0x3fec_5894_bd5d_5804, 0x3fbf_0a31_71de_6000],
    [0x3fec_26b5_33bb_9f8c, 0x3fc0_6715_2b91_4000],
    [0x3feb_f583_eeec_e73f, 0x3fc1_4785_8292_b000],
    [0x3feb_c4fd_75db_96c1, 0x3fc2_266e_cdca_3000],
    [0x3feb_951e_0c86_4a28, 0x3fc3_03d7_a6c5_5000],
    [0x3feb_65e2_c5ef_3e2c, 0x3fc3_dfc3_3c33_1000],
    [0x3feb_3748_67c9_888b, 0x3fc4_ba36_6b7a_8000],
    [0x3feb_094b_211d_304a, 0x3fc5_9339_28d1_f000],
    [0x3fea_dbe8_85f2_ef7e, 0x3fc6_6acd_2418_f000],
    [0x3fea_af1d_3160_3da2, 0x3fc7_40f8_ec66_9000],
    [0x3fea_82e6_3fd3_58a7, 0x3fc8_15c0_f51a_f000],
    [0x3fea_5740_ef09_738b, 0x3fc8_e929_54f6_8000],
    [0x3fea_2c2a_90ab_4b27, 0x3fc9_bb36_02f8_4000],
    [0x3fea_01a0_1393_f2d1, 0x3fca_8bed_1c2c_0000],
    [0x3fe9_d79f_24db_3c1b, 0x3fcb_5b51_5c01_d000],
    [0x3fe9_ae25_05c7_b190, 0x3fcc_2967_ccbc_c000],
    [0x3fe9_852e_f297_ce2f, 0x3fcc_f635_d548_6000],
    [0x3fe9_5cba_eea4_4b75, 0x3fcd_c1bd_3446_c000],
    [0x3fe9_34c6_9de7_4838, 0x3fce_8c01_b8cf_e000],
    [0x3fe9_0d4f_2f67_52e6, 0x3fcf_5509_c017_9000],
    [0x3fe8_e652_8eff_d79d, 0x3fd0_0e6c_121f_b800],
    [0x3fe8_bfce_9fcc_007c, 0x3fd0_71b8_0e93_d000],
    [0x3fe8_99c0_dabe_c30e, 0x3fd0_d46b_9e86_7000],
    [0x3fe8_7427_aa23_17fb, 0x3fd1_3687_334b_d000],
    [0x3fe8_4f00_acb3_9a08, 0x3fd1_980d_6723_4800],
    [0x3fe8_2a49_e865_3e55, 0x3fd1_f8ff_e0cc_8000],
    [0x3fe8_0601_95f4_0260, 0x3fd2_595f_d763_6800],
    [0x3fe7_e225_63e0_a329, 0x3fd2_b930_0914_a800],
    [0x3fe7_beb3_77dc_b5ad, 0x3fd3_1872_1043_6000],
    [0x3fe7_9baa_6797_25c2, 0x3fd3_7726_6dec_1800],
    [0x3fe7_7907_f217_0657, 0x3fd3_d54f_fbaf_3000],
    [0x3fe7_56ca_dbd6_130c, 0x3fd4_32ee_e32f_e000],
];

/// The near-1 path, scalar: glibc's operations with its FMA build's contractions.
#[inline(always)]
fn near_one(x: f64) -> f64 {
    let b = B.map(f64::from_bits);
    let r = x - 1.0;
    let r2 = r * r;
    let r3 = r * r2;
    let p1 = r2.mul_add(b[3], r.mul_add(b[2], b[1]));
    let p2 = r2.mul_add(b[6], r.mul_add(b[5], b[4]));
    let p3 = r3.mul_add(b[10], r2.mul_add(b[9], r.mul_add(b[8], b[7])));
    let inner = p3.mul_add(r3, p2).mul_add(r3, p1);
    let split = f64::from_bits(SPLIT);
    let rhi = (-split).mul_add(r, r.mul_add(split, r));
    let rhi2 = rhi * rhi;
    let rlo = r - rhi;
    let hi = rhi2.mul_add(b[0], r);
    let lo = rhi2.mul_add(b[0], r - hi);
    let lo = (b[0] * rlo).mul_add(rhi + r, lo);
    hi + inner.mul_add(r3, lo)
}

/// The replica on one value with scalar FMAs (`mul_add`): the reference the vector code
/// follows operation by operation, used by the tests.
pub fn ln_replica(x: f64) -> f64 {
    let f = f64::from_bits;
    let ix = x.to_bits();
    if ix.wrapping_sub(LO) < HI - LO {
        return near_one(x);
    }
    if !(0x0010_0000_0000_0000..0x7ff0_0000_0000_0000).contains(&ix) {
        return x.ln();
    }
    let tmp = ix.wrapping_sub(OFF);
    let i = (tmp >> (52 - TABLE_BITS)) as usize & (N - 1);
    let kd = ((tmp as i64) >> 52) as f64;
    let z = f(ix - (tmp & (0xfff << 52)));
    let [invc, logc] = TAB[i].map(f);
    let a = A.map(f);
    let r = z.mul_add(invc, -1.0);
    let w = kd.mul_add(f(LN2_HI), logc);
    let hi = w + r;
    let lo = kd.mul_add(f(LN2_LO), (w - hi) + r);
    let r2 = r * r;
    let p = r2.mul_add(r.mul_add(a[4], a[3]), r.mul_add(a[2], a[1]));
    (r * r2).mul_add(p, r2.mul_add(a[0], lo)) + hi
}

/// Whether the four-lane replica is in use (AVX2 + FMA present and the self-check passed).
pub fn vector_ln_enabled() -> bool {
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

/// Self-check inputs: every subinterval of the table in several binades, a few bits either
/// side of each boundary of the near-1 path and of 1 itself, the softmax's range [1, 7], and
/// values that take the scalar fallback.
fn check_inputs() -> Vec<f64> {
    let mut xs = Vec::new();
    for e in [-20i32, -3, -1, 0, 1, 2, 3, 30] {
        for step in 0..4 * N as u64 {
            let bits = (((1023 + e) as u64) << 52) + step * (1u64 << 52) / (4 * N as u64);
            xs.extend([bits, bits + 1, bits + 0x7ff].map(f64::from_bits));
        }
    }
    for edge in [LO, HI, 1f64.to_bits()] {
        xs.extend((edge - 4..edge + 4).map(f64::from_bits));
    }
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    for _ in 0..8192 {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let u = (s >> 11) as f64 / (1u64 << 53) as f64;
        xs.push(1.0 + 6.0 * u);
        xs.push(1.0 + u / 8.0);
    }
    xs.extend([
        0.0,
        -0.0,
        -1.0,
        1e-310,
        f64::INFINITY,
        f64::NAN,
        f64::MAX,
        f64::MIN_POSITIVE,
    ]);
    while !xs.len().is_multiple_of(4) {
        xs.push(2.0);
    }
    xs
}

/// The AVX2/FMA kernels. Every function here requires AVX2 and FMA at run time.
#[cfg(target_arch = "x86_64")]
pub mod avx2 {
    use std::arch::x86_64::*;

    use super::*;

    /// Both 64-bit comparisons `lo < v < hi`, as a lane mask (the bit patterns of positive
    /// doubles order as the doubles do, and a negative one is a negative `i64`).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn between(v: __m256i, lo: u64, hi: u64) -> __m256i {
        let above = _mm256_cmpgt_epi64(v, _mm256_set1_epi64x(lo as i64));
        _mm256_and_si256(above, _mm256_cmpgt_epi64(_mm256_set1_epi64x(hi as i64), v))
    }

    /// `ln` of four lanes (see the module docs).
    ///
    /// # Safety
    /// Requires AVX2 and FMA.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn ln4(x: __m256d) -> __m256d {
        let c = |b: u64| _mm256_set1_pd(f64::from_bits(b));
        let ix = _mm256_castpd_si256(x);
        let normal = between(ix, 0x000f_ffff_ffff_ffff, 0x7ff0_0000_0000_0000);
        if _mm256_movemask_pd(_mm256_castsi256_pd(normal)) != 0xF {
            let mut v = [0.0; 4];
            _mm256_storeu_pd(v.as_mut_ptr(), x);
            return _mm256_loadu_pd(v.map(f64::ln).as_ptr());
        }
        let near = _mm256_castsi256_pd(between(ix, LO - 1, HI));
        let tmp = _mm256_sub_epi64(ix, _mm256_set1_epi64x(OFF as i64));
        // The index and the exponent per lane in scalar code: AVX2 has neither a 64-bit
        // arithmetic shift nor an i64 -> f64 conversion, and `vgather` is slower than loads.
        let mut t = [0u64; 4];
        _mm256_storeu_si256(t.as_mut_ptr().cast(), tmp);
        let j = t.map(|t| (t >> (52 - TABLE_BITS)) as usize & (N - 1));
        let k = t.map(|t| ((t as i64) >> 52) as f64);
        let kd = _mm256_set_pd(k[3], k[2], k[1], k[0]);
        let col = |m: usize| {
            let f = |i: usize| f64::from_bits(TAB[j[i]][m]);
            _mm256_set_pd(f(3), f(2), f(1), f(0))
        };
        let (invc, logc) = (col(0), col(1));
        let top = _mm256_and_si256(tmp, _mm256_set1_epi64x((0xfffu64 << 52) as i64));
        let z = _mm256_castsi256_pd(_mm256_sub_epi64(ix, top));
        let r = _mm256_fmadd_pd(z, invc, _mm256_set1_pd(-1.0));
        let w = _mm256_fmadd_pd(kd, c(LN2_HI), logc);
        let hi = _mm256_add_pd(w, r);
        let lo = _mm256_fmadd_pd(kd, c(LN2_LO), _mm256_add_pd(_mm256_sub_pd(w, hi), r));
        let r2 = _mm256_mul_pd(r, r);
        let p = _mm256_fmadd_pd(
            r2,
            _mm256_fmadd_pd(r, c(A[4]), c(A[3])),
            _mm256_fmadd_pd(r, c(A[2]), c(A[1])),
        );
        let y = _mm256_fmadd_pd(_mm256_mul_pd(r, r2), p, _mm256_fmadd_pd(r2, c(A[0]), lo));
        let main = _mm256_add_pd(y, hi);
        if _mm256_movemask_pd(near) == 0 {
            return main;
        }
        _mm256_blendv_pd(main, near_one4(x), near)
    }

    /// [`near_one`] on four lanes.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn near_one4(x: __m256d) -> __m256d {
        let c = |b: u64| _mm256_set1_pd(f64::from_bits(b));
        let fma = |a, b, c| _mm256_fmadd_pd(a, b, c);
        let r = _mm256_sub_pd(x, _mm256_set1_pd(1.0));
        let r2 = _mm256_mul_pd(r, r);
        let r3 = _mm256_mul_pd(r, r2);
        let p1 = fma(r2, c(B[3]), fma(r, c(B[2]), c(B[1])));
        let p2 = fma(r2, c(B[6]), fma(r, c(B[5]), c(B[4])));
        let p3 = fma(r3, c(B[10]), fma(r2, c(B[9]), fma(r, c(B[8]), c(B[7]))));
        let inner = fma(fma(p3, r3, p2), r3, p1);
        let split = c(SPLIT);
        let rhi = _mm256_fnmadd_pd(split, r, fma(r, split, r));
        let rhi2 = _mm256_mul_pd(rhi, rhi);
        let rlo = _mm256_sub_pd(r, rhi);
        let b0 = c(B[0]);
        let hi = fma(rhi2, b0, r);
        let lo = fma(rhi2, b0, _mm256_sub_pd(r, hi));
        let lo = fma(_mm256_mul_pd(b0, rlo), _mm256_add_pd(rhi, r), lo);
        _mm256_add_pd(hi, fma(inner, r3, lo))
    }

    /// [`ln4`] over a slice (the tail through `f64::ln`).
    ///
    /// # Safety
    /// Requires AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn ln_slice(x: &mut [f64]) {
        let mut chunks = x.chunks_exact_mut(4);
        for c in &mut chunks {
            let v = ln4(_mm256_loadu_pd(c.as_ptr()));
            _mm256_storeu_pd(c.as_mut_ptr(), v);
        }
        for v in chunks.into_remainder() {
            *v = v.ln();
        }
    }

    /// Compares [`ln4`] with `f64::ln` on [`check_inputs`] (NaN lanes by NaN-ness).
    ///
    /// # Safety
    /// Requires AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn self_check() -> bool {
        let xs = check_inputs();
        let mut ys = xs.clone();
        ln_slice(&mut ys);
        xs.iter().zip(&ys).all(|(x, y)| {
            let want = x.ln();
            want.to_bits() == y.to_bits() || (want.is_nan() && y.is_nan())
        })
    }
}

/// `ln` of each element of `x` in place, bit-identical to `f64::ln` per element.
#[inline]
pub fn ln_in_place(x: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if vector_ln_enabled() {
        // SAFETY: enabled only after AVX2 and FMA were detected.
        return unsafe { avx2::ln_slice(x) };
    }
    for v in x.iter_mut() {
        *v = v.ln();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs(seed: u64, n: usize) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|i| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (s >> 11) as f64 / (1u64 << 53) as f64;
                match i % 4 {
                    0 => 1.0 + 6.0 * u,
                    1 => 0.9 + 0.2 * u,
                    2 => f64::from_bits(s >> 1),
                    _ => (1400.0 * u - 700.0).exp(),
                }
            })
            .collect()
    }

    #[test]
    fn replica_matches_libm_where_libm_is_the_fma_algorithm() {
        if !vector_ln_enabled() {
            eprintln!("vector ln disabled on this machine; nothing to compare");
            return;
        }
        for x in inputs(3, 4_000_000) {
            let (a, b) = (ln_replica(x), x.ln());
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "x = {x:e}"
            );
        }
    }

    #[test]
    fn ln4_matches_libm() {
        let xs = inputs(11, 8_000_000);
        let mut ys = xs.clone();
        ln_in_place(&mut ys);
        for (x, y) in xs.iter().zip(&ys) {
            let want = x.ln();
            assert!(
                want.to_bits() == y.to_bits() || (want.is_nan() && y.is_nan()),
                "x = {x:e}"
            );
        }
    }
}
