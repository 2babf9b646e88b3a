//! Localisation from a motion-capture system (PhaseSpace): rigid-body samples, the transform
//! from the tracking frame to the map frame, dropouts and staleness.
//!
//! The robot's heading is the direction of the rigid body's local **x axis** projected onto the
//! map's ground plane, so it does not depend on which body axis the tracker calls "up".

use std::time::{Duration, Instant};

use serde::Deserialize;
use vitastar_core::Pose2;

/// A unit quaternion (w, x, y, z), Hamilton convention as in ROS.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quat {
    pub w: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Quat {
    pub const IDENTITY: Quat = Quat {
        w: 1.0,
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };

    /// Rotation by `angle` radians about the unit axis `(ax, ay, az)`.
    pub fn from_axis_angle(ax: f64, ay: f64, az: f64, angle: f64) -> Quat {
        let (s, c) = (angle / 2.0).sin_cos();
        Quat {
            w: c,
            x: ax * s,
            y: ay * s,
            z: az * s,
        }
    }

    /// Rotation about +z (a heading).
    pub fn from_yaw(yaw: f64) -> Quat {
        Self::from_axis_angle(0.0, 0.0, 1.0, yaw)
    }

    /// Roll, pitch, yaw (radians) about fixed x, y, z, as ROS's `setRPY`: `Rz(yaw) Ry(pitch)
    /// Rx(roll)`.
    pub fn from_rpy(roll: f64, pitch: f64, yaw: f64) -> Quat {
        Self::from_axis_angle(0.0, 0.0, 1.0, yaw)
            * Self::from_axis_angle(0.0, 1.0, 0.0, pitch)
            * Self::from_axis_angle(1.0, 0.0, 0.0, roll)
    }

    /// The inverse of a unit quaternion.
    pub fn conj(self) -> Quat {
        Quat {
            w: self.w,
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }

    /// The quaternion scaled to unit norm; `None` when it is not finite or (nearly) zero.
    pub fn normalized(self) -> Option<Quat> {
        let n = (self.w * self.w + self.x * self.x + self.y * self.y + self.z * self.z).sqrt();
        if !n.is_finite() || n < 1e-6 {
            return None;
        }
        Some(Quat {
            w: self.w / n,
            x: self.x / n,
            y: self.y / n,
            z: self.z / n,
        })
    }

    /// Rotates a vector.
    pub fn rotate(self, v: [f64; 3]) -> [f64; 3] {
        let p = Quat {
            w: 0.0,
            x: v[0],
            y: v[1],
            z: v[2],
        };
        let r = self * p * self.conj();
        [r.x, r.y, r.z]
    }

    /// Yaw of a rotation (ZYX convention): the heading of the rotated x axis in the x-y plane.
    pub fn yaw(self) -> f64 {
        (2.0 * (self.w * self.z + self.x * self.y))
            .atan2(1.0 - 2.0 * (self.y * self.y + self.z * self.z))
    }
}

impl std::ops::Mul for Quat {
    type Output = Quat;

    /// Hamilton product `self ⊗ o` (apply `o` first, then `self`).
    fn mul(self, o: Quat) -> Quat {
        Quat {
            w: self.w * o.w - self.x * o.x - self.y * o.y - self.z * o.z,
            x: self.w * o.x + self.x * o.w + self.y * o.z - self.z * o.y,
            y: self.w * o.y - self.x * o.z + self.y * o.w + self.z * o.x,
            z: self.w * o.z + self.x * o.y - self.y * o.x + self.z * o.w,
        }
    }
}

/// A 3D pose: position and orientation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose3 {
    pub position: [f64; 3],
    pub orientation: Quat,
}

impl Pose3 {
    /// A planar pose on the ground plane (z = 0, rotation about z only).
    pub fn planar(p: Pose2) -> Pose3 {
        Pose3 {
            position: [p.x, p.y, 0.0],
            orientation: Quat::from_yaw(p.yaw),
        }
    }

    /// `self · o`: the pose `o`, given in `self`'s frame, in the frame `self` is given in.
    pub fn compose(self, o: Pose3) -> Pose3 {
        let d = self.orientation.rotate(o.position);
        Pose3 {
            position: [
                self.position[0] + d[0],
                self.position[1] + d[1],
                self.position[2] + d[2],
            ],
            orientation: self.orientation * o.orientation,
        }
    }

    /// The inverse transform (the orientation must be a unit quaternion).
    pub fn inverse(self) -> Pose3 {
        let q = self.orientation.conj();
        let p = q.rotate(self.position);
        Pose3 {
            position: [-p[0], -p[1], -p[2]],
            orientation: q,
        }
    }
}

