//! A braking test, simulated: the paper's surfaces and speeds on the road or on the bench, run to
//! standstill and logged as a [`Run`] in the signals `metrics` reads.

use std::collections::BTreeMap;

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use super::abs::{self, AbsState};
use super::bench::{self, InertiaMode, Placement};
use super::brake::{self, Valve};
use super::cycle::Schedule;
use super::driver::{self, DriverState};
use super::inertia::{self, QuarterInertia};
use super::integrate::rk4_from;
use super::params::{SimParams, SurfaceParams, G};
use super::tire::{self, Tire};
use super::vehicle::{self, BodyInput, BodyState};
use crate::run::{Run, RunMeta, Signal, Source, SurfaceMu, Wheel};

/// Test surfaces of the paper: the drum (high), PTFE tape (low), and split-μ (left high, right low).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Surface {
    /// φ = 0.78, the bare drum
    High,
    /// φ = 0.27, PTFE tape
    Low,
    /// Left wheels high, right wheels low
    Split,
}

impl Surface {
    pub fn name(self) -> &'static str {
        match self {
            Surface::High => "high",
            Surface::Low => "low",
            Surface::Split => "split",
        }
    }

    /// Peak adhesion coefficient under each wheel (fl, fr, rl, rr).
    pub fn mu(self, p: &SurfaceParams) -> [f64; 4] {
        let (hi, lo) = (p.high_mu, p.low_mu);
        match self {
            Surface::High => [hi; 4],
            Surface::Low => [lo; 4],
            Surface::Split => [hi, lo, hi, lo],
        }
    }

    /// The deceleration the bench's placement angles are set for, from the paper's road stops.
    pub fn paper_decel_g(self) -> f64 {
        match self {
            Surface::High => 0.61,
            Surface::Split => 0.24,
            Surface::Low => 0.21,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rig {
    Road,
    Bench(InertiaMode),
    /// The single-wheel test of paper §3.1.1: the front-left wheel alone on its drum pair, the
    /// placement angle set by eq. (3) for an equivalent peak adhesion μ', braked to lock without
    /// ABS; the drum carries the wheel's static share of the vehicle's inertia.
    Quarter { equivalent_mu: f64 },
}

/// What to simulate.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub rig: Rig,
    pub surface: Surface,
    pub v0_kmh: f64,
    /// Deceleration the placement angles are set for (bench), g; default from the surface.
    pub set_decel_g: Option<f64>,
    /// Brake onset, s after the log starts.
    pub trigger_s: f64,
    /// Full-braking pedal force, N, reached over `pedal_ramp_s`.
    pub pedal_force_n: f64,
    pub pedal_ramp_s: f64,
    /// Output rate of the log, Hz.
    pub rate_hz: f64,
    pub seed: u64,
    /// Longest simulated time, s.
    pub max_time_s: f64,
    /// A drive cycle to follow instead of one stop: the driver model drives and brakes to its
    /// speed trace from t = 0 to its end.
    pub cycle: Option<Schedule>,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            rig: Rig::Road,
            surface: Surface::High,
            v0_kmh: 50.0,
            set_decel_g: None,
            trigger_s: 0.5,
            pedal_force_n: 500.0,
            pedal_ramp_s: 0.15,
            rate_hz: 1000.0,
            seed: 1,
            max_time_s: 30.0,
            cycle: None,
        }
    }
}

/// Setup of the bench, decided before the stop.
#[derive(Debug, Clone)]
pub struct BenchSetup {
    pub placements: [Placement; 4],
    pub inertias: [QuarterInertia; 4],
    pub eq28: inertia::Eq28Check,
}

/// A simulated run and what was decided and noticed along the way.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub run: Run,
    pub bench: Option<BenchSetup>,
    pub warnings: Vec<String>,
    /// Simulated seconds, and integration steps taken.
    pub simulated_s: f64,
    pub steps: u64,
}

/// The integration step: at most 1 ms, and a whole fraction of the output period.
fn step_for(rate_hz: f64) -> (f64, usize) {
    let period = 1.0 / rate_hz;
    let per_sample = (period / 1e-3).ceil().max(1.0) as usize;
    (period / per_sample as f64, per_sample)
}

/// The logged channels, sample by sample.
#[derive(Default)]
struct Log {
    time_s: Vec<f64>,
    signals: BTreeMap<Signal, Vec<f64>>,
    extra: BTreeMap<String, Vec<f64>>,
}

impl Log {
    fn push(&mut self, s: Signal, v: f64) {
        self.signals.entry(s).or_default().push(v);
    }
    fn push_extra(&mut self, name: &str, v: f64) {
        self.extra.entry(name.to_string()).or_default().push(v);
    }
}

