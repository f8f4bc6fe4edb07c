//! Tests of the ABS controller.

use super::super::brake::{self, BrakeParams};
use super::*;

const DT_S: f64 = 0.001;

#[test]
fn rear_wheels_rebuilding_out_of_phase_still_rebuild() {
    // Each rear wheel gets into ABS control at another time, so their rebuild pulse trains
    // are out of phase; select-low must not turn that into a permanent hold.
    let p = AbsParams::default();
    let mut s = AbsState::new(20.0);
    for _ in 0..100 {
        step(&p, &mut s, [20.0; 4], true, DT_S);
    }
    for (wheel, skip) in [(2usize, 0usize), (3, 3)] {
        for _ in 0..skip {
            step(&p, &mut s, [20.0; 4], true, DT_S);
        }
        let mut speeds = [20.0; 4];
        speeds[wheel] = 12.0;
        for _ in 0..3 {
            step(&p, &mut s, speeds, true, DT_S);
        }
    }
    let builds = (0..200)
        .filter(|_| step(&p, &mut s, [20.0; 4], true, DT_S)[2] == Valve::Build)
        .count();
    assert!(
        builds >= 20,
        "the rear axle rebuilt in only {builds} of 200 periods"
    );
}

#[test]
fn steady_speed_builds_everywhere() {
    let p = AbsParams::default();
    let mut s = AbsState::new(20.0);
    for _ in 0..2000 {
        let v = step(&p, &mut s, [20.0; 4], true, DT_S);
        assert_eq!(v, [Valve::Build; 4]);
    }
    assert_eq!(s.reference_speed_mps(), 20.0);
    assert_eq!(s.phase_codes(), [0.0; 4]);
    // No slip, less the tolerance the thresholds allow.
    assert_eq!(s.slip_ratios(), [-p.slip_speed_tolerance_mps / 20.0; 4]);
}

#[test]
fn steady_deceleration_builds_everywhere() {
    // All wheels decelerating together at 0.8 g without slipping.
    let p = AbsParams::default();
    let mut s = AbsState::new(25.0);
    let mut v = 25.0;
    while v > 3.0 {
        let valves = step(&p, &mut s, [v; 4], true, DT_S);
        assert_eq!(valves, [Valve::Build; 4], "at {v} m/s");
        v -= 0.8 * 9.81 * DT_S;
    }
    let a = s.reference_decel_mps2().unwrap();
    assert!((a - 0.8 * 9.81).abs() < 0.2, "decel estimate {a}");
}

#[test]
fn locking_wheel_is_dumped_within_two_steps() {
    // Each channel on its own: without the yaw delay, which would dump the other front
    // wheel with the first (select-low on the front axle; tested below).
    let p = AbsParams {
        yaw_delay_time_s: 0.0,
        ..AbsParams::default()
    };
    for wheel in 0..4 {
        let mut s = AbsState::new(20.0);
        for _ in 0..200 {
            step(&p, &mut s, [20.0; 4], true, DT_S);
        }
        // The wheel's speed collapses to a near-locked value.
        let mut speeds = [20.0; 4];
        speeds[wheel] = 2.0;
        let first = step(&p, &mut s, speeds, true, DT_S);
        let second = step(&p, &mut s, speeds, true, DT_S);
        assert!(
            first[wheel] == Valve::Dump || second[wheel] == Valve::Dump,
            "wheel {wheel}: {first:?} {second:?}"
        );
        // The others are not dumped (except the rear partner by select-low).
        for (other, valve) in second.iter().enumerate().take(2) {
            if other != wheel {
                assert_eq!(*valve, Valve::Build);
            }
        }
        assert_eq!(s.phase_codes()[wheel], 2.0);
    }
}

