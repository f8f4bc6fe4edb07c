//! A dynamometer driver: follows a target-speed trace by commanding one normalised longitudinal
//! demand u ∈ [−1, 1], positive the fraction of the maximum drive force, negative the fraction of
//! the full brake pedal. Like a test driver it combines
//!
//! * feed-forward: the force the vehicle needs to follow the trace, m·a_ref + F_res, from the
//!   trace's slope read over a window around now ([`target`]) and the vehicle's resistance;
//! * PI feedback on the speed error e = v_ref − v, as an acceleration kp·e + ki·∫e, for what the
//!   feed-forward gets wrong (mass, resistance, the brake's real gain, lags);
//! * anti-windup: the integral stops growing while the demand is saturated in the direction the
//!   error pushes, and is bounded;
//! * a dead band with hysteresis between the pedals: a driver on the throttle lifts off (coasts)
//!   for a small negative force need and only goes to the brake when the need exceeds the band,
//!   and the other way round, so noise in a 1 Hz trace does not hop the foot between pedals;
//! * a stop hold: at rest with the trace at rest it keeps the brake pressed and clears the
//!   integral, as a driver waiting at a stop does, so the vehicle neither creeps nor winds up.
//!
//! The required force F = m·(a_ref + kp·e + ki·∫e) + F_res maps to the demand as
//! u = F / F_drive,max for F ≥ 0 and u = F / (m·a_brake,max) for F < 0: the driver assumes the
//! drive force and the braking deceleration are proportional to their pedals, the feedback
//! absorbing what is not. Resistance is counted in both: it helps a deceleration, so the brake is
//! only used for the part coasting does not give.
//!
//! All functions are pure in parameters and inputs; the state ([`DriverState`]) is owned and
//! stepped by the caller.

use serde::{Deserialize, Serialize};

use super::cycle::{Cursor, Schedule};
use super::validate::{self, Check, Kind};

/// The driver that follows a drive cycle (the `[cycle_driver]` section).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct DriverParams {
    /// Mass the feed-forward assumes, kg (include the rotating parts' equivalent mass if known).
    /// Default 2460 kg, the light truck's curb mass.
    pub mass_kg: f64,
    /// Drive force at full demand (u = 1), N. Default 8000 N, ≈ 3.2 m/s² on 2460 kg: more than
    /// the UDDS's steepest 1.48 m/s² plus resistance, so the drive side does not saturate there.
    pub max_drive_force_n: f64,
    /// Deceleration the driver expects from the full pedal (u = −1), m/s². Default 9 m/s², about
    /// what a car's brakes give on dry asphalt.
    pub max_brake_decel_mps2: f64,
    /// Proportional gain, acceleration per speed error, 1/s. Default 2 /s, with the integral gain
    /// below a critically damped error (ω = 1 rad/s): well inside what brake hydraulics with
    /// tens of ms of lag follow, and soft enough not to excite the tyres.
    pub kp_per_s: f64,
    /// Integral gain, acceleration per integrated speed error, 1/s². Default 1 /s².
    pub ki_per_s2: f64,
    /// The half-width of the window over which the trace's slope is read for the feed-forward, s:
    /// the driver looks this far ahead (and remembers as far back). Default 0.5 s. The window is
    /// centred so that each change of slope is anticipated without running ahead of the trace
    /// (a window reaching only ahead, T long, puts a plant without lag T/2 ahead of the trace
    /// after every change of slope), and it turns the 1 Hz trace's slope steps into ramps, so the
    /// demand has no jumps. 0 reads the slope at the instant.
    pub preview_s: f64,
    /// How far the window's centre is moved ahead, s: the lag from demand to acceleration of the
    /// plant (pedal to brake pressure, motor torque response), which a feed-forward this much
    /// ahead cancels. Default 0 s, for a plant whose acceleration follows the demand at once; the
    /// feedback takes up lags of a few tens of ms.
    pub lag_compensation_s: f64,
    /// Half-width of the dead band between the pedals, as an acceleration, m/s². Default
    /// 0.1 m/s²: wider than the wobble of the UDDS's force need around zero in its cruising
    /// stretches, small enough that the coasting it causes costs at most 0.1 m/s² for the moment
    /// the integral takes to cross it.
    pub pedal_dead_band_mps2: f64,
    /// Bound on the integral's part of the commanded acceleration, m/s². Default 1 m/s²: enough
    /// for a 30 % error in the assumed mass or brake gain at the trace's usual accelerations.
    pub integral_limit_mps2: f64,
    /// Speed below which the vehicle and the trace count as at rest, m/s. Default 0.1 m/s.
    pub standstill_speed_mps: f64,
    /// Brake demand held at rest, fraction of the full pedal. Default 0.3, ≈ 2.7 m/s² worth of
    /// brake, ample to hold the vehicle without the driver standing on the pedal.
    pub hold_demand: f64,
}

