"""lidartrack: multi-object tracking for a spinning 3D LiDAR on a moving ground vehicle
(Cho, Baeg & Park 2014), from Python: numpy arrays in, numpy arrays out.

Everything is computed by the Rust library (the same code as the ``lidartrack`` command), so a
result here equals the CLI's on the same input. Errors are :class:`LidartrackError` with the
message the CLI prints.

    >>> import lidartrack
    >>> result = lidartrack.Pipeline().run("drive.pcap")   # doctest: +SKIP
    >>> result.tracks["id"], result.tracks["x"]            # doctest: +SKIP
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _lidartrack as _rs
from ._lidartrack import LidartrackError, Scan

__version__ = _rs.__version__

PathLike = Union[str, "os.PathLike[str]"]
Pose2 = Tuple[float, float, float]

__all__ = [
    "Config",
    "Detection",
    "Detector",
    "Input",
    "LidartrackError",
    "Pipeline",
    "PipelineResult",
    "Scan",
    "Tracker",
    "Tracks",
    "detect",
    "evaluate",
    "FEATURE_NAMES",
    "open",
    "read_scan",
    "run",
]

#: The eight geometric features of a segment, in the order of ``Detection.features`` columns
#: (docs/method.md §5.2).
FEATURE_NAMES: Tuple[str, ...] = tuple(_rs.feature_names())


# ------------------------------------------------------------------------------------------
# Configuration


class Section:
    """One section of the configuration (``sensor``, ``detection``, ``tracking``,
    ``velodyne``): its fields as attributes. Unknown names are refused, as unknown keys in a
    TOML file are. ``help(name)`` gives a field's documentation."""

    __slots__ = ("_name", "_values", "_docs")

    def __init__(self, name: str, values: Dict[str, Any], docs: Dict[str, str]):
        object.__setattr__(self, "_name", name)
        object.__setattr__(self, "_values", values)
        object.__setattr__(self, "_docs", docs)

    def __getattr__(self, key: str) -> Any:
        values = object.__getattribute__(self, "_values")
        if key in values:
            return values[key]
        raise AttributeError(f"[{self._name}] has no field {key!r}; fields: {', '.join(values)}")

    def __setattr__(self, key: str, value: Any) -> None:
        if key not in self._values:
            raise AttributeError(
                f"[{self._name}] has no field {key!r}; fields: {', '.join(self._values)}"
            )
        self._values[key] = value

    def __dir__(self) -> List[str]:
        return list(self._values)

    def help(self, key: str) -> str:
        """The field's documentation (its ``///`` comment in the Rust source)."""
        if key not in self._docs:
            raise AttributeError(f"[{self._name}] has no field {key!r}")
        return self._docs[key]

    def to_dict(self) -> Dict[str, Any]:
        return json.loads(json.dumps(self._values))

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v!r}" for k, v in self._values.items())
        return f"[{self._name}]({inner})"


