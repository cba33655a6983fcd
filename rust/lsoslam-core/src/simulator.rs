//! The paper's simulator (Section 5), which is Tim Bailey's FastSLAM simulation: a bicycle
//! vehicle (eq. 14) steers toward each waypoint in turn with limited steer angle and steer
//! rate, and a range-bearing sensor (eq. 15) sees landmarks in a forward half disc.
//!
//! The true vehicle drives with the noise-free controls; the filter receives one noisy copy
//! of each control, and noisy measurements. Control noise and sensor noise come from two
//! separate streams of the simulator's seed, and a filter's seed drives unrelated streams.

use rand::RngExt;
use rand_distr::StandardNormal;

use crate::error::{positive, Error, Result};
use crate::log::{Log, Observation};
use crate::math::angle::wrap_angle;
use crate::models::{
    noise_period, Bicycle, MotionModel, Noise2, ObservationModel, RangeBearing, DEFAULT_NOISE_DT,
};
use crate::rng::{stream, Domain};
use crate::scenario::Scenario;
use crate::{Control, Measurement};

/// The most control steps a simulated [`Log`] may hold (about 0.7 GB of steps, 72 bytes
/// each; the webmap's loop is 8,779 steps at the default `dt`, so this is over a thousand
/// loops). A run that would need more fails with [`Error::InvalidInput`] naming `loops` and
/// `max_steps_per_waypoint`: before simulating when even the straight-line distance through
/// the waypoints needs more, otherwise as soon as the log reaches the limit.
pub const MAX_STEPS: usize = 10_000_000;

/// The most observations a simulated [`Log`] may hold (32 bytes each, about 0.8 GB).
pub const MAX_OBSERVATIONS: usize = 25_000_000;

/// When observations are made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObservationTiming {
    /// Bailey's accumulator: add `dt` to a running sum each step and observe when the sum
    /// reaches `observe_every * dt`, then reset it. In floating point eight additions of
    /// 0.025 give 0.19999999999999998 < 0.2, so with the defaults this observes every
    /// **9** steps, as the code behind the paper's numbers did.
    Accumulated,
    /// Exactly every `observe_every` steps.
    Exact,
}

impl std::str::FromStr for ObservationTiming {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "accumulated" => Ok(Self::Accumulated),
            "exact" => Ok(Self::Exact),
            other => Err(Error::param(
                "observation_timing",
                "\"accumulated\" or \"exact\"",
                format!("{other:?}"),
            )),
        }
    }
}

/// The simulator's parameters, SI units throughout. Build with [`SimConfig::paper`],
/// [`SimConfig::bailey`] or [`SimConfig::preset`] and adjust with the validated `with_*`
/// setters.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Vehicle speed (m/s). Default 3.
    pub speed: f64,
    /// Largest steer angle magnitude (rad). Default 30 deg (Bailey's; Table 1's 10 deg cannot
    /// drive the webmap).
    pub max_steer: f64,
    /// Largest steer rate (rad/s). Default 20 deg/s.
    pub max_steer_rate: f64,
    /// Wheelbase (m). Default 4.
    pub wheelbase: f64,
    /// Control period (s). Default 0.025.
    pub dt: f64,
    /// Control noise `[speed, steer]` std. dev. of a control held for `noise_dt` (white
    /// noise: a control held for `dt` has `sigma * sqrt(noise_dt / dt)`). Paper: 0.3 m/s,
    /// 1.5 deg; Bailey: 0.3 m/s, 3 deg.
    pub motion_noise: Noise2,
    /// The period `motion_noise` refers to (s). Default 0.025, the presets' control period.
    pub noise_dt: f64,
    /// Sensor noise `[range, bearing]` std. dev. Default 0.1 m, 1 deg.
    pub observation_noise: Noise2,
    /// Sensor range (m). Default 30.
    pub max_range: f64,
    /// Observation period in control steps. Default 8 (see [`ObservationTiming`]).
    pub observe_every: usize,
    /// How the observation period is counted. Default [`ObservationTiming::Accumulated`].
    pub observation_timing: ObservationTiming,
    /// Distance at which a waypoint counts as reached (m). Default 1.
    pub waypoint_tolerance: f64,
    /// Passes through the waypoint list. Paper preset 1, Bailey preset 2.
    pub loops: usize,
    /// Steps allowed between reaching two waypoints before the run fails. Default 20,000
    /// (500 s at the default dt; the webmap's longest leg takes about 800 steps).
    pub max_steps_per_waypoint: usize,
    /// Probability that a visible landmark is detected at an observation instant, in
    /// `(0, 1]`. Default 1.
    pub detection_probability: f64,
    /// Expected number of spurious detections (clutter) per observation instant, Poisson,
    /// uniform over the visible half disc, >= 0. Default 0. Clutter carries ids from
    /// `landmarks.len()` upward, one per detection, so it never matches a landmark.
    pub clutter_rate: f64,
}

