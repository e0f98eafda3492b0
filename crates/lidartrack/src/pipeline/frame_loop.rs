//! The frame loop: any [`ScanSource`] in, every frame through a [`Pipeline`] and into the
//! caller's [`FrameSink`]s, a [`FrameLoopSummary`] (frames, segments, what was skipped) out.
//!
//! Ego poses: a source that receives its own (a live sensor's GPS, the simulator's GPS/INS)
//! gives them through [`ScanSource::live_poses`] and they win; otherwise the poses the caller
//! passes are used. With [`FrameLoopOptions::require_live_poses`] a scan that arrives before the
//! source's first pose is skipped and counted, since there is no world frame to track it in.
//!
//! Scans are handed back to the source after the sinks have seen them
//! ([`ScanSource::recycle`]), so a long recording decodes into the same few buffers.

use std::sync::atomic::{AtomicBool, Ordering};

use super::{Frame, Pipeline};
use crate::error::Result;
use crate::source::{ScanSource, SkipCounts};
use crate::types::PoseTrack;

/// Something that consumes the frames of a run (track files, a Foxglove writer, metrics).
pub trait FrameSink {
    /// Called once per processed frame, in order.
    fn frame(&mut self, frame: &Frame) -> Result<()>;
}

/// Options of [`process_source`].
#[derive(Debug, Default, Clone, Copy)]
pub struct FrameLoopOptions<'a> {
    /// Skip (and count) scans for which the source has no live pose yet.
    pub require_live_poses: bool,
    /// Checked after every frame, and by a live source while it waits for packets
    /// ([`ScanSource::next_scan_until`]): when set, the run ends cleanly (Ctrl-C).
    pub stop: Option<&'a AtomicBool>,
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct FrameLoopSummary {
    /// Frames processed.
    pub frames: usize,
    /// Segments detected over all frames.
    pub segments: usize,
    /// What the run itself skipped (scans before the first live pose); the source's own skips
    /// are in [`ScanSource::skipped`].
    pub skipped: SkipCounts,
    /// True when the run ended because `stop` was set.
    pub interrupted: bool,
}

/// Runs every scan of `source` through `pipeline` and gives each frame to every sink, in order.
/// `poses` are the ego poses (vehicle → world) for sources without live ones. An error names
/// the frame it happened in.
pub fn process_source(
    source: &mut dyn ScanSource,
    poses: &PoseTrack,
    pipeline: &mut Pipeline,
    sinks: &mut [&mut dyn FrameSink],
    opts: FrameLoopOptions,
) -> Result<FrameLoopSummary> {
    let mut summary = FrameLoopSummary::default();
    // A live source watches the stop flag while it waits for packets, not only between scans.
    loop {
        let next = match opts.stop {
            Some(stop) => source.next_scan_until(stop),
            None => source.next_scan(),
        };
        let Some(scan) = next else { break };
        let mut scan = scan?;
        let live = source.live_poses();
        if opts.require_live_poses && live.is_none() {
            summary.skipped.add("scan before the first GPS fix");
            source.recycle(scan);
            continue;
        }
        let frame_no = pipeline.frames();
        let frame = pipeline
            .process(&mut scan, live.as_ref().unwrap_or(poses))
            .map_err(|e| e.in_context(format_args!("frame {frame_no}")))?;
        summary.frames += 1;
        summary.segments += frame.segments.len();
        for sink in sinks.iter_mut() {
            sink.frame(&frame)
                .map_err(|e| e.in_context(format_args!("frame {frame_no}")))?;
        }
        source.recycle(scan);
        if opts.stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
            summary.interrupted = true;
            break;
        }
    }
    // A live source that saw the flag while waiting ends its stream (`None`) instead.
    summary.interrupted |= opts.stop.is_some_and(|s| s.load(Ordering::SeqCst));
    Ok(summary)
}
