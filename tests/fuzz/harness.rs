//! Mutation fuzzing on stable Rust (issue 17): seeds, a glTF-aware mutator and the targets.
//!
//! A case is a seed (a fixture, a corpus file, a committed seed or regression file) mutated
//! three ways, each as likely as a fuzzer's generic havoc but aimed at what a glTF reader
//! decides on: its JSON (numbers replaced by the values that broke readers before: -1, 1.5,
//! "4", 2^31, 2^62, 2^64-8, 1e30, f32::MAX; values of another type; elements duplicated,
//! dropped or pointed at each other), its binary data (f32 times and values replaced by huge,
//! non-finite or nearly equal ones), and its container bytes (bit flips, lengths, chunk
//! types). The targets call the library as the tool does; a target must return (an error is
//! an answer), never panic. `examples/fuzz.rs` drives them with a time and memory bound per
//! case; `tests/fuzz.rs` replays the seeds and regression files under `cargo test`.
#![allow(dead_code)]

use ease_gltf::gltf::{self, accessor, animation, limits, read, scene, uri};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// SplitMix64: small, seedable, good enough to pick mutations.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// A number in `0..n` (`n` > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    pub fn chance(&mut self, percent: u64) -> bool {
        self.next() % 100 < percent
    }
    pub fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

/// What the fuzzers call: each is one part of the reader, or the whole pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// The GLB container: header, chunk lengths and types, BIN chunk (read::parse).
    Glb,
    /// The JSON document model: animations, channels, samplers, names, hierarchy, world space, plan.
    Json,
    /// Accessors: layouts, strides, offsets, sparse, decoding.
    Accessor,
    /// URIs: percent-decoding, data URIs, confinement.
    Uri,
    /// The whole single-file pipeline, in process, writing into a scratch folder.
    Pipeline,
}

pub const TARGETS: [Target; 5] = [Target::Glb, Target::Json, Target::Accessor, Target::Uri, Target::Pipeline];

impl Target {
    pub fn name(self) -> &'static str {
        match self {
            Target::Glb => "glb",
            Target::Json => "json",
            Target::Accessor => "accessor",
            Target::Uri => "uri",
            Target::Pipeline => "pipeline",
        }
    }
    pub fn parse(s: &str) -> Option<Target> {
        TARGETS.iter().copied().find(|t| t.name() == s)
    }
}

/// A seed: its JSON, its BIN chunk (a GLB), external buffers embedded as data URIs, and the
/// folder its images are read from.
#[derive(Clone)]
pub struct Seed {
    pub name: String,
    pub json: Value,
    pub bin: Option<Vec<u8>>,
    pub glb: bool,
    pub dir: PathBuf,
    /// The bytes as they were on disk (byte-level mutation starts from them too).
    pub raw: Vec<u8>,
    /// Images beside the seed its URIs name (copied beside a case run as a process).
    pub sidecars: Vec<(String, PathBuf)>,
}

/// Seeds larger than this are left out (a case should take milliseconds).
pub const SEED_MAX_BYTES: u64 = 300_000;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The seed folders: the fixtures (good and bad), the real-file corpus, the committed seed
/// corpus and the regression files.
pub fn seed_dirs() -> Vec<PathBuf> {
    let r = repo();
    ["fixtures", "fixtures/bad", "tests/corpus", "tests/fuzz/seeds", "tests/fuzz/regressions"]
        .iter()
        .map(|d| r.join(d))
        .collect()
}

/// The .glb/.gltf files of `dirs` up to [`SEED_MAX_BYTES`] (with their external buffers),
/// sorted by name for reproducible runs.
pub fn load_seeds(dirs: &[PathBuf]) -> Vec<Seed> {
    let mut files: Vec<PathBuf> = dirs
        .iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("glb" | "gltf")))
        .collect();
    files.sort();
    files.into_iter().filter_map(|p| load_seed(&p)).collect()
}

fn load_seed(path: &Path) -> Option<Seed> {
    let meta = std::fs::metadata(path).ok()?;
    if meta.len() > SEED_MAX_BYTES {
        return None;
    }
    let raw = std::fs::read(path).ok()?;
    let dir = path.parent()?.to_path_buf();
    let name = path.strip_prefix(repo()).unwrap_or(path).display().to_string();
    let (json, bin, glb) = match split_glb(&raw) {
        Some((j, b)) => (serde_json::from_slice(j).ok()?, b.map(<[u8]>::to_vec), true),
        None => (serde_json::from_slice(&raw).unwrap_or(Value::Null), None, false),
    };
    let mut seed = Seed { name, json, bin, glb, dir, raw, sidecars: Vec::new() };
    embed_buffers(&mut seed);
    Some(seed)
}

