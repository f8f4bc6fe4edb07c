//! Rule-based four-channel ABS controller.
//!
//! Discrete time: the host calls [`step`] once per control period (typically
//! 1–2 ms) with the four wheel speeds and gets one [`Valve`] command per
//! wheel, in the order `[fl, fr, rl, rr]`. The controller's only inputs are
//! the wheel speeds (wheel angular speed times dynamic radius, m/s), the
//! brake-light switch and the period; it never sees the true vehicle speed,
//! just as a real ABS does not.
//!
//! # Reference speed
//!
//! Slip needs a vehicle-speed estimate, the reference speed `v_ref`. While
//! braking no wheel turns faster than the vehicle moves, so the fastest
//! wheel is the best lower bound:
//!
//! * If the fastest wheel is at or above `v_ref − a_max·dt` the reference
//!   follows it (down by at most `a_max·dt`, `a_max` = 1.2 g: no road vehicle
//!   decelerates faster, so a wheel that does is slipping; up at once while
//!   the brake is off, and by at most `reference_rise_max_mps2·dt` while it is
//!   on, for a braked vehicle does not speed up: a wheel that spins up past the
//!   vehicle after a dump must not lift the reference with it).
//! * Otherwise every wheel is slipping and the reference is extrapolated
//!   downward at the estimated vehicle deceleration plus a margin plus a
//!   ramp that grows with the time spent extrapolating, never faster than
//!   `a_max`. A reference that is too high cannot be corrected by the
//!   wheels (none can turn faster than the vehicle), the controller would
//!   keep dumping; margin and ramp therefore make the extrapolation err on
//!   the low side, where the next recovering wheel lifts it back.
//! * The deceleration estimate is the slope of the fastest wheel between
//!   its recovery peaks (at least `reference_decel_window_s` apart), or
//!   over `reference_decel_steady_window_s` while it falls without a peak,
//!   low-pass filtered over about one ABS cycle. Peaks are where a wheel
//!   comes closest to the vehicle speed, at a similar slip each cycle, so
//!   their slope follows the vehicle; the estimate does not use the
//!   reference itself, which would feed its own errors back.
//!
//! The reference is a function of the wheel-speed history (and `dt`) only.
//! When every wheel is under ABS control (homogeneous surface) no wheel
//! ever spins fully back up, and the reference runs a few per cent below
//! the vehicle speed; the slip thresholds below allow for that.
//!
//! # Wheel rules
//!
//! Per wheel, with slip `λ = (v_ref − v_w) / v_ref` and the wheel's
//! deceleration `d_w` (low-pass filtered difference of successive wheel
//! speeds), in order of priority:
//!
//! 1. Brake off, or `v_ref` below the cut-off speed: Build (no modulation)
//!    and the wheel leaves ABS control.
//! 2. Dump if `λ > slip_dump_ratio` (unless the wheel already re-accelerates
//!    faster than `accel_recover_mps2`), or `d_w > decel_dump_mps2` with
//!    `λ > slip_decel_dump_min_ratio` (the tyre is past its friction peak).
//!    A dump lasts at least `dump_min_s`, so that it takes a share of the
//!    pressure and the wheel swings back onto the stable side of its curve.
//!    The wheel is now in ABS control.
//! 3. Hold if `d_w > decel_hold_mps2` with `λ > slip_decel_hold_min_ratio`:
//!    the wheel decelerates faster than the vehicle can, so the tyre is
//!    approaching its peak; stop adding pressure before it passes (a
//!    rebuild is paused, not ended).
//! 4. In ABS control, after a dump, Hold while the wheel is recovering (it
//!    re-accelerates faster than `accel_recover_mps2`).
//! 5. In ABS control, after a dump, slip still above `slip_rebuild_max_ratio`
//!    but the wheel not recovering: Hold for up to `stall_hold_max_s`, then
//!    Dump again. Without this a wheel can sit at constant pressure just
//!    beyond the friction peak, where slip creeps up slowly and no threshold
//!    fires.
//! 6. In ABS control and recovered: rebuild, first for
//!    `rebuild_first_pulse_s`, then in pulses, Build for `rebuild_pulse_on_s`
//!    out of every `rebuild_pulse_period_s` (the rest Hold), so the pressure
//!    creeps back toward the friction peak instead of overshooting it. The
//!    rebuild goes on until rule 2 dumps the wheel past its peak: that is the
//!    build–hold–dump cycle of a production ABS, a few per second. (Ending the
//!    rebuild at a slip threshold instead parks the wheel at that slip with no
//!    cycle.)
//! 7. Otherwise Build.
//!
//! # Axle rules
//!
//! * Select-low on the rear axle: both rear valves get the more critical of
//!   the two rear commands (`Dump > Hold > Build`), so the rear pressures
//!   stay equal and are set by the wheel on the lower friction. This keeps
//!   rear side force (stability) at the cost of some rear braking.
//! * Yaw-moment build-up delay on the front axle (split-μ): when one front
//!   wheel is first held or dumped while the other still builds, the other
//!   is the high-μ side, and for `yaw_delay_time_s` from then on it takes the low
//!   side's commands (select-low on the front axle) and builds beyond the
//!   low side only for `yaw_build_pulse_on_s` out of every
//!   `yaw_build_pulse_period_s`. Its pressure creeps above the low side's
//!   instead of jumping to its own friction limit at its first cycle. The
//!   delay ends early when the high side needs a dump of its own: at the
//!   low side's pressure, that says its surface is no better (a uniform
//!   surface, where one front wheel was merely dumped first), or that it
//!   has reached its own limit. The braking
//!   force difference across the front axle, and so the yaw moment, then
//!   grows slowly enough for the driver to counter-steer.
//!
//! # Logging
//!
//! [`AbsState::phase_codes`] gives the last commanded valve per wheel as
//! 0 build, 1 hold, 2 dump; [`AbsState::reference_speed_mps`] the reference.

