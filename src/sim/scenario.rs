//! A braking test, simulated: the paper's surfaces and speeds on the road or on the bench, run to
//! standstill and logged as a [`Run`] in the signals `metrics` reads.

use std::collections::BTreeMap;

use super::abs::{self, AbsState};
use super::bench::{self, InertiaMode, Placement};
use super::brake::{self, Valve};
use super::cycle::Schedule;
use super::driver::{self, DriverState};
use super::inertia::{self, QuarterInertia};
use super::params::{LongitudinalLoads, SimParams, SurfaceParams, G};
use super::sensors::{SensorSink, Sensors};
use super::stepper::{self, Column, Plant};
use super::tire::{self, Tire};
use super::vehicle::{self, BodyInput, BodyOutputs, BodyState};
use crate::ingest::sink::{CountingSink, MemorySink, RowSink, RunHeader};
use crate::run::MAX_FRICTION;
use crate::run::{Run, RunMeta, Signal, Source, SurfaceMu, Wheel};
use crate::units::KMH_PER_MPS;

/// Test surfaces of the paper: the drum (high), PTFE tape (low), and split-μ (left high, right low).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    /// The bare drum: `surface.high_mu` under every wheel.
    High,
    /// PTFE tape: `surface.low_mu` under every wheel.
    Low,
    /// The left wheels on the high surface, the right wheels on the low one.
    Split,
}

impl Surface {
    /// The surface's name (`high`, `low`, `split`), the run's condition.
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

/// Where the stop is driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rig {
    /// The vehicle on the road (eq. 6).
    Road,
    /// The double-drum bench, all four wheels, its inertia emulated as the mode says.
    Bench(InertiaMode),
    /// The single-wheel test of paper §3.1.1: the front-left wheel alone on its drum pair, the
    /// placement angle set by eq. (3) for an equivalent peak adhesion μ', braked to lock without
    /// ABS; the drum carries the wheel's static share of the vehicle's inertia.
    Quarter {
        /// μ', the equivalent peak adhesion the placement angle is set for (eq. 3).
        equivalent_mu: f64,
    },
}

/// What to simulate.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Where the stop is driven.
    pub rig: Rig,
    /// Test surface.
    pub surface: Surface,
    /// Initial speed, km/h, in (0, 250] (a cycle starts at its own first speed).
    pub v0_kmh: f64,
    /// Deceleration the placement angles are set for (bench), g; default from the surface.
    pub set_decel_g: Option<f64>,
    /// Brake onset, s after the log starts.
    pub trigger_s: f64,
    /// Full-braking pedal force, N, reached over `pedal_ramp_s`.
    pub pedal_force_n: f64,
    /// Time the pedal force takes to rise from 0 at the trigger to `pedal_force_n`, s.
    pub pedal_ramp_s: f64,
    /// Output rate of the log, Hz.
    pub rate_hz: f64,
    /// Seed of the sensor noise: the same seed gives the same log.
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

impl Scenario {
    /// When the stepping loop logs and what ends it.
    pub fn timing(&self) -> stepper::Timing {
        stepper::Timing {
            rate_hz: self.rate_hz,
            trigger_s: self.trigger_s,
            end: match &self.cycle {
                Some(schedule) => stepper::End::CycleDriven {
                    end_s: schedule.end_s(),
                },
                None => stepper::End::Stopped {
                    max_time_s: self.max_time_s,
                },
            },
        }
    }
}

/// Setup of the bench, decided before the stop.
#[derive(Debug, Clone)]
pub struct BenchSetup {
    /// Placement angle of each quarter (fl, fr, rl, rr).
    pub placements: [Placement; 4],
    /// Flywheels engaged and J_mech of each quarter (fl, fr, rl, rr), for its static load.
    pub inertias: [QuarterInertia; 4],
    /// Eq. (28) at the set deceleration, or at 0.8 g if that is more.
    pub eq28: inertia::Eq28Check,
}

/// A simulated run and what was decided and noticed along the way.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The logged run.
    pub run: Run,
    /// The bench's setup; None on the road and in the single-wheel test.
    pub bench: Option<BenchSetup>,
    /// What the bench noticed: placement angles clamped, eq. (28) not met, the motor torque limit reached.
    pub warnings: Vec<String>,
    /// Simulated seconds, and integration steps taken.
    pub simulated_s: f64,
    /// Integration steps taken.
    pub steps: u64,
}

/// Simulate `sc` and keep the whole log in memory, as a [`Run`].
pub fn simulate(p: &SimParams, sc: &Scenario) -> Result<Outcome, String> {
    let prepared = prepare(p, sc)?;
    let mut sink = MemorySink::new();
    // Keeping rows in memory cannot fail.
    let finished = prepared.run(&mut sink).map_err(|e| e.to_string())?;
    let run = sink.into_run();
    Ok(Outcome {
        run,
        bench: finished.bench,
        warnings: finished.warnings,
        simulated_s: finished.simulated_s,
        steps: finished.steps,
    })
}

/// A run checked and set up, ready to feed a sink: the scenario's errors are found here, before
/// any output is created.
pub struct Prepared<'a> {
    p: &'a SimParams,
    sc: &'a Scenario,
    plant: PlantKind<'a>,
}

