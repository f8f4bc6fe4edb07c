//! Parameters of the simulated vehicle and bench, with units in the names. Defaults are the
//! paper's light truck (Table 1); what the paper does not give is assumed, and each assumption
//! says why. Every field can be overridden from a TOML file (`--params FILE.toml`), in sections
//! `[vehicle]`, `[tire]`, `[brake]`, `[abs]`, `[bench]`, `[sensors]`.

use serde::{Deserialize, Serialize};

use super::abs::AbsParams;
use super::brake::BrakeParams;
use super::tire::TireParams;

/// Standard gravity, m/s².
pub const G: f64 = crate::units::G_MPS2;

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleParams {
    /// Table 1: curb weight.
    pub mass_kg: f64,
    /// Table 1: centroid height.
    pub cg_height_m: f64,
    /// Table 1: front axle to centroid (l_a).
    pub cg_to_front_m: f64,
    /// Table 1: rear axle to centroid (l_b); l_a + l_b = 3.36 m, the wheelbase.
    pub cg_to_rear_m: f64,
    /// Assumed: track of a light truck 1780 mm wide overall.
    pub track_m: f64,
    /// Assumed: yaw inertia ≈ m·(L/2)² · 0.9, a box of the truck's length with the mass at the axles.
    pub yaw_inertia_kgm2: f64,
    /// Assumed: dynamic radius of a 7.00R16LT (unloaded radius ≈ 0.387 m, ~4 % deflection).
    pub wheel_radius_m: f64,
    /// Assumed: a 16-inch steel wheel with a 7.00R16LT tyre, plus brake drum/disc and hub.
    pub wheel_inertia_kgm2: f64,
    /// Assumed rolling resistance coefficient f of eq. (5) (light-truck radial on asphalt).
    pub rolling_resistance: f64,
    /// Assumed C_D·A of eq. (5), m² (C_D ≈ 0.6 on ~3.4 m² of frontal area).
    pub drag_area_m2: f64,
    /// Air density, kg/m³.
    pub air_density_kgpm3: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        VehicleParams {
            mass_kg: 2460.0,
            cg_height_m: 0.7,
            cg_to_front_m: 1.595,
            cg_to_rear_m: 1.765,
            track_m: 1.5,
            yaw_inertia_kgm2: 6250.0,
            wheel_radius_m: 0.37,
            wheel_inertia_kgm2: 1.6,
            rolling_resistance: 0.012,
            drag_area_m2: 2.0,
            air_density_kgpm3: 1.2,
        }
    }
}

impl VehicleParams {
    pub fn wheelbase_m(&self) -> f64 {
        self.cg_to_front_m + self.cg_to_rear_m
    }

    /// Static wheel load, N: each front wheel carries m·g·l_b/(2L), each rear m·g·l_a/(2L).
    pub fn static_load_n(&self, wheel: usize) -> f64 {
        let l = self.wheelbase_m();
        let axle = if wheel < 2 { self.cg_to_rear_m } else { self.cg_to_front_m };
        self.mass_kg * G * axle / (2.0 * l)
    }

    /// Dynamic wheel loads, eq. (7) with the sign of the lateral term per side (the paper prints
    /// l_b in the rear-right term; it is l_a), N. `ax_mps2` < 0 while braking.
    pub fn dynamic_loads_n(&self, ax_mps2: f64, ay_mps2: f64) -> [f64; 4] {
        let (m, h, la, lb, d) = (self.mass_kg, self.cg_height_m, self.cg_to_front_m, self.cg_to_rear_m, self.track_m);
        let k = m * G / self.wheelbase_m();
        let front = lb / 2.0 - h * ax_mps2 / (2.0 * G);
        let rear = la / 2.0 + h * ax_mps2 / (2.0 * G);
        let lat_f = lb * h * ay_mps2 / (G * d);
        let lat_r = la * h * ay_mps2 / (G * d);
        [k * (front - lat_f), k * (front + lat_f), k * (rear - lat_r), k * (rear + lat_r)].map(|f| f.max(0.0))
    }

