//! Which speed key-frames a channel gets: the one rule, used by easing (planning and baking
//! alike), `analyze` and `chart`.
//!
//! | `--keys` | key-frames recorded in the file (a `--chart` run) | keys one frame apart (baked) | otherwise |
//! |---|---|---|---|
//! | `auto` | the recorded ones | found in the motion ([`super::auto_keys`]) | every input key |
//! | `input` | every input key | every input key | every input key |
//! | `T1,T2,...` | the listed ones | the listed ones | the listed ones |
//!
//! Listed and recorded times snap to the channel's keys ([`listed_key_times`]). Every output
//! records the key-frames it was eased with ([`KeyFrames`]), so `auto` on an eased file finds
//! the key poses it had, not new ones in the eased motion. Only the
//! detection needs the channel's positions: [`from_times`] says when they are not needed, so a
//! caller reads them only then.

use super::{auto_keys, keys_one_frame_apart};
use crate::geometry::Path;
use crate::gltf::Document;
use crate::model::SpeedModel;
use crate::retime::listed_key_times;
use crate::KeySpec;
use serde_json::{json, Value};
use std::collections::HashMap;

/// Where a channel's key-frames came from (as `analyze` reports it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeysFrom {
    /// Recorded in the file by a `--chart` run.
    Recorded,
    /// Found in the motion.
    Detected,
    /// Every input key.
    Input,
    /// Listed by the user.
    Listed,
}

impl KeysFrom {
    pub fn as_str(self) -> &'static str {
        match self {
            KeysFrom::Recorded => "recorded",
            KeysFrom::Detected => "detected",
            KeysFrom::Input => "input",
            KeysFrom::Listed => "listed",
        }
    }
}

/// The key-frames of a channel with key times `times` when they follow from the times alone;
/// `None` when they must be found in the motion (`auto` on a baked channel with nothing
/// recorded). `recorded`: key-frames a `--chart` run wrote into the file for this channel.
pub fn from_times(spec: &KeySpec, times: &[f64], recorded: Option<&[f64]>, fps: f64) -> Option<(KeysFrom, Vec<f64>)> {
    Some(match (spec, recorded) {
        (KeySpec::Auto, Some(r)) => (KeysFrom::Recorded, listed_key_times(times, r, fps)),
        (KeySpec::Auto, None) if keys_one_frame_apart(times) => return None,
        (KeySpec::Auto | KeySpec::Input, _) => (KeysFrom::Input, times.to_vec()),
        (KeySpec::Times(list), _) => (KeysFrom::Listed, listed_key_times(times, list, fps)),
    })
}

/// The key-frames of the channel tracing `path` ([`from_times`], else found in its motion with
/// `model`'s spacing as the template).
pub fn key_frames(
    spec: &KeySpec,
    path: &Path,
    recorded: Option<&[f64]>,
    fps: f64,
    model: &SpeedModel,
) -> (KeysFrom, Vec<f64>) {
    from_times(spec, path.times(), recorded, fps).unwrap_or_else(|| (KeysFrom::Detected, auto_keys(path, fps, model)))
}

/// The key-frames an easing run used, as every output records them in
/// `asset.extras["ease-gltf"].key_frames`: output key-frame times per (animation, node), one
/// entry per distinct list (a character's tracks often share theirs):
///
/// ```json
/// "key_frames": [{"times": [0.0, 0.5, 1.25], "nodes": [[0, 3], [0, 7]]}]
/// ```
///
/// Outputs of `--chart` runs before this record held `"chart": [{"animation", "node", "keys"}]`;
/// both are read.
#[derive(Clone, Debug, Default)]
pub struct KeyFrames {
    groups: Vec<(Vec<f64>, Vec<[usize; 2]>)>,
    by_bits: HashMap<Vec<u64>, usize>,
}

impl KeyFrames {
    /// Records `times` as the key-frames of `node` in `animation`.
    pub fn add(&mut self, animation: usize, node: usize, times: &[f64]) {
        let bits: Vec<u64> = times.iter().map(|t| t.to_bits()).collect();
        let next = self.groups.len();
        let g = *self.by_bits.entry(bits).or_insert(next);
        if g == next {
            self.groups.push((times.to_vec(), Vec::new()));
        }
        self.groups[g].1.push([animation, node]);
    }

    pub fn is_empty(&self) -> bool {
        self.groups.is_empty()
    }

    /// Adds the `recorded` key-frames ([`KeyFrames::recorded_in`]) of every (animation, node)
    /// this record does not have, in that order: a run that eased some of a file's channels
    /// (`--animation`, `--nodes`) keeps what an earlier run recorded for the others.
    pub fn keep_recorded(&mut self, recorded: HashMap<(usize, usize), Vec<f64>>) {
        let have: std::collections::HashSet<[usize; 2]> =
            self.groups.iter().flat_map(|g| g.1.iter().copied()).collect();
        let mut others: Vec<_> = recorded.into_iter().filter(|((a, n), _)| !have.contains(&[*a, *n])).collect();
        others.sort_by_key(|(pair, _)| *pair);
        for ((a, n), times) in others {
            self.add(a, n, &times);
        }
    }

    /// The `key_frames` member.
    pub fn to_json(&self) -> Value {
        Value::Array(self.groups.iter().map(|(times, nodes)| json!({"times": times, "nodes": nodes})).collect())
    }

