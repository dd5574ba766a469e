//! Where opaque surfaces are (issue 12): the camera-space depth of the nearest triangle
//! each pixel-centre ray meets, in the convention of Blender's Z pass, for `stop_depth`.
//!
//! The rays are the very ones a volume render casts (`Camera::region_ray`), and every hit
//! is decided by the exact test every method uses (`ray_triangle`): two triangles sharing
//! an edge agree bit for bit on which side of it a ray passes, so a pixel centre exactly on
//! the edge hits (no cracks), and surface and volume agree on every pixel.
//!
//! It has to be fast for scenes of millions of triangles: each triangle's projection is
//! bounded in pixels (in perspective a triangle crossing the camera plane is first clipped
//! to the part in front of the camera, which is what rays can meet) and binned into tiles;
//! then the tiles are done in parallel, each pixel tested exactly against the triangles
//! of its tile whose bounds hold it. Within the bounds, only the pixels the projected
//! triangle may cover (`pixel_coverage`: its edges widened by a margin far beyond rounding)
//! are tested, row by row; a triangle clipped at the camera plane, or whose projection the
//! 2D test cannot trust, has every pixel of its bounds tested. The exact test still decides
//! every hit, so the depths are those of testing every pixel of the bounds.
//!
//! Scenes are deep (many triangles behind one another), and most hits are hidden: a tile
//! takes its triangles nearest first, and a pixel skips a triangle when even the nearest
//! ray parameter a hit on it may be given (the least of its vertices' parameters, with a
//! margin for rounding) is deeper than the pixel's depth so far. The nearest hit is the
//! same in any order, so this too changes no depth.

use crate::camera::{Camera, Projection};
use crate::cell_types::sorted_triangle;
use crate::error::{InputError, Result};
use crate::geometry::{cross, dot, sub, Vec3};
use crate::output::{region_tiles, Tile, TILE};
use crate::pixel_coverage::Coverage;
use crate::ray::Ray;
use crate::ray_triangle::{intersect, triangle_params};
use crate::render::thread_pool;
use rayon::prelude::*;

/// Inclusive pixel ranges (region coordinates): columns, rows.
type PixelBounds = ((u32, u32), (u32, u32));

/// The pixels a triangle's rays may meet: its bounds and, where the 2D test is trusted,
/// the coverage (region coordinates) that narrows each row of them; and its nearest
/// vertex depth, the order a tile takes its triangles in.
type Footprint = (PixelBounds, Option<Coverage>, f64);

/// The depth map of the camera's region, rows top to bottom: per pixel, the camera-space
/// depth of the nearest triangle its ray meets within the clip range, +inf where none.
/// `points` is flat (x, y, z), in the camera's space; `triangles` flat vertex triples.
/// Zero-area triangles are never hit.
pub fn surface_depth(
    points: &[f64],
    triangles: &[i64],
    camera: &Camera,
    threads: usize,
) -> Result<Vec<f32>> {
    if !points.len().is_multiple_of(3) {
        return Err(InputError::new(format!(
            "points must be (x, y, z) triples, got {} numbers",
            points.len()
        )));
    }
    if !triangles.len().is_multiple_of(3) {
        return Err(InputError::new(format!(
            "triangles must be vertex triples, got {} indices",
            triangles.len()
        )));
    }
    let points: Vec<Vec3> = points.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    if let Some(i) = points.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
        return Err(InputError::new(format!(
            "points[{i}] is not finite: {:?}",
            points[i]
        )));
    }
    if let Some(i) = triangles
        .iter()
        .position(|&v| v < 0 || v as u64 >= points.len() as u64)
    {
        return Err(InputError::new(format!(
            "triangles[{}] refers to vertex {}, but there are {} points",
            i / 3,
            triangles[i],
            points.len()
        )));
    }
    let triangles: Vec<[u32; 3]> = triangles
        .chunks_exact(3)
        .map(|t| [t[0] as u32, t[1] as u32, t[2] as u32])
        .collect();
    let (w, h) = camera.region_size();
    let (pool, _) = thread_pool(threads)?;
    Ok(pool.install(|| depth_map(&points, &triangles, &camera.for_points(&points), w, h)))
}

