//! Hydraulic brake model: pedal force → master-cylinder pressure →
//! wheel-cylinder pressure (through the ABS valves) → brake torque.
//!
//! The model is written in the CommonRoad style: every parameter lives in
//! [`BrakeParams`] with its unit in the field name, and every function is a
//! pure function of state, input and parameters. The host owns the states
//! (one master pressure, four wheel pressures, wheel order `[fl, fr, rl, rr]`)
//! and integrates the derivatives returned here with its own integrator.
//!
//! Pressures are gauge pressures in Pa (0 Pa = atmospheric, brakes released).
//!
//! # States and their derivatives
//!
//! * Master pressure `p_m`: follows the pedal's target pressure
//!   `p_t = min(k_pedal · F_pedal, p_max)` as a first-order lag whose rate is
//!   limited ([`master_pressure_rate`]).
//! * Wheel pressure `p_w`: depends on the ABS valve ([`Valve`]) of its
//!   wheel ([`wheel_pressure_rate`]).
//!
//! Brake torque is `T_b = K_axle · p_w` ([`brake_torque_nm`]); it is returned
//! as a magnitude and the host applies it against the wheel's rotation.

use serde::{Deserialize, Serialize};

use super::validate::{self, Check, Kind};

/// Position of one wheel's ABS valve pair (inlet + outlet valve).
///
/// Ordered by how critical the command is: a controller that has to merge
/// two commands for one valve (select-low) takes the larger one
/// (`Dump > Hold > Build`), see [`Valve::most_critical`].
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Deserialize, Serialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Valve {
    /// Inlet open, outlet closed: the wheel cylinder is fed from the master
    /// cylinder. This is also the state without ABS intervention.
    #[default]
    Build,
    /// Inlet and outlet closed: the wheel pressure is held.
    Hold,
    /// Inlet closed, outlet open: the wheel pressure is released into the
    /// low-pressure accumulator.
    Dump,
}

impl Valve {
    /// Numeric code for logging: 0 build, 1 hold, 2 dump.
    pub fn phase_code(self) -> f64 {
        match self {
            Valve::Build => 0.0,
            Valve::Hold => 1.0,
            Valve::Dump => 2.0,
        }
    }

    /// The more critical of two commands (`Dump > Hold > Build`).
    pub fn most_critical(self, other: Valve) -> Valve {
        self.max(other)
    }
}