use serde::{Deserialize, Serialize};

use super::brake::Valve;
use super::validate::{self, Check};
use crate::units::KMH_PER_MPS;

/// Parameters of the ABS controller. Slip ratios are dimensionless
/// fractions (0.2 = 20 %); accelerations are magnitudes in m/s².
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct AbsParams {
    /// Below this reference speed the ABS stops modulating (Build
    /// everywhere): slip is ill-defined near standstill and a locked wheel
    /// at walking pace no longer matters. Default 6 km/h = 1.667 m/s.
    pub cutoff_speed_mps: f64,
    /// Largest plausible vehicle deceleration; the reference speed never
    /// falls faster. Default 1.2 g = 11.77 m/s².
    pub reference_decel_max_mps2: f64,
    /// While the brake is on, the reference rises at most this fast. A vehicle under braking
    /// does not speed up, so a rise only corrects an estimate that erred low; a wheel that
    /// spins up past the vehicle speed after a deep dump (the tyre's force lags its slip by the
    /// relaxation length) would otherwise lift the reference above the vehicle, and every wheel
    /// would then look slipped and be dumped again. Near standstill, where the tyre–wheel
    /// oscillation is least damped (the relaxation's time constant l/u grows), the four
    /// oscillating wheels would otherwise hold the reference above the vehicle, and the ABS
    /// would dump until its cut-off: at 10 m/s² a 0.74 high-μ stop took 0.6 s longer so.
    /// Default 4 m/s².
    pub reference_rise_max_mps2: f64,
    /// Deceleration estimate used for extrapolation before the first
    /// measurement. Default 0.5 g = 4.905 m/s².
    pub reference_decel_initial_mps2: f64,
    /// Added to the deceleration estimate when extrapolating, so that the
    /// reference errs low and the wheels can correct it. Default 0.5 m/s².
    pub reference_decel_margin_mps2: f64,
    /// Growth of the extrapolation rate per second of extrapolation, which
    /// bounds how long a too-low estimate can keep the reference above the
    /// vehicle. Default 4 m/s³ (1 m/s² more after 0.25 s).
    pub reference_decel_ramp_mps3: f64,
    /// Shortest interval between two recovery peaks of the fastest wheel
    /// over which its slope is measured (closer peaks are noise).
    /// Default 0.02 s.
    pub reference_decel_window_s: f64,
    /// Interval over which the slope is measured while the fastest wheel
    /// falls without a peak (steady braking). Default 0.1 s.
    pub reference_decel_steady_window_s: f64,
    /// Time constant of the low-pass filter on the measured slope; about one
    /// or two ABS cycles, so the scatter from peak to peak averages out.
    /// Default 0.15 s.
    pub reference_decel_filter_s: f64,
    /// Time constant of the low-pass filter on each wheel's acceleration
    /// (the difference of successive speeds amplifies sensor noise).
    /// Default 0.003 s.
    pub wheel_accel_filter_s: f64,
    /// Dump above this slip, unless the wheel is spinning back up faster than
    /// `accel_recover_mps2` (it is recovering already). Default 0.20.
    pub slip_dump_ratio: f64,
    /// Slip speed v_ref − v_wheel that the slip thresholds ignore, m/s: every threshold λ is
    /// crossed at v_ref − v_wheel > λ·v_ref + this tolerance, as production controllers combine
    /// a slip ratio with a fixed speed difference. The reference is an estimate that errs by a
    /// few tenths of a m/s, most near standstill, where a free-rolling wheel then looks slipped
    /// by tens of per cent: without the tolerance the controller dumps a stable wheel there, and
    /// a stop's last metres are driven at a fraction of the deceleration. Default 0.3 m/s
    /// (≈ 1 km/h; 2 % of the slip at 50 km/h).
    pub slip_speed_tolerance_mps: f64,
    /// Shortest dump: a dump, once begun, lasts at least this long, so that each one takes a
    /// share of the pressure (1 − exp(−t/τ_dump)) and the wheel swings back well onto the stable
    /// side of its force–slip curve, as in a production ABS cycle. Dumps that stop as soon as
    /// the slip is back under its threshold leave the wheel at the peak with no cycle.
    /// Default 0.002 s (two control periods; about 10 % of the pressure).
    pub dump_min_s: f64,
    /// Dump above this wheel deceleration (together with
    /// `slip_decel_dump_min_ratio`). Default 40 m/s² (≈ 4 g).
    pub decel_dump_mps2: f64,
    /// Slip needed for a deceleration-triggered dump, so that a hard but
    /// stable pedal apply at small slip does not dump. Default 0.10.
    pub slip_decel_dump_min_ratio: f64,
    /// Hold above this wheel deceleration (together with
    /// `slip_decel_hold_min_ratio`). Default 15 m/s² (≈ 1.5 g, above any
    /// vehicle deceleration).
    pub decel_hold_mps2: f64,
    /// Slip needed for a deceleration-triggered hold. Default 0.05.
    pub slip_decel_hold_min_ratio: f64,
    /// In ABS control, hold while the wheel re-accelerates faster than
    /// this: it is still spinning up after a dump. Default 10 m/s².
    pub accel_recover_mps2: f64,
    /// In ABS control, rebuild only below this slip. Default 0.10.
    pub slip_rebuild_max_ratio: f64,
    /// Longest hold at a slip above `slip_rebuild_max_ratio` while the
    /// wheel does not spin up; then it is dumped for one period. Default
    /// 0.02 s.
    pub stall_hold_max_s: f64,
    /// Build time of the first pulse of a rebuild, which restores most of the pressure the
    /// dump took (a production ABS's fast first step); the pulses after it creep toward the
    /// friction peak. Default 0.002 s.
    pub rebuild_first_pulse_s: f64,
    /// Build time of one rebuild pulse. Default 0.002 s.
    pub rebuild_pulse_on_s: f64,
    /// Period of the rebuild pulses (Build for `rebuild_pulse_on_s`, Hold
    /// for the rest). Default 0.010 s.
    pub rebuild_pulse_period_s: f64,
    /// Select-low on the rear axle. Default true.
    pub rear_select_low: bool,
    /// How long the high-side front wheel is held to the low side on split-μ
    /// (the yaw-moment build-up delay), from the first hold or dump of the low
    /// side; 0 disables it. Default 0.6 s.
    pub yaw_delay_time_s: f64,
    /// Build time of one pulse by which the high side may build beyond the
    /// low side during the yaw delay. Default 0.004 s.
    pub yaw_build_pulse_on_s: f64,
    /// Period of those pulses. Default 0.016 s (a quarter of the free build
    /// rate).
    pub yaw_build_pulse_period_s: f64,
    /// The slip window on a slippery surface, as a factor on every slip threshold (dump,
    /// deceleration dump and hold, rebuild): production controllers judge the surface by the
    /// vehicle deceleration they measure and, on low μ, where the tyre's force falls past its
    /// peak too slowly for the wheel-deceleration thresholds to fire early, dump at a smaller
    /// slip. Applied in full while the reference deceleration is at most `low_mu_decel_mps2`,
    /// not at all from twice that on, linearly between, and not before a first deceleration
    /// has been measured. The estimate is measured before the brake too, so in a stop from a
    /// steady speed it starts near 0 and the window is narrow at the first cycle on any surface,
    /// until the braking deceleration has been measured (within a few tenths of a second).
    /// Default 1 (one window on every surface).
    pub low_mu_slip_scale: f64,
    /// The reference deceleration at and below which the low-μ slip window applies in full.
    /// Default 3 m/s².
    pub low_mu_decel_mps2: f64,
}

