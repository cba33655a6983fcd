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
    /// The caller's [`crate::cancel::Cancel`] asked a long call to stop. What state the
    /// object is left in is documented by each call (a filter is reset, a simulator and an
    /// optimiser hold no run state).
    #[error("{call} was interrupted")]
    Interrupted {
        /// The call that stopped, e.g. `"ParticleFilter::run"`.
        call: &'static str,
    },
}

impl Error {
    /// True for [`Error::DegenerateWeights`].
    pub fn is_degenerate(&self) -> bool {
        matches!(self, Self::DegenerateWeights { .. })
    }

    /// True for [`Error::Interrupted`].
    pub fn is_interrupted(&self) -> bool {
        matches!(self, Self::Interrupted { .. })
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub(crate) fn param(name: &'static str, expected: impl Into<String>, got: impl Shown) -> Self {
        Self::InvalidParameter {
            name,
            expected: expected.into(),
            got: got.shown(),
        }
    }

    pub(crate) fn input(name: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::InvalidInput {
            name: name.into(),
            reason: reason.into(),
        }
    }
}

/// A number as error messages print it: the shortest digits that read back to the same
/// value, in exponent form when its magnitude is at least 1e6 or below 1e-4 (so `1e300` is
/// not printed as 301 digits); `NaN`, `inf` and `-inf` as such.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        let a = v.abs();
        if v.is_finite() && a != 0.0 && !(1e-4..1e6).contains(&a) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}

/// How a rejected value appears in [`Error::InvalidParameter`]: numbers through [`Num`],
/// pairs of numbers as `[a, b]`, text as given.
pub(crate) trait Shown {
    /// The value as the message shows it.
    fn shown(&self) -> String;
}

impl Shown for f64 {
    fn shown(&self) -> String {
        Num(*self).to_string()
    }
}

impl Shown for [f64; 2] {
    fn shown(&self) -> String {
        format!("[{}, {}]", Num(self[0]), Num(self[1]))
    }
}

macro_rules! shown_by_display {
    ($($t:ty),*) => {
        $(impl Shown for $t {
            fn shown(&self) -> String {
                self.to_string()
            }
        })*
    };
}

shown_by_display!(i32, u32, u64, usize, String, &str);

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
            format!(
                "expected finite values, found {} at index {i}",
                Num(values[i])
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_compactly_at_any_magnitude() {
        let cases = [
            (1e300, "1e300"),
            (-1.5e-300, "-1.5e-300"),
            (1234567.0, "1.234567e6"),
            (0.5, "0.5"),
            (-3.0, "-3"),
            (0.0, "0"),
            (1e-4, "0.0001"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
        ];
        for (v, want) in cases {
            assert_eq!(Num(v).to_string(), want);
        }
    }

    #[test]
    fn parameters_show_their_value_compactly() {
        let e = positive("wheelbase", -1e300).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid parameter `wheelbase`: expected a finite number > 0, got -1e300"
        );
        let e = Error::param("observation_noise", "two numbers", [1e-300, 2.0]);
        assert!(e.to_string().ends_with("got [1e-300, 2]"), "{e}");
        assert!(finite("x", &[0.0, f64::NAN])
            .unwrap_err()
            .to_string()
            .ends_with("NaN at index 1"));
    }
}
