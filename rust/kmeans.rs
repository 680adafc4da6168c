//! Weighted k-means on small dense embeddings: greedy k-means++ seeding
//! followed by Lloyd's iterations, one run per call.
//!
//! The hierarchy clusters the spectral embedding of every level of every
//! restart (a few hundred points of a few dozen dimensions, hundreds of
//! times a fit), where a general library's per-call overhead outweighs the
//! arithmetic. The steps follow scikit-learn's `KMeans` (algorithm
//! "lloyd"): the same seeding rule (`2 + ln k` local trials, the candidate
//! that lowers the potential most), the same squared distances
//! (`|c|^2 - 2 x.c`), the same convergence tests (labels unchanged, or the
//! squared centre shift at most `tol`), empty clusters moved to the points
//! farthest from their centres; the random numbers come from the caller,
//! so a run is a pure function of its inputs. Sums run in a fixed order, so
//! a run gives the same result on every platform.

use crate::{alloc, CoreError, Result};

/// The data of one run: `n` points of `d` coordinates (row-major), their
/// non-negative weights.
#[derive(Clone, Copy, Debug)]
pub struct Points<'a> {
    /// `n * d` coordinates, row-major.
    pub x: &'a [f64],
    /// `n` weights.
    pub weights: &'a [f64],
    /// The number of coordinates of a point.
    pub d: usize,
}

impl Points<'_> {
    fn n(&self) -> usize {
        self.weights.len()
    }

    fn row(&self, i: usize) -> &[f64] {
        &self.x[i * self.d..(i + 1) * self.d]
    }
}

/// How one run is seeded and stopped.
#[derive(Clone, Copy, Debug)]
pub struct Run<'a> {
    /// The number of clusters, `1 <= k <= n`.
    pub k: usize,
    /// The first centre's point.
    pub first: usize,
    /// `(k - 1) * trials` numbers in `[0, 1)`: centre `c`'s candidates are
    /// drawn with `uniforms[(c - 1) * trials..c * trials]`.
    pub uniforms: &'a [f64],
    /// Candidates tried for each centre after the first.
    pub trials: usize,
    /// Lloyd's iterations at most.
    pub max_iter: usize,
    /// Stop when the squared centre shift summed over the clusters is at
    /// most this.
    pub tol: f64,
}

/// A run's result: each point's cluster and the weighted sum of squared
/// distances to the centres (the inertia).
#[derive(Clone, Debug, PartialEq)]
pub struct Clustering {
    /// `n` labels in `0..k`.
    pub labels: Vec<i64>,
    /// The inertia.
    pub inertia: f64,
}

