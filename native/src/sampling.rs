//! Several rays per pixel (issue 31): anti-aliasing under Blender's pixel filter
//! (`pixel_filter`) and depth of field through a thin lens, as Cycles samples them.
//!
//! Every sample is a whole view (`Camera::sample_view`): all pixels' rays moved by the
//! same offset inside their pixels and, with a lens, started at the same lens point. So
//! each sample is an ordinary render by any method, with the opaque surfaces found again
//! along its own rays (`surface_depth`), and a pixel is the mean of its samples (the
//! filter is importance sampled: every sample weighs the same).
//!
//! Adaptive anti-aliasing (no lens): a first pass casts the pixel-centre rays (the image
//! of one sample per pixel); the pixels that show an edge (`needs_samples`: a colour or
//! opacity off the mean of their neighbours by over `ADAPTIVE_STEP`: silhouettes, bends of
//! steep gradients; or a surface's edge or a depth step in the stop depth, where surfaces
//! cut the volume), and those within the filter's reach of them, take the samples; the others keep their centre ray. A sample pass ends the
//! rays of the pixels it does not refine at depth 0 (their stop depth), which no method
//! traces (`StopDepth::sees_nothing`): a pass costs its refined pixels, its tiles with
//! none are not visited. With a lens every pixel may blur, so every pixel takes every
//! sample.
//!
//! The passes of a pixel with several samples, as Blender's renderers define them:
//! Combined is the mean (filtered); Depth the nearest of its samples' first points (Blender's
//! Z pass is not filtered: it is one depth, never a mix of two surfaces'); Cells sums the
//! cells of every ray cast for the pixel (the work it took); `failed_samples` counts its
//! samples whose traversal was lost (`failed` is set where any was) and `samples` how
//! many samples its estimate has.

use crate::camera::Camera;
use crate::error::{InputError, Result};
use crate::output::{Image, RenderStats};
use crate::pixel_filter;
use crate::progress::Progress;
use crate::render::{render_scene, RenderOptions, SceneVolume};
use crate::stop_depth::StopDepth;
use crate::surface_depth::surface_depth;
use crate::view_culling::Reach;
use std::f64::consts::PI;
use std::sync::atomic::Ordering;

/// A pixel more than this off the mean of its neighbours in a channel of its premultiplied
/// RGBA is refined: at an edge between two unrefined pixels the step is then under about
/// three times this, of which a pixel's filter sees a tenth beyond its half pixel.
pub const ADAPTIVE_STEP: f32 = 2.0 / 255.0;

/// A stop-depth window spanning more than this fraction of its nearest depth holds a
/// surface's edge (or a fold): refined where the volume shows.
const DEPTH_STEP: f32 = 0.05;

/// Most samples a pixel takes.
pub const MAX_SAMPLES: usize = 4096;

/// A thin lens (Cycles' camera depth of field), in camera-space units.
#[derive(Clone, Copy, Debug)]
pub struct Lens {
    /// The aperture's radius (Cycles: focal length / (2 f-stop)).
    pub radius: f64,
    /// Depth of the plane in focus.
    pub focus_distance: f64,
    /// A regular polygon of this many blades (3 or more), else a disk.
    pub blades: u32,
    /// The polygon's rotation (radians).
    pub rotation: f64,
    /// Anamorphic ratio: the aperture's x divided by it (Cycles' aperture ratio).
    pub ratio: f64,
}

/// How a render samples its pixels.
#[derive(Clone, Copy, Debug)]
pub struct Sampling {
    /// Samples per pixel (refined pixels only, when adaptive).
    pub samples: usize,
    /// The pixel filter's size in pixels (Blender's Filter Size).
    pub filter_size: f64,
    /// Refine only where the first pass shows edges (ignored with a lens).
    pub adaptive: bool,
    pub lens: Option<Lens>,
}

impl Sampling {
    /// One ray through each pixel centre: the render of `render_scene`.
    pub const CENTRE: Sampling = Sampling {
        samples: 1,
        filter_size: 1.5,
        adaptive: true,
        lens: None,
    };

