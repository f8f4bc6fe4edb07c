//! Checks of parameter values at load: each failed check is one message that names the section,
//! the field, the value and what it must be, e.g.
//! `[brake] master_pressure_max_pa = -1: must be a pressure in (0, 1e8] Pa`.
//!
//! Each section's `validate` builds a [`Check`] for its section, states a range for every field
//! and the relations between fields, and returns [`Check::finish`]. Every range is closed at the
//! top, so NaN and ±∞ never pass.

/// What a field holds, for the message: "a mass" and "kg" read "must be a mass in [100, 1e5] kg".
#[derive(Debug, Clone, Copy)]
pub struct Kind {
    /// What the value is, with its article ("a mass").
    pub noun: &'static str,
    /// Its unit as the message writes it; empty for a pure number.
    pub unit: &'static str,
}

/// A mass, kg.
pub const MASS: Kind = Kind {
    noun: "a mass",
    unit: "kg",
};
/// A length, m.
pub const LENGTH: Kind = Kind {
    noun: "a length",
    unit: "m",
};
/// A moment of inertia, kg·m².
pub const INERTIA: Kind = Kind {
    noun: "a moment of inertia",
    unit: "kg·m²",
};
/// A time, s.
pub const TIME: Kind = Kind {
    noun: "a time",
    unit: "s",
};
/// A time constant, s.
pub const TIME_CONSTANT: Kind = Kind {
    noun: "a time constant",
    unit: "s",
};
/// A speed, m/s.
pub const SPEED: Kind = Kind {
    noun: "a speed",
    unit: "m/s",
};
/// An acceleration, m/s².
pub const ACCEL: Kind = Kind {
    noun: "an acceleration",
    unit: "m/s²",
};
/// A rate of change of acceleration, m/s³.
pub const JERK: Kind = Kind {
    noun: "a rate of change of acceleration",
    unit: "m/s³",
};
/// A force, N.
pub const FORCE: Kind = Kind {
    noun: "a force",
    unit: "N",
};
/// A torque, N·m.
pub const TORQUE: Kind = Kind {
    noun: "a torque",
    unit: "N·m",
};
/// A pressure, Pa.
pub const PRESSURE: Kind = Kind {
    noun: "a pressure",
    unit: "Pa",
};
/// A pressure rate, Pa/s.
pub const PRESSURE_RATE: Kind = Kind {
    noun: "a pressure rate",
    unit: "Pa/s",
};
/// An angle, °.
pub const ANGLE_DEG: Kind = Kind {
    noun: "an angle",
    unit: "°",
};
/// An angle, rad.
pub const ANGLE_RAD: Kind = Kind {
    noun: "an angle",
    unit: "rad",
};
/// A friction coefficient (no unit).
pub const FRICTION: Kind = Kind {
    noun: "a friction coefficient",
    unit: "",
};
/// A ratio (no unit).
pub const RATIO: Kind = Kind {
    noun: "a ratio",
    unit: "",
};
/// A factor (no unit).
pub const FACTOR: Kind = Kind {
    noun: "a factor",
    unit: "",
};
/// A density, kg/m³.
pub const DENSITY: Kind = Kind {
    noun: "a density",
    unit: "kg/m³",
};
/// An area, m².
pub const AREA: Kind = Kind {
    noun: "an area",
    unit: "m²",
};

/// A number as the messages write it ([`crate::number::shortest`]): plain in the usual range,
/// in exponent form outside it (`1e8`, not `100000000`), NaN and ±∞ as Rust spells them.
pub use crate::number::shortest as number;

/// The problems found in one section.
#[derive(Debug)]
pub struct Check {
    section: &'static str,
    problems: Vec<String>,
}

impl Check {
    /// No problems yet, for the section `section` (as the messages name it, e.g. `brake`).
    pub fn new(section: &'static str) -> Self {
        Check {
            section,
            problems: Vec::new(),
        }
    }

    fn range(
        &mut self,
        field: &str,
        value: f64,
        lo: f64,
        hi: f64,
        open_below: bool,
        kind: Kind,
    ) -> &mut Self {
        let inside = if open_below { value > lo } else { value >= lo } && value <= hi;
        if !inside {
            let (open, lo_s, hi_s) = (if open_below { "(" } else { "[" }, number(lo), number(hi));
            let unit = match kind.unit {
                "" => String::new(),
                "°" => "°".to_string(),
                u => format!(" {u}"),
            };
            self.problems.push(format!(
                "[{}] {field} = {}: must be {} in {open}{lo_s}, {hi_s}]{unit}",
                self.section,
                number(value),
                kind.noun
            ));
        }
        self
    }

    /// `value` in [lo, hi].
    pub fn within(&mut self, field: &str, value: f64, lo: f64, hi: f64, kind: Kind) -> &mut Self {
        self.range(field, value, lo, hi, false, kind)
    }

    /// `value` in (lo, hi]: above `lo`, which it may come as close to as it likes.
    pub fn above(&mut self, field: &str, value: f64, lo: f64, hi: f64, kind: Kind) -> &mut Self {
        self.range(field, value, lo, hi, true, kind)
    }

    /// A relation between fields; `message` (without the section) names them and their values.
    pub fn require(&mut self, holds: bool, message: impl FnOnce() -> String) -> &mut Self {
        if !holds {
            self.problems
                .push(format!("[{}] {}", self.section, message()));
        }
        self
    }

    /// Whether nothing is wrong so far, for relations that only make sense between valid fields.
    pub fn is_clean(&self) -> bool {
        self.problems.is_empty()
    }

    /// Every problem, one per line.
    pub fn finish(&mut self) -> Result<(), String> {
        if self.problems.is_empty() {
            Ok(())
        } else {
            Err(std::mem::take(&mut self.problems).join("\n"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_section_field_value_and_range() {
        let mut c = Check::new("brake");
        c.above("master_pressure_max_pa", -1.0, 0.0, 1e8, PRESSURE)
            .within("x", 0.5, 0.0, 1.0, RATIO);
        assert_eq!(
            c.finish(),
            Err(
                "[brake] master_pressure_max_pa = -1: must be a pressure in (0, 1e8] Pa"
                    .to_string()
            )
        );
        let mut c = Check::new("abs");
        c.within("slip_dump_ratio", f64::NAN, 0.0, 1.0, RATIO)
            .within("y", f64::INFINITY, 0.0, 1e300, RATIO);
        assert_eq!(
            c.finish(),
            Err("[abs] slip_dump_ratio = NaN: must be a ratio in [0, 1]\n[abs] y = inf: must be a ratio in [0, 1e300]".to_string())
        );
        assert_eq!(
            Check::new("s")
                .within("z", 0.0, 0.0, 1.0, RATIO)
                .above("w", 1e-300, 0.0, 1.0, RATIO)
                .finish(),
            Ok(())
        );
        assert_eq!(number(0.02), "0.02");
        assert_eq!(number(-1e300), "-1e300");
        assert_eq!(number(f64::NEG_INFINITY), "-inf");
        assert_eq!(number(3.3e-4), "3.3e-4");
    }
}