macro_rules! setter {
    ($(#[$doc:meta])* $name:ident, $field:ident, $check:expr) => {
        $(#[$doc])*
        pub fn $name(mut self, value: f64) -> Result<Self> {
            self.$field = $check(stringify!($field), value)?;
            Ok(self)
        }
    };
}

impl SimConfig {
    /// The paper's Table 1 noise with Bailey's steering limits and one loop.
    pub fn paper() -> Self {
        Self {
            speed: 3.0,
            max_steer: 30f64.to_radians(),
            max_steer_rate: 20f64.to_radians(),
            wheelbase: 4.0,
            dt: 0.025,
            motion_noise: Noise2::from_sigma(0.3, 1.5f64.to_radians()),
            noise_dt: DEFAULT_NOISE_DT,
            observation_noise: Noise2::from_sigma(0.1, 1f64.to_radians()),
            max_range: 30.0,
            observe_every: 8,
            observation_timing: ObservationTiming::Accumulated,
            waypoint_tolerance: 1.0,
            loops: 1,
            max_steps_per_waypoint: 20_000,
            detection_probability: 1.0,
            clutter_rate: 0.0,
        }
    }

    /// Bailey's `configfile.m`: steer noise 3 deg and two loops.
    pub fn bailey() -> Self {
        Self {
            motion_noise: Noise2::from_sigma(0.3, 3f64.to_radians()),
            loops: 2,
            ..Self::paper()
        }
    }

    /// A preset by name: `"paper"` or `"bailey"`.
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "paper" => Ok(Self::paper()),
            "bailey" => Ok(Self::bailey()),
            other => Err(Error::param(
                "preset",
                "\"paper\" or \"bailey\"",
                format!("{other:?}"),
            )),
        }
    }

    setter!(/// Sets the speed (m/s, > 0).
        with_speed, speed, positive);
    setter!(/// Sets the largest steer angle (rad, > 0).
        with_max_steer, max_steer, positive);
    setter!(/// Sets the largest steer rate (rad/s, > 0).
        with_max_steer_rate, max_steer_rate, positive);
    setter!(/// Sets the wheelbase (m, > 0).
        with_wheelbase, wheelbase, positive);
    setter!(/// Sets the control period (s, > 0).
        with_dt, dt, positive);
    setter!(/// Sets the sensor range (m, > 0).
        with_max_range, max_range, positive);
    setter!(/// Sets the waypoint tolerance (m, > 0).
        with_waypoint_tolerance, waypoint_tolerance, positive);

    /// Sets the control noise std. devs `[speed (m/s), steer (rad)]`, each >= 0.
    pub fn with_motion_noise(mut self, speed: f64, steer: f64) -> Result<Self> {
        self.motion_noise = Noise2::new("motion_noise", speed, steer)?;
        Ok(self)
    }

    /// Sets the period (s) the control noise refers to.
    pub fn with_noise_dt(mut self, period: f64) -> Result<Self> {
        self.noise_dt = noise_period(period)?;
        Ok(self)
    }

    /// Sets the sensor noise std. devs `[range (m), bearing (rad)]`, each >= 0.
    pub fn with_observation_noise(mut self, range: f64, bearing: f64) -> Result<Self> {
        self.observation_noise = Noise2::new("observation_noise", range, bearing)?;
        Ok(self)
    }

    /// Sets the observation period in control steps (>= 1).
    pub fn with_observe_every(mut self, steps: usize) -> Result<Self> {
        self.observe_every = at_least_one("observe_every", steps)?;
        Ok(self)
    }

    /// Sets the observation timing.
    pub fn with_observation_timing(mut self, timing: ObservationTiming) -> Self {
        self.observation_timing = timing;
        self
    }

    /// Sets the number of loops, in `[1, MAX_STEPS]` (every loop takes at least one step).
    pub fn with_loops(mut self, loops: usize) -> Result<Self> {
        self.loops = at_most_max_steps("loops", loops)?;
        Ok(self)
    }

    /// Sets the step budget per waypoint, in `[1, MAX_STEPS]` (a larger budget could never be
    /// used: the log holds at most [`MAX_STEPS`] steps).
    pub fn with_max_steps_per_waypoint(mut self, steps: usize) -> Result<Self> {
        self.max_steps_per_waypoint = at_most_max_steps("max_steps_per_waypoint", steps)?;
        Ok(self)
    }

    /// Sets the detection probability, in `(0, 1]`.
    pub fn with_detection_probability(mut self, p: f64) -> Result<Self> {
        if !(p > 0.0 && p <= 1.0) {
            return Err(Error::param(
                "detection_probability",
                "a probability in (0, 1]",
                p,
            ));
        }
        self.detection_probability = p;
        Ok(self)
    }

    /// Sets the clutter rate (spurious detections per observation instant, finite, >= 0).
    pub fn with_clutter_rate(mut self, rate: f64) -> Result<Self> {
        if !(rate.is_finite() && rate >= 0.0) {
            return Err(Error::param("clutter_rate", "a finite rate >= 0", rate));
        }
        self.clutter_rate = rate;
        Ok(self)
    }

    /// Checks every field (for configurations built by struct literal).
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("speed", self.speed),
            ("max_steer", self.max_steer),
            ("max_steer_rate", self.max_steer_rate),
            ("wheelbase", self.wheelbase),
            ("dt", self.dt),
            ("max_range", self.max_range),
            ("waypoint_tolerance", self.waypoint_tolerance),
        ] {
            positive(name, v)?;
        }
        at_least_one("observe_every", self.observe_every)?;
        at_most_max_steps("loops", self.loops)?;
        at_most_max_steps("max_steps_per_waypoint", self.max_steps_per_waypoint)?;
        let m = self.motion_noise.sigma();
        let o = self.observation_noise.sigma();
        Noise2::new("motion_noise", m[0], m[1])?;
        Noise2::new("observation_noise", o[0], o[1])?;
        noise_period(self.noise_dt)?;
        self.clone()
            .with_detection_probability(self.detection_probability)?
            .with_clutter_rate(self.clutter_rate)?;
        Ok(())
    }
}

