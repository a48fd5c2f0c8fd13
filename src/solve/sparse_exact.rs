//! Exact solution of `x = b + M x` for a sparse non-negative `M` with `I - M` a nonsingular
//! M-matrix (a policy's discounted transitions, or its transitions among states that leave
//! them with probability 1): the stochastic solver's exact evaluation.
//!
//! Method: the strongly connected components of `M`'s graph (Tarjan, iterative), solved in
//! reverse topological order so each sees its successors' values as constants; within one,
//! left-looking Gaussian elimination of its sparse rows in state order, without pivoting
//! (the pivots of a nonsingular M-matrix stay positive), then back substitution: modulo
//! word-size primes with the answer reconstructed and checked exactly
//! ([`super::sparse_modular`]), or, where that does not conclude, in `BigRational`.
//!
//! # Complexity
//! O(|S| + nnz) for the components; per component of k states whose rows have fill-in
//! bandwidth w (a grid in row-major order: its width), O(k w^2) rational operations, at worst
//! O(k^3). Numbers grow with the component: practical to a few thousand states a component
//! (see docs/mdp-format.md).

use std::collections::BTreeMap;

use num_rational::BigRational;
use num_traits::{One, Zero};

/// A row of `M`: `(column, coefficient)` pairs (columns distinct, coefficients non-zero).
pub type Row = Vec<(u32, BigRational)>;

/// The strongly connected components of the graph `s -> columns of rows[s]`, sinks first
/// (Tarjan's order), each with its states in increasing order.
pub fn components(rows: &[Row]) -> Vec<Vec<u32>> {
    let n = rows.len();
    let mut index = vec![u32::MAX; n];
    let mut low = vec![0u32; n];
    let mut on_stack = vec![false; n];
    let mut stack: Vec<u32> = Vec::new();
    let mut out = Vec::new();
    let mut next_index = 0u32;
    // Explicit call stack: (state, position in its row).
    let mut calls: Vec<(u32, usize)> = Vec::new();
    for root in 0..n as u32 {
        if index[root as usize] != u32::MAX {
            continue;
        }
        calls.push((root, 0));
        index[root as usize] = next_index;
        low[root as usize] = next_index;
        next_index += 1;
        stack.push(root);
        on_stack[root as usize] = true;
        while let Some(&mut (v, ref mut pos)) = calls.last_mut() {
            let row = &rows[v as usize];
            if *pos < row.len() {
                let w = row[*pos].0;
                *pos += 1;
                if index[w as usize] == u32::MAX {
                    index[w as usize] = next_index;
                    low[w as usize] = next_index;
                    next_index += 1;
                    stack.push(w);
                    on_stack[w as usize] = true;
                    calls.push((w, 0));
                } else if on_stack[w as usize] {
                    low[v as usize] = low[v as usize].min(index[w as usize]);
                }
                continue;
            }
            calls.pop();
            if let Some(&(u, _)) = calls.last() {
                low[u as usize] = low[u as usize].min(low[v as usize]);
            }
            if low[v as usize] == index[v as usize] {
                let mut comp = Vec::new();
                loop {
                    let w = stack.pop().expect("v is on the stack");
                    on_stack[w as usize] = false;
                    comp.push(w);
                    if w == v {
                        break;
                    }
                }
                comp.sort_unstable();
                out.push(comp);
            }
        }
    }
    out
}

/// The exact `x` with `x = b + M x` (see the module docs).
///
/// # Errors
/// A zero pivot: `I - M` is singular (a bug in the caller, who guarantees otherwise).
pub fn solve(rows: &[Row], b: Vec<BigRational>) -> Result<Vec<BigRational>, String> {
    let n = rows.len();
    let mut x: Vec<BigRational> = vec![BigRational::zero(); n];
    let mut done = vec![false; n];
    let mut local = vec![u32::MAX; n];
    let mut b = b;
    for comp in components(rows) {
        for (i, &s) in comp.iter().enumerate() {
            local[s as usize] = i as u32;
        }
        // rhs_i = b_i + sum over solved successors; A = I - M on the component.
        let k = comp.len();
        let mut a_rows: Vec<BTreeMap<u32, BigRational>> = Vec::with_capacity(k);
        let mut rhs: Vec<BigRational> = Vec::with_capacity(k);
        for &s in &comp {
            let mut r = std::mem::take(&mut b[s as usize]);
            let mut row: BTreeMap<u32, BigRational> = BTreeMap::new();
            row.insert(local[s as usize], BigRational::one());
            for (j, m) in &rows[s as usize] {
                if done[*j as usize] {
                    r += m * &x[*j as usize];
                } else {
                    *row.entry(local[*j as usize])
                        .or_insert_with(BigRational::zero) -= m;
                }
            }
            a_rows.push(row);
            rhs.push(r);
        }
        // A block of more than one state by the modular method when it concludes (it proves
        // its answer), else by rational elimination; the answer is the same unique solution.
        let sol = match (k > 1)
            .then(|| super::sparse_modular::solve(&a_rows, &rhs))
            .flatten()
        {
            Some(sol) => sol,
            None => eliminate(a_rows, rhs)?,
        };
        for (i, &s) in comp.iter().enumerate() {
            x[s as usize] = sol[i].clone();
            done[s as usize] = true;
        }
    }
    Ok(x)
}

/// Left-looking elimination and back substitution of one component's system `A y = r`.
fn eliminate(
    a_rows: Vec<BTreeMap<u32, BigRational>>,
    rhs: Vec<BigRational>,
) -> Result<Vec<BigRational>, String> {
    let k = a_rows.len();
    if k == 1 {
        let (mut a, r) = (a_rows, rhs);
        let p = a[0].remove(&0).unwrap_or_else(BigRational::zero);
        if p.is_zero() {
            return Err("a zero pivot: the system is singular".into());
        }
        return Ok(vec![&r[0] / p]);
    }
    // u[i]: row i of U with unit diagonal (columns > i); ur[i] its right-hand side.
    let mut u: Vec<Vec<(u32, BigRational)>> = Vec::with_capacity(k);
    let mut ur: Vec<BigRational> = Vec::with_capacity(k);
    for (i, (mut row, mut r)) in a_rows.into_iter().zip(rhs).enumerate() {
        while let Some((&c, _)) = row.first_key_value() {
            if c as usize >= i {
                break;
            }
            let f = row.remove(&c).expect("the first key");
            if f.is_zero() {
                continue;
            }
            for (cc, v) in &u[c as usize] {
                *row.entry(*cc).or_insert_with(BigRational::zero) -= &f * v;
            }
            r -= &f * &ur[c as usize];
        }
        let p = row.remove(&(i as u32)).unwrap_or_else(BigRational::zero);
        if p.is_zero() {
            return Err("a zero pivot: the system is singular".into());
        }
        let inv = p.recip();
        u.push(
            row.into_iter()
                .filter(|(_, v)| !v.is_zero())
                .map(|(c, v)| (c, v * &inv))
                .collect(),
        );
        ur.push(r * &inv);
    }
    let mut y: Vec<BigRational> = vec![BigRational::zero(); k];
    for i in (0..k).rev() {
        let mut v = std::mem::take(&mut ur[i]);
        for (c, a) in &u[i] {
            v -= a * &y[*c as usize];
        }
        y[i] = v;
    }
    Ok(y)
}
