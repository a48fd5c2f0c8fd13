//! A run's checkpoints: the linear policy, value and discriminator weights at a few updates,
//! in the format of `docs/checkpoints.md`, reloaded bit-exactly.
//!
//! `checkpoints/index.json` ([`CheckpointIndex`]) says what the weights belong to (env,
//! variant, reward row, feature count, the DAC absorbing input) and lists one binary file per
//! checkpoint, `checkpoints/update-NNNNNN.bin`, little-endian:
//!
//! ```text
//! magic        8 bytes   "RBCKPT02"
//! update       u64
//! n_inputs     u32       state features + the absorbing input (the bias row is extra)
//! base         u64       the update of the checkpoint before it in the index (u64::MAX: none)
//! weights      zlib      (n_inputs + 1) x 15 bit patterns, XORed with the base's, by byte plane
//! ```
//!
//! The weights are the policy's 8 columns (7 action scores, value) and the discriminator's 7,
//! each column over the rows `0..=n_inputs` (the last one the biases), as u64 bit patterns.
//! A checkpoint differs from the one before it mostly in the low mantissa bytes, so the XOR
//! laid out by byte plane (every most significant byte first) is mostly zero in its first
//! planes, which is what lets zlib halve a trained run's checkpoints (raw doubles of trained
//! weights do not compress). Bit patterns throughout, so the reload is bit-exact. Format 1
//! (`RBCKPT01`: standalone sparse rows of raw doubles) is still read.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use flate2::read::ZlibDecoder;
use flate2::write::ZlibEncoder;
use flate2::Compression;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::experiments::scenario::Row;
use crate::gail::minigrid::{Checkpoint, RunSpec};
use crate::gail::policy::COLS;
use crate::gail::{Discriminator, LinearPolicy, UpdateStats, N_ACTIONS};

/// The checkpoints' subdirectory of a run directory.
pub const DIR: &str = "checkpoints";
/// Its index file.
pub const INDEX: &str = "index.json";
/// The first bytes of a checkpoint file.
pub const MAGIC: &[u8; 8] = b"RBCKPT02";
/// The first bytes of a format-1 checkpoint file (read, no longer written).
pub const MAGIC_V1: &[u8; 8] = b"RBCKPT01";

/// `checkpoints/index.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointIndex {
    /// Format version: 2 (1, written before, is still read).
    pub format: u32,
    /// The env's short name.
    pub env: String,
    /// Its rules.
    pub variant: String,
    /// The reward row (`env-reward` for the baseline).
    pub reward: Row,
    /// The run seed.
    pub seed: u64,
    /// The discount the learner used.
    pub gamma: f64,
    /// The feature map: `minigrid-features-v1` (`gail::minigrid::features`) of env and variant.
    pub feature_map: String,
    /// Its number of state features.
    pub n_features: usize,
    /// The DAC absorbing state's input index (`n_features`; allocated in every row, used only
    /// by `dac`).
    pub absorbing_input: usize,
    /// Whether the run used the absorbing state (its row's `RewardFn::absorbing`: `dac`,
    /// `dac-logit`).
    pub absorbing: bool,
    /// The checkpoints, in update order.
    pub checkpoints: Vec<CheckpointEntry>,
}

/// One checkpoint of the index.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointEntry {
    /// Updates made (0: the initial parameters).
    pub update: u64,
    /// Frames consumed by then (DAC padding included).
    pub frames: u64,
    /// Real env frames consumed by then (DAC padding excluded).
    pub real_frames: u64,
    /// The file, relative to `checkpoints/`.
    pub file: String,
}

/// The name of the feature map the weights are over.
pub const FEATURE_MAP: &str = "minigrid-features-v1";

/// The file name of the checkpoint after `update` updates.
pub fn file_name(update: u64) -> String {
    format!("update-{update:06}.bin")
}

