//! UniTire tyre model: steady-state longitudinal and lateral force (eqs. 10–12) and the
//! first-order slip relaxation the simulator integrates (eqs. 16–17). Every function is pure: the
//! answer depends on its arguments and [`TireParams`] only.
//!
//! # Conventions
//! Wheel frame: x forward in the wheel plane, y to the left, forces on the tyre from the road.
//! `fx_n > 0` pushes forward, so a braking wheel gets `fx_n < 0`. The slip angle θ is the angle of
//! the wheel-centre velocity from the wheel plane, positive when that velocity points toward +y
//! (tan θ = v_y/u); the lateral force opposes it (`fy_n ≈ −k_y·tan θ` at small slip). This is the
//! sign the equivalent slip s_y = −tan θ/(1 − s_i) implies; ISO's slip angle is −θ.
//!
//! # Slips
//! The slip ratio is s_i = (u − ωR)/max(u, |ωR|), clamped to [−1, 1]: in braking this is the paper's
//! (u − ωR)/u (1 = locked); in driving it is (u − ωR)/ωR, which stays finite when u → 0 under a
//! spinning wheel (pure spin is −1), where the braking formula would run off to −∞.
//!
//! UniTire works with the slips of the contact relative to the rolling speed ωR,
//! S_x = (ωR − u)/ωR and S_y = −u·tan θ/(ωR). In terms of s_i:
//! - braking (s_i ≥ 0): S_x = −s_i/(1 − s_i), S_y = −tan θ/(1 − s_i), the paper's form;
//! - driving (s_i < 0): S_x = −s_i, S_y = −tan θ·(1 + s_i).
//!
//! Relative slips φ_x = k_x·S_x/(μ·F_z), φ_y = k_y·S_y/(μ·F_z), φ = √(φ_x² + φ_y²), with μ the
//! friction coefficient at the current sliding speed. Normalised resultant
//! F̄ = 1 − exp(−φ − E1·φ² − (E1² + 1/12)·φ³), and F_x = F̄·(φ_x/φ)·μ·F_z, F_y = F̄·(φ_y/φ)·μ·F_z
//! (isotropic friction, μ_x = μ_y = μ, so the resultant never exceeds μ·F_z).
//!
//! The locked wheel is a limit, not a division by zero: as s_i → 1 both S_x and S_y grow like
//! 1/(1 − s_i), so φ → ∞ and F̄ → 1 while the direction φ_x : φ_y = −k_x·s_i : −k_y·tan θ stays
//! finite. The code keeps the numerators and the common factor 1/(1 − s_i) apart so that s_i = 1
//! is evaluated exactly: F_x = −μ(u/cos θ)·F_z·k_x/√(k_x² + k_y²·tan²θ).
//!
//! # Friction falling with sliding speed
//! F̄ never falls after its peak, so the fall of a real force–slip curve has to come from the
//! friction coefficient. It decays with the sliding speed v_s = √((u − ωR)² + (u·tan θ)²):
//!
//! μ(v_s) = μ_0·(r + (1 − r)·exp(−v_s/v_c)),
//!
//! an exponential Stribeck-type law (Burckhardt's speed factor exp(−c₄·v_s) with a floor):
//! μ_0 at zero sliding speed, falling toward r·μ_0 at high sliding speed, over a characteristic
//! sliding speed v_c. μ_0 is not an input: it is set so that the peak of F_x/F_z over the slip
//! ratio at the reference speed (50 km/h by default) equals the surface's peak adhesion
//! coefficient φ_g passed in. With the defaults μ_0 = 1.0976·φ_g.
//!
//! # Stiffness follows the surface
//! A tyre with fixed stiffness saturates at a slip proportional to μ·F_z/k, and a monotone decay of
//! friction only moves the peak earlier: with the law below and the dry-road stiffness kept, the
//! peak at 50 km/h falls from 13.7 % at φ_g = 0.78 to 5.8 % at 0.27 and 4.5 % at 0.2. The project's
//! premise is a peak at 10–20 % slip on every surface
//! from μ = 0.2 to 1.0, so the slip stiffnesses are taken to scale with the surface's friction
//! level and with load: k = k_nominal·(F_z/F_z,nominal)·(μ_0/μ_ref). Then φ = k_nominal·S/(μ_ref·
//! F_z,nominal·(μ/μ_0)) does not depend on F_z or on the surface, and the force–slip curve is one
//! shape scaled by μ_0·F_z: the peak slip is the same on every surface and at every load, and only
//! the speed moves it (through v_s). This is the similarity assumption that scales the force axis
//! with friction and keeps the slip axis; it departs from a brush tyre on ice, whose peak comes
//! much earlier.
//!
//! With the defaults, for any φ_g and F_z (θ = 0):
//!
//! | speed   | peak slip | peak F_x/F_z | locked F_x/F_z | locked/peak |
//! |---------|-----------|--------------|----------------|-------------|
//! | 20 km/h | 15.2 %    | 1.049·φ_g    | 0.916·φ_g      | 0.874       |
//! | 50 km/h | 13.7 %    | 1.000·φ_g    | 0.864·φ_g      | 0.864       |
//! | 80 km/h | 13.0 %    | 0.966·φ_g    | 0.857·φ_g      | 0.887       |
//!
//! # Relaxation
//! The simulator carries transient slips as states and relaxes them toward the steady values from
//! the wheel speeds, ds/dt = (u/l)·(s_n − s) ([`slip_rate`]). The relaxed longitudinal quantity is
//! the slip ratio s_i, not S_x: S_x → ∞ at lock, so a relaxed S_x would have to run to infinity
//! whenever a wheel locks, while s_i stays in [−1, 1] and its steady value is finite at every speed,
//! standstill included. At small slip, where the lag of the force build-up matters, s_i ≈ −S_x and
//! the two give the same dynamics; near lock the force is saturated and the lag hardly matters. The
//! slip angle relaxes the same way with l_y.

use serde::{Deserialize, Serialize};

use super::validate::{self, Check, Kind};
use crate::run::MAX_FRICTION;
use crate::units::KMH_PER_MPS;

/// Parameters of the tyre, with units in the names. Defaults: a 7.00R16LT light-truck tyre near
/// its static load (5–7 kN); where no measurement is at hand, a typical value is assumed and
/// says why.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct TireParams {
    /// Longitudinal slip stiffness k_x at `nominal_load_n` on a surface of friction level
    /// `stiffness_reference_mu`, N per unit slip (dF_x/dS_x at zero slip).
    pub kx_n_per_unit_slip: f64,
    /// Cornering stiffness k_y at `nominal_load_n` on a surface of friction level
    /// `stiffness_reference_mu`, N/rad.
    pub ky_n_per_rad: f64,
    /// Load at which the stiffnesses are quoted; they scale in proportion to F_z, N.
    pub nominal_load_n: f64,
    /// Friction level μ_0 (the coefficient at zero sliding speed) of the surface on which the
    /// stiffnesses are quoted; on other surfaces they scale with μ_0 (see the module docs).
    pub stiffness_reference_mu: f64,
    /// UniTire curvature factor E1 of F̄(φ).
    pub curvature_e1: f64,
    /// r = μ(v_s → ∞)/μ_0: how far friction falls at high sliding speed.
    pub sliding_friction_ratio: f64,
    /// v_c, the sliding speed over which friction falls from μ_0 toward r·μ_0, m/s.
    pub friction_decay_speed_mps: f64,
    /// Wheel-centre speed at which the peak of F_x/F_z equals the surface's peak coefficient, m/s.
    pub reference_speed_mps: f64,
    /// Longitudinal relaxation length l_x of eqs. (16–17), for the slip ratio, m.
    pub relaxation_length_x_m: f64,
    /// Lateral relaxation length l_y of eqs. (16–17), for the slip angle, m.
    pub relaxation_length_y_m: f64,
    /// Floor on the speed in the relaxation rate, so the time constant l/u stays finite at
    /// standstill, m/s.
    pub min_speed_mps: f64,
    /// Longitudinal carcass damping c at standstill, N·s/m: the contact patch's force is the
    /// carcass spring's (the force–slip curve at the relaxed slip) plus c times the deflection
    /// rate l_x·ds/dt, within the friction limit μ_0·F_z ([`Tire::damped_fx_n`]). Without it the
    /// wheel's rotation on the tyre's carcass spring is a mode at ω_n = √(R²·C_κ/(J·l_x)) (about
    /// 30 Hz here) damped only by the relaxation, ζ = u/(2·l_x·ω_n): 0.16 at 50 km/h and nearly
    /// none at walking pace, so that every ABS pressure step near standstill set the wheel
    /// swinging by metres per second about the vehicle speed. 0 turns it off.
    pub carcass_damping_x_ns_per_m: f64,
    /// Wheel-centre speed up to which the carcass damping fades out, linearly, m/s. As in the
    /// low-speed damping of transient tyre models, it tops up the relaxation where that damps
    /// too little and stays out of the way above: at speed, damping the slip's rise makes a
    /// braked wheel on low μ glide into deep slip, slowly, instead of running away, and the ABS
    /// (which sees wheel decelerations) catches it too late. Default 8 m/s.
    pub carcass_damping_speed_mps: f64,
}