pub fn simulate(p: &SimParams, sc: &Scenario) -> Result<Outcome, String> {
    p.validate()?;
    if !(sc.v0_kmh > 0.0 && sc.v0_kmh <= 250.0) {
        return Err(format!("v0 = {} km/h must be in (0, 250]", sc.v0_kmh));
    }
    if !(sc.rate_hz >= 10.0 && sc.rate_hz <= 100_000.0) {
        return Err(format!("rate = {} Hz must be in [10, 100000]", sc.rate_hz));
    }
    match sc.rig {
        Rig::Road => Ok(simulate_road(p, sc)),
        Rig::Bench(mode) => Ok(simulate_bench(p, sc, mode)),
        Rig::Quarter { equivalent_mu } => simulate_quarter(p, sc, equivalent_mu),
    }
}

/// The speed the run starts at: the stop's v0, or the cycle's first speed.
fn initial_speed_mps(sc: &Scenario) -> f64 {
    match &sc.cycle {
        Some(schedule) => schedule.speed_at(schedule.start_s()),
        None => sc.v0_kmh / 3.6,
    }
}

/// Who works the pedals: the stop's full-braking pedal (with the speed held before it), or the
/// driver following a cycle.
struct Pilot<'a> {
    sc: &'a Scenario,
    state: DriverState,
}

/// One step's pedal work.
struct PilotCommand {
    pedal_n: f64,
    /// Drive force at the road (split over the driven rear wheels), N.
    drive_force_n: f64,
    /// The brake trigger as logged; on the bench also the switch from speed to torque mode.
    triggered: bool,
}

impl<'a> Pilot<'a> {
    fn new(sc: &'a Scenario) -> Self {
        Pilot { sc, state: DriverState::default() }
    }

    fn command(&mut self, p: &SimParams, t: f64, speed_mps: f64, dt: f64) -> PilotCommand {
        let resistance = p.vehicle.resistance_n(speed_mps);
        match &self.sc.cycle {
            None => {
                let triggered = t >= self.sc.trigger_s;
                PilotCommand { pedal_n: pedal_at(self.sc, t), drive_force_n: if triggered { 0.0 } else { resistance }, triggered }
            }
            Some(schedule) => {
                let target = driver::target(&p.cycle_driver, schedule, t);
                let demand = driver::demand(&p.cycle_driver, &mut self.state, target.speed_mps, target.accel_mps2, speed_mps, resistance, dt);
                let pedal_n = driver::pedal_force_n(demand, self.sc.pedal_force_n);
                PilotCommand { pedal_n, drive_force_n: driver::drive_force_n(&p.cycle_driver, demand), triggered: pedal_n > 0.0 }
            }
        }
    }

    /// The run is over: the cycle is driven and the vehicle has come to rest (a schedule ends
    /// at standstill, which the driver reaches a little after it; a log cut off in the last
    /// stop would leave that stop without figures), or the stop has stood for 0.5 s.
    fn done(&self, t: f64, stopped_at: Option<f64>, speed_mps: f64) -> bool {
        /// How long past the schedule's end the driver may take to come to rest.
        const END_GRACE_S: f64 = 5.0;
        match &self.sc.cycle {
            Some(schedule) => t >= schedule.end_s() && (speed_mps < 0.01 || t >= schedule.end_s() + END_GRACE_S),
            None => stopped_at.is_some_and(|ts| t >= ts + 0.5) || t >= self.sc.max_time_s,
        }
    }
}

/// Drive torque at the wheels of a drive force at the road: the rear axle drives.
fn rear_drive_torques(drive_force_n: f64, wheel_radius_m: f64) -> [f64; 4] {
    let per_wheel = 0.5 * drive_force_n * wheel_radius_m;
    [0.0, 0.0, per_wheel, per_wheel]
}

/// Net wheel torque, driving minus braking, summed over the wheels, N·m: what the cycle
/// comparison sets bench against road on.
fn net_wheel_torque(drive: &[f64; 4], brake: &[f64; 4]) -> f64 {
    drive.iter().sum::<f64>() - brake.iter().sum::<f64>()
}

fn pedal_at(sc: &Scenario, t: f64) -> f64 {
    if t < sc.trigger_s {
        0.0
    } else {
        sc.pedal_force_n * ((t - sc.trigger_s) / sc.pedal_ramp_s).min(1.0)
    }
}

/// Brake hydraulics and ABS, shared by both rigs: pressures as states, valves from the ECU.
struct Hydraulics {
    master_pa: f64,
    wheel_pa: [f64; 4],
    valves: [Valve; 4],
    abs: AbsState,
    abs_period_s: f64,
    since_abs_s: f64,
    /// Off for the single-wheel test, which locks the wheel on purpose.
    abs_enabled: bool,
}

impl Hydraulics {
    fn new(v0: f64, abs_enabled: bool) -> Self {
        Hydraulics {
            master_pa: 0.0,
            wheel_pa: [0.0; 4],
            valves: [Valve::Build; 4],
            abs: AbsState::new(v0),
            abs_period_s: 1e-3,
            since_abs_s: 1e9,
            abs_enabled,
        }
    }

