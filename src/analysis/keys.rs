//! Which speed key-frames a channel gets: the one rule, used by easing (planning and baking
//! alike), `analyze` and `chart`.
//!
//! | `--keys` | key-frames recorded in the file (a `--chart` run) | keys one frame apart (baked) | otherwise |
//! |---|---|---|---|
//! | `auto` | the recorded ones | found in the motion ([`super::auto_keys`]) | every input key |
//! | `input` | every input key | every input key | every input key |
//! | `T1,T2,...` | the listed ones | the listed ones | the listed ones |
//!
//! Listed and recorded times snap to the channel's keys ([`listed_key_times`]). Only the
//! detection needs the channel's positions: [`from_times`] says when they are not needed, so a
//! caller reads them only then.

use super::{auto_keys, keys_one_frame_apart};
use crate::geometry::Path;
use crate::model::SpeedModel;
use crate::retime::listed_key_times;
use crate::KeySpec;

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

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn path(times: &[f64]) -> Path {
        let points: Vec<DVec3> = (0..times.len()).map(|i| DVec3::new((i * i) as f64, 0.0, 0.0)).collect();
        Path::linear(times.to_vec(), &points)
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
