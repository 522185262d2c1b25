"""Physical constants and the ideal-gas air density shared by the components."""
from __future__ import annotations

from ..vehicle_params import VehicleParams

KELVIN = 273.15         # 0 degC in K
GRAVITY = 9.81          # [m/s^2]
R_AIR = 287.05          # specific gas constant of dry air [J/(kg K)]
R_GAS = 8.314           # universal gas constant [J/(mol K)]


def air_density(t_c, p: VehicleParams):
    """Ideal-gas air density [kg/m^3] at temperature t_c [degC]."""
    return p.air_pressure_pa / (R_AIR * (t_c + KELVIN))
