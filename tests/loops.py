"""Run one closed loop from its parts (the tests that assemble plant and controller by hand)."""

from fosmc.scenario import RunSpec, Scenario
from fosmc.simulate import simulate


def loop(plant, controller, reference, disturbance, *, engine="auto", progress=None, **run):
    """simulate() of a Scenario with RunSpec(**run) (plant_dt, t_final, q0, dq0, bounds, noise, hold)."""
    return simulate(Scenario(plant, controller, reference, disturbance, RunSpec(**run)), engine=engine,
                    progress=progress)
