"""Run one closed loop from its parts (the tests that assemble plant and controller by hand)."""

from fosmc.scenario import ActuatorSpec, RunSpec, Scenario, SensorSpec
from fosmc.simulate import simulate

SENSOR_KEYS = ("delay", "q_resolution", "velocity", "noise_q", "noise_dq", "noise_seed")
ACTUATOR_KEYS = ("torque_limit", "rate_limit")


def loop(plant, controller, reference, disturbance, *, engine="auto", progress=None, **run):
    """simulate() of a Scenario with the RunSpec of ``run`` (plant_dt, t_final, q0, dq0, bounds,
    hold, and the sensor's and actuator's keys, which go to their SensorSpec and ActuatorSpec)."""
    sensor = {k: run.pop(k) for k in SENSOR_KEYS if k in run}
    actuator = {k: run.pop(k) for k in ACTUATOR_KEYS if k in run}
    spec = RunSpec(**run, sensor=SensorSpec(**sensor), actuator=ActuatorSpec(**actuator))
    return simulate(Scenario(plant, controller, reference, disturbance, spec), engine=engine, progress=progress)