fn depth_map(
    points: &[Vec3],
    triangles: &[[u32; 3]],
    camera: &Camera,
    w: usize,
    h: usize,
) -> Vec<f32> {
    let footprints: Vec<Option<Footprint>> = triangles
        .par_iter()
        .map(|&t| triangle_pixels(camera, points, t))
        .collect();
    let tiles = region_tiles(camera);
    let bins = bin(&footprints, &tiles, w);
    let view = camera.view_frame();
    let depths: Vec<Vec<f32>> = tiles
        .par_iter()
        .map(|tile| {
            let mut depth = vec![f32::INFINITY; tile.pixel_count()];
            let listed = &bins.list
                [bins.offsets[tile.index] as usize..bins.offsets[tile.index + 1] as usize];
            if listed.is_empty() {
                return depth;
            }
            let mut listed: Vec<(Footprint, u32)> = listed
                .iter()
                .filter_map(|&ti| Some((footprints[ti as usize]?, ti)))
                .collect();
            listed.sort_unstable_by(|a, b| a.0 .2.total_cmp(&b.0 .2));
            let rays: Vec<Ray> = tile
                .pixels()
                .map(|(row, col)| camera.region_ray(row, col))
                .collect();
            let tile_w = tile.cols.1 - tile.cols.0;
            for ((((c0, c1), (r0, r1)), coverage, _), ti) in listed {
                let (sorted, _) = sorted_triangle(triangles[ti as usize]);
                let corners = sorted.map(|v| points[v as usize]);
                // Made at the first pixel that needs them: most triangles are hidden.
                let mut params = None;
                let cols = (
                    (c0 as usize).max(tile.cols.0),
                    (c1 as usize).min(tile.cols.1 - 1),
                );
                for row in (r0 as usize).max(tile.rows.0)..=(r1 as usize).min(tile.rows.1 - 1) {
                    let Some((col0, col1)) =
                        coverage.map_or(Some(cols), |c| c.row_span(row as f64, cols))
                    else {
                        continue;
                    };
                    for col in col0..=col1 {
                        let i = (row - tile.rows.0) * tile_w + (col - tile.cols.0);
                        let ray = &rays[i];
                        if depth[i] < f32::INFINITY && nearest_depth(ray, corners) > depth[i] as f64
                        {
                            continue;
                        }
                        let params =
                            params.get_or_insert_with(|| triangle_params(&view, points, sorted));
                        let Some(hit) = intersect(ray, params, points, sorted) else {
                            continue;
                        };
                        if hit.t >= ray.t_min && hit.t <= ray.t_max {
                            // (+ 0.0: a surface through the eye is at depth 0, not -0.)
                            depth[i] = depth[i].min((hit.t * ray.depth_per_t) as f32 + 0.0);
                        }
                    }
                }
            }
            depth
        })
        .collect();
    let mut out = vec![f32::INFINITY; w * h];
    for (tile, depth) in tiles.iter().zip(depths) {
        for ((row, col), d) in tile.pixels().zip(depth) {
            out[row * w + col] = d;
        }
    }
    out
}

/// A lower bound on the depth `ray` may be given by a hit on the triangle `corners`:
/// `intersect` puts a hit's parameter between the least and the greatest of the vertices'
/// parameters (their projections on the ray), to within the rounding of a weighted mean of
/// them; the margins (1e-9, relative) are far beyond that rounding.
#[inline]
fn nearest_depth(ray: &Ray, corners: [Vec3; 3]) -> f64 {
    let along = corners.map(|v| dot(sub(v, ray.origin), ray.dir));
    let (lo, hi) = (
        along[0].min(along[1]).min(along[2]),
        along[0].max(along[1]).max(along[2]),
    );
    let lo = (lo - 1e-9 * lo.abs().max(hi.abs())) / ray.dir_len2;
    let depth = lo * ray.depth_per_t;
    depth - 1e-9 * depth.abs()
}

