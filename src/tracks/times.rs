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
#[derive(Default)]
pub(crate) struct InputTimes {
    kept: Mutex<Kept>,
}

#[derive(Default)]
struct Kept {
    bytes: usize,
    by_hash: HashMap<u64, Vec<Entry>>,
}

/// Times as stored, and decoded.
type Entry = (Vec<u8>, Arc<Vec<f64>>);

impl InputTimes {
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
        if kept.bytes + size > KEPT_BYTES {
            return Ok((times, false));
        }
        kept.bytes += size;
        kept.by_hash.entry(hash).or_default().push((bytes.into_owned(), times.clone()));
        Ok((times, true))
    }
}