impl Default for TireParams {
    fn default() -> Self {
        TireParams {
            // C_κ/F_z ≈ 14 per unit slip, inside the 10–20 usually quoted for radial tyres; on
            // the high-adhesion surface (φ_g = 0.78, μ_0 = 0.86) it is 73 kN ≈ 12·F_z. Within
            // that range the value is chosen to put the peak at 13.7 % slip at 50 km/h.
            kx_n_per_unit_slip: 85_000.0,
            // ≈ 1.3 kN/deg, C_α/F_z ≈ 12.5 per rad: a typical radial light-truck tyre.
            ky_n_per_rad: 75_000.0,
            // The middle of the vehicle's static wheel loads (5–7 kN).
            nominal_load_n: 6_000.0,
            // Stiffness as measured on a tyre test machine's high-friction surface (μ ≈ 1).
            stiffness_reference_mu: 1.0,
            // F̄ = φ + (E1 − 1/2)·φ² + …: E1 = 1/6 gives the initial curvature of the brush model
            // with parabolic pressure, φ − φ²/3 + φ³/27.
            curvature_e1: 1.0 / 6.0,
            // With v_c below: locked/peak 0.86–0.89 over 20–80 km/h (dry roads: 0.8–0.9) and the
            // peak at 13–15 % slip.
            sliding_friction_ratio: 0.78,
            friction_decay_speed_mps: 4.0,
            // 50 km/h.
            reference_speed_mps: 50.0 / KMH_PER_MPS,
            // σ_κ = C_κ/c_x with an assumed longitudinal carcass stiffness c_x ≈ 425 kN/m; the
            // longitudinal relaxation length is much shorter than the lateral one.
            relaxation_length_x_m: 0.2,
            // σ_α = C_α/c_y with an assumed lateral carcass stiffness c_y ≈ 125 kN/m, about 1.5
            // times the tyre radius.
            relaxation_length_y_m: 0.6,
            // Below walking pace the true time constant l/u grows without bound; flooring u here
            // keeps it at most 0.2 s (x) and 0.6 s (y).
            min_speed_mps: 1.0,
            // ζ ≈ 0.4 for that mode at standstill with the default stiffness and the truck's
            // wheel (2ζω_n = c·R²/J): a tyre's rubber and carcass damp it within a few cycles.
            carcass_damping_x_ns_per_m: 1800.0,
            carcass_damping_speed_mps: 8.0,
        }
    }
}

impl TireParams {
    /// Refuse what the model cannot evaluate, naming the field. The slip stiffnesses are checked
    /// per unit of the nominal load (C/F_z from 1 to 100: radial tyres are about 10–20); the
    /// relaxation lengths from 5 cm, below which the 1 ms integration step no longer resolves
    /// the relaxation l/u at 250 km/h.
    pub fn validate(&self) -> Result<(), String> {
        const STIFFNESS_X: Kind = Kind {
            noun: "a slip stiffness",
            unit: "N per unit slip",
        };
        const STIFFNESS_Y: Kind = Kind {
            noun: "a cornering stiffness",
            unit: "N/rad",
        };
        const DAMPING: Kind = Kind {
            noun: "a damping coefficient",
            unit: "N·s/m",
        };
        let mut c = Check::new("tire");
        c.above(
            "kx_n_per_unit_slip",
            self.kx_n_per_unit_slip,
            0.0,
            1e8,
            STIFFNESS_X,
        )
        .above("ky_n_per_rad", self.ky_n_per_rad, 0.0, 1e8, STIFFNESS_Y)
        .above(
            "nominal_load_n",
            self.nominal_load_n,
            0.0,
            1e7,
            validate::FORCE,
        )
        .within(
            "stiffness_reference_mu",
            self.stiffness_reference_mu,
            0.1,
            MAX_FRICTION,
            validate::FRICTION,
        )
        .within(
            "curvature_e1",
            self.curvature_e1,
            -10.0,
            10.0,
            validate::FACTOR,
        )
        .above(
            "sliding_friction_ratio",
            self.sliding_friction_ratio,
            0.0,
            1.0,
            validate::RATIO,
        )
        .within(
            "friction_decay_speed_mps",
            self.friction_decay_speed_mps,
            0.1,
            1000.0,
            validate::SPEED,
        )
        .above(
            "reference_speed_mps",
            self.reference_speed_mps,
            0.0,
            100.0,
            validate::SPEED,
        )
        .within(
            "relaxation_length_x_m",
            self.relaxation_length_x_m,
            0.05,
            5.0,
            validate::LENGTH,
        )
        .within(
            "relaxation_length_y_m",
            self.relaxation_length_y_m,
            0.05,
            5.0,
            validate::LENGTH,
        )
        .above(
            "min_speed_mps",
            self.min_speed_mps,
            0.0,
            5.0,
            validate::SPEED,
        )
        .within(
            "carcass_damping_x_ns_per_m",
            self.carcass_damping_x_ns_per_m,
            0.0,
            1e5,
            DAMPING,
        )
        .above(
            "carcass_damping_speed_mps",
            self.carcass_damping_speed_mps,
            0.0,
            100.0,
            validate::SPEED,
        );
        if c.is_clean() {
            for (field, k) in [
                ("kx_n_per_unit_slip", self.kx_n_per_unit_slip),
                ("ky_n_per_rad", self.ky_n_per_rad),
            ] {
                let per_load = k / self.nominal_load_n;
                c.require((1.0..=100.0).contains(&per_load), || {
                    format!(
                        "{field} = {}: must be 1 to 100 times nominal_load_n = {} (it is {} times)",
                        validate::number(k),
                        validate::number(self.nominal_load_n),
                        validate::number(per_load)
                    )
                });
            }
        }
        c.finish()
    }
}

/// Steady-state tyre forces in the wheel frame, N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TireForces {
    /// Longitudinal, positive forward (a braking wheel gets fx < 0).
    pub fx_n: f64,
    /// Lateral, positive to the left.
    pub fy_n: f64,
}

/// Past this relative slip F̄ is 1 to the last bit for any E1 (the exponent is at least
/// 0.75·φ + φ³/12), and capping it keeps φ = ∞ at lock from making ∞ − ∞.
const PHI_SATURATED: f64 = 1e3;

/// Steady slip ratio from the wheel-centre speed u ≥ 0 and the circumferential speed ωR:
/// (u − ωR)/max(u, |ωR|) in [−1, 1]; 0 when both are 0. Braking is positive (1 = locked), driving
/// negative (−1 = spinning on the spot). A wheel turning backward under a forward-moving centre
/// reads as locked (1).
pub fn slip_ratio(wheel_centre_speed_mps: f64, circumferential_speed_mps: f64) -> f64 {
    let u = wheel_centre_speed_mps.max(0.0);
    let wr = circumferential_speed_mps;
    let reference = u.max(wr.abs());
    if reference == 0.0 {
        return 0.0;
    }
    ((u - wr) / reference).clamp(-1.0, 1.0)
}

/// UniTire's normalised resultant force F̄(φ) = 1 − exp(−φ − E1·φ² − (E1² + 1/12)·φ³): 0 at
/// φ = 0, rising monotonically to 1 for every E1 (the exponent's derivative has no real root).
pub fn normalised_force(relative_slip: f64, curvature_e1: f64) -> f64 {
    let phi = relative_slip.clamp(0.0, PHI_SATURATED);
    let e1 = curvature_e1;
    let exponent = phi + e1 * phi * phi + (e1 * e1 + 1.0 / 12.0) * phi * phi * phi;
    // exp_m1 keeps F̄ ≈ φ accurate at small slip.
    saturating_one_minus_exp(exponent)
}

