//! The ray march shared by ME-Raycast and EME-Raycast (sections 3.1–3.3): from each entry
//! point of a pixel, step from cell to cell through the face-neighbour array, composite
//! every pair of intersections, and continue at the pixel's next entry point when the ray
//! leaves the volume.
//!
//! Degenerate cases (section 3.3): when a ray leaves a cell through a vertex or an edge,
//! or no exit face is found, the next cell is searched in the `Use_Set` of the current
//! cell's vertices. Every step moves the ray parameter strictly forward, so a ray never
//! visits a cell twice on one segment and the march always ends.
//!
//! `cast_rays` runs the march over the camera's region for the three ray casters, over one
//! volume or several (each marched on its own, their segments mixed by `mixing`); Bunyk
//! et al. share it through a `FaceSource` that turns the degenerate-case handling off.

use crate::camera::ViewFrame;
use crate::cell_segment;
use crate::cell_types::{
    sorted_triangle, CellTriangle, CellTriangles, CellType, NOT_SPLIT, TETRA_TRIANGLES,
};
use crate::compositing::{Accumulator, SegmentSink};
use crate::entry_lists::{start_entry, BoundaryProjection, Entry, TileEntries, NO_TRIANGLE};
use crate::face_source::FaceSource;
use crate::geometry::{add, cross, l1, norm, scale, sub, Vec3};
use crate::integration::{Integrator, Interpolation};
use crate::mesh::Mesh;
use crate::mixing::{mix, Medium, VolumeSegments};
use crate::output::{region_tiles, render_tiles, Tile, TileOutput, VolumeCounts};
use crate::point_location::StartLocator;
use crate::ray::Ray;
use crate::ray_triangle::{edge_params, EdgeValues, Hit, EDGE_ENDS, OWN_EDGES};
use crate::scene::Scene;

/// What the march keeps for one volume of the render: its boundary projected and binned,
/// the locator of rays that start inside it, and its tracer.
struct CastVolume<'a, S: FaceSource, const FOLDS: bool> {
    scene: &'a Scene<'a>,
    projection: BoundaryProjection,
    locator: Option<StartLocator<'a>>,
    tracer: Tracer<'a, S, FOLDS>,
}

/// What each worker keeps from tile to tile: every volume's entry lists, and, when there
/// are several volumes, every volume's segments along the current ray.
#[derive(Default)]
struct WorkerLists {
    entries: Vec<TileEntries>,
    segments: Vec<VolumeSegments>,
}

/// The render of a ray caster (EME, ME or Bunyk, by their `faces`), over one volume or
/// several (`scenes[v]` seen through `faces[v]`): the front faces of every volume
/// projected and binned once, then, tile by tile, the tile's entry lists built and every
/// pixel traced from them. One volume composites as it marches; several each keep their
/// segments along the ray, merged by `mixing::mix`. Returns the tiles and, per volume,
/// the bytes of its entry lists: the projection, and the largest tile's lists once per
/// worker (each worker keeps one tile's lists alive at a time; this runs inside the
/// render's thread pool).
pub fn cast_rays<S: FaceSource>(
    scenes: &[Scene<'_>],
    faces: &[S],
) -> (Vec<TileOutput>, Vec<(&'static str, usize)>) {
    if scenes.iter().any(|s| s.mesh.folded_cells > 0) {
        cast::<S, true>(scenes, faces)
    } else {
        cast::<S, false>(scenes, faces)
    }
}

/// `cast_rays`, its march asking of every cell whether it folds where `FOLDS` (some volume
/// has cells that do: `Tracer`).
fn cast<S: FaceSource, const FOLDS: bool>(
    scenes: &[Scene<'_>],
    faces: &[S],
) -> (Vec<TileOutput>, Vec<(&'static str, usize)>) {
    let volumes: Vec<CastVolume<'_, S, FOLDS>> = scenes
        .iter()
        .zip(faces)
        .map(|(scene, faces)| CastVolume {
            scene,
            projection: BoundaryProjection::build(scene.mesh, scene.camera),
            // Rays from a camera inside the mesh's box may start inside the volume.
            locator: StartLocator::near(scene.mesh, scene.camera.view_frame().eye),
            tracer: Tracer {
                mesh: scene.mesh,
                integrator: scene.integrator,
                faces,
                opacity_threshold: scene.opacity_threshold,
                interpolation: scene.interpolation,
                field_tolerance: cell_segment::field_tolerance(scene.tf),
            },
        })
        .collect();
    let first = &scenes[0];
    let media: Vec<Medium<'_>> = scenes.iter().map(|s| (s.tf, s.integrator)).collect();
    let tiles = region_tiles(first.camera);
    let outputs = render_tiles(
        &tiles,
        first.stop,
        first.progress,
        WorkerLists::default,
        |worker, tile, out| {
            worker
                .entries
                .resize_with(volumes.len(), TileEntries::default);
            worker
                .segments
                .resize_with(volumes.len(), VolumeSegments::default);
            out.volumes = vec![VolumeCounts::default(); volumes.len()];
            for ((v, lists), counts) in volumes
                .iter()
                .zip(&mut worker.entries)
                .zip(&mut out.volumes)
            {
                v.projection
                    .tile_entries(v.scene, v.tracer.faces, tile, lists);
                counts.list_bytes = lists.bytes();
            }
            out.list_bytes = out.volumes.iter().map(|c| c.list_bytes).sum();
            if let [v] = volumes.as_slice() {
                v.cast_tile(tile, &worker.entries[0], out);
                return;
            }
            for (i, (row, col)) in tile.pixels().enumerate() {
                if first.sees_nothing(row, col) {
                    continue;
                }
                // Once one volume alone is opaque, the volumes together are too: the others
                // need not be traced beyond where it became so.
                let mut opaque_at = f64::INFINITY;
                let mut depth_per_t = 1.0;
                for ((v, (lists, segments)), counts) in volumes
                    .iter()
                    .zip(worker.entries.iter().zip(&mut worker.segments))
                    .zip(&mut out.volumes)
                {
                    let mut ray = v.scene.region_ray(row, col);
                    ray.t_max = ray.t_max.min(opaque_at);
                    depth_per_t = ray.depth_per_t;
                    let start = v.locator.as_ref().and_then(|l| start_entry(l, &ray));
                    segments.clear();
                    let trace = v.tracer.trace(&ray, start, lists.pixel(i), segments);
                    if v.scene.opacity_threshold < 1.0
                        && segments.alpha() >= v.scene.opacity_threshold
                    {
                        opaque_at = opaque_at.min(segments.end());
                    }
                    out.cells[i] += trace.cell_steps;
                    out.failed[i] |= trace.failed;
                    out.degenerate_events += trace.degenerate_events as u64;
                    counts.add(&trace);
                }
                let color = mix(&mut worker.segments, &media, first.opacity_threshold);
                out.rgba[i] = color.rgba();
                out.depth[i] = color
                    .first_t
                    .map_or(f32::INFINITY, |t| (t * depth_per_t) as f32);
            }
        },
    );
    let workers = rayon::current_num_threads().min(outputs.len()).max(1);
    let bytes = volumes
        .iter()
        .enumerate()
        .map(|(v, vol)| {
            let largest = outputs
                .iter()
                .filter_map(|t| t.volumes.get(v))
                .map(|c| c.list_bytes)
                .max()
                .unwrap_or(0);
            ("entry_lists", vol.projection.bytes() + workers * largest)
        })
        .collect();
    (outputs, bytes)
}

/// Rays a worker keeps in flight over one volume, each walked a step in turn: while one
/// step waits on the memory a mesh far larger than the caches makes it miss, the others'
/// steps run. Six, the points asked for `POINTS_AHEAD` rays ahead, measured fastest of 2,
/// 3, 4 and 6 rays a step or two ahead at 10⁷ and 10⁸ tetrahedra (docs/BENCHMARKS.md,
/// "Several rays in flight"), and no slower on meshes in the caches: no rule by size.
const RAYS_IN_FLIGHT: usize = 6;

/// How many rays' steps before a ray's own its points are asked for (`cast_tile`): the
/// vertex indices they are read from have the other rays' steps before that to arrive
/// (three), the points these two.
const POINTS_AHEAD: usize = 2;

/// A pixel's ray in flight: its walk and its colour.
struct InFlight<'e> {
    pixel: usize,
    walk: Walk<'e>,
    color: Accumulator,
}

impl<S: FaceSource, const FOLDS: bool> CastVolume<'_, S, FOLDS> {
    /// Every pixel of `tile` this volume alone is seen in, `RAYS_IN_FLIGHT` rays at a time
    /// (one for a source that does not interleave them), the next cell's data asked for in
    /// two halves (`Ahead::Own`): its vertex indices when a ray's step finds the cell,
    /// their points `POINTS_AHEAD` steps before the ray's own.
    fn cast_tile(&self, tile: &Tile, lists: &TileEntries, out: &mut TileOutput) {
        let mut pixels = tile
            .pixels()
            .enumerate()
            .filter(|&(_, (row, col))| !self.scene.sees_nothing(row, col));
        let mut flight: [Option<InFlight<'_>>; RAYS_IN_FLIGHT] = Default::default();
        // A source that marches one ray at a time (`FaceSource::interleaves_rays`) has no
        // other rays' steps to hide the wait of the points: its step asks for all of the
        // next cell at once.
        let (rays, ahead) = if self.tracer.faces.interleaves_rays() {
            (RAYS_IN_FLIGHT, Ahead::Own)
        } else {
            (1, Ahead::Whole)
        };
        loop {
            let mut going = false;
            for j in 0..rays {
                let after = flight[(j + POINTS_AHEAD) % rays].as_ref();
                if let Some(at) = after.filter(|_| rays > 1).and_then(|r| r.walk.at.as_ref()) {
                    self.tracer.mesh.prefetch_cell_points(at.cell);
                }
                let slot = &mut flight[j];
                if slot.is_none() {
                    *slot = pixels
                        .next()
                        .map(|(i, (row, col))| self.launch(i, row, col, lists));
                }
                let Some(ray) = slot else {
                    continue;
                };
                going = true;
                if !ray.walk.step(&self.tracer, ahead, &mut ray.color) {
                    ray.write(out);
                    *slot = None;
                }
            }
            if !going {
                return;
            }
        }
    }

    /// The ray of pixel `i` at (`row`, `col`), before its first step.
    fn launch<'e>(&self, i: usize, row: usize, col: usize, lists: &'e TileEntries) -> InFlight<'e> {
        let ray = self.scene.region_ray(row, col);
        let start = self.locator.as_ref().and_then(|l| start_entry(l, &ray));
        InFlight {
            pixel: i,
            walk: Walk::new(ray, start, lists.pixel(i)),
            color: Accumulator::default(),
        }
    }
}

impl InFlight<'_> {
    /// The finished ray's pixel and counts.
    fn write(&self, out: &mut TileOutput) {
        let (i, trace) = (self.pixel, &self.walk.trace);
        out.rgba[i] = self.color.rgba();
        out.depth[i] = self
            .color
            .first_t
            .map_or(f32::INFINITY, |t| (t * self.walk.ray.depth_per_t) as f32);
        out.cells[i] = trace.cell_steps;
        out.failed[i] = trace.failed;
        out.degenerate_events += trace.degenerate_events as u64;
        out.volumes[0].add(trace);
    }
}

