//! Planning: which channels to retime, grouped by the sampler they share, and which to leave.

use crate::error::Error;
use crate::gltf::animation::{channels, interpolation, key_count, target_of, Channel, Interpolation};
use crate::gltf::names::NameList;
use crate::gltf::sampling::Kind;
use crate::gltf::scene::World;
use crate::gltf::Document;
use serde_json::Value;
use std::collections::HashMap;

/// Which path of a node drives its easing (`--path`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PathChoice {
    /// Translation where the node has a translation channel, else rotation, else scale, else
    /// weights.
    #[default]
    Auto,
    Translation,
    Rotation,
    Scale,
    Weights,
}

impl PathChoice {
    /// From `--path`'s text.
    pub fn parse(s: &str) -> Result<Self, String> {
        Ok(match s {
            "auto" => PathChoice::Auto,
            "translation" => PathChoice::Translation,
            "rotation" => PathChoice::Rotation,
            "scale" => PathChoice::Scale,
            "weights" => PathChoice::Weights,
            _ => return Err(format!("--path: '{s}' is not one of auto, translation, rotation, scale, weights")),
        })
    }

    pub fn as_str(self) -> &'static str {
        match self {
            PathChoice::Auto => "auto",
            PathChoice::Translation => "translation",
            PathChoice::Rotation => "rotation",
            PathChoice::Scale => "scale",
            PathChoice::Weights => "weights",
        }
    }

    /// The rank of a channel animating `path` as a node's driver (lower drives; `None`: never).
    fn rank(self, path: &str) -> Option<u8> {
        let rank = match path {
            "translation" => 0,
            "rotation" => 1,
            "scale" => 2,
            "weights" => 3,
            _ => return None,
        };
        match self {
            PathChoice::Auto => Some(rank),
            _ => (self.as_str() == path).then_some(0),
        }
    }
}

/// The path a track eases along.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Driving {
    #[default]
    Translation,
    Rotation,
    Scale,
    Weights,
}

impl Driving {
    fn of(path: &str) -> Self {
        match path {
            "rotation" => Driving::Rotation,
            "scale" => Driving::Scale,
            "weights" => Driving::Weights,
            _ => Driving::Translation,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Driving::Translation => "translation",
            Driving::Rotation => "rotation",
            Driving::Scale => "scale",
            Driving::Weights => "weights",
        }
    }
}

/// A sampler whose track will be retimed (a translation, or the rotation, scale or weights
/// that drive a node), with the channels that use it.
#[derive(Clone, Debug)]
pub struct TrackPlan {
    pub animation: usize,
    pub sampler: usize,
    /// (channel index, node index) of every selected channel of the driving path using the
    /// sampler.
    pub channels: Vec<(usize, usize)>,
    /// The path the channels animate (translation unless `--path` chose otherwise).
    pub path: Driving,
    /// The sampler is also used by channels that are not retimed: give ours a copy.
    pub shared: bool,
    pub interpolation: Interpolation,
    /// Samplers whose channels follow this track's time warp τ (`--warp node`: the other
    /// channels of the same nodes; `--driver`: every other channel of the animation).
    pub followers: Vec<Follower>,
    /// `Some(node)`: the trajectory is this node's path in world space (`--space world`);
    /// `channels` is then empty (`sampler`, `shared` and `interpolation` mean nothing) and the
    /// node's own channels are followers.
    pub world: Option<usize>,
}

/// A sampler whose channels are resampled through a track's τ.
#[derive(Clone, Debug, PartialEq)]
pub struct Follower {
    pub sampler: usize,
    /// (channel index, what it animates: `rotation`, `scale`, `weights`, `translation`, or a
    /// KHR_animation_pointer pointer) of every channel of the animation using the sampler.
    pub channels: Vec<(usize, String)>,
    pub kind: Kind,
    pub interpolation: Interpolation,
}

/// How the other channels keep in step with an eased translation.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Coherence {
    /// Translation only: every other channel is left as it is.
    None,
    /// `--warp node`: a retimed node's rotation, scale, weights (and pointer channels under
    /// `/nodes/N/`) follow its translation's τ.
    #[default]
    Node,
    /// `--driver NODE`: τ from one node's trajectory (its translation, or with `world` its
    /// path in world space) retimes every channel of each selected animation.
    Driver { node: String, world: bool },
}

