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
//!
//! The array is kept in one byte a slot (issue #14: the bytes per tetrahedron): a
//! neighbour is stored as its difference from the cell's own index, and the differences
//! a mesh has are few where its cells are numbered along its grid (a generated or
//! structured grid split into tetrahedra has a few dozen: the cells of a hexahedron, and
//! of the next hexahedron along each axis), so each slot's byte indexes a table of them.
//! The rare slot whose difference found no place in the table keeps its neighbour in a
//! sorted exceptions list; a mesh with many such slots (cells numbered in no grid order)
//! keeps the plain array of four bytes a slot instead. Either way `across` gives the same
//! cell, so no image changes: cell order is untouched (a reorder would change the
//! "lowest index on ties" decisions of the march).

use crate::cell_types::CellType;
use crate::cells::Cells;
use crate::huge_pages;
use rayon::prelude::*;
use std::collections::HashMap;
use std::ops::Range;
use std::sync::atomic::{AtomicU32, AtomicU64, AtomicU8, AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};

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

/// The code of a slot whose neighbour is in the exceptions list.
const ESCAPE: u8 = u8::MAX;

/// Table entries a difference may take (every code but `ESCAPE`).
const TABLE: usize = ESCAPE as usize;

/// Entries tried for a difference before its slot is left to the exceptions: bounds the
/// build's cost on a mesh whose differences do not fit the table.
const PROBES: usize = 8;

/// The compact form is kept while at most one slot in this many is an exception: an
/// exception costs the march a binary search and 8 bytes, so beyond this the plain
/// array is both faster and not much larger. Judged on the first batch (see `build`)
/// and again on all slots.
const EXCEPTION_SHARE: usize = 64;

pub struct FaceNeighbors {
    store: Store,
    /// Faces shared by more than two cells (a non-manifold join); the first other cell wins.
    pub non_manifold: usize,
}

/// The neighbour of slot `cells.face_base(c) + face`.
#[allow(clippy::large_enum_variant)] // one per mesh: the kilobyte of its delta table is nothing beside the codes
enum Store {
    /// `c + deltas[codes[slot]]` (wrapping: the difference of two `u32` indices is exact
    /// modulo 2^32), or `exceptions`' entry for the slot where its code is `ESCAPE`.
    Coded {
        codes: Vec<u8>,
        deltas: [u32; TABLE + 1],
        exceptions: Vec<(u32, u32)>,
    },
    /// The neighbour itself.
    Plain(Vec<u32>),
}

impl Store {
    #[inline]
    fn neighbor(&self, cells: &Cells, c: usize, face: usize) -> u32 {
        let slot = cells.face_base(c) + face;
        match self {
            Store::Coded {
                codes,
                deltas,
                exceptions,
            } => match codes[slot] {
                ESCAPE => exception(exceptions, slot),
                code => (c as u32).wrapping_add(deltas[code as usize]),
            },
            Store::Plain(neighbors) => neighbors[slot],
        }
    }

    /// The slots in 2 MB pages: every step reads its cell's.
    fn advise_huge_pages(&self) {
        match self {
            Store::Coded { codes, .. } => huge_pages::advise(codes),
            Store::Plain(neighbors) => huge_pages::advise(neighbors),
        }
    }
}

/// Where the matching writes each slot's neighbour, from every thread at once.
#[allow(clippy::large_enum_variant)] // one per build, as `Store`
enum Sink {
    Coded {
        codes: Vec<AtomicU8>,
        table: DeltaTable,
        exceptions: Mutex<Vec<(u32, u32)>>,
    },
    Plain(Vec<AtomicU32>),
}

impl Sink {
    fn coded(slots: usize) -> Sink {
        Sink::Coded {
            // A slot not yet written reads as an exception not yet listed: `ranked`
            // counts only the slots written.
            codes: (0..slots).map(|_| AtomicU8::new(ESCAPE)).collect(),
            table: DeltaTable::new(),
            // Locked only for a slot whose difference found no code: rare, or the first
            // batch hands the rest to the plain array.
            exceptions: Mutex::new(Vec::new()),
        }
    }

    #[inline(always)]
    fn put(&self, slot: usize, owner: u32, neighbor: u32) {
        match self {
            Sink::Coded {
                codes,
                table,
                exceptions,
            } => table.put(codes, exceptions, slot, owner, neighbor),
            Sink::Plain(neighbors) => neighbors[slot].store(neighbor, Ordering::Relaxed),
        }
    }

