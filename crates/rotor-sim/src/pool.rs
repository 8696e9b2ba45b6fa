//! Buffers of dropped modes, kept per thread for the next ones: a sweep
//! builds the same number of eigenvectors and displacements at every
//! point, so with these it allocates almost none.

use faer::c64;

/// Most complex buffers kept per thread.
const SPARE_MAX: usize = 256;

/// Most real buffers kept per thread.
const SPARE_LISTS: usize = 16;

thread_local! {
    /// Emptied vector and displacement buffers.
    static SPARE: std::cell::RefCell<Vec<Vec<c64>>> = const { std::cell::RefCell::new(Vec::new()) };
    /// Emptied mass and whitening buffers.
    static SPARE_REAL: std::cell::RefCell<Vec<Vec<f64>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Keep the buffer `b` (emptied) for [`spare_buffer`].
pub(crate) fn recycle_buffer(mut b: Vec<c64>) {
    SPARE.with(|s| {
        let mut s = s.borrow_mut();
        if s.len() < SPARE_MAX && b.capacity() > 0 {
            b.clear();
            s.push(b);
        }
    });
}

/// An empty buffer, with the capacity of a recycled one when there is one.
pub(crate) fn spare_buffer() -> Vec<c64> {
    SPARE.with(|s| s.borrow_mut().pop()).unwrap_or_default()
}

/// Keep the real buffer `b` (emptied) for [`spare_copy`].
pub(crate) fn recycle_real(mut b: Vec<f64>) {
    SPARE_REAL.with(|s| {
        let mut s = s.borrow_mut();
        if s.len() < SPARE_LISTS && b.capacity() > 0 {
            b.clear();
            s.push(b);
        }
    });
}

/// A copy of `x` in a recycled buffer when there is one.
pub(crate) fn spare_copy(x: &[f64]) -> Vec<f64> {
    let mut b = SPARE_REAL
        .with(|s| s.borrow_mut().pop())
        .unwrap_or_default();
    b.extend_from_slice(x);
    b
}
