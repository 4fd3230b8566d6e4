//! Coherent retiming (issue 6): every channel that follows a time warp τ must, at each output
//! time h of τ, give the input's value at τ(h). Files are read back independently: with the
//! `gltf` crate, or (for KHR_animation_pointer, which it cannot parse) from the JSON and the
//! buffer directly; channels are evaluated with the spec's formulas written again here (glam's
//! slerp for rotations).

mod common;
use common::*;
use glam::DQuat;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Interp {
    Linear,
    Step,
    Cubic,
}

/// One channel as read independently: what it animates, keys, flat values.
#[derive(Clone, Debug)]
struct Chan {
    times: Vec<f64>,
    values: Vec<f64>,
    width: usize,
    interp: Interp,
}

/// Channels of one animation by target ("N/translation", "N/rotation", "N/scale",
/// "N/weights", or a pointer).
type Anim = BTreeMap<String, Chan>;

fn is_rotation(target: &str) -> bool {
    target.ends_with("/rotation")
}

impl Chan {
    fn value(&self, k: usize) -> &[f64] {
        let w = self.width;
        let at = if self.interp == Interp::Cubic { (3 * k + 1) * w } else { k * w };
        &self.values[at..at + w]
    }

    /// The spec's interpolation (glTF 2.0 Appendix C), clamped outside the keys.
    fn eval(&self, t: f64, rotation: bool) -> Vec<f64> {
        let n = self.times.len();
        if t <= self.times[0] {
            return self.value(0).to_vec();
        }
        if t >= self.times[n - 1] {
            return self.value(n - 1).to_vec();
        }
        let i = self.times.iter().rposition(|&x| x <= t).unwrap();
        let (t0, t1) = (self.times[i], self.times[i + 1]);
        let u = (t - t0) / (t1 - t0);
        let (a, b) = (self.value(i), self.value(i + 1));
        match self.interp {
            Interp::Step => a.to_vec(),
            Interp::Linear if rotation => {
                let q = DQuat::from_slice(a).slerp(DQuat::from_slice(b), u);
                q.to_array().to_vec()
            }
            Interp::Linear => (0..self.width).map(|c| a[c] + u * (b[c] - a[c])).collect(),
            Interp::Cubic => {
                let w = self.width;
                let dt = t1 - t0;
                let out_t = &self.values[(3 * i + 2) * w..(3 * i + 3) * w];
                let in_t = &self.values[(3 * (i + 1)) * w..(3 * (i + 1) + 1) * w];
                let (s2, s3) = (u * u, u * u * u);
                let mut v: Vec<f64> = (0..w)
                    .map(|c| {
                        (2.0 * s3 - 3.0 * s2 + 1.0) * a[c]
                            + (s3 - 2.0 * s2 + u) * dt * out_t[c]
                            + (-2.0 * s3 + 3.0 * s2) * b[c]
                            + (s3 - s2) * dt * in_t[c]
                    })
                    .collect();
                if rotation {
                    let len = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                    v.iter_mut().for_each(|x| *x /= len);
                }
                v
            }
        }
    }
}

/// Every animation of a file read with the `gltf` crate.
fn read_with_gltf_crate(path: &Path) -> Vec<Anim> {
    let (doc, buffers, _) =
        gltf::import(path).unwrap_or_else(|e| panic!("gltf crate cannot read {}: {e}", path.display()));
    use gltf::animation::util::ReadOutputs;
    doc.animations()
        .map(|a| {
            let mut anim = Anim::new();
            for ch in a.channels() {
                let r = ch.reader(|b| Some(&buffers[b.index()]));
                let times: Vec<f64> = r.read_inputs().unwrap().map(|t| t as f64).collect();
                let (values, prop): (Vec<f64>, &str) = match r.read_outputs().unwrap() {
                    ReadOutputs::Translations(v) => (v.flat_map(|x| x.map(|c| c as f64)).collect(), "translation"),
                    ReadOutputs::Rotations(v) => (v.into_f32().flat_map(|x| x.map(|c| c as f64)).collect(), "rotation"),
                    ReadOutputs::Scales(v) => (v.flat_map(|x| x.map(|c| c as f64)).collect(), "scale"),
                    ReadOutputs::MorphTargetWeights(v) => (v.into_f32().map(|c| c as f64).collect(), "weights"),
                };
                let interp = match ch.sampler().interpolation() {
                    gltf::animation::Interpolation::Linear => Interp::Linear,
                    gltf::animation::Interpolation::Step => Interp::Step,
                    gltf::animation::Interpolation::CubicSpline => Interp::Cubic,
                };
                let per_key = if interp == Interp::Cubic { 3 } else { 1 };
                let width = values.len() / (times.len() * per_key);
                let target = format!("{}/{prop}", ch.target().node().index());
                anim.insert(target, Chan { times, values, width, interp });
            }
            anim
        })
        .collect()
}