/// The pixels whose rays may meet triangle `t`: None for a zero-area triangle, one wholly
/// behind the camera or out of the clip range, or one outside the region.
fn triangle_pixels(camera: &Camera, points: &[Vec3], t: [u32; 3]) -> Option<Footprint> {
    let [a, b, c] = t.map(|v| points[v as usize]);
    if cross(sub(b, a), sub(c, a)) == [0.0; 3] {
        return None;
    }
    let q = [a, b, c].map(|p| camera.to_camera(p));
    let depth = q.map(|p| -p[2]);
    let (near, far) = camera.clip;
    if depth.iter().all(|&d| d < near) || depth.iter().all(|&d| d > far) {
        return None;
    }
    // The part of the triangle a ray can meet: in perspective, what lies in front of the
    // camera, the triangle clipped at a depth just above zero (or the clip start). Rays meet
    // the rest nearer than that, within rounding of the eye.
    let mut polygon = [[0.0; 3]; 4];
    let mut corners = 0;
    let mut push = |p: Vec3| {
        polygon[corners] = p;
        corners += 1;
    };
    match camera.projection {
        Projection::Orthographic => q.into_iter().for_each(&mut push),
        Projection::Perspective => {
            let size = q
                .iter()
                .flat_map(|p| p.iter())
                .fold(0.0f64, |m, x| m.max(x.abs()));
            let cut = near.max(1e-9 * size).max(f64::MIN_POSITIVE);
            for k in 0..3 {
                let (p, r) = (q[k], q[(k + 1) % 3]);
                let (dp, dr) = (depth[k], depth[(k + 1) % 3]);
                if dp >= cut {
                    push(p);
                }
                if (dp >= cut) != (dr >= cut) {
                    let f = (cut - dp) / (dr - dp);
                    // On the cut plane exactly, so that it projects in front of the camera.
                    push([p[0] + (r[0] - p[0]) * f, p[1] + (r[1] - p[1]) * f, -cut]);
                }
            }
        }
    }
    let polygon = &polygon[..corners];
    let (mut cols, mut rows) = (
        (f64::INFINITY, f64::NEG_INFINITY),
        (f64::INFINITY, f64::NEG_INFINITY),
    );
    let mut projected = [(0.0, 0.0); 4];
    for (k, &p) in polygon.iter().enumerate() {
        let (col, row) = camera.project_camera_point(p)?;
        projected[k] = (col, row);
        cols = (cols.0.min(col), cols.1.max(col));
        rows = (rows.0.min(row), rows.1.max(row));
    }
    if !(cols.0.is_finite() && cols.1.is_finite() && rows.0.is_finite() && rows.1.is_finite()) {
        // Projected beyond what f64 holds (a point within rounding of the eye): every pixel.
        let (w, h) = camera.region_size();
        return Some((
            ((0, w as u32 - 1), (0, h as u32 - 1)),
            None,
            depth[0].min(depth[1]).min(depth[2]),
        ));
    }
    // Only the whole triangle projects to its corners: a clipped one also has rays meeting
    // it behind the cut, within rounding of the eye, wherever they point.
    let coverage = match polygon {
        [a, b, c] if [a, b, c] == [&q[0], &q[1], &q[2]] => {
            let [x0, y0, _, _] = camera.region;
            let shift = |(col, row): (f64, f64)| (col - x0 as f64, row - y0 as f64);
            Coverage::new([
                shift(projected[0]),
                shift(projected[1]),
                shift(projected[2]),
            ])
        }
        _ => None,
    };
    Some((
        camera.region_pixels(cols, rows)?,
        coverage,
        depth[0].min(depth[1]).min(depth[2]),
    ))
}

/// Triangles per tile: `list[offsets[i]..offsets[i + 1]]` are those whose pixel bounds
/// meet tile `i`.
struct Bins {
    offsets: Vec<u32>,
    list: Vec<u32>,
}

