//! The results a model keeps between evaluations: pure functions of the model and a key
//! (an angle of incidence's bits), so that keeping them changes no result.

use std::sync::{Arc, Mutex};

/// The results of the `N` keys computed most recently. A result is computed outside the
/// lock (the computations run parallel loops, whose threads may meanwhile ask for it
/// again), so two threads asking at once may both compute it; the first stored is kept and
/// returned to both. A clone starts empty, so a model changed through a `with_…` method
/// never sees the results of the original.
pub(super) struct KeyedCache<T, const N: usize>(Mutex<Vec<(u64, Arc<T>)>>);

impl<T, const N: usize> KeyedCache<T, N> {
    /// The result of `key`, computed by `compute` when it is not held.
    pub(super) fn get_or_compute(&self, key: u64, compute: impl FnOnce() -> T) -> Arc<T> {
        let held = self.find(&self.lock(), key);
        if let Some(x) = held {
            return x;
        }
        let computed = Arc::new(compute());
        let mut cache = self.lock();
        if let Some(x) = self.find(&cache, key) {
            return x;
        }
        if cache.len() == N {
            cache.remove(0);
        }
        cache.push((key, Arc::clone(&computed)));
        computed
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<(u64, Arc<T>)>> {
        self.0.lock().expect("no panics while the cache is held")
    }

    fn find(&self, cache: &[(u64, Arc<T>)], key: u64) -> Option<Arc<T>> {
        cache
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, x)| Arc::clone(x))
    }
}

impl<T, const N: usize> Default for KeyedCache<T, N> {
    fn default() -> Self {
        KeyedCache(Mutex::new(Vec::with_capacity(N)))
    }
}

impl<T, const N: usize> Clone for KeyedCache<T, N> {
    fn clone(&self) -> Self {
        KeyedCache::default()
    }
}

impl<T, const N: usize> PartialEq for KeyedCache<T, N> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl<T, const N: usize> std::fmt::Debug for KeyedCache<T, N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("KeyedCache")
    }
}
