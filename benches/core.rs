//! Criterion benchmarks of the simulator core: the rooms-world walk (with
//! observation encoding and room regeneration), one room generation, and
//! transition counting. Run with `cargo bench --no-default-features`.

use std::hint::black_box;

use _native::counting::{transition_counts, transitions};
use _native::rooms::{RoomsSpec, Shape};
use _native::walk::{Outputs, Walker};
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

criterion_group!(benches, walk, room_generation, counting);
criterion_main!(benches);