/// The `map → odom` transform that makes `map → base` the motion-capture pose `map_base`, given
/// the robot's own `odom → base` (its odometry): `T_map_odom = T_map_base · T_odom_base⁻¹`.
/// As amcl does, `map → base` is planar (on the ground plane, heading only) and `odom → base`
/// is taken whole, so a tilt the odometry reports stays in `odom → base`. `None` when
/// `odom_base` is not finite or its quaternion is not a rotation.
pub fn map_to_odom(map_base: Pose2, odom_base: Pose3) -> Option<Pose3> {
    if !odom_base.position.iter().all(|v| v.is_finite()) {
        return None;
    }
    let q = odom_base.orientation.normalized()?;
    let odom_base = Pose3 {
        position: odom_base.position,
        orientation: q,
    };
    Some(Pose3::planar(map_base).compose(odom_base.inverse()))
}

/// Axis convention of the tracking frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axes {
    /// x forward, y left, z up: ROS (REP 103). No change.
    ZUp,
    /// y up, x and z on the floor (PhaseSpace's native frame): rotated +90° about x, so that
    /// `(x, y, z)_map = (x, -z, y)_tracking`. This is a proper rotation (determinant +1): a body
    /// turning counter-clockwise seen from above turns counter-clockwise in the map as well.
    YUp,
}

/// Pose of the robot base in the tracker's (rigid body's) frame after the axis change: the
/// tracker→base mount offset. Position in metres, orientation from roll, pitch, yaw in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mount {
    pub position: [f64; 3],
    pub orientation: Quat,
}

impl Mount {
    /// The tracker sits on the base's origin with the base's axes.
    pub const NONE: Mount = Mount {
        position: [0.0; 3],
        orientation: Quat::IDENTITY,
    };
}

/// Tracking frame → map frame: unit scale, axis change, then a planar offset; and the tracker →
/// base mount offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MocapTransform {
    pub axes: Axes,
    /// Metres per tracking unit (0.001 for millimetres).
    pub scale: f64,
    /// Position of the (axis-changed) tracking origin in the map frame, metres.
    pub offset: [f64; 3],
    /// Rotation of the (axis-changed) tracking frame about the map's z axis, radians.
    pub offset_yaw: f64,
    /// Where the robot base is relative to the tracked rigid body.
    pub mount: Mount,
}

impl MocapTransform {
    pub const IDENTITY: MocapTransform = MocapTransform {
        axes: Axes::ZUp,
        scale: 1.0,
        offset: [0.0; 3],
        offset_yaw: 0.0,
        mount: Mount::NONE,
    };

    /// The tracker's pose in the map frame. With `y_up` the change of basis `C` (+90° about x)
    /// is applied to the position (`C p`) and to the orientation (`C q C⁻¹`), so the body's own
    /// axes are expressed in REP 103 as well: a level rigid body with the tracking system's
    /// identity orientation is level with identity orientation in the map.
    pub fn apply(&self, raw: Pose3) -> Result<Pose3, SampleError> {
        if !raw.position.iter().all(|v| v.is_finite()) {
            return Err(SampleError::NotFinite);
        }
        let q = raw
            .orientation
            .normalized()
            .ok_or(SampleError::BadOrientation)?;
        let p = raw.position.map(|v| v * self.scale);
        let (p, q) = match self.axes {
            Axes::ZUp => (p, q),
            Axes::YUp => {
                let c = Quat::from_axis_angle(1.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2);
                (c.rotate(p), c * q * c.conj())
            }
        };
        let o = Quat::from_yaw(self.offset_yaw);
        let p = o.rotate(p);
        Ok(Pose3 {
            position: [
                p[0] + self.offset[0],
                p[1] + self.offset[1],
                p[2] + self.offset[2],
            ],
            orientation: o * q,
        })
    }

    /// The robot base's pose in the map frame: the tracker's pose composed with the mount
    /// offset (`T_map_base = T_map_tracker · T_tracker_base`).
    pub fn base_pose(&self, raw: Pose3) -> Result<Pose3, SampleError> {
        let t = self.apply(raw)?;
        let d = t.orientation.rotate(self.mount.position);
        Ok(Pose3 {
            position: [
                t.position[0] + d[0],
                t.position[1] + d[1],
                t.position[2] + d[2],
            ],
            orientation: t.orientation * self.mount.orientation,
        })
    }

    /// The planar pose of the base in the map frame: position x, y and the heading of the base's
    /// x axis.
    pub fn to_map_pose2(&self, raw: Pose3) -> Result<Pose2, SampleError> {
        let p = self.base_pose(raw)?;
        let fwd = p.orientation.rotate([1.0, 0.0, 0.0]);
        if fwd[0].hypot(fwd[1]) < 1e-3 {
            return Err(SampleError::BodyAxisVertical);
        }
        Ok(Pose2::new(
            p.position[0],
            p.position[1],
            fwd[1].atan2(fwd[0]),
        ))
    }
}

