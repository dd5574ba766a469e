//! One dataset from several pieces (the Pieces of one XML file, or the piece files of a
//! parallel .pvtu/.pvts/.pvtr/.pvti file).

use super::{check_size, Cells, Field, Floats, Indices, VtkData};
use crate::mesh::Whole;

/// The grid culled pieces were kept of: their cells and bounding boxes together (None
/// when read whole).
fn merged_whole(pieces: &[VtkData]) -> Option<Whole> {
    pieces
        .iter()
        .map(|p| p.whole)
        .reduce(|a, b| {
            let (a, b) = (a?, b?);
            Some(Whole {
                cells: a.cells + b.cells,
                bounds: [
                    std::array::from_fn(|k| a.bounds[0][k].min(b.bounds[0][k])),
                    std::array::from_fn(|k| a.bounds[1][k].max(b.bounds[1][k])),
                ],
            })
        })
        .flatten()
}

/// The field names every piece has with the same components, in the first piece's order;
/// a note names the fields some pieces lack.
fn common_fields(
    pieces: &[Vec<Field>],
    kind: &str,
    notes: &mut Vec<String>,
) -> Vec<(String, usize)> {
    let mut common = Vec::new();
    for field in pieces.first().into_iter().flatten() {
        let everywhere = pieces.iter().all(|p| {
            p.iter()
                .any(|f| f.name == field.name && f.components == field.components)
        });
        if everywhere {
            common.push((field.name.clone(), field.components));
        } else {
            notes.push(format!("{kind} field {:?} is missing from some pieces (or has other components there); skipped", field.name));
        }
    }
    common
}

fn take(fields: &mut Vec<Field>, name: &str) -> Field {
    let at = fields
        .iter()
        .position(|f| f.name == name)
        .expect("common_fields found it in every piece");
    fields.swap_remove(at)
}

/// Unstructured pieces as one grid: points one after the other, each piece's cells
/// shifted to its points.
pub fn merge_unstructured(mut pieces: Vec<VtkData>) -> VtkData {
    if pieces.len() == 1 {
        return pieces.pop().expect("one piece");
    }
    let mut notes: Vec<String> = pieces
        .iter_mut()
        .flat_map(|p| std::mem::take(&mut p.notes))
        .collect();
    notes.dedup();
    let point_names = common_fields(
        &pieces
            .iter()
            .map(|p| p.point_data.iter().map(copy_header).collect())
            .collect::<Vec<_>>(),
        "point",
        &mut notes,
    );
    let cell_names = common_fields(
        &pieces
            .iter()
            .map(|p| p.cell_data.iter().map(copy_header).collect())
            .collect::<Vec<_>>(),
        "cell",
        &mut notes,
    );
    let whole = merged_whole(&pieces);
    let whole_types: Vec<u8> = pieces
        .iter_mut()
        .flat_map(|p| std::mem::take(&mut p.whole_types))
        .collect();
    let (mut points, mut connectivity, mut offsets, mut types) =
        (Vec::new(), Vec::new(), vec![0i64], Vec::new());
    let (mut point_values, mut cell_values): (Vec<Vec<Floats>>, Vec<Vec<Floats>>) = (
        point_names.iter().map(|_| Vec::new()).collect(),
        cell_names.iter().map(|_| Vec::new()).collect(),
    );
    let (mut point_base, mut conn_base) = (0i64, 0i64);
    for mut piece in pieces {
        let n_points = piece.n_points() as i64;
        if let Cells::Unstructured {
            connectivity: c,
            offsets: o,
            types: t,
        } = piece.cells
        {
            offsets.extend(o[1..].iter().map(|&v| v + conn_base));
            conn_base += c.len() as i64;
            connectivity.push((c, point_base));
            types.extend_from_slice(&t);
        }
        point_base += n_points;
        points.push(piece.points);
        for (values, (name, _)) in point_values.iter_mut().zip(&point_names) {
            values.push(take(&mut piece.point_data, name).values);
        }
        for (values, (name, _)) in cell_values.iter_mut().zip(&cell_names) {
            values.push(take(&mut piece.cell_data, name).values);
        }
    }
    let joined = |names: Vec<(String, usize)>, values: Vec<Vec<Floats>>| -> Vec<Field> {
        names
            .into_iter()
            .zip(values)
            .map(|((name, components), values)| Field {
                name,
                components,
                values: Floats::concat(values),
            })
            .collect()
    };
    VtkData {
        points: Floats::concat(points),
        cells: Cells::Unstructured {
            connectivity: Indices::concat(connectivity),
            offsets,
            types,
        },
        point_data: joined(point_names, point_values),
        cell_data: joined(cell_names, cell_values),
        notes,
        whole,
        whole_types,
    }
}