    /// Rolling and air resistance, eq. (5), N (opposing motion, zero at standstill).
    pub fn resistance_n(&self, speed_mps: f64) -> f64 {
        if speed_mps <= 0.0 {
            return 0.0;
        }
        self.mass_kg * G * self.rolling_resistance + 0.5 * self.air_density_kgpm3 * self.drag_area_m2 * speed_mps * speed_mps
    }
}

/// The double-drum bench, per quarter (every quarter alike).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct BenchParams {
    /// Assumed: main and auxiliary drum radius r_g (a 490 mm drum).
    pub drum_radius_m: f64,
    /// Placement angle range the mechanism allows (drum spacing l_g from sin α = (l_g/2)/(r_g + R)).
    pub alpha_min_deg: f64,
    pub alpha_max_deg: f64,
    /// Drum group J_g and basic rotating parts J_0 on the drum shaft, kg·m².
    pub drum_group_inertia_kgm2: f64,
    pub base_inertia_kgm2: f64,
    /// Transmission ratio z_f from the drum shaft to the flywheel and motor shafts.
    pub gear_ratio: f64,
    /// Motor rotor J_e, kg·m² (motor shaft).
    pub motor_inertia_kgm2: f64,
    /// The graded flywheel set J_f (flywheel shaft), kg·m²: binary steps, so any sum is reachable
    /// to the smallest step.
    pub flywheels_kgm2: Vec<f64>,
    /// Motor torque limit (motor shaft), N·m: about 45 kW at 50 km/h through z_f = 2.
    pub motor_torque_max_nm: f64,
    /// Motor torque response (frequency converter in torque mode), first-order time constant, s.
    pub motor_lag_s: f64,
    /// Low-pass time constant of the measured drum deceleration that drives the compensation, s.
    pub decel_filter_s: f64,
    /// Count the rotating-mass factor δ of eq. (25) in the target inertia. Off: on the bench the
    /// wheels really rotate, so δ would count their inertia twice in a braking test.
    pub include_rotating_mass_factor: bool,
    /// δ used when it is included (1 + δ1 + δ2·i0²·ig² − 1 with the clutch open: wheels only).
    pub rotating_mass_factor: f64,
    /// Speed-loop gain of the `coupled` mode, N·m per m/s at the motor shaft.
    pub coupled_speed_gain_nms: f64,
    /// Placement angles to use instead of those from the set deceleration (fl, fr, rl, rr), °.
    /// Unlike computed angles, given ones outside the range are an error, not a clamp.
    pub placement_angles_deg: Option<[f64; 4]>,
}

impl Default for BenchParams {
    fn default() -> Self {
        BenchParams {
            drum_radius_m: 0.245,
            alpha_min_deg: 5.0,
            alpha_max_deg: 65.0,
            drum_group_inertia_kgm2: 9.0,
            base_inertia_kgm2: 1.0,
            gear_ratio: 2.0,
            motor_inertia_kgm2: 0.35,
            flywheels_kgm2: vec![0.25, 0.5, 1.0, 2.0, 4.0],
            motor_torque_max_nm: 400.0,
            motor_lag_s: 0.005,
            decel_filter_s: 0.02,
            include_rotating_mass_factor: false,
            rotating_mass_factor: 0.04,
            coupled_speed_gain_nms: 400.0,
            placement_angles_deg: None,
        }
    }
}

/// Sensor models of the written log.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorParams {
    /// White noise on every speed, m/s (standard deviation).
    pub speed_noise_mps: f64,
    /// Quantisation step of speeds, m/s (0: none).
    pub speed_quantum_mps: f64,
    /// Latency of speed channels, s (the log shows the value this long ago).
    pub latency_s: f64,
}

impl Default for SensorParams {
    fn default() -> Self {
        SensorParams { speed_noise_mps: 0.0, speed_quantum_mps: 0.0, latency_s: 0.0 }
    }
}