enum PlantKind<'a> {
    Road(RoadPlant<'a>),
    Bench(Box<BenchPlant<'a>>),
    Quarter(QuarterPlant<'a>),
}

/// What a run decided and noticed, once its rows are all out.
#[derive(Debug, Clone)]
pub struct Finished {
    /// The bench's setup; None on the road and in the single-wheel test.
    pub bench: Option<BenchSetup>,
    /// What the bench noticed: placement angles clamped, eq. (28) not met, the motor torque limit reached.
    pub warnings: Vec<String>,
    /// Simulated seconds, integration steps taken, rows logged.
    pub simulated_s: f64,
    /// Integration steps taken.
    pub steps: u64,
    /// Rows logged.
    pub rows: u64,
}

/// Check `sc` against `p` and set the rig up.
pub fn prepare<'a>(p: &'a SimParams, sc: &'a Scenario) -> Result<Prepared<'a>, String> {
    p.validate()?;
    if !(sc.v0_kmh > 0.0 && sc.v0_kmh <= 250.0) {
        return Err(format!("v0 = {} km/h must be in (0, 250]", sc.v0_kmh));
    }
    if !(sc.rate_hz >= 10.0 && sc.rate_hz <= 100_000.0) {
        return Err(format!("rate = {} Hz must be in [10, 100000]", sc.rate_hz));
    }
    let plant = match sc.rig {
        Rig::Road => PlantKind::Road(RoadPlant::new(p, sc)),
        Rig::Bench(mode) => PlantKind::Bench(Box::new(BenchPlant::new(p, sc, mode))),
        Rig::Quarter { equivalent_mu } => {
            PlantKind::Quarter(QuarterPlant::new(p, sc, equivalent_mu)?)
        }
    };
    Ok(Prepared { p, sc, plant })
}

impl Prepared<'_> {
    /// The columns and metadata of the run's log, known before its first row.
    pub fn header(&self) -> RunHeader {
        let (columns, mut tags, source) = match &self.plant {
            PlantKind::Road(r) => (r.columns(), BTreeMap::new(), Source::Road),
            PlantKind::Bench(b) => (b.columns(), b.tags(), Source::Bench),
            PlantKind::Quarter(q) => (q.columns(), q.tags(), Source::Bench),
        };
        let (p, sc) = (self.p, self.sc);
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
        RunHeader {
            columns: stepper::columns_of(&columns),
            meta: RunMeta {
                source: Some(source),
                mu: Some(SurfaceMu(k)),
                condition: Some(sc.surface.name().into()),
                tags,
            },
            trigger_events_s: if sc.cycle.is_none() {
                vec![sc.trigger_s]
            } else {
                Vec::new()
            },
        }
    }

    /// Run to the end, every row read through the sensor model into `sink`.
    pub fn run(self, sink: &mut dyn RowSink) -> std::io::Result<Finished> {
        let (p, sc) = (self.p, self.sc);
        let columns = self.header().columns;
        match Sensors::new(&p.sensors, sc.seed, sc.rate_hz, &columns, || {
            expected_rows(p, sc)
        })? {
            None => self.run_raw(sink),
            Some(sensors) => self.run_raw(&mut SensorSink::new(sensors, sink)),
        }
    }

    /// Run to the end, every row as simulated into `sink`.
    fn run_raw(self, sink: &mut dyn RowSink) -> std::io::Result<Finished> {
        let header = self.header();
        sink.begin(&header)?;
        let sc = self.sc;
        let mut rows = 0u64;
        let mut emit = |t: f64, row: &[f64]| {
            rows += 1;
            sink.row(t, row)
        };
        let (stepped, bench, warnings) = match self.plant {
            PlantKind::Road(mut r) => (
                stepper::run(&mut r, sc.timing(), &mut emit)?,
                None,
                Vec::new(),
            ),
            PlantKind::Bench(mut b) => {
                let stepped = stepper::run(b.as_mut(), sc.timing(), &mut emit)?;
                (stepped, Some(b.setup.clone()), b.warnings())
            }
            PlantKind::Quarter(mut q) => (
                stepper::run(&mut q, sc.timing(), &mut emit)?,
                None,
                Vec::new(),
            ),
        };
        sink.finish()?;
        Ok(Finished {
            bench,
            warnings,
            simulated_s: stepped.simulated_s,
            steps: stepped.steps,
            rows,
        })
    }
}

/// The number of rows `sc` logs: from the schedule for a cycle (which ends at a known time),
/// by a dry run, which logs nothing, for a stop (whose end the simulation finds).
fn expected_rows(p: &SimParams, sc: &Scenario) -> std::io::Result<u64> {
    let (dt, per_sample) = stepper::step_for(sc.rate_hz);
    if let Some(schedule) = &sc.cycle {
        // The loop's own arithmetic: the last step is the first k with k·dt ≥ the end.
        let end = schedule.end_s();
        let mut k = ((end / dt).floor() as usize).saturating_sub(2);
        while (k as f64 * dt) < end {
            k += 1;
        }
        return Ok((k / per_sample) as u64 + 1);
    }
    let mut counter = CountingSink::default();
    prepare(p, sc)
        .map_err(std::io::Error::other)?
        .run_raw(&mut counter)?;
    Ok(counter.rows)
}

/// The speed the run starts at: the stop's v0, or the cycle's first speed.
fn initial_speed_mps(sc: &Scenario) -> f64 {
    match &sc.cycle {
        Some(schedule) => schedule.speed_at(schedule.start_s()),
        None => sc.v0_kmh / KMH_PER_MPS,
    }
}

/// Who works the pedals: the stop's full-braking pedal (with the speed held before it), or the
/// driver following a cycle.
struct Pilot<'a> {
    sc: &'a Scenario,
    state: DriverState,
    cursors: driver::TargetCursors,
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
        Pilot {
            sc,
            state: DriverState::default(),
            cursors: driver::TargetCursors::default(),
        }
    }

    fn command(&mut self, p: &SimParams, t: f64, speed_mps: f64, dt: f64) -> PilotCommand {
        let resistance = p.vehicle.resistance_n(speed_mps);
        match &self.sc.cycle {
            None => {
                let triggered = t >= self.sc.trigger_s;
                PilotCommand {
                    pedal_n: pedal_at(self.sc, t),
                    drive_force_n: if triggered { 0.0 } else { resistance },
                    triggered,
                }
            }
            Some(schedule) => {
                let target = driver::target_from(&p.cycle_driver, schedule, &mut self.cursors, t);
                let demand = driver::demand(
                    &p.cycle_driver,
                    &mut self.state,
                    target.speed_mps,
                    target.accel_mps2,
                    speed_mps,
                    resistance,
                    dt,
                );
                let pedal_n = driver::pedal_force_n(demand, self.sc.pedal_force_n);
                PilotCommand {
                    pedal_n,
                    drive_force_n: driver::drive_force_n(&p.cycle_driver, demand),
                    triggered: pedal_n > 0.0,
                }
            }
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
    /// The brake system's response time between the pedal and the master cylinder.
    delay: brake::ResponseDelay,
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
            delay: brake::ResponseDelay::default(),
        }
    }

    /// Advance the pressures by `dt` (exact first-order steps are not needed at 0.5 ms; RK would
    /// be wasted on a valve that switches between samples).
    fn advance(&mut self, p: &SimParams, pedal_n: f64, wheel_speeds_mps: [f64; 4], dt: f64) {
        self.since_abs_s += dt;
        if self.abs_enabled && self.since_abs_s >= self.abs_period_s {
            self.valves = abs::step(
                &p.abs,
                &mut self.abs,
                wheel_speeds_mps,
                pedal_n > 0.0,
                self.since_abs_s,
            );
            self.since_abs_s = 0.0;
        }
        // The brake light switch (the ABS's brake-on) is on the pedal; the pressure follows later.
        let acting_n = self.delay.push(pedal_n, dt, p.brake.response_delay_s);
        self.master_pa = (self.master_pa
            + dt * brake::master_pressure_rate(&p.brake, acting_n, self.master_pa))
        .max(0.0);
        for w in 0..4 {
            let rate = brake::wheel_pressure_rate(
                &p.brake,
                self.master_pa,
                self.wheel_pa[w],
                self.valves[w],
            );
            // The upper bound is never below 0 nor NaN (master_pa is kept ≥ 0 above, and max
            // ignores a NaN), so this clamp cannot panic.
            self.wheel_pa[w] =
                (self.wheel_pa[w] + dt * rate).clamp(0.0, self.master_pa.max(self.wheel_pa[w]));
        }
    }

    fn torques(&self, p: &SimParams) -> [f64; 4] {
        std::array::from_fn(|w| brake::brake_torque_nm(&p.brake, w, self.wheel_pa[w]))
    }
}

