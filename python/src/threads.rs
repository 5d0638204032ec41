//! `threads=`: a rayon pool of that many threads, so that the calls of the object given it run on
//! exactly those threads whatever the process's global pool (which serves `threads=None`:
//! `RAYON_NUM_THREADS`, or one thread per core). One pool per size for the whole process,
//! started by the first object that asks for it: starting threads costs milliseconds, which a
//! loop creating approximators should not pay each time.

use pyo3::PyResult;
use pyo3::exceptions::PyValueError;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// The pools started so far, by size.
static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();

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
            Some(n) => {
                let mut pools = POOLS
                    .get_or_init(Default::default)
                    .lock()
                    .unwrap_or_else(|poisoned| poisoned.into_inner());
                if let Some(pool) = pools.get(&n) {
                    return Ok(Threads(Some(pool.clone())));
                }
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .thread_name(move |i| format!("ksph-{n}-{i}"))
                    .build()
                    .map_err(|e| PyValueError::new_err(format!("threads: cannot start {n} threads: {e}")))?;
                let pool = Arc::new(pool);
                pools.insert(n, pool.clone());
                Ok(Threads(Some(pool)))
            }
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