impl Default for DriverParams {
    fn default() -> Self {
        DriverParams {
            mass_kg: 2460.0,
            max_drive_force_n: 8000.0,
            max_brake_decel_mps2: 9.0,
            kp_per_s: 2.0,
            ki_per_s2: 1.0,
            preview_s: 0.5,
            lag_compensation_s: 0.0,
            pedal_dead_band_mps2: 0.1,
            integral_limit_mps2: 1.0,
            standstill_speed_mps: 0.1,
            hold_demand: 0.3,
        }
    }
}

impl DriverParams {
    /// The gains, the preview, the dead band and the integral's bound may be 0 (that part of the
    /// driver switched off), none of them negative.
    pub fn validate(&self) -> Result<(), String> {
        const KP: Kind = Kind {
            noun: "a gain",
            unit: "1/s",
        };
        const KI: Kind = Kind {
            noun: "a gain",
            unit: "1/s²",
        };
        Check::new("cycle_driver")
            .within("mass_kg", self.mass_kg, 100.0, 1e5, validate::MASS)
            .above(
                "max_drive_force_n",
                self.max_drive_force_n,
                0.0,
                1e6,
                validate::FORCE,
            )
            .above(
                "max_brake_decel_mps2",
                self.max_brake_decel_mps2,
                0.0,
                100.0,
                validate::ACCEL,
            )
            .within("kp_per_s", self.kp_per_s, 0.0, 1000.0, KP)
            .within("ki_per_s2", self.ki_per_s2, 0.0, 1000.0, KI)
            .within("preview_s", self.preview_s, 0.0, 60.0, validate::TIME)
            .within(
                "lag_compensation_s",
                self.lag_compensation_s,
                0.0,
                10.0,
                validate::TIME,
            )
            .within(
                "pedal_dead_band_mps2",
                self.pedal_dead_band_mps2,
                0.0,
                10.0,
                validate::ACCEL,
            )
            .within(
                "integral_limit_mps2",
                self.integral_limit_mps2,
                0.0,
                100.0,
                validate::ACCEL,
            )
            .within(
                "standstill_speed_mps",
                self.standstill_speed_mps,
                0.0,
                5.0,
                validate::SPEED,
            )
            .within("hold_demand", self.hold_demand, 0.0, 1.0, validate::RATIO)
            .finish()
    }
}

/// The pedal the driver's foot is on; the other one is released.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Pedal {
    /// The drive pedal; lifted within the dead band, the vehicle coasts.
    Drive,
    /// Where a test starts: at rest, on the brake.
    #[default]
    Brake,
}

/// What the driver remembers between steps.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
pub struct DriverState {
    /// ∫ (v_ref − v) dt, m.
    pub speed_error_integral_m: f64,
    /// The pedal in use, for the hysteresis of the dead band.
    pub pedal: Pedal,
}

/// What the driver reads off the trace at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// Target speed now, m/s: the speed the error is taken against.
    pub speed_mps: f64,
    /// Feed-forward acceleration, m/s²: the trace's mean slope over
    /// [t + lag − preview, t + lag + preview] (the slope at t + lag if preview is 0).
    pub accel_mps2: f64,
}

/// The target speed and feed-forward acceleration at `t_s`.
pub fn target(p: &DriverParams, schedule: &Schedule, t_s: f64) -> Target {
    target_from(p, schedule, &mut TargetCursors::default(), t_s)
}

/// Where the driver's three lookups (now, the preview's start and its end) last landed in the
/// schedule: a driver stepping through a cycle finds each in a step or two.
#[derive(Debug, Clone, Copy, Default)]
pub struct TargetCursors {
    now: Cursor,
    preview_start: Cursor,
    preview_end: Cursor,
}

/// [`target`], each lookup started from its cursor (the same values).
pub fn target_from(
    p: &DriverParams,
    schedule: &Schedule,
    cursors: &mut TargetCursors,
    t_s: f64,
) -> Target {
    let centre = t_s + p.lag_compensation_s.max(0.0);
    let half = p.preview_s.max(0.0);
    Target {
        speed_mps: schedule.speed_at_from(&mut cursors.now, t_s),
        accel_mps2: schedule.mean_accel_from(
            &mut cursors.preview_start,
            &mut cursors.preview_end,
            centre - half,
            centre + half,
        ),
    }
}

