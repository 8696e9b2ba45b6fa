//! Buffers of dropped modes, kept per thread for the next ones: a sweep
//! builds the same number of eigenvectors and displacements at every
//! point, so with these it allocates almost none.

use faer::c64;

/// Most complex buffers kept per thread.
const MAX_SPARE_COMPLEX: usize = 256;

/// Most real buffers kept per thread.
const MAX_SPARE_REAL: usize = 16;

thread_local! {
    /// Emptied vector and displacement buffers.
    static SPARE_COMPLEX: std::cell::RefCell<Vec<Vec<c64>>> = const { std::cell::RefCell::new(Vec::new()) };
    /// Emptied mass and whitening buffers.
    static SPARE_REAL: std::cell::RefCell<Vec<Vec<f64>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Keep the buffer `b` (emptied) for [`spare_buffer`].
pub(crate) fn recycle_buffer(mut b: Vec<c64>) {
    crate::with_scratch(&SPARE_COMPLEX, |s| {
        if s.len() < MAX_SPARE_COMPLEX && b.capacity() > 0 {
            b.clear();
            s.push(b);
        }
    });
}

/// An empty buffer, with the capacity of a recycled one when there is one.
pub(crate) fn spare_buffer() -> Vec<c64> {
    crate::with_scratch(&SPARE_COMPLEX, |s| s.pop()).unwrap_or_default()
}

/// Keep the real buffer `b` (emptied) for [`spare_copy`].
pub(crate) fn recycle_real(mut b: Vec<f64>) {
    crate::with_scratch(&SPARE_REAL, |s| {
        if s.len() < MAX_SPARE_REAL && b.capacity() > 0 {
            b.clear();
            s.push(b);
        }
    });
}

/// A copy of `x` in a recycled buffer when there is one.
pub(crate) fn spare_copy(x: &[f64]) -> Vec<f64> {
    let mut b = crate::with_scratch(&SPARE_REAL, |s| s.pop()).unwrap_or_default();
    b.extend_from_slice(x);
    b
}