    /// Advance the pressures by `dt` (exact first-order steps are not needed at 0.5 ms; RK would
    /// be wasted on a valve that switches between samples).
    fn advance(&mut self, p: &SimParams, pedal_n: f64, wheel_speeds_mps: [f64; 4], dt: f64) {
        self.since_abs_s += dt;
        if self.abs_enabled && self.since_abs_s >= self.abs_period_s {
            self.valves = abs::step(&p.abs, &mut self.abs, wheel_speeds_mps, pedal_n > 0.0, self.since_abs_s);
            self.since_abs_s = 0.0;
        }
        self.master_pa = (self.master_pa + dt * brake::master_pressure_rate(&p.brake, pedal_n, self.master_pa)).max(0.0);
        for w in 0..4 {
            let rate = brake::wheel_pressure_rate(&p.brake, self.master_pa, self.wheel_pa[w], self.valves[w]);
            // The upper bound is never below 0 nor NaN (master_pa is kept ≥ 0 above, and max
            // ignores a NaN), so this clamp cannot panic.
            self.wheel_pa[w] = (self.wheel_pa[w] + dt * rate).clamp(0.0, self.master_pa.max(self.wheel_pa[w]));
        }
    }

    fn torques(&self, p: &SimParams) -> [f64; 4] {
        std::array::from_fn(|w| brake::brake_torque_nm(&p.brake, w, self.wheel_pa[w]))
    }
}

// Road state vector layout: u, v, r, x, ω×4, slip×4, slip angle×4, heading.
const ROAD_N: usize = 17;

fn pack_body(s: &BodyState) -> [f64; ROAD_N] {
    let mut y = [0.0; ROAD_N];
    y[0] = s.u_mps;
    y[1] = s.v_mps;
    y[2] = s.yaw_rate_rps;
    y[3] = s.distance_m;
    y[4..8].copy_from_slice(&s.omega_rps);
    y[8..12].copy_from_slice(&s.slip);
    y[12..16].copy_from_slice(&s.slip_angle_rad);
    y[16] = s.heading_rad;
    y
}

fn unpack_body(y: &[f64; ROAD_N]) -> BodyState {
    BodyState {
        u_mps: y[0],
        v_mps: y[1],
        yaw_rate_rps: y[2],
        distance_m: y[3],
        omega_rps: [y[4], y[5], y[6], y[7]],
        slip: [y[8], y[9], y[10], y[11]],
        slip_angle_rad: [y[12], y[13], y[14], y[15]],
        heading_rad: y[16],
    }
}

fn simulate_road(p: &SimParams, sc: &Scenario) -> Outcome {
    let v = &p.vehicle;
    let tyre = Tire::new(p.tire);
    let v0 = initial_speed_mps(sc);
    let mu = sc.surface.mu(&p.surface);
    let (dt, per_sample) = step_for(sc.rate_hz);
    let mut body = BodyState { u_mps: v0, omega_rps: [v0 / v.wheel_radius_m; 4], ..Default::default() };
    let mut hyd = Hydraulics::new(v0, true);
    let (mut ax, mut ay) = (0.0, 0.0);
    let mut log = Log::default();
    let mut steps = 0u64;
    let mut stopped_at: Option<f64> = None;
    let mut k = 0usize;
    let mut pilot = Pilot::new(sc);
    loop {
        let t = k as f64 * dt;
        let command = pilot.command(p, t, body.u_mps, dt);
        let (pedal, braking) = (command.pedal_n, command.triggered);
        // A cycle drives through the rear wheels; before a stop the speed is simply held.
        let (drive, hold) = match sc.cycle {
            Some(_) => (rear_drive_torques(command.drive_force_n, v.wheel_radius_m), 0.0),
            None => ([0.0; 4], command.drive_force_n),
        };
        // A driver holds the lane on split-μ: steering against heading and yaw rate, within ±6°.
        // max/min rather than clamp, which panics on a negative or NaN limit.
        let steer = (-(p.driver.heading_gain * body.heading_rad + p.driver.yaw_rate_gain_s * body.yaw_rate_rps))
            .max(-p.driver.max_steer_rad)
            .min(p.driver.max_steer_rad);
        let input = BodyInput { brake_torque_nm: hyd.torques(p), drive_torque_nm: drive, hold_force_n: hold, mu, steer_rad: steer, ax_mps2: ax, ay_mps2: ay };
        let (k1, out) = vehicle::derivatives(p, &tyre, &body, &input);
        if k % per_sample == 0 {
            log.time_s.push(t);
            log.push(Signal::VehicleSpeed, body.u_mps);
            log.push(Signal::AccelX, out.ax_mps2);
            log.push(Signal::YawRate, body.yaw_rate_rps);
            for w in Wheel::ALL {
                log.push(Signal::WheelSpeed(w), body.omega_rps[w.index()] * v.wheel_radius_m);
                log.push(Signal::BrakePressure(w), hyd.wheel_pa[w.index()]);
                log.push_extra(&format!("tire_force_x_{w}_n"), out.wheel_fx_n[w.index()]);
            }
            log.push(Signal::BrakeTrigger, if braking { 1.0 } else { 0.0 });
            log.push(Signal::PedalForce, pedal);
            log.push_extra("steer_rad", steer);
            log.push_extra("wheel_torque_nm", net_wheel_torque(&drive, &input.brake_torque_nm));
            log_abs(&mut log, &hyd);
        }
        if stopped_at.is_none() && t >= sc.trigger_s && body.u_mps < 0.01 {
            stopped_at = Some(t);
        }
        if pilot.done(t, stopped_at, body.u_mps) {
            break;
        }
        let y = rk4_from(|y| pack_body(&vehicle::derivatives(p, &tyre, &unpack_body(y), &input).0), &pack_body(&body), &pack_body(&k1), dt);
        body = clamp_body(unpack_body(&y));
        ax = out.ax_mps2;
        ay = out.ay_mps2;
        let wheel_speeds = body.omega_rps.map(|w| w * v.wheel_radius_m);
        hyd.advance(p, pedal, wheel_speeds, dt);
        steps += 1;
        k += 1;
    }
    let run = finish_run(p, sc, log, Source::Road, BTreeMap::new());
    Outcome { simulated_s: k as f64 * dt, steps, run, bench: None, warnings: Vec::new() }
}

