//! The context layer's hidden chain: the expected counts of one EM step
//! (forward-backward) and forward filtering (for `transform`) of a Markov
//! chain over `k` hidden contexts, each with its own Markov chain over a
//! level's `v` units.
//!
//! An *event* is a change of the level's unit: `previous[t] -> units[t]`
//! (`previous[t] == v` for the first event of an episode). Its likelihood
//! under context `j` is `emission[(j * (v + 1) + previous[t]) * v + units[t]]`
//! (`emission` is `k x (v + 1) x v`, row-major), read from the table at each
//! event, so no `n x k` likelihood array is ever made. `transmat` is `k x k`.
//! `starts[t]` marks the first event of an episode: the chain restarts there
//! from `start`, and no transition is counted into it. Any length works in
//! `f64`: the filter normalises its messages at every event; the E-step
//! rescales them by exact powers of two when they leave a wide range, and
//! divides by nothing inside its loops.

use crate::{alloc, core_err, Result};

/// `$f::<K>(args)` with `K` the number of contexts `$k` when it is 1 to 8
/// (loops over contexts with constant bounds), else `$f::<0>(args)`.
macro_rules! with_width {
    ($k:expr, $f:ident($($arg:expr),*)) => {
        match $k {
            1 => $f::<1>($($arg),*),
            2 => $f::<2>($($arg),*),
            3 => $f::<3>($($arg),*),
            4 => $f::<4>($($arg),*),
            5 => $f::<5>($($arg),*),
            6 => $f::<6>($($arg),*),
            7 => $f::<7>($($arg),*),
            8 => $f::<8>($($arg),*),
            _ => $f::<0>($($arg),*),
        }
    };
}
pub(crate) use with_width;

/// The events: `previous -> units` at each, and the episode starts.
#[derive(Clone, Copy)]
pub struct Events<'a> {
    pub previous: &'a [i64],
    pub units: &'a [i64],
    pub starts: &'a [bool],
}

/// The context chain's parameters.
#[derive(Clone, Copy)]
pub struct Chain<'a> {
    /// `k x (v + 1) x v`: `P(unit | previous, context)`.
    pub emission: &'a [f64],
    /// `v`: the level's units.
    pub n_units: usize,
    /// `k x k`.
    pub transmat: &'a [f64],
    /// `k`.
    pub start: &'a [f64],
}

/// The events and the chain, checked once: every index read in the loops
/// is in range.
struct Problem<'a> {
    cells: Vec<usize>,
    starts: &'a [bool],
    chain: Chain<'a>,
    k: usize,
    /// The stride between two contexts' tables: `(v + 1) * v`.
    table: usize,
}

impl<'a> Problem<'a> {
    fn new(events: Events<'a>, chain: Chain<'a>) -> Result<Self> {
        let (k, table) = chain.shape()?;
        let v = chain.n_units;
        let n = events.starts.len();
        if events.previous.len() != n || events.units.len() != n {
            return Err(core_err!(
                InvalidParameter,
                "previous, units and starts must have one value per event, got {} / {} / {n}",
                events.previous.len(),
                events.units.len()
            ));
        }
        let mut cells = alloc::vec_with_capacity(n, "the event cells")?;
        for (t, (&a, &b)) in events.previous.iter().zip(events.units).enumerate() {
            if !(0..=v as i64).contains(&a) || !(0..v as i64).contains(&b) {
                return Err(core_err!(
                    InvalidParameter,
                    "event {t} is {a} -> {b}: previous must be in [0, {v}] and units in \
                     [0, {v}) for {v} units"
                ));
            }
            cells.push(a as usize * v + b as usize);
        }
        Ok(Problem {
            cells,
            starts: events.starts,
            chain,
            k,
            table,
        })
    }

    fn n(&self) -> usize {
        self.starts.len()
    }

    /// The number of contexts: `K` when the caller fixed it at compile time
    /// (the loops over contexts then have constant bounds and unroll, with
    /// the same operations in the same order), else the chain's.
    #[inline(always)]
    fn width<const K: usize>(&self) -> usize {
        if K == 0 {
            self.k
        } else {
            K
        }
    }

    /// `P(event t | context j)`.
    #[inline]
    fn lik(&self, t: usize, j: usize) -> f64 {
        self.chain.emission[j * self.table + self.cells[t]]
    }

    /// `alpha_t` (unnormalised) into `out` from the normalised `prev`
    /// ([`step_of`]; an episode start ignores `prev`).
    #[inline(always)]
    fn step<const K: usize>(&self, t: usize, prev: Option<&[f64]>, out: &mut [f64]) {
        let prev = prev.filter(|_| !self.starts[t]);
        step_of::<K>(
            &self.chain,
            self.width::<K>(),
            self.table,
            self.cells[t],
            prev,
            out,
        );
    }