/// What one ray produced in one volume (its colour went to the ray's `SegmentSink`).
#[derive(Clone, Copy, Debug, Default)]
pub struct PixelTrace {
    pub cell_steps: u32,
    pub degenerate_events: u32,
    /// The traversal was lost before the ray left the volume, or the ray went through
    /// cells that fold over each other (`folds`), where no picture of it is right.
    pub failed: bool,
}

impl VolumeCounts {
    /// Counts one ray's trace in this volume.
    fn add(&mut self, trace: &PixelTrace) {
        self.cell_steps += u64::from(trace.cell_steps);
        self.degenerate_events += u64::from(trace.degenerate_events);
        self.failed_pixels += u64::from(trace.failed);
    }
}

/// A hit of a ray on one triangle of a cell.
#[derive(Clone, Copy)]
struct CellHit {
    hit: Hit,
    tri: CellTriangle,
    sorted: [u32; 3],
}

/// Where the ray leaves a cell: the last hit of its chord, and the ray's values of the
/// exit triangle's edges (`bc`, `ac`, `ab` of `hit.sorted`) for the cell across it. The
/// march keeps one in its `At` and the step writes it there in place: a value of some
/// 100 bytes, moved out of the step and into the march's state, was most of a step's
/// data movement (callgrind).
#[derive(Clone, Copy)]
struct Exit {
    hit: CellHit,
    edges: EdgeValues<3>,
}

/// The triangle the ray came into a cell through (sorted) and the ray's values of its
/// edges.
#[derive(Clone, Copy)]
struct Entered {
    sorted: [u32; 3],
    edges: EdgeValues<3>,
}

/// Index of the edge between two local vertices of a tetrahedron among its six (the
/// diagonal is no edge and never asked for).
const TETRA_EDGE: [[usize; 4]; 4] = [[6, 0, 1, 2], [0, 6, 3, 4], [1, 3, 6, 5], [2, 4, 5, 6]];

/// The face of `TETRA_TRIANGLES` off each local vertex (the one without it).
const TETRA_FACE_OFF: [usize; 4] = {
    let mut out = [0; 4];
    let mut f = 0;
    while f < 4 {
        let [x, y, z] = TETRA_TRIANGLES[f];
        out[6 - x - y - z] = f;
        f += 1;
    }
    out
};

/// The slots of an entry triangle's edges `bc`, `ac`, `ab` (`EDGE_ENDS`) among its
/// tetrahedron's six, its sorted vertices at the local positions `entry_local`.
fn entry_slots([a, b, c]: [usize; 3]) -> [usize; 3] {
    [TETRA_EDGE[b][c], TETRA_EDGE[a][c], TETRA_EDGE[a][b]]
}

/// The value of the edge from entry vertex `s[k]` to the apex `d` (`Tracer::
/// tetra_exit_by_signs`), resolved into `apex`'s slot `k` from the smaller index (the
/// value from `d` negated where `d` comes first: exact).
#[inline(always)]
fn toward_apex(
    apex: &mut EdgeValues<3>,
    k: usize,
    ray: &Ray,
    view: &ViewFrame,
    points: &[Vec3],
    s: [u32; 3],
    d: u32,
) -> f64 {
    let (lo, hi) = if s[k] < d { (s[k], d) } else { (d, s[k]) };
    let ends = || (points[lo as usize], points[hi as usize]);
    let w = apex.resolve_edge(k, ray, ends, |(p, q)| edge_params(view, p, q));
    if s[k] < d {
        w
    } else {
        -w
    }
}

/// A face of a tetrahedron as its step tests it.
struct TetraFace {
    /// As `CellTriangles::of` makes it: one triangle a face, in the face's order.
    tri: CellTriangle,
    sorted: [u32; 3],
    /// Its edges `bc`, `ac`, `ab` (`EDGE_ENDS`) among the six (`TETRA_EDGE`).
    slots: [usize; 3],
}

impl TetraFace {
    /// Face `f` of `TETRA_TRIANGLES` of the tetrahedron with vertices `g`.
    #[inline(always)]
    fn of(g: &[u32; 4], f: usize) -> TetraFace {
        let face = TETRA_TRIANGLES[f];
        // The face's local vertices in increasing global index (three compare-swaps).
        let [mut x, mut y, mut z] = face;
        if g[x] > g[y] {
            std::mem::swap(&mut x, &mut y);
        }
        if g[y] > g[z] {
            std::mem::swap(&mut y, &mut z);
        }
        if g[x] > g[y] {
            std::mem::swap(&mut x, &mut y);
        }
        TetraFace {
            tri: CellTriangle {
                local: f as u8,
                face: f as u8,
                verts: face.map(|i| g[i]),
                off_diagonal: NOT_SPLIT,
            },
            sorted: [g[x], g[y], g[z]],
            slots: [TETRA_EDGE[y][z], TETRA_EDGE[x][z], TETRA_EDGE[x][y]],
        }
    }
}

/// The last hit of a tetrahedron's faces tested in order (the first on ties), as `chord`
/// keeps it: written into the exit in place, with the slots of its edges.
#[derive(Default)]
struct LastHit {
    slots: Option<[usize; 3]>,
}

impl LastHit {
    /// Keeps `hit` of `face` in `out` where it is the last so far; whether it went through
    /// the face's inside (where the step may stop: `Tracer::tetra_exit`).
    #[inline(always)]
    fn keep(&mut self, hit: Option<Hit>, face: &TetraFace, out: &mut Exit) -> bool {
        let Some(hit) = hit else {
            return false;
        };
        if self.slots.is_none() || hit.t > out.hit.hit.t {
            out.hit = CellHit {
                hit,
                tri: face.tri,
                sorted: face.sorted,
            };
            self.slots = Some(face.slots);
        }
        hit.zeros == 0
    }

    /// The exit's three edge values copied out of the six (a hit resolved all three, and
    /// no later test changes a resolved value); false where no face was hit.
    #[inline(always)]
    fn write_edges(&self, values: &EdgeValues<6>, out: &mut Exit) -> bool {
        let Some(slots) = self.slots else {
            return false;
        };
        out.edges = values.triangle(slots);
        true
    }
}

