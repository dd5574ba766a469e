//! The face-neighbour array of every cell and the list of external faces (section 3.1).
//!
//! A cell's entry for a face holds the cell across that face, or the cell's own index
//! when the face is on the boundary. The paper finds a face's neighbour by scanning the
//! `Use_Set` of one of its vertices; here the (cell, face) slots are instead grouped by
//! their face's smallest vertex (a counting sort over vertices) and each small group is
//! sorted by face key, so every face is matched once, in parallel, without the `Use_Set`
//! (which the methods then need only for degenerate rays).

use crate::cells::Cells;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, AtomicUsize, Ordering};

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
    // A sorting network of four: the build sorts the key of every (cell, face) slot, and
    // the library sort costs several times more on four elements.
    for (i, j) in [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)] {
        if key[i] > key[j] {
            key.swap(i, j);
        }
    }
    key
}

/// Calls `visit(slot, v)` for every (cell, face) slot in slot order, `v` the face's
/// smallest vertex.
fn for_each_face(cells: &Cells, mut visit: impl FnMut(usize, u32)) {
    for c in 0..cells.len() {
        let verts = cells.vertices(c);
        let base = cells.face_base(c);
        for (f, face) in cells.kind(c).faces().iter().enumerate() {
            visit(base + f, face.iter().fold(u32::MAX, |v, &i| v.min(verts[i])));
        }
    }
}

impl FaceNeighbors {
    /// Matches every face of `cells` (over `n_points` vertices) with the other cells that
    /// have it. Of two or more, the lowest-indexed other cell is the neighbour; each
    /// further one counts in `non_manifold` (once per slot that sees it).
    pub fn build(cells: &Cells, n_points: usize) -> FaceNeighbors {
        // A slot's face key without its first vertex (the group's, the same for all),
        // with the slot below it: sorting these sorts by key, then by slot. A triangle's
        // key ends in padding and a quad's does not, so faces of different kinds never match.
        let sort_key = |slot: u32| {
            let (c, f) = cells.slot_owner(slot as usize);
            let [_, a, b, d] = face_key(cells.vertices(c), cells.kind(c).faces()[f]);
            (a as u128) << 96 | (b as u128) << 64 | (d as u128) << 32 | slot as u128
        };
        // Counting sort of the slots by smallest face vertex: serial, so each group lists
        // its slots in increasing order (cells in increasing order).
        let mut offsets = vec![0u32; n_points + 1];
        for_each_face(cells, |_, v| offsets[v as usize + 1] += 1);
        for v in 0..n_points {
            offsets[v + 1] += offsets[v];
        }
        let mut fill = offsets[..n_points].to_vec();
        let mut grouped = vec![0u32; cells.face_slots()];
        for_each_face(cells, |slot, v| {
            let at = &mut fill[v as usize];
            grouped[*at as usize] = slot as u32;
            *at += 1;
        });
        drop(fill);
        // Each slot is in exactly one group, so the groups write disjoint entries.
        let neighbors: Vec<AtomicU32> = (0..cells.face_slots()).map(|_| AtomicU32::new(0)).collect();
        let non_manifold = AtomicUsize::new(0);
        (0..n_points).into_par_iter().with_min_len(1 << 12).for_each_init(Vec::new, |keyed: &mut Vec<u128>, v| {
            let group = &grouped[offsets[v] as usize..offsets[v + 1] as usize];
            keyed.clear();
            keyed.extend(group.iter().map(|&slot| sort_key(slot)));
            // Within a run of one key, slots and so cells increase.
            keyed.sort_unstable();
            for run in keyed.chunk_by(|a, b| a >> 32 == b >> 32) {
                let slot = |i: usize| run[i] as u32 as usize;
                let cell = |i: usize| cells.slot_owner(slot(i)).0 as u32;
                let first = cell(0);
                let across_first = if run.len() > 1 { cell(1) } else { first };
                neighbors[slot(0)].store(across_first, Ordering::Relaxed);
                for i in 1..run.len() {
                    neighbors[slot(i)].store(first, Ordering::Relaxed);
                }
                if run.len() > 2 {
                    non_manifold.fetch_add(run.len() * (run.len() - 2), Ordering::Relaxed);
                }
            }
        });
        FaceNeighbors { neighbors: neighbors.into_iter().map(AtomicU32::into_inner).collect(), non_manifold: non_manifold.into_inner() }
    }

    #[inline]
    pub fn across(&self, cells: &Cells, c: usize, face: usize) -> u32 {
        self.neighbors[cells.face_base(c) + face]
    }

    /// The external faces, in cell order.
    pub fn boundary_faces(&self, cells: &Cells) -> Vec<BoundaryFace> {
        (0..cells.len())
            .into_par_iter()
            .flat_map_iter(|c| {
                (0..cells.kind(c).face_count())
                    .filter(move |&f| self.across(cells, c, f) == c as u32)
                    .map(move |f| BoundaryFace { cell: c as u32, face: f as u8, facing: Facing::Outward })
            })
            .collect()
    }

    pub fn bytes(&self) -> usize {
        self.neighbors.len() * 4
    }
}
