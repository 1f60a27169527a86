"""Control: the geometric step re-solved from the measured pose every cycle, in a loop.

- :mod:`.controller` — :class:`Controller`, inside the robot's limits by contract
  (:mod:`._controller_kernel`: its usual cycle compiled; :mod:`._dynamics_kernel`: the chain's
  inverse and forward dynamics);
- :mod:`.simulation` — MuJoCo in the loop, with the time-based peer (pink) beside tracker.
"""
