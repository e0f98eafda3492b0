//! VelodyneScan bag topic → [`Scan`]s: the raw packets of each message go, in order, through the
//! Velodyne packet decoder ([`crate::sensor::velodyne::ScanAssembler`]), which cuts revolutions
//! at its configured azimuth (so scans need not line up with the messages).

use super::VelodyneScanReader;
use crate::error::{Error, Result};
use crate::sensor::velodyne::{DecodeOptions, ScanAssembler};
use crate::source::{ScanSource, SkipCounts};
use crate::types::Scan;

/// [`ScanSource`] over a VelodyneScan topic.
pub struct VelodyneBagSource {
    reader: VelodyneScanReader,
    assembler: ScanAssembler,
    finished: bool,
    failed: bool,
}

impl VelodyneBagSource {
    pub(super) fn new(reader: VelodyneScanReader, options: DecodeOptions) -> Self {
        Self {
            reader,
            assembler: ScanAssembler::new(options),
            finished: false,
            failed: false,
        }
    }

    /// Warnings of the decoder (for example a product byte that contradicts the configured model).
    pub fn warnings(&self) -> &[String] {
        self.assembler.warnings()
    }
}

impl ScanSource for VelodyneBagSource {
    fn next_scan(&mut self) -> Option<Result<Scan>> {
        loop {
            if let Some(mut scan) = self.assembler.pop_scan() {
                // Scans the assembler completes mid-packet are labelled with the default model
                // (its decoder is out of place while a packet is decoded); label them with the
                // model it decided.
                if let Some(model) = self.assembler.model() {
                    scan.sensor = model;
                }
                return Some(Ok(scan));
            }
            if self.finished || self.failed {
                return None;
            }
            match self.reader.next() {
                Some(Ok(msg)) => {
                    for (stamp_s, packet) in msg.packets() {
                        if let Err(e) = self.assembler.push_packet(stamp_s, packet) {
                            self.failed = true;
                            return Some(Err(Error::invalid(
                                format!("{}: message {}", self.reader.topic_location(), msg.index),
                                e.to_string(),
                            )));
                        }
                    }
                }
                Some(Err(e)) => {
                    self.failed = true;
                    return Some(Err(e));
                }
                None => {
                    self.finished = true;
                    if let Err(e) = self.assembler.finish() {
                        return Some(Err(e));
                    }
                }
            }
        }
    }

    fn skipped(&self) -> SkipCounts {
        let mut s = self.reader.skipped().clone();
        s.merge(self.assembler.skipped());
        s
    }

    fn recycle(&mut self, scan: Scan) {
        self.assembler.recycle(scan.points);
    }
}
