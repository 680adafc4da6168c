//! Online tracking: [`Tracker`] runs a fitted model's level chain one step
//! (or one chunk) at a time, keeping the chain's few words of state per level
//! between calls, so that any split of a stream into chunks gives exactly
//! the units of `transform` over the whole stream. With the model's context
//! layer it also runs the layer's filter ([`crate::sticky::Filter`]) on its
//! level's unit changes in the same call, so the contexts equal `transform`'s
//! too. Its state (levels and contexts) is one versioned blob with a
//! checksum, checked against the model it was taken from.
//!
//! A call that fails (a bad symbol, an impossible context event) leaves the
//! tracker as it was: the symbols are checked before any is fed, and the
//! chain's state is restored if the filter fails half-way.

use crate::alloc;
use crate::chain::{Chain, State, Unit};
use crate::counting::{symbol, Symbol};
use crate::sticky::{self, Filter};
use crate::{core_err, Result};

/// The first bytes of a saved state.
const MAGIC: &[u8; 4] = b"CDTS";
/// The version of the state layout; bumped on any change (2: the context
/// layer's part and the checksum).
pub const STATE_VERSION: u32 = 2;
/// Bytes before the per-level records: magic, version, fingerprint, levels,
/// `at_start`.
const HEADER: usize = 4 + 4 + 8 + 4 + 1;
/// Bytes of one level's record: prev, flags, last node, last unit, active.
const RECORD: usize = 8 + 1 + 8 + 8 + 8;
/// Bytes of the context part before its posterior: the number of contexts
/// (0 without a context layer), then with one the unit and the label.
const CONTEXT_HEAD: usize = 4;
const CONTEXT_UNIT_LABEL: usize = 8 + 8;
/// Bytes of the checksum that ends a state: FNV-1a of every byte before it.
const CHECKSUM: usize = 8;