/// A short list of cells on the stack, moved to the heap only once it outgrows the
/// stack's room (the Use_Set scan's lists: a few dozen cells around a vertex).
struct CellList {
    len: usize,
    inline: [u32; CellList::INLINE],
    heap: Vec<u32>,
}

impl CellList {
    const INLINE: usize = 96;

    fn as_slice(&self) -> &[u32] {
        if self.len > Self::INLINE {
            &self.heap
        } else {
            &self.inline[..self.len]
        }
    }

    fn contains(&self, c: u32) -> bool {
        self.as_slice().contains(&c)
    }

    fn push(&mut self, c: u32) {
        if self.len < Self::INLINE {
            self.inline[self.len] = c;
        } else {
            if self.len == Self::INLINE {
                self.heap.extend_from_slice(&self.inline);
            }
            self.heap.push(c);
        }
        self.len += 1;
    }
}

impl Default for CellList {
    fn default() -> CellList {
        CellList {
            len: 0,
            inline: [0; CellList::INLINE],
            heap: Vec::new(),
        }
    }
}

/// Where a Use_Set scan looks for the cell that goes on: the ray parameter `t`, and a
/// frame across the ray to reject at a glance the candidates its line cannot be in at `t`.
struct ScanPoint {
    t: f64,
    /// The chord tolerance at `t` (`Tracer::tolerance`).
    tol: f64,
    origin: Vec3,
    /// The direction over its squared length: a point's dot product with it is its ray
    /// parameter.
    along: Vec3,
    /// Two directions across the ray.
    across: [Vec3; 2],
    /// How far across the ray a candidate's vertices may all lie on one side and the
    /// ray still pass through it: far above rounding.
    margin: f64,
}

impl ScanPoint {
    fn new(ray: &Ray, t: f64, tol: f64, diagonal: f64) -> ScanPoint {
        let d = ray.dir;
        // The axis least aligned with the ray gives a first direction across it.
        let axis = (0..3)
            .min_by(|&a, &b| d[a].abs().total_cmp(&d[b].abs()))
            .unwrap_or(0);
        let mut e = [0.0; 3];
        e[axis] = 1.0;
        let u = cross(d, e);
        let u = scale(u, 1.0 / norm(u));
        let w = cross(d, u);
        let w = scale(w, 1.0 / norm(w));
        let here = add(ray.origin, scale(d, t));
        let margin = 1e-9 * (diagonal + l1(here) + l1(ray.origin));
        ScanPoint {
            t,
            tol,
            origin: ray.origin,
            along: scale(d, 1.0 / ray.dir_len2),
            across: [u, w],
            margin,
        }
    }
}

/// The march through one volume. `FOLDS`: whether its mesh has cells that fold over a
/// neighbour (`folds`), each of whose rays is then marked failed: only such a mesh's march
/// asks of every cell it steps through whether it folds (the question cost about 30
/// instructions a step, callgrind, where no cell folds).
pub struct Tracer<'a, S: FaceSource, const FOLDS: bool> {
    pub mesh: &'a Mesh,
    pub integrator: &'a Integrator<'a>,
    pub faces: &'a S,
    /// Stop once opacity reaches this (1.0 disables early termination).
    pub opacity_threshold: f64,
    pub interpolation: Interpolation,
    /// The field error allowed along a segment under the cell's own interpolation
    /// (`cell_segment::field_tolerance` of the volume's transfer function).
    pub field_tolerance: cell_segment::FieldTolerance,
}

