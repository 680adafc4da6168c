//! The context layer's hidden chain: forward-backward (for EM) and forward
//! filtering (for `transform`) of a Markov chain over `k` hidden contexts
//! whose per-event likelihoods are given.
//!
//! Inputs are row-major: `lik` is `n x k` (the likelihood of event `t` under
//! context `j` at `t * k + j`), `transmat` is `k x k`. `starts[t]` marks the
//! first event of an episode: the chain restarts there from `start`, and no
//! transition is counted into it. Messages are rescaled at every event, so
//! any length works in `f64`.

use crate::{alloc, core_err, Result};

/// The fitted chain and the data it runs over, checked once.
struct Problem<'a> {
    lik: &'a [f64],
    k: usize,
    starts: &'a [bool],
    transmat: &'a [f64],
    start: &'a [f64],
}

impl<'a> Problem<'a> {
    fn new(
        lik: &'a [f64],
        k: usize,
        starts: &'a [bool],
        transmat: &'a [f64],
        start: &'a [f64],
    ) -> Result<Self> {
        if k == 0 {
            return Err(core_err!(
                InvalidParameter,
                "the chain needs at least 1 context"
            ));
        }
        let n = starts.len();
        if lik.len() != n.saturating_mul(k) || transmat.len() != k * k || start.len() != k {
            return Err(core_err!(
                InvalidParameter,
                "likelihoods must be {n} x {k}, transmat {k} x {k} and start {k} long, got \
                 {} / {} / {} values",
                lik.len(),
                transmat.len(),
                start.len()
            ));
        }
        Ok(Problem {
            lik,
            k,
            starts,
            transmat,
            start,
        })
    }

    fn n(&self) -> usize {
        self.starts.len()
    }

    /// `alpha_t` (unnormalised) into `out` from the normalised `prev`.
    fn step(&self, t: usize, prev: Option<&[f64]>, out: &mut [f64]) {
        let k = self.k;
        let lik = &self.lik[t * k..(t + 1) * k];
        match prev {
            Some(p) if !self.starts[t] => {
                for (j, o) in out.iter_mut().enumerate() {
                    let mut s = 0.0;
                    for (i, &pi) in p.iter().enumerate() {
                        s += pi * self.transmat[i * k + j];
                    }
                    *o = s * lik[j];
                }
            }
            _ => {
                for (j, o) in out.iter_mut().enumerate() {
                    *o = self.start[j] * lik[j];
                }
            }
        }
    }

    /// Normalise `a` in place and return its sum, or an error when the event
    /// is impossible under every context.
    fn normalise(t: usize, a: &mut [f64]) -> Result<f64> {
        let c: f64 = a.iter().sum();
        if !(c > 0.0 && c.is_finite()) {
            return Err(core_err!(
                InvalidParameter,
                "event {t} has likelihood {c} under every context: likelihoods must be \
                 positive and finite"
            ));
        }
        a.iter_mut().for_each(|x| *x /= c);
        Ok(c)
    }

    /// The normalised forward messages (`n x k`) and the scale of each event.
    fn forward(&self) -> Result<(Vec<f64>, Vec<f64>)> {
        let (n, k) = (self.n(), self.k);
        let mut alpha = alloc::vec_filled(n * k, 0.0f64, "the forward messages")?;
        let mut scale = alloc::vec_filled(n, 0.0f64, "the message scales")?;
        for t in 0..n {
            let (done, rest) = alpha.split_at_mut(t * k);
            let prev = if t == 0 {
                None
            } else {
                Some(&done[(t - 1) * k..])
            };
            let cur = &mut rest[..k];
            self.step(t, prev, cur);
            scale[t] = Self::normalise(t, cur)?;
        }
        Ok((alpha, scale))
    }
}

/// What one E-step gives: the posterior of every event's context
/// (`n x k`), the expected transitions (`k x k`), the expected first
/// contexts of the episodes (`k`), and the log-likelihood of the data.
pub struct Posterior {
    pub gamma: Vec<f64>,
    pub transitions: Vec<f64>,
    pub firsts: Vec<f64>,
    pub log_likelihood: f64,
}