// Road state vector layout: u, v, r, x, ω×4, slip×4, slip angle×4, heading, lateral position.
const ROAD_N: usize = 18;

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
    y[17] = s.lateral_m;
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
        lateral_m: y[17],
    }
}

/// The road vehicle: body, wheels and tyre relaxation on the state vector; hydraulics, ABS and
/// the measured accelerations the load transfer reads between steps.
struct RoadPlant<'a> {
    p: &'a SimParams,
    sc: &'a Scenario,
    tyre: Tire,
    mu: [f64; 4],
    v0_mps: f64,
    hyd: Hydraulics,
    pilot: Pilot<'a>,
    /// The last step's accelerations, m/s²: the load transfer of eq. (7) reads them.
    ax_mps2: f64,
    ay_mps2: f64,
}

struct RoadInput {
    body: BodyInput,
    pedal_n: f64,
    braking: bool,
}

impl<'a> RoadPlant<'a> {
    fn new(p: &'a SimParams, sc: &'a Scenario) -> Self {
        let v0_mps = initial_speed_mps(sc);
        RoadPlant {
            p,
            sc,
            tyre: Tire::new(p.tire),
            mu: sc.surface.mu(&p.surface),
            v0_mps,
            hyd: Hydraulics::new(v0_mps, true),
            pilot: Pilot::new(sc),
            ax_mps2: 0.0,
            ay_mps2: 0.0,
        }
    }
}

