//! Channels as real sensors deliver them: a true signal sampled at the sensor's own rate, with
//! white noise, rounded to the sensor's step, then either logged at that rate or held in a
//! faster log (sample-and-hold), or drawn as straight lines on a faster time base.
#![allow(dead_code)]

use brakeval::run::{Run, Signal};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// 0.01 km/h in m/s.
pub const CENTI_KMH: f64 = 0.01 / 3.6;

/// How a sensor samples a signal.
#[derive(Debug, Clone, Copy)]
pub struct Sensor {
    pub rate_hz: f64,
    /// Time of its first update, s.
    pub phase_s: f64,
    /// Rounding step (0: none).
    pub quantum: f64,
    /// White noise added before rounding (standard deviation; 0: none).
    pub noise: f64,
    /// Each update reaches the log late by up to this, uniformly (a CAN frame waiting for the
    /// bus), s.
    pub jitter_s: f64,
    pub seed: u64,
}

/// How the log records the sensor between its updates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Logged {
    /// Each update repeated until the next on the run's time base.
    Held,
    /// Straight lines between the updates on the run's time base.
    Interpolated,
    /// At the sensor's own rate: the run's time base must be the sensor's updates.
    OwnRate,
}

impl Sensor {
    pub fn new(rate_hz: f64, quantum: f64) -> Self {
        Sensor {
            rate_hz,
            phase_s: 0.0,
            quantum,
            noise: 0.0,
            jitter_s: 0.0,
            seed: 1,
        }
    }

    /// The sensor's updates of `truth` between `from_s` and `to_s`: (time, value).
    pub fn updates(
        &self,
        truth: &dyn Fn(f64) -> f64,
        from_s: f64,
        to_s: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let mut rng = rand::rngs::StdRng::seed_from_u64(self.seed);
        let noise = Normal::new(0.0, self.noise.max(1e-300)).unwrap();
        let first = ((from_s - self.phase_s) * self.rate_hz).floor() as i64;
        let measured: Vec<f64> = (first..)
            .map(|k| self.phase_s + k as f64 / self.rate_hz)
            .skip_while(|&t| t < from_s - 1.0 / self.rate_hz)
            .take_while(|&t| t <= to_s)
            .collect();
        let values = measured
            .iter()
            .map(|&t| {
                let v = truth(t)
                    + if self.noise > 0.0 {
                        noise.sample(&mut rng)
                    } else {
                        0.0
                    };
                if self.quantum > 0.0 {
                    (v / self.quantum).round() * self.quantum
                } else {
                    v
                }
            })
            .collect();
        // The value measured at t arrives at t + delay.
        let late = rand_distr::Uniform::new_inclusive(0.0, self.jitter_s).unwrap();
        let arrived = measured
            .iter()
            .map(|&t| {
                if self.jitter_s > 0.0 {
                    t + late.sample(&mut rng)
                } else {
                    t
                }
            })
            .collect();
        (arrived, values)
    }

    /// Replace `signal` in `run` by what this sensor reports of `truth`, recorded as `logged`.
    pub fn record(
        &self,
        run: &mut Run,
        signal: Signal,
        truth: &dyn Fn(f64) -> f64,
        logged: Logged,
    ) {
        let (t_first, t_last) = (run.time_s[0], *run.time_s.last().unwrap());
        let values = match logged {
            Logged::OwnRate => {
                let (times, values) = Sensor {
                    phase_s: t_first,
                    ..*self
                }
                .updates(truth, t_first, t_last);
                assert_eq!(
                    times.len(),
                    run.time_s.len(),
                    "the run must be at the sensor's rate"
                );
                values
            }
            Logged::Held | Logged::Interpolated => {
                let (times, values) = self.updates(truth, t_first, t_last);
                run.time_s
                    .iter()
                    .map(|&t| {
                        let i = times.partition_point(|&u| u <= t).max(1) - 1;
                        if logged == Logged::Held || i + 1 >= times.len() {
                            values[i]
                        } else {
                            let f = ((t - times[i]) / (times[i + 1] - times[i])).clamp(0.0, 1.0);
                            values[i] + f * (values[i + 1] - values[i])
                        }
                    })
                    .collect()
            }
        };
        run.signals.insert(signal, values);
    }
}