/// Speeds cannot turn negative through a stop: the brakes hold.
fn clamp_body(mut s: BodyState) -> BodyState {
    s.u_mps = s.u_mps.max(0.0);
    for w in 0..4 {
        s.omega_rps[w] = s.omega_rps[w].max(0.0);
        s.slip[w] = s.slip[w].clamp(-1.0, 1.0);
    }
    s
}

fn log_abs(log: &mut Log, hyd: &Hydraulics) {
    let phases = hyd.abs.phase_codes();
    for w in Wheel::ALL {
        log.push_extra(&format!("abs_phase_{w}"), phases[w.index()]);
    }
    log.push_extra("abs_reference_speed_mps", hyd.abs.reference_speed_mps());
}

/// `x` within ±`limit`. Not `clamp`, which panics on a negative or NaN limit.
fn limited(x: f64, limit: f64) -> f64 {
    x.max(-limit).min(limit)
}

// Bench state layout: ω_g×4, ω_w×4, slip×4, T_motor×4, measured drum accel×4, virtual speed.
const BENCH_N: usize = 21;

fn simulate_bench(p: &SimParams, sc: &Scenario, mode: InertiaMode) -> Outcome {
    let v = &p.vehicle;
    let tyre = Tire::new(p.tire);
    let b = &p.bench;
    let v0 = initial_speed_mps(sc);
    let mu = sc.surface.mu(&p.surface);
    let (dt, per_sample) = step_for(sc.rate_hz);
    let set_decel = sc.set_decel_g.unwrap_or(sc.surface.paper_decel_g()) * G;
    let mut warnings = Vec::new();

    // Before the stop: angles from the set deceleration, flywheels from the weighed static loads.
    let static_load: [f64; 4] = std::array::from_fn(|w| v.static_load_n(w));
    let road_load = v.dynamic_loads_n(-set_decel, 0.0);
    let placements: [Placement; 4] = match b.placement_angles_deg {
        Some(given) => std::array::from_fn(|w| Placement { alpha_rad: given[w].to_radians(), wanted_rad: given[w].to_radians(), clamped: false }),
        None => std::array::from_fn(|w| bench::placement(b, static_load[w], road_load[w], mu[w])),
    };
    for (w, pl) in Wheel::ALL.iter().zip(&placements) {
        if pl.clamped {
            let wanted = if pl.wanted_rad.is_nan() {
                "the load to emulate is below W/(1 + φ²), which no angle gives".to_string()
            } else {
                format!("{:.1}° is outside the bench's range {}°..{}°", pl.wanted_rad.to_degrees(), b.alpha_min_deg, b.alpha_max_deg)
            };
            warnings.push(format!("placement angle {w}: {wanted}; clamped to {:.1}°", pl.alpha_rad.to_degrees()));
        }
    }
    let inertias: [QuarterInertia; 4] = std::array::from_fn(|w| inertia::select_flywheels(b, inertia::target_inertia(b, static_load[w])));
    let eq28 = inertia::check_eq28(b, set_decel.max(0.8 * G));
    if !eq28.satisfied {
        warnings.push(format!(
            "eq. (28) not met: J_E,max = {:.2} kg·m² < z_f²·J_f,δmin/2 = {:.2} kg·m²",
            eq28.electric_inertia_max_kgm2, eq28.half_smallest_step_kgm2
        ));
    }
    let j_mech: [f64; 4] = std::array::from_fn(|w| inertias[w].mechanical_kgm2);

    let mut y = [0.0; BENCH_N];
    for w in 0..4 {
        y[w] = v0 / b.drum_radius_m;
        y[4 + w] = v0 / v.wheel_radius_m;
    }
    y[20] = v0;
    let mut hyd = Hydraulics::new(v0, true);
    let mut utilisation = [0.0f64; 4];
    let mut log = Log::default();
    let mut steps = 0u64;
    let mut stopped_at: Option<f64> = None;
    let mut saturated = 0u64;
    let mut k = 0usize;
    let torque_limit = b.motor_torque_max_nm;

    // The quarter dynamics, for the integrator; `braking` switches the motors from speed to torque mode.
    let deriv = |y: &[f64; BENCH_N], braking: bool, torques: &[f64; 4], drive: &[f64; 4], util: &[f64; 4]| -> ([f64; BENCH_N], [f64; 4]) {
        let mut d = [0.0; BENCH_N];
        let mut fx = [0.0; 4];
        let measured_decel = -(y[16] + y[17] + y[18] + y[19]) / 4.0;
        let loads = v.dynamic_loads_n(-measured_decel, 0.0);
        for w in 0..4 {
            let drum_speed = (y[w] * b.drum_radius_m).max(0.0);
            let normal = bench::normal_sum_n(static_load[w], util[w], placements[w].alpha_rad);
            let f = tyre.forces(y[8 + w], 0.0, drum_speed, normal, mu[w]);
            fx[w] = f.fx_n;
            let circumferential = y[4 + w] * v.wheel_radius_m;
            let steady = tire::slip_ratio(drum_speed, circumferential);
            d[8 + w] = tire::slip_rate(steady, y[8 + w], tire::slip_reference_speed(drum_speed, circumferential), p.tire.relaxation_length_x_m, p.tire.min_speed_mps);
            d[4 + w] = vehicle::wheel_acceleration(v.wheel_inertia_kgm2, v.wheel_radius_m, y[4 + w], f.fx_n, torques[w], drive[w]);
            if braking {
                let accel = bench::drum_acceleration(b, j_mech[w], f.fx_n, y[12 + w]);
                d[w] = if y[w] > 0.0 || accel > 0.0 { accel } else { 0.0 };
                // The compensation's measurement: the drum's surface acceleration, low-passed.
                d[16 + w] = (d[w] * b.drum_radius_m - y[16 + w]) / b.decel_filter_s;
                let command = match mode {
                    InertiaMode::Mech => 0.0,
                    InertiaMode::Em => {
                        let target = inertia::target_inertia(b, loads[w]);
                        // Plus the quarter's share of the road load, which the drum must feel too.
                        let road_load = v.resistance_n(drum_speed) / 4.0 * b.drum_radius_m / b.gear_ratio;
                        bench::em_torque_nm(b, target, j_mech[w], y[16 + w] / b.drum_radius_m) - road_load
                    }
                    // Needs every quarter's force: set below, after this loop.
                    InertiaMode::Coupled => 0.0,
                };
                d[12 + w] = (limited(command, torque_limit) - y[12 + w]) / b.motor_lag_s;
            }
        }
        if braking {
            // The virtual vehicle of `coupled`: m·v̇ = ΣF_x − F_resist, from the measured drum forces.
            let v_virtual = y[20].max(0.0);
            let net = fx.iter().sum::<f64>() - v.resistance_n(v_virtual);
            // At rest it moves only when pushed forward; it never rolls backwards.
            let accel_virtual = if v_virtual > 0.0 || net > 0.0 { net / v.mass_kg } else { 0.0 };
            d[20] = accel_virtual;
            if mode == InertiaMode::Coupled {
                for w in 0..4 {
                    let error = v_virtual - y[w] * b.drum_radius_m;
                    let command = bench::coupled_torque_nm(b, j_mech[w], fx[w], accel_virtual, error);
                    d[12 + w] = (limited(command, torque_limit) - y[12 + w]) / b.motor_lag_s;
                }
            }
        }
        (d, fx)
    };

    let mut pilot = Pilot::new(sc);
    loop {
        let t = k as f64 * dt;
        let mean_drum = (y[0] + y[1] + y[2] + y[3]) / 4.0 * b.drum_radius_m;
        // The driver reads the bench's speed, the drums' mean.
        let command = pilot.command(p, t, mean_drum, dt);
        let pedal = command.pedal_n;
        // A cycle runs in torque mode throughout; a stop switches at the trigger.
        let braking = sc.cycle.is_some() || command.triggered;
        let torques = hyd.torques(p);
        // In a stop the bench's motors hold the speed before the trigger; no one drives the wheels.
        let drive = if sc.cycle.is_some() { rear_drive_torques(command.drive_force_n, v.wheel_radius_m) } else { [0.0; 4] };
        let (k1, fx) = deriv(&y, braking, &torques, &drive, &utilisation);
        if k % per_sample == 0 {
            log.time_s.push(t);
            let mut mean = 0.0;
            for w in Wheel::ALL {
                let i = w.index();
                let drum = y[i] * b.drum_radius_m;
                mean += drum / 4.0;
                log.push(Signal::DrumSpeed(w), drum);
                log.push(Signal::WheelSpeed(w), y[4 + i] * v.wheel_radius_m);
                log.push(Signal::DrumTorque(w), -fx[i] * b.drum_radius_m);
                log.push(Signal::MotorTorque(w), y[12 + i]);
                log.push(Signal::BrakePressure(w), hyd.wheel_pa[i]);
            }
            log.push(Signal::VehicleSpeed, mean);
            log.push(Signal::AccelX, (y[16] + y[17] + y[18] + y[19]) / 4.0);
            log.push(Signal::BrakeTrigger, if command.triggered { 1.0 } else { 0.0 });
            log.push(Signal::PedalForce, pedal);
            log.push_extra("virtual_speed_mps", y[20]);
            log.push_extra("wheel_torque_nm", net_wheel_torque(&drive, &torques));
            log_abs(&mut log, &hyd);
        }
        if stopped_at.is_none() && t >= sc.trigger_s && mean_drum < 0.01 {
            stopped_at = Some(t);
        }
        if pilot.done(t, stopped_at, mean_drum) {
            break;
        }
        let util_now = utilisation;
        y = rk4_from(|y| deriv(y, braking, &torques, &drive, &util_now).0, &y, &k1, dt);
        for w in 0..4 {
            y[w] = y[w].max(0.0);
            y[4 + w] = y[4 + w].max(0.0);
            y[8 + w] = y[8 + w].clamp(-1.0, 1.0);
            if y[12 + w].abs() >= torque_limit * 0.999 {
                saturated += 1;
            }
            // f = F_x/ΣN for the next step's normal forces (eqs. 1–2).
            let normal = bench::normal_sum_n(static_load[w], utilisation[w], placements[w].alpha_rad);
            utilisation[w] = if normal > 0.0 { (fx[w].abs() / normal).min(1.5) } else { 0.0 };
        }
        y[20] = y[20].max(0.0);
        let wheel_speeds = std::array::from_fn(|w| y[4 + w] * v.wheel_radius_m);
        hyd.advance(p, pedal, wheel_speeds, dt);
        steps += 1;
        k += 1;
    }
    if saturated > 0 {
        warnings.push(format!("motor torque limit ({torque_limit} N·m) reached in {saturated} quarter-steps"));
    }
    let mut tags = BTreeMap::new();
    tags.insert("inertia".to_string(), mode.name().to_string());
    tags.insert("set_decel_g".to_string(), format!("{}", set_decel / G));
    for w in Wheel::ALL {
        let i = w.index();
        tags.insert(format!("placement_angle_{w}_deg"), format!("{:.3}", placements[i].alpha_rad.to_degrees()));
        tags.insert(format!("flywheels_{w}"), format!("{:?}", inertias[i].flywheels));
        tags.insert(format!("mechanical_inertia_{w}_kgm2"), format!("{:.4}", inertias[i].mechanical_kgm2));
    }
    tags.insert("eq28_satisfied".to_string(), eq28.satisfied.to_string());
    let run = finish_run(p, sc, log, Source::Bench, tags);
    Outcome {
        simulated_s: k as f64 * dt,
        steps,
        run,
        bench: Some(BenchSetup { placements, inertias, eq28 }),
        warnings,
    }
}