/// A field's name and components, for `common_fields`.
fn copy_header(f: &Field) -> Field {
    Field {
        name: f.name.clone(),
        components: f.components,
        values: Floats::F64(Vec::new()),
    }
}

/// A piece of a structured grid: its extent (i0, i1, j0, j1, k0, k1) in the whole grid's
/// index space and its data (points and fields in the piece's own i-fastest order).
pub struct StructuredPiece {
    pub extent: [i64; 6],
    pub data: VtkData,
}

/// The point dims of an extent.
pub fn extent_dims(extent: [i64; 6]) -> Result<[usize; 3], String> {
    let dim = |a: usize| {
        let n = extent[2 * a + 1]
            .checked_sub(extent[2 * a])
            .and_then(|d| d.checked_add(1));
        n.and_then(|n| usize::try_from(n).ok())
            .filter(|&n| n > 0 && n < 1 << 31)
    };
    let (Some(i), Some(j), Some(k)) = (dim(0), dim(1), dim(2)) else {
        return Err(format!(
            "extent {extent:?} is not a grid (each upper bound must be >= its lower bound)"
        ));
    };
    check_size(
        i * j * k,
        3 * std::mem::size_of::<f64>(),
        &format!("the points of extent {extent:?}"),
    )?;
    Ok([i, j, k])
}

