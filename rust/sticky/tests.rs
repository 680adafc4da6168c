//! Tests of the context chain (`rust/sticky.rs`).

use super::filter::filter_of;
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

/// The log-likelihood as the sum of the normalised filter's scales (a
/// logarithm per event), for comparison.
fn log_likelihood_by_filtering(e: &Events3, chain: Chain<'_>) -> f64 {
    let p = Problem::new(ev(e), chain).unwrap();
    let (mut prev, mut cur) = (vec![0.0; p.k], vec![0.0; p.k]);
    let mut total = 0.0;
    for t in 0..p.n() {
        p.step::<0>(t, if t > 0 { Some(&prev) } else { None }, &mut cur);
        let c: f64 = cur.iter().sum();
        total += c.ln();
        cur.iter_mut().for_each(|x| *x /= c);
        std::mem::swap(&mut prev, &mut cur);
    }
    total
}

#[test]
fn rescaled_messages_give_the_log_likelihood_of_long_sequences() {
    // 20,000 events of likelihood ~1/5: the product is ~1e-14000, rescaled
    // ~460 times; a start every 997 events restarts the chain
    for k in [1, 3] {
        let (emission, transmat, start, mut e) = uneven(k, 5, 20_000);
        for t in (997..20_000).step_by(997) {
            e.2[t] = true;
            e.0[t] = 5;
        }
        let chain = Chain {
            emission: &emission,
            n_units: 5,
            transmat: &transmat,
            start: &start,
        };
        let want = log_likelihood_by_filtering(&e, chain);
        let got = expected_counts(ev(&e), chain).unwrap();
        assert!(want < -20_000.0, "k = {k}: {want}");
        assert!(
            (got.log_likelihood - want).abs() <= 1e-9 * want.abs(),
            "k = {k}"
        );
        // the posteriors still sum to one an event
        assert!((got.occupancy.iter().sum::<f64>() - 20_000.0).abs() < 1e-6);
        assert!((got.firsts.iter().sum::<f64>() - 21.0).abs() < 1e-9);
    }
    // rescaling of many rounds, up and down
    let mut a = [1e-300, 3e-301];
    assert_eq!(rescale(&mut a, 1.3e-300), 900);
    assert!((LOW..=HIGH).contains(&(a[0] + a[1])));
    assert_eq!(a[0] / a[1], 1e-300 / 3e-301);
    let mut b = [1e300, f64::MAX / 2.0];
    assert_eq!(rescale(&mut b, f64::MAX), -1000);
    assert!((LOW..=HIGH).contains(&(b[0] + b[1])));
}

#[test]
fn filter_is_causal_and_follows_persistent_evidence() {
    let e = events(&[0, 0, 0, 1, 1, 1, 1]);
    let all = filter(ev(&e), chain(), None, false).unwrap().labels;
    assert_eq!(all, vec![0, 0, 0, 0, 1, 1, 1]);
    let head = Events {
        previous: &e.0[..4],
        units: &e.1[..4],
        starts: &e.2[..4],
    };
    let prefix = filter(head, chain(), None, false).unwrap();
    assert_eq!(prefix.labels, all[..4]);
    // continuing from the prefix's last posterior gives the rest exactly
    let tail = Events {
        previous: &e.0[4..],
        units: &e.1[4..],
        starts: &e.2[4..],
    };
    let rest = filter(tail, chain(), Some(&prefix.last), false).unwrap();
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
        let general = filter_of::<0>(&p, None, true).unwrap();
        let fixed = filter(ev(&e), chain, None, true).unwrap();
        assert_eq!(general.labels, fixed.labels, "k = {k}");
        assert_eq!(general.last, fixed.last, "k = {k}");
        assert_eq!(general.posteriors, fixed.posteriors, "k = {k}");
    }
}

#[test]
fn posteriors_are_the_filter_after_each_event() {
    for k in [1, 3, 9] {
        let (emission, transmat, start, mut e) = uneven(k, 5, 300);
        e.2[100] = true;
        e.0[100] = 5;
        let chain = Chain {
            emission: &emission,
            n_units: 5,
            transmat: &transmat,
            start: &start,
        };
        let with = filter(ev(&e), chain, None, true).unwrap();
        let without = filter(ev(&e), chain, None, false).unwrap();
        assert_eq!(with.labels, without.labels, "k = {k}");
        assert!(without.posteriors.is_empty());
        assert_eq!(with.posteriors.len(), 300 * k);
        for (t, row) in with.posteriors.chunks(k).enumerate() {
            assert!(
                (row.iter().sum::<f64>() - 1.0).abs() < 1e-12,
                "k = {k}, t = {t}"
            );
            // the label is the first most probable context of the row
            let best = (0..k).fold(0, |b, j| if row[j] > row[b] { j } else { b });
            assert_eq!(best as i64, with.labels[t], "k = {k}, t = {t}");
        }
        assert_eq!(&with.posteriors[299 * k..], &with.last[..], "k = {k}");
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
    assert!(filter(ev(&e), none, None, false).is_err());
    assert!(filter(ev(&e), chain(), Some(&[1.0]), false).is_err());
    let unknown = events(&[0, 2]);
    assert!(filter(ev(&unknown), chain(), None, false).is_err());
    let zero = [0.0; 12];
    let impossible = Chain {
        emission: &zero,
        ..chain()
    };
    assert!(filter(ev(&e), impossible, None, false).is_err());
}
