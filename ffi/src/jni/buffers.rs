//! Direct `java.nio` buffers as Rust slices, without copying: the address and capacity come
//! from JNI and are checked (a buffer that is not direct has no address; the address must be
//! aligned for the element; the byte size must fit `isize`) before the one `unsafe` step that
//! makes the slice. The slice lives no longer than the local reference to the buffer, which
//! keeps the buffer (and its memory, which the GC never moves) alive for the native call.
//! A buffer that is not direct or is misaligned is `GYROFUSE_BAD_BUFFER`, as are two buffers
//! of one call that overlap ([`Region::overlaps`], checked by the caller); a capacity whose
//! byte size overflows is `GYROFUSE_BAD_LENGTH`.
//!
//! Not checked here: read-only buffers (JNI cannot tell; `GyroFuse.java` refuses them before
//! the native call, with `GYROFUSE_BAD_BUFFER` too) and byte order (also `GyroFuse.java`).
//! Java code touching the same buffer from another thread during the call is a data race the
//! caller must avoid, as with any buffer handed to native code.
#![allow(unsafe_code)] // Reason: a checked direct-buffer address and capacity become a slice.

use jni::Env;
use jni::objects::JByteBuffer;

use super::policy::Error;
use crate::result::gyrofuse_result::*;

/// Any `java.nio.Buffer` (`FloatBuffer`, `ByteBuffer`, ...): JNI's direct-buffer functions take
/// every kind, jni-rs names the type after `ByteBuffer`. The capacity JNI reports is in
/// elements of the buffer's own type.
pub type JBuffer<'local> = JByteBuffer<'local>;

/// A checked memory region: start address and length in elements.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Region {
    /// First byte.
    pub address: usize,
    /// Elements of `size` bytes.
    pub len: usize,
    /// Bytes per element.
    pub size: usize,
}

impl Region {
    /// The region of `len` elements of type `T` at `address`, if that can be a Rust slice.
    pub fn new<T>(address: usize, len: usize, name: &str) -> Result<Self, Error> {
        let size = size_of::<T>();
        if address == 0 {
            return Err(Error::detail(
                GYROFUSE_BAD_BUFFER,
                format!("{name} is not a direct buffer"),
            ));
        }
        if !address.is_multiple_of(align_of::<T>()) {
            return Err(Error::detail(
                GYROFUSE_BAD_BUFFER,
                format!("{name} is not aligned for its elements"),
            ));
        }
        let fits = len
            .checked_mul(size)
            .and_then(|b| b.checked_add(address))
            .is_some_and(|_| len * size <= isize::MAX as usize);
        if !fits {
            return Err(Error::detail(GYROFUSE_BAD_LENGTH, format!("{name}'s capacity overflows")));
        }
        Ok(Self { address, len, size })
    }

    /// Whether the two regions share a byte.
    pub fn overlaps(&self, other: &Self) -> bool {
        let end = |r: &Self| r.address + r.len * r.size;
        self.len > 0 && other.len > 0 && self.address < end(other) && other.address < end(self)
    }
}

/// The region of direct buffer `buf` holding `T`s.
pub fn region<T>(env: &Env<'_>, buf: &JBuffer<'_>, name: &str) -> Result<Region, Error> {
    if buf.is_null() {
        return Err(Error::detail(GYROFUSE_NULL_POINTER, format!("{name} is null")));
    }
    // A buffer that is not direct: JNI returns NULL, jni-rs an error; both say "not direct".
    let address = env.get_direct_buffer_address(buf).map_or(0, |p| p as usize);
    if address == 0 {
        return Region::new::<T>(0, 0, name);
    }
    let capacity = env.get_direct_buffer_capacity(buf)?;
    Region::new::<T>(address, capacity, name)
}

/// The direct buffer `buf`'s `T`s, to read.
pub fn slice<'b, T>(env: &Env<'_>, buf: &'b JBuffer<'_>, name: &str) -> Result<&'b [T], Error> {
    let r = region::<T>(env, buf, name)?;
    // SAFETY: `r` is the non-NULL, aligned memory of a live direct buffer holding `r.len`
    // elements (JNI's capacity), of at most isize::MAX bytes; `T` is a plain number type for
    // which any bits are a value. The borrow of `buf` bounds the slice's life.
    Ok(unsafe { std::slice::from_raw_parts(r.address as *const T, r.len) })
}

/// The direct buffer `buf`'s `T`s, to write. The caller must not hold another slice of the
/// same memory (see [`Region::overlaps`]).
#[allow(clippy::mut_from_ref)] // The memory is the Java buffer's, not the reference's.
pub fn slice_mut<'b, T>(
    env: &Env<'_>,
    buf: &'b JBuffer<'_>,
    name: &str,
) -> Result<&'b mut [T], Error> {
    let r = region::<T>(env, buf, name)?;
    // SAFETY: as in `slice`; GyroFuse.java refused a read-only buffer, and no other Rust
    // reference to this memory exists during the call (the caller checked overlaps).
    Ok(unsafe { std::slice::from_raw_parts_mut(r.address as *mut T, r.len) })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn code(e: Error) -> crate::result::gyrofuse_result {
        match e {
            Error::Gyro(c, _) => c,
            Error::Jni(e) => panic!("{e}"),
        }
    }

    #[test]
    fn regions_are_checked() {
        assert_eq!(code(Region::new::<f32>(0, 10, "out").unwrap_err()), GYROFUSE_BAD_BUFFER);
        assert_eq!(code(Region::new::<f32>(0x1002, 10, "out").unwrap_err()), GYROFUSE_BAD_BUFFER);
        assert_eq!(
            code(Region::new::<f32>(0x1000, usize::MAX / 2, "out").unwrap_err()),
            GYROFUSE_BAD_LENGTH
        );
        assert_eq!(
            Region::new::<f32>(0x1000, 10, "out").unwrap(),
            Region { address: 0x1000, len: 10, size: 4 }
        );
        assert!(Region::new::<u8>(0x1001, 3, "src").is_ok());
    }

    #[test]
    fn overlap() {
        let r = |a, n| Region::new::<u8>(a, n, "b").unwrap();
        assert!(r(100, 10).overlaps(&r(109, 1)));
        assert!(r(109, 1).overlaps(&r(100, 10)));
        assert!(!r(100, 10).overlaps(&r(110, 5)));
        assert!(!r(100, 0).overlaps(&r(100, 5)));
    }
}
