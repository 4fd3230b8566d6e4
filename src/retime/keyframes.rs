//! Listed speed key-frames (`--keys T1,T2,...`, a recorded or edited chart) on a channel's clock.
//!
//! Which key-frames a channel gets (its input keys, listed times, or ones found in the motion)
//! is decided in [`crate::analysis::keys`]; this is the part that needs only times: a listed time
//! within 1/1000 of a frame of an input key snaps to that key (so `0.0417` means the key at
//! 1/24 s), the others become f32-representable times (they are written to the file as such),
//! and the channel's first and last keys are always key-frames.

/// The key-frames for a channel whose keys are at `track_times` (strictly increasing, at least
/// one) when `listed` (sorted) are asked for: the first key, the listed times inside the channel's
/// span (snapped), the last key; no time twice.
pub fn listed_key_times(track_times: &[f64], listed: &[f64], fps: f64) -> Vec<f64> {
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
    let mut keys = Vec::with_capacity(listed.len() + 2);
    keys.push(first);
    keys.extend(listed.iter().map(|&t| snap(t)).filter(|&t| t > first && t < last));
    keys.push(last);
    keys.dedup();
    keys
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::KeySpec;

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
        assert_eq!(listed_key_times(&[0.25, 1.0, 2.0], &[0.0, 0.5, 3.0], 24.0), vec![0.25, 0.5, 2.0]);
        assert_eq!(listed_key_times(&[0.0, 1.0], &[], 24.0), vec![0.0, 1.0]);
    }

    #[test]
    fn listed_times_snap_to_nearby_input_keys() {
        let track = [0.0, (1.0f32 / 24.0) as f64, 0.5];
        assert_eq!(listed_key_times(&track, &[0.0416667], 24.0), track.to_vec());
        assert_eq!(listed_key_times(&track, &[0.2], 24.0), vec![0.0, 0.2f32 as f64, 0.5]);
    }
}
