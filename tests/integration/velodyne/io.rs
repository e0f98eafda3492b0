//! Velodyne encoding round trip, bad captures, and live replay over loopback.

use std::io::Cursor;
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4};
use std::time::Duration;

use crate::common::data_file;
use lidartrack::sensor::pcap::{CaptureFilter, CaptureSource, PcapReader, PcapWriter};
use lidartrack::sensor::udp::{replay, UdpSource};
use lidartrack::sensor::velodyne::calibration::Calibration;
use lidartrack::sensor::velodyne::encode::encode_hdl32e;
use lidartrack::sensor::velodyne::{decode_packets, DecodeOptions};
use lidartrack::source::ScanSource;
use lidartrack::types::{Point, Scan, SensorModel};

/// Synthetic points on the HDL-32E's rays: every ring, pseudo-random azimuths and ranges.
fn synthetic_scans(n_scans: usize) -> Vec<Scan> {
    let calib = Calibration::builtin(SensorModel::Hdl32e).unwrap();
    let mut elev = [0f64; 32];
    for l in &calib.lasers {
        elev[l.ring as usize] = l.vert_rad;
    }
    let mut state = 12345u64;
    let mut rnd = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n_scans)
        .map(|s| {
            let mut points = Vec::new();
            // one point per ring in each of 300 azimuth sectors keeps the column slots apart
            for sector in 0..300 {
                for ring in 0..32u16 {
                    if rnd() < 0.3 {
                        continue;
                    }
                    let az = (sector as f64 + 0.2 + 0.6 * rnd()) / 300.0 * std::f64::consts::TAU;
                    let r = 1.0 + 80.0 * rnd();
                    let e = elev[ring as usize];
                    points.push(Point {
                        x: (r * e.cos() * az.cos()) as f32,
                        y: (r * e.cos() * az.sin()) as f32,
                        z: (r * e.sin()) as f32,
                        intensity: (rnd() * 255.0).floor() as f32,
                        ring,
                        azimuth_rad: az as f32,
                        range_m: r as f32,
                        time_offset_s: 0.0,
                    });
                }
            }
            Scan {
                timestamp_s: 1_700_000_000.0 + s as f64 * 0.1,
                sensor: SensorModel::Hdl32e,
                points,
                partial: false,
            }
        })
        .collect()
}

fn pcap_bytes(packets: &[(f64, Vec<u8>)]) -> Vec<u8> {
    let src = SocketAddrV4::new(Ipv4Addr::new(192, 168, 1, 201), 2368);
    let dst = SocketAddrV4::new(Ipv4Addr::BROADCAST, 2368);
    let mut w = PcapWriter::new(Vec::new(), "mem").unwrap();
    for (t, b) in packets {
        w.write_udp(*t, src, dst, b).unwrap();
    }
    w.finish().unwrap()
}

#[test]
fn encode_decode_round_trip_within_quantisation() {
    let scans = synthetic_scans(3);
    let enc = encode_hdl32e(&scans, 10.0).unwrap();
    assert_eq!(enc.dropped, 0);
    let packets: Vec<(f64, Vec<u8>)> = enc
        .packets
        .iter()
        .map(|p| (p.time_s, p.bytes.clone()))
        .collect();
    // through a pcap file and the capture reader
    let bytes = pcap_bytes(&packets);
    let reader = PcapReader::from_reader("round-trip.pcap", Cursor::new(bytes)).unwrap();
    let mut src =
        CaptureSource::from_reader(reader, DecodeOptions::default(), CaptureFilter::default());
    let mut decoded = Vec::new();
    while let Some(s) = src.next_scan() {
        decoded.push(s.unwrap());
    }
    assert_eq!(src.model(), Some(SensorModel::Hdl32e));
    assert!(src.warnings().is_empty(), "{:?}", src.warnings());
    assert_eq!(src.skipped().total(), 0, "{}", src.skipped());
    // Revolutions start at azimuth 0 = the cut: the scans come back whole.
    assert_eq!(
        decoded.len(),
        scans.len(),
        "{:?}",
        decoded.iter().map(|s| s.points.len()).collect::<Vec<_>>()
    );
    let step_rad = (360.0f64 * 10.0 * 46.08e-6).to_radians();
    for (a, b) in scans.iter().zip(&decoded) {
        assert_eq!(a.points.len(), b.points.len());
        let key = |p: &Point| (p.ring, (p.azimuth_rad * 1e4) as i64);
        let mut pa = a.points.clone();
        let mut pb = b.points.clone();
        // match points by ring and nearest azimuth: sort both by (ring, azimuth)
        pa.sort_by_key(key);
        pb.sort_by_key(key);
        for (p, q) in pa.iter().zip(&pb) {
            assert_eq!(p.ring, q.ring);
            assert!(
                (p.range_m - q.range_m).abs() <= 0.001 + 1e-5 * p.range_m,
                "{} {}",
                p.range_m,
                q.range_m
            );
            let mut d = (p.azimuth_rad - q.azimuth_rad).abs() as f64;
            d = d.min(std::f64::consts::TAU - d);
            assert!(d <= step_rad / 2.0 + 0.0002, "azimuth {d} rad");
            assert_eq!(p.intensity, q.intensity);
            let pos =
                ((p.x - q.x).powi(2) + (p.y - q.y).powi(2) + (p.z - q.z).powi(2)).sqrt() as f64;
            assert!(
                pos <= 0.0011 + p.range_m as f64 * (step_rad / 2.0 + 0.0002),
                "{pos}"
            );
        }
        // Time offsets span one revolution at 10 Hz.
        let span = b
            .points
            .iter()
            .map(|p| p.time_offset_s)
            .fold(0f32, f32::max);
        assert!((span - 0.1).abs() < 0.001, "{span}");
    }
    // Consecutive scans 0.1 s apart on the decoded clock.
    assert!((decoded[1].timestamp_s - decoded[0].timestamp_s - 0.1).abs() < 1e-4);
}