impl Default for AbsParams {
    fn default() -> Self {
        const G_MPS2: f64 = 9.81;
        Self {
            cutoff_speed_mps: 6.0 / KMH_PER_MPS,
            reference_decel_max_mps2: 1.2 * G_MPS2,
            reference_rise_max_mps2: 4.0,
            reference_decel_initial_mps2: 0.5 * G_MPS2,
            reference_decel_margin_mps2: 0.5,
            reference_decel_ramp_mps3: 4.0,
            reference_decel_window_s: 0.02,
            reference_decel_steady_window_s: 0.1,
            reference_decel_filter_s: 0.15,
            wheel_accel_filter_s: 0.003,
            slip_dump_ratio: 0.20,
            slip_speed_tolerance_mps: 0.3,
            dump_min_s: 0.002,
            decel_dump_mps2: 40.0,
            slip_decel_dump_min_ratio: 0.10,
            decel_hold_mps2: 15.0,
            slip_decel_hold_min_ratio: 0.05,
            accel_recover_mps2: 10.0,
            slip_rebuild_max_ratio: 0.10,
            stall_hold_max_s: 0.02,
            rebuild_first_pulse_s: 0.002,
            rebuild_pulse_on_s: 0.002,
            rebuild_pulse_period_s: 0.010,
            rear_select_low: true,
            yaw_delay_time_s: 0.6,
            yaw_build_pulse_on_s: 0.004,
            yaw_build_pulse_period_s: 0.016,
            low_mu_slip_scale: 1.0,
            low_mu_decel_mps2: 3.0,
        }
    }
}

