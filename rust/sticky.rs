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
//! from `start`, and no transition is counted into it. Messages are rescaled
//! at every event, so any length works in `f64`.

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
        let k = chain.start.len();
        if k == 0 {
            return Err(core_err!(
                InvalidParameter,
                "the chain needs at least 1 context"
            ));
        }
        let v = chain.n_units;
        let table = (v + 1) * v;
        if v == 0 || chain.emission.len() != k * table {
            return Err(core_err!(
                InvalidParameter,
                "emission must be {k} x {} x {v} ({k} contexts, {v} units), got {} values",
                v + 1,
                chain.emission.len()
            ));
        }
        if chain.transmat.len() != k * k {
            return Err(core_err!(
                InvalidParameter,
                "transmat must be {k} x {k}, got {} values",
                chain.transmat.len()
            ));
        }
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

    /// `alpha_t` (unnormalised) into `out` from the normalised `prev`.
    #[inline(always)]
    fn step<const K: usize>(&self, t: usize, prev: Option<&[f64]>, out: &mut [f64]) {
        let k = self.width::<K>();
        let out = &mut out[..k];
        match prev {
            Some(p) if !self.starts[t] => {
                let p = &p[..k];
                for (j, o) in out.iter_mut().enumerate() {
                    let mut s = 0.0;
                    for (i, &pi) in p.iter().enumerate() {
                        s += pi * self.chain.transmat[i * k + j];
                    }
                    *o = s * self.lik(t, j);
                }
            }
            _ => {
                for (j, o) in out.iter_mut().enumerate() {
                    *o = self.chain.start[j] * self.lik(t, j);
                }
            }
        }
    }

    /// Normalise `a` in place and return its sum and the sum's inverse (by
    /// which it was multiplied), or an error when the event is impossible
    /// under every context.
    fn normalise(t: usize, a: &mut [f64]) -> Result<(f64, f64)> {
        let c: f64 = a.iter().sum();
        if !(c > 0.0 && c.is_finite()) {
            return Err(core_err!(
                InvalidParameter,
                "event {t} has likelihood {c} under every context: the emission \
                 probabilities must be positive and finite"
            ));
        }
        let inv = 1.0 / c;
        a.iter_mut().for_each(|x| *x *= inv);
        Ok((c, inv))
    }

    /// The normalised forward messages (`n x k`), the inverse of each
    /// event's scale and the log-likelihood (the sum of the scales'
    /// logarithms, [`LogSum`]).
    fn forward<const K: usize>(&self) -> Result<(Vec<f64>, Vec<f64>, f64)> {
        let (n, k) = (self.n(), self.width::<K>());
        let mut alpha = alloc::vec_filled(n * k, 0.0f64, "the forward messages")?;
        let mut inv_scale = alloc::vec_filled(n, 0.0f64, "the message scales")?;
        let mut log_likelihood = LogSum::default();
        for t in 0..n {
            let (done, rest) = alpha.split_at_mut(t * k);
            let prev = if t == 0 {
                None
            } else {
                Some(&done[(t - 1) * k..])
            };
            let cur = &mut rest[..k];
            self.step::<K>(t, prev, cur);
            let (c, inv) = Self::normalise(t, cur)?;
            inv_scale[t] = inv;
            log_likelihood.add(c);
        }
        Ok((alpha, inv_scale, log_likelihood.value()))
    }
}

/// The sum of the logarithms of positive finite factors, kept as a running
/// product whose binary exponent is moved out at each factor: a logarithm
/// per event would cost as much as the rest of the forward step.
struct LogSum {
    /// The product's mantissa, in `[1, 2)`.
    mantissa: f64,
    /// The product's binary exponent.
    exponent: i64,
    /// The logarithms of the factors that would leave the normal range.
    rest: f64,
}

impl Default for LogSum {
    fn default() -> Self {
        LogSum {
            mantissa: 1.0,
            exponent: 0,
            rest: 0.0,
        }
    }
}

impl LogSum {
    const EXPONENT_BITS: u64 = 0x7ff << 52;
    const ONE: u64 = 1023 << 52;

