//! The hierarchy's level chain: [`Chain`] runs a fitted model's levels over
//! a sequence (what `HierarchicalTransitionModel.transform` does). The
//! fit-side step from one level's nodes to the next level's sequence
//! (`_node_stream` followed by `_relabel`) is [`next_level`], in its own
//! file (`chain/next_level.rs`).
//!
//! Semantics, per level (exactly those of `learning/hierarchy.py`):
//!
//! * the node of element `i` is the row of `(seq[i-1], seq[i])` in the
//!   level's pair table, -1 when absent or when element `i` starts an
//!   episode; it becomes known at element `i`'s time;
//! * the level's *stream* is its valid nodes; a node right after a gap (an
//!   invalid node or the level's start) or at an episode start starts a
//!   stream episode; with `collapse`, a node equal to the previous valid
//!   node that does not start an episode is merged into it (the first time
//!   is kept);
//! * each stream node is an *event*: its unit is `units[node]`; the unit
//!   active at step `t` is the unit of the latest event at or before `t`, -1
//!   before the first event of `t`'s episode of the original sequence;
//! * the next level's sequence is the events' units with their times and
//!   stream starts; with `collapse`, an event whose unit equals the previous
//!   event's unit and that does not start an episode is merged into it.
//!
//! Every step of this is causal, so [`Chain`] keeps a few words of state per
//! level and is fed the original sequence in chunks, each writing its own
//! columns of the output: one pass, no memory per step beyond the output,
//! and the bindings check for Ctrl-C between chunks. Every input element is
//! read once. The same chain, fed one step or one chunk per call, is the
//! online tracker ([`crate::tracking`]).

use crate::alloc;
use crate::counting::{symbol, PairIndex, Symbol};
use crate::{core_err, Result};

mod next_level;
pub use next_level::{next_level, next_level_unit_steps, NextLevel};

/// An integer output type of the chain.
pub trait Unit: Copy + Send {
    const NAME: &'static str;
    const MAX: i64;
    fn from_unit(v: i64) -> Self;
}

macro_rules! unit_impl {
    ($($t:ty => $name:literal),*) => {$(
        impl Unit for $t {
            const NAME: &'static str = $name;
            const MAX: i64 = <$t>::MAX as i64;
            #[inline(always)]
            fn from_unit(v: i64) -> Self {
                v as $t
            }
        }
    )*};
}
unit_impl!(i8 => "int8", i16 => "int16", i32 => "int32", i64 => "int64");

/// A fitted level: its pair index and each node's unit.
#[derive(Clone, Debug)]
struct ChainLevel {
    index: PairIndex,
    units: Vec<u32>,
}

/// The streaming state of one level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct State {
    /// The previous element of the level's sequence (when `has_prev`).
    pub(crate) prev: u64,
    pub(crate) has_prev: bool,
    /// The previous node was valid (else the next valid node starts an episode).
    pub(crate) prev_valid: bool,
    /// The last valid node (for `collapse`).
    pub(crate) last_node: i64,
    /// The unit of the last event (for `collapse` of the next level).
    pub(crate) last_unit: i64,
    /// The unit active now.
    pub(crate) active: i64,
    /// The first column of the current chunk not written (within a feed).
    filled: usize,
    /// The output row of this level, if it is written.
    row: Option<usize>,
}

impl State {
    fn fresh(row: Option<usize>) -> Self {
        Self {
            prev: 0,
            has_prev: false,
            prev_valid: false,
            last_node: -1,
            last_unit: -1,
            active: -1,
            filled: 0,
            row,
        }
    }
}

/// A fitted model's levels, run over a sequence fed in chunks: the state
/// carries over from one chunk to the next, so any split of a sequence into
/// chunks gives the same units.
#[derive(Clone, Debug)]
pub struct Chain {
    levels: Vec<ChainLevel>,
    state: Vec<State>,
    collapse: bool,
    /// Output rows: `rows[r]` is the level written to row `r`.
    rows: Vec<usize>,
    /// The next step starts an episode (the first step, or after `reset`).
    at_start: bool,
    /// Steps fed so far (for messages).
    fed: usize,
}

