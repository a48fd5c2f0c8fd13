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
    let mut ended = vec![false; num_envs];
    let mut img = vec![0u8; num_envs * OBS_LEN];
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
    let mut calls = 0usize;
    // Calls between two readings of the clock: about 4,096 steps, so that reading it (some
    // 20 ns) costs under 0.1 % of the time even at one env; a multiple of 16 for `--calls`.
    let per_check = (4096 / num_envs).max(1).next_multiple_of(16);
    while start.elapsed() < budget && calls < max_calls {
        for _ in 0..per_check.min(max_calls - calls) {
            let acts = &actions[(calls % 64) * num_envs..][..num_envs];
            for i in 0..num_envs {
                let e = &mut envs[i];
                if ended[i] {
                    e.reset(None);
                    ended[i] = false;
                } else {
                    let o = e.step(acts[i]);
                    ended[i] = o.terminated || o.truncated;
                }
                let out: &mut [u8; OBS_LEN] = (&mut img[i * OBS_LEN..(i + 1) * OBS_LEN])
                    .try_into()
                    .expect("an OBS_LEN slice");
                e.obs_image(out);
            }
            black_box(&img);
            calls += 1;
        }
    }
    let n = (calls * num_envs) as f64;
    (
        n / start.elapsed().as_secs_f64(),
        n / (cpu_seconds() - cpu0),
    )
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
