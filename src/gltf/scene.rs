//! The node hierarchy and world space: parents, rest transforms, and a node's world transform
//! at time t under one animation, composed from the animated TRS of the node and every
//! ancestor (glTF 2.0 spec 3.5.2–3.5.3: M = T·R·S, world = parent world · local).
//!
//! The parts an animator watches (hands, feet, head) are children, often with no translation
//! channel at all: they move because their ancestors rotate. [`World::world_path`] gives their
//! trajectory in world space, sampled densely enough for an arc-length table.

use super::animation::{channels, pointer_node_trs, read_keys, target_of, Keys};
use super::sampling::{sample, Kind};
use super::Document;
use crate::geometry::Path;
use glam::{DMat4, DQuat, DVec3};
use serde_json::Value;

/// A node's transform when nothing animates it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rest {
    /// `matrix` (column-major).
    Matrix(DMat4),
    /// `translation`, `rotation` (x y z w), `scale`.
    Trs { t: DVec3, r: DQuat, s: DVec3 },
}

impl Rest {
    fn trs(&self) -> (DVec3, DQuat, DVec3) {
        match *self {
            Rest::Trs { t, r, s } => (t, r, s),
            Rest::Matrix(m) => {
                let (s, r, t) = m.to_scale_rotation_translation();
                (t, r, s)
            }
        }
    }
}

/// Parents and rest transforms of every node.
#[derive(Clone, Debug, PartialEq)]
pub struct Hierarchy {
    parents: Vec<Option<usize>>,
    rest: Vec<Rest>,
}

fn numbers<const N: usize>(node: &Value, key: &str) -> Option<[f64; N]> {
    let a = node.get(key)?.as_array()?;
    if a.len() != N {
        return None;
    }
    let mut out = [0.0; N];
    for (o, v) in out.iter_mut().zip(a) {
        *o = v.as_f64()?;
    }
    Some(out)
}

/// The parent of every node, from their `children`, checked: each child a node index, each
/// node at most one parent, no node its own ancestor, no node more than `max_depth` levels
/// below a root. Linear in the number of nodes: each node's depth is found once, by walking up
/// to the first node whose depth is known (a node met again on the same walk is a cycle).
pub fn parents(nodes: &[Value], max_depth: u64) -> Result<Vec<Option<usize>>, String> {
    let n = nodes.len();
    let mut parents = vec![None; n];
    for (p, node) in nodes.iter().enumerate() {
        for c in node.get("children").and_then(Value::as_array).into_iter().flatten() {
            let c = c.as_u64().map(|c| c as usize).filter(|&c| c < n);
            let c = c.ok_or_else(|| format!("node {p} has a child that is not a node index"))?;
            if let Some(q) = parents[c] {
                return Err(format!("node {c} is a child of both node {q} and node {p}"));
            }
            parents[c] = Some(p);
        }
    }
    const UNKNOWN: u64 = u64::MAX;
    const ON_WALK: u64 = u64::MAX - 1;
    let mut depth = vec![UNKNOWN; n];
    let mut walk = Vec::new();
    for start in 0..n {
        let mut at = start;
        // up to a root or a node of known depth
        let base = loop {
            match depth[at] {
                ON_WALK => return Err(format!("node {at} is its own ancestor (the node hierarchy has a cycle)")),
                UNKNOWN => {}
                d => break d,
            }
            depth[at] = ON_WALK;
            walk.push(at);
            match parents[at] {
                Some(p) => at = p,
                None => break 0,
            }
        };
        // the walk's top node is a root (depth 0) or the child of a node of depth `base`
        let top_is_root = walk.last().is_some_and(|&t| parents[t].is_none());
        let first = if top_is_root { 0 } else { base + 1 };
        for (d, &m) in (first..).zip(walk.iter().rev()) {
            if d > max_depth {
                return Err(format!(
                    "node {start} is more than {max_depth} levels below its root, the limit of the hierarchy's depth (--max-depth raises it)"
                ));
            }
            depth[m] = d;
        }
        walk.clear();
    }
    Ok(parents)
}

