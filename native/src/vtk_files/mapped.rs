//! A file's bytes for the readers. The file is mapped into memory (on unix) and, after
//! each array of a whole read or each chunk of cells of a culled one (culling.rs), the
//! pages read are let go (`release`): they come back from the page cache if read again, so
//! the read holds one array or chunk of the file, not the whole of it beside the arrays it
//! returns (issue 27: a 10^8-tetrahedron file's 0.8 GB of zlib blocks were a third of its
//! mesh's structures). Elsewhere the file is read into memory.

use std::path::Path;

pub struct FileBytes {
    #[cfg(unix)]
    mapped: Option<Mapping>,
    read: Vec<u8>,
}

impl FileBytes {
    /// The file at `path`, mapped where the platform can.
    pub fn open(path: &Path) -> std::io::Result<FileBytes> {
        #[cfg(unix)]
        {
            let file = std::fs::File::open(path)?;
            let len = usize::try_from(file.metadata()?.len()).map_err(std::io::Error::other)?;
            if len > 0 {
                return Ok(FileBytes {
                    mapped: Some(Mapping::of(&file, len)?),
                    read: Vec::new(),
                });
            }
        }
        Ok(FileBytes {
            #[cfg(unix)]
            mapped: None,
            read: std::fs::read(path)?,
        })
    }

    pub fn bytes(&self) -> &[u8] {
        #[cfg(unix)]
        if let Some(mapping) = &self.mapped {
            return mapping.bytes();
        }
        &self.read
    }

    /// Lets go of the mapped pages read so far (nothing for a file read into memory).
    pub fn release(&self) {
        #[cfg(unix)]
        if let Some(mapping) = &self.mapped {
            mapping.release();
        }
    }
}

/// A read-only private mapping of a whole file.
#[cfg(unix)]
struct Mapping {
    ptr: *mut libc::c_void,
    len: usize,
}

// SAFETY: the mapping is read only and owned by this value; its pages may be read from
// any thread.
#[cfg(unix)]
unsafe impl Send for Mapping {}
#[cfg(unix)]
unsafe impl Sync for Mapping {}

#[cfg(unix)]
impl Mapping {
    fn of(file: &std::fs::File, len: usize) -> std::io::Result<Mapping> {
        use std::os::fd::AsRawFd;
        // SAFETY: a new mapping of `len` bytes of an open file, checked for failure.
        let ptr = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                len,
                libc::PROT_READ,
                libc::MAP_PRIVATE,
                file.as_raw_fd(),
                0,
            )
        };
        if ptr == libc::MAP_FAILED {
            return Err(std::io::Error::last_os_error());
        }
        Ok(Mapping { ptr, len })
    }

    fn bytes(&self) -> &[u8] {
        // SAFETY: the mapping holds `len` readable bytes while it lives. (A file another
        // program shortens while it is read ends the process with SIGBUS, as any mapped
        // read does: the price of not holding the file beside its arrays.)
        unsafe { std::slice::from_raw_parts(self.ptr.cast::<u8>(), self.len) }
    }

    fn release(&self) {
        // SAFETY: MADV_DONTNEED on a read-only private file mapping drops its resident
        // pages only; a later read of them reads the file again, unchanged.
        unsafe { libc::madvise(self.ptr, self.len, libc::MADV_DONTNEED) };
    }
}

#[cfg(unix)]
impl Drop for Mapping {
    fn drop(&mut self) {
        // SAFETY: the mapping made in `of`, unmapped once.
        unsafe { libc::munmap(self.ptr, self.len) };
    }
}
