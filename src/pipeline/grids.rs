//! Output grids shared by the tracks of a run: tracks with the same output key-frame times and Δs
//! get the same sample times, and the grid made from them ([`Grid`]: the model's fractions, the
//! Δ weights) is built once, by the first track baked on it, and dropped after the last.
//!
//! Planning ([`Grids::get`]) hands each track an `Arc` of its [`PlannedGrid`]; the first
//! track baked builds the grid in it ([`PlannedGrid::grid`]), and it goes with the last track
//! (a deferred track is dropped as soon as it is baked), so memory holds only the grids of
//! tracks still to bake.

use super::hash::{hash_f32s, hash_f64s, same_bits};
use crate::model::SpeedModel;
use crate::retime::grid::Grid;
use crate::retime::samples::sample_times;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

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
    built: OnceLock<Grid>,
}

impl Grids {
    pub(crate) fn new(fps: f64, on: u32) -> Self {
        Grids { fps, on, by_hash: Mutex::new(HashMap::new()) }
    }

    /// The grid for output key-frame times `keys` and Δs `accels`.
    pub(crate) fn get(&self, keys: &[f64], accels: &[f64]) -> Arc<PlannedGrid> {
        let hash = hash_f64s(keys) ^ hash_f64s(accels).rotate_left(1);
        let same = |g: &PlannedGrid| same_bits(&g.keys, keys) && same_bits(&g.accels, accels);
        if let Some(g) = self.by_hash.lock().unwrap().get(&hash).and_then(|list| list.iter().find(|g| same(g))) {
            return g.clone();
        }
        // computed without the lock; another thread may have made the same meanwhile
        let (wide, key_index) = sample_times(keys, self.fps, self.on);
        let times: Vec<f32> = wide.iter().map(|&t| t as f32).collect();
        let times_hash = hash_f32s(&times);
        let mut map = self.by_hash.lock().unwrap();
        let list = map.entry(hash).or_default();
        if let Some(g) = list.iter().find(|g| same(g)) {
            return g.clone();
        }
        let g = Arc::new(PlannedGrid {
            keys: keys.to_vec(),
            accels: accels.to_vec(),
            times: Arc::new(times),
            times_hash,
            key_index,
            built: OnceLock::new(),
        });
        list.push(g.clone());
        g
    }
}

impl PlannedGrid {
    /// The grid, built by the first track baked on it; dropped with the last track planned on it.
    pub(crate) fn grid(&self, model: &SpeedModel) -> &Grid {
        self.built.get_or_init(|| Grid::new(self.times.clone(), self.key_index.clone(), self.accels.clone(), model))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_keys_and_accels_share_a_grid_built_once() {
        let grids = Grids::new(24.0, 1);
        let m = SpeedModel::default();
        let a = grids.get(&[0.0, 0.5, 1.0], &[0.2, 0.2]);
        let b = grids.get(&[0.0, 0.5, 1.0], &[0.2, 0.2]);
        let c = grids.get(&[0.0, 0.5, 1.0], &[0.2, -0.2]);
        assert!(Arc::ptr_eq(&a, &b));
        assert!(!Arc::ptr_eq(&a, &c));
        assert_eq!(a.times, c.times);
        assert!(std::ptr::eq(a.grid(&m), b.grid(&m)), "built once for both tracks");
        assert_eq!(c.grid(&m).accels(), &[0.2, -0.2]);
        drop(grids);
        assert_eq!(Arc::strong_count(&a), 2, "the tracks own their grids");
    }
}