/// Sliding speed of the contact, √((u − ωR)² + (u·tan θ)²), m/s, from the slip ratio (either sign)
/// and the wheel-centre speed. A wheel spinning on the spot (s_i = −1) counts as sliding at
/// infinite speed: the slip ratio cannot tell its ωR, and friction is then at its sliding level.
pub fn sliding_speed_mps(slip_ratio: f64, slip_angle_rad: f64, wheel_centre_speed_mps: f64) -> f64 {
    let u = wheel_centre_speed_mps.max(0.0);
    let s = slip_ratio.clamp(-1.0, 1.0);
    hypot_exact(
        longitudinal_sliding_mps(s, u),
        u * tan_exact(slip_angle_rad),
    )
}

/// |u − ωR| of a clamped slip ratio `s` at wheel-centre speed `u` ≥ 0, m/s: the longitudinal part
/// of the sliding speed (infinite for a wheel spinning on the spot, s = −1).
#[inline]
fn longitudinal_sliding_mps(s: f64, u: f64) -> f64 {
    if s >= 0.0 {
        s * u
    } else if s > -1.0 {
        // Driving: ωR = u/(1 + s_i), so ωR − u = −s_i·u/(1 + s_i).
        -s * u / (1.0 + s)
    } else {
        f64::INFINITY
    }
}

/// tan θ, without the call at θ = ±0, where tan is exactly ±0: the bench's and the single-wheel
/// test's tyres never have a slip angle, and tan was a tenth of their simulation time.
#[inline]
fn tan_exact(theta_rad: f64) -> f64 {
    if theta_rad == 0.0 {
        theta_rad
    } else {
        theta_rad.tan()
    }
}

/// √(x² + y²): |x| at y = ±0 (NaN and ∞ included), ∞ if either is infinite, else the square
/// root of the sum of squares. libm's `hypot` guards against overflow and rounds to the last
/// bit, and took as long as the rest of the tyre model on the road's split-μ stop; the
/// arguments here (relative slips of at most a few hundred, sliding speeds of m/s) are far from
/// overflow, and the plain form differs from `hypot` by at most an ulp.
#[inline]
fn hypot_exact(x: f64, y: f64) -> f64 {
    if y == 0.0 {
        x.abs()
    } else if x.is_infinite() || y.is_infinite() {
        f64::INFINITY
    } else {
        (x * x + y * y).sqrt()
    }
}

/// μ(v_s)/μ_0: 1 at zero sliding speed, falling toward r.
fn friction_decay(p: &TireParams, sliding_speed_mps: f64) -> f64 {
    let r = p.sliding_friction_ratio;
    r + (1.0 - r) * (-sliding_speed_mps.max(0.0) / p.friction_decay_speed_mps).exp()
}

/// Forces divided by μ_0·F_z. Neither the load nor the surface enters (see the module docs), so
/// this is the whole shape of the model.
fn unit_forces(
    p: &TireParams,
    slip_ratio: f64,
    slip_angle_rad: f64,
    wheel_centre_speed_mps: f64,
) -> (f64, f64) {
    let s = slip_ratio.clamp(-1.0, 1.0);
    let tan_theta = tan_exact(slip_angle_rad);
    // S_x = n_x/d and S_y = n_y/d: d = ωR/u in braking, 0 at lock, kept apart so lock is a limit.
    let (n_x, n_y, d) = if s >= 0.0 {
        (-s, -tan_theta, 1.0 - s)
    } else {
        (-s, -tan_theta * (1.0 + s), 1.0)
    };
    // k/(μ_0·F_z) = k_nominal/(μ_ref·F_z,nominal): stiffness scales with both load and surface.
    let scale = p.stiffness_reference_mu * p.nominal_load_n;
    let w_x = p.kx_n_per_unit_slip * n_x / scale;
    let w_y = p.ky_n_per_rad * n_y / scale;
    let w = hypot_exact(w_x, w_y);
    if w == 0.0 {
        return (0.0, 0.0); // no slip: no force, and no direction to divide by
    }
    let decay = friction_decay(
        p,
        sliding_speed_mps(s, slip_angle_rad, wheel_centre_speed_mps),
    );
    // φ = w/(d·μ/μ_0); at lock d = 0 and φ = ∞, which normalised_force caps.
    let phi = w / (d * decay);
    let resultant = normalised_force(phi, p.curvature_e1) * decay;
    // φ_x/φ = w_x/w: the direction does not involve d, so it is finite at lock. With no slip
    // angle (w_y = ±0, w > 0) the lateral share is resultant·w_y exactly, the division skipped.
    let lateral = if w_y == 0.0 {
        resultant * w_y
    } else {
        resultant * w_y / w
    };
    (resultant * w_x / w, lateral)
}

/// −F_x/(μ_0·F_z) at θ = 0 and its slope d/ds_i, for 0 ≤ s_i < 1: the same curve as
/// [`unit_forces`], written out so the peak can be found from the slope. The value here is
/// 1 − e^(−P), slightly less accurate than [`normalised_force`] at tiny slip but one exponential
/// cheaper: the search only needs the slope's sign and the value near the peak.
fn unit_curve(p: &TireParams, slip_ratio: f64, wheel_centre_speed_mps: f64) -> (f64, f64) {
    let (s, u) = (slip_ratio, wheel_centre_speed_mps.max(0.0));
    let a = p.kx_n_per_unit_slip / (p.stiffness_reference_mu * p.nominal_load_n);
    let r = p.sliding_friction_ratio;
    let one_minus = 1.0 - s;
    let sx = s / one_minus;
    let dsx = 1.0 / (one_minus * one_minus);
    let rate = u / p.friction_decay_speed_mps;
    let e = (-s * rate).exp();
    let g = r + (1.0 - r) * e;
    let dg = -(1.0 - r) * rate * e;
    let phi = (a * sx / g).min(PHI_SATURATED);
    let dphi = a * (dsx * g - sx * dg) / (g * g);
    let e1 = p.curvature_e1;
    let c = e1 * e1 + 1.0 / 12.0;
    let remainder = (-(phi + e1 * phi * phi + c * phi * phi * phi)).exp();
    let f = 1.0 - remainder;
    let df = if phi < PHI_SATURATED {
        remainder * (1.0 + 2.0 * e1 * phi + 3.0 * c * phi * phi) * dphi
    } else {
        0.0
    };
    (g * f, dg * f + g * df)
}

/// Peak of −F_x/(μ_0·F_z) over s_i in [0, 1] at θ = 0: (slip ratio, value). The slope is positive
/// at zero slip; where it turns negative is bracketed by bisection and then pinned by the Illinois
/// variant of regula falsi (the curve is smooth and, for sane parameters, single-peaked). A slope
/// still positive just short of lock means the curve rises all the way and peaks at s_i = 1. This
/// runs on every force evaluation, hence a root search on the slope (~12 evaluations) rather than
/// a search on values.
fn unit_peak(p: &TireParams, wheel_centre_speed_mps: f64) -> (f64, f64) {
    const BISECTIONS: usize = 5;
    const MAX_FALSI: usize = 40;
    // A slip error δ costs ~κ·δ² of the peak value (κ ~ 10–100): 1e-7 leaves < 1e-12.
    const SLIP_TOLERANCE: f64 = 1e-7;
    let slope = |s: f64| unit_curve(p, s, wheel_centre_speed_mps).1;
    let (mut lo, mut hi) = (0.0, 0.5);
    let (mut f_lo, mut f_hi) = (slope(lo), slope(hi));
    if f_hi >= 0.0 {
        (lo, f_lo, hi) = (hi, f_hi, 1.0 - 1e-9);
        f_hi = slope(hi);
        if f_hi >= 0.0 {
            return (1.0, -unit_forces(p, 1.0, 0.0, wheel_centre_speed_mps).0);
        }
    }
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        let f_mid = slope(mid);
        if f_mid > 0.0 {
            (lo, f_lo) = (mid, f_mid);
        } else {
            (hi, f_hi) = (mid, f_mid);
        }
    }
    let mut estimate = 0.5 * (lo + hi);
    let mut previous = f64::NAN;
    let mut side = 0i8;
    for _ in 0..MAX_FALSI {
        // A slope of exactly zero at an end is the peak itself.
        if f_lo == 0.0 {
            estimate = lo;
            break;
        }
        if f_hi == 0.0 {
            estimate = hi;
            break;
        }
        estimate = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
        if (estimate - previous).abs() < SLIP_TOLERANCE {
            break;
        }
        previous = estimate;
        let s = estimate;
        let f = slope(s);
        if f > 0.0 {
            (lo, f_lo) = (s, f);
            // Illinois: halve the stale end's weight when the same end moves twice.
            if side == -1 {
                f_hi *= 0.5;
            }
            side = -1;
        } else if f < 0.0 {
            (hi, f_hi) = (s, f);
            if side == 1 {
                f_lo *= 0.5;
            }
            side = 1;
        } else {
            break; // s is the peak
        }
    }
    (
        estimate,
        -unit_forces(p, estimate, 0.0, wheel_centre_speed_mps).0,
    )
}

