//! What the Python vector env does per call, without Python: N envs of one task stepped in
//! turn with random actions (drawn beforehand), each observation written into one contiguous
//! buffer, an ended episode reset by the next step (Gymnasium's `NEXT_STEP`).
//!
//! `cargo bench --bench vec_obs_bench -- [--num-envs N] [--seconds S | --calls C] [--direct]
//! [--shared] [--overlay] [ENV...]` (`--calls`: C calls, a multiple of 16, for counting
//! instructions per step under callgrind or cachegrind; the clock is read every ~4,096 steps) (`--direct`: observations without occlusion computed directly,
//! `Env::set_direct_see_through_obs`, as the Python vector env does for GoToDoor and from 768
//! envs per thread; `--shared`: prepared grids shared by the thread's envs,
//! `Env::set_shared_obs`; `--overlay`: observations without occlusion as a shared wall image
//! plus the grid's objects, `Env::set_overlay_see_through_obs`)
//! (all five tasks by default, reference variant). Prints steps per second of wall time and
//! per second of this thread's CPU time (`/proc/thread-self/schedstat`), which is what to
//! compare on a loaded machine.

use std::hint::black_box;
use std::time::{Duration, Instant};

use rewardbias::envs::obs::OBS_LEN;
use rewardbias::envs::{Action, Env, EnvKind, EnvSpec, Variant};

/// This thread's CPU time so far, in seconds (0 where the kernel does not say).
fn cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .map_or(0.0, |ns| ns as f64 * 1e-9)
}

/// Steps per second of wall time and of CPU time.
fn steps_per_sec(
    spec: EnvSpec,
    num_envs: usize,
    direct: bool,
    shared: bool,
    overlay: bool,
    budget: Duration,
    max_calls: usize,
) -> (f64, f64) {
    let mut envs: Vec<Env> = (0..num_envs)
        .map(|i| {
            let mut e = Env::new(spec);
            e.set_direct_see_through_obs(direct);
            e.set_shared_obs(shared);
            e.set_overlay_see_through_obs(overlay);
            e.reset(Some(i as u64));
            e
        })
        .collect();
    // A cheap deterministic stream of actions (xorshift), 64 calls' worth.
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    let actions: Vec<Action> = (0..64 * num_envs)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            Action::ALL[(x % 7) as usize]
        })
        .collect();
    let start = Instant::now();
    let cpu0 = cpu_seconds();
    // One copy of the loop per spec (one dispatch per measurement, not one a step), as the
    // Python vector env has.
    let calls = spec.specialise(
        #[inline(always)]
        |spec| match num_envs {
            1 => one_env(spec, &mut envs[0], &actions, start, budget, max_calls),
            _ => many_envs(spec, &mut envs, &actions, start, budget, max_calls),
        },
    );
    let n = (calls * num_envs) as f64;
    (
        n / start.elapsed().as_secs_f64(),
        n / (cpu_seconds() - cpu0),
    )
}

/// Calls between two readings of the clock at `num_envs` envs: about 4,096 steps, so that
/// reading it (some 20 ns) costs under 0.1 % of the time even at one env; a multiple of 16
/// for `--calls`.
fn per_check(num_envs: usize) -> usize {
    (4096 / num_envs).max(1).next_multiple_of(16)
}

/// The loop of [`steps_per_sec`] for one env (no per-env indexing), `spec` a constant; returns
/// the calls made.
#[inline(always)]
fn one_env(
    spec: EnvSpec,
    e: &mut Env,
    actions: &[Action],
    start: Instant,
    budget: Duration,
    max_calls: usize,
) -> usize {
    let actions: &[Action; 64] = actions.try_into().expect("64 calls' actions");
    let mut img = [0u8; OBS_LEN];
    let (mut calls, mut ended) = (0usize, false);
    let per_check = per_check(1);
    while start.elapsed() < budget && calls < max_calls {
        let n = per_check.min(max_calls - calls);
        for k in calls..calls + n {
            if ended {
                e.reset(None);
                ended = false;
            } else {
                let o = e.step_as(spec, actions[k % 64]);
                ended = o.terminated || o.truncated;
            }
            e.obs_image_as(spec, &mut img);
            black_box(&img);
        }
        calls += n;
    }
    calls
}

/// The loop of [`steps_per_sec`] for several envs stepped in turn, `spec` a constant;
/// returns the calls made.
#[inline(always)]
fn many_envs(
    spec: EnvSpec,
    envs: &mut [Env],
    actions: &[Action],
    start: Instant,
    budget: Duration,
    max_calls: usize,
) -> usize {
    let num_envs = envs.len();
    let mut ended = vec![false; num_envs];
    let mut img = vec![0u8; num_envs * OBS_LEN];
    let mut calls = 0usize;
    let per_check = per_check(num_envs);
    while start.elapsed() < budget && calls < max_calls {
        for _ in 0..per_check.min(max_calls - calls) {
            let acts = &actions[(calls % 64) * num_envs..][..num_envs];
            let images = img.chunks_exact_mut(OBS_LEN);
            for (((e, end), &a), out) in envs.iter_mut().zip(&mut ended).zip(acts).zip(images) {
                if *end {
                    e.reset(None);
                    *end = false;
                } else {
                    let o = e.step_as(spec, a);
                    *end = o.terminated || o.truncated;
                }
                let out: &mut [u8; OBS_LEN] = out.try_into().expect("an OBS_LEN chunk");
                e.obs_image_as(spec, out);
            }
            black_box(&img);
            calls += 1;
        }
    }
    calls
}

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| a != "--bench");
    let (mut num_envs, mut seconds, mut kinds) = (1024usize, 2.0f64, Vec::new());
    let mut max_calls = usize::MAX;
    let (mut direct, mut shared, mut overlay) = (false, false, false);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--direct" => direct = true,
            "--shared" => shared = true,
            "--overlay" => overlay = true,
            "--num-envs" => {
                num_envs = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .expect("--num-envs N")
            }
            "--calls" => {
                max_calls = args.next().and_then(|v| v.parse().ok()).expect("--calls N");
                seconds = 1e9;
            }
            "--seconds" => {
                seconds = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .expect("--seconds S")
            }
            name => kinds.push(name.parse::<EnvKind>().expect("a task name")),
        }
    }
    if kinds.is_empty() {
        kinds = EnvKind::ALL.to_vec();
    }
    for k in kinds {
        let spec = EnvSpec::new(k, Variant::Reference);
        let (wall, cpu) = steps_per_sec(
            spec,
            num_envs,
            direct,
            shared,
            overlay,
            Duration::from_secs_f64(seconds),
            max_calls,
        );
        println!(
            "{:<28} x{num_envs}: {wall:>12.0} steps/s wall, {cpu:>12.0} steps/s of CPU time",
            k.gym_id()
        );
    }
}