/// Every animation of a file read from its JSON and buffers directly (FLOAT accessors, tightly
/// packed or strided, GLB or .gltf with data URIs or files); pointer channels by their pointer.
fn read_json(path: &Path) -> Vec<Anim> {
    let bytes = std::fs::read(path).unwrap();
    let (json, bin): (Value, Option<Vec<u8>>) = if bytes.starts_with(b"glTF") {
        let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        let json = serde_json::from_slice(&bytes[20..20 + len]).unwrap();
        let rest = &bytes[20 + len..];
        let bin = (rest.len() >= 8).then(|| {
            let blen = u32::from_le_bytes(rest[0..4].try_into().unwrap()) as usize;
            rest[8..8 + blen].to_vec()
        });
        (json, bin)
    } else {
        (serde_json::from_slice(&bytes).unwrap(), None)
    };
    let buffers: Vec<Vec<u8>> = json["buffers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| match b.get("uri").and_then(Value::as_str) {
            None => bin.clone().unwrap(),
            Some(u) if u.starts_with("data:") => {
                use base64::Engine;
                base64::engine::general_purpose::STANDARD.decode(u.split_once(',').unwrap().1).unwrap()
            }
            Some(u) => std::fs::read(path.parent().unwrap().join(u)).unwrap(),
        })
        .collect();
    let read = |i: usize| -> (Vec<f64>, usize) {
        let acc = &json["accessors"][i];
        assert_eq!(acc["componentType"], 5126, "FLOAT accessors only");
        let comps = match acc["type"].as_str().unwrap() {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" => 4,
            t => panic!("type {t}"),
        };
        let count = acc["count"].as_u64().unwrap() as usize;
        let view = &json["bufferViews"][acc["bufferView"].as_u64().unwrap() as usize];
        let data = &buffers[view["buffer"].as_u64().unwrap() as usize];
        let base = view.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize
            + acc.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
        let stride = view.get("byteStride").and_then(Value::as_u64).map_or(4 * comps, |s| s as usize);
        let mut out = Vec::with_capacity(count * comps);
        for e in 0..count {
            for c in 0..comps {
                let at = base + e * stride + 4 * c;
                out.push(f32::from_le_bytes(data[at..at + 4].try_into().unwrap()) as f64);
            }
        }
        (out, comps)
    };
    json["animations"]
        .as_array()
        .map(|v| v.as_slice())
        .unwrap_or(&[])
        .iter()
        .map(|a| {
            let mut anim = Anim::new();
            for ch in a["channels"].as_array().unwrap() {
                let s = &a["samplers"][ch["sampler"].as_u64().unwrap() as usize];
                let (times, _) = read(s["input"].as_u64().unwrap() as usize);
                let (values, _) = read(s["output"].as_u64().unwrap() as usize);
                let interp = match s.get("interpolation").and_then(Value::as_str).unwrap_or("LINEAR") {
                    "STEP" => Interp::Step,
                    "CUBICSPLINE" => Interp::Cubic,
                    _ => Interp::Linear,
                };
                let t = &ch["target"];
                let target = match t.get("node").and_then(Value::as_u64) {
                    Some(n) => format!("{n}/{}", t["path"].as_str().unwrap()),
                    None => t["extensions"]["KHR_animation_pointer"]["pointer"].as_str().unwrap().to_string(),
                };
                let per_key = if interp == Interp::Cubic { 3 } else { 1 };
                let width = values.len() / (times.len() * per_key);
                anim.insert(target, Chan { times, values, width, interp });
            }
            anim
        })
        .collect()
}

/// Largest errors of one comparison: rotations as angles (rad), other values relative to
/// max(1, |value|).
#[derive(Clone, Copy, Debug, Default)]
struct Errors {
    frames: usize,
    /// Largest |τ(h) - h|: how far the warp moves the input's clock (0 would test nothing).
    shift: f64,
    values: usize,
    rotation: f64,
    other: f64,
}

impl Errors {
    fn max(&self) -> f64 {
        self.rotation.max(self.other)
    }
}

fn compare(want: &[f64], got: &[f64], rotation: bool, e: &mut Errors) {
    e.values += 1;
    if rotation {
        let (a, b) = (DQuat::from_slice(want).normalize(), DQuat::from_slice(got).normalize());
        e.rotation = e.rotation.max(2.0 * a.dot(b).abs().min(1.0).acos());
    } else {
        for (x, y) in want.iter().zip(got) {
            e.other = e.other.max((x - y).abs() / x.abs().max(1.0));
        }
    }
}