/// μ_0, the friction coefficient at zero sliding speed, that makes the peak of F_x/F_z at the
/// reference speed equal `peak_mu`.
fn static_mu(p: &TireParams, peak_mu: f64) -> f64 {
    let (_, unit) = unit_peak(p, p.reference_speed_mps);
    if unit > 0.0 && unit.is_finite() {
        peak_mu / unit
    } else {
        0.0
    }
}

/// Friction coefficient μ(v_s) at a sliding speed, on a surface of peak adhesion coefficient
/// `peak_mu` (φ_g). At v_s = 0 this is μ_0; a locked wheel (θ = 0) slides at v_s = u.
pub fn friction_coefficient(p: &TireParams, sliding_speed_mps: f64, peak_mu: f64) -> f64 {
    if peak_mu.is_nan() || peak_mu <= 0.0 {
        return 0.0;
    }
    static_mu(p, peak_mu) * friction_decay(p, sliding_speed_mps)
}

/// Steady-state forces in the wheel frame; fx positive forward (a braking wheel gets fx < 0).
///
/// `slip_ratio` is s_i in [−1, 1] (braking positive, the simulator's relaxed state), the speed is
/// the wheel-centre speed u ≥ 0 along the wheel, `fz_n` the normal load and `peak_mu` the surface's
/// peak adhesion coefficient φ_g. No load or no friction gives no force.
pub fn forces(
    p: &TireParams,
    slip_ratio: f64,
    slip_angle_rad: f64,
    wheel_centre_speed_mps: f64,
    fz_n: f64,
    peak_mu: f64,
) -> TireForces {
    let zero = TireForces {
        fx_n: 0.0,
        fy_n: 0.0,
    };
    if !(fz_n > 0.0 && peak_mu > 0.0) {
        return zero;
    }
    let (fx, fy) = unit_forces(p, slip_ratio, slip_angle_rad, wheel_centre_speed_mps);
    if fx == 0.0 && fy == 0.0 {
        return zero; // free rolling: skip the peak search
    }
    let mu_fz = static_mu(p, peak_mu) * fz_n;
    TireForces {
        fx_n: mu_fz * fx,
        fy_n: mu_fz * fy,
    }
}

/// A tyre with the peak normalisation worked out once: what a simulation steps with. Its forces
/// are those of [`forces`], without the peak search on every evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tire {
    /// The tyre's parameters.
    pub params: TireParams,
    /// μ_0 per unit of the surface's peak coefficient (the curve's shape does not depend on it).
    static_per_peak: f64,
}

impl Tire {
    /// The tyre of `params`, its normalisation worked out.
    pub fn new(params: TireParams) -> Self {
        Tire {
            params,
            static_per_peak: static_mu(&params, 1.0),
        }
    }

    /// Steady-state forces in the wheel frame, N: those of [`forces`] for the same arguments.
    pub fn forces(
        &self,
        slip_ratio: f64,
        slip_angle_rad: f64,
        wheel_centre_speed_mps: f64,
        fz_n: f64,
        peak_mu: f64,
    ) -> TireForces {
        if !(fz_n > 0.0 && peak_mu > 0.0) {
            return TireForces {
                fx_n: 0.0,
                fy_n: 0.0,
            };
        }
        let (fx, fy) = unit_forces(
            &self.params,
            slip_ratio,
            slip_angle_rad,
            wheel_centre_speed_mps,
        );
        let mu_fz = self.static_per_peak * peak_mu * fz_n;
        TireForces {
            fx_n: mu_fz * fx,
            fy_n: mu_fz * fy,
        }
    }
}

impl Tire {
    /// The longitudinal force with the carcass damping: `fx_n` from [`Tire::forces`] at the
    /// relaxed slip, minus c·l_x·ds/dt (the deflection rate; braking slip is positive and its
    /// force negative), within ±μ_0·F_z. `slip_rate_per_s` is ds/dt from [`slip_rate`]; the
    /// damping fades out linearly up to `carcass_damping_speed_mps` of wheel-centre speed.
    pub fn damped_fx_n(
        &self,
        fx_n: f64,
        slip_rate_per_s: f64,
        wheel_centre_speed_mps: f64,
        fz_n: f64,
        peak_mu: f64,
    ) -> f64 {
        let p = &self.params;
        let speed = wheel_centre_speed_mps.max(0.0);
        // At or above the fade speed the fade is ≤ 0 and the damping off: no division needed
        // to know it (most of a drive cycle is driven there).
        if !(speed < p.carcass_damping_speed_mps) {
            return fx_n;
        }
        let fade = 1.0 - speed / p.carcass_damping_speed_mps;
        if !(p.carcass_damping_x_ns_per_m > 0.0 && fade > 0.0 && fz_n > 0.0 && peak_mu > 0.0) {
            return fx_n;
        }
        let limit = self.static_per_peak * peak_mu * fz_n;
        // The damper acts through the part of the contact patch that adheres, the more of it
        // the further the force is from the friction limit: a patch that slides transmits
        // friction, not damping, and a saturated tyre must still fall to its sliding force.
        let adhering = (1.0 - fx_n.abs() / limit).clamp(0.0, 1.0);
        (fx_n
            - fade
                * adhering
                * p.carcass_damping_x_ns_per_m
                * p.relaxation_length_x_m
                * slip_rate_per_s)
            .clamp(-limit, limit)
    }
}

impl Tire {
    /// The resultant F̄ of four tyres lane by lane, what [`Tire::fx_straight`] and
    /// [`Tire::forces4`] share: the friction's decay with each sliding speed, then the
    /// normalised resultant of the relative slip φ = w/(d·decay), times the decay (each lane the
    /// same operations in the same order as the scalar tyre).
    #[inline]
    fn resultant4(&self, sliding_mps: &[f64; 4], w: &[f64; 4], d: &[f64; 4]) -> [f64; 4] {
        let p = &self.params;
        let r = p.sliding_friction_ratio;
        let e1 = p.curvature_e1;
        let cubic = e1 * e1 + 1.0 / 12.0;
        let decay_exponent: [f64; 4] =
            std::array::from_fn(|i| -sliding_mps[i].max(0.0) / p.friction_decay_speed_mps);
        let mut decay = [0.0; 4];
        for i in 0..4 {
            decay[i] = r + (1.0 - r) * decay_exponent[i].exp();
        }
        let phi: [f64; 4] =
            std::array::from_fn(|i| (w[i] / (d[i] * decay[i])).clamp(0.0, PHI_SATURATED));
        let exponent: [f64; 4] = std::array::from_fn(|i| {
            phi[i] + e1 * phi[i] * phi[i] + cubic * phi[i] * phi[i] * phi[i]
        });
        let mut resultant = [0.0; 4];
        for i in 0..4 {
            resultant[i] = saturating_one_minus_exp(exponent[i]) * decay[i];
        }
        resultant
    }
}

