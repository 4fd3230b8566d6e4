//! The few parts of a glTF's JSON a batch looks at before easing a file, read without building
//! the document: external buffer and image URIs (to hash those files, and to lock the images
//! copied beside a .gltf output), node names and the targets of animation channels (config
//! rules by node), and the stamp of an earlier output (`asset.extras["ease-gltf"]`).
//!
//! Everything else is skipped by the parser without being stored: parsing the whole document
//! into a `serde_json::Value` cost a batch of the sample library ~15 % of its time, for a
//! document dropped again before `ease_file` reads the file. Each member reads as the `Value`
//! code read it (`as_array`, `as_str`, `as_u64`): a member of another type than expected
//! counts as absent, and a repeated key keeps its last value.

use serde::de::{Deserialize, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde_json::Value;
use std::borrow::Cow;
use std::fmt;

/// What a batch needs of a glTF's JSON.
#[derive(Debug, Default, PartialEq)]
pub struct Outline {
    /// `buffers[i].uri`, where it is a string.
    pub buffer_uris: Vec<Option<String>>,
    /// `images[i].uri`, where it is a string.
    pub image_uris: Vec<Option<String>>,
    /// `nodes[i].name`, where it is a string.
    pub node_names: Vec<Option<String>>,
    /// `target.node` and `target.path` of every channel of every animation, in order.
    pub targets: Vec<(Option<u64>, Option<String>)>,
    /// `asset.extras["ease-gltf"]`.
    pub stamp: Option<Value>,
}

impl Outline {
    /// The outline of a JSON text; `None` if it is not JSON.
    pub fn parse(json: &[u8]) -> Option<Outline> {
        let root: Root = serde_json::from_slice(json).ok()?;
        let uris = |list: List<Uri>| list.0.into_iter().map(|u| u.uri.0).collect();
        Some(Outline {
            buffer_uris: uris(root.buffers),
            image_uris: uris(root.images),
            node_names: root.nodes.0.into_iter().map(|n| n.name.0).collect(),
            targets: (root.animations.0.into_iter())
                .flat_map(|a| a.channels.0)
                .map(|c| (c.target.node.0, c.target.path.0))
                .collect(),
            stamp: root.asset.extras.stamp.0,
        })
    }
}

/// A JSON object read member by member into a struct of lenient fields; any other value
/// gives the struct's default.
macro_rules! lenient_object {
    ($name:ident { $($key:literal => $field:ident: $ty:ty),* $(,)? }) => {
        #[derive(Default)]
        struct $name {
            $($field: $ty),*
        }
        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                struct V;
                impl<'de> Visitor<'de> for V {
                    type Value = $name;
                    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                        f.write_str("any JSON value")
                    }
                    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<$name, A::Error> {
                        let mut out = $name::default();
                        while let Some(Key(key)) = map.next_key()? {
                            match key.as_ref() {
                                $($key => out.$field = map.next_value()?,)*
                                _ => {
                                    map.next_value::<IgnoredAny>()?;
                                }
                            }
                        }
                        Ok(out)
                    }
                    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<$name, A::Error> {
                        drain(seq).map(|_| $name::default())
                    }
                    scalars_give_default!($name);
                }
                d.deserialize_any(V)
            }
        }
    };
}

/// Visitor methods for the JSON scalars, each giving `T::default()`.
macro_rules! scalars_give_default {
    ($t:ty) => {
        fn visit_bool<E>(self, _: bool) -> Result<$t, E> {
            Ok(<$t>::default())
        }
        fn visit_i64<E>(self, _: i64) -> Result<$t, E> {
            Ok(<$t>::default())
        }
        fn visit_u64<E>(self, _: u64) -> Result<$t, E> {
            Ok(<$t>::default())
        }
        fn visit_f64<E>(self, _: f64) -> Result<$t, E> {
            Ok(<$t>::default())
        }
        fn visit_str<E>(self, _: &str) -> Result<$t, E> {
            Ok(<$t>::default())
        }
        fn visit_unit<E>(self) -> Result<$t, E> {
            Ok(<$t>::default())
        }
    };
}

lenient_object!(Root {
    "buffers" => buffers: List<Uri>,
    "images" => images: List<Uri>,
    "nodes" => nodes: List<Node>,
    "animations" => animations: List<Animation>,
    "asset" => asset: Asset,
});
lenient_object!(Uri { "uri" => uri: Str });
lenient_object!(Node { "name" => name: Str });
lenient_object!(Animation { "channels" => channels: List<Channel> });
lenient_object!(Channel { "target" => target: TargetObject });
lenient_object!(TargetObject { "node" => node: U64, "path" => path: Str });
lenient_object!(Asset { "extras" => extras: Extras });
lenient_object!(Extras { "ease-gltf" => stamp: Any });

/// An object key, borrowed from the text when it has no escapes.
struct Key<'de>(Cow<'de, str>);

impl<'de> Deserialize<'de> for Key<'de> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Key<'de>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a key")
            }
            fn visit_borrowed_str<E>(self, s: &'de str) -> Result<Key<'de>, E> {
                Ok(Key(Cow::Borrowed(s)))
            }
            fn visit_str<E>(self, s: &str) -> Result<Key<'de>, E> {
                Ok(Key(Cow::Owned(s.to_owned())))
            }
            fn visit_string<E>(self, s: String) -> Result<Key<'de>, E> {
                Ok(Key(Cow::Owned(s)))
            }
        }
        d.deserialize_str(V)
    }
}

