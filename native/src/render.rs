//! A render: tiles marched in parallel with rayon, progress and cancel, the output
//! image and the statistics, including the exact bytes of every structure.

use crate::bunyk::{BunykFaces, BunykGrid};
use crate::camera::Camera;
pub use crate::entry_lists::Tile;
use crate::entry_lists::{region_tiles, BoundaryProjection, TileEntries};
use crate::error::{InputError, Result};
use crate::faces::{FaceSource, RecomputedFaces};
use crate::faces_vec::{FacesVec, StoredFaces};
use crate::mesh::Mesh;
use crate::point_location::{CellGrid, StartLocator};
use crate::reference::Reference;
use crate::ray::Ray;
use crate::geometry::{add, scale};
use crate::traversal::{Entry, Tracer, NO_TRIANGLE};
use crate::integration::{Integration, Integrator, Interpolation};
use crate::transfer::TransferFunction;
use crate::zsweep::zsweep;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// ME-Raycast: faces created on demand in `Faces_VEC` (section 3.1).
    Me,
    /// EME-Raycast: no face array, parameters recomputed (section 3.2).
    Eme,
    /// Bunyk et al., the baseline: all faces, single precision, no degenerate handling.
    Bunyk,
    /// ZSweep, the projective baseline: a depth sweep filling per-pixel lists.
    Zsweep,
    /// The independent reference: point location and adaptive quadrature, slow.
    Reference,
}

impl Method {
    pub const NAMES: &'static str = "\"eme\", \"me\", \"bunyk\", \"zsweep\", \"reference\"";

    pub fn parse(name: &str) -> Result<Method> {
        match name {
            "me" => Ok(Method::Me),
            "eme" => Ok(Method::Eme),
            "bunyk" => Ok(Method::Bunyk),
            "zsweep" => Ok(Method::Zsweep),
            "reference" => Ok(Method::Reference),
            _ => Err(InputError::new(format!("unknown method {name:?}: choose one of {}", Method::NAMES))),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Method::Me => "me",
            Method::Eme => "eme",
            Method::Bunyk => "bunyk",
            Method::Zsweep => "zsweep",
            Method::Reference => "reference",
        }
    }
}

pub struct RenderOptions {
    pub method: Method,
    pub integration: Integration,
    pub interpolation: Interpolation,
    /// Worker threads; 0 uses every core.
    pub threads: usize,
    pub opacity_threshold: f64,
}

/// Shared between the render and whoever watches it.
#[derive(Default)]
pub struct Progress {
    pub tiles_done: AtomicUsize,
    pub tiles_total: AtomicUsize,
    pub cancel: AtomicBool,
}

impl Progress {
    pub fn fraction(&self) -> f64 {
        let total = self.tiles_total.load(Ordering::Relaxed);
        if total == 0 {
            0.0
        } else {
            self.tiles_done.load(Ordering::Relaxed) as f64 / total as f64
        }
    }
}

/// The output of a render over the camera's region, rows top to bottom.
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub rgba: Vec<f32>,
    pub depth: Vec<f32>,
    pub cells: Vec<u32>,
    pub failed: Vec<bool>,
}

impl Image {
    fn new(width: usize, height: usize) -> Image {
        let n = width * height;
        Image { width, height, rgba: vec![0.0; 4 * n], depth: vec![f32::INFINITY; n], cells: vec![0; n], failed: vec![false; n] }
    }

    fn bytes(&self) -> usize {
        self.rgba.len() * 4 + self.depth.len() * 4 + self.cells.len() * 4 + self.failed.len()
    }
}