impl Chain {
    /// A chain over `pairs[l]` (flattened `(m_l, 2)` tables, strictly
    /// increasing) and `units[l]` (`m_l` units in `[0, 2**32 - 1]`) that
    /// writes the levels `levels` (indices, negative from the end) into an
    /// output of element type `U`. The levels above the highest written one
    /// are not run.
    pub fn new<U: Unit>(
        pairs: &[&[i64]],
        units: &[&[i64]],
        collapse: bool,
        levels: &[i64],
    ) -> Result<Self> {
        if pairs.len() != units.len() {
            return Err(core_err!(
                Sequence,
                "pairs has {} levels but units has {}",
                pairs.len(),
                units.len()
            ));
        }
        let n_levels = pairs.len();
        let mut rows = alloc::vec_with_capacity(levels.len(), "the output levels")?;
        for (r, &l) in levels.iter().enumerate() {
            let li = if l < 0 { l + n_levels as i64 } else { l };
            if li < 0 || li >= n_levels as i64 {
                return Err(core_err!(
                    InvalidParameter,
                    "levels[{r}] is {l}, the model has {n_levels} levels"
                ));
            }
            rows.push(li as usize);
        }
        let top = rows.iter().map(|&l| l + 1).max().unwrap_or(0);
        let mut chain_levels = alloc::vec_with_capacity(top, "the levels")?;
        for li in 0..top {
            let index = PairIndex::new(pairs[li]).map_err(|e| match e {
                crate::CoreError::Sequence(m) => {
                    crate::CoreError::Sequence(format!("level {li}: {m}"))
                }
                other => other,
            })?;
            let u = units[li];
            if u.len() != index.len() {
                return Err(core_err!(
                    Sequence,
                    "level {li}: units has {} entries, pairs has {} rows",
                    u.len(),
                    index.len()
                ));
            }
            let written = rows.contains(&li);
            let mut own = alloc::vec_with_capacity(u.len(), "the units")?;
            for (i, &v) in u.iter().enumerate() {
                if !(0..=i64::from(u32::MAX)).contains(&v) {
                    return Err(core_err!(
                        Sequence,
                        "level {li}: units must be integers in [0, 2**32 - 1]; unit {i} is {v}"
                    ));
                }
                if written && v > U::MAX {
                    return Err(core_err!(
                        InvalidParameter,
                        "dtype {} cannot hold unit {v} (node {i} of level {li})",
                        U::NAME
                    ));
                }
                own.push(v as u32);
            }
            chain_levels.push(ChainLevel { index, units: own });
        }
        let mut state = alloc::vec_with_capacity(top, "the level states")?;
        for li in 0..top {
            state.push(State::fresh(rows.iter().position(|&l| l == li)));
        }
        Ok(Self {
            levels: chain_levels,
            state,
            collapse,
            rows,
            at_start: true,
            fed: 0,
        })
    }

    /// An output buffer for `n` steps: `rows x n` elements, all -1.
    pub fn output<U: Unit>(&self, n: usize) -> Result<Vec<U>> {
        let len = alloc::checked_len(self.rows.len(), n, "the units", std::mem::size_of::<U>())?;
        alloc::vec_filled(len, U::from_unit(-1), "the units")
    }

    /// The number of output rows.
    pub fn n_rows(&self) -> usize {
        self.rows.len()
    }

    /// The number of levels run (up to the highest written one).
    pub fn n_levels(&self) -> usize {
        self.levels.len()
    }

    /// The next step starts an episode: an episode boundary.
    pub fn reset(&mut self) {
        self.at_start = true;
    }

