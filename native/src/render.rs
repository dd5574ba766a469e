//! A render, from the caller's options to the image and its statistics: the options
//! checked, the thread pool started, the chosen method run over one `Scene` per volume
//! (each volume's camera in its mesh's space), and the image and the exact bytes of every
//! structure assembled from what it returns.

use crate::camera::Camera;
use crate::clip_planes::{self, Plane};
use crate::error::{InputError, Result};
use crate::integration::{Integration, Integrator, Interpolation};
use crate::mesh::{Mesh, MeshOptions};
use crate::methods::bunyk::BunykGrid;
use crate::methods::me::FacesVec;
use crate::methods::{bunyk, eme, me, reference, zsweep, Method};
use crate::output::{Image, RenderStats, Rendered, VolumeCounts, VolumeStats};
use crate::progress::Progress;
use crate::scene::Scene;
use crate::stop_depth::StopDepth;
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

/// A structure of the cache, for one render; poisoned (a render panicked while building it,
/// perhaps leaving it half-built), an InputError asking for the mesh again: the lock policy
/// in error.rs.
fn lock<T>(slot: &Mutex<T>) -> Result<MutexGuard<'_, T>> {
    slot.lock()
        .map_err(|_| InputError::new("a previous render of this mesh failed; build the Mesh again"))
}

/// One volume of a scene: a mesh with what its methods keep between renders, its transfer
/// function, and where it is in the world (`None`: the mesh is in the camera's space
/// already, as `render` takes it).
pub struct SceneVolume<'a> {
    pub mesh: &'a Mesh,
    pub cache: &'a MethodCache,
    pub tf: &'a TransferFunction,
    /// Affine 4x4, rows; may scale (ray lengths stay world units).
    pub mesh_to_world: Option<[[f64; 4]; 4]>,
    /// World-space half-spaces that keep this volume (`clip_planes`; none: all of it).
    pub clip: &'a [Plane],
    /// Shade the faces `clip` cuts inside the mesh (`clip_planes::cut_face`).
    pub shade_cut_face: bool,
}

/// Renders `mesh` seen by `camera` with the chosen method: the scene of one volume, in
/// the camera's space, with no opaque surface.
pub fn render(
    mesh: &Mesh,
    cache: &MethodCache,
    camera: &Camera,
    tf: &TransferFunction,
    opts: &RenderOptions,
    progress: &Progress,
) -> Result<(Image, RenderStats)> {
    render_scene(
        &[SceneVolume {
            mesh,
            cache,
            tf,
            mesh_to_world: None,
            clip: &[],
            shade_cut_face: false,
        }],
        camera,
        opts,
        None,
        progress,
    )
}

