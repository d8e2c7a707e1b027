//! A plant that differs from the firmware's model, as a user describes it:
//! a TOML file (`bound --plant FILE`) and `KEY=VALUE` settings over it
//! (`--plant-set`, `--plant-scale`). The firmware always keeps its nominal
//! model; this is the robot it meets.
//!
//! ```toml
//! latency_ms = 2.0           # sensor to firmware
//! command_latency_ms = 0.5   # firmware to the torque at the joint
//! friction_mu = 0.8          # Coulomb friction of the floor (absent: none)
//! seed = 7                   # the sensor noise's draws
//!
//! [params]                   # ModelParams fields by name, absolute
//! k1 = 3000.0
//!
//! [scale]                    # factors on ModelParams fields, after [params]
//! m2 = 1.1
//!
//! [noise]                    # per sensor signal, in its unit
//! rear_body_angle = { std = 0.002, bias = 0.001 }
//!
//! [motor]                    # per joint
//! rear_hip = { torque_limit = 40.0, bandwidth_hz = 100.0 }
//! ```
//!
//! Settings name the same keys: `latency_ms=2`, `k1=3000` (a field of
//! `[params]`), `noise.hip_height.std=0.002`, `motor.spine.bandwidth_hz=80`;
//! a scale names a `ModelParams` field (`m2=1.1`). An unknown key or a
//! value that is not a number in its range is refused, naming the key.

use crate::effects::{LoopEffects, SignalNoise, JOINTS, SIGNALS};
use canid_shared::ModelParams;
use toml::{Table, Value};

/// A plant unlike the firmware's model.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantSpec {
    /// The robot's physical parameters.
    pub params: ModelParams,
    /// Coulomb friction of the floor; `None`: the paper's floor (no limit).
    pub friction_mu: Option<f64>,
    /// Latency, noise and motors.
    pub effects: LoopEffects,
}

impl PlantSpec {
    /// The simulator's settings for this plant's floor: the paper's (no
    /// friction limit) unless it gives a Coulomb coefficient, which
    /// [`interpret`] keeps within [0.01, 10].
    pub fn sim_config(&self) -> canid_plant::SimConfig {
        self.friction_mu
            .and_then(|mu| canid_plant::SimConfig::default().with_friction_mu(mu))
            .unwrap_or_default()
    }
}

impl Default for PlantSpec {
    /// The firmware's own model: the nominal robot on the paper's floor.
    fn default() -> Self {
        PlantSpec {
            params: ModelParams::CANID,
            friction_mu: None,
            effects: LoopEffects::default(),
        }
    }
}

/// The largest latency either way, ms (a robot four control periods late
/// is already a different robot; ten are the issue's goal, with room).
pub const MAX_LATENCY_MS: f64 = 50.0;

/// What is wrong with a plant description, naming the key.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {reason}")]
pub struct PlantSpecError {
    /// The key (`latency_ms`, `params.k1`, `noise.hip_height.std`, ...).
    pub key: String,
    /// Why it is refused.
    pub reason: String,
}

fn refuse(key: impl Into<String>, reason: impl Into<String>) -> PlantSpecError {
    PlantSpecError {
        key: key.into(),
        reason: reason.into(),
    }
}

/// The file's text as a plant description's document.
pub fn parse_document(text: &str) -> Result<Table, PlantSpecError> {
    text.parse::<Table>()
        .map_err(|e| refuse("(file)", format!("not TOML: {}", e.to_string().trim())))
}

/// Splits `KEY=VALUE`.
fn split_setting(setting: &str) -> Result<(&str, f64), PlantSpecError> {
    let (key, value) = setting
        .split_once('=')
        .ok_or_else(|| refuse(setting, "expected KEY=VALUE, e.g. latency_ms=2"))?;
    let key = key.trim();
    let value: f64 = value
        .trim()
        .parse()
        .map_err(|_| refuse(key, format!("'{}' is not a number", value.trim())))?;
    Ok((key, value))
}

/// The table at `path` in `doc`, made if absent.
fn table_at<'a>(
    doc: &'a mut Table,
    path: &[&str],
    key: &str,
) -> Result<&'a mut Table, PlantSpecError> {
    let mut t = doc;
    for part in path {
        let entry = t
            .entry(part.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        t = entry
            .as_table_mut()
            .ok_or_else(|| refuse(key, format!("{part} is not a table")))?;
    }
    Ok(t)
}

