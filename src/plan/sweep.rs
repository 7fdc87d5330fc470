//! Sweeps: a row of an experiment file with a `sweep` list expands, in place, into the
//! Cartesian product of its axes' values, the first axis outermost (slowest) and the last
//! innermost. Each axis sets one row key (`samples`, `inputs`, `state.cell_size`, ...) or,
//! without `key`, a table of row keys at once. Expansion runs on the file's TOML tree, so an
//! expanded row passes exactly the checks of a row written out by hand.

use super::key_path::{KeyPath, leaf_paths, render_value, table_leaves, typed_failure};
use super::schema::{ConfigError, RowConfig};
use serde::Deserialize;
use std::path::Path;

/// Refused above this many rows from one sweep: a typo in an axis should not start a
/// week-long run.
pub const MAX_SWEEP_ROWS: usize = 10_000;

/// Where a row of the expanded experiment comes from.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RowOrigin {
    /// Index of the `[[rows]]` entry in the file.
    pub file_row: usize,
    /// Whether the entry is a sweep (then `setting` lists this row's axis values).
    pub swept: bool,
    /// `(axis name, value as the label shows it)` for every axis, in axis order.
    pub setting: Vec<(String, String)>,
}

/// One axis as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisConfig {
    /// The row key the axis sets; without it each value is a table of row keys.
    key: Option<String>,
    values: Vec<toml::Value>,
    /// The axis's name in labels (`{name}`) and in the results; defaults to the key.
    name: Option<String>,
    /// What labels show for each value; defaults to the value itself.
    labels: Option<Vec<String>>,
}

/// An axis, checked.
struct Axis {
    /// Where its values go; `None`: merged into the row at the top.
    path: Option<KeyPath>,
    name: String,
    values: Vec<toml::Value>,
    labels: Vec<String>,
}

fn invalid(file: &Path, key: impl Into<String>, reason: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        file: file.to_path_buf(),
        key: key.into(),
        reason: reason.into(),
    }
}

/// Expands every sweep of `table["rows"]` in place and returns the origin of each row of
/// the result. A file without sweeps is left as it is.
pub fn expand_rows(file: &Path, table: &mut toml::Table) -> Result<Vec<RowOrigin>, ConfigError> {
    let Some(toml::Value::Array(rows)) = table.get_mut("rows") else {
        return Ok(Vec::new()); // missing or ill-typed: the typed read says so
    };
    let mut expanded = Vec::with_capacity(rows.len());
    let mut origins = Vec::with_capacity(rows.len());
    for (i, row) in std::mem::take(rows).into_iter().enumerate() {
        let toml::Value::Table(mut row) = row else {
            expanded.push(row); // the typed read names the entry
            origins.push(RowOrigin {
                file_row: i,
                ..RowOrigin::default()
            });
            continue;
        };
        let Some(sweep) = row.remove("sweep") else {
            expanded.push(toml::Value::Table(row));
            origins.push(RowOrigin {
                file_row: i,
                ..RowOrigin::default()
            });
            continue;
        };
        let axes = axes(file, i, &row, sweep)?;
        for (values, setting) in product(&axes) {
            let mut out = row.clone();
            for (axis, value) in axes.iter().zip(values) {
                set_axis(&mut out, axis, value.clone());
            }
            let label = label(&row, &out, &setting);
            out.insert("label".into(), toml::Value::String(label));
            expanded.push(toml::Value::Table(out));
            origins.push(RowOrigin {
                file_row: i,
                swept: true,
                setting,
            });
        }
    }
    table.insert("rows".into(), toml::Value::Array(expanded));
    Ok(origins)
}

fn set_axis(row: &mut toml::Table, axis: &Axis, value: toml::Value) {
    match (&axis.path, value) {
        (Some(path), value) => path
            .set(row, value)
            .expect("axis paths are checked against the row before expansion"),
        (None, toml::Value::Table(t)) => {
            for (k, v) in t {
                KeyPath::parse(&k)
                    .expect("checked keys")
                    .set(row, v)
                    .expect("checked");
            }
        }
        (None, _) => unreachable!("keyless axes hold tables (checked)"),
    }
}