/// The driver's lane keeping on the road (what keeps a split-μ stop straight): the front
/// wheels steer against the heading and the yaw rate, δ = −(k_ψ·ψ + k_r·r), within ±δ_max.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct LaneKeepingParams {
    /// k_ψ, rad of steer per rad of heading.
    pub heading_gain: f64,
    /// k_r, rad of steer per rad/s of yaw rate.
    pub yaw_rate_gain_s: f64,
    /// δ_max: about 6° at the road wheels, a quick but not violent correction.
    pub max_steer_rad: f64,
}

impl Default for LaneKeepingParams {
    fn default() -> Self {
        LaneKeepingParams { heading_gain: 1.0, yaw_rate_gain_s: 0.3, max_steer_rad: 0.1 }
    }
}

/// Peak adhesion coefficients of the test surfaces.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct SurfaceParams {
    /// The bare drum (paper: 0.78, measured with an adhesion determinator).
    pub high_mu: f64,
    /// The drum with PTFE tape (paper: 0.27).
    pub low_mu: f64,
}

impl Default for SurfaceParams {
    fn default() -> Self {
        SurfaceParams { high_mu: 0.78, low_mu: 0.27 }
    }
}

/// Everything a simulation is parameterised by.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimParams {
    pub vehicle: VehicleParams,
    pub tire: TireParams,
    pub brake: BrakeParams,
    pub abs: AbsParams,
    pub bench: BenchParams,
    pub sensors: SensorParams,
    pub surface: SurfaceParams,
    pub driver: LaneKeepingParams,
    /// The driver that follows a drive cycle.
    pub cycle_driver: super::driver::DriverParams,
}

impl SimParams {
    /// Refuse what cannot be simulated, naming the field.
    pub fn validate(&self) -> Result<(), String> {
        let v = &self.vehicle;
        let positive = [
            ("vehicle.mass_kg", v.mass_kg),
            ("vehicle.cg_height_m", v.cg_height_m),
            ("vehicle.cg_to_front_m", v.cg_to_front_m),
            ("vehicle.cg_to_rear_m", v.cg_to_rear_m),
            ("vehicle.track_m", v.track_m),
            ("vehicle.yaw_inertia_kgm2", v.yaw_inertia_kgm2),
            ("vehicle.wheel_radius_m", v.wheel_radius_m),
            ("vehicle.wheel_inertia_kgm2", v.wheel_inertia_kgm2),
            ("bench.drum_radius_m", self.bench.drum_radius_m),
            ("bench.gear_ratio", self.bench.gear_ratio),
            ("bench.motor_lag_s", self.bench.motor_lag_s),
            ("bench.decel_filter_s", self.bench.decel_filter_s),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!("{name} = {value} must be a positive number"));
            }
        }
        if !(0.0..90.0).contains(&self.bench.alpha_min_deg) || self.bench.alpha_max_deg <= self.bench.alpha_min_deg || self.bench.alpha_max_deg >= 90.0 {
            return Err(format!(
                "bench placement angle range {}°..{}° must satisfy 0 ≤ min < max < 90",
                self.bench.alpha_min_deg, self.bench.alpha_max_deg
            ));
        }
        for (name, mu) in [("surface.high_mu", self.surface.high_mu), ("surface.low_mu", self.surface.low_mu)] {
            if !(mu > 0.0 && mu <= 1.5) {
                return Err(format!("{name} = {mu} is not a friction coefficient in (0, 1.5]"));
            }
        }
        if let Some(angles) = self.bench.placement_angles_deg {
            for (w, a) in ["fl", "fr", "rl", "rr"].iter().zip(angles) {
                if !(a >= self.bench.alpha_min_deg && a <= self.bench.alpha_max_deg) {
                    return Err(format!(
                        "bench.placement_angles_deg {w} = {a}° is outside the bench's range {}°..{}°",
                        self.bench.alpha_min_deg, self.bench.alpha_max_deg
                    ));
                }
            }
        }
        if v.rolling_resistance < 0.0 || v.drag_area_m2 < 0.0 {
            return Err("vehicle.rolling_resistance and vehicle.drag_area_m2 must not be negative".into());
        }
        Ok(())
    }
}