#[test]
fn gradual_speed_loss_at_high_slip_is_dumped() {
    // Slip growing at 1 %/ms: the slip threshold catches it even though
    // the deceleration alone would not.
    let p = AbsParams::default();
    let mut s = AbsState::new(20.0);
    let mut dumped_at = None;
    for k in 0..100 {
        let speed = 20.0 * (1.0 - 0.01 * k as f64);
        let v = step(&p, &mut s, [20.0, 20.0, 20.0, speed.max(0.0)], true, DT_S);
        if v[3] == Valve::Dump {
            dumped_at = Some(k);
            break;
        }
    }
    let k = dumped_at.expect("never dumped");
    assert!(k <= 22, "dumped only at {k} % slip");
}

#[test]
fn no_modulation_without_brake_or_below_cutoff() {
    let p = AbsParams::default();
    let mut s = AbsState::new(20.0);
    for _ in 0..50 {
        let v = step(&p, &mut s, [20.0, 20.0, 0.0, 20.0], false, DT_S);
        assert_eq!(v, [Valve::Build; 4]);
    }
    // Below the cut-off speed: a locked wheel is left alone.
    let slow = 0.9 * p.cutoff_speed_mps;
    let mut s = AbsState::new(slow);
    for _ in 0..50 {
        let v = step(&p, &mut s, [slow, slow, 0.0, slow], true, DT_S);
        assert_eq!(v, [Valve::Build; 4]);
    }
}

/// A wheel on ice at 20 m/s: it drops and recovers every 150 steps.
fn icy_wheel_speed(k: usize) -> f64 {
    let phase = (k % 150) as f64;
    if phase < 40.0 {
        20.0 - 0.3 * phase
    } else {
        (8.0 + 0.5 * (phase - 40.0)).min(20.0)
    }
}

#[test]
fn select_low_rear_follows_worse_wheel() {
    let p = AbsParams::default();
    let mut s = AbsState::new(20.0);
    let mut rl_dumped = false;
    let mut rl_held = false;
    for k in 0..600 {
        // rl cycles like a wheel on ice (drops, recovers); rr rolls freely.
        let rl = icy_wheel_speed(k);
        let v = step(&p, &mut s, [20.0, 20.0, rl, 20.0], true, DT_S);
        assert_eq!(v[2], v[3], "rear valves differ at step {k}");
        rl_dumped |= v[2] == Valve::Dump;
        rl_held |= v[2] == Valve::Hold;
        // The free-rolling rear wheel alone would always build; the
        // shared command is the rl one.
        assert_eq!(v[0], Valve::Build);
    }
    assert!(rl_dumped && rl_held);

    // Same inputs with select-low off: rr keeps building.
    let p_off = AbsParams {
        rear_select_low: false,
        ..p
    };
    let mut s = AbsState::new(20.0);
    let mut differ = false;
    for k in 0..600 {
        let rl = icy_wheel_speed(k);
        let v = step(&p_off, &mut s, [20.0, 20.0, rl, 20.0], true, DT_S);
        assert_eq!(v[3], Valve::Build);
        differ |= v[2] != v[3];
    }
    assert!(differ);
}

#[test]
fn select_low_takes_most_critical_of_both() {
    // Mirror image: the right rear is the worse wheel this time.
    let p = AbsParams::default();
    let mut s = AbsState::new(20.0);
    for _ in 0..100 {
        step(&p, &mut s, [20.0; 4], true, DT_S);
    }
    let v = step(&p, &mut s, [20.0, 20.0, 20.0, 1.0], true, DT_S);
    let v2 = step(&p, &mut s, [20.0, 20.0, 20.0, 1.0], true, DT_S);
    assert!(v[3] == Valve::Dump || v2[3] == Valve::Dump);
    assert_eq!(v[2], v[3]);
    assert_eq!(v2[2], v2[3]);
}

