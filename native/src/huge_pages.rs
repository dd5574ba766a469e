//! The mesh's large arrays in 2 MB pages (issue #27): a step of a large mesh reads its
//! next cell's vertex indices, slots and points at addresses far apart, and in 4 KB pages
//! each of those reads misses the TLB as well as the caches. In 2 MB pages the page walk
//! itself stays cached: 10^8 tetrahedra, 128², one thread, 212 -> 166 ns a step with every
//! array in them (the system set to `always`; docs/BENCHMARKS.md).
//!
//! Linux gives an allocation huge pages only where asked (`madvise`, the usual setting of
//! /sys/kernel/mm/transparent_hugepage/enabled). numpy asks for its own large arrays, so
//! adopted points and cells have them already; the core asks for the arrays it makes.
//! This is advice: a kernel that refuses it (too old for `MADV_COLLAPSE`, before 6.1, or
//! huge pages off) leaves the pages as they are and the mesh renders the same.

/// The size of a huge page on x86-64 and most aarch64 kernels; a smaller array gains little.
const HUGE_PAGE: usize = 2 << 20;

/// Asks for the whole 2 MB pages inside `entries` to be huge pages, at once (they are
/// written already, so `MADV_COLLAPSE` moves them there instead of leaving it to the
/// kernel's background scan, which takes minutes for a gigabyte).
pub fn advise<T>(entries: &[T]) {
    let start = entries.as_ptr() as usize;
    let end = start + std::mem::size_of_val(entries);
    let (first, last) = (
        start.next_multiple_of(HUGE_PAGE),
        end / HUGE_PAGE * HUGE_PAGE,
    );
    if last > first {
        collapse(first, last - first);
    }
}

#[cfg(target_os = "linux")]
fn collapse(address: usize, len: usize) {
    let address = address as *mut libc::c_void;
    // SAFETY: [address, address + len) lies inside one live allocation (the caller's
    // slice); both calls change only how it is paged, never its contents. Their errors are
    // refusals of advice, and ignored.
    unsafe {
        libc::madvise(address, len, libc::MADV_HUGEPAGE);
        libc::madvise(address, len, libc::MADV_COLLAPSE);
    }
}

#[cfg(not(target_os = "linux"))]
fn collapse(_address: usize, _len: usize) {}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    /// The kB of huge pages /proc/self/smaps lists for the mapping holding `address`.
    fn huge_kb_at(address: usize) -> Option<u64> {
        let smaps = std::fs::read_to_string("/proc/self/smaps").ok()?;
        let mut inside = false;
        for line in smaps.lines() {
            if let Some((range, _)) = line.split_once(' ').filter(|(r, _)| r.contains('-')) {
                let (lo, hi) = range.split_once('-')?;
                let (lo, hi) = (usize::from_str_radix(lo, 16), usize::from_str_radix(hi, 16));
                inside = matches!((lo, hi), (Ok(lo), Ok(hi)) if (lo..hi).contains(&address));
            } else if let Some(kb) = line.strip_prefix("AnonHugePages:").filter(|_| inside) {
                return kb.trim().trim_end_matches("kB").trim().parse().ok();
            }
        }
        None
    }

    #[test]
    fn a_written_array_is_moved_into_huge_pages() {
        let setting = std::fs::read_to_string("/sys/kernel/mm/transparent_hugepage/enabled");
        if !setting.is_ok_and(|s| s.contains("[madvise]") || s.contains("[always]")) {
            eprintln!("skipped: this kernel gives no transparent huge pages");
            return;
        }
        // 16 MB written in 4 KB pages: at least six whole 2 MB pages lie inside it.
        let v = vec![7u32; 4 << 20];
        advise(&v);
        let kb = huge_kb_at(v.as_ptr() as usize + v.len() * 2).expect("the array's mapping");
        assert!(kb >= 6 * 2048, "{kb} kB of huge pages");
        assert!(v.iter().all(|&x| x == 7), "the contents kept");
    }
}
