"""A control law for the Delta robot control stack, from outside the stack (see pid.py)."""