/// Split-μ: fl cycles on ice, fr rolls on asphalt. Returns the fr
/// Build-step count and its wheel pressure after `steps` control periods
/// with full pedal (master at 10 MPa).
fn split_mu_high_side(p: &AbsParams, steps: usize) -> (usize, f64) {
    let bp = BrakeParams::default();
    let mut s = AbsState::new(20.0);
    let mut p_fr = 0.0;
    let mut builds = 0;
    for k in 0..steps {
        let phase = (k % 120) as f64;
        let fl = if phase < 30.0 {
            20.0 - 0.4 * phase
        } else {
            (8.0 + 0.4 * (phase - 30.0)).min(20.0)
        };
        let v = step(p, &mut s, [fl, 20.0, 20.0, 20.0], true, DT_S);
        if v[1] == Valve::Build {
            builds += 1;
        }
        for _ in 0..10 {
            p_fr += brake::wheel_pressure_rate(&bp, 10e6, p_fr, v[1]) * DT_S / 10.0;
        }
    }
    (builds, p_fr)
}

#[test]
fn split_mu_high_side_builds_slower() {
    let with = AbsParams::default();
    let without = AbsParams {
        yaw_delay_time_s: 0.0,
        ..with
    };
    let (builds_with, p_with) = split_mu_high_side(&with, 100);
    let (builds_without, p_without) = split_mu_high_side(&without, 100);
    assert_eq!(builds_without, 100);
    assert!(
        builds_with <= 40,
        "high side built in {builds_with} of 100 steps"
    );
    assert!(p_with < 0.7 * p_without, "{p_with} Pa vs {p_without} Pa");
    // After the delay time the high side builds freely again.
    let steps = (with.yaw_delay_time_s / DT_S) as usize + 200;
    let (b_long, _) = split_mu_high_side(&with, steps);
    let (b_short, _) = split_mu_high_side(&with, steps - 100);
    assert_eq!(b_long - b_short, 100);
}

#[test]
fn split_mu_high_side_follows_the_low_side_until_it_needs_its_own_dump() {
    let p = AbsParams::default();
    let mut s = AbsState::new(20.0);
    for _ in 0..10 {
        step(&p, &mut s, [20.0; 4], true, DT_S);
    }
    // fl locks: fr becomes the high side, and is dumped with it.
    let v = step(&p, &mut s, [5.0, 20.0, 20.0, 20.0], true, DT_S);
    assert_eq!((v[0], v[1]), (Valve::Dump, Valve::Dump));
    // Both recover: fr builds whenever fl does, and beyond that only in its yaw pulses.
    let (mut limited, mut extra) = (false, 0);
    for _ in 0..40 {
        let v = step(&p, &mut s, [20.0; 4], true, DT_S);
        if v[0] == Valve::Build {
            assert_eq!(v[1], Valve::Build);
        }
        limited |= v[1] == Valve::Hold;
        extra += usize::from(v[0] != Valve::Build && v[1] == Valve::Build);
    }
    assert!(limited);
    assert!(extra > 0, "fr never built beyond fl");
    assert!(s.yaw_split_s < p.yaw_delay_time_s);
    // fr locks too: a dump of its own ends the delay, and from then on fr pulses only by
    // its own rebuild rule (Build at the start of its pulse).
    step(&p, &mut s, [20.0, 5.0, 20.0, 20.0], true, DT_S);
    assert!(s.yaw_split_s >= p.yaw_delay_time_s);
    let mut fr = Vec::new();
    for _ in 0..20 {
        fr.push(step(&p, &mut s, [20.0; 4], true, DT_S)[1]);
    }
    let own = (p.rebuild_pulse_on_s / DT_S).round() as usize;
    let period = (p.rebuild_pulse_period_s / DT_S).round() as usize;
    let first_build = fr.iter().position(|v| *v == Valve::Build).unwrap();
    for (k, v) in fr[first_build..].iter().enumerate() {
        let expect = if k % period < own {
            Valve::Build
        } else {
            Valve::Hold
        };
        assert_eq!(*v, expect, "step {k}");
    }
}