/// Parameters of the hydraulic brake system.
///
/// Defaults describe a light truck (2460 kg, wheelbase 3.36 m, CG 1.595 m
/// behind the front axle, CG height 0.7 m, dynamic tyre radius 0.37 m) with a
/// boosted pedal that saturates at 10 MPa (100 bar).
///
/// Brake gains (per wheel), sized at full pedal, `p_max = 10 MPa`:
///
/// ```text
/// weight            W   = 2460 kg · 9.81 m/s²                  = 24 133 N
/// rear lever        b   = 3.36 m − 1.595 m                       = 1.765 m
/// front axle load at 1.0 g deceleration (load transfer h/L · W · 1.0):
///                   Fzf = W · (b + 0.7 m · 1.0) / 3.36 m          = 17 704 N
///                   Fzr = W − Fzf                                 =  6 428 N
/// front axle torque for 1.0 g worth of brake force on that load:
///                   Fzf · 1.0 · 0.37 m                            =  6 551 N·m
///                   per wheel 3 275 N·m at 10 MPa → K_front ≈ 3.3e-4 N·m/Pa
///                   (gives 2 · 3.3e-4 · 1e7 / 0.37 = 17 838 N = 1.01 · Fzf)
/// rear: K_rear = 1.6e-4 N·m/Pa → 1 600 N·m per wheel at 10 MPa,
///                   2 · 1.6e-4 · 1e7 / 0.37 = 8 649 N = 1.35 · Fzr
/// whole vehicle:    17 838 N + 8 649 N = 26 487 N = 1.10 g
/// ```
///
/// Table 1's mass is the curb weight: the rear brakes of a light truck are sized for the laden
/// rear axle, so the empty truck has rear brake to spare. A rear sized for the empty truck's
/// 1.0 g (1.1e-4 N·m/Pa, 0.93 · Fzr) would fall short of its friction peak on the high-μ
/// surface (at 0.78 g the rear wheels need about 1 140 N·m each at the peak) and would never
/// come under ABS there, where the paper's rear wheels cycle. Without ABS this rear locks
/// first on high μ (front share 67 % against the ideal 69 % at 0.78 g); with ABS, select-low
/// keeps it stable.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct BrakeParams {
    /// Pedal gain of the booster + master cylinder: target master pressure
    /// per newton of pedal force. Default 25 000 Pa/N (10 MPa at 400 N).
    pub pedal_gain_pa_per_n: f64,
    /// Saturation (run-out) pressure of the booster. Default 10 MPa.
    pub master_pressure_max_pa: f64,
    /// Time constant with which the master pressure approaches its target
    /// when the rate limits are not active. Default 0.02 s. It keeps the
    /// derivative continuous near the target so that an explicit integrator
    /// settles instead of chattering around it.
    pub master_time_constant_s: f64,
    /// Largest rate of master pressure rise (pedal apply speed and booster
    /// capacity). Default 50 MPa/s (0 → 10 MPa in 0.2 s).
    pub master_rise_rate_max_pa_per_s: f64,
    /// Largest rate of master pressure fall (pedal release). Default
    /// 100 MPa/s.
    pub master_fall_rate_max_pa_per_s: f64,
    /// Time constant of the wheel pressure following the master pressure
    /// through an open inlet valve (Build), and of the return flow through
    /// the inlet valve's check valve when the master pressure is below the
    /// wheel pressure. Default 0.03 s.
    pub build_time_constant_s: f64,
    /// Time constant of the wheel pressure decaying to the low-pressure
    /// accumulator (≈ 0 Pa gauge) through an open outlet valve (Dump).
    /// Default 0.02 s.
    pub dump_time_constant_s: f64,
    /// Brake gain of each front wheel: torque per wheel-cylinder pressure.
    /// Default 3.3e-4 N·m/Pa (see the sizing above).
    pub front_gain_nm_per_pa: f64,
    /// Brake gain of each rear wheel. Default 1.6e-4 N·m/Pa.
    pub rear_gain_nm_per_pa: f64,
    /// Response time of the brake system: the master cylinder acts on the pedal force of this
    /// long ago (a pure delay, linearly interpolated between steps, so that a fit can move it
    /// by less than a step). The brake light switch sits on the pedal and is not delayed, so
    /// the delay is part of the braking time, as the response time of UN R13 is (its Annex 6
    /// allows a compressed-air system 0.6 s to 75 % of the cylinder pressure; a hydraulic one
    /// responds within a few tenths). Default 0 s.
    pub response_delay_s: f64,
}

impl Default for BrakeParams {
    fn default() -> Self {
        Self {
            pedal_gain_pa_per_n: 25_000.0,
            master_pressure_max_pa: 10.0e6,
            master_time_constant_s: 0.02,
            master_rise_rate_max_pa_per_s: 50.0e6,
            master_fall_rate_max_pa_per_s: 100.0e6,
            build_time_constant_s: 0.03,
            dump_time_constant_s: 0.02,
            front_gain_nm_per_pa: 3.3e-4,
            rear_gain_nm_per_pa: 1.6e-4,
            response_delay_s: 0.0,
        }
    }
}