impl Hierarchy {
    /// Reads `nodes`: their `children` (each node at most one parent, no cycles, at most
    /// `doc.limits.max_depth` levels deep: [`parents`]) and rest transforms.
    pub fn from_document(doc: &Document) -> Result<Self, String> {
        let nodes = doc.array("nodes");
        let parents = parents(nodes, doc.limits.max_depth)?;
        let rest = nodes
            .iter()
            .map(|node| match numbers::<16>(node, "matrix") {
                Some(m) => Rest::Matrix(DMat4::from_cols_array(&m)),
                None => {
                    let t = numbers::<3>(node, "translation").map_or(DVec3::ZERO, DVec3::from_array);
                    let r =
                        numbers::<4>(node, "rotation").map_or(DQuat::IDENTITY, |q| DQuat::from_array(q).normalize());
                    let s = numbers::<3>(node, "scale").map_or(DVec3::ONE, DVec3::from_array);
                    Rest::Trs { t, r, s }
                }
            })
            .collect();
        Ok(Hierarchy { parents, rest })
    }

    /// A hierarchy from parents and rest transforms (for tests and tools).
    pub fn new(parents: Vec<Option<usize>>, rest: Vec<Rest>) -> Self {
        assert_eq!(parents.len(), rest.len());
        Hierarchy { parents, rest }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.parents.len()
    }

    /// True when there are no nodes.
    pub fn is_empty(&self) -> bool {
        self.parents.is_empty()
    }

    /// The parent of node `n`.
    pub fn parent(&self, n: usize) -> Option<usize> {
        self.parents[n]
    }

    /// Node `n`, its parent, its grandparent, ... up to a root.
    pub fn chain(&self, n: usize) -> Vec<usize> {
        let mut out = vec![n];
        while let Some(p) = self.parents[*out.last().unwrap()] {
            out.push(p);
        }
        out
    }

    /// Node `n` and every node below it.
    pub fn subtree(&self, n: usize) -> Vec<usize> {
        (0..self.len()).filter(|&m| self.chain(m).contains(&n)).collect()
    }
}

/// The translation, rotation and scale channels of one node in one animation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NodeChannels {
    pub translation: Option<Keys>,
    pub rotation: Option<Keys>,
    pub scale: Option<Keys>,
}

/// The hierarchy posed by one animation.
#[derive(Clone, Debug)]
pub struct World {
    pub hierarchy: Hierarchy,
    channels: Vec<NodeChannels>,
}

impl World {
    /// The hierarchy of `doc` under animation `a`: its translation, rotation and scale channels,
    /// targeted by node or by KHR_animation_pointer (`/nodes/N/translation` ...).
    pub fn new(doc: &Document, a: usize) -> Result<Self, String> {
        let hierarchy = Hierarchy::from_document(doc)?;
        let mut by_node = vec![NodeChannels::default(); hierarchy.len()];
        for ch in channels(doc, a)? {
            let target = target_of(doc, a, ch.index);
            let (node, prop) = match ch.node {
                Some(n) => (n, target.as_str()),
                None => match pointer_node_trs(&target) {
                    Some((n, p)) if n < hierarchy.len() => (n, p),
                    _ => continue,
                },
            };
            let slot = match prop {
                "translation" => &mut by_node[node].translation,
                "rotation" => &mut by_node[node].rotation,
                "scale" => &mut by_node[node].scale,
                _ => continue,
            };
            let keys = read_keys(doc, a, ch.sampler)?;
            let want = if prop == "rotation" { 4 } else { 3 };
            if keys.width != want {
                return Err(format!(
                    "animation {a} channel {}: {prop} values have {} components, not {want}",
                    ch.index, keys.width
                ));
            }
            *slot = Some(keys);
        }
        Ok(World { hierarchy, channels: by_node })
    }

    /// A posed hierarchy from its parts (for tests and tools).
    pub fn from_parts(hierarchy: Hierarchy, channels: Vec<NodeChannels>) -> Self {
        assert_eq!(hierarchy.len(), channels.len());
        World { hierarchy, channels }
    }

    /// The channels of node `n`.
    pub fn channels(&self, n: usize) -> &NodeChannels {
        &self.channels[n]
    }

