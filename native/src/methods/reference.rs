//! An independent reference renderer: slow, shares neither the fast path's traversal nor
//! its integration, and is checked against closed-form answers before anything is checked
//! against it.
//!
//! Along each ray the emission–absorption equations
//!     d(tau_acc)/dt = tau(s(t)),   dC/dt = c(s(t)) tau(s(t)) exp(-tau_acc)
//! are integrated by an adaptive Runge–Kutta method (Dormand–Prince 5(4)) in double
//! precision. The field s(t) at any point is found by point location: the cells whose
//! bounding boxes overlap the point (a uniform grid of them) are tested by inverting their
//! own interpolation (barycentric for tetrahedra, trilinear for hexahedra, the wedge's and
//! the pyramid's own shape functions) with Newton's method, and the field is interpolated
//! the cell's own way. Outside every cell the medium is empty. A shaded cut face's field
//! is located the same way, at the plane's point of the ray.

use crate::cell_interpolation::{field_at, inside, local_coordinates};
use crate::clip_planes::cut_face;
use crate::geometry::{add, scale};
use crate::integration::SegmentColor;
use crate::mesh::Mesh;
use crate::output::{region_tiles, render_tiles, Rendered, VolumeRendered};
use crate::point_location::CellGrid;
use crate::ray::Ray;
use crate::scene::Scene;
use crate::transfer::TransferFunction;

/// Steps one reference ray may take at the most: a million steps of 1/32 cell cover rays
/// through some thirty thousand cells.
const MAX_STEPS: f64 = 1e6;

/// The reference renderer's view of a mesh.
pub struct Reference<'a> {
    pub mesh: &'a Mesh,
    pub grid: &'a CellGrid,
    pub tf: &'a TransferFunction,
}

impl Reference<'_> {
    /// Colour and extinction at ray parameter `t` (zero outside the volume), and the piece
    /// of the medium the point lies in: 0 outside every cell, else its cell (+1) where the
    /// field is one per cell (constant in each cell, it jumps at the faces), else 1 (a
    /// point field is continuous inside the volume).
    fn medium(&self, ray: &Ray, t: f64, last: &mut Option<usize>) -> ([f64; 4], usize) {
        match self.field(ray, t, last) {
            Some((c, s)) => (
                self.tf.sample(s),
                if self.mesh.cell_value(c as u32).is_some() {
                    c + 1
                } else {
                    1
                },
            ),
            None => ([0.0; 4], 0),
        }
    }

    /// The cell holding the point at ray parameter `t` (trying `last` first, then
    /// remembered there) and the field there, interpolated the cell's own way; None
    /// outside every cell.
    fn field(&self, ray: &Ray, t: f64, last: &mut Option<usize>) -> Option<(usize, f64)> {
        let p = add(ray.origin, scale(ray.dir, t));
        let try_cell = |c: usize| {
            let u = local_coordinates(self.mesh, c, p)?;
            inside(self.mesh.cells.kind(c), u).then(|| field_at(self.mesh, c, u))
        };
        let found = last.and_then(|c| try_cell(c).map(|s| (c, s))).or_else(|| {
            self.grid
                .candidates(p)
                .iter()
                .find_map(|&c| try_cell(c as usize).map(|s| (c as usize, s)))
        });
        if let Some((c, _)) = found {
            *last = Some(c);
        }
        found
    }

    /// Where `ray` meets this volume's shaded cut face, and the face's colour: the point
    /// of the plane located in the mesh on its own (`clip_planes::cut_face`); None where
    /// it has none or the point lies outside every cell.
    fn cut_face(&self, ray: &Ray) -> Option<(f64, SegmentColor)> {
        let t = ray.cut_face?;
        let (_, s) = self.field(ray, t, &mut None)?;
        Some((t, cut_face(ray, self.tf, (t, s))?))
    }

    /// The ray's parameter range inside the mesh's bounding box and its clip range.
    pub fn extent(&self, ray: &Ray) -> Option<(f64, f64)> {
        let (mut t0, mut t1) = (ray.t_min.max(0.0), ray.t_max);
        let [lo, hi] = self.grid.bounds();
        for k in 0..3 {
            if ray.dir[k] == 0.0 {
                if ray.origin[k] < lo[k] || ray.origin[k] > hi[k] {
                    return None;
                }
                continue;
            }
            let (a, b) = (
                (lo[k] - ray.origin[k]) / ray.dir[k],
                (hi[k] - ray.origin[k]) / ray.dir[k],
            );
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
        (t1 > t0).then_some((t0, t1))
    }
}