impl Tire {
    /// F_x of four tyres without slip angle (the bench's quarters), side by side: bit for bit
    /// `self.forces(slip[i], 0.0, speed[i], fz[i], peak_mu[i]).fx_n`, the same operations in the
    /// same order, but laid out lane by lane so that the four divisions of each stage issue
    /// together instead of one tyre's chain of divisions and exponentials waiting on the last.
    /// Without a slip angle the lateral slip is −0, its share of the resultant is ±0, and
    /// [`sliding_speed_mps`] and the resultant's norm are |·| of the longitudinal ones.
    pub fn fx_straight(
        &self,
        slip: &[f64; 4],
        speed: &[f64; 4],
        fz_n: &[f64; 4],
        peak_mu: &[f64; 4],
    ) -> [f64; 4] {
        let p = &self.params;
        let scale = p.stiffness_reference_mu * p.nominal_load_n;
        let s: [f64; 4] = std::array::from_fn(|i| slip[i].clamp(-1.0, 1.0));
        let u: [f64; 4] = std::array::from_fn(|i| speed[i].max(0.0));
        // S_x = n_x/d: d = ωR/u in braking, 1 in driving (see `unit_forces`).
        let d: [f64; 4] = std::array::from_fn(|i| if s[i] >= 0.0 { 1.0 - s[i] } else { 1.0 });
        let w_x: [f64; 4] = std::array::from_fn(|i| p.kx_n_per_unit_slip * -s[i] / scale);
        let w: [f64; 4] = std::array::from_fn(|i| w_x[i].abs());
        // u·tan 0 is 0 but for an infinite speed, where `sliding_speed_mps` takes the hypot.
        let sliding: [f64; 4] =
            std::array::from_fn(|i| hypot_exact(longitudinal_sliding_mps(s[i], u[i]), u[i] * 0.0));
        let resultant = self.resultant4(&sliding, &w, &d);
        std::array::from_fn(|i| {
            if !(fz_n[i] > 0.0 && peak_mu[i] > 0.0) {
                return 0.0;
            }
            let mu_fz = self.static_per_peak * peak_mu[i] * fz_n[i];
            // No slip: no force (`unit_forces` returns before dividing by w = 0).
            let unit = if w[i] == 0.0 {
                0.0
            } else {
                resultant[i] * w_x[i] / w[i]
            };
            mu_fz * unit
        })
    }
}

impl Tire {
    /// The forces of four tyres side by side, bit for bit `self.forces(slip[i], slip_angle[i],
    /// speed[i], fz[i], peak_mu[i])` for each (the same operations in the same order, the tangent
    /// of each slip angle taken once), laid out lane by lane as [`Tire::fx_straight`] is.
    pub fn forces4(
        &self,
        slip: &[f64; 4],
        slip_angle_rad: &[f64; 4],
        speed: &[f64; 4],
        fz_n: &[f64; 4],
        peak_mu: &[f64; 4],
    ) -> [TireForces; 4] {
        let p = &self.params;
        let scale = p.stiffness_reference_mu * p.nominal_load_n;
        let s: [f64; 4] = std::array::from_fn(|i| slip[i].clamp(-1.0, 1.0));
        let mut tan_theta = [0.0; 4];
        for i in 0..4 {
            tan_theta[i] = tan_exact(slip_angle_rad[i]);
        }
        let u: [f64; 4] = std::array::from_fn(|i| speed[i].max(0.0));
        let n_y: [f64; 4] = std::array::from_fn(|i| {
            if s[i] >= 0.0 {
                -tan_theta[i]
            } else {
                -tan_theta[i] * (1.0 + s[i])
            }
        });
        let d: [f64; 4] = std::array::from_fn(|i| if s[i] >= 0.0 { 1.0 - s[i] } else { 1.0 });
        let w_x: [f64; 4] = std::array::from_fn(|i| p.kx_n_per_unit_slip * -s[i] / scale);
        let w_y: [f64; 4] = std::array::from_fn(|i| p.ky_n_per_rad * n_y[i] / scale);
        let mut w = [0.0; 4];
        let mut sliding = [0.0; 4];
        for i in 0..4 {
            w[i] = hypot_exact(w_x[i], w_y[i]);
            sliding[i] = hypot_exact(longitudinal_sliding_mps(s[i], u[i]), u[i] * tan_theta[i]);
        }
        let resultant = self.resultant4(&sliding, &w, &d);
        std::array::from_fn(|i| {
            if !(fz_n[i] > 0.0 && peak_mu[i] > 0.0) {
                return TireForces {
                    fx_n: 0.0,
                    fy_n: 0.0,
                };
            }
            let mu_fz = self.static_per_peak * peak_mu[i] * fz_n[i];
            let (fx, fy) = if w[i] == 0.0 {
                (0.0, 0.0)
            } else {
                let lateral = if w_y[i] == 0.0 {
                    resultant[i] * w_y[i]
                } else {
                    resultant[i] * w_y[i] / w[i]
                };
                (resultant[i] * w_x[i] / w[i], lateral)
            };
            TireForces {
                fx_n: mu_fz * fx,
                fy_n: mu_fz * fy,
            }
        })
    }
}

/// 1 − e^(−x) as [`normalised_force`] computes it, −expm1(−x), without the call where the answer
/// is exactly 1: for x > 40, e^(−x) < 2⁻⁵⁷ is below half an ulp of 1 (glibc's expm1 returns
/// −1 from −56·ln 2 ≈ −38.8 on), as for every wheel near lock.
#[inline]
fn saturating_one_minus_exp(x: f64) -> f64 {
    if x > 40.0 {
        1.0
    } else {
        -(-x).exp_m1()
    }
}

/// Where the longitudinal force–slip curve (θ = 0) peaks at a wheel-centre speed: (slip ratio,
/// peak F_x/F_z). The load does not enter: the curve's shape is load-independent.
pub fn peak_slip_ratio(p: &TireParams, wheel_centre_speed_mps: f64, peak_mu: f64) -> (f64, f64) {
    let (slip, unit) = unit_peak(p, wheel_centre_speed_mps);
    let mu0 = if peak_mu > 0.0 {
        static_mu(p, peak_mu)
    } else {
        0.0
    };
    (slip, mu0 * unit)
}

/// Relaxation of a slip quantity toward its steady value, eqs. (16–17):
/// ds/dt = (max(u, u_min)/l)·(s_steady − s). The simulator applies it to the slip ratio s_i with
/// l_x and to the slip angle with l_y. The speed floor keeps the time constant l/u finite at
/// standstill, so a stopped wheel's slip still decays. `relaxation_length_m` must be positive.
/// For the slip ratio the speed is [`slip_reference_speed`], the one s_i is normalised by.
pub fn slip_rate(
    steady: f64,
    current: f64,
    speed_mps: f64,
    relaxation_length_m: f64,
    min_speed_mps: f64,
) -> f64 {
    speed_mps.max(min_speed_mps) / relaxation_length_m * (steady - current)
}

