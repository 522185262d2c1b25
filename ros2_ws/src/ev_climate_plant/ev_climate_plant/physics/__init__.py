"""Physics of the EV cabin, coolant loop, heaters and battery as CasADi expressions, by component.

The single source of truth for the physics: the plant simulator (``models.PlantModel``), the
upper-layer predictor (``models.LumpedModel``, the paper's X_H) and the lower-layer predictor
(``models.SectionModel``, the paper's X_L and f_open) are all assembled from the same component
functions (``cabin``, ``coolant``, ``heaters``, ``battery``), generic over the number of cabin
sections; ``vehicle`` gives the traction power, ``integrator`` the RK4 step.

References
    [paper]  Nam et al., "Hierarchical Climate Control Strategy for Electric Vehicles with
             Door-Opening Consideration", section II (eq. 1-3 of the cabin; eq. numbers in the modules).
    [BS62]   Brown & Solvason (1962), natural convection through rectangular openings;
             also ASHRAE Handbook - Refrigeration, "infiltration through doorways".
    [Raj11]  Rajamani, Vehicle Dynamics and Control (2011), longitudinal dynamics.
    [4ZVC]   fourZoneVehicleCab (PyPI), external convection h(v).
    Parameter sources: the field descriptions of ``vehicle_params.VehicleParams``, which cite
             the keys of docs/sources.md (heat pump [AME19] [Lee-HP] [Tang20], ADAC test [ADAC22], ...).

Conventions: temperatures in degC inside the model (differences only, except where Kelvin is
needed and converted explicitly), flows in kg/s, powers in W, state of charge in [0, 1].
"""