fn at_least_one(name: &'static str, n: usize) -> Result<usize> {
    if n >= 1 {
        Ok(n)
    } else {
        Err(Error::param(name, "an integer >= 1", n))
    }
}

fn at_most_max_steps(name: &'static str, n: usize) -> Result<usize> {
    if (1..=MAX_STEPS).contains(&n) {
        Ok(n)
    } else {
        Err(Error::param(
            name,
            format!("an integer in [1, {MAX_STEPS}]"),
            n,
        ))
    }
}

/// The error of a run whose log would pass [`MAX_STEPS`] or [`MAX_OBSERVATIONS`].
fn too_long(what: String, max_steps: usize, max_observations: usize) -> Error {
    Error::input(
        "loops",
        format!(
            "{what}; the simulated log holds at most {max_steps} steps and {max_observations} \
             observations: lower loops or max_steps_per_waypoint, or raise dt"
        ),
    )
}

/// A lower bound on the steps of a run: the vehicle moves `speed dt` per step and must come
/// within the tolerance of every waypoint of every loop in turn, advancing at most one
/// waypoint per step. In floating point, so that no product overflows.
fn fewest_steps(cfg: &SimConfig, scenario: &Scenario) -> f64 {
    let waypoints = scenario.waypoints();
    let slack = 2.0 * cfg.waypoint_tolerance;
    let leg = |a: crate::Point, b: crate::Point| ((b - a).norm() - slack).max(0.0);
    let first = (waypoints[0] - scenario.start_pose().xy()).norm() - cfg.waypoint_tolerance;
    let through: f64 = waypoints.windows(2).map(|w| leg(w[0], w[1])).sum();
    let back = leg(waypoints[waypoints.len() - 1], waypoints[0]);
    let loops = cfg.loops as f64;
    let distance = first.max(0.0) + loops * through + (loops - 1.0) * back;
    let by_distance = (distance / (cfg.speed * cfg.dt)).floor();
    let by_waypoints = loops * waypoints.len() as f64 - 1.0;
    by_distance.max(by_waypoints)
}

