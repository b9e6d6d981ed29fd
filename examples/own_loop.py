"""Your own libsumo loop with erpf_sumo's coupling and controller: the ``erpf`` controller
drives a bundled scenario's ego for 5 s. Runs from any folder: ``python examples/own_loop.py``.
"""

import libsumo

from erpf_sumo import EgoCoupling, make_controller
from erpf_sumo.scenarios import resolve_config
from erpf_sumo.sim.scenario import read_scenario

config = resolve_config("highway3")
scenario = read_scenario(config)  # the .sumocfg's net, the ego's <param>s
libsumo.start(["sumo", "-c", str(config), "--seed", "0", "--no-step-log", "true"])
while "ego" not in libsumo.vehicle.getIDList():  # SUMO inserts the ego at its depart time
    libsumo.simulationStep()
ego = EgoCoupling.attach(libsumo, "ego", scenario.net_file, sensing_radius=100.0,
                         x_origin=float(scenario.ego_params["x_origin"]))
controller = make_controller("erpf")
controller.reset()
dt = libsumo.simulation.getDeltaT()
v_ref = float(scenario.ego_params["v_ref"])
y_ref = ego.road().lane_centres[ego.lane_index()]  # its start lane (no lane policy here)
sensed = ego.sense()
min_clearance = sensed.min_clearance()
while libsumo.simulation.getTime() < 5.0:
    cmd = controller.step(ego.observation(libsumo.simulation.getTime(), sensed, v_ref, y_ref))
    for _ in range(round(0.1 / dt)):  # every SUMO step of the 0.1 s control period
        ego.apply(ego.integrate(cmd, dt))
        libsumo.simulationStep()
        assert ego.position_error() < 0.01, "SUMO did not place the ego where commanded"
        sensed = ego.sense()
        min_clearance = min(min_clearance, sensed.min_clearance())
print(f"t={libsumo.simulation.getTime():.1f} s x={ego.x:.1f} m y={ego.y:.2f} m "
      f"v={ego.v:.2f} m/s min clearance {min_clearance:.3f} m")
libsumo.close()
