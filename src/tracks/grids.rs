//! Output grids shared by the tracks of a run: tracks with the same output key-frame times and Δs
//! get the same sample times, and the grid made from them ([`Grid`]: the model's fractions, the
//! Δ weights) is built once, by the first track baked on it, and dropped after the last.
//!
//! Planning ([`Grids::get`]) counts the users of each grid; baking takes the grid
//! ([`PlannedGrid::grid`]) and gives it back ([`PlannedGrid::release`]). A grid with one user
//! is built by that track and never kept.

use super::hash::{hash_f32s, hash_f64s, same_bits};
use crate::model::SpeedModel;
use crate::retime::grid::Grid;
use crate::retime::samples::sample_times;
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// The planned grids of a run, by their key-frame times and Δs.
pub(crate) struct Grids {
    fps: f64,
    on: u32,
    by_hash: Mutex<HashMap<u64, Vec<Arc<PlannedGrid>>>>,
}

/// One grid's sample times (what planning needs for the accessors) and, while tracks are baked
/// on it, the grid itself.
pub(crate) struct PlannedGrid {
    keys: Vec<f64>,
    accels: Vec<f64>,
    /// Output times as stored, and their hash (to share time accessors).
    pub times: Arc<Vec<f32>>,
    pub times_hash: u64,
    key_index: Vec<usize>,
    /// Tracks planned on this grid and not yet baked.
    users: AtomicUsize,
    built: Mutex<Option<Arc<Grid>>>,
}

impl Grids {
    pub(crate) fn new(fps: f64, on: u32) -> Self {
        Grids { fps, on, by_hash: Mutex::new(HashMap::new()) }
    }

    /// The grid for output key-frame times `keys` and Δs `accels`, counting one more user.
    pub(crate) fn get(&self, keys: &[f64], accels: &[f64]) -> Arc<PlannedGrid> {
        let hash = hash_f64s(keys) ^ hash_f64s(accels).rotate_left(1);
        let same = |g: &PlannedGrid| same_bits(&g.keys, keys) && same_bits(&g.accels, accels);
        if let Some(g) = self.by_hash.lock().unwrap().get(&hash).and_then(|list| list.iter().find(|g| same(g))) {
            g.users.fetch_add(1, Ordering::Relaxed);
            return g.clone();
        }
        // computed without the lock; another thread may have made the same meanwhile
        let (wide, key_index) = sample_times(keys, self.fps, self.on);
        let times: Vec<f32> = wide.iter().map(|&t| t as f32).collect();
        let times_hash = hash_f32s(&times);
        let mut map = self.by_hash.lock().unwrap();
        let list = map.entry(hash).or_default();
        if let Some(g) = list.iter().find(|g| same(g)) {
            g.users.fetch_add(1, Ordering::Relaxed);
            return g.clone();
        }
        let g = Arc::new(PlannedGrid {
            keys: keys.to_vec(),
            accels: accels.to_vec(),
            times: Arc::new(times),
            times_hash,
            key_index,
            users: AtomicUsize::new(1),
            built: Mutex::new(None),
        });
        list.push(g.clone());
        g
    }
}

impl PlannedGrid {
    /// The grid, built now by the first caller when it has several users.
    pub(crate) fn grid(&self, model: &SpeedModel) -> Arc<Grid> {
        let build = || Arc::new(Grid::new(self.times.clone(), self.key_index.clone(), self.accels.clone(), model));
        if self.users.load(Ordering::Acquire) <= 1 {
            return build();
        }
        self.built.lock().unwrap().get_or_insert_with(build).clone()
    }

    /// One user is done with the grid: the last one drops it.
    pub(crate) fn release(&self) {
        if self.users.fetch_sub(1, Ordering::AcqRel) == 1 {
            self.built.lock().unwrap().take();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_keys_and_accels_share_a_grid_until_the_last_user() {
        let grids = Grids::new(24.0, 1);
        let m = SpeedModel::default();
        let a = grids.get(&[0.0, 0.5, 1.0], &[0.2, 0.2]);
        let b = grids.get(&[0.0, 0.5, 1.0], &[0.2, 0.2]);
        let c = grids.get(&[0.0, 0.5, 1.0], &[0.2, -0.2]);
        assert!(Arc::ptr_eq(&a, &b));
        assert!(!Arc::ptr_eq(&a, &c));
        assert_eq!(a.times, c.times);
        let (ga, gb) = (a.grid(&m), b.grid(&m));
        assert!(Arc::ptr_eq(&ga, &gb), "built once for both users");
        a.release();
        assert!(a.built.lock().unwrap().is_some());
        b.release();
        assert!(a.built.lock().unwrap().is_none(), "dropped after the last user");
        // one user: built for it, never kept
        let gc = c.grid(&m);
        assert!(c.built.lock().unwrap().is_none());
        assert_eq!(gc.accels(), &[0.2, -0.2]);
    }
}