    /// The forward pass of the E-step: each event's messages are
    /// `P(events up to t, context at t)` times a power of two. No division
    /// on the chain from one event to the next (a normalisation costs as much
    /// as the rest of the step): the messages are rescaled only when their
    /// sum leaves `[LOW, HIGH]`, by an exact power of two ([`rescale`]), so
    /// the scale of every event is known without rounding. An episode start
    /// carries the previous sum on (the likelihood of the episodes before):
    /// one scale runs through all the events.
    fn forward<const K: usize>(&self) -> Result<Forward> {
        let (n, k) = (self.n(), self.width::<K>());
        let mut alpha = alloc::vec_filled(n * k, 0.0f64, "the forward messages")?;
        let mut lifts = Vec::new();
        let mut exponent: i64 = 0;
        for t in 0..n {
            let (done, rest) = alpha.split_at_mut(t * k);
            let cur = &mut rest[..k];
            if t > 0 && !self.starts[t] {
                self.step::<K>(t, Some(&done[(t - 1) * k..]), cur);
            } else {
                self.step::<K>(t, None, cur);
                if t > 0 {
                    let carried: f64 = done[(t - 1) * k..].iter().sum();
                    cur.iter_mut().for_each(|x| *x *= carried);
                }
            }
            let c: f64 = cur.iter().sum();
            if !(c > 0.0 && c.is_finite()) {
                return Err(impossible(t, c));
            }
            if !(LOW..=HIGH).contains(&c) {
                let added = rescale(cur, c);
                exponent += added;
                alloc::try_push(&mut lifts, (t, added), "the rescaled events")?;
            }
        }
        let total = if n == 0 {
            1.0
        } else {
            alpha[(n - 1) * k..].iter().sum()
        };
        Ok(Forward {
            alpha,
            lifts,
            exponent,
            total,
        })
    }
}

/// The forward messages of all events (`n x k`), the events at which they
/// were rescaled and by which binary exponent, the exponent added in all,
/// and the last event's sum (`P(all events)` times `2^exponent`).
struct Forward {
    alpha: Vec<f64>,
    lifts: Vec<(usize, i64)>,
    exponent: i64,
    total: f64,
}

impl Forward {
    fn log_likelihood(&self) -> f64 {
        self.total.ln() - self.exponent as f64 * std::f64::consts::LN_2
    }
}

/// Messages are rescaled ([`rescale`]) when their sum leaves `[LOW, HIGH]`:
/// far from the subnormal range even for a context `2^-900` times less
/// probable than the others.
const LOW: f64 = 1.0 / (1u128 << 100) as f64;
const HIGH: f64 = (1u128 << 100) as f64;

/// Multiply `a` (summing to `c`, positive and finite) by `2^100` or
/// `2^-100` until its sum is in `[LOW, HIGH]`; returns the binary exponent
/// added. Exact (a power of two), at most 11 rounds (`2^-1074 <= c <
/// 2^1024`).
fn rescale(a: &mut [f64], mut c: f64) -> i64 {
    let mut added = 0;
    while c < LOW {
        a.iter_mut().for_each(|x| *x *= HIGH);
        c *= HIGH;
        added += 100;
    }
    while c > HIGH {
        a.iter_mut().for_each(|x| *x *= LOW);
        c *= LOW;
        added -= 100;
    }
    added
}

/// `2^e` (0 or infinite out of range).
fn pow2(e: i64) -> f64 {
    2.0f64.powi(e.clamp(-2000, 2000) as i32)
}

/// The error for event `t`, impossible under every context (its messages
/// sum to `c`).
fn impossible(t: usize, c: f64) -> crate::CoreError {
    core_err!(
        InvalidParameter,
        "event {t} has likelihood {c} under every context: the emission \
         probabilities must be positive and finite"
    )
}

/// What one E-step gives, summed over the events under the posterior of
/// their contexts: the expected emission counts (`k x (v + 1) x v`, in the
/// layout of `emission`), transitions (`k x k`), first contexts of the
/// episodes (`k`) and events per context (`k`), and the log-likelihood.
pub struct Expected {
    pub emission: Vec<f64>,
    pub transitions: Vec<f64>,
    pub firsts: Vec<f64>,
    pub occupancy: Vec<f64>,
    pub log_likelihood: f64,
}

/// Forward-backward over all events, summed into the counts of an M-step.
pub fn expected_counts(events: Events<'_>, chain: Chain<'_>) -> Result<Expected> {
    let p = Problem::new(events, chain)?;
    with_width!(p.k, expected_counts_of(&p))
}

