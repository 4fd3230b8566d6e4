//! After an edit: remove the accessors the edit left unreferenced, the bufferViews and bytes
//! only they used, and lay the buffers out again (4-byte aligned) with the new data appended.
//!
//! Indices of accessors and bufferViews are rewritten at every place the glTF 2.0 core and the
//! known extensions refer to them. When the asset uses an extension this module does not know,
//! it may refer to accessors, views or buffers in ways we cannot see, so nothing is removed or
//! moved: the new data is appended to buffer 0 and a warning says the old data was kept.

use super::accessor::{component_size, layout_of};
use super::document::{get_usize, Document, ViewBytes};
use rayon::prelude::*;
use serde_json::{Map, Value};
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// Extensions whose index references (if any) this module rewrites.
pub const KNOWN_EXTENSIONS: &[&str] = &[
    "KHR_animation_pointer",
    "KHR_draco_mesh_compression",
    "EXT_mesh_gpu_instancing",
    "KHR_lights_punctual",
    "KHR_materials_anisotropy",
    "KHR_materials_clearcoat",
    "KHR_materials_diffuse_transmission",
    "KHR_materials_dispersion",
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_iridescence",
    "KHR_materials_pbrSpecularGlossiness",
    "KHR_materials_sheen",
    "KHR_materials_specular",
    "KHR_materials_transmission",
    "KHR_materials_unlit",
    "KHR_materials_variants",
    "KHR_materials_volume",
    "KHR_mesh_quantization",
    "KHR_node_visibility",
    "KHR_texture_basisu",
    "KHR_texture_transform",
    "KHR_xmp_json_ld",
    "EXT_texture_webp",
    "EXT_texture_avif",
    "EXT_lights_image_based",
];

/// How to lay the buffers out.
#[derive(Clone, Copy, Debug)]
pub struct RepackOptions {
    /// Put every buffer's bytes into buffer 0 (a GLB has one BIN chunk).
    pub merge_buffers: bool,
}

/// What the repack did.
#[derive(Clone, Debug, Default)]
pub struct RepackStats {
    pub accessors_removed: usize,
    pub views_removed: usize,
    /// Set when unknown extensions kept us from removing anything.
    pub kept_because_of: Option<String>,
}

/// Unknown extension names used anywhere in the asset (in `extensionsUsed` or any `extensions`).
pub fn unknown_extensions(json: &Value) -> BTreeSet<String> {
    fn walk(v: &Value, out: &mut BTreeSet<String>) {
        match v {
            Value::Object(m) => {
                for (k, child) in m {
                    if k == "extensions" {
                        if let Some(ext) = child.as_object() {
                            out.extend(ext.keys().cloned());
                        }
                    }
                    if k != "extras" {
                        walk(child, out);
                    }
                }
            }
            Value::Array(a) => a.iter().for_each(|c| walk(c, out)),
            _ => {}
        }
    }
    let mut names = BTreeSet::new();
    match json.as_object() {
        // the root's long arrays (accessors, nodes, …) are walked on the thread pool
        Some(root) => {
            for (k, child) in root {
                if k == "extensions" {
                    names.extend(child.as_object().into_iter().flat_map(|e| e.keys().cloned()));
                }
                match child.as_array() {
                    Some(a) if a.len() >= 1024 && k != "extras" => {
                        let found = a
                            .par_chunks(256)
                            .map(|c| {
                                let mut out = BTreeSet::new();
                                c.iter().for_each(|v| walk(v, &mut out));
                                out
                            })
                            .reduce(BTreeSet::new, |mut a, b| {
                                a.extend(b);
                                a
                            });
                        names.extend(found);
                    }
                    _ if k != "extras" => walk(child, &mut names),
                    _ => {}
                }
            }
        }
        None => walk(json, &mut names),
    }
    if let Some(used) = json.get("extensionsUsed").and_then(Value::as_array) {
        names.extend(used.iter().filter_map(|v| v.as_str().map(String::from)));
    }
    names.retain(|n| !KNOWN_EXTENSIONS.contains(&n.as_str()));
    names
}

