//! VTK's legacy format (`# vtk DataFile Version x.y`), ASCII and BINARY (big-endian), as
//! vtkDataReader reads it: after the title line the file is words separated by any
//! whitespace (blank lines included), keywords in any case; binary values start on the
//! line after their keyword line. Datasets: UNSTRUCTURED_GRID (cells in the classic
//! `CELLS n size` form or the OFFSETS/CONNECTIVITY form of version 5), STRUCTURED_GRID,
//! RECTILINEAR_GRID, STRUCTURED_POINTS; attributes SCALARS, VECTORS, NORMALS, TENSORS,
//! TEXTURE_COORDINATES, FIELD arrays and the rest, with METADATA blocks skipped.

use super::data_array::{
    check_kind, decode_into_target, parse_word, ByteOrder, ScalarType, Target,
};
use super::lattice::{image_points, rectilinear_points};
use super::{check_field, check_offsets, Cells, Field, Floats, Indices, VtkData};

/// The datasets read here, as DATASET names them.
const DATASETS: [&str; 4] = [
    "UNSTRUCTURED_GRID",
    "STRUCTURED_GRID",
    "RECTILINEAR_GRID",
    "STRUCTURED_POINTS",
];

struct Words<'a> {
    bytes: &'a [u8],
    pos: usize,
    binary: bool,
}

impl<'a> Words<'a> {
    /// The next word, None at the end of the file.
    fn next(&mut self) -> Option<&'a str> {
        while self.pos < self.bytes.len() && self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < self.bytes.len() && !self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        (start < self.pos)
            .then(|| std::str::from_utf8(&self.bytes[start..self.pos]).unwrap_or("\u{fffd}"))
    }

    fn word(&mut self, what: &str) -> Result<&'a str, String> {
        self.next()
            .ok_or_else(|| format!("the file ends where {what} should be (truncated?)"))
    }

    fn number<T: std::str::FromStr>(&mut self, what: &str) -> Result<T, String> {
        let at = self.pos;
        let word = self.word(what)?;
        word.parse()
            .map_err(|_| format!("{what} should be a number, found {word:?} (byte {at})"))
    }

    /// The next word if it is `keyword` (any case); else nothing is consumed.
    fn keyword(&mut self, keyword: &str) -> bool {
        let at = self.pos;
        let found = self.next().is_some_and(|w| w.eq_ignore_ascii_case(keyword));
        if !found {
            self.pos = at;
        }
        found
    }

    /// The rest of the current line (without its newline, which is consumed).
    fn line(&mut self) -> &'a [u8] {
        let rest = &self.bytes[self.pos..];
        let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        self.pos += (end + 1).min(rest.len());
        &rest[..end]
    }

    /// Binary values start on the line after their keyword line.
    fn skip_to_line_start(&mut self) {
        if self.pos > 0 && self.bytes[self.pos - 1] != b'\n' {
            self.line();
        }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        let data = self.bytes.get(self.pos..).and_then(|rest| rest.get(..n));
        let data = data.ok_or_else(|| {
            format!(
                "{what} needs {n} bytes at byte {}, the file has {} more (truncated?)",
                self.pos,
                self.bytes.len() - self.pos
            )
        })?;
        self.pos += n;
        Ok(data)
    }

    /// `count` values of the type word `ty`, as T.
    fn values<T: Target>(&mut self, ty: &str, count: usize, what: &str) -> Result<Vec<T>, String> {
        let at = self.pos;
        let context = |e: String| format!("{what} (at byte {at}): {e}");
        let ty = scalar_type(ty).map_err(context)?;
        check_kind::<T>(ty).map_err(context)?;
        if self.binary {
            self.skip_to_line_start();
            let bytes = self.take(
                count
                    .checked_mul(ty.size())
                    .ok_or_else(|| context(format!("{count} values is too many")))?,
                what,
            )?;
            return decode_into_target(count, ty, ByteOrder::Big, |range, out| {
                out.copy_from_slice(&bytes[range]);
                Ok(())
            })
            .map_err(context);
        }
        let mut values = Vec::with_capacity(count.min(self.bytes.len()));
        for i in 0..count {
            let word = self.next().ok_or_else(|| {
                context(format!(
                    "the file ends after {i} of its {count} values (truncated?)"
                ))
            })?;
            values.push(parse_word(word, ty, i).map_err(context)?);
        }
        Ok(values)
    }

    /// `count` numbers of the type word `ty`, f32 if it is float, else f64 (`Floats`).
    fn floats(&mut self, ty: &str, count: usize, what: &str) -> Result<Floats, String> {
        Ok(match scalar_type(ty) {
            Ok(ScalarType::Float32) => Floats::F32(self.values(ty, count, what)?),
            _ => Floats::F64(self.values(ty, count, what)?),
        })
    }

    /// Steps over `count` values of a type that cannot be a field (bits, strings).
    fn skip_values(&mut self, ty: &str, count: usize, what: &str) -> Result<(), String> {
        match ty.to_ascii_lowercase().as_str() {
            "bit" if self.binary => {
                self.skip_to_line_start();
                self.take(count.div_ceil(8), what)?;
            }
            "string" | "utf8_string" if self.binary => {
                self.skip_to_line_start();
                for _ in 0..count {
                    self.binary_string(what)?;
                }
            }
            // One string a line.
            "string" | "utf8_string" => {
                self.line();
                for i in 0..count {
                    if self.pos >= self.bytes.len() {
                        return Err(format!(
                            "{what}: the file ends after {i} of its {count} strings (truncated?)"
                        ));
                    }
                    self.line();
                }
            }
            "bit" => {
                for i in 0..count {
                    self.next().ok_or_else(|| {
                        format!("{what}: the file ends after {i} of its {count} bits (truncated?)")
                    })?;
                }
            }
            _ => {
                self.values::<f64>(ty, count, what)?;
            }
        }
        Ok(())
    }

    /// One string of a binary string array: its length in 1, 2, 4 or 8 big-endian bytes
    /// (the top two bits of the first say which: 11, 10, 01, 00), then its bytes.
    fn binary_string(&mut self, what: &str) -> Result<(), String> {
        let first = self.take(1, what)?[0];
        let width = [8, 4, 2, 1][(first >> 6) as usize];
        let mut length = u64::from(first & 0x3f);
        for &b in self.take(width - 1, what)? {
            length = length << 8 | u64::from(b);
        }
        self.take(
            usize::try_from(length).map_err(|_| format!("{what}: a string of {length} bytes"))?,
            what,
        )?;
        Ok(())
    }

    /// METADATA (after an array): lines up to an empty one.
    fn skip_metadata(&mut self) {
        self.line();
        while self.pos < self.bytes.len() && !self.line().trim_ascii().is_empty() {}
    }
}

