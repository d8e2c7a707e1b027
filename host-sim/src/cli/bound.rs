//! `bound`: the firmware in closed loop with the plant from the u1 limit
//! cycle, a table row per step, and the run's files.

use super::{usage_error, Outcome, COMMITTED_TABLE};
use canid_firmware::capacity::PlannerCapacity;
use canid_firmware::schedule::SCHEDULE_CAPACITY;
use canid_firmware::FirmwareConfig;
use canid_firmware_host::arguments::{parse_controller, parse_planner_nodes, parse_time_scale};
use canid_firmware_host::{configured_firmware, navigator_with, plan_mode, workspace_file};
use canid_host_sim::animation::{parse_speed, unfinished_touchdowns, write_animation, Fall, Run};
use canid_host_sim::arguments::{parse_gap, parse_window};
use canid_host_sim::can::{CanLink, Timing};
use canid_host_sim::closed_loop::TickSample;
use canid_host_sim::closed_loop::{com_position, com_velocity, ClosedLoop, StepRecord};
use canid_host_sim::faults::{Direction, Fault, FaultyLink};
use canid_host_sim::files::load_table;
use canid_host_sim::interrupt::{Interrupt, Signal};
use canid_host_sim::link::{FirmwareClock, FirmwareLink, InProcess, LinkError};
use canid_host_sim::output::plot_run;
use canid_host_sim::panel::host_panel;
use canid_host_sim::plant_spec::{self, PlantSpec};
use canid_host_sim::run_files::RunFiles;
use canid_host_sim::{cycles, SimError};
use canid_plant::{Failure, Gap, Leg, Model, Terrain};
use canid_shared::ControllerId;
use std::path::PathBuf;