/// The JSON and BIN chunk of a well-formed GLB.
fn split_glb(b: &[u8]) -> Option<(&[u8], Option<&[u8]>)> {
    let u32_at = |i: usize| Some(u32::from_le_bytes(b.get(i..i + 4)?.try_into().ok()?) as usize);
    if !b.starts_with(b"glTF") {
        return None;
    }
    let jl = u32_at(12)?;
    let json = b.get(20..20 + jl)?;
    let at = 20 + jl;
    let bin = u32_at(at).and_then(|bl| b.get(at + 8..at + 8 + bl));
    Some((json, bin))
}

/// External buffers (up to the seed limit) become data URIs, so that a case is one file whose
/// binary data the mutator can reach; images stay external and are noted as sidecars.
fn embed_buffers(seed: &mut Seed) {
    let dir = seed.dir.clone();
    let file = |u: &str| -> Option<PathBuf> {
        if u.starts_with("data:") {
            return None;
        }
        let p = dir.join(uri::percent_decode(u));
        std::fs::metadata(&p).ok().filter(|m| m.is_file() && m.len() <= SEED_MAX_BYTES).map(|_| p)
    };
    if let Some(buffers) = seed.json.get_mut("buffers").and_then(Value::as_array_mut) {
        for b in buffers {
            let Some(p) = b.get("uri").and_then(Value::as_str).and_then(file) else { continue };
            if let Ok(bytes) = std::fs::read(p) {
                b["uri"] = Value::from(uri::encode_data_uri("application/octet-stream", &bytes));
            }
        }
    }
    for img in seed.json.get("images").and_then(Value::as_array).into_iter().flatten() {
        if let Some(u) = img.get("uri").and_then(Value::as_str) {
            if let Some(p) = file(u) {
                seed.sidecars.push((u.to_string(), p));
            }
        }
    }
}

/// A GLB container of `json` and `bin`, lengths and padding as the spec writes them.
pub fn glb_bytes(json: &[u8], bin: Option<&[u8]>) -> Vec<u8> {
    let pad = |n: usize| n.div_ceil(4) * 4;
    let (jl, bl) = (pad(json.len()), bin.map(|b| pad(b.len())));
    let total = 12 + 8 + jl + bl.map_or(0, |l| 8 + l);
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((jl as u32).to_le_bytes());
    out.extend(0x4E4F_534Au32.to_le_bytes());
    out.extend(json);
    out.resize(20 + jl, b' ');
    if let (Some(b), Some(l)) = (bin, bl) {
        out.extend((l as u32).to_le_bytes());
        out.extend(0x004E_4942u32.to_le_bytes());
        out.extend(b);
        out.resize(total, 0);
    }
    out
}

/// Numbers that broke glTF readers before (issue 17) or sit on a boundary.
const NUMBERS: &[&str] = &[
    "0",
    "1",
    "2",
    "3",
    "-1",
    "1.5",
    "-0.5",
    "4",
    "255",
    "65535",
    "2147483648",
    "4294967295",
    "4294967296",
    "4611686018427387904",
    "9223372036854775808",
    "18446744073709551612",
    "18446744073709551608",
    "18446744073709551615",
    "18446744073709551616",
    "1e30",
    "-1e30",
    "3.4028235e38",
    "1e300",
    "1e-30",
    "100.01",
    "1e6",
    "1e9",
    "5120",
    "5121",
    "5122",
    "5123",
    "5125",
    "5126",
    "5127",
];

/// f32 values written into binary data: huge, non-finite, tiny, nearly equal.
const FLOATS: &[f32] = &[
    0.0,
    -0.0,
    1.0,
    -1.0,
    1e30,
    -1e30,
    f32::MAX,
    f32::MIN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::NAN,
    f32::MIN_POSITIVE,
    1e-45,
    1e6,
    1e9,
    100.0,
    100.01,
    10.0,
    0.001,
];