impl BrakeParams {
    /// Time constants and rates may be as short or fast as wanted (a first-order step shorter
    /// than the integration step settles in one step); the brake gains may be 0, a circuit that
    /// does not brake.
    pub fn validate(&self) -> Result<(), String> {
        const GAIN_PEDAL: Kind = Kind {
            noun: "a pedal gain",
            unit: "Pa/N",
        };
        const GAIN_BRAKE: Kind = Kind {
            noun: "a brake gain",
            unit: "N·m/Pa",
        };
        Check::new("brake")
            .above(
                "pedal_gain_pa_per_n",
                self.pedal_gain_pa_per_n,
                0.0,
                1e6,
                GAIN_PEDAL,
            )
            .above(
                "master_pressure_max_pa",
                self.master_pressure_max_pa,
                0.0,
                1e8,
                validate::PRESSURE,
            )
            .above(
                "master_time_constant_s",
                self.master_time_constant_s,
                0.0,
                10.0,
                validate::TIME_CONSTANT,
            )
            .above(
                "master_rise_rate_max_pa_per_s",
                self.master_rise_rate_max_pa_per_s,
                0.0,
                1e11,
                validate::PRESSURE_RATE,
            )
            .above(
                "master_fall_rate_max_pa_per_s",
                self.master_fall_rate_max_pa_per_s,
                0.0,
                1e11,
                validate::PRESSURE_RATE,
            )
            .above(
                "build_time_constant_s",
                self.build_time_constant_s,
                0.0,
                10.0,
                validate::TIME_CONSTANT,
            )
            .above(
                "dump_time_constant_s",
                self.dump_time_constant_s,
                0.0,
                10.0,
                validate::TIME_CONSTANT,
            )
            .within(
                "front_gain_nm_per_pa",
                self.front_gain_nm_per_pa,
                0.0,
                0.1,
                GAIN_BRAKE,
            )
            .within(
                "rear_gain_nm_per_pa",
                self.rear_gain_nm_per_pa,
                0.0,
                0.1,
                GAIN_BRAKE,
            )
            .within(
                "response_delay_s",
                self.response_delay_s,
                0.0,
                2.0,
                validate::TIME,
            )
            .finish()
    }
}

/// The pedal force the master cylinder acts on, `response_delay_s` behind the pedal: the pedal's
/// samples over the delay, read back linearly interpolated. Before the first sample of the
/// delay has passed, the pedal was at rest (0 N). With no delay it is the pedal itself.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ResponseDelay {
    /// (time, pedal force N) of the samples not yet passed, oldest first.
    samples: std::collections::VecDeque<(f64, f64)>,
    elapsed_s: f64,
}

impl ResponseDelay {
    /// Records the pedal force `dt_s` after the previous sample and returns the force
    /// `delay_s` earlier.
    pub fn push(&mut self, pedal_force_n: f64, dt_s: f64, delay_s: f64) -> f64 {
        if !(delay_s > 0.0) {
            return pedal_force_n;
        }
        self.elapsed_s += dt_s;
        self.samples.push_back((self.elapsed_s, pedal_force_n));
        let wanted_s = self.elapsed_s - delay_s;
        // Keep one sample at or before the wanted time, to interpolate from.
        while self.samples.len() >= 2 && self.samples[1].0 <= wanted_s {
            self.samples.pop_front();
        }
        let (t0, f0) = self.samples[0];
        if wanted_s < t0 {
            // Earlier than anything recorded: between rest (0 N at time 0) and the first sample.
            return if t0 > 0.0 && wanted_s > 0.0 {
                f0 * wanted_s / t0
            } else {
                0.0
            };
        }
        match self.samples.get(1) {
            Some(&(t1, f1)) if t1 > t0 => f0 + (f1 - f0) * (wanted_s - t0) / (t1 - t0),
            _ => f0,
        }
    }
}

/// Master pressure the pedal asks for: `k_pedal · F`, limited to
/// `[0, p_max]`. A negative or non-finite pedal force counts as no pedal.
pub fn master_target_pa(p: &BrakeParams, pedal_force_n: f64) -> f64 {
    let force = if pedal_force_n.is_finite() {
        pedal_force_n.max(0.0)
    } else {
        0.0
    };
    // max/min rather than clamp, which panics on a negative or NaN p_max (refused by
    // `BrakeParams::validate`, but this is a public function).
    (p.pedal_gain_pa_per_n * force)
        .max(0.0)
        .min(p.master_pressure_max_pa)
}

