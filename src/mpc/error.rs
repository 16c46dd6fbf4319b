//! [`MpcError`]: why the controller could not be built (its settings, or the solver's setup).

use skylane_model::show::num;

use crate::vehicle::ProfileError;

/// An `mpc` setting out of its range; the message starts with the key (`mpc.dt is 5; ...`).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum MpcConfigError {
    /// A number outside `lo..=hi` (or not finite).
    #[error("{key} is {}; allowed {lo}..={hi}", num(*.value))]
    OutOfRange {
        /// The key, e.g. `mpc.dt`.
        key: &'static str,
        /// The value.
        value: f64,
        /// The smallest allowed.
        lo: f64,
        /// The largest allowed.
        hi: f64,
    },
    /// `mpc.max_iter` outside 1..=1000.
    #[error("mpc.max_iter is {value}; allowed 1..=1000")]
    MaxIter {
        /// The value.
        value: u32,
    },
}

impl MpcConfigError {
    /// The key that is wrong (`mpc.dt`).
    pub fn key(&self) -> &'static str {
        match self {
            MpcConfigError::OutOfRange { key, .. } => key,
            MpcConfigError::MaxIter { .. } => "mpc.max_iter",
        }
    }
}

/// Why [`super::Mpc::new`] (or the Clarabel solver it builds) failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MpcError {
    /// The vehicle profile is out of range.
    #[error(transparent)]
    Profile(#[from] ProfileError),
    /// An `mpc` setting is out of range.
    #[error(transparent)]
    Config(#[from] MpcConfigError),
    /// The weights give a cost that is not strictly convex.
    #[error("mpc: the cost Hessian is not positive definite")]
    NotPositiveDefinite,
    /// Clarabel refused its settings (what it said).
    #[error("clarabel settings: {0}")]
    ClarabelSettings(String),
    /// Clarabel refused the problem's data (what it said).
    #[error("clarabel setup: {0}")]
    ClarabelSetup(String),
}