    /// The differences of the slots written so far, each with its number of slots, most
    /// slots first and ties by value: a function of the mesh alone, unlike the table the
    /// threads filled (every slot's difference is in the table or with its exception).
    fn ranked(&self, cells: &Cells) -> Vec<(u64, u32)> {
        let Sink::Coded {
            codes,
            table,
            exceptions,
        } = self
        else {
            return Vec::new();
        };
        let histogram = codes
            .par_chunks(1 << 16)
            .fold(
                || [0u64; TABLE + 1],
                |mut h, chunk| {
                    for code in chunk {
                        h[code.load(Ordering::Relaxed) as usize] += 1;
                    }
                    h
                },
            )
            .reduce(
                || [0u64; TABLE + 1],
                |a, b| std::array::from_fn(|i| a[i] + b[i]),
            );
        let deltas = table.deltas();
        let exceptions = exceptions.lock().unwrap_or_else(PoisonError::into_inner);
        let mut escaped: Vec<u32> = exceptions
            .iter()
            .map(|&(slot, neighbor)| {
                neighbor.wrapping_sub(cells.slot_owner(slot as usize).0 as u32)
            })
            .collect();
        escaped.sort_unstable();
        let mut counts: Vec<(u32, u64)> = (0..TABLE)
            .filter(|&at| histogram[at] > 0)
            .map(|at| (deltas[at], histogram[at]))
            .collect();
        counts.extend(
            escaped
                .chunk_by(|a, b| a == b)
                .map(|run| (run[0], run.len() as u64)),
        );
        counts.sort_unstable();
        let mut merged: Vec<(u64, u32)> = counts
            .chunk_by(|a, b| a.0 == b.0)
            .map(|run| (run.iter().map(|e| e.1).sum(), run[0].0))
            .collect();
        merged.sort_unstable_by_key(|&(n, delta)| (std::cmp::Reverse(n), delta));
        merged
    }

    /// The slots the threads' table has left to the exceptions so far.
    fn listed_exceptions(&self) -> usize {
        match self {
            Sink::Coded { exceptions, .. } => exceptions
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .len(),
            Sink::Plain(_) => 0,
        }
    }

    /// Whether the `done` slots written so far, with the table of their `TABLE` most
    /// common differences (`ranked`), would have more exceptions than the compact form keeps.
    fn too_many_exceptions(ranked: &[(u64, u32)], done: usize) -> bool {
        let escaped: u64 = ranked.iter().skip(TABLE).map(|e| e.0).sum();
        escaped as usize * EXCEPTION_SHARE > done
    }

    /// The compact form with the table of the `TABLE` most common differences, coded in
    /// rank order, so that codes and exceptions (and the bytes) are the mesh's alone,
    /// not the threads' timing: slots whose difference left the table turn exceptions,
    /// exceptions whose difference has a place now are coded.
    fn settle(self, cells: &Cells, ranked: &[(u64, u32)]) -> Store {
        let (codes, table, exceptions) = match self {
            Sink::Coded {
                codes,
                table,
                exceptions,
            } => (codes, table, exceptions),
            Sink::Plain(neighbors) => return plain_store(neighbors),
        };
        let mut deltas = [0u32; TABLE + 1];
        for (d, &(_, delta)) in deltas.iter_mut().zip(ranked) {
            *d = delta;
        }
        let code_of: HashMap<u32, u8> = ranked
            .iter()
            .take(TABLE)
            .enumerate()
            .map(|(code, &(_, delta))| (delta, code as u8))
            .collect();
        let old = table.deltas();
        let recode: [u8; TABLE + 1] = std::array::from_fn(|at| {
            if at == TABLE {
                ESCAPE
            } else {
                code_of.get(&old[at]).copied().unwrap_or(ESCAPE)
            }
        });
        // Where every difference has a place (all of an ordered grid's do), none leaves
        // the table: the codes are renumbered in place, with no cell to find for a slot.
        let evicted = ranked.len() > TABLE;
        if !evicted {
            codes.par_chunks(1 << 16).for_each(|chunk| {
                for code in chunk {
                    code.store(
                        recode[code.load(Ordering::Relaxed) as usize],
                        Ordering::Relaxed,
                    );
                }
            });
        }
        let mut settled: Vec<(u32, u32)> = (0..if evicted { cells.len() } else { 0 })
            .into_par_iter()
            .with_min_len(1 << 12)
            .flat_map_iter(|c| {
                let base = cells.face_base(c);
                let (codes, recode, old) = (&codes, &recode, &old);
                (base..base + cells.kind(c).face_count()).filter_map(move |slot| {
                    let code = codes[slot].load(Ordering::Relaxed);
                    let new = recode[code as usize];
                    codes[slot].store(new, Ordering::Relaxed);
                    (code != ESCAPE && new == ESCAPE)
                        .then(|| (slot as u32, (c as u32).wrapping_add(old[code as usize])))
                })
            })
            .collect();
        for (slot, neighbor) in exceptions
            .into_inner()
            .unwrap_or_else(PoisonError::into_inner)
        {
            let delta = neighbor.wrapping_sub(cells.slot_owner(slot as usize).0 as u32);
            match code_of.get(&delta) {
                Some(&code) => codes[slot as usize].store(code, Ordering::Relaxed),
                None => settled.push((slot, neighbor)),
            }
        }
        settled.sort_unstable();
        Store::Coded {
            codes: codes.into_iter().map(AtomicU8::into_inner).collect(),
            deltas,
            exceptions: settled,
        }
    }

