//! Occupancy maps, the two observation models and the per-cell tables the
//! walk reads in its hot loop.

use crate::{core_err, Result};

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
        if height < 3 || width < 3 {
            return Err(core_err!("a map must be at least 3x3, got {height}x{width}"));
        }
        if height > i16::MAX as usize || width > i16::MAX as usize {
            return Err(core_err!("map sides must be at most {}", i16::MAX));
        }
        if occupied.len() != height * width {
            return Err(core_err!(
                "occupancy has {} cells, expected {height}x{width}",
                occupied.len()
            ));
        }
        let grid = Self { height, width, occupied };
        for r in 0..height {
            for c in 0..width {
                let on_border = r == 0 || c == 0 || r == height - 1 || c == width - 1;
                if on_border && !grid.is_occupied(r, c) {
                    return Err(core_err!(
                        "the map needs walls all around: cell (row {r}, column {c}) on the border is free"
                    ));
                }
            }
        }
        if grid.occupied.iter().all(|&o| o) {
            return Err(core_err!("the map has no free cell"));
        }
        Ok(grid)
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

/// The valid moves of one cell as index offsets; a cell without a free
/// neighbour gets the single move "stay", so the walk never branches on it.
#[derive(Clone, Copy, Debug, Default)]
pub struct Moves {
    pub n: u32,
    pub delta: [isize; 4],
}

/// Everything the walk records or reads per cell, precomputed.
#[derive(Clone, Debug)]
pub struct CellTables {
    pub observation: Vec<u16>,
    pub context: Vec<i8>,
    pub moves: Vec<Moves>,
    /// `(row, column)` of each cell, ready to copy into the output.
    pub row_col: Vec<[i16; 2]>,
}

impl CellTables {
    /// Tables for every cell of `grid`. `contexts` is per cell (row-major).
    pub fn new(grid: &Grid, contexts: Vec<i8>, obs: Observation, ids: PositionIds) -> Result<Self> {
        if contexts.len() != grid.occupied.len() {
            return Err(core_err!(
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
                    "\"position\" observations are uint16: this map needs {n_ids} ids (at most 65536)"
                ));
            }
        }
        let n = grid.occupied.len();
        let mut row_col = Vec::with_capacity(n);
        for r in 0..grid.height {
            for c in 0..grid.width {
                row_col.push([r as i16, c as i16]);
            }
        }
        let mut tables = Self {
            observation: vec![0; n],
            context: contexts,
            moves: vec![Moves::default(); n],
            row_col,
        };
        tables.refresh_rows(grid, obs, ids, 0, grid.height);
        Ok(tables)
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
        let mut rank = match (obs, ids) {
            (Observation::Position, PositionIds::FreeCellRank) => {
                grid.occupied[..r0 * grid.width].iter().filter(|&&o| !o).count()
            }
            _ => 0,
        };
        for r in r0..r1 {
            for c in 0..grid.width {
                let i = grid.index(r, c);
                if grid.occupied[i] {
                    self.observation[i] = u16::MAX;
                    self.moves[i] = Moves { n: 1, delta: [0; 4] };
                    continue;
                }
                self.observation[i] = match (obs, ids) {
                    (Observation::Neighborhood, _) => grid.neighborhood_code(r, c),
                    (Observation::Position, PositionIds::CellIndex) => i as u16,
                    (Observation::Position, PositionIds::FreeCellRank) => {
                        rank += 1;
                        (rank - 1) as u16
                    }
                };
                let mut m = Moves::default();
                for (dr, dc) in MOVES {
                    // Border cells are walls, so a free cell's neighbours are in the map.
                    let j = (i as isize + dr * w + dc) as usize;
                    if !grid.occupied[j] {
                        m.delta[m.n as usize] = dr * w + dc;
                        m.n += 1;
                    }
                }
                if m.n == 0 {
                    m.n = 1; // no free neighbour: the robot stays (still one draw)
                }
                self.moves[i] = m;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(text: &str) -> Grid {
        let rows: Vec<&str> = text.lines().collect();
        let occ = rows.iter().flat_map(|r| r.chars().map(|ch| ch == '#')).collect();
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
        assert!(err.0.contains("border"), "{err}");
    }

    #[test]
    fn isolated_cell_stays() {
        let g = grid("###\n#.#\n###");
        let t = CellTables::new(&g, vec![0; 9], Observation::Neighborhood, PositionIds::FreeCellRank)
            .unwrap();
        assert_eq!(t.moves[4].n, 1);
        assert_eq!(t.moves[4].delta[0], 0);
        assert_eq!(t.observation[4], 0b1_1110_1111);
    }

    #[test]
    fn position_ids_are_free_cell_ranks() {
        let g = grid("####\n#..#\n#.##\n####");
        let t = CellTables::new(&g, vec![0; 16], Observation::Position, PositionIds::FreeCellRank)
            .unwrap();
        assert_eq!(t.observation[5], 0);
        assert_eq!(t.observation[6], 1);
        assert_eq!(t.observation[9], 2);
    }
}