/// The `bound` command's arguments.
#[derive(clap::Args)]
pub struct BoundArgs {
    /// Number of apex-to-apex steps, at most 10000. A step is about 0.25 s
    /// simulated and 150 KB of trajectory.csv and bus.log, which are written
    /// as the run goes (10000 steps: about 1.5 GB); the plot shows the
    /// first 60 s.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=MAX_STEPS))]
    steps: u32,
    /// Output directory.
    #[arg(long, default_value = "runs/bound")]
    out: PathBuf,
    /// A gap ahead: X_NEAR:WIDTH in metres, X_NEAR measured from the front toe
    /// at the start apex (repeatable).
    #[arg(long, value_parser = parse_gap, allow_hyphen_values = true)]
    gap: Vec<(f64, f64)>,
    /// Controllers for the first steps, comma separated (u1, rl+5, rl-5,
    /// fl+5, fl-5, f+2, f-2, fl+10; at most 65); u1 afterwards. With --gap,
    /// the firmware does not plan: the run shows what this sequence does at
    /// the gap. In-process only (with --can, give it to canid-firmware-host).
    #[arg(long, value_delimiter = ',', value_parser = parse_controller, conflicts_with = "can")]
    plan: Vec<ControllerId>,
    /// The limit-cycle file to start from.
    #[arg(long, default_value_os_t = workspace_file(cycles::DEFAULT_PATH))]
    limit_cycles: PathBuf,
    /// The mesh table the firmware plans with when a gap is ahead.
    /// In-process only (with --can, give it to canid-firmware-host).
    #[arg(long, default_value_os_t = workspace_file(COMMITTED_TABLE), conflicts_with_all = ["can", "plan"])]
    mesh: PathBuf,
    /// Plan once when the gap comes into view and run the plan open loop
    /// (the paper's way) instead of replanning at the apexes. In-process
    /// only (with --can, give it to canid-firmware-host).
    #[arg(long, conflicts_with_all = ["can", "plan"])]
    open_loop: bool,
    /// The firmware planner's search memory, nodes (256 .. 16384, a power
    /// of two): 16384 as the host firmware, 2048 as the board's. In-process
    /// only.
    #[arg(long, default_value = "16384", value_parser = parse_planner_nodes, conflicts_with_all = ["can", "plan"])]
    planner_nodes: PlannerCapacity,
    /// Run the firmware as another process over this SocketCAN interface
    /// (start `canid-firmware-host --can IFACE` first) instead of in-process.
    #[arg(long, value_name = "IFACE")]
    can: Option<String>,
    /// Timing over CAN: lockstep (deterministic, the in-process run
    /// frame for frame) or realtime (both sides on their own 1 kHz clocks).
    #[arg(long, value_enum, default_value_t = Timing::Lockstep, requires = "can")]
    timing: Timing,
    /// Lockstep over CAN: give up when the firmware has not answered a
    /// tick for this long, ms.
    #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(1..=600_000))]
    answer_timeout_ms: u64,
    /// Real time slowed down by this factor (0 < S <= 1; canid-firmware
    /// needs the same): for machines that cannot simulate in real time,
    /// such as the emulated CPU of scripts/vm-test.
    #[arg(long, default_value_t = 1.0, value_parser = parse_time_scale)]
    time_scale: f64,
    /// Inject a link fault: KIND[:MESSAGE]@START_MS+DURATION_MS[:DIRECTION],
    /// KIND one of drop, delay=MS, duplicate, corrupt, replay (the frame
    /// 100 ms old), replay=N (the frame N = 1..15 of its periods old),
    /// unknown, silence; times in ms, up to three decimals (e.g.
    /// silence@1000+20, delay=3:MotorCommand@500+20:to-drivers). Repeatable:
    /// the faults act together, in series in the order given. In-process,
    /// the firmware then runs on the simulated clock with its real-time
    /// watchdog timer; over CAN only with --timing realtime (the lockstep
    /// firmware's clock is the count of sensor cycles, which a fault stops
    /// or skews).
    #[arg(long, value_parser = parse_fault_syntax)]
    fault: Vec<String>,
    /// Which way the faults that name no DIRECTION act.
    #[arg(long, value_enum, default_value_t = Direction::ToFirmware, requires = "fault")]
    fault_direction: Direction,
    /// Press the board's emergency stop during START_MS+DURATION_MS of
    /// simulated time (repeatable; e.g. 1000+50): the firmware commands
    /// the safe state (zero torque) while it is pressed and controls again
    /// after. In-process only.
    #[arg(long, value_name = "START_MS+DURATION_MS", value_parser = parse_window, conflicts_with = "can")]
    estop: Vec<(u64, u64)>,
    /// A plant that differs from the firmware's model (TOML: latency_ms,
    /// command_latency_ms, friction_mu, seed; tables [params] (ModelParams
    /// fields, absolute), [scale] (factors on them), [noise] (per sensor
    /// signal: std, bias), [motor] (per joint: torque_limit, bandwidth_hz);
    /// docs/robustness.md). The firmware keeps its nominal model.
    #[arg(long, value_name = "FILE")]
    plant: Option<PathBuf>,
    /// A plant key set over the file (repeatable): latency_ms=2,
    /// friction_mu=0.6, k1=3000 (a ModelParams field), noise.hip_height.std=0.002,
    /// motor.spine.bandwidth_hz=80.
    #[arg(long, value_name = "KEY=VALUE")]
    plant_set: Vec<String>,
    /// A factor on a ModelParams field of the plant (repeatable): m2=1.1.
    #[arg(long, value_name = "KEY=FACTOR")]
    plant_scale: Vec<String>,
    /// The loop delay the firmware is told, ms (0 to 50; FirmwareConfig's
    /// loop_latency): above 0 it lowers its spine and swing-leg gains for
    /// it. Usually the plant's latency_ms plus command_latency_ms. 0 (the
    /// default) runs the paper's gains. In-process only.
    #[arg(long, value_name = "MS", default_value_t = 0.0, value_parser = parse_firmware_latency, conflicts_with = "can")]
    firmware_latency_ms: f64,
    /// Do not write the animation bound.gif.
    #[arg(long)]
    no_animation: bool,
    /// Playback speed of bound.gif: 1 is real time (30 frames per
    /// simulated second), 0.25 four times slower (0.01 to 100). The GIF
    /// holds at most 60 s of playback.
    #[arg(
        long,
        default_value_t = 1.0,
        value_parser = parse_speed,
        allow_hyphen_values = true,
        conflicts_with = "no_animation"
    )]
    animation_speed: f64,
}

