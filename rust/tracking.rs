//! Online tracking: [`Tracker`] runs a fitted model's level chain one step
//! (or one chunk) at a time, keeping the chain's few words of state per level
//! between calls, so that any split of a stream into chunks gives exactly
//! the units of `transform` over the whole stream. Its state can be saved as
//! bytes and restored, checked against the model it was taken from.

use crate::chain::{Chain, Unit};
use crate::counting::Symbol;
use crate::{core_err, Result};

/// The first bytes of a saved state.
const MAGIC: &[u8; 4] = b"CDTS";
/// The version of the state layout; bumped on any change.
pub const STATE_VERSION: u32 = 1;
/// Bytes before the per-level records: magic, version, fingerprint, levels,
/// `at_start`.
const HEADER: usize = 4 + 4 + 8 + 4 + 1;
/// Bytes of one level's record: prev, flags, last node, last unit, active.
const RECORD: usize = 8 + 1 + 8 + 8 + 8;

/// A model's level chain over every level, fed step by step.
#[derive(Clone, Debug)]
pub struct Tracker {
    chain: Chain,
    /// A hash of the model's tables, so that a state is only restored into
    /// a tracker of the model it came from.
    fingerprint: u64,
}

/// FNV-1a over 64-bit words.
fn fnv1a(hash: u64, words: impl IntoIterator<Item = i64>) -> u64 {
    words.into_iter().fold(hash, |h, w| {
        w.to_le_bytes()
            .iter()
            .fold(h, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
    })
}

impl Tracker {
    /// A tracker of every level of the model given by its tables (as
    /// [`Chain::new`]), writing units of type `U`.
    pub fn new<U: Unit>(pairs: &[&[i64]], units: &[&[i64]], collapse: bool) -> Result<Self> {
        let levels: Vec<i64> = (0..pairs.len() as i64).collect();
        let chain = Chain::new::<U>(pairs, units, collapse, &levels)?;
        let mut h = fnv1a(
            0xcbf2_9ce4_8422_2325,
            [i64::from(collapse), pairs.len() as i64],
        );
        for (p, u) in pairs.iter().zip(units) {
            h = fnv1a(h, [p.len() as i64]);
            h = fnv1a(h, p.iter().copied());
            h = fnv1a(h, u.iter().copied());
        }
        Ok(Self {
            chain,
            fingerprint: h,
        })
    }

    /// The number of levels (the length of one step's units).
    pub fn n_levels(&self) -> usize {
        self.chain.n_rows()
    }

    /// The units of every level after the step `x`, into `out` (one per
    /// level).
    #[inline]
    pub fn update<T: Symbol, U: Unit>(&mut self, x: T, out: &mut [U]) -> Result<()> {
        out.fill(U::from_unit(-1));
        self.chain.feed(&[x], None, out, 1, 0)
    }

    /// An output buffer for `n` steps (`n_levels x n`, all -1).
    pub fn output<U: Unit>(&self, n: usize) -> Result<Vec<U>> {
        self.chain.output(n)
    }

    /// The units of every level at each step of `seq`, into the columns
    /// `col..col + seq.len()` of `out`'s rows of `stride` (as [`Chain::feed`]).
    pub fn feed<T: Symbol, U: Unit>(
        &mut self,
        seq: &[T],
        out: &mut [U],
        stride: usize,
        col: usize,
    ) -> Result<()> {
        self.chain.feed(seq, None, out, stride, col)
    }

    /// An episode boundary: the next step starts a new episode.
    pub fn reset(&mut self) {
        self.chain.reset();
    }

    /// The state as bytes (little-endian, versioned by [`STATE_VERSION`]).
    pub fn state(&self) -> Vec<u8> {
        let (levels, at_start) = self.chain.state();
        let mut b = Vec::with_capacity(HEADER + RECORD * levels.len());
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
        if bytes.len() < HEADER || &bytes[..4] != MAGIC {
            return Err(bad(format!("it does not start with {MAGIC:?}")));
        }
        let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap_or([0; 4]));
        let u64_at = |i: usize| u64::from_le_bytes(bytes[i..i + 8].try_into().unwrap_or([0; 8]));
        let version = u32_at(4);
        if version != STATE_VERSION {
            return Err(bad(format!("version {version}, expected {STATE_VERSION}")));
        }
        if u64_at(8) != self.fingerprint {
            return Err(bad("it was saved from another model".into()));
        }
        let levels = u32_at(16) as usize;
        if levels != n || bytes.len() != HEADER + RECORD * n {
            return Err(bad(format!(
                "{} bytes for {levels} levels, expected {} for {n}",
                bytes.len(),
                HEADER + RECORD * n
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
        self.chain.set_state(&states, at_start, what)
    }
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
            let mut tracker = Tracker::new::<i8>(&p, &u, collapse).unwrap();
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
                tracker = Tracker::new::<i8>(&p, &u, collapse).unwrap();
                tracker.set_state(&saved).unwrap();
                a = b;
            }
            assert_eq!(got.concat(), want, "trial {trial}");
        }
    }

    #[test]
    fn corrupt_states_are_rejected() {
        let (p0, u0, p1, u1) = tables();
        let (p, u): (Vec<&[i64]>, Vec<&[i64]>) = (vec![&p0, &p1], vec![&u0, &u1]);
        let mut tracker = Tracker::new::<i8>(&p, &u, true).unwrap();
        let mut out: Vec<i8> = tracker.output(4).unwrap();
        tracker.feed(&[0u8, 1, 2, 1], &mut out, 4, 0).unwrap();
        let good = tracker.state();
        let expect = |bytes: &[u8], msg: &str| {
            let mut t = Tracker::new::<i8>(&p, &u, true).unwrap();
            let err = t.set_state(bytes).unwrap_err().to_string();
            assert!(err.contains(msg), "{err}");
        };
        expect(&good[..10], "does not start with");
        expect(&good[..good.len() - 1], "bytes for 2 levels");
        let mut v = good.clone();
        v[4] = 9;
        expect(&v, "version 9");
        let other = Tracker::new::<i8>(&p, &u, false).unwrap();
        expect(&other.state(), "another model");
        let mut v = good.clone();
        v[HEADER + 8] = 7;
        expect(&v, "flags are 7");
        let mut v = good.clone();
        v[HEADER + 25..HEADER + 33].copy_from_slice(&5i64.to_le_bytes());
        expect(&v, "level 0's active unit is 5");
        let mut v = good.clone();
        v[HEADER + 9..HEADER + 17].copy_from_slice(&9i64.to_le_bytes());
        expect(&v, "level 0's last node is 9");
        assert!(tracker.set_state(&good).is_ok());
    }
}
