//! Input key times shared by the tracks of a run: exporters often write one time accessor per
//! sampler even when every sampler has the same times. Equal bytes are equal times, so each
//! distinct time accessor is decoded and checked once, and its times are kept for the bake
//! instead of being read again.
//!
//! What is kept is bounded ([`KEPT_BYTES`]): past that, times are still read and checked, but
//! not kept, and the bake reads them again.

use super::hash::hash_bytes;
use crate::gltf::animation::TrackSource;
use crate::gltf::document::Buffer;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// At most this many bytes of distinct times (as stored plus decoded) are kept for the bake.
pub(crate) const KEPT_BYTES: usize = 16 << 20;

/// The distinct input times of a run.
pub(crate) struct InputTimes {
    /// At most this many bytes are kept.
    budget: usize,
    kept: Mutex<Kept>,
}

impl Default for InputTimes {
    fn default() -> Self {
        Self::with_budget(KEPT_BYTES)
    }
}

#[derive(Default)]
struct Kept {
    bytes: usize,
    by_hash: HashMap<u64, Vec<Entry>>,
}

/// Times as stored, and decoded.
type Entry = (Vec<u8>, Arc<Vec<f64>>);

impl InputTimes {
    /// Keeping at most `budget` bytes of times.
    pub(crate) fn with_budget(budget: usize) -> Self {
        InputTimes { budget, kept: Mutex::default() }
    }

    /// The checked key times of `source`, and whether they are kept (shared with the other
    /// tracks that have the same bytes, held until the run ends).
    pub(crate) fn get(&self, source: &TrackSource, buffers: &[Buffer]) -> Result<(Arc<Vec<f64>>, bool), String> {
        let bytes = source.time_bytes(buffers)?;
        let hash = hash_bytes(&bytes);
        let found = |k: &Kept| {
            k.by_hash.get(&hash).and_then(|list| list.iter().find(|(b, _)| **b == *bytes)).map(|(_, t)| t.clone())
        };
        if let Some(t) = found(&self.kept.lock().unwrap()) {
            return Ok((t, true));
        }
        // decoded and checked without the lock
        let times = Arc::new(source.times_from_bytes(&bytes)?);
        let mut kept = self.kept.lock().unwrap();
        if let Some(t) = found(&kept) {
            return Ok((t, true));
        }
        let size = bytes.len() + 8 * times.len();
        if kept.bytes + size > self.budget {
            return Ok((times, false));
        }
        kept.bytes += size;
        kept.by_hash.entry(hash).or_default().push((bytes.into_owned(), times.clone()));
        Ok((times, true))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gltf::animation::track_source;

    #[test]
    fn equal_times_are_read_once_and_shared_within_the_budget() {
        // hierarchy.glb: samplers 0 and 1 share time accessor 3, sampler 2 has its own
        let doc =
            crate::gltf::read::read(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/hierarchy.glb"))
                .unwrap();
        let source = |s| track_source(&doc, 0, s).unwrap().unwrap();
        let (s0, s1, s2) = (source(0), source(1), source(2));
        let times = InputTimes::default();
        let (a, kept_a) = times.get(&s0, &doc.buffers).unwrap();
        let (b, kept_b) = times.get(&s1, &doc.buffers).unwrap();
        let (c, _) = times.get(&s2, &doc.buffers).unwrap();
        assert!(kept_a && kept_b && Arc::ptr_eq(&a, &b), "the same bytes give the same kept times");
        assert!(!Arc::ptr_eq(&a, &c));
        assert_eq!(*a, s0.times(&doc.buffers).unwrap());
        assert_eq!(*c, s2.times(&doc.buffers).unwrap());
        // past the budget: the same times, not kept
        let none = InputTimes::with_budget(0);
        let (d, kept_d) = none.get(&s0, &doc.buffers).unwrap();
        assert!(!kept_d);
        assert_eq!(d, a);
        assert_eq!(none.kept.lock().unwrap().bytes, 0);
    }
}
