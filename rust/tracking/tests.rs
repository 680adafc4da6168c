//! Tests of the online tracker (`rust/tracking.rs`).

use super::state::*;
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
