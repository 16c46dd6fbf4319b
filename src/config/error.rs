//! Config errors: [`KeyError`] (a value that fails validation, by key path) and
//! [`ConfigError`] (a config file that cannot be read, parsed or validated, naming the file).

/// A value that fails validation: its key path and what is wrong with it.
///
/// `problem` is phrased to follow the key, so the error reads as one sentence:
/// `mpc.dt is 5; allowed 0.01..=0.5`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key} {problem}")]
pub struct KeyError {
    /// The key path, e.g. `mpc.dt`, `surveil.fleet[1]`, `mavlink.links[0]`.
    pub key: String,
    /// What is wrong and what is allowed, e.g. `is 5; allowed 0.01..=0.5`.
    pub problem: String,
}

impl KeyError {
    /// An error of `key`.
    pub fn new(key: impl Into<String>, problem: impl Into<String>) -> KeyError {
        KeyError {
            key: key.into(),
            problem: problem.into(),
        }
    }

    /// A section validator's message `KEY PROBLEM` (`mpc.dt is 5; allowed 0.01..=0.5`) split
    /// at its first space; `prefix` goes before the key (`planner.` for the planner's own
    /// `corner_spacing is ...`). The one place those messages become key paths.
    pub(crate) fn from_message(prefix: &str, message: &str) -> KeyError {
        let (key, problem) = message.split_once(' ').unwrap_or((message, "is invalid"));
        KeyError::new(format!("{prefix}{key}"), problem)
    }

    /// This error in the config file `path`.
    pub fn in_file(self, path: impl Into<String>) -> ConfigError {
        ConfigError::Invalid {
            path: path.into(),
            key: self.key,
            problem: self.problem,
        }
    }
}

/// A config problem, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// Unreadable.
    #[error("cannot read config file '{path}': {cause}")]
    Io {
        /// The file.
        path: String,
        /// Why: the OS error, not a regular file, or over [`super::MAX_CONFIG_BYTES`]; in
        /// the message, not a `source()`, so that a chain prints it once.
        cause: skylane_model::files::ReadError,
    },
    /// Not YAML or not the config's shape (serde_yaml names the key path, line and column).
    #[error("config file '{path}': {message}")]
    Syntax {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A value that fails validation.
    #[error("config file '{path}': {key} {problem}")]
    Invalid {
        /// The file.
        path: String,
        /// The key path.
        key: String,
        /// What is wrong and what is allowed (as in [`KeyError`]).
        problem: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_section_message_becomes_key_and_problem() {
        let e = KeyError::from_message("", "mpc.dt is 5; allowed 0.01..=0.5");
        assert_eq!(
            (e.key.as_str(), e.problem.as_str()),
            ("mpc.dt", "is 5; allowed 0.01..=0.5")
        );
        assert_eq!(e.to_string(), "mpc.dt is 5; allowed 0.01..=0.5");
        let e = KeyError::from_message("planner.", "network.mu is -1; it must be > 0");
        assert_eq!(e.key, "planner.network.mu");
        let f = e.in_file("c.yaml").to_string();
        assert_eq!(
            f,
            "config file 'c.yaml': planner.network.mu is -1; it must be > 0"
        );
    }
}