/// `sum_i f(a_i, b_i)` in four interleaved partial sums (so that the
/// compiler can use vector instructions), added up in a fixed order.
#[inline]
fn sum_pairs(a: &[f64], b: &[f64], f: impl Fn(f64, f64) -> f64) -> f64 {
    let mut acc = [0.0f64; 4];
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = a4
        .remainder()
        .iter()
        .zip(b4.remainder())
        .map(|(x, y)| f(*x, *y))
        .sum();
    for (x, y) in a4.zip(b4) {
        for l in 0..4 {
            acc[l] += f(x[l], y[l]);
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    sum_pairs(a, b, |x, y| x * y)
}

fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    sum_pairs(a, b, |x, y| (x - y) * (x - y))
}

fn check(points: &Points<'_>, run: &Run<'_>) -> Result<()> {
    let n = points.n();
    let bad = |m: String| Err(CoreError::InvalidParameter(m));
    if points.d == 0 || points.x.len() != n * points.d {
        return bad(format!(
            "x must hold n * d = {n} * {} coordinates, got {}",
            points.d,
            points.x.len()
        ));
    }
    if run.k == 0 || run.k > n {
        return bad(format!("k must be in 1..={n}, got {}", run.k));
    }
    if run.first >= n {
        return bad(format!("first must be below {n}, got {}", run.first));
    }
    if run.trials == 0 || run.uniforms.len() != (run.k - 1) * run.trials {
        return bad(format!(
            "uniforms must hold (k - 1) * trials = {} numbers, got {}",
            (run.k - 1) * run.trials,
            run.uniforms.len()
        ));
    }
    if !points.x.iter().all(|v| v.is_finite()) {
        return bad("x must be finite".to_string());
    }
    if !points.weights.iter().all(|w| w.is_finite() && *w >= 0.0) {
        return bad("weights must be finite and non-negative".to_string());
    }
    Ok(())
}

/// Squared distances from point `c` to every point, as the seeding computes
/// them (`|c|^2 - 2 c.x + |x|^2`, at least 0).
fn distances_to(points: &Points<'_>, norms: &[f64], c: usize, out: &mut [f64]) {
    let row = points.row(c);
    for (i, o) in out.iter_mut().enumerate() {
        *o = (-2.0 * dot(row, points.row(i)) + norms[c] + norms[i]).max(0.0);
    }
}

/// The first index whose running sum reaches `value` (numpy's
/// `searchsorted`, side "left"), at most `len - 1`.
fn search(cumulative: &[f64], value: f64) -> usize {
    cumulative
        .partition_point(|s| *s < value)
        .min(cumulative.len() - 1)
}

/// k-means++ with greedy local trials: the centres' point indices.
fn seed(points: &Points<'_>, run: &Run<'_>, norms: &[f64]) -> Result<Vec<usize>> {
    let n = points.n();
    let mut chosen = alloc::vec_with_capacity(run.k, "k-means centres")?;
    chosen.push(run.first);
    let mut closest = alloc::vec_filled(n, 0.0, "k-means distances")?;
    distances_to(points, norms, run.first, &mut closest);
    let mut potential = dot(&closest, points.weights);
    let mut cumulative = alloc::vec_filled(n, 0.0, "k-means distances")?;
    let mut candidate = alloc::vec_filled(n, 0.0, "k-means distances")?;
    let mut best_distances = alloc::vec_filled(n, 0.0, "k-means distances")?;
    for c in 1..run.k {
        let mut total = 0.0;
        for (s, (d, w)) in cumulative
            .iter_mut()
            .zip(closest.iter().zip(points.weights))
        {
            total += w * d;
            *s = total;
        }
        let mut best: Option<(f64, usize)> = None;
        for u in &run.uniforms[(c - 1) * run.trials..c * run.trials] {
            let id = search(&cumulative, u * potential);
            distances_to(points, norms, id, &mut candidate);
            for (d, old) in candidate.iter_mut().zip(&closest) {
                *d = d.min(*old);
            }
            let pot = dot(&candidate, points.weights);
            if best.is_none_or(|(b, _)| pot < b) {
                best = Some((pot, id));
                best_distances.copy_from_slice(&candidate);
            }
        }
        let (pot, id) = best.expect("trials >= 1");
        potential = pot;
        std::mem::swap(&mut closest, &mut best_distances);
        chosen.push(id);
    }
    Ok(chosen)
}

/// Each point's nearest centre by `|c|^2 - 2 x.c` (the first on a tie).
fn assign(points: &Points<'_>, centres: &[f64], labels: &mut [i64]) {
    let d = points.d;
    let norms: Vec<f64> = centres.chunks_exact(d).map(|c| dot(c, c)).collect();
    for (i, label) in labels.iter_mut().enumerate() {
        let x = points.row(i);
        let mut best = (f64::INFINITY, 0usize);
        for (j, c) in centres.chunks_exact(d).enumerate() {
            let dist = norms[j] - 2.0 * dot(x, c);
            if dist < best.0 {
                best = (dist, j);
            }
        }
        *label = best.1 as i64;
    }
}

/// The weighted sums of each cluster's points and the clusters' weights.
fn sums(points: &Points<'_>, labels: &[i64], k: usize) -> (Vec<f64>, Vec<f64>) {
    let d = points.d;
    let mut total = vec![0.0; k * d];
    let mut weight = vec![0.0; k];
    for (i, &l) in labels.iter().enumerate() {
        let l = l as usize;
        let w = points.weights[i];
        weight[l] += w;
        for (t, x) in total[l * d..(l + 1) * d].iter_mut().zip(points.row(i)) {
            *t += x * w;
        }
    }
    (total, weight)
}

/// Clusters left without weight take the points farthest from their old
/// centres, one each (the farthest first).
fn relocate_empty(
    points: &Points<'_>,
    old: &[f64],
    labels: &[i64],
    total: &mut [f64],
    weight: &mut [f64],
) {
    let empty: Vec<usize> = (0..weight.len()).filter(|&j| weight[j] == 0.0).collect();
    if empty.is_empty() {
        return;
    }
    let d = points.d;
    let far: Vec<f64> = (0..points.n())
        .map(|i| {
            let l = labels[i] as usize;
            squared_distance(points.row(i), &old[l * d..(l + 1) * d])
        })
        .collect();
    if far.iter().all(|v| *v == 0.0) {
        return;
    }
    let mut order: Vec<usize> = (0..points.n()).collect();
    order.sort_by(|&a, &b| far[b].total_cmp(&far[a]).then(a.cmp(&b)));
    for (&j, &i) in empty.iter().zip(&order) {
        let w = points.weights[i];
        let from = labels[i] as usize;
        for (t, x) in points.row(i).iter().enumerate() {
            total[from * d + t] -= x * w;
            total[j * d + t] = x * w;
        }
        weight[j] = w;
        weight[from] -= w;
    }
}

/// Divide each cluster's sum by its weight; a cluster without weight takes
/// the heaviest cluster's row as it stands at that moment (as scikit-learn
/// does).
fn average(total: &mut [f64], weight: &[f64], d: usize) {
    let heaviest = weight
        .iter()
        .enumerate()
        .fold(0, |b, (j, w)| if *w > weight[b] { j } else { b });
    for j in 0..weight.len() {
        if weight[j] > 0.0 {
            let alpha = 1.0 / weight[j];
            total[j * d..(j + 1) * d]
                .iter_mut()
                .for_each(|v| *v *= alpha);
        } else {
            for t in 0..d {
                total[j * d + t] = total[heaviest * d + t];
            }
        }
    }
}

/// One k-means run: seeding from `run.first` and `run.uniforms`, then
/// Lloyd's iterations until the labels stop changing, the centres move by
/// at most `run.tol` (squared, summed), or `run.max_iter`.
pub fn kmeans(points: &Points<'_>, run: &Run<'_>) -> Result<Clustering> {
    check(points, run)?;
    let (n, d) = (points.n(), points.d);
    let norms: Vec<f64> = (0..n).map(|i| dot(points.row(i), points.row(i))).collect();
    let mut centres = alloc::vec_with_capacity(run.k * d, "k-means centres")?;
    for i in seed(points, run, &norms)? {
        centres.extend_from_slice(points.row(i));
    }
    let mut labels = alloc::vec_filled(n, -1i64, "k-means labels")?;
    let mut previous = labels.clone();
    let mut converged = false;
    for _ in 0..run.max_iter {
        assign(points, &centres, &mut labels);
        let (mut total, mut weight) = sums(points, &labels, run.k);
        relocate_empty(points, &centres, &labels, &mut total, &mut weight);
        average(&mut total, &weight, d);
        let shift: f64 = centres
            .chunks_exact(d)
            .zip(total.chunks_exact(d))
            // the shift as scikit-learn sums it: each centre's distance, squared
            .map(|(a, b)| squared_distance(a, b).sqrt().powi(2))
            .sum();
        centres = total;
        if labels == previous {
            converged = true;
            break;
        }
        if shift <= run.tol {
            break;
        }
        previous.copy_from_slice(&labels);
    }
    if !converged {
        assign(points, &centres, &mut labels);
    }
    let inertia = labels
        .iter()
        .enumerate()
        .map(|(i, &l)| {
            let l = l as usize;
            squared_distance(points.row(i), &centres[l * d..(l + 1) * d]) * points.weights[i]
        })
        .sum();
    Ok(Clustering { labels, inertia })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(k: usize, first: usize, uniforms: &[f64]) -> Run<'_> {
        Run {
            k,
            first,
            uniforms,
            trials: 1,
            max_iter: 300,
            tol: 0.0,
        }
    }

    #[test]
    fn two_groups_are_found() {
        let x = [0.0, 0.0, 0.1, 0.0, 10.0, 10.0, 10.1, 10.0];
        let w = [1.0; 4];
        let points = Points {
            x: &x,
            weights: &w,
            d: 2,
        };
        let out = kmeans(&points, &run(2, 0, &[0.5])).unwrap();
        assert_eq!(out.labels, vec![0, 0, 1, 1]);
        assert!((out.inertia - 4.0 * 0.05 * 0.05).abs() < 1e-12);
    }

    #[test]
    fn the_same_inputs_give_the_same_run() {
        let x: Vec<f64> = (0..200).map(|i| ((i * 7919) % 113) as f64 / 13.0).collect();
        let w: Vec<f64> = (0..100).map(|i| 1.0 + (i % 3) as f64).collect();
        let points = Points {
            x: &x,
            weights: &w,
            d: 2,
        };
        let u: Vec<f64> = (0..8).map(|i| (i as f64 + 0.5) / 8.0).collect();
        let r = Run {
            k: 5,
            first: 3,
            uniforms: &u,
            trials: 2,
            max_iter: 300,
            tol: 1e-4,
        };
        let a = kmeans(&points, &r).unwrap();
        assert_eq!(a, kmeans(&points, &r).unwrap());
        assert!(a.labels.iter().all(|l| (0..5).contains(l)));
    }

    #[test]
    fn bad_inputs_are_errors() {
        let x = [0.0, 1.0];
        let w = [1.0, 1.0];
        let points = Points {
            x: &x,
            weights: &w,
            d: 1,
        };
        assert!(kmeans(&points, &run(3, 0, &[0.1, 0.2])).is_err());
        assert!(kmeans(&points, &run(2, 2, &[0.1])).is_err());
        assert!(kmeans(&points, &run(2, 0, &[])).is_err());
        let bad = [1.0, -1.0];
        let p = Points {
            x: &x,
            weights: &bad,
            d: 1,
        };
        assert!(kmeans(&p, &run(2, 0, &[0.1])).is_err());
    }
}