impl Coherence {
    /// From the command line's flags: `--warp none` (`warp_none`), `--driver NODE`, `--space
    /// world` (`world`, which needs a driver).
    pub fn from_flags(warp_none: bool, driver: Option<&str>, world: bool) -> Result<Self, String> {
        match (driver, warp_none) {
            (Some(_), true) => {
                Err("--driver retimes every channel through τ: it cannot be combined with --warp none".into())
            }
            (Some(node), false) => Ok(Coherence::Driver { node: node.to_string(), world }),
            (None, _) if world => Err("--space world measures the driver's trajectory: give --driver NODE".into()),
            (None, false) => Ok(Coherence::Node),
            (None, true) => Ok(Coherence::None),
        }
    }

    /// A short stable description (for stamps and reports): `node`, `none`, `driver:N:local`.
    pub fn describe(&self) -> String {
        match self {
            Coherence::None => "none".into(),
            Coherence::Node => "node".into(),
            Coherence::Driver { node, world } => format!("driver:{node}:{}", if *world { "world" } else { "local" }),
        }
    }
}

/// (channel index, node index) pairs.
type ChannelsOfNodes = Vec<(usize, usize)>;

/// A channel of a driving path left as it is, and why.
#[derive(Clone, Debug)]
pub struct KeptChannel {
    pub animation: usize,
    pub channel: usize,
    pub node: usize,
    pub path: Driving,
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
    /// Which path drives each node (`--path`).
    pub path: PathChoice,
}

/// The plan for a document.
#[derive(Clone, Debug, Default)]
pub struct Plan {
    pub tracks: Vec<TrackPlan>,
    pub kept: Vec<KeptChannel>,
    /// Channels of other paths (rotation, scale, weights, pointer) in the selected animations
    /// that nothing retimes.
    pub untouched: usize,
    /// Animations left as they are, and why (driver mode).
    pub warnings: Vec<String>,
}

/// The animations `sel` names (all when it names none).
fn selected_animations(doc: &Document, sel: &Selection, file: &std::path::Path) -> Result<Vec<usize>, Error> {
    let anims = NameList::of(doc, "animations");
    Ok(match &sel.animation {
        None => (0..anims.len()).collect(),
        // an animation the file lacks is the file's property, as for --nodes and --driver (exit 1)
        Some(a) => vec![anims.find(a).ok_or_else(|| {
            Error::file(file, format!("--animation: no animation '{a}' (animations: {})", anims.listing()))
        })?],
    })
}

