//! Occupancy maps, the two observation models and the per-cell tables the
//! walk reads in its hot loop.

use crate::alloc::{self, bytes_of};
use crate::{core_err, Result, MAX_SIDE};

/// What the robot observes at a cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Observation {
    /// The 3x3 occupancy around the robot as a 9-bit code (bit `3*(dr+1)+(dc+1)`).
    Neighborhood,
    /// One id per free cell (see [`PositionIds`]).
    Position,
}

impl Observation {
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "neighborhood" => Ok(Self::Neighborhood),
            "position" => Ok(Self::Position),
            other => Err(core_err!(
                InvalidParameter,
                "unknown observation model {other:?}; use \"neighborhood\" or \"position\""
            )),
        }
    }
}

/// How `"position"` observations are numbered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PositionIds {
    /// Rank of the free cell in row-major order (static maps).
    FreeCellRank,
    /// The cell index `r * W + c` (the rooms world, whose free cells change).
    CellIndex,
}

/// The four moves in their fixed order: up, down, left, right.
pub const MOVES: [(isize, isize); 4] = [(-1, 0), (1, 0), (0, -1), (0, 1)];

/// A rectangular occupancy map; cell `(r, c)` has index `r * width + c`.
#[derive(Clone, Debug)]
pub struct Grid {
    pub height: usize,
    pub width: usize,
    /// `true` where the cell is occupied (a wall or an object).
    pub occupied: Vec<bool>,
}

impl Grid {
    /// A map from row-major occupancy; every border cell must be occupied, so
    /// the walk never needs bounds checks.
    pub fn new(height: usize, width: usize, occupied: Vec<bool>) -> Result<Self> {
        Self::validate(height, width, &occupied)?;
        Ok(Self {
            height,
            width,
            occupied,
        })
    }

    /// The checks of [`Grid::new`] without building a map: sides in
    /// `3..=MAX_SIDE`, `height * width` cells, walls all around (the first
    /// free border cell is named), at least one free cell.
    pub fn validate(height: usize, width: usize, occupied: &[bool]) -> Result<()> {
        check_sides(height, width)?;
        if occupied.len() != height * width {
            return Err(core_err!(
                World,
                "layout has {} cells, expected {height}x{width} = {}",
                occupied.len(),
                height * width
            ));
        }
        for (i, &occ) in occupied.iter().enumerate() {
            let (r, c) = (i / width, i % width);
            let on_border = r == 0 || c == 0 || r == height - 1 || c == width - 1;
            if on_border && !occ {
                return Err(core_err!(
                    World,
                    "the map needs walls all around: cell (row {r}, column {c}) on the border is free"
                ));
            }
        }
        if occupied.iter().all(|&o| o) {
            return Err(core_err!(World, "the map has no free cell"));
        }
        Ok(())
    }

    #[inline]
    pub fn index(&self, r: usize, c: usize) -> usize {
        r * self.width + c
    }

    #[inline]
    pub fn is_occupied(&self, r: usize, c: usize) -> bool {
        self.occupied[self.index(r, c)]
    }

    /// Occupancy of `(r + dr, c + dc)`; outside the map counts as occupied.
    fn occupied_at(&self, r: usize, c: usize, dr: isize, dc: isize) -> bool {
        let (rr, cc) = (r as isize + dr, c as isize + dc);
        if rr < 0 || cc < 0 || rr >= self.height as isize || cc >= self.width as isize {
            return true;
        }
        self.is_occupied(rr as usize, cc as usize)
    }

    /// The 9-bit neighbourhood code of cell `(r, c)`.
    pub fn neighborhood_code(&self, r: usize, c: usize) -> u16 {
        let mut code = 0u16;
        for dr in -1..=1isize {
            for dc in -1..=1isize {
                if self.occupied_at(r, c, dr, dc) {
                    code |= 1 << ((dr + 1) * 3 + (dc + 1));
                }
            }
        }
        code
    }

    /// Number of free cells.
    pub fn n_free(&self) -> usize {
        self.occupied.iter().filter(|&&o| !o).count()
    }

    /// The free cell of the given rank in row-major order.
    pub fn free_cell(&self, rank: usize) -> Option<usize> {
        self.occupied
            .iter()
            .enumerate()
            .filter(|(_, &o)| !o)
            .nth(rank)
            .map(|(i, _)| i)
    }
}