/// The FNV-1a offset basis.
const FNV_BASIS: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a over bytes. A single changed bit always changes the hash (each
/// step is a bijection of the running hash), so it detects every single-bit
/// flip of a state.
fn fnv1a(hash: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(hash, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// FNV-1a over 64-bit words (their little-endian bytes).
fn fnv1a_words(hash: u64, words: impl IntoIterator<Item = i64>) -> u64 {
    words
        .into_iter()
        .fold(hash, |h, w| fnv1a(h, &w.to_le_bytes()))
}

/// Where the context filter stands within an episode.
#[derive(Clone, Debug, PartialEq)]
struct ContextState {
    /// The level's unit at the last event (-1: no event yet this episode).
    unit: i64,
    /// The context reported (-1: none yet).
    label: i64,
    /// The posterior after the last event (all 0 before the first).
    posterior: Vec<f64>,
}

impl ContextState {
    fn fresh(k: usize) -> Self {
        Self {
            unit: -1,
            label: -1,
            posterior: vec![0.0; k],
        }
    }
}

/// The context layer: its filter over one level's unit changes, and where
/// it stands.
#[derive(Clone, Debug)]
struct Contexts {
    filter: Filter,
    /// The level whose unit changes are the events.
    level: usize,
    now: ContextState,
    /// Scratch posteriors: a call runs on these and commits to `now` only
    /// when it succeeds.
    work: [Vec<f64>; 2],
}

impl Contexts {
    /// The contexts after each step of a piece whose level units are `row`,
    /// into `labels` (`K`: the number of contexts, or 0 for any). The piece
    /// starts at step `col` of the call (the step an impossible event's
    /// message names).
    fn follow<const K: usize>(
        &mut self,
        row: &[impl Unit + Into<i64>],
        labels: &mut [impl Unit],
        col: usize,
    ) -> Result<()> {
        let (mut unit, mut label) = (self.now.unit, self.now.label);
        let [a, b] = &mut self.work;
        a.copy_from_slice(&self.now.posterior);
        let (mut prev, mut cur) = (a, b);
        let v = self.filter.n_units();
        for (t, (&u, l)) in row.iter().zip(labels.iter_mut()).enumerate() {
            let u: i64 = u.into();
            if u != unit && u >= 0 {
                // every unit of the level is below `v` (checked in `new`)
                let (previous, prior) = if unit >= 0 {
                    (unit as usize, Some(&prev[..]))
                } else {
                    (v, None)
                };
                label = self
                    .filter
                    .event::<K>(previous, u as usize, prior, cur, col + t)?
                    as i64;
                std::mem::swap(&mut prev, &mut cur);
                unit = u;
            }
            *l = Unit::from_unit(label);
        }
        self.now.posterior.copy_from_slice(prev);
        self.now.unit = unit;
        self.now.label = label;
        Ok(())
    }
}

/// The context layer of a model, as [`Tracker::new`] takes it: the level
/// whose unit changes are its events and its chain's tables.
#[derive(Clone, Copy)]
pub struct Layer<'a> {
    pub level: usize,
    pub chain: sticky::Chain<'a>,
}

/// The whole state of a tracker, to restore it after a failed call.
#[derive(Clone, Debug)]
pub struct Snapshot {
    levels: Vec<State>,
    at_start: bool,
    context: Option<ContextState>,
}

/// A model's level chain over every level, and its context layer if it has
/// one, fed step by step.
#[derive(Clone, Debug)]
pub struct Tracker {
    chain: Chain,
    contexts: Option<Contexts>,
    /// A hash of the model's tables, so that a state is only restored into
    /// a tracker of the model it came from.
    fingerprint: u64,
    /// The chain's state before the current feed (reused buffer).
    saved: Vec<State>,
}

impl Tracker {
    /// A tracker of every level of the model given by its tables (as
    /// [`Chain::new`]) and of its context layer `layer` if any, writing units
    /// of type `U`.
    pub fn new<U: Unit>(
        pairs: &[&[i64]],
        units: &[&[i64]],
        collapse: bool,
        layer: Option<Layer<'_>>,
    ) -> Result<Self> {
        let levels: Vec<i64> = (0..pairs.len() as i64).collect();
        let chain = Chain::new::<U>(pairs, units, collapse, &levels)?;
        let mut h = fnv1a_words(FNV_BASIS, [i64::from(collapse), pairs.len() as i64]);
        for (p, u) in pairs.iter().zip(units) {
            h = fnv1a_words(h, [p.len() as i64]);
            h = fnv1a_words(h, p.iter().copied());
            h = fnv1a_words(h, u.iter().copied());
        }
        let contexts = layer.map(|l| Self::contexts::<U>(l, units)).transpose()?;
        if let Some(c) = &contexts {
            let t = c.filter.chain();
            h = fnv1a_words(h, [c.level as i64, c.filter.n_contexts() as i64]);
            h = fnv1a_words(h, [t.n_units as i64]);
            for table in [t.emission, t.transmat, t.start] {
                h = fnv1a_words(h, table.iter().map(|x| x.to_bits() as i64));
            }
        }
        let saved = chain.state().0.to_vec();
        Ok(Self {
            chain,
            contexts,
            fingerprint: h,
            saved,
        })
    }

    /// The context layer's filter, checked against the levels' units.
    fn contexts<U: Unit>(layer: Layer<'_>, units: &[&[i64]]) -> Result<Contexts> {
        let filter = Filter::new(layer.chain)?;
        let (k, v) = (filter.n_contexts(), filter.n_units());
        let Some(level_units) = units.get(layer.level) else {
            return Err(core_err!(
                InvalidParameter,
                "the context layer's level is {}, the model has {} levels",
                layer.level,
                units.len()
            ));
        };
        if let Some(u) = level_units.iter().find(|&&u| !(0..v as i64).contains(&u)) {
            return Err(core_err!(
                InvalidParameter,
                "level {} has unit {u}, the context layer has {v} units",
                layer.level
            ));
        }
        if k as i64 - 1 > U::MAX {
            return Err(core_err!(
                InvalidParameter,
                "dtype {} cannot hold context {}",
                U::NAME,
                k - 1
            ));
        }
        Ok(Contexts {
            filter,
            level: layer.level,
            now: ContextState::fresh(k),
            work: [vec![0.0; k], vec![0.0; k]],
        })
    }

    /// The length of one step's units: one per level, and the context when
    /// there is a context layer.
    pub fn n_outputs(&self) -> usize {
        self.chain.n_rows() + usize::from(self.contexts.is_some())
    }

    /// The number of levels.
    pub fn n_levels(&self) -> usize {
        self.chain.n_rows()
    }

    /// The context after the last step fed (-1 before the first event of
    /// the episode), None without a context layer.
    pub fn context(&self) -> Option<i64> {
        self.contexts.as_ref().map(|c| c.now.label)
    }

    /// The units of every level (and the context) after the step `x`, into
    /// `out` ([`Tracker::n_outputs`] values).
    #[inline]
    pub fn update<T: Symbol, U: Unit + Into<i64>>(&mut self, x: T, out: &mut [U]) -> Result<()> {
        out.fill(U::from_unit(-1));
        self.feed(&[x], out, 1, 0)
    }

    /// An output buffer for `n` steps (`n_outputs x n`, all -1).
    pub fn output<U: Unit>(&self, n: usize) -> Result<Vec<U>> {
        let len = alloc::checked_len(self.n_outputs(), n, "the units", std::mem::size_of::<U>())?;
        alloc::vec_filled(len, U::from_unit(-1), "the units")
    }

    /// The units of every level (and the context) at each step of `seq`,
    /// into the columns `col..col + seq.len()` of `out`'s rows of `stride`
    /// (as [`Chain::feed`], the context in the last row). `col` is where
    /// `seq` starts in the caller's chunk: the index of a bad symbol in the
    /// message counts from there. On an error the tracker is unchanged.
    pub fn feed<T: Symbol, U: Unit + Into<i64>>(
        &mut self,
        seq: &[T],
        out: &mut [U],
        stride: usize,
        col: usize,
    ) -> Result<()> {
        // every symbol before any is fed: a bad one leaves the tracker as it was
        for (i, &x) in seq.iter().enumerate() {
            symbol(x, col + i)?;
        }
        let Some(contexts) = &mut self.contexts else {
            return self.chain.feed(seq, None, out, stride, col);
        };
        let rows = self.chain.n_rows();
        if out.len() != (rows + 1) * stride || col + seq.len() > stride {
            return Err(core_err!(
                Internal,
                "tracker fed {} steps at column {col} of rows of {stride} in {}",
                seq.len(),
                out.len()
            ));
        }
        let (levels, last) = out.split_at_mut(rows * stride);
        self.saved.clear();
        self.saved.extend_from_slice(self.chain.state().0);
        let at_start = self.chain.state().1;
        self.chain.feed(seq, None, levels, stride, col)?;
        let at = contexts.level * stride + col;
        let row = &levels[at..at + seq.len()];
        let labels = &mut last[col..col + seq.len()];
        let k = contexts.filter.n_contexts();
        if let Err(err) = sticky::with_width!(k, follow_contexts(contexts, row, labels, col)) {
            self.chain
                .set_state(&self.saved, at_start, "the saved state")?;
            return Err(err);
        }
        Ok(())
    }

    /// The whole state, to [`Tracker::restore`] after a call that failed
    /// between two feeds.
    pub fn snapshot(&self) -> Snapshot {
        let (levels, at_start) = self.chain.state();
        Snapshot {
            levels: levels.to_vec(),
            at_start,
            context: self.contexts.as_ref().map(|c| c.now.clone()),
        }
    }

    /// Go back to a [`Tracker::snapshot`] of this tracker.
    pub fn restore(&mut self, snapshot: &Snapshot) -> Result<()> {
        self.chain
            .set_state(&snapshot.levels, snapshot.at_start, "the snapshot")?;
        if let (Some(c), Some(now)) = (&mut self.contexts, &snapshot.context) {
            c.now.clone_from(now);
        }
        Ok(())
    }

    /// An episode boundary: the next step starts a new episode.
    pub fn reset(&mut self) {
        self.chain.reset();
        if let Some(c) = &mut self.contexts {
            c.now = ContextState::fresh(c.filter.n_contexts());
        }
    }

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

/// [`Contexts::follow`] as a free function, for [`sticky::with_width`].
#[inline(always)]
fn follow_contexts<const K: usize>(
    contexts: &mut Contexts,
    row: &[impl Unit + Into<i64>],
    labels: &mut [impl Unit],
    col: usize,
) -> Result<()> {
    contexts.follow::<K>(row, labels, col)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::transform_levels;
    use crate::rng::Xoshiro256StarStar;

    /// Two levels over symbols 0..3 (all pairs seen), units mod 2 and 3.
    fn tables() -> (Vec<i64>, Vec<i64>, Vec<i64>, Vec<i64>) {
        let p0: Vec<i64> = (0..3)
            .flat_map(|a| (0..3).flat_map(move |b| [a, b]))
            .collect();
        let u0: Vec<i64> = (0..9).map(|i| i % 2).collect();
        let p1: Vec<i64> = vec![0, 1, 1, 0];
        let u1: Vec<i64> = vec![0, 1];
        (p0, u0, p1, u1)
    }

    #[test]
    fn chunks_steps_and_resets_equal_transform() {
        let (p0, u0, p1, u1) = tables();
        let (p, u): (Vec<&[i64]>, Vec<&[i64]>) = (vec![&p0, &p1], vec![&u0, &u1]);
        let mut rng = Xoshiro256StarStar::seed_from_u64(11);
        for trial in 0..200 {
            let n = rng.bounded(300) as usize;
            let seq: Vec<u32> = (0..n).map(|_| rng.bounded(4)).collect();
            let starts: Vec<bool> = (0..n).map(|_| rng.bounded(25) == 0).collect();
            let collapse = trial % 2 == 0;
            let want: Vec<i8> =
                transform_levels(&seq, Some(&starts), &p, &u, collapse, &[0, 1]).unwrap();
            let mut tracker = Tracker::new::<i8>(&p, &u, collapse, None).unwrap();
            let mut got = vec![vec![]; 2];
            let mut a = 0;
            while a < n {
                // a chunk never crosses an episode start but may begin at one
                let mut b = (a + 1 + rng.bounded(30) as usize).min(n);
                if let Some(k) = (a + 1..b).find(|&t| starts[t]) {
                    b = k;
                }
                if starts[a] {
                    tracker.reset();
                }
                if b - a == 1 && trial % 3 == 0 {
                    let mut one = [0i8; 2];
                    tracker.update(seq[a], &mut one).unwrap();
                    got[0].push(one[0]);
                    got[1].push(one[1]);
                } else {
                    let mut out: Vec<i8> = tracker.output(b - a).unwrap();
                    tracker.feed(&seq[a..b], &mut out, b - a, 0).unwrap();
                    got[0].extend_from_slice(&out[..b - a]);
                    got[1].extend_from_slice(&out[b - a..]);
                }
                // a saved and restored state continues identically
                let saved = tracker.state();
                tracker = Tracker::new::<i8>(&p, &u, collapse, None).unwrap();
                tracker.set_state(&saved).unwrap();
                a = b;
            }
            assert_eq!(got.concat(), want, "trial {trial}");
        }
    }

    /// Make a state's checksum right again after an edit.
    fn seal(v: &mut [u8]) {
        let body = v.len() - CHECKSUM;
        let sum = fnv1a(FNV_BASIS, &v[..body]);
        v[body..].copy_from_slice(&sum.to_le_bytes());
    }

    #[test]
    fn corrupt_states_are_rejected() {
        let (p0, u0, p1, u1) = tables();
        let (p, u): (Vec<&[i64]>, Vec<&[i64]>) = (vec![&p0, &p1], vec![&u0, &u1]);
        let mut tracker = Tracker::new::<i8>(&p, &u, true, None).unwrap();
        let mut out: Vec<i8> = tracker.output(4).unwrap();
        tracker.feed(&[0u8, 1, 2, 1], &mut out, 4, 0).unwrap();
        let good = tracker.state();
        let expect = |bytes: &[u8], msg: &str| {
            let mut t = Tracker::new::<i8>(&p, &u, true, None).unwrap();
            let err = t.set_state(bytes).unwrap_err().to_string();
            assert!(err.contains(msg), "{err}");
        };
        expect(&good[..10], "does not start with");
        expect(&good[..good.len() - 1], "checksum does not match");
        // a field set to a bad value, with the checksum made right again
        let edited = |edit: &dyn Fn(&mut Vec<u8>)| {
            let mut v = good.clone();
            edit(&mut v);
            seal(&mut v);
            v
        };
        expect(&edited(&|v| v[4] = 9), "layout version 9");
        let other = Tracker::new::<i8>(&p, &u, false, None).unwrap();
        expect(&other.state(), "another model");
        expect(&edited(&|v| v.insert(HEADER, 0)), "bytes for 2 levels");
        expect(&edited(&|v| v[HEADER + 8] = 7), "flags are 7");
        let at = |v: &mut Vec<u8>, i: usize, x: i64| v[i..i + 8].copy_from_slice(&x.to_le_bytes());
        expect(
            &edited(&|v| at(v, HEADER + 25, 5)),
            "level 0's active unit is 5",
        );
        expect(
            &edited(&|v| at(v, HEADER + 9, 9)),
            "level 0's last node is 9",
        );
        expect(
            &edited(&|v| v[HEADER + 2 * RECORD] = 2),
            "it has 2 contexts",
        );
        // every single-bit flip is refused
        for bit in 0..good.len() * 8 {
            let mut v = good.clone();
            v[bit / 8] ^= 1 << (bit % 8);
            let mut t = Tracker::new::<i8>(&p, &u, true, None).unwrap();
            assert!(t.set_state(&v).is_err(), "bit {bit}");
        }
        assert!(tracker.set_state(&good).is_ok());
    }

    #[test]
    fn a_failed_feed_leaves_the_tracker_unchanged() {
        let (p0, u0, p1, u1) = tables();
        let (p, u): (Vec<&[i64]>, Vec<&[i64]>) = (vec![&p0, &p1], vec![&u0, &u1]);
        // level 0's units 0 and 1; only the first event of an episode is
        // possible (every later event has likelihood 0 under both contexts)
        let mut emission = vec![0.0; 2 * 3 * 2];
        for j in 0..2 {
            emission[j * 6 + 4] = 0.5;
            emission[j * 6 + 5] = 0.5;
        }
        let layer = Layer {
            level: 0,
            chain: sticky::Chain {
                emission: &emission,
                n_units: 2,
                transmat: &[0.9, 0.1, 0.1, 0.9],
                start: &[0.5, 0.5],
            },
        };
        let mut tracker = Tracker::new::<i8>(&p, &u, true, Some(layer)).unwrap();
        let mut one = [0i8; 3];
        tracker.update(0u8, &mut one).unwrap();
        tracker.update(0u8, &mut one).unwrap();
        assert_eq!(one, [0, -1, 0], "the first event's context");
        let before = tracker.state();
        let seq = [1u8, 2, 1, 0, 1, 2];
        let mut out: Vec<i8> = tracker.output(seq.len()).unwrap();
        let err = tracker.feed(&seq, &mut out, seq.len(), 0).unwrap_err();
        assert!(err.to_string().contains("likelihood 0"), "{err}");
        assert_eq!(tracker.state(), before);
        let err = tracker.feed(&[0i64, -4], &mut out[..6], 2, 0).unwrap_err();
        assert!(err.to_string().contains("element 1 (-4)"), "{err}");
        assert_eq!(tracker.state(), before);
        // the state round-trips, and a restored snapshot too
        let snapshot = tracker.snapshot();
        let mut again = Tracker::new::<i8>(&p, &u, true, Some(layer)).unwrap();
        again.set_state(&before).unwrap();
        assert_eq!(again.state(), before);
        tracker.reset();
        tracker.restore(&snapshot).unwrap();
        assert_eq!(tracker.state(), before);
    }
}
