//! [`run_node`]: the node's life — participant, subscriptions and publishers made once, then
//! the ordinary frame loop over the subscriptions, restarted with a fresh tracker when the
//! input's time jumps back or a frame cannot be tracked.

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{Context, NodeName};

use super::publish::{status_line, Diagnostics, TrackPublisher};
use super::source::{NodeStats, Ros2Source};
use super::NodeOptions;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::output::tracks::TrackFileWriter;
use crate::pipeline::{process_source, Frame, FrameLoopOptions, FrameSink, Pipeline};
use crate::sensor::velodyne::DecodeOptions;
use crate::types::{Pose, PoseTrack};

/// How long the node stays on the bus after its last publication.
const LINGER: Duration = Duration::from_millis(300);

/// What a node run did.
#[derive(Debug, Clone)]
pub struct NodeReport {
    /// The counts at the end.
    pub stats: NodeStats,
    /// Frames tracked.
    pub frames: usize,
    /// Confirmed tracks written.
    pub confirmed_tracks: usize,
    /// True when the stop flag ended it (not the idle timeout).
    pub interrupted: bool,
}

/// The largest id of any track a pipeline had (tentative ones included: their ids are taken).
#[derive(Default)]
struct MaxId(Option<u64>);

impl FrameSink for MaxId {
    fn frame(&mut self, frame: &Frame) -> Result<()> {
        if let Some(m) = frame.tracks().iter().map(|t| t.id).max() {
            self.0 = Some(self.0.map_or(m, |x| x.max(m)));
        }
        Ok(())
    }
}

fn unix_now_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Runs the node until `stop` is set or, with [`NodeOptions::idle_timeout_s`], until no cloud
/// has come for that long. `status` receives the once-a-period status line and notes (where
/// the node listens, resets). Errors are for what cannot start (a bad topic name, no network);
/// once running, bad input is counted, never fatal.
pub fn run_node(
    opts: &NodeOptions,
    cfg: &Config,
    stop: Option<&AtomicBool>,
    status: Box<dyn FnMut(&str)>,
) -> Result<NodeReport> {
    let status = Rc::new(RefCell::new(status));
    let mut builder = DomainParticipantBuilder::new(opts.domain_id);
    if !opts.only_networks.is_empty() {
        builder = builder.with_only_networks(opts.only_networks.iter().copied());
    }
    let dds = |e: String| Error::invalid(format!("ROS 2 domain {}", opts.domain_id), e);
    let participant = builder.build().map_err(|e| dds(format!("{e:?}")))?;
    let context =
        Context::from_domain_participant(participant).map_err(|e| dds(format!("{e:?}")))?;
    let name = NodeName::new("/", &opts.node_name)
        .map_err(|e| Error::invalid(format!("node name {}", opts.node_name), format!("{e:?}")))?;
    let mut node = context
        .new_node(name, ros2_client::NodeOptions::new().enable_rosout(false))
        .map_err(|e| dds(format!("{e:?}")))?;

    let stats = Rc::new(RefCell::new(NodeStats::default()));
    let diagnostics = Rc::new(Diagnostics::new(&mut node, opts)?);
    let period = Duration::try_from_secs_f64(opts.status_period_s.max(0.05))
        .unwrap_or(Duration::from_secs(1));
    let tick = {
        let diagnostics = diagnostics.clone();
        let status = status.clone();
        let mut last = Instant::now();
        Box::new(move |st: &NodeStats| {
            if last.elapsed() >= period {
                last = Instant::now();
                diagnostics.publish(st, unix_now_s());
                (status.borrow_mut())(&status_line(st));
            }
        })
    };
    let decode = DecodeOptions::from_config(&cfg.velodyne, &cfg.sensor)?;
    let mut source = Ros2Source::new(
        &mut node,
        opts,
        decode,
        cfg.sensor.model,
        stats.clone(),
        tick,
    )?;
    let mut publisher = TrackPublisher::new(
        &mut node,
        opts,
        cfg.sensor.height_m,
        source.stamps.clone(),
        stats.clone(),
    )?;
    (status.borrow_mut())(&format!(
        "listening on {} ({:?}), poses from {:?}; publishing {} and {} in frame '{}', counts on {}",
        opts.points_topic,
        opts.points_type,
        opts.pose,
        opts.objects_topic,
        opts.markers_topic,
        opts.world_frame,
        opts.diagnostics_topic
    ));

    let identity = PoseTrack::new(vec![Pose::default()])?;
    // Track files as the frames come, so a node that runs for days holds no rows.
    let mut files = match &opts.out_dir {
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
            Some(TrackFileWriter::create(dir, 0)?)
        }
        None => None,
    };
    let (mut frames, mut id_offset) = (0usize, 0u64);
    let interrupted = loop {
        let mut pipeline = Pipeline::new(cfg)?;
        let mut ids = MaxId::default();
        let result = {
            let mut sinks: Vec<&mut dyn FrameSink> = vec![&mut ids, &mut publisher];
            if let Some(f) = files.as_mut() {
                sinks.push(f);
            }
            process_source(
                &mut source,
                &identity,
                &mut pipeline,
                &mut sinks,
                FrameLoopOptions {
                    require_live_poses: false,
                    stop,
                },
            )
        };
        frames += pipeline.frames();
        // Ids of the next tracker start above every id this one gave out.
        let next_offset = id_offset + ids.0.map_or(0, |m| m + 1);
        let restart = match result {
            Ok(summary) if summary.interrupted => break true,
            Ok(_) => source.take_reset(),
            Err(e) => {
                // A frame the pipeline refused: count it and go on with a fresh tracker.
                let mut st = stats.borrow_mut();
                st.skip("scan the tracker refused", e.to_string());
                st.resets += 1;
                source.stamps.borrow_mut().clear();
                true
            }
        };
        if !restart {
            break false;
        }
        id_offset = next_offset;
        publisher.restart(id_offset);
        if let Some(f) = files.as_mut() {
            f.continue_after(frames, id_offset);
        }
        (status.borrow_mut())(&format!(
            "tracker restarted ({}); ids continue from {id_offset}",
            stats.borrow().last_problem.clone().unwrap_or_default()
        ));
    };
    diagnostics.publish(&stats.borrow(), unix_now_s());
    (status.borrow_mut())(&status_line(&stats.borrow()));
    // The last frame's messages (the flushed revolution's, at Ctrl-C) are reliable: give them
    // a moment to be delivered (and resent once) before the participant goes.
    std::thread::sleep(LINGER);
    let confirmed_tracks = match files {
        Some(f) => f.finish()?.confirmed_tracks,
        None => publisher.confirmed_tracks(),
    };
    let stats = stats.borrow().clone();
    Ok(NodeReport {
        stats,
        frames,
        confirmed_tracks,
        interrupted,
    })
}
