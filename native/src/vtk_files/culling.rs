//! The reader's view culling (issue #28): the cells of an unstructured grid that no view
//! reaches are dropped as they are read, a chunk at a time, by the build's own rule
//! (`view_culling::Outcodes`), so a close-up of a large file holds its points, the kept
//! cells and one chunk. The points are read first; once every cell is read, the points
//! no kept cell uses are dropped and the rest renumbered in order: the points and cells
//! a mesh built whole for the same views keeps (`view_culling::cull`), so its images are
//! the same bit for bit, with the file's cell count and bounding box (`Whole`) for the
//! mesh's tolerances.

use crate::mesh::{bounding_box, Whole};
use crate::view_culling::{Outcodes, View};

use super::{Cells, Field, VtkData};

/// Cells read at a time (their offsets, types and fields; their connectivity follows).
pub const CHUNK_CELLS: usize = 1 << 18;

/// The cells a culled read has kept so far.
pub struct CellCull {
    codes: Outcodes,
    whole: Whole,
    /// Whether each cell read so far was kept.
    keep: Vec<bool>,
    /// Whether a kept cell uses each point.
    used: Vec<bool>,
    /// The kept cells' vertices (the file's point ids until `finish`) and offsets (from 0).
    connectivity: Vec<i64>,
    offsets: Vec<i64>,
    /// Where in the file's connectivity the next cell starts.
    end: i64,
}

/// A culled read's cells: renumbered to the kept points; `keep` and `used` say which of
/// the file's cells and points were kept, for their fields.
pub struct Culled {
    pub connectivity: Vec<i64>,
    pub offsets: Vec<i64>,
    pub keep: Vec<bool>,
    pub used: Vec<bool>,
    pub whole: Whole,
}

impl CellCull {
    /// For the cells of a grid of `points` (x, y, z each) of which there are `n_cells`.
    pub fn new(points: &[f64], n_cells: usize, views: &[View]) -> CellCull {
        let (points, _) = points.as_chunks::<3>();
        CellCull {
            codes: Outcodes::of(points, views),
            whole: Whole {
                cells: n_cells,
                bounds: bounding_box(points),
            },
            keep: Vec::with_capacity(n_cells),
            used: vec![false; points.len()],
            connectivity: Vec::new(),
            offsets: vec![0],
            end: 0,
        }
    }

    /// The next cells: `ends` where each ends in the file's connectivity (VTK XML's
    /// offsets), `connectivity` their vertices (from where the last chunk's cells ended).
    pub fn push(&mut self, ends: &[i64], connectivity: &[i64]) -> Result<(), String> {
        let base = self.end;
        let mut verts = Vec::with_capacity(8);
        for &end in ends {
            let cell = self.keep.len();
            if end < self.end {
                return Err(format!(
                    "cell offsets decrease at cell {cell} ({} then {end})",
                    self.end
                ));
            }
            let ids = connectivity
                .get((self.end - base) as usize..(end - base) as usize)
                .ok_or_else(|| format!("the cell offsets end at {end}, past the connectivity"))?;
            verts.clear();
            for &v in ids {
                verts.push(
                    u32::try_from(v)
                        .ok()
                        .filter(|&v| (v as usize) < self.used.len())
                        .ok_or_else(|| {
                            format!(
                                "cell {cell} refers to vertex {v}, but the file has {} points",
                                self.used.len()
                            )
                        })?,
                );
            }
            let kept = self.codes.may_see(&verts);
            if kept {
                for &v in &verts {
                    self.used[v as usize] = true;
                }
                self.connectivity.extend_from_slice(ids);
                self.offsets.push(self.connectivity.len() as i64);
            }
            self.keep.push(kept);
            self.end = end;
        }
        Ok(())
    }

    /// Where the next cell starts in the file's connectivity.
    pub fn end(&self) -> i64 {
        self.end
    }

    /// The kept cells, their vertices renumbered to the kept points in order.
    pub fn finish(self) -> Culled {
        let mut renumbered = vec![0i64; self.used.len()];
        let mut next = 0;
        for (new, &used) in renumbered.iter_mut().zip(&self.used) {
            *new = next;
            next += i64::from(used);
        }
        let mut connectivity = self.connectivity;
        for v in &mut connectivity {
            *v = renumbered[*v as usize];
        }
        Culled {
            connectivity,
            offsets: self.offsets,
            keep: self.keep,
            used: self.used,
            whole: self.whole,
        }
    }
}

/// Appends the items of `chunk` (`components` values each) whose `keep` is true.
pub fn extend_kept<T: Copy>(out: &mut Vec<T>, chunk: &[T], components: usize, keep: &[bool]) {
    for (item, _) in chunk.chunks_exact(components).zip(keep).filter(|(_, &k)| k) {
        out.extend_from_slice(item);
    }
}

/// A dataset read whole (a legacy file) culled to `views` as a chunked read culls: the
/// same cells, points and fields. Without views, or for a structured grid, as read.
pub fn cull_read(data: VtkData, views: &[View]) -> Result<VtkData, String> {
    if views.is_empty() {
        return Ok(data);
    }
    let VtkData {
        points,
        cells:
            Cells::Unstructured {
                connectivity,
                offsets,
                types,
            },
        point_data,
        cell_data,
        notes,
        ..
    } = data
    else {
        return Ok(data);
    };
    let mut cull = CellCull::new(&points, types.len(), views);
    cull.push(&offsets[1..], &connectivity)?;
    let culled = cull.finish();
    let kept = |values: &[f64], components: usize, keep: &[bool]| {
        let mut out = Vec::new();
        extend_kept(&mut out, values, components, keep);
        out
    };
    let kept_fields = |fields: Vec<Field>, keep: &[bool]| -> Vec<Field> {
        fields
            .into_iter()
            .map(|f| Field {
                values: kept(&f.values, f.components, keep),
                ..f
            })
            .collect()
    };
    let mut kept_types = Vec::new();
    extend_kept(&mut kept_types, &types, 1, &culled.keep);
    Ok(VtkData {
        points: kept(&points, 3, &culled.used),
        cells: Cells::Unstructured {
            connectivity: culled.connectivity,
            offsets: culled.offsets,
            types: kept_types,
        },
        point_data: kept_fields(point_data, &culled.used),
        cell_data: kept_fields(cell_data, &culled.keep),
        notes,
        whole: Some(culled.whole),
        whole_types: types,
    })
}
