//! Input validation shared by every estimator (the particle filters and EKF-SLAM): the
//! checks that keep a state finite, applied before any state changes.

use std::collections::HashSet;

use crate::error::{finite, Error, Num, Result};
use crate::log::Observation;
use crate::{Control, Measurement};

/// Largest accepted magnitude of a range (m), a control component and a time step (s):
/// beyond it squares overflow and a filter's state would turn into inf and NaN.
pub(crate) const MAX_MAGNITUDE: f64 = 1e6;

/// Largest accepted bearing magnitude (rad); bearings are wrapped on input.
pub(crate) const MAX_BEARING: f64 = 2.0 * std::f64::consts::TAU;

/// A finite control with components within [`MAX_MAGNITUDE`], and a finite time step in
/// `(0, MAX_MAGNITUDE]`.
pub(crate) fn validate_control(control: &Control, dt: f64) -> Result<()> {
    finite("control", control.as_slice())?;
    if control.iter().any(|c| c.abs() > MAX_MAGNITUDE) {
        return Err(Error::input(
            "control",
            format!(
                "expected components within +-{MAX_MAGNITUDE:e}, got [{}, {}]",
                Num(control[0]),
                Num(control[1])
            ),
        ));
    }
    if !(dt.is_finite() && dt > 0.0 && dt <= MAX_MAGNITUDE) {
        return Err(Error::input(
            "dt",
            format!(
                "expected a finite time step > 0 s and <= {MAX_MAGNITUDE:e} s, got {}",
                Num(dt)
            ),
        ));
    }
    Ok(())
}

/// A set of observations `(measurement, id)`: finite ranges in `(0, MAX_MAGNITUDE]`, finite
/// bearings within [`MAX_BEARING`], ids distinct within the set. Linear in the set's size
/// (a hash set of the ids seen), so a large update is not held up here.
pub(crate) fn validate_observations(name: &str, observations: &[(Measurement, u64)]) -> Result<()> {
    let mut seen = HashSet::with_capacity(observations.len());
    for (k, (z, id)) in observations.iter().enumerate() {
        if !(z[0].is_finite() && z[0] > 0.0 && z[0] <= MAX_MAGNITUDE) {
            return Err(Error::input(
                name,
                format!(
                    "row {k}: expected a finite range > 0 m and <= {MAX_MAGNITUDE:e} m, got {}",
                    Num(z[0])
                ),
            ));
        }
        if !(z[1].is_finite() && z[1].abs() <= MAX_BEARING) {
            return Err(Error::input(
                name,
                format!(
                    "row {k}: expected a finite bearing within [-4 pi, 4 pi] rad, got {}",
                    Num(z[1])
                ),
            ));
        }
        // The first repeat is reported at its own row, as a scan of the earlier rows would.
        if !seen.insert(*id) {
            return Err(Error::input(
                name,
                format!("row {k}: landmark id {id} appears twice in one update"),
            ));
        }
    }
    Ok(())
}

/// A whole log: one time step per control, each control valid, observations ordered by step,
/// none past the last step, and each step's set valid.
pub(crate) fn validate_run(
    controls: &[Control],
    dts: &[f64],
    observations: &[Observation],
) -> Result<()> {
    if controls.len() != dts.len() {
        return Err(Error::input(
            "dts",
            format!(
                "expected one time step per control ({}), got {}",
                controls.len(),
                dts.len()
            ),
        ));
    }
    for (k, (c, &dt)) in controls.iter().zip(dts).enumerate() {
        validate_control(c, dt).map_err(|e| match e {
            Error::InvalidInput { name, reason } => {
                Error::input(format!("{name} at step {k}"), reason)
            }
            other => other,
        })?;
    }
    let mut start = 0;
    while start < observations.len() {
        let step = observations[start].step;
        if step >= controls.len() {
            return Err(Error::input(
                "observations",
                format!(
                    "row {start}: step {step} is past the last control step {}",
                    controls.len().saturating_sub(1)
                ),
            ));
        }
        let mut end = start;
        while end < observations.len() && observations[end].step == step {
            end += 1;
        }
        check_lags(&observations[start..end], start, dts[step])?;
        if end < observations.len() && observations[end].step < step {
            return Err(Error::input(
                "observations",
                format!(
                    "row {end}: expected rows ordered by step, got step {} after {step}",
                    observations[end].step
                ),
            ));
        }
        // One update per detection time within the step: ids must be distinct in each.
        let mut group = start;
        while group < end {
            let lag = observations[group].lag;
            let mut group_end = group;
            while group_end < end && observations[group_end].lag == lag {
                group_end += 1;
            }
            let batch: Vec<(Measurement, u64)> = observations[group..group_end]
                .iter()
                .map(|o| (o.measurement, o.id))
                .collect();
            validate_observations("observations", &batch).map_err(|e| match e {
                Error::InvalidInput { reason, .. } => {
                    Error::input("observations", format!("at step {step}, {reason}"))
                }
                other => other,
            })?;
            group = group_end;
        }
        start = end;
    }
    Ok(())
}