    /// The plain array of the slots written so far (a slot not yet written holds no
    /// meaningful cell until it is): each code decoded in place, the exceptions scattered
    /// to their slots, neither sorted nor searched.
    fn into_plain(self, cells: &Cells) -> Sink {
        let Sink::Coded {
            codes,
            table,
            exceptions,
        } = self
        else {
            return self;
        };
        let deltas = table.deltas();
        let neighbors: Vec<AtomicU32> = vec![0u32; codes.len()]
            .into_iter()
            .map(AtomicU32::new)
            .collect();
        (0..cells.len())
            .into_par_iter()
            .with_min_len(1 << 12)
            .for_each(|c| {
                let base = cells.face_base(c);
                for slot in base..base + cells.kind(c).face_count() {
                    let code = codes[slot].load(Ordering::Relaxed);
                    if code != ESCAPE {
                        neighbors[slot].store(
                            (c as u32).wrapping_add(deltas[code as usize]),
                            Ordering::Relaxed,
                        );
                    }
                }
            });
        for (slot, neighbor) in exceptions
            .into_inner()
            .unwrap_or_else(PoisonError::into_inner)
        {
            neighbors[slot as usize].store(neighbor, Ordering::Relaxed);
        }
        Sink::Plain(neighbors)
    }
}

/// The plain array of a plain sink (a coded one is settled, see `Sink::settle`).
fn plain_store(neighbors: Vec<AtomicU32>) -> Store {
    Store::Plain(neighbors.into_iter().map(AtomicU32::into_inner).collect())
}

/// The table of differences, filled while the faces are matched in parallel: an open-
/// addressing hash whose entry index is the difference's code. Entries are only ever
/// added, so a code once given stays valid; which code a difference gets, and which
/// differences find no place, depends on the threads' timing, so the table is settled
/// once all slots are written (`Sink::settle`).
struct DeltaTable {
    /// 0 when free, else the difference with bit 32 set.
    entries: [AtomicU64; TABLE],
}

impl DeltaTable {
    fn new() -> DeltaTable {
        DeltaTable {
            entries: std::array::from_fn(|_| AtomicU64::new(0)),
        }
    }

    /// The code of `delta`, added to the table if it has room near the difference's hash.
    #[inline(always)]
    fn code(&self, delta: u32) -> u8 {
        let key = delta as u64 | 1 << 32;
        // Fibonacci hashing (Knuth, TAOCP vol. 3, 6.4) spreads the small differences of
        // either sign over the table.
        let start = ((delta.wrapping_mul(0x9E37_79B9) as u64 * TABLE as u64) >> 32) as usize;
        for i in 0..PROBES {
            let at = (start + i) % TABLE;
            let entry = &self.entries[at];
            let mut now = entry.load(Ordering::Relaxed);
            if now == 0 {
                now = entry
                    .compare_exchange(0, key, Ordering::Relaxed, Ordering::Relaxed)
                    .unwrap_or_else(|v| v);
                if now == 0 {
                    return at as u8;
                }
            }
            if now == key {
                return at as u8;
            }
        }
        ESCAPE
    }