    /// Feed the next `seq.len()` steps (with their episode starts; the first
    /// step fed and the first after [`Chain::reset`] always start one),
    /// writing their units into the columns `col..col + seq.len()` of the
    /// output rows, each `stride` elements long, of `out` (row-major).
    pub fn feed<T: Symbol, U: Unit>(
        &mut self,
        seq: &[T],
        starts: Option<&[bool]>,
        out: &mut [U],
        stride: usize,
        col: usize,
    ) -> Result<()> {
        let len = seq.len();
        if starts.is_some_and(|s| s.len() != len)
            || col.checked_add(len).is_none_or(|end| end > stride)
            || out.len() != self.rows.len() * stride
        {
            return Err(core_err!(
                Internal,
                "chain fed {len} steps ({} starts) at column {col} of rows of {stride} in {}",
                starts.map_or(0, |s| s.len()),
                out.len()
            ));
        }
        let collapse = self.collapse;
        let levels = &self.levels[..];
        let state = &mut self.state[..];
        for s in state.iter_mut() {
            s.filled = 0;
        }
        for (i, &x) in seq.iter().enumerate() {
            let mut x = symbol(x, self.fed + i)?;
            let mut new_episode = self.at_start || starts.is_some_and(|s| s[i]);
            self.at_start = false;
            if new_episode {
                for s in state.iter_mut() {
                    if let Some(r) = s.row {
                        let base = r * stride + col;
                        advance(s, &mut out[base..base + len], i);
                        s.active = -1;
                    }
                }
            }
            for (level, s) in levels.iter().zip(state.iter_mut()) {
                let node = if s.has_prev && !new_episode {
                    level.index.get(s.prev, x)
                } else {
                    -1
                };
                s.prev = x;
                s.has_prev = true;
                if node < 0 {
                    s.prev_valid = false;
                    break;
                }
                let starts_stream = !s.prev_valid;
                s.prev_valid = true;
                if collapse && !starts_stream && node == s.last_node {
                    break;
                }
                s.last_node = node;
                let unit = i64::from(level.units[node as usize]);
                if let Some(r) = s.row {
                    let base = r * stride + col;
                    let row = &mut out[base..base + len];
                    advance(s, row, i);
                    row[i] = U::from_unit(unit);
                    s.active = unit;
                    s.filled = i + 1;
                }
                if collapse && !starts_stream && unit == s.last_unit {
                    break;
                }
                s.last_unit = unit;
                x = unit as u64;
                new_episode = starts_stream;
            }
        }
        self.fed += len;
        for s in state.iter_mut() {
            if let Some(r) = s.row {
                let base = r * stride + col;
                advance(s, &mut out[base..base + len], len);
            }
        }
        // a level asked for twice is written once and copied
        for r in 0..self.rows.len() {
            let first = state[self.rows[r]].row.unwrap_or(r);
            if first != r {
                out.copy_within(
                    first * stride + col..first * stride + col + len,
                    r * stride + col,
                );
            }
        }
        Ok(())
    }

    /// The state of every level run, bottom first, and whether the next step
    /// starts an episode.
    pub(crate) fn state(&self) -> (&[State], bool) {
        (&self.state, self.at_start)
    }

    /// Restore a state from [`Chain::state`] after checking it fits this
    /// chain's levels (`what` names it in messages).
    pub(crate) fn set_state(&mut self, levels: &[State], at_start: bool, what: &str) -> Result<()> {
        if levels.len() != self.levels.len() {
            return Err(core_err!(
                InvalidParameter,
                "{what} has {} levels, the tracker has {}",
                levels.len(),
                self.levels.len()
            ));
        }
        for (li, (s, level)) in levels.iter().zip(&self.levels).enumerate() {
            let max_unit = level.units.iter().copied().max().map_or(-1, i64::from);
            let bad = if s.prev > u64::from(u32::MAX) {
                Some(("previous symbol", s.prev as i64))
            } else if !(-1..level.units.len() as i64).contains(&s.last_node) {
                Some(("last node", s.last_node))
            } else if !(-1..=i64::from(u32::MAX)).contains(&s.last_unit) {
                Some(("last unit", s.last_unit))
            } else if !(-1..=max_unit).contains(&s.active) {
                Some(("active unit", s.active))
            } else {
                None
            };
            if let Some((field, v)) = bad {
                return Err(core_err!(
                    InvalidParameter,
                    "{what}: level {li}'s {field} is {v}, out of range for the model"
                ));
            }
        }
        for (mine, s) in self.state.iter_mut().zip(levels) {
            *mine = State {
                filled: 0,
                row: mine.row,
                ..*s
            };
        }
        self.at_start = at_start;
        Ok(())
    }
}

/// Write the active unit into the chunk's row from `s.filled` up to `t`.
#[inline(always)]
fn advance<U: Unit>(s: &mut State, row: &mut [U], t: usize) {
    if s.filled < t {
        if s.active >= 0 {
            row[s.filled..t].fill(U::from_unit(s.active));
        }
        s.filled = t;
    }
}

/// The whole chain in one call (tests, benchmarks): `(rows, n)` row-major.
pub fn transform_levels<T: Symbol, U: Unit>(
    seq: &[T],
    starts: Option<&[bool]>,
    pairs: &[&[i64]],
    units: &[&[i64]],
    collapse: bool,
    levels: &[i64],
) -> Result<Vec<U>> {
    if starts.is_some_and(|s| s.len() != seq.len()) {
        return Err(core_err!(
            Sequence,
            "starts has {} elements, the sequence has {}",
            starts.map_or(0, |s| s.len()),
            seq.len()
        ));
    }
    let mut chain = Chain::new::<U>(pairs, units, collapse, levels)?;
    let mut out = chain.output::<U>(seq.len())?;
    chain.feed(seq, starts, &mut out, seq.len(), 0)?;
    Ok(out)
}

#[cfg(test)]
mod tests;
