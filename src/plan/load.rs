//! Loading an experiment: the file's TOML tree, the `--set` overrides set into it, its
//! sweeps expanded, and the typed settings read from the result.

use super::key_path::{KeyPath, typed_failure};
use super::schema::{ConfigError, ExperimentConfig, fnv1a};
use super::sweep::RowOrigin;
use std::path::{Path, PathBuf};

/// A parsed experiment file with where it came from.
#[derive(Clone, Debug)]
pub struct Experiment {
    pub file: PathBuf,
    pub name: String,
    /// The settings, sweeps expanded and `--set` overrides applied.
    pub config: ExperimentConfig,
    /// FNV-1a hash of the file's bytes, for provenance.
    pub hash: u64,
    /// The `--set` overrides applied, as given.
    pub overrides: Vec<String>,
    /// Where each row of `config.rows` comes from (the file's entry, a sweep's values).
    pub origins: Vec<RowOrigin>,
}

/// `KEY=VALUE` from the command line: a key of the file and a TOML value.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    pub key: KeyPath,
    pub value: toml::Value,
    /// As given, for `run.json`.
    pub text: String,
}

impl Override {
    /// Parses `KEY=VALUE`. The value is TOML (`0.1`, `[0.1, 0.1, 0.2]`, `"avoid"`); a bare
    /// word that is not TOML (`avoid`) is taken as a string.
    pub fn parse(text: &str) -> Result<Self, String> {
        let (key, value) = text.split_once('=').ok_or_else(|| {
            format!("`{text}`: expected KEY=VALUE, e.g. state.cell_size=[0.1, 0.1, 0.2]")
        })?;
        let key = KeyPath::parse(key.trim()).map_err(|e| format!("`{text}`: {e}"))?;
        let value = value.trim();
        let parsed = format!("value = {value}")
            .parse::<toml::Table>()
            .ok()
            .and_then(|mut t| t.remove("value"));
        let value = match parsed {
            Some(v) => v,
            None if !value.is_empty()
                && value
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') =>
            {
                toml::Value::String(value.to_string())
            }
            None => {
                return Err(format!(
                    "`{text}`: `{value}` is not a TOML value (a number, \"text\", [a list], ...)"
                ));
            }
        };
        Ok(Self {
            key,
            value,
            text: text.to_string(),
        })
    }
}

/// Reads a TOML tree into `T`; a wrong key or type is named by its path.
fn typed<T: serde::de::DeserializeOwned>(
    file: &Path,
    value: toml::Value,
) -> Result<T, ConfigError> {
    serde_path_to_error::deserialize(value).map_err(|e| match typed_failure(e) {
        (None, message) => ConfigError::Parse {
            file: file.to_path_buf(),
            message,
        },
        (Some(key), reason) => ConfigError::Invalid {
            file: file.to_path_buf(),
            key,
            reason,
        },
    })
}

/// Reads `[system]` alone when it is a system of equations, so that a wrong key or type
/// inside it is named (`system.f`, `system.parameters.a`): read as one case of the tagged
/// `[system]`, serde reports only `system`.
fn equations_shape(file: &Path, table: &toml::Table) -> Result<(), ConfigError> {
    let Some(toml::Value::Table(system)) = table.get("system") else {
        return Ok(());
    };
    match system.get("kind").and_then(toml::Value::as_str) {
        Some("ode") => {}
        Some(retired @ ("pendulum" | "vehicle")) => {
            let example = if retired == "pendulum" {
                "experiments/pendulum.toml"
            } else {
                "experiments/path_planning.toml"
            };
            return Err(ConfigError::Invalid {
                file: file.to_path_buf(),
                key: "system.kind".into(),
                reason: format!(
                    "the built-in {retired} is retired: write it as equations, with \
                     kind = \"ode\" ({example} has them)"
                ),
            });
        }
        _ => return Ok(()),
    }
    let mut fields = system.clone();
    fields.remove("kind");
    typed::<super::schema::OdeSystem>(file, toml::Value::Table(fields))
        .map(|_| ())
        .map_err(|e| match e {
            ConfigError::Invalid { file, key, reason } => ConfigError::Invalid {
                file,
                key: format!("system.{key}"),
                reason,
            },
            ConfigError::Parse { file, message } => ConfigError::Invalid {
                file,
                key: "system".into(),
                reason: message,
            },
            other => other,
        })
}

