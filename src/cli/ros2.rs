//! `lidartrack ros2`: the live ROS 2 node. Flags → [`lidartrack::ros2::NodeOptions`], then
//! [`lidartrack::ros2::run_node`] until Ctrl-C/SIGTERM; the status lines go to stderr.

use std::net::IpAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Context;
use clap::{Args, ValueEnum};
use lidartrack::config::Config;
use lidartrack::ros2::{run_node, NodeOptions, PointsType, PoseInput};

#[derive(Debug, Clone, Copy, ValueEnum)]
enum PointsTypeArg {
    /// sensor_msgs/msg/PointCloud2 (any driver's field layout).
    Pointcloud2,
    /// velodyne_msgs/msg/VelodyneScan (raw packets, decoded here).
    VelodyneScan,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum PoseArg {
    /// nav_msgs/msg/Odometry on --odom-topic.
    Odom,
    /// /tf and /tf_static, the chain --world-frame -> --vehicle-frame.
    Tf,
    /// No ego pose: the vehicle frame is the world frame (a vehicle standing still).
    None,
}

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  lidartrack ros2 --points /velodyne_points --odom-topic /odom\n  \
    lidartrack ros2 --points /sensing/lidar/top/pointcloud --pose tf --world-frame map --vehicle-frame base_link\n  \
    lidartrack ros2 --points /velodyne_packets --points-type velodyne-scan --sensor hdl32e --out out/live\n\n\
Publishes autoware_perception_msgs/msg/TrackedObjects on --objects-topic, visualization_msgs/msg/MarkerArray\n\
on --markers-topic (world frame, stamped with each cloud's stamp) and diagnostic_msgs/msg/DiagnosticArray\n\
on /diagnostics once a second. DDS domain from --domain-id (else ROS_DOMAIN_ID, else 0); by default\n\
every network interface is used, --only-network 192.168.1.10 keeps DDS on one. Ctrl-C or SIGTERM ends\n\
the node; with --out it writes tracks.csv and tracks.jsonl as `run` does."
)]
pub struct Ros2Args {
    /// Points topic.
    #[arg(long = "points", default_value = "/points", value_name = "TOPIC")]
    points_topic: String,
    /// Message type of the points topic.
    #[arg(long, value_enum, default_value_t = PointsTypeArg::Pointcloud2)]
    points_type: PointsTypeArg,
    /// Subscribe to the points reliably (default best effort, the sensor-data QoS drivers
    /// publish with; a reliable publisher matches either).
    #[arg(long)]
    points_reliable: bool,
    /// Where the ego pose comes from.
    #[arg(long, value_enum, default_value_t = PoseArg::Odom)]
    pose: PoseArg,
    /// Odometry topic (with --pose odom).
    #[arg(long, default_value = "/odom", value_name = "TOPIC")]
    odom_topic: String,
    /// World frame: the outputs' frame and the top of the /tf chain.
    #[arg(long, default_value = "map", value_name = "FRAME")]
    world_frame: String,
    /// Vehicle frame: the bottom of the /tf chain.
    #[arg(long, default_value = "base_link", value_name = "FRAME")]
    vehicle_frame: String,
    /// How long a cloud waits for a pose at or after its stamp, seconds.
    #[arg(long, default_value_t = 0.1, value_name = "SECONDS", value_parser = parse_wait)]
    pose_wait: f64,
    /// TrackedObjects topic.
    #[arg(long, default_value = "/lidartrack/objects", value_name = "TOPIC")]
    objects_topic: String,
    /// MarkerArray topic.
    #[arg(long, default_value = "/lidartrack/markers", value_name = "TOPIC")]
    markers_topic: String,
    /// DiagnosticArray topic.
    #[arg(long, default_value = "/diagnostics", value_name = "TOPIC")]
    diagnostics_topic: String,
    /// Node name.
    #[arg(long, default_value = "lidartrack", value_name = "NAME")]
    node_name: String,
    /// DDS domain id (default: ROS_DOMAIN_ID, else 0).
    #[arg(long, value_name = "ID", value_parser = clap::value_parser!(u16).range(0..=232))]
    domain_id: Option<u16>,
    /// Use only the network interface with this address (repeatable; e.g. 127.0.0.1 to stay
    /// on this machine).
    #[arg(long, value_name = "IP")]
    only_network: Vec<IpAddr>,
    /// End after this many seconds without a cloud (default: run until Ctrl-C).
    #[arg(long, value_name = "SECONDS", value_parser = parse_wait)]
    idle_timeout: Option<f64>,
    /// Seconds between status lines and diagnostics.
    #[arg(long, default_value_t = 1.0, value_name = "SECONDS", value_parser = parse_period)]
    status_period: f64,
    #[command(flatten)]
    sensor: super::flags::SensorFlag,
    #[command(flatten)]
    config: super::flags::ConfigFlag,
    #[command(flatten)]
    mode: super::flags::ModeFlag,
    /// Also write tracks.csv and tracks.jsonl here when the node ends.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

fn parse_wait(s: &str) -> Result<f64, String> {
    super::number(
        s,
        |v| (0.0..=86_400.0).contains(&v),
        "in [0, 86400] seconds",
    )
}

fn parse_period(s: &str) -> Result<f64, String> {
    super::number(
        s,
        |v| (0.05..=3600.0).contains(&v),
        "in [0.05, 3600] seconds",
    )
}

pub fn run(args: Ros2Args) -> anyhow::Result<()> {
    let cfg = args
        .config
        .resolve(Config::default, Some(&args.sensor), Some(&args.mode))?;
    let opts = NodeOptions {
        node_name: args.node_name.clone(),
        domain_id: match args.domain_id {
            Some(d) => d,
            None => lidartrack::ros2::domain_id_from_env()?,
        },
        only_networks: args.only_network.clone(),
        points_topic: args.points_topic.clone(),
        points_type: match args.points_type {
            PointsTypeArg::Pointcloud2 => PointsType::PointCloud2,
            PointsTypeArg::VelodyneScan => PointsType::VelodyneScan,
        },
        points_reliable: args.points_reliable,
        pose: match args.pose {
            PoseArg::Odom => PoseInput::Odometry(args.odom_topic.clone()),
            PoseArg::Tf => PoseInput::Tf,
            PoseArg::None => PoseInput::None,
        },
        world_frame: args.world_frame.clone(),
        vehicle_frame: args.vehicle_frame.clone(),
        pose_wait_s: args.pose_wait,
        objects_topic: args.objects_topic.clone(),
        markers_topic: args.markers_topic.clone(),
        diagnostics_topic: args.diagnostics_topic.clone(),
        status_period_s: args.status_period,
        idle_timeout_s: args.idle_timeout,
        out_dir: args.out.clone(),
    };
    // Ctrl-C (SIGINT), SIGTERM and SIGHUP end the node cleanly (files written, exit 0); a
    // second signal exits at once with 130.
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || {
        if s.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    })
    .context("installing the Ctrl-C handler")?;
    let report = run_node(
        &opts,
        &cfg,
        Some(&stop),
        Box::new(|line| eprintln!("lidartrack ros2: {line}")),
    )?;
    if let Some(p) = report.stats.last_problem.as_deref() {
        eprintln!("lidartrack ros2: last problem: {p}");
    }
    println!(
        "{} frames tracked, {} confirmed tracks, {} clouds skipped ({}){}",
        report.frames,
        report.confirmed_tracks,
        report.stats.skipped.total(),
        report.stats.skipped,
        match &args.out {
            Some(d) => format!("; wrote {}", d.join("tracks.csv").display()),
            None => String::new(),
        }
    );
    Ok(())
}