/// One driver step: the demand u ∈ [−1, 1] for the next `dt_s`, updating the state.
///
/// `target_accel_mps2` is the feed-forward acceleration ([`target`] gives it with the preview);
/// `resistance_n` the force the driver expects to oppose motion at `actual_speed_mps` (rolling,
/// aerodynamic, bench), ≥ 0 when moving forward. A non-finite input gives 0 (both pedals
/// released) and leaves the state as it was, so one bad sample cannot poison the integral.
pub fn demand(
    p: &DriverParams,
    s: &mut DriverState,
    target_speed_mps: f64,
    target_accel_mps2: f64,
    actual_speed_mps: f64,
    resistance_n: f64,
    dt_s: f64,
) -> f64 {
    let inputs = [
        target_speed_mps,
        target_accel_mps2,
        actual_speed_mps,
        resistance_n,
        dt_s,
    ];
    if inputs.iter().any(|x| !x.is_finite()) {
        return 0.0;
    }
    let dt = dt_s.max(0.0);

    // At rest and told to stay there: hold the brake. The integral is cleared because what it
    // learnt while braking (the brake's real gain) is wrong for the drive-away that follows.
    let rest = p.standstill_speed_mps;
    if target_speed_mps <= rest && target_accel_mps2 <= 0.0 && actual_speed_mps.abs() <= rest {
        s.speed_error_integral_m = 0.0;
        s.pedal = Pedal::Brake;
        return -p.hold_demand.clamp(0.0, 1.0);
    }

    let error = target_speed_mps - actual_speed_mps;
    let accel = target_accel_mps2 + p.kp_per_s * error + p.ki_per_s2 * s.speed_error_integral_m;
    let force = p.mass_kg * accel + resistance_n;
    let raw = if force >= 0.0 {
        force / p.max_drive_force_n
    } else {
        force / (p.mass_kg * p.max_brake_decel_mps2)
    };
    // Only 0/0 (no force asked of a side given no capacity) gives NaN; that asks for nothing.
    let raw = if raw.is_nan() { 0.0 } else { raw };

    // Change pedals only once the need is past the band on the other side; inside it, coast.
    let band_n = p.mass_kg * p.pedal_dead_band_mps2.max(0.0);
    s.pedal = match s.pedal {
        Pedal::Drive if force < -band_n => Pedal::Brake,
        Pedal::Brake if force > band_n => Pedal::Drive,
        pedal => pedal,
    };
    let u = match s.pedal {
        Pedal::Drive => raw.clamp(0.0, 1.0),
        Pedal::Brake => raw.clamp(-1.0, 0.0),
    };

    // Conditional integration: not while saturated in the direction the error pushes, where the
    // integral could only grow without effect and overshoot once the limit lifts.
    let pushing_saturated = (raw >= 1.0 && error > 0.0) || (raw <= -1.0 && error < 0.0);
    if !pushing_saturated {
        s.speed_error_integral_m += error * dt;
    }
    if p.ki_per_s2 > 0.0 {
        let bound = p.integral_limit_mps2.max(0.0) / p.ki_per_s2;
        // ∞/∞ is NaN, on which clamp panics; max/min keep the integral as it was.
        s.speed_error_integral_m = s.speed_error_integral_m.max(-bound).min(bound);
    }
    u
}

/// Drive force a demand asks for, N: its positive part times the maximum drive force.
pub fn drive_force_n(p: &DriverParams, demand: f64) -> f64 {
    if demand.is_finite() {
        demand.clamp(0.0, 1.0) * p.max_drive_force_n
    } else {
        0.0
    }
}