/// The bytes of the checkpoint file of `c`, its weights XORed with those of `base`, the
/// checkpoint before it in the index (`None` for the first: XORed with zeros).
pub fn encode(c: &Checkpoint, base: Option<&Checkpoint>) -> Vec<u8> {
    let n_inputs = c.policy.n_inputs();
    let mut bits = columns(c);
    if let Some(b) = base {
        for (w, v) in bits.iter_mut().zip(columns(b)) {
            *w ^= v;
        }
    }
    // Byte planes, most significant first: sign, exponent and the leading mantissa bits of
    // successive checkpoints mostly agree, so the first planes are nearly all zero.
    let mut planes = Vec::with_capacity(bits.len() * 8);
    for k in (0..8).rev() {
        planes.extend(bits.iter().map(|w| (w >> (8 * k)) as u8));
    }
    let mut out = Vec::new();
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&c.update.to_le_bytes());
    out.extend_from_slice(&(n_inputs as u32).to_le_bytes());
    out.extend_from_slice(&base.map_or(NO_BASE, |b| b.update).to_le_bytes());
    let mut z = ZlibEncoder::new(out, Compression::best());
    z.write_all(&planes).expect("writing to memory");
    z.finish().expect("writing to memory")
}

/// The weights of `c` as bit patterns, column by column: the policy's 8 columns (7 action
/// scores, value), then the discriminator's 7; each column runs over the rows `0..=n_inputs`.
fn columns(c: &Checkpoint) -> Vec<u64> {
    let n_rows = c.policy.n_inputs() + 1;
    let mut out = Vec::with_capacity(n_rows * (COLS + N_ACTIONS));
    for (params, cols) in [
        (c.policy.params(), COLS),
        (&c.discriminator.params[..], N_ACTIONS),
    ] {
        for col in 0..cols {
            out.extend((0..n_rows).map(|r| params[r * cols + col].to_bits()));
        }
    }
    out
}

/// The update the first checkpoint's header names as its base: none.
const NO_BASE: u64 = u64::MAX;

/// Reads the bytes of a checkpoint file back; `expect_inputs` is the index's
/// `n_features + 1` and `base` the checkpoint before it in the index (format 2 stores the
/// difference to it; format 1 files stand alone and ignore it).
///
/// # Errors
/// A file that is not a checkpoint, truncated, over another input count, or whose base is
/// not the checkpoint before it.
pub fn decode(
    bytes: &[u8],
    expect_inputs: usize,
    base: Option<&Checkpoint>,
    path: &Path,
) -> Result<Checkpoint> {
    let bad = |field: &str, message: String| Error::Malformed {
        path: path.to_path_buf(),
        line: 1,
        field: field.into(),
        message,
    };
    let mut r = Reader { bytes, pos: 0 };
    let truncated = || bad("(bytes)", TRUNCATED.into());
    let magic = r.take(8).ok_or_else(truncated)?;
    if magic != MAGIC && magic != MAGIC_V1 {
        return Err(bad(
            "magic",
            "not a rewardbias checkpoint (format RBCKPT02 or RBCKPT01): re-run this run with this version"
                .into(),
        ));
    }
    let update = r.u64().ok_or_else(truncated)?;
    let n_inputs = r.u32().ok_or_else(truncated)? as usize;
    if n_inputs != expect_inputs {
        return Err(bad(
            "n_inputs",
            format!(
                "the checkpoint has {n_inputs} inputs but the env's feature map has {expect_inputs} (features + absorbing input): it was written for another feature map; re-run this run with this version"
            ),
        ));
    }
    let mut policy = LinearPolicy::new(n_inputs);
    let mut discriminator = Discriminator::new(n_inputs);
    if magic == MAGIC_V1 {
        read_v1(&mut r, &mut policy, &mut discriminator)
    } else {
        read_v2(&mut r, base, &mut policy, &mut discriminator)
    }
    .map_err(|(field, message)| bad(field, message))?;
    Ok(Checkpoint {
        update,
        policy,
        discriminator,
    })
}

