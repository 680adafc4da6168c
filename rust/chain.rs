//! The hierarchy's level chain: [`Chain`] runs a fitted model's levels over
//! a sequence (what `HierarchicalTransitionModel.transform` does), and
//! [`next_level`] is the fit-side step from one level's nodes to the next
//! level's sequence (`_node_stream` followed by `_relabel`).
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

use crate::alloc::{self, try_push};
use crate::counting::{symbol, PairIndex, Symbol};
use crate::{core_err, Result};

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

/// numpy's pairwise summation of float64 (`pairwise_sum_DOUBLE`), so that
/// sums agree with `np.add.reduce` bit for bit.
fn pairwise_sum(a: &[f64]) -> f64 {
    let n = a.len();
    if n < 8 {
        let mut res = -0.0;
        for &x in a {
            res += x;
        }
        res
    } else if n <= 128 {
        let mut r = [0.0f64; 8];
        r.copy_from_slice(&a[..8]);
        let mut i = 8;
        while i < n - n % 8 {
            for j in 0..8 {
                r[j] += a[i + j];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        while i < n {
            res += a[i];
            i += 1;
        }
        res
    } else {
        let mut n2 = n / 2;
        n2 -= n2 % 8;
        pairwise_sum(&a[..n2]) + pairwise_sum(&a[n2..])
    }
}

/// One segment of `np.add.reduceat`: the first element plus the pairwise
/// sum of the rest.
fn reduceat_segment(a: &[f64]) -> f64 {
    match a.split_first() {
        Some((&first, rest)) if !rest.is_empty() => first + pairwise_sum(rest),
        Some((&first, _)) => first,
        None => 0.0,
    }
}

/// The next level's sequence, as `_fit_levels` makes it.
#[derive(Clone, Debug, PartialEq)]
pub struct NextLevel {
    pub seq: Vec<i64>,
    pub times: Vec<i64>,
    pub starts: Vec<bool>,
    pub durations: Option<Vec<f64>>,
}

/// `_relabel(_node_stream(nodes, times, starts, collapse, durations), units,
/// collapse)`: `nodes[i]` is the node of element `i + 1` (negative:
/// invalid), `times`, `starts`, `durations` have one entry per element
/// (`len(nodes) + 1`). Durations are summed as `np.add.reduceat` sums them.
pub fn next_level(
    nodes: &[i64],
    times: &[i64],
    starts: &[bool],
    durations: Option<&[f64]>,
    units: &[i64],
    collapse: bool,
) -> Result<NextLevel> {
    let n = nodes.len() + 1;
    if times.len() != n || starts.len() != n || durations.is_some_and(|d| d.len() != n) {
        return Err(core_err!(
            Sequence,
            "times, starts and durations must have len(nodes) + 1 = {n} elements, got {}, {} \
             and {}",
            times.len(),
            starts.len(),
            durations.map_or_else(|| "None".to_string(), |d| d.len().to_string())
        ));
    }
    for (i, &u) in units.iter().enumerate() {
        if !(0..=i64::from(u32::MAX)).contains(&u) {
            return Err(core_err!(
                Sequence,
                "units must be integers in [0, 2**32 - 1]; unit {i} is {u}"
            ));
        }
    }
    let m = units.len();
    let mut out = NextLevel {
        seq: Vec::new(),
        times: Vec::new(),
        starts: Vec::new(),
        durations: durations.map(|_| Vec::new()),
    };
    // The durations of the stream nodes merged into the current output
    // element (summed as reduceat sums them when it closes).
    let mut segment: Vec<f64> = Vec::new();
    // The stream node being built: its first element index and unit.
    let mut node_first: Option<usize> = None;
    let mut node_end = 0usize;
    let (mut prev_valid, mut last_node, mut last_unit) = (false, -1i64, -1i64);
    let what = "the next level's sequence";

    // Close the current stream node [first, end) of `durations` and hand its
    // duration to the current output element.
    let close_node = |first: usize, end: usize, segment: &mut Vec<f64>| -> Result<()> {
        if let Some(d) = durations {
            try_push(segment, reduceat_segment(&d[first..end]), "the durations")?;
        }
        Ok(())
    };
    let close_element = |segment: &mut Vec<f64>, out: &mut NextLevel| -> Result<()> {
        if let Some(d) = out.durations.as_mut() {
            if !segment.is_empty() {
                try_push(d, reduceat_segment(segment), what)?;
            }
        }
        segment.clear();
        Ok(())
    };

    for (i, &v) in nodes.iter().enumerate() {
        if v < 0 {
            prev_valid = false;
            continue;
        }
        if v >= m as i64 {
            return Err(core_err!(
                Sequence,
                "nodes must be below len(units) = {m}; element {i} is {v}"
            ));
        }
        let st = !prev_valid || starts[i + 1];
        prev_valid = true;
        if collapse && !st && v == last_node {
            node_end = i + 2;
            continue;
        }
        last_node = v;
        // a new stream node: the previous one is complete
        if let Some(first) = node_first {
            close_node(first, node_end, &mut segment)?;
        }
        node_first = Some(i + 1);
        node_end = i + 2;
        let unit = units[v as usize];
        if collapse && !st && unit == last_unit {
            continue;
        }
        last_unit = unit;
        close_element(&mut segment, &mut out)?;
        try_push(&mut out.seq, unit, what)?;
        try_push(&mut out.times, times[i + 1], what)?;
        try_push(&mut out.starts, st, what)?;
    }
    if let Some(first) = node_first {
        close_node(first, node_end, &mut segment)?;
    }
    close_element(&mut segment, &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::counting::transitions;
    use crate::rng::Xoshiro256StarStar;

    /// The Python transform, written out level by level with whole arrays.
    fn reference(
        seq: &[u32],
        starts: &[bool],
        pairs: &[Vec<i64>],
        units: &[Vec<i64>],
        collapse: bool,
    ) -> Vec<Vec<i64>> {
        let n = seq.len();
        let mut out = vec![vec![-1i64; n]; pairs.len()];
        let mut starts = starts.to_vec();
        if n > 0 {
            starts[0] = true;
        }
        let ep: Vec<usize> = (0..n).filter(|&t| starts[t]).collect();
        let mut s: Vec<i64> = seq.iter().map(|&x| i64::from(x)).collect();
        let mut times: Vec<i64> = (0..n as i64).collect();
        for (li, (p, u)) in pairs.iter().zip(units).enumerate() {
            if s.len() < 2 {
                break;
            }
            let nodes = crate::counting::lookup_transitions(&s, p, Some(&starts)).unwrap();
            // node stream
            let (mut ids, mut t, mut st) = (vec![], vec![], vec![]);
            let mut prev_valid = false;
            for (i, &v) in nodes.iter().enumerate() {
                if v >= 0 {
                    let this_st = !prev_valid || starts[i + 1];
                    if !(collapse && !this_st && ids.last() == Some(&v)) {
                        ids.push(v);
                        t.push(times[i + 1]);
                        st.push(this_st);
                    }
                }
                prev_valid = v >= 0;
            }
            // forward fill
            let mut k = 0;
            let mut e = 0;
            let mut active = -1;
            for (step, slot) in out[li].iter_mut().enumerate() {
                if e < ep.len() && ep[e] == step {
                    active = -1;
                    e += 1;
                }
                if k < t.len() && t[k] as usize == step {
                    active = u[ids[k] as usize];
                    k += 1;
                }
                *slot = active;
            }
            // relabel
            let (mut ns, mut nt, mut nst) = (vec![], vec![], vec![]);
            for j in 0..ids.len() {
                let lab = u[ids[j] as usize];
                if !(collapse && !st[j] && ns.last() == Some(&lab)) {
                    ns.push(lab);
                    nt.push(t[j]);
                    nst.push(st[j]);
                }
            }
            s = ns;
            times = nt;
            starts = nst;
        }
        out
    }

    /// A fitted-looking model: each level's pairs from the data, random units.
    fn model(
        rng: &mut Xoshiro256StarStar,
        seq: &[u32],
        n_levels: usize,
        k: u32,
    ) -> (Vec<Vec<i64>>, Vec<Vec<i64>>) {
        let mut pairs = vec![];
        let mut units = vec![];
        let mut s: Vec<u32> = seq.to_vec();
        for _ in 0..n_levels {
            let t = transitions(&s, None).unwrap();
            // drop some rows so that unseen transitions occur
            let rows: Vec<i64> = t
                .pairs
                .chunks_exact(2)
                .filter(|_| rng.bounded(5) > 0)
                .flatten()
                .copied()
                .collect();
            let m = rows.len() / 2;
            let u: Vec<i64> = (0..m).map(|_| i64::from(rng.bounded(k))).collect();
            s = t
                .nodes
                .iter()
                .map(|&v| if v >= 0 { (v as u32) % k } else { 0 })
                .collect();
            pairs.push(rows);
            units.push(u);
        }
        (pairs, units)
    }

    #[test]
    fn chain_equals_the_reference() {
        let mut rng = Xoshiro256StarStar::seed_from_u64(7);
        for trial in 0..300 {
            let n = rng.bounded(400) as usize;
            let alphabet = 1 + rng.bounded(6);
            let seq: Vec<u32> = (0..n).map(|_| rng.bounded(alphabet)).collect();
            let starts: Vec<bool> = (0..n).map(|_| rng.bounded(20) == 0).collect();
            let n_levels = 1 + rng.bounded(5) as usize;
            let k = 1 + rng.bounded(4);
            let (pairs, units) = model(&mut rng, &seq, n_levels, k);
            let collapse = trial % 2 == 0;
            let want = reference(&seq, &starts, &pairs, &units, collapse);
            let p: Vec<&[i64]> = pairs.iter().map(|v| &v[..]).collect();
            let u: Vec<&[i64]> = units.iter().map(|v| &v[..]).collect();
            let levels: Vec<i64> = (0..n_levels as i64).collect();
            let got: Vec<i64> =
                transform_levels(&seq, Some(&starts), &p, &u, collapse, &levels).unwrap();
            let flat: Vec<i64> = want.concat();
            assert_eq!(got, flat, "trial {trial}");
            // chunked feeding gives the same
            let mut chain = Chain::new::<i8>(&p, &u, collapse, &[-1, 0, -1]).unwrap();
            let mut out = chain.output::<i8>(n).unwrap();
            let mut a = 0;
            while a < n {
                let b = (a + 1 + rng.bounded(50) as usize).min(n);
                chain
                    .feed(&seq[a..b], Some(&starts[a..b]), &mut out, n, a)
                    .unwrap();
                a = b;
            }
            let top = &want[n_levels - 1];
            let expect: Vec<i8> = [&top[..], &want[0][..], &top[..]]
                .concat()
                .iter()
                .map(|&v| v as i8)
                .collect();
            assert_eq!(out, expect, "trial {trial} chunked");
        }
    }

    #[test]
    fn chain_rejects_bad_models() {
        let p: Vec<&[i64]> = vec![&[0, 1, 1, 0]];
        let err = Chain::new::<i8>(&p, &[&[0]], true, &[0]).unwrap_err();
        assert!(err.to_string().contains("units has 1 entries"), "{err}");
        let err = Chain::new::<i8>(&p, &[&[0, 300]], true, &[0]).unwrap_err();
        assert!(
            err.to_string().contains("dtype int8 cannot hold unit 300"),
            "{err}"
        );
        assert!(Chain::new::<i8>(&p, &[&[0, 300]], true, &[]).is_ok());
        let err = Chain::new::<i8>(&p, &[&[0, -1]], true, &[0]).unwrap_err();
        assert!(err.to_string().contains("unit 1 is -1"), "{err}");
        let err = Chain::new::<i8>(&p, &[&[0, 1]], true, &[1]).unwrap_err();
        assert!(err.to_string().contains("levels[0] is 1"), "{err}");
        let bad: Vec<&[i64]> = vec![&[1, 0, 0, 1]];
        let err = Chain::new::<i8>(&bad, &[&[0, 1]], true, &[0]).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("level 0: pairs must be strictly"),
            "{err}"
        );
    }

    /// `_relabel(_node_stream(...))` written out with whole arrays.
    fn next_level_reference(
        nodes: &[i64],
        times: &[i64],
        starts: &[bool],
        dur: &[f64],
        units: &[i64],
        collapse: bool,
    ) -> NextLevel {
        let valid: Vec<usize> = (0..nodes.len()).filter(|&i| nodes[i] >= 0).collect();
        let ids: Vec<i64> = valid.iter().map(|&i| nodes[i]).collect();
        let t: Vec<i64> = valid.iter().map(|&i| times[i + 1]).collect();
        let mut st: Vec<bool> = valid
            .iter()
            .map(|&i| i == 0 || nodes[i - 1] < 0 || starts[i + 1])
            .collect();
        if let Some(s) = st.first_mut() {
            *s = true;
        }
        let d: Vec<f64> = valid.iter().map(|&i| dur[i + 1]).collect();
        let runs = |vals: &[i64], st: &[bool]| -> Vec<usize> {
            (0..vals.len())
                .filter(|&j| j == 0 || st[j] || vals[j] != vals[j - 1])
                .collect()
        };
        let reduce = |d: &[f64], first: &[usize]| -> Vec<f64> {
            (0..first.len())
                .map(|j| {
                    let end = first.get(j + 1).copied().unwrap_or(d.len());
                    reduceat_segment(&d[first[j]..end])
                })
                .collect()
        };
        let (ids, t, st, d) = if collapse && !ids.is_empty() {
            let f = runs(&ids, &st);
            (
                f.iter().map(|&j| ids[j]).collect::<Vec<_>>(),
                f.iter().map(|&j| t[j]).collect::<Vec<_>>(),
                f.iter().map(|&j| st[j]).collect::<Vec<_>>(),
                reduce(&d, &f),
            )
        } else {
            (ids, t, st, d)
        };
        let seq: Vec<i64> = ids.iter().map(|&v| units[v as usize]).collect();
        if collapse && !seq.is_empty() {
            let f = runs(&seq, &st);
            NextLevel {
                seq: f.iter().map(|&j| seq[j]).collect(),
                times: f.iter().map(|&j| t[j]).collect(),
                starts: f.iter().map(|&j| st[j]).collect(),
                durations: Some(reduce(&d, &f)),
            }
        } else {
            NextLevel {
                seq,
                times: t,
                starts: st,
                durations: Some(d),
            }
        }
    }

    #[test]
    fn next_level_equals_the_reference() {
        let mut rng = Xoshiro256StarStar::seed_from_u64(3);
        for trial in 0..500 {
            let n = 1 + rng.bounded(300) as usize;
            let m = 1 + rng.bounded(5) as usize;
            let nodes: Vec<i64> = (0..n - 1)
                .map(|_| i64::from(rng.bounded(m as u32 + 2)) - 1)
                .map(|v| v.min(m as i64 - 1))
                .collect();
            let times: Vec<i64> = (0..n as i64).map(|t| 3 * t + 1).collect();
            let starts: Vec<bool> = (0..n).map(|_| rng.bounded(15) == 0).collect();
            let dur: Vec<f64> = (0..n)
                .map(|_| (rng.next_u64() >> 11) as f64 / (1u64 << (rng.bounded(50) + 3)) as f64)
                .collect();
            let units: Vec<i64> = (0..m).map(|_| i64::from(rng.bounded(3))).collect();
            let collapse = trial % 3 != 0;
            let got = next_level(&nodes, &times, &starts, Some(&dur), &units, collapse).unwrap();
            let want = next_level_reference(&nodes, &times, &starts, &dur, &units, collapse);
            assert_eq!(got, want, "trial {trial}");
            let plain = next_level(&nodes, &times, &starts, None, &units, collapse).unwrap();
            assert_eq!(plain.seq, want.seq);
            assert_eq!(plain.durations, None);
        }
    }

    #[test]
    fn next_level_rejects_bad_input() {
        let err = next_level(&[0, 2], &[0, 1, 2], &[true; 3], None, &[0, 1], true).unwrap_err();
        assert!(err.to_string().contains("element 1 is 2"), "{err}");
        let err = next_level(&[0], &[0, 1, 2], &[true; 3], None, &[0], true).unwrap_err();
        assert!(err.to_string().contains("len(nodes) + 1 = 2"), "{err}");
        let empty = next_level(&[], &[5], &[true], Some(&[1.0]), &[], true).unwrap();
        assert!(empty.seq.is_empty() && empty.durations == Some(vec![]));
    }

    #[test]
    fn pairwise_sum_matches_numpy_blocks() {
        // Integers are summed exactly in any order; check the block structure
        // against a plain sum on values that are exact.
        for n in [0usize, 1, 7, 8, 9, 127, 128, 129, 1000] {
            let a: Vec<f64> = (0..n).map(|i| (i % 13) as f64).collect();
            assert_eq!(pairwise_sum(&a), a.iter().sum::<f64>());
        }
        assert!(pairwise_sum(&[-0.0]).is_sign_negative());
    }
}