#[test]
fn lost_packets_are_counted_not_fatal() {
    let scans = synthetic_scans(2);
    let enc = encode_hdl32e(&scans, 10.0).unwrap();
    let kept: Vec<(f64, &[u8])> = enc
        .packets
        .iter()
        .enumerate()
        .filter(|(i, _)| !(100..105).contains(i) && *i != 200)
        .map(|(_, p)| (p.time_s, p.bytes.as_slice()))
        .collect();
    let d = decode_packets(&DecodeOptions::default(), kept).unwrap();
    let lost = d
        .skipped
        .iter()
        .find(|(r, _)| r.contains("lost"))
        .map(|(_, n)| n);
    assert_eq!(lost, Some(6));
    assert_eq!(d.scans.len(), 2);
    assert!(
        d.scans.iter().all(|s| s.partial),
        "a scan with a gap is not whole"
    );
}

#[test]
fn bad_captures_give_errors_or_counted_skips() {
    // wrong magic
    let e = PcapReader::from_reader(
        "junk.pcap",
        Cursor::new(b"hello world, not a capture!".to_vec()),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(
        e.contains("junk.pcap: byte 0") && e.contains("magic"),
        "{e}"
    );
    // empty and cut-short header
    let e = PcapReader::from_reader("empty.pcap", Cursor::new(Vec::new()))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("empty.pcap") && e.contains("empty"), "{e}");
    let good = pcap_bytes(&[(1.0, vec![0u8; 1206])]);
    let e = PcapReader::from_reader("short.pcap", Cursor::new(good[..10].to_vec()))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("short.pcap") && e.contains("byte 0"), "{e}");

    // A capture with every kind of bad packet, then good ones: skips counted, good ones decoded.
    let scans = synthetic_scans(1);
    let enc = encode_hdl32e(&scans, 10.0).unwrap();
    let mut packets: Vec<(f64, Vec<u8>)> = Vec::new();
    let mut bad_flag = enc.packets[0].bytes.clone();
    bad_flag[100] = 0;
    let mut bad_az = enc.packets[0].bytes.clone();
    bad_az[102..104].copy_from_slice(&40000u16.to_le_bytes());
    packets.push((0.5, bad_flag));
    packets.push((0.5, bad_az));
    packets.push((0.5, vec![1u8; 1000]));
    packets.push((0.5, Vec::new()));
    for p in &enc.packets {
        packets.push((p.time_s, p.bytes.clone()));
    }
    let mut bytes = pcap_bytes(&packets);
    // append a record for another port and a truncated final record
    let other = {
        let mut w = PcapWriter::new(Vec::new(), "o").unwrap();
        w.write_udp(
            2.0,
            SocketAddrV4::new(Ipv4Addr::LOCALHOST, 53),
            SocketAddrV4::new(Ipv4Addr::LOCALHOST, 53),
            b"dns?",
        )
        .unwrap();
        w.write_udp(
            2.0,
            SocketAddrV4::new(Ipv4Addr::LOCALHOST, 1),
            SocketAddrV4::new(Ipv4Addr::LOCALHOST, 2368),
            &[0u8; 1206],
        )
        .unwrap();
        w.finish().unwrap()
    };
    bytes.extend_from_slice(&other[24..other.len() - 600]);
    let reader = PcapReader::from_reader("bad.pcap", Cursor::new(bytes)).unwrap();
    let mut src =
        CaptureSource::from_reader(reader, DecodeOptions::default(), CaptureFilter::default());
    let mut n = 0;
    while let Some(s) = src.next_scan() {
        n += s.unwrap().points.len();
    }
    assert_eq!(n, scans[0].points.len());
    let sk = src.skipped();
    let count = |needle: &str| {
        sk.iter()
            .filter(|(r, _)| r.contains(needle))
            .map(|(_, c)| c)
            .sum::<u64>()
    };
    assert_eq!(count("bad block flag"), 1, "{sk}");
    assert_eq!(count("azimuth out of range"), 1, "{sk}");
    assert_eq!(count("wrong-length data packet"), 2, "{sk}");
    assert_eq!(count("other port"), 1, "{sk}");
    assert_eq!(count("truncated record"), 1, "{sk}");
    assert!(
        src.warnings().iter().any(|w| w.contains("bad.pcap: byte")),
        "{:?}",
        src.warnings()
    );

    // Unrelated traffic only: no scans, every packet counted, no error.
    let mut w = PcapWriter::new(Vec::new(), "dns").unwrap();
    for i in 0..5 {
        let a = SocketAddrV4::new(Ipv4Addr::LOCALHOST, 53);
        w.write_udp(i as f64, a, a, b"query").unwrap();
    }
    let reader = PcapReader::from_reader("dns.pcap", Cursor::new(w.finish().unwrap())).unwrap();
    let mut src =
        CaptureSource::from_reader(reader, DecodeOptions::default(), CaptureFilter::default());
    assert!(src.next_scan().is_none());
    assert_eq!(src.skipped().total(), 5);
}

