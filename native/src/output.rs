//! What a render produces, and the one loop that produces it: the camera's region cut
//! into tiles, the tiles rendered in parallel on rayon's workers (each skipped once the render is
//! cancelled, counted when done), and the image and statistics assembled from them.
//! Every method renders through `render_tiles`; ZSweep's tiles are bands of whole rows.

use crate::camera::Camera;
use crate::integration::{Integration, Interpolation};
use crate::progress::Progress;
use crate::ray::Ray;
use crate::scene::Scene;
use crate::stop_depth::StopDepth;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Pixels per side of a tile.
pub const TILE: usize = 16;

/// One tile of the region: pixel ranges in region coordinates.
#[derive(Clone, Copy, Debug)]
pub struct Tile {
    pub index: usize,
    pub cols: (usize, usize),
    pub rows: (usize, usize),
}

impl Tile {
    pub fn pixel_count(&self) -> usize {
        (self.cols.1 - self.cols.0) * (self.rows.1 - self.rows.0)
    }

    /// The tile's pixels (row, column in region coordinates), in row-major order: the
    /// order of a `TileOutput`'s arrays.
    pub fn pixels(&self) -> impl Iterator<Item = (usize, usize)> {
        let (rows, cols) = (self.rows, self.cols);
        (rows.0..rows.1).flat_map(move |row| (cols.0..cols.1).map(move |col| (row, col)))
    }

    /// The rays of the tile's pixels, in the order of `pixels`, each ended at the
    /// pixel's opaque surface.
    pub fn rays<'a>(&self, scene: &'a Scene<'_>) -> impl Iterator<Item = Ray> + 'a {
        self.pixels().map(|(row, col)| scene.region_ray(row, col))
    }
}

/// The tiles of the camera's region, row by row (index = ty * tiles across + tx).
pub fn region_tiles(camera: &Camera) -> Vec<Tile> {
    let (w, h) = camera.region_size();
    let across = w.div_ceil(TILE);
    (0..across * h.div_ceil(TILE))
        .map(|index| {
            let (tx, ty) = (index % across, index / across);
            Tile {
                index,
                cols: (tx * TILE, ((tx + 1) * TILE).min(w)),
                rows: (ty * TILE, ((ty + 1) * TILE).min(h)),
            }
        })
        .collect()
}

/// The pixels of one tile (or one ZSweep band), in row-major order.
pub struct TileOutput {
    pub tile: Tile,
    pub rgba: Vec<[f32; 4]>,
    pub depth: Vec<f32>,
    pub cells: Vec<u32>,
    pub failed: Vec<bool>,
    pub degenerate_events: u64,
    /// Bytes of the tile's own lists at their peak: the entry lists of a ray caster,
    /// ZSweep's pixel lists.
    pub list_bytes: usize,
    /// What each volume of the render counted in this tile, in the scene's order (empty
    /// where the method does not count per volume).
    pub volumes: Vec<VolumeCounts>,
}

/// One volume's share of a tile: the ray casters trace every volume on its own, then mix.
#[derive(Clone, Copy, Debug, Default)]
pub struct VolumeCounts {
    pub cell_steps: u64,
    pub degenerate_events: u64,
    pub failed_pixels: u64,
    pub list_bytes: usize,
}

impl TileOutput {
    pub fn empty(tile: Tile) -> TileOutput {
        let n = tile.pixel_count();
        TileOutput {
            tile,
            rgba: vec![[0.0; 4]; n],
            depth: vec![f32::INFINITY; n],
            cells: vec![0; n],
            failed: vec![false; n],
            degenerate_events: 0,
            list_bytes: 0,
            volumes: Vec::new(),
        }
    }
}

/// Renders `tiles` in parallel: every worker of the pool takes the next tile no one has
/// taken (one shared counter) until none is left, so that every worker stays busy to the
/// last tile wherever the work lies in the view. (Rayon's split of the list into a few
/// chunks run whole by one worker each left one worker 61 % of Combustion's view: 1.57
/// times faster on 2 threads than on 1.) `render_tile` fills a tile's output, with the
/// worker's own state made once by `init` (a ray caster's entry lists, reused from tile
/// to tile). A tile not started when the render is cancelled stays transparent. A tile
/// whose every pixel sees nothing (`StopDepth::sees_nothing`) is left out: its pixels keep
/// the empty image's values, and the tiles a sample pass does not refine cost nothing.
/// The outputs come back in the order of `tiles`.
pub fn render_tiles<S>(
    tiles: &[Tile],
    stop: Option<&StopDepth>,
    progress: &Progress,
    init: impl Fn() -> S + Sync + Send,
    render_tile: impl Fn(&mut S, &Tile, &mut TileOutput) + Sync + Send,
) -> Vec<TileOutput> {
    progress.tiles_total.store(tiles.len(), Ordering::Relaxed);
    let next = AtomicUsize::new(0);
    let taken: Vec<Vec<(usize, TileOutput)>> = rayon::broadcast(|_| {
        let mut state = init();
        let mut mine = Vec::new();
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            let Some(tile) = tiles.get(k) else {
                return mine;
            };
            if stop.is_some_and(|s| tile.pixels().all(|(r, c)| s.sees_nothing(r, c))) {
                progress.tiles_done.fetch_add(1, Ordering::Relaxed);
                continue;
            }
            let mut out = TileOutput::empty(*tile);
            if !progress.cancelled() {
                render_tile(&mut state, tile, &mut out);
                progress.tiles_done.fetch_add(1, Ordering::Relaxed);
            }
            mine.push((k, out));
        }
    });
    let mut outputs: Vec<Option<TileOutput>> = tiles.iter().map(|_| None).collect();
    for (k, out) in taken.into_iter().flatten() {
        outputs[k] = Some(out);
    }
    outputs.into_iter().flatten().collect()
}

