"""Process environment for ROS 2 on these machines: DDS discovery stays on the loopback.

Every entry point of the suite that starts ROS nodes calls :func:`apply_localhost_defaults`
before ``rclpy.init``; the launcher and the test fixtures use :func:`child_env` to give
child processes the same discovery range and an explicit domain.

Both also point Fast DDS at the suite's participant profile (:data:`FASTDDS_PROFILE`: the builtin
shared-memory + UDPv4 transports with deeper queues and socket buffers, so best-effort IMU streams
are not dropped when a receiver is briefly not scheduled), unless the user already set a profile
file or ``COMFORT_FASTDDS_PROFILE=0``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

DISCOVERY_VAR = "ROS_AUTOMATIC_DISCOVERY_RANGE"
DOMAIN_VAR = "ROS_DOMAIN_ID"
#: Domain ids that Fast DDS maps to UDP ports outside the Linux ephemeral range (32768-60999) are
#: 0-101 and 215-232; a *derived* default stays in 1..100.
MAX_DOMAIN_ID = 101
#: Largest domain id Fast DDS can map to a port at all (7400 + 250 x id + offsets <= 65535). An
#: explicitly chosen id up to this is kept (102-214 work but their ports may meet an ephemeral one,
#: in which case Fast DDS moves to the next participant index).
MAX_EXPLICIT_DOMAIN_ID = 232


#: Fast DDS participant profile of the suite (deeper SHM port queue and segment, 4 MiB UDP buffers)
FASTDDS_PROFILE = Path(__file__).with_name("fastdds_profiles.xml")
#: Fast DDS 2.x reads the first, 3.x the second
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def default_domain_id(seed: int | None = None) -> int:
    """A domain id in 1..100 derived from ``seed`` (default: this process id)."""
    return (os.getpid() if seed is None else seed) % 100 + 1


def apply_localhost_defaults(environ: dict[str, str] | None = None) -> dict[str, str]:
    """Force localhost-only discovery, make sure a domain id is set and select the suite's Fast DDS
    profile (if no profile file is set); returns the mapping.

    The discovery range is forced to LOCALHOST unless ``COMFORT_ALLOW_NETWORK_DISCOVERY=1``
    (for deployment on a real train network); the domain id is kept if already set.
    """
    env = os.environ if environ is None else environ
    if env.get("COMFORT_ALLOW_NETWORK_DISCOVERY") != "1":
        env[DISCOVERY_VAR] = "LOCALHOST"
    if env.get("COMFORT_FASTDDS_PROFILE", "1") != "0" and not any(env.get(v) for v in PROFILE_VARS) \
            and FASTDDS_PROFILE.is_file():
        for var in PROFILE_VARS:
            env[var] = str(FASTDDS_PROFILE)
    domain = env.get(DOMAIN_VAR, "")
    if not domain.isdigit() or int(domain) > MAX_EXPLICIT_DOMAIN_ID:
        env[DOMAIN_VAR] = str(default_domain_id())
    return env  # type: ignore[return-value]


def child_env(domain_id: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment for a child process: localhost discovery and the given ``domain_id``."""
    if not 0 <= domain_id <= MAX_EXPLICIT_DOMAIN_ID:
        raise ValueError(f"ROS_DOMAIN_ID {domain_id} outside 0..{MAX_EXPLICIT_DOMAIN_ID}")
    env = dict(os.environ if base is None else base)
    env[DOMAIN_VAR] = str(domain_id)
    apply_localhost_defaults(env)
    return env