    fn add(&mut self, factor: f64) {
        let product = self.mantissa * factor;
        if product.is_normal() {
            let bits = product.to_bits();
            self.exponent += ((bits & Self::EXPONENT_BITS) >> 52) as i64 - 1023;
            self.mantissa = f64::from_bits((bits & !Self::EXPONENT_BITS) | Self::ONE);
        } else {
            self.rest += factor.ln();
        }
    }

    fn value(&self) -> f64 {
        self.mantissa.ln() + self.exponent as f64 * std::f64::consts::LN_2 + self.rest
    }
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
fn expected_counts_of<const K: usize>(p: &Problem<'_>) -> Result<Expected> {
    let (n, k, chain) = (p.n(), p.width::<K>(), p.chain);
    // the forward messages become the posteriors in place, from the end
    let (mut post, inv_scale, log_likelihood) = p.forward::<K>()?;
    let mut transitions = vec![0.0f64; k * k];
    let mut firsts = vec![0.0f64; k];
    let mut beta = vec![1.0f64; k];
    let mut next = vec![0.0f64; k];
    for t in (0..n).rev() {
        // alpha_t is read for the last time here (xi at t + 1 is done)
        for j in 0..k {
            post[t * k + j] *= beta[j];
        }
        if p.starts[t] || t == 0 {
            firsts
                .iter_mut()
                .zip(&post[t * k..(t + 1) * k])
                .for_each(|(f, g)| *f += g);
            beta.fill(1.0);
            continue;
        }
        // xi(i, j) = alpha_{t-1}(i) a_ij lik_t(j) beta_t(j) / c_t
        for (j, x) in next.iter_mut().enumerate() {
            *x = p.lik(t, j) * beta[j] * inv_scale[t];
        }
        for i in 0..k {
            let a = post[(t - 1) * k + i];
            let mut b = 0.0;
            for j in 0..k {
                let w = chain.transmat[i * k + j] * next[j];
                transitions[i * k + j] += a * w;
                b += w;
            }
            beta[i] = b;
        }
    }
    // summed in event order
    let mut emission = alloc::vec_filled(k * p.table, 0.0f64, "the expected emission counts")?;
    let mut occupancy = vec![0.0f64; k];
    for t in 0..n {
        for j in 0..k {
            let g = post[t * k + j];
            emission[j * p.table + p.cells[t]] += g;
            occupancy[j] += g;
        }
    }
    Ok(Expected {
        emission,
        transitions,
        firsts,
        occupancy,
        log_likelihood,
    })
}

/// The filter's output: the most probable context of every event given the
/// events up to it (ties: the smallest context) and the posterior after the
/// last event (to continue from).
pub struct Filtered {
    pub labels: Vec<i64>,
    pub last: Vec<f64>,
}

/// Forward filtering; `prior`: the posterior after the event just before
/// these (None: none yet; ignored when the first event starts an episode).
pub fn filter(events: Events<'_>, chain: Chain<'_>, prior: Option<&[f64]>) -> Result<Filtered> {
    let p = Problem::new(events, chain)?;
    let k = p.k;
    if prior.is_some_and(|q| q.len() != k) {
        return Err(core_err!(
            InvalidParameter,
            "prior must hold {k} probabilities"
        ));
    }
    with_width!(k, filter_of(&p, prior))
}

/// [`filter`] with `K` contexts (`K == p.k`), or any number (`K == 0`).
fn filter_of<const K: usize>(p: &Problem<'_>, prior: Option<&[f64]>) -> Result<Filtered> {
    let k = p.width::<K>();
    let mut labels = alloc::vec_with_capacity(p.n(), "the filtered contexts")?;
    let mut prev = prior.map_or_else(|| vec![0.0f64; k], <[f64]>::to_vec);
    let mut cur = vec![0.0f64; k];
    for t in 0..p.n() {
        let have_prev = t > 0 || prior.is_some();
        p.step::<K>(t, if have_prev { Some(&prev) } else { None }, &mut cur);
        Problem::normalise(t, &mut cur)?;
        let mut best = 0;
        for j in 1..k {
            if cur[j] > cur[best] {
                best = j;
            }
        }
        labels.push(best as i64);
        std::mem::swap(&mut prev, &mut cur);
    }
    Ok(Filtered { labels, last: prev })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two sticky contexts over two units, each moving to its own unit
    /// with probability 0.9 whatever the previous one.
    const EMISSION: [f64; 12] = [0.9, 0.1, 0.9, 0.1, 0.9, 0.1, 0.1, 0.9, 0.1, 0.9, 0.1, 0.9];
    const TRANSMAT: [f64; 4] = [0.95, 0.05, 0.05, 0.95];
    const START: [f64; 2] = [0.5, 0.5];

    fn chain() -> Chain<'static> {
        Chain {
            emission: &EMISSION,
            n_units: 2,
            transmat: &TRANSMAT,
            start: &START,
        }
    }

