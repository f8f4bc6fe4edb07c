//! CC blocks: the conversion of a channel's raw values to physical ones.
//!
//! Read: identity (`cc_type` 0), linear (1: `phys = P2 · raw + P1`), rational (2:
//! `(P1 x² + P2 x + P3) / (P4 x² + P5 x + P6)`), value-to-value tables with interpolation (4:
//! linear between the keys, held at the first and last value outside them) and without (5: the
//! value of the nearest key, the lower one on a tie). Each is evaluated as asammdf evaluates it,
//! so that both read the same numbers from a file. Algebraic formulas (3), range tables (6) and
//! the conversions to text (7–11) are refused: [`Conversion::numeric`] says why, and the reader
//! skips such a channel with a note (or fails, when the mapping file asks for it).

/// A CC block as the file gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct Conversion {
    /// Byte offset of the CC block.
    pub offset: u64,
    /// `cc_type`.
    pub cc_type: u8,
    /// `cc_val`: the parameters (or table entries).
    pub values: Vec<f64>,
    /// `cc_md_unit`: the unit of the physical values (empty: none given).
    pub unit: String,
    /// `cc_tx_name` (empty: none given).
    pub name: String,
}

/// A conversion brakeval evaluates.
#[derive(Debug, Clone, PartialEq)]
pub enum Numeric {
    /// Raw values are physical values.
    Identity,
    /// `a · raw + b`.
    Linear {
        /// The factor (`P2`).
        a: f64,
        /// The offset (`P1`).
        b: f64,
    },
    /// `(P1 x² + P2 x + P3) / (P4 x² + P5 x + P6)`.
    Rational([f64; 6]),
    /// A value-to-value table, keys increasing: with interpolation between the keys, or the value of
    /// the nearest key.
    Table {
        /// The raw keys, increasing.
        keys: Vec<f64>,
        /// The physical value of each key.
        values: Vec<f64>,
        /// Interpolate between keys (`cc_type` 4) or take the nearest key's value (5).
        interpolate: bool,
    },
}

/// What each `cc_type` is, for messages.
pub fn type_name(cc_type: u8) -> &'static str {
    match cc_type {
        0 => "identity",
        1 => "linear",
        2 => "rational",
        3 => "algebraic (a formula)",
        4 => "value-to-value table with interpolation",
        5 => "value-to-value table without interpolation",
        6 => "value-range-to-value table",
        7 => "value-to-text table",
        8 => "value-range-to-text table",
        9 => "text-to-value table",
        10 => "text-to-text table",
        11 => "bitfield-to-text table",
        _ => "unknown",
    }
}

impl Conversion {
    /// The conversion as brakeval evaluates it, or why it cannot.
    pub fn numeric(&self) -> Result<Numeric, String> {
        let v = &self.values;
        let here = format!("the CC block at byte offset {}", self.offset);
        let count = |n: usize| -> Result<(), String> {
            if v.len() < n {
                return Err(format!(
                    "{here}: a {} conversion needs {n} parameters, the block gives {}; the file is damaged",
                    type_name(self.cc_type),
                    v.len()
                ));
            }
            Ok(())
        };
        match self.cc_type {
            0 => Ok(Numeric::Identity),
            1 => {
                count(2)?;
                Ok(Numeric::Linear { a: v[1], b: v[0] })
            }
            2 => {
                count(6)?;
                let p = [v[0], v[1], v[2], v[3], v[4], v[5]];
                Ok(Numeric::Rational(p))
            }
            4 | 5 => {
                if v.len() < 2 || v.len() % 2 != 0 {
                    return Err(format!(
                        "{here}: a {} needs pairs of key and value, the block gives {} numbers; the file is damaged",
                        type_name(self.cc_type),
                        v.len()
                    ));
                }
                let keys: Vec<f64> = v.iter().step_by(2).copied().collect();
                let values: Vec<f64> = v.iter().skip(1).step_by(2).copied().collect();
                if let Some(i) = keys.windows(2).position(|w| !(w[0] <= w[1])) {
                    return Err(format!(
                        "{here}: the keys of its {} do not increase (key {} is {}, key {} is {}); the file is damaged",
                        type_name(self.cc_type),
                        i,
                        keys[i],
                        i + 1,
                        keys[i + 1]
                    ));
                }
                Ok(Numeric::Table { keys, values, interpolate: self.cc_type == 4 })
            }
            t => Err(format!(
                "{here} is a {} conversion (cc_type {t}), which brakeval does not evaluate (it reads identity, linear, rational and value-to-value tables)",
                type_name(t)
            )),
        }
    }
}

