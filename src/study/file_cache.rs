//! Parsed input files kept by the SHA-256 of their bytes, so that every case
//! of a sweep, the validator and the model builder share one parse.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// A process-wide map from a file's SHA-256 to its parsed contents.
pub struct FileCache<T>(OnceLock<Mutex<HashMap<String, Arc<T>>>>);

impl<T> FileCache<T> {
    pub const fn new() -> Self {
        FileCache(OnceLock::new())
    }

    fn map(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<T>>> {
        self.0
            .get_or_init(|| Mutex::new(HashMap::new()))
            .lock()
            .expect("the cache lock is never poisoned: nothing panics under it")
    }

    /// The contents of a file already read, by its SHA-256.
    pub fn get(&self, sha256: &str) -> Option<Arc<T>> {
        self.map().get(sha256).cloned()
    }

    pub fn insert(&self, sha256: &str, value: Arc<T>) {
        self.map().insert(sha256.to_string(), value);
    }
}
