//! The before/after preview page: one self-contained HTML file that plays two glTF files side
//! by side in a browser (three.js, vendored in `assets/preview/` and compiled into the binary).
//!
//! The page holds, inline: three.js and its GLTFLoader (MIT, license text kept), each file as
//! base64 GLB, the tool's own analysis of each (per translation channel: the samples at every
//! frame, the key-frames and the measured Δ per subsequence) as JSON, and the viewer script
//! (`assets/preview/preview.js`). Nothing is fetched: it works from `file://` offline.
//!
//! Size is bounded before anything is built: the GLBs together at most [`MAX_GLB_BYTES`]
//! (refused above), at most [`MAX_CHANNELS`] channels per file and [`MAX_SAMPLES`] samples per
//! channel in the charts (a subset beyond, which the page states).

use super::FileAnalysis;
use base64::Engine;
use serde_json::{json, Value};

/// The GLBs embedded in one page, together (base64 makes the page 4/3 of this): the default of
/// [`Bounds::glb_bytes`].
pub const MAX_GLB_BYTES: usize = 96 << 20;
/// Channels per file whose path, ghosts and charts the page offers: the default of
/// [`Bounds::channels`].
pub const MAX_CHANNELS: usize = 256;

/// What one page may hold.
#[derive(Clone, Copy, Debug)]
pub struct Bounds {
    /// The GLBs together; a larger pair is refused.
    pub glb_bytes: usize,
    /// Channels per file offered in the menu; the first ones are shown, and the page says so.
    pub channels: usize,
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds { glb_bytes: MAX_GLB_BYTES, channels: MAX_CHANNELS }
    }
}
/// Samples per channel given to the page; a longer channel is left out of the menu.
pub const MAX_SAMPLES: usize = 20_000;

const THREE: &str = include_str!("../../assets/preview/three.min.js");
const GLTF_LOADER: &str = include_str!("../../assets/preview/GLTFLoader.js");
const THREE_LICENSE: &str = include_str!("../../assets/preview/LICENSE-three.txt");
const VIEWER: &str = include_str!("../../assets/preview/preview.js");
const STYLE: &str = include_str!("../../assets/preview/preview.css");

/// One column of the page: a label ("original", "eased"), the file as GLB and its analysis.
pub struct Side<'a> {
    pub label: &'a str,
    pub glb: &'a [u8],
    pub analysis: &'a FileAnalysis,
    /// The animated translation channels the file has (the analysis may hold only some).
    pub channels: usize,
}

/// Rounds to 7 significant digits: f32's precision, which is all the file holds.
fn r(x: f64) -> Value {
    if x == 0.0 || !x.is_finite() {
        return json!(0.0);
    }
    let scale = 10f64.powi(6 - x.abs().log10().floor() as i32);
    json!((x * scale).round() / scale)
}

