//! Adaptive Dormand-Prince 5(4) integration with dense output and exact
//! location of guard crossings.
//!
//! Hybrid-system events are expressed as *guards*: functions of time and
//! state that stay non-negative while the current mode holds (toe height in flight,
//! vertical ground force in stance, ...). After every accepted step the guards
//! are evaluated; any that went negative is located on the step's continuous
//! extension (Hairer's 4th-order dense output) by the Illinois method to
//! [`EVENT_TIME_TOLERANCE`], and the earliest crossing ends the integration.
//! A guard that is already negative at the start fires at the start.
//!
//! The systems are non-autonomous, `y' = f(t, y)`: the 4-bar linkage moves
//! a leg spring's rest length along a given path in time. A
//! [`StepObserver`] sees every accepted step's continuous extension (the
//! energy ledger integrates its powers over it); the integration itself
//! never depends on it.

/// How precisely an event time is located, s.
pub const EVENT_TIME_TOLERANCE: f64 = 1e-12;

/// Error tolerances and step limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance per component.
    pub relative: f64,
    /// Absolute tolerance per component.
    pub absolute: f64,
    /// Largest step, s.
    pub max_step: f64,
    /// Smallest step before giving up, s.
    pub min_step: f64,
}

/// The step-size controllers' safety factor: a new step is this share of
/// the one the error estimate asks for. Below 1 it also bounds every
/// rejection's shrink: an error just over 1 asks for a step just under the
/// last, so a factor of 1 would let rejections creep on (a `bound` run
/// with ROS34PW2's controller at 1.0 did not finish: docs/performance.md,
/// "Tried and not kept"), where with this one each rejection cuts the step
/// by a tenth at least and a run of them reaches `min_step` and fails.
pub(crate) const SAFETY: f64 = 0.9;
const _: () = assert!(
    SAFETY > 0.0 && SAFETY < 1.0,
    "rejections must shrink the step"
);

/// What the step-size controller makes of a trial step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// Take the step; the next one is sized from its error.
    Accept,
    /// Try again with the shorter step now set.
    Retry,
    /// The step would fall below the smallest: give up.
    Fail,
}

/// The step-size control both integrators share: the next trial step, and
/// what a trial's scaled error norm makes of it (the standard controller,
/// Hairer, Norsett, Wanner I, II.4: safety [`SAFETY`], growth within
/// [0.2, 5]).
#[derive(Debug, Clone)]
pub(crate) struct StepSizeController {
    /// Tolerances in use.
    pub tolerances: Tolerances,
    step: f64,
    /// Accepted steps so far.
    pub accepted: u64,
    /// Rejected steps so far.
    pub rejected: u64,
}

impl StepSizeController {
    /// A controller whose first trial step is `first_step` seconds.
    pub fn new(tolerances: Tolerances, first_step: f64) -> Self {
        StepSizeController {
            tolerances,
            step: first_step,
            accepted: 0,
            rejected: 0,
        }
    }

    /// The next trial step from `t` towards `t_end`, and the time that
    /// remains: it lands exactly on `t_end` rather than leave a sliver.
    pub fn trial(&self, t: f64, t_end: f64) -> (f64, f64) {
        let remaining = t_end - t;
        let mut h = self.step.min(self.tolerances.max_step);
        if h >= remaining || remaining - h < 1e-3 * h {
            h = remaining;
        }
        (h, remaining)
    }

    /// A trial of `h` whose state or error is not a number: retry with a
    /// tenth of it, unless it is already the smallest step.
    pub fn not_a_number(&mut self, h: f64) -> Verdict {
        if h <= self.tolerances.min_step {
            return Verdict::Fail;
        }
        self.step = h * 0.1;
        self.rejected += 1;
        Verdict::Retry
    }

    /// A trial of `h` (of the `remaining` time) with scaled error norm
    /// `err`, for an embedded pair whose error goes as `h^p`:
    /// `exponent = -1/p`.
    pub fn judge(&mut self, err: f64, h: f64, remaining: f64, exponent: f64) -> Verdict {
        let factor = if err == 0.0 {
            5.0
        } else {
            (SAFETY * err.powf(exponent)).clamp(0.2, 5.0)
        };
        if err > 1.0 {
            self.rejected += 1;
            self.step = h * factor.min(1.0);
            return if self.step < self.tolerances.min_step {
                Verdict::Fail
            } else {
                Verdict::Retry
            };
        }
        self.accepted += 1;
        // Keep the step-size estimate if this step was shortened to hit t_end.
        if h == remaining && h < self.step {
            self.step = self.step.max(h * factor);
        } else {
            self.step = h * factor;
        }
        Verdict::Accept
    }
}

