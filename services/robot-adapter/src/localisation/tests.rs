//! Unit tests of the localisation drivers: units, axes, mount offsets, staleness.

use super::*;
use std::f64::consts::{FRAC_PI_2, PI};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

fn yaw_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(2.0 * PI);
    d.min(2.0 * PI - d)
}

/// `map → odom` composed with the odometry's `odom → base` gives the motion-capture pose,
/// for a tilted, drifted odometry; bad odometry gives none.
#[test]
fn map_to_odom_composes_with_odometry_to_the_mocap_pose() {
    let map_base = Pose2::new(2.5, -1.0, 2.8);
    let odom_base = Pose3 {
        position: [0.7, 0.3, 0.05],
        orientation: Quat::from_rpy(0.02, -0.03, -1.1),
    };
    let map_odom = map_to_odom(map_base, odom_base).unwrap();
    let back = map_odom.compose(odom_base);
    assert!(
        close(back.position[0], 2.5) && close(back.position[1], -1.0),
        "{back:?}"
    );
    assert!(back.position[2].abs() < 1e-9, "{back:?}");
    let want = Quat::from_yaw(2.8);
    let q = back.orientation;
    let dot = q.w * want.w + q.x * want.x + q.y * want.y + q.z * want.z;
    assert!(close(dot.abs(), 1.0), "{q:?}");
    // Identity odometry: map → odom is the mocap pose itself.
    let p = map_to_odom(
        map_base,
        Pose3 {
            position: [0.0; 3],
            orientation: Quat::IDENTITY,
        },
    )
    .unwrap();
    assert!(close(p.position[0], 2.5) && close(p.orientation.yaw(), 2.8));
    let bad = Pose3 {
        position: [f64::NAN, 0.0, 0.0],
        orientation: Quat::IDENTITY,
    };
    assert_eq!(map_to_odom(map_base, bad), None);
    let zero = Pose3 {
        position: [0.0; 3],
        orientation: Quat {
            w: 0.0,
            x: 0.0,
            y: 0.0,
            z: 0.0,
        },
    };
    assert_eq!(map_to_odom(map_base, zero), None);
}

#[test]
fn z_up_identity_keeps_position_and_heading() {
    let raw = Pose3 {
        position: [1.0, 2.0, 0.3],
        orientation: Quat::from_yaw(0.7),
    };
    let p = MocapTransform::IDENTITY.to_map_pose2(raw).unwrap();
    assert!(
        close(p.x, 1.0) && close(p.y, 2.0) && close(p.yaw, 0.7),
        "{p:?}"
    );
}

#[test]
fn y_up_positions_map_to_x_minus_z() {
    let t = MocapTransform {
        axes: Axes::YUp,
        ..MocapTransform::IDENTITY
    };
    let p = t
        .apply(Pose3 {
            position: [1.0, 2.0, 3.0],
            orientation: Quat::IDENTITY,
        })
        .unwrap();
    let [x, y, z] = p.position;
    assert!(
        close(x, 1.0) && close(y, -3.0) && close(z, 2.0),
        "{:?}",
        p.position
    );
}

/// Handedness: a rigid body turned by a known +θ about the tracking frame's up axis must
/// turn by +θ (counter-clockwise seen from above) in the map, for both conventions.
#[test]
fn a_known_rotation_about_up_keeps_its_sense() {
    for theta in [0.3, FRAC_PI_2, 2.5, -1.2] {
        let z_up = MocapTransform::IDENTITY
            .to_map_pose2(Pose3 {
                position: [0.0; 3],
                orientation: Quat::from_axis_angle(0.0, 0.0, 1.0, theta),
            })
            .unwrap();
        assert!(
            yaw_diff(z_up.yaw, theta) < 1e-9,
            "z_up {theta}: {}",
            z_up.yaw
        );
        let t = MocapTransform {
            axes: Axes::YUp,
            ..MocapTransform::IDENTITY
        };
        let y_up = t
            .to_map_pose2(Pose3 {
                position: [0.0; 3],
                orientation: Quat::from_axis_angle(0.0, 1.0, 0.0, theta),
            })
            .unwrap();
        assert!(
            yaw_diff(y_up.yaw, theta) < 1e-9,
            "y_up {theta}: {}",
            y_up.yaw
        );
    }
    // The axis swap (x, z, y) some drivers use is a reflection: the same physical turn comes
    // out with the opposite sign, which is why it is not offered.
    let q = Quat::from_axis_angle(0.0, 1.0, 0.0, 0.5);
    let fwd = q.rotate([1.0, 0.0, 0.0]);
    let swapped_yaw = fwd[2].atan2(fwd[0]); // (x, z) of the tracking frame taken as (x, y)
    assert!(yaw_diff(swapped_yaw, -0.5) < 1e-9);
}