fn scalar_type(word: &str) -> Result<ScalarType, String> {
    ScalarType::from_legacy_name(&word.to_ascii_lowercase())
        .ok_or_else(|| format!("unknown data type {word:?}"))
}

/// Names in legacy files have their spaces and other special characters written as %XX.
fn decode_name(name: &str) -> String {
    let bytes = name.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        match (bytes[i], hex) {
            (b'%', Some(b)) => {
                out.push(b);
                i += 3;
            }
            (b, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Point,
    Cell,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Point => "point",
            Kind::Cell => "cell",
        }
    }
}

#[derive(Default)]
struct Dataset {
    points: Option<Floats>,
    cells: Option<(Vec<i64>, Vec<i64>)>,
    types: Option<Vec<u8>>,
    dims: Option<[usize; 3]>,
    coordinates: [Option<Vec<f64>>; 3],
    origin: Option<[f64; 3]>,
    spacing: Option<[f64; 3]>,
    /// The section POINT_DATA or CELL_DATA opened, with its item count.
    section: Option<(Kind, usize)>,
    point_data: Vec<Field>,
    cell_data: Vec<Field>,
    notes: Vec<String>,
}

impl Dataset {
    fn add_field(&mut self, name: &str, components: usize, values: Floats) {
        let field = Field {
            name: decode_name(name),
            components,
            values,
        };
        match self.section {
            Some((Kind::Point, _)) => self.point_data.push(field),
            _ => self.cell_data.push(field),
        }
    }

    fn section(&self, keyword: &str) -> Result<(Kind, usize), String> {
        self.section
            .ok_or_else(|| format!("{keyword} comes before POINT_DATA or CELL_DATA"))
    }
}

fn triple<T: std::str::FromStr>(words: &mut Words<'_>, what: &str) -> Result<[T; 3], String> {
    Ok([
        words.number(what)?,
        words.number(what)?,
        words.number(what)?,
    ])
}

