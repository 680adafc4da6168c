//! The tracker's state as bytes: one versioned blob with a checksum,
//! levels and contexts alike, checked against the model it was taken from.

use super::{ContextState, Tracker};
use crate::{core_err, Result};

/// The first bytes of a saved state.
pub(super) const MAGIC: &[u8; 4] = b"CDTS";
/// The version of the state layout; bumped on any change (2: the context
/// layer's part and the checksum).
pub const STATE_VERSION: u32 = 2;
/// Bytes before the per-level records: magic, version, fingerprint, levels,
/// `at_start`.
pub(super) const HEADER: usize = 4 + 4 + 8 + 4 + 1;
/// Bytes of one level's record: prev, flags, last node, last unit, active.
pub(super) const RECORD: usize = 8 + 1 + 8 + 8 + 8;
/// Bytes of the context part before its posterior: the number of contexts
/// (0 without a context layer), then with one the unit and the label.
const CONTEXT_HEAD: usize = 4;
const CONTEXT_UNIT_LABEL: usize = 8 + 8;
/// Bytes of the checksum that ends a state: FNV-1a of every byte before it.
pub(super) const CHECKSUM: usize = 8;

/// The FNV-1a offset basis.
pub(super) const FNV_BASIS: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a over bytes. A single changed bit always changes the hash (each
/// step is a bijection of the running hash), so it detects every single-bit
/// flip of a state.
pub(super) fn fnv1a(hash: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(hash, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// FNV-1a over 64-bit words (their little-endian bytes).
pub(super) fn fnv1a_words(hash: u64, words: impl IntoIterator<Item = i64>) -> u64 {
    words
        .into_iter()
        .fold(hash, |h, w| fnv1a(h, &w.to_le_bytes()))
}

impl Tracker {
    /// The length of a state of this tracker.
    fn state_len(&self) -> usize {
        let k = self.contexts.as_ref().map_or(0, |c| c.filter.n_contexts());
        let context = if k > 0 { CONTEXT_UNIT_LABEL + 8 * k } else { 0 };
        HEADER + RECORD * self.chain.n_levels() + CONTEXT_HEAD + context + CHECKSUM
    }

    /// The state as bytes (little-endian, versioned by [`STATE_VERSION`]):
    /// the header, one record per level, the context part (the number of
    /// contexts, 0 without a context layer; then the unit, the label and the
    /// posterior) and an FNV-1a checksum of all the bytes before it.
    pub fn state(&self) -> Vec<u8> {
        let (levels, at_start) = self.chain.state();
        let mut b = Vec::with_capacity(self.state_len());
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&STATE_VERSION.to_le_bytes());
        b.extend_from_slice(&self.fingerprint.to_le_bytes());
        b.extend_from_slice(&(levels.len() as u32).to_le_bytes());
        b.push(u8::from(at_start));
        for s in levels {
            b.extend_from_slice(&s.prev.to_le_bytes());
            b.push(u8::from(s.has_prev) | (u8::from(s.prev_valid) << 1));
            b.extend_from_slice(&s.last_node.to_le_bytes());
            b.extend_from_slice(&s.last_unit.to_le_bytes());
            b.extend_from_slice(&s.active.to_le_bytes());
        }
        match &self.contexts {
            None => b.extend_from_slice(&0u32.to_le_bytes()),
            Some(c) => {
                b.extend_from_slice(&(c.filter.n_contexts() as u32).to_le_bytes());
                b.extend_from_slice(&c.now.unit.to_le_bytes());
                b.extend_from_slice(&c.now.label.to_le_bytes());
                for p in &c.now.posterior {
                    b.extend_from_slice(&p.to_le_bytes());
                }
            }
        }
        let sum = fnv1a(FNV_BASIS, &b);
        b.extend_from_slice(&sum.to_le_bytes());
        b
    }

    /// Restore a state from [`Tracker::state`]; a state that is not one of
    /// this model's (corrupt, truncated, another version or model) is an
    /// `InvalidParameter` error and leaves the tracker unchanged.
    pub fn set_state(&mut self, bytes: &[u8]) -> Result<()> {
        let what = "state";
        let n = self.chain.n_levels();
        let bad = |why: String| {
            core_err!(
                InvalidParameter,
                "{what} is not a tracker state of this model: {why}"
            )
        };
        if bytes.len() < HEADER + CONTEXT_HEAD + CHECKSUM || &bytes[..4] != MAGIC {
            return Err(bad(format!("it does not start with {MAGIC:?}")));
        }
        let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap_or([0; 4]));
        let u64_at = |i: usize| u64::from_le_bytes(bytes[i..i + 8].try_into().unwrap_or([0; 8]));
        let version = u32_at(4);
        if version != STATE_VERSION {
            return Err(bad(format!(
                "it has layout version {version}, this version of context-discovery reads \
                 version {STATE_VERSION}"
            )));
        }
        let body = bytes.len() - CHECKSUM;
        if u64_at(body) != fnv1a(FNV_BASIS, &bytes[..body]) {
            return Err(bad(
                "its checksum does not match (corrupt or truncated)".into()
            ));
        }
        if u64_at(8) != self.fingerprint {
            return Err(bad("it was saved from another model".into()));
        }
        let levels = u32_at(16) as usize;
        if levels != n || bytes.len() != self.state_len() {
            return Err(bad(format!(
                "{} bytes for {levels} levels, expected {} for {n}",
                bytes.len(),
                self.state_len()
            )));
        }
        let at_start = match bytes[20] {
            0 => false,
            1 => true,
            v => return Err(bad(format!("episode flag {v}"))),
        };
        let mut states = Vec::with_capacity(n);
        for li in 0..n {
            let r = HEADER + RECORD * li;
            let flags = bytes[r + 8];
            if flags > 3 {
                return Err(bad(format!("level {li}'s flags are {flags}")));
            }
            let mut s = self.chain.state().0[li];
            s.prev = u64_at(r);
            s.has_prev = flags & 1 != 0;
            s.prev_valid = flags & 2 != 0;
            s.last_node = u64_at(r + 9) as i64;
            s.last_unit = u64_at(r + 17) as i64;
            s.active = u64_at(r + 25) as i64;
            states.push(s);
        }
        let at = HEADER + RECORD * n;
        let k = u32_at(at) as usize;
        let context = match &self.contexts {
            None if k == 0 => None,
            Some(c) if k == c.filter.n_contexts() => {
                let at = at + CONTEXT_HEAD;
                let now = ContextState {
                    unit: u64_at(at) as i64,
                    label: u64_at(at + 8) as i64,
                    posterior: (0..k)
                        .map(|j| f64::from_bits(u64_at(at + CONTEXT_UNIT_LABEL + 8 * j)))
                        .collect(),
                };
                // the level's active unit is the unit of its last event, which
                // the filter saw, unless an episode is about to start
                let active = if at_start { -1 } else { states[c.level].active };
                check_context(&now, c.filter.n_units(), active).map_err(bad)?;
                Some(now)
            }
            _ => return Err(bad(format!("it has {k} contexts"))),
        };
        self.chain.set_state(&states, at_start, what)?;
        if let (Some(c), Some(now)) = (&mut self.contexts, context) {
            c.now = now;
        }
        Ok(())
    }
}

/// Why a saved filter state cannot be one the filter reached over `v` units
/// with the level's unit now `active`, if it cannot: the unit and the label
/// are both -1 (no event yet, the posterior all 0) or both set, the
/// posterior a distribution whose most probable context is the label.
fn check_context(now: &ContextState, v: usize, active: i64) -> std::result::Result<(), String> {
    let (unit, label, post) = (now.unit, now.label, &now.posterior);
    let k = post.len();
    if !(-1..v as i64).contains(&unit) || !(-1..k as i64).contains(&label) {
        return Err(format!(
            "its context part has unit {unit} and context {label}, out of range for {v} units \
             and {k} contexts"
        ));
    }
    if unit != active {
        return Err(format!(
            "its context part has unit {unit}, the level's unit is {active}"
        ));
    }
    if (unit < 0) != (label < 0) {
        return Err(format!(
            "its context part has unit {unit} and context {label} (both or neither must be -1)"
        ));
    }
    if unit < 0 {
        if post.iter().any(|p| p.to_bits() != 0) {
            return Err("its context part has a posterior before any event".into());
        }
        return Ok(());
    }
    let sum: f64 = post.iter().sum();
    if post.iter().any(|p| !(p.is_finite() && *p >= 0.0)) || (sum - 1.0).abs() > 1e-9 {
        return Err(format!(
            "its context part's posterior {post:?} is not a distribution"
        ));
    }
    let best = (1..k).fold(0, |b, j| if post[j] > post[b] { j } else { b });
    if best as i64 != label {
        return Err(format!(
            "its context part has context {label}, its posterior's most probable is {best}"
        ));
    }
    Ok(())
}
