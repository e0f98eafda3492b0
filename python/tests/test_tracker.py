"""Tracker and Pipeline against `lidartrack run` on the same simulated recording: the rows of
tracks.csv, formatted as the CLI formats them, must be the same text."""

import numpy as np

import lidartrack

HEADER = "frame,id,x,y,time_s,vx,vy,status,moving,motion,hits,age_s,class,class_p"


def csv_text(rows_per_frame):
    """tracks.csv as `lidartrack run` writes it (output/tracks.rs)."""
    lines = [HEADER]
    for t in rows_per_frame:
        for i in range(len(t)):
            lines.append(
                f"{t['frame'][i]},{t['id'][i]},{t['x'][i]:.4f},{t['y'][i]:.4f},"
                f"{t['time_s'][i]:.6f},{t['vx'][i]:.4f},{t['vy'][i]:.4f},{t['status'][i]},"
                f"{int(t['moving'][i])},{t['motion'][i]},{t['hits'][i]},{t['age_s'][i]:.3f},"
                f"{t['class'][i]},{t['class_p'][i]:.3f}"
            )
    return "\n".join(lines) + "\n"


def test_tracker_on_segments_equals_the_cli_run(sim, cli, tmp_path):
    # The Tracker is given one pose per frame; the CLI deskews each segment with the pose at its
    # firing time. Without deskewing both place segments alike, so the rows must be identical.
    cfg = lidartrack.Config()
    cfg.sensor.deskew = False
    # A Tracker fed Detections has no scan history, so no free-space motion evidence: compare
    # it with a run that gathers none either.
    cfg.motion.enabled = False
    # Nor are Detections classified: compare with a run that classifies nothing.
    cfg.classification.enabled = False
    cfg.dump(tmp_path / "nodeskew.toml")
    cli("run", "--input", sim, "--config", tmp_path / "nodeskew.toml", "--out", tmp_path / "run")
    want = (tmp_path / "run" / "tracks.csv").read_text()

    inp = lidartrack.open(sim, config=cfg)
    tracker = lidartrack.Tracker(cfg)
    frames = []
    for scan in inp:
        det = lidartrack.detect(scan, config=cfg)
        frames.append(tracker.update(scan.timestamp_s, inp.pose_at(scan.timestamp_s), det))
    assert tracker.frames == 60
    got = csv_text(frames)
    assert got.count("\n") > 50, "the scenario should give confirmed tracks"
    assert got == want


def test_pipeline_equals_the_cli_run(sim, cli, tmp_path):
    cli("run", "--input", sim, "--out", tmp_path / "run")
    want = (tmp_path / "run" / "tracks.csv").read_text()
    result = lidartrack.Pipeline().run(sim)
    assert result.frames == 60
    assert csv_text([result.tracks]) == want
    # Scan by scan, with the input's poses, gives the same rows.
    inp = lidartrack.open(sim)
    pipe = lidartrack.Pipeline()
    frames = [pipe.process(scan, inp.poses)[0] for scan in inp]
    assert csv_text(frames) == want


def test_external_boxes_follow_a_walker():
    # A person walking left at 1.2 m/s, 8 m ahead of a parked vehicle (as the library's doc).
    tracker = lidartrack.Tracker()
    for k in range(10):
        t = 0.1 * k
        rows = tracker.update(t, (0.0, 0.0, 0.0), np.array([[8.0, -2.0 + 1.2 * t]]))
    assert len(rows) == 1 and rows["status"][0] == "confirmed"
    assert abs(rows["y"][0] - (-2.0 + 1.2 * 0.9)) < 0.05
    assert abs(rows["vy"][0] - 1.2) < 0.3
