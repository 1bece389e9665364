"""Sensors the simulator knows: orbit, camera, sampling. Numbers from the missions' public specs."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Sensor:
    name: str
    altitude: float  # m above the equatorial radius (circular orbit)
    inclination_deg: float
    gsd_across: float  # m on the ground, across track, at the nominal view
    gsd_along: float  # m on the ground, along track (sets the line period)
    camera: str  # "table" (ZY-3 look-angle tables) | "focal_plane" (SPOT-5 HRS)
    along_view_deg: float = 0.0  # forward (+) / backward (-) viewing angle
    focal_length: float = 0.0  # focal_plane cameras only
    pixel_size: float = 0.0
    detectors: int = 0  # full array (the simulated image takes the centre part)
    attitude_rate_hz: float = 4.0
    ephemeris_rate_hz: float = 1.0
    label: str = ""


SENSORS: dict[str, Sensor] = {
    s.name: s
    for s in [
        Sensor("zy3-nadir", 505e3, 97.421, 2.1, 2.1, "table", 0.0, detectors=24576,
               label="ZY3-NAD"),
        Sensor("zy3-fore", 505e3, 97.421, 3.5, 3.5, "table", 22.0, detectors=16384,
               label="ZY3-FWD"),
        Sensor("zy3-aft", 505e3, 97.421, 3.5, 3.5, "table", -22.0, detectors=16384,
               label="ZY3-BWD"),
        Sensor("spot5-hrs-fore", 822e3, 98.7, 10.0, 5.0, "focal_plane", 20.0,
               focal_length=0.58, pixel_size=6.5e-6, detectors=12000, attitude_rate_hz=8.0,
               ephemeris_rate_hz=1.0 / 30.0, label="SPOT5-HRS1"),
        Sensor("spot5-hrs-aft", 822e3, 98.7, 10.0, 5.0, "focal_plane", -20.0,
               focal_length=0.58, pixel_size=6.5e-6, detectors=12000, attitude_rate_hz=8.0,
               ephemeris_rate_hz=1.0 / 30.0, label="SPOT5-HRS2"),
    ]
}


def get(name: str) -> Sensor:
    try:
        return SENSORS[name]
    except KeyError:
        raise ValueError(f"unknown sensor {name!r} (known: {', '.join(SENSORS)})") from None