/// Calls `f` on every JSON value that holds an accessor index.
fn accessor_refs(json: &mut Value, mut f: impl FnMut(&mut Value)) {
    let each_value = |obj: Option<&mut Value>, f: &mut dyn FnMut(&mut Value)| {
        if let Some(Value::Object(m)) = obj {
            m.values_mut().for_each(f);
        }
    };
    if let Some(meshes) = json.get_mut("meshes").and_then(Value::as_array_mut) {
        for mesh in meshes {
            for prim in mesh.get_mut("primitives").and_then(Value::as_array_mut).into_iter().flatten() {
                each_value(prim.get_mut("attributes"), &mut f);
                if let Some(i) = prim.get_mut("indices") {
                    f(i);
                }
                for t in prim.get_mut("targets").and_then(Value::as_array_mut).into_iter().flatten() {
                    each_value(Some(t), &mut f);
                }
            }
        }
    }
    for skin in json.get_mut("skins").and_then(Value::as_array_mut).into_iter().flatten() {
        if let Some(i) = skin.get_mut("inverseBindMatrices") {
            f(i);
        }
    }
    for anim in json.get_mut("animations").and_then(Value::as_array_mut).into_iter().flatten() {
        for s in anim.get_mut("samplers").and_then(Value::as_array_mut).into_iter().flatten() {
            for key in ["input", "output"] {
                if let Some(i) = s.get_mut(key) {
                    f(i);
                }
            }
        }
    }
    for node in json.get_mut("nodes").and_then(Value::as_array_mut).into_iter().flatten() {
        let inst = node.pointer_mut("/extensions/EXT_mesh_gpu_instancing/attributes");
        each_value(inst, &mut f);
    }
}

/// Calls `f` on every JSON value that holds a bufferView index.
fn view_refs(json: &mut Value, mut f: impl FnMut(&mut Value)) {
    for acc in json.get_mut("accessors").and_then(Value::as_array_mut).into_iter().flatten() {
        let Some(acc) = acc.as_object_mut() else { continue };
        if let Some(v) = acc.get_mut("bufferView") {
            f(v);
        }
        // sparse accessors are rare: the general path
        if let Some(sparse) = acc.get_mut("sparse") {
            for ptr in ["/indices/bufferView", "/values/bufferView"] {
                if let Some(v) = sparse.pointer_mut(ptr) {
                    f(v);
                }
            }
        }
    }
    for img in json.get_mut("images").and_then(Value::as_array_mut).into_iter().flatten() {
        if let Some(v) = img.get_mut("bufferView") {
            f(v);
        }
    }
    for mesh in json.get_mut("meshes").and_then(Value::as_array_mut).into_iter().flatten() {
        for prim in mesh.get_mut("primitives").and_then(Value::as_array_mut).into_iter().flatten() {
            if let Some(v) = prim.pointer_mut("/extensions/KHR_draco_mesh_compression/bufferView") {
                f(v);
            }
        }
    }
}

/// Old → new indices of a root array after a removal: `None` for a removed element.
struct Renumbering(Vec<Option<usize>>);

impl Renumbering {
    /// The new index of old index `i` (`None` if removed or out of range: left alone).
    fn get(&self, i: usize) -> Option<usize> {
        self.0.get(i).copied().flatten()
    }

    /// Rewrites an index value to its new index; removed and unknown indices are left alone.
    fn apply(&self, v: &mut Value) {
        if let Some(new) = v.as_u64().and_then(|old| self.get(old as usize)) {
            *v = Value::from(new);
        }
    }
}

/// Removes the elements of root array `key` at `remove`; returns the renumbering.
fn remove_elements(doc: &mut Document, key: &str, remove: &BTreeSet<usize>) -> Renumbering {
    let list = doc.array_mut(key);
    let mut gone = vec![false; list.len()];
    remove.range(..list.len()).for_each(|&i| gone[i] = true);
    let mut map = Vec::with_capacity(list.len());
    let mut kept = Vec::with_capacity(list.len());
    for (v, gone) in std::mem::take(list).into_iter().zip(gone) {
        map.push((!gone).then_some(kept.len()));
        if !gone {
            kept.push(v);
        }
    }
    *list = kept;
    Renumbering(map)
}

/// One use of a bufferView: a byte range, or "all of it".
#[derive(Clone, Copy, Debug)]
enum Use {
    Range(usize, usize),
    Whole,
}