/// Premultiplied RGBA of one ray over the parameter range [t0, t1] through the volumes
/// `seen` (each with the ray in its mesh space: the same parameter is the same point in
/// all), steps no longer than `max_step` (so no cell much thinner than the others is
/// stepped over); None when the step control gave up (see `attempts`). Where volumes
/// overlap their extinctions and emissions (colour times extinction) add.
fn trace(
    seen: &[(&Reference<'_>, Ray)],
    t0: f64,
    t1: f64,
    tolerance: f64,
    max_step: f64,
) -> Option<[f64; 4]> {
    // Dormand–Prince 5(4) on y = (optical depth, r, g, b).
    const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
    const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ];
    const B5: [f64; 7] = [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ];
    const B4: [f64; 7] = [
        5179.0 / 57600.0,
        0.0,
        7571.0 / 16695.0,
        393.0 / 640.0,
        -92097.0 / 339200.0,
        187.0 / 2100.0,
        1.0 / 40.0,
    ];
    let mut last = vec![None; seen.len()];
    // The derivatives at `t`, and the pieces of the media there (see `medium`), one
    // number for all the volumes.
    let mut f = |t: f64, y: &[f64; 4]| -> ([f64; 4], usize) {
        let (first, others) = seen.split_first().expect("a reference ray sees a volume");
        let (mut m, mut pieces) = first.0.medium(&first.1, t, &mut last[0]);
        if !others.is_empty() {
            // Emission adds as colour times extinction; the sum is turned back into a
            // colour (the extinction-weighted mean) for the equations below.
            let mut kc = [m[0] * m[3], m[1] * m[3], m[2] * m[3]];
            for ((volume, ray), last) in others.iter().zip(&mut last[1..]) {
                let (n, piece) = volume.medium(ray, t, last);
                pieces = pieces.wrapping_mul(0x9E37_79B9).wrapping_add(piece);
                m[3] += n[3];
                for k in 0..3 {
                    kc[k] += n[k] * n[3];
                }
            }
            for k in 0..3 {
                m[k] = if m[3] > 0.0 { kc[k] / m[3] } else { 0.0 };
            }
        }
        let w = m[3] * (-y[0]).exp();
        ([m[3], m[0] * w, m[1] * w, m[2] * w], pieces)
    };
    let (mut t, mut y) = (t0, [0.0; 4]);
    let span = t1 - t0;
    // Bounds that keep every ray finite whatever the mesh: at most MAX_STEPS steps of
    // `max_step` (a hostile mesh's typical cell may be many orders below its extent),
    // and no step below what moves `t` at all (far from the origin, span * 1e-12 may).
    let max_step = max_step.max(span / MAX_STEPS);
    let min_step = (span * 1e-12).max(4.0 * f64::EPSILON * t0.abs().max(t1.abs()));
    // A step whose stages lie in more than one piece of the medium crosses a jump (a face
    // between cells of a cell field, or the volume's outside): the error estimate sees a
    // jump only through the stages, and where the pieces before and after it have equal
    // values a sliver between two stages would go unseen. Such a step is halved until it
    // is this short; a step inside one piece (convex cells) holds no other.
    let jump_step = (span * 1e-9).max(min_step);
    let mut h = (span / 64.0).min(max_step);
    // A smooth medium takes about span / max_step steps, and a few rejected ones at
    // each cell face. A medium the step control cannot follow (the fuzz target found
    // one: point location flickering along a ray through a damaged cell) would shrink
    // the steps to min_step and crawl for hours; such a ray is given up, and counted
    // as failed, after 16 times the steps it should take.
    let attempts = (16.0 * ((span / max_step).ceil() + 64.0)).min(1e9) as usize;
    for _ in 0..attempts {
        if t >= t1 {
            break;
        }
        h = h.min(t1 - t);
        let mut k = [[0.0; 4]; 7];
        let mut pieces = [0; 7];
        for i in 0..7 {
            let mut yi = y;
            for (j, kj) in k.iter().enumerate().take(i) {
                for (q, yq) in yi.iter_mut().enumerate() {
                    *yq += h * A[i][j] * kj[q];
                }
            }
            (k[i], pieces[i]) = f(t + C[i] * h, &yi);
        }
        let mut y5 = y;
        let mut err: f64 = 0.0;
        for q in 0..4 {
            let (mut s5, mut s4) = (0.0, 0.0);
            for i in 0..7 {
                s5 += B5[i] * k[i][q];
                s4 += B4[i] * k[i][q];
            }
            y5[q] += h * s5;
            err = err.max((h * (s5 - s4)).abs());
        }
        let across_jump = pieces.iter().any(|&p| p != pieces[0]);
        if across_jump && h > jump_step {
            h = (0.5 * h).max(jump_step);
            continue;
        }
        if err <= tolerance || h <= min_step {
            t += h;
            y = y5;
            if (-y[0]).exp() < 1e-12 {
                break;
            }
        }
        // The usual step-size controller, kept within a factor of 5 either way.
        let factor = if err > 0.0 {
            0.9 * (tolerance / err).powf(0.2)
        } else {
            5.0
        };
        h = (h * factor.clamp(0.2, 5.0)).clamp(min_step, max_step.max(min_step));
    }
    (t >= t1 || (-y[0]).exp() < 1e-12).then_some([y[1], y[2], y[3], -(-y[0]).exp_m1()])
}

/// A reference render over the camera's region, tile by tile: each volume's
/// point-location grid built, then every ray integrated on its own through every volume
/// its bounding boxes meet (the ray's stretches inside boxes that overlap integrated
/// together, the disjoint stretches composited front to back). Colour only: no depth or
/// cell counts.
pub fn render(scenes: &[Scene<'_>]) -> Rendered {
    let grids: Vec<CellGrid> = scenes.iter().map(|s| CellGrid::build(s.mesh)).collect();
    let references: Vec<Reference<'_>> = scenes
        .iter()
        .zip(&grids)
        .map(|(s, grid)| Reference {
            mesh: s.mesh,
            grid,
            tf: s.tf,
        })
        .collect();
    // Tolerance per step on optical depth and colour; steps at most 1/32 of the typical
    // cell, so that the thin cells of graded grids (boundary layers) are not stepped over:
    // at 1/4 the reference missed colour in some pixels of the Combustion Chamber.
    let max_steps: Vec<f64> = references
        .iter()
        .map(|r| r.mesh.typical_cell_size() / 32.0)
        .collect();
    let first = &scenes[0];
    let tiles = render_tiles(
        &region_tiles(first.camera),
        first.stop,
        first.progress,
        || (),
        |_, tile, out| {
            for (i, (row, col)) in tile.pixels().enumerate() {
                if first.sees_nothing(row, col) {
                    continue;
                }
                let mut rays: Vec<Ray> = scenes.iter().map(|s| s.region_ray(row, col)).collect();
                // The nearest cut face ends every volume's ray; it is composited behind.
                let face = references
                    .iter()
                    .zip(&rays)
                    .filter_map(|(r, ray)| r.cut_face(ray))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                if let Some((t, _)) = face {
                    for ray in &mut rays {
                        ray.t_max = ray.t_max.min(t);
                    }
                }
                // The volumes whose boxes the ray meets, by where it enters them.
                let mut extents: Vec<(f64, f64, usize)> = references
                    .iter()
                    .zip(&rays)
                    .enumerate()
                    .filter_map(|(v, (r, ray))| r.extent(ray).map(|(t0, t1)| (t0, t1, v)))
                    .collect();
                extents.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut color: Option<[f64; 4]> = None;
                let mut k = 0;
                while k < extents.len() {
                    // A stretch where boxes overlap: integrated through all of them together.
                    let (t0, mut t1) = (extents[k].0, extents[k].1);
                    let mut group = k + 1;
                    while group < extents.len() && extents[group].0 < t1 {
                        t1 = t1.max(extents[group].1);
                        group += 1;
                    }
                    let seen: Vec<(&Reference<'_>, Ray)> = extents[k..group]
                        .iter()
                        .map(|&(_, _, v)| (&references[v], rays[v]))
                        .collect();
                    let max_step = extents[k..group]
                        .iter()
                        .map(|&(_, _, v)| max_steps[v] / rays[v].dir_len2.sqrt())
                        .fold(f64::INFINITY, f64::min);
                    k = group;
                    let Some(c) = trace(&seen, t0, t1, 1e-10, max_step) else {
                        out.failed[i] = true;
                        break;
                    };
                    color = Some(match color {
                        None => c,
                        Some(front) => {
                            let t = 1.0 - front[3];
                            [
                                front[0] + t * c[0],
                                front[1] + t * c[1],
                                front[2] + t * c[2],
                                front[3] + t * c[3],
                            ]
                        }
                    });
                }
                if let Some((_, (rgb, _))) = face.filter(|_| !out.failed[i]) {
                    let front = color.unwrap_or([0.0; 4]);
                    let t = 1.0 - front[3];
                    color = Some([
                        front[0] + t * rgb[0],
                        front[1] + t * rgb[1],
                        front[2] + t * rgb[2],
                        1.0,
                    ]);
                }
                if let Some(c) = color {
                    out.rgba[i] = c.map(|x| x as f32);
                }
            }
        },
    );
    let volumes = grids
        .iter()
        .map(|g| VolumeRendered {
            bytes: vec![("cell_grid", g.bytes())],
            faces_created: None,
        })
        .collect();
    Rendered { tiles, volumes }
}
