//! Ego pose from a bag: Odometry, PoseStamped or `/tf` messages in, a [`PoseTrack`] (vehicle →
//! world, planar yaw plus height) out.
//!
//! For `/tf` the chain from the vehicle frame up to the world frame is followed through every
//! transform seen so far (`/tf_static` included), so `map → odom → base_link` works; a pose is
//! emitted whenever a message updates a link of that chain.

use std::collections::HashMap;

use super::cdr::{self, Quaternion, Transform, Vector3};
use super::{Bag, MessageContext, TopicInfo, ODOMETRY, POSE_STAMPED, TF_MESSAGE};
use crate::error::{Error, Result};
use crate::source::SkipCounts;
use crate::types::{Pose, PoseSelector, PoseTrack};

fn to_pose(time_s: f64, t: &Vector3, q: &Quaternion) -> Pose {
    Pose {
        time_s,
        x_m: t.x,
        y_m: t.y,
        z_m: t.z,
        yaw_rad: q.yaw_rad(),
    }
}

/// `a ∘ b`: first `b` (child → middle), then `a` (middle → parent).
fn compose(a: &Transform, b: &Transform) -> Transform {
    let r = a.rotation.rotate(&b.translation);
    Transform {
        translation: Vector3 {
            x: a.translation.x + r.x,
            y: a.translation.y + r.y,
            z: a.translation.z + r.z,
        },
        rotation: a.rotation.mul(&b.rotation),
    }
}

pub(super) fn read_poses(bag: &Bag, sel: &PoseSelector) -> Result<(PoseTrack, SkipCounts)> {
    let bag_name = format!("bag {}", bag.path().display());
    let topic = pose_topic(bag, sel, &bag_name)?;
    let mut skipped = SkipCounts::default();
    let mut ctx = MessageContext::new(bag.path(), &topic.name);
    let poses = if topic.type_name == TF_MESSAGE {
        tf_poses(bag, sel, &topic, &bag_name, &mut ctx, &mut skipped)?
    } else {
        pose_messages(bag, sel, &topic, &mut ctx, &mut skipped)?
    };
    let track = PoseTrack::new(poses)
        .map_err(|e| Error::invalid(format!("{bag_name}: topic {}", topic.name), e.to_string()))?;
    Ok((track, skipped))
}

/// The topic the selector names, else the bag's first Odometry, PoseStamped or TFMessage topic.
fn pose_topic(bag: &Bag, sel: &PoseSelector, bag_name: &str) -> Result<TopicInfo> {
    Ok(match &sel.topic {
        Some(t) => bag.topic_of_type(t, &[ODOMETRY, POSE_STAMPED, TF_MESSAGE])?.clone(),
        None => [ODOMETRY, POSE_STAMPED, TF_MESSAGE]
            .iter()
            .find_map(|ty| bag.topics().iter().find(|t| t.type_name == *ty))
            .cloned()
            .ok_or_else(|| {
                Error::invalid(
                    bag_name.to_string(),
                    "no pose topic (nav_msgs/msg/Odometry, geometry_msgs/msg/PoseStamped or tf2_msgs/msg/TFMessage)",
                )
            })?,
    })
}

/// Poses from a `/tf` topic (and `/tf_static`, when the bag has it): one whenever a message
/// updates a link of the chain from the vehicle frame up to the world frame.
fn tf_poses(
    bag: &Bag,
    sel: &PoseSelector,
    topic: &TopicInfo,
    bag_name: &str,
    ctx: &mut MessageContext,
    skipped: &mut SkipCounts,
) -> Result<Vec<Pose>> {
    let static_topic = bag
        .topics()
        .iter()
        .find(|t| t.name == "/tf_static" && t.type_name == TF_MESSAGE && t.name != topic.name)
        .map(|t| t.name.clone());
    let mut names = vec![topic.name.as_str()];
    if let Some(s) = &static_topic {
        names.push(s.as_str());
    }
    let vehicle = sel
        .vehicle_frame
        .clone()
        .unwrap_or_else(|| "base_link".into());
    let mut chain = TfChain::new(&vehicle, sel.world_frame.clone());
    let mut poses = Vec::new();
    for raw in bag.messages(&names) {
        let raw = raw.map_err(|e| ctx.storage_error(e))?;
        ctx.index += 1;
        let msg: cdr::TfMessage = match cdr::decode(&raw.data) {
            Ok(m) => m,
            Err(_) => {
                skipped.add("corrupt TFMessage");
                continue;
            }
        };
        if let Some(pose) = chain.update(&msg) {
            poses.push(pose);
        }
    }
    if poses.is_empty() {
        return Err(Error::invalid(
            format!("{bag_name}: topic {}", topic.name),
            format!(
                "no transform chain from vehicle frame '{vehicle}' to world frame {} (set the frame names)",
                sel.world_frame.as_deref().unwrap_or("'map' or 'odom'")
            ),
        ));
    }
    Ok(poses)
}

