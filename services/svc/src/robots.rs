//! The robot profiles shipped in `deploy/robots/`, embedded: one copy of their text for every
//! program that reads them. The robot adapter parses them whole (`robot_adapter::profile`); the
//! CLI (`--robot-profile`) and the mock robot read single numbers with [`number`].

/// The shipped profiles, by robot name.
pub const BUILTIN: &[(&str, &str)] = &[
    ("spot", include_str!("../../../deploy/robots/spot.yaml")),
    ("go1", include_str!("../../../deploy/robots/go1.yaml")),
];

/// The text of the shipped profile of `robot`.
pub fn builtin(robot: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(r, _)| *r == robot).map(|(_, t)| *t)
}

/// The number at `path` (e.g. `["speed", "max_vel_x"]`) of the shipped profile of `robot`;
/// `None` for an unknown robot or a missing or non-numeric value.
pub fn number(robot: &str, path: &[&str]) -> Option<f64> {
    let v: serde_yaml::Value = serde_yaml::from_str(builtin(robot)?).ok()?;
    path.iter().try_fold(&v, |v, k| v.get(k))?.as_f64()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_of_the_shipped_profiles() {
        assert_eq!(number("spot", &["footprint_radius_m"]), Some(0.60));
        assert_eq!(number("go1", &["speed", "max_vel_x"]), Some(0.5));
        assert_eq!(number("go1", &["map", "inflation_margin_m"]), Some(0.10));
        assert_eq!(number("go1", &["speed", "nope"]), None);
        assert_eq!(number("atlas", &["speed", "max_vel_x"]), None);
        assert_eq!(number("go1", &["robot"]), None);
    }
}