impl<S: FaceSource, const FOLDS: bool> Tracer<'_, S, FOLDS> {
    fn triangles(&self, cell: u32) -> CellTriangles {
        let cells = &self.mesh.cells;
        CellTriangles::of(cells.kind(cell as usize), cells.vertices(cell as usize))
    }

    fn scalar(&self, cell: u32, h: &CellHit) -> f64 {
        self.mesh.scalar_at(cell, h.sorted, h.hit.lambda)
    }

    /// The first and last hits of the ray on the cell's triangles (its chord), skipping the
    /// triangle with sorted vertices `skip` (the one the ray came in through); the last
    /// with its edge values.
    fn chord(&self, ray: &Ray, cell: u32, skip: Option<[u32; 3]>) -> Option<(CellHit, Exit)> {
        let mut first: Option<CellHit> = None;
        let mut last: Option<Exit> = None;
        for tri in self.triangles(cell).as_slice() {
            let (sorted, _) = sorted_triangle(tri.verts);
            if Some(sorted) == skip {
                continue;
            }
            let mut edges = EdgeValues::UNKNOWN;
            if let Some(hit) = self
                .faces
                .hit_sharing(ray, cell, tri, sorted, &mut edges, OWN_EDGES)
            {
                let h = CellHit {
                    hit,
                    tri: *tri,
                    sorted,
                };
                if first.is_none_or(|f| hit.t < f.hit.t) {
                    first = Some(h);
                }
                if last.is_none_or(|l| hit.t > l.hit.hit.t) {
                    last = Some(Exit { hit: h, edges });
                }
            }
        }
        Some((first?, last?))
    }

    /// Where the ray leaves `cell`, entered through `entered` (None for a cell the ray
    /// starts in or was carried into by the Use_Set scan): the last hit of its chord,
    /// written to `out`; false where it has none.
    fn exit(&self, ray: &Ray, cell: u32, entered: Option<&Entered>, out: &mut Exit) -> bool {
        if let Some(e) = entered {
            if let Some((g, entry_local)) = self.tetra_entry(cell, e.sorted) {
                return self.tetra_exit(ray, cell, g, e, entry_local, out);
            }
        }
        match self.chord(ray, cell, entered.map(|e| e.sorted)) {
            Some((_, last)) => {
                *out = last;
                true
            }
            None => false,
        }
    }

    /// `chord(ray, cell, Some(entry))`'s last hit for a tetrahedron, the step through a
    /// tetrahedron made cheap: its triangles are built from its four vertices directly, and
    /// share the values of its six edges, those of the entry triangle `carried` from the
    /// step into it (`bc`, `ac`, `ab` of `entry`; unknown where that step did not compute
    /// them). A step then computes the three edges to the vertex off the entry face, not
    /// nine (the reuse of Marmitt and Slusallek, "Fast ray traversal of tetrahedral and
    /// hexahedral meshes for direct volume rendering", EuroVis 2006), and every decision is
    /// the one `chord` makes: the same triangles in the same order, each edge value the
    /// same. `tetra_entry` tells where it applies.
    ///
    /// Once a triangle is hit through its inside, the other two cannot be hit when the
    /// carried values put the ray through the inside of the entry triangle: each edge
    /// value is one number for both faces that share the edge, which run along it in
    /// opposite directions (outward), so with the entry's three edges of one sign the
    /// other faces can only be crossed the other way, and with the exit's three edges of
    /// that sign too, a third face gets both signs. The search stops there.
    ///
    /// A source whose edge values follow from the view alone (EME: `view_edges`) has the
    /// faces found from the six edges' signs (`tetra_exit_by_signs`); the others test face
    /// by face, each face reading its three values in place through their slots.
    fn tetra_exit(
        &self,
        ray: &Ray,
        cell: u32,
        g: [u32; 4],
        entered: &Entered,
        entry_local: [usize; 3],
        out: &mut Exit,
    ) -> bool {
        if let Some(view) = self.faces.view_edges() {
            return self.tetra_exit_by_signs(ray, view, g, entered, entry_local, out);
        }
        let mut values = EdgeValues::<6>::UNKNOWN;
        values.put(entry_slots(entry_local), &entered.edges);
        let entered_inside = entered.edges.through_inside();
        let mut exit = LastHit::default();
        for f in 0..TETRA_TRIANGLES.len() {
            let face = TetraFace::of(&g, f);
            if face.sorted == entered.sorted {
                continue;
            }
            let hit =
                self.faces
                    .hit_sharing(ray, cell, &face.tri, face.sorted, &mut values, face.slots);
            if exit.keep(hit, &face, out) && entered_inside {
                break;
            }
        }
        exit.write_edges(&values, out)
    }

    /// `tetra_exit` from the signs of the six edges (as Marmitt and Slusallek find the exit
    /// face): a face's weights are the values of its three edges along its cycle, so once
    /// the entry's three values and the three to the apex (the vertex off the entry face)
    /// are resolved, which faces pass the triangle test's sign test is a few comparisons,
    /// and the rest of the test (the crossing, the hit's parameter and weights) runs only
    /// for those: the exit face alone where the ray leaves through a face's inside. They
    /// are taken in the face-by-face order, each value the one that test resolves
    /// (`EdgeValues::resolve_edge`): the same decisions, bit for bit. (A value resolved
    /// here that the face tests would have left rounded is never read rounded: every
    /// later decision resolves it first, to this same value.)
    ///
    /// The entry's sorted vertices `a < b < c` (global indices) and the apex `d` frame
    /// the step: the entry's values are `bc`, `ac`, `ab`, the apex's `ad`, `bd`, `cd`
    /// (each from its smaller index). The side face off entry vertex `k` has the entry's
    /// edge `k` (`EDGE_ENDS`) and the apex's edges of the other two.
    fn tetra_exit_by_signs(
        &self,
        ray: &Ray,
        view: &ViewFrame,
        g: [u32; 4],
        entered: &Entered,
        entry_local: [usize; 3],
        out: &mut Exit,
    ) -> bool {
        let points = &self.mesh.points;
        let s = entered.sorted;
        let apex_local = 6 - entry_local.iter().sum::<usize>();
        let d = g[apex_local];
        let (pe, pd) = (s.map(|v| points[v as usize]), points[d as usize]);
        let entered_inside = entered.edges.through_inside();
        let mut entry = entered.edges;
        let params = |(p, q)| edge_params(view, p, q);
        for (k, [i, j]) in EDGE_ENDS.into_iter().enumerate() {
            entry.resolve_edge(k, ray, || (pe[i], pe[j]), params);
        }
        // The apex's edges, each from its smaller index; `toward[k]` the value from entry
        // vertex `k` to the apex (negated where the apex comes first: exact). (The ends
        // loaded by index: choosing between two loaded points took blends of every word.)
        // (Called three times over, not looped: the loop kept its slots in memory.)
        let mut apex = EdgeValues::<3>::UNKNOWN;
        let toward = [
            toward_apex(&mut apex, 0, ray, view, points, s, d),
            toward_apex(&mut apex, 1, ray, view, points, s, d),
            toward_apex(&mut apex, 2, ray, view, points, s, d),
        ];
        // Each side face's weights along its cycle `i -> j -> d` (`[i, j]` = EDGE_ENDS[k]):
        // the entry's edge from i to j (bc, ca, ab: `ac` negated), then j -> d and d -> i.
        let along = [entry.value(0), -entry.value(1), entry.value(2)];
        let mut passing = 0u8;
        let mut side_of = [0; 4];
        for (k, [i, j]) in EDGE_ENDS.into_iter().enumerate() {
            let (i, j) = if k == 1 { (j, i) } else { (i, j) };
            let w = [along[k], toward[j], -toward[i]];
            let one_sign = (w[0] >= 0.0 && w[1] >= 0.0 && w[2] >= 0.0)
                || (w[0] <= 0.0 && w[1] <= 0.0 && w[2] <= 0.0);
            let f = TETRA_FACE_OFF[entry_local[k]];
            side_of[f] = k;
            passing |= u8::from(one_sign) << f;
        }
        let mut found = false;
        while passing != 0 {
            let f = passing.trailing_zeros() as usize;
            passing &= passing - 1;
            let k = side_of[f];
            let [i, j] = EDGE_ENDS[k];
            // The face's sorted vertices and their edges bc, ac, ab, by where the apex
            // comes among its two entry vertices.
            let (sorted, at, parts) = if d < s[i] {
                (
                    [d, s[i], s[j]],
                    [pd, pe[i], pe[j]],
                    [(&entry, k), (&apex, j), (&apex, i)],
                )
            } else if d < s[j] {
                (
                    [s[i], d, s[j]],
                    [pe[i], pd, pe[j]],
                    [(&apex, j), (&entry, k), (&apex, i)],
                )
            } else {
                (
                    [s[i], s[j], d],
                    [pe[i], pe[j], pd],
                    [(&apex, j), (&apex, i), (&entry, k)],
                )
            };
            let edges = EdgeValues::gather(parts);
            let Some(hit) = edges.hit_past_signs(ray, at, OWN_EDGES) else {
                continue;
            };
            if !found || hit.t > out.hit.hit.t {
                let tri = CellTriangle {
                    local: f as u8,
                    face: f as u8,
                    verts: TETRA_TRIANGLES[f].map(|v| g[v]),
                    off_diagonal: NOT_SPLIT,
                };
                *out = Exit {
                    hit: CellHit { hit, tri, sorted },
                    edges,
                };
                found = true;
            }
            if entered_inside && hit.zeros == 0 {
                break;
            }
        }
        found
    }

    /// Where `tetra_exit` takes the step out of `cell`, entered through the triangle with
    /// sorted vertices `entry`: a tetrahedron, whose four vertices it returns with the
    /// local positions of the entry's. None for another cell, and where `entry` is not a
    /// face of the cell (a grid that does not conform): `chord` takes those.
    #[inline]
    fn tetra_entry(&self, cell: u32, entry: [u32; 3]) -> Option<([u32; 4], [usize; 3])> {
        if self.mesh.cells.kind(cell as usize) != CellType::Tetra {
            return None;
        }
        let g: [u32; 4] = self.mesh.cells.vertices(cell as usize).try_into().ok()?;
        let local = |v: u32| g.iter().position(|&x| x == v);
        Some((g, [local(entry[0])?, local(entry[1])?, local(entry[2])?]))
    }

    /// Tolerance on ray parameters when matching the exit of one cell with the entry of
    /// another computed through a different triangle: far above rounding, far below cells.
    fn tolerance(&self, t: f64) -> f64 {
        1e-10 * (t.abs() + self.mesh.diagonal)
    }

    /// Section 3.3: the cell that carries the ray on from parameter `t`, searched in the
    /// `Use_Set` of every vertex of `cell`. Returns it with the field at `t`, choosing the
    /// candidate reaching farthest (lowest index on ties), or None when the ray leaves the
    /// volume here.
    ///
    /// Where the ray passes exactly through a vertex or along an edge that `cell` only
    /// touches at a point, the cell that goes on may share no vertex with it; the scan then
    /// widens once, to the Use_Sets of the vertices of the cells that touch the point.
    /// The cells seen are kept on the stack (a heap list only past `CellList`'s capacity).
    fn scan_use_sets(&self, ray: &Ray, cell: u32, t: f64) -> Option<(u32, f64)> {
        let mut seen = CellList::default();
        seen.push(cell);
        let mut touching = CellList::default();
        let mut best: Option<(u32, f64, f64)> = None;
        let at = ScanPoint::new(ray, t, self.tolerance(t), self.mesh.diagonal);
        self.scan_from(ray, &at, &[cell], &mut seen, &mut touching, &mut best);
        if best.is_none() {
            let mut unused = CellList::default();
            self.scan_from(
                ray,
                &at,
                touching.as_slice(),
                &mut seen,
                &mut unused,
                &mut best,
            );
        }
        best.map(|(d, _, s)| (d, s))
    }

    /// One round of the scan: the cells of the Use_Sets of the vertices of `sources` not
    /// `seen` yet; those whose chord holds `t` go to `touching`, and the one reaching
    /// farthest beyond `t` to `best` (cell, reach, field at `t`).
    fn scan_from(
        &self,
        ray: &Ray,
        at: &ScanPoint,
        sources: &[u32],
        seen: &mut CellList,
        touching: &mut CellList,
        best: &mut Option<(u32, f64, f64)>,
    ) {
        for &source in sources {
            for &v in self.mesh.cells.vertices(source as usize) {
                for &d in self.mesh.use_set().of(v) {
                    if seen.contains(d) {
                        continue;
                    }
                    seen.push(d);
                    if self.consider(ray, at, d, best) {
                        touching.push(d);
                    }
                }
            }
        }
    }

    /// One candidate of the scan: whether its chord holds `t`; if it also reaches beyond
    /// `t` farther than `best` (lowest index on ties), it becomes `best`.
    fn consider(
        &self,
        ray: &Ray,
        at: &ScanPoint,
        d: u32,
        best: &mut Option<(u32, f64, f64)>,
    ) -> bool {
        if !self.may_hold(at, d) {
            return false;
        }
        let (t, tol) = (at.t, at.tol);
        let Some((a, b)) = self.chord(ray, d, None) else {
            return false;
        };
        let b = b.hit;
        if a.hit.t > t + tol || b.hit.t < t - tol {
            return false;
        }
        if b.hit.t > t {
            let better = match *best {
                None => true,
                Some((id, reach, _)) => b.hit.t > reach || (b.hit.t == reach && d < id),
            };
            if better {
                let (sa, sb) = (self.scalar(d, &a), self.scalar(d, &b));
                let f = ((t - a.hit.t) / (b.hit.t - a.hit.t)).clamp(0.0, 1.0);
                *best = Some((d, b.hit.t, sa + (sb - sa) * f));
            }
        }
        true
    }

    /// Whether the chord of cell `d` may hold `at.t`: false when the cell's vertices all
    /// lie on one side of the ray (across it, by more than the margin), or all before or
    /// all beyond `t` along it (by more than twice the tolerance). Every hit of a ray on
    /// a triangle has its parameter between those of the triangle's vertices (ray_triangle
    /// clamps it there) and the ray passing through the triangle, so a cell this rejects
    /// is one `consider` would reject, at a few products a vertex instead of a chord.
    fn may_hold(&self, at: &ScanPoint, d: u32) -> bool {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for &v in self.mesh.cells.vertices(d as usize) {
            let q = sub(self.mesh.points[v as usize], at.origin);
            for (k, axis) in [at.along, at.across[0], at.across[1]].iter().enumerate() {
                let x = q[0] * axis[0] + q[1] * axis[1] + q[2] * axis[2];
                lo[k] = lo[k].min(x);
                hi[k] = hi[k].max(x);
            }
        }
        let slack = 2.0 * at.tol;
        !(lo[0] > at.t + slack
            || hi[0] < at.t - slack
            || lo[1] > at.margin
            || hi[1] < -at.margin
            || lo[2] > at.margin
            || hi[2] < -at.margin)
    }

    /// The scan narrowed to where the ray left `cell`: `exit` puts it exactly on a vertex
    /// of its triangle (two zero weights) or on an edge (one), and in a conforming grid
    /// every cell the ray goes on into holds that point, so has that vertex, or both ends
    /// of that edge. The candidates are the cells of the vertex's Use_Set, or those of
    /// one end's Use_Set that have the other end: a handful (4 around an edge of a
    /// hexahedral grid), where the Use_Sets of all the cell's vertices hold dozens. None
    /// when none goes on (the full scan then looks wider).
    fn scan_carrier(&self, ray: &Ray, cell: u32, exit: &CellHit) -> Option<(u32, f64)> {
        let zeros = exit.hit.zeros & 7;
        let (pivot, other) = match zeros.count_ones() {
            1 => {
                let i = zeros.trailing_zeros() as usize;
                (exit.sorted[(i + 1) % 3], Some(exit.sorted[(i + 2) % 3]))
            }
            2 => (exit.sorted[(!zeros & 7).trailing_zeros() as usize], None),
            _ => return None,
        };
        let mut best = None;
        let at = ScanPoint::new(
            ray,
            exit.hit.t,
            self.tolerance(exit.hit.t),
            self.mesh.diagonal,
        );
        for &d in self.mesh.use_set().of(pivot) {
            if d != cell && other.is_none_or(|o| self.mesh.cells.vertices(d as usize).contains(&o))
            {
                self.consider(ray, &at, d, &mut best);
            }
        }
        best.map(|(d, _, s)| (d, s))
    }

    /// Composites the segment of `cell` between two (parameter, field) points; true once
    /// the ray can stop (opaque, or past its clip range). With the cell's own
    /// interpolation, a hexahedron, wedge or pyramid hands the integrator its own field
    /// along the segment (`cell_segment`); a tetrahedron's is linear either way.
    fn composite<K: SegmentSink>(
        &self,
        out: &mut K,
        ray: &Ray,
        cell: u32,
        from: (f64, f64),
        to: (f64, f64),
    ) -> bool {
        let own = self.interpolation == Interpolation::Cell
            && self.mesh.cells.kind(cell as usize) != CellType::Tetra;
        let past_end = if let Some(s) = self.mesh.cell_value(cell) {
            // A cell field is constant inside the cell and jumps at its faces: the segment
            // takes the cell's value at both ends, whatever the march carried in from the
            // face of the cell before (a ramp from the last cell's value otherwise).
            out.span(self.integrator, ray, (from.0, s), (to.0, s))
        } else if own {
            cell_segment::composite(
                out,
                self.integrator,
                ray,
                self.mesh,
                cell as usize,
                from,
                to,
                self.field_tolerance,
            )
        } else {
            out.span(self.integrator, ray, from, to)
        };
        past_end || (self.opacity_threshold < 1.0 && out.alpha() >= self.opacity_threshold)
    }

    /// Marches one ray from where it starts inside the volume, if it does, then from its
    /// sorted entry points, handing every segment to `color`: its walk, stepped to its end.
    pub fn trace<K: SegmentSink>(
        &self,
        ray: &Ray,
        start: Option<Entry>,
        entries: &[Entry],
        color: &mut K,
    ) -> PixelTrace {
        let mut walk = Walk::new(*ray, start, entries);
        while walk.step(self, Ahead::Whole, color) {}
        walk.trace
    }

    /// Where a march from `entry` stands before its first step.
    fn enter(&self, entry: &Entry) -> At {
        At {
            cell: entry.cell,
            t_in: entry.t,
            s_in: entry.s,
            entered: (entry.local != NO_TRIANGLE).then(|| {
                let tri = &self.triangles(entry.cell).tris[entry.local as usize];
                Entered {
                    sorted: sorted_triangle(tri.verts).0,
                    edges: EdgeValues::UNKNOWN,
                }
            }),
            through_face: entry.through_face,
            exit: Exit::UNSET,
            known_exit: false,
        }
    }

    /// One step of the march standing at `at`: out of its cell, compositing what lies in
    /// `seen`, into the next cell or to the march's end; counted in `out`.
    fn step<K: SegmentSink>(
        &self,
        ray: &Ray,
        seen: &Ray,
        at: &mut At,
        ahead: Ahead,
        out: &mut PixelTrace,
        color: &mut K,
    ) -> Step {
        out.cell_steps += 1;
        // Each cell is visited at most once per segment and segments start at distinct
        // entries, so this bound is never reached by a correct march: it only guards
        // against a mesh whose cells overlap in ways no valid grid does.
        if u64::from(out.cell_steps) > 4 * self.mesh.cells.len() as u64 + 1024 {
            return Step::End(End::Stop { lost: true });
        }
        // A ray through a cell that folds over a neighbour is marked failed (`folds`).
        if FOLDS && self.mesh.is_folded(at.cell) {
            out.failed = true;
        }
        let found = std::mem::take(&mut at.known_exit)
            || self.exit(ray, at.cell, at.entered.as_ref(), &mut at.exit);
        let exit = found.then_some(&at.exit.hit);
        match self.crossing(Crossed::Exit(exit, at.t_in)) {
            Crossing::Inside => self.plain_step(seen, at, ahead, color),
            Crossing::Degenerate => {
                out.degenerate_events += 1;
                let exit = found.then_some(at.exit);
                self.degenerate_step(ray, seen, at, exit.as_ref(), color)
            }
            Crossing::Lost => Step::End(End::Stop { lost: true }),
        }
    }

    /// How the ray crosses a face: into the volume at an entry point, or out of the cell
    /// it came into at `t_in` (`exit`: the last hit of the cell's chord, None where it has
    /// none). Through the inside of the face (a quad's split diagonal too: both halves
    /// lead to the same cell), or at a degenerate point: an edge or a vertex, a hit behind
    /// `t_in`, no exit at all. The one place where the march of Bunyk et al. differs:
    /// their faces mark a test single precision may have got wrong as one at an edge, and
    /// at a degenerate point they cannot tell where the ray goes (Table 2), so its
    /// traversal is lost there; ME and EME search on (section 3.3), and start a march at
    /// an entry at an edge as at any other.
    fn crossing(&self, crossed: Crossed<'_>) -> Crossing {
        let robust = self.faces.handles_degeneracies();
        let inside = match crossed {
            Crossed::Entry(entry) => robust || entry.through_face,
            Crossed::Exit(Some(h), t_in) if robust => {
                h.hit.t > t_in && (!h.hit.on_edge || h.tri.on_diagonal_only(h.sorted, h.hit.zeros))
            }
            Crossed::Exit(Some(h), t_in) => h.hit.t >= t_in && !h.hit.on_edge,
            Crossed::Exit(None, _) => false,
        };
        match (inside, robust) {
            (true, _) => Crossing::Inside,
            (false, true) => Crossing::Degenerate,
            (false, false) => Crossing::Lost,
        }
    }

    /// The step out of `at.cell` through the inside of its exit face (`at.exit`): the
    /// segment composited, then into the cell across the face, or out of the volume.
    fn plain_step<K: SegmentSink>(
        &self,
        seen: &Ray,
        at: &mut At,
        ahead: Ahead,
        color: &mut K,
    ) -> Step {
        let h = &at.exit.hit;
        let s_out = self.scalar(at.cell, h);
        // The next cell is known before this one's segment is composited: its data are
        // asked for now and arrive meanwhile (a chain of misses in a mesh past the caches).
        let next = self.faces.across(at.cell, &h.tri);
        match ahead {
            Ahead::Whole => self.mesh.prefetch_cell(next),
            Ahead::Own => self.mesh.prefetch_cell_own(next),
        }
        if self.composite(color, seen, at.cell, (at.t_in, at.s_in), (h.hit.t, s_out)) {
            return Step::End(End::Stop { lost: false });
        }
        if next == at.cell {
            // Left through an external face: on to the next entry point.
            return Step::End(End::NewEntry {
                t: h.hit.t,
                lost: false,
            });
        }
        // Out of a flat cell the step may lead back into the cell the ray just left (its
        // faces lie in one plane): no way on from there is then a way out, not a lost ray.
        let through_face = !self.mesh.is_flat(at.cell);
        let (t, entered) = (h.hit.t, at.exit.entered());
        at.go(next, t, s_out, Some(entered), through_face);
        Step::Next
    }

    /// The step out of `at.cell` at a degenerate point (`crossing`): the segment up to the
    /// exit, where it lies ahead, composited, then on into the cell across the exit face
    /// where that cell carries the ray on, else into the cell a Use_Set scan finds, else
    /// out of the volume.
    fn degenerate_step<K: SegmentSink>(
        &self,
        ray: &Ray,
        seen: &Ray,
        at: &mut At,
        exit: Option<&Exit>,
        color: &mut K,
    ) -> Step {
        let ahead = exit.filter(|e| e.hit.hit.t > at.t_in);
        let mut t_here = at.t_in;
        if let Some(e) = ahead {
            let h = &e.hit;
            let s_out = self.scalar(at.cell, h);
            if self.composite(color, seen, at.cell, (at.t_in, at.s_in), (h.hit.t, s_out)) {
                return Step::End(End::Stop { lost: false });
            }
            t_here = h.hit.t;
            if let Some((next, last)) = self.carried_across(ray, at.cell, h) {
                at.go(next, t_here, s_out, Some(e.entered()), false);
                at.exit = last;
                at.known_exit = true;
                return Step::Next;
            }
        }
        // An exit through the inside of a face of a tetrahedron that lies behind the entry:
        // the face is the ray's way out (its signs are exact; a tetrahedron is convex, so
        // the ray has one), its parameter is not. A ray within rounding of the face planes
        // of cells a millionth of the mesh thick gets crossings that ill-conditioned
        // (exits 2.7e-6 behind, the tolerance 9.5e-7), cell after cell. It goes on into
        // the tetrahedron across from where it came in, the segment here of no length (its
        // true length is about the thin cell's width over the ray's slope to it). Only
        // within `grazing_tolerance`: an exit farther behind is a fold of the mesh (cells
        // overlapping), not rounding, and the scans decide. Not so out of other cells
        // either: their faces split into triangles need not be convex together (a ray
        // may leave and come back).
        let grazed = |e: &&Exit| {
            !e.hit.hit.on_edge && e.hit.hit.t >= t_here - self.grazing_tolerance(t_here)
        };
        if let Some(e) = exit.filter(|e| ahead.is_none() && grazed(e)) {
            let next = self.faces.across(at.cell, &e.hit.tri);
            let tetrahedron = |c: u32| {
                self.mesh.cells.kind(c as usize) == CellType::Tetra && !self.mesh.is_flat(c)
            };
            if next != at.cell && tetrahedron(at.cell) && tetrahedron(next) {
                let s_out = self.scalar(at.cell, &e.hit);
                at.go(next, t_here, s_out, Some(e.entered()), true);
                return Step::Next;
            }
        }
        let carried = ahead.and_then(|e| self.scan_carrier(ray, at.cell, &e.hit));
        match carried.or_else(|| self.scan_use_sets(ray, at.cell, t_here)) {
            Some((next, s)) => {
                at.go(next, t_here, s, None, false);
                Step::Next
            }
            // No cell goes on from here: the ray leaves the volume, unless it came in
            // through a face and found no way out, or it is not where the volume ends.
            None => Step::End(End::NewEntry {
                t: t_here,
                lost: (exit.is_none() && at.through_face)
                    || exit.is_some_and(|e| self.lost_inside(ray, at, &e.hit)),
            }),
        }
    }

    /// Whether a step that found `exit` but no cell to go on into has lost the ray inside
    /// the volume (rather than seen it leave): the exit lies behind where the ray came in
    /// by more than the tolerance (which made the step degenerate, `crossing`), through a
    /// face with a cell across, neither cell flat (a flat cell's steps may lead back,
    /// `plain_step`), and the ray meets no outer face near there (`at_boundary`). A ray
    /// within rounding of the face planes of cells a millionth of the mesh thick does
    /// this: their crossing parameters are that ill-conditioned.
    fn lost_inside(&self, ray: &Ray, at: &At, exit: &CellHit) -> bool {
        let t = at.t_in;
        let across = self.faces.across(at.cell, &exit.tri);
        exit.hit.t < t - self.tolerance(t)
            && across != at.cell
            && !self.mesh.is_flat(at.cell)
            && !self.mesh.is_flat(across)
            && !self.at_boundary(ray, exit, t)
    }

    /// How far off the crossings of a ray grazing the face planes of cells a millionth of
    /// the mesh thick may lie: 1e4 tolerances (1e-6 of the ray's parameter and the mesh's
    /// size), wide against their ill-conditioning (an exit 2.7e-6 behind where the
    /// tolerance is 9.5e-7), narrow against the cells of the mesh.
    fn grazing_tolerance(&self, t: f64) -> f64 {
        1e4 * self.tolerance(t)
    }

    /// Whether the ray meets an outer face of the volume near `t`, among the cells of the
    /// Use_Sets of the vertices of `exit`'s triangle: within `grazing_tolerance`, wide
    /// because crossings near an exit this far off are ill-conditioned, narrow against
    /// the cells a lost ray is inside of.
    fn at_boundary(&self, ray: &Ray, exit: &CellHit, t: f64) -> bool {
        let tol = self.grazing_tolerance(t);
        let use_set = self.mesh.use_set();
        exit.tri
            .verts
            .iter()
            .flat_map(|&v| use_set.of(v))
            .any(|&d| {
                self.triangles(d).as_slice().iter().any(|tri| {
                    if self.faces.across(d, tri) != d {
                        return false;
                    }
                    let (sorted, _) = sorted_triangle(tri.verts);
                    let mut edges = EdgeValues::<3>::UNKNOWN;
                    self.faces
                        .hit_sharing(ray, d, tri, sorted, &mut edges, OWN_EDGES)
                        .is_some_and(|h| (h.t - t).abs() <= tol)
                })
            })
    }

    /// The cell across the exit face `h` of `cell` and the last hit of its chord, where
    /// that cell carries the ray on from an exit at an edge or a vertex of the face. Where
    /// the ray runs on along the boundary of the cell across (in a face plane, along an
    /// edge: a grid seen along its axes) or into it, that cell's chord reaches clearly
    /// beyond the exit point, and the cell carries the ray on (convex, it holds the ray
    /// between the exit point on its face and its own exit): no Use_Set scan. A ray
    /// crossing the edge into a cell the face's neighbour only touches gets a chord ending
    /// at the exit point, and the scan.
    fn carried_across(&self, ray: &Ray, cell: u32, h: &CellHit) -> Option<(u32, Exit)> {
        let next = self.faces.across(cell, &h.tri);
        if next == cell {
            return None;
        }
        let (_, last) = self.chord(ray, next, Some(h.sorted))?;
        (last.hit.hit.t > h.hit.t + self.tolerance(h.hit.t)).then_some((next, last))
    }
}

