//! The points of the grids VTK describes by their axes: rectilinear grids (one
//! coordinate list per axis) and images (origin, spacing, direction).

use super::pieces::extent_dims;

/// Points of a lattice of `dims` points, i fastest, from their (i, j, k).
fn lattice_points(dims: [usize; 3], point: impl Fn(usize, usize, usize) -> [f64; 3]) -> Vec<f64> {
    let mut points = Vec::with_capacity(3 * dims.iter().product::<usize>());
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                points.extend(point(i, j, k));
            }
        }
    }
    points
}

/// The points of an image (ImageData, legacy STRUCTURED_POINTS) over `extent`:
/// origin + direction * (spacing * index), where VTK places them.
pub fn image_points(
    extent: [i64; 6],
    origin: [f64; 3],
    spacing: [f64; 3],
    direction: [f64; 9],
) -> Result<Vec<f64>, String> {
    let dims = extent_dims(extent)?;
    Ok(lattice_points(dims, |i, j, k| {
        let step = [0, 1, 2].map(|a| ([i, j, k][a] as i64 + extent[2 * a]) as f64 * spacing[a]);
        [0, 1, 2].map(|r| {
            origin[r]
                + direction[3 * r] * step[0]
                + direction[3 * r + 1] * step[1]
                + direction[3 * r + 2] * step[2]
        })
    }))
}

/// The points of a rectilinear grid from its axis coordinates.
pub fn rectilinear_points(x: &[f64], y: &[f64], z: &[f64]) -> Vec<f64> {
    lattice_points([x.len(), y.len(), z.len()], |i, j, k| [x[i], y[j], z[k]])
}
