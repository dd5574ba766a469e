//! VTK XML's compressed arrays (the vtkZLib/vtkLZ4/vtkLZMADataCompressor of the file's
//! `compressor` attribute): the data is cut into blocks of `block_size` uncompressed
//! bytes, each compressed on its own, after a header of
//! `[number of blocks, block size, size of the last block (0: a full one), compressed size of each block]`.
//! Blocks are independent, so they are inflated in parallel, each straight into its place
//! in the array.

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
                let status = z.decompress(input, out, flate2::FlushDecompress::Finish).map_err(|e| format!("zlib: {e}"))?;
                if status != flate2::Status::StreamEnd {
                    return Err("zlib: the block inflates to more or fewer bytes than the header says".into());
                }
                z.total_out() as usize
            }
            Compressor::Lz4 => lz4_flex::block::decompress_into(input, out).map_err(|e| format!("lz4: {e}"))?,
            Compressor::Lzma => {
                let mut cursor = std::io::Cursor::new(&mut *out);
                lzma_rs::xz_decompress(&mut &input[..], &mut cursor).map_err(|e| format!("lzma: {e}"))?;
                cursor.position() as usize
            }
        };
        if written != out.len() {
            return Err(format!("a block inflates to {written} bytes, the header says {}", out.len()));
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
        let [_, block, last] = *words.first_chunk::<3>().ok_or("compressed header cut short")?;
        let sizes = &words[3..];
        let blocks = Blocks { block_size: size(block)?, last_size: size(last)?, compressed_sizes: sizes.iter().map(|&w| size(w)).collect::<Result<_, _>>()? };
        if blocks.last_size > blocks.block_size || (blocks.block_size == 0 && !blocks.compressed_sizes.is_empty()) {
            return Err(format!("compressed header has blocks of {} bytes, the last of {}", blocks.block_size, blocks.last_size));
        }
        Ok(blocks)
    }

    /// The array's uncompressed size in bytes.
    pub fn uncompressed_len(&self) -> Result<usize, String> {
        let n = self.compressed_sizes.len();
        if n == 0 {
            return Ok(0);
        }
        let last = if self.last_size == 0 { self.block_size } else { self.last_size };
        (n - 1).checked_mul(self.block_size).and_then(|full| full.checked_add(last)).ok_or_else(|| "compressed header sizes overflow".to_string())
    }

    pub fn compressed_len(&self) -> Result<usize, String> {
        self.compressed_sizes.iter().try_fold(0usize, |sum, &s| sum.checked_add(s)).ok_or_else(|| "compressed header sizes overflow".to_string())
    }

    /// Inflates the blocks of `data` (the compressed bytes after the header) into `out`,
    /// which is `uncompressed_len` long.
    pub fn inflate(&self, compressor: Compressor, data: &[u8], out: &mut [u8]) -> Result<(), String> {
        let needed = self.compressed_len()?;
        if data.len() < needed {
            return Err(format!("the compressed blocks need {needed} bytes, the file holds {} (truncated?)", data.len()));
        }
        let mut inputs = Vec::with_capacity(self.compressed_sizes.len());
        let mut start = 0;
        for &size in &self.compressed_sizes {
            inputs.push(&data[start..start + size]);
            start += size;
        }
        out.par_chunks_mut(self.block_size.max(1))
            .zip(inputs.par_iter())
            .enumerate()
            .try_for_each(|(i, (out, input))| compressor.inflate(input, out).map_err(|e| format!("block {i}: {e}")))
    }
}