impl Plant<ROAD_N> for RoadPlant<'_> {
    type Input = RoadInput;
    type Eval = BodyOutputs;

    fn columns(&self) -> Vec<Column> {
        let mut c = vec![
            Column::Signal(Signal::VehicleSpeed),
            Column::Signal(Signal::AccelX),
            Column::Signal(Signal::YawRate),
        ];
        for w in Wheel::ALL {
            c.push(Column::Signal(Signal::WheelSpeed(w)));
            c.push(Column::Signal(Signal::BrakePressure(w)));
            c.push(Column::Extra(format!("tire_force_x_{w}_n")));
        }
        c.push(Column::Signal(Signal::BrakeTrigger));
        c.push(Column::Signal(Signal::PedalForce));
        c.push(Column::Signal(Signal::SteeringWheelAngle));
        c.push(Column::Signal(Signal::Heading));
        c.push(Column::Signal(Signal::LateralPosition));
        c.push(Column::Extra("steer_rad".into()));
        c.push(Column::Extra("wheel_torque_nm".into()));
        c.extend(abs_columns());
        c
    }

    fn initial_state(&self) -> [f64; ROAD_N] {
        let v0 = self.v0_mps;
        pack_body(&BodyState {
            u_mps: v0,
            omega_rps: [v0 / self.p.vehicle.wheel_radius_m; 4],
            ..Default::default()
        })
    }

    fn input(&mut self, t: f64, y: &[f64; ROAD_N], dt: f64) -> RoadInput {
        let (p, body) = (self.p, unpack_body(y));
        let command = self.pilot.command(p, t, body.u_mps, dt);
        // A cycle drives through the rear wheels; before a stop the speed is simply held.
        let (drive, hold) = match self.sc.cycle {
            Some(_) => (
                rear_drive_torques(command.drive_force_n, p.vehicle.wheel_radius_m),
                0.0,
            ),
            None => ([0.0; 4], command.drive_force_n),
        };
        // A driver holds the lane on split-μ: steering against heading and yaw rate, within ±6°.
        // max/min rather than clamp, which panics on a negative or NaN limit.
        let steer = (-(p.driver.heading_gain * body.heading_rad
            + p.driver.yaw_rate_gain_s * body.yaw_rate_rps))
            .max(-p.driver.max_steer_rad)
            .min(p.driver.max_steer_rad);
        RoadInput {
            body: BodyInput {
                brake_torque_nm: self.hyd.torques(p),
                drive_torque_nm: drive,
                hold_force_n: hold,
                mu: self.mu,
                steer_rad: steer,
                ax_mps2: self.ax_mps2,
                ay_mps2: self.ay_mps2,
            },
            pedal_n: command.pedal_n,
            braking: command.triggered,
        }
    }

    fn derivatives(&self, y: &[f64; ROAD_N], input: &RoadInput) -> ([f64; ROAD_N], BodyOutputs) {
        let (d, out) = vehicle::derivatives(self.p, &self.tyre, &unpack_body(y), &input.body);
        (pack_body(&d), out)
    }

    fn log(&self, y: &[f64; ROAD_N], input: &RoadInput, out: &BodyOutputs, row: &mut [f64]) {
        let radius = self.p.vehicle.wheel_radius_m;
        let mut row = row.iter_mut();
        let mut put = |v: f64| *row.next().expect("a slot per declared column") = v;
        put(y[0]);
        put(out.ax_mps2);
        put(y[2]);
        for w in 0..4 {
            put(y[4 + w] * radius);
            put(self.hyd.wheel_pa[w]);
            put(out.wheel_fx_n[w]);
        }
        put(if input.braking { 1.0 } else { 0.0 });
        put(input.pedal_n);
        put(input.body.steer_rad * self.p.driver.steering_ratio);
        put(y[16]);
        put(y[17]);
        put(input.body.steer_rad);
        put(net_wheel_torque(
            &input.body.drive_torque_nm,
            &input.body.brake_torque_nm,
        ));
        log_abs(&mut put, &self.hyd);
    }

    fn stop_speed_mps(&self, y: &[f64; ROAD_N]) -> f64 {
        y[0]
    }

    fn end_step(&mut self, y: &mut [f64; ROAD_N], input: &RoadInput, out: &BodyOutputs, dt: f64) {
        let body = clamp_body(unpack_body(y));
        *y = pack_body(&body);
        self.ax_mps2 = out.ax_mps2;
        self.ay_mps2 = out.ay_mps2;
        let wheel_speeds = body.omega_rps.map(|w| w * self.p.vehicle.wheel_radius_m);
        self.hyd.advance(self.p, input.pedal_n, wheel_speeds, dt);
    }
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

/// The ABS state's columns, in the order [`log_abs`] fills them.
fn abs_columns() -> Vec<Column> {
    let mut c: Vec<Column> = Wheel::ALL
        .iter()
        .map(|w| Column::Extra(format!("abs_phase_{w}")))
        .collect();
    c.push(Column::Extra("abs_reference_speed_mps".into()));
    c
}

fn log_abs(put: &mut impl FnMut(f64), hyd: &Hydraulics) {
    for phase in hyd.abs.phase_codes() {
        put(phase);
    }
    put(hyd.abs.reference_speed_mps());
}

/// `x` within ±`limit`. Not `clamp`, which panics on a negative or NaN limit.
fn limited(x: f64, limit: f64) -> f64 {
    x.max(-limit).min(limit)
}

// Bench state layout: ω_g×4, ω_w×4, slip×4, T_motor×4, measured drum accel×4, virtual speed.
const BENCH_N: usize = 21;

/// The four-wheel double-drum bench, set up before the stop (placement angles, flywheels).
struct BenchPlant<'a> {
    p: &'a SimParams,
    sc: &'a Scenario,
    mode: InertiaMode,
    tyre: Tire,
    mu: [f64; 4],
    v0_mps: f64,
    static_load_n: [f64; 4],
    /// cos α_i of the placement angles, worked out once: the normal forces need it at every
    /// evaluation.
    cos_alpha: [f64; 4],
    /// Eq. (7) for the em compensation's target inertias, its constants worked out once.
    longitudinal_loads: LongitudinalLoads,
    j_mech_kgm2: [f64; 4],
    torque_limit_nm: f64,
    hyd: Hydraulics,
    pilot: Pilot<'a>,
    /// f = F_x/ΣN of the last step, per quarter, for this step's normal forces (eqs. 1–2).
    utilisation: [f64; 4],
    /// Quarter-steps with the motor at its torque limit, for the warning.
    saturated: u64,
    setup: BenchSetup,
    set_decel_mps2: f64,
    warnings: Vec<String>,
}

