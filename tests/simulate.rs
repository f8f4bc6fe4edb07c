//! The simulator: the paper's phenomena on simulated runs, determinism, and the CLI's contract.

mod common;

use brakeval::metrics_config::MetricsConfig;
use brakeval::run::{Run, Signal, Wheel};
use brakeval::sim::{simulate, InertiaMode, Rig, Scenario, SimParams, Surface};
use common::*;

fn run(rig: Rig, surface: Surface) -> Run {
    let sc = Scenario {
        rig,
        surface,
        ..Scenario::default()
    };
    simulate(&SimParams::default(), &sc).expect("simulates").run
}

/// Indices of the samples from onset until the reference speed falls below `below_kmh`.
fn braking_samples(run: &Run, below_kmh: f64) -> std::ops::Range<usize> {
    let v = run.get(Signal::VehicleSpeed).unwrap();
    let t0 = run.trigger_events_s[0];
    let start = run.time_s.partition_point(|&t| t < t0);
    let end = (start..run.len())
        .find(|&i| v[i] * 3.6 < below_kmh)
        .unwrap_or(run.len());
    start..end
}

fn front_rear_gap_kmh(run: &Run) -> f64 {
    let d = |w| run.get(Signal::DrumSpeed(w)).unwrap();
    let (fl, fr, rl, rr) = (d(Wheel::Fl), d(Wheel::Fr), d(Wheel::Rl), d(Wheel::Rr));
    braking_samples(run, 5.0)
        .map(|i| ((fl[i] + fr[i]) / 2.0 - (rl[i] + rr[i]) / 2.0).abs() * 3.6)
        .fold(0.0, f64::max)
}

#[test]
fn mech_drums_drift_apart_em_drums_stay_together() {
    let mech = front_rear_gap_kmh(&run(Rig::Bench(InertiaMode::Mech), Surface::High));
    let em = front_rear_gap_kmh(&run(Rig::Bench(InertiaMode::Em), Surface::High));
    eprintln!(
        "largest front-rear drum speed gap during the stop: mech {mech:.2} km/h, em {em:.2} km/h"
    );
    assert!(mech > 2.0, "mech gap {mech}");
    assert!(em < 0.5 * mech, "em gap {em} vs mech {mech}");
}

#[test]
fn coupled_drums_follow_the_road_vehicle() {
    // As on the real bench, the placement angles are set for the deceleration the road stop had.
    let road = run(Rig::Road, Surface::High);
    let road_stop = &brakeval::metrics::compute(&road, &MetricsConfig::default()).unwrap()[0];
    let set_decel_g = road_stop.mean_decel_mps2.unwrap() / 9.80665;
    let sc = Scenario {
        rig: Rig::Bench(InertiaMode::Coupled),
        set_decel_g: Some(set_decel_g),
        ..Scenario::default()
    };
    let coupled = simulate(&SimParams::default(), &sc).unwrap().run;
    let (tr, vr) = (&road.time_s, road.get(Signal::VehicleSpeed).unwrap());
    let vc = coupled.get(Signal::VehicleSpeed).unwrap();
    let differences: Vec<f64> = braking_samples(&coupled, 5.0)
        .map(|i| (vc[i] - brakeval::signal::interp(tr, vr, coupled.time_s[i])).abs() * 3.6)
        .collect();
    let worst = differences.iter().copied().fold(0.0, f64::max);
    let mean = differences.iter().sum::<f64>() / differences.len() as f64;
    eprintln!("coupled bench vs road vehicle speed: mean {mean:.3} km/h, worst {worst:.3} km/h");
    // The ABS cycles on both rigs, each on its own tyre loads (the placement angle gives the
    // road's normal load only at the locked-wheel utilisation), so the cycles drift out of
    // phase and the speeds part by up to a cycle's worth of deceleration; on average they stay
    // together.
    assert!(
        mean < 1.0,
        "coupled differs from the road by {mean} km/h on average"
    );
    assert!(worst < 2.0, "coupled differs from the road by {worst} km/h");
}

