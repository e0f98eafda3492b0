//! The pipeline's frames into Foxglove messages: each [`Frame`] (scan, segments, tracks of one
//! tracker, the first unless told, ego pose) in; one [`FoxgloveFrame`] written per frame, to the writer's MCAP
//! file and/or live view, out.

use super::{FoxgloveCounts, FoxgloveFrame, FoxgloveOptions, FoxgloveWriter, TrackBoxes};
use crate::error::Result;
use crate::pipeline::{Frame, FrameSink};
use crate::sensor::SensorConfig;
use std::path::Path;

/// A [`FrameSink`] that gives every frame to a [`FoxgloveWriter`].
pub struct FoxgloveSink {
    writer: FoxgloveWriter,
    boxes: TrackBoxes,
    sensor_height_m: f64,
    labels: Vec<i32>,
    tracker: usize,
}

impl FoxgloveSink {
    /// Creates the MCAP file `path` for a sensor mounted as `sensor` says.
    pub fn create(path: &Path, sensor: &SensorConfig) -> Result<Self> {
        let writer = FoxgloveWriter::new(Self::options(sensor)).mcap(path)?;
        Ok(Self::with_writer(writer, sensor))
    }

    /// The frame names and the sensor mount of `sensor`, for [`FoxgloveWriter::new`].
    pub fn options(sensor: &SensorConfig) -> FoxgloveOptions {
        FoxgloveOptions {
            sensor_in_vehicle: [sensor.offset_x_m, sensor.offset_y_m, sensor.height_m, 0.0],
            ..FoxgloveOptions::default()
        }
    }

    /// Frames into `writer` (made with [`FoxgloveSink::options`] of the same `sensor`, with
    /// the targets the caller wants).
    pub fn with_writer(writer: FoxgloveWriter, sensor: &SensorConfig) -> Self {
        Self {
            writer,
            boxes: TrackBoxes::default(),
            sensor_height_m: sensor.height_m,
            labels: Vec::new(),
            tracker: 0,
        }
    }

    /// Draws the tracks of the pipeline's tracker `i` (default 0).
    pub fn for_tracker(mut self, i: usize) -> Self {
        self.tracker = i;
        self
    }

    /// The writer (its live address, its counts).
    pub fn writer(&self) -> &FoxgloveWriter {
        &self.writer
    }

    /// Closes the file and stops the live view; returns what was written.
    pub fn finish(self) -> Result<FoxgloveCounts> {
        self.writer.finish()
    }
}

impl FrameSink for FoxgloveSink {
    fn frame(&mut self, frame: &Frame) -> Result<()> {
        let points = frame.scan.map_or(&[][..], |s| &s.points[..]);
        self.labels.clear();
        self.labels.resize(points.len(), -1);
        let segments = frame.segments_of(self.tracker);
        for (i, seg) in segments.iter().enumerate() {
            for &k in &seg.point_indices {
                self.labels[k as usize] = i as i32;
            }
        }
        let boxes = self.boxes.update(
            frame.tracks_of(self.tracker),
            segments,
            &frame.ego,
            self.sensor_height_m,
        );
        self.writer
            .write_frame(&FoxgloveFrame {
                time_s: frame.time_s,
                points,
                segment_labels: &self.labels,
                tracks: &boxes,
                ego: frame.ego,
            })
            .map_err(|e| e.in_context("writing the Foxglove messages"))
    }
}