/// What a method hands back: its tiles and, for each volume, what it built for it.
pub struct Rendered {
    pub tiles: Vec<TileOutput>,
    /// Per volume, in the scene's order.
    pub volumes: Vec<VolumeRendered>,
}

/// What a method built or read for one volume of the render.
pub struct VolumeRendered {
    /// The exact bytes of the structures beyond those of every method (see
    /// `Mesh::common_bytes`), in the method's own order.
    pub bytes: Vec<(&'static str, usize)>,
    /// ME only: faces in `Faces_VEC` after the render.
    pub faces_created: Option<usize>,
}

impl Rendered {
    /// The tiles of a method that rendered one volume, with that volume's structures.
    pub fn single(
        tiles: Vec<TileOutput>,
        bytes: Vec<(&'static str, usize)>,
        faces_created: Option<usize>,
    ) -> Rendered {
        Rendered {
            tiles,
            volumes: vec![VolumeRendered {
                bytes,
                faces_created,
            }],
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
    /// Bytes of a `width` x `height` image: RGBA, depth and cells of four bytes each, a
    /// byte for `failed`.
    pub fn bytes_for(width: usize, height: usize) -> usize {
        width * height * (16 + 4 + 4 + 1)
    }

    /// The image the tiles of a `width` x `height` region make together (empty where no
    /// tile is), copied row by row.
    pub fn from_tiles(width: usize, height: usize, tiles: &[TileOutput]) -> Image {
        let n = width * height;
        let mut image = Image {
            width,
            height,
            rgba: vec![0.0; 4 * n],
            depth: vec![f32::INFINITY; n],
            cells: vec![0; n],
            failed: vec![false; n],
        };
        for t in tiles {
            let ((c0, c1), (r0, r1)) = (t.tile.cols, t.tile.rows);
            let n = c1 - c0;
            for (k, row) in (r0..r1).enumerate() {
                let (src, dst) = (k * n..(k + 1) * n, row * width + c0..row * width + c1);
                image.rgba[4 * dst.start..4 * dst.end]
                    .copy_from_slice(t.rgba[src.clone()].as_flattened());
                image.depth[dst.clone()].copy_from_slice(&t.depth[src.clone()]);
                image.cells[dst.clone()].copy_from_slice(&t.cells[src.clone()]);
                image.failed[dst].copy_from_slice(&t.failed[src]);
            }
        }
        image
    }

    pub fn bytes(&self) -> usize {
        Image::bytes_for(self.width, self.height)
    }
}

/// One volume's share of a render of several (`RenderStats::volumes`).
pub struct VolumeStats {
    pub build_s: f64,
    pub cell_steps: u64,
    pub degenerate_events: u64,
    /// Pixels whose traversal of this volume was lost.
    pub failed_pixels: u64,
    pub faces_created: Option<usize>,
    /// Cells the mesh holds, and those it was given before view culling dropped the ones no
    /// view reaches (`Mesh::cells_given`).
    pub cells: usize,
    pub cells_given: usize,
    /// Exact bytes of this volume's structures (its mesh's, its method's, its transfer
    /// function's; the image is the render's).
    pub bytes: Vec<(&'static str, usize)>,
}

impl VolumeStats {
    pub fn bytes_total(&self) -> usize {
        self.bytes.iter().map(|(_, n)| n).sum()
    }
}

pub struct RenderStats {
    /// The method's name (`Method::name`): the statistics name it, so that this module,
    /// which every method renders through, depends on none of them.
    pub method: &'static str,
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
    /// Exact bytes per structure, summed over the volumes; `image` is the output, kept
    /// apart from the total.
    pub bytes: Vec<(&'static str, usize)>,
    /// Each volume's share, in the scene's order.
    pub volumes: Vec<VolumeStats>,
}

impl RenderStats {
    pub fn bytes_total(&self) -> usize {
        self.bytes
            .iter()
            .filter(|(name, _)| *name != "image")
            .map(|(_, n)| n)
            .sum()
    }
}
