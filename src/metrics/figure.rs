//! The figures of a stop, each described once: its key (the JSON key and CSV column), the names a
//! reader sees, its unit, and how it is read from a [`StopMetrics`]. Every table, header, CSV
//! column, plot axis and check is derived from [`FIGURES`], so they cannot fall out of step.

use super::StopMetrics;

/// One figure of a stop.
#[derive(Debug, Clone, Copy)]
pub struct Figure {
    /// The JSON key and the CSV column: `braking_time_s`.
    pub key: &'static str,
    /// What it is, in words: `braking time`.
    pub name: &'static str,
    /// Its symbol or unit as a header shows it after the name (`s`, `m/s²`, `ε`; empty for none).
    pub unit: &'static str,
    /// The short header of the terminal and Markdown tables, unit included: `time s`.
    pub short: &'static str,
    /// The shortest name, for a plot's axis: `time`.
    pub axis: &'static str,
    /// Decimals shown in the human-readable tables (JSON and CSV keep every digit).
    pub decimals: usize,
    /// Whether a stop states this figure's standard uncertainty (`StopMetrics::uncertainty`,
    /// the CSV column `u_` + key).
    pub u: bool,
    /// The figure of a stop; `None` when it cannot be computed (the stop's notes say why).
    pub value: fn(&StopMetrics) -> Option<f64>,
    /// The field a gap in a channel the figure needs sets to `None` (`metrics::gaps`); `None`
    /// for the figures no gap voids: the onset, its uncertainty and k, which is given, not measured.
    pub slot: Option<fn(&mut StopMetrics) -> &mut Option<f64>>,
}

impl Figure {
    /// The figure's standard uncertainty in a stop, in its unit; `None` when the figure has none
    /// there (it is null, or not one whose uncertainty is estimated).
    pub fn uncertainty(&self, s: &StopMetrics) -> Option<f64> {
        if self.u {
            s.uncertainty.get(self.key).copied()
        } else {
            None
        }
    }

    /// The CSV column of its uncertainty: `u_braking_time_s`.
    pub fn u_column(&self) -> String {
        format!("u_{}", self.key)
    }

    /// The name with its unit: `braking time s`, `adhesion utilisation ε`.
    pub fn label(&self) -> String {
        if self.unit.is_empty() {
            self.name.to_string()
        } else {
            format!("{} {}", self.name, self.unit)
        }
    }
}

/// The figures of a stop as a metrics table carries them, in its column order. The first
/// [`PAPER_FIGURE_COUNT`] are the columns of the paper's Tables 2–4, which bench and road are
/// compared on.
pub const FIGURES: [Figure; 16] = [
    Figure {
        key: "braking_time_s",
        name: "braking time",
        unit: "s",
        short: "time s",
        axis: "time",
        decimals: 3,
        u: true,
        value: |s| s.braking_time_s,
        slot: Some(|s| &mut s.braking_time_s),
    },
    Figure {
        key: "braking_distance_m",
        name: "braking distance",
        unit: "m",
        short: "dist m",
        axis: "distance",
        decimals: 3,
        u: true,
        value: |s| s.braking_distance_m,
        slot: Some(|s| &mut s.braking_distance_m),
    },
    Figure {
        key: "mfdd_mps2",
        name: "MFDD",
        unit: "m/s²",
        short: "MFDD m/s²",
        axis: "MFDD",
        decimals: 3,
        u: true,
        value: |s| s.mfdd_mps2,
        slot: Some(|s| &mut s.mfdd_mps2),
    },
    Figure {
        key: "adhesion_utilization",
        name: "adhesion utilisation",
        unit: "ε",
        short: "ε",
        axis: "ε",
        decimals: 3,
        u: true,
        value: |s| s.adhesion_utilization,
        slot: Some(|s| &mut s.adhesion_utilization),
    },
    Figure {
        key: "slip_rms_pct",
        name: "slip RMS",
        unit: "%",
        short: "slip RMS %",
        axis: "slip RMS",
        decimals: 2,
        u: true,
        value: |s| s.slip_rms_pct,
        slot: Some(|s| &mut s.slip_rms_pct),
    },
    Figure {
        key: "slip_optimal_pct",
        name: "time at 10–20 % slip",
        unit: "%",
        short: "slip 10–20 %",
        axis: "10–20 % slip",
        decimals: 2,
        u: true,
        value: |s| s.slip_optimal_pct,
        slot: Some(|s| &mut s.slip_optimal_pct),
    },
    Figure {
        key: "onset_uncertainty_s",
        name: "onset uncertainty",
        unit: "s",
        short: "u(t0) s",
        axis: "u(t0)",
        decimals: 4,
        u: false,
        value: |s| Some(s.onset_uncertainty_s),
        slot: None,
    },
    Figure {
        key: "t0_s",
        name: "onset",
        unit: "s",
        short: "t0 s",
        axis: "t0",
        decimals: 3,
        u: true,
        value: |s| Some(s.t0_s),
        slot: None,
    },
    Figure {
        key: "t_end_s",
        name: "end",
        unit: "s",
        short: "end s",
        axis: "end",
        decimals: 3,
        u: true,
        value: |s| s.t_end_s,
        slot: Some(|s| &mut s.t_end_s),
    },
    Figure {
        key: "v0_kmh",
        name: "initial speed",
        unit: "km/h",
        short: "v0 km/h",
        axis: "v0",
        decimals: 2,
        u: true,
        value: |s| s.v0_kmh,
        slot: Some(|s| &mut s.v0_kmh),
    },
    Figure {
        key: "corrected_distance_m",
        name: "corrected braking distance",
        unit: "m",
        short: "corr m",
        axis: "corrected distance",
        decimals: 3,
        u: true,
        value: |s| s.corrected_distance_m,
        slot: Some(|s| &mut s.corrected_distance_m),
    },
    Figure {
        key: "mean_decel_mps2",
        name: "mean deceleration",
        unit: "m/s²",
        short: "mean m/s²",
        axis: "mean decel",
        decimals: 3,
        u: true,
        value: |s| s.mean_decel_mps2,
        slot: Some(|s| &mut s.mean_decel_mps2),
    },
    Figure {
        key: "peak_decel_mps2",
        name: "peak deceleration",
        unit: "m/s²",
        short: "peak m/s²",
        axis: "peak decel",
        decimals: 3,
        u: false,
        value: |s| s.peak_decel_mps2,
        slot: Some(|s| &mut s.peak_decel_mps2),
    },
    Figure {
        key: "coordination_time_s",
        name: "coordination time",
        unit: "s",
        short: "coord s",
        axis: "coordination",
        decimals: 3,
        u: false,
        value: |s| s.coordination_time_s,
        slot: Some(|s| &mut s.coordination_time_s),
    },
    Figure {
        key: "z_al",
        name: "braking rate at locking",
        unit: "z_AL",
        short: "z_AL",
        axis: "z_AL",
        decimals: 3,
        u: true,
        value: |s| s.z_al,
        slot: Some(|s| &mut s.z_al),
    },
    Figure {
        key: "k",
        name: "peak adhesion coefficient",
        unit: "k",
        short: "k",
        axis: "k",
        decimals: 3,
        u: false,
        value: |s| s.k,
        slot: None,
    },
];

