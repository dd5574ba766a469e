//! VTK XML's compressed arrays (the vtkZLib/vtkLZ4/vtkLZMADataCompressor of the file's
//! `compressor` attribute): the data is cut into blocks of `block_size` uncompressed
//! bytes, each compressed on its own, after a header of
//! `[number of blocks, block size, size of the last block (0: a full one), compressed size of each block]`.
//! Blocks are independent, so they are inflated in parallel, each straight into its place
//! in the array (and, in base64 files, each decoded from its own characters: the
//! compressed array is never whole in memory).

use std::borrow::Cow;
use std::ops::Range;

use rayon::prelude::*;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Compressor {
    None,
    Zlib,
    Lz4,
    /// vtkLZMADataCompressor writes each block as an .xz stream (lzma_easy_buffer_encode).
    Lzma,
}

impl Compressor {
    /// The compressor of a `compressor` attribute (absent: none).
    pub fn from_attribute(name: Option<&str>) -> Result<Compressor, String> {
        match name {
            None | Some("") => Ok(Compressor::None),
            Some("vtkZLibDataCompressor") => Ok(Compressor::Zlib),
            Some("vtkLZ4DataCompressor") => Ok(Compressor::Lz4),
            Some("vtkLZMADataCompressor") => Ok(Compressor::Lzma),
            Some(other) => Err(format!(
                "unknown compressor {other:?} (VTK writes vtkZLibDataCompressor, vtkLZ4DataCompressor or vtkLZMADataCompressor)"
            )),
        }
    }

    /// Inflates one block into `out`, which it must fill exactly.
    fn inflate(self, input: &[u8], out: &mut [u8]) -> Result<(), String> {
        let written = match self {
            Compressor::None => unreachable!("uncompressed arrays have no blocks"),
            Compressor::Zlib => {
                let mut z = flate2::Decompress::new(true);
                let status = z
                    .decompress(input, out, flate2::FlushDecompress::Finish)
                    .map_err(|e| format!("zlib: {e}"))?;
                if status != flate2::Status::StreamEnd {
                    return Err(
                        "zlib: the block inflates to more or fewer bytes than the header says"
                            .into(),
                    );
                }
                z.total_out() as usize
            }
            Compressor::Lz4 => {
                lz4_flex::block::decompress_into(input, out).map_err(|e| format!("lz4: {e}"))?
            }
            Compressor::Lzma => {
                let mut cursor = std::io::Cursor::new(&mut *out);
                lzma_rs::xz_decompress(&mut &input[..], &mut cursor)
                    .map_err(|e| format!("lzma: {e}"))?;
                cursor.position() as usize
            }
        };
        if written != out.len() {
            return Err(format!(
                "a block inflates to {written} bytes, the header says {}",
                out.len()
            ));
        }
        Ok(())
    }
}

/// The header of a compressed array.
#[derive(Debug)]
pub struct Blocks {
    pub block_size: usize,
    pub last_size: usize,
    pub compressed_sizes: Vec<usize>,
}

impl Blocks {
    /// From the header's integers: `[n, block size, last size, n compressed sizes]`.
    pub fn from_header(words: &[u64]) -> Result<Blocks, String> {
        let size = |w: u64| usize::try_from(w).map_err(|_| format!("block size {w} is too large"));
        let [_, block, last] = *words
            .first_chunk::<3>()
            .ok_or("compressed header cut short")?;
        let sizes = &words[3..];
        let blocks = Blocks {
            block_size: size(block)?,
            last_size: size(last)?,
            compressed_sizes: sizes.iter().map(|&w| size(w)).collect::<Result<_, _>>()?,
        };
        if blocks.last_size > blocks.block_size
            || (blocks.block_size == 0 && !blocks.compressed_sizes.is_empty())
        {
            return Err(format!(
                "compressed header has blocks of {} bytes, the last of {}",
                blocks.block_size, blocks.last_size
            ));
        }
        Ok(blocks)
    }

