"""Type stub of the native module (python/src/, one file per class: see its lib.rs).
Use the package `lidartrack`, whose wrappers coerce arguments; these are the raw entry
points."""

from os import PathLike
from typing import Any, Dict, Iterator, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, PathLike[str]]
_Pose = Tuple[float, float, float]

class LidartrackError(Exception):
    """Bad input (the message names the file and where) or a refused value (names the
    parameter): the message the CLI prints after ``lidartrack: error:``."""

class Scan:
    """One scan (sensor frame)."""
    @property
    def timestamp_s(self) -> float: ...
    @property
    def sensor(self) -> str: ...
    @property
    def partial(self) -> bool: ...
    @property
    def points(self) -> npt.NDArray[np.float32]:
        """(N, 4) x, y, z (metres), intensity."""
    @property
    def ring(self) -> npt.NDArray[np.uint16]: ...
    @property
    def azimuth_rad(self) -> npt.NDArray[np.float32]: ...
    @property
    def range_m(self) -> npt.NDArray[np.float32]: ...
    @property
    def time_offset_s(self) -> npt.NDArray[np.float32]: ...
    def __len__(self) -> int: ...

class Detector:
    def __init__(self, config: Optional[str] = None) -> None: ...
    def detect(
        self,
        points: npt.NDArray[np.float32],
        rings: Optional[npt.NDArray[np.uint16]] = None,
        sensor: Optional[str] = None,
    ) -> Dict[str, Any]: ...
    def detect_scan(self, scan: Scan) -> Dict[str, Any]: ...

class Tracker:
    def __init__(self, config: Optional[str] = None, mode: Optional[str] = None) -> None: ...
    def update_boxes(
        self,
        time_s: float,
        pose: Optional[_Pose],
        positions_m: npt.NDArray[np.float64],
        sizes_m: Optional[npt.NDArray[np.float64]] = None,
        features: Optional[npt.NDArray[np.float64]] = None,
        scores: Optional[npt.NDArray[np.float64]] = None,
        yaw_rad: Optional[npt.NDArray[np.float64]] = None,
        include_tentative: bool = False,
    ) -> Dict[str, Any]: ...
    def update_segments(
        self,
        time_s: float,
        pose: Optional[_Pose],
        centroid_m: npt.NDArray[np.float64],
        extent_m: npt.NDArray[np.float64],
        features: npt.NDArray[np.float64],
        include_tentative: bool = False,
    ) -> Dict[str, Any]: ...
    @property
    def frames(self) -> int: ...

class Input:
    def __iter__(self) -> Iterator[Scan]: ...
    def __next__(self) -> Scan: ...
    @property
    def kind(self) -> str: ...
    @property
    def path(self) -> str: ...
    @property
    def poses(self) -> Optional[npt.NDArray[np.float64]]: ...
    def pose_at(self, time_s: float) -> Optional[_Pose]: ...
    @property
    def notes(self) -> List[str]: ...
    @property
    def skipped(self) -> List[Tuple[str, int]]: ...
    @property
    def warnings(self) -> List[str]: ...

class Pipeline:
    def __init__(self, config: Optional[str] = None, mode: Optional[str] = None) -> None: ...
    def process(
        self, scan: Scan, poses: Optional[npt.NDArray[np.float64]] = None
    ) -> Tuple[Dict[str, Any], int]: ...
    def run(self, input: Input) -> Tuple[Dict[str, Any], int, int]: ...
    @property
    def frames(self) -> int: ...

def config_default_json() -> str: ...
def config_load_json(path: _Path) -> str: ...
def config_from_toml_json(text: str) -> str: ...
def config_validate(toml_text: str) -> None: ...
def config_documented_toml(toml_text: str) -> str: ...
def config_docs() -> Dict[str, Tuple[str, Dict[str, str]]]: ...
def scan_from_numpy(
    points: npt.NDArray[np.float32],
    rings: Optional[npt.NDArray[np.uint16]] = None,
    timestamp_s: float = 0.0,
    time_offset_s: Optional[npt.NDArray[np.float32]] = None,
    sensor: Optional[str] = None,
    partial: bool = False,
) -> Scan: ...
def read_scan(path: _Path, sensor: Optional[str] = None) -> Scan: ...
def feature_names() -> List[str]: ...
def open(
    path: _Path,
    config: Optional[str] = None,
    poses: Optional[_Path] = None,
    rate_hz: float = 10.0,
    sensor: Optional[str] = None,
    topic: Optional[str] = None,
) -> Input: ...
def run_input(
    input: _Path,
    out_dir: _Path,
    config: Optional[str] = None,
    poses: Optional[_Path] = None,
    gt: Optional[_Path] = None,
    max_dist_m: float = 1.0,
    rate_hz: float = 10.0,
    sensor: Optional[str] = None,
    topic: Optional[str] = None,
) -> Dict[str, Any]: ...
def evaluate_json(
    gt_path: Optional[_Path] = None,
    tracks_path: Optional[_Path] = None,
    gt_rows: Optional[npt.NDArray[np.float64]] = None,
    track_rows: Optional[npt.NDArray[np.float64]] = None,
    max_dist_m: float = 1.0,
    hota_sim: str = "half",
) -> str: ...