/// The most steps a run takes (see `--steps`).
const MAX_STEPS: i64 = 10_000;

/// The plot shows at most this many control ticks (60 s).
const PLOT_TICKS: usize = 60_000;

/// A fault's syntax, in either direction (which messages it may name
/// depends on --fault-direction, checked once both are known).
fn parse_fault_syntax(s: &str) -> Result<String, String> {
    match Fault::parse(s, Direction::ToFirmware) {
        Ok(_) => Ok(s.to_string()),
        Err(e) => Fault::parse(s, Direction::ToDrivers)
            .map(|_| s.to_string())
            .map_err(|_| e),
    }
}

fn print_row(model: &Model, index: usize, s: &StepRecord) {
    let com = com_position(model, &s.end);
    let v = com_velocity(model, &s.end);
    let foothold = |leg: Leg| {
        s.footholds
            .iter()
            .find(|f| f.leg == leg)
            .map(|f| format!("{:.3}", f.position[0]))
            .unwrap_or_else(|| "-".into())
    };
    canid_host_sim::say!(
        "{:>4} {:>8.4} {:>6} {:>9.4} {:>8.4} {:>8.4} {:>9} {:>9} {:>6.2}",
        index + 1,
        s.end_time,
        s.controller.name(),
        com[1],
        v[0],
        s.hip_advance(),
        foothold(Leg::Rear),
        foothold(Leg::Front),
        s.max_friction_ratio,
    );
}

/// Runs `bound`.
pub fn run(a: BoundArgs) -> Result<Outcome, SimError> {
    let faults = checked_faults(&a);
    let plant = plant_of(&a)?;
    // SIGINT and SIGTERM stop the run between steps, the partial run
    // written (without the handlers they would kill it as before).
    let interrupt = Interrupt::install().ok();
    let start = cycles::load_fixed_point(&a.limit_cycles, "u1")?;
    let model = Model::new(plant.params);
    let start_state = start.to_state(0.0);
    let front_toe_x = model.toe_position(Leg::Front, &canid_plant::model::split(&start_state).0)[0];
    let terrain = Terrain::with_gaps(
        a.gap
            .iter()
            .map(|(x_near, width)| Gap {
                start: front_toe_x + x_near,
                width: *width,
            })
            .collect(),
    );
    let link = firmware_link(&a, faults)?;
    let mut files = RunFiles::create(&a.out, a.can.as_deref().unwrap_or("loopback"))?;
    if !a.no_animation {
        files = files.with_animation()?;
    }
    // The planner's mode is named only where this process plans.
    let plans_here = a.can.is_none() && a.plan.is_empty();
    let title = run_title(&a.gap, a.open_loop, plans_here);
    let config = plant.sim_config();
    let mut cl = ClosedLoop::with_link(model.clone(), terrain.clone(), config, &start, link)
        .with_effects(plant.effects.clone())
        .with_trajectory()
        .with_bus_log()
        .with_ledger();
    if plant != PlantSpec::default() {
        canid_host_sim::say!("{}", describe_plant(&plant));
    }
    for g in terrain.gaps() {
        canid_host_sim::say!(
            "gap from x = {:.3} m to {:.3} m (front toe starts at {front_toe_x:.3} m)",
            g.start,
            g.end()
        );
    }
    if terrain.gaps().len() < a.gap.len() {
        canid_host_sim::say!(
            "({} gaps given; those that touch or overlap are one hole)",
            a.gap.len()
        );
    }
    let wall = std::time::Instant::now();
    let stepped = run_steps(&mut cl, &model, a.steps, &mut files, interrupt.as_ref())?;
    // The wall time includes the writer's: the files are complete here.
    let streamed = match stepped.write_error {
        Some(e) => Err(e),
        None => files.finish_streams(),
    };
    let wall_s = wall.elapsed().as_secs_f64();
    report(&mut cl, wall_s);
    if !a.estop.is_empty() {
        report_panel(&mut cl);
    }
    let unfinished = match stepped.fell {
        Some(_) => unfinished_touchdowns(&cl),
        None => Vec::new(),
    };
    let written = streamed.and_then(|paths| {
        write_outputs(
            &files,
            paths,
            &Run {
                model: &model,
                samples: &stepped.plotted,
                steps: &stepped.records,
                unfinished_touchdowns: &unfinished,
                terrain: &terrain,
                fall: stepped.fell.as_ref(),
                title: &title,
            },
            a.animation_speed,
        )
    });
    // A signal while the outputs were drawn: they are complete, and the
    // status still says the run was interrupted.
    let signal = stepped
        .interrupted
        .or_else(|| interrupt.as_ref().and_then(Interrupt::received));
    match (stepped.fell.is_some(), signal, written) {
        (true, _, written) => Ok(Outcome::Fell(written.err())),
        (false, Some(signal), written) => {
            if stepped.interrupted.is_none() {
                canid_host_sim::say!("interrupted by {} while writing the outputs", signal.name);
            }
            Ok(Outcome::Interrupted(signal, written.err()))
        }
        (false, None, written) => written.map(|_| Outcome::Completed),
    }
}