    /// Node `n`'s local translation, rotation and scale at time `t`.
    pub fn local_trs(&self, n: usize, t: f64) -> (DVec3, DQuat, DVec3) {
        let (mut tr, mut r, mut s) = self.hierarchy.rest[n].trs();
        let ch = &self.channels[n];
        let mut v = [0.0; 4];
        if let Some(k) = &ch.translation {
            sample(k, Kind::Vector, t, &mut v[..3]);
            tr = DVec3::new(v[0], v[1], v[2]);
        }
        if let Some(k) = &ch.rotation {
            sample(k, Kind::Rotation, t, &mut v);
            r = DQuat::from_array(v);
        }
        if let Some(k) = &ch.scale {
            sample(k, Kind::Vector, t, &mut v[..3]);
            s = DVec3::new(v[0], v[1], v[2]);
        }
        (tr, r, s)
    }

    fn animated(&self, n: usize) -> bool {
        let c = &self.channels[n];
        c.translation.is_some() || c.rotation.is_some() || c.scale.is_some()
    }

    /// Node `n`'s local matrix at time `t` (its `matrix` when nothing animates it).
    pub fn local(&self, n: usize, t: f64) -> DMat4 {
        if let (Rest::Matrix(m), false) = (self.hierarchy.rest[n], self.animated(n)) {
            return m;
        }
        let (tr, r, s) = self.local_trs(n, t);
        DMat4::from_scale_rotation_translation(s, r, tr)
    }

    /// Node `n`'s world matrix at time `t`.
    pub fn world(&self, n: usize, t: f64) -> DMat4 {
        self.hierarchy.chain(n).iter().rev().fold(DMat4::IDENTITY, |m, &k| m * self.local(k, t))
    }

    /// Node `n`'s world position (the origin of its local frame) at time `t`.
    pub fn world_translation(&self, n: usize, t: f64) -> DVec3 {
        self.world(n, t).w_axis.truncate()
    }

    /// Every key time of the channels that move node `n` in world space (its own and its
    /// ancestors'), sorted, without repeats.
    pub fn key_times(&self, n: usize) -> Vec<f64> {
        let mut out: Vec<f64> = Vec::new();
        for k in self.hierarchy.chain(n) {
            let c = &self.channels[k];
            for keys in [&c.translation, &c.rotation, &c.scale].into_iter().flatten() {
                out.extend_from_slice(&keys.times);
            }
        }
        out.sort_by(f64::total_cmp);
        out.dedup();
        out
    }