/// Structured pieces as one grid over `whole` (its extent): each piece's points and
/// fields copied to their place. Pieces share their boundary layer of points; every point
/// of the whole extent must come from some piece.
pub fn assemble_structured(
    whole: [i64; 6],
    mut pieces: Vec<StructuredPiece>,
) -> Result<VtkData, String> {
    let dims = extent_dims(whole)?;
    if pieces.len() == 1 && pieces[0].extent == whole {
        let mut data = pieces.pop().expect("one piece").data;
        data.cells = Cells::Structured { dims };
        return Ok(data);
    }
    let cell_dims = dims.map(|d| d.saturating_sub(1));
    let mut notes: Vec<String> = pieces
        .iter_mut()
        .flat_map(|p| std::mem::take(&mut p.data.notes))
        .collect();
    notes.dedup();
    let point_names = common_fields(
        &pieces
            .iter()
            .map(|p| p.data.point_data.iter().map(copy_header).collect())
            .collect::<Vec<_>>(),
        "point",
        &mut notes,
    );
    let cell_names = common_fields(
        &pieces
            .iter()
            .map(|p| p.data.cell_data.iter().map(copy_header).collect())
            .collect::<Vec<_>>(),
        "cell",
        &mut notes,
    );
    // What every piece holds as f32 is assembled in f64 and given back as f32 (exactly).
    fn all_f32<'a>(mut values: impl Iterator<Item = &'a Floats>) -> bool {
        values.all(|v| matches!(v, Floats::F32(_)))
    }
    let points_f32 = all_f32(pieces.iter().map(|p| &p.data.points));
    let field_f32 = |fields: fn(&VtkData) -> &Vec<Field>, name: &str| {
        all_f32(
            pieces
                .iter()
                .flat_map(|p| fields(&p.data).iter().filter(|f| f.name == name))
                .map(|f| &f.values),
        )
    };
    let point_f32: Vec<bool> = point_names
        .iter()
        .map(|(n, _)| field_f32(|d| &d.point_data, n))
        .collect();
    let cell_f32: Vec<bool> = cell_names
        .iter()
        .map(|(n, _)| field_f32(|d| &d.cell_data, n))
        .collect();
    let n_points = dims.iter().product::<usize>();
    let n_cells = cell_dims.iter().product::<usize>();
    let mut points = vec![f64::NAN; 3 * n_points];
    let mut covered = vec![false; n_points];
    let mut point_data: Vec<Field> = point_names
        .iter()
        .map(|(n, c)| Field {
            name: n.clone(),
            components: *c,
            values: Floats::F64(vec![f64::NAN; c * n_points]),
        })
        .collect();
    let mut cell_data: Vec<Field> = cell_names
        .iter()
        .map(|(n, c)| Field {
            name: n.clone(),
            components: *c,
            values: Floats::F64(vec![f64::NAN; c * n_cells]),
        })
        .collect();
    for mut piece in pieces {
        let e = piece.extent;
        if (0..3).any(|a| e[2 * a] < whole[2 * a] || e[2 * a + 1] > whole[2 * a + 1]) {
            return Err(format!(
                "piece extent {e:?} is outside the whole extent {whole:?}"
            ));
        }
        let piece_dims = extent_dims(e)?;
        let origin = [0, 1, 2].map(|a| (e[2 * a] - whole[2 * a]) as usize);
        // Local item (i, j, k) of a grid of `local` dims -> index in a grid of `global` dims.
        let place = |local: [usize; 3], global: [usize; 3], index: usize| {
            let (i, j, k) = (
                index % local[0],
                index / local[0] % local[1],
                index / (local[0] * local[1]),
            );
            origin[0] + i + global[0] * (origin[1] + j + global[1] * (origin[2] + k))
        };
        // A piece's items (`c` values each, in the order of its `local` dims) copied to
        // their place in the whole grid's `global` dims: the points, then each field.
        let copy = |target: &mut [f64],
                    values: &[f64],
                    c: usize,
                    local: [usize; 3],
                    global: [usize; 3]| {
            for q in 0..values.len() / c {
                let g = place(local, global, q);
                target[c * g..c * g + c].copy_from_slice(&values[c * q..c * q + c]);
            }
        };
        copy(
            &mut points,
            &piece.data.points.to_f64(),
            3,
            piece_dims,
            dims,
        );
        for p in 0..piece.data.n_points() {
            covered[place(piece_dims, dims, p)] = true;
        }
        let piece_cells = piece_dims.map(|d| d.saturating_sub(1));
        for (fields, from, local, global) in [
            (
                &mut point_data,
                &mut piece.data.point_data,
                piece_dims,
                dims,
            ),
            (
                &mut cell_data,
                &mut piece.data.cell_data,
                piece_cells,
                cell_dims,
            ),
        ] {
            for field in fields.iter_mut() {
                let Floats::F64(target) = &mut field.values else {
                    unreachable!("made f64 above")
                };
                copy(
                    target,
                    &take(from, &field.name).values.to_f64(),
                    field.components,
                    local,
                    global,
                );
            }
        }
    }
    if let Some(missing) = covered.iter().position(|&c| !c) {
        let (i, j, k) = (
            missing % dims[0],
            missing / dims[0] % dims[1],
            missing / (dims[0] * dims[1]),
        );
        return Err(format!("the pieces do not cover the whole extent {whole:?}: no piece has point ({i}, {j}, {k})"));
    }
    let narrowed = |values: Floats, f32: bool| match values {
        Floats::F64(v) if f32 => Floats::F32(v.into_iter().map(|x| x as f32).collect()),
        other => other,
    };
    let narrowed_fields = |fields: Vec<Field>, f32: Vec<bool>| -> Vec<Field> {
        fields
            .into_iter()
            .zip(f32)
            .map(|(f, f32)| Field {
                values: narrowed(f.values, f32),
                ..f
            })
            .collect()
    };
    Ok(VtkData {
        points: narrowed(Floats::F64(points), points_f32),
        cells: Cells::Structured { dims },
        point_data: narrowed_fields(point_data, point_f32),
        cell_data: narrowed_fields(cell_data, cell_f32),
        notes,
        whole: None,
        whole_types: Vec::new(),
    })
}