#[test]
fn abs_holds_slip_in_band_and_no_wheel_locks_on_high_mu() {
    let r = run(Rig::Road, Surface::High);
    let v = r.get(Signal::VehicleSpeed).unwrap();
    let samples = braking_samples(&r, 10.0);
    for w in Wheel::ALL {
        let ws = r.get(Signal::WheelSpeed(w)).unwrap();
        let slips: Vec<f64> = samples
            .clone()
            .map(|i| (v[i] - ws[i]) / v[i] * 100.0)
            .collect();
        assert!(slips.iter().all(|s| *s < 95.0), "{w} locks above 10 km/h");
        let late = &slips[slips.len() / 5..]; // after the first pressure build
        let inside =
            late.iter().filter(|s| (5.0..=30.0).contains(*s)).count() as f64 / late.len() as f64;
        eprintln!("{w}: {:.0} % of the time at 5–30 % slip", inside * 100.0);
        assert!(
            inside > 0.6,
            "{w}: only {:.0} % inside 5–30 %",
            inside * 100.0
        );
    }
}

/// ABS cycles of one wheel over a stop: (cycles per second, mean slip %, slip standard
/// deviation %, share of the time locked), from brake onset until the reference speed falls
/// below 10 km/h (the controller lets go at 6 km/h). A cycle is a dump after at least one build
/// since the dump before, as the valve phases logged in `abs_phase_WHEEL` (0 build, 1 hold,
/// 2 dump) show it; slip is measured against the true speed (vehicle or drum), which the
/// controller never sees.
fn abs_cycles(run: &Run, w: Wheel) -> (f64, f64, f64, f64) {
    let samples = braking_samples(run, 10.0);
    let phase = &run.extra[&format!("abs_phase_{w}")];
    let v = run
        .get(if run.get(Signal::DrumSpeed(w)).is_some() {
            Signal::DrumSpeed(w)
        } else {
            Signal::VehicleSpeed
        })
        .unwrap();
    let ws = run.get(Signal::WheelSpeed(w)).unwrap();
    let (mut cycles, mut built) = (0usize, true);
    for i in samples.clone().skip(1) {
        if phase[i] == 2.0 && phase[i - 1] != 2.0 {
            cycles += usize::from(built);
            built = false;
        } else if phase[i] == 0.0 {
            built = true;
        }
    }
    let duration_s = run.time_s[samples.end - 1] - run.time_s[samples.start];
    let slips: Vec<f64> = samples.map(|i| (v[i] - ws[i]) / v[i] * 100.0).collect();
    let n = slips.len() as f64;
    let mean = slips.iter().sum::<f64>() / n;
    let sd = (slips.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n).sqrt();
    let locked = slips.iter().filter(|s| **s > 50.0).count() as f64 / n;
    (cycles as f64 / duration_s, mean, sd, locked)
}