    pub(crate) fn check(&self) -> Result<()> {
        if !(1..=MAX_SAMPLES).contains(&self.samples) {
            return Err(InputError::new(format!(
                "samples must be from 1 to {MAX_SAMPLES}, got {}",
                self.samples
            )));
        }
        if !(self.filter_size >= 0.0 && self.filter_size <= 500.0) {
            return Err(InputError::new(format!(
                "filter_size must be from 0 to 500 pixels, got {}",
                self.filter_size
            )));
        }
        if let Some(l) = self.lens {
            if !(l.radius >= 0.0
                && l.radius.is_finite()
                && l.focus_distance > 0.0
                && l.focus_distance.is_finite()
                && l.ratio > 0.0
                && l.ratio.is_finite()
                && l.rotation.is_finite())
            {
                return Err(InputError::new(format!(
                    "lens needs radius >= 0, focus_distance > 0 and ratio > 0 (all finite), got {l:?}"
                )));
            }
        }
        Ok(())
    }

    /// A lens that blurs (radius > 0), if any.
    fn blurring_lens(&self) -> Option<Lens> {
        self.lens.filter(|l| l.radius > 0.0)
    }

    /// How far this sampling's rays stray from the pixel centres' (view culling's reach):
    /// a sample's offset is at most the filter's size (`pixel_filter::offset`); a lens
    /// point lies within radius / ratio in x and radius in y (`aperture_point`). One
    /// sample is the pixel-centre ray through the lens's centre (`sample_point`).
    pub fn reach(&self) -> Reach {
        if self.samples == 1 {
            return Reach::CENTRE;
        }
        Reach {
            pixels: self.filter_size,
            lens: self
                .blurring_lens()
                .map(|l| ((l.radius / l.ratio, l.radius), l.focus_distance)),
        }
    }
}

/// The opaque surfaces of a render: none, a stop depth at the pixel centres (one ray per
/// pixel only), or triangles (flat (x, y, z) points in the camera's space and vertex
/// triples, as `surface_depth` takes them), found again along every sample's rays.
#[derive(Clone, Copy)]
pub enum Surfaces<'a> {
    None,
    Depth(&'a StopDepth),
    Triangles(&'a [f64], &'a [i64]),
}

/// A render of several samples per pixel: the image (see the module for each pass), its
/// statistics over every pass, and per pixel its samples and lost samples.
pub struct Sampled {
    pub image: Image,
    pub stats: RenderStats,
    pub samples: Vec<u32>,
    pub failed_samples: Vec<u32>,
}

/// The radical inverse of `i` in `base` (the van der Corput sequence).
fn radical_inverse(mut i: usize, base: usize) -> f64 {
    let (mut inv, mut f) = (0.0, 1.0 / base as f64);
    while i > 0 {
        inv += (i % base) as f64 * f;
        i /= base;
        f /= base as f64;
    }
    inv
}

/// Sample `i` of `n`: its pixel offset (columns, rows) and its point on the lens. The
/// offsets are a Hammersley set (stratified in x and in y alone: an edge along a pixel
/// row or column sees `n` levels) through the filter's inverse distribution; the lens
/// points are the Halton pair of bases 3 and 5 on the aperture. One sample is the centre.
fn sample_point(i: usize, n: usize, sampling: &Sampling) -> ((f64, f64), Option<(f64, f64)>) {
    let half = 0.5 / n as f64;
    let u = (i as f64 + 0.5) / n as f64;
    let v = (radical_inverse(i, 2) + half).fract();
    let size = sampling.filter_size;
    let offset = (pixel_filter::offset(u, size), pixel_filter::offset(v, size));
    let lens = sampling.blurring_lens().map(|l| {
        aperture_point(
            &l,
            (radical_inverse(i, 3) + half).fract(),
            (radical_inverse(i, 5) + half).fract(),
        )
    });
    (offset, lens)
}