/// The plant of `--plant`, `--plant-set` and `--plant-scale` (a bad key
/// or value is a usage error, naming the key).
fn plant_of(a: &BoundArgs) -> Result<PlantSpec, SimError> {
    let mut doc = match &a.plant_file_text()? {
        Some(text) => plant_spec::parse_document(text),
        None => Ok(toml::Table::new()),
    }
    .unwrap_or_else(|e| usage_error(format!("--plant: {e}")));
    for s in &a.plant_set {
        plant_spec::apply_setting(&mut doc, s)
            .unwrap_or_else(|e| usage_error(format!("--plant-set {e}")));
    }
    for s in &a.plant_scale {
        plant_spec::apply_scale(&mut doc, s)
            .unwrap_or_else(|e| usage_error(format!("--plant-scale {e}")));
    }
    let plant = plant_spec::interpret(&doc).unwrap_or_else(|e| usage_error(format!("plant: {e}")));
    Ok(plant)
}

impl BoundArgs {
    /// The `--plant` file's text, if one is given (at most 1 MB).
    fn plant_file_text(&self) -> Result<Option<String>, SimError> {
        let Some(path) = &self.plant else {
            return Ok(None);
        };
        let read = |source| SimError::Read {
            path: path.clone(),
            source,
            hint: "",
        };
        let bytes = canid_firmware_host::read_bounded(path, 1 << 20).map_err(read)?;
        String::from_utf8(bytes)
            .map(Some)
            .map_err(|_| SimError::Format {
                path: path.clone(),
                message: "not a plant file: not UTF-8 text".into(),
            })
    }
}