#[test]
fn abs_cycles_on_every_wheel_of_both_rigs_at_a_few_hertz() {
    // A production ABS cycles build–hold–dump at a few hertz, the slip swinging through the
    // friction peak (10–20 %) and back; a wheel held at one slip with no cycle, or locked, is not
    // what a brake engineer sees in a real trace.
    let mut failures = Vec::new();
    for rig in [Rig::Road, Rig::Bench(InertiaMode::Em)] {
        for surface in [Surface::High, Surface::Low, Surface::Split] {
            let r = run(rig, surface);
            for w in Wheel::ALL {
                // On split μ the high side's build is limited (yaw-moment delay) and select-low
                // sets the rear: only the low side's wheels are bound to cycle.
                let bound_to_cycle =
                    surface != Surface::Split || matches!(w, Wheel::Fr | Wheel::Rr);
                let (hz, mean, sd, locked) = abs_cycles(&r, w);
                eprintln!("{rig:?} {surface:?} {w}: {hz:.1} cycles/s, slip {mean:.1} ± {sd:.1} %, locked {:.1} %", locked * 100.0);
                if bound_to_cycle && !(2.0..=15.0).contains(&hz) {
                    failures.push(format!(
                        "{rig:?} {surface:?} {w}: {hz:.1} cycles/s, outside 2–15"
                    ));
                }
                if bound_to_cycle && !(5.0..=20.0).contains(&mean) {
                    failures.push(format!(
                        "{rig:?} {surface:?} {w}: mean slip {mean:.1} %, outside 5–20 %"
                    ));
                }
                if bound_to_cycle && sd < 2.0 {
                    failures.push(format!(
                        "{rig:?} {surface:?} {w}: slip sd {sd:.1} %: held, not cycling"
                    ));
                }
                if locked > 0.02 {
                    failures.push(format!(
                        "{rig:?} {surface:?} {w}: locked {:.1} % of the time",
                        locked * 100.0
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn k_is_the_peak_the_tyre_allows_over_40_to_20_kmh_so_adhesion_utilisation_stays_at_most_1() {
    let p = SimParams::default();
    // k by brute force, independent of the simulator's peak search: the largest −F_x/F_z of the
    // tyre over a slip grid at speeds through the window, plus the resistance at 40 km/h over
    // the weight (ECE R13 Annex 13 measures k on the moving vehicle).
    let brute_k = |phi: f64| {
        let fz = 5000.0;
        let mut best = 0.0f64;
        for kmh in (20..=40).map(f64::from) {
            for i in 1..=4000 {
                let slip = f64::from(i) * 2.5e-4;
                best = best.max(
                    -brakeval::sim::tire::forces(&p.tire, slip, 0.0, kmh / 3.6, fz, phi).fx_n / fz,
                );
            }
        }
        best + p.vehicle.resistance_n(40.0 / 3.6) / (p.vehicle.mass_kg * 9.80665)
    };
    let mut failures = Vec::new();
    for rig in [
        Rig::Road,
        Rig::Bench(InertiaMode::Mech),
        Rig::Bench(InertiaMode::Em),
        Rig::Bench(InertiaMode::Coupled),
    ] {
        for surface in [Surface::High, Surface::Low] {
            let sc = Scenario {
                rig,
                surface,
                ..Scenario::default()
            };
            let r = simulate(&p, &sc).unwrap().run;
            let k = r.meta.mu.unwrap().0[0];
            let expected = brute_k(surface.mu(&p.surface)[0]);
            assert!(
                (k - expected).abs() < 1e-4 * expected,
                "{rig:?} {surface:?}: k {k}, brute force {expected}"
            );
            let stop = &brakeval::metrics::compute(&r, &MetricsConfig::default()).unwrap()[0];
            let epsilon = stop.adhesion_utilization.unwrap();
            eprintln!(
                "{rig:?} {surface:?}: k {k:.4}, z_AL {:.4}, ε {epsilon:.4}",
                stop.z_al.unwrap()
            );
            if epsilon > 1.0 {
                failures.push(format!("{rig:?} {surface:?}: ε = {epsilon}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn split_mu_rear_axle_is_select_low() {
    let r = run(Rig::Road, Surface::Split);
    let (rl, rr) = (
        r.get(Signal::BrakePressure(Wheel::Rl)).unwrap(),
        r.get(Signal::BrakePressure(Wheel::Rr)).unwrap(),
    );
    let worst = braking_samples(&r, 10.0)
        .map(|i| (rl[i] - rr[i]).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e3, "rear pressures differ by {worst} Pa");
    let fl = r.get(Signal::BrakePressure(Wheel::Fl)).unwrap();
    let fr = r.get(Signal::BrakePressure(Wheel::Fr)).unwrap();
    let mid = braking_samples(&r, 10.0).nth(1500).unwrap();
    assert!(
        fl[mid] > fr[mid],
        "the high-μ front should hold more pressure"
    );
}

#[test]
fn simulated_runs_go_through_metrics() {
    let cfg = MetricsConfig::default();
    for rig in [Rig::Road, Rig::Bench(InertiaMode::Em)] {
        for surface in [Surface::High, Surface::Low] {
            let r = run(rig, surface);
            let stops = brakeval::metrics::compute(&r, &cfg).unwrap();
            assert_eq!(stops.len(), 1, "{rig:?} {surface:?}");
            let s = &stops[0];
            eprintln!(
                "{rig:?} {surface:?}: t {:.2} s, s {:.2} m, MFDD {:.2}, ε {:?}, slip {:?}",
                s.braking_time_s.unwrap(),
                s.braking_distance_m.unwrap(),
                s.mfdd_mps2.unwrap(),
                s.adhesion_utilization,
                s.slip_rms_pct
            );
            assert!((s.v0_kmh.unwrap() - 50.0).abs() < 0.2);
            let mfdd = s.mfdd_mps2.unwrap();
            let mu = if surface == Surface::High { 0.78 } else { 0.27 };
            assert!(
                mfdd > 0.6 * mu * 9.81 && mfdd < 1.05 * mu * 9.81,
                "{rig:?} {surface:?}: MFDD {mfdd}"
            );
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_bytes() {
    let dir = scratch();
    let mut params = SimParams::default();
    params.sensors.speed_noise_mps = 0.01;
    let sc = Scenario {
        rig: Rig::Bench(InertiaMode::Em),
        surface: Surface::Split,
        seed: 42,
        ..Scenario::default()
    };
    let a = simulate(&params, &sc).unwrap().run;
    let b = simulate(&params, &sc).unwrap().run;
    let (pa, pb) = (
        write_mcap(&a, dir.path(), "a.mcap"),
        write_mcap(&b, dir.path(), "b.mcap"),
    );
    assert_eq!(std::fs::read(&pa).unwrap(), std::fs::read(&pb).unwrap());
    let c = simulate(&params, &Scenario { seed: 43, ..sc }).unwrap().run;
    let pc = write_mcap(&c, dir.path(), "c.mcap");
    assert_ne!(std::fs::read(&pa).unwrap(), std::fs::read(&pc).unwrap());
}

#[test]
fn cli_writes_logs_that_metrics_reads() {
    let dir = scratch();
    for (rig, name) in [("road", "road.mcap"), ("bench", "bench.csv")] {
        let out = dir.path().join(name);
        let r = brakeval(&[
            "simulate",
            "--rig",
            rig,
            "--surface",
            "low",
            "-o",
            path_str(&out),
        ]);
        assert_eq!(r.status, 0, "{}", r.stderr);
        let stops = metrics_json(&[&out], &[]);
        assert_eq!(stops.len(), 1);
        assert_eq!(stops[0]["source"], rig);
        if name.ends_with(".mcap") {
            // A CSV has no room for the run metadata; the MCAP carries it.
            assert_eq!(stops[0]["condition"], "low");
            // k is the tyre's peak over 40→20 km/h plus the resistance (the k test below).
            let expected = brakeval::sim::scenario::peak_adhesion_k(&SimParams::default(), 0.27);
            assert_eq!(num(&stops[0], "k"), expected);
            assert!((0.29..0.31).contains(&expected), "k {expected}");
        }
    }
}

#[test]
fn cli_rejects_bad_parameters() {
    let dir = scratch();
    let out = dir.path().join("x.mcap");
    let params = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--v0".into(), "0".into()], "v0"),
        (vec!["--v0".into(), "-10".into()], "v0"),
        (vec!["--surface".into(), "ice".into()], "ice"),
        (
            vec![
                "--params".into(),
                path_str(&params("mass.toml", "[vehicle]\nmass_kg = -5\n")).into(),
            ],
            "[vehicle] mass_kg",
        ),
        (
            vec![
                "--params".into(),
                path_str(&params("mu.toml", "[surface]\nhigh_mu = 2.0\n")).into(),
            ],
            "[surface] high_mu",
        ),
        (
            vec![
                "--params".into(),
                path_str(&params(
                    "alpha.toml",
                    "[bench]\nplacement_angles_deg = [70.0, 60.0, 30.0, 30.0]\n",
                ))
                .into(),
            ],
            "placement_angles_deg",
        ),
        (
            vec![
                "--params".into(),
                path_str(&params("typo.toml", "[vehicle]\nmas_kg = 2000\n")).into(),
            ],
            "mas_kg",
        ),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["simulate", "--rig", "bench", "-o", path_str(&out)];
        args.extend(extra.iter().map(String::as_str));
        let r = brakeval(&args);
        assert_eq!(r.status, 2, "{extra:?}: {}", r.stderr);
        assert!(r.stderr.contains(needle), "{extra:?}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"));
    }
    assert!(!out.exists(), "nothing is written on bad input");
}

#[test]
fn energy_dissipated_in_a_stop_equals_the_kinetic_energy_lost() {
    // Road, high μ, straight: from onset to standstill every joule of kinetic energy (body and
    // wheels) goes into the brakes, the tyres' slip and the resistance.
    let params = SimParams::default();
    let r = run(Rig::Road, Surface::High);
    let (v, t) = (r.get(Signal::VehicleSpeed).unwrap(), &r.time_s);
    let veh = &params.vehicle;
    let range = braking_samples(&r, 0.0);
    let (i0, i1) = (range.start, range.end.min(r.len() - 1));
    let omega = |w: Wheel, i: usize| r.get(Signal::WheelSpeed(w)).unwrap()[i] / veh.wheel_radius_m;
    let kinetic = |i: usize| {
        0.5 * veh.mass_kg * v[i] * v[i]
            + Wheel::ALL
                .iter()
                .map(|&w| 0.5 * veh.wheel_inertia_kgm2 * omega(w, i).powi(2))
                .sum::<f64>()
    };
    let power = |i: usize| {
        let mut p = veh.resistance_n(v[i]) * v[i];
        for w in Wheel::ALL {
            let torque = brakeval::sim::brake::brake_torque_nm(
                &params.brake,
                w.index(),
                r.get(Signal::BrakePressure(w)).unwrap()[i],
            );
            let fx = r.extra[&format!("tire_force_x_{w}_n")][i];
            p += torque * omega(w, i) - fx * (v[i] - omega(w, i) * veh.wheel_radius_m);
        }
        p
    };
    let dissipated: f64 = (i0..i1)
        .map(|i| 0.5 * (power(i) + power(i + 1)) * (t[i + 1] - t[i]))
        .sum();
    let lost = kinetic(i0) - kinetic(i1);
    eprintln!("kinetic energy lost {lost:.0} J, dissipated {dissipated:.0} J");
    assert!(
        ((dissipated - lost) / lost).abs() < 0.01,
        "lost {lost} J, dissipated {dissipated} J"
    );
}

#[test]
fn single_wheel_test_sets_the_equivalent_adhesion_by_placement_angle() {
    // Eq. (3): braking force over the static wheel load equals μ' = f/((1 + f²)·cos α) with f the
    // friction the locked tyre slides at; the angle is set for μ' at the surface's peak φ_g.
    let params = SimParams::default();
    for equivalent_mu in [0.5, 0.6, 0.7] {
        let sc = Scenario {
            rig: Rig::Quarter { equivalent_mu },
            surface: Surface::High,
            ..Scenario::default()
        };
        let r = simulate(&params, &sc).unwrap().run;
        let alpha = brakeval::sim::scenario::quarter_angle_rad(0.78, equivalent_mu).unwrap();
        let ratio = &r.extra["braking_force_over_load"];
        let wheel = r.get(Signal::WheelSpeed(Wheel::Fl)).unwrap();
        let drum = r.get(Signal::DrumSpeed(Wheel::Fl)).unwrap();
        // While locked and sliding above 10 km/h.
        let locked: Vec<usize> = (0..r.len())
            .filter(|&i| wheel[i] < 0.01 && drum[i] > 10.0 / 3.6)
            .collect();
        assert!(
            locked.len() > 100,
            "the wheel should lock (μ' {equivalent_mu})"
        );
        let i = locked[locked.len() / 2];
        let f = brakeval::sim::tire::friction_coefficient(&params.tire, drum[i], 0.78);
        let want = f / ((1.0 + f * f) * alpha.cos());
        assert!(
            (ratio[i] - want).abs() < 0.01 * want,
            "μ' {equivalent_mu}: F/W {} vs {want}",
            ratio[i]
        );
        // The peak of F/W over the stop is μ' itself (the tyre's peak is φ_g), within the
        // tyre's speed dependence of a few per cent.
        let peak = ratio.iter().copied().fold(0.0, f64::max);
        assert!(
            (peak - equivalent_mu).abs() < 0.06 * equivalent_mu,
            "μ' {equivalent_mu}: peak F/W {peak}"
        );
    }
}

fn udds() -> brakeval::sim::cycle::Schedule {
    brakeval::sim::cycle::udds()
}

#[test]
fn on_a_drive_cycle_em_needs_the_road_torque_and_mech_does_not() {
    let udds = udds();
    // The first 120 s of the UDDS, as in the paper's comparison of its first 50 s.
    let n = 121;
    let first = brakeval::sim::cycle::Schedule::from_samples(
        "UDDS 0-120 s",
        udds.time_s[..n].to_vec(),
        udds.speed_mps[..n].to_vec(),
    )
    .unwrap();
    let params = SimParams::default();
    let drive = |rig: Rig| {
        let sc = Scenario {
            rig,
            cycle: Some(first.clone()),
            rate_hz: 100.0,
            ..Scenario::default()
        };
        simulate(&params, &sc).unwrap().run
    };
    let road = drive(Rig::Road);
    // The driver follows the trace.
    let v = road.get(Signal::VehicleSpeed).unwrap();
    let worst = road
        .time_s
        .iter()
        .zip(v)
        .map(|(&t, &v)| (v - first.speed_at(t)).abs() * 3.6)
        .fold(0.0, f64::max);
    assert!(
        worst < 2.0,
        "the road driver strays {worst} km/h from the trace"
    );
    let error = |mode| {
        brakeval::sim::scenario::torque_error_pct(&road, &drive(Rig::Bench(mode)), 0.0, 120.0)
            .unwrap()
    };
    let (mech, em, coupled) = (
        error(InertiaMode::Mech),
        error(InertiaMode::Em),
        error(InertiaMode::Coupled),
    );
    eprintln!("wheel torque error against the road over UDDS 0-120 s: mech {mech:.2} %, em {em:.2} %, coupled {coupled:.2} %");
    // mech lacks the road load and the load transfer; em has both, but on a rear-driven truck its
    // front drums are only dragged by free-rolling front wheels (on the road the body pulls them):
    // a few per cent remain. coupled ties all four drums to one vehicle.
    assert!(mech > 2.0 * em, "mech {mech} % vs em {em} %");
    assert!(em < 8.0, "em {em} %");
    assert!(coupled < 1.0, "coupled {coupled} %");
}

#[test]
fn cli_follows_a_schedule_file_and_ftp75_gives_stops_and_brake_events() {
    let dir = scratch();
    let schedule = dir.path().join("ramp.csv");
    std::fs::write(
        &schedule,
        "time_s,speed_kmh\n0,0\n5,30\n10,30\n14,0\n16,0\n",
    )
    .unwrap();
    let out = dir.path().join("cycle.mcap");
    let r = brakeval(&[
        "simulate",
        "--rig",
        "road",
        "--cycle-file",
        path_str(&schedule),
        "--rate",
        "100",
        "-o",
        path_str(&out),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    let stops = metrics_json(&[&out], &["--start-speed", "25"]);
    assert_eq!(stops.len(), 1, "the schedule's one stop");
    // FTP-75 on the UDDS brakeval carries: the applications the driver releases before standstill
    // are brake events, and only those held to standstill are stops (none lasting a minute).
    let ftp75 = dir.path().join("ftp75.mcap");
    let r = brakeval(&[
        "simulate",
        "--rig",
        "road",
        "--cycle",
        "ftp75",
        "--rate",
        "20",
        "-o",
        path_str(&ftp75),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    let r = brakeval(&["metrics", path_str(&ftp75), "--format", "json"]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    let doc: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let (stops, events) = (
        doc["stops"].as_array().unwrap(),
        doc["events"].as_array().unwrap(),
    );
    assert!(
        stops.len() >= 10 && events.len() >= 10,
        "{} stops, {} events",
        stops.len(),
        events.len()
    );
    for (i, stop) in stops.iter().enumerate() {
        if stop["braking_time_s"].is_null() {
            // The schedule ends at standstill and the log with it; the driver, a few tenths of a
            // second behind the trace, may still be rolling then: that last stop is cut off,
            // and says so, rather than given figures it does not have.
            let note = why(stop, "braking_time_s");
            assert!(
                i == stops.len() - 1 && note.contains("the stop is cut off"),
                "stop {i}: {stop}"
            );
            continue;
        }
        assert!(
            num(stop, "braking_time_s") < 30.0,
            "a stop of {} s",
            stop["braking_time_s"]
        );
    }
    for event in events {
        assert!(
            num(event, "v_release_kmh") > 0.5 && num(event, "duration_s") > 0.0,
            "{event}"
        );
    }
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "time_s,speed_kmh\n0,0\n1,abc\n").unwrap();
    let r = brakeval(&[
        "simulate",
        "--rig",
        "road",
        "--cycle-file",
        path_str(&bad),
        "-o",
        path_str(&out),
    ]);
    assert_eq!(r.status, 2);
    assert!(r.stderr.contains("line 3"), "{}", r.stderr);
}

#[test]
fn the_single_wheel_test_refuses_a_drive_cycle() {
    let dir = scratch();
    let out = dir.path().join("q.mcap");
    let schedule = dir.path().join("ramp.csv");
    std::fs::write(&schedule, "time_s,speed_kmh\n0,0\n5,30\n10,0\n").unwrap();
    for cycle in [
        vec!["--cycle", "ftp75"],
        vec!["--cycle-file", path_str(&schedule)],
    ] {
        let mut args = vec!["simulate", "--rig", "quarter", "-o", path_str(&out)];
        args.extend(cycle.iter().copied());
        let r = brakeval(&args);
        assert_eq!(r.status, 2, "{cycle:?}: {}", r.stderr);
        assert!(
            r.stderr.contains("--rig quarter") && r.stderr.contains("no drive cycle"),
            "{}",
            r.stderr
        );
        assert!(!r.stderr.contains("panicked"));
    }
    assert!(!out.exists(), "nothing is written on bad input");
    // The library says the same to a caller that builds the scenario itself.
    let sc = Scenario {
        rig: Rig::Quarter { equivalent_mu: 0.5 },
        cycle: Some(udds()),
        ..Scenario::default()
    };
    assert!(simulate(&SimParams::default(), &sc)
        .unwrap_err()
        .contains("no drive cycle"));
}

/// The largest front–rear drum gap of a moderate `em` stop (pedal 150 N, about 0.45 g) on high
/// μ, and the gap eq. (26) predicts: each drum decelerates at its own tyre's utilisation of its
/// quarter's dynamic load, F_x,i/F_z,i·g (plus its share of the road load), so the front and
/// rear axles' drums part at g·(u_rear − u_front), integrated over the stop. (Whatever the
/// ABS does to the torques, the prediction integrates the torques the drums measured.)
fn em_gap_and_prediction_kmh(params: &SimParams) -> (f64, f64, f64) {
    let sc = Scenario {
        rig: Rig::Bench(InertiaMode::Em),
        pedal_force_n: 150.0,
        ..Scenario::default()
    };
    let run = simulate(params, &sc).expect("simulates").run;
    let (v, b) = (&params.vehicle, &params.bench);
    let drum = |w| run.get(Signal::DrumSpeed(w)).unwrap();
    let torque = |w| run.get(Signal::DrumTorque(w)).unwrap();
    let accel = run.get(Signal::AccelX).unwrap();
    let (mut predicted, mut worst_gap, mut worst_predicted) = (0.0f64, 0.0f64, 0.0f64);
    let samples = braking_samples(&run, 5.0);
    let mean_decel = -samples.clone().map(|i| accel[i]).sum::<f64>() / samples.len() as f64;
    let mut previous_t = run.time_s[samples.start];
    for i in samples {
        let t = run.time_s[i];
        let loads = v.dynamic_loads_n(accel[i], 0.0);
        let speed = Wheel::ALL.iter().map(|&w| drum(w)[i]).sum::<f64>() / 4.0;
        let share = v.resistance_n(speed) / 4.0;
        let u = |w: Wheel| (torque(w)[i] / b.drum_radius_m + share) / loads[w.index()];
        let front = (u(Wheel::Fl) + u(Wheel::Fr)) / 2.0;
        let rear = (u(Wheel::Rl) + u(Wheel::Rr)) / 2.0;
        predicted += 9.80665 * (rear - front) * (t - previous_t);
        previous_t = t;
        let gap = (drum(Wheel::Fl)[i] + drum(Wheel::Fr)[i]) / 2.0
            - (drum(Wheel::Rl)[i] + drum(Wheel::Rr)[i]) / 2.0;
        worst_gap = worst_gap.max(gap.abs());
        worst_predicted = worst_predicted.max(predicted.abs());
    }
    (worst_gap * 3.6, worst_predicted * 3.6, mean_decel)
}

#[test]
fn em_drums_part_by_the_difference_of_their_axles_utilisation() {
    // The default truck's brake balance (front 3.3e-4, rear 1.6e-4 N·m/Pa) does not follow its
    // load transfer, so one axle uses more of its load than the other and the em drums part, by
    // as much as eq. (26) predicts.
    let defaults = SimParams::default();
    let (gap, predicted, decel) = em_gap_and_prediction_kmh(&defaults);
    eprintln!("default balance: gap {gap:.2} km/h, predicted {predicted:.2} km/h");
    assert!(gap > 1.0, "gap {gap} km/h");
    assert!(
        (gap - predicted).abs() < 0.15 * gap,
        "gap {gap} km/h against the predicted {predicted} km/h"
    );
    // A balance that follows the dynamic loads at the stop's deceleration keeps them together:
    // the rear gain set to the front's times the ratio of the rear and front loads, at the
    // deceleration the stop reaches (found by running it twice).
    let balanced = |decel_mps2: f64| {
        let mut p = defaults.clone();
        let loads = defaults.vehicle.dynamic_loads_n(-decel_mps2, 0.0);
        p.brake.rear_gain_nm_per_pa = defaults.brake.front_gain_nm_per_pa * loads[2] / loads[0];
        p
    };
    let (_, _, decel) = em_gap_and_prediction_kmh(&balanced(decel));
    let (ideal_gap, ideal_predicted, _) = em_gap_and_prediction_kmh(&balanced(decel));
    eprintln!(
        "balance after the loads at {decel:.2} m/s²: gap {ideal_gap:.2} km/h, predicted {ideal_predicted:.2} km/h"
    );
    assert!(ideal_gap < 0.3 * gap, "{ideal_gap} km/h against {gap} km/h");
}

#[test]
fn a_response_delay_adds_its_time_at_the_initial_speed() {
    // The brake switch is on the pedal, the pressure follows `response_delay_s` later: a stop
    // below the ABS (pedal 150 N, about 0.45 g on high μ) is the undelayed one, begun that much
    // later, after coasting at the initial speed (which rolling resistance and drag slow by
    // under 0.02 m/s in 0.1 s). (Under ABS the stops differ more: the controller measures the
    // coasting's deceleration as its first estimate.)
    let stop_of = |delay_s: f64| {
        let mut p = SimParams::default();
        p.brake.response_delay_s = delay_s;
        let sc = Scenario {
            pedal_force_n: 150.0,
            ..Scenario::default()
        };
        let run = simulate(&p, &sc).expect("simulates").run;
        for w in Wheel::ALL {
            let dumps = run.extra[&format!("abs_phase_{}", w.name())]
                .iter()
                .filter(|&&v| v == 2.0)
                .count();
            assert_eq!(dumps, 0, "the stop must stay below the ABS ({})", w.name());
        }
        let stops = brakeval::metrics::compute(&run, &MetricsConfig::default()).unwrap();
        (
            stops[0].braking_time_s.unwrap(),
            stops[0].braking_distance_m.unwrap(),
        )
    };
    let (t0, d0) = stop_of(0.0);
    let (t1, d1) = stop_of(0.1);
    let v0_mps = Scenario::default().v0_kmh / 3.6;
    // The coasting's 0.1 s at v0, less what its small deceleration a_c (rolling resistance and
    // drag) saves of the stop after it: it begins a_c·0.1 s slower, so at the stop's mean
    // deceleration a_b it is shorter by v0·a_c·0.1/a_b.
    let p = SimParams::default();
    let coast_mps2 = p.vehicle.resistance_n(v0_mps) / p.vehicle.mass_kg;
    let brake_mps2 = v0_mps * v0_mps / (2.0 * d0);
    let more_m = v0_mps * 0.1 * (1.0 - coast_mps2 / brake_mps2);
    eprintln!(
        "no delay: {t0:.3} s, {d0:.2} m; 0.1 s: {t1:.3} s, {d1:.2} m (expected {more_m:.3} m more)"
    );
    assert!((t1 - t0 - 0.1).abs() < 0.01, "{t0} s -> {t1} s");
    assert!(
        ((d1 - d0) - more_m).abs() < 0.03 * more_m,
        "{d0} m -> {d1} m, against {more_m} m more"
    );
}
