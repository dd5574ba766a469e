//! Storage of a mesh array that is either the core's own or the caller's, adopted as it is
//! (issue #14): a caller's array already in the core's layout is read in place instead of
//! being copied, so a process holds the grid once, not twice.
//!
//! The core knows nothing of where an adopted array lives: the caller hands over any
//! read-only slice that stays alive and unchanged as long as the mesh does.

use std::ops::Deref;

use crate::huge_pages;

/// A caller's array, kept alive and read-only by whatever holds it.
pub type Adopted<T> = Box<dyn Deref<Target = [T]> + Send + Sync>;

enum Owner<T: 'static> {
    Owned(Vec<T>),
    Adopted(Adopted<T>),
}

/// The entries and who owns them. The slice is taken once from its owner: every step of
/// every method reads cells and points through it, and an adopted owner's `deref` is a
/// virtual call (through it, `Cells::vertices` took 70M instructions of a 3e5-tet
/// build instead of 30M).
pub struct Storage<T: 'static> {
    data: *const T,
    len: usize,
    owner: Owner<T>,
}

// `data` points into `owner` (a Vec or an adopted array, both `Send + Sync` for `T: Send +
// Sync`), which moves with it and is written only through `to_mut`.
unsafe impl<T: Send + Sync> Send for Storage<T> {}
unsafe impl<T: Send + Sync> Sync for Storage<T> {}

impl<T: Clone + 'static> Storage<T> {
    pub fn owned(v: Vec<T>) -> Storage<T> {
        huge_pages::advise(&v);
        Storage {
            data: v.as_ptr(),
            len: v.len(),
            owner: Owner::Owned(v),
        }
    }

    pub fn adopted(a: Adopted<T>) -> Storage<T> {
        Storage {
            data: a.as_ptr(),
            len: a.len(),
            owner: Owner::Adopted(a),
        }
    }

    /// The entries to write into: an adopted array is copied first (copy-on-write), so the
    /// caller's array is never modified.
    pub fn to_mut(&mut self) -> &mut [T] {
        if let Owner::Adopted(a) = &self.owner {
            *self = Storage::owned(a.to_vec());
        }
        match &mut self.owner {
            Owner::Owned(v) => v,
            Owner::Adopted(_) => unreachable!("made owned above"),
        }
    }

    pub fn is_adopted(&self) -> bool {
        matches!(self.owner, Owner::Adopted(_))
    }
}

impl<T: 'static> Deref for Storage<T> {
    type Target = [T];

    #[inline]
    fn deref(&self) -> &[T] {
        // Taken from the owner, which is alive and unchanged since (see `to_mut`).
        unsafe { std::slice::from_raw_parts(self.data, self.len) }
    }
}