impl Numeric {
    /// Convert raw values in place.
    pub fn apply(&self, values: &mut [f64]) {
        match self {
            Numeric::Identity => {}
            Numeric::Linear { a, b } => {
                let (a, b) = (*a, *b);
                if (a, b) == (1.0, 0.0) {
                    return;
                }
                // As asammdf: the product, then the offset when there is one.
                if b == 0.0 {
                    values.iter_mut().for_each(|x| *x *= a);
                } else {
                    values.iter_mut().for_each(|x| *x = *x * a + b);
                }
            }
            Numeric::Rational([p1, p2, p3, p4, p5, p6]) => {
                let (p1, p2, p3, p4, p5, p6) = (*p1, *p2, *p3, *p4, *p5, *p6);
                // asammdf's shortcuts for the two linear forms, then the general formula.
                if (p1, p3, p4, p5) == (0.0, 0.0, 0.0, 0.0) {
                    if p2 != p6 {
                        let f = p2 / p6;
                        values.iter_mut().for_each(|x| *x *= f);
                    }
                } else if (p2, p3, p4, p6) == (0.0, 0.0, 0.0, 0.0) {
                    if p1 != p5 {
                        let f = p1 / p5;
                        values.iter_mut().for_each(|x| *x *= f);
                    }
                } else {
                    values.iter_mut().for_each(|x| {
                        let r = *x;
                        *x = (p1 * (r * r) + p2 * r + p3) / (p4 * (r * r) + p5 * r + p6);
                    });
                }
            }
            Numeric::Table {
                keys,
                values: phys,
                interpolate: true,
            } => {
                values.iter_mut().for_each(|x| *x = interp(*x, keys, phys));
            }
            Numeric::Table {
                keys,
                values: phys,
                interpolate: false,
            } => {
                values.iter_mut().for_each(|x| *x = nearest(*x, keys, phys));
            }
        }
    }
}

/// numpy's `interp`: linear between the keys, the end values outside them.
fn interp(x: f64, keys: &[f64], phys: &[f64]) -> f64 {
    if x.is_nan() {
        return x;
    }
    let n = keys.len();
    if x <= keys[0] {
        return phys[0];
    }
    if x >= keys[n - 1] {
        return phys[n - 1];
    }
    // The first key above x: keys[j - 1] <= x < keys[j].
    let j = keys.partition_point(|&k| k <= x);
    let (x0, x1, y0, y1) = (keys[j - 1], keys[j], phys[j - 1], phys[j]);
    if x1 == x0 {
        return y1;
    }
    let slope = (y1 - y0) / (x1 - x0);
    slope * (x - x0) + y0
}

/// asammdf's table without interpolation: the value of the nearer of the two keys around x (the
/// lower on a tie), the end values outside them.
fn nearest(x: f64, keys: &[f64], phys: &[f64]) -> f64 {
    if x.is_nan() {
        return x;
    }
    let n = keys.len();
    // numpy's searchsorted (side left): the first key >= x.
    let upper = keys.partition_point(|&k| k < x).min(n - 1);
    let lower = upper.saturating_sub(1);
    if (x - keys[upper]).abs() >= (x - keys[lower]).abs() {
        phys[lower]
    } else {
        phys[upper]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn conv(cc_type: u8, values: &[f64]) -> Numeric {
        Conversion {
            offset: 0,
            cc_type,
            values: values.to_vec(),
            unit: String::new(),
            name: String::new(),
        }
        .numeric()
        .unwrap()
    }

    fn apply(n: &Numeric, raw: &[f64]) -> Vec<f64> {
        let mut v = raw.to_vec();
        n.apply(&mut v);
        v
    }

    #[test]
    fn evaluates_the_numeric_conversions() {
        assert_eq!(
            apply(&conv(1, &[5.0, 0.1]), &[0.0, 10.0]),
            [5.0, 10.0 * 0.1 + 5.0]
        );
        // (x + 3) / (0.5 x + 4) at 2: 5 / 5.
        assert_eq!(
            apply(&conv(2, &[0.0, 1.0, 3.0, 0.0, 0.5, 4.0]), &[2.0]),
            [1.0]
        );
        assert_eq!(
            apply(&conv(2, &[0.0, 2.0, 0.0, 0.0, 0.0, 4.0]), &[3.0]),
            [1.5]
        );
        let tabi = conv(4, &[0.0, 0.0, 100.0, 50.0, 255.0, 60.0]);
        assert_eq!(
            apply(&tabi, &[-1.0, 0.0, 50.0, 100.0, 177.5, 300.0]),
            [0.0, 0.0, 25.0, 50.0, 55.0, 60.0]
        );
        let tab = conv(5, &[10.0, 1.0, 100.0, 2.0, 200.0, 3.0]);
        assert_eq!(
            apply(&tab, &[0.0, 10.0, 55.0, 56.0, 150.0, 151.0, 999.0]),
            [1.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0]
        );
    }

    #[test]
    fn refuses_what_it_does_not_evaluate() {
        let refuse = |cc_type: u8, values: &[f64]| {
            Conversion {
                offset: 77,
                cc_type,
                values: values.to_vec(),
                unit: String::new(),
                name: String::new(),
            }
            .numeric()
            .unwrap_err()
        };
        assert!(refuse(3, &[]).contains("algebraic"), "{}", refuse(3, &[]));
        assert!(refuse(7, &[1.0]).contains("value-to-text"));
        assert!(refuse(42, &[]).contains("cc_type 42"));
        assert!(refuse(1, &[1.0]).contains("byte offset 77"));
        assert!(refuse(4, &[1.0, 2.0, 0.0, 3.0]).contains("do not increase"));
        assert!(refuse(5, &[1.0, 2.0, 3.0]).contains("pairs"));
    }
}