const STRINGS: &[&str] = &[
    "",
    "4",
    "SCALAR",
    "VEC3",
    "VEC4",
    "MAT4",
    "LINEAR",
    "STEP",
    "CUBICSPLINE",
    "translation",
    "rotation",
    "scale",
    "weights",
    "pointer",
    "Head",
    "%aé.bin",
    "../../../../etc/passwd",
    "/etc/passwd",
    "..%2F..%2Fetc%2Fpasswd",
    "/proc/self/environ",
    "/dev/zero",
    "data:application/octet-stream;base64,AAAA",
    "data:,",
    "%",
    "%2",
    "%zz",
    "\u{0}",
];

/// A random mutation of the seed, as bytes of its own container.
pub fn mutate(rng: &mut Rng, seed: &Seed, target: Target) -> Vec<u8> {
    if target == Target::Glb && rng.chance(30) || rng.chance(5) {
        let n = 1 + rng.below(8);
        return havoc(rng, seed.raw.clone(), n);
    }
    let mut json = seed.json.clone();
    let mut bin = seed.bin.clone();
    for _ in 0..1 + rng.below(4) {
        if rng.chance(65) {
            mutate_json(rng, &mut json, target);
        } else {
            mutate_binary(rng, &mut json, &mut bin);
        }
    }
    let text = serde_json::to_vec(&json).unwrap_or_default();
    let glb = seed.glb || target == Target::Glb;
    let bytes = if glb { glb_bytes(&text, bin.as_deref()) } else { text };
    if rng.chance(if target == Target::Glb { 40 } else { 10 }) {
        let n = 1 + rng.below(4);
        return havoc(rng, bytes, n);
    }
    bytes
}

/// Generic byte mutations (bit flips, interesting bytes and u32s, cuts, copies).
pub fn havoc(rng: &mut Rng, mut b: Vec<u8>, n: usize) -> Vec<u8> {
    for _ in 0..n {
        if b.is_empty() {
            b.push(rng.next() as u8);
            continue;
        }
        let at = if rng.chance(30) { rng.below(b.len().min(32)) } else { rng.below(b.len()) };
        match rng.below(7) {
            0 => b[at] ^= 1 << rng.below(8),
            1 => b[at] = *rng.pick(&[0u8, 0xFF, 0x7F, 0x80, b'{', b'"', b'%']),
            2 => {
                let v = *rng.pick(&[0u32, 1, 4, 12, 20, 0x7FFF_FFFF, 0xFFFF_FFFF, 0x4E4F_534A, 0x004E_4942]);
                let at = at & !3;
                if at + 4 <= b.len() {
                    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
                }
            }
            3 => b.truncate(at),
            4 => {
                let end = (at + 1 + rng.below(64)).min(b.len());
                b.drain(at..end);
            }
            5 => {
                let end = (at + 1 + rng.below(64)).min(b.len());
                let chunk = b[at..end].to_vec();
                let to = rng.below(b.len());
                b.splice(to..to, chunk);
            }
            _ => b.insert(at, rng.next() as u8),
        }
    }
    b
}

/// Every value's place in the document (object keys and array indices from the root).
fn places(v: &Value, here: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    if out.len() > 20_000 {
        return;
    }
    out.push(here.clone());
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                here.push(Step::Key(k.clone()));
                places(x, here, out);
                here.pop();
            }
        }
        Value::Array(a) => {
            // long arrays of numbers: a few elements stand for all
            let n = a.len();
            let idx: Vec<usize> = if n > 16 { vec![0, 1, n / 2, n - 2, n - 1] } else { (0..n).collect() };
            for i in idx {
                here.push(Step::Index(i));
                places(&a[i], here, out);
                here.pop();
            }
        }
        _ => {}
    }
}

#[derive(Clone)]
enum Step {
    Key(String),
    Index(usize),
}

fn at_mut<'a>(v: &'a mut Value, path: &[Step]) -> Option<&'a mut Value> {
    let mut v = v;
    for s in path {
        v = match s {
            Step::Key(k) => v.get_mut(k.as_str())?,
            Step::Index(i) => v.get_mut(*i)?,
        };
    }
    Some(v)
}

fn number(text: &str) -> Value {
    serde_json::from_str(text).unwrap_or(Value::Null)
}

