//! The grid's cells read as their encoding bytes, and the byte comparisons on them that the
//! observation caches make on every call: equality (`same_bytes`), the cells that differ
//! (`changed_cells`) and how many (`count_changed`). Shared by `cache`, `shared` and
//! `overlay`, which each compare an env's grid with a copy they keep.
//!
//! # Complexity
//! Each is one pass over the bytes (O(W H)); `same_bytes` is straight-line code for the
//! tasks' grid sizes.

use super::super::grid::Cell;

/// The cells as their encoding bytes, `(type, color, state)` per cell.
#[inline(always)]
pub(super) fn cell_bytes(cells: &[Cell]) -> &[u8] {
    const _: () = assert!(std::mem::size_of::<Cell>() == 3 && std::mem::align_of::<Cell>() == 1);
    let len = std::mem::size_of_val(cells);
    // SAFETY: `Cell` is `#[repr(C)]` with three `u8` fields and (checked above) size 3 and
    // alignment 1, so it has no padding: `cells` is `len = 3 * cells.len()` initialised bytes,
    // and every byte value is a valid `u8`. The result borrows `cells`, which cannot change
    // meanwhile.
    unsafe { std::slice::from_raw_parts(cells.as_ptr().cast::<u8>(), len) }
}

/// `a == b` for byte strings, without a call or an early exit: 16 bytes at a time (the last
/// block overlapping its predecessor), straight-line code for the grid sizes of the tasks.
#[inline(always)]
pub(super) fn same_bytes(a: &[u8], b: &[u8]) -> bool {
    #[inline(always)]
    fn fixed<const N: usize>(a: &[u8], b: &[u8]) -> bool {
        let (a, b): (&[u8; N], &[u8; N]) = (a.try_into().expect("N"), b.try_into().expect("N"));
        let mut acc = [0u8; 16];
        let mut i = 0;
        while i < N {
            let j = i.min(N - 16);
            for k in 0..16 {
                acc[k] |= a[j + k] ^ b[j + k];
            }
            i += 16;
        }
        acc == [0; 16]
    }
    if a.len() != b.len() {
        return false;
    }
    match a.len() {
        108 => fixed::<108>(a, b), // 6 x 6
        147 => fixed::<147>(a, b), // 7 x 7
        189 => fixed::<189>(a, b), // 9 x 7
        216 => fixed::<216>(a, b), // 12 x 6
        _ => a == b,
    }
}

/// Up to `limit <= N` indices of the cells where the encodings `a` and `b` (same length)
/// differ, in increasing order, and how many differ, counting no further than `limit + 1`.
pub(super) fn changed_cells<const N: usize>(
    a: &[u8],
    b: &[u8],
    limit: usize,
) -> ([usize; N], usize) {
    let limit = limit.min(N);
    let mut found = [0usize; N];
    let mut n = 0;
    // The differing bytes, in increasing order, eight at a time then the tail; each adds its
    // cell unless it is the last one added.
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail = a.len() - ca.remainder().len();
    let words = ca.zip(cb).enumerate().map(|(k, (x, y))| {
        let word = |c: &[u8]| u64::from_le_bytes(c.try_into().expect("8 bytes"));
        (8 * k, word(x) ^ word(y))
    });
    let last = std::iter::once((tail, {
        let mut d = 0u64;
        for (j, (x, y)) in a[tail..].iter().zip(&b[tail..]).enumerate() {
            d |= ((x ^ y) as u64) << (8 * j);
        }
        d
    }));
    for (base, mut d) in words.chain(last) {
        while d != 0 {
            let byte = d.trailing_zeros() as usize / 8;
            d &= !(0xff << (8 * byte));
            let cell = (base + byte) / 3;
            if n > 0 && found[n - 1] == cell {
                continue;
            }
            if n == limit {
                return (found, limit + 1);
            }
            found[n] = cell;
            n += 1;
        }
    }
    (found, n)
}

/// How many cells differ between the encodings `a` and `b` (same length).
pub(super) fn count_changed(a: &[u8], b: &[u8]) -> usize {
    let cell = |c: &[u8]| -> [u8; 3] { c.try_into().expect("3 bytes") };
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .filter(|(x, y)| cell(x) != cell(y))
        .count()
}
