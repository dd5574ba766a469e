//! VTK's XML formats: serial UnstructuredGrid (.vtu), StructuredGrid (.vts),
//! RectilinearGrid (.vtr) and ImageData (.vti), and their parallel P-files, which list
//! piece files. The element tree is parsed with quick-xml up to the AppendedData
//! section, whose raw bytes are not XML; arrays are then decoded where they lie.

use std::ops::Range;
use std::path::Path;

use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;

use crate::view_culling::View;

use super::binary::{base64_payload, raw_payload, Encoding, HeaderType, Payload};
use super::compression::Compressor;
use super::culling::{extend_kept, CellCull, CHUNK_CELLS};
use super::data_array::{
    check_kind, decode_floats, decode_indices, decode_into_target, parse_ascii, parse_floats,
    parse_indices, parse_word, ByteOrder, ScalarType, Target,
};
use super::lattice::{image_points, rectilinear_points};
use super::mapped::FileBytes;
use super::pieces::{assemble_structured, extent_dims, merge_unstructured, StructuredPiece};
use super::{check_field, check_offsets, check_size, Cells, Field, Floats, Indices, VtkData};

struct Element {
    name: String,
    attributes: Vec<(String, String)>,
    children: Vec<Element>,
    /// Byte range of the text of a DataArray (inline data).
    content: Range<usize>,
}

impl Element {
    fn new(start: &BytesStart<'_>) -> Result<Element, String> {
        let name = start.name().into_inner().to_string();
        let mut attributes = Vec::new();
        for attribute in start.attributes() {
            let attribute = attribute.map_err(|e| format!("bad attribute in <{name}>: {e}"))?;
            let value = attribute
                .normalized_value(quick_xml::XmlVersion::Implicit1_0)
                .map_err(|e| format!("bad attribute in <{name}>: {e}"))?;
            attributes.push((
                attribute.key.into_inner().to_string(),
                value.trim().to_string(),
            ));
        }
        Ok(Element {
            name,
            attributes,
            children: Vec::new(),
            content: 0..0,
        })
    }

    fn attr(&self, key: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    fn required(&self, key: &str) -> Result<&str, String> {
        self.attr(key)
            .ok_or_else(|| format!("<{}> has no {key} attribute", self.name))
    }

    fn number<T: std::str::FromStr>(&self, key: &str) -> Result<T, String> {
        let text = self.required(key)?;
        text.parse()
            .map_err(|_| format!("<{}> has {key}={text:?}, not a count", self.name))
    }

    fn numbers<T: std::str::FromStr, const N: usize>(
        &self,
        key: &str,
    ) -> Result<Option<[T; N]>, String> {
        let Some(text) = self.attr(key) else {
            return Ok(None);
        };
        let values: Vec<T> = text
            .split_ascii_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|_| format!("<{}> has {key}={text:?}, not {N} numbers", self.name))?;
        values
            .try_into()
            .map(Some)
            .map_err(|_| format!("<{}> has {key}={text:?}, not {N} numbers", self.name))
    }

    fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }

    fn required_child(&self, name: &str) -> Result<&Element, String> {
        self.child(name)
            .ok_or_else(|| format!("<{}> has no <{name}> element", self.name))
    }

    fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }

    /// The arrays of a PointData, CellData or FieldData element: VTK writes numeric ones
    /// as <DataArray>, string arrays as <Array>.
    fn arrays(&self) -> impl Iterator<Item = &Element> + '_ {
        self.children
            .iter()
            .filter(|c| matches!(c.name.as_str(), "DataArray" | "Array"))
    }

    /// The inline data of a DataArray: its text, up to the InformationKey elements VTK
    /// may write after it.
    fn text<'b>(&self, bytes: &'b [u8]) -> &'b [u8] {
        let content = &bytes[self.content.clone()];
        &content[..content
            .iter()
            .position(|&b| b == b'<')
            .unwrap_or(content.len())]
    }
}

/// The AppendedData section: where its data starts (after the `_` that opens it).
struct Appended {
    start: usize,
    base64: bool,
}

