//! The paper's rooms world: a `size` x `size` room (walls included) with a
//! door in its south wall and a dead-end corridor below it; objects of the
//! room type's set placed uniformly, never overlapping or touching
//! (8-neighbourhood) one another or a wall. `docs/simulation.md` fixes the
//! draws.

use crate::alloc;
use crate::rng::Xoshiro256StarStar;
use crate::world::Grid;
use crate::{core_err, Result, MAX_SIDE};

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
                World,
                "an object shape needs height*width cells, got {} for {height}x{width}",
                mask.len()
            ));
        }
        let cells: Vec<_> = (0..height)
            .flat_map(|r| (0..width).map(move |c| (r, c)))
            .filter(|&(r, c)| mask[r * width + c])
            .collect();
        if cells.is_empty() {
            return Err(core_err!(World, "an object shape has no occupied cell"));
        }
        Ok(Self {
            height,
            width,
            cells,
        })
    }

    /// The shape as Python would print its ASCII text: `'#.#\n.#.'`.
    pub fn ascii_repr(&self) -> String {
        let mut rows = vec![vec!['.'; self.width]; self.height];
        for &(r, c) in &self.cells {
            rows[r][c] = '#';
        }
        let rows: Vec<String> = rows.into_iter().map(|r| r.into_iter().collect()).collect();
        format!("'{}'", rows.join("\\n"))
    }
}

/// The largest room size: the corridor (up to 64 cells) must fit below it.
pub const MAX_ROOM_SIZE: usize = MAX_SIDE - 64;
/// The most objects per room.
pub const MAX_OBJECTS: usize = 1_000_000;
/// The longest corridor.
pub const MAX_CORRIDOR: usize = 64;
/// The most placement attempts per object.
pub const MAX_ATTEMPTS: usize = 10_000_000;
/// The most room types (contexts are `i8`).
pub const MAX_ROOM_TYPES: usize = i8::MAX as usize;

/// `value` as a `usize` if it lies in `[low, high]`, else an error naming it.
fn in_range(name: &str, value: i64, low: usize, high: usize) -> Result<usize> {
    match usize::try_from(value) {
        Ok(v) if (low..=high).contains(&v) => Ok(v),
        _ => Err(core_err!(
            InvalidParameter,
            "{name} must be in [{low}, {high}], got {value}"
        )),
    }
}

/// A room type's name as Python prints it (`'y'`).
fn quoted(name: &str) -> String {
    format!("'{}'", name.replace('\\', "\\\\").replace('\'', "\\'"))
}

/// The rooms world's parameters.
#[derive(Clone, Debug)]
pub struct RoomsSpec {
    pub size: usize,
    pub corridor_length: usize,
    /// One list of shapes per room type; the index is the context value.
    pub object_sets: Vec<Vec<Shape>>,
    /// The room types' names, used in messages.
    pub type_names: Vec<String>,
    pub n_objects: usize,
    pub max_attempts: usize,
}

impl RoomsSpec {
    /// Check every parameter (ranges as the caller gave them, so a negative
    /// value is named as such) and that every object keeps a free cell to
    /// every wall of a room.
    pub fn new(
        size: i64,
        corridor_length: i64,
        object_sets: Vec<Vec<Shape>>,
        type_names: Vec<String>,
        n_objects: i64,
        max_attempts: i64,
    ) -> Result<Self> {
        let size = in_range("size", size, 7, MAX_ROOM_SIZE)?;
        let n_objects = in_range("n_objects", n_objects, 0, MAX_OBJECTS)?;
        let corridor_length = in_range("corridor_length", corridor_length, 1, MAX_CORRIDOR)?;
        let max_attempts = in_range("max_attempts", max_attempts, 1, MAX_ATTEMPTS)?;
        if object_sets.is_empty() || object_sets.len() > MAX_ROOM_TYPES {
            return Err(core_err!(
                InvalidParameter,
                "object_sets must name 1 to {MAX_ROOM_TYPES} room types, got {}",
                object_sets.len()
            ));
        }
        if type_names.len() != object_sets.len() {
            return Err(core_err!(
                InvalidParameter,
                "type_names has {} names for {} room types",
                type_names.len(),
                object_sets.len()
            ));
        }
        for (shapes, name) in object_sets.iter().zip(&type_names) {
            if shapes.is_empty() {
                return Err(core_err!(
                    World,
                    "room type {} has no object shape",
                    quoted(name)
                ));
            }
            for s in shapes {
                if size < 4 + s.height || size < 4 + s.width {
                    return Err(core_err!(
                        World,
                        "object {} of room type {} ({}x{}) does not fit in a room of size \
                         {size}: objects must keep a free cell to every wall",
                        s.ascii_repr(),
                        quoted(name),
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
            type_names,
            n_objects,
            max_attempts,
        })
    }

    /// A room type as messages name it: `0 ('y')`.
    pub fn type_label(&self, room_type: usize) -> String {
        match self.type_names.get(room_type) {
            Some(name) => format!("{room_type} ({})", quoted(name)),
            None => room_type.to_string(),
        }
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
    pub fn base_grid(&self) -> Result<Grid> {
        let (h, w, s) = (self.height(), self.width(), self.size);
        let what = format!("the occupancy of a {h}x{w} map");
        let mut occupied = alloc::vec_filled(h * w, true, &what)?;
        for r in 1..s - 1 {
            occupied[r * w + 1..r * w + s - 1].fill(false);
        }
        let (door_r, door_c) = self.door();
        for r in door_r..=door_r + self.corridor_length {
            occupied[r * w + door_c] = false;
        }
        Ok(Grid {
            height: h,
            width: w,
            occupied,
        })
    }

    /// Contexts for a room of `room_type`: the type inside, -1 elsewhere.
    pub fn contexts(&self, room_type: i8) -> Result<Vec<i8>> {
        let (h, w, s) = (self.height(), self.width(), self.size);
        let what = format!("the contexts of a {h}x{w} map");
        let mut ctx = alloc::vec_filled(h * w, -1i8, &what)?;
        for r in 1..s - 1 {
            ctx[r * w + 1..r * w + s - 1].fill(room_type);
        }
        Ok(ctx)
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
        let Some(shapes) = self.object_sets.get(room_type) else {
            return Err(self.room_type_error(room_type));
        };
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
                    World,
                    "could not place object {} of {} in a room of type {} after {} \
                     attempts: the object set does not fit in a room of size {s} (use fewer or \
                     smaller objects, a larger room, or more attempts)",
                    object + 1,
                    self.n_objects,
                    self.type_label(room_type),
                    self.max_attempts
                ));
            }
        }
        Ok(())
    }