/// The point of the aperture for (a, b) in the unit square, uniform over its area: a disk
/// by the concentric map (Shirley and Chiu, as Cycles' `sample_uniform_disk`), or a
/// regular polygon of `blades` corners, one triangle (centre, corner k, corner k + 1)
/// picked by `a`.
fn aperture_point(lens: &Lens, a: f64, b: f64) -> (f64, f64) {
    let (x, y) = if lens.blades >= 3 {
        let n = lens.blades as f64;
        let k = (a * n).floor().min(n - 1.0);
        let a = a * n - k;
        let corner = |j: f64| {
            let angle = lens.rotation + 2.0 * PI * j / n;
            (angle.cos(), angle.sin())
        };
        let (p, q) = (corner(k), corner(k + 1.0));
        // Uniform in the triangle (0, p, q): sqrt spreads the radius by area.
        let r = a.sqrt();
        (
            r * ((1.0 - b) * p.0 + b * q.0),
            r * ((1.0 - b) * p.1 + b * q.1),
        )
    } else {
        let (u, v) = (2.0 * a - 1.0, 2.0 * b - 1.0);
        if u == 0.0 && v == 0.0 {
            (0.0, 0.0)
        } else if u.abs() > v.abs() {
            let angle = PI / 4.0 * (v / u);
            (u * angle.cos(), u * angle.sin())
        } else {
            let angle = PI / 2.0 - PI / 4.0 * (u / v);
            (v * angle.cos(), v * angle.sin())
        }
    };
    (lens.radius * x / lens.ratio, lens.radius * y)
}

/// The pixels of a `w` x `h` region that need more than their centre ray, from the first
/// pass's premultiplied `rgba` and, with surfaces, their stop `depth`: those whose value in
/// a channel is more than `ADAPTIVE_STEP` from the mean of their eight neighbours (an edge
/// or a bend: a symmetric filter of a linear gradient is its centre value, so a steep but
/// straight gradient needs no samples), or whose 3 x 3 window holds a surface's edge
/// (finite and infinite stop depths, or a span over `DEPTH_STEP` of the nearest) where some
/// volume shows; then the pixels within `reach` - 1 of those (a wider filter reaches
/// further beyond the pixels next to an edge).
pub fn needs_samples(
    rgba: &[f32],
    depth: Option<&[f32]>,
    w: usize,
    h: usize,
    reach: usize,
) -> Vec<bool> {
    let channel = |k: usize| -> Vec<f32> { rgba.iter().skip(k).step_by(4).copied().collect() };
    let mut wanted = vec![false; w * h];
    for k in 0..4 {
        let values = channel(k);
        for (i, mean) in neighbour_mean(&values, w, h).into_iter().enumerate() {
            wanted[i] |= (values[i] - mean).abs() > ADAPTIVE_STEP;
        }
    }
    if let Some(depth) = depth {
        let (_, alpha) = window_range(&channel(3), w, h, 1);
        let (lo, hi) = window_range(depth, w, h, 1);
        for i in 0..w * h {
            let edge = (hi[i] == f32::INFINITY && lo[i] < f32::INFINITY)
                || (hi[i] < f32::INFINITY && hi[i] - lo[i] > DEPTH_STEP * lo[i]);
            wanted[i] |= edge && alpha[i] > 0.0;
        }
    }
    if reach > 1 {
        let flags: Vec<f32> = wanted.iter().map(|&x| f32::from(u8::from(x))).collect();
        let (_, near) = window_range(&flags, w, h, reach - 1);
        wanted = near.iter().map(|&x| x > 0.0).collect();
    }
    wanted
}

/// The mean of each pixel's neighbours (eight inside the image, fewer at its border).
fn neighbour_mean(values: &[f32], w: usize, h: usize) -> Vec<f32> {
    (0..w * h)
        .map(|p| {
            let (r, c) = (p / w, p % w);
            let (mut sum, mut n) = (0.0, 0.0);
            for rr in r.saturating_sub(1)..=(r + 1).min(h - 1) {
                for cc in c.saturating_sub(1)..=(c + 1).min(w - 1) {
                    if (rr, cc) != (r, c) {
                        sum += values[rr * w + cc];
                        n += 1.0;
                    }
                }
            }
            if n > 0.0 {
                sum / n
            } else {
                values[p]
            }
        })
        .collect()
}

