//! The vector env's batched output arrays, owned by the env and handed to Python as they are
//! or copied.

use numpy::{PyArray1, PyArray4};
use pyo3::prelude::*;

/// The batched outputs, owned here and handed to Python as they are or copied.
pub(super) struct Buffers {
    pub(super) image: Py<PyArray4<u8>>,
    pub(super) direction: Py<PyArray1<i64>>,
    pub(super) reward: Py<PyArray1<f64>>,
    pub(super) terminated: Py<PyArray1<bool>>,
    pub(super) truncated: Py<PyArray1<bool>>,
}

impl Buffers {
    /// Arrays for `n` envs with images of `shape`, the images left unwritten: for a `step`,
    /// which writes every image before Python sees it (the small arrays are zeroed).
    pub(super) fn for_step(py: Python<'_>, n: usize, shape: (usize, usize)) -> Buffers {
        // SAFETY: numpy allocates the array (memory from C, so its bytes are initialised for
        // Rust, and any byte is a valid `u8`), and it is not shared until returned.
        let image = unsafe { PyArray4::new(py, [n, shape.0, shape.1, 3], false) };
        Buffers {
            image: image.unbind(),
            direction: PyArray1::zeros(py, [n], false).unbind(),
            reward: PyArray1::zeros(py, [n], false).unbind(),
            terminated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            truncated: PyArray1::from_vec(py, vec![false; n]).unbind(),
        }
    }

    /// Whether this object holds the only references to the arrays (the caller dropped the
    /// batch it was given, and no view of them is alive), so that no one can see them change.
    pub(super) fn only_ours(&self, py: Python<'_>) -> bool {
        let count = |p: *mut pyo3::ffi::PyObject| {
            // SAFETY: `p` is a live object (held by `self`) and the GIL is held.
            unsafe { pyo3::ffi::Py_REFCNT(p) }
        };
        count(self.image.bind(py).as_ptr()) == 1
            && count(self.direction.bind(py).as_ptr()) == 1
            && count(self.reward.bind(py).as_ptr()) == 1
            && count(self.terminated.bind(py).as_ptr()) == 1
            && count(self.truncated.bind(py).as_ptr()) == 1
    }

    /// Copies of the arrays.
    pub(super) fn copied(&self, py: Python<'_>) -> PyResult<Buffers> {
        fn copy<T: numpy::Element, D: numpy::ndarray::Dimension>(
            py: Python<'_>,
            a: &Py<numpy::PyArray<T, D>>,
        ) -> PyResult<Py<numpy::PyArray<T, D>>> {
            let c = a.bind(py).call_method0(pyo3::intern!(py, "copy"))?;
            Ok(c.cast_into::<numpy::PyArray<T, D>>()?.unbind())
        }
        Ok(Buffers {
            image: copy(py, &self.image)?,
            direction: copy(py, &self.direction)?,
            reward: copy(py, &self.reward)?,
            terminated: copy(py, &self.terminated)?,
            truncated: copy(py, &self.truncated)?,
        })
    }
}