#[test]
fn pcapng_and_linux_cooked_captures_read_like_pcap() {
    // Build pcapng (SHB, IDB linktype SLL) by hand around one encoded packet.
    let enc = encode_hdl32e(&synthetic_scans(1), 10.0).unwrap();
    let payload = &enc.packets[3].bytes;
    let mut frame = vec![0u8; 16];
    frame[14..16].copy_from_slice(&0x0800u16.to_be_bytes());
    let mut ip = vec![0x45, 0];
    ip.extend_from_slice(&((28 + payload.len()) as u16).to_be_bytes());
    ip.extend_from_slice(&[
        0, 0, 0x40, 0, 64, 17, 0, 0, 192, 168, 1, 201, 255, 255, 255, 255,
    ]);
    ip.extend_from_slice(&2368u16.to_be_bytes());
    ip.extend_from_slice(&2368u16.to_be_bytes());
    ip.extend_from_slice(&((8 + payload.len()) as u16).to_be_bytes());
    ip.extend_from_slice(&[0, 0]);
    ip.extend_from_slice(payload);
    frame.extend_from_slice(&ip);
    let mut ng = Vec::new();
    let block = |t: u32, body: &[u8]| {
        let len = 12 + body.len().div_ceil(4) * 4;
        let mut b = t.to_le_bytes().to_vec();
        b.extend_from_slice(&(len as u32).to_le_bytes());
        b.extend_from_slice(body);
        while b.len() < len - 4 {
            b.push(0);
        }
        b.extend_from_slice(&(len as u32).to_le_bytes());
        b
    };
    let mut shb = 0x1A2B3C4Du32.to_le_bytes().to_vec();
    shb.extend_from_slice(&1u16.to_le_bytes());
    shb.extend_from_slice(&0u16.to_le_bytes());
    shb.extend_from_slice(&(-1i64).to_le_bytes());
    ng.extend(block(0x0A0D0D0A, &shb));
    let mut idb = 113u16.to_le_bytes().to_vec();
    idb.extend_from_slice(&[0, 0]);
    idb.extend_from_slice(&65535u32.to_le_bytes());
    ng.extend(block(1, &idb));
    let t_us = (enc.packets[3].time_s * 1e6).round() as u64;
    let mut epb = 0u32.to_le_bytes().to_vec();
    epb.extend_from_slice(&((t_us >> 32) as u32).to_le_bytes());
    epb.extend_from_slice(&(t_us as u32).to_le_bytes());
    epb.extend_from_slice(&(frame.len() as u32).to_le_bytes());
    epb.extend_from_slice(&(frame.len() as u32).to_le_bytes());
    epb.extend_from_slice(&frame);
    ng.extend(block(6, &epb));
    let mut r = PcapReader::from_reader("ng.pcapng", Cursor::new(ng)).unwrap();
    let d = r.next_datagram().expect("one datagram");
    assert_eq!(d.payload, payload.as_slice());
    assert_eq!(d.dst.port(), 2368);
    assert!((d.time_s - enc.packets[3].time_s).abs() < 2e-6);
    assert!(r.next_datagram().is_none());
}