/// Puts `--plant-set KEY=VALUE` into `doc`: a top-level key, a
/// `ModelParams` field (into `[params]`), or a dotted noise or motor key.
pub fn apply_setting(doc: &mut Table, setting: &str) -> Result<(), PlantSpecError> {
    let (key, value) = split_setting(setting)?;
    let parts: Vec<&str> = key.split('.').collect();
    let (path, last): (Vec<&str>, &str) = match parts.as_slice() {
        [one] if TOP_LEVEL.contains(one) => (Vec::new(), one),
        [one] => (vec!["params"], one),
        ["params" | "scale", field] => (vec![parts[0]], field),
        [section @ ("noise" | "motor"), name, field] => (vec![*section, name], field),
        _ => return Err(refuse(key, "not a plant key (see `bound --help`)")),
    };
    let number = if last == "seed" {
        if !(value >= 0.0 && value.fract() == 0.0 && value < 2f64.powi(53)) {
            return Err(refuse(key, "a seed is a whole number from 0 to 2^53"));
        }
        Value::Integer(value as i64)
    } else {
        Value::Float(value)
    };
    table_at(doc, &path, key)?.insert(last.to_string(), number);
    Ok(())
}

/// Puts `--plant-scale KEY=FACTOR` into `doc`'s `[scale]`.
pub fn apply_scale(doc: &mut Table, setting: &str) -> Result<(), PlantSpecError> {
    let (key, factor) = split_setting(setting)?;
    table_at(doc, &["scale"], key)?.insert(key.to_string(), Value::Float(factor));
    Ok(())
}

/// The factors a plant's parameter may be off the model's by, `[params]`
/// values and `[scale]` factors alike: a robot a hundred times heavier than
/// its model is a typing error, not a plant.
pub const FACTOR_RANGE: core::ops::RangeInclusive<f64> = 0.01..=100.0;

/// The model's value of a `ModelParams` field.
fn nominal_param(field: &str) -> Option<f64> {
    Table::try_from(ModelParams::CANID)
        .ok()?
        .get(field)
        .and_then(|v| match v {
            Value::Float(f) => Some(*f),
            Value::Integer(i) => Some(*i as f64),
            _ => None,
        })
}

/// The top-level keys.
const TOP_LEVEL: [&str; 4] = ["latency_ms", "command_latency_ms", "friction_mu", "seed"];

/// A number of the document (an integer is taken as a float).
fn number(value: &Value, key: &str) -> Result<f64, PlantSpecError> {
    let v = match value {
        Value::Float(f) => *f,
        Value::Integer(i) => *i as f64,
        _ => return Err(refuse(key, "not a number")),
    };
    if v.is_finite() {
        Ok(v)
    } else {
        Err(refuse(key, "not a finite number"))
    }
}

/// `number` within `[low, high]`.
fn ranged(value: &Value, key: &str, low: f64, high: f64) -> Result<f64, PlantSpecError> {
    let v = number(value, key)?;
    if (low..=high).contains(&v) {
        Ok(v)
    } else {
        Err(refuse(key, format!("{v} is outside [{low}, {high}]")))
    }
}

