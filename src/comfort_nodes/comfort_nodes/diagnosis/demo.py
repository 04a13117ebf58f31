"""The demo gap diagnosis (issue: a recording made with full-wavelength geometry and a polygonised wheel
against a simulation that used 35 m filtered geometry and round wheels; the report must name both
effects and show the shrink).

The 'recording' is made with track_sim (seed 000 high-speed preset; five car-body floor IMUs and one on
each bogie frame, as a test vehicle carries them: the frames are where the polygon's line stands out, one
suspension stage from the wheelsets) and written as a rosbag2 MCAP bag
(/imu/<position> sensor_msgs/Imu, /train/odom nav_msgs/Odometry) through ``rosbags``; a second run at
another speed is the --check recording. The diagnosis then reads the bags back like any recording.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .recording import Recording, load_recording


def write_bag(rec: Recording, path: str | Path) -> Path:
    """Write a Recording as a rosbag2 MCAP bag (IMU + odometry topics as the recorder writes them)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    path = Path(path)
    if path.exists():
        import shutil

        shutil.rmtree(path)
    t_ns = np.round(rec.t_s * 1e9).astype(np.int64) + 1_700_000_000_000_000_000
    zero9 = np.zeros(9)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {p: w.add_connection(f"/imu/{p}", "sensor_msgs/msg/Imu", typestore=ts) for p in rec.positions}
        codom = w.add_connection("/train/odom", "nav_msgs/msg/Odometry", typestore=ts)
        for i, t in enumerate(t_ns):
            stamp = T["builtin_interfaces/msg/Time"](sec=int(t // 1_000_000_000), nanosec=int(t % 1_000_000_000))
            for p in rec.positions:
                a = rec.acc[p][i]
                msg = T["sensor_msgs/msg/Imu"](
                    header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=f"imu_{p}"),
                    orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                    orientation_covariance=np.array([-1.0, *zero9[1:]]),
                    angular_velocity=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                    angular_velocity_covariance=zero9,
                    linear_acceleration=T["geometry_msgs/msg/Vector3"](x=float(a[0]), y=float(a[1]), z=float(a[2])),
                    linear_acceleration_covariance=zero9)
                w.write(conns[p], int(t), ts.serialize_cdr(msg, "sensor_msgs/msg/Imu"))
            if i % 4 == 0:
                od = T["nav_msgs/msg/Odometry"](
                    header=T["std_msgs/msg/Header"](stamp=stamp, frame_id="track"), child_frame_id="base_link",
                    pose=T["geometry_msgs/msg/PoseWithCovariance"](
                        pose=T["geometry_msgs/msg/Pose"](
                            position=T["geometry_msgs/msg/Point"](x=float(rec.chainage_m[i]), y=0.0, z=0.0),
                            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
                        covariance=np.zeros(36)),
                    twist=T["geometry_msgs/msg/TwistWithCovariance"](
                        twist=T["geometry_msgs/msg/Twist"](
                            linear=T["geometry_msgs/msg/Vector3"](x=float(rec.speed_mps[i]), y=0.0, z=0.0),
                            angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
                        covariance=np.zeros(36)))
                w.write(codom, int(t), ts.serialize_cdr(od, "nav_msgs/msg/Odometry"))
    return path


DEMO_USER_YAML = """# The user's simulation for the gap demo: 35 m filtered geometry, round wheels
name: gap-demo-user
seed: 12299
duration_s: 60
start_chainage_m: 500
vehicle: {preset: seed000_hst, payload: empty}
speed_kmh: 160
irregularity: {family: german_low, lambda_min_m: 1.0, lambda_max_m: 150.0}
geometry_filter_m: 35.0
wheels: []
sensors:
  positions: [front_bogie, front_5m, centre, rear_5m, rear_bogie, bogie_front, bogie_rear]
  imu: {fs_hz: 256, acc_noise_density_mps2_rthz: 0.0003}
solver: {kind: frequency}
"""


def run_gap_demo(out_dir: str | Path, duration_s: float = 60.0, bags: bool = True) -> dict:
    """Make the demo recordings, diagnose them, write OUT/report.html and OUT/gap.json; return a summary
    dict {identified, names_both, verdict, shrink_fit, shrink_held_out, seconds, out}."""
    import dataclasses

    from track_sim.scenario import Scenario, WheelPolygon

    from .diagnose import diagnose
    from .report import write_report
    from .tracksim_backend import TrackSimBackend

    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario_user.yaml").write_text(DEMO_USER_YAML)
    user = Scenario.from_yaml(out / "scenario_user.yaml").replace(duration_s=float(duration_s))
    truth = user.replace(geometry_filter_m=None, wheels=(WheelPolygon(0, 3, 2.0e-4), WheelPolygon(1, 3, 2.0e-4)),
                         imu=dataclasses.replace(user.imu, acc_noise_density_mps2_rthz=4e-4))
    be_truth = TrackSimBackend(truth)
    fs = user.imu.fs_hz
    recs = []
    for name, v, x0 in (("measured", user.speed_mps, 500.0), ("check", user.speed_mps * 0.75, 4500.0)):
        t = np.arange(0, duration_s, 1 / fs)
        r = be_truth.simulate({}, t, np.full_like(t, v), x0)
        r = Recording(r.t_s, r.speed_mps, r.chainage_m - 8.0, r.acc, name)  # odometer 8 m off
        if bags:
            path = write_bag(r, out / f"bag_{name}")
            r = load_recording(path)
        recs.append(r)
    backend = TrackSimBackend(user)
    d = diagnose(recs[0], backend, [recs[1]])
    doc = write_report(d, out)
    best = d.combination or d.candidates[0]
    ho = best.held_out or {}
    ident = d.identified
    return {"identified": ident, "names_both": {"long_wavelength", "wheel_polygon"} <= set(ident),
            "verdict": doc["verdict"], "shrink_fit": best.fit_reduction,
            "shrink_held_out": ho.get("mean_reduction_band_db", float("nan")),
            "seconds": time.perf_counter() - t0, "out": str(out), "report": str(out / "report.html")}