pub struct RenderStats {
    pub method: Method,
    pub integration: Integration,
    pub interpolation: Interpolation,
    pub threads: usize,
    pub build_s: f64,
    pub render_s: f64,
    pub rays: u64,
    pub cell_steps: u64,
    pub degenerate_events: u64,
    pub failed_pixels: u64,
    pub cancelled: bool,
    /// ME only: faces in `Faces_VEC` after the render.
    pub faces_created: Option<usize>,
    /// Exact bytes per structure; `image` is the output, kept apart from the total.
    pub bytes: Vec<(&'static str, usize)>,
}

impl RenderStats {
    pub fn bytes_total(&self) -> usize {
        self.bytes.iter().filter(|(name, _)| *name != "image").map(|(_, n)| n).sum()
    }
}

/// What a method keeps with the mesh between renders: ME's `Faces_VEC` (reused when the
/// view changes) and Bunyk's face array. Each is built by the first render that needs it.
#[derive(Default)]
pub struct MethodCache {
    faces_vec: Mutex<Option<FacesVec>>,
    bunyk: Mutex<Option<BunykGrid>>,
}

impl MethodCache {
    /// Bytes of the per-method structures built so far.
    pub fn bytes(&self) -> Vec<(&'static str, usize)> {
        let mut out = Vec::new();
        if let Ok(Some(f)) = self.faces_vec.lock().as_deref() {
            out.push(("triangular_faces", f.triangular_faces_bytes()));
            out.push(("faces_vec", f.faces_vec_bytes()));
        }
        if let Ok(Some(g)) = self.bunyk.lock().as_deref() {
            out.extend(g.bytes());
        }
        out
    }
}

/// The pixels of one tile (or one ZSweep band), in row-major order.
pub struct TileOutput {
    pub tile: Tile,
    pub rgba: Vec<[f32; 4]>,
    pub depth: Vec<f32>,
    pub cells: Vec<u32>,
    pub failed: Vec<bool>,
    pub degenerate_events: u64,
    pub entry_bytes: usize,
}

impl TileOutput {
    pub fn empty(tile: Tile) -> TileOutput {
        let n = (tile.cols.1 - tile.cols.0) * (tile.rows.1 - tile.rows.0);
        TileOutput {
            tile,
            rgba: vec![[0.0; 4]; n],
            depth: vec![f32::INFINITY; n],
            cells: vec![0; n],
            failed: vec![false; n],
            degenerate_events: 0,
            entry_bytes: 0,
        }
    }
}

struct Marched {
    tiles: Vec<TileOutput>,
    projection_bytes: usize,
}

fn march<S: FaceSource>(mesh: &Mesh, camera: &Camera, integrator: &Integrator<'_>, faces: &S, opts: &RenderOptions, progress: &Progress) -> Marched {
    let projection = BoundaryProjection::build(mesh, camera);
    let tiles = projection.tiles(camera);
    progress.tiles_total.store(tiles.len(), Ordering::Relaxed);
    // Rays from a camera inside the mesh's box may start inside the volume.
    let locator = StartLocator::near(mesh, camera.view_frame().eye);
    let tracer = Tracer { mesh, integrator, faces, opacity_threshold: opts.opacity_threshold, interpolation: opts.interpolation };
    let [x0, y0, _, _] = camera.region;
    let outputs = tiles
        .par_iter()
        .map_init(TileEntries::default, |lists, tile| {
            let mut out = TileOutput::empty(*tile);
            if progress.cancel.load(Ordering::Relaxed) {
                return out;
            }
            projection.tile_entries(mesh, camera, faces, tile, lists);
            out.entry_bytes = lists.bytes();
            let mut i = 0;
            for row in tile.rows.0..tile.rows.1 {
                for col in tile.cols.0..tile.cols.1 {
                    let ray = camera.ray(y0 + row as u32, x0 + col as u32);
                    let start = locator.as_ref().and_then(|l| start_entry(l, &ray));
                    let trace = tracer.trace(&ray, start, lists.pixel(i));
                    out.rgba[i] = trace.color.rgba();
                    out.depth[i] = trace.color.first_t.map_or(f32::INFINITY, |t| (t * ray.depth_per_t) as f32);
                    out.cells[i] = trace.cell_steps;
                    out.failed[i] = trace.failed;
                    out.degenerate_events += trace.degenerate_events as u64;
                    i += 1;
                }
            }
            progress.tiles_done.fetch_add(1, Ordering::Relaxed);
            out
        })
        .collect();
    Marched { tiles: outputs, projection_bytes: projection.bytes() }
}

/// Where a ray starting inside the volume starts: its clip start (or origin), in the cell
/// that holds it.
pub fn start_entry(locator: &StartLocator<'_>, ray: &Ray) -> Option<Entry> {
    let t = ray.t_min.max(0.0);
    let (cell, s) = locator.locate(add(ray.origin, scale(ray.dir, t)))?;
    Some(Entry { t, s, cell, local: NO_TRIANGLE, through_face: true })
}

/// The reference renderer over the camera's region, tile by tile.
fn reference_tiles(reference: &Reference<'_>, camera: &Camera, progress: &Progress) -> Vec<TileOutput> {
    let [x0, y0, _, _] = camera.region;
    let tiles = region_tiles(camera);
    progress.tiles_total.store(tiles.len(), Ordering::Relaxed);
    // Tolerance per step on optical depth and colour; steps at most 1/32 of the typical
    // cell, so that the thin cells of graded grids (boundary layers) are not stepped over:
    // at 1/4 the reference missed colour in some pixels of the Combustion Chamber.
    let max_step = reference.mesh.typical_cell_size() / 32.0;
    tiles
        .par_iter()
        .map(|tile| {
            let mut out = TileOutput::empty(*tile);
            if progress.cancel.load(Ordering::Relaxed) {
                return out;
            }
            let mut i = 0;
            for row in tile.rows.0..tile.rows.1 {
                for col in tile.cols.0..tile.cols.1 {
                    let ray = camera.ray(y0 + row as u32, x0 + col as u32);
                    if let Some((t0, t1)) = reference.extent(&ray) {
                        match reference.trace(&ray, t0, t1, 1e-10, max_step / ray.dir_len2.sqrt()) {
                            Some(c) => out.rgba[i] = c.map(|x| x as f32),
                            None => out.failed[i] = true,
                        }
                    }
                    i += 1;
                }
            }
            progress.tiles_done.fetch_add(1, Ordering::Relaxed);
            out
        })
        .collect()
}

/// Renders `mesh` seen by `camera` with the chosen method.
pub fn render(mesh: &Mesh, cache: &MethodCache, camera: &Camera, tf: &TransferFunction, opts: &RenderOptions, progress: &Progress) -> Result<(Image, RenderStats)> {
    if !(opts.opacity_threshold > 0.0 && opts.opacity_threshold <= 1.0) {
        return Err(InputError::new(format!("opacity_threshold must be in (0, 1], got {}", opts.opacity_threshold)));
    }
    if opts.interpolation == Interpolation::Cell && matches!(opts.method, Method::Zsweep | Method::Bunyk) {
        return Err(InputError::new(format!(
            "interpolation=\"cell\" is for the ray casters \"eme\" and \"me\" (\"{}\" interpolates between faces)",
            opts.method.name()
        )));
    }
    let (w, h) = camera.region_size();
    let image_bytes = (w * h * (16 + 4 + 4 + 1)) as u64;
    let budget = crate::mesh::MeshOptions::default_budget();
    if image_bytes > budget {
        return Err(InputError::new(format!(
            "a {w}x{h} image needs {:.1} GiB for its passes, more than half this machine's memory ({:.1} GiB); render a smaller image or a region",
            image_bytes as f64 / (1u64 << 30) as f64,
            budget as f64 / (1u64 << 30) as f64
        )));
    }
    let threads = if opts.threads == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { opts.threads };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| InputError::new(format!("could not start {threads} render threads: {e}")))?;
    let start = Instant::now();
    let camera = &camera.for_points(&mesh.points);
    let integrator = pool.install(|| Integrator::new(opts.integration, tf, mesh.typical_cell_size()));
    let view = camera.view_frame();
    let poisoned = || InputError::new("a previous render of this mesh failed; build the Mesh again");
    // Structures each method reads, with their bytes: the paper's memory tables count these.
    let mut bytes = mesh.bytes_of(&["points_vec", "cells_vec", "scalars", "boundary_faces"]);
    let (marched, faces_created) = match opts.method {
        Method::Eme => {
            bytes.extend(mesh.bytes_of(&["use_set", "face_neighbors"]));
            let faces = RecomputedFaces { mesh, view };
            (pool.install(|| march(mesh, camera, &integrator, &faces, opts, progress)), None)
        }
        Method::Me => {
            bytes.extend(mesh.bytes_of(&["use_set", "face_neighbors"]));
            let mut guard = cache.faces_vec.lock().map_err(|_| poisoned())?;
            let stored = guard.get_or_insert_with(|| FacesVec::new(&mesh.cells));
            pool.install(|| stored.prepare(view, mesh));
            let faces = StoredFaces { faces: stored, mesh, view };
            let marched = pool.install(|| march(mesh, camera, &integrator, &faces, opts, progress));
            bytes.push(("triangular_faces", stored.triangular_faces_bytes()));
            bytes.push(("faces_vec", stored.faces_vec_bytes()));
            (marched, Some(stored.created()))
        }
        Method::Bunyk => {
            let mut guard = cache.bunyk.lock().map_err(|_| poisoned())?;
            if guard.is_none() {
                *guard = Some(BunykGrid::build(mesh)?);
            }
            let grid = guard.as_ref().ok_or_else(poisoned)?;
            let params = pool.install(|| grid.params(mesh, &view));
            let faces = BunykFaces { grid, params: &params, projection: view.projection };
            let marched = pool.install(|| march(mesh, camera, &integrator, &faces, opts, progress));
            bytes.extend(grid.bytes());
            bytes.push(("face_params", grid.params_bytes()));
            (marched, None)
        }
        Method::Zsweep => {
            bytes.extend(mesh.bytes_of(&["use_set", "face_neighbors"]));
            let (sweep, out) = pool.install(|| zsweep(mesh, camera, &integrator, opts.opacity_threshold, progress));
            bytes.push(("sweep", sweep.bytes()));
            bytes.push(("pixel_lists", out.pixel_list_bytes));
            (Marched { tiles: out.tiles, projection_bytes: 0 }, None)
        }
        Method::Reference => {
            let grid = pool.install(|| CellGrid::build(mesh));
            bytes.push(("cell_grid", grid.bytes()));
            let reference = Reference { mesh, grid: &grid, tf };
            (Marched { tiles: pool.install(|| reference_tiles(&reference, camera, progress)), projection_bytes: 0 }, None)
        }
    };
    let render_s = start.elapsed().as_secs_f64();