/// Renders every volume of `volumes` seen by `camera` (in world space) in one image: each
/// ray crosses every volume it meets, their segments integrated together in depth order
/// (`mixing`); opaque surfaces end the rays at `stop`. One volume renders exactly as
/// `render` does. ZSweep renders one volume at a time.
pub fn render_scene(
    volumes: &[SceneVolume<'_>],
    camera: &Camera,
    opts: &RenderOptions,
    stop: Option<&StopDepth>,
    progress: &Progress,
) -> Result<(Image, RenderStats)> {
    check_options(opts)?;
    if volumes.is_empty() {
        return Err(InputError::new(
            "volumes must list at least one (mesh, transfer_function, mesh_to_world)",
        ));
    }
    if volumes.len() > 1 && opts.method == Method::Zsweep {
        return Err(InputError::new(format!(
            "method \"zsweep\" renders one volume at a time, and this scene has {}; use \"eme\", \"me\", \"bunyk\" or \"reference\"",
            volumes.len()
        )));
    }
    let (w, h) = camera.region_size();
    if let Some(stop) = stop {
        if stop.size() != (w, h) {
            let (sw, sh) = stop.size();
            return Err(InputError::new(format!("stop_depth must have the shape ({h}, {w}) of the camera's region, got ({sh}, {sw})")));
        }
    }
    check_image_budget(w, h)?;
    let cameras = volumes
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let seen = match v.mesh_to_world {
                // The identity leaves the camera as `render` has it, to the bit.
                Some(m) if m == IDENTITY => *camera,
                Some(m) => camera
                    .in_mesh_space(m)
                    .map_err(|e| InputError::new(format!("volumes[{i}]: {}", e.0)))?,
                None => *camera,
            };
            // The box of every point given: a culled mesh bounds its rounding as the whole one.
            Ok(seen.for_points(&v.mesh.box_corners()))
        })
        .collect::<Result<Vec<Camera>>>()?;
    let clips = volumes
        .iter()
        .enumerate()
        .map(|(i, v)| {
            clip_planes::check(v.clip)
                .map_err(|e| InputError::new(format!("volumes[{i}]: {}", e.0)))?;
            Ok(clip_planes::in_mesh_space(v.clip, v.mesh_to_world))
        })
        .collect::<Result<Vec<Vec<Plane>>>>()?;
    let (pool, threads) = thread_pool(opts.threads)?;
    let start = Instant::now();
    // Segment lengths are world lengths: a scaled volume's cells are that much longer.
    let integrators: Vec<Integrator<'_>> = pool.install(|| {
        volumes
            .iter()
            .map(|v| {
                Integrator::new(
                    opts.integration,
                    v.tf,
                    v.mesh.typical_cell_size() * length_scale(v.mesh_to_world),
                )
            })
            .collect()
    });
    let scenes: Vec<Scene<'_>> = volumes
        .iter()
        .zip(&cameras)
        .zip(&integrators)
        .zip(&clips)
        .map(|(((v, camera), integrator), clip)| Scene {
            mesh: v.mesh,
            camera,
            tf: v.tf,
            integrator,
            opacity_threshold: opts.opacity_threshold,
            interpolation: opts.interpolation,
            stop,
            clip,
            shade_cut_face: v.shade_cut_face,
            progress,
        })
        .collect();
    let rendered = pool.install(|| run_method(opts.method, &scenes, volumes))?;
    let render_s = start.elapsed().as_secs_f64();
    let image = Image::from_tiles(w, h, &rendered.tiles);
    let stats = statistics(&scenes, opts, threads, render_s, &image, rendered);
    Ok((image, stats))
}

const IDENTITY: [[f64; 4]; 4] = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// How much the affine map scales lengths (the cube root of its determinant's size).
fn length_scale(mesh_to_world: Option<[[f64; 4]; 4]>) -> f64 {
    let Some(m) = mesh_to_world else { return 1.0 };
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    det.abs().cbrt()
}

fn check_options(opts: &RenderOptions) -> Result<()> {
    if !(opts.opacity_threshold > 0.0 && opts.opacity_threshold <= 1.0) {
        return Err(InputError::new(format!(
            "opacity_threshold must be in (0, 1], got {}",
            opts.opacity_threshold
        )));
    }
    opts.method.check_interpolation(opts.interpolation)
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
pub fn thread_pool(threads: usize) -> Result<(rayon::ThreadPool, usize)> {
    let threads = if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| InputError::new(format!("could not start {threads} render threads: {e}")))?;
    Ok((pool, threads))
}

/// What a method keeps with each volume's mesh, locked for one render: the cache's own
/// slot for the first volume of each mesh, a slot of this render's for a mesh listed
/// again (seen from elsewhere, it needs structures of its own view).
struct Slots<'a, T> {
    guards: Vec<MutexGuard<'a, Option<T>>>,
    spares: Vec<Option<T>>,
    /// Per volume: (spare, index into `spares` or `guards`).
    which: Vec<(bool, usize)>,
}

impl<'a, T> Slots<'a, T> {
    fn lock(
        volumes: &'a [SceneVolume<'a>],
        slot: impl Fn(&'a MethodCache) -> &'a Mutex<Option<T>>,
    ) -> Result<Slots<'a, T>> {
        let mut out = Slots {
            guards: Vec::new(),
            spares: Vec::new(),
            which: Vec::new(),
        };
        for (i, v) in volumes.iter().enumerate() {
            if volumes[..i].iter().any(|u| std::ptr::eq(u.cache, v.cache)) {
                out.which.push((true, out.spares.len()));
                out.spares.push(None);
            } else {
                out.which.push((false, out.guards.len()));
                out.guards.push(lock(slot(v.cache))?);
            }
        }
        Ok(out)
    }

    /// Every volume's slot, in the volumes' order.
    fn slots(&mut self) -> Vec<&mut Option<T>> {
        let mut guards: Vec<Option<&mut Option<T>>> =
            self.guards.iter_mut().map(|g| Some(&mut **g)).collect();
        let mut spares: Vec<Option<&mut Option<T>>> = self.spares.iter_mut().map(Some).collect();
        self.which
            .iter()
            .filter_map(|&(spare, k)| {
                if spare {
                    spares[k].take()
                } else {
                    guards[k].take()
                }
            })
            .collect()
    }
}