    /// The events of one episode of units, and its starts.
    fn events(units: &[i64]) -> (Vec<i64>, Vec<i64>, Vec<bool>) {
        let previous = std::iter::once(2).chain(units[..units.len() - 1].iter().copied());
        let mut starts = vec![false; units.len()];
        starts[0] = true;
        (previous.collect(), units.to_vec(), starts)
    }

    fn ev<'a>(e: &'a (Vec<i64>, Vec<i64>, Vec<bool>)) -> Events<'a> {
        Events {
            previous: &e.0,
            units: &e.1,
            starts: &e.2,
        }
    }

    #[test]
    fn counts_sum_to_the_events_and_transitions_to_the_steps() {
        let e = events(&[0, 0, 1, 1, 1, 0]);
        let post = expected_counts(ev(&e), chain()).unwrap();
        assert!((post.emission.iter().sum::<f64>() - 6.0).abs() < 1e-9);
        assert!((post.occupancy.iter().sum::<f64>() - 6.0).abs() < 1e-9);
        assert!((post.transitions.iter().sum::<f64>() - 5.0).abs() < 1e-9);
        assert!((post.firsts.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // the first event is 2 -> 0: its counts are in row 2 of each table
        assert!((post.emission[4] + post.emission[10] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn log_likelihood_matches_brute_force_enumeration() {
        let units = [0, 1, 1, 0];
        let e = events(&units);
        let lik = |t: usize, j: usize| if units[t] == j as i64 { 0.9 } else { 0.1 };
        let mut total = 0.0;
        for path in 0..16usize {
            let z: Vec<usize> = (0..4).map(|t| (path >> t) & 1).collect();
            let mut p = START[z[0]] * lik(0, z[0]);
            for t in 1..4 {
                p *= TRANSMAT[z[t - 1] * 2 + z[t]] * lik(t, z[t]);
            }
            total += p;
        }
        let post = expected_counts(ev(&e), chain()).unwrap();
        assert!((post.log_likelihood - f64::ln(total)).abs() < 1e-12);
    }

    #[test]
    fn log_sum_is_the_sum_of_logarithms_far_beyond_the_range_of_a_product() {
        // a million factors in (1e-3, 1]: the product underflows after ~100
        let mut sum = LogSum::default();
        let mut expected = 0.0f64;
        let mut x = 0.5f64;
        for _ in 0..1_000_000 {
            x = (x * 997.0 + 0.123).fract().max(1e-3);
            sum.add(x);
            expected += x.ln();
        }
        assert!((sum.value() - expected).abs() <= 1e-9 * expected.abs());
        // factors that would leave the normal range are taken by their logarithm
        let mut tiny = LogSum::default();
        for f in [1e-310, 0.5, f64::MAX, 2.0] {
            tiny.add(f);
        }
        let direct: f64 = [1e-310f64, 0.5, f64::MAX, 2.0].iter().map(|f| f.ln()).sum();
        assert!((tiny.value() - direct).abs() < 1e-9);
        assert_eq!(LogSum::default().value(), 0.0);
    }

    #[test]
    fn filter_is_causal_and_follows_persistent_evidence() {
        let e = events(&[0, 0, 0, 1, 1, 1, 1]);
        let all = filter(ev(&e), chain(), None).unwrap().labels;
        assert_eq!(all, vec![0, 0, 0, 0, 1, 1, 1]);
        let head = Events {
            previous: &e.0[..4],
            units: &e.1[..4],
            starts: &e.2[..4],
        };
        let prefix = filter(head, chain(), None).unwrap();
        assert_eq!(prefix.labels, all[..4]);
        // continuing from the prefix's last posterior gives the rest exactly
        let tail = Events {
            previous: &e.0[4..],
            units: &e.1[4..],
            starts: &e.2[4..],
        };
        let rest = filter(tail, chain(), Some(&prefix.last)).unwrap();
        assert_eq!(rest.labels, all[4..]);
    }

    /// A chain of `k` contexts over `v` units with uneven probabilities, and
    /// `n` events of one episode (a fixed pseudo-random walk over the units).
    fn uneven(k: usize, v: usize, n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>, Events3) {
        let row = |len: usize, seed: usize| -> Vec<f64> {
            let raw: Vec<f64> = (0..len)
                .map(|i| 1.0 + ((i * 7 + seed * 13) % 11) as f64)
                .collect();
            let total: f64 = raw.iter().sum();
            raw.iter().map(|x| x / total).collect()
        };
        let emission: Vec<f64> = (0..k * (v + 1)).flat_map(|r| row(v, r)).collect();
        let transmat: Vec<f64> = (0..k).flat_map(|r| row(k, r + 100)).collect();
        let start = row(k, 7);
        let units: Vec<i64> = (0..n).map(|t| ((t * 31 + t / 5) % v) as i64).collect();
        (emission, transmat, start, events(&units))
    }

    type Events3 = (Vec<i64>, Vec<i64>, Vec<bool>);

    #[test]
    fn fixed_widths_give_the_general_loops_floats_bit_for_bit() {
        for k in 1..=9 {
            let (emission, transmat, start, e) = uneven(k, 5, 400);
            let chain = Chain {
                emission: &emission,
                n_units: 5,
                transmat: &transmat,
                start: &start,
            };
            let p = Problem::new(ev(&e), chain).unwrap();
            let general = expected_counts_of::<0>(&p).unwrap();
            let fixed = expected_counts(ev(&e), chain).unwrap();
            assert_eq!(general.emission, fixed.emission, "k = {k}");
            assert_eq!(general.transitions, fixed.transitions, "k = {k}");
            assert_eq!(general.firsts, fixed.firsts, "k = {k}");
            assert_eq!(general.occupancy, fixed.occupancy, "k = {k}");
            assert_eq!(
                general.log_likelihood.to_bits(),
                fixed.log_likelihood.to_bits()
            );
            let general = filter_of::<0>(&p, None).unwrap();
            let fixed = filter(ev(&e), chain, None).unwrap();
            assert_eq!(general.labels, fixed.labels, "k = {k}");
            assert_eq!(general.last, fixed.last, "k = {k}");
        }
    }

    #[test]
    fn an_episode_start_restarts_the_chain() {
        let mut e = events(&[0, 0, 0, 1]);
        e.2[3] = true;
        e.0[3] = 2;
        let post = expected_counts(ev(&e), chain()).unwrap();
        assert!((post.transitions.iter().sum::<f64>() - 2.0).abs() < 1e-9);
        assert!((post.firsts.iter().sum::<f64>() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn bad_shapes_units_and_impossible_events_are_errors() {
        let e = events(&[0, 1]);
        let short = Chain {
            emission: &EMISSION[..11],
            ..chain()
        };
        assert!(expected_counts(ev(&e), short).is_err());
        let none = Chain {
            start: &[],
            ..chain()
        };
        assert!(filter(ev(&e), none, None).is_err());
        assert!(filter(ev(&e), chain(), Some(&[1.0])).is_err());
        let unknown = events(&[0, 2]);
        assert!(filter(ev(&unknown), chain(), None).is_err());
        let zero = [0.0; 12];
        let impossible = Chain {
            emission: &zero,
            ..chain()
        };
        assert!(filter(ev(&e), impossible, None).is_err());
    }
}