/// Time derivative of the master-cylinder pressure (Pa/s).
///
/// `dp_m/dt = clamp((p_t − p_m) / τ_m, −r_fall, r_rise)` with the target
/// `p_t` from [`master_target_pa`]. Far from the target the pressure moves
/// at the rate limit (a ramp); close to it, it settles exponentially.
pub fn master_pressure_rate(p: &BrakeParams, pedal_force_n: f64, master_pa: f64) -> f64 {
    let target = master_target_pa(p, pedal_force_n);
    // max/min rather than clamp, which panics on limits that cross or are NaN.
    ((target - master_pa) / p.master_time_constant_s)
        .max(-p.master_fall_rate_max_pa_per_s)
        .min(p.master_rise_rate_max_pa_per_s)
}

/// Time derivative of one wheel-cylinder pressure (Pa/s).
///
/// * `Build`: first order toward the master pressure,
///   `(p_m − p_w) / τ_build` (this also lowers `p_w` when the driver eases
///   off the pedal).
/// * `Hold`: 0 — except when the master pressure is below the wheel
///   pressure: the check valve across the inlet valve then lets the brake
///   fluid return, `(p_m − p_w) / τ_build`, so that releasing the pedal
///   always releases the brake and `p_w` cannot stay above `p_m`.
/// * `Dump`: first order toward the low-pressure accumulator (0 Pa gauge),
///   `−p_w / τ_dump`; the check valve return is added the same way if the
///   master pressure is lower still (it only makes the pressure fall faster).
///
/// With a constant master pressure `p_m ≥ 0` the interval `[0, p_m]` is
/// invariant: at `p_w = 0` no rate is negative, at `p_w = p_m` none is
/// positive. If the master pressure falls, the wheel pressure lags behind it
/// by at most `r_fall · τ_build` (first-order tracking of a ramp).
pub fn wheel_pressure_rate(p: &BrakeParams, master_pa: f64, wheel_pa: f64, valve: Valve) -> f64 {
    let master = master_pa.max(0.0);
    let toward_master = (master - wheel_pa) / p.build_time_constant_s;
    let check_valve_return = toward_master.min(0.0);
    match valve {
        Valve::Build => toward_master,
        Valve::Hold => check_valve_return,
        Valve::Dump => {
            let dump = -wheel_pa.max(0.0) / p.dump_time_constant_s;
            dump + check_valve_return
        }
    }
}