impl AbsParams {
    /// Besides each field's range, the thresholds must be ordered as the wheel rules use them:
    /// a hold comes before a dump (`decel_hold_mps2` ≤ `decel_dump_mps2`,
    /// `slip_decel_hold_min_ratio` ≤ `slip_decel_dump_min_ratio`), a deceleration-triggered dump
    /// needs no more slip than a slip-triggered one (`slip_decel_dump_min_ratio` ≤
    /// `slip_dump_ratio`), rebuilding starts below the dump slip (`slip_rebuild_max_ratio` ≤
    /// `slip_dump_ratio`), and the first deceleration estimate is one the reference may follow
    /// (`reference_decel_initial_mps2` ≤ `reference_decel_max_mps2`).
    pub fn validate(&self) -> Result<(), String> {
        let mut c = Check::new("abs");
        c.within(
            "cutoff_speed_mps",
            self.cutoff_speed_mps,
            0.0,
            30.0,
            validate::SPEED,
        )
        .above(
            "reference_decel_max_mps2",
            self.reference_decel_max_mps2,
            0.0,
            100.0,
            validate::ACCEL,
        )
        .above(
            "reference_rise_max_mps2",
            self.reference_rise_max_mps2,
            0.0,
            1e4,
            validate::ACCEL,
        )
        .within(
            "reference_decel_initial_mps2",
            self.reference_decel_initial_mps2,
            0.0,
            100.0,
            validate::ACCEL,
        )
        .within(
            "reference_decel_margin_mps2",
            self.reference_decel_margin_mps2,
            0.0,
            100.0,
            validate::ACCEL,
        )
        .within(
            "reference_decel_ramp_mps3",
            self.reference_decel_ramp_mps3,
            0.0,
            1e4,
            validate::JERK,
        )
        .above(
            "reference_decel_window_s",
            self.reference_decel_window_s,
            0.0,
            10.0,
            validate::TIME,
        )
        .above(
            "reference_decel_steady_window_s",
            self.reference_decel_steady_window_s,
            0.0,
            10.0,
            validate::TIME,
        )
        .within(
            "reference_decel_filter_s",
            self.reference_decel_filter_s,
            0.0,
            10.0,
            validate::TIME_CONSTANT,
        )
        .within(
            "wheel_accel_filter_s",
            self.wheel_accel_filter_s,
            0.0,
            10.0,
            validate::TIME_CONSTANT,
        )
        .above(
            "slip_dump_ratio",
            self.slip_dump_ratio,
            0.0,
            1.0,
            validate::RATIO,
        )
        .within(
            "slip_speed_tolerance_mps",
            self.slip_speed_tolerance_mps,
            0.0,
            5.0,
            validate::SPEED,
        )
        .within("dump_min_s", self.dump_min_s, 0.0, 1.0, validate::TIME)
        .above(
            "decel_dump_mps2",
            self.decel_dump_mps2,
            0.0,
            1e4,
            validate::ACCEL,
        )
        .within(
            "slip_decel_dump_min_ratio",
            self.slip_decel_dump_min_ratio,
            0.0,
            1.0,
            validate::RATIO,
        )
        .above(
            "decel_hold_mps2",
            self.decel_hold_mps2,
            0.0,
            1e4,
            validate::ACCEL,
        )
        .within(
            "slip_decel_hold_min_ratio",
            self.slip_decel_hold_min_ratio,
            0.0,
            1.0,
            validate::RATIO,
        )
        .within(
            "accel_recover_mps2",
            self.accel_recover_mps2,
            0.0,
            1e4,
            validate::ACCEL,
        )
        .within(
            "slip_rebuild_max_ratio",
            self.slip_rebuild_max_ratio,
            0.0,
            1.0,
            validate::RATIO,
        )
        .within(
            "stall_hold_max_s",
            self.stall_hold_max_s,
            0.0,
            10.0,
            validate::TIME,
        )
        .above(
            "rebuild_first_pulse_s",
            self.rebuild_first_pulse_s,
            0.0,
            1.0,
            validate::TIME,
        )
        .above(
            "rebuild_pulse_on_s",
            self.rebuild_pulse_on_s,
            0.0,
            1.0,
            validate::TIME,
        )
        .above(
            "rebuild_pulse_period_s",
            self.rebuild_pulse_period_s,
            0.0,
            1.0,
            validate::TIME,
        )
        .within(
            "yaw_delay_time_s",
            self.yaw_delay_time_s,
            0.0,
            10.0,
            validate::TIME,
        )
        .above(
            "yaw_build_pulse_on_s",
            self.yaw_build_pulse_on_s,
            0.0,
            1.0,
            validate::TIME,
        )
        .above(
            "yaw_build_pulse_period_s",
            self.yaw_build_pulse_period_s,
            0.0,
            1.0,
            validate::TIME,
        )
        .above(
            "low_mu_slip_scale",
            self.low_mu_slip_scale,
            0.0,
            2.0,
            validate::FACTOR,
        )
        .above(
            "low_mu_decel_mps2",
            self.low_mu_decel_mps2,
            0.0,
            100.0,
            validate::ACCEL,
        );
        if !c.is_clean() {
            return c.finish();
        }
        let not_above = |c: &mut Check, (a, x): (&str, f64), (b, y): (&str, f64)| {
            c.require(x <= y, || {
                format!(
                    "{a} = {}: must not exceed {b} = {}",
                    validate::number(x),
                    validate::number(y)
                )
            });
        };
        not_above(
            &mut c,
            ("decel_hold_mps2", self.decel_hold_mps2),
            ("decel_dump_mps2", self.decel_dump_mps2),
        );
        not_above(
            &mut c,
            ("slip_decel_hold_min_ratio", self.slip_decel_hold_min_ratio),
            ("slip_decel_dump_min_ratio", self.slip_decel_dump_min_ratio),
        );
        not_above(
            &mut c,
            ("slip_decel_dump_min_ratio", self.slip_decel_dump_min_ratio),
            ("slip_dump_ratio", self.slip_dump_ratio),
        );
        not_above(
            &mut c,
            ("slip_rebuild_max_ratio", self.slip_rebuild_max_ratio),
            ("slip_dump_ratio", self.slip_dump_ratio),
        );
        not_above(
            &mut c,
            (
                "reference_decel_initial_mps2",
                self.reference_decel_initial_mps2,
            ),
            ("reference_decel_max_mps2", self.reference_decel_max_mps2),
        );
        c.finish()
    }
}

