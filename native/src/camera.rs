//! Cameras in Blender's convention: the camera looks down its local -Z with +Y up.
//!
//! Pixel (row r, column c) samples the centre of its cell of the frame rectangle, row 0 at
//! the top. Rays are generated in camera space with a unit direction and mapped into mesh
//! space by `cam_to_world`, so the ray parameter measures camera-space length: a caller
//! that passes the camera in an object's local space keeps world units under the object's
//! scale.

use crate::error::{InputError, Result};
use crate::geometry::{add, dot, l1, scale, sub, Vec3};
use crate::ray::{Ray, PLANE_TOLERANCE};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Projection {
    Perspective,
    Orthographic,
}

#[derive(Clone, Copy, Debug)]
pub struct Camera {
    /// Rows of the 3x3 linear part and the translation of cam_to_world.
    linear: [[f64; 3]; 3],
    translation: Vec3,
    /// Inverse of `linear`, to project mesh points for binning.
    inverse: [[f64; 3]; 3],
    pub projection: Projection,
    pub width: u32,
    pub height: u32,
    /// (left, right, bottom, top) of the view rectangle.
    pub frame: [f64; 4],
    /// Pixel sub-window (x0, y0, x1, y1), half-open, y counted from the top row.
    pub region: [u32; 4],
    /// Camera-space depth range rendered (Blender's clip start and end).
    pub clip: (f64, f64),
    /// Largest distance from the camera to a mesh point (set by `for_mesh`): the scale of
    /// the rounding error of edge values.
    scene_radius: f64,
}

/// What per-edge face parameters depend on: two renders with equal frames can share them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewFrame {
    pub projection: Projection,
    /// Camera position in mesh space.
    pub eye: Vec3,
    /// View direction in mesh space (used by orthographic cameras).
    pub axis: Vec3,
}