    let mut image = Image::new(w, h);
    let (mut degenerate_events, mut max_entry_bytes) = (0, 0);
    for t in &marched.tiles {
        let mut i = 0;
        for row in t.tile.rows.0..t.tile.rows.1 {
            for col in t.tile.cols.0..t.tile.cols.1 {
                let p = row * w + col;
                image.rgba[4 * p..4 * p + 4].copy_from_slice(&t.rgba[i]);
                image.depth[p] = t.depth[i];
                image.cells[p] = t.cells[i];
                image.failed[p] = t.failed[i];
                i += 1;
            }
        }
        degenerate_events += t.degenerate_events;
        max_entry_bytes = max_entry_bytes.max(t.entry_bytes);
    }
    if matches!(opts.method, Method::Eme | Method::Me | Method::Bunyk) {
        // One tile's lists are alive per worker at a time.
        let concurrent = threads.min(marched.tiles.len()).max(1);
        bytes.push(("entry_lists", marched.projection_bytes + concurrent * max_entry_bytes));
    }
    bytes.push(("transfer_function", tf.bytes() + integrator.bytes()));
    bytes.push(("image", image.bytes()));
    let stats = RenderStats {
        method: opts.method,
        integration: opts.integration,
        interpolation: opts.interpolation,
        threads,
        build_s: mesh.build_s,
        render_s,
        rays: (w * h) as u64,
        cell_steps: image.cells.iter().map(|&c| c as u64).sum(),
        degenerate_events,
        failed_pixels: image.failed.iter().filter(|&&f| f).count() as u64,
        cancelled: progress.cancel.load(Ordering::Relaxed),
        faces_created,
        bytes,
    };
    Ok((image, stats))
}