impl Experiment {
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        Self::load_with(file, &[])
    }

    /// Loads a file with `--set` overrides applied.
    pub fn load_with(file: &Path, overrides: &[Override]) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(file).map_err(|error| ConfigError::Read {
            file: file.to_path_buf(),
            error,
        })?;
        Self::parse_with(file, &text, overrides)
    }

    pub fn parse(file: &Path, text: &str) -> Result<Self, ConfigError> {
        Self::parse_with(file, text, &[])
    }

    /// Parses a file's text, sets each override (in order, at the file's keys: `rows[i]`
    /// is the file's i-th `[[rows]]` entry, before sweeps expand), expands the sweeps and
    /// reads the typed settings.
    pub fn parse_with(
        file: &Path,
        text: &str,
        overrides: &[Override],
    ) -> Result<Self, ConfigError> {
        let mut table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| ConfigError::Parse {
                    file: file.to_path_buf(),
                    message: e.to_string().trim_end().to_string(),
                })?;
        for o in overrides {
            o.key
                .set(&mut table, o.value.clone())
                .map_err(|reason| ConfigError::Override {
                    file: file.to_path_buf(),
                    key: o.key.to_string(),
                    reason,
                })?;
        }
        let origins = super::sweep::expand_rows(file, &mut table)?;
        equations_shape(file, &table)?;
        let config: ExperimentConfig = typed(file, toml::Value::Table(table))?;
        // Before anything else reads the system: equations parse, dimensions are in range.
        config
            .system
            .check()
            .map_err(|(key, reason)| ConfigError::Invalid {
                file: file.to_path_buf(),
                key,
                reason,
            })?;
        if let Some(entries) = config.system.given_entries() {
            entries.map_err(|(key, reason)| ConfigError::Invalid {
                file: file.to_path_buf(),
                key,
                reason,
            })?;
        }
        if config.system.given_bound().is_none()
            && let Some((key, _)) = std::iter::once((
                "system.growth_bound".to_string(),
                Some(config.system.growth_bound()),
            ))
            .chain(
                config
                    .rows
                    .iter()
                    .enumerate()
                    .map(|(k, r)| (format!("rows[{k}].growth_bound"), r.growth_bound)),
            )
            .find(|(_, scope)| *scope == Some(crate::abstraction::BoundScope::Given))
        {
            return Err(ConfigError::Invalid {
                file: file.to_path_buf(),
                key,
                reason:
                    "\"given\" needs a matrix: write [system] growth_bound = { matrix = [...] } \
                         (a system written as equations)"
                        .into(),
            });
        }
        let name = config.name.clone().unwrap_or_else(|| {
            file.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "experiment".into())
        });
        let hash = fnv1a(text.as_bytes());
        let origins = if origins.len() == config.rows.len() {
            origins
        } else {
            (0..config.rows.len())
                .map(|i| RowOrigin {
                    file_row: i,
                    ..RowOrigin::default()
                })
                .collect()
        };
        Ok(Self {
            file: file.to_path_buf(),
            name,
            config,
            hash,
            overrides: overrides.iter().map(|o| o.text.clone()).collect(),
            origins,
        })
    }

    /// The key of row `i`'s setting `k` as the file spells it: `rows[3].samples`, or for a
    /// row of a sweep the entry and the row's label, `rows[0] (N = 5, seed 1).samples`.
    pub fn row_key(&self, i: usize, k: &str) -> String {
        match self.origins.get(i) {
            Some(o) if o.swept => format!("rows[{}] ({}).{k}", o.file_row, self.row_label(i)),
            Some(o) => format!("rows[{}].{k}", o.file_row),
            None => format!("rows[{i}].{k}"),
        }
    }

    pub fn invalid(&self, key: impl Into<String>, reason: impl Into<String>) -> ConfigError {
        ConfigError::Invalid {
            file: self.file.clone(),
            key: key.into(),
            reason: reason.into(),
        }
    }

    /// State and input dimensions of the configured system.
    pub fn dimensions(&self) -> (usize, usize) {
        super::dispatch::dimensions(&self.config.system)
    }

    pub fn row_label(&self, index: usize) -> String {
        let row = &self.config.rows[index];
        row.label.clone().unwrap_or_else(|| {
            row.timesteps
                .iter()
                .map(|t| format!("{t}"))
                .collect::<Vec<_>>()
                .join(", ")
        })
    }
}
