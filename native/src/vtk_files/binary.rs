//! The binary forms of a VTK XML data array (format="binary" inline, or in the
//! AppendedData section, raw or base64): a header of UInt32 or UInt64 integers
//! (`header_type`) in the file's byte order, then the data.
//!
//! Uncompressed: `[byte count]` then the bytes, base64-encoded together. Compressed:
//! the block header (compression.rs), base64-encoded on its own, then the compressed
//! blocks, base64-encoded as a second stream (as vtkXMLWriter writes them).

use std::borrow::Cow;
use std::ops::Range;

use base64::Engine;

use super::compression::{Blocks, Compressor};
use super::data_array::ByteOrder;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum HeaderType {
    UInt32,
    UInt64,
}

impl HeaderType {
    /// The header type of a `header_type` attribute (absent: UInt32, as before VTK 6.2).
    pub fn from_attribute(name: Option<&str>) -> Result<HeaderType, String> {
        match name {
            None | Some("UInt32") => Ok(HeaderType::UInt32),
            Some("UInt64") => Ok(HeaderType::UInt64),
            Some(other) => Err(format!(
                "header_type {other:?} is neither UInt32 nor UInt64"
            )),
        }
    }

    fn size(self) -> usize {
        match self {
            HeaderType::UInt32 => 4,
            HeaderType::UInt64 => 8,
        }
    }
}

/// How a file writes its binary arrays.
#[derive(Clone, Copy, Debug)]
pub struct Encoding {
    pub header: HeaderType,
    pub order: ByteOrder,
    pub compressor: Compressor,
}

/// The compressed blocks after the header: raw bytes, or the base64 characters that encode them.
pub enum BlockData<'a> {
    Raw(&'a [u8]),
    Base64(&'a [u8]),
}

impl<'a> BlockData<'a> {
    /// The compressed bytes at `range`: base64 characters come in groups of 4 for 3 bytes,
    /// so a block is decoded from the groups that hold it.
    fn bytes(&self, range: Range<usize>) -> Result<Cow<'a, [u8]>, String> {
        let truncated = |held: usize| {
            format!(
                "the compressed blocks need {} bytes, the file holds {held} (truncated?)",
                range.end
            )
        };
        match *self {
            BlockData::Raw(bytes) => bytes
                .get(range.clone())
                .map(Cow::Borrowed)
                .ok_or_else(|| truncated(bytes.len())),
            BlockData::Base64(text) => {
                let groups = text
                    .get(range.start / 3 * 4..base64_chars(range.end))
                    .ok_or_else(|| truncated(text.len() / 4 * 3))?;
                let mut decoded = decode_base64(groups)?;
                let skip = range.start % 3;
                if decoded.len() < skip + range.len() {
                    return Err(truncated(range.start + decoded.len()));
                }
                decoded.truncate(skip + range.len());
                decoded.drain(..skip);
                Ok(Cow::Owned(decoded))
            }
        }
    }
}

/// An array's bytes, ready to be written where they belong.
pub enum Payload<'a> {
    Plain(Cow<'a, [u8]>),
    Compressed {
        blocks: Blocks,
        data: BlockData<'a>,
        compressor: Compressor,
    },
}

impl Payload<'_> {
    /// The array's size in bytes.
    pub fn len(&self) -> Result<usize, String> {
        match self {
            Payload::Plain(bytes) => Ok(bytes.len()),
            Payload::Compressed { blocks, .. } => blocks.uncompressed_len(),
        }
    }

    /// Writes the bytes `range` of the array into `out` (as long as `range`): all of them
    /// (`0..len()`), or a chunk of a culled read.
    pub fn fill(&self, range: Range<usize>, out: &mut [u8]) -> Result<(), String> {
        match self {
            Payload::Plain(bytes) => {
                out.copy_from_slice(&bytes[range]);
                Ok(())
            }
            Payload::Compressed {
                blocks,
                data,
                compressor,
            } => blocks.inflate(*compressor, |range| data.bytes(range), range, out),
        }
    }
}

fn header_words(bytes: &[u8], encoding: &Encoding, count: usize) -> Result<Vec<u64>, String> {
    let size = encoding.header.size();
    if bytes.len() < count * size {
        return Err(format!(
            "the array's header needs {} bytes, the file holds {} (truncated?)",
            count * size,
            bytes.len()
        ));
    }
    Ok(bytes[..count * size]
        .chunks_exact(size)
        .map(|c| match (encoding.header, encoding.order) {
            (HeaderType::UInt32, ByteOrder::Little) => {
                u32::from_le_bytes(c.try_into().expect("4 bytes")) as u64
            }
            (HeaderType::UInt32, ByteOrder::Big) => {
                u32::from_be_bytes(c.try_into().expect("4 bytes")) as u64
            }
            (HeaderType::UInt64, ByteOrder::Little) => {
                u64::from_le_bytes(c.try_into().expect("8 bytes"))
            }
            (HeaderType::UInt64, ByteOrder::Big) => {
                u64::from_be_bytes(c.try_into().expect("8 bytes"))
            }
        })
        .collect())
}

