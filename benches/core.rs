//! Criterion benchmarks of the simulator core: the rooms-world walk (with
//! observation encoding and room regeneration), one room generation, and
//! transition counting, the level chain (transform and the fit-side level
//! step), parallel walkers, and the context layer's E-step. Run with
//! `cargo bench --no-default-features`.

use std::hint::black_box;

use _native::chain::{next_level, transform_levels};
use _native::counting::{pair_unit_counts, transition_counts, transitions};
use _native::rooms::{RoomsSpec, Shape};
use _native::sticky::{expected_counts, Chain, Events};
use _native::walk::{fill_many, Job, Outputs, Walker};
use _native::world::Observation;
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};

/// The default rooms world of the Python package (y and s shapes, 20 objects).
fn default_spec() -> RoomsSpec {
    let y = Shape::from_mask(
        3,
        3,
        &[true, false, true, false, true, false, false, true, false],
    )
    .unwrap();
    let s = Shape::from_mask(2, 3, &[false, true, true, true, true, false]).unwrap();
    RoomsSpec::new(
        50,
        3,
        vec![vec![y], vec![s]],
        vec!["y".into(), "s".into()],
        20,
        1000,
    )
    .unwrap()
}

struct Buffers {
    obs: Vec<u16>,
    pos: Vec<i16>,
    ctx: Vec<i8>,
    rid: Vec<i32>,
}

impl Buffers {
    fn new(n: usize) -> Self {
        // Touch every page once so the benchmark measures the walk, not page faults.
        Self {
            obs: vec![1; n],
            pos: vec![1; 2 * n],
            ctx: vec![1; n],
            rid: vec![1; n],
        }
    }

    fn outputs(&mut self) -> Outputs<'_> {
        Outputs {
            observations: &mut self.obs,
            positions: &mut self.pos,
            context: &mut self.ctx,
            room_ids: &mut self.rid,
        }
    }
}

fn walk(c: &mut Criterion) {
    const N: usize = 1_000_000;
    let mut group = c.benchmark_group("rooms_walk");
    group.throughput(Throughput::Elements(N as u64));
    group.sample_size(20);
    let mut buffers = Buffers::new(N);
    let mut walker = Walker::rooms(default_spec(), Observation::Neighborhood, None, 0).unwrap();
    group.bench_function("neighborhood_1M_steps", |b| {
        b.iter(|| walker.fill(black_box(buffers.outputs())).unwrap())
    });
    group.finish();
}

fn room_generation(c: &mut Criterion) {
    let spec = default_spec();
    let mut seed = 0u64;
    c.bench_function("room_generation", |b| {
        b.iter(|| {
            seed += 1;
            black_box(spec.sample_room((seed % 2) as usize, seed).unwrap())
        })
    });
}