class Config:
    """The whole configuration, with the documented defaults (``lidartrack config
    --print-default``): sections as attributes, e.g. ``cfg.detection.radius_m = 0.6``.

    ``Config()`` is the defaults; :meth:`load` reads a TOML file (errors name the file and the
    field), :meth:`from_toml` parses text, :meth:`to_toml` writes documented TOML. Values are
    checked by the library's own validation when the configuration is used (or by
    :meth:`validate`), with the CLI's messages.
    """

    SECTIONS: Tuple[str, ...] = (
        "sensor", "detection", "classification", "motion", "resegmentation", "tracking",
        "velodyne",
    )

    def __init__(self, **sections: Mapping[str, Any]):
        data = json.loads(_rs.config_default_json())
        for name, values in sections.items():
            if name not in data:
                raise LidartrackError(
                    f"config: unknown section {name!r} (expected {', '.join(self.SECTIONS)})"
                )
            for key, value in dict(values).items():
                if key not in data[name]:
                    raise LidartrackError(f"config: [{name}] has no field {key!r}")
                data[name][key] = value
        self._set(data)

    def _set(self, data: Dict[str, Any]) -> None:
        docs = _docs()
        self._sections = {
            name: Section(name, data[name], docs[name][1]) for name in self.SECTIONS
        }

    @property
    def sensor(self) -> Section:
        """The LiDAR and where it is mounted on the vehicle."""
        return self._sections["sensor"]

    @property
    def detection(self) -> Section:
        """Ground removal, RBNN-2 clustering, segmentation, feature normalisers."""
        return self._sections["detection"]

    @property
    def classification(self) -> Section:
        """Segment classes (person, vehicle, other) and the model that gives them."""
        return self._sections["classification"]

    @property
    def motion(self) -> Section:
        """Free-space motion evidence: segments against the scan ``lag_s`` earlier."""
        return self._sections["motion"]

    @property
    def resegmentation(self) -> Section:
        """Track-assisted re-segmentation: a segment holding several bodies is split."""
        return self._sections["resegmentation"]

    @property
    def tracking(self) -> Section:
        """Kalman-filter GNN tracking and the track life cycle."""
        return self._sections["tracking"]

    @property
    def velodyne(self) -> Section:
        """Velodyne packet decoding: model choice, calibration, scan cut, ports."""
        return self._sections["velodyne"]

    @classmethod
    def load(cls, path: PathLike) -> "Config":
        """Reads and validates a TOML file (missing fields take their defaults)."""
        cfg = cls.__new__(cls)
        cfg._set(json.loads(_rs.config_load_json(os.fspath(path))))
        return cfg

    @classmethod
    def from_toml(cls, text: str) -> "Config":
        """Parses and validates TOML text."""
        cfg = cls.__new__(cls)
        cfg._set(json.loads(_rs.config_from_toml_json(text)))
        return cfg

    def to_json(self) -> str:
        """The configuration as JSON."""
        return json.dumps({n: s._values for n, s in self._sections.items()})

    def _wire(self) -> str:
        """Plain TOML, how the configuration crosses into the library (which parses and
        validates it as it does a file): floats as ``repr`` gives them, which the parser reads
        back bit for bit."""
        out = []
        for name, section in self._sections.items():
            out.append(f"[{name}]")
            for key, value in section._values.items():
                if value is not None:
                    out.append(f"{key} = {_toml_value(value)}")
        return "\n".join(out) + "\n"

    def validate(self) -> "Config":
        """Raises :class:`LidartrackError` naming the field when a value is refused."""
        _rs.config_validate(self._wire())
        return self

    def to_toml(self) -> str:
        """Documented TOML, as ``lidartrack config --print-default`` writes it."""
        return _rs.config_documented_toml(self._wire())

    def dump(self, path: PathLike) -> None:
        """Writes :meth:`to_toml` to ``path``."""
        with builtins_open(path, "w", encoding="utf-8") as f:
            f.write(self.to_toml())

    @staticmethod
    def docs() -> Dict[str, Tuple[str, Dict[str, str]]]:
        """``{section: (doc, {field: doc})}``: every documented default."""
        return _docs()

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Config) and json.loads(self.to_json()) == json.loads(
            other.to_json()
        )

    def __repr__(self) -> str:
        return "Config(" + ", ".join(repr(s) for s in self._sections.values()) + ")"


import builtins as _builtins  # noqa: E402  (``open`` below shadows the builtin)

builtins_open = _builtins.open

_DOCS: Optional[Dict[str, Any]] = None


def _docs() -> Dict[str, Any]:
    global _DOCS
    if _DOCS is None:
        _DOCS = dict(_rs.config_docs())
    return _DOCS


ConfigLike = Union[None, Config, PathLike]


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if v != v:
            return "nan"
        if v in (float("inf"), float("-inf")):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        # JSON's escapes are TOML's, except that json.dumps never writes "\/"; ensure_ascii
        # writes other characters as \uXXXX, which TOML reads too.
        return json.dumps(v, ensure_ascii=True)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise LidartrackError(f"config: cannot write {v!r} ({type(v).__name__}) as a TOML value")


def _config_wire(config: ConfigLike) -> Optional[str]:
    """The configuration as the library takes it (TOML text), or None for the defaults."""
    if config is None:
        return None
    if isinstance(config, Config):
        return config._wire()
    return Config.load(config)._wire()


# ------------------------------------------------------------------------------------------
# Detection