/// The element tree (its root) and the appended data, if any.
fn parse_tree(bytes: &[u8]) -> Result<(Element, Option<Appended>), String> {
    let mut reader = Reader::from_reader(bytes);
    let mut stack: Vec<Element> = Vec::new();
    let mut appended = None;
    let mut done = None;
    let xml_error = |reader: &Reader<&[u8]>, e: quick_xml::Error| {
        format!(
            "not well-formed XML at byte {}: {e}",
            reader.error_position()
        )
    };
    while done.is_none() {
        match reader.read_event().map_err(|e| xml_error(&reader, e))? {
            Event::Start(start) => {
                let mut element = Element::new(&start)?;
                if element.name == "AppendedData" {
                    let after = reader.buffer_position() as usize;
                    let underscore = bytes[after..]
                        .iter()
                        .position(|&b| b == b'_')
                        .ok_or("<AppendedData> has no '_' before its data")?;
                    let base64 = match element.attr("encoding") {
                        Some("raw") => false,
                        Some("base64") => true,
                        other => {
                            return Err(format!(
                            "<AppendedData> has encoding {other:?}, neither \"raw\" nor \"base64\""
                        ))
                        }
                    };
                    // The data is not XML: a file cut inside it is known by its missing end.
                    if !bytes.trim_ascii_end().ends_with(b"</VTKFile>") {
                        return Err("the file does not end with </VTKFile> after its AppendedData (truncated?)".into());
                    }
                    appended = Some(Appended {
                        start: after + underscore + 1,
                        base64,
                    });
                    break;
                }
                if matches!(element.name.as_str(), "DataArray" | "Array") {
                    let span = reader
                        .read_to_end(start.name())
                        .map_err(|e| xml_error(&reader, e))?;
                    element.content = span.start as usize..span.end as usize;
                    stack
                        .last_mut()
                        .ok_or("a DataArray outside <VTKFile>")?
                        .children
                        .push(element);
                } else {
                    stack.push(element);
                }
            }
            Event::Empty(start) => {
                let element = Element::new(&start)?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(element),
                    None => done = Some(element),
                }
            }
            Event::End(_) => {
                let element = stack.pop().ok_or("a closing tag without its opening tag")?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(element),
                    None => done = Some(element),
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if let Some(root) = done {
        return Ok((root, appended));
    }
    if appended.is_none() {
        return Err(match stack.first() {
            Some(root) => format!("the XML ends before </{}> (truncated file?)", root.name),
            None => "no XML elements (empty or not a VTK XML file)".into(),
        });
    }
    // Close what is open at the AppendedData section: its closing tags follow the data.
    while let Some(element) = stack.pop() {
        match stack.last_mut() {
            Some(parent) => parent.children.push(element),
            None => return Ok((element, appended)),
        }
    }
    Err("<AppendedData> outside <VTKFile>".into())
}

/// A file's bytes and how its arrays are stored.
struct File<'a> {
    bytes: &'a [u8],
    encoding: Encoding,
    appended: Option<Appended>,
    /// Lets go of the file's pages read so far (mapped.rs).
    release: &'a (dyn Fn() + Sync),
}

/// The reason an array cannot be a field, for arrays of the types VTK has beside numbers.
fn not_a_field(ty: &str) -> Option<&'static str> {
    match ty {
        "String" => Some("strings"),
        "Bit" => Some("bits"),
        _ => None,
    }
}

/// Where a DataArray's values are: its text, or its binary payload.
enum Values<'a> {
    Ascii(&'a str),
    Binary(Payload<'a>),
}

/// A DataArray's values found, of type `ty`: a binary array's `n` values (checked against
/// the count asked for), or an ASCII array's text (counted as it is parsed).
struct Located<'a> {
    values: Values<'a>,
    ty: ScalarType,
    n: usize,
    /// "DataArray "name" (at byte ...)", for messages.
    what: String,
}

impl Located<'_> {
    fn context(&self, e: String) -> String {
        format!("{}: {e}", self.what)
    }
}

/// A DataArray's values read `CHUNK_CELLS`-sized pieces at a time (a culled read).
struct Chunks<'a, T> {
    located: Located<'a>,
    order: ByteOrder,
    words: std::str::SplitAsciiWhitespace<'a>,
    at: usize,
    target: std::marker::PhantomData<T>,
}

impl<T: Target> Chunks<'_, T> {
    /// The next `count` values (fewer at the end).
    fn next(&mut self, count: usize) -> Result<Vec<T>, String> {
        let (at, k) = (self.at, count.min(self.located.n - self.at));
        let ty = self.located.ty;
        let values = match &self.located.values {
            Values::Ascii(_) => self
                .words
                .by_ref()
                .take(k)
                .enumerate()
                .map(|(i, word)| parse_word(word, ty, at + i))
                .collect(),
            Values::Binary(payload) => decode_into_target(k, ty, self.order, |range, out| {
                payload.fill(
                    at * ty.size() + range.start..at * ty.size() + range.end,
                    out,
                )
            }),
        };
        self.at += k;
        values.map_err(|e| self.located.context(e))
    }
}

