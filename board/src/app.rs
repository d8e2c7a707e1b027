//! Start-up and the interrupt handlers: CAN receive and SysTick (the
//! control tick, highest priority), EXTI0 (apex planning, lowest).

use crate::clock;
use crate::planning::{self, DeferredPlanner, PLANNING_INTERRUPT};
use bxcan::filter::Mask32;
use bxcan::{Fifo, Interrupt as CanInterrupt};
use canid_firmware::panel::{EmergencyStop, Panel, StatusLed};
use canid_firmware::{
    BoardNavigator, Firmware, FirmwareConfig, FirmwareNode, GaitPhase, NavigatorPolicy, PlanMode,
    Trigger,
};
use canid_shared::mesh_table::MeshTable;
use canid_shared::ControllerId;
use core::cell::RefCell;
use cortex_m::peripheral::scb::SystemHandler;
use cortex_m_rt::{entry, exception};
use critical_section::Mutex;
use static_cell::StaticCell;
use stm32f4xx_hal::pac::{self, interrupt, Interrupt};
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Config;

/// NVIC priorities (upper four bits; lower is more urgent).
const CONTROL_PRIORITY: u8 = 0x20;
const PLANNING_PRIORITY: u8 = 0xE0;

/// 1 Mbit/s from the 42 MHz APB1 clock: prescaler 3 (14 MHz), 1 + 11 + 2
/// time quanta (sample point 85.7%), SJW 1.
const BIT_TIMING_1MBIT: u32 = 0x001A_0002;

/// The committed mesh table, in flash.
static TABLE: &[u8] = include_bytes!("../../mesh-tables/tables/canid8.mesh");

/// The CAN peripheral, through `embedded_can::nb::Can`.
type Bus = bxcan::Can<stm32f4xx_hal::can::Can<pac::CAN1>>;

/// The emergency stop (the Discovery's user button B1 on PA0, high while
/// pressed; a robot wires a normally closed switch active low instead) and
/// the status LED (the green LD4 on PD12), through embedded-hal's pin
/// traits.
type BoardPanel = Panel<
    stm32f4xx_hal::gpio::PA0<stm32f4xx_hal::gpio::Input>,
    stm32f4xx_hal::gpio::PD12<stm32f4xx_hal::gpio::Output>,
>;

/// What the control priority owns.
struct Control {
    node: FirmwareNode<DeferredPlanner>,
    bus: Bus,
    panel: BoardPanel,
    /// The apex the last tick was after, and whether a stance began since.
    apex: u32,
    stance_since_apex: bool,
    /// Receive FIFO overruns (frames the peripheral lost).
    overruns: u32,
}

static CONTROL: Mutex<RefCell<Option<Control>>> = Mutex::new(RefCell::new(None));

/// The navigator (the planner is most of the RAM), built in place.
static NAVIGATOR: StaticCell<BoardNavigator<'static>> = StaticCell::new();

/// Handed to the planning interrupt once.
static FOR_PLANNING: Mutex<RefCell<Option<&'static mut BoardNavigator<'static>>>> =
    Mutex::new(RefCell::new(None));

impl Control {
    /// A plan that came in while the robot is still in the flight after its
    /// apex replaces the step's controller; a later one is dropped.
    fn adopt_ready_plan(&mut self) {
        let Some(plan) = planning::take_plan() else {
            return;
        };
        let planner = self.node.firmware.planner();
        if plan.number == planner.apexes && !self.stance_since_apex {
            let _ = self.node.firmware.adopt_plan(&plan.steps);
        } else {
            let late = &mut self.node.firmware.planner_mut().late_plans;
            *late = late.saturating_add(1);
        }
    }

    fn after_tick(&mut self) {
        let apexes = self.node.firmware.planner().apexes;
        if apexes != self.apex {
            self.apex = apexes;
            self.stance_since_apex = false;
        }
        if self.node.firmware.status().phase == GaitPhase::Stance {
            self.stance_since_apex = true;
        }
    }
}

fn with_control(f: impl FnOnce(&mut Control)) {
    critical_section::with(|cs| {
        if let Some(c) = CONTROL.borrow_ref_mut(cs).as_mut() {
            f(c);
        }
    });
}