/// Plans the retiming of `doc` (file errors name `file`).
pub fn plan(doc: &Document, sel: &Selection, coherence: &Coherence, file: &std::path::Path) -> Result<Plan, Error> {
    if let Coherence::Driver { node, world } = coherence {
        if !matches!(sel.path, PathChoice::Auto | PathChoice::Translation) {
            let p = sel.path.as_str();
            return Err(Error::Usage(format!(
                "--path {p}: --driver eases the driver's translation; it cannot be combined"
            )));
        }
        return plan_driver(doc, sel, node, *world, file);
    }
    let selected_anims = selected_animations(doc, sel, file)?;
    let selected_nodes: Option<Vec<usize>> = match &sel.nodes {
        None => None,
        Some(list) => {
            let nodes = NameList::of(doc, "nodes");
            // a node the file lacks is the file's property, as for --driver (exit 1)
            let find = |n: &String| {
                nodes
                    .find(n)
                    .ok_or_else(|| Error::file(file, format!("--nodes: no node '{n}' (nodes: {})", nodes.listing())))
            };
            Some(list.iter().map(find).collect::<Result<_, _>>()?)
        }
    };
    let file_err = |m: String| Error::file(file, m);
    let mut out = Plan::default();
    for a in selected_anims {
        let chans = channels(doc, a).map_err(file_err)?;
        let mut by_sampler: Vec<(usize, Driving, ChannelsOfNodes)> = Vec::new();
        // indexes built once per animation: the loops below stay linear in the channels
        let mut slot_of_sampler: HashMap<(usize, Driving), usize> = HashMap::new();
        let mut users: HashMap<usize, usize> = HashMap::new();
        let mut following: HashMap<usize, Vec<Channel>> = HashMap::new();
        // per node the path that drives it (the lowest rank among its channels)
        let mut driver: HashMap<usize, (u8, &str)> = HashMap::new();
        for ch in &chans {
            *users.entry(ch.sampler).or_default() += 1;
            if let Some(n) = node_of(doc, ch) {
                following.entry(n).or_default().push(ch.clone());
            }
            if let (Some(n), Some(r)) = (ch.node, sel.path.rank(&ch.path)) {
                let slot = driver.entry(n).or_insert((r, &ch.path));
                if r < slot.0 {
                    *slot = (r, &ch.path);
                }
            }
        }
        for ch in &chans {
            let drives = |n: &usize| driver.get(n).is_some_and(|&(_, p)| p == ch.path);
            let Some(node) = ch.node.filter(drives) else {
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
                    path: Driving::of(&ch.path),
                    interpolation: Some(interp),
                    reason: match Driving::of(&ch.path) {
                        Driving::Translation => "STEP interpolation: left exactly as it is".into(),
                        p => format!("STEP {}: left exactly as it is", p.as_str()),
                    },
                });
                continue;
            }
            let path = Driving::of(&ch.path);
            match slot_of_sampler.get(&(ch.sampler, path)) {
                Some(&k) => by_sampler[k].2.push((ch.index, node)),
                None => {
                    slot_of_sampler.insert((ch.sampler, path), by_sampler.len());
                    by_sampler.push((ch.sampler, path, vec![(ch.index, node)]));
                }
            }
        }
        for (s, path, list) in by_sampler {
            let keys = key_count(doc, a, s).map_err(file_err)?;
            let interp = interpolation(doc, a, s).map_err(file_err)?;
            if keys < 2 {
                for &(c, node) in &list {
                    out.kept.push(KeptChannel {
                        animation: a,
                        channel: c,
                        node,
                        path,
                        interpolation: Some(interp),
                        reason: format!("{keys} key(s): nothing to retime"),
                    });
                }
                continue;
            }
            let users = users[&s];
            let followers = if *coherence == Coherence::Node {
                let mut nodes: Vec<usize> = list.iter().map(|&(_, n)| n).collect();
                nodes.sort_unstable();
                nodes.dedup();
                // in channel order, as the animation lists them
                let mut theirs: Vec<Channel> =
                    nodes.iter().flat_map(|n| following.get(n).into_iter().flatten()).cloned().collect();
                theirs.sort_by_key(|c| c.index);
                // a translation's followers are the node's other paths (never a translation);
                // another path's are every other channel of the node (its translation too)
                let follows = |c: &Channel| match path {
                    Driving::Translation => !is_translation(doc, c),
                    _ => c.sampler != s && !list.iter().any(|&(i, _)| i == c.index),
                };
                followers(doc, a, &theirs, follows).map_err(file_err)?
            } else {
                Vec::new()
            };
            out.untouched -= followers.iter().map(|f| f.channels.len()).sum::<usize>();
            out.tracks.push(TrackPlan {
                animation: a,
                sampler: s,
                shared: users > list.len(),
                channels: list,
                path,
                interpolation: interp,
                followers,
                world: None,
            });
        }
    }
    Ok(out)
}

/// The node channel `ch` animates: its target node, or the node of a KHR_animation_pointer
/// pointer `/nodes/N/...`.
fn node_of(doc: &Document, ch: &Channel) -> Option<usize> {
    match ch.node {
        Some(n) => Some(n),
        None => {
            let target = target_of(doc, ch.animation, ch.index);
            let rest = target.strip_prefix("/nodes/")?;
            let (n, _) = rest.split_once('/')?;
            n.parse().ok()
        }
    }
}

/// Whether `ch` animates a node's translation (its path, or a pointer `/nodes/N/translation`).
fn is_translation(doc: &Document, ch: &Channel) -> bool {
    if ch.node.is_some() {
        return ch.path == "translation";
    }
    let target = target_of(doc, ch.animation, ch.index);
    target.strip_prefix("/nodes/").and_then(|r| r.split_once('/')).is_some_and(|(_, prop)| prop == "translation")
}