/// The plant `doc` describes.
pub fn interpret(doc: &Table) -> Result<PlantSpec, PlantSpecError> {
    let mut spec = PlantSpec::default();
    let mut params = Table::try_from(ModelParams::CANID)
        .map_err(|e| refuse("params", format!("internal: {e}")))?;
    let mut seed = 0u64;
    for (key, value) in doc {
        match key.as_str() {
            "latency_ms" => {
                let ms = ranged(value, key, 0.0, MAX_LATENCY_MS)?;
                spec.effects.sensor_latency_us = (ms * 1000.0).round() as u64;
            }
            "command_latency_ms" => {
                let ms = ranged(value, key, 0.0, MAX_LATENCY_MS)?;
                spec.effects.command_latency_us = (ms * 1000.0).round() as u64;
            }
            "friction_mu" => spec.friction_mu = Some(ranged(value, key, 0.01, 10.0)?),
            "seed" => {
                seed = match value {
                    Value::Integer(i) if *i >= 0 => *i as u64,
                    _ => return Err(refuse(key, "a seed is a whole number from 0")),
                }
            }
            "params" | "scale" => {
                let table = value
                    .as_table()
                    .ok_or_else(|| refuse(key, "must be a table"))?;
                for (field, v) in table {
                    let name = format!("{key}.{field}");
                    let current = params
                        .get(field)
                        .ok_or_else(|| refuse(&name, "not a ModelParams field"))?;
                    let current = number(current, &name)?;
                    let new = if key == "params" {
                        let v = number(v, &name)?;
                        let nominal = nominal_param(field).unwrap_or(current);
                        if nominal != 0.0 && !(FACTOR_RANGE.contains(&(v / nominal))) {
                            return Err(refuse(
                                &name,
                                format!(
                                    "{v} is more than {}x from the model's {nominal}",
                                    FACTOR_RANGE.end()
                                ),
                            ));
                        }
                        v
                    } else {
                        current * ranged(v, &name, *FACTOR_RANGE.start(), *FACTOR_RANGE.end())?
                    };
                    params.insert(field.clone(), Value::Float(new));
                }
            }
            "noise" => {
                let table = value
                    .as_table()
                    .ok_or_else(|| refuse(key, "must be a table"))?;
                for (signal, v) in table {
                    let name = format!("noise.{signal}");
                    let i = SIGNALS.iter().position(|s| s == signal).ok_or_else(|| {
                        refuse(
                            &name,
                            format!("not a sensor signal (one of {})", SIGNALS.join(", ")),
                        )
                    })?;
                    spec.effects.noise.signals[i] = signal_noise(v, &name)?;
                }
            }
            "motor" => {
                let table = value
                    .as_table()
                    .ok_or_else(|| refuse(key, "must be a table"))?;
                for (joint, v) in table {
                    let name = format!("motor.{joint}");
                    let i = JOINTS.iter().position(|j| j == joint).ok_or_else(|| {
                        refuse(&name, format!("not a joint (one of {})", JOINTS.join(", ")))
                    })?;
                    let t = v
                        .as_table()
                        .ok_or_else(|| refuse(&name, "must be a table"))?;
                    for (field, v) in t {
                        let name = format!("{name}.{field}");
                        match field.as_str() {
                            "torque_limit" => {
                                spec.effects.motors[i].torque_limit = ranged(v, &name, 0.1, 1e4)?
                            }
                            "bandwidth_hz" => {
                                spec.effects.motors[i].bandwidth_hz =
                                    Some(ranged(v, &name, 1.0, 1e5)?)
                            }
                            _ => return Err(refuse(&name, "not torque_limit or bandwidth_hz")),
                        }
                    }
                }
            }
            _ => return Err(refuse(key, "not a plant key (see `bound --help`)")),
        }
    }
    spec.effects.noise.seed = seed;
    spec.params = params
        .try_into()
        .map_err(|e: toml::de::Error| refuse("params", e.to_string()))?;
    check_params(&spec.params)?;
    Ok(spec)
}

/// A signal's `{ std = .., bias = .. }`.
fn signal_noise(value: &Value, key: &str) -> Result<SignalNoise, PlantSpecError> {
    let table = value
        .as_table()
        .ok_or_else(|| refuse(key, "must be a table { std = .., bias = .. }"))?;
    let mut noise = SignalNoise::default();
    for (field, v) in table {
        let name = format!("{key}.{field}");
        match field.as_str() {
            "std" => noise.std = ranged(v, &name, 0.0, 1e3)?,
            "bias" => noise.bias = ranged(v, &name, -1e3, 1e3)?,
            _ => return Err(refuse(&name, "not std or bias")),
        }
    }
    Ok(noise)
}