struct BenchInput {
    pedal_n: f64,
    triggered: bool,
    /// The motors in torque mode: a cycle throughout, a stop from the trigger on.
    braking: bool,
    torques: [f64; 4],
    drive: [f64; 4],
    /// ΣN of each quarter from the last step's utilisation (eqs. 1–2): fixed over the step.
    normal: [f64; 4],
}

impl<'a> BenchPlant<'a> {
    fn new(p: &'a SimParams, sc: &'a Scenario, mode: InertiaMode) -> Self {
        let v = &p.vehicle;
        let b = &p.bench;
        let v0 = initial_speed_mps(sc);
        let mu = sc.surface.mu(&p.surface);
        let set_decel = sc.set_decel_g.unwrap_or(sc.surface.paper_decel_g()) * G;
        let mut warnings = Vec::new();

        // Before the stop: angles from the set deceleration, flywheels from the weighed static loads.
        let static_load: [f64; 4] = std::array::from_fn(|w| v.static_load_n(w));
        let road_load = v.dynamic_loads_n(-set_decel, 0.0);
        let placements: [Placement; 4] = match b.placement_angles_deg {
            Some(given) => std::array::from_fn(|w| Placement {
                alpha_rad: given[w].to_radians(),
                wanted_rad: given[w].to_radians(),
                clamped: false,
            }),
            None => {
                std::array::from_fn(|w| bench::placement(b, static_load[w], road_load[w], mu[w]))
            }
        };
        for (w, pl) in Wheel::ALL.iter().zip(&placements) {
            if pl.clamped {
                let wanted = if pl.wanted_rad.is_nan() {
                    "the load to emulate is below W/(1 + φ²), which no angle gives".to_string()
                } else {
                    format!(
                        "{:.1}° is outside the bench's range {}°..{}°",
                        pl.wanted_rad.to_degrees(),
                        b.alpha_min_deg,
                        b.alpha_max_deg
                    )
                };
                warnings.push(format!(
                    "placement angle {w}: {wanted}; clamped to {:.1}°",
                    pl.alpha_rad.to_degrees()
                ));
            }
        }
        let inertias: [QuarterInertia; 4] = std::array::from_fn(|w| {
            inertia::select_flywheels(b, inertia::target_inertia(b, static_load[w]))
        });
        let eq28 = inertia::check_eq28(b, set_decel.max(0.8 * G));
        if !eq28.satisfied {
            warnings.push(format!(
                "eq. (28) not met: J_E,max = {:.2} kg·m² < z_f²·J_f,δmin/2 = {:.2} kg·m²",
                eq28.electric_inertia_max_kgm2, eq28.half_smallest_step_kgm2
            ));
        }
        let j_mech: [f64; 4] = std::array::from_fn(|w| inertias[w].mechanical_kgm2);
        BenchPlant {
            p,
            sc,
            mode,
            tyre: Tire::new(p.tire),
            mu,
            v0_mps: v0,
            static_load_n: static_load,
            cos_alpha: placements.map(|pl| pl.alpha_rad.cos()),
            longitudinal_loads: v.longitudinal_loads(),
            j_mech_kgm2: j_mech,
            torque_limit_nm: b.motor_torque_max_nm,
            hyd: Hydraulics::new(v0, true),
            pilot: Pilot::new(sc),
            utilisation: [0.0; 4],
            saturated: 0,
            setup: BenchSetup {
                placements,
                inertias,
                eq28,
            },
            set_decel_mps2: set_decel,
            warnings,
        }
    }

    fn tags(&self) -> BTreeMap<String, String> {
        let (placements, inertias) = (&self.setup.placements, &self.setup.inertias);
        let mut tags = BTreeMap::new();
        tags.insert("inertia".to_string(), self.mode.name().to_string());
        tags.insert(
            "set_decel_g".to_string(),
            format!("{}", self.set_decel_mps2 / G),
        );
        for w in Wheel::ALL {
            let i = w.index();
            tags.insert(
                format!("placement_angle_{w}_deg"),
                format!("{:.3}", placements[i].alpha_rad.to_degrees()),
            );
            tags.insert(
                format!("flywheels_{w}"),
                format!("{:?}", inertias[i].flywheels),
            );
            tags.insert(
                format!("mechanical_inertia_{w}_kgm2"),
                format!("{:.4}", inertias[i].mechanical_kgm2),
            );
        }
        tags.insert(
            "eq28_satisfied".to_string(),
            self.setup.eq28.satisfied.to_string(),
        );
        tags
    }

    fn warnings(&self) -> Vec<String> {
        let mut warnings = self.warnings.clone();
        if self.saturated > 0 {
            warnings.push(format!(
                "motor torque limit ({} N·m) reached in {} quarter-steps",
                self.torque_limit_nm, self.saturated
            ));
        }
        warnings
    }
}