/// Sides of a map: each in `3..=MAX_SIDE`.
pub fn check_sides(height: usize, width: usize) -> Result<()> {
    if height < 3 || width < 3 {
        return Err(core_err!(
            World,
            "layout must be at least 3x3, got {height}x{width}"
        ));
    }
    if height > MAX_SIDE || width > MAX_SIDE {
        return Err(core_err!(
            World,
            "layout sides must be at most {MAX_SIDE}, got {height}x{width}"
        ));
    }
    Ok(())
}

/// Contexts per cell (row-major, `width` columns): each in `[-1, 127]`; the
/// first offending cell is named.
pub fn check_contexts(width: usize, contexts: &[i8]) -> Result<()> {
    match contexts.iter().position(|&c| c < -1) {
        Some(i) => Err(core_err!(
            World,
            "contexts must lie in [-1, 127]; cell (row {}, column {}) has {}",
            i / width.max(1),
            i % width.max(1),
            contexts[i]
        )),
        None => Ok(()),
    }
}

/// The memory the walk's tables of an `height` x `width` map take
/// (occupancy, contexts, the cell table), or a capacity error when it
/// cannot be had; checked before anything is allocated.
pub fn ensure_map_fits(height: usize, width: usize) -> Result<()> {
    let per_cell = std::mem::size_of::<Cell>() + 2;
    alloc::ensure_available(
        bytes_of(height, width) * per_cell as u128,
        &format!("the tables of a {height}x{width} map ({per_cell} bytes per cell)"),
    )
}

/// Everything the walk reads at one cell, packed into 16 bytes so the hot
/// loop's dependent chain (cell -> draw -> next cell) touches one cache line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(C, align(16))]
pub struct Cell {
    /// The valid moves' index offsets, four `i16` packed little-end first.
    pub deltas: u64,
    pub observation: u16,
    pub row: i16,
    pub col: i16,
    pub context: i8,
    /// `8 * (number of valid moves - 1)`: where the walk finds this cell's
    /// draw among the four precomputed ones (`walk::move_offsets`). A cell
    /// without a free neighbour has one move, offset 0 ("stay").
    pub choice_shift: u8,
}

impl Cell {
    /// Number of valid moves (1 to 4).
    pub fn n_moves(&self) -> u32 {
        u32::from(self.choice_shift / 8) + 1
    }

    /// The index offset of the `k`-th valid move.
    #[inline(always)]
    pub fn delta(&self, k: u32) -> isize {
        (self.deltas >> (16 * k)) as i16 as isize
    }
}

/// The per-cell tables of a map, precomputed.
#[derive(Clone, Debug)]
pub struct CellTables {
    pub cells: Vec<Cell>,
}

impl CellTables {
    /// Tables for every cell of `grid`. `contexts` is per cell (row-major).
    pub fn new(grid: &Grid, contexts: Vec<i8>, obs: Observation, ids: PositionIds) -> Result<Self> {
        if contexts.len() != grid.occupied.len() {
            return Err(core_err!(
                World,
                "contexts have {} cells, the map has {}",
                contexts.len(),
                grid.occupied.len()
            ));
        }
        if obs == Observation::Position {
            let n_ids = match ids {
                PositionIds::FreeCellRank => grid.n_free(),
                PositionIds::CellIndex => grid.occupied.len(),
            };
            if n_ids > u16::MAX as usize + 1 {
                return Err(core_err!(
                    World,
                    "\"position\" observations are uint16: this map needs {n_ids} ids (at most 65536)"
                ));
            }
        }
        let what = format!("the cell table of a {}x{} map", grid.height, grid.width);
        let mut cells = alloc::vec_filled(grid.occupied.len(), Cell::default(), &what)?;
        for (i, cell) in cells.iter_mut().enumerate() {
            cell.row = (i / grid.width) as i16;
            cell.col = (i % grid.width) as i16;
            cell.context = contexts[i];
        }
        let mut tables = Self { cells };
        tables.refresh_rows(grid, obs, ids, 0, grid.height);
        Ok(tables)
    }

    /// Set the context of the rows `r0..r1`, columns `c0..c1`.
    pub fn set_context(
        &mut self,
        width: usize,
        rows: (usize, usize),
        cols: (usize, usize),
        ctx: i8,
    ) {
        for r in rows.0..rows.1 {
            for cell in &mut self.cells[r * width + cols.0..r * width + cols.1] {
                cell.context = ctx;
            }
        }
    }

