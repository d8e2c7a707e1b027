//! Monte Carlo over robots unlike the model (beyond the paper): each draw
//! is a plant (latency, every mass, inertia, stiffness and damping scaled
//! independently, a Coulomb floor, sensor noise) and one small gap, crossed
//! by the unchanged firmware in both planning modes. The firmware keeps
//! its nominal model and its table; only the simulated robot changes.

use crate::sweep::{case_ground, verify_on_plant, SweepPlanner, Verification};
use crate::MeshToolError;
use canid_firmware::PlanMode;
use canid_host_sim::effects::SIGNALS;
use canid_host_sim::plant_spec::{self, PlantSpec};
use canid_plant::ApexState;
use canid_shared::mesh_table::MeshTable;
use canid_shared::random::Random;
use indicatif::ParallelProgressIterator;
use rayon::prelude::*;
use serde::Serialize;
use toml::{Table, Value};

/// The `ModelParams` fields a draw scales: every mass, inertia, stiffness
/// and damping of the plant (the geometry, gravity and the controller's
/// own constants stay).
pub const SCALED_PARAMS: [&str; 16] = [
    "m0", "m1", "m2", "m3", "m4", "m5", "j2", "j3", "k1", "k4", "c1", "c4", "k3", "c3", "k_ground",
    "c_ground",
];

/// White noise (standard deviation) on each sensor signal at the level of
/// common parts, in [`SIGNALS`] order and the signal's unit; `realistic`
/// draws these, `harsh` twice these. No bias: a part's offset is
/// calibrated out on a robot, and what is left drifts slower than a run.
/// * body angles: 0.1 deg, the short-term noise of an attitude estimate
///   from a MEMS IMU (the VectorNav VN-100's is of this order; its 0.5-1
///   deg dynamic accuracy is a slow error, not white);
/// * body rates: 0.21 deg/s, the Bosch BMI088 gyroscope's 0.014
///   deg/s/sqrt(Hz) over its 230 Hz bandwidth;
/// * hip joint angles: 0.0063 deg, a 14-bit magnetic encoder (ams
///   AS5047P, 0.022 deg a count) quantized, LSB/sqrt(12);
/// * joint and leg rates: the angle's or length's noise differenced over
///   one 1 ms period (sqrt(2) sigma / 1 ms);
/// * leg lengths: 0.1 mm, a linear encoder or the motor's encoder through
///   the leg's transmission;
/// * hip height 2 mm and hip velocity 0.02 m/s: an estimator fusing leg
///   kinematics and the IMU (the state-estimation node's outputs; no part
///   measures them directly).
pub const DATASHEET_NOISE: [f64; 15] = [
    1.745e-3, // rear_body_angle, rad (0.1 deg)
    1.745e-3, // front_body_angle
    3.665e-3, // rear_body_rate, rad/s (0.21 deg/s)
    3.665e-3, // front_body_rate
    1.1e-4,   // rear_hip_joint, rad (0.0063 deg)
    1.1e-4,   // front_hip_joint
    0.156,    // rear_hip_joint_rate, rad/s
    0.156,    // front_hip_joint_rate
    1e-4,     // rear_leg_length, m
    1e-4,     // front_leg_length
    0.141,    // rear_leg_rate, m/s
    0.141,    // front_leg_rate
    2e-3,     // hip_height, m
    0.02,     // hip_velocity_x, m/s
    0.02,     // hip_velocity_y, m/s
];

/// What the plants of a Monte Carlo are drawn from: each value uniform in
/// its `[low, high]` (equal ends: that value), independently.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Distribution {
    /// Its name (`realistic`, `harsh`, or the file's stem).
    pub name: String,
    /// Sensor sample to the firmware, ms.
    pub latency_ms: [f64; 2],
    /// The firmware's command to the joint, ms.
    pub command_latency_ms: [f64; 2],
    /// The factor on each of [`SCALED_PARAMS`], drawn for each apart.
    pub scale: [f64; 2],
    /// Coulomb friction of the floor; `None`: the paper's floor (no limit).
    pub friction_mu: Option<[f64; 2]>,
    /// The sensor noise, times [`DATASHEET_NOISE`].
    pub noise_factor: f64,
    /// The loop delay the firmware is told, ms
    /// (`FirmwareConfig::loop_latency`): by default the largest the
    /// distribution draws (latency plus command latency), as a robot's
    /// firmware would be told the worst it measured; telling it more than
    /// there is costs speed, telling it less can make it fall.
    pub firmware_latency_ms: f64,
    /// Small gaps: near edge ahead of the front toe at the start, m.
    pub x_near: [f64; 2],
    /// Small gaps: width, m.
    pub w_gap: [f64; 2],
}

