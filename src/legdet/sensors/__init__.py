"""Sensor contracts: the laser scan and its sensor presets, the camera model and calibration."""

from legdet.sensors.camera import Calibration, Camera, Extrinsics, look_angles, look_rotation
from legdet.sensors.laser import SENSORS, Scan, SensorSpec, sensor

__all__ = [
    "SENSORS",
    "Calibration",
    "Camera",
    "Extrinsics",
    "Scan",
    "SensorSpec",
    "look_angles",
    "look_rotation",
    "sensor",
]