/// Controller memory between two calls of [`step`].
#[derive(Debug, Clone, Default)]
pub struct AbsState {
    /// Vehicle-speed estimate from the wheel speeds.
    reference_speed_mps: f64,
    /// Filtered vehicle-deceleration estimate (slope of the fastest wheel);
    /// `None` until measured.
    reference_decel_mps2: Option<f64>,
    /// Fastest wheel speed at the last slope sample point, and the time
    /// since then.
    point_speed_mps: f64,
    point_elapsed_s: f64,
    /// Fastest wheel speed at the previous step, whether it was rising, and
    /// whether it rose since the last sample point.
    fastest_previous_mps: f64,
    fastest_rising: bool,
    rose_since_point: bool,
    /// Time since the reference was last carried by a wheel.
    extrapolating_s: f64,
    /// Whether a previous wheel-speed sample exists.
    has_previous: bool,
    previous_speeds_mps: [f64; 4],
    /// Filtered wheel accelerations (positive = speeding up).
    wheel_accel_mps2: [f64; 4],
    slip_ratio: [f64; 4],
    /// Whether the wheel has been dumped during this stop.
    in_control: [bool; 4],
    /// Whether the wheel is being dumped, and for how long.
    dumping: [bool; 4],
    dump_s: [f64; 4],
    /// Whether the wheel is in its pulsed rebuild, and where in the pulse.
    rebuilding: [bool; 4],
    rebuild_pulse_s: [f64; 4],
    /// Time spent holding at too high a slip without recovering, and the slip when it began.
    stall_s: [f64; 4],
    stall_slip: [f64; 4],
    /// The front wheel found to be on the high-μ side in this stop (the one not in control
    /// when the other first was), and the time since.
    yaw_high_side: Option<usize>,
    yaw_split_s: f64,
    yaw_pulse_s: f64,
    /// Last commanded valves.
    valves: [Valve; 4],
}

impl AbsState {
    /// Fresh controller with the reference speed set to `initial_speed_mps`
    /// (e.g. the speed at which a simulation starts). Faster wheels lift
    /// the reference at once; if all wheels are slower it comes down to
    /// them, no faster than `reference_decel_max_mps2`.
    pub fn new(initial_speed_mps: f64) -> Self {
        let v0 = if initial_speed_mps.is_finite() {
            initial_speed_mps.max(0.0)
        } else {
            0.0
        };
        Self {
            reference_speed_mps: v0,
            ..Self::default()
        }
    }

    /// Current vehicle-speed estimate (m/s).
    pub fn reference_speed_mps(&self) -> f64 {
        self.reference_speed_mps
    }

    /// Last commanded valve per wheel as 0 build, 1 hold, 2 dump.
    pub fn phase_codes(&self) -> [f64; 4] {
        self.valves.map(Valve::phase_code)
    }

    /// Last commanded valves.
    pub fn valves(&self) -> [Valve; 4] {
        self.valves
    }

    /// Slip of each wheel against the reference speed at the last step, as the thresholds see
    /// it: (v_ref − v_wheel − `slip_speed_tolerance_mps`)/v_ref.
    pub fn slip_ratios(&self) -> [f64; 4] {
        self.slip_ratio
    }