pub fn read(bytes: &[u8]) -> Result<VtkData, String> {
    let mut words = Words {
        bytes,
        pos: 0,
        binary: false,
    };
    let first = words.line();
    if !first.trim_ascii().starts_with(b"# vtk DataFile") {
        return Err("the first line is not \"# vtk DataFile Version x.y\"".into());
    }
    words.line(); // the title
    let format = words.word("ASCII or BINARY")?;
    words.binary = match format.to_ascii_lowercase().as_str() {
        "ascii" => false,
        "binary" => true,
        _ => {
            return Err(format!(
                "the line after the title should say ASCII or BINARY, found {format:?}"
            ))
        }
    };
    if !words.keyword("DATASET") {
        let found = words.next().unwrap_or("the end of the file");
        return Err(format!("expected DATASET after {format}, found {found:?}"));
    }
    let kind = words.word("the dataset type")?.to_ascii_uppercase();
    if !DATASETS.contains(&kind.as_str()) {
        return Err(match kind.as_str() {
            "POLYDATA" => {
                "a legacy POLYDATA file holds surfaces, lines and points only, no volume cells"
                    .into()
            }
            _ => format!(
                "legacy dataset {kind:?} is not read here (read: {})",
                DATASETS.join(", ")
            ),
        });
    }
    let mut data = Dataset::default();
    while let Some(keyword) = {
        let at = words.pos;
        words.next().map(|w| (w, at))
    } {
        read_section(&mut words, &mut data, keyword.0)
            .map_err(|e| format!("{} (at byte {}): {e}", keyword.0, keyword.1))?;
    }
    finish(&kind, data)
}

/// Reads what follows one keyword.
fn read_section(words: &mut Words<'_>, data: &mut Dataset, keyword: &str) -> Result<(), String> {
    let lower = keyword.to_ascii_lowercase();
    match lower.as_str() {
        "points" => {
            let n: usize = words.number("the point count")?;
            let ty = words.word("the points' data type")?;
            data.points =
                Some(words.floats(ty, n.checked_mul(3).ok_or("too many points")?, "the points")?);
        }
        "cells" => {
            let (a, b): (usize, usize) = (
                words.number("the cell count")?,
                words.number("the cell list size")?,
            );
            data.cells = Some(if words.keyword("OFFSETS") {
                let ty = words.word("the offsets' data type")?;
                let offsets: Vec<i64> = words.values(ty, a, "the cell offsets")?;
                if !words.keyword("CONNECTIVITY") {
                    return Err("OFFSETS is not followed by CONNECTIVITY".into());
                }
                let ty = words.word("the connectivity's data type")?;
                let connectivity = words.values(ty, b, "the connectivity")?;
                check_offsets(&offsets, connectivity.len())?;
                (connectivity, offsets)
            } else {
                split_cell_list(&words.values::<i64>("int", b, "the cell list")?, a)?
            });
        }
        "cell_types" => {
            let n: usize = words.number("the cell type count")?;
            data.types = Some(words.values("int", n, "the cell types")?);
        }
        "dimensions" => data.dims = Some(triple(words, "a dimension")?),
        "origin" => data.origin = Some(triple(words, "an origin coordinate")?),
        "spacing" | "aspect_ratio" => data.spacing = Some(triple(words, "a spacing")?),
        "x_coordinates" | "y_coordinates" | "z_coordinates" => {
            let n: usize = words.number("the coordinate count")?;
            let ty = words.word("the coordinates' data type")?;
            data.coordinates[(lower.as_bytes()[0] - b'x') as usize] =
                Some(words.values(ty, n, keyword)?);
        }
        "point_data" => data.section = Some((Kind::Point, words.number("the point count")?)),
        "cell_data" => data.section = Some((Kind::Cell, words.number("the cell count")?)),
        "scalars" => {
            let (_, n) = data.section(keyword)?;
            let name = words.word("the array name")?;
            let ty = words.word("the data type")?;
            let rest = String::from_utf8_lossy(words.line()).into_owned();
            let components: usize = match rest.trim() {
                "" => 1,
                c => c
                    .parse()
                    .map_err(|_| format!("{c:?} is not a component count"))?,
            };
            if words.keyword("LOOKUP_TABLE") {
                words.word("the lookup table name")?;
            }
            attribute(words, data, name, ty, components, n)?;
        }
        "vectors" | "normals" | "tensors" | "tensors6" | "global_ids" | "pedigree_ids" => {
            let (_, n) = data.section(keyword)?;
            let components = match lower.as_str() {
                "vectors" | "normals" => 3,
                "tensors" => 9,
                "tensors6" => 6,
                _ => 1,
            };
            let name = words.word("the array name")?;
            let ty = words.word("the data type")?;
            attribute(words, data, name, ty, components, n)?;
        }
        "texture_coordinates" => {
            let (_, n) = data.section(keyword)?;
            let name = words.word("the array name")?;
            let components: usize = words.number("the texture dimension")?;
            let ty = words.word("the data type")?;
            attribute(words, data, name, ty, components, n)?;
        }
        "edge_flags" => {
            let (_, n) = data.section(keyword)?;
            let name = words.word("the array name")?;
            let ty = words.word("the data type")?;
            words.skip_values(ty, n, name)?;
        }
        // Colours and lookup tables: 8-bit in binary files, floats in ASCII ones.
        "color_scalars" | "lookup_table" => {
            let count = match lower.as_str() {
                "color_scalars" => data.section(keyword)?.1,
                _ => 4,
            };
            let name = decode_name(words.word("the name")?);
            let per_item: usize = words.number("the value count")?;
            let ty = if words.binary {
                "unsigned_char"
            } else {
                "float"
            };
            words.skip_values(
                ty,
                count.checked_mul(per_item).ok_or("too many values")?,
                &name,
            )?;
            data.notes.push(format!(
                "{} {name:?} skipped (colours are not fields)",
                lower.to_ascii_uppercase()
            ));
        }
        "field" => {
            words.word("the field's name")?;
            let arrays: usize = words.number("the field's array count")?;
            for _ in 0..arrays {
                field_array(words, data)?;
            }
        }
        "metadata" => words.skip_metadata(),
        _ => return Err(format!("unknown keyword {keyword:?}")),
    }
    Ok(())
}

