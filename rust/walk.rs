//! The random walk: each step the robot records what it observes and picks
//! one of its valid moves uniformly. The state lives in a [`Walker`] so a long
//! walk can be produced in chunks (progress, Ctrl-C) with identical output.

use crate::rng::Xoshiro256StarStar;
use crate::rooms::RoomsSpec;
use crate::world::{ensure_map_fits, CellTables, Grid, Observation, PositionIds};
use crate::{core_err, CoreError, Result};

/// The rooms world's moving parts.
#[derive(Clone, Debug)]
struct Rooms {
    spec: RoomsSpec,
    door: usize,
    corridor_entry: usize,
}

/// A robot walking in a world, with its generator.
#[derive(Clone, Debug)]
pub struct Walker {
    grid: Grid,
    tables: CellTables,
    observation: Observation,
    rng: Xoshiro256StarStar,
    pos: usize,
    room_id: i32,
    rooms: Option<Rooms>,
}

/// Output buffers of one chunk; all of length `n` (positions `2 n`, row-major
/// `(row, column)` pairs).
pub struct Outputs<'a> {
    pub observations: &'a mut [u16],
    pub positions: &'a mut [i16],
    pub context: &'a mut [i8],
    pub room_ids: &'a mut [i32],
}

impl Walker {
    /// A walk in a static map. Without `start`, the start is the free cell of
    /// rank `bounded(n_free)` (the first draw).
    pub fn grid(
        grid: Grid,
        contexts: Vec<i8>,
        observation: Observation,
        start: Option<(usize, usize)>,
        seed: u64,
    ) -> Result<Self> {
        ensure_map_fits(grid.height, grid.width)?;
        let tables = CellTables::new(&grid, contexts, observation, PositionIds::FreeCellRank)?;
        let mut rng = Xoshiro256StarStar::seed_from_u64(seed);
        let pos = match start {
            Some(rc) => free_start(&grid, rc)?,
            None => {
                let rank = rng.bounded(grid.n_free() as u32) as usize;
                grid.free_cell(rank)
                    .ok_or_else(|| core_err!(World, "the map has no free cell"))?
            }
        };
        Ok(Self {
            grid,
            tables,
            observation,
            rng,
            pos,
            room_id: 0,
            rooms: None,
        })
    }

    /// A walk in the rooms world; the first room (id 0) is generated before
    /// step 0. The default start is the first corridor cell.
    pub fn rooms(
        spec: RoomsSpec,
        observation: Observation,
        start: Option<(usize, usize)>,
        seed: u64,
    ) -> Result<Self> {
        ensure_map_fits(spec.height(), spec.width())?;
        let mut rng = Xoshiro256StarStar::seed_from_u64(seed);
        let mut grid = spec.base_grid()?;
        let room_type = rng.bounded(spec.object_sets.len() as u32) as usize;
        spec.furnish(&mut grid, room_type, &mut rng)?;
        let tables = CellTables::new(
            &grid,
            spec.contexts(room_type as i8)?,
            observation,
            PositionIds::CellIndex,
        )?;
        let pos = free_start(&grid, start.unwrap_or_else(|| spec.corridor_entry()))?;
        let (door, entry) = (spec.door(), spec.corridor_entry());
        let rooms = Rooms {
            door: grid.index(door.0, door.1),
            corridor_entry: grid.index(entry.0, entry.1),
            spec,
        };
        Ok(Self {
            grid,
            tables,
            observation,
            rng,
            pos,
            room_id: 0,
            rooms: Some(rooms),
        })
    }

