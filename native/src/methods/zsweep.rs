//! ZSweep (Farias, Mitchell and Silva 2000), the paper's projective baseline (section 4.1
//! and its [2]).
//!
//! A plane parallel to the image sweeps the vertices in increasing depth, taken from a
//! heap. When it reaches a vertex, the faces whose nearest vertex it is are projected:
//! every pixel they cover gets the intersection, inserted into its depth-sorted pixel
//! list. Early composition: when the sweep passes the target-Z (the largest depth among
//! the vertices adjacent to the vertex that set it), every pixel list is composited up to
//! it, and the target moves on. The lists are what makes ZSweep's memory grow with the
//! image: their peak size is counted exactly.
//!
//! The image is swept in horizontal bands, one sweep per band, so bands run in parallel;
//! each pixel sees the same intersections in the same order whatever the banding.

use crate::camera::Camera;
use crate::cell_types::{sorted_triangle, CellTriangles};
use crate::compositing::Accumulator;
use crate::entry_lists::start_entry;
use crate::face_source::FaceSource;
use crate::integration::Integrator;
use crate::mesh::{Mesh, Scalars};
use crate::methods::eme::RecomputedFaces;
use crate::output::{render_tiles, Rendered, Tile, TileOutput};
use crate::point_location::StartLocator;
use crate::ray::Ray;
use crate::scene::Scene;
use rayon::prelude::*;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};

/// Rows per band.
const BAND: usize = 16;

/// A triangle of the grid, projected when the sweep reaches its nearest vertex.
#[derive(Clone, Copy)]
struct SweepFace {
    /// Sweep rank of the nearest vertex.
    first: u32,
    cell: u32,
    local: u8,
    cols: (u32, u32),
    rows: (u32, u32),
}

/// One intersection in a pixel list: where the ray crosses a triangle of `cell` (and of
/// `other`, the cell across, or `cell` again for an external face).
#[derive(Clone, Copy)]
struct Record {
    t: f64,
    /// The field at the intersection (point data).
    s: f64,
    /// Where a ray that starts inside the volume starts (its field found by point
    /// location, not on a face).
    start: bool,
    cell: u32,
    other: u32,
}

/// What one sweep of the image needs, built once per render.
pub struct Sweep {
    /// Vertices in sweep order, and their depths.
    order: Vec<u32>,
    depth: Vec<f64>,
    /// Triangles in sweep order (each distinct triangle once).
    faces: Vec<SweepFace>,
    band_offsets: Vec<u32>,
    band_faces: Vec<u32>,
    bands: usize,
}

impl Sweep {
    pub fn build(mesh: &Mesh, camera: &Camera) -> Sweep {
        let depth: Vec<f64> = mesh.points.par_iter().map(|&p| camera.depth(p)).collect();
        // The sweep order: vertices popped from a heap keyed on depth (ties by index).
        let mut heap: BinaryHeap<Reverse<(OrderedDepth, u32)>> = (0..mesh.points.len() as u32)
            .map(|v| Reverse((OrderedDepth(depth[v as usize]), v)))
            .collect();
        let mut order = Vec::with_capacity(mesh.points.len());
        while let Some(Reverse((_, v))) = heap.pop() {
            order.push(v);
        }
        let mut rank = vec![0u32; order.len()];
        for (r, &v) in order.iter().enumerate() {
            rank[v as usize] = r as u32;
        }
        let cells = &mesh.cells;
        let mut faces: Vec<SweepFace> = (0..cells.len())
            .into_par_iter()
            .flat_map_iter(|c| {
                let tris = CellTriangles::of(cells.kind(c), cells.vertices(c));
                let mut out = Vec::new();
                for t in tris.as_slice() {
                    let other = mesh.face_neighbors.across(cells, c, t.face as usize) as usize;
                    // Each shared triangle once: from the lower-numbered of its two cells.
                    if other < c {
                        continue;
                    }
                    let first = t.verts.iter().map(|&v| rank[v as usize]).min().unwrap_or(0);
                    if let Some((cols, rows)) =
                        camera.pixel_bounds(t.verts.map(|v| mesh.points[v as usize]))
                    {
                        out.push(SweepFace {
                            first,
                            cell: c as u32,
                            local: t.local,
                            cols,
                            rows,
                        });
                    }
                }
                out
            })
            .collect();
        faces.sort_by_key(|f| f.first);
        let (_, h) = camera.region_size();
        let bands = h.div_ceil(BAND);
        let mut band_offsets = vec![0u32; bands + 1];
        for f in &faces {
            for b in f.rows.0 as usize / BAND..=f.rows.1 as usize / BAND {
                band_offsets[b + 1] += 1;
            }
        }
        for b in 0..bands {
            band_offsets[b + 1] += band_offsets[b];
        }
        let mut fill = band_offsets.clone();
        let mut band_faces = vec![0u32; band_offsets[bands] as usize];
        for (i, f) in faces.iter().enumerate() {
            for b in f.rows.0 as usize / BAND..=f.rows.1 as usize / BAND {
                band_faces[fill[b] as usize] = i as u32;
                fill[b] += 1;
            }
        }
        Sweep {
            order,
            depth,
            faces,
            band_offsets,
            band_faces,
            bands,
        }
    }

