//! Velodyne position packets (UDP 8308, 512 bytes) and the `$GPRMC` sentence they carry.
//! In: a UDP payload and its receive time. Out: a [`PositionFix`] (sensor timestamp, fix time,
//! validity, latitude/longitude in degrees, speed in knots and m/s, course in degrees) and, from a
//! series of fixes, a coarse ego [`PoseTrack`] in a local metric frame (x east, y north, metres,
//! origin at the first valid fix; yaw from the course over ground).
//!
//! Layout (HDL-32E and VLP-16 manuals, as read by velodyne_decoder): timestamp u32 LE µs past
//! the hour at byte 198, the NMEA sentence as NUL-terminated ASCII from byte 206.

use crate::error::{Error, Result};
use crate::types::{Pose, PoseTrack};

use super::packet::packet_time_s;
use super::packet::{HOUR_US, POSITION_PACKET_LEN};

/// Knots to metres per second.
pub const KNOT_M_S: f64 = 1852.0 / 3600.0;
/// Mean Earth radius used for the local projection, metres.
pub const EARTH_RADIUS_M: f64 = 6_371_000.0;

/// A parsed `$GPRMC` sentence.
#[derive(Debug, Clone, PartialEq)]
pub struct Gprmc {
    /// UTC time of day of the fix, seconds.
    pub utc_time_of_day_s: f64,
    /// UTC date (year, month, day) if present.
    pub date: Option<(i32, u32, u32)>,
    /// Status `A` (valid fix) rather than `V`.
    pub valid: bool,
    /// Latitude, degrees, north positive.
    pub latitude_deg: f64,
    /// Longitude, degrees, east positive.
    pub longitude_deg: f64,
    /// Speed over ground, knots.
    pub speed_knots: f64,
    /// Course over ground, degrees clockwise from true north.
    pub course_deg: f64,
}

impl Gprmc {
    /// Unix time of the fix, seconds, if the sentence has a date.
    pub fn unix_time_s(&self) -> Option<f64> {
        let (y, m, d) = self.date?;
        Some(days_from_civil(y, m, d) as f64 * 86400.0 + self.utc_time_of_day_s)
    }

    /// Speed over ground, m/s.
    pub fn speed_m_s(&self) -> f64 {
        self.speed_knots * KNOT_M_S
    }
}

/// A position packet: sensor time and the sentence it carries.
#[derive(Debug, Clone, PartialEq)]
pub struct PositionFix {
    /// µs past the hour from the packet.
    pub toh_us: u32,
    /// Packet time on the scans' clock (see [`packet_time_s`]), seconds.
    pub time_s: f64,
    /// The `$GPRMC` fields, if the packet holds a valid sentence.
    pub gprmc: Option<Gprmc>,
}

/// Parses a position packet received at `recv_s`. `Err` (a message, the skip reason) for a
/// wrong length or a timestamp of an hour or more; a missing or unparsable sentence gives a fix
/// without `gprmc` (sensors without a GPS send zeros).
pub fn parse_position_packet(
    payload: &[u8],
    recv_s: f64,
) -> std::result::Result<PositionFix, &'static str> {
    if payload.len() != POSITION_PACKET_LEN {
        return Err("wrong-length position packet");
    }
    let toh_us = u32::from_le_bytes([payload[198], payload[199], payload[200], payload[201]]);
    if toh_us >= HOUR_US {
        return Err("position packet timestamp out of range");
    }
    let nmea = &payload[206..];
    let end = nmea.iter().position(|&b| b == 0).unwrap_or(nmea.len());
    let gprmc = std::str::from_utf8(&nmea[..end])
        .ok()
        .and_then(|s| parse_gprmc(s.trim_end()).ok());
    Ok(PositionFix {
        toh_us,
        time_s: packet_time_s(toh_us, recv_s),
        gprmc,
    })
}

fn field<'a>(fields: &[&'a str], i: usize, what: &str) -> Result<&'a str> {
    fields
        .get(i)
        .copied()
        .ok_or_else(|| Error::format("GPRMC", format!("missing field {i} ({what})")))
}

fn num(s: &str, what: &str) -> Result<f64> {
    s.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| Error::format("GPRMC", format!("{what} '{s}' is not a number")))
}