/// Reads an attribute array of `n` items into the open section.
fn attribute(
    words: &mut Words<'_>,
    data: &mut Dataset,
    name: &str,
    ty: &str,
    components: usize,
    n: usize,
) -> Result<(), String> {
    let what = format!(
        "{} field {:?}",
        data.section.map_or("", |s| s.0.name()),
        decode_name(name)
    );
    let count = n
        .checked_mul(components)
        .ok_or_else(|| format!("{what}: too many values"))?;
    if matches!(
        ty.to_ascii_lowercase().as_str(),
        "bit" | "string" | "utf8_string"
    ) {
        words.skip_values(ty, count, &what)?;
        data.notes.push(format!(
            "{what} holds {}, which cannot be a field; skipped",
            ty.to_ascii_lowercase()
        ));
        return Ok(());
    }
    let values = words.floats(ty, count, &what)?;
    data.add_field(name, components, values);
    Ok(())
}

/// One array of a FIELD: `name components tuples type` then the values (NULL_ARRAY for
/// an empty one). Arrays of a FIELD inside POINT_DATA/CELL_DATA are fields (of one tuple
/// per item: `finish` checks); a dataset's own FIELD arrays are not read.
fn field_array(words: &mut Words<'_>, data: &mut Dataset) -> Result<(), String> {
    while words.keyword("METADATA") {
        words.skip_metadata();
    }
    let name = words.word("a field array's name")?;
    if name == "NULL_ARRAY" {
        return Ok(());
    }
    let components: usize = words.number("the array's component count")?;
    let tuples: usize = words.number("the array's tuple count")?;
    let ty = words.word("the array's data type")?;
    if data.section.is_some() {
        return attribute(words, data, name, ty, components, tuples);
    }
    let what = format!("field data array {:?}", decode_name(name));
    if matches!(
        ty.to_ascii_lowercase().as_str(),
        "bit" | "string" | "utf8_string"
    ) {
        data.notes.push(format!(
            "{what} holds {}, which cannot be a field; skipped",
            ty.to_ascii_lowercase()
        ));
    }
    words.skip_values(
        ty,
        components.checked_mul(tuples).ok_or("too many values")?,
        &what,
    )
}