/// The least and greatest value of each pixel's window of `reach` pixels either side
/// (separable: along rows, then along columns).
fn window_range(values: &[f32], w: usize, h: usize, reach: usize) -> (Vec<f32>, Vec<f32>) {
    let window = |i: usize, n: usize| i.saturating_sub(reach)..=(i + reach).min(n - 1);
    let rows = |src: &[f32], pick: fn(f32, f32) -> f32| -> Vec<f32> {
        (0..w * h)
            .map(|p| {
                window(p % w, w)
                    .map(|c| src[p - p % w + c])
                    .fold(src[p], pick)
            })
            .collect()
    };
    let cols = |src: &[f32], pick: fn(f32, f32) -> f32| -> Vec<f32> {
        (0..w * h)
            .map(|p| {
                window(p / w, h)
                    .map(|r| src[r * w + p % w])
                    .fold(src[p], pick)
            })
            .collect()
    };
    (
        cols(&rows(values, f32::min), f32::min),
        cols(&rows(values, f32::max), f32::max),
    )
}

/// Renders the volumes with `sampling`'s samples per pixel (see the module); one centre
/// sample without a lens is `render_scene` itself.
pub fn render_sampled(
    volumes: &[SceneVolume<'_>],
    camera: &Camera,
    opts: &RenderOptions,
    surfaces: Surfaces<'_>,
    sampling: &Sampling,
    progress: &Progress,
) -> Result<Sampled> {
    sampling.check()?;
    let (w, h) = camera.region_size();
    let lens = sampling.blurring_lens();
    let adaptive = sampling.adaptive && lens.is_none();
    if sampling.samples == 1 && lens.is_none() {
        let stop = stop_depth(surfaces, camera, opts.threads)?;
        let (image, stats) = render_scene(volumes, camera, opts, stop.as_ref(), progress)?;
        let failed_samples = image.failed.iter().map(|&f| u32::from(f)).collect();
        return Ok(Sampled {
            image,
            stats,
            samples: vec![1; w * h],
            failed_samples,
        });
    }
    if let Surfaces::Depth(_) = surfaces {
        return Err(InputError::new(
            "stop_depth holds the depths at the pixel centres only: with samples > 1 or a lens, pass the surfaces' triangles (surfaces=) instead",
        ));
    }
    let passes = sampling.samples + usize::from(adaptive);
    progress.passes_total.store(passes, Ordering::Relaxed);
    let mut acc = Accumulated::new(w * h);
    let mut wanted = vec![true; w * h];
    let mut stats = None;
    if adaptive {
        let stop = stop_depth(surfaces, camera, opts.threads)?;
        let (image, centre_stats) = render_scene(volumes, camera, opts, stop.as_ref(), progress)?;
        // A filter wider than 16 pixels blurs edges further than this looks (its tails are light).
        let reach = (sampling.filter_size.ceil() as usize).clamp(1, 16);
        wanted = needs_samples(
            &image.rgba,
            stop.as_ref().map(StopDepth::depths),
            w,
            h,
            reach,
        );
        acc.centre(&image, &wanted);
        stats = Some(centre_stats);
        next_pass(progress);
    }
    for i in 0..sampling.samples {
        // The first pass runs even when cancelled already (it then returns at once, its
        // tiles empty): the statistics come from the passes.
        if !wanted.iter().any(|&x| x) || (stats.is_some() && progress.cancelled()) {
            break;
        }
        let (offset, point) = sample_point(i, sampling.samples, sampling);
        let view =
            camera.sample_view(offset, point.zip(lens).map(|(p, l)| (p, l.focus_distance)))?;
        let stop = masked_stop(surfaces, &view, &wanted, opts.threads)?;
        let (image, pass_stats) = render_scene(volumes, &view, opts, Some(&stop), progress)?;
        acc.sample(&image, &wanted);
        stats = Some(match stats {
            None => pass_stats,
            Some(s) => merged(s, pass_stats),
        });
        next_pass(progress);
    }
    let mut stats = stats.expect("a render of samples casts at least one pass");
    let image = acc.image(w, h);
    stats.failed_pixels = image.failed.iter().filter(|&&f| f).count() as u64;
    stats.rays = acc.rays;
    Ok(Sampled {
        image,
        stats,
        samples: acc.count,
        failed_samples: acc.failed,
    })
}

fn next_pass(progress: &Progress) {
    progress.passes_done.fetch_add(1, Ordering::Relaxed);
    progress.tiles_done.store(0, Ordering::Relaxed);
}

/// The stop depth of the surfaces along `camera`'s rays.
fn stop_depth(
    surfaces: Surfaces<'_>,
    camera: &Camera,
    threads: usize,
) -> Result<Option<StopDepth>> {
    let (w, h) = camera.region_size();
    match surfaces {
        Surfaces::None => Ok(None),
        Surfaces::Depth(d) => Ok(Some(StopDepth::new(w, h, d.depths().to_vec())?)),
        Surfaces::Triangles(points, triangles) => Ok(Some(StopDepth::new(
            w,
            h,
            surface_depth(points, triangles, camera, threads)?,
        )?)),
    }
}

/// The stop depth of a sample pass: the surfaces' along its rays, 0 (nothing seen) at
/// the pixels it does not refine.
fn masked_stop(
    surfaces: Surfaces<'_>,
    camera: &Camera,
    wanted: &[bool],
    threads: usize,
) -> Result<StopDepth> {
    let (w, h) = camera.region_size();
    let mut depth = match stop_depth(surfaces, camera, threads)? {
        Some(stop) => stop.depths().to_vec(),
        None => vec![f32::INFINITY; w * h],
    };
    for (d, &want) in depth.iter_mut().zip(wanted) {
        if !want {
            *d = 0.0;
        }
    }
    StopDepth::new(w, h, depth)
}

/// The statistics of two passes together: times, rays and counts add up, per volume too;
/// the structures are those of the later pass (each pass builds the same, but for the
/// entry lists of its view).
fn merged(a: RenderStats, b: RenderStats) -> RenderStats {
    let volumes = a
        .volumes
        .into_iter()
        .zip(b.volumes)
        .map(|(va, vb)| crate::output::VolumeStats {
            build_s: va.build_s,
            cell_steps: va.cell_steps + vb.cell_steps,
            degenerate_events: va.degenerate_events + vb.degenerate_events,
            failed_pixels: va.failed_pixels + vb.failed_pixels,
            ..vb
        })
        .collect();
    RenderStats {
        render_s: a.render_s + b.render_s,
        rays: a.rays + b.rays,
        cell_steps: a.cell_steps + b.cell_steps,
        degenerate_events: a.degenerate_events + b.degenerate_events,
        failed_pixels: a.failed_pixels + b.failed_pixels,
        cancelled: a.cancelled || b.cancelled,
        volumes,
        ..b
    }
}

/// The samples of every pixel so far.
struct Accumulated {
    rgba: Vec<f64>,
    depth: Vec<f32>,
    cells: Vec<u32>,
    failed: Vec<u32>,
    count: Vec<u32>,
    /// Rays cast for the pixels (the centre pass's, and each sample's of a refined pixel).
    rays: u64,
}

impl Accumulated {
    fn new(n: usize) -> Accumulated {
        Accumulated {
            rgba: vec![0.0; 4 * n],
            depth: vec![f32::INFINITY; n],
            cells: vec![0; n],
            failed: vec![0; n],
            count: vec![0; n],
            rays: 0,
        }
    }

    /// The centre pass: every pixel's cells; the whole estimate of those not refined.
    fn centre(&mut self, image: &Image, wanted: &[bool]) {
        for (p, &want) in wanted.iter().enumerate() {
            self.cells[p] += image.cells[p];
            if !want {
                self.take(image, p);
            }
        }
        self.rays += wanted.len() as u64;
    }

    /// A sample pass: one more sample of each refined pixel.
    fn sample(&mut self, image: &Image, wanted: &[bool]) {
        for (p, &want) in wanted.iter().enumerate() {
            if want {
                self.cells[p] += image.cells[p];
                self.take(image, p);
                self.rays += 1;
            }
        }
    }

    fn take(&mut self, image: &Image, p: usize) {
        for k in 0..4 {
            self.rgba[4 * p + k] += f64::from(image.rgba[4 * p + k]);
        }
        self.depth[p] = self.depth[p].min(image.depth[p]);
        self.failed[p] += u32::from(image.failed[p]);
        self.count[p] += 1;
    }

    fn image(&self, w: usize, h: usize) -> Image {
        let rgba = self
            .rgba
            .iter()
            .enumerate()
            .map(|(i, &v)| (v / f64::from(self.count[i / 4].max(1))) as f32)
            .collect();
        Image {
            width: w,
            height: h,
            rgba,
            depth: self.depth.clone(),
            cells: self.cells.clone(),
            failed: self.failed.iter().map(|&f| f > 0).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_sample_is_the_pixel_centre_and_offsets_follow_the_filter() {
        let s = Sampling {
            samples: 1,
            ..Sampling::CENTRE
        };
        let ((dx, dy), lens) = sample_point(0, 1, &s);
        assert!(dx.abs() < 1e-12 && dy.abs() < 1e-12 && lens.is_none());
        // Sixteen samples: the x offsets are the filter's quantiles (i + 0.5) / 16.
        let s = Sampling {
            samples: 16,
            ..Sampling::CENTRE
        };
        for i in 0..16 {
            let ((dx, dy), _) = sample_point(i, 16, &s);
            let u = (i as f64 + 0.5) / 16.0;
            assert!((pixel_filter::cdf(dx, 1.5) - u).abs() < 1e-12);
            assert!(dx.abs() <= 1.5 && dy.abs() <= 1.5);
        }
    }

    #[test]
    fn aperture_points_fill_the_disk_or_the_polygon() {
        let disk = Lens {
            radius: 2.0,
            focus_distance: 1.0,
            blades: 0,
            rotation: 0.0,
            ratio: 1.0,
        };
        let n = 4096;
        let points: Vec<(f64, f64)> = (0..n)
            .map(|i| aperture_point(&disk, (i as f64 + 0.5) / n as f64, radical_inverse(i, 2)))
            .collect();
        assert!(points.iter().all(|(x, y)| x.hypot(*y) <= 2.0 + 1e-12));
        // Uniform over the area: a quarter of the points within half the radius.
        let inner = points.iter().filter(|(x, y)| x.hypot(*y) < 1.0).count();
        assert!((inner as f64 / n as f64 - 0.25).abs() < 0.01, "{inner}");
        let hexagon = Lens { blades: 6, ..disk };
        for i in 0..200 {
            let (x, y) = aperture_point(&hexagon, (i as f64 + 0.5) / 200.0, radical_inverse(i, 3));
            // Inside the hexagon of circumradius 2: within its inradius along each edge normal.
            for k in 0..6 {
                let a = PI / 6.0 + PI / 3.0 * k as f64;
                assert!(x * a.cos() + y * a.sin() <= 2.0 * (PI / 6.0).cos() + 1e-12);
            }
        }
    }

    #[test]
    fn edges_and_surface_cuts_are_refined_flat_regions_are_not() {
        // A 6x1 row: a step in alpha between columns 2 and 3, reach 1.
        let mut rgba = vec![0.0f32; 4 * 6];
        for c in 3..6 {
            rgba[4 * c + 3] = 1.0;
        }
        assert_eq!(
            needs_samples(&rgba, None, 6, 1, 1),
            vec![false, false, true, true, false, false]
        );
        // Flat colour, a surface's edge between columns 3 and 4 under a faint volume.
        let rgba = vec![0.1f32; 4 * 6];
        let depth = [1.0, 1.0, 1.0, 1.0, f32::INFINITY, f32::INFINITY];
        assert_eq!(
            needs_samples(&rgba, Some(&depth), 6, 1, 1),
            vec![false, false, false, true, true, false]
        );
        // Within a 3x3 image the window reaches along columns too.
        let mut rgba = vec![0.0f32; 4 * 9];
        rgba[4 * 8] = 1.0;
        let wanted = needs_samples(&rgba, None, 3, 3, 1);
        assert_eq!(
            wanted,
            vec![false, false, false, false, true, true, false, true, true]
        );
    }
}
