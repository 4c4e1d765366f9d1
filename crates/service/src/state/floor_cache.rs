//! The floors of the scans the exports, KPIs and comparisons were last asked
//! about, by scan file. A floor is what those need of a scan (its outline,
//! level and structure raster); computing it reads the scan, so the last
//! `[server] export_cache_entries` are kept, and one is computed at a time: a
//! second request for the same scan waits for the first and takes its floor
//! instead of reading the file again.

use std::collections::VecDeque;
use std::sync::Mutex;

use scan2twin_export::Floor;

/// Floors by scan file, newest last; at most `capacity`.
pub struct FloorCache {
    entries: Mutex<VecDeque<(String, Floor)>>,
    /// Held while a floor is computed.
    computing: Mutex<()>,
    capacity: usize,
}

impl FloorCache {
    pub fn new(capacity: usize) -> FloorCache {
        FloorCache {
            entries: Mutex::new(VecDeque::new()),
            computing: Mutex::new(()),
            capacity,
        }
    }

    /// The floor of `file`, kept or made by `compute` (`None`, not kept, when
    /// the scan says nothing of its floor or cannot be read).
    pub fn get_or_compute(
        &self,
        file: &str,
        compute: impl FnOnce() -> Option<Floor>,
    ) -> Option<Floor> {
        if let Some(hit) = self.get(file) {
            return Some(hit);
        }
        let _one_at_a_time = self.computing.lock();
        if let Some(hit) = self.get(file) {
            return Some(hit);
        }
        let floor = compute()?;
        if self.capacity > 0 {
            if let Ok(mut entries) = self.entries.lock() {
                while entries.len() >= self.capacity {
                    entries.pop_front();
                }
                entries.push_back((file.to_string(), floor.clone()));
            }
        }
        Some(floor)
    }

    /// A kept floor, made the newest.
    fn get(&self, file: &str) -> Option<Floor> {
        let mut entries = self.entries.lock().ok()?;
        let at = entries.iter().position(|(f, _)| f == file)?;
        let entry = entries.remove(at)?;
        let floor = entry.1.clone();
        entries.push_back(entry);
        Some(floor)
    }

    /// How many floors are kept.
    pub fn len(&self) -> usize {
        self.entries.lock().map_or(0, |e| e.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn floor(x: f64) -> Floor {
        Floor::from_extent(&[], x)
    }

    #[test]
    fn keeps_the_newest_floors_and_computes_each_once() {
        let cache = FloorCache::new(2);
        let mut computed = 0;
        for file in ["a", "b", "a", "c", "a", "b"] {
            cache.get_or_compute(file, || {
                computed += 1;
                Some(floor(1.0))
            });
        }
        // a, b computed; a kept; c evicts b (a was used last); a kept; b again.
        assert_eq!(computed, 4);
        assert_eq!(cache.len(), 2);
        assert!(cache.get_or_compute("x", || None).is_none());
        assert_eq!(cache.len(), 2);
    }
}