impl Distribution {
    /// A lab robot whose loop, parameters and floor were measured roughly:
    /// latency U[0, 2] ms on the sensor side, every parameter x U[0.9,
    /// 1.1], mu U[0.6, 1.0], sensor noise at [`DATASHEET_NOISE`]; gaps as
    /// the sweep's off-grid singles (x_near 0.5-2.2 m, w 0.03-0.30 m).
    pub fn realistic() -> Distribution {
        Distribution {
            name: "realistic".into(),
            latency_ms: [0.0, 2.0],
            command_latency_ms: [0.0, 0.0],
            scale: [0.9, 1.1],
            friction_mu: Some([0.6, 1.0]),
            noise_factor: 1.0,
            firmware_latency_ms: 2.0,
            x_near: [0.5, 2.2],
            w_gap: [0.03, 0.30],
        }
    }

    /// Worse on every count: latency U[0, 4] ms, x U[0.8, 1.2], mu U[0.5,
    /// 0.8], the noise doubled.
    pub fn harsh() -> Distribution {
        Distribution {
            name: "harsh".into(),
            latency_ms: [0.0, 4.0],
            scale: [0.8, 1.2],
            friction_mu: Some([0.5, 0.8]),
            noise_factor: 2.0,
            firmware_latency_ms: 4.0,
            ..Distribution::realistic()
        }
    }

    /// A distribution file (TOML), over `realistic`: `latency_ms`,
    /// `command_latency_ms`, `scale`, `friction_mu`, `x_near`, `w_gap` as
    /// `[low, high]` (or one number), `noise_factor` and
    /// `firmware_latency_ms` numbers (the latter by default the largest
    /// latency plus command latency drawn); `friction_mu = "none"` is the
    /// paper's floor. An unknown key, a value that is not
    /// a number or out of its range is refused naming the key.
    pub fn from_toml(name: &str, text: &str) -> Result<Distribution, MeshToolError> {
        let refuse = |key: &str, why: String| MeshToolError::Distribution(format!("{key}: {why}"));
        let doc: Table = text
            .parse()
            .map_err(|e: toml::de::Error| MeshToolError::Distribution(e.message().to_string()))?;
        let mut d = Distribution {
            name: name.into(),
            ..Distribution::realistic()
        };
        let mut told = None;
        for (key, value) in &doc {
            let range = |low: f64, high: f64| -> Result<[f64; 2], MeshToolError> {
                let ends = match value {
                    Value::Array(a) if a.len() == 2 => [&a[0], &a[1]],
                    Value::Array(_) => return Err(refuse(key, "not [low, high]".into())),
                    v => [v, v],
                };
                let mut out = [0.0; 2];
                for (o, v) in out.iter_mut().zip(ends) {
                    *o = match v {
                        Value::Float(f) => *f,
                        Value::Integer(i) => *i as f64,
                        _ => return Err(refuse(key, "not a number".into())),
                    };
                    if !(o.is_finite() && (low..=high).contains(o)) {
                        return Err(refuse(key, format!("{o} is outside [{low}, {high}]")));
                    }
                }
                if out[0] > out[1] {
                    return Err(refuse(key, "low is above high".into()));
                }
                Ok(out)
            };
            match key.as_str() {
                "latency_ms" => d.latency_ms = range(0.0, plant_spec::MAX_LATENCY_MS)?,
                "command_latency_ms" => {
                    d.command_latency_ms = range(0.0, plant_spec::MAX_LATENCY_MS)?
                }
                // Within plant_spec's own bounds on a factor.
                "scale" => d.scale = range(0.1, 10.0)?,
                "friction_mu" if value.as_str() == Some("none") => d.friction_mu = None,
                "friction_mu" => d.friction_mu = Some(range(0.01, 10.0)?),
                "noise_factor" => d.noise_factor = range(0.0, 100.0)?[0],
                "firmware_latency_ms" => told = Some(range(0.0, plant_spec::MAX_LATENCY_MS)?[0]),
                "x_near" => d.x_near = range(0.0, 10.0)?,
                "w_gap" => d.w_gap = range(0.001, 2.0)?,
                _ => {
                    return Err(refuse(
                        key,
                        "not a distribution key (latency_ms, command_latency_ms, scale, \
                         friction_mu, noise_factor, firmware_latency_ms, x_near, w_gap)"
                            .into(),
                    ))
                }
            }
        }
        d.firmware_latency_ms = told.unwrap_or(d.latency_ms[1] + d.command_latency_ms[1]);
        Ok(d)
    }