fn invert3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    if !(det.abs() > 1e-300) || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    Some([
        [
            (m[1][1] * m[2][2] - m[1][2] * m[2][1]) * inv,
            (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * inv,
            (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * inv,
        ],
        [
            (m[1][2] * m[2][0] - m[1][0] * m[2][2]) * inv,
            (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * inv,
            (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * inv,
        ],
        [
            (m[1][0] * m[2][1] - m[1][1] * m[2][0]) * inv,
            (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * inv,
            (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * inv,
        ],
    ])
}

/// `v` moved by a rounding onto the grid of doubles around `base`, so that `base + v` is
/// exact: `(base + v) - base`, rounded twice, which is exactly the rounded sum's
/// difference from `base` in every coordinate where `|base| >= |v|` (Dekker's Fast2Sum).
/// An orthographic ray's origin is the camera's plus such an offset: the line its edge
/// values are made for (the camera's point and the offset apart, `ray_triangle::edge_params`)
/// is then the line through the rounded origin, which the exact predicate decides with.
fn on_grid_of(base: Vec3, v: Vec3) -> Vec3 {
    sub(add(base, v), base)
}

/// A power of two `S >= 1` with `S |dir|_1` at least about `|origin|_1`: the ray's second
/// point for the exact predicate is `origin + S dir`, rounded (`Ray::through`). Rounded,
/// `origin + dir` is off the line by `u |origin|` in each coordinate (u = 2^-53): for a
/// mesh placed in a map's coordinates (5,000 km north) and a unit direction, a direction
/// 5e-10 off, whose edge values differ from the filter's by far more than its bound. Far
/// out, the rounding is under `u |origin + S dir|`, a direction off by under `3u |dir|_1`
/// (L1) however far the mesh is from the origin, which the filter's bound covers
/// (`ray_triangle::exact_sign`); a power of two keeps `S dir` exact.
fn far_scale(origin: Vec3, dir: Vec3) -> f64 {
    let ratio = l1(origin) / l1(dir);
    if ratio > 1.0 {
        2f64.powi(ratio.log2().ceil().min(1000.0) as i32)
    } else {
        1.0
    }
}

fn mul(m: &[[f64; 3]; 3], v: Vec3) -> Vec3 {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

impl Camera {
    pub fn new(
        cam_to_world: [[f64; 4]; 4],
        projection: Projection,
        width: u32,
        height: u32,
        frame: [f64; 4],
        region: Option<[u32; 4]>,
        clip: Option<(f64, f64)>,
    ) -> Result<Camera> {
        if cam_to_world.iter().flatten().any(|x| !x.is_finite()) {
            return Err(InputError::new(
                "cam_to_world has a value that is not finite",
            ));
        }
        if cam_to_world[3] != [0.0, 0.0, 0.0, 1.0] {
            return Err(InputError::new(
                "cam_to_world must be an affine 4x4 matrix (last row 0 0 0 1)",
            ));
        }
        let linear = [
            [cam_to_world[0][0], cam_to_world[0][1], cam_to_world[0][2]],
            [cam_to_world[1][0], cam_to_world[1][1], cam_to_world[1][2]],
            [cam_to_world[2][0], cam_to_world[2][1], cam_to_world[2][2]],
        ];
        let inverse = invert3(linear).ok_or_else(|| {
            InputError::new("cam_to_world is singular (a camera axis has zero length)")
        })?;
        if width == 0 || height == 0 {
            return Err(InputError::new(format!(
                "the image must have at least one pixel, got {width}x{height}"
            )));
        }
        if width > 65536 || height > 65536 {
            return Err(InputError::new(format!(
                "image size {width}x{height} exceeds 65536 pixels on a side"
            )));
        }
        let [l, r, b, t] = frame;
        if !frame.iter().all(|x| x.is_finite()) || !(r > l) || !(t > b) {
            return Err(InputError::new(format!(
                "frame must be finite with left < right and bottom < top, got {frame:?}"
            )));
        }
        let region = region.unwrap_or([0, 0, width, height]);
        let [x0, y0, x1, y1] = region;
        if !(x0 < x1 && y0 < y1 && x1 <= width && y1 <= height) {
            return Err(InputError::new(format!(
                "region {region:?} must be a non-empty window inside the {width}x{height} image"
            )));
        }
        let clip = clip.unwrap_or((0.0, f64::INFINITY));
        if !(clip.0 >= 0.0 && clip.1 > clip.0) || clip.0.is_infinite() {
            return Err(InputError::new(format!(
                "clip must be (start, end) with 0 <= start < end, got {clip:?}"
            )));
        }
        Ok(Camera {
            linear,
            translation: [cam_to_world[0][3], cam_to_world[1][3], cam_to_world[2][3]],
            inverse,
            projection,
            width,
            height,
            frame,
            region,
            clip,
            scene_radius: f64::INFINITY,
        })
    }

    /// This camera seen from the space of a volume placed in the world by the affine
    /// `mesh_to_world`: the same pixels, their rays mapped into the mesh's space. The ray
    /// parameter still measures camera-space (world) length, so a volume scaled by its
    /// transform keeps its density per world unit and the rays of every volume agree on
    /// where a parameter is.
    pub fn in_mesh_space(&self, mesh_to_world: [[f64; 4]; 4]) -> Result<Camera> {
        if mesh_to_world.iter().flatten().any(|x| !x.is_finite()) {
            return Err(InputError::new(
                "mesh_to_world has a value that is not finite",
            ));
        }
        if mesh_to_world[3] != [0.0, 0.0, 0.0, 1.0] {
            return Err(InputError::new(
                "mesh_to_world must be an affine 4x4 matrix (last row 0 0 0 1)",
            ));
        }
        let linear = [0, 1, 2].map(|r| {
            [
                mesh_to_world[r][0],
                mesh_to_world[r][1],
                mesh_to_world[r][2],
            ]
        });
        let to_mesh = invert3(linear)
            .ok_or_else(|| InputError::new("mesh_to_world is singular (it flattens the volume)"))?;
        let offset = [
            mesh_to_world[0][3],
            mesh_to_world[1][3],
            mesh_to_world[2][3],
        ];
        // cam_to_mesh = mesh_to_world^-1 cam_to_world, column by column.
        let columns = [0, 1, 2].map(|c| {
            mul(
                &to_mesh,
                [self.linear[0][c], self.linear[1][c], self.linear[2][c]],
            )
        });
        let translation = mul(&to_mesh, sub(self.translation, offset));
        let mut cam_to_mesh = [[0.0, 0.0, 0.0, 1.0]; 4];
        for r in 0..3 {
            cam_to_mesh[r] = [columns[0][r], columns[1][r], columns[2][r], translation[r]];
        }
        Camera::new(
            cam_to_mesh,
            self.projection,
            self.width,
            self.height,
            self.frame,
            Some(self.region),
            Some(self.clip),
        )
        .map_err(|e| InputError::new(format!("the camera in the volume's space: {}", e.0)))
    }

    /// This camera's view through one sample of a pixel (`sampling`): every pixel's ray
    /// moved `offset` pixels (columns to the right, rows down) and, through a thin lens
    /// `(point, focus)`, started at `point` (camera-space x, y on the lens, the camera's
    /// plane z = 0) and aimed at where the pinhole ray meets the plane of focus, depth
    /// `focus` (Cycles' thin lens). From the lens point p every such ray aims at
    /// (x focus, y focus, -focus) for the pinhole's frame point (x, y), along
    /// (x - p/focus, y - p/focus, -1): a pinhole camera at p whose frame is moved by
    /// -p/focus, so every method renders it as it renders any camera. Depths stay along
    /// the camera's -Z from its plane (the Z pass), which the lens lies in.
    pub fn sample_view(
        &self,
        offset: (f64, f64),
        lens: Option<((f64, f64), f64)>,
    ) -> Result<Camera> {
        let [l, r, b, t] = self.frame;
        let (mut dx, mut dy) = (
            offset.0 * (r - l) / self.width as f64,
            -offset.1 * (t - b) / self.height as f64,
        );
        let mut translation = self.translation;
        if let Some(((px, py), focus)) = lens {
            if self.projection == Projection::Orthographic {
                return Err(InputError::new(
                    "depth of field (lens) needs a perspective camera",
                ));
            }
            if !(focus > 0.0 && focus.is_finite() && px.is_finite() && py.is_finite()) {
                return Err(InputError::new(format!(
                    "the lens needs a focus distance > 0 and a finite point, got {focus} and ({px}, {py})"
                )));
            }
            dx -= px / focus;
            dy -= py / focus;
            translation = add(translation, self.mesh_dir([px, py, 0.0]));
        }
        let mut cam_to_world = [[0.0, 0.0, 0.0, 1.0]; 4];
        for k in 0..3 {
            cam_to_world[k] = [
                self.linear[k][0],
                self.linear[k][1],
                self.linear[k][2],
                translation[k],
            ];
        }
        Camera::new(
            cam_to_world,
            self.projection,
            self.width,
            self.height,
            [l + dx, r + dx, b + dy, t + dy],
            Some(self.region),
            Some(self.clip),
        )
    }

    pub fn region_size(&self) -> (usize, usize) {
        (
            (self.region[2] - self.region[0]) as usize,
            (self.region[3] - self.region[1]) as usize,
        )
    }

    fn mesh_dir(&self, v: Vec3) -> Vec3 {
        mul(&self.linear, v)
    }

    pub fn view_frame(&self) -> ViewFrame {
        ViewFrame {
            projection: self.projection,
            eye: self.translation,
            axis: self.mesh_dir([0.0, 0.0, -1.0]),
        }
    }

    /// Camera-space position of a pixel centre on the view rectangle.
    fn frame_point(&self, row: u32, col: u32) -> (f64, f64) {
        let [l, r, b, t] = self.frame;
        let x = l + (col as f64 + 0.5) * (r - l) / self.width as f64;
        let y = t - (row as f64 + 0.5) * (t - b) / self.height as f64;
        (x, y)
    }

    /// The ray through the centre of pixel (row, col) of the full image.
    pub fn ray(&self, row: u32, col: u32) -> Ray {
        let (x, y) = self.frame_point(row, col);
        match self.projection {
            Projection::Perspective => {
                let len = (x * x + y * y + 1.0).sqrt();
                let dir = self.mesh_dir([x / len, y / len, -1.0 / len]);
                self.clipped(Ray {
                    origin: self.translation,
                    dir,
                    param: dir,
                    dir_len2: dot(dir, dir),
                    depth_per_t: 1.0 / len,
                    t_min: 0.0,
                    t_max: 0.0,
                    through: [0.0; 3],
                    through_scale: 1.0,
                    reach: 0.0,
                    sign_bound: 0.0,
                    cut_face: None,
                })
            }
            Projection::Orthographic => {
                let offset = on_grid_of(self.translation, self.mesh_dir([x, y, 0.0]));
                let dir = self.mesh_dir([0.0, 0.0, -1.0]);
                self.clipped(Ray {
                    origin: add(self.translation, offset),
                    dir,
                    param: offset,
                    dir_len2: dot(dir, dir),
                    depth_per_t: 1.0,
                    t_min: 0.0,
                    t_max: 0.0,
                    through: [0.0; 3],
                    through_scale: 1.0,
                    reach: 0.0,
                    sign_bound: 0.0,
                    cut_face: None,
                })
            }
        }
    }

    /// The ray through the centre of pixel (row, col) of the region.
    pub fn region_ray(&self, row: usize, col: usize) -> Ray {
        self.ray(self.region[1] + row as u32, self.region[0] + col as u32)
    }

    /// Camera-space depth of a mesh point along the view axis (positive in front).
    pub fn depth(&self, p: Vec3) -> f64 {
        -mul(&self.inverse, sub(p, self.translation))[2]
    }

    /// This camera for rendering `points`: it knows how far they are, to bound rounding.
    pub fn for_points(&self, points: &[Vec3]) -> Camera {
        let radius = points
            .iter()
            .map(|&p| l1(sub(p, self.translation)))
            .fold(0.0, f64::max);
        Camera {
            scene_radius: radius,
            ..*self
        }
    }

    fn clipped(&self, ray: Ray) -> Ray {
        // Edge values are products of a direction, a vertex offset from the camera and an
        // edge (plus, for an orthographic ray, its origin's offset): a few ulps of
        // |dir| reach^2 bound their rounding error, whatever the edge.
        let offset = l1(sub(ray.origin, self.translation));
        let reach = self.scene_radius + offset;
        let through_scale = far_scale(ray.origin, ray.dir);
        Ray {
            t_min: self.clip.0 / ray.depth_per_t,
            t_max: self.clip.1 / ray.depth_per_t,
            through: add(ray.origin, scale(ray.dir, through_scale)),
            through_scale,
            reach,
            sign_bound: PLANE_TOLERANCE * l1(ray.dir) * reach * reach,
            ..ray
        }
    }

    /// Continuous pixel coordinates (column, row; pixel centres at integers) of a mesh
    /// point, or None when it is not in front of a perspective camera.
    pub fn project(&self, p: Vec3) -> Option<(f64, f64)> {
        self.project_camera_point(self.to_camera(p))
    }

    /// A mesh point in camera space (the camera looks down -Z).
    pub fn to_camera(&self, p: Vec3) -> Vec3 {
        mul(&self.inverse, sub(p, self.translation))
    }

    /// Continuous pixel coordinates of a camera-space point, as `project`.
    pub fn project_camera_point(&self, q: Vec3) -> Option<(f64, f64)> {
        let (x, y) = match self.projection {
            Projection::Perspective => {
                if !(q[2] < 0.0) {
                    return None;
                }
                (q[0] / -q[2], q[1] / -q[2])
            }
            Projection::Orthographic => (q[0], q[1]),
        };
        let [l, r, b, t] = self.frame;
        let col = (x - l) / (r - l) * self.width as f64 - 0.5;
        let row = (t - y) / (t - b) * self.height as f64 - 0.5;
        Some((col, row))
    }

    /// The pixels (region coordinates, inclusive column and row ranges) whose centres the
    /// projection of a triangle may cover; None when it is behind the camera or outside
    /// the region. Conservative: the exact ray/triangle test decides for each pixel.
    pub fn pixel_bounds(&self, corners: [Vec3; 3]) -> Option<((u32, u32), (u32, u32))> {
        let (w, h) = self.region_size();
        let [x0, y0, _, _] = self.region;
        let projected = corners.map(|p| self.project(p));
        if projected.iter().all(Option::is_none) {
            return None;
        } else if projected.iter().any(Option::is_none) {
            // Straddles the camera plane: every pixel is a candidate.
            return self.region_pixels(
                (x0 as f64, x0 as f64 + w as f64 - 1.0),
                (y0 as f64, y0 as f64 + h as f64 - 1.0),
            );
        }
        let (mut cols, mut rows) = (
            (f64::INFINITY, f64::NEG_INFINITY),
            (f64::INFINITY, f64::NEG_INFINITY),
        );
        for (col, row) in projected.into_iter().flatten() {
            cols = (cols.0.min(col), cols.1.max(col));
            rows = (rows.0.min(row), rows.1.max(row));
        }
        self.region_pixels(cols, rows)
    }

    /// The region's pixels (region coordinates, inclusive ranges) whose centres lie in the
    /// rectangle of continuous image pixel coordinates `cols` x `rows`, with a small
    /// margin; None when there is none.
    pub fn region_pixels(
        &self,
        cols: (f64, f64),
        rows: (f64, f64),
    ) -> Option<((u32, u32), (u32, u32))> {
        let (w, h) = self.region_size();
        let [x0, y0, _, _] = self.region;
        // A small margin in pixels: projection and ray generation round differently.
        const MARGIN: f64 = 0.01;
        let clamp = |lo: f64, hi: f64, n: usize| -> Option<(u32, u32)> {
            let lo = (lo - MARGIN).ceil().max(0.0);
            let hi = (hi + MARGIN).floor().min(n as f64 - 1.0);
            (lo <= hi).then_some((lo as u32, hi as u32))
        };
        Some((
            clamp(cols.0 - x0 as f64, cols.1 - x0 as f64, w)?,
            clamp(rows.0 - y0 as f64, rows.1 - y0 as f64, h)?,
        ))
    }
}
