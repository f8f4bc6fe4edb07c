//! Putting signals sampled on their own clocks onto one time base. NaN source samples (a message
//! that lacked the field) are skipped, without copying the source.

/// Walks the valid (non-NaN) source samples in step with increasing destination times.
struct ValidWalk<'a> {
    src_t: &'a [f64],
    src_v: &'a [f64],
    /// The latest valid sample at or before the current time (or the first valid one).
    at: usize,
    /// The valid sample after `at`, if any.
    next: Option<usize>,
}

impl<'a> ValidWalk<'a> {
    fn new(src_t: &'a [f64], src_v: &'a [f64]) -> Option<Self> {
        let first = src_v.iter().position(|v| !v.is_nan())?;
        let mut walk = ValidWalk { src_t, src_v, at: first, next: None };
        walk.next = walk.valid_from(first + 1);
        Some(walk)
    }

    fn valid_from(&self, k: usize) -> Option<usize> {
        (k..self.src_v.len()).find(|&i| !self.src_v[i].is_nan())
    }

    fn advance_to(&mut self, t: f64) {
        while let Some(n) = self.next {
            if self.src_t[n] > t {
                break;
            }
            self.at = n;
            self.next = self.valid_from(n + 1);
        }
    }
}

/// Linear interpolation of `(src_t, src_v)` at every `dst_t`; held beyond the source's ends.
/// Both time vectors must be increasing; the walk is a single merge pass.
pub fn interpolate(src_t: &[f64], src_v: &[f64], dst_t: &[f64]) -> Vec<f64> {
    let Some(mut walk) = ValidWalk::new(src_t, src_v) else {
        return vec![f64::NAN; dst_t.len()];
    };
    dst_t
        .iter()
        .map(|&t| {
            walk.advance_to(t);
            let (i, v_i) = (walk.at, src_v[walk.at]);
            match walk.next {
                Some(n) if t > src_t[i] => v_i + (t - src_t[i]) / (src_t[n] - src_t[i]) * (src_v[n] - v_i),
                _ => v_i,
            }
        })
        .collect()
}

/// Zero-order hold: the latest source value at or before each `dst_t` (the first value before
/// the source starts). For binary signals, which must never be interpolated.
pub fn hold(src_t: &[f64], src_v: &[f64], dst_t: &[f64]) -> Vec<f64> {
    let Some(mut walk) = ValidWalk::new(src_t, src_v) else {
        return vec![f64::NAN; dst_t.len()];
    };
    dst_t
        .iter()
        .map(|&t| {
            walk.advance_to(t);
            src_v[walk.at]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_holds() {
        let src_t = [0.0, 1.0, 2.0];
        let src_v = [0.0, 10.0, 20.0];
        let dst = [-1.0, 0.5, 1.0, 1.25, 3.0];
        assert_eq!(interpolate(&src_t, &src_v, &dst), vec![0.0, 5.0, 10.0, 12.5, 20.0]);
        assert_eq!(hold(&src_t, &src_v, &dst), vec![0.0, 0.0, 10.0, 10.0, 20.0]);
    }

    #[test]
    fn skips_missing_samples() {
        let src_t = [0.0, 1.0, 2.0, 3.0];
        let src_v = [f64::NAN, 10.0, f64::NAN, 30.0];
        let dst = [0.0, 1.5, 2.0, 4.0];
        assert_eq!(interpolate(&src_t, &src_v, &dst), vec![10.0, 15.0, 20.0, 30.0]);
        assert_eq!(hold(&src_t, &src_v, &dst), vec![10.0, 10.0, 10.0, 30.0]);
        assert!(interpolate(&src_t, &[f64::NAN; 4], &dst).iter().all(|v| v.is_nan()));
    }
}
