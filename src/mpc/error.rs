//! [`MpcError`]: why the controller could not be built (its settings, or the solver's setup).

use crate::config::KeyError;
use crate::vehicle::ProfileError;

/// Why [`super::Mpc::new`] (or the Clarabel solver it builds) failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MpcError {
    /// The vehicle profile is out of range.
    #[error(transparent)]
    Profile(#[from] ProfileError),
    /// An `mpc` setting is out of range.
    #[error(transparent)]
    Config(#[from] KeyError),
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