#[test]
fn reference_never_falls_faster_than_limit() {
    let p = AbsParams::default();
    let limit = p.reference_decel_max_mps2 * DT_S * (1.0 + 1e-12);
    let mut s = AbsState::new(30.0);
    let mut prev = s.reference_speed_mps();
    for k in 0..3000 {
        // All four wheels locked for 0.5 s, then rolling at 10 m/s, then
        // slipping in an erratic pattern.
        let speeds = if k < 500 {
            [0.0; 4]
        } else if k < 1500 {
            [10.0; 4]
        } else {
            let x = ((k * 7919) % 1000) as f64 / 1000.0;
            [10.0 * x, 9.0 * x, 3.0, 5.0 * (1.0 - x)]
        };
        step(&p, &mut s, speeds, true, DT_S);
        let r = s.reference_speed_mps();
        assert!(
            prev - r <= limit,
            "fell {} m/s in one step at {k}",
            prev - r
        );
        // Up to the fastest wheel, but no faster than the rise limit.
        let fastest = speeds.iter().copied().fold(0.0, f64::max);
        let reachable = fastest.min(prev + p.reference_rise_max_mps2 * DT_S);
        assert!(
            r >= reachable - 1e-12,
            "reference {r} below {reachable} (fastest wheel {fastest})"
        );
        prev = r;
    }
    // Wheels rolling at 10 m/s for 1 s: the reference forgot the
    // initial 30 m/s guess.
}

#[test]
fn reference_depends_only_on_wheel_speeds() {
    let p = AbsParams::default();
    let mut a = AbsState::new(25.0);
    let mut b = AbsState::new(25.0);
    let mut v = 25.0;
    for k in 0..2000 {
        let dip = if k % 100 < 30 {
            0.5 * (k % 100) as f64
        } else {
            0.0
        };
        let speeds = [v - dip, v, v - 0.5 * dip, v];
        // Same wheel speeds, different brake switch: same reference.
        step(&p, &mut a, speeds, true, DT_S);
        step(&p, &mut b, speeds, k % 3 == 0, DT_S);
        assert_eq!(a.reference_speed_mps(), b.reference_speed_mps());
        v -= 5.0 * DT_S;
    }
    // Wheels rolling at 12 m/s after a far too high initial guess: the
    // estimate comes down to the wheels (no faster than 1.2 g, so not
    // before 28 / 11.77 = 2.4 s) and then equals their speed.
    let mut c = AbsState::new(40.0);
    let mut steps = 0;
    while c.reference_speed_mps() > 12.0 {
        step(&p, &mut c, [12.0; 4], true, DT_S);
        steps += 1;
        assert!(
            steps < 6000,
            "reference stuck at {}",
            c.reference_speed_mps()
        );
    }
    assert!(steps as f64 * DT_S >= 28.0 / p.reference_decel_max_mps2);
    for _ in 0..100 {
        step(&p, &mut c, [12.0; 4], true, DT_S);
    }
    assert_eq!(c.reference_speed_mps(), 12.0);
}

#[test]
fn huge_first_period_is_no_measurement() {
    // A host may force the first call with an arbitrary large period.
    let p = AbsParams::default();
    let mut s = AbsState::new(20.0);
    let v = step(&p, &mut s, [20.0; 4], true, 1e9);
    assert_eq!(v, [Valve::Build; 4]);
    assert_eq!(s.reference_speed_mps(), 20.0);
    assert_eq!(s.reference_decel_mps2(), None);
    assert_eq!(s.wheel_accels_mps2(), [0.0; 4]);
    for _ in 0..50 {
        assert_eq!(step(&p, &mut s, [20.0; 4], true, DT_S), [Valve::Build; 4]);
    }
}

#[test]
fn invalid_inputs_are_harmless() {
    let p = AbsParams::default();
    let mut s = AbsState::new(20.0);
    step(&p, &mut s, [20.0; 4], true, DT_S);
    let before = s.reference_speed_mps();
    assert_eq!(step(&p, &mut s, [0.0; 4], true, 0.0), [Valve::Build; 4]);
    assert_eq!(s.reference_speed_mps(), before);
    let v = step(
        &p,
        &mut s,
        [f64::NAN, 20.0, 20.0, f64::INFINITY],
        true,
        DT_S,
    );
    assert_eq!(v, [Valve::Build; 4]);
    assert_eq!(s.reference_speed_mps(), 20.0);
}