    fn room_type_error(&self, room_type: usize) -> crate::CoreError {
        core_err!(
            InvalidParameter,
            "room_type must be in [0, {}], got {room_type}",
            self.object_sets.len() - 1
        )
    }

    /// One room of `room_type` generated with a fresh generator seeded by
    /// `seed` (no room-type draw): the occupancy of the whole map, row-major.
    pub fn sample_room(&self, room_type: usize, seed: u64) -> Result<Vec<bool>> {
        if room_type >= self.object_sets.len() {
            return Err(self.room_type_error(room_type));
        }
        let mut grid = self.base_grid()?;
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

    fn names() -> Vec<String> {
        vec!["y".into(), "s".into()]
    }

    #[test]
    fn objects_never_touch_each_other_or_walls() {
        let spec = RoomsSpec::new(50, 3, y_and_s(), names(), 20, 1000).unwrap();
        for seed in 0..20 {
            let occ = spec.sample_room((seed % 2) as usize, seed).unwrap();
            let base = spec.base_grid().unwrap().occupied;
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
        let spec = RoomsSpec::new(8, 3, y_and_s(), names(), 50, 100).unwrap();
        let err = spec.sample_room(0, 0).unwrap_err();
        assert!(
            err.to_string()
                .contains("in a room of type 0 ('y') after 100 attempts"),
            "{err}"
        );
        assert!(matches!(err, crate::CoreError::World(_)));
    }

    #[test]
    fn too_large_shape_is_rejected() {
        let big = Shape::from_mask(5, 1, &[true; 5]).unwrap();
        let err = RoomsSpec::new(8, 3, vec![vec![big]], vec!["big".into()], 1, 10).unwrap_err();
        assert_eq!(
            err.to_string(),
            "object '#\\n#\\n#\\n#\\n#' of room type 'big' (5x1) does not fit in a room of \
             size 8: objects must keep a free cell to every wall"
        );
    }

    #[test]
    fn ranges_are_checked_with_the_values_given() {
        let err = |size, corr, n, att| {
            RoomsSpec::new(size, corr, y_and_s(), names(), n, att)
                .unwrap_err()
                .to_string()
        };
        assert_eq!(err(6, 3, 1, 1), "size must be in [7, 32703], got 6");
        assert_eq!(
            err(50, 0, 1, 1),
            "corridor_length must be in [1, 64], got 0"
        );
        assert_eq!(
            err(50, 3, -1, 1),
            "n_objects must be in [0, 1000000], got -1"
        );
        assert_eq!(
            err(50, 3, 1, 10_000_001),
            "max_attempts must be in [1, 10000000], got 10000001"
        );
        let no_shape = RoomsSpec::new(50, 3, vec![vec![]], vec!["e".into()], 1, 1).unwrap_err();
        assert_eq!(no_shape.to_string(), "room type 'e' has no object shape");
        let spec = RoomsSpec::new(50, 3, y_and_s(), names(), 1, 1).unwrap();
        assert_eq!(
            spec.sample_room(2, 0).unwrap_err().to_string(),
            "room_type must be in [0, 1], got 2"
        );
    }
}
