//! The node's output side: a [`FrameSink`] that publishes each frame's tracks as
//! `TrackedObjects` and `MarkerArray`, and the periodic `DiagnosticArray` with the counts.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;

use ros2_client::{Node, Publisher, QosProfile};

use super::msgs::{
    DiagnosticArray, DiagnosticStatus, Header, KeyValue, MarkerArray, Time, TrackedObjects,
};
use super::source::{topic, NodeStats};
use super::{convert, NodeOptions};
use crate::error::Result;
use crate::output::foxglove::TrackBoxes;
use crate::pipeline::{Frame, FrameSink};

fn out_qos() -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 })
}

fn create<T: serde::Serialize>(
    node: &mut Node,
    name: &str,
    ty: (&str, &str),
) -> Result<Publisher<T>> {
    let t = topic(node, name, ty, &out_qos())?;
    node.create_publisher(&t, None)
        .map_err(|e| crate::error::Error::invalid(format!("publisher {name}"), format!("{e:?}")))
}

/// Publishes tracks per frame.
pub(crate) struct TrackPublisher {
    objects: Publisher<TrackedObjects>,
    markers: Publisher<MarkerArray>,
    boxes: TrackBoxes,
    sensor_height_m: f64,
    world_frame: String,
    /// Added to every id (after a tracker reset, ids continue above the earlier ones).
    pub(crate) id_offset: u64,
    stamps: Rc<RefCell<VecDeque<(Time, std::time::Instant)>>>,
    stats: Rc<RefCell<NodeStats>>,
    /// Distinct confirmed tracks published (ids are never reused, so a running count).
    confirmed: usize,
    last_ids: std::collections::HashSet<u64>,
}

impl TrackPublisher {
    pub(crate) fn new(
        node: &mut Node,
        opts: &NodeOptions,
        sensor_height_m: f64,
        stamps: Rc<RefCell<VecDeque<(Time, std::time::Instant)>>>,
        stats: Rc<RefCell<NodeStats>>,
    ) -> Result<Self> {
        Ok(Self {
            objects: create(
                node,
                &opts.objects_topic,
                ("autoware_perception_msgs", "TrackedObjects"),
            )?,
            markers: create(
                node,
                &opts.markers_topic,
                ("visualization_msgs", "MarkerArray"),
            )?,
            boxes: TrackBoxes::default(),
            sensor_height_m,
            world_frame: opts.world_frame.clone(),
            id_offset: 0,
            stamps,
            stats,
            confirmed: 0,
            last_ids: Default::default(),
        })
    }

    /// Distinct confirmed tracks published so far.
    pub(crate) fn confirmed_tracks(&self) -> usize {
        self.confirmed
    }

    /// Forgets the boxes of the tracker that ended (a reset).
    pub(crate) fn restart(&mut self, id_offset: u64) {
        self.boxes = TrackBoxes::default();
        self.id_offset = id_offset;
    }
}

impl FrameSink for TrackPublisher {
    fn frame(&mut self, frame: &Frame) -> Result<()> {
        let (stamp, taken) = self
            .stamps
            .borrow_mut()
            .pop_front()
            .map_or((Time::from_secs_f64(frame.time_s), None), |(s, t)| {
                (s, Some(t))
            });
        let tracks = frame.tracks();
        let boxes = self
            .boxes
            .update(tracks, frame.segments, &frame.ego, self.sensor_height_m);
        let ids: std::collections::HashSet<u64> =
            boxes.iter().map(|b| b.id + self.id_offset).collect();
        self.confirmed += ids.difference(&self.last_ids).count();
        self.last_ids = ids;
        let objects =
            convert::tracked_objects(tracks, &boxes, stamp, &self.world_frame, self.id_offset);
        let markers = convert::markers(&boxes, stamp, &self.world_frame, self.id_offset);
        let mut st = self.stats.borrow_mut();
        match self.objects.publish(objects) {
            Ok(()) => st.objects_published += 1,
            Err(e) => {
                st.publish_errors += 1;
                st.last_problem = Some(format!("publishing TrackedObjects: {e:?}"));
            }
        }
        if let Err(e) = self.markers.publish(markers) {
            st.publish_errors += 1;
            st.last_problem = Some(format!("publishing MarkerArray: {e:?}"));
        }
        if let Some(t) = taken {
            st.processed(t.elapsed().as_secs_f64() * 1e3);
        }
        Ok(())
    }
}