/// Refuses parameters no robot has: masses, inertias, lengths, stiffnesses
/// and gravity must be positive, dampings not negative, the retraction
/// shorter than the leg; the body COM offsets `d2`, `d3` may have either
/// sign.
pub fn check_params(p: &ModelParams) -> Result<(), PlantSpecError> {
    let positive = [
        ("m0", p.m0),
        ("m1", p.m1),
        ("m2", p.m2),
        ("m3", p.m3),
        ("m4", p.m4),
        ("m5", p.m5),
        ("j2", p.j2),
        ("j3", p.j3),
        ("d1", p.d1),
        ("d4", p.d4),
        ("r2", p.r2),
        ("r3", p.r3),
        ("k1", p.k1),
        ("k4", p.k4),
        ("k3", p.k3),
        ("k_ground", p.k_ground),
        ("leg_rest_length", p.leg_rest_length),
        ("swing_clearance_window", p.swing_clearance_window),
        ("retraction_time", p.retraction_time),
        ("gravity", p.gravity),
    ];
    for (name, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err(refuse(
                format!("params.{name}"),
                format!("{v} must be above 0"),
            ));
        }
    }
    let non_negative = [
        ("c1", p.c1),
        ("c4", p.c4),
        ("c3", p.c3),
        ("c_ground", p.c_ground),
    ];
    for (name, v) in non_negative {
        if !(v.is_finite() && v >= 0.0) {
            return Err(refuse(
                format!("params.{name}"),
                format!("{v} must not be negative"),
            ));
        }
    }
    for (name, v) in [("d2", p.d2), ("d3", p.d3)] {
        if !v.is_finite() {
            return Err(refuse(format!("params.{name}"), "not a finite number"));
        }
    }
    if !(p.swing_retraction.is_finite()
        && p.swing_retraction >= 0.0
        && p.swing_retraction < p.leg_rest_length)
    {
        return Err(refuse(
            "params.swing_retraction",
            format!(
                "{} must be from 0 to below the leg's rest length",
                p.swing_retraction
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str, sets: &[&str], scales: &[&str]) -> Result<PlantSpec, PlantSpecError> {
        let mut doc = parse_document(text)?;
        for s in sets {
            apply_setting(&mut doc, s)?;
        }
        for s in scales {
            apply_scale(&mut doc, s)?;
        }
        interpret(&doc)
    }

    #[test]
    fn nothing_given_is_the_firmwares_model() {
        assert_eq!(spec("", &[], &[]), Ok(PlantSpec::default()));
    }

    #[test]
    fn a_file_and_settings_over_it() {
        let text = r#"
            latency_ms = 2.0
            friction_mu = 0.8
            seed = 7
            [params]
            k1 = 3000.0
            [scale]
            m2 = 1.1
            [noise]
            rear_body_angle = { std = 0.002, bias = 0.001 }
            [motor]
            rear_hip = { torque_limit = 40.0, bandwidth_hz = 100.0 }
        "#;
        let s = spec(
            text,
            &["latency_ms=3", "k4=3000", "noise.hip_height.std=0.004"],
            &["m3=0.9"],
        )
        .expect("valid");
        assert_eq!(s.effects.sensor_latency_us, 3000);
        assert_eq!(s.friction_mu, Some(0.8));
        assert_eq!(s.effects.noise.seed, 7);
        assert_eq!(s.params.k1, 3000.0);
        assert_eq!(s.params.k4, 3000.0);
        assert!((s.params.m2 - 4.4 * 1.1).abs() < 1e-12);
        assert!((s.params.m3 - 4.5 * 0.9).abs() < 1e-12);
        assert_eq!(s.effects.noise.signals[0].bias, 0.001);
        assert_eq!(s.effects.noise.signals[12].std, 0.004);
        assert_eq!(s.effects.motors[0].torque_limit, 40.0);
        assert_eq!(s.effects.motors[0].bandwidth_hz, Some(100.0));
    }

    #[test]
    fn bad_keys_and_values_are_refused_naming_the_key() {
        let cases: [(&str, &[&str], &[&str], &str); 12] = [
            ("laterncy_ms = 1", &[], &[], "laterncy_ms"),
            ("", &["k9=1"], &[], "params.k9"),
            ("", &[], &["nope=2"], "scale.nope"),
            ("", &["latency_ms=-1"], &[], "latency_ms"),
            ("", &["latency_ms=nan"], &[], "latency_ms"),
            ("", &["m2=-4"], &[], "params.m2"),
            ("", &[], &["c1=-1"], "scale.c1"),
            ("", &[], &["m1=1000"], "scale.m1"),
            ("", &["m1=1e-9"], &[], "params.m1"),
            ("", &["noise.tail.std=1"], &[], "noise.tail"),
            ("", &["motor.knee.torque_limit=1"], &[], "motor.knee"),
            ("latency_ms = 'two'", &[], &[], "latency_ms"),
        ];
        for (text, sets, scales, key) in cases {
            let e = spec(text, sets, scales).expect_err(key);
            assert_eq!(e.key, key, "{e}");
        }
        assert_eq!(spec("[params", &[], &[]).expect_err("bad").key, "(file)");
        assert_eq!(
            spec("", &["latency_ms"], &[]).expect_err("no value").key,
            "latency_ms"
        );
    }
}
