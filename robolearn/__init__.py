"""robolearn: the robot-learning course exercises as a physics-backed lab.

Strands
-------
- :mod:`robolearn.spinbot` - the 3-DoF Spinbot, simulated torque data and
  the sheet's least-squares identification.
- :mod:`robolearn.identification` - regressor-based identification for any MJCF chain.
- :mod:`robolearn.gridworld` / :mod:`robolearn.mdp` - dynamic programming.
- :mod:`robolearn.throw`, :mod:`robolearn.dmp`, :mod:`robolearn.policy_search` -
  the ball-throwing pendulum and episodic policy search.
"""

from robolearn.errors import RobolearnError

__version__ = "0.1.0"
__all__ = ["RobolearnError", "__version__"]