    /// Stores slot `slot`'s `neighbor` (its cell being `owner`): its code, and the
    /// neighbour itself in `exceptions` where the difference has none. Forced inline into
    /// the matching loop, which calls it for every slot: called through a closure, it was
    /// not inlined, and the Blunt Fin's build ran 10% more instructions than with the plain
    /// array instead of 8% (callgrind).
    #[inline(always)]
    fn put(
        &self,
        codes: &[AtomicU8],
        exceptions: &Mutex<Vec<(u32, u32)>>,
        slot: usize,
        owner: u32,
        neighbor: u32,
    ) {
        let code = self.code(neighbor.wrapping_sub(owner));
        if code == ESCAPE {
            exceptions
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .push((slot as u32, neighbor));
        }
        codes[slot].store(code, Ordering::Relaxed);
    }

    fn deltas(&self) -> [u32; TABLE + 1] {
        let mut deltas = [0; TABLE + 1];
        for (d, e) in deltas.iter_mut().zip(&self.entries) {
            *d = e.load(Ordering::Relaxed) as u32;
        }
        deltas
    }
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
        let (lo, hi) = verts
            .iter()
            .fold((u32::MAX, 0), |(lo, hi), &v| (lo.min(v), hi.max(v)));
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
        for (c, verts) in cells
            .connectivity()
            .chunks_exact(kind.vertex_count())
            .enumerate()
        {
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
        for_each_face(cells, 0..n_points as u32, |_, v| {
            offsets[v as usize + 1] += 1
        });
        for v in 0..n_points {
            offsets[v + 1] += offsets[v];
        }
        // Each slot is in exactly one group, so the groups write disjoint entries.
        let mut sink = Sink::coded(cells.face_slots());
        let non_manifold = AtomicUsize::new(0);
        let total = cells.face_slots() as u64;
        let mut start = 0;
        for b in 1..=BATCHES {
            // The first vertex whose group starts at or past b / BATCHES of the slots.
            let end = if b == BATCHES {
                n_points
            } else {
                offsets.partition_point(|&o| (o as u64) * (BATCHES as u64) < b as u64 * total)
            };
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
            let sink_ref = &sink;
            (start..end)
                .into_par_iter()
                .with_min_len(1 << 12)
                .for_each_init(Vec::new, |keyed: &mut Vec<u128>, v| {
                    let group =
                        &grouped[(offsets[v] - base) as usize..(offsets[v + 1] - base) as usize];
                    keyed.clear();
                    keyed.extend(group.iter().map(|&slot| sort_key(slot)));
                    // Within a run of one key, slots and so cells increase.
                    keyed.sort_unstable();
                    for run in keyed.chunk_by(|a, b| a >> 32 == b >> 32) {
                        let slot = |i: usize| run[i] as u32 as usize;
                        let cell = |i: usize| cells.slot_owner(slot(i)).0 as u32;
                        // Each owner found once: a slot's owner costs a division.
                        let first = cell(0);
                        let second = if run.len() > 1 { cell(1) } else { first };
                        sink_ref.put(slot(0), first, second);
                        if run.len() > 1 {
                            sink_ref.put(slot(1), second, first);
                        }
                        for i in 2..run.len() {
                            sink_ref.put(slot(i), cell(i), first);
                        }
                        if run.len() > 2 {
                            non_manifold.fetch_add(run.len() * (run.len() - 2), Ordering::Relaxed);
                        }
                    }
                });
            start = end;
            // The first batch, a quarter of the slots, tells whether the cells are in grid
            // order: if not, the rest is matched straight into the plain array, rather
            // than each slot probing a full table and listing its exception (on the SPX,
            // 59k distinct differences, that doubled the build's instructions).
            // Judged by the table the batch's slots would settle to, not by the one the
            // threads filled, so that the choice is the mesh's alone.
            // The threads' table never codes more slots than the settled one, so where its
            // exceptions are few enough, so are the settled table's, known without a count.
            if b == 1
                && sink.listed_exceptions() * EXCEPTION_SHARE > offsets[end] as usize
                && Sink::too_many_exceptions(&sink.ranked(cells), offsets[end] as usize)
            {
                sink = sink.into_plain(cells);
            }
        }
        let ranked = sink.ranked(cells);
        if Sink::too_many_exceptions(&ranked, cells.face_slots()) {
            sink = sink.into_plain(cells);
        }
        let store = sink.settle(cells, &ranked);
        store.advise_huge_pages();
        FaceNeighbors {
            store,
            non_manifold: non_manifold.into_inner(),
        }
    }

