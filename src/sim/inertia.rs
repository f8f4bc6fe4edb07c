//! Inertia of one bench quarter, eqs. (20)–(28): the mechanical inertia with the flywheels the
//! clutches select, the target inertia of the dynamic load, and the motor's electric share.

use super::params::BenchParams;

/// The mechanical setup of one quarter, chosen before the stop.
#[derive(Debug, Clone, PartialEq)]
pub struct QuarterInertia {
    /// Flywheels engaged (indices into `BenchParams::flywheels_kgm2`).
    pub flywheels: Vec<usize>,
    /// J_mech = J_g + J_0 + z_f²·(J_e + Σ J_f), on the drum shaft, kg·m².
    pub mechanical_kgm2: f64,
}

/// J_mech for a set of engaged flywheels: indices into `p.flywheels_kgm2`, as
/// [`select_flywheels`] gives them.
///
/// # Panics
/// If an index is not that of a flywheel.
pub fn mechanical_inertia(p: &BenchParams, flywheels: &[usize]) -> f64 {
    let z2 = p.gear_ratio * p.gear_ratio;
    let flywheel_sum: f64 = flywheels.iter().map(|&i| p.flywheels_kgm2[i]).sum();
    p.drum_group_inertia_kgm2 + p.base_inertia_kgm2 + z2 * (p.motor_inertia_kgm2 + flywheel_sum)
}

/// Target inertia on the drum shaft of a wheel load, eq. (25): J = (1 + δ)·m_Z·r_g², with δ only
/// when asked for (the wheels really rotate on the bench).
pub fn target_inertia(p: &BenchParams, load_n: f64) -> f64 {
    let delta = if p.include_rotating_mass_factor {
        p.rotating_mass_factor
    } else {
        0.0
    };
    (1.0 + delta) * load_n / super::params::G * p.drum_radius_m * p.drum_radius_m
}

/// The clutches' choice: the flywheel subset whose J_mech comes closest to `target_kgm2` from
/// below (the motor adds the rest, and it can add more easily than it can take away).
pub fn select_flywheels(p: &BenchParams, target_kgm2: f64) -> QuarterInertia {
    // Validation refuses more than this many; any beyond it are never engaged.
    let n = p.flywheels_kgm2.len().min(BenchParams::MAX_FLYWHEELS);
    let mut best = QuarterInertia {
        flywheels: Vec::new(),
        mechanical_kgm2: mechanical_inertia(p, &[]),
    };
    for mask in 0u32..(1 << n) {
        let set: Vec<usize> = (0..n).filter(|i| mask & (1 << i) != 0).collect();
        let j = mechanical_inertia(p, &set);
        if j <= target_kgm2 && j > best.mechanical_kgm2 {
            best = QuarterInertia {
                flywheels: set,
                mechanical_kgm2: j,
            };
        }
    }
    best
}

/// Eq. (28): the motor's largest electric inertia J_E,max must cover half the smallest flywheel
/// step (on the drum shaft, z_f²·J_f,δmin/2), or the stepless range has holes. J_E,max is what the
/// torque limit gives at `max_decel_mps2`: J_E,max = z_f·T_max / (a_max / r_g).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eq28Check {
    /// J_E,max = z_f·T_max / (a_max / r_g), on the drum shaft, kg·m².
    pub electric_inertia_max_kgm2: f64,
    /// z_f²·J_f,δmin/2, on the drum shaft, kg·m² (0 without flywheels).
    pub half_smallest_step_kgm2: f64,
    /// J_E,max covers the half step: eq. (28) holds.
    pub satisfied: bool,
}

/// Eq. (28) for the bench `p` at its largest deceleration `max_decel_mps2` (a magnitude, m/s²).
pub fn check_eq28(p: &BenchParams, max_decel_mps2: f64) -> Eq28Check {
    let drum_decel_rps2 = max_decel_mps2 / p.drum_radius_m;
    let electric_inertia_max_kgm2 = p.gear_ratio * p.motor_torque_max_nm / drum_decel_rps2;
    // Without flywheels there are no steps, and so no holes.
    let smallest_step = p
        .flywheels_kgm2
        .iter()
        .copied()
        .reduce(f64::min)
        .unwrap_or(0.0);
    let half_smallest_step_kgm2 = 0.5 * p.gear_ratio * p.gear_ratio * smallest_step;
    Eq28Check {
        electric_inertia_max_kgm2,
        half_smallest_step_kgm2,
        satisfied: electric_inertia_max_kgm2 >= half_smallest_step_kgm2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flywheel_choice_lands_within_one_step_below_the_target() {
        let p = BenchParams::default();
        let target = 40.0;
        let q = select_flywheels(&p, target);
        let step = p.gear_ratio * p.gear_ratio * 0.25;
        assert!(
            q.mechanical_kgm2 <= target && target - q.mechanical_kgm2 < step + 1e-9,
            "{q:?}"
        );
    }

    #[test]
    fn without_flywheels_the_motor_covers_everything() {
        let p = BenchParams {
            flywheels_kgm2: Vec::new(),
            ..BenchParams::default()
        };
        let q = select_flywheels(&p, 40.0);
        assert!(q.flywheels.is_empty() && q.mechanical_kgm2 == mechanical_inertia(&p, &[]));
        // No steps, so no holes for eq. (28) to fill.
        let eq28 = check_eq28(&p, 0.8 * super::super::params::G);
        assert!(
            eq28.satisfied && eq28.half_smallest_step_kgm2 == 0.0,
            "{eq28:?}"
        );
    }

    #[test]
    fn target_inertia_is_the_translational_mass_on_the_drum() {
        let p = BenchParams::default();
        let j = target_inertia(&p, 6000.0);
        assert!((j - 6000.0 / super::super::params::G * 0.245 * 0.245).abs() < 1e-9);
    }
}