/// Publishes the counts on `/diagnostics`.
pub(crate) struct Diagnostics {
    publisher: Publisher<DiagnosticArray>,
    name: String,
}

impl Diagnostics {
    pub(crate) fn new(node: &mut Node, opts: &NodeOptions) -> Result<Self> {
        Ok(Self {
            publisher: create(
                node,
                &opts.diagnostics_topic,
                ("diagnostic_msgs", "DiagnosticArray"),
            )?,
            name: format!("{}: tracker", opts.node_name),
        })
    }

    /// Publishes `stats` stamped `now_s` (Unix seconds).
    pub(crate) fn publish(&self, stats: &NodeStats, now_s: f64) {
        let _ = self
            .publisher
            .publish(diagnostic_array(&self.name, stats, now_s));
    }
}

/// The counts as one `DiagnosticStatus` (level WARN once anything was skipped), one key per
/// counter and per skip reason.
pub(crate) fn diagnostic_array(name: &str, st: &NodeStats, now_s: f64) -> DiagnosticArray {
    let kv = |k: &str, v: u64| KeyValue {
        key: k.into(),
        value: v.to_string(),
    };
    let mut values = vec![
        kv("clouds received", st.clouds_received),
        kv("scans tracked", st.scans_tracked),
        kv("clouds skipped", st.skipped.total()),
        kv("invalid points dropped", st.invalid_points),
        kv("poses received", st.poses_received),
        kv("scans with a held pose", st.pose_held),
        kv("tracker resets", st.resets),
        kv("objects messages published", st.objects_published),
        kv("publish errors", st.publish_errors),
    ];
    if let Some(ms) = st.processing_ms_median() {
        values.push(KeyValue {
            key: "processing ms (median of the last 100 scans)".into(),
            value: format!("{ms:.1}"),
        });
    }
    values.extend(
        st.skipped
            .iter()
            .map(|(k, v)| kv(&format!("skipped: {k}"), v)),
    );
    let problems = st.skipped.total() + st.publish_errors + st.resets;
    DiagnosticArray {
        header: Header {
            stamp: Time::from_secs_f64(now_s),
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level: if problems > 0 {
                DiagnosticStatus::WARN
            } else {
                DiagnosticStatus::OK
            },
            name: name.into(),
            message: st.last_problem.clone().unwrap_or_else(|| "ok".into()),
            hardware_id: String::new(),
            values,
        }],
    }
}

/// The once-a-second status line.
pub(crate) fn status_line(st: &NodeStats) -> String {
    let mut s = format!(
        "clouds {} tracked {} skipped {} ({}), poses {}, objects published {}",
        st.clouds_received,
        st.scans_tracked,
        st.skipped.total(),
        st.skipped,
        st.poses_received,
        st.objects_published
    );
    if let Some(ms) = st.processing_ms_median() {
        s.push_str(&format!(", {ms:.1} ms a scan"));
    }
    if st.resets > 0 {
        s.push_str(&format!(", resets {}", st.resets));
    }
    if st.pose_held > 0 {
        s.push_str(&format!(", held poses {}", st.pose_held));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn processing_time_is_the_median_of_a_bounded_window() {
        let mut st = NodeStats::default();
        assert_eq!(st.processing_ms_median(), None);
        // 150 scans: the first 50 (slow, 100 ms) fall out of the 100-scan window.
        for k in 0..150 {
            st.processed(if k < 50 { 100.0 } else { (k % 10) as f64 });
        }
        assert_eq!(
            st.recent_processing_ms.len(),
            super::super::source::PROCESSING_WINDOW
        );
        assert_eq!(st.processing_ms_median(), Some(5.0));
        let d = diagnostic_array("n", &st, 0.0);
        let kv = d.status[0]
            .values
            .iter()
            .find(|kv| kv.key.starts_with("processing ms"))
            .expect("a processing-time key");
        assert_eq!(kv.value, "5.0");
        assert!(status_line(&st).contains("5.0 ms a scan"));
        // Nothing skipped: level OK.
        assert_eq!(d.status[0].level, DiagnosticStatus::OK);
        st.skip("cloud without usable x/y/z fields", "x".into());
        assert_eq!(
            diagnostic_array("n", &st, 0.0).status[0].level,
            DiagnosticStatus::WARN
        );
    }
}
