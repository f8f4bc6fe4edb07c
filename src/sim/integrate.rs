//! The integrator, kept apart from the models: classical fourth-order Runge–Kutta on a fixed step.

/// One RK4 step of `dy/dt = f(y)` over `dt`.
pub fn rk4<const N: usize>(f: impl Fn(&[f64; N]) -> [f64; N], y: &[f64; N], dt: f64) -> [f64; N] {
    let k1 = f(y);
    rk4_from(f, y, &k1, dt)
}

/// The same step when the derivative at `y` (k1) is already known, e.g. from logging it.
pub fn rk4_from<const N: usize>(
    f: impl Fn(&[f64; N]) -> [f64; N],
    y: &[f64; N],
    k1: &[f64; N],
    dt: f64,
) -> [f64; N] {
    let add = |a: &[f64; N], k: &[f64; N], h: f64| std::array::from_fn(|i| a[i] + h * k[i]);
    let k1 = *k1;
    let k2 = f(&add(y, &k1, 0.5 * dt));
    let k3 = f(&add(y, &k2, 0.5 * dt));
    let k4 = f(&add(y, &k3, dt));
    std::array::from_fn(|i| y[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

#[cfg(test)]
mod tests {
    use super::rk4;

    #[test]
    fn exponential_decay_to_fourth_order() {
        let mut y = [1.0];
        for _ in 0..100 {
            y = rk4(|y| [-y[0]], &y, 0.01);
        }
        assert!((y[0] - (-1.0f64).exp()).abs() < 1e-10);
    }
}