    pub fn bytes(&self) -> usize {
        self.order.len() * 4
            + self.depth.len() * 8
            + self.faces.len() * std::mem::size_of::<SweepFace>()
            + (self.band_offsets.len() + self.band_faces.len()) * 4
    }

    /// Largest depth among the vertices sharing a cell with the vertex of sweep rank `r`.
    fn target_after(&self, mesh: &Mesh, r: u32) -> f64 {
        let v = self.order[r as usize];
        let mut target = self.depth[v as usize];
        for &c in mesh.use_set().of(v) {
            for &u in mesh.cells.vertices(c as usize) {
                target = target.max(self.depth[u as usize]);
            }
        }
        target
    }
}

/// f64 depths ordered totally, for the heap.
#[derive(Clone, Copy, PartialEq)]
struct OrderedDepth(f64);
impl Eq for OrderedDepth {}
impl PartialOrd for OrderedDepth {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for OrderedDepth {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// The pixel lists of one band and the colour composited so far.
struct BandState {
    lists: Vec<VecDeque<Record>>,
    color: Vec<Accumulator>,
    /// The pixel is opaque or past its clip range: later intersections are dropped.
    finished: Vec<bool>,
    steps: Vec<u32>,
    live: usize,
    peak: usize,
}

/// The end of the group of records starting at `start`: a ray through an edge or vertex
/// crosses several triangles there, whose parameters agree only up to rounding.
fn group_end(list: &VecDeque<Record>, start: usize, tolerance: f64) -> usize {
    let t0 = list[start].t;
    start
        + list
            .range(start..)
            .take_while(|r| r.t - t0 <= tolerance)
            .count()
}

/// The stretch of a ray through one cell: its first and last hits on the cell's
/// triangles, (parameter, field) at each.
#[derive(Clone, Copy)]
struct Chord {
    a: (f64, f64),
    b: (f64, f64),
}

impl Chord {
    /// The field at parameter `t`, linear along the chord.
    fn at(&self, t: f64) -> f64 {
        let (a, b) = (self.a, self.b);
        if b.0 > a.0 {
            a.1 + (b.1 - a.1) * ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0)
        } else {
            a.1
        }
    }
}

/// The chord of `ray` through cell `c`, as traversal's march takes it; None when the ray
/// misses the cell's triangles.
fn chord(mesh: &Mesh, faces: &RecomputedFaces<'_>, ray: &Ray, c: u32) -> Option<Chord> {
    let cells = &mesh.cells;
    let mut out: Option<Chord> = None;
    for tri in CellTriangles::of(cells.kind(c as usize), cells.vertices(c as usize)).as_slice() {
        let (sorted, _) = sorted_triangle(tri.verts);
        let Some(hit) = faces.hit(ray, c, tri, sorted) else {
            continue;
        };
        let here = (hit.t, mesh.scalar_at(c, sorted, hit.lambda));
        out = Some(match out {
            None => Chord { a: here, b: here },
            Some(ch) => Chord {
                a: if here.0 < ch.a.0 { here } else { ch.a },
                b: if here.0 > ch.b.0 { here } else { ch.b },
            },
        });
    }
    out
}

impl BandState {
    /// Composites pixel `i`'s list up to camera depth `limit`, keeping the last group of
    /// records as the start of the next segment. A segment between two groups lies in a
    /// cell whose faces the ray crosses at one end or the other; it is inside the volume
    /// when its midpoint lies within the chord of one of those cells: between the first
    /// and the last of the ray's hits on the cell's triangles, the stretch the ray casters
    /// march through the cell (traversal's `chord`). The field there is the chord's, linear
    /// between the values at its two ends, as the ray casters take it. A hexahedron whose
    /// quads are not planar is not convex once split into triangles: a ray may leave it
    /// through one triangle of a folded quad and come back through the other, into the
    /// cell again (a boundary quad) or after a sliver of the neighbour (an inner one); the
    /// ray casters go on through the cell's chord, and so does the sweep. (Counting
    /// external faces instead goes wrong where a ray meets the boundary exactly at a
    /// vertex or an edge, which every triangle around it reports; a point-in-cell test of
    /// the midpoint drops the stretch of a chord outside the folded triangles, or half of
    /// it where the cell's own trilinear shape holds the midpoint.)
    #[allow(clippy::too_many_arguments)]
    fn compose(
        &mut self,
        mesh: &Mesh,
        faces: &RecomputedFaces<'_>,
        i: usize,
        limit: f64,
        ray: &Ray,
        tolerance: f64,
        integrator: &Integrator<'_>,
        threshold: f64,
    ) {
        let depth_per_t = ray.depth_per_t;
        let list = &mut self.lists[i];
        while !list.is_empty() {
            let a = group_end(list, 0, tolerance);
            if a == list.len() {
                break;
            }
            let b = group_end(list, a, tolerance);
            // A group is final once nothing later in the sweep can still join it.
            if (list[b - 1].t + tolerance) * depth_per_t > limit {
                break;
            }
            let middle = 0.5 * (list[0].t + list[a].t);
            let listed = || list.range(..b).flat_map(|r| [r.cell, r.other]);
            // Of the cells whose chords hold the midpoint, the longest: where a ray crosses
            // a sliver of a neighbour between the two triangles of a folded quad, both
            // chords hold it, and the ray casters march the longer one through it.
            let holding = |cells: &mut dyn Iterator<Item = u32>| {
                let mut best: Option<(u32, Chord)> = None;
                for c in cells {
                    if best.is_some_and(|(b, _)| b == c) {
                        continue;
                    }
                    let Some(ch) = chord(mesh, faces, ray, c) else {
                        continue;
                    };
                    if !(ch.a.0 < middle && middle < ch.b.0) {
                        continue;
                    }
                    let length = ch.b.0 - ch.a.0;
                    if best.is_none_or(|(b, bc)| {
                        length > bc.b.0 - bc.a.0 || (length == bc.b.0 - bc.a.0 && c < b)
                    }) {
                        best = Some((c, ch));
                    }
                }
                best
            };
            // A face the ray only grazes (a cell 1e-6 thick, the ray along it) is not hit,
            // so the cell between two groups may have no record; it then touches a listed
            // cell, and is found among the cells around the listed cells' vertices.
            let container = holding(&mut listed()).or_else(|| {
                holding(&mut listed().flat_map(|c| {
                    mesh.cells
                        .vertices(c as usize)
                        .iter()
                        .flat_map(|&v| mesh.use_set().of(v).iter().copied())
                }))
            });
            let (ra, rb) = (list[0], list[a]);
            let mut done = false;
            if let Some((c, ch)) = container.filter(|_| rb.t > ra.t) {
                let (sa, sb) = match &mesh.scalars {
                    Scalars::Cell(v) => (v[c as usize] as f64, v[c as usize] as f64),
                    _ => (if ra.start { ra.s } else { ch.at(ra.t) }, ch.at(rb.t)),
                };
                done = self.color[i].span(integrator, ray, (ra.t, sa), (rb.t, sb));
                self.steps[i] += 1;
            }
            list.drain(..a);
            self.live -= a;
            if done || (threshold < 1.0 && self.color[i].alpha >= threshold) {
                self.finished[i] = true;
                self.live -= list.len();
                list.clear();
                list.shrink_to_fit();
                break;
            }
        }
    }
}

/// A ZSweep render: the sweep built for this view, then each band swept on its own.
/// Reads the mesh's `Use_Set` and face neighbours; the pixel lists are counted at their
/// peak per band, summed: the lists of a whole-image sweep.
pub fn render(scene: &Scene<'_>) -> Rendered {
    let (mesh, camera) = (scene.mesh, scene.camera);
    let sweep = Sweep::build(mesh, camera);
    let (w, h) = camera.region_size();
    let bands: Vec<Tile> = (0..sweep.bands)
        .map(|band| Tile {
            index: band,
            cols: (0, w),
            rows: (band * BAND, ((band + 1) * BAND).min(h)),
        })
        .collect();
    let faces = RecomputedFaces {
        mesh,
        view: camera.view_frame(),
    };
    let locator = StartLocator::near(mesh, camera.view_frame().eye);
    let tiles = render_tiles(
        &bands,
        scene.stop,
        scene.progress,
        || (),
        |_, band, out| sweep.band(scene, &faces, locator.as_ref(), band, out),
    );
    let [use_set, face_neighbors] = mesh.adjacency_bytes();
    let pixel_lists = tiles.iter().map(|t| t.list_bytes).sum();
    Rendered::single(
        tiles,
        vec![
            use_set,
            face_neighbors,
            ("sweep", sweep.bytes()),
            ("pixel_lists", pixel_lists),
        ],
        None,
    )
}

impl Sweep {
    /// Sweeps the rows of `band`, every pixel's list composited as the sweep passes each
    /// target-Z, into `out`.
    fn band(
        &self,
        scene: &Scene<'_>,
        faces: &RecomputedFaces<'_>,
        locator: Option<&StartLocator<'_>>,
        band: &Tile,
        out: &mut TileOutput,
    ) {
        let (mesh, integrator, threshold) = (scene.mesh, scene.integrator, scene.opacity_threshold);
        // The same scale of tolerance as the ray casters use to match an exit with an entry.
        let tolerance = 1e-10 * mesh.diagonal;
        let (w, rows) = (band.cols.1, band.rows);
        let n = band.pixel_count();
        let mut st = BandState {
            lists: vec![VecDeque::new(); n],
            color: vec![Accumulator::default(); n],
            // A pixel that sees nothing takes no records: it is finished before the sweep.
            finished: band
                .pixels()
                .map(|(r, c)| scene.sees_nothing(r, c))
                .collect(),
            steps: vec![0; n],
            live: 0,
            peak: 0,
        };
        let rays: Vec<Ray> = band.rays(scene).collect();
        // A ray that starts inside the volume gets its start as the first intersection.
        if let Some(l) = locator {
            for (i, ray) in rays.iter().enumerate() {
                if st.finished[i] {
                    continue;
                }
                if let Some(e) = start_entry(l, ray) {
                    st.lists[i].push_back(Record {
                        t: e.t,
                        s: e.s,
                        cell: e.cell,
                        other: e.cell,
                        start: true,
                    });
                    st.live += 1;
                }
            }
            st.peak = st.peak.max(st.live);
        }
        let mut target: Option<f64> = None;
        let list = &self.band_faces
            [self.band_offsets[band.index] as usize..self.band_offsets[band.index + 1] as usize];
        for &fi in list {
            let f = self.faces[fi as usize];
            let z = self.depth[self.order[f.first as usize] as usize];
            match target {
                None => target = Some(self.target_after(mesh, f.first)),
                Some(limit) if z > limit => {
                    for (i, ray) in rays.iter().enumerate().take(n) {
                        st.compose(mesh, faces, i, limit, ray, tolerance, integrator, threshold);
                    }
                    target = Some(self.target_after(mesh, f.first));
                }
                Some(_) => {}
            }
            let cells = &mesh.cells;
            let tri =
                CellTriangles::of(cells.kind(f.cell as usize), cells.vertices(f.cell as usize))
                    .tris[f.local as usize];
            let (sorted, _) = sorted_triangle(tri.verts);
            let other = faces.across(f.cell, &tri);
            for r in f.rows.0.max(rows.0 as u32)..=f.rows.1.min(rows.1 as u32 - 1) {
                for c in f.cols.0..=f.cols.1 {
                    let i = (r as usize - rows.0) * w + c as usize;
                    if st.finished[i] {
                        continue;
                    }
                    let Some(hit) = faces.hit(&rays[i], f.cell, &tri, sorted) else {
                        continue;
                    };
                    if !(hit.t > 0.0) {
                        continue;
                    }
                    let s = mesh.scalar_at(f.cell, sorted, hit.lambda);
                    let lst = &mut st.lists[i];
                    let at = lst.partition_point(|q| q.t <= hit.t);
                    lst.insert(
                        at,
                        Record {
                            t: hit.t,
                            s,
                            cell: f.cell,
                            other,
                            start: false,
                        },
                    );
                    st.live += 1;
                    st.peak = st.peak.max(st.live);
                }
            }
        }
        for (i, ray) in rays.iter().enumerate().take(n) {
            st.compose(
                mesh,
                faces,
                i,
                f64::INFINITY,
                ray,
                tolerance,
                integrator,
                threshold,
            );
        }
        for (i, ray) in rays.iter().enumerate().take(n) {
            out.rgba[i] = st.color[i].rgba();
            out.depth[i] = st.color[i]
                .first_t
                .map_or(f32::INFINITY, |t| (t * ray.depth_per_t) as f32);
            out.cells[i] = st.steps[i];
        }
        out.list_bytes =
            st.peak * std::mem::size_of::<Record>() + n * std::mem::size_of::<VecDeque<Record>>();
    }
}