impl Plant<BENCH_N> for BenchPlant<'_> {
    type Input = BenchInput;
    /// The tyre force of each quarter, N.
    type Eval = [f64; 4];

    fn columns(&self) -> Vec<Column> {
        let mut c = Vec::new();
        for w in Wheel::ALL {
            c.extend(
                [
                    Signal::DrumSpeed(w),
                    Signal::WheelSpeed(w),
                    Signal::DrumTorque(w),
                    Signal::MotorTorque(w),
                    Signal::BrakePressure(w),
                ]
                .map(Column::Signal),
            );
        }
        c.extend(
            [
                Signal::VehicleSpeed,
                Signal::AccelX,
                Signal::BrakeTrigger,
                Signal::PedalForce,
            ]
            .map(Column::Signal),
        );
        c.push(Column::Extra("virtual_speed_mps".into()));
        c.push(Column::Extra("wheel_torque_nm".into()));
        c.extend(abs_columns());
        c
    }

    fn initial_state(&self) -> [f64; BENCH_N] {
        let (v, b, v0) = (&self.p.vehicle, &self.p.bench, self.v0_mps);
        let mut y = [0.0; BENCH_N];
        for w in 0..4 {
            y[w] = v0 / b.drum_radius_m;
            y[4 + w] = v0 / v.wheel_radius_m;
        }
        y[20] = v0;
        y
    }

    fn input(&mut self, t: f64, y: &[f64; BENCH_N], dt: f64) -> BenchInput {
        let (p, b) = (self.p, &self.p.bench);
        // The driver reads the bench's speed, the drums' mean.
        let mean_drum = (y[0] + y[1] + y[2] + y[3]) / 4.0 * b.drum_radius_m;
        let command = self.pilot.command(p, t, mean_drum, dt);
        // A cycle runs in torque mode throughout; a stop switches at the trigger.
        let braking = self.sc.cycle.is_some() || command.triggered;
        // In a stop the bench's motors hold the speed before the trigger; no one drives the wheels.
        let drive = if self.sc.cycle.is_some() {
            rear_drive_torques(command.drive_force_n, p.vehicle.wheel_radius_m)
        } else {
            [0.0; 4]
        };
        let normal = std::array::from_fn(|w| {
            bench::normal_sum_from_cos_n(
                self.static_load_n[w],
                self.utilisation[w],
                self.cos_alpha[w],
            )
        });
        BenchInput {
            pedal_n: command.pedal_n,
            triggered: command.triggered,
            braking,
            torques: self.hyd.torques(p),
            drive,
            normal,
        }
    }

    // The quarter dynamics; `braking` switches the motors from speed to torque mode.
    fn derivatives(&self, y: &[f64; BENCH_N], input: &BenchInput) -> ([f64; BENCH_N], [f64; 4]) {
        let (p, v, b) = (self.p, &self.p.vehicle, &self.p.bench);
        let (j_mech, torque_limit, mu) = (&self.j_mech_kgm2, self.torque_limit_nm, &self.mu);
        let mut d = [0.0; BENCH_N];
        // The dynamic loads only `em` needs, worked out once per evaluation when it does.
        let loads = if input.braking && self.mode == InertiaMode::Em {
            let measured_decel = -(y[16] + y[17] + y[18] + y[19]) / 4.0;
            self.longitudinal_loads.loads_n(-measured_decel)
        } else {
            [0.0; 4]
        };
        let drum_speeds: [f64; 4] = std::array::from_fn(|w| (y[w] * b.drum_radius_m).max(0.0));
        let slips = [y[8], y[9], y[10], y[11]];
        let fx = self
            .tyre
            .fx_straight(&slips, &drum_speeds, &input.normal, mu);
        // Lane by lane, each stage for the four quarters before the next (the same operations in
        // the same order per quarter as one quarter at a time): the quarters' divisions issue
        // together instead of waiting on each other's chains.
        let circumferential: [f64; 4] = std::array::from_fn(|w| y[4 + w] * v.wheel_radius_m);
        let slip_rates: [f64; 4] = std::array::from_fn(|w| {
            let steady = tire::slip_ratio(drum_speeds[w], circumferential[w]);
            tire::slip_rate(
                steady,
                y[8 + w],
                tire::slip_reference_speed(drum_speeds[w], circumferential[w]),
                p.tire.relaxation_length_x_m,
                p.tire.min_speed_mps,
            )
        });
        let fx: [f64; 4] = std::array::from_fn(|w| {
            self.tyre
                .damped_fx_n(fx[w], slip_rates[w], drum_speeds[w], input.normal[w], mu[w])
        });
        for w in 0..4 {
            d[8 + w] = slip_rates[w];
            d[4 + w] = vehicle::wheel_acceleration(
                v.wheel_inertia_kgm2,
                v.wheel_radius_m,
                y[4 + w],
                fx[w],
                input.torques[w],
                input.drive[w],
            );
        }
        if input.braking {
            for w in 0..4 {
                let accel = bench::drum_acceleration(b, j_mech[w], fx[w], y[12 + w]);
                d[w] = if y[w] > 0.0 || accel > 0.0 {
                    accel
                } else {
                    0.0
                };
            }
            for w in 0..4 {
                // The compensation's measurement: the drum's surface acceleration, low-passed.
                d[16 + w] = (d[w] * b.drum_radius_m - y[16 + w]) / b.decel_filter_s;
            }
            let commands: [f64; 4] = match self.mode {
                InertiaMode::Mech => [0.0; 4],
                InertiaMode::Em => std::array::from_fn(|w| {
                    let target = inertia::target_inertia(b, loads[w]);
                    // Plus the quarter's share of the road load, which the drum must feel too.
                    let road_load =
                        v.resistance_n(drum_speeds[w]) / 4.0 * b.drum_radius_m / b.gear_ratio;
                    bench::em_torque_nm(b, target, j_mech[w], y[16 + w] / b.drum_radius_m)
                        - road_load
                }),
                // Needs every quarter's force: set below.
                InertiaMode::Coupled => [0.0; 4],
            };
            for w in 0..4 {
                d[12 + w] = (limited(commands[w], torque_limit) - y[12 + w]) / b.motor_lag_s;
            }
            // The virtual vehicle of `coupled`: m·v̇ = ΣF_x − F_resist, from the measured drum forces.
            let v_virtual = y[20].max(0.0);
            let net = fx.iter().sum::<f64>() - v.resistance_n(v_virtual);
            // At rest it moves only when pushed forward; it never rolls backwards.
            let accel_virtual = if v_virtual > 0.0 || net > 0.0 {
                net / v.mass_kg
            } else {
                0.0
            };
            d[20] = accel_virtual;
            if self.mode == InertiaMode::Coupled {
                for w in 0..4 {
                    let error = v_virtual - y[w] * b.drum_radius_m;
                    let command =
                        bench::coupled_torque_nm(b, j_mech[w], fx[w], accel_virtual, error);
                    d[12 + w] = (limited(command, torque_limit) - y[12 + w]) / b.motor_lag_s;
                }
            }
        }
        (d, fx)
    }

    fn log(&self, y: &[f64; BENCH_N], input: &BenchInput, fx: &[f64; 4], row: &mut [f64]) {
        let (v, b) = (&self.p.vehicle, &self.p.bench);
        let mut row = row.iter_mut();
        let mut put = |x: f64| *row.next().expect("a slot per declared column") = x;
        let mut mean = 0.0;
        for i in 0..4 {
            let drum = y[i] * b.drum_radius_m;
            mean += drum / 4.0;
            put(drum);
            put(y[4 + i] * v.wheel_radius_m);
            put(-fx[i] * b.drum_radius_m);
            put(y[12 + i]);
            put(self.hyd.wheel_pa[i]);
        }
        put(mean);
        put((y[16] + y[17] + y[18] + y[19]) / 4.0);
        put(if input.triggered { 1.0 } else { 0.0 });
        put(input.pedal_n);
        put(y[20]);
        put(net_wheel_torque(&input.drive, &input.torques));
        log_abs(&mut put, &self.hyd);
    }

    fn stop_speed_mps(&self, y: &[f64; BENCH_N]) -> f64 {
        (y[0] + y[1] + y[2] + y[3]) / 4.0 * self.p.bench.drum_radius_m
    }

    fn end_step(&mut self, y: &mut [f64; BENCH_N], input: &BenchInput, fx: &[f64; 4], dt: f64) {
        for w in 0..4 {
            y[w] = y[w].max(0.0);
            y[4 + w] = y[4 + w].max(0.0);
            y[8 + w] = y[8 + w].clamp(-1.0, 1.0);
            if y[12 + w].abs() >= self.torque_limit_nm * 0.999 {
                self.saturated += 1;
            }
            // f = F_x/ΣN for the next step's normal forces (eqs. 1–2).
            let normal = input.normal[w];
            self.utilisation[w] = if normal > 0.0 {
                (fx[w].abs() / normal).min(MAX_FRICTION)
            } else {
                0.0
            };
        }
        y[20] = y[20].max(0.0);
        let radius = self.p.vehicle.wheel_radius_m;
        let wheel_speeds = std::array::from_fn(|w| y[4 + w] * radius);
        self.hyd.advance(self.p, input.pedal_n, wheel_speeds, dt);
    }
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
        .map(|i| {
            super::tire::peak_slip_ratio(tire, (20.0 + 0.5 * f64::from(i)) / KMH_PER_MPS, phi_g).1
        })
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
    tyre_peak_adhesion_40_20(&p.tire, phi_g) + p.vehicle.resistance_n(40.0 / KMH_PER_MPS) / weight_n
}

