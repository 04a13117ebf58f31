"""Sensors: floor IMU model (REP 145), seat transmissibility (seed 000 eq. 1), positions (seed 001)."""

from .imu import ImuConfig, ImuModel, gravity_body, measure
from .positions import DEFAULT_POSITIONS, SensorPosition, position
from .seat import (
                   DEFAULT_SEAT_CHANNELS,
                   SeatChannel,
                   Transmissibility,
                   apply_transmissibility,
                   estimate_transmissibility,
                   seat_signals,
)

__all__ = ["DEFAULT_POSITIONS", "ImuConfig", "ImuModel", "SensorPosition", "Transmissibility", "apply_transmissibility",
           "estimate_transmissibility", "gravity_body", "DEFAULT_SEAT_CHANNELS", "SeatChannel", "seat_signals", "measure", "position"]