/// The cycle comparison of the paper's §4.1: the mean absolute difference of the net wheel torque
/// (driving minus braking, summed over the wheels) between a bench run and the road run, over
/// `[from_s, to_s]`, as a percentage of the road run's mean absolute wheel torque there. Both runs
/// must follow the same schedule at the same output rate.
pub fn torque_error_pct(road: &Run, bench: &Run, from_s: f64, to_s: f64) -> Option<f64> {
    let (tr, tb) = (road.extra.get("wheel_torque_nm")?, bench.extra.get("wheel_torque_nm")?);
    let (mut diff, mut reference) = (0.0, 0.0);
    for (i, &t) in road.time_s.iter().enumerate() {
        if t < from_s || t > to_s {
            continue;
        }
        let tb_i = crate::signal::interp(&bench.time_s, tb, t);
        diff += (tb_i - tr[i]).abs();
        reference += tr[i].abs();
    }
    (reference > 0.0).then(|| diff / reference * 100.0)
}

/// The placement angle that gives an equivalent peak adhesion μ' on a drum of φ_g (eq. 3):
/// cos α = φ_g / ((1 + φ_g²)·μ').
pub fn quarter_angle_rad(phi_g: f64, equivalent_mu: f64) -> Option<f64> {
    let c = phi_g / ((1.0 + phi_g * phi_g) * equivalent_mu);
    (c > 0.0 && c <= 1.0).then(|| c.acos())
}

