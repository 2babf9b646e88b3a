//! ROS 1 message types, generated at build time from the field-only definitions vendored in
//! `ros_msgs/` (no ROS installation needed to build). Their md5 sums are pinned in the tests
//! below: a wrong or empty definition would make real ROS peers silently drop our connections.

rosrust::rosmsg_include!(
    std_msgs / Header,
    std_msgs / Empty,
    geometry_msgs / PoseStamped,
    geometry_msgs / PoseWithCovarianceStamped,
    geometry_msgs / TransformStamped,
    geometry_msgs / Twist,
    nav_msgs / Path,
    nav_msgs / OccupancyGrid,
    nav_msgs / GetPlan,
    map_msgs / OccupancyGridUpdate,
    move_base_msgs / MoveBaseActionGoal,
    move_base_msgs / MoveBaseActionResult,
    move_base_msgs / MoveBaseActionFeedback,
    actionlib_msgs / GoalID,
    actionlib_msgs / GoalStatusArray,
    tf2_msgs / TFMessage,
    phasespace / Rigids,
    phasespace_msgs / Rigids
);

/// Every ROS type the adapter speaks, with the md5 sum rosrust computed from the vendored
/// definition (for checks against a ROS installation: `rosmsg md5 <type>`).
pub fn md5_table() -> Vec<(&'static str, String)> {
    use rosrust::Message;
    vec![
        ("std_msgs/Header", std_msgs::Header::md5sum()),
        ("std_msgs/Empty", std_msgs::Empty::md5sum()),
        (
            "geometry_msgs/PoseStamped",
            geometry_msgs::PoseStamped::md5sum(),
        ),
        (
            "geometry_msgs/PoseWithCovarianceStamped",
            geometry_msgs::PoseWithCovarianceStamped::md5sum(),
        ),
        (
            "geometry_msgs/TransformStamped",
            geometry_msgs::TransformStamped::md5sum(),
        ),
        ("geometry_msgs/Twist", geometry_msgs::Twist::md5sum()),
        ("nav_msgs/Path", nav_msgs::Path::md5sum()),
        ("nav_msgs/OccupancyGrid", nav_msgs::OccupancyGrid::md5sum()),
        (
            "map_msgs/OccupancyGridUpdate",
            map_msgs::OccupancyGridUpdate::md5sum(),
        ),
        (
            "move_base_msgs/MoveBaseActionGoal",
            move_base_msgs::MoveBaseActionGoal::md5sum(),
        ),
        (
            "move_base_msgs/MoveBaseActionResult",
            move_base_msgs::MoveBaseActionResult::md5sum(),
        ),
        (
            "move_base_msgs/MoveBaseActionFeedback",
            move_base_msgs::MoveBaseActionFeedback::md5sum(),
        ),
        ("actionlib_msgs/GoalID", actionlib_msgs::GoalID::md5sum()),
        (
            "actionlib_msgs/GoalStatusArray",
            actionlib_msgs::GoalStatusArray::md5sum(),
        ),
        ("tf2_msgs/TFMessage", tf2_msgs::TFMessage::md5sum()),
    ]
}

/// Every ROS service type the adapter serves, with the md5 sum rosrust computed from the
/// vendored definition (`rossrv md5 <type>`).
pub fn srv_md5_table() -> Vec<(&'static str, String)> {
    use rosrust::Message;
    vec![("nav_msgs/GetPlan", nav_msgs::GetPlan::md5sum())]
}