#[test]
fn walking_in_a_y_up_frame_moves_the_robot_in_the_map_plane() {
    // The robot walks along tracking -z (which is map +y) while facing that way.
    let t = MocapTransform {
        axes: Axes::YUp,
        scale: 0.001,
        offset: [10.0, 20.0, 0.0],
        offset_yaw: 0.0,
        mount: Mount::NONE,
    };
    let facing = Quat::from_axis_angle(0.0, 1.0, 0.0, FRAC_PI_2); // x turned towards -z
    let p = t
        .to_map_pose2(Pose3 {
            position: [0.0, 500.0, -2000.0],
            orientation: facing,
        })
        .unwrap();
    assert!(close(p.x, 10.0) && close(p.y, 22.0), "{p:?}");
    assert!(yaw_diff(p.yaw, FRAC_PI_2) < 1e-9, "{p:?}");
}

#[test]
fn offset_rotates_then_translates() {
    let t = MocapTransform {
        axes: Axes::ZUp,
        scale: 1.0,
        offset: [1.0, 0.0, 0.0],
        offset_yaw: FRAC_PI_2,
        mount: Mount::NONE,
    };
    let p = t
        .to_map_pose2(Pose3 {
            position: [2.0, 0.0, 0.0],
            orientation: Quat::IDENTITY,
        })
        .unwrap();
    assert!(
        close(p.x, 1.0) && close(p.y, 2.0) && close(p.yaw, FRAC_PI_2),
        "{p:?}"
    );
}

#[test]
fn non_unit_quaternions_are_normalised_and_bad_ones_refused() {
    let q = Quat::from_yaw(1.0);
    let scaled = Quat {
        w: q.w * 3.0,
        x: 0.0,
        y: 0.0,
        z: q.z * 3.0,
    };
    let p = MocapTransform::IDENTITY
        .to_map_pose2(Pose3 {
            position: [0.0; 3],
            orientation: scaled,
        })
        .unwrap();
    assert!(close(p.yaw, 1.0));
    let zero = Quat {
        w: 0.0,
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };
    assert_eq!(
        MocapTransform::IDENTITY.to_map_pose2(Pose3 {
            position: [0.0; 3],
            orientation: zero
        }),
        Err(SampleError::BadOrientation)
    );
    let nan = Pose3 {
        position: [f64::NAN, 0.0, 0.0],
        orientation: Quat::IDENTITY,
    };
    assert_eq!(
        MocapTransform::IDENTITY.to_map_pose2(nan),
        Err(SampleError::NotFinite)
    );
    let up = Quat::from_axis_angle(0.0, 1.0, 0.0, -FRAC_PI_2); // body x straight up
    assert_eq!(
        MocapTransform::IDENTITY.to_map_pose2(Pose3 {
            position: [0.0; 3],
            orientation: up
        }),
        Err(SampleError::BodyAxisVertical)
    );
}

/// The y-up orientation is changed by conjugation: a level body keeps identity, and a
/// body pitched about its own left axis stays pitched about its left (+y) axis in the map.
#[test]
fn y_up_orientation_is_a_change_of_basis() {
    let t = MocapTransform {
        axes: Axes::YUp,
        ..MocapTransform::IDENTITY
    };
    let level = t
        .apply(Pose3 {
            position: [0.0; 3],
            orientation: Quat::IDENTITY,
        })
        .unwrap();
    let q = level.orientation;
    assert!(close(q.w.abs(), 1.0), "{q:?}");
    // Tracking "left" is -z (map +y); a rotation about it is a pitch in the map.
    let pitched = t
        .apply(Pose3 {
            position: [0.0; 3],
            orientation: Quat::from_axis_angle(0.0, 0.0, -1.0, 0.4),
        })
        .unwrap()
        .orientation;
    let want = Quat::from_axis_angle(0.0, 1.0, 0.0, 0.4);
    for (a, b) in [
        (pitched.w, want.w),
        (pitched.x, want.x),
        (pitched.y, want.y),
        (pitched.z, want.z),
    ] {
        assert!(close(a, b), "{pitched:?} vs {want:?}");
    }
}

