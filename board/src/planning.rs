//! Apex planning below the control tick's priority.
//!
//! The apex tick's [`DeferredPlanner`] posts the apex observation and pends
//! the planning interrupt, then the tick goes on with the controller it
//! had (the schedule's next, or u1). The planning interrupt, at the lowest
//! priority, runs the [`BoardNavigator`] (nearest node, A*) and posts the
//! plan; the next control tick adopts it if the robot is still in the
//! flight after that apex (no stance since), so the step's touchdown uses
//! it; otherwise it is dropped and counted. Unlike a host run, where the
//! plan is made inside the apex tick, the first milliseconds of the step's
//! flight (the search's time: docs/board.md) run the previous controller:
//! the swing controllers then retarget.

use canid_firmware::navigator::{ApexObservation, ApexPlanner};
use canid_firmware::planner::MAX_PLAN_STEPS;
use canid_firmware::schedule::ControllerSchedule;
use canid_firmware::BoardNavigator;
use canid_shared::ControllerId;
use core::cell::RefCell;
use critical_section::Mutex;
use stm32f4xx_hal::pac::Interrupt;

/// An apex to plan for: its number and what the firmware saw.
#[derive(Clone, Copy)]
struct Apex {
    number: u32,
    observation: ApexObservation,
}

/// A finished plan for apex `number`.
#[derive(Clone)]
pub struct Posted {
    /// The apex the plan was made at.
    pub number: u32,
    /// The controllers, one a step, from the step of that apex on.
    pub steps: heapless::Vec<ControllerId, MAX_PLAN_STEPS>,
}

/// The interrupt apex planning runs in (pended by the apex tick).
pub const PLANNING_INTERRUPT: Interrupt = Interrupt::EXTI0;

static APEX: Mutex<RefCell<Option<Apex>>> = Mutex::new(RefCell::new(None));
static PLAN: Mutex<RefCell<Option<Posted>>> = Mutex::new(RefCell::new(None));

/// The firmware's planner on the board: it only hands the apex on.
#[derive(Debug, Default)]
pub struct DeferredPlanner {
    /// Apexes seen.
    pub apexes: u32,
    /// Plans dropped because a stance began before they were ready.
    pub late_plans: u32,
}

impl ApexPlanner for DeferredPlanner {
    fn at_apex(&mut self, observation: &ApexObservation, _: &mut ControllerSchedule) -> bool {
        self.apexes = self.apexes.wrapping_add(1);
        let apex = Apex {
            number: self.apexes,
            observation: *observation,
        };
        critical_section::with(|cs| *APEX.borrow_ref_mut(cs) = Some(apex));
        cortex_m::peripheral::NVIC::pend(PLANNING_INTERRUPT);
        false
    }
}

/// The plan posted for apex `number`, if it is ready (taken).
pub fn take_plan() -> Option<Posted> {
    critical_section::with(|cs| PLAN.borrow_ref_mut(cs).take())
}

/// The planning interrupt's work: the latest apex, planned.
pub fn plan_latest(navigator: &mut BoardNavigator<'static>) {
    let Some(apex) = critical_section::with(|cs| APEX.borrow_ref_mut(cs).take()) else {
        return;
    };
    let mut schedule = ControllerSchedule::new();
    if !navigator.at_apex(&apex.observation, &mut schedule) {
        return;
    }
    let mut steps = heapless::Vec::new();
    while !schedule.is_empty() && !steps.is_full() {
        let _ = steps.push(schedule.next_step());
    }
    let posted = Posted {
        number: apex.number,
        steps,
    };
    critical_section::with(|cs| *PLAN.borrow_ref_mut(cs) = Some(posted));
}
