//! A render, from the caller's options to the image and its statistics: the options
//! checked, the thread pool started, the chosen method run over the `Scene`, and the
//! image and the exact bytes of every structure assembled from what it returns.

use crate::camera::Camera;
use crate::error::{InputError, Result};
use crate::integration::{Integration, Integrator, Interpolation};
use crate::mesh::{Mesh, MeshOptions};
use crate::methods::bunyk::BunykGrid;
use crate::methods::me::FacesVec;
use crate::methods::{bunyk, eme, me, reference, zsweep, Method};
use crate::output::{Image, RenderStats, Rendered};
use crate::progress::Progress;
use crate::scene::Scene;
use crate::transfer::TransferFunction;
use std::sync::{Mutex, MutexGuard};
use std::time::Instant;

pub struct RenderOptions {
    pub method: Method,
    pub integration: Integration,
    pub interpolation: Interpolation,
    /// Worker threads; 0 uses every core.
    pub threads: usize,
    pub opacity_threshold: f64,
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
            out.extend(f.bytes());
        }
        if let Ok(Some(g)) = self.bunyk.lock().as_deref() {
            out.extend(g.bytes());
        }
        out
    }
}

/// A structure of the cache, for one render; an error when a render that held it
/// stopped on an internal error, leaving it unusable.
fn lock<T>(slot: &Mutex<T>) -> Result<MutexGuard<'_, T>> {
    slot.lock().map_err(|_| InputError::new("a previous render of this mesh failed; build the Mesh again"))
}

/// Renders `mesh` seen by `camera` with the chosen method.
pub fn render(mesh: &Mesh, cache: &MethodCache, camera: &Camera, tf: &TransferFunction, opts: &RenderOptions, progress: &Progress) -> Result<(Image, RenderStats)> {
    check_options(opts)?;
    let (w, h) = camera.region_size();
    check_image_budget(w, h)?;
    let (pool, threads) = thread_pool(opts.threads)?;
    let start = Instant::now();
    let camera = &camera.for_points(&mesh.points);
    let integrator = pool.install(|| Integrator::new(opts.integration, tf, mesh.typical_cell_size()));
    let scene = Scene { mesh, camera, tf, integrator: &integrator, opacity_threshold: opts.opacity_threshold, interpolation: opts.interpolation, progress };
    let rendered = pool.install(|| run_method(opts.method, &scene, cache))?;
    let render_s = start.elapsed().as_secs_f64();
    let image = Image::from_tiles(w, h, &rendered.tiles);
    let stats = statistics(&scene, opts, threads, render_s, &image, rendered);
    Ok((image, stats))
}

fn check_options(opts: &RenderOptions) -> Result<()> {
    if !(opts.opacity_threshold > 0.0 && opts.opacity_threshold <= 1.0) {
        return Err(InputError::new(format!("opacity_threshold must be in (0, 1], got {}", opts.opacity_threshold)));
    }
    if opts.interpolation == Interpolation::Cell && matches!(opts.method, Method::Zsweep | Method::Bunyk) {
        return Err(InputError::new(format!(
            "interpolation=\"cell\" is for the ray casters \"eme\" and \"me\" (\"{}\" interpolates between faces)",
            opts.method.name()
        )));
    }
    Ok(())
}

/// Refuses an image whose passes alone would take more than the default memory budget.
fn check_image_budget(w: usize, h: usize) -> Result<()> {
    let image_bytes = Image::bytes_for(w, h) as u64;
    let budget = MeshOptions::default_budget();
    if image_bytes > budget {
        return Err(InputError::new(format!(
            "a {w}x{h} image needs {:.1} GiB for its passes, more than half this machine's memory ({:.1} GiB); render a smaller image or a region",
            image_bytes as f64 / (1u64 << 30) as f64,
            budget as f64 / (1u64 << 30) as f64
        )));
    }
    Ok(())
}

/// The render's own thread pool of `threads` workers (0: one per core), and their number.
fn thread_pool(threads: usize) -> Result<(rayon::ThreadPool, usize)> {
    let threads = if threads == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { threads };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| InputError::new(format!("could not start {threads} render threads: {e}")))?;
    Ok((pool, threads))
}

fn run_method(method: Method, scene: &Scene<'_>, cache: &MethodCache) -> Result<Rendered> {
    Ok(match method {
        Method::Eme => eme::render(scene),
        Method::Me => me::render(scene, &mut *lock(&cache.faces_vec)?),
        Method::Bunyk => bunyk::render(scene, &mut *lock(&cache.bunyk)?)?,
        Method::Zsweep => zsweep::render(scene),
        Method::Reference => reference::render(scene),
    })
}

/// The statistics of a render, with the bytes of every structure it read: those every
/// method reads, the method's own, the transfer function's and the image.
fn statistics(scene: &Scene<'_>, opts: &RenderOptions, threads: usize, render_s: f64, image: &Image, rendered: Rendered) -> RenderStats {
    let mut bytes = scene.mesh.common_bytes().to_vec();
    bytes.extend(rendered.bytes);
    bytes.push(("transfer_function", scene.tf.bytes() + scene.integrator.bytes()));
    bytes.push(("image", image.bytes()));
    RenderStats {
        method: opts.method,
        integration: opts.integration,
        interpolation: opts.interpolation,
        threads,
        build_s: scene.mesh.build_s,
        render_s,
        rays: (image.width * image.height) as u64,
        cell_steps: image.cells.iter().map(|&c| c as u64).sum(),
        degenerate_events: rendered.tiles.iter().map(|t| t.degenerate_events).sum(),
        failed_pixels: image.failed.iter().filter(|&&f| f).count() as u64,
        cancelled: scene.progress.cancelled(),
        faces_created: rendered.faces_created,
        bytes,
    }
}
