//! Speed key-frames: the times between which one Δ governs the spacing.

use crate::geometry::Path;

/// Where the speed key-frames come from.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum KeySpec {
    /// Every input keyframe of the channel is a speed key-frame.
    Input,
    /// Found in the motion where the channel's keys are one frame apart (a baked animation):
    /// [`crate::analysis::auto_keys`]; every input keyframe otherwise (as `Input`).
    #[default]
    Auto,
    /// These times (seconds); the channel's first and last keys are always key-frames too.
    Times(Vec<f64>),
}

impl KeySpec {
    /// Parses `auto`, `input` or a comma-separated list of times in seconds.
    pub fn parse(text: &str) -> Result<Self, String> {
        match text.trim() {
            "input" => return Ok(KeySpec::Input),
            "auto" => return Ok(KeySpec::Auto),
            _ => {}
        }
        let mut times = Vec::new();
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let t: f64 = part.parse().map_err(|_| format!("--keys: '{part}' is not a time in seconds"))?;
            if !t.is_finite() || t < 0.0 {
                return Err(format!("--keys: {part} is not a time (finite, >= 0)"));
            }
            times.push(t);
        }
        if times.is_empty() {
            return Err("--keys: expected 'auto', 'input' or times in seconds like 0,0.5,1.25".into());
        }
        times.sort_by(f64::total_cmp);
        Ok(KeySpec::Times(times))
    }

    /// The key-frame times for a channel whose keys are at `track_times` (strictly increasing),
    /// as f32-representable values (they are written to the file as such). A listed time within
    /// 1/1000 of a frame of an input key snaps to that key, so `0.0417` means the key at 1/24 s.
    /// `model`: the coefficient table the detector fits (`Auto`).
    pub fn key_times(&self, path: &Path, fps: f64, model: &crate::model::SpeedModel) -> Vec<f64> {
        if self.needs_positions(path.times()) {
            return crate::analysis::auto_keys(path, fps, model);
        }
        self.key_times_of(path.times(), fps)
    }

    /// Whether the key-frames of a channel with these key times depend on its positions (they
    /// are detected in the motion), not only on the times.
    pub fn needs_positions(&self, track_times: &[f64]) -> bool {
        matches!(self, KeySpec::Auto) && crate::analysis::keys_one_frame_apart(track_times)
    }

    /// [`KeySpec::key_times`] from the key times alone (when not [`KeySpec::needs_positions`]).
    pub fn key_times_of(&self, track_times: &[f64], fps: f64) -> Vec<f64> {
        let (first, last) = (track_times[0], *track_times.last().unwrap());
        let tol = 1e-3 / fps;
        // the listed times are sorted: one forward walk over the track's times finds, for each,
        // the first key at or after it (the candidates to snap to are that key and the one before)
        let mut i = 0;
        let mut snap = |t: f64| {
            if i > 0 && track_times[i - 1] >= t {
                i = track_times.partition_point(|&x| x < t); // an unsorted list: search
            }
            while i < track_times.len() && track_times[i] < t {
                i += 1;
            }
            [i.checked_sub(1), Some(i)]
                .into_iter()
                .flatten()
                .filter_map(|j| track_times.get(j).copied())
                .find(|&k| (k - t).abs() <= tol)
                .unwrap_or(t as f32 as f64)
        };
        let mut keys = match self {
            KeySpec::Input | KeySpec::Auto => return track_times.to_vec(),
            KeySpec::Times(list) => {
                let mut k = Vec::with_capacity(list.len() + 2);
                k.push(first);
                k.extend(list.iter().map(|&t| snap(t)).filter(|&t| t > first && t < last));
                k.push(last);
                k
            }
        };
        keys.dedup();
        keys
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::SpeedModel;

    fn path(times: &[f64]) -> Path {
        use glam::DVec3;
        let points: Vec<DVec3> = (0..times.len()).map(|i| DVec3::new(i as f64, 0.0, 0.0)).collect();
        Path::linear(times.to_vec(), &points)
    }

    #[test]
    fn parses_lists_and_input() {
        assert_eq!(KeySpec::parse("input").unwrap(), KeySpec::Input);
        assert_eq!(KeySpec::parse("1, 0.5").unwrap(), KeySpec::Times(vec![0.5, 1.0]));
        assert!(KeySpec::parse("a,b").is_err());
        assert!(KeySpec::parse("-1").is_err());
        assert!(KeySpec::parse("").is_err());
    }

    #[test]
    fn list_is_clipped_to_the_channel_and_bracketed() {
        let spec = KeySpec::Times(vec![0.0, 0.5, 3.0]);
        assert_eq!(spec.key_times(&path(&[0.25, 1.0, 2.0]), 24.0, &SpeedModel::default()), vec![0.25, 0.5, 2.0]);
        assert_eq!(KeySpec::Input.key_times(&path(&[0.0, 1.0]), 24.0, &SpeedModel::default()), vec![0.0, 1.0]);
    }

    #[test]
    fn listed_times_snap_to_nearby_input_keys() {
        let track = [0.0, (1.0f32 / 24.0) as f64, 0.5];
        let spec = KeySpec::Times(vec![0.0416667]);
        assert_eq!(spec.key_times(&path(&track), 24.0, &SpeedModel::default()), track.to_vec());
        let spec = KeySpec::Times(vec![0.2]);
        assert_eq!(spec.key_times(&path(&track), 24.0, &SpeedModel::default()), vec![0.0, 0.2f32 as f64, 0.5]);
    }
}
