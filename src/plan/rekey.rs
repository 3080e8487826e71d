//! A stored run of an older config schema given its current id.
//!
//! A schema-1 config (no version field) is read as the current type: every
//! field schema 1 left out held its default, which is what the current type
//! reads for a missing field. It is accepted only if schema 1's rules give
//! back the id it was stored under, so that nothing was lost in the reading;
//! then its version is set to [`CONFIG_SCHEMA`] and its id recomputed.

use super::{RunConfig, CONFIG_SCHEMA};

/// A stored run's ids and config at the current schema.
#[derive(Debug, Clone, PartialEq)]
pub struct Rekeyed {
    /// The id it was stored under.
    pub old_id: String,
    /// Its id at the current schema.
    pub id: String,
    /// Its canonical JSON at the current schema.
    pub config_json: String,
    /// Its experts' dataset key under the old schema and under the current one.
    pub experts: (String, String),
}

/// Why a stored config keeps the id it has.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RekeyError {
    /// The JSON is not a run config of any schema this binary reads.
    #[error("its config is not a run config this binary reads: {0}")]
    Unreadable(String),
    /// Read back, the config does not give the id it was stored under.
    #[error("its config, read as schema {schema}, gives the id {got}, not the {stored} it is stored under")]
    Mismatch {
        /// The schema it was read as.
        schema: u32,
        /// The id it is stored under.
        stored: String,
        /// The id the config gives under that schema's rules.
        got: String,
    },
    /// A config of a schema newer than this binary's.
    #[error("its config has schema {0}, newer than this binary's {CONFIG_SCHEMA}")]
    Newer(u32),
}

/// The current id and config of the run stored as `stored_id` with
/// `config_json`; `None` when it is already current.
pub fn rekey(stored_id: &str, config_json: &str) -> Result<Option<Rekeyed>, RekeyError> {
    let mut config: RunConfig =
        serde_json::from_str(config_json).map_err(|e| RekeyError::Unreadable(e.to_string()))?;
    match config.schema {
        CONFIG_SCHEMA => return Ok(None),
        s if s > CONFIG_SCHEMA => return Err(RekeyError::Newer(s)),
        _ => {}
    }
    let got = config.schema1_id();
    if got != stored_id {
        return Err(RekeyError::Mismatch {
            schema: config.schema,
            stored: stored_id.to_string(),
            got,
        });
    }
    let old_experts = crate::ids::hash_json_schema1(&config.experts);
    config.schema = CONFIG_SCHEMA;
    Ok(Some(Rekeyed {
        old_id: stored_id.to_string(),
        id: config.id(),
        config_json: config.canonical_json(),
        experts: (format!("experts/{old_experts}"), config.experts.key()),
    }))
}