/// Magnitude of the brake torque of one wheel (N·m), `K_axle · p_w`.
///
/// `wheel_index` follows `[fl, fr, rl, rr]`: 0 and 1 use the front gain,
/// 2 and 3 the rear gain. A negative pressure gives no torque. The host
/// applies the torque against the wheel's direction of rotation.
///
/// # Panics
/// If `wheel_index >= 4`.
pub fn brake_torque_nm(p: &BrakeParams, wheel_index: usize, wheel_pa: f64) -> f64 {
    let gain = [
        p.front_gain_nm_per_pa,
        p.front_gain_nm_per_pa,
        p.rear_gain_nm_per_pa,
        p.rear_gain_nm_per_pa,
    ][wheel_index];
    gain * wheel_pa.max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1.0)
    }

    #[test]
    fn limits_that_validation_refuses_do_not_panic() {
        // Crossed or NaN limits would make `clamp` panic; the functions stay total.
        let p = BrakeParams {
            master_pressure_max_pa: -1.0,
            master_fall_rate_max_pa_per_s: f64::NAN,
            ..BrakeParams::default()
        };
        assert!(p.validate().is_err());
        assert_eq!(master_target_pa(&p, 200.0), -1.0);
        assert!(master_pressure_rate(&p, 200.0, 0.0) <= p.master_rise_rate_max_pa_per_s);
        let q = BrakeParams {
            master_rise_rate_max_pa_per_s: -5.0,
            master_fall_rate_max_pa_per_s: -5.0,
            ..BrakeParams::default()
        };
        assert_eq!(master_pressure_rate(&q, 200.0, 0.0), -5.0);
    }

    #[test]
    fn the_response_delay_passes_the_pedal_through_late_and_interpolated() {
        // Without a delay the pedal is the acting force.
        let mut none = ResponseDelay::default();
        assert_eq!(none.push(123.0, 0.001, 0.0), 123.0);
        // A ramp of 1 N per step of 1 ms (at 1 ms, 2 ms, …): 25 ms behind, the acting force at
        // the k-th step is the ramp's value 25 steps earlier, 0 before the ramp began.
        let (dt, delay) = (0.001, 0.025);
        let mut d = ResponseDelay::default();
        for k in 1..=200 {
            let acting = d.push(k as f64, dt, delay);
            let want = (k as f64 - 25.0).max(0.0);
            assert!(
                (acting - want).abs() < 1e-9,
                "step {k}: {acting} against {want}"
            );
        }
        // A delay between samples reads the pedal linearly between them: 2.5 ms behind a ramp
        // of 1 N per ms is 2.5 N less.
        let mut half = ResponseDelay::default();
        let mut last = 0.0;
        for k in 1..=20 {
            last = half.push(k as f64, dt, 0.0025);
        }
        assert!((last - 17.5).abs() < 1e-9, "{last}");
        // A step of the pedal arrives whole after the delay, not before.
        let mut step = ResponseDelay::default();
        let forces: Vec<f64> = (0..100)
            .map(|k| step.push(if k >= 10 { 500.0 } else { 0.0 }, dt, 0.05))
            .collect();
        assert!(forces[..59].iter().all(|&f| f == 0.0), "{forces:?}");
        assert_eq!(forces[60], 500.0);
        // Only the delay's samples are kept.
        assert!(step.samples.len() <= 52, "{}", step.samples.len());
    }

    #[test]
    fn master_target_gain_and_saturation() {
        let p = BrakeParams::default();
        assert_eq!(master_target_pa(&p, 200.0), 5.0e6);
        assert_eq!(master_target_pa(&p, 400.0), 10.0e6);
        assert_eq!(master_target_pa(&p, 1000.0), 10.0e6);
        assert_eq!(master_target_pa(&p, -50.0), 0.0);
        assert_eq!(master_target_pa(&p, f64::NAN), 0.0);
    }

    #[test]
    fn master_rate_hand_computed() {
        let p = BrakeParams::default();
        // Far below target: (5e6 − 0) / 0.02 = 2.5e8 → limited to 5e7.
        assert!(close(master_pressure_rate(&p, 200.0, 0.0), 50.0e6, 1e-12));
        // Close to target: (5e6 − 4.9e6) / 0.02 = 5e6, inside the limits.
        assert!(close(master_pressure_rate(&p, 200.0, 4.9e6), 5.0e6, 1e-9));
        // At target: 0.
        assert_eq!(master_pressure_rate(&p, 200.0, 5.0e6), 0.0);
        // Saturated pedal: target 10 MPa; (10e6 − 9.5e6) / 0.02 = 2.5e7.
        assert!(close(master_pressure_rate(&p, 1000.0, 9.5e6), 25.0e6, 1e-9));
        // Release: (0 − 5e6) / 0.02 = −2.5e8 → limited to −1e8.
        assert!(close(master_pressure_rate(&p, 0.0, 5.0e6), -100.0e6, 1e-12));
        // Partial release inside the limit: (4e6 − 5e6) / 0.02 = −5e7.
        assert!(close(master_pressure_rate(&p, 160.0, 5.0e6), -50.0e6, 1e-9));
    }

    #[test]
    fn master_ramp_reaches_target_in_expected_time() {
        let p = BrakeParams::default();
        let dt = 1e-4;
        let mut pm = 0.0;
        let mut t = 0.0;
        while pm < 0.99 * p.master_pressure_max_pa {
            pm += master_pressure_rate(&p, 1000.0, pm) * dt;
            t += dt;
            assert!(t < 1.0, "master pressure never reached its target");
        }
        // Ramp at 50 MPa/s until 1 MPa below target (0.18 s), then an
        // exponential tail with τ = 0.02 s: 0.02 · ln(1e6 / 1e5) = 0.046 s.
        assert!((0.2..0.25).contains(&t), "t = {t}");
    }

    #[test]
    fn wheel_rate_hand_computed() {
        let p = BrakeParams::default();
        // Build: (10e6 − 4e6) / 0.03 = 2e8.
        assert!(close(
            wheel_pressure_rate(&p, 10e6, 4e6, Valve::Build),
            2.0e8,
            1e-12
        ));
        // Build with the master below the wheel: (3e6 − 4e6) / 0.03.
        assert!(close(
            wheel_pressure_rate(&p, 3e6, 4e6, Valve::Build),
            -1e6 / 0.03,
            1e-12
        ));
        // Hold: nothing moves.
        assert_eq!(wheel_pressure_rate(&p, 10e6, 4e6, Valve::Hold), 0.0);
        // Hold after the pedal was eased: check valve return (3e6 − 4e6) / 0.03.
        assert!(close(
            wheel_pressure_rate(&p, 3e6, 4e6, Valve::Hold),
            -1e6 / 0.03,
            1e-12
        ));
        // Dump: −4e6 / 0.02 = −2e8.
        assert!(close(
            wheel_pressure_rate(&p, 10e6, 4e6, Valve::Dump),
            -2.0e8,
            1e-12
        ));
        // Dump with the pedal released: −4e6 / 0.02 + (0 − 4e6) / 0.03.
        let expected = -2.0e8 - 4e6 / 0.03;
        assert!(close(
            wheel_pressure_rate(&p, 0.0, 4e6, Valve::Dump),
            expected,
            1e-12
        ));
        // Empty cylinder: dump and hold give 0, build fills.
        assert_eq!(wheel_pressure_rate(&p, 10e6, 0.0, Valve::Dump), 0.0);
        assert_eq!(wheel_pressure_rate(&p, 10e6, 0.0, Valve::Hold), 0.0);
        assert!(wheel_pressure_rate(&p, 10e6, 0.0, Valve::Build) > 0.0);
    }

    #[test]
    fn wheel_rate_keeps_interval_invariant() {
        let p = BrakeParams::default();
        for &pm in &[0.0, 1e5, 3e6, 10e6] {
            for v in [Valve::Build, Valve::Hold, Valve::Dump] {
                assert!(wheel_pressure_rate(&p, pm, 0.0, v) >= 0.0, "{v:?} at 0 Pa");
                assert!(
                    wheel_pressure_rate(&p, pm, pm, v) <= 0.0,
                    "{v:?} at p_m = {pm}"
                );
            }
        }
    }

    /// Small deterministic pseudo-random generator (no dependencies).
    struct Lcg(u64);
    impl Lcg {
        fn next_f64(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Euler-integrates master and wheel pressures under a pedal schedule
    /// and random valve commands (new ones every 2 ms); returns the largest
    /// excess of a wheel pressure over the master pressure. Panics on a
    /// negative pressure.
    fn largest_excess_over_master(pedal_n: impl Fn(usize, &mut Lcg) -> f64) -> f64 {
        let p = BrakeParams::default();
        let dt = 1e-4;
        let mut rng = Lcg(42);
        let mut pm = 0.0_f64;
        let mut pw = [0.0_f64; 4];
        let mut valves = [Valve::Build; 4];
        let mut pedal = 0.0;
        let mut max_excess = f64::NEG_INFINITY;
        for k in 0..200_000 {
            if k % 500 == 0 {
                pedal = pedal_n(k, &mut rng);
            }
            if k % 20 == 0 {
                for v in valves.iter_mut() {
                    *v = match (rng.next_f64() * 3.0) as u32 {
                        0 => Valve::Build,
                        1 => Valve::Hold,
                        _ => Valve::Dump,
                    };
                }
            }
            let dpm = master_pressure_rate(&p, pedal, pm);
            for i in 0..4 {
                pw[i] += wheel_pressure_rate(&p, pm, pw[i], valves[i]) * dt;
            }
            pm += dpm * dt;
            assert!(pm >= 0.0 && pm <= p.master_pressure_max_pa);
            for &w in &pw {
                assert!(w >= 0.0, "negative wheel pressure {w}");
                max_excess = max_excess.max(w - pm);
            }
        }
        max_excess
    }

    #[test]
    fn pressures_never_negative_nor_above_master_while_applying() {
        // Pedal force rising in steps (never eased): no wheel pressure may
        // exceed the master pressure (allowing 1 Pa of round-off).
        let excess = largest_excess_over_master(|k, _| 2.0 * (k / 500) as f64);
        assert!(excess <= 1.0, "excess {excess} Pa");
    }

    #[test]
    fn pressures_never_negative_and_bounded_lag_when_released() {
        // Random pedal, released and re-applied: a wheel pressure may lag
        // above a falling master pressure by at most r_fall · τ_build.
        let p = BrakeParams::default();
        let lag_bound = p.master_fall_rate_max_pa_per_s * p.build_time_constant_s;
        let excess = largest_excess_over_master(|_, rng| 500.0 * rng.next_f64());
        assert!(excess > 1.0, "the schedule should have released the pedal");
        assert!(excess <= lag_bound, "excess {excess} Pa");
    }

    #[test]
    fn torque_gains_and_default_sizing() {
        let p = BrakeParams::default();
        assert!(close(brake_torque_nm(&p, 0, 1e6), 330.0, 1e-12));
        assert!(close(brake_torque_nm(&p, 1, 1e6), 330.0, 1e-12));
        assert!(close(brake_torque_nm(&p, 2, 1e6), 160.0, 1e-12));
        assert!(close(brake_torque_nm(&p, 3, 1e6), 160.0, 1e-12));
        assert_eq!(brake_torque_nm(&p, 0, -1e6), 0.0);

        // The arithmetic of the BrakeParams documentation.
        let (m, g, l, a, h, r) = (2460.0, 9.81, 3.36, 1.595, 0.7, 0.37);
        let weight = m * g;
        let fzf = weight * (l - a + h * 1.0) / l;
        let fzr = weight - fzf;
        let pmax = p.master_pressure_max_pa;
        let front_force = 2.0 * brake_torque_nm(&p, 0, pmax) / r;
        let rear_force = 2.0 * brake_torque_nm(&p, 2, pmax) / r;
        let front_g = front_force / fzf;
        let rear_g = rear_force / fzr;
        assert!((0.97..1.05).contains(&front_g), "front {front_g} g");
        // The rear sized for the laden axle: 1.35 times the empty truck's rear at 1.0 g.
        assert!((1.3..1.4).contains(&rear_g), "rear {rear_g} g");
        assert!(brake_torque_nm(&p, 2, pmax) < brake_torque_nm(&p, 0, pmax));
        let total_g = (front_force + rear_force) / weight;
        assert!((1.05..1.15).contains(&total_g), "total {total_g} g");
        // Enough at the rear to reach the friction peak on the high-μ surface at 0.78 g (peak
        // F_x/F_z up to 1.05·φ at 20 km/h), so that the rear comes under ABS there.
        let fzr_high = weight * (a - h * 0.78) / l / 2.0;
        assert!(brake_torque_nm(&p, 2, pmax) > 1.05 * 0.78 * fzr_high * r * 1.2);
    }

    #[test]
    #[should_panic]
    fn torque_rejects_fifth_wheel() {
        brake_torque_nm(&BrakeParams::default(), 4, 1e6);
    }

    #[test]
    fn valve_order_and_codes() {
        assert_eq!(Valve::Build.most_critical(Valve::Hold), Valve::Hold);
        assert_eq!(Valve::Dump.most_critical(Valve::Hold), Valve::Dump);
        assert_eq!(Valve::Build.most_critical(Valve::Build), Valve::Build);
        assert_eq!(
            [Valve::Build, Valve::Hold, Valve::Dump].map(Valve::phase_code),
            [0.0, 1.0, 2.0]
        );
    }
}