/// The classic cell list `[n, i_1 .. i_n]*` of `cells` cells as (connectivity, offsets).
fn split_cell_list(list: &[i64], cells: usize) -> Result<(Vec<i64>, Vec<i64>), String> {
    let mut connectivity = Vec::with_capacity(list.len().saturating_sub(cells));
    let mut offsets = Vec::with_capacity(cells + 1);
    offsets.push(0);
    let mut at = 0;
    for cell in 0..cells {
        let n = list
            .get(at)
            .copied()
            .ok_or_else(|| format!("the cell list ends at cell {cell} of {cells}"))?;
        let ids = usize::try_from(n)
            .ok()
            .and_then(|n| list.get(at + 1..at + 1 + n));
        let ids = ids.ok_or_else(|| {
            format!(
                "cell {cell} says it has {n} points, the cell list has {} more entries",
                list.len() - at - 1
            )
        })?;
        connectivity.extend_from_slice(ids);
        offsets.push(connectivity.len() as i64);
        at += 1 + ids.len();
    }
    if at != list.len() {
        return Err(format!(
            "the cell list has {} entries, its {cells} cells use {at}",
            list.len()
        ));
    }
    Ok((connectivity, offsets))
}

/// The dataset's VtkData, checked.
fn finish(kind: &str, mut data: Dataset) -> Result<VtkData, String> {
    let structured_dims = || {
        data.dims
            .ok_or_else(|| format!("the {kind} has no DIMENSIONS"))
    };
    let (points, cells) =
        match kind {
            "UNSTRUCTURED_GRID" => {
                let (connectivity, offsets) = data.cells.take().unwrap_or((Vec::new(), vec![0]));
                let types = data.types.take().unwrap_or_default();
                if types.len() + 1 != offsets.len() {
                    return Err(format!(
                        "CELLS has {} cells, CELL_TYPES {}",
                        offsets.len() - 1,
                        types.len()
                    ));
                }
                (
                    data.points.take().unwrap_or(Floats::F64(Vec::new())),
                    Cells::Unstructured {
                        connectivity: Indices::narrowed(connectivity),
                        offsets,
                        types,
                    },
                )
            }
            "STRUCTURED_GRID" => {
                let dims = structured_dims()?;
                let points = data
                    .points
                    .take()
                    .ok_or("the STRUCTURED_GRID has no POINTS")?;
                if points.len() != 3 * dims.iter().product::<usize>() {
                    return Err(format!(
                        "DIMENSIONS {dims:?} need {} points, POINTS has {}",
                        dims.iter().product::<usize>(),
                        points.len() / 3
                    ));
                }
                (points, Cells::Structured { dims })
            }
            "RECTILINEAR_GRID" => {
                let dims = structured_dims()?;
                let [x, y, z] = std::mem::take(&mut data.coordinates);
                let axes = [x, y, z].into_iter().zip(dims).zip("XYZ".chars()).map(
                    |((c, d), axis)| match c {
                        Some(c) if c.len() == d => Ok(c),
                        Some(c) => Err(format!(
                            "{axis}_COORDINATES has {} values, DIMENSIONS say {d}",
                            c.len()
                        )),
                        None => Err(format!("the RECTILINEAR_GRID has no {axis}_COORDINATES")),
                    },
                );
                let [x, y, z]: [Vec<f64>; 3] = axes
                    .collect::<Result<Vec<_>, _>>()?
                    .try_into()
                    .expect("three axes");
                (
                    Floats::F64(rectilinear_points(&x, &y, &z)),
                    Cells::Structured { dims },
                )
            }
            _ => {
                let dims = structured_dims()?;
                let extent = [
                    0,
                    dims[0] as i64 - 1,
                    0,
                    dims[1] as i64 - 1,
                    0,
                    dims[2] as i64 - 1,
                ];
                let identity = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
                (
                    Floats::F64(image_points(
                        extent,
                        data.origin.unwrap_or([0.0; 3]),
                        data.spacing.unwrap_or([1.0; 3]),
                        identity,
                    )?),
                    Cells::Structured { dims },
                )
            }
        };
    let out = VtkData {
        points,
        cells,
        point_data: data.point_data,
        cell_data: data.cell_data,
        notes: data.notes,
        whole: None,
        whole_types: Vec::new(),
    };
    for field in &out.point_data {
        check_field(field, "point", out.n_points())?;
    }
    for field in &out.cell_data {
        check_field(field, "cell", out.n_cells())?;
    }
    Ok(out)
}