    /// The cell across face `face` of cell `c`, or `c` where the face is external: the
    /// read of every step of ME and EME.
    #[inline]
    pub fn across(&self, cells: &Cells, c: usize, face: usize) -> u32 {
        self.store.neighbor(cells, c, face)
    }

    /// Where cell `c`'s first slot lies in memory, for a prefetch (`Mesh::prefetch_cell`).
    #[inline(always)]
    pub fn slots_address(&self, cells: &Cells, c: usize) -> *const u8 {
        let slot = cells.face_base(c);
        match &self.store {
            Store::Coded { codes, .. } => codes.as_ptr().wrapping_add(slot),
            Store::Plain(neighbors) => neighbors.as_ptr().wrapping_add(slot).cast(),
        }
    }

    /// The external faces, in cell order.
    pub fn boundary_faces(&self, cells: &Cells) -> Vec<BoundaryFace> {
        (0..cells.len())
            .into_par_iter()
            .flat_map_iter(|c| {
                (0..cells.kind(c).face_count())
                    .filter(move |&f| self.across(cells, c, f) == c as u32)
                    .map(move |f| BoundaryFace {
                        cell: c as u32,
                        face: f as u8,
                        facing: Facing::Outward,
                    })
            })
            .collect()
    }

    /// Bytes of the compact form of `slots` slots without exceptions: what an ordered
    /// grid's face neighbours take.
    pub fn compact_bytes(slots: usize) -> u64 {
        (slots + std::mem::size_of::<[u32; TABLE + 1]>()) as u64
    }

    pub fn bytes(&self) -> usize {
        match &self.store {
            Store::Coded {
                codes,
                deltas,
                exceptions,
            } => {
                codes.len()
                    + std::mem::size_of_val(deltas)
                    + exceptions.len() * std::mem::size_of::<(u32, u32)>()
            }
            Store::Plain(neighbors) => neighbors.len() * 4,
        }
    }
}