@dataclass(frozen=True)
class Detection:
    """The segments of one scan (sensor frame) and a label per input point.

    ``labels[i]`` is -1 for ground, noise, non-finite rows and clusters that are not segments,
    else the index of row ``i``'s segment: the file ``lidartrack detect --labels`` writes.
    """

    labels: np.ndarray  #: (N,) int32
    ground: np.ndarray  #: (N,) bool, ground points
    centroid_m: np.ndarray  #: (S, 3) float64
    bbox_min_m: np.ndarray  #: (S, 3) float64
    bbox_max_m: np.ndarray  #: (S, 3) float64
    extent_m: np.ndarray  #: (S, 3) float64, bbox_max_m - bbox_min_m
    num_points: np.ndarray  #: (S,) uint64
    num_layers: np.ndarray  #: (S,) uint64, distinct rings
    features: np.ndarray  #: (S, 8) float64, raw (not normalised), columns FEATURE_NAMES

    def __len__(self) -> int:
        return int(self.centroid_m.shape[0])


class Detector:
    """Detection with one detector whose buffers are reused from scan to scan (as the
    pipeline's is): for many scans, faster than :func:`detect` per scan."""

    def __init__(self, config: ConfigLike = None):
        self._rs = _rs.Detector(_config_wire(config))

    def detect(
        self,
        points: Union[np.ndarray, Scan],
        rings: Optional[np.ndarray] = None,
        sensor: Optional[str] = None,
    ) -> Detection:
        """See :func:`detect`."""
        if isinstance(points, Scan):
            if rings is not None or sensor is not None:
                raise LidartrackError("detect: a Scan carries its own rings and sensor model")
            # The library's scan as it is: no conversion, the pipeline's own preparation.
            return Detection(**self._rs.detect_scan(points))
        pts = np.ascontiguousarray(points, dtype=np.float32)
        if pts.ndim != 2:
            raise LidartrackError(
                f"points: expected an (N, 3) or (N, 4) array, got shape {pts.shape}"
            )
        r = None if rings is None else np.ascontiguousarray(rings, dtype=np.uint16)
        return Detection(**self._rs.detect(pts, r, sensor))


def detect(
    points: Union[np.ndarray, Scan],
    rings: Optional[np.ndarray] = None,
    config: ConfigLike = None,
    sensor: Optional[str] = None,
) -> Detection:
    """Segments of one scan, as ``lidartrack detect --labels``.

    ``points``: an (N, 3) or (N, 4) array x, y, z[, intensity] in the sensor frame, metres
    (C-contiguous float32 is read in place; anything else is converted once), or a
    :class:`Scan` (then labels are per point of the scan, and its own rings and sensor model
    are used). ``rings``: (N,) uint8/uint16 laser index by elevation; without it rings are
    inferred from elevation for ``sensor`` (default: the configuration's, hdl32e). For many
    scans, reuse a :class:`Detector`.
    """
    return Detector(config).detect(points, rings, sensor)


def read_scan(path: PathLike, sensor: Optional[str] = None) -> Scan:
    """One scan file (.pcd or KITTI .bin); rings inferred for ``sensor`` when the file has none."""
    return _rs.read_scan(os.fspath(path), sensor)


def _scan_from_numpy(
    points: np.ndarray,
    rings: Optional[np.ndarray] = None,
    timestamp_s: float = 0.0,
    time_offset_s: Optional[np.ndarray] = None,
    sensor: Optional[str] = None,
) -> Scan:
    return _rs.scan_from_numpy(
        np.ascontiguousarray(points, dtype=np.float32),
        None if rings is None else np.ascontiguousarray(rings, dtype=np.uint16),
        float(timestamp_s),
        None if time_offset_s is None else np.ascontiguousarray(time_offset_s, dtype=np.float32),
        sensor,
    )


#: A :class:`Scan` from arrays: ``scan_from_numpy(points, rings=None, timestamp_s=0.0,
#: time_offset_s=None, sensor=None)``
scan_from_numpy = _scan_from_numpy


# ------------------------------------------------------------------------------------------
# Tracks


class Tracks(dict):
    """Track rows as columns (the columns of ``tracks.csv``): ``frame``, ``id``, ``x``, ``y``
    (world frame, metres), ``time_s``, ``vx``, ``vy`` (m/s), ``status`` (list of str),
    ``moving``, ``motion`` (list of str: undetermined, static, moving, stopped), ``hits``,
    ``age_s``, ``class`` (list of str: person, vehicle, other; the most likely class of the
    track's segments), ``class_p`` (its probability), ``covariance`` (R, 4, 4)."""

    def __len__(self) -> int:  # rows, not columns
        return int(len(self["id"]))

    def rows(self) -> np.ndarray:
        """(R, 4) float64 frame, id, x, y: what :func:`evaluate` takes."""
        return np.column_stack([self["frame"], self["id"], self["x"], self["y"]]).astype(
            np.float64
        )