/// Reads and checks the axes of row `i`: each value must make a valid row, no axis may set
/// what the row sets itself or what another axis sets.
fn axes(
    file: &Path,
    i: usize,
    row: &toml::Table,
    sweep: toml::Value,
) -> Result<Vec<Axis>, ConfigError> {
    let key = format!("rows[{i}].sweep");
    let toml::Value::Array(list) = sweep else {
        return Err(invalid(
            file,
            key,
            "expected a list of axes, e.g. [{ key = \"samples\", values = [1, 10] }]",
        ));
    };
    if list.is_empty() {
        return Err(invalid(file, key, "a sweep needs at least one axis"));
    }
    let base_leaves = table_leaves(row);
    let mut axes: Vec<Axis> = Vec::with_capacity(list.len());
    let mut axis_leaves: Vec<(String, Vec<KeyPath>)> = Vec::new();
    for (j, raw) in list.into_iter().enumerate() {
        let akey = format!("{key}[{j}]");
        let axis = read_axis(file, &akey, raw)?;
        if axes.iter().any(|a| a.name == axis.name) {
            return Err(invalid(
                file,
                format!("{akey}.name"),
                format!("two axes are named `{}`", axis.name),
            ));
        }
        let mut leaves = Vec::new();
        for (value, label) in axis.values.iter().zip(&axis.labels) {
            let here = format!("{akey} (`{}` = {label})", axis.name);
            let written = written_leaves(file, &here, axis.path.as_ref(), value)?;
            if let Some(clash) = first_overlap(&written, &base_leaves) {
                return Err(invalid(
                    file,
                    here,
                    format!(
                        "rows[{i}] sets `{clash}` itself; the sweep would overwrite it: remove \
                         it from the row or from the sweep"
                    ),
                ));
            }
            for (other, theirs) in &axis_leaves {
                if let Some(clash) = first_overlap(&written, theirs) {
                    return Err(invalid(
                        file,
                        here,
                        format!("axis `{other}` also sets `{clash}`: one axis per setting"),
                    ));
                }
            }
            leaves.extend(written);
        }
        axis_leaves.push((axis.name.clone(), leaves));
        axes.push(axis);
    }
    probe(file, &key, row, &axes)?;
    let rows: usize = axes
        .iter()
        .map(|a| a.values.len())
        .try_fold(1usize, |n, k| n.checked_mul(k))
        .unwrap_or(usize::MAX);
    if rows > MAX_SWEEP_ROWS {
        return Err(invalid(
            file,
            key,
            format!("the sweep expands to {rows} rows, more than {MAX_SWEEP_ROWS}"),
        ));
    }
    check_placeholders(file, i, row, &axes)?;
    Ok(axes)
}

/// One axis as written, checked on its own: its key, name, values and labels.
fn read_axis(file: &Path, akey: &str, raw: toml::Value) -> Result<Axis, ConfigError> {
    let config: AxisConfig = serde_path_to_error::deserialize(raw).map_err(|e| {
        let (path, reason) = typed_failure(e);
        let at = path.map_or(akey.to_string(), |p| format!("{akey}.{p}"));
        invalid(file, at, reason)
    })?;
    let path = match &config.key {
        Some(k) => {
            Some(KeyPath::parse(k).map_err(|reason| invalid(file, format!("{akey}.key"), reason))?)
        }
        None => None,
    };
    let name = match (&config.name, &path) {
        (Some(n), _) => n.clone(),
        (None, Some(p)) => p.to_string(),
        (None, None) => {
            return Err(invalid(
                file,
                format!("{akey}.name"),
                "an axis without `key` sets a table of row keys per value: give it a `name`",
            ));
        }
    };
    if let Some(p) = &path
        && matches!(p.head(), "label" | "sweep" | "group")
    {
        return Err(invalid(
            file,
            format!("{akey}.key"),
            format!(
                "`{}` cannot be swept: it names the rows, it is not a setting",
                p.head()
            ),
        ));
    }
    if config.values.is_empty() {
        return Err(invalid(
            file,
            format!("{akey}.values"),
            "an axis needs at least one value",
        ));
    }
    let labels = match config.labels {
        Some(labels) if labels.len() != config.values.len() => {
            return Err(invalid(
                file,
                format!("{akey}.labels"),
                format!(
                    "{} labels for {} values: give one label per value",
                    labels.len(),
                    config.values.len()
                ),
            ));
        }
        Some(labels) => labels,
        None => config.values.iter().map(render_value).collect(),
    };
    if let Some(twice) = labels
        .iter()
        .enumerate()
        .find(|(k, l)| labels[..*k].contains(l))
    {
        return Err(invalid(
            file,
            format!("{akey}.values"),
            format!("`{}` is listed twice: the rows would be the same", twice.1),
        ));
    }
    Ok(Axis {
        path,
        name,
        values: config.values,
        labels,
    })
}

/// The leaf paths one value of an axis writes (`here` names the value in errors).
fn written_leaves(
    file: &Path,
    here: &str,
    path: Option<&KeyPath>,
    value: &toml::Value,
) -> Result<Vec<KeyPath>, ConfigError> {
    match (path, value) {
        (Some(p), v) => Ok(leaf_paths(p, v)),
        (None, toml::Value::Table(t)) => {
            let mut out = Vec::new();
            for (k, v) in t {
                let p = KeyPath::parse(k).map_err(|reason| invalid(file, here, reason))?;
                out.extend(leaf_paths(&p, v));
            }
            Ok(out)
        }
        (None, other) => Err(invalid(
            file,
            here,
            format!(
                "an axis without `key` takes tables of row keys, found a {}",
                other.type_str()
            ),
        )),
    }
}

