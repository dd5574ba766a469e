//! The `Use_Set` of every vertex: the cells incident on it (section 3.1, after Farias et
//! al.'s ZSweep), built in O(cells) by a counting pass into one flat array.

use crate::cells::Cells;

pub struct UseSet {
    /// `cells[offsets[v]..offsets[v + 1]]` are the cells using vertex `v`, in increasing order.
    offsets: Vec<u32>,
    cells: Vec<u32>,
}

impl UseSet {
    pub fn build(n_points: usize, cells: &Cells) -> UseSet {
        // First pass: count the cells on every vertex (the paper's int_array).
        let mut offsets = vec![0u32; n_points + 1];
        for &v in cells.connectivity() {
            offsets[v as usize + 1] += 1;
        }
        for v in 0..n_points {
            offsets[v + 1] += offsets[v];
        }
        // Second pass: fill each vertex's slice; visiting cells in order keeps slices sorted.
        let mut fill = offsets.clone();
        let mut flat = vec![0u32; offsets[n_points] as usize];
        for c in 0..cells.len() {
            for &v in cells.vertices(c) {
                flat[fill[v as usize] as usize] = c as u32;
                fill[v as usize] += 1;
            }
        }
        UseSet {
            offsets,
            cells: flat,
        }
    }

    #[inline]
    pub fn of(&self, v: u32) -> &[u32] {
        &self.cells[self.offsets[v as usize] as usize..self.offsets[v as usize + 1] as usize]
    }

    pub fn bytes(&self) -> usize {
        (self.offsets.len() + self.cells.len()) * 4
    }
}