/// Where the march stands: in `cell` since parameter `t_in`, with the field `s_in` there.
struct At {
    cell: u32,
    t_in: f64,
    s_in: f64,
    /// The triangle the ray came into `cell` through; None for a cell the ray starts in or
    /// was carried into by the Use_Set scan.
    entered: Option<Entered>,
    /// The ray came into `cell` through the inside of a face: it must then find a way
    /// out, and not finding one is a lost traversal.
    through_face: bool,
    /// The exit of `cell`, where the step found one (`Tracer::exit` writes it here).
    exit: Exit,
    /// The step into `cell` already found its exit (`carried_across`).
    known_exit: bool,
}

/// One ray's march through one volume, resumable a cell step at a time: where it stands
/// among its entry points (the start inside the volume first, then the pixel's sorted
/// entries), how far it has been marched, and the march from the current entry while one
/// runs. `Tracer::trace` steps one walk to its end; `cast_rays` keeps several in flight.
struct Walk<'e> {
    ray: Ray,
    /// The ray as the current march composites it: from where the ray last left the
    /// volume on.
    seen: Ray,
    start: Option<Entry>,
    entries: &'e [Entry],
    /// How far the ray has been marched: where it last left the volume.
    t_cur: f64,
    last: LastStart,
    /// Where the march from the current entry stands; None between marches.
    at: Option<At>,
    trace: PixelTrace,
}