#[test]
fn live_replay_on_loopback_equals_the_file() {
    let Some(path) = data_file("live_replay", "velodyne/hdl32e_drive.pcap") else {
        return;
    };
    let mut file =
        CaptureSource::open(&path, DecodeOptions::default(), CaptureFilter::default()).unwrap();
    let mut expected = Vec::new();
    while let Some(s) = file.next_scan() {
        expected.push(s.unwrap());
    }
    let local: SocketAddr = "127.0.0.1:0".parse().unwrap();
    let mut live = UdpSource::bind(local, DecodeOptions::default())
        .unwrap()
        .with_idle_timeout(Duration::from_secs(3));
    let to = live.local_addr().unwrap();
    let sender = {
        let path = path.clone();
        std::thread::spawn(move || {
            replay(&path, to, None, 1.0, None, &CaptureFilter::default()).unwrap()
        })
    };
    let mut got = Vec::new();
    while let Some(s) = live.next_scan() {
        got.push(s.unwrap());
    }
    let stats = sender.join().unwrap();
    assert_eq!(stats.sent, 876);
    // ~0.48 s of capture at rate 1.0
    assert!(
        stats.duration_s > 0.4 && stats.duration_s < 5.0,
        "{}",
        stats.duration_s
    );
    // Loopback may drop datagrams on a loaded machine: then they are counted, never fatal.
    assert!(live.received() + live.lost_packets() <= 876);
    assert!(live.received() > 0);
    if live.received() < 876 {
        eprintln!(
            "loopback delivered {} of 876 packets ({} counted lost); skipping the equality check",
            live.received(),
            live.lost_packets()
        );
        assert!(!got.is_empty());
        return;
    }
    assert_eq!(live.lost_packets(), 0);
    assert_eq!(got.len(), expected.len());
    for (a, b) in expected.iter().zip(&got) {
        assert_eq!(a.points, b.points);
        assert_eq!(a.partial, b.partial);
        // Same sensor clock within the hour; the hour comes from each receiver's own clock.
        assert!(((a.timestamp_s - b.timestamp_s).rem_euclid(3600.0)).abs() < 1e-6);
    }
}

#[test]
fn cut_angle_and_hour_rollover() {
    use lidartrack::sensor::velodyne::packet_time_s;
    // 59:59.999 past the hour, received just after the next hour began: the earlier hour.
    assert!(
        (packet_time_s(3_599_999_000, 5.0 * 3600.0 + 0.5) - (4.0 * 3600.0 + 3599.999)).abs() < 1e-6
    );
    assert!((packet_time_s(1_000, 5.0 * 3600.0 - 0.5) - (5.0 * 3600.0 + 0.001)).abs() < 1e-6);

    // Cut at 90° (sensor convention, clockwise from forward = −y side, azimuth_rad 3π/2).
    let enc = encode_hdl32e(&synthetic_scans(3), 10.0).unwrap();
    let options = DecodeOptions {
        cut_azimuth_deg: 90.0,
        ..DecodeOptions::default()
    };
    let d = decode_packets(
        &options,
        enc.packets.iter().map(|p| (p.time_s, p.bytes.as_slice())),
    )
    .unwrap();
    let full: Vec<&Scan> = d.scans.iter().filter(|s| !s.partial).collect();
    assert_eq!(
        full.len(),
        2,
        "{:?}",
        d.scans.iter().map(|s| s.partial).collect::<Vec<_>>()
    );
    for s in full {
        let first = s
            .points
            .iter()
            .min_by(|a, b| a.time_offset_s.total_cmp(&b.time_offset_s))
            .unwrap();
        let expect = 1.5 * std::f32::consts::PI;
        assert!(
            (first.azimuth_rad - expect).abs() < 0.01,
            "{}",
            first.azimuth_rad
        );
    }
}

