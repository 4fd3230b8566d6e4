//! Hostile and pathological input (issue 17): every case ends in one line
//! `error: <file>: <what is wrong>` and exit 1 (or works), with no output, never a panic, a hang
//! or a read outside the asset's folder.

mod common;

use common::run;
use serde_json::{json, Value};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};

/// The bytes of a track: `times` (f32) then one VEC3 per time (x = 0, 1, 2, ...).
fn track_bytes(times: &[f32]) -> Vec<u8> {
    let mut b: Vec<u8> = times.iter().flat_map(|t| t.to_le_bytes()).collect();
    for (i, _) in times.iter().enumerate() {
        for c in [i as f32, 0.5, 0.0] {
            b.extend(c.to_le_bytes());
        }
    }
    b
}

/// A .gltf whose one translation channel has keys at `times`; buffer 0 is `uri` (written as
/// `<dir>/track.bin` when `uri` is `track.bin`).
fn gltf(times: &[f32], uri: &str) -> Value {
    let n = times.len();
    json!({
        "asset": {"version": "2.0"},
        "nodes": [{"name": "Mover"}],
        "buffers": [{"byteLength": n * 16, "uri": uri}],
        "bufferViews": [
            {"buffer": 0, "byteLength": n * 4},
            {"buffer": 0, "byteOffset": n * 4, "byteLength": n * 12}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "SCALAR",
             "min": [times[0]], "max": [times[n - 1]]},
            {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"}
        ],
        "animations": [{"channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}],
                        "samplers": [{"input": 0, "output": 1}]}]
    })
}

struct Case {
    dir: tempfile::TempDir,
}

impl Case {
    /// A folder `asset/` holding `scene.gltf` (from `json`) and `track.bin` for `times`, and a
    /// `secret` beside the folder.
    fn new(json: &Value, times: &[f32]) -> Case {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("asset")).unwrap();
        std::fs::write(dir.path().join("asset/track.bin"), track_bytes(times)).unwrap();
        std::fs::write(dir.path().join("secret"), track_bytes(times)).unwrap();
        let c = Case { dir };
        c.write_json(json);
        c
    }
    fn asset(&self) -> PathBuf {
        self.dir.path().join("asset")
    }
    fn input(&self) -> PathBuf {
        self.asset().join("scene.gltf")
    }
    fn write_json(&self, json: &Value) {
        std::fs::write(self.input(), serde_json::to_vec_pretty(json).unwrap()).unwrap();
    }
    fn out(&self) -> PathBuf {
        self.dir.path().join("out.glb")
    }
    /// Runs the tool on the input; returns (exit code, stderr).
    fn run(&self, extra: &[&str]) -> (i32, String) {
        let input = self.input();
        let out = self.out();
        let mut args: Vec<&OsStr> = vec![input.as_os_str(), "-o".as_ref(), out.as_os_str(), "-q".as_ref()];
        args.extend(extra.iter().map(OsStr::new));
        let o = run(&args);
        (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned())
    }
    /// Runs the tool and asserts one error line that contains every part of `wanted`, exit 1,
    /// no output.
    fn refused(&self, extra: &[&str], wanted: &[&str]) -> String {
        let (code, err) = self.run(extra);
        assert_eq!(code, 1, "{err}");
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert!(err.starts_with(&format!("error: {}: ", self.input().display())), "{err}");
        for w in wanted {
            assert!(err.contains(w), "'{w}' not in: {err}");
        }
        assert!(!self.out().exists(), "no output on failure");
        err
    }
}

const TIMES: [f32; 3] = [0.0, 0.5, 1.0];

#[test]
fn uris_outside_the_asset_folder_are_refused() {
    for uri in ["../secret", "..%2Fsecret", "/etc/passwd", "%2Fetc%2Fpasswd", "/proc/self/environ", "sub/../../secret"]
    {
        let c = Case::new(&gltf(&TIMES, uri), &TIMES);
        std::fs::create_dir(c.asset().join("sub")).unwrap();
        let err = c.refused(&[], &["buffer 0", &format!("'{uri}'"), "refused"]);
        assert!(!err.contains("root:"), "no content of the file is shown: {err}");
    }
}