impl<'e> Walk<'e> {
    fn new(ray: Ray, start: Option<Entry>, entries: &'e [Entry]) -> Walk<'e> {
        Walk {
            ray,
            seen: ray,
            start,
            entries,
            t_cur: f64::NEG_INFINITY,
            last: LastStart::default(),
            at: None,
            trace: PixelTrace::default(),
        }
    }

    /// One cell step of the ray, a march begun first at its next entry point where none
    /// runs, handing its segment to `color`; false once the ray is done.
    fn step<S: FaceSource, K: SegmentSink, const FOLDS: bool>(
        &mut self,
        tracer: &Tracer<'_, S, FOLDS>,
        ahead: Ahead,
        color: &mut K,
    ) -> bool {
        if self.at.is_none() {
            self.begin(tracer);
        }
        let Some(at) = &mut self.at else {
            return false;
        };
        match tracer.step(&self.ray, &self.seen, at, ahead, &mut self.trace, color) {
            Step::Next => true,
            Step::End(End::NewEntry { t, lost }) => {
                self.trace.failed |= lost;
                self.t_cur = self.t_cur.max(t);
                self.at = None;
                true
            }
            Step::End(End::Stop { lost }) => {
                self.trace.failed |= lost;
                self.stop();
                false
            }
        }
    }

    /// Begins the march from the next entry not passed over (`LastStart`), where one is
    /// left and the ray is not lost at it.
    fn begin<S: FaceSource, const FOLDS: bool>(&mut self, tracer: &Tracer<'_, S, FOLDS>) {
        while let Some(entry) = self.start.take().or_else(|| self.next_entry()) {
            if self
                .last
                .passes_over(&entry, self.t_cur, tracer.tolerance(entry.t))
            {
                continue;
            }
            if tracer.crossing(Crossed::Entry(&entry)) == Crossing::Lost {
                self.trace.failed = true;
                self.stop();
                return;
            }
            // In a valid grid every entry lies beyond where the ray left the volume last.
            // Cells that overlap (pieces of a mesh pushed into each other) put entries
            // behind it: march from them anyway, compositing only what lies beyond, so the
            // ray sees the union of the pieces, as ZSweep does.
            self.seen.t_min = self.ray.t_min.max(self.t_cur);
            self.at = Some(tracer.enter(&entry));
            return;
        }
    }

    fn next_entry(&mut self) -> Option<Entry> {
        let (entry, rest) = self.entries.split_first()?;
        self.entries = rest;
        Some(*entry)
    }

    /// The ray is done: no entry is marched from any more.
    fn stop(&mut self) {
        self.at = None;
        self.entries = &[];
    }
}

impl Exit {
    /// The place of an exit not found yet (no march reads it before `Tracer::exit`
    /// writes it).
    const UNSET: Exit = Exit {
        hit: CellHit {
            hit: Hit {
                t: f64::NAN,
                lambda: [0.0; 3],
                on_edge: false,
                zeros: 0,
                positive: false,
            },
            tri: CellTriangle {
                local: 0,
                face: 0,
                verts: [0; 3],
                off_diagonal: NOT_SPLIT,
            },
            sorted: [0; 3],
        },
        edges: EdgeValues::UNKNOWN,
    };

