//! The nine step-length controllers of Sec. III-B: the nominal bound, the
//! search of Fig. 4 for each desired step length `L_d = L* + offset`, and
//! every controller's fixed point and stability, as written to
//! `results/4dof/controllers.json`.

use super::control::{Controller, PitchServo};
use super::fixed_point::{find_fixed_point, Eigenvalue, FixedPoint, FixedPointSettings};
use super::model::{paper_state, split, Leg, Params};
use super::search::{find_controller, OuterRound, SearchResult, SearchSettings};
use super::section::{Section, StepMap};
use super::simulation::Touchdown;
use serde::Serialize;

/// Where each search starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum WarmStart {
    /// From the nominal controller and its fixed point, every time.
    Nominal,
    /// From the controller found for the neighbouring offset (5 cm closer to
    /// the nominal) and its fixed point: a continuation outward.
    Neighbour,
}

/// The study's settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudySettings {
    /// Offsets of the desired step length from the nominal one, cm.
    pub offsets_cm: Vec<f64>,
    /// Where each search starts.
    pub warm_start: WarmStart,
    /// With [`WarmStart::Neighbour`]: the searches walk from one offset to
    /// the next through targets at most this far apart, cm (5: straight to
    /// the next offset, the default).
    pub continuation_step_cm: f64,
    /// Alg. 3 and Fig. 4.
    pub search: SearchSettings,
    /// Newton on the fixed points.
    pub fixed_point: FixedPointSettings,
    /// Steps run from the nominal guess before Newton looks for its fixed point.
    pub settle_steps: usize,
}

impl Default for StudySettings {
    fn default() -> Self {
        StudySettings {
            offsets_cm: (-4..=4).map(|k| 5.0 * k as f64).collect(),
            warm_start: WarmStart::Neighbour,
            continuation_step_cm: 5.0,
            search: SearchSettings::default(),
            fixed_point: FixedPointSettings::default(),
            settle_steps: 60,
        }
    }
}

/// The section coordinates with their names, for the JSON.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SectionRecord {
    /// Rear hip height, m.
    pub y1_m: f64,
    /// Rear body segment angle, rad.
    pub th2_rad: f64,
    /// Front body segment angle, rad.
    pub th3_rad: f64,
    /// Rear hip forward velocity, m/s.
    pub x1_dot_mps: f64,
    /// Rear hip vertical velocity, m/s.
    pub y1_dot_mps: f64,
    /// th2 rate, rad/s.
    pub th2_dot_radps: f64,
    /// th3 rate, rad/s.
    pub th3_dot_radps: f64,
}

impl SectionRecord {
    /// The named form of `s`.
    pub fn new(s: &Section) -> SectionRecord {
        SectionRecord {
            y1_m: s[0],
            th2_rad: s[1],
            th3_rad: s[2],
            x1_dot_mps: s[3],
            y1_dot_mps: s[4],
            th2_dot_radps: s[5],
            th3_dot_radps: s[6],
        }
    }
}

/// How the search for one controller went.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SearchSummary {
    /// Fig. 4 ended with `C < 1e-2`.
    pub converged: bool,
    /// Each round: Alg. 3's iterations and stop, and the costs.
    pub rounds: Vec<OuterRound>,
    /// Alg. 3 iterations over all rounds.
    pub total_iterations: usize,
    /// Why it ended without converging.
    pub failure: Option<String>,
}

/// What the step from a fixed point does.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepFigures {
    /// Apex-to-apex time, s.
    pub period_s: f64,
    /// COM velocity at the section `[forward, vertical]`, m/s: vertical 0
    /// at a true apex, negative when the COM was already falling at the
    /// rear liftoff (the section is then the liftoff, as for the 8-DOF).
    pub section_com_velocity_mps: [f64; 2],
    /// COM height at the section, m.
    pub section_com_height_m: f64,
    /// The touchdowns, in order (time from the section, leg, toe x from the
    /// rear hip's x at the section).
    pub touchdowns: Vec<Touchdown>,
    /// The state at the rear touchdown in the paper's coordinates
    /// `[th1, th2, th3, l, th1', th2', th3', l']` (eq. 3).
    pub rear_touchdown_paper_state: Option<[f64; 8]>,
}