    /// The firmware the draws run: the default, told
    /// [`Distribution::firmware_latency_ms`].
    pub fn firmware(&self) -> canid_firmware::FirmwareConfig {
        canid_firmware::FirmwareConfig {
            loop_latency: self.firmware_latency_ms * 1e-3,
            ..canid_firmware::FirmwareConfig::default()
        }
    }
}

/// One drawn robot, as robustness.json writes it: enough to run it again
/// with `bound --plant-set` / `--plant-scale`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlantDraw {
    /// Sensor latency, ms (whole microseconds).
    pub latency_ms: f64,
    /// Command latency, ms (whole microseconds).
    pub command_latency_ms: f64,
    /// Coulomb friction (three decimals); `None`: no limit.
    pub friction_mu: Option<f64>,
    /// The factor on each of [`SCALED_PARAMS`] (four decimals), in that
    /// order.
    pub scale: Vec<(String, f64)>,
    /// The sensor noise, times [`DATASHEET_NOISE`].
    pub noise_factor: f64,
    /// The seed of the noise's draws.
    pub seed: u64,
}

impl PlantDraw {
    /// The plant, through the plant file's own interpretation (the same
    /// checks as `bound --plant`).
    pub fn spec(&self) -> Result<PlantSpec, MeshToolError> {
        let mut doc = Table::new();
        doc.insert("latency_ms".into(), Value::Float(self.latency_ms));
        doc.insert(
            "command_latency_ms".into(),
            Value::Float(self.command_latency_ms),
        );
        if let Some(mu) = self.friction_mu {
            doc.insert("friction_mu".into(), Value::Float(mu));
        }
        doc.insert("seed".into(), Value::Integer(self.seed as i64));
        let scale: Table = self
            .scale
            .iter()
            .map(|(k, f)| (k.clone(), Value::Float(*f)))
            .collect();
        doc.insert("scale".into(), Value::Table(scale));
        if self.noise_factor > 0.0 {
            let noise: Table = SIGNALS
                .iter()
                .zip(DATASHEET_NOISE)
                .map(|(signal, std)| {
                    let mut t = Table::new();
                    t.insert("std".into(), Value::Float(std * self.noise_factor));
                    (signal.to_string(), Value::Table(t))
                })
                .collect();
            doc.insert("noise".into(), Value::Table(noise));
        }
        plant_spec::interpret(&doc).map_err(|e| MeshToolError::Distribution(e.to_string()))
    }
}

/// One draw: a plant and a gap.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Draw {
    /// Its place in the Monte Carlo, from 0.
    pub index: usize,
    /// The robot.
    pub plant: PlantDraw,
    /// The gap's near edge ahead of the front toe at the start, m (mm).
    pub x_near: f64,
    /// Its width, m (mm).
    pub w_gap: f64,
}