/// The mount offset is applied in the tracker's frame after the axis change: a tracker
/// 0.2 m behind the base's origin and turned by 0.5 rad, on a robot facing +y.
#[test]
fn mount_offset_moves_and_turns_the_base() {
    let mount = Mount {
        position: [0.2, 0.0, -0.3],
        orientation: Quat::from_rpy(0.0, 0.0, -0.5),
    };
    let t = MocapTransform {
        mount,
        ..MocapTransform::IDENTITY
    };
    // Tracker at (1, 1, 0.3) with heading pi/2 + 0.5: the base is 0.2 m ahead along the
    // tracker's x axis and faces pi/2.
    let p = t
        .to_map_pose2(Pose3 {
            position: [1.0, 1.0, 0.3],
            orientation: Quat::from_yaw(FRAC_PI_2 + 0.5),
        })
        .unwrap();
    let h = FRAC_PI_2 + 0.5;
    assert!(
        close(p.x, 1.0 + 0.2 * h.cos()) && close(p.y, 1.0 + 0.2 * h.sin()),
        "{p:?}"
    );
    assert!(yaw_diff(p.yaw, FRAC_PI_2) < 1e-9, "{p:?}");
    let q = Quat::from_rpy(0.1, -0.2, 0.3);
    let r = Quat::from_yaw(0.3)
        * Quat::from_axis_angle(0.0, 1.0, 0.0, -0.2)
        * Quat::from_axis_angle(1.0, 0.0, 0.0, 0.1);
    assert!(close(q.w, r.w) && close(q.x, r.x) && close(q.y, r.y) && close(q.z, r.z));
}

#[test]
fn sample_time_uses_the_stamp_within_the_skew_bound() {
    let t0 = Instant::now() + Duration::from_secs(10);
    let stale = Duration::from_millis(500);
    assert_eq!(sample_time(t0, None, 0.1, stale), Ok(t0));
    assert_eq!(
        sample_time(t0, Some(0.2), 0.1, stale),
        Ok(t0 - Duration::from_millis(200))
    );
    assert_eq!(sample_time(t0, Some(-0.05), 0.1, stale), Ok(t0));
    assert_eq!(
        sample_time(t0, Some(-0.5), 0.1, stale),
        Err(SampleError::StampInFuture {
            ahead_s: 0.5,
            limit_s: 0.1
        })
    );
    let e = sample_time(t0, Some(2.0), 0.1, stale).unwrap_err();
    assert_eq!(
        e.to_string(),
        "message stamp is 2.000 s old (limit 0.500 s)"
    );
    // A sample 0.4 s old on arrival is stale 0.1 s later.
    let mut tr = PoseTracker::new(stale);
    let at = sample_time(t0, Some(0.4), 0.1, stale).unwrap();
    tr.update(Ok(Pose2::new(1.0, 0.0, 0.0)), at);
    assert!(tr.current(t0 + Duration::from_millis(50)).is_ok());
    assert!(matches!(
        tr.current(t0 + Duration::from_millis(150)),
        Err(LocalisationError::Stale { .. })
    ));
    // An older sample arriving later does not replace the newer pose.
    tr.update(
        Ok(Pose2::new(9.0, 0.0, 0.0)),
        at - Duration::from_millis(100),
    );
    assert_eq!(tr.current(t0).unwrap().x, 1.0);
}

#[test]
fn rigid_selection_and_dropouts() {
    let r = |id, cond| RigidSample {
        id,
        cond,
        position: [id as f64, 0.0, 0.0],
        orientation: Quat::IDENTITY,
    };
    let msg = [r(1, 1.0), r(2, 0.0), r(3, -1.0), r(4, f32::NAN)];
    assert_eq!(select_rigid(&msg, 1).unwrap().position[0], 1.0);
    assert_eq!(
        select_rigid(&msg, 2),
        Err(SampleError::Dropout { id: 2, cond: 0.0 })
    );
    assert_eq!(
        select_rigid(&msg, 3),
        Err(SampleError::Dropout { id: 3, cond: -1.0 })
    );
    assert!(matches!(
        select_rigid(&msg, 4),
        Err(SampleError::Dropout { id: 4, .. })
    ));
    assert_eq!(
        select_rigid(&msg, 9),
        Err(SampleError::RigidMissing { id: 9 })
    );
}

#[test]
fn tracker_goes_stale_after_the_timeout_and_dropouts_do_not_refresh_it() {
    let t0 = Instant::now();
    let ms = Duration::from_millis;
    let mut tr = PoseTracker::new(ms(500));
    assert_eq!(tr.current(t0), Err(LocalisationError::NoPose));
    tr.update(Ok(Pose2::new(1.0, 2.0, 0.0)), t0);
    assert_eq!(tr.current(t0 + ms(500)).unwrap(), Pose2::new(1.0, 2.0, 0.0));
    tr.update(
        Err(SampleError::Dropout { id: 1, cond: -1.0 }),
        t0 + ms(400),
    );
    match tr.current(t0 + ms(600)) {
        Err(LocalisationError::Stale { age_s, limit_s }) => {
            assert!((age_s - 0.6).abs() < 1e-9 && (limit_s - 0.5).abs() < 1e-9)
        }
        other => panic!("expected stale, got {other:?}"),
    }
    tr.update(Ok(Pose2::new(1.5, 2.0, 0.0)), t0 + ms(700));
    assert_eq!(tr.current(t0 + ms(800)).unwrap().x, 1.5);
    assert_eq!((tr.accepted, tr.rejected), (2, 1));
}