/// One controller's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerRecord {
    /// A name: `L+10` for the offset +10 cm.
    pub name: String,
    /// Offset of L_d from the nominal step length, cm.
    pub offset_cm: f64,
    /// L_d, m.
    pub target_step_length_m: f64,
    /// u (angles in rad).
    pub u: Controller,
    /// u1, u2 and u6 in degrees, for reading.
    pub u_angles_deg: [f64; 3],
    /// The search (absent for the nominal, which is given).
    pub search: Option<SearchSummary>,
    /// The fixed point of the apex map under u (or Newton's last iterate).
    pub fixed_point: SectionRecord,
    /// Newton's final `max |P(s) - s|`.
    pub fixed_point_residual: f64,
    /// Newton converged.
    pub fixed_point_converged: bool,
    /// Eigenvalues of the apex map's Jacobian at the fixed point, largest
    /// first (at Newton's last iterate when it did not converge).
    pub eigenvalues: Vec<Eigenvalue>,
    /// The largest |lambda|.
    pub spectral_radius: Option<f64>,
    /// Converged and every |lambda| < 1.
    pub stable: bool,
    /// L at the fixed point, m.
    pub step_length_m: Option<f64>,
    /// `|L - L_d|` at the fixed point, cm.
    pub step_length_error_cm: Option<f64>,
    /// The step from the fixed point.
    pub step: Option<StepFigures>,
    /// Why the fixed point or its step failed, if one did.
    pub failure: Option<String>,
}

/// The whole study, as written to `controllers.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Study {
    /// The model's parameters (Fig. 2).
    pub params: Params,
    /// The servo's gains.
    pub servo: PitchServo,
    /// The settings.
    pub settings: StudySettings,
    /// The nominal controller, given (see the doc for how it was chosen).
    pub nominal: ControllerRecord,
    /// One per offset, in the order of the offsets.
    pub controllers: Vec<ControllerRecord>,
}

/// The figures of `u` at the fixed point Newton finds from `guess`.
fn describe(
    map: &StepMap,
    name: String,
    offset_cm: f64,
    target_m: f64,
    u: Controller,
    guess: &Section,
    settings: &FixedPointSettings,
) -> (ControllerRecord, FixedPoint) {
    let fp = find_fixed_point(&|s: &Section| map.map(s, &u), guess, settings);
    let mut failure = fp.failure.clone();
    let step = map.step(&fp.point, &u).map_err(|e| {
        failure.get_or_insert(e.to_string());
    });
    let step_length_m = step.as_ref().ok().and_then(|r| r.step_length().ok());
    let figures = step.ok().map(|r| {
        let (z, zd) = split(&r.start);
        let (com, velocity) = map.model.com(&z, &zd);
        StepFigures {
            period_s: r.period(),
            section_com_velocity_mps: velocity,
            section_com_height_m: com[1],
            touchdowns: r.touchdowns.clone(),
            rear_touchdown_paper_state: r
                .rear_touchdown_state
                .zip(r.touchdowns.iter().find(|t| t.leg == Leg::Rear))
                .map(|(x, t)| paper_state(&x, [t.x, 0.0])),
        }
    });
    let record = ControllerRecord {
        name,
        offset_cm,
        target_step_length_m: target_m,
        u,
        u_angles_deg: [
            u.rear_touchdown.to_degrees(),
            u.front_touchdown.to_degrees(),
            u.delta_theta.to_degrees(),
        ],
        search: None,
        fixed_point: SectionRecord::new(&fp.point),
        fixed_point_residual: fp.residual,
        fixed_point_converged: fp.converged,
        eigenvalues: fp.eigenvalues.clone(),
        spectral_radius: fp.eigenvalues.first().map(|e| e.abs),
        stable: fp.stable,
        step_length_m,
        step_length_error_cm: step_length_m.map(|l| 100.0 * (l - target_m).abs()),
        step: figures,
        failure,
    };
    (record, fp)
}