/// `n` draws from `d`, reproducible from `seed`. Values are rounded
/// (latencies to the microsecond, factors to 1e-4, mu to 1e-3, gaps to the
/// millimetre) so robustness.json holds them exactly.
pub fn draws(d: &Distribution, seed: u64, n: usize) -> Vec<Draw> {
    // The project's one generator: the draws never depend on a crate's
    // version.
    let mut r = Random::new(seed);
    let mut uniform = |[low, high]: [f64; 2], decimals: i32| {
        let f = 10f64.powi(decimals);
        (r.uniform(low, high) * f).round() / f
    };
    (0..n)
        .map(|index| {
            let latency_ms = uniform(d.latency_ms, 3);
            let command_latency_ms = uniform(d.command_latency_ms, 3);
            let friction_mu = d.friction_mu.map(|mu| uniform(mu, 3));
            let scale = SCALED_PARAMS
                .iter()
                .map(|p| (p.to_string(), uniform(d.scale, 4)))
                .collect();
            let x_near = uniform(d.x_near, 3);
            let w_gap = uniform(d.w_gap, 3);
            Draw {
                index,
                plant: PlantDraw {
                    latency_ms,
                    command_latency_ms,
                    friction_mu,
                    scale,
                    noise_factor: d.noise_factor,
                    seed: seed.wrapping_add(index as u64 + 1),
                },
                x_near,
                w_gap,
            }
        })
        .collect()
}

/// A draw and what the firmware made of it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DrawOutcome {
    /// The draw.
    #[serde(flatten)]
    pub draw: Draw,
    /// Replanning at the apexes.
    pub replan: Verification,
    /// The first plan run open loop.
    pub open_loop: Verification,
}

/// Runs `draw`: its gap, on its plant, in both modes.
pub fn run_draw(
    table: MeshTable<'static>,
    start: &ApexState,
    draw: &Draw,
    planner: &SweepPlanner,
) -> Result<DrawOutcome, MeshToolError> {
    let plant = draw.plant.spec()?;
    let (_, _, far, terrain) = case_ground(start, &[(draw.x_near, draw.w_gap)]);
    let run = |mode| verify_on_plant(table, start, &terrain, far, mode, planner, &plant, false).0;
    Ok(DrawOutcome {
        draw: draw.clone(),
        replan: run(PlanMode::Replan),
        open_loop: run(PlanMode::OpenLoop),
    })
}

/// Runs every draw in parallel, counting them on `progress`; results in
/// draw order.
pub fn run_draws(
    table: MeshTable<'static>,
    start: &ApexState,
    draws: &[Draw],
    planner: &SweepPlanner,
    progress: &indicatif::ProgressBar,
) -> Result<Vec<DrawOutcome>, MeshToolError> {
    progress.set_length(draws.len() as u64);
    draws
        .par_iter()
        .progress_with(progress.clone())
        .map(|d| run_draw(table, start, d, planner))
        .collect()
}

