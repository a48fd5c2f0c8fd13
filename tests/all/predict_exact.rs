//! `predict`'s fast paths give the doubles of the plain algorithms they replace: the gathered
//! forward pass against a scatter over states then actions (the order the module docs fix),
//! and the fused tabular discriminator against `Adam::step` called step by step. Bits, not
//! tolerances: the committed predictions are reproduced only if these hold.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use rewardbias::gail::adam::Adam;
use rewardbias::gail::discriminator::sigmoid;
use rewardbias::predict::disc::Disc;
use rewardbias::predict::mdp::{GameMdp, END};
use rewardbias::predict::occupancy::{pass, FLUSH};
use rewardbias::predict::Class;

/// `groups` disjoint random sub-MDPs of `g` states each (so several blocks), 4 actions,
/// some pairs ending (with or without success), some states unreachable at first.
fn blocky_mdp(rng: &mut ChaCha8Rng, groups: usize, g: usize, horizon: u32) -> GameMdp {
    let a = 4;
    let n = groups * g;
    let (mut next, mut success) = (Vec::new(), Vec::new());
    for s in 0..n {
        let base = (s / g * g) as u32;
        for _ in 0..a {
            let u: f64 = rng.gen();
            if u < 0.12 {
                next.push(END);
                success.push(rng.gen_bool(0.5));
            } else {
                next.push(base + rng.gen_range(0..g as u32));
                success.push(false);
            }
        }
    }
    let mut initial: Vec<f64> = (0..n)
        .map(|_| if rng.gen_bool(0.4) { rng.gen() } else { 0.0 })
        .collect();
    initial[0] += 0.5;
    let t: f64 = initial.iter().sum();
    initial.iter_mut().for_each(|p| *p /= t);
    let features = (0..n as u32).map(|s| vec![s]).collect();
    GameMdp::new(
        a,
        next,
        success,
        initial,
        horizon,
        vec![None; n],
        features,
        n,
    )
    .unwrap()
}