/// Brake-pedal fraction of a demand, 0 to 1: its negative part.
pub fn brake_fraction(demand: f64) -> f64 {
    if demand.is_finite() {
        (-demand).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Pedal force a demand asks for, N, given the force of the full pedal (e.g. the brake model's
/// full-braking pedal force).
pub fn pedal_force_n(demand: f64, full_pedal_force_n: f64) -> f64 {
    brake_fraction(demand) * full_pedal_force_n
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT_S: f64 = 1e-3;

    /// The toy vehicle: a point mass with resistance 300 N + ½·1.2·2·v², drive force u·8000 N,
    /// brakes giving u·9 m/s² of deceleration; a lag (first-order, on the demand) if asked.
    struct Toy {
        mass_kg: f64,
        lag_s: f64,
    }

    impl Toy {
        fn resistance_n(v: f64) -> f64 {
            300.0 + 0.5 * 1.2 * 2.0 * v * v
        }

        /// Acceleration at speed `v` with the effective demand `u`; at rest, resistance and
        /// brakes hold the vehicle rather than push it backwards.
        fn accel(&self, v: f64, u: f64) -> f64 {
            let a =
                (u.max(0.0) * 8000.0 - Self::resistance_n(v)) / self.mass_kg - (-u).max(0.0) * 9.0;
            if v <= 0.0 && a < 0.0 {
                0.0
            } else {
                a
            }
        }
    }

    #[derive(Debug)]
    struct Run {
        rms_kmh: f64,
        max_kmh: f64,
        sign_changes: usize,
        /// Shortest time on one pedal between two changes, s.
        min_dwell_s: f64,
        stops: usize,
    }

    fn run(p: &DriverParams, toy: &Toy, sc: &Schedule) -> Run {
        let mut s = DriverState::default();
        let (mut v, mut u_eff, mut t) = (sc.speed_mps[0], 0.0, sc.start_s());
        let (mut sum_sq, mut max_err, mut n) = (0.0, 0.0_f64, 0usize);
        let (mut last_sign, mut sign_changes) = (0.0_f64, 0usize);
        let (mut last_change_s, mut min_dwell_s) = (sc.start_s(), f64::INFINITY);
        let (mut stops, mut at_rest) = (0usize, true);
        let steps = (sc.duration_s() / DT_S).round() as usize;
        for _ in 0..steps {
            let tg = target(p, sc, t);
            let u = demand(
                p,
                &mut s,
                tg.speed_mps,
                tg.accel_mps2,
                v,
                Toy::resistance_n(v),
                DT_S,
            );
            assert!(
                u.is_finite() && (-1.0..=1.0).contains(&u),
                "demand {u} at t = {t}"
            );
            if u != 0.0 && u.signum() != last_sign {
                if last_sign != 0.0 {
                    sign_changes += 1;
                    min_dwell_s = min_dwell_s.min(t - last_change_s);
                    last_change_s = t;
                }
                last_sign = u.signum();
            }
            u_eff = if toy.lag_s > 0.0 {
                u_eff + (u - u_eff) * DT_S / toy.lag_s
            } else {
                u
            };
            v = (v + toy.accel(v, u_eff) * DT_S).max(0.0);
            t += DT_S;
            assert!(v.is_finite(), "speed {v} at t = {t}");
            let err = (v - sc.speed_at(t)) * 3.6;
            sum_sq += err * err;
            max_err = max_err.max(err.abs());
            n += 1;
            let rest = sc.speed_at(t) <= 1e-9;
            if rest && !at_rest {
                stops += 1;
            }
            at_rest = rest;
        }
        Run {
            rms_kmh: (sum_sq / n as f64).sqrt(),
            max_kmh: max_err,
            sign_changes,
            min_dwell_s,
            stops,
        }
    }

    fn trapezoid() -> Schedule {
        let kmh = 1.0 / 3.6;
        Schedule::from_samples(
            "trapezoid",
            vec![0.0, 2.0, 12.0, 32.0, 40.0, 45.0],
            vec![0.0, 0.0, 50.0 * kmh, 50.0 * kmh, 0.0, 0.0],
        )
        .unwrap()
    }

    fn udds() -> Schedule {
        super::super::cycle::udds()
    }

    /// Pedal changes the trace itself asks for: the sign of the force it needs, m·a + F_res, read
    /// as the driver reads it (same window and dead band, brake held at rest), every 1 ms.
    fn needed_sign_changes(p: &DriverParams, sc: &Schedule) -> usize {
        let mut s = DriverState::default();
        let (mut last, mut changes) = (0.0_f64, 0);
        let steps = (sc.duration_s() / DT_S).round() as usize;
        for k in 0..steps {
            let t = sc.start_s() + k as f64 * DT_S;
            let tg = target(p, sc, t);
            // With no error and no integral the driver's demand is the feed-forward alone.
            s.speed_error_integral_m = 0.0;
            let u = demand(
                p,
                &mut s,
                tg.speed_mps,
                tg.accel_mps2,
                tg.speed_mps,
                Toy::resistance_n(tg.speed_mps),
                DT_S,
            );
            if u != 0.0 && u.signum() != last {
                changes += usize::from(last != 0.0);
                last = u.signum();
            }
        }
        changes
    }

    const TOY: Toy = Toy {
        mass_kg: 2460.0,
        lag_s: 0.0,
    };

    #[test]
    fn follows_a_trapezoid() {
        let r = run(&DriverParams::default(), &TOY, &trapezoid());
        println!("trapezoid 0→50→0 km/h: {r:?}");
        assert!(r.rms_kmh < 0.5, "{r:?}");
        assert!(r.max_kmh < 1.0, "{r:?}");
        // Drive up, brake down, drive never again: one change, plus the launch from the hold.
        assert!(r.sign_changes <= 2, "{r:?}");
        assert_eq!(
            r.sign_changes,
            needed_sign_changes(&DriverParams::default(), &trapezoid())
        );
    }

    #[test]
    fn follows_the_udds() {
        let sc = udds();
        let r = run(&DriverParams::default(), &TOY, &sc);
        let needed = needed_sign_changes(&DriverParams::default(), &sc);
        println!(
            "UDDS: {r:?}, {:.1} sign changes per stop; the trace itself asks for {needed}",
            r.sign_changes as f64 / r.stops as f64
        );
        assert!(r.rms_kmh < 0.5, "{r:?}");
        assert!(r.max_kmh < 2.0, "{r:?}");
        // No chatter: at most a couple of pedal changes per stop beyond what the trace asks for,
        // and never two within a short time.
        assert!(r.sign_changes <= needed + 2 * r.stops, "{r:?}");
        assert!(r.min_dwell_s > 0.3, "{r:?}");
    }

    #[test]
    fn tolerates_a_wrong_mass_and_uses_the_lag_compensation() {
        let sc = trapezoid();
        let heavy = Toy {
            mass_kg: 2460.0 * 1.2,
            lag_s: 0.0,
        };
        let r = run(&DriverParams::default(), &heavy, &sc);
        println!("trapezoid, vehicle 20 % heavier than assumed: {r:?}");
        assert!(r.max_kmh < 2.0, "{r:?}");

        let lagged = Toy {
            mass_kg: 2460.0,
            lag_s: 0.2,
        };
        let plain = run(&DriverParams::default(), &lagged, &sc);
        let compensated = run(
            &DriverParams {
                lag_compensation_s: 0.2,
                ..Default::default()
            },
            &lagged,
            &sc,
        );
        println!(
            "trapezoid, 0.2 s plant lag: {plain:?} uncompensated, {compensated:?} compensated"
        );
        assert!(compensated.max_kmh < plain.max_kmh && compensated.rms_kmh < plain.rms_kmh);
    }

    #[test]
    fn standstill_holds_the_brake_without_nan() {
        let p = DriverParams::default();
        let mut s = DriverState {
            speed_error_integral_m: 3.0,
            pedal: Pedal::Drive,
        };
        for _ in 0..1000 {
            let u = demand(&p, &mut s, 0.0, 0.0, 0.0, Toy::resistance_n(0.0), DT_S);
            assert_eq!(u, -p.hold_demand);
        }
        assert_eq!(s.speed_error_integral_m, 0.0);
        // A zero step, and a bad input that must not reach the state.
        assert!(demand(&p, &mut s, 1.0, 0.5, 0.0, 300.0, 0.0).is_finite());
        let before = s;
        assert_eq!(demand(&p, &mut s, f64::NAN, 0.0, 0.0, 300.0, DT_S), 0.0);
        assert_eq!(s, before);
    }

    #[test]
    fn integral_does_not_wind_up_while_saturated() {
        let p = DriverParams::default();
        let mut s = DriverState::default();
        // Far below the target: full drive, and the integral stays where it was.
        for _ in 0..5000 {
            assert_eq!(demand(&p, &mut s, 30.0, 0.0, 1.0, 300.0, DT_S), 1.0);
        }
        assert_eq!(s.speed_error_integral_m, 0.0);
    }

    #[test]
    fn force_helpers() {
        let p = DriverParams::default();
        assert_eq!(drive_force_n(&p, 0.5), 4000.0);
        assert_eq!(drive_force_n(&p, -0.5), 0.0);
        assert_eq!(pedal_force_n(-0.5, 500.0), 250.0);
        assert_eq!(pedal_force_n(0.5, 500.0), 0.0);
        assert_eq!(pedal_force_n(f64::NAN, 500.0), 0.0);
        assert_eq!(brake_fraction(-2.0), 1.0);
    }
}
