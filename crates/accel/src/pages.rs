//! Large arrays in transparent huge pages, for the arrays a walk reads at random: the
//! nodes and leaf blocks of a big structure; and for the big arrays a build writes once,
//! whose first touch is a page fault per 4 KiB page (on the development VM, writing one
//! byte per page of a fresh 64 MiB mapping took 58–65 ms in 4 KiB pages and 7.7 ms in
//! huge pages, against 5–6 ms for a `memset` of the same memory once it is mapped).
//!
//! A walk through a structure larger than the caches touches a different page at almost
//! every node. The dragon's 8-wide BVH spans 67 MB: 16,000 pages of 4 KiB, far more than
//! the second-level TLB maps, so nearly every node visit also walks the page table (and,
//! in a virtual machine, the host's too). In 2 MiB pages the same array spans 34. Linux
//! backs an anonymous range with huge pages where the program marks it `MADV_HUGEPAGE`
//! (madvise(2); the kernel's admin guide, "Transparent Hugepage Support"; docs/references.md,
//! "Linux THP"), and many systems set transparent huge pages to `madvise`, i.e. only
//! there. So the builder asks for the vector's memory first, marks the whole 2 MiB pages
//! inside it, and only then writes it: the pages are faulted in huge, with no copy.

/// A vector with room for `n` items whose memory, where `huge` is asked for and the
/// system has transparent huge pages, is marked for them before anything is written.
pub(crate) fn with_capacity<T>(n: usize, huge: bool) -> Vec<T> {
    let v = Vec::with_capacity(n);
    if huge {
        advise(&v);
    }
    v
}

/// Marks the whole huge pages inside `v`'s allocation (used or not) `MADV_HUGEPAGE`.
#[cfg(target_os = "linux")]
fn advise<T>(v: &Vec<T>) {
    #![allow(unsafe_code, reason = "madvise on the vector's own allocation; see the SAFETY comment")]
    const HUGE_PAGE: usize = 2 << 20;
    let (start, bytes) = (v.as_ptr() as usize, v.capacity() * size_of::<T>());
    let (first, end) = (start.next_multiple_of(HUGE_PAGE), (start + bytes) / HUGE_PAGE * HUGE_PAGE);
    if end > first {
        // SAFETY: [first, end) lies inside the vector's allocation, starts on a page
        // boundary, and madvise only tells the kernel how to back it (no byte changes; a
        // kernel without transparent huge pages fails the call and keeps small pages).
        unsafe {
            libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise<T>(_v: &Vec<T>) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_advised_vector_is_an_ordinary_vector() {
        for huge in [false, true] {
            let mut v: Vec<[u64; 4]> = with_capacity(100_000, huge);
            assert!(v.capacity() >= 100_000 && v.is_empty());
            v.extend((0..100_000u64).map(|i| [i, i * 3, !i, i ^ 0x55]));
            assert!(v.iter().enumerate().all(|(i, x)| x[0] == i as u64 && x[2] == !(i as u64)));
            v.push([0; 4]);
            assert_eq!(v.len(), 100_001);
        }
        let small: Vec<u8> = with_capacity(10, true);
        assert!(small.capacity() >= 10);
    }
}
