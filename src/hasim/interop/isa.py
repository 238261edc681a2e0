"""The ICAO standard atmosphere below 20 km and airspeed conversions (SI).

Used at the edge where other tools speak calibrated airspeed or Mach (a BlueSky ``CRE`` takes
CAS in kt or a Mach number) while hasim flies true airspeed.

>>> round(float(cas_to_tas(tas_to_cas(200.0, 10000.0), 10000.0)), 9)
200.0
>>> round(float(tas_to_cas(100.0, 0.0)), 9)  # at sea level CAS = TAS
100.0
"""

from __future__ import annotations

import numpy as np

from .. import libm

T0 = 288.15  # K, sea-level temperature
P0 = 101325.0  # Pa, sea-level pressure
LAPSE = 0.0065  # K/m, troposphere temperature gradient
H_TROPOPAUSE = 11000.0  # m
R_AIR = 287.05287  # J/(kg K), specific gas constant of dry air
RHO0 = P0 / (R_AIR * T0)  # kg/m^3, sea-level density (1.225)
G0 = 9.80665  # m/s^2
GAMMA = 1.4  # ratio of specific heats

__all__ = ["atmosphere", "cas_to_tas", "mach_to_tas", "speed_of_sound", "tas_to_cas"]


def atmosphere(h):
    """(pressure [Pa], density [kg/m^3], temperature [K]) at geopotential altitude h [m]."""
    h = np.asarray(h, dtype=float)
    t11 = T0 - LAPSE * H_TROPOPAUSE
    T = np.where(h < H_TROPOPAUSE, T0 - LAPSE * h, t11)
    p11 = P0 * libm.power(t11 / T0, G0 / (R_AIR * LAPSE))
    p = np.where(
        h < H_TROPOPAUSE,
        P0 * libm.power(T / T0, G0 / (R_AIR * LAPSE)),
        p11 * libm.exp(-G0 * (h - H_TROPOPAUSE) / (R_AIR * t11)),
    )
    return p, p / (R_AIR * T), T


def speed_of_sound(h):
    """m/s at altitude h [m]."""
    return np.sqrt(GAMMA * R_AIR * atmosphere(h)[2])


def tas_to_cas(tas, h):
    """Calibrated airspeed [m/s] of true airspeed ``tas`` [m/s] at altitude ``h`` [m]
    (compressible flow, subsonic)."""
    p, rho, _ = atmosphere(h)
    tas = np.asarray(tas, dtype=float)
    k = (GAMMA - 1.0) / GAMMA
    qc = p * (libm.power(1.0 + k * rho * tas**2 / (2.0 * p), 1.0 / k) - 1.0)
    return np.sqrt(2.0 * P0 / (k * RHO0) * (libm.power(qc / P0 + 1.0, k) - 1.0))


def cas_to_tas(cas, h):
    """True airspeed [m/s] of calibrated airspeed ``cas`` [m/s] at altitude ``h`` [m]."""
    p, rho, _ = atmosphere(h)
    cas = np.asarray(cas, dtype=float)
    k = (GAMMA - 1.0) / GAMMA
    qc = P0 * (libm.power(1.0 + k * RHO0 * cas**2 / (2.0 * P0), 1.0 / k) - 1.0)
    return np.sqrt(2.0 * p / (k * rho) * (libm.power(qc / p + 1.0, k) - 1.0))


def mach_to_tas(mach, h):
    """True airspeed [m/s] of Mach number ``mach`` at altitude ``h`` [m]."""
    return np.asarray(mach, dtype=float) * speed_of_sound(h)
