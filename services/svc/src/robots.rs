//! The robot profiles shipped in `deploy/robots/`, embedded: one copy of their text for every
//! program that reads them. The robot adapter parses them whole (`robot_adapter::profile`); the
//! CLI (`--robot-profile`) and the mock robot read single numbers with [`number`], and the
//! costmap radii of a robot with [`shipped_costmap_params`] (the rule: [`costmap_params`]).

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

/// The costmap parameters of a robot (the profiles' `map.cost_model: costmap`, the one rule for
/// every reader of a profile): inscribed radius half the footprint's width (metres), inflation
/// radius the footprint's circumscribed radius plus the margin (metres), the profile's cost
/// scaling factor (per metre), and ROS `global_planner`'s step costs (neutral cost 50, cost
/// factor 3). Checked: a profile whose half width exceeds its inflation radius, or with a
/// negative or non-finite number, is an error naming the parameter.
pub fn costmap_params(
    footprint_width_m: f64,
    footprint_radius_m: f64,
    inflation_margin_m: f64,
    cost_scaling_factor: f64,
) -> Result<vitastar_proto::CostmapParams, String> {
    let p = vitastar_proto::CostmapParams {
        inscribed_radius_m: footprint_width_m / 2.0,
        inflation_radius_m: footprint_radius_m + inflation_margin_m,
        cost_scaling_factor,
        ..Default::default()
    };
    p.validate().map_err(|e| e.message)?;
    Ok(p)
}

/// [`costmap_params`] of the shipped profile of `robot`; `None` for an unknown robot.
pub fn shipped_costmap_params(robot: &str) -> Option<vitastar_proto::CostmapParams> {
    costmap_params(
        number(robot, &["footprint_width_m"])?,
        number(robot, &["footprint_radius_m"])?,
        number(robot, &["map", "inflation_margin_m"])?,
        number(robot, &["map", "cost_scaling_factor"])?,
    )
    .ok()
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

    #[test]
    fn costmap_radii_of_the_shipped_profiles() {
        let spot = shipped_costmap_params("spot").unwrap();
        assert_eq!(spot.inscribed_radius_m, 0.25);
        assert!((spot.inflation_radius_m - 0.70).abs() < 1e-12);
        assert_eq!(
            (
                spot.cost_scaling_factor,
                spot.neutral_cost,
                spot.cost_factor
            ),
            (10.0, 50, 3.0)
        );
        let go1 = shipped_costmap_params("go1").unwrap();
        assert_eq!(go1.inscribed_radius_m, 0.14);
        assert!((go1.inflation_radius_m - 0.46).abs() < 1e-12);
        assert_eq!(shipped_costmap_params("atlas"), None);
        // Bad numbers are errors that name the parameter.
        assert_eq!(
            costmap_params(2.0, 0.6, 0.1, 10.0).unwrap_err(),
            "inscribed_radius_m (1 m) must not be larger than inflation_radius_m (0.7 m)"
        );
        assert!(
            costmap_params(0.5, 0.6, 0.1, f64::NAN)
                .unwrap_err()
                .starts_with("cost_scaling_factor must be")
        );
    }
}