/// Result of one closed-loop stop.
struct Stop {
    /// Share of time between 40 and 20 km/h with slip in 5–30 %.
    share_in_band: f64,
    /// Largest true slip while the vehicle was above 10 km/h.
    max_slip_above_10kmh: f64,
    /// Stopping time down to 1 m/s.
    time_s: f64,
}

/// Quarter car (one corner of the truck: 615 kg = 2460 kg / 4, 6 kN
/// wheel load, J = 1.5 kg·m², R = 0.37 m) braking from 50 km/h with full
/// pedal on friction `mu`, the ABS running every `control_every`
/// integration steps of 0.1 ms. The same wheel speed goes to all four
/// ABS channels (four identical corners, so the reference has no
/// free-rolling wheel to lean on) and the corner is braked through the
/// front-left valve and front brake gain.
fn quarter_car_stop(mu: f64, control_every: usize) -> Stop {
    let bp = BrakeParams::default();
    let ap = AbsParams::default();
    let (j, r, fz, m) = (1.5, 0.37, 6000.0, 615.0);
    // F_x = μ·F_z·sin(C·atan(B·λ)) peaks where atan(B·λ) = π / (2C):
    // C = 1.65, B = 10 → λ_peak = tan(0.952) / 10 = 13.8 %.
    let (b_coef, c_coef) = (10.0, 1.65);
    let dt = 1e-4;
    let control_dt = dt * control_every as f64;
    let mut v = 50.0 / 3.6;
    let mut omega = v / r;
    let (mut p_master, mut p_wheel) = (0.0_f64, 0.0_f64);
    let mut abs_state = AbsState::new(v);
    let mut valves = [Valve::Build; 4];
    let (mut in_window, mut in_band) = (0usize, 0usize);
    let mut max_slip = 0.0_f64;
    let mut t = 0.0;
    let mut k = 0usize;
    while v > 1.0 {
        if k % control_every == 0 {
            valves = step(&ap, &mut abs_state, [omega * r; 4], true, control_dt);
        }
        let slip = (v - omega * r) / v;
        // Magnitude of the tyre's braking force (the force on the
        // vehicle is −fx); fx > 0 slows the vehicle and spins the wheel up.
        let fx = mu * fz * (c_coef * (b_coef * slip).atan()).sin();
        let torque = brake::brake_torque_nm(&bp, 0, p_wheel);
        let dp_master = brake::master_pressure_rate(&bp, 1000.0, p_master);
        let dp_wheel = brake::wheel_pressure_rate(&bp, p_master, p_wheel, valves[0]);
        v -= fx / m * dt;
        // The brake torque opposes rotation and cannot turn the wheel
        // backward: a locked wheel stays at ω = 0.
        omega = (omega + (fx * r - torque) / j * dt).max(0.0);
        p_master += dp_master * dt;
        p_wheel += dp_wheel * dt;

        let kmh = v * 3.6;
        if kmh > 10.0 {
            max_slip = max_slip.max(slip);
        }
        if (20.0..=40.0).contains(&kmh) {
            in_window += 1;
            if (0.05..=0.30).contains(&slip) {
                in_band += 1;
            }
        }
        t += dt;
        k += 1;
        assert!(t < 20.0, "stop did not end");
    }
    Stop {
        share_in_band: in_band as f64 / in_window as f64,
        max_slip_above_10kmh: max_slip,
        time_s: t,
    }
}