/// Where the bytes of an output buffer come from, in order.
#[derive(Clone, Debug, PartialEq)]
pub enum Piece {
    /// `[start, end)` of input buffer `buffer`.
    Input { buffer: usize, start: usize, end: usize },
    /// A bufferView added by the tool (by its index before the repack).
    Pending(usize),
    /// Alignment padding.
    Zeros(usize),
}

/// A deferred view's place in the output buffers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Deferred {
    pub id: usize,
    pub buffer: usize,
    /// Byte offset within the output buffer.
    pub offset: usize,
    pub len: usize,
}

/// The buffers after a repack: what each consists of. The bytes are only gathered when
/// written, so nothing is copied twice.
#[derive(Debug, Default)]
pub struct LaidOut {
    pub pieces: Vec<Vec<Piece>>,
    pub pending: HashMap<usize, ViewBytes>,
}

impl LaidOut {
    /// Writes output buffer `i` to `out` (a deferred view has no bytes to write: an error).
    pub fn write_buffer(&self, doc: &Document, i: usize, out: &mut impl std::io::Write) -> std::io::Result<()> {
        self.write_pieces(doc, i, out, |out, view| view.write_to(out))
    }

    /// Writes output buffer `i` at the position of `out`, leaving holes where deferred views go.
    pub(crate) fn write_buffer_around_deferred(
        &self,
        doc: &Document,
        i: usize,
        out: &mut super::positioned::Positioned,
    ) -> std::io::Result<()> {
        self.write_pieces(doc, i, out, |out, view| out.skip(view.len()))
    }

    /// The pieces of output buffer `i` in order, `deferred` called for each deferred view.
    fn write_pieces<W: std::io::Write>(
        &self,
        doc: &Document,
        i: usize,
        out: &mut W,
        mut deferred: impl FnMut(&mut W, &ViewBytes) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        for p in &self.pieces[i] {
            match *p {
                Piece::Pending(v) if matches!(self.pending[&v], ViewBytes::Deferred { .. }) => {
                    deferred(out, &self.pending[&v])?
                }
                Piece::Input { buffer, start, end } => doc.buffers[buffer].copy_to(start, end, out)?,
                Piece::Pending(v) => self.pending[&v].write_to(out)?,
                Piece::Zeros(n) => out.write_all(&vec![0; n])?,
            }
        }
        Ok(())
    }

    /// Where the deferred views are: per view, its id, output buffer and byte offset there.
    pub fn deferred(&self) -> Vec<Deferred> {
        let mut out = Vec::new();
        for (buffer, pieces) in self.pieces.iter().enumerate() {
            let mut offset = 0;
            for p in pieces {
                let len = match *p {
                    Piece::Input { start, end, .. } => end - start,
                    Piece::Pending(v) => {
                        if let ViewBytes::Deferred { id, len } = self.pending[&v] {
                            out.push(Deferred { id, buffer, offset, len });
                        }
                        self.pending[&v].len()
                    }
                    Piece::Zeros(n) => n,
                };
                offset += len;
            }
        }
        out
    }

    /// Output buffer `i` as one vector.
    pub fn buffer_bytes(&self, doc: &Document, i: usize) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.buffer_len(i));
        self.write_buffer(doc, i, &mut out).expect("writing to a Vec cannot fail");
        out
    }

    /// Byte length of output buffer `i`.
    pub fn buffer_len(&self, i: usize) -> usize {
        self.pieces[i]
            .iter()
            .map(|p| match *p {
                Piece::Input { start, end, .. } => end - start,
                Piece::Pending(v) => self.pending[&v].len(),
                Piece::Zeros(n) => n,
            })
            .sum()
    }
}

