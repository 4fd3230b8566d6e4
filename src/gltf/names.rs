//! Node and animation names of a document, and how a user's reference finds one.
//!
//! Users name nodes and animations by name or by index (`--nodes`, `--animation`, `--driver`,
//! a chart's `node`): every lookup goes through [`NameList`], so the rule is written once:
//!
//! - [`NameList::find`]: the first item with that name, else the item at that index;
//! - [`NameList::is`]: whether a reference means one given item (its name, or its index): the
//!   form for matching many items against a rule (timings), where every item of that name matches;
//! - [`NameList::reference`]: how to write item i back so that it reads unambiguously (its name
//!   when unique and not a number, else its index).

use super::Document;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// A reference to a node or animation as a chart stores it: a name or an index.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum NameOrIndex {
    Index(u64),
    Name(String),
}

impl NameOrIndex {
    /// As a user's reference: the name, or the index written out.
    pub fn into_key(self) -> String {
        match self {
            NameOrIndex::Name(s) => s,
            NameOrIndex::Index(i) => i.to_string(),
        }
    }
}

/// The `name` of every item of one root array (`None` where an item has none).
#[derive(Clone, Debug, Default)]
pub struct NameList(Vec<Option<String>>);

/// The names of a document's nodes and animations.
#[derive(Clone, Debug, Default)]
pub struct Names {
    pub nodes: NameList,
    pub animations: NameList,
}

impl Names {
    pub fn of(doc: &Document) -> Self {
        Names { nodes: NameList::of(doc, "nodes"), animations: NameList::of(doc, "animations") }
    }
}

impl NameList {
    /// The names of the root array `key` (`"nodes"`, `"animations"`).
    pub fn of(doc: &Document, key: &str) -> Self {
        NameList(doc.array(key).iter().map(|v| v.get("name").and_then(Value::as_str).map(String::from)).collect())
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The name of item `i`, if it has one.
    pub fn name(&self, i: usize) -> Option<&str> {
        self.0.get(i).and_then(|n| n.as_deref())
    }

    /// The item `key` refers to: the first with that name, else the one at that index.
    pub fn find(&self, key: &str) -> Option<usize> {
        self.0
            .iter()
            .position(|n| n.as_deref() == Some(key))
            .or_else(|| key.parse::<usize>().ok().filter(|&i| i < self.0.len()))
    }

    /// Whether `key` refers to item `index`: it is the item's name or its index.
    pub fn is(&self, key: &str, index: usize) -> bool {
        self.name(index) == Some(key) || key.parse::<usize>() == Ok(index)
    }

    /// The item a chart's reference names.
    pub fn find_ref(&self, r: &NameOrIndex) -> Option<usize> {
        match r {
            NameOrIndex::Index(i) => (*i < self.0.len() as u64).then_some(*i as usize),
            NameOrIndex::Name(n) => self.0.iter().position(|m| m.as_deref() == Some(n.as_str())),
        }
    }

    /// How to refer to item `i` unambiguously: its name when unique and not a number, else its index.
    pub fn reference(&self, i: usize) -> NameOrIndex {
        match &self.0[i] {
            Some(n) if self.0.iter().filter(|m| m.as_deref() == Some(n)).count() == 1 && n.parse::<u64>().is_err() => {
                NameOrIndex::Name(n.clone())
            }
            _ => NameOrIndex::Index(i as u64),
        }
    }

    /// The first 12 items for an error message: `'name'` or the index; `none` when empty.
    pub fn listing(&self) -> String {
        let v: Vec<String> = self
            .0
            .iter()
            .enumerate()
            .take(12)
            .map(|(i, n)| n.as_ref().map_or(i.to_string(), |n| format!("'{n}'")))
            .collect();
        if v.is_empty() {
            "none".into()
        } else {
            v.join(", ")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn list(names: &[Option<&str>]) -> NameList {
        NameList(names.iter().map(|n| n.map(String::from)).collect())
    }

    #[test]
    fn a_name_wins_over_an_index_and_the_first_of_a_name_is_found() {
        let l = list(&[Some("1"), Some("Head"), None, Some("Head")]);
        assert_eq!(l.find("1"), Some(0), "the node named '1', not node 1");
        assert_eq!(l.find("Head"), Some(1));
        assert_eq!(l.find("2"), Some(2));
        assert_eq!(l.find("4"), None);
        assert_eq!(l.find("Tail"), None);
        assert!(l.is("Head", 3) && l.is("Head", 1) && l.is("2", 2) && !l.is("Head", 2));
    }

    #[test]
    fn references_are_names_only_when_they_read_unambiguously() {
        let l = list(&[Some("1"), Some("Head"), None, Some("Head"), Some("Hips")]);
        assert_eq!(l.reference(0), NameOrIndex::Index(0), "a numeric name");
        assert_eq!(l.reference(1), NameOrIndex::Index(1), "a repeated name");
        assert_eq!(l.reference(2), NameOrIndex::Index(2));
        assert_eq!(l.reference(4), NameOrIndex::Name("Hips".into()));
        assert_eq!(l.find_ref(&NameOrIndex::Name("Hips".into())), Some(4));
        assert_eq!(l.find_ref(&NameOrIndex::Index(5)), None);
        assert_eq!(l.listing(), "'1', 'Head', 2, 'Head', 'Hips'");
        assert_eq!(list(&[]).listing(), "none");
    }
}
