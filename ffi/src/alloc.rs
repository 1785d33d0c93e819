//! Fallible allocation: the engine's buffers are reserved with `try_reserve` and its boxes with
//! [`try_box`], so that an allocation failure is `GYROFUSE_OUT_OF_MEMORY` instead of the
//! process abort of `Box::new` and `vec!` (Rust's default allocation-error handler aborts, and
//! stable Rust cannot change it). Sizes are checked before anything is allocated.
#![allow(unsafe_code)] // Reason: `try_box` allocates and initialises a box by hand.

use std::alloc::{Layout, alloc};

/// `v` on the heap, or `None` when the allocation fails.
pub fn try_box<T>(v: T) -> Option<Box<T>> {
    let layout = Layout::new::<T>();
    if layout.size() == 0 {
        return Some(Box::new(v));
    }
    // SAFETY: the layout has a non-zero size.
    let p = unsafe { alloc(layout) }.cast::<T>();
    if p.is_null() {
        return None;
    }
    // SAFETY: `p` is a fresh allocation of `T`'s layout (size and alignment): writing a `T`
    // initialises it, and `Box::from_raw` then owns memory allocated by the global allocator
    // with that layout, which is what `Box<T>` frees.
    unsafe {
        p.write(v);
        Some(Box::from_raw(p))
    }
}

/// `len` zeros, or `None` when `len` elements overflow `isize::MAX` bytes or the allocation
/// fails. Checked before allocating.
pub fn try_zeroed<T: Copy + Default>(len: usize) -> Option<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).ok()?;
    v.resize(len, T::default());
    Some(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_hold_their_value() {
        assert_eq!(*try_box([7u64; 100]).unwrap(), [7u64; 100]);
        assert_eq!(*try_box(()).unwrap(), ());
        assert_eq!(try_zeroed::<f32>(5).unwrap(), [0.0; 5]);
    }

    /// What `vec![0.0f32; 2 * w * h]` did for a huge frame: abort the process. Now `None`.
    #[test]
    #[cfg_attr(miri, ignore = "Miri reports a huge allocation as an error, not as a null pointer")]
    fn a_buffer_too_large_is_refused_not_aborted() {
        assert!(try_zeroed::<f32>(usize::MAX / 2).is_none(), "beyond isize::MAX bytes");
        assert!(try_zeroed::<f32>(1 << 46).is_none(), "256 TiB: more than the address space");
    }
}