#[test]
fn allow_root_opens_a_folder_and_only_that() {
    let c = Case::new(&gltf(&TIMES, "../secret"), &TIMES);
    let root = c.dir.path().to_str().unwrap().to_string();
    let (code, err) = c.run(&["--allow-root", &root]);
    assert_eq!(code, 0, "{err}");
    assert!(c.out().exists());
    // still no absolute paths
    let c = Case::new(&gltf(&TIMES, "/etc/passwd"), &TIMES);
    c.refused(&["--allow-root", "/"], &["absolute path"]);
    let (code, err) = c.run(&["--allow-root", "/no/such/folder"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn files_inside_the_folder_are_read_as_before() {
    let c = Case::new(&gltf(&TIMES, "track.bin"), &TIMES);
    let (code, err) = c.run(&[]);
    assert_eq!(code, 0, "{err}");
    let c = Case::new(&gltf(&TIMES, "./sub/../track.bin"), &TIMES);
    std::fs::create_dir(c.asset().join("sub")).unwrap();
    assert_eq!(c.run(&[]).0, 0);
}

#[cfg(unix)]
#[test]
fn symlinks_out_devices_fifos_and_folders_are_refused() {
    let c = Case::new(&gltf(&TIMES, "link.bin"), &TIMES);
    std::os::unix::fs::symlink(c.dir.path().join("secret"), c.asset().join("link.bin")).unwrap();
    c.refused(&[], &["'link.bin'", "outside"]);
    // a symlink to a file inside is fine
    let c = Case::new(&gltf(&TIMES, "link.bin"), &TIMES);
    std::os::unix::fs::symlink(c.asset().join("track.bin"), c.asset().join("link.bin")).unwrap();
    assert_eq!(c.run(&[]).0, 0);

    let c = Case::new(&gltf(&TIMES, "zero.bin"), &TIMES);
    std::os::unix::fs::symlink("/dev/zero", c.asset().join("zero.bin")).unwrap();
    c.refused(&["--allow-root", "/"], &["'zero.bin'", "a device"]);
    let c = Case::new(&gltf(&TIMES, "fifo.bin"), &TIMES);
    mkfifo(&c.asset().join("fifo.bin"));
    c.refused(&[], &["'fifo.bin'", "a FIFO"]);
    let c = Case::new(&gltf(&TIMES, "folder.bin"), &TIMES);
    std::fs::create_dir(c.asset().join("folder.bin")).unwrap();
    c.refused(&[], &["'folder.bin'", "a folder"]);
}

#[cfg(unix)]
fn mkfifo(p: &Path) {
    let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

#[cfg(unix)]
#[test]
fn the_input_must_be_a_regular_file() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("in.glb");
    mkfifo(&fifo);
    let out = dir.path().join("out.glb");
    for input in [fifo.as_path(), Path::new("/dev/zero"), dir.path()] {
        let o = run(&[input.as_os_str(), "-o".as_ref(), out.as_os_str()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains("not a regular file"), "{err}");
        assert!(!out.exists());
    }
}

#[test]
fn images_outside_the_folder_are_refused_and_named_with_the_input() {
    let mut j = gltf(&TIMES, "track.bin");
    j["images"] = json!([{"uri": "../secret"}]);
    let c = Case::new(&j, &TIMES);
    c.refused(&[], &["image 0", "'../secret'", "refused"]);
    j["images"] = json!([{"uri": "missing.png"}]);
    let c = Case::new(&j, &TIMES);
    c.refused(&[], &["image 0", "cannot read 'missing.png': no such file"]);
}

#[test]
fn a_percent_before_a_multibyte_character_is_a_file_name() {
    let c = Case::new(&gltf(&TIMES, "%aé.bin"), &TIMES);
    c.refused(&[], &["cannot read '%aé.bin': no such file"]);
    std::fs::copy(c.asset().join("track.bin"), c.asset().join("%aé.bin")).unwrap();
    assert_eq!(c.run(&[]).0, 0);
}

/// The input with `f` applied to its JSON.
fn edited(f: impl FnOnce(&mut Value)) -> Case {
    let mut j = gltf(&TIMES, "track.bin");
    f(&mut j);
    Case::new(&j, &TIMES)
}

#[test]
fn offsets_strides_and_counts_that_overflow_are_errors() {
    // accessor byteOffset 2^64 - 8 used to wrap around to byte 8 (exit 0, wrong data)
    edited(|j| j["accessors"][1]["byteOffset"] = json!(u64::MAX - 7)).refused(&[], &["accessor 1 is out of bounds"]);
    // byteStride 2^63 with count 3: stride × 2 wrapped to 0
    edited(|j| j["bufferViews"][1]["byteStride"] = json!(1u64 << 63)).refused(&[], &["accessor 1 is out of bounds"]);
    // count 2^62 without a bufferView: a capacity overflow
    edited(|j| {
        j["accessors"][1] = json!({"componentType": 5126, "count": 1u64 << 62, "type": "VEC3"});
    })
    .refused(&[], &["accessor 1 has no bufferView", "--max-accessor-bytes"]);
    // count 2^31 without a bufferView: 16 GiB asked for
    edited(|j| {
        j["accessors"][1] = json!({"componentType": 5126, "count": 1u64 << 31, "type": "VEC3"});
    })
    .refused(&[], &["more than the limit of 1073741824", "--max-accessor-bytes"]);
    // sparse indices byteOffset 2^64 - 4
    edited(|j| {
        j["accessors"][1]["sparse"] = json!({"count": 1,
            "indices": {"bufferView": 0, "byteOffset": u64::MAX - 3, "componentType": 5125},
            "values": {"bufferView": 1}});
    })
    .refused(&[], &["sparse", "out of bounds"]);
    // sparse count 2^62
    edited(|j| {
        j["accessors"][1]["sparse"] = json!({"count": 1u64 << 62,
            "indices": {"bufferView": 0, "componentType": 5125}, "values": {"bufferView": 1}});
    })
    .refused(&[], &["sparse", "out of bounds"]);
    // a bufferView past the end of its buffer by 2^64 - 1
    edited(|j| j["bufferViews"][1]["byteLength"] = json!(u64::MAX)).refused(&[], &["bufferView 1", "out of bounds"]);
}

#[test]
fn counts_that_are_not_integers_are_named_as_they_are() {
    for (count, shown) in [(json!(-1), "count -1"), (json!(1.5), "count 1.5"), (json!("4"), "count \"4\"")] {
        edited(|j| j["accessors"][1]["count"] = count).refused(&[], &[shown, "not a non-negative integer"]);
    }
    edited(|j| {
        j["accessors"][1].as_object_mut().unwrap().remove("count");
    })
    .refused(&[], &["accessor 1 has no count"]);
}

#[test]
fn huge_time_spans_are_refused_before_any_work() {
    for (t0, t1) in [(0.0, 1e30), (0.0, f32::MAX), (-1e30, 0.0), (0.0, 1e9), (0.0, 1e6)] {
        let times = [t0, t1];
        let c = Case::new(&gltf(&times, "track.bin"), &times);
        c.refused(&[], &["frames", "more than the limit of 1000000 frames per channel", "--max-frames"]);
    }
    // raised, a long span is eased; lowered, a short one is refused
    let times = [0.0, 50_000.0];
    let c = Case::new(&gltf(&times, "track.bin"), &times);
    c.refused(&[], &["1200000 frames at 24 fps"]);
    assert_eq!(c.run(&["--max-frames", "1300000", "--keys", "input"]).0, 0);
    let c = Case::new(&gltf(&TIMES, "track.bin"), &TIMES);
    c.refused(&["--max-frames", "10"], &["24 frames", "limit of 10"]);
}

/// A CUBICSPLINE .gltf with two keys at (x0, 0, 0) and (x1, 0, 0), zero tangents.
fn cubic(x0: f32, x1: f32) -> (Value, Vec<u8>) {
    let mut b: Vec<u8> = [0.0f32, 1.0].iter().flat_map(|t| t.to_le_bytes()).collect();
    for x in [x0, x1] {
        for v in [0.0, 0.0, 0.0, x, 0.0, 0.0, 0.0, 0.0, 0.0] {
            b.extend(v.to_le_bytes());
        }
    }
    let j = json!({
        "asset": {"version": "2.0"},
        "nodes": [{"name": "Mover"}],
        "buffers": [{"byteLength": b.len(), "uri": "track.bin"}],
        "bufferViews": [{"buffer": 0, "byteLength": 8}, {"buffer": 0, "byteOffset": 8, "byteLength": 72}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0.0], "max": [1.0]},
            {"bufferView": 1, "componentType": 5126, "count": 6, "type": "VEC3"}
        ],
        "animations": [{"channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}],
                        "samplers": [{"input": 0, "output": 1, "interpolation": "CUBICSPLINE"}]}]
    });
    (j, b)
}

#[test]
fn short_cubic_segments_far_from_the_origin_are_eased() {
    // x = 100 → 100.01 with zero tangents: the length subdivision never met its tolerance
    // (2 GiB, abort); x = 10 moving 1 mm: 6.8 s, 1.28 GB
    for (x0, x1) in [(100.0, 100.01), (10.0, 10.001), (1e6, 1e6 + 0.125)] {
        let (j, b) = cubic(x0, x1);
        let c = Case::new(&j, &TIMES);
        std::fs::write(c.asset().join("track.bin"), b).unwrap();
        let input = c.input();
        let out = c.dir.path().join("out.glb");
        let report = common::ease(&input, &out, &["--keys", "input"]);
        let len = report["channels"][0]["subsequences"][0]["length"].as_f64().unwrap_or(f64::NAN);
        let want = (x1 as f64) - (x0 as f64);
        assert!((len - want).abs() <= 1e-9 * want, "{x0} → {x1}: length {len}, want {want}: {report}");
    }
}

#[test]
fn a_glb_with_its_bin_chunk_first_is_named_so() {
    let json = br#"{"asset":{"version":"2.0"}}"#;
    let mut glb = b"glTF".to_vec();
    let total = 12 + 8 + 4 + 8 + json.len() + (4 - json.len() % 4) % 4;
    glb.extend(2u32.to_le_bytes());
    glb.extend((total as u32).to_le_bytes());
    glb.extend(4u32.to_le_bytes());
    glb.extend(0x004E_4942u32.to_le_bytes());
    glb.extend([0; 4]);
    let mut j = json.to_vec();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    glb.extend((j.len() as u32).to_le_bytes());
    glb.extend(0x4E4F_534Au32.to_le_bytes());
    glb.extend(j);
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("bin_first.glb");
    std::fs::write(&input, glb).unwrap();
    let out = dir.path().join("out.glb");
    let o = run(&[input.as_os_str(), "-o".as_ref(), out.as_os_str()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("the first chunk of a GLB must be its JSON chunk"), "{err}");
}

/// Runs `ease-gltf batch` on `lib` into `out` with a JSON Lines report; returns (exit code,
/// stderr, report lines).
fn batch(lib: &Path, out: &Path) -> (i32, String, Vec<Value>) {
    batch_with(lib, out, &[])
}

fn batch_with(lib: &Path, out: &Path, extra: &[&str]) -> (i32, String, Vec<Value>) {
    let rep = out.with_extension("jsonl");
    let o = std::process::Command::new(common::bin())
        .arg("batch")
        .args([lib.as_os_str(), "-o".as_ref(), out.as_os_str(), "--report".as_ref(), rep.as_os_str()])
        .args(["--jobs", "1", "-q", "--keys", "input"])
        .args(extra)
        .output()
        .unwrap();
    let text = std::fs::read_to_string(&rep).unwrap_or_default();
    let lines = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned(), lines)
}

/// A library `lib/` of two assets in folders `a/` and `b/` sharing `lib/common/track.bin`.
fn library(t: &Path) -> PathBuf {
    let lib = t.join("lib");
    for d in ["a", "b", "common"] {
        std::fs::create_dir_all(lib.join(d)).unwrap();
    }
    std::fs::write(lib.join("common/track.bin"), track_bytes(&TIMES)).unwrap();
    for d in ["a", "b"] {
        let j = gltf(&TIMES, "../common/track.bin");
        std::fs::write(lib.join(d).join("scene.gltf"), serde_json::to_vec(&j).unwrap()).unwrap();
    }
    std::fs::write(t.join("secret"), track_bytes(&TIMES)).unwrap();
    lib
}

#[test]
fn a_batch_reads_inside_its_library_and_refuses_beyond_it() {
    let t = tempfile::tempdir().unwrap();
    let lib = library(t.path());
    let j = gltf(&TIMES, "../../secret");
    std::fs::write(lib.join("b/scene.gltf"), serde_json::to_vec(&j).unwrap()).unwrap();
    let out = t.path().join("out");
    let (code, err, lines) = batch(&lib, &out);
    assert_eq!(code, 1, "{err}");
    assert_eq!(lines.len(), 2);
    let status = |rel: &str| {
        let l = lines.iter().find(|l| l["input"].as_str().unwrap().ends_with(rel)).unwrap();
        (l["status"].as_str().unwrap().to_string(), l["error"].as_str().unwrap_or("").to_string())
    };
    assert_eq!(status("a/scene.gltf").0, "eased", "a file of the library may read another folder of it");
    let (s, e) = status("b/scene.gltf");
    assert_eq!(s, "failed");
    assert!(e.contains("'../../secret'") && e.contains("refused"), "{e}");
    assert!(!out.join("b/scene.gltf").exists());
}

#[cfg(unix)]
#[test]
fn a_dangling_symlink_or_a_loop_in_a_library_is_a_failed_entry_and_the_rest_goes_on() {
    let t = tempfile::tempdir().unwrap();
    let lib = library(t.path());
    std::os::unix::fs::symlink(t.path().join("nowhere.glb"), lib.join("a/broken.glb")).unwrap();
    std::os::unix::fs::symlink(&lib, lib.join("b/loop")).unwrap();
    std::os::unix::fs::symlink(t.path().join("nowhere.txt"), lib.join("a/notes.txt")).unwrap();
    let out = t.path().join("out");
    let (code, err, lines) = batch(&lib, &out);
    assert_eq!(code, 1, "{err}");
    let failed: Vec<_> = lines.iter().filter(|l| l["status"] == "failed").collect();
    let eased = lines.iter().filter(|l| l["status"] == "eased").count();
    assert_eq!(eased, 2, "{lines:?}");
    assert_eq!(failed.len(), 2, "the dangling .glb and the loop, not the .txt: {lines:?}");
    let errors: Vec<&str> = failed.iter().map(|l| l["error"].as_str().unwrap()).collect();
    assert!(errors.iter().any(|e| e.contains("broken.glb: cannot read: a dangling symlink")), "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("loop: cannot read: a symlink loop")), "{errors:?}");
}

#[cfg(unix)]
#[test]
fn a_batch_never_hashes_a_fifo_or_a_device() {
    let t = tempfile::tempdir().unwrap();
    let lib = library(t.path());
    let j = gltf(&TIMES, "fifo.bin");
    std::fs::write(lib.join("b/scene.gltf"), serde_json::to_vec(&j).unwrap()).unwrap();
    mkfifo(&lib.join("b/fifo.bin"));
    let out = t.path().join("out");
    let (code, err, lines) = batch(&lib, &out);
    assert_eq!(code, 1, "{err}");
    let failed: Vec<_> = lines.iter().filter(|l| l["status"] == "failed").collect();
    assert_eq!(failed.len(), 1);
    assert!(failed[0]["error"].as_str().unwrap().contains("a FIFO"), "{failed:?}");
}

#[test]
fn a_gltf_that_cannot_be_written_leaves_the_previous_set() {
    let c = Case::new(&gltf(&TIMES, "track.bin"), &TIMES);
    let out = c.dir.path().join("out.gltf");
    std::fs::create_dir(&out).unwrap(); // a folder of that name
    std::fs::write(c.dir.path().join("out.bin"), "old").unwrap();
    let input = c.input();
    let o = run(&[input.as_os_str(), "-o".as_ref(), out.as_os_str(), "-q".as_ref()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("a folder of that name"), "{err}");
    assert_eq!(std::fs::read(c.dir.path().join("out.bin")).unwrap(), b"old");
}

/// The image URIs of a written .gltf.
fn image_uris(gltf: &Path) -> Vec<String> {
    let j: Value = serde_json::from_slice(&std::fs::read(gltf).unwrap()).unwrap();
    j["images"].as_array().unwrap().iter().map(|i| i["uri"].as_str().unwrap().to_string()).collect()
}

#[test]
fn copied_images_never_overwrite_what_is_not_this_output() {
    let mut j = gltf(&TIMES, "track.bin");
    j["images"] = json!([{"uri": "../t1/wood.png"}, {"uri": "../t2/wood.png"}]);
    let c = Case::new(&j, &TIMES);
    let root = c.dir.path().to_str().unwrap().to_string();
    for (d, bytes) in [("t1", "one"), ("t2", "two")] {
        std::fs::create_dir(c.dir.path().join(d)).unwrap();
        std::fs::write(c.dir.path().join(d).join("wood.png"), bytes).unwrap();
    }
    let out_dir = c.dir.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    std::fs::write(out_dir.join("wood.png"), "unrelated").unwrap();
    let out = out_dir.join("scene.gltf");
    let input = c.input();
    let args =
        [input.as_os_str(), "-o".as_ref(), out.as_os_str(), "-q".as_ref(), "--allow-root".as_ref(), root.as_ref()];
    let o = run(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(out_dir.join("wood.png")).unwrap(), b"unrelated");
    assert_eq!(image_uris(&out), ["wood_1.png", "wood_2.png"]);
    assert_eq!(std::fs::read(out_dir.join("wood_1.png")).unwrap(), b"one");
    assert_eq!(std::fs::read(out_dir.join("wood_2.png")).unwrap(), b"two");
    // run again after an image changed: this output's own copies are replaced, no new names
    std::fs::write(c.dir.path().join("t2/wood.png"), "TWO").unwrap();
    let o = run(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(image_uris(&out), ["wood_1.png", "wood_2.png"]);
    assert_eq!(std::fs::read(out_dir.join("wood_2.png")).unwrap(), b"TWO");
    assert_eq!(std::fs::read(out_dir.join("wood.png")).unwrap(), b"unrelated");
}

#[test]
fn the_inputs_images_are_protected_like_its_buffers() {
    let mut j = gltf(&TIMES, "track.bin");
    j["images"] = json!([{"uri": "tex.bin", "mimeType": "image/png"}]);
    let c = Case::new(&j, &TIMES);
    std::fs::write(c.asset().join("tex.bin"), "image").unwrap();
    let input = c.input();
    let out = c.asset().join("tex.gltf");
    let o = run(&[input.as_os_str(), "-o".as_ref(), out.as_os_str(), "-q".as_ref()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_ne!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("overwrite the input's image 0"), "{err}");
    assert_eq!(std::fs::read(c.asset().join("tex.bin")).unwrap(), b"image");
    assert!(!out.exists());
}

/// The JSON chunk of a GLB output.
fn glb_json(path: &Path) -> Value {
    let b = std::fs::read(path).unwrap();
    let len = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&b[20..20 + len]).unwrap()
}

#[test]
fn an_image_that_cannot_be_read_is_the_inputs_error() {
    // read only when the output is written: the error names the input, not the output
    let mut j = gltf(&TIMES, "track.bin");
    j["images"] = json!([{"uri": "tex.dat"}]);
    let c = Case::new(&j, &TIMES);
    std::fs::write(c.asset().join("tex.dat"), b"not an image").unwrap();
    c.refused(&[], &["image 0: cannot tell the media type of 'tex.dat'"]);
}

#[test]
fn a_driver_the_file_lacks_or_names_twice_is_the_files_error() {
    let c = edited(|j| j["nodes"] = json!([{"name": "Mover"}, {"name": "Hand"}]));
    c.refused(&["--driver", "Head"], &["--driver: no node 'Head' (nodes: 'Mover', 'Hand')"]);
    // two nodes named Head: an error naming both (picking the first would retime by the wrong part)
    let c = edited(|j| j["nodes"] = json!([{"name": "Head"}, {"name": "Mover"}, {"name": "Head"}]));
    c.refused(&["--driver", "Head"], &["2 nodes are named 'Head' (nodes 0, 2)", "by its index"]);
    let (code, err) = c.run(&["--driver", "0"]);
    assert_eq!(code, 0, "an index names one of them: {err}");
}

#[test]
fn cyclic_or_self_parented_hierarchies_are_refused_in_every_mode() {
    let modes: [&[&str]; 5] = [
        &[],
        &["--warp", "none"],
        &["--keys", "input"],
        &["--driver", "Mover"],
        &["--driver", "Mover", "--space", "world"],
    ];
    let self_parented = edited(|j| j["nodes"] = json!([{"name": "Mover", "children": [0]}]));
    let cycle = edited(|j| j["nodes"] = json!([{"name": "Mover", "children": [1]}, {"children": [0]}]));
    for extra in modes {
        self_parented.refused(extra, &["node 0 is its own ancestor (the node hierarchy has a cycle)"]);
        cycle.refused(extra, &["is its own ancestor", "cycle"]);
    }
    let o = run(&["analyze".as_ref(), cycle.input().as_os_str()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cycle"));
}

/// A chain of `n` nodes below the animated node 0.
fn chain(n: usize) -> Case {
    edited(|j| {
        let mut nodes: Vec<Value> = (0..n).map(|i| json!({"children": [i + 1], "translation": [0.1, 0, 0]})).collect();
        nodes.push(json!({"name": "Leaf"}));
        nodes[0]["name"] = json!("Mover");
        j["nodes"] = Value::from(nodes);
    })
}

#[test]
fn a_hierarchy_deeper_than_the_limit_is_refused_with_the_flag_that_raises_it() {
    let c = chain(300);
    c.refused(&["--max-depth", "299"], &["node 300 is more than 299 levels below its root", "--max-depth raises it"]);
    for extra in [&["--max-depth", "300"][..], &["--max-depth", "300", "--driver", "Leaf", "--space", "world"]] {
        let (code, err) = c.run(extra);
        assert_eq!(code, 0, "{err}");
    }
    // the leaf's world path: the root's motion, 300 levels up
    let report = common::ease(&c.input(), &c.out(), &["--max-depth", "300", "--driver", "Leaf", "--space", "world"]);
    assert_eq!(report["warps"][0]["node_name"], "Leaf", "{report}");
    let length: f64 =
        report["warps"][0]["subsequences"].as_array().unwrap().iter().map(|s| s["length"].as_f64().unwrap()).sum();
    assert!((length - 2.0).abs() < 1e-9, "the root moves 2 units: {length}");
}

#[test]
fn retimed_channels_new_accessors_keep_the_old_ones_name_and_extras() {
    let c = edited(|j| {
        j["accessors"][0]["name"] = json!("Mover times");
        j["accessors"][0]["extras"] = json!({"take": 3});
        j["accessors"][1]["name"] = json!("Mover positions");
        j["accessors"][1]["extras"] = json!({"units": "m"});
    });
    let (code, err) = c.run(&["--accel", "0.3"]);
    assert_eq!(code, 0, "{err}");
    let out = glb_json(&c.out());
    let s = &out["animations"][0]["samplers"][0];
    let acc = |key: &str| &out["accessors"][s[key].as_u64().unwrap() as usize];
    assert!(acc("input")["count"].as_u64().unwrap() > 3, "retimed: {}", acc("input"));
    assert_eq!(acc("input")["name"], "Mover times");
    assert_eq!(acc("input")["extras"], json!({"take": 3}));
    assert_eq!(acc("output")["name"], "Mover positions");
    assert_eq!(acc("output")["extras"], json!({"units": "m"}));
}

#[test]
fn a_batch_takes_the_same_limit_flags_and_a_file_over_one_is_a_failed_entry() {
    let t = tempfile::tempdir().unwrap();
    let lib = library(t.path());
    // b/ is 100 s long: 2,401 frames at 24 fps
    let long = [0.0, 50.0, 100.0];
    std::fs::write(lib.join("b/long.bin"), track_bytes(&long)).unwrap();
    std::fs::write(lib.join("b/scene.gltf"), serde_json::to_vec(&gltf(&long, "long.bin")).unwrap()).unwrap();
    let out = t.path().join("out");
    let (code, err, lines) = batch_with(&lib, &out, &["--max-frames", "1000"]);
    assert_eq!(code, 1, "{err}");
    let status = |dir: &str| lines.iter().find(|l| l["input"].as_str().unwrap().contains(dir)).unwrap().clone();
    assert_eq!(status("/a/")["status"], "eased");
    let b = status("/b/");
    assert_eq!(b["status"], "failed");
    let msg = b["error"].as_str().unwrap();
    assert!(msg.contains("more than the limit of 1000 frames per channel (--max-frames raises it)"), "{msg}");
    let (code, err, _) = batch_with(&lib, &out, &["--max-frames", "3000", "--max-depth", "0"]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_buffer_over_the_limit_is_refused_before_it_is_read_and_the_flag_raises_it() {
    // declared larger than a GLB can hold (and than the file): the limit is said first
    let c = edited(|j| j["buffers"][0]["byteLength"] = json!(5_000_000_000u64));
    c.refused(
        &[],
        &["buffer 0 has a byteLength of 5000000000 bytes, more than the limit of 4294967296 (--max-buffer-bytes raises it)"],
    );
    let c = edited(|_| {});
    c.refused(&["--max-buffer-bytes", "47"], &["buffer 0 has a byteLength of 48 bytes", "limit of 47"]);
    assert_eq!(c.run(&["--max-buffer-bytes", "48"]).0, 0);
}

#[test]
fn an_image_over_the_limit_is_refused_before_it_is_read_and_the_flag_raises_it() {
    let mut j = gltf(&TIMES, "track.bin");
    j["images"] = json!([{"uri": "wood.png"}]);
    let c = Case::new(&j, &TIMES);
    // a sparse file: its size is checked, its bytes are never read
    let f = std::fs::File::create(c.asset().join("wood.png")).unwrap();
    f.set_len((1 << 30) + 1).unwrap();
    c.refused(
        &[],
        &["image 0: 'wood.png' is 1073741825 bytes, more than the limit of 1073741824 (--max-image-bytes raises it)"],
    );
    f.set_len(100).unwrap();
    c.refused(&["--max-image-bytes", "99"], &["'wood.png' is 100 bytes", "limit of 99"]);
    assert_eq!(c.run(&["--max-image-bytes", "100"]).0, 0);
    let out = c.dir.path().join("out.gltf");
    let o = run(&[c.input().as_os_str(), "-o".as_ref(), out.as_os_str(), "-q".as_ref()]);
    assert!(o.status.success(), "copied beside a .gltf: {}", String::from_utf8_lossy(&o.stderr));
}

/// Runs `ease-gltf <sub> <input> [extra]`; returns (exit code, stderr).
fn subcommand(sub: &str, input: &Path, extra: &[&str]) -> (i32, String) {
    let o = std::process::Command::new(common::bin()).arg(sub).arg(input).args(extra).output().unwrap();
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn the_analysis_subcommands_and_preview_take_the_same_limits_and_frame_rule() {
    let c = edited(|_| {});
    let t = c.dir.path();
    let html = t.join("p.html");
    let svg = t.join("p.svg");
    let html_args = ["-o", html.to_str().unwrap()];
    let svg_args = ["-o", svg.to_str().unwrap()];
    let cases: [(&str, &[&str]); 4] = [("analyze", &[]), ("chart", &[]), ("plot", &svg_args), ("preview", &html_args)];
    for (sub, args) in cases {
        let (code, err) = subcommand(sub, &c.input(), args);
        assert_eq!(code, 0, "{sub}: {err}");
        for (flag, line) in [
            (
                "--max-buffer-bytes",
                "buffer 0 has a byteLength of 48 bytes, more than the limit of 10 (--max-buffer-bytes raises it)",
            ),
            ("--max-frames", "more than the limit of 10 frames per channel (--max-frames raises it)"),
        ] {
            let (code, err) = subcommand(sub, &c.input(), &[args, &[flag, "10"]].concat());
            assert_eq!(code, 1, "{sub} {flag}: {err}");
            assert_eq!(err.lines().count(), 1, "{sub}: {err}");
            assert!(err.starts_with(&format!("error: {}: ", c.input().display())), "{sub}: {err}");
            assert!(err.contains(line), "{sub} {flag}: {err}");
        }
    }
    // a span that easing refuses is refused by the analysis too, before it is sampled
    let times = [0.0, 1e9];
    let c = Case::new(&gltf(&times, "track.bin"), &times);
    for sub in ["analyze", "chart"] {
        let (code, err) = subcommand(sub, &c.input(), &[]);
        assert_eq!(code, 1, "{sub}: {err}");
        assert!(err.contains("more than the limit of 1000000 frames per channel (--max-frames raises it)"), "{err}");
    }
}

/// Every file's name below `dir`, recursively (hidden ones too), sorted.
fn tree(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().display().to_string());
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_file_over_the_batch_time_limit_is_a_failed_entry_and_leaves_its_previous_output() {
    let t = tempfile::tempdir().unwrap();
    let lib = library(t.path());
    // b/ is 11 hours long at 24 fps, 960,001 frames: within --max-frames, slow to bake
    let long = [0.0, 20_000.0, 40_000.0];
    std::fs::write(lib.join("b/long.bin"), track_bytes(&long)).unwrap();
    std::fs::write(lib.join("b/scene.gltf"), serde_json::to_vec(&gltf(&long, "long.bin")).unwrap()).unwrap();
    let out = t.path().join("out");
    // each file in a child process, well within the limit: the outcomes are the in-process ones
    let (code, err, lines) = batch_with(&lib, &out, &["--file-timeout", "600"]);
    assert_eq!(code, 0, "{err}");
    assert!(lines.iter().all(|l| l["status"] == "eased" && l["channels"] == 1), "{lines:?}");
    let before = tree(&out);
    assert_eq!(before, ["a/scene.bin", "a/scene.gltf", "b/scene.bin", "b/scene.gltf"]);
    let old = std::fs::read(out.join("b/scene.bin")).unwrap();
    // changed, then given far less time than it needs
    std::fs::write(lib.join("b/scene.gltf"), serde_json::to_vec(&gltf(&long, "long.bin")).unwrap()).unwrap();
    let (code, err, lines) = batch_with(&lib, &out, &["--file-timeout", "0.05", "--accel", "0.2"]);
    assert_eq!(code, 1, "{err}");
    let b = lines.iter().find(|l| l["input"].as_str().unwrap().contains("/b/")).unwrap();
    assert_eq!(b["status"], "failed");
    let msg = b["error"].as_str().unwrap();
    assert!(msg.ends_with("scene.gltf: took longer than --file-timeout 0.05 s"), "{msg}");
    assert_eq!(tree(&out), before, "no partial output, no temporary file");
    assert_eq!(std::fs::read(out.join("b/scene.bin")).unwrap(), old, "the previous output stands");
}