/// [`expected_counts`] with `K` contexts (`K == p.k`), or any number (`K == 0`).
///
/// Backwards from the last event, in one pass, with no division: `beta` is
/// rescaled as the forward messages are ([`rescale`]), and with `A_t`, `B_t`
/// the exponents of `alpha_t`, `beta_t` and `A` that of the last event, the
/// posterior of event `t` is `alpha_t beta_t 2^(A - A_t - B_t) / total`
/// (`total`: the last event's sum), the transition into it
/// `alpha_{t-1}(i) a_ij lik_t(j) beta_t(j) 2^(A - A_{t-1} - B_t) / total`.
/// The counts are summed from the last event to the first.
fn expected_counts_of<const K: usize>(p: &Problem<'_>) -> Result<Expected> {
    let (n, k, chain) = (p.n(), p.width::<K>(), p.chain);
    let forward = p.forward::<K>()?;
    let alpha = &forward.alpha;
    let mut lifts = forward.lifts.iter().rev().peekable();
    let mut emission = alloc::vec_filled(k * p.table, 0.0f64, "the expected emission counts")?;
    let mut occupancy = vec![0.0f64; k];
    let mut transitions = vec![0.0f64; k * k];
    let mut firsts = vec![0.0f64; k];
    let mut beta = vec![1.0f64; k];
    let mut next = vec![0.0f64; k];
    // 2^(A - A_t - B_t) / total, kept exact to the power of two
    let mut weight = 1.0 / forward.total;
    for t in (0..n).rev() {
        for j in 0..k {
            let g = alpha[t * k + j] * beta[j] * weight;
            emission[j * p.table + p.cells[t]] += g;
            occupancy[j] += g;
            if p.starts[t] || t == 0 {
                firsts[j] += g;
            }
        }
        // A_{t-1} = A_t minus the exponent added at t
        let lifted = match lifts.peek() {
            Some(&&(at, added)) if at == t => {
                lifts.next();
                added
            }
            _ => 0,
        };
        if t == 0 {
            break;
        }
        if p.starts[t] {
            // every context before a start leads into the same restart
            let b: f64 = (0..k).map(|j| chain.start[j] * p.lik(t, j) * beta[j]).sum();
            beta.fill(b);
        } else {
            for (j, x) in next.iter_mut().enumerate() {
                *x = p.lik(t, j) * beta[j];
            }
            let w = if lifted == 0 {
                weight
            } else {
                weight * pow2(lifted)
            };
            for i in 0..k {
                let a = alpha[(t - 1) * k + i] * w;
                let mut b = 0.0;
                for j in 0..k {
                    let x = chain.transmat[i * k + j] * next[j];
                    transitions[i * k + j] += a * x;
                    b += x;
                }
                beta[i] = b;
            }
        }
        let c: f64 = beta.iter().sum();
        let rescaled = if (LOW..=HIGH).contains(&c) || !(c > 0.0 && c.is_finite()) {
            0
        } else {
            rescale(&mut beta, c)
        };
        if lifted != rescaled {
            weight *= pow2(lifted - rescaled);
        }
    }
    Ok(Expected {
        emission,
        transitions,
        firsts,
        occupancy,
        log_likelihood: forward.log_likelihood(),
    })
}

impl Chain<'_> {
    /// The number of contexts `k` and the stride between two contexts'
    /// tables, `(v + 1) * v`, after checking the tables' lengths.
    fn shape(&self) -> Result<(usize, usize)> {
        let k = self.start.len();
        if k == 0 {
            return Err(core_err!(
                InvalidParameter,
                "the chain needs at least 1 context"
            ));
        }
        let v = self.n_units;
        let table = (v + 1) * v;
        if v == 0 || self.emission.len() != k * table {
            return Err(core_err!(
                InvalidParameter,
                "emission must be {k} x {} x {v} ({k} contexts, {v} units), got {} values",
                v + 1,
                self.emission.len()
            ));
        }
        if self.transmat.len() != k * k {
            return Err(core_err!(
                InvalidParameter,
                "transmat must be {k} x {k}, got {} values",
                self.transmat.len()
            ));
        }
        Ok((k, table))
    }
}

/// `alpha` (unnormalised) of an event of table cell `cell` (`previous * v +
/// unit`) into `out` from the normalised posterior `prev` of the event before
/// (None: the first event of an episode, from `start`). `k == K` unless `K`
/// is 0. The one piece of arithmetic of the filter, the E-step's forward pass
/// and the online tracker, so that they agree to the bit.
#[inline(always)]
fn step_of<const K: usize>(
    chain: &Chain<'_>,
    k: usize,
    table: usize,
    cell: usize,
    prev: Option<&[f64]>,
    out: &mut [f64],
) {
    let out = &mut out[..k];
    let lik = |j: usize| chain.emission[j * table + cell];
    match prev {
        Some(p) => {
            let p = &p[..k];
            for (j, o) in out.iter_mut().enumerate() {
                let mut s = 0.0;
                for (i, &pi) in p.iter().enumerate() {
                    s += pi * chain.transmat[i * k + j];
                }
                *o = s * lik(j);
            }
        }
        None => {
            for (j, o) in out.iter_mut().enumerate() {
                *o = chain.start[j] * lik(j);
            }
        }
    }
}

mod filter;
pub use filter::{filter, Filter, Filtered};

#[cfg(test)]
mod tests;
