//! Output sample times: frames k·on/fps inside the channel's span, plus every key-frame time.
//!
//! A frame closer than 1/1000 of a frame to a key-frame is dropped (the key-frame stands for
//! it), and times are rounded to f32, the precision they are stored with, so that everything
//! computed from them (the model's grid, the measured Δ) is what a reader of the file sees.

/// The number of frames (a frame every `on`) in the span [first, last] at `fps`: what
/// [`sample_times`] makes room for, checked against a limit before it is called
/// (the pipeline's frame limit, `--max-frames`). Infinite or NaN for a span that is.
pub fn frame_count(first: f64, last: f64, fps: f64, on: u32) -> f64 {
    ((last - first) * fps / on as f64).max(0.0)
}

/// Output times (strictly increasing, f32-representable) and the index of each key-frame in them.
pub fn sample_times(keys: &[f64], fps: f64, on: u32) -> (Vec<f64>, Vec<usize>) {
    let (first, last) = (keys[0], *keys.last().unwrap());
    let step = on as f64;
    let tol = 1e-3 / fps;
    // room for every frame and key-frame: no reallocation on long channels
    let frames = frame_count(first, last, fps, on) as usize + 2;
    let mut times = Vec::with_capacity(frames + keys.len());
    let mut key_index = Vec::with_capacity(keys.len());
    let mut k = (first * fps / step - 1e-9).ceil() as i64;
    let mut next_key = 0;
    loop {
        let frame = k as f64 * step / fps;
        if frame > last + tol {
            break;
        }
        // Key-frames before this frame come first.
        while next_key < keys.len() && keys[next_key] <= frame + tol {
            push(&mut times, keys[next_key], true, &mut key_index);
            next_key += 1;
        }
        let near_key = |t: f64| {
            keys.get(next_key.wrapping_sub(1)).is_some_and(|&kt| (kt - t).abs() <= tol)
                || keys.get(next_key).is_some_and(|&kt| (kt - t).abs() <= tol)
        };
        if frame >= first - tol && frame <= last + tol && !near_key(frame) {
            push(&mut times, frame, false, &mut key_index);
        }
        k += 1;
    }
    while next_key < keys.len() {
        push(&mut times, keys[next_key], true, &mut key_index);
        next_key += 1;
    }
    (times, key_index)
}

fn push(times: &mut Vec<f64>, t: f64, is_key: bool, key_index: &mut Vec<usize>) {
    let t = t as f32 as f64;
    if let Some(&prev) = times.last() {
        if t <= prev {
            if is_key {
                // A key-frame replaces a frame that rounds onto (or before) it.
                times.pop();
            } else {
                return;
            }
        }
    }
    times.push(t);
    if is_key {
        key_index.push(times.len() - 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_plus_keys_between_frames() {
        let (t, k) = sample_times(&[0.0, 1.3, 2.0], 24.0, 1);
        assert_eq!(k.len(), 3);
        assert_eq!(t[k[0]], 0.0);
        assert_eq!(t[k[1]], 1.3f32 as f64);
        assert_eq!(t[*k.last().unwrap()], 2.0);
        assert_eq!(t.len(), 49 + 1);
        assert!(t.windows(2).all(|p| p[1] > p[0]));
    }

    #[test]
    fn keys_on_frames_are_not_doubled() {
        let keys = [0.0, 1.0 / 24.0, 0.5];
        let (t, k) = sample_times(&keys, 24.0, 1);
        assert_eq!(t.len(), 13);
        assert_eq!(k, vec![0, 1, 12]);
    }

    #[test]
    fn on_twos_keeps_every_other_frame() {
        let (t, k) = sample_times(&[0.0, 1.0], 24.0, 2);
        assert_eq!(t.len(), 13);
        assert_eq!(k, vec![0, 12]);
        assert!((t[1] - 2.0 / 24.0).abs() < 1e-7);
    }

    #[test]
    fn span_not_starting_on_a_frame() {
        let (t, k) = sample_times(&[0.05, 0.3], 24.0, 1);
        assert_eq!(t[0], 0.05f32 as f64);
        assert!((t[1] - 2.0 / 24.0).abs() < 1e-7);
        assert_eq!(*k.last().unwrap(), t.len() - 1);
    }
}