fn counting(c: &mut Criterion) {
    const N: usize = 10_000_000;
    let mut buffers = Buffers::new(N);
    let mut walker = Walker::rooms(default_spec(), Observation::Neighborhood, None, 1).unwrap();
    walker.fill(buffers.outputs()).unwrap();
    let obs = buffers.obs;
    let mut group = c.benchmark_group("counting");
    group.throughput(Throughput::Elements(N as u64));
    group.sample_size(10);
    group.bench_function("transitions_10M", |b| {
        b.iter(|| transitions(black_box(&obs), None).unwrap())
    });
    let t = transitions(&obs, None).unwrap();
    let n_nodes = t.pairs.len() / 2;
    group.bench_function("transition_counts_10M", |b| {
        b.iter_batched(
            || (),
            |_| transition_counts(black_box(&t.nodes), n_nodes).unwrap(),
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

/// A 9-level model shaped like a fitted one: each level's pairs are the
/// transitions of the level below's sequence, units a node's id modulo 30
/// (2 at the top), sequences collapsed as in the hierarchy.
fn synthetic_model(obs: &[u16]) -> (Vec<Vec<i64>>, Vec<Vec<i64>>) {
    let (mut pairs, mut units) = (vec![], vec![]);
    let mut seq: Vec<u32> = obs.iter().map(|&x| u32::from(x)).collect();
    for li in 0..9 {
        let k = if li == 8 { 2 } else { 30 };
        let t = transitions(&seq, None).unwrap();
        let m = t.pairs.len() / 2;
        let u: Vec<i64> = (0..m as i64).map(|i| i % k).collect();
        let mut next: Vec<u32> = t
            .nodes
            .iter()
            .filter(|&&v| v >= 0)
            .map(|&v| u[v as usize] as u32)
            .collect();
        next.dedup();
        pairs.push(t.pairs);
        units.push(u);
        seq = next;
    }
    (pairs, units)
}

fn chain(c: &mut Criterion) {
    const N: usize = 10_000_000;
    let mut buffers = Buffers::new(N);
    let mut walker = Walker::rooms(default_spec(), Observation::Neighborhood, None, 2).unwrap();
    walker.fill(buffers.outputs()).unwrap();
    let obs = buffers.obs;
    let (pairs, units) = synthetic_model(&obs);
    let p: Vec<&[i64]> = pairs.iter().map(|v| &v[..]).collect();
    let u: Vec<&[i64]> = units.iter().map(|v| &v[..]).collect();
    let levels: Vec<i64> = (0..9).collect();
    let mut group = c.benchmark_group("chain");
    group.throughput(Throughput::Elements(N as u64));
    group.sample_size(10);
    group.bench_function("transform_9_levels_10M_int8", |b| {
        b.iter(|| {
            transform_levels::<u16, i8>(black_box(&obs), None, &p, &u, true, &levels).unwrap()
        })
    });
    let t = transitions(&obs, None).unwrap();
    let mut starts = vec![false; N];
    starts[0] = true;
    let dur = vec![1.0; N];
    let labels: Vec<i64> = (0..(t.pairs.len() / 2) as i64).map(|i| i % 30).collect();
    group.bench_function("next_level_10M", |b| {
        b.iter(|| next_level(black_box(&t.nodes), &starts, &dur, &labels, true).unwrap())
    });
    group.finish();
}

fn walkers(c: &mut Criterion) {
    const N: usize = 1_000_000;
    let mut group = c.benchmark_group("fill_many");
    group.throughput(Throughput::Elements(2 * N as u64));
    group.sample_size(20);
    let mut bufs = [Buffers::new(N), Buffers::new(N)];
    let mut ws: Vec<Walker> = (0..2)
        .map(|seed| Walker::rooms(default_spec(), Observation::Neighborhood, None, seed).unwrap())
        .collect();
    for n_threads in [1, 2] {
        group.bench_function(format!("2_walkers_1M_steps_{n_threads}_threads"), |b| {
            b.iter(|| {
                let mut jobs: Vec<Job<'_>> = ws
                    .iter_mut()
                    .zip(bufs.iter_mut())
                    .map(|(walker, buf)| Job {
                        walker,
                        out: buf.outputs(),
                    })
                    .collect();
                fill_many(black_box(&mut jobs), n_threads).unwrap()
            })
        });
    }
    group.finish();
}

/// The context layer's E-step on 200,000 events of a level with 30 units
/// (about level 5's events in 10M steps of the rooms world), with 2, 3 and
/// 6 contexts; and the prediction counts of one level over 10M steps.
fn contexts(c: &mut Criterion) {
    const E: usize = 200_000;
    const V: usize = 30;
    // a fixed pseudo-random walk over the units (an LCG: no dependency)
    let mut state = 12345u64;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 33) as usize
    };
    let units: Vec<i64> = (0..E).map(|_| (next() % V) as i64).collect();
    let previous: Vec<i64> = std::iter::once(V as i64)
        .chain(units[..E - 1].iter().copied())
        .collect();
    let mut starts = vec![false; E];
    starts[0] = true;
    let events = Events {
        previous: &previous,
        units: &units,
        starts: &starts,
    };
    let mut group = c.benchmark_group("contexts");
    group.throughput(Throughput::Elements(E as u64));
    group.sample_size(20);
    for k in [2usize, 3, 6] {
        let emission: Vec<f64> = (0..k * (V + 1) * V)
            .map(|i| (1.0 + (i % 7) as f64) / (4.0 * V as f64))
            .collect();
        let stay = 0.99;
        let transmat: Vec<f64> = (0..k * k)
            .map(|i| {
                if i / k == i % k {
                    stay
                } else {
                    (1.0 - stay) / (k - 1) as f64
                }
            })
            .collect();
        let start = vec![1.0 / k as f64; k];
        let chain = Chain {
            emission: &emission,
            n_units: V,
            transmat: &transmat,
            start: &start,
        };
        group.bench_function(format!("e_step_200k_events_{k}_contexts"), |b| {
            b.iter(|| expected_counts(black_box(events), chain).unwrap())
        });
    }
    group.finish();

    const N: usize = 10_000_000;
    let pairs: Vec<i64> = (0..N).map(|_| (next() % 5000) as i64).collect();
    let level: Vec<i8> = (0..N).map(|t| ((t / 40) % 30) as i8).collect();
    let mut group = c.benchmark_group("prediction");
    group.throughput(Throughput::Elements(N as u64));
    group.sample_size(10);
    group.bench_function("pair_unit_counts_10M", |b| {
        b.iter(|| pair_unit_counts(black_box(&pairs), &level, 5000, 30).unwrap())
    });
    group.finish();
}

criterion_group!(
    benches,
    walk,
    room_generation,
    counting,
    chain,
    walkers,
    contexts
);
criterion_main!(benches);
