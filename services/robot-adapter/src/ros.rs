//! The rosrust node: the only module that talks to ROS. Everything it receives becomes an
//! [`Event`] on a channel; everything the adapter sends goes through [`RosLink`].
//!
//! The master may be down when the adapter starts, or go away and come back (a new master knows
//! nothing of earlier registrations). [`RosSupervisor`] connects when the master is reachable,
//! and checks every second that the master still lists our registrations.
//!
//! Master restarts: TCPROS connections between nodes survive a master restart, but nodes do
//! not register again by themselves (rospy and roscpp do not), so a move_base that was running
//! is unknown to the new master and would never find a publisher created anew. The adapter
//! therefore keeps every publisher and subscriber (and their links) and renews their
//! registrations through the master API itself (`registerPublisher`, `registerSubscriber`);
//! for each subscription it then tells its own slave API (`publisherUpdate`) the publishers it
//! is connected to plus those the new master knows, so links are added, never dropped. Only
//! the `GetPlan` service is created anew (service clients look it up at each call).

use std::net::{TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tracing::{debug, error, info, warn};
use vitastar_core::Pose2;

use crate::adapter::{Event, RosLink};
use crate::convert;
use crate::localisation::Pose3;
use crate::makeplan::{self, PlanFn};
use crate::mapconv;
use crate::msg::{
    actionlib_msgs, geometry_msgs, map_msgs, move_base_msgs, nav_msgs, phasespace, phasespace_msgs,
    std_msgs, tf2_msgs,
};
use crate::profile::{Driver, Profile};

/// Where events go (a tokio unbounded sender works from rosrust's callback threads).
pub type EventSender = tokio::sync::mpsc::UnboundedSender<(Event, Instant)>;

/// The publishers, subscribers and service of the node.
struct Registrations {
    path: rosrust::Publisher<nav_msgs::Path>,
    goal: rosrust::Publisher<move_base_msgs::MoveBaseActionGoal>,
    cancel: rosrust::Publisher<actionlib_msgs::GoalID>,
    pose: Option<rosrust::Publisher<geometry_msgs::PoseWithCovarianceStamped>>,
    /// `/tf`, for `map → odom` (absent when `localisation.map_odom_tf` is off).
    tf: Option<rosrust::Publisher<tf2_msgs::TFMessage>>,
    /// `topics.cmd_vel`, for the zero twist (absent when `execution.zero_twist_on_stop` is off).
    cmd_vel: Option<rosrust::Publisher<geometry_msgs::Twist>>,
    /// `nav_msgs/GetPlan` on `topics.make_plan`.
    make_plan: Option<rosrust::Service>,
    /// Every published topic with its type, for renewing the registrations.
    published: Vec<(String, String)>,
    /// Every subscription with its topic and type.
    subs: Vec<(String, String, rosrust::Subscriber)>,
}

/// The transform topic (`tf2_msgs/TFMessage`), as tf2 and amcl use it.
pub const TF_TOPIC: &str = "/tf";

/// How far ahead of now `map → odom` is stamped, seconds: amcl's default `transform_tolerance`,
/// so that tf lookups of the latest odometry find a transform valid at that time.
pub const MAP_ODOM_POST_DATE_S: f64 = 0.1;

/// This host's wall clock as ROS time (the adapter does not follow `/use_sim_time`).
fn wall_time() -> rosrust::Time {
    rosrust::Time::from_nanos(vitastar_proto::now_ns() as i64)
}

/// One call of the ROS master or slave XML-RPC API (`[code, statusMessage, value]`): the
/// value when the code is 1, else the status message.
fn master_api(
    uri: &str,
    method: &str,
    params: Vec<xml_rpc::Value>,
) -> Result<xml_rpc::Value, String> {
    let url = xml_rpc::Url::parse(uri).map_err(|e| format!("bad URI `{uri}`: {e}"))?;
    let reply = xml_rpc::call_value(&url, method, params)
        .map_err(|e| format!("{uri}: {e}"))?
        .map_err(|f| format!("{uri}: fault {}: {}", f.code, f.message))?;
    let mut v = reply;
    // The answer is one array `[code, statusMessage, value]`, possibly wrapped.
    while let [xml_rpc::Value::Array(inner)] = v.as_slice() {
        v = inner.clone();
    }
    match v.as_slice() {
        [xml_rpc::Value::Int(1), _, value] => Ok(value.clone()),
        [xml_rpc::Value::Int(code), xml_rpc::Value::String(msg), _] => {
            Err(format!("code {code}: {msg}"))
        }
        other => Err(format!("unexpected answer {other:?}")),
    }
}

/// A connected rosrust node.
pub struct RosNode {
    ros: rosrust::api::Ros,
    profile: Profile,
    tx: EventSender,
    planner: Option<PlanFn>,
    regs: Option<Registrations>,
    last_path: Option<Vec<Pose2>>,
}

/// A ROS error as the text the adapter's events carry.
fn error_text(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// True when a TCP connection to the master's host and port can be opened (checked before a
/// node is created, because rosrust leaks a server thread for every failed attempt).
pub fn master_reachable(uri: &str) -> bool {
    let hostport = uri
        .trim_start_matches("http://")
        .trim_start_matches("https://")
        .trim_end_matches('/');
    let Ok(addrs) = hostport.to_socket_addrs() else {
        return false;
    };
    addrs
        .into_iter()
        .any(|a| TcpStream::connect_timeout(&a, Duration::from_millis(300)).is_ok())
}

/// The master URI rosrust will use (`ROS_MASTER_URI`, default `http://localhost:11311/`).
pub fn master_uri() -> String {
    std::env::var("ROS_MASTER_URI").unwrap_or_else(|_| "http://localhost:11311/".into())
}

impl RosNode {
    /// Creates the node and registers every topic.
    /// `planner` answers `nav_msgs/GetPlan` requests (none: the service is not offered).
    pub fn connect(
        name: &str,
        profile: &Profile,
        tx: EventSender,
        planner: Option<PlanFn>,
    ) -> Result<Self, String> {
        let ros =
            rosrust::api::Ros::new(name).map_err(|e| format!("cannot create the ROS node: {e}"))?;
        let mut node = Self {
            ros,
            profile: profile.clone(),
            tx,
            planner,
            regs: None,
            last_path: None,
        };
        node.register()?;
        Ok(node)
    }

    /// The node's resolved name (e.g. `/robot_adapter`).
    pub fn name(&self) -> &str {
        self.ros.name()
    }

    fn register(&mut self) -> Result<(), String> {
        let p = self.profile.clone();
        let mb = p.topics.move_base.trim_end_matches('/').to_string();
        let mut published = Vec::new();
        let mut path = self.advertise::<nav_msgs::Path>(&p.topics.plan, 1, &mut published)?;
        path.set_latching(true);
        let goal = self.advertise(&format!("{mb}/goal"), 10, &mut published)?;
        let cancel = self.advertise(&format!("{mb}/cancel"), 10, &mut published)?;
        let pose = if p.topics.pose_out.is_empty() {
            None
        } else {
            Some(self.advertise(&p.topics.pose_out, 10, &mut published)?)
        };
        let tf = if p.localisation.map_odom_tf {
            Some(self.advertise(TF_TOPIC, 100, &mut published)?)
        } else {
            None
        };
        let cmd_vel = if p.execution.zero_twist_on_stop {
            Some(self.advertise(&p.topics.cmd_vel, 1, &mut published)?)
        } else {
            None
        };
        let mut subs = Vec::new();
        let map_frame = p.frames.map.clone();
        if p.localisation.map_odom_tf {
            // The robot's odometry, `odom → base`, for `map → odom`.
            let tx = self.tx.clone();
            let odom = p.frames.odom.trim_start_matches('/').to_string();
            let base = p.frames.base.trim_start_matches('/').to_string();
            self.subscribe::<tf2_msgs::TFMessage, _>(TF_TOPIC, 16, &mut subs, move |m| {
                if let Some((pose, _)) = convert::tf_lookup(&m, &odom, &base) {
                    let _ = tx.send((Event::OdomBase(pose), Instant::now()));
                }
            })?;
        }
        {
            let tx = self.tx.clone();
            let frame = map_frame.clone();
            self.subscribe::<geometry_msgs::PoseStamped, _>(
                &p.topics.goal,
                10,
                &mut subs,
                move |m| {
                    let _ = tx.send((
                        Event::RosGoal(convert::goal_from_ros(&m, &frame)),
                        Instant::now(),
                    ));
                },
            )?;
        }
        if !p.topics.cancel.is_empty() {
            let tx = self.tx.clone();
            self.subscribe::<std_msgs::Empty, _>(&p.topics.cancel, 10, &mut subs, move |_| {
                let _ = tx.send((Event::RosCancel, Instant::now()));
            })?;
        }
        {
            let tx = self.tx.clone();
            self.subscribe::<move_base_msgs::MoveBaseActionResult, _>(
                &format!("{mb}/result"),
                10,
                &mut subs,
                move |m| {
                    let ev = Event::MoveBaseResult {
                        id: m.status.goal_id.id.clone(),
                        status: m.status.status,
                        text: m.status.text.clone(),
                    };
                    let _ = tx.send((ev, Instant::now()));
                },
            )?;
        }
        {
            let tx = self.tx.clone();
            self.subscribe::<actionlib_msgs::GoalStatusArray, _>(
                &format!("{mb}/status"),
                4,
                &mut subs,
                move |m| {
                    let goals = m
                        .status_list
                        .iter()
                        .map(|s| (s.goal_id.id.clone(), s.status))
                        .collect();
                    let _ = tx.send((Event::MoveBaseStatus(goals), Instant::now()));
                },
            )?;
        }
        self.subscribe::<move_base_msgs::MoveBaseActionFeedback, _>(
            &format!("{mb}/feedback"),
            1,
            &mut subs,
            |m| {
                let p = &m.feedback.base_position.pose.position;
                tracing::trace!(id = %m.status.goal_id.id, x = p.x, y = p.y, "move_base feedback");
            },
        )?;
        if p.map.source == crate::profile::MapSource::Costmap {
            self.subscribe_costmap(&p.topics.costmap, &map_frame, &mut subs)?;
        } else {
            let tx = self.tx.clone();
            let frame = map_frame.clone();
            self.subscribe::<nav_msgs::OccupancyGrid, _>(&p.topics.map, 1, &mut subs, move |m| {
                let _ = tx.send((Event::RosMap(mapconv::from_ros(&m, &frame)), Instant::now()));
            })?;
        }
        self.subscribe_localisation(&mut subs)?;
        let make_plan = self.make_plan_service()?;
        self.regs = Some(Registrations {
            path,
            goal,
            cancel,
            pose,
            tf,
            cmd_vel,
            make_plan,
            published,
            subs,
        });
        Ok(())
    }

    /// A publisher on `topic`, noted in `published` for renewals.
    fn advertise<T: rosrust::Message>(
        &self,
        topic: &str,
        queue: usize,
        published: &mut Vec<(String, String)>,
    ) -> Result<rosrust::Publisher<T>, String> {
        let p = self.ros.publish::<T>(topic, queue).map_err(error_text)?;
        published.push((topic.to_string(), T::msg_type()));
        Ok(p)
    }

    /// A subscription to `topic`, noted in `subs` for renewals.
    fn subscribe<T: rosrust::Message, F: Fn(T) + Send + 'static>(
        &self,
        topic: &str,
        queue: usize,
        subs: &mut Vec<(String, String, rosrust::Subscriber)>,
        callback: F,
    ) -> Result<(), String> {
        let s = self
            .ros
            .subscribe::<T, _>(topic, queue, callback)
            .map_err(error_text)?;
        subs.push((topic.to_string(), T::msg_type(), s));
        Ok(())
    }

    /// move_base's global costmap (`map.source: costmap`): the full `nav_msgs/OccupancyGrid` on
    /// `topic` and its `map_msgs/OccupancyGridUpdate`s on `<topic>_updates`, merged into the
    /// last full grid; each full grid, and each update that changes a cell, goes on as a ROS
    /// map (converted to costs by [`mapconv::MapPrep`]).
    fn subscribe_costmap(
        &self,
        topic: &str,
        map_frame: &str,
        subs: &mut Vec<(String, String, rosrust::Subscriber)>,
    ) -> Result<(), String> {
        let last: Arc<Mutex<Option<nav_msgs::OccupancyGrid>>> = Default::default();
        {
            let (tx, frame, last) = (self.tx.clone(), map_frame.to_string(), last.clone());
            self.subscribe::<nav_msgs::OccupancyGrid, _>(topic, 1, subs, move |m| {
                let ev = Event::RosMap(mapconv::from_ros(&m, &frame));
                *last.lock().unwrap() = Some(m);
                let _ = tx.send((ev, Instant::now()));
            })?;
        }
        let (tx, frame) = (self.tx.clone(), map_frame.to_string());
        let updates = format!("{topic}_updates");
        info!(%topic, %updates, "planning on move_base's global costmap");
        self.subscribe::<map_msgs::OccupancyGridUpdate, _>(&updates, 16, subs, move |u| {
            let mut last = last.lock().unwrap();
            let Some(grid) = last.as_mut() else {
                tracing::debug!("{}", mapconv::UpdateError::NoCostmap);
                return;
            };
            match mapconv::apply_update(grid, &u) {
                Ok(true) => {
                    let ev = Event::RosMap(mapconv::from_ros(grid, &frame));
                    let _ = tx.send((ev, Instant::now()));
                }
                Ok(false) => {}
                Err(e) => warn!("costmap update refused: {e}"),
            }
        })
    }

    /// The `nav_msgs/GetPlan` service on `topics.make_plan` (none without a planner or a name).
    fn make_plan_service(&self) -> Result<Option<rosrust::Service>, String> {
        let p = &self.profile;
        let (Some(planner), false) = (&self.planner, p.topics.make_plan.is_empty()) else {
            return Ok(None);
        };
        let planner = planner.clone();
        let profile = p.clone();
        self.ros
            .service::<nav_msgs::GetPlan, _>(&p.topics.make_plan, move |req| {
                let r = makeplan::serve(req, &profile, &planner, wall_time());
                match &r {
                    Ok(res) => info!(poses = res.plan.poses.len(), "GetPlan answered"),
                    Err(e) => warn!("GetPlan refused: {e}"),
                }
                r
            })
            .map(Some)
            .map_err(error_text)
    }

    /// Renews every registration with a restarted master, keeping all links (module doc,
    /// "Master restarts").
    fn renew(&mut self) -> Result<(), String> {
        let caller = self.ros.name().to_string();
        let api = self.ros.uri().to_string();
        let master = master_uri();
        let regs = self.regs.as_mut().ok_or("not registered")?;
        let s = |v: &str| xml_rpc::Value::String(v.to_string());
        for (topic, ty) in &regs.published {
            master_api(
                &master,
                "registerPublisher",
                vec![s(&caller), s(topic), s(ty), s(&api)],
            )
            .map_err(|e| format!("registerPublisher {topic}: {e}"))?;
        }
        for (topic, ty, sub) in &regs.subs {
            let known = master_api(
                &master,
                "registerSubscriber",
                vec![s(&caller), s(topic), s(ty), s(&api)],
            )
            .map_err(|e| format!("registerSubscriber {topic}: {e}"))?;
            let mut publishers: std::collections::BTreeSet<String> =
                sub.publisher_uris().into_iter().collect();
            if let xml_rpc::Value::Array(list) = known {
                publishers.extend(list.into_iter().filter_map(|v| match v {
                    xml_rpc::Value::String(u) => Some(u),
                    _ => None,
                }));
            }
            let list = publishers.iter().map(|u| s(u)).collect();
            master_api(
                &api,
                "publisherUpdate",
                vec![s("/master"), s(topic), xml_rpc::Value::Array(list)],
            )
            .map_err(|e| format!("publisherUpdate {topic} to this node: {e}"))?;
        }
        // The old service's unregistration goes to a master that never knew it: harmless.
        regs.make_plan = None;
        let make_plan = self.make_plan_service()?;
        if let Some(regs) = self.regs.as_mut() {
            regs.make_plan = make_plan;
        }
        if let Some(last) = self.last_path.clone() {
            // A subscriber that reconnected after the restart gets the plan.
            let _ = self.publish_path(&last);
        }
        Ok(())
    }

    /// The motion-capture subscription of the profile's driver. Stamps are compared with this
    /// host's wall clock (`vitastar_proto::now_ns`) when the message arrives.
    fn subscribe_localisation(
        &self,
        subs: &mut Vec<(String, String, rosrust::Subscriber)>,
    ) -> Result<(), String> {
        let l = &self.profile.localisation;
        let topic = l.topic(&self.profile.robot);
        info!(driver = l.driver.name(), %topic, ty = l.driver.ros_type(), "localisation");
        let tx = self.tx.clone();
        let now_ns = vitastar_proto::now_ns;
        let sub = match l.driver {
            Driver::PhasespaceSdk => {
                self.ros
                    .subscribe::<phasespace::Rigids, _>(&topic, 4, move |m| {
                        let ev = Event::Rigids {
                            rigids: convert::sdk_rigids(&m),
                            stamp_age_s: None,
                        };
                        let _ = tx.send((ev, Instant::now()));
                    })
            }
            Driver::PhasespaceMsgs => {
                self.ros
                    .subscribe::<phasespace_msgs::Rigids, _>(&topic, 4, move |m| {
                        let ev = Event::Rigids {
                            rigids: convert::rigids(&m),
                            stamp_age_s: convert::stamp_age_s(m.header.stamp, now_ns()),
                        };
                        let _ = tx.send((ev, Instant::now()));
                    })
            }
            Driver::PoseStamped => {
                self.ros
                    .subscribe::<geometry_msgs::PoseStamped, _>(&topic, 4, move |m| {
                        let ev = Event::TrackerPose {
                            pose: convert::pose3(&m),
                            stamp_age_s: convert::stamp_age_s(m.header.stamp, now_ns()),
                        };
                        let _ = tx.send((ev, Instant::now()));
                    })
            }
            Driver::Tf => {
                let (parent, child) = l.tf_frames();
                self.ros
                    .subscribe::<tf2_msgs::TFMessage, _>(&topic, 16, move |m| {
                        if let Some((pose, stamp)) = convert::tf_lookup(&m, &parent, &child) {
                            let ev = Event::TrackerPose {
                                pose,
                                stamp_age_s: convert::stamp_age_s(stamp, now_ns()),
                            };
                            let _ = tx.send((ev, Instant::now()));
                        }
                    })
            }
        };
        subs.push((
            topic,
            l.driver.ros_type().to_string(),
            sub.map_err(error_text)?,
        ));
        Ok(())
    }

    /// True while the master is reachable and lists our plan publisher.
    fn registered(&self) -> Result<bool, String> {
        let state = self.ros.state().map_err(error_text)?;
        let me = self.ros.name();
        Ok(state
            .publishers
            .iter()
            .any(|t| t.name == self.profile.topics.plan && t.connections.iter().any(|c| c == me)))
    }

    fn regs(&self) -> Result<&Registrations, String> {
        self.regs
            .as_ref()
            .ok_or_else(|| "not registered with the ROS master".to_string())
    }
}

impl RosLink for RosNode {
    fn publish_path(&mut self, path: &[Pose2]) -> Result<(), String> {
        self.last_path = Some(path.to_vec());
        let msg = convert::path_msg(&self.profile.frames.map, path, self.ros.now());
        self.regs()?.path.send(msg).map_err(error_text)
    }

    fn send_goal(&mut self, id: &str, pose: Pose2) -> Result<(), String> {
        let regs = self.regs()?;
        if regs.goal.subscriber_count() == 0 {
            return Err(format!(
                "no move_base action server is connected to {}/goal",
                self.profile.topics.move_base.trim_end_matches('/')
            ));
        }
        let msg = convert::action_goal(id, &self.profile.frames.map, pose, self.ros.now());
        regs.goal.send(msg).map_err(error_text)
    }

    fn cancel_goal(&mut self, id: &str) -> Result<(), String> {
        self.regs()?
            .cancel
            .send(convert::cancel(id))
            .map_err(error_text)
    }

    fn publish_pose(&mut self, pose: Pose2) -> Result<(), String> {
        let stamp = self.ros.now();
        match &self.regs()?.pose {
            Some(p) => p
                .send(convert::pose_with_covariance(
                    &self.profile.frames.map,
                    pose,
                    stamp,
                ))
                .map_err(error_text),
            None => Ok(()),
        }
    }

    fn publish_map_odom(&mut self, map_odom: Pose3) -> Result<(), String> {
        self.send_map_odom(map_odom)
    }

    fn publish_zero_twist(&mut self) -> Result<(), String> {
        match &self.regs()?.cmd_vel {
            Some(p) => p.send(convert::zero_twist()).map_err(error_text),
            None => Ok(()),
        }
    }
}

impl RosNode {
    fn send_map_odom(&mut self, map_odom: Pose3) -> Result<(), String> {
        let f = &self.profile.frames;
        let now = self.ros.now();
        let stamp = rosrust::Time::from_nanos(now.nanos() + (MAP_ODOM_POST_DATE_S * 1e9) as i64);
        let msg = convert::tf_message(&f.map, &f.odom, map_odom, stamp);
        match &self.regs()?.tf {
            Some(p) => p.send(msg).map_err(error_text),
            None => Ok(()),
        }
    }
}

/// The node, or nothing while the master has not been reached yet.
#[derive(Clone, Default)]
pub struct SharedRos(pub Arc<Mutex<Option<RosNode>>>);

impl RosLink for SharedRos {
    fn publish_path(&mut self, path: &[Pose2]) -> Result<(), String> {
        self.with(|n| n.publish_path(path))
    }
    fn send_goal(&mut self, id: &str, pose: Pose2) -> Result<(), String> {
        self.with(|n| n.send_goal(id, pose))
    }
    fn cancel_goal(&mut self, id: &str) -> Result<(), String> {
        self.with(|n| n.cancel_goal(id))
    }
    fn publish_pose(&mut self, pose: Pose2) -> Result<(), String> {
        self.with(|n| n.publish_pose(pose))
    }
    fn publish_map_odom(&mut self, map_odom: Pose3) -> Result<(), String> {
        self.with(|n| n.publish_map_odom(map_odom))
    }
    fn publish_zero_twist(&mut self) -> Result<(), String> {
        self.with(|n| n.publish_zero_twist())
    }
}

impl SharedRos {
    fn with<T>(&self, f: impl FnOnce(&mut RosNode) -> Result<T, String>) -> Result<T, String> {
        let mut g = self
            .0
            .lock()
            .map_err(|_| "ROS node lock poisoned".to_string())?;
        match g.as_mut() {
            Some(n) => f(n),
            None => Err(format!(
                "not connected to the ROS master at {}",
                master_uri()
            )),
        }
    }
}

/// Keeps the node connected and registered; runs on its own thread until `stop` is set.
pub struct RosSupervisor {
    pub node_name: String,
    pub profile: Profile,
    pub tx: EventSender,
    pub shared: SharedRos,
    pub stop: Arc<AtomicBool>,
    pub period: Duration,
    /// Answers `nav_msgs/GetPlan` (none: the service is not offered).
    pub planner: Option<PlanFn>,
}

impl RosSupervisor {
    pub fn run(self) {
        let uri = master_uri();
        let mut reachable = true; // log the first failure
        while !self.stop.load(Ordering::Relaxed) {
            self.step(&uri, &mut reachable);
            let until = Instant::now() + self.period;
            while Instant::now() < until && !self.stop.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(50));
            }
        }
        // Unregister cleanly on shutdown (best effort).
        if let Ok(mut g) = self.shared.0.lock() {
            g.take();
        }
    }

    fn step(&self, uri: &str, reachable: &mut bool) {
        let connected = self.shared.0.lock().map(|g| g.is_some()).unwrap_or(false);
        if !connected {
            if !master_reachable(uri) {
                if *reachable {
                    warn!(%uri, "ROS master unreachable; retrying every {:?}", self.period);
                    *reachable = false;
                }
                return;
            }
            match RosNode::connect(
                &self.node_name,
                &self.profile,
                self.tx.clone(),
                self.planner.clone(),
            ) {
                Ok(node) => {
                    info!(%uri, node = node.name(), "connected to the ROS master");
                    *reachable = true;
                    if let Ok(mut g) = self.shared.0.lock() {
                        *g = Some(node);
                    }
                }
                Err(e) => error!(%uri, "cannot register with the ROS master: {e}"),
            }
            return;
        }
        let Ok(mut g) = self.shared.0.lock() else {
            return;
        };
        let Some(node) = g.as_mut() else { return };
        match node.registered() {
            Ok(true) => {
                if !*reachable {
                    info!(%uri, "ROS master reachable again");
                    *reachable = true;
                }
            }
            Ok(false) => {
                warn!(%uri, "the ROS master does not know this node (it was restarted): registering again");
                match node.renew() {
                    Ok(()) => {
                        info!(%uri, "registered again with the ROS master");
                        *reachable = true;
                    }
                    Err(e) => error!(%uri, "cannot register again with the ROS master: {e}"),
                }
            }
            Err(e) => {
                if *reachable {
                    warn!(%uri, "ROS master unreachable ({e}); existing connections stay up, retrying");
                    *reachable = false;
                } else {
                    debug!(%uri, "ROS master still unreachable: {e}");
                }
            }
        }
    }
}
