//! The paper's rooms world: a `size` x `size` room (walls included) with a
//! door in its south wall and a dead-end corridor below it; objects of the
//! room type's set placed uniformly, never overlapping or touching
//! (8-neighbourhood) one another or a wall. `docs/simulation.md` fixes the
//! draws.

use crate::rng::Xoshiro256StarStar;
use crate::world::Grid;
use crate::{core_err, Result};

/// An object: its bounding box and its occupied cells in row-major order.
#[derive(Clone, Debug)]
pub struct Shape {
    pub height: usize,
    pub width: usize,
    pub cells: Vec<(usize, usize)>,
}

impl Shape {
    /// A shape from a row-major occupancy mask of `height` x `width`.
    pub fn from_mask(height: usize, width: usize, mask: &[bool]) -> Result<Self> {
        if height == 0 || width == 0 || mask.len() != height * width {
            return Err(core_err!(
                "an object shape needs height*width cells, got {} for {height}x{width}",
                mask.len()
            ));
        }
        let cells: Vec<_> = (0..height)
            .flat_map(|r| (0..width).map(move |c| (r, c)))
            .filter(|&(r, c)| mask[r * width + c])
            .collect();
        if cells.is_empty() {
            return Err(core_err!("an object shape has no occupied cell"));
        }
        Ok(Self {
            height,
            width,
            cells,
        })
    }
}

/// The rooms world's parameters.
#[derive(Clone, Debug)]
pub struct RoomsSpec {
    pub size: usize,
    pub corridor_length: usize,
    /// One list of shapes per room type; the index is the context value.
    pub object_sets: Vec<Vec<Shape>>,
    pub n_objects: usize,
    pub max_attempts: usize,
}

impl RoomsSpec {
    pub fn new(
        size: usize,
        corridor_length: usize,
        object_sets: Vec<Vec<Shape>>,
        n_objects: usize,
        max_attempts: usize,
    ) -> Result<Self> {
        if !(7..=i16::MAX as usize - 64).contains(&size) {
            return Err(core_err!(
                "size must be in [7, {}], got {size}",
                i16::MAX - 64
            ));
        }
        if !(1..=64).contains(&corridor_length) {
            return Err(core_err!(
                "corridor_length must be in [1, 64], got {corridor_length}"
            ));
        }
        if object_sets.is_empty() || object_sets.len() > i8::MAX as usize {
            return Err(core_err!("object_sets must name 1 to 127 room types"));
        }
        if max_attempts == 0 {
            return Err(core_err!("max_attempts must be at least 1"));
        }
        for (t, shapes) in object_sets.iter().enumerate() {
            if shapes.is_empty() {
                return Err(core_err!("room type {t} has no object shape"));
            }
            for s in shapes {
                if size < 4 + s.height || size < 4 + s.width {
                    return Err(core_err!(
                        "an object of room type {t} ({}x{}) does not fit in a room of size {size}",
                        s.height,
                        s.width
                    ));
                }
            }
        }
        Ok(Self {
            size,
            corridor_length,
            object_sets,
            n_objects,
            max_attempts,
        })
    }

    pub fn height(&self) -> usize {
        self.size + self.corridor_length + 1
    }

    pub fn width(&self) -> usize {
        self.size
    }

    pub fn door(&self) -> (usize, usize) {
        (self.size - 1, self.size / 2)
    }

    /// The first corridor cell, the default start.
    pub fn corridor_entry(&self) -> (usize, usize) {
        (self.size, self.size / 2)
    }

    /// The map without objects: walls, the room's interior, door and corridor.
    pub fn base_grid(&self) -> Grid {
        let (h, w, s) = (self.height(), self.width(), self.size);
        let mut occupied = vec![true; h * w];
        for r in 1..s - 1 {
            occupied[r * w + 1..r * w + s - 1].fill(false);
        }
        let (door_r, door_c) = self.door();
        for r in door_r..=door_r + self.corridor_length {
            occupied[r * w + door_c] = false;
        }
        Grid {
            height: h,
            width: w,
            occupied,
        }
    }

    /// Contexts for a room of `room_type`: the type inside, -1 elsewhere.
    pub fn contexts(&self, room_type: i8) -> Vec<i8> {
        let (h, w, s) = (self.height(), self.width(), self.size);
        let mut ctx = vec![-1i8; h * w];
        for r in 1..s - 1 {
            ctx[r * w + 1..r * w + s - 1].fill(room_type);
        }
        ctx
    }