fn degrees_minutes(
    s: &str,
    deg_digits: usize,
    hemi: &str,
    pos: &str,
    neg: &str,
    what: &str,
) -> Result<f64> {
    if s.len() < deg_digits + 2 || !s.is_char_boundary(deg_digits) {
        return Err(Error::format("GPRMC", format!("{what} '{s}' is too short")));
    }
    let deg = num(&s[..deg_digits], what)?;
    let min = num(&s[deg_digits..], what)?;
    if !(0.0..60.0).contains(&min) {
        return Err(Error::format("GPRMC", format!("{what} minutes {min} ≥ 60")));
    }
    let v = deg + min / 60.0;
    if hemi == pos {
        Ok(v)
    } else if hemi == neg {
        Ok(-v)
    } else {
        Err(Error::format(
            "GPRMC",
            format!("{what} hemisphere '{hemi}'"),
        ))
    }
}

/// Parses a `$GPRMC` (or `$GNRMC`) sentence; the checksum, when present, must match.
pub fn parse_gprmc(sentence: &str) -> Result<Gprmc> {
    let s = sentence.trim();
    if !(s.starts_with("$GPRMC,") || s.starts_with("$GNRMC,")) {
        return Err(Error::format("GPRMC", "not a $GPRMC sentence"));
    }
    let (body, checksum) = match s.rfind('*') {
        Some(i) => (&s[1..i], Some(&s[i + 1..])),
        None => (&s[1..], None),
    };
    if let Some(cs) = checksum {
        let want = u8::from_str_radix(cs.trim(), 16)
            .map_err(|_| Error::format("GPRMC", format!("checksum '{cs}' is not hex")))?;
        let got = body.bytes().fold(0u8, |a, b| a ^ b);
        if got != want {
            return Err(Error::format(
                "GPRMC",
                format!("checksum {got:02X} does not match {want:02X}"),
            ));
        }
    }
    // The fields read are 0..=9; a fixed array instead of a Vec keeps the per-packet parse
    // free of allocation (a position packet arrives with every few data packets).
    let mut parts = [""; 10];
    let mut nf = 0;
    for (slot, part) in parts.iter_mut().zip(body.split(',')) {
        *slot = part;
        nf += 1;
    }
    let f = &parts[..nf];
    let t = field(f, 1, "time")?;
    if t.len() < 6 || !t.is_char_boundary(2) || !t.is_char_boundary(4) {
        return Err(Error::format("GPRMC", format!("time '{t}' is not hhmmss")));
    }
    let (h, m, sec) = (
        num(&t[..2], "hour")?,
        num(&t[2..4], "minute")?,
        num(&t[4..], "second")?,
    );
    if h >= 24.0 || m >= 60.0 || sec >= 61.0 {
        return Err(Error::format("GPRMC", format!("time '{t}' out of range")));
    }
    let valid = field(f, 2, "status")? == "A";
    let lat = degrees_minutes(
        field(f, 3, "latitude")?,
        2,
        field(f, 4, "N/S")?,
        "N",
        "S",
        "latitude",
    )?;
    let lon = degrees_minutes(
        field(f, 5, "longitude")?,
        3,
        field(f, 6, "E/W")?,
        "E",
        "W",
        "longitude",
    )?;
    let speed = match field(f, 7, "speed")? {
        "" => 0.0,
        v => num(v, "speed")?,
    };
    let course = match field(f, 8, "course")? {
        "" => 0.0,
        v => num(v, "course")?,
    };
    let date = match f.get(9) {
        Some(d) if d.len() == 6 && d.is_ascii() => {
            let dd = num(&d[..2], "day")? as u32;
            let mm = num(&d[2..4], "month")? as u32;
            let yy = num(&d[4..], "year")? as i32;
            ((1..=31).contains(&dd) && (1..=12).contains(&mm)).then_some((2000 + yy, mm, dd))
        }
        _ => None,
    };
    Ok(Gprmc {
        utc_time_of_day_s: h * 3600.0 + m * 60.0 + sec,
        date,
        valid,
        latitude_deg: lat,
        longitude_deg: lon,
        speed_knots: speed,
        course_deg: course,
    })
}

