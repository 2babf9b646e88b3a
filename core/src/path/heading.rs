//! Headings along a path: the poses a plan hands to a robot face along the path.

use crate::map::Pose2;

/// Headings along a sequence of positions: each pose faces the next position; the last keeps
/// `goal_yaw` (or the heading of the last segment when `None`). Zero-length segments take the
/// heading of the next non-zero one. Yaw is normalised to (−π, π].
pub fn orient(positions: &[(f64, f64)], goal_yaw: Option<f64>) -> Vec<Pose2> {
    let n = positions.len();
    let mut yaws = vec![f64::NAN; n];
    for i in 0..n.saturating_sub(1) {
        let (dx, dy) = (
            positions[i + 1].0 - positions[i].0,
            positions[i + 1].1 - positions[i].1,
        );
        if dx != 0.0 || dy != 0.0 {
            yaws[i] = dy.atan2(dx);
        }
    }
    let last_seg = yaws
        .iter()
        .rev()
        .copied()
        .find(|y| !y.is_nan())
        .unwrap_or(0.0);
    if n > 0 {
        yaws[n - 1] = goal_yaw.unwrap_or(last_seg);
    }
    for i in (0..n.saturating_sub(1)).rev() {
        if yaws[i].is_nan() {
            yaws[i] = yaws[i + 1];
        }
    }
    positions
        .iter()
        .zip(yaws)
        .map(|(&(x, y), yaw)| Pose2::new(x, y, normalize_angle(yaw)))
        .collect()
}

/// Wraps an angle to (−π, π].
pub fn normalize_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    let mut a = a % (2.0 * PI);
    if a <= -PI {
        a += 2.0 * PI;
    } else if a > PI {
        a -= 2.0 * PI;
    }
    a
}
