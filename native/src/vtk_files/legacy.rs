//! VTK's legacy format (`# vtk DataFile Version x.y`), ASCII and BINARY (big-endian), as
//! vtkDataReader reads it: after the title line the file is words separated by any
//! whitespace (blank lines included), keywords in any case; binary values start on the
//! line after their keyword line. Datasets: UNSTRUCTURED_GRID (cells in the classic
//! `CELLS n size` form or the OFFSETS/CONNECTIVITY form of version 5), STRUCTURED_GRID,
//! RECTILINEAR_GRID, STRUCTURED_POINTS; attributes SCALARS, VECTORS, NORMALS, TENSORS,
//! TEXTURE_COORDINATES, FIELD arrays and the rest, with METADATA blocks skipped.
//!
//! The sections may come in any order (CELL_DATA before POINT_DATA, CELLS before POINTS),
//! so a file is read in two passes: the first (`index`) walks its keywords and finds where
//! each large array's values lie (`Span`: a binary array's bytes are stepped over, an ASCII
//! one's words counted), the second reads them: whole, or for views (culling.rs) the points
//! first, then the cells a chunk at a time, each chunk culled, the file's pages let go after
//! each (mapped.rs), then the kept cells' types and fields and the kept points' fields.

use std::marker::PhantomData;

use crate::view_culling::View;

use super::culling::{extend_kept, CellCull, CHUNK_CELLS};
use super::data_array::{
    check_kind, decode_into_target, parse_word, ByteOrder, ScalarType, Target,
};
use super::lattice::{image_points, rectilinear_points};
use super::{check_offsets, check_values, Cells, Field, Floats, Indices, VtkData};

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
    /// "KEYWORD (at byte k): ", the section being read, for the messages of its spans.
    context: String,
    /// Lets go of the file's pages read so far (mapped.rs): after each `RELEASED_WORDS`
    /// words stepped over or read, and each piece of binary values decoded.
    release: &'a (dyn Fn() + Sync),
}