fn run_method(
    method: Method,
    scenes: &[Scene<'_>],
    volumes: &[SceneVolume<'_>],
) -> Result<Rendered> {
    Ok(match method {
        Method::Eme => eme::render(scenes),
        Method::Me => me::render(scenes, Slots::lock(volumes, |c| &c.faces_vec)?.slots()),
        Method::Bunyk => bunyk::render(scenes, Slots::lock(volumes, |c| &c.bunyk)?.slots())?,
        Method::Zsweep => zsweep::render(&scenes[0]),
        Method::Reference => reference::render(scenes),
    })
}

/// The statistics of a render, with the bytes of every structure it read: those every
/// method reads, the method's own, the transfer function's and the image; per volume,
/// and summed over the volumes by name.
fn statistics(
    scenes: &[Scene<'_>],
    opts: &RenderOptions,
    threads: usize,
    render_s: f64,
    image: &Image,
    rendered: Rendered,
) -> RenderStats {
    let counted = rendered.tiles.iter().any(|t| !t.volumes.is_empty());
    let failed_pixels = image.failed.iter().filter(|&&f| f).count() as u64;
    let cell_steps = image.cells.iter().map(|&c| c as u64).sum();
    let degenerate_events = rendered.tiles.iter().map(|t| t.degenerate_events).sum();
    let volumes: Vec<VolumeStats> = scenes
        .iter()
        .zip(rendered.volumes)
        .enumerate()
        .map(|(v, (scene, built))| {
            let mut bytes = scene.mesh.common_bytes().to_vec();
            bytes.extend(built.bytes);
            bytes.push((
                "transfer_function",
                scene.tf.bytes() + scene.integrator.bytes(),
            ));
            let sum = |f: fn(&VolumeCounts) -> u64| {
                rendered
                    .tiles
                    .iter()
                    .filter_map(|t| t.volumes.get(v))
                    .map(f)
                    .sum::<u64>()
            };
            let (steps, degenerate, failed) = if counted {
                (
                    sum(|c| c.cell_steps),
                    sum(|c| c.degenerate_events),
                    sum(|c| c.failed_pixels),
                )
            } else if scenes.len() == 1 {
                (cell_steps, degenerate_events, failed_pixels)
            } else {
                // The reference integrates the volumes together: a lost ray is every one's.
                (0, 0, failed_pixels)
            };
            VolumeStats {
                build_s: scene.mesh.build_s,
                cell_steps: steps,
                degenerate_events: degenerate,
                failed_pixels: failed,
                faces_created: built.faces_created,
                cells: scene.mesh.cells.len(),
                cells_given: scene.mesh.cells_given,
                bytes,
            }
        })
        .collect();
    let mut bytes: Vec<(&'static str, usize)> = Vec::new();
    for (name, n) in volumes.iter().flat_map(|v| v.bytes.iter().copied()) {
        match bytes.iter_mut().find(|(k, _)| *k == name) {
            Some((_, total)) => *total += n,
            None => bytes.push((name, n)),
        }
    }
    bytes.push(("image", image.bytes()));
    let faces: Vec<usize> = volumes.iter().filter_map(|v| v.faces_created).collect();
    RenderStats {
        method: opts.method.name(),
        integration: opts.integration,
        interpolation: opts.interpolation,
        threads,
        build_s: volumes.iter().map(|v| v.build_s).sum(),
        render_s,
        rays: (image.width * image.height) as u64,
        cell_steps,
        degenerate_events,
        failed_pixels,
        cancelled: scenes[0].progress.cancelled(),
        faces_created: (!faces.is_empty()).then(|| faces.iter().sum()),
        bytes,
        volumes,
    }
}