    /// Node `n`'s trajectory in world space: a polyline through its world positions at every
    /// key time of [`World::key_times`] and `per_second` evenly spaced samples per second
    /// between them (between keys a parent's rotation swings the child along an arc). `None`
    /// when fewer than two key times move the node.
    pub fn world_path(&self, n: usize, per_second: f64) -> Option<Path> {
        let keys = self.key_times(n);
        if keys.len() < 2 {
            return None;
        }
        let mut times = Vec::with_capacity(keys.len());
        for pair in keys.windows(2) {
            let (t0, t1) = (pair[0], pair[1]);
            let m = ((t1 - t0) * per_second).ceil().max(1.0) as usize;
            for i in 0..m {
                times.push(if i == 0 { t0 } else { t0 + (t1 - t0) * i as f64 / m as f64 });
            }
        }
        times.push(*keys.last().unwrap());
        times.dedup();
        let points: Vec<DVec3> = times.iter().map(|&t| self.world_translation(n, t)).collect();
        Some(Path::linear(times, &points))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gltf::animation::Interpolation;

    fn trs(t: DVec3) -> Rest {
        Rest::Trs { t, r: DQuat::IDENTITY, s: DVec3::ONE }
    }

    /// Root at (0, 0, 5) turning 90° about z over 1 s; child 1 unit along its x, scaled 2 by the
    /// root; grandchild moving along its parent's y.
    fn arm() -> World {
        let h = Hierarchy::new(
            vec![None, Some(0), Some(1)],
            vec![
                Rest::Trs { t: DVec3::new(0.0, 0.0, 5.0), r: DQuat::IDENTITY, s: DVec3::splat(2.0) },
                trs(DVec3::X),
                trs(DVec3::ZERO),
            ],
        );
        let q = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
        let root = NodeChannels {
            rotation: Some(Keys {
                times: vec![0.0, 1.0],
                values: vec![0.0, 0.0, 0.0, 1.0, q.x, q.y, q.z, q.w],
                width: 4,
                interpolation: Interpolation::Linear,
            }),
            ..Default::default()
        };
        let tip = NodeChannels {
            translation: Some(Keys {
                times: vec![0.0, 2.0],
                values: vec![0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
                width: 3,
                interpolation: Interpolation::Linear,
            }),
            ..Default::default()
        };
        World::from_parts(h, vec![root, NodeChannels::default(), tip])
    }

    #[test]
    fn child_positions_compose_parent_rotation_and_scale() {
        let w = arm();
        for &t in &[0.0, 0.25, 0.5, 1.0] {
            let a = t * std::f64::consts::FRAC_PI_2;
            let want = DVec3::new(2.0 * a.cos(), 2.0 * a.sin(), 5.0);
            assert!((w.world_translation(1, t) - want).length() < 1e-12, "t {t}");
        }
        // Grandchild at t = 1: root turned 90°, tip at (1, 0.5, 0) in the child frame → scaled
        // by 2 and turned: (-1, 2, 5).
        let p = w.world_translation(2, 1.0);
        assert!((p - DVec3::new(-1.0, 2.0, 5.0)).length() < 1e-12, "{p}");
        assert_eq!(w.key_times(2), vec![0.0, 1.0, 2.0]);
        assert_eq!(w.key_times(1), vec![0.0, 1.0]);
    }

    #[test]
    fn world_path_follows_the_arc() {
        let w = arm();
        let p = w.world_path(1, 48.0).unwrap();
        assert_eq!(p.times().len(), 49);
        // Quarter circle of radius 2: length π, to polyline accuracy (48 chords).
        let want = std::f64::consts::PI;
        assert!((p.length() - want).abs() < 1e-3 * want, "{}", p.length());
        assert!(w.world_path(0, 48.0).is_some_and(|p| p.length() == 0.0));
    }

    #[test]
    fn hierarchy_from_json_with_matrix_and_cycles_refused() {
        let doc = |nodes: &str| {
            crate::gltf::read::parse(
                format!(r#"{{"asset":{{"version":"2.0"}},"nodes":{nodes}}}"#).as_bytes(),
                std::path::Path::new("."),
            )
            .unwrap()
        };
        let d = doc(
            r#"[{"children":[1],"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 3,0,0,1]},{"translation":[0,1,0]},{"children":[0]}]"#,
        );
        let h = Hierarchy::from_document(&d).unwrap();
        assert_eq!(h.chain(1), vec![1, 0, 2]);
        assert_eq!(h.subtree(0), vec![0, 1]);
        let w = World::from_parts(h, vec![NodeChannels::default(); 3]);
        assert_eq!(w.world_translation(1, 0.0), DVec3::new(3.0, 1.0, 0.0));
        // refused when read (in every mode), by `parents`
        let nodes = |text: &str| serde_json::from_str::<Vec<Value>>(text).unwrap();
        let cycle = nodes(r#"[{"children":[1]},{"children":[0]}]"#);
        assert!(parents(&cycle, 10).unwrap_err().contains("cycle"));
        assert!(parents(&nodes(r#"[{"children":[0]}]"#), 10).unwrap_err().contains("node 0 is its own ancestor"));
        let two = nodes(r#"[{"children":[1]},{"children":[2]},{"children":[1]}]"#);
        assert!(parents(&two, 10).unwrap_err().contains("child of both"));
        // depth: node 0 ← 2 ← 1 is two levels below root 2 ... and a walk that stops at a known depth
        let tree = nodes(r#"[{"children":[1]},{"children":[3]},{"children":[0]},{}]"#);
        assert_eq!(parents(&tree, 3).unwrap(), vec![Some(2), Some(0), None, Some(1)]);
        assert!(parents(&tree, 2).unwrap_err().contains("node 3 is more than 2 levels below its root"));
    }
}