fn summary(result: &SearchResult) -> SearchSummary {
    SearchSummary {
        converged: result.converged,
        rounds: result.rounds.clone(),
        total_iterations: result.rounds.iter().map(|r| r.iterations).sum(),
        failure: result.failure.clone(),
    }
}

/// The targets from `from_cm` (exclusive) to `to_cm` (inclusive) at most
/// `step_cm` apart.
fn continuation(from_cm: f64, to_cm: f64, step_cm: f64) -> Vec<f64> {
    let n = ((to_cm - from_cm).abs() / step_cm - 1e-9).ceil().max(1.0) as usize;
    (1..=n)
        .map(|k| from_cm + (to_cm - from_cm) * k as f64 / n as f64)
        .collect()
}

/// Searches the offsets of one side of the nominal (in the order given,
/// outward), each from `start` or, with [`WarmStart::Neighbour`], from the
/// last converged search on the way, through the continuation targets.
fn chain(
    map: &StepMap,
    nominal_length: f64,
    start: (Controller, Section),
    offsets: &[f64],
    settings: &StudySettings,
) -> Vec<ControllerRecord> {
    let mut from = start;
    let mut previous = 0.0;
    let mut out = Vec::new();
    for &offset in offsets {
        let targets = match settings.warm_start {
            WarmStart::Neighbour => continuation(previous, offset, settings.continuation_step_cm),
            WarmStart::Nominal => vec![offset],
        };
        previous = offset;
        let mut last = None;
        for target_cm in targets {
            let target = nominal_length + target_cm / 100.0;
            let result =
                find_controller(map, &from.1, &from.0.to_vector(), target, &settings.search);
            if settings.warm_start == WarmStart::Neighbour && result.converged {
                from = (Controller::from_vector(&result.u), result.state);
            }
            last = Some(result);
        }
        let Some(result) = last else { continue };
        let (mut record, _) = describe(
            map,
            format!("L{offset:+.0}"),
            offset,
            result.target_m,
            Controller::from_vector(&result.u),
            &result.state,
            &settings.fixed_point,
        );
        record.search = Some(summary(&result));
        out.push(record);
    }
    out
}

/// Runs the study from the nominal controller.
pub fn run_study(
    map: &StepMap,
    nominal: Controller,
    guess: &Section,
    settings: &StudySettings,
) -> Result<Study, String> {
    let settled = map
        .settle(guess, &nominal, settings.settle_steps)
        .map_err(|e| format!("the nominal controller fell from its guess: {e}"))?;
    let (mut nominal_record, fp) = describe(
        map,
        "nominal".into(),
        0.0,
        f64::NAN,
        nominal,
        &settled,
        &settings.fixed_point,
    );
    let nominal_length = nominal_record
        .step_length_m
        .filter(|_| fp.converged)
        .ok_or_else(|| format!("no nominal fixed point: {:?}", nominal_record.failure))?;
    nominal_record.target_step_length_m = nominal_length;
    nominal_record.step_length_error_cm = Some(0.0);
    // Outward from the nominal on each side; the two sides are independent.
    let mut below: Vec<f64> = settings
        .offsets_cm
        .iter()
        .copied()
        .filter(|o| *o < 0.0)
        .collect();
    below.sort_by(|a, b| b.total_cmp(a));
    let mut above: Vec<f64> = settings
        .offsets_cm
        .iter()
        .copied()
        .filter(|o| *o >= 0.0)
        .collect();
    above.sort_by(|a, b| a.total_cmp(b));
    let start = (nominal, fp.point);
    let (low, high) = rayon::join(
        || chain(map, nominal_length, start, &below, settings),
        || chain(map, nominal_length, start, &above, settings),
    );
    let mut controllers: Vec<ControllerRecord> = low.into_iter().chain(high).collect();
    controllers.sort_by(|a, b| a.offset_cm.total_cmp(&b.offset_cm));
    Ok(Study {
        params: map.model.params,
        servo: map.servo,
        settings: settings.clone(),
        nominal: nominal_record,
        controllers,
    })
}