/// The md5 sum rosrust computed for one of the adapter's types (those of [`md5_table`] and the
/// two PhaseSpace `Rigids`, which no Debian package ships); `None` for other types.
pub fn md5_of(ty: &str) -> Option<String> {
    use rosrust::Message;
    match ty {
        "phasespace/Rigids" => Some(phasespace::Rigids::md5sum()),
        "phasespace_msgs/Rigids" => Some(phasespace_msgs::Rigids::md5sum()),
        _ => md5_table()
            .into_iter()
            .find(|(t, _)| *t == ty)
            .map(|(_, m)| m),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rosrust::Message;

    /// md5 sums as printed by `rosmsg md5` of Debian bookworm's ROS (identical to Noetic).
    #[test]
    fn md5_sums_match_ros() {
        let cases: &[(&str, String, &str)] = &[
            (
                "std_msgs/Header",
                std_msgs::Header::md5sum(),
                "2176decaecbce78abc3b96ef049fabed",
            ),
            (
                "geometry_msgs/PoseStamped",
                geometry_msgs::PoseStamped::md5sum(),
                "d3812c3cbc69362b77dc0b19b345f8f5",
            ),
            (
                "geometry_msgs/PoseWithCovarianceStamped",
                geometry_msgs::PoseWithCovarianceStamped::md5sum(),
                "953b798c0f514ff060a53a3498ce6246",
            ),
            (
                "geometry_msgs/TransformStamped",
                geometry_msgs::TransformStamped::md5sum(),
                "b5764a33bfeb3588febc2682852579b0",
            ),
            (
                "geometry_msgs/Twist",
                geometry_msgs::Twist::md5sum(),
                "9f195f881246fdfa2798d1d3eebca84a",
            ),
            (
                "nav_msgs/Path",
                nav_msgs::Path::md5sum(),
                "6227e2b7e9cce15051f669a5e197bbf7",
            ),
            (
                "nav_msgs/OccupancyGrid",
                nav_msgs::OccupancyGrid::md5sum(),
                "3381f2d731d4076ec5c71b0759edbe4e",
            ),
            (
                "map_msgs/OccupancyGridUpdate",
                map_msgs::OccupancyGridUpdate::md5sum(),
                "b295be292b335c34718bd939deebe1c9",
            ),
            (
                "move_base_msgs/MoveBaseActionGoal",
                move_base_msgs::MoveBaseActionGoal::md5sum(),
                "660d6895a1b9a16dce51fbdd9a64a56b",
            ),
            (
                "move_base_msgs/MoveBaseActionResult",
                move_base_msgs::MoveBaseActionResult::md5sum(),
                "1eb06eeff08fa7ea874431638cb52332",
            ),
            (
                "move_base_msgs/MoveBaseActionFeedback",
                move_base_msgs::MoveBaseActionFeedback::md5sum(),
                "7d1870ff6e0decea702b943b5af0b42e",
            ),
            (
                "actionlib_msgs/GoalID",
                actionlib_msgs::GoalID::md5sum(),
                "302881f31927c1df708a2dbab0e80ee8",
            ),
            (
                "actionlib_msgs/GoalStatusArray",
                actionlib_msgs::GoalStatusArray::md5sum(),
                "8b2b82f13216d0a8ea88bd3af735e619",
            ),
            (
                "tf2_msgs/TFMessage",
                tf2_msgs::TFMessage::md5sum(),
                "94810edda583a504dfda3829e70d7eec",
            ),
            (
                "std_msgs/Empty",
                std_msgs::Empty::md5sum(),
                "d41d8cd98f00b204e9800998ecf8427e",
            ),
        ];
        for (name, got, want) in cases {
            assert_eq!(got, want, "md5 of {name}");
        }
        assert_eq!(
            srv_md5_table(),
            vec![(
                "nav_msgs/GetPlan",
                "421c8ea4d21c6c9db7054b4bbdf1e024".to_string()
            )]
        );
    }

    /// The PhaseSpace messages have no Debian package. Their sums are pinned against the
    /// values the vendors' own generated code carries (`phasespace/Rigids`: the psnode package's
    /// generated message code; `phasespace_msgs/Rigids`: the header-bearing driver's), and
    /// the rospy tests compute them again with genpy from the vendors' field lists
    /// (tests/ros/phasespace_defs.py). The two `Rigid` lists are the same, so are their sums;
    /// the type names differ, and rosrust refuses a peer whose type name differs.
    #[test]
    fn phasespace_md5_sums() {
        assert_eq!(phasespace::Rigid::md5sum(), PHASESPACE_RIGID_MD5);
        assert_eq!(phasespace::Rigids::md5sum(), PHASESPACE_SDK_RIGIDS_MD5);
        assert_eq!(phasespace::Rigids::msg_type(), "phasespace/Rigids");
        assert_eq!(phasespace_msgs::Rigid::md5sum(), PHASESPACE_RIGID_MD5);
        assert_eq!(
            phasespace_msgs::Rigids::md5sum(),
            PHASESPACE_MSGS_RIGIDS_MD5
        );
        assert_eq!(
            phasespace_msgs::Rigids::msg_type(),
            "phasespace_msgs/Rigids"
        );
    }

    const PHASESPACE_RIGID_MD5: &str = "38b7ebb6b44ca41939e6c9ef2ebb6326";
    const PHASESPACE_SDK_RIGIDS_MD5: &str = "a8f3dae161da20e992e073ef65cea8a4";
    const PHASESPACE_MSGS_RIGIDS_MD5: &str = "1db17ace582e60bc2646dffe29b31add";
}