    /// Remove every object and place `n_objects` new ones of `room_type` in
    /// `grid` (a grid of this spec), drawing from `rng` as documented.
    pub fn furnish(
        &self,
        grid: &mut Grid,
        room_type: usize,
        rng: &mut Xoshiro256StarStar,
    ) -> Result<()> {
        let (w, s) = (grid.width, self.size);
        for r in 1..s - 1 {
            grid.occupied[r * w + 1..r * w + s - 1].fill(false);
        }
        let shapes = &self.object_sets[room_type];
        for object in 0..self.n_objects {
            let shape = &shapes[rng.bounded(shapes.len() as u32) as usize];
            let rows = (s - 3 - shape.height) as u32;
            let cols = (s - 3 - shape.width) as u32;
            let placed = (0..self.max_attempts).any(|_| {
                let r0 = 2 + rng.bounded(rows) as usize;
                let c0 = 2 + rng.bounded(cols) as usize;
                let free = shape.cells.iter().all(|&(dr, dc)| {
                    let (r, c) = (r0 + dr, c0 + dc);
                    // Candidates lie in rows/columns 2..S-3: the 3x3 ring is interior.
                    (r - 1..=r + 1).all(|rr| (c - 1..=c + 1).all(|cc| !grid.occupied[rr * w + cc]))
                });
                if free {
                    for &(dr, dc) in &shape.cells {
                        grid.occupied[(r0 + dr) * w + c0 + dc] = true;
                    }
                }
                free
            });
            if !placed {
                return Err(core_err!(
                    "could not place object {} of {} in a room of type {room_type} after {} \
                     attempts: the object set does not fit in a room of size {s} (use fewer or \
                     smaller objects, a larger room, or more attempts)",
                    object + 1,
                    self.n_objects,
                    self.max_attempts
                ));
            }
        }
        Ok(())
    }

    /// One room of `room_type` generated with a fresh generator seeded by
    /// `seed` (no room-type draw): the occupancy of the whole map, row-major.
    pub fn sample_room(&self, room_type: usize, seed: u64) -> Result<Vec<bool>> {
        if room_type >= self.object_sets.len() {
            return Err(core_err!(
                "room type {room_type} out of range: this world has {} room types",
                self.object_sets.len()
            ));
        }
        let mut grid = self.base_grid();
        let mut rng = Xoshiro256StarStar::seed_from_u64(seed);
        self.furnish(&mut grid, room_type, &mut rng)?;
        Ok(grid.occupied)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn y_and_s() -> Vec<Vec<Shape>> {
        let y = Shape::from_mask(
            3,
            3,
            &[true, false, true, false, true, false, false, true, false],
        )
        .unwrap();
        let s = Shape::from_mask(2, 3, &[false, true, true, true, true, false]).unwrap();
        vec![vec![y], vec![s]]
    }

    #[test]
    fn objects_never_touch_each_other_or_walls() {
        let spec = RoomsSpec::new(50, 3, y_and_s(), 20, 1000).unwrap();
        for seed in 0..20 {
            let occ = spec.sample_room((seed % 2) as usize, seed).unwrap();
            let base = spec.base_grid().occupied;
            let w = spec.width();
            let objects: Vec<usize> = (0..occ.len()).filter(|&i| occ[i] && !base[i]).collect();
            assert_eq!(objects.len(), 20 * 4); // both shapes have four cells
            for &i in &objects {
                let (r, c) = (i / w, i % w);
                assert!((2..=47).contains(&r) && (2..=47).contains(&c));
            }
        }
    }

    #[test]
    fn impossible_object_set_is_an_error_not_a_hang() {
        let spec = RoomsSpec::new(8, 3, y_and_s(), 50, 100).unwrap();
        let err = spec.sample_room(0, 0).unwrap_err();
        assert!(err.0.contains("could not place"), "{err}");
    }

    #[test]
    fn too_large_shape_is_rejected() {
        let big = Shape::from_mask(5, 1, &[true; 5]).unwrap();
        assert!(RoomsSpec::new(8, 3, vec![vec![big]], 1, 10).is_err());
    }
}