fn any_number(rng: &mut Rng) -> Value {
    let text: &&str = rng.pick(NUMBERS);
    number(text)
}

/// The top-level arrays a target looks at most.
fn focus(target: Target) -> &'static [&'static str] {
    match target {
        Target::Accessor => &["accessors", "bufferViews", "buffers"],
        Target::Uri => &["buffers", "images"],
        Target::Json => &["animations", "nodes", "scenes", "accessors"],
        _ => &["animations", "accessors", "bufferViews", "nodes", "buffers", "images"],
    }
}

/// One structural mutation of the JSON.
fn mutate_json(rng: &mut Rng, json: &mut Value, target: Target) {
    let mut all = Vec::new();
    let root = if rng.chance(70) {
        let key = *rng.pick(focus(target));
        if json.get(key).is_some() {
            vec![Step::Key(key.to_string())]
        } else {
            vec![]
        }
    } else {
        vec![]
    };
    let Some(sub) = at_mut(json, &root) else { return };
    let mut here = root.clone();
    places(sub, &mut here, &mut all);
    if all.is_empty() {
        return;
    }
    let path = rng.pick(&all).clone();
    let node_count = json.get("nodes").and_then(Value::as_array).map_or(1, Vec::len);
    let Some(v) = at_mut(json, &path) else { return };
    match rng.below(10) {
        0..=3 => {
            *v = match v {
                Value::Number(_) | Value::Null => any_number(rng),
                Value::String(_) => Value::from(*rng.pick(STRINGS)),
                _ => any_number(rng),
            }
        }
        4 => {
            *v = rng
                .pick(&[
                    Value::Null,
                    Value::from(true),
                    Value::from("4"),
                    json!([]),
                    json!({}),
                    json!([0]),
                    json!(-1),
                    json!(1.5),
                ])
                .clone()
        }
        5 => match v {
            Value::Array(a) if !a.is_empty() => {
                let i = rng.below(a.len());
                if rng.chance(50) {
                    a.remove(i);
                } else {
                    let x = a[i].clone();
                    a.insert(rng.below(a.len() + 1), x);
                }
            }
            Value::Object(m) if !m.is_empty() => {
                let k = m.keys().nth(rng.below(m.len())).cloned().unwrap_or_default();
                m.remove(&k);
            }
            _ => *v = Value::Null,
        },
        6 => {
            // a node reference: children/parents pointing anywhere, cycles included
            if let Value::Object(m) = v {
                let kids: Vec<Value> = (0..1 + rng.below(3)).map(|_| Value::from(rng.below(node_count + 1))).collect();
                m.insert("children".into(), Value::from(kids));
            } else if v.is_number() {
                *v = Value::from(rng.below(node_count + 2));
            }
        }
        7 => {
            if let Value::Object(m) = v {
                let k = *rng.pick(&[
                    "count",
                    "byteOffset",
                    "byteStride",
                    "byteLength",
                    "componentType",
                    "bufferView",
                    "input",
                    "output",
                    "sampler",
                    "node",
                    "interpolation",
                    "normalized",
                    "uri",
                    "type",
                ]);
                m.insert(k.into(), any_number(rng));
            }
        }
        8 => {
            if let Value::Object(m) = v {
                let sparse = json!({"count": any_number(rng),
                    "indices": {"bufferView": 0, "byteOffset": any_number(rng), "componentType": 5125},
                    "values": {"bufferView": 0, "byteOffset": any_number(rng)}});
                m.insert("sparse".into(), sparse);
            }
        }
        _ => {
            if let Value::Number(_) = v {
                let x = v.as_f64().unwrap_or(0.0);
                let y = *rng.pick(&[x + 1.0, x - 1.0, x * 2.0, x * 1e6, -x, x + 0.01]);
                *v = serde_json::Number::from_f64(y).map(Value::Number).unwrap_or(Value::Null);
            }
        }
    }
}