/// ASCII words stepped over or read between two releases of the file's pages.
const RELEASED_WORDS: usize = 1 << 20;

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

    /// Steps over `n` words (as `next` would, not read as text); how many there were if
    /// the file ends first.
    fn skip_words(&mut self, n: usize) -> usize {
        let (mut count, mut in_word) = (0, false);
        if n == 0 {
            return 0;
        }
        for (i, &b) in self.bytes[self.pos..].iter().enumerate() {
            let word = !b.is_ascii_whitespace();
            if word && !in_word {
                count += 1;
            } else if !word && in_word && count == n {
                self.pos += i;
                return n;
            }
            in_word = word;
        }
        self.pos = self.bytes.len();
        count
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

    /// Where the `count` values of the type word `ty` lie, stepped over (their words
    /// counted in an ASCII file: a file that ends before them is known here).
    fn span(&mut self, ty: &str, count: usize, what: &str) -> Result<Span, String> {
        let at = self.pos;
        let context = |e: String| format!("{what} (at byte {at}): {e}");
        let ty = scalar_type(ty).map_err(context)?;
        let named = format!("{}{what} (at byte {at})", self.context);
        if self.binary {
            self.skip_to_line_start();
            let pos = self.pos;
            self.take(
                count
                    .checked_mul(ty.size())
                    .ok_or_else(|| context(format!("{count} values is too many")))?,
                what,
            )?;
            return Ok(Span {
                pos,
                ty,
                count,
                what: named,
            });
        }
        let pos = self.pos;
        for first in (0..count).step_by(RELEASED_WORDS) {
            let n = RELEASED_WORDS.min(count - first);
            let skipped = self.skip_words(n);
            if skipped < n {
                let i = first + skipped;
                return Err(context(format!(
                    "the file ends after {i} of its {count} values (truncated?)"
                )));
            }
            (self.release)();
        }
        Ok(Span {
            pos,
            ty,
            count,
            what: named,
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
                self.span(ty, count, what)?;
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

/// Where an array's values lie in the file (the first pass's finding), to be read whole or
/// a chunk at a time by the second.
struct Span {
    /// The first value's byte (a binary array's), or where its first word is looked for.
    pos: usize,
    ty: ScalarType,
    count: usize,
    /// "KEYWORD (at byte k): the array (at byte p)", for messages.
    what: String,
}

impl Span {
    fn context(&self, e: String) -> String {
        format!("{}: {e}", self.what)
    }
}

/// A file's bytes for the second pass; `release` lets go of its pages read so far (`Words`).
struct File<'a> {
    bytes: &'a [u8],
    binary: bool,
    release: &'a (dyn Fn() + Sync),
}

/// A span's values as T, read in order some at a time.
struct Values<'a, 's, T> {
    span: &'s Span,
    words: Words<'a>,
    read: usize,
    target: PhantomData<T>,
}

impl<T: Target> Values<'_, '_, T> {
    fn remaining(&self) -> usize {
        self.span.count - self.read
    }

    /// The next `k` values (fewer at the end).
    fn next(&mut self, k: usize) -> Result<Vec<T>, String> {
        let (at, k) = (self.read, k.min(self.remaining()));
        let ty = self.span.ty;
        let values = if self.words.binary {
            // The first pass found the bytes there.
            let start = self.span.pos + at * ty.size();
            let bytes = self.words.bytes;
            decode_into_target(k, ty, ByteOrder::Big, |range, out| {
                out.copy_from_slice(&bytes[start + range.start..start + range.end]);
                (self.words.release)();
                Ok(())
            })
        } else {
            self.words_next(at, k)
        };
        self.read += k;
        values.map_err(|e| self.span.context(e))
    }
}

impl<T: Target> Values<'_, '_, T> {
    /// Values `at..at + k` of an ASCII array, parsed.
    fn words_next(&mut self, at: usize, k: usize) -> Result<Vec<T>, String> {
        let mut values = Vec::with_capacity(k);
        for i in at..at + k {
            if (i + 1) % RELEASED_WORDS == 0 {
                (self.words.release)();
            }
            let word = self
                .words
                .next()
                .ok_or_else(|| format!("the file ends at value {i} (truncated?)"))?;
            values.push(parse_word(word, self.span.ty, i)?);
        }
        Ok(values)
    }
}

impl File<'_> {
    /// The values of `span` as T, from its first.
    fn values<'s, T: Target>(&self, span: &'s Span) -> Result<Values<'_, 's, T>, String> {
        check_kind::<T>(span.ty).map_err(|e| span.context(e))?;
        Ok(Values {
            span,
            words: Words {
                bytes: self.bytes,
                pos: span.pos,
                binary: self.binary,
                context: String::new(),
                release: self.release,
            },
            read: 0,
            target: PhantomData,
        })
    }

    /// Every value of `span` as T.
    fn whole<T: Target>(&self, span: &Span) -> Result<Vec<T>, String> {
        self.values(span)?.next(span.count)
    }

    /// Every value of `span`, f32 if the file's are float, else f64 (`Floats`).
    fn floats(&self, span: &Span) -> Result<Floats, String> {
        Ok(match span.ty {
            ScalarType::Float32 => Floats::F32(self.whole(span)?),
            _ => Floats::F64(self.whole(span)?),
        })
    }

    /// The items of `span` (`components` values each) whose `keep` is true, a chunk at a
    /// time, in the type `floats` gives.
    fn kept_floats(&self, span: &Span, components: usize, keep: &[bool]) -> Result<Floats, String> {
        fn kept<T: Target>(
            file: &File<'_>,
            span: &Span,
            components: usize,
            keep: &[bool],
        ) -> Result<Vec<T>, String> {
            let mut values = file.values::<T>(span)?;
            let mut kept = Vec::with_capacity(components * keep.iter().filter(|&&k| k).count());
            for keep in keep.chunks(CHUNK_CELLS) {
                extend_kept(
                    &mut kept,
                    &values.next(components * keep.len())?,
                    components,
                    keep,
                );
            }
            Ok(kept)
        }
        Ok(match span.ty {
            ScalarType::Float32 => Floats::F32(kept(self, span, components, keep)?),
            _ => Floats::F64(kept(self, span, components, keep)?),
        })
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

/// A field's name and components, and where its values lie.
struct FieldSpan {
    name: String,
    components: usize,
    values: Span,
}

/// A CELLS section's arrays.
enum CellArrays {
    /// The classic list `[n, i_1 .. i_n]*` of `cells` cells.
    List { cells: usize, list: Span },
    /// Version 5's OFFSETS (the leading 0 included) and CONNECTIVITY.
    Split { offsets: Span, connectivity: Span },
}

/// What the first pass found of a dataset: its small values, and where its arrays lie.
#[derive(Default)]
struct Dataset {
    points: Option<Span>,
    /// The CELLS section's arrays, with its "CELLS (at byte k): " for messages.
    cells: Option<(CellArrays, String)>,
    types: Option<Span>,
    dims: Option<[usize; 3]>,
    coordinates: [Option<Span>; 3],
    origin: Option<[f64; 3]>,
    spacing: Option<[f64; 3]>,
    /// The section POINT_DATA or CELL_DATA opened, with its item count.
    section: Option<(Kind, usize)>,
    point_data: Vec<FieldSpan>,
    cell_data: Vec<FieldSpan>,
    notes: Vec<String>,
}

impl Dataset {
    fn add_field(&mut self, name: &str, components: usize, values: Span) {
        let field = FieldSpan {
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

/// The dataset of a file's `bytes`, its unstructured cells culled to `views` if any;
/// `release` lets go of the file's pages read so far.
pub fn read(bytes: &[u8], views: &[View], release: &(dyn Fn() + Sync)) -> Result<VtkData, String> {
    let (kind, data, binary) = index(bytes, release)?;
    let file = File {
        bytes,
        binary,
        release,
    };
    if kind == "UNSTRUCTURED_GRID" && !views.is_empty() {
        return culled(&file, data, views);
    }
    finish(&file, &kind, data)
}

/// The first pass: the dataset's kind, what it holds and where, and whether it is binary.
fn index(bytes: &[u8], release: &(dyn Fn() + Sync)) -> Result<(String, Dataset, bool), String> {
    let mut words = Words {
        bytes,
        pos: 0,
        binary: false,
        context: String::new(),
        release,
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
        words.context = format!("{} (at byte {}): ", keyword.0, keyword.1);
        read_section(&mut words, &mut data, keyword.0)
            .map_err(|e| format!("{}{e}", words.context))?;
    }
    Ok((kind, data, words.binary))
}

/// Reads what follows one keyword.
fn read_section(words: &mut Words<'_>, data: &mut Dataset, keyword: &str) -> Result<(), String> {
    let lower = keyword.to_ascii_lowercase();
    match lower.as_str() {
        "points" => {
            let n: usize = words.number("the point count")?;
            let ty = words.word("the points' data type")?;
            data.points =
                Some(words.span(ty, n.checked_mul(3).ok_or("too many points")?, "the points")?);
        }
        "cells" => {
            let (a, b): (usize, usize) = (
                words.number("the cell count")?,
                words.number("the cell list size")?,
            );
            let cells = if words.keyword("OFFSETS") {
                let ty = words.word("the offsets' data type")?;
                let offsets = words.span(ty, a, "the cell offsets")?;
                if !words.keyword("CONNECTIVITY") {
                    return Err("OFFSETS is not followed by CONNECTIVITY".into());
                }
                let ty = words.word("the connectivity's data type")?;
                CellArrays::Split {
                    offsets,
                    connectivity: words.span(ty, b, "the connectivity")?,
                }
            } else {
                CellArrays::List {
                    cells: a,
                    list: words.span("int", b, "the cell list")?,
                }
            };
            data.cells = Some((cells, words.context.clone()));
        }
        "cell_types" => {
            let n: usize = words.number("the cell type count")?;
            data.types = Some(words.span("int", n, "the cell types")?);
        }
        "dimensions" => data.dims = Some(triple(words, "a dimension")?),
        "origin" => data.origin = Some(triple(words, "an origin coordinate")?),
        "spacing" | "aspect_ratio" => data.spacing = Some(triple(words, "a spacing")?),
        "x_coordinates" | "y_coordinates" | "z_coordinates" => {
            let n: usize = words.number("the coordinate count")?;
            let ty = words.word("the coordinates' data type")?;
            data.coordinates[(lower.as_bytes()[0] - b'x') as usize] =
                Some(words.span(ty, n, keyword)?);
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
    let values = words.span(ty, count, &what)?;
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

/// List values decoded at a time (more where one cell needs more).
const LIST_PIECE: usize = 1 << 20;

/// The classic cell list `[n, i_1 .. i_n]*` of `cells` cells, decoded a piece at a time and
/// given to `batch` `CHUNK_CELLS` cells at a time: where each cell ends in the connectivity
/// (the list without its counts) and the cells' vertices. `context` names the section.
fn cell_list(
    list: &mut Values<'_, '_, i64>,
    cells: usize,
    context: &str,
    mut batch: impl FnMut(&[i64], &[i64]) -> Result<(), String>,
) -> Result<(), String> {
    let total = list.span.count;
    // The list's entries from `at` on are in `buffer`; `used` of them are behind it.
    let (mut buffer, mut at, mut end) = (Vec::new(), 0, 0i64);
    let used = |list: &Values<'_, '_, i64>, buffer: &Vec<i64>, at: usize| {
        total - list.remaining() - (buffer.len() - at)
    };
    for first in (0..cells).step_by(CHUNK_CELLS) {
        let (mut ends, mut connectivity) = (Vec::new(), Vec::new());
        for cell in first..cells.min(first + CHUNK_CELLS) {
            fill(list, &mut buffer, &mut at, 1)?;
            let Some(&n) = buffer.get(at) else {
                return Err(format!(
                    "{context}the cell list ends at cell {cell} of {cells}"
                ));
            };
            let more = total - used(list, &buffer, at) - 1;
            let ids = usize::try_from(n)
                .ok()
                .filter(|&n| n <= more)
                .ok_or_else(|| {
                    format!("{context}cell {cell} says it has {n} points, the cell list has {more} more entries")
                })?;
            fill(list, &mut buffer, &mut at, 1 + ids)?;
            connectivity.extend_from_slice(&buffer[at + 1..at + 1 + ids]);
            at += 1 + ids;
            end += ids as i64;
            ends.push(end);
        }
        batch(&ends, &connectivity)?;
    }
    let used = used(list, &buffer, at);
    if used != total {
        return Err(format!(
            "{context}the cell list has {total} entries, its {cells} cells use {used}"
        ));
    }
    Ok(())
}

/// Makes `buffer` hold `need` entries of the list from `at` on, if the list has them.
fn fill(
    list: &mut Values<'_, '_, i64>,
    buffer: &mut Vec<i64>,
    at: &mut usize,
    need: usize,
) -> Result<(), String> {
    if buffer.len() - *at < need {
        buffer.drain(..*at);
        *at = 0;
        let more = list.next(LIST_PIECE.max(need - buffer.len()))?;
        buffer.extend_from_slice(&more);
    }
    Ok(())
}

/// A CELLS section's arrays read whole: (connectivity, offsets with the leading 0).
fn whole_cells(
    file: &File<'_>,
    cells: &CellArrays,
    context: &str,
) -> Result<(Vec<i64>, Vec<i64>), String> {
    match cells {
        CellArrays::List { cells, list } => {
            // A cell takes at least one entry: no more room than the list's size.
            let mut offsets = Vec::with_capacity(cells.min(&list.count) + 1);
            let mut connectivity = Vec::with_capacity(list.count.saturating_sub(*cells));
            offsets.push(0);
            cell_list(&mut file.values(list)?, *cells, context, |ends, ids| {
                offsets.extend_from_slice(ends);
                connectivity.extend_from_slice(ids);
                Ok(())
            })?;
            Ok((connectivity, offsets))
        }
        CellArrays::Split {
            offsets,
            connectivity,
        } => {
            let offsets: Vec<i64> = file.whole(offsets)?;
            let connectivity: Vec<i64> = file.whole(connectivity)?;
            check_offsets(&offsets, connectivity.len()).map_err(|e| format!("{context}{e}"))?;
            Ok((connectivity, offsets))
        }
    }
}

/// Checks that CELL_TYPES gives each cell of CELLS its type.
fn check_types(cells: Option<&CellArrays>, types: Option<&Span>) -> Result<(), String> {
    // The offsets' count, the leading 0 included (as the file has it in version 5).
    let entries = match cells {
        None => 1,
        Some(CellArrays::List { cells, .. }) => cells.saturating_add(1),
        Some(CellArrays::Split { offsets, .. }) => offsets.count,
    };
    let types = types.map_or(0, |t| t.count);
    if types.saturating_add(1) != entries {
        return Err(format!(
            "CELLS has {} cells, CELL_TYPES {types}",
            entries as i128 - 1
        ));
    }
    Ok(())
}

/// The cells of CELLS pushed to `cull` a chunk at a time. `context` names the section.
fn cull_cells(
    file: &File<'_>,
    cells: &CellArrays,
    context: &str,
    points: &Floats,
    cull: &mut CellCull<'_>,
) -> Result<(), String> {
    let named = |e: String| format!("{context}{e}");
    match cells {
        CellArrays::List { cells, list } => {
            cell_list(&mut file.values(list)?, *cells, context, |ends, ids| {
                cull.push(points, ends, ids).map_err(named)
            })
        }
        CellArrays::Split {
            offsets,
            connectivity,
        } => {
            let mut ends = file.values::<i64>(offsets)?;
            let mut ids = file.values::<i64>(connectivity)?;
            if let Some(&first) = ends.next(1)?.first().filter(|&&first| first != 0) {
                return Err(named(format!("the cell offsets start at {first}, not 0")));
            }
            while ends.remaining() > 0 {
                let ends = ends.next(CHUNK_CELLS)?;
                let last = *ends.last().expect("a chunk has cells");
                // A decrease is push's to name.
                let count = usize::try_from(last.saturating_sub(cull.end())).unwrap_or(0);
                cull.push(points, &ends, &ids.next(count)?).map_err(named)?;
            }
            if cull.end() as u64 != connectivity.count as u64 {
                return Err(named(format!(
                    "the cell offsets end at {}, the connectivity has {} entries",
                    cull.end(),
                    connectivity.count
                )));
            }
            Ok(())
        }
    }
}

/// The fields of `spans`, `count` items each (checked before they are read): whole, or the
/// items `keep` says.
fn fields(
    file: &File<'_>,
    spans: Vec<FieldSpan>,
    kind: &str,
    count: usize,
    keep: Option<&[bool]>,
) -> Result<Vec<Field>, String> {
    spans
        .into_iter()
        .map(|f| {
            check_values(&f.name, f.components, f.values.count, kind, count)?;
            let values = match keep {
                Some(keep) => file.kept_floats(&f.values, f.components, keep)?,
                None => file.floats(&f.values)?,
            };
            Ok(Field {
                name: f.name,
                components: f.components,
                values,
            })
        })
        .collect()
}

/// An UNSTRUCTURED_GRID read for `views` (culling.rs): the points first, then the cells a
/// chunk at a time, each culled, then the kept cells' types and fields and the kept points'
/// fields: the whole read (`finish`) culled as the build culls.
fn culled(file: &File<'_>, data: Dataset, views: &[View]) -> Result<VtkData, String> {
    let cells = data.cells.as_ref();
    check_types(cells.map(|c| &c.0), data.types.as_ref())?;
    let points = match &data.points {
        Some(span) => file.kept_floats(span, 3, &vec![true; span.count / 3])?,
        None => Floats::F64(Vec::new()),
    };
    let n_cells = data.types.as_ref().map_or(0, |t| t.count);
    let mut cull = CellCull::new(&points, n_cells, views);
    if let Some((cells, context)) = cells {
        cull_cells(file, cells, context, &points, &mut cull)?;
    }
    let culled = cull.finish();
    let whole_types: Vec<u8> = match &data.types {
        Some(span) => file.whole(span)?,
        None => Vec::new(),
    };
    let point_data = fields(
        file,
        data.point_data,
        "point",
        culled.used.len(),
        Some(&culled.used),
    )?;
    let cell_data = fields(file, data.cell_data, "cell", n_cells, Some(&culled.keep))?;
    Ok(culled.into_data(points, whole_types, point_data, cell_data, data.notes))
}

/// The dataset's VtkData read whole, checked.
fn finish(file: &File<'_>, kind: &str, mut data: Dataset) -> Result<VtkData, String> {
    let structured_dims = || {
        data.dims
            .ok_or_else(|| format!("the {kind} has no DIMENSIONS"))
    };
    let points = |data: &mut Dataset| match data.points.take() {
        Some(span) => file.floats(&span).map(Some),
        None => Ok(None),
    };
    let (points, cells) =
        match kind {
            "UNSTRUCTURED_GRID" => {
                let (connectivity, offsets) = match &data.cells {
                    Some((cells, context)) => whole_cells(file, cells, context)?,
                    None => (Vec::new(), vec![0]),
                };
                check_types(data.cells.as_ref().map(|c| &c.0), data.types.as_ref())?;
                let types = match &data.types {
                    Some(span) => file.whole(span)?,
                    None => Vec::new(),
                };
                (
                    points(&mut data)?.unwrap_or(Floats::F64(Vec::new())),
                    Cells::Unstructured {
                        connectivity: Indices::narrowed(connectivity),
                        offsets,
                        types,
                    },
                )
            }
            "STRUCTURED_GRID" => {
                let dims = structured_dims()?;
                let points = points(&mut data)?.ok_or("the STRUCTURED_GRID has no POINTS")?;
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
                        Some(c) if c.count == d => file.whole(&c),
                        Some(c) => Err(format!(
                            "{axis}_COORDINATES has {} values, DIMENSIONS say {d}",
                            c.count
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
    let n_cells = match &cells {
        Cells::Unstructured { types, .. } => types.len(),
        Cells::Structured { dims } => dims.iter().map(|&d| d.saturating_sub(1)).product(),
    };
    Ok(VtkData {
        point_data: fields(file, data.point_data, "point", points.len() / 3, None)?,
        cell_data: fields(file, data.cell_data, "cell", n_cells, None)?,
        points,
        cells,
        notes: data.notes,
        whole: None,
        whole_types: Vec::new(),
    })
}