/// One line on how the plant differs from the firmware's model.
fn describe_plant(plant: &PlantSpec) -> String {
    let nominal = canid_shared::ModelParams::CANID;
    let mut parts = Vec::new();
    if let (Ok(a), Ok(b)) = (
        toml::Table::try_from(plant.params),
        toml::Table::try_from(nominal),
    ) {
        for (key, value) in &a {
            if b.get(key) != Some(value) {
                let (x, y) = (value.as_float(), b.get(key).and_then(|v| v.as_float()));
                if let (Some(x), Some(y)) = (x, y) {
                    let ratio = if y != 0.0 {
                        format!(" (x{:.3})", x / y)
                    } else {
                        String::new()
                    };
                    parts.push(format!("{key} {x}{ratio}"));
                }
            }
        }
    }
    let fx = &plant.effects;
    if fx.sensor_latency_us > 0 || fx.command_latency_us > 0 {
        parts.push(format!(
            "latency {} ms to the firmware, {} ms to the joints",
            fx.sensor_latency_us as f64 / 1000.0,
            fx.command_latency_us as f64 / 1000.0
        ));
    }
    if let Some(mu) = plant.friction_mu {
        parts.push(format!("friction mu {mu}"));
    }
    if fx.noise.is_active() {
        parts.push(format!("sensor noise (seed {})", fx.noise.seed));
    }
    for (joint, m) in canid_host_sim::effects::JOINTS.iter().zip(&fx.motors) {
        if m.torque_limit.is_finite() || m.bandwidth_hz.is_some() {
            parts.push(format!(
                "{joint} motor {} N m, {}",
                m.torque_limit,
                m.bandwidth_hz
                    .map_or("at once".into(), |f| format!("{f} Hz"))
            ));
        }
    }
    format!("plant unlike the firmware's model: {}", parts.join("; "))
}

/// The `--fault`s of `a` parsed for their directions, after the checks that
/// need more than one argument (usage errors exit here).
fn checked_faults(a: &BoundArgs) -> Vec<Fault> {
    let faults: Vec<Fault> = a
        .fault
        .iter()
        .map(|f| match Fault::parse(f, a.fault_direction) {
            Ok(f) => f,
            Err(e) => usage_error(format!("--fault {e}")),
        })
        .collect();
    if !faults.is_empty() && a.can.is_some() && a.timing == Timing::Lockstep {
        usage_error(
            "--fault over --can needs --timing realtime: the lockstep firmware's clock is the count of sensor cycles, which a fault stops or skews",
        );
    }
    if a.plan.len() > SCHEDULE_CAPACITY + 1 {
        usage_error(format!(
            "--plan: {} controllers, at most {} (the first step and a schedule of {SCHEDULE_CAPACITY})",
            a.plan.len(),
            SCHEDULE_CAPACITY + 1
        ));
    }
    faults
}

/// The firmware the run talks to: another process over `--can`, or the
/// firmware in this process (with the navigator when there is a gap to
/// plan for), behind the faults if any are given.
fn firmware_link(a: &BoundArgs, faults: Vec<Fault>) -> Result<Box<dyn FirmwareLink>, SimError> {
    if let Some(interface) = &a.can {
        canid_host_sim::say!(
            "firmware over CAN on {interface}, {} timing (canid-firmware-host runs there with its own --plan, --mesh and --open-loop)",
            match a.timing {
                Timing::Lockstep => "lockstep",
                Timing::Realtime => "real-time",
            }
        );
        let link = CanLink::open(
            interface,
            a.timing,
            std::time::Duration::from_millis(a.answer_timeout_ms),
            a.time_scale,
        )?;
        return Ok(if faults.is_empty() {
            Box::new(link)
        } else {
            Box::new(FaultyLink::with_faults(link, faults))
        });
    }
    // The table is read and checked with or without a gap: a table that is
    // given and refused is refused now, not first when a gap comes.
    let table = if a.plan.is_empty() {
        Some(load_table(&a.mesh)?)
    } else {
        None
    };
    let navigator = match table {
        _ if a.gap.is_empty() => None,
        None => {
            // A plan of the user's own over the terrain: the navigator
            // would replace it at the first apex with a gap in range.
            canid_host_sim::say!("running --plan over the terrain (no planning)");
            None
        }
        Some(table) => {
            canid_host_sim::say!(
                "planning with {} ({} nodes, {} controllers), {}",
                a.mesh.display(),
                table.node_count(),
                table.controller_set().name(),
                if a.open_loop {
                    "open loop (plan once)"
                } else {
                    "replanning at the apexes"
                }
            );
            Some(navigator_with(
                table,
                canid_firmware::NavigatorPolicy::default(),
                plan_mode(a.open_loop),
                a.planner_nodes,
            ))
        }
    };
    let config = FirmwareConfig {
        loop_latency: a.firmware_latency_ms * 1e-3,
        ..FirmwareConfig::default()
    };
    let firmware = match configured_firmware(&config, &a.plan, navigator) {
        Ok(f) => f,
        Err(e) => usage_error(format!("--plan: {} controllers: {e}", a.plan.len())),
    };
    let panel = host_panel(a.estop.clone());
    Ok(if faults.is_empty() {
        Box::new(InProcess::new(firmware).with_panel(panel))
    } else {
        Box::new(FaultyLink::with_faults(
            InProcess::with_clock(firmware, FirmwareClock::Simulated).with_panel(panel),
            faults,
        ))
    })
}