/// Removes the `dropped` accessors nothing refers to any more, and lays out the buffers.
pub fn repack(doc: &mut Document, dropped: &[usize], opts: RepackOptions) -> Result<(RepackStats, LaidOut), String> {
    let unknown = unknown_extensions(&doc.json);
    let mut stats = RepackStats::default();
    let must_merge = opts.merge_buffers && doc.buffers.len() > 1;
    if !unknown.is_empty() || (dropped.is_empty() && doc.pending_views.is_empty() && !must_merge) {
        if !unknown.is_empty() {
            stats.kept_because_of = Some(unknown.into_iter().collect::<Vec<_>>().join(", "));
        }
        return Ok((stats, append_pending(doc)));
    }

    // 1. Accessors the edit left unreferenced.
    let mut referenced = BTreeSet::new();
    accessor_refs(&mut doc.json, |v| {
        if let Some(i) = v.as_u64() {
            referenced.insert(i as usize);
        }
    });
    let remove: BTreeSet<usize> = dropped.iter().copied().filter(|i| !referenced.contains(i)).collect();
    // Views those accessors used: candidates for removal or compaction.
    let mut touched_views = BTreeSet::new();
    let accessors = doc.array("accessors");
    for &a in &remove {
        let acc = &accessors[a];
        let sparse = acc.get("sparse");
        let views = [
            acc.get("bufferView"),
            sparse.and_then(|s| s.pointer("/indices/bufferView")),
            sparse.and_then(|s| s.pointer("/values/bufferView")),
        ];
        touched_views.extend(views.into_iter().flatten().filter_map(Value::as_u64).map(|v| v as usize));
    }
    let amap = remove_elements(doc, "accessors", &remove);
    accessor_refs(&mut doc.json, |v| amap.apply(v));
    stats.accessors_removed = remove.len();

    // 2. Uses of every view by what remains.
    let uses = view_uses(doc)?;
    let remove_views: BTreeSet<usize> =
        touched_views.iter().copied().filter(|v| uses.get(v).is_none_or(Vec::is_empty)).collect();

    // 3. Lay out the bytes.
    let laid = layout_buffers(doc, &uses, &touched_views, &remove_views, opts)?;
    let vmap = remove_elements(doc, "bufferViews", &remove_views);
    view_refs(&mut doc.json, |v| vmap.apply(v));
    stats.views_removed = remove_views.len();
    drop_empty_arrays(doc);
    Ok((stats, laid))
}

/// glTF forbids empty top-level arrays: remove the ones the repack emptied.
fn drop_empty_arrays(doc: &mut Document) {
    if let Some(root) = doc.json.as_object_mut() {
        for key in ["accessors", "bufferViews", "buffers"] {
            if root.get(key).and_then(Value::as_array).is_some_and(Vec::is_empty) {
                root.remove(key);
            }
        }
    }
}

/// The byte ranges each bufferView is used for.
fn view_uses(doc: &Document) -> Result<BTreeMap<usize, Vec<Use>>, String> {
    let mut uses: BTreeMap<usize, Vec<Use>> = BTreeMap::new();
    let views = doc.array("bufferViews");
    for (i, acc) in doc.array("accessors").iter().enumerate() {
        let l = layout_of(acc, i)?;
        let elem = component_size(l.component_type).unwrap() * l.components;
        if let Some(v) = get_usize(acc, "bufferView") {
            let stride = views.get(v).and_then(|bv| get_usize(bv, "byteStride"));
            let off = get_usize(acc, "byteOffset").unwrap_or(0);
            let u = match stride {
                Some(_) => Use::Whole,
                None => Use::Range(off, off + elem * l.count),
            };
            uses.entry(v).or_default().push(u);
        }
        if let Some(sparse) = acc.get("sparse") {
            let n = get_usize(sparse, "count").unwrap_or(0);
            let isize = match sparse.pointer("/indices/componentType").and_then(Value::as_u64) {
                Some(5121) => 1,
                Some(5123) => 2,
                _ => 4,
            };
            for (part, size) in [("indices", isize), ("values", elem)] {
                if let Some(v) = sparse.get(part).and_then(|p| get_usize(p, "bufferView")) {
                    let off = sparse.get(part).and_then(|p| get_usize(p, "byteOffset")).unwrap_or(0);
                    uses.entry(v).or_default().push(Use::Range(off, off + n * size));
                }
            }
        }
    }
    for img in doc.array("images") {
        if let Some(v) = get_usize(img, "bufferView") {
            uses.entry(v).or_default().push(Use::Whole);
        }
    }
    for mesh in doc.array("meshes") {
        for prim in mesh.get("primitives").and_then(Value::as_array).into_iter().flatten() {
            if let Some(v) = prim.pointer("/extensions/KHR_draco_mesh_compression/bufferView").and_then(Value::as_u64) {
                uses.entry(v as usize).or_default().push(Use::Whole);
            }
        }
    }
    Ok(uses)
}