/// How many of [`FIGURES`], from the first, are the paper's table columns.
pub const PAPER_FIGURE_COUNT: usize = 6;

/// The columns of the paper's Tables 2–4: what bench and road are compared on.
pub fn paper_figures() -> &'static [Figure] {
    &FIGURES[..PAPER_FIGURE_COUNT]
}

/// The keys of [`paper_figures`], for lookups by name.
pub const PAPER_KEYS: [&str; PAPER_FIGURE_COUNT] = {
    let mut keys = [""; PAPER_FIGURE_COUNT];
    let mut i = 0;
    while i < PAPER_FIGURE_COUNT {
        keys[i] = FIGURES[i].key;
        i += 1;
    }
    keys
};

/// The figure with this key.
pub fn figure(key: &str) -> Option<&'static Figure> {
    FIGURES.iter().find(|f| f.key == key)
}

/// The figures the terminal and Markdown tables show, in their order (JSON and CSV carry all).
pub const SUMMARY_KEYS: [&str; 12] = [
    "v0_kmh",
    "braking_time_s",
    "braking_distance_m",
    "corrected_distance_m",
    "mfdd_mps2",
    "mean_decel_mps2",
    "peak_decel_mps2",
    "coordination_time_s",
    "z_al",
    "adhesion_utilization",
    "slip_rms_pct",
    "slip_optimal_pct",
];

/// The figures of [`SUMMARY_KEYS`].
pub fn summary_figures() -> impl Iterator<Item = &'static Figure> {
    SUMMARY_KEYS
        .iter()
        .map(|k| figure(k).expect("every summary key is a figure"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_unique_and_the_summary_names_figures() {
        for (i, f) in FIGURES.iter().enumerate() {
            assert!(
                FIGURES[..i].iter().all(|g| g.key != f.key),
                "{} twice",
                f.key
            );
        }
        assert_eq!(summary_figures().count(), SUMMARY_KEYS.len());
        assert_eq!(
            PAPER_KEYS,
            [
                "braking_time_s",
                "braking_distance_m",
                "mfdd_mps2",
                "adhesion_utilization",
                "slip_rms_pct",
                "slip_optimal_pct"
            ]
        );
    }

    #[test]
    fn the_figures_with_an_uncertainty_are_those_the_stops_state() {
        // Peak deceleration and coordination time are the ones without (docs/figures.md).
        let without: Vec<&str> = FIGURES.iter().filter(|f| !f.u).map(|f| f.key).collect();
        assert_eq!(
            without,
            [
                "onset_uncertainty_s",
                "peak_decel_mps2",
                "coordination_time_s",
                "k"
            ]
        );
    }

    #[test]
    fn labels_carry_the_unit() {
        assert_eq!(FIGURES[0].label(), "braking time s");
        assert_eq!(
            figure("adhesion_utilization").unwrap().label(),
            "adhesion utilisation ε"
        );
    }
}