/// The page's data for one side, and the notes on what was left out.
fn side_json(side: &Side, index: usize, max_channels: usize, notes: &mut Vec<String>) -> Value {
    let a = side.analysis;
    let fits = |c: &&super::ChannelAnalysis| c.samples.times.len() <= MAX_SAMPLES;
    let long = a.channels.iter().filter(|c| !fits(c)).count();
    if long > 0 {
        notes.push(format!("{}: {long} channels with more than {MAX_SAMPLES} samples are not charted", side.label));
    }
    let shown: Vec<_> = a.channels.iter().filter(fits).take(max_channels).collect();
    let total = side.channels.max(a.channels.len());
    if total > shown.len() + long {
        notes.push(format!(
            "{}: showing {} of {total} animated translation channels (--max-channels)",
            side.label,
            shown.len()
        ));
    }
    let channels: Vec<Value> = shown
        .iter()
        .map(|c| {
            let s = &c.samples;
            json!({
                "animation": c.animation,
                "animation_name": c.animation_name,
                "node": c.node,
                "node_name": c.node_name,
                "keys_from": c.keys_from,
                "key_frames": c.key_frames.iter().map(|&t| r(t)).collect::<Vec<_>>(),
                "times": s.times.iter().map(|&t| r(t)).collect::<Vec<_>>(),
                "positions": s.positions.iter().flat_map(|p| [r(p.x), r(p.y), r(p.z)]).collect::<Vec<_>>(),
                "arclen": s.arclen.iter().map(|&w| r(w)).collect::<Vec<_>>(),
                "subsequences": c.subsequences.iter().map(|q| json!({
                    "start": r(q.start), "end": r(q.end), "frames": r(q.frames),
                    "measured_accel": q.measured_accel.map(r), "category": q.category.as_str(),
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({ "label": side.label, "file": a.file, "glb": format!("glb{index}"), "channels": channels })
}

/// Text safe inside a `<script>` element: `</` (which could close it) becomes `<\/`, the same
/// string to JSON and to JavaScript.
fn script_safe(s: &str) -> String {
    s.replace("</", "<\\/")
}

/// The page, or why not (too large).
pub fn preview_html(sides: &[Side], fps: f64, bounds: Bounds) -> Result<String, String> {
    let total: usize = sides.iter().map(|s| s.glb.len()).sum();
    if total > bounds.glb_bytes {
        return Err(format!(
            "too large to preview: {total} bytes of GLB together, the page holds at most {} (--max-bytes)",
            bounds.glb_bytes
        ));
    }
    let mut notes = Vec::new();
    let data: Vec<Value> =
        sides.iter().enumerate().map(|(i, s)| side_json(s, i, bounds.channels, &mut notes)).collect();
    let data = json!({ "fps": fps, "sides": data, "notes": notes, "tool": format!("ease-gltf {}", env!("CARGO_PKG_VERSION")) });
    let b64 = base64::engine::general_purpose::STANDARD;
    let mut html = String::with_capacity(total * 4 / 3 + THREE.len() + GLTF_LOADER.len() + 65536);
    html.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n");
    html.push_str("<title>ease-gltf preview</title>\n<style>\n");
    html.push_str(STYLE);
    html.push_str("</style>\n</head><body>\n<div id=\"app\"></div>\n");
    html.push_str("<!-- three.js r147 and its GLTFLoader (npm three@0.147.0), under this license:\n");
    html.push_str(&THREE_LICENSE.replace("--", "- -"));
    html.push_str("-->\n<script>\n");
    html.push_str(THREE);
    html.push_str("\n</script>\n<script>\n");
    html.push_str(GLTF_LOADER);
    html.push_str("\n</script>\n");
    for (i, s) in sides.iter().enumerate() {
        html.push_str(&format!("<script type=\"application/octet-stream\" id=\"glb{i}\">"));
        html.push_str(&b64.encode(s.glb));
        html.push_str("</script>\n");
    }
    html.push_str("<script type=\"application/json\" id=\"data\">");
    html.push_str(&script_safe(&data.to_string()));
    html.push_str("</script>\n<script>\n");
    html.push_str(VIEWER);
    html.push_str("\n</script>\n</body></html>\n");
    Ok(html)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn script_text_cannot_close_its_element() {
        assert_eq!(script_safe(r#"{"name":"</script><b>"}"#), r#"{"name":"<\/script><b>"}"#);
        let v: Value = serde_json::from_str(&script_safe(r#"{"n":"</x>"}"#)).unwrap();
        assert_eq!(v["n"], "</x>");
    }

    #[test]
    fn the_vendored_scripts_do_not_close_their_elements() {
        for s in [THREE, GLTF_LOADER, VIEWER] {
            assert!(!s.to_ascii_lowercase().contains("</script"));
        }
    }

    #[test]
    fn seven_digits_are_kept() {
        assert_eq!(r(1.234_567_89), json!(1.234568));
        assert_eq!(r(-0.000_123_456_78), json!(-0.0001234568));
        assert_eq!(r(0.0), json!(0.0));
    }
}