impl File<'_> {
    /// Finds the values of a DataArray to be read as T: `count` of them when given.
    fn locate<T: Target>(
        &self,
        element: &Element,
        count: Option<usize>,
    ) -> Result<Located<'_>, String> {
        let name = element.attr("Name").unwrap_or("");
        let format = element.attr("format").unwrap_or("ascii");
        let position = match format {
            "appended" => {
                self.appended.as_ref().map_or(0, |a| a.start)
                    + element
                        .attr("offset")
                        .and_then(|o| o.parse().ok())
                        .unwrap_or(0)
            }
            _ => element.content.start,
        };
        let what = format!("DataArray {name:?} (at byte {position})");
        let context = |e: String| format!("{what}: {e}");
        let ty_name = element.required("type").map_err(context)?;
        let ty = ScalarType::from_xml_name(ty_name)
            .ok_or_else(|| context(format!("unknown data type {ty_name:?}")))?;
        let payload = match format {
            "ascii" => {
                let text = std::str::from_utf8(element.text(self.bytes))
                    .map_err(|_| context("ASCII data that is not text".into()))?;
                return Ok(Located {
                    values: Values::Ascii(text),
                    ty,
                    n: count.unwrap_or(0),
                    what,
                });
            }
            "binary" => base64_payload(element.text(self.bytes), &self.encoding),
            "appended" => {
                let appended = self.appended.as_ref().ok_or_else(|| {
                    context("format=\"appended\" but the file has no <AppendedData>".into())
                })?;
                let offset: usize = element.number("offset").map_err(context)?;
                let data = appended
                    .start
                    .checked_add(offset)
                    .and_then(|at| self.bytes.get(at..))
                    .ok_or_else(|| {
                        context(format!(
                            "offset {offset} is past the end of the file (truncated?)"
                        ))
                    })?;
                if appended.base64 {
                    base64_payload(data, &self.encoding)
                } else {
                    raw_payload(data, &self.encoding)
                }
            }
            other => {
                return Err(context(format!(
                    "unknown format {other:?} (ascii, binary or appended)"
                )))
            }
        }
        .map_err(context)?;
        let len = payload.len().map_err(context)?;
        if len % ty.size() != 0 {
            return Err(context(format!(
                "{len} bytes is not a whole number of {ty_name} values"
            )));
        }
        let n = len / ty.size();
        if let Some(expected) = count.filter(|&c| c != n) {
            return Err(context(format!("{n} values, expected {expected}")));
        }
        Ok(Located {
            values: Values::Binary(payload),
            ty,
            n,
            what,
        })
    }

    /// `payload.fill`, then the file's pages read let go (a whole array is decoded a piece at a time).
    fn fill(
        &self,
        payload: &Payload<'_>,
        range: Range<usize>,
        out: &mut [u8],
    ) -> Result<(), String> {
        payload.fill(range, out)?;
        (self.release)();
        Ok(())
    }

    /// A DataArray to be read whole as T (`count` values when given), its values found and
    /// checked against the memory budget (a chunked read, `chunks`, holds one chunk).
    fn whole<T: Target>(
        &self,
        element: &Element,
        count: Option<usize>,
    ) -> Result<Located<'_>, String> {
        let located = self.locate::<T>(element, count)?;
        check_size(
            located.n,
            located.ty.size().max(std::mem::size_of::<T>()),
            "the array",
        )
        .map_err(|e| located.context(e))?;
        Ok(located)
    }

    /// The values of a DataArray as T: `count` of them when given.
    fn array<T: Target>(&self, element: &Element, count: Option<usize>) -> Result<Vec<T>, String> {
        let located = self.whole::<T>(element, count)?;
        match &located.values {
            Values::Ascii(text) => parse_ascii(text, located.ty, count),
            Values::Binary(payload) => {
                decode_into_target(located.n, located.ty, self.encoding.order, |range, out| {
                    self.fill(payload, range, out)
                })
            }
        }
        .map_err(|e| located.context(e))
    }

    /// The numbers of a DataArray (`count` of them when given), as the file stores them
    /// where the mesh takes them so (`Floats`).
    fn floats(&self, element: &Element, count: Option<usize>) -> Result<Floats, String> {
        let located = self.whole::<f64>(element, count)?;
        match &located.values {
            Values::Ascii(text) => parse_floats(text, located.ty, count),
            Values::Binary(payload) => {
                decode_floats(located.n, located.ty, self.encoding.order, |range, out| {
                    self.fill(payload, range, out)
                })
            }
        }
        .map_err(|e| located.context(e))
    }

    /// The vertex indices of a DataArray, `count` of them: u32 where they fit (`Indices`).
    fn indices(&self, element: &Element, count: usize) -> Result<Indices, String> {
        let located = self.whole::<i64>(element, Some(count))?;
        match &located.values {
            Values::Ascii(text) => parse_indices(text, located.ty, Some(count)),
            Values::Binary(payload) => {
                decode_indices(located.n, located.ty, self.encoding.order, |range, out| {
                    self.fill(payload, range, out)
                })
            }
        }
        .map_err(|e| located.context(e))
    }

    /// The values of a DataArray, `count` of them, to be read in chunks; an ASCII array's
    /// words are counted first.
    fn chunks<T: Target>(
        &self,
        element: &Element,
        count: Option<usize>,
    ) -> Result<Chunks<'_, T>, String> {
        let mut located = self.locate::<T>(element, count)?;
        let mut words = "".split_ascii_whitespace();
        if let Values::Ascii(text) = located.values {
            check_kind::<T>(located.ty).map_err(|e| located.context(e))?;
            let n = text.split_ascii_whitespace().count();
            if let Some(expected) = count.filter(|&c| c != n) {
                return Err(located.context(format!("{n} values, expected {expected}")));
            }
            located.n = n;
            words = text.split_ascii_whitespace();
        }
        Ok(Chunks {
            located,
            order: self.encoding.order,
            words,
            at: 0,
            target: std::marker::PhantomData,
        })
    }

    /// `kept_array` of numbers, in the type the file stores them in (`Floats`).
    fn kept_floats(
        &self,
        element: &Element,
        components: usize,
        keep: &[bool],
    ) -> Result<Floats, String> {
        Ok(
            match element.attr("type").and_then(ScalarType::from_xml_name) {
                Some(ScalarType::Float32) => {
                    Floats::F32(self.kept_array(element, components, keep)?)
                }
                _ => Floats::F64(self.kept_array(element, components, keep)?),
            },
        )
    }

    /// The items of a DataArray of `count` items of `components` values whose `keep` is
    /// true, read a chunk at a time (the file's pages released after each).
    fn kept_array<T: Target>(
        &self,
        element: &Element,
        components: usize,
        keep: &[bool],
    ) -> Result<Vec<T>, String> {
        let mut chunks = self.chunks::<T>(element, Some(components * keep.len()))?;
        let mut kept = Vec::with_capacity(components * keep.iter().filter(|&&k| k).count());
        for keep in keep.chunks(CHUNK_CELLS) {
            extend_kept(
                &mut kept,
                &chunks.next(components * keep.len())?,
                components,
                keep,
            );
            (self.release)();
        }
        Ok(kept)
    }

    /// The points of a <Points> element: N (x, y, z), in the file's type (`Floats`); of a
    /// culled read (`released`), read a chunk at a time too, so that the file's pages and
    /// the points are not held together.
    fn points(&self, piece: &Element, n: usize, released: bool) -> Result<Floats, String> {
        let array = piece
            .required_child("Points")?
            .required_child("DataArray")?;
        let components: usize = array
            .attr("NumberOfComponents")
            .map_or(Ok(1), |_| array.number("NumberOfComponents"))?;
        if components != 3 {
            return Err(format!("the points have {components} components, not 3"));
        }
        let values = n.checked_mul(3).ok_or("too many points")?;
        if released {
            return self.kept_floats(array, 3, &vec![true; n]);
        }
        self.floats(array, Some(values))
    }

    /// The numeric arrays of a PointData or CellData element for `count` items; of a
    /// culled read, only the items `keep` says (of as many items: `count` of them kept).
    fn fields(
        &self,
        piece: &Element,
        section: &str,
        kind: &str,
        (count, keep): (usize, Option<&[bool]>),
        notes: &mut Vec<String>,
    ) -> Result<Vec<Field>, String> {
        let mut fields = Vec::new();
        for array in piece.child(section).into_iter().flat_map(Element::arrays) {
            let name = array.attr("Name").unwrap_or("").to_string();
            if let Some(what) = array.attr("type").and_then(not_a_field) {
                notes.push(format!(
                    "{kind} array {name:?} holds {what}, which cannot be a field; skipped"
                ));
                continue;
            }
            let components: usize = array
                .attr("NumberOfComponents")
                .map_or(Ok(1), |_| array.number("NumberOfComponents"))?;
            if components == 0 {
                return Err(format!("{kind} field {name:?} has NumberOfComponents=0"));
            }
            // The count the field must have, checked before its values are decoded.
            let values = components
                .checked_mul(keep.map_or(count, <[bool]>::len))
                .ok_or_else(|| format!("{kind} field {name:?}: too many values"))?;
            let values = match keep {
                Some(keep) => self.kept_floats(array, components, keep),
                None => self.floats(array, Some(values)),
            };
            let field = Field {
                values: values.map_err(|e| format!("{kind} field {name:?}: {e}"))?,
                name,
                components,
            };
            check_field(&field, kind, count)?;
            fields.push(field);
        }
        Ok(fields)
    }

    /// Notes for the FieldData arrays that are not numbers (the numeric ones belong to the
    /// dataset, not to points or cells, and are not read).
    fn field_data_notes(&self, grid: &Element, notes: &mut Vec<String>) {
        for array in grid
            .child("FieldData")
            .into_iter()
            .flat_map(Element::arrays)
        {
            if let Some(what) = array.attr("type").and_then(not_a_field) {
                notes.push(format!(
                    "field data array {:?} holds {what}, which cannot be a field; skipped",
                    array.attr("Name").unwrap_or("")
                ));
            }
        }
    }

    /// A piece of an UnstructuredGrid: whole, or culled to `views` (culling.rs).
    fn unstructured_piece(&self, piece: &Element, views: &[View]) -> Result<VtkData, String> {
        let n_points: usize = piece.number("NumberOfPoints")?;
        let n_cells: usize = piece.number("NumberOfCells")?;
        let points = if n_points == 0 {
            Floats::F64(Vec::new())
        } else {
            self.points(piece, n_points, !views.is_empty())?
        };
        if !views.is_empty() {
            return self.culled_piece(piece, points, n_cells, views);
        }
        let (connectivity, offsets, types) = if n_cells == 0 {
            (Indices::U32(Vec::new()), vec![0], Vec::new())
        } else {
            let named = |name: &str| cell_array(piece, name);
            let mut offsets: Vec<i64> = self.array(named("offsets")?, Some(n_cells))?;
            offsets.insert(0, 0); // VTK's XML offsets are the cells' ends; the room is there (decode_into_target)
            let connectivity_len = usize::try_from(*offsets.last().expect("n_cells > 0"))
                .map_err(|_| "the last cell offset is negative".to_string())?;
            check_offsets(&offsets, connectivity_len)?;
            let connectivity = self.indices(named("connectivity")?, connectivity_len)?;
            let types: Vec<u8> = self.array(named("types")?, Some(n_cells))?;
            (connectivity, offsets, types)
        };
        let mut notes = Vec::new();
        let point_data = self.fields(piece, "PointData", "point", (n_points, None), &mut notes)?;
        let cell_data = self.fields(piece, "CellData", "cell", (n_cells, None), &mut notes)?;
        Ok(VtkData {
            points,
            cells: Cells::Unstructured {
                connectivity,
                offsets,
                types,
            },
            point_data,
            cell_data,
            notes,
            whole: None,
            whole_types: Vec::new(),
        })
    }

    /// A piece of an UnstructuredGrid culled to `views` as it is read: its `points` first,
    /// then its cells a chunk at a time (the file's pages released after each), then the
    /// kept cells' types and fields and the kept points' fields.
    fn culled_piece(
        &self,
        piece: &Element,
        points: Floats,
        n_cells: usize,
        views: &[View],
    ) -> Result<VtkData, String> {
        let mut cull = CellCull::new(&points, n_cells, views);
        if n_cells > 0 {
            let mut ends = self.chunks::<i64>(cell_array(piece, "offsets")?, Some(n_cells))?;
            let mut connectivity = self.chunks::<i64>(cell_array(piece, "connectivity")?, None)?;
            for _ in (0..n_cells).step_by(CHUNK_CELLS) {
                let ends = ends.next(CHUNK_CELLS)?;
                let last = *ends.last().expect("a chunk has cells");
                // A decrease is push's to name.
                let count = usize::try_from(last - cull.end()).unwrap_or(0);
                cull.push(&points, &ends, &connectivity.next(count)?)?;
                (self.release)();
            }
            if cull.end() as u64 != connectivity.located.n as u64 {
                return Err(format!(
                    "the cell offsets end at {}, the connectivity has {} entries",
                    cull.end(),
                    connectivity.located.n
                ));
            }
        }
        let culled = cull.finish();
        let whole_types: Vec<u8> = if n_cells == 0 {
            Vec::new()
        } else {
            self.array(cell_array(piece, "types")?, Some(n_cells))?
        };
        let mut notes = Vec::new();
        let kept_points = culled.used.iter().filter(|&&u| u).count();
        let kept_cells = culled.keep.iter().filter(|&&k| k).count();
        let point_data = self.fields(
            piece,
            "PointData",
            "point",
            (kept_points, Some(&culled.used)),
            &mut notes,
        )?;
        let cell_data = self.fields(
            piece,
            "CellData",
            "cell",
            (kept_cells, Some(&culled.keep)),
            &mut notes,
        )?;
        Ok(culled.into_data(points, whole_types, point_data, cell_data, notes))
    }

    /// A piece of a StructuredGrid, RectilinearGrid or ImageData (`grid`).
    fn structured_piece(&self, grid: &Element, piece: &Element) -> Result<StructuredPiece, String> {
        let extent: [i64; 6] = piece
            .numbers("Extent")?
            .ok_or("<Piece> has no Extent attribute")?;
        let dims = extent_dims(extent)?;
        let n_points = dims.iter().product::<usize>();
        let n_cells = dims.iter().map(|&d| d.saturating_sub(1)).product::<usize>();
        let points = match grid.name.as_str() {
            "StructuredGrid" => self.points(piece, n_points, false)?,
            "RectilinearGrid" => Floats::F64({
                let arrays: Vec<&Element> = piece
                    .required_child("Coordinates")?
                    .children_named("DataArray")
                    .collect();
                let [x, y, z] = arrays.as_slice() else {
                    return Err(format!(
                        "<Coordinates> has {} DataArrays, not 3",
                        arrays.len()
                    ));
                };
                rectilinear_points(
                    &self.array(x, Some(dims[0]))?,
                    &self.array(y, Some(dims[1]))?,
                    &self.array(z, Some(dims[2]))?,
                )
            }),
            _ => {
                let origin: [f64; 3] = grid.numbers("Origin")?.unwrap_or([0.0; 3]);
                let spacing: [f64; 3] = grid.numbers("Spacing")?.unwrap_or([1.0; 3]);
                let direction: [f64; 9] = grid
                    .numbers("Direction")?
                    .unwrap_or([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
                Floats::F64(image_points(extent, origin, spacing, direction)?)
            }
        };
        let mut notes = Vec::new();
        let point_data = self.fields(piece, "PointData", "point", (n_points, None), &mut notes)?;
        let cell_data = self.fields(piece, "CellData", "cell", (n_cells, None), &mut notes)?;
        Ok(StructuredPiece {
            extent,
            data: VtkData {
                points,
                cells: Cells::Structured { dims },
                point_data,
                cell_data,
                notes,
                whole: None,
                whole_types: Vec::new(),
            },
        })
    }
}

/// The DataArray `name` of a piece's <Cells>.
fn cell_array<'e>(piece: &'e Element, name: &str) -> Result<&'e Element, String> {
    piece
        .required_child("Cells")?
        .children_named("DataArray")
        .find(|a| a.attr("Name") == Some(name))
        .ok_or_else(|| format!("<Cells> has no {name} DataArray"))
}

