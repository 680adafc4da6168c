//! Forward filtering of the context chain: the causal posterior of the
//! contexts after each event (for `predict`, `predict_proba` and the online
//! tracker), one piece of arithmetic ([`super::step_of`]) shared with the
//! E-step so that they agree to the bit.

use super::{impossible, step_of, Chain, Events, Problem};
use crate::{alloc, core_err, Result};

/// One event of the forward filter: [`step_of`], normalised in place in
/// `out` (an error naming event `t` when the event is impossible under every
/// context); returns the most probable context (ties: the smallest).
#[inline(always)]
fn filter_step<const K: usize>(
    chain: &Chain<'_>,
    k: usize,
    table: usize,
    cell: usize,
    prev: Option<&[f64]>,
    out: &mut [f64],
    t: usize,
) -> Result<usize> {
    step_of::<K>(chain, k, table, cell, prev, out);
    let out = &mut out[..k];
    let c: f64 = out.iter().sum();
    if !(c > 0.0 && c.is_finite()) {
        return Err(impossible(t, c));
    }
    let inv = 1.0 / c;
    out.iter_mut().for_each(|x| *x *= inv);
    let mut best = 0;
    for j in 1..k {
        if out[j] > out[best] {
            best = j;
        }
    }
    Ok(best)
}

/// The context chain's tables, owned and checked: the filter of the online
/// tracker ([`crate::tracking`]), fed one event at a time.
#[derive(Clone, Debug)]
pub struct Filter {
    emission: Vec<f64>,
    transmat: Vec<f64>,
    start: Vec<f64>,
    n_units: usize,
    k: usize,
    table: usize,
}

impl Filter {
    /// A copy of `chain`'s tables after checking their shapes.
    pub fn new(chain: Chain<'_>) -> Result<Self> {
        let (k, table) = chain.shape()?;
        let copy = |a: &[f64], what: &str| -> Result<Vec<f64>> {
            let mut v = alloc::vec_with_capacity(a.len(), what)?;
            v.extend_from_slice(a);
            Ok(v)
        };
        Ok(Self {
            emission: copy(chain.emission, "the emission table")?,
            transmat: copy(chain.transmat, "the transition table")?,
            start: copy(chain.start, "the start probabilities")?,
            n_units: chain.n_units,
            k,
            table,
        })
    }

    /// The tables, borrowed.
    pub fn chain(&self) -> Chain<'_> {
        Chain {
            emission: &self.emission,
            n_units: self.n_units,
            transmat: &self.transmat,
            start: &self.start,
        }
    }

    /// The number of contexts.
    pub fn n_contexts(&self) -> usize {
        self.k
    }

    /// The level's number of units.
    pub fn n_units(&self) -> usize {
        self.n_units
    }

    /// The event `previous -> unit` (`previous == n_units`: the first of an
    /// episode; `unit < n_units`) after the posterior `prior` (None: the
    /// episode's first event): its posterior into `out` (`k` values) and its
    /// most probable context, exactly as [`filter`] computes them; `K` is `k`
    /// or 0 (any). `t` is the number the message of an impossible event gives it.
    #[inline(always)]
    pub fn event<const K: usize>(
        &self,
        previous: usize,
        unit: usize,
        prior: Option<&[f64]>,
        out: &mut [f64],
        t: usize,
    ) -> Result<usize> {
        let cell = previous * self.n_units + unit;
        debug_assert!(previous <= self.n_units && unit < self.n_units);
        let k = if K == 0 { self.k } else { K };
        filter_step::<K>(&self.chain(), k, self.table, cell, prior, out, t)
    }
}

/// The filter's output: the most probable context of every event given the
/// events up to it (ties: the smallest context), the posterior after the
/// last event (to continue from) and, when asked for, the posterior after
/// every event (`n x k`, row-major; empty otherwise).
pub struct Filtered {
    pub labels: Vec<i64>,
    pub last: Vec<f64>,
    pub posteriors: Vec<f64>,
}

/// Forward filtering; `prior`: the posterior after the event just before
/// these (None: none yet; ignored when the first event starts an episode).
/// With `posteriors`, the posterior `P(context | events up to t)` of every
/// event `t` too (`8 k` bytes an event, allocated up front: a
/// `CapacityError` when they do not fit).
pub fn filter(
    events: Events<'_>,
    chain: Chain<'_>,
    prior: Option<&[f64]>,
    posteriors: bool,
) -> Result<Filtered> {
    let p = Problem::new(events, chain)?;
    let k = p.k;
    if prior.is_some_and(|q| q.len() != k) {
        return Err(core_err!(
            InvalidParameter,
            "prior must hold {k} probabilities"
        ));
    }
    with_width!(k, filter_of(&p, prior, posteriors))
}

/// [`filter`] with `K` contexts (`K == p.k`), or any number (`K == 0`).
pub(super) fn filter_of<const K: usize>(
    p: &Problem<'_>,
    prior: Option<&[f64]>,
    posteriors: bool,
) -> Result<Filtered> {
    let k = p.width::<K>();
    let mut labels = alloc::vec_with_capacity(p.n(), "the filtered contexts")?;
    let mut rows = if posteriors {
        let len = alloc::checked_len(p.n(), k, "the context posteriors", 8)?;
        alloc::vec_with_capacity(len, "the context posteriors")?
    } else {
        Vec::new()
    };
    let mut prev = prior.map_or_else(|| vec![0.0f64; k], <[f64]>::to_vec);
    let mut cur = vec![0.0f64; k];
    for t in 0..p.n() {
        let have_prev = (t > 0 || prior.is_some()) && !p.starts[t];
        let prev_of = if have_prev { Some(&prev[..]) } else { None };
        let best = filter_step::<K>(&p.chain, k, p.table, p.cells[t], prev_of, &mut cur, t)?;
        labels.push(best as i64);
        if posteriors {
            rows.extend_from_slice(&cur[..k]);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    Ok(Filtered {
        labels,
        last: prev,
        posteriors: rows,
    })
}