    /// Walk `out.observations.len()` steps, filling the outputs. On an error
    /// (a room that cannot be furnished) the walker is left unusable.
    pub fn fill(&mut self, out: Outputs<'_>) -> Result<()> {
        let n = out.observations.len();
        if out.positions.len() != 2 * n || out.context.len() != n || out.room_ids.len() != n {
            return Err(core_err!(
                InvalidParameter,
                "output buffers disagree in length: observations {n}, positions {} (expected \
                 {}), context {}, room_ids {}",
                out.positions.len(),
                2 * n,
                out.context.len(),
                out.room_ids.len()
            ));
        }
        let mut done = 0;
        while done < n {
            let (steps, new_room) = self.walk_segment(Outputs {
                observations: &mut out.observations[done..],
                positions: &mut out.positions[2 * done..],
                context: &mut out.context[done..],
                room_ids: &mut out.room_ids[done..],
            });
            done += steps;
            if new_room {
                self.new_room()?;
            }
        }
        Ok(())
    }

    /// The hot loop: walk until the outputs are full or the robot steps from
    /// the door into the corridor (the caller then makes a new room). Returns
    /// the steps written and whether a new room is due.
    fn walk_segment(&mut self, out: Outputs<'_>) -> (usize, bool) {
        let (door, entry) = match &self.rooms {
            Some(r) => (r.door, r.corridor_entry),
            None => (usize::MAX, usize::MAX),
        };
        let cells = &self.tables.cells[..];
        let room_id = self.room_id;
        let mut rng = self.rng.clone(); // a local keeps the state in registers
        let mut pos = self.pos;
        let mut written = 0;
        let mut new_room = false;
        let steps = out
            .observations
            .iter_mut()
            .zip(out.positions.chunks_exact_mut(2))
            .zip(out.context.iter_mut())
            .zip(out.room_ids.iter_mut());
        for (((obs, rc), ctx), rid) in steps {
            let cell = cells[pos];
            *obs = cell.observation;
            rc.copy_from_slice(&[cell.row, cell.col]);
            *ctx = cell.context;
            *rid = room_id;
            let offset = (move_offsets(rng.next_u64()) >> cell.choice_shift) & 0xff;
            let next = pos.wrapping_add_signed((cell.deltas >> offset) as i16 as isize);
            written += 1;
            new_room = pos == door && next == entry;
            pos = next;
            if new_room {
                break;
            }
        }
        self.pos = pos;
        self.rng = rng;
        (written, new_room)
    }

    /// Draw a room type and furnish a new room, updating the cell tables.
    fn new_room(&mut self) -> Result<()> {
        let rooms = self
            .rooms
            .as_ref()
            .ok_or_else(|| CoreError::Internal("a new room in a static map".into()))?;
        let spec = &rooms.spec;
        let room_type = self.rng.bounded(spec.object_sets.len() as u32) as usize;
        spec.furnish(&mut self.grid, room_type, &mut self.rng)?;
        let s = spec.size;
        self.tables
            .set_context(self.grid.width, (1, s - 1), (1, s - 1), room_type as i8);
        self.tables.refresh_rows(
            &self.grid,
            self.observation,
            PositionIds::CellIndex,
            1,
            s - 1,
        );
        self.room_id = self
            .room_id
            .checked_add(1)
            .ok_or_else(|| core_err!(InvalidParameter, "more than {} rooms generated", i32::MAX))?;
        Ok(())
    }

    /// The current cell `(row, column)`.
    pub fn position(&self) -> (usize, usize) {
        (self.pos / self.grid.width, self.pos % self.grid.width)
    }
}

impl Outputs<'_> {
    /// The same buffers, borrowed again (to fill them without giving them up).
    pub fn reborrow(&mut self) -> Outputs<'_> {
        Outputs {
            observations: self.observations,
            positions: self.positions,
            context: self.context,
            room_ids: self.room_ids,
        }
    }
}

/// One walker and the buffers it fills next.
pub struct Job<'a> {
    pub walker: &'a mut Walker,
    pub out: Outputs<'a>,
}

/// A group of jobs for one thread, and its result once run.
type Group<'g, 'a> = std::sync::Mutex<(&'g mut [Job<'a>], Option<Result<()>>)>;

