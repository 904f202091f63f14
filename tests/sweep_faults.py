"""Fault injection for the sweep tests: a fly function (WorkerSpec.fly) whose runs 1 and 2 misbehave."""
import time

from sim.sweep.worker import fly_scenario

RAISES = "00001"   # this run raises inside the worker
HANGS = "00002"    # this run hangs outside the control loop (the cooperative limit cannot stop it)


def fly_with_faults(*, scenario, out_dir, stop):
    if out_dir.name == RAISES:
        raise RuntimeError("injected failure for the test")
    if out_dir.name == HANGS:
        time.sleep(3600)
    return fly_scenario(scenario=scenario, out_dir=out_dir, stop=stop)