def _pose(pose: Any) -> Optional[Pose2]:
    if pose is None:
        return None
    p = tuple(float(v) for v in pose)
    if len(p) != 3:
        raise LidartrackError(f"pose: expected (x_m, y_m, yaw_rad), got {pose!r}")
    return p  # type: ignore[return-value]


class Tracker:
    """Tracking only (the library's ``Pipeline::trackers_only``): per frame, the ego pose
    (vehicle → world: x_m, y_m, yaw_rad) and the observations in the vehicle frame in, the
    non-tentative tracks out (world frame)."""

    def __init__(self, config: ConfigLike = None, mode: Optional[str] = None):
        self._cfg = _config_wire(config)
        self._rs = _rs.Tracker(self._cfg, mode)

    def update(
        self,
        t_s: float,
        pose: Optional[Sequence[float]],
        observations: Union[Detection, np.ndarray],
        *,
        sizes_m: Optional[np.ndarray] = None,
        scores: Optional[np.ndarray] = None,
        yaw_rad: Optional[np.ndarray] = None,
        include_tentative: bool = False,
    ) -> Tracks:
        """One frame at time ``t_s`` (seconds).

        ``observations``: a :class:`Detection` (its segments: centroid + the sensor's mounting
        offset, features normalised with the detection stage's normaliser, as the pipeline
        does, without per-point deskewing), or external boxes: an (M, 2) array of vehicle-frame
        centres x, y (metres), with optional ``sizes_m`` (M, 3) length, width, height,
        ``scores`` (M,) and ``yaw_rad`` (M,)."""
        p = _pose(pose)
        if isinstance(observations, Detection):
            d = observations
            out = self._rs.update_segments(
                float(t_s), p, d.centroid_m, d.extent_m, d.features, include_tentative
            )
        else:
            obs = np.ascontiguousarray(observations, dtype=np.float64).reshape(-1, 2)

            def opt(a: Optional[np.ndarray], shape: Tuple[int, ...]) -> Optional[np.ndarray]:
                return None if a is None else np.ascontiguousarray(a, dtype=np.float64).reshape(shape)

            out = self._rs.update_boxes(
                float(t_s),
                p,
                obs,
                opt(sizes_m, (-1, 3)),
                None,
                opt(scores, (-1,)),
                opt(yaw_rad, (-1,)),
                include_tentative,
            )
        return Tracks(out)

    @property
    def frames(self) -> int:
        return int(self._rs.frames)


# ------------------------------------------------------------------------------------------
# Inputs and the pipeline


class Input:
    """An input as ``lidartrack run --input`` takes it: a Velodyne pcap/pcapng capture, a ROS 2
    bag folder, a folder of .pcd / KITTI .bin scans (with ``poses`` and ``rate_hz``) or a
    simulation folder. Iterating yields :class:`Scan` objects (sensor frame)."""

    def __init__(
        self,
        path: PathLike,
        config: ConfigLike = None,
        poses: Optional[PathLike] = None,
        rate_hz: float = 10.0,
        sensor: Optional[str] = None,
        topic: Optional[str] = None,
    ):
        self._rs = _rs.open(
            os.fspath(path),
            _config_wire(config),
            None if poses is None else os.fspath(poses),
            float(rate_hz),
            sensor,
            topic,
        )

    def __iter__(self) -> Iterator[Scan]:
        return iter(self._rs)

    @property
    def kind(self) -> str:
        """capture, bag, scan_folder or simulation."""
        return self._rs.kind

    @property
    def poses(self) -> Optional[np.ndarray]:
        """Ego poses (K, 5) time_s, x_m, y_m, z_m, yaw_rad, or None."""
        return self._rs.poses

    def pose_at(self, t_s: float) -> Optional[Pose2]:
        """The ego pose at ``t_s`` (x_m, y_m, yaw_rad), interpolated; None without poses."""
        return self._rs.pose_at(float(t_s))

    @property
    def notes(self) -> List[str]:
        return list(self._rs.notes)

    @property
    def skipped(self) -> Dict[str, int]:
        return dict(self._rs.skipped)

    @property
    def warnings(self) -> List[str]:
        return list(self._rs.warnings)


