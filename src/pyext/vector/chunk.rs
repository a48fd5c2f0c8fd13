//! One thread's share of a vector env's step: a run of envs with their slices of the output
//! arrays ([`Chunk`]), stepped (or autoreset) in a loop that has one copy per task and rules.
//!
//! # Complexity
//! O(envs) steps and observations per call.

use super::super::single::{mission_key, write_image};
use super::Autoreset;
use rewardbias::envs::obs::OBS_LEN;
use rewardbias::envs::{Action, EnvKind, EnvSpec, Variant};

/// SAME_STEP's record of an ended episode: (env, final image, final direction, mission key).
pub(super) type Final = (usize, Vec<u8>, u8, usize);

/// What every env of a step shares.
#[derive(Clone, Copy)]
pub(super) struct How {
    pub(super) len: usize,
    pub(super) full_obs: bool,
    pub(super) spec: EnvSpec,
    pub(super) mode: Autoreset,
}

/// A run of envs with their slices of the outputs: what one thread steps.
pub(super) struct Chunk<'a> {
    pub(super) envs: &'a mut [rewardbias::envs::Env],
    pub(super) img: &'a mut [u8],
    pub(super) dir: &'a mut [i64],
    pub(super) rew: &'a mut [f64],
    pub(super) term: &'a mut [bool],
    pub(super) trunc: &'a mut [bool],
    pub(super) ended: &'a mut [bool],
    pub(super) keys: &'a mut [u8],
    /// The actions, already checked to be in 0..=6.
    pub(super) acts: &'a [i64],
}

impl<'a> Chunk<'a> {
    /// Consecutive chunks of `size` envs (the last may be shorter).
    pub(super) fn split(self, size: usize, len: usize) -> Vec<Chunk<'a>> {
        // Every slice has one entry (or `len` bytes) per env, so all run out together.
        fn next<T>(o: Option<T>) -> T {
            o.expect("slices of one length per env")
        }
        let mut out = Vec::new();
        let envs = self.envs.chunks_mut(size);
        let mut img = self.img.chunks_mut(size * len);
        let mut dir = self.dir.chunks_mut(size);
        let mut rew = self.rew.chunks_mut(size);
        let mut term = self.term.chunks_mut(size);
        let mut trunc = self.trunc.chunks_mut(size);
        let mut ended = self.ended.chunks_mut(size);
        let mut keys = self.keys.chunks_mut(size);
        let mut acts = self.acts.chunks(size);
        for e in envs {
            out.push(Chunk {
                envs: e,
                img: next(img.next()),
                dir: next(dir.next()),
                rew: next(rew.next()),
                term: next(term.next()),
                trunc: next(trunc.next()),
                ended: next(ended.next()),
                keys: next(keys.next()),
                acts: next(acts.next()),
            });
        }
        out
    }

    /// Steps (or autoresets) every env; `base` is the first env's index. Returns SAME_STEP's
    /// final observations.
    pub(super) fn step(self, base: usize, how: How) -> Vec<Final> {
        use EnvKind as K;
        use Variant as V;
        // The usual case (NEXT_STEP, egocentric images) has a copy of the loop per task, with
        // the mode, the image size and the task's dynamics folded in (`Env::step_as`; a call
        // to the general step was about 20 instructions a step more).
        if how.mode == Autoreset::NextStep && !how.full_obs {
            let how = How {
                len: OBS_LEN,
                full_obs: false,
                mode: Autoreset::NextStep,
                ..how
            };
            let with = |kind, variant| How {
                spec: EnvSpec::new(kind, variant),
                ..how
            };
            match (how.spec.kind, how.spec.variant) {
                (K::Empty, V::Paper) => self.step_with(base, with(K::Empty, V::Paper)),
                (K::Empty, V::Reference) => self.step_with(base, with(K::Empty, V::Reference)),
                (K::DoorKey, V::Paper) => self.step_with(base, with(K::DoorKey, V::Paper)),
                (K::DoorKey, V::Reference) => self.step_with(base, with(K::DoorKey, V::Reference)),
                (K::DistShift1, V::Paper) => self.step_with(base, with(K::DistShift1, V::Paper)),
                (K::DistShift1, V::Reference) => {
                    self.step_with(base, with(K::DistShift1, V::Reference))
                }
                (K::GoToDoor, V::Paper) => self.step_with(base, with(K::GoToDoor, V::Paper)),
                (K::GoToDoor, V::Reference) => {
                    self.step_with(base, with(K::GoToDoor, V::Reference))
                }
                (K::RedBlueDoors, V::Paper) => {
                    self.step_with(base, with(K::RedBlueDoors, V::Paper))
                }
                (K::RedBlueDoors, V::Reference) => {
                    self.step_with(base, with(K::RedBlueDoors, V::Reference))
                }
            }
        } else {
            self.step_with(base, how)
        }
    }

    /// [`Chunk::step`]'s loop.
    #[inline(always)]
    fn step_with(self, base: usize, how: How) -> Vec<Final> {
        let How {
            len,
            full_obs,
            spec,
            mode,
        } = how;
        let kind = spec.kind;
        let mut finals = Vec::new();
        // Every slice cut to the number of envs, so that indexing by env needs no checks.
        let n = self.envs.len();
        let (rew, term, trunc) = (
            &mut self.rew[..n],
            &mut self.term[..n],
            &mut self.trunc[..n],
        );
        let (ended, dir, keys) = (
            &mut self.ended[..n],
            &mut self.dir[..n],
            &mut self.keys[..n],
        );
        let acts = &self.acts[..n];
        let images = self.img[..n * len].chunks_exact_mut(len);
        for ((i, e), im) in self.envs.iter_mut().enumerate().zip(images) {
            let (reward, terminated, truncated) = if mode == Autoreset::NextStep && ended[i] {
                e.reset(None);
                (0.0, false, false)
            } else {
                let o = e.step_as(spec, Action::ALL[acts[i] as usize]);
                if mode == Autoreset::SameStep && (o.terminated || o.truncated) {
                    write_image(e, full_obs, im);
                    finals.push((
                        base + i,
                        im.to_vec(),
                        e.state.agent_dir,
                        mission_key(kind, &e.state),
                    ));
                    e.reset(None);
                }
                (o.reward, o.terminated, o.truncated)
            };
            rew[i] = reward;
            term[i] = terminated;
            trunc[i] = truncated;
            ended[i] = mode != Autoreset::SameStep && (terminated || truncated);
            write_image(e, full_obs, im);
            dir[i] = e.state.agent_dir as i64;
            keys[i] = mission_key(kind, &e.state) as u8;
        }
        finals
    }
}