/// Merged ranges of a view's uses, `None` if the view must be kept whole.
fn kept_ranges(uses: &[Use]) -> Option<Vec<(usize, usize)>> {
    let mut ranges = Vec::new();
    for u in uses {
        match *u {
            Use::Whole => return None,
            Use::Range(a, b) => ranges.push((a, b)),
        }
    }
    ranges.sort_unstable();
    let mut merged: Vec<(usize, usize)> = Vec::new();
    for (a, b) in ranges {
        match merged.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => merged.push((a, b)),
        }
    }
    Some(merged)
}

fn align4(x: usize) -> usize {
    (x + 3) & !3
}

fn set(obj: &mut Value, key: &str, v: usize) {
    if let Some(m) = obj.as_object_mut() {
        match m.get_mut(key) {
            Some(old) => *old = Value::from(v),
            None => {
                m.insert(key.into(), Value::from(v));
            }
        }
    }
}

/// Lays every kept view out in fresh buffers and rewrites offsets, lengths and buffer indices.
fn layout_buffers(
    doc: &mut Document,
    uses: &BTreeMap<usize, Vec<Use>>,
    touched: &BTreeSet<usize>,
    removed: &BTreeSet<usize>,
    opts: RepackOptions,
) -> Result<LaidOut, String> {
    let nbuf = doc.buffers.len().max(1);
    let target = |b: usize| if opts.merge_buffers { 0 } else { b };
    let mut pieces: Vec<Vec<Piece>> = vec![Vec::new(); nbuf];
    let mut lens = vec![0usize; nbuf];
    // Per compacted view: (old start, old end, new offset within the view) of each kept range.
    let mut shifts: HashMap<usize, Vec<(usize, usize, usize)>> = HashMap::new();
    let pending = std::mem::take(&mut doc.pending_views);
    let mut views = std::mem::take(doc.array_mut("bufferViews"));
    for (i, view) in views.iter_mut().enumerate() {
        if removed.contains(&i) {
            continue;
        }
        let (src_buf, off, len) = match pending.get(&i) {
            Some(p) => (0, 0, p.len()),
            None => {
                let b = get_usize(view, "buffer").ok_or_else(|| format!("bufferView {i} has no buffer"))?;
                let off = get_usize(view, "byteOffset").unwrap_or(0);
                let len = get_usize(view, "byteLength").unwrap_or(0);
                let data = doc.buffers.get(b).ok_or_else(|| format!("bufferView {i}: buffer {b} does not exist"))?;
                if off.checked_add(len).is_none_or(|e| e > data.len()) {
                    return Err(format!("bufferView {i} is out of bounds of buffer {b} ({} bytes)", data.len()));
                }
                (b, off, len)
            }
        };
        let dst = target(src_buf);
        let start = align4(lens[dst]);
        if start > lens[dst] {
            pieces[dst].push(Piece::Zeros(start - lens[dst]));
        }
        let ranges = if touched.contains(&i) && !pending.contains_key(&i) {
            uses.get(&i).and_then(|u| kept_ranges(u))
        } else {
            None
        };
        let mut view_len = 0;
        match ranges {
            None if pending.contains_key(&i) => {
                pieces[dst].push(Piece::Pending(i));
                view_len = len;
            }
            None => {
                pieces[dst].push(Piece::Input { buffer: src_buf, start: off, end: off + len });
                view_len = len;
            }
            Some(ranges) => {
                let mut map = Vec::new();
                for (a, b) in ranges {
                    let b = b.min(len);
                    let a = a.min(b);
                    // keep each range's alignment (mod 4) relative to the view start
                    let at = view_len + (a % 4 + 4 - view_len % 4) % 4;
                    if at > view_len {
                        pieces[dst].push(Piece::Zeros(at - view_len));
                    }
                    pieces[dst].push(Piece::Input { buffer: src_buf, start: off + a, end: off + b });
                    view_len = at + (b - a);
                    map.push((a, b, at));
                }
                shifts.insert(i, map);
            }
        }
        lens[dst] = start + view_len;
        set(view, "buffer", dst);
        set(view, "byteLength", view_len);
        set_offset(view, start);
    }
    *doc.array_mut("bufferViews") = views;
    shift_accessor_offsets(doc, &shifts);
    let pieces = finish_buffers(doc, pieces, &lens, opts);
    Ok(LaidOut { pieces, pending })
}