    /// The key-frames recorded in `doc`, by (animation, node). The record is the file's, so it
    /// is read as input: a list that is not finite times, strictly increasing, is ignored (the
    /// channel's key-frames are then chosen as for a file without a record), as is what cannot
    /// be read.
    pub fn recorded_in(doc: &Document) -> HashMap<(usize, usize), Vec<f64>> {
        let mut out = HashMap::new();
        let record = doc.json.pointer("/asset/extras/ease-gltf");
        let times_of = |v: Option<&Value>| -> Option<Vec<f64>> {
            let times: Vec<f64> = v?.as_array()?.iter().map(Value::as_f64).collect::<Option<_>>()?;
            let increasing = times.iter().all(|t| t.is_finite()) && times.windows(2).all(|p| p[1] > p[0]);
            increasing.then_some(times)
        };
        for group in record.and_then(|r| r.get("key_frames")).and_then(Value::as_array).into_iter().flatten() {
            let Some(times) = times_of(group.get("times")) else { continue };
            for pair in group.get("nodes").and_then(Value::as_array).into_iter().flatten() {
                let index = |i: usize| pair.get(i).and_then(Value::as_u64).map(|x| x as usize);
                if let (Some(a), Some(n)) = (index(0), index(1)) {
                    out.insert((a, n), times.clone());
                }
            }
        }
        for e in record.and_then(|r| r.get("chart")).and_then(Value::as_array).into_iter().flatten() {
            let index = |k: &str| e.get(k).and_then(Value::as_u64).map(|x| x as usize);
            if let (Some(a), Some(n), Some(times)) = (index("animation"), index("node"), times_of(e.get("keys"))) {
                out.entry((a, n)).or_insert(times);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn path(times: &[f64]) -> Path {
        let points: Vec<DVec3> = (0..times.len()).map(|i| DVec3::new((i * i) as f64, 0.0, 0.0)).collect();
        Path::linear(times.to_vec(), &points)
    }

    #[test]
    fn recorded_key_frames_read_back_in_both_forms() {
        let mut k = KeyFrames::default();
        k.add(0, 3, &[0.0, 0.5, 1.25]);
        k.add(1, 2, &[0.0, 2.0]);
        k.add(0, 7, &[0.0, 0.5, 1.25]);
        let record = k.to_json();
        assert_eq!(record.as_array().unwrap().len(), 2, "one entry per distinct list");
        let old = json!([{"animation": 2, "node": 5, "keys": [0.0, 1.0]}, {"animation": 0, "node": 3, "keys": [9.0]}]);
        let text = json!({"asset": {"version": "2.0", "extras": {"ease-gltf": {"key_frames": record, "chart": old}}}});
        let doc = crate::gltf::read::parse(text.to_string().as_bytes(), std::path::Path::new(".")).unwrap();
        let r = KeyFrames::recorded_in(&doc);
        assert_eq!(r.len(), 4);
        assert_eq!(r[&(0, 7)], vec![0.0, 0.5, 1.25]);
        assert_eq!(r[&(0, 3)], vec![0.0, 0.5, 1.25], "the new record wins over the old");
        assert_eq!(r[&(2, 5)], vec![0.0, 1.0]);
    }

    #[test]
    fn a_record_that_is_not_increasing_finite_times_is_ignored() {
        let record = json!([
            {"times": [0.0, 1.5, 0.7, 2.0], "nodes": [[0, 0]]},
            {"times": [0.0, 1.0, 1.0], "nodes": [[0, 1]]},
            {"times": [0.0, "1", 2.0], "nodes": [[0, 2]]},
            {"times": [0.0, 1.0], "nodes": [[0, 3]]}
        ]);
        let old = json!([{"animation": 0, "node": 4, "keys": [1.0, 0.0]}]);
        let text = json!({"asset": {"version": "2.0", "extras": {"ease-gltf": {"key_frames": record, "chart": old}}}});
        let doc = crate::gltf::read::parse(text.to_string().as_bytes(), std::path::Path::new(".")).unwrap();
        let r = KeyFrames::recorded_in(&doc);
        assert_eq!(r.keys().collect::<Vec<_>>(), vec![&(0, 3)]);
    }

    #[test]
    fn the_rule_of_the_table() {
        let m = SpeedModel::default();
        let hand = path(&[0.0, 0.5, 1.25, 2.0]);
        let baked = path(&(0..=48).map(|k| k as f64 / 24.0).collect::<Vec<_>>());
        let listed = KeySpec::Times(vec![0.5, 1.0]);
        assert_eq!(key_frames(&KeySpec::Auto, &hand, None, 24.0, &m), (KeysFrom::Input, hand.times().to_vec()));
        assert_eq!(key_frames(&KeySpec::Input, &baked, None, 24.0, &m).0, KeysFrom::Input);
        assert_eq!(key_frames(&listed, &baked, Some(&[1.5]), 24.0, &m), (KeysFrom::Listed, vec![0.0, 0.5, 1.0, 2.0]));
        assert_eq!(
            key_frames(&KeySpec::Auto, &baked, Some(&[1.5]), 24.0, &m),
            (KeysFrom::Recorded, vec![0.0, 1.5, 2.0])
        );
        assert_eq!(from_times(&KeySpec::Auto, baked.times(), None, 24.0), None, "baked: found in the motion");
        let (from, found) = key_frames(&KeySpec::Auto, &baked, None, 24.0, &m);
        assert_eq!((from, found.first(), found.last()), (KeysFrom::Detected, Some(&0.0), Some(&2.0)));
    }
}