/// The guards at the start of an integration, or the stop of the first
/// that is already negative there (it fires at the start).
pub(crate) fn guards_at_start<const N: usize, const G: usize>(
    guards: &impl Fn(f64, &[f64; N]) -> [f64; G],
    t: f64,
    y: &[f64; N],
) -> Result<[f64; G], Stop<N>> {
    let g0 = guards(t, y);
    match (0..G).find(|&i| g0[i] < 0.0) {
        Some(index) => Err(Stop::Guard {
            index,
            time: t,
            state: *y,
        }),
        None => Ok(g0),
    }
}

/// The earliest crossing in an accepted step from `t0` (guards `g0`) to
/// `t1` (guards `g1`), located on the step's continuous extension, as the
/// stop it makes; `None` when no guard went negative.
pub(crate) fn earliest_crossing<const N: usize, const G: usize>(
    dense: &impl Dense<N>,
    guards: &impl Fn(f64, &[f64; N]) -> [f64; G],
    (t0, g0): (f64, &[f64; G]),
    (t1, g1): (f64, &[f64; G]),
) -> Option<Stop<N>> {
    let mut earliest: Option<(f64, usize)> = None;
    for i in 0..G {
        if g1[i] < 0.0 {
            let te = locate_on(dense, guards, i, t0, g0[i], t1, g1[i]);
            if earliest.is_none_or(|(tb, _)| te < tb) {
                earliest = Some((te, i));
            }
        }
    }
    earliest.map(|(time, index)| Stop::Guard {
        index,
        time,
        state: dense.at(time),
    })
}

/// Sees each accepted step's continuous extension over the part of the
/// step the integration keeps: from its start to its end, or to the guard
/// crossing that ends the integration there.
pub trait StepObserver<const N: usize> {
    /// Whether this observer looks at the steps at all: without it the
    /// integrators build no continuous extension where no guard crosses.
    const ACTIVE: bool = true;
    /// The step from `t0` to `t1` on `dense`.
    fn step(&mut self, dense: &impl Dense<N>, t0: f64, t1: f64);
}

/// The observer that looks at nothing (the integration's normal path).
#[derive(Debug, Clone, Copy, Default)]
pub struct Unobserved;

impl<const N: usize> StepObserver<N> for Unobserved {
    const ACTIVE: bool = false;
    fn step(&mut self, _: &impl Dense<N>, _: f64, _: f64) {}
}

/// An accepted step from `t0` (guards `g0`) to `t1` (guards `g1`): the
/// earliest guard crossing in it as the stop it makes, or `None`; the
/// observer sees the step up to there. `dense` builds the step's continuous
/// extension, called only when a guard crossed or the observer is active.
pub(crate) fn end_of_step<const N: usize, const G: usize, D: Dense<N>, O: StepObserver<N>>(
    dense: impl FnOnce() -> D,
    guards: &impl Fn(f64, &[f64; N]) -> [f64; G],
    (t0, g0): (f64, &[f64; G]),
    (t1, g1): (f64, &[f64; G]),
    observer: &mut O,
) -> Option<Stop<N>> {
    let crossed = g1.iter().any(|g| *g < 0.0);
    if !crossed && !O::ACTIVE {
        return None;
    }
    let dense = dense();
    let stop = if crossed {
        earliest_crossing(&dense, guards, (t0, g0), (t1, g1))
    } else {
        None
    };
    let end = match &stop {
        Some(Stop::Guard { time, .. }) => *time,
        _ => t1,
    };
    observer.step(&dense, t0, end);
    stop
}

/// The scaled RMS norm of a step's error estimate (`error(i)` of
/// component `i`) from `y` to `y1`, NaN when `y1` is not finite.
pub(crate) fn error_norm<const N: usize>(
    tolerances: &Tolerances,
    y: &[f64; N],
    y1: &[f64; N],
    error: impl Fn(usize) -> f64,
) -> f64 {
    let mut sum = 0.0;
    for i in 0..N {
        let scale = tolerances.absolute + tolerances.relative * y[i].abs().max(y1[i].abs());
        let r = error(i) / scale;
        sum += r * r;
    }
    let norm = (sum / N as f64).sqrt();
    if y1.iter().all(|v| v.is_finite()) {
        norm
    } else {
        f64::NAN
    }
}

