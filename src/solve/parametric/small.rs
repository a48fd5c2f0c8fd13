//! The sweep's value and advantage numerators in machine words: the same integer
//! polynomials as [`super::values`] computes with `BigInt`s, for the common case where every
//! coefficient fits an `i64` (the oracle rows' rewards are small integers, so their
//! numerators are sums of a few of them). Each operation uses checked `i64` arithmetic
//! (`i128` for a division) and reports an overflow of `i64` by returning `false`; the
//! caller then takes the `BigInt` path, so the
//! result never depends on which path ran. Nothing here allocates once the scratch buffers
//! have grown to the longest numerator.
//!
//! # Complexity
//! A step `r B_L + g next`: O(degree). An advantage: O(degree) (a product by `1 - g^L` is a
//! shifted subtraction). Normalising: O(degree) word gcds.

/// `out = a B_l + x * next`, with `B_0 = 1` and `B_l = 1 - x^l`; `false` on overflow.
pub(super) fn step_into(out: &mut Vec<i64>, a: i64, l: usize, next: &[i64]) -> bool {
    out.clear();
    let len = (next.len() + 1).max(l + 1);
    out.resize(len, 0);
    for (i, &c) in next.iter().enumerate() {
        out[i + 1] = c;
    }
    let add = |out: &mut Vec<i64>, i: usize, v: i64| -> bool {
        match out[i].checked_add(v) {
            Some(s) => {
                out[i] = s;
                true
            }
            None => false,
        }
    };
    let ok = if l == 0 {
        add(out, 0, a)
    } else {
        a.checked_neg()
            .is_some_and(|na| add(out, 0, a) && add(out, l, na))
    };
    trim(out);
    ok
}

/// `out = p B_l` (`B_0 = 1`, `B_l = 1 - x^l`); `false` on overflow.
pub(super) fn times_b(out: &mut Vec<i64>, p: &[i64], l: usize) -> bool {
    out.clear();
    if l == 0 {
        out.extend_from_slice(p);
        return true;
    }
    if p.is_empty() {
        return true;
    }
    out.resize(p.len() + l, 0);
    out[..p.len()].copy_from_slice(p);
    for (i, &c) in p.iter().enumerate() {
        match out[i + l].checked_sub(c) {
            Some(v) => out[i + l] = v,
            None => return false,
        }
    }
    trim(out);
    true
}

/// `out = a - b`; `false` on overflow.
pub(super) fn sub_into(out: &mut Vec<i64>, a: &[i64], b: &[i64]) -> bool {
    out.clear();
    out.resize(a.len().max(b.len()), 0);
    out[..a.len()].copy_from_slice(a);
    for (i, &c) in b.iter().enumerate() {
        match out[i].checked_sub(c) {
            Some(v) => out[i] = v,
            None => return false,
        }
    }
    trim(out);
    true
}

/// Makes `p` primitive with a positive leading coefficient, as [`Poly::normalized`] does;
/// returns whether the sign was flipped, or `None` when `-p` overflows (the caller then
/// takes the `BigInt` path). `p` must be nonzero and trimmed.
///
/// [`Poly::normalized`]: super::super::poly::Poly::normalized
pub(super) fn normalize(p: &mut [i64]) -> Option<bool> {
    let mut g = 0u64;
    for &c in p.iter() {
        g = gcd(g, c.unsigned_abs());
        if g == 1 {
            break;
        }
    }
    let flip = *p.last().expect("a nonzero polynomial") < 0;
    if g > 1 {
        // g divides every coefficient and is at most 2^63: an exact division in i128.
        for c in p.iter_mut() {
            *c = (i128::from(*c) / i128::from(g)) as i64;
        }
    }
    if flip {
        for c in p.iter_mut() {
            *c = c.checked_neg()?;
        }
    }
    Some(flip)
}

/// Drops trailing zero coefficients.
fn trim(p: &mut Vec<i64>) {
    while p.last() == Some(&0) {
        p.pop();
    }
}

/// Binary gcd of two words.
fn gcd(mut a: u64, mut b: u64) -> u64 {
    if a == 0 {
        return b;
    }
    if b == 0 {
        return a;
    }
    let k = (a | b).trailing_zeros();
    a >>= a.trailing_zeros();
    while b != 0 {
        b >>= b.trailing_zeros();
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        b -= a;
    }
    a << k
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_and_normalize_match_definitions() {
        let mut out = Vec::new();
        // 3 (1 - x^2) + x (1 + 2x) = 3 + x - x^2
        assert!(step_into(&mut out, 3, 2, &[1, 2]));
        assert_eq!(out, vec![3, 1, -1]);
        assert!(step_into(&mut out, 2, 0, &[]));
        assert_eq!(out, vec![2]);
        // MAX + x fits; MAX (1 - x) - 2x does not (its x coefficient is -MAX - 2).
        assert!(step_into(&mut out, i64::MAX, 0, &[1]));
        assert!(!step_into(&mut out, i64::MAX, 1, &[-2]));
        let mut p = vec![4, -6, -2];
        assert_eq!(normalize(&mut p), Some(true));
        assert_eq!(p, vec![-2, 3, 1]);
        let mut q = vec![i64::MIN, -1];
        assert_eq!(normalize(&mut q), None);
        assert!(times_b(&mut out, &[1, 1], 1));
        assert_eq!(out, vec![1, 0, -1]);
        assert!(sub_into(&mut out, &[1, 2], &[1, 2]));
        assert!(out.is_empty());
    }
}
