"""The array form of a run that the diagnosis works on (measured or simulated alike).

A :class:`Recording` is what a bag holds after decoding: IMU accelerations per position in the
REP 103 body frame (x forward, y left, z up; m/s², gravity included as REP 145 says, or not: the
diagnosis removes the mean), the speed and the chainage, all on one uniform time base.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

POSITIONS = ("front_bogie", "front_5m", "centre", "rear_5m", "rear_bogie")  # car-body floor
FRAME_POSITIONS = ("bogie_front", "bogie_rear")  # bogie frames at their centres (track_sim names)
AXES = ("x", "y", "z")


def bogie_positions(positions: Iterable[str]) -> list[str]:
    """Where a wheel or track source is read, front bogie first: the bogie frames when both are recorded,
    else the car-body floor over each bogie (or the first floor sensor)."""
    positions = list(positions)
    frames = [p for p in FRAME_POSITIONS if p in positions]
    if len(frames) == 2:
        return frames
    body = [p for p in positions if p not in FRAME_POSITIONS] or positions
    return [p for p in ("front_bogie", "rear_bogie") if p in body] or body[:1]


@dataclass
class Recording:
    """One run on a uniform time base.

    t_s: (n,) seconds; speed_mps: (n,); chainage_m: (n,); acc: position -> (n, 3) m/s² (x, y, z).
    """

    t_s: np.ndarray
    speed_mps: np.ndarray
    chainage_m: np.ndarray
    acc: dict[str, np.ndarray]
    name: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.t_s)
        if n < 16:
            raise ValueError(f"recording {self.name!r}: only {n} samples")
        for key, arr in (("speed_mps", self.speed_mps), ("chainage_m", self.chainage_m)):
            if len(arr) != n:
                raise ValueError(f"recording {self.name!r}: {key} has {len(arr)} samples, t_s has {n}")
        for pos, a in self.acc.items():
            if a.shape != (n, 3):
                raise ValueError(f"recording {self.name!r}: /imu/{pos} has shape {a.shape}, expected ({n}, 3)")
            if not np.all(np.isfinite(a)):
                bad = int(np.argmax(~np.all(np.isfinite(a), axis=1)))
                raise ValueError(f"recording {self.name!r}: /imu/{pos} has NaN/Inf at t = {self.t_s[bad]:.3f} s")

    @property
    def fs_hz(self) -> float:
        return float((len(self.t_s) - 1) / (self.t_s[-1] - self.t_s[0]))

    @property
    def positions(self) -> list[str]:
        known = POSITIONS + FRAME_POSITIONS
        return [p for p in known if p in self.acc] + [p for p in self.acc if p not in known]

    @property
    def mean_speed_mps(self) -> float:
        return float(np.mean(self.speed_mps))

    def select(self, mask: np.ndarray, name: str | None = None) -> Recording:
        """Samples where ``mask`` is true (a contiguous chainage or time window)."""
        return Recording(self.t_s[mask], self.speed_mps[mask], self.chainage_m[mask],
                         {p: a[mask] for p, a in self.acc.items()}, name or self.name, dict(self.meta))

    def only(self, positions: Iterable[str]) -> Recording:
        """The same run with the IMU positions in ``positions`` only (e.g. those a simulation also has)."""
        keep = set(positions)
        return self.with_acc({p: a for p, a in self.acc.items() if p in keep})

    def with_acc(self, acc: Mapping[str, np.ndarray], name: str | None = None) -> Recording:
        return Recording(self.t_s, self.speed_mps, self.chainage_m, dict(acc), name or self.name, dict(self.meta))

    def save_npz(self, path: str | Path) -> None:
        arrays: dict[str, np.ndarray] = {"t_s": self.t_s, "speed_mps": self.speed_mps, "chainage_m": self.chainage_m,
                                         **{f"acc_{p}": a for p, a in self.acc.items()}}
        np.savez_compressed(path, **arrays)  # type: ignore[arg-type]

    @classmethod
    def load_npz(cls, path: str | Path) -> Recording:
        with np.load(path) as z:
            acc = {k[4:]: z[k] for k in z.files if k.startswith("acc_")}
            return cls(z["t_s"], z["speed_mps"], z["chainage_m"], acc, Path(path).name)


def load_recording(path: str | Path) -> Recording:
    """Read a recording: ``.npz`` (Recording.save_npz), or a rosbag2 directory / ``.mcap`` file with
    ``/imu/<position>`` (sensor_msgs/Imu) and ``/train/odom`` (nav_msgs/Odometry: twist.linear.x speed,
    pose.position.x chainage). IMU streams are put on the time base of the first position; odometry is
    interpolated onto it."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"recording not found: {path}")
    if path.suffix == ".npz":
        return Recording.load_npz(path)
    return _load_bag(path)