impl Tolerances {
    /// The reference: tight enough that the apex map is smooth far below
    /// the codec's quantization (the limit-cycle search, the tests' oracle).
    pub const TIGHT: Tolerances = Tolerances {
        relative: 1e-10,
        absolute: 1e-12,
        max_step: 5e-3,
        min_step: 1e-12,
    };
}

impl Default for Tolerances {
    /// The closed loop's tolerances (relative 1e-6, absolute 1e-8).
    fn default() -> Self {
        Tolerances {
            relative: 1e-6,
            absolute: 1e-8,
            max_step: 5e-3,
            min_step: 1e-12,
        }
    }
}

/// Why an integration stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stop<const N: usize> {
    /// Reached the requested end time.
    Reached,
    /// Guard `index` crossed zero at `time`; `state` is the state there.
    Guard {
        /// Which guard.
        index: usize,
        /// When.
        time: f64,
        /// The state at that time.
        state: [f64; N],
    },
    /// The step size fell below the minimum or the state became non-finite.
    Failed,
}

/// The integrator: remembers its step size and the FSAL derivative.
#[derive(Debug, Clone)]
pub struct Dopri5<const N: usize> {
    control: StepSizeController,
    /// Derivative evaluations so far.
    pub evaluations: u64,
}

const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// The nodes: stage `s` is at `t0 + C[s] h`.
const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
/// 5th-order minus embedded 4th-order weights.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];
/// Dense output coefficients (Hairer, Norsett, Wanner: DOPRI5 contd5).
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// One accepted step's continuous extension.
struct DenseStep<const N: usize> {
    t0: f64,
    h: f64,
    r: [[f64; N]; 5],
}

impl<const N: usize> DenseStep<N> {
    fn new(t0: f64, h: f64, y0: &[f64; N], y1: &[f64; N], k: &[[f64; N]; 7]) -> Self {
        let mut r = [[0.0; N]; 5];
        for i in 0..N {
            let dy = y1[i] - y0[i];
            let bspl = h * k[0][i] - dy;
            r[0][i] = y0[i];
            r[1][i] = dy;
            r[2][i] = bspl;
            r[3][i] = dy - h * k[6][i] - bspl;
            let mut d = 0.0;
            for s in 0..7 {
                d += D[s] * k[s][i];
            }
            r[4][i] = h * d;
        }
        DenseStep { t0, h, r }
    }
}

/// A step's continuous extension, on which guards are located.
pub trait Dense<const N: usize> {
    /// The state at time `t` within the step.
    fn at(&self, t: f64) -> [f64; N];
}

impl<const N: usize> Dense<N> for DenseStep<N> {
    fn at(&self, t: f64) -> [f64; N] {
        let th = ((t - self.t0) / self.h).clamp(0.0, 1.0);
        let th1 = 1.0 - th;
        core::array::from_fn(|i| {
            self.r[0][i]
                + th * (self.r[1][i]
                    + th1 * (self.r[2][i] + th * (self.r[3][i] + th1 * self.r[4][i])))
        })
    }
}

impl<const N: usize> Dopri5<N> {
    /// A new integrator with a first step guess of `first_step` seconds.
    pub fn new(tolerances: Tolerances, first_step: f64) -> Self {
        Dopri5 {
            control: StepSizeController::new(tolerances, first_step),
            evaluations: 0,
        }
    }

    /// Accepted steps so far.
    pub fn accepted_steps(&self) -> u64 {
        self.control.accepted
    }

    /// Rejected steps so far.
    pub fn rejected_steps(&self) -> u64 {
        self.control.rejected
    }