/// New byteOffsets for accessors inside compacted views.
fn shift_accessor_offsets(doc: &mut Document, shifts: &HashMap<usize, Vec<(usize, usize, usize)>>) {
    if shifts.is_empty() {
        return;
    }
    let moved = |view: Option<usize>, off: usize| -> Option<usize> {
        let map = shifts.get(&view?)?;
        map.iter().find(|(a, b, _)| off >= *a && off < (*b).max(*a + 1)).map(|(a, _, at)| at + (off - a))
    };
    for acc in doc.array_mut("accessors").iter_mut() {
        let view = get_usize(acc, "bufferView");
        if let Some(new) = moved(view, get_usize(acc, "byteOffset").unwrap_or(0)) {
            set_offset(acc, new);
        }
        for part in ["indices", "values"] {
            if let Some(p) = acc.get_mut("sparse").and_then(|s| s.get_mut(part)) {
                let view = get_usize(p, "bufferView");
                if let Some(new) = moved(view, get_usize(p, "byteOffset").unwrap_or(0)) {
                    set_offset(p, new);
                }
            }
        }
    }
}

fn set_offset(obj: &mut Value, off: usize) {
    if let Some(m) = obj.as_object_mut() {
        if off == 0 {
            m.remove("byteOffset");
        } else {
            m.insert("byteOffset".into(), Value::from(off));
        }
    }
}

/// Sets the buffers' byteLength; drops buffers left empty and renumbers the views' buffers.
fn finish_buffers(doc: &mut Document, pieces: Vec<Vec<Piece>>, lens: &[usize], opts: RepackOptions) -> Vec<Vec<Piece>> {
    let mut objs = std::mem::take(doc.array_mut("buffers"));
    if objs.is_empty() {
        objs.push(Value::Object(Map::new()));
    }
    if opts.merge_buffers {
        objs.truncate(1);
    }
    let mut map = Vec::new();
    let mut kept_objs = Vec::new();
    let mut kept_pieces = Vec::new();
    for (i, (mut obj, p)) in objs.into_iter().zip(pieces).enumerate() {
        map.push((lens[i] > 0).then_some(kept_objs.len()));
        if lens[i] == 0 {
            continue;
        }
        set(&mut obj, "byteLength", lens[i]);
        kept_objs.push(obj);
        kept_pieces.push(p);
    }
    let map = Renumbering(map);
    for v in doc.array_mut("bufferViews").iter_mut() {
        if let Some(b) = v.get_mut("buffer") {
            map.apply(b);
        }
    }
    *doc.array_mut("buffers") = kept_objs;
    kept_pieces
}

/// Keeps every buffer as it is and appends the pending views to the end of buffer 0.
fn append_pending(doc: &mut Document) -> LaidOut {
    let mut pieces: Vec<Vec<Piece>> =
        doc.buffers.iter().enumerate().map(|(i, b)| vec![Piece::Input { buffer: i, start: 0, end: b.len() }]).collect();
    let pending = std::mem::take(&mut doc.pending_views);
    if pending.is_empty() {
        return LaidOut { pieces, pending };
    }
    if pieces.is_empty() {
        pieces.push(Vec::new());
        doc.array_mut("buffers").push(Value::Object(Map::new()));
    }
    let mut len = doc.buffers.first().map_or(0, |b| b.len());
    let mut order: Vec<usize> = pending.keys().copied().collect();
    order.sort_unstable();
    for i in order {
        let start = align4(len);
        if start > len {
            pieces[0].push(Piece::Zeros(start - len));
        }
        pieces[0].push(Piece::Pending(i));
        len = start + pending[&i].len();
        let view = &mut doc.array_mut("bufferViews")[i];
        set(view, "buffer", 0);
        set_offset(view, start);
    }
    set(&mut doc.array_mut("buffers")[0], "byteLength", len);
    LaidOut { pieces, pending }
}
