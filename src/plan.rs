//! Planning: which channels to retime, grouped by the sampler they share, and which to leave.

use crate::error::Error;
use crate::gltf::animation::{channels, interpolation, key_count, Interpolation};
use crate::gltf::Document;
use serde_json::Value;

/// A sampler whose translation track will be retimed, with the channels that use it.
#[derive(Clone, Debug)]
pub struct TrackPlan {
    pub animation: usize,
    pub sampler: usize,
    /// (channel index, node index) of every selected translation channel using the sampler.
    pub channels: Vec<(usize, usize)>,
    /// The sampler is also used by channels that are not retimed: give ours a copy.
    pub shared: bool,
    pub interpolation: Interpolation,
}

/// A translation channel left as it is, and why.
#[derive(Clone, Debug)]
pub struct KeptChannel {
    pub animation: usize,
    pub channel: usize,
    pub node: usize,
    pub interpolation: Option<Interpolation>,
    pub reason: String,
}

/// Selection: `None` means all.
#[derive(Clone, Debug, Default)]
pub struct Selection {
    /// Node names or indices.
    pub nodes: Option<Vec<String>>,
    /// Animation name or index.
    pub animation: Option<String>,
}

/// The plan for a document.
#[derive(Clone, Debug, Default)]
pub struct Plan {
    pub tracks: Vec<TrackPlan>,
    pub kept: Vec<KeptChannel>,
    /// Channels of other paths (rotation, scale, weights, pointer) in the selected animations.
    pub untouched: usize,
}

fn find_by_name_or_index(list: &[Value], what: &str, key: &str) -> Option<usize> {
    if let Some(i) = list.iter().position(|v| v.get("name").and_then(Value::as_str) == Some(key)) {
        return Some(i);
    }
    key.parse::<usize>().ok().filter(|&i| i < list.len()).or_else(|| {
        let _ = what;
        None
    })
}

fn names(list: &[Value]) -> String {
    let n: Vec<String> = list
        .iter()
        .enumerate()
        .map(|(i, v)| v.get("name").and_then(Value::as_str).map_or(i.to_string(), |s| format!("'{s}'")))
        .take(12)
        .collect();
    if n.is_empty() {
        "none".into()
    } else {
        n.join(", ")
    }
}

/// Plans the retiming of `doc` (file errors name `file`).
pub fn plan(doc: &Document, sel: &Selection, file: &std::path::Path) -> Result<Plan, Error> {
    let anims = doc.array("animations");
    let selected_anims: Vec<usize> = match &sel.animation {
        None => (0..anims.len()).collect(),
        Some(a) => vec![find_by_name_or_index(anims, "animation", a).ok_or_else(|| {
            Error::Usage(format!("{}: no animation '{a}' (animations: {})", file.display(), names(anims)))
        })?],
    };
    let nodes = doc.array("nodes");
    let selected_nodes: Option<Vec<usize>> = match &sel.nodes {
        None => None,
        Some(list) => Some(
            list.iter()
                .map(|n| {
                    find_by_name_or_index(nodes, "node", n).ok_or_else(|| {
                        Error::Usage(format!("{}: no node '{n}' (nodes: {})", file.display(), names(nodes)))
                    })
                })
                .collect::<Result<_, _>>()?,
        ),
    };
    let file_err = |m: String| Error::file(file, m);
    let mut out = Plan::default();
    for a in selected_anims {
        let chans = channels(doc, a).map_err(file_err)?;
        let mut by_sampler: Vec<(usize, Vec<(usize, usize)>)> = Vec::new();
        for ch in &chans {
            let Some(node) = ch.node.filter(|_| ch.path == "translation") else {
                out.untouched += 1;
                continue;
            };
            if selected_nodes.as_ref().is_some_and(|s| !s.contains(&node)) {
                out.untouched += 1;
                continue;
            }
            let interp = interpolation(doc, a, ch.sampler).map_err(file_err)?;
            if interp == Interpolation::Step {
                out.kept.push(KeptChannel {
                    animation: a,
                    channel: ch.index,
                    node,
                    interpolation: Some(interp),
                    reason: "STEP interpolation: left exactly as it is".into(),
                });
                continue;
            }
            match by_sampler.iter_mut().find(|(s, _)| *s == ch.sampler) {
                Some((_, list)) => list.push((ch.index, node)),
                None => by_sampler.push((ch.sampler, vec![(ch.index, node)])),
            }
        }
        for (s, list) in by_sampler {
            let keys = key_count(doc, a, s).map_err(file_err)?;
            let interp = interpolation(doc, a, s).map_err(file_err)?;
            if keys < 2 {
                for &(c, node) in &list {
                    out.kept.push(KeptChannel {
                        animation: a,
                        channel: c,
                        node,
                        interpolation: Some(interp),
                        reason: format!("{keys} key(s): nothing to retime"),
                    });
                }
                continue;
            }
            let users = chans.iter().filter(|c| c.sampler == s).count();
            out.tracks.push(TrackPlan {
                animation: a,
                sampler: s,
                shared: users > list.len(),
                channels: list,
                interpolation: interp,
            });
        }
    }
    Ok(out)
}