/// For every warp of `report`: at each of its output times h, every channel that follows it
/// (driver mode: every channel of the animation; node mode: the node's channels) gives in
/// `output` the value `input` has at τ(h).
fn check_warps(input: &[Anim], output: &[Anim], report: &Value) -> Errors {
    let mut e = Errors::default();
    for w in report["warps"].as_array().unwrap() {
        let a = w["animation"].as_u64().unwrap() as usize;
        let node = w["node"].as_u64().unwrap();
        let h: Vec<f64> = w["times"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let tau: Vec<f64> = w["source_times"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert_eq!(h.len(), tau.len());
        assert!(tau.windows(2).all(|p| p[1] >= p[0]), "τ never decreases");
        e.shift = h.iter().zip(&tau).fold(e.shift, |m, (x, y)| m.max((x - y).abs()));
        let targets: Vec<&String> = if w["mode"] == "driver" {
            input[a].keys().collect()
        } else {
            input[a].keys().filter(|k| k.split('/').next() == Some(&node.to_string())).collect()
        };
        assert!(!targets.is_empty());
        for target in targets {
            let (i, o) = (&input[a][target], &output[a][target]);
            let rot = is_rotation(target);
            for k in 0..h.len() {
                compare(&i.eval(tau[k], rot), &o.eval(h[k], rot), rot, &mut e);
            }
        }
        e.frames += h.len();
    }
    e
}

/// The driver's (or node's) key-frames: τ is the key time and its translation there is the
/// input's, exactly (f32).
fn check_key_frames(input: &[Anim], output: &[Anim], report: &Value) {
    for w in report["warps"].as_array().unwrap() {
        if w["space"] == "world" {
            continue;
        }
        let a = w["animation"].as_u64().unwrap() as usize;
        let node = w["node"].as_u64().unwrap();
        let c = report["channels"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["animation"] == a && c["node"] == node && c["status"] == "retimed")
            .expect("the driver's channel is reported");
        let h: Vec<f64> = w["times"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let tau: Vec<f64> = w["source_times"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let target = format!("{node}/translation");
        for s in c["subsequences"].as_array().unwrap() {
            for key in [s["start"].as_f64().unwrap(), s["end"].as_f64().unwrap()] {
                let k = h.iter().position(|&x| x == key).expect("key-frame is an output time");
                assert_eq!(tau[k], key, "τ at a key-frame is the key time");
                let (want, got) = (input[a][&target].eval(key, false), output[a][&target].eval(key, false));
                assert_eq!(
                    want.iter().map(|&x| x as f32).collect::<Vec<_>>(),
                    got.iter().map(|&x| x as f32).collect::<Vec<_>>(),
                    "key position at {key}"
                );
            }
        }
    }
}

/// Runs the tool, checks every warp; returns the errors.
fn run_and_check(input: &Path, out: &Path, args: &[&str], json_reader: bool) -> (Value, Errors) {
    let report = ease(input, out, args);
    assert!(!report["warps"].as_array().unwrap().is_empty(), "{}: no warp in {args:?}", input.display());
    let read = if json_reader { read_json } else { read_with_gltf_crate };
    let (a, b) = (read(input), read(out));
    assert_eq!(a.len(), b.len(), "animations kept");
    let e = check_warps(&a, &b, &report);
    check_key_frames(&a, &b, &report);
    (report, e)
}

const TOLERANCE: f64 = 1e-5;

#[test]
fn node_mode_carries_the_nodes_rotation() {
    let dir = tempfile::tempdir().unwrap();
    let input = fixture("hierarchy.glb");
    let out = dir.path().join("h.glb");
    let (report, e) = run_and_check(&input, &out, &["--accel", "0.3"], false);
    let w = &report["warps"][0];
    assert_eq!((w["mode"].as_str(), w["space"].as_str()), (Some("node"), Some("local")));
    assert_eq!(w["followers"][0]["target"], "rotation");
    assert!(e.max() < TOLERANCE, "{e:?}");
    // The child is not a follower of the parent in node mode: its translation has its own τ.
    assert_eq!(report["warps"].as_array().unwrap().len(), 1);
    assert_valid(&[out]);
}

#[test]
fn warp_none_leaves_other_channels() {
    let dir = tempfile::tempdir().unwrap();
    let input = fixture("hierarchy.glb");
    let out = dir.path().join("h.glb");
    let report = ease(&input, &out, &["--accel", "0.3", "--warp", "none"]);
    assert!(report["warps"].as_array().unwrap().is_empty());
    let (a, b) = (read_with_gltf_crate(&input), read_with_gltf_crate(&out));
    let rot = a[0].keys().find(|k| k.ends_with("rotation")).unwrap();
    assert_eq!(a[0][rot].times, b[0][rot].times);
    assert_eq!(a[0][rot].values, b[0][rot].values);
}

#[test]
fn driver_mode_retimes_pointer_channels_too() {
    // preserve.glb: "Mover" translation, "Bone" rotation, a KHR_animation_pointer channel on a
    // material colour (the gltf crate cannot read it: JSON reader).
    let dir = tempfile::tempdir().unwrap();
    let input = fixture("preserve.glb");
    let out = dir.path().join("p.glb");
    let (report, e) = run_and_check(&input, &out, &["--accel", "0.4", "--driver", "Mover"], true);
    let w = &report["warps"][0];
    let targets: Vec<&str> = w["followers"].as_array().unwrap().iter().map(|f| f["target"].as_str().unwrap()).collect();
    assert!(targets.contains(&"rotation") && targets.iter().any(|t| t.starts_with("/materials/")), "{targets:?}");
    assert!(e.max() < TOLERANCE, "{e:?}");
    assert_valid(&[out]);
}

#[test]
fn step_channels_keep_step_with_keys_moved_through_tau() {
    // step.gltf: "Stepper" STEP translation and "Linear" LINEAR translation in one animation.
    let dir = tempfile::tempdir().unwrap();
    let input = fixture("step.gltf");
    let out = dir.path().join("s.gltf");
    let (_, e) = run_and_check(&input, &out, &["--accel", "0.5", "--driver", "Linear"], false);
    assert!(e.max() < TOLERANCE, "{e:?}");
    let b = read_with_gltf_crate(&out);
    let stepper = b[0].values().find(|c| c.interp == Interp::Step).expect("STEP kept");
    assert_eq!(stepper.times.len(), 4, "one key per input key");
    assert_valid(&[out]);
}

#[test]
fn usage_errors_for_warp_flags() {
    let dir = tempfile::tempdir().unwrap();
    let input = fixture("hierarchy.glb");
    let out = dir.path().join("x.glb");
    for args in [
        vec!["--space", "world"],
        vec!["--driver", "Parent", "--warp", "none"],
        vec!["--driver", "Parent", "--nodes", "Child"],
        vec!["--driver", "Nobody"],
    ] {
        let mut a: Vec<&std::ffi::OsStr> = vec![input.as_os_str(), "-o".as_ref(), out.as_os_str()];
        a.extend(args.iter().map(|s| std::ffi::OsStr::new(*s)));
        let o = run(&a);
        // a driver the file lacks is the file's property (exit 1), the rest are usage errors
        let want = if args == ["--driver", "Nobody"] { 1 } else { 2 };
        assert_eq!(o.status.code(), Some(want), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(!out.exists());
    }
}

/// Skinned characters of the corpus: (file, driver, world-space driver (a hand, head or foot)).
const CHARACTERS: &[(&str, &str, &str)] = &[
    ("CesiumMan.glb", "Skeleton_torso_joint_1", "Skeleton_arm_joint_L__4_"),
    ("Fox.glb", "b_Hip_01", "b_Head_05"),
    ("RiggedFigure.glb", "torso_joint_1", "arm_joint_R_3"),
    ("robot.glb", "Hips", "Palm2.L"),
    ("greenman.glb", "root", "hand_L"),
    ("buntective.glb", "pelvis", "head"),
];

const KEYS: &str = "0.5,1,1.5,2,2.5,3";

/// Every corpus character, in driver mode (local and world) and node mode: valid output, every
/// followed channel equal to the input at τ, key-frames unchanged. Writes the figures to
/// target/warp-table.md.
#[test]
fn corpus_characters_ease_coherently() {
    let corpus = corpus_dir();
    let dir = tempfile::tempdir().unwrap();
    let mut outputs: Vec<PathBuf> = Vec::new();
    let mut table = String::from(
        "| file | mode | driver | warps | frames compared | values compared | largest \\|τ(h) − h\\| (s) | largest rotation error (rad) | largest other error (rel.) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for &(file, driver, part) in CHARACTERS {
        let input = corpus.join(file);
        for (mode, args) in [
            ("driver local", vec!["--accel", "0.3", "--keys", KEYS, "--driver", driver]),
            ("driver world", vec!["--accel", "0.3", "--keys", KEYS, "--driver", part, "--space", "world"]),
            ("node", vec!["--accel", "0.3", "--keys", KEYS]),
        ] {
            let out = dir.path().join(format!("{}-{}", mode.replace(' ', "-"), file));
            let (report, e) = run_and_check(&input, &out, &args, false);
            assert!(e.rotation < TOLERANCE && e.other < TOLERANCE, "{file} {mode}: {e:?}");
            // τ is the identity only where the driver stands still (RiggedFigure's torso).
            let moves = report["channels"].as_array().unwrap().iter().any(|c| {
                c["status"] == "retimed"
                    && c["subsequences"].as_array().unwrap().iter().any(|q| q["category"] != "still")
            }) || mode == "driver world";
            assert_eq!(e.shift > 0.01, moves, "{file} {mode}: τ moves the clock iff the driver moves: {e:?}");
            let shown = if mode == "node" {
                "-"
            } else if mode == "driver world" {
                part
            } else {
                driver
            };
            table.push_str(&format!(
                "| {file} | {mode} | {shown} | {} | {} | {} | {:.3} | {:.2e} | {:.2e} |\n",
                report["warps"].as_array().unwrap().len(),
                e.frames,
                e.values,
                e.shift,
                e.rotation,
                e.other
            ));
            outputs.push(out);
        }
    }
    assert_valid(&outputs);
    let path = repo().join("target/warp-table.md");
    std::fs::write(&path, &table).unwrap();
    println!("{table}");
}

/// CUBICSPLINE rotations (camera), morph weights (RobotExpressive's face), samplers sharing a
/// time track (magnum), `--animation` selection, names kept, `--on 2`.
#[test]
fn cubic_weights_sharing_selection_and_twos() {
    let corpus = corpus_dir();
    let dir = tempfile::tempdir().unwrap();
    // (The gltf crate refuses the camera file's required KHR_lights_punctual: JSON reader.)
    let cases: &[(&str, &[&str], &str)] = &[
        ("animated_camera_and_light.glb", &["--accel", "0.3"], "rotation"),
        ("animated_camera_and_light.glb", &["--accel", "0.3", "--driver", "CameraNode"], "rotation"),
        ("RobotExpressive.glb", &["--accel", "0.3", "--keys", KEYS, "--driver", "Body"], "weights"),
        ("magnum-animation-splines-sharing.gltf", &["--accel", "0.3"], "scale"),
        ("Fox.glb", &["--accel", "0.3", "--keys", KEYS, "--driver", "b_Hip_01", "--animation", "Walk"], "rotation"),
        (
            "CesiumMan.glb",
            &["--accel", "0.3", "--keys", KEYS, "--driver", "Skeleton_torso_joint_1", "--on", "2"],
            "rotation",
        ),
    ];
    let mut table = String::new();
    for (k, &(file, args, follower)) in cases.iter().enumerate() {
        let input = corpus.join(file);
        let out = dir.path().join(format!("{k}-{file}"));
        let json = file.starts_with("animated_camera");
        let (report, e) = run_and_check(&input, &out, args, json);
        assert!(e.max() < TOLERANCE, "{file} {args:?}: {e:?}");
        let warps = report["warps"].as_array().unwrap();
        assert!(
            warps.iter().any(|w| w["followers"].as_array().unwrap().iter().any(|f| f["target"] == follower)),
            "{file}: a {follower} channel follows"
        );
        table.push_str(&format!(
            "{file} {args:?}: {} warps, {} values, max error {:.2e}\n",
            warps.len(),
            e.values,
            e.max()
        ));
        let names = |p: &Path| -> Vec<Option<String>> {
            let bytes = std::fs::read(p).unwrap();
            let j: Value = if bytes.starts_with(b"glTF") {
                let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
                serde_json::from_slice(&bytes[20..20 + len]).unwrap()
            } else {
                serde_json::from_slice(&bytes).unwrap()
            };
            j["animations"].as_array().unwrap().iter().map(|a| a["name"].as_str().map(String::from)).collect()
        };
        assert_eq!(names(&input), names(&out), "animations keep their names");
        if args.contains(&"--animation") {
            assert!(warps.iter().all(|w| w["animation_name"] == "Walk"), "only the selected animation");
            let (a, b) = (read_with_gltf_crate(&input), read_with_gltf_crate(&out));
            let other = names(&input).iter().position(|n| n.as_deref() == Some("Run")).unwrap();
            for (t, c) in &a[other] {
                assert_eq!((&c.times, &c.values), (&b[other][t].times, &b[other][t].values), "Run untouched");
            }
        }
        if args.contains(&"--on") {
            let b = read_with_gltf_crate(&out);
            assert!(b[0].values().all(|c| c.interp == Interp::Step), "on twos: every part holds its drawing");
        }
    }
    println!("{table}");
}
