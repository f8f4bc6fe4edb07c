//! One quarter of the double-drum bench: a wheel on a main and an auxiliary drum at placement
//! angle α (eqs. 1–3), the drum group's inertia, and the motor that compensates it (eq. 26).
//!
//! With friction utilisation f = F_x/ΣN at both contacts, eqs. (1)–(2) give
//! ΣN = W/((1 + f²)·cos α) and F_x = f·ΣN, W the static wheel load: the drums press the tyre
//! harder the larger α is, which is how the bench emulates load transfer (and, through eq. 3,
//! μ' = φ_g/((1 + φ_g²)·cos α), a different peak adhesion in the single-wheel test).

use super::params::{BenchParams, G};

/// How the motors act during the stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InertiaMode {
    /// The flywheels alone; the motors run free.
    Mech,
    /// Each motor adds the inertia its quarter's flywheels lack, J_E = J_target − J_mech, for the
    /// quarter's dynamic load: the paper's compensation.
    Em,
    /// The four drums follow one virtual vehicle, driven by the forces measured on them.
    Coupled,
}

impl InertiaMode {
    /// The mode's name (`mech`, `em`, `coupled`), as the log's tags write it.
    pub fn name(self) -> &'static str {
        match self {
            InertiaMode::Mech => "mech",
            InertiaMode::Em => "em",
            InertiaMode::Coupled => "coupled",
        }
    }
}

/// Sum of the two drums' normal forces on the tyre, N.
pub fn normal_sum_n(static_load_n: f64, utilisation: f64, alpha_rad: f64) -> f64 {
    normal_sum_from_cos_n(static_load_n, utilisation, alpha_rad.cos())
}

/// [`normal_sum_n`] from cos α, for a simulation that steps with a fixed angle (the same value).
#[inline]
pub fn normal_sum_from_cos_n(static_load_n: f64, utilisation: f64, cos_alpha: f64) -> f64 {
    static_load_n / ((1.0 + utilisation * utilisation) * cos_alpha)
}

/// Equivalent peak adhesion of eq. (3).
pub fn equivalent_mu(phi_g: f64, alpha_rad: f64) -> f64 {
    phi_g / ((1.0 + phi_g * phi_g) * alpha_rad.cos())
}

/// The placement angle whose locked-wheel normal sum equals the road's dynamic load:
/// cos α = W / ((1 + φ_g²)·F_z) (eq. 19 corrected: without its factor 2, each side its own sign).
/// `None` when no angle can (cos α > 1: the load to emulate is below W/(1 + φ_g²)).
pub fn placement_angle_rad(static_load_n: f64, dynamic_load_n: f64, phi_g: f64) -> Option<f64> {
    let c = static_load_n / ((1.0 + phi_g * phi_g) * dynamic_load_n);
    (c > 0.0 && c <= 1.0).then(|| c.acos())
}

/// The angle for a quarter within the mechanism's range; `clamped` says it was out of range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// The angle set, rad: the one asked for, within [α_min, α_max]; α_min when none could give the load.
    pub alpha_rad: f64,
    /// The angle the load asked for, before clamping (NaN when none could give it).
    pub wanted_rad: f64,
    /// The angle asked for was outside the range, or there was none.
    pub clamped: bool,
}

/// The placement of a quarter whose static load W is to emulate the road's dynamic load F_z (both N)
/// on a surface of peak adhesion φ_g: [`placement_angle_rad`] within the bench's range.
pub fn placement(
    p: &BenchParams,
    static_load_n: f64,
    dynamic_load_n: f64,
    phi_g: f64,
) -> Placement {
    let (lo, hi) = (p.alpha_min_deg.to_radians(), p.alpha_max_deg.to_radians());
    match placement_angle_rad(static_load_n, dynamic_load_n, phi_g) {
        // max/min rather than clamp: clamp panics on lo > hi or a NaN bound, which validation
        // refuses but a caller of this function need not have run.
        Some(a) => Placement {
            alpha_rad: a.max(lo).min(hi),
            wanted_rad: a,
            clamped: a < lo || a > hi,
        },
        None => Placement {
            alpha_rad: lo,
            wanted_rad: f64::NAN,
            clamped: true,
        },
    }
}

