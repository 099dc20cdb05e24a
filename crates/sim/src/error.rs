//! The closed-loop simulator's error type.

use follower_core::ConfigIssue;

/// A problem with a scenario or the simulated robot's settings.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A value is out of range or inconsistent; the issue's key is the dotted path of the
    /// offending value, e.g. `marker.legs[2].speed_m_s`.
    #[error(transparent)]
    Invalid(#[from] ConfigIssue),
    /// The scenario file is not valid TOML or does not have the scenario's shape.
    #[error("scenario file: {source}")]
    Parse {
        /// The TOML parser's error (it names the line and the key).
        #[from]
        source: toml::de::Error,
    },
    /// No built-in scenario has this name.
    #[error("no built-in scenario {name:?} (built in: {known})")]
    UnknownScenario {
        /// The name asked for.
        name: String,
        /// The built-in names, comma-separated.
        known: String,
    },
}

impl SimError {
    /// An [`SimError::Invalid`] about `key`.
    pub fn new(key: impl Into<String>, problem: impl Into<String>) -> Self {
        SimError::Invalid(ConfigIssue::new(key, problem))
    }
}