fn bin(footprints: &[Option<Footprint>], tiles: &[Tile], w: usize) -> Bins {
    let across = w.div_ceil(TILE);
    let tiles_of = |((c0, c1), (r0, r1)): PixelBounds| {
        (r0 as usize / TILE..=r1 as usize / TILE).flat_map(move |ty| {
            (c0 as usize / TILE..=c1 as usize / TILE).map(move |tx| ty * across + tx)
        })
    };
    let mut offsets = vec![0u32; tiles.len() + 1];
    for (b, _, _) in footprints.iter().flatten() {
        for i in tiles_of(*b) {
            offsets[i + 1] += 1;
        }
    }
    for i in 0..tiles.len() {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut list = vec![0u32; offsets[tiles.len()] as usize];
    for (t, b) in footprints.iter().enumerate() {
        if let Some((b, _, _)) = b {
            for i in tiles_of(*b) {
                list[fill[i] as usize] = t as u32;
                fill[i] += 1;
            }
        }
    }
    Bins { offsets, list }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(projection: Projection, clip: Option<(f64, f64)>) -> Camera {
        // At (0.5, 0.5, 5) looking down -Z; 8x8 pixels over [-0.5, 0.5]^2 (perspective: at
        // depth 1), so pixel centres fall on multiples of 1/8 and on the diagonal below.
        let m = [
            [1.0, 0.0, 0.0, 0.5],
            [0.0, 1.0, 0.0, 0.5],
            [0.0, 0.0, 1.0, 5.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        Camera::new(m, projection, 8, 8, [-0.5, 0.5, -0.5, 0.5], None, clip).unwrap()
    }

    /// The unit square at z = 0 as two triangles sharing the diagonal (0,0)-(1,1).
    fn square() -> (Vec<f64>, Vec<i64>) {
        (
            vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0],
            vec![0, 1, 2, 0, 2, 3],
        )
    }

    #[test]
    fn a_square_of_two_triangles_has_no_crack_along_its_diagonal() {
        let (points, tris) = square();
        // Orthographic: the square covers the whole 8x8 frame, pixel centres on its diagonal.
        let depth =
            surface_depth(&points, &tris, &camera(Projection::Orthographic, None), 1).unwrap();
        assert!(depth.iter().all(|&d| d == 5.0), "{depth:?}");
        // The same with half the square: the diagonal's pixels belong to the half kept.
        let depth = surface_depth(
            &points,
            &tris[..3],
            &camera(Projection::Orthographic, None),
            1,
        )
        .unwrap();
        let hit = depth.iter().filter(|d| d.is_finite()).count();
        assert_eq!(hit, 28 + 8, "the lower triangle and its diagonal");
    }

    #[test]
    fn perspective_depth_is_along_the_axis_and_clipped() {
        let (points, tris) = square();
        let depth =
            surface_depth(&points, &tris, &camera(Projection::Perspective, None), 2).unwrap();
        // The frame at depth 1 is 1 wide, at depth 5 it is 5 wide: the square is the middle.
        assert_eq!(depth.iter().filter(|d| **d == 5.0).count(), 4);
        assert!(depth.iter().all(|d| *d == 5.0 || d.is_infinite()));
        let clipped = surface_depth(
            &points,
            &tris,
            &camera(Projection::Perspective, Some((0.1, 4.0))),
            2,
        )
        .unwrap();
        assert!(clipped.iter().all(|d| d.is_infinite()));
    }

    #[test]
    fn a_triangle_through_the_camera_plane_is_clipped_not_lost() {
        // A floor at y = -1 under a camera at the origin looking down -Z, reaching from
        // behind the camera (z = 10) to far in front: the rows below the horizon hit it
        // at depth 1 / |y| of their ray, the rows above miss it.
        let points = vec![-50.0, -1.0, 10.0, 50.0, -1.0, 10.0, 0.0, -1.0, -100.0];
        let m = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let cam = Camera::new(
            m,
            Projection::Perspective,
            8,
            8,
            [-0.5, 0.5, -0.5, 0.5],
            None,
            None,
        )
        .unwrap();
        let depth = surface_depth(&points, &[0, 1, 2], &cam, 1).unwrap();
        for row in 0..8 {
            let y = 0.5 - (row as f64 + 0.5) / 8.0;
            for col in 0..8 {
                let d = depth[row * 8 + col] as f64;
                if y < 0.0 {
                    assert!((d - 1.0 / -y).abs() < 1e-5 * d, "row {row}: {d}");
                } else {
                    assert!(d.is_infinite());
                }
            }
        }
    }

    #[test]
    fn bad_input_and_degenerate_triangles() {
        let (points, _) = square();
        let cam = camera(Projection::Orthographic, None);
        assert!(surface_depth(&points, &[0, 1, 7], &cam, 1).is_err());
        assert!(surface_depth(&points, &[0, 1, -1], &cam, 1).is_err());
        assert!(surface_depth(&[f64::NAN, 0.0, 0.0], &[], &cam, 1).is_err());
        assert!(surface_depth(&points, &[0, 1, 1, 0, 0, 0], &cam, 1)
            .unwrap()
            .iter()
            .all(|d| d.is_infinite()));
        let collinear = [0.0, 0.0, 0.0, 0.5, 0.5, 0.0, 1.0, 1.0, 0.0];
        assert!(surface_depth(&collinear, &[0, 1, 2], &cam, 1)
            .unwrap()
            .iter()
            .all(|d| d.is_infinite()));
        assert!(surface_depth(&points, &[], &cam, 1)
            .unwrap()
            .iter()
            .all(|d| d.is_infinite()));
    }
}