/// What the steps of a run left: their records, the ticks for the plot,
/// the fall or the signal that ended it and the first failed write.
struct Stepped {
    records: Vec<StepRecord>,
    plotted: Vec<TickSample>,
    fell: Option<Fall>,
    interrupted: Option<Signal>,
    write_error: Option<SimError>,
}

/// Runs up to `steps` steps, printing a row each and streaming what each
/// logged to `files`, until the robot falls or `interrupt` has seen a
/// signal (checked before each step). A lost link is an error.
fn run_steps(
    cl: &mut ClosedLoop,
    model: &Model,
    steps: u32,
    files: &mut RunFiles,
    interrupt: Option<&Interrupt>,
) -> Result<Stepped, SimError> {
    canid_host_sim::say!(
        "{:>4} {:>8} {:>6} {:>9} {:>8} {:>8} {:>9} {:>9} {:>6}",
        "step",
        "t_apex s",
        "ctrl",
        "apex y m",
        "vx m/s",
        "step m",
        "rear x m",
        "front x m",
        "|fx/fy|"
    );
    let mut out = Stepped {
        records: Vec::new(),
        plotted: Vec::new(),
        fell: None,
        interrupted: None,
        write_error: None,
    };
    for k in 0..steps as usize {
        if let Some(signal) = interrupt.and_then(Interrupt::received) {
            canid_host_sim::say!(
                "step {}: interrupted by {} at t = {:.4} s: writing the partial run (a second signal ends it at once)",
                k + 1,
                signal.name,
                cl.sim.state.time
            );
            out.interrupted = Some(signal);
            break;
        }
        let step = cl.run_step();
        // What the step logged goes to the files now (until a write
        // fails: the run goes on, its result is still the exit status), and
        // to the plot while it has room.
        let ticks = cl
            .trajectory
            .as_mut()
            .map(std::mem::take)
            .unwrap_or_default();
        let frames = cl.bus_log.as_mut().map(std::mem::take).unwrap_or_default();
        let room = PLOT_TICKS.saturating_sub(out.plotted.len());
        out.plotted.extend(ticks.iter().take(room));
        if out.write_error.is_none() {
            out.write_error = files.append(ticks, frames).err();
        }
        match step {
            Ok(s) => {
                print_row(model, k, &s);
                out.records.push(s);
            }
            Err(Failure::LinkLost) => {
                canid_host_sim::say!(
                    "step {}: link lost at t = {:.4} s",
                    k + 1,
                    cl.sim.state.time
                );
                let e = cl
                    .link_error
                    .take()
                    .unwrap_or(LinkError::Transport("no reason given".into()));
                return Err(SimError::Link(e));
            }
            Err(failure) => {
                canid_host_sim::say!(
                    "step {}: FELL at t = {:.4} s: {failure}",
                    k + 1,
                    cl.sim.state.time
                );
                out.fell = Some(Fall::of(cl, &failure));
                break;
            }
        }
    }
    Ok(out)
}