/// A Poisson draw by inversion (rates here are a few per instant).
fn poisson(rate: f64, rng: &mut impl rand::Rng) -> usize {
    let (limit, mut product, mut count) = ((-rate).exp(), rng.random::<f64>(), 0);
    while product > limit {
        product *= rng.random::<f64>();
        count += 1;
    }
    count
}

/// Drives a [`Scenario`] with a [`SimConfig`] and records a [`Log`].
#[derive(Debug, Clone)]
pub struct Simulator {
    config: SimConfig,
    scenario: Scenario,
    seed: u64,
}

impl Simulator {
    /// A simulator; the configuration is validated.
    pub fn new(config: SimConfig, scenario: Scenario, seed: u64) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            scenario,
            seed,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Runs the scenario to the last waypoint of the last loop.
    ///
    /// Fails with [`Error::WaypointUnreachable`] when a waypoint is not reached within
    /// `max_steps_per_waypoint` steps.
    pub fn run(&self) -> Result<Log> {
        self.run_within(MAX_STEPS, MAX_OBSERVATIONS)
    }

    /// [`Simulator::run`] with a log of at most `max_steps` steps and about
    /// `max_observations` observations (checked after every observation instant).
    fn run_within(&self, max_steps: usize, max_observations: usize) -> Result<Log> {
        let cfg = &self.config;
        let too_long = |what: String| too_long(what, max_steps, max_observations);
        let fewest = fewest_steps(cfg, &self.scenario);
        if fewest > max_steps as f64 {
            return Err(too_long(format!(
                "loops = {} through {} waypoints need at least {fewest:.0} steps of {} m",
                cfg.loops,
                self.scenario.waypoints().len(),
                cfg.speed * cfg.dt
            )));
        }
        let vehicle = Bicycle::new(cfg.wheelbase)?;
        let sensor = RangeBearing;
        let waypoints = self.scenario.waypoints();
        let landmarks = self.scenario.landmarks();
        let mut control_rng = stream(self.seed, Domain::ControlNoise);
        let mut sensor_rng = stream(self.seed, Domain::SensorNoise);
        // Missed detections and clutter draw from their own stream, so a run without them is
        // the same run as before they existed.
        let mut detection_rng = stream(self.seed, Domain::Detection);
        let mut next_clutter_id = landmarks.len() as u64;
        let control_sigma = cfg.motion_noise.sigma_over(cfg.dt, cfg.noise_dt);
        let sensor_sigma = cfg.observation_noise.sigma();
        let tolerance2 = cfg.waypoint_tolerance * cfg.waypoint_tolerance;
        let max_steer_step = cfg.max_steer_rate * cfg.dt;
        let observe_threshold = cfg.observe_every as f64 * cfg.dt;
        let range2 = cfg.max_range * cfg.max_range;

        let mut log = Log {
            dts: Vec::new(),
            times: Vec::new(),
            controls: Vec::new(),
            true_controls: Vec::new(),
            true_poses: Vec::new(),
            observations: Vec::new(),
            landmarks: landmarks.to_vec(),
            waypoints: waypoints.to_vec(),
            start_pose: self.scenario.start_pose(),
            wheelbase: cfg.wheelbase,
            motion_noise: cfg.motion_noise,
            noise_dt: cfg.noise_dt,
            observation_noise: cfg.observation_noise,
            max_range: cfg.max_range,
        };
        let mut pose = self.scenario.start_pose();
        let mut steer = 0.0;
        let mut target = 0usize;
        let mut loops_left = cfg.loops;
        let mut dt_sum = 0.0;
        let mut steps_on_leg = 0usize;
        let mut step = 0usize;
        loop {
            if step == max_steps {
                return Err(too_long(format!(
                    "the run reached {max_steps} steps at waypoint {target} with {loops_left} \
                     loop(s) left (max_steps_per_waypoint = {})",
                    cfg.max_steps_per_waypoint
                )));
            }
            // Steering (Bailey's compute_steering): advance the waypoint when within
            // tolerance, then turn toward it by at most the rate limit, clamped to max steer.
            let mut finished = false;
            let d = waypoints[target] - pose.xy();
            if d.norm_squared() < tolerance2 {
                target += 1;
                steps_on_leg = 0;
                finished = target == waypoints.len();
            }
            if !finished {
                let d = waypoints[target] - pose.xy();
                let turn = wrap_angle(d.y.atan2(d.x) - pose[2] - steer)
                    .clamp(-max_steer_step, max_steer_step);
                steer = (steer + turn).clamp(-cfg.max_steer, cfg.max_steer);
            } else if loops_left > 1 {
                loops_left -= 1;
                target = 0;
                finished = false;
            }

            let true_control = Control::new(cfg.speed, steer);
            pose = vehicle.predict(&pose, &true_control, cfg.dt);
            let noise_v: f64 = control_rng.sample(StandardNormal);
            let noise_g: f64 = control_rng.sample(StandardNormal);
            let control = Control::new(
                cfg.speed + control_sigma[0] * noise_v,
                steer + control_sigma[1] * noise_g,
            );

            log.dts.push(cfg.dt);
            log.times.push((step + 1) as f64 * cfg.dt);
            log.controls.push(control);
            log.true_controls.push(true_control);
            log.true_poses.push(pose);

            let observe = match cfg.observation_timing {
                ObservationTiming::Accumulated => {
                    dt_sum += cfg.dt;
                    dt_sum >= observe_threshold
                }
                ObservationTiming::Exact => (step + 1) % cfg.observe_every == 0,
            };
            if observe {
                dt_sum = 0.0;
                let (sin_h, cos_h) = pose[2].sin_cos();
                for (id, lm) in landmarks.iter().enumerate() {
                    let rel = lm - pose.xy();
                    // Bailey's visibility: within range, in front of the vehicle.
                    let visible = rel.x.abs() < cfg.max_range
                        && rel.y.abs() < cfg.max_range
                        && rel.x * cos_h + rel.y * sin_h > 0.0
                        && rel.norm_squared() < range2;
                    let detected = cfg.detection_probability >= 1.0
                        || detection_rng.random::<f64>() < cfg.detection_probability;
                    if visible && detected {
                        let z = sensor.predict(&pose, lm);
                        // A range sensor never reports a range <= 0: the range noise is a
                        // Gaussian truncated to positive ranges (redrawn; with the presets'
                        // 0.1 m noise no redraw happens in practice).
                        let mut range =
                            z[0] + sensor_sigma[0] * sensor_rng.sample::<f64, _>(StandardNormal);
                        while range <= 0.0 {
                            range = z[0]
                                + sensor_sigma[0] * sensor_rng.sample::<f64, _>(StandardNormal);
                        }
                        let noise_b: f64 = sensor_rng.sample(StandardNormal);
                        log.observations.push(Observation::at_step_end(
                            step,
                            Measurement::new(range, wrap_angle(z[1] + sensor_sigma[1] * noise_b)),
                            id as u64,
                        ));
                    }
                }
                if cfg.clutter_rate > 0.0 {
                    for _ in 0..poisson(cfg.clutter_rate, &mut detection_rng) {
                        // Uniform over the forward half disc of the sensor.
                        let range = cfg.max_range * detection_rng.random::<f64>().sqrt();
                        let bearing = (detection_rng.random::<f64>() - 0.5) * std::f64::consts::PI;
                        log.observations.push(Observation::at_step_end(
                            step,
                            Measurement::new(range.max(f64::MIN_POSITIVE), bearing),
                            next_clutter_id,
                        ));
                        next_clutter_id += 1;
                    }
                }
            }

            if log.observations.len() > max_observations {
                return Err(too_long(format!(
                    "the run reached {} observations at step {step}",
                    log.observations.len()
                )));
            }
            step += 1;
            if finished {
                return Ok(log);
            }
            steps_on_leg += 1;
            if steps_on_leg > cfg.max_steps_per_waypoint {
                let wp = waypoints[target];
                return Err(Error::WaypointUnreachable {
                    index: target,
                    x: wp.x,
                    y: wp.y,
                    steps: cfg.max_steps_per_waypoint,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(config: SimConfig) -> Result<Log> {
        Simulator::new(config, Scenario::webmap(), 1)?.run()
    }

    #[test]
    fn one_loop_matches_bailey_counts() -> crate::Result<()> {
        let log = run(SimConfig::paper())?;
        assert_eq!(log.len(), 8779);
        // Observation instants every 9 steps (Bailey's accumulator), 975 in one loop.
        assert!(log.observations.iter().all(|o| (o.step + 1) % 9 == 0));
        assert_eq!(log.len() / 9, 975);
        // 729 instants see an already mapped landmark, 1,009 such detections, 30 landmarks.
        let mut seen = std::collections::BTreeSet::new();
        let mut instants = std::collections::BTreeSet::new();
        let mut remapped = 0;
        let mut k = 0;
        while k < log.observations.len() {
            let step = log.observations[k].step;
            let batch: Vec<u64> = log.observations[k..]
                .iter()
                .take_while(|o| o.step == step)
                .map(|o| o.id)
                .collect();
            k += batch.len();
            let known = batch.iter().filter(|id| seen.contains(*id)).count();
            if known > 0 {
                instants.insert(step);
                remapped += known;
            }
            seen.extend(batch);
        }
        assert_eq!(instants.len(), 729);
        assert_eq!(remapped, 1009);
        assert_eq!(seen.len(), 30);
        Ok(())
    }

    #[test]
    fn two_loops_and_exact_timing() -> crate::Result<()> {
        assert_eq!(run(SimConfig::bailey())?.len(), 17_382);
        let exact = run(SimConfig::paper().with_observation_timing(ObservationTiming::Exact))?;
        assert!(exact.observations.iter().all(|o| (o.step + 1) % 8 == 0));
        Ok(())
    }

    #[test]
    fn table1_steering_fails_with_the_waypoint() -> Result<()> {
        let cfg = SimConfig::paper()
            .with_max_steer(10f64.to_radians())
            .and_then(|c| c.with_max_steer_rate(15f64.to_radians()))
            .and_then(|c| c.with_max_steps_per_waypoint(20_000))?;
        let outcome = Simulator::new(cfg, Scenario::webmap(), 1)?.run();
        assert!(
            matches!(outcome, Err(Error::WaypointUnreachable { index: 1, .. })),
            "{outcome:?}"
        );
        Ok(())
    }

    #[test]
    fn ranges_stay_positive_under_large_range_noise() -> Result<()> {
        let cfg = SimConfig::paper().with_observation_noise(2.0, 0.01)?;
        let log = Simulator::new(cfg, Scenario::webmap(), 1)?.run()?;
        assert!(log.observations.iter().all(|o| o.measurement[0] > 0.0));
        Ok(())
    }

    #[test]
    fn missed_detections_and_clutter() -> Result<()> {
        let base = run(SimConfig::paper())?;
        let missing = run(SimConfig::paper().with_detection_probability(0.5)?)?;
        let ratio = missing.observations.len() as f64 / base.observations.len() as f64;
        assert!((0.45..0.55).contains(&ratio), "kept {ratio}");
        let cluttered = run(SimConfig::paper().with_clutter_rate(2.0)?)?;
        let spurious = cluttered.observations.iter().filter(|o| o.id >= 35).count() as f64;
        let instants = (cluttered.len() / 9) as f64;
        assert!(
            (spurious / instants - 2.0).abs() < 0.2,
            "{} per instant",
            spurious / instants
        );
        assert!(cluttered
            .observations
            .iter()
            .filter(|o| o.id >= 35)
            .all(|o| o.measurement[0] > 0.0 && o.measurement[0] < 30.0));
        // The landmark detections are those of the run without clutter.
        let real: Vec<_> = cluttered
            .observations
            .iter()
            .filter(|o| o.id < 35)
            .copied()
            .collect();
        assert_eq!(real, base.observations);
        Ok(())
    }

    #[test]
    fn loop_and_budget_counts_are_bounded_at_validation() {
        for (name, outcome) in [
            ("loops", SimConfig::paper().with_loops(MAX_STEPS + 1)),
            (
                "max_steps_per_waypoint",
                SimConfig::paper().with_max_steps_per_waypoint(1_000_000_000),
            ),
            (
                "max_steps_per_waypoint",
                SimConfig {
                    max_steps_per_waypoint: usize::MAX,
                    ..SimConfig::paper()
                }
                .validate()
                .map(|()| SimConfig::paper()),
            ),
        ] {
            let err = outcome.expect_err(name).to_string();
            assert!(err.contains(name) && err.contains("10000000"), "{err}");
        }
        assert!(SimConfig::paper().with_loops(MAX_STEPS).is_ok());
    }

    #[test]
    fn a_run_longer_than_the_log_limit_is_refused_before_simulating() -> Result<()> {
        // A million webmap loops need billions of steps: refused from the geometry alone.
        let sim = Simulator::new(
            SimConfig::paper().with_loops(1_000_000)?,
            Scenario::webmap(),
            1,
        )?;
        let started = std::time::Instant::now();
        let err = sim.run().expect_err("1e6 loops exceed the log's limit");
        assert!(started.elapsed().as_secs_f64() < 1.0);
        let text = err.to_string();
        assert!(
            text.contains("loops") && text.contains("max_steps_per_waypoint"),
            "{text}"
        );
        // The bound is a lower bound: one loop takes 8,779 steps, the bound says fewer.
        let fewest = fewest_steps(&SimConfig::paper(), &Scenario::webmap());
        assert!(fewest > 1000.0 && fewest <= 8779.0, "{fewest}");
        Ok(())
    }

    #[test]
    fn a_run_reaching_the_log_limit_stops_there() -> Result<()> {
        // dt = 1000 s overshoots every waypoint by kilometres: the run would go on for the whole
        // step budget, and stops at the log's limit instead.
        let cfg = SimConfig::paper()
            .with_dt(1e3)?
            .with_max_steps_per_waypoint(MAX_STEPS)?;
        let sim = Simulator::new(cfg, Scenario::webmap(), 1)?;
        let err = sim.run_within(5_000, MAX_OBSERVATIONS).expect_err("limit");
        let text = err.to_string();
        assert!(
            text.contains("reached 5000 steps") && text.contains("max_steps_per_waypoint"),
            "{text}"
        );
        // The default run is within both limits, and an observation limit below its count
        // stops it.
        let sim = Simulator::new(SimConfig::paper(), Scenario::webmap(), 1)?;
        assert_eq!(sim.run_within(8779, MAX_OBSERVATIONS)?.len(), 8779);
        assert!(sim.run_within(8778, MAX_OBSERVATIONS).is_err());
        let err = sim.run_within(MAX_STEPS, 100).expect_err("observations");
        assert!(err.to_string().contains("observations at step"), "{err}");
        Ok(())
    }

    #[test]
    fn truth_is_seed_independent_and_noise_is_not() -> Result<()> {
        let a = Simulator::new(SimConfig::paper(), Scenario::webmap(), 1)?.run()?;
        let b = Simulator::new(SimConfig::paper(), Scenario::webmap(), 2)?.run()?;
        assert_eq!(a.true_poses, b.true_poses);
        assert_ne!(a.controls, b.controls);
        Ok(())
    }
}
