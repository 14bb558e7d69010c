"""delta_description: one robot definition of the Delta robot and its models.

Pure Python/numpy (no ROS imports):

* :mod:`.robot` loads the robot file (``config/delta_robot.yaml``);
* :mod:`.kinematics` ``ikine``, ``fkine``, ``jacob``, ``jacob_dot``;
* :mod:`.dynamics` the lumped joint-space model M, C, G, ``rne``, ``accel``;
* :mod:`.regressors` the paper's Eq. 15-16 regressor (corrected) and a
  physical base-parameter regressor;
* :mod:`.trajectories` the paper's three spirals;
* :mod:`.urdf` the URDF generated from the robot file;
* :mod:`.names` topic, node and type names of the ROS graph.
"""
from .dynamics import DeltaDynamics, LumpedParameters, lumped_parameters
from .kinematics import SingularityError, WorkspaceError, fkine, ikine, jacob, jacob_dot
from .robot import DeltaRobot, RobotDefinitionError, load_robot

__all__ = ['DeltaDynamics', 'LumpedParameters', 'lumped_parameters', 'SingularityError',
           'WorkspaceError', 'fkine', 'ikine', 'jacob', 'jacob_dot', 'DeltaRobot',
           'RobotDefinitionError', 'load_robot']