/// The cycle comparison of the paper's §4.1: the mean absolute difference of the net wheel torque
/// (driving minus braking, summed over the wheels) between a bench run and the road run, over
/// `[from_s, to_s]`, as a percentage of the road run's mean absolute wheel torque there. Both runs
/// must follow the same schedule at the same output rate.
pub fn torque_error_pct(road: &Run, bench: &Run, from_s: f64, to_s: f64) -> Option<f64> {
    let (tr, tb) = (
        road.extra.get("wheel_torque_nm")?,
        bench.extra.get("wheel_torque_nm")?,
    );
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

/// The single-wheel test: the front-left wheel on its drum pair; state ω_g, ω_w, slip.
struct QuarterPlant<'a> {
    p: &'a SimParams,
    sc: &'a Scenario,
    equivalent_mu: f64,
    tyre: Tire,
    phi_g: f64,
    alpha_rad: f64,
    /// cos α, worked out once.
    cos_alpha: f64,
    load_n: f64,
    /// The drum's inertia: the wheel's static share of the vehicle, kg·m².
    j_drum_kgm2: f64,
    hyd: Hydraulics,
    /// f = F_x/ΣN of the last step.
    utilisation: f64,
}

struct QuarterInput {
    braking: bool,
    pedal_n: f64,
    torque_nm: f64,
    utilisation: f64,
}

