"""Plant side of the Stewart-platform stabiliser: parameters, kinematics, plants."""