    /// Filtered acceleration of each wheel at the last step (m/s²,
    /// positive = speeding up).
    pub fn wheel_accels_mps2(&self) -> [f64; 4] {
        self.wheel_accel_mps2
    }

    /// Current estimate of the vehicle deceleration (m/s², positive when
    /// slowing down), if one has been measured.
    pub fn reference_decel_mps2(&self) -> Option<f64> {
        self.reference_decel_mps2
    }

    /// Leaves ABS control on every wheel (end of a stop).
    fn release_control(&mut self) {
        self.in_control = [false; 4];
        self.dumping = [false; 4];
        self.dump_s = [0.0; 4];
        self.rebuilding = [false; 4];
        self.rebuild_pulse_s = [0.0; 4];
        self.stall_s = [0.0; 4];
        self.stall_slip = [0.0; 4];
        self.yaw_high_side = None;
        self.yaw_split_s = 0.0;
        self.yaw_pulse_s = 0.0;
    }
}

/// Advances a pulse timer by `dt_s` and returns Build for the first `on_s`
/// of each `period_s`, Hold for the rest. A period not longer than the on
/// time means continuous Build.
fn pulse(timer_s: &mut f64, on_s: f64, period_s: f64, dt_s: f64) -> Valve {
    if period_s.is_nan() || on_s.is_nan() || period_s <= on_s {
        return Valve::Build;
    }
    // Tolerance so that on/period times that are multiples of dt give
    // exactly that many steps despite floating-point sums.
    const EPS_S: f64 = 1e-9;
    let valve = if *timer_s < on_s - EPS_S {
        Valve::Build
    } else {
        Valve::Hold
    };
    *timer_s += dt_s;
    if *timer_s >= period_s - EPS_S {
        *timer_s = (*timer_s - period_s).max(0.0);
        if *timer_s < EPS_S {
            *timer_s = 0.0;
        }
    }
    valve
}

/// Updates the deceleration estimate and the reference speed from the
/// wheel speeds (see the module documentation). On the first sample there
/// is no slope to measure yet.
fn update_reference(
    p: &AbsParams,
    s: &mut AbsState,
    speeds_mps: &[f64; 4],
    dt_s: f64,
    first_sample: bool,
    brake_on: bool,
) {
    let fastest = speeds_mps
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
        .max(0.0);
    // ≥ 0 whatever the parameter (max ignores a NaN), so the clamps to [0, a_max] cannot panic.
    let a_max = p.reference_decel_max_mps2.max(0.0);

    // Deceleration estimate: slope of the fastest wheel between its
    // recovery peaks (or across steady stretches without peaks).
    if first_sample {
        s.point_speed_mps = fastest;
        s.point_elapsed_s = 0.0;
        s.fastest_previous_mps = fastest;
    } else {
        s.point_elapsed_s += dt_s;
    }
    let rising = fastest > s.fastest_previous_mps;
    let peak = s.fastest_rising && !rising;
    // (The elapsed time must be positive: it divides the speed drop.)
    let due = s.point_elapsed_s > 0.0
        && ((peak && s.point_elapsed_s >= p.reference_decel_window_s)
            || (!s.rose_since_point && s.point_elapsed_s >= p.reference_decel_steady_window_s));
    if due {
        let measured = (s.point_speed_mps - fastest) / s.point_elapsed_s;
        let old = s
            .reference_decel_mps2
            .unwrap_or(p.reference_decel_initial_mps2);
        let k = if p.reference_decel_filter_s > 0.0 {
            (s.point_elapsed_s / p.reference_decel_filter_s).min(1.0)
        } else {
            1.0
        };
        s.reference_decel_mps2 = Some((old + k * (measured - old)).clamp(0.0, a_max));
        s.point_speed_mps = fastest;
        s.point_elapsed_s = 0.0;
    }
    if rising {
        s.rose_since_point = true;
    } else if peak {
        s.rose_since_point = false;
    }
    s.fastest_rising = rising;
    s.fastest_previous_mps = fastest;

    // Reference: carried by the fastest wheel, or extrapolated.
    let previous = s.reference_speed_mps;
    let estimate = s
        .reference_decel_mps2
        .unwrap_or(p.reference_decel_initial_mps2);
    // While braking, the fastest wheel carries the reference only as long as it falls no faster
    // than the vehicle can (the estimate, its margin and its ramp): four wheels sliding down
    // together on low μ would otherwise take the reference with them, and no wheel would ever
    // look slipped. Off the brake, any fall up to the hard limit is followed.
    let follow_limit = if brake_on {
        (estimate + p.reference_decel_margin_mps2 + p.reference_decel_ramp_mps3 * s.extrapolating_s)
            .clamp(0.0, a_max)
    } else {
        a_max
    };
    if fastest >= previous - follow_limit * dt_s {
        s.reference_speed_mps = if brake_on {
            fastest.min(previous + p.reference_rise_max_mps2 * dt_s)
        } else {
            fastest
        };
        s.extrapolating_s = 0.0;
    } else {
        s.extrapolating_s += dt_s;
        let rate = (estimate
            + p.reference_decel_margin_mps2
            + p.reference_decel_ramp_mps3 * s.extrapolating_s)
            .clamp(0.0, a_max);
        // Never below the fastest wheel: the rate may have grown by one step's ramp past the
        // limit the wheel was compared with.
        s.reference_speed_mps = (previous - rate * dt_s).max(fastest);
    }
}

