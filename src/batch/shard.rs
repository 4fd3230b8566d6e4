//! `--shard I/N`: a deterministic 1/N of the files, chosen by path, so that separate processes
//! or machines (GNU parallel, a Slurm job array, a Kubernetes Indexed Job) split one library
//! without talking to each other. A file belongs to shard `h mod N`, where `h` is the first 8
//! bytes (big-endian) of the sha256 of its path below its input root (UTF-8, `/` separators):
//! the same file goes to the same shard on every machine, whatever else the library holds.

use sha2::{Digest, Sha256};
use std::fmt;
use std::str::FromStr;

/// Shard `index` of `count` (0-based: `0/4` .. `3/4`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("--shard {s}: expected I/N with 0 <= I < N (e.g. 0/4 .. 3/4)");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (u64, u64) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// The shard a path belongs to.
    pub fn of(rel: &str, count: u64) -> u64 {
        let d = Sha256::digest(rel.as_bytes());
        u64::from_be_bytes(d[..8].try_into().unwrap()) % count
    }

    /// Whether the file at `rel` (below its input root) belongs to this shard.
    pub fn contains(&self, rel: &str) -> bool {
        Shard::of(rel, self.count) == self.index
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_partitions() {
        assert_eq!("1/4".parse::<Shard>().unwrap(), Shard { index: 1, count: 4 });
        for bad in ["4/4", "1", "a/2", "0/0", "-1/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        let paths: Vec<String> = (0..1000).map(|i| format!("lib/{}/f{i}.glb", i % 7)).collect();
        for n in 1..=5u64 {
            let mut counts = vec![0; n as usize];
            for p in &paths {
                let owners: Vec<u64> = (0..n).filter(|&i| Shard { index: i, count: n }.contains(p)).collect();
                assert_eq!(owners.len(), 1, "exactly one shard owns {p}");
                counts[owners[0] as usize] += 1;
            }
            let expect = 1000 / n as i64;
            assert!(counts.iter().all(|&c| (c as i64 - expect).abs() < expect / 4 + 10), "balanced: {counts:?}");
        }
        // stable across versions and machines: fixed values (the sha256 of the path, as documented;
        // python3 -c "import hashlib; print(int.from_bytes(hashlib.sha256(b'props/box.gltf').digest()[:8], 'big') % 1000)")
        assert_eq!(Shard::of("characters/hero.glb", 1000), 822);
        assert_eq!(Shard::of("props/box.gltf", 1000), 955);
    }
}