#[entry]
fn main() -> ! {
    let (Some(dp), Some(mut cp)) = (pac::Peripherals::take(), cortex_m::Peripherals::take()) else {
        halt()
    };
    // 8 MHz crystal (the Discovery's ST-LINK clock), 168 MHz core, 42 MHz APB1.
    let mut rcc = dp
        .RCC
        .freeze(Config::hse(8.MHz()).sysclk(168.MHz()).pclk1(42.MHz()));
    let gpioa = dp.GPIOA.split(&mut rcc);
    let gpiod = dp.GPIOD.split(&mut rcc);
    let panel = Panel::new(
        EmergencyStop::active_high(gpioa.pa0.into_input()),
        StatusLed::new(gpiod.pd12.into_push_pull_output()),
    );
    let can = dp.CAN1.can((gpiod.pd1, gpiod.pd0), &mut rcc);
    let mut bus = bxcan::Can::builder(can)
        .set_bit_timing(BIT_TIMING_1MBIT)
        .enable();
    bus.modify_filters()
        .enable_bank(0, Fifo::Fifo0, Mask32::accept_all());
    bus.enable_interrupt(CanInterrupt::Fifo0MessagePending);

    // Without a valid table the firmware bounds on u1 and never plans.
    if let Ok(table) = MeshTable::parse(TABLE) {
        let navigator = NAVIGATOR
            .init_with(|| BoardNavigator::new(table, NavigatorPolicy::default(), PlanMode::Replan));
        critical_section::with(|cs| *FOR_PLANNING.borrow_ref_mut(cs) = Some(navigator));
    }
    let mut firmware =
        Firmware::with_planner(&FirmwareConfig::default(), DeferredPlanner::default());
    firmware.start_at_apex(ControllerId::PRIMARY);
    let control = Control {
        node: FirmwareNode::new(firmware),
        bus,
        panel,
        apex: 0,
        stance_since_apex: false,
        overruns: 0,
    };
    critical_section::with(|cs| *CONTROL.borrow_ref_mut(cs) = Some(control));

    clock::start(&mut cp.SYST);
    enable_interrupts(&mut cp);
    loop {
        cortex_m::asm::wfi();
    }
}

/// Priorities, then the interrupts on.
#[allow(unsafe_code)]
fn enable_interrupts(cp: &mut cortex_m::Peripherals) {
    // SAFETY: set before the interrupts are unmasked; the handlers at the
    // control priority share `CONTROL` only through critical sections, and
    // the planning handler owns the navigator alone.
    unsafe {
        cp.SCB
            .set_priority(SystemHandler::SysTick, CONTROL_PRIORITY);
        cp.NVIC.set_priority(Interrupt::CAN1_RX0, CONTROL_PRIORITY);
        cp.NVIC.set_priority(PLANNING_INTERRUPT, PLANNING_PRIORITY);
        cortex_m::peripheral::NVIC::unmask(Interrupt::CAN1_RX0);
        cortex_m::peripheral::NVIC::unmask(PLANNING_INTERRUPT);
    }
}

/// Every received frame; the Imu frame runs the control tick.
#[interrupt]
fn CAN1_RX0() {
    with_control(|c| loop {
        match c.bus.receive() {
            Ok(frame) => {
                c.adopt_ready_plan();
                c.panel.before_tick(&mut c.node);
                c.node.handle_frame(&frame, clock::now_us(), &mut c.bus);
                c.after_tick();
            }
            Err(nb::Error::Other(_)) => c.overruns = c.overruns.saturating_add(1),
            Err(nb::Error::WouldBlock) => break,
        }
    });
}

/// The clock, the fallback timer's ticks when no Imu frame came, and the
/// status LED (here, so it blinks when no frame comes).
#[exception]
fn SysTick() {
    clock::period_elapsed();
    with_control(|c| {
        let now = clock::now_us();
        if c.node.cycles() > 0 && c.node.timer_due_at().is_some_and(|due| due <= now) {
            c.adopt_ready_plan();
            c.panel.before_tick(&mut c.node);
            c.node.control_tick(Trigger::Timer, now, &mut c.bus);
            c.after_tick();
        }
        c.panel.show(&c.node, now);
    });
}

/// Apex planning, below the control tick.
#[interrupt]
fn EXTI0() {
    static mut NAVIGATOR_HERE: Option<&'static mut BoardNavigator<'static>> = None;
    if NAVIGATOR_HERE.is_none() {
        *NAVIGATOR_HERE = critical_section::with(|cs| FOR_PLANNING.borrow_ref_mut(cs).take());
    }
    if let Some(navigator) = NAVIGATOR_HERE.as_deref_mut() {
        planning::plan_latest(navigator);
    }
}

/// Nothing to run: wait (the motor drivers go to zero torque when the
/// commands stop).
fn halt() -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}

/// A panic (a bug: nothing here panics on any input) stops the firmware;
/// the drivers' command timeout leaves the motors at zero torque.
#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    cortex_m::interrupt::disable();
    halt()
}