fn first_overlap<'a>(written: &'a [KeyPath], others: &[KeyPath]) -> Option<&'a KeyPath> {
    written
        .iter()
        .find(|w| others.iter().any(|o| o.overlaps(w)))
}

/// Every value on the row, the other axes at their first value, read as a row: unknown
/// keys and wrong types are refused here, naming the axis and the value, before anything
/// runs.
fn probe(file: &Path, key: &str, row: &toml::Table, axes: &[Axis]) -> Result<(), ConfigError> {
    for (j, axis) in axes.iter().enumerate() {
        for (value, label) in axis.values.iter().zip(&axis.labels) {
            let mut alone = row.clone();
            alone.remove("label");
            for (k, other) in axes.iter().enumerate() {
                let v = if k == j { value } else { &other.values[0] };
                set_axis(&mut alone, other, v.clone());
            }
            serde_path_to_error::deserialize::<_, RowConfig>(toml::Value::Table(alone)).map_err(
                |e| {
                    let (at, inner) = typed_failure(e);
                    let reason = at.map_or(inner.clone(), |at| format!("`{at}`: {inner}"));
                    invalid(
                        file,
                        format!("{key}[{j}] (`{}` = {label})", axis.name),
                        reason,
                    )
                },
            )?;
        }
    }
    Ok(())
}

/// Every `{name}` of the row's label template is an axis.
fn check_placeholders(
    file: &Path,
    i: usize,
    row: &toml::Table,
    axes: &[Axis],
) -> Result<(), ConfigError> {
    let Some(toml::Value::String(template)) = row.get("label") else {
        return Ok(());
    };
    for name in placeholders(template) {
        if !axes.iter().any(|a| a.name == name) {
            let names: Vec<&str> = axes.iter().map(|a| a.name.as_str()).collect();
            return Err(invalid(
                file,
                format!("rows[{i}].label"),
                format!("`{{{name}}}` is not an axis of the sweep; the axes are {names:?}"),
            ));
        }
    }
    Ok(())
}

/// One combination of axis values and its setting `(name, label)` per axis.
type Combination<'a> = (Vec<&'a toml::Value>, Vec<(String, String)>);

/// Every combination of axis values, the first axis outermost.
fn product(axes: &[Axis]) -> Vec<Combination<'_>> {
    let mut out = vec![(Vec::new(), Vec::new())];
    for axis in axes {
        out = out
            .into_iter()
            .flat_map(|(values, setting)| {
                axis.values.iter().zip(&axis.labels).map(move |(v, l)| {
                    let mut values = values.clone();
                    values.push(v);
                    let mut setting: Vec<(String, String)> = setting.clone();
                    setting.push((axis.name.clone(), l.clone()));
                    (values, setting)
                })
            })
            .collect();
    }
    out
}

/// The `{name}` placeholders of a label template. Only a name that starts with a letter
/// and holds letters, digits, `_`, `.` counts, so `{0.2, 0.5, 0.8}` stays text.
fn placeholders(template: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = template;
    while let Some(open) = rest.find('{') {
        rest = &rest[open + 1..];
        let Some(close) = rest.find('}') else { break };
        let inside = &rest[..close];
        if is_name(inside) {
            out.push(inside.to_string());
            rest = &rest[close + 1..];
        }
    }
    out
}

fn is_name(s: &str) -> bool {
    s.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.')
}

/// An expanded row's label: the row's template with its placeholders filled; a label
/// without placeholders, or none, gets `, name = value` for every axis appended (to the
/// timesteps when there is no label, as a row without a label is named).
fn label(base: &toml::Table, expanded: &toml::Table, setting: &[(String, String)]) -> String {
    let template = match base.get("label") {
        Some(toml::Value::String(t)) => Some(t.clone()),
        _ => None,
    };
    if let Some(t) = &template
        && !placeholders(t).is_empty()
    {
        let mut out = t.clone();
        for (name, value) in setting {
            out = out.replace(&format!("{{{name}}}"), value);
        }
        return out;
    }
    let head = template.unwrap_or_else(|| match expanded.get("timesteps") {
        Some(toml::Value::Array(ts)) => ts.iter().map(render_value).collect::<Vec<_>>().join(", "),
        _ => "row".into(),
    });
    let tail: Vec<String> = setting.iter().map(|(n, v)| format!("{n} = {v}")).collect();
    format!("{head}, {}", tail.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_are_names_in_braces() {
        assert_eq!(
            placeholders("N = {samples}, seed {seed}"),
            ["samples", "seed"]
        );
        assert!(placeholders("{0.2, 0.5, 0.8} x 16").is_empty());
        assert_eq!(placeholders("{0.2, 0.5} x 16, {grid}"), ["grid"]);
    }
}
