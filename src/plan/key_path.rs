//! Keys of an experiment file as paths (`state.cell_size`, `rows[2].samples`), and setting a
//! value at one in the file's TOML tree: what sweeps and `--set` both do before the file is
//! read into typed settings, so both pass the very checks the file's own values pass.

use std::fmt;

/// One step of a key path: a table key, optionally indexing into the array it names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Segment {
    pub key: String,
    pub index: Option<usize>,
}

/// A dotted key such as `spec.between_samples` or `rows[3].state.cell_size`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeyPath {
    pub segments: Vec<Segment>,
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.segments.iter().enumerate() {
            if i > 0 {
                f.write_str(".")?;
            }
            f.write_str(&s.key)?;
            if let Some(k) = s.index {
                write!(f, "[{k}]")?;
            }
        }
        Ok(())
    }
}

impl KeyPath {
    /// Parses `a.b[2].c`; keys are bare TOML keys (letters, digits, `_`, `-`).
    pub fn parse(text: &str) -> Result<Self, String> {
        if text.trim().is_empty() {
            return Err("the key is empty".into());
        }
        let mut segments = Vec::new();
        for part in text.split('.') {
            let (key, index) = match part.split_once('[') {
                Some((key, rest)) => {
                    let digits = rest
                        .strip_suffix(']')
                        .ok_or_else(|| format!("`{part}`: an index is written `key[2]`"))?;
                    let index = digits
                        .parse::<usize>()
                        .map_err(|_| format!("`{part}`: `{digits}` is not an index"))?;
                    (key, Some(index))
                }
                None => (part, None),
            };
            if key.is_empty()
                || !key
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                return Err(format!("`{part}` is not a key (letters, digits, `_`, `-`)"));
            }
            segments.push(Segment {
                key: key.to_string(),
                index,
            });
        }
        Ok(Self { segments })
    }

    /// The first segment's key: the row key an axis or override belongs to.
    pub fn head(&self) -> &str {
        &self.segments[0].key
    }

    /// Whether one path is the other or lies inside it (`state` and `state.cell_size`): two
    /// such paths set the same value.
    pub fn overlaps(&self, other: &KeyPath) -> bool {
        self.segments.iter().zip(&other.segments).all(|(a, b)| {
            a.key == b.key && (a.index.is_none() || b.index.is_none() || a.index == b.index)
        })
    }

    /// The path one key further down.
    pub fn child(&self, key: &str) -> KeyPath {
        let mut segments = self.segments.clone();
        segments.push(Segment {
            key: key.to_string(),
            index: None,
        });
        KeyPath { segments }
    }

    /// Sets `value` at this path, creating missing tables on the way. A table value is
    /// merged into a table already there (key by key), so `state = { lower = .. }` and
    /// `state.cell_size` can both be set; anything else replaces what was there.
    pub fn set(&self, table: &mut toml::Table, value: toml::Value) -> Result<(), String> {
        let mut here = table;
        let last = self.segments.len() - 1;
        for (i, s) in self.segments.iter().enumerate() {
            let slot: &mut toml::Value = match s.index {
                None if i == last => {
                    merge_into(here, &s.key, value);
                    return Ok(());
                }
                None => here
                    .entry(s.key.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new())),
                Some(k) => {
                    let mut prefix = self.prefix(i);
                    prefix.segments[i].index = None;
                    let Some(toml::Value::Array(array)) = here.get_mut(&s.key) else {
                        return Err(format!("`{prefix}` is not a list, so it has no `[{k}]`"));
                    };
                    let len = array.len();
                    let Some(slot) = array.get_mut(k) else {
                        return Err(format!(
                            "`{prefix}` has {len} entries, so `[{k}]` does not exist (the first is [0])"
                        ));
                    };
                    if i == last {
                        merge_value(slot, value);
                        return Ok(());
                    }
                    slot
                }
            };
            here = match slot {
                toml::Value::Table(t) => t,
                other => {
                    return Err(format!(
                        "`{}` is a {}, not a table, so it has no key `{}`",
                        self.prefix(i),
                        other.type_str(),
                        self.segments[i + 1].key
                    ));
                }
            };
        }
        unreachable!("the last segment returns")
    }

    /// The path up to and including segment `i`, for messages.
    fn prefix(&self, i: usize) -> KeyPath {
        KeyPath {
            segments: self.segments[..=i].to_vec(),
        }
    }
}

fn merge_into(table: &mut toml::Table, key: &str, value: toml::Value) {
    match table.get_mut(key) {
        Some(existing) => merge_value(existing, value),
        None => {
            table.insert(key.to_string(), value);
        }
    }
}