/// The factor on the slip thresholds for the surface the reference deceleration says the
/// vehicle is on (see `AbsParams::low_mu_slip_scale`).
fn slip_window_scale(p: &AbsParams, s: &AbsState) -> f64 {
    let Some(decel) = s.reference_decel_mps2 else {
        return 1.0;
    };
    let a_low = p.low_mu_decel_mps2;
    if !(a_low > 0.0) || decel >= 2.0 * a_low {
        return 1.0;
    }
    let full = ((2.0 * a_low - decel) / a_low).clamp(0.0, 1.0);
    1.0 + (p.low_mu_slip_scale - 1.0) * full
}

/// A dump begins: the wheel is in ABS control and is dumped until it spins back up.
fn start_dump(s: &mut AbsState, i: usize) -> Valve {
    s.in_control[i] = true;
    s.rebuilding[i] = false;
    s.dumping[i] = true;
    s.dump_s[i] = 0.0;
    Valve::Dump
}

/// Rules 2–6 of the module documentation for one wheel.
fn wheel_command(p: &AbsParams, s: &mut AbsState, i: usize, dt_s: f64, window: f64) -> Valve {
    // The slip window's thresholds for this surface.
    let (slip_dump, slip_decel_dump_min, slip_decel_hold_min, slip_rebuild_max) = (
        p.slip_dump_ratio * window,
        p.slip_decel_dump_min_ratio * window,
        p.slip_decel_hold_min_ratio * window,
        p.slip_rebuild_max_ratio * window,
    );
    let slip = s.slip_ratio[i];
    let accel = s.wheel_accel_mps2[i];
    let decel = -accel;
    if s.dumping[i] {
        s.dump_s[i] += dt_s;
        // (A tolerance so that a minimum that is a multiple of the period counts exactly.)
        if s.dump_s[i] < p.dump_min_s - 1e-9 {
            return Valve::Dump;
        }
        s.dumping[i] = false;
    }
    // A wheel already spinning back up is not dumped for its slip: it is recovering.
    let dump = (slip > slip_dump && accel <= p.accel_recover_mps2)
        || (decel > p.decel_dump_mps2 && slip > slip_decel_dump_min);
    if dump {
        return start_dump(s, i);
    }
    if decel > p.decel_hold_mps2 && slip > slip_decel_hold_min {
        // Decelerating faster than the vehicle can: hold. A rebuild is paused, not ended.
        return Valve::Hold;
    }
    if s.in_control[i] {
        if s.rebuilding[i] {
            // A rebuild goes on, pulse by pulse, until the wheel passes its friction peak and
            // is dumped (above): that is what makes the cycle. Stopping it at a slip threshold
            // instead would park the wheel at that slip, with no cycle, wherever the peak is.
            return pulse(
                &mut s.rebuild_pulse_s[i],
                p.rebuild_pulse_on_s,
                p.rebuild_pulse_period_s,
                dt_s,
            );
        }
        // After a dump: hold while the wheel spins back up.
        if accel > p.accel_recover_mps2 {
            s.stall_s[i] = 0.0;
            return Valve::Hold;
        }
        if slip > slip_rebuild_max {
            // Slip too high to rebuild, yet the wheel is not spinning up:
            // it may be sitting beyond the friction peak. Hold a while, then
            // dump again to push it back onto the stable side, if its slip grew meanwhile
            // (beyond the peak, at a held pressure, it does). A wheel whose slip held still
            // is stable, and only looks slipped against a reference lifted by a faster wheel
            // (on a bench, a drum braked less than the others): it rebuilds, below. Dumping
            // it would let the whole brake run down to nothing.
            if s.stall_s[i] == 0.0 {
                s.stall_slip[i] = slip;
            }
            s.stall_s[i] += dt_s;
            if s.stall_s[i] <= p.stall_hold_max_s {
                return Valve::Hold;
            }
            s.stall_s[i] = 0.0;
            if slip > s.stall_slip[i] {
                return start_dump(s, i);
            }
        }
        s.stall_s[i] = 0.0;
        // Recovered: each rebuild starts with a Build pulse, the first one
        // `rebuild_first_pulse_s` long (the pulse timer starts that much before the usual
        // on-time ends).
        s.rebuilding[i] = true;
        s.rebuild_pulse_s[i] = (p.rebuild_pulse_on_s - p.rebuild_first_pulse_s).min(0.0);
        return pulse(
            &mut s.rebuild_pulse_s[i],
            p.rebuild_pulse_on_s,
            p.rebuild_pulse_period_s,
            dt_s,
        );
    }
    Valve::Build
}

