//! Result arrays whose memory is used again. A new result column pays for its memory at
//! its first writes: the kernel hands out and zeroes a page at each first touch. On the
//! bunny's 2^20 primary rays (20 bytes of results a ray) that was a quarter of
//! `intersect`'s time, and on cheap rays the query cannot hide it.
//!
//! So the columns of `intersect` and `occluded` are NumPy arrays over Rust vectors, each
//! owned by a [`ResultBuffer`] set as the array's base object. When NumPy frees the array,
//! the vector goes back to a shelf, and a later call whose columns fit takes it from there
//! instead of new memory: a loop of calls, or a benchmark, touches the same pages again.
//! The shelf keeps at most [`SHELF_BUFFERS`] vectors of at most [`SHELF_BYTES`] in all (the
//! columns of one `intersect` of 12 million rays): memory the caller already had in use,
//! never more. A vector is taken for a call of `n` values only if it holds between `n` and
//! `2n`, so a small call does not pin a large vector.

use numpy::ndarray::ArrayView1;
use numpy::{Element, PyArray1};
use pyo3::prelude::*;
use std::sync::{Mutex, PoisonError};

/// At most this many vectors wait on the shelf: the four columns of two `intersect` calls.
const SHELF_BUFFERS: usize = 8;

/// At most this many bytes wait on the shelf.
const SHELF_BYTES: usize = 256 << 20;

/// A vector of one of the element types the queries return.
pub enum Buffer {
    F32(Vec<f32>),
    I64(Vec<i64>),
    Bool(Vec<bool>),
}

impl Buffer {
    fn bytes(&self) -> usize {
        match self {
            Self::F32(v) => v.capacity() * 4,
            Self::I64(v) => v.capacity() * 8,
            Self::Bool(v) => v.capacity(),
        }
    }
}

/// The vectors of freed result arrays, newest last.
static SHELF: Mutex<Vec<Buffer>> = Mutex::new(Vec::new());

/// An element type of the result columns.
pub trait Column: Element + Copy + Default + Send + Sync + 'static {
    /// The vector as a shelf item.
    fn wrap(v: Vec<Self>) -> Buffer;
    /// The vector of a shelf item of this type, or the item back.
    fn unwrap(b: Buffer) -> Result<Vec<Self>, Buffer>;
    /// The capacity of a shelf item of this type (`None` for another type).
    fn capacity(b: &Buffer) -> Option<usize>;
}

macro_rules! column {
    ($t:ty, $variant:ident) => {
        impl Column for $t {
            fn wrap(v: Vec<Self>) -> Buffer {
                Buffer::$variant(v)
            }
            fn unwrap(b: Buffer) -> Result<Vec<Self>, Buffer> {
                match b {
                    Buffer::$variant(v) => Ok(v),
                    other => Err(other),
                }
            }
            fn capacity(b: &Buffer) -> Option<usize> {
                match b {
                    Buffer::$variant(v) => Some(v.capacity()),
                    _ => None,
                }
            }
        }
    };
}
column!(f32, F32);
column!(i64, I64);
column!(bool, Bool);

/// A vector of `n` values, taken from the shelf when one there fits (its old values stay
/// until the caller writes them), else new and zeroed.
pub fn take<T: Column>(n: usize) -> Vec<T> {
    let mut shelf = SHELF.lock().unwrap_or_else(PoisonError::into_inner);
    let fits = |b: &Buffer| T::capacity(b).is_some_and(|c| c >= n && c <= 2 * n);
    let found = if n == 0 { None } else { shelf.iter().rposition(fits) };
    let item = found.map(|i| shelf.remove(i));
    drop(shelf);
    match item.map(T::unwrap) {
        Some(Ok(mut v)) => {
            // Within its capacity: truncated, or the values past its length set.
            v.resize(n, T::default());
            v
        }
        _ => vec![T::default(); n],
    }
}

/// The owner of a result array's vector: the array's base object. Its vector goes to the
/// shelf when NumPy frees the array (and with it this owner).
#[pyclass(frozen, module = "whitted._whitted")]
pub struct ResultBuffer {
    buffer: Option<Buffer>,
}

impl Drop for ResultBuffer {
    fn drop(&mut self) {
        let Some(buffer) = self.buffer.take() else {
            return;
        };
        let mut shelf = SHELF.lock().unwrap_or_else(PoisonError::into_inner);
        shelf.push(buffer);
        // Oldest first out, until the shelf is within its bounds again.
        while shelf.len() > SHELF_BUFFERS || shelf.iter().map(Buffer::bytes).sum::<usize>() > SHELF_BYTES {
            shelf.remove(0);
        }
    }
}

/// A NumPy array over `v`, which goes to the shelf when the array is freed.
pub fn array<T: Column>(py: Python<'_>, v: Vec<T>) -> PyResult<Bound<'_, PyArray1<T>>> {
    let (ptr, len) = (v.as_ptr(), v.len());
    let owner = Bound::new(py, ResultBuffer { buffer: Some(T::wrap(v)) })?;
    // SAFETY: `ptr` and `len` describe the vector's heap memory, which does not move when
    // the vector moves into the owner; the owner never reallocates, reads or drops the
    // vector while it lives, and it lives as long as the array, whose base object it is.
    let view = unsafe { ArrayView1::from_shape_ptr(len, ptr) };
    // SAFETY: as above: the memory behind `view` stays valid and in place until `owner`,
    // the array's base object, is dropped, which NumPy does only after the array.
    Ok(unsafe { PyArray1::borrow_from_array(&view, owner.into_any()) })
}
