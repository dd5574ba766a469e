//! The face-neighbour array of every cell and the list of external faces (section 3.1).
//!
//! A cell's entry for a face holds the cell across that face, or the cell's own index
//! when the face is on the boundary. Neighbours are found by scanning the `Use_Set` of
//! one vertex of the face, as the paper does, so no face table is ever built.

use crate::cells::Cells;
use crate::use_set::UseSet;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// An external face: the cell it bounds, the face's index within that cell, and which of
/// its sides faces out of the volume.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C)]
pub struct BoundaryFace {
    pub cell: u32,
    pub face: u8,
    pub facing: Facing,
}

/// Which side of an external face looks out of the volume. A cell of positive volume is
/// oriented so that its faces point out (`Outward`); a flat cell has no orientation, and
/// its external face points out the side away from the real cells it lies on (`Inward`
/// when that is against the face's vertex order), or, where no real cell tells, either
/// way (`Both`: a ray crossing it either way may be entering).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Facing {
    Outward,
    Inward,
    Both,
}

pub struct FaceNeighbors {
    /// Indexed by `cells.face_base(c) + face`.
    pub neighbors: Vec<u32>,
    /// Faces shared by more than two cells (a non-manifold join); the first other cell wins.
    pub non_manifold: usize,
}

/// Sorted global vertices of a face, padded with `u32::MAX` (faces have 3 or 4 vertices).
fn face_key(verts: &[u32], face: &[usize]) -> [u32; 4] {
    let mut key = [u32::MAX; 4];
    for (k, &i) in face.iter().enumerate() {
        key[k] = verts[i];
    }
    key.sort_unstable();
    key
}

fn has_face(cells: &Cells, c: usize, key: &[u32; 4]) -> bool {
    let verts = cells.vertices(c);
    // A triangle's key ends in padding and a quad's does not, so keys of different face
    // kinds never compare equal.
    cells.kind(c).faces().iter().any(|f| face_key(verts, f) == *key)
}

impl FaceNeighbors {
    pub fn build(cells: &Cells, use_set: &UseSet) -> FaceNeighbors {
        let non_manifold = AtomicUsize::new(0);
        // One parallel pass over the (cell, face) slots, collected straight into the array.
        let neighbors = (0..cells.face_slots())
            .into_par_iter()
            .map(|slot| {
                let (c, f) = cells.slot_owner(slot);
                let verts = cells.vertices(c);
                let face = cells.kind(c).faces()[f];
                let key = face_key(verts, face);
                // Scan the smallest Use_Set among the face's vertices.
                let pivot = face.iter().map(|&i| verts[i]).min_by_key(|&v| use_set.of(v).len()).unwrap_or(verts[0]);
                let mut found = c as u32;
                for &d in use_set.of(pivot) {
                    if d as usize != c && has_face(cells, d as usize, &key) {
                        if found == c as u32 {
                            found = d;
                        } else {
                            non_manifold.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                }
                found
            })
            .collect();
        FaceNeighbors { neighbors, non_manifold: non_manifold.into_inner() }
    }

    #[inline]
    pub fn across(&self, cells: &Cells, c: usize, face: usize) -> u32 {
        self.neighbors[cells.face_base(c) + face]
    }

    /// The external faces, in cell order.
    pub fn boundary_faces(&self, cells: &Cells) -> Vec<BoundaryFace> {
        let mut out = Vec::new();
        for c in 0..cells.len() {
            for f in 0..cells.kind(c).face_count() {
                if self.across(cells, c, f) == c as u32 {
                    out.push(BoundaryFace { cell: c as u32, face: f as u8, facing: Facing::Outward });
                }
            }
        }
        out
    }

    pub fn bytes(&self) -> usize {
        self.neighbors.len() * 4
    }
}
