//! The node's input side: DDS subscriptions in, [`Scan`]s with their ego poses out (a
//! [`ScanSource`], so the ordinary frame loop runs the node), every problem counted in
//! [`NodeStats`].

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ros2_client::{MessageTypeName, Name, Node, QosProfile, Subscription};

use super::msgs::{Odometry, PointCloud2, TfMessage, Time, VelodyneScan};
use super::{convert, NodeOptions, PointsType, PoseInput, RESET_JUMP_S};
use crate::error::{Error, Result};
use crate::formats::rosbag::{pointcloud, TfChain};
use crate::sensor::velodyne::{DecodeOptions, ScanAssembler};
use crate::source::{ScanSource, SkipCounts};
use crate::types::{Point, Pose, PoseTrack, Scan, SensorModel};

/// Poses kept for interpolation, seconds back from the newest: enough for any scan still to
/// come, bounded for a node that runs for days.
const POSE_HISTORY_S: f64 = 10.0;

/// What the node has seen and done so far; reported once a second and at the end.
#[derive(Debug, Clone, Default)]
pub struct NodeStats {
    /// Point messages received (decodable or not).
    pub clouds_received: u64,
    /// Scans handed to the tracker.
    pub scans_tracked: u64,
    /// Messages skipped, by reason (undecodable, no x/y/z, sizes that lie, stamp backwards,
    /// ...).
    pub skipped: SkipCounts,
    /// Points dropped inside accepted clouds (NaN, infinite or all-zero coordinates).
    pub invalid_points: u64,
    /// Pose messages received.
    pub poses_received: u64,
    /// Scans that waited for a pose in vain and used the newest one held.
    pub pose_held: u64,
    /// Tracker restarts after the stamps jumped back (a recording played again).
    pub resets: u64,
    /// TrackedObjects messages published.
    pub objects_published: u64,
    /// Publications that failed (counted, not fatal).
    pub publish_errors: u64,
    /// The most recent problem, with what it was about.
    pub last_problem: Option<String>,
    /// Milliseconds from taking each of the last 100 scans' message off the
    /// subscription to publishing its tracks (decoding, waiting for its pose, the pipeline),
    /// oldest first.
    pub recent_processing_ms: VecDeque<f64>,
}

/// Scans over which [`NodeStats::processing_ms_median`] is taken.
pub const PROCESSING_WINDOW: usize = 100;

impl NodeStats {
    pub(crate) fn skip(&mut self, reason: &str, detail: String) {
        self.skipped.add(reason);
        self.last_problem = Some(detail);
    }

    pub(crate) fn processed(&mut self, ms: f64) {
        if self.recent_processing_ms.len() == PROCESSING_WINDOW {
            self.recent_processing_ms.pop_front();
        }
        self.recent_processing_ms.push_back(ms);
    }

    /// The median of [`NodeStats::recent_processing_ms`], `None` before the first scan.
    pub fn processing_ms_median(&self) -> Option<f64> {
        let mut v: Vec<f64> = self.recent_processing_ms.iter().copied().collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        Some(v[v.len() / 2])
    }
}

enum Points {
    Cloud(Subscription<PointCloud2>),
    Velodyne(Subscription<VelodyneScan>, Box<ScanAssembler>),
}

struct TfSubscriptions {
    dynamic: Subscription<TfMessage>,
    fixed: Subscription<TfMessage>,
    chain: TfChain,
}

enum Poses {
    Odometry(Box<Subscription<Odometry>>),
    Tf(Box<TfSubscriptions>),
    None,
}

/// Scans from a points topic; the ego pose from odometry or `/tf`.
pub(crate) struct Ros2Source {
    points: Points,
    poses: Poses,
    pose_history: VecDeque<Pose>,
    sensor: SensorModel,
    pose_wait: Duration,
    idle_timeout: Option<Duration>,
    last_cloud: Instant,
    last_stamp_s: Option<f64>,
    reset_pending: bool,
    /// The scan that revealed a reset, handed out first to the new tracker.
    held: Option<(Scan, Time, Instant)>,
    /// True once the assembler's last revolution was handed out at the end.
    flushed: bool,
    stats: Rc<RefCell<NodeStats>>,
    /// The header stamps of the scans handed out and not yet published, oldest first, with
    /// when each message was taken off its subscription.
    pub(crate) stamps: Rc<RefCell<VecDeque<(Time, Instant)>>>,
    /// Called while waiting and after each scan, at most every status period.
    tick: Box<dyn FnMut(&NodeStats)>,
    buffer: Vec<Point>,
}

fn qos(reliable: bool) -> QosProfile {
    let q = QosProfile::subscription_default()
        .history(ros2_client::qos::History::KeepLast { depth: 5 });
    if reliable {
        q.reliability_reliable(ros2_client::qos::WhenFull::DEFAULT)
    } else {
        q
    }
}