/// The speed the longitudinal slip relaxes with: the faster of the wheel centre and the tread,
/// max(u, |ωR|), the speed s_i is normalised by. Then l·ds/dt = (u − ωR) − max(u, |ωR|)·s, the
/// contact's deflection law, whichever moves: a braked wheel (u > ωR) relaxes with u as
/// eqs. (16–17) have it, and a wheel that turns while its centre stands (the tyre unwinding
/// after a stop) sheds its slip within l of tread instead of being pushed round by a force its
/// standing centre cannot relax.
pub fn slip_reference_speed(wheel_centre_speed_mps: f64, circumferential_speed_mps: f64) -> f64 {
    wheel_centre_speed_mps
        .max(0.0)
        .max(circumferential_speed_mps.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    const KMH: f64 = 1.0 / 3.6;
    /// μ_0/φ_g with the defaults, from an independent brute-force search of the curve
    /// (10⁶ slip points, then 10⁵ around the best): 1/0.911112969.
    const STATIC_PER_PEAK: f64 = 1.097558737;

    fn p() -> TireParams {
        TireParams::default()
    }

    fn rel_close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1e-300)
    }

    /// Peak of −F_x/F_z over a uniform slip grid, through `forces` alone.
    fn brute_peak(speed: f64, fz: f64, mu: f64) -> (f64, f64) {
        let mut best = (0.0, f64::NEG_INFINITY);
        for i in 0..=20_000 {
            let s = i as f64 / 20_000.0;
            let mu_x = -forces(&p(), s, 0.0, speed, fz, mu).fx_n / fz;
            if mu_x > best.1 {
                best = (s, mu_x);
            }
        }
        best
    }

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        assert_eq!(p().validate(), Ok(()));
        let bad = [
            TireParams {
                kx_n_per_unit_slip: 0.0,
                ..p()
            },
            TireParams {
                friction_decay_speed_mps: -1.0,
                ..p()
            },
            TireParams {
                relaxation_length_x_m: f64::NAN,
                ..p()
            },
            TireParams {
                sliding_friction_ratio: 1.2,
                ..p()
            },
            TireParams {
                curvature_e1: f64::INFINITY,
                ..p()
            },
        ];
        let names = [
            "kx_n_per_unit_slip",
            "friction_decay_speed_mps",
            "relaxation_length_x_m",
            "sliding_friction_ratio",
            "curvature_e1",
        ];
        for (params, name) in bad.iter().zip(names) {
            let err = params.validate().unwrap_err();
            assert!(err.contains(name), "{err}");
        }
    }

    #[test]
    fn serde_fills_defaults_and_refuses_unknown_fields() {
        use serde::de::value::{Error, MapDeserializer};
        let partial =
            MapDeserializer::<_, Error>::new(vec![("kx_n_per_unit_slip", 90_000.0)].into_iter());
        let params = TireParams::deserialize(partial).unwrap();
        assert_eq!(
            params,
            TireParams {
                kx_n_per_unit_slip: 90_000.0,
                ..p()
            }
        );
        let unknown = MapDeserializer::<_, Error>::new(vec![("kx", 90_000.0)].into_iter());
        assert!(TireParams::deserialize(unknown).is_err());
    }

    #[test]
    fn normalised_force_matches_hand_values() {
        // φ = 1, E1 = 1/6: exponent 1 + 1/6 + (1/36 + 1/12) = 23/18, F̄ = 1 − e^(−23/18).
        assert!((normalised_force(1.0, 1.0 / 6.0) - 0.721_344_151_858_469).abs() < 1e-12);
        // E1 = 0, φ = 2: exponent 2 + 8/12, F̄ = 1 − e^(−8/3).
        assert!((normalised_force(2.0, 0.0) - 0.930_516_548_777_199).abs() < 1e-12);
        // Series F̄ = φ + (E1 − 1/2)·φ² + (E1 − 1/2)²·φ³ + O(φ⁴): with E1 = 1/6, φ − φ²/3 + φ³/9,
        // the brush model's φ − φ²/3 to second order.
        for phi in [0.05, 0.1, 0.2] {
            let series = phi - phi * phi / 3.0 + phi * phi * phi / 9.0;
            assert!(
                (normalised_force(phi, 1.0 / 6.0) - series).abs() < 0.1 * phi.powi(4),
                "φ = {phi}"
            );
        }
        assert_eq!(normalised_force(0.0, 1.0 / 6.0), 0.0);
        assert_eq!(normalised_force(f64::INFINITY, -3.0), 1.0);
        // Monotone for any E1.
        for e1 in [-2.0, -0.5, 0.0, 1.0 / 6.0, 1.0] {
            let mut last = 0.0;
            for i in 1..=1000 {
                let f = normalised_force(i as f64 * 0.01, e1);
                assert!(f >= last && f <= 1.0, "E1 = {e1}");
                last = f;
            }
        }
    }

    #[test]
    fn static_friction_matches_an_independent_peak_search() {
        for mu in [0.27, 0.78] {
            let mu0 = friction_coefficient(&p(), 0.0, mu);
            assert!(rel_close(mu0, mu * STATIC_PER_PEAK, 1e-7), "{mu0}");
        }
        // Hand value of the law at the lock of a 50 km/h wheel: r + (1 − r)·e^(−13.889/4).
        let g = 0.78 + 0.22 * (-(50.0 * KMH) / 4.0f64).exp();
        assert!(rel_close(
            friction_coefficient(&p(), 50.0 * KMH, 0.78),
            0.78 * STATIC_PER_PEAK * g,
            1e-7
        ));
    }

    #[test]
    fn small_slip_force_is_stiffness_times_slip() {
        let (u, fz, mu) = (50.0 * KMH, 6000.0, 0.78);
        let mu0 = mu * STATIC_PER_PEAK;
        // Longitudinal: S_x = −s/(1 − s), k_x at this load and surface = 85 kN·(6/6)·μ_0/1.
        let s = 0.002;
        let sx = s / (1.0 - s);
        let kx = 85_000.0 * mu0;
        let decay = 0.78 + 0.22 * (-(s * u) / 4.0f64).exp();
        let phi = 85_000.0 / 6000.0 * sx / decay;
        // F̄ = φ(1 − φ/3 + φ²/9 + …) and φ·μ·F_z = k_x·S_x.
        let expected = -kx * sx * (1.0 - phi / 3.0 + phi * phi / 9.0);
        let f = forces(&p(), s, 0.0, u, fz, mu);
        assert!(
            rel_close(f.fx_n, expected, 1e-5),
            "{} vs {expected}",
            f.fx_n
        );
        assert!(rel_close(f.fx_n, -kx * sx, 0.01));
        assert_eq!(f.fy_n, 0.0);
        // Lateral: S_y = −tan θ, k_y = 75 kN/rad·μ_0.
        let theta: f64 = 0.002;
        let ky = 75_000.0 * mu0;
        let decay = 0.78 + 0.22 * (-(u * theta.tan()) / 4.0f64).exp();
        let phi = 75_000.0 / 6000.0 * theta.tan() / decay;
        let expected = -ky * theta.tan() * (1.0 - phi / 3.0 + phi * phi / 9.0);
        let f = forces(&p(), 0.0, theta, u, fz, mu);
        assert!(
            rel_close(f.fy_n, expected, 1e-5),
            "{} vs {expected}",
            f.fy_n
        );
        assert_eq!(f.fx_n, 0.0);
    }

    #[test]
    fn peak_search_curve_is_the_force_curve_and_its_slope() {
        for u in [0.0, 20.0 * KMH, 50.0 * KMH, 30.0] {
            for s in [0.001, 0.05, 0.137, 0.3, 0.9, 0.999] {
                let (value, slope) = unit_curve(&p(), s, u);
                assert!(
                    rel_close(value, -unit_forces(&p(), s, 0.0, u).0, 1e-9),
                    "u {u} s {s}"
                );
                let h = 1e-6;
                let numeric =
                    (unit_curve(&p(), s + h, u).0 - unit_curve(&p(), s - h, u).0) / (2.0 * h);
                assert!(
                    (slope - numeric).abs() < 1e-5 * (1.0 + slope.abs()),
                    "u {u} s {s}: {slope} vs {numeric}"
                );
            }
        }
        // Without friction decay (at standstill) the curve only rises: the peak is the lock.
        let (slip, value) = unit_peak(&p(), 0.0);
        assert_eq!((slip, value), (1.0, 1.0));
    }

    #[test]
    fn no_slip_no_load_or_no_friction_gives_no_force() {
        let zero = TireForces {
            fx_n: 0.0,
            fy_n: 0.0,
        };
        for u in [0.0, 0.01, 1.0, 14.0, 30.0] {
            assert_eq!(forces(&p(), 0.0, 0.0, u, 6000.0, 0.78), zero);
            assert_eq!(forces(&p(), slip_ratio(u, u), 0.0, u, 6000.0, 0.78), zero);
            for fz in [0.0, -100.0] {
                assert_eq!(forces(&p(), 0.2, 0.1, u, fz, 0.78), zero);
            }
            assert_eq!(forces(&p(), 0.2, 0.1, u, 6000.0, 0.0), zero);
        }
        assert_eq!(
            forces(&p(), slip_ratio(0.0, 0.0), 0.0, 0.0, 6000.0, 0.78),
            zero
        );
    }

    #[test]
    fn locked_wheel_slides_at_the_sliding_coefficient() {
        let fz = 6000.0;
        for mu in [0.27, 0.78] {
            for u in [0.0, 5.0, 50.0 * KMH, 30.0] {
                let f = forces(&p(), 1.0, 0.0, u, fz, mu);
                let sliding = friction_coefficient(&p(), u, mu);
                assert!(rel_close(f.fx_n, -sliding * fz, 1e-12), "{f:?}");
                assert_eq!(f.fy_n, 0.0);
                // The limit is continuous.
                let near = forces(&p(), 1.0 - 1e-9, 0.0, u, fz, mu);
                assert!(rel_close(near.fx_n, f.fx_n, 1e-6));
            }
            // Locked/peak at 50 km/h: hand value 0.78683/0.91111 = 0.8636, in the dry 0.8–0.9.
            let ratio = friction_coefficient(&p(), 50.0 * KMH, mu) / mu;
            assert!(
                (ratio - 0.8636).abs() < 1e-3 && (0.8..=0.9).contains(&ratio),
                "{ratio}"
            );
        }
        // With a slip angle: resultant μ(u/cos θ)·F_z, direction (−k_x, −k_y·tan θ).
        let (u, theta, mu) = (50.0 * KMH, 0.2f64, 0.78);
        let f = forces(&p(), 1.0, theta, u, fz, mu);
        let sliding = friction_coefficient(&p(), u / theta.cos(), mu);
        let (kx, ky) = (85_000.0f64, 75_000.0 * theta.tan());
        let norm = kx.hypot(ky);
        assert!(f.fx_n.is_finite() && f.fy_n.is_finite());
        assert!(rel_close(f.fx_n, -sliding * fz * kx / norm, 1e-12), "{f:?}");
        assert!(rel_close(f.fy_n, -sliding * fz * ky / norm, 1e-12), "{f:?}");
        let near = forces(&p(), 1.0 - 1e-9, theta, u, fz, mu);
        assert!(rel_close(near.fx_n, f.fx_n, 1e-6) && rel_close(near.fy_n, f.fy_n, 1e-6));
    }

    #[test]
    fn finite_everywhere_on_the_grid() {
        for i in 0..=200 {
            let s = -1.0 + i as f64 * 0.01;
            for j in 0..=60 {
                let theta = -0.3 + j as f64 * 0.01;
                for u in [0.0, 0.01, 1.0, 14.0, 30.0] {
                    for fz in [0.0, 6000.0] {
                        let f = forces(&p(), s, theta, u, fz, 0.78);
                        assert!(
                            f.fx_n.is_finite() && f.fy_n.is_finite(),
                            "s {s} θ {theta} u {u} fz {fz}: {f:?}"
                        );
                        let limit = friction_coefficient(&p(), 0.0, 0.78) * fz;
                        assert!(f.fx_n.hypot(f.fy_n) <= limit * (1.0 + 1e-12));
                        assert!(sliding_speed_mps(s, theta, u).is_finite() || s == -1.0);
                    }
                }
            }
        }
    }

    #[test]
    fn force_slip_curve_peaks_at_the_surface_coefficient_at_50_kmh() {
        for mu in [0.27, 0.78] {
            for fz in [5000.0, 6000.0, 7000.0] {
                let (slip, peak) = brute_peak(50.0 * KMH, fz, mu);
                assert!((0.10..=0.20).contains(&slip), "μ {mu}: peak at {slip}");
                assert!(rel_close(peak, mu, 0.01), "μ {mu}: peak {peak}");
                assert!(rel_close(peak, mu, 1e-6), "μ {mu}: peak {peak}");
                let (helper_slip, helper_peak) = peak_slip_ratio(&p(), 50.0 * KMH, mu);
                assert!((helper_slip - slip).abs() < 1e-4 && rel_close(helper_peak, peak, 1e-7));
                // The documented 13.7 %.
                assert!((slip - 0.137).abs() < 1e-3, "{slip}");
            }
        }
    }

    #[test]
    fn peak_stays_in_band_from_20_to_80_kmh_and_mu_02_to_1() {
        // (speed, documented peak slip, documented peak/φ_g, from the independent search).
        for (kmh, slip_doc, ratio_doc) in [
            (20.0, 0.1515, 1.04869),
            (50.0, 0.1370, 1.0),
            (80.0, 0.1299, 0.96573),
        ] {
            for mu in [0.2, 0.27, 0.5, 0.78, 1.0] {
                let (slip, peak) = brute_peak(kmh * KMH, 6000.0, mu);
                assert!((0.10..=0.20).contains(&slip), "{kmh} km/h μ {mu}: {slip}");
                assert!((slip - slip_doc).abs() < 5e-4, "{kmh} km/h μ {mu}: {slip}");
                assert!(
                    rel_close(peak / mu, ratio_doc, 1e-4),
                    "{kmh} km/h μ {mu}: {}",
                    peak / mu
                );
                // After the peak the curve falls toward the sliding level.
                let locked = -forces(&p(), 1.0, 0.0, kmh * KMH, 6000.0, mu).fx_n / 6000.0;
                assert!(locked < 0.95 * peak);
            }
        }
    }

    #[test]
    fn the_cached_tyre_gives_the_same_forces() {
        let tire = Tire::new(p());
        for (s, a, u, mu) in [
            (0.1, 0.0, 13.9, 0.78),
            (0.5, 0.05, 8.0, 0.27),
            (1.0, -0.1, 3.0, 0.5),
            (-0.2, 0.0, 10.0, 0.78),
        ] {
            let (a1, b1) = (
                forces(&p(), s, a, u, 6000.0, mu),
                tire.forces(s, a, u, 6000.0, mu),
            );
            assert!(
                rel_close(a1.fx_n, b1.fx_n, 1e-12) && rel_close(a1.fy_n, b1.fy_n, 1e-12)
                    || (a1.fx_n - b1.fx_n).abs() < 1e-9
            );
        }
    }

    #[test]
    fn the_four_lane_straight_tyre_is_the_scalar_one_bit_for_bit() {
        let tire = Tire::new(p());
        let mut slips: Vec<f64> = (0..=400).map(|i| -1.0 + i as f64 * 0.005).collect();
        slips.extend([
            -1.5,
            1.5,
            1.0 - 1e-9,
            1e-300,
            -1e-300,
            -0.0,
            0.999_999,
            f64::NAN,
        ]);
        let speeds = [
            0.0,
            -0.0,
            -3.0,
            1e-9,
            0.3,
            5.0,
            50.0 * KMH,
            31.0,
            80.0,
            f64::INFINITY,
        ];
        let loads = [6000.0, 0.0, -10.0, 7200.5, 1e-3];
        let mus = [0.78, 0.27, 0.0, 1.0];
        let mut lanes = Vec::new();
        for &s in &slips {
            for &u in &speeds {
                for (k, &fz) in loads.iter().enumerate() {
                    lanes.push((s, u, fz, mus[(k + lanes.len()) % mus.len()]));
                }
            }
        }
        let mut checked = 0;
        for four in lanes.chunks_exact(4) {
            let slip = std::array::from_fn(|i| four[i].0);
            let speed = std::array::from_fn(|i| four[i].1);
            let fz = std::array::from_fn(|i| four[i].2);
            let mu = std::array::from_fn(|i| four[i].3);
            let fast = tire.fx_straight(&slip, &speed, &fz, &mu);
            for i in 0..4 {
                let scalar = tire.forces(slip[i], 0.0, speed[i], fz[i], mu[i]).fx_n;
                let same =
                    fast[i].to_bits() == scalar.to_bits() || (fast[i].is_nan() && scalar.is_nan());
                assert!(
                    same,
                    "s {} u {} fz {} μ {}: {} vs {scalar}",
                    slip[i], speed[i], fz[i], mu[i], fast[i]
                );
                checked += 1;
            }
        }
        assert!(checked > 10_000);
    }

    #[test]
    fn the_four_lane_tyre_is_the_scalar_one_bit_for_bit() {
        let tire = Tire::new(p());
        let slips = [
            -1.5,
            -1.0,
            -0.6,
            -0.05,
            -1e-300,
            -0.0,
            0.0,
            1e-9,
            0.02,
            0.137,
            0.4,
            0.999_999,
            1.0,
            1.2,
            f64::NAN,
        ];
        let angles = [0.0, -0.0, 1e-12, 0.003, -0.02, 0.1, -0.3, 1.4, f64::NAN];
        let speeds = [0.0, -2.0, 1e-9, 0.7, 13.9, 30.0, f64::INFINITY];
        let loads = [6000.0, 0.0, -1.0, 7300.25];
        let mus = [0.78, 0.27, 0.0];
        let mut lanes = Vec::new();
        for &s in &slips {
            for &a in &angles {
                for &u in &speeds {
                    let k = lanes.len();
                    lanes.push((s, a, u, loads[k % loads.len()], mus[k % mus.len()]));
                }
            }
        }
        let same = |x: f64, y: f64| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan());
        let mut checked = 0;
        for four in lanes.chunks_exact(4) {
            let pick = |f: fn(&(f64, f64, f64, f64, f64)) -> f64| -> [f64; 4] {
                std::array::from_fn(|i| f(&four[i]))
            };
            let (slip, angle, speed, fz, mu) = (
                pick(|l| l.0),
                pick(|l| l.1),
                pick(|l| l.2),
                pick(|l| l.3),
                pick(|l| l.4),
            );
            let fast = tire.forces4(&slip, &angle, &speed, &fz, &mu);
            for i in 0..4 {
                let scalar = tire.forces(slip[i], angle[i], speed[i], fz[i], mu[i]);
                assert!(
                    same(fast[i].fx_n, scalar.fx_n) && same(fast[i].fy_n, scalar.fy_n),
                    "{:?}: {:?} vs {scalar:?}",
                    four[i],
                    fast[i]
                );
                checked += 1;
            }
        }
        assert!(checked > 800);
    }

    #[test]
    fn one_minus_exp_saturates_where_expm1_does() {
        for x in [
            0.0,
            1e-300,
            1e-8,
            0.5,
            3.0,
            20.0,
            38.0,
            38.9,
            39.99,
            40.0,
            40.01,
            41.0,
            1e3,
            1e9,
            f64::INFINITY,
        ] {
            let direct = -(-x).exp_m1();
            assert_eq!(
                saturating_one_minus_exp(x).to_bits(),
                direct.to_bits(),
                "x = {x}"
            );
        }
    }

    #[test]
    fn odd_in_slip_angle() {
        for s in [-0.5, -0.05, 0.0, 0.05, 0.137, 0.5, 1.0] {
            for theta in [0.01, 0.05, 0.1, 0.3] {
                for u in [0.0, 14.0] {
                    let a = forces(&p(), s, theta, u, 6000.0, 0.78);
                    let b = forces(&p(), s, -theta, u, 6000.0, 0.78);
                    assert!(
                        (a.fy_n + b.fy_n).abs() <= 1e-12 * a.fy_n.abs(),
                        "{a:?} {b:?}"
                    );
                    assert!(
                        (a.fx_n - b.fx_n).abs() <= 1e-12 * a.fx_n.abs().max(1.0),
                        "{a:?} {b:?}"
                    );
                    if theta > 0.0 && s < 1.0 && s > -1.0 {
                        assert!(a.fy_n < 0.0, "the lateral force opposes the slip angle");
                    }
                }
            }
        }
    }

    #[test]
    fn combined_slip_shares_the_friction_ellipse() {
        let (u, fz, mu) = (50.0 * KMH, 6000.0, 0.78);
        for s in [0.02, 0.137, 0.5, 1.0] {
            let pure = forces(&p(), s, 0.0, u, fz, mu);
            let combined = forces(&p(), s, 0.1, u, fz, mu);
            assert!(
                combined.fx_n.abs() < pure.fx_n.abs(),
                "s {s}: {combined:?} vs {pure:?}"
            );
            let limit = friction_coefficient(&p(), sliding_speed_mps(s, 0.1, u), mu) * fz;
            assert!(combined.fx_n.hypot(combined.fy_n) <= limit * (1.0 + 1e-12));
        }
        let lateral_only = forces(&p(), 0.0, 0.1, u, fz, mu);
        for s in [0.05, 0.2, 0.6] {
            assert!(forces(&p(), s, 0.1, u, fz, mu).fy_n.abs() < lateral_only.fy_n.abs());
        }
    }

    #[test]
    fn driving_slip_pushes_forward() {
        let (u, fz, mu) = (14.0, 6000.0, 0.78);
        for s in [-0.001, -0.05, -0.2, -0.6, -1.0] {
            assert!(forces(&p(), s, 0.0, u, fz, mu).fx_n > 0.0, "s {s}");
        }
        // Antisymmetric to first order: S_x = −s driving, −s/(1 − s) braking.
        let drive = forces(&p(), -0.001, 0.0, u, fz, mu).fx_n;
        let brake = forces(&p(), 0.001, 0.0, u, fz, mu).fx_n;
        assert!(rel_close(drive, -brake, 2e-3), "{drive} {brake}");
        // Spinning on the spot: slip −1, fully sliding, F_x = r·μ_0·F_z.
        let s = slip_ratio(0.0, 5.0);
        assert_eq!(s, -1.0);
        let f = forces(&p(), s, 0.0, 0.0, fz, mu);
        assert!(
            rel_close(f.fx_n, 0.78 * mu * STATIC_PER_PEAK * fz, 1e-7),
            "{f:?}"
        );
    }

    #[test]
    fn sliding_speed_is_the_contact_slip_velocity() {
        // Braking u = 10, ωR = 8: slides at 2 m/s; driving u = 10, ωR = 12.5: at 2.5 m/s.
        assert!((sliding_speed_mps(slip_ratio(10.0, 8.0), 0.0, 10.0) - 2.0).abs() < 1e-12);
        assert!((sliding_speed_mps(slip_ratio(10.0, 12.5), 0.0, 10.0) - 2.5).abs() < 1e-12);
        // With a slip angle the lateral slip velocity u·tan θ adds in quadrature.
        let v = sliding_speed_mps(0.2, 0.1, 10.0);
        assert!((v - 2.0f64.hypot(10.0 * 0.1f64.tan())).abs() < 1e-12);
        assert_eq!(sliding_speed_mps(0.0, 0.0, 0.0), 0.0);
        assert_eq!(sliding_speed_mps(-1.0, 0.0, 0.0), f64::INFINITY);
    }

    #[test]
    fn driving_with_slip_angle_points_along_the_practical_slips() {
        // s_i = −0.5, θ = 0.1: S_x = 0.5, S_y = −tan θ·(1 + s_i) = −0.5·tan θ.
        let (s, theta) = (-0.5, 0.1f64);
        let f = forces(&p(), s, theta, 14.0, 6000.0, 0.78);
        let expected = -75_000.0 * theta.tan() * 0.5 / (85_000.0 * 0.5);
        assert!(rel_close(f.fy_n / f.fx_n, expected, 1e-12), "{f:?}");
        // Pure spin: the contact slides along the wheel, no lateral force.
        let spin = forces(&p(), -1.0, theta, 14.0, 6000.0, 0.78);
        assert_eq!(spin.fy_n, 0.0);
        assert!(spin.fx_n > 0.0);
    }

    #[test]
    fn slip_ratio_from_speeds() {
        assert!((slip_ratio(10.0, 8.0) - 0.2).abs() < 1e-15);
        assert_eq!(slip_ratio(10.0, 0.0), 1.0);
        assert!((slip_ratio(10.0, 12.5) + 0.2).abs() < 1e-15);
        assert_eq!(slip_ratio(10.0, 10.0), 0.0);
        assert_eq!(slip_ratio(0.0, 0.0), 0.0);
        assert_eq!(slip_ratio(0.0, 3.0), -1.0);
        assert_eq!(slip_ratio(10.0, -1.0), 1.0);
        assert_eq!(slip_ratio(0.0, -1.0), 1.0);
        for u in [0.0, 1e-300, 0.01, 14.0] {
            for wr in [-5.0, 0.0, 1e-300, 0.005, 14.0, 40.0] {
                let s = slip_ratio(u, wr);
                assert!(s.is_finite() && (-1.0..=1.0).contains(&s), "{u} {wr}: {s}");
            }
        }
    }

    #[test]
    fn relaxation_moves_toward_the_steady_slip_with_time_constant_l_over_u() {
        let p = p();
        let (lx, floor) = (p.relaxation_length_x_m, p.min_speed_mps);
        assert!((slip_rate(0.2, 0.0, 10.0, lx, floor) - 10.0 / 0.2 * 0.2).abs() < 1e-12);
        assert!(slip_rate(0.0, 0.2, 10.0, lx, floor) < 0.0);
        // At standstill the floor sets the rate: u_min/l.
        assert!((slip_rate(1.0, 0.0, 0.0, lx, floor) - 1.0 / 0.2).abs() < 1e-12);
        assert!(slip_rate(1.0, 0.0, 0.0, lx, floor).is_finite());
        assert!((slip_rate(1.0, 0.0, 0.5, lx, floor) - 1.0 / 0.2).abs() < 1e-12);
        // One time constant l/u = 0.02 s covers 1 − 1/e of a step.
        let (u, steady) = (10.0, 0.1);
        let dt = 1e-6;
        let mut s = 0.0;
        for _ in 0..20_000 {
            s += dt * slip_rate(steady, s, u, lx, floor);
        }
        assert!((s - steady * (1.0 - (-1.0f64).exp())).abs() < 1e-6, "{s}");
    }
}
