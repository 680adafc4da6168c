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
use state::{fnv1a_words, FNV_BASIS};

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

mod state;
pub use state::STATE_VERSION;

#[cfg(test)]
mod tests;