fn simulate_quarter(p: &SimParams, sc: &Scenario, equivalent_mu: f64) -> Result<Outcome, String> {
    let (v, b) = (&p.vehicle, &p.bench);
    let phi_g = sc.surface.mu(&p.surface)[0];
    let alpha = quarter_angle_rad(phi_g, equivalent_mu).ok_or_else(|| {
        format!(
            "no placement angle gives μ' = {equivalent_mu} on a drum of φ_g = {phi_g}: eq. (3) reaches at least φ_g/(1 + φ_g²) = {:.3}",
            phi_g / (1.0 + phi_g * phi_g)
        )
    })?;
    let (lo, hi) = (b.alpha_min_deg.to_radians(), b.alpha_max_deg.to_radians());
    if alpha < lo || alpha > hi {
        return Err(format!(
            "μ' = {equivalent_mu} needs a placement angle of {:.1}°, outside the bench's range {}°..{}°",
            alpha.to_degrees(),
            b.alpha_min_deg,
            b.alpha_max_deg
        ));
    }
    let tyre = Tire::new(p.tire);
    let v0 = sc.v0_kmh / 3.6;
    let (dt, per_sample) = step_for(sc.rate_hz);
    let load = v.static_load_n(0);
    // The drum stands for the wheel's static share of the vehicle: flywheels plus the motor's rest.
    let j_drum = inertia::target_inertia(b, load);
    let mut hyd = Hydraulics::new(v0, false);
    let mut utilisation = 0.0f64;
    // State: drum ω_g, wheel ω, slip.
    let mut y = [v0 / b.drum_radius_m, v0 / v.wheel_radius_m, 0.0];
    let mut log = Log::default();
    let (mut k, mut steps, mut stopped_at) = (0usize, 0u64, None::<f64>);
    let deriv = |y: &[f64; 3], braking: bool, torque: f64, util: f64| -> ([f64; 3], f64) {
        let drum_speed = (y[0] * b.drum_radius_m).max(0.0);
        let normal = bench::normal_sum_n(load, util, alpha);
        let f = tyre.forces(y[2], 0.0, drum_speed, normal, phi_g);
        let circumferential = y[1] * v.wheel_radius_m;
        let steady = tire::slip_ratio(drum_speed, circumferential);
        let d_slip = tire::slip_rate(steady, y[2], tire::slip_reference_speed(drum_speed, circumferential), p.tire.relaxation_length_x_m, p.tire.min_speed_mps);
        let d_wheel = vehicle::wheel_acceleration(v.wheel_inertia_kgm2, v.wheel_radius_m, y[1], f.fx_n, torque, 0.0);
        let d_drum = if braking && (y[0] > 0.0 || f.fx_n > 0.0) { f.fx_n * b.drum_radius_m / j_drum } else { 0.0 };
        ([d_drum, d_wheel, d_slip], f.fx_n)
    };
    loop {
        let t = k as f64 * dt;
        let braking = t >= sc.trigger_s;
        let pedal = pedal_at(sc, t);
        let torque = hyd.torques(p)[0];
        let (k1, fx) = deriv(&y, braking, torque, utilisation);
        if k % per_sample == 0 {
            log.time_s.push(t);
            log.push(Signal::VehicleSpeed, y[0] * b.drum_radius_m);
            log.push(Signal::DrumSpeed(Wheel::Fl), y[0] * b.drum_radius_m);
            log.push(Signal::WheelSpeed(Wheel::Fl), y[1] * v.wheel_radius_m);
            log.push(Signal::DrumTorque(Wheel::Fl), -fx * b.drum_radius_m);
            log.push(Signal::BrakePressure(Wheel::Fl), hyd.wheel_pa[0]);
            log.push(Signal::BrakeTrigger, if braking { 1.0 } else { 0.0 });
            log.push(Signal::PedalForce, pedal);
            log.push_extra("braking_force_over_load", -fx / load);
        }
        if let Some(ts) = stopped_at {
            if t >= ts + 0.5 {
                break;
            }
        } else if braking && y[0] * b.drum_radius_m < 0.01 {
            stopped_at = Some(t);
        }
        if t >= sc.max_time_s {
            break;
        }
        y = rk4_from(|y| deriv(y, braking, torque, utilisation).0, &y, &k1, dt);
        y[0] = y[0].max(0.0);
        y[1] = y[1].max(0.0);
        y[2] = y[2].clamp(-1.0, 1.0);
        let normal = bench::normal_sum_n(load, utilisation, alpha);
        utilisation = if normal > 0.0 { (fx.abs() / normal).min(1.5) } else { 0.0 };
        hyd.advance(p, pedal, [y[1] * v.wheel_radius_m; 4], dt);
        steps += 1;
        k += 1;
    }
    let mut tags = BTreeMap::new();
    tags.insert("placement_angle_fl_deg".to_string(), format!("{:.3}", alpha.to_degrees()));
    tags.insert("equivalent_mu".to_string(), equivalent_mu.to_string());
    let run = finish_run(p, sc, log, Source::Bench, tags);
    Ok(Outcome { simulated_s: k as f64 * dt, steps, run, bench: None, warnings: Vec::new() })
}

