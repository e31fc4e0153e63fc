//! A 2-D grid of square columns over xy, for neighbour queries within a
//! fixed reach: a point's neighbours lie in its 3 x 3 columns when the side
//! is at least the reach.

/// Columns per axis at most: a cloud kilometres wide gets wider columns,
/// never a larger grid.
const MAX_COLUMNS: f64 = 1024.0;

/// A 2-D grid of square columns over a box, at least `side` wide and at
/// most [`MAX_COLUMNS`] per axis.
pub(crate) struct Columns {
    lo: [f64; 2],
    side: f64,
    pub(crate) nx: usize,
    pub(crate) ny: usize,
}

impl Columns {
    pub(crate) fn new(lo: [f64; 2], hi: [f64; 2], side: f64) -> Columns {
        let side = side.max((hi[0] - lo[0]).max(hi[1] - lo[1]) / MAX_COLUMNS);
        let nx = ((hi[0] - lo[0]) / side) as usize + 1;
        let ny = ((hi[1] - lo[1]) / side) as usize + 1;
        Columns { lo, side, nx, ny }
    }

    /// The column of `p`, clamped into the grid.
    pub(crate) fn of(&self, p: &[f32; 3]) -> (usize, usize) {
        let cx = (((p[0] as f64 - self.lo[0]) / self.side).max(0.0) as usize).min(self.nx - 1);
        let cy = (((p[1] as f64 - self.lo[1]) / self.side).max(0.0) as usize).min(self.ny - 1);
        (cx, cy)
    }

    pub(crate) fn index(&self, p: &[f32; 3]) -> usize {
        let (cx, cy) = self.of(p);
        cx * self.ny + cy
    }

    /// Counting sort of `items` by the column of `at(item)`: `(start,
    /// sorted)`, column `c` holding `sorted[start[c]..start[c + 1]]`.
    pub(crate) fn sort<T: Copy>(&self, items: &[T], at: impl Fn(&T) -> [f32; 3]) -> (Vec<u32>, Vec<T>) {
        let n = self.nx * self.ny;
        let cols: Vec<u32> = items.iter().map(|t| self.index(&at(t)) as u32).collect();
        let mut start = vec![0u32; n + 1];
        for &c in &cols {
            start[c as usize + 1] += 1;
        }
        for c in 0..n {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut sorted = items.to_vec();
        for (t, &c) in items.iter().zip(&cols) {
            sorted[fill[c as usize] as usize] = *t;
            fill[c as usize] += 1;
        }
        (start, sorted)
    }

    /// The 3 x 3 columns around `p`, as one `(first, last)` column range per
    /// grid row (columns of a row are contiguous).
    pub(crate) fn neighbourhood(&self, p: &[f32; 3]) -> impl Iterator<Item = (usize, usize)> + '_ {
        let (cx, cy) = self.of(p);
        let (y0, y1) = (cy.saturating_sub(1), (cy + 1).min(self.ny - 1));
        (cx.saturating_sub(1)..=(cx + 1).min(self.nx - 1)).map(move |x| (x * self.ny + y0, x * self.ny + y1))
    }
}