/// The channels of animation `a` for which `pick` holds, grouped by sampler (only the picked
/// channels: when others still use the sampler the writer gives the picked ones a copy).
fn followers(
    doc: &Document,
    a: usize,
    chans: &[Channel],
    pick: impl Fn(&Channel) -> bool,
) -> Result<Vec<Follower>, String> {
    let mut out: Vec<Follower> = Vec::new();
    for ch in chans.iter().filter(|c| pick(c)) {
        // A channel without a node and without a pointer animates nothing this tool can see.
        let target = target_of(doc, a, ch.index);
        if ch.node.is_none() && !target.starts_with('/') {
            continue;
        }
        let kind = Kind::of_path(&target);
        match out.iter_mut().find(|f| f.sampler == ch.sampler) {
            Some(f) => {
                if kind == Kind::Rotation {
                    f.kind = Kind::Rotation;
                }
                f.channels.push((ch.index, target));
            }
            None => out.push(Follower {
                sampler: ch.sampler,
                channels: vec![(ch.index, target)],
                kind,
                interpolation: interpolation(doc, a, ch.sampler)?,
            }),
        }
    }
    Ok(out)
}

/// The node `--driver` names: the one node of that name, else the node at that index. A
/// missing node, or a name two nodes share, is the file's error (exit 1): picking the first
/// of two would retime by the wrong part without a word.
fn driver_node(nodes: &NameList, driver: &str) -> Result<usize, String> {
    let named: Vec<usize> = (0..nodes.len()).filter(|&i| nodes.name(i) == Some(driver)).collect();
    match named[..] {
        [i] => Ok(i),
        [] => nodes.find(driver).ok_or_else(|| format!("--driver: no node '{driver}' (nodes: {})", nodes.listing())),
        _ => {
            let mut list: Vec<String> = named.iter().take(12).map(usize::to_string).collect();
            if named.len() > 12 {
                list.push("...".into());
            }
            Err(format!(
                "--driver: {} nodes are named '{driver}' (nodes {}): name the driver by its index",
                named.len(),
                list.join(", ")
            ))
        }
    }
}

/// Driver mode: per selected animation one track, the driver's (its translation channel, or
/// its world-space path), and every other channel of the animation following its τ.
fn plan_driver(
    doc: &Document,
    sel: &Selection,
    driver: &str,
    world: bool,
    file: &std::path::Path,
) -> Result<Plan, Error> {
    let selected_anims = selected_animations(doc, sel, file)?;
    let node = driver_node(&NameList::of(doc, "nodes"), driver).map_err(|m| Error::file(file, m))?;
    let file_err = |m: String| Error::file(file, m);
    let name_of = |a: usize| {
        doc.array("animations")[a]
            .get("name")
            .and_then(Value::as_str)
            .map_or_else(|| format!("animation {a}"), |n| format!("animation '{n}'"))
    };
    let mut out = Plan::default();
    for a in selected_anims {
        let chans = channels(doc, a).map_err(file_err)?;
        let own = chans.iter().find(|c| c.node == Some(node) && c.path == "translation");
        let leave = |out: &mut Plan, why: String| {
            out.untouched += chans.len();
            out.warnings.push(format!("{}: {why}: left as it is", name_of(a)));
        };
        let track = if world {
            let w = World::new(doc, a).map_err(file_err)?;
            if w.key_times(node).len() < 2 {
                leave(&mut out, "nothing moves the driver".into());
                continue;
            }
            TrackPlan {
                animation: a,
                sampler: own.map_or(0, |c| c.sampler),
                channels: Vec::new(),
                path: Driving::Translation,
                shared: false,
                interpolation: Interpolation::Linear,
                followers: followers(doc, a, &chans, |_| true).map_err(file_err)?,
                world: Some(node),
            }
        } else {
            let Some(own) = own else {
                leave(&mut out, "the driver has no translation channel (try --space world)".into());
                continue;
            };
            let interp = interpolation(doc, a, own.sampler).map_err(file_err)?;
            if interp == Interpolation::Step {
                leave(&mut out, "the driver's translation is STEP, which easing does not change".into());
                continue;
            }
            if key_count(doc, a, own.sampler).map_err(file_err)? < 2 {
                leave(&mut out, "the driver's translation has fewer than 2 keys".into());
                continue;
            }
            let users = chans.iter().filter(|c| c.sampler == own.sampler).count();
            let own_index = own.index;
            TrackPlan {
                animation: a,
                sampler: own.sampler,
                channels: vec![(own_index, node)],
                path: Driving::Translation,
                shared: users > 1,
                interpolation: interp,
                followers: followers(doc, a, &chans, |c| c.index != own_index).map_err(file_err)?,
                world: None,
            }
        };
        let following: usize = track.followers.iter().map(|f| f.channels.len()).sum();
        out.untouched += chans.len() - following - track.channels.len();
        out.tracks.push(track);
    }
    Ok(out)
}