/// Days since 1970-01-01 of a proleptic Gregorian date.
fn days_from_civil(y: i32, m: u32, d: u32) -> i64 {
    let y = if m <= 2 { y - 1 } else { y } as i64;
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m as i64 + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d as i64 - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// A coarse ego pose track from the valid fixes: one pose per distinct fix time, positioned by an
/// equirectangular projection around the first valid fix (x east, y north, metres), heading from
/// the course (`yaw = π/2 − course`, counter-clockwise from east). The pose time is the fix's
/// UTC minute and second put on the scans' clock the same way packet timestamps are (so it is
/// comparable with [`crate::types::Scan::timestamp_s`] of the same capture). After the last fix
/// the track dead-reckons as the live one does ([`PoseBuilder::recent_track`]): the sentences
/// arrive late, so a capture's last scans lie after its last fix, and holding that fix would
/// stop a vehicle at 15 m/s for up to 2 s (which is what it did). `None` without a valid fix.
pub fn pose_track(fixes: &[PositionFix]) -> Option<PoseTrack> {
    let mut b = PoseBuilder::default();
    for fix in fixes {
        b.push(fix);
    }
    b.recent_track(usize::MAX)
}

/// [`pose_track`]'s rule applied one fix at a time, for a live stream: the poses so far (one
/// per new valid fix, projected around the first), without keeping the fixes.
#[derive(Debug, Clone, Default)]
pub struct PoseBuilder {
    poses: Vec<Pose>,
    origin: Option<(f64, f64)>,
    last_fix_time: Option<f64>,
    /// Velocity over ground of the last fix (east, north), m/s.
    last_velocity_mps: [f64; 2],
    /// Heading rate between the last two fixes, rad/s (0 before the second).
    last_yaw_rate_rad_s: f64,
}

/// Metres per second in a knot.
const KNOT_MPS: f64 = 1852.0 / 3600.0;

/// How far ahead [`PoseBuilder::recent_track`] (and so [`pose_track`]) dead-reckons from the last
/// fix, seconds, after which the track holds the predicted pose: one fix interval of a 1 Hz GPS
/// plus the sentence's latency. The HDL-32E capture in the shared data shows that latency: the
/// fix of 22:02:43 first arrives 1.48 s after its time, so scans are up to 2 s past the newest
/// fix a receiver has.
const DEAD_RECKONING_S: f64 = 2.0;

impl PoseBuilder {
    /// Adds `fix` if it holds a valid sentence of a new fix time.
    pub fn push(&mut self, fix: &PositionFix) {
        let Some(g) = fix.gprmc.as_ref().filter(|g| g.valid) else {
            return;
        };
        if self.last_fix_time == Some(g.utc_time_of_day_s) {
            return; // the sensor repeats the sentence until the next fix
        }
        self.last_fix_time = Some(g.utc_time_of_day_s);
        let (lat0, lon0) = *self.origin.get_or_insert((g.latitude_deg, g.longitude_deg));
        let x = EARTH_RADIUS_M * (g.longitude_deg - lon0).to_radians() * lat0.to_radians().cos();
        let y = EARTH_RADIUS_M * (g.latitude_deg - lat0).to_radians();
        let toh_us = ((g.utc_time_of_day_s % 3600.0) * 1e6).round() as u32 % HOUR_US;
        let (s, c) = g.course_deg.to_radians().sin_cos();
        self.last_velocity_mps = [g.speed_knots * KNOT_MPS * s, g.speed_knots * KNOT_MPS * c];
        let pose = Pose {
            time_s: packet_time_s(toh_us, fix.time_s),
            x_m: x,
            y_m: y,
            z_m: 0.0,
            yaw_rad: crate::types::wrap_angle(
                std::f64::consts::FRAC_PI_2 - g.course_deg.to_radians(),
            ),
        };
        self.last_yaw_rate_rad_s = match self.poses.last() {
            Some(prev) if pose.time_s > prev.time_s => {
                crate::types::wrap_angle(pose.yaw_rad - prev.yaw_rad) / (pose.time_s - prev.time_s)
            }
            _ => 0.0,
        };
        self.poses.push(pose);
    }

    /// The poses so far, in arrival order.
    pub fn poses(&self) -> &[Pose] {
        &self.poses
    }

    /// Forgets all but the newest `n` poses once more than `2 n` are held (a live source that
    /// runs for days needs only the recent ones; the projection origin stays).
    pub fn keep_recent(&mut self, n: usize) {
        if self.poses.len() > 2 * n.max(1) {
            let drop = self.poses.len() - n.max(1);
            self.poses.drain(..drop);
        }
    }

    /// A live track: the last `n` poses (all projected around the same first fix) plus one
    /// dead-reckoned 2 s (`DEAD_RECKONING_S`) ahead from the last fix's speed and course and the
    /// heading rate of the last two fixes, so a scan after the last fix gets the pose the vehicle
    /// has moved on to, not the stale fix (at 15 m/s and 1 Hz that is up to 15 m). The heading
    /// matters as much: held at the last fix's course in a turn of 4°/s, it is 2° off half a
    /// second later, which moves an object 12 m away by 0.4 m (what the offline track, which
    /// interpolates to the next fix, does not do). `None` before the first valid fix.
    pub fn recent_track(&self, n: usize) -> Option<PoseTrack> {
        let from = self.poses.len().saturating_sub(n.max(1));
        let mut poses = self.poses[from..].to_vec();
        let last = *poses.last()?;
        // Constant speed and turn rate: the course turns linearly, the position follows the arc.
        let (v, w, t) = (
            self.last_velocity_mps,
            self.last_yaw_rate_rad_s,
            DEAD_RECKONING_S,
        );
        let (dx, dy) = if (w * t).abs() < 1e-9 {
            (v[0] * t, v[1] * t)
        } else {
            // The velocity vector rotated at rate w, integrated over [0, t].
            let (s, c) = (w * t).sin_cos();
            let (a, b) = (s / w, (1.0 - c) / w);
            (v[0] * a - v[1] * b, v[0] * b + v[1] * a)
        };
        poses.push(Pose {
            time_s: last.time_s + t,
            x_m: last.x_m + dx,
            y_m: last.y_m + dy,
            yaw_rad: crate::types::wrap_angle(last.yaw_rad + w * t),
            ..last
        });
        PoseTrack::new(poses).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fix(t: f64, lat: f64, lon: f64, knots: f64, course: f64) -> PositionFix {
        PositionFix {
            toh_us: ((t % 3600.0) * 1e6) as u32,
            time_s: t,
            gprmc: Some(Gprmc {
                utc_time_of_day_s: t,
                date: None,
                valid: true,
                latitude_deg: lat,
                longitude_deg: lon,
                speed_knots: knots,
                course_deg: course,
            }),
        }
    }

    #[test]
    fn live_track_dead_reckons_one_second_from_the_last_fix() {
        let mut b = PoseBuilder::default();
        assert!(b.recent_track(4).is_none());
        // Due east (course 90°) at 10 knots = 5.1444 m/s; the repeat of a fix adds nothing.
        b.push(&fix(100.0, 0.0, 0.0, 10.0, 90.0));
        b.push(&fix(100.0, 0.0, 0.0, 10.0, 90.0));
        assert_eq!(b.poses().len(), 1);
        let t = b.recent_track(4).unwrap();
        let v = 10.0 * 1852.0 / 3600.0;
        let p = t.at(100.5);
        assert!(
            (p.x_m - 0.5 * v).abs() < 1e-9 && p.y_m.abs() < 1e-9,
            "{p:?}"
        );
        // yaw is counter-clockwise from east: course 90° is yaw 0
        assert!(p.yaw_rad.abs() < 1e-12);
        // Beyond the dead-reckoning horizon (2 s) the track holds the predicted pose.
        assert!((t.at(104.0).x_m - 2.0 * v).abs() < 1e-9);
        // Heading north (course 0°) from a second fix 1 s later: the prediction starts north and
        // keeps turning at that rate (90°/s, counter-clockwise): 2 s on, it heads south, half a
        // circle of radius v / (π/2) west of the fix.
        b.push(&fix(101.0, 0.0, 0.0, 10.0, 0.0));
        let t = b.recent_track(4).unwrap();
        let end = t.at(103.0);
        let r = v / std::f64::consts::FRAC_PI_2;
        assert!(
            (end.x_m + 2.0 * r).abs() < 1e-9 && end.y_m.abs() < 1e-9,
            "{end:?}"
        );
        assert!((end.yaw_rad + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // The window keeps the last n fixes plus the prediction.
        assert_eq!(b.recent_track(1).unwrap().poses().len(), 2);
        assert_eq!(b.recent_track(9).unwrap().poses().len(), 3);
    }

    #[test]
    fn live_heading_follows_a_steady_turn_between_fixes() {
        // A car on a circle: 10 m/s, turning 4°/s counter-clockwise, starting east at the origin.
        let (v, w) = (10.0, 4f64.to_radians());
        let r = v / w;
        let on_circle = |tau: f64| {
            let (x, y) = (r * (w * tau).sin(), r * (1.0 - (w * tau).cos()));
            let deg = |m: f64| (m / EARTH_RADIUS_M).to_degrees();
            let course = 90.0 - (w * tau).to_degrees();
            fix(100.0 + tau, deg(y), deg(x), v / KNOT_MPS, course)
        };
        let mut b = PoseBuilder::default();
        b.push(&on_circle(0.0));
        b.push(&on_circle(1.0));
        let p = b.recent_track(4).unwrap().at(101.5);
        // The heading half a second after the last fix is the true one; held at the last
        // course, it would be 2° off.
        assert!((p.yaw_rad - 1.5 * w).abs() < 1e-6, "{p:?}");
        // The position lies on the chord to the arc's end point 2 s on, within its sagitta
        // (R (1 − cos w) ≈ v·w/2) of the circle; the end point itself is on it.
        let (tx, ty) = (r * (1.5 * w).sin(), r * (1.0 - (1.5 * w).cos()));
        let err = (p.x_m - tx).hypot(p.y_m - ty);
        assert!(err < v * w / 2.0, "{err} m");
        let end = b.recent_track(4).unwrap().at(103.0);
        let (ex, ey) = (r * (3.0 * w).sin(), r * (1.0 - (3.0 * w).cos()));
        assert!((end.x_m - ex).hypot(end.y_m - ey) < 1e-3, "{end:?}");
    }

    #[test]
    fn the_file_track_dead_reckons_past_its_last_fix() {
        // Two fixes 1 s apart due east at 10 knots: a scan 0.6 s after the second is 0.6 s of
        // driving further on, not held at the second fix.
        let v = 10.0 * KNOT_MPS;
        let east = (v / EARTH_RADIUS_M).to_degrees();
        let t = pose_track(&[
            fix(100.0, 0.0, 0.0, 10.0, 90.0),
            fix(101.0, 0.0, east, 10.0, 90.0),
        ])
        .unwrap();
        assert!((t.at(100.5).x_m - 0.5 * v).abs() < 1e-6);
        assert!(
            (t.at(101.6).x_m - 1.6 * v).abs() < 1e-6,
            "{:?}",
            t.at(101.6)
        );
    }

    #[test]
    fn parses_the_capture_sentence_by_hand() {
        let g =
            parse_gprmc("$GPRMC,220243,A,3708.5809,N,12139.7813,W,028.8,158.3,111212,013.8,E,D*03")
                .unwrap();
        assert!(g.valid);
        assert!((g.latitude_deg - (37.0 + 8.5809 / 60.0)).abs() < 1e-12);
        assert!((g.longitude_deg + (121.0 + 39.7813 / 60.0)).abs() < 1e-12);
        assert_eq!(g.speed_knots, 28.8);
        assert_eq!(g.course_deg, 158.3);
        assert_eq!(g.date, Some((2012, 12, 11)));
        // 2012-12-11 22:02:43 UTC = 1355263363 (date -u -d @1355263363)
        assert_eq!(g.unix_time_s(), Some(1_355_263_363.0));
        assert!((g.speed_m_s() - 14.816).abs() < 1e-3);
    }

    #[test]
    fn rejects_bad_checksum_and_garbage() {
        assert!(parse_gprmc(
            "$GPRMC,220243,A,3708.5809,N,12139.7813,W,028.8,158.3,111212,013.8,E,D*04"
        )
        .is_err());
        assert!(parse_gprmc("$GPRMC,,,,").is_err());
        assert!(parse_gprmc("$GPRMC,2é0243,A").is_err());
        assert!(parse_position_packet(&[0u8; 100], 0.0).is_err());
        let zeros = parse_position_packet(&[0u8; 512], 0.0).unwrap();
        assert!(zeros.gprmc.is_none());
    }

    #[test]
    fn pose_heading_follows_course() {
        let mk = |t: f64, lat: f64| PositionFix {
            toh_us: 0,
            time_s: t,
            gprmc: Some(Gprmc {
                utc_time_of_day_s: t,
                date: None,
                valid: true,
                latitude_deg: lat,
                longitude_deg: 10.0,
                speed_knots: 1.0,
                course_deg: 180.0,
            }),
        };
        let track = pose_track(&[mk(1.0, 50.0), mk(2.0, 50.0 - 1e-4)]).unwrap();
        let p = track.poses();
        // The two fixes and the pose dead-reckoned after the last.
        assert_eq!(p.len(), 3);
        // 1e-4° of latitude south = 11.12 m; course 180° (south) = yaw −π/2.
        assert!((p[1].y_m + 11.119).abs() < 0.01, "{}", p[1].y_m);
        assert!((p[1].yaw_rad + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