/// One mutation of binary data: the BIN chunk or a data-URI buffer, an f32 replaced.
fn mutate_binary(rng: &mut Rng, json: &mut Value, bin: &mut Option<Vec<u8>>) {
    let data_uris: Vec<usize> = json
        .get("buffers")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .enumerate()
        .filter(|(_, b)| b.get("uri").and_then(Value::as_str).is_some_and(|u| u.starts_with("data:")))
        .map(|(i, _)| i)
        .collect();
    let poke = |rng: &mut Rng, b: &mut Vec<u8>| {
        if b.len() < 4 {
            return;
        }
        let n = 1 + rng.below(4);
        let at = rng.below(b.len() / 4) * 4;
        for k in 0..n {
            let i = at + 4 * k;
            if i + 4 <= b.len() {
                b[i..i + 4].copy_from_slice(&rng.pick(FLOATS).to_le_bytes());
            }
        }
    };
    if let (Some(b), true) = (bin.as_mut(), data_uris.is_empty() || rng.chance(50)) {
        poke(rng, b);
        return;
    }
    if data_uris.is_empty() {
        return;
    }
    let i = *rng.pick(&data_uris);
    let u = json["buffers"][i]["uri"].as_str().unwrap_or_default().to_string();
    if let Some(Ok((mime, mut b))) = uri::decode_data_uri(&u) {
        poke(rng, &mut b);
        json["buffers"][i]["uri"] = Value::from(uri::encode_data_uri(&mime, &b));
    }
}

/// A URI: a known troublemaker, mutated at the byte level, as (lossy) UTF-8.
pub fn mutate_uri(rng: &mut Rng) -> String {
    let base = rng.pick(STRINGS).as_bytes().to_vec();
    let base = if rng.chance(30) { b"a%20b.bin".to_vec() } else { base };
    let n = rng.below(4);
    let b = havoc(rng, base, n);
    String::from_utf8_lossy(&b).into_owned()
}

/// Where a case runs: its seed's folder (external images), a scratch folder for outputs.
pub struct Scratch {
    pub dir: tempfile::TempDir,
    runs: usize,
}

impl Scratch {
    pub fn new() -> Scratch {
        let base = ["/dev/shm"].iter().map(Path::new).find(|p| p.is_dir());
        let dir = match base {
            Some(b) => tempfile::tempdir_in(b).unwrap_or_else(|_| tempfile::tempdir().unwrap()),
            None => tempfile::tempdir().unwrap(),
        };
        std::fs::create_dir_all(dir.path().join("out")).unwrap();
        std::fs::create_dir_all(dir.path().join("uri/asset/sub")).unwrap();
        std::fs::write(dir.path().join("uri/asset/a.bin"), [0u8; 4]).unwrap();
        std::fs::write(dir.path().join("uri/asset/a b.bin"), [0u8; 4]).unwrap();
        std::fs::write(dir.path().join("uri/secret"), [0u8; 4]).unwrap();
        Scratch { dir, runs: 0 }
    }
    /// An empty output folder (emptied every few hundred runs: images copied beside a .gltf
    /// output get unique names, so old ones would pile up).
    fn out(&mut self) -> PathBuf {
        self.runs += 1;
        let out = self.dir.path().join("out");
        if self.runs % 200 == 0 {
            let _ = std::fs::remove_dir_all(&out);
            let _ = std::fs::create_dir_all(&out);
        }
        out
    }
}

impl Default for Scratch {
    fn default() -> Self {
        Scratch::new()
    }
}

/// Limits a fuzz case runs under: below the defaults, so that what passes them is quick, and
/// anything bigger that gets through is a finding (the driver's memory bound).
pub fn fuzz_limits() -> limits::Limits {
    limits::Limits { max_frames: 20_000, max_accessor_bytes: 16 << 20, ..limits::Limits::default() }
}

/// Runs one case of `target` on `bytes` (a mutated seed from `seed_dir`). Panics are findings;
/// everything else (errors included) is an answer.
pub fn run_case(target: Target, bytes: &[u8], seed_dir: &Path, scratch: &mut Scratch, rng: &mut Rng) {
    match target {
        Target::Glb | Target::Json | Target::Accessor => {
            let Ok(mut doc) = read::parse(bytes, seed_dir) else { return };
            doc.limits = fuzz_limits();
            match target {
                Target::Glb => {
                    for b in &doc.buffers {
                        let _ = b.bytes(0, b.len());
                    }
                }
                Target::Json => document_model(&doc, rng),
                _ => accessors(&doc),
            }
        }
        Target::Uri => uris(bytes, scratch, rng),
        Target::Pipeline => pipeline(bytes, seed_dir, scratch, rng),
    }
}