impl<'a> QuarterPlant<'a> {
    fn new(p: &'a SimParams, sc: &'a Scenario, equivalent_mu: f64) -> Result<Self, String> {
        if sc.cycle.is_some() {
            return Err("the single-wheel test (--rig quarter) is one stop braked to lock without ABS and follows no drive cycle: drop --cycle/--cycle-file, or use --rig road or --rig bench".into());
        }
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
        let load = v.static_load_n(0);
        Ok(QuarterPlant {
            p,
            sc,
            equivalent_mu,
            tyre: Tire::new(p.tire),
            phi_g,
            alpha_rad: alpha,
            cos_alpha: alpha.cos(),
            load_n: load,
            // The drum stands for the wheel's static share of the vehicle: flywheels plus the motor's rest.
            j_drum_kgm2: inertia::target_inertia(b, load),
            hyd: Hydraulics::new(sc.v0_kmh / KMH_PER_MPS, false),
            utilisation: 0.0,
        })
    }

    fn tags(&self) -> BTreeMap<String, String> {
        let mut tags = BTreeMap::new();
        tags.insert(
            "placement_angle_fl_deg".to_string(),
            format!("{:.3}", self.alpha_rad.to_degrees()),
        );
        tags.insert("equivalent_mu".to_string(), self.equivalent_mu.to_string());
        tags
    }
}

impl Plant<3> for QuarterPlant<'_> {
    type Input = QuarterInput;
    /// The tyre force, N.
    type Eval = f64;

    fn columns(&self) -> Vec<Column> {
        let mut c: Vec<Column> = [
            Signal::VehicleSpeed,
            Signal::DrumSpeed(Wheel::Fl),
            Signal::WheelSpeed(Wheel::Fl),
            Signal::DrumTorque(Wheel::Fl),
            Signal::BrakePressure(Wheel::Fl),
            Signal::BrakeTrigger,
            Signal::PedalForce,
        ]
        .map(Column::Signal)
        .into();
        c.push(Column::Extra("braking_force_over_load".into()));
        c
    }

    fn initial_state(&self) -> [f64; 3] {
        let v0 = self.sc.v0_kmh / KMH_PER_MPS;
        [
            v0 / self.p.bench.drum_radius_m,
            v0 / self.p.vehicle.wheel_radius_m,
            0.0,
        ]
    }

    fn input(&mut self, t: f64, _: &[f64; 3], _: f64) -> QuarterInput {
        QuarterInput {
            braking: t >= self.sc.trigger_s,
            pedal_n: pedal_at(self.sc, t),
            torque_nm: self.hyd.torques(self.p)[0],
            utilisation: self.utilisation,
        }
    }

    fn derivatives(&self, y: &[f64; 3], input: &QuarterInput) -> ([f64; 3], f64) {
        let (p, v, b) = (self.p, &self.p.vehicle, &self.p.bench);
        let drum_speed = (y[0] * b.drum_radius_m).max(0.0);
        let normal = bench::normal_sum_from_cos_n(self.load_n, input.utilisation, self.cos_alpha);
        let mut f = self.tyre.forces(y[2], 0.0, drum_speed, normal, self.phi_g);
        let circumferential = y[1] * v.wheel_radius_m;
        let steady = tire::slip_ratio(drum_speed, circumferential);
        let d_slip = tire::slip_rate(
            steady,
            y[2],
            tire::slip_reference_speed(drum_speed, circumferential),
            p.tire.relaxation_length_x_m,
            p.tire.min_speed_mps,
        );
        f.fx_n = self
            .tyre
            .damped_fx_n(f.fx_n, d_slip, drum_speed, normal, self.phi_g);
        let d_wheel = vehicle::wheel_acceleration(
            v.wheel_inertia_kgm2,
            v.wheel_radius_m,
            y[1],
            f.fx_n,
            input.torque_nm,
            0.0,
        );
        let d_drum = if input.braking && (y[0] > 0.0 || f.fx_n > 0.0) {
            f.fx_n * b.drum_radius_m / self.j_drum_kgm2
        } else {
            0.0
        };
        ([d_drum, d_wheel, d_slip], f.fx_n)
    }

    fn log(&self, y: &[f64; 3], input: &QuarterInput, fx: &f64, row: &mut [f64]) {
        let (v, b) = (&self.p.vehicle, &self.p.bench);
        row.copy_from_slice(&[
            y[0] * b.drum_radius_m,
            y[0] * b.drum_radius_m,
            y[1] * v.wheel_radius_m,
            -fx * b.drum_radius_m,
            self.hyd.wheel_pa[0],
            if input.braking { 1.0 } else { 0.0 },
            input.pedal_n,
            -fx / self.load_n,
        ]);
    }

    fn stop_speed_mps(&self, y: &[f64; 3]) -> f64 {
        y[0] * self.p.bench.drum_radius_m
    }

    fn end_step(&mut self, y: &mut [f64; 3], input: &QuarterInput, fx: &f64, dt: f64) {
        y[0] = y[0].max(0.0);
        y[1] = y[1].max(0.0);
        y[2] = y[2].clamp(-1.0, 1.0);
        let normal = bench::normal_sum_from_cos_n(self.load_n, self.utilisation, self.cos_alpha);
        self.utilisation = if normal > 0.0 {
            (fx.abs() / normal).min(MAX_FRICTION)
        } else {
            0.0
        };
        self.hyd.advance(
            self.p,
            input.pedal_n,
            [y[1] * self.p.vehicle.wheel_radius_m; 4],
            dt,
        );
    }
}
