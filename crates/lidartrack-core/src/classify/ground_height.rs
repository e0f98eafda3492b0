//! Where the ground is under a segment: the mean height of the scan's ground returns in a coarse
//! grid around the sensor (sensor frame, metres). In: a scan's points and its ground mask. Out:
//! the ground height under a position, from the nearest cells that hold ground. A segment's
//! height above it tells a standing person from a piece of façade or canopy of the same size.

use crate::types::Point;

/// Grid cell size, metres: coarse enough that most cells around an object hold ground returns,
/// fine enough for a road's camber and a kerb.
const CELL_M: f64 = 2.0;
/// One return in this many is read.
const GROUND_STRIDE: usize = 4;
/// Half the grid's side, cells (±64 m).
const HALF: i64 = 32;
const SIDE: usize = (2 * HALF) as usize;

/// The ground grid of one scan, kept between scans.
#[derive(Debug, Clone, Default)]
pub struct GroundHeight {
    /// Per cell: sum of heights and count of ground returns.
    cells: Vec<(f64, u32)>,
}

impl GroundHeight {
    /// The grid of `points` whose `ground` flag is set (an empty or short mask: no ground).
    pub fn build(&mut self, points: &[Point], ground: &[bool]) {
        self.cells.clear();
        self.cells.resize(SIDE * SIDE, (0.0, 0));
        // Every GROUND_STRIDE-th return: a cell's mean height needs no more.
        for (p, _) in points
            .iter()
            .zip(ground)
            .step_by(GROUND_STRIDE)
            .filter(|(_, &g)| g)
        {
            if let Some(i) = Self::cell(p.x as f64, p.y as f64) {
                let c = &mut self.cells[i];
                c.0 += p.z as f64;
                c.1 += 1;
            }
        }
    }

    fn cell(x: f64, y: f64) -> Option<usize> {
        let (i, j) = (
            (x / CELL_M).floor() as i64 + HALF,
            (y / CELL_M).floor() as i64 + HALF,
        );
        ((0..2 * HALF).contains(&i) && (0..2 * HALF).contains(&j))
            .then(|| (i * 2 * HALF + j) as usize)
    }

    /// The ground height under `(x, y)`: the mean of the ground returns in its cell, else in
    /// the ring of cells around it, out to two cells; `None` when none holds ground.
    pub fn at(&self, x: f64, y: f64) -> Option<f64> {
        if self.cells.is_empty() {
            return None;
        }
        let (ci, cj) = (
            (x / CELL_M).floor() as i64 + HALF,
            (y / CELL_M).floor() as i64 + HALF,
        );
        for r in 0..=2i64 {
            let (mut sum, mut n) = (0.0, 0u32);
            for i in ci - r..=ci + r {
                for j in cj - r..=cj + r {
                    let on_ring = (i - ci).abs() == r || (j - cj).abs() == r;
                    if !on_ring || !(0..2 * HALF).contains(&i) || !(0..2 * HALF).contains(&j) {
                        continue;
                    }
                    let c = self.cells[(i * 2 * HALF + j) as usize];
                    sum += c.0;
                    n += c.1;
                }
            }
            if n > 0 {
                return Some(sum / n as f64);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ground_under_a_point_is_the_mean_of_the_nearest_cell_with_ground() {
        // Each return four times over: the grid reads one in GROUND_STRIDE.
        let one = [
            (Point::from_xyz(1.0, 1.0, -1.8, 0.0), true),
            (Point::from_xyz(1.5, 0.5, -1.6, 0.0), true),
            (Point::from_xyz(1.2, 0.2, 5.0, 0.0), false), // not ground
            (Point::from_xyz(7.0, 1.0, -1.0, 0.0), true),
        ];
        let (pts, mask): (Vec<Point>, Vec<bool>) = one
            .iter()
            .flat_map(|&(p, g)| std::iter::repeat_n((p, g), GROUND_STRIDE))
            .unzip();
        let mut g = GroundHeight::default();
        g.build(&pts, &mask);
        assert!((g.at(0.5, 1.9).unwrap() + 1.7).abs() < 1e-6);
        // Next to the first cell only (cells are 2 m): the ring at distance 1 holds it alone.
        assert!((g.at(3.0, 1.0).unwrap() + 1.7).abs() < 1e-6);
        // Two cells away on the other side: ring 1 is empty, ring 2 holds the first cell.
        assert!((g.at(-3.0, 1.0).unwrap() + 1.7).abs() < 1e-6);
        // Beside the far cell: its ring holds that cell alone, not the nearer first one's.
        assert!((g.at(4.5, 1.0).unwrap() + 1.0).abs() < 1e-6);
        // Both at once in one ring: the mean of all three returns.
        assert!((g.at(3.0, 5.0).unwrap() + 4.4 / 3.0).abs() < 1e-6);
        assert!((g.at(7.9, 0.1).unwrap() + 1.0).abs() < 1e-6);
        assert_eq!(g.at(30.0, 30.0), None);
        g.build(&pts, &[]);
        assert_eq!(g.at(1.0, 1.0), None);
    }
}
