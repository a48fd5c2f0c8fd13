use super::*;

fn q(n: i64, d: i64) -> BigRational {
    BigRational::new(n.into(), d.into())
}

#[test]
fn golden_root_and_decimal() {
    let p = Poly::from_i64(&[-1, 1, 1]);
    let mut r = p.roots_unit();
    assert_eq!(r.len(), 1);
    assert_eq!(r[0].decimal(12), "0.618033988750");
    assert_eq!(r[0].cmp_rational(&q(618, 1000)), Ordering::Greater);
    assert_eq!(r[0].cmp_rational(&q(619, 1000)), Ordering::Less);
}

#[test]
fn rational_and_repeated_roots() {
    // (2x - 1)^2 (3x - 1) (x - 1) x: roots 1/3, 1/2 in (0, 1).
    let p = Poly::from_i64(&[-1, 2])
        .mul(&Poly::from_i64(&[-1, 2]))
        .mul(&Poly::from_i64(&[-1, 3]))
        .mul(&Poly::from_i64(&[-1, 1]))
        .mul(&Poly::from_i64(&[0, 1]));
    let mut r = p.roots_unit();
    assert_eq!(r.len(), 2);
    assert_eq!(r[0].cmp_rational(&q(1, 3)), Ordering::Equal);
    assert_eq!(r[1].as_rational(), Some(&q(1, 2)));
    assert_eq!(r[0].decimal(3), "0.333");
    let (a, b) = r.split_at_mut(1);
    assert_eq!(a[0].cmp(&mut b[0]), Ordering::Less);
}

#[test]
fn equal_roots_of_different_polys() {
    let g = Poly::from_i64(&[-1, 1, 1]);
    let a = g.mul(&Poly::from_i64(&[-1, 5]));
    let b = g.mul(&Poly::from_i64(&[-7, 8]));
    let ra = a.roots_unit();
    let rb = b.roots_unit();
    let mut x = ra.into_iter().find(|r| r.to_f64() > 0.6).unwrap();
    let mut y = rb.into_iter().find(|r| r.to_f64() < 0.7).unwrap();
    assert_eq!(x.cmp(&mut y), Ordering::Equal);
    assert!(x.is_root_of(&g));
}

#[test]
fn square_free_with_cyclotomic_squares() {
    // (1 + x)^3 (1 + x^2)^2 (1 + x + x^2) (2x - 1)^2 (3x - 1): the cyclotomic shortcut
    // and the gcd over Z agree.
    let p = Poly::from_i64(&[1, 1])
        .mul(&Poly::from_i64(&[1, 1]))
        .mul(&Poly::from_i64(&[1, 1]))
        .mul(&Poly::from_i64(&[1, 0, 1]))
        .mul(&Poly::from_i64(&[1, 0, 1]))
        .mul(&Poly::from_i64(&[1, 1, 1]))
        .mul(&Poly::from_i64(&[-1, 2]))
        .mul(&Poly::from_i64(&[-1, 2]))
        .mul(&Poly::from_i64(&[-1, 3]))
        .scale(&BigInt::from(-4));
    let expected = p.div_exact(&p.gcd(&p.derivative())).normalized();
    assert_eq!(p.square_free(), expected);
    let q = Poly::from_i64(&[1, 1])
        .mul(&Poly::from_i64(&[1, 1]))
        .mul(&Poly::from_i64(&[1, -1, 1]))
        .mul(&Poly::from_i64(&[-5, 7, 0, 3]));
    assert_eq!(
        q.square_free_cyclotomic(),
        Some(
            Poly::from_i64(&[1, 1])
                .mul(&Poly::from_i64(&[1, -1, 1]))
                .mul(&Poly::from_i64(&[-5, 7, 0, 3]))
        )
    );
    assert_eq!(
        cyclotomics()[10],
        vec![1, 0, -1, 0, 1],
        "Phi_12 = x^4 - x^2 + 1"
    );
}

#[test]
fn gcd_and_square_free() {
    let a = Poly::from_i64(&[-1, 1, 1]).mul(&Poly::from_i64(&[2, 3]));
    let b = Poly::from_i64(&[-1, 1, 1]).mul(&Poly::from_i64(&[5, -1, 4]));
    assert_eq!(a.gcd(&b), Poly::from_i64(&[-1, 1, 1]));
    let sq = a.mul(&a).scale(&BigInt::from(-6));
    assert_eq!(sq.square_free(), a.normalized());
    assert_eq!(format_fixed(&BigInt::from(5), 3), "0.005");
    assert_eq!(format_fixed(&BigInt::from(-12345), 2), "-123.45");
}