/// The dataset types of VTKFile's `type` (serial and parallel), for messages.
const SERIAL_TYPES: [&str; 4] = [
    "UnstructuredGrid",
    "StructuredGrid",
    "RectilinearGrid",
    "ImageData",
];

/// A file's element tree and how its arrays are stored.
fn open<'a>(
    bytes: &'a [u8],
    release: &'a (dyn Fn() + Sync),
) -> Result<(File<'a>, Element), String> {
    let (root, appended) = parse_tree(bytes)?;
    if root.name != "VTKFile" {
        return Err(format!(
            "the root element is <{}>, not <VTKFile>",
            root.name
        ));
    }
    let order = match root.attr("byte_order") {
        None | Some("LittleEndian") => ByteOrder::Little,
        Some("BigEndian") => ByteOrder::Big,
        Some(other) => {
            return Err(format!(
                "byte_order {other:?} is neither LittleEndian nor BigEndian"
            ))
        }
    };
    let encoding = Encoding {
        header: HeaderType::from_attribute(root.attr("header_type"))?,
        order,
        compressor: Compressor::from_attribute(root.attr("compressor"))?,
    };
    Ok((
        File {
            bytes,
            encoding,
            appended,
            release,
        },
        root,
    ))
}

/// The dataset of a file's `bytes`, its unstructured cells culled to `views` if any.
pub fn read(
    bytes: &[u8],
    path: &Path,
    views: &[View],
    release: &(dyn Fn() + Sync),
) -> Result<VtkData, String> {
    let (file, root) = open(bytes, release)?;
    let kind = root.required("type")?;
    let grid = root.required_child(kind)?;
    let mut data = match kind.strip_prefix('P') {
        Some(serial) if SERIAL_TYPES.contains(&serial) => read_parallel(grid, serial, path, views)?,
        _ if kind == "UnstructuredGrid" => {
            let pieces: Vec<VtkData> = grid
                .children_named("Piece")
                .map(|p| file.unstructured_piece(p, views))
                .collect::<Result<_, _>>()?;
            if pieces.is_empty() {
                return Err("<UnstructuredGrid> has no <Piece>".into());
            }
            merge_unstructured(pieces)
        }
        _ if SERIAL_TYPES.contains(&kind) => {
            let pieces: Vec<StructuredPiece> = grid
                .children_named("Piece")
                .map(|p| file.structured_piece(grid, p))
                .collect::<Result<_, _>>()?;
            let whole = match grid.numbers("WholeExtent")? {
                Some(whole) => whole,
                None => {
                    pieces
                        .first()
                        .ok_or_else(|| format!("<{kind}> has no <Piece>"))?
                        .extent
                }
            };
            assemble_structured(whole, pieces)?
        }
        _ if kind == "PolyData" => {
            return Err(
                "a VTK PolyData file holds surfaces, lines and points only, no volume cells".into(),
            )
        }
        _ => {
            return Err(format!(
                "VTK XML type {kind:?} is not read here (read: {}, and their parallel P- files)",
                SERIAL_TYPES.join(", ")
            ))
        }
    };
    let mut notes = Vec::new();
    file.field_data_notes(grid, &mut notes);
    notes.append(&mut data.notes);
    data.notes = notes;
    Ok(data)
}