fn document_model(doc: &gltf::Document, rng: &mut Rng) {
    let _ = ease_gltf::gltf::names::NameList::of(doc, "nodes").listing();
    let _ = scene::Hierarchy::from_document(doc);
    for a in 0..doc.array("animations").len() {
        let Ok(chs) = animation::channels(doc, a) else { continue };
        for c in &chs {
            let _ = animation::interpolation(doc, a, c.sampler);
            let _ = animation::key_count(doc, a, c.sampler);
            let _ = animation::read_keys(doc, a, c.sampler);
            if let Ok(t) = animation::read_track(doc, a, c.sampler) {
                if t.times.len() <= 4096 {
                    let _ = animation::trajectory(t);
                }
            }
        }
        if let Ok(w) = scene::World::new(doc, a) {
            let n = w.hierarchy.len();
            if n > 0 {
                let node = rng.below(n);
                let _ = w.key_times(node);
                let _ = w.world_translation(node, 0.5);
            }
        }
    }
    let opts = ease_gltf::plan::Selection::default();
    let _ = ease_gltf::plan::plan(doc, &opts, &ease_gltf::Coherence::default(), Path::new("fuzz.gltf"));
}

fn accessors(doc: &gltf::Document) {
    for i in 0..doc.array("accessors").len() {
        let _ = accessor::layout(doc, i);
        let _ = accessor::read_ends(doc, i);
        let _ = accessor::read_f64(doc, i);
        if let Ok(Some(p)) = accessor::placed(doc, i) {
            let _ = if p.layout.components == 3 {
                p.decode_points(&doc.buffers).map(|_| ())
            } else {
                p.decode(&doc.buffers).map(|_| ())
            };
        }
    }
}

fn uris(bytes: &[u8], scratch: &mut Scratch, rng: &mut Rng) {
    let u = if bytes.is_empty() { mutate_uri(rng) } else { String::from_utf8_lossy(bytes).into_owned() };
    let decoded = uri::percent_decode(&u);
    assert_eq!(uri::percent_decode(&uri::percent_encode(&decoded)), decoded, "percent round trip of {u:?}");
    let _ = uri::decode_data_uri(&u);
    let _ = uri::image_mime(&u);
    let base = scratch.dir.path().join("uri/asset");
    let roots = limits::roots(&base, &[]);
    if let Ok(p) = limits::resolve(&base, &roots, &u) {
        assert!(p.starts_with(&roots[0]), "{u:?} resolved to {} outside the asset folder", p.display());
        assert!(p.is_file(), "{u:?} resolved to {}, not a file", p.display());
    }
}

/// Option sets of the pipeline target (the flags a user is most likely to combine).
fn options(rng: &mut Rng) -> ease_gltf::EaseOptions {
    use ease_gltf::{Coherence, EaseOptions, KeySpec};
    let mut o = EaseOptions { accel: *rng.pick(&[0.0, 0.3, -0.4, 1.0]), limits: fuzz_limits(), ..Default::default() };
    o.keys = rng.pick(&[KeySpec::Auto, KeySpec::Input, KeySpec::Times(vec![0.0, 0.25, 0.5])]).clone();
    if rng.chance(20) {
        o.fps = Some(*rng.pick(&[12.0, 30.0, 60.0]));
    }
    if rng.chance(10) {
        o.on = 2;
    }
    o.coherence = match rng.below(6) {
        0 => Coherence::None,
        1 => Coherence::Driver { node: rng.below(4).to_string(), world: false },
        2 => Coherence::Driver { node: rng.below(4).to_string(), world: true },
        _ => Coherence::Node,
    };
    o
}

fn pipeline(bytes: &[u8], seed_dir: &Path, scratch: &mut Scratch, rng: &mut Rng) {
    let opts = options(rng);
    let dir = scratch.out();
    for old in ["out.gltf", "out.glb", "out.bin"] {
        let _ = std::fs::remove_file(dir.join(old));
    }
    let out = dir.join(if rng.chance(25) { "out.gltf" } else { "out.glb" });
    // The input is named inside the seed's folder (its images resolve there) but never read:
    // its bytes are given.
    let input = seed_dir.join("fuzz-case.gltf");
    let result = ease_gltf::ease_read(&input, bytes.to_vec(), &out, &opts);
    if result.is_err() {
        assert!(!out.exists(), "an output was left after an error: {result:?}");
    }
}