    /// Recompute observations and moves of the rows `r0..r1` after the
    /// occupancy there (or in the adjacent rows) changed.
    pub fn refresh_rows(
        &mut self,
        grid: &Grid,
        obs: Observation,
        ids: PositionIds,
        r0: usize,
        r1: usize,
    ) {
        let w = grid.width as isize;
        let mut rank = grid.occupied[..r0 * grid.width]
            .iter()
            .filter(|&&o| !o)
            .count();
        for r in r0..r1 {
            for c in 0..grid.width {
                let i = grid.index(r, c);
                let cell = &mut self.cells[i];
                if grid.occupied[i] {
                    (cell.observation, cell.choice_shift, cell.deltas) = (u16::MAX, 0, 0);
                    continue;
                }
                cell.observation = match (obs, ids) {
                    (Observation::Neighborhood, _) => grid.neighborhood_code(r, c),
                    (Observation::Position, PositionIds::CellIndex) => i as u16,
                    (Observation::Position, PositionIds::FreeCellRank) => rank as u16,
                };
                rank += 1;
                let (mut n, mut deltas) = (0u32, 0u64);
                for (dr, dc) in MOVES {
                    // Border cells are walls, so a free cell's neighbours are in the map.
                    let d = dr * w + dc;
                    if !grid.occupied[(i as isize + d) as usize] {
                        deltas |= u64::from(d as i16 as u16) << (16 * n);
                        n += 1;
                    }
                }
                // No free neighbour: one move, offset 0 (the robot stays; still one draw).
                cell.choice_shift = (8 * (n.max(1) - 1)) as u8;
                cell.deltas = deltas;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(text: &str) -> Grid {
        let rows: Vec<&str> = text.lines().collect();
        let occ = rows
            .iter()
            .flat_map(|r| r.chars().map(|ch| ch == '#'))
            .collect();
        Grid::new(rows.len(), rows[0].len(), occ).unwrap()
    }

    #[test]
    fn neighborhood_bits_follow_documented_order() {
        let g = grid("#####\n#...#\n#...#\n#...#\n#####");
        // Top-left free cell (1,1): NW, N, NE, W, SW occupied -> bits 0,1,2,3,6.
        assert_eq!(g.neighborhood_code(1, 1), 0b0_0100_1111);
        // Centre (2,2): nothing around.
        assert_eq!(g.neighborhood_code(2, 2), 0);
        // Bottom-right (3,3): NE, E, SW, S, SE -> bits 2,5,6,7,8.
        assert_eq!(g.neighborhood_code(3, 3), 0b1_1110_0100);
    }

    #[test]
    fn free_border_cell_is_rejected() {
        let occ = vec![true, false, true, true, false, true, true, true, true];
        let err = Grid::new(3, 3, occ).unwrap_err();
        assert!(err.to_string().contains("(row 0, column 1)"), "{err}");
        assert!(matches!(err, crate::CoreError::World(_)));
    }

    #[test]
    fn isolated_cell_stays() {
        let g = grid("###\n#.#\n###");
        let t = CellTables::new(
            &g,
            vec![0; 9],
            Observation::Neighborhood,
            PositionIds::FreeCellRank,
        )
        .unwrap();
        assert_eq!(t.cells[4].n_moves(), 1);
        assert_eq!(t.cells[4].delta(0), 0);
        assert_eq!(t.cells[4].observation, 0b1_1110_1111);
    }

    #[test]
    fn position_ids_are_free_cell_ranks() {
        let g = grid("####\n#..#\n#.##\n####");
        let t = CellTables::new(
            &g,
            vec![0; 16],
            Observation::Position,
            PositionIds::FreeCellRank,
        )
        .unwrap();
        assert_eq!(t.cells[5].observation, 0);
        assert_eq!(t.cells[6].observation, 1);
        assert_eq!(t.cells[9].observation, 2);
        // (1,1) can move right (+1) and down (+4), in that order: down first.
        assert_eq!(
            (
                t.cells[5].n_moves(),
                t.cells[5].delta(0),
                t.cells[5].delta(1)
            ),
            (2, 4, 1)
        );
    }
}
