//! Unit tests of [`super::Chain`]: against a whole-array reference of the
//! Python transform, fed whole or in chunks, and its refusals of bad models.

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