fn length(word: u64) -> Result<usize, String> {
    usize::try_from(word).map_err(|_| format!("the array's header gives a size of {word} bytes"))
}

/// The array at the start of `bytes` (raw binary: appended raw data).
pub fn raw_payload<'a>(bytes: &'a [u8], encoding: &Encoding) -> Result<Payload<'a>, String> {
    let size = encoding.header.size();
    if encoding.compressor == Compressor::None {
        let n = length(header_words(bytes, encoding, 1)?[0])?;
        let data = bytes.get(size..).and_then(|rest| rest.get(..n));
        let data = data.ok_or_else(|| {
            format!(
                "the array's header says {n} bytes, the file holds {} (truncated?)",
                bytes.len().saturating_sub(size)
            )
        })?;
        return Ok(Payload::Plain(Cow::Borrowed(data)));
    }
    let blocks = read_blocks(|count| header_words(bytes, encoding, count))?;
    let start = (3 + blocks.compressed_sizes.len()) * size;
    compressed(blocks, BlockData::Raw(&bytes[start..]), encoding.compressor)
}

/// The block header, read in two steps: its first three words say how many follow.
fn read_blocks(mut words: impl FnMut(usize) -> Result<Vec<u64>, String>) -> Result<Blocks, String> {
    let n = words(3)?[0];
    let n = usize::try_from(n)
        .ok()
        .filter(|&n| n < usize::MAX / 16)
        .ok_or_else(|| format!("the array's header gives {n} compressed blocks"))?;
    Blocks::from_header(&words(3 + n)?)
}

/// The number of base64 characters that encode `n` bytes (padded).
fn base64_chars(n: usize) -> usize {
    n.div_ceil(3) * 4
}

fn decode_base64(text: &[u8]) -> Result<Vec<u8>, String> {
    base64::engine::general_purpose::STANDARD
        .decode(text)
        .map_err(|e| format!("bad base64 data: {e}"))
}

fn base64_prefix(text: &[u8], chars: usize) -> Result<Vec<u8>, String> {
    let part = text.get(..chars).ok_or_else(|| {
        format!(
            "the base64 data ends after {} characters, {chars} needed (truncated?)",
            text.len()
        )
    })?;
    decode_base64(part)
}

/// The array at the start of `text`, base64 (inline binary data, which `text` holds
/// whole, or appended base64 data, which runs on into the next arrays).
pub fn base64_payload<'a>(text: &'a [u8], encoding: &Encoding) -> Result<Payload<'a>, String> {
    let text = text.trim_ascii_start();
    let size = encoding.header.size();
    if encoding.compressor == Compressor::None {
        let head = base64_prefix(text, base64_chars(size))?;
        let n = length(header_words(&head, encoding, 1)?[0])?;
        if n > text.len() {
            return Err(format!(
                "the array's header says {n} bytes, the base64 data holds fewer (truncated?)"
            ));
        }
        let mut bytes = base64_prefix(text, base64_chars(size.saturating_add(n)))?;
        if bytes.len() < size + n {
            return Err(format!(
                "the array's header says {n} bytes, the base64 data holds {} (truncated?)",
                bytes.len().saturating_sub(size)
            ));
        }
        bytes.truncate(size + n);
        bytes.drain(..size);
        return Ok(Payload::Plain(Cow::Owned(bytes)));
    }
    let blocks = read_blocks(|count| {
        header_words(
            &base64_prefix(text, base64_chars(count * size))?,
            encoding,
            count,
        )
    })?;
    let header_chars = base64_chars((3 + blocks.compressed_sizes.len()) * size);
    let data = text
        .get(header_chars..)
        .unwrap_or_default()
        .trim_ascii_start();
    compressed(blocks, BlockData::Base64(data), encoding.compressor)
}

/// A compressed payload whose blocks the file holds (their sizes are the header's word).
fn compressed<'a>(
    blocks: Blocks,
    data: BlockData<'a>,
    compressor: Compressor,
) -> Result<Payload<'a>, String> {
    let held = match data {
        BlockData::Raw(bytes) => bytes.len(),
        BlockData::Base64(text) => text.len() / 4 * 3,
    };
    let needed = blocks
        .compressed_sizes
        .iter()
        .try_fold(0usize, |sum, &s| sum.checked_add(s))
        .filter(|&n| n <= held);
    if needed.is_none() {
        return Err(format!("the compressed blocks' sizes add up to more than the {held} bytes the file holds (truncated?)"));
    }
    Ok(Payload::Compressed {
        blocks,
        data,
        compressor,
    })
}