/// A parallel file (PUnstructuredGrid, ...): its piece files, read and joined.
fn read_parallel(
    grid: &Element,
    serial: &str,
    path: &Path,
    views: &[View],
) -> Result<VtkData, String> {
    let folder = path.parent().unwrap_or(Path::new("."));
    let sources: Vec<&str> = grid
        .children_named("Piece")
        .map(|p| p.required("Source"))
        .collect::<Result<_, _>>()?;
    if sources.is_empty() {
        return Err(format!("<P{serial}> lists no <Piece> files"));
    }
    let mut unstructured = Vec::new();
    let mut structured = Vec::new();
    for source in sources {
        let piece_path = folder.join(source);
        let bytes = FileBytes::open(&piece_path)
            .map_err(|e| format!("cannot read its piece file {} ({e})", piece_path.display()))?;
        let context = |e: String| format!("piece file {}: {e}", piece_path.display());
        let release = || bytes.release();
        let (file, root) = open(bytes.bytes(), &release).map_err(context)?;
        if root.attr("type") != Some(serial) {
            return Err(context(format!(
                "its type is {:?}, the parallel file's pieces are {serial}",
                root.attr("type").unwrap_or("")
            )));
        }
        let piece_grid = root.required_child(serial).map_err(context)?;
        for piece in piece_grid.children_named("Piece") {
            if serial == "UnstructuredGrid" {
                unstructured.push(file.unstructured_piece(piece, views).map_err(context)?);
            } else {
                structured.push(file.structured_piece(piece_grid, piece).map_err(context)?);
            }
        }
    }
    if serial == "UnstructuredGrid" {
        return Ok(merge_unstructured(unstructured));
    }
    let whole = grid
        .numbers("WholeExtent")?
        .ok_or_else(|| format!("<P{serial}> has no WholeExtent attribute"))?;
    assemble_structured(whole, structured)
}