    /// How the cell across this exit is entered.
    fn entered(&self) -> Entered {
        Entered {
            sorted: self.hit.sorted,
            edges: self.edges,
        }
    }
}

impl At {
    /// Into cell `next` at `t` (field `s`), entered through `entered`.
    fn go(&mut self, next: u32, t: f64, s: f64, entered: Option<Entered>, through_face: bool) {
        self.cell = next;
        self.t_in = t;
        self.s_in = s;
        self.entered = entered;
        self.through_face = through_face;
    }
}

/// What of the next cell's data a plain step asks for once it knows the cell: all of it
/// (`Mesh::prefetch_cell`: the points wait there on the vertex indices, both read in one
/// step), or, for a ray in flight with others, only what needs no read of the mesh
/// (`Mesh::prefetch_cell_own`): the loop asks for the points once the other rays' steps
/// have given the vertex indices time to arrive (`CastVolume::cast_tile`).
#[derive(Clone, Copy)]
enum Ahead {
    Whole,
    Own,
}

/// What a step of the march did: into the next cell (the march's `At` moved there), or
/// the end of the march.
enum Step {
    Next,
    End(End),
}

/// How a march from one entry point ended.
enum End {
    /// Out of the volume at parameter `t`: on to the next entry point; `lost` where the
    /// ray came in through a face and found no way out.
    NewEntry { t: f64, lost: bool },
    /// The ray is done: opaque or past its clip range, or `lost`.
    Stop { lost: bool },
}

/// Where `Tracer::crossing` looks: an entry point, or an exit from the cell the ray
/// came into at a parameter.
enum Crossed<'h> {
    Entry(&'h Entry),
    Exit(Option<&'h CellHit>, f64),
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Crossing {
    /// Through the inside of a face: the plain step.
    Inside,
    /// At a degenerate point (section 3.3): the degenerate step.
    Degenerate,
    /// Where Bunyk et al. lose the pixel's traversal.
    Lost,
}

/// Where the last march of a ray started: a ray entering at an edge or vertex meets every
/// boundary triangle there, and once a march from that point has gone on, the other
/// entries at the point's edges would only walk the same way again. (Two entries through
/// the insides of faces at one point are coincident faces of pieces that overlap: both are
/// marched.) Entries through the two halves of a quad at its split diagonal are one entry
/// through the face: the second one is passed over like an edge's.
struct LastStart {
    t: f64,
    face: (u32, u8),
}

impl Default for LastStart {
    fn default() -> LastStart {
        LastStart {
            t: f64::NAN,
            face: (u32::MAX, NO_TRIANGLE),
        }
    }
}

impl LastStart {
    /// Whether `entry` is passed over, the ray marched to `t_cur` (`tol`: the tolerance
    /// at the entry); if not, it is the last start from now on.
    fn passes_over(&mut self, entry: &Entry, t_cur: f64, tol: f64) -> bool {
        let same_face = (entry.cell, entry.face) == self.face && entry.face != NO_TRIANGLE;
        if (!entry.through_face || same_face)
            && entry.t < t_cur - tol
            && (entry.t - self.t).abs() <= tol
        {
            return true;
        }
        self.t = entry.t;
        self.face = (entry.cell, entry.face);
        false
    }
}

/// The check that the tetrahedron step decides as the chord, run by each face source's
/// tests (`methods::eme`, `methods::me`), which this module does not depend on.
#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::camera::{Camera, Projection};
    use crate::integration::Integration;
    use crate::mesh::{MeshOptions, ScalarInput};
    use crate::mesh_input::CellInput;
    use crate::progress::Progress;
    use crate::transfer::TransferFunction;

    /// A 2 x 2 x 2 lattice of cubes, six tetrahedra each around its main diagonal: a ray
    /// down an axis or a diagonal through pixel centres on half units meets vertices,
    /// edges and face planes exactly.
    pub(crate) fn lattice_tetrahedra() -> Mesh {
        const N: usize = 2;
        const SIX: [[usize; 4]; 6] = [
            [0, 1, 2, 6],
            [0, 2, 3, 6],
            [0, 3, 7, 6],
            [0, 7, 4, 6],
            [0, 4, 5, 6],
            [0, 5, 1, 6],
        ];
        let m = (N + 1) as i64;
        let id = |i: usize, j: usize, k: usize| (i as i64) + m * ((j as i64) + m * k as i64);
        let mut points = Vec::new();
        for k in 0..=N {
            for j in 0..=N {
                for i in 0..=N {
                    points.extend([i as f64, j as f64, k as f64]);
                }
            }
        }
        let mut conn = Vec::new();
        for k in 0..N {
            for j in 0..N {
                for i in 0..N {
                    let h = [
                        id(i, j, k),
                        id(i + 1, j, k),
                        id(i + 1, j + 1, k),
                        id(i, j + 1, k),
                        id(i, j, k + 1),
                        id(i + 1, j, k + 1),
                        id(i + 1, j + 1, k + 1),
                        id(i, j + 1, k + 1),
                    ];
                    conn.extend(SIX.iter().flat_map(|t| t.map(|a| h[a])));
                }
            }
        }
        let scalars: Vec<f64> = (0..points.len() / 3).map(|i| i as f64).collect();
        Mesh::new(
            &points,
            CellInput::Uniform {
                kind: CellType::Tetra,
                conn: &conn,
            },
            ScalarInput::Point(&scalars),
            &MeshOptions::default(),
        )
        .unwrap()
    }

    /// Cameras looking at the lattice down an axis, along a face diagonal and along the
    /// main diagonal, pixel centres every half unit (on vertices and edges), both projections.
    pub(crate) fn cameras(mesh: &Mesh) -> Vec<Camera> {
        let s = 1.0 / 2f64.sqrt();
        let t = 1.0 / 3f64.sqrt();
        // cam_to_world rotations (columns: right, up, backward) and eye positions.
        let views: [([[f64; 3]; 3], [f64; 3]); 3] = [
            (
                [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                [1.0, 1.0, 7.0],
            ),
            (
                [[s, 0.0, s], [-s, 0.0, s], [0.0, 1.0, 0.0]],
                [6.0, 6.0, 1.0],
            ),
            (
                [[s, -s * t, t], [-s, -s * t, t], [0.0, 2.0 * s * t, t]],
                [7.0, 7.0, 7.0],
            ),
        ];
        let mut out = Vec::new();
        for (r, eye) in views {
            let m = [
                [r[0][0], r[0][1], r[0][2], eye[0]],
                [r[1][0], r[1][1], r[1][2], eye[1]],
                [r[2][0], r[2][1], r[2][2], eye[2]],
                [0.0, 0.0, 0.0, 1.0],
            ];
            out.push(
                Camera::new(
                    m,
                    Projection::Orthographic,
                    17,
                    17,
                    [-4.25, 4.25, -4.25, 4.25],
                    None,
                    None,
                )
                .unwrap()
                .for_points(&mesh.points),
            );
            out.push(
                Camera::new(
                    m,
                    Projection::Perspective,
                    17,
                    17,
                    [-0.6, 0.6, -0.6, 0.6],
                    None,
                    None,
                )
                .unwrap()
                .for_points(&mesh.points),
            );
        }
        out
    }

    /// For every pixel ray of `cameras(mesh)`, every cell and every face of it as the
    /// entry, with the entry's edge values as the step into the cell leaves them (through
    /// the test of the same triangle) and with none known: the tetrahedron step's exit is
    /// the chord's, bit for bit. `faces` makes the face source of a camera.
    pub(crate) fn assert_tetra_step_is_the_chord<S: FaceSource>(
        mesh: &Mesh,
        faces: impl Fn(&Camera) -> S,
    ) {
        let tf = TransferFunction::new(&[[1.0, 1.0, 1.0, 1.0]], (0.0, 1.0), 1.0).unwrap();
        let integrator = Integrator::new(Integration::Average, &tf, 1.0);
        let (mut compared, mut at_edges, mut carried_known) = (0, 0, 0);
        for camera in cameras(mesh) {
            let faces = faces(&camera);
            let tracer: Tracer<'_, _, false> = Tracer {
                mesh,
                integrator: &integrator,
                faces: &faces,
                opacity_threshold: 1.0,
                interpolation: Interpolation::Faces,
                field_tolerance: cell_segment::field_tolerance(&tf),
            };
            for (row, col) in (0..17).flat_map(|r| (0..17).map(move |c| (r, c))) {
                let ray = camera.ray(row, col);
                for cell in 0..mesh.cells.len() as u32 {
                    for entry in tracer.triangles(cell).as_slice() {
                        let sorted = sorted_triangle(entry.verts).0;
                        let mut carried = EdgeValues::UNKNOWN;
                        faces.hit_sharing(&ray, cell, entry, sorted, &mut carried, OWN_EDGES);
                        carried_known += usize::from(carried.all_known());
                        for edges in [carried, EdgeValues::UNKNOWN] {
                            let want = tracer
                                .chord(&ray, cell, Some(sorted))
                                .map(|(_, last)| last.hit);
                            let (g, entry_local) = tracer
                                .tetra_entry(cell, sorted)
                                .expect("the entry is a face of the cell");
                            let mut exit = Exit::UNSET;
                            let entered = Entered { sorted, edges };
                            let got = tracer
                                .tetra_exit(&ray, cell, g, &entered, entry_local, &mut exit)
                                .then_some(exit.hit);
                            compared += 1;
                            match (want, got) {
                                (None, None) => {}
                                (Some(w), Some(g)) => {
                                    at_edges += usize::from(w.hit.zeros != 0);
                                    assert_eq!((w.tri, w.sorted, w.hit.zeros, w.hit.positive, w.hit.on_edge), (g.tri, g.sorted, g.hit.zeros, g.hit.positive, g.hit.on_edge));
                                    assert_eq!(w.hit.t.to_bits(), g.hit.t.to_bits());
                                    assert_eq!(w.hit.lambda.map(f64::to_bits), g.hit.lambda.map(f64::to_bits));
                                }
                                (w, g) => panic!("cell {cell} entered by {sorted:?}, ray ({row}, {col}): chord {:?}, tetrahedron step {:?}", w.map(|h| h.sorted), g.map(|h| h.sorted)),
                            }
                        }
                    }
                }
            }
        }
        assert!(
            compared > 100_000 && at_edges > 1_000 && carried_known > 10_000,
            "{compared} compared, {at_edges} at edges, {carried_known} carried"
        );
    }
    /// For every camera of `cameras(mesh)`, every pixel `cast_rays` renders over the one
    /// volume, its rays in flight `RAYS_IN_FLIGHT` at a time, is what `Tracer::trace` gives
    /// its ray alone, bit for bit: colour, depth, cell steps, failure (rays through
    /// vertices and edges, semi-transparent colours that differ from pixel to pixel, rays
    /// stopped once opaque). `faces` makes the face source of a camera.
    pub(crate) fn assert_rays_in_flight_are_each_ray_alone<S: FaceSource>(
        mesh: &Mesh,
        faces: impl Fn(&Camera) -> S,
    ) {
        let table = [[1.0, 0.2, 0.1, 0.2], [0.1, 0.4, 1.0, 0.9]];
        let tf = TransferFunction::new(&table, (0.0, 26.0), 1.0).unwrap();
        let integrator = Integrator::new(Integration::Average, &tf, 1.0);
        let progress = Progress::default();
        let (mut pixels, mut degenerate, mut seen) = (0, 0, 0);
        for camera in cameras(mesh) {
            let faces = faces(&camera);
            let scene = Scene {
                mesh,
                camera: &camera,
                tf: &tf,
                integrator: &integrator,
                opacity_threshold: 0.6,
                interpolation: Interpolation::Faces,
                stop: None,
                clip: &[],
                shade_cut_face: false,
                progress: &progress,
            };
            let (tiles, _) = cast_rays(std::slice::from_ref(&scene), std::slice::from_ref(&faces));
            let tracer: Tracer<'_, _, false> = Tracer {
                mesh,
                integrator: &integrator,
                faces: &faces,
                opacity_threshold: scene.opacity_threshold,
                interpolation: scene.interpolation,
                field_tolerance: cell_segment::field_tolerance(&tf),
            };
            let projection = BoundaryProjection::build(mesh, &camera);
            let locator = StartLocator::near(mesh, camera.view_frame().eye);
            let mut lists = TileEntries::default();
            for out in &tiles {
                projection.tile_entries(&scene, &faces, &out.tile, &mut lists);
                for (i, (row, col)) in out.tile.pixels().enumerate() {
                    let ray = scene.region_ray(row, col);
                    let start = locator.as_ref().and_then(|l| start_entry(l, &ray));
                    let mut color = Accumulator::default();
                    let trace = tracer.trace(&ray, start, lists.pixel(i), &mut color);
                    let depth = color
                        .first_t
                        .map_or(f32::INFINITY, |t| (t * ray.depth_per_t) as f32);
                    assert_eq!(
                        out.rgba[i].map(f32::to_bits),
                        color.rgba().map(f32::to_bits),
                        "pixel ({row}, {col})"
                    );
                    assert_eq!(
                        out.depth[i].to_bits(),
                        depth.to_bits(),
                        "pixel ({row}, {col})"
                    );
                    assert_eq!(
                        (out.cells[i], out.failed[i]),
                        (trace.cell_steps, trace.failed),
                        "pixel ({row}, {col})"
                    );
                    pixels += 1;
                    degenerate += usize::from(trace.degenerate_events > 0);
                    seen += usize::from(color.alpha > 0.0);
                }
            }
        }
        assert!(
            pixels == 6 * 17 * 17 && degenerate > 50 && seen > 100,
            "{pixels} pixels, {degenerate} with degenerate events, {seen} seeing the volume"
        );
    }
}