/// The peak adhesion coefficient k of ECE R13 Annex 13 that a simulated run carries as its `mu`:
/// the tyre model's own peak F_x/F_z on a surface of peak coefficient φ_g, the highest it
/// reaches over the 40→20 km/h window where z_AL is measured. φ_g is the peak at the tyre's
/// reference speed (50 km/h); at lower speeds the sliding-speed decay lets the curve peak a
/// little higher (1.05·φ_g at 20 km/h with the default tyre), so k = φ_g would let a stop brake
/// harder than k over the window and read ε > 1, which ε cannot be.
pub fn tyre_peak_adhesion_40_20(tire: &super::tire::TireParams, phi_g: f64) -> f64 {
    // The peak moves smoothly with speed: 0.5 km/h steps find its largest value within 1e-5.
    (0..=40)
        .map(|i| super::tire::peak_slip_ratio(tire, (20.0 + 0.5 * f64::from(i)) / 3.6, phi_g).1)
        .fold(0.0, f64::max)
}

/// The k a simulated run carries as its `mu`, as ECE R13 Annex 13 would measure it on the
/// vehicle: the tyre's peak over the 40→20 km/h window ([`tyre_peak_adhesion_40_20`]) plus the
/// rolling resistance and air drag that act while it is measured (at their largest in the
/// window, at 40 km/h). The Annex measures k from the vehicle's deceleration with one axle
/// braked and subtracts only the other axle's rolling resistance, so the braked axle's own
/// resistance, and the drag, are in it; z_AL, measured with every wheel braked, has them all.
/// Then ε = z_AL/k ≤ 1 for any controller on one surface.
pub fn peak_adhesion_k(p: &SimParams, phi_g: f64) -> f64 {
    let weight_n = p.vehicle.mass_kg * G;
    tyre_peak_adhesion_40_20(&p.tire, phi_g) + p.vehicle.resistance_n(40.0 / 3.6) / weight_n
}