def _load_bag(path: Path) -> Recording:
    # Adapter: H7's comfort_nodes.io.bag_reader is used when present; else rosbags (a typed pure-Python
    # rosbag2 reader) decodes the two message types we need.
    try:
        from comfort_nodes.io import bag_reader  # type: ignore[attr-defined]

        open_bag = bag_reader.open_bag
    except (ImportError, AttributeError):
        open_bag = None
    if open_bag is not None:
        try:
            return _from_reader(path, open_bag)
        except Exception:  # noqa: BLE001 - fall back to rosbags below, then report
            pass
    from rosbags.highlevel import AnyReader

    imu: dict[str, list[tuple[int, float, float, float]]] = {}
    odom: list[tuple[int, float, float]] = []
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic.startswith("/imu/") or c.topic == "/train/odom"]
        if not any(c.topic == "/train/odom" for c in conns):
            raise ValueError(f"{path}: no /train/odom topic (nav_msgs/Odometry speed and chainage)")
        for conn, t_ns, raw in reader.messages(connections=conns):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec) or t_ns
            if conn.topic == "/train/odom":
                odom.append((stamp, float(msg.twist.twist.linear.x), float(msg.pose.pose.position.x)))
            else:
                a = msg.linear_acceleration
                imu.setdefault(conn.topic[5:], []).append((stamp, a.x, a.y, a.z))
    if not imu:
        raise ValueError(f"{path}: no /imu/<position> topics")
    return _assemble(path.name, imu, odom)


def _assemble(name: str, imu: Mapping[str, list], odom: list) -> Recording:
    first = next(p for p in (*POSITIONS, *imu) if p in imu)
    base = np.array(sorted(imu[first]), dtype=float)
    t = (base[:, 0] - base[0, 0]) * 1e-9
    acc = {}
    for pos, rows in imu.items():
        arr = np.array(sorted(rows), dtype=float)
        tt = (arr[:, 0] - base[0, 0]) * 1e-9
        acc[pos] = np.column_stack([np.interp(t, tt, arr[:, k]) for k in (1, 2, 3)])
    od = np.array(sorted(odom), dtype=float)
    to = (od[:, 0] - base[0, 0]) * 1e-9
    return Recording(t, np.interp(t, to, od[:, 1]), np.interp(t, to, od[:, 2]), acc, name)


def _from_reader(path: Path, open_bag) -> Recording:  # noqa: ANN001 - H7's comfort_nodes.io.bag_reader.open_bag
    import numpy as np

    from comfort_nodes.io.imu_cdr import OdometryArrays  # type: ignore[attr-defined]

    bag = open_bag(path)
    try:
        tp = bag.topics
        topics = [t.name if hasattr(t, "name") else str(t) for t in (tp() if callable(tp) else tp)]
        imu_topics = [t for t in topics if t.startswith("/imu/")]
        if not imu_topics:
            raise ValueError(f"{path}: no /imu/<position> topics")
        if "/train/odom" not in topics:
            raise ValueError(f"{path}: no /train/odom topic (nav_msgs/Odometry speed and chainage)")
        imu = {}
        for topic in imu_topics:
            arr = bag.imu_arrays(topic)
            imu[topic[5:]] = np.column_stack([np.asarray(arr.t_ns, float), np.asarray(arr.linear_acceleration, float)])
        parts = [item[1] for item in bag.iter_batches(["/train/odom"])
                 if isinstance(item, tuple) and isinstance(item[1], OdometryArrays)]
    finally:
        bag.close()
    if not parts:
        raise ValueError(f"{path}: /train/odom holds no decodable messages")
    od = np.column_stack([np.concatenate([p.t_ns for p in parts]).astype(float),
                          np.concatenate([p.speed_mps for p in parts]), np.concatenate([p.chainage_m for p in parts])])
    return _assemble(path.name, {k: list(map(tuple, v)) for k, v in imu.items()}, list(map(tuple, od)))