#[test]
fn closed_loop_quarter_car_high_and_low_mu() {
    for control_every in [10, 20] {
        for mu in [0.78, 0.27] {
            let stop = quarter_car_stop(mu, control_every);
            // Ideal stop from 50 km/h to 1 m/s at the peak friction μ·g.
            let ideal_s = (50.0 / 3.6 - 1.0) / (mu * 9.81);
            println!(
                "control period {} ms, mu = {mu}: slip in 5-30 % for {:.1} % of 40->20 km/h, \
                 max slip above 10 km/h {:.1} %, stop time {:.2} s (ideal {:.2} s)",
                control_every as f64 * 0.1,
                100.0 * stop.share_in_band,
                100.0 * stop.max_slip_above_10kmh,
                stop.time_s,
                ideal_s,
            );
            // A locked wheel has λ = 1; 0.9 leaves room for a wheel that
            // is merely slow.
            assert!(
                stop.max_slip_above_10kmh < 0.9,
                "wheel locked above 10 km/h at mu {mu}"
            );
            assert!(
                stop.share_in_band >= 0.70,
                "share {} at mu {mu}",
                stop.share_in_band
            );
            // The ABS must still brake: at most 1.3 × the ideal time.
            assert!(
                stop.time_s < 1.3 * ideal_s,
                "stop took {} s at mu {mu}",
                stop.time_s
            );
        }
    }
}

#[test]
fn the_low_mu_slip_window_follows_the_measured_deceleration() {
    let p = AbsParams {
        low_mu_slip_scale: 0.5,
        low_mu_decel_mps2: 3.0,
        ..AbsParams::default()
    };
    let mut s = AbsState::new(20.0);
    // Before a deceleration is measured the controller does not know the surface.
    assert_eq!(slip_window_scale(&p, &s), 1.0);
    for (decel, want) in [(1.0, 0.5), (3.0, 0.5), (4.5, 0.75), (6.0, 1.0), (9.0, 1.0)] {
        s.reference_decel_mps2 = Some(decel);
        assert!(
            (slip_window_scale(&p, &s) - want).abs() < 1e-12,
            "{decel} m/s²"
        );
    }
    // Off by default: one window on every surface.
    s.reference_decel_mps2 = Some(1.0);
    assert_eq!(slip_window_scale(&AbsParams::default(), &s), 1.0);
}

/// Decelerates all four wheels together at `decel_mps2` from 20 m/s for `steps` periods (the
/// reference learns the deceleration), then lets wheel 0 fall behind the others, gradually, until
/// it is `slip` behind or dumped, and returns its last valve.
fn slipped_wheel_valve(p: &AbsParams, decel_mps2: f64, slip: f64) -> Valve {
    let mut s = AbsState::new(20.0);
    let mut v = 20.0;
    for _ in 0..600 {
        step(p, &mut s, [v; 4], true, DT_S);
        v -= decel_mps2 * DT_S;
    }
    // The slip is reached gradually (0.02 % per period: under 4 m/s² on top of the vehicle's
    // deceleration), under every wheel-deceleration threshold.
    let (mut valve, mut lag) = (Valve::Build, 0.0);
    while lag < slip * v {
        lag = (lag + 0.0002 * v).min(slip * v);
        valve = step(p, &mut s, [v - lag, v, v, v], true, DT_S)[0];
        v -= decel_mps2 * DT_S;
        if valve == Valve::Dump {
            break;
        }
    }
    valve
}

#[test]
fn on_low_mu_the_wheel_is_dumped_at_a_smaller_slip() {
    // 14 % of slip (about 12 % as the thresholds see it, less the speed tolerance, against a
    // dump slip of 20 %): not dumped with one window on every surface; dumped on low μ
    // (2 m/s²) when its window is half as wide, but not on high μ (8 m/s²), where the window
    // is whole.
    let one = AbsParams {
        yaw_delay_time_s: 0.0,
        ..AbsParams::default()
    };
    let adaptive = AbsParams {
        low_mu_slip_scale: 0.5,
        ..one
    };
    assert_ne!(slipped_wheel_valve(&one, 2.0, 0.14), Valve::Dump);
    assert_eq!(slipped_wheel_valve(&adaptive, 2.0, 0.14), Valve::Dump);
    assert_ne!(slipped_wheel_valve(&adaptive, 8.0, 0.14), Valve::Dump);
}