def open(path: PathLike, **kwargs: Any) -> Input:  # noqa: A001 (as io.open: a reader)
    """Opens an input; see :class:`Input`."""
    return Input(path, **kwargs)


@dataclass(frozen=True)
class PipelineResult:
    tracks: Tracks  #: every frame's non-tentative track rows (the rows of tracks.csv)
    frames: int
    segments: int


class Pipeline:
    """Scans (+ ego poses) → segments → tracks, the pipeline of ``lidartrack run``."""

    def __init__(self, config: ConfigLike = None, mode: Optional[str] = None):
        self._cfg = config
        self._rs = _rs.Pipeline(_config_wire(config), mode)

    def process(self, scan: Scan, poses: Optional[np.ndarray] = None) -> Tuple[Tracks, int]:
        """One scan. ``poses``: (K, 4) time_s, x_m, y_m, yaw_rad or (K, 5) with z_m, covering
        the scan's time (None: the vehicle frame is the world frame). Returns the frame's
        non-tentative track rows and its number of segments."""
        p = None if poses is None else np.ascontiguousarray(poses, dtype=np.float64)
        rows, segments = self._rs.process(scan, p)
        return Tracks(rows), segments

    def run(self, source: Union[Input, PathLike], **open_kwargs: Any) -> PipelineResult:
        """Every scan of ``source`` (an :class:`Input`, or a path opened with this pipeline's
        configuration), with its poses: the rows ``lidartrack run`` writes to tracks.csv."""
        if not isinstance(source, Input):
            open_kwargs.setdefault("config", self._cfg)
            source = Input(source, **open_kwargs)
        rows, frames, segments = self._rs.run(source._rs)
        return PipelineResult(Tracks(rows), frames, segments)

    @property
    def frames(self) -> int:
        return int(self._rs.frames)


def run(
    input: PathLike,
    out_dir: PathLike,
    config: ConfigLike = None,
    *,
    poses: Optional[PathLike] = None,
    gt: Optional[PathLike] = None,
    max_dist_m: float = 1.0,
    rate_hz: float = 10.0,
    sensor: Optional[str] = None,
    topic: Optional[str] = None,
) -> Dict[str, Any]:
    """``lidartrack run --input INPUT --out OUT_DIR``: writes tracks.csv, tracks.jsonl and,
    with ground truth, metrics.json (the same bytes as the CLI). Returns the report: frames,
    segments, confirmed_tracks, elapsed_s, skipped, warnings, notes, metrics (dict or None)."""
    r = dict(
        _rs.run_input(
            os.fspath(input),
            os.fspath(out_dir),
            _config_wire(config),
            None if poses is None else os.fspath(poses),
            None if gt is None else os.fspath(gt),
            float(max_dist_m),
            float(rate_hz),
            sensor,
            topic,
        )
    )
    mj = r.pop("metrics_json")
    r["metrics"] = None if mj is None else json.loads(mj)
    return r


# ------------------------------------------------------------------------------------------
# Evaluation

RowsLike = Union[PathLike, np.ndarray, Tracks]


def _rows_arg(x: RowsLike) -> Tuple[Optional[str], Optional[np.ndarray]]:
    if isinstance(x, Tracks):
        return None, x.rows()
    if isinstance(x, np.ndarray):
        return None, np.ascontiguousarray(x, dtype=np.float64)
    return os.fspath(x), None


def evaluate_json(
    gt: RowsLike, tracks: RowsLike, max_dist: float = 1.0, hota_sim: str = "half"
) -> str:
    """The metrics as the JSON text ``lidartrack eval --json`` prints (without its newline)."""
    gp, ga = _rows_arg(gt)
    tp, ta = _rows_arg(tracks)
    return _rs.evaluate_json(gp, tp, ga, ta, float(max_dist), hota_sim)


def evaluate(
    gt: RowsLike, tracks: RowsLike, max_dist: float = 1.0, hota_sim: str = "half"
) -> Dict[str, Any]:
    """CLEAR MOT, identity and HOTA metrics of ``tracks`` against ``gt``, the same as
    ``lidartrack eval --json`` (docs/evaluation.md). Each is a CSV path (``frame,id,x,y``), an
    (N, 4) array frame, id, x, y, or :class:`Tracks`; ``max_dist`` is the matching distance,
    metres; ``hota_sim`` "half" or "full"."""
    return json.loads(evaluate_json(gt, tracks, max_dist, hota_sim))