/// The log as a run, with the sensor models applied to the speeds.
fn finish_run(p: &SimParams, sc: &Scenario, log: Log, source: Source, mut tags: BTreeMap<String, String>) -> Run {
    let mut run = Run { time_s: log.time_s, signals: log.signals, ..Default::default() };
    if sc.cycle.is_none() {
        run.trigger_events_s = vec![sc.trigger_s];
    }
    tags.insert("simulated".into(), "brakeval simulate".into());
    tags.insert(
        "rig".into(),
        match sc.rig {
            Rig::Road => "road".into(),
            Rig::Bench(m) => format!("bench/{}", m.name()),
            Rig::Quarter { .. } => "quarter".into(),
        },
    );
    tags.insert("v0_kmh".into(), format!("{}", sc.v0_kmh));
    tags.insert("seed".into(), sc.seed.to_string());
    let phi = sc.surface.mu(&p.surface);
    tags.insert("surface_phi".into(), phi.map(|x| x.to_string()).join(" "));
    let k = phi.map(|phi_g| peak_adhesion_k(p, phi_g));
    run.meta = RunMeta { source: Some(source), mu: Some(SurfaceMu(k)), condition: Some(sc.surface.name().into()), tags };
    apply_sensors(p, sc, &mut run);
    run.extra = log.extra;
    run
}

fn apply_sensors(p: &SimParams, sc: &Scenario, run: &mut Run) {
    let s = &p.sensors;
    if s.speed_noise_mps <= 0.0 && s.speed_quantum_mps <= 0.0 && s.latency_s <= 0.0 {
        return;
    }
    // ChaCha8: a generator whose stream is fixed by its algorithm, not by the rand version
    // (StdRng may change between versions), so the same seed gives the same log.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(sc.seed);
    // No noise model for a standard deviation that is 0 or not finite (validation refuses the
    // latter); `Normal::new` would refuse it too.
    let noise = Normal::new(0.0, s.speed_noise_mps).ok().filter(|_| s.speed_noise_mps > 0.0);
    // Saturates: an enormous latency delays by the whole log.
    let delay = (s.latency_s * sc.rate_hz).round() as usize;
    for (signal, values) in run.signals.iter_mut() {
        if signal.quantity() != crate::run::Quantity::Speed {
            continue;
        }
        if let (true, Some(&first)) = (delay > 0, values.first()) {
            // The log shows each value `delay` samples late; the first value fills the start.
            let shift = delay.min(values.len());
            values.rotate_right(shift);
            values[..shift].iter_mut().for_each(|v| *v = first);
        }
        for v in values.iter_mut() {
            if let Some(noise) = &noise {
                *v += noise.sample(&mut rng);
            }
            if s.speed_quantum_mps > 0.0 {
                // A step so small that v/step overflows quantises nothing.
                let quantised = (*v / s.speed_quantum_mps).round() * s.speed_quantum_mps;
                if quantised.is_finite() {
                    *v = quantised;
                }
            }
            *v = v.max(0.0);
        }
    }
}