/// A failure's kind: its message with every number written `#` (`front
/// toe touched down in a gap at x = 2.100 m` -> `front toe touched down in
/// a gap at x = # m`), to count like failures together.
pub fn failure_kind(failure: &str) -> String {
    failure
        .split(' ')
        .map(|word| {
            let number = word.trim_end_matches([',', ')', ';', ':']);
            if !number.is_empty() && number.parse::<f64>().is_ok() {
                format!("#{}", &word[number.len()..])
            } else {
                word.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Success of the draws whose `value` falls in each of `bins` equal bins
/// over `[low, high]`: (bin centre, successes, draws) per bin with draws.
pub fn binned(
    outcomes: &[DrawOutcome],
    value: impl Fn(&DrawOutcome) -> f64,
    ok: impl Fn(&DrawOutcome) -> bool,
    [low, high]: [f64; 2],
    bins: usize,
) -> Vec<(f64, usize, usize)> {
    let bins = bins.max(1);
    let width = (high - low) / bins as f64;
    let mut counts = vec![(0usize, 0usize); bins];
    for o in outcomes {
        let v = value(o);
        let k = if width > 0.0 {
            (((v - low) / width).floor().max(0.0) as usize).min(bins - 1)
        } else {
            0
        };
        counts[k].1 += 1;
        counts[k].0 += usize::from(ok(o));
    }
    counts
        .iter()
        .enumerate()
        .filter(|(_, c)| c.1 > 0)
        .map(|(k, &(s, n))| (low + width * (k as f64 + 0.5), s, n))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_reproducible_and_in_their_ranges() {
        let d = Distribution::harsh();
        let a = draws(&d, 7, 50);
        assert_eq!(a, draws(&d, 7, 50));
        assert_ne!(a, draws(&d, 8, 50));
        for x in &a {
            assert!((0.0..=4.0).contains(&x.plant.latency_ms));
            assert_eq!(x.plant.command_latency_ms, 0.0);
            let mu = x.plant.friction_mu.expect("harsh has a floor");
            assert!((0.5..=0.8).contains(&mu));
            assert_eq!(x.plant.scale.len(), SCALED_PARAMS.len());
            assert!(x.plant.scale.iter().all(|(_, f)| (0.8..=1.2).contains(f)));
            assert!((0.5..=2.2).contains(&x.x_near) && (0.03..=0.30).contains(&x.w_gap));
        }
        // Independent factors: not all the same in a draw.
        assert!(a[0].plant.scale.windows(2).any(|w| w[0].1 != w[1].1));
    }

    #[test]
    fn a_draw_is_a_plant_the_plant_file_accepts() {
        let d = &draws(&Distribution::realistic(), 1, 1)[0];
        let spec = d.plant.spec().expect("a plant");
        assert_eq!(spec.friction_mu, d.plant.friction_mu);
        assert_eq!(
            spec.effects.sensor_latency_us,
            (d.plant.latency_ms * 1000.0).round() as u64
        );
        let k1 = d.plant.scale[8].1;
        assert_eq!(d.plant.scale[8].0, "k1");
        let nominal = canid_shared::ModelParams::CANID.k1;
        assert!((spec.params.k1 - nominal * k1).abs() < 1e-9);
        assert!((spec.effects.noise.signals[12].std - 2e-3).abs() < 1e-12);
    }

    #[test]
    fn a_distribution_file_names_its_bad_key() {
        let d = Distribution::from_toml("lab", "latency_ms = [0.5, 1.5]\nfriction_mu = \"none\"\n")
            .expect("a distribution");
        assert_eq!(d.latency_ms, [0.5, 1.5]);
        assert_eq!(d.firmware_latency_ms, 1.5);
        assert_eq!(d.friction_mu, None);
        assert_eq!(d.scale, Distribution::realistic().scale);
        for (text, key) in [
            ("latency = 1", "latency"),
            ("scale = [1.2, 0.8]", "scale"),
            ("latency_ms = [0, 90]", "latency_ms"),
            ("friction_mu = \"dry\"", "friction_mu"),
            ("w_gap = [0.1, 0.2, 0.3]", "w_gap"),
        ] {
            let e = Distribution::from_toml("x", text)
                .expect_err(text)
                .to_string();
            assert!(e.contains(key), "{text}: {e}");
        }
    }

    #[test]
    fn failure_kinds_drop_the_numbers() {
        assert_eq!(
            failure_kind("front toe touched down in a gap at x = 2.100 m"),
            "front toe touched down in a gap at x = # m"
        );
        assert_eq!(
            failure_kind("did not pass the gap and 20 more steps in 60"),
            "did not pass the gap and # more steps in #"
        );
    }

    #[test]
    fn bins_count_every_draw_once() {
        let d = &draws(&Distribution::realistic(), 3, 1)[0];
        let v = Verification {
            success: true,
            failure: None,
            min_clearance_m: None,
            steps: 1,
            fell_after_gap: None,
            controllers: None,
            back_on_limit_cycle: None,
        };
        let outcome = |latency: f64, success: bool| {
            let mut o = DrawOutcome {
                draw: d.clone(),
                replan: v.clone(),
                open_loop: v.clone(),
            };
            o.draw.plant.latency_ms = latency;
            o.replan.success = success;
            o
        };
        let all = [
            outcome(0.0, true),
            outcome(0.4, false),
            outcome(1.9, true),
            outcome(2.0, true),
        ];
        let b = binned(
            &all,
            |o| o.draw.plant.latency_ms,
            |o| o.replan.success,
            [0.0, 2.0],
            4,
        );
        assert_eq!(b, vec![(0.25, 1, 2), (1.75, 2, 2)]);
    }
}