/// Fill every job's buffers, one walker per native thread, up to
/// `n_threads` threads (the calling thread is one of them; jobs are split
/// into `n_threads` contiguous groups). Each walker is filled exactly as
/// [`Walker::fill`] fills it alone: the walks do not depend on the threads.
/// Returns the first error in job order; a panic in a thread becomes
/// [`CoreError::Internal`]. A thread that cannot be started leaves its group
/// to the calling thread.
pub fn fill_many(jobs: &mut [Job<'_>], n_threads: usize) -> Result<()> {
    if n_threads == 0 {
        return Err(core_err!(
            InvalidParameter,
            "n_threads must be at least 1, got 0"
        ));
    }
    if jobs.is_empty() {
        return Ok(());
    }
    let per_group = jobs.len().div_ceil(n_threads.min(jobs.len()));
    // Each group is done by whichever thread locks it first.
    let groups: Vec<Group<'_, '_>> = jobs
        .chunks_mut(per_group)
        .map(|g| std::sync::Mutex::new((g, None)))
        .collect();
    let run = |group: &Group<'_, '_>| {
        let mut guard = group.lock().unwrap_or_else(|e| e.into_inner());
        let (jobs, result) = &mut *guard;
        if result.is_none() {
            *result = Some(crate::catch_panic(|| {
                jobs.iter_mut()
                    .try_for_each(|j| j.walker.fill(j.out.reborrow()))
            }));
        }
    };
    std::thread::scope(|s| {
        for group in &groups[1..] {
            // On failure the group is simply left to the loop below.
            let _ = std::thread::Builder::new().spawn_scoped(s, || run(group));
        }
        for group in &groups {
            run(group);
        }
    });
    for group in groups {
        let (_, result) = group.into_inner().unwrap_or_else(|e| e.into_inner());
        result.unwrap_or_else(|| Err(CoreError::Internal("a walker group was not run".into())))?;
    }
    Ok(())
}

/// `16 * bounded(n)` for n = 1, 2, 3, 4 from one 64-bit draw, one byte each
/// (byte `n - 1`): the bit offset of the chosen move in [`Cell::deltas`]. The
/// four products do not depend on the robot's cell, so they run ahead of the
/// walk's dependent chain, which then only selects a byte; the choice is
/// exactly `bounded(n)` of docs/simulation.md.
#[inline(always)]
fn move_offsets(draw: u64) -> u64 {
    let high = draw >> 32;
    let offset = |n: u64| ((high * n) >> 32) << 4;
    (offset(2) << 8) | (offset(3) << 16) | (offset(4) << 24)
}

fn free_start(grid: &Grid, (r, c): (usize, usize)) -> Result<usize> {
    if r >= grid.height || c >= grid.width {
        return Err(core_err!(
            World,
            "start (row {r}, column {c}) is outside the {}x{} map",
            grid.height,
            grid.width
        ));
    }
    if grid.is_occupied(r, c) {
        return Err(core_err!(
            World,
            "start (row {r}, column {c}) is not a free cell"
        ));
    }
    Ok(grid.index(r, c))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rooms::Shape;

    fn run(walker: &mut Walker, n: usize) -> (Vec<u16>, Vec<i16>, Vec<i8>, Vec<i32>) {
        let (mut o, mut p, mut c, mut r) = (vec![0; n], vec![0; 2 * n], vec![0; n], vec![0; n]);
        walker
            .fill(Outputs {
                observations: &mut o,
                positions: &mut p,
                context: &mut c,
                room_ids: &mut r,
            })
            .unwrap();
        (o, p, c, r)
    }

    fn rooms_spec(size: usize) -> RoomsSpec {
        let y = Shape::from_mask(
            3,
            3,
            &[true, false, true, false, true, false, false, true, false],
        )
        .unwrap();
        let s = Shape::from_mask(2, 3, &[false, true, true, true, true, false]).unwrap();
        RoomsSpec::new(
            size as i64,
            3,
            vec![vec![y], vec![s]],
            vec!["y".into(), "s".into()],
            3,
            1000,
        )
        .unwrap()
    }

    #[test]
    fn chunked_walk_equals_one_walk() {
        let mut a = Walker::rooms(rooms_spec(16), Observation::Neighborhood, None, 5).unwrap();
        let mut b = a.clone();
        let whole = run(&mut a, 30_000);
        let mut parts = (vec![], vec![], vec![], vec![]);
        for n in [1, 9_999, 20_000] {
            let p = run(&mut b, n);
            parts.0.extend(p.0);
            parts.1.extend(p.1);
            parts.2.extend(p.2);
            parts.3.extend(p.3);
        }
        assert_eq!(whole, parts);
        assert!(*whole.3.last().unwrap() >= 3, "rooms were regenerated");
    }

    #[test]
    fn steps_move_to_a_free_neighbour() {
        let spec = rooms_spec(16);
        let mut w = Walker::rooms(spec, Observation::Position, None, 1).unwrap();
        let (obs, pos, ctx, _) = run(&mut w, 5_000);
        for t in 1..obs.len() {
            let d = (pos[2 * t] - pos[2 * t - 2]).abs() + (pos[2 * t + 1] - pos[2 * t - 1]).abs();
            assert_eq!(d, 1, "step {t}");
            assert_eq!(obs[t] as i16, pos[2 * t] * 16 + pos[2 * t + 1]);
            assert!(ctx[t] >= -1 && ctx[t] <= 1);
        }
    }

    #[test]
    fn move_offsets_equal_bounded() {
        let mut a = Xoshiro256StarStar::seed_from_u64(3);
        for _ in 0..10_000 {
            let mut b = a.clone();
            let draws = move_offsets(a.next_u64());
            for n in 1..=4u32 {
                let expected = u64::from(b.clone().bounded(n)) * 16;
                assert_eq!((draws >> (8 * (n - 1))) & 0xff, expected);
            }
            b.next_u64();
        }
    }

    #[test]
    fn many_walkers_equal_single_walkers() {
        let walkers: Vec<Walker> = (0..5)
            .map(|seed| {
                Walker::rooms(rooms_spec(16), Observation::Neighborhood, None, seed).unwrap()
            })
            .collect();
        let lengths = [20_000usize, 1, 7_000, 0, 15_000];
        let alone: Vec<_> = walkers
            .iter()
            .zip(lengths)
            .map(|(w, n)| run(&mut w.clone(), n))
            .collect();
        for n_threads in [1, 2, 3, 8] {
            let mut ws = walkers.clone();
            let mut bufs: Vec<_> = lengths
                .iter()
                .map(|&n| {
                    (
                        vec![0u16; n],
                        vec![0i16; 2 * n],
                        vec![0i8; n],
                        vec![0i32; n],
                    )
                })
                .collect();
            let mut jobs: Vec<Job<'_>> = ws
                .iter_mut()
                .zip(bufs.iter_mut())
                .map(|(walker, (o, p, c, r))| Job {
                    walker,
                    out: Outputs {
                        observations: o,
                        positions: p,
                        context: c,
                        room_ids: r,
                    },
                })
                .collect();
            fill_many(&mut jobs, n_threads).unwrap();
            drop(jobs);
            assert_eq!(bufs, alone, "{n_threads} threads");
        }
        assert!(fill_many(&mut [], 0).is_err());
    }

    #[test]
    fn start_on_wall_is_an_error() {
        let err =
            Walker::rooms(rooms_spec(16), Observation::Position, Some((0, 0)), 1).unwrap_err();
        assert!(err.to_string().contains("not a free cell"));
        let err =
            Walker::rooms(rooms_spec(16), Observation::Position, Some((99, 0)), 1).unwrap_err();
        assert!(err.to_string().contains("outside"));
    }
}