/// What the emergency stop did, and what the status LED showed.
fn report_panel(cl: &mut ClosedLoop) {
    let changes = cl.panel().map_or(0, |p| p.led.pin().levels.len());
    if let Some(f) = cl.firmware() {
        let status = f.status();
        canid_host_sim::say!(
            "emergency stop: {} ticks in the safe state for it ({} safe-state ticks in all); status LED: {changes} changes",
            status.emergency_stop_ticks,
            status.safe_ticks
        );
    }
}

/// The run's summary lines: the link's counters, the navigator's, and the
/// real-time factor over `wall_s`.
fn report(cl: &mut ClosedLoop, wall_s: f64) {
    report_link(cl);
    if let Some(nav) = cl.firmware().and_then(|f| f.planner().0.as_deref()) {
        let st = nav.stats();
        canid_host_sim::say!(
            "navigator: {} plan{} ({} by the fallback planner, {} across the first of two gaps only), {} searches without a plan ({} of them ran on the plan in hand), {} apexes too far from a node to search again, {} apexes off the mesh after a gap (u1, no steering){}",
            st.plans,
            if st.plans == 1 { "" } else { "s" },
            st.fallback_plans,
            st.first_gap_only_plans,
            st.no_plans,
            st.kept_after_failed_search,
            st.kept_far_from_node,
            st.off_mesh_recoveries,
            st.last_failure
                .map(|f| format!(" (last: {f})"))
                .unwrap_or_default()
        );
    }
    report_energy(cl);
    report_friction(cl);
    let sim_s = cl.sim.state.time;
    let (accepted, rejected, evaluations) = cl.sim.integrator_stats();
    canid_host_sim::say!(
        "simulated {sim_s:.3} s in {wall_s:.3} s wall: {:.0}x real time ({accepted} steps, {rejected} rejected, {evaluations} model evaluations, with per-tick logging)",
        sim_s / wall_s.max(1e-9)
    );
}

/// The energy ledger of the run in one line: the mechanical energy at the
/// start (the linkages settled) and at the end, the motors' and the 4-bar's
/// work, what the dampers and the ground took, and what remains of the
/// balance (the integrator's error in energy).
fn report_energy(cl: &ClosedLoop) {
    let Some(ledger) = cl.sim.state.ledger else {
        return;
    };
    let end = cl.sim.mechanical_energy();
    let residual = ledger.residual(end);
    canid_host_sim::say!(
        "energy: {:.3} J at the start, {end:.3} J at the end; motors {:+.3} J, 4-bar retraction {:+.3} J, dissipated {:.3} J (dampers {:.3} J, ground {:.3} J); residual {residual:+.2e} J ({:.1e} of the flows)",
        ledger.start_energy,
        ledger.motors,
        ledger.retraction,
        ledger.dissipated(),
        ledger.damped,
        ledger.released,
        residual.abs() / ledger.flows().max(f64::MIN_POSITIVE)
    );
}

/// With Coulomb friction on, how much the toes slid: the slips begun, how
/// far the footholds moved in those that ended, and what friction took.
fn report_friction(cl: &ClosedLoop) {
    let Some(mu) = cl.sim.config.friction_mu else {
        return;
    };
    let state = &cl.sim.state;
    canid_host_sim::say!(
        "friction: mu = {mu}: {} slips, footholds moved {:.4} m in all; friction took {:.3} J; largest event burst {}",
        state.slip_count,
        state.slip_distance,
        state.ledger.map_or(0.0, |l| l.friction),
        state.largest_event_burst
    );
}

/// The run's name on the animation's frames (with the planning mode when
/// `plans_here`).
fn run_title(gaps: &[(f64, f64)], open_loop: bool, plans_here: bool) -> String {
    let mut title = String::from("canid bound");
    for (x_near, width) in gaps {
        title.push_str(&format!(", gap {x_near}:{width}"));
    }
    if !gaps.is_empty() && plans_here {
        title.push_str(if open_loop {
            ", open loop"
        } else {
            ", replanning"
        });
    }
    title
}

