//! The model check: the first packets of a stream in, the sensor model to decode them as out
//! (with warnings), or an error that says why no model can be trusted.
//!
//! A packet's product byte names the model, but captures with a wrong one exist (the test
//! data's `vlp16_mislabelled_product.pcap` says HDL-32E), and decoding a VLP-16 as an HDL-32E
//! gives plausible-looking garbage. So the byte, or the configured model, is checked against what the
//! first [`PROBE_PACKETS`] packets show: the packet period and the block azimuth progression,
//! which differ between models (VLP-16: 1327 µs per packet and two firings per block; HDL-32E:
//! 553 µs). With [`ModelChoice::Auto`] a contradiction is an error; with
//! [`ModelChoice::Fixed`] it is a warning and the configured model is used. Separate from the
//! assembler because it runs once per stream, on statistics rather than on points.

use super::packet::{model_of_product_byte, toh_diff_us, DataPacket, ReturnMode, Timing, BLOCKS};
use crate::error::{Error, Result};
use crate::types::SensorModel;

/// Packets held back to decide the model.
pub(crate) const PROBE_PACKETS: usize = 8;

/// How the sensor model is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelChoice {
    /// From the product byte, checked against the data; a contradiction is an error.
    Auto,
    /// This model; a contradicting product byte or timing gives a warning.
    Fixed(SensorModel),
}

/// The models the evidence is checked against.
const CANDIDATES: [SensorModel; 3] = [SensorModel::Hdl32e, SensorModel::Vlp16, SensorModel::Vlp32c];

/// What the first packets say about the model.
struct Evidence {
    period_s: Option<f64>,
    /// Rotation rate measured from azimuth advance between packets over time, Hz.
    rate_hz: Option<f64>,
    /// Mean azimuth step between consecutive columns inside a packet, degrees.
    block_step_deg: Option<f64>,
    mode: ReturnMode,
}

impl Evidence {
    fn gather(pending: &[(f64, Vec<u8>)]) -> Self {
        let pk: Vec<DataPacket> = pending
            .iter()
            .filter_map(|(_, b)| DataPacket::parse(b).ok())
            .collect();
        let mode = pk
            .first()
            .map(|p| p.return_mode)
            .unwrap_or(ReturnMode::Strongest);
        let stride = if mode == ReturnMode::Dual { 2 } else { 1 };
        let mut period_us: Option<u32> = None;
        let mut rates = Vec::new();
        for w in pk.windows(2) {
            let dt = toh_diff_us(w[0].toh_us, w[1].toh_us);
            if dt == 0 || dt > 100_000 {
                continue;
            }
            period_us = Some(period_us.map_or(dt, |p| p.min(dt)));
            let da = (w[1].azimuth_cdeg(0) as i64 - w[0].azimuth_cdeg(0) as i64).rem_euclid(36000);
            rates.push(da as f64 / 100.0 / 360.0 / (dt as f64 * 1e-6));
        }
        let mut steps = Vec::new();
        for p in &pk {
            let mut b = 0;
            while b + stride < BLOCKS {
                let d = (p.azimuth_cdeg(b + stride) as i64 - p.azimuth_cdeg(b) as i64)
                    .rem_euclid(36000);
                if d < 1000 {
                    steps.push(d as f64 / 100.0);
                }
                b += stride;
            }
        }
        let median = |v: &mut Vec<f64>| -> Option<f64> {
            if v.is_empty() {
                return None;
            }
            v.sort_by(f64::total_cmp);
            Some(v[v.len() / 2])
        };
        Self {
            period_s: period_us.map(|p| p as f64 * 1e-6),
            rate_hz: median(&mut rates),
            block_step_deg: median(&mut steps),
            mode,
        }
    }

    /// `None` if the data fit `model`, else why not.
    fn contradiction(&self, model: SensorModel) -> Option<String> {
        let t = Timing::of(model)?;
        let mut why = Vec::new();
        if let Some(p) = self.period_s {
            let expect = t.packet_period_s(self.mode);
            if (p / expect - 1.0).abs() > 0.03 {
                why.push(format!(
                    "packets arrive every {:.1} µs, a {model} sends one every {:.1} µs",
                    p * 1e6,
                    expect * 1e6
                ));
            }
        }
        if let (Some(rate), Some(step)) = (self.rate_hz, self.block_step_deg) {
            // Rotation rate the in-packet azimuth progression implies for this model.
            let implied = step / 360.0 / t.block_s;
            if rate > 0.0 && (implied / rate - 1.0).abs() > 0.25 {
                why.push(format!(
                    "blocks advance {step:.2}° each, which for a {model} means {implied:.1} Hz, \
                     but azimuth over time says {rate:.1} Hz"
                ));
            }
        }
        if why.is_empty() {
            None
        } else {
            Some(why.join("; "))
        }
    }

    fn fitting_model(&self) -> Option<SensorModel> {
        self.period_s?;
        let fits: Vec<SensorModel> = CANDIDATES
            .iter()
            .copied()
            .filter(|&m| self.contradiction(m).is_none())
            .collect();
        (fits.len() == 1).then(|| fits[0])
    }
}

/// The model to decode `pending` (the first packets, with their receive times) as, by
/// `choice`; what the data contradict without being an error goes into `warnings`.
pub(super) fn decide(
    choice: ModelChoice,
    pending: &[(f64, Vec<u8>)],
    warnings: &mut Vec<String>,
) -> Result<SensorModel> {
    let ev = Evidence::gather(pending);
    let product = pending.first().map(|(_, b)| b[1205]).unwrap_or(0);
    let named = model_of_product_byte(product);
    let model = match choice {
        ModelChoice::Fixed(m) => {
            if Timing::of(m).is_none() {
                return Err(Error::invalid(
                    "velodyne model",
                    format!("{m} packets are not supported (hdl32e, vlp16, vlp32c)"),
                ));
            }
            if let Some(why) = ev.contradiction(m) {
                warnings.push(format!(
                    "the data do not look like the configured {m}: {why}; decoding as {m} anyway"
                ));
            } else if named != Some(m) {
                warnings.push(format!(
                    "product byte 0x{product:02x} does not name the configured {m}; the timing fits {m}, decoding as {m}"
                ));
            }
            m
        }
        ModelChoice::Auto => match named {
            Some(m) => {
                if let Some(why) = ev.contradiction(m) {
                    let hint = ev
                        .fitting_model()
                        .map(|f| format!(" The data fit a {f}."))
                        .unwrap_or_default();
                    return Err(Error::invalid(
                        "velodyne model",
                        format!(
                            "product byte 0x{product:02x} says {m}, but {why}.{hint} Set the model \
                             ([sensor] model with [velodyne] use_product_byte = false, or --model) \
                             to decode this capture"
                        ),
                    ));
                }
                if ev.period_s.is_none() {
                    warnings.push(format!(
                        "too few packets to check product byte 0x{product:02x} ({m}) against the timing"
                    ));
                }
                m
            }
            None => match ev.fitting_model() {
                Some(f) => {
                    warnings.push(format!(
                        "unknown product byte 0x{product:02x}; packet timing and azimuth progression fit a {f}, decoding as {f}"
                    ));
                    f
                }
                None => {
                    return Err(Error::invalid(
                        "velodyne model",
                        format!(
                            "unknown product byte 0x{product:02x} and the timing fits no supported \
                             model; set the model ([sensor] model with [velodyne] use_product_byte = false, or --model)"
                        ),
                    ))
                }
            },
        },
    };
    Ok(model)
}
