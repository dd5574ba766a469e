//! VTK files on arbitrary bytes (issue #16): whatever a file holds, `read_vtk_bytes`
//! returns an error or a dataset; it never panics, hangs or reads out of bounds. A dataset
//! it returns is consistent: offsets cut the connectivity into the cells, every field has
//! one tuple per point or cell.
//!
//! The seeds (seeds/vtk_files) are small files VTK's writers made in each form (legacy
//! ASCII and binary, XML ascii, inline base64, appended raw and base64, zlib, lz4 and
//! lzma), for the fuzzer to damage.
//!
//!     cargo +nightly fuzz run vtk_files seeds/vtk_files

#![no_main]

use std::path::Path;

use cellcast_core::{read_vtk_bytes, Cells};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|bytes: &[u8]| {
    let Ok(data) = read_vtk_bytes(bytes, Path::new("fuzzed.vtu")) else {
        return;
    };
    assert_eq!(data.points.len() % 3, 0);
    if let Cells::Unstructured {
        connectivity,
        offsets,
        types,
    } = &data.cells
    {
        assert_eq!(offsets.len(), types.len() + 1);
        assert_eq!(offsets[0], 0);
        assert!(offsets.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(*offsets.last().unwrap() as usize, connectivity.len());
    }
    for field in &data.point_data {
        assert_eq!(field.values.len(), field.components * data.n_points());
    }
    for field in &data.cell_data {
        assert_eq!(field.values.len(), field.components * data.n_cells());
    }
});