    /// The array's uncompressed size in bytes.
    pub fn uncompressed_len(&self) -> Result<usize, String> {
        let n = self.compressed_sizes.len();
        if n == 0 {
            return Ok(0);
        }
        let last = if self.last_size == 0 {
            self.block_size
        } else {
            self.last_size
        };
        (n - 1)
            .checked_mul(self.block_size)
            .and_then(|full| full.checked_add(last))
            .ok_or_else(|| "compressed header sizes overflow".to_string())
    }

    /// Inflates the bytes `range` of the array into `out` (as long as `range`): every block
    /// it touches, in parallel, each straight into its place where the range holds it
    /// whole, else through a buffer of its own (the two ends of a chunk of a culled read);
    /// `block(range)` gives the compressed bytes at `range` of the data after the header.
    pub fn inflate<'a>(
        &self,
        compressor: Compressor,
        block: impl Fn(Range<usize>) -> Result<Cow<'a, [u8]>, String> + Sync,
        range: Range<usize>,
        out: &mut [u8],
    ) -> Result<(), String> {
        let size = self.block_size.max(1);
        let len = self.uncompressed_len()?;
        if range.is_empty() {
            return Ok(());
        }
        let mut jobs = Vec::new();
        let (mut rest, mut start) = (out, 0usize);
        for (i, &compressed) in self.compressed_sizes.iter().enumerate() {
            let end = start
                .checked_add(compressed)
                .ok_or("compressed header sizes overflow")?;
            let held = i * size..((i + 1) * size).min(len);
            let wanted = held.start.max(range.start)..held.end.min(range.end);
            if !wanted.is_empty() {
                let (part, tail) = std::mem::take(&mut rest).split_at_mut(wanted.len());
                rest = tail;
                jobs.push((i, start..end, held, wanted, part));
            }
            start = end;
        }
        jobs.into_par_iter()
            .try_for_each(|(i, compressed, held, wanted, part)| {
                let input = block(compressed)?;
                let inflated = if wanted == held {
                    compressor.inflate(&input, part)
                } else {
                    let mut whole = vec![0u8; held.len()];
                    compressor.inflate(&input, &mut whole).map(|()| {
                        part.copy_from_slice(
                            &whole[wanted.start - held.start..wanted.end - held.start],
                        );
                    })
                };
                inflated.map_err(|e| format!("block {i}: {e}"))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Any range of a zlib-compressed array inflates to those bytes of it: whole blocks,
    /// parts of one, and ranges from inside one block to inside another (a culled read's
    /// chunks).
    #[test]
    fn every_range_inflates_to_its_bytes() {
        let data: Vec<u8> = (0..10_000u32).map(|i| (i * 7 % 251) as u8).collect();
        let block_size = 1000;
        let blocks: Vec<Vec<u8>> = data
            .chunks(block_size)
            .map(|block| {
                let mut z = flate2::Compress::new(flate2::Compression::default(), true);
                let mut out = Vec::with_capacity(2 * block.len() + 64);
                z.compress_vec(block, &mut out, flate2::FlushCompress::Finish)
                    .expect("zlib compresses");
                out
            })
            .collect();
        let header = Blocks {
            block_size,
            last_size: 0,
            compressed_sizes: blocks.iter().map(Vec::len).collect(),
        };
        let stream = blocks.concat();
        let block = |range: Range<usize>| Ok(Cow::Borrowed(&stream[range]));
        for range in [
            0..10_000,
            0..1000,
            1000..2000,
            10..20,
            999..1001,
            1500..7250,
            9999..10_000,
            5..5,
        ] {
            let mut out = vec![0u8; range.len()];
            header
                .inflate(Compressor::Zlib, block, range.clone(), &mut out)
                .expect("inflates");
            assert_eq!(out, data[range.clone()], "{range:?}");
        }
    }
}
