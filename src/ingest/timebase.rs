//! Putting signals sampled on their own clocks onto one time base.

/// Linear interpolation of `(src_t, src_v)` at every `dst_t`; held beyond the source's ends.
/// Both time vectors must be increasing; the walk is a single merge pass.
pub fn interpolate(src_t: &[f64], src_v: &[f64], dst_t: &[f64]) -> Vec<f64> {
    let n = src_t.len();
    let mut out = Vec::with_capacity(dst_t.len());
    if n == 0 {
        out.resize(dst_t.len(), f64::NAN);
        return out;
    }
    let mut j = 0;
    for &t in dst_t {
        while j + 1 < n && src_t[j + 1] <= t {
            j += 1;
        }
        let v = if t <= src_t[0] {
            src_v[0]
        } else if j + 1 >= n {
            src_v[n - 1]
        } else {
            let f = (t - src_t[j]) / (src_t[j + 1] - src_t[j]);
            src_v[j] + f * (src_v[j + 1] - src_v[j])
        };
        out.push(v);
    }
    out
}

/// Zero-order hold: the latest source value at or before each `dst_t` (the first value before
/// the source starts). For binary signals, which must never be interpolated.
pub fn hold(src_t: &[f64], src_v: &[f64], dst_t: &[f64]) -> Vec<f64> {
    let n = src_t.len();
    let mut out = Vec::with_capacity(dst_t.len());
    if n == 0 {
        out.resize(dst_t.len(), f64::NAN);
        return out;
    }
    let mut j = 0;
    for &t in dst_t {
        while j + 1 < n && src_t[j + 1] <= t {
            j += 1;
        }
        out.push(src_v[j]);
    }
    out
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
}