/// The neighbour of an escaped slot; kept out of line, as the march rarely needs it.
#[cold]
#[inline(never)]
fn exception(exceptions: &[(u32, u32)], slot: usize) -> u32 {
    let at = exceptions
        .binary_search_by_key(&(slot as u32), |e| e.0)
        .expect("every escaped slot is listed in the exceptions");
    exceptions[at].1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::storage::Storage;
    use std::collections::HashMap;

    /// An n^3-cube grid, each cube split into the six tetrahedra around its diagonal
    /// (Freudenthal's split, conforming across cubes), cells in grid order.
    fn grid(n: u32) -> Vec<[u32; 4]> {
        let id = |i: u32, j: u32, k: u32| (k * (n + 1) + j) * (n + 1) + i;
        let mut tets = Vec::new();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    for axes in [
                        [0, 1, 2],
                        [0, 2, 1],
                        [1, 0, 2],
                        [1, 2, 0],
                        [2, 0, 1],
                        [2, 1, 0],
                    ] {
                        let mut at = [i, j, k];
                        let mut tet = [id(i, j, k); 4];
                        for (t, &a) in tet[1..].iter_mut().zip(&axes) {
                            at[a] += 1;
                            *t = id(at[0], at[1], at[2]);
                        }
                        tets.push(tet);
                    }
                }
            }
        }
        tets
    }

    /// The neighbour of every slot by brute force: the lowest other cell with the face.
    fn reference(tets: &[[u32; 4]]) -> Vec<u32> {
        let kind = CellType::Tetra;
        let mut owners: HashMap<[u32; 4], Vec<u32>> = HashMap::new();
        for (c, t) in tets.iter().enumerate() {
            for face in kind.faces() {
                owners.entry(face_key(t, face)).or_default().push(c as u32);
            }
        }
        let mut expected = Vec::new();
        for (c, t) in tets.iter().enumerate() {
            for face in kind.faces() {
                let others = &owners[&face_key(t, face)];
                expected.push(
                    others
                        .iter()
                        .copied()
                        .find(|&d| d != c as u32)
                        .unwrap_or(c as u32),
                );
            }
        }
        expected
    }

    /// The built neighbours against `reference`, and the exceptions the compact form
    /// keeps (`None` where it fell back to the plain array).
    fn check(tets: &[[u32; 4]]) -> Option<usize> {
        let n_points = tets.iter().flatten().max().map_or(0, |&v| v as usize + 1);
        let cells = Cells::uniform(CellType::Tetra, Storage::owned(tets.concat()));
        let built = FaceNeighbors::build(&cells, n_points);
        let got: Vec<u32> = (0..cells.len())
            .flat_map(|c| (0..4).map(move |f| (c, f)))
            .map(|(c, f)| built.across(&cells, c, f))
            .collect();
        assert_eq!(got, reference(tets));
        match &built.store {
            Store::Coded {
                codes, exceptions, ..
            } => {
                assert_eq!(
                    codes.iter().filter(|&&c| c == ESCAPE).count(),
                    exceptions.len()
                );
                assert_eq!(
                    built.bytes(),
                    codes.len() + 4 * (TABLE + 1) + 8 * exceptions.len()
                );
                Some(exceptions.len())
            }
            Store::Plain(neighbors) => {
                assert_eq!(built.bytes(), 4 * neighbors.len());
                None
            }
        }
    }

    /// Swaps of cells picked by a linear congruential generator (Knuth's MMIX constants).
    fn swap_cells(tets: &mut [[u32; 4]], swaps: usize) {
        let (mut state, len) = (12345u64, tets.len());
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as usize % len
        };
        for _ in 0..swaps {
            let (a, b) = (next(), next());
            tets.swap(a, b);
        }
    }

    #[test]
    fn a_grid_in_order_is_coded_without_exceptions() {
        assert_eq!(check(&grid(6)), Some(0));
    }

    #[test]
    fn a_few_cells_out_of_order_are_exceptions() {
        let mut tets = grid(16);
        swap_cells(&mut tets, 60);
        let exceptions = check(&tets).expect("a few exceptions keep the compact form");
        assert!(exceptions > 0);
    }

    #[test]
    fn cells_out_of_order_past_the_first_batch_turn_to_the_plain_array_at_the_end() {
        // The upper half of the grid (its highest vertices, matched in the last batches)
        // shuffled: the first batch keeps the compact form, the whole needs the plain array.
        let mut tets = grid(12);
        let half = tets.len() / 2;
        let shuffled = tets.len() - half;
        swap_cells(&mut tets[half..], shuffled);
        assert_eq!(check(&tets), None);
    }

    #[test]
    fn the_table_is_the_meshs_alone_whatever_the_threads() {
        // Enough swaps that the differences overflow the table (16 or so unusual slots a
        // swap, about 1% of the slots), on enough vertices for several threads' work:
        // which differences the threads placed first varied with their timing before the
        // table was settled.
        for swaps in [60, 1000] {
            let mut tets = grid(40);
            swap_cells(&mut tets, swaps);
            let n_points = tets.iter().flatten().max().map_or(0, |&v| v as usize + 1);
            let cells = Cells::uniform(CellType::Tetra, Storage::owned(tets.concat()));
            let built: Vec<FaceNeighbors> = [1, 2, 4, 7]
                .into_iter()
                .map(|threads| {
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(threads)
                        .build()
                        .expect("a thread pool");
                    pool.install(|| FaceNeighbors::build(&cells, n_points))
                })
                .collect();
            for other in &built[1..] {
                assert_eq!(other.bytes(), built[0].bytes());
                match (&built[0].store, &other.store) {
                    (
                        Store::Coded {
                            codes,
                            deltas,
                            exceptions,
                        },
                        Store::Coded {
                            codes: c,
                            deltas: d,
                            exceptions: e,
                        },
                    ) => {
                        assert!(codes == c && deltas == d && exceptions == e);
                    }
                    (Store::Plain(a), Store::Plain(b)) => assert!(a == b),
                    _ => panic!("one build compact, another plain"),
                }
            }
        }
    }

    #[test]
    fn cells_in_no_order_keep_the_plain_array() {
        let mut tets = grid(8);
        let all = tets.len();
        swap_cells(&mut tets, all);
        assert_eq!(check(&tets), None);
    }
}