/// The blocks (connected components of the transition graph), in order of their first
/// state, each its states increasing.
fn blocks(m: &GameMdp) -> Vec<Vec<usize>> {
    let n = m.n_states();
    let a = m.n_actions;
    let mut comp: Vec<usize> = (0..n).collect();
    loop {
        let mut changed = false;
        for k in 0..m.n_pairs() {
            if m.next[k] != END {
                let (s, t) = (k / a, m.next[k] as usize);
                let c = comp[s].min(comp[t]);
                if comp[s] != c || comp[t] != c {
                    comp[s] = c;
                    comp[t] = c;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut index = vec![usize::MAX; n];
    for s in 0..n {
        if index[comp[s]] == usize::MAX {
            index[comp[s]] = out.len();
            out.push(Vec::new());
        }
        out[index[comp[s]]].push(s);
    }
    out
}

/// The plain pass: per block, a scatter of the masses over states then actions, and the
/// backward values summed per state in action order (visits, qbar, success, length).
fn plain_pass(m: &GameMdp, pi: &[f64], r: &[f64], gamma: f64) -> (Vec<f64>, Vec<f64>, f64, f64) {
    let (a, n, tm) = (m.n_actions, m.n_states(), m.horizon as usize);
    let (mut visits, mut qbar, mut success) = (vec![0.0; n * a], vec![0.0; n * a], 0.0);
    for b in blocks(m) {
        let mut mt = vec![vec![0.0; n]; tm];
        for &s in &b {
            mt[0][s] = m.initial[s];
        }
        let mut succ = 0.0;
        for t in 0..tm {
            let mut nxt = vec![0.0; n];
            for &s in &b {
                let ms = mt[t][s];
                if ms == 0.0 {
                    continue;
                }
                for x in 0..a {
                    let p = ms * pi[s * a + x];
                    if m.success[s * a + x] {
                        succ += p;
                    }
                    if m.next[s * a + x] != END {
                        nxt[m.next[s * a + x] as usize] += p;
                    }
                }
            }
            if t + 1 < tm {
                for &s in &b {
                    mt[t + 1][s] = if nxt[s] < FLUSH { 0.0 } else { nxt[s] };
                }
            }
        }
        success += succ;
        let mut mass = vec![0.0; n];
        for row in &mt {
            for &s in &b {
                mass[s] += row[s];
            }
        }
        let value = |v: &[f64], k: usize| {
            let t = m.next[k];
            if t == END {
                0.0
            } else {
                v[t as usize]
            }
        };
        let mut acc = vec![0.0; n * a];
        let mut v_next = vec![0.0; n];
        for t in (1..tm).rev() {
            let mut v_cur = vec![0.0; n];
            for x in 0..a {
                for &s in &b {
                    let k = s * a + x;
                    let q = r[k] + gamma * value(&v_next, k);
                    acc[k] += mt[t][s] * q;
                    v_cur[s] += pi[k] * q;
                }
            }
            v_next = v_cur;
        }
        for &s in &b {
            for x in 0..a {
                let k = s * a + x;
                let q = r[k] + gamma * value(&v_next, k);
                qbar[k] = if mass[s] > 0.0 {
                    (acc[k] + mt[0][s] * q) / mass[s]
                } else {
                    q
                };
                visits[k] = mass[s] * pi[k];
            }
        }
    }
    let length = visits.iter().sum();
    (visits, qbar, success, length)
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn the_gathered_pass_gives_the_bits_of_the_plain_scatter_pass() {
    let mut rng = ChaCha8Rng::seed_from_u64(24);
    for case in 0..12 {
        let (groups, g) = (1 + case % 4, 3 + case * 2);
        let base = blocky_mdp(&mut rng, groups, g, 5 + case as u32 * 7);
        let m = if case % 3 == 2 {
            base.with_absorbing(base.n_states() as u32)
        } else {
            base
        };
        let a = m.n_actions;
        let pi: Vec<f64> = (0..m.n_states())
            .flat_map(|_| {
                let w: Vec<f64> = (0..a)
                    .map(|_| if rng.gen_bool(0.2) { 0.0 } else { rng.gen() })
                    .collect();
                let t: f64 = w.iter().sum::<f64>().max(1e-300);
                w.into_iter().map(move |x| x / t)
            })
            .collect();
        let r: Vec<f64> = (0..m.n_pairs()).map(|_| rng.gen_range(-2.0..2.0)).collect();
        let got = pass(&m, &pi, Some(&r), 0.97);
        let (visits, qbar, success, length) = plain_pass(&m, &pi, &r, 0.97);
        assert_eq!(bits(&got.visits), bits(&visits), "case {case}: visits");
        assert_eq!(bits(&got.qbar), bits(&qbar), "case {case}: qbar");
        assert_eq!(got.success.to_bits(), success.to_bits(), "case {case}");
        assert_eq!(got.length.to_bits(), length.to_bits(), "case {case}");
        let plain = pass(&m, &pi, None, 0.97);
        assert_eq!(
            bits(&plain.visits),
            bits(&visits),
            "case {case}: no rewards"
        );
        assert!(plain.qbar.is_empty());
    }
}

#[test]
fn the_fused_tabular_discriminator_is_adam_step_by_step() {
    let mut rng = ChaCha8Rng::seed_from_u64(25);
    let mut m = blocky_mdp(&mut rng, 2, 40, 10);
    for x in m.multiplicity.iter_mut() {
        *x = rng.gen_range(1..4) as f64;
    }
    let (a, np) = (m.n_actions, m.n_pairs());
    let (lr, eps) = (1e-3, 1e-8);
    let mut disc = Disc::new(&m, Class::Tabular, lr, eps, false);
    let mut params = vec![0.0; np];
    let mut adam = Adam::new(np, lr, eps);
    let dist = |rng: &mut ChaCha8Rng, zero: f64| -> Vec<f64> {
        let w: Vec<f64> = (0..np)
            .map(|_| if rng.gen_bool(zero) { 0.0 } else { rng.gen() })
            .collect();
        let t: f64 = w.iter().sum();
        w.into_iter().map(|x| x / t).collect()
    };
    // Rounds with different supports, so pairs go idle with moments left (they decay).
    for round in 0..6 {
        let (w_e, w_l) = (
            dist(&mut rng, 0.7),
            dist(&mut rng, 0.3 + 0.1 * round as f64),
        );
        let steps = 5 + round * 3;
        assert!(disc.train(&m, &w_e, &w_l, steps));
        for _ in 0..steps {
            let mut dh = vec![0.0; np];
            for k in 0..np {
                let (e, l) = (w_e[k], w_l[k]);
                dh[k] = if e == 0.0 && l == 0.0 {
                    0.0
                } else {
                    (e + l) * sigmoid(params[k]) - e
                };
                dh[k] /= m.multiplicity[k / a];
            }
            adam.step(&mut params, &dh);
        }
        assert_eq!(bits(&disc.params), bits(&params), "round {round}");
    }
}