/// One control period: reads the wheel speeds (`[fl, fr, rl, rr]`, m/s),
/// updates `state` and returns the valve commands.
///
/// A non-finite wheel speed is replaced by that wheel's previous sample. A
/// `dt_s` that is not positive and finite leaves the state unchanged and
/// repeats the last commands.
pub fn step(
    p: &AbsParams,
    state: &mut AbsState,
    wheel_speeds_mps: [f64; 4],
    brake_on: bool,
    dt_s: f64,
) -> [Valve; 4] {
    if !(dt_s > 0.0 && dt_s.is_finite()) {
        return state.valves;
    }
    let mut speeds = wheel_speeds_mps;
    for (i, v) in speeds.iter_mut().enumerate() {
        if !v.is_finite() {
            *v = if state.has_previous {
                state.previous_speeds_mps[i]
            } else {
                state.reference_speed_mps
            };
        }
    }

    // Wheel accelerations from successive samples, low-pass filtered.
    if !state.has_previous {
        state.previous_speeds_mps = speeds;
        state.wheel_accel_mps2 = [0.0; 4];
    }
    let alpha = dt_s / (p.wheel_accel_filter_s.max(0.0) + dt_s);
    for (i, &v) in speeds.iter().enumerate() {
        let raw = (v - state.previous_speeds_mps[i]) / dt_s;
        state.wheel_accel_mps2[i] += alpha * (raw - state.wheel_accel_mps2[i]);
    }
    state.previous_speeds_mps = speeds;

    let first_sample = !state.has_previous;
    state.has_previous = true;
    update_reference(p, state, &speeds, dt_s, first_sample, brake_on);

    let v_ref = state.reference_speed_mps;
    for (i, &v) in speeds.iter().enumerate() {
        // The slip the thresholds see: beyond the tolerance (see `slip_speed_tolerance_mps`).
        state.slip_ratio[i] = if v_ref > 0.0 {
            (v_ref - v - p.slip_speed_tolerance_mps) / v_ref
        } else {
            0.0
        };
    }

    // Rule 1: no modulation without brake or near standstill.
    if !brake_on || v_ref < p.cutoff_speed_mps {
        state.release_control();
        state.valves = [Valve::Build; 4];
        return state.valves;
    }

    let window = slip_window_scale(p, state);
    let mut cmd = [Valve::Build; 4];
    for (i, c) in cmd.iter_mut().enumerate() {
        *c = wheel_command(p, state, i, dt_s, window);
    }

    // Select-low on the rear axle. When both rear wheels are rebuilding, their pulse trains may
    // be out of phase, and "the more critical of the two" would then hold forever: both follow
    // the pulses of the wheel with more slip instead.
    if p.rear_select_low {
        let rear = if state.rebuilding[2] && state.rebuilding[3] {
            if state.slip_ratio[2] >= state.slip_ratio[3] {
                cmd[2]
            } else {
                cmd[3]
            }
        } else {
            cmd[2].most_critical(cmd[3])
        };
        cmd[2] = rear;
        cmd[3] = rear;
    }

    // Yaw-moment build-up delay on the front axle.
    if state.yaw_high_side.is_none() {
        // The first hold or dump on one front wheel while the other still builds: holding
        // back the high side from then on keeps both sides at the pressure they reached together.
        let limited = |w: usize| state.in_control[w] || cmd[w] != Valve::Build;
        state.yaw_high_side = match (limited(0), limited(1)) {
            (true, false) => Some(1),
            (false, true) => Some(0),
            _ => None,
        };
    }
    match state.yaw_high_side {
        Some(h) if state.yaw_split_s < p.yaw_delay_time_s => {
            state.yaw_split_s += dt_s;
            // The high side takes the low side's command (select-low on the front axle: the
            // same valve times from the same start give the same pressure) and builds beyond it
            // only in the yaw pulses, so its pressure creeps above the low side's instead of
            // jumping to its own friction limit. Its own dumps still go first. (Its own rebuild
            // pulses would be out of phase with the low side's, and requiring both would drain
            // it: it would follow every dump and rarely a build.)
            let allowance = pulse(
                &mut state.yaw_pulse_s,
                p.yaw_build_pulse_on_s,
                p.yaw_build_pulse_period_s,
                dt_s,
            );
            let (own, low) = (cmd[h], cmd[1 - h]);
            if own == Valve::Dump {
                // A wheel held to the low side's pressure that needs a dump of its own is on no
                // better a surface: not split-μ (on a uniform surface one front wheel is merely
                // dumped first), or it has reached its own limit. The delay ends.
                state.yaw_split_s = p.yaw_delay_time_s;
            }
            cmd[h] = if own == Valve::Dump || low == Valve::Dump {
                Valve::Dump
            } else if low == Valve::Build || allowance == Valve::Build {
                Valve::Build
            } else {
                Valve::Hold
            };
        }
        _ => state.yaw_pulse_s = 0.0,
    }

    state.valves = cmd;
    cmd
}

#[cfg(test)]
mod tests;