/// A ROS 2 topic `name` of ROS type `package/msg/Type`.
pub(crate) fn topic(
    node: &mut Node,
    name: &str,
    type_name: (&str, &str),
    q: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic> {
    let ros_name = Name::parse(name)
        .map_err(|e| Error::invalid(format!("topic {name}"), format!("not a ROS 2 name: {e:?}")))?;
    node.create_topic(&ros_name, MessageTypeName::new(type_name.0, type_name.1), q)
        .map_err(|e| Error::invalid(format!("topic {name}"), format!("{e:?}")))
}

impl Ros2Source {
    pub(crate) fn new(
        node: &mut Node,
        opts: &NodeOptions,
        decode: DecodeOptions,
        sensor: SensorModel,
        stats: Rc<RefCell<NodeStats>>,
        tick: Box<dyn FnMut(&NodeStats)>,
    ) -> Result<Self> {
        let pq = qos(opts.points_reliable);
        let sub_err = |t: &str, e: ros2_client::CreateError| {
            Error::invalid(format!("subscription {t}"), format!("{e:?}"))
        };
        let points = match opts.points_type {
            PointsType::PointCloud2 => {
                let t = topic(
                    node,
                    &opts.points_topic,
                    ("sensor_msgs", "PointCloud2"),
                    &pq,
                )?;
                Points::Cloud(
                    node.create_subscription(&t, None)
                        .map_err(|e| sub_err(&opts.points_topic, e))?,
                )
            }
            PointsType::VelodyneScan => {
                let t = topic(
                    node,
                    &opts.points_topic,
                    ("velodyne_msgs", "VelodyneScan"),
                    &pq,
                )?;
                Points::Velodyne(
                    node.create_subscription(&t, None)
                        .map_err(|e| sub_err(&opts.points_topic, e))?,
                    Box::new(ScanAssembler::new(decode)),
                )
            }
        };
        // Poses are small and must not be lost: reliable, a longer history.
        let posq = qos(true).history(ros2_client::qos::History::KeepLast { depth: 100 });
        let poses = match &opts.pose {
            PoseInput::Odometry(name) => {
                let t = topic(node, name, ("nav_msgs", "Odometry"), &posq)?;
                Poses::Odometry(Box::new(
                    node.create_subscription(&t, None)
                        .map_err(|e| sub_err(name, e))?,
                ))
            }
            PoseInput::Tf => {
                let t = topic(node, "/tf", ("tf2_msgs", "TFMessage"), &posq)?;
                let fixed_q = posq
                    .clone()
                    .durability(ros2_client::qos::Durability::TransientLocal);
                let ts = topic(node, "/tf_static", ("tf2_msgs", "TFMessage"), &fixed_q)?;
                Poses::Tf(Box::new(TfSubscriptions {
                    dynamic: node
                        .create_subscription(&t, None)
                        .map_err(|e| sub_err("/tf", e))?,
                    fixed: node
                        .create_subscription(&ts, None)
                        .map_err(|e| sub_err("/tf_static", e))?,
                    chain: TfChain::new(&opts.vehicle_frame, Some(opts.world_frame.clone())),
                }))
            }
            PoseInput::None => Poses::None,
        };
        let secs = |s: f64| Duration::try_from_secs_f64(s.max(0.0)).unwrap_or(Duration::MAX);
        Ok(Self {
            points,
            poses,
            pose_history: VecDeque::new(),
            sensor,
            pose_wait: secs(opts.pose_wait_s),
            idle_timeout: opts.idle_timeout_s.map(secs),
            last_cloud: Instant::now(),
            last_stamp_s: None,
            reset_pending: false,
            held: None,
            flushed: false,
            stats,
            stamps: Rc::new(RefCell::new(VecDeque::new())),
            tick,
            buffer: Vec::new(),
        })
    }

    /// True once after the stamps jumped back by more than [`RESET_JUMP_S`]: the caller starts
    /// a new tracker and goes on reading.
    pub(crate) fn take_reset(&mut self) -> bool {
        std::mem::take(&mut self.reset_pending)
    }

    /// Takes every pose message that has arrived.
    fn drain_poses(&mut self) {
        let mut got = Vec::new();
        let mut bad = Vec::new();
        match &mut self.poses {
            Poses::Odometry(sub) => loop {
                match sub.take() {
                    Ok(Some((m, _))) => got.push(convert::odometry_pose(&m)),
                    Ok(None) => break,
                    Err(e) => bad.push(format!("Odometry: {e:?}")),
                }
            },
            Poses::Tf(tf) => {
                let TfSubscriptions {
                    dynamic,
                    fixed,
                    chain,
                } = &mut **tf;
                for sub in [&*fixed, &*dynamic] {
                    loop {
                        match sub.take() {
                            Ok(Some((m, _))) => {
                                if let Some(p) = chain.update(&m) {
                                    got.push(p);
                                }
                            }
                            Ok(None) => break,
                            Err(e) => bad.push(format!("TFMessage: {e:?}")),
                        }
                    }
                }
            }
            Poses::None => {}
        }
        let mut st = self.stats.borrow_mut();
        for b in bad {
            st.skip("undecodable pose message", b);
        }
        for p in got {
            let finite = [p.time_s, p.x_m, p.y_m, p.z_m, p.yaw_rad]
                .iter()
                .all(|v| v.is_finite());
            if !finite {
                st.skip(
                    "pose with a non-finite value",
                    format!("pose at {} s", p.time_s),
                );
                continue;
            }
            st.poses_received += 1;
            // A pose far behind the newest starts a new timeline (a recording played again):
            // the old one's poses would only be interpolated across the jump.
            if self
                .pose_history
                .back()
                .is_some_and(|q| p.time_s < q.time_s - RESET_JUMP_S)
            {
                self.pose_history.clear();
            }
            // Out-of-order poses are rare (one publisher); keep the history sorted anyway.
            let at = self.pose_history.partition_point(|q| q.time_s <= p.time_s);
            self.pose_history.insert(at, p);
        }
        drop(st);
        if let Some(newest) = self.pose_history.back().map(|p| p.time_s) {
            while self.pose_history.len() > 2
                && self
                    .pose_history
                    .front()
                    .is_some_and(|p| p.time_s < newest - POSE_HISTORY_S)
            {
                self.pose_history.pop_front();
            }
        }
    }

    /// Counts a points message that arrived but does not decode as `type_name`.
    fn undecodable(&self, type_name: &str, e: impl std::fmt::Debug) {
        let mut st = self.stats.borrow_mut();
        st.clouds_received += 1;
        st.skip("undecodable points message", format!("{type_name}: {e:?}"));
    }

    /// The next decodable points message as a scan (without its pose), or `None` when nothing
    /// has arrived. Undecodable or inconsistent messages are counted and skipped.
    fn take_scan(&mut self) -> Option<(Scan, Time, Instant)> {
        loop {
            match &mut self.points {
                Points::Cloud(sub) => {
                    let msg = match sub.take() {
                        Ok(Some((m, _))) => m,
                        Ok(None) => return None,
                        Err(e) => {
                            self.undecodable("PointCloud2", e);
                            continue;
                        }
                    };
                    self.stats.borrow_mut().clouds_received += 1;
                    let taken = Instant::now();
                    let pc = msg.borrowed();
                    let layout = match pointcloud::CloudLayout::new(&pc) {
                        Ok(l) => l,
                        Err(e) => {
                            self.stats
                                .borrow_mut()
                                .skip("cloud without usable x/y/z fields", describe(&msg, &e));
                            continue;
                        }
                    };
                    let mut points = std::mem::take(&mut self.buffer);
                    match pointcloud::decode_points(&pc, &layout, &mut points) {
                        Ok(timestamp_s) => {
                            let total = msg.height as u64 * msg.width as u64;
                            self.stats.borrow_mut().invalid_points +=
                                total.saturating_sub(points.len() as u64);
                            let scan = Scan {
                                timestamp_s,
                                sensor: self.sensor,
                                points,
                                partial: false,
                            };
                            return Some((scan, msg.header.stamp, taken));
                        }
                        Err(e) => {
                            self.buffer = points;
                            self.stats.borrow_mut().skip(
                                "cloud whose sizes or times are inconsistent",
                                describe(&msg, &e),
                            );
                        }
                    }
                }
                Points::Velodyne(sub, asm) => {
                    if let Some(mut scan) = asm.pop_scan() {
                        if let Some(model) = asm.model() {
                            scan.sensor = model;
                        }
                        let stamp = Time::from_secs_f64(scan.timestamp_s);
                        return Some((scan, stamp, Instant::now()));
                    }
                    let msg = match sub.take() {
                        Ok(Some((m, _))) => m,
                        Ok(None) => return None,
                        Err(e) => {
                            self.undecodable("VelodyneScan", e);
                            continue;
                        }
                    };
                    self.stats.borrow_mut().clouds_received += 1;
                    for p in &msg.packets {
                        if let Err(e) = asm.push_packet(p.stamp.as_secs_f64(), &p.data) {
                            self.stats.borrow_mut().skip(
                                "Velodyne packet that does not decode",
                                format!(
                                    "VelodyneScan at {} s: {e}",
                                    msg.header.stamp.as_secs_f64()
                                ),
                            );
                            break;
                        }
                    }
                }
            }
        }
    }

    /// Whether a scan at `t_s` may go on: stamps must move forward; a large jump back is a
    /// restart (reset), a small one a stale or reordered message (skipped).
    fn admit(&mut self, t_s: f64) -> bool {
        if !t_s.is_finite() {
            self.stats
                .borrow_mut()
                .skip("cloud with a non-finite stamp", format!("stamp {t_s}"));
            return false;
        }
        if let Some(last) = self.last_stamp_s {
            if t_s <= last {
                if last - t_s > RESET_JUMP_S {
                    let mut st = self.stats.borrow_mut();
                    st.resets += 1;
                    st.last_problem = Some(format!(
                        "stamps jumped back from {last:.3} s to {t_s:.3} s: tracker reset"
                    ));
                    drop(st);
                    self.reset_pending = true;
                    // Poses of the old timeline go; those already sent for this one stay.
                    self.pose_history
                        .retain(|p| (p.time_s - t_s).abs() < RESET_JUMP_S);
                    self.last_stamp_s = Some(t_s);
                    return true;
                }
                self.stats.borrow_mut().skip(
                    "cloud stamped at or before the previous one",
                    format!("stamp {t_s:.6} s after {last:.6} s"),
                );
                return false;
            }
        }
        self.last_stamp_s = Some(t_s);
        true
    }

    /// Waits (up to the pose wait) until a pose at or after `t_s` has arrived.
    fn wait_for_pose(&mut self, t_s: f64, stop: Option<&AtomicBool>) {
        if matches!(self.poses, Poses::None) {
            return;
        }
        let start = Instant::now();
        loop {
            self.drain_poses();
            if self.pose_history.back().is_some_and(|p| p.time_s >= t_s) {
                return;
            }
            if start.elapsed() >= self.pose_wait || stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
                self.stats.borrow_mut().pose_held += 1;
                return;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// At the end: the packets of an unfinished revolution become a last (partial) scan, as
    /// at the end of a bag or capture. True when there is one to hand out.
    fn flush(&mut self) -> bool {
        let Points::Velodyne(_, asm) = &mut self.points else {
            return false;
        };
        if std::mem::replace(&mut self.flushed, true) {
            return false;
        }
        if let Err(e) = asm.finish() {
            self.stats
                .borrow_mut()
                .skip("Velodyne packet that does not decode", e.to_string());
        }
        true
    }

    fn next(&mut self, stop: Option<&AtomicBool>) -> Option<Result<Scan>> {
        loop {
            let ending = stop.is_some_and(|s| s.load(Ordering::SeqCst))
                || self
                    .idle_timeout
                    .is_some_and(|t| self.last_cloud.elapsed() >= t);
            if ending && !self.flush() {
                return None;
            }
            self.drain_poses();
            let next = match self.held.take() {
                Some(held) => Some(held),
                None => self.take_scan().and_then(|(scan, stamp, taken)| {
                    self.last_cloud = Instant::now();
                    if !self.admit(scan.timestamp_s) {
                        self.buffer = scan.points;
                        return None;
                    }
                    Some((scan, stamp, taken))
                }),
            };
            if self.reset_pending {
                // The old tracker ends here; this scan is the new one's first.
                self.held = next;
                return None;
            }
            if let Some((scan, stamp, taken)) = next {
                self.wait_for_pose(scan.timestamp_s, stop);
                if !matches!(self.poses, Poses::None) && self.pose_history.is_empty() {
                    self.stats.borrow_mut().skip(
                        "scan before the first pose",
                        format!("scan at {:.3} s", scan.timestamp_s),
                    );
                    self.buffer = scan.points;
                    continue;
                }
                self.stats.borrow_mut().scans_tracked += 1;
                self.stamps.borrow_mut().push_back((stamp, taken));
                (self.tick)(&self.stats.borrow());
                return Some(Ok(scan));
            }
            (self.tick)(&self.stats.borrow());
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

/// A skipped cloud, for the report: its stamp, size and what was wrong.
fn describe(msg: &PointCloud2, e: &str) -> String {
    format!(
        "PointCloud2 stamped {:.6} s ({} × {} points, {} bytes): {e}",
        msg.header.stamp.as_secs_f64(),
        msg.height,
        msg.width,
        msg.data.len()
    )
}

impl ScanSource for Ros2Source {
    fn next_scan(&mut self) -> Option<Result<Scan>> {
        self.next(None)
    }

    fn next_scan_until(&mut self, stop: &AtomicBool) -> Option<Result<Scan>> {
        self.next(Some(stop))
    }

    fn skipped(&self) -> SkipCounts {
        self.stats.borrow().skipped.clone()
    }

    fn live_poses(&self) -> Option<PoseTrack> {
        if matches!(self.poses, Poses::None) {
            return None;
        }
        PoseTrack::new(self.pose_history.iter().copied().collect()).ok()
    }

    fn recycle(&mut self, scan: Scan) {
        if scan.points.capacity() > self.buffer.capacity() {
            self.buffer = scan.points;
        }
    }
}