#[test]
fn live_position_packets_on_a_second_socket() {
    let Some(path) = data_file("live_positions", "velodyne/hdl32e_drive.pcap") else {
        return;
    };
    let mut file =
        CaptureSource::open(&path, DecodeOptions::default(), CaptureFilter::default()).unwrap();
    while let Some(s) = file.next_scan() {
        s.unwrap();
    }
    let expected = file.positions().to_vec();
    assert_eq!(expected.len(), 100);
    let mut reader = PcapReader::open(&path).unwrap();
    let (mut data, mut position) = (Vec::new(), Vec::new());
    while let Some(d) = reader.next_datagram() {
        match d.dst.port() {
            2368 => data.push(d.payload.to_vec()),
            8308 => position.push(d.payload.to_vec()),
            _ => {}
        }
    }
    let local: SocketAddr = "127.0.0.1:0".parse().unwrap();
    let mut live = UdpSource::bind(local, DecodeOptions::default())
        .unwrap()
        .with_position_socket(local)
        .unwrap()
        .with_idle_timeout(Duration::from_secs(2));
    let (to_data, to_position) = (live.local_addr().unwrap(), live.position_addr().unwrap());
    assert_ne!(to_data, to_position);
    let sender = std::thread::spawn(move || {
        let s = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        // 100 × 512 bytes: well within a socket's receive buffer
        for p in &position {
            s.send_to(p, to_position).unwrap();
        }
        s.send_to(b"not a position packet", to_position).unwrap();
        for p in data.iter().take(100) {
            s.send_to(p, to_data).unwrap();
            std::thread::sleep(Duration::from_micros(500));
        }
    });
    while let Some(s) = live.next_scan() {
        s.unwrap();
    }
    sender.join().unwrap();
    let got = live.positions();
    assert_eq!(got.len(), expected.len());
    for (a, b) in expected.iter().zip(got) {
        assert_eq!(a.toh_us, b.toh_us);
        assert_eq!(a.gprmc, b.gprmc);
    }
    assert!(expected.iter().any(|f| f.gprmc.is_some()));
    // The poses built as the fixes arrived are the file's (same projection and origin; the
    // time differs only by the hour each clock puts the sensor's µs-past-the-hour into).
    let (lp, fp) = (live.pose_track().unwrap(), file.pose_track().unwrap());
    assert_eq!(lp.poses().len(), fp.poses().len());
    for (a, b) in lp.poses().iter().zip(fp.poses()) {
        assert_eq!((a.x_m, a.y_m, a.yaw_rad), (b.x_m, b.y_m, b.yaw_rad));
        assert!(((a.time_s - b.time_s).rem_euclid(3600.0) + 1e-6) % 3600.0 < 2e-6);
    }
    assert!(live.live_poses().is_some());
    let skipped = live.skipped();
    assert_eq!(
        skipped
            .iter()
            .find(|(k, _)| *k == "wrong-length position packet")
            .map(|(_, v)| v),
        Some(1),
        "{skipped}"
    );
}

/// A record stamped 10⁶ s after the one before it (a broken timestamp) must not stall the
/// replay for days: the gap is capped at the given maximum, counted and reported; with no cap
/// the wait would be honoured (not run here: it would take 11 days).
#[test]
fn replay_caps_long_gaps_between_records() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("gap.pcap");
    let src = SocketAddrV4::new(Ipv4Addr::new(192, 168, 1, 201), 2368);
    let dst = SocketAddrV4::new(Ipv4Addr::new(127, 0, 0, 1), 2368);
    let mut w = PcapWriter::create(&path).unwrap();
    for t in [0.0, 0.1, 1.0e6, 1.0e6 + 0.1] {
        w.write_udp(t, src, dst, &[0u8; 1206]).unwrap();
    }
    w.finish().unwrap();
    // A socket that receives and never reads: the sends go somewhere real.
    let sink = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let to = sink.local_addr().unwrap();
    let stats = replay(&path, to, None, 1.0, Some(0.2), &CaptureFilter::default()).unwrap();
    assert_eq!(stats.sent, 4);
    assert_eq!(stats.capped_gaps, 1);
    assert!(
        (stats.capped_s - (1.0e6 - 0.1 - 0.2)).abs() < 1e-3, // the gap 0.1 s → 10⁶ s, less 0.2 s kept
        "{}",
        stats.capped_s
    );
    // 0.1 + 0.2 + 0.1 s of schedule.
    assert!(
        stats.duration_s > 0.35 && stats.duration_s < 5.0,
        "{}",
        stats.duration_s
    );
    let e = replay(
        &path,
        to,
        None,
        1.0,
        Some(f64::NAN),
        &CaptureFilter::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("gap"), "{e}");
}