/// Forward-backward over all events.
pub fn forward_backward(
    lik: &[f64],
    k: usize,
    starts: &[bool],
    transmat: &[f64],
    start: &[f64],
) -> Result<Posterior> {
    let p = Problem::new(lik, k, starts, transmat, start)?;
    let n = p.n();
    let (alpha, scale) = p.forward()?;
    let mut gamma = alloc::vec_filled(n * k, 0.0f64, "the posteriors")?;
    let mut transitions = vec![0.0f64; k * k];
    let mut firsts = vec![0.0f64; k];
    let mut beta = vec![1.0f64; k];
    let mut next = vec![0.0f64; k];
    for t in (0..n).rev() {
        for j in 0..k {
            gamma[t * k + j] = alpha[t * k + j] * beta[j];
        }
        if starts[t] || t == 0 {
            firsts
                .iter_mut()
                .zip(&gamma[t * k..(t + 1) * k])
                .for_each(|(f, g)| *f += g);
            beta.fill(1.0);
            continue;
        }
        // xi(i, j) = alpha_{t-1}(i) a_ij lik_t(j) beta_t(j) / c_t
        let lik_t = &lik[t * k..(t + 1) * k];
        for j in 0..k {
            next[j] = lik_t[j] * beta[j] / scale[t];
        }
        for i in 0..k {
            let a = alpha[(t - 1) * k + i];
            let mut b = 0.0;
            for j in 0..k {
                let w = transmat[i * k + j] * next[j];
                transitions[i * k + j] += a * w;
                b += w;
            }
            beta[i] = b;
        }
    }
    let log_likelihood = scale.iter().map(|c| c.ln()).sum();
    Ok(Posterior {
        gamma,
        transitions,
        firsts,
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
pub fn filter(
    lik: &[f64],
    k: usize,
    starts: &[bool],
    transmat: &[f64],
    start: &[f64],
    prior: Option<&[f64]>,
) -> Result<Filtered> {
    let p = Problem::new(lik, k, starts, transmat, start)?;
    if prior.is_some_and(|q| q.len() != k) {
        return Err(core_err!(
            InvalidParameter,
            "prior must hold {k} probabilities"
        ));
    }
    let mut labels = alloc::vec_with_capacity(p.n(), "the filtered contexts")?;
    let mut prev = prior.map_or_else(|| vec![0.0f64; k], <[f64]>::to_vec);
    let mut cur = vec![0.0f64; k];
    for t in 0..p.n() {
        let have_prev = t > 0 || prior.is_some();
        p.step(t, if have_prev { Some(&prev) } else { None }, &mut cur);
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

    /// Two sticky contexts, each emitting its own symbol with probability 0.9.
    fn problem(obs: &[usize]) -> (Vec<f64>, Vec<bool>, Vec<f64>, Vec<f64>) {
        let lik = obs
            .iter()
            .flat_map(|&o| if o == 0 { [0.9, 0.1] } else { [0.1, 0.9] })
            .collect();
        let mut starts = vec![false; obs.len()];
        starts[0] = true;
        (lik, starts, vec![0.95, 0.05, 0.05, 0.95], vec![0.5, 0.5])
    }

    #[test]
    fn posteriors_sum_to_one_and_transitions_to_the_number_of_steps() {
        let (lik, starts, a, s) = problem(&[0, 0, 1, 1, 1, 0]);
        let post = forward_backward(&lik, 2, &starts, &a, &s).unwrap();
        for t in 0..6 {
            assert!((post.gamma[2 * t] + post.gamma[2 * t + 1] - 1.0).abs() < 1e-12);
        }
        let total: f64 = post.transitions.iter().sum();
        assert!((total - 5.0).abs() < 1e-9);
        assert!((post.firsts.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn log_likelihood_matches_brute_force_enumeration() {
        let obs = [0, 1, 1, 0];
        let (lik, starts, a, s) = problem(&obs);
        let mut total = 0.0;
        for path in 0..16usize {
            let z: Vec<usize> = (0..4).map(|t| (path >> t) & 1).collect();
            let mut p = s[z[0]] * lik[z[0]];
            for t in 1..4 {
                p *= a[z[t - 1] * 2 + z[t]] * lik[t * 2 + z[t]];
            }
            total += p;
        }
        let post = forward_backward(&lik, 2, &starts, &a, &s).unwrap();
        assert!((post.log_likelihood - total.ln()).abs() < 1e-12);
    }

    #[test]
    fn filter_is_causal_and_follows_persistent_evidence() {
        let (lik, starts, a, s) = problem(&[0, 0, 0, 1, 1, 1, 1]);
        let all = filter(&lik, 2, &starts, &a, &s, None).unwrap().labels;
        assert_eq!(all, vec![0, 0, 0, 0, 1, 1, 1]);
        let prefix = filter(&lik[..8], 2, &starts[..4], &a, &s, None).unwrap();
        assert_eq!(prefix.labels, all[..4]);
        // continuing from the prefix's last posterior gives the rest exactly
        let rest = filter(&lik[8..], 2, &starts[4..], &a, &s, Some(&prefix.last)).unwrap();
        assert_eq!(rest.labels, all[4..]);
    }

    #[test]
    fn an_episode_start_restarts_the_chain() {
        let (lik, mut starts, a, s) = problem(&[0, 0, 0, 1]);
        starts[3] = true;
        let post = forward_backward(&lik, 2, &starts, &a, &s).unwrap();
        assert!((post.transitions.iter().sum::<f64>() - 2.0).abs() < 1e-9);
        assert!((post.firsts.iter().sum::<f64>() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn bad_shapes_and_impossible_events_are_errors() {
        let (lik, starts, a, s) = problem(&[0, 1]);
        assert!(forward_backward(&lik[..3], 2, &starts, &a, &s).is_err());
        assert!(filter(&lik, 0, &starts, &a, &s, None).is_err());
        assert!(filter(&lik, 2, &starts, &a, &s, Some(&[1.0])).is_err());
        let zero = vec![0.0; 4];
        assert!(filter(&zero, 2, &starts, &a, &s, None).is_err());
    }
}
