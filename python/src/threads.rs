//! `threads=`: a rayon pool of that many threads, owned by the object that was given it, so that
//! its calls run on exactly those threads whatever the process's global pool (which serves
//! `threads=None`: `RAYON_NUM_THREADS`, or one thread per core).

use pyo3::PyResult;
use pyo3::exceptions::PyValueError;
use std::sync::Arc;

/// The pool of a `threads=` argument (`None`: the global pool).
#[derive(Clone, Default)]
pub struct Threads(Option<Arc<rayon::ThreadPool>>);

impl Threads {
    pub fn new(threads: Option<usize>) -> PyResult<Threads> {
        match threads {
            None => Ok(Threads(None)),
            Some(0) => Err(PyValueError::new_err(
                "threads: must be at least 1 (or None for all cores)",
            )),
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .thread_name(|i| format!("ksph-{i}"))
                .build()
                .map(|p| Threads(Some(Arc::new(p))))
                .map_err(|e| PyValueError::new_err(format!("threads: cannot start {n} threads: {e}"))),
        }
    }

    /// Runs `f` on the pool (its rayon calls use the pool's threads).
    pub fn run<T: Send>(&self, f: impl FnOnce() -> T + Send) -> T {
        match &self.0 {
            Some(pool) => pool.install(f),
            None => f(),
        }
    }

    /// The pool's size, `None` for the global pool.
    pub fn count(&self) -> Option<usize> {
        self.0.as_ref().map(|p| p.current_num_threads())
    }
}
