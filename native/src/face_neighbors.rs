//! The face-neighbour array of every cell and the list of external faces (section 3.1).
//!
//! A cell's entry for a face holds the cell across that face, or the cell's own index
//! when the face is on the boundary. The paper finds a face's neighbour by scanning the
//! `Use_Set` of one of its vertices; here the (cell, face) slots are instead grouped by
//! their face's smallest vertex (a counting sort over vertices) and each small group is
//! sorted by face key, so every face is matched once, in parallel, without the `Use_Set`
//! (which the methods then need only for degenerate rays).
//!
//! The grouped slots are a temporary as large as the face-neighbour array itself, so they
//! are grouped in `BATCHES` ranges of smallest vertex, one after another (issue #14): the
//! build's peak holds a fraction of them.

use crate::cell_types::CellType;
use crate::cells::Cells;
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::{AtomicU32, AtomicUsize, Ordering};

/// Ranges of smallest vertex grouped one after another, of about equal numbers of slots:
/// the grouped temporary is a quarter of the face-neighbour array, for three more passes
/// over the cells, each skipping most cells whole (see `for_each_face`). Measured on
/// 8.4M tets: peak 402 MiB with 4 batches, 433 with 2, 925 before adoption and batches;
/// on 3e5 tets (callgrind, one thread) the build runs 16% more instructions than one
/// batch (10% with 2).
const BATCHES: usize = 4;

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

/// Calls `visit(slot, v)` for every (cell, face) slot in slot order whose face's smallest
/// vertex `v` is in `range`.
fn for_each_face(cells: &Cells, range: Range<u32>, mut visit: impl FnMut(usize, u32)) {
    let mut visit_cell = |c: usize, kind: CellType, verts: &[u32]| {
        // A face's smallest vertex lies between the cell's smallest and its largest: a
        // cell entirely outside the range has no face to visit, found without its faces.
        let (lo, hi) = verts.iter().fold((u32::MAX, 0), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        if hi < range.start || lo >= range.end {
            return;
        }
        let base = cells.face_base(c);
        for (f, face) in kind.faces().iter().enumerate() {
            let v = face.iter().fold(u32::MAX, |v, &i| v.min(verts[i]));
            if range.contains(&v) {
                visit(base + f, v);
            }
        }
    };
    if cells.is_mixed() {
        for c in 0..cells.len() {
            visit_cell(c, cells.kind(c), cells.vertices(c));
        }
    } else {
        // One type: the cells are fixed-size chunks of the connectivity, read without a
        // lookup per cell (the batches pass over every cell, see `BATCHES`).
        let kind = cells.kind(0);
        for (c, verts) in cells.connectivity().chunks_exact(kind.vertex_count()).enumerate() {
            visit_cell(c, kind, verts);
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
        for_each_face(cells, 0..n_points as u32, |_, v| offsets[v as usize + 1] += 1);
        for v in 0..n_points {
            offsets[v + 1] += offsets[v];
        }
        // Each slot is in exactly one group, so the groups write disjoint entries.
        let neighbors: Vec<AtomicU32> = (0..cells.face_slots()).map(|_| AtomicU32::new(0)).collect();
        let non_manifold = AtomicUsize::new(0);
        let total = cells.face_slots() as u64;
        let mut start = 0;
        for b in 1..=BATCHES {
            // The first vertex whose group starts at or past b / BATCHES of the slots.
            let end = if b == BATCHES { n_points } else { offsets.partition_point(|&o| (o as u64) * (BATCHES as u64) < b as u64 * total) };
            let end = end.max(start);
            let base = offsets[start];
            let mut fill: Vec<u32> = offsets[start..end].iter().map(|&o| o - base).collect();
            let mut grouped = vec![0u32; (offsets[end] - base) as usize];
            for_each_face(cells, start as u32..end as u32, |slot, v| {
                let at = &mut fill[v as usize - start];
                grouped[*at as usize] = slot as u32;
                *at += 1;
            });
            drop(fill);
            (start..end).into_par_iter().with_min_len(1 << 12).for_each_init(Vec::new, |keyed: &mut Vec<u128>, v| {
                let group = &grouped[(offsets[v] - base) as usize..(offsets[v + 1] - base) as usize];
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
            start = end;
        }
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