/// The elements of a JSON array (`as_array`); any other value gives none.
struct List<T>(Vec<T>);

impl<T> Default for List<T> {
    fn default() -> Self {
        List(Vec::new())
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for List<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = List<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("any JSON value")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<List<T>, A::Error> {
                let mut out = Vec::new();
                while let Some(e) = seq.next_element()? {
                    out.push(e);
                }
                Ok(List(out))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<List<T>, A::Error> {
                while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
                Ok(List::default())
            }
            scalars_give_default!(List<T>);
        }
        d.deserialize_any(V(std::marker::PhantomData))
    }
}

/// A string member (`as_str`).
#[derive(Default)]
struct Str(Option<String>);

impl<'de> Deserialize<'de> for Str {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        // through `Value`, which reads numbers and strings exactly as the document does
        Ok(Str(match Value::deserialize(d)? {
            Value::String(s) => Some(s),
            _ => None,
        }))
    }
}

/// A non-negative integer member (`as_u64`).
#[derive(Default)]
struct U64(Option<u64>);

impl<'de> Deserialize<'de> for U64 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(U64(Value::deserialize(d)?.as_u64()))
    }
}

/// Any member, as a `Value`.
#[derive(Default)]
struct Any(Option<Value>);

impl<'de> Deserialize<'de> for Any {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Value::deserialize(d).map(|v| Any(Some(v)))
    }
}

fn drain<'de, A: SeqAccess<'de>>(mut seq: A) -> Result<(), A::Error> {
    while seq.next_element::<IgnoredAny>()?.is_some() {}
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The outline as the `Value` code read it.
    fn from_value(v: &Value) -> Outline {
        let list = |k: &str| v.get(k).and_then(Value::as_array).cloned().unwrap_or_default();
        let field = |list: &[Value], k: &str| -> Vec<Option<String>> {
            list.iter().map(|e| e.get(k).and_then(Value::as_str).map(String::from)).collect()
        };
        let targets = list("animations")
            .iter()
            .flat_map(|a| a.get("channels").and_then(Value::as_array).cloned().unwrap_or_default())
            .map(|c| {
                let t = c.get("target");
                (
                    t.and_then(|t| t.get("node")).and_then(Value::as_u64),
                    t.and_then(|t| t.get("path")).and_then(Value::as_str).map(String::from),
                )
            })
            .collect();
        Outline {
            buffer_uris: field(&list("buffers"), "uri"),
            image_uris: field(&list("images"), "uri"),
            node_names: field(&list("nodes"), "name"),
            targets,
            stamp: v.get("asset").and_then(|a| a.get("extras")).and_then(|e| e.get("ease-gltf")).cloned(),
        }
    }

    fn same_as_value(text: &str) {
        let v: Value = serde_json::from_str(text).unwrap();
        assert_eq!(Outline::parse(text.as_bytes()).unwrap(), from_value(&v), "{text}");
    }

    #[test]
    fn reads_what_the_value_code_read() {
        same_as_value(
            r#"{"asset":{"version":"2.0","extras":{"ease-gltf":{"version":"1","input_sha256":"a","options_sha256":"b"}}},
                "buffers":[{"uri":"a%20b.bin","byteLength":4},{"byteLength":8}],
                "images":[{"uri":"data:image/png;base64,AA=="},{"uri":"t.png","name":"x"}],
                "nodes":[{"name":"Hips","children":[1]},{"mesh":0},{"name":"with \"escapes\" é"}],
                "animations":[{"channels":[{"sampler":0,"target":{"node":0,"path":"translation"}},
                                           {"sampler":1,"target":{"path":"pointer","extensions":{}}}],
                               "samplers":[]},
                              {"channels":[{"target":{"node":2,"path":"rotation"}}]}],
                "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
                "extensionsUsed":["X"]}"#,
        );
    }

    #[test]
    fn members_of_other_types_are_absent_and_a_repeated_key_keeps_its_last_value() {
        same_as_value(
            r#"{"buffers":{"uri":"x"},"images":[1,null,"s",[{"uri":"in-array"}],{"uri":5}],
                "nodes":[{"name":7},{"name":["n"]},{"name":"first","name":"last"}],
                "animations":[{"channels":[{"target":{"node":-1,"path":"translation"}},
                                           {"target":{"node":1.0,"path":"translation"}},
                                           {"target":{"node":18446744073709551615,"path":3}},
                                           {"target":[]}, 4, {"target":{"node":1,"node":2}}]},
                              {"channels":"none"}, 3],
                "asset":{"extras":[]},
                "asset":{"extras":{"ease-gltf":null}}}"#,
        );
        same_as_value(r#"[1,2,{"buffers":[{"uri":"x"}]}]"#);
        same_as_value(r#"{"asset":{"extras":{"ease-gltf":{"version":2e3}}},"nodes":[{"name":"a"}]}"#);
    }

    #[test]
    fn text_that_is_not_json_has_no_outline() {
        for bad in ["", "{", r#"{"nodes":[}"#, "{} x"] {
            assert!(Outline::parse(bad.as_bytes()).is_none(), "{bad}");
        }
    }
}