/// A field of a checkpoint file and what is wrong with it.
type Bad = (&'static str, String);

const TRUNCATED: &str = "truncated checkpoint: re-run this run with this version";

/// Format 1's weights after the header: sparse policy rows, sparse discriminator rows, then
/// the end of the file.
fn read_v1(
    r: &mut Reader<'_>,
    policy: &mut LinearPolicy,
    discriminator: &mut Discriminator,
) -> std::result::Result<(), Bad> {
    read_rows(r, policy.params_mut(), COLS).map_err(|m| ("policy", m))?;
    read_rows(r, &mut discriminator.params, N_ACTIONS).map_err(|m| ("discriminator", m))?;
    if r.pos != r.bytes.len() {
        return Err((
            "(bytes)",
            format!(
                "{} bytes after the discriminator rows",
                r.bytes.len() - r.pos
            ),
        ));
    }
    Ok(())
}

/// Format 2's weights after the header: the update of the base it is stored against (which
/// must be `base`'s), then the zlib-compressed byte planes of every weight's bits XOR the
/// base's, column by column.
fn read_v2(
    r: &mut Reader<'_>,
    base: Option<&Checkpoint>,
    policy: &mut LinearPolicy,
    discriminator: &mut Discriminator,
) -> std::result::Result<(), Bad> {
    let named = r.u64().ok_or_else(|| ("(bytes)", TRUNCATED.to_string()))?;
    let expected = base.map_or(NO_BASE, |b| b.update);
    if named != expected {
        let say = |u: u64| {
            if u == NO_BASE {
                "none".to_string()
            } else {
                format!("update {u}")
            }
        };
        return Err((
            "base",
            format!(
                "the file is stored against {} but the checkpoint before it in the index is {}: the index and its files do not belong together; re-run this run",
                say(named),
                say(expected)
            ),
        ));
    }
    let n_rows = policy.n_inputs() + 1;
    let n = n_rows * (COLS + N_ACTIONS);
    let mut planes = Vec::with_capacity(n * 8);
    ZlibDecoder::new(&r.bytes[r.pos..])
        .take(n as u64 * 8 + 1)
        .read_to_end(&mut planes)
        .map_err(|e| {
            (
                "(weights)",
                format!("{e}: re-run this run with this version"),
            )
        })?;
    if planes.len() != n * 8 {
        return Err((
            "(weights)",
            format!(
                "{} bytes of weights where {n_rows} rows x {} columns need {}: re-run this run with this version",
                planes.len(),
                COLS + N_ACTIONS,
                n * 8
            ),
        ));
    }
    let mut bits: Vec<u64> = (0..n)
        .map(|i| (0..8).fold(0u64, |w, k| (w << 8) | u64::from(planes[k * n + i])))
        .collect();
    if let Some(b) = base {
        for (w, v) in bits.iter_mut().zip(columns(b)) {
            *w ^= v;
        }
    }
    let mut at = bits.into_iter();
    for (params, cols) in [
        (policy.params_mut(), COLS),
        (&mut discriminator.params[..], N_ACTIONS),
    ] {
        for col in 0..cols {
            for r in 0..n_rows {
                params[r * cols + col] = f64::from_bits(at.next().expect("n weights"));
            }
        }
    }
    Ok(())
}

/// Format 1's sparse rows (runs written before format 2).
fn read_rows(
    r: &mut Reader<'_>,
    params: &mut [f64],
    cols: usize,
) -> std::result::Result<(), String> {
    let n_rows = params.len() / cols;
    let truncated = || TRUNCATED.to_string();
    let count = r.u32().ok_or_else(truncated)? as usize;
    let mut last: Option<usize> = None;
    for _ in 0..count {
        let row = r.u32().ok_or_else(truncated)? as usize;
        if row >= n_rows || last.is_some_and(|l| row <= l) {
            return Err(format!("row {row} out of order or outside 0..{n_rows}"));
        }
        last = Some(row);
        for w in &mut params[row * cols..(row + 1) * cols] {
            *w = f64::from_le_bytes(
                r.take(8)
                    .ok_or_else(truncated)?
                    .try_into()
                    .expect("8 bytes"),
            );
        }
    }
    Ok(())
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let s = self.bytes.get(self.pos..self.pos.checked_add(n)?)?;
        self.pos += n;
        Some(s)
    }
    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
}

