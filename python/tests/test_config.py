"""Config: the documented defaults, TOML round trip."""

import lidartrack


def test_defaults_and_docs_are_the_cli_s(cli):
    cfg = lidartrack.Config()
    assert cfg.to_toml() == cli("config", "--print-default").stdout
    assert cfg.detection.radius_m == 0.3  # the paper's r
    assert "RBNN-2" in cfg.detection.help("radius_m")
    docs = lidartrack.Config.docs()
    assert set(docs) == {
        "sensor", "detection", "classification", "motion", "resegmentation", "tracking", "velodyne",
    }
    assert cfg.resegmentation.method == "kmeans"


def test_toml_round_trip(tmp_path):
    cfg = lidartrack.Config(detection={"radius_m": 0.4})
    cfg.tracking.association = "conventional"
    cfg.dump(tmp_path / "c.toml")
    back = lidartrack.Config.load(tmp_path / "c.toml")
    assert back == cfg and back.detection.radius_m == 0.4
    assert lidartrack.Config.from_toml("[tracking]\nassociation = 'conventional'\n").tracking.association == "conventional"