/// Why one sample gives no pose.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SampleError {
    #[error("rigid body {id} is not in the message")]
    RigidMissing { id: u32 },
    #[error("rigid body {id} dropped out (condition {cond})")]
    Dropout { id: u32, cond: f32 },
    #[error("position is not finite")]
    NotFinite,
    #[error("orientation quaternion is zero or not finite")]
    BadOrientation,
    #[error("the body's x axis points straight up or down: no heading")]
    BodyAxisVertical,
    #[error("message stamp is {ahead_s:.3} s in the future (clock skew bound {limit_s:.3} s)")]
    StampInFuture { ahead_s: f64, limit_s: f64 },
    #[error("message stamp is {age_s:.3} s old (limit {limit_s:.3} s)")]
    StampTooOld { age_s: f64, limit_s: f64 },
}

/// When a sample was taken, as an [`Instant`] of this process. `arrival` is when the message
/// arrived; `stamp_age_s` is arrival wall-clock time minus the message's own stamp (`None` for
/// messages without a stamp, or with a zero stamp: the arrival time is used).
///
/// A stamp up to `max_skew_s` in the future is taken as the arrival time (the clocks of the
/// tracking host and this host differ by that much at most); further ahead the sample is
/// refused. A stamp older than `stale_after` is refused (it would be stale on arrival).
pub fn sample_time(
    arrival: Instant,
    stamp_age_s: Option<f64>,
    max_skew_s: f64,
    stale_after: Duration,
) -> Result<Instant, SampleError> {
    let Some(age) = stamp_age_s else {
        return Ok(arrival);
    };
    if !age.is_finite() || age < -max_skew_s {
        return Err(SampleError::StampInFuture {
            ahead_s: -age,
            limit_s: max_skew_s,
        });
    }
    if age <= 0.0 {
        return Ok(arrival);
    }
    let limit = stale_after.as_secs_f64();
    if age > limit {
        return Err(SampleError::StampTooOld {
            age_s: age,
            limit_s: limit,
        });
    }
    Ok(arrival
        .checked_sub(Duration::from_secs_f64(age))
        .unwrap_or(arrival))
}

/// One rigid body of a `phasespace_msgs/Rigids` message (raw tracking-frame values).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidSample {
    pub id: u32,
    pub cond: f32,
    pub position: [f64; 3],
    /// (w, x, y, z)
    pub orientation: Quat,
}

/// The pose of rigid body `id` among `rigids`: a condition ≤ 0 (or not a number) is a dropout.
pub fn select_rigid(rigids: &[RigidSample], id: u32) -> Result<Pose3, SampleError> {
    let r = rigids
        .iter()
        .find(|r| r.id == id)
        .ok_or(SampleError::RigidMissing { id })?;
    if r.cond.is_nan() || r.cond <= 0.0 {
        return Err(SampleError::Dropout { id, cond: r.cond });
    }
    Ok(Pose3 {
        position: r.position,
        orientation: r.orientation,
    })
}

/// Why there is no usable robot pose right now.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LocalisationError {
    #[error("no pose received yet")]
    NoPose,
    #[error("localisation is stale: last good pose {age_s:.2} s ago (limit {limit_s:.2} s)")]
    Stale { age_s: f64, limit_s: f64 },
}

/// Keeps the last good pose and says whether it is still fresh.
#[derive(Clone, Debug)]
pub struct PoseTracker {
    stale_after: Duration,
    last: Option<(Pose2, Instant)>,
    /// Samples that gave no pose (dropouts, bad values), for logs.
    pub rejected: u64,
    pub accepted: u64,
    /// The last rejection, for logs and status messages.
    pub last_error: Option<SampleError>,
}

impl PoseTracker {
    pub fn new(stale_after: Duration) -> Self {
        Self {
            stale_after,
            last: None,
            rejected: 0,
            accepted: 0,
            last_error: None,
        }
    }

    /// The staleness limit.
    pub fn stale_after(&self) -> Duration {
        self.stale_after
    }

    /// Records one sample taken at `at` (see [`sample_time`]). A rejected sample leaves the last
    /// good pose as it was: it ages and turns stale after the timeout. A sample older than the
    /// last good one (out of order) is counted but does not replace it.
    pub fn update(&mut self, sample: Result<Pose2, SampleError>, at: Instant) {
        match sample {
            Ok(p) => {
                if self.last.is_none_or(|(_, t)| at >= t) {
                    self.last = Some((p, at));
                }
                self.accepted += 1;
            }
            Err(e) => {
                self.rejected += 1;
                self.last_error = Some(e);
            }
        }
    }

    /// The pose when it is fresh at `now`.
    pub fn current(&self, now: Instant) -> Result<Pose2, LocalisationError> {
        let (p, at) = self.last.ok_or(LocalisationError::NoPose)?;
        let age = now.saturating_duration_since(at);
        if age > self.stale_after {
            return Err(LocalisationError::Stale {
                age_s: age.as_secs_f64(),
                limit_s: self.stale_after.as_secs_f64(),
            });
        }
        Ok(p)
    }

    /// The last good pose however old it is.
    pub fn last(&self) -> Option<(Pose2, Instant)> {
        self.last
    }
}

#[cfg(test)]
mod tests;