/// The `/tf` tree as far as it has been seen, and the vehicle's pose in the world frame
/// whenever a message changes a link of the chain between them. Used for bags and by the live
/// ROS 2 node.
#[derive(Debug, Clone)]
pub struct TfChain {
    /// child → (parent, child → parent transform).
    edges: HashMap<String, (String, Transform)>,
    vehicle: String,
    world_frame: Option<String>,
}

impl TfChain {
    /// A chain from `vehicle` up to `world_frame` (`None`: `map`, else `odom`).
    pub fn new(vehicle: &str, world_frame: Option<String>) -> Self {
        Self {
            edges: HashMap::new(),
            vehicle: vehicle.to_string(),
            world_frame,
        }
    }

    /// Takes the transforms of `msg` (from `/tf` or `/tf_static`); the vehicle's new pose when
    /// the chain reaches the world frame and `msg` changed a link on it.
    pub fn update(&mut self, msg: &cdr::TfMessage) -> Option<Pose> {
        for t in &msg.transforms {
            self.edges.insert(
                t.child_frame_id.clone(),
                (t.header.frame_id.clone(), t.transform),
            );
        }
        let (stamp, total) = chain_to_world(&self.edges, msg, &self.vehicle, &self.world_frame)?;
        Some(to_pose(stamp, &total.translation, &total.rotation))
    }
}

/// Walks from the `vehicle` frame up the `edges` (child → parent and transform) to the world
/// frame (`world_frame`, else `map` or `odom`). When the chain reaches it and `msg` updated a
/// link on it, the vehicle's pose changed: its time (the newest stamp of those links) and the
/// chain's transform.
fn chain_to_world(
    edges: &HashMap<String, (String, Transform)>,
    msg: &cdr::TfMessage,
    vehicle: &str,
    world_frame: &Option<String>,
) -> Option<(f64, Transform)> {
    let worlds: Vec<String> = match world_frame {
        Some(w) => vec![w.clone()],
        None => vec!["map".into(), "odom".into()],
    };
    let mut stamp = None;
    let mut cur = vehicle.to_string();
    let mut total = Transform::default();
    let mut reached = false;
    for _ in 0..64 {
        if worlds.contains(&cur) {
            reached = true;
            break;
        }
        let Some((parent, tr)) = edges.get(&cur) else {
            break;
        };
        if let Some(t) = msg.transforms.iter().find(|t| t.child_frame_id == cur) {
            let s = t.header.stamp.as_secs_f64();
            stamp = Some(stamp.map_or(s, |x: f64| x.max(s)));
        }
        total = compose(tr, &total);
        cur = parent.clone();
    }
    match (reached, stamp) {
        (true, Some(s)) => Some((s, total)),
        _ => None,
    }
}

/// Poses from an Odometry or PoseStamped topic, keeping the messages whose frames match the
/// selector's (when it names them).
fn pose_messages(
    bag: &Bag,
    sel: &PoseSelector,
    topic: &TopicInfo,
    ctx: &mut MessageContext,
    skipped: &mut SkipCounts,
) -> Result<Vec<Pose>> {
    let frame_ok = |want: &Option<String>, got: &str| want.as_deref().is_none_or(|w| w == got);
    let mut poses = Vec::new();
    for raw in bag.messages(&[topic.name.as_str()]) {
        let raw = raw.map_err(|e| ctx.storage_error(e))?;
        ctx.index += 1;
        let decoded = if topic.type_name == ODOMETRY {
            cdr::decode::<cdr::OdometryPose>(&raw.data)
                .map(|m| (m.header, Some(m.child_frame_id), m.pose))
        } else {
            cdr::decode::<cdr::PoseStamped>(&raw.data).map(|m| (m.header, None, m.pose))
        };
        let (header, child, pose) = match decoded {
            Ok(x) => x,
            Err(_) => {
                skipped.add("corrupt pose message");
                continue;
            }
        };
        if !frame_ok(&sel.world_frame, &header.frame_id)
            || child
                .as_deref()
                .is_some_and(|c| !frame_ok(&sel.vehicle_frame, c))
        {
            continue;
        }
        poses.push(to_pose(
            header.stamp.as_secs_f64(),
            &pose.position,
            &pose.orientation,
        ));
    }
    Ok(poses)
}