    /// Integrates `y' = f(t, y)` from `(t, y)` towards `t_end`, stopping at
    /// the first guard crossing. `guards(t, y)` gives `G` guard values; a
    /// value stays `>= 0` while nothing happens. On return `t` and `y` hold
    /// the end point (for `Reached`) or are unchanged (for `Guard`, whose
    /// state is in the variant).
    pub fn integrate<const G: usize>(
        &mut self,
        f: &impl Fn(f64, &[f64; N]) -> [f64; N],
        guards: &impl Fn(f64, &[f64; N]) -> [f64; G],
        t: &mut f64,
        y: &mut [f64; N],
        t_end: f64,
    ) -> Stop<N> {
        self.integrate_observed(f, guards, t, y, t_end, &mut Unobserved)
    }

    /// [`Dopri5::integrate`], with `observer` shown every accepted step.
    pub fn integrate_observed<const G: usize>(
        &mut self,
        f: &impl Fn(f64, &[f64; N]) -> [f64; N],
        guards: &impl Fn(f64, &[f64; N]) -> [f64; G],
        t: &mut f64,
        y: &mut [f64; N],
        t_end: f64,
        observer: &mut impl StepObserver<N>,
    ) -> Stop<N> {
        let mut g0 = match guards_at_start(guards, *t, y) {
            Ok(g0) => g0,
            Err(stop) => return stop,
        };
        let mut k = [[0.0; N]; 7];
        k[0] = f(*t, y);
        self.evaluations += 1;
        while *t < t_end {
            let (h, remaining) = self.control.trial(*t, t_end);
            let mut y1 = [0.0; N];
            let err = self.attempt(f, *t, y, h, &mut k, &mut y1);
            let verdict = if err.is_finite() {
                // The embedded solution is of order 4: the error goes as h^5.
                self.control.judge(err, h, remaining, -0.2)
            } else {
                self.control.not_a_number(h)
            };
            match verdict {
                Verdict::Accept => {}
                Verdict::Retry => continue,
                Verdict::Fail => return Stop::Failed,
            }
            let t1 = *t + h;
            let g1 = guards(t1, &y1);
            let dense = || DenseStep::new(*t, h, y, &y1, &k);
            if let Some(stop) = end_of_step(dense, guards, (*t, &g0), (t1, &g1), observer) {
                return stop;
            }
            *t = t1;
            *y = y1;
            g0 = g1;
            k[0] = k[6];
        }
        Stop::Reached
    }

    /// One trial step from `t0`; returns the scaled error norm and fills
    /// `y1` and the stages.
    fn attempt(
        &mut self,
        f: &impl Fn(f64, &[f64; N]) -> [f64; N],
        t0: f64,
        y: &[f64; N],
        h: f64,
        k: &mut [[f64; N]; 7],
        y1: &mut [f64; N],
    ) -> f64 {
        for s in 1..7 {
            let mut ys = *y;
            for i in 0..N {
                let mut acc = 0.0;
                for (j, a) in A[s][..s].iter().enumerate() {
                    acc += a * k[j][i];
                }
                ys[i] += h * acc;
            }
            if s == 6 {
                *y1 = ys;
            }
            k[s] = f(t0 + C[s] * h, &ys);
            self.evaluations += 1;
        }
        error_norm(&self.control.tolerances, y, y1, |i| {
            let mut e = 0.0;
            for s in 0..7 {
                e += E[s] * k[s][i];
            }
            h * e
        })
    }
}

