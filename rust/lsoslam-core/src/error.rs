//! Typed errors of the crate; the Python binding maps each variant to one exception class.

use thiserror::Error;

/// Everything that can go wrong in `lsoslam-core`.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// A configuration value is outside its documented domain.
    #[error("invalid parameter `{name}`: expected {expected}, got {got}")]
    InvalidParameter {
        /// The parameter's name as the user spells it.
        name: &'static str,
        /// What would have been accepted.
        expected: String,
        /// What was given.
        got: String,
    },
    /// Input data (a control, an observation set, a log) is malformed.
    #[error("invalid input `{name}`: {reason}")]
    InvalidInput {
        /// Which input.
        name: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// Every particle weight underflowed (or was NaN) at an update and the filter is set to
    /// raise rather than reset the weights; the update was undone.
    #[error(
        "every particle weight underflowed at update {update} (observations far outside what any particle predicts); \
         the update was undone. Set on_degenerate=\"reset\" to reset the weights to uniform and go on"
    )]
    DegenerateWeights {
        /// 1-based index of the weighted update.
        update: u64,
    },
    /// The simulated vehicle could not reach a waypoint within the step budget.
    #[error(
        "waypoint {index} at ({x:.3}, {y:.3}) was not reached within {steps} control steps; \
         the steering limits may not allow the turn (raise max_steer or max_steps_per_waypoint)"
    )]
    WaypointUnreachable {
        /// 0-based index of the waypoint in the waypoint array.
        index: usize,
        /// Waypoint x.
        x: f64,
        /// Waypoint y.
        y: f64,
        /// The budget that ran out.
        steps: usize,
    },
}

impl Error {
    /// True for [`Error::DegenerateWeights`].
    pub fn is_degenerate(&self) -> bool {
        matches!(self, Self::DegenerateWeights { .. })
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub(crate) fn param(
        name: &'static str,
        expected: impl Into<String>,
        got: impl ToString,
    ) -> Self {
        Self::InvalidParameter {
            name,
            expected: expected.into(),
            got: got.to_string(),
        }
    }

    pub(crate) fn input(name: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::InvalidInput {
            name: name.into(),
            reason: reason.into(),
        }
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::param(name, "a finite number > 0", value))
    }
}

/// Checks that every value is finite.
pub(crate) fn finite(name: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::input(
            name,
            format!("expected finite values, found {} at index {i}", values[i]),
        )),
    }
}