/// The lags of one step's rows: finite, in `[0, dt)`, and non-increasing (the rows in time
/// order), so the run can predict to each detection in turn.
fn check_lags(rows: &[Observation], first_row: usize, dt: f64) -> Result<()> {
    let mut previous = f64::INFINITY;
    for (i, o) in rows.iter().enumerate() {
        if !(o.lag >= 0.0 && o.lag < dt && o.lag <= previous) {
            return Err(Error::input(
                "observations",
                format!(
                    "row {}: expected a lag (time to its step's end) in [0, {}) s and no \
                     larger than the previous row's, got {}",
                    first_row + i,
                    Num(dt),
                    Num(o.lag)
                ),
            ));
        }
        previous = o.lag;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(ids: &[u64]) -> Vec<(Measurement, u64)> {
        ids.iter()
            .map(|&id| (Measurement::new(1.0, 0.0), id))
            .collect()
    }

    #[test]
    fn a_repeated_id_is_reported_at_its_second_row() {
        let err = validate_observations("observations", &obs(&[4, 7, 9, 7, 4])).unwrap_err();
        assert_eq!(
            err.to_string(),
            "invalid input `observations`: row 3: landmark id 7 appears twice in one update"
        );
        assert!(validate_observations("observations", &obs(&[4, 7, 9])).is_ok());
    }

    #[test]
    fn a_large_set_is_checked_in_linear_time() {
        // 10^6 distinct ids, then a repeat of the first: a pairwise scan would take
        // ~5e11 comparisons here.
        let mut ids: Vec<u64> = (0..1_000_000).collect();
        ids.push(0);
        let start = std::time::Instant::now();
        let err = validate_observations("observations", &obs(&ids)).unwrap_err();
        assert!(err.to_string().contains("row 1000000: landmark id 0"));
        assert!(start.elapsed().as_secs_f64() < 5.0);
    }

    #[test]
    fn huge_values_are_printed_compactly() {
        let err = validate_control(&Control::new(1e300, 0.0), 0.1).unwrap_err();
        assert!(err.to_string().ends_with("got [1e300, 0]"), "{err}");
        let err = validate_control(&Control::new(1.0, 0.0), -1e300).unwrap_err();
        assert!(err.to_string().ends_with("got -1e300"), "{err}");
        let z = Measurement::new(1e300, 0.0);
        let err = validate_observations("observations", &[(z, 1)]).unwrap_err();
        assert!(err.to_string().ends_with("got 1e300"), "{err}");
    }

    fn lagged(step: usize, id: u64, lag: f64) -> Observation {
        Observation {
            lag,
            ..Observation::at_step_end(step, Measurement::new(1.0, 0.0), id)
        }
    }

    #[test]
    fn lags_are_in_the_step_and_in_time_order_and_ids_distinct_per_detection_time() {
        let controls = [Control::new(1.0, 0.0); 2];
        let dts = [0.1, 0.1];
        // The same landmark twice in one step, at two times: two updates, accepted.
        let ok = [lagged(0, 3, 0.05), lagged(0, 3, 0.0), lagged(1, 3, 0.0)];
        assert!(validate_run(&controls, &dts, &ok).is_ok());
        for (bad, row) in [
            (vec![lagged(0, 3, 0.1)], 0),
            (vec![lagged(0, 3, -0.01)], 0),
            (vec![lagged(0, 3, f64::NAN)], 0),
            (vec![lagged(0, 3, 0.0), lagged(0, 4, 0.05)], 1),
        ] {
            let message = validate_run(&controls, &dts, &bad)
                .map(|_| String::from("accepted"))
                .unwrap_or_else(|e| e.to_string());
            assert!(
                message.contains(&format!("row {row}: expected a lag")),
                "{message}"
            );
        }
        let twice = [lagged(0, 3, 0.05), lagged(0, 3, 0.05)];
        assert!(validate_run(&controls, &dts, &twice).is_err());
    }
}