/// Illinois (modified regula falsi) on the dense output for guard `i`, which
/// is `g0 >= 0` at `t0` and `g1 < 0` at `t1`.
pub fn locate_on<const N: usize, const G: usize>(
    dense: &impl Dense<N>,
    guards: &impl Fn(f64, &[f64; N]) -> [f64; G],
    i: usize,
    t0: f64,
    g0: f64,
    t1: f64,
    g1: f64,
) -> f64 {
    let (mut a, mut fa, mut b, mut fb) = (t0, g0, t1, g1);
    let mut side = 0i8;
    for _ in 0..100 {
        if b - a <= EVENT_TIME_TOLERANCE {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !(c > a && c < b) {
            c = 0.5 * (a + b);
        }
        let fc = guards(c, &dense.at(c))[i];
        if fc < 0.0 {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    // The first time at which the guard is negative (within tolerance).
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonic_oscillator_matches_the_analytic_solution() {
        let w = 7.0;
        let f = |_: f64, y: &[f64; 2]| [y[1], -w * w * y[0]];
        let none = |_: f64, _: &[f64; 2]| [0.0_f64; 0];
        let tol = Tolerances {
            relative: 1e-10,
            absolute: 1e-12,
            ..Tolerances::default()
        };
        let mut int = Dopri5::new(tol, 1e-4);
        let (mut t, mut y) = (0.0, [1.0, 0.0]);
        // Many sub-intervals, as the control ticks cut the integration.
        for k in 1..=2000 {
            let stop = int.integrate(&f, &none, &mut t, &mut y, k as f64 * 1e-3);
            assert_eq!(stop, Stop::Reached);
        }
        assert!((t - 2.0).abs() < 1e-12);
        assert!((y[0] - (w * 2.0).cos()).abs() < 1e-8, "{}", y[0]);
        assert!((y[1] + w * (w * 2.0).sin()).abs() < 1e-7);
    }

    #[test]
    fn locates_a_falling_ball_touchdown_exactly() {
        // y = 1 - g t^2 / 2 reaches 0 at sqrt(2/g).
        let g = 9.81;
        let f = |_: f64, y: &[f64; 2]| [y[1], -g];
        let guard = |_: f64, y: &[f64; 2]| [y[0]];
        let mut int = Dopri5::new(Tolerances::default(), 1e-3);
        let (mut t, mut y) = (0.0, [1.0, 0.0]);
        match int.integrate(&f, &guard, &mut t, &mut y, 2.0) {
            Stop::Guard { index, time, state } => {
                assert_eq!(index, 0);
                assert!((time - (2.0 / g).sqrt()).abs() < 1e-11, "{time}");
                assert!(state[0].abs() < 1e-10);
            }
            other => panic!("no touchdown: {other:?}"),
        }
    }

    #[test]
    fn locates_a_time_dependent_guard() {
        // y = t (y' = 1) meets the moving level 0.5 - t/2 at t = 1/3.
        let f = |_: f64, _: &[f64; 1]| [1.0];
        let guard = |t: f64, y: &[f64; 1]| [0.5 - 0.5 * t - y[0]];
        let mut int = Dopri5::new(Tolerances::default(), 1e-3);
        let (mut t, mut y) = (0.0, [0.0]);
        match int.integrate(&f, &guard, &mut t, &mut y, 1.0) {
            Stop::Guard { time, .. } => assert!((time - 1.0 / 3.0).abs() < 1e-11, "{time}"),
            other => panic!("no crossing: {other:?}"),
        }
    }

    #[test]
    fn a_time_dependent_system_sees_each_stage_at_its_time() {
        // y' = 3 t^2 from y = 0: y = t^3, which order 5 integrates exactly,
        // and an observer sees steps that tile the interval.
        struct Tiles(f64, f64);
        impl StepObserver<1> for Tiles {
            fn step(&mut self, dense: &impl Dense<1>, t0: f64, t1: f64) {
                assert_eq!(t0, self.0, "a gap or an overlap");
                assert!((dense.at(t1)[0] - t1 * t1 * t1).abs() < 1e-12);
                self.0 = t1;
                self.1 += 1.0;
            }
        }
        let f = |t: f64, _: &[f64; 1]| [3.0 * t * t];
        let none = |_: f64, _: &[f64; 1]| [0.0_f64; 0];
        let mut int = Dopri5::new(Tolerances::default(), 1e-2);
        let (mut t, mut y) = (0.0, [0.0]);
        let mut tiles = Tiles(0.0, 0.0);
        let stop = int.integrate_observed(&f, &none, &mut t, &mut y, 2.0, &mut tiles);
        assert_eq!(stop, Stop::Reached);
        assert!((y[0] - 8.0).abs() < 1e-12, "{}", y[0]);
        assert_eq!(tiles.0, 2.0);
        assert_eq!(tiles.1, int.accepted_steps() as f64);
    }

    #[test]
    fn a_guard_negative_at_the_start_fires_at_the_start() {
        let f = |_: f64, y: &[f64; 1]| [y[0]];
        let guard = |_: f64, y: &[f64; 1]| [y[0] - 2.0];
        let mut int = Dopri5::new(Tolerances::default(), 1e-3);
        let (mut t, mut y) = (0.5, [1.0]);
        let stop = int.integrate(&f, &guard, &mut t, &mut y, 1.0);
        assert_eq!(
            stop,
            Stop::Guard {
                index: 0,
                time: 0.5,
                state: [1.0]
            }
        );
    }
}