/// Once the streamed files are written (at `paths`), draws the plot (of the
/// plotted ticks and the steps within them) and the animation (of the same).
fn write_outputs(
    files: &RunFiles,
    (csv_path, log_path): (PathBuf, PathBuf),
    run: &Run,
    speed: f64,
) -> Result<(), SimError> {
    let png_path = files.png.clone();
    let gif_path = files.gif.clone();
    canid_host_sim::say!("wrote {} (candump -l format)", log_path.display());
    let end = run.samples.last().map_or(0.0, |t| t.time);
    let steps: Vec<StepRecord> = run
        .steps
        .iter()
        .filter(|r| r.start_time <= end)
        .cloned()
        .collect();
    plot_run(&png_path, run.model, run.samples, &steps, run.terrain)?;
    canid_host_sim::say!("wrote {} and {}", csv_path.display(), png_path.display());
    if let Some(gif_path) = gif_path {
        // A fall past the plotted ticks is not shown.
        let fall = run.fall.filter(|f| f.time <= end + 0.01);
        let wall = std::time::Instant::now();
        let w = write_animation(
            &gif_path,
            &Run {
                steps: &steps,
                fall,
                ..*run
            },
            speed,
        )?;
        let bytes = std::fs::metadata(&gif_path).map_or(0, |m| m.len());
        canid_host_sim::say!(
            "wrote {} ({} frames, {:.3} s simulated, {:.2} s of playback, {} KB) in {:.3} s",
            gif_path.display(),
            w.frames,
            w.simulated_s,
            w.duration_s,
            bytes / 1000,
            wall.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

fn report_link(cl: &mut ClosedLoop) {
    let d = cl.drivers.link_stats();
    canid_host_sim::say!(
        "drivers: {} frames accepted, {} refused ({} unknown id, {} bad length, {} bad CRC, {} bad value, {} repeated, {} early, {} out of sequence), {} lost; {} ticks without a fresh command (zero torque), {} safe-state commands",
        d.accepted,
        d.rejected(),
        d.unknown_id.saturating_add(d.foreign_format),
        d.bad_length,
        d.bad_crc,
        d.bad_value,
        d.repeated,
        d.early,
        d.out_of_sequence,
        d.lost,
        cl.drivers.stats.safe_ticks,
        cl.drivers.stats.firmware_safe_commands
    );
    if let Some(r) = cl.link_report() {
        canid_host_sim::say!("{r}");
    }
    if let Some(node) = cl.firmware_node() {
        let l = node.link_stats();
        let n = node.stats();
        canid_host_sim::say!(
            "firmware: {} frames accepted, {} refused ({} repeated, {} early, {} out of sequence), {} lost; {} cycle ticks, {} contact-event ticks, {} safe-state ticks (at most {} us after the last valid frame), {} commands from stale data, {} ticks with a torque limited to +-{} N m, {} ticks with a terrain report not a number, {} ticks whose TerrainBeyond did not pair with TerrainAhead",
            l.accepted,
            l.rejected(),
            l.repeated,
            l.early,
            l.out_of_sequence,
            l.lost,
            n.cycle_ticks,
            n.event_ticks,
            node.firmware.status().safe_ticks,
            n.max_safe_latency_us,
            n.stale_commands,
            node.firmware.status().saturated_ticks,
            canid_shared::protocol::MAX_TORQUE,
            node.firmware.status().bad_terrain,
            node.firmware.status().unpaired_terrain
        );
    }
}

/// `--firmware-latency-ms`: a number of ms from 0 to 50.
fn parse_firmware_latency(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (0.0..=plant_spec::MAX_LATENCY_MS).contains(&v) => Ok(v),
        _ => Err(format!(
            "{s:?} is not a latency from 0 to {} ms",
            plant_spec::MAX_LATENCY_MS
        )),
    }
}