/// The index of the checkpoints of a run of `spec`.
pub fn index(spec: &RunSpec, checkpoints: &[Checkpoint], curve: &[UpdateStats]) -> CheckpointIndex {
    let n_features = checkpoints
        .first()
        .map_or(0, |c| c.policy.n_inputs().saturating_sub(1));
    let batch = spec.config.batch_size() as u64;
    CheckpointIndex {
        format: 2,
        env: spec.env.short_name().to_string(),
        variant: spec.variant.name().to_string(),
        reward: Row::of(spec.reward),
        seed: spec.seed,
        gamma: spec.config.gamma,
        feature_map: FEATURE_MAP.to_string(),
        n_features,
        absorbing_input: n_features,
        absorbing: spec.reward.is_some_and(|r| r.absorbing()),
        checkpoints: checkpoints
            .iter()
            .map(|c| CheckpointEntry {
                update: c.update,
                frames: c.update * batch,
                real_frames: curve
                    .iter()
                    .find(|u| u.update == c.update)
                    .map_or(0, |u| u.real_frames),
                file: file_name(c.update),
            })
            .collect(),
    }
}

/// Writes `checkpoints/` of a run into `dir`: every file atomically, the index last.
pub fn write(
    dir: &Path,
    spec: &RunSpec,
    checkpoints: &[Checkpoint],
    curve: &[UpdateStats],
) -> Result<()> {
    let cdir = dir.join(DIR);
    std::fs::create_dir_all(&cdir).map_err(|e| Error::io(&cdir, e))?;
    let mut base = None;
    for c in checkpoints {
        crate::fsutil::write(&cdir.join(file_name(c.update)), &encode(c, base))?;
        base = Some(c);
    }
    let idx = index(spec, checkpoints, curve);
    let text = serde_json::to_string_pretty(&idx).expect("an index serialises") + "\n";
    crate::fsutil::write(&cdir.join(INDEX), text.as_bytes())
}

/// The checkpoints of the run in `dir`, with their index.
///
/// # Errors
/// No `checkpoints/` (a run older than checkpoints: the message says to re-run it), a
/// malformed index or file.
pub fn read(dir: &Path) -> Result<(CheckpointIndex, Vec<Checkpoint>)> {
    let ip: PathBuf = dir.join(DIR).join(INDEX);
    let text = match std::fs::read_to_string(&ip) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(Error::Usage(format!(
                "{}: no checkpoints ({} missing): an older run; re-run it with this version",
                dir.display(),
                ip.display()
            )))
        }
        Err(e) => return Err(Error::io(&ip, e)),
    };
    let idx: CheckpointIndex = serde_json::from_str(&text).map_err(|e| Error::Malformed {
        path: ip.clone(),
        line: e.line(),
        field: "(index)".into(),
        message: format!("{e}: re-run this run with this version"),
    })?;
    let mut out = Vec::with_capacity(idx.checkpoints.len());
    for (k, entry) in idx.checkpoints.iter().enumerate() {
        let p = dir.join(DIR).join(&entry.file);
        let bytes = std::fs::read(&p).map_err(|e| Error::io(&p, e))?;
        let c = decode(&bytes, idx.n_features + 1, out.last(), &p)?;
        if c.update != entry.update {
            return Err(Error::Malformed {
                path: ip.clone(),
                line: 1,
                field: format!("checkpoints[{k}].update"),
                message: format!(
                    "the index says update {} but {} holds update {}",
                    entry.update,
                    p.display(),
                    c.update
                ),
            });
        }
        out.push(c);
    }
    Ok((idx, out))
}
