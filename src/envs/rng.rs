//! numpy's `Generator(PCG64(SeedSequence(seed)))` and `Generator.integers`, bit for bit.
//!
//! minigrid 3.x draws every layout from this generator, so reproducing it is what makes
//! `reset(seed)` give the reference's layout for the same seed (spec `docs/minigrid.md` §7).

/// PCG64's LCG multiplier (`PCG_DEFAULT_MULTIPLIER_128`).
const PCG_MULT: u128 = 0x2360_ED05_1FC6_5DA4_4385_DF64_9FCC_F645;

/// numpy's SeedSequence entropy pool mixing, reduced to the 4 x u64 state words PCG64 needs.
fn seed_sequence_state(seed: u64) -> [u64; 4] {
    let mut entropy: Vec<u32> = vec![seed as u32];
    if seed >> 32 != 0 {
        entropy.push((seed >> 32) as u32);
    }
    let mut hc: u32 = 0x43b0_d7e5;
    let mut hashmix = |v: u32| -> u32 {
        let mut v = v ^ hc;
        hc = hc.wrapping_mul(0x931e_8875);
        v = v.wrapping_mul(hc);
        v ^ (v >> 16)
    };
    let mix = |x: u32, y: u32| -> u32 {
        let r = 0xca01_f9ddu32
            .wrapping_mul(x)
            .wrapping_sub(0x4973_f715u32.wrapping_mul(y));
        r ^ (r >> 16)
    };
    let mut pool = [0u32; 4];
    for (i, p) in pool.iter_mut().enumerate() {
        *p = hashmix(entropy.get(i).copied().unwrap_or(0));
    }
    for src in 0..4 {
        for dst in 0..4 {
            if src != dst {
                let h = hashmix(pool[src]);
                pool[dst] = mix(pool[dst], h);
            }
        }
    }
    for &e in entropy.iter().skip(4) {
        for dst in 0..4 {
            let h = hashmix(e);
            pool[dst] = mix(pool[dst], h);
        }
    }
    let mut hb: u32 = 0x8b51_f9dd;
    let mut out = [0u32; 8];
    for (i, o) in out.iter_mut().enumerate() {
        let mut v = pool[i % 4] ^ hb;
        hb = hb.wrapping_mul(0x58f3_8ded);
        v = v.wrapping_mul(hb);
        *o = v ^ (v >> 16);
    }
    std::array::from_fn(|k| out[2 * k] as u64 | (out[2 * k + 1] as u64) << 32)
}

/// The reference layout generator: PCG64 seeded through SeedSequence, with numpy's buffered
/// 32-bit draws and Lemire's bounded integers.
#[derive(Clone, Debug)]
pub struct NumpyRng {
    /// PCG64's LCG state and increment, exactly numpy's `bit_generator.state["state"]` (the
    /// state is stepped, then output, as in numpy and rand_pcg's `Lcg128Xsl64`; kept here so
    /// that the state can be exchanged with a numpy generator).
    state: u128,
    inc: u128,
    /// numpy keeps the upper half of a 64-bit draw for the next 32-bit request.
    buffered: Option<u32>,
}

impl NumpyRng {
    /// `Generator(PCG64(SeedSequence(seed)))`.
    pub fn new(seed: u64) -> NumpyRng {
        let w = seed_sequence_state(seed);
        let initstate = (w[0] as u128) << 64 | w[1] as u128;
        let initseq = (w[2] as u128) << 64 | w[3] as u128;
        // `pcg_setseq_128_srandom_r`: state 0, step, add the initial state, step.
        let inc = (initseq << 1) | 1;
        let state = inc.wrapping_add(initstate);
        NumpyRng {
            state: state.wrapping_mul(PCG_MULT).wrapping_add(inc),
            inc,
            buffered: None,
        }
    }

    /// numpy's `PCG64.state`: `(state, inc, buffered 32-bit half)` (`has_uint32`/`uinteger`).
    pub fn numpy_state(&self) -> (u128, u128, Option<u32>) {
        (self.state, self.inc, self.buffered)
    }

    /// A generator continuing from a numpy `PCG64.state` ([`NumpyRng::numpy_state`]); `None`
    /// if the increment is even (numpy's increments are always odd).
    pub fn from_numpy_state(state: u128, inc: u128, buffered: Option<u32>) -> Option<NumpyRng> {
        (inc & 1 == 1).then_some(NumpyRng {
            state,
            inc,
            buffered,
        })
    }

    /// The next 64-bit output (PCG XSL RR 128/64).
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_mul(PCG_MULT).wrapping_add(self.inc);
        let s = self.state;
        (((s >> 64) as u64) ^ (s as u64)).rotate_right((s >> 122) as u32)
    }

    /// numpy's buffered `next_uint32` (not rand_pcg's, which truncates a fresh draw).
    pub fn next_u32(&mut self) -> u32 {
        if let Some(v) = self.buffered.take() {
            return v;
        }
        let x = self.next_u64();
        self.buffered = Some((x >> 32) as u32);
        x as u32
    }

    /// `Generator.integers(low, high)`: uniform in `[low, high)`. A one-value range draws
    /// nothing, exactly as numpy does (GoToDoor relies on this).
    pub fn integers(&mut self, low: i64, high: i64) -> i64 {
        let r = (high - low - 1) as u64;
        if r == 0 {
            return low;
        }
        debug_assert!(r < u32::MAX as u64, "only 32-bit ranges occur in minigrid");
        let excl = r + 1;
        let mut m = self.next_u32() as u64 * excl;
        let mut leftover = m & 0xffff_ffff;
        if leftover < excl {
            let threshold = (0xffff_ffffu64 - r) % excl;
            while leftover < threshold {
                m = self.next_u32() as u64 * excl;
                leftover = m & 0xffff_ffff;
            }
        }
        low + (m >> 32) as i64
    }
}

/// SplitMix64's output function (Steele, Lea and Flood 2014): a bijective 64-bit mixer that
/// turns structured inputs (a seed and an index) into well-spread seeds.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_width_range_draws_nothing() {
        let mut a = NumpyRng::new(5);
        let mut b = NumpyRng::new(5);
        assert_eq!(a.integers(2, 3), 2);
        assert_eq!(a.integers(0, 1000), b.integers(0, 1000));
    }

    #[test]
    fn same_stream_as_rand_pcg_and_state_round_trips() {
        use rand::RngCore;
        for seed in [0u64, 1, 12345, 1 << 40, u64::MAX] {
            let w = seed_sequence_state(seed);
            let mut r = rand_pcg::Lcg128Xsl64::new(
                (w[0] as u128) << 64 | w[1] as u128,
                (w[2] as u128) << 64 | w[3] as u128,
            );
            let mut n = NumpyRng::new(seed);
            for _ in 0..50 {
                assert_eq!(r.next_u64(), n.next_u64());
            }
            n.next_u32();
            let (st, inc, buf) = n.numpy_state();
            assert!(buf.is_some());
            let mut m = NumpyRng::from_numpy_state(st, inc, buf).unwrap();
            for _ in 0..5 {
                assert_eq!(m.integers(0, 1000), n.integers(0, 1000));
            }
        }
        assert!(NumpyRng::from_numpy_state(1, 2, None).is_none());
    }
}