fn merge_value(existing: &mut toml::Value, value: toml::Value) {
    match (existing, value) {
        (toml::Value::Table(old), toml::Value::Table(new)) => {
            for (k, v) in new {
                merge_into(old, &k, v);
            }
        }
        (slot, value) => *slot = value,
    }
}

/// The paths of the values (not tables) that setting `value` at `path` writes: a table
/// value writes its leaves, anything else (lists included) is one leaf.
pub fn leaf_paths(path: &KeyPath, value: &toml::Value) -> Vec<KeyPath> {
    match value {
        toml::Value::Table(t) => t
            .iter()
            .flat_map(|(k, v)| leaf_paths(&path.child(k), v))
            .collect(),
        _ => vec![path.clone()],
    }
}

/// The leaf paths of a whole table.
pub fn table_leaves(table: &toml::Table) -> Vec<KeyPath> {
    table
        .iter()
        .flat_map(|(k, v)| {
            let path = KeyPath {
                segments: vec![Segment {
                    key: k.clone(),
                    index: None,
                }],
            };
            leaf_paths(&path, v)
        })
        .collect()
}

/// What a typed read of a TOML tree says went wrong: the path of the failing key (`None`
/// at the top) and the reason, without the TOML reader's own `in `key`` line (the path
/// says it already).
pub fn typed_failure(e: serde_path_to_error::Error<toml::de::Error>) -> (Option<String>, String) {
    let path = e.path().to_string();
    let message = e.into_inner().to_string();
    let reason = message
        .split_once("\nin `")
        .map_or(message.as_str(), |(head, _)| head)
        .trim_end()
        .to_string();
    ((path != ".").then_some(path), reason)
}

/// A TOML value as a label shows it: strings without quotes, numbers as written, lists in
/// brackets.
pub fn render_value(value: &toml::Value) -> String {
    match value {
        toml::Value::String(s) => s.clone(),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(x) => format!("{x}"),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::Datetime(d) => d.to_string(),
        toml::Value::Array(a) => format!(
            "[{}]",
            a.iter().map(render_value).collect::<Vec<_>>().join(", ")
        ),
        toml::Value::Table(t) => format!(
            "{{{}}}",
            t.iter()
                .map(|(k, v)| format!("{k} = {}", render_value(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        text.parse().unwrap()
    }

    #[test]
    fn paths_parse_and_print_back() {
        for text in ["state.cell_size", "rows[3].samples", "a-b.c_d[0].e"] {
            assert_eq!(KeyPath::parse(text).unwrap().to_string(), text);
        }
        for bad in ["", "a..b", "a[x]", "a[1", "a b"] {
            assert!(KeyPath::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn set_creates_merges_and_indexes() {
        let mut t = table("[state]\nlower = [0.0]\n[[rows]]\nsamples = 1\n[[rows]]\nsamples = 2\n");
        KeyPath::parse("state.cell_size")
            .unwrap()
            .set(&mut t, toml::Value::Float(0.1))
            .unwrap();
        KeyPath::parse("rows[1].samples")
            .unwrap()
            .set(&mut t, toml::Value::Integer(5))
            .unwrap();
        KeyPath::parse("spec.between_samples")
            .unwrap()
            .set(&mut t, toml::Value::String("avoid".into()))
            .unwrap();
        assert_eq!(
            t["state"]["lower"],
            toml::Value::Array(vec![toml::Value::Float(0.0)])
        );
        assert_eq!(t["state"]["cell_size"], toml::Value::Float(0.1));
        assert_eq!(t["rows"][0]["samples"], toml::Value::Integer(1));
        assert_eq!(t["rows"][1]["samples"], toml::Value::Integer(5));
        assert_eq!(t["spec"]["between_samples"].as_str(), Some("avoid"));
        let err = KeyPath::parse("rows[2].samples")
            .unwrap()
            .set(&mut t, toml::Value::Integer(1));
        assert!(err.unwrap_err().contains("has 2 entries"));
        let err = KeyPath::parse("state.lower.x")
            .unwrap()
            .set(&mut t, toml::Value::Integer(1));
        assert!(err.unwrap_err().contains("not a table"));
    }

    #[test]
    fn overlapping_paths_set_the_same_value() {
        let p = |s| KeyPath::parse(s).unwrap();
        assert!(p("state").overlaps(&p("state.cell_size")));
        assert!(p("state.cell_size").overlaps(&p("state.cell_size")));
        assert!(!p("state.lower").overlaps(&p("state.upper")));
        let t = table("samples = 3\n[state]\nlower = [1.0]\nupper = [2.0]\n");
        let leaves: Vec<String> = table_leaves(&t).iter().map(|p| p.to_string()).collect();
        assert_eq!(leaves, ["samples", "state.lower", "state.upper"]);
    }
}