/// Drum-shaft angular acceleration: J_mech·ω̇_g = F_x·r_g + z_f·T_motor (F_x < 0 brakes the drum).
pub fn drum_acceleration(
    p: &BenchParams,
    mechanical_inertia_kgm2: f64,
    fx_n: f64,
    motor_torque_nm: f64,
) -> f64 {
    (fx_n * p.drum_radius_m + p.gear_ratio * motor_torque_nm) / mechanical_inertia_kgm2
}

/// The motor torque the compensation asks for, before the torque limit and the lag:
/// T_E = −J_E·ω̇_g/z_f with J_E = J_target − J_mech (eq. 26; the sign makes the drum behave as if
/// it had J_target).
pub fn em_torque_nm(
    p: &BenchParams,
    target_inertia_kgm2: f64,
    mechanical_inertia_kgm2: f64,
    measured_drum_accel_rps2: f64,
) -> f64 {
    -(target_inertia_kgm2 - mechanical_inertia_kgm2) * measured_drum_accel_rps2 / p.gear_ratio
}

/// `coupled`: the torque that makes the drum follow the virtual vehicle — feed-forward of its
/// deceleration and of the measured tyre force, plus a speed loop for what the lag leaves.
pub fn coupled_torque_nm(
    p: &BenchParams,
    mechanical_inertia_kgm2: f64,
    fx_n: f64,
    virtual_accel_mps2: f64,
    speed_error_mps: f64,
) -> f64 {
    let feed_forward = (mechanical_inertia_kgm2 * virtual_accel_mps2 / p.drum_radius_m
        - fx_n * p.drum_radius_m)
        / p.gear_ratio;
    feed_forward + p.coupled_speed_gain_nms * speed_error_mps
}

/// Static load of a quarter as a mass on the drum, for the target inertia of eq. (23), kg.
pub fn load_mass_kg(load_n: f64) -> f64 {
    load_n / G
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::params::VehicleParams;

    #[test]
    fn placement_angles_at_0_61_g_are_60_and_32_degrees() {
        let v = VehicleParams::default();
        let loads = v.dynamic_loads_n(-0.61 * G, 0.0);
        let front = placement_angle_rad(v.static_load_n(0), loads[0], 0.78)
            .unwrap()
            .to_degrees();
        let rear = placement_angle_rad(v.static_load_n(2), loads[2], 0.78)
            .unwrap()
            .to_degrees();
        assert!((front - 60.0).abs() < 0.5, "front {front}");
        assert!((rear - 32.0).abs() < 0.5, "rear {rear}");
    }

    #[test]
    fn locked_wheel_normal_sum_equals_the_dynamic_load() {
        let (w, fz, phi) = (6000.0, 7500.0, 0.78);
        let a = placement_angle_rad(w, fz, phi).unwrap();
        assert!((normal_sum_n(w, phi, a) - fz).abs() < 1e-6);
        // ... and the braking force over the static load is μ' of eq. (3).
        assert!((phi * normal_sum_n(w, phi, a) / w - equivalent_mu(phi, a)).abs() < 1e-12);
    }

    #[test]
    fn out_of_range_angles_are_clamped_and_reported() {
        let p = BenchParams::default();
        let q = placement(&p, 6000.0, 30000.0, 0.78);
        assert!(q.clamped && (q.alpha_rad - p.alpha_max_deg.to_radians()).abs() < 1e-12);
        let q = placement(&p, 6000.0, 3000.0, 0.78);
        assert!(q.clamped && q.wanted_rad.is_nan());
    }

    #[test]
    fn a_crossed_or_nan_range_does_not_panic() {
        // Validation refuses these; the placement itself stays total.
        for (lo, hi) in [(65.0, 5.0), (5.0, f64::NAN), (f64::NAN, 65.0)] {
            let p = BenchParams {
                alpha_min_deg: lo,
                alpha_max_deg: hi,
                ..BenchParams::default()
            };
            assert!(p.validate().is_err());
            let _ = placement(&p, 6000.0, 7500.0, 0.78);
        }
    }

    #[test]
    fn compensation_makes_the_drum_act_with_the_target_inertia() {
        let p = BenchParams::default();
        let (j_mech, j_target, fx) = (30.0, 40.0, -3000.0);
        // At the steady deceleration the target inertia gives, the motor supplies exactly the difference.
        let accel = fx * p.drum_radius_m / j_target;
        let torque = em_torque_nm(&p, j_target, j_mech, accel);
        assert!((drum_acceleration(&p, j_mech, fx, torque) - accel).abs() < 1e-12);
    }
}
