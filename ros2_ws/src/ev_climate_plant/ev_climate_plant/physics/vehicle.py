"""Longitudinal vehicle dynamics: traction power at the battery terminals (numeric, not CasADi)."""
from __future__ import annotations

import numpy as np

from ..vehicle_params import VehicleParams
from .properties import GRAVITY, air_density


def traction_power(speed_m_s: float, accel_m_s2: float, t_amb_c: float, p: VehicleParams) -> float:
    """Traction electric power at the battery terminals [W], + discharge, - regeneration.

    [Raj11]: F = m a + 1/2 rho c_d A v^2 + m g c_rr cos(theta) + m g sin(theta) (rolling
    resistance only while moving). Wheel power F v is limited to the motor power; driving
    draws F v / eta_drive, braking recovers eta_regen F v down to the regen power limit.
    Numeric (not CasADi): it is an exactly known disturbance computed by the simulator.
    """
    v = max(float(speed_m_s), 0.0)
    if v <= 0.0:
        return 0.0
    m = p.total_mass_kg
    rho = air_density(t_amb_c, p)
    th = p.road_grade_rad
    force = (m * accel_m_s2 + 0.5 * rho * p.drag_coefficient * p.frontal_area_m2 * v * v
             + m * GRAVITY * p.rolling_resistance * np.cos(th) + m * GRAVITY * np.sin(th))
    p_wheel = float(np.clip(force * v, -p.motor_power_max_w, p.motor_power_max_w))
    if p_wheel >= 0.0:
        return p_wheel / p.drivetrain_efficiency
    return max(p_wheel * p.regen_efficiency, -p.regen_power_max_w)
