//! The raw scans of one KITTI tracking sequence as a [`ScanSource`]: `velodyne/SSSS/NNNNNN.bin`
//! for the frames asked for, frame `k` at `k / 10` s (the clock of
//! [`crate::kitti::Sequence::poses`]), tagged HDL-64E so that perception infers their rings
//! ([`lidartrack::sensor::rings`]).
//!
//! Unlike [`lidartrack::dataset::folder::FolderSource`], which skips unreadable files (naming and
//! counting them) and processes what is left, a frame here is its file name: every scan of the range must be there and
//! readable, since a skipped scan would shift every later frame against the labels. Opening
//! checks that the folder and every file exist, so a sequence without scans fails at once with
//! the name of what is missing.

use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::kitti::dataset::FRAME_RATE_HZ;
use lidartrack::error::{Error, Result};
use lidartrack::formats::kitti_bin;
use lidartrack::source::ScanSource;
use lidartrack::types::{Scan, SensorModel};

/// Scans of frames `range` of one sequence, in frame order.
#[derive(Debug)]
pub struct KittiScans {
    dir: PathBuf,
    range: Range<i64>,
    next: i64,
}

/// The folder of a sequence's scans under a KITTI tracking folder: `velodyne/SSSS`.
fn scan_dir(data: &Path, seq: u32) -> PathBuf {
    data.join("velodyne").join(format!("{seq:04}"))
}

/// The scan file of one frame: `velodyne/SSSS/NNNNNN.bin`.
fn scan_path(data: &Path, seq: u32, frame: i64) -> PathBuf {
    scan_dir(data, seq).join(format!("{frame:06}.bin"))
}

impl KittiScans {
    /// The scans of `frames` of sequence `seq` under `data`. Errors name the missing folder or
    /// the first missing scan file (and how many are missing).
    pub fn open(data: &Path, seq: u32, frames: Range<i64>) -> Result<Self> {
        let dir = scan_dir(data, seq);
        if !dir.is_dir() {
            return Err(Error::invalid(
                dir.display().to_string(),
                format!(
                    "no raw scans for sequence {seq:04}: this folder (KITTI's \
                     data_tracking_velodyne training/velodyne/{seq:04}, one NNNNNN.bin per \
                     frame) is missing"
                ),
            ));
        }
        let missing: Vec<i64> = frames
            .clone()
            .filter(|&f| !scan_path(data, seq, f).is_file())
            .collect();
        if let Some(&first) = missing.first() {
            return Err(Error::invalid(
                scan_path(data, seq, first).display().to_string(),
                format!(
                    "missing: {} of the {} scans of frames {}..{} are not there",
                    missing.len(),
                    frames.end - frames.start,
                    frames.start,
                    frames.end
                ),
            ));
        }
        Ok(Self {
            dir,
            next: frames.start,
            range: frames,
        })
    }

    /// The frames this source reads.
    pub fn frames(&self) -> Range<i64> {
        self.range.clone()
    }
}

impl ScanSource for KittiScans {
    fn next_scan(&mut self) -> Option<Result<Scan>> {
        if self.next >= self.range.end {
            return None;
        }
        let frame = self.next;
        self.next += 1;
        let path = self.dir.join(format!("{frame:06}.bin"));
        Some(kitti_bin::read(&path).map(|points| Scan {
            timestamp_s: frame as f64 / FRAME_RATE_HZ,
            sensor: SensorModel::Hdl64e,
            points,
            partial: false,
        }))
    }
}
