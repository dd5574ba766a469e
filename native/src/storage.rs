//! Storage of a mesh array that is either the core's own or the caller's, adopted as it is
//! (issue #14): a caller's array already in the core's layout is read in place instead of
//! being copied, so a process holds the grid once, not twice.
//!
//! The core knows nothing of where an adopted array lives: the caller hands over any
//! read-only slice that stays alive and unchanged as long as the mesh does.

use std::ops::Deref;

/// A caller's array, kept alive and read-only by whatever holds it.
pub type Adopted<T> = Box<dyn Deref<Target = [T]> + Send + Sync>;

pub enum Storage<T: 'static> {
    Owned(Vec<T>),
    Adopted(Adopted<T>),
}

impl<T: Clone + 'static> Storage<T> {
    /// The entries to write into: an adopted array is copied first (copy-on-write), so the
    /// caller's array is never modified.
    pub fn to_mut(&mut self) -> &mut [T] {
        if let Storage::Adopted(a) = self {
            *self = Storage::Owned(a.to_vec());
        }
        match self {
            Storage::Owned(v) => v,
            Storage::Adopted(_) => unreachable!("made owned above"),
        }
    }

    pub fn is_adopted(&self) -> bool {
        matches!(self, Storage::Adopted(_))
    }
}

impl<T: 'static> Deref for Storage<T> {
    type Target = [T];

    #[inline]
    fn deref(&self) -> &[T] {
        match self {
            Storage::Owned(v) => v,
            Storage::Adopted(a) => a,
        }
    }
}
